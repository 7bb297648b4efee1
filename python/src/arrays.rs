//! Python sequences and NumPy arrays as `&[f64]`: a contiguous `float64` array is read in
//! place (zero-copy); any other real dtype (float32, float16, integers), a strided array, a
//! list or a pandas Series is converted once by NumPy into a new `float64` array.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::{Error, Result};

/// A one-dimensional `float64` view of a Python value, held for the length of a call.
pub struct Floats<'py> {
    array: PyReadonlyArray1<'py, f64>,
}

impl Floats<'_> {
    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        // A `Floats` is only made from a contiguous array (see `floats`).
        self.array.as_slice().unwrap_or(&[])
    }
}

/// Whether a NumPy dtype kind is a real number (`f` float, `i`/`u` integer).
fn real_kind(kind: char) -> bool {
    matches!(kind, 'f' | 'i' | 'u')
}

/// `value` as one-dimensional float64 values; `what` names the argument in messages.
pub fn floats<'py>(value: &Bound<'py, PyAny>, what: &str) -> Result<Floats<'py>> {
    let py = value.py();
    let numpy = py.import("numpy")?;
    let as_array = numpy
        .call_method1("asarray", (value,))
        .map_err(|e| Error::usage(format!("{what}: not an array of numbers ({e})")))?;
    let kind: char = as_array
        .getattr("dtype")?
        .getattr("kind")?
        .extract()
        .map_err(|_| Error::usage(format!("{what}: not an array of numbers")))?;
    if !real_kind(kind) {
        let dtype = as_array.getattr("dtype")?.str()?.to_string();
        return Err(Error::usage(format!(
            "{what}: expected real numbers (a float or integer dtype), got dtype {dtype}"
        )));
    }
    let ndim: usize = as_array.getattr("ndim")?.extract()?;
    if ndim != 1 {
        return Err(Error::usage(format!(
            "{what}: expected a one-dimensional array, got {ndim} dimensions"
        )));
    }
    // float64 and contiguous: the array itself; otherwise one contiguous float64 copy.
    let array = match as_array.cast::<PyArray1<f64>>() {
        Ok(a) if a.is_contiguous() => a.clone(),
        _ => numpy
            .call_method1("ascontiguousarray", (as_array, "float64"))?
            .cast_into::<PyArray1<f64>>()
            .map_err(|e| Error::usage(format!("{what}: {e}")))?,
    };
    let array = array
        .try_readonly()
        .map_err(|e| Error::usage(format!("{what}: {e}")))?;
    Ok(Floats { array })
}

/// `(n, 3)` real values as rows; `what` names the argument.
pub fn triples(value: &Bound<'_, PyAny>, what: &str) -> Result<Vec<[f64; 3]>> {
    let py = value.py();
    let numpy = py.import("numpy")?;
    let as_array = numpy
        .call_method1("asarray", (value,))
        .map_err(|e| Error::usage(format!("{what}: not an array of numbers ({e})")))?;
    let kind: char = as_array.getattr("dtype")?.getattr("kind")?.extract()?;
    let shape: Vec<usize> = as_array.getattr("shape")?.extract()?;
    if !real_kind(kind) || shape.len() != 2 || shape[1] != 3 {
        return Err(Error::usage(format!(
            "{what}: expected real numbers of shape (n, 3), got shape {shape:?}"
        )));
    }
    let flat = numpy.call_method1("ascontiguousarray", (as_array, "float64"))?;
    let flat = flat.call_method1("reshape", (-1,))?;
    let flat = floats(&flat, what)?;
    Ok(flat
        .as_slice()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect())
}

/// Optional labels: a sequence of `str` or `None` (an empty string is `None` too).
pub fn labels(value: &Bound<'_, PyAny>, what: &str) -> Result<Vec<Option<String>>> {
    let mut out = Vec::new();
    for item in value
        .try_iter()
        .map_err(|_| Error::usage(format!("{what}: expected a sequence of str or None")))?
    {
        let item = item?;
        if item.is_none() {
            out.push(None);
            continue;
        }
        // pandas gives NaN for a missing label.
        if let Ok(v) = item.extract::<f64>() {
            if v.is_nan() {
                out.push(None);
                continue;
            }
        }
        let s: String = item
            .extract()
            .map_err(|_| Error::usage(format!("{what}: expected str or None, got {item}")))?;
        out.push((!s.is_empty()).then_some(s));
    }
    Ok(out)
}

/// Run identifiers (any values, compared by their `str`): indices and names in order of
/// appearance.
pub fn runs(value: &Bound<'_, PyAny>, what: &str) -> Result<(Vec<usize>, Vec<String>)> {
    let mut names: Vec<String> = Vec::new();
    let mut index = Vec::new();
    for item in value
        .try_iter()
        .map_err(|_| Error::usage(format!("{what}: expected a sequence")))?
    {
        let name = item?.str()?.to_string();
        let k = match names.iter().rposition(|n| *n == name) {
            Some(k) => k,
            None => {
                names.push(name);
                names.len() - 1
            }
        };
        index.push(k);
    }
    Ok((index, names))
}

/// A NumPy array owning `values`.
pub fn array<'py>(py: Python<'py>, values: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, values)
}
