//! `imu`: `gyrocompass imu --format json` on a PSINS or CSV record, or on arrays.

use gyrocompass_core::units::RateUnit;
use gyrocompass_imu::analysis::{analyse, AnalysisConfig, ImuDocument, InputDocument};
use gyrocompass_imu::axes::AxisConvention;
use gyrocompass_imu::bias::SensorCorrection;
use gyrocompass_imu::csv_log::{AccelUnit, CsvOptions};
use gyrocompass_imu::{ImuError, ImuRecord, InputFormat};
use pyo3::prelude::*;

use crate::args::{check_input, choice, path_of};
use crate::arrays::{floats, triples};
use crate::errors::{Error, Result};

/// The command line's classification: settings out of range are bad usage.
fn imu_error(e: ImuError) -> Error {
    match e {
        ImuError::InvalidConfig { .. } | ImuError::UnknownUnit { .. } => Error::usage(e),
        other => Error::data(other),
    }
}

fn three<T>(v: Option<Vec<T>>, what: &str) -> Result<Option<[T; 3]>> {
    match v {
        None => Ok(None),
        Some(v) => {
            let n = v.len();
            <[T; 3]>::try_from(v)
                .map(Some)
                .map_err(|_| Error::usage(format!("{what} takes three values x, y, z, got {n}")))
        }
    }
}

fn gyro_unit(u: &str) -> Result<RateUnit> {
    choice(
        u,
        "gyro_unit",
        &[
            ("dph", RateUnit::Dph),
            ("dps", RateUnit::Dps),
            ("radps", RateUnit::Radps),
        ],
    )
}

fn accel_unit(u: &str) -> Result<AccelUnit> {
    choice(
        u,
        "accel_unit",
        &[("mps2", AccelUnit::Mps2), ("g", AccelUnit::G)],
    )
}

/// Heading, latitude, Earth rate, roll and pitch of a static three-axis IMU record, as
/// ``gyrocompass imu --format json``.
///
/// Args:
///     source: a PSINS ``.imu`` file or a CSV log (str or os.PathLike), or a mapping with
///         ``time_s`` (n), ``gyro`` (n × 3, in ``gyro_unit``, default ``"dph"``) and optionally
///         ``accel`` (n × 3, in ``accel_unit``, default ``"mps2"``).
///     The keyword arguments are the CLI's options (``--window 60s`` is ``window_s=60``,
///     ``--no-accel`` is ``use_accel=False``, ``--no-detect`` is ``detect=False``; see
///     docs/python.md).
///
/// Returns:
///     dict: the CLI's JSON (docs/imu.md): ``heading_deg``, ``heading_sigma_deg``,
///     ``latitude_deg``, ..., ``windows``, ``excluded``, ``input``.
///
/// Raises:
///     ValueError: bad data, with the CLI's message.
///     TypeError: bad arguments.
#[pyfunction]
#[pyo3(signature = (
    source, *, input="auto", axes="rfu", gyro_columns=None, accel_columns=None, gyro_unit=None,
    accel_unit=None, time_column=None, sample_rate_hz=None, delimiter=",", use_accel=true,
    gyro_bias_dph=None, accel_bias_mps2=None, calibration=None, window_s=60.0, block_s=1.0,
    noise_batch_s=10.0, variance_factor=6.0, rate_sigma=4.0, guard_s=3.0, min_quiet_s=10.0,
    detect=true
))]
#[allow(clippy::too_many_arguments)]
pub fn imu<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    input: &str,
    axes: &str,
    gyro_columns: Option<Vec<String>>,
    accel_columns: Option<Vec<String>>,
    gyro_unit: Option<&str>,
    accel_unit: Option<&str>,
    time_column: Option<String>,
    sample_rate_hz: Option<f64>,
    delimiter: &str,
    use_accel: bool,
    gyro_bias_dph: Option<Vec<f64>>,
    accel_bias_mps2: Option<Vec<f64>>,
    calibration: Option<&Bound<'py, PyAny>>,
    window_s: f64,
    block_s: f64,
    noise_batch_s: f64,
    variance_factor: f64,
    rate_sigma: f64,
    guard_s: f64,
    min_quiet_s: f64,
    detect: bool,
) -> PyResult<Bound<'py, PyAny>> {
    for (v, name) in [
        (window_s, "window_s"),
        (block_s, "block_s"),
        (noise_batch_s, "noise_batch_s"),
        (guard_s, "guard_s"),
        (min_quiet_s, "min_quiet_s"),
    ] {
        crate::args::non_negative(v, name)?;
    }
    let correction = match (calibration, gyro_bias_dph, accel_bias_mps2) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            return Err(Error::usage("give calibration or the biases, not both").into())
        }
        (Some(path), None, None) => {
            let path = path_of(path, "calibration")?;
            check_input(&path)?;
            SensorCorrection::from_file(&path).map_err(imu_error)?
        }
        (None, None, None) => SensorCorrection::zero(),
        (None, g, a) => SensorCorrection::given(
            three(g, "gyro_bias_dph")?.unwrap_or([0.0; 3]),
            three(a, "accel_bias_mps2")?.unwrap_or([0.0; 3]),
        ),
    };
    let config = AnalysisConfig {
        axes: choice(
            axes,
            "axes",
            &[("rfu", AxisConvention::Rfu), ("frd", AxisConvention::Frd)],
        )?,
        correction,
        use_accel,
        block_s,
        window_s,
        noise_batch_s,
        detect,
        variance_factor,
        rate_sigma,
        guard_s,
        min_quiet_s,
    };
    let (record, path) = if crate::process::is_mapping(source) {
        let get = |name: &str| -> Result<Option<Bound<'py, PyAny>>> {
            if source.call_method1("__contains__", (name,))?.is_truthy()? {
                Ok(Some(source.get_item(name)?))
            } else {
                Ok(None)
            }
        };
        let time = get("time_s")?.ok_or_else(|| Error::usage("the arrays have no time_s"))?;
        let gyro = get("gyro")?.ok_or_else(|| Error::usage("the arrays have no gyro (n × 3)"))?;
        let time = floats(&time, "time_s")?;
        let gyro = triples(&gyro, "gyro")?;
        let accel = get("accel")?.map(|a| triples(&a, "accel")).transpose()?;
        let gyro_unit = self::gyro_unit(gyro_unit.unwrap_or("dph"))?;
        let accel_unit = self::accel_unit(accel_unit.unwrap_or("mps2"))?;
        let times = time.as_slice();
        let record = py
            .detach(|| {
                ImuRecord::from_arrays(
                    "arrays",
                    times,
                    &gyro,
                    gyro_unit,
                    accel.as_deref().map(|a| (a, accel_unit)),
                )
            })
            .map_err(imu_error)?;
        (record, "arrays".to_string())
    } else {
        let path = path_of(source, "source")?;
        check_input(&path)?;
        let delimiter = crate::args::delimiter(delimiter)?;
        let csv_options = CsvOptions {
            delimiter,
            time_column,
            sample_rate_hz,
            gyro_columns: three(gyro_columns, "gyro_columns")?,
            gyro_unit: gyro_unit.map(self::gyro_unit).transpose()?,
            accel_columns: three(accel_columns, "accel_columns")?,
            accel_unit: accel_unit.map(self::accel_unit).transpose()?,
        };
        let format = choice(
            input,
            "input",
            &[
                ("auto", InputFormat::Auto),
                ("psins", InputFormat::Psins),
                ("csv", InputFormat::Csv),
            ],
        )?;
        let record = py
            .detach(|| gyrocompass_imu::read(&path, format, &csv_options))
            .map_err(imu_error)?;
        (record, path.display().to_string())
    };
    let report = crate::interrupt::run(py, |_| analyse(&record, &config))?.map_err(|e| {
        // The command line adds the path as context after the error.
        match imu_error(e) {
            Error::Data(m) => Error::Data(format!("{path}: {m}")),
            other => other,
        }
    })?;
    let doc = ImuDocument {
        input: InputDocument {
            path,
            source: &record.source,
        },
        report: &report,
    };
    Ok(crate::errors::to_python(py, &doc)?)
}
