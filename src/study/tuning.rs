//! Tuning the controllers' gains on a given robot, as the paper did for its PD, for the least
//! tracking error.
//!
//! **The rule** (both controllers, any `[plant]` profile): every trial is the 0.2 rad step of
//! Fig. 4 in pitch and roll (step at 0.5 s, 1.5 s run) on the robot of the given
//! [`PlantSpec`] (its MuJoCo variant and its sensor and actuator stages, built once for the
//! whole search), scored by the integrated absolute error of both joints over the second
//! after the step, IAE = sum_k integral |q^d_k - q_k| dt (true joint angles from MuJoCo). A
//! trial whose torque is cut at a motor limit (the model's `ctrlrange` or, on a robot with
//! one, the torque-speed limit) for more than 5% of the ticks ([`MAX_SATURATED_FRACTION`]),
//! or that diverges, is not admissible: a gain that only works by banging the motors against
//! their limits is not one to keep. The least IAE among the admissible trials wins; ties go
//! to the first trial in the order below.
//!
//! **The PD baseline** ([`tune_pd`]), Kp and Kd per joint (pitch, roll), in three passes:
//! 1. a common (Kp, Kd) for both joints over [`KP_GRID`] x [`KD_GRID`];
//! 2. then each joint on its own over the same grid, the other joint held at its best so far.
//!
//! **MPPI's actuator PD** ([`tune_mppi`]): the inner loop tau = Kp (psi^d - psi) +
//! Kd (psi_dot^d - psi_dot) that makes the motors follow MPPI's psi^d. Its gains are one
//! (Kp, Kd) for both motors ([`MppiSettings`](crate::control::mppi::MppiSettings) `kp`, `kd`),
//! so the search is the common pass alone, over the same grid; every other MPPI setting is
//! the given controller's (the `step` scenario's: the paper's N = 200, T = 3, lambda = 0.1).
//! MPPI draws random numbers, so each of its trials is the mean over [`MPPI_TRIAL_SEEDS`]
//! seeds (the PD's are deterministic). One MPPI run is 1500 ticks of ~10 us, so its 120 x 3
//! runs take several seconds; the PD's 360 take about as long. Neither search knows of the
//! other controller.

use std::path::Path;
use std::sync::Arc;

use serde::Serialize;

use crate::control::Controller;
use crate::control::kind::BuildContext;
use crate::control::pd::{PdController, PdSettings};
use crate::control::registry::ControllerSpec;
use crate::mapping::Mapping;
use crate::plant::Plant;
use crate::plant::spec::PlantSpec;
use crate::report::output::write_atomic_with;
use crate::settings::Value;
use crate::sim::episode::{Episode, Pacing};
use crate::sim::experiment::Rig;
use crate::sim::reference::{Reference, ReferenceSpec};

/// Stiffness values searched, N m/rad.
pub const KP_GRID: [f64; 12] = [
    50.0, 100.0, 200.0, 300.0, 500.0, 750.0, 1000.0, 1500.0, 2000.0, 3000.0, 4000.0, 6000.0,
];
/// Damping values searched, N m s/rad.
pub const KD_GRID: [f64; 10] = [1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0];
/// The largest fraction of a trial's ticks with a torque at a motor limit that is admissible.
pub const MAX_SATURATED_FRACTION: f64 = 0.05;

/// One evaluated gain set.
#[derive(Debug, Clone, Serialize)]
pub struct TrialResult {
    /// Which pass: "common", "pitch" or "roll".
    pub pass: &'static str,
    /// Stiffness (pitch, roll) for the PD; MPPI's one actuator stiffness twice. N m/rad.
    pub kp: [f64; 2],
    /// Damping, as `kp`, N m s/rad.
    pub kd: [f64; 2],
    /// IAE over both joints, rad s.
    pub iae_rad_s: f64,
    /// Fraction of ticks with a torque at a motor limit.
    pub saturated_fraction: f64,
    /// Whether the trial was admissible (finite, not saturating).
    pub admissible: bool,
}

/// The PD search's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct TuningResult {
    /// The best gains (the defaults if no trial is admissible).
    pub best: PdSettings,
    /// Its IAE, rad s (infinite if no trial is admissible).
    pub best_iae_rad_s: f64,
    /// Every trial, in order.
    pub trials: Vec<TrialResult>,
}

/// The MPPI actuator-PD search's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct MppiTuningResult {
    /// The best actuator stiffness, N m/rad (the controller's own if no trial is admissible).
    pub kp: f64,
    /// The best actuator damping, N m s/rad.
    pub kd: f64,
    /// Its IAE, rad s (infinite if no trial is admissible).
    pub best_iae_rad_s: f64,
    /// Every trial, in order (pass "common", both entries of `kp` and `kd` the same).
    pub trials: Vec<TrialResult>,
}

/// The robot every trial of a search runs on: the plant's MuJoCo variant for the spec (or the
/// plant itself when the spec edits nothing) and its sensor and actuator stages, built once.
/// It is the experiment set-up's [`Rig`] without faults, kept for the whole search (the
/// set-up's one difference here: `run` and sweeps prepare one per run, with the scenario's
/// faults), with the Fig. 4 step as its reference.
pub struct TrialRobot<'a> {
    rig: Rig<'a>,
    reference: Reference,
}

impl<'a> TrialRobot<'a> {
    /// The robot of `spec` on `plant`, its random draws (if any) seeded by `seed`.
    ///
    /// # Errors
    /// A spec whose variant cannot be built (a geometry that does not assemble).
    pub fn new(plant: &'a mut Plant, spec: &PlantSpec, seed: u64) -> anyhow::Result<Self> {
        let rig = Rig::new(plant, spec, seed)?;
        let reference = Reference::new(ReferenceSpec::Step {
            start: [0.0, 0.0],
            target: [0.2, 0.2],
            time_s: 0.5,
        })?;
        Ok(Self { rig, reference })
    }

    /// One trial of the rule in the module docs: (IAE in rad s, saturated fraction); a
    /// diverging run scores (infinity, 1).
    pub fn score(&mut self, controller: &mut dyn Controller) -> (f64, f64) {
        let episode = Episode {
            reference: &self.reference,
            limits: None,
            duration_s: 1.5,
            pacing: Pacing::AsFastAsPossible,
        };
        let trace = match self.rig.run(controller, "trial", &episode) {
            Ok(t) => t,
            Err(_) => return (f64::INFINITY, 1.0),
        };
        let plant = self.rig.plant();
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
            let at_range = (0..2)
                .any(|a| trace.torque[i][a] <= limit[a][0] || trace.torque[i][a] >= limit[a][1]);
            if at_range || trace.saturated[i] {
                saturated += 1;
            }
        }
        (iae, saturated as f64 / trace.len().max(1) as f64)
    }
}

/// Whether a trial's score is admissible under the rule of the module docs.
pub fn admissible(iae_rad_s: f64, saturated_fraction: f64) -> bool {
    iae_rad_s.is_finite() && saturated_fraction <= MAX_SATURATED_FRACTION
}

/// Scores one PD gain set on the trial robot.
///
/// # Errors
/// If the controller cannot be built (invalid gains).
pub fn score_pd(
    robot: &mut TrialRobot<'_>,
    mapping: &Arc<dyn Mapping>,
    settings: &PdSettings,
) -> anyhow::Result<(f64, f64)> {
    let mut pd = PdController::new(settings.clone(), Arc::clone(mapping))?;
    Ok(robot.score(&mut pd))
}

/// Runs the PD search of the module docs on the robot of `spec` (seeded by `seed`).
///
/// # Errors
/// If the robot or a controller cannot be built.
pub fn tune_pd(
    plant: &mut Plant,
    mapping: Arc<dyn Mapping>,
    spec: &PlantSpec,
    seed: u64,
) -> anyhow::Result<TuningResult> {
    tune_pd_over(plant, mapping, spec, seed, &KP_GRID, &KD_GRID)
}

/// [`tune_pd`] over other grids (a test's smaller one).
///
/// # Errors
/// As for [`tune_pd`].
pub fn tune_pd_over(
    plant: &mut Plant,
    mapping: Arc<dyn Mapping>,
    spec: &PlantSpec,
    seed: u64,
    kp_grid: &[f64],
    kd_grid: &[f64],
) -> anyhow::Result<TuningResult> {
    let mut robot = TrialRobot::new(plant, spec, seed)?;
    let mut trials = Vec::new();
    let mut best = PdSettings::default();
    let mut best_iae = f64::INFINITY;
    for pass in ["common", "pitch", "roll"] {
        let base = best.clone();
        for &kp in kp_grid {
            for &kd in kd_grid {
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
                let (iae, sat) = score_pd(&mut robot, &mapping, &s)?;
                let admissible = admissible(iae, sat);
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

/// The MPPI controller `controller` with its actuator PD gains set to (`kp`, `kd`).
///
/// # Errors
/// If the controller's kind refuses the gains.
pub fn with_actuator_gains(
    controller: &ControllerSpec,
    kp: f64,
    kd: f64,
) -> anyhow::Result<ControllerSpec> {
    let s = controller
        .with("kp", Value::Real(kp))
        .and_then(|c| c.with("kd", Value::Real(kd)))?;
    Ok(s)
}

/// Scores one MPPI actuator-PD gain pair on the trial robot: `controller` (an MPPI spec) with
/// `kp` and `kd` replaced, built with `ctx`.
///
/// # Errors
/// If the controller cannot be built.
pub fn score_mppi(
    robot: &mut TrialRobot<'_>,
    controller: &ControllerSpec,
    ctx: &BuildContext,
    kp: f64,
    kd: f64,
) -> anyhow::Result<(f64, f64)> {
    let spec = with_actuator_gains(controller, kp, kd)?;
    let (mut iae, mut saturated) = (0.0, 0.0f64);
    for k in 0..MPPI_TRIAL_SEEDS {
        let ctx = BuildContext {
            seed: ctx.seed.wrapping_add(k),
            ..ctx.clone()
        };
        let mut c = spec.build(&ctx)?;
        let (trial_iae, trial_saturated) = robot.score(c.as_mut());
        iae += trial_iae / MPPI_TRIAL_SEEDS as f64;
        saturated = saturated.max(trial_saturated);
    }
    Ok((iae, saturated))
}

/// MPPI seeds per trial of the actuator-gain search (the scenario's seed and the next ones):
/// a trial is scored by its mean IAE over them and the largest saturated fraction. MPPI's
/// draws make one run's IAE a random variable, and the best gain sets on the hardware profile
/// lie within 1-4% of each other, less than one seed's spread: scored on one seed, the winner
/// flipped from Kp 750, Kd 8 to Kp 300, Kd 4 when the perturbation generator changed (every
/// draw moved), and the two overshoot and cross a limit quite differently.
pub const MPPI_TRIAL_SEEDS: u64 = 3;

/// Runs the MPPI actuator-PD search of the module docs on the robot of `spec` (seeded by
/// `seed`): `controller` is the MPPI spec whose other settings stay, `ctx` builds it.
///
/// # Errors
/// If the robot or a controller cannot be built, or `controller` has no `kp` / `kd`.
pub fn tune_mppi(
    plant: &mut Plant,
    controller: &ControllerSpec,
    ctx: &BuildContext,
    spec: &PlantSpec,
    seed: u64,
) -> anyhow::Result<MppiTuningResult> {
    tune_mppi_over(plant, controller, ctx, spec, seed, &KP_GRID, &KD_GRID)
}

/// [`tune_mppi`] over other grids (a test's smaller one).
///
/// # Errors
/// As for [`tune_mppi`].
pub fn tune_mppi_over(
    plant: &mut Plant,
    controller: &ControllerSpec,
    ctx: &BuildContext,
    spec: &PlantSpec,
    seed: u64,
    kp_grid: &[f64],
    kd_grid: &[f64],
) -> anyhow::Result<MppiTuningResult> {
    let gain = |key: &str| match controller.get(key) {
        Some(Value::Real(x)) => Ok(x),
        _ => Err(anyhow::anyhow!(
            "controller '{}' has no `{key}`",
            controller.name
        )),
    };
    let (mut best_kp, mut best_kd) = (gain("kp")?, gain("kd")?);
    let mut robot = TrialRobot::new(plant, spec, seed)?;
    let mut trials = Vec::new();
    let mut best_iae = f64::INFINITY;
    for &kp in kp_grid {
        for &kd in kd_grid {
            let (iae, sat) = score_mppi(&mut robot, controller, ctx, kp, kd)?;
            let admissible = admissible(iae, sat);
            if admissible && iae < best_iae {
                best_iae = iae;
                (best_kp, best_kd) = (kp, kd);
            }
            trials.push(TrialResult {
                pass: "common",
                kp: [kp, kp],
                kd: [kd, kd],
                iae_rad_s: iae,
                saturated_fraction: sat,
                admissible,
            });
        }
    }
    Ok(MppiTuningResult {
        kp: best_kp,
        kd: best_kd,
        best_iae_rad_s: best_iae,
        trials,
    })
}

/// Writes a gain search's `trials.csv`: numbers as Rust prints them (gains) or with fixed
/// decimals (scores), so the same search gives the same bytes. `per_joint`: the PD's
/// (`kp_pitch`, `kp_roll`, `kd_pitch`, `kd_roll`), else one `kp`, `kd` (MPPI's actuator PD,
/// the same for both motors).
///
/// # Errors
/// If the file cannot be written.
pub fn write_trials_csv(
    path: &Path,
    trials: &[TrialResult],
    per_joint: bool,
) -> anyhow::Result<()> {
    write_atomic_with(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        let mut header = vec!["pass"];
        header.extend(if per_joint {
            &["kp_pitch", "kp_roll", "kd_pitch", "kd_roll"][..]
        } else {
            &["kp", "kd"][..]
        });
        header.extend(["iae_rad_s", "saturated_fraction", "admissible"]);
        csv.write_record(&header)?;
        for t in trials {
            let mut row = vec![t.pass.to_string()];
            if per_joint {
                row.extend([t.kp[0], t.kp[1], t.kd[0], t.kd[1]].map(|v| v.to_string()));
            } else {
                row.extend([t.kp[0], t.kd[0]].map(|v| v.to_string()));
            }
            row.push(format!("{:.6e}", t.iae_rad_s));
            row.push(format!("{:.4}", t.saturated_fraction));
            row.push(t.admissible.to_string());
            csv.write_record(&row)?;
        }
        csv.flush()
    })?;
    Ok(())
}
