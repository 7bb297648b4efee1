//! The two kinds of error of the command line, as Python exceptions: bad data (exit code 1) is
//! `ValueError`, bad usage (exit code 2) is `TypeError`; a missing input file is
//! `FileNotFoundError` with the command line's message.

use pyo3::exceptions::{PyFileNotFoundError, PyTypeError, PyValueError};
use pyo3::prelude::*;

/// An error of a call, classified as the command line classifies it.
#[derive(Debug)]
pub enum Error {
    /// Bad data: `ValueError`.
    Data(String),
    /// Bad usage: `TypeError`.
    Usage(String),
    /// An input file that does not exist: `FileNotFoundError`.
    NotFound(String),
    /// A Python exception raised on the way (e.g. `KeyboardInterrupt`).
    Python(PyErr),
}

impl Error {
    /// Bad data: the error and its causes on one line, as the command line prints them.
    pub fn data(error: impl std::error::Error) -> Self {
        Error::Data(one_line(&error))
    }

    /// Bad usage.
    pub fn usage(message: impl std::fmt::Display) -> Self {
        Error::Usage(message.to_string())
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> Self {
        match e {
            Error::Data(m) => PyValueError::new_err(m),
            Error::Usage(m) => PyTypeError::new_err(m),
            Error::NotFound(m) => PyFileNotFoundError::new_err(m),
            Error::Python(e) => e,
        }
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Python(e)
    }
}

/// The causes of an error joined by ": " on one line, leaving out a cause whose text the line
/// already holds: the rule of the command line's `exit::one_line`.
pub fn one_line(err: &dyn std::error::Error) -> String {
    let mut line = String::new();
    let mut cause: Option<&dyn std::error::Error> = Some(err);
    while let Some(c) = cause {
        let text = c.to_string().replace(['\n', '\r'], " ");
        if !(text.is_empty() || line.ends_with(&text)) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
        cause = c.source();
    }
    line
}

/// The result of a call.
pub type Result<T> = std::result::Result<T, Error>;

/// A serde document as a Python object: serialised by `serde_json`, as the command line writes
/// it, and read by Python's `json`, so that the values are those of the command line's JSON
/// (a non-finite number is `None` in both).
pub fn to_python<'py, T: serde::Serialize + ?Sized>(
    py: Python<'py>,
    document: &T,
) -> Result<Bound<'py, PyAny>> {
    let text = serde_json::to_string(document).map_err(Error::data)?;
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}
