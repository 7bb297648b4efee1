//! Measured tilt in a cycle: the tilt sensor's dwell means → the table's level frame per dwell
//! → the cycle's observations levelled (`gyrocompass_core::tilt`, docs/method.md §7.1).
//!
//! With accelerometers on the mount the tilt is one fit per cycle over its horizontal dwells
//! (the accelerometer biases fitted beside it: they turn with the mount and cancel between
//! opposite positions as the gyro's bias does); with a base inclinometer every dwell has its
//! own frame from its own means. A cycle whose dwells have no tilt readings is not touched, so a
//! log without tilt columns gives the results it always gave.

use gyrocompass_core::estimate::Observation;
use gyrocompass_core::geometry::Orientation;
use gyrocompass_core::tilt::{
    self, AccelDwell, LevelFrame, TableTilt, VerticalRate, STANDARD_GRAVITY_MPS2,
};
use gyrocompass_core::units::{deg_to_rad, rad_to_deg};
use gyrocompass_core::CoreError;

use crate::cyclogram::Cyclogram;
use crate::dwell::DwellReport;
use crate::source::TiltColumns;

/// The tilt of one cycle as measured (`cycles[].tilt` in the JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CycleTilt {
    /// The sensor: `accel` or `inclinometer`.
    pub source: TiltColumns,
    /// The θ = 0 end lower than level by this, degrees (mean over the dwells for an
    /// inclinometer).
    pub tilt_x_deg: f64,
    /// The θ = 90° end lower than level by this, degrees.
    pub tilt_y_deg: f64,
    /// 1σ of `tilt_x_deg` from the accelerometer fit's residuals, degrees (`None` for an
    /// inclinometer or an exactly determined fit).
    pub tilt_x_sigma_deg: Option<f64>,
    /// 1σ of `tilt_y_deg`, degrees.
    pub tilt_y_sigma_deg: Option<f64>,
    /// Bias of the along accelerometer (with any fixed tip of it), m/s².
    pub accel_bias_along_mps2: Option<f64>,
    /// Bias of the cross accelerometer, m/s².
    pub accel_bias_cross_mps2: Option<f64>,
    /// The vertical Earth rate removed from the horizontal dwells through their level
    /// elevation, °/h.
    pub vertical_rate_dph: f64,
    /// Where it comes from: `latitude` (the known `--latitude`) or `vertical-dwells`.
    pub vertical_rate_from: &'static str,
    /// The cycle's observations in the level frame, in dwell order (not in the JSON).
    #[serde(skip)]
    pub levelled: Vec<Observation>,
    /// The table's frame during each dwell (not in the JSON).
    #[serde(skip)]
    pub frames: Vec<LevelFrame>,
}

/// Why a cycle's tilt could not be used (a warning; the cycle is then solved as level).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TiltError {
    /// Some dwells have tilt readings and others not.
    #[error("dwell {label} has no tilt readings while others of its cycle have")]
    MissingReadings {
        /// The dwell's label.
        label: String,
    },
    /// The sensors differ between dwells.
    #[error("the cycle mixes accelerometer and inclinometer readings")]
    MixedSensors,
    /// The geometry or the readings do not give a tilt.
    #[error("{0}")]
    Core(#[from] CoreError),
}

/// The tilt of a cycle and its observations levelled; `None` when no dwell has tilt readings.
pub fn measure(
    dwells: &[DwellReport],
    nominal: &[Observation],
    cyclogram: &Cyclogram,
    latitude_deg: Option<f64>,
    k_ratio: f64,
) -> Option<Result<CycleTilt, TiltError>> {
    if dwells.iter().all(|d| d.tilt.is_none()) {
        return None;
    }
    Some(measure_present(
        dwells,
        nominal,
        cyclogram,
        latitude_deg,
        k_ratio,
    ))
}

fn measure_present(
    dwells: &[DwellReport],
    nominal: &[Observation],
    cyclogram: &Cyclogram,
    latitude_deg: Option<f64>,
    k_ratio: f64,
) -> Result<CycleTilt, TiltError> {
    let mut means = Vec::with_capacity(dwells.len());
    for d in dwells {
        let t = d.tilt.ok_or_else(|| TiltError::MissingReadings {
            label: d.label.clone(),
        })?;
        means.push(t);
    }
    let accel = means[0].accel_along_mps2.is_some();
    if means.iter().any(|m| m.accel_along_mps2.is_some() != accel) {
        return Err(TiltError::MixedSensors);
    }
    let mut measured_dz: Option<Vec<f64>> = None;
    let (frames, mut report) = if accel {
        let horizontal: Vec<AccelDwell> = dwells
            .iter()
            .zip(&means)
            .filter(|(d, _)| {
                cyclogram.positions()[d.position].axis().orientation() == Orientation::Horizontal
            })
            .map(|(d, m)| AccelDwell {
                theta_rad: deg_to_rad(cyclogram.positions()[d.position].theta_deg),
                along_mps2: m.accel_along_mps2.unwrap_or(f64::NAN),
                cross_mps2: m.accel_cross_mps2.unwrap_or(f64::NAN),
            })
            .collect();
        let fit = tilt::fit_accelerometers(&horizontal, STANDARD_GRAVITY_MPS2)?;
        // 4 unknowns from 2 readings per dwell: the residuals estimate one reading's σ.
        let dof = 2 * fit.dwells as i64 - 4;
        let sigma = (dof > 0)
            .then(|| fit.residual_rms_mps2 * ((2 * fit.dwells) as f64 / dof as f64).sqrt());
        // dX = −cos a da (x = (cos a, 0, −sin a)); Y ≈ −sin b to first order.
        let sd = |var: f64, c: f64| sigma.map(|s| rad_to_deg(s * var.max(0.0).sqrt() / c));
        let f = fit.tilt.frame();
        // Each horizontal dwell's own elevation from its along reading less the fitted bias:
        // the tilt and the dwell's indexing error in elevation, which turns the accelerometer
        // with the gyro.
        measured_dz = Some(
            dwells
                .iter()
                .zip(&means)
                .map(|(d, m)| {
                    let horizontal = cyclogram.positions()[d.position].axis().orientation()
                        == Orientation::Horizontal;
                    match (horizontal, m.accel_along_mps2) {
                        (true, Some(a)) => (a - fit.bias_along_mps2) / STANDARD_GRAVITY_MPS2,
                        _ => f64::NAN,
                    }
                })
                .collect(),
        );
        (
            vec![f; dwells.len()],
            CycleTilt {
                source: TiltColumns::Accel,
                tilt_x_deg: rad_to_deg(fit.tilt.x_rad),
                tilt_y_deg: rad_to_deg(fit.tilt.y_rad),
                tilt_x_sigma_deg: sd(fit.unit_covariance[0][0], fit.tilt.x_rad.cos()),
                tilt_y_sigma_deg: sd(fit.unit_covariance[1][1], fit.tilt.y_rad.cos()),
                accel_bias_along_mps2: Some(fit.bias_along_mps2),
                accel_bias_cross_mps2: Some(fit.bias_cross_mps2),
                vertical_rate_dph: 0.0,
                vertical_rate_from: "",
                levelled: Vec::new(),
                frames: Vec::new(),
            },
        )
    } else {
        // The inclinometer reads the angles below the horizontal of the base's x and y axes:
        // their elevation sines are −sin of them.
        let tilts: Vec<TableTilt> = means
            .iter()
            .map(|m| {
                let sine = |v: Option<f64>| -deg_to_rad(v.unwrap_or(f64::NAN)).sin();
                TableTilt::from_axis_sines(sine(m.base_tilt_x_deg), sine(m.base_tilt_y_deg)).ok_or(
                    CoreError::InvalidParameter {
                        name: "base tilt",
                        reason: "the inclinometer's x and y are not the tilt of a plane",
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        let n = tilts.len() as f64;
        let frames: Vec<LevelFrame> = tilts.iter().map(TableTilt::frame).collect();
        (
            frames,
            CycleTilt {
                source: TiltColumns::Inclinometer,
                tilt_x_deg: rad_to_deg(tilts.iter().map(|t| t.x_rad).sum::<f64>() / n),
                tilt_y_deg: rad_to_deg(tilts.iter().map(|t| t.y_rad).sum::<f64>() / n),
                tilt_x_sigma_deg: None,
                tilt_y_sigma_deg: None,
                accel_bias_along_mps2: None,
                accel_bias_cross_mps2: None,
                vertical_rate_dph: 0.0,
                vertical_rate_from: "",
                levelled: Vec::new(),
                frames: Vec::new(),
            },
        )
    };
    let (vertical, from) = match latitude_deg {
        Some(lat) => (
            VerticalRate::KnownLatitude {
                latitude_rad: deg_to_rad(lat),
            },
            "latitude",
        ),
        None => (VerticalRate::VerticalDwells { k_ratio }, "vertical-dwells"),
    };
    let mut levelled = nominal.to_vec();
    let correction = tilt::level_observations(
        nominal,
        &frames,
        measured_dz.as_deref(),
        vertical,
        &mut levelled,
    )?;
    report.vertical_rate_dph = correction.vertical_rate_dph;
    report.vertical_rate_from = from;
    report.levelled = levelled;
    report.frames = frames;
    Ok(report)
}

/// Writes each dwell's sensing axis in the level frame into its `tilt` block.
pub fn annotate(dwells: &mut [DwellReport], tilt: &CycleTilt, cyclogram: &Cyclogram) {
    for (d, f) in dwells.iter_mut().zip(&tilt.frames) {
        let axis = f.level_axis(&cyclogram.positions()[d.position].axis());
        if let Some(t) = d.tilt.as_mut() {
            t.level_theta_deg = Some(rad_to_deg(axis.theta_rad));
            t.level_elevation_deg = Some(rad_to_deg(axis.elevation_rad));
        }
    }
}
