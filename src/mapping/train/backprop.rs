//! The network as training sees it: one flat parameter vector ([`Shape`] says where each
//! layer sits), batches of samples as columns of a [`Workspace`], the forward pass and the
//! hand-written backpropagation of the module docs, in fixed-order vectorised sums.

use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

use super::data::Dataset;
use crate::mapping::network::{Activation, Tanh, madd};

/// Points per vector chunk in the training kernels; batch buffers are padded to a multiple.
const CHUNK: usize = 16;

/// Where each layer's parameters sit in the flat parameter vector: `W_l` row-major
/// (outputs x inputs), then `b_l`.
#[derive(Debug, Clone)]
pub(super) struct Shape {
    pub(super) widths: Vec<usize>,
    /// The hidden layers' activation.
    pub(super) activation: Activation,
    pub(super) weight_at: Vec<usize>,
    pub(super) bias_at: Vec<usize>,
    pub(super) len: usize,
}

impl Shape {
    pub(super) fn new(widths: &[usize], activation: Activation) -> Self {
        let (mut weight_at, mut bias_at, mut len) = (Vec::new(), Vec::new(), 0);
        for pair in widths.windows(2) {
            weight_at.push(len);
            len += pair[0] * pair[1];
            bias_at.push(len);
            len += pair[1];
        }
        Self {
            widths: widths.to_vec(),
            activation,
            weight_at,
            bias_at,
            len,
        }
    }

    pub(super) fn layers(&self) -> usize {
        self.widths.len() - 1
    }

    /// `W ~ N(0, gain / fan_in)`, biases 0: He's gain 2 for ReLU layers (half the units are
    /// off), 1 for tanh layers (slope 1 at 0) and the linear output layer.
    pub(super) fn he_initialisation(&self, rng: &mut Pcg64) -> Vec<f64> {
        let mut params = vec![0.0; self.len];
        let hidden_gain = match self.activation {
            Activation::Relu => 2.0,
            Activation::Tanh => 1.0,
        };
        for l in 0..self.layers() {
            let (inputs, outputs) = (self.widths[l], self.widths[l + 1]);
            let gain = if l + 1 < self.layers() {
                hidden_gain
            } else {
                1.0
            };
            let scale = (gain / inputs as f64).sqrt();
            for w in &mut params[self.weight_at[l]..self.weight_at[l] + inputs * outputs] {
                let unit: f64 = StandardNormal.sample(rng);
                *w = scale * unit;
            }
        }
        params
    }
}

/// Per-batch buffers, allocated once: activations `h_l` and deltas, each `width x cols`
/// row-major with `cols` a multiple of [`CHUNK`].
pub(super) struct Workspace {
    pub(super) cols: usize,
    pub(super) h: Vec<Vec<f64>>,
    delta: Vec<Vec<f64>>,
    pub(super) target: [Vec<f64>; 2],
}

impl Workspace {
    pub(super) fn new(shape: &Shape, cols: usize) -> Self {
        let cols = cols.div_ceil(CHUNK) * CHUNK;
        Self {
            cols,
            h: shape.widths.iter().map(|&n| vec![0.0; n * cols]).collect(),
            delta: shape.widths.iter().map(|&n| vec![0.0; n * cols]).collect(),
            target: [vec![0.0; cols], vec![0.0; cols]],
        }
    }

    /// Copies the samples of `set` at `indices` into the first columns of the input and
    /// target rows and zeroes the rest; returns how many were copied.
    pub(super) fn load(&mut self, set: &Dataset, indices: impl Iterator<Item = usize>) -> usize {
        let cols = self.cols;
        let mut count = 0;
        for (p, i) in indices.enumerate() {
            self.h[0][p] = set.x[0][i];
            self.h[0][cols + p] = set.x[1][i];
            self.target[0][p] = set.t[0][i];
            self.target[1][p] = set.t[1][i];
            count = p + 1;
        }
        for p in count..cols {
            self.h[0][p] = 0.0;
            self.h[0][cols + p] = 0.0;
            self.target[0][p] = 0.0;
            self.target[1][p] = 0.0;
        }
        count
    }
}

/// Forward pass over the loaded columns of `ws`: fills `ws.h[1..]`.
#[inline(always)]
pub(super) fn forward<const FUSED: bool>(shape: &Shape, params: &[f64], ws: &mut Workspace) {
    let cols = ws.cols;
    for l in 0..shape.layers() {
        let (inputs, outputs) = (shape.widths[l], shape.widths[l + 1]);
        let w = &params[shape.weight_at[l]..shape.weight_at[l] + inputs * outputs];
        let b = &params[shape.bias_at[l]..shape.bias_at[l] + outputs];
        let hidden = (l + 1 < shape.layers()).then_some(shape.activation);
        let (before, after) = ws.h.split_at_mut(l + 1);
        let (input, output) = (&before[l], &mut after[0]);
        for c in (0..cols).step_by(CHUNK) {
            for j in 0..outputs {
                let row = &w[j * inputs..(j + 1) * inputs];
                let mut acc = [b[j]; CHUNK];
                for (i, &wji) in row.iter().enumerate() {
                    let x = &input[i * cols + c..i * cols + c + CHUNK];
                    for k in 0..CHUNK {
                        acc[k] = madd::<FUSED, f64>(wji, x[k], acc[k]);
                    }
                }
                match hidden {
                    Some(Activation::Relu) => acc = acc.map(|z| if z < 0.0 { 0.0 } else { z }),
                    Some(Activation::Tanh) => {
                        // A plain loop: `map` with this body is not vectorised.
                        for z in &mut acc {
                            *z = z.tanh_k::<FUSED>();
                        }
                    }
                    None => {}
                }
                output[j * cols + c..j * cols + c + CHUNK].copy_from_slice(&acc);
            }
        }
    }
}

/// Loss L of the first `count` loaded columns (the module docs' equation); its gradient is
/// added to `grad`.
#[inline(always)]
pub(super) fn loss_and_gradient<const FUSED: bool>(
    shape: &Shape,
    params: &[f64],
    ws: &mut Workspace,
    count: usize,
    grad: &mut [f64],
) -> f64 {
    forward::<FUSED>(shape, params, ws);
    let cols = ws.cols;
    let top = shape.layers();
    let scale = 1.0 / count as f64;
    let mut loss = 0.0;
    for k in 0..2 {
        for p in 0..cols {
            let d = if p < count {
                ws.h[top][k * cols + p] - ws.target[k][p]
            } else {
                0.0
            };
            loss += d * d;
            ws.delta[top][k * cols + p] = d * scale;
        }
    }

    for l in (0..top).rev() {
        let (inputs, outputs) = (shape.widths[l], shape.widths[l + 1]);
        let w_at = shape.weight_at[l];
        let b_at = shape.bias_at[l];
        let (delta_below, delta_above) = ws.delta.split_at_mut(l + 1);
        let delta = &delta_above[0];
        let input = &ws.h[l];
        // dL/dW_l = delta_l h_{l-1}^T and dL/db_l: sums over columns, in CHUNK lanes.
        for j in 0..outputs {
            let dj = &delta[j * cols..(j + 1) * cols];
            grad[b_at + j] += lane_sum::<FUSED>(dj, None);
            for i in 0..inputs {
                grad[w_at + j * inputs + i] +=
                    lane_sum::<FUSED>(dj, Some(&input[i * cols..(i + 1) * cols]));
            }
        }
        if l == 0 {
            break; // No delta is needed for the inputs.
        }
        // delta_{l-1} = (W_l^T delta_l) * sigma'(z_{l-1}): [h_{l-1} > 0] for ReLU,
        // 1 - h_{l-1}^2 for tanh.
        let w = &params[w_at..w_at + inputs * outputs];
        let below = &mut delta_below[l];
        for c in (0..cols).step_by(CHUNK) {
            for i in 0..inputs {
                let mut acc = [0.0; CHUNK];
                for j in 0..outputs {
                    let wji = w[j * inputs + i];
                    let d = &delta[j * cols + c..j * cols + c + CHUNK];
                    for k in 0..CHUNK {
                        acc[k] = madd::<FUSED, f64>(wji, d[k], acc[k]);
                    }
                }
                let h = &input[i * cols + c..i * cols + c + CHUNK];
                let out = &mut below[i * cols + c..i * cols + c + CHUNK];
                match shape.activation {
                    Activation::Relu => {
                        for k in 0..CHUNK {
                            out[k] = if h[k] > 0.0 { acc[k] } else { 0.0 };
                        }
                    }
                    Activation::Tanh => {
                        for k in 0..CHUNK {
                            out[k] = acc[k] * (1.0 - h[k] * h[k]);
                        }
                    }
                }
            }
        }
    }
    loss / (2 * count.max(1)) as f64
}

/// sum_p a[p] * b[p] (or sum_p a[p] without `b`) in CHUNK independent lanes, reduced in a
/// fixed order: vectorised and deterministic.
#[inline(always)]
fn lane_sum<const FUSED: bool>(a: &[f64], b: Option<&[f64]>) -> f64 {
    let mut acc = [0.0; CHUNK];
    match b {
        Some(b) => {
            for (x, y) in a.chunks_exact(CHUNK).zip(b.chunks_exact(CHUNK)) {
                for k in 0..CHUNK {
                    acc[k] = madd::<FUSED, f64>(x[k], y[k], acc[k]);
                }
            }
        }
        None => {
            for x in a.chunks_exact(CHUNK) {
                for k in 0..CHUNK {
                    acc[k] += x[k];
                }
            }
        }
    }
    acc.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::train::data::Scaling;
    use crate::mapping::train::tests::random_samples;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn gradient_matches_finite_differences() {
        for activation in [Activation::Relu, Activation::Tanh] {
            gradient_matches_finite_differences_with(activation);
        }
    }

    fn gradient_matches_finite_differences_with(activation: Activation) {
        let samples = random_samples(40, 1);
        let indices: Vec<usize> = (0..40).collect();
        let scaling = Scaling::of(&samples, &indices).unwrap();
        let set = Dataset::new(&samples, &indices, &scaling);
        let shape = Shape::new(&[2, 7, 5, 2], activation);
        let mut rng = Pcg64::seed_from_u64(2);
        let mut params = shape.he_initialisation(&mut rng);
        for b in 0..shape.layers() {
            for v in &mut params[shape.bias_at[b]..shape.bias_at[b] + shape.widths[b + 1]] {
                *v = 0.1 * rng.random_range(-1.0..1.0);
            }
        }
        let mut ws = Workspace::new(&shape, 40);
        let loss_at = |p: &[f64], ws: &mut Workspace, grad: &mut [f64]| {
            let count = ws.load(&set, 0..40);
            grad.fill(0.0);
            loss_and_gradient::<false>(&shape, p, ws, count, grad)
        };
        let mut grad = vec![0.0; shape.len];
        loss_at(&params, &mut ws, &mut grad);
        let mut scratch = vec![0.0; shape.len];
        let step = 1e-6;
        for k in 0..shape.len {
            let mut plus = params.clone();
            plus[k] += step;
            let mut minus = params.clone();
            minus[k] -= step;
            let numeric = (loss_at(&plus, &mut ws, &mut scratch)
                - loss_at(&minus, &mut ws, &mut scratch))
                / (2.0 * step);
            // Central differences: O(step^2) truncation plus rounding eps * L / step ~ 1e-10;
            // a ReLU kink crossed within +-step would show as a large outlier.
            assert!(
                (numeric - grad[k]).abs() < 1e-7 * (1.0 + grad[k].abs()),
                "{activation:?} parameter {k}: analytic {} numeric {numeric}",
                grad[k]
            );
        }
    }
}
