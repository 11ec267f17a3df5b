//! Linear MPC as a quadratic program, solved every tick with Clarabel (a pure-Rust
//! interior-point solver): the paper's Section I claim, "linear MPC ... unsuitable for
//! high-frequency control", made testable.
//!
//! **Model.** The ankle linearised at the measured state, in joint space: a double integrator
//! q'' = J B tau + d, with J the mapping's Jacobian at the measured psi, B = diag(1 / I) the
//! motors' inertia (the same model as the CBF filter, [`crate::control::pd_cbf`]) and d a
//! disturbance observer's estimate of the acceleration the model leaves out (gravity above
//! all), held over the horizon. The measurement is one tick old (the plant's readings are), so
//! the horizon starts from it carried forward over `latency_ticks` with the torque sent.
//!
//! **Problem.** Over H steps of h seconds (default 10 x 2 ms = 20 ms), with the inputs held
//! over each step, minimise
//! sum_k Q |q_k - q^d_k|^2 + W |q_dot_k - q_dot^d_k|^2 + R |tau_k|^2
//! subject to the joint limits at every predicted step (hard) and |tau_k| <= tau_max (hard),
//! with q^d_k the reference extrapolated along its velocity. Condensed: the decision variables
//! are the 2H torques only (q_k is affine in them), so the QP has 2H variables, 4H joint-limit
//! rows and 4H torque rows. The first torque is applied.
//!
//! **Solver.** One [`DefaultSolver`] is built at the first tick and its data updated in
//! place every tick after (same sparsity; Clarabel's presolve is off so that updates are
//! allowed). An interior-point method has no warm start: each tick solves from scratch,
//! reusing the symbolic factorisation. If the solver does not report a solution (the hard
//! limits infeasible, e.g. when latency has already carried a joint past a limit), the tick
//! falls back to the PD towards the reference clipped to the limits and reports
//! [`TickFault::SolverFailed`].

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
use crate::control::pd::{PdSettings, jacobian_pd, limp};
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;
use crate::settings::{Settings, field};

crate::settings! {
    /// Settings of `mpc`.
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct MpcSettings {
        /// Prediction steps H (1-100). Default 10.
        pub horizon: usize = 10 => field().symbol("H").unit("steps").min(1.0).max(100.0).sweep().search(2.0, 40.0),
        /// Length of a prediction step h, s. Default 0.002 (a 20 ms horizon).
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
        /// Ticks of measurement latency to predict over before the horizon starts: the measured
        /// state is carried forward through the model with the torques already sent. Default 1
        /// (the plant's readings are one tick old, [`crate::plant::Plant::measure`]).
        pub latency_ticks: usize = 1 => field().unit("ticks").min(0.0).max(100.0).search(0.0, 4.0),
    }
}

impl KindSettings for MpcSettings {
    fn kind() -> &'static ControllerKind {
        &KIND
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

/// The MPC controller.
pub struct Mpc {
    settings: MpcSettings,
    mapping: Arc<dyn Mapping>,
    qp: Qp,
    /// The disturbance observer.
    observer: Observer,
    /// Scratch: the predicted positions and velocities with zero input, per step.
    free: Vec<(Vector2<f64>, Vector2<f64>)>,
}

/// The upper triangle of a dense n x n symmetric matrix as CSC (every entry structural).
fn dense_upper(n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for j in 0..n {
        for i in 0..=j {
            rowval.push(i);
        }
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    CscMatrix::new(n, n, colptr, rowval, vec![0.0; nnz])
}

/// The constraint matrix's pattern: rows 0..4H the joint limits (step k, joint i, upper then
/// lower: row 4k + 2i + {0, 1}), depending on the torques of steps j <= k (and the other
/// joint's torques through J); rows 4H..8H the torque bounds.
fn constraint_pattern(h: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for col in 0..2 * h {
        let j = col / 2;
        // Torque of step j moves the predicted joints of steps k >= j.
        for k in j..h {
            for r in 0..4 {
                rowval.push(4 * k + r);
            }
        }
        // Its two bounds.
        rowval.push(4 * h + 2 * col);
        rowval.push(4 * h + 2 * col + 1);
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    CscMatrix::new(8 * h, 2 * h, colptr, rowval, vec![0.0; nnz])
}

impl Mpc {
    /// An MPC controller (settings checked by the kind).
    pub fn new(settings: MpcSettings, mapping: Arc<dyn Mapping>) -> Self {
        let h = settings.horizon;
        Self {
            qp: Qp {
                p: dense_upper(2 * h),
                a: constraint_pattern(h),
                q: vec![0.0; 2 * h],
                b: vec![0.0; 8 * h],
                solver: None,
            },
            free: vec![(Vector2::zeros(), Vector2::zeros()); h],
            observer: Observer::new(settings.observer_hz),
            settings,
            mapping,
        }
    }

    fn solver_settings(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .max_iter(self.settings.max_iterations)
            .build()
            .expect("valid settings")
    }

    /// Fills P, q, A, b for the state (q, q_dot), the model's input matrix `jb` (J B) and
    /// disturbance `d`, and the reference.
    fn build(
        &mut self,
        q0: Vector2<f64>,
        v0: Vector2<f64>,
        jb: &Matrix2<f64>,
        d: Vector2<f64>,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) {
        let s = &self.settings;
        let (n, hs) = (s.horizon, s.step_s);
        // Effect of the torque of step j on position and velocity at the end of step k
        // (k >= j): position (k - j + 1/2) h^2 J B, velocity h J B.
        let pos_gain = |k: usize, j: usize| ((k - j) as f64 + 0.5) * hs * hs;
        let vel_gain = hs;
        for k in 0..n {
            let t = (k + 1) as f64 * hs;
            self.free[k] = (q0 + v0 * t + d * (0.5 * t * t), v0 + d * t);
        }
        // P = 2 (sum_k G_k^T Q G_k + H_k^T W H_k + R I), upper triangle, column by column.
        let (wq, wv, wr) = (s.tracking_weight, s.velocity_weight, s.control_weight);
        let jtj = jb.transpose() * jb;
        let mut idx = 0;
        for col in 0..2 * n {
            let (jc, ac) = (col / 2, col % 2);
            for row in 0..=col {
                let (jr, ar) = (row / 2, row % 2);
                let mut v = 0.0;
                for k in jc.max(jr)..n {
                    v += (wq * pos_gain(k, jr) * pos_gain(k, jc) + wv * vel_gain * vel_gain)
                        * jtj[(ar, ac)];
                }
                if row == col {
                    v += wr;
                }
                self.qp.p.nzval[idx] = 2.0 * v;
                idx += 1;
            }
        }
        // q = 2 sum_k G_k^T Q (free_k - ref_k) + H_k^T W (free_v_k - ref_v_k).
        for col in 0..2 * n {
            let (j, a) = (col / 2, col % 2);
            let mut v = 0.0;
            for k in j..n {
                let t = (k + 1) as f64 * hs;
                let (fq, fv) = self.free[k];
                let eq = fq - (r.q + r.q_dot * t);
                let ev = fv - r.q_dot;
                let gq = jb.transpose() * eq * (wq * pos_gain(k, j));
                let gv = jb.transpose() * ev * (wv * vel_gain);
                v += gq[a] + gv[a];
            }
            self.qp.q[col] = 2.0 * v;
        }
        // A and b: the joint limits (infinite without limits: a far bound keeps the sparsity).
        let (lo, hi) = match limits {
            Some(l) => (l.lower(), l.upper()),
            None => (Vector2::repeat(-1e3), Vector2::repeat(1e3)),
        };
        let mut idx = 0;
        for col in 0..2 * n {
            let (j, a) = (col / 2, col % 2);
            for k in j..n {
                let g = pos_gain(k, j);
                for i in 0..2 {
                    let e = g * jb[(i, a)];
                    self.qp.a.nzval[idx] = e;
                    self.qp.a.nzval[idx + 1] = -e;
                    idx += 2;
                }
            }
            self.qp.a.nzval[idx] = 1.0;
            self.qp.a.nzval[idx + 1] = -1.0;
            idx += 2;
        }
        for k in 0..n {
            let (fq, _) = self.free[k];
            for i in 0..2 {
                self.qp.b[4 * k + 2 * i] = hi[i] - fq[i];
                self.qp.b[4 * k + 2 * i + 1] = fq[i] - lo[i];
            }
        }
        for row in 0..4 * n {
            self.qp.b[4 * n + row] = s.torque_limit_nm;
        }
    }

    /// Solves the current problem; the first step's torque, if solved.
    fn solve(&mut self) -> Option<Vector2<f64>> {
        let cones = [NonnegativeConeT(8 * self.settings.horizon)];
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
}

impl Controller for Mpc {
    fn name(&self) -> &str {
        "mpc"
    }

    fn reset(&mut self, _m: &Measurement) {
        self.observer.reset();
    }

    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let s = self.settings.clone();
        let (q, jacobian) = match self.mapping.joint_and_jacobian(m.psi) {
            Ok(x) => x,
            Err(outside) => {
                let fault = Some(TickFault::OutsideWorkspace(outside));
                return (limp(), TickStatus::direct(start, fault));
            }
        };
        let q_dot = jacobian * m.psi_dot;
        let jb = input_matrix(&jacobian, s.inertia_kgm2);
        let d = self.observer.estimate(q_dot);
        // Carry the (one tick old) measurement forward over the latency with the torque
        // already sent (the model's acceleration for it, held).
        let (mut q0, mut v0) = (q, q_dot);
        if let Some(modelled) = self.observer.modelled() {
            for _ in 0..s.latency_ticks {
                let acc = modelled + d;
                q0 += v0 * DT + acc * (0.5 * DT * DT);
                v0 += acc * DT;
            }
        }
        self.build(q0, v0, &jb, d, r, limits);
        let (torque, fault) = match self.solve() {
            Some(tau) => (tau, None),
            None => {
                // The clipped-reference PD, as `pd_clip` computes it.
                let goal = limits.map_or(r.q, |l| {
                    Vector2::from_fn(|i, _| r.q[i].clamp(l.lower()[i], l.upper()[i]))
                });
                let shaped = JointReference {
                    q: goal,
                    q_dot: Vector2::zeros(),
                };
                let tau = jacobian_pd(self.mapping.as_ref(), &PdSettings::default(), m, &shaped)
                    .map_or(Vector2::zeros(), |law| law.torque);
                (tau, Some(TickFault::SolverFailed))
            }
        };
        self.observer.record(q_dot, jb * torque, d);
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
mod tests {
    use super::*;
    use crate::control::test_support::LinearMapping;

    #[test]
    fn the_patterns_have_the_sizes_of_the_condensed_problem() {
        let a = constraint_pattern(3);
        assert_eq!((a.m, a.n), (24, 6));
        // Column of step 0: 3 steps x 4 limit rows + 2 bounds; of step 2: 1 x 4 + 2.
        assert_eq!(a.colptr[1] - a.colptr[0], 14);
        assert_eq!(a.colptr[6] - a.colptr[5], 6);
        let p = dense_upper(4);
        assert_eq!(p.nzval.len(), 10);
    }

    #[test]
    fn the_first_torque_drives_towards_the_target_and_respects_a_near_limit() {
        let mut mpc = Mpc::new(MpcSettings::default(), Arc::new(LinearMapping));
        let m = Measurement {
            psi: Vector2::zeros(),
            psi_dot: Vector2::zeros(),
        };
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
        let (c2, status) = mpc.tick(&m, &r, Some(&l));
        assert!(status.fault.is_none());
        assert!(
            c2.torque[0] < 0.5 * c.torque[0],
            "{} vs {}",
            c2.torque,
            c.torque
        );
    }
}
