//! The weights file of the module docs: the types that mirror it field for field, reading,
//! checking and atomically writing it, and [`NetworkError`], why a file or a value was
//! refused.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Activation, MAX_WIDTH, MappingNetwork};

/// The paper's activation (Eq. 7), what a file without the `activation` key holds.
pub const ACTIVATION: &str = "relu";
/// The largest joint estimate a usable network gives inside its training range, rad: the
/// ankle moves less than 1 rad, and a toy network of the tests reaches a few hundred, so
/// 10^4 rad can only be an overflow or corrupt weights.
pub const MAX_ESTIMATE_RAD: f64 = 1e4;
/// The committed weights file, relative to a checkout.
pub const DEFAULT_WEIGHTS: &str = "assets/mapping_nn.json";
/// The committed weights, compiled into the binary: [`MappingNetwork::load`] of
/// [`DEFAULT_WEIGHTS`] uses them where no such file exists.
pub const BUNDLED_WEIGHTS_JSON: &str = include_str!("../../../assets/mapping_nn.json");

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
    /// The network's estimates are not usable: non-finite, or absurd (beyond
    /// [`MAX_ESTIMATE_RAD`]) somewhere in the range of its training inputs (weights so large
    /// that they overflow, for one).
    #[error(
        "the network's estimate at psi = ({}, {}) rad is ({}, {}) rad: not a joint angle (weights that overflow or are corrupt?)",
        psi[0], psi[1], q[0], q[1]
    )]
    Unusable {
        /// The actuator angles probed, rad.
        psi: [f64; 2],
        /// The estimate found, rad.
        q: [f64; 2],
    },
    /// The f32 batch kernel (the MPPI rollouts' path) gives a non-finite or absurd estimate
    /// where the f64 one does not: weights finite in f64 that overflow f32.
    #[error(
        "the network's f32 estimate (the MPPI rollouts' kernel) at psi = ({}, {}) rad is ({}, {}) \
         rad: its weights overflow f32 (every rollout would be dropped)",
        psi[0], psi[1], q[0], q[1]
    )]
    UnusableF32 {
        /// The actuator angles probed, rad.
        psi: [f64; 2],
        /// The f32 estimate, rad.
        q: [f64; 2],
    },
    /// An output does not change over the probe: a constant network maps nothing.
    #[error(
        "the network's {output} estimate is constant ({value} rad, to within {spread:e} rad) over \
         its inputs' range: not a mapping (zero or dead weights?)"
    )]
    Constant {
        /// "pitch" or "roll".
        output: &'static str,
        /// The value it holds, rad.
        value: f64,
        /// Its spread over the probe, rad.
        spread: f64,
    },
    /// An estimate inside the ankle's workspace lies outside the joint range by more than
    /// [`super::MAX_RANGE_EXCESS_RAD`].
    #[error(
        "the network's {joint} estimate at psi = ({}, {}) rad (the pose q = ({}, {}) rad, \
         inside the joint range) is {estimate} rad{precision}, outside the joint range [{}, {}] \
         rad by more than {margin} rad: not a mapping of this ankle (an output bias, or \
         weights of another model?)",
        psi[0], psi[1], q[0], q[1], range[0], range[1]
    )]
    OutsideJointRange {
        /// "pitch" or "roll".
        joint: &'static str,
        /// The actuator angles probed, rad.
        psi: [f64; 2],
        /// The pose they are the exact inverse of, rad.
        q: [f64; 2],
        /// The estimate, rad.
        estimate: f64,
        /// The joint's range, rad.
        range: [f64; 2],
        /// The margin allowed, rad.
        margin: f64,
        /// "" for the f64 path, " in f32" for the rollouts' kernel.
        precision: &'static str,
    },
    /// The network misses the accuracy bound against the exact map of the plant it is loaded
    /// for (a network trained for another robot, or a training that did not converge).
    #[error(
        "the network's joint estimate misses the exact map of this robot's model by an RMSE \
         of ({pitch_mrad:.2}, {roll_mrad:.2}) mrad (pitch, roll) over {poses} poses of the joint \
         range; the bound is {bound_mrad} mrad (the paper's Fig. 3): train one for this robot \
         (`ankle-mppi dataset --robot R` then `ankle-mppi train --robot R`, docs/robots.md), \
         or use mapping = \"exact\""
    )]
    Inaccurate {
        /// Pitch RMSE, mrad.
        pitch_mrad: f64,
        /// Roll RMSE, mrad.
        roll_mrad: f64,
        /// Poses compared.
        poses: usize,
        /// The bound, mrad.
        bound_mrad: f64,
    },
    /// A normalisation standard deviation is zero or negative.
    #[error("{field} = {value} must be > 0")]
    NonPositiveStd {
        /// e.g. `input_std[1]`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// `activation` is not one of [`Activation::ALL`].
    #[error("unknown activation {activation:?} (known: \"relu\", \"tanh\")")]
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
    /// Hidden-layer activation, `"relu"` (the paper's) or `"tanh"` ([`Activation::name`]); a
    /// file without the key holds [`ACTIVATION`], ReLU.
    #[serde(default = "default_activation")]
    pub activation: String,
    /// Mean of (left, right) over the training inputs, rad.
    pub input_mean: Vec<f64>,
    /// Standard deviation of (left, right) over the training inputs, rad.
    pub input_std: Vec<f64>,
    /// Mean of (pitch, roll) over the training targets, rad.
    pub output_mean: Vec<f64>,
    /// Standard deviation of (pitch, roll) over the training targets, rad.
    pub output_std: Vec<f64>,
    /// Dense layers, input side first; all but the last are followed by `activation`.
    pub layers: Vec<LayerWeights>,
    /// Provenance.
    pub metadata: Metadata,
}

impl MappingNetwork {
    /// Reads and checks a weights file. [`DEFAULT_WEIGHTS`] where no such file exists (the
    /// binary run from another folder) is the committed network compiled into the binary.
    ///
    /// # Errors
    /// [`NetworkError::Io`] if the file cannot be read, otherwise as
    /// [`MappingNetwork::from_json_str`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, NetworkError> {
        let path = path.as_ref();
        if path == Path::new(DEFAULT_WEIGHTS) && !path.exists() {
            // Outside a checkout: the copy compiled into the binary.
            return Self::parse(BUNDLED_WEIGHTS_JSON, format!("{DEFAULT_WEIGHTS} (bundled)"));
        }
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
}

fn default_activation() -> String {
    ACTIVATION.to_owned()
}

/// The activation `w` names; [`NetworkError::UnknownActivation`] if none.
pub(super) fn activation_of(w: &NetworkWeights) -> Result<Activation, NetworkError> {
    Activation::from_name(&w.activation).ok_or_else(|| NetworkError::UnknownActivation {
        activation: w.activation.clone(),
    })
}

pub(super) fn validate(w: &NetworkWeights) -> Result<(), NetworkError> {
    activation_of(w)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::network::tests::{paper_network, random_points, random_weights};
    use nalgebra::{Matrix2, Vector2};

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
        let error = build_error(|w| w.activation = "sigmoid".to_owned());
        assert!(
            matches!(&error, NetworkError::UnknownActivation { activation } if activation == "sigmoid")
        );
        let message = error.to_string();
        assert!(
            message.contains("sigmoid") && message.contains("tanh"),
            "{message}"
        );
    }

    #[test]
    fn a_file_without_activation_loads_as_relu_bit_for_bit() {
        // The committed network with its "activation" key removed: the same network.
        let committed = MappingNetwork::from_json_str(BUNDLED_WEIGHTS_JSON).unwrap();
        assert_eq!(committed.activation(), Activation::Relu);
        let mut value: serde_json::Value = serde_json::from_str(BUNDLED_WEIGHTS_JSON).unwrap();
        assert!(
            value
                .as_object_mut()
                .unwrap()
                .remove("activation")
                .is_some()
        );
        let old = MappingNetwork::from_json_str(&value.to_string()).unwrap();
        assert_eq!(old.weights(), committed.weights());
        for psi in random_points(200, 21) {
            let (a, b) = (
                old.forward_with_jacobian(psi),
                committed.forward_with_jacobian(psi),
            );
            assert_eq!(a.0.map(f64::to_bits), b.0.map(f64::to_bits));
            assert_eq!(a.1.map(f64::to_bits), b.1.map(f64::to_bits));
        }
        // Writing it back gives the committed text: the key is always written.
        assert_eq!(committed.to_json_string(), BUNDLED_WEIGHTS_JSON);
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
