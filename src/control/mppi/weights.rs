//! Eq. (4)'s weights in lanes: the smallest finite cost, exp(-(S_n - S_min) / lambda) and their
//! sum, eight rollouts per step of each loop, so that the compiler vectorises them (the
//! AVX-512, AVX2 and plain x86-64 builds of one source, picked at run time by `multiversion`).
//! Each lane keeps its own partial sum and the lanes are added in a fixed order, so the
//! weights are the same bits on every CPU and for every build.

use multiversion::multiversion;

use crate::math::exp::exp_nonpositive;

/// Rollouts per step of the loops (one AVX-512 register of f64).
const LANES: usize = 8;

/// Eq. (4)'s weights: w_n = exp(-(S_n - S_min)/lambda) / sum_m exp(-(S_m - S_min)/lambda).
///
/// Non-finite costs (NaN or inf) get weight 0. Subtracting S_min, the smallest finite cost,
/// makes the best rollout's term exactly 1, so the sum is >= 1 and the division is safe for
/// any costs, even ~1e12 or all carrying the same 1e6 limit penalty. A term below e^-708 is
/// 0 (`exp_nonpositive`). Returns the number of rollouts with a finite cost; if it is 0, all
/// weights are 0.
pub(super) fn path_integral_weights(costs: &[f64], temperature: f64, weights: &mut [f64]) -> usize {
    assert_eq!(costs.len(), weights.len(), "one weight per cost");
    let min = finite_min(costs);
    if !min.is_finite() {
        weights.fill(0.0);
        return 0;
    }
    let (finite, sum) = unnormalised(costs, min, -1.0 / temperature, weights);
    scale(weights, 1.0 / sum);
    finite
}

/// The lanes' partial results combined in one fixed order, ((0+1)+(2+3))+((4+5)+(6+7)).
#[inline(always)]
fn combine(lanes: [f64; LANES], op: impl Fn(f64, f64) -> f64) -> f64 {
    let pair = |a: usize| op(lanes[a], lanes[a + 1]);
    op(op(pair(0), pair(2)), op(pair(4), pair(6)))
}

/// The smallest finite cost, +inf if there is none.
#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2+fma"))]
fn finite_min(costs: &[f64]) -> f64 {
    finite_min_lanes(costs)
}

#[inline(always)]
fn finite_min_lanes(costs: &[f64]) -> f64 {
    let mut lanes = [f64::INFINITY; LANES];
    let blocks = costs.chunks_exact(LANES);
    let rest = blocks.remainder();
    let lower = |m: f64, s: f64| if s.is_finite() && s < m { s } else { m };
    for block in blocks {
        for l in 0..LANES {
            lanes[l] = lower(lanes[l], block[l]);
        }
    }
    for (l, &s) in rest.iter().enumerate() {
        lanes[l] = lower(lanes[l], s);
    }
    combine(lanes, f64::min)
}

/// w_n = exp((S_n - S_min) * factor) for finite S_n, else 0; returns the number of finite
/// costs and the sum of the w_n.
#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2+fma"))]
fn unnormalised(costs: &[f64], min: f64, factor: f64, weights: &mut [f64]) -> (usize, f64) {
    unnormalised_lanes(costs, min, factor, weights)
}

#[inline(always)]
fn unnormalised_lanes(costs: &[f64], min: f64, factor: f64, weights: &mut [f64]) -> (usize, f64) {
    // One element-wise pass (the loop the compiler vectorises), then the sum in lanes.
    for (w, &s) in weights.iter_mut().zip(costs) {
        let term = exp_nonpositive((s - min) * factor);
        *w = if s.is_finite() { term } else { 0.0 };
    }
    let finite = costs.iter().filter(|s| s.is_finite()).count();
    let mut sums = [0.0; LANES];
    let blocks = weights.chunks_exact(LANES);
    let rest = blocks.remainder();
    for block in blocks {
        for l in 0..LANES {
            sums[l] += block[l];
        }
    }
    for (l, &w) in rest.iter().enumerate() {
        sums[l] += w;
    }
    (finite, combine(sums, |a, b| a + b))
}

/// w_n *= factor.
#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2+fma"))]
fn scale(weights: &mut [f64], factor: f64) {
    for w in weights {
        *w *= factor;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The definition, term by term with std's exp.
    fn reference(costs: &[f64], temperature: f64) -> Vec<f64> {
        let min = costs
            .iter()
            .copied()
            .filter(|s| s.is_finite())
            .fold(f64::INFINITY, f64::min);
        let terms: Vec<f64> = costs
            .iter()
            .map(|&s| {
                if s.is_finite() {
                    (-(s - min) / temperature).exp()
                } else {
                    0.0
                }
            })
            .collect();
        let sum: f64 = terms.iter().sum();
        terms.iter().map(|t| t / sum).collect()
    }

    fn costs(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| match i % 11 {
                3 => f64::INFINITY,
                7 => f64::NAN,
                _ => 5.0 + ((i * 7919) % 1000) as f64 * 1e-3,
            })
            .collect()
    }

    #[test]
    fn match_the_definition_for_every_length() {
        for n in [1, 2, 7, 8, 9, 16, 17, 200, 201] {
            let c = costs(n);
            let mut w = vec![f64::NAN; n];
            let finite = path_integral_weights(&c, 0.05, &mut w);
            assert_eq!(finite, c.iter().filter(|s| s.is_finite()).count(), "n {n}");
            for (i, (a, b)) in w.iter().zip(reference(&c, 0.05)).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-15 * b.max(1e-300),
                    "n {n}, i {i}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn the_dispatched_build_gives_the_plain_builds_bits() {
        // `multiversion` does not expose its clones: the build this CPU picks (AVX-512 on the
        // development VM) is held against the plain inline body; the AVX2 clone is the same
        // source, and without FMA its IEEE operations give the same bits.
        let c = costs(201);
        let (mut fast, mut portable) = (vec![0.0; 201], vec![0.0; 201]);
        let min = finite_min(&c);
        assert_eq!(min.to_bits(), finite_min_lanes(&c).to_bits());
        let a = unnormalised(&c, min, -20.0, &mut fast);
        let b = unnormalised_lanes(&c, min, -20.0, &mut portable);
        assert_eq!(a.0, b.0);
        assert_eq!(a.1.to_bits(), b.1.to_bits());
        assert!(
            fast.iter()
                .zip(&portable)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
}
