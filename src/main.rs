//! The `ankle-mppi` command line: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

use ankle_mppi::plant::{DEFAULT_MODEL, Plant};

/// Real-time MPPI control of a humanoid parallel ankle, simulated in MuJoCo.
#[derive(Debug, Parser)]
#[command(name = "ankle-mppi", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the model's facts: ranges, limits, masses, loop closure, coupling.
    Inspect {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Regenerate everything in results/.
    Reproduce {
        /// The MJCF model.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
    },
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Inspect { model, json } => {
            let plant = Plant::load(&model)?;
            let facts = ankle_mppi::inspect::inspect(plant)?;
            if json {
                print_out(&serde_json::to_string_pretty(&facts)?)?;
            } else {
                print_out(&facts.to_string())?;
            }
        }
        Command::Reproduce { model } => {
            let plant = Plant::load(&model)?;
            let facts = ankle_mppi::inspect::inspect(plant)?;
            let json = serde_json::to_string_pretty(&facts)?;
            let path = PathBuf::from("results/model.json");
            std::fs::create_dir_all("results")?;
            let tmp = path.with_extension("json.tmp");
            std::fs::write(&tmp, json).with_context(|| format!("writing {}", tmp.display()))?;
            std::fs::rename(&tmp, &path)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// Prints a report to stdout; a closed pipe (`ankle-mppi inspect | head`) is not an error.
fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
