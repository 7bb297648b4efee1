//! The analytic 1σ of azimuth and latitude of every estimator for a schedule, a site and a
//! noise model, and the Cramér–Rao bound.
//!
//! Every estimator is a smooth function of the dwell values, so to first order its error is
//! a·e with a its gradient at the noise-free dwell values and e the dwell errors, and its
//! variance aᵀ C a with C from [`crate::covariance`]. The gradient is taken by central
//! differences of the estimator itself (the code `process` and Monte Carlo run), which is exact
//! to O(ε²) for these smooth functions. The bound is the GLS covariance at the true g
//! ([`crate::gls`]).

use gyrocompass_core::earth::{site_projection_dph, Site, SiteDeg};
use gyrocompass_core::estimate::Observation;
use gyrocompass_core::geometry::Orientation;
use gyrocompass_pipeline::Cyclogram;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::covariance::dwell_covariance;
use crate::estimators::{self, Angles, Estimator};
use crate::gls::{self, Gls};
use crate::noise::NoiseModel;
use crate::schedule::{Schedule, ScheduleOptions};
use crate::AccuracyError;

/// Where the table stands and the gyro's scale factors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Geometry {
    /// Latitude, degrees.
    pub latitude_deg: f64,
    /// True azimuth of U1, degrees.
    pub azimuth_deg: f64,
    /// Horizontal scale factor k_h.
    pub scale_h: f64,
    /// Vertical scale factor k_v.
    pub scale_v: f64,
}

/// One estimator's prediction (`estimators[]` of the JSON).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimatorPrediction {
    /// Estimator name as in `process`.
    pub name: &'static str,
    /// 1σ of azimuth, degrees (`null` when the estimator cannot run on the schedule).
    pub azimuth_sigma_deg: Option<f64>,
    /// 1σ of azimuth × cos φ, "° sec φ".
    pub azimuth_sigma_secphi_deg: Option<f64>,
    /// 1σ of latitude (eq. 3, κ = 1), degrees.
    pub latitude_sigma_deg: Option<f64>,
    /// Ratio of σ_A to the bound.
    pub azimuth_sigma_over_crlb: Option<f64>,
}

/// The Cramér–Rao bound (`crlb` of the JSON).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bound {
    /// Bias model of the bound's linear model.
    pub bias_model: &'static str,
    /// Lower bound on σ_A, degrees.
    pub azimuth_sigma_deg: f64,
    /// σ_A × cos φ, "° sec φ".
    pub azimuth_sigma_secphi_deg: f64,
    /// Lower bound on σ_φ, degrees (`null` without vertical dwells).
    pub latitude_sigma_deg: Option<f64>,
}

/// The prediction for one schedule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Per estimator.
    pub estimators: Vec<EstimatorPrediction>,
    /// The bound.
    pub crlb: Bound,
    /// 1σ of each dwell value, °/h.
    pub dwell_sigma_dph: Vec<f64>,
    /// Sum of the dwell times, s.
    pub measurement_s: f64,
    /// Length of one cycle including moves and settling, s.
    pub cycle_s: f64,
}

/// The document of `gyrocompass predict --format json` (and of the Python package's
/// `predict`): the inputs beside the prediction.
#[derive(Debug, Clone, Serialize)]
pub struct PredictReport<'a> {
    /// Latitude, degrees.
    pub latitude_deg: f64,
    /// True azimuth of U1, degrees.
    pub azimuth_deg: f64,
    /// Horizontal scale factor k_h.
    pub scale_h: f64,
    /// Vertical scale factor k_v.
    pub scale_v: f64,
    /// The cyclogram's name.
    pub cyclogram: &'a str,
    /// The reduction's name.
    pub reduction: &'static str,
    /// Output sample rate, Hz.
    pub rate_hz: f64,
    /// The noise model.
    pub noise: &'a NoiseModel,
    /// The prediction.
    #[serde(flatten)]
    pub prediction: &'a Prediction,
}

impl<'a> PredictReport<'a> {
    /// The document of `prediction`, made for `cyclogram` with `noise`, `geometry` and `options`.
    pub fn new(
        cyclogram: &'a Cyclogram,
        noise: &'a NoiseModel,
        geometry: &Geometry,
        options: &ScheduleOptions,
        prediction: &'a Prediction,
    ) -> Self {
        Self {
            latitude_deg: geometry.latitude_deg,
            azimuth_deg: geometry.azimuth_deg,
            scale_h: geometry.scale_h,
            scale_v: geometry.scale_v,
            cyclogram: cyclogram.name(),
            reduction: options.reduction.name(),
            rate_hz: options.rate_hz,
            noise,
            prediction,
        }
    }
}

/// Central-difference step on the dwell values, °/h: small against signals of ~10 °/h (O(ε²)
/// truncation ≈ 1e-12 relative) and large against their rounding (1e-15/ε ≈ 1e-10 relative).
const DIFF_STEP_DPH: f64 = 1e-5;

/// Everything an estimator needs about one schedule: the timing, the covariance, the paper
/// roles and the GLS gain.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The schedule.
    pub schedule: Schedule,
    /// Dwell covariance, (°/h)².
    pub covariance: DMatrix<f64>,
    /// Dwell index of each of U1…U6.
    pub roles: [Option<usize>; 6],
    /// The GLS estimator (also the bound's model).
    pub gls: Gls,
}

impl Setup {
    /// The setup of `cyclogram` under `noise`.
    ///
    /// # Errors
    /// [`AccuracyError`] for a bad schedule, a noise model without a white term, or dwells that
    /// do not determine azimuth.
    pub fn new(
        cyclogram: &Cyclogram,
        noise: &NoiseModel,
        options: &ScheduleOptions,
    ) -> Result<Self, AccuracyError> {
        noise.validate()?;
        let schedule = Schedule::new(cyclogram, options)?;
        let covariance = dwell_covariance(noise, &schedule);
        let axes: Vec<_> = schedule.dwells.iter().map(|d| d.axis).collect();
        let times: Vec<f64> = schedule.dwells.iter().map(|d| d.mid_s()).collect();
        let gls = Gls::new(
            &axes,
            &times,
            &covariance,
            gls::default_bias_model(&axes),
            1.0,
        )?;
        Ok(Self {
            schedule,
            covariance,
            roles: estimators::paper_dwells(cyclogram),
            gls,
        })
    }

    /// The setup with the error of a measured tilt added (when `noise` has an accelerometer
    /// noise): every horizontal dwell's levelled value carries the error of its measured
    /// elevation sine, (a dwell mean of the along accelerometer less the fitted bias) times the
    /// vertical Earth rate that the level correction multiplies it by, k_h Ω sin φ. The
    /// accelerometer's noise density n (µg/√Hz) gives σ_e = n·10⁻⁶/√(2T) over a dwell of T s;
    /// the error of the fitted bias is common to every horizontal dwell and cancels as a gyro
    /// bias does. The term is independent between dwells: it is added to the diagonal of C, and
    /// GLS and the bound are built again with it.
    ///
    /// # Errors
    /// As [`Setup::new`].
    pub fn with_tilt_noise(
        mut self,
        noise: &NoiseModel,
        geometry: &Geometry,
    ) -> Result<Self, AccuracyError> {
        let n = noise.accel_noise_ug_per_rt_hz;
        if n <= 0.0 {
            return Ok(self);
        }
        let vertical_dph = geometry.scale_h
            * gyrocompass_core::earth::earth_rate_dph()
            * geometry.latitude_deg.to_radians().sin();
        for (i, d) in self.schedule.dwells.iter().enumerate() {
            if d.axis.orientation() == Orientation::Horizontal {
                let t_s = d.weights.len() as f64 * d.interval_s;
                let sigma = vertical_dph * n * 1e-6 / (2.0 * t_s).sqrt();
                self.covariance[(i, i)] += sigma * sigma;
            }
        }
        let axes: Vec<_> = self.schedule.dwells.iter().map(|d| d.axis).collect();
        let times: Vec<f64> = self.schedule.dwells.iter().map(|d| d.mid_s()).collect();
        self.gls = Gls::new(
            &axes,
            &times,
            &self.covariance,
            gls::default_bias_model(&axes),
            1.0,
        )?;
        Ok(self)
    }

    /// Noise-free observations of the schedule at `geometry` (bias 0).
    pub fn observations(&self, geometry: &Geometry) -> Vec<Observation> {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: geometry.latitude_deg,
            azimuth_deg: geometry.azimuth_deg,
        });
        self.schedule
            .dwells
            .iter()
            .map(|d| {
                let k = if d.axis.orientation() == Orientation::Vertical {
                    geometry.scale_v
                } else {
                    geometry.scale_h
                };
                Observation {
                    axis: d.axis,
                    time_s: d.mid_s(),
                    value_dph: k * site_projection_dph(&site, &d.axis),
                    sigma_dph: None,
                }
            })
            .collect()
    }

    /// Runs an estimator on observations.
    pub fn estimate(&self, kind: Estimator, obs: &[Observation]) -> Option<Angles> {
        estimators::estimate(kind, obs, &self.roles, Some(&self.gls))
    }

    /// 1σ of azimuth and latitude of `kind`, radians, by aᵀ C a.
    pub fn sigmas_rad(&self, kind: Estimator, geometry: &Geometry) -> Option<(f64, Option<f64>)> {
        let obs = self.observations(geometry);
        let center = self.estimate(kind, &obs)?;
        let n = obs.len();
        let mut ga = DVector::<f64>::zeros(n);
        let mut gp = center.latitude_rad.map(|_| DVector::<f64>::zeros(n));
        let mut pert = obs.clone();
        for i in 0..n {
            pert[i].value_dph = obs[i].value_dph + DIFF_STEP_DPH;
            let plus = self.estimate(kind, &pert)?;
            pert[i].value_dph = obs[i].value_dph - DIFF_STEP_DPH;
            let minus = self.estimate(kind, &pert)?;
            pert[i].value_dph = obs[i].value_dph;
            ga[i] = estimators::azimuth_error_rad(plus.azimuth_rad, minus.azimuth_rad)
                / (2.0 * DIFF_STEP_DPH);
            if let (Some(g), Some(p), Some(m)) =
                (gp.as_mut(), plus.latitude_rad, minus.latitude_rad)
            {
                g[i] = (p - m) / (2.0 * DIFF_STEP_DPH);
            }
        }
        let quad = |a: &DVector<f64>| {
            (a.transpose() * &self.covariance * a)[(0, 0)]
                .max(0.0)
                .sqrt()
        };
        Some((quad(&ga), gp.as_ref().map(quad)))
    }

    /// The Cramér–Rao bound at `geometry`, radians.
    pub fn bound_rad(&self, geometry: &Geometry) -> (f64, Option<f64>) {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: geometry.latitude_deg,
            azimuth_deg: geometry.azimuth_deg,
        });
        let e = site
            .earth_rate_table_rad_s()
            .map(gyrocompass_core::units::rad_per_s_to_dph);
        let g = [
            geometry.scale_h * e[0],
            geometry.scale_h * e[1],
            geometry.scale_v * e[2],
        ];
        let s = self.gls.angles_at(&g);
        (s.azimuth_sigma_rad, s.latitude_sigma_rad)
    }
}

/// Predicts every estimator's σ and the bound for `cyclogram`.
///
/// # Errors
/// As [`Setup::new`]; [`AccuracyError::Invalid`] for a non-finite geometry or non-positive
/// scale factors.
pub fn predict(
    cyclogram: &Cyclogram,
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &ScheduleOptions,
) -> Result<Prediction, AccuracyError> {
    check_geometry(geometry)?;
    let setup = Setup::new(cyclogram, noise, options)?.with_tilt_noise(noise, geometry)?;
    Ok(setup.prediction(geometry))
}

/// Checks a geometry for finite values, |φ| < 90° and positive scales.
///
/// # Errors
/// [`AccuracyError::Invalid`] naming the value.
pub fn check_geometry(geometry: &Geometry) -> Result<(), AccuracyError> {
    if !(geometry.latitude_deg.is_finite() && geometry.latitude_deg.abs() < 90.0) {
        return Err(AccuracyError::invalid(
            "latitude",
            "must be finite and strictly between -90 and 90 degrees (azimuth is undefined at a pole)",
        ));
    }
    if !geometry.azimuth_deg.is_finite() {
        return Err(AccuracyError::invalid("azimuth", "must be finite"));
    }
    for (name, v) in [("scale-h", geometry.scale_h), ("scale-v", geometry.scale_v)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(AccuracyError::invalid(name, "must be a positive number"));
        }
    }
    Ok(())
}

impl Setup {
    /// The prediction at `geometry`.
    pub fn prediction(&self, geometry: &Geometry) -> Prediction {
        let cos_phi = geometry.latitude_deg.to_radians().cos();
        let (ba, bp) = self.bound_rad(geometry);
        let estimators = Estimator::ALL
            .into_iter()
            .map(|kind| {
                let s = self.sigmas_rad(kind, geometry);
                let a = s.map(|s| s.0.to_degrees());
                EstimatorPrediction {
                    name: kind.name(),
                    azimuth_sigma_deg: a,
                    azimuth_sigma_secphi_deg: a.map(|a| a * cos_phi),
                    latitude_sigma_deg: s.and_then(|s| s.1).map(f64::to_degrees),
                    azimuth_sigma_over_crlb: s.map(|s| s.0 / ba),
                }
            })
            .collect();
        Prediction {
            estimators,
            crlb: Bound {
                bias_model: self.gls.bias_model.name(),
                azimuth_sigma_deg: ba.to_degrees(),
                azimuth_sigma_secphi_deg: ba.to_degrees() * cos_phi,
                latitude_sigma_deg: bp.map(f64::to_degrees),
            },
            dwell_sigma_dph: self
                .covariance
                .diagonal()
                .iter()
                .map(|v| v.sqrt())
                .collect(),
            measurement_s: self.schedule.measurement_s,
            cycle_s: self.schedule.cycle_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocompass_core::earth::earth_rate_dph;

    fn geometry(latitude_deg: f64, azimuth_deg: f64) -> Geometry {
        Geometry {
            latitude_deg,
            azimuth_deg,
            scale_h: 1.0,
            scale_v: 1.0,
        }
    }

    /// Four 300 s horizontal dwells at 0, 90, 180, 270°.
    fn four_positions() -> Cyclogram {
        Cyclogram::from_toml_str(
            "dwell_s = 300\nsequence = [\"U1\", \"U2\", \"U3\", \"U4\"]\n[positions]\nU1 = { theta_deg = 0 }\nU2 = { theta_deg = 90 }\nU3 = { theta_deg = 180 }\nU4 = { theta_deg = 270 }\n",
            "four",
        )
        .unwrap()
    }

    /// σ_A of the four-position closed form, σ_d/(√2 k_h Ω cos φ) (docs/method.md §6.4), degrees.
    fn four_position_sigma_deg(sigma_d: f64, scale_h: f64, latitude_deg: f64) -> f64 {
        (sigma_d / (2f64.sqrt() * scale_h * earth_rate_dph() * latitude_deg.to_radians().cos()))
            .to_degrees()
    }

    /// Central differences of smooth functions against the closed forms.
    const CLOSED_FORM: f64 = 1e-7;

    #[test]
    fn white_noise_paper_estimator_is_domain_closed_form() {
        let n = 0.004;
        let noise = NoiseModel {
            arw_deg_per_rt_h: n,
            ..NoiseModel::default()
        };
        for (lat, az) in [(50.429, 18.887), (-20.0, 200.0), (70.0, 91.0)] {
            let p = predict(
                &Cyclogram::paper(),
                &noise,
                &geometry(lat, az),
                &ScheduleOptions::default(),
            )
            .unwrap();
            let sigma_d = 60.0 * n / 120f64.sqrt();
            let omega = earth_rate_dph();
            let phi = lat.to_radians();
            let sa = (sigma_d / (2f64.sqrt() * omega * phi.cos())).to_degrees();
            let sp = (sigma_d / (2f64.sqrt() * omega)).to_degrees();
            let paper = &p.estimators[0];
            assert_eq!(paper.name, "paper");
            assert!((paper.azimuth_sigma_deg.unwrap() / sa - 1.0).abs() < CLOSED_FORM);
            assert!((paper.latitude_sigma_deg.unwrap() / sp - 1.0).abs() < CLOSED_FORM);
            // GLS attains the bound; the bound is below the 4-position closed form because of
            // the repeats of U1.
            let gls = &p.estimators[5];
            assert!((gls.azimuth_sigma_deg.unwrap() / p.crlb.azimuth_sigma_deg - 1.0).abs() < 1e-6);
            assert!(p.crlb.azimuth_sigma_deg <= sa * (1.0 + 1e-9));
        }
    }

    #[test]
    fn a_measured_tilt_adds_its_elevation_error_to_each_horizontal_dwell() {
        // Hand computation: four 300 s dwells, N = 0.01 °/√h, an accelerometer of
        // n = 50 000 µg/√Hz (large, to see it): each dwell's elevation sine has σ = n·1e-6/√600
        // and its value k_h Ω sin φ times that more, independently; the four-position σ_A is
        // then the closed form with σ_d² = (60 N/√T)² + (k_h Ω sin φ σ_e)².
        let c = four_positions();
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.01,
            accel_noise_ug_per_rt_hz: 50_000.0,
            ..NoiseModel::default()
        };
        let g = Geometry {
            scale_h: 1.02,
            ..geometry(35.0, 123.0)
        };
        let p = predict(&c, &noise, &g, &ScheduleOptions::default()).unwrap();
        let sigma_gyro = 60.0 * 0.01 / 300f64.sqrt();
        let sigma_e = 50_000.0 * 1e-6 / 600f64.sqrt();
        let sigma_tilt = 1.02 * earth_rate_dph() * 35f64.to_radians().sin() * sigma_e;
        let sigma_d = sigma_gyro.hypot(sigma_tilt);
        let sa = four_position_sigma_deg(sigma_d, 1.02, 35.0);
        assert!((p.crlb.azimuth_sigma_deg / sa - 1.0).abs() < 1e-9);
        assert!(sigma_tilt > 0.3 * sigma_gyro, "the case must show the term");
    }

    #[test]
    fn four_positions_bound_is_the_closed_form() {
        let c = four_positions();
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.01,
            ..NoiseModel::default()
        };
        let g = Geometry {
            scale_h: 1.02,
            ..geometry(35.0, 123.0)
        };
        let p = predict(&c, &noise, &g, &ScheduleOptions::default()).unwrap();
        let sigma_d = 60.0 * 0.01 / 300f64.sqrt();
        let sa = four_position_sigma_deg(sigma_d, 1.02, 35.0);
        assert!((p.crlb.azimuth_sigma_deg / sa - 1.0).abs() < 1e-9);
        assert!(p.crlb.latitude_sigma_deg.is_none());
    }
}
