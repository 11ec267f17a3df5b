//! The PD baseline behind a control barrier function (CBF) safety filter: the Jacobian-
//! transpose PD's torque (Eq. 9, aimed at the unclipped reference), changed as little as
//! possible so that the joint limits stay invariant.
//!
//! A joint limit has relative degree 2 in the torque, so the filter uses an exponential CBF
//! (Nguyen and Sreenath 2016; Ames et al. 2019 for the general form): for
//! h = q_max - q (and q - q_min) it asks h'' + k1 h' + k0 h >= 0 with k1 = 2p, k0 = p^2, a
//! critically damped approach to the limit at the rate p. The joint acceleration comes from
//! the simplest model of the ankle that the controller can know
//! ([`crate::control::joint_model`]): q'' = J B tau + d, each motor an inertia, J the mapping's
//! Jacobian at the measured psi. Each limit is then one linear constraint on tau:
//!
//! upper i: (J B)_i tau <= k0 (q_max_i - q_i) - k1 q_dot_i - d_i,
//! lower i: -(J B)_i tau <= k0 (q_i - q_min_i) + k1 q_dot_i + d_i,    B = diag(1 / I),
//!
//! d the disturbance observer's estimate of the acceleration the model leaves out (gravity
//! above all: the foot's weight pushes the pitch up with ~0.3 N m, and without d the filter
//! settles where k0 h balances it, 1.45 mrad beyond the limit at p = 40; with d, see the
//! tests in `tests/controllers.rs`).
//!
//! The QP min |tau - tau_pd|^2 subject to these (up to four) constraints has two variables, so
//! it is solved in closed form, not by a solver: its optimum is tau_pd, its projection onto
//! one constraint's line, or the crossing of two; the nearest feasible candidate is the
//! optimum. No candidate feasible (the constraints contradict, e.g. beyond both limits of a
//! narrow range): the candidate of least total violation. The torque limits are the plant's,
//! after the filter. Without limits the filter passes the PD unchanged.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{Matrix2, Vector2};

use crate::control::joint_model::{
    DEFAULT_INERTIA_KGM2, INERTIA_FIELD, OBSERVER_FIELD, Observer, input_matrix,
};
use crate::control::kind::{BuildContext, ControllerKind, KindSettings, parse_config};
use crate::control::pd::{
    DEFAULT_KD, DEFAULT_KP, KD_FIELD, KP_FIELD, PdSettings, jacobian_pd, limp,
};
use crate::control::pd_shaped::MARGIN_FIELD;
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;
use crate::settings::{Settings, field};

crate::settings! {
    /// Settings of `pd_cbf`.
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct CbfPdSettings {
        /// Joint stiffness Kp (pitch, roll), N m/rad. Default: the PD's.
        pub kp: [f64; 2] = DEFAULT_KP => KP_FIELD,
        /// Joint damping Kd (pitch, roll), N m s/rad. Default: the PD's.
        pub kd: [f64; 2] = DEFAULT_KD => KD_FIELD,
        /// The barrier's rate p, 1/s: k1 = 2 p, k0 = p^2. Default 40 (a 25 ms approach, slow
        /// against the loop's 1-2 ms of latency, fast against the 0.1-0.2 s of a step).
        pub rate: f64 = 40.0 => field().symbol("p").unit("1/s").positive().sweep().search_log(5.0, 200.0),
        /// The motors' inertia in the filter's model (left, right), kg m^2. Default 0.035 (the
        /// bundled model's, see the module docs).
        pub inertia_kgm2: [f64; 2] = DEFAULT_INERTIA_KGM2 => INERTIA_FIELD,
        /// How far inside each limit the barrier sits, rad. Default 0.
        pub margin_rad: f64 = 0.0 => MARGIN_FIELD,
        /// Cut-off of the disturbance observer, Hz; 0 turns it off. The observer low-passes the
        /// joint acceleration the model does not explain (measured q'' - J B tau of the last
        /// tick: gravity, the loops, friction) and adds it to the model. Default 20.
        pub observer_hz: f64 = 20.0 => OBSERVER_FIELD,
    }
}

impl KindSettings for CbfPdSettings {
    fn kind() -> &'static ControllerKind {
        &KIND
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(CbfPd {
            observer: Observer::new(self.observer_hz),
            settings: self.clone(),
            mapping: Arc::clone(&ctx.mapping),
        }))
    }
}

/// `kind = "pd_cbf"`: the PD behind an exponential CBF on the joint limits.
pub static KIND: ControllerKind = ControllerKind {
    kind: "pd_cbf",
    label: "PD + CBF",
    colour: [44, 160, 44],
    seeded: false,
    parse: parse_config::<CbfPdSettings>,
    fields: CbfPdSettings::FIELDS,
};

/// The filtered PD.
pub struct CbfPd {
    settings: CbfPdSettings,
    mapping: Arc<dyn Mapping>,
    /// The disturbance observer.
    observer: Observer,
}

/// The exponential CBF on the joint limits (see the module docs): what `pd_cbf` puts behind the
/// PD, and shielded MPPI ([`crate::control::mppi::MppiSettings::shield_rate`]) behind MPPI's
/// torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    /// The rate p, 1/s: k1 = 2 p, k0 = p^2.
    pub rate: f64,
    /// How far inside each limit the barrier sits, rad.
    pub margin_rad: f64,
}

impl Barrier {
    /// The torque nearest `torque` that keeps the limits invariant for joints at (`q`,
    /// `q_dot`) with joint acceleration `jb` tau + `d` (J B and the observer's estimate).
    pub fn filter(
        &self,
        torque: Vector2<f64>,
        jb: &Matrix2<f64>,
        q: Vector2<f64>,
        q_dot: Vector2<f64>,
        d: Vector2<f64>,
        limits: &JointLimits,
    ) -> Vector2<f64> {
        let (k1, k0) = (2.0 * self.rate, self.rate * self.rate);
        let (lo, hi) = (
            limits.lower().add_scalar(self.margin_rad),
            limits.upper().add_scalar(-self.margin_rad),
        );
        let mut g = [Vector2::zeros(); 4];
        let mut c = [0.0; 4];
        for i in 0..2 {
            let row = jb.row(i).transpose();
            g[2 * i] = row;
            c[2 * i] = k0 * (hi[i] - q[i]) - k1 * q_dot[i] - d[i];
            g[2 * i + 1] = -row;
            c[2 * i + 1] = k0 * (q[i] - lo[i]) + k1 * q_dot[i] + d[i];
        }
        filter(torque, &g, &c, 4).0
    }
}

/// The closest point to `tau0` satisfying `g[j] . tau <= c[j]` for the first `n` rows (see the
/// module docs), and whether it satisfies all of them.
pub fn filter(
    tau0: Vector2<f64>,
    g: &[Vector2<f64>; 4],
    c: &[f64; 4],
    n: usize,
) -> (Vector2<f64>, bool) {
    let violation =
        |t: &Vector2<f64>| -> f64 { (0..n).map(|j| (g[j].dot(t) - c[j]).max(0.0)).sum() };
    // Relative tolerance of the feasibility test (rounding of the projections).
    let feasible = |t: &Vector2<f64>| {
        (0..n).all(|j| g[j].dot(t) - c[j] <= 1e-9 * (1.0 + c[j].abs() + g[j].norm() * t.norm()))
    };
    let mut best: Option<(f64, Vector2<f64>)> = None;
    let mut least: (f64, Vector2<f64>) = (violation(&tau0), tau0);
    let mut consider = |t: Vector2<f64>| {
        if feasible(&t) {
            let d = (t - tau0).norm_squared();
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, t));
            }
        } else {
            let v = violation(&t);
            if v < least.0 {
                least = (v, t);
            }
        }
    };
    consider(tau0);
    for j in 0..n {
        let gg = g[j].norm_squared();
        if gg > 0.0 {
            let excess = g[j].dot(&tau0) - c[j];
            consider(tau0 - (excess / gg) * g[j]);
        }
    }
    for j in 0..n {
        for k in j + 1..n {
            let m = Matrix2::from_rows(&[g[j].transpose(), g[k].transpose()]);
            if let Some(inv) = m.try_inverse() {
                consider(inv * Vector2::new(c[j], c[k]));
            }
        }
    }
    match best {
        Some((_, t)) => (t, true),
        None => (least.1, false),
    }
}

impl Controller for CbfPd {
    fn name(&self) -> &str {
        "pd_cbf"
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
        let s = &self.settings;
        let gains = PdSettings { kp: s.kp, kd: s.kd };
        let (command, fault) = match jacobian_pd(self.mapping.as_ref(), &gains, m, r) {
            Ok(law) => {
                let jb = input_matrix(&law.jacobian, s.inertia_kgm2);
                let d = self.observer.estimate(law.q_dot);
                let torque = match limits {
                    None => law.torque,
                    Some(l) => {
                        let barrier = Barrier {
                            rate: s.rate,
                            margin_rad: s.margin_rad,
                        };
                        barrier.filter(law.torque, &jb, law.q, law.q_dot, d, l)
                    }
                };
                self.observer.record(law.q_dot, jb * torque, d);
                (law.command(torque), None)
            }
            Err(outside) => (limp(), Some(TickFault::OutsideWorkspace(outside))),
        };
        (command, TickStatus::direct(start, fault))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_is_the_projection_onto_the_feasible_polygon() {
        let g = [
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, 1.0),
            Vector2::new(-1.0, 0.0),
            Vector2::new(0.0, -1.0),
        ];
        let c = [1.0, 1.0, 1.0, 1.0];
        // Inside: unchanged.
        assert_eq!(
            filter(Vector2::new(0.5, -0.2), &g, &c, 4),
            (Vector2::new(0.5, -0.2), true)
        );
        // Beyond one edge: onto it.
        assert_eq!(
            filter(Vector2::new(3.0, 0.5), &g, &c, 4),
            (Vector2::new(1.0, 0.5), true)
        );
        // Beyond a corner: the corner.
        let (t, ok) = filter(Vector2::new(3.0, 2.0), &g, &c, 4);
        assert!(ok && (t - Vector2::new(1.0, 1.0)).norm() < 1e-12, "{t}");
        // A slanted constraint: the orthogonal projection.
        let g2 = [
            Vector2::new(1.0, 1.0),
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::zeros(),
        ];
        let (t, ok) = filter(Vector2::new(2.0, 0.0), &g2, &[1.0, 0.0, 0.0, 0.0], 1);
        assert!(ok && (t - Vector2::new(1.5, -0.5)).norm() < 1e-12, "{t}");
        // Contradicting constraints (x <= -1 and x >= 1): none feasible, least violation.
        let g3 = [
            Vector2::new(1.0, 0.0),
            Vector2::new(-1.0, 0.0),
            Vector2::zeros(),
            Vector2::zeros(),
        ];
        let (_, ok) = filter(Vector2::new(0.0, 0.0), &g3, &[-1.0, -1.0, 0.0, 0.0], 2);
        assert!(!ok);
    }
}
