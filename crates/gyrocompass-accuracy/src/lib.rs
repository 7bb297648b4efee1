//! # gyrocompass-accuracy
//!
//! How accurate a north-finding schedule is before a day at the bench, how close that is to what
//! physics allows, and which schedule would do better in the same time (docs/method.md §6).
//!
//! - [`noise`]: a noise description (white rate noise N, flicker B, rate random walk K,
//!   Gauss–Markov terms, drift, quantization) from flags, a TOML file, the JSON of
//!   `gyrocompass allan --fit`, or a simulator model.
//! - [`schedule`]: the sample times and reduction weights of every dwell of a cyclogram, on the
//!   simulator's timeline (moves, settling, re-homing).
//! - [`covariance`]: the covariance of the dwell values of a schedule under a noise model.
//! - [`gls`]: generalised least squares with that covariance, and the Cramér–Rao bound.
//! - [`predict`]: the analytic 1σ of azimuth and latitude of every estimator.
//! - [`montecarlo`]: full time series from the simulator through the dwell reduction of
//!   `process` and every estimator, in parallel, identical for any number of threads.
//! - [`design`]: a search over schedules for the smallest predicted σ_A in a time budget, and
//!   the carousel of the same budget beside it.
//! - [`carousel`]: the bound of a carousel (continuous rotation) schedule — the rotation cut
//!   into bins with exact means of cos θ and sin θ — and the search for its best rate.
//!
//! ```
//! use gyrocompass_accuracy::{noise::NoiseModel, predict, schedule::ScheduleOptions};
//! use gyrocompass_pipeline::Cyclogram;
//!
//! // White noise only, N = 0.01 °/√h: σ_A = σ_d / (√2 k_h Ω cos φ), σ_d = 60 N / √T.
//! let noise = NoiseModel { arw_deg_per_rt_h: 0.01, ..NoiseModel::default() };
//! let p = predict::predict(
//!     &Cyclogram::paper(),
//!     &noise,
//!     &predict::Geometry { latitude_deg: 50.0, azimuth_deg: 0.0, scale_h: 1.0, scale_v: 1.0 },
//!     &ScheduleOptions::default(),
//! )
//! .unwrap();
//! let sigma_d = 60.0 * 0.01 / 120f64.sqrt();
//! let omega = gyrocompass_core::earth::earth_rate_dph();
//! let expected = (sigma_d / (2f64.sqrt() * omega * 50f64.to_radians().cos())).to_degrees();
//! let paper = p.estimators.iter().find(|e| e.name == "paper").unwrap();
//! assert!((paper.azimuth_sigma_deg.unwrap() / expected - 1.0).abs() < 1e-6);
//! ```
//!
//! # References
//! - A. Zamorskyi, S. Holovach, V. Strokach, *Mechanics of Gyroscopic Systems*, 2022,
//!   doi:10.20535/0203-3771442022284633 (eqs. 2, 3).
//! - IEEE Std 952-2020, Annex C (noise terms and their Allan variance).
//! - S. M. Kay, *Fundamentals of Statistical Signal Processing: Estimation Theory*, 1993,
//!   §3.7 and §4.6 (Cramér–Rao bound of the linear Gaussian model, attained by GLS).
#![forbid(unsafe_code)]

pub mod carousel;
pub mod covariance;
pub mod demo;
pub mod design;
pub mod estimators;
pub mod gls;
pub mod montecarlo;
pub mod noise;
pub mod predict;
pub mod process_gls;
pub mod schedule;

/// Errors of the accuracy computations.
#[derive(Debug, thiserror::Error)]
pub enum AccuracyError {
    /// A noise file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A noise file does not parse.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong, with line and column where the parser gives them.
        message: String,
    },
    /// A parameter is out of range.
    #[error("{name}: {reason}")]
    Invalid {
        /// The parameter.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The schedule cannot determine azimuth (or the covariance is not positive definite).
    #[error("{0}")]
    Degenerate(String),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] gyrocompass_sim::SimError),
    /// A simulated dwell could not be reduced.
    #[error(transparent)]
    Input(#[from] gyrocompass_pipeline::InputError),
}

impl AccuracyError {
    pub(crate) fn invalid(name: &str, reason: &str) -> Self {
        AccuracyError::Invalid {
            name: name.to_string(),
            reason: reason.to_string(),
        }
    }
}
