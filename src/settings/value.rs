//! A setting's value, typed, and the field types that convert to and from it.

use std::fmt;

use super::Shape;

/// One setting's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A real number.
    Real(f64),
    /// A whole number >= 0.
    Count(u64),
    /// A signed whole number.
    Whole(i64),
    /// Two reals.
    Pair([f64; 2]),
    /// Three reals.
    Triple([f64; 3]),
    /// One of a choice field's names.
    Choice(&'static str),
    /// A flag.
    Flag(bool),
    /// An optional field without a value.
    Absent,
}

/// A number as a CSV cell: Rust's shortest representation that reads back to the same f64
/// (exponent form far from 1), so equal values give equal bytes.
pub fn cell_number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Count(n) => write!(f, "{n}"),
            Value::Whole(n) => write!(f, "{n}"),
            Value::Pair([l, r]) => write!(f, "[{l}, {r}]"),
            Value::Triple([x, y, z]) => write!(f, "[{x}, {y}, {z}]"),
            Value::Choice(name) => f.write_str(name),
            Value::Flag(b) => write!(f, "{b}"),
            Value::Absent => f.write_str("none"),
        }
    }
}

/// A number as a message shows it: as `{x}` writes it, but in exponent form where that would
/// spell out tens of digits (1e300, 1e-320).
pub fn brief(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A TOML value as a message shows it: as TOML writes it, but its numbers [`brief`]
/// (`1e300`, not three hundred digits).
pub fn brief_toml(t: &toml::Value) -> String {
    match t {
        toml::Value::Float(x) => brief(*x),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(brief_toml).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    }
}

impl Value {
    /// The value as a message shows it: as [`Value`]'s `Display`, but a number in exponent
    /// form where `Display` would spell out tens of digits (1e300, 1e-320).
    pub fn brief(&self) -> String {
        match self {
            Value::Real(x) => brief(*x),
            Value::Pair([l, r]) => format!("[{}, {}]", brief(*l), brief(*r)),
            Value::Triple([x, y, z]) => format!("[{}, {}, {}]", brief(*x), brief(*y), brief(*z)),
            other => other.to_string(),
        }
    }

    /// The value as TOML (`None` for an absent value).
    pub fn to_toml(&self) -> Option<toml::Value> {
        let reals = |v: &[f64]| toml::Value::Array(v.iter().map(|x| (*x).into()).collect());
        Some(match self {
            Value::Real(x) => toml::Value::Float(*x),
            Value::Count(n) => toml::Value::Integer(i64::try_from(*n).unwrap_or(i64::MAX)),
            Value::Whole(n) => toml::Value::Integer(*n),
            Value::Pair(p) => reals(p),
            Value::Triple(p) => reals(p),
            Value::Choice(name) => toml::Value::String((*name).to_string()),
            Value::Flag(b) => toml::Value::Boolean(*b),
            Value::Absent => return None,
        })
    }

    /// The value as a CSV cell: a number in its shortest exact form ([`cell_number`]), a pair
    /// as one number when both are equal (else "l;r"), a name as it is, empty when absent.
    pub fn cell(&self) -> String {
        match self {
            Value::Real(x) => cell_number(*x),
            Value::Count(n) => n.to_string(),
            Value::Whole(n) => n.to_string(),
            Value::Pair([l, r]) if l == r => cell_number(*l),
            Value::Pair([l, r]) => format!("{};{}", cell_number(*l), cell_number(*r)),
            Value::Triple(p) => p.map(cell_number).join(";"),
            Value::Choice(name) => (*name).to_string(),
            Value::Flag(b) => b.to_string(),
            Value::Absent => String::new(),
        }
    }

    /// The value for people (plot ticks, titles): a name as it is, a count as an integer, a
    /// pair of equal entries as one number.
    pub fn label(&self) -> String {
        match self {
            Value::Pair([l, r]) if l == r => format!("{l}"),
            other => other.to_string(),
        }
    }

    /// The value as one real number, for plots and sorting: a real, a count, a pair of equal
    /// entries (its entry), the position of a name among `names`; `None` otherwise.
    pub fn as_f64(&self, names: Option<&[&str]>) -> Option<f64> {
        match self {
            Value::Real(x) => Some(*x),
            Value::Count(n) => Some(*n as f64),
            Value::Whole(n) => Some(*n as f64),
            Value::Pair([l, r]) if l == r => Some(*l),
            Value::Choice(c) => names?.iter().position(|n| n == c).map(|i| i as f64),
            _ => None,
        }
    }
}

/// A Rust type a settings field may have: how it becomes a [`Value`] and back.
pub trait FieldType: Sized {
    /// The shape of its values.
    const SHAPE: Shape;
    /// Whether it may be absent (`Option`).
    const OPTIONAL: bool = false;
    /// Its value.
    fn to_value(&self) -> Value;
    /// From a value of its shape; `None` for another shape or a count out of its range.
    fn from_value(v: Value) -> Option<Self>;
}

impl FieldType for f64 {
    const SHAPE: Shape = Shape::Real;
    fn to_value(&self) -> Value {
        Value::Real(*self)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Real(x) => Some(x),
            _ => None,
        }
    }
}

macro_rules! count_type {
    ($($t:ty),*) => {$(
        impl FieldType for $t {
            const SHAPE: Shape = Shape::Count;
            fn to_value(&self) -> Value {
                Value::Count(*self as u64)
            }
            fn from_value(v: Value) -> Option<Self> {
                match v {
                    Value::Count(n) => <$t>::try_from(n).ok(),
                    _ => None,
                }
            }
        }
    )*};
}
count_type!(usize, u32, u64);

impl FieldType for i64 {
    const SHAPE: Shape = Shape::Whole;
    fn to_value(&self) -> Value {
        Value::Whole(*self)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Whole(n) => Some(n),
            _ => None,
        }
    }
}

impl FieldType for bool {
    const SHAPE: Shape = Shape::Flag;
    fn to_value(&self) -> Value {
        Value::Flag(*self)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Flag(b) => Some(b),
            _ => None,
        }
    }
}

impl FieldType for [f64; 2] {
    const SHAPE: Shape = Shape::Pair;
    fn to_value(&self) -> Value {
        Value::Pair(*self)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Pair(p) => Some(p),
            _ => None,
        }
    }
}

impl FieldType for [f64; 3] {
    const SHAPE: Shape = Shape::Triple;
    fn to_value(&self) -> Value {
        Value::Triple(*self)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Triple(p) => Some(p),
            _ => None,
        }
    }
}

impl<T: FieldType> FieldType for Option<T> {
    const SHAPE: Shape = T::SHAPE;
    const OPTIONAL: bool = true;
    fn to_value(&self) -> Value {
        self.as_ref().map_or(Value::Absent, T::to_value)
    }
    fn from_value(v: Value) -> Option<Self> {
        match v {
            Value::Absent => Some(None),
            v => T::from_value(v).map(Some),
        }
    }
}

/// An enum whose variants a table names ("antithetic", "independent"): its names in variant
/// order. [`choice_type!`](crate::choice_type!) makes it a [`FieldType`].
pub trait ChoiceType: Copy + PartialEq + 'static {
    /// The names, in variant order.
    const NAMES: &'static [&'static str];
    /// The variants, in the same order.
    const ALL: &'static [Self];

    /// The variant's name.
    fn name(self) -> &'static str {
        let i = Self::ALL
            .iter()
            .position(|v| *v == self)
            .expect("every variant is listed in ALL");
        Self::NAMES[i]
    }

    /// The variant called `name`.
    fn from_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Self::ALL[i])
    }
}

/// Makes an enum a choice field: `settings::choice_type!(Sampling, SAMPLING_NAMES, [Antithetic,
/// Independent])` lists its variants with their names (a const array of the names).
#[macro_export]
macro_rules! choice_type {
    ($t:ty, $names:expr, [$($variant:ident),+ $(,)?]) => {
        impl $crate::settings::ChoiceType for $t {
            const NAMES: &'static [&'static str] = &$names;
            const ALL: &'static [Self] = &[$(<$t>::$variant),+];
        }
        impl $crate::settings::FieldType for $t {
            const SHAPE: $crate::settings::Shape =
                $crate::settings::Shape::Choice(&$names);
            fn to_value(&self) -> $crate::settings::Value {
                $crate::settings::Value::Choice($crate::settings::ChoiceType::name(*self))
            }
            fn from_value(v: $crate::settings::Value) -> Option<Self> {
                match v {
                    $crate::settings::Value::Choice(name) => {
                        <Self as $crate::settings::ChoiceType>::from_name(name)
                    }
                    _ => None,
                }
            }
        }
    };
}

#[cfg(test)]
mod brief_tests {
    use super::*;

    #[test]
    fn a_huge_toml_number_is_shown_in_exponent_form() {
        assert_eq!(brief_toml(&toml::Value::Float(1e300)), "1e300");
        let pair = toml::Value::Array(vec![toml::Value::Float(1e308), toml::Value::Integer(2)]);
        assert_eq!(brief_toml(&pair), "[1e308, 2]");
        assert_eq!(brief_toml(&toml::Value::Float(0.5)), "0.5");
    }
}
