//! `ankle-mppi inspect`: the model's facts, as text or JSON, and optionally its diagram.

use std::path::PathBuf;

use ankle_mppi::plant::Plant;
use ankle_mppi::study::figures;
use ankle_mppi::study::inspect::inspect;

use crate::cli::common::{RobotArgs, print_out};

/// The arguments of `ankle-mppi inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw a labelled diagram of the mechanism into this PNG file.
    #[arg(long)]
    diagram: Option<PathBuf>,
}

/// Prints the model's facts (and draws the diagram if asked).
pub fn run(args: InspectArgs) -> anyhow::Result<()> {
    let plant = Plant::load(args.robot.path()?)?;
    if let Some(path) = &args.diagram {
        figures::save_mechanism(&plant, path)?;
        eprintln!("wrote {}", path.display());
    }
    let facts = inspect(plant)?;
    if args.json {
        print_out(&serde_json::to_string_pretty(&facts)?)?;
    } else {
        print_out(&facts.to_string())?;
    }
    Ok(())
}
