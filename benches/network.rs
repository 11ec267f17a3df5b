//! Inference cost of the mapping network (paper Sec. IV-A reports 0.00186 ms per inference).
//!
//! A network of the paper's architecture [2, 32, 16, 2] with He-random weights: the cost does
//! not depend on the values, only on the shape. `forward_batch` on 600 points is one MPPI
//! control tick (N x T = 200 x 3); 60,000 points shows the per-point cost without call
//! overhead. Run with `cargo bench --bench network`.
//!
//! Measured on a shared 2-core Intel Xeon VM (AVX-512 capable: the batch path runs its
//! AVX-512 kernel, the single-point path AVX2+FMA), other jobs running (load ~1.7), criterion
//! estimates: `forward` 75-97 ns, `forward_with_jacobian` 162-218 ns, `forward_batch` 14.5 us
//! for 600 points and 1.44 ms for 60,000 (24 ns per point). The paper reports 1.86 us per
//! inference.

use std::hint::black_box;

use ankle_mppi::mapping::network::{LayerWeights, MappingNetwork, Metadata, NetworkWeights};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

fn paper_network() -> MappingNetwork {
    let architecture = [2, 32, 16, 2];
    let mut rng = Pcg64::seed_from_u64(1);
    let layers = architecture
        .windows(2)
        .map(|pair| {
            let scale = (2.0 / pair[0] as f64).sqrt();
            let mut draw = || {
                let unit: f64 = StandardNormal.sample(&mut rng);
                scale * unit
            };
            LayerWeights {
                weight: (0..pair[1])
                    .map(|_| (0..pair[0]).map(|_| draw()).collect())
                    .collect(),
                bias: (0..pair[1]).map(|_| 0.1 * draw()).collect(),
            }
        })
        .collect();
    MappingNetwork::new(NetworkWeights {
        architecture: architecture.to_vec(),
        activation: "relu".to_owned(),
        input_mean: vec![-0.1, -0.1],
        input_std: vec![0.45, 0.45],
        output_mean: vec![-0.17, 0.0],
        output_std: vec![0.35, 0.2],
        layers,
        metadata: Metadata::default(),
    })
    .expect("valid benchmark network")
}

fn inputs(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Pcg64::seed_from_u64(2);
    (0..n)
        .map(|_| (rng.random_range(-0.9..0.7), rng.random_range(-0.9..0.7)))
        .unzip()
}

fn single(c: &mut Criterion) {
    let net = paper_network();
    let psi = Vector2::new(0.21, -0.34);
    c.bench_function("forward", |b| b.iter(|| net.forward(black_box(psi))));
    c.bench_function("forward_with_jacobian", |b| {
        b.iter(|| net.forward_with_jacobian(black_box(psi)))
    });
}

/// A batch method of the network: left, right in; pitch, roll out.
type BatchFn = fn(&MappingNetwork, &[f64], &[f64], &mut [f64], &mut [f64]);

fn batch(c: &mut Criterion) {
    let net = paper_network();
    // f64, and the rollouts' f32 (the fused kernel on AVX-512 or AVX2).
    let methods: [(&str, BatchFn); 2] = [
        ("forward_batch", MappingNetwork::forward_batch),
        ("forward_batch_f32", MappingNetwork::forward_batch_f32),
    ];
    for (name, method) in methods {
        let mut group = c.benchmark_group(name);
        for n in [600, 60_000] {
            let (left, right) = inputs(n);
            let (mut pitch, mut roll) = (vec![0.0; n], vec![0.0; n]);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
                b.iter(|| {
                    method(
                        &net,
                        black_box(&left),
                        black_box(&right),
                        &mut pitch,
                        &mut roll,
                    );
                    black_box((&pitch, &roll));
                })
            });
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    // Criterion's plots need a font that the project's plotters build leaves out.
    config = Criterion::default().without_plots();
    targets = single, batch
}
criterion_main!(benches);
