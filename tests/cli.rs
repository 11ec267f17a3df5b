//! The binary as a newcomer runs it: from a folder that holds nothing but a scenario file
//! (as after `cargo install --path .`), by a committed scenario's name, and the errors that
//! name what is wrong.

use std::path::Path;
use std::process::Command;

fn ankle_mppi(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ankle-mppi"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

const MINE: &str = r#"
name = "mine"
duration_s = 0.6
seed = 3
mapping = "network"

[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.1, 0.05]
time_s = 0.2

[[controller]]
kind = "mppi"

[[controller]]
kind = "pd"
"#;

#[test]
fn a_scenario_runs_from_a_folder_that_holds_only_that_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mine.toml"), MINE).unwrap();
    let out = ankle_mppi(dir.path(), &["run", "mine.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // The bundled model and weights, and runs/ (never results/) by default.
    let trace = dir.path().join("runs/mine/trace.csv");
    let text = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(text.lines().count(), 601, "a header and 600 ticks");
    assert!(!dir.path().join("results").exists());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("mppi") && stdout.contains("pd"), "{stdout}");
}

#[test]
fn a_committed_scenario_runs_by_name_and_an_unknown_name_lists_the_bundled_ones() {
    let dir = tempfile::tempdir().unwrap();
    let out = ankle_mppi(dir.path(), &["run", "step_independent", "--out", "here"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("here/step_independent/trace.csv").is_file());
    let out = ankle_mppi(dir.path(), &["run", "stpe"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("stpe")
            && stderr.contains("bundled: sine")
            && stderr.contains("step_limit_below"),
        "{stderr}"
    );
    // `inspect` reads the bundled model from anywhere.
    let out = ankle_mppi(dir.path(), &["inspect", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn new_scenario_prints_a_template_that_runs_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let out = ankle_mppi(dir.path(), &["new-scenario", "--kind", "spline"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("kind = \"spline\""), "{text}");
    let (scenario, _) =
        ankle_mppi::sim::scenario::Scenario::parse(&text, Path::new("t.toml")).unwrap();
    assert!(scenario.controllers.len() >= 2);
    let out = ankle_mppi(dir.path(), &["new-scenario", "--kind", "ramp"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("one of: step, spline, sine"));
}

#[test]
fn real_time_requests_no_machine_can_grant_are_refused_before_the_run_and_a_fault_scenario_runs_by_name()
 {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (
            vec!["run", "step", "--realtime", "--pin-cpu", "4096"],
            "--pin-cpu 4096: this machine has CPUs 0 to",
        ),
        (
            vec!["run", "step", "--realtime", "--fifo", "120"],
            "1 (lowest) to 99",
        ),
        (vec!["run", "step", "--fifo", "80"], "--realtime"),
        (
            vec![
                "run",
                "step",
                "--realtime",
                "--pin-cpu",
                "0",
                "--set",
                "mppi.threads=2",
            ],
            "worker threads (threads = 2) that would inherit them",
        ),
    ] {
        let out = ankle_mppi(dir.path(), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!dir.path().join("runs").exists(), "{args:?}: nothing ran");
    }
    // The fault scenarios are bundled too, by name, and print what the fault did.
    let out = ankle_mppi(dir.path(), &["run", "mapping_fail"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("faults: mapping_fail, 1.500-1.501 s") && stdout.contains("recovery"),
        "{stdout}"
    );
}

#[test]
fn a_sweep_takes_its_axes_by_path_and_controller_names_the_swept_one_where_no_axis_does() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mine.toml"), MINE).unwrap();
    // MPPI's settings by path, names for the categorical one: PD once, then 2 x 2 MPPI points.
    let out = ankle_mppi(
        dir.path(),
        &[
            "sweep",
            "--scenario",
            "mine.toml",
            "--set",
            "mppi.rollouts=10,20",
            "--set",
            "mppi.sampling=antithetic,independent",
            "--seeds",
            "1",
            "--out",
            "sw",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("sw/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 1 + 2 * 2, "{csv}");
    // The kind-specific axis flags are gone (`--set mppi.temperature=...` replaces them).
    let out = ankle_mppi(
        dir.path(),
        &["sweep", "--scenario", "mine.toml", "--temperature", "1"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unexpected argument '--temperature'"));
    // Without a controller axis the swept controller is "mppi" unless --controller names
    // another: a PD-only scenario needs it.
    let pd_only = MINE.replace("[[controller]]\nkind = \"mppi\"\n\n", "");
    std::fs::write(dir.path().join("pd_only.toml"), pd_only).unwrap();
    let sweep = |extra: &[&str]| {
        let mut args = vec!["sweep", "--scenario", "pd_only.toml", "--out", "pd"];
        args.extend_from_slice(extra);
        ankle_mppi(dir.path(), &args)
    };
    let out = sweep(&[]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("has no controller named 'mppi'"),
        "{stderr}"
    );
    let out = sweep(&[
        "--controller",
        "pd",
        "--set",
        "plant.sensor.delay_ticks=0,1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("pd/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2, "{csv}");
}

/// A sweep whose values span 300 decades draws its log axes and ends (with R = 1e300 it spun
/// at 100% CPU in the tick loop of the plot, deaf to SIGINT and SIGTERM). R is now at most 1e6
/// (its cost overflowed: issue 27 item 2); the actuator PD's kp, a finite gain however absurd
/// (the torque saturates), spans the decades instead. Killed after 120 s. Issue 27: no
/// command runs longer than its own estimate (printed before the runs), plus a bounded time
/// for the figures: the runs within 10 times the estimate (a quiet machine's, on a shared
/// one) and a second, the rest within 5 s (as `tests/fuzz.rs` checks each sweep case).
#[test]
fn a_sweep_over_300_decades_draws_its_figures_and_ends() {
    let out = std::env::temp_dir().join(format!("ankle-mppi-decades-{}", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_ankle-mppi"))
        .args([
            "sweep",
            "--scenario",
            "step_limit_below",
            "--set",
            "mppi.kp=2000,1e300",
            "--shorten",
            "--jobs",
            "1",
            "--out",
        ])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).unwrap();
        s
    });
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed().as_secs() > 120 {
            child.kill().unwrap();
            panic!("the sweep still ran after 120 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let wall_s = start.elapsed().as_secs_f64();
    let stderr = reader.join().unwrap();
    assert!(status.success(), "{status}: {stderr}");
    assert!(out.join("max_violation_rad.png").exists());
    // It printed its estimate before the runs; the runs kept to it (within the slack of a
    // quiet machine's estimate on a shared one) and the figures to their bound.
    let number_after = |marker: &str| -> f64 {
        let line = stderr.lines().find(|l| l.contains(marker)).unwrap();
        let rest = &line[line.find(marker).unwrap() + marker.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let (estimate, runs) = (
        number_after("runs to do, estimated "),
        number_after(" runs in "),
    );
    println!("estimated {estimate} s, ran {runs} s, {wall_s:.1} s in all");
    assert!(runs <= 10.0 * estimate + 1.0, "{stderr}");
    assert!(wall_s - runs <= 5.0, "the figures took over 5 s: {stderr}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// Issue 27 item 2: a controller that never acts (the MPC's solver given one iteration, or a
/// tracking weight that makes every QP fail) ran its fallback on every tick and passed as a
/// valid result, exit 0, a sweep naming it best. Its runs are now `degraded`: in
/// `metrics.json`, in the table, in the exit status, in the sweep rows and never best.
#[test]
fn a_controller_on_its_fallback_is_degraded_and_never_best() {
    let dir = std::env::temp_dir().join(format!("ankle-mppi-degraded-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = dir.join("run");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "step_limit_below",
            "--set",
            "mpc.max_iterations=1",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        ankle_mppi(root, &args)
    };
    let o = run(&[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a degraded run exits 0: {stderr}");
    assert!(
        stderr.contains(
            "degraded run: 'mpc' (10000 of 10000 ticks on a fallback: 10000 with a failed solve)"
        ),
        "{stderr}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("mpc: DEGRADED"), "{stdout}");
    let metrics: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("step_limit_below/metrics.json")).unwrap(),
    )
    .unwrap();
    let health = |c: &str| metrics["controllers"][c]["health"].clone();
    assert_eq!(health("mpc")["status"], "degraded");
    assert_eq!(health("mpc")["fallbacks"]["solver_failed"], 10000);
    assert_eq!(health("pd_clip")["status"], "ok");
    assert_eq!(health("pd_clip")["fallback_ticks"], 0);
    assert!(run(&["--allow-degraded"]).status.success());

    let sweep = dir.join("sweep");
    let o = ankle_mppi(
        root,
        &[
            "sweep",
            "--scenario",
            "step_limit_below",
            "--set",
            "mpc.tracking_weight=1e5,1e30",
            "--shorten",
            "--jobs",
            "1",
            "--out",
            sweep.to_str().unwrap(),
        ],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(sweep.join("sweep.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(rows.as_bytes());
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|c| c == name).unwrap();
    let statuses: Vec<(String, String)> = reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            (
                r[col("tracking_weight")].to_string(),
                r[col("status")].to_string(),
            )
        })
        .filter(|(w, _)| !w.is_empty())
        .collect();
    assert_eq!(statuses.len(), 2, "{statuses:?}");
    assert_eq!(statuses[0], ("100000".to_string(), "ok".to_string()));
    assert!(statuses[1].1.starts_with("degraded: "), "{statuses:?}");
    for line in stdout.lines().filter(|l| l.contains(": best ")) {
        assert!(
            line.contains("best") && line.contains("(tracking_weight = 100000)"),
            "{line}"
        );
        assert!(line.contains("[1 degraded setting(s) left out]"), "{line}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Reads a JSON file.
fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// A run with `--set plant.profile=hardware --set mppi.temperature=7` wrote a metrics.json
/// that could not be told from the plain run's: every run folder, and a sweep's folder, now
/// records what made it.
#[test]
fn every_run_and_sweep_records_what_made_it_in_its_provenance() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mine.toml"), MINE).unwrap();
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["run", "mine.toml", "--out", out];
        args.extend_from_slice(extra);
        let o = ankle_mppi(dir.path(), &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        json(&dir.path().join(out).join("mine/provenance.json"))
    };
    let plain = run("plain", &[]);
    let changed = run(
        "changed",
        &[
            "--set",
            "plant.profile=hardware",
            "--set",
            "mppi.temperature=7",
            "--seed",
            "4",
        ],
    );
    assert_eq!(plain["overrides"], serde_json::json!([]));
    assert_eq!(
        changed["overrides"],
        serde_json::json!([
            "--seed 4",
            "--set plant.profile=\"hardware\"",
            "--set mppi.temperature=7"
        ])
    );
    let sc = &changed["scenario"];
    assert_eq!(sc["plant_profile"], "hardware");
    assert_eq!(sc["seed"], 4);
    assert_eq!(
        sc["plant"]["actuator"]["delay_ticks"], 1,
        "the profile's value"
    );
    assert_eq!(plain["scenario"]["plant"]["actuator"]["delay_ticks"], 0);
    let mppi = &sc["controllers"][0];
    assert_eq!(
        (&mppi["name"], &mppi["kind"]),
        (&"mppi".into(), &"mppi".into())
    );
    assert_eq!(mppi["settings"]["temperature"], 7.0);
    assert_eq!(
        plain["scenario"]["controllers"][0]["settings"]["temperature"],
        0.1
    );
    assert!(
        mppi["settings"]["model"]["delay_ticks"].is_number(),
        "nested tables too"
    );
    assert_eq!(
        sc["controllers"][1]["settings"]["kp"],
        serde_json::json!([1500.0, 1500.0])
    );
    // The inputs by content: the bundled model and weights from this folder.
    for input in ["model", "weights"] {
        let hash = &plain["inputs"][input]["fnv1a64"];
        assert_eq!(hash.as_str().map(str::len), Some(16), "{plain}");
        assert_eq!(hash, &changed["inputs"][input]["fnv1a64"]);
    }
    assert_eq!(plain["program"]["version"], env!("CARGO_PKG_VERSION"));
    assert!(plain["program"].get("commit").is_some());
    // A sweep's folder: beside its CSV, with the command line's axes.
    let o = ankle_mppi(
        dir.path(),
        &[
            "sweep",
            "--scenario",
            "mine.toml",
            "--set",
            "mppi.rollouts=10,20",
            "--out",
            "sw",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep = json(&dir.path().join("sw/sweep.provenance.json"));
    assert_eq!(
        sweep["overrides"],
        serde_json::json!(["--scenario mine.toml", "--set mppi.rollouts=[10, 20]"])
    );
    let csv = std::fs::read_to_string(dir.path().join("sw/sweep.csv")).unwrap();
    let grid = csv.lines().nth(1).unwrap().split(',').next().unwrap();
    assert_eq!(sweep["grid"], grid);
    assert_eq!(sweep["scenarios"][0]["controllers"][1]["kind"], "pd");
    assert_eq!(
        sweep["inputs"]["model"]["fnv1a64"],
        plain["inputs"]["model"]["fnv1a64"]
    );
}

/// Each message names the cause it has, not another one: one case a row, (what is run,
/// what the message must say, what it must not).
#[test]
fn each_message_names_its_own_cause() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("mine.toml"), MINE).unwrap();
    std::fs::write(d.join("a_file"), "not a folder").unwrap();
    // A model whose pitch range is written upside down.
    let model = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ankle_fourbar.xml"),
    )
    .unwrap();
    let inverted = model.replace(
        "name=\"ankle_pitch\" type=\"hinge\" axis=\"0 1 0\" range=\"-0.87 0.52\"",
        "name=\"ankle_pitch\" type=\"hinge\" axis=\"0 1 0\" range=\"0.52 -0.87\"",
    );
    assert_ne!(inverted, model);
    std::fs::write(d.join("inverted.xml"), inverted).unwrap();
    // A sweep whose scenario axis lists a value twice.
    std::fs::write(
        d.join("twice.toml"),
        "name = \"twice\"\nscenarios = [\"mine.toml\"]\n[axes.scenario]\nmapping = [\"network\", \"network\"]\n",
    )
    .unwrap();
    // A shard that is an empty file (a job that died before it wrote), beside a good one.
    std::fs::write(d.join("empty.csv"), "").unwrap();
    let good = ankle_mppi(
        d,
        &[
            "sweep",
            "--scenario",
            "mine.toml",
            "--set",
            "mppi.rollouts=10",
            "--out",
            "sh",
            "--shard",
            "1/1",
        ],
    );
    assert!(
        good.status.success(),
        "{}",
        String::from_utf8_lossy(&good.stderr)
    );
    // A step of size zero: nothing to settle.
    std::fs::write(
        d.join("zero.toml"),
        MINE.replace("target = [0.1, 0.05]", "target = [0.0, 0.0]"),
    )
    .unwrap();
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["run", "mine.toml", "--out", "a_file"],
            "a_file is a file, not a folder",
            "File exists",
        ),
        (
            &[
                "sweep",
                "--scenario",
                "mine.toml",
                "--set",
                "mppi.rollouts=10",
                "--out",
                "a_file",
            ],
            "a_file is a file, not a folder",
            "File exists",
        ),
        (
            &["run", "mine.toml", "--model", "inverted.xml"],
            "'ankle_pitch' has its range [0.52, -0.87] rad upside down",
            "unreachable",
        ),
        (
            &["sweep-merge", "--out", "m.csv", "empty.csv"],
            "empty.csv: the file is empty",
            "not a sweep file's of this version",
        ),
        (
            &[
                "sweep-merge",
                "--out",
                "m.csv",
                "sh/shard-1-of-1.csv",
                "empty.csv",
            ],
            "empty.csv: the file is empty",
            "another controller kind",
        ),
        (
            &["sweep", "twice.toml"],
            "axes.scenario.mapping: a value is listed twice",
            "axes.plant",
        ),
        (
            &["sweep", "--scenario", "mine.toml", "--set", "mppi.lamda=1"],
            "(one of: temperature (lambda), rollouts",
            "seed,",
        ),
        (
            &["sweep", "--scenario", "mine.toml", "--set", "mppi.seed=1,2"],
            "a sweep's seeds are its `seeds` list (--seeds)",
            "seed,",
        ),
        (
            &["run", "mine.toml", "--set", "mppi.seed=2"],
            "`seed` is not a controller setting",
            "unknown setting",
        ),
        // An unknown setting is named by its path once (it read `mppi.mppi`), with the
        // kind's settings.
        (
            &["run", "mine.toml", "--set", "mppi.foo=1"],
            "`mppi.foo`: unknown setting (one of: temperature (lambda), rollouts",
            "mppi.mppi",
        ),
        (
            &["run", "mine.toml", "--set", "pd.foo=1"],
            "`pd.foo`: unknown setting (one of: kp, kd)",
            "pd.pd",
        ),
        (
            &["run", "mine.toml", "--set", "mppi.model.foo=1"],
            "`mppi.model.foo`: unknown setting (one of: inertia_kgm2,",
            "mppi.mppi",
        ),
    ];
    // Every row is tried; the failures are reported together.
    let mut wrong = Vec::new();
    for (args, says, not) in cases {
        let out = ankle_mppi(d, args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.success() || !stderr.contains(says) || stderr.contains(not) {
            wrong.push(format!(
                "{args:?}: {stderr:?} should say {says:?}, not {not:?}"
            ));
        }
    }
    // The zero-size step runs, and its table does not say the controllers never settle.
    let out = ankle_mppi(d, &["run", "zero.toml", "--out", "z"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || stdout.contains("never") || !stdout.contains("no step") {
        wrong.push(format!("a zero-size step: {stdout}"));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
