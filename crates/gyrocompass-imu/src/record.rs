//! An IMU record in memory: sample times, three gyro rates and optionally three specific forces,
//! in the record's own sensor axes and SI units (rad/s, m/s²).

use nalgebra::Vector3;
use serde::Serialize;

use crate::psins::PsinsHeader;

/// Where a record came from, kept for the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "format", rename_all = "lowercase")]
pub enum RecordSource {
    /// A PSINS `.imu` file with its three header lines.
    Psins {
        /// The header fields.
        header: PsinsHeader,
    },
    /// A CSV file.
    Csv {
        /// The time column (absent when times were made from a sample rate).
        time_column: Option<String>,
        /// The gyro columns x, y, z.
        gyro_columns: [String; 3],
        /// The gyro unit as resolved (flag or suffix).
        gyro_unit: String,
        /// The accelerometer columns x, y, z, if any.
        accel_columns: Option<[String; 3]>,
        /// The accelerometer unit as resolved, if any.
        accel_unit: Option<String>,
        /// Header columns that were not used.
        unused_columns: Vec<String>,
    },
    /// Made by [`crate::sim`].
    Simulated {
        /// The simulator seed.
        seed: u64,
    },
}

/// A static IMU record.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuRecord {
    /// Sample times in seconds, strictly increasing.
    pub time_s: Vec<f64>,
    /// Gyro rates in rad/s, sensor axes x, y, z.
    pub gyro_rad_s: Vec<Vector3<f64>>,
    /// Specific forces in m/s², sensor axes x, y, z (same length as `gyro_rad_s`), if the record
    /// has accelerometers.
    pub accel_mps2: Option<Vec<Vector3<f64>>>,
    /// Where the record came from.
    pub source: RecordSource,
}

impl ImuRecord {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether the record has no samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Time span from the first to the last sample, seconds (0 with fewer than two samples).
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The median interval between samples, seconds, `None` with fewer than two samples.
    pub fn median_interval_s(&self) -> Option<f64> {
        let mut dt: Vec<f64> = self.time_s.windows(2).map(|w| w[1] - w[0]).collect();
        gyrocompass_core::stats::upper_median(&mut dt)
    }
}
