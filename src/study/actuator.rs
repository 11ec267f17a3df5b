//! MPPI that knows its robot, measured (`results/actuator/`): the committed MPPI (the
//! kinematic rollout of Eq. 5 from psi^d), MPPI with the actuator loop in its rollouts from the
//! predicted state (`rollout_model = "actuator"`, the model identified on the robot), the same
//! behind the barrier of `pd_cbf` (shielded), the PD and the CBF-filtered PD, on the paper's
//! four tests (`scenarios/actuator/`), over seeds under the `hardware` profile and on the
//! ideal plant; then the robot's dead time x the actuator PD's stiffness on the limit below.
//!
//! Each number is a distribution over the seeds: the mean with a 95% interval of the mean
//! (Student's t), and the worst seed, as a claim of "on every seed" needs. Beside the true
//! violation the study gives the violation of the joint angles the controller estimates (the
//! mapping of the measured motor angles): the part of a violation that the controller could
//! not see, the network's bias under the robot's geometry errors, is their difference.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::control::JointLimits;
use crate::report::output::write_atomic;
use crate::sim::episode::Pacing;
use crate::sim::experiment::{self, ScenarioRun};
use crate::sim::scenario::Scenario;
use crate::study::figures::write_scenario_outputs;
use crate::study::study::{Context, Study, WallTime, entry_of};

/// The four tests, under `scenarios/`.
pub const SCENARIOS: [&str; 4] = [
    "actuator/step",
    "actuator/step_limit_below",
    "actuator/step_limit_above",
    "actuator/sine",
];
/// The seeds of the comparison: 4-23 (seeds 1-3 chose the new MPPI's own settings).
pub const SEEDS: std::ops::RangeInclusive<u64> = 4..=23;
/// The seeds of the dead time x stiffness grid.
pub const GRID_SEEDS: std::ops::RangeInclusive<u64> = 4..=8;
/// The plant's command delays of the grid, ticks (the reading's own tick comes on top).
pub const GRID_DELAYS: [i64; 4] = [0, 1, 2, 3];
/// The actuator PD stiffnesses of the grid, N m/rad (the damping scaled with sqrt(Kp) from
/// the tuned 300 / 4).
pub const GRID_KP: [f64; 3] = [150.0, 300.0, 600.0];
/// The model file the runs on `profile` name: the one `ankle-mppi identify` wrote into this
/// reproduction's results (the scenario files name the committed one).
pub fn model_file(results: &Path, profile: &str) -> PathBuf {
    results.join("identify").join(profile).join("model.toml")
}

/// One run's numbers.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// "hardware" or "ideal".
    pub profile: String,
    /// The scenario (its file under `scenarios/`).
    pub scenario: String,
    /// The controller's name.
    pub controller: String,
    /// The seed.
    pub seed: u64,
    /// Overshoot, rad (steps).
    pub overshoot_rad: Option<f64>,
    /// Settling time, s (None: never).
    pub settling_s: Option<f64>,
    /// Roll's steady-state error, rad.
    pub roll_steady_state_rad: f64,
    /// RMSE against the reference clipped to the limits, rad.
    pub rmse_feasible_rad: f64,
    /// Largest violation of the true joint angles, rad.
    pub max_violation_rad: f64,
    /// Largest violation of the joint angles the controller estimates, rad.
    pub estimated_violation_rad: f64,
}

/// A metric over the seeds.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    /// Runs with a value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Half-width of the 95% interval of the mean (Student's t; 0 for one run).
    pub ci95: f64,
    /// Smallest and largest value.
    pub min: f64,
    /// See `min`.
    pub max: f64,
}

/// The two-sided 95% quantile of Student's t with `dof` degrees of freedom (1-30, then 1.96).
fn t95(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    T.get(dof.wrapping_sub(1)).copied().unwrap_or(1.96)
}

impl Spread {
    /// The spread of `values` (None if empty).
    pub fn of(values: &[f64]) -> Option<Spread> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let ci95 = if n > 1 {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            t95(n - 1) * (var / n as f64).sqrt()
        } else {
            0.0
        };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Spread {
            n,
            mean,
            ci95,
            min,
            max,
        })
    }
}

/// One controller on one test and profile, over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// "hardware" or "ideal".
    pub profile: String,
    /// The scenario.
    pub scenario: String,
    /// The controller.
    pub controller: String,
    /// Seeds run.
    pub seeds: usize,
    /// Seeds that never settled.
    pub never_settled: usize,
    /// Over the seeds: overshoot, settling (settled seeds), roll steady state, RMSE against
    /// the clipped reference, violation, the estimate's violation (rad, s).
    pub overshoot_rad: Option<Spread>,
    /// See `overshoot_rad`.
    pub settling_s: Option<Spread>,
    /// See `overshoot_rad`.
    pub roll_steady_state_rad: Option<Spread>,
    /// See `overshoot_rad`.
    pub rmse_feasible_rad: Option<Spread>,
    /// See `overshoot_rad`.
    pub max_violation_rad: Option<Spread>,
    /// See `overshoot_rad`.
    pub estimated_violation_rad: Option<Spread>,
}

/// One cell of the dead time x stiffness grid: one controller, over the grid's seeds.
#[derive(Debug, Clone, Serialize)]
pub struct GridCell {
    /// The plant's command delay, ticks.
    pub delay_ticks: i64,
    /// The actuator PD's Kp, N m/rad (MPPI's; the CBF-filtered PD keeps its own gains).
    pub kp: f64,
    /// The controller.
    pub controller: String,
    /// Largest true violation over the seeds, rad.
    pub max_violation_rad: f64,
    /// Mean RMSE against the clipped reference, rad.
    pub rmse_feasible_rad: f64,
}

/// The study's outcome.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ActuatorStudy {
    /// Per profile, test and controller.
    pub rows: Vec<Row>,
    /// The dead time x stiffness grid (the limit below, hardware profile).
    pub grid: Vec<GridCell>,
    /// Runs.
    pub runs: usize,
    /// Wall time, s (measured).
    pub seconds: f64,
}

/// The scenario `name` for `profile`: on the ideal plant every gain at its default (the ideal
/// plant's tuned values) and the model identified there; `edit` changes its table before it
/// is read (the grid's delay and gains).
///
/// # Errors
/// A bad file or edit.
pub fn scenario(
    (scenarios, results): (&Path, &Path),
    name: &str,
    profile: &str,
    edit: &dyn Fn(&mut toml::Table),
) -> anyhow::Result<(Scenario, crate::sim::reference::Reference, PathBuf)> {
    let path = scenarios.join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    let mut table: toml::Table = text.parse()?;
    if let Some(toml::Value::Table(plant)) = table.get_mut("plant") {
        plant.insert("profile".into(), profile.into());
    }
    if let Some(toml::Value::Array(controllers)) = table.get_mut("controller") {
        for c in controllers.iter_mut().filter_map(toml::Value::as_table_mut) {
            if c.contains_key("model_file") {
                let file = model_file(results, profile);
                c.insert(
                    "model_file".into(),
                    file.to_string_lossy().into_owned().into(),
                );
            }
            if profile == "ideal" {
                c.remove("kp");
                c.remove("kd");
            }
        }
    }
    edit(&mut table);
    let text = toml::to_string(&table)?;
    let (scenario, reference) = Scenario::parse(&text, &path)?;
    Ok((scenario, reference, path))
}

/// The largest violation of the estimated joint angles of a trace, rad.
fn estimated_violation(trace: &crate::sim::trace::Trace, limits: Option<&JointLimits>) -> f64 {
    let Some(l) = limits else {
        return 0.0;
    };
    let (lo, hi) = (l.lower(), l.upper());
    trace
        .q_estimate
        .iter()
        .flat_map(|q| (0..2).map(move |i| (q[i] - hi[i]).max(lo[i] - q[i]).max(0.0)))
        .fold(0.0, f64::max)
}

fn runs_of(run: &ScenarioRun, profile: &str, name: &str) -> Vec<Run> {
    run.traces
        .iter()
        .zip(&run.metrics)
        .map(|(t, m)| Run {
            profile: profile.to_string(),
            scenario: name.to_string(),
            controller: t.controller.clone(),
            seed: run.scenario.seed,
            overshoot_rad: m.overshoot_rad,
            settling_s: m.settling_time_s,
            roll_steady_state_rad: m.roll.steady_state_error_rad,
            rmse_feasible_rad: m.rmse_feasible_rad,
            max_violation_rad: m.max_violation_rad,
            estimated_violation_rad: estimated_violation(t, run.scenario.limits.as_ref()),
        })
        .collect()
}

fn rows_of(runs: &[Run]) -> Vec<Row> {
    let mut keys: Vec<(String, String, String)> = Vec::new();
    for r in runs {
        let key = (r.profile.clone(), r.scenario.clone(), r.controller.clone());
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(profile, scenario, controller)| {
            let of: Vec<&Run> = runs
                .iter()
                .filter(|r| {
                    r.profile == profile && r.scenario == scenario && r.controller == controller
                })
                .collect();
            let spread = |f: &dyn Fn(&Run) -> Option<f64>| {
                Spread::of(&of.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            Row {
                seeds: of.len(),
                never_settled: of.iter().filter(|r| r.settling_s.is_none()).count(),
                overshoot_rad: spread(&|r| r.overshoot_rad),
                settling_s: spread(&|r| r.settling_s),
                roll_steady_state_rad: spread(&|r| Some(r.roll_steady_state_rad)),
                rmse_feasible_rad: spread(&|r| Some(r.rmse_feasible_rad)),
                max_violation_rad: spread(&|r| Some(r.max_violation_rad)),
                estimated_violation_rad: spread(&|r| Some(r.estimated_violation_rad)),
                profile,
                scenario,
                controller,
            }
        })
        .collect()
}

/// `runs.csv`: one line per run.
fn runs_csv(runs: &[Run]) -> String {
    let mut s = String::from(
        "profile,scenario,controller,seed,overshoot_rad,settling_s,roll_steady_state_rad,rmse_feasible_rad,max_violation_rad,estimated_violation_rad\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.9}"));
    for r in runs {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{:.9},{:.9},{:.9},{:.9}",
            r.profile,
            r.scenario,
            r.controller,
            r.seed,
            opt(r.overshoot_rad),
            opt(r.settling_s),
            r.roll_steady_state_rad,
            r.rmse_feasible_rad,
            r.max_violation_rad,
            r.estimated_violation_rad
        );
    }
    s
}

/// Runs the comparison and the grid into `<results>/actuator/`.
///
/// # Errors
/// A bad scenario, a missing model file, a failed run or write.
pub fn run(ctx: &mut Context<'_>) -> anyhow::Result<ActuatorStudy> {
    let start = Instant::now();
    let (scenarios_dir, root) = (
        ctx.paths.scenarios.clone(),
        ctx.paths.results.join("actuator"),
    );
    let mut runs = Vec::new();
    for profile in ["hardware", "ideal"] {
        for name in SCENARIOS {
            for seed in SEEDS {
                let (mut scenario, reference, path) =
                    scenario((&scenarios_dir, &ctx.paths.results), name, profile, &|_| {})?;
                scenario.seed = seed;
                if scenario.weights.is_none() {
                    scenario.weights = Some(ctx.paths.weights.clone());
                }
                let run = experiment::run_scenario(
                    &mut ctx.plant,
                    scenario,
                    reference,
                    &path,
                    Pacing::AsFastAsPossible,
                )?;
                if seed == *SEEDS.start() && profile == "hardware" {
                    write_scenario_outputs(&root, &run, None, &[])?;
                }
                runs.extend(runs_of(&run, profile, name));
            }
            ctx.log(&format!("actuator study: {profile} {name} done"));
        }
    }
    let grid = grid(ctx, &scenarios_dir, &mut runs.len())?;
    let study = ActuatorStudy {
        rows: rows_of(&runs),
        grid,
        runs: runs.len(),
        seconds: start.elapsed().as_secs_f64(),
    };
    write_atomic(&root.join("runs.csv"), runs_csv(&runs).as_bytes())?;
    Ok(study)
}

/// The dead time x stiffness grid on the limit below, hardware profile: the plant's command
/// delay and every MPPI's actuator Kp (Kd scaled with sqrt(Kp)); the actuator model's dead time
/// follows the robot's (what `identify` measures: the reading's tick plus the bus delay).
fn grid(
    ctx: &mut Context<'_>,
    scenarios_dir: &Path,
    count: &mut usize,
) -> anyhow::Result<Vec<GridCell>> {
    let results = ctx.paths.results.clone();
    let mut cells = Vec::new();
    for delay in GRID_DELAYS {
        for kp in GRID_KP {
            let kd = 4.0 * (kp / 300.0_f64).sqrt();
            let edit = |t: &mut toml::Table| {
                if let Some(toml::Value::Table(plant)) = t.get_mut("plant") {
                    let mut actuator = toml::Table::new();
                    actuator.insert("delay_ticks".into(), delay.into());
                    plant.insert("actuator".into(), actuator.into());
                }
                if let Some(toml::Value::Array(cs)) = t.get_mut("controller") {
                    for c in cs.iter_mut().filter_map(toml::Value::as_table_mut) {
                        if c.get("kind").and_then(toml::Value::as_str) != Some("mppi") {
                            continue;
                        }
                        c.insert("kp".into(), kp.into());
                        c.insert("kd".into(), kd.into());
                        if c.contains_key("model_file") {
                            let mut model = toml::Table::new();
                            model.insert("delay_ticks".into(), (delay + 1).into());
                            c.insert("model".into(), model.into());
                        }
                    }
                }
            };
            let mut per: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
            for seed in GRID_SEEDS {
                let (mut scenario, reference, path) = scenario(
                    (scenarios_dir, &results),
                    "actuator/step_limit_below",
                    "hardware",
                    &edit,
                )?;
                scenario.seed = seed;
                if scenario.weights.is_none() {
                    scenario.weights = Some(ctx.paths.weights.clone());
                }
                // The PD family does not change with MPPI's stiffness: run it at the first.
                if kp != GRID_KP[0] {
                    scenario.controllers.retain(|c| c.kind.kind == "mppi");
                }
                let run = experiment::run_scenario(
                    &mut ctx.plant,
                    scenario,
                    reference,
                    &path,
                    Pacing::AsFastAsPossible,
                )?;
                for (t, m) in run.traces.iter().zip(&run.metrics) {
                    *count += 1;
                    match per.iter_mut().find(|(c, ..)| *c == t.controller) {
                        Some((_, v, r)) => {
                            v.push(m.max_violation_rad);
                            r.push(m.rmse_feasible_rad);
                        }
                        None => per.push((
                            t.controller.clone(),
                            vec![m.max_violation_rad],
                            vec![m.rmse_feasible_rad],
                        )),
                    }
                }
            }
            for (controller, v, r) in per {
                cells.push(GridCell {
                    delay_ticks: delay,
                    kp,
                    controller,
                    max_violation_rad: v.iter().copied().fold(0.0, f64::max),
                    rmse_feasible_rad: r.iter().sum::<f64>() / r.len() as f64,
                });
            }
        }
        ctx.log(&format!("actuator study: grid, delay {delay} done"));
    }
    Ok(cells)
}

fn mrad(s: &Option<Spread>) -> String {
    s.map_or("-".into(), |s| {
        format!(
            "{:.2} ± {:.2} [{:.2}, {:.2}]",
            s.mean * 1e3,
            s.ci95 * 1e3,
            s.min * 1e3,
            s.max * 1e3
        )
    })
}

fn ms(s: &Option<Spread>) -> String {
    s.map_or("-".into(), |s| {
        format!(
            "{:.0} ± {:.0} [{:.0}, {:.0}]",
            s.mean * 1e3,
            s.ci95 * 1e3,
            s.min * 1e3,
            s.max * 1e3
        )
    })
}

/// The study's section: per profile, the free step and the limited tests, then the grid.
pub fn markdown(study: &ActuatorStudy) -> String {
    let mut s = String::from("## MPPI that knows its robot (`results/actuator/`)\n\n");
    s.push_str(&format!(
        "The committed MPPI (kinematic rollouts of Eq. 5 from psi^d), MPPI with the actuator loop in its rollouts from the reading brought forward over the dead time (`mppi_actuator`: the model of `results/identify/<profile>/model.toml`, T 10 steps of 2 ms, lambda 3, nu 3, velocity feedforward), the same behind the barrier of `pd_cbf` at p = 80 1/s (`mppi_shielded`), the PD and the CBF-filtered PD, on `scenarios/actuator/` (the paper's tests, the event at 0.5 s), seeds {}-{}; gains from the tuning rule on each plant. Each cell: mean ± the 95% interval of the mean [smallest, largest seed]; mrad and ms. \"seen\" is the largest violation of the joint angles the controller estimates: where it is below the true one, the rest is the network's bias under the robot's geometry errors, which no controller here can see.\n\n",
        SEEDS.start(),
        SEEDS.end()
    ));
    for profile in ["hardware", "ideal"] {
        let _ = writeln!(s, "### {profile}\n");
        s.push_str("| test | controller | overshoot | settling (settled seeds) | roll steady state | RMSE vs clipped | violation | seen |\n|---|---|---|---|---|---|---|---|\n");
        for r in study.rows.iter().filter(|r| r.profile == profile) {
            let settle = if r.never_settled > 0 {
                format!("{} ({} never)", ms(&r.settling_s), r.never_settled)
            } else {
                ms(&r.settling_s)
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                r.scenario.trim_start_matches("actuator/"),
                r.controller,
                mrad(&r.overshoot_rad),
                settle,
                mrad(&r.roll_steady_state_rad),
                mrad(&r.rmse_feasible_rad),
                mrad(&r.max_violation_rad),
                mrad(&r.estimated_violation_rad)
            );
        }
        s.push('\n');
    }
    s.push_str(&format!(
        "### Dead time x actuator stiffness (limit below, hardware profile, seeds {}-{})\n\nThe plant's command delay (the reading's own tick on top) and MPPI's actuator Kp (Kd = 4 sqrt(Kp / 300)); the actuator model's dead time follows the robot's. Largest violation over the seeds, mrad (mean RMSE against the clipped reference).\n\n| delay | Kp | controller | violation | RMSE |\n|---|---|---|---|---|\n",
        GRID_SEEDS.start(),
        GRID_SEEDS.end()
    ));
    for c in &study.grid {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.2} |",
            c.delay_ticks,
            c.kp,
            c.controller,
            c.max_violation_rad * 1e3,
            c.rmse_feasible_rad * 1e3
        );
    }
    s
}

/// The study's part of `reproduce`.
#[derive(Debug, Default)]
pub struct Part(pub Option<ActuatorStudy>);

impl Study for Part {
    fn name(&self) -> &'static str {
        "actuator"
    }

    fn run(&mut self, ctx: &mut Context<'_>) -> anyhow::Result<()> {
        let study = run(ctx)?;
        ctx.log(&format!(
            "actuator study -> results/actuator/ ({} runs, {:.0} s)",
            study.runs, study.seconds
        ));
        self.0 = Some(study);
        Ok(())
    }

    fn entry(&self) -> anyhow::Result<Option<serde_json::Value>> {
        match &self.0 {
            Some(s) => entry_of(&ActuatorEntry {
                rows: &s.rows,
                grid: &s.grid,
                runs: s.runs,
            }),
            None => Ok(None),
        }
    }

    fn markdown(&self, _ctx: &Context<'_>) -> Option<String> {
        self.0.as_ref().map(markdown)
    }

    fn wall_times(&self) -> Vec<WallTime> {
        self.0
            .as_ref()
            .map(|s| WallTime {
                part: "actuator study".into(),
                runs: Some(s.runs),
                seconds: s.seconds,
                threads: None,
            })
            .into_iter()
            .collect()
    }
}

/// The study's member of `summary.json` (no wall time: that is measured).
#[derive(Serialize)]
struct ActuatorEntry<'a> {
    rows: &'a [Row],
    grid: &'a [GridCell],
    runs: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interval_of_known_values() {
        let s = Spread::of(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max), (3, 2.0, 1.0, 3.0));
        // sd 1, t(2) = 4.303: 4.303 / sqrt(3).
        assert!((s.ci95 - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(Spread::of(&[5.0]).unwrap().ci95, 0.0);
        assert!(Spread::of(&[]).is_none());
        assert_eq!(t95(19), 2.093);
        assert_eq!(t95(100), 1.96);
    }
}
