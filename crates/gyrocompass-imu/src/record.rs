//! An IMU record in memory: sample times, three gyro rates and optionally three specific forces,
//! in the record's own sensor axes and SI units (rad/s, m/s²).

use nalgebra::Vector3;
use serde::Serialize;

use gyrocompass_core::units::{RateUnit, DPH_PER_RAD_PER_S};

use crate::csv_log::AccelUnit;
use crate::error::ImuError;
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
    /// Columns in memory ([`ImuRecord::from_arrays`]: the Python package's arrays).
    Arrays {
        /// The gyro unit.
        gyro_unit: String,
        /// The accelerometer unit, if any.
        accel_unit: Option<String>,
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
    /// A record from columns in memory: times (s), gyro rows x, y, z in `gyro_unit` and
    /// optionally accelerometer rows in `accel_unit`, checked as the CSV reader checks a log
    /// (finite values, strictly increasing time). `name` stands for the file in messages, which
    /// name `name:ROW:COLUMN` (ROW from 1; columns: 1 time, 2–4 gyro, 5–7 accelerometer).
    ///
    /// # Errors
    /// [`ImuError::Parse`] for a non-finite value or rows of different counts,
    /// [`ImuError::TimeNotIncreasing`].
    pub fn from_arrays(
        name: &str,
        time_s: &[f64],
        gyro: &[[f64; 3]],
        gyro_unit: RateUnit,
        accel: Option<(&[[f64; 3]], AccelUnit)>,
    ) -> Result<Self, ImuError> {
        let path = std::path::PathBuf::from(name);
        let parse = |line: usize, column: u64, message: String| ImuError::Parse {
            path: path.clone(),
            line: line as u64 + 1,
            column,
            message,
        };
        let lengths_differ =
            gyro.len() != time_s.len() || accel.is_some_and(|(a, _)| a.len() != time_s.len());
        if lengths_differ {
            return Err(parse(
                0,
                1,
                format!(
                    "{} times, {} gyro rows and {} accelerometer rows: every column needs one value per time",
                    time_s.len(),
                    gyro.len(),
                    accel.map_or(0, |(a, _)| a.len())
                ),
            ));
        }
        let gyro_factor = gyro_unit.to_dph_factor() / DPH_PER_RAD_PER_S;
        let mut previous: Option<f64> = None;
        for (i, &t) in time_s.iter().enumerate() {
            let row = std::iter::once(t)
                .chain(gyro[i])
                .chain(accel.map(|(a, _)| a[i]).into_iter().flatten());
            if let Some(column) = row.clone().position(|v| !v.is_finite()) {
                return Err(parse(i, column as u64 + 1, "a value is not finite".into()));
            }
            if let Some(p) = previous.filter(|&p| t <= p) {
                return Err(ImuError::TimeNotIncreasing {
                    path: path.clone(),
                    line: i as u64 + 1,
                    time_s: t,
                    previous_s: p,
                });
            }
            previous = Some(t);
        }
        Ok(Self {
            time_s: time_s.to_vec(),
            gyro_rad_s: gyro
                .iter()
                .map(|g| Vector3::new(g[0], g[1], g[2]) * gyro_factor)
                .collect(),
            accel_mps2: accel.map(|(a, unit)| {
                let f = unit.to_mps2_factor();
                a.iter()
                    .map(|v| Vector3::new(v[0], v[1], v[2]) * f)
                    .collect()
            }),
            source: RecordSource::Arrays {
                gyro_unit: gyro_unit.name().to_owned(),
                accel_unit: accel.map(|(_, u)| u.name().to_owned()),
            },
        })
    }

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
