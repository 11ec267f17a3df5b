//! Issue 27, a hostile probe of the release binary: inputs that used to run (or write a file)
//! and exit 0 with numbers that are no result. Each is now refused before any work starts,
//! with a message that names the key, the file or the value and what is expected, or stops
//! the run as diverged. One test per class; the binary where a user meets the refusal.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use ankle_mppi::mapping::Mapping;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::{BUNDLED_MODEL_XML, Plant, PlantError};
use ankle_mppi::sim::scenario::Scenario;
use nalgebra::Vector2;

fn ankle_mppi(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ankle-mppi"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Runs the binary, which must fail with `needles` in its stderr and write nothing under
/// `runs/`.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let out = ankle_mppi(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !out.status.success(),
        "{args:?} must fail; stderr: {stderr}"
    );
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?}: {stderr:?} lacks {needle:?}"
        );
    }
    assert!(!dir.join("runs").exists(), "{args:?}: nothing ran");
    stderr
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn geometry() -> AnkleGeometry {
    AnkleGeometry::from_model(Plant::from_xml_str(BUNDLED_MODEL_XML).unwrap().model()).unwrap()
}

/// The bundled model with `from` replaced by `to` (the edit must apply).
fn edited_model(from: &str, to: &str) -> String {
    assert!(BUNDLED_MODEL_XML.contains(from), "{from:?} is in the model");
    BUNDLED_MODEL_XML.replacen(from, to, 1)
}

const HEAD: &str = "name = \"t\"\nduration_s = 1.0\nseed = 1\nmapping = \"exact\"\n";
const STEP: &str =
    "[reference]\nkind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.1, 0.1]\ntime_s = 0.3\n";
const PD: &str = "[[controller]]\nkind = \"pd\"\n";

fn parse(text: &str) -> Result<(Scenario, ankle_mppi::sim::reference::Reference), String> {
    Scenario::parse(text, Path::new("t.toml")).map_err(|e| e.to_string())
}

fn parse_refused(text: &str, needles: &[&str]) -> String {
    let err = parse(text)
        .err()
        .unwrap_or_else(|| panic!("must be refused:\n{text}"));
    for needle in needles {
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    }
    err
}

// Item 3.
#[test]
fn a_model_without_torque_limits_is_refused_naming_the_actuator() {
    let xml = edited_model(
        "<motor name=\"motor_right\" joint=\"motor_right\" gear=\"1\" ctrlrange=\"-45 45\"/>",
        "<motor name=\"motor_right\" joint=\"motor_right\" gear=\"1\"/>",
    );
    let err = Plant::from_xml_str(&xml).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, PlantError::Malformed { .. }), "{text}");
    assert!(
        text.contains("motor_right") && text.contains("ctrlrange"),
        "{text}"
    );
    // A range of zero width, or one that cannot push both ways, is no limit either.
    for range in ["0 0", "0 45", "-45 0"] {
        let xml = edited_model("ctrlrange=\"-45 45\"", &format!("ctrlrange=\"{range}\""));
        let text = Plant::from_xml_str(&xml).unwrap_err().to_string();
        assert!(
            text.contains("motor_left") && text.contains("ctrlrange"),
            "{range}: {text}"
        );
    }
    // The binary: refused before the run, with the file and the actuator named.
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.xml");
    std::fs::write(&model, &xml).unwrap();
    refused(
        dir.path(),
        &["run", "step", "--model", "m.xml"],
        &["m.xml", "motor_right", "ctrlrange"],
    );
}

// Item 6.
#[test]
fn a_reference_outside_the_joint_range_between_samples_is_refused() {
    let geometry = geometry();
    let check = |reference: &str| {
        let (s, r) = parse(&format!("{HEAD}{reference}{PD}")).unwrap();
        s.check_reachable(&r, &geometry, Path::new("t.toml"))
            .map_err(|e| e.to_string())
    };
    // A 100 Hz sine sampled every 10 ms reads its offset every time.
    let sine = "[reference]\nkind = \"sine\"\noffset = [0.0, 0.0]\namplitude = [0.0, 3.0]\n\
                frequency_hz = [1.0, 100.0]\nstart_s = 0.2\n";
    let err = check(sine).unwrap_err();
    assert!(
        err.contains("unreachable") && err.contains("roll") && err.contains("3.000"),
        "{err}"
    );
    // A spline whose knots lie between the samples.
    let spline = "[reference]\nkind = \"spline\"\nknots_s = [0.301, 0.305, 0.309]\n\
                  pitch = [0.0, 0.0, 0.0]\nroll = [0.0, 2.0, 0.0]\n";
    let err = check(spline).unwrap_err();
    assert!(err.contains("unreachable") && err.contains("roll"), "{err}");
    // A spline that overshoots its knots between them: the knots are inside (0.34 rad of the
    // 0.35), the cubic between is not.
    let overshoot = "[reference]\nkind = \"spline\"\nknots_s = [0.3, 0.31, 0.32, 0.33]\n\
                     pitch = [0.0, 0.0, 0.0, 0.0]\nroll = [0.0, 0.34, 0.34, 0.0]\n";
    let err = check(overshoot).unwrap_err();
    assert!(err.contains("roll"), "{err}");
    // A sine that never reaches its peak inside the run is judged by what it reaches.
    let late = sine.replace("start_s = 0.2", "start_s = 0.95");
    let late = late.replace("100.0", "0.1");
    check(&late).unwrap();
    // The committed shapes still pass.
    check(STEP).unwrap();
    check(&sine.replace("3.0", "0.3")).unwrap();
}

// Item 7.
#[test]
fn an_event_before_the_run_or_in_its_last_ticks_is_refused() {
    parse_refused(
        &format!("{HEAD}{}{PD}", STEP.replace("0.3\n", "-5.0\n")),
        &["t.toml", "-5", "before the run starts"],
    );
    // Inside the last tick, and 10 ms before the end: too little run left to measure.
    for at in ["0.9995", "0.99"] {
        parse_refused(
            &format!("{HEAD}{}{PD}", STEP.replace("0.3\n", &format!("{at}\n"))),
            &["t.toml", at, "0.05 s"],
        );
    }
    let sine = "[reference]\nkind = \"sine\"\noffset = [0.0, 0.0]\namplitude = [0.1, 0.1]\n\
                frequency_hz = [1.0, 1.0]\nstart_s = -0.5\n";
    parse_refused(&format!("{HEAD}{sine}{PD}"), &["-0.5", "before"]);
    let spline = "[reference]\nkind = \"spline\"\nknots_s = [-1.0, 0.5]\n\
                  pitch = [0.0, 0.1]\nroll = [0.0, 0.1]\n";
    parse_refused(&format!("{HEAD}{spline}{PD}"), &["-1", "before"]);
    // 50 ms before the end is enough, and an event at 0 is the start.
    parse(&format!("{HEAD}{}{PD}", STEP.replace("0.3\n", "0.95\n"))).unwrap();
    parse(&format!("{HEAD}{}{PD}", STEP.replace("0.3\n", "0.0\n"))).unwrap();
}

// Item 13.
#[test]
fn pushes_are_as_faults_are_at_least_one_tick_and_inside_the_run() {
    use ankle_mppi::plant::profile::PlantTable;
    use ankle_mppi::plant::robot::Robot;
    let robot = |push: &str| {
        let spec = PlantTable::new(push.parse().unwrap())
            .unwrap()
            .spec()
            .clone();
        Robot::new(spec, 1, 0.001, [45.0, 45.0]).unwrap()
    };
    let on = |text: &str| {
        let mut r = robot(text);
        (0..20)
            .filter(|&k| r.disturbance(k) != Vector2::zeros())
            .collect::<Vec<_>>()
    };
    let push = |time: &str, duration: &str| {
        format!(
            "[[disturbance.push]]\ntime_s = {time}\nduration_s = {duration}\ntorque_nm = [2.0, 0.0]\n"
        )
    };
    // A push shorter than half a tick hits its tick, as a fault of 1e-12 s does.
    assert_eq!(on(&push("0.005", "1e-12")), [5]);
    assert_eq!(on(&push("0.005", "0.0004")), [5]);
    assert_eq!(
        on(&push("0.005", "0.003")),
        [5, 6, 7],
        "whole ticks as before"
    );
    // One after the end of the run is refused, naming it, as a fault there is.
    let scenario = |plant: &str| format!("{HEAD}{STEP}{PD}\n[plant]\n{plant}");
    parse_refused(
        &scenario(&push("5.0", "0.1").replace("[[disturbance", "[[plant.disturbance")),
        &["t.toml", "push", "time_s = 5", "inside the run"],
    );
    parse(&scenario(
        &push("0.5", "0.1").replace("[[disturbance", "[[plant.disturbance"),
    ))
    .unwrap();
}

// Item 14.
#[test]
fn mppi_threads_beyond_the_machines_cpus_are_capped_at_them() {
    use ankle_mppi::control::mppi::{Mppi, MppiSettings};
    use ankle_mppi::mapping::exact::ExactMapping;
    let cpus = std::thread::available_parallelism().map_or(1, usize::from);
    let mapping: Arc<dyn Mapping> = Arc::new(ExactMapping::new(geometry()));
    let mppi = |threads| {
        Mppi::new(
            MppiSettings {
                threads,
                ..MppiSettings::default()
            },
            Arc::clone(&mapping),
        )
        .unwrap()
        .threads()
    };
    assert_eq!(mppi(256), cpus.min(256), "capped at the {cpus} CPUs");
    assert_eq!(mppi(0), cpus, "0: every CPU");
    assert_eq!(mppi(1), 1);
}

// Item 15.
#[test]
fn a_joint_far_past_its_range_stops_the_run_and_a_reversed_motor_is_refused() {
    // The foot pushed far past its roll range (the motors free): diverged, naming the joint
    // and the range, long before half a turn.
    let mut plant = Plant::from_xml_str(BUNDLED_MODEL_XML).unwrap();
    plant.reset();
    let mut err = None;
    for _ in 0..5000 {
        plant.set_torque(Vector2::zeros());
        plant.set_external_torque(Vector2::new(0.0, -200.0));
        if let Err(e) = plant.step() {
            err = Some(e);
            break;
        }
    }
    let err = err.expect("the run stops").to_string();
    assert!(
        err.contains("diverged") && err.contains("ankle_roll") && err.contains("range"),
        "{err}"
    );
    // A motor whose gear is not +1 (a reversed one turns feedback into positive feedback).
    for gear in ["-1", "2"] {
        let xml = edited_model(
            "<motor name=\"motor_left\" joint=\"motor_left\" gear=\"1\"",
            &format!("<motor name=\"motor_left\" joint=\"motor_left\" gear=\"{gear}\""),
        );
        let text = Plant::from_xml_str(&xml).unwrap_err().to_string();
        assert!(
            text.contains("motor_left") && text.contains("gear"),
            "{gear}: {text}"
        );
    }
    // The documented maximum push is one a run survives; a larger one is refused.
    let push = |torque: &str| {
        format!(
            "{HEAD}{STEP}{PD}\n[[plant.disturbance.push]]\ntime_s = 0.5\nduration_s = 0.1\n\
             torque_nm = [{torque}]\n"
        )
    };
    parse_refused(&push("0.0, -150.0"), &["torque_nm", "100"]);
    parse(&push("100.0, -100.0")).unwrap();
}

// Item 16.
fn bundled_weights() -> ankle_mppi::mapping::network::NetworkWeights {
    serde_json::from_str(ankle_mppi::mapping::network::BUNDLED_WEIGHTS_JSON).unwrap()
}

fn load_network(
    dir: &Path,
    weights: &ankle_mppi::mapping::network::NetworkWeights,
) -> Result<(), String> {
    let path = dir.join("w.json");
    std::fs::write(&path, serde_json::to_string(weights).unwrap()).unwrap();
    ankle_mppi::sim::experiment::load_mapping(
        ankle_mppi::sim::scenario::MappingKind::Network,
        Some(&path),
        &geometry(),
    )
    .map(|_| ())
    .map_err(|e| format!("{e:#}"))
}

#[test]
fn a_network_whose_estimates_are_no_joint_angles_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    load_network(dir.path(), &bundled_weights()).expect("the committed network loads");
    // An output bias of +5000 (estimates near 1,900 rad).
    let mut biased = bundled_weights();
    biased.layers.last_mut().unwrap().bias[1] += 5000.0;
    let err = load_network(dir.path(), &biased).unwrap_err();
    assert!(err.contains("joint range") && err.contains("roll"), "{err}");
    // A constant network: every weight zero.
    let mut constant = bundled_weights();
    for layer in &mut constant.layers {
        layer.weight.iter_mut().flatten().for_each(|w| *w = 0.0);
        layer.bias.iter_mut().for_each(|b| *b = 0.0);
    }
    let err = load_network(dir.path(), &constant).unwrap_err();
    assert!(err.contains("constant"), "{err}");
    // Finite in f64, beyond f32 in the rollouts' kernel: the first layer scaled up, the
    // second down (a ReLU network is positively homogeneous: the f64 estimates barely move).
    let mut wide = bundled_weights();
    for w in wide.layers[0].weight.iter_mut().flatten() {
        *w *= 1e39;
    }
    for b in &mut wide.layers[0].bias {
        *b *= 1e39;
    }
    for w in wide.layers[1].weight.iter_mut().flatten() {
        *w *= 1e-39;
    }
    let err = load_network(dir.path(), &wide).unwrap_err();
    assert!(err.contains("f32"), "{err}");
}

// Item 17.
#[test]
fn a_dataset_grid_with_too_few_pairs_is_refused_and_train_names_an_empty_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.csv");
    let err = refused(
        dir.path(),
        &["dataset", "--grid", "2", "--out", "d.csv"],
        &["--grid 2", "0 reachable"],
    );
    assert!(!out.exists(), "no file written: {err}");
    std::fs::write(&out, "").unwrap();
    refused(
        dir.path(),
        &["train", "--data", "d.csv", "--out", "w.json"],
        &["d.csv", "empty"],
    );
    assert!(!dir.path().join("w.json").exists());
}

// Item 19: models MuJoCo warns about.
#[test]
fn a_model_mujoco_warns_about_is_refused() {
    let xml = edited_model(
        "size=\"0.11 0.05 0.015\" mass=\"0.8\"",
        "size=\"0.11 0.05 0.015\" mass=\"nan\"",
    );
    let text = Plant::from_xml_str(&xml).unwrap_err().to_string();
    assert!(text.contains("NaN") && text.contains("warn"), "{text}");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.xml"), &xml).unwrap();
    refused(
        dir.path(),
        &["run", "step", "--model", "m.xml"],
        &["m.xml", "NaN"],
    );
    // The bundled model loads without a word.
    Plant::from_xml_str(BUNDLED_MODEL_XML).unwrap();
}

// Item 19: render's inputs.
/// A 0.2 s scenario of two PD controllers and a trace of it from `row(t)`.
fn render_inputs(dir: &Path, rows: impl Fn(usize) -> Option<String>) -> PathBuf {
    std::fs::write(
        dir.join("tiny.toml"),
        "name = \"tiny\"\nduration_s = 0.2\nseed = 1\nmapping = \"exact\"\n[reference]\n\
         kind = \"step\"\nstart = [0.0, 0.0]\ntarget = [0.1, 0.1]\ntime_s = 0.1\n\
         [[controller]]\nkind = \"pd\"\nname = \"a\"\n[[controller]]\nkind = \"pd\"\nname = \"b\"\n",
    )
    .unwrap();
    let mut csv = String::from(
        "t_s,a_pitch_true_rad,a_roll_true_rad,a_psi_left_rad,a_psi_right_rad,\
         b_pitch_true_rad,b_roll_true_rad,b_psi_left_rad,b_psi_right_rad\n",
    );
    for k in 0..1000 {
        match rows(k) {
            Some(row) => {
                csv.push_str(&row);
                csv.push('\n');
            }
            None => break,
        }
    }
    let trace = dir.join("trace.csv");
    std::fs::write(&trace, csv).unwrap();
    trace
}

#[test]
fn render_refuses_a_trace_that_is_no_run_of_the_scenario_and_a_controller_twice() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = |controllers: &str| {
        let mut a = vec![
            "render".to_string(),
            "tiny.toml".into(),
            "--trace".into(),
            "trace.csv".into(),
            "--out".into(),
            "clip.gif".into(),
            "--from".into(),
            "0.1".into(),
            "--to".into(),
            "0.15".into(),
        ];
        if !controllers.is_empty() {
            a.extend(["--controllers".to_string(), controllers.to_string()]);
        }
        a
    };
    let run = |controllers: &str, needles: &[&str]| {
        let a = args(controllers);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let out = ankle_mppi(d, &a);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!out.status.success(), "{a:?}: {stderr}");
        for n in needles {
            assert!(stderr.contains(n), "{a:?}: {stderr:?} lacks {n:?}");
        }
        assert!(!d.join("clip.gif").exists());
    };
    let rest = |t: f64| format!("{t:.3},0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0");
    // Angles of 1e308 rad.
    render_inputs(d, |k| {
        (k < 200).then(|| {
            let t = k as f64 * 1e-3;
            if k == 120 {
                format!("{t:.3},1e308,0.0,0.0,0.0,0.0,0.0,0.0,0.0")
            } else {
                rest(t)
            }
        })
    });
    run("", &["trace.csv", "a_pitch_true_rad", "1e308"]);
    // Times of another run: 10 s of trace for a 0.2 s scenario, and one that starts late.
    render_inputs(d, |k| (k < 1000).then(|| rest(k as f64 * 1e-2)));
    run("", &["trace.csv", "0.2 s"]);
    render_inputs(d, |k| (k < 200).then(|| rest(0.5 + k as f64 * 1e-3)));
    run("", &["trace.csv", "0.5"]);
    // A controller named twice.
    render_inputs(d, |k| (k < 200).then(|| rest(k as f64 * 1e-3)));
    run("a,a", &["'a'", "twice"]);
}

// Item 2.
#[test]
fn mppi_settings_whose_products_overflow_are_refused_before_the_run() {
    let mppi = |line: &str| format!("{HEAD}{STEP}[[controller]]\nkind = \"mppi\"\n{line}\n");
    for (line, key) in [
        ("dt = 1e300", "dt"),
        ("exploration_variance = 1e300", "exploration_variance"),
        ("exploration_variance = 1e-320", "exploration_variance"),
        ("control_weight = [1e308, 1e308]", "control_weight"),
        ("tracking_weight = 1e308", "tracking_weight"),
        ("limit_penalty = 1e308", "limit_penalty"),
        ("temperature = 1e-300", "temperature"),
        // Each in its range, the rollouts' reach beyond what the f32 kernel resolves.
        (
            "exploration_variance = 1e6\nhorizon = 100000\nrollouts = 2",
            "horizon",
        ),
    ] {
        parse_refused(&mppi(line), &["t.toml", key]);
    }
    // The binary, by --set, before anything runs.
    let dir = tempfile::tempdir().unwrap();
    refused(
        dir.path(),
        &["run", "step", "--set", "mppi.dt=1e300"],
        &["dt", "1e300"],
    );
    // The documented defaults and the committed scenarios still pass.
    parse(&mppi("")).unwrap();
    for entry in walk(&root().join("scenarios")) {
        if !entry.to_string_lossy().contains("sweeps") {
            Scenario::load(&entry).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
    out
}
