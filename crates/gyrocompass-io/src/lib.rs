//! # gyrocompass-io
//!
//! The file formats of gyrocompass: the CSV log schema and its streaming reader, cyclogram
//! files and calibration files. The pipeline they feed (segmentation, dwells, cycles, campaign
//! statistics, the report) is `gyrocompass-pipeline`, re-exported here under its old paths.
//!
//! The log format is documented in `docs/log-format.md`; the cyclogram format in
//! [`cyclogram`] and `docs/cyclogram.md`.

pub use gyrocompass_pipeline::{campaign, cycle, cyclogram, dwell, error, plausibility, segment};

pub use cyclogram::Cyclogram;
pub mod arrays;
pub mod log;

pub use error::{InputError, InputErrorKind, Location};
pub mod calibration;
pub mod process;

/// The processing pipeline over log files (`gyrocompass_pipeline::pipeline` and the file drivers).
pub mod pipeline {
    pub use crate::process::{
        process_paths, process_paths_with, process_readers, process_readers_with,
    };
    pub use gyrocompass_pipeline::pipeline::*;
}
