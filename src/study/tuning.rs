//! Tuning the PD baseline's gains, as the paper did, for the least tracking error.
//!
//! The procedure is a grid search on the 0.2 rad step of Fig. 4 (step at 0.5 s, 1.5 s run),
//! minimising the integrated absolute error of both joints over the second after the step,
//! IAE = sum_k integral |q^d_k - q_k| dt (true joint angles from MuJoCo):
//! 1. a common (Kp, Kd) for both joints over [`KP_GRID`] x [`KD_GRID`];
//! 2. then each joint on its own over the same grid, the other joint held at its best so far.
//!
//! Runs whose torque saturates for more than 5% of the ticks are set aside: a gain that only
//! works by banging the motors against their limits is not a PD controller. The search knows
//! nothing of MPPI.

use std::sync::Arc;

use serde::Serialize;

use crate::control::pd::{PdController, PdSettings};
use crate::mapping::Mapping;
use crate::plant::Plant;
use crate::plant::robot::Robot;
use crate::sim::episode::{Episode, Pacing, run_episode};
use crate::sim::reference::{Reference, ReferenceSpec};

/// Stiffness values searched, N m/rad.
pub const KP_GRID: [f64; 12] = [
    50.0, 100.0, 200.0, 300.0, 500.0, 750.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0,
];
/// Damping values searched, N m s/rad.
pub const KD_GRID: [f64; 10] = [1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0];

/// One evaluated gain set.
#[derive(Debug, Clone, Serialize)]
pub struct TrialResult {
    /// Which pass: "common", "pitch" or "roll".
    pub pass: &'static str,
    /// Stiffness (pitch, roll), N m/rad.
    pub kp: [f64; 2],
    /// Damping (pitch, roll), N m s/rad.
    pub kd: [f64; 2],
    /// IAE over both joints, rad s.
    pub iae_rad_s: f64,
    /// Fraction of ticks with a saturated torque.
    pub saturated_fraction: f64,
    /// Whether the trial was admissible (finite, not saturating).
    pub admissible: bool,
}

/// The search's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct TuningResult {
    /// The best gains.
    pub best: PdSettings,
    /// Its IAE, rad s.
    pub best_iae_rad_s: f64,
    /// Every trial, in order.
    pub trials: Vec<TrialResult>,
}

fn trial(
    plant: &mut Plant,
    mapping: &Arc<dyn Mapping>,
    reference: &Reference,
    settings: &PdSettings,
) -> anyhow::Result<(f64, f64)> {
    let mut pd = PdController::new(settings.clone(), Arc::clone(mapping))?;
    let episode = Episode {
        reference,
        limits: None,
        duration_s: 1.5,
        pacing: Pacing::AsFastAsPossible,
    };
    let trace = match run_episode(plant, &mut Robot::ideal(), &mut pd, "pd", &episode) {
        Ok(t) => t,
        Err(_) => return Ok((f64::INFINITY, 1.0)),
    };
    let dt = plant.timestep();
    let limit = plant.torque_limit();
    let mut iae = 0.0;
    let mut saturated = 0usize;
    for i in 0..trace.len() {
        if trace.t[i] >= 0.5 {
            for k in 0..2 {
                iae += (trace.q_desired[i][k] - trace.q_true[i][k]).abs() * dt;
            }
        }
        if (0..2).any(|a| trace.torque[i][a] <= limit[a][0] || trace.torque[i][a] >= limit[a][1]) {
            saturated += 1;
        }
    }
    Ok((iae, saturated as f64 / trace.len().max(1) as f64))
}

/// Runs the search of the module docs.
///
/// # Errors
/// If a controller cannot be built.
pub fn tune_pd(plant: &mut Plant, mapping: Arc<dyn Mapping>) -> anyhow::Result<TuningResult> {
    let reference = Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.2, 0.2],
        time_s: 0.5,
    })?;
    let mut trials = Vec::new();
    let mut best = PdSettings::default();
    let mut best_iae = f64::INFINITY;
    for pass in ["common", "pitch", "roll"] {
        let base = best.clone();
        for &kp in &KP_GRID {
            for &kd in &KD_GRID {
                let mut s = base.clone();
                match pass {
                    "common" => {
                        s.kp = [kp, kp];
                        s.kd = [kd, kd];
                    }
                    "pitch" => {
                        s.kp[0] = kp;
                        s.kd[0] = kd;
                    }
                    _ => {
                        s.kp[1] = kp;
                        s.kd[1] = kd;
                    }
                }
                let (iae, sat) = trial(plant, &mapping, &reference, &s)?;
                let admissible = iae.is_finite() && sat <= 0.05;
                if admissible && iae < best_iae {
                    best_iae = iae;
                    best = s.clone();
                }
                trials.push(TrialResult {
                    pass,
                    kp: s.kp,
                    kd: s.kd,
                    iae_rad_s: iae,
                    saturated_fraction: sat,
                    admissible,
                });
            }
        }
    }
    Ok(TuningResult {
        best,
        best_iae_rad_s: best_iae,
        trials,
    })
}
