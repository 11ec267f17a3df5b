//! Python values as TOML values, and the library's errors as Python exceptions with the
//! message the CLI prints.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A Python value as the TOML value `--set PATH=VALUE` would read: bool, int, float, str,
/// a list or tuple (an array), a dict (a table); a NumPy scalar by its Python value.
pub fn to_toml(value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<toml::Value>> = value.try_iter()?.map(|v| to_toml(&v?)).collect();
        return Ok(toml::Value::Array(items?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            table.insert(k.extract::<String>()?, to_toml(&v)?);
        }
        return Ok(toml::Value::Table(table));
    }
    // NumPy scalars and arrays: their Python value (`item()`, `tolist()`).
    for method in ["tolist", "item"] {
        if value.hasattr(method)? {
            let plain = value.call_method0(method)?;
            if !plain.is(value) {
                return to_toml(&plain);
            }
        }
    }
    Err(PyTypeError::new_err(format!(
        "{} is no setting value (bool, int, float, str, list or dict)",
        value.repr()?
    )))
}

/// The error and its causes, each once, as the CLI prints them after `error: `.
pub fn message(e: &anyhow::Error) -> String {
    let mut message = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}

/// A library error as a Python `ValueError` with the CLI's message.
pub fn value_error(e: &anyhow::Error) -> PyErr {
    PyValueError::new_err(message(e))
}
