//! `ankle-mppi sweep-merge`: joins a sweep's shard files into one result file.

use std::path::PathBuf;

use ankle_mppi::study::sweep;

/// The arguments of `ankle-mppi sweep-merge`.
#[derive(Debug, clap::Args)]
pub struct SweepMergeArgs {
    /// The shard files (shard-K-of-M.csv; a shard's timing file, shard-K-of-M.timing.csv, is
    /// read beside it, and skipped when a glob passes it too).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged file.
    #[arg(long)]
    out: PathBuf,
}

/// Merges the shards and says how many rows went where, and what it noticed on the way (a
/// timing file passed as a shard and skipped, a shard without its timing file).
pub fn run(args: SweepMergeArgs) -> anyhow::Result<()> {
    let merged = sweep::merge(&args.shards, &args.out)?;
    for note in &merged.notes {
        eprintln!("note: {note}");
    }
    let shards = args.shards.len()
        - merged
            .notes
            .iter()
            .filter(|n| n.starts_with("skipped"))
            .count();
    eprintln!(
        "merged {shards} files: {} rows -> {}",
        merged.rows,
        args.out.display()
    );
    Ok(())
}
