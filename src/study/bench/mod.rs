//! `ankle-mppi bench`: how fast one MPPI tick is, how it scales in N and T, and how that
//! compares with the 1 kHz budget and with the hardware.
//!
//! The measurements (the criterion benchmarks in `benches/` time the same code paths):
//!
//! - one MPPI tick with the committed network mapping at the paper's setting (N = 200,
//!   T = 3, its 0.85 ms deadline), and over a grid of N and T with the deadline off, so that
//!   every rollout is evaluated: median, p99 and largest tick time, rollout-steps per second;
//! - for each T, the largest N whose p99 tick fits the 0.85 ms budget (a doubling then
//!   bisecting search, [`largest_within_budget`]; a point over the budget is measured twice
//!   and its lower p99 kept, so that one burst of preemption does not end the search);
//! - where the time of a tick goes (sampling, rollout, mapping, cost, weighting) and the
//!   hardware floor: floating-point operations per rollout step times N x T over the core's
//!   peak rate;
//! - one network inference, single point and batched; one MuJoCo step; one whole 10 s
//!   closed-loop episode (MPPI at the paper's setting on the MuJoCo plant).
//!
//! Every tick time is wall time from [`std::time::Instant`] on a machine that may be shared:
//! the report names the CPU and gives the spread (median, p99, max), never one number.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::control::mppi::{Mppi, MppiSettings};
use crate::mapping::Mapping;
use crate::mapping::network::{MPPI_BATCH_PRECISION, MappingNetwork};
use crate::math::stats::quantile;
use crate::sim::experiment;

mod measure;
mod report;

pub use measure::*;
pub use report::*;

/// The paper's tick budget (its timeout), seconds.
pub const BUDGET_S: f64 = 0.00085;
/// The control period at 1 kHz, seconds.
pub const PERIOD_S: f64 = 0.001;

/// What to measure and for how long.
#[derive(Debug, Clone)]
pub struct BenchSettings {
    /// Rollout counts N of the grid. Default 50 ... 20,000.
    pub rollouts: Vec<usize>,
    /// Horizons T of the grid. Default 1, 3, 5, 10, 20.
    pub horizons: Vec<usize>,
    /// Fewest timed ticks per grid point. Default 30.
    pub min_ticks: usize,
    /// Most timed ticks per grid point. Default 3000.
    pub max_ticks: usize,
    /// Wall time spent per grid point once `min_ticks` are in, seconds. Default 0.25.
    pub seconds_per_point: f64,
    /// Wall time per candidate N of the largest-N search, seconds. Default 0.5.
    pub seconds_per_search_point: f64,
    /// Fewest ticks, and wall time, of the paper-setting measurement. Default 2000, 1 s.
    pub paper_min_ticks: usize,
    /// See `paper_min_ticks`.
    pub paper_seconds: f64,
    /// Ticks of the time breakdown. Default 2000.
    pub breakdown_ticks: usize,
    /// Ticks per point of the paced-loop thread comparison. Default 300.
    pub paced_ticks: usize,
    /// Repeats of the 10 s episode. Default 5.
    pub episode_repeats: usize,
    /// The budget of the largest-N search, seconds. Default 0.85 ms.
    pub budget_s: f64,
    /// Worker threads of the multi-threaded runs (crossover search). Default 2.
    pub threads: usize,
    /// Whether to time the MuJoCo step and the closed-loop episode (needs the model and the
    /// scenario file). Default true.
    pub plant: bool,
    /// The network weights.
    pub weights: PathBuf,
    /// The MJCF model.
    pub model: PathBuf,
    /// The scenario of the episode benchmark (the paper's step, Fig. 4).
    pub scenario: PathBuf,
    /// Horizons (prediction steps of 2 ms) at which the linear MPC's tick is timed. Default
    /// 5, 10, 15, 20, 30 (10-60 ms).
    pub mpc_horizons: Vec<usize>,
}

impl Default for BenchSettings {
    fn default() -> Self {
        Self {
            rollouts: vec![50, 100, 200, 500, 1000, 2000, 5000, 10_000, 20_000],
            horizons: vec![1, 3, 5, 10, 20],
            min_ticks: 30,
            max_ticks: 3000,
            seconds_per_point: 0.25,
            seconds_per_search_point: 0.5,
            paper_min_ticks: 2000,
            paper_seconds: 1.0,
            breakdown_ticks: 2000,
            paced_ticks: 300,
            episode_repeats: 5,
            budget_s: BUDGET_S,
            threads: 2,
            plant: true,
            weights: PathBuf::from(experiment::DEFAULT_WEIGHTS),
            model: PathBuf::from(crate::plant::DEFAULT_MODEL),
            scenario: PathBuf::from("scenarios/step.toml"),
            mpc_horizons: vec![5, 10, 15, 20, 30],
        }
    }
}

/// The spread of a set of tick times, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TickStats {
    /// Ticks timed.
    pub ticks: usize,
    /// Mean tick time.
    pub mean_us: f64,
    /// Median tick time.
    pub median_us: f64,
    /// 99th percentile (linear interpolation).
    pub p99_us: f64,
    /// Largest tick time.
    pub max_us: f64,
    /// Ticks that hit the controller's deadline.
    pub timeouts: usize,
}

impl TickStats {
    /// Statistics of tick times given in seconds (sorted in place).
    pub fn from_seconds(samples: &mut [f64], timeouts: usize) -> Self {
        samples.sort_by(f64::total_cmp);
        let mean = samples.iter().sum::<f64>() / samples.len().max(1) as f64;
        Self {
            ticks: samples.len(),
            mean_us: mean * 1e6,
            median_us: quantile(samples, 0.5) * 1e6,
            p99_us: quantile(samples, 0.99) * 1e6,
            max_us: samples.last().copied().unwrap_or(f64::NAN) * 1e6,
            timeouts,
        }
    }
}

/// One grid point.
#[derive(Debug, Clone, Serialize)]
pub struct GridPoint {
    /// Rollouts N.
    pub rollouts: usize,
    /// Horizon T.
    pub horizon: usize,
    /// Threads the rollouts ran on.
    pub threads: usize,
    /// Tick times.
    pub tick: TickStats,
    /// N x T / median tick time.
    pub rollout_steps_per_s: f64,
}

/// The largest N that fits the budget at one horizon.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BudgetFit {
    /// Horizon T.
    pub horizon: usize,
    /// Threads evaluating the rollouts.
    pub threads: usize,
    /// Largest N whose p99 tick is within the budget (0 if not even the smallest tried).
    pub rollouts: usize,
    /// That N's p99 tick time, us.
    pub p99_us: f64,
}

/// Where one tick's time goes, mean microseconds per tick (from [`crate::control::mppi::TickPhases`]).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Breakdown {
    /// Rollouts N.
    pub rollouts: usize,
    /// Horizon T.
    pub horizon: usize,
    /// Gaussian perturbations.
    pub sampling_us: f64,
    /// Eq. (5).
    pub rollout_us: f64,
    /// The batch mapping q = f(psi) of every rollout state.
    pub mapping_us: f64,
    /// Eqs. (3) and (6).
    pub cost_us: f64,
    /// Eq. (4) and the update of u.
    pub weighting_us: f64,
    /// The rest: the actuator PD, the joint estimate, the shift, the clock.
    pub other_us: f64,
    /// The whole tick (with the phase clocks on, so slightly above the plain tick).
    pub total_us: f64,
}

/// The hardware floor: what the arithmetic of a tick would take at the core's peak rate.
#[derive(Debug, Clone, Serialize)]
pub struct HardwareFloor {
    /// Floating-point operations per rollout step (network, rollout, cost; a fused
    /// multiply-add counts 2).
    pub flops_per_rollout_step: f64,
    /// Of which the network.
    pub network_flops_per_point: f64,
    /// Peak double-precision rate of one core, GFLOP/s: clock x FMA units (2) x vector
    /// lanes x 2.
    pub peak_gflops: f64,
    /// The clock used, MHz (from /proc/cpuinfo; a virtual machine may report the nominal one).
    pub clock_mhz: f64,
    /// Double-precision lanes of the widest vector unit used (8 for AVX-512, 4 for AVX2).
    pub vector_lanes: usize,
    /// The floor at the paper's setting (N = 200, T = 3), us, every operation in f64.
    pub paper_setting_floor_us: f64,
    /// The measured median over the floor at the paper's setting.
    pub paper_setting_over_floor: f64,
    /// Peak single-precision rate, GFLOP/s (twice the lanes).
    pub peak_gflops_f32: f64,
    /// The floor as the tick computes: the network in f32, the rest in f64, us.
    pub paper_setting_floor_f32_us: f64,
    /// The measured median over that floor.
    pub paper_setting_over_floor_f32: f64,
    /// Each phase against its own floor.
    pub phases: Vec<PhaseFloor>,
}

/// One network inference.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct NetworkTimes {
    /// q = f(psi) at one point, ns.
    pub single_ns: f64,
    /// q and dq/dpsi at one point, ns.
    pub single_with_jacobian_ns: f64,
    /// The batch of the paper's tick (600 points), ns per point.
    pub batch_600_ns_per_point: f64,
    /// A batch of 60,000 points, ns per point.
    pub batch_60000_ns_per_point: f64,
}

/// One whole closed-loop episode on the MuJoCo plant.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EpisodeTimes {
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall time of the fastest, the median and the slowest of the repeats, s.
    pub wall_s_min: f64,
    /// Median.
    pub wall_s_median: f64,
    /// Slowest.
    pub wall_s_max: f64,
    /// Repeats.
    pub repeats: usize,
}

/// One-thread and multi-thread ticks at one N (T = 3).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ThreadPoint {
    /// Rollouts N.
    pub rollouts: usize,
    /// Median tick on one thread, us.
    pub one_thread_median_us: f64,
    /// Median tick on `threads` threads, us.
    pub threads_median_us: f64,
}

/// Where more threads start to pay.
#[derive(Debug, Clone, Serialize)]
pub struct ThreadCrossover {
    /// Threads of the multi-threaded runs.
    pub threads: usize,
    /// Horizon T of the comparison.
    pub horizon: usize,
    /// The comparison, by N.
    pub points: Vec<ThreadPoint>,
    /// The smallest N from which the threaded tick is faster at every larger N measured;
    /// `None` if it never is.
    pub crossover_rollouts: Option<usize>,
    /// The same comparison in a loop paced at 1 kHz ([`time_paced_ticks`]): the worker parks
    /// between ticks and is woken each time.
    pub paced_points: Vec<ThreadPoint>,
    /// The paced loop's crossover.
    pub paced_crossover_rollouts: Option<usize>,
}

/// The linear MPC's tick at one horizon (Clarabel, default settings otherwise).
#[derive(Debug, Clone, Serialize)]
pub struct MpcPoint {
    /// Prediction steps H.
    pub horizon: usize,
    /// Their length, s.
    pub step_s: f64,
    /// The tick.
    pub tick: TickStats,
}

/// Everything `ankle-mppi bench` measures (written as `bench.json`).
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// /proc/cpuinfo "model name".
    pub cpu_model: String,
    /// Logical CPUs visible to the process.
    pub cpus: usize,
    /// The network's batch kernel on this CPU.
    pub network_kernel: String,
    /// The tick budget of the search, us.
    pub budget_us: f64,
    /// Median tick at the paper's setting (N = 200, T = 3, network mapping, one thread), us.
    pub paper_setting_median_us: f64,
    /// Its 99th percentile, us.
    pub paper_setting_p99_us: f64,
    /// Its largest tick, us.
    pub paper_setting_max_us: f64,
    /// The paper's setting in full.
    pub paper_setting: TickStats,
    /// The actuator-model tick ([`actuator_setting`]: N = 200, T = 10 steps of 2 ms, the
    /// actuator loop with a 2-tick dead time, network mapping, one thread).
    pub actuator_setting: TickStats,
    /// Largest N with T = 3 whose p99 tick fits the budget on one thread.
    pub max_rollouts_t3_within_budget: usize,
    /// The largest N within the budget for every horizon of the grid (one thread).
    pub max_rollouts_within_budget: Vec<BudgetFit>,
    /// The grid (one thread).
    pub grid: Vec<GridPoint>,
    /// The paper setting's time breakdown.
    pub breakdown: Breakdown,
    /// The hardware floor.
    pub hardware_floor: HardwareFloor,
    /// One thread against several.
    pub threads: ThreadCrossover,
    /// Network inference.
    pub network: NetworkTimes,
    /// One MuJoCo step, us (mean of a run of 5,000 steps, median of 5 runs).
    pub mujoco_step_us: Option<f64>,
    /// One 10 s episode.
    pub episode: Option<EpisodeTimes>,
    /// The linear MPC's tick per horizon ([`crate::control::mpc`]), at MPPI's inputs.
    pub mpc: Vec<MpcPoint>,
    /// The longest MPC horizon (steps) whose p99 tick fits the budget; 0 if none.
    pub mpc_max_horizon_within_budget: usize,
    /// Wall time of the whole benchmark, s.
    pub bench_seconds: f64,
}

/// The actuator-model setting the bench times: N = 200, T = 10 rollout steps of 2 ms (a 20 ms
/// horizon), the actuator loop of a robot like the `hardware` profile (a 2-tick dead time, a
/// 300 Hz torque lag, Coulomb friction, a load, the torque-speed line), the rollouts from the
/// predicted state.
pub fn actuator_setting() -> MppiSettings {
    use crate::control::mppi::{ActuatorModel, RolloutModel, RolloutOrigin};
    use crate::plant::spec::Pair;
    MppiSettings {
        horizon: 10,
        rollout_dt_s: Some(0.002),
        rollout_model: RolloutModel::Actuator,
        rollout_origin: RolloutOrigin::Predicted,
        temperature: 1.0,
        kp: 300.0,
        kd: 4.0,
        model: ActuatorModel {
            inertia_kgm2: Pair::both(0.0355),
            coulomb_nm: Pair::both(0.55),
            load_nm: Pair([-0.135, -0.135]),
            load_slope_left: Pair([0.55, 0.0]),
            load_slope_right: Pair([0.0, 0.55]),
            delay_ticks: 2,
            bandwidth_hz: Some(300.0),
            no_load_speed_rad_s: Some(25.0),
            ..ActuatorModel::default()
        },
        ..MppiSettings::default()
    }
}

/// Runs every measurement; `progress` gets one line per finished part.
///
/// # Errors
/// A missing or corrupt weights file, model or scenario.
pub fn run(
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<BenchReport> {
    let start = Instant::now();
    let network =
        MappingNetwork::load(&settings.weights)?.with_batch_precision(MPPI_BATCH_PRECISION);
    let network_kernel = network.kernel_name().to_string();
    let network_times = network_times(&network);
    progress(&format!(
        "network: single {:.1} ns, batch of 600 {:.2} ns/point",
        network_times.single_ns, network_times.batch_600_ns_per_point
    ));
    let (flops, network_flops) = flops_per_rollout_step(network.architecture());
    let architecture = network.architecture().to_vec();
    let mapping: Arc<dyn Mapping> = Arc::new(network);

    let paper = MppiSettings::default();
    // The paper's and the actuator model's ticks are measured alike, longer than a grid point.
    let long = BenchSettings {
        min_ticks: settings.paper_min_ticks,
        seconds_per_point: settings.paper_seconds,
        max_ticks: 20_000,
        ..settings.clone()
    };
    let paper_setting = tick_stats_for(&mapping, paper.clone(), &long);
    progress(&format!(
        "paper setting N 200, T 3: median {:.1} us, p99 {:.1} us, max {:.1} us",
        paper_setting.median_us, paper_setting.p99_us, paper_setting.max_us
    ));
    let actuator_setting = tick_stats_for(&mapping, actuator_setting(), &long);
    progress(&format!(
        "actuator model N 200, T 10 x 2 ms: median {:.1} us, p99 {:.1} us, max {:.1} us",
        actuator_setting.median_us, actuator_setting.p99_us, actuator_setting.max_us
    ));
    let breakdown = breakdown(&mapping, paper.clone(), settings.breakdown_ticks);

    let grid = measure_grid(&mapping, settings, progress);

    let fits = measure_budget_fits(&mapping, settings, progress);
    let max_rollouts_t3_within_budget = fits
        .iter()
        .find(|f| f.horizon == 3 && f.threads == 1)
        .map_or(0, |f| f.rollouts);

    let threads = measure_threads(&mapping, settings, progress);

    let hardware_floor = hardware_floor(
        (flops, network_flops),
        &paper,
        &paper_setting,
        &breakdown,
        &architecture,
    );

    let mpc = measure_mpc(&mapping, settings, progress);
    let mpc_max_horizon_within_budget = mpc
        .iter()
        .filter(|p| p.tick.p99_us <= settings.budget_s * 1e6)
        .map(|p| p.horizon)
        .max()
        .unwrap_or(0);

    let (mujoco_step_us, episode) = if settings.plant {
        let step = mujoco_step_us(&settings.model)?;
        let episode = episode_times(settings, settings.episode_repeats)?;
        progress(&format!(
            "MuJoCo step {step:.2} us; 10 s episode {:.3} s (median of {})",
            episode.wall_s_median, episode.repeats
        ));
        (Some(step), Some(episode))
    } else {
        (None, None)
    };

    Ok(BenchReport {
        cpu_model: cpu_model(),
        cpus: std::thread::available_parallelism().map_or(1, usize::from),
        network_kernel,
        budget_us: settings.budget_s * 1e6,
        paper_setting_median_us: paper_setting.median_us,
        paper_setting_p99_us: paper_setting.p99_us,
        paper_setting_max_us: paper_setting.max_us,
        paper_setting,
        actuator_setting,
        max_rollouts_t3_within_budget,
        max_rollouts_within_budget: fits,
        grid,
        breakdown,
        hardware_floor,
        threads,
        network: network_times,
        mujoco_step_us,
        episode,
        mpc,
        mpc_max_horizon_within_budget,
        bench_seconds: start.elapsed().as_secs_f64(),
    })
}

/// The tick over the grid of N and T, one thread.
fn measure_grid(
    mapping: &Arc<dyn Mapping>,
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> Vec<GridPoint> {
    let mut grid = Vec::new();
    for &horizon in &settings.horizons {
        for &rollouts in &settings.rollouts {
            let tick = tick_stats_for(mapping, grid_settings(rollouts, horizon, 1), settings);
            grid.push(GridPoint {
                rollouts,
                horizon,
                threads: 1,
                tick,
                rollout_steps_per_s: (rollouts * horizon) as f64 / (tick.median_us * 1e-6),
            });
        }
        progress(&format!("grid T {horizon} done"));
    }
    grid
}

/// The largest N within the budget at p99, per horizon and thread count (bisection).
fn measure_budget_fits(
    mapping: &Arc<dyn Mapping>,
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> Vec<BudgetFit> {
    let mut fits = Vec::new();
    let mut thread_counts = vec![1];
    if settings.threads > 1 {
        thread_counts.push(settings.threads);
    }
    for &threads in &thread_counts {
        for &horizon in &settings.horizons {
            let hi = settings.rollouts.iter().copied().max().unwrap_or(1);
            let mut p99 = std::collections::BTreeMap::new();
            let search = BenchSettings {
                seconds_per_point: settings.seconds_per_search_point,
                ..settings.clone()
            };
            // A point over the budget is measured once more and the lower p99 kept: on a
            // shared machine one burst of preemption inside a point's 0.5 s otherwise ends the
            // bisection below N that fit on every other measurement (the grid's p99 at N =
            // 10,000, T = 3 was 0.61-0.64 ms in three runs while the search stopped at 7,600).
            let rollouts = largest_within_budget(settings.budget_s, 10, hi, |n| {
                let measure =
                    || tick_stats_for(mapping, grid_settings(n, horizon, threads), &search).p99_us;
                let mut p99_us = measure();
                if p99_us * 1e-6 > settings.budget_s {
                    p99_us = p99_us.min(measure());
                }
                p99.insert(n, p99_us);
                p99_us * 1e-6
            });
            fits.push(BudgetFit {
                horizon,
                threads,
                rollouts,
                p99_us: p99.get(&rollouts).copied().unwrap_or(f64::NAN),
            });
            progress(&format!(
                "T {horizon}, {threads} thread(s): largest N within {:.0} us at p99: {rollouts}",
                settings.budget_s * 1e6
            ));
        }
    }
    fits
}

/// One thread against several, free-running and in the paced loop, and where several pay.
fn measure_threads(
    mapping: &Arc<dyn Mapping>,
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> ThreadCrossover {
    let mut thread_points = Vec::new();
    for &rollouts in &settings.rollouts {
        let one = tick_stats_for(mapping, grid_settings(rollouts, 3, 1), settings);
        let many = tick_stats_for(
            mapping,
            grid_settings(rollouts, 3, settings.threads),
            settings,
        );
        thread_points.push(ThreadPoint {
            rollouts,
            one_thread_median_us: one.median_us,
            threads_median_us: many.median_us,
        });
    }
    // In the paced loop: N up to what one thread fits in a 1 ms slot, 300 ticks each.
    let mut paced_points = Vec::new();
    for &rollouts in settings.rollouts.iter().filter(|&&n| n <= 10_000) {
        let stats = |threads: usize| {
            let mut mppi = Mppi::new(grid_settings(rollouts, 3, threads), Arc::clone(mapping))
                .expect("valid benchmark settings");
            time_paced_ticks(&mut mppi, settings.paced_ticks, 1e-3).median_us
        };
        paced_points.push(ThreadPoint {
            rollouts,
            one_thread_median_us: stats(1),
            threads_median_us: stats(settings.threads),
        });
    }
    let crossover = ThreadCrossover {
        threads: settings.threads,
        horizon: 3,
        crossover_rollouts: crossover(&thread_points),
        points: thread_points,
        paced_crossover_rollouts: crossover(&paced_points),
        paced_points,
    };
    progress(&match crossover.crossover_rollouts {
        Some(n) => format!("{} threads pay from N = {n}", settings.threads),
        None => format!("{} threads never pay on the grid", settings.threads),
    });
    crossover
}

/// The paper setting's tick against this CPU's peak: flops per rollout step (all, and the
/// network's), the paper setting, its phases.
fn hardware_floor(
    (flops, network_flops): (f64, f64),
    paper: &MppiSettings,
    paper_setting: &TickStats,
    breakdown: &Breakdown,
    architecture: &[usize],
) -> HardwareFloor {
    let vector_lanes = vector_lanes();
    let clock_mhz = cpuinfo_field("cpu MHz")
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::NAN);
    let peak_gflops = clock_mhz * 1e-3 * 2.0 * vector_lanes as f64 * 2.0;
    let paper_setting_floor_us = flops * 600.0 / (peak_gflops * 1e9) * 1e6;
    let paper_setting_floor_f32_us =
        (network_flops / (2.0 * peak_gflops) + (flops - network_flops) / peak_gflops) * 600.0 / 1e9
            * 1e6;
    // Mirrored pairs draw one normal per input of every other rollout.
    let normals = match paper.sampling {
        crate::control::mppi::Sampling::Antithetic => paper.rollouts.div_ceil(2),
        _ => paper.rollouts,
    } * paper.horizon
        * 2;
    HardwareFloor {
        flops_per_rollout_step: flops,
        network_flops_per_point: network_flops,
        peak_gflops,
        clock_mhz,
        vector_lanes,
        paper_setting_floor_us,
        paper_setting_over_floor: paper_setting.median_us / paper_setting_floor_us,
        peak_gflops_f32: 2.0 * peak_gflops,
        paper_setting_floor_f32_us,
        paper_setting_over_floor_f32: paper_setting.median_us / paper_setting_floor_f32_us,
        phases: phase_floors(breakdown, architecture, normals, clock_mhz, vector_lanes),
    }
}

/// The linear MPC's tick per horizon.
fn measure_mpc(
    mapping: &Arc<dyn Mapping>,
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> Vec<MpcPoint> {
    let mut mpc = Vec::new();
    for &horizon in &settings.mpc_horizons {
        let s = crate::control::mpc::MpcSettings {
            horizon,
            ..Default::default()
        };
        let step_s = s.step_s;
        let mut c = crate::control::mpc::Mpc::new(s, Arc::clone(mapping));
        let tick = time_controller_ticks(
            &mut c,
            settings.min_ticks,
            settings.max_ticks,
            settings.seconds_per_point,
        );
        progress(&format!(
            "linear MPC H {horizon} ({:.0} ms): median {:.1} us, p99 {:.1} us, max {:.1} us",
            horizon as f64 * step_s * 1e3,
            tick.median_us,
            tick.p99_us,
            tick.max_us
        ));
        mpc.push(MpcPoint {
            horizon,
            step_s,
            tick,
        });
    }
    mpc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_finds_the_largest_fitting_n_of_a_linear_cost() {
        // 1 us per rollout plus 5 us: the budget of 850 us fits N = 845.
        let time = |n: usize| (5.0 + n as f64) * 1e-6;
        let n = largest_within_budget(850e-6, 10, 20_000, time);
        // Bisection stops within 2% below the true answer.
        assert!(n <= 845 && n as f64 >= 845.0 * 0.98, "{n}");
        assert_eq!(largest_within_budget(850e-6, 10, 500, time), 500, "capped");
        assert_eq!(largest_within_budget(1e-6, 10, 500, time), 0, "none fits");
    }

    #[test]
    fn the_search_is_monotone_in_the_budget() {
        let time = |n: usize| 3e-6 + 0.13e-6 * n as f64 + 1e-12 * (n * n) as f64;
        let mut last = 0;
        for k in 1..60 {
            let budget = k as f64 * 50e-6;
            let n = largest_within_budget(budget, 10, 20_000, time);
            assert!(n >= last, "budget {budget}: {n} < {last}");
            assert!(n == 0 || time(n) <= budget);
            last = n;
        }
    }

    #[test]
    fn crossover_is_the_start_of_the_last_winning_run() {
        let p = |rollouts, one, many| ThreadPoint {
            rollouts,
            one_thread_median_us: one,
            threads_median_us: many,
        };
        let points = [
            p(200, 20.0, 30.0),
            p(1000, 100.0, 90.0),
            p(500, 50.0, 55.0),
            p(5000, 500.0, 300.0),
        ];
        assert_eq!(crossover(&points), Some(1000));
        assert_eq!(crossover(&points[..1]), None);
    }

    #[test]
    fn stats_of_known_samples() {
        let mut s: Vec<f64> = (1..=101).map(|i| i as f64 * 1e-6).collect();
        s.reverse();
        let t = TickStats::from_seconds(&mut s, 2);
        assert_eq!(t.ticks, 101);
        // 1e-9 us: the scaling of exact integers by 1e-6 and back.
        assert!((t.median_us - 51.0).abs() < 1e-9);
        assert!((t.p99_us - 100.0).abs() < 1e-9);
        assert!((t.max_us - 101.0).abs() < 1e-9);
        assert_eq!(t.timeouts, 2);
    }

    #[test]
    fn each_phase_is_held_against_its_own_floor() {
        let b = Breakdown {
            rollouts: 200,
            horizon: 3,
            sampling_us: 3.0,
            rollout_us: 1.0,
            mapping_us: 8.0,
            cost_us: 3.0,
            weighting_us: 2.0,
            other_us: 0.5,
            total_us: 17.5,
        };
        // 1000 MHz, 8 f64 lanes, 2 FMA units: 32e9 f64 and 64e9 f32 operations a second
        // (an FMA is two), 16e9 integer ones.
        let f = phase_floors(&b, &[2, 32, 16, 2], 600, 1000.0, 8);
        let get = |name: &str| f.iter().find(|p| p.phase == name).unwrap();
        let mapping = get("mapping");
        assert_eq!(mapping.precision, "f32");
        // 600 points x 1264 operations / 64e9 per s.
        assert!((mapping.floor_us - 600.0 * 1264.0 / 64e9 * 1e6).abs() < 1e-12);
        assert!((mapping.ratio - 8.0 / mapping.floor_us).abs() < 1e-12);
        let rollout = get("rollout");
        assert!((rollout.floor_us - 600.0 * 4.0 / 32e9 * 1e6).abs() < 1e-12);
        let sampling = get("sampling");
        // 300 pairs x 103 lane operations.
        assert!((sampling.operations - 300.0 * 103.0).abs() < 1e-12);
        assert!((sampling.floor_us - 300.0 * 103.0 / 16e9 * 1e6).abs() < 1e-12);
        assert!((get("weighting").operations - 200.0 * 53.0).abs() < 1e-12);
        assert_eq!(f.len(), 5);
    }

    #[test]
    fn flops_of_the_paper_network() {
        let (total, network) = flops_per_rollout_step(&[2, 32, 16, 2]);
        // 2 (2*32 + 32*16 + 16*2) multiply-adds + 48 ReLUs.
        assert_eq!(network, 1264.0);
        assert!(total > network);
    }
}
