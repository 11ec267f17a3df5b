//! Short versions of the paper's scenarios in the MuJoCo closed loop, network mapping.
//!
//! The event is at 0.3 s instead of 8 s (the first 8 s of the paper's runs only hold the
//! start pose), so each run takes a fraction of a second. Deadlines are off so the results do
//! not depend on the load of the test machine.

use std::path::Path;
use std::sync::Arc;

use ankle_mppi::control::JointLimits;
use ankle_mppi::control::mppi::{Mppi, MppiSettings};
use ankle_mppi::control::pd::{PdController, PdSettings};
use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::robot::Robot;
use ankle_mppi::sim::episode::{Episode, Pacing, run_episode};
use ankle_mppi::sim::metrics::{RunMetrics, evaluate};
use ankle_mppi::sim::reference::{Reference, ReferenceSpec};
use ankle_mppi::sim::trace::Trace;
use nalgebra::Vector2;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn setup() -> (Plant, Arc<dyn Mapping>) {
    let plant = Plant::load(root().join("assets/ankle_fourbar.xml")).unwrap();
    // The rollouts' batch precision the experiments use (f32; see network::MPPI_BATCH_PRECISION).
    let network = MappingNetwork::load(root().join("assets/mapping_nn.json"))
        .unwrap()
        .with_batch_precision(ankle_mppi::mapping::network::MPPI_BATCH_PRECISION);
    (plant, Arc::new(network))
}

fn step() -> Reference {
    Reference::new(ReferenceSpec::Step {
        start: [0.0, 0.0],
        target: [0.2, 0.2],
        time_s: 0.3,
    })
    .unwrap()
}

fn mppi(mapping: &Arc<dyn Mapping>, temperature: f64) -> Mppi {
    let settings = MppiSettings {
        temperature,
        deadline_s: f64::INFINITY,
        seed: 1,
        ..MppiSettings::default()
    };
    Mppi::new(settings, Arc::clone(mapping)).unwrap()
}

fn run(
    plant: &mut Plant,
    controller: &mut dyn ankle_mppi::control::Controller,
    reference: &Reference,
    limits: Option<&JointLimits>,
    duration: f64,
) -> (Trace, RunMetrics) {
    let episode = Episode {
        reference,
        limits,
        duration_s: duration,
        pacing: Pacing::AsFastAsPossible,
    };
    let trace = run_episode(
        plant,
        &mut Robot::ideal(),
        controller,
        "controller",
        &episode,
    )
    .unwrap();
    let metrics = evaluate(&trace, reference, limits);
    (trace, metrics)
}

#[test]
fn mppi_and_pd_reach_the_step() {
    let (mut plant, mapping) = setup();
    let reference = step();
    // 1.5 s after the step: the steady-state window (the last second) starts after settling.
    // Settles within 0.2 s of the step (the paper: 0.1 s), with little overshoot, for every
    // seed (seen over seeds 0-4: 54-65 ms, at most 1.5 mrad).
    for seed in 0..5 {
        let settings = MppiSettings {
            seed,
            ..mppi(&mapping, 0.1).settings().clone()
        };
        let mut controller = Mppi::new(settings, Arc::clone(&mapping)).unwrap();
        let (_, m) = run(&mut plant, &mut controller, &reference, None, 1.8);
        assert!(
            m.settling_time_s.is_some_and(|t| t < 0.2),
            "seed {seed}: {m:?}"
        );
        assert!(m.overshoot_rad.unwrap() < 0.005, "seed {seed}: {m:?}");
        // The paper's MPPI roll RMSE after settling, 0.00029 rad, as the bound. Seen 0.013
        // mrad roll, 0.045 mrad overall (the pitch holds the foot against gravity, which the
        // rollouts from psi^d do not see). Independent draws gave ~1 mrad here.
        assert!(
            m.roll.steady_state_error_rad < 0.00029,
            "seed {seed}: {m:?}"
        );
        assert!(m.steady_state_error_rad < 0.00029, "seed {seed}: {m:?}");
    }
    let mut pd = PdController::new(PdSettings::default(), Arc::clone(&mapping)).unwrap();
    let (_, m) = run(&mut plant, &mut pd, &reference, None, 1.8);
    assert!(m.settling_time_s.is_some_and(|t| t < 0.2), "{m:?}");
    assert!(m.steady_state_error_rad < 0.002, "{m:?}");
}

#[test]
fn mppi_stays_inside_a_limit_below_the_target_and_pd_crosses_it() {
    let (mut plant, mapping) = setup();
    let reference = step();
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.15, 0.15)).unwrap();
    // Every seed: the arrival at the limit is where a draw could carry the foot through it
    // (seen 0-1.3 mrad over seeds 0-4; 0-9 mrad with R = 0.05 in the 10 s scenario).
    for seed in 0..5 {
        let settings = MppiSettings {
            seed,
            ..mppi(&mapping, 1.0).settings().clone()
        };
        let mut controller = Mppi::new(settings, Arc::clone(&mapping)).unwrap();
        let (_, m) = run(&mut plant, &mut controller, &reference, Some(&limits), 1.3);
        assert!(
            m.max_violation_rad < 0.005,
            "seed {seed}: MPPI crossed the limit: {m:?}"
        );
        // It still goes as far as the limit allows.
        assert!(m.steady_state_error_rad < 0.06, "seed {seed}: {m:?}");
    }
    let mut pd = PdController::new(PdSettings::default(), Arc::clone(&mapping)).unwrap();
    let (_, m) = run(&mut plant, &mut pd, &reference, Some(&limits), 1.3);
    assert!(m.max_violation_rad > 0.03, "PD ignores limits: {m:?}");
}

#[test]
fn mppi_respects_limits_that_clip_a_sine() {
    let (mut plant, mapping) = setup();
    let reference = Reference::new(ReferenceSpec::Sine {
        offset: [0.0, 0.0],
        amplitude: [0.25, 0.25],
        frequency_hz: [0.5, 0.5],
        start_s: 0.2,
    })
    .unwrap();
    let limits = JointLimits::new(Vector2::new(-0.15, -0.15), Vector2::new(0.15, 0.15)).unwrap();
    let (_, m) = run(
        &mut plant,
        &mut mppi(&mapping, 1.0),
        &reference,
        Some(&limits),
        2.2,
    );
    assert!(m.max_violation_rad < 0.005, "{m:?}");
    // And it tracks the part of the sine inside the limits.
    assert!(m.rmse_feasible_rad < 0.02, "{m:?}");
}

#[test]
fn the_same_seed_gives_the_same_trace() {
    let (mut plant, mapping) = setup();
    let reference = step();
    let (a, _) = run(&mut plant, &mut mppi(&mapping, 0.1), &reference, None, 0.6);
    let (b, _) = run(&mut plant, &mut mppi(&mapping, 0.1), &reference, None, 0.6);
    assert_eq!(a.q_true, b.q_true);
    assert_eq!(a.torque, b.torque);
    assert_eq!(a.psi_desired, b.psi_desired);
}

#[test]
fn the_controllers_never_see_the_true_joint_state() {
    // A controller gets only a Measurement (actuator angles and velocities): its joint
    // estimate differs from the truth by the mapping's error, not zero.
    let (mut plant, mapping) = setup();
    let (trace, _) = run(&mut plant, &mut mppi(&mapping, 0.1), &step(), None, 0.6);
    let differs = trace
        .q_estimate
        .iter()
        .zip(&trace.q_true)
        .filter(|(e, t)| e != t)
        .count();
    assert!(differs > trace.len() / 2);
}

#[test]
fn a_paced_loop_keeps_the_wall_clock_and_changes_no_command() {
    let (mut plant, mapping) = setup();
    let reference = step();
    let pd = || PdController::new(PdSettings::default(), Arc::clone(&mapping)).unwrap();
    let (offline, _) = run(&mut plant, &mut pd(), &reference, None, 0.4);
    assert!(offline.realtime.is_none());
    for pacing in [Pacing::RealTime, Pacing::RealTimeSleeping] {
        let episode = Episode {
            reference: &reference,
            limits: None,
            duration_s: 0.4,
            pacing,
        };
        let start = std::time::Instant::now();
        let paced =
            run_episode(&mut plant, &mut Robot::ideal(), &mut pd(), "pd", &episode).unwrap();
        let wall = start.elapsed().as_secs_f64();
        // Tick 399 starts 399 ms after tick 0, however the loop waits.
        assert!(wall >= 0.399, "{pacing:?}: {wall} s");
        let report = paced.realtime.expect("a paced run reports its pacing");
        assert_eq!(report.ticks, 400, "{pacing:?}");
        assert!(report.jitter_us_mean >= 0.0 && report.jitter_us_max.is_finite());
        // The wall clock decides when a tick runs, never what it commands.
        assert_eq!(paced.torque, offline.torque, "{pacing:?}");
        assert_eq!(paced.q_true, offline.q_true, "{pacing:?}");
    }
}
