//! What a Python controller sees each tick (`Measurement`, `Reference`) and the mapping it
//! may reach the joints through (`Mapping`), as small Python classes over NumPy arrays.

use std::path::PathBuf;
use std::sync::Arc;

use ankle_mppi::control::{JointLimits, JointReference};
use ankle_mppi::mapping::Mapping;
use ankle_mppi::plant::{DEFAULT_MODEL, Plant};
use ankle_mppi::sim::experiment::{DEFAULT_WEIGHTS, load_mapping};
use ankle_mppi::sim::scenario::MappingKind;
use nalgebra::Vector2;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::value_error;

/// A 2-vector as a NumPy array.
pub fn array2<'py>(py: Python<'py>, v: Vector2<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, &[v[0], v[1]])
}

/// Two floats from a NumPy array or any sequence of two numbers; `what` names it in errors.
pub fn pair(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector2<f64>> {
    if let Ok(a) = value.extract::<PyReadonlyArray1<'_, f64>>()
        && let Ok(s) = a.as_slice()
        && s.len() == 2
    {
        return Ok(Vector2::new(s[0], s[1]));
    }
    let v: Vec<f64> = value.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what} must be two numbers (left, right), got {}",
            value
                .repr()
                .map_or_else(|_| "?".to_string(), |r| r.to_string())
        ))
    })?;
    if v.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "{what} must be two numbers (left, right), got {} values",
            v.len()
        )));
    }
    Ok(Vector2::new(v[0], v[1]))
}

/// What the robot measures at one tick: the motor angles `psi` (rad) and velocities
/// `psi_dot` (rad/s), left and right, through the robot's sensor stage.
#[pyclass(frozen, module = "ankle_mppi")]
pub struct Measurement {
    pub psi: Vector2<f64>,
    pub psi_dot: Vector2<f64>,
}

#[pymethods]
impl Measurement {
    /// A measurement of motor angles `psi` and velocities `psi_dot` (left, right), e.g. from
    /// an `AnkleEnv` observation: `Measurement(obs[0:2], obs[2:4])`.
    #[new]
    fn new(psi: &Bound<'_, PyAny>, psi_dot: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            psi: pair(psi, "psi")?,
            psi_dot: pair(psi_dot, "psi_dot")?,
        })
    }

    /// The motor angles (left, right), rad.
    #[getter]
    fn psi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array2(py, self.psi)
    }

    /// The motor velocities (left, right), rad/s.
    #[getter]
    fn psi_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array2(py, self.psi_dot)
    }

    fn __repr__(&self) -> String {
        format!(
            "Measurement(psi=[{}, {}], psi_dot=[{}, {}])",
            self.psi[0], self.psi[1], self.psi_dot[0], self.psi_dot[1]
        )
    }
}

/// The joint reference at one tick: `q` (pitch, roll, rad), `q_dot` (rad/s), and the
/// scenario's joint `limits` as `(lower, upper)` arrays, or None.
#[pyclass(frozen, module = "ankle_mppi")]
pub struct Reference {
    pub q: Vector2<f64>,
    pub q_dot: Vector2<f64>,
    pub limits: Option<(Vector2<f64>, Vector2<f64>)>,
}

impl Reference {
    /// The Python view of a tick's reference and limits.
    pub fn of(r: &JointReference, limits: Option<&JointLimits>) -> Self {
        Self {
            q: r.q,
            q_dot: r.q_dot,
            limits: limits.map(|l| (l.lower(), l.upper())),
        }
    }
}

#[pymethods]
impl Reference {
    /// A reference `q`, `q_dot` (pitch, roll) with optional `limits` `(lower, upper)`, e.g.
    /// from an `AnkleEnv` observation: `Reference(obs[4:6], obs[6:8], env.limits)`.
    #[new]
    #[pyo3(signature = (q, q_dot, limits=None))]
    fn new(
        q: &Bound<'_, PyAny>,
        q_dot: &Bound<'_, PyAny>,
        limits: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>)>,
    ) -> PyResult<Self> {
        let limits = match limits {
            Some((l, u)) => Some((pair(&l, "limits' lower")?, pair(&u, "limits' upper")?)),
            None => None,
        };
        Ok(Self {
            q: pair(q, "q")?,
            q_dot: pair(q_dot, "q_dot")?,
            limits,
        })
    }

    /// The desired joint angles (pitch, roll), rad.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array2(py, self.q)
    }

    /// The desired joint velocities (pitch, roll), rad/s.
    #[getter]
    fn q_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array2(py, self.q_dot)
    }

    /// The joint limits `(lower, upper)`, each (pitch, roll) in rad, or None.
    #[getter]
    #[allow(clippy::type_complexity)]
    fn limits<'py>(
        &self,
        py: Python<'py>,
    ) -> Option<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        self.limits.map(|(l, u)| (array2(py, l), array2(py, u)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Reference(q=[{}, {}], q_dot=[{}, {}])",
            self.q[0], self.q[1], self.q_dot[0], self.q_dot[1]
        )
    }
}

/// The actuator-joint mapping q = f(psi) and its Jacobian J = dq/dpsi: the network of the
/// paper (`Mapping.network()`) or the exact kinematics (`Mapping.exact()`), or the one a
/// scenario's controllers see (handed to a controller's `bind`).
#[pyclass(frozen, name = "Mapping", module = "ankle_mppi")]
pub struct PyMapping {
    pub inner: Arc<dyn Mapping>,
}

fn model_geometry(
    model: Option<PathBuf>,
) -> anyhow::Result<ankle_mppi::plant::kinematics::AnkleGeometry> {
    let plant = Plant::load(model.unwrap_or_else(|| PathBuf::from(DEFAULT_MODEL)))?;
    Ok(ankle_mppi::plant::kinematics::AnkleGeometry::from_model(
        plant.model(),
    )?)
}

#[pymethods]
impl PyMapping {
    /// The trained network (`weights`: a weights file; default the bundled 2-32-16-2).
    #[staticmethod]
    #[pyo3(signature = (weights=None, model=None))]
    fn network(weights: Option<PathBuf>, model: Option<PathBuf>) -> PyResult<Self> {
        let geometry = model_geometry(model).map_err(|e| value_error(&e))?;
        let path = weights.unwrap_or_else(|| PathBuf::from(DEFAULT_WEIGHTS));
        let inner = load_mapping(MappingKind::Network, Some(&path), &geometry)
            .map_err(|e| value_error(&e))?;
        Ok(Self { inner })
    }

    /// The exact kinematics of the model (Newton on the loop closure).
    #[staticmethod]
    #[pyo3(signature = (model=None))]
    fn exact(model: Option<PathBuf>) -> PyResult<Self> {
        let geometry = model_geometry(model).map_err(|e| value_error(&e))?;
        let inner =
            load_mapping(MappingKind::Exact, None, &geometry).map_err(|e| value_error(&e))?;
        Ok(Self { inner })
    }

    /// Its name ("network", "exact").
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// q = f(psi): the joint angles (pitch, roll) at motor angles `psi` (left, right).
    /// Raises ValueError outside the mapping's workspace.
    fn joint<'py>(
        &self,
        py: Python<'py>,
        psi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let psi = pair(psi, "psi")?;
        let q = self
            .inner
            .joint(psi)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(array2(py, q))
    }

    /// `(q, J)`: the joint angles and the 2x2 Jacobian dq/dpsi (rows pitch, roll; columns
    /// left, right) at `psi`. Raises ValueError outside the workspace.
    #[allow(clippy::type_complexity)]
    fn joint_and_jacobian<'py>(
        &self,
        py: Python<'py>,
        psi: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)> {
        let psi = pair(psi, "psi")?;
        let (q, j) = self
            .inner
            .joint_and_jacobian(psi)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let jac = Array2::from_shape_vec((2, 2), vec![j[(0, 0)], j[(0, 1)], j[(1, 0)], j[(1, 1)]])
            .expect("2 x 2");
        Ok((array2(py, q), jac.into_pyarray(py)))
    }

    fn __repr__(&self) -> String {
        format!("Mapping({:?})", self.inner.name())
    }
}
