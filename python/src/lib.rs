//! `cdsp._cdsp`: the Rust core of the `cdsp` Python package (`docs/python.md`).
//!
//! Thin by design: numpy arrays in and out (`convert`), cdsp's errors as Python exceptions with the
//! tools' messages (`errors`), and the library calls themselves — `py_model` loads, evaluates and rolls out a
//! learned model with the `model` crate exactly as `cdsp-replay` does, `files` reads the three kinds of file
//! (`formats::read_demonstrations`, `formats::rollouts_file`); `fitting` fits a model from demonstrations read,
//! ingested or given as arrays with `learn::learn_model`, as `cdsp-learn` does; `memory` refuses a rollout that
//! cannot fit in memory.
//!
//! Everything is behind the `extension` feature, which maturin turns on.

#[cfg(feature = "extension")]
mod convert;
#[cfg(feature = "extension")]
mod errors;
#[cfg(feature = "extension")]
mod files;
#[cfg(feature = "extension")]
mod fitting;
#[cfg(feature = "extension")]
mod ingesting;
#[cfg(feature = "extension")]
mod memory;
#[cfg(feature = "extension")]
mod py_model;

#[cfg(feature = "extension")]
use pyo3::prelude::*;

#[cfg(feature = "extension")]
#[pymodule]
fn _cdsp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", contract::TOOL_VERSION)?;
    errors::register(m)?;
    m.add_class::<py_model::Model>()?;
    m.add_class::<py_model::CertificateReport>()?;
    m.add_class::<files::Demonstration>()?;
    m.add_class::<files::Rollout>()?;
    m.add_function(wrap_pyfunction!(files::read_demos, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_rollouts, m)?)?;
    m.add_function(wrap_pyfunction!(fitting::fit, m)?)?;
    m.add_function(wrap_pyfunction!(fitting::write_demos, m)?)?;
    m.add_function(wrap_pyfunction!(ingesting::ingest_recording, m)?)?;
    Ok(())
}
