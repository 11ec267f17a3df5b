//! One MuJoCo step of the ankle model, and one whole 10 s closed-loop episode at 1 kHz (MPPI at
//! the paper's setting with the committed network, and PD, on the step reference of Fig. 4) as
//! fast as the machine goes, on the ideal plant and under the hardware profile. Run with `cargo bench --bench plant`; report the machine with the numbers.

use std::hint::black_box;
use std::time::Duration;

use ankle_mppi::control::kind::BuildContext;
use ankle_mppi::plant::kinematics::AnkleGeometry;
use ankle_mppi::plant::profile::PlantTable;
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
    let nominal = Plant::load(DEFAULT_MODEL).unwrap();
    let geometry = AnkleGeometry::from_model(nominal.model()).unwrap();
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
    // Each controller of the step scenario (MPPI, PD) on the ideal plant and under the
    // hardware profile (its MuJoCo variant: backlash hinges, friction, payload, torque
    // bandwidth; and the robot's sensor and actuator stages).
    for profile in ["ideal", "hardware"] {
        let table = PlantTable::profile(profile).unwrap();
        let spec = table.spec();
        let mut plant = nominal.variant(spec).unwrap();
        let mut robot = plant.robot(spec, scenario.seed).unwrap();
        for controller in &scenario.controllers {
            group.bench_function(format!("{}_10s_1kHz_{profile}", controller.name), |b| {
                b.iter(|| {
                    let mut c = controller.build(&ctx).unwrap();
                    let episode = Episode {
                        reference: &reference,
                        limits: scenario.limits.as_ref(),
                        duration_s: scenario.duration_s,
                        pacing: Pacing::AsFastAsPossible,
                    };
                    black_box(
                        run_episode(
                            &mut plant,
                            &mut robot,
                            c.as_mut(),
                            &controller.name,
                            &episode,
                        )
                        .unwrap(),
                    )
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, step, episode);
criterion_main!(benches);
