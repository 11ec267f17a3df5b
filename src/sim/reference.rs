//! Reference trajectories in joint space (the q^d of the paper's experiments): a step, a
//! clamped cubic spline through waypoints ([`crate::math::spline`]), a sine.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::math::spline::{CubicSpline, SplineError};

/// A joint-space reference as a scenario file states it (`[reference]` table, `kind = ...`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// Hold `start`, then jump to `target` at `time_s` (Figs. 4 and 5).
    Step {
        /// Joint angles before the step (pitch, roll), rad.
        start: [f64; 2],
        /// Joint angles after the step, rad.
        target: [f64; 2],
        /// When the step happens, s.
        time_s: f64,
    },
    /// A clamped cubic spline through knots in both joints at once (Figs. 3 and 6); holds the
    /// first value before the first knot and the last after the last.
    Spline {
        /// Knot times, s, strictly increasing.
        knots_s: Vec<f64>,
        /// Pitch at the knots, rad.
        pitch: Vec<f64>,
        /// Roll at the knots, rad.
        roll: Vec<f64>,
    },
    /// Hold `offset`, then from `start_s` on, offset + amplitude sin(2 pi f (t - start_s))
    /// in each joint (Fig. 7).
    Sine {
        /// Centre of the sine (pitch, roll), rad.
        offset: [f64; 2],
        /// Amplitude (pitch, roll), rad.
        amplitude: [f64; 2],
        /// Frequency (pitch, roll), Hz.
        frequency_hz: [f64; 2],
        /// When the sine starts, s.
        start_s: f64,
    },
}

/// Errors in a reference.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A spline's knots are bad.
    #[error("reference.{joint}: {source}")]
    Spline {
        /// "pitch" or "roll".
        joint: &'static str,
        /// What is wrong.
        source: SplineError,
    },
    /// A number is NaN or infinite, or out of its range.
    #[error("reference.{field} {problem}")]
    Value {
        /// The key.
        field: &'static str,
        /// What is wrong.
        problem: &'static str,
    },
}

/// A reference ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    spec: ReferenceSpec,
    splines: Option<[CubicSpline; 2]>,
}

/// The (time, value) pairs with the least and the greatest value.
fn min_max(candidates: &[(f64, f64)]) -> ((f64, f64), (f64, f64)) {
    let mut lo = candidates[0];
    let mut hi = candidates[0];
    for &c in candidates {
        if c.1 < lo.1 {
            lo = c;
        }
        if c.1 > hi.1 {
            hi = c;
        }
    }
    (lo, hi)
}

fn finite(field: &'static str, values: &[f64]) -> Result<(), ReferenceError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ReferenceError::Value {
            field,
            problem: "must be finite numbers",
        })
    }
}

impl Reference {
    /// Checks a spec and builds its evaluator.
    ///
    /// # Errors
    /// [`ReferenceError`] naming the key.
    pub fn new(spec: ReferenceSpec) -> Result<Self, ReferenceError> {
        let splines = match &spec {
            ReferenceSpec::Step {
                start,
                target,
                time_s,
            } => {
                finite("start", start)?;
                finite("target", target)?;
                finite("time_s", &[*time_s])?;
                None
            }
            ReferenceSpec::Spline {
                knots_s,
                pitch,
                roll,
            } => {
                let p = CubicSpline::clamped(knots_s, pitch).map_err(|source| {
                    ReferenceError::Spline {
                        joint: "pitch",
                        source,
                    }
                })?;
                let r = CubicSpline::clamped(knots_s, roll).map_err(|source| {
                    ReferenceError::Spline {
                        joint: "roll",
                        source,
                    }
                })?;
                Some([p, r])
            }
            ReferenceSpec::Sine {
                offset,
                amplitude,
                frequency_hz,
                start_s,
            } => {
                finite("offset", offset)?;
                finite("amplitude", amplitude)?;
                finite("frequency_hz", frequency_hz)?;
                finite("start_s", &[*start_s])?;
                if frequency_hz.iter().any(|f| *f < 0.0) {
                    return Err(ReferenceError::Value {
                        field: "frequency_hz",
                        problem: "must not be negative",
                    });
                }
                None
            }
        };
        Ok(Self { spec, splines })
    }

    /// The spec it was built from.
    pub fn spec(&self) -> &ReferenceSpec {
        &self.spec
    }

    /// Desired joint angles and velocities (pitch, roll) at time t.
    pub fn at(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        match &self.spec {
            ReferenceSpec::Step {
                start,
                target,
                time_s,
            } => {
                let q = if t < *time_s { start } else { target };
                (Vector2::from(*q), Vector2::zeros())
            }
            ReferenceSpec::Spline { .. } => {
                let [p, r] = self.splines.as_ref().expect("built with the spec");
                let (qp, vp) = p.eval(t);
                let (qr, vr) = r.eval(t);
                (Vector2::new(qp, qr), Vector2::new(vp, vr))
            }
            ReferenceSpec::Sine {
                offset,
                amplitude,
                frequency_hz,
                start_s,
            } => {
                let mut q = Vector2::from(*offset);
                let mut v = Vector2::zeros();
                if t >= *start_s {
                    for k in 0..2 {
                        let w = std::f64::consts::TAU * frequency_hz[k];
                        let phase = w * (t - start_s);
                        q[k] += amplitude[k] * phase.sin();
                        v[k] = amplitude[k] * w * phase.cos();
                    }
                }
                (q, v)
            }
        }
    }

    /// When the event of interest starts (the step, the first knot, the sine's start), s.
    pub fn event_time(&self) -> f64 {
        match &self.spec {
            ReferenceSpec::Step { time_s, .. } => *time_s,
            ReferenceSpec::Spline { knots_s, .. } => knots_s[0],
            ReferenceSpec::Sine { start_s, .. } => *start_s,
        }
    }

    /// The least and the greatest desired angle of each joint (pitch, roll) over `[from, to]`
    /// (s), each with the time it is asked: `[[(t_min, q_min), (t_max, q_max)]; 2]`. Exact, not
    /// sampled: a step's two values, a sine's peaks where the window reaches them, a spline's
    /// turning points ([`CubicSpline::extrema`]).
    pub fn extrema(&self, from: f64, to: f64) -> [[(f64, f64); 2]; 2] {
        let mut out = [[(from, 0.0); 2]; 2];
        for (k, joint) in out.iter_mut().enumerate() {
            let at = |t: f64| (t, self.at(t).0[k]);
            let (lo, hi) = match &self.spec {
                ReferenceSpec::Step { time_s, .. } => {
                    let mut candidates = vec![at(from), at(to)];
                    if (from..=to).contains(time_s) {
                        candidates.push(at(*time_s));
                    }
                    min_max(&candidates)
                }
                ReferenceSpec::Spline { .. } => {
                    let splines = self.splines.as_ref().expect("built with the spec");
                    splines[k].extrema(from, to)
                }
                ReferenceSpec::Sine {
                    frequency_hz,
                    start_s,
                    ..
                } => {
                    let mut candidates = vec![at(from), at(to)];
                    let f = frequency_hz[k];
                    if f > 0.0 {
                        // The peaks and troughs, at (2n + 1) / (4 f) after the start: the
                        // first three from the half period the window starts in hold the
                        // first peak and the first trough inside it, if the window reaches
                        // them (every later one repeats them).
                        let quarter = 0.25 / f;
                        let skip = ((from - start_s) / (2.0 * quarter)).floor().max(0.0);
                        for n in 0..3 {
                            let t = start_s + (2.0 * (skip + n as f64) + 1.0) * quarter;
                            if (from..=to).contains(&t) {
                                candidates.push(at(t));
                            }
                        }
                    }
                    min_max(&candidates)
                }
            };
            *joint = [lo, hi];
        }
        out
    }

    /// The key that sets [`Reference::event_time`], for messages: `reference.time_s`,
    /// `reference.knots_s[0]` or `reference.start_s`.
    pub fn event_key(&self) -> &'static str {
        match &self.spec {
            ReferenceSpec::Step { .. } => "reference.time_s",
            ReferenceSpec::Spline { .. } => "reference.knots_s[0]",
            ReferenceSpec::Sine { .. } => "reference.start_s",
        }
    }

    /// When the reference comes to rest at its final value (None for a sine), s.
    pub fn rest_time(&self) -> Option<f64> {
        match &self.spec {
            ReferenceSpec::Step { time_s, .. } => Some(*time_s),
            ReferenceSpec::Spline { knots_s, .. } => knots_s.last().copied(),
            ReferenceSpec::Sine { .. } => None,
        }
    }

    /// The value before the event and the final value (None for a sine), for step metrics.
    pub fn step_values(&self) -> Option<(Vector2<f64>, Vector2<f64>)> {
        match &self.spec {
            ReferenceSpec::Sine { .. } => None,
            _ => {
                let before = self.at(self.event_time() - 1.0).0;
                let after = self.at(self.rest_time()? + 1.0).0;
                Some((before, after))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_and_sine_references_evaluate() {
        let step = Reference::new(ReferenceSpec::Step {
            start: [0.0, 0.0],
            target: [0.2, 0.2],
            time_s: 8.0,
        })
        .unwrap();
        assert_eq!(step.at(7.999).0, Vector2::zeros());
        assert_eq!(step.at(8.0).0, Vector2::new(0.2, 0.2));
        let sine = Reference::new(ReferenceSpec::Sine {
            offset: [0.0, 0.1],
            amplitude: [0.2, 0.1],
            frequency_hz: [0.5, 1.0],
            start_s: 1.0,
        })
        .unwrap();
        let (q, v) = sine.at(1.25);
        assert!((q[1] - 0.2).abs() < 1e-12);
        assert!(
            (v[0] - 0.2 * std::f64::consts::PI * (std::f64::consts::PI / 4.0).cos()).abs() < 1e-12
        );
    }

    #[test]
    fn a_non_finite_reference_is_refused() {
        let err = Reference::new(ReferenceSpec::Step {
            start: [0.0, f64::NAN],
            target: [0.2, 0.2],
            time_s: 8.0,
        })
        .unwrap_err();
        assert!(err.to_string().contains("reference.start"), "{err}");
    }
}
