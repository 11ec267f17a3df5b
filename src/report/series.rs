//! The one writer of every CSV with a time axis (`trace.csv`, `timing.csv`, the mapping
//! report's trace): a time column and named columns of numbers, each with its own fixed number
//! of decimals, so the same values always give the same bytes (micro-radians for angles,
//! tenths of a milli-newton metre for torques, nanoseconds for compute times).
//!
//! Written atomically ([`crate::report::output`]): a reader sees the old file or the whole new
//! one. A column is a name, its decimals and its values, one per time step; a column whose
//! length differs from the time axis is a programming error and refused before anything is
//! written.

use std::path::Path;

use crate::report::output::{OutputError, write_atomic_with};

/// One column of a time series.
pub struct Column<'a> {
    /// The header cell (with its unit, e.g. `mppi_tau_left_nm`).
    pub name: String,
    /// Decimals written.
    pub decimals: usize,
    /// One value per time step.
    pub values: Box<dyn Fn(usize) -> f64 + 'a>,
    /// How many values there are.
    pub len: usize,
}

impl<'a> Column<'a> {
    /// A column of `len` values given by `value(i)`.
    pub fn new(
        name: impl Into<String>,
        decimals: usize,
        len: usize,
        value: impl Fn(usize) -> f64 + 'a,
    ) -> Self {
        Self {
            name: name.into(),
            decimals,
            values: Box::new(value),
            len,
        }
    }

    /// Component `k` of a series of pairs (a (pitch, roll) or (left, right) signal).
    pub fn pair(name: impl Into<String>, decimals: usize, data: &'a [[f64; 2]], k: usize) -> Self {
        Self::new(name, decimals, data.len(), move |i| data[i][k])
    }

    /// A series of flags as 0 and 1.
    pub fn flags(name: impl Into<String>, data: &'a [bool]) -> Self {
        Self::new(name, 0, data.len(), move |i| f64::from(u8::from(data[i])))
    }
}

/// Writes `t_s` (3 decimals: milliseconds) and the columns, one row per time step.
///
/// # Errors
/// [`OutputError`] if the file cannot be written, or a column's length differs from the
/// time axis (named in the message).
pub fn write_time_series(
    path: &Path,
    t: &[f64],
    columns: &[Column<'_>],
) -> Result<(), OutputError> {
    if let Some(c) = columns.iter().find(|c| c.len != t.len()) {
        return Err(OutputError::Invalid {
            path: path.to_path_buf(),
            message: format!(
                "column {} has {} values for {} time steps",
                c.name,
                c.len,
                t.len()
            ),
        });
    }
    write_atomic_with(path, |w| {
        write!(w, "t_s")?;
        for c in columns {
            write!(w, ",{}", c.name)?;
        }
        writeln!(w)?;
        for (i, t) in t.iter().enumerate() {
            write!(w, "{t:.3}")?;
            for c in columns {
                write!(w, ",{:.*}", c.decimals, (c.values)(i))?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_keep_their_decimals_and_lengths_are_checked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let t = [0.0, 0.001];
        let pairs = [[0.1234567, -0.5], [f64::NAN, 2.0]];
        let flags = [false, true];
        write_time_series(
            &path,
            &t,
            &[
                Column::pair("a_rad", 6, &pairs, 0),
                Column::pair("b_nm", 4, &pairs, 1),
                Column::flags("late", &flags),
            ],
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "t_s,a_rad,b_nm,late\n0.000,0.123457,-0.5000,0\n0.001,NaN,2.0000,1\n"
        );
        let short = [true];
        let err = write_time_series(&path, &t, &[Column::flags("late", &short)]).unwrap_err();
        assert!(
            err.to_string().contains("column late has 1 values for 2"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            text,
            "nothing written"
        );
    }
}
