//! What a fault did to a run ([`crate::plant::faults`]): judged on the true joint angles
//! (evaluation only), from the first fault's start.
//!
//! - **limit violation**: the largest distance beyond a joint limit from the fault's start
//!   to the end of the run, beside the same in the [`PRE_FAULT_WINDOW_S`] before it (where the
//!   foot is settled: the step's own transient is not counted), so that a controller that was
//!   already beyond the limit is told apart from one the fault pushed;
//! - **deviation**: the largest distance, over both joints, from the pose the foot held in
//!   the [`PRE_FAULT_WINDOW_S`] before the fault (its mean);
//! - **recovery**: the time from the fault's end until the foot is back within the
//!   settling band of that pose ([`crate::sim::metrics::SETTLING_BAND`] of the step, at least
//!   [`crate::sim::metrics::MIN_SETTLING_BAND_RAD`]) and stays there to the end of the run;
//!   0 if it is back when the fault ends, `None` if it never is.

use nalgebra::Vector2;

use crate::control::JointLimits;
use crate::plant::faults::FaultSpec;
pub use crate::sim::metrics::FaultMetrics;
use crate::sim::metrics::{MIN_SETTLING_BAND_RAD, SETTLING_BAND};
use crate::sim::reference::Reference;
use crate::sim::trace::Trace;

/// The window before a fault whose mean pose the foot is asked to return to, s.
pub const PRE_FAULT_WINDOW_S: f64 = 0.1;

/// The largest distance of `q` beyond `limits` (0 inside or without limits).
fn violation(q: Vector2<f64>, limits: Option<&JointLimits>) -> f64 {
    limits.map_or(0.0, |l| {
        (0..2)
            .map(|k| (l.lower()[k] - q[k]).max(q[k] - l.upper()[k]).max(0.0))
            .fold(0.0, f64::max)
    })
}

/// The metrics of `trace` under `faults` (None when there is no fault or no sample before it).
pub fn evaluate_faults(
    trace: &Trace,
    faults: &[FaultSpec],
    reference: &Reference,
    limits: Option<&JointLimits>,
    fallback_ticks: usize,
) -> Option<FaultMetrics> {
    let start = faults
        .iter()
        .map(|f| f.start_s)
        .fold(f64::INFINITY, f64::min);
    let end = faults
        .iter()
        .map(FaultSpec::end_s)
        .fold(f64::NEG_INFINITY, f64::max);
    let t = &trace.t;
    let q = &trace.q_true;
    let pre: Vec<usize> = (0..t.len())
        .filter(|&i| t[i] < start && t[i] >= start - PRE_FAULT_WINDOW_S)
        .collect();
    if pre.is_empty() {
        return None;
    }
    let pose = pre
        .iter()
        .map(|&i| Vector2::from(q[i]))
        .sum::<Vector2<f64>>()
        / pre.len() as f64;
    let band = reference
        .step_values()
        .map_or(MIN_SETTLING_BAND_RAD, |(a, b)| {
            (SETTLING_BAND * (b - a).abs().max()).max(MIN_SETTLING_BAND_RAD)
        });
    let (mut before, mut after, mut deviation) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut last_out = None;
    for i in 0..t.len() {
        let qi = Vector2::from(q[i]);
        let v = violation(qi, limits);
        if t[i] < start {
            if t[i] >= start - PRE_FAULT_WINDOW_S {
                before = before.max(v);
            }
            continue;
        }
        after = after.max(v);
        let d = (qi - pose).abs().max();
        deviation = deviation.max(d);
        if d > band {
            last_out = Some(i);
        }
    }
    let recovery_s = match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < t.len() => Some((t[i + 1] - end).max(0.0)),
        // Still outside at the run's last sample: it never recovered.
        Some(_) => None,
    };
    Some(FaultMetrics {
        faults: faults.iter().map(FaultSpec::describe).collect(),
        violation_before_rad: before,
        violation_after_rad: after,
        max_deviation_rad: deviation,
        band_rad: band,
        recovery_s,
        fallback_ticks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::reference::ReferenceSpec;

    fn trace(q: impl Fn(f64) -> f64) -> Trace {
        let mut tr = Trace::with_capacity("c", 3000);
        for i in 0..3000 {
            let t = i as f64 * 0.001;
            tr.t.push(t);
            tr.q_true.push([q(t), 0.1]);
        }
        tr
    }

    fn step() -> Reference {
        Reference::new(ReferenceSpec::Step {
            start: [0.0, 0.0],
            target: [0.2, 0.2],
            time_s: 0.5,
        })
        .unwrap()
    }

    fn fault() -> Vec<FaultSpec> {
        let table = "kind = 'torque_loss'\nstart_s = 1.5\nduration_s = 0.05"
            .parse()
            .unwrap();
        vec![FaultSpec::from_table(table, 3.0).unwrap()]
    }

    #[test]
    fn an_excursion_past_the_limit_is_measured_and_its_return_timed() {
        let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.15, 0.15)).unwrap();
        // Held at 0.14 before; 30 mrad up from 1.5 s to 1.6 s, back at 0.141 from 1.7 s.
        let tr = trace(|t| match t {
            t if t < 1.5 => 0.14,
            t if t < 1.6 => 0.17,
            t if t < 1.7 => 0.16,
            _ => 0.141,
        });
        let m = evaluate_faults(&tr, &fault(), &step(), Some(&limits), 7).unwrap();
        assert_eq!(m.violation_before_rad, 0.0);
        assert!((m.violation_after_rad - 0.02).abs() < 1e-12, "{m:?}");
        assert!((m.max_deviation_rad - 0.03).abs() < 1e-12);
        assert!((m.band_rad - 0.004).abs() < 1e-12);
        // Back inside the 4 mrad band at 1.700 s: 150 ms after the fault's end at 1.55 s.
        assert!((m.recovery_s.unwrap() - 0.15).abs() < 1e-9, "{m:?}");
        assert_eq!(m.fallback_ticks, 7);
        assert_eq!(m.faults, ["torque_loss on both motors, 1.500-1.550 s"]);
    }

    #[test]
    fn a_foot_that_never_leaves_recovers_at_once_and_one_that_drifts_never() {
        let still = evaluate_faults(&trace(|_| 0.1), &fault(), &step(), None, 0).unwrap();
        assert_eq!(still.recovery_s, Some(0.0));
        // The mean of a hundred 0.1s is 0.1 to rounding.
        assert!(still.max_deviation_rad < 1e-12, "{still:?}");
        let drift = trace(|t| if t < 1.5 { 0.1 } else { 0.1 + 0.1 * (t - 1.5) });
        let m = evaluate_faults(&drift, &fault(), &step(), None, 0).unwrap();
        assert_eq!(m.recovery_s, None, "{m:?}");
    }
}
