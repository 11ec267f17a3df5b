//! `ankle-mppi inspect`: the model's facts for a person, and as JSON for scripts.

use nalgebra::{Matrix2, Vector2};
use serde::Serialize;

use crate::mapping::Mapping;
use crate::mapping::exact::ExactMapping;
use crate::plant::kinematics::KinematicsError;
use crate::plant::{Plant, PlantError};

/// Errors of the inspection.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    /// The plant could not be loaded or stepped.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The geometry could not be read.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
}

/// The Jacobian dq/dpsi at one workspace point.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianSample {
    /// Where: "centre" or a corner of the joint range.
    pub at: String,
    /// Joint angles (pitch, roll), rad.
    pub q_rad: [f64; 2],
    /// Actuator angles (left, right), rad.
    pub psi_rad: [f64; 2],
    /// dq/dpsi, rows (pitch, roll), columns (left, right).
    pub dq_dpsi: [[f64; 2]; 2],
    /// Its 2-norm condition number.
    pub condition: f64,
}

/// One leg's dimensions, from the compiled model.
#[derive(Debug, Clone, Serialize)]
pub struct LegFacts {
    /// "left" or "right".
    pub leg: String,
    /// Crank pivot (shank frame), m.
    pub crank_pivot_m: [f64; 3],
    /// Crank radius, m.
    pub crank_radius_m: f64,
    /// Rod length, m.
    pub rod_length_m: f64,
    /// Foot ball point at q = 0, m.
    pub foot_ball_m: [f64; 3],
}

/// Everything `inspect` reports.
#[derive(Debug, Clone, Serialize)]
pub struct ModelFacts {
    /// The model file.
    pub model: String,
    /// Simulation timestep, s.
    pub timestep_s: f64,
    /// Pitch joint range (lower, upper), rad.
    pub pitch_range_rad: [f64; 2],
    /// Roll joint range (lower, upper), rad.
    pub roll_range_rad: [f64; 2],
    /// Actuator angle ranges over the joint range, rows (left, right), rad.
    pub actuator_range_rad: [[f64; 2]; 2],
    /// Motor torque limits, rows (left, right), N m.
    pub torque_limit_nm: [[f64; 2]; 2],
    /// Body masses by name, kg.
    pub masses_kg: Vec<(String, f64)>,
    /// The legs' dimensions.
    pub legs: Vec<LegFacts>,
    /// Loop-closure error after 1 s at rest, m.
    pub loop_closure_error_m: f64,
    /// Largest loop-closure error during 1 s of motion (both motors swept sinusoidally
    /// through most of the workspace by a stiff servo), m.
    pub loop_closure_error_moving_m: f64,
    /// dq/dpsi at the centre and the four corners of the joint range.
    pub jacobians: Vec<JacobianSample>,
    /// Smallest condition number of dq/dpsi over a grid of the joint range.
    pub jacobian_condition_min: f64,
    /// Largest condition number of dq/dpsi over that grid.
    pub jacobian_condition_max: f64,
}

fn condition(j: &Matrix2<f64>) -> f64 {
    let sv = j.singular_values();
    sv.max() / sv.min()
}

fn arr(m: &Matrix2<f64>) -> [[f64; 2]; 2] {
    [[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]]
}

/// Loads the model and measures its facts (about 2 s of simulation).
///
/// # Errors
/// [`InspectError`] if the model cannot be loaded or its geometry read.
pub fn inspect(mut plant: Plant) -> Result<ModelFacts, InspectError> {
    let geometry = plant.geometry()?;
    let exact = ExactMapping::new(geometry.clone());

    plant.reset();
    for _ in 0..1000 {
        plant.step()?;
    }
    let at_rest = plant.loop_closure_error();

    // One second of motion: a stiff servo drives both motors along Lissajous-like sines that
    // span most of the workspace (pitch and roll at once).
    plant.reset();
    let act = geometry.actuator_range();
    let mut moving = 0.0_f64;
    let dt = plant.timestep();
    for k in 0..1000 {
        let t = k as f64 * dt;
        let q_ref = geometry.joint_at_fraction(
            0.5 + 0.35 * (std::f64::consts::TAU * 1.0 * t).sin(),
            0.5 + 0.35 * (std::f64::consts::TAU * 2.0 * t).sin(),
        );
        let psi_ref = geometry.inverse(q_ref)?;
        let m = plant.measure();
        plant.set_torque(400.0 * (psi_ref - m.psi) - 8.0 * m.psi_dot);
        plant.step()?;
        moving = moving.max(plant.loop_closure_error());
    }

    let mut jacobians = Vec::new();
    for (at, fp, fr) in [
        ("centre (q = 0)", f64::NAN, f64::NAN),
        ("pitch min, roll min", 0.0, 0.0),
        ("pitch min, roll max", 0.0, 1.0),
        ("pitch max, roll min", 1.0, 0.0),
        ("pitch max, roll max", 1.0, 1.0),
    ] {
        let q = if fp.is_nan() {
            Vector2::zeros()
        } else {
            geometry.joint_at_fraction(fp, fr)
        };
        let psi = geometry.inverse(q)?;
        let (_, j) = exact
            .joint_and_jacobian(psi)
            .map_err(KinematicsError::from)?;
        jacobians.push(JacobianSample {
            at: at.to_string(),
            q_rad: [q[0], q[1]],
            psi_rad: [psi[0], psi[1]],
            dq_dpsi: arr(&j),
            condition: condition(&j),
        });
    }
    let (mut cmin, mut cmax) = (f64::INFINITY, 0.0_f64);
    let n = 30;
    for a in 0..=n {
        for b in 0..=n {
            let q = geometry.joint_at_fraction(a as f64 / n as f64, b as f64 / n as f64);
            let psi = geometry.inverse(q)?;
            let (_, j) = exact
                .joint_and_jacobian(psi)
                .map_err(KinematicsError::from)?;
            let c = condition(&j);
            cmin = cmin.min(c);
            cmax = cmax.max(c);
        }
    }

    let model = plant.model();
    let masses_kg = (0..model.ffi().nbody as usize)
        .filter_map(|b| {
            let name = model.id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, b)?;
            (model.body_mass()[b] > 0.0).then(|| (name.to_string(), model.body_mass()[b]))
        })
        .collect();
    let legs = geometry
        .legs
        .iter()
        .zip(["left", "right"])
        .map(|(l, name)| LegFacts {
            leg: name.to_string(),
            crank_pivot_m: l.pivot.into(),
            crank_radius_m: l.crank_radius,
            rod_length_m: l.rod_length,
            foot_ball_m: l.foot_ball.into(),
        })
        .collect();
    Ok(ModelFacts {
        model: plant.path().display().to_string(),
        timestep_s: plant.timestep(),
        pitch_range_rad: geometry.joint_range[0],
        roll_range_rad: geometry.joint_range[1],
        actuator_range_rad: act,
        torque_limit_nm: plant.torque_limit(),
        masses_kg,
        legs,
        loop_closure_error_m: at_rest,
        loop_closure_error_moving_m: moving,
        jacobians,
        jacobian_condition_min: cmin,
        jacobian_condition_max: cmax,
    })
}

impl std::fmt::Display for ModelFacts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "model          {}", self.model)?;
        writeln!(
            f,
            "timestep       {} s ({:.0} Hz)",
            self.timestep_s,
            1.0 / self.timestep_s
        )?;
        writeln!(
            f,
            "joint ranges   pitch [{:+.3}, {:+.3}] rad, roll [{:+.3}, {:+.3}] rad",
            self.pitch_range_rad[0],
            self.pitch_range_rad[1],
            self.roll_range_rad[0],
            self.roll_range_rad[1]
        )?;
        let a = self.actuator_range_rad;
        writeln!(
            f,
            "actuator range left [{:+.3}, {:+.3}] rad, right [{:+.3}, {:+.3}] rad (over the joint range)",
            a[0][0], a[0][1], a[1][0], a[1][1]
        )?;
        let t = self.torque_limit_nm;
        writeln!(
            f,
            "torque limits  left [{:+.1}, {:+.1}] N m, right [{:+.1}, {:+.1}] N m",
            t[0][0], t[0][1], t[1][0], t[1][1]
        )?;
        let masses: Vec<String> = self
            .masses_kg
            .iter()
            .map(|(name, m)| format!("{name} {m:.3} kg"))
            .collect();
        writeln!(f, "masses         {}", masses.join(", "))?;
        for l in &self.legs {
            writeln!(
                f,
                "{:<5} leg      crank pivot ({:+.3}, {:+.3}, {:+.3}) m, crank {:.1} mm, rod {:.1} mm, foot ball ({:+.3}, {:+.3}, {:+.3}) m",
                l.leg,
                l.crank_pivot_m[0],
                l.crank_pivot_m[1],
                l.crank_pivot_m[2],
                l.crank_radius_m * 1e3,
                l.rod_length_m * 1e3,
                l.foot_ball_m[0],
                l.foot_ball_m[1],
                l.foot_ball_m[2]
            )?;
        }
        writeln!(
            f,
            "loop closure   {:.2e} m after 1 s at rest, {:.2e} m at most during 1 s of motion",
            self.loop_closure_error_m, self.loop_closure_error_moving_m
        )?;
        writeln!(
            f,
            "Jacobian dq/dpsi (rows pitch, roll; columns left, right):"
        )?;
        for j in &self.jacobians {
            writeln!(
                f,
                "  {:<22} q ({:+.3}, {:+.3})  [[{:+.3}, {:+.3}], [{:+.3}, {:+.3}]]  cond {:.2}",
                j.at,
                j.q_rad[0],
                j.q_rad[1],
                j.dq_dpsi[0][0],
                j.dq_dpsi[0][1],
                j.dq_dpsi[1][0],
                j.dq_dpsi[1][1],
                j.condition
            )?;
        }
        write!(
            f,
            "condition number of dq/dpsi over the joint range: {:.2} .. {:.2}",
            self.jacobian_condition_min, self.jacobian_condition_max
        )
    }
}
