//! `cdsp._cdsp`: the Rust core of the `cdsp` Python package (`docs/python.md`).
//!
//! Thin by design: numpy arrays in and out (`convert`), cdsp's errors as Python exceptions with the
//! tools' messages (`errors`), and the library calls themselves — `py_model` loads, evaluates and rolls out a
//! learned model with the `model` crate exactly as `cdsp-replay` does, `files` reads the three kinds of file
//! (`formats::read_demonstrations`, [`rollouts_file`]).
//!
//! Everything but [`rollouts_file`] is behind the `extension` feature, which maturin turns on. The reader is
//! plain Rust:
//!
//! ```
//! use contract::msgs::{Header, PointStamped};
//! use contract::{topics, Ros2McapWriter};
//! use std::collections::BTreeMap;
//!
//! // A rollouts file as cdsp-replay writes one (docs/contract.md): a position channel per rollout and the
//! // `cdsp.replay` record, every value JSON text.
//! let path = std::env::temp_dir().join(format!("cdsp-python-doctest-{}.mcap", std::process::id()));
//! let mut w = Ros2McapWriter::new(std::fs::File::create(&path)?)?;
//! w.declare::<PointStamped>(&topics::rollout_position(0))?;
//! for (i, x) in [0.5, 0.25, 0.125].into_iter().enumerate() {
//!     let stamp = i as u64 * 10_000_000;
//!     w.write(&topics::rollout_position(0), stamp, &PointStamped { header: Header::new(stamp, "world"), point: [x, 0.0, 0.0] })?;
//! }
//! let record = BTreeMap::from([
//!     ("dim".to_string(), "2".to_string()),
//!     ("frame_id".to_string(), "\"world\"".to_string()),
//!     ("rollouts".to_string(), r#"[{"rollout": 0, "label": "start 0", "end": "converged"}]"#.to_string()),
//! ]);
//! w.metadata(topics::METADATA_REPLAY, record)?;
//! w.finish()?;
//!
//! let file = _cdsp::rollouts_file::read_rollouts(&path)?;
//! std::fs::remove_file(&path)?;
//! assert_eq!((file.dim, file.frame_id.as_str()), (2, "world"));
//! let r = &file.rollouts[0];
//! assert_eq!((r.label.as_str(), r.row["end"].as_str()), ("start 0", Some("converged")));
//! assert_eq!(r.stamps_ns, [0, 10_000_000, 20_000_000]);
//! assert_eq!(r.positions.last(), Some(&[0.125, 0.0, 0.0]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#[cfg(feature = "extension")]
mod convert;
#[cfg(feature = "extension")]
mod errors;
#[cfg(feature = "extension")]
mod files;
#[cfg(feature = "extension")]
mod py_model;
pub mod rollouts_file;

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
    Ok(())
}
