//! `process`: `gyrocompass process --format json` on log files or on arrays.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::process_gls::GlsEstimator;
use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::reduction::Reduction;
use gyrocompass_core::units::RateUnit;
use gyrocompass_io::arrays::{ArraySource, Columns};
use gyrocompass_io::calibration::Calibration;
use gyrocompass_io::log::{LogOptions, LogReader, TimeUnit};
use gyrocompass_io::{InputError, InputErrorKind};
use gyrocompass_pipeline::carousel::{BinOptions, DEFAULT_BIN_DEG};
use gyrocompass_pipeline::cycle::{EstimateOptions, Estimator, PaperRoles};
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::pipeline::{ProcessOptions, SegmentOptions, SegmentationChoice};
use gyrocompass_pipeline::segment::inferred::InferredOptions;
use gyrocompass_pipeline::segment::table::TableOptions;
use gyrocompass_pipeline::session::Session;
use gyrocompass_pipeline::source::{LogLayout, Sample, SampleSource, SkipLog};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

use crate::args::{check_input, choice, non_negative, path_of, positive};
use crate::arrays::{floats, labels, runs, Floats};
use crate::errors::{Error, Result};
use crate::interrupt::{STOPPED, STOP_CHECK_SAMPLES};

/// One input: a log file, or columns in memory.
enum Input<'py> {
    Path(PathBuf),
    Arrays(ArrayInput<'py>),
}

/// The columns of a mapping (a dict, a pandas DataFrame), converted.
struct ArrayInput<'py> {
    time_s: Floats<'py>,
    rate: Floats<'py>,
    rate_unit: RateUnit,
    position: Option<Vec<Option<String>>>,
    table_azimuth_deg: Option<Floats<'py>>,
    table_elevation_deg: Option<Floats<'py>>,
    run: Option<(Vec<usize>, Vec<String>)>,
    temperature_c: Option<Floats<'py>>,
    /// The tilt columns, in the log's order: `accel_along_mps2`, `accel_cross_mps2`,
    /// `base_tilt_x_deg`, `base_tilt_y_deg` (the source checks the pairs).
    tilt: [Option<Floats<'py>>; 4],
}

/// Whether `value` is a mapping of columns (a dict, a DataFrame, anything with `keys`).
pub fn is_mapping(value: &Bound<'_, PyAny>) -> bool {
    !value.is_instance_of::<pyo3::types::PyString>() && value.hasattr("keys").unwrap_or(false)
}

fn column<'py>(map: &Bound<'py, PyAny>, name: &str) -> Result<Option<Bound<'py, PyAny>>> {
    if map.call_method1("__contains__", (name,))?.is_truthy()? {
        let v = map.get_item(name)?;
        Ok((!v.is_none()).then_some(v))
    } else {
        Ok(None)
    }
}

fn array_input<'py>(map: &Bound<'py, PyAny>) -> Result<ArrayInput<'py>> {
    use gyrocompass_pipeline::source::columns as c;
    let time =
        column(map, c::TIME_S)?.ok_or_else(|| Error::usage("the arrays have no time_s column"))?;
    let rates: Vec<(RateUnit, Bound<'py, PyAny>)> = [
        (RateUnit::Dph, c::RATE_DPH),
        (RateUnit::Dps, c::RATE_DPS),
        (RateUnit::Radps, c::RATE_RADPS),
    ]
    .into_iter()
    .filter_map(|(u, name)| column(map, name).transpose().map(|v| v.map(|v| (u, v))))
    .collect::<Result<_>>()?;
    let (rate_unit, rate) = match rates.len() {
        1 => rates
            .into_iter()
            .next()
            .ok_or_else(|| Error::usage("no rate"))?,
        0 => {
            return Err(Error::usage(
                "the arrays have no rate column: give rate_dph, rate_dps or rate_radps",
            ))
        }
        _ => return Err(Error::usage(
            "the arrays have more than one rate column: give one of rate_dph, rate_dps, rate_radps",
        )),
    };
    let opt = |name: &str| -> Result<Option<Floats<'py>>> {
        column(map, name)?.map(|v| floats(&v, name)).transpose()
    };
    Ok(ArrayInput {
        time_s: floats(&time, c::TIME_S)?,
        rate: floats(&rate, rate_unit.name())?,
        rate_unit,
        position: column(map, c::POSITION)?
            .map(|v| labels(&v, c::POSITION))
            .transpose()?,
        table_azimuth_deg: opt(c::TABLE_AZIMUTH_DEG)?,
        table_elevation_deg: opt(c::TABLE_ELEVATION_DEG)?,
        run: column(map, c::RUN)?.map(|v| runs(&v, c::RUN)).transpose()?,
        temperature_c: opt(c::TEMPERATURE_C)?,
        tilt: [
            opt(c::ACCEL_ALONG_MPS2)?,
            opt(c::ACCEL_CROSS_MPS2)?,
            opt(c::BASE_TILT_X_DEG)?,
            opt(c::BASE_TILT_Y_DEG)?,
        ],
    })
}

fn inputs<'py>(source: &Bound<'py, PyAny>) -> Result<Vec<Input<'py>>> {
    let one = |v: &Bound<'py, PyAny>| -> Result<Input<'py>> {
        if is_mapping(v) {
            Ok(Input::Arrays(array_input(v)?))
        } else {
            let path = path_of(v, "source")?;
            check_input(&path)?;
            Ok(Input::Path(path))
        }
    };
    if source.is_instance_of::<PyList>() || source.is_instance_of::<PyTuple>() {
        let items: Vec<Input<'py>> = source
            .try_iter()?
            .map(|v| one(&v?))
            .collect::<Result<_>>()?;
        if items.is_empty() {
            return Err(Error::usage("source: an empty list"));
        }
        Ok(items)
    } else {
        Ok(vec![one(source)?])
    }
}

/// A source that stops with an error when the stop flag is set (Ctrl-C).
struct Stoppable<'a> {
    inner: &'a mut dyn SampleSource,
    stop: &'a AtomicBool,
    count: u64,
}

impl SampleSource for Stoppable<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn layout(&self) -> &LogLayout {
        self.inner.layout()
    }
    fn next_sample(&mut self) -> std::result::Result<Option<Sample>, InputError> {
        self.count += 1;
        if self.count % STOP_CHECK_SAMPLES == 0 && self.stop.load(Ordering::Relaxed) {
            return Err(InputError::file(
                self.inner.name(),
                InputErrorKind::Invalid(STOPPED.into()),
            ));
        }
        self.inner.next_sample()
    }
    fn runs(&self) -> &[String] {
        self.inner.runs()
    }
    fn rows(&self) -> u64 {
        self.inner.rows()
    }
    fn skipped(&self) -> &SkipLog {
        self.inner.skipped()
    }
}

/// The name of array inputs in messages and in the report (`arrays`, `arrays[1]`, …).
fn array_name(index: usize, n_inputs: usize) -> String {
    if n_inputs == 1 {
        "arrays".to_string()
    } else {
        format!("arrays[{index}]")
    }
}

/// An input ready for the worker thread: a path, or the columns' slices.
enum Prepared<'a> {
    Path(&'a PathBuf),
    Columns(Columns<'a>),
}

fn prepare<'a>(inputs: &'a [Input<'_>]) -> Vec<Prepared<'a>> {
    inputs
        .iter()
        .map(|input| match input {
            Input::Path(path) => Prepared::Path(path),
            Input::Arrays(a) => Prepared::Columns(Columns {
                time_s: a.time_s.as_slice(),
                rate: a.rate.as_slice(),
                rate_unit: a.rate_unit,
                position: a.position.as_deref(),
                table_azimuth_deg: a.table_azimuth_deg.as_ref().map(Floats::as_slice),
                table_elevation_deg: a.table_elevation_deg.as_ref().map(Floats::as_slice),
                run: a.run.as_ref().map(|r| r.0.as_slice()),
                run_names: a.run.as_ref().map_or(&[], |r| r.1.as_slice()),
                temperature_c: a.temperature_c.as_ref().map(Floats::as_slice),
                accel_along_mps2: a.tilt[0].as_ref().map(Floats::as_slice),
                accel_cross_mps2: a.tilt[1].as_ref().map(Floats::as_slice),
                base_tilt_x_deg: a.tilt[2].as_ref().map(Floats::as_slice),
                base_tilt_y_deg: a.tilt[3].as_ref().map(Floats::as_slice),
            }),
        })
        .collect()
}

/// Reads every input through one session, as `process_paths_with` does for files.
fn run_session(
    inputs: &[Prepared<'_>],
    options: &ProcessOptions,
    gls: Option<&GlsEstimator>,
    stop: &AtomicBool,
) -> std::result::Result<gyrocompass_pipeline::pipeline::ProcessReport, InputError> {
    let mut session = Session::new(options);
    if let Some(gls) = gls {
        session = session.with_estimator(gls);
    }
    let labels = options.cyclogram.log_labels();
    for (i, input) in inputs.iter().enumerate() {
        let mut reader;
        let mut arrays;
        let inner: &mut dyn SampleSource = match input {
            Prepared::Path(path) => {
                reader = LogReader::open(path, &labels, &options.log)?;
                &mut reader
            }
            Prepared::Columns(columns) => {
                arrays = ArraySource::new(
                    &array_name(i, inputs.len()),
                    *columns,
                    &labels,
                    options.log.rate_scale,
                    options.log.lenient,
                )?;
                &mut arrays
            }
        };
        let mut source = Stoppable {
            inner,
            stop,
            count: 0,
        };
        session.read_source(&mut source, &mut |_| {})?;
    }
    session.finish()
}

/// The keyword arguments of `process`, as the command line's `PipelineArgs`.
struct Args<'a, 'py> {
    cyclogram: Option<&'a Bound<'py, PyAny>>,
    latitude_deg: Option<f64>,
    k_ratio: Option<f64>,
    calibration: Option<&'a Bound<'py, PyAny>>,
    estimator: &'a str,
    reduction: &'a str,
    trim_fraction: f64,
    preaverage_s: f64,
    settle_s: f64,
    min_dwell_s: f64,
    max_gap_s: Option<f64>,
    bias_model: &'a str,
    noise: Option<&'a Bound<'py, PyAny>>,
    series_gap_h: Option<f64>,
    dwell_sigma_dph: Option<f64>,
    segmentation: &'a str,
    table_tolerance_deg: f64,
    segment_margin_s: f64,
    latitude_form: &'a str,
    lenient: bool,
    delimiter: &'a str,
    time_column: &'a str,
    time_unit: &'a str,
    rate_column: Option<String>,
    rate_unit: Option<&'a str>,
    rate_scale: f64,
    revolutions: Option<u32>,
    bin_deg: Option<f64>,
}

/// A noise model from a path, or from the dict of `allan_fit` (or of `allan --fit` JSON).
pub fn noise_model(py: Python<'_>, value: &Bound<'_, PyAny>) -> Result<NoiseModel> {
    let classify = |e: gyrocompass_accuracy::AccuracyError| Error::data(e);
    if is_mapping(value) {
        let json = py.import("json")?;
        let has_fit = value.call_method1("__contains__", ("fit",))?.is_truthy()?;
        let doc = if has_fit {
            value.clone()
        } else {
            let d = pyo3::types::PyDict::new(py);
            d.set_item("fit", value)?;
            d.into_any()
        };
        let text: String = json.call_method1("dumps", (doc,))?.extract()?;
        NoiseModel::from_str_named(&text, "noise").map_err(classify)
    } else {
        let path = path_of(value, "noise")?;
        check_input(&path)?;
        NoiseModel::from_path(&path).map_err(classify)
    }
}

fn options(py: Python<'_>, a: &Args<'_, '_>) -> Result<(ProcessOptions, Option<GlsEstimator>)> {
    let delimiter = crate::args::delimiter(a.delimiter)?;
    positive(a.preaverage_s, "preaverage_s")?;
    positive(a.table_tolerance_deg, "table_tolerance_deg")?;
    non_negative(a.segment_margin_s, "segment_margin_s")?;
    positive(a.min_dwell_s, "min_dwell_s")?;
    non_negative(a.settle_s, "settle_s")?;
    for (v, name) in [
        (a.max_gap_s, "max_gap_s"),
        (a.series_gap_h, "series_gap_h"),
        (a.dwell_sigma_dph, "dwell_sigma_dph"),
    ] {
        if let Some(v) = v {
            positive(v, name)?;
        }
    }
    if let Some(lat) = a.latitude_deg {
        if !(lat.is_finite() && lat.abs() < 90.0) {
            return Err(Error::usage(format!(
                "latitude_deg must be in (-90, 90) degrees, got {lat}"
            )));
        }
    }
    if !(0.0..0.5).contains(&a.trim_fraction) {
        return Err(Error::usage(format!(
            "trim_fraction must be in [0, 0.5), got {}",
            a.trim_fraction
        )));
    }
    // The sources of the ratio are written as the command line writes them.
    let (k_ratio, k_ratio_source) = match (a.calibration, a.k_ratio) {
        (Some(_), Some(_)) => return Err(Error::usage("give k_ratio or calibration, not both")),
        (Some(path), None) => {
            let path = path_of(path, "calibration")?;
            check_input(&path)?;
            let cal = Calibration::from_path(&path).map_err(Error::data)?;
            (
                Some(cal.k_ratio),
                Some(format!("calibration {}", path.display())),
            )
        }
        (None, Some(k)) => {
            let (lo, hi) = gyrocompass_io::calibration::K_RATIO_RANGE;
            if !(k.is_finite() && k > lo && k < hi) {
                return Err(Error::usage(format!(
                    "k_ratio must be in ({lo}, {hi}), got {k}"
                )));
            }
            (Some(k), Some("--k-ratio".to_string()))
        }
        (None, None) => (None, None),
    };
    // A carousel cyclogram is processed as `process` processes it (docs/method.md §6.7).
    let mut cyclogram = crate::args::any_cyclogram(a.cyclogram)?;
    if let Some(n) = a.revolutions {
        if !cyclogram.is_carousel() {
            return Err(Error::usage(format!(
                "revolutions groups the turns of a carousel: the cyclogram {:?} declares no rotation",
                cyclogram.name()
            )));
        }
        if n == 0 {
            return Err(Error::usage("revolutions: must be at least 1"));
        }
        cyclogram = cyclogram.with_revolutions(n).map_err(Error::data)?;
    }
    let bias_model = choice(
        a.bias_model,
        "bias_model",
        &[
            ("const", BiasModel::Const),
            ("const-hv", BiasModel::ConstHv),
            ("linear", BiasModel::Linear),
            ("quadratic", BiasModel::Quadratic),
        ],
    )?;
    let estimator = Estimator::parse(a.estimator).ok_or_else(|| {
        let names: Vec<&str> = gyrocompass_pipeline::estimator::names().collect();
        Error::usage(format!(
            "estimator={:?}: expected one of {}",
            a.estimator,
            names.join(", ")
        ))
    })?;
    if let Some(d) = a.bin_deg {
        if !(cyclogram.is_carousel() && estimator.info().needs_noise) {
            return Err(Error::usage(
                "bin_deg sets the bins of a carousel's GLS: it needs a carousel cyclogram and estimator=\"gls\"",
            ));
        }
        positive(d, "bin_deg")?;
    }
    let gls = match (estimator.info().needs_noise, a.noise) {
        (true, None) => return Err(Error::usage("estimator=\"gls\" needs noise")),
        (false, Some(_)) => return Err(Error::usage("noise is used only with estimator=\"gls\"")),
        (true, Some(n)) => Some(GlsEstimator {
            noise: noise_model(py, n)?,
            bins: BinOptions {
                bin_deg: a.bin_deg.unwrap_or(DEFAULT_BIN_DEG),
                ..BinOptions::default()
            },
        }),
        (false, None) => None,
    };
    if estimator == Estimator::Paper
        && !cyclogram.is_carousel()
        && !PaperRoles::of(&cyclogram).has_horizontal()
    {
        return Err(Error::usage(format!(
            "the cyclogram {:?} has no positions at 0, 90, 180 and 270 degrees for the paper's estimator: use estimator=\"lsq-const-hv\" (or another lsq-*)",
            cyclogram.name()
        )));
    }
    let reduction = match a.reduction {
        "trimmed" => Reduction::Trimmed {
            fraction: a.trim_fraction,
        },
        other => choice(
            other,
            "reduction",
            &[
                ("paper", Reduction::Paper),
                ("mean", Reduction::Mean),
                ("median", Reduction::Median),
                ("trimmed", Reduction::Paper),
            ],
        )?,
    };
    if !(a.rate_scale.is_finite() && a.rate_scale != 0.0) {
        return Err(Error::usage("rate_scale must be a finite non-zero number"));
    }
    let rate_unit = a
        .rate_unit
        .map(|u| {
            choice(
                u,
                "rate_unit",
                &[
                    ("dph", RateUnit::Dph),
                    ("dps", RateUnit::Dps),
                    ("radps", RateUnit::Radps),
                ],
            )
        })
        .transpose()?;
    let time_unit = choice(
        a.time_unit,
        "time_unit",
        &[
            ("s", TimeUnit::S),
            ("ms", TimeUnit::Ms),
            ("us", TimeUnit::Us),
            ("ns", TimeUnit::Ns),
        ],
    )?;
    let segmentation = choice(
        a.segmentation,
        "segmentation",
        &[
            ("auto", SegmentationChoice::Auto),
            ("label", SegmentationChoice::Label),
            ("table", SegmentationChoice::Table),
            ("inferred", SegmentationChoice::Inferred),
        ],
    )?;
    let typeset_latitude = choice(
        a.latitude_form,
        "latitude_form",
        &[("physical", false), ("typeset", true)],
    )?;
    let options = ProcessOptions {
        log: LogOptions {
            delimiter,
            time_column: a.time_column.to_string(),
            rate_column: a.rate_column.clone(),
            rate_unit,
            rate_scale: a.rate_scale,
            time_unit,
            lenient: a.lenient,
        },
        cyclogram,
        dwell: DwellOptions {
            reduction,
            preaverage_s: a.preaverage_s,
            settle_s: a.settle_s,
            min_dwell_s: a.min_dwell_s,
            max_gap_s: a.max_gap_s,
        },
        estimate: EstimateOptions {
            estimator,
            bias_model,
            k_ratio,
            latitude_deg: a.latitude_deg,
            dwell_sigma_dph: a.dwell_sigma_dph,
            typeset_latitude,
        },
        series_gap_h: a.series_gap_h,
        segmentation,
        segment: SegmentOptions {
            table: TableOptions {
                tolerance_deg: a.table_tolerance_deg,
                ..TableOptions::default()
            },
            inferred: InferredOptions {
                margin_s: a.segment_margin_s,
                ..InferredOptions::default()
            },
        },
        k_ratio_source,
    };
    Ok((options, gls))
}

/// Per-cycle azimuth, latitude, bias and scale and the campaign statistics, as
/// ``gyrocompass process --format json``.
///
/// Args:
///     source: a log file (str or os.PathLike), a mapping of columns (a dict of arrays or a
///         pandas DataFrame with ``time_s``, one of ``rate_dph``/``rate_dps``/``rate_radps``,
///         and optionally ``position`` (str or None), ``table_azimuth_deg``,
///         ``table_elevation_deg``, ``run``, ``temperature_c`` and one tilt pair,
///         ``accel_along_mps2`` + ``accel_cross_mps2`` or ``base_tilt_x_deg`` +
///         ``base_tilt_y_deg``; NaN is an empty field), or a list of these (each one a source,
///         as the CLI's several LOG arguments). The tilt pair follows the log's rules: both
///         columns or neither, one pair only, and on each row both values or neither.
///     The keyword arguments are the CLI's options (``--latitude`` is ``latitude_deg``,
///     ``--settle`` is ``settle_s`` and so on; see docs/python.md).
///
/// Returns:
///     dict: the CLI's JSON document (docs/output.md): ``cycles``, ``series``, ``summary``,
///     ``input``, ...
///
/// Raises:
///     ValueError: bad data, with the CLI's one-line message (``file:line:column: what``;
///         for arrays ``arrays:ROW:COLUMN``, ROW counted from 1).
///     TypeError: bad arguments.
///     FileNotFoundError: a missing file.
#[pyfunction]
#[pyo3(signature = (
    source, *, cyclogram=None, latitude_deg=None, k_ratio=None, calibration=None,
    estimator="paper", reduction="paper", trim_fraction=0.1, preaverage_s=60.0, settle_s=0.0,
    min_dwell_s=30.0, max_gap_s=None, bias_model="const-hv", noise=None, series_gap_h=None,
    dwell_sigma_dph=None, segmentation="auto", table_tolerance_deg=None, segment_margin_s=None,
    latitude_form="physical", lenient=false, delimiter=",", time_column="time_s", time_unit="s",
    rate_column=None, rate_unit=None, rate_scale=1.0, revolutions=None, bin_deg=None
))]
#[allow(clippy::too_many_arguments)]
pub fn process<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    cyclogram: Option<&Bound<'py, PyAny>>,
    latitude_deg: Option<f64>,
    k_ratio: Option<f64>,
    calibration: Option<&Bound<'py, PyAny>>,
    estimator: &str,
    reduction: &str,
    trim_fraction: f64,
    preaverage_s: f64,
    settle_s: f64,
    min_dwell_s: f64,
    max_gap_s: Option<f64>,
    bias_model: &str,
    noise: Option<&Bound<'py, PyAny>>,
    series_gap_h: Option<f64>,
    dwell_sigma_dph: Option<f64>,
    segmentation: &str,
    table_tolerance_deg: Option<f64>,
    segment_margin_s: Option<f64>,
    latitude_form: &str,
    lenient: bool,
    delimiter: &str,
    time_column: &str,
    time_unit: &str,
    rate_column: Option<String>,
    rate_unit: Option<&str>,
    rate_scale: f64,
    revolutions: Option<u32>,
    bin_deg: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let args = Args {
        cyclogram,
        latitude_deg,
        k_ratio,
        calibration,
        estimator,
        reduction,
        trim_fraction,
        preaverage_s,
        settle_s,
        min_dwell_s,
        max_gap_s,
        bias_model,
        noise,
        series_gap_h,
        dwell_sigma_dph,
        segmentation,
        table_tolerance_deg: table_tolerance_deg
            .unwrap_or_else(|| TableOptions::default().tolerance_deg),
        segment_margin_s: segment_margin_s.unwrap_or_else(|| InferredOptions::default().margin_s),
        latitude_form,
        lenient,
        delimiter,
        time_column,
        time_unit,
        rate_column,
        rate_unit,
        rate_scale,
        revolutions,
        bin_deg,
    };
    let (options, gls) = options(py, &args)?;
    let inputs = inputs(source)?;
    let prepared = prepare(&inputs);
    let result = crate::interrupt::run(py, |stop| {
        run_session(&prepared, &options, gls.as_ref(), stop)
            .map(|report| serde_json::to_string(&report))
    })?;
    let text = result.map_err(Error::data)?.map_err(Error::data)?;
    py.import("json")?.call_method1("loads", (text,))
}
