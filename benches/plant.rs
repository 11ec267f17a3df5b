//! One MuJoCo step of the ankle model, and one whole 10 s closed-loop episode at 1 kHz (MPPI at
//! the paper's setting with the committed network, the step reference of Fig. 4) as fast as the
//! machine goes. Run with `cargo bench --bench plant`; report the machine with the numbers.

use std::hint::black_box;
use std::time::Duration;

use ankle_mppi::control::kind::BuildContext;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::robot::Robot;
use ankle_mppi::plant::{DEFAULT_MODEL, Plant};
use ankle_mppi::sim::episode::{Episode, Pacing, run_episode};
use ankle_mppi::sim::experiment::load_mapping;
use ankle_mppi::sim::scenario::{MappingKind, Scenario};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector2;

fn step(c: &mut Criterion) {
    let mut plant = Plant::load(DEFAULT_MODEL).unwrap();
    plant.set_torque(Vector2::new(1.0, -1.0));
    let mut k = 0;
    c.bench_function("mujoco_step", |b| {
        b.iter(|| {
            // Back to rest now and then, so the foot never runs into its stops.
            k += 1;
            if k % 2000 == 0 {
                plant.reset();
                plant.set_torque(Vector2::new(1.0, -1.0));
            }
            plant.step().unwrap();
        })
    });
}

fn episode(c: &mut Criterion) {
    let (mut scenario, reference) = Scenario::load("scenarios/step.toml").unwrap();
    scenario.duration_s = 10.0;
    let spec = scenario.controllers.remove(0);
    assert_eq!(spec.name, "mppi", "the step scenario lists MPPI first");
    let mut plant = Plant::load(DEFAULT_MODEL).unwrap();
    let geometry = AnkleGeometry::from_model(plant.model()).unwrap();
    let mapping = load_mapping(MappingKind::Network, None, &geometry).unwrap();
    let ctx = BuildContext {
        mapping,
        seed: scenario.seed,
        enforce_deadline: false,
    };
    let mut group = c.benchmark_group("episode");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    group.bench_function("mppi_10s_1kHz", |b| {
        b.iter(|| {
            let mut mppi = spec.build(&ctx).unwrap();
            let episode = Episode {
                reference: &reference,
                limits: scenario.limits.as_ref(),
                duration_s: scenario.duration_s,
                pacing: Pacing::AsFastAsPossible,
            };
            black_box(
                run_episode(
                    &mut plant,
                    &mut Robot::ideal(),
                    mppi.as_mut(),
                    &spec.name,
                    &episode,
                )
                .unwrap(),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, step, episode);
criterion_main!(benches);
