//! Calibration files: the scale ratio k = k_h/k_v (paper eq. 11) and the biases and scales found
//! at a known latitude, written by `gyrocompass calibrate` and applied by `process --calibration`
//! (eq. 12).

use std::path::Path;

use serde::{Deserialize, Serialize};

/// Valid range of a scale ratio: anything outside is a unit or sign mistake, not a gyro.
pub const K_RATIO_RANGE: (f64, f64) = (0.1, 10.0);

/// The calibration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// k = k_h / k_v (eq. 11), the mean of the per-cycle ratios.
    pub k_ratio: f64,
    /// σ of the per-cycle ratios.
    #[serde(default)]
    pub k_ratio_std: Option<f64>,
    /// Mean horizontal scale k_h.
    #[serde(default)]
    pub scale_h: Option<f64>,
    /// σ of k_h.
    #[serde(default)]
    pub scale_h_std: Option<f64>,
    /// Mean vertical scale k_v.
    #[serde(default)]
    pub scale_v: Option<f64>,
    /// σ of k_v.
    #[serde(default)]
    pub scale_v_std: Option<f64>,
    /// Mean horizontal bias U0_h, °/h.
    #[serde(default)]
    pub bias_h_dph: Option<f64>,
    /// Mean vertical bias U0_v, °/h.
    #[serde(default)]
    pub bias_v_dph: Option<f64>,
    /// Latitude of the calibration site, degrees.
    pub latitude_deg: f64,
    /// Known azimuth of U1 at the calibration, degrees, if given.
    #[serde(default)]
    pub azimuth_deg: Option<f64>,
    /// Mean measured azimuth minus the known one, degrees (recorded, not applied).
    #[serde(default)]
    pub azimuth_offset_deg: Option<f64>,
    /// Cycles used.
    pub cycles: usize,
    /// The logs it came from.
    #[serde(default)]
    pub inputs: Vec<String>,
    /// When it was made (UTC, RFC 3339).
    #[serde(default)]
    pub created: Option<String>,
    /// The gyrocompass version that made it.
    #[serde(default)]
    pub gyrocompass_version: Option<String>,
}

/// An error in a calibration file.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// Cannot read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// TOML syntax or shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of range.
    #[error("{path}: field {field}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

impl Calibration {
    /// Reads and validates a calibration file.
    pub fn from_path(path: &Path) -> Result<Self, CalibrationError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CalibrationError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &name)
    }

    /// Parses and validates calibration TOML.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, CalibrationError> {
        let cal: Calibration = toml::from_str(text).map_err(|e| {
            let (path, message) = gyrocompass_pipeline::cyclogram::toml_error(origin, text, &e);
            CalibrationError::Parse { path, message }
        })?;
        cal.validate(origin)?;
        Ok(cal)
    }

    /// Checks ranges; the error names the field.
    pub fn validate(&self, origin: &str) -> Result<(), CalibrationError> {
        let bad = |field: &'static str, reason: String| CalibrationError::Invalid {
            path: origin.to_string(),
            field,
            reason,
        };
        let (lo, hi) = K_RATIO_RANGE;
        if !(self.k_ratio.is_finite() && self.k_ratio > lo && self.k_ratio < hi) {
            return Err(bad(
                "k_ratio",
                format!("{} is outside ({lo}, {hi})", self.k_ratio),
            ));
        }
        if !(self.latitude_deg.is_finite() && self.latitude_deg.abs() < 90.0) {
            return Err(bad(
                "latitude_deg",
                format!("{} is outside (-90, 90)", self.latitude_deg),
            ));
        }
        let positive = [
            ("k_ratio_std", self.k_ratio_std),
            ("scale_h", self.scale_h),
            ("scale_h_std", self.scale_h_std),
            ("scale_v", self.scale_v),
            ("scale_v_std", self.scale_v_std),
        ];
        for (field, v) in positive {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(
                        field,
                        format!("{v} must be a finite non-negative number"),
                    ));
                }
            }
        }
        for (field, v) in [
            ("bias_h_dph", self.bias_h_dph),
            ("bias_v_dph", self.bias_v_dph),
            ("azimuth_deg", self.azimuth_deg),
            ("azimuth_offset_deg", self.azimuth_offset_deg),
        ] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(bad(field, "must be finite".into()));
            }
        }
        Ok(())
    }

    /// The file's TOML text.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("a calibration serialises to TOML");
        format!("# gyrocompass calibration: scale ratio k = k_h/k_v (paper eq. 11), applied by\n# `gyrocompass process --calibration FILE` in eq. 12.\n{body}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_ratio_names_the_field() {
        let e =
            Calibration::from_toml_str("k_ratio = -1\nlatitude_deg = 50\ncycles = 3\n", "c.toml")
                .unwrap_err();
        assert_eq!(
            e.to_string(),
            "c.toml: field k_ratio: -1 is outside (0.1, 10)"
        );
        let e = Calibration::from_toml_str("k_ratio = 0.8\ncycles = 3\n", "c.toml").unwrap_err();
        assert!(e.to_string().contains("latitude_deg"), "{e}");
    }

    #[test]
    fn round_trip() {
        let c = Calibration {
            k_ratio: 0.797,
            k_ratio_std: Some(0.058),
            scale_h: Some(1.021),
            scale_h_std: None,
            scale_v: Some(1.28),
            scale_v_std: None,
            bias_h_dph: Some(-38.15),
            bias_v_dph: None,
            latitude_deg: 50.429,
            azimuth_deg: None,
            azimuth_offset_deg: None,
            cycles: 12,
            inputs: vec!["a.csv".into()],
            created: None,
            gyrocompass_version: Some("0.1.0".into()),
        };
        assert_eq!(Calibration::from_toml_str(&c.to_toml(), "x").unwrap(), c);
    }
}
