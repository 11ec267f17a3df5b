//! The paper's reported numbers (Sec. IV) that the summary sets ours beside, and the bounds
//! the reproduction is held to.

/// Fig. 3 network position RMSE, rad.
pub const POS_RMSE: f64 = 0.0036;
/// Fig. 3 network position max error, rad.
pub const POS_MAX: f64 = 0.0128;
/// Fig. 3 network velocity RMSE, rad/s.
pub const VEL_RMSE: f64 = 0.146;
/// Fig. 3 network velocity max error, rad/s.
pub const VEL_MAX: f64 = 0.709;
/// One network inference, ms.
pub const INFERENCE_MS: f64 = 0.00186;
/// Fig. 8 mean MPPI tick, ms.
pub const TICK_MEAN_MS: f64 = 0.617;
/// Fig. 4: MPPI's roll RMSE after settling, rad.
pub const MPPI_ROLL_STEADY_RAD: f64 = 0.00029;
/// The scenarios of the paper's Sec. IV-B (Figs. 4-7), as named under `scenarios/`.
pub const SCENARIOS: [&str; 5] = [
    "step",
    "step_limit_above",
    "step_limit_below",
    "spline",
    "sine",
];

/// The largest joint-limit violation MPPI may show in the paper's limit scenarios, rad.
pub const VIOLATION_BOUND_RAD: f64 = 0.005;
