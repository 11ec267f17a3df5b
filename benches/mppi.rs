//! One MPPI control tick (Algorithm 1) with a toy linear mapping q = A psi, so the numbers are
//! the controller's own cost; the network mapping adds its ~N * T inferences on top.
//!
//! `paper` is the paper's setting (N = 200, T = 3, its 0.85 ms deadline); `grid` varies the
//! rollouts N and the horizon T with the deadline off, so every rollout is evaluated.
//! Run with `cargo bench --bench mppi`; report the machine with the numbers.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use ankle_mppi::controller::{Controller, JointLimits, JointReference, Measurement};
use ankle_mppi::mapping::{Mapping, OutsideWorkspace};
use ankle_mppi::mppi::{Mppi, MppiSettings};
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

fn measurement() -> Measurement {
    Measurement {
        psi: Vector2::new(0.05, -0.02),
        psi_dot: Vector2::new(0.3, 0.1),
    }
}

const REFERENCE: JointReference = JointReference {
    q: Vector2::new(0.2, 0.1),
    q_dot: Vector2::new(0.0, 0.0),
};

fn paper(c: &mut Criterion) {
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.3, 0.3)).unwrap();
    let mut mppi = Mppi::new(MppiSettings::default(), Arc::new(Linear)).unwrap();
    let m = measurement();
    mppi.reset(&m);
    c.bench_function("mppi_tick_paper_N200_T3", |b| {
        b.iter(|| black_box(mppi.tick(black_box(&m), &REFERENCE, Some(&limits))))
    });
}

fn grid(c: &mut Criterion) {
    let limits = JointLimits::new(Vector2::new(-0.3, -0.3), Vector2::new(0.3, 0.3)).unwrap();
    let mut group = c.benchmark_group("mppi_tick");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for rollouts in [50, 200, 1000, 5000] {
        for horizon in [1, 3, 10] {
            let settings = MppiSettings {
                rollouts,
                horizon,
                deadline_s: f64::INFINITY,
                ..MppiSettings::default()
            };
            let mut mppi = Mppi::new(settings, Arc::new(Linear)).unwrap();
            let m = measurement();
            mppi.reset(&m);
            group.throughput(Throughput::Elements((rollouts * horizon) as u64));
            group.bench_with_input(
                BenchmarkId::new(format!("T{horizon}"), rollouts),
                &(),
                |b, _| b.iter(|| black_box(mppi.tick(black_box(&m), &REFERENCE, Some(&limits)))),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, paper, grid);
criterion_main!(benches);
