//! # gyrocompass-pipeline
//!
//! The measurement pipeline, independent of where the samples come from: segmentation of a
//! stream of samples into dwells (by labels, by table angles, or inferred from the rate), the
//! reduction of each dwell, assembly of dwells into cycles in the cyclogram's order, per-cycle
//! estimation, campaign statistics and the report. File formats (the CSV log, cyclogram and
//! calibration TOML, writers) are in `gyrocompass-io`.

pub mod cyclogram;

pub use cyclogram::Cyclogram;
pub mod error;
pub mod source;

pub use error::{InputError, InputErrorKind, Location};
pub mod campaign;
pub mod carousel;
pub mod channels;
pub mod cycle;
pub mod dwell;
pub mod estimator;
pub mod pipeline;
pub mod plausibility;
pub mod segment;
pub mod session;
pub mod steps;
pub mod text;
pub mod tilt;
pub mod warning;
