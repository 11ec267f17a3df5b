//! `ankle-mppi tune-pd`: searches the PD baseline's gains, or MPPI's actuator PD gains.

use std::path::PathBuf;

use ankle_mppi::control::kind::BuildContext;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::sim::experiment;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::tuning;

use crate::cli::common::{MappingArg, RobotArgs, print_out};

/// The arguments of `ankle-mppi tune-pd`.
#[derive(Debug, clap::Args)]
pub struct TunePdArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// The mapping whose Jacobian the PD uses.
    #[arg(long, value_enum, default_value = "network")]
    mapping: MappingArg,
    /// The network weights.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// The robot the trials run on: a `[plant]` profile (ideal, hardware).
    #[arg(long, default_value = "ideal")]
    profile: String,
    /// Search MPPI's actuator PD gains (kp, kd) instead, the other MPPI settings those of
    /// this scenario's `mppi` controller.
    #[arg(long, value_name = "SCENARIO")]
    mppi: Option<PathBuf>,
}

/// Runs the search and prints the best gains.
pub fn run(args: TunePdArgs) -> anyhow::Result<()> {
    let mut plant = Plant::load(args.robot.path()?)?;
    let geometry = plant.geometry()?;
    let map = experiment::load_mapping(
        args.mapping.into(),
        Some(&args.weights.unwrap_or(plant.manifest().network.clone())),
        &geometry,
    )?;
    let table = PlantTable::profile(&args.profile)?;
    let line = if let Some(file) = args.mppi {
        let (sc, _) = Scenario::load(&file)?;
        let Some(spec) = sc.controllers.iter().find(|c| c.name == "mppi") else {
            anyhow::bail!(
                "{}: no controller named 'mppi' (its controllers: {})",
                file.display(),
                sc.controller_names()
            );
        };
        let ctx = BuildContext {
            mapping: map,
            seed: sc.seed,
            enforce_deadline: false,
        };
        let r = tuning::tune_mppi(&mut plant, spec, &ctx, table.spec(), sc.seed)?;
        format!(
            "best MPPI actuator kp {} kd {}, IAE {:.4e} rad s ({} trials)",
            r.kp,
            r.kd,
            r.best_iae_rad_s,
            r.trials.len()
        )
    } else {
        let r = tuning::tune_pd(&mut plant, map, table.spec(), 1)?;
        format!(
            "best kp {:?} kd {:?}, IAE {:.4e} rad s ({} trials)",
            r.best.kp,
            r.best.kd,
            r.best_iae_rad_s,
            r.trials.len()
        )
    };
    print_out(&line)
}
