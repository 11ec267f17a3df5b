//! Fuzz-style tests of the inputs: thousands of files mutated from the committed ones, from a
//! fixed seed (random keys, values, deleted lines, truncations). Each must be refused with an
//! error or accepted; an accepted scenario then runs every controller for a few ticks without
//! a panic and without a non-finite torque reaching the plant. Mutated models (limits, gears,
//! masses, ranges, missing elements, the timestep) are refused at load or run correctly, and
//! sweep commands with extreme axis values end in bounded time, refused or with their
//! figures. Each test prints its counts (`cargo test --test fuzz -- --nocapture`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::sim::episode::Pacing;
use ankle_mppi::sim::experiment;
use ankle_mppi::sim::scenario::Scenario;
use ankle_mppi::study::sweep::{Sweep, SweepOverrides};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const VALUES: [&str; 16] = [
    "0",
    "-1",
    "1",
    "1e308",
    "-1e-9",
    "nan",
    "inf",
    "-inf",
    "1e9",
    "3.5",
    "100000",
    "\"x\"",
    "[]",
    "[1.0]",
    "[0.5, 0.5]",
    "true",
];
const KEYS: [&str; 14] = [
    "duration_s",
    "seed",
    "temperature",
    "rollouts",
    "horizon",
    "kp",
    "kd",
    "time_s",
    "delay_ticks",
    "encoder_bits",
    "payload_kg",
    "frequency_hz",
    "zzz",
    "preset",
];

/// One random edit of `text`.
fn mutate(text: &str, rng: &mut StdRng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    match rng.random_range(0..5) {
        // Truncate at a character boundary.
        0 => {
            let mut at = rng.random_range(0..=text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            text[..at].to_string()
        }
        // A number or value replaced.
        1 | 2 => {
            let candidates: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains(" = ") && !lines[i].trim_start().starts_with('#'))
                .collect();
            if candidates.is_empty() {
                return text.to_string();
            }
            let i = candidates[rng.random_range(0..candidates.len())];
            let key = lines[i].split(" = ").next().unwrap_or("k");
            let value = VALUES[rng.random_range(0..VALUES.len())];
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            out[i] = format!("{key} = {value}");
            out.join("\n")
        }
        // A key inserted after a random line.
        3 => {
            let at = rng.random_range(0..=lines.len());
            let key = KEYS[rng.random_range(0..KEYS.len())];
            let value = VALUES[rng.random_range(0..VALUES.len())];
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            out.insert(at, format!("{key} = {value}"));
            out.join("\n")
        }
        // A line deleted.
        _ => {
            if lines.is_empty() {
                return String::new();
            }
            let at = rng.random_range(0..lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.remove(at);
            out.join("\n")
        }
    }
}

/// Scenario cases.
const CASES: usize = 3000;

#[test]
fn mutated_scenarios_are_refused_or_run_without_panic_or_nan() {
    let mut rng = StdRng::seed_from_u64(20261216);
    let mut plant =
        Plant::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(ankle_mppi::plant::DEFAULT_MODEL))
            .unwrap();
    let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join(experiment::DEFAULT_WEIGHTS);
    let (mut refused, mut ran, mut failed_cleanly) = (0, 0, 0);
    for case in 0..CASES {
        let (name, base) = ankle_mppi::sim::bundled::SCENARIOS
            [rng.random_range(0..ankle_mppi::sim::bundled::SCENARIOS.len())];
        let mut text = base.to_string();
        let edits = if rng.random_bool(0.7) {
            1
        } else {
            rng.random_range(2..=3)
        };
        for _ in 0..edits {
            text = mutate(&text, &mut rng);
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let Ok((mut sc, reference)) = Scenario::parse(&text, Path::new("fuzz.toml")) else {
                return None;
            };
            // A few ticks are enough to reach every controller and every plant effect.
            sc.duration_s = 0.02;
            sc.weights.get_or_insert(weights.clone());
            Some(experiment::run_scenario(
                &mut plant,
                sc,
                reference,
                Path::new("fuzz.toml"),
                Pacing::AsFastAsPossible,
            ))
        }));
        match outcome {
            Err(_) => panic!("case {case} (from {name}) panicked on:\n{text}"),
            Ok(None) => refused += 1,
            Ok(Some(Err(_))) => failed_cleanly += 1,
            Ok(Some(Ok(run))) => {
                ran += 1;
                for t in &run.traces {
                    assert!(
                        t.torque.iter().flatten().all(|v| v.is_finite()),
                        "case {case}: a non-finite torque reached the plant ({}):\n{text}",
                        t.controller
                    );
                }
            }
        }
    }
    println!(
        "{CASES} mutated scenarios: {refused} refused, {ran} ran, {failed_cleanly} stopped with an error"
    );
    assert!(
        refused > 300 && ran > 200,
        "the mutations exercise both paths"
    );
}

#[test]
fn mutated_sweep_files_and_weights_are_refused_or_accepted_without_panic() {
    let mut rng = StdRng::seed_from_u64(7);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut refused = 0;
    for case in 0..1000 {
        let (name, base) = ankle_mppi::sim::bundled::SWEEPS
            [rng.random_range(0..ankle_mppi::sim::bundled::SWEEPS.len())];
        let text = mutate(base, &mut rng);
        let result = catch_unwind(|| {
            Sweep::parse(&text, "fuzz.toml", &SweepOverrides::default(), &dir).is_err()
        });
        match result {
            Err(_) => panic!("sweep case {case} (from {name}) panicked on:\n{text}"),
            Ok(true) => refused += 1,
            Ok(false) => {}
        }
    }
    println!(
        "1000 mutated sweep files: {refused} refused, {} accepted",
        1000 - refused
    );
    assert!(refused > 100, "{refused}");
    // Weights: numbers replaced, truncations.
    let weights = ankle_mppi::mapping::network::BUNDLED_WEIGHTS_JSON;
    let numbers: Vec<(usize, usize)> = {
        let bytes = weights.as_bytes();
        let mut spans = Vec::new();
        let mut i = 0;
        while i < bytes.len() {
            if bytes[i].is_ascii_digit() || bytes[i] == b'-' {
                let start = i;
                while i < bytes.len()
                    && (bytes[i].is_ascii_alphanumeric() || b"-+.".contains(&bytes[i]))
                {
                    i += 1;
                }
                spans.push((start, i));
            } else {
                i += 1;
            }
        }
        spans
    };
    let mut refused = 0;
    for case in 0..1000 {
        let text = if rng.random_bool(0.2) {
            weights[..rng.random_range(0..weights.len())].to_string()
        } else {
            let (a, b) = numbers[rng.random_range(0..numbers.len())];
            let value =
                ["1e308", "-1e308", "0", "1e200", "nan", "\"x\"", "1e-320"][rng.random_range(0..7)];
            format!("{}{value}{}", &weights[..a], &weights[b..])
        };
        match catch_unwind(|| {
            MappingNetwork::from_json_str(&text).map(|n| {
                let q = n.forward(nalgebra::Vector2::new(0.1, -0.1));
                assert!(
                    q.iter().all(|v| v.is_finite()),
                    "an accepted network gives {q:?}"
                );
            })
        }) {
            Err(_) => panic!("weights case {case} panicked"),
            Ok(Err(_)) => refused += 1,
            Ok(Ok(())) => {}
        }
    }
    println!(
        "1000 mutated weight files: {refused} refused, {} accepted with finite estimates",
        1000 - refused
    );
    assert!(refused > 100, "{refused}");
}

/// A short limit step (0.3 s after a 0.2 s hold) with MPPI and two PDs beside it: a grid point
/// costs tens of milliseconds, so that the sweep cases fit in seconds.
const SHORT_SWEEP_SCENARIO: &str = r#"
name = "short"
duration_s = 0.5
seed = 1
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.2, 0.2]
time_s = 0.2
[limits]
lower = [-0.3, -0.3]
upper = [0.15, 0.15]
[[controller]]
kind = "mppi"
rollouts = 50
[[controller]]
kind = "pd"
[[controller]]
kind = "pd_clip"
"#;

/// Sweep axes by path (MPPI's, the PD's, the plant's), each with an ordinary value.
const SWEEP_AXES: [(&str, &str); 16] = [
    ("mppi.temperature", "1"),
    ("mppi.lambda", "0.5"),
    ("mppi.rollouts", "20"),
    ("mppi.horizon", "5"),
    ("mppi.exploration_variance", "0.1"),
    ("mppi.control_weight", "0.06"),
    ("mppi.tracking_weight", "100"),
    ("mppi.limit_penalty", "1000"),
    ("mppi.kp", "2000"),
    ("mppi.kd", "10"),
    ("mppi.noise_correlation", "0.5"),
    ("mppi.ess_target", "0.5"),
    ("pd.kp", "[1000, 1000]"),
    ("plant.actuator.delay_ticks", "1"),
    ("plant.sensor.encoder_bits", "14"),
    ("plant.disturbance.random_torque_nm", "0.2"),
];

/// Axis values: ordinary ones beside the extremes (an axis of two values draws its figures).
const SWEEP_VALUES: [&str; 25] = [
    "1e6",
    "1e9",
    "1e12",
    "1e-4",
    "1e-9",
    "1e300",
    "-1e300",
    "1e-300",
    "5e-324",
    "1e308",
    "1.7976931348623157e308",
    "0",
    "-1",
    "nan",
    "inf",
    "-inf",
    "1e15",
    "0.5",
    "1",
    "2",
    "20",
    "\"x\"",
    "[1e300, 1e300]",
    "[0.0, 1e300]",
    "true",
];

/// Sweep cases: each is a command of the binary.
const SWEEP_CASES: usize = 80;

/// The longest a sweep case may take, s: its grid is at most 9 points of a 0.5 s run (under
/// 2 s of simulation on one thread) and its figures; the plotting once spun for good here
/// (`control_weight=0.06,1e300`). Generous for a shared CI machine.
const SWEEP_CASE_LIMIT_S: u64 = 60;

/// Runs `args` in `dir`, killed after [`SWEEP_CASE_LIMIT_S`]; (exit status, stderr, seconds).
fn bounded_command(dir: &Path, args: &[String]) -> (std::process::ExitStatus, String, f64) {
    use std::io::Read;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ankle-mppi"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    // Read stderr on a thread, so that a full pipe cannot stall the child.
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed().as_secs() > SWEEP_CASE_LIMIT_S {
            child.kill().unwrap();
            panic!("still running after {SWEEP_CASE_LIMIT_S} s: ankle-mppi {args:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let seconds = start.elapsed().as_secs_f64();
    (status, reader.join().unwrap(), seconds)
}

/// How far a sweep's runs may exceed the estimate it prints before them: the estimate is of a
/// quiet machine (docs/speed.md), and a shared 2-CPU runner measured the MPC's tick 7 times
/// slower; what this catches is an estimate off by orders of magnitude (the MPC's QP counted
/// as 4 us a tick was 100 times too low).
pub const ESTIMATE_SLACK: f64 = 10.0;
/// What a sweep may take beyond its runs, s: starting, writing the CSVs and every figure
/// (their tick loops are bounded: a 300-decade axis once spun for good).
pub const PLOTTING_BOUND_S: f64 = 5.0;

/// Checks a finished sweep's stderr (`N runs to do, estimated X s ...`, then `N runs in Y s
/// ...`) against its wall time: the runs within [`ESTIMATE_SLACK`] times the estimate (plus a
/// second for loading the model on each thread), the rest within [`PLOTTING_BOUND_S`].
fn check_estimate(stderr: &str, wall_s: f64, what: &str) {
    let number_after = |marker: &str| -> f64 {
        let line = stderr
            .lines()
            .find(|l| l.contains(marker))
            .unwrap_or_else(|| panic!("{what}: no '{marker}' in:\n{stderr}"));
        let rest = &line[line.find(marker).unwrap() + marker.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let estimate = number_after("runs to do, estimated ");
    let runs = number_after(" runs in ");
    assert!(
        runs <= ESTIMATE_SLACK * estimate + 1.0,
        "{what}: the runs took {runs} s, estimated {estimate} s"
    );
    assert!(
        wall_s - runs <= PLOTTING_BOUND_S,
        "{what}: {wall_s:.1} s in all, {runs} s of runs: the figures took over \
         {PLOTTING_BOUND_S} s"
    );
}

/// Sweeps with extreme axis values, figures included (issue 27: `control_weight=0.06,1e300`
/// wrote its CSVs, then spun for good in the plotting): every command ends within
/// [`SWEEP_CASE_LIMIT_S`], either refused before any run with a message (no panic, no
/// result file), or with its rows and every figure it names written as a PNG, its runs
/// within their printed estimate and the figures within a bound ([`check_estimate`]).
#[test]
fn sweeps_with_extreme_axis_values_end_refused_or_with_their_figures() {
    let mut rng = StdRng::seed_from_u64(27);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("short.toml"), SHORT_SWEEP_SCENARIO).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (mut refused, mut ran, mut slowest) = (0, 0, 0.0f64);
    for case in 0..SWEEP_CASES {
        let out = dir.path().join(format!("out{case}"));
        let mut args: Vec<String> = [
            "sweep",
            "--scenarios",
            ".",
            "--scenario",
            "short",
            "--jobs",
            "1",
            "--model",
        ]
        .map(String::from)
        .into();
        args.push(root.join("assets/ankle_fourbar.xml").display().to_string());
        args.push("--weights".into());
        args.push(root.join("assets/mapping_nn.json").display().to_string());
        args.push("--out".into());
        args.push(out.display().to_string());
        if rng.random_bool(0.3) {
            args.push("--shorten".into());
        }
        // One axis, or two (a heatmap), each of an ordinary value and one or two others.
        for _ in 0..rng.random_range(1..=2) {
            let (axis, ordinary) = SWEEP_AXES[rng.random_range(0..SWEEP_AXES.len())];
            let mut values = vec![ordinary];
            values.extend(
                (0..rng.random_range(1..=2))
                    .map(|_| SWEEP_VALUES[rng.random_range(0..SWEEP_VALUES.len())]),
            );
            args.push("--set".into());
            args.push(format!("{axis}={}", values.join(",")));
        }
        let (status, stderr, seconds) = bounded_command(dir.path(), &args);
        slowest = slowest.max(seconds);
        assert!(
            !stderr.contains("panicked"),
            "case {case} panicked: {args:?}\n{stderr}"
        );
        if !status.success() {
            refused += 1;
            assert!(
                stderr.contains("error: ") && stderr.trim().len() > "error: ".len() + 10,
                "case {case}: refused without a message: {args:?}\n{stderr}"
            );
            assert!(
                !out.join("sweep.csv").exists(),
                "case {case}: refused after it ran: {args:?}\n{stderr}"
            );
            continue;
        }
        ran += 1;
        let (_, rows) = ankle_mppi::study::sweep::read_csv(&out.join("sweep.csv"))
            .unwrap_or_else(|e| panic!("case {case}: {e}: {args:?}"));
        assert!(!rows.is_empty(), "case {case}: no rows: {args:?}");
        let figures: Vec<&str> = stderr
            .lines()
            .filter_map(|l| l.strip_prefix("wrote "))
            .filter(|f| f.ends_with(".png"))
            .collect();
        assert!(
            !figures.is_empty(),
            "case {case}: no figure: {args:?}\n{stderr}"
        );
        check_estimate(&stderr, seconds, &format!("case {case}: {args:?}"));
        for f in figures {
            let bytes = std::fs::read(f).unwrap_or_else(|e| panic!("case {case}: {f}: {e}"));
            assert!(
                bytes.len() > 1000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                "case {case}: {f} is no PNG: {args:?}"
            );
        }
    }
    println!(
        "{SWEEP_CASES} sweeps with extreme axis values: {refused} refused with a message, {ran} \
         ran with their figures; the slowest took {slowest:.1} s"
    );
    assert!(refused > 5 && ran > 5, "the cases exercise both paths");
}

/// The committed model.
const MODEL_XML: &str = include_str!("../assets/ankle_fourbar.xml");

/// Sets attribute `attr` of the first element that has `anchor` (e.g. `name="motor_left"`)
/// to `value`, or removes it where `value` is `None`; the text unchanged if there is none.
fn set_attribute(xml: &str, anchor: &str, attr: &str, value: Option<&str>) -> String {
    let Some(at) = xml.find(anchor) else {
        return xml.to_string();
    };
    let start = xml[..at].rfind('<').unwrap_or(0);
    let end = at + xml[at..].find('>').unwrap_or(0);
    let element = &xml[start..end];
    let key = format!(" {attr}=\"");
    let new = match (element.find(&key), value) {
        (Some(i), v) => {
            let close = i + key.len() + element[i + key.len()..].find('"').unwrap_or(0) + 1;
            let replacement = v.map_or(String::new(), |v| format!(" {attr}=\"{v}\""));
            format!("{}{replacement}{}", &element[..i], &element[close..])
        }
        (None, Some(v)) => format!("{element} {attr}=\"{v}\""),
        (None, None) => element.to_string(),
    };
    format!("{}{new}{}", &xml[..start], &xml[end..])
}

/// One random hostile edit of the model: a motor's limits or gear, a mass, a joint's range, an
/// element removed, the timestep, a damping, a truncation.
fn mutate_model(xml: &str, rng: &mut StdRng) -> String {
    let pick = |rng: &mut StdRng, of: &[&'static str]| of[rng.random_range(0..of.len())];
    let motor = pick(
        rng,
        &["name=\"motor_left\" joint", "name=\"motor_right\" joint"],
    );
    let ankle = pick(rng, &["name=\"ankle_pitch\"", "name=\"ankle_roll\""]);
    match rng.random_range(0..9) {
        0 => {
            let v = pick(
                rng,
                &[
                    "0 0",
                    "45 -45",
                    "-45 nan",
                    "-1e308 1e308",
                    "0 45",
                    "-45 0",
                    "-inf 45",
                ],
            );
            let v = if rng.random_bool(0.3) { None } else { Some(v) };
            set_attribute(xml, motor, "ctrlrange", v)
        }
        1 => {
            let v = pick(rng, &["-1", "0", "2", "nan", "1e9", "-45"]);
            set_attribute(xml, motor, "gear", Some(v))
        }
        2 => {
            // Any mass in the file.
            let masses: Vec<usize> = xml.match_indices(" mass=\"").map(|(i, _)| i).collect();
            if masses.is_empty() {
                return xml.to_string();
            }
            let at = masses[rng.random_range(0..masses.len())];
            let close = at + 7 + xml[at + 7..].find('"').unwrap();
            let v = pick(rng, &["nan", "-1", "0", "inf", "1e308", "1e-12", "-0.5"]);
            format!("{} mass=\"{v}{}", &xml[..at], &xml[close..])
        }
        3 => {
            let v = pick(
                rng,
                &[
                    "0.52 -0.87",
                    "0.35 -0.35",
                    "0 0",
                    "nan 1",
                    "-10 10",
                    "-3.2 3.2",
                    "1 2",
                ],
            );
            set_attribute(xml, ankle, "range", Some(v))
        }
        4 => {
            // A line removed: a named joint, a motor, a loop closure, a sensor.
            let targets = [
                "<joint name=\"motor_left\"",
                "<joint name=\"ankle_pitch\"",
                "<joint name=\"ankle_roll\"",
                "<motor name=\"motor_right\"",
                "<connect name=\"loop_left\"",
                "<jointpos name=\"motor_left_pos\"",
            ];
            let t = pick(rng, &targets);
            xml.lines()
                .filter(|l| !l.contains(t))
                .collect::<Vec<_>>()
                .join("\n")
        }
        5 => {
            let v = pick(
                rng,
                &["0.1", "0", "-0.001", "nan", "0.002", "0.0005", "0.0015"],
            );
            set_attribute(xml, "<option timestep", "timestep", Some(v))
        }
        6 => {
            let v = pick(rng, &["nan", "-1", "1e308", "0"]);
            set_attribute(xml, ankle, "damping", Some(v))
        }
        7 => {
            // A joint renamed (the program finds the ankle by name).
            let name = pick(rng, &["ankle_pitch", "motor_left"]);
            xml.replacen(&format!("name=\"{name}\""), "name=\"renamed\"", 1)
        }
        _ => {
            let mut at = rng.random_range(0..=xml.len());
            while !xml.is_char_boundary(at) {
                at -= 1;
            }
            xml[..at].to_string()
        }
    }
}

/// Model cases.
const MODEL_CASES: usize = 300;

/// Mutated models (issue 27: a model without `ctrlrange` ran with zero torque, `gear="-1"`
/// ran, `mass="nan"` passed with MuJoCo's warning, an inverted range was blamed on the
/// reference): each is refused at load with a message naming what is wrong, or it runs every
/// controller of the limit step for 20 ticks with finite torques within the model's limits.
#[test]
fn mutated_models_are_refused_at_load_or_run_correctly() {
    let mut rng = StdRng::seed_from_u64(2027);
    let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join(experiment::DEFAULT_WEIGHTS);
    let base = ankle_mppi::sim::bundled::scenario("step_limit_below")
        .expect("bundled")
        .0;
    let (mut refused, mut refused_by_run, mut ran) = (0, 0, 0);
    for case in 0..MODEL_CASES {
        let mut xml = MODEL_XML.to_string();
        for _ in 0..if rng.random_bool(0.8) { 1 } else { 2 } {
            xml = mutate_model(&xml, &mut rng);
        }
        if xml == MODEL_XML {
            continue;
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let mut plant = match Plant::from_xml_str(&xml) {
                Ok(p) => p,
                Err(e) => return Err(e.to_string()),
            };
            let (mut sc, reference) = Scenario::parse(base, Path::new("fuzz.toml")).unwrap();
            sc.duration_s = 0.02;
            sc.weights.get_or_insert(weights.clone());
            let limits = plant.torque_limit();
            let run = experiment::run_scenario(
                &mut plant,
                sc,
                reference,
                Path::new("fuzz.toml"),
                Pacing::AsFastAsPossible,
            );
            Ok((run.map_err(|e| format!("{e:#}")), limits))
        }));
        match outcome {
            Err(_) => panic!("model case {case} panicked on:\n{xml}"),
            Ok(Err(message)) => {
                refused += 1;
                assert!(
                    message.len() > 20,
                    "model case {case}: refused without a clear message ({message:?})"
                );
            }
            // Refused by the run's own checks before its first tick (the weights against the
            // model's joint range, the scenario's limits): as refused at load.
            Ok(Ok((Err(e), _))) if !e.contains("at tick") => {
                refused_by_run += 1;
                assert!(
                    e.len() > 20,
                    "model case {case}: refused without a clear message"
                );
            }
            Ok(Ok((Err(e), _))) => {
                panic!("model case {case}: loaded, then stopped in the run: {e}\n{xml}")
            }
            Ok(Ok((Ok(run), limits))) => {
                ran += 1;
                for t in &run.traces {
                    for tau in &t.torque {
                        for (m, v) in tau.iter().enumerate() {
                            assert!(
                                v.is_finite() && *v >= limits[m][0] && *v <= limits[m][1],
                                "model case {case}: torque {v} of {} outside {:?}",
                                t.controller,
                                limits[m]
                            );
                        }
                    }
                }
            }
        }
    }
    println!(
        "{MODEL_CASES} mutated models: {refused} refused at load with a message, \
         {refused_by_run} refused by the run's checks before its first tick, {ran} ran every \
         controller correctly"
    );
    assert!(
        refused > 100 && ran > 20,
        "the mutations exercise both paths"
    );
}
