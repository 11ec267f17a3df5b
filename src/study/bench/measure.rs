//! The measurements of a bench run: the machine (CPU, vector lanes, the FLOP floor), tick
//! statistics, the phase breakdown of a tick, network and MuJoCo step times, whole episodes.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use nalgebra::Vector2;
use serde::Serialize;

use super::{BenchSettings, Breakdown, EpisodeTimes, NetworkTimes, ThreadPoint, TickStats};
use crate::control::mppi::{Mppi, MppiSettings, TickPhases};
use crate::control::{Controller, JointLimits, JointReference, Measurement};
use crate::mapping::Mapping;
use crate::mapping::network::MappingNetwork;
use crate::math::stats::quantile;
use crate::plant::Plant;
use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::scenario::Scenario;

/// The CPU's model name from /proc/cpuinfo, or "unknown".
pub fn cpu_model() -> String {
    cpuinfo_field("model name").unwrap_or_else(|| "unknown".to_string())
}

pub(super) fn cpuinfo_field(name: &str) -> Option<String> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(k, _)| k.trim() == name)
        .map(|(_, v)| v.trim().to_string())
}

/// Double-precision lanes of the widest vector unit the network kernel uses here.
pub(super) fn vector_lanes() -> usize {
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
pub(super) fn flops_per_rollout_step(architecture: &[usize]) -> (f64, f64) {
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

/// One phase of the paper tick against its own floor: its arithmetic at the core's peak rate
/// in the precision it runs in.
#[derive(Debug, Clone, Serialize)]
pub struct PhaseFloor {
    /// The phase ("sampling", "rollout", "mapping", "cost", "weighting").
    pub phase: &'static str,
    /// What its floor counts.
    pub counts: String,
    /// Operations in one tick.
    pub operations: f64,
    /// "f64", "f32" or "u64" (the lanes the floor assumes; "u64": one operation per lane, no
    /// multiply-add).
    pub precision: &'static str,
    /// The floor, us.
    pub floor_us: f64,
    /// The measured mean, us (phase clocks on).
    pub measured_us: f64,
    /// Measured over floor.
    pub ratio: f64,
}

/// Lane operations of one Box-Muller pair in `math::normal`: its AVX-512 loop's vector
/// instructions per register of eight pairs (103 of 106, counted in the disassembly: two
/// SplitMix64 words, ln, sqrt, the quarter-turn sine and cosine, the selects), each worth one
/// lane operation per pair. The divider's share (a division and a square root, 36 cycles per
/// register) overlaps them.
pub(super) const PAIR_OPERATIONS: f64 = 103.0;

/// Each phase of a tick of N rollouts x T steps against its floor on a core of `clock_mhz`
/// with `lanes` f64 lanes (f32: twice as many) and two vector units: a fused multiply-add (two
/// floating-point operations) per lane per unit per cycle, as the tick's whole floor counts,
/// and one operation per lane per unit per cycle for the phases without multiply-adds.
/// Sampling draws `normals` standard normals in pairs: its floor is the Box-Muller generator's
/// [`PAIR_OPERATIONS`] per pair (`math::normal`, which uses no FMA). Weighting: per rollout an
/// exponential and its reduction ([`crate::math::exp`], 13 Horner steps: about 41
/// operations), and the weighted update of 2 T inputs (4 T).
pub(super) fn phase_floors(
    b: &Breakdown,
    architecture: &[usize],
    normals: usize,
    clock_mhz: f64,
    lanes: usize,
) -> Vec<PhaseFloor> {
    let steps = (b.rollouts * b.horizon) as f64;
    let (_, network) = flops_per_rollout_step(architecture);
    // Two units, each a lane-wide operation a cycle; a floating-point FMA is two operations.
    let rate = |precision: &str| {
        let (lanes, per_op) = match precision {
            "f32" => (2 * lanes, 2.0),
            "f64" => (lanes, 2.0),
            _ => (lanes, 1.0),
        };
        clock_mhz * 1e6 * 2.0 * lanes as f64 * per_op
    };
    let rows: [(&str, String, f64, &str, f64); 5] = [
        (
            "sampling",
            format!("{} pairs x {PAIR_OPERATIONS:.0} operations", normals / 2),
            (normals / 2) as f64 * PAIR_OPERATIONS,
            "u64",
            b.sampling_us,
        ),
        (
            "rollout",
            "N T steps x 4".into(),
            steps * 4.0,
            "f64",
            b.rollout_us,
        ),
        (
            "mapping",
            format!("N T points x {network:.0}"),
            steps * network,
            "f32",
            b.mapping_us,
        ),
        (
            "cost",
            "N T steps x 23".into(),
            steps * 23.0,
            "f64",
            b.cost_us,
        ),
        (
            "weighting",
            "N x (41 + 4 T)".into(),
            b.rollouts as f64 * (41.0 + 4.0 * b.horizon as f64),
            "f64",
            b.weighting_us,
        ),
    ];
    rows.into_iter()
        .map(|(phase, counts, operations, precision, measured_us)| {
            let floor_us = operations / rate(precision) * 1e6;
            PhaseFloor {
                phase,
                counts,
                operations,
                precision,
                floor_us,
                measured_us,
                ratio: measured_us / floor_us,
            }
        })
        .collect()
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
    time_controller_ticks(mppi, min_ticks, max_ticks, seconds)
}

/// [`time_ticks`] for any controller.
pub fn time_controller_ticks(
    mppi: &mut dyn Controller,
    min_ticks: usize,
    max_ticks: usize,
    seconds: f64,
) -> TickStats {
    // The clock starts after the warm-up, at the first call.
    let mut start = None;
    sample_ticks(mppi, max_ticks, |n| {
        let start = *start.get_or_insert_with(Instant::now);
        n < max_ticks && (n < min_ticks || start.elapsed().as_secs_f64() < seconds)
    })
}

/// Times ticks of `mppi` at the benchmark's inputs after 10 warm-up ticks, as long as
/// `next(ticks timed so far)` says; `next` may also wait (a paced loop).
fn sample_ticks(
    mppi: &mut dyn Controller,
    capacity: usize,
    mut next: impl FnMut(usize) -> bool,
) -> TickStats {
    let (m, r, limits) = tick_inputs();
    mppi.reset(&m);
    for _ in 0..10 {
        std::hint::black_box(mppi.tick(&m, &r, Some(&limits)));
    }
    let mut samples = Vec::with_capacity(capacity);
    let mut timeouts = 0;
    while next(samples.len()) {
        let t0 = Instant::now();
        let (command, status) = mppi.tick(&m, &r, Some(&limits));
        samples.push(t0.elapsed().as_secs_f64());
        std::hint::black_box(command);
        timeouts += usize::from(status.timed_out);
    }
    TickStats::from_seconds(&mut samples, timeouts)
}

/// Times `ticks` ticks of `mppi` in a loop paced at `period_s` (each tick starts at its slot
/// on the wall clock, the loop spinning in between, as `run --realtime` does): what a
/// deployment sees, where a worker thread parks between ticks and must be woken, unlike in
/// back-to-back ticks.
pub fn time_paced_ticks(mppi: &mut dyn Controller, ticks: usize, period_s: f64) -> TickStats {
    let mut start = None;
    sample_ticks(mppi, ticks, |n| {
        let start = *start.get_or_insert_with(Instant::now);
        if n >= ticks {
            return false;
        }
        let due = start + std::time::Duration::from_secs_f64((n + 1) as f64 * period_s);
        while Instant::now() < due {
            std::hint::spin_loop();
        }
        true
    })
}

pub(super) fn tick_stats_for(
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
pub(super) fn breakdown(
    mapping: &Arc<dyn Mapping>,
    settings: MppiSettings,
    ticks: usize,
) -> Breakdown {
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

/// Median over `repeats` (at least one) of the mean time per call of `f` run `calls` times,
/// ns.
pub fn per_call_ns(repeats: usize, calls: usize, mut f: impl FnMut()) -> f64 {
    let mut samples: Vec<f64> = (0..repeats.max(1))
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

pub(super) fn network_times(network: &MappingNetwork) -> NetworkTimes {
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

pub(super) fn mujoco_step_us(model: &Path) -> anyhow::Result<f64> {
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

pub(super) fn episode_times(
    settings: &BenchSettings,
    repeats: usize,
) -> anyhow::Result<EpisodeTimes> {
    let (mut scenario, reference) = Scenario::load(&settings.scenario)?;
    scenario.duration_s = 10.0;
    let mut plant = Plant::load(&settings.model)?;
    let geometry = plant.geometry()?;
    let mapping = experiment::load_mapping(
        crate::sim::scenario::MappingKind::Network,
        Some(&settings.weights),
        &geometry,
    )?;
    let mut walls = Vec::new();
    // The bench's differences in the one set-up: the network mapping whatever the scenario
    // names (it times the network), loaded once; a fresh set-up per repeat, the clock
    // started after the controller is built.
    for _ in 0..repeats {
        let spec = scenario
            .controllers
            .iter()
            .find(|c| c.name == "mppi")
            .ok_or_else(|| anyhow::anyhow!("the bench scenario has no controller named 'mppi'"))?;
        let setup = experiment::Setup {
            seed: scenario.seed,
            enforce_deadline: false,
        };
        let mut exp = experiment::Experiment::prepare(&mut plant, &scenario, &mapping, setup)?;
        let mut mppi = exp.controller(spec)?;
        let episode =
            experiment::Experiment::episode(&scenario, &reference, Pacing::AsFastAsPossible);
        let t0 = Instant::now();
        exp.rig.run(mppi.as_mut(), &spec.name, &episode)?;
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
