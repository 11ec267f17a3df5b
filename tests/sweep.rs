//! Parameter sweeps: bad sweep files are refused before anything runs; a sweep run as shards
//! and merged equals the single run apart from the measured compute-time columns; an
//! interrupted sweep resumes without redoing finished points; merging refuses mismatched
//! grids; the categorical `sampling` axis is written, read back, plotted, sharded and resumed
//! by its names.

use ankle_mppi::settings::Value;
use std::path::{Path, PathBuf};

use ankle_mppi::study::sweep::{self, MEASURED_COLUMNS, RunOptions, Shard, Sweep, SweepOverrides};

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
[[controller]]
kind = "mppi"
[[controller]]
kind = "pd"
"#;

/// A sweep file over the short scenario, seeds 1 and 2, with `axes` (TOML lines) under
/// `[axes.mppi]` (the settings of the controller named "mppi").
fn sweep_file(axes: &str) -> String {
    format!(
        r#"
name = "t"
scenarios = ["short_limit"]
seeds = [1, 2]
[axes.mppi]
{axes}
"#
    )
}

fn sweep_text(lambdas: &str) -> String {
    sweep_file(&format!(
        "temperature = {lambdas}\nrollouts = [20, 40]\nhorizon = [2]"
    ))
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
controllers = ["mppi", "pd"]
[axes.mppi]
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
        "axes.mppi.temperature is empty",
    );
    refused(
        &GOOD.replace("rollouts = [50, 200]", "rollouts = [50, -5]"),
        "axes.mppi.rollouts: `rollouts` = -5: expected a whole number >= 0",
    );
    refused(
        &GOOD.replace("rollouts = [50, 200]", "rollouts = [2.5]"),
        "axes.mppi.rollouts: `rollouts` = 2.5: expected a whole number >= 0",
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
    // Axes are settings by path: the old flat form is refused with the new one.
    refused(
        &GOOD.replace("[axes.mppi]", "[axes]"),
        "an axis is a setting by path, controller.setting = [values]: put it under the \
         controller's table, e.g. [axes.mppi] rollouts = [...]",
    );
    refused(
        &format!("{GOOD}[axes.pd]\nkp = [1.0]\n"),
        "axes name settings of two controllers",
    );
    refused(
        &GOOD.replace("[axes.mppi]", "[axes.mppi_fast]"),
        "scenario 'step_limit_below' has no controller named 'mppi_fast' (its controllers: mppi, pd)",
    );
    refused(
        &GOOD.replace("[axes.mppi]", "[axes.pd]"),
        "axes.pd.rollouts: 'rollouts' is not a sweepable setting of kind 'pd' (one of: kp, kd)",
    );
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
fn bad_sampling_names_are_refused_naming_the_key_and_the_valid_names() {
    let with = |list: &str| format!("{GOOD}sampling = {list}\n");
    refused(
        &with(r#"["antithetic", "mirrored"]"#),
        "axes.mppi.sampling: `sampling` = \"mirrored\": expected one of: antithetic, independent",
    );
    refused(
        &with(r#"["independent", "independent"]"#),
        "axes.mppi.sampling: independent is listed twice",
    );
    refused(&with("[]"), "axes.mppi.sampling is empty");
    // Numbers are not names.
    refused(
        &with("[0, 1]"),
        "axes.mppi.sampling: `sampling` = 0: expected one of: antithetic, independent",
    );
    // The command line's `--set mppi.sampling=...` takes names as the file does; a bad one is
    // refused, by name.
    let bad = SweepOverrides {
        scenarios: Some(vec!["step".into()]),
        set: vec![(
            "mppi.sampling".into(),
            toml::Value::Array(vec!["antithetic".into(), "mirrored".into()]),
        )],
        ..SweepOverrides::default()
    };
    let err = Sweep::load(None, &bad, &root().join("scenarios")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("axes.mppi.sampling"), "{msg}");
    assert!(msg.contains("antithetic, independent"), "{msg}");
}

#[test]
fn command_line_flags_make_or_override_a_sweep() {
    let overrides = SweepOverrides {
        scenarios: Some(vec!["step".into(), "step_limit_below".into()]),
        set: vec![(
            "mppi.horizon".into(),
            toml::Value::Array(vec![1.into(), 3.into(), 10.into()]),
        )],
        seeds: Some(vec![1, 2]),
        shorten: Some(true),
        ..SweepOverrides::default()
    };
    let s = Sweep::load(None, &overrides, &root().join("scenarios")).unwrap();
    assert_eq!(s.name, "quick");
    // Per scenario: the five baselines (PD, the PD family, the MPC), then 3 horizons x 2 seeds.
    assert_eq!(s.points().len(), 2 * (5 + 3 * 2));
    let bad = SweepOverrides {
        set: vec![("mppi.rollouts".into(), toml::Value::Array(vec![0.into()]))],
        ..overrides.clone()
    };
    let err = Sweep::load(None, &bad, &root().join("scenarios")).unwrap_err();
    assert!(
        err.to_string().contains(
            "axes.mppi.rollouts: `rollouts` = 0 is invalid: it must be a whole number >= 1"
        ),
        "{err}"
    );
    let bad = SweepOverrides {
        set: vec![(
            "mppi.rollouts".into(),
            toml::Value::Array(vec![(-3).into()]),
        )],
        ..overrides
    };
    let err = Sweep::load(None, &bad, &root().join("scenarios")).unwrap_err();
    assert!(err.to_string().contains("axes.mppi.rollouts"), "{err}");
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
    assert_eq!(sweep::merge(&shards, &merged).unwrap().rows, n);
    assert_eq!(deterministic_rows(&merged), deterministic_rows(&single.csv));

    // A missing shard is refused, naming how many points are missing.
    let err = sweep::merge(&shards[..3], &many.path().join("partial.csv")).unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
}

#[test]
fn merge_checks_each_timing_file_against_its_shard_and_skips_one_passed_as_a_shard() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    let n = s.points().len();
    let dir = tempfile::tempdir().unwrap();
    for k in 1..=2 {
        sweep::run(
            &s,
            &options(dir.path(), Some(Shard { k, m: 2 }), 1),
            &mut |_| {},
        )
        .unwrap();
    }
    let shard = |name: &str| dir.path().join(name);
    // `shard-*.csv` picks up the timing files too: they are skipped, not read as shards.
    let mut globbed: Vec<PathBuf> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    globbed.sort();
    assert_eq!(globbed.len(), 4, "{globbed:?}");
    let out = dir.path().join("merged/sweep.csv");
    let merged = sweep::merge(&globbed, &out).unwrap();
    assert_eq!(merged.rows, n);
    assert!(
        merged
            .notes
            .iter()
            .any(|m| m.contains("shard-1-of-2.timing.csv") && m.contains("timing file")),
        "{:?}",
        merged.notes
    );
    let (_, rows) = sweep::read_csv(&out).unwrap();
    assert!(
        rows.iter().all(|r| !r.last().unwrap().is_empty()),
        "every row timed"
    );
    // A timing file without its shard: refused, naming the shard to pass instead.
    let err = sweep::merge(
        &[shard("shard-1-of-2.timing.csv"), shard("shard-2-of-2.csv")],
        &out,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("timing file") && err.contains("shard-1-of-2.csv"),
        "{err}"
    );
    // Another run's timing file beside a shard (it times other grid points): refused.
    let theirs = std::fs::read(shard("shard-2-of-2.timing.csv")).unwrap();
    std::fs::copy(
        shard("shard-1-of-2.timing.csv"),
        shard("shard-2-of-2.timing.csv"),
    )
    .unwrap();
    let both = [shard("shard-1-of-2.csv"), shard("shard-2-of-2.csv")];
    let err = sweep::merge(&both, &out).unwrap_err().to_string();
    assert!(
        err.contains("shard-2-of-2.timing.csv") && err.contains("does not belong"),
        "{err}"
    );
    // A missing timing file: merged, and said so (its rows' compute cells are empty).
    std::fs::remove_file(shard("shard-2-of-2.timing.csv")).unwrap();
    let merged = sweep::merge(&both, &out).unwrap();
    assert!(
        merged
            .notes
            .iter()
            .any(|m| m.contains("no timing file") && m.contains("shard-2-of-2.csv")),
        "{:?}",
        merged.notes
    );
    std::fs::write(shard("shard-2-of-2.timing.csv"), theirs).unwrap();
}

/// A timing file of another grid of the same size (same indices, same columns) beside a shard
/// is refused, naming both files: it used to pass the index check and be joined.
#[test]
fn merge_refuses_a_timing_file_of_another_grid_of_the_same_size() {
    let scenarios = scenario_dir();
    let a = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    let b = load(&sweep_text("[0.3, 2.0]"), scenarios.path());
    assert_eq!(a.points().len(), b.points().len());
    let (da, db) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let half = |k| Some(Shard { k, m: 2 });
    let mut shards = Vec::new();
    for k in 1..=2 {
        shards.push(
            sweep::run(&a, &options(da.path(), half(k), 1), &mut |_| {})
                .unwrap()
                .csv,
        );
    }
    let theirs = sweep::run(&b, &options(db.path(), half(2), 1), &mut |_| {}).unwrap();
    let ours = sweep::timing_path(&shards[1]);
    std::fs::copy(sweep::timing_path(&theirs.csv), &ours).unwrap();
    let out = da.path().join("merged.csv");
    let err = sweep::merge(&shards, &out).unwrap_err().to_string();
    assert!(
        err.contains("shard-2-of-2.timing.csv")
            && err.contains(&shards[1].display().to_string())
            && err.contains("another grid"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written on refusal");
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

/// The committed weights with one output mean nudged: a valid network, other numbers.
fn nudged_weights(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("assets/mapping_nn.json")).unwrap();
    let nudged = text.replacen("0.00011950730064002083", "0.00021950730064002083", 1);
    assert_ne!(nudged, text);
    let path = dir.join("nudged_nn.json");
    std::fs::write(&path, nudged).unwrap();
    path
}

#[test]
fn a_changed_weights_or_model_file_is_refused_on_resume_and_merge_naming_it() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[1.0]"), scenarios.path());
    let inputs = tempfile::tempdir().unwrap();
    let weights = inputs.path().join("nn.json");
    std::fs::copy(root().join("assets/mapping_nn.json"), &weights).unwrap();
    let model = inputs.path().join("ankle.xml");
    std::fs::copy(root().join("assets/ankle_fourbar.xml"), &model).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let with = |shard: Option<Shard>| {
        let mut o = options(dir.path(), shard, 1);
        o.weights = weights.clone();
        o.model = model.clone();
        o
    };
    let first = sweep::run(&s, &with(None), &mut |_| {}).unwrap();
    assert_eq!(first.ran, s.points().len());

    // The same sweep command after the weights file changed: refused, naming the file.
    std::fs::copy(nudged_weights(inputs.path()), &weights).unwrap();
    let err = sweep::run(&s, &with(None), &mut |_| {}).unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("weights") && text.contains("nn.json") && text.contains("changed"),
        "{text}"
    );
    assert!(!text.contains("model file"), "{text}");
    // Run with the new weights from scratch, then change the model (a comment is a change
    // of its bytes too): refused, naming the model.
    let mut fresh = with(None);
    fresh.fresh = true;
    sweep::run(&s, &fresh, &mut |_| {}).unwrap();
    let xml = std::fs::read_to_string(&model).unwrap();
    std::fs::write(&model, format!("{xml}<!-- edited -->\n")).unwrap();
    let err = sweep::run(&s, &with(None), &mut |_| {}).unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("model") && text.contains("ankle.xml") && text.contains("changed"),
        "{text}"
    );

    // Shards run on different weights do not merge, and the message says which input.
    let shards = tempfile::tempdir().unwrap();
    let mut csvs = Vec::new();
    for (k, w) in [
        (1, root().join("assets/mapping_nn.json")),
        (2, weights.clone()),
    ] {
        let mut o = options(shards.path(), Some(Shard { k, m: 2 }), 1);
        o.weights = w;
        csvs.push(sweep::run(&s, &o, &mut |_| {}).unwrap().csv);
    }
    let err = sweep::merge(&csvs, &shards.path().join("merged.csv")).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("mismatched grids") && text.contains("weights"),
        "{text}"
    );
}

fn sampling_text(schemes: &str) -> String {
    sweep_file(&format!(
        "rollouts = [40]\nhorizon = [2]\nsampling = {schemes}"
    ))
}

#[test]
fn a_sampling_sweep_writes_names_compares_the_schemes_and_shards_and_resumes() {
    use sweep::Axis;
    let scenarios = scenario_dir();
    let s = load(
        &sampling_text(r#"["antithetic", "independent"]"#),
        scenarios.path(),
    );
    assert_eq!(
        s.axes.last(),
        Some(&(
            Axis::mppi("sampling"),
            vec![Value::Choice("antithetic"), Value::Choice("independent")]
        ))
    );
    let n = s.points().len();
    assert_eq!(n, 1 + 2 * 2);
    // The hash sees the scheme: a sweep of one scheme is not the other's.
    let only = |scheme: &str| load(&sampling_text(&format!("[\"{scheme}\"]")), scenarios.path());
    let hash = |s: &Sweep| {
        let o = options(Path::new("."), None, 1);
        s.grid_hash(&sweep::GridInputs::read(s, &o.model, &o.weights).unwrap())
    };
    assert_ne!(hash(&only("antithetic")), hash(&only("independent")));

    let one = tempfile::tempdir().unwrap();
    let single = sweep::run(&s, &options(one.path(), None, 2), &mut |_| {}).unwrap();
    assert_eq!(single.ran, n);
    let (header, rows) = sweep::read_csv(&single.csv).unwrap();
    let col = |name: &str| header.iter().position(|c| c == name).unwrap();
    let (sampling, seed) = (col("sampling"), col("seed"));
    assert_eq!(
        col("sampling"),
        col("rollout_origin") + 1,
        "the last setting column"
    );
    let cells: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[sampling].as_str(), r[seed].as_str()))
        .collect();
    assert_eq!(
        cells,
        [
            ("", ""),
            ("antithetic", "1"),
            ("antithetic", "2"),
            ("independent", "1"),
            ("independent", "2")
        ],
        "names, not indices; the scheme varies slower than the seed"
    );
    // Same seed, other scheme: other draws, other result.
    let error = col("steady_state_error_rad");
    for k in 1..=2 {
        assert_ne!(rows[k][error], rows[k + 2][error], "seed {k}");
    }

    // The summary reads the names back as typed choices; the index is only a plot position.
    let mppi: Vec<&sweep::Group> = single
        .summary
        .iter()
        .filter(|g| g.controller == "mppi")
        .collect();
    assert_eq!(mppi.len(), 2);
    for (g, (index, name)) in mppi.iter().zip([(0.0, "antithetic"), (1.0, "independent")]) {
        assert_eq!(
            g.setting(Axis::mppi("sampling")),
            Some(&ankle_mppi::settings::Value::Choice(name))
        );
        assert_eq!(g.position(Axis::mppi("sampling")), Some(index));
        assert_eq!(g.seeds, 2);
    }
    assert_ne!(
        mppi[0].mean_of("steady_state_error_rad"),
        mppi[1].mean_of("steady_state_error_rad")
    );
    let pd = single
        .summary
        .iter()
        .find(|g| g.controller == "pd")
        .unwrap();
    assert_eq!(pd.setting(Axis::mppi("sampling")), None);
    let summary = std::fs::read_to_string(one.path().join("summary.csv")).unwrap();
    assert!(summary.contains(",independent,"), "{summary}");
    // Sampling alone is swept: a one-row heatmap per metric, a cell per scheme, no line.
    assert!(
        single
            .written
            .iter()
            .any(|p| p.ends_with("vibration_rad.png")),
        "{:?}",
        single.written
    );
    let figures = sweep::plot_figures(&s, &single.summary);
    assert_eq!(figures.len(), s.plot_metrics.len());
    for (metric, fig) in &figures {
        let (xs, ys, values) = heatmap(&fig.panels[0]);
        assert_eq!(xs, ["antithetic", "independent"], "{metric}");
        assert_eq!(ys, ["MPPI"], "{metric}");
        assert_eq!(fig.panels[0].x_label, "sampling");
        if metric == "vibration_rad" {
            assert!(values[0].iter().all(|v| v.is_finite()), "{values:?}");
        }
    }

    // Two shards merged equal the single run.
    let many = tempfile::tempdir().unwrap();
    let shards: Vec<PathBuf> = (1..=2)
        .map(|k| {
            let shard = Some(Shard { k, m: 2 });
            sweep::run(&s, &options(many.path(), shard, 1), &mut |_| {})
                .unwrap()
                .csv
        })
        .collect();
    let merged = many.path().join("merged.csv");
    assert_eq!(sweep::merge(&shards, &merged).unwrap().rows, n);
    assert_eq!(deterministic_rows(&merged), deterministic_rows(&single.csv));

    // Killed after three rows: the resume redoes only the rest, to the same rows.
    let text = std::fs::read_to_string(&single.csv).unwrap();
    let kept: Vec<&str> = text.lines().take(1 + 3).collect();
    std::fs::write(&single.csv, kept.join("\n") + "\n").unwrap();
    let resumed = sweep::run(&s, &options(one.path(), None, 2), &mut |_| {}).unwrap();
    assert_eq!((resumed.skipped, resumed.ran), (3, n - 3));
    assert_eq!(
        deterministic_rows(&resumed.csv),
        deterministic_rows(&merged)
    );

    // A file of the other scheme is another grid, refused on resume.
    let dir = tempfile::tempdir().unwrap();
    sweep::run(
        &only("antithetic"),
        &options(dir.path(), None, 1),
        &mut |_| {},
    )
    .unwrap();
    let err = sweep::run(
        &only("independent"),
        &options(dir.path(), None, 1),
        &mut |_| {},
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("another grid"), "{err:#}");
}

#[test]
fn sampling_can_be_a_heatmap_axis_beside_a_numeric_one() {
    let scenarios = scenario_dir();
    let text = sampling_text(r#"["antithetic", "independent"]"#)
        .replace("rollouts = [40]", "rollouts = [20, 40]")
        .replace("seeds = [1, 2]", "seeds = [1]")
        + "[plot]\nmetrics = [\"vibration_rad\"]\naxes = [\"sampling\", \"rollouts\"]\n";
    let s = load(&text, scenarios.path());
    assert_eq!(
        s.plot_axes,
        Some((sweep::Axis::mppi("sampling"), sweep::Axis::mppi("rollouts")))
    );
    let dir = tempfile::tempdir().unwrap();
    let out = sweep::run(&s, &options(dir.path(), None, 2), &mut |_| {}).unwrap();
    assert_eq!(out.ran, 1 + 2 * 2);
    assert!(dir.path().join("vibration_rad.png").is_file());
    let figures = sweep::plot_figures(&s, &out.summary);
    let (xs, ys, values) = heatmap(&figures[0].1.panels[0]);
    assert_eq!(xs, ["antithetic", "independent"]);
    assert_eq!(ys, ["20", "40"]);
    assert!(values.iter().flatten().all(|v| v.is_finite()), "{values:?}");

    // Sampling swept but not plotted: a panel per scheme, titled by its name.
    let text = text.replace(r#"axes = ["sampling", "rollouts"]"#, "");
    let s = load(
        &text.replace("horizon = [2]", "horizon = [1, 2]"),
        scenarios.path(),
    );
    let figures = sweep::plot_figures(&s, &[]);
    let panels = &figures[0].1.panels;
    let titles: Vec<&str> = panels.iter().map(|p| p.title.as_str()).collect();
    assert_eq!(titles.len(), 2, "{titles:?}");
    assert!(titles[0].contains("sampling = antithetic"), "{titles:?}");
    assert!(titles[1].contains("sampling = independent"), "{titles:?}");
    let (xs, ys, _) = heatmap(&panels[0]);
    assert_eq!((xs, ys), (vec!["20", "40"], vec!["1", "2"]));
}

/// A heatmap panel's column labels, row labels and cells.
fn heatmap(panel: &ankle_mppi::report::plot::Panel) -> (Vec<&str>, Vec<&str>, &Vec<Vec<f64>>) {
    match &panel.kind {
        ankle_mppi::report::plot::PanelKind::Heatmap {
            x_labels,
            y_labels,
            values,
            ..
        } => (
            x_labels.iter().map(String::as_str).collect(),
            y_labels.iter().map(String::as_str).collect(),
            values,
        ),
        other => panic!("not a heatmap: {other:?}"),
    }
}

#[test]
fn the_results_comparison_script_knows_every_measured_column() {
    let script = std::fs::read_to_string(root().join("scripts/compare-results.py")).unwrap();
    for c in MEASURED_COLUMNS {
        assert!(
            script.contains(&format!("\"{c}\"")),
            "scripts/compare-results.py lacks {c}"
        );
    }
}

#[test]
fn the_swept_controller_is_one_every_scenario_has_and_the_file_and_flags_agree_on() {
    let scenarios = root().join("scenarios");
    let load = |text: &str, o: &SweepOverrides| Sweep::parse(text, "t.toml", o, &scenarios);
    let err = |text: &str, o: &SweepOverrides| load(text, o).unwrap_err().to_string();
    // --controller naming another controller than the file's axes: refused, not moved over.
    let other = SweepOverrides {
        controller: Some("pd".into()),
        ..SweepOverrides::default()
    };
    let msg = err(GOOD, &other);
    assert!(
        msg.contains("--controller names 'pd' but the file's axes are for 'mppi'"),
        "{msg}"
    );
    // A target no scenario has (a typo) is refused even without axes.
    let typo = SweepOverrides {
        scenarios: Some(vec!["step".into()]),
        controller: Some("mpi".into()),
        ..SweepOverrides::default()
    };
    let msg = err("", &typo);
    assert!(msg.contains("has no controller named 'mpi'"), "{msg}");
    // PD's own gains are sweepable by path; MPPI is then the baseline, once per seed.
    let pd = "name = \"p\"\nscenarios = [\"step\"]\nseeds = [1, 2]\ncontrollers = [\"mppi\", \"pd\"]\n[axes.pd]\nkp = [100, 200]\n";
    let s = load(pd, &SweepOverrides::default()).unwrap();
    let points: Vec<(String, Option<u64>, bool)> = s
        .points()
        .iter()
        .map(|p| (p.controller_name().to_string(), p.seed(), p.swept))
        .collect();
    assert_eq!(
        points,
        [
            ("mppi".into(), Some(1), false),
            ("mppi".into(), Some(2), false),
            ("pd".into(), None, true),
            ("pd".into(), None, true)
        ]
    );
    assert_eq!(s.kind.kind, "pd");
    let columns = s.columns();
    assert!(columns.contains(&"kp".to_string()) && !columns.contains(&"temperature".to_string()));
}

#[test]
fn a_sweep_refuses_an_enforced_deadline_and_seeds_every_run_of_a_noisy_robot() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, extra: &str| {
        let text = SHORT_SCENARIO.replace("name = \"short_limit\"", &format!("name = \"{name}\""));
        std::fs::write(
            dir.path().join(format!("{name}.toml")),
            format!("{text}{extra}"),
        )
        .unwrap();
    };
    write("enforced", "");
    let text = std::fs::read_to_string(dir.path().join("enforced.toml")).unwrap();
    std::fs::write(
        dir.path().join("enforced.toml"),
        text.replacen("seed = 1\n", "seed = 1\nenforce_deadline = true\n", 1),
    )
    .unwrap();
    let sweep = |scenario: &str| {
        format!(
            "name = \"t\"\nscenarios = [\"{scenario}\"]\nseeds = [1, 2]\n[axes.mppi]\nhorizon = [2]\n"
        )
    };
    let err = Sweep::parse(
        &sweep("enforced"),
        "t.toml",
        &SweepOverrides::default(),
        dir.path(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("never enforces the wall-clock deadline"),
        "{err}"
    );
    // With sensor noise PD's run depends on the seed too: it runs once per seed.
    write("noisy", "[plant.sensor]\nnoise_rad = 0.001\n");
    let s = Sweep::parse(
        &sweep("noisy"),
        "t.toml",
        &SweepOverrides::default(),
        dir.path(),
    )
    .unwrap();
    let pd: Vec<Option<u64>> = s
        .points()
        .iter()
        .filter(|p| p.controller_name() == "pd")
        .map(|p| p.seed())
        .collect();
    assert_eq!(pd, [Some(1), Some(2)]);
}

/// A sweep over plant axes only: the command delay x the encoder resolution (difference
/// velocity for every point), MPPI with few rollouts and PD.
fn plant_sweep(delays: &str) -> String {
    format!(
        r#"
name = "rob"
scenarios = ["short_limit"]
seeds = [1]
[axes.mppi]
rollouts = [20]
[axes.plant.actuator]
delay_ticks = {delays}
[axes.plant.sensor]
encoder_bits = [10, 14]
velocity = ["difference"]
"#
    )
}

#[test]
fn variant_axes_make_one_scenario_per_combination_with_its_columns_and_checks() {
    let scenarios = scenario_dir();
    let s = load(&plant_sweep("[0, 3]"), scenarios.path());
    // 2 delays x 2 resolutions (x 1 velocity estimate): 4 scenarios, each with PD and MPPI.
    assert_eq!(s.scenarios.len(), 4);
    assert_eq!(s.points().len(), 8);
    let cells: Vec<Vec<String>> = s
        .scenarios
        .iter()
        .map(|sc| sc.variant_cells.clone())
        .collect();
    assert_eq!(
        cells,
        [
            ["0", "10", "difference"],
            ["0", "14", "difference"],
            ["3", "10", "difference"],
            ["3", "14", "difference"]
        ]
    );
    let last = s.scenarios[3].scenario.plant.spec();
    assert_eq!(
        (last.actuator.delay_ticks, last.sensor.encoder_bits),
        (3, Some(14))
    );
    let columns = s.columns();
    assert_eq!(
        columns[8..11],
        [
            "plant.actuator.delay_ticks",
            "plant.sensor.encoder_bits",
            "plant.sensor.velocity"
        ]
    );
    // A bad value is refused before anything runs, naming the axis and the key it sets.
    refused_in(
        &plant_sweep("[0, -1]"),
        scenarios.path(),
        "axes.plant.actuator.delay_ticks",
    );
    refused_in(
        &plant_sweep("[0, -1]"),
        scenarios.path(),
        "plant.actuator.delay_ticks = -1 is invalid",
    );
    let typo = plant_sweep("[0]").replace("encoder_bits", "encoder_bit");
    refused_in(&typo, scenarios.path(), "encoder_bit");
    refused_in(&plant_sweep("[1, 1]"), scenarios.path(), "listed twice");
}

fn refused_in(text: &str, scenarios: &Path, needle: &str) {
    let err = Sweep::parse(text, "t.toml", &SweepOverrides::default(), scenarios).unwrap_err();
    assert!(err.to_string().contains(needle), "{err} lacks {needle:?}");
}

#[test]
fn an_axis_given_twice_is_refused_and_the_command_line_replaces_the_files_under_any_name() {
    let scenarios = scenario_dir();
    let over = |set: &[(&str, &[f64])]| SweepOverrides {
        set: set
            .iter()
            .map(|(p, xs)| {
                let list = xs.iter().map(|&x| toml::Value::Float(x)).collect();
                (p.to_string(), toml::Value::Array(list))
            })
            .collect(),
        ..SweepOverrides::default()
    };
    let parse = |text: &str, o: &SweepOverrides| Sweep::parse(text, "t.toml", o, scenarios.path());
    let file = sweep_file("lambda = [0.5]\nrollouts = [20]");
    // Twice on the command line, under one name or two of its names: refused, not the
    // first or the last silently.
    for set in [
        [
            ("mppi.temperature", &[1.0, 2.0][..]),
            ("mppi.temperature", &[3.0, 4.0][..]),
        ],
        [
            ("mppi.lambda", &[1.0, 2.0][..]),
            ("mppi.temperature", &[3.0, 4.0][..]),
        ],
    ] {
        let msg = parse(&file, &over(&set)).unwrap_err().to_string();
        assert!(
            msg.contains("--set") && msg.contains("twice") && msg.contains("temperature"),
            "{msg}"
        );
    }
    // Both names in the file: refused, as a scenario file refuses them.
    refused_in(
        &sweep_file("lambda = [1.0]\ntemperature = [2.0]"),
        scenarios.path(),
        "temperature is given twice",
    );
    // The command line replaces the file's list of that setting, under either name.
    for name in ["mppi.temperature", "mppi.lambda"] {
        let s = parse(&file, &over(&[(name, &[3.0, 4.0])])).unwrap();
        assert_eq!(
            s.axes[0],
            (
                sweep::Axis::mppi("temperature"),
                vec![Value::Real(3.0), Value::Real(4.0)]
            ),
            "{name}"
        );
    }
    // A plant axis of the file and the command line: one axis, the command line's values
    // (it was two columns of the same name).
    let ints = SweepOverrides {
        set: vec![(
            "plant.actuator.delay_ticks".into(),
            toml::Value::Array(vec![2.into()]),
        )],
        ..SweepOverrides::default()
    };
    let s = parse(&plant_sweep("[0, 1]"), &ints).unwrap();
    let paths: Vec<&str> = s.variant_axes.iter().map(|a| a.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "plant.actuator.delay_ticks",
            "plant.sensor.encoder_bits",
            "plant.sensor.velocity"
        ]
    );
    assert_eq!(s.variant_axes[0].values, [toml::Value::Integer(2)]);
    // A plant axis twice on the command line, or twice in the file (a dotted key beside its
    // table): refused.
    let twice = SweepOverrides {
        set: [ints.set.clone(), ints.set.clone()].concat(),
        ..SweepOverrides::default()
    };
    let msg = parse(&plant_sweep("[0, 1]"), &twice)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("--set plant.actuator.delay_ticks") && msg.contains("twice"),
        "{msg}"
    );
    refused_in(
        &plant_sweep("[0, 1]").replace(
            "[axes.plant.sensor]",
            "[axes.plant]\n\"actuator.delay_ticks\" = [3]\n[axes.plant.sensor]",
        ),
        scenarios.path(),
        "plant.actuator.delay_ticks is given twice",
    );
}

#[test]
fn a_new_grid_into_the_same_folder_leaves_no_figure_of_the_old_one() {
    let scenarios = scenario_dir();
    let dir = tempfile::tempdir().unwrap();
    let pngs = || {
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".png"))
            .collect();
        names.sort();
        names
    };
    let old = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    sweep::run(&old, &options(dir.path(), None, 2), &mut |_| {}).unwrap();
    assert_eq!(
        pngs(),
        [
            "compute_ms_mean.png",
            "max_violation_rad.png",
            "settling_final_s.png",
            "vibration_rad.png"
        ]
    );
    std::fs::write(dir.path().join("my_sketch.png"), "mine").unwrap();
    // Another grid, other plot metrics, into the same folder.
    let text = format!(
        "{}\n[plot]\nmetrics = [\"rmse_rad\"]\n",
        sweep_text("[0.3, 2.0]")
    );
    let new = load(&text, scenarios.path());
    let mut o = options(dir.path(), None, 2);
    o.fresh = true;
    let outcome = sweep::run(&new, &o, &mut |_| {}).unwrap();
    assert_eq!(pngs(), ["my_sketch.png", "rmse_rad.png"], "only ours go");
    assert!(outcome.written.iter().any(|p| p.ends_with("rmse_rad.png")));
}

#[test]
fn a_plant_sweep_runs_shards_merge_and_its_boundaries_see_the_delay() {
    let scenarios = scenario_dir();
    let s = load(&plant_sweep("[0, 3]"), scenarios.path());
    let one = tempfile::tempdir().unwrap();
    let single = sweep::run(&s, &options(one.path(), None, 2), &mut |_| {}).unwrap();
    let (header, rows) = sweep::read_csv(&single.csv).unwrap();
    let delay = header
        .iter()
        .position(|c| c == "plant.actuator.delay_ticks")
        .unwrap();
    let ctrl = header.iter().position(|c| c == "controller").unwrap();
    let cells: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[delay].as_str(), r[ctrl].as_str()))
        .collect();
    assert_eq!(cells[..2], [("0", "pd"), ("0", "mppi")]);
    // Shards merge into the same rows (the plant columns found from the header).
    let many = tempfile::tempdir().unwrap();
    let shards: Vec<PathBuf> = (1..=2)
        .map(|k| {
            sweep::run(
                &s,
                &options(many.path(), Some(Shard { k, m: 2 }), 1),
                &mut |_| {},
            )
            .unwrap()
            .csv
        })
        .collect();
    let merged = many.path().join("merged.csv");
    assert_eq!(sweep::merge(&shards, &merged).unwrap().rows, rows.len());
    assert_eq!(deterministic_rows(&merged), deterministic_rows(&single.csv));
    // One summary group per plant point and controller, and the heatmaps.
    assert_eq!(single.summary.len(), 8);
    assert!(
        one.path()
            .join("robustness_max_violation_rad.png")
            .is_file()
    );
    // Three ticks of command delay push PD's step through the limit further, and the
    // boundary table says where each controller fails.
    let bounds = sweep::boundaries(&s, &single.summary);
    assert_eq!(bounds.len(), 2);
    let violation = |controller: &str, delay: &str| {
        single
            .summary
            .iter()
            .find(|g| {
                g.controller == controller && g.variant[0].1 == delay && g.variant[1].1 == "14"
            })
            .and_then(|g| g.mean_of("max_violation_rad"))
            .unwrap()
    };
    assert!(
        violation("pd", "3") > violation("pd", "0"),
        "{} vs {}",
        violation("pd", "3"),
        violation("pd", "0")
    );
    let md = std::fs::read_to_string(one.path().join("robustness.md")).unwrap();
    assert!(
        md.contains("plant.actuator.delay_ticks \\ plant.sensor.encoder_bits"),
        "{md}"
    );
    let pd = bounds.iter().find(|b| b.controller == "PD").unwrap();
    for (cells, failure) in &pd.points {
        // PD knows no limits: at the limit below its target it fails everywhere.
        assert!(
            matches!(failure, Some(sweep::Failure::Violation(_))),
            "{cells:?}: {failure:?}"
        );
    }
}

#[test]
fn the_mapping_is_a_scenario_axis_and_other_scenario_keys_are_refused() {
    let scenarios = scenario_dir();
    let text = "name = \"m\"\nscenarios = [\"short_limit\"]\n[axes.scenario]\nmapping = [\"network\", \"exact\"]\n[axes.plant.mechanism]\npayload_kg = [0.0, 0.5]\n";
    let s = load(text, scenarios.path());
    let got: Vec<_> = s
        .scenarios
        .iter()
        .map(|sc| {
            (
                sc.scenario.mapping,
                sc.scenario.plant.spec().mechanism.payload_kg,
            )
        })
        .collect();
    use ankle_mppi::sim::scenario::MappingKind::{Exact, Network};
    // The plant axes come first (the [axes.plant] table before [axes.scenario]), the first
    // slowest.
    assert_eq!(
        got,
        [(Network, 0.0), (Exact, 0.0), (Network, 0.5), (Exact, 0.5)]
    );
    assert_eq!(
        s.columns()[8..10],
        ["plant.mechanism.payload_kg", "mapping"]
    );
    refused_in(
        &text.replace("\"exact\"]", "\"guess\"]"),
        scenarios.path(),
        "guess",
    );
    refused_in(
        &text.replace("mapping = [", "duration_s = [1.0]\nmapping = ["),
        scenarios.path(),
        "axes.scenario.duration_s",
    );
}

#[test]
fn a_second_sweep_into_the_same_folder_is_refused_while_the_first_runs() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[0.3]"), scenarios.path());
    let out = tempfile::tempdir().unwrap();
    // Another live process (pid 1 always runs) writes there.
    std::fs::write(out.path().join(ankle_mppi::report::lock::LOCK_FILE), "1\n").unwrap();
    let err = sweep::run(&s, &options(out.path(), None, 1), &mut |_| {}).unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("another ankle-mppi process (pid 1)"),
        "{text}"
    );
    assert!(!out.path().join("sweep.csv").exists(), "nothing written");
    // Once it is gone (a dead pid), the lock is taken over and the sweep runs.
    std::fs::write(
        out.path().join(ankle_mppi::report::lock::LOCK_FILE),
        "4194305\n",
    )
    .unwrap();
    sweep::run(&s, &options(out.path(), None, 1), &mut |_| {}).unwrap();
    assert!(out.path().join("sweep.csv").exists());
    assert!(
        !out.path()
            .join(ankle_mppi::report::lock::LOCK_FILE)
            .exists()
    );
}

#[test]
fn a_row_edited_by_hand_is_refused_when_merging_and_resuming() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[0.3, 1.0]"), scenarios.path());
    let dir = tempfile::tempdir().unwrap();
    let shard = sweep::run(
        &s,
        &options(dir.path(), Some(Shard { k: 1, m: 1 }), 2),
        &mut |_| {},
    )
    .unwrap()
    .csv;
    let text = std::fs::read_to_string(&shard).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let edit = |column: &str, f: &dyn Fn(&str) -> String| {
        let at = header.iter().position(|h| *h == column).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        // The last row is an MPPI point (the PD baseline runs first).
        let last = lines.len() - 1;
        let mut cells: Vec<String> = lines[last].split(',').map(String::from).collect();
        cells[at] = f(&cells[at]);
        lines[last] = cells.join(",");
        let path = dir.path().join(format!("edited-{column}.csv"));
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        path
    };
    // A setting changed (rollouts 50 -> 75) and a metric multiplied by 10.
    for path in [
        edit("rollouts", &|_| "75".into()),
        edit("rmse_rad", &|v| {
            format!("{}", v.parse::<f64>().unwrap() * 10.0)
        }),
    ] {
        let err =
            sweep::merge(std::slice::from_ref(&path), &dir.path().join("merged.csv")).unwrap_err();
        assert!(
            err.to_string().contains("does not match its check"),
            "{err}"
        );
    }
    // Resuming from an edited file is refused the same way.
    let out = tempfile::tempdir().unwrap();
    std::fs::copy(
        edit("rmse_rad", &|v| format!("{v}1")),
        out.path().join("sweep.csv"),
    )
    .unwrap();
    let err = sweep::run(&s, &options(out.path(), None, 1), &mut |_| {}).unwrap_err();
    assert!(
        format!("{err:#}").contains("does not match its check"),
        "{err:#}"
    );
    // The untouched shard merges.
    assert_eq!(
        sweep::merge(&[shard], &dir.path().join("merged.csv"))
            .unwrap()
            .rows,
        s.points().len()
    );
}

#[test]
fn a_huge_grid_is_refused_with_its_size_and_a_large_one_needs_yes() {
    let scenarios = scenario_dir();
    let list = |n: usize, f: &dyn Fn(usize) -> String| (0..n).map(f).collect::<Vec<_>>().join(", ");
    let huge = sweep_file(&format!(
        "temperature = [{}]\nrollouts = [{}]\nhorizon = [{}]\n",
        list(101, &|i| format!("{}", 0.01 * (i + 1) as f64)),
        list(100, &|i| format!("{}", i + 10)),
        list(100, &|i| format!("{}", i + 1)),
    ));
    let err = Sweep::parse(
        &huge,
        "t.toml",
        &SweepOverrides::default(),
        scenarios.path(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("this grid is 2020000 runs") && err.contains("1000000"),
        "{err}"
    );
    let large = sweep_file(&format!(
        "temperature = [{}]\nrollouts = [{}]\n",
        list(101, &|i| format!("{}", 0.01 * (i + 1) as f64)),
        list(100, &|i| format!("{}", i + 10)),
    ));
    let s = load(&large, scenarios.path());
    let out = tempfile::tempdir().unwrap();
    let err = sweep::run(&s, &options(out.path(), None, 2), &mut |_| {}).unwrap_err();
    let text = format!("{err:#}");
    assert!(
        text.contains("runs, about") && text.contains("pass --yes"),
        "{text}"
    );
    assert!(!out.path().join("sweep.csv").exists());
}

#[test]
fn a_point_whose_simulation_diverges_is_recorded_as_such_and_the_sweep_goes_on() {
    let scenarios = scenario_dir();
    let s = load(&sweep_text("[0.3]"), scenarios.path());
    let dir = tempfile::tempdir().unwrap();
    // A model whose timestep is 100 times too large: every point diverges.
    let bad = dir.path().join("bad.xml");
    std::fs::write(
        &bad,
        ankle_mppi::plant::BUNDLED_MODEL_XML.replace("timestep=\"0.001\"", "timestep=\"0.1\""),
    )
    .unwrap();
    let mut o = options(&dir.path().join("out"), None, 1);
    o.model = bad;
    let outcome = sweep::run(&s, &o, &mut |_| {}).unwrap();
    assert_eq!(outcome.ran, s.points().len());
    let (header, rows) = sweep::read_csv(&outcome.csv).unwrap();
    let status = header.iter().position(|h| h == "status").unwrap();
    let rmse = header.iter().position(|h| h == "rmse_rad").unwrap();
    for row in &rows {
        assert!(row[status].starts_with("diverged: "), "{}", row[status]);
        assert!(row[status].contains("tick"), "{}", row[status]);
        assert_eq!(row[rmse], "", "no number for a run that gave no result");
    }
    // The summary over seeds counts them, so a robustness table says "diverged".
    assert!(!outcome.summary.is_empty());
    assert!(outcome.summary.iter().all(|g| g.diverged == g.seeds));
    // A good model: every status is ok.
    let good = sweep::run(&s, &options(&dir.path().join("good"), None, 1), &mut |_| {}).unwrap();
    assert!(good.summary.iter().all(|g| g.diverged == 0));
    let (header, rows) = sweep::read_csv(&good.csv).unwrap();
    let status = header.iter().position(|h| h == "status").unwrap();
    assert!(rows.iter().all(|r| r[status] == "ok"));
}
