//! The truth file (`truth.json`) written beside every simulated campaign.
//!
//! Field names are a contract: `azimuth_deg`, `latitude_deg`, `k_ratio`, `seed`,
//! `preset`, `power_ons[]` {`bias_dph`, `scale_h`, `scale_v`, `files`}, `dwells[]` {`label`,
//! `start_s`, `end_s`, `true_rate_dph`, `true_bias_dph`}; the others are additions.

use gyrocompass_pipeline::Cyclogram;
use serde::{Deserialize, Serialize};

use crate::model::Model;

/// What the simulation really did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// The preset the model came from.
    pub preset: String,
    /// The seed.
    pub seed: u64,
    /// True azimuth of the U1 axis, degrees clockwise from true north.
    pub azimuth_deg: f64,
    /// Site latitude, degrees.
    pub latitude_deg: f64,
    /// Nominal scale ratio k_h/k_v.
    pub k_ratio: f64,
    /// Nominal horizontal scale factor.
    pub scale_h: f64,
    /// Nominal vertical scale factor.
    pub scale_v: f64,
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// The cyclogram's name.
    pub cyclogram: String,
    /// The effective model, every parameter.
    pub model: Model,
    /// Per power-on values.
    pub power_ons: Vec<PowerOnTruth>,
    /// Per dwell values, in time order.
    pub dwells: Vec<DwellTruth>,
    /// A carousel cyclogram's rotation (rate, start, revolutions, label); absent for an
    /// indexing table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<gyrocompass_pipeline::cyclogram::Rotation>,
    /// Per carousel cycle, its rotation, in time order (absent for an indexing table).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rotations: Vec<RotationTruth>,
}

/// One carousel cycle's rotation. With θ the encoder's reading (the logged
/// `table_azimuth_deg`, before quantization), the real sensing axis in the level frame is
/// `axis_level[0] + axis_level[1]·cos θ + axis_level[2]·sin θ` and the Earth rate on it
/// `earth_rate_dph[0] + earth_rate_dph[1]·cos θ + earth_rate_dph[2]·sin θ`; the gyro also
/// senses −`table_rate_coupling`·θ̇ of the table's own rate.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RotationTruth {
    /// Power-on, from 1.
    pub power_on: u32,
    /// Cycle within the power-on, from 1.
    pub cycle: u32,
    /// Run within the power-on, from 1.
    pub run: u32,
    /// The rows' `position` label.
    pub label: String,
    /// Table rate, °/s.
    pub rate_dps: f64,
    /// Encoder θ at the start of the rotation (the start of its first row), degrees.
    pub start_deg: f64,
    /// Whole turns.
    pub revolutions: u32,
    /// Time stamp of the rotation's first row, s.
    pub start_s: f64,
    /// Time stamp of its last row, s.
    pub end_s: f64,
    /// Number of rows.
    pub n: u64,
    /// True azimuth of the encoder's zero (θ = 0), degrees clockwise from north.
    pub azimuth_deg: f64,
    /// Site latitude, degrees.
    pub latitude_deg: f64,
    /// The real axis' offset from the encoder reading in this cycle (re-homing error), degrees.
    pub rehome_deg: f64,
    /// Azimuth of the encoder's zero as the first harmonic of the Earth rate on the real axis
    /// gives it, atan2(−earth_rate_dph[2], earth_rate_dph[1]), degrees in [0, 360): what a
    /// perfect carousel estimator returns (the table's tilt, misalignment and re-homing error
    /// included).
    pub effective_azimuth_deg: f64,
    /// The Earth rate on the real axis as constant, cos θ and sin θ coefficients, °/h.
    pub earth_rate_dph: [f64; 3],
    /// The real axis in the level frame (x at the azimuth of the encoder's zero, y 90° clockwise
    /// of it, z up) as constant, cos θ and sin θ vectors, at mid-rotation.
    pub axis_level: [[f64; 3]; 3],
    /// The fraction of the table's own rate θ̇ about its axis that the sensing axis sees (its
    /// misalignment out of the table's plane): the gyro reads −coupling·θ̇.
    pub table_rate_coupling: f64,
    /// The table's tilt at mid-rotation (the θ = 0 and θ = 90° ends lowered by), degrees.
    pub tilt_deg: [f64; 2],
    /// True bias at the middle row (all bias terms, gravity sensitivity included), °/h.
    pub true_bias_dph: f64,
    /// Mean of the true bias over the rotation, °/h.
    pub mean_bias_dph: f64,
    /// Scale factor at the middle row.
    pub scale: f64,
    /// The table's own rate as the gyro outputs it at the nominal rate, −k·coupling·θ̇, °/h.
    pub table_rate_dph: f64,
    /// Mean over the rotation of the output without white noise, ripple, ringing and
    /// quantization, °/h.
    pub expected_mean_dph: f64,
    /// Mean sensor temperature, °C.
    pub temperature_c: f64,
}

/// One power-on (series).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PowerOnTruth {
    /// Number, from 1.
    pub index: u32,
    /// The `run` column value of this power-on in a single-file log.
    pub run: String,
    /// Campaign time of the power-on, s.
    pub start_s: f64,
    /// Campaign time after the last row, s.
    pub end_s: f64,
    /// Turn-on bias U0 (vertical dwells see it with no g-sensitivity), °/h.
    pub bias_dph: f64,
    /// Turn-on bias of horizontal dwells (U0 plus gravity across the axis), °/h.
    pub bias_h_dph: f64,
    /// Turn-on bias of vertical dwells (the mean of up and down), °/h.
    pub bias_v_dph: f64,
    /// Horizontal scale factor at the reference temperature.
    pub scale_h: f64,
    /// Vertical scale factor at the reference temperature.
    pub scale_v: f64,
    /// k_h/k_v.
    pub k_ratio: f64,
    /// Room temperature offset of this power-on, °C.
    pub temperature_offset_c: f64,
    /// The log files that hold this power-on (relative to the truth file).
    pub files: Vec<String>,
}

/// One dwell.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DwellTruth {
    /// Power-on, from 1.
    pub power_on: u32,
    /// Cycle within the power-on, from 1.
    pub cycle: u32,
    /// Run within the power-on, from 1.
    pub run: u32,
    /// Step within the cycle, from 1.
    pub step: u32,
    /// The position's label.
    pub label: String,
    /// Whether the step repeats an earlier position of the cycle.
    pub repeat: bool,
    /// Nominal table angle θ, degrees.
    pub theta_deg: f64,
    /// Nominal elevation, degrees.
    pub elevation_deg: f64,
    /// Table angle with the indexing and re-homing errors, degrees.
    pub actual_theta_deg: f64,
    /// Elevation with the indexing error, degrees.
    pub actual_elevation_deg: f64,
    /// Time stamp of the dwell's first row, s.
    pub start_s: f64,
    /// Time stamp of the dwell's last row, s.
    pub end_s: f64,
    /// Number of rows.
    pub n: u64,
    /// True Earth-rate projection on the real (misaligned, tilted, mis-indexed) axis, °/h.
    pub true_rate_dph: f64,
    /// Earth-rate projection on the nominal axis, °/h.
    pub nominal_rate_dph: f64,
    /// True bias at mid-dwell (all bias terms, with gravity sensitivity), °/h.
    pub true_bias_dph: f64,
    /// Mean of the true bias over the dwell, °/h.
    pub mean_bias_dph: f64,
    /// Scale factor at mid-dwell.
    pub scale: f64,
    /// Mean over the dwell of the output without white noise, ripple, ringing and
    /// quantization, °/h: what a perfect reduction would return.
    pub expected_value_dph: f64,
    /// Mean sensor temperature, °C.
    pub temperature_c: f64,
    /// The real sensing axis in the level frame at mid-dwell (x at the azimuth of U1, y 90°
    /// clockwise of it, z up), written only when the model has a tilt sensor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level_axis: Option<[f64; 3]>,
    /// The same axis in North–East–Up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level_axis_neu: Option<[f64; 3]>,
    /// The table's tilt at mid-dwell (the θ = 0 and θ = 90° ends lowered by), degrees; only with
    /// a tilt sensor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_deg: Option<[f64; 2]>,
}

impl Truth {
    /// An empty truth for `model` with `seed` and `cyclogram`.
    pub fn new(model: &Model, seed: u64, cyclogram: &Cyclogram) -> Self {
        Self {
            preset: model.preset.clone(),
            seed,
            azimuth_deg: gyrocompass_core::math::wrap_360_deg(model.site.azimuth_deg),
            latitude_deg: model.site.latitude_deg,
            k_ratio: model.sensor.scale_h / model.sensor.scale_v,
            scale_h: model.sensor.scale_h,
            scale_v: model.sensor.scale_v,
            rate_hz: model.output.rate_hz,
            cyclogram: cyclogram.name().to_string(),
            model: model.clone(),
            power_ons: Vec::new(),
            dwells: Vec::new(),
            rotation: cyclogram.rotation().cloned(),
            rotations: Vec::new(),
        }
    }
}
