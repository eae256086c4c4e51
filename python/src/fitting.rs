//! `cdsp.fit`, `cdsp.write_demos` and `Demonstration.from_arrays`: demonstrations made into the very set
//! `cdsp-learn` would read, fitted by `learn::learn_model` on a thread of its own while the calling thread
//! shows progress and watches for Ctrl-C (`learn::Cancel` stops the fit within an iteration).

use crate::convert;
use crate::errors;
use crate::files::{Demonstration, Origin, Origins};
use crate::py_model::Model;
use formats::DemoSet;
use ingest::arrays::{self, ArrayDemo};
use learn::inputs::{combine, DemosInput};
use learn::options::{FitOptions, MetricChoice, Misplaced, ModelChoice};
use learn::{Cancel, FitError, LearnError, Learned};
use model::settings::ProgressRecord;
use model::LoadedModel;
use numpy::PyUntypedArrayMethods;
use pyo3::exceptions::{PyNotImplementedError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// How often the waiting thread looks for Ctrl-C when the fit reports nothing.
const POLL: Duration = Duration::from_millis(40);

/// `Demonstration.from_arrays`: `t` `(N,)`, `positions` `(N, n)` and optionally `velocities` `(N, n)`.
pub fn from_arrays(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
    velocities: Option<&Bound<'_, PyAny>>,
    frame_id: &str,
) -> PyResult<Demonstration> {
    let times_s = column(t, "t")?;
    let (positions, dim) = rows(positions, "positions")?;
    let velocities = match velocities {
        Some(v) => {
            let (v, width) = rows(v, "velocities")?;
            if width != dim {
                return Err(PyValueError::new_err(format!(
                    "velocities have {width} columns but positions {dim}"
                )));
            }
            Some(v)
        }
        None => None,
    };
    let demo = ArrayDemo {
        times_s,
        positions,
        velocities,
    };
    let set = arrays::demo_set(std::slice::from_ref(&demo), dim, frame_id)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let record = crate::files::record_py(py, &set.record)?;
    Demonstration::of(py, &set, 0, &record, Origin::Arrays(Arc::new(demo)))
}

/// A one-dimensional float64 array-like.
fn column(x: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let array = convert::real(x, what)?;
    match array.shape() {
        [_] => Ok(array.as_array().iter().copied().collect()),
        shape => Err(PyValueError::new_err(format!(
            "{what} must have shape (N,), got {shape:?}"
        ))),
    }
}

/// A two-dimensional float64 array-like, row-major, with its number of columns.
fn rows(x: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f64>, usize)> {
    let array = convert::real(x, what)?;
    match *array.shape() {
        [_, cols] => Ok((array.as_array().iter().copied().collect(), cols)),
        ref shape => Err(PyValueError::new_err(format!(
            "{what} must have shape (N, n), one row per sample, got {shape:?}"
        ))),
    }
}

/// Demonstrations as the set `cdsp-learn` would read: which set, which of its demonstrations, and the files
/// the model's provenance names.
struct Resolved {
    set: DemoSet,
    select: Option<Vec<usize>>,
    inputs: Vec<DemosInput>,
    paths: Vec<PathBuf>,
}

/// The demonstrations given, as one set: arrays (all of them), demonstrations of one set (a subset is the
/// CLI's `--demos`), or every demonstration of several demos files in order (the CLI's several files).
fn resolve(demos: &[&Demonstration], max_goal_spread: f64) -> PyResult<Resolved> {
    let Some(first) = demos.first() else {
        return Err(PyValueError::new_err("no demonstrations given"));
    };
    if let Origin::Arrays(_) = first.origin {
        return resolve_arrays(demos, &first.frame_id);
    }
    let sets = by_set(demos)?;
    if let [(only, indices)] = sets.as_slice() {
        let select = (!is_whole(only, indices)).then(|| indices.clone());
        return resolve_set(only, select, max_goal_spread);
    }
    let files = sets
        .iter()
        .map(|(set, indices)| match (&set.path, is_whole(set, indices)) {
            (Some(path), true) => Ok((path.clone(), set.set.clone())),
            _ => Err(PyValueError::new_err(
                "demonstrations of several sets are fitted together only as every demonstration of \
                 each demos file, in order (as cdsp-learn a.mcap b.mcap); pass whole read_demos(...) lists",
            )),
        })
        .collect::<PyResult<Vec<_>>>()?;
    let paths = files.iter().map(|(p, _)| p.clone()).collect();
    let (set, inputs) =
        combine(files, max_goal_spread).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(Resolved {
        set,
        select: None,
        inputs,
        paths,
    })
}

/// The sets the demonstrations come from, in order of first appearance, with the indices given of each.
fn by_set(demos: &[&Demonstration]) -> PyResult<Vec<(Arc<Origins>, Vec<usize>)>> {
    let mut sets: Vec<(Arc<Origins>, Vec<usize>)> = Vec::new();
    for d in demos {
        let Origin::Set { set, index } = &d.origin else {
            return Err(mixed());
        };
        match sets.iter_mut().find(|(s, _)| Arc::ptr_eq(s, set)) {
            Some((_, indices)) => indices.push(*index),
            None => sets.push((Arc::clone(set), vec![*index])),
        }
    }
    Ok(sets)
}

/// Whether `indices` are every demonstration of `set`, in order.
fn is_whole(set: &Origins, indices: &[usize]) -> bool {
    indices.iter().copied().eq(0..set.set.demos.len())
}

/// One set, all of it or the demonstrations `select`; a file read is named in the provenance as `cdsp-learn`
/// names it.
fn resolve_set(
    only: &Origins,
    select: Option<Vec<usize>>,
    max_goal_spread: f64,
) -> PyResult<Resolved> {
    let Some(path) = &only.path else {
        return Ok(Resolved {
            set: only.set.clone(),
            select,
            inputs: Vec::new(),
            paths: Vec::new(),
        });
    };
    let (set, inputs) = combine(vec![(path.clone(), only.set.clone())], max_goal_spread)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(Resolved {
        set,
        select,
        inputs,
        paths: vec![path.clone()],
    })
}

fn mixed() -> PyErr {
    PyValueError::new_err(
        "demonstrations made with Demonstration.from_arrays cannot be mixed with demonstrations read or \
         ingested; make them all from arrays, or write the arrays with write_demos and read them back",
    )
}

fn resolve_arrays(demos: &[&Demonstration], frame_id: &str) -> PyResult<Resolved> {
    let given = demos
        .iter()
        .map(|d| match &d.origin {
            Origin::Arrays(a) if d.frame_id == frame_id => Ok(ArrayDemo::clone(a)),
            Origin::Arrays(_) => Err(PyValueError::new_err(format!(
                "demonstration {} is in frame {:?} but the first in {frame_id:?}; positions in different \
                 frames cannot be learned together",
                d.index, d.frame_id
            ))),
            Origin::Set { .. } => Err(mixed()),
        })
        .collect::<PyResult<Vec<_>>>()?;
    let set = arrays::demo_set(&given, demos[0].dim, frame_id)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(Resolved {
        set,
        select: None,
        inputs: Vec::new(),
        paths: Vec::new(),
    })
}

/// The demonstrations of `demos` as Rust references (every item must be a `cdsp.Demonstration`).
fn demonstrations<'a>(demos: &'a [Bound<'_, Demonstration>]) -> Vec<&'a Demonstration> {
    demos.iter().map(|d| d.get()).collect()
}

/// `cdsp.write_demos`: a demos file of arrays' demonstrations, or of whole sets (several files merged as
/// cdsp-learn merges them).
#[pyfunction]
pub fn write_demos(
    py: Python<'_>,
    path: PathBuf,
    demos: Vec<Bound<'_, Demonstration>>,
) -> PyResult<()> {
    let resolved = resolve(
        &demonstrations(&demos),
        learn::training::DataOptions::default().max_goal_spread,
    )?;
    if resolved.select.is_some() {
        return Err(PyValueError::new_err(
            "write_demos writes whole sets: the record of a demos file describes every demonstration of \
             the recording; fit a subset with cdsp.fit(demos[...]) instead",
        ));
    }
    let inputs: Vec<&Path> = resolved.paths.iter().map(PathBuf::as_path).collect();
    py.detach(|| write_set(&path, &resolved.set, &inputs))
        .map_err(|e| match e.downcast_ref::<contract::OutputError>() {
            Some(out) => errors::output_error(out),
            None => errors::file_error(&*e),
        })
}

fn write_set(
    path: &Path,
    set: &DemoSet,
    inputs: &[&Path],
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let out = contract::AtomicOutput::create(path, inputs)?;
    let mut writer = contract::Ros2McapWriter::new(out)?;
    formats::write_demos(&mut writer, &set.demos, &set.record)?;
    writer.finish()?.commit()?;
    Ok(())
}

/// The settings given as keywords, with the names and defaults of `cdsp-learn`'s options, and which were
/// given (for [`FitOptions::misplaced`]).
fn options(
    model: &str,
    goal: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<(FitOptions, Vec<String>)> {
    let mut o = FitOptions {
        model: match ModelChoice::ALL.iter().find(|c| c.name() == model) {
            Some(c) => *c,
            None => {
                return Err(PyValueError::new_err(format!(
                    "model must be one of \"auto\", \"flow\", \"paper\" or \"warp\", got {model:?}"
                )))
            }
        },
        ..FitOptions::default()
    };
    let mut given = Vec::new();
    if let Some(goal) = goal {
        o.goal = Some(column(goal, "goal")?);
    }
    if let Some(seed) = seed {
        o.seed = seed;
        given.push("seed".to_string());
    }
    for (key, value) in settings.into_iter().flat_map(|d| d.iter()) {
        let key: String = key.extract()?;
        set_option(&mut o, &key, &value)?;
        given.push(key);
    }
    Ok((o, given))
}

/// Sets option `key` of `o` to `value`.
fn set_option(o: &mut FitOptions, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    let count = || -> PyResult<usize> { value.extract() };
    let number = || -> PyResult<f64> { value.extract() };
    match key {
        "max_goal_spread" => o.max_goal_spread = number()?,
        "max_train_samples" => o.max_train_samples = count()?,
        "flow_layers" => o.flow_layers = count()?,
        "flow_segments" => o.flow_segments = count()?,
        "flow_levels" => o.flow_levels = count()?,
        "flow_shear" => o.flow_shear = number()?,
        "hidden" => o.hidden = count()?,
        "alpha" => o.alpha = number()?,
        "beta" => o.beta = number()?,
        "rate" => o.rate = number()?,
        "iterations" => o.iterations = count()?,
        "lm_iterations" => o.lm_iterations = count()?,
        "restarts" => o.restarts = count()?,
        "metric_rounds" => o.metric_rounds = count()?,
        "unconstrained" => o.unconstrained = value.extract()?,
        "warp_layers" => o.warp_layers = count()?,
        "warp_hidden" => o.warp_hidden = count()?,
        "metric" => {
            o.metric = match value.extract::<String>()?.as_str() {
                "identity" => MetricChoice::Identity,
                "learn" => MetricChoice::Learn,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "metric must be \"identity\" or \"learn\", got {other:?}"
                    )))
                }
            }
        }
        "select" => {
            return Err(PyTypeError::new_err(
                "fit() takes the demonstrations to fit as its list (cdsp-learn's --demos): pass \
                 [demos[i] for i in ...] instead of select=",
            ))
        }
        _ => {
            return Err(PyTypeError::new_err(format!(
                "fit() got an unexpected keyword argument {key:?}; the settings are cdsp-learn's options: {}",
                FitOptions::NAMES
                    .iter()
                    .filter(|n| !matches!(**n, "select" | "model" | "goal"))
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", ")
            )))
        }
    }
    Ok(())
}

/// `flow_layers applies only to model="flow", not to model="auto"`.
fn misplaced_message(m: Misplaced) -> String {
    let quoted = |values: &[&str]| {
        values
            .iter()
            .map(|v| format!("\"{v}\""))
            .collect::<Vec<_>>()
            .join(" or ")
    };
    format!(
        "{} applies only to {}={}, not to {}={}",
        m.option,
        m.applies_to.key,
        quoted(m.applies_to.values),
        m.chosen.key,
        quoted(m.chosen.values)
    )
}

/// `cdsp.fit`: a certified model of the demonstrations, in memory (`Model.save` writes it).
#[pyfunction]
#[pyo3(signature = (demos, *, model = "auto", goal = None, seed = None, progress = None, **settings))]
pub fn fit(
    py: Python<'_>,
    demos: Vec<Bound<'_, Demonstration>>,
    model: &str,
    goal: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    progress: Option<&Bound<'_, PyAny>>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Model> {
    let (options, given) = options(model, goal, seed, settings)?;
    if let Some(m) = options.misplaced(&|id| given.iter().any(|g| g == id)) {
        return Err(PyValueError::new_err(misplaced_message(m)));
    }
    let fit_settings = options.settings();
    learn::fit::check_settings(&fit_settings).map_err(|e| fit_error(&e))?;
    let mut resolved = resolve(&demonstrations(&demos), options.max_goal_spread)?;
    let mut data = options.data();
    data.demos = resolved.select.take();
    let display = Display::of(progress)?;
    let learned = run(py, &resolved.set, &data, &fit_settings, display)?;
    let mut file = learned.file(&resolved.set.record);
    file.model.provenance.inputs = resolved.inputs;
    let loaded = LoadedModel::verified(file, Path::new("(fitted in memory)"), false)
        .map_err(|e| errors::uncertified(&e))?;
    Ok(Model::fitted(loaded, resolved.paths))
}

/// Fits on a thread of its own; this thread shows the progress records as they come and looks for Ctrl-C
/// (`KeyboardInterrupt` cancels the fit, which stops within an iteration, and is raised).
fn run<'py>(
    py: Python<'py>,
    set: &DemoSet,
    data: &learn::training::DataOptions,
    settings: &learn::FitSettings,
    mut display: Display<'py>,
) -> PyResult<Learned> {
    let cancel = Cancel::new();
    std::thread::scope(|scope| {
        let (tx, mut rx) = mpsc::channel::<ProgressRecord>();
        let worker = std::thread::Builder::new()
            .name("cdsp-fit".into())
            .spawn_scoped(scope, || {
                let tx = tx;
                learn::learn_model(set, data, settings, &cancel, &mut |r| {
                    // The receiver only goes away once the fit is cancelled.
                    let _ = tx.send(r.clone());
                })
            })
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start the fit's thread: {e}")))?;
        let watched = loop {
            let (next, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
            rx = back;
            let shown = match next {
                Ok(record) => display.show(py, &record),
                Err(mpsc::RecvTimeoutError::Timeout) => Ok(()),
                Err(mpsc::RecvTimeoutError::Disconnected) => break Ok(()),
            };
            if let Err(e) = shown.and_then(|()| py.check_signals()) {
                cancel.cancel();
                break Err(e);
            }
        };
        let outcome = py.detach(|| worker.join());
        let result = watched.and_then(|()| match outcome {
            Ok(result) => result.map_err(|e| learn_error(&e)),
            Err(_) => Err(PyRuntimeError::new_err("the fit's thread panicked")),
        });
        display.finish(py, result.is_ok())?;
        result
    })
}

fn fit_error(e: &FitError) -> PyErr {
    match e {
        FitError::Settings(_) | FitError::Size(_) => PyValueError::new_err(e.to_string()),
        FitError::NoSolver => PyNotImplementedError::new_err(e.to_string()),
        _ => errors::CdspError::new_err(e.to_string()),
    }
}

fn learn_error(e: &LearnError) -> PyErr {
    match e {
        LearnError::Data(_) => PyValueError::new_err(e.to_string()),
        LearnError::Fit(f) => fit_error(f),
    }
}

/// Where progress records go: nowhere, to a callable (a dict per record), or to a line on stderr that
/// rewrites itself (`\r`, which terminals and Jupyter both honour).
enum Display<'py> {
    Quiet,
    Callback(&'py Bound<'py, PyAny>),
    Line {
        started: Instant,
        shown: Option<Instant>,
        records: usize,
    },
}

/// The line is rewritten at most this often.
const LINE_EVERY: Duration = Duration::from_millis(100);

impl<'py> Display<'py> {
    fn of(progress: Option<&'py Bound<'py, PyAny>>) -> PyResult<Self> {
        let Some(p) = progress.filter(|p| !p.is_none()) else {
            return Ok(Display::Quiet);
        };
        if p.is_callable() {
            return Ok(Display::Callback(p));
        }
        Ok(match p.is_truthy()? {
            true => Display::Line {
                started: Instant::now(),
                shown: None,
                records: 0,
            },
            false => Display::Quiet,
        })
    }

    fn show(&mut self, py: Python<'py>, r: &ProgressRecord) -> PyResult<()> {
        match self {
            Display::Quiet => Ok(()),
            Display::Callback(f) => {
                let record = PyDict::new(py);
                record.set_item("phase", r.phase.to_string())?;
                record.set_item("iteration", r.iteration)?;
                record.set_item("objective", r.objective)?;
                record.set_item("data_error", r.data_error)?;
                record.set_item("constraint_margin", r.constraint_margin)?;
                f.call1((record,)).map(|_| ())
            }
            Display::Line {
                started,
                shown,
                records,
            } => {
                *records += 1;
                if shown.is_some_and(|s| s.elapsed() < LINE_EVERY) {
                    return Ok(());
                }
                *shown = Some(Instant::now());
                let line = format!(
                    "\rcdsp.fit {:5.1} s  {} iteration {}  objective {:.5}",
                    started.elapsed().as_secs_f64(),
                    r.phase,
                    r.iteration,
                    r.objective
                );
                stderr(py, &format!("{line:<72}"))
            }
        }
    }

    /// The line's last state: the fit `done`, or stopped (interrupted, or refused).
    fn finish(&self, py: Python<'py>, done: bool) -> PyResult<()> {
        match self {
            Display::Line {
                started, records, ..
            } => stderr(
                py,
                &format!(
                    "\r{:<72}\n",
                    format!(
                        "cdsp.fit {} after {:.1} s ({records} progress records)",
                        if done { "done" } else { "stopped" },
                        started.elapsed().as_secs_f64()
                    )
                ),
            ),
            _ => Ok(()),
        }
    }
}

fn stderr(py: Python<'_>, text: &str) -> PyResult<()> {
    let err = py.import("sys")?.getattr("stderr")?;
    err.call_method1("write", (text,))?;
    err.call_method0("flush").map(|_| ())
}
