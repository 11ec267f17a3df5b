//! Scenario files: the shipped ones load, and bad ones are refused with a message that names
//! the problem.

use std::path::Path;

use ankle_mppi::plant::Plant;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::sim::scenario::Scenario;

const STEP: &str = r#"
name = "t"
duration_s = 1.0
seed = 1
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.2, 0.2]
time_s = 0.3

[[controller]]
kind = "pd"
"#;

/// STEP with one more controller table: `kind = "mppi"` and the given settings lines.
fn with_mppi(settings: &str) -> String {
    format!("{STEP}\n[[controller]]\nkind = \"mppi\"\n{settings}\n")
}

fn parse(text: &str) -> Result<(), String> {
    Scenario::parse(text, Path::new("test.toml"))
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn refused_with(text: &str, needle: &str) {
    let err = parse(text).expect_err("must be refused");
    assert!(err.contains(needle), "message {err:?} lacks {needle:?}");
    assert!(
        err.contains("test.toml"),
        "message {err:?} lacks the file name"
    );
}

#[test]
fn shipped_scenarios_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let plant = Plant::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ankle_fourbar.xml"))
        .unwrap();
    let geometry = AnkleGeometry::from_model(plant.model()).unwrap();
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let (s, r) = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            s.check_reachable(&r, &geometry, &path).unwrap();
            n += 1;
        }
    }
    assert!(n >= 5, "the five paper scenarios");
}

#[test]
fn a_valid_scenario_parses() {
    parse(STEP).unwrap();
}

#[test]
fn an_unknown_key_is_refused() {
    refused_with(&format!("{STEP}\nextra_key = 3\n"), "extra_key");
    refused_with(
        &STEP.replace("time_s = 0.3", "time_s = 0.3\nwhen = 2"),
        "when",
    );
    refused_with(&with_mppi("rollout = 100"), "rollout");
}

#[test]
fn malformed_toml_is_refused() {
    refused_with("name = \"t\"\nduration_s = [", "test.toml");
    refused_with(
        &STEP.replace("duration_s = 1.0", "duration_s = \"long\""),
        "duration_s",
    );
}

#[test]
fn a_missing_key_is_refused() {
    refused_with(&STEP.replace("seed = 1\n", ""), "seed");
}

#[test]
fn bad_values_are_refused() {
    refused_with(&with_mppi("rollouts = 0"), "rollouts");
    refused_with(&with_mppi("temperature = nan"), "temperature");
    refused_with(&with_mppi("horizon = 0"), "horizon");
    refused_with(
        &STEP.replace("duration_s = 1.0", "duration_s = -1.0"),
        "duration_s",
    );
    refused_with(
        &STEP.replace("target = [0.2, 0.2]", "target = [nan, 0.2]"),
        "target",
    );
    refused_with(
        &STEP.replace("kind = \"pd\"", "kind = \"pd\"\nkp = [-1.0, 1.0]"),
        "kp",
    );
}

#[test]
fn controllers_are_tables_with_unique_names() {
    // The same kind twice, told apart by name, in file order.
    let text = format!(
        "{}\n[[controller]]\nkind = \"mppi\"\nname = \"mppi_l1\"\ntemperature = 1.0\n",
        with_mppi("temperature = 0.1")
    );
    let (s, _) = Scenario::parse(&text, Path::new("test.toml")).unwrap();
    let names: Vec<&str> = s.controllers.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["pd", "mppi", "mppi_l1"]);
    assert_eq!(
        s.controllers[2].get("temperature"),
        Some(ankle_mppi::settings::Value::Real(1.0))
    );
    // A second "mppi" without a name of its own collides with the first.
    refused_with(
        &format!("{}\n[[controller]]\nkind = \"mppi\"\n", with_mppi("")),
        "the name 'mppi' is taken",
    );
    refused_with(
        &STEP.replace("kind = \"pd\"", "kind = \"lqr\""),
        "unknown controller kind 'lqr'",
    );
    refused_with(
        &STEP.replace("\n[[controller]]\nkind = \"pd\"\n", ""),
        "no controller",
    );
    // The seed belongs to the scenario: a controller's own is refused, not silently replaced.
    refused_with(&with_mppi("seed = 5"), "top-level `seed`");
}

#[test]
fn the_old_controller_form_is_refused_with_the_new_one() {
    let old = "name = \"t\"\nduration_s = 1.0\nseed = 1\ncontrollers = [\"mppi\", \"pd\"]\n\
               [reference]\nkind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.2, 0.2]\ntime_s = 0.3\n";
    refused_with(old, "`controllers` is the old form");
    refused_with(old, "[[controller]]\n  kind = \"mppi\"");
    refused_with(
        &format!("{STEP}\n[mppi]\ntemperature = 1.0\n"),
        "`[mppi]` is the old form",
    );
}

#[test]
fn inverted_limits_are_refused() {
    refused_with(
        &format!("{STEP}\n[limits]\nlower = [0.3, -0.3]\nupper = [0.1, 0.3]\n"),
        "pitch",
    );
}

#[test]
fn an_unreachable_target_is_refused() {
    let text = STEP.replace("target = [0.2, 0.2]", "target = [0.2, 0.9]");
    let (s, r) = Scenario::parse(&text, Path::new("test.toml")).unwrap();
    let plant = Plant::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ankle_fourbar.xml"))
        .unwrap();
    let geometry = AnkleGeometry::from_model(plant.model()).unwrap();
    let err = s
        .check_reachable(&r, &geometry, Path::new("test.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("unreachable") && err.contains("roll"), "{err}");
}

#[test]
fn sizes_and_meaningless_runs_are_refused_before_anything_runs() {
    // A run too short to measure, or one that would hold gigabytes of trace.
    refused_with(
        &STEP.replace("duration_s = 1.0", "duration_s = 1e-9"),
        "duration_s = 0.000000001 is out of range: it must be 0.1 to 600 s",
    );
    refused_with(
        &STEP.replace("duration_s = 1.0", "duration_s = 1e9"),
        "duration_s = 1000000000 is out of range",
    );
    // A reference event after the end of the run.
    refused_with(
        &STEP.replace("time_s = 0.3", "time_s = 5.0"),
        "the reference's event at t = 5 s is not inside the run (duration_s = 1 s)",
    );
    // A thread pool no machine has.
    refused_with(&with_mppi("threads = 100000"), "threads");
    // A sine above half the control rate, refused against the plant's timestep.
    let sine = r#"
name = "s"
duration_s = 1.0
seed = 1
[reference]
kind = "sine"
offset = [0.0, 0.0]
amplitude = [0.05, 0.05]
frequency_hz = [600.0, 1.0]
start_s = 0.2
[[controller]]
kind = "pd"
"#;
    let (scenario, reference) = Scenario::parse(sine, Path::new("s.toml")).unwrap();
    let err = scenario
        .check_rate(&reference, 0.001, Path::new("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("600 Hz is not below half the control rate (500 Hz"),
        "{err}"
    );
    let slow = sine.replace("600.0", "2.0");
    let (scenario, reference) = Scenario::parse(&slow, Path::new("s.toml")).unwrap();
    assert!(
        scenario
            .check_rate(&reference, 0.001, Path::new("s.toml"))
            .is_ok()
    );
    // Limits that exclude the pose the foot starts from: refused, naming the joint.
    let boxed = format!("{slow}[limits]\nlower = [-0.3, 0.05]\nupper = [0.3, 0.3]\n");
    let (scenario, _) = Scenario::parse(&boxed, Path::new("s.toml")).unwrap();
    let err = scenario
        .check_start(nalgebra::Vector2::zeros(), Path::new("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("the limits exclude the start pose: the foot starts at roll = 0.0000 rad"),
        "{err}"
    );
    assert!(
        scenario
            .check_start(nalgebra::Vector2::new(0.0, 0.1), Path::new("s.toml"))
            .is_ok()
    );
}
