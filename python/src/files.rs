//! `cdsp.read_demos`, `cdsp.read_rollouts` and the objects they return (`Demonstration`, `Rollout`;
//! `Model.rollout` returns a `Rollout` too).

use crate::convert;
use crate::errors;
use formats::rollouts_file::{self, StoredRollout};
use formats::DemoSet;
use ingest::arrays::ArrayDemo;
use model::field::MAX_DIM;
use numpy::{PyArray1, PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::path::PathBuf;
use std::sync::Arc;

/// One demonstration of a demos (or model) file, of a recording ingested, or given as arrays; every array is
/// read-only.
#[pyclass(frozen, module = "cdsp", name = "Demonstration")]
pub struct Demonstration {
    /// The k of /cdsp/demos/<k>/....
    #[pyo3(get)]
    pub index: usize,
    /// The frame of the positions.
    #[pyo3(get)]
    pub frame_id: String,
    /// Number of coordinates (2 to 8).
    #[pyo3(get)]
    pub dim: usize,
    /// Sample stamps, nanoseconds.
    #[pyo3(get)]
    stamps_ns: Py<PyArray1<u64>>,
    /// Seconds since the first sample.
    #[pyo3(get)]
    t: Py<PyArray1<f64>>,
    /// (len, dim) positions.
    #[pyo3(get)]
    position: Py<PyArrayDyn<f64>>,
    /// (len, dim) finite-difference velocities at the same stamps.
    #[pyo3(get)]
    velocity: Py<PyArrayDyn<f64>>,
    /// The recording it came from (path, sha256, format) when the record says, else None.
    #[pyo3(get)]
    source: Py<PyAny>,
    /// The file's cdsp.ingest record.
    #[pyo3(get)]
    record: Py<PyAny>,
    /// Where it came from, for `cdsp.fit` and `cdsp.write_demos` (`crate::fitting`).
    pub origin: Origin,
}

/// Where a [`Demonstration`] came from.
#[derive(Clone)]
pub enum Origin {
    /// Demonstration `index` of a whole set: read from a file (`path`) or ingested from a recording.
    Set {
        /// The set, shared by its demonstrations.
        set: Arc<Origins>,
        /// Which one.
        index: usize,
    },
    /// Arrays given to `Demonstration.from_arrays`.
    Arrays(Arc<ArrayDemo>),
}

/// A set of demonstrations as read or ingested.
pub struct Origins {
    /// The demonstrations with their record (and the file's sha256 when read from one).
    pub set: DemoSet,
    /// The demos file they were read from, as given (`None` for a recording ingested).
    pub path: Option<PathBuf>,
}

impl Demonstration {
    /// Demonstration `k` of `set` as a Python object; `record` is the set's record as Python data.
    pub fn of(
        py: Python<'_>,
        set: &DemoSet,
        k: usize,
        record: &Py<PyAny>,
        origin: Origin,
    ) -> PyResult<Self> {
        let d = &set.demos[k];
        let n = d.dim;
        let source = match source_of(&set.record, k) {
            Some(s) => convert::json_to_py(py, &s)?.unbind(),
            None => py.None(),
        };
        Ok(Demonstration {
            index: k,
            frame_id: d.frame_id.clone(),
            dim: n,
            stamps_ns: convert::vector_array(py, d.stamps_ns.clone())?.unbind(),
            t: convert::vector_array(py, d.times_s())?.unbind(),
            position: convert::points_array(py, d.positions.iter().map(|p| (*p).into()), n)?
                .unbind(),
            velocity: convert::points_array(py, d.velocities.iter().map(|v| (*v).into()), n)?
                .unbind(),
            source,
            record: record.clone_ref(py),
            origin,
        })
    }

    /// Every demonstration of `set` (read from `path`, or ingested), sharing one origin.
    pub fn all_of(py: Python<'_>, set: DemoSet, path: Option<PathBuf>) -> PyResult<Vec<Self>> {
        let record = record_py(py, &set.record)?;
        let shared = Arc::new(Origins { set, path });
        (0..shared.set.demos.len())
            .map(|k| {
                let origin = Origin::Set {
                    set: Arc::clone(&shared),
                    index: k,
                };
                Demonstration::of(py, &shared.set, k, &record, origin)
            })
            .collect()
    }
}

/// A `cdsp.ingest` record as Python data.
pub fn record_py(py: Python<'_>, record: &formats::IngestRecord) -> PyResult<Py<PyAny>> {
    let value = serde_json::to_value(record)
        .map_err(|e| errors::FileFormatError::new_err(e.to_string()))?;
    Ok(convert::json_to_py(py, &value)?.unbind())
}

#[pymethods]
impl Demonstration {
    /// A demonstration of arrays: times t (N,) in seconds from 0, positions (N, n) and, optionally, velocities
    /// (N, n); without them, the central differences cdsp-ingest computes (np.gradient(x, t, edge_order=2)).
    #[staticmethod]
    #[pyo3(signature = (t, positions, velocities = None, *, frame_id = "world"))]
    fn from_arrays(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        positions: &Bound<'_, PyAny>,
        velocities: Option<&Bound<'_, PyAny>>,
        frame_id: &str,
    ) -> PyResult<Demonstration> {
        crate::fitting::from_arrays(py, t, positions, velocities, frame_id)
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.stamps_ns.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Demonstration(index={}, frame_id={:?}, dim={}, samples={})",
            self.index,
            self.frame_id,
            self.dim,
            self.__len__(py)
        )
    }
}

/// The recording demonstration `k` came from, when the record says: its only source, or the recording of the
/// part of a merged ingest file whose range holds `k`.
fn source_of(record: &formats::IngestRecord, k: usize) -> Option<serde_json::Value> {
    let source = match record.sources.as_slice() {
        [only] => only,
        _ => match &record.summary.part_of(k)?.origin {
            formats::ingest_record::Origin::Recording(source) => source,
            formats::ingest_record::Origin::DemosFile { .. } => return None,
        },
    };
    serde_json::to_value(source).ok()
}

/// The demonstrations of a demos.mcap (or of a model.mcap, which carries them).
#[pyfunction]
pub fn read_demos(py: Python<'_>, path: PathBuf) -> PyResult<Vec<Demonstration>> {
    let set = py
        .detach(|| formats::read_demonstrations(&path))
        .map_err(|e| errors::file_error(&e))?;
    Demonstration::all_of(py, set, Some(path))
}

/// One rollout: integrated by `Model.rollout`, or read from a rollouts file; every array is read-only.
#[pyclass(frozen, get_all, module = "cdsp", name = "Rollout")]
pub struct Rollout {
    /// The k of /cdsp/rollouts/<k>/position (None for Model.rollout).
    index: Option<usize>,
    /// "start 3", or a task segment's name.
    label: String,
    /// Sample times, seconds.
    t: Py<PyArray1<f64>>,
    /// Sample stamps, nanoseconds (rounded, as cdsp-replay writes them).
    stamps_ns: Py<PyArray1<u64>>,
    /// (len, dim) positions.
    position: Py<PyArrayDyn<f64>>,
    /// The start, (dim,).
    start: Py<PyArray1<f64>>,
    /// The goal, (dim,).
    goal: Py<PyArray1<f64>>,
    /// "converged", "time_limit", "blocked" or "diverged".
    end: Option<String>,
    /// Perturbations and dwells: kind, sample, start_s, end_s, delta.
    events: Py<PyAny>,
    /// The rollout's row of the file's cdsp.replay table (None for Model.rollout).
    report: Py<PyAny>,
}

/// A row of the rollouts table as the JSON object the file stores.
fn row_json(row: &formats::rollouts_file::RolloutRow) -> PyResult<serde_json::Value> {
    serde_json::to_value(row).map_err(|e| errors::FileFormatError::new_err(e.to_string()))
}

fn end_name(end: model::integrate::EndReason) -> Option<String> {
    serde_json::to_value(end)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
}

impl Rollout {
    /// A path of `model::integrate::integrate`, stamped as `cdsp-replay` stamps it (rounded nanoseconds).
    pub fn integrated(
        py: Python<'_>,
        path: model::integrate::IntegratedPath,
        start: [f64; MAX_DIM],
        goal: [f64; MAX_DIM],
        n: usize,
    ) -> PyResult<Rollout> {
        let stamps: Vec<u64> = path
            .times_s
            .iter()
            .map(|t| (t * 1e9).round().max(0.0) as u64)
            .collect();
        Ok(Rollout {
            index: None,
            label: String::new(),
            stamps_ns: convert::vector_array(py, stamps)?.unbind(),
            position: convert::points_array(py, path.positions.iter().copied(), n)?.unbind(),
            t: convert::vector_array(py, path.times_s)?.unbind(),
            start: convert::vector_array(py, start[..n].to_vec())?.unbind(),
            goal: convert::vector_array(py, goal[..n].to_vec())?.unbind(),
            end: end_name(path.end),
            events: PyList::empty(py).into_any().unbind(),
            report: py.None(),
        })
    }

    fn stored(py: Python<'_>, r: StoredRollout, n: usize) -> PyResult<Rollout> {
        let start = (r.row.as_ref().map(|row| row.start.clone()))
            .or_else(|| r.positions.first().map(|p| p[..n].to_vec()))
            .unwrap_or_default();
        let goal = r
            .row
            .as_ref()
            .map(|row| row.goal.clone())
            .unwrap_or_default();
        let events: Vec<serde_json::Value> = r
            .events
            .iter()
            .map(|e| {
                serde_json::json!({
                    "kind": if e.kind == contract::msgs::cdsp::ReplayEvent::DWELL { "dwell" } else { "perturbation" },
                    "sample": e.sample,
                    "start_s": e.start_s,
                    "end_s": e.end_s,
                    "delta": e.delta,
                })
            })
            .collect();
        Ok(Rollout {
            index: Some(r.index),
            t: convert::vector_array(py, r.stamps_ns.iter().map(|&s| s as f64 * 1e-9).collect())?
                .unbind(),
            stamps_ns: convert::vector_array(py, r.stamps_ns)?.unbind(),
            position: convert::points_array(
                py,
                r.positions.iter().map(|p| formats::point::padded(p).into()),
                n,
            )?
            .unbind(),
            start: convert::vector_array(py, start)?.unbind(),
            goal: convert::vector_array(py, goal)?.unbind(),
            end: r.row.as_ref().and_then(|row| end_name(row.report.end)),
            events: convert::json_to_py(py, &serde_json::Value::Array(events))?.unbind(),
            report: match &r.row {
                Some(row) => convert::json_to_py(py, &row_json(row)?)?.unbind(),
                None => py.None(),
            },
            label: r.label,
        })
    }
}

#[pymethods]
impl Rollout {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.stamps_ns.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Rollout(index={}, label={:?}, samples={}, end={:?})",
            self.index.map_or("None".to_string(), |k| k.to_string()),
            self.label,
            self.__len__(py),
            self.end.as_deref().unwrap_or("unknown")
        )
    }
}

/// The rollouts of a rollouts.mcap written by cdsp-replay, ordered by k.
#[pyfunction]
pub fn read_rollouts(py: Python<'_>, path: PathBuf) -> PyResult<Vec<Rollout>> {
    let file = py
        .detach(|| rollouts_file::read_rollouts(&path))
        .map_err(|e| errors::file_error(&e))?;
    let n = file.dim;
    file.rollouts
        .into_iter()
        .map(|r| Rollout::stored(py, r, n))
        .collect()
}
