//! `allan` and `allan_fit`: `gyrocompass allan` on an array.

use gyrocompass_allan::edf::ONE_SIGMA;
use gyrocompass_allan::fit::{self, NoiseFit};
use gyrocompass_allan::{
    analysis, AllanError, AllanReport, InputKind, Kind, Options, PhaseRecord, RecordSummary, TauSet,
};
use gyrocompass_core::units::RateUnit;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::args::{choice, positive};
use crate::arrays::{array, floats};
use crate::errors::{Error, Result};

/// How close `ci` must be to 0.6827 to be the one-sigma limits (0.683 is one sigma).
const ONE_SIGMA_MATCH: f64 = 5e-4;

/// The arguments shared by `allan` and `allan_fit`, checked.
struct Request {
    kind: Kind,
    options: Options,
    input: InputKind,
    /// `None`: raw values, not converted.
    unit: Option<RateUnit>,
    tau0_s: f64,
    gaps: bool,
    /// Whether `lo`/`hi` are the extra level's limits.
    extra: bool,
}

#[allow(clippy::too_many_arguments)]
fn request(
    rate_hz: Option<f64>,
    tau0_s: Option<f64>,
    kind: &str,
    taus: Option<&Bound<'_, PyAny>>,
    input: &str,
    unit: &str,
    ci: f64,
    gaps: bool,
) -> Result<Request> {
    let kind: Kind = kind.parse().map_err(|e: String| Error::usage(e))?;
    let tau0_s = match (rate_hz, tau0_s) {
        (Some(hz), None) => 1.0 / positive(hz, "rate_hz")?,
        (None, Some(t)) => positive(t, "tau0_s")?,
        (None, None) => return Err(Error::usage("give rate_hz or tau0_s")),
        (Some(_), Some(_)) => return Err(Error::usage("give rate_hz or tau0_s, not both")),
    };
    let taus = tau_set(taus)?;
    let input = choice(
        input,
        "input",
        &[("rate", InputKind::Rate), ("angle", InputKind::Angle)],
    )?;
    let unit = choice(
        unit,
        "unit",
        &[
            ("dph", Some(RateUnit::Dph)),
            ("dps", Some(RateUnit::Dps)),
            ("radps", Some(RateUnit::Radps)),
            ("raw", None),
        ],
    )?;
    if !(ci > 0.0 && ci < 1.0) {
        return Err(Error::usage(format!(
            "ci={ci}: a confidence level is in (0, 1)"
        )));
    }
    let extra = (ci - ONE_SIGMA).abs() > ONE_SIGMA_MATCH;
    Ok(Request {
        kind,
        options: Options {
            kind,
            taus,
            extra_confidence: extra.then_some(ci),
        },
        input,
        unit,
        tau0_s,
        gaps,
        extra,
    })
}

/// A tau set from a name (`"octave"`, `"log:10"`, …) or a sequence of seconds, parsed by the
/// command line's parser.
fn tau_set(taus: Option<&Bound<'_, PyAny>>) -> Result<TauSet> {
    let spec = match taus {
        None => "octave".to_string(),
        Some(t) => match t.extract::<String>() {
            Ok(s) => s,
            Err(_) => {
                let values = floats(t, "taus")?;
                // Rust prints the shortest text that reads back as the same f64.
                let texts: Vec<String> = values.as_slice().iter().map(|v| v.to_string()).collect();
                texts.join(",")
            }
        },
    };
    spec.parse().map_err(|e: AllanError| Error::usage(e))
}

/// The samples in the analysis's units, with the gaps marked by NaN taken out (`gaps`).
fn samples(values: &[f64], factor: f64, gaps: bool) -> (Vec<f64>, Vec<usize>) {
    let mut out = Vec::with_capacity(values.len() + 1);
    let mut breaks = Vec::new();
    let mut after_gap = false;
    for &v in values {
        if gaps && v.is_nan() {
            after_gap = !out.is_empty();
            continue;
        }
        if after_gap {
            breaks.push(out.len());
            after_gap = false;
        }
        // The command line's readers scale every value by the same factor.
        out.push(if factor == 1.0 { v } else { v * factor });
    }
    (out, breaks)
}

/// The analysis of `values`, as `gyrocompass allan` runs it, without the GIL.
fn analyse(
    py: Python<'_>,
    y: &Bound<'_, PyAny>,
    req: &Request,
    with_fit: bool,
) -> Result<AllanReport> {
    let values = floats(y, "y")?;
    let factor = req.input.factor(req.unit);
    let slice = values.as_slice();
    // The one copy: the record's phase vector, made from the array in place.
    let (record_values, breaks) = py.detach(|| samples(slice, factor, req.gaps));
    drop(values);
    let n_samples = record_values.len();
    let n_gaps = breaks.len();
    let (input, tau0_s, options) = (req.input, req.tau0_s, req.options.clone());
    let result = crate::interrupt::run_owned(py, move || {
        let record = PhaseRecord::new(record_values, input, tau0_s)?.with_gaps(breaks)?;
        let rows = analysis::analyse(&record, &options, &|_| {})?;
        drop(record);
        let fit = if with_fit {
            Some(fit::fit(&rows)?)
        } else {
            None
        };
        Ok::<_, AllanError>((rows, fit))
    })?;
    let (rows, fit) = result.map_err(allan_error)?;
    let summary = RecordSummary {
        tau0_s,
        n_samples,
        n_gaps,
        rows_moving: 0,
        raw_units: req.unit.is_none(),
    };
    Ok(AllanReport::new(req.kind, summary, &rows, fit))
}

/// The command line's classification: a bad tau request is the user's, the rest the data's.
fn allan_error(e: AllanError) -> Error {
    match e {
        AllanError::BadTau { .. }
        | AllanError::BadTauSpec { .. }
        | AllanError::BadConfidence(_) => Error::usage(e),
        other => Error::data(other),
    }
}

fn column<'py>(
    py: Python<'py>,
    report: &AllanReport,
    f: impl Fn(&gyrocompass_allan::AllanRow) -> f64,
) -> Bound<'py, PyArray1<f64>> {
    array(py, report.taus.iter().map(f).collect())
}

/// Allan-family deviation of a rate (or angle) record, as `gyrocompass allan`.
///
/// Args:
///     y: the samples: a NumPy array of any real dtype (contiguous float64 is read in place),
///         a list, or a pandas Series.
///     rate_hz: sample rate, Hz (or give ``tau0_s``).
///     tau0_s: sample interval, s.
///     kind: ``"oadev"``, ``"adev"``, ``"mdev"``, ``"tdev"``, ``"hdev"``, ``"ohdev"`` or
///         ``"totdev"``.
///     taus: ``"octave"``, ``"decade"``, ``"log:N"``, ``"all"``, ``"all:D"``, ``"every"``, or
///         averaging times in seconds (a sequence of multiples of the sample interval).
///     input: ``"rate"`` (integrated to angle after removing its mean) or ``"angle"``.
///     ci: the confidence level of ``lo`` and ``hi``; 0.683 is one sigma (the command line's
///         ``ci_low``/``ci_high``), another level is its ``--ci`` limits.
///     gaps: NaN samples are missing samples: the statistics pool the stretches between them
///         (without it a NaN is an error).
///     unit: unit of the values: ``"dph"`` (default), ``"dps"``, ``"radps"``, or ``"raw"``
///         (no conversion; deviations in the values' own units).
///
/// Returns:
///     dict: NumPy arrays ``tau_s``, ``deviation``, ``lo``, ``hi``, ``edf``, ``n_terms``,
///     ``m``, ``alpha`` (the noise exponent identified at each tau, NaN where unknown),
///     ``alpha_smoothed``; ``noise`` (list of str, the smoothed type's name); and ``kind``,
///     ``unit``, ``tau0_s``, ``n_samples``, ``n_gaps``, ``ci``.
///
/// Raises:
///     ValueError: bad data (too few samples, a non-finite sample), with the CLI's message.
///     TypeError: bad arguments (an unknown kind, a tau set that cannot be used).
#[pyfunction]
#[pyo3(signature = (y, *, rate_hz=None, tau0_s=None, kind="oadev", taus=None, input="rate", ci=0.683, gaps=false, unit="dph"))]
#[allow(clippy::too_many_arguments)]
pub fn allan<'py>(
    py: Python<'py>,
    y: &Bound<'py, PyAny>,
    rate_hz: Option<f64>,
    tau0_s: Option<f64>,
    kind: &str,
    taus: Option<&Bound<'py, PyAny>>,
    input: &str,
    ci: f64,
    gaps: bool,
    unit: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let req = request(rate_hz, tau0_s, kind, taus, input, unit, ci, gaps)?;
    let report = analyse(py, y, &req, false)?;
    let out = PyDict::new(py);
    let opt = |v: Option<i32>| v.map_or(f64::NAN, f64::from);
    out.set_item("tau_s", column(py, &report, |r| r.tau_s))?;
    out.set_item("deviation", column(py, &report, |r| r.deviation))?;
    if req.extra {
        out.set_item(
            "lo",
            column(py, &report, |r| r.ci95_low.unwrap_or(f64::NAN)),
        )?;
        out.set_item(
            "hi",
            column(py, &report, |r| r.ci95_high.unwrap_or(f64::NAN)),
        )?;
    } else {
        out.set_item("lo", column(py, &report, |r| r.ci_low))?;
        out.set_item("hi", column(py, &report, |r| r.ci_high))?;
    }
    out.set_item("edf", column(py, &report, |r| r.edf))?;
    let ints = |f: &dyn Fn(&gyrocompass_allan::AllanRow) -> usize| {
        PyArray1::from_vec(py, report.taus.iter().map(|r| f(r) as i64).collect())
    };
    out.set_item("n_terms", ints(&|r| r.n_terms))?;
    out.set_item("m", ints(&|r| r.m))?;
    out.set_item("alpha", column(py, &report, |r| opt(r.noise_alpha)))?;
    out.set_item(
        "alpha_smoothed",
        column(py, &report, |r| opt(r.noise_alpha_smoothed)),
    )?;
    out.set_item(
        "noise",
        PyList::new(py, report.taus.iter().map(|r| r.noise))?,
    )?;
    out.set_item("kind", report.kind)?;
    out.set_item("unit", report.unit)?;
    out.set_item("tau0_s", report.tau0_s)?;
    out.set_item("n_samples", report.n_samples)?;
    out.set_item("n_gaps", report.n_gaps)?;
    out.set_item("ci", if req.extra { ci } else { ONE_SIGMA })?;
    Ok(out)
}

/// The IEEE Std 952 noise coefficients of a record, as ``gyrocompass allan --fit``.
///
/// Takes the arguments of :func:`allan` (``kind`` one of ``"oadev"``, ``"adev"``, ``"totdev"``;
/// the units physical, not ``"raw"``).
///
/// Returns:
///     dict: the CLI's ``fit`` object: ``quantization_deg``, ``arw_deg_per_sqrt_h``,
///     ``bias_instability_dph``, ``rrw_dph_per_sqrt_h``, ``rate_ramp_dph_per_h`` (each
///     ``{"value", "sigma"}``), ``tau_min_s``, ``tau_max_s``, ``n_points``, ``reduced_chi2``,
///     ``readoff``. It can be given to :func:`predict` and :func:`process` as ``noise``.
///
/// Raises:
///     ValueError: bad data, or too few usable taus for the fit.
///     TypeError: bad arguments.
#[pyfunction]
#[pyo3(signature = (y, *, rate_hz=None, tau0_s=None, kind="oadev", taus=None, input="rate", gaps=false, unit="dph"))]
#[allow(clippy::too_many_arguments)]
pub fn allan_fit<'py>(
    py: Python<'py>,
    y: &Bound<'py, PyAny>,
    rate_hz: Option<f64>,
    tau0_s: Option<f64>,
    kind: &str,
    taus: Option<&Bound<'py, PyAny>>,
    input: &str,
    gaps: bool,
    unit: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let req = request(rate_hz, tau0_s, kind, taus, input, unit, ONE_SIGMA, gaps)?;
    if !matches!(req.kind, Kind::Adev | Kind::Oadev | Kind::Totdev) {
        return Err(Error::usage(format!(
            "the fit models the Allan variance: use kind=\"oadev\", \"adev\" or \"totdev\", not {:?}",
            req.kind.name()
        ))
        .into());
    }
    if req.unit.is_none() {
        return Err(
            Error::usage("the fit needs physical units (°/h): not with unit=\"raw\"").into(),
        );
    }
    let report = analyse(py, y, &req, true)?;
    let fit: Option<NoiseFit> = report.fit;
    Ok(crate::errors::to_python(py, &fit)?)
}
