//! Unit tests of the MPC: the prediction over the round trip, soft limits, steps and checks.
use super::*;
use crate::control::test_support::{A, LinearMapping};

fn at_rest() -> Measurement {
    Measurement {
        psi: Vector2::zeros(),
        psi_dot: Vector2::zeros(),
    }
}

#[test]
fn the_patterns_have_the_sizes_of_the_condensed_problem() {
    let a = constraint_pattern(3);
    assert_eq!((a.m, a.n), (30, 12));
    // Column of step 0: 3 steps x 4 limit rows + 2 bounds; of step 2: 1 x 4 + 2; a
    // slack: its two limit rows and its sign.
    assert_eq!(a.colptr[1] - a.colptr[0], 14);
    assert_eq!(a.colptr[6] - a.colptr[5], 6);
    assert_eq!(a.colptr[7] - a.colptr[6], 3);
    assert_eq!(a.colptr[12], a.nzval.len());
    // Row indices ascend in every column.
    for c in 0..12 {
        let rows = &a.rowval[a.colptr[c]..a.colptr[c + 1]];
        assert!(rows.windows(2).all(|w| w[0] < w[1]), "column {c}: {rows:?}");
    }
    let p = dense_upper(4, 8);
    assert_eq!(p.nzval.len(), 10);
    assert_eq!(p.colptr[8], 10);
}

#[test]
fn a_step_must_be_whole_ticks_and_the_lag_is_the_actuator_models() {
    let s = |step_s| MpcSettings {
        step_s,
        ..MpcSettings::default()
    };
    assert_eq!(s(0.004).ticks_per_step(), Some(4));
    assert!(s(0.0025).validate().is_err());
    assert!(s(0.2).validate().is_err());
    assert_eq!(MpcSettings::default().lag_coefficient(), 1.0);
    let lagged = MpcSettings {
        bandwidth_hz: 300.0,
        ..MpcSettings::default()
    };
    let model = crate::control::mppi::ActuatorModel {
        bandwidth_hz: Some(300.0),
        ..Default::default()
    };
    assert_eq!(lagged.lag_coefficient(), model.lag_coefficient(DT));
}

#[test]
fn without_delay_or_lag_a_step_input_is_a_held_acceleration() {
    // m = 2 ticks per step, no lag: a unit input held over step 0 gives, at its end,
    // v = 2 dt and q = (1 + 2) dt^2 (semi-implicit Euler), then coasts.
    let r = Response::new(&MpcSettings {
        horizon: 3,
        ..MpcSettings::default()
    });
    let e = 1e-15;
    assert!((r.velocity[0] - 2.0 * DT).abs() < e && (r.velocity[2] - 2.0 * DT).abs() < e);
    assert!((r.position[0] - 3.0 * DT * DT).abs() < e);
    assert!((r.position[1] - (3.0 + 4.0) * DT * DT).abs() < e);
    assert!(r.lag_position.iter().all(|&x| x == 0.0));
    assert!((r.time[2] - 0.006).abs() < e && (r.span[0] - 0.002).abs() < e);
}

#[test]
fn the_first_torque_drives_towards_the_target_and_respects_a_near_limit() {
    let mut mpc = Mpc::new(MpcSettings::default(), Arc::new(LinearMapping));
    let m = at_rest();
    let r = JointReference {
        q: Vector2::new(0.1, 0.0),
        q_dot: Vector2::zeros(),
    };
    mpc.reset(&m);
    let (c, status) = mpc.tick(&m, &r, None);
    assert!(status.fault.is_none(), "{:?}", status.fault);
    // A pitch target: both motors push the same way, within the bound.
    assert!(c.torque[0] > 1.0 && c.torque[1] > 1.0, "{}", c.torque);
    assert!(c.torque.abs().max() <= 45.0 + 1e-6);
    // A limit 1 mrad ahead: the first torque must not carry the joint through it within
    // the horizon, so it is far smaller than the free one (or braking).
    let l = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.001, 0.3)).unwrap();
    mpc.reset(&m);
    let (c2, status) = mpc.tick(&m, &r, Some(&l));
    assert!(status.fault.is_none());
    assert!(
        c2.torque[0] < 0.5 * c.torque[0],
        "{} vs {}",
        c2.torque,
        c.torque
    );
    // The penalty is exact there: the limit holds with no slack, its multiplier below rho.
    let report = mpc.last_solve().unwrap();
    assert!(report.solved && report.slack_max_rad < 1e-7, "{report:?}");
    assert!(report.multiplier_max > 0.0 && report.multiplier_max < 0.1 * 1e6);
}

#[test]
fn past_a_limit_and_moving_away_the_problem_stays_feasible_and_brakes_at_the_bound() {
    // Pitch 10 mrad beyond the upper limit and running out at 2 rad/s: no plan can keep
    // the hard limits, the soft one finds the least violation.
    let mut mpc = Mpc::new(MpcSettings::default(), Arc::new(LinearMapping));
    let l = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.1, 0.3)).unwrap();
    let a_inv = A.try_inverse().unwrap();
    let m = Measurement {
        psi: a_inv * Vector2::new(0.11, 0.0),
        psi_dot: a_inv * Vector2::new(2.0, 0.0),
    };
    let r = JointReference {
        q: Vector2::new(0.2, 0.0),
        q_dot: Vector2::zeros(),
    };
    mpc.reset(&m);
    let (c, status) = mpc.tick(&m, &r, Some(&l));
    assert!(status.fault.is_none(), "{:?}", status.fault);
    let report = mpc.last_solve().unwrap();
    assert!(report.slack_max_rad > 0.005, "{report:?}");
    // Braking: the joint torque J^T-wise opposes the motion, one motor at the bound.
    let joint_push = A * c.torque;
    assert!(joint_push[0] < 0.0, "{}", c.torque);
    assert!(c.torque.abs().max() > 45.0 - 1e-3, "{}", c.torque);
}

/// A joint-space double integrator behind a dead time of `delay` ticks and a torque lag
/// `lag`, the reading one tick old: the MPC model's own plant. The linear mapping makes
/// the joints q = A psi with the motors' inertia 0.03.
struct LoopPlant {
    motors: crate::control::test_support::DoubleIntegrator,
    states: Vec<Measurement>,
    entering: std::collections::VecDeque<Vector2<f64>>,
    tau: Vector2<f64>,
    lag: f64,
}

impl LoopPlant {
    fn new(delay: usize, lag: f64) -> Self {
        let motors = crate::control::test_support::DoubleIntegrator::at_rest(Vector2::zeros());
        let first = motors.measure();
        Self {
            motors,
            states: vec![first],
            entering: std::iter::repeat_n(Vector2::zeros(), delay).collect(),
            tau: Vector2::zeros(),
            lag,
        }
    }
    /// The reading at tick i: state s_i (the plant is at s_{i+1}).
    fn reading(&self, i: usize) -> Measurement {
        self.states[i]
    }
    /// Tick i's command: it enters the lag D ticks on; the plant moves s_{i+1} -> s_{i+2}.
    fn step(&mut self, command: Vector2<f64>) {
        if self.states.len() == 1 {
            // s_0 -> s_1 under the initial torque (zero).
            self.motors.step(self.tau);
            self.states.push(self.motors.measure());
        }
        self.entering.push_back(command);
        let e = self.entering.pop_front().unwrap();
        self.tau += (e - self.tau) * self.lag;
        self.motors.step(self.tau);
        self.states.push(self.motors.measure());
    }
}

fn loop_settings(delay: usize, bandwidth_hz: f64) -> MpcSettings {
    MpcSettings {
        inertia_kgm2: [0.03, 0.03],
        delay_ticks: delay,
        bandwidth_hz,
        ..MpcSettings::default()
    }
}

#[test]
fn the_round_trip_prediction_is_the_loops_own_state() {
    // D = 2 and a 300 Hz lag: the reading of s_i carried forward with the commands in
    // flight is s_{i + D + 1}, to rounding (the model is exact on this plant).
    let settings = loop_settings(2, 300.0);
    let mut plant = LoopPlant::new(2, settings.lag_coefficient());
    let mut mpc = Mpc::new(settings, Arc::new(LinearMapping));
    mpc.reset(&plant.reading(0));
    let r = JointReference {
        q: Vector2::new(0.05, -0.03),
        q_dot: Vector2::zeros(),
    };
    let mut predictions = Vec::new();
    for i in 0..60 {
        let m = plant.reading(i);
        let (q, j) = LinearMapping.joint_and_jacobian(m.psi).unwrap();
        let jb = input_matrix(&j, mpc.settings.inertia_kgm2);
        let (qp, vp, _) = mpc.predict(q, j * m.psi_dot, &jb, Vector2::zeros());
        predictions.push((qp, vp));
        let (c, status) = mpc.tick(&m, &r, None);
        assert!(status.fault.is_none());
        plant.step(c.torque);
    }
    for (i, (qp, vp)) in predictions.iter().enumerate().take(55) {
        let truth = plant.reading(i + 3);
        let (q, _) = LinearMapping.joint_and_jacobian(truth.psi).unwrap();
        assert!((qp - q).abs().max() < 1e-12, "tick {i}: {qp} vs {q}");
        assert!((vp - A * truth.psi_dot).abs().max() < 1e-9, "tick {i}");
    }
}

/// Pitch's largest overshoot past a 0.1 rad step and its largest distance from the target
/// over the last 0.1 of 0.3 s, on the loop plant with dead time 2 and a 300 Hz lag, for an
/// MPC whose model has `delay` and `bandwidth_hz`.
fn step_response(delay: usize, bandwidth_hz: f64) -> (f64, f64) {
    let lag = loop_settings(2, 300.0).lag_coefficient();
    let mut plant = LoopPlant::new(2, lag);
    let mut mpc = Mpc::new(loop_settings(delay, bandwidth_hz), Arc::new(LinearMapping));
    mpc.reset(&plant.reading(0));
    let r = JointReference {
        q: Vector2::new(0.1, 0.0),
        q_dot: Vector2::zeros(),
    };
    let (mut peak, mut late): (f64, f64) = (0.0, 0.0);
    for i in 0..300 {
        let (c, status) = mpc.tick(&plant.reading(i), &r, None);
        assert!(status.fault.is_none());
        plant.step(c.torque);
        let pitch = (A * plant.reading(i + 1).psi)[0];
        peak = peak.max(pitch - 0.1);
        if i >= 200 {
            late = late.max((pitch - 0.1).abs());
        }
    }
    (peak, late)
}

#[test]
fn the_model_of_the_round_trip_takes_out_the_limit_cycle_the_latency_causes() {
    let (overshoot, late) = step_response(2, 300.0);
    let (blind_overshoot, blind_late) = step_response(0, 0.0);
    println!(
        "modelled: overshoot {overshoot:.2e} rad, late error {late:.2e}; blind (D = 0, no \
         lag): {blind_overshoot:.2e}, {blind_late:.2e}"
    );
    // With the round trip in its model the MPC settles without overshoot ...
    assert!(overshoot < 1e-4 && late < 5e-4, "{overshoot} {late}");
    // ... and without it the same weights limit-cycle through the target by centimetres.
    assert!(blind_late > 5e-3 && blind_overshoot > 5e-3, "{blind_late}");
}
