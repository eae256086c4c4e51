//! numpy arrays in and out, and JSON values as Python objects.
//!
//! States come in as one state `(n,)` or a batch `(N, n)` of float64 (other dtypes and array-likes are
//! converted by numpy first); they are read in place, and only the result is allocated.

use model::field::MAX_DIM;
use numpy::ndarray::{ArrayD, ArrayViewD, IxDyn};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayLikeDyn,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// States of dimension `n`: one (`(n,)`) or a batch (`(N, n)`), every coordinate finite.
pub enum States<'a> {
    One([f64; MAX_DIM]),
    /// Row-major `N × n` (a C-contiguous input is borrowed, any other layout is gathered once).
    Batch {
        rows: usize,
        data: Data<'a>,
    },
}

pub enum Data<'a> {
    Borrowed(&'a [f64]),
    Gathered(Vec<f64>),
}

impl Data<'_> {
    pub fn as_slice(&self) -> &[f64] {
        match self {
            Data::Borrowed(s) => s,
            Data::Gathered(v) => v,
        }
    }
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn not_finite(what: &str, index: &[usize], value: f64) -> PyErr {
    let at: Vec<String> = index.iter().map(|i| i.to_string()).collect();
    PyValueError::new_err(format!(
        "{what}[{}] is {value}: states must be finite",
        at.join(", ")
    ))
}

impl<'a> States<'a> {
    /// Checks the shape against the model's dimension `n` and that every coordinate is finite.
    pub fn of<'v: 'a>(view: &'a ArrayViewD<'v, f64>, n: usize, what: &str) -> PyResult<Self> {
        let shape = view.shape();
        let wrong = || {
            PyValueError::new_err(format!(
                "{what} must have shape ({n},) or (N, {n}) for this {n}-D model, got {}",
                shape_text(shape)
            ))
        };
        match *shape {
            [len] if len == n => {
                let mut x = [0.0; MAX_DIM];
                for (c, v) in view.iter().enumerate() {
                    if !v.is_finite() {
                        return Err(not_finite(what, &[c], *v));
                    }
                    x[c] = *v;
                }
                Ok(States::One(x))
            }
            [rows, cols] if cols == n => {
                let data = match view.as_slice() {
                    Some(s) => Data::Borrowed(s),
                    None => Data::Gathered(view.iter().copied().collect()),
                };
                if let Some(k) = data.as_slice().iter().position(|v| !v.is_finite()) {
                    return Err(not_finite(what, &[k / n, k % n], data.as_slice()[k]));
                }
                Ok(States::Batch { rows, data })
            }
            _ => Err(wrong()),
        }
    }
}

/// `x` as float64 states: any real array-like numpy converts (lists, ints, float32, other layouts), but not a
/// complex one, whose imaginary part numpy's cast would drop with only a warning.
pub fn real<'py>(
    x: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    // An ndarray's dtype is read directly (a one-state call stays well under a microsecond); anything else is
    // made an array by numpy first, once.
    let array = match x.cast::<PyUntypedArray>() {
        Ok(a) => a.clone().into_any(),
        Err(_) => x.py().import("numpy")?.call_method1("asarray", (x,))?,
    };
    let kind = array.cast::<PyUntypedArray>().map(|a| a.dtype().kind());
    if kind.is_ok_and(|k| k == b'c') {
        return Err(PyValueError::new_err(format!(
            "{what} is complex: states are real (pass {what}.real if the imaginary part is meant to be dropped)"
        )));
    }
    array.extract()
}

/// The first value of `out` (`width` per state) that is not finite, as an error naming its state: f(x) of a
/// finite state overflows when the state lies too far from the goal for double precision.
pub fn finite_results(out: &[f64], width: usize, what: &str, batch: bool) -> PyResult<()> {
    match out.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => {
            let at = if batch {
                format!("x[{}]", k / width)
            } else {
                "x".to_string()
            };
            Err(PyValueError::new_err(format!(
                "{what} at {at} is {}: the state lies too far from the goal for the model's arithmetic \
                 (its numbers overflow)",
                out[k]
            )))
        }
    }
}

/// One state of dimension `n` (shape `(n,)`, finite).
pub fn one_state(view: &ArrayViewD<'_, f64>, n: usize, what: &str) -> PyResult<[f64; MAX_DIM]> {
    match States::of(view, n, what)? {
        States::One(x) => Ok(x),
        States::Batch { .. } => Err(PyValueError::new_err(format!(
            "{what} must have shape ({n},), got {}",
            shape_text(view.shape())
        ))),
    }
}

/// `values` as an array of `shape` (the vector is handed to numpy, not copied).
fn shaped<'py>(py: Python<'py>, shape: &[usize], values: Vec<f64>) -> Bound<'py, PyArrayDyn<f64>> {
    ArrayD::from_shape_vec(IxDyn(shape), values)
        .expect("the shape holds the values")
        .into_pyarray(py)
}

/// A result of `width` values per state as an `(N, width)` array.
pub fn batch_array(py: Python<'_>, values: Vec<f64>, width: usize) -> Bound<'_, PyArrayDyn<f64>> {
    shaped(py, &[values.len() / width, width], values)
}

/// A `(N, n, n)` array of row-major `n × n` blocks.
pub fn blocks_array(py: Python<'_>, values: Vec<f64>, n: usize) -> Bound<'_, PyArrayDyn<f64>> {
    shaped(py, &[values.len() / (n * n), n, n], values)
}

/// A read-only array (attributes of the frozen result objects).
pub fn frozen<'py, A>(array: Bound<'py, A>) -> PyResult<Bound<'py, A>> {
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.as_any().call_method("setflags", (), Some(&kwargs))?;
    Ok(array)
}

/// The first `n` coordinates of fixed-size points as a read-only `(len, n)` array.
pub fn points_array<'py>(
    py: Python<'py>,
    points: impl ExactSizeIterator<Item = [f64; MAX_DIM]>,
    n: usize,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let mut values = Vec::with_capacity(points.len() * n);
    for p in points {
        values.extend_from_slice(&p[..n]);
    }
    frozen(batch_array(py, values, n))
}

/// A read-only one-dimensional array.
pub fn vector_array<'py, T: numpy::Element>(
    py: Python<'py>,
    values: Vec<T>,
) -> PyResult<Bound<'py, PyArray1<T>>> {
    frozen(PyArray1::from_vec(py, values))
}

/// A JSON value as the Python object `json.loads` makes of it (floats round-trip exactly).
pub fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| PyValueError::new_err(format!("cannot encode JSON: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}
