//! A Python object as a controller of a scenario: a controller kind `python` registered with
//! the library's registry, so that the run builds it behind the reading guard like any other
//! and traces, metrics, figures and the table name it like a built-in.
//!
//! The object has `reset(measurement)` and `tick(measurement, reference) -> torques` (two
//! numbers, or a dict with `torque` and optionally `q_estimate`, `q_dot_estimate`,
//! `psi_desired`, `psi_dot_desired` for the trace), and optionally `bind(mapping)`, called when
//! the run builds it with the mapping the scenario's controllers see. An exception it raises
//! stops the run: the tick returns a non-finite torque, the loop refuses it, and the run
//! raises the object's exception ([`PyConfig::take_error`]).

use std::any::Any;
use std::fmt;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use ankle_mppi::control::kind::{BuildContext, ControllerConfig, ControllerKind};
use ankle_mppi::control::registry::{self, ControllerSpec};
use ankle_mppi::control::{
    Command, Controller, JointLimits, JointReference, Measurement, TickStatus,
};
use ankle_mppi::settings::{SettingError, Value};
use nalgebra::Vector2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::signals::{self, PyMapping, Reference, pair};

/// The kind of every Python controller. A scenario file cannot name it: its controllers are
/// given from Python.
pub static PYTHON_KIND: ControllerKind = ControllerKind {
    kind: "python",
    label: "Python",
    // tab10's olive: not the blue, orange, red or grey that mean MPPI, PD, limits, desired.
    colour: [188, 189, 34],
    seeded: false,
    parse: refuse_table,
    fields: &[],
};

fn refuse_table(_: &toml::Table) -> Result<Arc<dyn ControllerConfig>, SettingError> {
    Err(SettingError::Invalid {
        path: "kind".to_string(),
        value: "\"python\"".to_string(),
        expected: "given from Python (ankle_mppi.run(scenario, controllers={name: obj})), not \
                   in a scenario file"
            .to_string(),
    })
}

/// Registers [`PYTHON_KIND`] once (a second import of the module finds it there).
pub fn register_kind() {
    if registry::lookup(PYTHON_KIND.kind).is_none() {
        // Only a duplicate can be refused, and there is none.
        let _ = registry::register(&PYTHON_KIND);
    }
}

/// The first error a Python controller raised, shared by its configuration and each
/// controller built from it.
type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

fn store(slot: &ErrorSlot, e: PyErr) {
    let mut s = slot.lock().unwrap_or_else(|p| p.into_inner());
    if s.is_none() {
        *s = Some(e);
    }
}

/// A Python controller's configuration: the object itself.
pub struct PyConfig {
    object: Py<PyAny>,
    class: String,
    error: ErrorSlot,
}

impl fmt::Debug for PyConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PyConfig({})", self.class)
    }
}

impl PyConfig {
    /// The spec of controller `name`, the object `object`: checked for the two methods.
    pub fn spec(name: &str, object: &Bound<'_, PyAny>) -> PyResult<(ControllerSpec, Arc<Self>)> {
        for method in ["reset", "tick"] {
            if !object.hasattr(method)? {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "controller '{name}': {} has no method `{method}` (a controller needs \
                     reset(measurement) and tick(measurement, reference) -> torques)",
                    object.repr()?
                )));
            }
        }
        let ty = object.get_type();
        let class = format!("{}.{}", ty.module()?, ty.qualname()?);
        let config = Arc::new(Self {
            object: object.clone().unbind(),
            class,
            error: ErrorSlot::default(),
        });
        let spec = ControllerSpec::new(
            name,
            &PYTHON_KIND,
            Arc::clone(&config) as Arc<dyn ControllerConfig>,
        );
        Ok((spec, config))
    }

    /// The first exception the object raised in the run, if any.
    pub fn take_error(&self) -> Option<PyErr> {
        self.error.lock().unwrap_or_else(|p| p.into_inner()).take()
    }
}

impl ControllerConfig for PyConfig {
    fn kind(&self) -> &'static ControllerKind {
        &PYTHON_KIND
    }

    fn get(&self, _name: &str) -> Option<Value> {
        None
    }

    fn with(&self, name: &str, _value: Value) -> Result<Arc<dyn ControllerConfig>, SettingError> {
        Err(SettingError::Unknown {
            path: String::new(),
            key: name.to_string(),
            known: "none: a Python controller's settings are its object's own".to_string(),
        })
    }

    fn build(&self, ctx: &BuildContext) -> anyhow::Result<Box<dyn Controller>> {
        Python::attach(|py| {
            let object = self.object.bind(py);
            if object.hasattr("bind")? {
                let mapping = PyMapping {
                    inner: Arc::clone(&ctx.mapping),
                };
                object.call_method1("bind", (mapping,))?;
            }
            Ok::<_, PyErr>(())
        })
        .map_err(|e| {
            let text = e.to_string();
            store(&self.error, e);
            anyhow::anyhow!("{}.bind raised {text}", self.class)
        })?;
        Ok(Box::new(PyController {
            name: self.class.clone(),
            object: Python::attach(|py| self.object.clone_ref(py)),
            error: Arc::clone(&self.error),
        }))
    }

    fn to_table(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("class".to_string(), toml::Value::String(self.class.clone()));
        t
    }

    fn same_as(&self, other: &dyn ControllerConfig) -> bool {
        other
            .as_any()
            .downcast_ref::<Self>()
            .is_some_and(|o| o.object.as_ptr() == self.object.as_ptr())
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The controller the run ticks: each tick takes the interpreter and calls the object.
struct PyController {
    name: String,
    object: Py<PyAny>,
    error: ErrorSlot,
}

impl PyController {
    fn failed(&self) -> bool {
        self.error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_some()
    }

    fn call(
        &self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> PyResult<Command> {
        Python::attach(|py| {
            let measurement = signals::Measurement {
                psi: m.psi,
                psi_dot: m.psi_dot,
            };
            let out = self
                .object
                .bind(py)
                .call_method1("tick", (measurement, Reference::of(r, limits)))?;
            let nan = Vector2::repeat(f64::NAN);
            let mut command = Command {
                torque: nan,
                psi_desired: nan,
                psi_dot_desired: nan,
                q_estimate: nan,
                q_dot_estimate: nan,
            };
            match out.cast::<PyDict>() {
                Ok(d) => {
                    let Some(torque) = d.get_item("torque")? else {
                        return Err(pyo3::exceptions::PyValueError::new_err(format!(
                            "{}.tick returned a dict without 'torque'",
                            self.name
                        )));
                    };
                    command.torque = pair(&torque, "torque")?;
                    for (key, slot) in [
                        ("q_estimate", &mut command.q_estimate),
                        ("q_dot_estimate", &mut command.q_dot_estimate),
                        ("psi_desired", &mut command.psi_desired),
                        ("psi_dot_desired", &mut command.psi_dot_desired),
                    ] {
                        if let Some(v) = d.get_item(key)? {
                            *slot = pair(&v, key)?;
                        }
                    }
                }
                Err(_) => command.torque = pair(&out, &format!("{}.tick's torque", self.name))?,
            }
            Ok(command)
        })
    }
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, m: &Measurement) {
        if self.failed() {
            return;
        }
        let result = Python::attach(|py| {
            let measurement = signals::Measurement {
                psi: m.psi,
                psi_dot: m.psi_dot,
            };
            self.object
                .bind(py)
                .call_method1("reset", (measurement,))
                .map(|_| ())
        });
        if let Err(e) = result {
            store(&self.error, e);
        }
    }

    fn tick(
        &mut self,
        m: &Measurement,
        r: &JointReference,
        limits: Option<&JointLimits>,
    ) -> (Command, TickStatus) {
        let start = Instant::now();
        let command = if self.failed() {
            Err(())
        } else {
            self.call(m, r, limits).map_err(|e| store(&self.error, e))
        };
        // After an exception a non-finite torque: the loop refuses it and stops the run,
        // which then raises the exception.
        let command = command.unwrap_or_else(|()| {
            let nan = Vector2::repeat(f64::NAN);
            Command {
                torque: nan,
                psi_desired: nan,
                psi_dot_desired: nan,
                q_estimate: nan,
                q_dot_estimate: nan,
            }
        });
        (command, TickStatus::direct(start, None))
    }
}
