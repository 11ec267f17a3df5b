//! Linear MPC as a quadratic program, solved every tick with Clarabel (a pure-Rust
//! interior-point solver): the paper's Section I claim, "linear MPC ... unsuitable for
//! high-frequency control", made testable, on the ideal plant and on the robot as it really is.
//!
//! **Model.** The ankle linearised at the measured state, in joint space: a double integrator
//!
//! ```text
//! q'' = J B tau_applied + d
//! ```
//!
//! with J the mapping's Jacobian at the measured psi, B = diag(1 / I) the motors' inertia (the
//! same model as the CBF filter, [`crate::control::pd_cbf`]) and d a disturbance observer's
//! estimate of the acceleration the model leaves out (gravity, friction, a torque constant's
//! error), held over the horizon. Time runs in control ticks of dt = 1 ms, the motion by
//! semi-implicit Euler (v += a dt, then q += v dt, as MuJoCo's integrator).
//!
//! **The loop's round trip.** The actuator path is the one of MPPI's actuator model
//! ([`crate::control::mppi::model`], same settings, same numbers from `ankle-mppi identify`):
//!
//! ```text
//! command u ──(dead time D ticks)──> tau_cmd ──(first-order lag, a = 1 - exp(-2 pi f dt))──> tau_applied
//! tau_{n+1} = tau_n + a (e_n - tau_n)        (e_n: the command entering the lag at tick n)
//! ```
//!
//! Ticks are counted from the state x_0 that the reading describes (the plant's readings are
//! one tick old, so x_1 is the state now). A command computed from x_0 first moves the motors
//! from x_{D+1} on (`delay_ticks` D: 0 on the ideal plant, whose torque acts in the step it is
//! set; 2 on the `hardware` profile, one tick of bus delay and one of the 300 Hz lag, which
//! MuJoCo's `filterexact` actuator applies a step late). With `bandwidth_hz` f = 0 there is no
//! lag (a = 1). The D commands already sent and not yet in the lag, and the lag's state tau_0
//! at x_0 (run on the commands sent, clamped to the torque bound), are kept by the controller,
//! so the reading is carried forward over the whole round trip before the horizon starts (a
//! Smith predictor, as MPPI's `rollout_origin = "predicted"`):
//!
//! ```text
//! for n = 0..D:   x_{n+1} = move(x_n, tau_n);   tau_{n+1} = tau_n + a (c_n - tau_n)   (n < D)
//! ```
//!
//! c_0..c_{D-1} the commands in flight, oldest first. The horizon starts from x_{D+1} with the
//! lag at tau_D; the command u_0 of this tick enters the lag next (tau_{D+1} = tau_D + a (u_0 -
//! tau_D)). The disturbance observer compares each measured acceleration with the one the
//! model's applied torque explains (J B tau_0 over x_0 -> x_1), not the one of the command
//! sent, which the loop has not applied yet.
//!
//! **Problem.** Over H steps of h = m dt (default 10 x 2 ms = 20 ms; m whole ticks), the
//! inputs u_0..u_{H-1} held over each step, the state at the end of step k is
//! x_{D+1+(k+1)m} =: (q_k, v_k). It is affine in the inputs:
//!
//! ```text
//! q_k = q_free_k + sum_{j<=k} g_{k-j} J B u_j        v_k = v_free_k + sum_{j<=k} g'_{k-j} J B u_j
//! q_free_k = q_{D+1} + N_k dt v_{D+1} + l_k J B tau_D + c_k d      (N_k = (k+1) m ticks)
//! ```
//!
//! with the scalars g, g' (the lagged response to a unit input held over one step), l (the lag's
//! state decaying) and c (a constant acceleration) computed once from D, f, m (the lag is the
//! same for both motors, so every input's effect is a scalar times J B). The QP, over the 2H
//! torques u and 2H slacks s (one per step and joint):
//!
//! ```text
//! minimise   sum_k Q |q_k - q^d_k|^2 + W |v_k - q_dot^d|^2 + R |u_k|^2 + rho sum_{k,i} s_{k,i}
//! subject to lo_i - s_{k,i} <= q_{k,i} <= hi_i + s_{k,i},   s_{k,i} >= 0   (soft joint limits)
//!            |u_{k,i}| <= tau_max                                            (hard torque bound)
//! ```
//!
//! with q^d_k = q^d + q_dot^d (D + N_k) dt the reference extrapolated along its velocity to the
//! time of step k. Condensed: 4H variables; 4H joint-limit rows, 2H slack rows and 4H torque
//! rows. The first torque u_0 is applied.
//!
//! **Soft limits, exact penalty.** The joint limits are soft so that the QP is always feasible
//! (before, a latency that had already carried a joint past a limit made the hard problem
//! infeasible, and the tick fell back to a PD). The penalty is the L1 norm of the slacks, which
//! is *exact*: whenever the hard-limit problem is feasible and rho is above the largest dual
//! multiplier of its limit rows, the soft problem has the same solution, with s = 0 (an L2
//! penalty would let the plan cross the limit by a little on every tick). The multipliers are
//! the cost's pull on a held limit, about 2 Q times the distance the reference asks past it,
//! summed over the steps a row holds back: with the default Q = 1e5 the paper's scenarios
//! (references up to 0.1 rad past a limit) measured at most 9e4 (the clipped sine on the
//! `hardware` profile; 2e4-3e4 on the ideal plant; `tests/mpc.rs`), so the default
//! `limit_penalty` rho = 1e6 is exact with a margin of 11 (the multipliers scale with Q: raise
//! rho with `tracking_weight`). A larger rho buys nothing while exact and costs Clarabel
//! iterations (1e7: more solves at the iteration limit); 1e5 would be barely above the
//! multipliers. When the hard problem is infeasible, the plan with the least summed violation,
//! then the least cost, is taken, which brakes at the torque bound.
//!
//! **Solver.** One [`DefaultSolver`] is built at the first tick and its data updated in
//! place every tick after (same sparsity; Clarabel's presolve is off so that updates are
//! allowed). An interior-point method has no warm start: each tick solves from scratch,
//! reusing the symbolic factorisation. The response scalars and the Hessian's step-by-step
//! pattern are fixed by the settings and computed once, so a tick fills P, q, A, b in O(H^2).
//! If the solver does not report a solution (a numerical failure, the iteration limit), the
//! tick falls back to a PD towards the reference clipped to the limits, with the gains
//! `fallback_kp`, `fallback_kd` (the robot's own tuned PD gains belong there: the ideal plant's
//! default limit-cycles on the hardware robot), and reports [`TickFault::SolverFailed`].
//! Clarabel allocates once per solve (its timers' map; `tests/mppi_alloc.rs`); the MPC itself
//! allocates nothing per tick.

use std::sync::Arc;
use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};
use nalgebra::{Matrix2, Vector2};

use crate::control::joint_model::{
    DEFAULT_INERTIA_KGM2, DT, INERTIA_FIELD, OBSERVER_FIELD, Observer, input_matrix,
};
use crate::control::kind::{BuildContext, ControllerKind, KindSettings, parse_config};
use crate::control::mppi::model::MAX_MODEL_DELAY;
use crate::control::pd::{DEFAULT_KD, DEFAULT_KP, PdSettings, jacobian_pd, limp};
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;
use crate::math::filter::lowpass_coefficient;
use crate::settings::{Field, SettingError, Settings, check_fields, field};

/// The most control ticks a prediction step may span.
pub const MAX_TICKS_PER_STEP: usize = 100;

/// The descriptor of the fallback PD's joint stiffness (the PD's `kp`, not searched here).
const FALLBACK_KP_FIELD: Field = field().symbol("Kp_f").unit("N m/rad").non_negative();
/// The descriptor of the fallback PD's joint damping.
const FALLBACK_KD_FIELD: Field = field().symbol("Kd_f").unit("N m s/rad").non_negative();

crate::settings! {
    /// Settings of `mpc`.
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct MpcSettings {
        /// Prediction steps H (1-100). Default 10. Tuned over 2-20: at the scenarios' 4 ms
        /// step that is an 8-80 ms look-ahead, past a step's settling; the QP's cost grows
        /// with H, and 20 already takes most of the 1 ms tick.
        pub horizon: usize = 10 => field().symbol("H").unit("steps").min(1.0).max(100.0).sweep().search(2.0, 20.0),
        /// Length of a prediction step h, s: a whole number of 1 ms control ticks (1 to 100).
        /// Default 0.002 (a 20 ms horizon).
        pub step_s: f64 = 0.002 => field().symbol("h").unit("s").positive().sweep(),
        /// Weight Q on the joint error, 1/rad^2 per step. Default 1e5.
        pub tracking_weight: f64 = 1e5 => field().symbol("Q").unit("1/rad^2").positive().sweep().search_log(1e3, 1e7),
        /// Weight W on the joint velocity error, s^2/rad^2 per step. Default 50.
        pub velocity_weight: f64 = 50.0 => field().symbol("W").unit("s^2/rad^2").non_negative().sweep().search(0.0, 500.0),
        /// Weight R on the torque, 1/(N m)^2 per step. Default 1e-2.
        pub control_weight: f64 = 1e-2 => field().symbol("R").unit("1/(N m)^2").positive().sweep().search_log(1e-4, 1.0),
        /// The motors' inertia in the model (left, right), kg m^2. Default 0.035 (the bundled
        /// model's, as for the CBF filter).
        pub inertia_kgm2: [f64; 2] = DEFAULT_INERTIA_KGM2 => INERTIA_FIELD,
        /// The torque bound of the constraints, N m. Default 45 (the motors').
        pub torque_limit_nm: f64 = 45.0 => field().unit("N m").positive(),
        /// Cut-off of the disturbance observer, Hz (0: off). Default 20.
        pub observer_hz: f64 = 20.0 => OBSERVER_FIELD,
        /// Clarabel's iteration limit. Default 50.
        pub max_iterations: u32 = 50 => field().min(1.0),
        /// Dead time D of the loop, ticks, as `mppi.model.delay_ticks`: a command computed from
        /// a reading of the state at tick i first moves the motors from tick i + D + 1 on (the
        /// reading's own tick of age is counted apart). The reading is carried forward over the
        /// round trip with the commands in flight before the horizon starts. Default 0 (the
        /// ideal plant); 2 on the `hardware` profile (one tick of bus delay, one of the torque
        /// lag; `ankle-mppi identify` measures it).
        pub delay_ticks: usize = 0 => field().symbol("D").unit("ticks").min(0.0).max(MAX_MODEL_DELAY as f64).sweep(),
        /// Bandwidth f of the drive's torque loop in the model, Hz: the applied torque follows
        /// the command through a first-order lag of time constant 1 / (2 pi f). 0: no lag.
        /// Default 0 (the ideal plant); 300 on the `hardware` profile.
        pub bandwidth_hz: f64 = 0.0 => field().unit("Hz").min(0.0).sweep(),
        /// Weight rho of the L1 penalty on the joint limits' slack, 1/rad per step: exact (no
        /// slack whenever the hard limits are feasible) while above the limit rows' dual
        /// multipliers, about 2 Q times the distance the reference asks past a limit (see the
        /// module docs). Default 1e6.
        pub limit_penalty: f64 = 1e6 => field().symbol("rho").unit("1/rad").positive(),
        /// Joint stiffness (pitch, roll) of the PD a tick falls back to when the solver finds
        /// no solution, N m/rad. Default the PD's, (1500, 1500) (tuned on the ideal plant).
        pub fallback_kp: [f64; 2] = DEFAULT_KP => FALLBACK_KP_FIELD,
        /// Joint damping (pitch, roll) of that PD, N m s/rad. Default the PD's, (16, 12).
        pub fallback_kd: [f64; 2] = DEFAULT_KD => FALLBACK_KD_FIELD,
    }
}

impl MpcSettings {
    /// Control ticks per prediction step (`step_s` / 1 ms), if whole and 1 to
    /// [`MAX_TICKS_PER_STEP`].
    pub fn ticks_per_step(&self) -> Option<usize> {
        let m = (self.step_s / DT).round();
        ((1.0..=MAX_TICKS_PER_STEP as f64).contains(&m)
            && (m * DT - self.step_s).abs() <= 1e-9 * self.step_s)
            .then_some(m as usize)
    }

    /// The torque lag's coefficient per tick, 1 - exp(-2 pi f dt) (1 without a lag).
    pub fn lag_coefficient(&self) -> f64 {
        if self.bandwidth_hz > 0.0 {
            lowpass_coefficient(self.bandwidth_hz, DT)
        } else {
            1.0
        }
    }

    /// Checks every field against its descriptor, and that a step is whole ticks.
    ///
    /// # Errors
    /// [`SettingError::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SettingError> {
        check_fields(self)?;
        if self.ticks_per_step().is_none() {
            return Err(SettingError::Invalid {
                path: "step_s".into(),
                value: format!("{:?}", self.step_s),
                expected: format!(
                    "a whole number (1 to {MAX_TICKS_PER_STEP}) of control periods dt = {DT} s"
                ),
            });
        }
        Ok(())
    }
}

impl KindSettings for MpcSettings {
    fn kind() -> &'static ControllerKind {
        &KIND
    }
    fn check(&self) -> Result<(), SettingError> {
        self.validate()
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(Mpc::new(self.clone(), Arc::clone(&ctx.mapping))))
    }
}

/// `kind = "mpc"`: linear MPC on Clarabel.
pub static KIND: ControllerKind = ControllerKind {
    kind: "mpc",
    label: "linear MPC",
    colour: [140, 86, 75],
    seeded: false,
    parse: parse_config::<MpcSettings>,
    fields: MpcSettings::FIELDS,
};

/// The problem's matrices in Clarabel's CSC layout, with buffers for the values that change
/// every tick (sized once).
struct Qp {
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
}

/// The horizon's response to each input, in ticks of the model: fixed by the settings, so
/// computed once (see the module docs). Index k: the end of step k.
#[derive(Debug, Clone)]
struct Response {
    /// g_n, g'_n: position (s^2) and velocity (s) at the end of step j + n per unit of J B u_j
    /// held over step j, through the lag.
    position: Vec<f64>,
    velocity: Vec<f64>,
    /// l_k, l'_k: of the lag's state at the horizon's start, J B tau_D, decaying.
    lag_position: Vec<f64>,
    lag_velocity: Vec<f64>,
    /// c_k, c'_k: of a constant acceleration d.
    accel_position: Vec<f64>,
    accel_velocity: Vec<f64>,
    /// N_k dt: of the velocity at the horizon's start, on position, s.
    span: Vec<f64>,
    /// Time from now to the end of step k, s: (D + N_k) dt (where the reference is taken).
    time: Vec<f64>,
    /// M[jr][jc] = sum_{k >= max(jr, jc)} Q g_{k-jr} g_{k-jc} + W g'_{k-jr} g'_{k-jc}, row-major
    /// H x H: P's entry of inputs jr, jc is 2 M (J B)^T (J B) (+ 2 R on the diagonal).
    hessian: Vec<f64>,
}

impl Response {
    fn new(s: &MpcSettings) -> Self {
        let (h, m) = (s.horizon, s.ticks_per_step().unwrap_or(1).max(1));
        let a = s.lag_coefficient();
        // One tick-by-tick run per input shape: the lag's state starts at `tau`, the entering
        // command is `input(t)` at horizon tick t, and the acceleration is `accel` plus the
        // applied torque; the position and velocity are read at the end of each step.
        let run = |tau0: f64, input: &dyn Fn(usize) -> f64, accel: f64| {
            let (mut tau, mut q, mut v) = (tau0, 0.0, 0.0);
            let mut out = Vec::with_capacity(h);
            for t in 0..h * m {
                tau += a * (input(t) - tau);
                v += (tau + accel) * DT;
                q += v * DT;
                if (t + 1) % m == 0 {
                    out.push((q, v));
                }
            }
            out
        };
        let split = |x: Vec<(f64, f64)>| -> (Vec<f64>, Vec<f64>) { x.into_iter().unzip() };
        let (position, velocity) = split(run(0.0, &|t| if t < m { 1.0 } else { 0.0 }, 0.0));
        let (lag_position, lag_velocity) = split(run(1.0, &|_| 0.0, 0.0));
        let (accel_position, accel_velocity) = split(run(0.0, &|_| 0.0, 1.0));
        let span = (0..h).map(|k| ((k + 1) * m) as f64 * DT).collect();
        let time = (0..h)
            .map(|k| (s.delay_ticks + (k + 1) * m) as f64 * DT)
            .collect();
        let (wq, wv) = (s.tracking_weight, s.velocity_weight);
        let mut hessian = vec![0.0; h * h];
        for jr in 0..h {
            for jc in 0..h {
                hessian[jr * h + jc] = (jr.max(jc)..h)
                    .map(|k| {
                        wq * position[k - jr] * position[k - jc]
                            + wv * velocity[k - jr] * velocity[k - jc]
                    })
                    .sum();
            }
        }
        Self {
            position,
            velocity,
            lag_position,
            lag_velocity,
            accel_position,
            accel_velocity,
            span,
            time,
            hessian,
        }
    }
}

/// What the last solve found: how hard the joint limits pressed on the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Clarabel's status was solved (or almost).
    pub solved: bool,
    /// Clarabel's iterations.
    pub iterations: u32,
    /// The largest slack, rad: how far the plan goes past a limit (0: it stays within them).
    pub slack_max_rad: f64,
    /// The largest dual multiplier of a joint-limit row, 1/rad. Below `limit_penalty` the
    /// slacks are zero; at it, the hard limits were infeasible.
    pub multiplier_max: f64,
}

/// The MPC controller.
pub struct Mpc {
    settings: MpcSettings,
    mapping: Arc<dyn Mapping>,
    qp: Qp,
    /// The disturbance observer.
    observer: Observer,
    /// The horizon's response scalars.
    response: Response,
    /// The lag's coefficient per tick.
    lag: f64,
    /// The commands sent and not yet in the lag (the last D, a ring from `sent_next`, the
    /// oldest there).
    in_flight: [Vector2<f64>; MAX_MODEL_DELAY],
    sent_next: usize,
    /// The model's applied torque at the state of the latest reading (the lag's state, run on
    /// the commands sent).
    torque_origin: Vector2<f64>,
    /// Scratch: per step, the predicted position and velocity with zero input, then the
    /// gradients J B^T (q_free - q^d), J B^T (v_free - q_dot^d).
    free: Vec<(Vector2<f64>, Vector2<f64>)>,
}

/// The upper triangle of an n x n symmetric matrix whose first `dense` rows and columns are
/// dense and the rest zero, as CSC (every entry of the dense block structural).
fn dense_upper(dense: usize, n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for j in 0..n {
        if j < dense {
            rowval.extend(0..=j);
        }
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    CscMatrix::new(n, n, colptr, rowval, vec![0.0; nnz])
}

/// The constraint matrix's pattern, columns the 2H torques then the 2H slacks (step k, joint
/// i: column 2H + 2k + i). Rows 0..4H the joint limits (step k, joint i, upper then lower: row
/// 4k + 2i + {0, 1}), depending on the torques of steps j <= k (and the other joint's through
/// J) and on their slack; rows 4H..6H the slacks' signs (row 4H + 2k + i); rows 6H..10H the
/// torque bounds (row 6H + 2c + {0, 1} for torque column c).
fn constraint_pattern(h: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for col in 0..2 * h {
        let j = col / 2;
        // Torque of step j moves the predicted joints of steps k >= j.
        for k in j..h {
            rowval.extend(4 * k..4 * k + 4);
        }
        // Its two bounds.
        rowval.push(6 * h + 2 * col);
        rowval.push(6 * h + 2 * col + 1);
        colptr.push(rowval.len());
    }
    for slack in 0..2 * h {
        // Slack (k, i) = slack 2k + i loosens rows 4k + 2i + {0, 1}.
        rowval.push(2 * slack);
        rowval.push(2 * slack + 1);
        rowval.push(4 * h + slack);
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    CscMatrix::new(10 * h, 4 * h, colptr, rowval, vec![0.0; nnz])
}

impl Mpc {
    /// An MPC controller (settings checked by the kind).
    pub fn new(settings: MpcSettings, mapping: Arc<dyn Mapping>) -> Self {
        let h = settings.horizon;
        let mut a = constraint_pattern(h);
        // The slacks' entries never change: -1 in their limit rows and sign row.
        let slack_start = a.colptr[2 * h];
        a.nzval[slack_start..].fill(-1.0);
        Self {
            qp: Qp {
                p: dense_upper(2 * h, 4 * h),
                a,
                q: vec![0.0; 4 * h],
                b: vec![0.0; 10 * h],
                solver: None,
            },
            free: vec![(Vector2::zeros(), Vector2::zeros()); h],
            observer: Observer::new(settings.observer_hz),
            response: Response::new(&settings),
            lag: settings.lag_coefficient(),
            in_flight: [Vector2::zeros(); MAX_MODEL_DELAY],
            sent_next: 0,
            torque_origin: Vector2::zeros(),
            settings,
            mapping,
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// What the last solve found (None before the first).
    pub fn last_solve(&self) -> Option<SolveReport> {
        let solver = self.qp.solver.as_ref()?;
        let h = self.settings.horizon;
        let sol = &solver.solution;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        Some(SolveReport {
            solved: matches!(
                sol.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ),
            iterations: sol.iterations,
            slack_max_rad: max(&sol.x[2 * h..4 * h]),
            multiplier_max: max(&sol.z[..4 * h]),
        })
    }

    fn solver_settings(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .max_iter(self.settings.max_iterations)
            .build()
            .expect("valid settings")
    }

    /// The reading (q, q_dot) carried forward over the dead time with the commands in flight
    /// and the lag, under the model's input matrix `jb` and disturbance `d`: the state x_{D+1}
    /// where the horizon starts and the lag's state tau_D there.
    fn predict(
        &self,
        mut q: Vector2<f64>,
        mut v: Vector2<f64>,
        jb: &Matrix2<f64>,
        d: Vector2<f64>,
    ) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let delay = self.settings.delay_ticks;
        let mut tau = self.torque_origin;
        for n in 0..=delay {
            v += (jb * tau + d) * DT;
            q += v * DT;
            if n < delay {
                let command = self.in_flight[(self.sent_next + n) % delay];
                tau += (command - tau) * self.lag;
            }
        }
        (q, v, tau)
    }

    /// Fills P, q, A, b for the horizon's start (q, q_dot), the lag's state `tau` there, the
    /// model's input matrix `jb` (J B) and disturbance `d`, and the reference.
    #[allow(clippy::too_many_arguments)]
    fn build(
        &mut self,
        q0: Vector2<f64>,
        v0: Vector2<f64>,
        tau: Vector2<f64>,
        jb: &Matrix2<f64>,
        d: Vector2<f64>,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) {
        let s = &self.settings;
        let g = &self.response;
        let n = s.horizon;
        let (wq, wv, wr) = (s.tracking_weight, s.velocity_weight, s.control_weight);
        let lag_accel = jb * tau;
        for k in 0..n {
            let fq = q0 + v0 * g.span[k] + lag_accel * g.lag_position[k] + d * g.accel_position[k];
            let fv = v0 + lag_accel * g.lag_velocity[k] + d * g.accel_velocity[k];
            self.free[k] = (fq, fv);
        }
        // A and b: the joint limits (far bounds without limits keep the sparsity).
        let (lo, hi) = match limits {
            Some(l) => (l.lower(), l.upper()),
            None => (Vector2::repeat(-1e3), Vector2::repeat(1e3)),
        };
        for k in 0..n {
            let (fq, _) = self.free[k];
            for i in 0..2 {
                self.qp.b[4 * k + 2 * i] = hi[i] - fq[i];
                self.qp.b[4 * k + 2 * i + 1] = fq[i] - lo[i];
            }
        }
        self.qp.b[4 * n..6 * n].fill(0.0);
        self.qp.b[6 * n..].fill(s.torque_limit_nm);
        let mut idx = 0;
        for col in 0..2 * n {
            let (j, a) = (col / 2, col % 2);
            for k in j..n {
                let gain = g.position[k - j];
                for i in 0..2 {
                    let e = gain * jb[(i, a)];
                    self.qp.a.nzval[idx] = e;
                    self.qp.a.nzval[idx + 1] = -e;
                    idx += 2;
                }
            }
            self.qp.a.nzval[idx] = 1.0;
            self.qp.a.nzval[idx + 1] = -1.0;
            idx += 2;
        }
        // P = 2 (M (J B)^T (J B) + R I) on the torques, upper triangle, column by column.
        let jtj = jb.transpose() * jb;
        let mut idx = 0;
        for col in 0..2 * n {
            let (jc, ac) = (col / 2, col % 2);
            for row in 0..=col {
                let (jr, ar) = (row / 2, row % 2);
                let mut v = g.hessian[jr * n + jc] * jtj[(ar, ac)];
                if row == col {
                    v += wr;
                }
                self.qp.p.nzval[idx] = 2.0 * v;
                idx += 1;
            }
        }
        // q = 2 sum_k g_{k-j} Q (J B)^T (q_free_k - q^d_k) + g'_{k-j} W (J B)^T (v_free_k -
        // q_dot^d) on the torques; rho on the slacks.
        for k in 0..n {
            let (fq, fv) = self.free[k];
            let eq = fq - (r.q + r.q_dot * g.time[k]);
            let ev = fv - r.q_dot;
            self.free[k] = (jb.tr_mul(&eq) * wq, jb.tr_mul(&ev) * wv);
        }
        for col in 0..2 * n {
            let (j, a) = (col / 2, col % 2);
            let mut v = 0.0;
            for k in j..n {
                let (eq, ev) = self.free[k];
                v += g.position[k - j] * eq[a] + g.velocity[k - j] * ev[a];
            }
            self.qp.q[col] = 2.0 * v;
        }
        self.qp.q[2 * n..].fill(s.limit_penalty);
    }

    /// Solves the current problem; the first step's torque, if solved.
    fn solve(&mut self) -> Option<Vector2<f64>> {
        let cones = [NonnegativeConeT(10 * self.settings.horizon)];
        match &mut self.qp.solver {
            None => {
                let settings = self.solver_settings();
                let solver = DefaultSolver::new(
                    &self.qp.p, &self.qp.q, &self.qp.a, &self.qp.b, &cones, settings,
                )
                .ok()?;
                self.qp.solver = Some(solver);
            }
            Some(solver) => {
                solver
                    .update_data(&self.qp.p.nzval, &self.qp.q, &self.qp.a.nzval, &self.qp.b)
                    .ok()?;
            }
        }
        let solver = self.qp.solver.as_mut()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = &solver.solution.x;
                let tau = Vector2::new(x[0], x[1]);
                tau.iter().all(|v| v.is_finite()).then_some(tau)
            }
            _ => None,
        }
    }

    /// Records the command sent at this tick: the oldest command in flight (this one, without
    /// a dead time) enters the lag at the reading's state, and `torque`, as the motors can
    /// apply it, joins the ring.
    fn sent(&mut self, torque: Vector2<f64>) {
        let limit = self.settings.torque_limit_nm;
        let torque = torque.map(|t| t.clamp(-limit, limit));
        let delay = self.settings.delay_ticks;
        let entering = if delay == 0 {
            torque
        } else {
            self.in_flight[self.sent_next]
        };
        self.torque_origin += (entering - self.torque_origin) * self.lag;
        if delay > 0 {
            self.in_flight[self.sent_next] = torque;
            self.sent_next = (self.sent_next + 1) % delay;
        }
    }
}

impl Controller for Mpc {
    fn name(&self) -> &str {
        "mpc"
    }

    fn reset(&mut self, _m: &Measurement) {
        self.observer.reset();
        self.in_flight = [Vector2::zeros(); MAX_MODEL_DELAY];
        self.sent_next = 0;
        self.torque_origin = Vector2::zeros();
    }

    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let (q, jacobian) = match self.mapping.joint_and_jacobian(m.psi) {
            Ok(x) => x,
            Err(outside) => {
                // No joint state to observe: the observer starts again at the next good one.
                self.observer.reset();
                self.sent(Vector2::zeros());
                let fault = Some(TickFault::OutsideWorkspace(outside));
                return (limp(), TickStatus::direct(start, fault));
            }
        };
        let q_dot = jacobian * m.psi_dot;
        let jb = input_matrix(&jacobian, self.settings.inertia_kgm2);
        let d = self.observer.estimate(q_dot);
        let (q0, v0, tau) = self.predict(q, q_dot, &jb, d);
        self.build(q0, v0, tau, &jb, d, r, limits);
        let (torque, fault) = match self.solve() {
            Some(tau) => (tau, None),
            None => {
                // The clipped-reference PD, as `pd_clip` computes it, with the fallback gains.
                let goal = limits.map_or(r.q, |l| {
                    Vector2::from_fn(|i, _| r.q[i].clamp(l.lower()[i], l.upper()[i]))
                });
                let shaped = JointReference {
                    q: goal,
                    q_dot: Vector2::zeros(),
                };
                let gains = PdSettings {
                    kp: self.settings.fallback_kp,
                    kd: self.settings.fallback_kd,
                };
                let tau = jacobian_pd(self.mapping.as_ref(), &gains, m, &shaped)
                    .map_or(Vector2::zeros(), |law| law.torque);
                (tau, Some(TickFault::SolverFailed))
            }
        };
        // The acceleration from this reading to the next is the applied torque's, tau_0.
        self.observer.record(q_dot, jb * self.torque_origin, d);
        self.sent(torque);
        let nan = Vector2::repeat(f64::NAN);
        let command = Command {
            torque,
            psi_desired: nan,
            psi_dot_desired: nan,
            q_estimate: q,
            q_dot_estimate: q_dot,
        };
        (command, TickStatus::direct(start, fault))
    }
}

#[cfg(test)]
mod tests;
