//! Estimators of true azimuth and latitude from dwell values.
//!
//! - [`paper`]: the closed forms of Zamorskyi et al. 2022 (eqs. 2, 3, 10, 12) on the six
//!   positions U1…U6, invariant to bias and scale.
//! - [`least_squares`]: weighted least squares over any set of dwells in the table frame, with a
//!   choice of bias model, giving a covariance for every output (docs/method.md §6).
//! - [`carousel`]: a carousel's turning samples (and the static dwells of its cycle) by streaming
//!   least squares, their I/Q demodulation and the batch-means σ over revolutions (§6.7).
//! - [`propagation`]: error propagation from the Earth-rate vector to azimuth and latitude.

pub mod carousel;
pub mod least_squares;
pub mod paper;
pub mod propagation;

use crate::geometry::Axis;

/// One reduced dwell as an estimator sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The sensitive-axis direction of the dwell.
    pub axis: Axis,
    /// Mid-dwell time in seconds (any origin; only differences matter).
    pub time_s: f64,
    /// The dwell value in °/h.
    pub value_dph: f64,
    /// Stated 1σ of the value in °/h, if known (used as weight 1/σ²).
    pub sigma_dph: Option<f64>,
}
