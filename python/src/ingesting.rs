//! `cdsp.ingest`: a recording read and cut into demonstrations as `cdsp-ingest` does (`ingest::job::Job` with
//! the tool's options, `ingest::options::IngestOptions`), kept in memory for `cdsp.fit` or `cdsp.write_demos`.

use crate::errors;
use crate::files::Demonstration;
use formats::DemoSet;
use ingest::job::JobError;
use ingest::options::{IngestOptions, SpeedLimit};
use ingest::pipeline::{Smoothing, Window};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The recording at `path` made into demonstrations, with `cdsp-ingest`'s options as keywords.
#[pyfunction]
#[pyo3(name = "ingest", signature = (path, **settings))]
pub fn ingest_recording(
    py: Python<'_>,
    path: PathBuf,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<Demonstration>> {
    let mut options = IngestOptions::default();
    let mut given = Vec::new();
    for (key, value) in settings.into_iter().flat_map(|d| d.iter()) {
        let key: String = key.extract()?;
        set_option(&mut options, &key, &value)?;
        given.push(key);
    }
    let flag = |id: &str| id.to_string();
    (options.check_values(&flag))
        .and_then(|()| options.check_combination(&|id| given.iter().any(|g| g == id), &flag))
        .map_err(PyValueError::new_err)?;
    let set = py.detach(|| read(&options, &path)).map_err(|e| match e {
        JobError::Pipeline { .. } | JobError::Settings(_) => {
            PyValueError::new_err(contract::error_text(&e))
        }
        other => errors::file_error(&other),
    })?;
    Demonstration::all_of(py, set, None)
}

fn read(options: &IngestOptions, path: &std::path::Path) -> Result<DemoSet, JobError> {
    let settings = |dim| Ok(options.settings(dim));
    let job = options.job(&settings, false);
    let content = ingest::sources::content_file(path)?;
    let item = job.ingest(path, &content, false)?;
    let record = item.record(&job);
    Ok(DemoSet {
        demos: item.outcome.demos,
        record,
        file_sha256: None,
    })
}

/// Sets option `key` of `o` to `value`.
fn set_option(o: &mut IngestOptions, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    let text = || -> PyResult<Option<String>> { value.extract() };
    let names = || -> PyResult<Vec<String>> { value.extract() };
    let number = || -> PyResult<f64> { value.extract() };
    match key {
        "joint" => o.joint = text()?,
        "user" => o.user = text()?,
        "topic" => o.topic = text()?,
        "joint_state" => o.joint_state = text()?,
        "joints" => o.joints = names()?,
        "arm" => {
            o.arm = match text()?.as_deref() {
                None => None,
                Some(arm @ ("left" | "right")) => Some(arm.to_string()),
                Some(other) => {
                    return Err(PyValueError::new_err(format!(
                        "arm must be \"left\" or \"right\", got {other:?}"
                    )))
                }
            }
        }
        "prismatic" => o.prismatic = names()?,
        "segments" => {
            o.segments = (value.extract::<Vec<(f64, f64)>>()?)
                .into_iter()
                .map(|(start_s, end_s)| Window { start_s, end_s })
                .collect()
        }
        "keep_all" => o.keep_all = value.extract()?,
        "smooth" => {
            o.smooth = match value.extract::<Option<(usize, usize)>>() {
                Ok(Some((window, order))) => format!("{window},{order}"),
                Ok(None) => "none".to_string(),
                Err(_) => value.extract::<String>()?,
            }
            .parse::<Smoothing>()
            .map_err(PyValueError::new_err)?
        }
        "rest_speed" => o.rest_speed = number()?,
        "move_speed" => o.move_speed = number()?,
        "min_duration" => o.min_duration = number()?,
        "max_speed" => {
            let limit = value.extract::<Option<f64>>()?;
            if limit.is_some_and(|v| !(v > 0.0 && v.is_finite())) {
                return Err(PyValueError::new_err(format!(
                    "max_speed must be a positive speed or None, got {value}"
                )));
            }
            o.max_speed = Some(SpeedLimit(limit));
        }
        "max_gap" => o.max_gap = number()?,
        "goal_radius" => o.goal_radius = number()?,
        "skeleton" => {
            return Err(PyTypeError::new_err(
                "ingest() keeps the demonstrations in memory; the raw skeleton is written beside a demos \
                 file by the cdsp-ingest tool (--skeleton)",
            ))
        }
        _ => {
            return Err(PyTypeError::new_err(format!(
                "ingest() got an unexpected keyword argument {key:?}; the settings are cdsp-ingest's \
                 options: {}",
                IngestOptions::NAMES.join(", ")
            )))
        }
    }
    Ok(())
}
