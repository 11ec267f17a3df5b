//! The `ankle-mppi` command line: parses arguments and calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use ankle_mppi::control::kind::BuildContext;
use ankle_mppi::mapping::dataset::{self, DEFAULT_DATASET, DatasetReport, DatasetSettings};
use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::mapping::train::{self, TrainSettings};
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::table::PlantTable;
use ankle_mppi::plant::{DEFAULT_MODEL, Plant};
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment;
use ankle_mppi::sim::scenario::{MappingKind, Scenario};
use ankle_mppi::study::figures;
use ankle_mppi::study::paths::Paths;
use ankle_mppi::study::reproduce;
use ankle_mppi::study::sweep::{self, Axis, Shard, Sweep, SweepOverrides};
use ankle_mppi::study::tuning;

mod cli;
use cli::mapping_study::{MappingStudyArgs, mapping_study};
use cli::render::{RenderArgs, render_clip};

/// The mapping named on the command line.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum MappingArg {
    /// The trained network.
    Network,
    /// The exact Newton-Raphson map.
    Exact,
}

impl From<MappingArg> for MappingKind {
    fn from(m: MappingArg) -> Self {
        match m {
            MappingArg::Network => MappingKind::Network,
            MappingArg::Exact => MappingKind::Exact,
        }
    }
}

fn bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{what:>10} [{{bar:40}}] {{pos}}/{{len}} {{elapsed}} (eta {{eta}})"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

/// A bar over estimated work (not items), so the time estimate weighs long runs; the message
/// counts the items.
fn work_bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{what:>10} [{{bar:40}}] {{msg}} {{elapsed}} (eta {{eta}})"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

fn make_dataset(
    plant: &mut Plant,
    settings: &DatasetSettings,
    out: &std::path::Path,
) -> anyhow::Result<DatasetReport> {
    let progress = bar(0, "dataset");
    let (rows, report) = dataset::sweep(plant, settings, &mut |done, total| {
        progress.set_length(total as u64);
        progress.set_position(done as u64);
    })?;
    progress.finish_and_clear();
    dataset::write_csv(out, &rows)?;
    eprintln!(
        "wrote {} ({} reachable pairs of {} swept, {:.1} s); largest disagreement with the exact map {:.2e} rad",
        out.display(),
        report.rows,
        report.box_pairs,
        report.seconds,
        report.max_disagreement_rad
    );
    Ok(report)
}

/// Real-time MPPI control of a humanoid parallel ankle, simulated in MuJoCo.
#[derive(Debug, Parser)]
#[command(name = "ankle-mppi", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The arguments of `ankle-mppi sweep`.
#[derive(Debug, clap::Args)]
struct SweepArgs {
    /// The sweep file (scenarios/sweeps/*.toml); optional with --scenario.
    file: Option<PathBuf>,
    /// Base scenarios: names under --scenarios, or paths (comma-separated).
    #[arg(long, value_delimiter = ',')]
    scenario: Option<Vec<String>>,
    /// The controller (by name in the scenarios) whose settings the axes flags vary
    /// (default: the file's, else "mppi").
    #[arg(long)]
    controller: Option<String>,
    /// Temperatures (the paper's lambda; `--lambda` too).
    #[arg(
        long = "temperature",
        visible_alias = "lambda",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    lambda: Option<Vec<String>>,
    /// Rollouts N.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    rollouts: Option<Vec<String>>,
    /// Horizons T.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    horizon: Option<Vec<String>>,
    /// Exploration variances (the paper's nu; `--nu` too).
    #[arg(
        long = "exploration-variance",
        visible_alias = "nu",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    nu: Option<Vec<String>>,
    /// Any axis by its path, as the file's `[axes]` table writes it, with its values as a
    /// TOML list (brackets optional): `--set mppi.control_weight=0.05,0.08`,
    /// `--set plant.sensor.delay_ticks=0,1,2`, `--set "mppi.kp=[1000,1000],[2000,2000]"`;
    /// repeatable.
    #[arg(long = "set", value_name = "PATH=VALUES", value_parser = parse_axis)]
    set: Vec<(String, toml::Value)>,
    /// Perturbation schemes: antithetic (mirrored pairs), independent, or both.
    #[arg(long, value_delimiter = ',', value_parser = sampling_parser())]
    sampling: Option<Vec<String>>,
    /// Seeds of the runs that draw random numbers (default: each scenario's own).
    #[arg(long, value_delimiter = ',')]
    seeds: Option<Vec<u64>>,
    /// Move each event to 0.5 s (the scenarios hold still for 8 s first).
    #[arg(long)]
    shorten: bool,
    /// Metrics to plot (CSV column names).
    #[arg(long, value_delimiter = ',')]
    metrics: Option<Vec<String>>,
    /// The sweep's name (default: the file's, or "quick").
    #[arg(long)]
    name: Option<String>,
    /// Run the K-th of M slices of the grid (points with index = K-1 mod M), e.g. 3/8.
    #[arg(long)]
    shard: Option<Shard>,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Start again instead of resuming an existing result file.
    #[arg(long)]
    fresh: bool,
    /// Run a grid of more than 10,000 runs or an hour of estimated work (refused otherwise,
    /// with the estimate).
    #[arg(long)]
    yes: bool,
    /// Output folder (default runs/sweep/<name>; the committed results/sweep/ is written by
    /// `reproduce`, or when named here).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The folder that scenario names refer to.
    #[arg(long, default_value = "scenarios")]
    scenarios: PathBuf,
    /// The MJCF model.
    #[arg(long, default_value = DEFAULT_MODEL)]
    model: PathBuf,
    /// Network weights for scenarios that name none.
    #[arg(long, default_value = experiment::DEFAULT_WEIGHTS)]
    weights: PathBuf,
}

/// `--sampling`: a scheme's name, as the sweep's axis value (its index; see
/// [`Axis::parse_value`]). Clap refuses other names, listing the valid ones.
fn sampling_parser() -> clap::builder::PossibleValuesParser {
    let names = Axis::mppi("sampling").value_names().unwrap_or_default();
    clap::builder::PossibleValuesParser::new(names)
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the model's facts: ranges, limits, masses, loop closure, coupling.
    Inspect {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Also draw a labelled diagram of the mechanism into this PNG file.
        #[arg(long)]
        diagram: Option<PathBuf>,
    },
    /// Sweep both actuators over their range in the simulator and record the joint angles
    /// (the network's training data).
    Dataset {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Where to write the CSV.
        #[arg(long, default_value = DEFAULT_DATASET)]
        out: PathBuf,
        /// Grid points per actuator axis.
        #[arg(long, default_value_t = DatasetSettings::default().grid)]
        grid: usize,
    },
    /// Train the 2-32-16-2 mapping network on a dataset (seeded: the same seed and data give
    /// the same weights).
    Train {
        /// The dataset CSV (from `ankle-mppi dataset`).
        #[arg(long, default_value = DEFAULT_DATASET)]
        data: PathBuf,
        /// Where to write the weights.
        #[arg(long, default_value = experiment::DEFAULT_WEIGHTS)]
        out: PathBuf,
        /// Seed of the initialisation, split and shuffles.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Largest number of epochs.
        #[arg(long)]
        epochs: Option<usize>,
    },
    /// Fig. 3: drive the plant along cubic splines and compare the network's (and the exact
    /// map's) joint estimates from actuator measurements with MuJoCo's truth.
    MappingReport {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// The network weights.
        #[arg(long, default_value = experiment::DEFAULT_WEIGHTS)]
        weights: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results/mapping")]
        out: PathBuf,
    },
    /// Search the PD baseline's gains (or, with --mppi, MPPI's actuator PD gains) for the least step IAE on a plant profile (see src/study/tuning.rs).
    TunePd {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// The mapping whose Jacobian the PD uses.
        #[arg(long, value_enum, default_value = "network")]
        mapping: MappingArg,
        /// The network weights.
        #[arg(long, default_value = experiment::DEFAULT_WEIGHTS)]
        weights: PathBuf,
        /// The robot the trials run on: a `[plant]` profile (ideal, hardware).
        #[arg(long, default_value = "ideal")]
        profile: String,
        /// Search MPPI's actuator PD gains (kp, kd) instead, the other MPPI settings those of
        /// this scenario's `mppi` controller.
        #[arg(long, value_name = "SCENARIO")]
        mppi: Option<PathBuf>,
    },
    /// Run a scenario: every controller it names on the same plant and reference.
    Run {
        /// A scenario file, or the name of a committed scenario (`step`: scenarios/step.toml
        /// here if it exists, else the copy compiled into the binary).
        scenario: PathBuf,
        /// The MJCF model (default: the bundled one, from any folder).
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Results root: files go to <out>/<scenario name>/. The default, runs/, keeps a run
        /// away from the committed results/, which only `reproduce` writes.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
        /// Use this mapping instead of the scenario's.
        #[arg(long, value_enum)]
        mapping: Option<MappingArg>,
        /// Use this seed instead of the scenario's.
        #[arg(long)]
        seed: Option<u64>,
        /// Set a controller's setting by path, e.g. `--set mppi.temperature=1.0` or
        /// `--set pd.kp=[1000,1000]` (the value in TOML); repeatable.
        #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_setting)]
        set: Vec<(String, toml::Value)>,
        /// Pace the loop on the wall clock at the plant's rate (1 kHz).
        #[arg(long)]
        realtime: bool,
        /// With --realtime: pin the loop to this CPU (sched_setaffinity).
        #[arg(long, value_name = "CPU", requires = "realtime")]
        pin_cpu: Option<usize>,
        /// With --realtime: run the loop under SCHED_FIFO at this priority (1-99); refused by
        /// the OS without CAP_SYS_NICE, and then the run goes on at normal priority.
        #[arg(long, value_name = "PRIORITY", requires = "realtime")]
        fifo: Option<i32>,
        /// With --realtime: lock the process's memory in RAM (mlockall).
        #[arg(long, requires = "realtime")]
        mlock: bool,
        /// With --realtime: sleep on each slot's absolute start (clock_nanosleep) until 50 us
        /// before it, then spin, instead of spinning the whole wait; on by itself under a
        /// granted --fifo, whose spinning thread the kernel throttles.
        #[arg(long, requires = "realtime")]
        sleep: bool,
    },
    /// Time the MPPI tick (paper setting and an N x T grid), the network, a MuJoCo step and a
    /// 10 s episode; print a table, write <out>/bench.json and <out>/scaling.png.
    Bench {
        /// Output folder.
        #[arg(long, default_value = "results/bench")]
        out: PathBuf,
        /// Worker threads of the multi-threaded comparison.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Print a commented scenario file to start from: every key with its unit and default,
    /// the paper's values (docs/scenarios.md is the reference of every key).
    NewScenario {
        /// The reference: step, spline or sine.
        #[arg(long, default_value = "step")]
        kind: String,
    },
    /// Regenerate everything in results/: Figs. 3-8, the PD search, the summary.
    Reproduce {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// The network weights.
        #[arg(long, default_value = experiment::DEFAULT_WEIGHTS)]
        weights: PathBuf,
        /// The folder of scenario files.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// The results root (with --check: the committed results to compare with).
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Regenerate into a temporary folder and compare every deterministic file with the
        /// one under --out, byte for byte (measured files are listed, not compared); exit 1 on
        /// any difference. --out is not written.
        #[arg(long)]
        check: bool,
    },
    /// Run a grid of one controller's settings (MPPI's by default; the scenarios' other
    /// controllers, e.g. PD, run beside it) over scenarios, in parallel; resumes an interrupted
    /// sweep. The flags replace the file's values (or make a sweep without one).
    Sweep(Box<SweepArgs>),
    /// Draw a run's trace as an animated GIF with MuJoCo's renderer: every controller side by
    /// side, labelled with its name, the time and the joint angles, the joint limits as red
    /// wedges (needs the `render` feature, on by default, and libEGL at run time).
    Render(Box<RenderArgs>),
    /// The mapping study: networks of several sizes and activations, trained alike, measured
    /// for accuracy, Jacobian error, closed loop and speed (writes results/mapping_study/).
    MappingStudy(Box<MappingStudyArgs>),
    /// Join the shard files of a sweep into one result file (refuses mismatched grids).
    SweepMerge {
        /// The shard files (shard-K-of-M.csv).
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// The merged file.
        #[arg(long)]
        out: PathBuf,
    },
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Inspect {
            model,
            json,
            diagram,
        } => {
            let plant = Plant::load(&model)?;
            if let Some(path) = &diagram {
                figures::save_mechanism(&plant, path)?;
                eprintln!("wrote {}", path.display());
            }
            let facts = ankle_mppi::study::inspect::inspect(plant)?;
            if json {
                print_out(&serde_json::to_string_pretty(&facts)?)?;
            } else {
                print_out(&facts.to_string())?;
            }
        }
        Command::Dataset { model, out, grid } => {
            let mut plant = Plant::load(&model)?;
            let settings = DatasetSettings {
                grid,
                ..DatasetSettings::default()
            };
            let report = make_dataset(&mut plant, &settings, &out)?;
            print_out(&serde_json::to_string_pretty(&report)?)?;
        }
        Command::Train {
            data,
            out,
            seed,
            epochs,
        } => {
            let rows = dataset::read_csv(&data)?;
            let samples = dataset::samples(&rows);
            let mut settings = TrainSettings {
                seed,
                ..TrainSettings::default()
            };
            if let Some(e) = epochs {
                settings.max_epochs = e;
            }
            let progress = bar(settings.max_epochs as u64, "training");
            let (network, report) = train::train(&samples, &settings, &mut |p| {
                progress.set_position(p.epoch as u64);
                progress.set_message(format!("val rmse {:.2e}", p.validation_rmse));
            })?;
            progress.finish_and_clear();
            network.save(&out)?;
            print_out(&serde_json::to_string_pretty(&report)?)?;
            eprintln!("wrote {}", out.display());
        }
        Command::MappingReport {
            model,
            weights,
            out,
        } => {
            let mut plant = Plant::load(&model)?;
            let geometry = AnkleGeometry::from_model(plant.model())?;
            let network = MappingNetwork::load(&weights)?;
            let exact = ExactMapping::new(geometry);
            let (net, exact) = reproduce::write_mapping_report(&mut plant, &network, &exact, &out)?;
            print_out(&format!("network: {net:?}\nexact: {exact:?}"))?;
            eprintln!(
                "wrote {}/{{trace.csv,estimation.png,summary.json}}",
                out.display()
            );
        }
        Command::TunePd {
            model,
            mapping,
            weights,
            profile,
            mppi,
        } => {
            let mut plant = Plant::load(&model)?;
            let geometry = AnkleGeometry::from_model(plant.model())?;
            let map = experiment::load_mapping(mapping.into(), Some(&weights), &geometry)?;
            let table = PlantTable::profile(&profile)?;
            let line = if let Some(file) = mppi {
                let (sc, _) = Scenario::load(&file)?;
                let Some(spec) = sc.controllers.iter().find(|c| c.name == "mppi") else {
                    anyhow::bail!(
                        "{}: no controller named 'mppi' (its controllers: {})",
                        file.display(),
                        sc.controller_names()
                    );
                };
                let ctx = BuildContext {
                    mapping: map,
                    seed: sc.seed,
                    enforce_deadline: false,
                };
                let r = tuning::tune_mppi(&mut plant, spec, &ctx, table.spec(), sc.seed)?;
                format!(
                    "best MPPI actuator kp {} kd {}, IAE {:.4e} rad s ({} trials)",
                    r.kp,
                    r.kd,
                    r.best_iae_rad_s,
                    r.trials.len()
                )
            } else {
                let r = tuning::tune_pd(&mut plant, map, table.spec(), 1)?;
                format!(
                    "best kp {:?} kd {:?}, IAE {:.4e} rad s ({} trials)",
                    r.best.kp,
                    r.best.kd,
                    r.best_iae_rad_s,
                    r.trials.len()
                )
            };
            print_out(&line)?;
        }
        Command::Run {
            scenario,
            model,
            out,
            mapping,
            seed,
            set,
            realtime,
            pin_cpu,
            fifo,
            mlock,
            sleep,
        } => {
            let os = ankle_mppi::sim::os::RealtimeRequest {
                cpu: pin_cpu,
                fifo,
                lock_memory: mlock,
            };
            os.check().map_err(anyhow::Error::msg)?;
            let (mut sc, reference, scenario) =
                ankle_mppi::sim::bundled::load_scenario(&scenario, Path::new("scenarios"))?;
            if let Some(m) = mapping {
                sc.mapping = m.into();
            }
            if let Some(s) = seed {
                sc.seed = s;
            }
            for (path, value) in set {
                sc.set(&path, value)
                    .map_err(|e| anyhow::anyhow!("--set {e}"))?;
            }
            // Pinning and FIFO are for the loop's thread; MPPI's worker threads, spawned when
            // the controllers are built, would inherit them and wait on the loop's own CPU.
            if (os.cpu.is_some() || os.fifo.is_some())
                && let Some(c) = sc.controllers.iter().find(|c| {
                    c.kind.kind == "mppi"
                        && c.get("threads")
                            .is_some_and(|t| t != ankle_mppi::settings::Value::Count(1))
                })
            {
                anyhow::bail!(
                    "--pin-cpu and --fifo apply to the loop's thread, and controller '{}' has \
                     worker threads (threads = {}) that would inherit them; use threads = 1",
                    c.name,
                    c.get("threads").map_or_else(String::new, |t| t.to_string())
                );
            }
            let mut plant = Plant::load(&model)?;
            let applied = os.apply();
            for note in &applied.notes {
                eprintln!("real time: {note}");
            }
            let pacing = match (realtime, sleep || applied.fifo) {
                (false, _) => Pacing::AsFastAsPossible,
                (true, false) => Pacing::RealTime,
                (true, true) => Pacing::RealTimeSleeping,
            };
            let run = experiment::run_scenario(&mut plant, sc, reference, &scenario, pacing)?;
            let (dir, written) = ankle_mppi::study::figures::write_scenario_outputs(&out, &run)?;
            print_out(&experiment::metrics_table(&run))?;
            eprintln!("wrote {}/{{{}}}", dir.display(), written.join(","));
        }
        Command::Bench { out, threads } => {
            let settings = ankle_mppi::study::bench::BenchSettings {
                threads,
                ..Default::default()
            };
            let report = ankle_mppi::study::bench::run(&settings, &mut |line| eprintln!("{line}"))?;
            ankle_mppi::study::bench::write(&report, &out)?;
            print_out(&ankle_mppi::study::bench::table(&report))?;
            eprintln!(
                "wrote {}/{{bench.json,bench.txt,scaling.png}}",
                out.display()
            );
        }
        Command::NewScenario { kind } => {
            let text = ankle_mppi::sim::template::template(&kind).map_err(anyhow::Error::msg)?;
            print_out(&text)?;
        }
        Command::Reproduce {
            model,
            weights,
            scenarios,
            out,
            check,
        } => {
            anyhow::ensure!(
                !check || out.is_dir(),
                "--check compares with the committed results, but {} is not a folder",
                out.display()
            );
            // With --check the reproduction goes to a temporary folder, compared with --out.
            let fresh =
                std::env::temp_dir().join(format!("ankle-mppi-check-{}", std::process::id()));
            let results = if check { fresh.clone() } else { out.clone() };
            if check {
                let _ = std::fs::remove_dir_all(&fresh);
            }
            let paths = Paths {
                model,
                weights,
                scenarios,
                results,
            };
            let summary = reproduce::reproduce(&paths, &mut |line| eprintln!("{line}"))?;
            if check {
                let checks = ankle_mppi::study::check::compare_folders(&out, &fresh)?;
                print_out(&ankle_mppi::study::check::report(&checks))?;
                if checks.iter().any(|c| c.state.is_difference()) {
                    anyhow::bail!(
                        "the new results differ from {} (the new ones are kept in {})",
                        out.display(),
                        fresh.display()
                    );
                }
                let _ = std::fs::remove_dir_all(&fresh);
                eprintln!("every deterministic file of {} reproduced", out.display());
            } else {
                eprintln!("done in {:.1} s", summary.seconds);
            }
        }
        Command::Sweep(args) => {
            let SweepArgs {
                file,
                scenario,
                controller,
                lambda,
                rollouts,
                horizon,
                nu,
                sampling,
                seeds,
                shorten,
                metrics,
                name,
                shard,
                jobs,
                fresh,
                out,
                scenarios,
                model,
                weights,
                set,
                yes,
            } = *args;
            let axes = [
                (Axis::mppi("temperature"), lambda),
                (Axis::mppi("rollouts"), rollouts),
                (Axis::mppi("horizon"), horizon),
                (Axis::mppi("exploration_variance"), nu),
                (Axis::mppi("sampling"), sampling),
            ]
            .into_iter()
            .filter_map(|(a, v)| v.map(|v| (a, v)))
            .map(|(a, v)| {
                let values: Result<Vec<_>, String> = v.iter().map(|t| a.parse_value(t)).collect();
                values.map(|values| (a, values))
            })
            .collect::<Result<Vec<_>, String>>()
            .map_err(anyhow::Error::msg)?;
            let overrides = SweepOverrides {
                name,
                scenarios: scenario,
                controller,
                axes,
                seeds,
                shorten: shorten.then_some(true),
                plot_metrics: metrics,
                set,
            };
            if file.is_none() && overrides.scenarios.is_none() {
                anyhow::bail!("give a sweep file or --scenario");
            }
            let sweep = Sweep::load(file.as_deref(), &overrides, &scenarios)?;
            let mut opts = sweep::RunOptions::new(&sweep.name);
            opts.model = model;
            opts.weights = weights;
            opts.shard = shard;
            opts.jobs = jobs;
            opts.fresh = fresh;
            opts.yes = yes;
            if let Some(out) = out {
                opts.out_dir = out;
            }
            let progress = work_bar("sweep");
            let outcome = sweep::run(&sweep, &opts, &mut |p| {
                progress.set_length(p.work_total.round() as u64);
                progress.set_position(p.work_done.round() as u64);
                progress.set_message(format!("{}/{} runs", p.done, p.total));
            })?;
            progress.finish_and_clear();
            eprintln!(
                "{} runs in {:.1} s on {} threads ({} already done); {} of {} grid points in {}",
                outcome.ran,
                outcome.seconds,
                outcome.threads,
                outcome.skipped,
                outcome.shard_points,
                outcome.grid_points,
                outcome.csv.display()
            );
            for w in &outcome.written {
                eprintln!("wrote {}", w.display());
            }
            if !outcome.summary.is_empty() {
                print_out(&sweep::best_settings_text(&sweep, &outcome.summary))?;
            }
        }
        Command::Render(args) => render_clip(*args)?,
        Command::MappingStudy(args) => mapping_study(*args)?,
        Command::SweepMerge { shards, out } => {
            let n = sweep::merge(&shards, &out)?;
            eprintln!(
                "merged {} files: {n} rows -> {}",
                shards.len(),
                out.display()
            );
        }
    }
    Ok(())
}

/// Prints a report to stdout; a closed pipe (`ankle-mppi inspect | head`) is not an error.
fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

fn main() -> ExitCode {
    ankle_mppi::sim::interrupt::install();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The error and its causes, each once: several library errors already quote
            // their cause in their own message.
            let mut message = e.to_string();
            for cause in e.chain().skip(1) {
                let text = cause.to_string();
                if !message.contains(&text) {
                    message.push_str(": ");
                    message.push_str(&text);
                }
            }
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// `PATH=VALUE` of `run --set`, the value read as TOML (a bare word as a string).
fn parse_setting(text: &str) -> Result<(String, toml::Value), String> {
    let (path, value) = text
        .split_once('=')
        .ok_or_else(|| format!("'{text}' must be PATH=VALUE, e.g. mppi.temperature=1.0"))?;
    let (path, value) = (path.trim(), value.trim());
    // A bare word (a name such as `independent`) is a string; anything else must be exactly one
    // TOML value.
    if !value.is_empty()
        && value.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && value.starts_with(|c: char| c.is_ascii_alphabetic())
        && !matches!(value, "true" | "false" | "inf" | "nan")
    {
        return Ok((path.to_string(), toml::Value::String(value.to_string())));
    }
    let mut table = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .map_err(|e| format!("'{value}' is not one TOML value: {}", e.message()))?;
    match (table.remove("v"), table.is_empty()) {
        (Some(v), true) => Ok((path.to_string(), v)),
        _ => Err(format!("'{value}' is not one TOML value")),
    }
}

/// `--set PATH=VALUES` of a sweep: the values as a TOML list, its brackets optional; bare
/// words (names such as `independent`) are strings.
fn parse_axis(text: &str) -> Result<(String, toml::Value), String> {
    let (path, values) = text.split_once('=').ok_or_else(|| {
        format!("'{text}' must be PATH=VALUES, e.g. mppi.control_weight=0.05,0.08")
    })?;
    let (path, values) = (path.trim(), values.trim());
    let list = if values.starts_with('[') && values.ends_with(']') && !values.starts_with("[[") {
        // One bracketed list, unless it is a list of pairs written `[a,b],[c,d]`.
        let inner = &values[1..values.len() - 1];
        if inner.contains('[') {
            format!("[{values}]")
        } else {
            values.to_string()
        }
    } else {
        format!("[{values}]")
    };
    // Quote bare words so that `sampling=antithetic,independent` reads as names.
    let quoted: String = list
        .split(',')
        .map(|item| {
            let t = item.trim().trim_start_matches('[').trim_end_matches(']');
            let bare = !t.is_empty()
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && t.starts_with(|c: char| c.is_ascii_alphabetic())
                && !matches!(t, "true" | "false" | "inf" | "nan");
            if bare {
                item.replacen(t, &format!("\"{t}\""), 1)
            } else {
                item.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(",");
    let mut table = toml::from_str::<toml::Table>(&format!("v = {quoted}"))
        .map_err(|e| format!("'{values}' is not a list of TOML values: {}", e.message()))?;
    match table.remove("v") {
        Some(v @ toml::Value::Array(_)) if table.is_empty() => Ok((path.to_string(), v)),
        _ => Err(format!("'{values}' is not a list of TOML values")),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_axis;

    #[test]
    fn sweep_set_values_read_as_lists() {
        let v = |text: &str| parse_axis(text).unwrap().1.to_string();
        assert_eq!(v("mppi.control_weight=0.05,0.08"), "[0.05, 0.08]");
        assert_eq!(v("mppi.control_weight=[0.05,0.08]"), "[0.05, 0.08]");
        assert_eq!(
            v("mppi.kp=[1000,1000],[2000,2000]"),
            "[[1000, 1000], [2000, 2000]]"
        );
        assert_eq!(
            v("mppi.sampling=antithetic,independent"),
            "[\"antithetic\", \"independent\"]"
        );
        assert_eq!(v("plant.sensor.fresh=false,true"), "[false, true]");
        assert!(parse_axis("mppi.kp").is_err());
        assert!(parse_axis("mppi.kp=[1,").is_err());
    }
}
