//! Samples and what is known about their source: the [`Sample`] a reader or a device delivers,
//! the options and the layout of a log, and the rows skipped in lenient mode.

use std::collections::BTreeMap;

use gyrocompass_core::units::RateUnit;

use crate::error::{InputError, InputErrorKind};

/// The column names of the log contract (`docs/log-format.md`), in one place for the reader, the
/// simulator's writer and the live journal.
pub mod columns {
    /// Sample time, s (or `--time-unit`).
    pub const TIME_S: &str = "time_s";
    /// Gyro output, °/h.
    pub const RATE_DPH: &str = "rate_dph";
    /// Gyro output, °/s.
    pub const RATE_DPS: &str = "rate_dps";
    /// Gyro output, rad/s.
    pub const RATE_RADPS: &str = "rate_radps";
    /// Dwell label, empty while the table moves or settles.
    pub const POSITION: &str = "position";
    /// Indexer reading of θ, degrees.
    pub const TABLE_AZIMUTH_DEG: &str = "table_azimuth_deg";
    /// Indexer elevation, degrees.
    pub const TABLE_ELEVATION_DEG: &str = "table_elevation_deg";
    /// Power-on identifier.
    pub const RUN: &str = "run";
    /// Sensor temperature, °C.
    pub const TEMPERATURE_C: &str = "temperature_c";
    /// Accelerometer along the sensitive axis, on the turning mount, m/s².
    pub const ACCEL_ALONG_MPS2: &str = "accel_along_mps2";
    /// Accelerometer horizontal and 90° clockwise of the sensitive axis, on the mount, m/s².
    pub const ACCEL_CROSS_MPS2: &str = "accel_cross_mps2";
    /// Inclinometer on the table base, towards θ = 0 (positive: that end lower), degrees.
    pub const BASE_TILT_X_DEG: &str = "base_tilt_x_deg";
    /// Inclinometer on the table base, towards θ = 90° (positive: that end lower), degrees.
    pub const BASE_TILT_Y_DEG: &str = "base_tilt_y_deg";
}

/// A tilt sensor's reading on one row (docs/log-format.md, "Measured tilt").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TiltReading {
    /// Accelerometers on the turning mount (`accel_along_mps2`, `accel_cross_mps2`).
    Accel {
        /// Along the sensitive axis, m/s² (+g with the axis up).
        along_mps2: f64,
        /// Horizontal, 90° clockwise of the sensitive axis, m/s².
        cross_mps2: f64,
    },
    /// A two-axis inclinometer on the base (`base_tilt_x_deg`, `base_tilt_y_deg`).
    Base {
        /// The θ = 0 end lower than level by this, degrees.
        x_deg: f64,
        /// The θ = 90° end lower than level by this, degrees.
        y_deg: f64,
    },
}

/// Which tilt sensor a log carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TiltColumns {
    /// `accel_along_mps2`, `accel_cross_mps2`.
    Accel,
    /// `base_tilt_x_deg`, `base_tilt_y_deg`.
    Inclinometer,
}

/// How to read a log's columns.
#[derive(Debug, Clone, PartialEq)]
pub struct LogOptions {
    /// Field delimiter (`b','` by default).
    pub delimiter: u8,
    /// Name of the time column (`time_s`).
    pub time_column: String,
    /// Name of the rate column; `None` = whichever of `rate_dph`, `rate_dps`, `rate_radps` exists.
    pub rate_column: Option<String>,
    /// Unit of the rate column; `None` = from the column's suffix.
    pub rate_unit: Option<RateUnit>,
    /// Factor applied to the rate column before the unit (raw counts → unit).
    pub rate_scale: f64,
    /// Unit of the time column (`--time-unit`); times are converted to seconds on reading.
    pub time_unit: TimeUnit,
    /// Turn row errors into counted skips instead of failing.
    pub lenient: bool,
}

/// Unit of the time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    /// Seconds (the default, as `time_s` says).
    #[default]
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds.
    Ns,
}

impl TimeUnit {
    /// Seconds per unit.
    pub fn seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }

    /// The unit's command-line name.
    pub fn name(self) -> &'static str {
        match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        }
    }
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            delimiter: b',',
            time_column: columns::TIME_S.to_string(),
            rate_column: None,
            rate_unit: None,
            rate_scale: 1.0,
            time_unit: TimeUnit::S,
            lenient: false,
        }
    }
}

/// One row of a log.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// 1-based line number in the file.
    pub line: u64,
    /// Time, s.
    pub time_s: f64,
    /// Rate, °/h (after `rate_scale` and unit conversion).
    pub rate_dph: f64,
    /// Index of the position label among the known labels (`None`: empty, the table moves).
    pub position: Option<usize>,
    /// Indexer reading θ, degrees.
    pub table_azimuth_deg: Option<f64>,
    /// Indexer elevation, degrees.
    pub table_elevation_deg: Option<f64>,
    /// Index of the run identifier in [`SampleSource::runs`].
    pub run: Option<usize>,
    /// Temperature, °C.
    pub temperature_c: Option<f64>,
    /// Tilt sensor reading, if the log has tilt columns.
    pub tilt: Option<TiltReading>,
}

/// Rows that were skipped in lenient mode, by reason, with the first few messages.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SkipLog {
    /// Number of rows skipped.
    pub count: u64,
    /// Count per reason.
    pub reasons: BTreeMap<String, u64>,
    /// The first messages, `file:line:column: message`.
    pub first: Vec<String>,
}

/// How many skipped-row messages are kept verbatim.
pub const SKIP_MESSAGES_KEPT: usize = 10;

impl SkipLog {
    /// Records a skipped row.
    pub fn record(&mut self, err: &InputError) {
        self.count += 1;
        *self
            .reasons
            .entry(reason_name(err.kind()).to_string())
            .or_default() += 1;
        if self.first.len() < SKIP_MESSAGES_KEPT {
            self.first.push(err.to_string());
        }
    }

    /// Merges another log into this one.
    pub fn merge(&mut self, other: &SkipLog) {
        self.count += other.count;
        for (k, v) in &other.reasons {
            *self.reasons.entry(k.clone()).or_default() += v;
        }
        for m in &other.first {
            if self.first.len() < SKIP_MESSAGES_KEPT {
                self.first.push(m.clone());
            }
        }
    }
}

fn reason_name(kind: &InputErrorKind) -> &'static str {
    match kind {
        InputErrorKind::EmptyField(_) => "empty field",
        InputErrorKind::NotANumber { .. } => "not a number",
        InputErrorKind::NonFinite(_) => "NaN or infinite",
        InputErrorKind::DuplicateTime { .. } => "duplicate time",
        InputErrorKind::TimeNotIncreasing { .. } => "time not increasing",
        InputErrorKind::UnknownLabel { .. } => "unknown label",
        InputErrorKind::Csv(_) => "malformed CSV",
        _ => "other",
    }
}

/// What the header told about the log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LogLayout {
    /// The time column's name.
    pub time_column: String,
    /// The rate column's name.
    pub rate_column: String,
    /// The rate column's unit.
    pub rate_unit: String,
    /// Whether there is a `position` column.
    pub has_position: bool,
    /// Whether there are table-angle columns.
    pub has_table_angles: bool,
    /// Whether there is a `run` column.
    pub has_run: bool,
    /// Whether there is a `temperature_c` column.
    pub has_temperature: bool,
    /// The tilt sensor's columns, if any (not in the JSON without them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_columns: Option<TiltColumns>,
    /// Header columns that are not used.
    pub ignored_columns: Vec<String>,
}

impl LogLayout {
    /// The layout of a source of labelled samples in °/h and nothing else (`time_s`,
    /// `rate_dph`, `position`): a simulator's rows or a device that knows its table position.
    pub fn labelled() -> Self {
        Self {
            time_column: columns::TIME_S.into(),
            rate_column: columns::RATE_DPH.into(),
            rate_unit: "dph".into(),
            has_position: true,
            has_table_angles: false,
            has_run: false,
            has_temperature: false,
            tilt_columns: None,
            ignored_columns: Vec::new(),
        }
    }
}

/// A run of consecutive samples that differ only in time, rate, line and temperature: the first
/// ([`SampleRun::head`]) as any sample, the others of the same position label and run, without
/// table angles or tilt readings, each later than the one before (what a log's rows between two
/// label changes are). A source hands its samples over in such runs ([`SampleSource::next_run`])
/// so that the session appends them to a dwell as slices instead of one [`Sample`] at a time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleRun {
    /// The first sample, with every field.
    pub head: Sample,
    /// Times of all the samples, the head's first, s.
    pub times_s: Vec<f64>,
    /// Rates of all the samples, °/h.
    pub rates_dph: Vec<f64>,
    /// Lines (positions) of all the samples.
    pub lines: Vec<u64>,
    /// Temperatures of all the samples, °C, NaN where a sample has none; empty when the source
    /// has no temperatures (else as long as the run).
    pub temperatures_c: Vec<f64>,
}

impl SampleRun {
    /// Empties the run, keeping its room.
    pub fn clear(&mut self) {
        self.times_s.clear();
        self.rates_dph.clear();
        self.lines.clear();
        self.temperatures_c.clear();
    }

    /// Starts the run at `head`; `temperatures`: whether the run's samples may have a
    /// temperature (then [`SampleRun::temperatures_c`] is kept for each).
    pub fn start(&mut self, head: Sample, temperatures: bool) {
        self.clear();
        self.times_s.push(head.time_s);
        self.rates_dph.push(head.rate_dph);
        self.lines.push(head.line);
        if temperatures || head.temperature_c.is_some() {
            self.temperatures_c
                .push(head.temperature_c.unwrap_or(f64::NAN));
        }
        self.head = head;
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times_s.len()
    }

    /// Whether the run has no sample.
    pub fn is_empty(&self) -> bool {
        self.times_s.is_empty()
    }

    /// The temperature of sample `i`, if it has one.
    #[inline]
    pub fn temperature_c(&self, i: usize) -> Option<f64> {
        self.temperatures_c.get(i).copied().filter(|t| !t.is_nan())
    }

    /// Sample `i` (0: the head) with all its fields.
    pub fn sample(&self, i: usize) -> Sample {
        if i == 0 {
            return self.head;
        }
        Sample {
            line: self.lines[i],
            time_s: self.times_s[i],
            rate_dph: self.rates_dph[i],
            table_azimuth_deg: None,
            table_elevation_deg: None,
            temperature_c: self.temperature_c(i),
            tilt: None,
            ..self.head
        }
    }
}

/// Anything that delivers samples in time order: a log reader, a simulator, a device.
pub trait SampleSource {
    /// The source's name as given (a file path, a device name), used in messages.
    fn name(&self) -> &str;
    /// The columns the source has.
    fn layout(&self) -> &LogLayout;
    /// The next valid sample, `Ok(None)` at the end.
    ///
    /// # Errors
    /// The source's first bad row (not in lenient mode) or I/O error.
    fn next_sample(&mut self) -> Result<Option<Sample>, InputError>;
    /// Run identifiers seen so far, indexed by [`Sample::run`].
    fn runs(&self) -> &[String];
    /// Data rows read so far (used and skipped).
    fn rows(&self) -> u64;
    /// Rows skipped so far (lenient mode).
    fn skipped(&self) -> &SkipLog;
    /// The next samples as a [`SampleRun`] (replacing `run`'s contents), `Ok(false)` at the end:
    /// the same samples, errors and skips as [`SampleSource::next_sample`] in the same order.
    /// By default a run of one sample; a source that can tell more at once (a log reader) gives
    /// longer runs.
    ///
    /// # Errors
    /// As [`SampleSource::next_sample`].
    fn next_run(&mut self, run: &mut SampleRun) -> Result<bool, InputError> {
        match self.next_sample()? {
            Some(head) => {
                run.start(head, false);
                Ok(true)
            }
            None => {
                run.clear();
                Ok(false)
            }
        }
    }
}
