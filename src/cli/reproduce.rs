//! `ankle-mppi reproduce`: regenerates results/, or with `--check` compares a fresh
//! regeneration with it.

use std::path::PathBuf;

use ankle_mppi::study::check::{compare_folders, report};
use ankle_mppi::study::paths::Paths;
use ankle_mppi::study::reproduce;

use crate::cli::common::{RobotArgs, print_out};

/// The arguments of `ankle-mppi reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// The network weights.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// The folder of scenario files.
    #[arg(long, default_value = "scenarios")]
    scenarios: PathBuf,
    /// The results root (with --check: the committed results to compare with); default
    /// results/, and results/robots/<name>/ for a robot other than today's ankle, so that
    /// another robot's results never overwrite the committed ones.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Regenerate into a temporary folder and compare every deterministic file with the
    /// one under --out, byte for byte (measured files are listed, not compared); exit 1 on
    /// any difference. --out is not written.
    #[arg(long)]
    check: bool,
}

fn copy_tree(from: &std::path::Path, to: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target)?;
        }
    }
    Ok(())
}

/// Regenerates the results (into a temporary folder with `--check`, then compared).
pub fn run(args: ReproduceArgs) -> anyhow::Result<()> {
    let ReproduceArgs {
        robot,
        weights,
        scenarios,
        out,
        check,
    } = args;
    let manifest = robot.manifest()?;
    let out = out.unwrap_or_else(|| {
        if manifest.is_default() {
            PathBuf::from("results")
        } else {
            PathBuf::from("results/robots").join(&manifest.name)
        }
    });
    anyhow::ensure!(
        !check || out.is_dir(),
        "--check compares with the committed results, but {} is not a folder",
        out.display()
    );
    // With --check the reproduction goes to a temporary folder, compared with --out.
    let fresh = std::env::temp_dir().join(format!("ankle-mppi-check-{}", std::process::id()));
    let results = if check { fresh.clone() } else { out.clone() };
    if check {
        let _ = std::fs::remove_dir_all(&fresh);
        // The tuning protocol's outcome is an input of the population study (`ankle-mppi
        // tune` writes it, not `reproduce`): the fresh run reads the committed one.
        let tuning = out.join("tuning");
        if tuning.is_dir() {
            copy_tree(&tuning, &fresh.join("tuning"))?;
        }
    }
    let weights = weights.unwrap_or(manifest.network);
    let paths = Paths {
        model: robot.path()?,
        weights,
        scenarios,
        results,
    };
    let summary = reproduce::reproduce(&paths, &mut |line| eprintln!("{line}"))?;
    if check {
        let checks = compare_folders(&out, &fresh)?;
        print_out(&report(&checks))?;
        if checks.iter().any(|c| c.state.is_difference()) {
            anyhow::bail!(
                "the new results differ from {} (the new ones are kept in {})",
                out.display(),
                fresh.display()
            );
        }
        let _ = std::fs::remove_dir_all(&fresh);
        eprintln!("every deterministic file of {} reproduced", out.display());
    } else {
        eprintln!("done in {:.1} s", summary.seconds);
    }
    Ok(())
}
