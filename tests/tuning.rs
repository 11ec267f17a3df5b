//! The gain searches of `src/study/tuning.rs` on a plant profile: on the hardware robot they
//! refuse the ideal plant's stiff gains and return admissible ones (small grids, so the test
//! stays cheap; `reproduce` runs the full ones).

use std::path::Path;
use std::sync::Arc;

use ankle_mppi::control::kind::BuildContext;
use ankle_mppi::control::registry::ControllerSpec;
use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::profile::PlantTable;
use ankle_mppi::plant::spec::PlantSpec;
use ankle_mppi::study::tuning::{self, MAX_SATURATED_FRACTION, TrialResult};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn plant() -> Plant {
    Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).expect("the bundled model loads")
}

fn network() -> Arc<dyn Mapping> {
    Arc::new(MappingNetwork::load(root().join("assets/mapping_nn.json")).expect("weights load"))
}

fn hardware() -> PlantSpec {
    PlantTable::profile("hardware").unwrap().spec().clone()
}

fn trial(trials: &[TrialResult], kp: f64, kd: f64) -> &TrialResult {
    trials
        .iter()
        .find(|t| t.kp[0] == kp && t.kd[0] == kd)
        .unwrap_or_else(|| panic!("no trial kp {kp} kd {kd}"))
}

#[test]
fn the_pd_search_on_the_hardware_robot_refuses_the_stiff_ideal_gains() {
    let (kp, kd) = ([300.0, 1500.0], [4.0, 16.0]);
    let hw = tuning::tune_pd_over(&mut plant(), network(), &hardware(), 1, &kp, &kd).unwrap();
    // Three passes over the 2 x 2 grid.
    assert_eq!(hw.trials.len(), 12);
    // The ideal plant's stiffness saturates the hardware robot's motors.
    let stiff = trial(&hw.trials, 1500.0, 16.0);
    assert!(!stiff.admissible, "{stiff:?}");
    assert!(stiff.saturated_fraction > MAX_SATURATED_FRACTION);
    // What it picks is admissible and one of the grid's.
    assert!(hw.best_iae_rad_s.is_finite());
    assert_eq!(hw.best.kp, [300.0, 300.0]);
    assert_eq!(hw.best.kd, [4.0, 4.0]);
    let best = trial(&hw.trials, 300.0, 4.0);
    assert!(
        best.admissible && best.iae_rad_s == hw.best_iae_rad_s,
        "{best:?}"
    );

    // On the ideal plant the same stiff gains are admissible and win.
    let ideal =
        tuning::tune_pd_over(&mut plant(), network(), &PlantSpec::default(), 1, &kp, &kd).unwrap();
    assert!(trial(&ideal.trials, 1500.0, 16.0).admissible);
    assert_eq!(ideal.best.kp, [1500.0, 1500.0]);
    assert!(ideal.best_iae_rad_s < hw.best_iae_rad_s);
}

#[test]
fn the_mppi_actuator_gain_search_on_the_hardware_robot_returns_admissible_gains() {
    let spec = ControllerSpec::default_of("mppi");
    let ctx = BuildContext {
        mapping: network(),
        seed: 1,
        enforce_deadline: false,
    };
    let hw = tuning::tune_mppi_over(
        &mut plant(),
        &spec,
        &ctx,
        &hardware(),
        1,
        &[200.0, 2000.0],
        &[6.0, 20.0],
    )
    .unwrap();
    assert_eq!(hw.trials.len(), 4);
    assert!(hw.trials.iter().all(|t| t.pass == "common"));
    // MPPI's default actuator gains (2000, 20) saturate this robot's motors.
    let stiff = trial(&hw.trials, 2000.0, 20.0);
    assert!(!stiff.admissible, "{stiff:?}");
    assert_eq!((hw.kp, hw.kd), (200.0, 6.0));
    assert!(trial(&hw.trials, 200.0, 6.0).admissible);
    assert!(hw.best_iae_rad_s.is_finite());
}

fn tune(out: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ankle-mppi"))
        .arg("tune")
        .args(args)
        .arg("--out")
        .arg(out)
        .current_dir(root())
        .output()
        .expect("the binary runs")
}

fn rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .skip(1)
        .map(String::from)
        .collect()
}

/// The one protocol of `src/study/protocol.rs`: the same budget for every controller, the same
/// trials from the same seed, and the chosen settings are the admissible trial with the least
/// IAE (one generation, so the test stays cheap).
#[test]
fn the_tuning_protocol_gives_every_controller_the_same_budget_and_the_same_trials_again() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let args = [
        "--controllers",
        "pd_clip,mppi",
        "--profiles",
        "ideal",
        "--budget",
        "10",
        "--jobs",
        "2",
    ];
    let out = tune(&a, &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for c in ["pd_clip", "mppi"] {
        let trials = rows(&a.join("ideal").join(c).join("trials.csv"));
        assert_eq!(trials.len(), 10, "{c}: the budget, exactly");
        assert!(trials[0].starts_with("0,0,"), "{c}: the start is trial 0");
        let best = std::fs::read_to_string(a.join("ideal").join(c).join("best.toml")).unwrap();
        let table: toml::Table = toml::from_str(&best).expect("best.toml is TOML");
        let spec = ControllerSpec::from_table(
            table["controller"].as_array().unwrap()[0]
                .as_table()
                .unwrap()
                .clone(),
        );
        assert!(
            spec.is_ok(),
            "{c}: best.toml is a controller table: {:?}",
            spec.err()
        );
        // The chosen trial: admissible with the least IAE, as the header line says.
        let header = best.lines().next().unwrap();
        let admissible: Vec<(usize, f64)> = trials
            .iter()
            .map(|r| r.split(',').collect::<Vec<_>>())
            .filter(|f| f.contains(&"true"))
            .map(|f| (f[0].parse().unwrap(), f[f.len() - 8].parse().unwrap()))
            .collect();
        if let Some(&(i, _)) = admissible.iter().min_by(|x, y| x.1.total_cmp(&y.1)) {
            assert!(header.contains(&format!("trial {i},")), "{c}: {header}");
        } else {
            assert!(header.contains("no trial admissible"), "{c}: {header}");
        }
    }
    assert!(a.join("ideal").join("pareto.png").is_file());
    assert!(
        std::fs::read_to_string(a.join("summary.md"))
            .unwrap()
            .contains("| ideal | mppi | 10 |")
    );
    let out = tune(&b, &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for c in ["pd_clip", "mppi"] {
        let f = |root: &Path| std::fs::read(root.join("ideal").join(c).join("trials.csv")).unwrap();
        assert_eq!(f(&a), f(&b), "{c}: the same seed gives the same trials");
    }
}

#[test]
fn the_tuning_protocol_refuses_bad_input_before_any_trial() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (&["--controllers", "pd,nope"][..], "no controller 'nope'"),
        (&["--profiles", "ideal,moon"][..], "unknown profile 'moon'"),
        (&["--budget", "12"][..], "--budget 12"),
        (&["--jobs", "0"][..], "--jobs 0"),
    ] {
        let out = tune(dir.path(), args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("tune ideal"),
            "{args:?}: work started: {stderr}"
        );
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written"
    );
}
