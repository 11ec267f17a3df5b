//! The MPPI actuation controller of the paper (Sec. III-C, Algorithm 1).
//!
//! The MPPI state is the actuator angle pair psi = (psi_left, psi_right) and the control input
//! u is the desired actuator velocity psi_dot^d. Each control tick:
//!
//! 1. psi_0 <- measured psi; draw perturbations dpsi_dot_{n,h} ~ N(0, nu) for every rollout
//!    n < N and step h < T. By default they come in antithetic pairs, dpsi_dot_{2k+1} =
//!    -dpsi_dot_{2k} (see [`Sampling`]): every sequence is still N(0, nu), and the noise that
//!    independent draws leave in the update of step 5 cancels at rest.
//! 2. Roll out, Eq. (5): psi_{n,h+1} = psi_{n,h} + (u_h + dpsi_dot_{n,h}) dt, where u is the
//!    nominal sequence warm-started from the previous tick.
//! 3. Map every rollout state to the joint space, q_{n,h+1} = f(psi_{n,h+1})
//!    ([`Mapping::joint_batch`]): rollouts are judged in joint space, not actuator space.
//! 4. Cost, Eqs. (6) and (3), summed over the horizon into S_n:
//!
//!    l = w_track |q^d - q(psi)|^2 + P * I[q(psi) outside the limits]
//!      + (1 - 1/nu)/2 du^T R du + u^T R du + 1/2 u^T R u,
//!
//!    with u replaced by u - u_ref, u_ref = J^-1 q_dot^d, under
//!    [`MppiSettings::velocity_feedforward`] (off by default).
//!
//!    A rollout state the mapping cannot evaluate (NaN: outside its workspace) makes
//!    S_n = +inf, and so does any other non-finite cost.
//!
//! 5. Update, Eq. (4): w_n = exp(-(S_n - S_min)/lambda) / sum_m exp(-(S_m - S_min)/lambda),
//!    u_h <- u_h + sum_n w_n du_{n,h}.
//! 6. Output psi_dot^d = u_0, psi^d <- psi^d + u_0 dt, and the actuator PD
//!    tau = Kp (psi^d - psi) + Kd (psi_dot^d - psi_dot), psi^d starting at the measured psi
//!    on reset; then shift u one step for the next tick's warm start, u_h <- u_{h+1} with the
//!    last element repeated.
//!
//! Rollouts are evaluated in chunks (sample, roll out, batch-map, cost), and the wall clock is
//! checked between chunks: past the deadline (the paper's 0.85 ms timeout) the tick stops and
//! updates u from the rollouts it has (an "anytime" MPPI). Every buffer lives in a cache
//! allocated once in [`Mppi::new`]; a tick allocates nothing (`tests/mppi_alloc.rs` counts).
//! With `threads` > 1 the chunks are shared out over a worker pool built once with the
//! controller ([`crate::control::pool`]). Rollout n's draws depend only on (seed, tick k, n) (its
//! own random stream, or its pair's, [`crate::control::noise`]), so neither the chunk size nor the
//! thread count changes a command.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use nalgebra::Vector2;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::control::noise;
use crate::control::pool::WorkerPool;
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;

/// Settings of the MPPI controller. Defaults are the paper's Sec. IV-B values where it gives
/// them; the rest are documented choices.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MppiSettings {
    /// Rollouts N sampled per tick. Default 200 (paper: as many as fit in 1 kHz).
    pub rollouts: usize,
    /// Prediction horizon T in steps. Default 3.
    pub horizon: usize,
    /// Rollout time step dt in seconds, also the control period used to integrate psi^d.
    /// Default 0.001 (1 kHz).
    pub dt: f64,
    /// Exploration variance nu of the Gaussian perturbation of the desired actuator velocity,
    /// dpsi_dot ~ N(0, nu) per actuator, in rad^2/s^2. The paper uses the same nu in the
    /// (1 - 1/nu) factor of Eq. (3). Default 9 (standard deviation 3 rad/s).
    pub exploration_variance: f64,
    /// Temperature lambda of the path-integral weights, Eq. (4): lower is more selective.
    /// Default 0.1 (the paper's step tests; it used 1.0 against limits to damp vibration).
    pub temperature: f64,
    /// Weight of the squared joint tracking error |q^d - q|^2 in Eq. (6), per rad^2.
    /// Default 1000.
    pub tracking_weight: f64,
    /// Cost P added per rollout step whose joint state lies outside the limits (the indicator
    /// term of Eq. 6). Default 1e6.
    pub limit_penalty: f64,
    /// Diagonal of the control weight R of Eq. (3), (left, right), in s^2/rad^2 (cost per
    /// (rad/s)^2). The paper gives no value. Default 0.06 each, tuned on the MuJoCo ankle
    /// (0.2 rad step of Fig. 4, lambda 0.1, and the limit step of Fig. 5c-d, lambda 1; exact
    /// mapping, kp 2000, kd 20, rollouts from psi^d, antithetic sampling, N = 200; ranges and
    /// largest values over seeds 1-4):
    ///
    /// | R    | settling   | overshoot | steady RMS | violation at a 0.15 rad limit |
    /// |------|------------|-----------|------------|-------------------------------|
    /// | 0.03 | 32-46 ms   | 18 mrad   | 0.05 mrad  | 30 mrad                       |
    /// | 0.05 | 45-50 ms   | 2.0 mrad  | 0.05 mrad  | 9.3 mrad                      |
    /// | 0.06 | 55-59 ms   | 0.4 mrad  | 0.05 mrad  | 0.9 mrad                      |
    /// | 0.07 | 60-67 ms   | 1.8 mrad  | 0.05 mrad  | 0.6 mrad                      |
    /// | 0.08 | 69-369 ms  | 5.0 mrad  | 0.8 mrad   | 1.2 mrad                      |
    /// | 0.1  | 1.2-1.9 s  | 5.4 mrad  | 1.6 mrad   | 0.5 mrad                      |
    ///
    /// R sets the arrival speed: below 0.06 the joints reach a limit at up to ~10 rad/s,
    /// faster than a 3 ms horizon and 45 N m motors can brake for, and the violation depends
    /// on the draw (0-9 mrad at 0.05). From about 0.08 on, u no longer comes to rest: the
    /// joints wander by about 1 mrad (pairs or not) and the step may take a second to stay in
    /// its band. Eq. (3) read as Williams et al.'s control cost with Sigma = lambda R^-1 would
    /// give R = lambda.
    pub control_weight: [f64; 2],
    /// Actuator PD stiffness Kp in N m/rad, tau = Kp (psi^d - psi) + Kd (psi_dot^d - psi_dot).
    /// Default 2000 (the paper gives no value): a stiff actuator loop (about 240 rad/s with the
    /// 0.03 kg m^2 rotors plus the foot, slightly over-damped with `kd`), so the motors follow
    /// psi^d closely and stop where MPPI stops them at a joint limit. With 300 N m/rad the
    /// motors' lag let the foot run 5-10 mrad past a limit.
    pub kp: f64,
    /// Actuator PD damping Kd in N m s/rad. Default 20.
    pub kd: f64,
    /// Wall-time budget of one tick in seconds (the paper's 0.85 ms timeout). Past it the
    /// tick evaluates no further chunk of rollouts and updates u from those it has; the first
    /// chunk is always evaluated, so every tick improves u. `inf` disables it. Default 0.00085.
    pub deadline_s: f64,
    /// Rollouts per chunk: how many are rolled out, batch-mapped and costed between two
    /// deadline checks. Default 32 (the deadline overshoots by at most one chunk's time).
    pub chunk_rollouts: usize,
    /// Anti-windup bound on |psi^d - psi| per actuator, in radians: psi^d is clamped to within
    /// it of the measured psi after integration, so a blocked or saturated motor does not wind
    /// the reference away. `None` (the default) integrates psi^d freely, as the paper does.
    pub max_position_lead: Option<f64>,
    /// Where each tick's rollouts start (psi_0 of Algorithm 1): `"measured"`, the measured
    /// actuator angles as in the paper, or `"desired"`, the integrated command psi^d, whose
    /// dynamics Eq. (5) describes exactly (the actuator PD's lag then stays out of the model).
    /// Default "desired": on the MuJoCo ankle, rollouts from the measured psi (which lags
    /// psi^d) keep pushing psi^d after the foot arrives; with R = 0.05 that ran 50 mrad through
    /// a joint limit and, for smaller R, wound psi^d away until the motors saturated. The cost
    /// is still evaluated on q(psi) through the mapping, and psi^d is re-anchored on the
    /// measurement at every reset.
    pub rollout_origin: RolloutOrigin,
    /// Seed of the perturbations ([`crate::control::noise`]: one SplitMix64 stream per rollout and
    /// tick, keyed by the seed and the ticks since [`Controller::reset`]). Default 0.
    pub seed: u64,
    /// Threads that evaluate rollouts, the calling one included: 1 (the default) evaluates
    /// every rollout on the caller; 0 takes every CPU the process may use. Extra threads are
    /// spawned once, in [`Mppi::new`], and used only for ticks with at least
    /// `parallel_min_rollouts` rollouts. The commands do not depend on it.
    pub threads: usize,
    /// Fewest rollouts N for which a tick uses the worker threads. Default 2000, a
    /// conservative choice: `ankle-mppi bench` times back-to-back ticks, where a spinning
    /// worker made two threads faster from N = 50 on the 2-CPU bench machine, but in a 1 kHz
    /// loop an idle worker parks after ~20-50 us and each tick must wake it, and a shared
    /// second CPU may not be free; from N = 2000 (~240 us per tick) that costs little.
    pub parallel_min_rollouts: usize,
    /// How the N perturbation sequences are drawn: `"antithetic"` pairs (the default) or
    /// `"independent"` draws. See [`Sampling`].
    pub sampling: Sampling,
    /// Follow a moving reference without lag: centre the control cost of Eq. (3) on the
    /// actuator velocity that the reference's own velocity asks for, u_ref = J(psi_0)^-1
    /// q_dot^d (J = dq/dpsi from the mapping at the rollouts' start), so that R penalises
    /// u - u_ref instead of u, and compare rollout step h with the reference extrapolated to
    /// its time, q^d + q_dot^d (h + 1) dt. Default false (the paper's Eqs. 3 and 6).
    ///
    /// Without it R pulls u toward zero at every tick, so a moving reference is followed with
    /// a lag that balances that pull against the tracking cost: on the MuJoCo ankle, 8 mrad at
    /// 0.6 rad/s (about 14 ms) in the spline of Fig. 6, roll RMSE 2.2 mrad (paper 1.2). With
    /// it, 0.24-0.26 mrad; the clipped sine of Fig. 7 is tracked to 3.0 mrad RMS in roll
    /// against the clipped reference instead of 7.6, still without crossing the limits (seeds
    /// 1-3, network mapping; `scenarios/spline_feedforward.toml`, `sine_feedforward.toml`).
    /// While a reference lies beyond a limit, u_ref keeps asking to move into it; the limit
    /// penalty of Eq. (6) holds. A step's reference has no velocity, so steps are unchanged,
    /// bit for bit. Where the mapping gives no invertible Jacobian, u_ref is zero.
    pub velocity_feedforward: bool,
}

/// How MPPI draws its N perturbation sequences. Either way each sequence is Gaussian with
/// variance nu per actuator and step, as Algorithm 1 asks; they differ in how the sequences of
/// one tick are correlated, which the paper does not say.
///
/// At rest the costs S_n differ mostly by terms even in the perturbation (the
/// (1 - 1/nu)/2 du^T R du term of Eq. 3 spreads them over several lambda at lambda = 0.1, and
/// the tracking cost is almost flat there), so independent draws make the update
/// sum_n w_n du_n a random vector of size ~ sigma / sqrt(N_eff): psi^d then jitters by about
/// 1 mrad RMS at N = 200 on the ankle, and the jitter falls only as 1 / sqrt(N). Mirrored
/// pairs (antithetic variates; "mirrored sampling" in evolution strategies) give both members
/// of a pair the same even terms, so that part of the update cancels exactly and only the odd
/// part, the cost's slope along du, moves u. Measured on the MuJoCo ankle (0.2 rad step,
/// lambda 0.1, R 0.06, network mapping, seeds 1-5, `scenarios/sweeps/sampling.toml`): roll
/// error after settling 0.013 mrad RMS with pairs at N = 200 to 3000, against 1.2 mrad
/// independent at N = 200 and 0.31 mrad at N = 3000 (the paper reports 0.29 mrad). At
/// lambda = 0.1 pairs need enough of them: at N = 50 and 100 the foot still wanders by 2 and
/// 0.9 mrad, as the weights are then so selective that a few pairs decide the update; from
/// lambda = 0.3 on, N = 50 holds the rest as well (0.012 mrad; seeds 1-2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Rollouts come in pairs (du, -du): rollout 2k + 1 is the mirror of rollout 2k, which
    /// draws from stream k. An unpaired last rollout (an odd N, or a deadline that stops
    /// after an odd number) is left out of the update, whose even part would not cancel.
    #[default]
    Antithetic,
    /// Every rollout n draws its own sequence from stream n.
    Independent,
}

/// Where MPPI's rollouts start each tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RolloutOrigin {
    /// The measured actuator angles psi (the paper's psi_init, read literally).
    Measured,
    /// The desired actuator angles psi^d that the actuator PD tracks (the default).
    #[default]
    Desired,
}

impl Default for MppiSettings {
    fn default() -> Self {
        Self {
            rollouts: 200,
            horizon: 3,
            dt: 0.001,
            exploration_variance: 9.0,
            temperature: 0.1,
            tracking_weight: 1000.0,
            limit_penalty: 1e6,
            control_weight: [0.06, 0.06],
            kp: 2000.0,
            kd: 20.0,
            deadline_s: 0.00085,
            chunk_rollouts: 32,
            max_position_lead: None,
            rollout_origin: RolloutOrigin::Desired,
            seed: 0,
            threads: 1,
            parallel_min_rollouts: 2000,
            sampling: Sampling::Antithetic,
            velocity_feedforward: false,
        }
    }
}

/// Why MPPI settings were rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MppiError {
    /// A setting is out of its range; `field` is its name in [`MppiSettings`].
    #[error("MPPI setting `{field}` = {value} is invalid: it must be {requirement}")]
    InvalidSetting {
        /// The field's name.
        field: &'static str,
        /// The value given (counts converted to f64).
        value: f64,
        /// What the field must satisfy.
        requirement: &'static str,
    },
}

fn check(
    ok: bool,
    field: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), MppiError> {
    if ok {
        Ok(())
    } else {
        Err(MppiError::InvalidSetting {
            field,
            value,
            requirement,
        })
    }
}

fn positive_finite(field: &'static str, x: f64) -> Result<(), MppiError> {
    check(x.is_finite() && x > 0.0, field, x, "finite and > 0")
}

fn non_negative_finite(field: &'static str, x: f64) -> Result<(), MppiError> {
    check(x.is_finite() && x >= 0.0, field, x, "finite and >= 0")
}

impl MppiSettings {
    /// Check every field.
    ///
    /// # Errors
    /// [`MppiError::InvalidSetting`] naming the first bad field: a zero count
    /// (`rollouts`, `horizon`, `chunk_rollouts`), a non-positive or non-finite `dt`,
    /// `exploration_variance` or `temperature`, a negative or non-finite weight or gain, a NaN
    /// or non-positive `deadline_s` (`inf` is allowed), or a non-positive `max_position_lead`.
    ///
    /// ```
    /// use ankle_mppi::control::mppi::{MppiError, MppiSettings};
    /// let s = MppiSettings { temperature: 0.0, ..MppiSettings::default() };
    /// let MppiError::InvalidSetting { field, .. } = s.validate().unwrap_err();
    /// assert_eq!(field, "temperature");
    /// ```
    pub fn validate(&self) -> Result<(), MppiError> {
        check(self.rollouts > 0, "rollouts", self.rollouts as f64, "> 0")?;
        check(self.horizon > 0, "horizon", self.horizon as f64, "> 0")?;
        check(
            self.rollouts.checked_mul(self.horizon).is_some(),
            "horizon",
            self.horizon as f64,
            "small enough that rollouts * horizon fits in usize",
        )?;
        check(
            self.chunk_rollouts > 0,
            "chunk_rollouts",
            self.chunk_rollouts as f64,
            "> 0",
        )?;
        positive_finite("dt", self.dt)?;
        positive_finite("exploration_variance", self.exploration_variance)?;
        positive_finite("temperature", self.temperature)?;
        non_negative_finite("tracking_weight", self.tracking_weight)?;
        non_negative_finite("limit_penalty", self.limit_penalty)?;
        for r in self.control_weight {
            non_negative_finite("control_weight", r)?;
        }
        non_negative_finite("kp", self.kp)?;
        non_negative_finite("kd", self.kd)?;
        check(
            self.deadline_s > 0.0,
            "deadline_s",
            self.deadline_s,
            "> 0 (inf disables it)",
        )?;
        if let Some(lead) = self.max_position_lead {
            check(
                lead > 0.0 && !lead.is_nan(),
                "max_position_lead",
                lead,
                "> 0",
            )?;
        }
        Ok(())
    }
}

/// Every buffer a tick needs, allocated once. Rollout-step arrays are indexed n * T + h
/// (rollout-major), so a chunk of rollouts is one contiguous range for the batch mapping.
#[derive(Debug, Clone)]
struct Cache {
    /// Perturbations dpsi_dot_{n,h} of the left and right actuator velocity, rad/s (N*T each).
    perturbation_left: Vec<f64>,
    perturbation_right: Vec<f64>,
    /// Rollout states psi_{n,h+1}, rad (N*T each).
    state_left: Vec<f64>,
    state_right: Vec<f64>,
    /// Mapped joint states q_{n,h+1} = f(psi_{n,h+1}), rad (N*T each).
    pitch: Vec<f64>,
    roll: Vec<f64>,
    /// Cumulative costs S_n (N); +inf for a non-finite cost.
    costs: Vec<f64>,
    /// Normalised weights w_n (N).
    weights: Vec<f64>,
    /// Nominal input sequence u_h = psi_dot^d_h, rad/s (T).
    nominal: Vec<Vector2<f64>>,
    /// The joint target of rollout step h, q^d + q_dot^d (h + 1) dt with the velocity
    /// feedforward's preview (q_dot^d taken as zero without it), rad (T).
    targets: Vec<Vector2<f64>>,
    /// u_h - u_ref, the input the control terms of Eq. (3) see (u_ref = 0 without the
    /// velocity feedforward), rad/s (T).
    centred: Vec<Vector2<f64>>,
    /// The update sum_n w_n du_{n,h} of u, left and right, rad/s (T each).
    step_left: Vec<f64>,
    step_right: Vec<f64>,
}

impl Cache {
    fn new(rollouts: usize, horizon: usize) -> Self {
        let steps = rollouts * horizon;
        Self {
            perturbation_left: vec![0.0; steps],
            perturbation_right: vec![0.0; steps],
            state_left: vec![0.0; steps],
            state_right: vec![0.0; steps],
            pitch: vec![0.0; steps],
            roll: vec![0.0; steps],
            costs: vec![f64::INFINITY; rollouts],
            weights: vec![0.0; rollouts],
            nominal: vec![Vector2::zeros(); horizon],
            targets: vec![Vector2::zeros(); horizon],
            centred: vec![Vector2::zeros(); horizon],
            step_left: vec![0.0; horizon],
            step_right: vec![0.0; horizon],
        }
    }
}

/// Raw views of the per-rollout arrays of a [`Cache`], so that workers can write disjoint
/// rollout ranges of them at once.
#[derive(Clone, Copy)]
struct CachePtrs {
    perturbation_left: *mut f64,
    perturbation_right: *mut f64,
    state_left: *mut f64,
    state_right: *mut f64,
    pitch: *mut f64,
    roll: *mut f64,
    costs: *mut f64,
    rollouts: usize,
    horizon: usize,
}

// SAFETY: the pointers are only turned into slices of disjoint rollout ranges
// (`CachePtrs::rollouts`), one range per chunk handed to exactly one thread.
unsafe impl Send for CachePtrs {}
// SAFETY: as above.
unsafe impl Sync for CachePtrs {}

impl CachePtrs {
    fn new(c: &mut Cache, rollouts: usize, horizon: usize) -> Self {
        Self {
            perturbation_left: c.perturbation_left.as_mut_ptr(),
            perturbation_right: c.perturbation_right.as_mut_ptr(),
            state_left: c.state_left.as_mut_ptr(),
            state_right: c.state_right.as_mut_ptr(),
            pitch: c.pitch.as_mut_ptr(),
            roll: c.roll.as_mut_ptr(),
            costs: c.costs.as_mut_ptr(),
            rollouts,
            horizon,
        }
    }

    /// The arrays of rollouts `first..last`.
    ///
    /// # Safety
    /// `first <= last <= rollouts`, the cache outlives the slices, and no other live slice
    /// covers any of these rollouts.
    unsafe fn rollouts<'a>(&self, first: usize, last: usize) -> RolloutSlices<'a> {
        debug_assert!(first <= last && last <= self.rollouts);
        let (start, len) = (first * self.horizon, (last - first) * self.horizon);
        // SAFETY: in bounds of the N x T (or N) arrays, disjoint by the contract.
        unsafe {
            let step = |p: *mut f64| std::slice::from_raw_parts_mut(p.add(start), len);
            RolloutSlices {
                first,
                perturbation_left: step(self.perturbation_left),
                perturbation_right: step(self.perturbation_right),
                state_left: step(self.state_left),
                state_right: step(self.state_right),
                pitch: step(self.pitch),
                roll: step(self.roll),
                costs: std::slice::from_raw_parts_mut(self.costs.add(first), last - first),
            }
        }
    }
}

/// The per-rollout arrays of rollouts `first..first + costs.len()`, indexed from 0.
struct RolloutSlices<'a> {
    first: usize,
    perturbation_left: &'a mut [f64],
    perturbation_right: &'a mut [f64],
    state_left: &'a mut [f64],
    state_right: &'a mut [f64],
    pitch: &'a mut [f64],
    roll: &'a mut [f64],
    costs: &'a mut [f64],
}

/// What every rollout of a tick reads.
struct TickInputs<'a> {
    settings: &'a MppiSettings,
    mapping: &'a dyn Mapping,
    nominal: &'a [Vector2<f64>],
    origin: Vector2<f64>,
    /// q^d for rollout step h ([`Cache::targets`]).
    targets: &'a [Vector2<f64>],
    /// u_h as the control cost sees it ([`Cache::centred`]).
    centred: &'a [Vector2<f64>],
    /// The joint limits, or +-inf without limits (a NaN joint state is outside either way).
    lower: [f64; 2],
    upper: [f64; 2],
    noise_key: u64,
}

/// Where a tick's time went, in seconds (recorded only when profiling is on, on one thread).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickPhases {
    /// Step 1: the Gaussian perturbations.
    pub sampling_s: f64,
    /// Step 2, Eq. (5).
    pub rollout_s: f64,
    /// Step 3: the batch mapping of every rollout state.
    pub mapping_s: f64,
    /// Step 4, Eqs. (3) and (6).
    pub cost_s: f64,
    /// Step 5: Eq. (4) and the update of u.
    pub weighting_s: f64,
}

impl TickPhases {
    /// Adds `other` phase by phase.
    pub fn add(&mut self, other: &TickPhases) {
        self.sampling_s += other.sampling_s;
        self.rollout_s += other.rollout_s;
        self.mapping_s += other.mapping_s;
        self.cost_s += other.cost_s;
        self.weighting_s += other.weighting_s;
    }
}

/// A stopwatch that adds laps to a phase only when there is a [`TickPhases`] to add to.
struct Laps<'a> {
    phases: Option<&'a mut TickPhases>,
    last: Option<Instant>,
}

impl<'a> Laps<'a> {
    fn new(phases: Option<&'a mut TickPhases>) -> Self {
        let last = phases.as_ref().map(|_| Instant::now());
        Self { phases, last }
    }

    #[inline]
    fn lap(&mut self, phase: fn(&mut TickPhases) -> &mut f64) {
        if let (Some(p), Some(last)) = (self.phases.as_deref_mut(), self.last.as_mut()) {
            let now = Instant::now();
            *phase(p) += (now - *last).as_secs_f64();
            *last = now;
        }
    }
}

/// Steps 1-4 for one range of rollouts: sample their perturbations (each rollout from its own
/// stream, or mirroring its pair's), roll them out by Eq. (5), map them in one batch and sum their costs (Eqs. 3 and 6)
/// into S_n.
fn evaluate_rollouts(inputs: &TickInputs<'_>, out: RolloutSlices<'_>, laps: &mut Laps<'_>) {
    let s = inputs.settings;
    let horizon = s.horizon;
    let count = out.costs.len();
    let sigma = s.exploration_variance.sqrt();

    // Step 1. Under mirrored pairs rollout n draws from stream n / 2, and an odd n negates
    // its partner's draws: copied when the partner is in this range, drawn again otherwise.
    let antithetic = s.sampling == Sampling::Antithetic;
    for j in 0..count {
        let n = out.first + j;
        let mirror = antithetic && n % 2 == 1;
        let steps = j * horizon..(j + 1) * horizon;
        if mirror && j > 0 {
            out.perturbation_left
                .copy_within(steps.start - horizon..steps.start, steps.start);
            out.perturbation_right
                .copy_within(steps.start - horizon..steps.start, steps.start);
            for du in out.perturbation_left[steps.clone()]
                .iter_mut()
                .chain(&mut out.perturbation_right[steps])
            {
                *du = -*du;
            }
            continue;
        }
        let scale = if mirror { -sigma } else { sigma };
        let mut rng = noise::rollout_stream(inputs.noise_key, if antithetic { n / 2 } else { n });
        for (l, r) in out.perturbation_left[steps.clone()]
            .iter_mut()
            .zip(&mut out.perturbation_right[steps])
        {
            let draw_left: f64 = StandardNormal.sample(&mut rng);
            let draw_right: f64 = StandardNormal.sample(&mut rng);
            *l = scale * draw_left;
            *r = scale * draw_right;
        }
    }
    laps.lap(|p| &mut p.sampling_s);

    // Eq. (5).
    let dt = s.dt;
    for (((du_left, du_right), state_left), state_right) in out
        .perturbation_left
        .chunks_exact(horizon)
        .zip(out.perturbation_right.chunks_exact(horizon))
        .zip(out.state_left.chunks_exact_mut(horizon))
        .zip(out.state_right.chunks_exact_mut(horizon))
    {
        let [mut left, mut right] = [inputs.origin[0], inputs.origin[1]];
        for h in 0..horizon {
            let u = inputs.nominal[h];
            left += (u[0] + du_left[h]) * dt;
            right += (u[1] + du_right[h]) * dt;
            state_left[h] = left;
            state_right[h] = right;
        }
    }
    laps.lap(|p| &mut p.rollout_s);

    // Step 3: all states of the range through the mapping at once.
    inputs
        .mapping
        .joint_batch(out.state_left, out.state_right, out.pitch, out.roll);
    laps.lap(|p| &mut p.mapping_s);

    // Step 4: Eq. (6) on q_{n,h+1} plus the control terms of Eq. (3) on (u_h, du_{n,h}).
    // Branch-free so that it vectorises: a NaN joint state (outside the mapping's workspace,
    // where no assembly exists) makes the sum NaN, and the rollout then gets S_n = +inf and no
    // weight at all, worse than any limit violation.
    let [r_left, r_right] = s.control_weight;
    let perturbation_factor = 0.5 * (1.0 - 1.0 / s.exploration_variance);
    let (lower, upper) = (inputs.lower, inputs.upper);
    for ((((cost, pitch), roll), du_left), du_right) in out
        .costs
        .iter_mut()
        .zip(out.pitch.chunks_exact(horizon))
        .zip(out.roll.chunks_exact(horizon))
        .zip(out.perturbation_left.chunks_exact(horizon))
        .zip(out.perturbation_right.chunks_exact(horizon))
    {
        let mut total = 0.0;
        for h in 0..horizon {
            let (pitch, roll) = (pitch[h], roll[h]);
            let target = inputs.targets[h];
            let (e_pitch, e_roll) = (target[0] - pitch, target[1] - roll);
            let inside =
                pitch >= lower[0] && pitch <= upper[0] && roll >= lower[1] && roll <= upper[1];
            let u = inputs.centred[h];
            let (du_left, du_right) = (du_left[h], du_right[h]);
            total += s.tracking_weight * (e_pitch * e_pitch + e_roll * e_roll)
                + if inside { 0.0 } else { s.limit_penalty }
                + r_left
                    * (perturbation_factor * du_left * du_left
                        + u[0] * du_left
                        + 0.5 * u[0] * u[0])
                + r_right
                    * (perturbation_factor * du_right * du_right
                        + u[1] * du_right
                        + 0.5 * u[1] * u[1]);
        }
        *cost = if total.is_finite() {
            total
        } else {
            f64::INFINITY
        };
    }
    laps.lap(|p| &mut p.cost_s);
}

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
    settings: MppiSettings,
    mapping: Arc<dyn Mapping>,
    /// Ticks since the last reset (the key of the random streams).
    ticks: u64,
    cache: Cache,
    /// The worker threads, when `threads` asks for more than one.
    pool: Option<WorkerPool>,
    /// Whether ticks record [`TickPhases`].
    profiling: bool,
    phases: TickPhases,
    /// psi^d, the integral of the applied u_0; `None` until the first reset or tick.
    psi_desired: Option<Vector2<f64>>,
    /// Rollouts the last tick's update used (the valid prefix of costs and weights).
    used: usize,
}

impl Mppi {
    /// A controller with the given settings, evaluating rollouts through `mapping`.
    ///
    /// # Errors
    /// [`MppiError::InvalidSetting`] from [`MppiSettings::validate`].
    pub fn new(settings: MppiSettings, mapping: Arc<dyn Mapping>) -> Result<Self, MppiError> {
        settings.validate()?;
        let threads = match settings.threads {
            0 => std::thread::available_parallelism().map_or(1, usize::from),
            n => n,
        };
        Ok(Self {
            ticks: 0,
            cache: Cache::new(settings.rollouts, settings.horizon),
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
}

/// Eq. (4)'s weights: w_n = exp(-(S_n - S_min)/lambda) / sum_m exp(-(S_m - S_min)/lambda).
///
/// Non-finite costs (NaN or inf) get weight 0. Subtracting S_min, the smallest finite cost,
/// makes the best rollout's term exactly 1, so the sum is >= 1 and the division is safe for
/// any costs, even ~1e12 or all carrying the same 1e6 limit penalty. Returns the number of
/// rollouts with a finite cost; if it is 0, all weights are 0.
fn path_integral_weights(costs: &[f64], temperature: f64, weights: &mut [f64]) -> usize {
    let min = costs
        .iter()
        .copied()
        .filter(|s| s.is_finite())
        .fold(f64::INFINITY, f64::min);
    if !min.is_finite() {
        weights.fill(0.0);
        return 0;
    }
    let mut finite = 0;
    let mut sum = 0.0;
    for (w, &s) in weights.iter_mut().zip(costs) {
        *w = if s.is_finite() {
            finite += 1;
            (-(s - min) / temperature).exp()
        } else {
            0.0
        };
        sum += *w;
    }
    for w in weights.iter_mut() {
        *w /= sum;
    }
    finite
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
        let origin = match self.settings.rollout_origin {
            RolloutOrigin::Measured => m.psi,
            RolloutOrigin::Desired => self.psi_desired.unwrap_or(m.psi),
        };

        let horizon = self.settings.horizon;
        let deadline = self.settings.deadline_s;
        let chunks = rollouts.div_ceil(chunk);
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
        for (h, (target, centred)) in c.targets.iter_mut().zip(&mut c.centred).enumerate() {
            *target = r.q + reference_velocity * ((h + 1) as f64 * self.settings.dt);
            *centred = c.nominal[h] - input_offset;
        }
        let ptrs = CachePtrs::new(&mut self.cache, rollouts, horizon);
        let inputs = TickInputs {
            settings: &self.settings,
            mapping: self.mapping.as_ref(),
            nominal: &self.cache.nominal,
            origin,
            targets: &self.cache.targets,
            centred: &self.cache.centred,
            lower,
            upper,
            noise_key: noise::tick_key(self.settings.seed, self.ticks),
        };
        self.ticks += 1;
        self.phases = TickPhases::default();
        let parallel = self
            .pool
            .as_ref()
            .filter(|_| rollouts >= self.settings.parallel_min_rollouts);

        // Steps 1-4 chunk by chunk; at least one chunk is always evaluated so that every tick
        // improves u, and the clock is read only between chunks.
        let evaluated = if let Some(pool) = parallel {
            // Chunks are handed out in order, and a thread checks the clock before taking
            // one, so the chunks evaluated are always a prefix 0..taken.
            let next = AtomicUsize::new(0);
            pool.run(&|_| {
                loop {
                    if next.load(Ordering::Relaxed) > 0 && start.elapsed().as_secs_f64() > deadline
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
                    evaluate_rollouts(&inputs, out, &mut Laps::new(None));
                }
            });
            (next.into_inner().min(chunks) * chunk).min(rollouts)
        } else {
            let mut laps = Laps::new(self.profiling.then_some(&mut self.phases));
            let mut evaluated = 0;
            while evaluated < rollouts {
                let last = (evaluated + chunk).min(rollouts);
                // SAFETY: one range at a time, inside the cache, which outlives it.
                let out = unsafe { ptrs.rollouts(evaluated, last) };
                evaluate_rollouts(&inputs, out, &mut laps);
                evaluated = last;
                if evaluated < rollouts && start.elapsed().as_secs_f64() > deadline {
                    break;
                }
            }
            evaluated
        };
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
        let c = &mut self.cache;
        let finite = path_integral_weights(
            &c.costs[..used],
            self.settings.temperature,
            &mut c.weights[..used],
        );
        if finite > 0 {
            // Rollout by rollout, so that the 2T sums (each in rollout order) are independent
            // chains the CPU overlaps; h outside n made one chain of 2NT dependent additions.
            let (step_left, step_right) = (&mut c.step_left, &mut c.step_right);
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
            for (h, u) in c.nominal.iter_mut().enumerate() {
                *u += Vector2::new(step_left[h], step_right[h]);
            }
        }
        if let Some(t0) = weighting_start
            && parallel.is_none()
        {
            self.phases.weighting_s = t0.elapsed().as_secs_f64();
        }

        // Step 6: integrate u_0 into psi^d and close the actuator PD on it.
        let u0 = c.nominal[0];
        let mut psi_desired = self.psi_desired.unwrap_or(m.psi) + u0 * self.settings.dt;
        if let Some(lead) = self.settings.max_position_lead {
            for i in 0..2 {
                psi_desired[i] = psi_desired[i].clamp(m.psi[i] - lead, m.psi[i] + lead);
            }
        }
        self.psi_desired = Some(psi_desired);
        let torque = self.settings.kp * (psi_desired - m.psi) + self.settings.kd * (u0 - m.psi_dot);

        // Warm start for the next tick: u_h <- u_{h+1}, the last element repeated, so a
        // velocity plan (a ramp, a sine) carries on past the horizon instead of being pulled
        // to zero at every shift.
        c.nominal.copy_within(1.., 0);

        let mut fault = (finite == 0).then_some(TickFault::NoFiniteRollout);
        let (q_estimate, q_dot_estimate) = match self.mapping.joint_and_jacobian(m.psi) {
            Ok((q, jacobian)) => (q, jacobian * m.psi_dot),
            Err(outside) => {
                fault = Some(TickFault::OutsideWorkspace(outside));
                let nan = Vector2::repeat(f64::NAN);
                (nan, nan)
            }
        };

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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::test_support::{
        DoubleIntegrator, LinearMapping, NonlinearMapping, WORKSPACE,
    };

    /// Paper settings without the deadline: the test machine is shared, and a timed-out tick
    /// would make these runs depend on load.
    fn settings() -> MppiSettings {
        MppiSettings {
            deadline_s: f64::INFINITY,
            ..MppiSettings::default()
        }
    }

    fn at(psi: Vector2<f64>) -> Measurement {
        Measurement {
            psi,
            psi_dot: Vector2::zeros(),
        }
    }

    fn reference(q: Vector2<f64>) -> JointReference {
        JointReference {
            q,
            q_dot: Vector2::zeros(),
        }
    }

    /// The toy plants of the closed-loop tests.
    #[derive(Clone, Copy)]
    enum Plant {
        /// The 0.03 kg m^2 double integrator driven by the torque (lags psi^d).
        Torque,
        /// An ideal actuator that lands on psi^d: MPPI's rollout model is then exact.
        Kinematic,
    }

    /// The commands of 50 ticks toward (0.2, 0.1) rad on the torque-driven toy plant, from
    /// rest, through the nonlinear toy map.
    fn step_commands(s: MppiSettings) -> Vec<Command> {
        let mut mppi = Mppi::new(s, Arc::new(NonlinearMapping)).unwrap();
        let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
        mppi.reset(&plant.measure());
        (0..50)
            .map(|_| {
                let (c, _) = mppi.tick(&plant.measure(), &reference(Vector2::new(0.2, 0.1)), None);
                plant.step(c.torque);
                c
            })
            .collect()
    }

    /// What a closed-loop run saw.
    struct Run {
        /// RMS joint error against `goal` over the second half of the run, rad.
        settled_rms: f64,
        /// Largest limit violation of the true joint state, rad.
        worst_violation: f64,
    }

    /// Runs `mppi` from rest at psi = 0 toward `target` for `ticks` ticks.
    fn closed_loop(
        mppi: &mut Mppi,
        mapping: &dyn Mapping,
        plant_kind: Plant,
        target: Vector2<f64>,
        goal: Vector2<f64>,
        limits: Option<&JointLimits>,
        ticks: usize,
    ) -> Run {
        let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
        mppi.reset(&plant.measure());
        let (mut worst_violation, mut sum_sq) = (0.0_f64, 0.0);
        for k in 0..ticks {
            let (command, status) = mppi.tick(&plant.measure(), &reference(target), limits);
            assert!(command.torque.iter().all(|t| t.is_finite()));
            assert!(!status.timed_out);
            match plant_kind {
                Plant::Torque => plant.step(command.torque),
                Plant::Kinematic => {
                    plant.psi = command.psi_desired;
                    plant.psi_dot = command.psi_dot_desired;
                }
            }
            let q = mapping.joint(plant.psi).unwrap();
            if let Some(l) = limits {
                worst_violation = worst_violation.max(l.violation(q));
            }
            if k >= ticks / 2 {
                sum_sq += (q - goal).norm_squared();
            }
        }
        Run {
            settled_rms: (sum_sq / (ticks - ticks / 2) as f64).sqrt(),
            worst_violation,
        }
    }

    #[test]
    fn converges_to_a_reachable_target() {
        for mapping in [
            Arc::new(LinearMapping) as Arc<dyn Mapping>,
            Arc::new(NonlinearMapping),
        ] {
            let mut mppi = Mppi::new(settings(), mapping.clone()).unwrap();
            let target = Vector2::new(0.25, 0.15);
            let run = closed_loop(
                &mut mppi,
                mapping.as_ref(),
                Plant::Torque,
                target,
                target,
                None,
                1000,
            );
            // 5 mrad: twice the 2.0-2.7 mrad seen over seeds 0-4 on both maps. The settled
            // error is the sampling jitter of N = 200 draws (see `control_weight`); a controller
            // that did not converge would be off by O(0.1) rad.
            assert!(
                run.settled_rms < 5e-3,
                "{}: RMS {} rad",
                mapping.name(),
                run.settled_rms
            );
        }
    }

    #[test]
    fn respects_limits_on_a_step_toward_a_target_outside_them() {
        let mapping = Arc::new(LinearMapping);
        let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.1, 0.05)).unwrap();
        let target = Vector2::new(0.25, 0.15);
        let corner = limits.upper();
        for (plant, tolerance) in [
            // The rollout model is exact; what is left is the convex combination of weighted
            // rollouts (all inside, the box and the map being convex and linear) plus the tiny
            // weights of violating ones.
            (Plant::Kinematic, 1e-3),
            // The torque-driven plant lags and overshoots psi^d, which the rollouts, starting
            // from the measured psi, do not see: 15 mrad is 1.5x the worst of seeds 0-4
            // (the paper reports ~0.01 rad against its limits).
            (Plant::Torque, 15e-3),
        ] {
            let mut mppi = Mppi::new(settings(), mapping.clone()).unwrap();
            let run = closed_loop(
                &mut mppi,
                mapping.as_ref(),
                plant,
                target,
                corner,
                Some(&limits),
                1000,
            );
            assert!(
                run.worst_violation < tolerance,
                "violation {} rad",
                run.worst_violation
            );
            // It still settles at the corner of the box nearest the target (the 5 mrad of the
            // free step).
            assert!(
                run.settled_rms < 5e-3,
                "RMS to the corner {} rad",
                run.settled_rms
            );
        }
    }

    #[test]
    fn antithetic_pairs_mirror_each_other_across_chunks() {
        for chunk_rollouts in [32, 7] {
            let s = MppiSettings {
                chunk_rollouts,
                ..settings()
            };
            let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
            mppi.reset(&at(Vector2::zeros()));
            let (mut sum_sq, mut count) = (0.0, 0);
            for _ in 0..20 {
                mppi.tick(
                    &at(Vector2::zeros()),
                    &reference(Vector2::new(0.1, 0.0)),
                    None,
                );
                let (c, horizon) = (&mppi.cache, mppi.settings.horizon);
                for du in [&c.perturbation_left, &c.perturbation_right] {
                    for (first, second) in du
                        .chunks_exact(horizon)
                        .step_by(2)
                        .zip(du.chunks_exact(horizon).skip(1).step_by(2))
                    {
                        for h in 0..horizon {
                            assert_eq!(second[h], -first[h], "chunks of {chunk_rollouts}");
                        }
                    }
                    sum_sq += du.iter().map(|d| d * d).sum::<f64>();
                    count += du.len();
                }
            }
            // Each draw is still N(0, 9): 24,000 draws, half of them independent, estimate the
            // variance within ~1.3% (one standard error); 6% is over four of them.
            let variance = sum_sq / count as f64;
            assert!((variance - 9.0).abs() < 0.54, "variance {variance}");
        }
    }

    #[test]
    fn an_unpaired_last_rollout_stays_out_of_the_update() {
        // At rest on the target with an exact model, paired draws leave u at zero; an
        // unpaired draw would not: it moves u on the first tick and, held at rest over 50
        // ticks, up to 0.4 rad/s at N = 201 and 6.6 rad/s with a deadline after 7 rollouts.
        // Enough pairs that the rest point holds
        // (with 3 pairs the rounding of the rest pose grows; see `Sampling`).
        let mapping = Arc::new(LinearMapping);
        let target = Vector2::new(0.1, 0.05);
        let psi = crate::control::test_support::A.try_inverse().unwrap() * target;
        for (rollouts, chunk_rollouts, deadline_s) in [
            (201, 32, f64::INFINITY),
            (400, 201, 1e-12),
            (201, 201, f64::INFINITY),
        ] {
            let s = MppiSettings {
                rollouts,
                chunk_rollouts,
                deadline_s,
                ..settings()
            };
            let mut mppi = Mppi::new(s, mapping.clone()).unwrap();
            mppi.reset(&at(psi));
            for _ in 0..20 {
                let (c, status) = mppi.tick(&at(psi), &reference(target), None);
                // 1e-6 rad/s: rounding of the rest pose (seen 2.5e-9), far below the unpaired
                // draw's 0.4-7 rad/s.
                assert!(
                    c.psi_dot_desired.abs().max() < 1e-6,
                    "N {rollouts}, chunks of {chunk_rollouts}: u0 {}",
                    c.psi_dot_desired
                );
                // The odd count was evaluated; the even prefix was used.
                assert_eq!(status.rollouts_evaluated % 2, 1);
                assert_eq!(mppi.last_weights().len(), status.rollouts_evaluated - 1);
            }
        }
    }

    #[test]
    fn antithetic_pairs_cancel_the_sampling_jitter_at_rest() {
        let mapping = Arc::new(LinearMapping);
        let target = Vector2::new(0.1, 0.05);
        let jitter = |sampling, plant| {
            let s = MppiSettings {
                sampling,
                ..settings()
            };
            let mut mppi = Mppi::new(s, mapping.clone()).unwrap();
            closed_loop(
                &mut mppi,
                mapping.as_ref(),
                plant,
                target,
                target,
                None,
                1000,
            )
            .settled_rms
        };
        for plant in [Plant::Kinematic, Plant::Torque] {
            let independent = jitter(Sampling::Independent, plant);
            let antithetic = jitter(Sampling::Antithetic, plant);
            // Independent draws leave a random update of ~ sigma / sqrt(N_eff) in u each tick
            // (seen: 1.3-1.4 mrad RMS in q on both plants); mirrored pairs cancel its even part
            // exactly, and at rest on the target the odd part vanishes too: seen 4e-13 rad, i.e.
            // rounding. (On MuJoCo gravity keeps a slope, and 0.04 mrad remains.)
            assert!(
                antithetic < 0.01 * independent,
                "antithetic {antithetic} rad vs independent {independent} rad"
            );
        }
    }

    #[test]
    fn velocity_feedforward_removes_the_lag_behind_a_moving_reference() {
        let mapping = Arc::new(NonlinearMapping);
        let velocity = Vector2::new(0.5, -0.3);
        // RMS joint error over the second half of 600 ticks following q^d = v t.
        let lag = |velocity_feedforward| {
            let s = MppiSettings {
                velocity_feedforward,
                ..settings()
            };
            let mut mppi = Mppi::new(s, mapping.clone()).unwrap();
            let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
            mppi.reset(&plant.measure());
            let mut sum_sq = 0.0;
            for k in 0..600 {
                let t = k as f64 * 1e-3;
                let r = JointReference {
                    q: velocity * t,
                    q_dot: velocity,
                };
                let (c, _) = mppi.tick(&plant.measure(), &r, None);
                plant.psi = c.psi_desired;
                plant.psi_dot = c.psi_dot_desired;
                if k >= 300 {
                    let q = mapping.joint(plant.psi).unwrap();
                    sum_sq += (q - velocity * (t + 1e-3)).norm_squared();
                }
            }
            (sum_sq / 300.0).sqrt()
        };
        let (plain, feedforward) = (lag(false), lag(true));
        // R's pull toward u = 0 holds the joints back by several mrad at 0.5 rad/s; centred
        // on u_ref, with the reference previewed along the horizon, the cost no longer pulls
        // and the kinematic plant lands on q^d. Seen: 8.2 mrad vs 1.9 urad.
        assert!(plain > 2e-3, "no lag to remove: {plain} rad");
        assert!(
            feedforward < 0.02 * plain,
            "feedforward {feedforward} rad vs {plain} rad"
        );
    }

    #[test]
    fn velocity_feedforward_leaves_a_still_reference_alone() {
        let run = |velocity_feedforward| {
            step_commands(MppiSettings {
                velocity_feedforward,
                ..settings()
            })
        };
        assert_eq!(run(false), run(true));
    }

    #[test]
    fn weights_are_finite_and_normalised_when_every_rollout_violates() {
        let mapping = Arc::new(LinearMapping);
        let mut mppi = Mppi::new(settings(), mapping).unwrap();
        // Limits far from psi = 0: every state of every rollout is outside.
        let limits = JointLimits::new(Vector2::new(1.0, 1.0), Vector2::new(2.0, 2.0)).unwrap();
        mppi.reset(&at(Vector2::zeros()));
        let (command, status) = mppi.tick(
            &at(Vector2::zeros()),
            &reference(Vector2::new(1.5, 1.5)),
            Some(&limits),
        );
        assert!(status.fault.is_none());
        assert!(command.torque.iter().all(|t| t.is_finite()));
        assert!(mppi.last_costs().iter().all(|&s| s >= 3e6));
        let w = mppi.last_weights();
        assert_eq!(w.len(), 200);
        assert!(w.iter().all(|w| w.is_finite() && *w >= 0.0));
        // 1e-12: the rounding of a sum of 200 terms in [0, 1].
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn weights_survive_huge_and_non_finite_costs() {
        let mut w = [0.0; 5];
        let costs = [1e12, 1e12 + 0.05, f64::NAN, f64::INFINITY, 2e12];
        assert_eq!(path_integral_weights(&costs, 0.1, &mut w), 3);
        assert!(w.iter().all(|w| w.is_finite()));
        assert_eq!((w[2], w[3], w[4]), (0.0, 0.0, 0.0));
        // exp(-0.5) between the two near-best rollouts; 1e-4 relative because ulp(1e12) is
        // 1.2e-4 and enters the exponent divided by lambda = 0.1.
        assert!((w[1] / w[0] - (-0.5_f64).exp()).abs() < 1e-3);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);

        let none = [f64::NAN, f64::INFINITY];
        let mut w = [0.5; 2];
        assert_eq!(path_integral_weights(&none, 0.1, &mut w), 0);
        assert_eq!(w, [0.0, 0.0]);
    }

    #[test]
    fn a_constant_cost_shift_leaves_the_update_unchanged() {
        // Eq. (4) is invariant to S_n -> S_n + c; check it on the weights directly ...
        let costs: Vec<f64> = (0..50)
            .map(|i| (i as f64 * 0.37).sin().abs() * 3.0)
            .collect();
        let shifted: Vec<f64> = costs.iter().map(|s| s + 1e6).collect();
        let (mut w, mut w_shifted) = (vec![0.0; 50], vec![0.0; 50]);
        path_integral_weights(&costs, 0.1, &mut w);
        path_integral_weights(&shifted, 0.1, &mut w_shifted);
        for (a, b) in w.iter().zip(&w_shifted) {
            // ulp(1e6) = 1.2e-10, amplified 10x by 1/lambda in the exponent.
            assert!((a - b).abs() < 1e-8, "{a} vs {b}");
        }

        // ... and end to end: limits that every rollout state violates add exactly
        // T * 1e6 to every S_n, so the command equals the one computed without limits.
        let mapping = Arc::new(LinearMapping);
        let limits = JointLimits::new(Vector2::new(1.0, 1.0), Vector2::new(2.0, 2.0)).unwrap();
        let mut free = Mppi::new(settings(), mapping.clone()).unwrap();
        let mut boxed = Mppi::new(settings(), mapping).unwrap();
        let m = at(Vector2::new(0.01, -0.02));
        free.reset(&m);
        boxed.reset(&m);
        for _ in 0..5 {
            let r = reference(Vector2::new(0.2, 0.1));
            let (a, _) = free.tick(&m, &r, None);
            let (b, _) = boxed.tick(&m, &r, Some(&limits));
            // 1e-6 rad/s: the shift costs ~1e-9 relative precision in the weights (above),
            // times perturbations of a few rad/s, accumulated over 5 ticks.
            assert!((a.psi_dot_desired - b.psi_dot_desired).abs().max() < 1e-6);
        }
    }

    #[test]
    fn validation_names_the_field() {
        let cases: [(&str, MppiSettings); 12] = [
            (
                "rollouts",
                MppiSettings {
                    rollouts: 0,
                    ..settings()
                },
            ),
            (
                "horizon",
                MppiSettings {
                    horizon: 0,
                    ..settings()
                },
            ),
            (
                "chunk_rollouts",
                MppiSettings {
                    chunk_rollouts: 0,
                    ..settings()
                },
            ),
            (
                "dt",
                MppiSettings {
                    dt: -0.001,
                    ..settings()
                },
            ),
            (
                "dt",
                MppiSettings {
                    dt: f64::NAN,
                    ..settings()
                },
            ),
            (
                "exploration_variance",
                MppiSettings {
                    exploration_variance: 0.0,
                    ..settings()
                },
            ),
            (
                "temperature",
                MppiSettings {
                    temperature: f64::NAN,
                    ..settings()
                },
            ),
            (
                "tracking_weight",
                MppiSettings {
                    tracking_weight: -1.0,
                    ..settings()
                },
            ),
            (
                "limit_penalty",
                MppiSettings {
                    limit_penalty: f64::NAN,
                    ..settings()
                },
            ),
            (
                "control_weight",
                MppiSettings {
                    control_weight: [0.0, -1.0],
                    ..settings()
                },
            ),
            (
                "deadline_s",
                MppiSettings {
                    deadline_s: f64::NAN,
                    ..settings()
                },
            ),
            (
                "max_position_lead",
                MppiSettings {
                    max_position_lead: Some(0.0),
                    ..settings()
                },
            ),
        ];
        for (name, s) in cases {
            let err = s.validate().unwrap_err();
            let MppiError::InvalidSetting { field, .. } = err;
            assert_eq!(field, name);
            assert!(err.to_string().contains(name));
            assert!(Mppi::new(s, Arc::new(LinearMapping)).is_err());
        }
        assert!(MppiSettings::default().validate().is_ok());
    }

    #[test]
    fn settings_load_from_toml_with_paper_defaults() {
        let s: MppiSettings = toml::from_str("temperature = 1.0\ndeadline_s = inf").unwrap();
        assert_eq!(s.temperature, 1.0);
        assert_eq!(s.deadline_s, f64::INFINITY);
        assert_eq!(
            (s.rollouts, s.horizon, s.exploration_variance),
            (200, 3, 9.0)
        );
        assert!(toml::from_str::<MppiSettings>("rolouts = 10").is_err());
    }

    #[test]
    fn same_seed_same_commands_bit_for_bit() {
        let run = |chunk_rollouts, threads| {
            let s = MppiSettings {
                chunk_rollouts,
                threads,
                parallel_min_rollouts: 1,
                ..settings()
            };
            let mut mppi = Mppi::new(s, Arc::new(NonlinearMapping)).unwrap();
            let mut plant = DoubleIntegrator::at_rest(Vector2::zeros());
            let mut out = Vec::new();
            // Two episodes: reset must re-seed.
            for _ in 0..2 {
                plant = DoubleIntegrator::at_rest(Vector2::zeros());
                mppi.reset(&plant.measure());
                for _ in 0..50 {
                    let (c, _) =
                        mppi.tick(&plant.measure(), &reference(Vector2::new(0.2, 0.1)), None);
                    plant.step(c.torque);
                    out.push(c);
                }
            }
            let _ = plant;
            out
        };
        let a = run(32, 1);
        assert_eq!(a[..50], a[50..], "reset re-seeds");
        assert_eq!(a, run(32, 1));
        assert_eq!(a, run(7, 1), "the chunk size does not change the result");
        assert_eq!(a, run(7, 3), "nor does the thread count");
        let independent = |chunk_rollouts, threads| {
            step_commands(MppiSettings {
                chunk_rollouts,
                threads,
                parallel_min_rollouts: 1,
                sampling: Sampling::Independent,
                ..settings()
            })
        };
        let b = independent(32, 1);
        assert_ne!(a[..50], b[..], "the sampling scheme matters");
        assert_eq!(b, independent(7, 3), "independent draws too");
        let mut other = Mppi::new(
            MppiSettings {
                seed: 1,
                ..settings()
            },
            Arc::new(NonlinearMapping),
        )
        .unwrap();
        other.reset(&at(Vector2::zeros()));
        let (c, _) = other.tick(
            &at(Vector2::zeros()),
            &reference(Vector2::new(0.2, 0.1)),
            None,
        );
        assert_ne!(c, a[0], "another seed gives other draws");
    }

    #[test]
    fn zero_deadline_times_out_with_a_finite_command() {
        let s = MppiSettings {
            deadline_s: 1e-12,
            ..settings()
        };
        let mut mppi = Mppi::new(s, Arc::new(LinearMapping)).unwrap();
        mppi.reset(&at(Vector2::zeros()));
        let (c, status) = mppi.tick(
            &at(Vector2::zeros()),
            &reference(Vector2::new(0.2, 0.0)),
            None,
        );
        assert!(status.timed_out);
        assert_eq!(
            status.rollouts_evaluated, 32,
            "one chunk, then the deadline"
        );
        assert_eq!(mppi.last_weights().len(), 32);
        assert!(
            c.torque
                .iter()
                .chain(c.psi_dot_desired.iter())
                .all(|x| x.is_finite())
        );
        assert!(status.compute_s > 0.0);
    }

    #[test]
    fn rollouts_leaving_the_workspace_get_no_weight() {
        let mut mppi = Mppi::new(settings(), Arc::new(NonlinearMapping)).unwrap();
        // At the edge of the workspace about half the rollouts step outside.
        let m = at(Vector2::new(WORKSPACE, 0.0));
        mppi.reset(&m);
        let (c, status) = mppi.tick(&m, &reference(Vector2::zeros()), None);
        assert!(status.fault.is_none());
        let outside = mppi.last_costs().iter().filter(|s| s.is_infinite()).count();
        assert!(outside > 20 && outside < 180, "{outside} rollouts outside");
        for (s, w) in mppi.last_costs().iter().zip(mppi.last_weights()) {
            if s.is_infinite() {
                assert_eq!(*w, 0.0);
            }
        }
        assert!(c.torque.iter().all(|t| t.is_finite()));

        // Entirely outside: no finite rollout, u kept, estimates NaN, torque still finite.
        let m = at(Vector2::new(2.0, 0.0));
        mppi.reset(&m);
        let (c, status) = mppi.tick(&m, &reference(Vector2::zeros()), None);
        assert!(matches!(status.fault, Some(TickFault::OutsideWorkspace(_))));
        assert!(mppi.nominal_inputs().iter().all(|u| *u == Vector2::zeros()));
        assert_eq!(c.torque, Vector2::zeros());
        assert!(c.q_estimate[0].is_nan());
    }

    #[test]
    fn estimates_come_from_the_mapping() {
        let mut mppi = Mppi::new(settings(), Arc::new(LinearMapping)).unwrap();
        let m = Measurement {
            psi: Vector2::new(0.1, -0.2),
            psi_dot: Vector2::new(1.0, 2.0),
        };
        let (c, _) = mppi.tick(&m, &reference(Vector2::zeros()), None);
        let a = crate::control::test_support::A;
        assert_eq!(c.q_estimate, a * m.psi);
        assert_eq!(c.q_dot_estimate, a * m.psi_dot);
        // psi^d started at the measurement (tick before reset) and moved by u_0 dt.
        assert_eq!(c.psi_desired, m.psi + c.psi_dot_desired * 0.001);
    }
}
