//! `ankle-mppi dataset`: sweeps both actuators in the simulator and writes the network's
//! training data.

use std::path::{Path, PathBuf};

use anyhow::Context;

use ankle_mppi::mapping::dataset::{self, DatasetReport, DatasetSettings};
use ankle_mppi::plant::Plant;

use crate::cli::common::{RobotArgs, bar, print_out};

/// The arguments of `ankle-mppi dataset`.
#[derive(Debug, clap::Args)]
pub struct DatasetArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Where to write the CSV (default: the robot's dataset, assets/mapping_dataset.csv for
    /// today's ankle).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Grid points per actuator axis.
    #[arg(long, default_value_t = DatasetSettings::default().grid)]
    grid: usize,
}

/// Sweeps the actuators, writes the CSV and prints the report.
pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    let mut plant = Plant::load(args.robot.path()?)?;
    let settings = DatasetSettings {
        grid: args.grid,
        ..DatasetSettings::default()
    };
    let out = args
        .out
        .map_or_else(|| args.robot.manifest().map(|m| m.dataset), Ok)?;
    let report = make_dataset(&mut plant, &settings, &out)
        .with_context(|| format!("--grid {}", args.grid))?;
    print_out(&serde_json::to_string_pretty(&report)?)?;
    Ok(())
}

/// Sweeps the actuators with a progress bar, writes the rows to `out` and says what it wrote.
fn make_dataset(
    plant: &mut Plant,
    settings: &DatasetSettings,
    out: &Path,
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
