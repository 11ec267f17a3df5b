//! The descriptor of one settings field and its range.

use std::fmt;

use super::{SettingError, Value};

/// What values a field takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// A real number.
    Real,
    /// A whole number >= 0 (N, T, ticks, threads).
    Count,
    /// A signed whole number.
    Whole,
    /// Two reals, (left, right) for the motors or (pitch, roll) for the joints; a file may
    /// give one number for both.
    Pair,
    /// Three reals (a position).
    Triple,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// `true` or `false`.
    Flag,
    /// Not a single value (a nested table, a list of tables): described for the docs, read
    /// by the struct's own code, never a sweep axis.
    Composite,
}

impl Shape {
    /// What the shape takes, in words, for messages.
    pub fn expected(self) -> String {
        match self {
            Shape::Real => "a number".into(),
            Shape::Count => "a whole number >= 0".into(),
            Shape::Whole => "a whole number".into(),
            Shape::Pair => "a number or a pair [a, b] of numbers".into(),
            Shape::Triple => "three numbers [x, y, z]".into(),
            Shape::Choice(names) => format!("one of: {}", names.join(", ")),
            Shape::Flag => "true or false".into(),
            Shape::Composite => "a table".into(),
        }
    }
}

/// One end of a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// No bound.
    Open,
    /// The value may equal it.
    Incl(f64),
    /// The value must stay strictly beyond it.
    Excl(f64),
}

/// The values a field's numbers may take (each entry of a pair or triple alike).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// The lower end.
    pub min: Bound,
    /// The upper end.
    pub max: Bound,
    /// Whether +inf is allowed (a deadline of `inf` is none); NaN never is.
    pub infinite: bool,
}

impl Range {
    /// Any finite number.
    pub const ANY: Range = Range {
        min: Bound::Open,
        max: Bound::Open,
        infinite: false,
    };

    /// Whether `x` lies in the range.
    pub fn contains(&self, x: f64) -> bool {
        if x.is_nan() || (x.is_infinite() && !(self.infinite && x > 0.0)) {
            return false;
        }
        let above = match self.min {
            Bound::Open => true,
            Bound::Incl(m) => x >= m,
            Bound::Excl(m) => x > m,
        };
        let below = match self.max {
            Bound::Open => true,
            Bound::Incl(m) => x <= m,
            Bound::Excl(m) => x < m,
        };
        above && below
    }

    /// The range in words: "finite and > 0", "from 1 to 100", "in [0, 1)".
    pub fn describe(&self, whole: bool) -> String {
        let n = super::value::brief;
        if whole {
            return match (self.min, self.max) {
                (Bound::Incl(a), Bound::Incl(b)) => {
                    format!("a whole number from {} to {}", n(a), n(b))
                }
                (Bound::Incl(a), Bound::Open) => format!("a whole number >= {}", n(a)),
                (Bound::Open, Bound::Incl(b)) => format!("a whole number <= {}", n(b)),
                _ => "a whole number".into(),
            };
        }
        let finite = if self.infinite {
            "> 0 or inf"
        } else {
            "finite"
        };
        match (self.min, self.max) {
            (Bound::Incl(a), Bound::Excl(b)) if !self.infinite => {
                format!("in [{}, {})", n(a), n(b))
            }
            (Bound::Incl(a), Bound::Incl(b)) if !self.infinite && a == -b && a < 0.0 => {
                format!("finite and within +/- {}", n(b))
            }
            (Bound::Incl(a), Bound::Incl(b)) if !self.infinite => {
                format!("finite, >= {} and <= {}", n(a), n(b))
            }
            (Bound::Excl(a), Bound::Incl(b)) if !self.infinite => {
                format!("finite, > {} and <= {}", n(a), n(b))
            }
            (Bound::Excl(a), Bound::Excl(b)) if !self.infinite => {
                format!("> {} and < {}", n(a), n(b))
            }
            (Bound::Incl(a), Bound::Open) if !self.infinite => format!("finite and >= {}", n(a)),
            (Bound::Excl(a), Bound::Open) if !self.infinite => format!("finite and > {}", n(a)),
            (Bound::Excl(a), Bound::Open) => format!("> {} (inf: none)", n(a)),
            _ => finite.to_string(),
        }
    }
}

/// The range a tuner searches a field over (a subset of its valid range): what `tune`
/// reads, so that every controller's searched settings and their ranges are declared beside
/// the settings themselves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    /// The lowest value searched.
    pub lo: f64,
    /// The highest value searched.
    pub hi: f64,
    /// Whether the search is uniform in log(value) (gains and weights spanning decades).
    pub log: bool,
}

/// One settings field: everything the code and the docs need to know of it. Written once,
/// beside the field, in a [`settings!`](crate::settings!) block; the block fills in the name,
/// the doc, the default and the shape from the field itself.
#[derive(Clone, Copy)]
pub struct Field {
    /// Its key in a table (the struct field's name).
    pub name: &'static str,
    /// The paper's symbol, for plot labels and the docs ("lambda"); the name if it has none.
    pub symbol: &'static str,
    /// Other keys a table may give it by (the paper's symbols: `lambda`, `nu`, `R`).
    pub aliases: &'static [&'static str],
    /// The unit ("rad", "N m/rad", "s"); empty for a pure number.
    pub unit: &'static str,
    /// What values it takes.
    pub shape: Shape,
    /// Whether it may be absent (an `Option` field: none by default).
    pub optional: bool,
    /// The range its numbers must lie in.
    pub range: Range,
    /// Its default.
    pub default: fn() -> Value,
    /// The field's doc comment.
    pub doc: &'static str,
    /// Whether a sweep may vary it (an axis).
    pub sweep: bool,
    /// An example value for the template where the default is none.
    pub example: Option<&'static str>,
    /// The range a tuner searches, if the field is tuned.
    pub search: Option<Search>,
}

impl fmt::Debug for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for Field {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.shape == other.shape
    }
}

fn no_default() -> Value {
    Value::Absent
}

/// A descriptor to complete with the builder methods; [`settings!`](crate::settings!) sets
/// its name, doc, default and shape.
pub const fn field() -> Field {
    Field {
        name: "",
        symbol: "",
        aliases: &[],
        unit: "",
        shape: Shape::Real,
        optional: false,
        range: Range::ANY,
        default: no_default,
        doc: "",
        sweep: false,
        example: None,
        search: None,
    }
}

impl Field {
    /// The paper's symbol.
    pub const fn symbol(self, symbol: &'static str) -> Self {
        Field { symbol, ..self }
    }
    /// Other keys a table may use.
    pub const fn aliases(self, aliases: &'static [&'static str]) -> Self {
        Field { aliases, ..self }
    }
    /// The unit.
    pub const fn unit(self, unit: &'static str) -> Self {
        Field { unit, ..self }
    }
    /// A sweep may vary it.
    pub const fn sweep(self) -> Self {
        Field {
            sweep: true,
            ..self
        }
    }
    /// An example value for the template (where the default is none).
    pub const fn example(self, example: &'static str) -> Self {
        Field {
            example: Some(example),
            ..self
        }
    }
    /// A tuner searches it over [lo, hi], uniform in the value.
    pub const fn search(self, lo: f64, hi: f64) -> Self {
        Field {
            search: Some(Search { lo, hi, log: false }),
            ..self
        }
    }
    /// A tuner searches it over [lo, hi], uniform in log(value) (lo > 0).
    pub const fn search_log(self, lo: f64, hi: f64) -> Self {
        Field {
            search: Some(Search { lo, hi, log: true }),
            ..self
        }
    }
    /// >= `x`.
    pub const fn min(self, x: f64) -> Self {
        let mut range = self.range;
        range.min = Bound::Incl(x);
        Field { range, ..self }
    }
    /// > `x`.
    pub const fn above(self, x: f64) -> Self {
        let mut range = self.range;
        range.min = Bound::Excl(x);
        Field { range, ..self }
    }
    /// <= `x`.
    pub const fn max(self, x: f64) -> Self {
        let mut range = self.range;
        range.max = Bound::Incl(x);
        Field { range, ..self }
    }
    /// < `x`.
    pub const fn below(self, x: f64) -> Self {
        let mut range = self.range;
        range.max = Bound::Excl(x);
        Field { range, ..self }
    }
    /// Finite and > 0.
    pub const fn positive(self) -> Self {
        self.above(0.0)
    }
    /// Finite and >= 0.
    pub const fn non_negative(self) -> Self {
        self.min(0.0)
    }
    /// Within +/- `x`.
    pub const fn within(self, x: f64) -> Self {
        self.min(-x).max(x)
    }
    /// +inf allowed too.
    pub const fn or_infinite(self) -> Self {
        let mut range = self.range;
        range.infinite = true;
        Field { range, ..self }
    }

    /// What [`settings!`](crate::settings!) fills in from the field itself.
    #[doc(hidden)]
    pub const fn complete(
        self,
        name: &'static str,
        doc: &'static str,
        shape: Shape,
        optional: bool,
        default: fn() -> Value,
    ) -> Self {
        let symbol = if self.symbol.is_empty() {
            name
        } else {
            self.symbol
        };
        Field {
            name,
            symbol,
            doc,
            shape,
            optional,
            default,
            ..self
        }
    }

    /// Whether the field takes names.
    pub fn is_choice(&self) -> bool {
        matches!(self.shape, Shape::Choice(_))
    }

    /// The names of a choice field.
    pub fn choices(&self) -> Option<&'static [&'static str]> {
        match self.shape {
            Shape::Choice(names) => Some(names),
            _ => None,
        }
    }

    /// Whether the field is a count (N, T): its values are whole numbers.
    pub fn is_count(&self) -> bool {
        matches!(self.shape, Shape::Count | Shape::Whole)
    }

    /// What the field takes, in words: its shape and its range ("finite and > 0", "one of:
    /// antithetic, independent").
    pub fn expected(&self) -> String {
        match self.shape {
            Shape::Real | Shape::Pair | Shape::Triple => self.range.describe(false),
            Shape::Count | Shape::Whole => self.range.describe(true),
            other => other.expected(),
        }
    }

    /// The plot label: "lambda (temperature)", or the name if it has no other symbol.
    pub fn label(&self) -> String {
        if self.symbol == self.name {
            self.name.to_string()
        } else {
            format!("{} ({})", self.symbol, self.name)
        }
    }

    /// The first sentence of the doc, for one-line notes.
    pub fn summary(&self) -> &'static str {
        let doc = self.doc.trim_start();
        let end = doc
            .find(". ")
            .map(|i| i + 1)
            .or_else(|| doc.find('\n'))
            .unwrap_or(doc.len());
        doc[..end].trim()
    }

    /// Checks a value against the field's shape and range.
    ///
    /// # Errors
    /// [`SettingError::WrongType`] or [`SettingError::Invalid`], the path the field's name.
    pub fn check(&self, v: &Value) -> Result<(), SettingError> {
        let invalid = || SettingError::Invalid {
            path: self.name.to_string(),
            value: v.brief(),
            expected: self.expected(),
        };
        let numbers: Vec<f64> = match (self.shape, v) {
            (_, Value::Absent) if self.optional => return Ok(()),
            (Shape::Real, Value::Real(x)) => vec![*x],
            (Shape::Count, Value::Count(n)) => vec![*n as f64],
            (Shape::Whole, Value::Whole(n)) => vec![*n as f64],
            (Shape::Pair, Value::Pair(p)) => p.to_vec(),
            (Shape::Triple, Value::Triple(p)) => p.to_vec(),
            (Shape::Choice(names), Value::Choice(c)) if names.contains(c) => return Ok(()),
            (Shape::Flag, Value::Flag(_)) => return Ok(()),
            _ => {
                return Err(SettingError::WrongType {
                    path: self.name.to_string(),
                    value: v.to_string(),
                    expected: self.shape.expected(),
                });
            }
        };
        if numbers.iter().all(|x| self.range.contains(*x)) {
            Ok(())
        } else {
            Err(invalid())
        }
    }

    /// A TOML value read as a value of this field (not range-checked).
    ///
    /// # Errors
    /// [`SettingError::WrongType`] naming the field.
    pub fn parse_toml(&self, t: &toml::Value) -> Result<Value, SettingError> {
        let real = |t: &toml::Value| match t {
            toml::Value::Float(x) => Some(*x),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        let v = match (self.shape, t) {
            (Shape::Real, t) => real(t).map(Value::Real),
            (Shape::Count, toml::Value::Integer(i)) if *i >= 0 => Some(Value::Count(*i as u64)),
            (Shape::Whole, toml::Value::Integer(i)) => Some(Value::Whole(*i)),
            (Shape::Pair, toml::Value::Array(a)) if a.len() == 2 => {
                match (real(&a[0]), real(&a[1])) {
                    (Some(l), Some(r)) => Some(Value::Pair([l, r])),
                    _ => None,
                }
            }
            (Shape::Pair, t) => real(t).map(|x| Value::Pair([x, x])),
            (Shape::Triple, toml::Value::Array(a)) if a.len() == 3 => {
                let v: Option<Vec<f64>> = a.iter().map(real).collect();
                v.map(|v| Value::Triple([v[0], v[1], v[2]]))
            }
            (Shape::Choice(names), toml::Value::String(s)) => {
                names.iter().find(|n| **n == s).map(|n| Value::Choice(n))
            }
            (Shape::Flag, toml::Value::Boolean(b)) => Some(Value::Flag(*b)),
            _ => None,
        };
        v.ok_or_else(|| SettingError::WrongType {
            path: self.name.to_string(),
            value: super::value::brief_toml(t),
            expected: self.shape.expected(),
        })
    }

    /// Reads a CSV cell back as [`Value::cell`] wrote it for this field: empty is
    /// [`Value::Absent`], a name of a choice field, one number (both entries of a pair), or
    /// `l;r` / `x;y;z`. A sweep's groups read their settings columns through it once, so
    /// what they carry on is typed.
    ///
    /// # Errors
    /// A cell this field's shape does not take, naming the field.
    pub fn parse_cell(&self, cell: &str) -> Result<Value, SettingError> {
        let wrong = || SettingError::WrongType {
            path: self.name.to_string(),
            value: format!("'{cell}'"),
            expected: self.shape.expected(),
        };
        if cell.is_empty() {
            return Ok(Value::Absent);
        }
        let reals = |n: usize| -> Result<Vec<f64>, SettingError> {
            let v: Vec<f64> = cell
                .split(';')
                .map(|t| t.parse::<f64>().map_err(|_| wrong()))
                .collect::<Result<_, _>>()?;
            if v.len() == n { Ok(v) } else { Err(wrong()) }
        };
        Ok(match self.shape {
            Shape::Real => Value::Real(reals(1)?[0]),
            Shape::Count => Value::Count(cell.parse().map_err(|_| wrong())?),
            Shape::Whole => Value::Whole(cell.parse().map_err(|_| wrong())?),
            Shape::Pair if !cell.contains(';') => {
                let x = reals(1)?[0];
                Value::Pair([x, x])
            }
            Shape::Pair => {
                let v = reals(2)?;
                Value::Pair([v[0], v[1]])
            }
            Shape::Triple => {
                let v = reals(3)?;
                Value::Triple([v[0], v[1], v[2]])
            }
            Shape::Choice(names) => {
                Value::Choice(names.iter().find(|n| **n == cell).ok_or_else(wrong)?)
            }
            Shape::Flag => Value::Flag(cell.parse().map_err(|_| wrong())?),
            Shape::Composite => return Err(wrong()),
        })
    }

    /// A value as written on the command line or in a CSV cell: a name for a choice, else
    /// TOML (`0.1`, `[1, 2]`, `true`).
    ///
    /// # Errors
    /// As [`Field::parse_toml`].
    pub fn parse_text(&self, text: &str) -> Result<Value, SettingError> {
        if let Shape::Choice(names) = self.shape {
            return names
                .iter()
                .find(|n| **n == text)
                .map(|n| Value::Choice(n))
                .ok_or_else(|| SettingError::WrongType {
                    path: self.name.to_string(),
                    value: format!("'{text}'"),
                    expected: self.shape.expected(),
                });
        }
        let t: toml::Value = toml::from_str::<toml::Table>(&format!("v = {text}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| SettingError::WrongType {
                path: self.name.to_string(),
                value: format!("'{text}'"),
                expected: self.shape.expected(),
            })?;
        self.parse_toml(&t)
    }
}
