//! The second mechanism shipped with the testbed (`assets/robots/g1_ankle`, a G1-class ankle)
//! held to issue 28's bar, a robot's own gains (its manifest's `[gains]`), and the mapping's
//! Jacobian checked against the simulator's.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ankle_mppi::control::registry::ControllerSpec;
use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::accuracy::{self, ReportSettings};
use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::mapping::jacobian_check;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::manifest::{RobotGains, RobotManifest};
use ankle_mppi::settings::Value;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment;
use ankle_mppi::sim::scenario::Scenario;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn g1_manifest() -> PathBuf {
    root().join("assets/robots/g1_ankle/robot.toml")
}

fn g1() -> Plant {
    Plant::load(g1_manifest()).expect("the G1-class robot loads")
}

fn todays() -> Plant {
    Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap()
}

/// Fig. 3's position RMSE (both joints) of `plant`'s own network.
fn fig3_rmse(plant: &mut Plant) -> f64 {
    let network = MappingNetwork::load(&plant.manifest().network).unwrap();
    let trace = accuracy::drive(plant, &[&network], &ReportSettings::default()).unwrap();
    accuracy::errors(&trace, 0).pos_rmse_rad
}

#[test]
fn the_second_mechanism_reaches_the_bar_of_its_issue() {
    let mut g1 = g1();
    assert_eq!(g1.manifest().name, "g1_ankle");
    let geometry = g1.geometry().unwrap();
    // The G1's published ranges, and a mechanism other than today's ankle: equal rods, both
    // motors at one height.
    assert!((geometry.joint_range[0][0] + 0.87267).abs() < 1e-9);
    assert!((geometry.joint_range[1][1] - 0.2618).abs() < 1e-9);
    let rods: Vec<f64> = geometry.legs.iter().map(|l| l.rod_length).collect();
    assert!((rods[0] - rods[1]).abs() < 1e-9, "{rods:?}");
    let today = todays().geometry().unwrap();
    assert!((today.legs[0].rod_length - today.legs[1].rod_length).abs() > 0.01);

    // The network: within 2x of today's robot's position RMSE and under the paper's 3.6 mrad.
    let rmse = fig3_rmse(&mut g1);
    let today_rmse = fig3_rmse(&mut todays());
    assert!(rmse < 2.0 * today_rmse, "{rmse} vs today's {today_rmse}");
    assert!(rmse < 0.0036, "{rmse}");

    // Its Jacobian against the simulator's finite differences.
    let network = MappingNetwork::load(&g1.manifest().network).unwrap();
    let exact = ExactMapping::new(geometry);
    let check = jacobian_check::check(&mut g1, &[&network, &exact]).unwrap();
    assert!(check.passes(), "{check:?}");
    assert!(check.poses >= 40, "{check:?}");

    // MPPI holds the limit below the target to 5 mrad on the ideal plant, with the robot's
    // own gains (the scenario leaves them at their defaults).
    let file = root().join("scenarios/step_limit_below.toml");
    let (mut sc, reference) = Scenario::load(&file).unwrap();
    sc.controllers.retain(|c| c.name == "mppi");
    let run =
        experiment::run_scenario(&mut g1, sc, reference, &file, Pacing::AsFastAsPossible).unwrap();
    assert_eq!(
        run.scenario.controllers[0].get("kp"),
        Some(Value::Real(1400.0))
    );
    let violation = run.metrics[0].max_violation_rad;
    assert!(violation <= 0.005, "{violation}");
}

#[test]
fn the_jacobian_check_tells_the_robots_own_network_from_anothers() {
    let mut g1 = g1();
    let exact = ExactMapping::new(g1.geometry().unwrap());
    let own = MappingNetwork::load(&g1.manifest().network).unwrap();
    // Today's ankle's network, loaded on the G1-class robot: its values are off too, but the
    // point here is that the slopes are.
    let other = MappingNetwork::load(root().join("assets/mapping_nn.json")).unwrap();
    let check = jacobian_check::check(&mut g1, &[&exact, &own, &other]).unwrap();
    let [exact, own, other] = [0, 1, 2].map(|k| &check.mappings[k]);
    // The finite differences agree with the exact map's derivative to the settling accuracy.
    assert!(exact.rel_max < 1e-4, "{exact:?}");
    assert!(own.passes, "{own:?}");
    assert!(!other.passes && other.rel_rms > 0.2, "{other:?}");
}

/// A scenario of one controller of each kind the robot's gains reach, and one PD whose gains
/// the scenario writes.
const FOUR: &str = r#"
name = "four"
duration_s = 0.3
seed = 1
mapping = "exact"
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.1, 0.1]
time_s = 0.1
[[controller]]
kind = "pd"
[[controller]]
kind = "pd_cbf"
name = "written"
kp = [100.0, 100.0]
[[controller]]
kind = "mpc"
[[controller]]
kind = "mppi"
kd = 9.0
"#;

#[test]
fn a_robots_own_gains_fill_only_the_settings_a_scenario_leaves_at_their_defaults() {
    let (sc, _) = Scenario::parse(FOUR, Path::new("four.toml")).unwrap();
    let gains = RobotGains {
        pd: Some(ankle_mppi::plant::manifest::JointGains {
            kp: [700.0, 600.0],
            kd: [9.0, 7.0],
        }),
        mppi: Some(ankle_mppi::plant::manifest::ActuatorGains {
            kp: 1234.0,
            kd: 11.0,
        }),
    };
    let applied = sc.clone().with_robot_gains(&gains).unwrap();
    let get = |c: &ControllerSpec, k: &str| c.get(k).unwrap();
    let [pd, written, mpc, mppi] = [0, 1, 2, 3].map(|k| &applied.controllers[k]);
    assert_eq!(get(pd, "kp"), Value::Pair([700.0, 600.0]));
    assert_eq!(get(pd, "kd"), Value::Pair([9.0, 7.0]));
    // Written in the scenario: kept; its kd was not written: the robot's.
    assert_eq!(get(written, "kp"), Value::Pair([100.0, 100.0]));
    assert_eq!(get(written, "kd"), Value::Pair([9.0, 7.0]));
    assert_eq!(get(mpc, "fallback_kp"), Value::Pair([700.0, 600.0]));
    assert_eq!(get(mppi, "kp"), Value::Real(1234.0));
    assert_eq!(get(mppi, "kd"), Value::Real(9.0));
    // Applying twice changes nothing; a `--set` after it counts as written.
    assert_eq!(applied.clone().with_robot_gains(&gains).unwrap(), applied);
    let set = pd.with("kp", Value::Pair([1.0, 2.0])).unwrap();
    assert!(set.is_written("kp") && !pd.is_written("kp"));
    assert_eq!(
        get(&set.with_robot_gains(&gains).unwrap(), "kp"),
        Value::Pair([1.0, 2.0])
    );
    // No gains: the scenario as it was, and today's ankle has none.
    assert_eq!(
        sc.clone().with_robot_gains(&RobotGains::default()).unwrap(),
        sc
    );
    assert!(RobotManifest::bundled().gains.is_empty());

    // On a robot with gains, a run records the gains that ran, and a sweep point (built
    // through the experiment set-up) runs the same controller.
    let mut plant = g1();
    let robot = plant.manifest().gains;
    let (mut sc, reference) = Scenario::parse(FOUR, Path::new("four.toml")).unwrap();
    sc.controllers.truncate(1);
    let run = experiment::run_scenario(
        &mut plant,
        sc.clone(),
        reference.clone(),
        Path::new("four.toml"),
        Pacing::AsFastAsPossible,
    )
    .unwrap();
    let pd = robot.pd.unwrap();
    assert_eq!(
        run.scenario.controllers[0].get("kp"),
        Some(Value::Pair(pd.kp))
    );
    let geometry = plant.geometry().unwrap();
    let mapping: Arc<dyn Mapping> = Arc::new(ExactMapping::new(geometry));
    let setup = experiment::Setup {
        seed: sc.seed,
        enforce_deadline: false,
    };
    let mut exp = experiment::Experiment::prepare(&mut plant, &sc, &mapping, setup).unwrap();
    let mut c = exp.controller(&sc.controllers[0]).unwrap();
    let episode = experiment::Experiment::episode(&sc, &reference, Pacing::AsFastAsPossible);
    let trace = exp.rig.run(c.as_mut(), "pd", &episode).unwrap();
    assert_eq!(trace.torque, run.traces[0].torque);
}

#[test]
fn a_manifests_gains_are_checked() {
    let text = std::fs::read_to_string(g1_manifest()).unwrap();
    let bad = text.replace("kd = [16.0, 8.0]", "kd = [16.0, -8.0]");
    assert_ne!(bad, text);
    let e = RobotManifest::parse(&bad, &g1_manifest())
        .unwrap_err()
        .to_string();
    assert!(e.contains("gains.pd"), "{e}");
    let unknown = text.replace("mppi = {", "mpc = {");
    let e = RobotManifest::parse(&unknown, &g1_manifest())
        .unwrap_err()
        .to_string();
    assert!(e.contains("mpc"), "{e}");
}

#[test]
fn a_stepped_episode_on_another_robot_sees_through_that_robots_network() {
    use ankle_mppi::sim::stepper::Stepper;
    let file = root().join("scenarios/step.toml");
    let (sc, reference) = Scenario::load(&file).unwrap();
    let stepper = Stepper::new(g1(), sc, reference, &file).unwrap();
    let own = MappingNetwork::load(root().join("assets/robots/g1_ankle/mapping_nn.json")).unwrap();
    let other = MappingNetwork::load(root().join("assets/mapping_nn.json")).unwrap();
    let psi = nalgebra::Vector2::new(0.2, -0.1);
    let seen = stepper.mapping().joint(psi).unwrap();
    assert_eq!(seen, own.joint(psi).unwrap());
    assert_ne!(seen, other.joint(psi).unwrap());
}
