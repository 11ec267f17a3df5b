//! The paper's MPPI as Algorithm 1 writes it, against ours, in `reproduce`:
//! `scenarios/sweeps/literal.toml` -> `results/sweep/literal/`. Each of our four departures
//! (rollout origin, sampling, the warm start's last element, the control-cost form) is an
//! axis, on the plant as committed (every reading one tick old) and on one read before the
//! step (`plant.sensor.fresh`), over the free step and both limit scenarios, five seeds. The
//! summary gets the headline (our defaults and `preset = "paper_literal"` beside the paper's
//! numbers, with the seed spread) and the whole attribution grid.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::study::paper;
use crate::study::paths::{Paths, SweepRecord, run_committed_sweep};
use crate::study::study::{SweepPart, SweepStudy};
use crate::study::sweep::read_csv;

/// The sweep file, relative to the scenarios folder.
pub const LITERAL_SWEEP: &str = "sweeps/literal.toml";
/// The literal preset's corner of the grid (rollout origin, sampling, shift, control cost).
pub const LITERAL: [&str; 4] = ["measured", "independent", "zero", "information"];
/// Our defaults' corner.
pub const DEFAULTS: [&str; 4] = ["desired", "antithetic", "repeat", "eq3"];
/// The grid's setting columns, in the order of [`LITERAL`].
const CHOICES: [&str; 4] = ["rollout_origin", "sampling", "shift", "control_cost"];
/// The plant axis.
const FRESH: &str = "plant.sensor.fresh";
/// The roll steady state the issue asks of the literal preset, rad (the paper: 0.29 mrad).
pub const LITERAL_ROLL_STEADY_RAD: (f64, f64) = (0.2e-3, 0.5e-3);
/// The literal preset's settling bound on the step, s.
pub const LITERAL_SETTLING_S: f64 = 0.2;

/// The range of one metric over the seeds.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Option<Spread> {
        (!values.is_empty()).then(|| Spread {
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// One corner of the grid on one scenario and plant, over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct LiteralRow {
    /// Scenario.
    pub scenario: String,
    /// Whether the encoders were read before the step (no latency).
    pub fresh: bool,
    /// (rollout origin, sampling, shift, control cost).
    pub choices: [String; 4],
    /// Seeds run.
    pub seeds: usize,
    /// Seeds that settled (2 % band).
    pub settled: usize,
    /// Settling time over the seeds that settled, s.
    pub settling_s: Option<Spread>,
    /// Largest overshoot over both joints, rad.
    pub overshoot_rad: Option<Spread>,
    /// Roll RMS error over the last second, rad.
    pub roll_steady_state_rad: Option<Spread>,
    /// Largest limit violation, rad.
    pub max_violation_rad: Option<Spread>,
}

/// The study's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct LiteralStudy {
    /// The sweep's run.
    #[serde(flatten)]
    pub sweep: SweepRecord,
    /// Per scenario, plant and corner.
    pub rows: Vec<LiteralRow>,
}

impl LiteralStudy {
    /// The row of `choices` on `scenario` and the plant read `fresh` or not.
    pub fn row(&self, scenario: &str, fresh: bool, choices: &[&str; 4]) -> Option<&LiteralRow> {
        self.rows
            .iter()
            .find(|r| r.scenario == scenario && r.fresh == fresh && r.choices == *choices)
    }

    /// Whether the literal preset reaches the paper's MPPI numbers on this plant: settling
    /// under [`LITERAL_SETTLING_S`] and a roll steady state within [`LITERAL_ROLL_STEADY_RAD`]
    /// on every seed of the step, and the limit below held to the paper's 5 mrad bound.
    pub fn literal_reproduces(&self, fresh: bool) -> Option<bool> {
        let step = self.row("step", fresh, &LITERAL)?;
        let below = self.row("step_limit_below", fresh, &LITERAL)?;
        let (lo, hi) = LITERAL_ROLL_STEADY_RAD;
        Some(
            step.settled == step.seeds
                && step.settling_s?.max < LITERAL_SETTLING_S
                && step
                    .roll_steady_state_rad
                    .is_some_and(|s| s.min >= lo && s.max <= hi)
                && below.max_violation_rad?.max < paper::VIOLATION_BOUND_RAD,
        )
    }
}

/// Runs the study (None without the sweep file).
///
/// # Errors
/// A bad sweep file, a failed run or write, a result file without the grid's columns.
pub fn run(paths: &Paths) -> anyhow::Result<Option<LiteralStudy>> {
    let Some(run) = run_committed_sweep(paths, LITERAL_SWEEP)? else {
        return Ok(None);
    };
    let outcome = &run.outcome;
    let (header, records) = read_csv(&outcome.csv)?;
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| anyhow::anyhow!("{}: no column {name}", outcome.csv.display()))
    };
    let (scenario, fresh) = (col("scenario")?, col(FRESH)?);
    let choices: Vec<usize> = CHOICES.iter().map(|c| col(c)).collect::<Result<_, _>>()?;
    let [settling, overshoot, roll, violation] = [
        "settling_time_s",
        "overshoot_rad",
        "roll_steady_state_error_rad",
        "max_violation_rad",
    ]
    .map(col);
    let (settling, overshoot, roll, violation) = (settling?, overshoot?, roll?, violation?);
    type Key = (String, bool, [String; 4]);
    let mut groups: BTreeMap<Key, Vec<&Vec<String>>> = BTreeMap::new();
    for r in &records {
        let key = (
            r[scenario].clone(),
            r[fresh] == "true",
            std::array::from_fn(|i| r[choices[i]].clone()),
        );
        groups.entry(key).or_default().push(r);
    }
    let number = |cell: &str| cell.parse::<f64>().ok().filter(|v| v.is_finite());
    let rows = groups
        .into_iter()
        .map(|((scenario, fresh, choices), runs)| {
            let values =
                |c: usize| -> Vec<f64> { runs.iter().filter_map(|r| number(&r[c])).collect() };
            let settled = values(settling);
            LiteralRow {
                scenario,
                fresh,
                choices,
                seeds: runs.len(),
                settled: settled.len(),
                settling_s: Spread::of(&settled),
                overshoot_rad: Spread::of(&values(overshoot)),
                roll_steady_state_rad: Spread::of(&values(roll)),
                max_violation_rad: Spread::of(&values(violation)),
            }
        })
        .collect();
    Ok(Some(LiteralStudy {
        sweep: run.record.clone(),
        rows,
    }))
}

/// min-max at `digits` decimals (fewer for values of 10 and more), or one number when both
/// print alike.
fn range(s: Option<Spread>, scale: f64, digits: usize) -> String {
    let digits = match s {
        Some(s) if s.max * scale >= 10.0 => 0,
        _ => digits,
    };
    match s {
        None => "-".into(),
        Some(s)
            if format!("{:.digits$}", s.min * scale) == format!("{:.digits$}", s.max * scale) =>
        {
            format!("{:.digits$}", s.min * scale)
        }
        Some(s) => format!("{:.digits$}-{:.digits$}", s.min * scale, s.max * scale),
    }
}

fn settling(r: &LiteralRow) -> String {
    let ms = range(r.settling_s, 1e3, 0);
    if r.settled == r.seeds {
        ms
    } else if r.settled == 0 {
        "never".into()
    } else {
        format!("{ms} ({} of {} never)", r.seeds - r.settled, r.seeds)
    }
}

/// The summary's section.
pub fn markdown(st: &LiteralStudy) -> String {
    let plant = |fresh: bool| {
        if fresh {
            "read before the step"
        } else {
            "as committed (1 tick old)"
        }
    };
    let mut s = format!(
        "\n## The literal MPPI (`preset = \"paper_literal\"`) beside ours\n\n\
         `{}` ({} runs, events at 0.5 s, ranges over seeds 1-5): Algorithm 1 as \
         the paper, Williams et al. and pytorch_mppi write it (rollouts from the measured psi, \
         independent draws, the warm start's last element zero, the control cost \
         lambda u^T Sigma^-1 du) against our defaults (rollouts from psi^d, mirrored pairs, the \
         last element repeated, Eq. 3 with R = 0.06), on the plant as committed, whose every \
         reading is one tick old, and on the same plant read before the step \
         (`[plant.sensor] fresh = true`, no latency). Step: lambda 0.1; limit below: lambda 1; \
         limit above (0.21 rad): lambda 0.1.\n\n\
         | MPPI | plant | step settling [ms] | step overshoot [mrad] | step roll steady state [mrad] | limit below: violation [mrad] | limit above: violation [mrad] |\n\
         |---|---|---|---|---|---|---|\n",
        st.sweep.file.display(),
        st.sweep.grid_points,
    );
    for (name, choices) in [("ours", &DEFAULTS), ("paper_literal", &LITERAL)] {
        for fresh in [false, true] {
            let (Some(step), Some(below), Some(above)) = (
                st.row("step", fresh, choices),
                st.row("step_limit_below", fresh, choices),
                st.row("step_limit_above", fresh, choices),
            ) else {
                continue;
            };
            s.push_str(&format!(
                "| {name} | {} | {} | {} | {} | {} | {} |\n",
                plant(fresh),
                settling(step),
                range(step.overshoot_rad, 1e3, 0),
                range(step.roll_steady_state_rad, 1e3, 3),
                range(below.max_violation_rad, 1e3, 1),
                range(above.max_violation_rad, 1e3, 1),
            ));
        }
    }
    s.push_str(&format!(
        "| the paper's MPPI | its robot | about {:.0} | small | {:.2} | inside the limit | inside the limit |\n\n",
        paper::STEP_MPPI_SETTLING_S * 1e3,
        paper::MPPI_ROLL_STEADY_RAD * 1e3
    ));
    let verdict = |fresh: bool| match st.literal_reproduces(fresh) {
        Some(true) => "reproduces",
        Some(false) => "does not reproduce",
        None => "was not run on",
    };
    s.push_str(&format!(
        "Decided from these rows (settling under {:.0} ms and a roll steady state of {:.1}-{:.1} \
         mrad on every seed of the step, the limit below held to {:.0} mrad): the literal preset \
         {} the paper's MPPI on the plant read before the step and {} it on the plant as \
         committed. README, \"Choices the paper leaves open\", gives the causes.\n\n",
        LITERAL_SETTLING_S * 1e3,
        LITERAL_ROLL_STEADY_RAD.0 * 1e3,
        LITERAL_ROLL_STEADY_RAD.1 * 1e3,
        paper::VIOLATION_BOUND_RAD * 1e3,
        verdict(true),
        verdict(false),
    ));
    s.push_str(
        "Every corner of the grid (rollout origin / sampling / last element / control cost): \
         the step's roll steady state and settling, the largest violation of each limit.\n\n\
         | choices | plant | step roll steady state [mrad] | step settling [ms] | limit below [mrad] | limit above [mrad] |\n\
         |---|---|---|---|---|---|\n",
    );
    let mut corners: Vec<&[String; 4]> = st.rows.iter().map(|r| &r.choices).collect();
    corners.sort();
    corners.dedup();
    for choices in corners {
        let c: [&str; 4] = std::array::from_fn(|i| choices[i].as_str());
        for fresh in [false, true] {
            let cell = |scenario: &str, f: &dyn Fn(&LiteralRow) -> String| {
                st.row(scenario, fresh, &c).map_or_else(|| "-".into(), f)
            };
            let mark = match c {
                LITERAL => " (paper_literal)",
                DEFAULTS => " (ours)",
                _ => "",
            };
            s.push_str(&format!(
                "| {}{mark} | {} | {} | {} | {} | {} |\n",
                c.join(" / "),
                if fresh { "fresh" } else { "1 tick old" },
                cell("step", &|r| range(r.roll_steady_state_rad, 1e3, 3)),
                cell("step", &settling),
                cell("step_limit_below", &|r| range(r.max_violation_rad, 1e3, 1)),
                cell("step_limit_above", &|r| range(r.max_violation_rad, 1e3, 1)),
            ));
        }
    }
    s
}

/// The literal study's part of `reproduce` ([`crate::study::study::Study`]).
pub type Part = SweepPart<LiteralStudy>;

impl SweepStudy for LiteralStudy {
    const NAME: &'static str = "literal";
    const FOLDER: &'static str = "literal";
    fn run(paths: &Paths) -> anyhow::Result<Option<Self>> {
        run(paths)
    }
    fn markdown(&self) -> String {
        markdown(self)
    }
    fn record(&self) -> &SweepRecord {
        &self.sweep
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(scenario: &str, settling: &[f64], roll: f64, violation: f64) -> LiteralRow {
        LiteralRow {
            scenario: scenario.into(),
            fresh: true,
            choices: LITERAL.map(String::from),
            seeds: 5,
            settled: settling.len(),
            settling_s: Spread::of(settling),
            overshoot_rad: Spread::of(&[0.03]),
            roll_steady_state_rad: Spread::of(&[roll]),
            max_violation_rad: Spread::of(&[violation]),
        }
    }

    fn study(rows: Vec<LiteralRow>) -> LiteralStudy {
        LiteralStudy {
            sweep: SweepRecord {
                file: "literal.toml".into(),
                grid_points: 0,
                threads: None,
                seconds: 0.0,
            },
            rows,
        }
    }

    #[test]
    fn the_verdict_needs_every_seed_settled_the_steady_state_in_range_and_the_limit_held() {
        let good = [0.07, 0.09, 0.1, 0.12, 0.13];
        let ok = study(vec![
            row("step", &good, 0.28e-3, 0.0),
            row("step_limit_below", &good, 50e-3, 0.0),
        ]);
        assert_eq!(ok.literal_reproduces(true), Some(true));
        assert_eq!(ok.literal_reproduces(false), None, "not run on that plant");
        for bad in [
            study(vec![
                row("step", &good[..4], 0.28e-3, 0.0),
                row("step_limit_below", &good, 50e-3, 0.0),
            ]),
            study(vec![
                row("step", &good, 0.6e-3, 0.0),
                row("step_limit_below", &good, 50e-3, 0.0),
            ]),
            study(vec![
                row("step", &good, 0.28e-3, 0.0),
                row("step_limit_below", &good, 50e-3, 6e-3),
            ]),
        ] {
            assert_eq!(bad.literal_reproduces(true), Some(false));
        }
        let text = markdown(&ok);
        assert!(text.contains("reproduces the paper's MPPI on the plant read before the step"));
        assert!(text.contains("| 0.280 | 70-130 | 0.0 | - |"), "{text}");
    }
}
