//! The paper's claims about Figs. 4-7 (Sec. IV-B), decided by code from the measured numbers
//! of each plant profile, and the side-by-side table of every Fig. 4-7 number: ideal plant,
//! hardware profile and the paper.
//!
//! Each claim is a rule on the metrics of one or two runs ([`CLAIMS`]); its verdict on a
//! profile is "holds" or "does not hold" with the numbers that decide it, or absent when a
//! run is missing. Where the paper gives a qualitative claim ("tens of mrad", "about 0.2 s",
//! "tracks well") the rule says how it is read here; the thresholds are constants of this
//! module, not fitted to any result.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::sim::metrics::RunMetrics;
use crate::study::paper::{self, VIOLATION_BOUND_RAD};
use crate::study::study::{Context, Study, entry_of};

/// Per scenario, per controller, every metric.
pub type ScenarioMetrics = BTreeMap<String, BTreeMap<String, RunMetrics>>;

/// "Tens of mrad": from 10 mrad to below 100 mrad, rad.
pub const TENS_OF_MRAD: [f64; 2] = [0.01, 0.1];
/// "About" a paper's time or error: within this factor of it either way.
pub const ABOUT_FACTOR: f64 = 2.0;
/// A controller "crosses" a limit when it goes more than this beyond it, rad (a thousandth of
/// a radian: well above the simulator's constraint softness, far below the paper's ~40 mrad).
pub const CROSSED_RAD: f64 = 0.001;
/// The amplitude of the sine of Fig. 7, rad (`scenarios/sine.toml`).
pub const SINE_AMPLITUDE_RAD: f64 = 0.25;
/// MPPI "tracks" the clipped sine when its RMSE against the reference clipped to the limits
/// is below this fraction of the sine's amplitude (the paper gives no number for Fig. 7).
pub const SINE_TRACKING_FRACTION: f64 = 0.05;

/// How a claim came out on one profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Whether the rule holds.
    pub holds: bool,
    /// The numbers that decide it.
    pub numbers: String,
}

/// One claim of the paper, decided on each profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// A short key.
    pub id: &'static str,
    /// The figure it is about.
    pub figure: &'static str,
    /// What the paper claims.
    pub claim: &'static str,
    /// What the paper reports.
    pub paper: &'static str,
    /// How it is decided here.
    pub rule: String,
    /// On the ideal plant (None: a run is missing).
    pub ideal: Option<Verdict>,
    /// On the hardware profile (None: not run, or a run is missing).
    pub hardware: Option<Verdict>,
    /// With the hardware profile's gains on the ideal plant (None: not run): tells the gains'
    /// part in a hardware verdict from the robot's.
    pub hardware_gains_on_ideal_plant: Option<Verdict>,
    /// The likely cause where it does not hold on the ideal plant.
    #[serde(skip)]
    pub cause_ideal: &'static str,
    /// The likely mechanism where it does not hold under the hardware profile.
    #[serde(skip)]
    pub cause_hardware: &'static str,
}

fn get<'a>(t: &'a ScenarioMetrics, scenario: &str, controller: &str) -> Option<&'a RunMetrics> {
    t.get(scenario).and_then(|per| per.get(controller))
}

fn s(v: Option<f64>) -> String {
    v.map_or_else(|| "never".into(), |x| format!("{x:.3} s"))
}

fn mrad(v: f64) -> String {
    format!("{:.2} mrad", v * 1e3)
}

/// A settling time for comparison: never settling is slower than any time.
fn settle(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::INFINITY)
}

type Rule = fn(&ScenarioMetrics) -> Option<Verdict>;

/// One claim's definition.
pub struct ClaimDef {
    /// A short key.
    pub id: &'static str,
    /// The figure.
    pub figure: &'static str,
    /// What the paper claims.
    pub claim: &'static str,
    /// What the paper reports.
    pub paper: &'static str,
    /// How it is decided, in words.
    pub rule: fn() -> String,
    /// The decision on one profile's metrics.
    pub decide: Rule,
    /// The likely cause where it does not hold on the ideal plant.
    pub cause_ideal: &'static str,
    /// The likely mechanism where it does not hold under the hardware profile.
    pub cause_hardware: &'static str,
}

fn faster(t: &ScenarioMetrics, scenario: &str) -> Option<Verdict> {
    let (m, p) = (get(t, scenario, "mppi")?, get(t, scenario, "pd")?);
    Some(Verdict {
        holds: settle(m.settling_time_s) < settle(p.settling_time_s),
        numbers: format!("MPPI {}, PD {}", s(m.settling_time_s), s(p.settling_time_s)),
    })
}

fn less_overshoot(t: &ScenarioMetrics, scenario: &str) -> Option<Verdict> {
    let (m, p) = (get(t, scenario, "mppi")?, get(t, scenario, "pd")?);
    let (a, b) = (m.overshoot_rad?, p.overshoot_rad?);
    Some(Verdict {
        holds: a < b,
        numbers: format!("MPPI {}, PD {}", mrad(a), mrad(b)),
    })
}

fn respects(t: &ScenarioMetrics, scenario: &str, controller: &str) -> Option<Verdict> {
    let v = get(t, scenario, controller)?.max_violation_rad;
    Some(Verdict {
        holds: v < VIOLATION_BOUND_RAD,
        numbers: format!("largest violation {}", mrad(v)),
    })
}

fn crosses(t: &ScenarioMetrics, scenario: &str, controller: &str) -> Option<Verdict> {
    let v = get(t, scenario, controller)?.max_violation_rad;
    Some(Verdict {
        holds: v > CROSSED_RAD,
        numbers: format!("largest violation {}", mrad(v)),
    })
}

/// Every claim, in the order of the paper's Sec. IV-B.
pub const CLAIMS: &[ClaimDef] = &[
    ClaimDef {
        id: "step_settling",
        figure: "Fig. 4",
        claim: "MPPI settles faster than PD (step)",
        paper: "MPPI 0.10 s, PD 0.22 s",
        rule: || "settling time (2% band, both joints) MPPI < PD; never settling is slowest".into(),
        decide: |t| faster(t, "step"),
        cause_ideal: "Without friction, delay or quantisation the PD search can take stiff, well-damped gains (the ideal plant's Kp 1500 N m/rad, Kd 16 / 12) that settle in a few tens of ms, while MPPI's arrival speed is set by its control cost R (Eq. 3) and 3 ms horizon; the paper's robot allowed no such PD.",
        cause_hardware: "Settling depends on how stiff each controller may be on this robot: the PD's gains against MPPI's R and actuator gains, all searched or set for the step.",
    },
    ClaimDef {
        id: "step_overshoot",
        figure: "Fig. 4",
        claim: "MPPI overshoots less than PD (step)",
        paper: "MPPI \"without much overshoot\", PD 60 mrad",
        rule: || "overshoot (largest of both joints) MPPI < PD".into(),
        decide: |t| less_overshoot(t, "step"),
        cause_ideal: "MPPI's control cost limits the joints' arrival speed, a PD has no such brake; where MPPI overshoots more, its actuator PD's lag behind psi^d (not in its model, Eq. 5) is the likely cause.",
        cause_hardware: "MPPI's control cost limits the joints' arrival speed, a PD has no such brake; where MPPI overshoots more, its actuator PD's lag behind psi^d (not in its model, Eq. 5) is the likely cause.",
    },
    ClaimDef {
        id: "pd_overshoot",
        figure: "Fig. 4",
        claim: "PD overshoots by tens of mrad (step)",
        paper: "60 mrad in pitch",
        rule: || {
            format!(
                "{} <= PD overshoot < {}",
                mrad(TENS_OF_MRAD[0]),
                mrad(TENS_OF_MRAD[1])
            )
        },
        decide: |t| {
            let o = get(t, "step", "pd")?.overshoot_rad?;
            Some(Verdict {
                holds: (TENS_OF_MRAD[0]..TENS_OF_MRAD[1]).contains(&o),
                numbers: format!("PD {}", mrad(o)),
            })
        },
        cause_ideal: "On a plant without friction, delay or quantisation the search takes stiff, well-damped PD gains that overshoot by a few mrad; the paper's 60 mrad is the overshoot of a softer, less damped PD, the kind that delay and a velocity differenced from 14-bit encoders force (see the largest admissible gains under \"Gains\").",
        cause_hardware: "The search's least IAE lies at gains whose overshoot is outside tens of mrad; the paper's PD was tuned by hand on its robot, with gains it does not give.",
    },
    ClaimDef {
        id: "pd_settling",
        figure: "Fig. 4",
        claim: "PD settles in about 0.2 s (step)",
        paper: "0.22 s",
        rule: || {
            format!(
                "{:.2} s <= PD settling <= {:.2} s (within a factor {ABOUT_FACTOR} of 0.22 s)",
                paper::STEP_PD_SETTLING_S / ABOUT_FACTOR,
                paper::STEP_PD_SETTLING_S * ABOUT_FACTOR
            )
        },
        decide: |t| {
            let v = get(t, "step", "pd")?.settling_time_s;
            let x = settle(v);
            Some(Verdict {
                holds: (paper::STEP_PD_SETTLING_S / ABOUT_FACTOR
                    ..=paper::STEP_PD_SETTLING_S * ABOUT_FACTOR)
                    .contains(&x),
                numbers: format!("PD {}", s(v)),
            })
        },
        cause_ideal: "The stiff ideal-plant gains settle in a few tens of ms (see the first row).",
        cause_hardware: "The search minimises the IAE, which rewards a fast rise and accepts the overshoot; the paper's hand-tuned PD (gains not given) settled in 0.22 s on its robot. A robot slower than this profile (more inertia or friction, less torque bandwidth) or softer gains would settle later.",
    },
    ClaimDef {
        id: "steady_state",
        figure: "Fig. 4",
        claim: "After settling MPPI's roll error is below PD's (step)",
        paper: "MPPI 0.29 mrad RMS, PD 1.2 mrad",
        rule: || "roll steady-state error (RMS over the last second) MPPI < PD".into(),
        decide: |t| {
            let (m, p) = (get(t, "step", "mppi")?, get(t, "step", "pd")?);
            let (a, b) = (m.roll.steady_state_error_rad, p.roll.steady_state_error_rad);
            Some(Verdict {
                holds: a < b,
                numbers: format!("MPPI {}, PD {}", mrad(a), mrad(b)),
            })
        },
        cause_ideal: "Without friction or quantisation the stiff PD holds the target to within numerical noise; the paper's 1.2 mrad of PD steady-state error is its robot's (friction, quantisation, model errors).",
        cause_hardware: "Both controllers see the joints through the nominal network, which the geometry errors bias, and friction, backlash and the encoders' 0.38 mrad counts leave each a dead band.",
    },
    ClaimDef {
        id: "mppi_steady_state",
        figure: "Fig. 4",
        claim: "MPPI's roll error after settling is as small as the paper's (step)",
        paper: "0.29 mrad RMS",
        rule: || "MPPI roll steady-state error <= 0.29 mrad".into(),
        decide: |t| {
            let v = get(t, "step", "mppi")?.roll.steady_state_error_rad;
            Some(Verdict {
                holds: v <= paper::MPPI_ROLL_STEADY_RAD,
                numbers: format!("MPPI {}", mrad(v)),
            })
        },
        cause_ideal: "With independent draws the sampled update leaves about 1 mrad of jitter at N = 200; the default mirrored pairs remove it (`step_independent`).",
        cause_hardware: "The encoders' 0.38 mrad counts, friction and backlash leave a dead band that MPPI's update must cross, and the geometry errors bias its joint estimate.",
    },
    ClaimDef {
        id: "limit_above_settling",
        figure: "Fig. 5a-b",
        claim: "MPPI settles faster than PD (limit 10 mrad beyond the target)",
        paper: "MPPI 0.17 s, PD 0.22 s",
        rule: || "settling time MPPI < PD; never settling is slowest".into(),
        decide: |t| faster(t, "step_limit_above"),
        cause_ideal: "Without friction, delay or quantisation the PD search can take stiff, well-damped gains (the ideal plant's Kp 1500 N m/rad, Kd 16 / 12) that settle in a few tens of ms, while MPPI's arrival speed is set by its control cost R (Eq. 3) and 3 ms horizon; the paper's robot allowed no such PD.",
        cause_hardware: "Settling depends on how stiff each controller may be on this robot: the PD's gains against MPPI's R and actuator gains, all searched or set for the step.",
    },
    ClaimDef {
        id: "limit_above_overshoot",
        figure: "Fig. 5a-b",
        claim: "MPPI overshoots less than PD (limit beyond the target)",
        paper: "MPPI ~10 mrad, PD ~50 mrad",
        rule: || "overshoot MPPI < PD".into(),
        decide: |t| less_overshoot(t, "step_limit_above"),
        cause_ideal: "MPPI's control cost limits the joints' arrival speed, a PD has no such brake; where MPPI overshoots more, its actuator PD's lag behind psi^d (not in its model, Eq. 5) is the likely cause.",
        cause_hardware: "MPPI's control cost limits the joints' arrival speed, a PD has no such brake; where MPPI overshoots more, its actuator PD's lag behind psi^d (not in its model, Eq. 5) is the likely cause.",
    },
    ClaimDef {
        id: "limit_above_mppi",
        figure: "Fig. 5a-b",
        claim: "MPPI respects a limit beyond the target",
        paper: "respects it",
        rule: || format!("MPPI's largest violation < {}", mrad(VIOLATION_BOUND_RAD)),
        decide: |t| respects(t, "step_limit_above", "mppi"),
        cause_ideal: "MPPI's rollouts start from psi^d and model the motors as following it exactly (Eq. 5): the actuator PD's lag behind psi^d, the bus delay and the backlash are not in that model, and the 3 ms horizon sees little of them.",
        cause_hardware: "MPPI's rollouts start from psi^d and model the motors as following it exactly (Eq. 5): the actuator PD's lag behind psi^d, the bus delay and the backlash are not in that model, and the 3 ms horizon sees little of them.",
    },
    ClaimDef {
        id: "limit_above_pd",
        figure: "Fig. 5a-b",
        claim: "PD crosses a limit beyond the target",
        paper: "crosses it (overshoot ~50 mrad)",
        rule: || format!("PD's largest violation > {}", mrad(CROSSED_RAD)),
        decide: |t| crosses(t, "step_limit_above", "pd"),
        cause_ideal: "The ideal-plant PD overshoots by a few mrad, less than the 10 mrad margin to the limit, so it has nothing to cross; the paper's PD overshot about 50 mrad.",
        cause_hardware: "The re-tuned PD's overshoot stays within the 10 mrad margin to the limit.",
    },
    ClaimDef {
        id: "limit_below_mppi",
        figure: "Fig. 5c-d",
        claim: "MPPI respects a limit below the target",
        paper: "respects it, with vibration (lambda = 1)",
        rule: || format!("MPPI's largest violation < {}", mrad(VIOLATION_BOUND_RAD)),
        decide: |t| respects(t, "step_limit_below", "mppi"),
        cause_ideal: "MPPI's rollouts start from psi^d and model the motors as following it exactly (Eq. 5): the actuator PD's lag behind psi^d, the bus delay and the backlash are not in that model, and the 3 ms horizon sees little of them.",
        cause_hardware: "MPPI's rollouts start from psi^d and model the motors as following it exactly (Eq. 5): the actuator PD's lag behind psi^d, the bus delay and the backlash are not in that model, and the 3 ms horizon sees little of them. On this robot the actuator PD must be soft (the ideal-plant gains limit-cycle and saturate), so that lag is large: the foot runs on past where MPPI stops psi^d. Remedies to measure: rollouts from the state predicted over the delay, a horizon that covers the lag, or a margin inside the limit.",
    },
    ClaimDef {
        id: "limit_below_pd",
        figure: "Fig. 5c-d",
        claim: "PD crosses a limit below the target",
        paper: "exceeds it",
        rule: || format!("PD's largest violation > {}", mrad(CROSSED_RAD)),
        decide: |t| crosses(t, "step_limit_below", "pd"),
        cause_ideal: "The PD knows nothing of limits and crosses one only when its target lies beyond it.",
        cause_hardware: "The PD knows nothing of limits and crosses one only when its target lies beyond it.",
    },
    ClaimDef {
        id: "spline_mppi",
        figure: "Fig. 6",
        claim: "MPPI tracks the spline as well as in the paper",
        paper: "roll RMSE 1.2 mrad",
        rule: || {
            format!(
                "MPPI roll RMSE <= {} ({ABOUT_FACTOR} x the paper's)",
                mrad(paper::SPLINE_MPPI_ROLL_RMSE_RAD * ABOUT_FACTOR)
            )
        },
        decide: |t| {
            let v = get(t, "spline", "mppi")?.roll.rmse_rad;
            Some(Verdict {
                holds: v <= paper::SPLINE_MPPI_ROLL_RMSE_RAD * ABOUT_FACTOR,
                numbers: format!("MPPI {}", mrad(v)),
            })
        },
        cause_ideal: "Eq. (3)'s control cost pulls the desired actuator velocity toward zero, so the foot trails a moving reference (about 14 ms behind at 0.6 rad/s); `velocity_feedforward = true` removes that lag (`spline_feedforward`).",
        cause_hardware: "Eq. (3)'s control cost pulls the desired actuator velocity toward zero, so the foot trails a moving reference (about 14 ms behind, as on the ideal plant); the robot adds its encoder counts, friction and delay. `velocity_feedforward = true` removes the lag (`spline_feedforward` on the ideal plant).",
    },
    ClaimDef {
        id: "spline_pd",
        figure: "Fig. 6",
        claim: "PD tracks the spline more closely than MPPI",
        paper: "roll RMSE PD 0.29 mrad, MPPI 1.2 mrad",
        rule: || "roll RMSE PD < MPPI".into(),
        decide: |t| {
            let (m, p) = (get(t, "spline", "mppi")?, get(t, "spline", "pd")?);
            Some(Verdict {
                holds: p.roll.rmse_rad < m.roll.rmse_rad,
                numbers: format!(
                    "MPPI {}, PD {}",
                    mrad(m.roll.rmse_rad),
                    mrad(p.roll.rmse_rad)
                ),
            })
        },
        cause_ideal: "The PD follows the reference's own velocity (q_dot^d in Eq. 9), MPPI's control cost pulls toward zero velocity; a PD that tracks worse has likely been tuned too soft.",
        cause_hardware: "The PD follows the reference's own velocity (q_dot^d in Eq. 9), MPPI's control cost pulls toward zero velocity; a PD that tracks worse has likely been tuned too soft for a moving reference.",
    },
    ClaimDef {
        id: "sine_mppi_limits",
        figure: "Fig. 7",
        claim: "MPPI respects the limits that clip the sine",
        paper: "respects them (lambda = 1)",
        rule: || format!("MPPI's largest violation < {}", mrad(VIOLATION_BOUND_RAD)),
        decide: |t| respects(t, "sine", "mppi"),
        cause_ideal: "MPPI's rollouts start from psi^d and model the motors as following it exactly (Eq. 5): the actuator PD's lag behind psi^d, the bus delay and the backlash are not in that model, and the 3 ms horizon sees little of them.",
        cause_hardware: "MPPI's rollouts start from psi^d and model the motors as following it exactly (Eq. 5): the actuator PD's lag behind psi^d, the bus delay and the backlash are not in that model, and the 3 ms horizon sees little of them. On this robot the actuator PD must be soft, so that lag is large.",
    },
    ClaimDef {
        id: "sine_mppi_tracks",
        figure: "Fig. 7",
        claim: "MPPI tracks the clipped sine",
        paper: "\"tracks the sine wave trajectory well\" (no number)",
        rule: || {
            format!(
                "MPPI's RMSE against the reference clipped to the limits < {} ({:.0}% of the {} rad amplitude)",
                mrad(SINE_TRACKING_FRACTION * SINE_AMPLITUDE_RAD),
                SINE_TRACKING_FRACTION * 100.0,
                SINE_AMPLITUDE_RAD
            )
        },
        decide: |t| {
            let v = get(t, "sine", "mppi")?.rmse_feasible_rad;
            Some(Verdict {
                holds: v < SINE_TRACKING_FRACTION * SINE_AMPLITUDE_RAD,
                numbers: format!("MPPI {}", mrad(v)),
            })
        },
        cause_ideal: "As for the spline: Eq. (3)'s control cost lags the sine's 0.8 rad/s peaks, and lambda = 1 leaves vibration at the limits; `velocity_feedforward` (`sine_feedforward`) removes the lag.",
        cause_hardware: "As for the spline: Eq. (3)'s control cost lags the sine's 0.8 rad/s peaks, and lambda = 1 leaves vibration at the limits; the robot's encoder counts, friction and delay add to it.",
    },
];

/// Every claim of [`CLAIMS`] decided on the ideal metrics and, if given, the hardware ones and
/// those of the hardware gains on the ideal plant.
pub fn decide(
    ideal: &ScenarioMetrics,
    hardware: Option<&ScenarioMetrics>,
    hardware_gains_on_ideal_plant: Option<&ScenarioMetrics>,
) -> Vec<Claim> {
    CLAIMS
        .iter()
        .map(|c| Claim {
            id: c.id,
            figure: c.figure,
            claim: c.claim,
            paper: c.paper,
            rule: (c.rule)(),
            ideal: (c.decide)(ideal),
            hardware: hardware.and_then(|h| (c.decide)(h)),
            hardware_gains_on_ideal_plant: hardware_gains_on_ideal_plant
                .and_then(|h| (c.decide)(h)),
            cause_ideal: c.cause_ideal,
            cause_hardware: c.cause_hardware,
        })
        .collect()
}

/// The verdict as the tables write it.
pub fn verdict_text(v: Option<&Verdict>) -> String {
    match v {
        Some(v) if v.holds => format!("holds ({})", v.numbers),
        Some(v) => format!("**does not hold** ({})", v.numbers),
        None => "-".into(),
    }
}

/// One metric of the side-by-side table.
struct Metric {
    label: &'static str,
    /// The value, in the table's unit.
    value: fn(&RunMetrics) -> Cell,
}

enum Cell {
    Number(f64),
    Never,
    Absent,
}

fn settling_cell(m: &RunMetrics) -> Cell {
    match (m.settling_time_s, m.overshoot_rad) {
        (Some(v), _) => Cell::Number(v),
        (None, Some(_)) => Cell::Never,
        (None, None) => Cell::Absent,
    }
}

const METRICS: &[Metric] = &[
    Metric {
        label: "settling [s]",
        value: settling_cell,
    },
    Metric {
        label: "overshoot [mrad]",
        value: |m| {
            m.overshoot_rad
                .map_or(Cell::Absent, |v| Cell::Number(v * 1e3))
        },
    },
    Metric {
        label: "steady state [mrad]",
        value: |m| Cell::Number(m.steady_state_error_rad * 1e3),
    },
    Metric {
        label: "roll steady state [mrad]",
        value: |m| Cell::Number(m.roll.steady_state_error_rad * 1e3),
    },
    Metric {
        label: "RMSE [mrad]",
        value: |m| Cell::Number(m.rmse_rad * 1e3),
    },
    Metric {
        label: "roll RMSE [mrad]",
        value: |m| Cell::Number(m.roll.rmse_rad * 1e3),
    },
    Metric {
        label: "RMSE vs clipped ref. [mrad]",
        value: |m| Cell::Number(m.rmse_feasible_rad * 1e3),
    },
    Metric {
        label: "max violation [mrad]",
        value: |m| Cell::Number(m.max_violation_rad * 1e3),
    },
];

/// What the paper reports for (scenario, controller, metric label), as text.
pub fn paper_value(scenario: &str, controller: &str, metric: &str) -> Option<String> {
    let ms = |v: f64| format!("{:.2}", v);
    let mr = |v: f64| format!("{:.2}", v * 1e3);
    Some(match (scenario, controller, metric) {
        ("step", "mppi", "settling [s]") => ms(paper::STEP_MPPI_SETTLING_S),
        ("step", "mppi", "overshoot [mrad]") => "not much".into(),
        ("step", "mppi", "roll steady state [mrad]") => mr(paper::MPPI_ROLL_STEADY_RAD),
        ("step", "pd", "settling [s]") => ms(paper::STEP_PD_SETTLING_S),
        ("step", "pd", "overshoot [mrad]") => {
            format!("{} (pitch)", mr(paper::STEP_PD_OVERSHOOT_RAD))
        }
        ("step", "pd", "roll steady state [mrad]") => mr(paper::PD_ROLL_STEADY_RAD),
        ("step_limit_above", "mppi", "settling [s]") => ms(paper::LIMIT_ABOVE_MPPI_SETTLING_S),
        ("step_limit_above", "mppi", "overshoot [mrad]") => {
            format!("~{} (pitch)", mr(paper::LIMIT_ABOVE_MPPI_OVERSHOOT_RAD))
        }
        ("step_limit_above", "pd", "settling [s]") => ms(paper::LIMIT_ABOVE_PD_SETTLING_S),
        ("step_limit_above", "pd", "overshoot [mrad]") => {
            format!("~{} (pitch)", mr(paper::LIMIT_ABOVE_PD_OVERSHOOT_RAD))
        }
        ("step_limit_above" | "step_limit_below" | "sine", "mppi", "max violation [mrad]") => {
            "0 (respects)".into()
        }
        ("step_limit_above" | "step_limit_below", "pd", "max violation [mrad]") => {
            "> 0 (crosses)".into()
        }
        ("spline", "mppi", "roll RMSE [mrad]") => mr(paper::SPLINE_MPPI_ROLL_RMSE_RAD),
        ("spline", "pd", "roll RMSE [mrad]") => mr(paper::SPLINE_PD_ROLL_RMSE_RAD),
        _ => return None,
    })
}

fn cell(m: Option<&RunMetrics>, metric: &Metric) -> String {
    let Some(m) = m else { return "-".into() };
    match (metric.value)(m) {
        Cell::Number(v) => format!("{v:.3}"),
        Cell::Never => "never".into(),
        Cell::Absent => "-".into(),
    }
}

/// The side-by-side table: per paper scenario and metric, MPPI and PD on the ideal plant, on
/// the hardware profile and in the paper.
pub fn side_by_side_markdown(
    ideal: &ScenarioMetrics,
    hardware: Option<&ScenarioMetrics>,
) -> String {
    let mut s = String::from(
        "| scenario | metric | MPPI ideal | MPPI hardware | MPPI paper | PD ideal | PD hardware | PD paper |\n|---|---|---|---|---|---|---|---|\n",
    );
    for scenario in paper::SCENARIOS {
        for metric in METRICS {
            let mut row = format!("| {scenario} | {} |", metric.label);
            for controller in ["mppi", "pd"] {
                let i = cell(get(ideal, scenario, controller), metric);
                let h = hardware.map_or_else(
                    || "-".to_string(),
                    |h| cell(get(h, scenario, controller), metric),
                );
                let p =
                    paper_value(scenario, controller, metric.label).unwrap_or_else(|| "-".into());
                row.push_str(&format!(" {i} | {h} | {p} |"));
            }
            s.push_str(&row);
            s.push('\n');
        }
    }
    s
}

/// The claims table: per claim, the paper, the rule and the verdict on each profile, and
/// with the hardware gains on the ideal plant.
pub fn claims_markdown(claims: &[Claim]) -> String {
    let mut s = String::from(
        "| figure | claim | paper | rule | ideal plant | hardware profile | hardware gains, ideal plant |\n|---|---|---|---|---|---|---|\n",
    );
    for c in claims {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            c.figure,
            c.claim,
            c.paper,
            c.rule,
            verdict_text(c.ideal.as_ref()),
            verdict_text(c.hardware.as_ref()),
            verdict_text(c.hardware_gains_on_ideal_plant.as_ref())
        ));
    }
    s
}

/// Where a claim does not hold, the likely cause: on the ideal plant the claim's own note; under
/// the hardware profile first whether the gains or the robot's other effects make it fail
/// (decided from the run of the hardware gains on the ideal plant), then the claim's note.
pub fn causes_markdown(claims: &[Claim]) -> String {
    let mut s = String::new();
    for c in claims {
        if let Some(v) = c.ideal.as_ref().filter(|v| !v.holds) {
            s.push_str(&format!(
                "- **{}, {}, ideal plant** ({}): {}\n",
                c.figure, c.claim, v.numbers, c.cause_ideal
            ));
        }
        if let Some(v) = c.hardware.as_ref().filter(|v| !v.holds) {
            let who = match &c.hardware_gains_on_ideal_plant {
                Some(g) if g.holds => format!(
                    "the robot's effects, not its gains: with the same gains the ideal plant passes ({})",
                    g.numbers
                ),
                Some(g) => format!(
                    "the gains this robot needs: with the same gains the ideal plant fails too ({})",
                    g.numbers
                ),
                None => "not separated (no run of these gains on the ideal plant)".into(),
            };
            s.push_str(&format!(
                "- **{}, {}, hardware profile** ({}): {who}. {}\n",
                c.figure, c.claim, v.numbers, c.cause_hardware
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Metrics where every claim holds: MPPI settles first, overshoots less, stays inside the
    /// limits; PD overshoots 40 mrad, settles in 0.2 s and crosses the limits.
    fn paper_like() -> ScenarioMetrics {
        let mut t = ScenarioMetrics::new();
        for name in paper::SCENARIOS {
            let mut mppi = RunMetrics {
                settling_time_s: Some(0.1),
                overshoot_rad: Some(0.005),
                ..RunMetrics::default()
            };
            mppi.roll.steady_state_error_rad = 0.0002;
            mppi.roll.rmse_rad = 0.0015;
            mppi.rmse_feasible_rad = 0.004;
            let mut pd = RunMetrics {
                settling_time_s: Some(0.2),
                overshoot_rad: Some(0.04),
                max_violation_rad: 0.03,
                ..RunMetrics::default()
            };
            pd.roll.steady_state_error_rad = 0.001;
            pd.roll.rmse_rad = 0.0003;
            t.insert(
                name.to_string(),
                BTreeMap::from([("mppi".to_string(), mppi), ("pd".to_string(), pd)]),
            );
        }
        t
    }

    #[test]
    fn a_claim_over_seeds_counts_the_seeds_it_holds_on_and_names_the_exception() {
        let committed = paper_like();
        let mppi = |overshoot: f64| RunMetrics {
            overshoot_rad: Some(overshoot),
            ..committed["step"]["mppi"].clone()
        };
        // MPPI's step under three seeds: the third overshoots more than the PD's 40 mrad.
        let seeds = BTreeMap::from([(
            "step".to_string(),
            BTreeMap::from([(
                "mppi".to_string(),
                vec![mppi(0.005), mppi(0.006), mppi(0.05)],
            )]),
        )]);
        let over = over_seeds(&committed, &seeds);
        let ids: Vec<&str> = CLAIMS.iter().map(|c| c.id).collect();
        let at = |id: &str| &over[ids.iter().position(|i| *i == id).unwrap()];
        let o = at("step_overshoot");
        assert_eq!((o.seeds, o.holds), (3, Some(2)));
        let (i, numbers) = o.exception.as_ref().unwrap();
        assert_eq!(*i, 2);
        assert!(numbers.contains("50.00 mrad"), "{numbers}");
        assert_eq!(
            o.text(),
            format!("holds on 2 of 3; not on seed s+2: {numbers}")
        );
        // A claim no seed moves holds on every seed, without an exception.
        let pd = at("pd_overshoot");
        assert_eq!((pd.holds, pd.exception.clone()), (Some(3), None));
        // No spreads: the committed seed alone.
        assert!(
            over_seeds(&committed, &BTreeMap::new())
                .iter()
                .all(|o| o.seeds == 1)
        );
    }

    fn verdict<'a>(claims: &'a [Claim], id: &str) -> &'a Verdict {
        claims
            .iter()
            .find(|c| c.id == id)
            .and_then(|c| c.ideal.as_ref())
            .unwrap_or_else(|| panic!("no verdict for {id}"))
    }

    #[test]
    fn every_claim_holds_on_paper_like_numbers() {
        let claims = decide(&paper_like(), None, None);
        assert_eq!(claims.len(), CLAIMS.len());
        for c in &claims {
            let v = c.ideal.as_ref().unwrap();
            assert!(v.holds, "{}: {}", c.id, v.numbers);
            assert!(c.hardware.is_none());
        }
        let md = claims_markdown(&claims);
        assert!(!md.contains("does not hold"), "{md}");
    }

    #[test]
    fn each_rule_turns_on_its_own_numbers() {
        let mut t = paper_like();
        let edit = |t: &mut ScenarioMetrics, s: &str, c: &str, f: &dyn Fn(&mut RunMetrics)| {
            f(t.get_mut(s).unwrap().get_mut(c).unwrap());
        };
        // An MPPI that never settles is not faster than a PD that does.
        edit(&mut t, "step", "mppi", &|r| r.settling_time_s = None);
        edit(&mut t, "step", "pd", &|r| r.overshoot_rad = Some(0.005)); // 5 mrad: not tens
        edit(&mut t, "step_limit_above", "pd", &|r| {
            r.max_violation_rad = 0.0005
        });
        edit(&mut t, "step_limit_below", "mppi", &|r| {
            r.max_violation_rad = 0.006
        });
        edit(&mut t, "spline", "mppi", &|r| r.roll.rmse_rad = 0.0025);
        edit(&mut t, "sine", "mppi", &|r| r.rmse_feasible_rad = 0.0125);
        let hardware = paper_like();
        let claims = decide(&t, Some(&hardware), None);
        for id in [
            "step_settling",
            "pd_overshoot",
            "limit_above_pd",
            "limit_below_mppi",
            "spline_mppi",
            "sine_mppi_tracks",
        ] {
            assert!(!verdict(&claims, id).holds, "{id} should fail");
        }
        // 5 mrad (MPPI) vs 5 mrad (PD): not less.
        assert!(!verdict(&claims, "step_overshoot").holds);
        for id in [
            "pd_settling",
            "steady_state",
            "mppi_steady_state",
            "limit_above_settling",
            "limit_above_overshoot",
            "limit_above_mppi",
            "limit_below_pd",
            "spline_pd",
            "sine_mppi_limits",
        ] {
            assert!(verdict(&claims, id).holds, "{id} should hold");
        }
        assert_eq!(
            verdict(&claims, "step_settling").numbers,
            "MPPI never, PD 0.200 s"
        );
        // The hardware column is decided on its own numbers.
        assert!(claims.iter().all(|c| c.hardware.as_ref().unwrap().holds));
        let md = claims_markdown(&claims);
        assert_eq!(md.matches("**does not hold**").count(), 7, "{md}");
    }

    #[test]
    fn a_missing_run_gives_no_verdict_and_the_table_says_so() {
        let mut t = paper_like();
        t.remove("sine");
        let claims = decide(&t, None, None);
        let sine: Vec<&Claim> = claims.iter().filter(|c| c.figure == "Fig. 7").collect();
        assert_eq!(sine.len(), 2);
        assert!(sine.iter().all(|c| c.ideal.is_none()));
        let table = side_by_side_markdown(&t, None);
        let row = table
            .lines()
            .find(|l| l.starts_with("| sine | max violation"))
            .unwrap();
        assert_eq!(
            row,
            "| sine | max violation [mrad] | - | - | 0 (respects) | - | - | - |"
        );
        let row = table
            .lines()
            .find(|l| l.starts_with("| step | settling"))
            .unwrap();
        assert_eq!(
            row,
            "| step | settling [s] | 0.100 | - | 0.10 | 0.200 | - | 0.22 |"
        );
    }

    #[test]
    fn pd_settling_is_about_0_2_s_only_within_the_factor() {
        for (v, holds) in [
            (Some(0.034), false),
            (Some(0.11), true),
            (Some(0.44), true),
            (Some(0.5), false),
            (None, false),
        ] {
            let mut t = paper_like();
            t.get_mut("step")
                .unwrap()
                .get_mut("pd")
                .unwrap()
                .settling_time_s = v;
            assert_eq!(
                verdict(&decide(&t, None, None), "pd_settling").holds,
                holds,
                "{v:?}"
            );
        }
    }
}

/// One claim decided on each seed of a spread.
#[derive(Debug, Clone, PartialEq)]
pub struct OverSeeds {
    /// Seeds decided on.
    pub seeds: usize,
    /// On how many it holds (None: a run is missing on some seed).
    pub holds: Option<usize>,
    /// The first seed (by position, 0 the committed one) on which it goes the other way
    /// from the majority, with that seed's numbers.
    pub exception: Option<(usize, String)>,
}

impl OverSeeds {
    /// The table cell: "holds on k of n", and the first exception's numbers.
    pub fn text(&self) -> String {
        let Some(k) = self.holds else {
            return "-".into();
        };
        let mut s = format!("holds on {k} of {}", self.seeds);
        if let Some((i, numbers)) = &self.exception {
            s.push_str(&format!("; not on seed s+{i}: {numbers}"));
        }
        s
    }
}

/// Each claim of [`decide`] on the ideal plant, decided again on every seed of the spreads in
/// `seed_metrics`: the committed metrics of `scenarios`, with each seeded controller's
/// replaced by its run under that seed. In [`decide`]'s claim order.
pub fn over_seeds(
    scenarios: &ScenarioMetrics,
    seed_metrics: &BTreeMap<String, BTreeMap<String, Vec<RunMetrics>>>,
) -> Vec<OverSeeds> {
    let paper = paper::scenarios_of(scenarios);
    let n = seed_metrics
        .values()
        .flat_map(|per| per.values().map(Vec::len))
        .min()
        .unwrap_or(1);
    let per_seed: Vec<Vec<Claim>> = (0..n)
        .map(|k| {
            let mut seeded = paper.clone();
            for (scenario, per) in seed_metrics {
                if let Some(runs) = seeded.get_mut(scenario) {
                    for (controller, m) in per {
                        runs.insert(controller.clone(), m[k].clone());
                    }
                }
            }
            decide(&seeded, None, None)
        })
        .collect();
    let claims = per_seed.first().map_or(0, Vec::len);
    (0..claims)
        .map(|c| {
            let verdicts: Option<Vec<&Verdict>> =
                per_seed.iter().map(|cl| cl[c].ideal.as_ref()).collect();
            let Some(verdicts) = verdicts else {
                return OverSeeds {
                    seeds: n,
                    holds: None,
                    exception: None,
                };
            };
            let holds = verdicts.iter().filter(|v| v.holds).count();
            let majority = 2 * holds >= n;
            let exception = verdicts
                .iter()
                .position(|v| v.holds != majority)
                .map(|i| (i, verdicts[i].numbers.clone()));
            OverSeeds {
                seeds: n,
                holds: Some(holds),
                exception,
            }
        })
        .collect()
}

/// The claims' part of `reproduce` ([`Study`]): decided on the scenarios' and the hardware
/// profile's metrics. The hardware section of the summary writes them beside its own; where
/// no hardware part ran (another robot's shortened set) this part writes the ideal plant's
/// verdicts in a section of its own.
#[derive(Debug, Default)]
pub struct Part(pub Vec<Claim>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "claims"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let shared = &ctx.shared;
        self.0 = decide(
            &paper::scenarios_of(&shared.scenarios),
            shared.hardware_scenarios.as_ref(),
            shared.hardware_gains_on_ideal_plant.as_ref(),
        );
        ctx.shared.claims = self.0.clone();
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, ctx: &Context<'_>) -> Option<String> {
        if ctx.shared.hardware_scenarios.is_some() {
            return None;
        }
        let over = over_seeds(&ctx.shared.scenarios, &ctx.shared.seed_metrics);
        let n = over.first().map_or(1, |o| o.seeds);
        let mut s = format!(
            "\n## The paper's claims on this robot\n\nEach decided by code from the runs above \
             (`src/study/claims.rs`), with the same rules as for today's ankle: on the committed \
             seed s, and again on each of the {n} seeds s, s+1, ... of the figures' bands (the \
             seeded controllers run again, MPPI; the others draw nothing and run once). \
             Where a seed goes the other way from the most, the first such seed's numbers are \
             given.\n\n\
             | figure | claim | paper | rule | verdict (committed seed) | over {n} seeds |\n\
             |---|---|---|---|---|---|\n",
        );
        for (c, o) in self.0.iter().zip(&over) {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                c.figure,
                c.claim,
                c.paper,
                c.rule,
                verdict_text(c.ideal.as_ref()),
                o.text()
            ));
        }
        Some(s)
    }
}
