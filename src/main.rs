//! The `ankle-mppi` command line: parses arguments and calls the library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;
use cli::bench::BenchArgs;
use cli::dataset::DatasetArgs;
use cli::identify::IdentifyArgs;
use cli::inspect::InspectArgs;
use cli::mapping_report::MappingReportArgs;
use cli::mapping_study::MappingStudyArgs;
use cli::new_scenario::NewScenarioArgs;
use cli::render::RenderArgs;
use cli::reproduce::ReproduceArgs;
use cli::run::RunArgs;
use cli::sweep::SweepArgs;
use cli::sweep_merge::SweepMergeArgs;
use cli::train::TrainArgs;
use cli::tune::TuneArgs;
use cli::tune_pd::TunePdArgs;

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
    Inspect(InspectArgs),
    /// Sweep both actuators over their range in the simulator and record the joint angles
    /// (the network's training data).
    Dataset(DatasetArgs),
    /// Train the 2-32-16-2 mapping network on a dataset (seeded: the same seed and data give
    /// the same weights).
    Train(TrainArgs),
    /// Fig. 3: drive the plant along cubic splines and compare the network's (and the exact
    /// map's) joint estimates from actuator measurements with MuJoCo's truth.
    MappingReport(MappingReportArgs),
    /// Search the PD baseline's gains (or, with --mppi, MPPI's actuator PD gains) for the least step IAE on a plant profile (see src/study/tuning.rs).
    TunePd(TunePdArgs),
    /// The one tuning protocol: every controller's tunable settings searched by CMA-ES with
    /// the same trial budget on every profile, scored by IAE over the three steps of Figs. 4-5
    /// over 3 seeds, subject to admissibility (violation, overshoot, saturation); writes
    /// results/tuning/ (trials, best settings, Pareto figures; src/study/protocol/mod.rs).
    Tune(TuneArgs),
    /// Run a scenario: every controller it names on the same plant and reference.
    Run(RunArgs),
    /// Measure MPPI's actuator-loop model on a robot (a profile or a scenario's plant) by
    /// experiments through the robot interface; write <out>/model.toml (its [model] for an MPPI
    /// table's model_file), experiments.csv and prediction.png (docs/identify.md).
    Identify(IdentifyArgs),
    /// Time the MPPI tick (paper setting and an N x T grid), the network, a MuJoCo step and a
    /// 10 s episode; print a table, write <out>/bench.json and <out>/scaling.png.
    Bench(BenchArgs),
    /// Print a commented scenario file to start from: every key with its unit and default,
    /// the paper's values (docs/scenarios.md is the reference of every key).
    NewScenario(NewScenarioArgs),
    /// Regenerate everything in results/: Figs. 3-8, the PD search, the summary.
    Reproduce(ReproduceArgs),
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
    SweepMerge(SweepMergeArgs),
}

fn run() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Inspect(args) => cli::inspect::run(args),
        Command::Dataset(args) => cli::dataset::run(args),
        Command::Train(args) => cli::train::run(args),
        Command::MappingReport(args) => cli::mapping_report::run(args),
        Command::TunePd(args) => cli::tune_pd::run(args),
        Command::Tune(args) => cli::tune::run(args),
        Command::Run(args) => cli::run::run(args),
        Command::Identify(args) => cli::identify::run(args),
        Command::Bench(args) => cli::bench::run(args),
        Command::NewScenario(args) => cli::new_scenario::run(args),
        Command::Reproduce(args) => cli::reproduce::run(args),
        Command::Sweep(args) => cli::sweep::run(*args),
        Command::Render(args) => cli::render::run(*args),
        Command::MappingStudy(args) => cli::mapping_study::run(*args),
        Command::SweepMerge(args) => cli::sweep_merge::run(args),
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
