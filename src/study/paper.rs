//! The paper's reported numbers (Sec. IV) that the summary sets ours beside, and the bounds
//! the reproduction is held to.

use crate::study::claims::ScenarioMetrics;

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

/// Fig. 4: MPPI settles from 8 s to 8.1 s in pitch, s.
pub const STEP_MPPI_SETTLING_S: f64 = 0.1;
/// Fig. 4: the PD settles at 8.22 s, s.
pub const STEP_PD_SETTLING_S: f64 = 0.22;
/// Fig. 4: the PD's overshoot in pitch, rad.
pub const STEP_PD_OVERSHOOT_RAD: f64 = 0.06;
/// Fig. 4: the PD's steady-state error in roll after settling, rad.
pub const PD_ROLL_STEADY_RAD: f64 = 0.0012;
/// Fig. 5a-b (limits beyond the target): MPPI's overshoot in pitch, about, rad.
pub const LIMIT_ABOVE_MPPI_OVERSHOOT_RAD: f64 = 0.01;
/// Fig. 5a-b: the PD's overshoot in pitch, about, rad (through the limit).
pub const LIMIT_ABOVE_PD_OVERSHOOT_RAD: f64 = 0.05;
/// Fig. 5a-b: MPPI settles at about 8.17 s, s.
pub const LIMIT_ABOVE_MPPI_SETTLING_S: f64 = 0.17;
/// Fig. 5a-b: the PD settles at about 8.22 s, s.
pub const LIMIT_ABOVE_PD_SETTLING_S: f64 = 0.22;
/// Fig. 6: MPPI's roll RMSE along the spline, rad.
pub const SPLINE_MPPI_ROLL_RMSE_RAD: f64 = 0.0012;
/// Fig. 6: the PD's roll RMSE along the spline, rad.
pub const SPLINE_PD_ROLL_RMSE_RAD: f64 = 0.00029;

/// The paper's five scenarios ([`SCENARIOS`], Figs. 4-7) of a per-scenario table.
pub fn scenarios_of(all: &ScenarioMetrics) -> ScenarioMetrics {
    all.iter()
        .filter(|(name, _)| SCENARIOS.contains(&name.as_str()))
        .map(|(name, per)| (name.clone(), per.clone()))
        .collect()
}
