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
"#;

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
    refused_with(&format!("{STEP}\n[mppi]\nrollout = 100\n"), "rollout");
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
    refused_with(&format!("{STEP}\n[mppi]\nrollouts = 0\n"), "rollouts");
    refused_with(
        &format!("{STEP}\n[mppi]\ntemperature = nan\n"),
        "temperature",
    );
    refused_with(&format!("{STEP}\n[mppi]\nhorizon = 0\n"), "horizon");
    refused_with(
        &STEP.replace("duration_s = 1.0", "duration_s = -1.0"),
        "duration_s",
    );
    refused_with(
        &STEP.replace("target = [0.2, 0.2]", "target = [nan, 0.2]"),
        "target",
    );
    refused_with(&format!("{STEP}\n[pd]\nkp = [-1.0, 1.0]\n"), "kp");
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
