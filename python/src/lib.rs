//! The native module of the Python package `gyrocompass` (`gyrocompass._gyrocompass`).
//!
//! Each function calls the library crates the command line calls and returns the document the
//! command line serialises — the same serde structs, serialised by the same `serde_json`, read
//! back by Python's `json` — or NumPy arrays made from the same library rows. Nothing numerical
//! is computed here: this crate converts arguments, arrays and errors, releases the GIL around
//! the work and watches for Ctrl-C.
//!
//! Errors: bad data is `ValueError` with the command line's one-line message (its exit code
//! 1), a bad argument `TypeError` (exit code 2), a missing file `FileNotFoundError`.

mod allan;
mod args;
mod arrays;
mod errors;
mod imu;
mod interrupt;
mod predict;
mod process;
mod simulate;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _gyrocompass(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(allan::allan, m)?)?;
    m.add_function(wrap_pyfunction!(allan::allan_fit, m)?)?;
    m.add_function(wrap_pyfunction!(process::process, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(predict::predict, m)?)?;
    m.add_function(wrap_pyfunction!(imu::imu, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
