//! The `ankle-mppi` command line: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use ankle_mppi::dataset::{self, DEFAULT_DATASET, DatasetReport, DatasetSettings};
use ankle_mppi::episode::Pacing;
use ankle_mppi::experiment;
use ankle_mppi::reproduce::{self, Paths};
use ankle_mppi::plant::{DEFAULT_MODEL, Plant};
use ankle_mppi::scenario::{MappingKind, Scenario};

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
    /// Run a scenario: every controller it names on the same plant and reference.
    Run {
        /// The scenario file (scenarios/*.toml).
        scenario: PathBuf,
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Results root: files go to <out>/<scenario name>/.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Use this mapping instead of the scenario's.
        #[arg(long, value_enum)]
        mapping: Option<MappingArg>,
        /// Use this seed instead of the scenario's.
        #[arg(long)]
        seed: Option<u64>,
        /// Pace the loop on the wall clock at the plant's rate (1 kHz).
        #[arg(long)]
        realtime: bool,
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
        /// The results root.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Inspect { model, json } => {
            let plant = Plant::load(&model)?;
            let facts = ankle_mppi::inspect::inspect(plant)?;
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
        Command::Run {
            scenario,
            model,
            out,
            mapping,
            seed,
            realtime,
        } => {
            let (mut sc, reference) = Scenario::load(&scenario)?;
            if let Some(m) = mapping {
                sc.mapping = m.into();
            }
            if let Some(s) = seed {
                sc.seed = s;
            }
            let mut plant = Plant::load(&model)?;
            let pacing = if realtime {
                Pacing::RealTime
            } else {
                Pacing::AsFastAsPossible
            };
            let run = experiment::run_scenario(&mut plant, sc, reference, &scenario, pacing)?;
            let dir = reproduce::write_scenario_outputs(&out, &run)?;
            print_out(&experiment::metrics_table(&run))?;
            eprintln!(
                "wrote {}/{{trace.csv,timing.csv,metrics.json,response.png,compute_time.png}}",
                dir.display()
            );
        }
        Command::Reproduce {
            model,
            weights,
            scenarios,
            out,
        } => {
            let paths = Paths {
                model,
                weights,
                scenarios,
                results: out,
            };
            let summary = reproduce::reproduce(&paths, &mut |line| eprintln!("{line}"))?;
            eprintln!("done in {:.1} s", summary.seconds);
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
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
