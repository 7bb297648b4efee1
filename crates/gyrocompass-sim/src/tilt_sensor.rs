//! The tilt sensor: accelerometers on the turning mount or a two-axis inclinometer on the base,
//! read from the table model's real pose (tilt, level creep, misalignment), with white noise and
//! a turn-on bias per power-on (docs/simulator.md, "Tilt sensor").
//!
//! Off by default (`Model::tilt_sensor` is `None`): a model without it writes the same bytes as
//! before, and its random numbers come from a stream of their own ([`Source::TiltSensor`]), so
//! turning it on changes no other column.
//!
//! - Accelerometers (`kind = "accelerometer"`): one parallel to the gyro's real sensitive axis,
//!   one along the table's horizontal cross axis (90° clockwise of the axis). A static
//!   accelerometer reads the specific force, +g up: along = g·d_z, cross = g·p_z in the level
//!   frame (g = [`STANDARD_GRAVITY_MPS2`]).
//! - Inclinometer (`kind = "inclinometer"`): the elevation angles, below the horizontal, of the
//!   base's x (θ = 0) and y (θ = 90°) axes.
//!
//! Noise: a density n (µg/√Hz or arcsec/√Hz) of white noise, one-sided, so that a row averaged
//! over 1/f s has σ = n·√(f/2) and a dwell mean of T s has σ = n/√(2T).

use gyrocompass_core::tilt::STANDARD_GRAVITY_MPS2;
use gyrocompass_pipeline::source::TiltReading;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::noise::{normal, stream, Source};
use crate::signal::exact_sqrt;

/// Which sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TiltSensorKind {
    /// Accelerometers on the mount: columns `accel_along_mps2`, `accel_cross_mps2`.
    Accelerometer,
    /// An inclinometer on the base: columns `base_tilt_x_deg`, `base_tilt_y_deg`.
    Inclinometer,
}

impl TiltSensorKind {
    /// The name as in a model file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            TiltSensorKind::Accelerometer => "accelerometer",
            TiltSensorKind::Inclinometer => "inclinometer",
        }
    }
}

/// The tilt sensor's model (`[tilt_sensor]` of a model file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TiltSensorModel {
    /// The sensor.
    pub kind: TiltSensorKind,
    /// White noise density of each accelerometer, µg/√Hz.
    pub accel_noise_ug_per_rt_hz: f64,
    /// Turn-on bias of each accelerometer (1σ, a new value each power-on), µg.
    pub accel_bias_ug: f64,
    /// White noise density of each inclinometer axis, arcsec/√Hz.
    pub inclinometer_noise_arcsec_per_rt_hz: f64,
    /// Bias of each inclinometer axis (1σ, a new value each power-on): its calibration, arcsec.
    pub inclinometer_bias_arcsec: f64,
}

impl Default for TiltSensorModel {
    fn default() -> Self {
        tactical_mems(TiltSensorKind::Accelerometer)
    }
}

/// A tactical MEMS accelerometer pair (50 µg/√Hz, 1 mg turn-on bias) or a 1 arcsec-class
/// inclinometer (0.5 arcsec/√Hz, 1 arcsec bias): the tilt sensor of every preset but `fog-nav`.
pub fn tactical_mems(kind: TiltSensorKind) -> TiltSensorModel {
    TiltSensorModel {
        kind,
        accel_noise_ug_per_rt_hz: 50.0,
        accel_bias_ug: 1000.0,
        inclinometer_noise_arcsec_per_rt_hz: 0.5,
        inclinometer_bias_arcsec: 1.0,
    }
}

/// The tilt sensor of preset `preset`: a navigation-grade pair (20 µg/√Hz, 100 µg) beside
/// `fog-nav`, [`tactical_mems`] otherwise.
pub fn for_preset(preset: &str, kind: TiltSensorKind) -> TiltSensorModel {
    let base = tactical_mems(kind);
    if preset == "fog-nav" {
        TiltSensorModel {
            accel_noise_ug_per_rt_hz: 20.0,
            accel_bias_ug: 100.0,
            ..base
        }
    } else {
        base
    }
}

impl TiltSensorModel {
    /// The first field out of range, with the reason.
    pub fn invalid(&self) -> Option<(&'static str, &'static str)> {
        [
            (
                "tilt_sensor.accel_noise_ug_per_rt_hz",
                self.accel_noise_ug_per_rt_hz,
            ),
            ("tilt_sensor.accel_bias_ug", self.accel_bias_ug),
            (
                "tilt_sensor.inclinometer_noise_arcsec_per_rt_hz",
                self.inclinometer_noise_arcsec_per_rt_hz,
            ),
            (
                "tilt_sensor.inclinometer_bias_arcsec",
                self.inclinometer_bias_arcsec,
            ),
        ]
        .into_iter()
        .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        .map(|(name, _)| (name, "must be a finite number >= 0"))
    }

    /// σ of one reading's mean over `seconds` of white noise, in the sensor's unit per
    /// reading (m/s² or degrees).
    pub fn mean_sigma(&self, seconds: f64) -> f64 {
        self.density() / exact_sqrt(2.0 * seconds)
    }

    /// The noise density in m/s²/√Hz or °/√Hz.
    fn density(&self) -> f64 {
        match self.kind {
            TiltSensorKind::Accelerometer => {
                self.accel_noise_ug_per_rt_hz * 1e-6 * STANDARD_GRAVITY_MPS2
            }
            TiltSensorKind::Inclinometer => self.inclinometer_noise_arcsec_per_rt_hz / 3600.0,
        }
    }

    fn bias(&self) -> f64 {
        match self.kind {
            TiltSensorKind::Accelerometer => self.accel_bias_ug * 1e-6 * STANDARD_GRAVITY_MPS2,
            TiltSensorKind::Inclinometer => self.inclinometer_bias_arcsec / 3600.0,
        }
    }
}

/// The sensor of one power-on: its turn-on biases and its noise stream.
#[derive(Debug, Clone)]
pub struct TiltSensor {
    model: TiltSensorModel,
    bias: [f64; 2],
    row_sigma: f64,
    rng: ChaCha8Rng,
}

impl TiltSensor {
    /// The sensor of power-on `power_on` (from 0) under `seed`, rows at `rate_hz`.
    pub fn new(model: &TiltSensorModel, seed: u64, power_on: u32, rate_hz: f64) -> Self {
        let mut rng = stream(seed, power_on, Source::TiltSensor);
        let b = model.bias();
        let bias = [b * normal(&mut rng), b * normal(&mut rng)];
        Self {
            model: *model,
            bias,
            row_sigma: model.density() * exact_sqrt(0.5 * rate_hz),
            rng,
        }
    }

    /// The turn-on biases (m/s² or degrees), for the truth.
    pub fn bias(&self) -> [f64; 2] {
        self.bias
    }

    /// One row's reading: `axis_z` and `cross_z` are the level-frame vertical components of the
    /// real sensitive axis and of the table's horizontal cross axis, `table_z` those of the
    /// base's x and y axes.
    pub fn read(&mut self, axis_z: f64, cross_z: f64, table_z: [f64; 2]) -> TiltReading {
        let noise = |rng: &mut ChaCha8Rng, s: f64| if s > 0.0 { s * normal(rng) } else { 0.0 };
        let n0 = noise(&mut self.rng, self.row_sigma);
        let n1 = noise(&mut self.rng, self.row_sigma);
        match self.model.kind {
            TiltSensorKind::Accelerometer => TiltReading::Accel {
                along_mps2: STANDARD_GRAVITY_MPS2 * axis_z + self.bias[0] + n0,
                cross_mps2: STANDARD_GRAVITY_MPS2 * cross_z + self.bias[1] + n1,
            },
            TiltSensorKind::Inclinometer => TiltReading::Base {
                x_deg: elevation_below_deg(table_z[0]) + self.bias[0] + n0,
                y_deg: elevation_below_deg(table_z[1]) + self.bias[1] + n1,
            },
        }
    }
}

/// The angle below the horizontal of a unit vector with vertical component `z`, degrees.
fn elevation_below_deg(z: f64) -> f64 {
    libm::atan2(-z, exact_sqrt((1.0 - z * z).max(0.0))).to_degrees()
}
