//! `predict`: `gyrocompass predict --format json`.

use gyrocompass_accuracy::carousel::{self, PredictDocument};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::predict::{self as prediction_of, Geometry, PredictReport};
use gyrocompass_accuracy::schedule::ScheduleOptions;
use gyrocompass_core::reduction::Reduction;
use pyo3::prelude::*;

use crate::args::{choice, non_negative, positive};
use crate::errors::{Error, Result};

/// The noise: the file's (or `allan_fit`'s), with the keyword arguments over it (the command
/// line's `NoiseArgs::apply`).
fn noise(
    py: Python<'_>,
    file: Option<&Bound<'_, PyAny>>,
    terms: [(&str, Option<f64>); 4],
) -> Result<NoiseModel> {
    if file.is_none() && terms.iter().all(|(_, v)| v.is_none()) {
        return Err(Error::usage(
            "no noise given: use arw_deg_per_sqrt_h, bias_instability_dph, rrw_dph_per_sqrt_h, drift_dph_per_h or noise",
        ));
    }
    let mut m = match file {
        Some(f) => crate::process::noise_model(py, f)?,
        None => NoiseModel::default(),
    };
    let fields = [
        &mut m.arw_deg_per_rt_h,
        &mut m.bias_instability_dph,
        &mut m.rrw_dph_per_rt_h,
        &mut m.drift_dph_per_h,
    ];
    for ((name, v), field) in terms.into_iter().zip(fields) {
        if let Some(v) = v {
            *field = non_negative(v, name)?;
        }
    }
    if m.arw_deg_per_rt_h == 0.0 && m.rate_quantization_dph == 0.0 {
        return Err(Error::usage(
            "the noise has no white term: give arw_deg_per_sqrt_h (the bound needs a positive-definite covariance)",
        ));
    }
    Ok(m)
}

/// The 1σ of azimuth and latitude of every estimator and the Cramér–Rao bound, as
/// ``gyrocompass predict --format json``.
///
/// Args:
///     latitude_deg: site latitude, degrees.
///     azimuth_deg: true azimuth of U1, degrees.
///     arw_deg_per_sqrt_h, bias_instability_dph, rrw_dph_per_sqrt_h, drift_dph_per_h: the
///         noise terms (``--arw``, ``--bias-instability``, ``--rrw``, ``--drift``), over
///         ``noise``: a noise file (TOML or ``allan --fit`` JSON) or the dict of
///         :func:`allan_fit`.
///     cyclogram: a cyclogram TOML file (default: the paper's); a carousel gets its bound and `carousel`.
///     scale_h, scale_v: scale factors k_h, k_v.
///     rate_hz: output sample rate, Hz.
///     reduction: ``"mean"`` or ``"paper"``; preaverage_s, settle_s as the CLI's.
///
/// Returns:
///     dict: the CLI's JSON: ``estimators``, ``crlb``, ``dwell_sigma_dph``, ``measurement_s``,
///     ``cycle_s`` and the inputs.
///
/// Raises:
///     ValueError: a noise or cyclogram file that does not parse; a schedule that cannot give
///         azimuth.
///     TypeError: bad arguments.
#[pyfunction]
#[pyo3(signature = (latitude_deg, *, azimuth_deg=0.0, arw_deg_per_sqrt_h=None, bias_instability_dph=None, rrw_dph_per_sqrt_h=None, drift_dph_per_h=None, noise=None, cyclogram=None, scale_h=1.0, scale_v=1.0, rate_hz=1.0, reduction="mean", preaverage_s=60.0, settle_s=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn predict<'py>(
    py: Python<'py>,
    latitude_deg: f64,
    azimuth_deg: f64,
    arw_deg_per_sqrt_h: Option<f64>,
    bias_instability_dph: Option<f64>,
    rrw_dph_per_sqrt_h: Option<f64>,
    drift_dph_per_h: Option<f64>,
    noise: Option<&Bound<'py, PyAny>>,
    cyclogram: Option<&Bound<'py, PyAny>>,
    scale_h: f64,
    scale_v: f64,
    rate_hz: f64,
    reduction: &str,
    preaverage_s: f64,
    settle_s: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let geometry = Geometry {
        latitude_deg,
        azimuth_deg,
        scale_h,
        scale_v,
    };
    prediction_of::check_geometry(&geometry).map_err(Error::usage)?;
    let noise = self::noise(
        py,
        noise,
        [
            ("arw_deg_per_sqrt_h", arw_deg_per_sqrt_h),
            ("bias_instability_dph", bias_instability_dph),
            ("rrw_dph_per_sqrt_h", rrw_dph_per_sqrt_h),
            ("drift_dph_per_h", drift_dph_per_h),
        ],
    )?;
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1000.0) {
        return Err(Error::usage("rate_hz: must be within (0, 1000] Hz").into());
    }
    positive(preaverage_s, "preaverage_s")?;
    non_negative(settle_s, "settle_s")?;
    let reduction = choice(
        reduction,
        "reduction",
        &[("mean", Reduction::Mean), ("paper", Reduction::Paper)],
    )?;
    // A carousel cyclogram gets its bound as `predict --cyclogram` gives it (default bins).
    let cyclogram = crate::args::any_cyclogram(cyclogram)?;
    let options = ScheduleOptions {
        rate_hz,
        reduction,
        preaverage_s,
        settle_cut_s: settle_s,
        ..ScheduleOptions::default()
    };
    let (prediction, rotation) = py
        .detach(|| {
            if cyclogram.is_carousel() {
                carousel::predict(&cyclogram, &noise, &geometry, &options)
                    .map(|c| (c.prediction, Some(c.carousel)))
            } else {
                prediction_of::predict(&cyclogram, &noise, &geometry, &options).map(|p| (p, None))
            }
        })
        .map_err(Error::data)?;
    let document = PredictDocument {
        report: PredictReport::new(&cyclogram, &noise, &geometry, &options, &prediction),
        carousel: rotation.as_ref(),
    };
    Ok(crate::errors::to_python(py, &document)?)
}
