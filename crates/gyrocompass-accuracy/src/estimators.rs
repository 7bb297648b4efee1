//! The estimators that prediction and Monte Carlo compare, the pipeline's registry
//! ([`gyrocompass_pipeline::estimator::REGISTRY`], the names of `process --estimator`): `paper`
//! (eqs. 2, 3), `lsq-const`, `lsq-const-hv`, `lsq-linear`, `lsq-quadratic`
//! (`gyrocompass_core::estimate::least_squares`, unweighted as `process` runs them) and `gls`
//! ([`crate::gls`], with the schedule's covariance). Latitudes are uncorrected (κ = 1, eq. 3).

use gyrocompass_core::estimate::least_squares::{self, LsqOptions};
use gyrocompass_core::estimate::paper::{self, PaperRates};
use gyrocompass_core::estimate::Observation;
use gyrocompass_pipeline::cycle::PaperRoles;
use gyrocompass_pipeline::Cyclogram;

use crate::gls::Gls;

pub use gyrocompass_pipeline::estimator::Estimator;

/// Azimuth and latitude of one estimate, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Angles {
    /// Azimuth in [0, 2π).
    pub azimuth_rad: f64,
    /// Latitude (`None` without vertical dwells).
    pub latitude_rad: Option<f64>,
}

/// Which dwell of a cycle plays each of the paper's roles U1…U6 (the first occurrence).
pub fn paper_dwells(cyclogram: &Cyclogram) -> [Option<usize>; 6] {
    let roles = PaperRoles::of(cyclogram);
    roles
        .positions
        .map(|p| p.and_then(|p| cyclogram.steps().iter().position(|s| s.position == p)))
}

/// Runs estimator `kind` on the dwells of one cycle (in cyclogram order); `None` when it cannot
/// (missing roles, degenerate geometry, no GLS given).
pub fn estimate(
    kind: Estimator,
    obs: &[Observation],
    roles: &[Option<usize>; 6],
    gls: Option<&Gls>,
) -> Option<Angles> {
    match kind {
        Estimator::Paper => {
            let v = |r: usize| roles[r].and_then(|i| obs.get(i)).map(|o| o.value_dph);
            let rates = PaperRates {
                u1_dph: v(0)?,
                u2_dph: v(1)?,
                u3_dph: v(2)?,
                u4_dph: v(3)?,
                u5_dph: v(4),
                u6_dph: v(5),
            };
            let s = paper::solve(&rates, None).ok()?;
            Some(Angles {
                azimuth_rad: s.azimuth_rad,
                latitude_rad: s.latitude_rad,
            })
        }
        Estimator::Lsq(model) => {
            let s = least_squares::solve(
                obs,
                &LsqOptions {
                    bias_model: model,
                    k_ratio: 1.0,
                },
            )
            .ok()?;
            Some(Angles {
                azimuth_rad: s.azimuth_rad,
                latitude_rad: s.latitude_rad,
            })
        }
        Estimator::Gls => {
            let gls = gls?;
            let values: Vec<f64> = obs.iter().map(|o| o.value_dph).collect();
            let s = gls.solve(&values);
            Some(Angles {
                azimuth_rad: s.azimuth_rad,
                latitude_rad: s.latitude_rad,
            })
        }
    }
}

/// [`estimate`] on the observations of a tilted table levelled by
/// `gyrocompass_core::tilt::level_observations`: the closed forms through the level rates of
/// `gyrocompass_core::tilt::paper_rates`, least squares on the levelled dwells, GLS as given
/// (built for the levelled axes, [`Gls::for_axes`]).
pub fn estimate_levelled(
    kind: Estimator,
    levelled: &[Observation],
    roles: &[Option<usize>; 6],
    gls: Option<&Gls>,
) -> Option<Angles> {
    match kind {
        Estimator::Paper => {
            let rates = gyrocompass_core::tilt::paper_rates(levelled, roles, 1.0)?;
            let s = paper::solve(&rates, None).ok()?;
            Some(Angles {
                azimuth_rad: s.azimuth_rad,
                latitude_rad: s.latitude_rad,
            })
        }
        _ => estimate(kind, levelled, roles, gls),
    }
}

/// The error of an azimuth against the truth, wrapped to (−π, π].
pub fn azimuth_error_rad(estimate_rad: f64, truth_rad: f64) -> f64 {
    gyrocompass_core::math::wrap_pi(estimate_rad - truth_rad)
}
