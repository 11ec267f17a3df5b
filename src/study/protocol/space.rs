//! The search space: each tunable field (or pair entry) as a number in the unit box, log
//! where the field says so, rounded to 3 significant digits, and back into a controller's
//! settings.

use crate::control::kind::ControllerKind;
use crate::control::registry::ControllerSpec;
use crate::settings::{Field, Shape, Value};

/// One searched number: a field, or one entry of a pair field.
#[derive(Debug, Clone, Copy)]
pub struct Dim {
    /// The field.
    pub field: &'static Field,
    /// The entry of a pair (0 pitch or left, 1 roll or right); `None` for a single value.
    pub entry: Option<usize>,
}

impl Dim {
    /// Its column name: the field's, with `[0]` / `[1]` for a pair's entries.
    pub fn name(&self) -> String {
        match self.entry {
            Some(i) => format!("{}[{i}]", self.field.name),
            None => self.field.name.to_string(),
        }
    }

    fn search(&self) -> crate::settings::Search {
        self.field.search.expect("a dim is a searched field")
    }

    /// The value at `u` in [0, 1] of its range (clamped), whole for a count.
    pub fn value(&self, u: f64) -> f64 {
        let s = self.search();
        let u = u.clamp(0.0, 1.0);
        let v = if s.log {
            (s.lo.ln() + u * (s.hi.ln() - s.lo.ln())).exp()
        } else {
            s.lo + u * (s.hi - s.lo)
        };
        if self.field.shape == Shape::Count {
            v.round()
        } else {
            // Three significant digits: what is written is what ran, and reads as a setting.
            round_sig(v, 3).clamp(s.lo.min(s.hi), s.hi.max(s.lo))
        }
    }

    /// Where `v` lies in its range, in [0, 1].
    pub fn unit(&self, v: f64) -> f64 {
        let s = self.search();
        let u = if s.log {
            (v.max(f64::MIN_POSITIVE).ln() - s.lo.ln()) / (s.hi.ln() - s.lo.ln())
        } else {
            (v - s.lo) / (s.hi - s.lo)
        };
        u.clamp(0.0, 1.0)
    }
}

/// `v` rounded to `digits` significant digits.
pub fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

/// The numbers a kind's search varies, in its fields' order.
pub fn dims(kind: &ControllerKind) -> Vec<Dim> {
    kind.tunables()
        .flat_map(|field| match field.shape {
            Shape::Pair => vec![
                Dim {
                    field,
                    entry: Some(0),
                },
                Dim {
                    field,
                    entry: Some(1),
                },
            ],
            _ => vec![Dim { field, entry: None }],
        })
        .collect()
}

/// The numbers of `dims` in `spec`.
///
/// # Errors
/// A searched field the spec has no number for.
pub fn values_of(spec: &ControllerSpec, dims: &[Dim]) -> anyhow::Result<Vec<f64>> {
    dims.iter()
        .map(|d| match (spec.get(d.field.name), d.entry) {
            (Some(Value::Real(x)), None) => Ok(x),
            (Some(Value::Count(n)), None) => Ok(n as f64),
            (Some(Value::Pair(p)), Some(i)) => Ok(p[i]),
            (other, _) => Err(anyhow::anyhow!(
                "controller '{}': `{}` is {other:?}, not a searched number",
                spec.name,
                d.field.name
            )),
        })
        .collect()
}

/// `spec` with the numbers `values` of `dims` set, checked by the kind.
///
/// # Errors
/// The kind's refusal (a rule across fields).
pub fn with_values(
    spec: &ControllerSpec,
    dims: &[Dim],
    values: &[f64],
) -> anyhow::Result<ControllerSpec> {
    let mut out = spec.clone();
    let mut i = 0;
    while i < dims.len() {
        let d = dims[i];
        let value = match (d.field.shape, d.entry) {
            (Shape::Pair, Some(_)) => {
                let pair = [values[i], values[i + 1]];
                i += 1;
                Value::Pair(pair)
            }
            (Shape::Count, _) => Value::Count(values[i].round() as u64),
            _ => Value::Real(values[i]),
        };
        out = out.with(d.field.name, value)?;
        i += 1;
    }
    Ok(out)
}
