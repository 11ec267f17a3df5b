//! `ankle-mppi bench`: how fast one MPPI tick is, how it scales in N and T, and how that
//! compares with the 1 kHz budget and with the hardware.
//!
//! The measurements (the criterion benchmarks in `benches/` time the same code paths):
//!
//! - one MPPI tick with the committed network mapping at the paper's setting (N = 200,
//!   T = 3, its 0.85 ms deadline), and over a grid of N and T with the deadline off, so that
//!   every rollout is evaluated: median, p99 and largest tick time, rollout-steps per second;
//! - for each T, the largest N whose p99 tick fits the 0.85 ms budget (a doubling then
//!   bisecting search, [`largest_within_budget`]);
//! - where the time of a tick goes (sampling, rollout, mapping, cost, weighting) and the
//!   hardware floor: floating-point operations per rollout step times N x T over the core's
//!   peak rate;
//! - one network inference, single point and batched; one MuJoCo step; one whole 10 s
//!   closed-loop episode (MPPI at the paper's setting on the MuJoCo plant).
//!
//! Every tick time is wall time from [`std::time::Instant`] on a machine that may be shared:
//! the report names the CPU and gives the spread (median, p99, max), never one number.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use nalgebra::Vector2;
use serde::Serialize;

use crate::control::mppi::{Mppi, MppiSettings, TickPhases};
use crate::control::{Controller, JointLimits, JointReference, Measurement};
use crate::mapping::Mapping;
use crate::mapping::network::{MPPI_BATCH_PRECISION, MappingNetwork};
use crate::math::stats::quantile;
use crate::plant::Plant;
use crate::report::output::write_json_atomic;
use crate::report::plot::{
    self, Figure, LegendPosition, LineStyle, Marker, Panel, RefLine, Series,
};
use crate::sim::episode::{Pacing, run_episode};
use crate::sim::experiment;
use crate::sim::scenario::Scenario;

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
            episode_repeats: 5,
            budget_s: BUDGET_S,
            threads: 2,
            plant: true,
            weights: PathBuf::from(experiment::DEFAULT_WEIGHTS),
            model: PathBuf::from(crate::plant::DEFAULT_MODEL),
            scenario: PathBuf::from("scenarios/step.toml"),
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
    /// Largest N whose p99 tick is within the budget (0 if not even the smallest tried).
    pub rollouts: usize,
    /// That N's p99 tick time, us.
    pub p99_us: f64,
}

/// Where one tick's time goes, mean microseconds per tick (from [`TickPhases`]).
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
#[derive(Debug, Clone, Copy, Serialize)]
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
    /// The floor at the paper's setting (N = 200, T = 3), us.
    pub paper_setting_floor_us: f64,
    /// The measured median over the floor at the paper's setting.
    pub paper_setting_over_floor: f64,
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
    /// Wall time of the whole benchmark, s.
    pub bench_seconds: f64,
}

/// The CPU's model name from /proc/cpuinfo, or "unknown".
pub fn cpu_model() -> String {
    cpuinfo_field("model name").unwrap_or_else(|| "unknown".to_string())
}

fn cpuinfo_field(name: &str) -> Option<String> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(k, _)| k.trim() == name)
        .map(|(_, v)| v.trim().to_string())
}

/// Double-precision lanes of the widest vector unit the network kernel uses here.
fn vector_lanes() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return 8;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return 4;
        }
    }
    2
}

/// Floating-point operations per rollout step: the network's multiply-adds (2 each) and
/// ReLUs, Eq. (5)'s two updates, Eqs. (3) and (6)'s terms.
fn flops_per_rollout_step(architecture: &[usize]) -> (f64, f64) {
    let mut network = 0.0;
    for l in 0..architecture.len() - 1 {
        let (n_in, n_out) = (architecture[l], architecture[l + 1]);
        network += (2 * n_in * n_out) as f64;
        if l + 2 < architecture.len() {
            network += n_out as f64; // ReLU
        }
    }
    // Rollout: psi += (u + du) dt, two actuators: 4. Cost: the error and its square (6),
    // the limit test (4), the control terms (2 x 6), the sum (1).
    let other = 4.0 + 6.0 + 4.0 + 12.0 + 1.0;
    (network + other, network)
}

/// The largest N in `lo..=hi` with `p99_s(N) <= budget_s`, assuming `p99_s` grows with N:
/// doubling from `lo` until the budget is exceeded, then bisecting to within 2% (or 1
/// rollout). Returns 0 if `lo` itself does not fit.
pub fn largest_within_budget(
    budget_s: f64,
    lo: usize,
    hi: usize,
    mut p99_s: impl FnMut(usize) -> f64,
) -> usize {
    let lo = lo.max(1);
    if p99_s(lo) > budget_s {
        return 0;
    }
    let mut good = lo;
    let mut bad = None;
    while bad.is_none() && good < hi {
        let next = (good * 2).min(hi);
        if p99_s(next) <= budget_s {
            good = next;
        } else {
            bad = Some(next);
        }
    }
    let Some(mut bad) = bad else {
        return good;
    };
    while bad - good > (good / 50).max(1) {
        let mid = good + (bad - good) / 2;
        if p99_s(mid) <= budget_s {
            good = mid;
        } else {
            bad = mid;
        }
    }
    good
}

/// The smallest N of `points` from which `threads_median_us < one_thread_median_us` holds for
/// it and every larger N.
pub fn crossover(points: &[ThreadPoint]) -> Option<usize> {
    let mut sorted = points.to_vec();
    sorted.sort_by_key(|p| p.rollouts);
    let mut answer = None;
    for p in sorted.iter().rev() {
        if p.threads_median_us < p.one_thread_median_us {
            answer = Some(p.rollouts);
        } else {
            break;
        }
    }
    answer
}

/// The measurement at which every benchmark tick runs (here and in `benches/mppi.rs`): near
/// the ankle's neutral pose, a 0.2 rad step in both joints ahead, the paper's limit test on.
pub fn tick_inputs() -> (Measurement, JointReference, JointLimits) {
    let m = Measurement {
        psi: Vector2::new(0.05, -0.02),
        psi_dot: Vector2::new(0.3, 0.1),
    };
    let r = JointReference {
        q: Vector2::new(0.2, 0.1),
        q_dot: Vector2::zeros(),
    };
    let limits =
        JointLimits::new(Vector2::new(-0.5, -0.3), Vector2::new(0.4, 0.3)).expect("valid limits");
    (m, r, limits)
}

/// MPPI at the paper's setting with `rollouts`, `horizon`, `threads` (used at every N) and no
/// deadline.
pub fn grid_settings(rollouts: usize, horizon: usize, threads: usize) -> MppiSettings {
    MppiSettings {
        rollouts,
        horizon,
        threads,
        parallel_min_rollouts: 1,
        deadline_s: f64::INFINITY,
        ..MppiSettings::default()
    }
}

/// Times ticks of `mppi` at the benchmark's inputs: 10 warm-up ticks, then at least
/// `min_ticks` and at most `max_ticks`, stopping after `seconds` of wall time.
pub fn time_ticks(mppi: &mut Mppi, min_ticks: usize, max_ticks: usize, seconds: f64) -> TickStats {
    let (m, r, limits) = tick_inputs();
    mppi.reset(&m);
    for _ in 0..10 {
        std::hint::black_box(mppi.tick(&m, &r, Some(&limits)));
    }
    let mut samples = Vec::with_capacity(max_ticks);
    let mut timeouts = 0;
    let start = Instant::now();
    while samples.len() < max_ticks
        && (samples.len() < min_ticks || start.elapsed().as_secs_f64() < seconds)
    {
        let t0 = Instant::now();
        let (command, status) = mppi.tick(&m, &r, Some(&limits));
        samples.push(t0.elapsed().as_secs_f64());
        std::hint::black_box(command);
        timeouts += usize::from(status.timed_out);
    }
    TickStats::from_seconds(&mut samples, timeouts)
}

fn tick_stats_for(
    mapping: &Arc<dyn Mapping>,
    settings: MppiSettings,
    bench: &BenchSettings,
) -> TickStats {
    let mut mppi = Mppi::new(settings, Arc::clone(mapping)).expect("valid benchmark settings");
    time_ticks(
        &mut mppi,
        bench.min_ticks,
        bench.max_ticks,
        bench.seconds_per_point,
    )
}

/// The mean phase times of `ticks` ticks at the paper's setting.
fn breakdown(mapping: &Arc<dyn Mapping>, settings: MppiSettings, ticks: usize) -> Breakdown {
    let (rollouts, horizon) = (settings.rollouts, settings.horizon);
    let mut mppi = Mppi::new(settings, Arc::clone(mapping)).expect("valid benchmark settings");
    let (m, r, limits) = tick_inputs();
    mppi.reset(&m);
    mppi.set_profiling(true);
    let mut sum = TickPhases::default();
    let mut total = 0.0;
    for k in 0..ticks + 10 {
        let (_, status) = mppi.tick(&m, &r, Some(&limits));
        if k >= 10 {
            sum.add(mppi.last_phases());
            total += status.compute_s;
        }
    }
    let per = |s: f64| s / ticks as f64 * 1e6;
    let total_us = per(total);
    let phases = [
        per(sum.sampling_s),
        per(sum.rollout_s),
        per(sum.mapping_s),
        per(sum.cost_s),
        per(sum.weighting_s),
    ];
    Breakdown {
        rollouts,
        horizon,
        sampling_us: phases[0],
        rollout_us: phases[1],
        mapping_us: phases[2],
        cost_us: phases[3],
        weighting_us: phases[4],
        other_us: (total_us - phases.iter().sum::<f64>()).max(0.0),
        total_us,
    }
}

/// Median over `repeats` of the mean time per call of `f` run `calls` times, ns.
fn per_call_ns(repeats: usize, calls: usize, mut f: impl FnMut()) -> f64 {
    let mut samples: Vec<f64> = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..calls {
                f();
            }
            t0.elapsed().as_secs_f64() / calls as f64 * 1e9
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    quantile(&samples, 0.5)
}

fn network_times(network: &MappingNetwork) -> NetworkTimes {
    use std::hint::black_box;
    let psi = Vector2::new(0.05, -0.02);
    let single_ns = per_call_ns(9, 20_000, || {
        black_box(network.forward(black_box(psi)));
    });
    let single_with_jacobian_ns = per_call_ns(9, 20_000, || {
        black_box(network.forward_with_jacobian(black_box(psi)));
    });
    let batch = |n: usize, calls: usize| {
        let left: Vec<f64> = (0..n).map(|i| 0.05 + 1e-5 * (i % 97) as f64).collect();
        let right: Vec<f64> = (0..n).map(|i| -0.02 - 1e-5 * (i % 89) as f64).collect();
        let (mut pitch, mut roll) = (vec![0.0; n], vec![0.0; n]);
        per_call_ns(9, calls, || {
            network.forward_batch(black_box(&left), &right, &mut pitch, &mut roll);
            black_box(&pitch);
        }) / n as f64
    };
    NetworkTimes {
        single_ns,
        single_with_jacobian_ns,
        batch_600_ns_per_point: batch(600, 200),
        batch_60000_ns_per_point: batch(60_000, 3),
    }
}

fn mujoco_step_us(model: &Path) -> anyhow::Result<f64> {
    let mut plant = Plant::load(model)?;
    let mut runs = Vec::new();
    for _ in 0..5 {
        plant.reset();
        plant.set_torque(Vector2::new(1.0, -1.0));
        let t0 = Instant::now();
        for _ in 0..5000 {
            plant.step()?;
        }
        runs.push(t0.elapsed().as_secs_f64() / 5000.0 * 1e6);
    }
    runs.sort_by(f64::total_cmp);
    Ok(quantile(&runs, 0.5))
}

fn episode_times(settings: &BenchSettings, repeats: usize) -> anyhow::Result<EpisodeTimes> {
    let (mut scenario, reference) = Scenario::load(&settings.scenario)?;
    scenario.duration_s = 10.0;
    let mut plant = Plant::load(&settings.model)?;
    let geometry = crate::plant::kinematics::AnkleGeometry::from_model(plant.model())?;
    let mapping = experiment::load_mapping(
        crate::sim::scenario::MappingKind::Network,
        Some(&settings.weights),
        &geometry,
    )?;
    let mut walls = Vec::new();
    for _ in 0..repeats {
        let mut mppi = experiment::build_controller(
            crate::sim::scenario::ControllerKind::Mppi,
            &scenario,
            Arc::clone(&mapping),
        )?;
        let t0 = Instant::now();
        run_episode(
            &mut plant,
            mppi.as_mut(),
            &reference,
            scenario.limits.as_ref(),
            scenario.duration_s,
            Pacing::AsFastAsPossible,
        )?;
        walls.push(t0.elapsed().as_secs_f64());
    }
    walls.sort_by(f64::total_cmp);
    Ok(EpisodeTimes {
        simulated_s: scenario.duration_s,
        wall_s_min: walls[0],
        wall_s_median: quantile(&walls, 0.5),
        wall_s_max: walls[walls.len() - 1],
        repeats,
    })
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
    let mapping: Arc<dyn Mapping> = Arc::new(network);

    let paper = MppiSettings::default();
    let paper_setting = tick_stats_for(
        &mapping,
        paper.clone(),
        &BenchSettings {
            min_ticks: settings.paper_min_ticks,
            seconds_per_point: settings.paper_seconds,
            max_ticks: 20_000,
            ..settings.clone()
        },
    );
    progress(&format!(
        "paper setting N 200, T 3: median {:.1} us, p99 {:.1} us, max {:.1} us",
        paper_setting.median_us, paper_setting.p99_us, paper_setting.max_us
    ));
    let breakdown = breakdown(&mapping, paper.clone(), settings.breakdown_ticks);

    let mut grid = Vec::new();
    for &horizon in &settings.horizons {
        for &rollouts in &settings.rollouts {
            let tick = tick_stats_for(&mapping, grid_settings(rollouts, horizon, 1), settings);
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

    let mut fits = Vec::new();
    for &horizon in &settings.horizons {
        let hi = settings.rollouts.iter().copied().max().unwrap_or(1);
        let mut p99 = std::collections::BTreeMap::new();
        let search = BenchSettings {
            seconds_per_point: settings.seconds_per_search_point,
            ..settings.clone()
        };
        let rollouts = largest_within_budget(settings.budget_s, 10, hi, |n| {
            let stats = tick_stats_for(&mapping, grid_settings(n, horizon, 1), &search);
            p99.insert(n, stats.p99_us);
            stats.p99_us * 1e-6
        });
        fits.push(BudgetFit {
            horizon,
            rollouts,
            p99_us: p99.get(&rollouts).copied().unwrap_or(f64::NAN),
        });
        progress(&format!(
            "T {horizon}: largest N within {:.0} us at p99: {rollouts}",
            settings.budget_s * 1e6
        ));
    }
    let max_rollouts_t3_within_budget = fits
        .iter()
        .find(|f| f.horizon == 3)
        .map_or(0, |f| f.rollouts);

    let mut thread_points = Vec::new();
    for &rollouts in &settings.rollouts {
        let one = tick_stats_for(&mapping, grid_settings(rollouts, 3, 1), settings);
        let many = tick_stats_for(
            &mapping,
            grid_settings(rollouts, 3, settings.threads),
            settings,
        );
        thread_points.push(ThreadPoint {
            rollouts,
            one_thread_median_us: one.median_us,
            threads_median_us: many.median_us,
        });
    }
    let threads = ThreadCrossover {
        threads: settings.threads,
        horizon: 3,
        crossover_rollouts: crossover(&thread_points),
        points: thread_points,
    };
    progress(&format!(
        "{} threads pay from N = {:?}",
        settings.threads, threads.crossover_rollouts
    ));

    let vector_lanes = vector_lanes();
    let clock_mhz = cpuinfo_field("cpu MHz")
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::NAN);
    let peak_gflops = clock_mhz * 1e-3 * 2.0 * vector_lanes as f64 * 2.0;
    let paper_setting_floor_us = flops * 600.0 / (peak_gflops * 1e9) * 1e6;
    let hardware_floor = HardwareFloor {
        flops_per_rollout_step: flops,
        network_flops_per_point: network_flops,
        peak_gflops,
        clock_mhz,
        vector_lanes,
        paper_setting_floor_us,
        paper_setting_over_floor: paper_setting.median_us / paper_setting_floor_us,
    };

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
        max_rollouts_t3_within_budget,
        max_rollouts_within_budget: fits,
        grid,
        breakdown,
        hardware_floor,
        threads,
        network: network_times,
        mujoco_step_us,
        episode,
        bench_seconds: start.elapsed().as_secs_f64(),
    })
}

/// The report as a plain-text table for the terminal.
pub fn table(report: &BenchReport) -> String {
    let mut s = format!(
        "CPU: {} ({} logical CPUs, network kernel {})\n\n",
        report.cpu_model, report.cpus, report.network_kernel
    );
    let p = &report.paper_setting;
    s.push_str(&format!(
        "paper setting (N 200, T 3, network, 1 thread): median {:.1} us, p99 {:.1} us, max {:.1} us ({} ticks, {} timeouts)\n\n",
        p.median_us, p.p99_us, p.max_us, p.ticks, p.timeouts
    ));
    s.push_str(&format!(
        "{:>6} {:>3} {:>11} {:>11} {:>11} {:>15}\n",
        "N", "T", "median_us", "p99_us", "max_us", "steps_per_s"
    ));
    for g in &report.grid {
        s.push_str(&format!(
            "{:>6} {:>3} {:>11.1} {:>11.1} {:>11.1} {:>15.3e}\n",
            g.rollouts,
            g.horizon,
            g.tick.median_us,
            g.tick.p99_us,
            g.tick.max_us,
            g.rollout_steps_per_s
        ));
    }
    s.push_str(&format!(
        "\nlargest N within {:.0} us at p99 (1 thread):",
        report.budget_us
    ));
    for f in &report.max_rollouts_within_budget {
        s.push_str(&format!(" T {}: {}", f.horizon, f.rollouts));
    }
    let b = &report.breakdown;
    s.push_str(&format!(
        "\n\ntick breakdown (N {}, T {}, mean us): sampling {:.2}, rollout {:.2}, mapping {:.2}, cost {:.2}, weighting {:.2}, other {:.2}, total {:.2}\n",
        b.rollouts,
        b.horizon,
        b.sampling_us,
        b.rollout_us,
        b.mapping_us,
        b.cost_us,
        b.weighting_us,
        b.other_us,
        b.total_us
    ));
    let f = &report.hardware_floor;
    s.push_str(&format!(
        "hardware floor: {:.0} flop per rollout step ({:.0} in the network) x 600 / {:.1} GFLOP/s peak ({:.0} MHz x 2 FMA x {} lanes x 2) = {:.2} us; measured median is {:.1}x that\n",
        f.flops_per_rollout_step,
        f.network_flops_per_point,
        f.peak_gflops,
        f.clock_mhz,
        f.vector_lanes,
        f.paper_setting_floor_us,
        f.paper_setting_over_floor
    ));
    let t = &report.threads;
    s.push_str(&format!(
        "threads (T {}): N, 1-thread median us, {}-thread median us:",
        t.horizon, t.threads
    ));
    for p in &t.points {
        s.push_str(&format!(
            " {}: {:.0}/{:.0}",
            p.rollouts, p.one_thread_median_us, p.threads_median_us
        ));
    }
    s.push_str(&format!(
        "\n{} threads pay from N = {}\n",
        t.threads,
        t.crossover_rollouts
            .map_or_else(|| "never (in the grid)".to_string(), |n| n.to_string())
    ));
    let n = &report.network;
    s.push_str(&format!(
        "network: single {:.1} ns, with Jacobian {:.1} ns, batch 600 {:.2} ns/point, batch 60,000 {:.2} ns/point\n",
        n.single_ns, n.single_with_jacobian_ns, n.batch_600_ns_per_point, n.batch_60000_ns_per_point
    ));
    if let Some(step) = report.mujoco_step_us {
        s.push_str(&format!("MuJoCo step: {step:.2} us\n"));
    }
    if let Some(e) = &report.episode {
        s.push_str(&format!(
            "10 s closed-loop episode (MPPI, paper setting, MuJoCo): {:.3} s wall (min {:.3}, max {:.3}, {} runs)\n",
            e.wall_s_median, e.wall_s_min, e.wall_s_max, e.repeats
        ));
    }
    s.push_str(&format!("benchmark took {:.1} s", report.bench_seconds));
    s
}

const T_COLORS: [plot::RGBColor; 5] = [
    plot::MPPI_BLUE,
    plot::PD_ORANGE,
    plot::GREEN,
    plot::PURPLE,
    plot::GREY,
];

/// The scaling figure: median and p99 tick time against N for every T, log axes, with the
/// 1 ms period and the 0.85 ms budget.
pub fn scaling_figure(report: &BenchReport) -> Figure {
    let mut horizons: Vec<usize> = report.grid.iter().map(|g| g.horizon).collect();
    horizons.dedup();
    let panel = |title: &str, y_label: &str, value: fn(&TickStats) -> f64| {
        let series = horizons
            .iter()
            .enumerate()
            .map(|(i, &h)| {
                let points: Vec<&GridPoint> =
                    report.grid.iter().filter(|g| g.horizon == h).collect();
                Series::new(
                    format!("T = {h}"),
                    points.iter().map(|g| g.rollouts as f64).collect(),
                    points.iter().map(|g| value(&g.tick)).collect(),
                    LineStyle::solid(T_COLORS[i % T_COLORS.len()], 2).with_marker(Marker::Circle),
                )
            })
            .collect();
        Panel::lines(series)
            .title(title)
            .x_label("rollouts N")
            .y_label(y_label)
            .log_x()
            .log_y()
            .h_line(RefLine::new(
                PERIOD_S * 1e6,
                "1 ms period",
                LineStyle::JOINT_LIMIT,
            ))
            .h_line(RefLine::new(
                report.budget_us,
                "0.85 ms budget",
                LineStyle::dashed(plot::GREY, 2),
            ))
            .legend(LegendPosition::UpperLeft)
    };
    Figure::new(vec![
        panel("(a) median tick", "tick time [us]", |t| t.median_us),
        panel("(b) 99th percentile tick", "tick time [us]", |t| t.p99_us),
    ])
    .columns(2)
    .title(format!(
        "MPPI tick time, network mapping, one thread ({})",
        report.cpu_model
    ))
}

/// Writes `bench.json` and `scaling.png` into `dir`.
///
/// # Errors
/// If a file cannot be written.
pub fn write(report: &BenchReport, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_json_atomic(&dir.join("bench.json"), report)?;
    crate::report::output::write_atomic(&dir.join("bench.txt"), (table(report) + "\n").as_bytes())?;
    crate::study::figures::save(&scaling_figure(report), &dir.join("scaling.png"))?;
    Ok(())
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
    fn flops_of_the_paper_network() {
        let (total, network) = flops_per_rollout_step(&[2, 32, 16, 2]);
        // 2 (2*32 + 32*16 + 16*2) multiply-adds + 48 ReLUs.
        assert_eq!(network, 1264.0);
        assert!(total > network);
    }
}
