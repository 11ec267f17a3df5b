//! Unit tests of the population study.
use super::*;

fn sample(controller: &str, draw: u64, settle: f64, steady: f64) -> Sample {
    Sample {
        profile: "ideal",
        scenario: "step".into(),
        controller: controller.into(),
        draw,
        seed: draw + 1,
        unit: None,
        settling_feasible_s: Some(settle),
        overshoot_feasible_rad: Some(0.0),
        steady_state_feasible_rad: steady,
        rmse_feasible_rad: 0.01,
        violation_peak_rad: 0.0,
        violation_standing_rad: 0.0,
        violation_oscillation_rad: 0.0,
        fallback_ticks: 0,
        degraded: false,
        saturated_ticks: 0,
        metrics: RunMetrics::default(),
    }
}

#[test]
fn a_claim_over_the_draws_is_decided_by_its_interval() {
    assert_eq!(ClaimFraction::of(20, 20).unwrap().verdict, "holds");
    assert_eq!(ClaimFraction::of(0, 20).unwrap().verdict, "does not hold");
    // 12 of 20: the interval [39, 78] % holds one half.
    let mixed = ClaimFraction::of(12, 20).unwrap();
    assert_eq!(mixed.verdict, "mixed");
    assert!(mixed.interval.0 < 0.5 && mixed.interval.1 > 0.5);
    assert_eq!(ClaimFraction::of(15, 20).unwrap().verdict, "holds");
    assert!(ClaimFraction::of(0, 0).is_none());
}

#[test]
fn each_draw_decides_the_papers_claims_with_the_same_rule() {
    // MPPI respects the limit below the target on draws 0 and 1, not on draw 2.
    let mut samples = Vec::new();
    for (draw, violation) in [(0, 0.001), (1, 0.002), (2, 0.040)] {
        let mut s = sample("mppi", draw, 0.1, 0.0);
        s.scenario = "step_limit_below".into();
        s.metrics.max_violation_rad = violation;
        samples.push(s);
    }
    let claims = claims_over(&samples);
    let c = claims
        .iter()
        .find(|c| c.claim == "MPPI respects a limit below the target")
        .unwrap();
    let f = c.ideal.as_ref().unwrap();
    assert_eq!((f.holds, f.draws), (2, 3));
    assert!(c.hardware.is_none(), "no hardware draws");
    // A claim that needs the PD's run is not decided without it.
    let pd = claims
        .iter()
        .find(|c| c.claim == "PD crosses a limit below the target")
        .unwrap();
    assert!(pd.ideal.is_none());
}

#[test]
fn a_win_needs_a_paired_difference_whose_interval_excludes_zero() {
    let mut samples = Vec::new();
    for d in 0..20 {
        let noise = if d % 2 == 0 { 1e-3 } else { -1e-3 };
        // a settles 10 ms before b on every draw; c is a's twin; e is a plus noise.
        samples.push(sample("a", d, 0.050 + noise, 0.001));
        samples.push(sample("b", d, 0.060 + noise, 0.001));
        samples.push(sample("c", d, 0.050 + noise, 0.001));
        samples.push(sample("e", d, 0.0502 + 3.0 * noise, 0.001));
    }
    let cells = cells(&samples, &[]);
    let v = verdicts(&samples, &cells);
    let line = &v[0].1[0];
    assert!(line.contains("settles first: a = c (50.0 ["), "{line}");
    assert!(line.contains("no significant difference from e"), "{line}");
    // The steady state is identical for all four: one name list, no winner over the rest.
    assert!(
        line.contains("holds the target best: a = b = c = e"),
        "{line}"
    );

    let only_ab: Vec<Sample> = samples
        .iter()
        .filter(|s| s.controller == "a" || s.controller == "b")
        .cloned()
        .collect();
    let v = verdicts(&only_ab, &cells_of(&only_ab));
    assert!(
        v[0].1[0].contains("ahead of b on 20/20 draws"),
        "{}",
        v[0].1[0]
    );
}

fn cells_of(s: &[Sample]) -> Vec<Cell> {
    cells(s, &[])
}

#[test]
fn a_degraded_controller_wins_nothing() {
    let mut samples = Vec::new();
    for d in 0..5 {
        let mut fast = sample("fast", d, 0.01, 0.0);
        fast.degraded = d == 3;
        samples.push(fast);
        samples.push(sample("slow", d, 0.05, 0.0));
    }
    let cells = cells(&samples, &[]);
    assert_eq!(cells[0].degraded, 1);
    let line = &verdicts(&samples, &cells)[0].1[0];
    assert!(line.contains("settles first: slow"), "{line}");
    assert!(
        line.contains("left out as degraded: fast (1/5 draws)"),
        "{line}"
    );
}
