//! How much a scenario's joint traces spread over seeds: the scenario run again under
//! [`SPREAD_SEEDS`] seeds (the committed one included), and per controller whose trace the
//! seed moves, the per-sample 5th and 95th percentiles of each joint ([`SPREAD_QUANTILES`]).
//! The response figures draw them as a band beneath the controller's line, and `band.csv`
//! holds them beside the figure.
//!
//! The seeds are the scenario's seed `s` and the nine after it, `s + 1 ..= s + 9`
//! ([`spread_seeds`]). A controller is run again when the seed can move it: its kind draws
//! random numbers ([`ControllerKind::seeded`](crate::control::kind::ControllerKind::seeded),
//! MPPI) or the plant does ([`PlantSpec::draws_random`](crate::plant::spec::PlantSpec::draws_random):
//! the hardware profile's sensor noise, seeded by the scenario's seed). It is banded only if
//! some seed's trace differs from the committed one by more than [`crate::sim::spread::SAME_RAD`];
//! a controller the seed does not move (a PD on the ideal plant) gets no band. Every run is
//! offline (no wall-clock deadline) and each seed's draws come from its own seeded streams, so
//! the bands are the same bytes on an idle and a busy machine; a run whose deadline was
//! enforced has no spread (its traces depend on the machine).

use std::path::Path;

use crate::math::stats::quantile;
use crate::plant::Plant;
use crate::report::series::{Column, write_time_series};
use crate::sim::episode::Pacing;
use crate::sim::experiment::{Experiment, ScenarioRun, Setup, scenario_mapping};
use crate::sim::metrics::{RunMetrics, evaluate};

/// Seeds per spread, the committed one included.
pub const SPREAD_SEEDS: usize = 10;
/// The band's lower and upper quantiles.
pub const SPREAD_QUANTILES: (f64, f64) = (0.05, 0.95);
/// Two samples closer than this are the same, rad: rounding-level (a bit-equal trace differs
/// by 0), far below any effect a seed has (micro-radians of sensor noise and up).
pub const SAME_RAD: f64 = 1e-12;

/// The seeds of a spread of `n` runs from scenario seed `seed`: `seed, seed + 1, ...`.
pub fn spread_seeds(seed: u64, n: usize) -> Vec<u64> {
    (0..n as u64).map(|k| seed.wrapping_add(k)).collect()
}

/// One controller's band: per tick, the [`SPREAD_QUANTILES`] of each joint over the seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerBand {
    /// The controller's name.
    pub controller: String,
    /// Lower quantile per tick (pitch, roll), rad.
    pub lo: Vec<[f64; 2]>,
    /// Upper quantile per tick (pitch, roll), rad.
    pub hi: Vec<[f64; 2]>,
}

/// A scenario's spread over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Spread {
    /// The seeds run, the committed one first.
    pub seeds: Vec<u64>,
    /// Time of each tick, s (the committed run's).
    pub t: Vec<f64>,
    /// The controllers the seed moves, in the scenario's order.
    pub bands: Vec<ControllerBand>,
    /// Per controller the seed can move (banded or not), its metrics under each seed, the
    /// committed run's first: what a claim decided over seeds reads.
    pub metrics: Vec<(String, Vec<RunMetrics>)>,
}

impl Spread {
    /// The band of `controller`, if the seed moves it.
    pub fn band(&self, controller: &str) -> Option<&ControllerBand> {
        self.bands.iter().find(|b| b.controller == controller)
    }
}

/// Whether two traces of one joint are the same to [`SAME_RAD`] (bit-equal values, NaN
/// included, count as the same).
pub fn same_samples(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x - y).abs() <= SAME_RAD)
}

/// The per-sample quantiles `q` of `runs` (each a trace of one controller, all of one
/// length): `(lo, hi)` per tick and joint.
pub fn band_of(runs: &[&[[f64; 2]]], q: (f64, f64)) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let len = runs.iter().map(|r| r.len()).min().unwrap_or(0);
    let mut lo = Vec::with_capacity(len);
    let mut hi = Vec::with_capacity(len);
    let mut column = Vec::with_capacity(runs.len());
    for i in 0..len {
        let (mut l, mut h) = ([0.0; 2], [0.0; 2]);
        for k in 0..2 {
            column.clear();
            column.extend(runs.iter().map(|r| r[i][k]));
            column.sort_by(f64::total_cmp);
            l[k] = quantile(&column, q.0);
            h[k] = quantile(&column, q.1);
        }
        lo.push(l);
        hi.push(h);
    }
    (lo, hi)
}

/// Runs `run`'s scenario again on `plant` under the other seeds of [`spread_seeds`]`(seed,
/// n)`, the controllers the seed can move only, and returns their bands (module docs).
/// `None` for fewer than 2 seeds, a run whose deadline was enforced, or a scenario the seed
/// cannot move.
///
/// # Errors
/// Missing weights, a plant variant that cannot be built, a diverging simulation (named with
/// its seed).
pub fn seed_spread(
    plant: &mut Plant,
    run: &ScenarioRun,
    n: usize,
) -> anyhow::Result<Option<Spread>> {
    let scenario = &run.scenario;
    let random_plant = scenario.plant.spec().draws_random();
    let moved: Vec<usize> = scenario
        .controllers
        .iter()
        .enumerate()
        .filter(|(_, c)| c.kind.seeded || random_plant)
        .map(|(i, _)| i)
        .collect();
    if n < 2 || run.deadline_enforced || moved.is_empty() || run.traces.is_empty() {
        return Ok(None);
    }
    let seeds = spread_seeds(scenario.seed, n);
    let geometry = plant.geometry()?;
    let mapping = scenario_mapping(scenario, &plant.manifest().network.clone(), &geometry)?;
    // Per moved controller, its joint trace and its metrics under each seed, the committed
    // run's first.
    let mut traces: Vec<Vec<Vec<[f64; 2]>>> = moved
        .iter()
        .map(|&i| vec![run.traces[i].q_true.clone()])
        .collect();
    let mut metrics: Vec<Vec<RunMetrics>> = moved
        .iter()
        .map(|&i| vec![run.metrics[i].clone()])
        .collect();
    for &seed in &seeds[1..] {
        let mut sc = scenario.clone();
        sc.seed = seed;
        let setup = Setup {
            seed,
            enforce_deadline: false,
        };
        let mut experiment = Experiment::prepare(plant, &sc, &mapping, setup)?;
        let episode = Experiment::episode(&sc, &run.reference, Pacing::AsFastAsPossible);
        for ((slot, m), &i) in traces.iter_mut().zip(&mut metrics).zip(&moved) {
            let spec = &sc.controllers[i];
            let mut controller = experiment.controller(spec)?;
            let trace = experiment
                .rig
                .run(controller.as_mut(), &spec.name, &episode)
                .map_err(|e| anyhow::anyhow!("seed {seed}, controller '{}': {e}", spec.name))?;
            m.push(evaluate(&trace, &run.reference, sc.limits.as_ref()));
            slot.push(trace.q_true);
        }
    }
    let mut bands = Vec::new();
    for (runs, &i) in traces.iter().zip(&moved) {
        let joint = |r: &[[f64; 2]], k: usize| r.iter().map(|q| q[k]).collect::<Vec<f64>>();
        let moves = runs[1..]
            .iter()
            .any(|r| (0..2).any(|k| !same_samples(&joint(r, k), &joint(&runs[0], k))));
        if !moves {
            continue;
        }
        let refs: Vec<&[[f64; 2]]> = runs.iter().map(Vec::as_slice).collect();
        let (lo, hi) = band_of(&refs, SPREAD_QUANTILES);
        bands.push(ControllerBand {
            controller: scenario.controllers[i].name.clone(),
            lo,
            hi,
        });
    }
    let metrics = moved
        .iter()
        .zip(metrics)
        .map(|(&i, m)| (scenario.controllers[i].name.clone(), m))
        .collect();
    Ok(Some(Spread {
        seeds,
        t: run.traces[0].t.clone(),
        bands,
        metrics,
    }))
}

/// Writes `band.csv`: time, then per banded controller `<c>_pitch_p05_rad`,
/// `<c>_pitch_p95_rad`, `<c>_roll_p05_rad`, `<c>_roll_p95_rad` (micro-radians, as
/// `trace.csv`), over the whole run; the seeds are [`spread_seeds`] of the scenario's.
///
/// # Errors
/// If the file cannot be written.
pub fn write_band_csv(path: &Path, spread: &Spread) -> anyhow::Result<()> {
    let (lo_name, hi_name) = (
        format!("p{:02.0}", SPREAD_QUANTILES.0 * 100.0),
        format!("p{:02.0}", SPREAD_QUANTILES.1 * 100.0),
    );
    let mut columns = Vec::new();
    for b in &spread.bands {
        let c = &b.controller;
        for (k, joint) in ["pitch", "roll"].into_iter().enumerate() {
            columns.push(Column::pair(
                format!("{c}_{joint}_{lo_name}_rad"),
                6,
                &b.lo,
                k,
            ));
            columns.push(Column::pair(
                format!("{c}_{joint}_{hi_name}_rad"),
                6,
                &b.hi,
                k,
            ));
        }
    }
    write_time_series(path, &spread.t, &columns)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_start_at_the_scenarios_own() {
        assert_eq!(spread_seeds(7, 3), [7, 8, 9]);
        assert_eq!(spread_seeds(u64::MAX, 2), [u64::MAX, 0]);
    }

    #[test]
    fn the_band_is_the_per_sample_quantiles() {
        // Ten runs at 0, 1, ..., 9 (pitch) and their negatives (roll): with linear
        // interpolation the 5th percentile of 0..=9 is 0.45, the 95th 8.55.
        let runs: Vec<Vec<[f64; 2]>> = (0..10)
            .map(|s| vec![[f64::from(s), -f64::from(s)]; 3])
            .collect();
        let refs: Vec<&[[f64; 2]]> = runs.iter().map(Vec::as_slice).collect();
        let (lo, hi) = band_of(&refs, SPREAD_QUANTILES);
        assert_eq!(lo.len(), 3);
        for i in 0..3 {
            assert!((lo[i][0] - 0.45).abs() < 1e-12 && (hi[i][0] - 8.55).abs() < 1e-12);
            assert!((lo[i][1] + 8.55).abs() < 1e-12 && (hi[i][1] + 0.45).abs() < 1e-12);
        }
    }

    #[test]
    fn samples_are_the_same_to_rounding_only() {
        assert!(same_samples(&[0.1, f64::NAN], &[0.1 + 1e-15, f64::NAN]));
        assert!(!same_samples(&[0.1], &[0.1 + 1e-9]));
        assert!(!same_samples(&[0.1], &[0.1, 0.2]));
    }
}
