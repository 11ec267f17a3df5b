//! The PD baseline with the fixes an engineer tries first against joint limits: the same
//! Jacobian-transpose PD (Eq. 9, [`crate::control::pd`]) towards a shaped reference.
//!
//! - `pd_clip`: the reference clipped to the joint limits (less a margin): the PD never aims
//!   beyond a limit, but its own overshoot still carries it through.
//! - `pd_ramp`: the clipped reference, then a rate limiter with a speed and an acceleration
//!   bound (a trapezoid from a step): the PD follows a reference it can track, so it
//!   overshoots less, at the cost of a slower arrival.
//!
//! Without limits (`limits` absent in the scenario) `pd_clip` is the plain PD and `pd_ramp`
//! a rate-limited PD. Neither draws random numbers; both run in well under a microsecond.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Vector2;

use crate::control::kind::{BuildContext, ControllerKind, KindSettings, parse_config};
use crate::control::pd::{
    DEFAULT_KD, DEFAULT_KP, KD_FIELD, KP_FIELD, PdSettings, jacobian_pd, limp,
};
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;
use crate::settings::{Field, Settings, field};

use crate::control::joint_model::DT;

/// The descriptor of `margin_rad`, how far inside each limit a shaped reference or a barrier
/// sits (shared by the clipped, ramped and CBF-filtered PDs).
pub const MARGIN_FIELD: Field = field()
    .symbol("margin")
    .unit("rad")
    .non_negative()
    .sweep()
    .search(0.0, 0.02);

crate::settings! {
    /// Settings of `pd_clip`.
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct ClipPdSettings {
        /// Joint stiffness Kp (pitch, roll), N m/rad. Default: the PD's.
        pub kp: [f64; 2] = DEFAULT_KP => KP_FIELD,
        /// Joint damping Kd (pitch, roll), N m s/rad. Default: the PD's.
        pub kd: [f64; 2] = DEFAULT_KD => KD_FIELD,
        /// How far inside each limit the reference is clipped, rad. Default 0.
        pub margin_rad: f64 = 0.0 => MARGIN_FIELD,
    }
}

crate::settings! {
    /// Settings of `pd_ramp`.
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct RampPdSettings {
        /// Joint stiffness Kp (pitch, roll), N m/rad. Default: the PD's.
        pub kp: [f64; 2] = DEFAULT_KP => KP_FIELD,
        /// Joint damping Kd (pitch, roll), N m s/rad. Default: the PD's.
        pub kd: [f64; 2] = DEFAULT_KD => KD_FIELD,
        /// How far inside each limit the reference is clipped, rad. Default 0.
        pub margin_rad: f64 = 0.0 => MARGIN_FIELD,
        /// Speed bound of the shaped reference, rad/s. Default 4 (a 0.2 rad step in ~0.09 s,
        /// about the paper's MPPI settling time).
        pub max_speed_rad_s: f64 = 4.0 => field().symbol("v_max").unit("rad/s").positive().sweep().search_log(0.5, 20.0),
        /// Acceleration bound of the shaped reference, rad/s^2. Default 100.
        pub max_accel_rad_s2: f64 = 100.0 => field().symbol("a_max").unit("rad/s^2").positive().sweep().search_log(10.0, 1000.0),
    }
}

impl KindSettings for ClipPdSettings {
    fn kind() -> &'static ControllerKind {
        &CLIP_KIND
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(ShapedPd::new(
            "pd_clip",
            PdSettings {
                kp: self.kp,
                kd: self.kd,
            },
            self.margin_rad,
            None,
            Arc::clone(&ctx.mapping),
        )))
    }
}

impl KindSettings for RampPdSettings {
    fn kind() -> &'static ControllerKind {
        &RAMP_KIND
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(ShapedPd::new(
            "pd_ramp",
            PdSettings {
                kp: self.kp,
                kd: self.kd,
            },
            self.margin_rad,
            Some((self.max_speed_rad_s, self.max_accel_rad_s2)),
            Arc::clone(&ctx.mapping),
        )))
    }
}

/// `kind = "pd_clip"`: the PD towards the reference clipped to the limits.
pub static CLIP_KIND: ControllerKind = ControllerKind {
    kind: "pd_clip",
    label: "PD, clipped ref.",
    colour: [23, 190, 207],
    seeded: false,
    parse: parse_config::<ClipPdSettings>,
    fields: ClipPdSettings::FIELDS,
};

/// `kind = "pd_ramp"`: the PD towards the clipped reference through a rate limiter.
pub static RAMP_KIND: ControllerKind = ControllerKind {
    kind: "pd_ramp",
    label: "PD, ramped ref.",
    colour: [148, 103, 189],
    seeded: false,
    parse: parse_config::<RampPdSettings>,
    fields: RampPdSettings::FIELDS,
};

/// A PD towards a shaped reference.
pub struct ShapedPd {
    name: &'static str,
    gains: PdSettings,
    margin: f64,
    /// (speed, acceleration) bounds of the rate limiter; None: clip only.
    ramp: Option<(f64, f64)>,
    mapping: Arc<dyn Mapping>,
    /// The rate limiter's position and velocity (None before the first tick).
    shaped: Option<(Vector2<f64>, Vector2<f64>)>,
}

impl ShapedPd {
    /// A shaped-reference PD (the settings checked by the kind).
    pub fn new(
        name: &'static str,
        gains: PdSettings,
        margin: f64,
        ramp: Option<(f64, f64)>,
        mapping: Arc<dyn Mapping>,
    ) -> Self {
        Self {
            name,
            gains,
            margin,
            ramp,
            mapping,
            shaped: None,
        }
    }

    /// The reference clipped to the limits less the margin (the middle of a range narrower
    /// than twice the margin).
    fn clip(&self, q: Vector2<f64>, limits: Option<&JointLimits>) -> Vector2<f64> {
        let Some(l) = limits else { return q };
        let (lo, hi) = (
            l.lower().add_scalar(self.margin),
            l.upper().add_scalar(-self.margin),
        );
        Vector2::from_fn(|i, _| {
            if lo[i] > hi[i] {
                0.5 * (lo[i] + hi[i])
            } else {
                q[i].clamp(lo[i], hi[i])
            }
        })
    }
}

/// One step of a second-order rate limiter towards `goal`: the velocity moves by at most
/// `a dt` towards the fastest one that can still stop at the goal in whole ticks (v^2 / 2a +
/// v dt / 2 = |e|), capped at `v`: the trapezoid of a step. It never passes the goal: a step
/// that would lands on it at rest.
fn rate_limit(pos: f64, vel: f64, goal: f64, v: f64, a: f64) -> (f64, f64) {
    let e = goal - pos;
    let stop = a * (-0.5 * DT + (0.25 * DT * DT + 2.0 * e.abs() / a).sqrt());
    let want = e.signum() * v.min(stop);
    let vel = vel + (want - vel).clamp(-a * DT, a * DT);
    let next = pos + vel * DT;
    if e != 0.0 && (goal - next).signum() != e.signum() {
        return (goal, 0.0);
    }
    (next, vel)
}

impl Controller for ShapedPd {
    fn name(&self) -> &str {
        self.name
    }

    fn reset(&mut self, m: &Measurement) {
        // The shaped reference starts where the joints are, at rest.
        self.shaped = self
            .mapping
            .joint(m.psi)
            .ok()
            .map(|q| (q, Vector2::zeros()));
    }

    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let goal = self.clip(r.q, limits);
        let clipped: Vector2<bool> = Vector2::from_fn(|i, _| goal[i] != r.q[i]);
        let shaped = match (self.ramp, self.shaped) {
            (Some((v, a)), Some((pos, vel))) => {
                let mut next = (pos, vel);
                for i in 0..2 {
                    (next.0[i], next.1[i]) = rate_limit(pos[i], vel[i], goal[i], v, a);
                }
                self.shaped = Some(next);
                JointReference {
                    q: next.0,
                    q_dot: next.1,
                }
            }
            _ => JointReference {
                q: goal,
                // A clipped joint's reference stands still at the limit.
                q_dot: Vector2::from_fn(|i, _| if clipped[i] { 0.0 } else { r.q_dot[i] }),
            },
        };
        let (command, fault) = match jacobian_pd(self.mapping.as_ref(), &self.gains, m, &shaped) {
            Ok(law) => (law.command(law.torque), None),
            Err(outside) => (limp(), Some(TickFault::OutsideWorkspace(outside))),
        };
        (command, TickStatus::direct(start, fault))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_limiter_draws_a_trapezoid_and_lands_on_the_goal() {
        let (v, a) = (4.0, 100.0);
        let (mut p, mut vel) = (0.0, 0.0);
        let mut peak: f64 = 0.0;
        let mut ticks = 0;
        while (p - 0.2f64).abs() > 1e-9 || vel != 0.0 {
            (p, vel) = rate_limit(p, vel, 0.2, v, a);
            peak = peak.max(vel);
            ticks += 1;
            assert!(p <= 0.2 + 1e-12, "never past the goal: {p}");
            assert!(ticks < 1000, "lands");
        }
        // 0.2 rad at 4 rad/s with 100 rad/s^2 ramps: 40 ms up, 10 ms at speed, 40 ms down.
        assert!((peak - 4.0).abs() < 1e-9, "{peak}");
        assert!((85..=100).contains(&ticks), "{ticks}");
    }

    #[test]
    fn clipping_keeps_the_reference_inside_the_limits_less_the_margin() {
        let pd = ShapedPd::new(
            "pd_clip",
            PdSettings::default(),
            0.01,
            None,
            Arc::new(crate::control::test_support::LinearMapping),
        );
        let l = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.15, 0.15)).unwrap();
        let c = pd.clip(Vector2::new(0.2, -0.5), Some(&l));
        // 1e-15: one subtraction of the margin.
        assert!((c - Vector2::new(0.14, -0.29)).abs().max() < 1e-15, "{c}");
        assert_eq!(
            pd.clip(Vector2::new(0.2, -0.5), None),
            Vector2::new(0.2, -0.5)
        );
    }
}
