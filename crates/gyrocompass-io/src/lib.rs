//! # gyrocompass-io
//!
//! The file formats of gyrocompass: the CSV log schema and its streaming reader ([`log`]),
//! columns held in memory fed through the same checks ([`arrays`]), calibration files
//! ([`calibration`]), and the drivers that push a reader per file into one session
//! ([`process`]). The pipeline they feed (segmentation, dwells, cycles, campaign statistics,
//! the report) and the validated cyclogram with its TOML format are `gyrocompass-pipeline`.
//!
//! The log format is documented in `docs/log-format.md`; the cyclogram format in
//! `docs/cyclogram.md`.

pub mod arrays;
pub mod calibration;
pub mod log;
pub mod process;

/// The error type of every reader here (defined with the pipeline, whose sources share it).
pub use gyrocompass_pipeline::error::{InputError, InputErrorKind, Location};
