//! Step 2 of Algorithm 1 under `rollout_model = "actuator"`: each rollout runs the actuator
//! loop of [`ActuatorModel`] tick by tick from the predicted state, instead of Eq. (5).
//!
//! Time is counted in ticks from the state x_0 the reading describes. The loop's dead time is
//! D ticks: the command computed at tick j from reading x_j enters the torque loop at tick
//! j + D, so the applied torque of x_{D+1+j} carries it and x_{D+2+j} is the first state it
//! moves. The commands already sent enter at ticks 0..D, so x_0..x_{D+1} and the torque at
//! tick D are the same for every rollout: [`Prediction`] computes them once per tick (the
//! Smith predictor), and each rollout starts from there:
//!
//! ```text
//! tick j of rollout n (h = j / m, m control periods per rollout step):
//!   u       = u_h + du_{n,h}
//!   psi^d  += u dt                                  (the controller's own integration)
//!   tau_cmd = Kp (psi^d - psi(x_j)) + Kd (u - psi_dot(x_j))      (its actuator PD)
//!   torque += a (clamp(tau_cmd) - torque)           (lag; torque-speed line, +-tau_max)
//!   x_{D+2+j} = move(x_{D+1+j}, torque)             (inertia, load, friction)
//! ```
//!
//! and the state after the last tick of step h is the one its cost (Eq. 6) is taken on. The
//! readings x_j that the PD needs come from a ring of the last D + 2 states, prefilled with the
//! prediction. The loops run across the rollouts of a range in lockstep, so they vectorise.

use multiversion::multiversion;

use super::model::{ActuatorModel, MAX_MODEL_DELAY, MotorState};
use super::rollout::{RolloutSlices, TickInputs};

/// Rows of state per rollout besides the ring: psi^d, psi, psi_dot and the applied torque of
/// each motor.
pub(super) const STATE_ROWS: usize = 8;

/// Rows of the actuator rollouts' scratch per rollout for a dead time of `delay` ticks and
/// `horizon` steps: the state rows, a ring of D + 2 readings (psi and psi_dot of each motor)
/// and the inputs u_h + du_{n,h} step-major (2 T rows), so that the loop over the rollouts
/// reads every array in order.
pub(super) fn scratch_rows(delay: usize, horizon: usize) -> usize {
    STATE_ROWS + 4 * (delay + 2) + 2 * horizon
}

/// What every rollout of a tick shares under the actuator model: the prediction of the states
/// the commands already sent decide, and the model.
#[derive(Debug, Clone)]
pub(super) struct Prediction {
    /// x_0..x_{D+1}: psi and psi_dot of each motor ([left, right]).
    pub(super) psi: [[f64; 2]; MAX_MODEL_DELAY + 2],
    pub(super) psi_dot: [[f64; 2]; MAX_MODEL_DELAY + 2],
    /// The applied torque at tick D, before the first new command enters.
    pub(super) torque: [f64; 2],
    /// psi^d before this tick's integration.
    pub(super) psi_desired: [f64; 2],
}

impl Prediction {
    /// The prediction from the reading `reading` (x_0, its torque state `torque` at tick 0)
    /// over the dead time with the commands in flight `in_flight` (oldest first, D of them).
    pub(super) fn new(
        model: &ActuatorModel,
        reading: [MotorState; 2],
        in_flight: &[[f64; 2]],
        psi_desired: [f64; 2],
        dt: f64,
        lag: f64,
    ) -> Self {
        let delay = in_flight.len();
        debug_assert!(delay <= MAX_MODEL_DELAY);
        let mut p = Self {
            psi: [[0.0; 2]; MAX_MODEL_DELAY + 2],
            psi_dot: [[0.0; 2]; MAX_MODEL_DELAY + 2],
            torque: [0.0; 2],
            psi_desired,
        };
        let mut motors = reading;
        let record = |p: &mut Self, i: usize, motors: &[MotorState; 2]| {
            p.psi[i] = [motors[0].psi, motors[1].psi];
            p.psi_dot[i] = [motors[0].psi_dot, motors[1].psi_dot];
        };
        record(&mut p, 0, &motors);
        for (i, command) in in_flight.iter().enumerate() {
            model.step(&mut motors, *command, dt, lag);
            record(&mut p, i + 1, &motors);
        }
        p.torque = [motors[0].torque, motors[1].torque];
        model.advance(&mut motors, dt);
        record(&mut p, delay + 1, &motors);
        p
    }

    /// The predicted state of the motors now (the reading brought forward over the loop's
    /// round trip less the command's part), for reports: x_{D+1}.
    pub(super) fn last(&self, delay: usize) -> ([f64; 2], [f64; 2]) {
        (self.psi[delay + 1], self.psi_dot[delay + 1])
    }
}

/// The model's numbers in the form the loop reads.
#[derive(Debug, Clone, Copy)]
pub(super) struct Loop {
    pub(super) kp: f64,
    pub(super) kd: f64,
    pub(super) dt: f64,
    pub(super) lag: f64,
    pub(super) delay: usize,
    pub(super) substeps: usize,
    /// Per motor: dt / I, the friction's velocity step Fc dt / I, b.
    pub(super) gain: [f64; 2],
    pub(super) stop: [f64; 2],
    pub(super) viscous: [f64; 2],
    pub(super) load: [f64; 2],
    pub(super) slope: [[f64; 2]; 2],
    pub(super) limit: [f64; 2],
    /// tau_max / omega_max (0 without a speed limit).
    pub(super) droop: [f64; 2],
}

impl Loop {
    pub(super) fn new(model: &ActuatorModel, kp: f64, kd: f64, dt: f64, substeps: usize) -> Self {
        let inertia = model.inertia_kgm2.0;
        let limit = model.torque_limit_nm.0;
        Self {
            kp,
            kd,
            dt,
            lag: model.lag_coefficient(dt),
            delay: model.delay(),
            substeps,
            gain: inertia.map(|i| dt / i),
            stop: [0, 1].map(|i| model.coulomb_nm.0[i] * dt / inertia[i]),
            viscous: model.viscous_nms.0,
            load: model.load_nm.0,
            slope: [model.load_slope_left.0, model.load_slope_right.0],
            limit,
            droop: match model.no_load_speed_rad_s {
                Some(w) => limit.map(|l| l / w),
                None => [0.0; 2],
            },
        }
    }
}

/// The psi of every rollout step of a range of rollouts into its state arrays (rollout-major,
/// n T + h), by the actuator loop.
pub(super) fn actuator_states(
    inputs: &TickInputs<'_>,
    prediction: &Prediction,
    model: &Loop,
    out: &mut RolloutSlices<'_>,
) {
    let count = out.costs.len();
    let rows = scratch_rows(model.delay, inputs.settings.horizon);
    let lanes = Lanes {
        du_left: &out.perturbation_left[..count * inputs.settings.horizon],
        du_right: &out.perturbation_right[..count * inputs.settings.horizon],
        psi_left: &mut out.state_left[..count * inputs.settings.horizon],
        psi_right: &mut out.state_right[..count * inputs.settings.horizon],
        scratch: &mut out.scratch[..rows * count],
        count,
    };
    run(inputs, prediction, model, lanes);
}

/// The arrays of a range of `count` rollouts the loop reads and writes.
struct Lanes<'a> {
    du_left: &'a [f64],
    du_right: &'a [f64],
    psi_left: &'a mut [f64],
    psi_right: &'a mut [f64],
    scratch: &'a mut [f64],
    count: usize,
}

#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2+fma"))]
fn run(inputs: &TickInputs<'_>, prediction: &Prediction, model: &Loop, lanes: Lanes<'_>) {
    run_flat(inputs, prediction, model, lanes)
}

#[inline(always)]
fn run_flat(inputs: &TickInputs<'_>, p: &Prediction, model: &Loop, lanes: Lanes<'_>) {
    let Lanes {
        du_left: du_l,
        du_right: du_r,
        psi_left: out_l,
        psi_right: out_r,
        scratch,
        count,
    } = lanes;
    let horizon = inputs.settings.horizon;
    let (delay, m) = (model.delay, model.substeps);
    let ring_len = delay + 2;
    let (state, rest) = scratch.split_at_mut(STATE_ROWS * count);
    let (ring, inputs_rows) = rest.split_at_mut(4 * ring_len * count);
    let (inputs_l, inputs_r) = inputs_rows.split_at_mut(horizon * count);
    // u_h + du_{n,h}, step-major.
    let pattern = inputs.pattern;
    for h in 0..horizon {
        let (u_left, u_right) = (pattern.nominal_left[h], pattern.nominal_right[h]);
        let (row_l, row_r) = (
            &mut inputs_l[h * count..][..count],
            &mut inputs_r[h * count..][..count],
        );
        for n in 0..count {
            row_l[n] = u_left + du_l[n * horizon + h];
            row_r[n] = u_right + du_r[n * horizon + h];
        }
    }
    let mut rows = state.chunks_exact_mut(count);
    let mut row = || rows.next().expect("eight state rows");
    let (desired_l, desired_r) = (row(), row());
    let (psi_l, psi_r) = (row(), row());
    let (v_l, v_r) = (row(), row());
    let (tau_l, tau_r) = (row(), row());
    desired_l.fill(p.psi_desired[0]);
    desired_r.fill(p.psi_desired[1]);
    psi_l.fill(p.psi[delay + 1][0]);
    psi_r.fill(p.psi[delay + 1][1]);
    v_l.fill(p.psi_dot[delay + 1][0]);
    v_r.fill(p.psi_dot[delay + 1][1]);
    tau_l.fill(p.torque[0]);
    tau_r.fill(p.torque[1]);
    // The ring: slot s holds reading x_i with i mod (D + 2) = s, as four rows per slot.
    for (s, slot) in ring.chunks_exact_mut(4 * count).enumerate() {
        let (psi, v) = (p.psi[s], p.psi_dot[s]);
        let (a, rest) = slot.split_at_mut(count);
        let (b, rest) = rest.split_at_mut(count);
        let (c, d) = rest.split_at_mut(count);
        a.fill(psi[0]);
        b.fill(psi[1]);
        c.fill(v[0]);
        d.fill(v[1]);
    }
    let Loop {
        kp,
        kd,
        dt,
        lag,
        gain,
        stop,
        viscous,
        load,
        slope,
        limit,
        droop,
        ..
    } = *model;
    for j in 0..horizon * m {
        let h = j / m;
        let slot = &mut ring[(j % ring_len) * 4 * count..][..4 * count];
        let (read_psi_l, rest) = slot.split_at_mut(count);
        let (read_psi_r, rest) = rest.split_at_mut(count);
        let (read_v_l, read_v_r) = rest.split_at_mut(count);
        let (u_l, u_r) = (
            &inputs_l[h * count..][..count],
            &inputs_r[h * count..][..count],
        );
        // The same length for every array, so the loop's bounds checks go.
        let (desired_l, desired_r) = (&mut desired_l[..count], &mut desired_r[..count]);
        let (psi_l, psi_r) = (&mut psi_l[..count], &mut psi_r[..count]);
        let (v_l, v_r) = (&mut v_l[..count], &mut v_r[..count]);
        let (tau_l, tau_r) = (&mut tau_l[..count], &mut tau_r[..count]);
        let (read_psi_l, read_psi_r) = (&mut read_psi_l[..count], &mut read_psi_r[..count]);
        let (read_v_l, read_v_r) = (&mut read_v_l[..count], &mut read_v_r[..count]);
        for n in 0..count {
            let (ul, ur) = (u_l[n], u_r[n]);
            desired_l[n] += ul * dt;
            desired_r[n] += ur * dt;
            let cmd_l = kp * (desired_l[n] - read_psi_l[n]) + kd * (ul - read_v_l[n]);
            let cmd_r = kp * (desired_r[n] - read_psi_r[n]) + kd * (ur - read_v_r[n]);
            // The torque-speed line and the saturation, at the motor's speed now.
            let (wl, wr) = (v_l[n], v_r[n]);
            let hi_l = (limit[0] - droop[0] * wl).min(limit[0]);
            let lo_l = (-limit[0] - droop[0] * wl).max(-limit[0]);
            let hi_r = (limit[1] - droop[1] * wr).min(limit[1]);
            let lo_r = (-limit[1] - droop[1] * wr).max(-limit[1]);
            tau_l[n] += lag * (cmd_l.min(hi_l).max(lo_l) - tau_l[n]);
            tau_r[n] += lag * (cmd_r.min(hi_r).max(lo_r) - tau_r[n]);
            // The motion: the load at the motors' angles, viscous and Coulomb friction.
            let (pl, pr) = (psi_l[n], psi_r[n]);
            let load_l = load[0] + slope[0][0] * pl + slope[0][1] * pr;
            let load_r = load[1] + slope[1][0] * pl + slope[1][1] * pr;
            let free_l = wl + (tau_l[n] + load_l - viscous[0] * wl) * gain[0];
            let free_r = wr + (tau_r[n] + load_r - viscous[1] * wr) * gain[1];
            let new_vl = free_l.signum() * (free_l.abs() - stop[0]).max(0.0);
            let new_vr = free_r.signum() * (free_r.abs() - stop[1]).max(0.0);
            v_l[n] = new_vl;
            v_r[n] = new_vr;
            psi_l[n] = pl + new_vl * dt;
            psi_r[n] = pr + new_vr * dt;
            // The state x_{D+2+j} takes the slot of the reading x_j just used.
            read_psi_l[n] = psi_l[n];
            read_psi_r[n] = psi_r[n];
            read_v_l[n] = new_vl;
            read_v_r[n] = new_vr;
        }
        if (j + 1) % m == 0 {
            for n in 0..count {
                out_l[n * horizon + h] = psi_l[n];
                out_r[n * horizon + h] = psi_r[n];
            }
        }
    }
}
