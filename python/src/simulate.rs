//! `simulate`: the rows of `gyrocompass simulate` as arrays, and its truth, without files.

use std::sync::atomic::{AtomicBool, Ordering};

use gyrocompass_sim::engine::{self, Row, Sink};
use gyrocompass_sim::writer::LogPrecision;
use gyrocompass_sim::{preset, Model, SimError};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::args::{check_input, path_of};
use crate::arrays::array;
use crate::errors::{Error, Result};
use crate::interrupt::{STOPPED, STOP_CHECK_SAMPLES};

/// The rows, column by column.
#[derive(Default)]
struct Rows {
    time_s: Vec<f64>,
    rate_dph: Vec<f64>,
    /// Index of the label in the cyclogram's labels, `u32::MAX` while the table moves.
    position: Vec<u32>,
    table_azimuth_deg: Vec<f64>,
    table_elevation_deg: Vec<f64>,
    temperature_c: Vec<f64>,
    power_on: Vec<i64>,
}

/// The sink that fills [`Rows`].
struct Columns<'a> {
    rows: Rows,
    precision: LogPrecision,
    labels: &'a [String],
    stop: &'a AtomicBool,
}

/// Marks a row outside every dwell in [`Columns::position`].
const NO_LABEL: u32 = u32::MAX;

impl Sink for Columns<'_> {
    fn begin_power_on(&mut self, _power_on: u32) -> std::result::Result<(), SimError> {
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> std::result::Result<(), SimError> {
        let rows = &mut self.rows;
        if rows.time_s.len() as u64 % STOP_CHECK_SAMPLES == 0 && self.stop.load(Ordering::Relaxed) {
            return Err(SimError::write(std::io::Error::other(STOPPED)));
        }
        // The values the CLI's log states, so that the arrays are its logs' numbers.
        let logged = self.precision.logged(row);
        rows.time_s.push(logged.time_s);
        rows.rate_dph.push(logged.rate_dph);
        let label = row
            .label
            .and_then(|l| self.labels.iter().position(|k| k == l))
            .map_or(NO_LABEL, |k| k as u32);
        rows.position.push(label);
        rows.table_azimuth_deg.push(logged.table_azimuth_deg);
        rows.table_elevation_deg.push(logged.table_elevation_deg);
        rows.temperature_c.push(logged.temperature_c);
        rows.power_on.push(i64::from(row.power_on));
        Ok(())
    }

    fn end_power_on(&mut self) -> std::result::Result<(), SimError> {
        Ok(())
    }
}

/// The command line's classification: an unknown preset or a too-large request is bad usage.
fn sim_error(e: SimError) -> Error {
    match e {
        SimError::UnknownPreset { .. } | SimError::TooLarge { .. } => Error::usage(e),
        other => Error::data(other),
    }
}

/// The model of the arguments: preset, then the model file, then the keyword arguments (the
/// command line's `simulate::effective_model`).
#[allow(clippy::too_many_arguments)]
fn model(
    preset_name: &str,
    model_file: Option<&Bound<'_, PyAny>>,
    latitude_deg: Option<f64>,
    azimuth_deg: Option<f64>,
    cycles: Option<u32>,
    power_ons: Option<u32>,
    rate_hz: Option<f64>,
) -> Result<Model> {
    let mut model = preset::by_name(preset_name).map_err(sim_error)?;
    if let Some(file) = model_file {
        let path = path_of(file, "model")?;
        check_input(&path)?;
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Error::Data(format!(
                "{}: cannot read the model file: {e}",
                path.display()
            ))
        })?;
        model = model
            .with_overrides(&text, &path.display().to_string())
            .map_err(sim_error)?;
    }
    if let Some(v) = latitude_deg {
        if !(v.is_finite() && v.abs() < 90.0) {
            return Err(Error::usage(format!(
                "latitude_deg={v}: must be within (-90, 90) degrees"
            )));
        }
        model.site.latitude_deg = v;
    }
    if let Some(v) = azimuth_deg {
        if !v.is_finite() {
            return Err(Error::usage(
                "azimuth_deg: must be a finite number of degrees",
            ));
        }
        model.site.azimuth_deg = v;
    }
    if let Some(v) = rate_hz {
        if !(v.is_finite() && v > 0.0 && v <= gyrocompass_sim::model::MAX_RATE_HZ) {
            return Err(Error::usage(format!(
                "rate_hz={v}: must be within (0, 1000] Hz"
            )));
        }
        model.output.rate_hz = v;
        model.output.internal_rate_hz = model.output.internal_rate_hz.max(v);
    }
    if let Some(n) = cycles {
        if n == 0 {
            return Err(Error::usage("cycles: must be at least 1"));
        }
        model.campaign.cycles_per_power_on = n;
    }
    if let Some(n) = power_ons {
        if n == 0 {
            return Err(Error::usage("power_ons: must be at least 1"));
        }
        model.campaign.power_ons = n;
    }
    model.validate("model").map_err(sim_error)?;
    Ok(model)
}

/// A simulated campaign, as ``gyrocompass simulate`` writes it, without touching the disk.
///
/// Args:
///     preset: ``"cvg43-paper"``, ``"ideal"``, ``"tactical-cvg"``, ``"mems"`` or ``"fog-nav"``.
///     seed: seed of every random stream (same seed, same numbers as the CLI's logs).
///     latitude_deg, azimuth_deg: the site (default: the preset's).
///     cycles: cycles per power-on; power_ons: number of power-ons (series).
///     rate_hz: output rate, Hz (up to 1000).
///     model: a TOML model file whose fields override the preset (``--model``).
///     cyclogram: a cyclogram TOML file (default: the paper's); a carousel cyclogram (with
///         ``rotation``) simulates continuous rotation, its turning rows labelled with the
///         rotation's label (``ROT``), as ``simulate --cyclogram`` does.
///
/// Returns:
///     dict: NumPy arrays (the numbers of the CLI's logs, to the last digit) ``time_s``,
///     ``rate_dph``, ``table_azimuth_deg``,
///     ``table_elevation_deg``, ``temperature_c``, ``run`` (the power-on, from 1); ``position``
///     (list of str, None while the table moves); ``truth`` (the CLI's truth.json as a dict,
///     without its file names). The dict can be given to :func:`process` as it is.
///
/// Raises:
///     ValueError: a model or cyclogram file that does not parse or is out of range.
///     TypeError: bad arguments (an unknown preset, a campaign beyond the size limits).
#[pyfunction]
#[pyo3(signature = (preset="cvg43-paper", *, seed=1, latitude_deg=None, azimuth_deg=None, cycles=None, power_ons=None, rate_hz=None, model=None, cyclogram=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    preset: &str,
    seed: u64,
    latitude_deg: Option<f64>,
    azimuth_deg: Option<f64>,
    cycles: Option<u32>,
    power_ons: Option<u32>,
    rate_hz: Option<f64>,
    model: Option<&Bound<'py, PyAny>>,
    cyclogram: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let model = self::model(
        preset,
        model,
        latitude_deg,
        azimuth_deg,
        cycles,
        power_ons,
        rate_hz,
    )?;
    // Indexing or carousel: the labels of the log (a carousel's rotation label, ROT, too) and
    // the precision of its numbers, as the CLI's writer has them.
    let cyclogram = crate::args::any_cyclogram(cyclogram)?;
    let labels = cyclogram.log_labels();
    let result = crate::interrupt::run(py, |stop| {
        let mut sink = Columns {
            rows: Rows::default(),
            precision: LogPrecision::of_campaign(&model, &cyclogram),
            labels: &labels,
            stop,
        };
        engine::simulate(&model, &cyclogram, seed, &mut sink)
            .and_then(|truth| {
                serde_json::to_string(&truth).map_err(|e| SimError::write(std::io::Error::other(e)))
            })
            .map(|truth| (sink.rows, truth))
    })?;
    let (columns, truth) = result.map_err(sim_error)?;
    let out = PyDict::new(py);
    out.set_item("time_s", array(py, columns.time_s))?;
    out.set_item("rate_dph", array(py, columns.rate_dph))?;
    let names: Vec<Bound<'py, PyAny>> = labels
        .iter()
        .map(|l| pyo3::types::PyString::new(py, l).into_any())
        .collect();
    let none = py.None().into_bound(py);
    let position = PyList::new(
        py,
        columns
            .position
            .iter()
            .map(|&k| names.get(k as usize).unwrap_or(&none)),
    )?;
    out.set_item("position", position)?;
    out.set_item("table_azimuth_deg", array(py, columns.table_azimuth_deg))?;
    out.set_item(
        "table_elevation_deg",
        array(py, columns.table_elevation_deg),
    )?;
    out.set_item("temperature_c", array(py, columns.temperature_c))?;
    out.set_item("run", PyArray1::from_vec(py, columns.power_on))?;
    out.set_item("truth", py.import("json")?.call_method1("loads", (truth,))?)?;
    Ok(out)
}
