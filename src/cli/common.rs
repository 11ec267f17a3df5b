//! What several commands share: progress bars, printing a report, the `--mapping` value.

use indicatif::{ProgressBar, ProgressStyle};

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
