//! Pictures of the ankle through MuJoCo's own renderer (the library's `study::render::panel`,
//! an EGL pbuffer, Mesa's software rasteriser where there is no GPU), for the environment's
//! `render()`.

use std::path::PathBuf;

use ankle_mppi::plant::{DEFAULT_MODEL, Plant};
use ankle_mppi::study::render::panel::Panel;
use ankle_mppi::study::render::{CameraSettings, Pose};
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::signals::pair;

/// An offscreen view of the model: `render(psi, q)` draws the ankle at motor angles `psi`
/// and joint angles `q` as an RGB array `(height, width, 3)`. The EGL context belongs to the
/// thread that made it.
#[pyclass(unsendable, module = "ankle_mppi")]
pub struct Renderer {
    panel: Panel,
    size: (u32, u32),
}

#[pymethods]
impl Renderer {
    #[new]
    #[pyo3(signature = (width=480, height=360, model=PathBuf::from(DEFAULT_MODEL)))]
    fn new(width: u32, height: u32, model: PathBuf) -> PyResult<Self> {
        if width == 0 || height == 0 || width > 1920 || height > 1080 {
            return Err(PyValueError::new_err(format!(
                "a picture of {width} x {height} px: it must be 1 to 1920 x 1 to 1080 (the \
                 model's offscreen buffer)"
            )));
        }
        let plant = Plant::load(&model).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let panel = Panel::new(
            plant.model_arc(),
            (width, height),
            &CameraSettings::default(),
            false,
        )
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(Self {
            panel,
            size: (width, height),
        })
    }

    /// The ankle at motor angles `psi` (left, right) and joint angles `q` (pitch, roll), rad.
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        psi: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let pose = Pose {
            psi: pair(psi, "psi")?,
            q: pair(q, "q")?,
        };
        let view = self
            .panel
            .render(&pose)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let (w, h) = self.size;
        Ok(
            Array3::from_shape_vec((h as usize, w as usize, 3), view.rgb)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
                .into_pyarray(py),
        )
    }
}
