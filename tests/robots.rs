//! A robot someone else modelled, brought through a manifest (docs/robots.md): a two-motor
//! closed-chain ankle written here, with names of its own, other dimensions, plain `<motor>`
//! actuators and no sensors, runs through `run`, `sweep` and the mapping commands; and the
//! models a user may bring that cannot run are refused before any run, naming the problem.

use std::path::Path;
use std::process::{Command, Output};

use ankle_mppi::plant::manifest::{RobotManifest, Sensors};
use ankle_mppi::plant::{Plant, PlantError};

/// The ankle: foot ball points 40 mm behind the ankle centre and 28 mm aside, cranks of
/// 40 mm whose pivots stand 170 mm (a) and 130 mm (b) above the ball points, so that at
/// qpos0 the cranks point back and the rods hang straight down: the loops are closed.
/// Every name differs from the bundled model's.
const MY_ANKLE: &str = r#"
<mujoco model="my_ankle">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" solver="Newton" iterations="100"
          tolerance="1e-10" ls_iterations="50">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="crank">
      <joint type="hinge" axis="0 1 0" armature="0.03" damping="0.05"/>
    </default>
    <default class="link">
      <joint type="ball" armature="0.0001" damping="0.001"/>
    </default>
  </default>
  <worldbody>
    <body name="leg">
      <geom type="capsule" fromto="0 0 0.03 0 0 0.3" size="0.02" mass="2.0"/>
      <body name="crank_a" pos="0 0.028 0.17">
        <joint name="crank_a_hinge" class="crank"/>
        <geom type="capsule" fromto="0 0 0 -0.04 0 0" size="0.008" mass="0.15"/>
        <body name="link_a" pos="-0.04 0 0">
          <joint name="link_a_top" class="link"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.17" size="0.005" mass="0.06"/>
          <site name="link_a_bottom" pos="0 0 -0.17"/>
        </body>
      </body>
      <body name="crank_b" pos="0 -0.028 0.13">
        <joint name="crank_b_hinge" class="crank"/>
        <geom type="capsule" fromto="0 0 0 -0.04 0 0" size="0.008" mass="0.15"/>
        <body name="link_b" pos="-0.04 0 0">
          <joint name="link_b_top" class="link"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.13" size="0.005" mass="0.06"/>
          <site name="link_b_bottom" pos="0 0 -0.13"/>
        </body>
      </body>
      <body name="sole">
        <joint name="pitch_hinge" type="hinge" axis="0 1 0" range="-0.6 0.4" damping="0.02"/>
        <joint name="roll_hinge" type="hinge" axis="1 0 0" range="-0.3 0.3" damping="0.02"/>
        <geom type="box" pos="0.03 0 -0.05" size="0.1 0.045 0.015" mass="1.0"/>
        <site name="heel_a" pos="-0.04 0.028 0"/>
        <site name="heel_b" pos="-0.04 -0.028 0"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="close_a" site1="link_a_bottom" site2="heel_a" solref="0.002 1"
             solimp="0.9999 0.9999 0.001"/>
    <connect name="close_b" site1="link_b_bottom" site2="heel_b" solref="0.002 1"
             solimp="0.9999 0.9999 0.001"/>
  </equality>
  <actuator>
    <motor name="drive_a" joint="crank_a_hinge" gear="1" ctrlrange="-40 40"/>
    <motor name="drive_b" joint="crank_b_hinge" gear="1" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
"#;

/// Only names: no sensors (so the joint state is read), the model's ranges and limits.
const MANIFEST: &str = r#"
name = "my_ankle"
model = "my_ankle.xml"
joints = ["pitch_hinge", "roll_hinge"]
motors = ["crank_a_hinge", "crank_b_hinge"]
actuators = ["drive_a", "drive_b"]
loops = ["close_a", "close_b"]
[kinematics]
rod_balls = ["link_a_top", "link_b_top"]
rod_ends = ["link_a_bottom", "link_b_bottom"]
foot_balls = ["heel_a", "heel_b"]
"#;

/// A short step inside the small ankle's range.
fn scenario(mapping: &str) -> String {
    format!(
        r#"
name = "mine"
duration_s = 0.4
seed = 2
mapping = "{mapping}"
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.1, 0.05]
time_s = 0.1
[[controller]]
kind = "mppi"
[[controller]]
kind = "pd"
"#
    )
}

fn ankle_mppi(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ankle-mppi"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn ok(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn refused(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A folder with the robot (`robot/`) and a scenario, `xml` as its model.
fn robot_dir(xml: &str, manifest: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("robot")).unwrap();
    std::fs::write(dir.path().join("robot/my_ankle.xml"), xml).unwrap();
    std::fs::write(dir.path().join("robot/robot.toml"), manifest).unwrap();
    dir
}

fn load(xml: &str, manifest: &str) -> Result<Plant, PlantError> {
    let dir = robot_dir(xml, manifest);
    Plant::load(dir.path().join("robot/robot.toml"))
}

#[test]
fn a_model_with_only_its_names_in_a_manifest_loads_with_the_sensors_latency() {
    let dir = robot_dir(MY_ANKLE, MANIFEST);
    let manifest = RobotManifest::load(&dir.path().join("robot/robot.toml")).unwrap();
    assert_eq!(manifest.names.sensors, Sensors::JointState);
    assert_eq!(manifest.network, dir.path().join("robot/mapping_nn.json"));
    let mut plant = Plant::load_robot(&manifest).unwrap();
    assert_eq!(plant.torque_limit(), [[-40.0, 40.0]; 2]);
    let g = plant.geometry().unwrap();
    // The dimensions written above, read back from the compiled model.
    assert!((g.legs[0].crank_radius - 0.04).abs() < 1e-12);
    assert!((g.legs[0].rod_length - 0.17).abs() < 1e-12);
    assert!((g.legs[1].rod_length - 0.13).abs() < 1e-12);
    assert_eq!(g.joint_range, [[-0.6, 0.4], [-0.3, 0.3]]);
    // The joint state read as MuJoCo's sensors would be: one tick old. After one step under
    // a torque, the reading is still the start pose; after the second it is the first step's.
    plant.reset();
    plant.set_torque(nalgebra::Vector2::new(5.0, 5.0));
    plant.step().unwrap();
    assert_eq!(plant.measure().psi, nalgebra::Vector2::zeros());
    let moved = plant.joint_qpos("crank_a_hinge").unwrap();
    assert!(moved > 0.0);
    plant.step().unwrap();
    assert_eq!(plant.measure().psi[0], moved);
    assert!(
        plant.joint_truth().q[0] != 0.0,
        "the foot moved with both motors"
    );
}

#[test]
fn the_manifest_overrides_the_models_limits() {
    let manifest =
        format!("{MANIFEST}[limits]\nroll_rad = [-0.2, 0.25]\ntorque_left_nm = [-30, 35]\n");
    // The folder stays while the variant reads the model again.
    let dir = robot_dir(MY_ANKLE, &manifest);
    let plant = Plant::load(dir.path().join("robot/robot.toml")).unwrap();
    assert_eq!(plant.torque_limit(), [[-30.0, 35.0], [-40.0, 40.0]]);
    assert_eq!(plant.geometry().unwrap().joint_range[1], [-0.2, 0.25]);
    // A variant is built from the same source: the overrides hold there too.
    let spec = ankle_mppi::plant::spec::PlantSpec::default();
    let mut with_payload = spec.clone();
    with_payload.mechanism.payload_kg = 0.5;
    let variant = plant.variant(&with_payload).unwrap();
    assert_eq!(variant.torque_limit(), [[-30.0, 35.0], [-40.0, 40.0]]);
}

#[test]
fn models_that_cannot_run_are_refused_naming_the_problem() {
    // A loop that is not closed at qpos0: the gap is named.
    let open = MY_ANKLE.replace(
        r#"<site name="heel_b" pos="-0.04 -0.028 0"/>"#,
        r#"<site name="heel_b" pos="-0.04 -0.028 0.004"/>"#,
    );
    let e = load(&open, MANIFEST).unwrap_err().to_string();
    assert!(
        e.contains("right loop is not closed at qpos0") && e.contains("4.000e-3 m apart"),
        "{e}"
    );
    // A name the model lacks: the model's own names of that kind are listed.
    let typo = MANIFEST.replace("\"roll_hinge\"", "\"roll\"");
    let e = load(MY_ANKLE, &typo).unwrap_err().to_string();
    assert!(e.contains("no joint named 'roll'"), "{e}");
    assert!(e.contains("pitch_hinge, roll_hinge"), "{e}");
    let typo = MANIFEST.replace("\"heel_a\"", "\"heel\"");
    let e = load(MY_ANKLE, &typo).unwrap_err().to_string();
    assert!(
        e.contains("no site named 'heel'") && e.contains("heel_a, heel_b"),
        "{e}"
    );
    // A servo instead of a torque motor: says how to write it as a motor.
    let servo = MY_ANKLE.replace(
        r#"<motor name="drive_a" joint="crank_a_hinge" gear="1" ctrlrange="-40 40"/>"#,
        r#"<position name="drive_a" joint="crank_a_hinge" kp="100" ctrlrange="-1 1"/>"#,
    );
    let e = load(&servo, MANIFEST).unwrap_err().to_string();
    assert!(e.contains("'drive_a' is not a plain torque motor"), "{e}");
    assert!(
        e.contains("<motor name=\"drive_a\" joint=\"crank_a_hinge\""),
        "{e}"
    );
    // A manifest naming sensors the model does not have.
    let sensors = format!(
        "{MANIFEST}[sensors]\nmotor_pos = [\"a\", \"b\"]\nmotor_vel = [\"c\", \"d\"]\n\
         joint_pos = [\"e\", \"f\"]\njoint_vel = [\"g\", \"h\"]\n"
    );
    let e = load(MY_ANKLE, &sensors).unwrap_err().to_string();
    assert!(e.contains("sensor"), "{e}");
}

#[test]
fn the_robot_runs_through_run_sweep_and_the_mapping_commands() {
    let dir = robot_dir(MY_ANKLE, MANIFEST);
    let d = dir.path();
    std::fs::write(d.join("exact.toml"), scenario("exact")).unwrap();
    std::fs::write(d.join("network.toml"), scenario("network")).unwrap();

    // Before a network is trained, the network scenario is refused, naming the file.
    let e = refused(&ankle_mppi(d, &["run", "network.toml", "--robot", "robot"]));
    assert!(e.contains("robot/mapping_nn.json"), "{e}");

    // The exact map needs nothing trained. The scenario names the robot itself.
    let named = scenario("exact").replace("seed = 2", "seed = 2\nrobot = \"robot\"");
    std::fs::write(d.join("named.toml"), named).unwrap();
    let stdout = ok(&ankle_mppi(d, &["run", "named.toml"]));
    assert!(stdout.contains("mppi") && stdout.contains("pd"), "{stdout}");
    let record = std::fs::read_to_string(d.join("runs/mine/provenance.json")).unwrap();
    assert!(record.contains("my_ankle.xml"), "the model is the robot's");

    // The workspace a grid too coarse cannot cover is refused before any sweep.
    let e = refused(&ankle_mppi(
        d,
        &["dataset", "--robot", "robot", "--grid", "5"],
    ));
    assert!(e.contains("reachable pairs"), "{e}");
    // The dataset and the network go beside the manifest by default.
    ok(&ankle_mppi(
        d,
        &["dataset", "--robot", "robot", "--grid", "201"],
    ));
    assert!(d.join("robot/mapping_dataset.csv").is_file());

    // A network trained for one epoch misses the accuracy bound: refused before any run.
    ok(&ankle_mppi(
        d,
        &["train", "--robot", "robot", "--epochs", "1"],
    ));
    let e = refused(&ankle_mppi(d, &["run", "network.toml", "--robot", "robot"]));
    assert!(e.contains("misses the exact map"), "{e}");

    let report = ok(&ankle_mppi(d, &["train", "--robot", "robot"]));
    assert!(report.contains("validation_rmse"), "{report}");
    let out = ankle_mppi(d, &["mapping-report", "--robot", "robot", "--out", "fig3"]);
    let fig3 = ok(&out);
    assert!(d.join("fig3/estimation.png").is_file());
    // The network's slopes against the simulator's finite differences, within the bounds.
    let jacobian = fig3
        .lines()
        .find(|l| l.starts_with("network Jacobian"))
        .unwrap();
    assert!(jacobian.ends_with("passes"), "{fig3}");
    assert!(d.join("fig3/jacobian.json").is_file());
    ok(&ankle_mppi(
        d,
        &[
            "run",
            "network.toml",
            "--robot",
            "robot",
            "--spread-seeds",
            "1",
        ],
    ));

    let sweep = r#"
name = "mine_sweep"
scenarios = ["network"]
seeds = [1]
[axes.mppi]
temperature = [0.1, 1.0]
rollouts = [20]
horizon = [2]
"#;
    std::fs::write(d.join("sweep.toml"), sweep).unwrap();
    let args = [
        "sweep",
        "sweep.toml",
        "--scenarios",
        ".",
        "--robot",
        "robot",
        "--out",
        "swept",
        "--yes",
    ];
    ok(&ankle_mppi(d, &args));
    let csv = std::fs::read_to_string(d.join("swept/sweep.csv")).unwrap();
    assert!(csv.lines().count() >= 3, "{csv}");
}

/// A controller's run, tick by tick: its true joint angles and its torques.
type Ticks = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// One short run of the bundled limit step on `plant`, per controller.
fn limit_step_on(mut plant: Plant) -> Vec<Ticks> {
    use ankle_mppi::sim::episode::Pacing;
    use ankle_mppi::sim::experiment;
    use ankle_mppi::sim::scenario::Scenario;
    let text = ankle_mppi::sim::bundled::scenario("step_limit_below")
        .expect("bundled")
        .0;
    let (mut sc, reference) = Scenario::parse(text, Path::new("s.toml")).unwrap();
    sc.duration_s = 0.3;
    let run = experiment::run_scenario(
        &mut plant,
        sc,
        reference,
        Path::new("s.toml"),
        Pacing::AsFastAsPossible,
    )
    .unwrap();
    run.traces
        .into_iter()
        .map(|t| (t.q_true, t.torque))
        .collect()
}

#[test]
fn the_default_robots_manifest_is_todays_ankle_bit_for_bit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let by_model = Plant::load(root.join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap();
    let manifest = root.join(ankle_mppi::plant::manifest::BUNDLED_MANIFEST_PATH);
    let by_manifest = Plant::load(&manifest).unwrap();
    assert_eq!(by_manifest.manifest().name, "ankle_fourbar");
    assert_eq!(by_manifest.path(), by_model.path());
    // The same model, the same names, the same weights: the same run, bit for bit.
    assert_eq!(limit_step_on(by_model), limit_step_on(by_manifest));
    // An unknown robot is refused, listing the committed ones.
    let e = RobotManifest::resolve("no_such_ankle")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no robot 'no_such_ankle'"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let out = ankle_mppi(dir.path(), &["inspect", "--robot", "no_such_ankle"]);
    let e = refused(&out);
    assert!(e.contains("robots here: ankle_fourbar"), "{e}");
}

#[test]
fn a_scenario_without_a_robot_keeps_the_committed_sweeps_grid_identity() {
    use ankle_mppi::study::sweep::{GridInputs, Sweep, SweepOverrides};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join(ankle_mppi::plant::DEFAULT_MODEL);
    let weights = root.join(ankle_mppi::mapping::network::DEFAULT_WEIGHTS);
    let mut compared = 0;
    for entry in std::fs::read_dir(root.join("scenarios/sweeps")).unwrap() {
        let file = entry.unwrap().path();
        let sweep = Sweep::load(
            Some(&file),
            &SweepOverrides::default(),
            &root.join("scenarios"),
        )
        .unwrap();
        let csv = root
            .join("results/sweep")
            .join(&sweep.name)
            .join("sweep.csv");
        let Ok(text) = std::fs::read_to_string(&csv) else {
            continue;
        };
        let committed = text.lines().nth(1).unwrap().split(',').next().unwrap();
        let inputs = GridInputs::read(&sweep, &model, &weights).unwrap();
        assert_eq!(sweep.grid_hash(&inputs), committed, "{}", csv.display());
        compared += 1;
    }
    assert!(compared >= 6, "{compared} committed sweeps compared");
}
