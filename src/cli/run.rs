//! `ankle-mppi run`: runs a scenario's controllers, optionally paced in real time, and writes
//! its outputs.

use std::path::{Path, PathBuf};

use ankle_mppi::plant::Plant;
use ankle_mppi::sim::bundled::load_scenario;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment;
use ankle_mppi::sim::os::RealtimeRequest;
use ankle_mppi::sim::scenario::{MappingKind, Scenario};
use ankle_mppi::study::figures::write_scenario_outputs;

use crate::cli::common::{MappingArg, RobotArgs, print_out};
use crate::cli::parse::parse_setting;

/// The arguments of `ankle-mppi run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// A scenario file, or the name of a committed scenario (`step`: scenarios/step.toml
    /// here if it exists, else the copy compiled into the binary).
    scenario: PathBuf,
    #[command(flatten)]
    robot: RobotArgs,
    /// Results root: files go to <out>/<scenario name>/. The default, runs/, keeps a run
    /// away from the committed results/, which only `reproduce` writes.
    #[arg(long, default_value = "runs")]
    out: PathBuf,
    /// Use this mapping instead of the scenario's.
    #[arg(long, value_enum)]
    mapping: Option<MappingArg>,
    /// Use this seed instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Set a controller's setting by path, e.g. `--set mppi.temperature=1.0` or
    /// `--set pd.kp=[1000,1000]` (the value in TOML); repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_setting)]
    set: Vec<(String, toml::Value)>,
    /// Pace the loop on the wall clock at the plant's rate (1 kHz).
    #[arg(long)]
    realtime: bool,
    /// With --realtime: pin the loop to this CPU (sched_setaffinity).
    #[arg(long, value_name = "CPU", requires = "realtime")]
    pin_cpu: Option<usize>,
    /// With --realtime: run the loop under SCHED_FIFO at this priority (1-99); refused by
    /// the OS without CAP_SYS_NICE, and then the run goes on at normal priority.
    #[arg(long, value_name = "PRIORITY", requires = "realtime")]
    fifo: Option<i32>,
    /// With --realtime: lock the process's memory in RAM (mlockall).
    #[arg(long, requires = "realtime")]
    mlock: bool,
    /// With --realtime: sleep on each slot's absolute start (clock_nanosleep) until 50 us
    /// before it, then spin, instead of spinning the whole wait; on by itself under a
    /// granted --fifo, whose spinning thread the kernel throttles.
    #[arg(long, requires = "realtime")]
    sleep: bool,
    /// Seeds of the spread bands in response.png and band.csv, the scenario's seed included
    /// (the seeded controllers run again under each; 1: no bands). A real-time run has none.
    #[arg(long, default_value_t = ankle_mppi::sim::spread::SPREAD_SEEDS)]
    spread_seeds: usize,
    /// Exit 0 even when a controller's run is degraded (on a fallback for more than 1 % of
    /// its ticks); the outputs are written and marked either way.
    #[arg(long)]
    allow_degraded: bool,
}

/// Runs the scenario, prints its metrics table and writes its trace and figures.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let os = RealtimeRequest {
        cpu: args.pin_cpu,
        fifo: args.fifo,
        lock_memory: args.mlock,
    };
    os.check().map_err(anyhow::Error::msg)?;
    let (mut sc, reference, scenario) = load_scenario(&args.scenario, Path::new("scenarios"))?;
    // The command line's changes to the file, as given, for the run's provenance record.
    let mut overrides = Vec::new();
    if let Some(m) = args.mapping {
        sc.mapping = m.into();
        let name = match sc.mapping {
            MappingKind::Network => "network",
            MappingKind::Exact => "exact",
        };
        overrides.push(format!("--mapping {name}"));
    }
    if let Some(s) = args.seed {
        sc.seed = s;
        overrides.push(format!("--seed {s}"));
    }
    for (path, value) in args.set {
        overrides.push(format!("--set {path}={value}"));
        sc.set(&path, value)
            .map_err(|e| anyhow::anyhow!("--set {e}"))?;
    }
    refuse_inherited_pinning(&os, &sc)?;
    let mut plant = Plant::load(args.robot.path_or(sc.robot.as_deref())?)?;
    let applied = os.apply();
    for note in &applied.notes {
        eprintln!("real time: {note}");
    }
    let pacing = match (args.realtime, args.sleep || applied.fifo) {
        (false, _) => Pacing::AsFastAsPossible,
        (true, false) => Pacing::RealTime,
        (true, true) => Pacing::RealTimeSleeping,
    };
    let run = experiment::run_scenario(&mut plant, sc, reference, &scenario, pacing)?;
    let started = std::time::Instant::now();
    let spread = ankle_mppi::sim::spread::seed_spread(&mut plant, &run, args.spread_seeds)?;
    if let Some(s) = &spread {
        eprintln!(
            "spread over {} seeds: {} banded ({} more runs each) in {:.1} s",
            s.seeds.len(),
            s.bands.len(),
            s.seeds.len() - 1,
            started.elapsed().as_secs_f64()
        );
    }
    let (dir, written) = write_scenario_outputs(&args.out, &run, spread.as_ref(), &overrides)?;
    print_out(&experiment::metrics_table(&run))?;
    eprintln!("wrote {}/{{{}}}", dir.display(), written.join(","));
    let degraded: Vec<String> = run
        .traces
        .iter()
        .zip(&run.metrics)
        .filter_map(|(t, m)| Some(format!("'{}' ({})", t.controller, m.health.reason()?)))
        .collect();
    if !degraded.is_empty() && !args.allow_degraded {
        anyhow::bail!(
            "degraded run: {}; its numbers are the fallback's, not the controller's (metrics.json \
             says status \"degraded\"; --allow-degraded to exit 0)",
            degraded.join("; ")
        );
    }
    Ok(())
}

/// Pinning and FIFO are for the loop's thread; MPPI's worker threads, spawned when the
/// controllers are built, would inherit them and wait on the loop's own CPU: refused.
fn refuse_inherited_pinning(os: &RealtimeRequest, sc: &Scenario) -> anyhow::Result<()> {
    if (os.cpu.is_some() || os.fifo.is_some())
        && let Some(c) = sc.controllers.iter().find(|c| {
            c.kind.kind == "mppi"
                && c.get("threads")
                    .is_some_and(|t| t != ankle_mppi::settings::Value::Count(1))
        })
    {
        anyhow::bail!(
            "--pin-cpu and --fifo apply to the loop's thread, and controller '{}' has \
             worker threads (threads = {}) that would inherit them; use threads = 1",
            c.name,
            c.get("threads").map_or_else(String::new, |t| t.to_string())
        );
    }
    Ok(())
}
