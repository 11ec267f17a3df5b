//! `ankle-mppi sweep-merge`: joins a sweep's shard files into one result file.

use std::path::PathBuf;

use ankle_mppi::study::sweep;

/// The arguments of `ankle-mppi sweep-merge`.
#[derive(Debug, clap::Args)]
pub struct SweepMergeArgs {
    /// The shard files (shard-K-of-M.csv).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged file.
    #[arg(long)]
    out: PathBuf,
}

/// Merges the shards and says how many rows went where.
pub fn run(args: SweepMergeArgs) -> anyhow::Result<()> {
    let n = sweep::merge(&args.shards, &args.out)?;
    eprintln!(
        "merged {} files: {n} rows -> {}",
        args.shards.len(),
        args.out.display()
    );
    Ok(())
}
