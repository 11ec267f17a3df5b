//! `ankle-mppi mapping-report`: Fig. 3, the network's and the exact map's joint estimates
//! against MuJoCo's truth.

use std::path::PathBuf;

use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::study::reproduce;

use crate::cli::common::{RobotArgs, print_out};

/// The arguments of `ankle-mppi mapping-report`.
#[derive(Debug, clap::Args)]
pub struct MappingReportArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// The network weights.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "results/mapping")]
    out: PathBuf,
}

/// Writes the report's trace, figure and summary, and prints both mappings' errors.
pub fn run(args: MappingReportArgs) -> anyhow::Result<()> {
    let mut plant = Plant::load(args.robot.path()?)?;
    let geometry = plant.geometry()?;
    let weights = args.weights.unwrap_or(args.robot.manifest()?.network);
    let network = MappingNetwork::load(&weights)?;
    network.check_workspace(&geometry)?;
    let exact = ExactMapping::new(geometry);
    let (net, exact) = reproduce::write_mapping_report(&mut plant, &network, &exact, &args.out)?;
    print_out(&format!("network: {net:?}\nexact: {exact:?}"))?;
    eprintln!(
        "wrote {}/{{trace.csv,estimation.png,summary.json}}",
        args.out.display()
    );
    Ok(())
}
