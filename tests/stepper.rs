//! `sim::stepper`: the loop one tick at a time with the torque from outside (the Python
//! package's Gymnasium environment) runs the scenario's episode of a controller bit for bit
//! when it is driven by that controller's torques, on the hardware profile's robot (its
//! variant model, encoder, delays and torque errors) and through a fault; and its cost is
//! MPPI's.

use std::path::{Path, PathBuf};

use ankle_mppi::control::kind::BuildContext;
use ankle_mppi::control::{JointLimits, JointReference};
use ankle_mppi::plant::Plant;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment::run_scenario;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::sim::stepper::{StepCost, Stepper};
use nalgebra::Vector2;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A step into the limits on the hardware robot with a torque fault, 0.5 s.
const SCENARIO: &str = r#"
name = "stepper"
duration_s = 0.5
seed = 3
mapping = "network"

[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.2, 0.2]
time_s = 0.1

[limits]
lower = [-0.3, -0.3]
upper = [0.15, 0.15]

[plant]
profile = "hardware"

[[controller]]
kind = "pd"

[[controller]]
kind = "pd_cbf"

[[faults]]
kind = "torque_scale"
motor = "right"
start_s = 0.3
duration_s = 0.05
scale = 0.5
"#;

#[test]
fn stepped_with_a_controllers_torques_it_runs_that_controllers_episode() {
    let path = Path::new("stepper.toml");
    let (scenario, reference) = Scenario::parse(SCENARIO, path).unwrap();
    let model = root().join("assets/ankle_fourbar.xml");
    let mut plant = Plant::load(&model).unwrap();
    let run = run_scenario(
        &mut plant,
        scenario.clone(),
        reference.clone(),
        path,
        Pacing::AsFastAsPossible,
    )
    .unwrap();
    let mut stepper = Stepper::new(
        Plant::load(&model).unwrap(),
        scenario.clone(),
        reference,
        path,
    )
    .unwrap();
    assert_eq!(stepper.ticks(), 500);
    for (spec, trace) in scenario.controllers.iter().zip(&run.traces) {
        let ctx = BuildContext {
            mapping: stepper.mapping().clone(),
            seed: scenario.seed,
            enforce_deadline: false,
        };
        let mut controller = spec.build(&ctx).unwrap();
        let mut obs = stepper.reset();
        controller.reset(&obs.reading);
        for k in 0..stepper.ticks() {
            assert_eq!(
                <[f64; 2]>::from(obs.truth.q),
                trace.q_true[k],
                "{} tick {k}",
                spec.name
            );
            assert_eq!(
                <[f64; 2]>::from(obs.reading.psi),
                trace.psi[k],
                "{} tick {k}",
                spec.name
            );
            let r = JointReference {
                q: obs.q_desired,
                q_dot: obs.q_dot_desired,
            };
            let (cmd, _) = controller.tick(&obs.reading, &r, scenario.limits.as_ref());
            let step = stepper.step(cmd.torque).unwrap();
            assert_eq!(
                <[f64; 2]>::from(step.applied),
                trace.torque[k],
                "{} tick {k}",
                spec.name
            );
            assert_eq!(step.saturated, trace.saturated[k]);
            assert_eq!(step.done, k + 1 == stepper.ticks());
            obs = step.observation;
        }
    }
}

#[test]
fn the_cost_is_mppis_tracking_cost_with_the_limit_penalty() {
    let cost = StepCost::default();
    assert_eq!(
        (cost.tracking_weight, cost.limit_penalty, cost.limit_slope),
        (1000.0, 1e6, 0.0),
        "MPPI's defaults"
    );
    let limits = JointLimits::new(Vector2::new(-0.1, -0.1), Vector2::new(0.1, 0.1)).unwrap();
    let q_d = Vector2::new(0.05, 0.0);
    let inside = Vector2::new(0.02, 0.01);
    // Equal to rounding: the errors are differences of decimals (0.05 - 0.02 is not 0.03).
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    let e2 = 0.03f64.powi(2) + 0.01f64.powi(2);
    assert!(close(cost.of(inside, q_d, Some(&limits)), 1000.0 * e2));
    let outside = Vector2::new(0.12, 0.0);
    let sloped = StepCost {
        limit_slope: 10.0,
        ..cost
    };
    let tracking = 1000.0 * 0.07f64.powi(2);
    assert!(close(cost.of(outside, q_d, Some(&limits)), tracking + 1e6));
    let expected = tracking + 1e6 * (1.0 + 10.0 * 0.02);
    assert!(close(sloped.of(outside, q_d, Some(&limits)), expected));
    assert!(
        close(cost.of(outside, q_d, None), tracking),
        "no limits, no penalty"
    );
}

#[test]
fn a_non_finite_torque_is_refused_before_the_plant() {
    let path = Path::new("stepper.toml");
    let (scenario, reference) = Scenario::parse(SCENARIO, path).unwrap();
    let plant = Plant::load(root().join("assets/ankle_fourbar.xml")).unwrap();
    let mut stepper = Stepper::new(plant, scenario, reference, path).unwrap();
    stepper.reset();
    let err = stepper.step(Vector2::new(f64::NAN, 0.0)).unwrap_err();
    assert!(
        err.to_string().contains("NaN") || err.to_string().to_lowercase().contains("nan"),
        "{err}"
    );
    // The plant did not move: the next finite step starts from tick 0.
    let step = stepper.step(Vector2::zeros()).unwrap();
    assert_eq!(step.observation.tick, 1);
}
