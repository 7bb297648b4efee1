//! A noise description of the gyro's rate output, as the error prediction needs it.
//!
//! Every term is a zero-mean random process added to the rate, in °/h:
//!
//! | term | field | covariance of the rate |
//! |---|---|---|
//! | white rate noise (ARW) N | `arw_deg_per_rt_h` | (60 N)² δ(t − t′) with t in s: a T-second mean has σ = 60 N/√T |
//! | flicker (bias instability) B | `bias_instability_dph` | the simulator's bank of Gauss–Markov terms over `flicker_tau_min_s`…`flicker_tau_max_s` whose Allan floor is B·√(2 ln 2/π) |
//! | Gauss–Markov (σ, T) | `gauss_markov[]` | σ² e^(−|t − t′|/T) |
//! | rate random walk K | `rrw_dph_per_rt_h` | K² min(t, t′)/3600 from the start of the cycle |
//! | drift D | `drift_dph_per_h` | a linear drift whose rate has RMS D from cycle to cycle |
//! | rate quantization q | `rate_quantization_dph` | q²/12 per output sample, independent |
//! | angle quantization Q | `quantization_deg` | (IEEE 952 Q) a T-second mean has variance 2 (3600 Q/T)² |
//!
//! A noise file is TOML with these field names (all optional, default 0; the flicker band
//! defaults to 10…10 000 s), or the JSON written by `gyrocompass allan --fit --format json`
//! (its `fit` coefficients: Q, N, B, K and the rate ramp R as the drift).

use std::path::Path;

use gyrocompass_pipeline::text::{cut, escape_controls};
use gyrocompass_sim::Model;
use serde::{Deserialize, Serialize};

use crate::AccuracyError;

/// One first-order Gauss–Markov term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussMarkovTerm {
    /// Stationary standard deviation, °/h.
    pub sigma_dph: f64,
    /// Correlation time, s.
    pub tau_s: f64,
}

/// The noise of the gyro's rate output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseModel {
    /// Angle random walk N, °/√h.
    pub arw_deg_per_rt_h: f64,
    /// Bias instability B (flicker), °/h.
    pub bias_instability_dph: f64,
    /// Shortest correlation time of the flicker band, s.
    pub flicker_tau_min_s: f64,
    /// Longest correlation time of the flicker band, s.
    pub flicker_tau_max_s: f64,
    /// Rate random walk K, °/h/√h.
    pub rrw_dph_per_rt_h: f64,
    /// RMS of a linear drift rate from cycle to cycle, °/h per hour.
    pub drift_dph_per_h: f64,
    /// Further Gauss–Markov terms.
    pub gauss_markov: Vec<GaussMarkovTerm>,
    /// Quantization step of each output sample, °/h.
    pub rate_quantization_dph: f64,
    /// Angle quantization Q (IEEE Std 952), degrees.
    pub quantization_deg: f64,
    /// White noise density of the tilt accelerometers on the mount, µg/√Hz (0: no measured
    /// tilt). With it every horizontal dwell carries the error of its measured elevation,
    /// k_h Ω sin φ · σ_e with σ_e = n/√(2T) (docs/accuracy.md §7); not in the JSON when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub accel_noise_ug_per_rt_hz: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for NoiseModel {
    fn default() -> Self {
        Self {
            arw_deg_per_rt_h: 0.0,
            bias_instability_dph: 0.0,
            flicker_tau_min_s: 10.0,
            flicker_tau_max_s: 10_000.0,
            rrw_dph_per_rt_h: 0.0,
            drift_dph_per_h: 0.0,
            gauss_markov: Vec::new(),
            rate_quantization_dph: 0.0,
            quantization_deg: 0.0,
            accel_noise_ug_per_rt_hz: 0.0,
        }
    }
}

/// The fields of the `allan --fit` JSON that carry the noise coefficients.
#[derive(Debug, Deserialize)]
struct AllanJson {
    fit: Option<AllanFit>,
}

#[derive(Debug, Deserialize)]
struct AllanFit {
    quantization_deg: Coefficient,
    arw_deg_per_sqrt_h: Coefficient,
    bias_instability_dph: Coefficient,
    rrw_dph_per_sqrt_h: Coefficient,
    rate_ramp_dph_per_h: Coefficient,
    tau_min_s: f64,
    tau_max_s: f64,
}

#[derive(Debug, Deserialize)]
struct Coefficient {
    value: f64,
}

impl NoiseModel {
    /// The noise of a simulator model: its white noise, flicker, Gauss–Markov terms, rate
    /// random walk, drift and output quantization, and the bias that the random room temperature
    /// drives (a Gauss–Markov term of σ = |bias_dph_per_c|·σ_T). Deterministic terms (turn-on
    /// values, the warm-up and the daily temperature cycle, table errors) are not noise of one
    /// cycle and are left out.
    pub fn from_sim_model(model: &Model) -> Self {
        let s = &model.sensor;
        let mut gauss_markov: Vec<GaussMarkovTerm> = s
            .gauss_markov
            .iter()
            .map(|g| GaussMarkovTerm {
                sigma_dph: g.sigma_dph,
                tau_s: g.tau_s,
            })
            .collect();
        let temperature_dph = s.bias_dph_per_c.abs() * model.temperature.random_sigma_c;
        if temperature_dph > 0.0 {
            gauss_markov.push(GaussMarkovTerm {
                sigma_dph: temperature_dph,
                tau_s: model.temperature.random_tau_s,
            });
        }
        Self {
            arw_deg_per_rt_h: s.arw_deg_per_rt_h,
            bias_instability_dph: s.bias_instability_dph,
            flicker_tau_min_s: s.flicker_tau_min_s,
            flicker_tau_max_s: s.flicker_tau_max_s,
            rrw_dph_per_rt_h: s.rrw_dph_per_rt_h,
            drift_dph_per_h: s.drift_dph_per_h,
            gauss_markov,
            rate_quantization_dph: if model.output.counts_per_dph > 0.0 {
                1.0 / model.output.counts_per_dph
            } else {
                model.output.quantization_dph
            },
            quantization_deg: 0.0,
            accel_noise_ug_per_rt_hz: model
                .tilt_sensor
                .filter(|t| t.kind == gyrocompass_sim::tilt_sensor::TiltSensorKind::Accelerometer)
                .map_or(0.0, |t| t.accel_noise_ug_per_rt_hz),
        }
    }

    /// Reads a noise file: TOML in this type's layout, or the `allan --fit` JSON.
    ///
    /// # Errors
    /// [`AccuracyError::Io`], [`AccuracyError::Parse`] (with line and column), and
    /// [`AccuracyError::Invalid`] for negative or non-finite values.
    pub fn from_path(path: &Path) -> Result<Self, AccuracyError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| AccuracyError::Io {
            path: name.clone(),
            source,
        })?;
        Self::from_str_named(&text, &name)
    }

    /// Parses noise text; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`NoiseModel::from_path`].
    pub fn from_str_named(text: &str, origin: &str) -> Result<Self, AccuracyError> {
        let parse = |message: String| AccuracyError::Parse {
            path: origin.to_string(),
            message: message.trim().replace('\n', " "),
        };
        let model = if text.trim_start().starts_with('{') {
            let json: AllanJson = serde_json::from_str(text).map_err(|e| {
                // serde_json ends its message with " at line L column C": moved to the front.
                let full = e.to_string();
                let message = full.rsplit_once(" at line ").map_or(&*full, |(m, _)| m);
                AccuracyError::Parse {
                    path: format!("{origin}:{}:{}", e.line(), e.column()),
                    message: cut(&escape_controls(message), 200),
                }
            })?;
            let fit = json.fit.ok_or_else(|| {
                parse("the JSON has no \"fit\" object: write it with `gyrocompass allan --fit --format json`".into())
            })?;
            Self {
                arw_deg_per_rt_h: fit.arw_deg_per_sqrt_h.value,
                bias_instability_dph: fit.bias_instability_dph.value,
                flicker_tau_min_s: fit.tau_min_s.max(1.0),
                flicker_tau_max_s: fit.tau_max_s.max(2.0 * fit.tau_min_s.max(1.0)),
                rrw_dph_per_rt_h: fit.rrw_dph_per_sqrt_h.value,
                drift_dph_per_h: fit.rate_ramp_dph_per_h.value,
                quantization_deg: fit.quantization_deg.value,
                ..Self::default()
            }
        } else {
            toml::from_str(text).map_err(|e| {
                let (path, message) = gyrocompass_pipeline::cyclogram::toml_error(origin, text, &e);
                AccuracyError::Parse { path, message }
            })?
        };
        model.validate().map_err(|e| match e {
            AccuracyError::Invalid { name, reason } => AccuracyError::Invalid {
                name: format!("{origin}: {name}"),
                reason,
            },
            other => other,
        })?;
        Ok(model)
    }

    /// Checks that every value is finite and non-negative and the flicker band is ordered.
    ///
    /// # Errors
    /// [`AccuracyError::Invalid`] naming the field.
    pub fn validate(&self) -> Result<(), AccuracyError> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        for (name, v) in [
            ("arw_deg_per_rt_h", self.arw_deg_per_rt_h),
            ("bias_instability_dph", self.bias_instability_dph),
            ("rrw_dph_per_rt_h", self.rrw_dph_per_rt_h),
            ("drift_dph_per_h", self.drift_dph_per_h),
            ("rate_quantization_dph", self.rate_quantization_dph),
            ("quantization_deg", self.quantization_deg),
            ("accel_noise_ug_per_rt_hz", self.accel_noise_ug_per_rt_hz),
        ] {
            if !ok(v) {
                return Err(AccuracyError::invalid(name, "must be a finite number >= 0"));
            }
        }
        if self.bias_instability_dph > 0.0
            && !(self.flicker_tau_min_s > 0.0
                && self.flicker_tau_max_s.is_finite()
                && self.flicker_tau_max_s >= 2.0 * self.flicker_tau_min_s)
        {
            return Err(AccuracyError::invalid(
                "flicker_tau_min_s",
                "needs 0 < flicker_tau_min_s and flicker_tau_max_s >= 2 * flicker_tau_min_s",
            ));
        }
        for (i, g) in self.gauss_markov.iter().enumerate() {
            if !(ok(g.sigma_dph) && g.tau_s.is_finite() && g.tau_s > 0.0) {
                return Err(AccuracyError::invalid(
                    &format!("gauss_markov[{i}]"),
                    "needs sigma_dph >= 0 and tau_s > 0",
                ));
            }
        }
        Ok(())
    }

    /// Every Gauss–Markov term, the flicker bank (the simulator's own, so that prediction and
    /// simulation share it) followed by the listed terms, with zero terms dropped.
    pub fn gauss_markov_terms(&self) -> Vec<GaussMarkovTerm> {
        let mut terms = Vec::new();
        if self.bias_instability_dph > 0.0 {
            let (taus, sigma) = gyrocompass_sim::noise::flicker_bank(
                self.bias_instability_dph,
                self.flicker_tau_min_s,
                self.flicker_tau_max_s,
            );
            terms.extend(taus.into_iter().map(|tau_s| GaussMarkovTerm {
                sigma_dph: sigma,
                tau_s,
            }));
        }
        terms.extend(self.gauss_markov.iter().filter(|g| g.sigma_dph > 0.0));
        terms
    }

    /// Whether the model has any term at all.
    pub fn is_zero(&self) -> bool {
        self.arw_deg_per_rt_h == 0.0
            && self.bias_instability_dph == 0.0
            && self.rrw_dph_per_rt_h == 0.0
            && self.drift_dph_per_h == 0.0
            && self.rate_quantization_dph == 0.0
            && self.quantization_deg == 0.0
            && self.gauss_markov.iter().all(|g| g.sigma_dph == 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_and_allan_json_parse() {
        let m = NoiseModel::from_str_named(
            "arw_deg_per_rt_h = 0.01\n[[gauss_markov]]\nsigma_dph = 0.1\ntau_s = 600\n",
            "n.toml",
        )
        .unwrap();
        assert_eq!(m.arw_deg_per_rt_h, 0.01);
        assert_eq!(m.gauss_markov[0].tau_s, 600.0);
        let json = r#"{"kind":"adev","fit":{"quantization_deg":{"value":0,"sigma":1},
            "arw_deg_per_sqrt_h":{"value":0.002,"sigma":0},"bias_instability_dph":{"value":0.01,"sigma":0},
            "rrw_dph_per_sqrt_h":{"value":0.0,"sigma":0},"rate_ramp_dph_per_h":{"value":0.0,"sigma":0},
            "tau_min_s":1,"tau_max_s":4000,"n_points":30,"reduced_chi2":1.0}}"#;
        let m = NoiseModel::from_str_named(json, "fit.json").unwrap();
        assert_eq!(m.arw_deg_per_rt_h, 0.002);
        assert_eq!(m.bias_instability_dph, 0.01);
        assert_eq!(m.flicker_tau_max_s, 4000.0);
    }

    #[test]
    fn bad_files_name_the_problem() {
        let e = NoiseModel::from_str_named("arw = 1\n", "n.toml").unwrap_err();
        assert!(e.to_string().contains("unknown field `arw`"), "{e}");
        let e = NoiseModel::from_str_named("arw_deg_per_rt_h = -1\n", "n.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "n.toml: arw_deg_per_rt_h: must be a finite number >= 0"
        );
        let e = NoiseModel::from_str_named("{\"kind\":\"adev\"}", "a.json").unwrap_err();
        assert!(e.to_string().contains("no \"fit\""), "{e}");
    }

    #[test]
    fn sim_preset_noise_keeps_its_terms() {
        let m = NoiseModel::from_sim_model(&gyrocompass_sim::preset::cvg43_paper());
        assert_eq!(m.arw_deg_per_rt_h, 0.002);
        // Two listed Gauss–Markov terms and the temperature-driven one (0.05 °/h/°C × 0.2 °C).
        assert_eq!(m.gauss_markov.len(), 3);
        assert!((m.gauss_markov[2].sigma_dph - 0.01).abs() < 1e-15);
        assert_eq!(m.rate_quantization_dph, 0.01);
    }
}
