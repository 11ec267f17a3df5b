//! What the population study writes: its section of `summary.md` and `runs.csv`.

use std::fmt::Write as _;

use super::{Cell, ClaimFraction, PROFILES, Population, RESAMPLES, Sample, Spread, interval, show};
use crate::study::comparison::HOLDS_RAD;
use crate::study::paper;

fn cell_text(s: &Option<Spread>, scale: f64) -> String {
    s.as_ref()
        .map_or_else(|| "-".to_string(), |s| interval(s, scale))
}

/// The summary's section.
pub fn markdown(p: &Population) -> String {
    let mut s = String::from("\n## The comparison over seeds and a population of robots\n\n");
    let _ = write!(
        s,
        "The comparison above is one seed on one robot: a hint. Here every controller of the \
         paper's five scenarios runs {n} draws per profile (shortened: the event at 0.5 s): on \
         the ideal plant seeds 1-{n}; under the hardware profile draw i pairs seed i + 1 with \
         robot i of the population (`[plant] unit = i`, `src/plant/population.rs`: linkage \
         geometry errors of either sign within the profile's magnitudes, friction x0.5-1.5, \
         payload 0-0.5 kg, a bus delay of 1-2 ticks, torque constants +-5%, encoder zeros \
         +-2 counts). {settings} Each cell: the mean over the \
         draws with its 95% bootstrap interval [lo, hi] ({RESAMPLES} resamples, seeded); \
         against the feasible target as in the comparison; violation peak / standing / \
         oscillation; held: draws with a peak under {} mrad. The verdicts below are decided \
         from the draws by code: a controller is named ahead of another only where the \
         bootstrap interval of their paired difference (same seed, same robot) excludes zero; \
         otherwise \"no significant difference\"; \"=\" joins controllers identical on every \
         draw. `population/runs.csv` holds every run.",
        show(HOLDS_RAD, 1e3),
        n = p.draws,
        settings = settings_text(&p.tuned),
    );
    s.push('\n');
    for scenario in paper::SCENARIOS {
        let these: Vec<&Cell> = p.cells.iter().filter(|c| c.scenario == scenario).collect();
        if these.is_empty() {
            continue;
        }
        let _ = write!(
            s,
            "\n**{scenario}**\n\n| profile | controller | settling [ms] | never settles | overshoot [mrad] | steady state [mrad] | RMSE [mrad] | violation peak [mrad] | standing [mrad] | oscillation [mrad] | held | degraded |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
        );
        for c in these {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {}/{} | {} | {} | {} | {} | {} | {} | {}/{} | {} |",
                c.profile,
                c.controller,
                cell_text(&c.settling_s, 1e3),
                c.never_settles,
                c.draws,
                cell_text(&c.overshoot_rad, 1e3),
                cell_text(&c.steady_state_rad, 1e3),
                cell_text(&c.rmse_rad, 1e3),
                cell_text(&c.peak_rad, 1e3),
                cell_text(&c.standing_rad, 1e3),
                cell_text(&c.oscillation_rad, 1e3),
                c.holds,
                c.draws,
                c.degraded
            );
        }
    }
    if !p.claims.is_empty() {
        s.push_str(
            "\n**The paper's claims over the draws** (each claim's rule of the claims table above, \
             decided on every draw; the fraction of draws on which it holds with its 95% Wilson \
             interval: *holds* where the interval lies wholly above one half, *does not hold* \
             wholly below, *mixed* otherwise):\n\n| figure | claim | ideal plant, over the \
             seeds | hardware profile, over the robots |\n|---|---|---|---|\n",
        );
        for c in &p.claims {
            let t = |f: &Option<ClaimFraction>| {
                f.as_ref().map_or_else(|| "-".into(), ClaimFraction::text)
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                c.figure,
                c.claim,
                t(&c.ideal),
                t(&c.hardware)
            );
        }
    }
    s.push_str("\n**Who wins where, over the draws:**\n\n");
    for (profile, lines) in &p.verdicts {
        let _ = writeln!(s, "- *{profile}*:");
        for l in lines {
            let _ = writeln!(s, "  - {l}.");
        }
    }
    s
}

/// Which settings the controllers ran with, in words.
fn settings_text(tuned: &[(String, String)]) -> String {
    if tuned.is_empty() {
        return "Settings: the scenario files' (the hardware part's searched gains under the \
                profile); the one tuning protocol (`ankle-mppi tune`) has not been run."
            .into();
    }
    let mut s = String::from(
        "Settings: those the one tuning protocol chose (`ankle-mppi tune`, \
         `results/tuning/summary.md`: every controller the same 64-trial CMA-ES search on each \
         profile, the same objective and bounds) for",
    );
    for profile in PROFILES {
        let names: Vec<&str> = tuned
            .iter()
            .filter(|(p, _)| p == profile)
            .map(|(_, c)| c.as_str())
            .collect();
        if !names.is_empty() {
            let _ = write!(s, " {profile}: {};", names.join(", "));
        }
    }
    s.pop();
    s.push_str("; any other controller keeps the scenario files' settings.");
    s
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x:.9}"))
}

/// `runs.csv`: one row per run.
pub(super) fn runs_csv(samples: &[Sample]) -> String {
    let mut s = String::from(
        "profile,scenario,controller,draw,seed,unit,settling_feasible_s,overshoot_feasible_rad,steady_state_feasible_rad,rmse_feasible_rad,violation_peak_rad,violation_standing_rad,violation_oscillation_rad,fallback_ticks,degraded,saturated_ticks\n",
    );
    for r in samples {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{:.9},{:.9},{:.9},{:.9},{:.9},{},{},{}",
            r.profile,
            r.scenario,
            r.controller,
            r.draw,
            r.seed,
            r.unit.map_or_else(String::new, |u| u.to_string()),
            opt(r.settling_feasible_s),
            opt(r.overshoot_feasible_rad),
            r.steady_state_feasible_rad,
            r.rmse_feasible_rad,
            r.violation_peak_rad,
            r.violation_standing_rad,
            r.violation_oscillation_rad,
            r.fallback_ticks,
            r.degraded,
            r.saturated_ticks
        );
    }
    s
}
