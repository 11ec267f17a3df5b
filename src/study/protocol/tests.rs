//! Unit tests of the tuning protocol.
use super::*;
use crate::control::registry::{BUILTIN, ControllerSpec};

#[test]
fn a_dim_maps_the_unit_box_onto_its_range_and_back() {
    let kind = lookup("pd").unwrap();
    let d = dims(kind);
    let names: Vec<String> = d.iter().map(Dim::name).collect();
    assert_eq!(names, ["kp[0]", "kp[1]", "kd[0]", "kd[1]"]);
    // Kp is searched in its log over [50, 6000]: the middle is the geometric mean.
    assert_eq!(d[0].value(0.0), 50.0);
    assert_eq!(d[0].value(1.0), 6000.0);
    assert_eq!(d[0].value(0.5), round_sig((50.0f64 * 6000.0).sqrt(), 3));
    assert_eq!(d[0].value(-3.0), 50.0, "clamped into the box");
    for v in [50.0, 300.0, 1500.0, 6000.0] {
        assert!((d[0].value(d[0].unit(v)) - v).abs() <= v * 1e-3, "{v}");
    }
    // A count is whole.
    let mppi = dims(lookup("mppi").unwrap());
    let horizon = mppi.iter().find(|d| d.field.name == "horizon").unwrap();
    assert_eq!(horizon.value(0.37).fract(), 0.0);
}

#[test]
fn every_built_in_kind_is_tunable_over_ranges_its_own_checks_accept() {
    for kind in BUILTIN {
        let d = dims(kind);
        assert!(!d.is_empty(), "{} declares nothing to tune", kind.kind);
        let spec = ControllerSpec::default_of(kind.kind);
        for u in [0.0, 0.5, 1.0] {
            let values: Vec<f64> = d.iter().map(|x| x.value(u)).collect();
            let tuned = with_values(&spec, &d, &values)
                .unwrap_or_else(|e| panic!("{} at {u}: {e:#}", kind.kind));
            assert_eq!(values_of(&tuned, &d).unwrap(), values, "{}", kind.kind);
        }
    }
}

fn score(violation: f64, overshoot: f64, saturated: f64) -> RunScore {
    RunScore {
        iae_rad_s: 0.01,
        violation_rad: violation,
        overshoot_rad: overshoot,
        saturated_share: saturated,
        fallback_share: 0.0,
        degraded: false,
    }
}

#[test]
fn a_trial_is_admissible_only_within_every_bound_and_pays_for_each_excess() {
    let ok = Trial::of(1, 1, vec![], Ok(vec![score(0.001, 0.01, 0.01); 3]), 3);
    assert!(ok.admissible, "{}", ok.reason);
    assert!((ok.iae_rad_s - 0.01).abs() < 1e-15, "the mean over 3 seeds");
    assert_eq!(ok.objective, ok.iae_rad_s);
    // The worst run decides: one of nine runs past the 5 mrad bound.
    let mut runs = vec![score(0.001, 0.01, 0.01); 9];
    runs[4] = score(0.010, 0.01, 0.01);
    let bad = Trial::of(2, 1, vec![], Ok(runs), 3);
    assert!(!bad.admissible);
    assert_eq!(bad.reason, "violation");
    assert!((bad.objective - (bad.iae_rad_s + PENALTY * 1.0)).abs() < 1e-12);
    let all = Trial::of(3, 1, vec![], Ok(vec![score(0.01, 0.05, 0.5)]), 1);
    assert_eq!(all.reason, "violation + overshoot + saturation");
    let mut degraded = score(0.0, 0.0, 0.0);
    degraded.degraded = true;
    assert_eq!(
        Trial::of(4, 1, vec![], Ok(vec![degraded]), 1).reason,
        "degraded"
    );
    let failed = Trial::of(5, 1, vec![], Err("diverged".into()), 1);
    assert!(!failed.admissible);
    assert_eq!(failed.objective, FAILED_OBJECTIVE);
}

#[test]
fn the_pareto_front_keeps_the_trials_nothing_beats_on_both() {
    let t = |index: usize, iae: f64, v: f64| Trial {
        index,
        generation: 1,
        values: vec![],
        iae_rad_s: iae,
        violation_rad: v,
        overshoot_rad: 0.0,
        saturated_share: 0.0,
        fallback_share: 0.0,
        admissible: true,
        reason: String::new(),
        objective: iae,
    };
    let trials = [
        t(0, 0.05, 0.001),
        t(1, 0.02, 0.004),
        t(2, 0.03, 0.005), // beaten by 1 on both
        t(3, 0.01, 0.020),
        t(4, f64::INFINITY, f64::NAN),
    ];
    assert_eq!(pareto(&trials), [3, 1, 0]);
}

#[test]
fn a_budget_is_the_start_and_whole_generations() {
    assert!(check_budget(BUDGET).is_ok());
    assert!(check_budget(1 + POPULATION).is_ok());
    for bad in [0, 1, POPULATION, BUDGET + 1] {
        let e = check_budget(bad).unwrap_err().to_string();
        assert!(e.contains(&format!("--budget {bad}")), "{e}");
    }
}
