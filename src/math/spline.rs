//! A clamped cubic spline y(t) and its derivative: the joint reference of Fig. 6 and the
//! mapping report's test trajectories (Fig. 3) are drawn through waypoints with it.
//!
//! A clamped cubic spline through knots (t_i, y_i) with given end slopes is C2: on each
//! interval it is a cubic in t, and the second derivatives M_i at the knots solve the
//! tridiagonal system
//! h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (s_i - s_{i-1}),
//! s_i = (y_{i+1} - y_i) / h_i, with the end rows set by the clamped slopes. Written by hand
//! (a Thomas solve, 40 lines): the spline crates on the registry offer Catmull-Rom and Bezier
//! keys but not a clamped C2 interpolant with its derivative.

/// Errors in building a spline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// Fewer than two knots.
    #[error("a spline needs at least two knots, got {0}")]
    TooFewKnots(usize),
    /// Times and values differ in length.
    #[error("{times} knot times but {values} knot values")]
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of values.
        values: usize,
    },
    /// Knot times must increase strictly.
    #[error("knot times must increase strictly (knot {index} at t = {time})")]
    NotIncreasing {
        /// The first offending knot.
        index: usize,
        /// Its time.
        time: f64,
    },
    /// NaN or infinity in the knots.
    #[error("knot {index} is not finite")]
    NonFinite {
        /// The offending knot.
        index: usize,
    },
}

/// A clamped cubic spline y(t); constant (at the end values) outside the knot span.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl CubicSpline {
    /// A spline through (t_i, y_i) with zero slope at both ends (the move starts and ends at
    /// rest).
    ///
    /// # Errors
    /// [`SplineError`] for fewer than two knots, mismatched lengths, non-increasing times or
    /// non-finite values.
    pub fn clamped(t: &[f64], y: &[f64]) -> Result<Self, SplineError> {
        if t.len() != y.len() {
            return Err(SplineError::LengthMismatch {
                times: t.len(),
                values: y.len(),
            });
        }
        let n = t.len();
        if n < 2 {
            return Err(SplineError::TooFewKnots(n));
        }
        for i in 0..n {
            if !(t[i].is_finite() && y[i].is_finite()) {
                return Err(SplineError::NonFinite { index: i });
            }
            if i > 0 && t[i] <= t[i - 1] {
                return Err(SplineError::NotIncreasing {
                    index: i,
                    time: t[i],
                });
            }
        }
        let h: Vec<f64> = (0..n - 1).map(|i| t[i + 1] - t[i]).collect();
        let s: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        // Tridiagonal system for M (sub a, diag b, super c, rhs d); clamped slopes 0 at ends.
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        b[0] = 2.0 * h[0];
        c[0] = h[0];
        d[0] = 6.0 * s[0];
        for i in 1..n - 1 {
            a[i] = h[i - 1];
            b[i] = 2.0 * (h[i - 1] + h[i]);
            c[i] = h[i];
            d[i] = 6.0 * (s[i] - s[i - 1]);
        }
        a[n - 1] = h[n - 2];
        b[n - 1] = 2.0 * h[n - 2];
        d[n - 1] = -6.0 * s[n - 2];
        for i in 1..n {
            let w = a[i] / b[i - 1];
            b[i] -= w * c[i - 1];
            d[i] -= w * d[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = d[n - 1] / b[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
        }
        Ok(Self {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        })
    }

    /// Value and first derivative at time `time`.
    pub fn eval(&self, time: f64) -> (f64, f64) {
        let n = self.t.len();
        if time <= self.t[0] {
            return (self.y[0], 0.0);
        }
        if time >= self.t[n - 1] {
            return (self.y[n - 1], 0.0);
        }
        let i = self.t.partition_point(|&k| k <= time) - 1;
        let h = self.t[i + 1] - self.t[i];
        let (a, b) = ((self.t[i + 1] - time) / h, (time - self.t[i]) / h);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let y = a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let dy = (self.y[i + 1] - self.y[i]) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0
            + (3.0 * b * b - 1.0) / 6.0 * h * m1;
        (y, dy)
    }

    /// The least and the greatest value over `[from, to]`, each with the time it takes it:
    /// ((t_min, y_min), (t_max, y_max)). Exact: the candidates are the window's ends, the
    /// knots inside it and the turning points of each cubic piece (where its derivative, a
    /// quadratic, is zero), so an extreme between two sampled instants is not missed.
    pub fn extrema(&self, from: f64, to: f64) -> ((f64, f64), (f64, f64)) {
        let mut times = vec![from, to];
        for i in 0..self.t.len() - 1 {
            let (t0, h) = (self.t[i], self.t[i + 1] - self.t[i]);
            times.push(t0);
            // dy/dt at b = (t - t0) / h: A b^2 + B b + C (from `eval`'s derivative).
            let (m0, m1) = (self.m[i], self.m[i + 1]);
            let s = (self.y[i + 1] - self.y[i]) / h;
            let (a, b, c) = (0.5 * h * (m1 - m0), h * m0, s - h * m0 / 3.0 - h * m1 / 6.0);
            let mut roots = [f64::NAN; 2];
            if a.abs() > 1e-12 * (b.abs() + c.abs()) {
                let disc = b * b - 4.0 * a * c;
                if disc >= 0.0 {
                    // The stable pair of roots (no cancellation).
                    let q = -0.5 * (b + b.signum() * disc.sqrt());
                    roots = [q / a, if q != 0.0 { c / q } else { 0.0 }];
                }
            } else if b != 0.0 {
                roots[0] = -c / b;
            }
            for r in roots {
                if r > 0.0 && r < 1.0 {
                    times.push(t0 + r * h);
                }
            }
        }
        times.push(self.t[self.t.len() - 1]);
        let mut lo = (from, self.eval(from).0);
        let mut hi = lo;
        for t in times.into_iter().filter(|t| (from..=to).contains(t)) {
            let y = self.eval(t).0;
            if y < lo.1 {
                lo = (t, y);
            }
            if y > hi.1 {
                hi = (t, y);
            }
        }
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extrema_are_those_of_a_dense_sampling_and_found_between_the_knots() {
        let s = CubicSpline::clamped(&[0.3, 0.31, 0.32, 0.33], &[0.0, 0.34, 0.34, 0.0]).unwrap();
        let ((_, lo), (t_hi, hi)) = s.extrema(0.0, 1.0);
        let dense = (0..=300_000)
            .map(|k| s.eval(0.3 + k as f64 * 1e-7).0)
            .fold(f64::NEG_INFINITY, f64::max);
        // The plateau between two equal knots bulges above them.
        assert!(hi > 0.34 + 0.05, "{hi}");
        assert!(hi >= dense && hi - dense < 1e-12, "{hi} vs {dense}");
        assert!((0.31..0.32).contains(&t_hi), "{t_hi}");
        assert_eq!(lo, 0.0);
        // A window: only what lies inside it.
        let ((_, lo), (_, hi)) = s.extrema(0.0, 0.305);
        assert_eq!((lo, hi), (0.0, s.eval(0.305).0));
        let wavy = CubicSpline::clamped(&[0.0, 0.5, 1.2, 2.0], &[0.1, -0.3, 0.4, 0.0]).unwrap();
        let ((_, lo), (_, hi)) = wavy.extrema(-1.0, 3.0);
        let samples: Vec<f64> = (0..=200_000)
            .map(|k| wavy.eval(k as f64 * 1e-5).0)
            .collect();
        let (slo, shi) = samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
                (a.min(y), b.max(y))
            });
        assert!(lo <= slo && slo - lo < 1e-9, "{lo} vs {slo}");
        assert!(hi >= shi && hi - shi < 1e-9, "{hi} vs {shi}");
    }

    #[test]
    fn passes_through_knots_with_zero_end_slopes() {
        let t = [0.0, 0.4, 1.0, 1.7];
        let y = [0.0, 0.3, -0.2, 0.1];
        let s = CubicSpline::clamped(&t, &y).unwrap();
        for i in 0..t.len() {
            assert!((s.eval(t[i]).0 - y[i]).abs() < 1e-12);
        }
        assert!(s.eval(1e-9).1.abs() < 1e-6);
        assert!(s.eval(1.7 - 1e-9).1.abs() < 1e-6);
    }

    #[test]
    fn derivative_matches_finite_differences() {
        let s = CubicSpline::clamped(&[0.0, 0.5, 1.2, 2.0], &[0.1, -0.3, 0.4, 0.0]).unwrap();
        for &t in &[0.1, 0.6, 1.5, 1.9] {
            let h = 1e-6;
            let fd = (s.eval(t + h).0 - s.eval(t - h).0) / (2.0 * h);
            assert!((s.eval(t).1 - fd).abs() < 1e-6);
        }
    }

    #[test]
    fn two_knots_give_a_smooth_step() {
        let s = CubicSpline::clamped(&[8.0, 8.5], &[0.0, 0.2]).unwrap();
        assert!((s.eval(8.25).0 - 0.1).abs() < 1e-12);
        assert_eq!(s.eval(7.0), (0.0, 0.0));
        assert_eq!(s.eval(9.0), (0.2, 0.0));
    }

    #[test]
    fn bad_knots_are_refused() {
        assert_eq!(
            CubicSpline::clamped(&[0.0], &[1.0]),
            Err(SplineError::TooFewKnots(1))
        );
        assert!(matches!(
            CubicSpline::clamped(&[0.0, 0.0], &[1.0, 2.0]),
            Err(SplineError::NotIncreasing { index: 1, .. })
        ));
        assert!(matches!(
            CubicSpline::clamped(&[0.0, 1.0], &[f64::NAN, 2.0]),
            Err(SplineError::NonFinite { index: 0 })
        ));
    }
}
