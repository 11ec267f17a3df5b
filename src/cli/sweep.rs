//! `ankle-mppi sweep`: runs a grid of one controller's settings over scenarios, in parallel,
//! resuming an interrupted sweep.

use std::path::PathBuf;

use ankle_mppi::plant::RobotManifest;
use ankle_mppi::study::sweep::{self, RunOptions, Shard, Sweep, SweepOverrides};

use crate::cli::common::{RobotArgs, print_out, work_bar};
use crate::cli::parse::parse_axis;

/// The robot the sweep's scenarios name (`robot = "..."`), if any.
///
/// # Errors
/// Scenarios that name different robots: a sweep runs one.
fn sweep_robot(sweep: &Sweep) -> anyhow::Result<Option<String>> {
    let mut robots: Vec<&str> = sweep
        .scenarios
        .iter()
        .filter_map(|s| s.scenario.robot.as_deref())
        .collect();
    robots.sort_unstable();
    robots.dedup();
    anyhow::ensure!(
        robots.len() <= 1,
        "the sweep's scenarios name different robots ({}): a sweep runs on one robot",
        robots.join(", ")
    );
    Ok(robots.first().map(|r| r.to_string()))
}

/// The arguments of `ankle-mppi sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The sweep file (scenarios/sweeps/*.toml); optional with --scenario.
    file: Option<PathBuf>,
    /// Base scenarios: names under --scenarios, or paths (comma-separated).
    #[arg(long, value_delimiter = ',')]
    scenario: Option<Vec<String>>,
    /// The controller (by name in the scenarios) whose settings the sweep varies, where no axis
    /// names one, e.g. with only plant axes or seeds (default: the file's, else "mppi").
    #[arg(long)]
    controller: Option<String>,
    /// Any axis by its path, as the file's `[axes]` table writes it, with its values as a
    /// TOML list (brackets optional): `--set mppi.control_weight=0.05,0.08`,
    /// `--set plant.sensor.delay_ticks=0,1,2`, `--set "mppi.kp=[1000,1000],[2000,2000]"`;
    /// repeatable, one axis once (under any of its names); each replaces the file's list.
    #[arg(long = "set", value_name = "PATH=VALUES", value_parser = parse_axis)]
    set: Vec<(String, toml::Value)>,
    /// Seeds of the runs that draw random numbers (default: each scenario's own).
    #[arg(long, value_delimiter = ',')]
    seeds: Option<Vec<u64>>,
    /// Move each event to 0.5 s (the scenarios hold still for 8 s first).
    #[arg(long)]
    shorten: bool,
    /// Metrics to plot (CSV column names).
    #[arg(long, value_delimiter = ',')]
    metrics: Option<Vec<String>>,
    /// The sweep's name (default: the file's, or "quick").
    #[arg(long)]
    name: Option<String>,
    /// Run the K-th of M slices of the grid (points with index = K-1 mod M), e.g. 3/8.
    #[arg(long)]
    shard: Option<Shard>,
    /// Print the M commands, one per line, that run the grid as M shards into
    /// `<out>/shard-K-of-M.csv` (one line per task of a Slurm array, HyperQueue or GNU
    /// parallel), which `sweep-merge` then joins; runs nothing.
    #[arg(long, value_name = "M", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    list_tasks: Option<u32>,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Start again instead of resuming an existing result file.
    #[arg(long)]
    fresh: bool,
    /// Run a grid of more than 10,000 runs or an hour of estimated work (refused otherwise,
    /// with the estimate).
    #[arg(long)]
    yes: bool,
    /// Output folder (default runs/sweep/<name>; the committed results/sweep/ is written by
    /// `reproduce`, or when named here).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The folder that scenario names refer to.
    #[arg(long, default_value = "scenarios")]
    scenarios: PathBuf,
    #[command(flatten)]
    robot: RobotArgs,
    /// Network weights for scenarios that name none.
    #[arg(long)]
    weights: Option<PathBuf>,
}

/// Loads the sweep (file and flags), runs its grid with a progress bar, says what it wrote and
/// prints the best settings.
pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    let SweepArgs {
        file,
        scenario,
        controller,
        set,
        seeds,
        shorten,
        metrics,
        name,
        shard,
        list_tasks,
        jobs,
        fresh,
        yes,
        out,
        scenarios,
        robot,
        weights,
    } = args;
    let overrides = SweepOverrides {
        name,
        scenarios: scenario,
        controller,
        seeds,
        shorten: shorten.then_some(true),
        plot_metrics: metrics,
        set,
    };
    let sweep = Sweep::load(file.as_deref(), &overrides, &scenarios)?;
    if let Some(m) = list_tasks {
        anyhow::ensure!(
            shard.is_none(),
            "--list-tasks prints the shards' commands itself: leave out --shard"
        );
        let base = out
            .clone()
            .unwrap_or_else(|| RunOptions::new(&sweep.name).out_dir);
        print_out(&task_lines(std::env::args().collect(), m, &base).join("\n"))?;
        return Ok(());
    }
    let mut opts = RunOptions::new(&sweep.name);
    opts.model = robot.path_or(sweep_robot(&sweep)?.as_deref())?;
    opts.weights = weights.unwrap_or(RobotManifest::of_model(&opts.model)?.network);
    opts.shard = shard;
    opts.jobs = jobs;
    opts.fresh = fresh;
    opts.yes = yes;
    if let Some(out) = out {
        opts.out_dir = out;
    }
    let progress = work_bar("sweep");
    let outcome = sweep::run(&sweep, &opts, &mut |p| {
        if p.done == 0 {
            // Before the first run: what it will take, so that a sweep that runs much longer
            // is seen to (the figures come after, bounded: report::plot's tick loops).
            progress.suspend(|| {
                eprintln!(
                    "{} runs to do, estimated {} on {} threads",
                    p.total,
                    estimate_words(p.estimate_s),
                    p.threads
                )
            });
        }
        progress.set_length(p.work_total.round() as u64);
        progress.set_position(p.work_done.round() as u64);
        progress.set_message(format!("{}/{} runs", p.done, p.total));
    })?;
    progress.finish_and_clear();
    eprintln!(
        "{} runs in {:.1} s on {} threads ({} already done); {} of {} grid points in {}",
        outcome.ran,
        outcome.seconds,
        outcome.threads,
        outcome.skipped,
        outcome.shard_points,
        outcome.grid_points,
        outcome.csv.display()
    );
    for w in &outcome.written {
        eprintln!("wrote {}", w.display());
    }
    if !outcome.summary.is_empty() {
        print_out(&sweep::best_settings_text(&sweep, &outcome.summary))?;
    }
    Ok(())
}

/// A time estimate in words: to a tenth of a second under two minutes (a quick sweep's is
/// under a second), else as [`sweep::duration_words`] says it.
fn estimate_words(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{seconds:.1} s")
    } else {
        sweep::duration_words(seconds)
    }
}

/// A word for a POSIX shell: as it is when it holds only safe characters, else single-quoted.
fn shell_word(w: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c);
    if !w.is_empty() && w.chars().all(safe) {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', "'\\''"))
    }
}

/// The `m` shard commands of this invocation (`argv`): its own arguments less `--list-tasks`,
/// `--out` and `--shard`, then `--shard k/m --out <base>`.
fn task_lines(argv: Vec<String>, m: u32, base: &std::path::Path) -> Vec<String> {
    let mut kept = Vec::new();
    let mut args = argv.into_iter();
    if let Some(program) = args.next() {
        kept.push(program);
    }
    while let Some(a) = args.next() {
        let flag = a.split_once('=').map_or(a.as_str(), |(f, _)| f);
        if matches!(flag, "--list-tasks" | "--out" | "--shard") {
            if !a.contains('=') {
                args.next();
            }
            continue;
        }
        kept.push(a);
    }
    let head: Vec<String> = kept.iter().map(|w| shell_word(w)).collect();
    (1..=m)
        .map(|k| {
            format!(
                "{} --shard {k}/{m} --out {}",
                head.join(" "),
                shell_word(&base.to_string_lossy())
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tasks_are_this_command_sharded_into_their_own_folders() {
        let argv = [
            "ankle-mppi",
            "sweep",
            "scenarios/sweeps/population.toml",
            "--list-tasks",
            "3",
            "--out=old",
            "--set",
            "mppi.kp=[1, 2]",
        ]
        .map(String::from)
        .to_vec();
        let lines = task_lines(argv, 3, std::path::Path::new("runs/pop"));
        assert_eq!(lines.len(), 3);
        assert_eq!(
            lines[1],
            "ankle-mppi sweep scenarios/sweeps/population.toml --set 'mppi.kp=[1, 2]' --shard 2/3 --out runs/pop"
        );
    }
}
