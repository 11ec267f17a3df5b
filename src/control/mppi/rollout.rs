//! Steps 1-4 of Algorithm 1 for a range of rollouts: sample, roll out by Eq. (5), batch-map,
//! sum the costs of Eqs. (3) and (6); and the cache of every buffer a tick needs.

use std::time::Instant;

use multiversion::multiversion;
use nalgebra::Vector2;

use crate::mapping::Mapping;
use crate::math::noise;
use crate::math::normal::normal_pairs;

use super::actuator::{Loop, Prediction, actuator_states};
use super::settings::ControlCost;
use super::settings::{MppiSettings, Sampling};

/// Every buffer a tick needs, allocated once. Rollout-step arrays are indexed n * T + h
/// (rollout-major), so a chunk of rollouts is one contiguous range for the batch mapping.
#[derive(Debug, Clone)]
pub(super) struct Cache {
    /// Perturbations dpsi_dot_{n,h} of the left and right actuator velocity, rad/s (N*T each).
    pub(super) perturbation_left: Vec<f64>,
    pub(super) perturbation_right: Vec<f64>,
    /// Scratch of step 1: the counters of the pairs of standard normals drawn, and the pairs
    /// (N*T each; a range's drawing rollouts use a prefix of its part).
    pub(super) counters: Vec<u64>,
    pub(super) normals_first: Vec<f64>,
    pub(super) normals_second: Vec<f64>,
    /// Rollout states psi_{n,h+1}, rad (N*T each).
    pub(super) state_left: Vec<f64>,
    pub(super) state_right: Vec<f64>,
    /// Mapped joint states q_{n,h+1} = f(psi_{n,h+1}), rad (N*T each).
    pub(super) pitch: Vec<f64>,
    pub(super) roll: Vec<f64>,
    /// The cost of each rollout step (N*T).
    pub(super) step_costs: Vec<f64>,
    /// Cumulative costs S_n (N); +inf for a non-finite cost.
    pub(super) costs: Vec<f64>,
    /// Normalised weights w_n (N).
    pub(super) weights: Vec<f64>,
    /// Nominal input sequence u_h = psi_dot^d_h, rad/s (T).
    pub(super) nominal: Vec<Vector2<f64>>,
    /// What each step compares with, laid out for [`PATTERN_ROLLOUTS`] rollouts end to end.
    pub(super) pattern: StepPattern,
    /// The update sum_n w_n du_{n,h} of u, left and right, rad/s (T each).
    pub(super) step_left: Vec<f64>,
    pub(super) step_right: Vec<f64>,
    /// The actuator rollouts' state ([`super::actuator`]): `scratch_rows` rows per rollout,
    /// each range of rollouts one block (empty under the kinematic model).
    pub(super) scratch: Vec<f64>,
    pub(super) scratch_rows: usize,
}

impl Cache {
    pub(super) fn new(rollouts: usize, horizon: usize, scratch_rows: usize) -> Self {
        let steps = rollouts * horizon;
        Self {
            perturbation_left: vec![0.0; steps],
            perturbation_right: vec![0.0; steps],
            counters: vec![0; steps],
            normals_first: vec![0.0; steps],
            normals_second: vec![0.0; steps],
            state_left: vec![0.0; steps],
            state_right: vec![0.0; steps],
            pitch: vec![0.0; steps],
            roll: vec![0.0; steps],
            step_costs: vec![0.0; steps],
            costs: vec![f64::INFINITY; rollouts],
            weights: vec![0.0; rollouts],
            nominal: vec![Vector2::zeros(); horizon],
            pattern: StepPattern::new(horizon),
            step_left: vec![0.0; horizon],
            step_right: vec![0.0; horizon],
            scratch: vec![0.0; rollouts * scratch_rows],
            scratch_rows,
        }
    }
}

/// Rollouts per block of the cost's flat loop.
pub(super) const PATTERN_ROLLOUTS: usize = 8;

/// What step j of a block of [`PATTERN_ROLLOUTS`] rollouts laid end to end (rollout-major,
/// so h = j mod T) compares with, so that the cost of Eqs. (3) and (6) is one flat loop over
/// the steps, which vectorises, instead of a loop over h inside a loop over rollouts.
#[derive(Debug, Clone)]
pub(super) struct StepPattern {
    /// q^d of step h, pitch and roll, rad.
    pub(super) target_pitch: Vec<f64>,
    pub(super) target_roll: Vec<f64>,
    /// u_h, left and right, rad/s (Eq. 5).
    pub(super) nominal_left: Vec<f64>,
    pub(super) nominal_right: Vec<f64>,
    /// u_h as the control cost sees it, left and right, rad/s.
    pub(super) input_left: Vec<f64>,
    pub(super) input_right: Vec<f64>,
    /// The control cost's own term of step h, 0.5 R u_h^2 summed over both actuators.
    pub(super) own: Vec<f64>,
}

impl StepPattern {
    fn new(horizon: usize) -> Self {
        let zeros = || vec![0.0; PATTERN_ROLLOUTS * horizon];
        Self {
            target_pitch: zeros(),
            target_roll: zeros(),
            nominal_left: zeros(),
            nominal_right: zeros(),
            input_left: zeros(),
            input_right: zeros(),
            own: zeros(),
        }
    }

    /// Lays out the T steps of the nominal sequence `nominal` (u_h): the joint target
    /// q^d + q_dot^d ((h + 1) dt + lead), step h's time (`dt` a rollout step; `lead` how much
    /// later than the tick the first step starts, the actuator model's dead time;
    /// `reference_velocity` q_dot^d is the velocity feedforward's
    /// preview, zero without it), u_h itself (Eq. 5) and u_h - u_ref, the input the control
    /// terms of Eq. (3) see (`input_offset` u_ref, zero without the feedforward), with their
    /// own term under `control`.
    pub(super) fn fill(
        &mut self,
        nominal: &[Vector2<f64>],
        q: Vector2<f64>,
        reference_velocity: Vector2<f64>,
        input_offset: Vector2<f64>,
        (dt, lead): (f64, f64),
        control: &ControlTerms,
    ) {
        let (horizon, r, own_factor) = (nominal.len(), control.r, control.own);
        for (h, nominal) in nominal.iter().enumerate() {
            let target = q + reference_velocity * ((h + 1) as f64 * dt + lead);
            let u = nominal - input_offset;
            let own = r[0] * (own_factor * u[0] * u[0]) + r[1] * (own_factor * u[1] * u[1]);
            for j in (h..self.own.len()).step_by(horizon) {
                self.target_pitch[j] = target[0];
                self.target_roll[j] = target[1];
                self.nominal_left[j] = nominal[0];
                self.nominal_right[j] = nominal[1];
                self.input_left[j] = u[0];
                self.input_right[j] = u[1];
                self.own[j] = own;
            }
        }
    }
}

/// The control terms of Eq. (3) on (u_h, du_{n,h}), per actuator
/// r (perturbation * du^2 + u du + own * u^2): with R, or under the information-theoretic
/// cost lambda u^T Sigma^-1 du only the cross term, with weight lambda / nu in place of R.
#[derive(Debug, Clone, Copy)]
pub(super) struct ControlTerms {
    pub(super) r: [f64; 2],
    pub(super) perturbation: f64,
    pub(super) own: f64,
}

impl ControlTerms {
    pub(super) fn new(s: &MppiSettings, temperature: f64) -> Self {
        if s.control_cost == ControlCost::Information {
            Self {
                r: [temperature / s.exploration_variance; 2],
                perturbation: 0.0,
                own: 0.0,
            }
        } else {
            Self {
                r: s.control_weight,
                perturbation: 0.5 * (1.0 - 1.0 / s.exploration_variance),
                own: 0.5,
            }
        }
    }
}

/// Raw views of the per-rollout arrays of a [`Cache`], so that workers can write disjoint
/// rollout ranges of them at once.
#[derive(Clone, Copy)]
pub(super) struct CachePtrs {
    pub(super) perturbation_left: *mut f64,
    pub(super) perturbation_right: *mut f64,
    pub(super) counters: *mut u64,
    pub(super) normals_first: *mut f64,
    pub(super) normals_second: *mut f64,
    pub(super) state_left: *mut f64,
    pub(super) state_right: *mut f64,
    pub(super) pitch: *mut f64,
    pub(super) roll: *mut f64,
    pub(super) step_costs: *mut f64,
    pub(super) costs: *mut f64,
    pub(super) scratch: *mut f64,
    pub(super) scratch_rows: usize,
    pub(super) rollouts: usize,
    pub(super) horizon: usize,
}

// SAFETY: the pointers are only turned into slices of disjoint rollout ranges
// (`CachePtrs::rollouts`), one range per chunk handed to exactly one thread.
unsafe impl Send for CachePtrs {}
// SAFETY: as above.
unsafe impl Sync for CachePtrs {}

impl CachePtrs {
    pub(super) fn new(c: &mut Cache, rollouts: usize, horizon: usize) -> Self {
        Self {
            perturbation_left: c.perturbation_left.as_mut_ptr(),
            perturbation_right: c.perturbation_right.as_mut_ptr(),
            counters: c.counters.as_mut_ptr(),
            normals_first: c.normals_first.as_mut_ptr(),
            normals_second: c.normals_second.as_mut_ptr(),
            state_left: c.state_left.as_mut_ptr(),
            state_right: c.state_right.as_mut_ptr(),
            pitch: c.pitch.as_mut_ptr(),
            roll: c.roll.as_mut_ptr(),
            step_costs: c.step_costs.as_mut_ptr(),
            costs: c.costs.as_mut_ptr(),
            scratch: c.scratch.as_mut_ptr(),
            scratch_rows: c.scratch_rows,
            rollouts,
            horizon,
        }
    }

    /// The arrays of rollouts `first..last`.
    ///
    /// # Safety
    /// `first <= last <= rollouts`, the cache outlives the slices, and no other live slice
    /// covers any of these rollouts.
    pub(super) unsafe fn rollouts<'a>(&self, first: usize, last: usize) -> RolloutSlices<'a> {
        debug_assert!(first <= last && last <= self.rollouts);
        let (start, len) = (first * self.horizon, (last - first) * self.horizon);
        // SAFETY: in bounds of the N x T (or N) arrays, disjoint by the contract.
        unsafe {
            let step = |p: *mut f64| std::slice::from_raw_parts_mut(p.add(start), len);
            RolloutSlices {
                first,
                perturbation_left: step(self.perturbation_left),
                perturbation_right: step(self.perturbation_right),
                counters: std::slice::from_raw_parts_mut(self.counters.add(start), len),
                normals_first: step(self.normals_first),
                normals_second: step(self.normals_second),
                state_left: step(self.state_left),
                state_right: step(self.state_right),
                pitch: step(self.pitch),
                roll: step(self.roll),
                step_costs: step(self.step_costs),
                costs: std::slice::from_raw_parts_mut(self.costs.add(first), last - first),
                scratch: std::slice::from_raw_parts_mut(
                    self.scratch.add(first * self.scratch_rows),
                    (last - first) * self.scratch_rows,
                ),
            }
        }
    }
}

/// The per-rollout arrays of rollouts `first..first + costs.len()`, indexed from 0.
pub(super) struct RolloutSlices<'a> {
    pub(super) first: usize,
    pub(super) perturbation_left: &'a mut [f64],
    pub(super) perturbation_right: &'a mut [f64],
    pub(super) counters: &'a mut [u64],
    pub(super) normals_first: &'a mut [f64],
    pub(super) normals_second: &'a mut [f64],
    pub(super) state_left: &'a mut [f64],
    pub(super) state_right: &'a mut [f64],
    pub(super) pitch: &'a mut [f64],
    pub(super) roll: &'a mut [f64],
    pub(super) step_costs: &'a mut [f64],
    pub(super) costs: &'a mut [f64],
    /// The actuator rollouts' state of these rollouts ([`Cache::scratch`]).
    pub(super) scratch: &'a mut [f64],
}

/// What every rollout of a tick reads.
pub(super) struct TickInputs<'a> {
    pub(super) settings: &'a MppiSettings,
    pub(super) mapping: &'a dyn Mapping,
    pub(super) origin: Vector2<f64>,
    /// q^d and u_h of each step ([`Cache::pattern`]).
    pub(super) pattern: &'a StepPattern,
    /// The control terms' weights of this tick.
    pub(super) control: ControlTerms,
    /// The joint limits, or +-inf without limits (a NaN joint state is outside either way).
    pub(super) lower: [f64; 2],
    pub(super) upper: [f64; 2],
    pub(super) noise_key: u64,
    /// Under the actuator model: the prediction of this tick and the loop's numbers.
    pub(super) actuator: Option<(&'a Prediction, &'a Loop)>,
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
pub(super) struct Laps<'a> {
    pub(super) phases: Option<&'a mut TickPhases>,
    pub(super) last: Option<Instant>,
}

impl<'a> Laps<'a> {
    pub(super) fn new(phases: Option<&'a mut TickPhases>) -> Self {
        let last = phases.as_ref().map(|_| Instant::now());
        Self { phases, last }
    }

    #[inline]
    pub(super) fn lap(&mut self, phase: fn(&mut TickPhases) -> &mut f64) {
        if let (Some(p), Some(last)) = (self.phases.as_deref_mut(), self.last.as_mut()) {
            let now = Instant::now();
            *phase(p) += (now - *last).as_secs_f64();
            *last = now;
        }
    }
}

/// Calls `$call` with the const `$t` equal to `$horizon` for the horizons the studies use (1 to
/// 5, 10 and 20), and 0 (read the horizon at run time) for any other: with the horizon a
/// constant, the loops along one rollout's T steps unroll instead of running as short loops.
macro_rules! with_horizon {
    ($horizon:expr, $t:ident => $call:expr) => {
        match $horizon {
            1 => {
                const $t: usize = 1;
                $call
            }
            2 => {
                const $t: usize = 2;
                $call
            }
            3 => {
                const $t: usize = 3;
                $call
            }
            4 => {
                const $t: usize = 4;
                $call
            }
            5 => {
                const $t: usize = 5;
                $call
            }
            10 => {
                const $t: usize = 10;
                $call
            }
            20 => {
                const $t: usize = 20;
                $call
            }
            _ => {
                const $t: usize = 0;
                $call
            }
        }
    };
}
pub(super) use with_horizon;

/// Steps 1-4 for one range of rollouts: sample their perturbations (each rollout from its own
/// stream, or mirroring its pair's), roll them out by Eq. (5), map them in one batch and sum
/// their costs (Eqs. 3 and 6) into S_n; compiled for the horizon at hand ([`with_horizon`]).
pub(super) fn evaluate_rollouts(
    inputs: &TickInputs<'_>,
    out: RolloutSlices<'_>,
    laps: &mut Laps<'_>,
) {
    with_horizon!(inputs.settings.horizon, T => evaluate_rollouts_for::<T>(inputs, out, laps))
}

/// [`evaluate_rollouts`] for the horizon `T` (0: the settings' horizon, read at run time).
fn evaluate_rollouts_for<const T: usize>(
    inputs: &TickInputs<'_>,
    mut out: RolloutSlices<'_>,
    laps: &mut Laps<'_>,
) {
    let s = inputs.settings;
    let horizon = if T == 0 { s.horizon } else { T };
    let count = out.costs.len();
    if count == 0 {
        return;
    }
    let sigma = s.exploration_variance.sqrt();

    // Step 1. Rollout n draws its T pairs (left, right) of standard normals from stream n
    // ([`noise::pair_counter`], [`normal_pairs`]). Under mirrored pairs it uses stream n / 2,
    // and an odd n is its partner's draw negated: copied when the partner is in this range,
    // drawn again (and negated) when the range starts with it. The drawing rollouts' counters
    // go in one batch through the vectorised generator, each row of draws is filtered along
    // the horizon (with a noise correlation), then written out scaled by +-sigma.
    let antithetic = s.sampling == Sampling::Antithetic;
    let starts_with_mirror = antithetic && out.first % 2 == 1;
    let drawn = if antithetic {
        (count + usize::from(starts_with_mirror)).div_ceil(2)
    } else {
        count
    };
    let pairs = drawn * horizon;
    for (d, counters) in out.counters[..pairs].chunks_exact_mut(horizon).enumerate() {
        let stream = if antithetic {
            (out.first + usize::from(starts_with_mirror)) / 2 + d - usize::from(starts_with_mirror)
        } else {
            out.first + d
        };
        let start = noise::stream_start(inputs.noise_key, stream);
        for (h, c) in counters.iter_mut().enumerate() {
            *c = noise::pair_counter(start, h);
        }
    }
    let (z_left, z_right) = (
        &mut out.normals_first[..pairs],
        &mut out.normals_second[..pairs],
    );
    normal_pairs(&out.counters[..pairs], z_left, z_right);
    let rho = s.noise_correlation;
    if rho != 0.0 {
        // AR(1) across the horizon, stationary from the first step.
        let innovation = (1.0 - rho * rho).sqrt();
        for z in z_left
            .chunks_exact_mut(horizon)
            .chain(z_right.chunks_exact_mut(horizon))
        {
            for h in 1..horizon {
                z[h] = rho * z[h - 1] + innovation * z[h];
            }
        }
    }
    let scaled = |row: &mut [f64], scale: f64, z: &[f64]| {
        for (du, &z) in row.iter_mut().zip(z) {
            *du = scale * z;
        }
    };
    let mut rows = out
        .perturbation_left
        .chunks_exact_mut(horizon)
        .zip(out.perturbation_right.chunks_exact_mut(horizon));
    let mut draws = z_left
        .chunks_exact(horizon)
        .zip(z_right.chunks_exact(horizon));
    if starts_with_mirror && let (Some((left, right)), Some((zl, zr))) = (rows.next(), draws.next())
    {
        scaled(left, -sigma, zl);
        scaled(right, -sigma, zr);
    }
    for (zl, zr) in draws {
        let Some((left, right)) = rows.next() else {
            break;
        };
        scaled(left, sigma, zl);
        scaled(right, sigma, zr);
        if antithetic && let Some((left, right)) = rows.next() {
            scaled(left, -sigma, zl);
            scaled(right, -sigma, zr);
        }
    }
    laps.lap(|p| &mut p.sampling_s);

    // Eq. (5), psi_{n,h+1} = psi_{n,h} + (u_h + du_{n,h}) dt: the increments in one flat loop
    // per block of rollouts (it vectorises), then summed along each rollout from psi_0 in the
    // order h = 0, 1, ...
    // Under the actuator model the actuator loop instead ([`super::actuator`]).
    if let Some((prediction, model)) = inputs.actuator {
        actuator_states(inputs, prediction, model, &mut out);
    } else {
        increments(inputs, &mut out);
        for (left, right) in out
            .state_left
            .chunks_exact_mut(horizon)
            .zip(out.state_right.chunks_exact_mut(horizon))
        {
            let [mut psi_left, mut psi_right] = [inputs.origin[0], inputs.origin[1]];
            for (l, r) in left.iter_mut().zip(right.iter_mut()) {
                psi_left += *l;
                psi_right += *r;
                *l = psi_left;
                *r = psi_right;
            }
        }
    }
    laps.lap(|p| &mut p.rollout_s);

    // Step 3: all states of the range through the mapping at once.
    inputs
        .mapping
        .joint_batch(out.state_left, out.state_right, out.pitch, out.roll);
    laps.lap(|p| &mut p.mapping_s);

    // Step 4: Eq. (6) on q_{n,h+1} plus the control terms of Eq. (3) on (u_h, du_{n,h}), step
    // by step in one flat loop per block of rollouts, then summed over each rollout's steps in
    // the order h = 0, 1, ... Branch-free so that it vectorises: a NaN joint state (outside
    // the mapping's workspace, where no assembly exists) makes the sum NaN, and the rollout
    // then gets S_n = +inf and no weight at all, worse than any limit violation.
    step_costs(inputs, &mut out);
    for (cost, steps) in out
        .costs
        .iter_mut()
        .zip(out.step_costs.chunks_exact(horizon))
    {
        let total = steps.iter().fold(0.0, |sum, c| sum + c);
        *cost = if total.is_finite() {
            total
        } else {
            f64::INFINITY
        };
    }
    laps.lap(|p| &mut p.cost_s);
}

/// (u_h + du_{n,h}) dt of every step of a range of rollouts into its state arrays.
#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2+fma"))]
fn increments(inputs: &TickInputs<'_>, out: &mut RolloutSlices<'_>) {
    increments_flat(inputs, out)
}

#[inline(always)]
fn increments_flat(inputs: &TickInputs<'_>, out: &mut RolloutSlices<'_>) {
    let block = PATTERN_ROLLOUTS * inputs.settings.horizon;
    let (p, dt) = (inputs.pattern, inputs.settings.rollout_dt());
    for (((left, right), du_left), du_right) in out
        .state_left
        .chunks_mut(block)
        .zip(out.state_right.chunks_mut(block))
        .zip(out.perturbation_left.chunks(block))
        .zip(out.perturbation_right.chunks(block))
    {
        let n = left.len();
        let (right, du_left, du_right) = (&mut right[..n], &du_left[..n], &du_right[..n]);
        let (u_left, u_right) = (&p.nominal_left[..n], &p.nominal_right[..n]);
        for j in 0..n {
            left[j] = (u_left[j] + du_left[j]) * dt;
            right[j] = (u_right[j] + du_right[j]) * dt;
        }
    }
}

/// The cost of every step of a range of rollouts (its joint states and perturbations) into
/// `costs`.
#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2+fma"))]
fn step_costs(inputs: &TickInputs<'_>, out: &mut RolloutSlices<'_>) {
    step_costs_flat(inputs, out)
}

#[inline(always)]
fn step_costs_flat(inputs: &TickInputs<'_>, out: &mut RolloutSlices<'_>) {
    let s = inputs.settings;
    let block = PATTERN_ROLLOUTS * s.horizon;
    let p = inputs.pattern;
    let ControlTerms {
        r: [r_left, r_right],
        perturbation,
        ..
    } = inputs.control;
    let (tracking, penalty, slope) = (s.tracking_weight, s.limit_penalty, s.limit_slope);
    let ([lower_pitch, lower_roll], [upper_pitch, upper_roll]) = (inputs.lower, inputs.upper);
    for ((((costs, pitch), roll), du_left), du_right) in out
        .step_costs
        .chunks_mut(block)
        .zip(out.pitch.chunks(block))
        .zip(out.roll.chunks(block))
        .zip(out.perturbation_left.chunks(block))
        .zip(out.perturbation_right.chunks(block))
    {
        let n = costs.len();
        let (pitch, roll, du_left, du_right) =
            (&pitch[..n], &roll[..n], &du_left[..n], &du_right[..n]);
        let (target_pitch, target_roll) = (&p.target_pitch[..n], &p.target_roll[..n]);
        let (input_left, input_right, own) = (&p.input_left[..n], &p.input_right[..n], &p.own[..n]);
        for j in 0..n {
            let (e_pitch, e_roll) = (target_pitch[j] - pitch[j], target_roll[j] - roll[j]);
            // `&`, not `&&`: no branches in the loop.
            let inside = (pitch[j] >= lower_pitch)
                & (pitch[j] <= upper_pitch)
                & (roll[j] >= lower_roll)
                & (roll[j] <= upper_roll);
            let (dl, dr) = (du_left[j], du_right[j]);
            // How far outside, summed over the joints (the slope's term; 0 inside).
            let excess = (pitch[j] - upper_pitch).max(0.0)
                + (lower_pitch - pitch[j]).max(0.0)
                + (roll[j] - upper_roll).max(0.0)
                + (lower_roll - roll[j]).max(0.0);
            costs[j] = tracking * (e_pitch * e_pitch + e_roll * e_roll)
                + if inside {
                    0.0
                } else {
                    penalty * (1.0 + slope * excess)
                }
                + r_left * (perturbation * dl * dl + input_left[j] * dl)
                + r_right * (perturbation * dr * dr + input_right[j] * dr)
                + own[j];
        }
    }
}
