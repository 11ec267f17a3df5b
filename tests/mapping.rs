//! The mapping network against the exact kinematics and the simulator's data.

use std::path::Path;

use ankle_mppi::mapping::Mapping;
use ankle_mppi::mapping::dataset;
use ankle_mppi::mapping::exact::ExactMapping;
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::mapping::train::{self, TrainSettings};
use ankle_mppi::plant::Plant;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn exact() -> ExactMapping {
    let plant = Plant::load(root().join(ankle_mppi::plant::DEFAULT_MODEL)).unwrap();
    ExactMapping::new(AnkleGeometry::from_model(plant.model()).unwrap())
}

/// Random reachable actuator pairs: joint angles drawn inside the joint range (5 mrad in from
/// the stops, as the dataset), mapped through the exact inverse map. None is a grid point of
/// the training sweep.
fn random_pairs(n: usize, seed: u64) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let exact = exact();
    let g = exact.geometry();
    let m = dataset::DatasetSettings::default().margin_rad;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let q = Vector2::new(
                rng.random_range(g.joint_range[0][0] + m..g.joint_range[0][1] - m),
                rng.random_range(g.joint_range[1][0] + m..g.joint_range[1][1] - m),
            );
            (g.inverse(q).unwrap(), q)
        })
        .collect()
}

/// RMSE over both joints and the largest error of a network on (psi, q) pairs.
fn errors(network: &MappingNetwork, pairs: &[(Vector2<f64>, Vector2<f64>)]) -> (f64, f64) {
    let (mut sum, mut max) = (0.0_f64, 0.0_f64);
    for (psi, q) in pairs {
        let e = network.forward(*psi) - q;
        sum += e.norm_squared();
        max = max.max(e.abs().max());
    }
    ((sum / (2 * pairs.len()) as f64).sqrt(), max)
}

#[test]
fn committed_network_meets_the_papers_accuracy() {
    let network =
        MappingNetwork::load(root().join(ankle_mppi::sim::experiment::DEFAULT_WEIGHTS)).unwrap();
    assert_eq!(network.architecture(), &[2, 32, 16, 2]);
    let (rmse, max) = errors(&network, &random_pairs(5000, 11));
    println!("committed network on 5000 random poses: RMSE {rmse:.2e} rad, max {max:.2e} rad");
    // The paper: RMSE 0.0036 rad, max 0.0128 rad.
    assert!(rmse < 0.0036 && max < 0.0128);
    // Our aim: under 1 mrad RMSE with the same architecture.
    assert!(rmse < 0.001);
}

#[test]
fn network_jacobian_is_close_to_the_exact_one() {
    let network =
        MappingNetwork::load(root().join(ankle_mppi::sim::experiment::DEFAULT_WEIGHTS)).unwrap();
    let exact = exact();
    let pairs = random_pairs(2000, 12);
    let mut sum = 0.0;
    for (psi, _) in &pairs {
        let (_, jn) = network.forward_with_jacobian(*psi);
        let (_, je) = exact.joint_and_jacobian(*psi).unwrap();
        sum += ((jn - je).norm() / je.norm()).powi(2);
    }
    let rel = (sum / pairs.len() as f64).sqrt();
    println!("network Jacobian vs exact: RMS relative error {rel:.3}");
    // A ReLU network's Jacobian is piecewise constant: it cannot match the exact one
    // everywhere, but must track it (entries ~0.6-1.0) to within a few percent on average.
    assert!(rel < 0.05);
}

#[test]
fn training_on_the_simulator_dataset_meets_the_papers_accuracy_on_held_out_data() {
    let rows = dataset::read_csv(&root().join(dataset::DEFAULT_DATASET)).unwrap();
    assert!(
        rows.len() >= 10_000,
        "the sweep covers the workspace densely"
    );
    let samples = dataset::samples(&rows);
    // A short schedule keeps the test quick; the committed weights use the full one.
    let settings = TrainSettings {
        max_epochs: 60,
        seed: 5,
        ..TrainSettings::default()
    };
    let (network, report) = train::train(&samples, &settings, &mut |_| {}).unwrap();
    let (rmse, max) = errors(&network, &random_pairs(3000, 13));
    println!("60-epoch network: held-out RMSE {rmse:.2e} rad, max {max:.2e}; report {report:?}");
    assert!(rmse < 0.0036 && max < 0.0128);
    assert!(report.validation_rmse.iter().all(|&r| r < 0.0036));
}
