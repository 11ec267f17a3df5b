//! Fig. 3: how well a mapping estimates the joint state from measured actuator states only.
//!
//! The plant is driven along cubic-spline trajectories in both joints at once (a stiff servo
//! tracks psi_ref = IK(q_ref) with the feed-forward psi_dot_ref = J_ik q_dot_ref; this is a test
//! harness, not a controller under study). Each millisecond every mapping estimates
//! q = f(psi) and q_dot = J(psi) psi_dot from the measured actuator state, and the estimates are
//! compared against MuJoCo's true joint state.

use std::path::Path;

use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::mapping::Mapping;
use crate::math::spline::CubicSpline;
use crate::plant::Plant;
use crate::report::series::{Column, write_time_series};

/// Settings of the drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSettings {
    /// Simulated time, s (default 10).
    pub duration_s: f64,
    /// Time between spline knots, s (default 0.5).
    pub knot_interval_s: f64,
    /// Knots are drawn uniformly in this central fraction of the joint range (default 0.8).
    pub range_fraction: f64,
    /// Seed of the knot draw (default 3).
    pub seed: u64,
    /// Servo stiffness, N m/rad (default 400).
    pub servo_kp: f64,
    /// Servo damping, N m s/rad (default 8).
    pub servo_kd: f64,
}

impl Default for ReportSettings {
    fn default() -> Self {
        Self {
            duration_s: 10.0,
            knot_interval_s: 0.5,
            range_fraction: 0.8,
            seed: 3,
            servo_kp: 400.0,
            servo_kd: 8.0,
        }
    }
}

/// Position and velocity estimation errors of one mapping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EstimationErrors {
    /// RMS joint angle error over both joints, rad.
    pub pos_rmse_rad: f64,
    /// Largest joint angle error, rad.
    pub pos_max_rad: f64,
    /// RMS joint velocity error over both joints, rad/s.
    pub vel_rmse_rad_s: f64,
    /// Largest joint velocity error, rad/s.
    pub vel_max_rad_s: f64,
    /// Ticks at which the mapping could not evaluate psi.
    pub failures: usize,
}

/// The trace of the drive.
#[derive(Debug, Clone, Default)]
pub struct MappingTrace {
    /// Time, s.
    pub t: Vec<f64>,
    /// True joint angles, rad.
    pub q_true: Vec<[f64; 2]>,
    /// True joint velocities, rad/s.
    pub q_dot_true: Vec<[f64; 2]>,
    /// Measured actuator angles, rad.
    pub psi: Vec<[f64; 2]>,
    /// Per mapping, its estimates.
    pub estimates: Vec<Estimates>,
}

/// One mapping's estimates along the drive.
#[derive(Debug, Clone, Default)]
pub struct Estimates {
    /// The mapping's name.
    pub name: String,
    /// Joint angle estimates q = f(psi), rad.
    pub q: Vec<[f64; 2]>,
    /// Joint velocity estimates J(psi) psi_dot, rad/s.
    pub q_dot: Vec<[f64; 2]>,
}

/// Drives the plant and records every mapping's estimates.
///
/// # Errors
/// If the model's geometry cannot be read or the simulation diverges.
pub fn drive(
    plant: &mut Plant,
    mappings: &[&dyn Mapping],
    settings: &ReportSettings,
) -> anyhow::Result<MappingTrace> {
    let geometry = plant.geometry()?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(settings.seed);
    let knots: Vec<f64> = (0..)
        .map(|i| i as f64 * settings.knot_interval_s)
        .take_while(|&t| t <= settings.duration_s + 1e-9)
        .collect();
    let margin = 0.5 * (1.0 - settings.range_fraction);
    let mut values = [Vec::new(), Vec::new()];
    for (i, _) in knots.iter().enumerate() {
        let (fp, fr) = if i == 0 {
            // Start at q = 0 (the plant's rest pose).
            let zero = geometry.joint_range.map(|[lo, hi]| -lo / (hi - lo));
            (zero[0], zero[1])
        } else {
            (
                rng.random_range(margin..1.0 - margin),
                rng.random_range(margin..1.0 - margin),
            )
        };
        let q = geometry.joint_at_fraction(fp, fr);
        values[0].push(q[0]);
        values[1].push(q[1]);
    }
    let splines = [
        CubicSpline::clamped(&knots, &values[0])?,
        CubicSpline::clamped(&knots, &values[1])?,
    ];

    plant.reset();
    let dt = plant.timestep();
    let ticks = (settings.duration_s / dt).round() as usize;
    let mut trace = MappingTrace {
        estimates: mappings
            .iter()
            .map(|m| Estimates {
                name: m.name().to_string(),
                q: Vec::with_capacity(ticks),
                q_dot: Vec::with_capacity(ticks),
            })
            .collect(),
        ..MappingTrace::default()
    };
    for k in 0..ticks {
        let t = k as f64 * dt;
        let (qp, vp) = splines[0].eval(t);
        let (qr, vr) = splines[1].eval(t);
        let (psi_ref, jac_ik) = geometry.inverse_with_jacobian(Vector2::new(qp, qr))?;
        let psi_dot_ref = jac_ik * Vector2::new(vp, vr);
        let m = plant.measure();
        let truth = plant.joint_truth();
        trace.t.push(t);
        trace.q_true.push(truth.q.into());
        trace.q_dot_true.push(truth.q_dot.into());
        trace.psi.push(m.psi.into());
        for (mapping, est) in mappings.iter().zip(trace.estimates.iter_mut()) {
            match mapping.joint_and_jacobian(m.psi) {
                Ok((q, j)) => {
                    est.q.push(q.into());
                    est.q_dot.push((j * m.psi_dot).into());
                }
                Err(_) => {
                    est.q.push([f64::NAN; 2]);
                    est.q_dot.push([f64::NAN; 2]);
                }
            }
        }
        plant.set_torque(
            settings.servo_kp * (psi_ref - m.psi) + settings.servo_kd * (psi_dot_ref - m.psi_dot),
        );
        plant.step()?;
    }
    Ok(trace)
}

/// Errors of mapping number `index` in the trace.
pub fn errors(trace: &MappingTrace, index: usize) -> EstimationErrors {
    let Estimates {
        q: q_est,
        q_dot: v_est,
        ..
    } = &trace.estimates[index];
    let (mut sp, mut mp, mut sv, mut mv, mut n, mut failures) = (0.0, 0.0_f64, 0.0, 0.0_f64, 0, 0);
    for i in 0..trace.t.len() {
        if q_est[i][0].is_nan() {
            failures += 1;
            continue;
        }
        for k in 0..2 {
            let ep = q_est[i][k] - trace.q_true[i][k];
            let ev = v_est[i][k] - trace.q_dot_true[i][k];
            sp += ep * ep;
            sv += ev * ev;
            mp = mp.max(ep.abs());
            mv = mv.max(ev.abs());
        }
        n += 2;
    }
    let n = n.max(1) as f64;
    EstimationErrors {
        pos_rmse_rad: (sp / n).sqrt(),
        pos_max_rad: mp,
        vel_rmse_rad_s: (sv / n).sqrt(),
        vel_max_rad_s: mv,
        failures,
    }
}

/// Writes the trace as CSV: time, true joint state, measured actuator angles, and each
/// mapping's estimates.
///
/// # Errors
/// If the file cannot be written.
pub fn write_csv(path: &Path, trace: &MappingTrace) -> anyhow::Result<()> {
    let mut columns = Vec::new();
    for (signal, data) in [
        ("true_rad", &trace.q_true),
        ("vel_true_rad_s", &trace.q_dot_true),
    ] {
        columns.push(Column::pair(format!("pitch_{signal}"), 6, data, 0));
        columns.push(Column::pair(format!("roll_{signal}"), 6, data, 1));
    }
    columns.push(Column::pair("psi_left_rad", 6, &trace.psi, 0));
    columns.push(Column::pair("psi_right_rad", 6, &trace.psi, 1));
    for Estimates { name, q, q_dot, .. } in &trace.estimates {
        columns.push(Column::pair(format!("{name}_pitch_rad"), 6, q, 0));
        columns.push(Column::pair(format!("{name}_roll_rad"), 6, q, 1));
        columns.push(Column::pair(format!("{name}_pitch_vel_rad_s"), 6, q_dot, 0));
        columns.push(Column::pair(format!("{name}_roll_vel_rad_s"), 6, q_dot, 1));
    }
    write_time_series(path, &trace.t, &columns)?;
    Ok(())
}
