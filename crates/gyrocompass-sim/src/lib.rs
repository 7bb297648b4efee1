//! # gyrocompass-sim
//!
//! A seeded simulator of a single-axis gyro on an indexing table on the rotating Earth. It
//! writes logs that look exactly like real ones (`docs/log-format.md`) and a `truth.json`
//! beside them, for designing schedules, testing processing and studying error budgets without
//! hardware. `docs/simulator.md` describes every model term and justifies the `cvg43-paper`
//! preset's numbers.
//!
//! - [`timeline`]: the row grid and the durations of moves, settling and dwells (shared with the
//!   accuracy crate's schedule).
//! - [`model`]: every parameter, with units in the names, and TOML overrides.
//! - [`preset`]: `cvg43-paper`, `ideal`, `tactical-cvg`, `mems`, `fog-nav`.
//! - [`engine`]: walks the timeline and makes the signal, row by row,, into any [`engine::Sink`].
//! - [`noise`]: Gauss–Markov, flicker bank, random walks; seeded portable streams.
//! - [`writer`]: CSV logs and `truth.json` into a directory.
//! - [`truth`]: the truth file's types.
//!
//! Same seed, same bytes, on every machine: all randomness comes from ChaCha8 streams, one per
//! power-on and per noise source, so adding cycles or power-ons never changes earlier rows.
//!
//! ```
//! use gyrocompass_pipeline::Cyclogram;
//! use gyrocompass_sim::{preset, writer};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let model = preset::by_name("ideal").unwrap();
//! let written =
//!     writer::write_campaign(dir.path(), &model, &Cyclogram::paper(), 42, writer::Layout::default())
//!         .unwrap();
//! let log = std::fs::read_to_string(&written.logs[0]).unwrap();
//! assert!(log.lines().any(|l| l.starts_with("time_s,rate_dph,position")));
//! // Ideal gyro: the dwell value is bias 0 + scale 1 × the Earth-rate projection.
//! let u1 = &written.truth.dwells[0];
//! assert_eq!(u1.label, "U1");
//! assert!((u1.expected_value_dph - u1.true_rate_dph).abs() < 1e-12);
//! ```
//!
//! # References
//! - A. Zamorskyi, S. Holovach, V. Strokach, "Determination of true azimuth and latitude by a
//!   single-axis Coriolis vibratory gyroscope", *Mechanics of Gyroscopic Systems*, 2022,
//!   doi:10.20535/0203-3771442022284633.
//! - IEEE Std 1431-2004 (CVG error model), IEEE Std 952-2020 (Allan variance noise terms).
#![forbid(unsafe_code)]

mod background;
mod csv_format;
pub mod engine;
pub mod model;
pub mod noise;
pub mod preset;
pub mod signal;
pub mod tilt_sensor;
pub mod timeline;
pub mod truth;
pub mod writer;

pub use engine::{simulate, Row, Sink};
pub use model::Model;
pub use truth::Truth;

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// No preset of that name.
    #[error("unknown preset {name:?} (known: cvg43-paper, ideal, tactical-cvg, mems, fog-nav)")]
    UnknownPreset {
        /// The name asked for.
        name: String,
    },
    /// A model file does not parse, has an unknown field or a value of the wrong type.
    #[error("{path}: {message}")]
    ModelParse {
        /// The file.
        path: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A model value is out of range.
    #[error("{path}: {field}: {reason}")]
    ModelInvalid {
        /// The file (or `model` for a model built in code).
        path: String,
        /// The field, as `section.name`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The simulation asked for is beyond a documented size limit (see `engine::check_size`).
    #[error("the simulation would be too large: {what}")]
    TooLarge {
        /// Which limit, and the size asked for.
        what: String,
    },
    /// A file or directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing a log failed.
    #[error("writing the log: {source}")]
    Write {
        /// The cause.
        source: std::io::Error,
    },
}

impl SimError {
    /// A write error.
    pub fn write(source: std::io::Error) -> Self {
        SimError::Write { source }
    }
}
