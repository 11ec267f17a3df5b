//! `ankle-mppi identify`: the actuator-loop model of MPPI's rollouts
//! ([`ActuatorModel`], `[controller.model]`) measured on the robot by experiments, as one
//! would on hardware.
//!
//! The experiments drive the plant only through the robot interface ([`drive::Bench`]: the
//! robot's readings in, commands out, the loop of [`crate::sim::episode::run_episode`]); the
//! plant's spec builds the world and nothing of it, nor of MuJoCo's model, enters a fit. Two
//! experiments, one after the other, each from rest at the start pose:
//!
//! 1. [`quasi_static`]: constant-speed passes through an n x n grid of poses from both sides:
//!    the load affine in psi and the Coulomb friction (least squares);
//! 2. [`dynamic`]: a multisine and a torque-step train about the start pose on a soft PD:
//!    inertia and viscous friction per motor, the dead time and the torque bandwidth by output
//!    error over short windows ([`fit`]).
//!
//! The torque limit is the datasheet's (the plant's `ctrlrange`, which the controller may
//! know); the no-load speed is left unset (measuring it needs a saturated run to 25 rad/s,
//! far outside the workspace of this bench). Every random draw (pose order, each pose's first
//! direction, the multisine's phases, the steps' levels and lengths) comes from one SplitMix64
//! stream seeded by the seed, and the robot's own noise from its streams of the same seed, so
//! a run is repeated bit for bit. [`output`] writes the results. docs/identify.md has the
//! numbers.

pub mod drive;
pub mod dynamic;
pub mod fit;
pub mod output;
pub mod part;
pub mod quasi_static;

use anyhow::{Context, bail};
use serde::Serialize;

use crate::control::mppi::model::ActuatorModel;
use crate::math::noise::{SplitMix64, mix};
use crate::plant::Plant;
use crate::plant::spec::{Pair, PlantSpec};
use crate::study::identify::drive::{Bench, Record};
use crate::study::identify::dynamic::{ExcitationPlan, Window, predict, torque_history};
use crate::study::identify::fit::{Candidate, Problem};
use crate::study::identify::quasi_static::{GridFit, GridPlan};

/// Mixed into the seed to start the experiments' stream.
pub const IDENTIFY_STREAM_TAG: u64 = 0x4944_454E_5449_4659; // "IDENTIFY"

/// The horizon of the reported open-loop prediction error, ticks (20 ms at 1 kHz).
pub const PREDICTION_TICKS: usize = 20;

/// How many ticks before a one-sided window's first reading its commands must keep their
/// sign too (those in flight: the dead time, 2 on the hardware profile, and the lag).
pub const ONE_SIDED_MARGIN_TICKS: usize = 4;

/// The fewest one-sided windows the fit uses; with fewer it uses every window.
pub const MIN_ONE_SIDED_WINDOWS: usize = 20;

/// How long and how finely the experiments and the fit run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// The quasi-static grid.
    pub grid: GridPlan,
    /// The excitation.
    pub excitation: ExcitationPlan,
    /// Readings before each fit window that fit its initial velocity.
    pub past_ticks: usize,
    /// Readings predicted per fit window.
    pub horizon_ticks: usize,
    /// Ticks between the fit windows' starts in the fine fit (the coarse search, over every
    /// window, uses 3x).
    pub stride_ticks: usize,
    /// Golden-section steps per parameter.
    pub iters: usize,
}

impl Plan {
    /// The command's plan: a 5 x 5 grid of +-0.1 rad, 3 s of multisine and 1 s of steps.
    pub fn standard() -> Self {
        Self {
            grid: GridPlan {
                points: 5,
                half_span_rad: 0.1,
                speed_rad_s: 0.05,
                approach_rad: 0.02,
                window_rad: 0.005,
                move_s: 0.15,
                hold_s: 0.05,
                kp: 300.0,
                kd: 4.0,
            },
            excitation: ExcitationPlan {
                multisine_s: 3.0,
                steps_s: 1.0,
                band_hz: [2.0, 150.0],
                sines: 14,
                sine_nm: 1.0,
                pulse_base_nm: 1.5,
                step_nm: 10.0,
                step_length_s: [0.002, 0.006],
                stretch_s: 0.03,
                kp: 50.0,
                kd: 0.5,
            },
            past_ticks: 6,
            horizon_ticks: 15,
            stride_ticks: 2,
            iters: 16,
        }
    }

    /// A shorter plan for tests: a 3 x 3 grid, 1 s of multisine, 1 s of steps.
    pub fn quick() -> Self {
        let mut p = Self::standard();
        p.grid.points = 3;
        p.grid.speed_rad_s = 0.1;
        p.grid.approach_rad = 0.03;
        p.grid.window_rad = 0.008;
        p.excitation.multisine_s = 1.0;
        p.excitation.steps_s = 1.0;
        p.iters = 14;
        p
    }
}

/// The open-loop prediction error over [`PREDICTION_TICKS`] from each reading (its angle and
/// its velocity as reported) of the excitation, mrad, over both motors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PredictionError {
    /// Windows compared.
    pub windows: usize,
    /// The identified model: RMS over every predicted reading, mrad.
    pub identified_rms_mrad: f64,
    /// Its largest error at the horizon, mrad.
    pub identified_max_mrad: f64,
    /// A kinematic model (the reading's angle moved on at its velocity): RMS, mrad.
    pub kinematic_rms_mrad: f64,
    /// Its largest error at the horizon, mrad.
    pub kinematic_max_mrad: f64,
    /// How far the motors moved over the horizon: RMS, mrad.
    pub motion_rms_mrad: f64,
    /// At most, mrad.
    pub motion_max_mrad: f64,
}

/// The `[fit]` table: how the model was measured and how well it fits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// What was identified (the profile's or the scenario's name).
    pub source: String,
    /// The seed of the experiments' stream and of the robot's noise.
    pub seed: u64,
    /// The experiments, in order, and their ticks.
    pub experiments: Vec<String>,
    /// Grid poses per motor.
    pub grid_points: usize,
    /// Passes averaged.
    pub grid_passes: usize,
    /// Speed of the passes, rad/s.
    pub grid_speed_rad_s: f64,
    /// The load fit's residual RMS per motor, N m.
    pub grid_residual_nm: [f64; 2],
    /// Half the difference of the two directions per motor, N m (Coulomb + viscous x speed).
    pub grid_half_difference_nm: [f64; 2],
    /// The dynamic fit's window error per motor (RMS), mrad.
    pub dynamic_residual_mrad: [f64; 2],
    /// Readings that fit each window's initial velocity, and readings predicted after them.
    pub dynamic_window_ticks: [usize; 2],
    /// Windows the fine fit used per motor (inside one-sided stretches unless too few were).
    pub dynamic_windows: [usize; 2],
    /// The best window error (both motors, RMS) for each dead time 0..=6, mrad.
    pub delay_search_mrad: Vec<f64>,
    /// The identified model's and a kinematic model's open-loop error over 20 ms.
    pub prediction_20ms: PredictionError,
    /// Where the torque limit comes from.
    pub torque_limit: String,
    /// Why the no-load speed is absent.
    pub no_load_speed: String,
}

/// Everything an identification produced.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The model, ready for `[model]`.
    pub model: ActuatorModel,
    /// How it was found.
    pub fit: FitReport,
    /// The grid's log.
    pub grid: Record,
    /// The grid's passes and fit.
    pub grid_fit: GridFit,
    /// The excitation's log.
    pub excitation: Record,
    /// The ticks of the excitation where a torque step starts.
    pub step_starts: Vec<usize>,
    /// The tick, s.
    pub dt: f64,
}

/// Runs the experiments on `plant` as `spec` makes it and fits the model.
///
/// # Errors
/// A plant that cannot be built or diverges, or a fit that is not finite.
pub fn identify(
    plant: &mut Plant,
    spec: &PlantSpec,
    seed: u64,
    plan: &Plan,
    source: &str,
) -> anyhow::Result<Identification> {
    let mut bench = Bench::new(plant, spec, seed)?;
    let dt = bench.dt();
    let mut rng = SplitMix64::new(mix(mix(seed) ^ IDENTIFY_STREAM_TAG));
    let (grid, grid_fit) =
        quasi_static::run(&mut bench, &plan.grid, &mut rng).context("the grid experiment")?;
    if !(grid_fit
        .load_nm
        .iter()
        .chain(&grid_fit.friction_nm)
        .all(|v| v.is_finite()))
    {
        bail!(
            "the grid experiment's fit is not finite ({} passes averaged)",
            grid_fit.passes.len()
        );
    }
    let mut base = ActuatorModel {
        load_nm: Pair(grid_fit.load_nm),
        load_slope_left: Pair(grid_fit.slope[0]),
        load_slope_right: Pair(grid_fit.slope[1]),
        coulomb_nm: Pair(grid_fit.friction_nm.map(|c| c.max(0.0))),
        torque_limit_nm: Pair(bench.torque_limit()),
        ..ActuatorModel::default()
    };
    let hold = base.load([0.0, 0.0]).map(|l| -l);
    let (excitation, step_starts) =
        dynamic::run(&mut bench, &plan.excitation, hold, &mut rng).context("the excitation")?;
    // The fit's windows: every one (`all`), or those inside one-sided stretches (each motor's
    // error counted where its command keeps one sign from the commands in flight to the
    // window's end), unless too few are (an excitation that never keeps a sign).
    let windows = |stride: usize, sided: bool| -> Vec<Window> {
        let skip = 50 + plan.past_ticks;
        let ticks =
            (skip..excitation.len().saturating_sub(plan.horizon_ticks + 1)).step_by(stride.max(1));
        let all: Vec<Window> = ticks
            .map(|tick| Window {
                tick,
                motors: [true; 2],
            })
            .collect();
        let one_sided: Vec<Window> = all
            .iter()
            .map(|w| {
                let from = w.tick - plan.past_ticks - ONE_SIDED_MARGIN_TICKS;
                Window {
                    motors: dynamic::one_sided(
                        &excitation.command,
                        from,
                        w.tick + plan.horizon_ticks,
                    ),
                    ..*w
                }
            })
            .filter(|w| w.motors.iter().any(|&m| m))
            .collect();
        let counts = [0, 1].map(|m| one_sided.iter().filter(|w| w.motors[m]).count());
        if sided && counts.iter().all(|&c| c >= MIN_ONE_SIDED_WINDOWS) {
            one_sided
        } else {
            all
        }
    };
    let problem = |stride: usize, sided: bool| Problem {
        record: &excitation,
        windows: windows(stride, sided),
        past: plan.past_ticks,
        horizon: plan.horizon_ticks,
        dt,
        iters: plan.iters,
    };
    let (coarse, fine) = (
        problem(3 * plan.stride_ticks, false),
        problem(plan.stride_ticks, true),
    );
    let (all, best) = fit::search(&coarse, &fine, &base);
    // The grid's half difference holds the viscous term at the passes' speed: take it out, and
    // fit once more with the Coulomb friction that leaves.
    base.coulomb_nm = Pair(
        [0, 1]
            .map(|m| (grid_fit.friction_nm[m] - best.viscous[m] * plan.grid.speed_rad_s).max(0.0)),
    );
    let best = fine.fit(&base, best.delay, best.bandwidth_hz);
    let model = ActuatorModel {
        inertia_kgm2: Pair(best.inertia),
        viscous_nms: Pair(best.viscous),
        delay_ticks: best.delay as i64,
        bandwidth_hz: best.bandwidth_hz,
        ..base
    };
    let delay_search_mrad = (0..=fit::MAX_SEARCH_DELAY)
        .map(|d| {
            all.iter()
                .filter(|c| c.delay == d)
                .map(|c| 1e3 * (0.5 * c.cost()).sqrt())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let prediction_20ms = prediction_error(&model, &excitation, dt);
    let fit = FitReport {
        source: source.to_string(),
        seed,
        experiments: vec![
            format!("grid: {} ticks", grid.len()),
            format!("excitation: {} ticks", excitation.len()),
        ],
        grid_points: plan.grid.points,
        grid_passes: grid_fit.passes.len(),
        grid_speed_rad_s: plan.grid.speed_rad_s,
        grid_residual_nm: grid_fit.residual_nm,
        grid_half_difference_nm: grid_fit.friction_nm,
        dynamic_residual_mrad: best.error.map(|e| 1e3 * e),
        dynamic_window_ticks: [plan.past_ticks, plan.horizon_ticks],
        dynamic_windows: [0, 1].map(|m| fine.windows.iter().filter(|w| w.motors[m]).count()),
        delay_search_mrad,
        prediction_20ms,
        torque_limit: "the datasheet's (the plant's ctrlrange), not measured".into(),
        no_load_speed: "not measured: it needs a saturated run to the no-load speed".into(),
    };
    check_finite(&model, &fit, &best)?;
    Ok(Identification {
        model,
        fit,
        grid,
        grid_fit,
        excitation,
        step_starts,
        dt,
    })
}

/// Refuses a result with a number that is not finite.
fn check_finite(model: &ActuatorModel, fit: &FitReport, best: &Candidate) -> anyhow::Result<()> {
    let numbers = model
        .inertia_kgm2
        .0
        .iter()
        .chain(&model.coulomb_nm.0)
        .chain(&model.viscous_nms.0)
        .chain(&model.load_nm.0)
        .chain(&model.load_slope_left.0)
        .chain(&model.load_slope_right.0)
        .chain(&fit.grid_residual_nm)
        .chain(&best.error)
        .copied()
        .chain(model.bandwidth_hz)
        .chain([
            fit.prediction_20ms.identified_rms_mrad,
            fit.prediction_20ms.kinematic_rms_mrad,
        ]);
    for v in numbers {
        if !v.is_finite() {
            bail!("the identification gave a non-finite number ({v}); nothing written");
        }
    }
    Ok(())
}

/// The open-loop error of `model` and of the kinematic model over [`PREDICTION_TICKS`] from
/// every fourth reading of `rec` (angle and velocity as reported).
pub fn prediction_error(model: &ActuatorModel, rec: &Record, dt: f64) -> PredictionError {
    let h = PREDICTION_TICKS;
    let (delay, lag) = (model.delay(), model.lag_coefficient(dt));
    let torque = torque_history(model, &rec.command, delay, lag);
    let mut out = vec![[0.0; 2]; h];
    let (mut se_model, mut se_kin, mut se_motion, mut n) = (0.0, 0.0, 0.0, 0usize);
    let (mut max_model, mut max_kin, mut max_motion) = (0.0f64, 0.0f64, 0.0f64);
    let mut windows = 0;
    for k in (50..rec.len().saturating_sub(h + 1)).step_by(4) {
        predict(
            model,
            rec,
            &torque,
            delay,
            lag,
            dt,
            k,
            rec.psi_dot[k],
            &mut out,
        );
        windows += 1;
        for (j, p) in out.iter().enumerate() {
            let y = rec.psi[k + j + 1];
            for m in 0..2 {
                let kin = rec.psi[k][m] + rec.psi_dot[k][m] * (j + 1) as f64 * dt;
                let (e, ek, moved) = (p[m] - y[m], kin - y[m], y[m] - rec.psi[k][m]);
                se_model += e * e;
                se_kin += ek * ek;
                se_motion += moved * moved;
                n += 1;
                if j + 1 == h {
                    max_model = max_model.max(e.abs());
                    max_kin = max_kin.max(ek.abs());
                    max_motion = max_motion.max(moved.abs());
                }
            }
        }
    }
    let rms = |s: f64| 1e3 * (s / n.max(1) as f64).sqrt();
    PredictionError {
        windows,
        identified_rms_mrad: rms(se_model),
        identified_max_mrad: 1e3 * max_model,
        kinematic_rms_mrad: rms(se_kin),
        kinematic_max_mrad: 1e3 * max_kin,
        motion_rms_mrad: rms(se_motion),
        motion_max_mrad: 1e3 * max_motion,
    }
}
