//! `ankle-mppi mapping-report`: Fig. 3, the network's and the exact map's joint estimates
//! against MuJoCo's truth, and their Jacobians against the simulator's finite differences.

use std::path::PathBuf;

use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::mapping::jacobian_check::JacobianCheck;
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
    let (net, exact_errors) =
        reproduce::write_mapping_report(&mut plant, &network, &exact, &args.out)?;
    let jacobian = reproduce::write_jacobian_check(&mut plant, &network, &exact, &args.out)?;
    print_out(&format!(
        "network: {net:?}\nexact: {exact_errors:?}\n{}",
        jacobian_lines(&jacobian)
    ))?;
    eprintln!(
        "wrote {}/{{trace.csv,estimation.png,summary.json,jacobian.json}}",
        args.out.display()
    );
    anyhow::ensure!(
        jacobian.passes(),
        "a mapping's Jacobian misses the simulator's by more than {:.0} % RMS or {:.0} % at a \
         pose (jacobian.json)",
        jacobian.bound_rms * 100.0,
        jacobian.bound_max * 100.0
    );
    Ok(())
}

/// The Jacobian check, a line per mapping.
fn jacobian_lines(check: &JacobianCheck) -> String {
    check
        .mappings
        .iter()
        .map(|m| {
            format!(
                "{} Jacobian vs the simulator's finite differences ({} poses): relative error \
                 RMS {:.2} %, max {:.2} % at (pitch {:+.3}, roll {:+.3}) rad; bounds {:.0} % and {:.0} %: {}",
                m.mapping,
                check.poses,
                m.rel_rms * 100.0,
                m.rel_max * 100.0,
                m.worst_pose_rad[0],
                m.worst_pose_rad[1],
                check.bound_rms * 100.0,
                check.bound_max * 100.0,
                if m.passes { "passes" } else { "FAILS" }
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}
