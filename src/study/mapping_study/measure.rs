//! The measured side of the study: each network's inference time (single point, with the
//! Jacobian, a 600-point batch in f32 and f64) and the MPPI tick at the paper's setting
//! (N 200, T 3, one thread) with it as the rollouts' mapping. Wall-clock numbers: they go to
//! the study's `timing.*` files, never to the deterministic ones.

use std::hint::black_box;
use std::sync::Arc;

use nalgebra::Vector2;
use serde::Serialize;

use crate::control::mppi::Mppi;
use crate::mapping::Mapping;
use crate::mapping::network::MappingNetwork;
use crate::study::bench::{grid_settings, per_call_ns, time_ticks};

/// The paper's MPPI setting the tick is timed at: N rollouts, horizon T, one thread.
pub const PAPER_TICK: (usize, usize, usize) = (200, 3, 1);
/// Points of one MPPI tick's mapping batch at [`PAPER_TICK`]: N x T.
pub const TICK_BATCH: usize = 600;

/// How long to measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingSettings {
    /// Timed ticks per network, at least (after 10 warm-up ticks).
    pub min_ticks: usize,
    /// Wall time to keep timing ticks for, s (stops at `min_ticks` x 10 ticks).
    pub tick_seconds: f64,
    /// Repeats of each inference timing (the median is kept).
    pub repeats: usize,
}

impl Default for TimingSettings {
    fn default() -> Self {
        Self {
            min_ticks: 2000,
            tick_seconds: 0.6,
            repeats: 9,
        }
    }
}

/// One network's measured numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NetworkTiming {
    /// The network.
    pub name: String,
    /// Training wall time recorded in its weights file, s (on the machine that trained it).
    pub training_s: f64,
    /// One `forward` call, ns.
    pub single_ns: f64,
    /// One `forward_with_jacobian` call, ns.
    pub single_jacobian_ns: f64,
    /// A 600-point f32 batch (the MPPI rollouts' precision), ns per point.
    pub batch_f32_ns_per_point: f64,
    /// A 600-point f64 batch, ns per point.
    pub batch_f64_ns_per_point: f64,
    /// MPPI tick at the paper's setting with this network, median, us.
    pub tick_median_us: f64,
    /// The same, 99th percentile, us.
    pub tick_p99_us: f64,
}

/// Times `network` (loaded with the MPPI batch precision) as the module docs say.
pub fn time_network(
    name: &str,
    network: &Arc<MappingNetwork>,
    settings: &TimingSettings,
) -> anyhow::Result<NetworkTiming> {
    let psi = Vector2::new(0.05, -0.02);
    // Calls sized to about a millisecond per repeat for the paper's network.
    let single_ns = per_call_ns(settings.repeats, 20_000, || {
        black_box(network.forward(black_box(psi)));
    });
    let single_jacobian_ns = per_call_ns(settings.repeats, 20_000, || {
        black_box(network.forward_with_jacobian(black_box(psi)));
    });
    let left: Vec<f64> = (0..TICK_BATCH)
        .map(|i| 0.05 + 1e-4 * (i % 97) as f64)
        .collect();
    let right: Vec<f64> = (0..TICK_BATCH)
        .map(|i| -0.02 - 1e-4 * (i % 89) as f64)
        .collect();
    let (mut pitch, mut roll) = (vec![0.0; TICK_BATCH], vec![0.0; TICK_BATCH]);
    let per_point = TICK_BATCH as f64;
    let batch_f32_ns_per_point = per_call_ns(settings.repeats, 100, || {
        network.forward_batch_f32(black_box(&left), &right, &mut pitch, &mut roll);
        black_box(&pitch);
    }) / per_point;
    let batch_f64_ns_per_point = per_call_ns(settings.repeats, 100, || {
        network.forward_batch(black_box(&left), &right, &mut pitch, &mut roll);
        black_box(&pitch);
    }) / per_point;
    let (rollouts, horizon, threads) = PAPER_TICK;
    let mapping: Arc<dyn Mapping> = Arc::clone(network) as Arc<dyn Mapping>;
    let mut mppi = Mppi::new(grid_settings(rollouts, horizon, threads), mapping)?;
    let ticks = time_ticks(
        &mut mppi,
        settings.min_ticks,
        settings.min_ticks.saturating_mul(10),
        settings.tick_seconds,
    );
    Ok(NetworkTiming {
        name: name.to_owned(),
        training_s: network.metadata().training_seconds,
        single_ns,
        single_jacobian_ns,
        batch_f32_ns_per_point,
        batch_f64_ns_per_point,
        tick_median_us: ticks.median_us,
        tick_p99_us: ticks.p99_us,
    })
}
