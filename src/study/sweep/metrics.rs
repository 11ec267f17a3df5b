//! The metrics a sweep adds to the closed-loop ones, computed from the trace: vibration at a limit, settling to the final value, the error against the feasible reference.

use crate::control::JointLimits;
use crate::math::stats::rms;
use crate::sim::metrics::{MIN_SETTLING_BAND_RAD, SETTLING_BAND};
use crate::sim::reference::Reference;
use crate::sim::trace::Trace;

use super::VIBRATION_WINDOW_S;

/// Metrics of a run that the closed-loop metrics lack, computed from the true joint angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepMetrics {
    /// Vibration: over the last second, the RMS of each joint's deviation from its own centred
    /// moving average over [`VIBRATION_WINDOW_S`] (a high-pass filter: it keeps the 10 ms
    /// chatter of MPPI at a limit and drops the offset and slow drift), the larger of the two
    /// joints, rad.
    pub vibration_rad: f64,
    /// RMS joint velocity over the last second, the larger of the two joints, rad/s: the
    /// filter-free view of the same vibration.
    pub velocity_rms_rad_s: f64,
    /// Settling to the run's own final value: the time from the event until the joint stays
    /// within the settling band (2% of the step, at least 1 mrad) of its mean over the last
    /// second; the larger of the stepping joints, s. Unlike `settling_time_s` it exists when a
    /// limit stops the joint short of the target (Fig. 5c-d). None without a step, or when a
    /// joint is still outside the band at the end.
    pub settling_final_s: Option<f64>,
    /// RMS error over the last second against the reference clipped to the limits (the best
    /// a controller that respects them can hold), the larger of the two joints, rad.
    pub steady_state_error_feasible_rad: f64,
}

/// Computes [`SweepMetrics`] of a trace.
pub fn sweep_metrics(
    trace: &Trace,
    reference: &Reference,
    limits: Option<&JointLimits>,
) -> SweepMetrics {
    let t = &trace.t;
    let n = t.len();
    let dt = if n > 1 { t[1] - t[0] } else { 1e-3 };
    let end = t.last().copied().unwrap_or(0.0);
    let from = crate::sim::metrics::steady_window_start(end, reference);
    let steady: Vec<usize> = (0..n).filter(|&i| t[i] >= from).collect();
    let half = ((VIBRATION_WINDOW_S / dt / 2.0).round() as usize).max(1);
    let event = reference.event_time();
    let step = reference.step_values();
    let (mut vibration, mut velocity) = (0.0_f64, 0.0_f64);
    let feasible = crate::sim::metrics::steady_state_error_feasible(trace, reference, limits);
    // Settling over the stepping joints: the larger time, None if a joint never settles.
    let (mut stepped, mut never, mut settle) = (false, false, 0.0_f64);
    for k in 0..2 {
        let q: Vec<f64> = trace.q_true.iter().map(|q| q[k]).collect();
        let mut prefix = vec![0.0; n + 1];
        for i in 0..n {
            prefix[i + 1] = prefix[i] + q[i];
        }
        let deviation = |i: usize| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            q[i] - (prefix[b] - prefix[a]) / (b - a) as f64
        };
        vibration = vibration.max(rms(steady.iter().map(|&i| deviation(i))));
        velocity = velocity.max(rms(steady.iter().map(|&i| trace.q_dot_true[i][k])));
        if let Some((before, target)) = step {
            let size = target[k] - before[k];
            if size != 0.0 && !steady.is_empty() {
                let last = steady.iter().map(|&i| q[i]).sum::<f64>() / steady.len() as f64;
                let band = (SETTLING_BAND * size.abs()).max(MIN_SETTLING_BAND_RAD);
                let last_out = (0..n)
                    .rev()
                    .take_while(|&i| t[i] >= event)
                    .find(|&i| (q[i] - last).abs() > band);
                stepped = true;
                match last_out {
                    None => {}
                    Some(i) if i + 1 < n => settle = settle.max(t[i + 1] - event),
                    Some(_) => never = true,
                }
            }
        }
    }
    SweepMetrics {
        vibration_rad: vibration,
        velocity_rms_rad_s: velocity,
        settling_final_s: (stepped && !never).then_some(settle),
        steady_state_error_feasible_rad: feasible,
    }
}
