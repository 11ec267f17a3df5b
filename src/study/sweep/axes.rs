//! The settings a sweep can vary (its axes): names, symbols, value parsing and labels, and how a value is applied to the settings.

use super::*;

/// An MPPI setting a sweep can vary, named as the field of [`MppiSettings`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Axis {
    /// Temperature lambda (Eq. 4).
    Temperature,
    /// Rollouts N.
    Rollouts,
    /// Horizon T, steps.
    Horizon,
    /// Exploration variance nu, (rad/s)^2.
    ExplorationVariance,
    /// Control weight R, the same on both actuators.
    ControlWeight,
    /// Tracking weight of Eq. (6).
    TrackingWeight,
    /// Limit penalty P of Eq. (6).
    LimitPenalty,
    /// Actuator PD stiffness.
    Kp,
    /// Actuator PD damping.
    Kd,
    /// How the perturbations are drawn ([`Sampling`]): categorical, the value is the index of
    /// the scheme's name in [`Axis::value_names`].
    Sampling,
}

/// The perturbation schemes in the order of their index on [`Axis::Sampling`].
pub(super) const SAMPLING_SCHEMES: [Sampling; 2] = [Sampling::Antithetic, Sampling::Independent];

/// The name of a scheme, as in scenario files (serde's snake case).
pub(super) const fn sampling_name(s: Sampling) -> &'static str {
    match s {
        Sampling::Antithetic => "antithetic",
        Sampling::Independent => "independent",
    }
}

/// The names of [`SAMPLING_SCHEMES`], index by index.
pub(super) const SAMPLING_NAMES: [&str; 2] = [
    sampling_name(SAMPLING_SCHEMES[0]),
    sampling_name(SAMPLING_SCHEMES[1]),
];

impl Axis {
    /// The controller kind whose settings these are.
    pub const KIND: &str = "mppi";

    /// Every axis, in grid order (the first varies slowest).
    pub const ALL: [Axis; 10] = [
        Axis::Temperature,
        Axis::Rollouts,
        Axis::Horizon,
        Axis::ExplorationVariance,
        Axis::ControlWeight,
        Axis::TrackingWeight,
        Axis::LimitPenalty,
        Axis::Kp,
        Axis::Kd,
        Axis::Sampling,
    ];

    /// The field name in [`MppiSettings`] (and the CSV column).
    pub fn name(self) -> &'static str {
        match self {
            Axis::Temperature => "temperature",
            Axis::Rollouts => "rollouts",
            Axis::Horizon => "horizon",
            Axis::ExplorationVariance => "exploration_variance",
            Axis::ControlWeight => "control_weight",
            Axis::TrackingWeight => "tracking_weight",
            Axis::LimitPenalty => "limit_penalty",
            Axis::Kp => "kp",
            Axis::Kd => "kd",
            Axis::Sampling => "sampling",
        }
    }

    /// The paper's symbol, for plot labels.
    pub fn symbol(self) -> &'static str {
        match self {
            Axis::Temperature => "lambda",
            Axis::Rollouts => "N",
            Axis::Horizon => "T",
            Axis::ExplorationVariance => "nu",
            Axis::ControlWeight => "R",
            Axis::TrackingWeight => "w_track",
            Axis::LimitPenalty => "P",
            Axis::Kp => "actuator kp",
            Axis::Kd => "actuator kd",
            Axis::Sampling => "sampling",
        }
    }

    /// The axis of a field name.
    pub fn from_name(name: &str) -> Option<Axis> {
        Axis::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Whether the setting is a count (N, T): whole numbers >= 1.
    pub fn is_count(self) -> bool {
        matches!(self, Axis::Rollouts | Axis::Horizon)
    }

    /// The names of a categorical axis's values, value `i` being `names[i]`; None for a
    /// numeric axis.
    pub fn value_names(self) -> Option<&'static [&'static str]> {
        match self {
            Axis::Sampling => Some(&SAMPLING_NAMES),
            _ => None,
        }
    }

    /// Whether the axis takes names instead of numbers (`sampling`).
    pub fn is_categorical(self) -> bool {
        self.value_names().is_some()
    }

    /// A value as written, in a file or on the command line, or as a CSV cell: a name of
    /// [`Axis::value_names`] for a categorical axis (giving its index), else a number.
    ///
    /// # Errors
    /// An unknown name (the message lists the valid ones), or not a number.
    pub fn parse_value(self, text: &str) -> Result<f64, String> {
        match self.value_names() {
            Some(names) => names
                .iter()
                .position(|n| *n == text)
                .map(|i| i as f64)
                .ok_or_else(|| {
                    format!(
                        "unknown {} value '{text}' (one of: {})",
                        self.name(),
                        names.join(", ")
                    )
                }),
            None => text
                .parse()
                .map_err(|_| format!("'{text}' is not a number")),
        }
    }

    /// The name of a categorical value (None for a numeric axis or an index out of range).
    pub fn value_name(self, v: f64) -> Option<&'static str> {
        let names = self.value_names()?;
        (v >= 0.0 && v.fract() == 0.0)
            .then(|| names.get(v as usize).copied())
            .flatten()
    }

    /// A value for people (plot ticks, titles, messages): the name of a categorical value,
    /// a count as an integer, else the number.
    pub fn value_label(self, v: f64) -> String {
        if let Some(name) = self.value_name(v) {
            name.to_string()
        } else if self.is_count() {
            format!("{}", v as usize)
        } else {
            format!("{v}")
        }
    }

    /// The axis for a plot's axis label: "lambda (temperature)", or just "sampling".
    pub(super) fn label(self) -> String {
        if self.symbol() == self.name() {
            self.name().to_string()
        } else {
            format!("{} ({})", self.symbol(), self.name())
        }
    }

    /// The value `v` as the setting's TOML value in a controller table (the registry checks
    /// it when the point is built): a count as an integer, `control_weight` on both actuators,
    /// a categorical index as its name.
    pub fn toml_value(self, v: f64) -> toml::Value {
        match self {
            Axis::Rollouts | Axis::Horizon => toml::Value::Integer(v as i64),
            Axis::ControlWeight => toml::Value::Array(vec![v.into(), v.into()]),
            // Checked by `Sweep::parse`: an index of `SAMPLING_SCHEMES`.
            Axis::Sampling => sampling_name(SAMPLING_SCHEMES[v as usize]).into(),
            _ => toml::Value::Float(v),
        }
    }

    /// The setting's value as its CSV cell.
    pub(super) fn cell(self, s: &MppiSettings) -> String {
        match self {
            Axis::Temperature => num(s.temperature),
            Axis::Rollouts => s.rollouts.to_string(),
            Axis::Horizon => s.horizon.to_string(),
            Axis::ExplorationVariance => num(s.exploration_variance),
            Axis::ControlWeight => {
                let [l, r] = s.control_weight;
                if l == r {
                    num(l)
                } else {
                    format!("{};{}", num(l), num(r))
                }
            }
            Axis::TrackingWeight => num(s.tracking_weight),
            Axis::LimitPenalty => num(s.limit_penalty),
            Axis::Kp => num(s.kp),
            Axis::Kd => num(s.kd),
            Axis::Sampling => sampling_name(s.sampling).to_string(),
        }
    }
}

/// A number as a CSV cell: Rust's shortest representation that reads back to the same f64
/// (exponent form far from 1), so equal values give equal bytes.
pub(super) fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

pub(super) fn opt_num(v: Option<f64>) -> String {
    v.map_or_else(String::new, num)
}
