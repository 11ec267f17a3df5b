//! One tuning protocol for every controller kind (`ankle-mppi tune`).
//!
//! A comparison of controllers means little if one was tuned for hours and another not at all.
//! This protocol gives every controller the same search on every robot:
//!
//! - **What is searched**: the settings the kind declares tunable, each with its range, beside
//!   the setting ([`Field::search`](crate::settings::Field::search), listed by
//!   [`ControllerKind::tunables`](crate::control::kind::ControllerKind::tunables)): the PD's
//!   Kp and Kd per joint; the clipped, ramped and CBF-filtered PDs' the same plus their margin, the
//!   ramp's speed and acceleration, the barrier's rate; the MPC's horizon and weights; MPPI's
//!   temperature, horizon, control weight and actuator Kp, Kd. A pair (pitch, roll) is two
//!   searched numbers; a gain or weight spanning decades is searched in its logarithm.
//! - **The trial**: the three steps of Figs. 4-5 ([`SCENARIOS`]: no limits, limits above and
//!   below the target), each over [`TRIAL_SEEDS`] seeds, shortened to 0.5 s before the step
//!   and [`TRIAL_AFTER_S`] after it ([`crate::study::sweep::shorten`]), on the robot of the
//!   profile (the `hardware` profile with the MPC's round trip in its model, as in the
//!   hardware part). One setting serves all three steps, as on a robot: MPPI's temperature is
//!   no longer 0.1 in one scenario and 1.0 in another.
//! - **The objective**: the tracking error, IAE = integral of |q_feasible - q| over both joints
//!   from the step to the end, against the reference clipped to the joint limits (the best a
//!   controller that respects them can do), summed over the three steps and averaged over the
//!   seeds (true joint angles from MuJoCo).
//! - **Admissible**: largest limit violation at most [`MAX_VIOLATION_RAD`] (5 mrad), overshoot
//!   past the clipped target at most [`MAX_OVERSHOOT_RAD`] (20 mrad, 10 % of the step), a torque
//!   cut at a motor limit on at most [`MAX_SATURATED_SHARE`] of the ticks, never `degraded` (on
//!   a fallback for more than 1 % of the ticks), no run failing; each the worst over the nine
//!   runs. The best trial is the admissible one with the least IAE; none admissible (the plain
//!   PD knows no limits, so it crosses the one below the target whatever its gains), the one
//!   with the least penalised objective, and the summary says so. A controller that draws no
//!   random number gives the same run for every seed on a robot whose seed changes nothing;
//!   where the start's runs show that (bit for bit in every score), later trials run one seed.
//! - **The search**: CMA-ES (the `cmaes` crate) over the searched numbers mapped onto [0, 1]
//!   (log-scaled where the field says so), started from the controller's own settings in the
//!   scenario files with a step size of [`SIGMA0`] of the box, population [`POPULATION`] for
//!   [`GENERATIONS`] generations. CMA-ES needs no gradient and few evaluations, copes with noisy
//!   objectives (MPPI's runs vary with the seed) and with scales that differ by decades, and is
//!   invariant to the ranges' units; a grid over 7 numbers would need thousands of trials. It
//!   minimises the IAE plus [`PENALTY`] for each bound's excess relative to the bound (so an
//!   inadmissible trial points the search back), plus the squared distance outside the box (the
//!   point is evaluated clamped into it). The start is trial 0; a search that CMA-ES ends early
//!   restarts from its best point until the budget is spent, so every controller gets exactly
//!   [`BUDGET`] trials. Everything is seeded: the same command gives the same trials.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use crate::control::registry::{ControllerSpec, lookup};
use crate::report::output::write_atomic;
use crate::study::paths::Paths;

mod report;
mod space;
mod trial;
pub use report::{best_toml, markdown, pareto, pareto_png, trials_csv};
pub use space::{Dim, dims, round_sig, values_of, with_values};
use trial::{Bench, scenario_for};
pub use trial::{Outcome, RunScore, Trial};

/// The scenarios of a trial: the steps of Figs. 4 and 5.
pub const SCENARIOS: [&str; 3] = ["step", "step_limit_above", "step_limit_below"];
/// Seeds per scenario in a trial (the scenario's seed and the next ones).
pub const TRIAL_SEEDS: u64 = 3;
/// How long a trial's run goes on after the step, s (0.5 s before it).
pub const TRIAL_AFTER_S: f64 = 1.0;
/// The controllers tuned by default: every built-in kind, as the scenario files name them.
pub const CONTROLLERS: [&str; 6] = ["pd", "pd_clip", "pd_ramp", "pd_cbf", "mpc", "mppi"];
/// The profiles tuned by default.
pub const PROFILES: [&str; 2] = ["ideal", "hardware"];
/// CMA-ES's population (about 4 + 3 ln n for the 4-7 numbers searched).
pub const POPULATION: usize = 9;
/// CMA-ES's generations.
pub const GENERATIONS: usize = 7;
/// Trials per controller and profile: the start, then CMA-ES's.
pub const BUDGET: usize = 1 + POPULATION * GENERATIONS;
/// CMA-ES's initial step size, in the unit box.
pub const SIGMA0: f64 = 0.25;
/// Admissible: the largest limit violation, rad.
pub const MAX_VIOLATION_RAD: f64 = 0.005;
/// Admissible: the largest overshoot past the clipped target, rad.
pub const MAX_OVERSHOOT_RAD: f64 = 0.02;
/// Admissible: the largest share of ticks with a torque cut at a motor limit.
pub const MAX_SATURATED_SHARE: f64 = 0.05;
/// The objective's price of a bound exceeded by its own size, rad s.
pub const PENALTY: f64 = 0.1;
/// The objective of a trial that could not run (refused settings, a diverged run), rad s.
pub const FAILED_OBJECTIVE: f64 = 10.0;

/// The options of a search.
#[derive(Debug, Clone)]
pub struct Options {
    /// Trials per controller and profile (at least 1 + [`POPULATION`]).
    pub budget: usize,
    /// CMA-ES's seed.
    pub seed: u64,
    /// Workers (each with its own plant).
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            budget: BUDGET,
            seed: 1,
            threads: 2,
        }
    }
}

/// Refuses a budget that cannot hold the start and one generation, or whose generations do
/// not fill it (every controller must get exactly the budget).
///
/// # Errors
/// Naming the budget and the nearest ones that work.
pub fn check_budget(budget: usize) -> anyhow::Result<()> {
    if budget < 1 + POPULATION || !(budget - 1).is_multiple_of(POPULATION) {
        let below = 1 + POPULATION * (budget.saturating_sub(1) / POPULATION).max(1);
        anyhow::bail!(
            "--budget {budget}: a budget is the start and whole generations of {POPULATION},              1 + {POPULATION} k trials (e.g. {below} or {})",
            below + POPULATION
        );
    }
    Ok(())
}

/// Runs the protocol for `controller` (a name in the scenario files) on `profile`; `log` gets
/// a line per generation.
///
/// # Errors
/// An unknown profile or controller, a kind with nothing to tune, a bad budget.
pub fn search(
    paths: &Paths,
    profile: &str,
    controller: &str,
    opts: &Options,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Outcome> {
    let start = Instant::now();
    check_budget(opts.budget)?;
    let mut bases = Vec::new();
    let mut spec0: Option<ControllerSpec> = None;
    for name in SCENARIOS {
        let (s, r, spec) = scenario_for(paths, profile, name, controller)?;
        // The start is the first scenario's settings; the others' differ in nothing searched
        // that the trial does not set.
        spec0.get_or_insert(spec);
        bases.push((s, r, paths.scenarios.join(format!("{name}.toml"))));
    }
    let spec0 = spec0.expect("three scenarios");
    let kind = lookup(spec0.kind.kind).expect("a registered kind");
    let dims = dims(kind);
    if dims.is_empty() {
        anyhow::bail!(
            "controller kind '{}' declares no tunable setting",
            kind.kind
        );
    }
    let start_values = values_of(&spec0, &dims)?;
    let mut bench = Bench::new(paths, bases, opts.threads)?;
    let mut trials: Vec<Trial> = Vec::new();
    let evaluate = |bench: &mut Bench, values: &[f64]| -> Result<Vec<RunScore>, String> {
        let spec = with_values(&spec0, &dims, values).map_err(|e| format!("refused: {e:#}"))?;
        bench.runs(&spec)
    };
    let first = evaluate(&mut bench, &start_values);
    // A controller that draws no random number, on a robot whose seed changes nothing, gives
    // the same run for every seed: then one seed is the same trial at a third of the cost.
    let seed_free = !kind.seeded
        && first.as_ref().is_ok_and(|runs| {
            runs.chunks(TRIAL_SEEDS as usize)
                .all(|c| c.iter().all(|r| r.same_as(&c[0])))
        });
    trials.push(Trial::of(0, 0, start_values.clone(), first, TRIAL_SEEDS));
    if seed_free {
        bench.seeds = 1;
    }

    let mut mean: Vec<f64> = dims
        .iter()
        .zip(&start_values)
        .map(|(d, &v)| d.unit(v))
        .collect();
    let mut restart = 0u64;
    let mut generation = 0usize;
    while trials.len() + POPULATION <= opts.budget {
        let objective = |x: &cmaes::DVector<f64>| -> f64 {
            let clamped: Vec<f64> = x.iter().map(|u| u.clamp(0.0, 1.0)).collect();
            let outside: f64 = x.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum();
            let values: Vec<f64> = dims
                .iter()
                .zip(&clamped)
                .map(|(d, &u)| d.value(u))
                .collect();
            let runs = evaluate(&mut bench, &values);
            let trial = Trial::of(
                trials.len(),
                1 + (trials.len() - 1) / POPULATION,
                values,
                runs,
                bench.seeds,
            );
            let f = trial.objective + outside;
            trials.push(trial);
            f
        };
        let mut cma = cmaes::CMAESOptions::new(mean.clone(), SIGMA0)
            .population_size(POPULATION)
            .seed(opts.seed.wrapping_add(restart.wrapping_mul(0x9e37_79b9)))
            .parallel_update(false)
            .build(objective)
            .map_err(|e| anyhow::anyhow!("CMA-ES refused its options: {e:?}"))?;
        let mut ended = false;
        // The objective borrows `trials`: count the budget from the evaluations instead.
        let mut used = 0usize;
        let room = (opts.budget - 1 - generation * POPULATION) / POPULATION;
        for _ in 0..room {
            ended = cma.next().is_some();
            used += 1;
            if ended {
                break;
            }
        }
        let best_mean = cma.overall_best_individual().map(|b| {
            b.point
                .iter()
                .map(|u| u.clamp(0.0, 1.0))
                .collect::<Vec<f64>>()
        });
        drop(cma);
        generation += used;
        log(&format!(
            "tune {profile} {controller}: {} of {} trials{}",
            trials.len(),
            opts.budget,
            if ended {
                " (CMA-ES ended; restarting)"
            } else {
                ""
            }
        ));
        if let Some(m) = best_mean {
            mean = m;
        }
        restart += 1;
        if !ended {
            break;
        }
    }
    let best = trials
        .iter()
        .filter(|t| t.admissible)
        .min_by(|a, b| a.iae_rad_s.total_cmp(&b.iae_rad_s))
        .map(|t| t.index);
    let chosen = best.unwrap_or_else(|| {
        trials
            .iter()
            .min_by(|a, b| a.objective.total_cmp(&b.objective))
            .map_or(0, |t| t.index)
    });
    let spec = with_values(&spec0, &dims, &trials[chosen].values)?;
    let settings = kind
        .tunables()
        .filter_map(|f| spec.get(f.name).map(|v| (f.name.to_string(), v.brief())))
        .collect();
    Ok(Outcome {
        profile: profile.to_string(),
        controller: controller.to_string(),
        kind: kind.kind,
        dims: dims.iter().map(Dim::name).collect(),
        seeds: bench.seeds,
        trials,
        best,
        chosen,
        settings,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The settings the protocol chose for `controller` on `profile`, from
/// `<tuning>/<profile>/<controller>/best.toml` ([`best_toml`]): the table's keys less `kind`
/// and `name`, ready for `Scenario::set("<controller>.<key>", value)`. `None` where the
/// protocol has not been run for it.
///
/// # Errors
/// A file that cannot be read, is not TOML, or is another controller's.
pub fn tuned_settings(
    tuning: &Path,
    profile: &str,
    controller: &str,
) -> anyhow::Result<Option<toml::Table>> {
    let file = tuning.join(profile).join(controller).join("best.toml");
    let text = match std::fs::read_to_string(&file) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(anyhow::anyhow!("{}: {e}", file.display())),
    };
    let doc: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let Some(mut table) = doc
        .get("controller")
        .and_then(toml::Value::as_array)
        .and_then(|a| a.first())
        .and_then(toml::Value::as_table)
        .cloned()
    else {
        anyhow::bail!("{}: no [[controller]] table", file.display());
    };
    let name = table.remove("name");
    if name.as_ref().and_then(toml::Value::as_str) != Some(controller) {
        anyhow::bail!(
            "{}: the table is controller {name:?}'s, not '{controller}''s",
            file.display()
        );
    }
    table.remove("kind");
    Ok(Some(table))
}

/// Runs the protocol for every controller on every profile given and writes
/// `<out>/<profile>/<controller>/{trials.csv, best.toml}`, `<out>/<profile>/pareto.png` and
/// `<out>/summary.md`.
///
/// # Errors
/// As for [`search`]; a failed write.
pub fn run(
    paths: &Paths,
    profiles: &[String],
    controllers: &[String],
    opts: &Options,
    out: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Vec<Outcome>> {
    // Every name and the budget checked before any work starts.
    check_budget(opts.budget)?;
    for p in profiles {
        if !PROFILES.contains(&p.as_str()) {
            anyhow::bail!("unknown profile '{p}' (tuned: {})", PROFILES.join(", "));
        }
    }
    for c in controllers {
        scenario_for(paths, "ideal", SCENARIOS[0], c)?;
    }
    let mut all = Vec::new();
    for p in profiles {
        let mut mine = Vec::new();
        for c in controllers {
            let s = search(paths, p, c, opts, log)?;
            let dir = out.join(p).join(c);
            write_atomic(&dir.join("trials.csv"), trials_csv(&s).as_bytes())?;
            write_atomic(&dir.join("best.toml"), best_toml(&s).as_bytes())?;
            log(&format!(
                "tune {p} {c}: {} trials in {:.0} s, best {}",
                s.trials.len(),
                s.seconds,
                match s.best {
                    Some(i) => format!("trial {i}, IAE {:.4e} rad s", s.trials[i].iae_rad_s),
                    None => format!("none admissible (chosen: trial {})", s.chosen),
                }
            ));
            mine.push(s);
        }
        let refs: Vec<&Outcome> = mine.iter().collect();
        pareto_png(&refs, &out.join(p).join("pareto.png"))?;
        all.extend(mine);
    }
    let mut md = String::from(
        "# One tuning protocol\n\nWritten by `ankle-mppi tune` (`src/study/protocol/mod.rs`, whose module docs state the rule). ",
    );
    let _ = writeln!(
        md,
        "Every controller: {} trials on each profile (the start, then CMA-ES, population {POPULATION}, seed {}), each trial the steps {} over {TRIAL_SEEDS} seeds, scored by IAE against the clipped reference; admissible: violation <= {} mrad, overshoot <= {} mrad, saturation <= {} %, never degraded.\n",
        opts.budget,
        opts.seed,
        SCENARIOS.join(", "),
        MAX_VIOLATION_RAD * 1e3,
        MAX_OVERSHOOT_RAD * 1e3,
        MAX_SATURATED_SHARE * 100.0
    );
    md.push_str(&markdown(&all));
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    Ok(all)
}

#[cfg(test)]
mod tests;
