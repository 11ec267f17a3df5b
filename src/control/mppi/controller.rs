//! The MPPI controller itself: the tick of Algorithm 1 over the rollout chunks (on the worker
//! pool when asked), the weights and update of Eq. (4), the actuator PD and the warm start.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use nalgebra::{Matrix2, Vector2};

use crate::control::joint_model::{Observer, input_matrix};
use crate::control::pd_cbf::Barrier;

use crate::control::pool::WorkerPool;
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;
use crate::math::noise;
use crate::settings::SettingError;

use super::actuator::{Loop, Prediction, scratch_rows};
use super::model::{MAX_MODEL_DELAY, MotorState};
use super::rollout::*;
use super::settings::*;
use super::weights::path_integral_weights;

/// The MPPI actuation controller (Algorithm 1).
///
/// ```
/// use std::sync::Arc;
/// use ankle_mppi::control::{Controller, JointReference, Measurement};
/// use ankle_mppi::mapping::{Mapping, OutsideWorkspace};
/// use ankle_mppi::control::mppi::{Mppi, MppiSettings};
/// use nalgebra::{Matrix2, Vector2};
///
/// struct Linear; // q = A psi
/// const A: Matrix2<f64> = Matrix2::new(0.5, 0.5, 0.7, -0.7);
/// impl Mapping for Linear {
///     fn name(&self) -> &str { "linear" }
///     fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
///         Ok(A * psi)
///     }
///     fn joint_and_jacobian(&self, psi: Vector2<f64>)
///         -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> { Ok((A * psi, A)) }
/// }
///
/// let mut mppi = Mppi::new(MppiSettings::default(), Arc::new(Linear)).unwrap();
/// let m = Measurement { psi: Vector2::zeros(), psi_dot: Vector2::zeros() };
/// mppi.reset(&m);
/// let r = JointReference { q: Vector2::new(0.2, 0.0), q_dot: Vector2::zeros() };
/// let (command, status) = mppi.tick(&m, &r, None);
/// assert!(command.torque.iter().all(|t| t.is_finite()));
/// assert!(status.rollouts_evaluated > 0);
/// ```
pub struct Mppi {
    pub(super) settings: MppiSettings,
    pub(super) mapping: Arc<dyn Mapping>,
    /// Ticks since the last reset (the key of the random streams).
    pub(super) ticks: u64,
    pub(super) cache: Cache,
    /// The worker threads, when `threads` asks for more than one.
    pub(super) pool: Option<WorkerPool>,
    /// Whether ticks record [`TickPhases`].
    pub(super) profiling: bool,
    pub(super) phases: TickPhases,
    /// psi^d, the integral of the applied u_0; `None` until the first reset or tick.
    pub(super) psi_desired: Option<Vector2<f64>>,
    /// Rollouts the last tick's update used (the valid prefix of costs and weights).
    pub(super) used: usize,
    /// The temperature in use: `settings.temperature`, or the adaptive one
    /// ([`MppiSettings::ess_target`]).
    pub(super) temperature: f64,
    /// Control periods per rollout step (`rollout_dt_s` / `dt`), fixed at [`Mppi::new`].
    pub(super) substeps: usize,
    /// Under the actuator model: its numbers as the loop reads them.
    pub(super) actuator: Option<Loop>,
    /// The commands sent and not yet in the torque loop (the last D, a ring from `sent_next`).
    pub(super) in_flight: [[f64; 2]; MAX_MODEL_DELAY],
    pub(super) sent_next: usize,
    /// The model's applied torque at the state of the latest reading (the lag's state, run on
    /// the commands sent).
    pub(super) torque_origin: [f64; 2],
    /// The shield's disturbance observer ([`MppiSettings::shield_observer_hz`]).
    pub(super) observer: Observer,
}

/// The threads a controller asking for `threads` (0: every CPU) runs on: at most the CPUs this
/// process may use. More only wait on each other (256 threads on 2 CPUs ran a tick about 500
/// times slower), and the commands do not depend on the count (`same_seed_same_commands_bit_for_bit`),
/// so the cap changes no trace: a scenario that asks for 4 runs alike on a 2-CPU machine
/// rather than being refused there. The first cap in a process is said on stderr.
fn worker_threads(threads: usize) -> usize {
    static SAID: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let cpus = std::thread::available_parallelism().map_or(1, usize::from);
    match threads {
        0 => cpus,
        n if n > cpus => {
            if !SAID.swap(true, std::sync::atomic::Ordering::Relaxed) {
                eprintln!(
                    "warning: MPPI threads = {n} is more than the {cpus} CPU(s) this process may \
                     use: its rollouts run on {cpus} (the commands do not depend on the thread \
                     count; threads beyond the CPUs only wait on each other)"
                );
            }
            cpus
        }
        n => n,
    }
}

impl Mppi {
    /// A controller with the given settings, evaluating rollouts through `mapping`.
    ///
    /// # Errors
    /// [`SettingError::Invalid`] from [`MppiSettings::validate`].
    pub fn new(settings: MppiSettings, mapping: Arc<dyn Mapping>) -> Result<Self, SettingError> {
        settings.validate()?;
        let threads = worker_threads(settings.threads);
        let substeps = settings.substeps().unwrap_or(1);
        let actuator = (settings.rollout_model == RolloutModel::Actuator).then(|| {
            Loop::new(
                &settings.model,
                settings.kp,
                settings.kd,
                settings.dt,
                substeps,
            )
        });
        let rows = actuator.map_or(0, |l| scratch_rows(l.delay, settings.horizon));
        Ok(Self {
            ticks: 0,
            temperature: settings.temperature,
            cache: Cache::new(settings.rollouts, settings.horizon, rows),
            substeps,
            actuator,
            in_flight: [[0.0; 2]; MAX_MODEL_DELAY],
            sent_next: 0,
            torque_origin: [0.0; 2],
            observer: Observer::new(settings.shield_observer_hz),
            pool: (threads > 1).then(|| WorkerPool::new(threads - 1)),
            profiling: false,
            phases: TickPhases::default(),
            settings,
            mapping,
            psi_desired: None,
            used: 0,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &MppiSettings {
        &self.settings
    }

    /// Threads that evaluate rollouts in a tick with at least `parallel_min_rollouts`.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, WorkerPool::threads)
    }

    /// Turns the per-phase clocks on or off (off by default: they add a few clock reads per
    /// chunk). Phases are recorded only for ticks that run on one thread.
    pub fn set_profiling(&mut self, on: bool) {
        self.profiling = on;
    }

    /// Where the last tick's time went (zero unless profiling is on).
    pub fn last_phases(&self) -> &TickPhases {
        &self.phases
    }

    /// The normalised weights w_n of the rollouts the last tick's update used (Eq. 4): those
    /// evaluated, less an unpaired last one under mirrored pairs. They sum to one, or are all
    /// zero if no rollout had a finite cost.
    pub fn last_weights(&self) -> &[f64] {
        &self.cache.weights[..self.used]
    }

    /// The cumulative costs S_n of the rollouts the last tick's update used; +inf marks a
    /// rollout whose cost was not finite (e.g. it left the mapping's workspace).
    pub fn last_costs(&self) -> &[f64] {
        &self.cache.costs[..self.used]
    }

    /// The nominal input sequence u_0..u_{T-1} (rad/s) that warm-starts the next tick,
    /// i.e. after the shift.
    pub fn nominal_inputs(&self) -> &[Vector2<f64>] {
        &self.cache.nominal
    }

    /// u_ref = J(psi)^-1 q_dot^d, the actuator velocity that moves the joints at the
    /// reference's velocity from psi; zero where J is not available or not invertible.
    fn reference_input(&self, psi: Vector2<f64>, q_dot: Vector2<f64>) -> Vector2<f64> {
        if q_dot == Vector2::zeros() {
            return Vector2::zeros();
        }
        self.mapping
            .joint_and_jacobian(psi)
            .ok()
            .and_then(|(_, jacobian)| jacobian.try_inverse())
            .map(|inverse| inverse * q_dot)
            .filter(|u| u.iter().all(|x| x.is_finite()))
            .unwrap_or_else(Vector2::zeros)
    }

    /// The desired actuator angles psi^d (rad), if the controller has been started.
    pub fn psi_desired(&self) -> Option<Vector2<f64>> {
        self.psi_desired
    }

    /// Under the actuator model: the prediction from reading `m` over the dead time with the
    /// commands in flight (the Smith predictor of `rollout_origin = "predicted"`).
    fn predict(&self, m: &Measurement) -> Option<Prediction> {
        let model = self.actuator.as_ref()?;
        let reading = [0, 1].map(|i| MotorState {
            psi: m.psi[i],
            psi_dot: m.psi_dot[i],
            torque: self.torque_origin[i],
        });
        let mut in_flight = [[0.0; 2]; MAX_MODEL_DELAY];
        for (k, slot) in in_flight[..model.delay].iter_mut().enumerate() {
            *slot = self.in_flight[(self.sent_next + k) % model.delay];
        }
        let psi_desired = self.psi_desired.unwrap_or(m.psi);
        Some(Prediction::new(
            &self.settings.model,
            reading,
            &in_flight[..model.delay],
            psi_desired.into(),
            model.dt,
            model.lag,
        ))
    }

    /// The predicted motor angles and velocities now, under the actuator model: the reading
    /// `m` brought forward over the dead time with the commands in flight.
    pub fn predicted_state(&self, m: &Measurement) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let model = self.actuator.as_ref()?;
        let (psi, psi_dot) = self.predict(m)?.last(model.delay);
        Some((psi.into(), psi_dot.into()))
    }

    /// `torque` through the barrier of [`MppiSettings::shield_rate`], when it is on and there
    /// are limits (its model: the motors' inertias of `[controller.model]`, the disturbance
    /// observer's estimate of what that leaves out); else `torque` itself.
    fn shielded(
        &mut self,
        torque: Vector2<f64>,
        jacobian: &Matrix2<f64>,
        q: Vector2<f64>,
        q_dot: Vector2<f64>,
        limits: Option<&JointLimits>,
    ) -> Vector2<f64> {
        let (Some(rate), Some(limits)) = (self.settings.shield_rate, limits) else {
            return torque;
        };
        let jb = input_matrix(jacobian, self.settings.model.inertia_kgm2.0);
        let d = self.observer.estimate(q_dot);
        let barrier = Barrier {
            rate,
            margin_rad: 0.0,
        };
        let filtered = barrier.filter(torque, &jb, q, q_dot, d, limits);
        self.observer.record(q_dot, jb * filtered, d);
        filtered
    }

    /// Records the command sent at this tick (reading `m`): the oldest command in flight
    /// enters the model's torque loop at the reading's state, and `torque` joins the ring.
    fn sent(&mut self, m: &Measurement, torque: Vector2<f64>) {
        let Some(model) = self.actuator else {
            return;
        };
        let entering = if model.delay == 0 {
            torque.into()
        } else {
            self.in_flight[self.sent_next]
        };
        for i in 0..2 {
            let a = self.settings.model.admissible(i, entering[i], m.psi_dot[i]);
            self.torque_origin[i] += model.lag * (a - self.torque_origin[i]);
        }
        if model.delay > 0 {
            self.in_flight[self.sent_next] = torque.into();
            self.sent_next = (self.sent_next + 1) % model.delay;
        }
    }
}

/// The steps of a tick that need the whole controller.
impl Mppi {
    /// Step 5: Eq. (4)'s weights over the first `used` rollouts, the adaptive temperature
    /// (with an ESS target), and u <- u + sum w du. Returns how many rollouts had a finite
    /// cost (with none, u is left as it was).
    fn update_plan(&mut self, used: usize) -> usize {
        let horizon = self.settings.horizon;
        let c = &mut self.cache;
        let finite =
            path_integral_weights(&c.costs[..used], self.temperature, &mut c.weights[..used]);
        if self.settings.ess_target > 0.0 && finite > 0 {
            // ESS of the normalised weights, as a fraction of the rollouts used.
            let ess = 1.0 / c.weights[..used].iter().map(|w| w * w).sum::<f64>();
            let step =
                self.settings.temperature_rate * (self.settings.ess_target - ess / used as f64);
            self.temperature =
                (self.temperature * step.exp()).clamp(MIN_TEMPERATURE, MAX_TEMPERATURE);
        }
        if finite > 0 {
            with_horizon!(horizon, T => weighted_update::<T>(c, used));
            for (h, u) in c.nominal.iter_mut().enumerate() {
                *u += Vector2::new(c.step_left[h], c.step_right[h]);
            }
        }
        finite
    }

    /// Warm start for the next tick: u_h <- u_{h+1}, the last element repeated, so a
    /// velocity plan (a ramp, a sine) carries on past the horizon instead of being pulled
    /// to zero at every shift. With rollout steps of m ticks the plan moves on by one tick,
    /// a fraction 1/m of a step.
    fn shift_plan(&mut self) {
        let c = &mut self.cache;
        let substeps = self.substeps;
        if substeps == 1 {
            c.nominal.copy_within(1.., 0);
            if self.settings.shift == Shift::Zero
                && let Some(last) = c.nominal.last_mut()
            {
                *last = Vector2::zeros();
            }
        } else {
            let a = 1.0 / substeps as f64;
            for h in 1..c.nominal.len() {
                let (prev, next) = (c.nominal[h - 1], c.nominal[h]);
                c.nominal[h - 1] = prev + (next - prev) * a;
            }
            if self.settings.shift == Shift::Zero
                && let Some(last) = c.nominal.last_mut()
            {
                *last *= 1.0 - a;
            }
        }
    }
}

impl Controller for Mppi {
    fn name(&self) -> &str {
        "mppi"
    }

    /// Re-seed the perturbation generator from `settings.seed`, zero the nominal sequence,
    /// set psi^d to the measured psi and forget the last tick's costs.
    fn reset(&mut self, m: &Measurement) {
        self.ticks = 0;
        self.cache.nominal.fill(Vector2::zeros());
        self.cache.costs.fill(f64::INFINITY);
        self.cache.weights.fill(0.0);
        self.psi_desired = Some(m.psi);
        self.used = 0;
        self.temperature = self.settings.temperature;
        self.in_flight = [[0.0; 2]; MAX_MODEL_DELAY];
        self.sent_next = 0;
        self.torque_origin = [0.0; 2];
        self.observer.reset();
    }

    /// One iteration of Algorithm 1 (see the module docs). A tick before any reset first
    /// resets at `m`. The reference velocity `r.q_dot` is used only under
    /// [`MppiSettings::velocity_feedforward`]; Eq. (6) tracks position.
    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        if self.psi_desired.is_none() {
            self.reset(m);
        }
        let rollouts = self.settings.rollouts;
        let chunk = self.settings.chunk_rollouts;
        let prediction = self.predict(m);
        let origin = match (self.settings.rollout_origin, &prediction, &self.actuator) {
            (RolloutOrigin::Desired, ..) => self.psi_desired.unwrap_or(m.psi),
            (RolloutOrigin::Predicted, Some(p), Some(model)) => p.last(model.delay).0.into(),
            _ => m.psi,
        };

        let horizon = self.settings.horizon;
        let deadline = self.settings.deadline_s;
        let (lower, upper) = limits.map_or(([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]), |l| {
            (l.lower().into(), l.upper().into())
        });
        // What the cost compares step h with: q^d, previewed along the horizon under the
        // velocity feedforward, and u_h less the feedforward's centre u_ref.
        let (reference_velocity, input_offset) = if self.settings.velocity_feedforward {
            (r.q_dot, self.reference_input(origin, r.q_dot))
        } else {
            (Vector2::zeros(), Vector2::zeros())
        };
        let c = &mut self.cache;
        let control = ControlTerms::new(&self.settings, self.temperature);
        c.pattern.fill(
            &c.nominal,
            r.q,
            reference_velocity,
            input_offset,
            (
                self.settings.rollout_dt(),
                self.actuator.map_or(0.0, |l| l.delay as f64 * l.dt),
            ),
            &control,
        );
        let ptrs = CachePtrs::new(&mut self.cache, rollouts, horizon);
        let inputs = TickInputs {
            settings: &self.settings,
            mapping: self.mapping.as_ref(),
            origin,
            pattern: &self.cache.pattern,
            control,
            lower,
            upper,
            noise_key: noise::tick_key(self.settings.seed, self.ticks),
            actuator: prediction.as_ref().zip(self.actuator.as_ref()),
        };
        self.ticks += 1;
        self.phases = TickPhases::default();
        let parallel = self
            .pool
            .as_ref()
            .filter(|_| rollouts >= self.settings.parallel_min_rollouts);

        let serial = parallel.is_none();

        // Steps 1-4 chunk by chunk ([`evaluate_chunks`]).
        let phases = (self.profiling && serial).then_some(&mut self.phases);
        let evaluated = evaluate_chunks(
            &inputs,
            &ptrs,
            parallel,
            (rollouts, chunk),
            (start, deadline),
            phases,
        );
        let timed_out = evaluated < rollouts;
        // With mirrored pairs an unpaired last rollout (an odd N, or a deadline after an odd
        // number of rollouts) would put its draw into u uncancelled: the update leaves it out.
        let used = if self.settings.sampling == Sampling::Antithetic && evaluated >= 2 {
            evaluated & !1
        } else {
            evaluated
        };
        self.used = used;
        let weighting_start = self.profiling.then(Instant::now);

        // Step 5, Eq. (4), over the evaluated (and, with pairs, paired) rollouts only.
        let finite = self.update_plan(used);
        if let Some(t0) = weighting_start
            && serial
        {
            self.phases.weighting_s = t0.elapsed().as_secs_f64();
        }

        // Step 6: integrate u_0 into psi^d and close the actuator PD on it.
        let u0 = self.cache.nominal[0];
        let mut psi_desired = self.psi_desired.unwrap_or(m.psi) + u0 * self.settings.dt;
        if let Some(lead) = self.settings.max_position_lead {
            for i in 0..2 {
                psi_desired[i] = psi_desired[i].clamp(m.psi[i] - lead, m.psi[i] + lead);
            }
        }
        self.psi_desired = Some(psi_desired);
        let torque = self.settings.kp * (psi_desired - m.psi) + self.settings.kd * (u0 - m.psi_dot);

        self.shift_plan();

        let mut fault = (finite == 0).then_some(TickFault::NoFiniteRollout);
        let mut torque = torque;
        let (q_estimate, q_dot_estimate) = match self.mapping.joint_and_jacobian(m.psi) {
            Ok((q, jacobian)) => {
                let q_dot = jacobian * m.psi_dot;
                torque = self.shielded(torque, &jacobian, q, q_dot, limits);
                (q, q_dot)
            }
            Err(outside) => {
                fault = Some(TickFault::OutsideWorkspace(outside));
                let nan = Vector2::repeat(f64::NAN);
                (nan, nan)
            }
        };
        self.sent(m, torque);

        let command = Command {
            torque,
            psi_desired,
            psi_dot_desired: u0,
            q_estimate,
            q_dot_estimate,
        };
        let status = TickStatus {
            compute_s: start.elapsed().as_secs_f64(),
            timed_out,
            rollouts_evaluated: evaluated,
            fault,
        };
        (command, status)
    }

    /// On a held reading ([`crate::control::guard`]) MPPI does not optimise from a stale
    /// state: psi^d and the nominal sequence are held, and the actuator PD pulls toward the
    /// held psi^d from the held reading, tau = Kp (psi^d - psi) - Kd psi_dot (the lost motor's
    /// velocity is zero). The tick still counts, so the draws stay keyed by time.
    fn tick_held(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let Some(psi_desired) = self.psi_desired else {
            return self.tick(m, r, limits);
        };
        self.ticks += 1;
        let torque = self.settings.kp * (psi_desired - m.psi) - self.settings.kd * m.psi_dot;
        self.sent(m, torque);
        let nan = Vector2::repeat(f64::NAN);
        let (q_estimate, q_dot_estimate) = self
            .mapping
            .joint_and_jacobian(m.psi)
            .map_or((nan, nan), |(q, jacobian)| (q, jacobian * m.psi_dot));
        let command = Command {
            torque,
            psi_desired,
            psi_dot_desired: Vector2::zeros(),
            q_estimate,
            q_dot_estimate,
        };
        (command, TickStatus::direct(start, None))
    }
}

/// The update sum_n w_n du_{n,h} of u over the first `used` rollouts into
/// [`Cache::step_left`] and [`Cache::step_right`], for the horizon `T` (0: read at run time).
/// Rollout by rollout, so that the 2T sums (each in rollout order) are independent chains the
/// CPU overlaps; h outside n made one chain of 2NT dependent additions.
fn weighted_update<const T: usize>(c: &mut Cache, used: usize) {
    let horizon = if T == 0 { c.step_left.len() } else { T };
    let (step_left, step_right) = (&mut c.step_left[..horizon], &mut c.step_right[..horizon]);
    step_left.fill(0.0);
    step_right.fill(0.0);
    for ((&w, du_left), du_right) in c.weights[..used]
        .iter()
        .zip(c.perturbation_left.chunks_exact(horizon))
        .zip(c.perturbation_right.chunks_exact(horizon))
    {
        for h in 0..horizon {
            step_left[h] += w * du_left[h];
            step_right[h] += w * du_right[h];
        }
    }
}

/// Steps 1-4 of Algorithm 1 chunk by chunk, on the worker pool or on this thread: at least
/// one chunk is always evaluated so that every tick improves u, and the clock is read only
/// between chunks, against `deadline` from `start`. Returns the rollouts evaluated, always a
/// prefix of them; `phases` (this thread only) gets the phase times.
fn evaluate_chunks(
    inputs: &TickInputs<'_>,
    ptrs: &CachePtrs,
    parallel: Option<&WorkerPool>,
    (rollouts, chunk): (usize, usize),
    (start, deadline): (Instant, f64),
    phases: Option<&mut TickPhases>,
) -> usize {
    let chunks = rollouts.div_ceil(chunk);
    if let Some(pool) = parallel {
        // Chunks are handed out in order, and a thread checks the clock before taking
        // one, so the chunks evaluated are always a prefix 0..taken.
        let next = AtomicUsize::new(0);
        pool.run(&|_| {
            loop {
                if next.load(Ordering::Relaxed) > 0
                    && deadline.is_finite()
                    && start.elapsed().as_secs_f64() > deadline
                {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= chunks {
                    break;
                }
                // SAFETY: chunk k went to this thread alone (fetch_add), and the cache
                // outlives `run`.
                let out = unsafe { ptrs.rollouts(k * chunk, ((k + 1) * chunk).min(rollouts)) };
                evaluate_rollouts(inputs, out, &mut Laps::new(None));
            }
        });
        (next.into_inner().min(chunks) * chunk).min(rollouts)
    } else {
        let mut laps = Laps::new(phases);
        let mut evaluated = 0;
        while evaluated < rollouts {
            let last = (evaluated + chunk).min(rollouts);
            // SAFETY: one range at a time, inside the cache, which outlives it.
            let out = unsafe { ptrs.rollouts(evaluated, last) };
            evaluate_rollouts(inputs, out, &mut laps);
            evaluated = last;
            // No clock read without a deadline (offline runs): the answer is known.
            if evaluated < rollouts
                && deadline.is_finite()
                && start.elapsed().as_secs_f64() > deadline
            {
                break;
            }
        }
        evaluated
    }
}
