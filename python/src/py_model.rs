//! `cdsp.Model`: a learned model loaded as `cdsp-replay` loads it (`model::load`), evaluated and rolled out
//! with the very functions `cdsp-replay` uses (`model::Model::velocity`, `model::integrate::integrate`).

use crate::convert::{self, States};
use crate::errors;
use crate::files::Rollout;
use crate::memory;
use model::field::MAX_DIM;
use model::integrate::{integrate, Method, StopRule, Unguarded};
use model::{GoalField, LoadError, LoadedModel, Towards};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// Batches of at least this many states are evaluated with the GIL released (below it, releasing and
/// taking it back costs more than it frees).
const DETACHED_ROWS: usize = 256;

struct Loaded {
    /// The file it was opened from (`None` for a model fitted in memory).
    path: Option<PathBuf>,
    loaded: LoadedModel,
    /// The files `save` must never replace: the model's own and the demos files it was fitted on.
    inputs: Vec<PathBuf>,
}

/// A learned contracting model bound to a goal; see the stubs (`cdsp/_cdsp.pyi`) for the Python API.
#[pyclass(frozen, module = "cdsp", name = "Model")]
pub struct Model {
    shared: Arc<Loaded>,
    goal: [f64; MAX_DIM],
}

impl Model {
    /// A model fitted in memory (`cdsp.fit`) on the demos files `inputs` (none for arrays or a recording).
    pub fn fitted(loaded: LoadedModel, inputs: Vec<PathBuf>) -> Model {
        Model::shared(Loaded {
            path: None,
            loaded,
            inputs,
        })
    }

    fn shared(loaded: Loaded) -> Model {
        let mut goal = [0.0; MAX_DIM];
        let m = &loaded.loaded.model;
        goal[..m.dim()].copy_from_slice(m.goal());
        Model {
            shared: Arc::new(loaded),
            goal,
        }
    }

    fn learned(&self) -> &model::Model {
        &self.shared.loaded.model
    }

    fn dim_(&self) -> usize {
        self.learned().dim()
    }

    /// `out = f(x)` towards this model's goal for every row of `xs`.
    fn velocities(&self, xs: &[f64], out: &mut [f64]) {
        let (m, n) = (self.learned(), self.dim_());
        let goal = &self.goal[..n];
        for (x, v) in xs.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            m.velocity(x, goal, v);
        }
    }

    fn jacobians(&self, xs: &[f64], out: &mut [f64]) {
        let (m, n) = (self.learned(), self.dim_());
        let goal = &self.goal[..n];
        for (x, j) in xs.chunks_exact(n).zip(out.chunks_exact_mut(n * n)) {
            m.jacobian(x, goal, j);
        }
    }

    /// Evaluates `eval` over the states in `x` into `width` values per state: `(width,)` for one state,
    /// `(N, width)` (or `(N, n, n)` for Jacobians) for a batch.
    fn map_states<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        width: usize,
        what: &str,
        eval: fn(&Self, &[f64], &mut [f64]),
        shape: fn(Python<'py>, Vec<f64>, usize) -> Bound<'py, PyArrayDyn<f64>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.dim_();
        let x = convert::real(x, "x")?;
        let view = x.as_array();
        match States::of(&view, n, "x")? {
            States::One(x) => {
                let mut out = [0.0; MAX_DIM * MAX_DIM];
                eval(self, &x[..n], &mut out[..width]);
                convert::finite_results(&out[..width], width, what, false)?;
                let flat = PyArray1::from_slice(py, &out[..width]);
                if width == n {
                    Ok(flat.to_dyn().clone())
                } else {
                    Ok(flat.reshape([n, n])?.to_dyn().clone())
                }
            }
            States::Batch { rows, data } => {
                let xs = data.as_slice();
                let mut out = vec![0.0; rows * width];
                if rows >= DETACHED_ROWS {
                    py.detach(|| eval(self, xs, &mut out));
                } else {
                    eval(self, xs, &mut out);
                }
                convert::finite_results(&out, width, what, true)?;
                Ok(shape(py, out, n))
            }
        }
    }
}

fn positive(value: f64, what: &str) -> PyResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PyValueError::new_err(format!(
            "{what} must be a positive number, got {value}"
        )))
    }
}

#[pymethods]
impl Model {
    /// Loads a model.mcap as cdsp-replay does, recomputing its certificate; raises UncertifiedModelError
    /// when it does not verify, unless allow_uncertified.
    #[staticmethod]
    #[pyo3(signature = (path, *, allow_uncertified = false))]
    fn open(py: Python<'_>, path: PathBuf, allow_uncertified: bool) -> PyResult<Self> {
        let loaded = py
            .detach(|| model::load(&path, allow_uncertified))
            .map_err(|e| match e {
                e @ LoadError::Uncertified { .. } => errors::uncertified(&e),
                other => errors::file_error(&other),
            })?;
        Ok(Model::shared(Loaded {
            inputs: vec![path.clone()],
            path: Some(path),
            loaded,
        }))
    }

    /// Writes the model file: the model, the demonstrations it was fitted on with their record, and the fit's
    /// progress, as cdsp-learn writes it (the same bytes for the same demonstrations and settings). Written to
    /// a temporary file and renamed; never over the demos files it was fitted on.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let file = self.shared.loaded.to_file();
        let inputs: Vec<&std::path::Path> =
            self.shared.inputs.iter().map(PathBuf::as_path).collect();
        py.detach(|| file.write(&path, &inputs))
            .map_err(|e| match e {
                model::file::ModelError::Output(out) => errors::output_error(&out),
                other => errors::file_error(&other),
            })
    }

    /// Number of coordinates of a state (2 or 3 for positions, up to 8 in joint space).
    #[getter]
    fn dim(&self) -> usize {
        self.dim_()
    }

    /// The goal this model reaches, shape (dim,).
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        convert::vector_array(py, self.goal[..self.dim_()].to_vec())
    }

    /// The goal of the demonstrations the model was fitted to.
    #[getter]
    fn training_goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        convert::vector_array(py, self.learned().goal().to_vec())
    }

    /// Whether the certificate verified when the model was opened.
    #[getter]
    fn certified(&self) -> bool {
        self.shared.loaded.certification.is_certified()
    }

    /// The file the model was read from (None for a model fitted in memory).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.shared.path.clone()
    }

    /// SHA-256 of the model file (None for a model fitted in memory).
    #[getter]
    fn sha256(&self) -> Option<&str> {
        self.shared
            .path
            .as_ref()
            .map(|_| self.shared.loaded.sha256.as_str())
    }

    /// The model family in words.
    #[getter]
    fn family(&self) -> String {
        self.learned().family_name()
    }

    /// Mean sampling period of the demonstrations, seconds (cdsp-replay's default step).
    #[getter]
    fn sample_period(&self) -> f64 {
        self.learned().sample_period_s()
    }

    /// The same model towards another goal (shape (dim,)), sharing the parameters.
    fn with_goal(&self, goal: &Bound<'_, PyAny>) -> PyResult<Self> {
        let goal = convert::real(goal, "goal")?;
        let view = goal.as_array();
        let goal = convert::one_state(&view, self.dim_(), "goal")?;
        Ok(Model {
            shared: Arc::clone(&self.shared),
            goal,
        })
    }

    /// f(x) towards goal: (dim,) -> (dim,), (N, dim) -> (N, dim); ValueError for a wrong shape or a
    /// non-finite coordinate.
    fn velocity<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.dim_();
        self.map_states(py, x, n, "f(x)", Self::velocities, convert::batch_array)
    }

    /// df/dx: (dim, dim) for one state, (N, dim, dim) for a batch.
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.dim_();
        self.map_states(
            py,
            x,
            n * n,
            "df/dx",
            Self::jacobians,
            convert::blocks_array,
        )
    }

    /// RK4 of step dt for steps * dt seconds from x0, ending early within tol of the goal or on
    /// divergence: cdsp-replay's integrator, the same numbers.
    #[pyo3(signature = (x0, dt, steps, *, tol = 0.0))]
    fn rollout(
        &self,
        py: Python<'_>,
        x0: &Bound<'_, PyAny>,
        dt: f64,
        steps: usize,
        tol: f64,
    ) -> PyResult<Rollout> {
        let n = self.dim_();
        let x0 = convert::real(x0, "x0")?;
        let view = x0.as_array();
        let start = convert::one_state(&view, n, "x0")?;
        let step_s = positive(dt, "dt")?;
        if steps == 0 {
            return Err(PyValueError::new_err("steps must be at least 1"));
        }
        let time_limit_s = positive(steps as f64 * step_s, "dt * steps")?;
        if !(tol.is_finite() && tol >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "tol must be a finite distance >= 0, got {tol}"
            )));
        }
        memory::check_rollout(steps, n)?;
        let stop = StopRule {
            goal_tolerance: tol,
            time_limit_s,
        };
        let path = py.detach(|| {
            let field: &dyn GoalField = self.learned();
            let towards = Towards::new(field, &self.goal[..n]);
            integrate(
                &towards,
                &Unguarded,
                &Method::Rk4 { step_s },
                &stop,
                &start,
                &self.goal,
                &[],
            )
        });
        Rollout::integrated(py, path, start, self.goal, n)
    }

    /// Recomputes the certificate with cdsp-learn certify's audit; a report, never an exception.
    fn certify(&self, py: Python<'_>) -> PyResult<CertificateReport> {
        let audit = py.detach(|| self.learned().audit());
        CertificateReport::new(py, self.learned(), audit)
    }

    /// The model's record as plain data: settings, fit, provenance, lineage, certification.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let l = &self.shared.loaded;
        let m = &l.model;
        let value = serde_json::json!({
            "path": self.shared.path.as_ref().map(|p| p.display().to_string()),
            "sha256": self.sha256(),
            "family": m.family_name(),
            "dim": m.dim(),
            "training_goal": m.goal(),
            "scale": m.scale,
            "rate": m.rate,
            "sample_period_s": m.sample_period_s(),
            "format_version": m.format_version,
            "certification": l.certification,
            "settings": m.settings,
            "data": m.data,
            "fit": m.fit,
            "provenance": m.provenance,
            "lineage": l.lineage,
            "demonstrations": l.demos.demos.len(),
        });
        convert::json_to_py(py, &value)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, dim={}, goal={:?}, certified={})",
            self.shared
                .path
                .as_ref()
                .map_or("fitted in memory".into(), |p| p.display().to_string()),
            self.dim_(),
            &self.goal[..self.dim_()],
            if self.certified() { "True" } else { "False" }
        )
    }
}

/// What `Model.certify()` recomputed: the certificate from the parameters and `cdsp-learn certify`'s audit.
#[pyclass(frozen, get_all, module = "cdsp", name = "CertificateReport")]
pub struct CertificateReport {
    /// The certificate holds, recomputed from the parameters.
    verified: bool,
    /// Why it does not, else None.
    error: Option<String>,
    /// The model family in words.
    family: String,
    /// "vertex" or "polynomial".
    method: Option<String>,
    /// The certified contraction rate, 1/s.
    rate: Option<f64>,
    /// Largest eigenvalue that must be negative.
    margin: Option<f64>,
    /// The metric M, (dim, dim).
    metric: Option<Py<PyArrayDyn<f64>>>,
    /// The exact margin over the slope vertices (h <= 16).
    vertex_margin: Option<f64>,
    /// The sampled witness (at most the margin when the certificate is valid).
    witness_margin: Option<f64>,
    /// How many points the witness sampled.
    witness_points: Option<usize>,
    /// What the verified certificate proves, one statement each.
    proves: Vec<String>,
    /// The recomputed bounds of the change of coordinates ({"flow": ...} or {"warp": ...}).
    bounds: Option<Py<PyAny>>,
}

impl CertificateReport {
    fn new(
        py: Python<'_>,
        model: &model::Model,
        audit: Result<model::Audit, model::CertificateError>,
    ) -> PyResult<Self> {
        let family = model.family_name();
        let audit = match audit {
            Ok(a) => a,
            Err(e) => {
                return Ok(CertificateReport {
                    verified: false,
                    error: Some(e.to_string()),
                    family,
                    method: None,
                    rate: None,
                    margin: None,
                    metric: None,
                    vertex_margin: None,
                    witness_margin: None,
                    witness_points: None,
                    proves: Vec::new(),
                    bounds: None,
                })
            }
        };
        let r = &audit.report;
        let n = model.dim();
        let bounds = match (&r.warp, &r.flow) {
            (Some(w), _) => Some(serde_json::json!({ "warp": w })),
            (None, Some(f)) => Some(serde_json::json!({ "flow": f })),
            (None, None) => None,
        };
        Ok(CertificateReport {
            verified: true,
            error: None,
            family,
            method: Some(r.method.to_string()),
            rate: Some(r.rate),
            margin: Some(r.margin),
            metric: Some(convert::frozen(convert::batch_array(py, r.metric.clone(), n))?.unbind()),
            vertex_margin: audit.vertex_margin,
            witness_margin: Some(audit.witness_margin),
            witness_points: Some(audit.witness_points),
            proves: r.statements(),
            bounds: bounds
                .map(|b| convert::json_to_py(py, &b).map(Bound::unbind))
                .transpose()?,
        })
    }
}

#[pymethods]
impl CertificateReport {
    fn __repr__(&self) -> String {
        match (&self.error, self.margin) {
            (Some(e), _) => format!("CertificateReport(verified=False, error={e:?})"),
            (None, margin) => format!(
                "CertificateReport(verified=True, method={:?}, rate={:?}, margin={:?})",
                self.method.as_deref().unwrap_or(""),
                self.rate.unwrap_or(f64::NAN),
                margin.unwrap_or(f64::NAN)
            ),
        }
    }

    fn __bool__(&self) -> bool {
        self.verified
    }
}
