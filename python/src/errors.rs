//! cdsp's errors as Python exceptions, with the messages the command-line tools print.

use pyo3::exceptions::{
    PyException, PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError,
    PyValueError,
};
use pyo3::prelude::*;
use std::error::Error;

pyo3::create_exception!(
    cdsp,
    CdspError,
    PyException,
    "Base class of the errors of cdsp files and models."
);
pyo3::create_exception!(
    cdsp,
    FileFormatError,
    CdspError,
    "A file is not what was asked for: not MCAP, damaged, of another kind (a demos file given as a model), or with a malformed record."
);
pyo3::create_exception!(
    cdsp,
    UncertifiedModelError,
    CdspError,
    "The model's contraction certificate is missing or does not verify (open it with allow_uncertified=True to use it anyway)."
);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CdspError", py.get_type::<CdspError>())?;
    m.add("FileFormatError", py.get_type::<FileFormatError>())?;
    m.add(
        "UncertifiedModelError",
        py.get_type::<UncertifiedModelError>(),
    )?;
    Ok(())
}

/// A file error: `FileNotFoundError`/`PermissionError`/`OSError` when the file itself cannot be read,
/// else [`FileFormatError`]; the message is the error's own text, as the tools print it after `error: `.
pub fn file_error(e: &(dyn Error + 'static)) -> PyErr {
    let message = e.to_string();
    let mut cause: Option<&(dyn Error + 'static)> = Some(e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return match io.kind() {
                std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
                std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
                _ => PyOSError::new_err(message),
            };
        }
        cause = c.source();
    }
    FileFormatError::new_err(message)
}

/// An output that cannot be written (`Model.save`, `write_demos`): `ValueError` for one that would replace an
/// input, `FileNotFoundError` for a missing directory, `IsADirectoryError` for a directory, else as
/// [`file_error`]; the message is the tools'.
pub fn output_error(out: &contract::OutputError) -> PyErr {
    let message = out.to_string();
    match out {
        contract::OutputError::SameAsInput { .. } => PyValueError::new_err(message),
        contract::OutputError::NoDirectory { .. } => PyFileNotFoundError::new_err(message),
        contract::OutputError::IsDirectory { .. } => PyIsADirectoryError::new_err(message),
        other => file_error(other),
    }
}

/// The refusal of an uncertified model (`model::LoadError::Uncertified`) with the Python package's hint:
/// the keyword that allows it, where `cdsp-replay` names its option.
pub fn uncertified(e: &model::LoadError) -> PyErr {
    UncertifiedModelError::new_err(format!(
        "{e}; pass allow_uncertified=True to use it anyway (certify() then says why it is refused)"
    ))
}
