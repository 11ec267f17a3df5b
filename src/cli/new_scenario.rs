//! `ankle-mppi new-scenario`: prints a commented scenario file to start from.

use ankle_mppi::sim::template::template;

use crate::cli::common::print_out;

/// The arguments of `ankle-mppi new-scenario`.
#[derive(Debug, clap::Args)]
pub struct NewScenarioArgs {
    /// The reference: step, spline or sine.
    #[arg(long, default_value = "step")]
    kind: String,
}

/// Prints the template of the reference kind.
pub fn run(args: NewScenarioArgs) -> anyhow::Result<()> {
    let text = template(&args.kind).map_err(anyhow::Error::msg)?;
    print_out(&text)
}
