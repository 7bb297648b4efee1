//! Checks and conversions of keyword arguments shared by the functions, with the command
//! line's rules (a bad value is bad usage: `TypeError`).

use std::path::Path;

use gyrocompass_pipeline::Cyclogram;
use pyo3::prelude::*;

use crate::errors::{Error, Result};

/// An input file must exist and be a file (the command line's `files::check_input`).
pub fn check_input(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(Error::NotFound(format!("{}: no such file", path.display())))
        }
        Ok(m) if m.is_dir() => Err(Error::usage(format!(
            "{}: is a directory, not a file",
            path.display()
        ))),
        _ => Ok(()),
    }
}

/// A path argument: `str` or `os.PathLike`.
pub fn path_of(value: &Bound<'_, PyAny>, what: &str) -> Result<std::path::PathBuf> {
    value
        .extract::<std::path::PathBuf>()
        .map_err(|_| Error::usage(format!("{what}: expected a path (str or os.PathLike)")))
}

/// One of `names`, or a usage error listing them.
pub fn choice<T: Copy>(value: &str, what: &str, names: &[(&str, T)]) -> Result<T> {
    names
        .iter()
        .find(|(n, _)| *n == value)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let list: Vec<&str> = names.iter().map(|(n, _)| *n).collect();
            Error::usage(format!(
                "{what}={value:?}: expected one of {}",
                list.join(", ")
            ))
        })
}

/// A positive finite number, or a usage error naming the argument.
pub fn positive(value: f64, what: &str) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::usage(format!(
            "{what} must be a positive number, got {value}"
        )))
    }
}

/// A finite number ≥ 0, or a usage error naming the argument.
pub fn non_negative(value: f64, what: &str) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::usage(format!("{what} must be >= 0, got {value}")))
    }
}

/// The cyclogram of a path argument, or the paper's, indexing or carousel.
pub fn any_cyclogram(value: Option<&Bound<'_, PyAny>>) -> Result<Cyclogram> {
    match value {
        Some(p) => {
            let path = path_of(p, "cyclogram")?;
            check_input(&path)?;
            Cyclogram::from_path(&path).map_err(Error::data)
        }
        None => Ok(Cyclogram::paper()),
    }
}

/// A field delimiter: one ASCII character, or `tab`.
pub fn delimiter(text: &str) -> Result<u8> {
    match text {
        "tab" | "\\t" | "\t" => Ok(b'\t'),
        s if s.len() == 1 && s.is_ascii() => Ok(s.as_bytes()[0]),
        s => Err(Error::usage(format!(
            "delimiter={s:?}: give one ASCII character or \"tab\""
        ))),
    }
}
