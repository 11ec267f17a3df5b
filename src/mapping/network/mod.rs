//! The actuator-to-joint mapping network of the paper's Sec. III-B: a ReLU (or tanh)
//! multilayer perceptron q = f(psi), with the analytic input-output Jacobian of Sec. IV-A
//! (Eqs. 7-8).
//!
//! # Equations
//!
//! With psi = (motor_left, motor_right) and q = (ankle_pitch, ankle_roll), all in radians,
//! and L layers (architecture `[2, n_1, ..., n_{L-1}, 2]`, the paper's is `[2, 32, 16, 2]`):
//!
//! ```text
//! x   = (psi - input_mean) / input_std                      (elementwise)
//! h_0 = x
//! z_l = W_l h_{l-1} + b_l,   h_l = sigma(z_l)               l = 1 .. L-1   (Eq. 7)
//! y   = W_L h_{L-1} + b_L                                   (linear output layer)
//! q   = y * output_std + output_mean                        (elementwise)
//! ```
//!
//! with sigma the file's `activation`: the paper's `relu(z) = max(z, 0)` or the smooth
//! `tanh(z)` (see `activation` for why tanh and how it is computed). The Jacobian
//! J = dq/dpsi follows by the chain rule (Eq. 8, dz/dx = W):
//!
//! ```text
//! J = diag(output_std) W_L D_{L-1} W_{L-1} ... D_1 W_1 diag(1 / input_std),
//! D_l = diag([z_l > 0])  (ReLU),   D_l = diag(1 - h_l^2)  (tanh)
//! ```
//!
//! with rows (pitch, roll) and columns (left, right). At z = 0 the ReLU derivative is taken as
//! 0, as PyTorch does; the tanh Jacobian is continuous.
//!
//! The normalisation is folded into the first and last layers when a network is built
//! (`W_1' = W_1 diag(1/input_std)`, `b_1' = b_1 - W_1' input_mean`, likewise for the output),
//! so evaluation touches only the layers. The folded network equals the equations above up to
//! rounding (a few units in the last place), not bit for bit.
//!
//! # Weights file (JSON)
//!
//! A stable format that Python writes with `json.dump` and reads with `json.load`:
//!
//! ```json
//! {
//!   "architecture": [2, 32, 16, 2],
//!   "activation": "relu",
//!   "input_mean": [m_left, m_right],   "input_std": [s_left, s_right],
//!   "output_mean": [m_pitch, m_roll],  "output_std": [s_pitch, s_roll],
//!   "layers": [
//!     {"weight": [[...n_0 numbers...], ... n_1 rows], "bias": [... n_1 numbers]},
//!     ...
//!   ],
//!   "metadata": {
//!     "seed": 0,
//!     "samples": {"train": 12750, "validation": 2250},
//!     "epochs": 400,
//!     "validation_rmse": [pitch, roll],
//!     "validation_max_error": [pitch, roll],
//!     "training_seconds": 9.5,
//!     "extra": {}
//!   }
//! }
//! ```
//!
//! - `layers[l].weight` has one row per output unit of layer l: `weight[j][i]` multiplies
//!   input i of unit j, the layout of PyTorch's `nn.Linear.weight`.
//! - Means and standard deviations are in radians; every std must be > 0.
//! - `metadata` records how the weights were made: `validation_rmse` and
//!   `validation_max_error` are in radians on the held-out split, `extra` (optional, default
//!   `{}`) is free-form.
//! - Unknown keys are rejected everywhere except inside `extra`, so a misspelt key is an
//!   error rather than silently ignored. JSON has no NaN or infinity; Python's `NaN` literal
//!   and numbers beyond f64 (`1e400`) are parse errors.
//!
//! # Speed
//!
//! MPPI evaluates N x T states every 1 ms control tick ([`Mapping::joint_batch`]). The batch
//! path evaluates blocks of [`BLOCK`] points at once so the compiler vectorises across
//! points, with scratch space on the stack (no heap allocation per call); widths are capped at
//! [`MAX_WIDTH`] so that scratch has a fixed size. The single-point path vectorises across
//! the units of a layer instead. On x86-64 CPUs with AVX2 and FMA both paths switch at run
//! time to fused multiply-adds (and the batch path to AVX-512 where present); results are
//! then reproducible on one machine but may differ in the last bits between machines with and
//! without FMA. Every unit sums its bias and then its inputs in index order on every path,
//! so batch and single-point results are bit-identical on one machine. (This fixed order is
//! also what bounds the single-point latency: a unit's sum is a chain of dependent
//! multiply-adds.)
//!
//! [`MappingNetwork::forward_batch_f32`] is the same batch kernel in f32 (weights rounded once
//! at construction, inputs and outputs converted per block): 16 f32 lanes per AVX-512 vector
//! instead of 8 f64. [`Precision`] picks which one [`Mapping::joint_batch`] runs;
//! [`MPPI_BATCH_PRECISION`] (f32) is what the experiments use, for the measured numbers given
//! there.
//!
//! # Modules
//!
//! | module | owns |
//! |---|---|
//! | `activation` | [`Activation`] and the vectorisable tanh |
//! | `format` | the weights file: its types, reading, writing and checking, [`NetworkError`] |
//! | `kernels` | the folded layers, the batch kernels (f64, f32), the run-time dispatch |
//! | `single` | the single-point kernel, with the Jacobian |
//!
//! All four are private; what they define for users is re-exported here.

mod activation;
mod dispatch;
mod format;
mod fused;
mod kernels;
mod single;

use nalgebra::{Matrix2, Vector2};

use crate::mapping::{Mapping, OutsideWorkspace};
use crate::plant::kinematics::AnkleGeometry;

pub use activation::Activation;
pub(crate) use activation::Tanh;
pub use format::{
    ACTIVATION, BUNDLED_WEIGHTS_JSON, DEFAULT_WEIGHTS, LayerWeights, MAX_ESTIMATE_RAD, Metadata,
    NetworkError, NetworkWeights, SampleCounts,
};
pub(crate) use kernels::madd;
pub use kernels::{BLOCK, BLOCK_F32, MAX_WIDTH};

use format::validate;
use kernels::{DenseLayer, Kernel, fold};

/// The trained actuator-to-joint map q = f(psi) (module docs give the equations).
#[derive(Debug, Clone)]
pub struct MappingNetwork {
    weights: NetworkWeights,
    layers: Vec<DenseLayer>,
    /// The instruction set found at construction.
    kernel: Kernel,
    /// What [`Mapping::joint_batch`] computes in.
    batch_precision: Precision,
}

/// The least spread an output must have over [`MappingNetwork::new`]'s probe (the inputs'
/// mean +/- 3 standard deviations), rad: below it the output is constant. The committed
/// network spreads over about a radian in each.
pub const MIN_SPREAD_RAD: f64 = 1e-6;

/// How far outside the joint range an estimate inside the workspace may lie,
/// [`MappingNetwork::check_workspace`], rad: 300 times the committed network's own error
/// (about 3e-4 rad), so that only a network of another ankle, or with a bias, fails.
pub const MAX_RANGE_EXCESS_RAD: f64 = 0.1;

/// The largest position RMSE a network may have against the exact map of the robot it runs
/// on, per joint, [`MappingNetwork::check_accuracy`], rad: the paper's Fig. 3 network RMSE,
/// 3.6 mrad (the committed network's is about 0.3 mrad).
pub const ACCURACY_BOUND_RAD: f64 = 0.0036;

/// The batch precision the experiments and `ankle-mppi bench` give the network's MPPI
/// rollouts (`experiment::load_mapping`); [`MappingNetwork::new`] and
/// [`MappingNetwork::load`] themselves default to [`Precision::F64`].
///
/// f32 because it pays and costs nothing measurable in accuracy. Measured with the committed
/// weights on the 2-vCPU AVX-512 Xeon of the README (f64 and f32 interleaved, two runs): a
/// 600-point batch 16.7-17.3 ns per point in f32 against 24.2-24.7 ns in f64, the paper's tick
/// (N = 200, T = 3) 18.8-19.6 us median against 25.0 us; the largest |q_f32 - q_f64| over
/// 100,000 uniform points of the actuator box [-0.9, 0.7]^2 was 3.2e-7 rad, a thousandth of the
/// network's own error against the exact map (about 3e-4 rad).
pub const MPPI_BATCH_PRECISION: Precision = Precision::F32;

/// The float type of the batch path behind [`Mapping::joint_batch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// [`MappingNetwork::forward_batch`]: bit-identical to the single-point path.
    #[default]
    F64,
    /// [`MappingNetwork::forward_batch_f32`]: twice the points per vector instruction,
    /// results within f32 rounding (about 1e-6 rad) of the f64 path.
    F32,
}

impl MappingNetwork {
    /// Checks `weights` against the format and builds the evaluator.
    ///
    /// # Errors
    /// The [`NetworkError`] variant naming the first problem found: activation, architecture,
    /// layer count and array lengths, non-finite numbers, non-positive standard deviations.
    pub fn new(weights: NetworkWeights) -> Result<Self, NetworkError> {
        validate(&weights)?;
        let layers = fold(&weights);
        let network = Self {
            weights,
            layers,
            kernel: Kernel::detect(),
            batch_precision: Precision::default(),
        };
        network.probe()?;
        Ok(network)
    }

    /// Evaluates the network on a 7 x 7 grid over its inputs' normalisation (the mean +/- 3
    /// standard deviations, where its training data lie): every estimate must be finite and
    /// within [`MAX_ESTIMATE_RAD`], in f64 and in the f32 batch kernel that the MPPI rollouts
    /// run (weights finite in f64 may overflow f32), and neither output may be constant over
    /// the grid (an all-zero network). The joint range is [`MappingNetwork::check_workspace`]'s.
    fn probe(&self) -> Result<(), NetworkError> {
        let (mean, std) = (&self.weights.input_mean, &self.weights.input_std);
        let mut left = Vec::with_capacity(49);
        let mut right = Vec::with_capacity(49);
        for a in -3..=3 {
            for b in -3..=3 {
                left.push(mean[0] + f64::from(a) * std[0]);
                right.push(mean[1] + f64::from(b) * std[1]);
            }
        }
        let usable = |q: Vector2<f64>| {
            q.iter()
                .all(|v| v.is_finite() && v.abs() <= MAX_ESTIMATE_RAD)
        };
        let mut spread = [(f64::INFINITY, f64::NEG_INFINITY); 2];
        for (&l, &r) in left.iter().zip(&right) {
            let psi = Vector2::new(l, r);
            let q = self.forward(psi);
            if !usable(q) {
                return Err(NetworkError::Unusable {
                    psi: psi.into(),
                    q: q.into(),
                });
            }
            for k in 0..2 {
                spread[k] = (spread[k].0.min(q[k]), spread[k].1.max(q[k]));
            }
        }
        let (mut pitch, mut roll) = (vec![0.0; left.len()], vec![0.0; left.len()]);
        self.forward_batch_f32(&left, &right, &mut pitch, &mut roll);
        for k in 0..left.len() {
            let q = Vector2::new(pitch[k], roll[k]);
            if !usable(q) {
                return Err(NetworkError::UnusableF32 {
                    psi: [left[k], right[k]],
                    q: q.into(),
                });
            }
        }
        for (k, output) in ["pitch", "roll"].into_iter().enumerate() {
            let (lo, hi) = spread[k];
            if hi - lo <= MIN_SPREAD_RAD {
                return Err(NetworkError::Constant {
                    output,
                    value: lo,
                    spread: hi - lo,
                });
            }
        }
        Ok(())
    }

    /// Checks that the network's position RMSE against `geometry`'s exact forward map, over
    /// an 11 x 11 grid of the joint range (the exact inverse map's actuator angles in), is
    /// within [`ACCURACY_BOUND_RAD`] on each joint.
    ///
    /// # Errors
    /// [`NetworkError::Inaccurate`] with both RMSEs.
    pub fn check_accuracy(&self, geometry: &AnkleGeometry) -> Result<(), NetworkError> {
        let mut sum = [0.0_f64; 2];
        let mut poses = 0_usize;
        for i in 0..=10 {
            for j in 0..=10 {
                let q = geometry.joint_at_fraction(f64::from(i) / 10.0, f64::from(j) / 10.0);
                if let Ok(psi) = geometry.inverse(q) {
                    let e = self.forward(psi) - q;
                    sum[0] += e[0] * e[0];
                    sum[1] += e[1] * e[1];
                    poses += 1;
                }
            }
        }
        let rmse = sum.map(|s| (s / poses.max(1) as f64).sqrt());
        if poses == 0 || rmse.iter().any(|r| r.is_nan() || *r > ACCURACY_BOUND_RAD) {
            return Err(NetworkError::Inaccurate {
                pitch_mrad: rmse[0] * 1e3,
                roll_mrad: rmse[1] * 1e3,
                poses,
                bound_mrad: ACCURACY_BOUND_RAD * 1e3,
            });
        }
        Ok(())
    }

    /// Checks the estimates over the ankle's workspace: at an 11 x 11 grid of poses over the
    /// joint range of `geometry`, the network at their exact actuator angles (inverse map) must
    /// lie within the joint range widened by [`MAX_RANGE_EXCESS_RAD`], in f64 and in the f32
    /// batch kernel. A network with an output bias of +5,000 (estimates near 1,900 rad) passes
    /// [`MappingNetwork::new`]'s probe and fails here.
    ///
    /// # Errors
    /// [`NetworkError::OutsideJointRange`] naming the joint, the pose and the estimate.
    pub fn check_workspace(&self, geometry: &AnkleGeometry) -> Result<(), NetworkError> {
        let (mut left, mut right, mut poses) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..=10 {
            for j in 0..=10 {
                let q = geometry.joint_at_fraction(f64::from(i) / 10.0, f64::from(j) / 10.0);
                if let Ok(psi) = geometry.inverse(q) {
                    left.push(psi[0]);
                    right.push(psi[1]);
                    poses.push(q);
                }
            }
        }
        let (mut pitch, mut roll) = (vec![0.0; left.len()], vec![0.0; left.len()]);
        self.forward_batch_f32(&left, &right, &mut pitch, &mut roll);
        for (n, q) in poses.iter().enumerate() {
            let psi = Vector2::new(left[n], right[n]);
            let f64_estimate = self.forward(psi);
            let f32_estimate = Vector2::new(pitch[n], roll[n]);
            for (estimate, precision) in [(f64_estimate, ""), (f32_estimate, " in f32")] {
                for (k, joint) in ["pitch", "roll"].into_iter().enumerate() {
                    let [lo, hi] = geometry.joint_range[k];
                    let e = estimate[k];
                    if !(e >= lo - MAX_RANGE_EXCESS_RAD && e <= hi + MAX_RANGE_EXCESS_RAD) {
                        return Err(NetworkError::OutsideJointRange {
                            joint,
                            psi: psi.into(),
                            q: (*q).into(),
                            estimate: e,
                            range: [lo, hi],
                            margin: MAX_RANGE_EXCESS_RAD,
                            precision,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// The weights as loaded (un-folded), e.g. to read the metadata.
    pub fn weights(&self) -> &NetworkWeights {
        &self.weights
    }

    /// Provenance recorded with the weights.
    pub fn metadata(&self) -> &Metadata {
        &self.weights.metadata
    }

    /// The batch kernel chosen for this CPU at construction: "avx512", "avx2-fma" or
    /// "portable".
    pub fn kernel_name(&self) -> &'static str {
        match self.kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => "avx512",
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2Fma => "avx2-fma",
            Kernel::Portable => "portable",
        }
    }

    /// Layer widths, `[2, hidden..., 2]`.
    pub fn architecture(&self) -> &[usize] {
        &self.weights.architecture
    }

    /// The hidden layers' activation.
    pub fn activation(&self) -> Activation {
        format::activation_of(&self.weights).expect("validated at construction")
    }

    /// Joint angles q = (pitch, roll) of actuator angles psi = (left, right), rad.
    /// A NaN input gives NaN outputs (the ReLU passes NaN on).
    pub fn forward(&self, psi: Vector2<f64>) -> Vector2<f64> {
        self.single::<false>(psi).0
    }

    /// Joint angles and the Jacobian J = dq/dpsi (rows pitch, roll; columns left, right),
    /// by the chain rule of Eq. 8 carried forward alongside the values. The joint angles are
    /// bit-identical to [`MappingNetwork::forward`].
    pub fn forward_with_jacobian(&self, psi: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        self.single::<true>(psi)
    }

    /// Joint angles of many points in struct-of-arrays layout: `pitch[k], roll[k]` from
    /// `left[k], right[k]`. No heap allocation; bit-identical to [`MappingNetwork::forward`]
    /// point by point.
    ///
    /// # Panics
    /// If the four slices differ in length.
    pub fn forward_batch(&self, left: &[f64], right: &[f64], pitch: &mut [f64], roll: &mut [f64]) {
        self.batch_in(Precision::F64, "forward_batch", left, right, pitch, roll);
    }

    /// As [`MappingNetwork::forward_batch`], computed in f32 (inputs rounded to f32 per
    /// block, outputs widened back to f64) with the weights rounded to f32 at construction.
    /// Differs from the f64 path by f32 rounding: at most about 1e-6 rad on the committed
    /// network over the actuator box (module docs, Speed). No heap allocation.
    ///
    /// # Panics
    /// If the four slices differ in length.
    pub fn forward_batch_f32(
        &self,
        left: &[f64],
        right: &[f64],
        pitch: &mut [f64],
        roll: &mut [f64],
    ) {
        self.batch_in(
            Precision::F32,
            "forward_batch_f32",
            left,
            right,
            pitch,
            roll,
        );
    }

    /// The precision [`Mapping::joint_batch`] (the MPPI rollouts) computes in.
    pub fn batch_precision(&self) -> Precision {
        self.batch_precision
    }

    /// Sets the precision of [`Mapping::joint_batch`]; the single-point paths
    /// ([`MappingNetwork::forward`], [`MappingNetwork::forward_with_jacobian`]) are f64
    /// whatever it is.
    #[must_use]
    pub fn with_batch_precision(mut self, precision: Precision) -> Self {
        self.batch_precision = precision;
        self
    }
}

impl Mapping for MappingNetwork {
    fn name(&self) -> &str {
        "network"
    }

    /// The network is defined everywhere; it never reports [`OutsideWorkspace`].
    fn joint(&self, psi: Vector2<f64>) -> Result<Vector2<f64>, OutsideWorkspace> {
        Ok(self.forward(psi))
    }

    fn joint_and_jacobian(
        &self,
        psi: Vector2<f64>,
    ) -> Result<(Vector2<f64>, Matrix2<f64>), OutsideWorkspace> {
        Ok(self.forward_with_jacobian(psi))
    }

    fn joint_batch(&self, left: &[f64], right: &[f64], pitch: &mut [f64], roll: &mut [f64]) {
        match self.batch_precision {
            Precision::F64 => self.forward_batch(left, right, pitch, roll),
            Precision::F32 => self.forward_batch_f32(left, right, pitch, roll),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};
    use rand_pcg::Pcg64;

    /// A network with random He-scaled weights and non-trivial normalisation, so that folding
    /// and both scales are exercised.
    pub(super) fn random_weights(architecture: &[usize], seed: u64) -> NetworkWeights {
        let mut rng = Pcg64::seed_from_u64(seed);
        let layers = architecture
            .windows(2)
            .map(|pair| {
                let (inputs, outputs) = (pair[0], pair[1]);
                let scale = (2.0 / inputs as f64).sqrt();
                let mut draw = || {
                    let unit: f64 = StandardNormal.sample(&mut rng);
                    scale * unit
                };
                LayerWeights {
                    weight: (0..outputs)
                        .map(|_| (0..inputs).map(|_| draw()).collect())
                        .collect(),
                    bias: (0..outputs).map(|_| 0.3 * draw()).collect(),
                }
            })
            .collect();
        NetworkWeights {
            architecture: architecture.to_vec(),
            activation: "relu".to_owned(),
            input_mean: vec![-0.1, -0.12],
            input_std: vec![0.43, 0.41],
            output_mean: vec![-0.17, 0.01],
            output_std: vec![0.35, 0.2],
            layers,
            metadata: Metadata {
                seed,
                samples: SampleCounts {
                    train: 85,
                    validation: 15,
                },
                epochs: 3,
                validation_rmse: [1e-3, 2e-3],
                validation_max_error: [4e-3, 5e-3],
                training_seconds: 0.25,
                extra: serde_json::Map::from_iter([("note".to_owned(), "test".into())]),
            },
        }
    }

    pub(super) fn paper_network() -> MappingNetwork {
        MappingNetwork::new(random_weights(&[2, 32, 16, 2], 7)).unwrap()
    }

    pub(super) fn random_points(n: usize, seed: u64) -> Vec<Vector2<f64>> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| Vector2::new(rng.random_range(-0.9..0.7), rng.random_range(-0.9..0.7)))
            .collect()
    }

    /// The equations of the module docs, literally, with nothing folded.
    fn reference_forward(w: &NetworkWeights, psi: Vector2<f64>) -> Vector2<f64> {
        let mut h: Vec<f64> = (0..2)
            .map(|i| (psi[i] - w.input_mean[i]) / w.input_std[i])
            .collect();
        for (l, layer) in w.layers.iter().enumerate() {
            h = layer
                .weight
                .iter()
                .zip(&layer.bias)
                .map(|(row, b)| b + row.iter().zip(&h).map(|(a, x)| a * x).sum::<f64>())
                .map(|z| {
                    if l + 1 < w.layers.len() {
                        z.max(0.0)
                    } else {
                        z
                    }
                })
                .collect();
        }
        Vector2::new(
            h[0] * w.output_std[0] + w.output_mean[0],
            h[1] * w.output_std[1] + w.output_mean[1],
        )
    }

    #[test]
    fn folded_network_matches_the_equations() {
        let net = paper_network();
        for psi in random_points(200, 1) {
            let error = (net.forward(psi) - reference_forward(net.weights(), psi))
                .abs()
                .max();
            // Folding and FMA change only rounding: a few ulps of outputs of order 1.
            assert!(error < 1e-13, "error {error:e} at {psi:?}");
        }
    }

    #[test]
    fn jacobian_matches_central_differences_away_from_kinks() {
        let net = paper_network();
        let step = 1e-6;
        let mut checked = 0;
        for psi in random_points(300, 3) {
            let (q, jacobian) = net.forward_with_jacobian(psi);
            assert_eq!(q, net.forward(psi));
            let pattern = net.activation_pattern(psi);
            let mut numeric = Matrix2::zeros();
            let mut smooth = true;
            for c in 0..2 {
                let mut e = Vector2::zeros();
                e[c] = step;
                smooth &= net.activation_pattern(psi + e) == pattern
                    && net.activation_pattern(psi - e) == pattern;
                numeric.set_column(
                    c,
                    &((net.forward(psi + e) - net.forward(psi - e)) / (2.0 * step)),
                );
            }
            if !smooth {
                continue;
            }
            checked += 1;
            // Inside one ReLU region the network is affine, so the central difference has no
            // truncation error; what is left is rounding, about eps * |q| / step ~ 1e-10.
            let error = (jacobian - numeric).abs().max();
            assert!(error < 1e-8, "Jacobian error {error:e} at {psi:?}");
        }
        assert!(checked > 250, "only {checked} points were away from kinks");
    }

    #[test]
    fn jacobian_of_a_linear_network_includes_both_scales() {
        let mut w = random_weights(&[2, 2], 4);
        w.input_std = vec![0.5, 0.25];
        w.output_std = vec![2.0, 3.0];
        let raw = Matrix2::new(
            w.layers[0].weight[0][0],
            w.layers[0].weight[0][1],
            w.layers[0].weight[1][0],
            w.layers[0].weight[1][1],
        );
        let expected = Matrix2::from_diagonal(&Vector2::new(2.0, 3.0))
            * raw
            * Matrix2::from_diagonal(&Vector2::new(2.0, 4.0));
        let net = MappingNetwork::new(w).unwrap();
        let (_, jacobian) = net.forward_with_jacobian(Vector2::new(0.1, -0.2));
        assert!((jacobian - expected).abs().max() < 1e-14);
    }

    #[test]
    fn mapping_trait_forwards_to_the_network() {
        let net = paper_network();
        let mapping: &dyn Mapping = &net;
        assert_eq!(mapping.name(), "network");
        let psi = Vector2::new(0.2, -0.3);
        assert_eq!(mapping.joint(psi).unwrap(), net.forward(psi));
        assert_eq!(
            mapping.joint_and_jacobian(psi).unwrap(),
            net.forward_with_jacobian(psi)
        );
        let (mut pitch, mut roll) = ([0.0], [0.0]);
        mapping.joint_batch(&[0.2], &[-0.3], &mut pitch, &mut roll);
        assert_eq!(
            [pitch[0], roll[0]],
            [net.forward(psi)[0], net.forward(psi)[1]]
        );
    }

    #[test]
    fn nan_input_gives_nan_output() {
        let net = paper_network();
        let (q, jacobian) = net.forward_with_jacobian(Vector2::new(f64::NAN, 0.0));
        assert!(q.iter().all(|v| v.is_nan()), "{q:?}");
        let _ = jacobian;
    }

    #[test]
    fn weights_that_overflow_are_refused_at_load() {
        let committed: NetworkWeights =
            serde_json::from_str(super::format::BUNDLED_WEIGHTS_JSON).unwrap();
        assert!(MappingNetwork::new(committed.clone()).is_ok());
        let mut huge = committed;
        for layer in &mut huge.layers {
            for w in layer.weight.iter_mut().flatten() {
                *w *= 1e200;
            }
        }
        let err = MappingNetwork::new(huge).unwrap_err();
        assert!(matches!(err, NetworkError::Unusable { .. }), "{err}");
        assert!(err.to_string().contains("not a joint angle"), "{err}");
    }
}
