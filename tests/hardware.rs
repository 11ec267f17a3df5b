//! The hardware effects measured on the MuJoCo plant (issue: the robot as it really is): each
//! effect of the `[plant]` table shows the physics it stands for, not just a stored setting.

use std::path::Path;

use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::plant::spec::PlantSpec;
use ankle_mppi::plant::{Plant, PlantError, play_joint};
use ankle_mppi::sim::episode::{Episode, Pacing, run_episode};
use ankle_mppi::sim::reference::{Reference, ReferenceSpec};
use nalgebra::Vector2;

fn nominal() -> Plant {
    Plant::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(ankle_mppi::plant::DEFAULT_MODEL))
        .expect("the bundled model loads")
}

fn spec(text: &str) -> PlantSpec {
    PlantTable::new(text.parse().unwrap())
        .unwrap()
        .spec()
        .clone()
}

fn variant(text: &str) -> Plant {
    nominal().variant(&spec(text)).unwrap()
}

/// Holds both motors at `target(t)` with a stiff PD on their true angles, for `ticks`; returns
/// per tick (motor angles, ankle angles, applied torques).
fn hold(
    plant: &mut Plant,
    ticks: usize,
    target: impl Fn(f64) -> f64,
) -> Vec<(Vector2<f64>, Vector2<f64>, Vector2<f64>)> {
    plant.reset();
    let mut out = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let m = plant.measure();
        let psi_d = target(k as f64 * plant.timestep());
        let tau = (Vector2::repeat(psi_d) - m.psi) * 2000.0 - m.psi_dot * 20.0;
        let applied = plant.set_torque(tau);
        plant.step().unwrap();
        out.push((plant.measure().psi, plant.joint_truth().q, applied));
    }
    out
}

#[test]
fn the_ideal_table_edits_nothing_and_the_hardware_variant_assembles() {
    let plant = nominal();
    assert!(plant.variant_for(&PlantSpec::default()).unwrap().is_none());
    let hw = PlantTable::profile("hardware").unwrap().spec().clone();
    let mut v = plant.variant(&hw).unwrap();
    // Two more hinges (the backlash) and a payload geom than the bundled model.
    assert_eq!(v.model().ffi().njnt, plant.model().ffi().njnt + 2);
    assert_eq!(v.model().ffi().ngeom, plant.model().ffi().ngeom + 1);
    // The start pose has the foot level and the loops closed, though the motors stand off
    // their nominal zero (the geometry errors).
    v.reset();
    assert!(v.joint_truth().q.abs().max() < 1e-12);
    assert!(v.measure().psi.abs().max() > 0.01, "{:?}", v.measure().psi);
    v.set_torque(Vector2::zeros());
    v.step().unwrap();
    assert!(v.loop_closure_error() < 1e-5, "{}", v.loop_closure_error());
}

#[test]
fn a_geometry_that_cannot_close_its_loops_is_refused() {
    let mut s = PlantSpec::default();
    // 100 mm is beyond the file's bound (refused there, naming the key); built directly it
    // must still be refused by the assembly check.
    s.mechanism.geometry.rod_length_mm.0 = [0.0, 100.0];
    match nominal().variant(&s) {
        Err(PlantError::Assembly { reason, .. }) => {
            assert!(reason.contains("right rod cannot reach"), "{reason}")
        }
        other => panic!("expected an assembly error, got {other:?}"),
    }
    let err = PlantTable::new(
        "[mechanism.geometry]\nrod_length_mm = [0, 100]"
            .parse()
            .unwrap(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("plant.mechanism.geometry.rod_length_mm"),
        "{err}"
    );
}

#[test]
fn a_geometry_error_moves_the_motors_at_the_level_foot_as_the_kinematics_says() {
    let plant = nominal();
    let g = AnkleGeometry::from_model(plant.model()).unwrap();
    let mut v = variant("[mechanism.geometry]\nrod_length_mm = [1.5, 0.0]\n");
    v.reset();
    // A longer left rod: the left crank turns to take up 1.5 mm. First order,
    // dpsi = dl / (rod direction . crank tip velocity per radian) = dl / rho at 90 degrees.
    let psi = v.measure().psi;
    let expect = 1.5e-3 / g.legs[0].crank_radius;
    assert!(
        (psi[0].abs() / expect - 1.0).abs() < 0.05,
        "{psi:?} vs {expect}"
    );
    assert!(psi[1].abs() < 1e-12);
}

#[test]
fn coulomb_friction_holds_the_foot_against_a_small_torque() {
    // Zero motor torque: the frictionless foot falls under gravity; 2 N m of motor friction
    // holds it, and still holds it against an extra 0.5 N m on each motor.
    let run = |plant: &mut Plant, tau: f64| {
        plant.reset();
        for _ in 0..500 {
            plant.set_torque(Vector2::repeat(tau));
            plant.step().unwrap();
        }
        plant.joint_truth().q
    };
    let free = run(&mut nominal(), 0.0);
    let mut rough = variant("[mechanism]\nmotor_friction_nm = 2.0\n");
    let held = run(&mut rough, 0.0);
    let pushed = run(&mut rough, 0.5);
    let shoved = run(&mut rough, 10.0);
    println!("after 0.5 s: free {free:?}, held {held:?}, 0.5 N m {pushed:?}, 10 N m {shoved:?}");
    assert!(free.abs().max() > 0.05, "the free foot falls: {free:?}");
    assert!(held.abs().max() < 1e-3, "friction holds it: {held:?}");
    assert!(
        pushed.abs().max() < 1e-3,
        "a small torque moves nothing: {pushed:?}"
    );
    assert!(
        shoved.abs().max() > 0.05,
        "a large torque breaks it free: {shoved:?}"
    );
}

#[test]
fn backlash_shows_as_a_dead_band_between_motor_and_foot() {
    // Motors held at zero; a slow pitch torque on the foot, +/- 3 N m (well over the foot's
    // own gravity torque), swings the load from one side to the other. Without play the foot
    // moves only by the holding servo's and the loops' compliance; with play each crank also
    // crosses its dead band, so the foot's pitch range grows by J^-1 [b, b] (both cranks
    // through their full play b).
    let play = 0.004;
    let range = |plant: &mut Plant| {
        plant.reset();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..4000 {
            let m = plant.measure();
            plant.set_torque(-m.psi * 2000.0 - m.psi_dot * 20.0);
            let t = k as f64 * plant.timestep();
            plant.set_external_torque(Vector2::new(3.0 * (std::f64::consts::PI * t).sin(), 0.0));
            plant.step().unwrap();
            if k >= 1000 {
                let q = plant.joint_truth().q[0];
                (lo, hi) = (lo.min(q), hi.max(q));
            }
        }
        hi - lo
    };
    let stiff = range(&mut nominal());
    let mut v = variant(&format!("[mechanism]\nbacklash_rad = {play}\n"));
    let loose = range(&mut v);
    let g = AnkleGeometry::from_model(nominal().model()).unwrap();
    let (_, jac) = g.inverse_with_jacobian(Vector2::zeros()).unwrap();
    let expect = (jac.try_inverse().unwrap() * Vector2::repeat(play))[0];
    let band = loose - stiff;
    println!(
        "pitch range {loose:.6} with play, {stiff:.6} without: dead band {band:.6} rad, J^-1 [b, b] = {expect:.6}"
    );
    assert!((band / expect - 1.0).abs() < 0.15, "{band} vs {expect}");
    // The play hinge stays inside its range (the limit is stiff).
    let q = v.joint_qpos(&play_joint(0)).unwrap();
    assert!(q.abs() <= 0.5 * play * 1.1, "{q}");
}

#[test]
fn a_push_is_an_impulse_the_same_impulse_gives_the_same_velocity() {
    // Motors free (zero torque): a pitch push of 1 N m for 10 ms and of 2 N m for 5 ms at
    // t = 0.5 s give the foot the same velocity change over the no-push run (the same
    // impulse, short against the fall under gravity), twice the push twice the change, and
    // before the push nothing differs.
    let run = |text: &str| {
        let s = spec(text);
        let mut plant = nominal();
        let mut robot = plant.robot(&s, 1).unwrap();
        plant.reset();
        let mut q = Vec::new();
        for k in 0..520 {
            plant.set_torque(Vector2::zeros());
            plant.set_external_torque(robot.disturbance(k));
            plant.step().unwrap();
            q.push(plant.joint_truth());
        }
        q
    };
    let push = |torque: f64, ms: f64| {
        format!(
            "[[disturbance.push]]\ntime_s = 0.5\nduration_s = {}\ntorque_nm = [{torque}, 0.0]\n",
            ms * 1e-3
        )
    };
    let base = run("");
    let long = run(&push(1.0, 10.0));
    let short = run(&push(2.0, 5.0));
    let double = run(&push(2.0, 10.0));
    // MuJoCo's sensors report the state a step starts from: the push applied at tick 500
    // shows from the reading after tick 501's step.
    assert_eq!(base[..=500], long[..=500], "nothing before the push");
    assert_ne!(base[501], long[501], "the push starts at its tick");
    // Velocity change of pitch just after the longer push.
    let dv = |r: &[ankle_mppi::plant::JointState]| r[511].q_dot[0] - base[511].q_dot[0];
    let (a, b, c) = (dv(&long), dv(&short), dv(&double));
    println!(
        "pitch velocity change: 10 ms x 1 N m {a:.4}, 5 ms x 2 N m {b:.4}, 10 ms x 2 N m {c:.4} rad/s"
    );
    assert!(a > 0.0, "a positive pitch torque pitches the foot up: {a}");
    assert!((b / a - 1.0).abs() < 0.1, "same impulse: {a} vs {b}");
    assert!((c / a - 2.0).abs() < 0.02, "linear: {a} vs {c}");
}

#[test]
fn the_torque_bandwidth_is_a_first_order_lag_of_its_time_constant() {
    let fc = 100.0;
    let mut v = variant(&format!("[actuator]\nbandwidth_hz = {fc}\n"));
    v.reset();
    let mut force = Vec::new();
    for _ in 0..30 {
        v.set_torque(Vector2::new(10.0, -10.0));
        v.step().unwrap();
        force.push(v.actuator_force());
    }
    let decay = (-v.timestep() * 2.0 * std::f64::consts::PI * fc).exp();
    for w in force.windows(2).skip(1) {
        // What is left of the step shrinks by e^{-dt/tau} each tick (filterexact is exact).
        let ratio = (10.0 - w[1][0]) / (10.0 - w[0][0]);
        // 1e-7: the rounding of 10 - f as f nears 10 (a 1% error in the time constant would
        // move the ratio by ~4e-3).
        assert!((ratio - decay).abs() < 1e-7, "{ratio} vs {decay}");
        assert!((w[1][0] + w[1][1]).abs() < 1e-12, "both motors alike");
    }
    let mut ideal = nominal();
    ideal.reset();
    ideal.set_torque(Vector2::new(10.0, -10.0));
    ideal.step().unwrap();
    assert_eq!(
        ideal.actuator_force()[0],
        10.0,
        "without bandwidth the torque is at once"
    );
}

#[test]
fn a_payload_adds_its_gravity_torque_to_what_the_motors_hold() {
    // Holding the level foot, the motors' torques map to joint torques by J^T (virtual work);
    // 0.5 kg at 35 mm ahead of the pitch axis adds m g x = 0.172 N m of pitch torque.
    let steady = |plant: &mut Plant| hold(plant, 1500, |_| 0.0).last().unwrap().2;
    let base = steady(&mut nominal());
    let loaded = steady(&mut variant(
        "[mechanism]\npayload_kg = 0.5\npayload_pos_m = [0.035, 0.0, -0.07]\n",
    ));
    let g = AnkleGeometry::from_model(nominal().model()).unwrap();
    let (_, jac) = g.inverse_with_jacobian(Vector2::zeros()).unwrap();
    let joint = jac.transpose() * (loaded - base);
    let expect = 0.5 * 9.81 * 0.035;
    println!("extra joint torque held {joint:?}, expected pitch {expect:.4}");
    // The motors hold against the payload's torque: opposite sign, within the small
    // deflection of the holding PD (a few percent).
    assert!((-joint[0] / expect - 1.0).abs() < 0.05, "{joint:?}");
    assert!(joint[1].abs() < 0.01 * expect);
}

/// The PD (exact map) through a 0.05 rad step at `at` s on the plant and robot of `text`, for
/// `duration` s.
fn pd_step(text: &str, at: f64, duration: f64) -> ankle_mppi::sim::trace::Trace {
    let reference = Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.05, 0.05],
        time_s: at,
    })
    .unwrap();
    let episode = Episode {
        reference: &reference,
        limits: None,
        duration_s: duration,
        pacing: Pacing::AsFastAsPossible,
    };
    let s = spec(text);
    let mut plant = nominal();
    let mut robot = plant.robot(&s, 1).unwrap();
    let mapping = ankle_mppi::sim::experiment::load_mapping(
        ankle_mppi::sim::scenario::MappingKind::Exact,
        None,
        &AnkleGeometry::from_model(plant.model()).unwrap(),
    )
    .unwrap();
    let mut pd = ankle_mppi::control::pd::PdController::new(Default::default(), mapping).unwrap();
    run_episode(&mut plant, &mut robot, &mut pd, "pd", &episode).unwrap()
}

#[test]
fn delays_shift_what_the_controller_sees_and_when_the_motors_act() {
    let run = |text: &str| pd_step(text, 0.1, 0.4);
    let k = 3;
    let seen = run(&format!("[sensor]\ndelay_ticks = {k}\n"));
    // The controller sees the encoders k ticks late (the first reading held before that).
    for t in k..seen.len() {
        assert_eq!(seen.psi[t], seen.psi_true[t - k]);
    }
    assert!(seen.psi[..=k].iter().all(|p| *p == seen.psi_true[0]));
    // With a command delay the step's first torque reaches the motors k ticks later: the
    // applied torque stays at rest's until tick 100 + k.
    let ideal = run("");
    let late = run(&format!("[actuator]\ndelay_ticks = {k}\n"));
    let first_move = |tr: &ankle_mppi::sim::trace::Trace| {
        let rest = tr.torque[99];
        (100..tr.len())
            .find(|&i| (tr.torque[i][0] - rest[0]).abs() > 1.0)
            .unwrap()
    };
    let (a, b) = (first_move(&ideal), first_move(&late));
    println!("the step's torque reaches the motors at tick {a} (no delay) and {b} (delay {k})");
    assert_eq!(b - a, k);
}

#[test]
fn every_reading_is_of_the_state_one_step_before() {
    // MuJoCo computes sensors at the start of mj_step: a torque applied at the first step shows
    // in the reading after the second.
    let mut plant = nominal();
    plant.reset();
    let rest = plant.measure();
    plant.set_torque(Vector2::new(20.0, 20.0));
    plant.step().unwrap();
    assert_eq!(
        plant.measure(),
        rest,
        "after one step: the state it started from"
    );
    plant.step().unwrap();
    assert!(
        plant.measure().psi_dot.abs().min() > 0.1,
        "{:?}",
        plant.measure()
    );
}

#[test]
fn a_fresh_reading_sees_the_step_just_taken_and_changes_no_dynamics() {
    // Stepping in MuJoCo's two halves (mj_step2, then mj_step1 on the new state) reads the
    // state the next step starts from: the torque of the first step shows at once.
    let mut plant = nominal();
    plant.reset();
    let rest = plant.measure();
    plant.set_torque(Vector2::new(20.0, 20.0));
    plant.step_fresh().unwrap();
    assert!(
        plant.measure().psi_dot.abs().min() > 0.1,
        "after one step: already moving, {:?} (rest {rest:?})",
        plant.measure()
    );
    // The same torques give the same states bit for bit either way: only the reading's time
    // differs, by exactly one tick.
    let torque = |k: usize| {
        let t = k as f64 * 1e-3;
        Vector2::new(8.0 * (13.0 * t).sin(), -6.0 * (7.0 * t).cos())
    };
    let mut whole = nominal();
    let mut halves = nominal();
    whole.reset();
    halves.reset();
    let (mut late, mut fresh) = (Vec::new(), Vec::new());
    for k in 0..500 {
        whole.set_torque(torque(k));
        halves.set_torque(torque(k));
        whole.step().unwrap();
        halves.step_fresh().unwrap();
        late.push((whole.measure(), whole.joint_truth().q));
        fresh.push((halves.measure(), halves.joint_truth().q));
    }
    for k in 1..500 {
        assert_eq!(late[k], fresh[k - 1], "tick {k}");
    }
    assert!(
        fresh[499].1.abs().max() > 0.01,
        "the foot moved: {:?}",
        fresh[499].1
    );
}

#[test]
fn the_fresh_sensor_key_takes_the_tick_of_latency_out_of_the_loop() {
    let run = |text: &str| pd_step(text, 0.05, 0.2);
    let late = run("");
    let fresh = run("[sensor]\nfresh = true\n");
    // The step's first torque (tick 50) moves the motors: the fresh reading shows it at tick
    // 51, the late one at tick 52.
    let first_seen = |tr: &ankle_mppi::sim::trace::Trace| {
        (1..tr.len())
            .find(|&i| (tr.psi_dot[i][0] - tr.psi_dot[i - 1][0]).abs() > 0.1)
            .unwrap()
    };
    assert_eq!(first_seen(&fresh), 51);
    assert_eq!(first_seen(&late), 52);
    assert!(
        spec("[sensor]\nfresh = true\n")
            .describe()
            .contains("no built-in tick")
    );
}
