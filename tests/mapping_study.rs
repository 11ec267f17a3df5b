//! The mapping study: its committed networks are what the training procedure makes, and a
//! short run on one small network writes every output and refuses foreign inputs first.

use std::path::{Path, PathBuf};

use ankle_mppi::mapping::dataset;
use ankle_mppi::mapping::network::{DEFAULT_WEIGHTS, MappingNetwork};
use ankle_mppi::mapping::train;
use ankle_mppi::study::mapping_study::{self, NetworkSpec, StudyOptions, TimingSettings};
use ankle_mppi::study::paths::Paths;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn study_file(name: &str) -> PathBuf {
    root()
        .join(mapping_study::STUDY_WEIGHTS_DIR)
        .join(format!("{name}.json"))
}

fn smallest() -> NetworkSpec {
    NetworkSpec::parse("2-16-8-2-relu").unwrap()
}

/// The FMA kernels give other last bits than plain multiply-add (module docs of the
/// network), so bit-identical retraining is only expected where the committed files were
/// made: a CPU with AVX2 and FMA.
fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

#[test]
fn retraining_the_smallest_network_reproduces_its_committed_file() {
    let spec = smallest();
    let committed = MappingNetwork::load(study_file(&spec.name())).unwrap();
    let rows = dataset::read_csv(&root().join(dataset::DEFAULT_DATASET)).unwrap();
    let (network, _) = train::train(
        &dataset::samples(&rows),
        &spec.train_settings(),
        &mut |_| {},
    )
    .unwrap();
    if has_fma() {
        assert_eq!(network.weights().layers, committed.weights().layers);
        assert_eq!(network.weights().input_mean, committed.weights().input_mean);
        assert_eq!(
            network.metadata().validation_rmse,
            committed.metadata().validation_rmse
        );
    } else {
        // Other rounding, the same procedure: the same accuracy to within a few per cent.
        for k in 0..2 {
            let (a, b) = (
                network.metadata().validation_rmse[k],
                committed.metadata().validation_rmse[k],
            );
            assert!((a / b - 1.0).abs() < 0.1, "{a} vs {b}");
        }
    }
}

#[test]
fn the_studys_paper_network_is_the_committed_default() {
    // The study's procedure is the committed network's: its 2-32-16-2 ReLU is that file.
    let study = MappingNetwork::load(study_file("2-32-16-2-relu")).unwrap();
    let default = MappingNetwork::load(root().join(DEFAULT_WEIGHTS)).unwrap();
    if has_fma() {
        assert_eq!(study.weights().layers, default.weights().layers);
    }
    assert_eq!(study.metadata().samples, default.metadata().samples);
}

fn paths(results: &Path) -> Paths {
    Paths {
        model: root().join(ankle_mppi::plant::DEFAULT_MODEL),
        weights: root().join(DEFAULT_WEIGHTS),
        scenarios: root().join("scenarios"),
        results: results.to_path_buf(),
    }
}

fn quick(weights_dir: PathBuf, networks: Vec<NetworkSpec>) -> StudyOptions {
    StudyOptions {
        networks,
        weights_dir,
        dataset: root().join(dataset::DEFAULT_DATASET),
        train: false,
        timing: TimingSettings {
            min_ticks: 50,
            tick_seconds: 0.05,
            repeats: 1,
        },
    }
}

#[test]
fn a_short_study_of_one_network_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let opts = quick(
        root().join(mapping_study::STUDY_WEIGHTS_DIR),
        vec![smallest()],
    );
    let (study, timing) = mapping_study::run(&paths(dir.path()), &opts, &mut |_| {}).unwrap();
    assert_eq!(study.rows.len(), 1);
    let row = &study.rows[0];
    assert_eq!(row.name, "2-16-8-2-relu");
    assert_eq!(row.multiply_adds, 2 * 16 + 16 * 8 + 8 * 2);
    assert_eq!(row.parameters, row.multiply_adds + 16 + 8 + 2);
    // A trained network: the paper's Sec. IV-A bounds on Fig. 3, and a Jacobian within a
    // few per cent of the exact one's entries (which are of order 1).
    assert!(row.fig3.pos_rmse_rad < 0.0036, "{:?}", row.fig3);
    assert!(
        row.jacobian_rms > 0.0 && row.jacobian_rms < 0.05,
        "{}",
        row.jacobian_rms
    );
    // MPPI with it reaches the step and keeps the limit's violation small.
    assert!(row.step.steady_state_error_rad < 0.02, "{:?}", row.step);
    assert!(
        row.limit_below.max_violation_rad < 0.05,
        "{:?}",
        row.limit_below
    );
    let knee = study.knee_by_multiply_adds.as_ref().unwrap();
    assert_eq!(knee.knee, row.label);
    assert!(timing.networks[0].tick_median_us > 0.0);
    assert!(timing.networks[0].batch_f32_ns_per_point > 0.0);

    let out = mapping_study::out_dir(dir.path());
    for file in [
        "metrics.json",
        "metrics.csv",
        "timing.json",
        "timing.csv",
        "timing.md",
        "compute_ms_accuracy.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2);
    assert!(
        csv.lines()
            .nth(1)
            .unwrap()
            .starts_with("2-16-8-2-relu,relu,false,")
    );
    let md = mapping_study::markdown(&study);
    assert!(md.contains("| 2-16-8-2 ReLU |"), "{md}");
    assert!(md.contains("was not in this run"), "{md}");
}

#[test]
fn foreign_or_missing_networks_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("weights");
    std::fs::create_dir_all(&weights).unwrap();
    let results = dir.path().join("results");
    let earlier = mapping_study::out_dir(&results);
    std::fs::create_dir_all(&earlier).unwrap();
    std::fs::write(earlier.join("metrics.json"), "{}\n").unwrap();

    // Missing file: named, with the way to make it.
    let opts = quick(weights.clone(), vec![smallest()]);
    let error = format!(
        "{:#}",
        mapping_study::run(&paths(&results), &opts, &mut |_| {}).unwrap_err()
    );
    assert!(
        error.contains("2-16-8-2-relu") && error.contains("--train"),
        "{error}"
    );

    // The right shape but other training settings in its metadata: not the study's.
    let mut text = std::fs::read_to_string(study_file("2-16-8-2-relu")).unwrap();
    text = text.replacen("\"max_epochs\": 1000", "\"max_epochs\": 999", 1);
    let file = weights.join("2-16-8-2-relu.json");
    std::fs::write(&file, &text).unwrap();
    let error = format!(
        "{:#}",
        mapping_study::run(&paths(&results), &opts, &mut |_| {}).unwrap_err()
    );
    assert!(
        error.contains("not trained by the study's procedure"),
        "{error}"
    );
    assert!(error.contains("2-16-8-2-relu.json"), "{error}");

    // A file of another network under this name.
    std::fs::copy(study_file("2-32-16-2-relu"), &file).unwrap();
    let error = format!(
        "{:#}",
        mapping_study::run(&paths(&results), &opts, &mut |_| {}).unwrap_err()
    );
    assert!(error.contains("not 2-16-8-2 ReLU"), "{error}");

    // Nothing was written over the earlier results.
    assert_eq!(
        std::fs::read_to_string(earlier.join("metrics.json")).unwrap(),
        "{}\n"
    );
    assert_eq!(std::fs::read_dir(&earlier).unwrap().count(), 1);
}
