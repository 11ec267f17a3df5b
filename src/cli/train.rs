//! `ankle-mppi train`: trains the mapping network on a dataset.

use std::path::PathBuf;

use ankle_mppi::mapping::dataset::{self, DEFAULT_DATASET};
use ankle_mppi::mapping::train::{self, TrainSettings};
use ankle_mppi::sim::experiment;

use crate::cli::common::{bar, print_out};

/// The arguments of `ankle-mppi train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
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
}

/// Trains the network, writes its weights and prints the report.
pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let rows = dataset::read_csv(&args.data)?;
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
    network.save(&args.out)?;
    print_out(&serde_json::to_string_pretty(&report)?)?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
