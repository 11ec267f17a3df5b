//! One MPPI control tick (Algorithm 1) with a toy linear mapping q = A psi, so the numbers are
//! the controller's own cost; the network mapping adds its ~N * T inferences on top.
//!
//! `paper` is the paper's setting (N = 200, T = 3, its 0.85 ms deadline), with the toy map and
//! with the committed network (and with independent draws, and the velocity feedforward against
//! a moving reference); `grid` varies the rollouts N (50 ... 20,000) and the horizon T
//! (1 ... 20) with the network and the deadline off, so every rollout is evaluated; `threads`
//! compares one thread with two at T = 3. `ankle-mppi bench` measures the same ticks (and
//! writes the CPU model beside them). Run with `cargo bench --bench mppi`; report the machine
//! with the numbers.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use ankle_mppi::control::mppi::{Mppi, MppiSettings, Sampling};
use ankle_mppi::control::{Controller, JointReference};
use ankle_mppi::mapping::network::MappingNetwork;
use ankle_mppi::mapping::{Mapping, OutsideWorkspace};
use ankle_mppi::study::bench::{grid_settings, tick_inputs};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::{Matrix2, Vector2};

struct Linear;

const A: Matrix2<f64> = Matrix2::new(0.5, 0.5, 0.7, -0.7);

impl Mapping for Linear {
    fn name(&self) -> &str {
        "linear"
    }
    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        Ok(A * psi)
    }
    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        Ok((A * psi, A))
    }
}

fn paper(c: &mut Criterion) {
    let (m, reference, limits) = tick_inputs();
    let mut mppi = Mppi::new(MppiSettings::default(), Arc::new(Linear)).unwrap();
    mppi.reset(&m);
    c.bench_function("mppi_tick_paper_N200_T3", |b| {
        b.iter(|| black_box(mppi.tick(black_box(&m), &reference, Some(&limits))))
    });
    let mut mppi = Mppi::new(MppiSettings::default(), network()).unwrap();
    mppi.reset(&m);
    c.bench_function("mppi_tick_paper_N200_T3_network", |b| {
        b.iter(|| black_box(mppi.tick(black_box(&m), &reference, Some(&limits))))
    });
    // The actuator-loop rollouts (T 10 x 2 ms, a 20 ms horizon).
    let mut mppi = Mppi::new(ankle_mppi::study::bench::actuator_setting(), network()).unwrap();
    mppi.reset(&m);
    c.bench_function("mppi_tick_actuator_N200_T10x2ms_network", |b| {
        b.iter(|| black_box(mppi.tick(black_box(&m), &reference, Some(&limits))))
    });
    // The variants: independent draws (twice the normals of mirrored pairs), and the velocity
    // feedforward against a moving reference (one Jacobian per tick).
    let variants = [
        (
            "mppi_tick_paper_N200_T3_network_independent",
            MppiSettings {
                sampling: Sampling::Independent,
                ..MppiSettings::default()
            },
        ),
        (
            "mppi_tick_paper_N200_T3_network_feedforward",
            MppiSettings {
                velocity_feedforward: true,
                ..MppiSettings::default()
            },
        ),
    ];
    let moving = JointReference {
        q_dot: Vector2::new(0.4, -0.2),
        ..reference
    };
    for (name, settings) in variants {
        let mut mppi = Mppi::new(settings, network()).unwrap();
        mppi.reset(&m);
        c.bench_function(name, |b| {
            b.iter(|| black_box(mppi.tick(black_box(&m), &moving, Some(&limits))))
        });
    }
}

/// The committed network with the rollouts' batch precision the experiments use.
fn network() -> Arc<dyn Mapping> {
    Arc::new(
        MappingNetwork::load("assets/mapping_nn.json")
            .expect("the committed weights")
            .with_batch_precision(ankle_mppi::mapping::network::MPPI_BATCH_PRECISION),
    )
}

fn threads(c: &mut Criterion) {
    let (m, reference, limits) = tick_inputs();
    let mut group = c.benchmark_group("mppi_tick_threads_T3");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for rollouts in [200, 1000, 2000, 5000, 20_000] {
        for threads in [1, 2] {
            let mut mppi = Mppi::new(grid_settings(rollouts, 3, threads), network()).unwrap();
            mppi.reset(&m);
            group.bench_with_input(
                BenchmarkId::new(format!("threads{threads}"), rollouts),
                &(),
                |b, _| b.iter(|| black_box(mppi.tick(black_box(&m), &reference, Some(&limits)))),
            );
        }
    }
    group.finish();
}

fn grid(c: &mut Criterion) {
    let (m, reference, limits) = tick_inputs();
    let mut group = c.benchmark_group("mppi_tick");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for rollouts in [50, 200, 1000, 5000, 20_000] {
        for horizon in [1, 3, 10, 20] {
            let mut mppi = Mppi::new(grid_settings(rollouts, horizon, 1), network()).unwrap();
            mppi.reset(&m);
            group.throughput(Throughput::Elements((rollouts * horizon) as u64));
            group.bench_with_input(
                BenchmarkId::new(format!("T{horizon}"), rollouts),
                &(),
                |b, _| b.iter(|| black_box(mppi.tick(black_box(&m), &reference, Some(&limits)))),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, paper, grid, threads);
criterion_main!(benches);
