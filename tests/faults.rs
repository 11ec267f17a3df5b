//! Faults as scenarios (`scenarios/faults/*.toml`, `src/plant/faults.rs`) on the MuJoCo plant,
//! every controller behind its fallback (`src/control/guard.rs`): each fault happens where
//! and when the file says and nowhere else, no NaN reaches the plant, and a controller that
//! returns a non-finite torque stops the run with an error that names it.

use std::path::PathBuf;

use ankle_mppi::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickStatus,
};
use ankle_mppi::plant::{Plant, PlantError};
use ankle_mppi::sim::episode::{Episode, Pacing, run_episode};
use ankle_mppi::sim::experiment::{ScenarioRun, run_scenario};
use ankle_mppi::sim::reference::{Reference, ReferenceSpec};
use ankle_mppi::sim::scenario::Scenario;
use nalgebra::Vector2;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn plant() -> Plant {
    Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap()
}

/// Runs `scenarios/faults/<name>.toml`, with its faults or (`strip`) without them.
fn run(name: &str, strip: bool) -> ScenarioRun {
    let path = root().join("scenarios/faults").join(format!("{name}.toml"));
    let (mut scenario, reference) = Scenario::load(&path).unwrap();
    scenario.weights = Some(root().join("assets/mapping_nn.json"));
    if strip {
        scenario.faults.clear();
    }
    run_scenario(
        &mut plant(),
        scenario,
        reference,
        &path,
        Pacing::AsFastAsPossible,
    )
    .unwrap()
}

/// The tick indices of the fault window [start, start + duration).
fn window(run: &ScenarioRun) -> std::ops::Range<usize> {
    let f = &run.scenario.faults[0];
    let start = (f.start_s * 1000.0).round() as usize;
    start..start + (f.duration_s * 1000.0).round() as usize
}

fn names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(root().join("scenarios/faults"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn every_fault_scenario_runs_every_controller_and_changes_nothing_before_the_fault() {
    let names = names();
    assert!(names.len() >= 7, "{names:?}");
    for name in names {
        let faulty = run(&name, false);
        let clean = run(&name, true);
        let w = window(&faulty);
        for (f, c) in faulty.traces.iter().zip(&clean.traces) {
            let who = format!("{name}, {}", f.controller);
            assert_eq!(f.t.len(), 3000, "{who}: the run went to its end");
            assert!(
                f.torque.iter().flatten().all(|t| t.is_finite()),
                "{who}: a non-finite torque reached the plant"
            );
            // Bit for bit the same until the fault starts: the injection touches nothing
            // outside its window.
            assert_eq!(f.q_true[..w.start], c.q_true[..w.start], "{who}");
            assert_eq!(f.torque[..w.start], c.torque[..w.start], "{who}");
            // And the fault does something: the state differs after it starts.
            assert_ne!(f.q_true[w.start..], c.q_true[w.start..], "{who}: no effect");
            let m = faulty.metrics[faulty
                .traces
                .iter()
                .position(|t| t.controller == f.controller)
                .unwrap()]
            .faults
            .as_ref()
            .expect("fault metrics");
            assert!(m.violation_after_rad.is_finite() && m.max_deviation_rad.is_finite());
        }
    }
}

#[test]
fn a_dropout_shows_nan_to_the_controller_and_its_motor_gets_no_torque() {
    let r = run("encoder_dropout", false);
    let w = window(&r);
    for (tr, m) in r.traces.iter().zip(&r.metrics) {
        let who = &tr.controller;
        for k in w.start - 5..w.end + 5 {
            let lost = w.contains(&k);
            assert_eq!(tr.psi[k][0].is_nan(), lost, "{who} tick {k}: what it saw");
            assert!(tr.psi[k][1].is_finite(), "{who}: the right motor reads on");
            assert!(tr.psi_true[k][0].is_finite(), "{who}: the truth is logged");
            if lost {
                assert_eq!(tr.torque[k][0], 0.0, "{who} tick {k}: safe torque off");
            }
        }
        assert_eq!(
            m.faults.as_ref().unwrap().fallback_ticks,
            w.len(),
            "{who}: every lost tick ran the fallback"
        );
    }
}

#[test]
fn a_freeze_holds_the_reading_a_jump_offsets_it_and_torque_faults_act_on_the_applied_torque() {
    let freeze = run("encoder_freeze", false);
    let w = window(&freeze);
    for tr in &freeze.traces {
        // Every tick of the window reads the encoder's last value before it.
        for k in w.clone() {
            assert_eq!(
                tr.psi[k][0],
                tr.psi_true[w.start - 1][0],
                "{} tick {k}",
                tr.controller
            );
        }
        assert_ne!(
            tr.psi_true[w.end - 1][0],
            tr.psi_true[w.start - 1][0],
            "it moved"
        );
        assert_eq!(
            tr.psi[w.end][0], tr.psi_true[w.end][0],
            "and reads again after"
        );
    }
    let jump = run("encoder_jump", false);
    let w = window(&jump);
    for tr in &jump.traces {
        for k in w.clone() {
            // The trace holds micro-radians; 1e-12 is float noise.
            assert!(
                (tr.psi[k][0] - tr.psi_true[k][0] - 0.02).abs() < 1e-12,
                "{}",
                tr.controller
            );
        }
        assert_eq!(tr.psi[w.end][0], tr.psi_true[w.end][0]);
    }
    let loss = run("torque_loss", false);
    let w = window(&loss);
    for tr in &loss.traces {
        assert!(tr.torque[w.clone()].iter().all(|t| t[0] == 0.0));
        assert!(tr.torque[w.end..w.end + 50].iter().any(|t| t[0] != 0.0));
    }
    // A spike of +20 N m: the applied torque is the clean one plus 20, up to the 45 N m limit.
    let spike = run("torque_spike", false);
    let w = window(&spike);
    for tr in &spike.traces {
        let k = w.start;
        assert!(tr.torque[k][0] > 20.0 - 45.0 && tr.torque[k][0] <= 45.0);
    }
    let clean = run("torque_spike", true);
    for (f, c) in spike.traces.iter().zip(&clean.traces) {
        let k = w.start;
        let expected = (c.torque[k][0] + 20.0).min(45.0);
        assert!((f.torque[k][0] - expected).abs() < 1e-9, "{}", f.controller);
    }
}

#[test]
fn a_mapping_that_fails_for_one_tick_is_one_fallback_tick() {
    let r = run("mapping_fail", false);
    let clean = run("mapping_fail", true);
    for (tr, m) in r.traces.iter().zip(&r.metrics) {
        let f = m.faults.as_ref().unwrap();
        assert!(
            f.fallback_ticks >= 1,
            "{}: the failure was seen ({f:?})",
            tr.controller
        );
        let c = clean
            .metrics
            .iter()
            .zip(&clean.traces)
            .find(|(_, t)| t.controller == tr.controller)
            .unwrap()
            .1;
        assert_eq!(
            f.fallback_ticks,
            c.fallbacks.total() + 1,
            "{}: exactly the failed tick more than without it",
            tr.controller
        );
        // The estimate is NaN on the failed tick: the mapping gave nothing.
        let k = window(&r).start;
        assert!(tr.q_estimate[k][0].is_nan(), "{}", tr.controller);
    }
}

/// A controller that returns NaN from its 10th tick: a bug the loop must catch.
struct Broken(usize);

impl Controller for Broken {
    fn name(&self) -> &str {
        "broken"
    }
    fn reset(&mut self, _m: &Measurement) {
        self.0 = 0;
    }
    fn tick(
        &mut self,
        _m: &Measurement,
        _r: &JointReference,
        _l: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        self.0 += 1;
        let t = if self.0 > 10 { f64::NAN } else { 0.0 };
        let nan = Vector2::repeat(f64::NAN);
        (
            Command {
                torque: Vector2::new(t, 0.0),
                psi_desired: nan,
                psi_dot_desired: nan,
                q_estimate: nan,
                q_dot_estimate: nan,
            },
            TickStatus::direct(std::time::Instant::now(), None),
        )
    }
}

#[test]
fn a_non_finite_torque_stops_the_run_before_it_reaches_the_plant() {
    let mut plant = plant();
    let mut robot = plant.robot(&Default::default(), 1).unwrap();
    let reference = Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.1, 0.1],
        time_s: 0.05,
    })
    .unwrap();
    let episode = Episode {
        reference: &reference,
        limits: None,
        duration_s: 0.1,
        pacing: Pacing::AsFastAsPossible,
    };
    let err = run_episode(&mut plant, &mut robot, &mut Broken(0), "broken", &episode).unwrap_err();
    assert!(
        matches!(err, PlantError::NonFiniteCommand { tick: 10, .. }),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("'broken'") && text.contains("tick 10"),
        "{text}"
    );
}

/// The committed searched gains of the hardware part (`results/hardware/*/best.json`): the PD's
/// settings and MPPI's actuator kp, kd.
fn hardware_gains() -> (ankle_mppi::control::pd::PdSettings, [f64; 2]) {
    let read = |part: &str| -> serde_json::Value {
        let path = root().join("results/hardware").join(part).join("best.json");
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let (pd, mppi) = (read("pd_tuning"), read("mppi_tuning"));
    let pair = |v: &serde_json::Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
    let settings = ankle_mppi::control::pd::PdSettings {
        kp: pair(&pd["best"]["kp"]),
        kd: pair(&pd["best"]["kd"]),
    };
    (
        settings,
        [mppi["kp"].as_f64().unwrap(), mppi["kd"].as_f64().unwrap()],
    )
}

#[test]
fn a_fault_scenario_runs_under_the_hardware_set_up_into_its_folder() {
    use ankle_mppi::study::paths::Paths;
    let results = tempfile::tempdir().unwrap();
    let paths = Paths {
        model: root().join(ankle_mppi::plant::DEFAULT_MODEL),
        weights: root().join("assets/mapping_nn.json"),
        scenarios: root().join("scenarios"),
        results: results.path().to_path_buf(),
    };
    let file = root().join("scenarios/faults/torque_loss.toml");
    let out = results.path().join("hardware/faults");
    let gains = hardware_gains();
    let hw = ankle_mppi::study::faults::run_on_hardware(&mut plant(), &paths, &file, &gains, &out)
        .unwrap();
    assert!(
        hw.scenario.description.contains("hardware profile"),
        "{}",
        hw.scenario.description
    );
    assert_eq!(hw.scenario.plant.profile_name(), "hardware");
    let ideal = run("torque_loss", false);
    assert_eq!(hw.traces.len(), ideal.traces.len());
    for ((t, m), i) in hw.traces.iter().zip(&hw.metrics).zip(&ideal.traces) {
        let who = &t.controller;
        assert_eq!(t.t.len(), 3000, "{who}: the run went to its end");
        assert!(t.torque.iter().flatten().all(|x| x.is_finite()), "{who}");
        assert!(m.faults.is_some(), "{who}: no fault metrics");
        assert_ne!(
            t.q_true, i.q_true,
            "{who}: the same run as on the ideal plant"
        );
    }
    assert!(
        out.join("torque_loss").is_dir(),
        "nothing written under {}",
        out.display()
    );
}
