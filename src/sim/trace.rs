//! What one run logs: the per-tick record of an episode (struct of arrays, allocated before
//! the loop) and, for a wall-clock-paced run, what a real-time deployment saw.

use serde::Serialize;

use crate::control::TickFault;
use crate::math::stats::quantile;

/// Ticks of a run whose command was a fallback, per [`TickFault`] kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FallbackCounts {
    /// The mapping could not evaluate the measured actuator angles.
    pub outside_workspace: usize,
    /// Every MPPI rollout had a non-finite cost: the plan was kept unchanged.
    pub no_finite_rollout: usize,
    /// The MPC's solver gave no solution: the PD fallback ran.
    pub solver_failed: usize,
    /// A motor's reading was lost: the tick ran on the last good one.
    pub reading_held: usize,
    /// A motor's reading was lost before any good one: zero torque.
    pub reading_lost: usize,
}

impl FallbackCounts {
    /// Counts one tick's fallback.
    pub fn count(&mut self, fault: &TickFault) {
        let n = match fault {
            TickFault::OutsideWorkspace(_) => &mut self.outside_workspace,
            TickFault::NoFiniteRollout => &mut self.no_finite_rollout,
            TickFault::SolverFailed => &mut self.solver_failed,
            TickFault::ReadingHeld => &mut self.reading_held,
            TickFault::ReadingLost => &mut self.reading_lost,
        };
        *n += 1;
    }

    /// Ticks on any fallback.
    pub fn total(&self) -> usize {
        self.controller() + self.reading_held + self.reading_lost
    }

    /// Ticks on a fallback of the controller's own making: the mapping, the rollouts or the
    /// solver failed. A lost reading is the sensor's (only a fault injects one), so it is
    /// left out.
    pub fn controller(&self) -> usize {
        self.outside_workspace + self.no_finite_rollout + self.solver_failed
    }
}

/// Everything logged in one run, one entry per tick (struct of arrays, pre-allocated so the
/// loop does not allocate).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// The controller's name.
    pub controller: String,
    /// Simulated time at the tick, s.
    pub t: Vec<f64>,
    /// Desired joint angles (pitch, roll), rad.
    pub q_desired: Vec<[f64; 2]>,
    /// Desired joint velocities, rad/s.
    pub q_dot_desired: Vec<[f64; 2]>,
    /// True joint angles from MuJoCo, rad (evaluation only).
    pub q_true: Vec<[f64; 2]>,
    /// True joint velocities, rad/s.
    pub q_dot_true: Vec<[f64; 2]>,
    /// The controller's joint estimate through its mapping, rad.
    pub q_estimate: Vec<[f64; 2]>,
    /// Measured actuator angles (left, right), rad: what the controller saw, after the
    /// robot's sensor stage.
    pub psi: Vec<[f64; 2]>,
    /// The true actuator angles from MuJoCo's encoders, before the sensor stage, rad
    /// (evaluation only).
    pub psi_true: Vec<[f64; 2]>,
    /// Measured actuator velocities, rad/s.
    pub psi_dot: Vec<[f64; 2]>,
    /// Desired actuator angles (NaN for the PD baseline), rad.
    pub psi_desired: Vec<[f64; 2]>,
    /// Torques applied after saturation, N m.
    pub torque: Vec<[f64; 2]>,
    /// Whether a motor's torque was cut at a limit this tick: the plant's saturation (the
    /// model's `ctrlrange`) or the robot's torque-speed limit.
    pub saturated: Vec<bool>,
    /// External torque on the ankle's (pitch, roll) hinges, N m: pushes and disturbances
    /// (empty when the plant has none).
    pub external_torque: Vec<[f64; 2]>,
    /// Measured compute time of the tick, s.
    pub compute_s: Vec<f64>,
    /// Whether the tick hit the controller's deadline.
    pub timed_out: Vec<bool>,
    /// Largest loop-closure error of the plant during the run, m.
    pub loop_closure_error_m: f64,
    /// Ticks whose command was a fallback ([`crate::control::TickStatus::fault`] set), per
    /// kind of fallback.
    pub fallbacks: FallbackCounts,
    /// What a real-time deployment saw ([`Pacing::RealTime`](crate::sim::episode::Pacing::RealTime) only).
    pub realtime: Option<RealtimeReport>,
}

/// How a run paced on the wall clock went: what a real-time deployment would see.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RealtimeReport {
    /// Ticks run.
    pub ticks: usize,
    /// Lateness of each tick's start against its slot k dt on the wall clock: mean, us.
    pub jitter_us_mean: f64,
    /// Its 99th percentile, us.
    pub jitter_us_p99: f64,
    /// Its largest value, us.
    pub jitter_us_max: f64,
    /// Ticks whose work (control and simulator step) ended after their 1 ms slot.
    pub deadline_misses: usize,
    /// Ticks that hit the controller's own deadline (MPPI's 0.85 ms timeout).
    pub timeouts: usize,
    /// The longest tick (control and step), us.
    pub tick_us_max: f64,
}

impl RealtimeReport {
    /// The report of a run from the lateness of each tick's start and each tick's end, both
    /// relative to the tick's slot start, in seconds.
    pub fn from_ticks(lateness_s: &[f64], end_s: &[f64], dt: f64, timeouts: usize) -> Self {
        let mut sorted: Vec<f64> = lateness_s.iter().map(|s| s * 1e6).collect();
        sorted.sort_by(f64::total_cmp);
        let mean = sorted.iter().sum::<f64>() / sorted.len().max(1) as f64;
        let ticks = lateness_s.len();
        let tick_us_max = lateness_s
            .iter()
            .zip(end_s)
            .map(|(start, end)| (end - start) * 1e6)
            .fold(0.0, f64::max);
        Self {
            ticks,
            jitter_us_mean: mean,
            jitter_us_p99: quantile(&sorted, 0.99),
            jitter_us_max: sorted.last().copied().unwrap_or(0.0),
            deadline_misses: end_s.iter().filter(|&&e| e > dt).count(),
            timeouts,
            tick_us_max,
        }
    }
}

impl Trace {
    /// An empty trace with room for `ticks` entries.
    pub fn with_capacity(controller: &str, ticks: usize) -> Self {
        Self {
            controller: controller.to_string(),
            t: Vec::with_capacity(ticks),
            q_desired: Vec::with_capacity(ticks),
            q_dot_desired: Vec::with_capacity(ticks),
            q_true: Vec::with_capacity(ticks),
            q_dot_true: Vec::with_capacity(ticks),
            q_estimate: Vec::with_capacity(ticks),
            psi: Vec::with_capacity(ticks),
            psi_true: Vec::with_capacity(ticks),
            psi_dot: Vec::with_capacity(ticks),
            psi_desired: Vec::with_capacity(ticks),
            torque: Vec::with_capacity(ticks),
            saturated: Vec::with_capacity(ticks),
            external_torque: Vec::new(),
            compute_s: Vec::with_capacity(ticks),
            timed_out: Vec::with_capacity(ticks),
            loop_closure_error_m: 0.0,
            fallbacks: FallbackCounts::default(),
            realtime: None,
        }
    }

    /// Number of ticks logged.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realtime_report_counts_late_ends_and_jitter() {
        // Four 1 ms slots: starts 0, 2, 5, 1 us late; the third tick ends 1.2 ms into its slot.
        let lateness = [0.0, 2e-6, 5e-6, 1e-6];
        let ends = [0.3e-3, 0.31e-3, 1.2e-3, 0.2e-3];
        let r = RealtimeReport::from_ticks(&lateness, &ends, 1e-3, 1);
        assert_eq!(r.ticks, 4);
        assert_eq!(r.deadline_misses, 1);
        assert_eq!(r.timeouts, 1);
        // 1e-9 us: sums of a few exact-ish microsecond values.
        assert!((r.jitter_us_mean - 2.0).abs() < 1e-9);
        assert!((r.jitter_us_max - 5.0).abs() < 1e-9);
        assert!((r.tick_us_max - 1195.0).abs() < 1e-6);
    }
}
