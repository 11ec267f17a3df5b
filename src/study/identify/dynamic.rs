//! The dynamic experiment: torque excitation about the start pose, and the model's
//! prediction of the readings from it.
//!
//! A soft PD holds the start pose (with the grid's load at that pose as feedforward); on top of
//! it each motor gets a multisine (log-spaced frequencies, phases from the seeded stream),
//! then a train of one-sided torque steps: stretches of `stretch_s` in which the torque keeps
//! its sign (a base level plus steps of random level and length), the sign alternating from
//! stretch to stretch so that the motor swings about the pose. Within a stretch the gearbox's
//! play stays taken up on one side, so the windows that lie inside one ([`one_sided`]) show
//! the dead time and the torque lag without the backlash, which the model has not. The two
//! motors' levels and first signs are drawn independently, so a decoupled fit sees the other
//! motor as noise.
//!
//! The prediction ([`predict`]) is the model as MPPI's rollouts use it: from the reading at
//! tick k (angle; velocity given) and the torque loop's state, [`ActuatorModel::step`] once per
//! tick on the commands already sent. Convention (`D` = `delay_ticks`): the reading at tick k
//! describes the state of tick k - s (s = 1 on every plant here, the reading's age); the
//! model's step that starts from the state of tick t takes the command `u[t + 1 - D]` into its
//! torque loop, and that command moves the motors from the next step on. So a command sent at
//! tick k first changes the state of tick k + D + 1, which the reading of tick k + D + 2 shows.
//! The torque loop's state at every tick follows from the commands alone ([`torque_history`]).

use rand::RngExt;

use crate::control::mppi::model::{ActuatorModel, MotorState};
use crate::math::noise::SplitMix64;
use crate::plant::PlantError;
use crate::study::identify::drive::{Bench, Record};

/// How the excitation is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationPlan {
    /// Duration of the multisine, s.
    pub multisine_s: f64,
    /// Duration of the step train, s.
    pub steps_s: f64,
    /// Lowest and highest frequency of the multisine, Hz.
    pub band_hz: [f64; 2],
    /// Sines in the multisine.
    pub sines: usize,
    /// Amplitude of each sine, N m.
    pub sine_nm: f64,
    /// The base level of a one-sided stretch, N m.
    pub pulse_base_nm: f64,
    /// Largest step on top of the base, N m (levels drawn in [0, step_nm]).
    pub step_nm: f64,
    /// Shortest and longest step, s.
    pub step_length_s: [f64; 2],
    /// The length of a stretch of one sign, s (the first one half as long).
    pub stretch_s: f64,
    /// The holding PD: stiffness N m/rad, damping N m s/rad.
    pub kp: f64,
    /// See `kp`.
    pub kd: f64,
}

/// The right motor's stretch length over the left's (the golden ratio's 1.27...: sqrt phi).
pub const STRETCH_RATIO: f64 = 1.272_019_649_514_069;

/// A fit window: its first predicted reading's tick, and which motors' errors count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// The tick k: readings up to k fit the velocity, those after it are predicted.
    pub tick: usize,
    /// Per motor whether its error counts.
    pub motors: [bool; 2],
}

/// The excitation on top of the holding PD, per tick, and the ticks where a step starts.
pub fn excitation(
    plan: &ExcitationPlan,
    dt: f64,
    rng: &mut SplitMix64,
) -> (Vec<[f64; 2]>, Vec<usize>) {
    let n_sine = (plan.multisine_s / dt).round() as usize;
    let n_step = (plan.steps_s / dt).round() as usize;
    let k = plan.sines.max(1);
    let freqs: Vec<f64> = (0..k)
        .map(|j| {
            let x = if k == 1 {
                0.0
            } else {
                j as f64 / (k - 1) as f64
            };
            plan.band_hz[0] * (plan.band_hz[1] / plan.band_hz[0]).powf(x)
        })
        .collect();
    let phases: Vec<[f64; 2]> = (0..k)
        .map(|_| {
            let tau = 2.0 * std::f64::consts::PI;
            [tau * rng.random::<f64>(), tau * rng.random::<f64>()]
        })
        .collect();
    let mut out = Vec::with_capacity(n_sine + n_step);
    for t in 0..n_sine {
        let time = t as f64 * dt;
        // A half-second fade-in and fade-out keeps the start and the switch smooth.
        let fade = (time / 0.1)
            .min(1.0)
            .min((plan.multisine_s - time) / 0.1)
            .max(0.0);
        let mut u = [0.0; 2];
        for (f, ph) in freqs.iter().zip(&phases) {
            for m in 0..2 {
                u[m] += fade * plan.sine_nm * (2.0 * std::f64::consts::PI * f * time + ph[m]).sin();
            }
        }
        out.push(u);
    }
    let mut starts = Vec::new();
    let signs = [0, 1].map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 });
    // The right motor's stretches are longer by an irrational factor, so the two motors'
    // swings are not in step (a decoupled fit would take the coupling for inertia).
    let stretch = [1.0, STRETCH_RATIO].map(|r| (r * plan.stretch_s / dt).round().max(2.0) as usize);
    let mut level = [0.0; 2];
    let mut left = [0usize; 2];
    for t in 0..n_step {
        let mut u = [0.0; 2];
        for m in 0..2 {
            // Stretch j covers [(j - 1/2) L, (j + 1/2) L): the first is half as long, so the
            // swing is centred on the pose.
            let phase = t + stretch[m] / 2;
            let sign = if (phase / stretch[m]) % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            if left[m] == 0 || phase % stretch[m] == 0 {
                level[m] = plan.step_nm * rng.random::<f64>();
                let [a, b] = plan.step_length_s;
                left[m] = ((a + (b - a) * rng.random::<f64>()) / dt).round().max(1.0) as usize;
                if m == 0 {
                    starts.push(n_sine + t);
                }
            }
            left[m] -= 1;
            u[m] = signs[m] * sign * (plan.pulse_base_nm + level[m]);
        }
        out.push(u);
    }
    (out, starts)
}

/// Runs the excitation about the start pose, `hold` (N m) the holding torque fed forward.
///
/// # Errors
/// [`PlantError`] from the plant.
pub fn run(
    bench: &mut Bench<'_>,
    plan: &ExcitationPlan,
    hold: [f64; 2],
    rng: &mut SplitMix64,
) -> Result<(Record, Vec<usize>), PlantError> {
    let (exc, starts) = excitation(plan, bench.dt(), rng);
    let mut centre: Option<[f64; 2]> = None;
    let (kp, kd) = (plan.kp, plan.kd);
    let rec = bench.run("excitation", exc.len(), &mut |k, m| {
        let c = *centre.get_or_insert([m.psi[0], m.psi[1]]);
        let mut u = [0.0; 2];
        for i in 0..2 {
            u[i] = hold[i] + kp * (c[i] - m.psi[i]) - kd * m.psi_dot[i] + exc[k][i];
        }
        u
    })?;
    Ok((rec, starts))
}

/// Per motor whether its command keeps its sign over ticks `from..to` (a window that the
/// gearbox's play does not cross).
pub fn one_sided(commands: &[[f64; 2]], from: usize, to: usize) -> [bool; 2] {
    let span = &commands[from..to.min(commands.len())];
    [0, 1].map(|m| span.iter().all(|u| u[m] > 0.0) || span.iter().all(|u| u[m] < 0.0))
}

/// The torque the model's loop applies during each tick's step, from the commands alone:
/// `T[0] = 0`, `T[t + 1] = T[t] + a (clamp(u[t + 1 - D]) - T[t])`.
pub fn torque_history(
    model: &ActuatorModel,
    commands: &[[f64; 2]],
    delay: usize,
    lag: f64,
) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(commands.len());
    let mut t = [0.0; 2];
    for k in 0..commands.len() {
        out.push(t);
        let u = command_at(commands, (k + 1) as isize - delay as isize);
        for m in 0..2 {
            t[m] += lag * (model.admissible(m, u[m], 0.0) - t[m]);
        }
    }
    out
}

/// The command of tick `k`, zero before the first and after the last.
#[inline]
pub fn command_at(commands: &[[f64; 2]], k: isize) -> [f64; 2] {
    usize::try_from(k)
        .ok()
        .and_then(|k| commands.get(k).copied())
        .unwrap_or([0.0; 2])
}

/// The model's prediction of the readings of ticks k + 1 ..= k + horizon from the reading of
/// tick k with velocity `velocity` (the state of tick k - 1: readings here are one tick old),
/// written into `out`.
#[allow(clippy::too_many_arguments)]
pub fn predict(
    model: &ActuatorModel,
    rec: &Record,
    torque: &[[f64; 2]],
    delay: usize,
    lag: f64,
    dt: f64,
    k: usize,
    velocity: [f64; 2],
    out: &mut [[f64; 2]],
) {
    let t0 = torque[k.saturating_sub(1)];
    let mut motors = [0, 1].map(|m| MotorState {
        psi: rec.psi[k][m],
        psi_dot: velocity[m],
        torque: t0[m],
    });
    for (j, o) in out.iter_mut().enumerate() {
        // The step from the state of tick k - 1 + j takes u[k + j - D].
        let u = command_at(&rec.command, (k + j) as isize - delay as isize);
        model.step(&mut motors, u, dt, lag);
        *o = [motors[0].psi, motors[1].psi];
    }
}

/// The window fit's error of `model` on `rec`: per motor the RMS (rad) of the prediction of
/// the `horizon` readings after each window's tick k (the motors it counts), from the reading `past` ticks before
/// it. That first reading's velocity is the least-squares one (one secant step) for the `past`
/// readings up to k, so the prediction after k uses only readings up to k, and no velocity
/// estimate biases the parameters: a dead time or lag that is wrong shows in the past part's
/// velocity as much as in the future part.
#[allow(clippy::too_many_arguments)]
pub fn window_error(
    model: &ActuatorModel,
    rec: &Record,
    torque: &[[f64; 2]],
    delay: usize,
    lag: f64,
    dt: f64,
    windows: &[Window],
    (past, horizon): (usize, usize),
) -> [f64; 2] {
    const EPS: f64 = 0.01;
    let n = past + horizon;
    let mut a = vec![[0.0; 2]; n];
    let mut b = vec![[0.0; 2]; n];
    let mut sum = [0.0; 2];
    let mut count = [0usize; 2];
    for w in windows {
        let s = w.tick - past;
        // The guess: the least-squares slope of the readings s - 3 ..= s + 3 (all up to k).
        let mut v = [0, 1].map(|m| {
            (1..=3)
                .map(|j| j as f64 * (rec.psi[s + j][m] - rec.psi[s - j][m]))
                .sum::<f64>()
                / (28.0 * dt)
        });
        // Gauss-Newton on each motor's velocity against the past readings (finite-difference
        // sensitivity, steps of at most 0.5 rad/s: friction makes the response piecewise), the
        // best velocity seen kept.
        let mut best = (v, [f64::INFINITY; 2]);
        for _ in 0..3 {
            predict(model, rec, torque, delay, lag, dt, s, v, &mut a);
            predict(
                model,
                rec,
                torque,
                delay,
                lag,
                dt,
                s,
                v.map(|x| x + EPS),
                &mut b,
            );
            for m in 0..2 {
                let (mut gr, mut gg, mut rr) = (0.0, 0.0, 0.0);
                for j in 0..past {
                    let r = a[j][m] - rec.psi[s + j + 1][m];
                    let g = (b[j][m] - a[j][m]) / EPS;
                    gr += g * r;
                    gg += g * g;
                    rr += r * r;
                }
                if rr < best.1[m] {
                    best.0[m] = v[m];
                    best.1[m] = rr;
                }
                if gg > 0.0 {
                    v[m] -= (gr / gg).clamp(-0.5, 0.5);
                }
            }
        }
        let v = best.0;
        predict(model, rec, torque, delay, lag, dt, s, v, &mut a);
        for m in (0..2).filter(|&m| w.motors[m]) {
            for j in past..n {
                sum[m] += (a[j][m] - rec.psi[s + j + 1][m]).powi(2);
            }
            count[m] += horizon;
        }
    }
    [0, 1].map(|m| (sum[m] / count[m].max(1) as f64).sqrt())
}
