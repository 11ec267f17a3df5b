//! Axes arithmetic: scales (linear or log10), the frame that maps data to pixels, tick
//! positions and labels, and data ranges.

use super::canvas::Rect;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Scale {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) log: bool,
}

impl Scale {
    pub(super) fn fwd(&self, v: f64) -> f64 {
        if !self.log {
            v
        } else if v > 0.0 {
            v.log10()
        } else {
            f64::NAN
        }
    }

    /// Position of `v` in the range, 0 at `lo` and 1 at `hi`.
    pub(super) fn frac(&self, v: f64) -> f64 {
        let (a, b) = (self.fwd(self.lo), self.fwd(self.hi));
        (self.fwd(v) - a) / (b - a)
    }
}

/// An axes: a logical rectangle with a scale on each side.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    pub(super) rect: Rect,
    pub(super) sx: Scale,
    pub(super) sy: Scale,
}

impl Frame {
    /// Logical pixel position of a data point (may lie outside the rectangle or be NaN).
    pub(super) fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.rect.x0 + self.sx.frac(x) * self.rect.width(),
            self.rect.y1 - self.sy.frac(y) * self.rect.height(),
        )
    }
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Tick {
    pub(super) value: f64,
    /// `None` for a minor tick.
    pub(super) label: Option<String>,
}

pub(super) fn ticks(scale: &Scale, target: f64) -> Vec<Tick> {
    if scale.log {
        let t = log_ticks(scale.lo, scale.hi, target);
        if t.iter().filter(|t| t.label.is_some()).count() >= 2 {
            return t;
        }
    }
    linear_ticks(scale.lo, scale.hi, target)
}

/// A "nice" step (1, 2, 2.5 or 5 times a power of ten) giving about `target` intervals.
pub(super) fn nice_step(span: f64, target: f64) -> f64 {
    let raw = span / target.max(1.0);
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|&m| m >= norm - 1e-9)
        .unwrap_or(10.0);
    m * mag
}

pub(super) fn linear_ticks(lo: f64, hi: f64, target: f64) -> Vec<Tick> {
    if !((hi - lo).is_finite() && hi > lo) {
        return Vec::new();
    }
    let step = nice_step(hi - lo, target);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let values: Vec<f64> = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 { 0.0 } else { v }
        })
        .collect();
    let labels = format_linear(&values, step);
    values
        .into_iter()
        .zip(labels)
        .map(|(value, label)| Tick {
            value,
            label: Some(label),
        })
        .collect()
}

/// Tick labels with the fewest decimals that represent every value, a real minus sign, and
/// scientific notation for very large or small magnitudes.
pub(super) fn format_linear(values: &[f64], step: f64) -> Vec<String> {
    let max_abs = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3) {
        let exp = max_abs.log10().floor() as i32;
        let scale = 10f64.powi(exp);
        let digits = decimals_for(
            &values.iter().map(|v| v / scale).collect::<Vec<_>>(),
            step / scale,
        );
        return values
            .iter()
            .map(|&v| {
                if v == 0.0 {
                    "0".to_string()
                } else {
                    format!(
                        "{}×10{}",
                        minus(&format!("{:.*}", digits, v / scale)),
                        superscript(exp)
                    )
                }
            })
            .collect();
    }
    let digits = decimals_for(values, step);
    values
        .iter()
        .map(|&v| minus(&format!("{v:.digits$}")))
        .collect()
}

pub(super) fn decimals_for(values: &[f64], step: f64) -> usize {
    (0..=10)
        .find(|&d| {
            let k = 10f64.powi(d as i32);
            values
                .iter()
                .all(|&v| ((v * k).round() / k - v).abs() <= step * 1e-6)
        })
        .unwrap_or(10)
}

pub(super) fn minus(s: &str) -> String {
    s.replace('-', "\u{2212}")
}

pub(super) fn superscript(exp: i32) -> String {
    exp.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// Decade ticks, labelled; minor ticks at 2..9 times each decade. Short ranges (where the
/// target allows three labels per decade) also label 2 and 5; long ones every n-th decade.
pub(super) fn log_ticks(lo: f64, hi: f64, target: f64) -> Vec<Tick> {
    // No ticks for a range a log axis cannot hold (a bound at 0, inf or NaN): the decades
    // would run to i32::MAX.
    if !(lo > 0.0 && lo.is_finite() && hi.is_finite() && hi >= lo) {
        return Vec::new();
    }
    let (a, b) = (lo.log10(), hi.log10());
    let decades = b - a;
    let every = ((decades / target.max(1.0)).ceil() as i32).max(1);
    let (k0, k1) = (a.floor() as i32, b.ceil() as i32);
    let mut out = Vec::new();
    for k in k0..=k1 {
        for m in 1..=9 {
            let v = f64::from(m) * 10f64.powi(k);
            if v < lo * (1.0 - 1e-9) || v > hi * (1.0 + 1e-9) {
                continue;
            }
            let labelled = (m == 1 && k.rem_euclid(every) == 0)
                || ((m == 2 || m == 5) && 3.0 * decades <= 1.2 * target.max(3.0));
            if labelled {
                out.push(Tick {
                    value: v,
                    label: Some(format_log(m, k)),
                });
            } else if decades <= 8.0 {
                out.push(Tick {
                    value: v,
                    label: None,
                });
            }
        }
    }
    out
}

pub(super) fn format_log(m: i32, k: i32) -> String {
    if (-3..=4).contains(&k) {
        let v = f64::from(m) * 10f64.powi(k);
        format!("{:.*}", (-k).max(0) as usize, v)
    } else if m == 1 {
        format!("10{}", superscript(k))
    } else {
        format!("{m}×10{}", superscript(k))
    }
}

/// Smallest and largest of the values (positive ones only for a log axis).
pub(super) fn data_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens a range by `frac` of its span on each side (in log space for a log axis); a single
/// value becomes a small range around it.
pub(super) fn pad_range((lo, hi): (f64, f64), frac: f64, log: bool) -> (f64, f64) {
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let (a, b) = if b - a < 1e-9 {
            (a - 0.3, b + 0.3)
        } else {
            (a - frac * (b - a), b + frac * (b - a))
        };
        // Inside what an f64 holds: padding a range that reaches 1e300 must not make it inf.
        let (a, b) = (a.max(-307.0), b.min(307.0));
        return (10f64.powf(a), 10f64.powf(b));
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    let d = frac * (hi - lo);
    (lo - d, hi + d)
}

pub(super) fn default_range(log: bool) -> (f64, f64) {
    if log { (1.0, 10.0) } else { (0.0, 1.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_past_what_an_f64_holds_give_few_ticks_and_no_hang() {
        // A sweep with control_weight = 1e300 padded its log axis to inf, and the decades of
        // the tick loop ran to i32::MAX (issue: reliability findings, item 1).
        let (lo, hi) = pad_range((0.06, 1e300), 0.05, true);
        assert!(lo.is_finite() && hi.is_finite() && lo > 0.0, "{lo} {hi}");
        let t = ticks(&Scale { lo, hi, log: true }, 6.0);
        assert!(t.len() < 4000, "{} ticks", t.len());
        assert!(log_ticks(0.06, f64::INFINITY, 6.0).is_empty());
        assert!(log_ticks(0.0, 1.0, 6.0).is_empty());
        assert!(linear_ticks(-f64::MAX, f64::MAX, 6.0).is_empty());
        assert!(linear_ticks(0.0, f64::NAN, 6.0).is_empty());
    }

    #[test]
    fn tick_labels_are_nice() {
        let labels = |lo, hi, target, log| -> Vec<String> {
            ticks(&Scale { lo, hi, log }, target)
                .into_iter()
                .filter_map(|t| t.label)
                .collect()
        };
        assert_eq!(
            labels(0.0, 1.0, 5.0, false),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(
            labels(-0.05, 0.3, 7.0, false),
            [
                "\u{2212}0.05",
                "0.00",
                "0.05",
                "0.10",
                "0.15",
                "0.20",
                "0.25",
                "0.30"
            ]
        );
        assert_eq!(
            labels(0.0, 10.0, 4.0, false),
            ["0.0", "2.5", "5.0", "7.5", "10.0"]
        );
        assert_eq!(labels(0.0, 2e5, 2.0, false), ["0", "1×10⁵", "2×10⁵"]);
        assert_eq!(
            labels(10.0, 10_000.0, 6.0, true),
            ["10", "100", "1000", "10000"]
        );
        assert_eq!(
            labels(1e-6, 1e-2, 8.0, true),
            ["10⁻⁶", "10⁻⁵", "10⁻⁴", "0.001", "0.01"]
        );
        assert_eq!(labels(0.1, 3.0, 8.0, true), ["0.1", "0.2", "0.5", "1", "2"]);
        // Inside one decade the log axis falls back to linear labels.
        assert_eq!(
            labels(0.55, 0.7, 3.0, true),
            ["0.55", "0.60", "0.65", "0.70"]
        );
    }

    #[test]
    fn ranges_pad_constant_data() {
        assert_eq!(pad_range((2.0, 2.0), 0.05, false), (1.8, 2.2));
        assert_eq!(pad_range((0.0, 0.0), 0.05, false), (-1.0, 1.0));
        let (lo, hi) = pad_range((10.0, 10.0), 0.05, true);
        assert!(lo < 10.0 && hi > 10.0);
    }
}
