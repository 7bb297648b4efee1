//! The errors of reading and analysing IMU records.

use std::path::PathBuf;

/// Everything that can go wrong between an IMU file and a heading.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImuError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A malformed value: wrong token, non-finite number, wrong field count. Fix the file.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// 1-based column (character position in PSINS files, field number in CSV files).
        column: u64,
        /// What is wrong.
        message: String,
    },
    /// A column named on the command line (or expected by default) is not in the header.
    #[error("{path}: no column `{column}` in the header (columns: {available})")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column name.
        column: String,
        /// The header's columns, comma-separated.
        available: String,
    },
    /// The unit of a column is neither given by flag nor readable from its name's suffix.
    #[error("{path}: unit of column `{column}` unknown: give {flag} or name the column with a unit suffix ({suffixes})")]
    UnknownUnit {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// The flag that sets the unit.
        flag: &'static str,
        /// The accepted suffixes.
        suffixes: &'static str,
    },
    /// Sample times must increase strictly.
    #[error("{path}:{line}: time {} s does not increase (previous {} s)", gyrocompass_core::text::Num(*time_s), gyrocompass_core::text::Num(*previous_s))]
    TimeNotIncreasing {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The offending time.
        time_s: f64,
        /// The time before it.
        previous_s: f64,
    },
    /// The record has too few samples for the analysis.
    #[error("too few samples: {got}, need at least {need}")]
    TooFewSamples {
        /// Samples present.
        got: usize,
        /// Samples needed.
        need: usize,
    },
    /// After excluding disturbed intervals nothing quiet is left.
    #[error(
        "no quiet data left: {excluded_s:.1} s of {duration_s:.1} s were excluded as disturbed"
    )]
    NoQuietData {
        /// Excluded time.
        excluded_s: f64,
        /// Record duration.
        duration_s: f64,
    },
    /// The mean specific force is (near) zero: the accelerometer columns cannot level the unit.
    #[error("mean specific force {specific_force_mps2:.3e} m/s² is too small to level from")]
    NoGravity {
        /// Magnitude of the mean specific force.
        specific_force_mps2: f64,
    },
    /// The Earth rate is (nearly) parallel to the vertical, so it has no horizontal part to point
    /// north with (a pole, or a gyro record without Earth rate).
    #[error("horizontal Earth rate {horizontal_dph:.3e} °/h is too small for a heading (pole, or no Earth rate in the gyro data)")]
    NoHorizontalRate {
        /// The horizontal component of the mean rate.
        horizontal_dph: f64,
    },
    /// A calibration file is malformed.
    #[error("{path}: {message}")]
    Calibration {
        /// The file.
        path: PathBuf,
        /// What is wrong (with the TOML line and column where known).
        message: String,
    },
    /// A configuration value is out of range.
    #[error("invalid setting {name} = {value}: {reason}")]
    InvalidConfig {
        /// The setting.
        name: &'static str,
        /// Its value as given.
        value: String,
        /// Why it is rejected.
        reason: &'static str,
    },
}

impl ImuError {
    /// `Ok` for a positive, finite setting, else [`ImuError::InvalidConfig`] naming it.
    pub fn require_positive(name: &'static str, value: f64) -> Result<(), ImuError> {
        if value > 0.0 && value.is_finite() {
            Ok(())
        } else {
            Err(ImuError::InvalidConfig {
                name,
                value: value.to_string(),
                reason: "must be positive and finite",
            })
        }
    }
}
