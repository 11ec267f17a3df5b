//! What several commands share: progress bars, printing a report, the `--mapping` value,
//! the `--robot` / `--model` pair.

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};

use ankle_mppi::plant::DEFAULT_MODEL;
use ankle_mppi::plant::manifest::RobotManifest;
use ankle_mppi::sim::scenario::MappingKind;

/// The mapping named on the command line.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum MappingArg {
    /// The trained network.
    Network,
    /// The exact Newton-Raphson map.
    Exact,
}

impl From<MappingArg> for MappingKind {
    fn from(m: MappingArg) -> Self {
        match m {
            MappingArg::Network => MappingKind::Network,
            MappingArg::Exact => MappingKind::Exact,
        }
    }
}

/// A bar over `total` items.
pub fn bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{what:>10} [{{bar:40}}] {{pos}}/{{len}} {{elapsed}} (eta {{eta}})"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

/// A bar over estimated work (not items), so the time estimate weighs long runs; the message
/// counts the items.
pub fn work_bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{what:>10} [{{bar:40}}] {{msg}} {{elapsed}} (eta {{eta}})"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

/// Prints a report to stdout; a closed pipe (`ankle-mppi inspect | head`) is not an error.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// Which robot a command runs: `--robot NAME|PATH` (a manifest) or `--model PATH` (an MJCF
/// model with the default robot's names); neither: today's ankle.
#[derive(Debug, Clone, clap::Args)]
pub struct RobotArgs {
    /// The robot: a committed robot's name (assets/robots/NAME/robot.toml), a robot manifest
    /// file or a robot's folder (default: ankle_fourbar, today's ankle; docs/robots.md).
    #[arg(long, value_name = "NAME|PATH", conflicts_with = "model")]
    pub robot: Option<String>,
    /// An MJCF model with the default robot's names (default: assets/ankle_fourbar.xml, the
    /// bundled copy from any folder).
    #[arg(long, value_name = "PATH")]
    pub model: Option<PathBuf>,
}

impl RobotArgs {
    /// What `Plant::load` loads: the manifest `--robot` names, the `--model`, else
    /// `scenario_robot` (a scenario's `robot = "..."`), else the default model.
    ///
    /// # Errors
    /// A robot that cannot be found, naming the committed ones.
    pub fn path_or(&self, scenario_robot: Option<&str>) -> anyhow::Result<PathBuf> {
        if let Some(model) = &self.model {
            return Ok(model.clone());
        }
        match self.robot.as_deref().or(scenario_robot) {
            Some(robot) => Ok(RobotManifest::find(robot)?),
            None => Ok(PathBuf::from(DEFAULT_MODEL)),
        }
    }

    /// [`RobotArgs::path_or`] with no scenario.
    ///
    /// # Errors
    /// As that.
    pub fn path(&self) -> anyhow::Result<PathBuf> {
        self.path_or(None)
    }

    /// The robot's manifest (the default robot's for a plain `--model`): its network and
    /// dataset are the defaults of `--weights`, `--data` and `--out`.
    ///
    /// # Errors
    /// A manifest that cannot be found or read.
    pub fn manifest(&self) -> anyhow::Result<RobotManifest> {
        Ok(RobotManifest::of_model(&self.path()?)?)
    }
}
