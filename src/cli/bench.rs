//! `ankle-mppi bench`: times the MPPI tick, the network, a MuJoCo step and an episode.

use std::path::PathBuf;

use ankle_mppi::study::bench::{self, BenchSettings};

use crate::cli::common::{RobotArgs, print_out};

/// The arguments of `ankle-mppi bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Output folder.
    #[arg(long, default_value = "results/bench")]
    out: PathBuf,
    /// Worker threads of the multi-threaded comparison.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    #[command(flatten)]
    robot: RobotArgs,
}

/// Runs the benchmarks, writes their files and prints the table.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let settings = BenchSettings {
        threads: args.threads,
        model: args.robot.path()?,
        weights: args.robot.manifest()?.network,
        ..Default::default()
    };
    let report = bench::run(&settings, &mut |line| eprintln!("{line}"))?;
    bench::write(&report, &args.out)?;
    print_out(&bench::table(&report))?;
    eprintln!(
        "wrote {}/{{bench.json,bench.txt,scaling.png}}",
        args.out.display()
    );
    Ok(())
}
