//! The MuJoCo plant against the exact kinematics (issue: the closed four-bar ankle).

use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::{Plant, PlantError};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};

fn model_path() -> String {
    format!(
        "{}/{}",
        env!("CARGO_MANIFEST_DIR"),
        ankle_mppi::plant::DEFAULT_MODEL
    )
}

fn load() -> Plant {
    Plant::load(model_path()).expect("the bundled model loads")
}

#[test]
fn loop_stays_closed_under_random_torques() {
    let mut plant = load();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let [lo, hi] = plant.torque_limit()[0];
    let mut worst = 0.0_f64;
    let mut tau = Vector2::zeros();
    for k in 0..2000 {
        // New random torques every 50 ms, anywhere within the limits.
        if k % 50 == 0 {
            tau = Vector2::new(rng.random_range(lo..hi), rng.random_range(lo..hi));
        }
        plant.set_torque(tau);
        plant.step().unwrap();
        worst = worst.max(plant.loop_closure_error());
    }
    println!("largest loop-closure error under random torques: {worst:.3e} m");
    assert!(worst < 1e-3, "loop opened by {worst} m");
}

#[test]
fn loop_is_closed_at_rest() {
    let mut plant = load();
    for _ in 0..1000 {
        plant.step().unwrap();
    }
    let gap = plant.loop_closure_error();
    println!("loop-closure error after 1 s at rest: {gap:.3e} m");
    assert!(gap < 1e-5);
}

/// Holds the motors at `target` with a stiff PD servo until the plant settles.
fn settle_at(plant: &mut Plant, target: Vector2<f64>, steps: usize) {
    for _ in 0..steps {
        let m = plant.measure();
        plant.set_torque(400.0 * (target - m.psi) - 8.0 * m.psi_dot);
        plant.step().unwrap();
    }
}

#[test]
fn simulator_agrees_with_exact_kinematics() {
    let mut plant = load();
    let geometry = AnkleGeometry::from_model(plant.model()).unwrap();
    let exact = ExactMapping::new(geometry.clone());
    let mut worst_forward = 0.0_f64;
    let mut worst_inverse = 0.0_f64;
    let mut points = 0;
    // A grid over the joint range, 10% in from the mechanical stops.
    for a in 0..=6 {
        for b in 0..=6 {
            let q_target =
                geometry.joint_at_fraction(0.1 + 0.8 * a as f64 / 6.0, 0.1 + 0.8 * b as f64 / 6.0);
            let psi_target = geometry.inverse(q_target).unwrap();
            plant.set_pose(psi_target, q_target);
            settle_at(&mut plant, psi_target, 300);
            let psi = plant.measure().psi;
            let q_true = plant.joint_truth().q;
            let q_newton = exact.joint(psi).unwrap();
            let psi_back = geometry.inverse(q_true).unwrap();
            worst_forward = worst_forward.max((q_newton - q_true).abs().max());
            worst_inverse = worst_inverse.max((psi_back - psi).abs().max());
            points += 1;
        }
    }
    println!(
        "{points} poses: |forward(psi) - q_true| <= {worst_forward:.2e} rad, |inverse(q_true) - psi| <= {worst_inverse:.2e} rad"
    );
    assert!(worst_forward < 1e-3);
    assert!(worst_inverse < 1e-3);
}

#[test]
fn missing_model_file_is_a_clear_error() {
    let err = Plant::load("/nonexistent/ankle.xml").unwrap_err();
    assert!(matches!(err, PlantError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/ankle.xml"), "{err}");
}

#[test]
fn a_file_that_is_not_mjcf_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.xml");
    std::fs::write(&path, "this is not XML at all").unwrap();
    let err = Plant::load(&path).unwrap_err();
    assert!(matches!(err, PlantError::Load { .. }), "{err}");
    assert!(err.to_string().contains("notes.xml"), "{err}");
}

#[test]
fn a_model_without_the_ankle_joints_is_refused() {
    let xml = r#"<mujoco><worldbody><body><joint name="hinge" type="hinge"/><geom size="0.1"/></body></worldbody></mujoco>"#;
    let err = Plant::from_xml_str(xml).unwrap_err();
    match &err {
        PlantError::Missing { kind, name, .. } => {
            assert_eq!(*kind, "joint");
            assert_eq!(name, "motor_left");
        }
        other => panic!("expected Missing, got {other}"),
    }
    assert!(err.to_string().contains("motor_left"));
}

#[test]
fn a_model_without_actuators_is_refused() {
    // The bundled model with its <actuator> block removed.
    let xml = std::fs::read_to_string(model_path()).unwrap();
    let start = xml.find("<actuator>").unwrap();
    let end = xml.find("</actuator>").unwrap() + "</actuator>".len();
    let stripped = format!("{}{}", &xml[..start], &xml[end..]);
    let err = Plant::from_xml_str(&stripped).unwrap_err();
    assert!(
        matches!(&err, PlantError::Missing { kind: "actuator", name, .. } if name == "motor_left"),
        "{err}"
    );
}

#[test]
fn torques_are_saturated_at_the_model_limits() {
    let mut plant = load();
    let applied = plant.set_torque(Vector2::new(1000.0, f64::NAN));
    assert_eq!(applied, Vector2::new(plant.torque_limit()[0][1], 0.0));
}

#[test]
fn a_diverging_simulation_stops_with_the_tick_the_time_and_the_cause() {
    use ankle_mppi::sim::episode::{Episode, Pacing, run_episode};
    use ankle_mppi::sim::reference::{Reference, ReferenceSpec};
    let xml = ankle_mppi::plant::BUNDLED_MODEL_XML;
    let reference = Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.1, 0.1],
        time_s: 0.0,
    })
    .unwrap();
    // A gear that makes the motors 10^5 times too strong is refused at load (a gear other
    // than +1 scales every torque the controllers command: tests/refusals.rs).
    let geared = xml.replace("gear=\"1\"", "gear=\"100000\"");
    let err = Plant::from_xml_str(&geared).unwrap_err().to_string();
    assert!(err.contains("gear"), "{err}");
    // A timestep 100 times too large: MuJoCo would reset the state and go on; the run must
    // stop instead.
    {
        let (edited, what) = (
            xml.replace("timestep=\"0.001\"", "timestep=\"0.1\""),
            "timestep",
        );
        assert_ne!(edited, xml, "{what}: the edit applies");
        let mut plant = Plant::from_xml_str(&edited).unwrap();
        let episode = Episode {
            reference: &reference,
            limits: None,
            duration_s: 2.0,
            pacing: Pacing::AsFastAsPossible,
        };
        let mapping = ankle_mppi::sim::experiment::load_mapping(
            ankle_mppi::sim::scenario::MappingKind::Exact,
            None,
            &ankle_mppi::plant::kinematics::AnkleGeometry::from_model(plant.model()).unwrap(),
        )
        .unwrap();
        let mut pd =
            ankle_mppi::control::pd::PdController::new(Default::default(), mapping).unwrap();
        let err = run_episode(
            &mut plant,
            &mut ankle_mppi::plant::robot::Robot::ideal(),
            &mut pd,
            "pd",
            &episode,
        )
        .unwrap_err();
        let text = err.to_string();
        println!("{what}: {text}");
        assert!(matches!(err, PlantError::Diverged { .. }), "{what}: {text}");
        assert!(
            text.contains("diverged at tick") && text.contains("t = "),
            "{text}"
        );
    }
    // The bundled model runs clean: the checks do not fire on a valid run.
    let mut plant = Plant::from_xml_str(xml).unwrap();
    plant.reset();
    for _ in 0..2000 {
        plant.set_torque(nalgebra::Vector2::new(1.0, -1.0));
        plant.step().unwrap();
    }
}
