//! # gyrocompass-io
//!
//! Everything between a file and the core numerics: the CSV log schema and its streaming reader,
//! cyclogram files, segmentation of a log into dwells (by labels, by table angles, or inferred
//! from the rate), assembly of dwells into cycles, campaign statistics and calibration files.
//!
//! The log format is documented in `docs/log-format.md`; the cyclogram format in
//! [`cyclogram`] and `docs/cyclogram.md`.

pub mod cyclogram;

pub use cyclogram::Cyclogram;
pub mod error;
pub mod log;

pub use error::{InputError, InputErrorKind, Location};
pub mod calibration;
pub mod campaign;
pub mod cycle;
pub mod dwell;
pub mod pipeline;
pub mod plausibility;
pub mod segment;
