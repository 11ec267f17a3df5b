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
use ankle_mppi::plant::spec::PlantSpec;
use ankle_mppi::plant::table::PlantTable;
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
