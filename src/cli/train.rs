//! `ankle-mppi train`: trains the mapping network on a dataset.

use std::path::PathBuf;

use ankle_mppi::mapping::dataset;
use ankle_mppi::mapping::network::ACCURACY_BOUND_RAD;
use ankle_mppi::mapping::train::{self, TrainSettings};

use crate::cli::common::{RobotArgs, bar, print_out};

/// The arguments of `ankle-mppi train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Whose dataset and network the defaults of --data and --out are.
    #[command(flatten)]
    robot: RobotArgs,
    /// The dataset CSV (from `ankle-mppi dataset`; default: the robot's,
    /// assets/mapping_dataset.csv for today's ankle).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Where to write the weights (default: the robot's network, assets/mapping_nn.json for
    /// today's ankle).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seed of the initialisation, split and shuffles.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Largest number of epochs.
    #[arg(long)]
    epochs: Option<usize>,
}

/// Trains the network, writes its weights and prints the report.
pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let manifest = args.robot.manifest()?;
    let data = args.data.unwrap_or(manifest.dataset);
    let out = args.out.unwrap_or(manifest.network);
    let rows = dataset::read_csv(&data)?;
    let samples = dataset::samples(&rows);
    let mut settings = TrainSettings {
        seed: args.seed,
        ..TrainSettings::default()
    };
    if let Some(e) = args.epochs {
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
    if report
        .validation_rmse
        .iter()
        .any(|r| r.is_nan() || *r > ACCURACY_BOUND_RAD)
    {
        eprintln!(
            "warning: the validation RMSE ({:.2}, {:.2}) mrad misses the bound of {} mrad: \
             run and sweep refuse this network (train longer, or sample a denser dataset)",
            report.validation_rmse[0] * 1e3,
            report.validation_rmse[1] * 1e3,
            ACCURACY_BOUND_RAD * 1e3
        );
    }
    Ok(())
}
