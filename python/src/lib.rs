//! `ankle_mppi._core`: the compiled half of the Python package. The Rust library does the
//! work; this crate only converts between Python and it.
//!
//! | module | what |
//! |---|---|
//! | [`convert`] | Python values as TOML values (the `--set` overrides), errors as the CLI prints them |
//! | [`signals`] | the signals a Python controller sees (`Measurement`, `Reference`) and the `Mapping` |
//! | [`controller`] | a Python object as a controller kind of a scenario |
//! | [`run`] | `run`: a scenario's run, as the CLI's `run` does it |
//! | [`sweep`] | `sweep`: a grid of settings, as the CLI's `sweep` does it |
//! | [`render`] | pictures of the ankle through MuJoCo's renderer, for `render()` |
//! | [`env`] | the stepped loop behind the Gymnasium environment, one and many at once |

mod controller;
mod convert;
mod env;
mod render;
mod run;
mod signals;
mod sweep;

use pyo3::prelude::*;

/// The compiled core of `ankle_mppi` (use the package, not this module).
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    controller::register_kind();
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::scenario_names, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_class::<signals::Measurement>()?;
    m.add_class::<signals::Reference>()?;
    m.add_class::<signals::PyMapping>()?;
    m.add_class::<env::Env>()?;
    m.add_class::<env::VecEnv>()?;
    m.add_class::<render::Renderer>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
