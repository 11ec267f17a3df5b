//! `ankle-mppi mapping-study`: its arguments and the call into
//! [`ankle_mppi::study::mapping_study`].

use std::path::PathBuf;

use crate::cli::common::RobotArgs;
use ankle_mppi::study::mapping_study::{self, NetworkSpec, STUDY_WEIGHTS_DIR, StudyOptions};
use ankle_mppi::study::paths::Paths;

/// The arguments of `ankle-mppi mapping-study`.
#[derive(Debug, clap::Args)]
pub struct MappingStudyArgs {
    /// Retrain every network of the study first (minutes), overwriting its weights file.
    #[arg(long)]
    train: bool,
    /// Only these networks, comma-separated names such as 2-32-16-2-relu,2-32-16-2-tanh
    /// (default: all eight).
    #[arg(long, value_delimiter = ',', value_parser = parse_network)]
    networks: Vec<NetworkSpec>,
    /// The study's weights folder.
    #[arg(long, default_value = STUDY_WEIGHTS_DIR)]
    weights_dir: PathBuf,
    /// The training dataset (default: the robot's).
    #[arg(long)]
    data: Option<PathBuf>,
    /// The results root; the study writes <out>/mapping_study/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    #[command(flatten)]
    robot: RobotArgs,
    /// The scenarios folder (step.toml and step_limit_below.toml are run).
    #[arg(long, default_value = "scenarios")]
    scenarios: PathBuf,
}

fn parse_network(text: &str) -> Result<NetworkSpec, String> {
    NetworkSpec::parse(text).map_err(|e| e.to_string())
}

/// Runs the study and prints where it wrote.
///
/// # Errors
/// As [`mapping_study::run`].
pub fn run(args: MappingStudyArgs) -> anyhow::Result<()> {
    let manifest = args.robot.manifest()?;
    let opts = StudyOptions {
        networks: if args.networks.is_empty() {
            NetworkSpec::all()
        } else {
            args.networks
        },
        weights_dir: args.weights_dir,
        dataset: args.data.unwrap_or(manifest.dataset),
        train: args.train,
        ..StudyOptions::default()
    };
    let paths = Paths {
        model: args.robot.path()?,
        weights: manifest.network,
        scenarios: args.scenarios,
        results: args.out,
    };
    let (study, _) = mapping_study::run(&paths, &opts, &mut |line| eprintln!("{line}"))?;
    print!("{}", mapping_study::markdown(&study));
    eprintln!(
        "wrote {}/",
        mapping_study::out_dir(&paths.results).display()
    );
    Ok(())
}
