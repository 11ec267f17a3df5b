//! Parameter sweeps: bad sweep files are refused before anything runs; a sweep run as shards
//! and merged equals the single run apart from the measured compute-time columns; an
//! interrupted sweep resumes without redoing finished points; merging refuses mismatched
//! grids.

use std::path::{Path, PathBuf};

use ankle_mppi::sweep::{self, MEASURED_COLUMNS, RunOptions, Shard, Sweep, SweepOverrides};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A short limit step (0.4 s after a 0.2 s hold), so a grid point costs a few milliseconds.
const SHORT_SCENARIO: &str = r#"
name = "short_limit"
duration_s = 0.6
seed = 1
[reference]
kind = "step"
start = [0.0, 0.0]
target = [0.2, 0.2]
time_s = 0.2
[limits]
lower = [-0.3, -0.3]
upper = [0.15, 0.15]
"#;

fn sweep_text(lambdas: &str) -> String {
    format!(
        r#"
name = "t"
scenarios = ["short_limit"]
seeds = [1, 2]
[axes]
temperature = {lambdas}
rollouts = [20, 40]
horizon = [2]
"#
    )
}

/// A temp folder holding the short scenario.
fn scenario_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("short_limit.toml"), SHORT_SCENARIO).unwrap();
    dir
}

fn load(text: &str, scenarios: &Path) -> Sweep {
    Sweep::parse(text, "t.toml", &SweepOverrides::default(), scenarios).unwrap()
}

fn options(out: &Path, shard: Option<Shard>, jobs: usize) -> RunOptions {
    let mut o = RunOptions::new("t");
    o.model = root().join("assets/ankle_fourbar.xml");
    o.weights = root().join("assets/mapping_nn.json");
    o.out_dir = out.to_path_buf();
    o.shard = shard;
    o.jobs = jobs;
    o
}

/// The rows of a result file with the measured columns blanked.
fn deterministic_rows(path: &Path) -> Vec<Vec<String>> {
    let (header, rows) = sweep::read_csv(path).unwrap();
    let measured: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, c)| MEASURED_COLUMNS.contains(&c.as_str()))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(measured.len(), MEASURED_COLUMNS.len());
    rows.into_iter()
        .map(|mut r| {
            for &i in &measured {
                r[i].clear();
            }
            r
        })
        .collect()
}

fn refused(text: &str, needle: &str) {
    let err = Sweep::parse(
        text,
        "bad.toml",
        &SweepOverrides::default(),
        &root().join("scenarios"),
    )
    .expect_err("must be refused");
    let msg = err.to_string();
    assert!(msg.contains(needle), "message {msg:?} lacks {needle:?}");
    assert!(msg.contains("bad.toml"), "message {msg:?} lacks the file");
}

const GOOD: &str = r#"
name = "ok"
scenarios = ["step_limit_below"]
[axes]
temperature = [0.1, 1.0]
rollouts = [50, 200]
"#;

#[test]
fn the_shipped_sweep_and_a_good_file_load() {
    let s = Sweep::parse(
        GOOD,
        "good.toml",
        &SweepOverrides::default(),
        &root().join("scenarios"),
    )
    .unwrap();
    // PD once, then 2 x 2 settings with the scenario's own seed.
    assert_eq!(s.points().len(), 5);
    let shipped = Sweep::load(
        Some(&root().join("scenarios/sweeps/limit_below.toml")),
        &SweepOverrides::default(),
        &root().join("scenarios"),
    )
    .unwrap();
    assert!(shipped.shorten);
    assert_eq!(shipped.scenarios[0].scenario.duration_s, 2.5);
}

#[test]
fn bad_sweep_files_are_refused_naming_the_problem() {
    refused(
        &GOOD.replace("temperature = [0.1, 1.0]", "temperature = []"),
        "axes.temperature is empty",
    );
    refused(
        &GOOD.replace("rollouts = [50, 200]", "rollouts = [50, -5]"),
        "axes.rollouts: -5",
    );
    refused(
        &GOOD.replace("rollouts = [50, 200]", "rollouts = [2.5]"),
        "axes.rollouts: 2.5",
    );
    refused(
        &GOOD.replace("temperature = [0.1, 1.0]", "temperature = [0.0, 1.0]"),
        "temperature",
    );
    refused(
        &GOOD.replace("step_limit_below", "no_such_scenario"),
        "unknown scenario 'no_such_scenario'",
    );
    refused(&format!("{GOOD}colour = 3\n"), "colour");
    refused(
        &GOOD.replace("rollouts = [50, 200]", "rollout = [50, 200]"),
        "rollout",
    );
    refused(
        &GOOD.replace("scenarios = [\"step_limit_below\"]", "scenarios = []"),
        "scenarios is empty",
    );
    refused(
        &format!("{GOOD}[plot]\nmetrics = [\"beauty\"]\n"),
        "unknown metric 'beauty'",
    );
    refused(
        &GOOD.replace("name = \"ok\"", "name = \"ok\"\nseeds = []"),
        "seeds is empty",
    );
}

#[test]
fn command_line_flags_make_or_override_a_sweep() {
    let overrides = SweepOverrides {
        scenarios: Some(vec!["step".into(), "step_limit_below".into()]),
        axes: vec![(sweep::Axis::Horizon, vec![1.0, 3.0, 10.0])],
        seeds: Some(vec![1, 2]),
        shorten: Some(true),
        ..SweepOverrides::default()
    };
    let s = Sweep::load(None, &overrides, &root().join("scenarios")).unwrap();
    assert_eq!(s.name, "quick");
    // Per scenario: PD, then 3 horizons x 2 seeds.
    assert_eq!(s.points().len(), 2 * (1 + 3 * 2));
    let bad = SweepOverrides {
        axes: vec![(sweep::Axis::Rollouts, vec![-3.0])],
        ..overrides
    };
    let err = Sweep::load(None, &bad, &root().join("scenarios")).unwrap_err();
    assert!(err.to_string().contains("axes.rollouts: -3"), "{err}");
}

#[test]
fn four_shards_merged_equal_one_run() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    let n = s.points().len();
    assert_eq!(n, 1 + 2 * 2 * 2);
    let one = tempfile::tempdir().unwrap();
    let single = sweep::run(&s, &options(one.path(), None, 2), &mut |_| {}).unwrap();
    assert_eq!(single.ran, n);

    let many = tempfile::tempdir().unwrap();
    let mut shards = Vec::new();
    for k in 1..=4 {
        // Alternate thread counts: the rows must not depend on how the work was spread.
        let shard = Some(Shard { k, m: 4 });
        let out = sweep::run(&s, &options(many.path(), shard, 1 + k % 2), &mut |_| {}).unwrap();
        assert_eq!(out.shard_points, (0..n).filter(|i| i % 4 == k - 1).count());
        shards.push(out.csv);
    }
    let merged = many.path().join("merged.csv");
    assert_eq!(sweep::merge(&shards, &merged).unwrap(), n);
    assert_eq!(deterministic_rows(&merged), deterministic_rows(&single.csv));

    // A missing shard is refused, naming how many points are missing.
    let err = sweep::merge(&shards[..3], &many.path().join("partial.csv")).unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
}

#[test]
fn merge_refuses_mismatched_grids() {
    let scenarios = scenario_dir();
    let a = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    let b = load(&sweep_text("[0.3, 2.0]"), scenarios.path());
    let (da, db) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let half = |k| Some(Shard { k, m: 2 });
    let sa = sweep::run(&a, &options(da.path(), half(1), 1), &mut |_| {}).unwrap();
    let sb = sweep::run(&b, &options(db.path(), half(2), 1), &mut |_| {}).unwrap();
    let out = da.path().join("merged.csv");
    let err = sweep::merge(&[sa.csv, sb.csv], &out).unwrap_err();
    assert!(err.to_string().contains("mismatched grids"), "{err}");
    assert!(!out.exists(), "nothing is written on refusal");
}

#[test]
fn an_interrupted_sweep_resumes_and_skips_finished_points() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    let n = s.points().len();
    let dir = tempfile::tempdir().unwrap();
    let full = sweep::run(&s, &options(dir.path(), None, 2), &mut |_| {}).unwrap();
    let reference = deterministic_rows(&full.csv);

    // Keep the header and the first four rows, as if the run had been killed.
    let text = std::fs::read_to_string(&full.csv).unwrap();
    let kept: Vec<&str> = text.lines().take(1 + 4).collect();
    std::fs::write(&full.csv, kept.join("\n") + "\n").unwrap();
    let mut calls = 0;
    let resumed = sweep::run(&s, &options(dir.path(), None, 2), &mut |p| {
        calls += 1;
        assert_eq!(p.total, n - 4);
    })
    .unwrap();
    assert_eq!((resumed.skipped, resumed.ran), (4, n - 4));
    assert!(calls > n - 4, "progress after every run");
    assert_eq!(deterministic_rows(&resumed.csv), reference);

    // Nothing left: a second resume runs nothing.
    let again = sweep::run(&s, &options(dir.path(), None, 2), &mut |_| {}).unwrap();
    assert_eq!((again.skipped, again.ran), (n, 0));

    // Another grid on the same file is refused, not mixed in.
    let other = load(&sweep_text("[0.3, 2.0]"), scenarios.path());
    let err = sweep::run(&other, &options(dir.path(), None, 2), &mut |_| {}).unwrap_err();
    assert!(format!("{err:#}").contains("another grid"), "{err:#}");
}
