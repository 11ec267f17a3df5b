//! `ankle-mppi tune`: the one tuning protocol (`study::protocol`) for every controller on
//! every profile.

use std::path::PathBuf;

use ankle_mppi::study::paths::Paths;
use ankle_mppi::study::protocol::{self, CONTROLLERS, Options, PROFILES};

use crate::cli::common::{RobotArgs, print_out};

/// The arguments of `ankle-mppi tune`.
#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// The controllers to tune, by their names in the scenario files (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = CONTROLLERS.map(String::from))]
    controllers: Vec<String>,
    /// The robots to tune on: `[plant]` profiles (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = PROFILES.map(String::from))]
    profiles: Vec<String>,
    /// Trials per controller and profile: the start, then CMA-ES's generations of 9 (the
    /// same for every controller: that is the protocol).
    #[arg(long, default_value_t = protocol::BUDGET)]
    budget: usize,
    /// CMA-ES's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads, each with its own plant (default: the CPUs, at most 4).
    #[arg(long)]
    jobs: Option<usize>,
    #[command(flatten)]
    robot: RobotArgs,
    /// The network weights.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// The folder of scenario files (the trials' steps: step, step_limit_above,
    /// step_limit_below).
    #[arg(long, default_value = "scenarios")]
    scenarios: PathBuf,
    /// Where the trials go: <out>/<profile>/<controller>/{trials.csv, best.toml},
    /// <out>/<profile>/pareto.png, <out>/summary.md.
    #[arg(long, default_value = "results/tuning")]
    out: PathBuf,
}

/// Runs the protocol and prints the summary table.
pub fn run(args: TuneArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.jobs != Some(0),
        "--jobs 0: at least one worker is needed"
    );
    let threads = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get().min(4)));
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    anyhow::ensure!(
        threads <= 4 * cpus,
        "--jobs {threads} on {cpus} CPUs: at most {} workers",
        4 * cpus
    );
    let paths = Paths {
        model: args.robot.path()?,
        weights: args.weights.unwrap_or(args.robot.manifest()?.network),
        scenarios: args.scenarios,
        results: args.out.clone(),
    };
    let opts = Options {
        budget: args.budget,
        seed: args.seed,
        threads,
    };
    let all = protocol::run(
        &paths,
        &args.profiles,
        &args.controllers,
        &opts,
        &args.out,
        &mut |line| eprintln!("{line}"),
    )?;
    print_out(&protocol::markdown(&all))
}
