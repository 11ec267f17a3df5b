//! The actuator-to-joint mapping network of the paper's Sec. III-B: a ReLU multilayer
//! perceptron q = f(psi), with the analytic input-output Jacobian of Sec. IV-A (Eqs. 7-8).
//!
//! # Equations
//!
//! With psi = (motor_left, motor_right) and q = (ankle_pitch, ankle_roll), all in radians,
//! and L layers (architecture `[2, n_1, ..., n_{L-1}, 2]`, the paper's is `[2, 32, 16, 2]`):
//!
//! ```text
//! x   = (psi - input_mean) / input_std                      (elementwise)
//! h_0 = x
//! z_l = W_l h_{l-1} + b_l,   h_l = relu(z_l)                l = 1 .. L-1   (Eq. 7)
//! y   = W_L h_{L-1} + b_L                                   (linear output layer)
//! q   = y * output_std + output_mean                        (elementwise)
//! ```
//!
//! The Jacobian J = dq/dpsi follows by the chain rule (Eq. 8, d relu(z)/dz in {0, 1},
//! dz/dx = W):
//!
//! ```text
//! J = diag(output_std) W_L D_{L-1} W_{L-1} ... D_1 W_1 diag(1 / input_std),
//! D_l = diag([z_l > 0])
//! ```
//!
//! with rows (pitch, roll) and columns (left, right). At z = 0 the derivative is taken as 0,
//! as PyTorch does.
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

use std::fs;
use std::io::Write;
use std::mem::MaybeUninit;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::mapping::{Mapping, OutsideWorkspace};

/// The widest layer a network may have; the batch and single-point scratch buffers are sized
/// for it, so it bounds the stack use (2 x `MAX_WIDTH` x [`BLOCK`] f64 for a batch call).
pub const MAX_WIDTH: usize = 128;

/// Points evaluated together by [`MappingNetwork::forward_batch`]: four AVX2 or two AVX-512
/// registers per unit. With two (AVX2) or four (AVX-512) units at a time that is eight
/// independent multiply-add chains, enough to hide the FMA latency; wider blocks measured
/// slower.
pub const BLOCK: usize = 16;

/// Points per block of [`MappingNetwork::forward_batch_f32`]: one AVX-512 (two AVX2)
/// registers per unit, four units at a time. Blocks of 32, or eight units, measured 8x
/// slower: LLVM then no longer unrolls the unit loop, and the accumulators go to memory.
pub const BLOCK_F32: usize = 16;

/// Units computed together by the single-point path: two AVX2 registers per quantity.
const LANES: usize = 8;

/// The only activation implemented: the paper's ReLU (Eq. 7).
pub const ACTIVATION: &str = "relu";

/// Why a weights file or a [`NetworkWeights`] value was refused.
#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    /// Reading or writing the file failed.
    #[error("network weights file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The text is not JSON of the documented format (syntax, a missing or unknown key, a
    /// wrong type, a NaN literal, a number beyond f64). serde's message names the key.
    #[error("cannot parse network weights from {origin}: {source}")]
    Parse {
        /// The file, or "a JSON string".
        origin: String,
        /// serde_json's error, with line and column.
        source: serde_json::Error,
    },
    /// `architecture` is not a chain of positive widths from 2 inputs to 2 outputs.
    #[error("network architecture {architecture:?}: {reason}")]
    Architecture {
        /// The architecture as given.
        architecture: Vec<usize>,
        /// What is wrong with it.
        reason: String,
    },
    /// A layer is wider than [`MAX_WIDTH`].
    #[error("layer width architecture[{index}] = {width} exceeds the maximum {max}")]
    TooWide {
        /// Position in `architecture`.
        index: usize,
        /// Its width.
        width: usize,
        /// [`MAX_WIDTH`].
        max: usize,
    },
    /// An array has the wrong length for the architecture.
    #[error("{field}: expected length {expected}, got {got}")]
    Shape {
        /// The array, e.g. `layers[1].weight[3]`.
        field: String,
        /// The length the architecture implies.
        expected: usize,
        /// The length found.
        got: usize,
    },
    /// A number is NaN or infinite (only possible for values built in Rust).
    #[error("{field} is not finite")]
    NonFinite {
        /// The number, e.g. `layers[0].bias[5]`.
        field: String,
    },
    /// A normalisation standard deviation is zero or negative.
    #[error("{field} = {value} must be > 0")]
    NonPositiveStd {
        /// e.g. `input_std[1]`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// `activation` is not "relu".
    #[error("unknown activation {activation:?} (only \"relu\" is implemented)")]
    UnknownActivation {
        /// The activation named in the file.
        activation: String,
    },
}

/// One dense layer as stored in the file: `weight[j][i]` multiplies input i of unit j.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerWeights {
    /// One row per output unit, each row one entry per input.
    pub weight: Vec<Vec<f64>>,
    /// One entry per output unit.
    pub bias: Vec<f64>,
}

/// Training and validation sample counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleCounts {
    /// Samples the weights were fitted to.
    pub train: usize,
    /// Held-out samples used for early stopping and the figures below.
    pub validation: usize,
}

/// How the weights were made, carried in the file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Metadata {
    /// Seed of every random draw of the training.
    pub seed: u64,
    /// Sample counts of the split.
    pub samples: SampleCounts,
    /// Epochs of mini-batch training run.
    pub epochs: usize,
    /// Root mean squared error on the validation split, (pitch, roll) in rad.
    pub validation_rmse: [f64; 2],
    /// Largest absolute error on the validation split, (pitch, roll) in rad.
    pub validation_max_error: [f64; 2],
    /// Wall-clock training time in seconds.
    pub training_seconds: f64,
    /// Anything else the producer wants to record.
    #[serde(default)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// The contents of a weights file, field for field (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkWeights {
    /// Layer widths from input to output, `[2, hidden..., 2]`.
    pub architecture: Vec<usize>,
    /// Hidden-layer activation; must be "relu".
    pub activation: String,
    /// Mean of (left, right) over the training inputs, rad.
    pub input_mean: Vec<f64>,
    /// Standard deviation of (left, right) over the training inputs, rad.
    pub input_std: Vec<f64>,
    /// Mean of (pitch, roll) over the training targets, rad.
    pub output_mean: Vec<f64>,
    /// Standard deviation of (pitch, roll) over the training targets, rad.
    pub output_std: Vec<f64>,
    /// Dense layers, input side first; all but the last are followed by ReLU.
    pub layers: Vec<LayerWeights>,
    /// Provenance.
    pub metadata: Metadata,
}

/// A layer ready to evaluate, normalisation folded in.
#[derive(Debug, Clone)]
pub(crate) struct DenseLayer {
    inputs: usize,
    outputs: usize,
    /// Row-major `outputs x inputs`, for the batch path (one weight broadcast over points).
    weight: Vec<f64>,
    /// The transpose in panels of [`LANES`] units, for the single-point path (vectorised
    /// over units): entry `(c * inputs + i) * LANES + k` is weight[c * LANES + k][i], zero
    /// past the last unit.
    weight_t: Vec<f64>,
    bias: Vec<f64>,
    /// `bias` padded with zeros to whole panels.
    bias_padded: Vec<f64>,
    /// `weight` rounded to f32, for the f32 batch path ([`Precision::F32`]).
    weight_f32: Vec<f32>,
    /// `bias` rounded to f32.
    bias_f32: Vec<f32>,
    relu: bool,
}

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
        Ok(Self {
            weights,
            layers,
            kernel: Kernel::detect(),
            batch_precision: Precision::default(),
        })
    }

    /// Reads and checks a weights file.
    ///
    /// # Errors
    /// [`NetworkError::Io`] if the file cannot be read, otherwise as
    /// [`MappingNetwork::from_json_str`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, NetworkError> {
        let path = path.as_ref();
        let text = fs::read_to_string(path).map_err(|source| NetworkError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path.display().to_string())
    }

    /// Parses and checks weights in the JSON format of the module docs.
    ///
    /// # Errors
    /// [`NetworkError::Parse`] for text that is not the format, then as
    /// [`MappingNetwork::new`].
    pub fn from_json_str(text: &str) -> Result<Self, NetworkError> {
        Self::parse(text, "a JSON string".to_owned())
    }

    fn parse(text: &str, origin: String) -> Result<Self, NetworkError> {
        let weights =
            serde_json::from_str(text).map_err(|source| NetworkError::Parse { origin, source })?;
        Self::new(weights)
    }

    /// The weights in the JSON format of the module docs (pretty-printed). Every f64 is
    /// written in its shortest exact form, so loading the text gives the same bits.
    pub fn to_json_string(&self) -> String {
        // The value was validated finite, and every map key is a string: serde_json cannot
        // fail on it.
        serde_json::to_string_pretty(&self.weights).expect("validated weights serialise") + "\n"
    }

    /// Writes the weights file atomically: a temporary file beside `path` is written, flushed
    /// to disk, then renamed over `path`, so a reader never sees half a file.
    ///
    /// # Errors
    /// [`NetworkError::Io`] naming the file that could not be written or renamed.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), NetworkError> {
        let path = path.as_ref();
        let Some(name) = path.file_name() else {
            return Err(NetworkError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"),
            });
        };
        let tmp = path.with_file_name(format!(".{}.tmp", name.to_string_lossy()));
        let write = || -> std::io::Result<()> {
            let mut file = fs::File::create(&tmp)?;
            file.write_all(self.to_json_string().as_bytes())?;
            file.sync_all()
        };
        if let Err(source) = write() {
            let _ = fs::remove_file(&tmp);
            return Err(NetworkError::Io { path: tmp, source });
        }
        fs::rename(&tmp, path).map_err(|source| {
            let _ = fs::remove_file(&tmp);
            NetworkError::Io {
                path: path.to_path_buf(),
                source,
            }
        })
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

    /// The batch kernel of this CPU in `precision`; `caller` names the public method in the
    /// length check's panic.
    fn batch_in(
        &self,
        precision: Precision,
        caller: &str,
        left: &[f64],
        right: &[f64],
        pitch: &mut [f64],
        roll: &mut [f64],
    ) {
        let n = left.len();
        assert!(
            right.len() == n && pitch.len() == n && roll.len() == n,
            "{caller}: slice lengths differ (left {n}, right {}, pitch {}, roll {})",
            right.len(),
            pitch.len(),
            roll.len()
        );
        let layers = &self.layers;
        match (self.kernel, precision) {
            // SAFETY: `Kernel::detect` chose these only where the CPU has the features.
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx512, Precision::F64) => unsafe {
                batch_avx512(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx512, Precision::F32) => unsafe {
                batch_avx512_f32(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx2Fma, Precision::F64) => unsafe {
                batch_avx2(layers, left, right, pitch, roll)
            },
            #[cfg(target_arch = "x86_64")]
            (Kernel::Avx2Fma, Precision::F32) => unsafe {
                batch_avx2_f32(layers, left, right, pitch, roll)
            },
            (Kernel::Portable, Precision::F64) => {
                batch::<false, 2, BLOCK, f64>(layers, left, right, pitch, roll);
            }
            (Kernel::Portable, Precision::F32) => {
                batch::<false, 2, BLOCK_F32, f32>(layers, left, right, pitch, roll);
            }
        }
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

    fn single<const JACOBIAN: bool>(&self, psi: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        match self.kernel {
            // SAFETY: as in `forward_batch`; AVX-512 implies AVX2 and FMA. One point has too
            // little work for 512-bit vectors to pay (measured slower), so both take AVX2.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 | Kernel::Avx2Fma => unsafe {
                single_avx2::<JACOBIAN>(&self.layers, psi)
            },
            Kernel::Portable => single::<false, JACOBIAN>(&self.layers, psi),
        }
    }

    /// Signs of every hidden pre-activation (z > 0), to find ReLU kinks in tests.
    #[cfg(test)]
    fn activation_pattern(&self, psi: Vector2<f64>) -> Vec<bool> {
        let mut h = vec![psi[0], psi[1]];
        let mut pattern = Vec::new();
        for layer in &self.layers {
            let z: Vec<f64> = (0..layer.outputs)
                .map(|j| {
                    let row = &layer.weight[j * layer.inputs..(j + 1) * layer.inputs];
                    layer.bias[j] + row.iter().zip(&h).map(|(w, x)| w * x).sum::<f64>()
                })
                .collect();
            if layer.relu {
                pattern.extend(z.iter().map(|&v| v > 0.0));
            }
            h = z.into_iter().map(relu).collect();
        }
        pattern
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

fn validate(w: &NetworkWeights) -> Result<(), NetworkError> {
    if w.activation != ACTIVATION {
        return Err(NetworkError::UnknownActivation {
            activation: w.activation.clone(),
        });
    }
    let arch = &w.architecture;
    let bad_arch = |reason: &str| NetworkError::Architecture {
        architecture: arch.clone(),
        reason: reason.to_owned(),
    };
    if arch.len() < 2 {
        return Err(bad_arch("needs at least an input and an output width"));
    }
    if arch[0] != 2 {
        return Err(bad_arch("the input width must be 2 (left, right)"));
    }
    if arch[arch.len() - 1] != 2 {
        return Err(bad_arch("the output width must be 2 (pitch, roll)"));
    }
    if arch.contains(&0) {
        return Err(bad_arch("every width must be at least 1"));
    }
    if let Some((index, &width)) = arch.iter().enumerate().find(|&(_, &n)| n > MAX_WIDTH) {
        return Err(NetworkError::TooWide {
            index,
            width,
            max: MAX_WIDTH,
        });
    }
    for (field, values) in [
        ("input_mean", &w.input_mean),
        ("input_std", &w.input_std),
        ("output_mean", &w.output_mean),
        ("output_std", &w.output_std),
    ] {
        check_vector(field, values, 2)?;
    }
    for (field, values) in [("input_std", &w.input_std), ("output_std", &w.output_std)] {
        if let Some((k, &value)) = values.iter().enumerate().find(|&(_, &v)| v <= 0.0) {
            return Err(NetworkError::NonPositiveStd {
                field: format!("{field}[{k}]"),
                value,
            });
        }
    }
    check_len("layers", w.layers.len(), arch.len() - 1)?;
    for (l, layer) in w.layers.iter().enumerate() {
        let (inputs, outputs) = (arch[l], arch[l + 1]);
        check_len(&format!("layers[{l}].weight"), layer.weight.len(), outputs)?;
        for (j, row) in layer.weight.iter().enumerate() {
            check_vector(&format!("layers[{l}].weight[{j}]"), row, inputs)?;
        }
        check_vector(&format!("layers[{l}].bias"), &layer.bias, outputs)?;
    }
    let m = &w.metadata;
    for (field, value) in [
        ("metadata.validation_rmse[0]", m.validation_rmse[0]),
        ("metadata.validation_rmse[1]", m.validation_rmse[1]),
        (
            "metadata.validation_max_error[0]",
            m.validation_max_error[0],
        ),
        (
            "metadata.validation_max_error[1]",
            m.validation_max_error[1],
        ),
        ("metadata.training_seconds", m.training_seconds),
    ] {
        // JSON cannot carry these back, so refuse to hold them.
        if !value.is_finite() {
            return Err(NetworkError::NonFinite {
                field: field.to_owned(),
            });
        }
    }
    Ok(())
}

fn check_len(field: &str, got: usize, expected: usize) -> Result<(), NetworkError> {
    if got == expected {
        Ok(())
    } else {
        Err(NetworkError::Shape {
            field: field.to_owned(),
            expected,
            got,
        })
    }
}

fn check_vector(field: &str, values: &[f64], expected: usize) -> Result<(), NetworkError> {
    check_len(field, values.len(), expected)?;
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(NetworkError::NonFinite {
            field: format!("{field}[{k}]"),
        }),
        None => Ok(()),
    }
}

/// Folds the input and output normalisation into the first and last layers.
fn fold(w: &NetworkWeights) -> Vec<DenseLayer> {
    let count = w.layers.len();
    let mut layers: Vec<DenseLayer> = w
        .layers
        .iter()
        .enumerate()
        .map(|(l, file)| DenseLayer {
            inputs: w.architecture[l],
            outputs: w.architecture[l + 1],
            weight: file.weight.iter().flatten().copied().collect(),
            weight_t: Vec::new(),
            bias: file.bias.clone(),
            bias_padded: Vec::new(),
            weight_f32: Vec::new(),
            bias_f32: Vec::new(),
            relu: l + 1 < count,
        })
        .collect();

    // z = W ((psi - m) / s) + b = (W diag(1/s)) psi + (b - W (m / s)).
    let first = &mut layers[0];
    for j in 0..first.outputs {
        for i in 0..2 {
            let w_ji = first.weight[j * 2 + i];
            first.bias[j] -= w_ji * w.input_mean[i] / w.input_std[i];
            first.weight[j * 2 + i] = w_ji / w.input_std[i];
        }
    }
    // q = s (W h + b) + m = (diag(s) W) h + (s b + m).
    let last = &mut layers[count - 1];
    for k in 0..2 {
        let s = w.output_std[k];
        for w_ki in &mut last.weight[k * last.inputs..(k + 1) * last.inputs] {
            *w_ki *= s;
        }
        last.bias[k] = s * last.bias[k] + w.output_mean[k];
    }

    for layer in &mut layers {
        let panels = layer.outputs.div_ceil(LANES);
        layer.weight_t = vec![0.0; panels * layer.inputs * LANES];
        layer.bias_padded = vec![0.0; panels * LANES];
        for j in 0..layer.outputs {
            let (c, k) = (j / LANES, j % LANES);
            for i in 0..layer.inputs {
                layer.weight_t[(c * layer.inputs + i) * LANES + k] =
                    layer.weight[j * layer.inputs + i];
            }
            layer.bias_padded[j] = layer.bias[j];
        }
        // Rounded from the folded f64 values, so the f32 network is the f64 one to within
        // f32 rounding.
        layer.weight_f32 = layer.weight.iter().map(|&w| w as f32).collect();
        layer.bias_f32 = layer.bias.iter().map(|&b| b as f32).collect();
    }
    layers
}

/// Which compiled variant of the kernels runs. All variants with FMA give identical bits
/// (same operations per unit, only the vector width differs); `Portable` rounds the product
/// and the sum separately.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
    /// Plain multiply then add, whatever the CPU.
    Portable,
    /// 256-bit vectors with fused multiply-add.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    /// 512-bit vectors for the batch path (twice the points per instruction); the
    /// single-point path stays on AVX2.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") && has!("fma") {
                return if has!("avx512f") {
                    Self::Avx512
                } else {
                    Self::Avx2Fma
                };
            }
        }
        Self::Portable
    }
}

/// a * b + c, fused (one rounding) when `FUSED`. Without hardware FMA, `mul_add` would be a
/// slow library call, hence the switch rather than always fusing.
#[inline(always)]
pub(crate) fn madd<const FUSED: bool, T: Real>(a: T, b: T, c: T) -> T {
    if FUSED { a.fused(b, c) } else { a * b + c }
}

/// ReLU that passes NaN on (`f64::max` would turn NaN into 0 and hide a bad input).
#[inline(always)]
fn relu<T: Real>(z: T) -> T {
    if z < T::ZERO { T::ZERO } else { z }
}

/// The float type a batch kernel computes in: f64 (bit-identical to the single-point path)
/// or f32 ([`Precision::F32`]). Inputs and outputs are f64 either way.
pub(crate) trait Real:
    Copy + PartialOrd + std::ops::Mul<Output = Self> + std::ops::Add<Output = Self>
{
    const ZERO: Self;
    fn from_f64(x: f64) -> Self;
    fn to_f64(self) -> f64;
    /// `self * b + c` with one rounding.
    fn fused(self, b: Self, c: Self) -> Self;
    /// The layer's row-major weights in this type.
    fn weights(layer: &DenseLayer) -> &[Self];
    /// The layer's biases in this type.
    fn biases(layer: &DenseLayer) -> &[Self];
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn fused(self, b: Self, c: Self) -> Self {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn weights(layer: &DenseLayer) -> &[Self] {
        &layer.weight
    }
    #[inline(always)]
    fn biases(layer: &DenseLayer) -> &[Self] {
        &layer.bias
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn fused(self, b: Self, c: Self) -> Self {
        self.mul_add(b, c)
    }
    #[inline(always)]
    fn weights(layer: &DenseLayer) -> &[Self] {
        &layer.weight_f32
    }
    #[inline(always)]
    fn biases(layer: &DenseLayer) -> &[Self] {
        &layer.bias_f32
    }
}

// Two units at a time: 2 x BLOCK / 4 = 8 independent accumulators fill the 16 AVX2 registers
// with room for the loads.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn batch_avx2(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 2, BLOCK, f64>(layers, left, right, pitch, roll);
}

// Four units at a time: 4 x BLOCK / 8 = 8 accumulators, enough to cover the FMA latency
// with 512-bit vectors; there are 32 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn batch_avx512(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 4, BLOCK, f64>(layers, left, right, pitch, roll);
}

// f32: blocks of 16 points, four units at a time (one 512-bit or two 256-bit registers per
// unit); see `BLOCK_F32` for why not more. The scratch is half the size of the f64 one.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn batch_avx2_f32(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 4, BLOCK_F32, f32>(layers, left, right, pitch, roll);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn batch_avx512_f32(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    batch::<true, 4, BLOCK_F32, f32>(layers, left, right, pitch, roll);
}

#[inline(always)]
fn batch<const FUSED: bool, const UNITS: usize, const B: usize, T: Real>(
    layers: &[DenseLayer],
    left: &[f64],
    right: &[f64],
    pitch: &mut [f64],
    roll: &mut [f64],
) {
    // Left uninitialised: zeroing 2 x 16 KiB per call cost about a tenth of a 600-point batch
    // (measured). Every layer writes all the rows the next one reads.
    let mut a = [[MaybeUninit::<T>::uninit(); B]; MAX_WIDTH];
    let mut b = [[MaybeUninit::<T>::uninit(); B]; MAX_WIDTH];
    let whole = left.len() / B * B;
    for start in (0..whole).step_by(B) {
        for p in 0..B {
            a[0][p].write(T::from_f64(left[start + p]));
            a[1][p].write(T::from_f64(right[start + p]));
        }
        let out = block::<FUSED, UNITS, B, T>(layers, &mut a, &mut b);
        for p in 0..B {
            pitch[start + p] = out[0][p].to_f64();
            roll[start + p] = out[1][p].to_f64();
        }
    }
    let rest = left.len() - whole;
    if rest > 0 {
        // Pad the last partial block with zeros and keep only the real points.
        for p in 0..B {
            a[0][p].write(T::from_f64(if p < rest { left[whole + p] } else { 0.0 }));
            a[1][p].write(T::from_f64(if p < rest { right[whole + p] } else { 0.0 }));
        }
        let out = block::<FUSED, UNITS, B, T>(layers, &mut a, &mut b);
        for p in 0..rest {
            pitch[whole + p] = out[0][p].to_f64();
            roll[whole + p] = out[1][p].to_f64();
        }
    }
}

/// Scratch rows of a block: one row of `B` points per unit of the widest layer.
type BlockScratch<const B: usize, T> = [[MaybeUninit<T>; B]; MAX_WIDTH];

/// One block of points through every layer; `a[0..2]` holds the inputs, the result is the
/// two output rows.
#[inline(always)]
fn block<const FUSED: bool, const UNITS: usize, const B: usize, T: Real>(
    layers: &[DenseLayer],
    a: &mut BlockScratch<B, T>,
    b: &mut BlockScratch<B, T>,
) -> [[T; B]; 2] {
    let (mut src, mut dst) = (a, b);
    for layer in layers {
        // SAFETY: rows 0..inputs were written, by the input setup or by the previous layer
        // (which has `inputs` outputs, checked at construction); MaybeUninit<T> has T's
        // layout.
        let inputs: &[[T; B]] =
            unsafe { &*(&src[..layer.inputs] as *const [[MaybeUninit<T>; B]] as *const [[T; B]]) };
        let mut j = 0;
        while j + UNITS <= layer.outputs {
            units::<FUSED, UNITS, B, T>(layer, j, inputs, &mut dst[j..j + UNITS]);
            j += UNITS;
        }
        // The two-unit output layer must not fall back to one unit at a time: a lone unit
        // has too few independent accumulators.
        while j + 2 <= layer.outputs {
            units::<FUSED, 2, B, T>(layer, j, inputs, &mut dst[j..j + 2]);
            j += 2;
        }
        if j < layer.outputs {
            units::<FUSED, 1, B, T>(layer, j, inputs, &mut dst[j..j + 1]);
        }
        std::mem::swap(&mut src, &mut dst);
    }
    // SAFETY: the output layer wrote its two rows.
    unsafe {
        [
            src[0].map(|x| x.assume_init()),
            src[1].map(|x| x.assume_init()),
        ]
    }
}

/// Units `j..j + U` of a layer for a block of points. The U x B accumulators stay in
/// registers and are independent, which hides the multiply-add latency; each unit still adds
/// its bias and then inputs 0, 1, ... in order.
#[inline(always)]
fn units<const FUSED: bool, const U: usize, const B: usize, T: Real>(
    layer: &DenseLayer,
    j: usize,
    inputs: &[[T; B]],
    out: &mut [[MaybeUninit<T>; B]],
) {
    let n = inputs.len();
    let (weight, bias) = (T::weights(layer), T::biases(layer));
    let rows: [&[T]; U] = std::array::from_fn(|u| &weight[(j + u) * n..(j + u + 1) * n]);
    let mut acc: [[T; B]; U] = std::array::from_fn(|u| [bias[j + u]; B]);
    for (i, x) in inputs.iter().enumerate() {
        for u in 0..U {
            let w = rows[u][i];
            for p in 0..B {
                acc[u][p] = madd::<FUSED, T>(w, x[p], acc[u][p]);
            }
        }
    }
    for (o, a) in out.iter_mut().zip(acc) {
        let a = if layer.relu { a.map(relu) } else { a };
        for p in 0..B {
            o[p].write(a[p]);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn single_avx2<const JACOBIAN: bool>(
    layers: &[DenseLayer],
    psi: Vector2<f64>,
) -> (Vector2<f64>, Matrix2<f64>) {
    single::<true, JACOBIAN>(layers, psi)
}

/// One point, vectorised over the units of a layer. With `JACOBIAN` the tangents
/// dh/dpsi_left and dh/dpsi_right are carried forward beside h: they go through the same W and
/// are zeroed where the ReLU is off (Eq. 8). Unit j adds its bias and then inputs 0, 1, ... in
/// order, exactly as in `units`, so the single and batch paths agree bit for bit.
#[inline(always)]
fn single<const FUSED: bool, const JACOBIAN: bool>(
    layers: &[DenseLayer],
    psi: Vector2<f64>,
) -> (Vector2<f64>, Matrix2<f64>) {
    // (h, dh/dpsi_left, dh/dpsi_right) of the layer read and of the layer written. Left
    // uninitialised: zeroing 6 KiB would cost as much as a small layer.
    let mut buffers = [[[MaybeUninit::<f64>::uninit(); MAX_WIDTH]; 3]; 2];
    let [a, b] = &mut buffers;
    let (mut src, mut dst) = (a, b);
    for (k, value) in [psi[0], psi[1], 1.0, 0.0, 0.0, 1.0].into_iter().enumerate() {
        src[k / 2][k % 2].write(value);
    }
    for layer in layers {
        // Every layer writes whole panels, at least as many entries as the next one reads.
        let panels = layer.bias_padded.len() / LANES;
        let mut c = 0;
        // With tangents one panel already has 6 accumulators; two would spill the 16 AVX2
        // registers (measured slower).
        while !JACOBIAN && c + 2 <= panels {
            panel_group::<FUSED, JACOBIAN, 2>(layer, c, src, dst);
            c += 2;
        }
        while c < panels {
            panel_group::<FUSED, JACOBIAN, 1>(layer, c, src, dst);
            c += 1;
        }
        std::mem::swap(&mut src, &mut dst);
    }
    // SAFETY: the output layer wrote at least its 2 units of row 0, and of rows 1 and 2 when
    // JACOBIAN.
    let read = |row: usize, k: usize| unsafe { src[row][k].assume_init() };
    let q = Vector2::new(read(0, 0), read(0, 1));
    let jacobian = if JACOBIAN {
        Matrix2::new(read(1, 0), read(2, 0), read(1, 1), read(2, 1))
    } else {
        Matrix2::zeros()
    };
    (q, jacobian)
}

/// Panels `c..c + P` (units `c * LANES..(c + P) * LANES`) of one layer for one point. The
/// P x LANES accumulators per quantity are independent chains in registers; two panels
/// (16 units, the paper's second hidden layer) hide most of the multiply-add latency.
#[inline(always)]
fn panel_group<const FUSED: bool, const JACOBIAN: bool, const P: usize>(
    layer: &DenseLayer,
    c: usize,
    src: &[[MaybeUninit<f64>; MAX_WIDTH]; 3],
    dst: &mut [[MaybeUninit<f64>; MAX_WIDTH]; 3],
) {
    let n = layer.inputs;
    let panels: [&[[f64; LANES]]; P] = std::array::from_fn(|p| {
        layer.weight_t[(c + p) * n * LANES..(c + p + 1) * n * LANES]
            .as_chunks::<LANES>()
            .0
    });
    let mut z: [[f64; LANES]; P] = std::array::from_fn(|p| {
        let start = (c + p) * LANES;
        std::array::from_fn(|k| layer.bias_padded[start + k])
    });
    let mut zl = [[0.0; LANES]; P];
    let mut zr = [[0.0; LANES]; P];
    for i in 0..n {
        // SAFETY: the previous layer (or the input setup) wrote entries 0..n of row 0, and of
        // rows 1 and 2 when JACOBIAN.
        let x = unsafe { src[0][i].assume_init() };
        let (xl, xr) = if JACOBIAN {
            unsafe { (src[1][i].assume_init(), src[2][i].assume_init()) }
        } else {
            (0.0, 0.0)
        };
        for p in 0..P {
            let w = &panels[p][i];
            for k in 0..LANES {
                z[p][k] = madd::<FUSED, f64>(w[k], x, z[p][k]);
                if JACOBIAN {
                    zl[p][k] = madd::<FUSED, f64>(w[k], xl, zl[p][k]);
                    zr[p][k] = madd::<FUSED, f64>(w[k], xr, zr[p][k]);
                }
            }
        }
    }
    for p in 0..P {
        let (h, tl, tr) = (&mut z[p], &mut zl[p], &mut zr[p]);
        if layer.relu {
            for k in 0..LANES {
                let on = h[k] > 0.0;
                h[k] = relu(h[k]);
                if JACOBIAN {
                    tl[k] = if on { tl[k] } else { 0.0 };
                    tr[k] = if on { tr[k] } else { 0.0 };
                }
            }
        }
        let start = (c + p) * LANES;
        for k in 0..LANES {
            dst[0][start + k].write(h[k]);
            if JACOBIAN {
                dst[1][start + k].write(tl[k]);
                dst[2][start + k].write(tr[k]);
            }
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
    fn random_weights(architecture: &[usize], seed: u64) -> NetworkWeights {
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

    fn paper_network() -> MappingNetwork {
        MappingNetwork::new(random_weights(&[2, 32, 16, 2], 7)).unwrap()
    }

    fn random_points(n: usize, seed: u64) -> Vec<Vector2<f64>> {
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

    /// A file as Python's `json.dumps` writes it, without the optional `extra`.
    const PYTHON_FILE: &str = r#"{"architecture": [2, 3, 2], "activation": "relu",
        "input_mean": [0.5, -0.5], "input_std": [2.0, 4.0],
        "output_mean": [0.1, -0.2], "output_std": [10.0, 100.0],
        "layers": [
            {"weight": [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]], "bias": [0.0, 0.5, 0.0]},
            {"weight": [[1.0, 2.0, 3.0], [0.0, -1.0, 1.0]], "bias": [0.25, 0.0]}
        ],
        "metadata": {"seed": 3, "samples": {"train": 850, "validation": 150}, "epochs": 10,
            "validation_rmse": [0.001, 0.002], "validation_max_error": [0.004, 0.008],
            "training_seconds": 1.5}}"#;

    #[test]
    fn python_written_file_loads_and_evaluates_by_the_equations() {
        let net = MappingNetwork::from_json_str(PYTHON_FILE).unwrap();
        assert_eq!(net.architecture(), [2, 3, 2]);
        assert!(net.metadata().extra.is_empty());
        // x = ((1.5 - 0.5) / 2, (-1.5 + 0.5) / 4) = (0.5, -0.25); h = relu(0.5, 0.25, -0.25)
        // = (0.5, 0.25, 0); y = (0.5 + 0.5 + 0.25, -0.25) = (1.25, -0.25);
        // q = (10 * 1.25 + 0.1, 100 * -0.25 - 0.2).
        let (q, jacobian) = net.forward_with_jacobian(Vector2::new(1.5, -1.5));
        assert!((q - Vector2::new(12.6, -25.2)).abs().max() < 1e-12, "{q}");
        // Units 1 and 2 of the hidden layer are on: J = diag(10, 100) W2 D W1 diag(1/2, 1/4).
        let expected = Matrix2::new(10.0 * 0.5, 10.0 * 2.0 * 0.25, 0.0, 100.0 * -0.25);
        assert!((jacobian - expected).abs().max() < 1e-12, "{jacobian}");
    }

    #[test]
    fn json_round_trip_is_bit_identical() {
        let net = paper_network();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mapping.json");
        net.save(&path).unwrap();
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "the temporary file must be renamed away");
        let loaded = MappingNetwork::load(&path).unwrap();
        assert_eq!(loaded.weights(), net.weights());
        for psi in random_points(100, 2) {
            assert_eq!(
                loaded.forward(psi).map(f64::to_bits),
                net.forward(psi).map(f64::to_bits)
            );
        }
        // Saving over an existing file replaces it.
        net.save(&path).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), net.to_json_string());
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
    fn batch_equals_single_bit_for_bit() {
        for architecture in [&[2, 32, 16, 2][..], &[2, 5, 2], &[2, 2], &[2, 128, 3, 2]] {
            let net = MappingNetwork::new(random_weights(architecture, 5)).unwrap();
            // 3 whole blocks and a partial one.
            let points = random_points(3 * BLOCK + 5, 6);
            let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
            let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
            let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
            net.forward_batch(&left, &right, &mut pitch, &mut roll);
            for (k, psi) in points.iter().enumerate() {
                let q = net.forward(*psi);
                assert_eq!(
                    pitch[k].to_bits(),
                    q[0].to_bits(),
                    "{architecture:?} point {k}"
                );
                assert_eq!(
                    roll[k].to_bits(),
                    q[1].to_bits(),
                    "{architecture:?} point {k}"
                );
            }
        }
    }

    #[test]
    fn portable_kernels_agree_with_the_fused_ones() {
        let fused = paper_network();
        let mut portable = fused.clone();
        portable.kernel = Kernel::Portable;
        let points = random_points(2 * BLOCK + 3, 11);
        let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
        let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
        let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
        portable.forward_batch(&left, &right, &mut pitch, &mut roll);
        for (k, psi) in points.iter().enumerate() {
            let (q, jacobian) = portable.forward_with_jacobian(*psi);
            assert_eq!(
                [pitch[k], roll[k]],
                [q[0], q[1]],
                "batch == single, point {k}"
            );
            let (q_fused, jacobian_fused) = fused.forward_with_jacobian(*psi);
            // Separate rounding of product and sum: a few ulps of values of order 1.
            assert!((q - q_fused).abs().max() < 1e-13);
            assert!((jacobian - jacobian_fused).abs().max() < 1e-12);
        }
    }

    #[test]
    fn f32_batch_agrees_with_f64_single_point() {
        let mut kernels = vec![paper_network()];
        let mut portable = paper_network();
        portable.kernel = Kernel::Portable;
        kernels.push(portable);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            let mut avx2 = paper_network();
            avx2.kernel = Kernel::Avx2Fma;
            kernels.push(avx2);
        }
        for architecture in [&[2, 5, 2][..], &[2, 2], &[2, 128, 3, 2]] {
            kernels.push(MappingNetwork::new(random_weights(architecture, 12)).unwrap());
        }
        for net in kernels {
            // Whole blocks and a partial one.
            let points = random_points(5 * BLOCK_F32 + 7, 13);
            let left: Vec<f64> = points.iter().map(|p| p[0]).collect();
            let right: Vec<f64> = points.iter().map(|p| p[1]).collect();
            let (mut pitch, mut roll) = (vec![0.0; points.len()], vec![0.0; points.len()]);
            let f32_net = net.clone().with_batch_precision(Precision::F32);
            assert_eq!(f32_net.batch_precision(), Precision::F32);
            f32_net.joint_batch(&left, &right, &mut pitch, &mut roll);
            for (k, psi) in points.iter().enumerate() {
                let q = net.forward(*psi);
                // f32 has a relative rounding of 6e-8 per operation; through a few dozen
                // operations on values of order 1 (|q| < 1 rad, weights of order 1) that is a
                // few 1e-7 rad (3.2e-7 measured on the committed weights), so 1e-5 rad has a
                // 30x margin and is still 30x below the network's own error (~3e-4 rad).
                let error = (pitch[k] - q[0]).abs().max((roll[k] - q[1]).abs());
                assert!(
                    error < 1e-5,
                    "{:?} point {k}: error {error:e}",
                    net.architecture()
                );
            }
        }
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

    fn json_of(w: &NetworkWeights) -> serde_json::Value {
        serde_json::to_value(w).unwrap()
    }

    fn parse_error(value: &serde_json::Value) -> NetworkError {
        MappingNetwork::from_json_str(&value.to_string()).unwrap_err()
    }

    fn build_error(edit: impl FnOnce(&mut NetworkWeights)) -> NetworkError {
        let mut w = random_weights(&[2, 4, 3, 2], 8);
        edit(&mut w);
        MappingNetwork::new(w).unwrap_err()
    }

    fn assert_shape(error: NetworkError, name: &str, want: usize, have: usize) {
        let message = error.to_string();
        match error {
            NetworkError::Shape {
                field,
                expected,
                got,
            } => {
                assert_eq!((field.as_str(), expected, got), (name, want, have));
                assert!(message.contains(name), "{message}");
            }
            other => panic!("expected a Shape error for {name}, got {other:?}"),
        }
    }

    #[test]
    fn wrong_shapes_are_named() {
        assert_shape(
            build_error(|w| {
                w.layers.pop();
            }),
            "layers",
            3,
            2,
        );
        assert_shape(
            build_error(|w| {
                w.layers[1].weight.pop();
            }),
            "layers[1].weight",
            3,
            2,
        );
        assert_shape(
            build_error(|w| w.layers[1].weight[2].push(0.0)),
            "layers[1].weight[2]",
            4,
            5,
        );
        assert_shape(
            build_error(|w| {
                w.layers[2].bias.pop();
            }),
            "layers[2].bias",
            2,
            1,
        );
        assert_shape(build_error(|w| w.input_mean.push(0.0)), "input_mean", 2, 3);
        assert_shape(
            build_error(|w| w.output_std = vec![1.0]),
            "output_std",
            2,
            1,
        );
    }

    #[test]
    fn bad_architectures_are_refused() {
        for architecture in [vec![2], vec![3, 4, 2], vec![2, 4, 1], vec![2, 0, 2]] {
            let error = build_error(|w| w.architecture = architecture.clone());
            assert!(
                matches!(&error, NetworkError::Architecture { architecture: a, .. } if *a == architecture),
                "{error:?}"
            );
        }
        let error = build_error(|w| w.architecture = vec![2, MAX_WIDTH + 1, 2]);
        assert!(
            matches!(error, NetworkError::TooWide { index: 1, width, max: MAX_WIDTH } if width == MAX_WIDTH + 1),
            "{error:?}"
        );
    }

    #[test]
    fn non_finite_numbers_are_named() {
        let error = build_error(|w| w.layers[1].weight[2][3] = f64::NAN);
        assert!(
            error.to_string().contains("layers[1].weight[2][3]"),
            "{error}"
        );
        assert!(matches!(error, NetworkError::NonFinite { .. }));
        let error = build_error(|w| w.layers[0].bias[1] = f64::INFINITY);
        assert!(
            matches!(&error, NetworkError::NonFinite { field } if field == "layers[0].bias[1]")
        );
        let error = build_error(|w| w.output_mean[1] = f64::NEG_INFINITY);
        assert!(matches!(&error, NetworkError::NonFinite { field } if field == "output_mean[1]"));
        let error = build_error(|w| w.metadata.training_seconds = f64::NAN);
        assert!(
            matches!(&error, NetworkError::NonFinite { field } if field == "metadata.training_seconds")
        );
    }

    #[test]
    fn non_positive_std_is_named() {
        for (bad, name) in [(0.0, "input_std[1]"), (-0.5, "input_std[1]")] {
            let error = build_error(|w| w.input_std[1] = bad);
            assert!(error.to_string().contains(name), "{error}");
            assert!(
                matches!(error, NetworkError::NonPositiveStd { value, .. } if value == bad),
                "{error:?}"
            );
        }
        // The same through a file, as a Python producer would write it.
        let mut value = json_of(&random_weights(&[2, 4, 2], 9));
        value["output_std"][0] = 0.0.into();
        let error = parse_error(&value);
        assert!(
            matches!(&error, NetworkError::NonPositiveStd { field, .. } if field == "output_std[0]"),
            "{error:?}"
        );
    }

    #[test]
    fn unknown_activation_is_refused() {
        let error = build_error(|w| w.activation = "tanh".to_owned());
        assert!(error.to_string().contains("tanh"), "{error}");
        assert!(
            matches!(error, NetworkError::UnknownActivation { activation } if activation == "tanh")
        );
    }

    #[test]
    fn malformed_json_is_a_parse_error_naming_the_problem() {
        let good = json_of(&random_weights(&[2, 4, 2], 10));
        let text = good.to_string();

        let mut missing = good.clone();
        missing.as_object_mut().unwrap().remove("input_std");
        let error = parse_error(&missing);
        assert!(matches!(error, NetworkError::Parse { .. }), "{error:?}");
        assert!(error.to_string().contains("input_std"), "{error}");

        let mut unknown = good.clone();
        unknown["learning_rate"] = 0.1.into();
        let error = parse_error(&unknown);
        assert!(error.to_string().contains("learning_rate"), "{error}");

        let mut unknown_in_metadata = good.clone();
        unknown_in_metadata["metadata"]["sead"] = 1.into();
        assert!(
            parse_error(&unknown_in_metadata)
                .to_string()
                .contains("sead")
        );

        let mut missing_in_layer = good.clone();
        missing_in_layer["layers"][0]
            .as_object_mut()
            .unwrap()
            .remove("bias");
        assert!(parse_error(&missing_in_layer).to_string().contains("bias"));

        // Python's json.dump writes NaN and Infinity literally; JSON forbids them.
        let first_bias = good["layers"][0]["bias"][0].to_string();
        for literal in ["NaN", "Infinity", "1e400"] {
            let bad = text.replacen(&first_bias, literal, 1);
            assert_ne!(bad, text);
            let error = MappingNetwork::from_json_str(&bad).unwrap_err();
            assert!(
                matches!(error, NetworkError::Parse { .. }),
                "{literal}: {error:?}"
            );
        }

        let error = MappingNetwork::from_json_str("{\"architecture\": [2, 2]").unwrap_err();
        assert!(error.to_string().contains("a JSON string"), "{error}");
    }

    #[test]
    fn missing_file_is_an_io_error_naming_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("absent.json");
        let error = MappingNetwork::load(&path).unwrap_err();
        assert!(matches!(&error, NetworkError::Io { path: p, .. } if *p == path));
        assert!(error.to_string().contains("absent.json"), "{error}");

        let error = paper_network()
            .save(dir.path().join("no_such_dir").join("x.json"))
            .unwrap_err();
        assert!(matches!(error, NetworkError::Io { .. }), "{error:?}");
    }

    #[test]
    fn file_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.json");
        fs::write(&path, "{").unwrap();
        let error = MappingNetwork::load(&path).unwrap_err();
        assert!(error.to_string().contains("broken.json"), "{error}");
    }
}
