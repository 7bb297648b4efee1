//! The simulation model: every parameter of the Earth, the table, the sensor, the room
//! temperature, the output and the campaign, with its unit in its name.
//!
//! A model is a preset ([`crate::preset`]) with optional overrides from a TOML file whose layout
//! is the one [`Model::to_toml`] prints (`gyrocompass simulate --print-model`). Every section and
//! every field of an override file is optional; a field not given keeps the preset's value; an
//! unknown field is an error naming its line and column.

use serde::{Deserialize, Serialize};

use crate::SimError;

/// The whole model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Model {
    /// Name of the preset the model was built from.
    pub preset: String,
    /// Where the table stands.
    pub site: SiteModel,
    /// The gyro.
    pub sensor: SensorModel,
    /// The indexing table.
    pub table: TableModel,
    /// The sensor's temperature.
    pub temperature: TemperatureModel,
    /// The log's sampling.
    pub output: OutputModel,
    /// How many power-ons, runs and cycles, and the gaps between them.
    pub campaign: CampaignModel,
    /// The tilt sensor whose columns the logs carry (`None`: no tilt columns, the default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_sensor: Option<crate::tilt_sensor::TiltSensorModel>,
}

/// The site: latitude and the true azimuth of the table's zero.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SiteModel {
    /// Geodetic latitude φ, degrees, positive north.
    pub latitude_deg: f64,
    /// True azimuth A of the sensitive axis at U1 (θ = 0), degrees clockwise from true north.
    pub azimuth_deg: f64,
}

/// One first-order Gauss–Markov bias component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussMarkov {
    /// Stationary standard deviation, °/h.
    pub sigma_dph: f64,
    /// Correlation time, s.
    pub tau_s: f64,
}

/// Shape of the fast output ripple.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RippleShape {
    /// ±amplitude, switching every half period (a mode-reversal / polarity-switching artefact).
    Square,
    /// amplitude · sin(2π t / period + phase), phase drawn per power-on.
    Sine,
}

/// The sensor: IEEE Std 1431 style error model of a single-axis rate gyro.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorModel {
    /// Mean turn-on bias U0, °/h.
    pub bias_dph: f64,
    /// Turn-on to turn-on repeatability of the bias (1σ, a new value each power-on), °/h.
    pub bias_turn_on_sigma_dph: f64,
    /// Scale factor with the axis horizontal, k_h.
    pub scale_h: f64,
    /// Scale factor with the axis vertical, k_v.
    pub scale_v: f64,
    /// Turn-on to turn-on repeatability of the scale factor (1σ, relative, common to k_h, k_v).
    pub scale_turn_on_sigma: f64,
    /// Scale asymmetry: k·(1 + a/2) for positive rates, k·(1 − a/2) for negative.
    pub scale_asymmetry: f64,
    /// Quadratic scale nonlinearity: output gains k·c·ω·|ω| with |ω| in °/s, c in 1/(°/s).
    pub scale_quadratic_per_dps: f64,
    /// Angle random walk N (white rate noise), °/√h.
    pub arw_deg_per_rt_h: f64,
    /// Bias instability: the floor of the Allan deviation (°/h) of the flicker component, made
    /// of Gauss–Markov processes spread evenly in log τ over the band below.
    pub bias_instability_dph: f64,
    /// Shortest correlation time of the flicker band, s.
    pub flicker_tau_min_s: f64,
    /// Longest correlation time of the flicker band, s.
    pub flicker_tau_max_s: f64,
    /// Further Gauss–Markov bias components.
    pub gauss_markov: Vec<GaussMarkov>,
    /// Rate random walk K, °/h/√h.
    pub rrw_dph_per_rt_h: f64,
    /// Linear bias drift, °/h per hour since power-on.
    pub drift_dph_per_h: f64,
    /// Bias sensitivity to temperature, °/h per °C from `temperature.reference_c`.
    pub bias_dph_per_c: f64,
    /// Horizontal scale sensitivity to temperature, ppm per °C.
    pub scale_h_ppm_per_c: f64,
    /// Vertical scale sensitivity to temperature, ppm per °C.
    pub scale_v_ppm_per_c: f64,
    /// Bias per g of gravity along the sensitive axis (axis down sees +1 g), °/h/g.
    pub g_along_dph_per_g: f64,
    /// Bias per g of gravity across the sensitive axis, °/h/g.
    pub g_across_dph_per_g: f64,
    /// Misalignment of the sensitive axis towards the horizontal cross axis p (90° clockwise of
    /// the axis), degrees: rotates the azimuth of every horizontal position and makes elevation
    /// moves visible.
    pub misalignment_azimuth_deg: f64,
    /// Misalignment towards the cross axis q (up when the axis is horizontal), degrees: makes
    /// azimuth turns visible and adds Ω sin φ · m to every horizontal dwell.
    pub misalignment_elevation_deg: f64,
    /// Fast output ripple amplitude, °/h.
    pub ripple_amplitude_dph: f64,
    /// Fast output ripple period, s.
    pub ripple_period_s: f64,
    /// Fast output ripple shape.
    pub ripple_shape: RippleShape,
    /// Amplitude of the mount's ringing after a move, as seen by the gyro, °/h.
    pub ring_amplitude_dph: f64,
    /// Ringing frequency, Hz.
    pub ring_frequency_hz: f64,
    /// Ringing decay time constant, s.
    pub ring_decay_s: f64,
}

/// The indexing table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableModel {
    /// Settling time after each move before the dwell starts (rows unlabelled), s.
    pub settle_s: f64,
    /// Time to re-home the table at the start of every cycle (rows unlabelled), s.
    pub rehome_s: f64,
    /// Random jitter of a move's duration (1σ, clamped to the cyclogram's move range), s.
    pub move_jitter_s: f64,
    /// Fraction of a move spent accelerating (and as much decelerating): trapezoidal profile.
    pub accel_fraction: f64,
    /// Random indexing error per dwell, in θ and in elevation (1σ), degrees.
    pub index_random_sigma_deg: f64,
    /// Systematic indexing error per position (1σ, drawn once per table and seed), degrees.
    pub index_systematic_sigma_deg: f64,
    /// Re-homing error per cycle (1σ, common to all positions of the cycle), degrees.
    pub rehome_sigma_deg: f64,
    /// Level error: the U1 (+x) end of the table lowered by this angle, degrees.
    pub tilt_x_deg: f64,
    /// Level error: the θ = 90° (+y) end lowered by this angle, degrees.
    pub tilt_y_deg: f64,
    /// Creep of `tilt_x_deg` with campaign time, degrees per day.
    pub tilt_creep_x_deg_per_day: f64,
    /// Creep of `tilt_y_deg` with campaign time, degrees per day.
    pub tilt_creep_y_deg_per_day: f64,
    /// Counts per revolution of the encoder that a carousel's `table_azimuth_deg` is read from:
    /// the logged θ is a whole number of 360°/counts (0: not quantized). Indexing logs are not
    /// affected.
    pub encoder_counts_per_rev: u64,
    /// Rate ripple of a carousel's rotation, components locked to the revolution (empty: a
    /// perfectly steady rate). Indexing moves are not affected.
    pub rate_ripple: Vec<RateRipple>,
}

/// One component of a carousel's rate ripple: with ψ = start + rate·t the commanded angle, the
/// table turns at rate·(1 + fraction·sin(per_rev·ψ + phase)), so its angle is
/// ψ − (fraction/per_rev)·cos(per_rev·ψ + phase) (radians; docs/simulator.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateRipple {
    /// Amplitude, as a fraction of the table rate.
    pub fraction: f64,
    /// Cycles per revolution (1: once per revolution; 1 to 64).
    pub per_rev: u32,
    /// Phase at ψ = 0, degrees.
    pub phase_deg: f64,
}

/// Largest sum of the rate ripple fractions: the table's angle then stays within 0.05 rad of its
/// commanded angle, where the engine's series for the ripple are exact to the last bit.
pub const MAX_RATE_RIPPLE_FRACTION: f64 = 0.05;

/// Highest harmonic of the rate ripple, cycles per revolution.
pub const MAX_RATE_RIPPLE_PER_REV: u32 = 64;

/// Most encoder counts per revolution (2³², 0.0003″).
pub const MAX_ENCODER_COUNTS_PER_REV: u64 = 1 << 32;

/// The sensor's temperature: room profile plus self-heating.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TemperatureModel {
    /// Mean room temperature, °C.
    pub mean_c: f64,
    /// Temperature at which the bias and scale are the nominal ones, °C.
    pub reference_c: f64,
    /// Amplitude of the daily room cycle, °C.
    pub daily_amplitude_c: f64,
    /// Hour of campaign time at which the daily cycle peaks, h.
    pub daily_peak_h: f64,
    /// Room temperature offset per power-on (1σ), °C.
    pub turn_on_sigma_c: f64,
    /// Self-heating after power-on (final rise), °C.
    pub warmup_c: f64,
    /// Self-heating time constant, s.
    pub warmup_tau_s: f64,
    /// Random room fluctuation, Gauss–Markov 1σ, °C.
    pub random_sigma_c: f64,
    /// Random room fluctuation correlation time, s.
    pub random_tau_s: f64,
}

/// Sampling of the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputModel {
    /// Output rate, Hz (each row is the average of the rate over 1/rate_hz).
    pub rate_hz: f64,
    /// Internal rate at which moves and ringing are integrated, Hz (at least the output rate).
    pub internal_rate_hz: f64,
    /// Quantization step of the output, °/h (0: none).
    pub quantization_dph: f64,
    /// Write integer counts (column `rate_counts`) with this many counts per °/h instead of
    /// `rate_dph` (0: write °/h).
    pub counts_per_dph: f64,
}

/// The campaign: power-ons, runs within a power-on, cycles within a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CampaignModel {
    /// Number of power-ons (series).
    pub power_ons: u32,
    /// Cycles per power-on.
    pub cycles_per_power_on: u32,
    /// Cycles run back to back in one run (the paper ran the cyclogram twice in a row).
    pub cycles_per_run: u32,
    /// Gap from the end of one run to the start of the next in a power-on, s.
    pub run_gap_s: f64,
    /// Gap from the end of one power-on to the start of the next, s.
    pub power_on_gap_s: f64,
    /// Time from power-on to the start of the first cycle (not logged), s.
    pub warmup_s: f64,
}

impl Default for Model {
    fn default() -> Self {
        crate::preset::ideal()
    }
}

impl Default for SiteModel {
    fn default() -> Self {
        crate::preset::ideal().site
    }
}

impl Default for SensorModel {
    fn default() -> Self {
        crate::preset::ideal().sensor
    }
}

impl Default for TableModel {
    fn default() -> Self {
        crate::preset::ideal().table
    }
}

impl Default for TemperatureModel {
    fn default() -> Self {
        crate::preset::ideal().temperature
    }
}

impl Default for OutputModel {
    fn default() -> Self {
        crate::preset::ideal().output
    }
}

impl Default for CampaignModel {
    fn default() -> Self {
        crate::preset::ideal().campaign
    }
}

impl Model {
    /// The model as TOML (the format of a model file).
    pub fn to_toml(&self) -> String {
        // A model is plain data with string keys: serialisation cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Applies the overrides of a model file's text to this model; `origin` names the file in
    /// errors.
    ///
    /// # Errors
    /// [`SimError::ModelParse`] for TOML that does not parse or has an unknown field or a value
    /// of the wrong type (with line and column), [`SimError::ModelInvalid`] for a value out of
    /// range (naming the field).
    pub fn with_overrides(&self, text: &str, origin: &str) -> Result<Model, SimError> {
        // First pass: the text alone against the schema, for positioned errors.
        toml::from_str::<Model>(text).map_err(|e| {
            let (path, message) = gyrocompass_pipeline::cyclogram::toml_error(origin, text, &e);
            SimError::ModelParse { path, message }
        })?;
        let patch: toml::Table = toml::from_str(text).map_err(|e| {
            let (path, message) = gyrocompass_pipeline::cyclogram::toml_error(origin, text, &e);
            SimError::ModelParse { path, message }
        })?;
        let mut base = toml::Table::try_from(self).map_err(|e| SimError::ModelParse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        merge(&mut base, patch);
        let model: Model = toml::Value::Table(base)
            .try_into()
            .map_err(|e: toml::de::Error| SimError::ModelParse {
                path: origin.to_string(),
                message: e.to_string().trim().replace('\n', " "),
            })?;
        model.validate(origin)?;
        Ok(model)
    }

    /// Checks every value's range.
    ///
    /// # Errors
    /// [`SimError::ModelInvalid`] naming the first field out of range.
    pub fn validate(&self, origin: &str) -> Result<(), SimError> {
        let bad = |field: &str, reason: &str| {
            Err(SimError::ModelInvalid {
                path: origin.to_string(),
                field: field.to_string(),
                reason: reason.to_string(),
            })
        };
        let finite = |x: f64| x.is_finite();
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let s = &self.sensor;
        let t = &self.table;
        let temp = &self.temperature;
        let o = &self.output;
        let c = &self.campaign;
        if !(finite(self.site.latitude_deg) && self.site.latitude_deg.abs() < 90.0) {
            return bad("site.latitude_deg", "must be within (-90, 90) degrees");
        }
        if !finite(self.site.azimuth_deg) {
            return bad("site.azimuth_deg", "must be finite");
        }
        for (name, v) in [
            ("sensor.bias_dph", s.bias_dph),
            ("sensor.scale_asymmetry", s.scale_asymmetry),
            ("sensor.scale_quadratic_per_dps", s.scale_quadratic_per_dps),
            ("sensor.drift_dph_per_h", s.drift_dph_per_h),
            ("sensor.bias_dph_per_c", s.bias_dph_per_c),
            ("sensor.scale_h_ppm_per_c", s.scale_h_ppm_per_c),
            ("sensor.scale_v_ppm_per_c", s.scale_v_ppm_per_c),
            ("sensor.g_along_dph_per_g", s.g_along_dph_per_g),
            ("sensor.g_across_dph_per_g", s.g_across_dph_per_g),
            (
                "sensor.misalignment_azimuth_deg",
                s.misalignment_azimuth_deg,
            ),
            (
                "sensor.misalignment_elevation_deg",
                s.misalignment_elevation_deg,
            ),
            ("table.tilt_x_deg", t.tilt_x_deg),
            ("table.tilt_y_deg", t.tilt_y_deg),
            ("table.tilt_creep_x_deg_per_day", t.tilt_creep_x_deg_per_day),
            ("table.tilt_creep_y_deg_per_day", t.tilt_creep_y_deg_per_day),
            ("temperature.mean_c", temp.mean_c),
            ("temperature.reference_c", temp.reference_c),
            ("temperature.daily_peak_h", temp.daily_peak_h),
            ("temperature.warmup_c", temp.warmup_c),
        ] {
            if !finite(v) {
                return bad(name, "must be a finite number");
            }
        }
        for (name, v) in [
            ("sensor.bias_turn_on_sigma_dph", s.bias_turn_on_sigma_dph),
            ("sensor.scale_turn_on_sigma", s.scale_turn_on_sigma),
            ("sensor.arw_deg_per_rt_h", s.arw_deg_per_rt_h),
            ("sensor.bias_instability_dph", s.bias_instability_dph),
            ("sensor.rrw_dph_per_rt_h", s.rrw_dph_per_rt_h),
            ("sensor.ripple_amplitude_dph", s.ripple_amplitude_dph),
            ("sensor.ring_amplitude_dph", s.ring_amplitude_dph),
            ("table.settle_s", t.settle_s),
            ("table.rehome_s", t.rehome_s),
            ("table.move_jitter_s", t.move_jitter_s),
            ("table.index_random_sigma_deg", t.index_random_sigma_deg),
            (
                "table.index_systematic_sigma_deg",
                t.index_systematic_sigma_deg,
            ),
            ("table.rehome_sigma_deg", t.rehome_sigma_deg),
            ("temperature.daily_amplitude_c", temp.daily_amplitude_c),
            ("temperature.turn_on_sigma_c", temp.turn_on_sigma_c),
            ("temperature.random_sigma_c", temp.random_sigma_c),
            ("output.quantization_dph", o.quantization_dph),
            ("output.counts_per_dph", o.counts_per_dph),
            ("campaign.run_gap_s", c.run_gap_s),
            ("campaign.power_on_gap_s", c.power_on_gap_s),
            ("campaign.warmup_s", c.warmup_s),
        ] {
            if !nonneg(v) {
                return bad(name, "must be a finite number >= 0");
            }
        }
        for (name, v) in [
            ("sensor.scale_h", s.scale_h),
            ("sensor.scale_v", s.scale_v),
            ("sensor.ripple_period_s", s.ripple_period_s),
            ("sensor.ring_frequency_hz", s.ring_frequency_hz),
            ("sensor.ring_decay_s", s.ring_decay_s),
            ("temperature.warmup_tau_s", temp.warmup_tau_s),
            ("temperature.random_tau_s", temp.random_tau_s),
        ] {
            if !positive(v) {
                return bad(name, "must be a finite number > 0");
            }
        }
        if !(nonneg(t.accel_fraction) && t.accel_fraction <= 0.5) {
            return bad("table.accel_fraction", "must be within [0, 0.5]");
        }
        if s.bias_instability_dph > 0.0
            && !(s.flicker_tau_min_s >= MIN_CORRELATION_TIME_S
                && s.flicker_tau_max_s.is_finite()
                && s.flicker_tau_max_s >= 2.0 * s.flicker_tau_min_s)
        {
            return bad(
                "sensor.flicker_tau_min_s",
                "needs flicker_tau_min_s >= 5 s and flicker_tau_max_s >= 2 * flicker_tau_min_s",
            );
        }
        for (i, gm) in s.gauss_markov.iter().enumerate() {
            if !nonneg(gm.sigma_dph) {
                return bad(
                    &format!("sensor.gauss_markov[{i}].sigma_dph"),
                    "must be >= 0",
                );
            }
            if !(gm.tau_s.is_finite() && gm.tau_s >= MIN_CORRELATION_TIME_S) {
                return bad(&format!("sensor.gauss_markov[{i}].tau_s"), "must be >= 5 s");
            }
        }
        if !(positive(o.rate_hz) && o.rate_hz <= MAX_RATE_HZ) {
            return bad("output.rate_hz", "must be within (0, 1000] Hz");
        }
        if !(o.internal_rate_hz.is_finite()
            && o.internal_rate_hz >= o.rate_hz
            && o.internal_rate_hz <= 1e6)
        {
            return bad(
                "output.internal_rate_hz",
                "must be at least output.rate_hz and at most 1e6 Hz",
            );
        }
        if t.encoder_counts_per_rev > MAX_ENCODER_COUNTS_PER_REV {
            return bad(
                "table.encoder_counts_per_rev",
                "must be at most 4294967296 (2^32), or 0 for no quantization",
            );
        }
        let mut ripple_sum = 0.0;
        for (i, r) in t.rate_ripple.iter().enumerate() {
            if !(r.fraction.is_finite() && r.phase_deg.is_finite()) {
                return bad(
                    &format!("table.rate_ripple[{i}]"),
                    "fraction and phase_deg must be finite",
                );
            }
            if r.per_rev == 0 || r.per_rev > MAX_RATE_RIPPLE_PER_REV {
                return bad(
                    &format!("table.rate_ripple[{i}].per_rev"),
                    "must be within 1..=64 cycles per revolution",
                );
            }
            ripple_sum += r.fraction.abs();
        }
        if ripple_sum > MAX_RATE_RIPPLE_FRACTION {
            return bad(
                "table.rate_ripple",
                "the fractions' magnitudes must add up to at most 0.05",
            );
        }
        if let Some((field, reason)) = self.tilt_sensor.as_ref().and_then(|t| t.invalid()) {
            return bad(field, reason);
        }
        if c.power_ons == 0 {
            return bad("campaign.power_ons", "must be at least 1");
        }
        if c.cycles_per_power_on == 0 {
            return bad("campaign.cycles_per_power_on", "must be at least 1");
        }
        if c.cycles_per_run == 0 {
            return bad("campaign.cycles_per_run", "must be at least 1");
        }
        Ok(())
    }
}

/// Shortest correlation time of any Gauss–Markov component, s: the slow processes are stepped
/// at 1 s and interpolated, which is exact to a few per cent of the variance only for
/// correlation times of several steps.
pub const MIN_CORRELATION_TIME_S: f64 = 5.0;

/// Highest output rate, Hz (the log contract's upper end, docs/method.md §1).
pub const MAX_RATE_HZ: f64 = 1000.0;

/// Recursive merge of TOML tables: tables merge key by key, everything else is replaced.
fn merge(base: &mut toml::Table, patch: toml::Table) {
    for (key, value) in patch {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(p)) => merge(b, p),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn print_model_round_trips() {
        for name in crate::preset::NAMES {
            let model = crate::preset::by_name(name).unwrap();
            let again = Model::default()
                .with_overrides(&model.to_toml(), "x")
                .unwrap();
            assert_eq!(again, model, "{name}");
        }
    }

    #[test]
    fn override_changes_only_the_given_field() {
        let base = crate::preset::by_name("cvg43-paper").unwrap();
        let m = base
            .with_overrides("[sensor]\narw_deg_per_rt_h = 0.5\n", "m.toml")
            .unwrap();
        assert_eq!(m.sensor.arw_deg_per_rt_h, 0.5);
        let mut expected = base.clone();
        expected.sensor.arw_deg_per_rt_h = 0.5;
        assert_eq!(m, expected);
    }

    #[test]
    fn unknown_field_names_line_and_column() {
        let err = Model::default()
            .with_overrides("[sensor]\nbias_dph = 1.0\narw = 0.1\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("m.toml:3:1: unknown field `arw`"), "{err}");
        assert!(err.contains("unknown field `arw`"), "{err}");
    }

    #[test]
    fn out_of_range_names_the_field() {
        let err = Model::default()
            .with_overrides("[output]\nrate_hz = 5000\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(err, "m.toml: output.rate_hz: must be within (0, 1000] Hz");
    }
}
