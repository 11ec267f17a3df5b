//! Metrics of a closed-loop run: step response, tracking, constraints, compute time.
//!
//! All joint metrics use the true joint angles from the simulator (evaluation only).
//! - settling time: from the event (the step, or the start of the spline) until the joint
//!   enters and stays within a band of 2% of the step size around the final value (at least
//!   1 mrad, so a tiny step does not ask for sub-encoder precision);
//! - overshoot: how far the joint goes past the final value in the direction of the step;
//! - steady-state error: RMS error over the last second of the run;
//! - tracking RMSE: RMS error from the event to the end;
//! - limit violation: the largest distance outside the joint limits, and the time spent there;
//! - against the feasible target (the reference clipped to the joint limits, the best any
//!   controller that respects them can do): settling to it (from when the reference comes to
//!   rest: the step, a spline's last knot), overshoot past it, the steady-state error against
//!   it; and the violation split into its three kinds: peak (the largest, a transient on
//!   arrival), standing (its mean over the last second: an offset held at the limit) and
//!   oscillation (its RMS about that mean over the last second: a limit cycle);
//! - compute time: mean, median, p99 and max per tick, ticks over 1 ms, and timeouts;
//! - health: the ticks the controller ran a fallback instead of its own law, per kind, and
//!   the saturated ticks; a run whose controller fell back on more than
//!   [`DEGRADED_SHARE`] of its ticks is `degraded`: its numbers measure the fallback.

use nalgebra::Vector2;
use serde::Serialize;

use crate::control::JointLimits;
use crate::math::stats::{quantile, rms};
use crate::sim::reference::Reference;
use crate::sim::trace::{FallbackCounts, Trace};

/// Width of the settling band, as a fraction of the step size.
pub const SETTLING_BAND: f64 = 0.02;
/// The smallest settling band, rad.
pub const MIN_SETTLING_BAND_RAD: f64 = 1e-3;
/// Window at the end of the run for the steady-state error, s.
pub const STEADY_WINDOW_S: f64 = 1.0;

/// Where the steady-state window of a run ending at `end` starts: [`STEADY_WINDOW_S`] before
/// the end, but never before the reference comes to rest (the step, a spline's last knot; a
/// sine's start), so a short run's window holds no time before the event. When the run ends
/// less than [`STEADY_WINDOW_S`] after the rest, the window is shorter and holds the
/// transient: `run` says so.
pub fn steady_window_start(end: f64, reference: &Reference) -> f64 {
    let rest = reference
        .rest_time()
        .unwrap_or_else(|| reference.event_time());
    (end - STEADY_WINDOW_S).max(rest)
}
/// The compute budget of one 1 kHz tick, s: the paper's 0.85 ms MPPI timeout, leaving the
/// rest of the millisecond to the bus and the drive (MPPI's default `deadline_s`).
pub const TICK_BUDGET_S: f64 = 0.00085;

/// The largest share of a run's ticks its controller may spend on a fallback of its own
/// making ([`FallbackCounts::controller`]) and still count as measured (`ok`): 1 %, 20 ticks
/// of a 2 s run. Past it the run is `degraded`: the numbers are the fallback's (a PD, a held
/// plan), not the controller's, and a sweep never names it best. Lost readings are left
/// out: they are the sensor's, and a fault scenario injects them on purpose.
pub const DEGRADED_SHARE: f64 = 0.01;

/// Whether a run's numbers are its controller's own.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// The controller ran its own law on all but at most [`DEGRADED_SHARE`] of the ticks.
    #[default]
    Ok,
    /// It fell back on more ticks than that.
    Degraded,
}

/// How a run's controller fared tick by tick: what it fell back on, how often the motors
/// saturated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Health {
    /// `ok` or `degraded` ([`DEGRADED_SHARE`]).
    pub status: RunStatus,
    /// Ticks of the run.
    pub ticks: usize,
    /// Ticks on any fallback.
    pub fallback_ticks: usize,
    /// Of them, per kind.
    pub fallbacks: FallbackCounts,
    /// Ticks on which a motor's torque was cut at a limit (the model's `ctrlrange` or the
    /// robot's torque-speed line).
    pub saturated_ticks: usize,
}

impl Health {
    /// The health of a run from its trace.
    pub fn of(trace: &Trace) -> Self {
        let ticks = trace.len();
        let f = trace.fallbacks;
        let status = if f.controller() as f64 > DEGRADED_SHARE * ticks as f64 {
            RunStatus::Degraded
        } else {
            RunStatus::Ok
        };
        Self {
            status,
            ticks,
            fallback_ticks: f.total(),
            fallbacks: f,
            saturated_ticks: trace.saturated.iter().filter(|&&s| s).count(),
        }
    }

    /// Whether the run is degraded.
    pub fn degraded(&self) -> bool {
        self.status == RunStatus::Degraded
    }

    /// Why a run is degraded, in words ("862 of 1000 ticks on a fallback: 862 with no finite
    /// rollout"); None when it is not.
    pub fn reason(&self) -> Option<String> {
        if !self.degraded() {
            return None;
        }
        let f = &self.fallbacks;
        let kinds: Vec<String> = [
            (f.no_finite_rollout, "with no finite rollout"),
            (f.solver_failed, "with a failed solve"),
            (f.outside_workspace, "outside the mapping's workspace"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
        Some(format!(
            "{} of {} ticks on a fallback: {}",
            f.controller(),
            self.ticks,
            kinds.join(", ")
        ))
    }
}

/// Metrics of one joint.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct JointMetrics {
    /// Time from the event to settling within the band, s (None: never settles, or no step).
    pub settling_time_s: Option<f64>,
    /// Largest excursion past the final value in the direction of the step, rad (>= 0).
    pub overshoot_rad: Option<f64>,
    /// RMS error over the last second, rad.
    pub steady_state_error_rad: f64,
    /// RMS tracking error from the event to the end, rad.
    pub rmse_rad: f64,
    /// Largest |error| from the event to the end, rad.
    pub max_error_rad: f64,
    /// RMS error from the event to the end against the reference clipped to the joint limits
    /// (the best any controller that respects them can do), rad; equals `rmse_rad` without
    /// limits.
    pub rmse_feasible_rad: f64,
    /// Largest distance beyond a joint limit, rad (0 when inside or without limits): the
    /// peak violation.
    pub max_violation_rad: f64,
    /// Time spent beyond a limit, s.
    pub time_beyond_limit_s: f64,
    /// Time from the reference's rest (the step; a spline's last knot) until the joint stays
    /// within the settling band of the final target clipped to the limits, s (None: never
    /// settles, or no step). Equals `settling_time_s` for a step within the limits.
    pub settling_feasible_s: Option<f64>,
    /// Largest excursion past the clipped final target, in the step's direction, after the
    /// reference's rest, rad (None without a step).
    pub overshoot_feasible_rad: Option<f64>,
    /// RMS error over the last second against the reference clipped to the limits, rad.
    pub steady_state_feasible_rad: f64,
    /// Mean distance beyond a limit over the last second, rad: a standing violation.
    pub violation_standing_rad: f64,
    /// RMS of the distance beyond a limit about its mean over the last second, rad: an
    /// oscillating one.
    pub violation_oscillation_rad: f64,
}

/// What the faults did to one controller's run ([`crate::sim::fault_metrics`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultMetrics {
    /// The faults, in words.
    pub faults: Vec<String>,
    /// Largest limit violation in the [`crate::sim::fault_metrics::PRE_FAULT_WINDOW_S`] before
    /// the first fault's start, rad.
    pub violation_before_rad: f64,
    /// Largest limit violation from the first fault's start to the end, rad.
    pub violation_after_rad: f64,
    /// Largest distance from the pre-fault pose from the fault's start on, rad.
    pub max_deviation_rad: f64,
    /// The band of the recovery, rad.
    pub band_rad: f64,
    /// From the last fault's end until back within the band for good, s (None: never).
    pub recovery_s: Option<f64>,
    /// Ticks the controller ran a fallback (a held or lost reading, a mapping that failed).
    pub fallback_ticks: usize,
}

/// Metrics of one controller on one scenario.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct RunMetrics {
    /// Largest settling time over the two joints, s (None if either never settles).
    pub settling_time_s: Option<f64>,
    /// Largest overshoot over the two joints, rad.
    pub overshoot_rad: Option<f64>,
    /// Largest steady-state error over the two joints, rad.
    pub steady_state_error_rad: f64,
    /// Largest tracking RMSE over the two joints, rad.
    pub rmse_rad: f64,
    /// Largest RMSE against the reference clipped to the limits, rad.
    pub rmse_feasible_rad: f64,
    /// Largest limit violation over both joints, rad.
    pub max_violation_rad: f64,
    /// Time with either joint beyond a limit, s.
    pub time_beyond_limit_s: f64,
    /// Largest settling time to the clipped target over the two joints, s (None if either
    /// steps and never settles).
    pub settling_feasible_s: Option<f64>,
    /// Largest overshoot past the clipped target over the two joints, rad.
    pub overshoot_feasible_rad: Option<f64>,
    /// Largest steady-state error against the clipped reference over the two joints, rad.
    pub steady_state_feasible_rad: f64,
    /// Largest standing violation over the two joints, rad.
    pub violation_standing_rad: f64,
    /// Largest oscillating violation over the two joints, rad.
    pub violation_oscillation_rad: f64,
    /// Mean compute time per tick, ms.
    pub compute_ms_mean: f64,
    /// Median compute time per tick, ms.
    pub compute_ms_median: f64,
    /// 99th percentile of compute time per tick, ms.
    pub compute_ms_p99: f64,
    /// Largest compute time of a tick, ms.
    pub compute_ms_max: f64,
    /// Ticks that took longer than 1 ms.
    pub ticks_over_1ms: usize,
    /// Ticks whose compute time exceeded the paper's 0.85 ms budget ([`TICK_BUDGET_S`]): in
    /// an offline run, where no deadline is enforced, the ticks an enforced deadline would
    /// have cut short. Measured, so it depends on the machine and its load.
    pub ticks_over_budget: usize,
    /// Ticks that hit the controller's deadline (only when the deadline is enforced).
    pub timeouts: usize,
    /// Largest loop-closure error of the plant during the run, m.
    pub loop_closure_error_m: f64,
    /// What the controller fell back on, and whether the run is `degraded`.
    pub health: Health,
    /// Per joint.
    pub pitch: JointMetrics,
    /// Per joint.
    pub roll: JointMetrics,
    /// What the scenario's faults did ([`crate::sim::fault_metrics`]); absent without faults.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultMetrics>,
}

fn joint_metrics(
    trace: &Trace,
    k: usize,
    reference: &Reference,
    limits: Option<&JointLimits>,
) -> JointMetrics {
    let t = &trace.t;
    let dt = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
    let event = reference.event_time();
    let end = t.last().copied().unwrap_or(0.0);
    let err = |i: usize| trace.q_true[i][k] - trace.q_desired[i][k];
    let after: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= event).collect();
    let rmse_rad = rms(after.iter().map(|&i| err(i)));
    let max_error_rad = after.iter().map(|&i| err(i).abs()).fold(0.0, f64::max);
    let feasible = |i: usize| {
        let d = trace.q_desired[i][k];
        let d = limits.map_or(d, |l| d.clamp(l.lower()[k], l.upper()[k]));
        trace.q_true[i][k] - d
    };
    let rmse_feasible_rad = rms(after.iter().map(|&i| feasible(i)));
    let from = steady_window_start(end, reference);
    let steady: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= from).collect();
    let steady_state_error_rad = rms(steady.iter().map(|&i| err(i)));

    let (mut settling_time_s, mut overshoot_rad) = (None, None);
    if let Some((before, target)) = reference.step_values() {
        let size = target[k] - before[k];
        if size.abs() > 0.0 {
            let band = (SETTLING_BAND * size.abs()).max(MIN_SETTLING_BAND_RAD);
            // The last instant outside the band; settled from the next sample on.
            let last_out = after
                .iter()
                .rev()
                .find(|&&i| (trace.q_true[i][k] - target[k]).abs() > band);
            settling_time_s = match last_out {
                None => Some(0.0),
                Some(&i) if i + 1 < t.len() => Some(t[i + 1] - event),
                Some(_) => None,
            };
            let past = after
                .iter()
                .map(|&i| (trace.q_true[i][k] - target[k]) * size.signum())
                .fold(0.0, f64::max);
            overshoot_rad = Some(past);
        }
    }

    let (mut max_violation_rad, mut beyond) = (0.0_f64, 0usize);
    let (mut violation_standing_rad, mut violation_oscillation_rad) = (0.0, 0.0);
    if let Some(l) = limits {
        let violation = |q: &[f64; 2]| (l.lower()[k] - q[k]).max(q[k] - l.upper()[k]).max(0.0);
        for q in &trace.q_true {
            let v = violation(q);
            if v > 0.0 {
                beyond += 1;
            }
            max_violation_rad = max_violation_rad.max(v);
        }
        if !steady.is_empty() {
            let mean = steady
                .iter()
                .map(|&i| violation(&trace.q_true[i]))
                .sum::<f64>()
                / steady.len() as f64;
            violation_standing_rad = mean;
            violation_oscillation_rad =
                rms(steady.iter().map(|&i| violation(&trace.q_true[i]) - mean));
        }
    }
    let steady_state_feasible_rad = rms(steady.iter().map(|&i| feasible(i)));

    // Against the final target clipped to the limits, from the reference's rest.
    let (mut settling_feasible_s, mut overshoot_feasible_rad) = (None, None);
    if let (Some((before, target)), Some(rest)) = (reference.step_values(), reference.rest_time()) {
        let clip = |v: f64| limits.map_or(v, |l| v.clamp(l.lower()[k], l.upper()[k]));
        let (before, goal) = (before[k], clip(target[k]));
        let size = target[k] - before;
        if size.abs() > 0.0 {
            let band = (SETTLING_BAND * (goal - before).abs()).max(MIN_SETTLING_BAND_RAD);
            let from: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= rest).collect();
            let last_out = from
                .iter()
                .rev()
                .find(|&&i| (trace.q_true[i][k] - goal).abs() > band);
            settling_feasible_s = match last_out {
                None => Some(0.0),
                Some(&i) if i + 1 < t.len() => Some(t[i + 1] - rest),
                Some(_) => None,
            };
            overshoot_feasible_rad = Some(
                from.iter()
                    .map(|&i| (trace.q_true[i][k] - goal) * size.signum())
                    .fold(0.0, f64::max),
            );
        }
    }
    JointMetrics {
        settling_feasible_s,
        overshoot_feasible_rad,
        steady_state_feasible_rad,
        violation_standing_rad,
        violation_oscillation_rad,
        settling_time_s,
        overshoot_rad,
        steady_state_error_rad,
        rmse_rad,
        max_error_rad,
        rmse_feasible_rad,
        max_violation_rad,
        time_beyond_limit_s: beyond as f64 * dt,
    }
}

fn max_opt(a: Option<f64>, b: Option<f64>, either_none_is_none: bool) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (Some(x), None) | (None, Some(x)) if !either_none_is_none => Some(x),
        _ => None,
    }
}

/// RMS error over the last [`STEADY_WINDOW_S`] against the reference clipped to the limits
/// (the best a controller that respects them can hold), the larger of the two joints, rad.
/// Without limits it is the steady-state error.
pub fn steady_state_error_feasible(
    trace: &Trace,
    reference: &Reference,
    limits: Option<&JointLimits>,
) -> f64 {
    let t = &trace.t;
    let end = t.last().copied().unwrap_or(0.0);
    let from = steady_window_start(end, reference);
    (0..2)
        .map(|k| {
            rms((0..t.len()).filter(|&i| t[i] >= from).map(|i| {
                let d = trace.q_desired[i][k];
                let d = limits.map_or(d, |l| d.clamp(l.lower()[k], l.upper()[k]));
                trace.q_true[i][k] - d
            }))
        })
        .fold(0.0, f64::max)
}

/// Computes every metric of a run.
pub fn evaluate(trace: &Trace, reference: &Reference, limits: Option<&JointLimits>) -> RunMetrics {
    let pitch = joint_metrics(trace, 0, reference, limits);
    let roll = joint_metrics(trace, 1, reference, limits);
    let mut sorted: Vec<f64> = trace.compute_s.iter().map(|s| s * 1e3).collect();
    sorted.sort_by(f64::total_cmp);
    let mean = if sorted.is_empty() {
        f64::NAN
    } else {
        sorted.iter().sum::<f64>() / sorted.len() as f64
    };
    let dt = if trace.t.len() > 1 {
        trace.t[1] - trace.t[0]
    } else {
        0.0
    };
    let beyond_either = match limits {
        Some(l) => trace
            .q_true
            .iter()
            .filter(|q| !l.contains(Vector2::from(**q)))
            .count(),
        None => 0,
    };
    // A joint without a step (equal start and target) has no settling time; the run's is the
    // other joint's. A joint that steps but never settles makes the run's None.
    let settles = |m: &JointMetrics| m.settling_time_s.is_some() || m.overshoot_rad.is_none();
    let settling_time_s = if settles(&pitch) && settles(&roll) {
        max_opt(pitch.settling_time_s, roll.settling_time_s, false)
    } else {
        None
    };
    RunMetrics {
        settling_time_s,
        overshoot_rad: max_opt(pitch.overshoot_rad, roll.overshoot_rad, false),
        steady_state_error_rad: pitch
            .steady_state_error_rad
            .max(roll.steady_state_error_rad),
        rmse_rad: pitch.rmse_rad.max(roll.rmse_rad),
        rmse_feasible_rad: pitch.rmse_feasible_rad.max(roll.rmse_feasible_rad),
        max_violation_rad: pitch.max_violation_rad.max(roll.max_violation_rad),
        time_beyond_limit_s: beyond_either as f64 * dt,
        settling_feasible_s: {
            let settles = |m: &JointMetrics| {
                m.settling_feasible_s.is_some() || m.overshoot_feasible_rad.is_none()
            };
            if settles(&pitch) && settles(&roll) {
                max_opt(pitch.settling_feasible_s, roll.settling_feasible_s, false)
            } else {
                None
            }
        },
        overshoot_feasible_rad: max_opt(
            pitch.overshoot_feasible_rad,
            roll.overshoot_feasible_rad,
            false,
        ),
        steady_state_feasible_rad: pitch
            .steady_state_feasible_rad
            .max(roll.steady_state_feasible_rad),
        violation_standing_rad: pitch
            .violation_standing_rad
            .max(roll.violation_standing_rad),
        violation_oscillation_rad: pitch
            .violation_oscillation_rad
            .max(roll.violation_oscillation_rad),
        compute_ms_mean: mean,
        compute_ms_median: quantile(&sorted, 0.5),
        compute_ms_p99: quantile(&sorted, 0.99),
        compute_ms_max: sorted.last().copied().unwrap_or(f64::NAN),
        ticks_over_1ms: sorted.iter().filter(|&&ms| ms > 1.0).count(),
        ticks_over_budget: sorted
            .iter()
            .filter(|&&ms| ms > TICK_BUDGET_S * 1e3)
            .count(),
        timeouts: trace.timed_out.iter().filter(|&&b| b).count(),
        loop_closure_error_m: trace.loop_closure_error_m,
        health: Health::of(trace),
        pitch,
        roll,
        faults: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::reference::ReferenceSpec;

    fn step_trace(response: impl Fn(f64) -> f64) -> (Trace, Reference) {
        let reference = Reference::new(ReferenceSpec::Step {
            start: [0.0, 0.0],
            target: [0.2, 0.0],
            time_s: 1.0,
        })
        .unwrap();
        let mut trace = Trace::with_capacity("test", 3000);
        for i in 0..3000 {
            let t = i as f64 * 0.001;
            let (q_d, _) = reference.at(t);
            trace.t.push(t);
            trace.q_desired.push(q_d.into());
            trace.q_true.push([response(t), 0.0]);
            trace.compute_s.push(1e-5 * (i % 10) as f64);
            trace.timed_out.push(false);
        }
        (trace, reference)
    }

    #[test]
    fn an_ideal_step_settles_at_once_without_overshoot() {
        let (trace, reference) = step_trace(|t| if t < 1.0 { 0.0 } else { 0.2 });
        let m = evaluate(&trace, &reference, None);
        assert_eq!(m.pitch.settling_time_s, Some(0.0));
        assert_eq!(m.pitch.overshoot_rad, Some(0.0));
        assert_eq!(m.settling_time_s, Some(0.0));
        assert!(m.pitch.steady_state_error_rad < 1e-15);
    }

    #[test]
    fn a_first_order_step_settles_after_four_time_constants() {
        // 0.2 (1 - exp(-(t-1)/tau)) enters the 2% band at tau ln(50) = 3.91 tau.
        let tau = 0.05;
        let (trace, reference) = step_trace(|t| {
            if t < 1.0 {
                0.0
            } else {
                0.2 * (1.0 - (-(t - 1.0) / tau).exp())
            }
        });
        let m = evaluate(&trace, &reference, None);
        let expected = tau * 50.0_f64.ln();
        assert!((m.pitch.settling_time_s.unwrap() - expected).abs() < 0.0015);
        assert_eq!(m.pitch.overshoot_rad, Some(0.0));
    }

    #[test]
    fn overshoot_and_violation_are_measured() {
        let (trace, reference) = step_trace(|t| {
            if t < 1.0 {
                0.0
            } else {
                0.2 + 0.05 * (-(t - 1.0) * 10.0).exp() * ((t - 1.0) * 30.0).sin()
            }
        });
        let limits = JointLimits::new(Vector2::new(-1.0, -1.0), Vector2::new(0.21, 1.0)).unwrap();
        let m = evaluate(&trace, &reference, Some(&limits));
        let o = m.pitch.overshoot_rad.unwrap();
        assert!(o > 0.03 && o < 0.05, "{o}");
        assert!((m.pitch.max_violation_rad - (0.2 + o - 0.21)).abs() < 1e-12);
        assert!(m.time_beyond_limit_s > 0.0);
        assert!((m.compute_ms_max - 0.09).abs() < 1e-12);
    }

    #[test]
    fn a_run_on_its_fallback_past_one_percent_is_degraded_and_lost_readings_do_not_count() {
        let (mut trace, _) = step_trace(|_| 0.0);
        trace.saturated = vec![false; trace.len()];
        trace.saturated[5] = true;
        // 30 of 3000 ticks: 1 %, still the controller's own run.
        trace.fallbacks.solver_failed = 30;
        let h = Health::of(&trace);
        assert_eq!(
            (h.status, h.fallback_ticks, h.saturated_ticks),
            (RunStatus::Ok, 30, 1)
        );
        assert_eq!(h.reason(), None);
        trace.fallbacks.no_finite_rollout = 1;
        let h = Health::of(&trace);
        assert!(h.degraded());
        assert_eq!(
            h.reason().unwrap(),
            "31 of 3000 ticks on a fallback: 1 with no finite rollout, 30 with a failed solve"
        );
        // A fault's lost readings are the sensor's: a held reading on every tick is reported,
        // not held against the controller.
        trace.fallbacks = FallbackCounts {
            reading_held: 3000,
            ..FallbackCounts::default()
        };
        let h = Health::of(&trace);
        assert_eq!((h.status, h.fallback_ticks), (RunStatus::Ok, 3000));
    }

    #[test]
    fn a_step_beyond_the_limit_is_measured_against_the_clipped_target() {
        // 0.2 asked, the limit at 0.15: a first-order arrival at the limit is settled with no
        // overshoot against the feasible target, and "never" against the unclipped one.
        let limits = JointLimits::new(Vector2::new(-1.0, -1.0), Vector2::new(0.15, 1.0)).unwrap();
        let tau = 0.02;
        let (trace, reference) = step_trace(|t| {
            if t < 1.0 {
                0.0
            } else {
                0.15 * (1.0 - (-(t - 1.0) / tau).exp())
            }
        });
        let m = evaluate(&trace, &reference, Some(&limits));
        assert_eq!(m.settling_time_s, None);
        // The band is 2 % of the clipped step (3 mrad): 0.15 e^{-t/tau} < 3e-3 at tau ln 50.
        let expected = tau * 50.0_f64.ln();
        assert!(
            (m.settling_feasible_s.unwrap() - expected).abs() < 0.0015,
            "{m:?}"
        );
        assert_eq!(m.overshoot_feasible_rad, Some(0.0));
        assert!(m.steady_state_feasible_rad < 1e-9);
        assert!((m.steady_state_error_rad - 0.05).abs() < 1e-6);
        assert_eq!(
            (m.violation_standing_rad, m.violation_oscillation_rad),
            (0.0, 0.0)
        );
    }

    #[test]
    fn the_three_kinds_of_violation_are_told_apart() {
        let limits = JointLimits::new(Vector2::new(-1.0, -1.0), Vector2::new(0.15, 1.0)).unwrap();
        // A 30 mrad transient on arrival, then held 2 mrad beyond the limit: peak, standing.
        let (held, reference) = step_trace(|t| match t {
            t if t < 1.0 => 0.0,
            t if t < 1.05 => 0.18,
            _ => 0.152,
        });
        let m = evaluate(&held, &reference, Some(&limits));
        assert!((m.max_violation_rad - 0.03).abs() < 1e-9);
        assert!((m.violation_standing_rad - 0.002).abs() < 1e-9);
        assert!(m.violation_oscillation_rad < 1e-9);
        assert!((m.overshoot_feasible_rad.unwrap() - 0.03).abs() < 1e-9);
        // A limit cycle of +-10 mrad about the limit at 50 Hz: beyond it half the time,
        // a mean of 10/pi mrad, an RMS about that mean of 10 sqrt(1/4 - 1/pi^2) mrad.
        let (cycle, _) = step_trace(|t| {
            if t < 1.0 {
                0.0
            } else {
                0.15 + 0.01 * (2.0 * std::f64::consts::PI * 50.0 * t).sin()
            }
        });
        let m = evaluate(&cycle, &reference, Some(&limits));
        let pi = std::f64::consts::PI;
        assert!((m.violation_standing_rad - 0.01 / pi).abs() < 1e-4, "{m:?}");
        let osc = 0.01 * (0.25 - 1.0 / (pi * pi)).sqrt();
        assert!((m.violation_oscillation_rad - osc).abs() < 1e-4, "{m:?}");
    }

    #[test]
    fn the_steady_state_window_starts_no_earlier_than_the_reference_rests() {
        // Issue 27 item 8: in a run that ends 0.3 s after the step, the window is those 0.3 s,
        // not the last second with 0.7 s of the time before the step in it.
        let (trace, reference) = step_trace(|t| if t < 1.0 { 0.0 } else { 0.19 });
        let short = Trace {
            t: trace.t[..1300].to_vec(),
            q_desired: trace.q_desired[..1300].to_vec(),
            q_true: trace.q_true[..1300].to_vec(),
            compute_s: trace.compute_s[..1300].to_vec(),
            timed_out: trace.timed_out[..1300].to_vec(),
            ..trace.clone()
        };
        assert!((steady_window_start(1.299, &reference) - 1.0).abs() < 1e-12);
        assert!((steady_window_start(2.999, &reference) - 1.999).abs() < 1e-12);
        let m = evaluate(&short, &reference, None);
        assert!((m.steady_state_error_rad - 0.01).abs() < 1e-9, "{m:?}");
        let m = evaluate(&trace, &reference, None);
        assert!((m.steady_state_error_rad - 0.01).abs() < 1e-9, "{m:?}");
    }
}
