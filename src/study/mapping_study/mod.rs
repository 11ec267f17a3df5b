//! The mapping study (`ankle-mppi mapping-study`, run by `reproduce`): the paper's
//! accuracy-versus-speed trade-off of the mapping network, measured.
//!
//! The paper justifies its 2-32-16-2 ReLU network by "increasing the network size led to a
//! slight improvement in prediction accuracy ... marginal compared to the substantial
//! increase in inference time". Here networks of four sizes (2-16-8-2 to 2-128-64-2) and two
//! activations (the paper's ReLU and tanh, whose Jacobian has no jumps) are trained by one
//! seeded procedure ([`crate::mapping::train`] with its defaults, only `hidden` and
//! `activation` changed) on the committed dataset, and each is measured:
//!
//! - **accuracy** on the Fig. 3 drive ([`crate::mapping::accuracy`]): position and velocity
//!   RMSE and max against MuJoCo's truth;
//! - **Jacobian error** against the exact map's ([`crate::mapping::exact`]) at every measured
//!   actuator state of the same drive (10,001 points): RMS over the entries and the largest
//!   entry of J_net - J_exact, rad/rad;
//! - **closed loop**: the `step` and `step_limit_below` scenarios' MPPI with the network as
//!   its mapping (settling, overshoot, steady-state error, limit violation);
//! - **cost**: multiply-adds per evaluated point (deterministic), and, measured, inference
//!   time (single point, with the Jacobian, 600-point batches) and the MPPI tick at N 200,
//!   T 3, one thread ([`measure`]).
//!
//! Whether the paper's network is at the knee is decided by the rule of [`mod@knee`], on the
//! Fig. 3 position RMSE against the multiply-adds (deterministic: the verdict in
//! `summary.md`) and against the measured tick (in the study's `timing.md`).
//!
//! The trained networks are committed (`assets/mapping_study/<name>.json`: training all
//! eight takes minutes); `--train` retrains them. On load each must pass the checks of
//! [`MappingNetwork::load`], have the named architecture and activation, and record in its
//! metadata the study's training settings and the dataset's sample count, so a file that was
//! not made by the procedure is refused before any work starts.
//!
//! # Outputs (`<results>/mapping_study/`)
//!
//! | file | holds |
//! |---|---|
//! | `metrics.json`, `metrics.csv` | the deterministic metrics per network, the knee on multiply-adds |
//! | `timing.json`, `timing.csv`, `timing.md` | the measured ones, the knee on the tick |
//! | `compute_ms_accuracy.png` | RMSE against the measured tick, one point per network |

mod figure;
pub mod knee;
pub mod measure;
mod report;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use nalgebra::Vector2;
use serde::Serialize;

use crate::mapping::Mapping;
use crate::mapping::accuracy::{self, EstimationErrors, MappingTrace, ReportSettings};
use crate::mapping::dataset::{self, DEFAULT_DATASET};
use crate::mapping::exact::ExactMapping;
use crate::mapping::network::{Activation, MPPI_BATCH_PRECISION, MappingNetwork};
use crate::mapping::train::{self, TrainSettings};
use crate::plant::Plant;
use crate::report::folder::replace_folder;
use crate::report::output::write_json_atomic;
use crate::sim::episode::Pacing;
use crate::sim::experiment;
use crate::sim::metrics::RunMetrics;
use crate::sim::scenario::Scenario;
use crate::study::paths::Paths;
use crate::study::study::{Study, entry_of};

pub use knee::{Knee, KneePoint, knee};
pub use measure::{NetworkTiming, TimingSettings};
pub use report::markdown;

/// Where the study's trained networks live, relative to a checkout.
pub const STUDY_WEIGHTS_DIR: &str = "assets/mapping_study";
/// The closed-loop scenarios, files of the scenarios folder.
pub const SCENARIOS: [&str; 2] = ["step.toml", "step_limit_below.toml"];
/// The controller of those scenarios that gets each network.
pub const CONTROLLER: &str = "mppi";

/// One network of the study: hidden widths and activation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct NetworkSpec {
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
}

impl NetworkSpec {
    /// The study's networks: 2-16-8-2, 2-32-16-2 (the paper's), 2-64-32-2, 2-128-64-2, each
    /// with ReLU and with tanh.
    pub fn all() -> Vec<Self> {
        let mut out = Vec::new();
        for activation in Activation::ALL {
            for hidden in [[16, 8], [32, 16], [64, 32], [128, 64]] {
                out.push(Self {
                    hidden: hidden.to_vec(),
                    activation,
                });
            }
        }
        out
    }

    /// Layer widths, `[2, hidden..., 2]`.
    pub fn architecture(&self) -> Vec<usize> {
        let mut a = vec![2];
        a.extend(&self.hidden);
        a.push(2);
        a
    }

    /// File stem, e.g. `2-32-16-2-relu`.
    pub fn name(&self) -> String {
        format!("{}-{}", self.widths(), self.activation.name())
    }

    /// As reports print it, e.g. `2-32-16-2 ReLU`.
    pub fn label(&self) -> String {
        format!("{} {}", self.widths(), self.activation.label())
    }

    fn widths(&self) -> String {
        let w: Vec<String> = self.architecture().iter().map(usize::to_string).collect();
        w.join("-")
    }

    /// The paper's network (2-32-16-2 ReLU).
    pub fn is_paper(&self) -> bool {
        self.hidden == [32, 16] && self.activation == Activation::Relu
    }

    /// Multiply-adds per evaluated point: sum of inputs x outputs over the layers.
    pub fn multiply_adds(&self) -> usize {
        self.architecture().windows(2).map(|w| w[0] * w[1]).sum()
    }

    /// The training settings of the study's procedure for this network: the defaults (those
    /// of the committed network), only `hidden` and `activation` changed.
    pub fn train_settings(&self) -> TrainSettings {
        TrainSettings {
            hidden: self.hidden.clone(),
            activation: self.activation,
            ..TrainSettings::default()
        }
    }

    /// Reads a [`NetworkSpec::name`] (`2-16-8-2-relu`).
    ///
    /// # Errors
    /// A name that is not `2-<widths>-2-<relu|tanh>`, naming it.
    pub fn parse(name: &str) -> anyhow::Result<Self> {
        let bad = || {
            anyhow::anyhow!(
                "network {name:?}: expected 2-<hidden widths>-2-<relu|tanh>, e.g. 2-32-16-2-relu"
            )
        };
        let (widths, act) = name.rsplit_once('-').ok_or_else(bad)?;
        let activation = Activation::from_name(act).ok_or_else(bad)?;
        let w: Vec<usize> = widths
            .split('-')
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        if w.len() < 3 || w[0] != 2 || w[w.len() - 1] != 2 || w.contains(&0) {
            return Err(bad());
        }
        Ok(Self {
            hidden: w[1..w.len() - 1].to_vec(),
            activation,
        })
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// The networks, in report order.
    pub networks: Vec<NetworkSpec>,
    /// Their weights folder ([`STUDY_WEIGHTS_DIR`]).
    pub weights_dir: PathBuf,
    /// The training dataset ([`DEFAULT_DATASET`]).
    pub dataset: PathBuf,
    /// Retrain every network first (and overwrite its file).
    pub train: bool,
    /// How long to time.
    pub timing: TimingSettings,
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            networks: NetworkSpec::all(),
            weights_dir: PathBuf::from(STUDY_WEIGHTS_DIR),
            dataset: PathBuf::from(DEFAULT_DATASET),
            train: false,
            timing: TimingSettings::default(),
        }
    }
}

/// The closed-loop metrics of one scenario's MPPI run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosedLoop {
    /// Settling time after the step (the worse joint), s; None if it never settles.
    pub settling_time_s: Option<f64>,
    /// Overshoot beyond the target (the worse joint), rad.
    pub overshoot_rad: Option<f64>,
    /// Steady-state error over the last second, rad.
    pub steady_state_error_rad: f64,
    /// Largest violation of a joint limit, rad (0 without limits).
    pub max_violation_rad: f64,
    /// Time beyond a limit, s.
    pub time_beyond_limit_s: f64,
}

impl ClosedLoop {
    fn of(m: &RunMetrics) -> Self {
        Self {
            settling_time_s: m.settling_time_s,
            overshoot_rad: m.overshoot_rad,
            steady_state_error_rad: m.steady_state_error_rad,
            max_violation_rad: m.max_violation_rad,
            time_beyond_limit_s: m.time_beyond_limit_s,
        }
    }
}

/// One network's deterministic metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyRow {
    /// File stem ([`NetworkSpec::name`]).
    pub name: String,
    /// As printed ([`NetworkSpec::label`]).
    pub label: String,
    /// Layer widths.
    pub architecture: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
    /// The paper's network.
    pub paper: bool,
    /// Weights and biases.
    pub parameters: usize,
    /// Multiply-adds per point.
    pub multiply_adds: usize,
    /// Epochs trained, and the best one kept.
    pub epochs: usize,
    /// Held-out validation RMSE (pitch, roll) of the training split, rad.
    pub validation_rmse_rad: [f64; 2],
    /// Fig. 3 errors.
    pub fig3: EstimationErrors,
    /// RMS over points and the four entries of J_net - J_exact on the Fig. 3 drive, rad/rad.
    pub jacobian_rms: f64,
    /// Largest |entry| of J_net - J_exact there, rad/rad.
    pub jacobian_max: f64,
    /// The `step` scenario's MPPI.
    pub step: ClosedLoop,
    /// The `step_limit_below` scenario's MPPI.
    pub limit_below: ClosedLoop,
}

/// The deterministic outcome (`metrics.json`, the summary's section).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MappingStudy {
    /// One row per network, in the order run.
    pub rows: Vec<StudyRow>,
    /// The knee of Fig. 3 position RMSE against multiply-adds per point.
    pub knee_by_multiply_adds: Option<Knee>,
}

/// The measured outcome (`timing.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MappingStudyTiming {
    /// The CPU measured on.
    pub cpu: String,
    /// One row per network, as [`MappingStudy::rows`].
    pub networks: Vec<NetworkTiming>,
    /// The knee of Fig. 3 position RMSE against the measured tick median.
    pub knee_by_tick: Option<Knee>,
}

/// Checks every input, trains if asked, loads and checks every network; returns them with
/// the dataset's sample count checked against each file's metadata.
fn load_networks(
    opts: &StudyOptions,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Vec<Arc<MappingNetwork>>> {
    anyhow::ensure!(
        !opts.networks.is_empty(),
        "the mapping study needs at least one network"
    );
    for (i, spec) in opts.networks.iter().enumerate() {
        anyhow::ensure!(
            !opts.networks[..i].contains(spec),
            "network {} is listed twice",
            spec.name()
        );
        spec.train_settings()
            .validate()
            .with_context(|| format!("network {}", spec.name()))?;
    }
    let rows = dataset::read_csv(&opts.dataset)
        .with_context(|| format!("the study's dataset {}", opts.dataset.display()))?;
    let samples = dataset::samples(&rows);
    if opts.train {
        std::fs::create_dir_all(&opts.weights_dir)
            .with_context(|| format!("cannot create {}", opts.weights_dir.display()))?;
        for spec in &opts.networks {
            let started = Instant::now();
            let (network, report) = train::train(&samples, &spec.train_settings(), &mut |_| {})?;
            let path = file_of(opts, spec);
            network.save(&path)?;
            log(&format!(
                "trained {} in {:.1} s ({} epochs, validation RMSE {:.2e} / {:.2e} rad) -> {}",
                spec.label(),
                started.elapsed().as_secs_f64(),
                report.epochs,
                report.validation_rmse[0],
                report.validation_rmse[1],
                path.display()
            ));
        }
    }
    opts.networks
        .iter()
        .map(|spec| {
            let path = file_of(opts, spec);
            let network = MappingNetwork::load(&path).with_context(|| {
                format!(
                    "mapping study network {} (train the study's networks with \
                     `ankle-mppi mapping-study --train`)",
                    spec.name()
                )
            })?;
            check_provenance(spec, &network, samples.len())
                .with_context(|| format!("{}", path.display()))?;
            Ok(Arc::new(network.with_batch_precision(MPPI_BATCH_PRECISION)))
        })
        .collect()
}

fn file_of(opts: &StudyOptions, spec: &NetworkSpec) -> PathBuf {
    opts.weights_dir.join(format!("{}.json", spec.name()))
}

/// The file is the network it is named for, made by the study's procedure on this dataset.
fn check_provenance(
    spec: &NetworkSpec,
    network: &MappingNetwork,
    samples: usize,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        network.architecture() == spec.architecture().as_slice()
            && network.activation() == spec.activation,
        "holds a {:?} {} network, not {}",
        network.architecture(),
        network.activation().name(),
        spec.label()
    );
    let m = network.metadata();
    let recorded = m
        .extra
        .get("trainer")
        .and_then(|t| t.get("settings"))
        .cloned()
        .and_then(|s| serde_json::from_value::<TrainSettings>(s).ok());
    anyhow::ensure!(
        recorded.as_ref() == Some(&spec.train_settings()),
        "was not trained by the study's procedure: its metadata records training settings \
         {recorded:?}, the study's are {:?}",
        spec.train_settings()
    );
    anyhow::ensure!(
        m.samples.train + m.samples.validation == samples,
        "was trained on {} samples, the study's dataset has {samples}",
        m.samples.train + m.samples.validation
    );
    Ok(())
}

/// Jacobian error of mapping `net` against `exact` at every actuator state of `trace`.
fn jacobian_errors(trace: &MappingTrace, net: &dyn Mapping, exact: &dyn Mapping) -> (f64, f64) {
    let (mut sum, mut max, mut n) = (0.0, 0.0_f64, 0usize);
    for psi in &trace.psi {
        let psi = Vector2::new(psi[0], psi[1]);
        let (Ok((_, je)), Ok((_, jn))) =
            (exact.joint_and_jacobian(psi), net.joint_and_jacobian(psi))
        else {
            continue;
        };
        let d = jn - je;
        sum += d.norm_squared();
        max = max.max(d.abs().max());
        n += 4;
    }
    ((sum / n.max(1) as f64).sqrt(), max)
}

/// Runs the study (module docs) and writes `<paths.results>/mapping_study/` as a whole.
///
/// # Errors
/// A bad option, a missing or foreign weights file, the dataset, model or a scenario that
/// cannot be read (all before any simulation), a failed run or write (the earlier folder is
/// then left as it was).
pub fn run(
    paths: &Paths,
    opts: &StudyOptions,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<(MappingStudy, MappingStudyTiming)> {
    let mut scenarios = Vec::new();
    for file in SCENARIOS {
        let path = paths.scenarios.join(file);
        let (mut scenario, reference) = Scenario::load(&path)?;
        scenario.controllers.retain(|c| c.name == CONTROLLER);
        anyhow::ensure!(
            !scenario.controllers.is_empty(),
            "{}: the mapping study needs a controller named {CONTROLLER:?}",
            path.display()
        );
        scenarios.push((path, scenario, reference));
    }
    let mut plant = Plant::load(&paths.model)?;
    let networks = load_networks(opts, log)?;
    let geometry = plant.geometry()?;
    let exact = ExactMapping::new(geometry);

    let mut mappings: Vec<&dyn Mapping> = networks
        .iter()
        .map(|n| n.as_ref() as &dyn Mapping)
        .collect();
    mappings.push(&exact);
    let trace = accuracy::drive(&mut plant, &mappings, &ReportSettings::default())?;

    let mut rows = Vec::new();
    for (k, (spec, network)) in opts.networks.iter().zip(&networks).enumerate() {
        let (jacobian_rms, jacobian_max) = jacobian_errors(&trace, network.as_ref(), &exact);
        let weights = opts.weights_dir.join(format!("{}.json", spec.name()));
        let mut closed = Vec::new();
        for (path, scenario, reference) in &scenarios {
            let mut scenario = scenario.clone();
            scenario.weights = Some(weights.clone());
            let run = experiment::run_scenario(
                &mut plant,
                scenario,
                reference.clone(),
                path,
                Pacing::AsFastAsPossible,
            )?;
            closed.push(ClosedLoop::of(&run.metrics[0]));
        }
        let [step, limit_below]: [ClosedLoop; 2] = closed
            .try_into()
            .expect("one run per scenario of SCENARIOS");
        let arch = spec.architecture();
        let m = network.metadata();
        let row = StudyRow {
            name: spec.name(),
            label: spec.label(),
            parameters: arch.windows(2).map(|w| w[0] * w[1] + w[1]).sum(),
            multiply_adds: spec.multiply_adds(),
            architecture: arch,
            activation: spec.activation,
            paper: spec.is_paper(),
            epochs: m.epochs,
            validation_rmse_rad: m.validation_rmse,
            fig3: accuracy::errors(&trace, k),
            jacobian_rms,
            jacobian_max,
            step,
            limit_below,
        };
        log(&format!(
            "mapping study {}: Fig. 3 position RMSE {:.3e} rad, Jacobian RMS error {:.3e}",
            row.label, row.fig3.pos_rmse_rad, row.jacobian_rms
        ));
        rows.push(row);
    }
    let timing: Vec<NetworkTiming> = opts
        .networks
        .iter()
        .zip(&networks)
        .map(|(spec, n)| measure::time_network(&spec.name(), n, &opts.timing))
        .collect::<anyhow::Result<_>>()?;
    let point = |r: &StudyRow, cost: f64| KneePoint {
        name: r.label.clone(),
        cost,
        error: r.fig3.pos_rmse_rad,
    };
    let study = MappingStudy {
        knee_by_multiply_adds: knee(
            &rows
                .iter()
                .map(|r| point(r, r.multiply_adds as f64))
                .collect::<Vec<_>>(),
        ),
        rows,
    };
    let measured = MappingStudyTiming {
        cpu: crate::study::bench::cpu_model(),
        knee_by_tick: knee(
            &study
                .rows
                .iter()
                .zip(&timing)
                .map(|(r, t)| point(r, t.tick_median_us))
                .collect::<Vec<_>>(),
        ),
        networks: timing,
    };
    replace_folder(&paths.results, "mapping_study", |dir| {
        write_json_atomic(&dir.join("metrics.json"), &study)?;
        report::write_metrics_csv(&dir.join("metrics.csv"), &study.rows)?;
        write_json_atomic(&dir.join("timing.json"), &measured)?;
        report::write_timing_csv(&dir.join("timing.csv"), &measured.networks)?;
        crate::report::output::write_atomic(
            &dir.join("timing.md"),
            report::timing_markdown(&study, &measured).as_bytes(),
        )?;
        figure::save(
            &study.rows,
            &measured.networks,
            &dir.join("compute_ms_accuracy.png"),
        )?;
        Ok(())
    })?;
    Ok((study, measured))
}

/// Where a results root's study folder is.
pub fn out_dir(results: &Path) -> PathBuf {
    results.join("mapping_study")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back() {
        for spec in NetworkSpec::all() {
            assert_eq!(NetworkSpec::parse(&spec.name()).unwrap(), spec);
        }
        let paper = NetworkSpec::parse("2-32-16-2-relu").unwrap();
        assert!(paper.is_paper());
        assert_eq!(paper.multiply_adds(), 2 * 32 + 32 * 16 + 16 * 2);
        for bad in [
            "2-32-16-2",
            "3-32-2-relu",
            "2-32-16-2-silu",
            "2-0-2-tanh",
            "2-2-relu",
            "x",
        ] {
            let error = NetworkSpec::parse(bad).unwrap_err().to_string();
            assert!(error.contains(bad), "{error}");
        }
    }
}

/// The mapping study's part of `reproduce` ([`Study`]), with the default options.
#[derive(Debug, Default)]
pub struct Part(pub Option<MappingStudy>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "mapping_study"
    }

    fn run(&mut self, ctx: &mut crate::study::study::Context<'_>) -> anyhow::Result<()> {
        let (study, _) = run(ctx.paths, &StudyOptions::default(), ctx.log)?;
        self.0 = Some(study);
        let line = format!(
            "mapping study -> {}/mapping_study/",
            ctx.paths.results.display()
        );
        ctx.log(&line);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        entry_of(&self.0)
    }

    fn markdown(&self, _ctx: &crate::study::study::Context<'_>) -> Option<String> {
        self.0.as_ref().map(markdown)
    }
}
