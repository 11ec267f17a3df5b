//! The Jacobian-transpose PD baseline of the paper's Sec. IV-B, Eq. (9):
//!
//! tau = J^T (Kp (q^d - q) + Kd (q_dot^d - q_dot)),
//!
//! with q = f(psi) and J = dq/dpsi from the mapping at the measured actuator angles,
//! q_dot = J psi_dot, and Kp, Kd diagonal (pitch, roll). The PD is a joint-space spring-damper
//! mapped to actuator torques by virtual work (tau^T psi_dot = f^T q_dot), and, as in the paper,
//! it knows nothing of joint limits.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Vector2;

use crate::control::kind::{BuildContext, ControllerKind, KindSettings, parse_config};
use crate::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickFault, TickStatus,
};
use crate::mapping::Mapping;
use crate::settings::{Field, SettingError, Settings, Shape, check_fields, field};

/// The PD's default joint stiffness Kp (pitch, roll), N m/rad: the tuning rule's choice (see
/// [`PdSettings`]); every kind built on the PD's law starts from it.
pub const DEFAULT_KP: [f64; 2] = [1500.0, 1500.0];
/// The PD's default joint damping Kd (pitch, roll), N m s/rad.
pub const DEFAULT_KD: [f64; 2] = [16.0, 12.0];
/// The descriptor of the joint stiffness `kp` that every kind built on the PD's law shares.
pub const KP_FIELD: Field = field()
    .symbol("Kp")
    .unit("N m/rad")
    .non_negative()
    .sweep()
    .search_log(50.0, 6000.0);
/// The descriptor of the joint damping `kd`, likewise.
pub const KD_FIELD: Field = field()
    .symbol("Kd")
    .unit("N m s/rad")
    .non_negative()
    .sweep()
    .search_log(1.0, 48.0);

crate::settings! {
    /// Gains of the Jacobian-transpose PD, per joint (pitch, roll).
    ///
    /// The paper tuned its gains "empirically to minimize tracking errors". The defaults are the
    /// result of the documented grid search of [`crate::study::tuning`] (`ankle-mppi tune-pd`): the least
    /// integrated absolute error on the 0.2 rad step among gains that do not saturate the motors
    /// for more than 5% of the run, with the network's Jacobian as the paper's PD used (IAE
    /// 6.6e-3 rad s; `ankle-mppi reproduce` reruns the search and reports whether it still picks
    /// these).
    #[derive(Debug, Clone, PartialEq, serde::Serialize)]
    pub struct PdSettings {
        /// Joint stiffness Kp (pitch, roll) in N m/rad. Default (1500, 1500).
        pub kp: [f64; 2] = DEFAULT_KP => KP_FIELD,
        /// Joint damping Kd (pitch, roll) in N m s/rad. Default (16, 12).
        pub kd: [f64; 2] = DEFAULT_KD => KD_FIELD,
    }
}

impl PdSettings {
    /// Check every gain.
    ///
    /// # Errors
    /// [`SettingError::Invalid`] naming `kp` or `kd` if an entry is negative or not finite.
    pub fn validate(&self) -> Result<(), SettingError> {
        check_fields(self)
    }
}

impl KindSettings for PdSettings {
    fn kind() -> &'static ControllerKind {
        &KIND
    }
    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Ok(Box::new(PdController::new(
            self.clone(),
            Arc::clone(&ctx.mapping),
        )?))
    }
}

/// The PD baseline in the [controller registry](crate::control::registry): `kind = "pd"`, the
/// table's keys are the fields of [`PdSettings`]. It has no random draw and no deadline.
pub static KIND: ControllerKind = ControllerKind {
    kind: "pd",
    label: "PD",
    colour: [255, 127, 14],
    seeded: false,
    parse: parse_config::<PdSettings>,
    fields: PdSettings::FIELDS,
};

/// Whether a kind is built on the PD's law, with its joint gains (`kp`, `kd` pairs) among its
/// settings: the PD and the clipped, ramped and CBF-filtered PDs. Gains searched for the PD
/// apply to all of them.
pub fn has_pd_gains(kind: &ControllerKind) -> bool {
    [("kp", KP_FIELD), ("kd", KD_FIELD)]
        .iter()
        .all(|(name, shared)| {
            kind.field(name)
                .is_some_and(|f| f.shape == Shape::Pair && f.symbol == shared.symbol)
        })
}

/// The Jacobian-transpose PD controller, Eq. (9). Stateless between ticks.
pub struct PdController {
    settings: PdSettings,
    mapping: Arc<dyn Mapping>,
}

impl PdController {
    /// A PD controller with the given gains, reaching the joint space through `mapping`.
    ///
    /// # Errors
    /// [`SettingError::Invalid`] from [`PdSettings::validate`].
    pub fn new(settings: PdSettings, mapping: Arc<dyn Mapping>) -> Result<Self, SettingError> {
        settings.validate()?;
        Ok(Self { settings, mapping })
    }

    /// The settings in use.
    pub fn settings(&self) -> &PdSettings {
        &self.settings
    }
}

impl Controller for PdController {
    fn name(&self) -> &str {
        "pd"
    }

    /// Nothing to reset: the PD keeps no state.
    fn reset(&mut self, _m: &Measurement) {}

    /// Eq. (9) at the measured state. `limits` are ignored, as in the paper. The command has
    /// no actuator-space reference, so `psi_desired` and `psi_dot_desired` are NaN.
    ///
    /// If the mapping reports the measured psi outside its workspace there is neither q nor J:
    /// the tick outputs zero torque (the motors go limp rather than push on a guess) with
    /// NaN estimates and [`TickFault::OutsideWorkspace`] in the status.
    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        _limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let (command, fault) = match jacobian_pd(self.mapping.as_ref(), &self.settings, m, r) {
            Ok(law) => (law.command(law.torque), None),
            Err(outside) => (limp(), Some(TickFault::OutsideWorkspace(outside))),
        };
        (command, TickStatus::direct(start, fault))
    }
}

/// Eq. (9) evaluated at one measurement: the torque and what the mapping gave on the way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdLaw {
    /// tau = J^T (Kp (q^d - q) + Kd (q_dot^d - q_dot)), N m.
    pub torque: Vector2<f64>,
    /// The joint estimate q = f(psi), rad.
    pub q: Vector2<f64>,
    /// q_dot = J psi_dot, rad/s.
    pub q_dot: Vector2<f64>,
    /// J = dq/dpsi at the measurement.
    pub jacobian: nalgebra::Matrix2<f64>,
}

impl PdLaw {
    /// The command of a PD-family controller that applies `torque` (no actuator-space
    /// reference: `psi_desired` NaN).
    pub fn command(&self, torque: Vector2<f64>) -> Command {
        let nan = Vector2::repeat(f64::NAN);
        Command {
            torque,
            psi_desired: nan,
            psi_dot_desired: nan,
            q_estimate: self.q,
            q_dot_estimate: self.q_dot,
        }
    }
}

/// Eq. (9): the Jacobian-transpose PD at the measured state towards the reference `r`, the
/// law every PD-family controller shares (the reference-shaping ones change `r`, the CBF
/// filter changes the torque after).
///
/// # Errors
/// The mapping's [`crate::mapping::OutsideWorkspace`] when psi has no joint estimate.
#[inline]
pub fn jacobian_pd(
    mapping: &dyn Mapping,
    gains: &PdSettings,
    m: &Measurement,
    r: &JointReference,
) -> Result<PdLaw, crate::mapping::OutsideWorkspace> {
    let (q, jacobian) = mapping.joint_and_jacobian(m.psi)?;
    let q_dot = jacobian * m.psi_dot;
    let kp = Vector2::from(gains.kp);
    let kd = Vector2::from(gains.kd);
    let joint_effort = kp.component_mul(&(r.q - q)) + kd.component_mul(&(r.q_dot - q_dot));
    Ok(PdLaw {
        torque: jacobian.transpose() * joint_effort,
        q,
        q_dot,
        jacobian,
    })
}

/// The command when the mapping has no estimate: zero torque (the motors go limp rather than
/// push on a guess) and NaN estimates.
pub fn limp() -> Command {
    let nan = Vector2::repeat(f64::NAN);
    Command {
        torque: Vector2::zeros(),
        psi_desired: nan,
        psi_dot_desired: nan,
        q_estimate: nan,
        q_dot_estimate: nan,
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Matrix2;

    use super::*;
    use crate::control::test_support::{A, LinearMapping, NonlinearMapping};

    /// Gains fixed here (not the tuned defaults), so the expected torques below are simple.
    fn test_gains() -> PdSettings {
        PdSettings {
            kp: [60.0, 60.0],
            kd: [2.0, 2.0],
        }
    }

    fn pd() -> PdController {
        PdController::new(test_gains(), Arc::new(LinearMapping)).unwrap()
    }

    fn tick(
        pd: &mut PdController,
        psi: Vector2<f64>,
        psi_dot: Vector2<f64>,
        q_d: Vector2<f64>,
    ) -> Command {
        let m = Measurement { psi, psi_dot };
        let r = JointReference {
            q: q_d,
            q_dot: Vector2::zeros(),
        };
        pd.tick(&m, &r, None).0
    }

    #[test]
    fn zero_error_gives_zero_torque() {
        let mut pd = pd();
        let psi = Vector2::new(0.1, -0.05);
        let c = tick(&mut pd, psi, Vector2::zeros(), A * psi);
        assert_eq!(c.torque, Vector2::zeros());
    }

    #[test]
    fn torque_drives_the_joint_toward_the_target() {
        // Quasi-statically the actuators move along tau, so the joints move along J tau; it
        // must point into the joint error: e^T J tau = e^T J J^T Kp e > 0.
        let mut pd = pd();
        for angle in (0..12).map(|k| k as f64 * std::f64::consts::PI / 6.0) {
            let error = 0.1 * Vector2::new(angle.cos(), angle.sin());
            let c = tick(&mut pd, Vector2::zeros(), Vector2::zeros(), error);
            assert!(
                error.dot(&(A * c.torque)) > 0.0,
                "error {error}: torque {}",
                c.torque
            );
        }
        // A pure pitch error moves both actuators the same way (pitch = their mean).
        let c = tick(
            &mut pd,
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::new(0.1, 0.0),
        );
        assert!(c.torque[0] > 0.0 && c.torque[1] > 0.0);
        // 1e-12: the same products in another order.
        assert!((c.torque[0] - c.torque[1]).abs() < 1e-12);
    }

    #[test]
    fn uses_the_jacobian_transpose() {
        // Virtual work: tau^T psi_dot = f^T (J psi_dot) for the joint effort f. With J^T in
        // place of J this fails, since A is not symmetric.
        let mut pd = pd();
        let error = Vector2::new(0.1, 0.05);
        let c = tick(&mut pd, Vector2::zeros(), Vector2::zeros(), error);
        let f = Vector2::new(60.0 * error[0], 60.0 * error[1]);
        for psi_dot in [Vector2::new(1.0, 0.0), Vector2::new(0.3, -2.0)] {
            // 1e-12: products of O(10) numbers.
            assert!((c.torque.dot(&psi_dot) - f.dot(&(A * psi_dot))).abs() < 1e-12);
        }
        let with_j = A * f;
        assert!(
            (c.torque - with_j).abs().max() > 1.0,
            "J and J^T differ here"
        );
    }

    #[test]
    fn damping_acts_on_the_mapped_joint_velocity() {
        let mut pd = pd();
        let psi = Vector2::new(0.2, 0.1);
        let psi_dot = Vector2::new(1.0, -0.5);
        let c = tick(&mut pd, psi, psi_dot, A * psi);
        let q_dot = A * psi_dot;
        assert_eq!(c.q_dot_estimate, q_dot);
        let expected = A.transpose() * (-2.0 * q_dot);
        // 1e-12: products of O(1) numbers.
        assert!((c.torque - expected).abs().max() < 1e-12);
    }

    #[test]
    fn outside_the_workspace_the_torque_is_zero_and_reported() {
        let mut pd = PdController::new(PdSettings::default(), Arc::new(NonlinearMapping)).unwrap();
        let m = Measurement {
            psi: Vector2::new(3.0, 0.0),
            psi_dot: Vector2::zeros(),
        };
        let r = JointReference {
            q: Vector2::new(0.1, 0.0),
            q_dot: Vector2::zeros(),
        };
        let (c, status) = pd.tick(&m, &r, None);
        assert_eq!(c.torque, Vector2::zeros());
        assert!(matches!(status.fault, Some(TickFault::OutsideWorkspace(_))));
        assert!(!status.timed_out);
        assert!(c.q_estimate[0].is_nan());
    }

    #[test]
    fn nonlinear_jacobian_is_taken_at_the_measured_state() {
        let mapping = NonlinearMapping;
        let mut pd = PdController::new(test_gains(), Arc::new(NonlinearMapping)).unwrap();
        let psi = Vector2::new(0.4, -0.3);
        let (q, jacobian): (Vector2<f64>, Matrix2<f64>) = mapping.joint_and_jacobian(psi).unwrap();
        let q_d = q + Vector2::new(0.05, -0.02);
        let c = tick(&mut pd, psi, Vector2::zeros(), q_d);
        let expected = jacobian.transpose() * (60.0 * (q_d - q));
        // 1e-12: products of O(1) numbers.
        assert!((c.torque - expected).abs().max() < 1e-12);
    }

    #[test]
    fn validation_names_the_field() {
        let bad = PdSettings {
            kd: [1.0, f64::NAN],
            ..PdSettings::default()
        };
        let err = bad.validate().unwrap_err();
        assert!(
            matches!(&err, SettingError::Invalid { path, .. } if path == "kd"),
            "{err}"
        );
        assert!(err.to_string().contains("kd"));
        let bad = PdSettings {
            kp: [-1.0, 1.0],
            ..PdSettings::default()
        };
        assert!(PdController::new(bad, Arc::new(LinearMapping)).is_err());
        let t = |text: &str| text.parse::<toml::Table>().unwrap();
        let s: PdSettings = crate::settings::from_table(&t("kp = [80.0, 40.0]")).unwrap();
        assert_eq!((s.kp, s.kd), ([80.0, 40.0], PdSettings::default().kd));
        assert!(crate::settings::from_table::<PdSettings>(&t("ki = [1.0, 1.0]")).is_err());
    }
}
