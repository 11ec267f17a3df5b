//! `ankle-mppi identify`: measures MPPI's actuator-loop model on a robot by experiments and
//! writes it where an MPPI table's `model_file` can name it (src/study/identify/).

use std::path::PathBuf;

use anyhow::{Context, bail};

use ankle_mppi::plant::Plant;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::identify::{self, Plan, output};

use crate::cli::common::{RobotArgs, print_out};

/// The arguments of `ankle-mppi identify`.
#[derive(Debug, clap::Args)]
pub struct IdentifyArgs {
    /// The robot: a `[plant]` profile (ideal, hardware).
    #[arg(long, conflicts_with = "scenario")]
    profile: Option<String>,
    /// Or the robot of this scenario's `[plant]` table (its faults are not injected).
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// The seed of the experiments and the robot's noise (default: the scenario's, else 1).
    #[arg(long)]
    seed: Option<u64>,
    /// The output folder (default results/identify/<profile or scenario file stem>/).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    robot: RobotArgs,
    /// The short plan of the tests (a 3 x 3 grid, 2 s of excitation).
    #[arg(long)]
    quick: bool,
}

/// Runs the experiments and writes `model.toml`, `experiments.csv` and `prediction.png`.
pub fn run(args: IdentifyArgs) -> anyhow::Result<()> {
    // Every input checked before any work.
    let (table, stem, scenario_seed) = match (&args.profile, &args.scenario) {
        (_, Some(file)) => {
            let (sc, _) = Scenario::load(file)?;
            let stem = file
                .file_stem()
                .and_then(|s| s.to_str())
                .with_context(|| {
                    format!("{}: no file name to name the results by", file.display())
                })?
                .to_string();
            (sc.plant.clone(), stem, Some(sc.seed))
        }
        (profile, None) => {
            let name = profile.as_deref().unwrap_or("ideal");
            (PlantTable::profile(name)?, name.to_string(), None)
        }
    };
    let seed = args.seed.or(scenario_seed).unwrap_or(1);
    let dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("results/identify").join(&stem));
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: exists and is not a folder", dir.display());
    }
    let mut plant = Plant::load(args.robot.path()?)?;
    let plan = if args.quick {
        Plan::quick()
    } else {
        Plan::standard()
    };
    let id = identify::identify(&mut plant, table.spec(), seed, &plan, &stem)?;
    let files = output::write(&dir, &id)?;
    let m = &id.model;
    let p = &id.fit.prediction_20ms;
    let mut text = format!(
        "identified '{stem}' (seed {seed}):\n  inertia {:.5?} kg m^2, viscous {:.4?} N m s/rad, Coulomb {:.3?} N m\n  \
         load {:.4?} N m, slopes {:.3?} / {:.3?} N m/rad\n  dead time {} ticks, bandwidth {}\n  \
         20 ms open loop: identified {:.2} mrad RMS ({:.2} max), kinematic {:.2} RMS ({:.2} max)",
        m.inertia_kgm2.0,
        m.viscous_nms.0,
        m.coulomb_nm.0,
        m.load_nm.0,
        m.load_slope_left.0,
        m.load_slope_right.0,
        m.delay_ticks,
        m.bandwidth_hz
            .map_or("none".to_string(), |f| format!("{f:.0} Hz")),
        p.identified_rms_mrad,
        p.identified_max_mrad,
        p.kinematic_rms_mrad,
        p.kinematic_max_mrad,
    );
    for f in files {
        text.push_str(&format!("\n  wrote {}", f.display()));
    }
    print_out(&text)
}
