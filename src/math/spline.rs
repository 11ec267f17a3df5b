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
}

#[cfg(test)]
mod tests {
    use super::*;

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
