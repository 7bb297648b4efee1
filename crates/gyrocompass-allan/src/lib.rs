//! # gyrocompass-allan
//!
//! Noise characterisation of a gyro (or a clock) from a long static record: the Allan-family
//! deviations (ADEV, OADEV, MDEV, TDEV, HDEV, OHDEV, TOTDEV), their confidence intervals from
//! Greenhall's equivalent degrees of freedom with the noise type identified at every averaging
//! time, and the IEEE Std 952 fit of the noise coefficients (quantization Q, angle random walk N,
//! bias instability B, rate random walk K, rate ramp R).
//!
//! The numbers are those of Stable32, the reference program of the time-and-frequency field:
//! the tests reproduce its tables for the NBS14 suite, PHASE.DAT and a caesium-clock record.
//!
//! Units: samples are rate (°/h for a gyro; fractional frequency for a clock) or angle (phase);
//! averaging times are seconds; deviations come out in the rate's units.
//!
//! ```
//! use gyrocompass_allan::{analyse, Kind, Options, PhaseRecord, TauSet};
//!
//! // The NBS 10-point frequency set (NIST SP 1065 §12.4): ADEV(1 s) = 91.22945.
//! let y = vec![892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0];
//! let record = PhaseRecord::from_rate(y, 1.0).unwrap();
//! let options = Options { kind: Kind::Adev, taus: TauSet::Octave, extra_confidence: None };
//! let rows = analyse(&record, &options, &|_| {}).unwrap();
//! assert!((rows[0].deviation - 91.22945).abs() < 1e-4);
//! assert!(rows[0].ci_low < rows[0].deviation && rows[0].deviation < rows[0].ci_high);
//! ```
//!
//! # Architecture
//! - [`phase`]: the record, built by compensated integration of rate after removing its mean.
//! - [`deviation`]: one statistic at one averaging factor, blocked and parallel (rayon).
//! - [`taus`]: tau sets; [`noise_id`]: lag-1 ACF and B1 / R(n) identification; [`edf`]:
//!   Greenhall's EDF and χ² intervals; [`analysis`]: all of it per tau; [`fit`]: IEEE 952 fit;
//!   [`report`]: the document of an analysis (the CLI's JSON, the Python package's result);
//!   [`input`]: text (gzip) and raw sample files; [`timed`]: a record from a log's
//!   `(time_s, rate)` pairs (uniform steps, gaps, τ0).
//!
//! # References
//! IEEE Std 952-1997 (FOG test procedure, annex C), IEEE Std 1431-2004 (CVG), W. J. Riley, NIST
//! SP 1065 (2008), C. A. Greenhall & W. J. Riley, PTTI 2003.

pub mod analysis;
pub mod deviation;
pub mod edf;
pub mod error;
pub mod fit;
pub mod input;
pub mod noise_id;
pub mod phase;
pub mod report;
pub mod taus;
pub mod timed;

pub use analysis::{analyse, Options, TauRow};
pub use deviation::{deviation, DevPoint, Kind};
pub use error::AllanError;
pub use phase::{InputKind, PhaseRecord, SampleBuffer};
pub use report::{AllanReport, AllanRow, RecordSummary};
pub use taus::TauSet;
pub use timed::{Timed, TimedError, TimedRecord};
