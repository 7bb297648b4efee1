//! Generalised least squares over the dwells of a cycle, weighted with the covariance of the
//! dwell values ([`crate::covariance`]), and the Cramér–Rao bound of the same linear model.
//!
//! The model is the one of `gyrocompass_core::estimate::least_squares`: U = H x + e with
//! x = (bias terms, g_x, g_y[, g_z]) and e ~ N(0, C). GLS is x̂ = (Hᵀ C⁻¹ H)⁻¹ Hᵀ C⁻¹ U with
//! covariance (Hᵀ C⁻¹ H)⁻¹, which for Gaussian e is also the inverse Fisher information: GLS
//! attains the Cramér–Rao bound of x, and A = atan2(−g_y, g_x), φ = atan2(g_z, |g_h|) attain it to
//! first order (Kay 1993, §4.6). The gain (Hᵀ C⁻¹ H)⁻¹ Hᵀ C⁻¹ is computed once per schedule.
//!
//! The bound's bias model is `const-hv` when the schedule has vertical dwells (the horizontal
//! and vertical bias and scale of a real gyro differ, docs/method.md §1, so a bound that assumed
//! them equal would be one no honest estimator can reach) and `const` otherwise; slow bias
//! motion is in C, not in extra unknowns.

use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::estimate::propagation;
use gyrocompass_core::geometry::{Axis, Orientation};
use nalgebra::{DMatrix, DVector};

use crate::AccuracyError;

/// Number of bias unknowns of a model.
pub(crate) fn bias_unknowns(model: BiasModel) -> usize {
    match model {
        BiasModel::Const => 1,
        BiasModel::ConstHv | BiasModel::Linear => 2,
        BiasModel::Quadratic => 3,
    }
}

/// The bias model of GLS and of the bound for a set of axes: `const-hv` with vertical dwells,
/// else `const`.
pub fn default_bias_model(axes: &[Axis]) -> BiasModel {
    if axes
        .iter()
        .any(|a| a.orientation() == Orientation::Vertical)
    {
        BiasModel::ConstHv
    } else {
        BiasModel::Const
    }
}

/// The design matrix of dwells at `axes` and mid-times `times_s`; returns it and whether g_z
/// is an unknown.
pub fn design_matrix(
    axes: &[Axis],
    times_s: &[f64],
    model: BiasModel,
    k_ratio: f64,
) -> (DMatrix<f64>, bool) {
    let has_vertical = axes.iter().any(|a| a.unit_vector()[2].abs() > 1e-9);
    let nb = bias_unknowns(model);
    let p = nb + if has_vertical { 3 } else { 2 };
    let (t_min, t_max) = times_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    let t_ref = 0.5 * (t_min + t_max);
    let h = DMatrix::from_fn(axes.len(), p, |i, j| {
        let vertical = axes[i].orientation() == Orientation::Vertical;
        let t_h = (times_s[i] - t_ref) / 3600.0;
        if j < nb {
            return match model {
                BiasModel::Const => 1.0,
                BiasModel::ConstHv => f64::from(u8::from(usize::from(vertical) == j)),
                BiasModel::Linear | BiasModel::Quadratic => t_h.powi(j as i32),
            };
        }
        let s = if vertical { 1.0 / k_ratio } else { 1.0 };
        s * axes[i].unit_vector()[j - nb]
    });
    (h, has_vertical)
}

/// The azimuth and latitude of a solution, with their 1σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleSigmas {
    /// Azimuth, radians in [0, 2π).
    pub azimuth_rad: f64,
    /// Latitude, radians (`None` without vertical dwells).
    pub latitude_rad: Option<f64>,
    /// 1σ of azimuth, radians.
    pub azimuth_sigma_rad: f64,
    /// 1σ of latitude, radians.
    pub latitude_sigma_rad: Option<f64>,
}

/// A GLS estimator for one schedule and noise covariance.
#[derive(Debug, Clone)]
pub struct Gls {
    /// The bias model.
    pub bias_model: BiasModel,
    gain: DMatrix<f64>,
    /// Covariance of the unknowns, (Hᵀ C⁻¹ H)⁻¹.
    pub covariance: DMatrix<f64>,
    /// Number of bias unknowns (the first columns).
    bias_unknowns: usize,
    has_vertical: bool,
    /// What [`Gls::for_axes`] needs to build the estimator again for other axes.
    inputs: Option<Box<GlsInputs>>,
}

/// The schedule's dwell times, covariance and κ, kept for [`Gls::for_axes`].
#[derive(Debug, Clone)]
struct GlsInputs {
    times_s: Vec<f64>,
    cov: DMatrix<f64>,
    k_ratio: f64,
}

impl Gls {
    /// The estimator for dwells at `axes` and mid-times `times_s` with dwell covariance `cov`.
    ///
    /// # Errors
    /// [`AccuracyError::Degenerate`] when C is not positive definite or the dwells do not
    /// determine the unknowns.
    pub fn new(
        axes: &[Axis],
        times_s: &[f64],
        cov: &DMatrix<f64>,
        bias_model: BiasModel,
        k_ratio: f64,
    ) -> Result<Self, AccuracyError> {
        let (h, has_vertical) = design_matrix(axes, times_s, bias_model, k_ratio);
        if axes.len() < h.ncols() {
            return Err(AccuracyError::Degenerate(format!(
                "GLS ({}) needs at least {} dwells, got {}",
                bias_model.name(),
                h.ncols(),
                axes.len()
            )));
        }
        let chol = cholesky(cov, "the dwell covariance")?;
        let mut gls = Self::from_design(
            &h,
            &chol,
            bias_model,
            bias_unknowns(bias_model),
            has_vertical,
        )
        .map_err(|_| {
            AccuracyError::Degenerate(format!(
                "the dwells do not determine the unknowns of GLS ({})",
                bias_model.name()
            ))
        })?;
        gls.inputs = Some(Box::new(GlsInputs {
            times_s: times_s.to_vec(),
            cov: cov.clone(),
            k_ratio,
        }));
        Ok(gls)
    }

    /// GLS of the design matrix `h` (its first `bias_unknowns` columns the bias terms of
    /// `bias_model`, then g_x, g_y and, when `has_vertical`, g_z) and the Cholesky factor of the
    /// rows' covariance: the carousel's bins and dwells ([`crate::carousel`]) as well as a
    /// cycle's dwells.
    ///
    /// # Errors
    /// [`AccuracyError::Degenerate`] when the rows do not determine the unknowns.
    pub fn from_design(
        h: &DMatrix<f64>,
        chol: &nalgebra::Cholesky<f64, nalgebra::Dyn>,
        bias_model: BiasModel,
        bias_unknowns: usize,
        has_vertical: bool,
    ) -> Result<Self, AccuracyError> {
        let cinv_h = chol.solve(h);
        let covariance = invert(h.transpose() * &cinv_h)?;
        let gain = &covariance * cinv_h.transpose();
        Ok(Self {
            bias_model,
            gain,
            covariance,
            bias_unknowns,
            has_vertical,
            inputs: None,
        })
    }

    /// The same schedule's GLS with the dwells' axes replaced by `axes` (a measured tilt's
    /// level-frame axes, docs/method.md §7.1): the covariance of the dwell values is unchanged,
    /// the design matrix is the new axes'.
    ///
    /// # Errors
    /// As [`Gls::new`]; [`AccuracyError::Degenerate`] when `axes` has another length.
    pub fn for_axes(&self, axes: &[Axis]) -> Result<Self, AccuracyError> {
        let inputs = self
            .inputs
            .as_ref()
            .filter(|i| i.times_s.len() == axes.len())
            .ok_or_else(|| {
                AccuracyError::Degenerate("GLS: the axes are not the schedule's dwells".into())
            })?;
        Self::new(
            axes,
            &inputs.times_s,
            &inputs.cov,
            self.bias_model,
            inputs.k_ratio,
        )
    }

    /// The unknowns x̂ for dwell values `values_dph`.
    pub fn unknowns(&self, values_dph: &[f64]) -> DVector<f64> {
        &self.gain * DVector::from_column_slice(values_dph)
    }

    /// g = k_h Ω in the table frame from the unknowns.
    pub fn g_of(&self, x: &DVector<f64>) -> [f64; 3] {
        let nb = self.bias_unknowns;
        [
            x[nb],
            x[nb + 1],
            if self.has_vertical { x[nb + 2] } else { 0.0 },
        ]
    }

    /// Azimuth and latitude for dwell values, with the σ of GLS propagated at the estimate.
    pub fn solve(&self, values_dph: &[f64]) -> AngleSigmas {
        let g = self.g_of(&self.unknowns(values_dph));
        self.angles_at(&g)
    }

    /// Azimuth, latitude and their σ with the covariance of the unknowns propagated at `g`
    /// (at the true g this is the Cramér–Rao bound of the model).
    pub fn angles_at(&self, g: &[f64; 3]) -> AngleSigmas {
        angles_at(&self.covariance, self.bias_unknowns, self.has_vertical, g)
    }
}

/// (Hᵀ C⁻¹ H)⁻¹ of a Fisher information (or of any normal matrix).
///
/// # Errors
/// [`AccuracyError::Degenerate`] when it is singular: the rows do not determine the unknowns.
pub(crate) fn invert(fisher: DMatrix<f64>) -> Result<DMatrix<f64>, AccuracyError> {
    fisher
        .cholesky()
        .map(|c| c.inverse())
        .filter(|c| c.iter().all(|v| v.is_finite()))
        .ok_or_else(|| {
            AccuracyError::Degenerate(
                "the rows do not determine the unknowns (bias terms and g)".into(),
            )
        })
}

/// The Cholesky factor of a rows' covariance (`what`, for the message).
///
/// # Errors
/// [`AccuracyError::Degenerate`] when it is not positive definite.
pub fn cholesky(
    cov: &DMatrix<f64>,
    what: &str,
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>, AccuracyError> {
    cov.clone().cholesky().ok_or_else(|| {
        AccuracyError::Degenerate(format!(
            "{what} is not positive definite: give the noise a white term (--arw)"
        ))
    })
}

/// Azimuth, latitude and their σ at `g` from a covariance of the unknowns whose g block starts
/// at column `nb` (g_z an unknown when `has_vertical`).
pub fn angles_at(cov: &DMatrix<f64>, nb: usize, has_vertical: bool, g: &[f64; 3]) -> AngleSigmas {
    let m = if has_vertical { 3 } else { 2 };
    let mut cov_g = [[0.0; 3]; 3];
    for (a, row) in cov_g.iter_mut().enumerate().take(m) {
        for (b, c) in row.iter_mut().enumerate().take(m) {
            *c = cov[(nb + a, nb + b)];
        }
    }
    let var_a = propagation::quadratic_form(&propagation::azimuth_gradient(g), &cov_g);
    let var_phi = has_vertical
        .then(|| propagation::quadratic_form(&propagation::latitude_gradient(g), &cov_g));
    AngleSigmas {
        azimuth_rad: propagation::azimuth_rad(g),
        latitude_rad: has_vertical.then(|| propagation::latitude_rad(g)),
        azimuth_sigma_rad: var_a.max(0.0).sqrt(),
        latitude_sigma_rad: var_phi.map(|v| v.max(0.0).sqrt()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocompass_core::earth::{earth_rate_dph, site_projection_dph, Site, SiteDeg};

    #[test]
    fn four_positions_white_noise_is_the_closed_form_bound() {
        let axes: Vec<Axis> = [0.0, 90.0, 180.0, 270.0]
            .iter()
            .map(|&t| Axis::horizontal_deg(t))
            .collect();
        let times = [0.0, 130.0, 260.0, 390.0];
        let sigma = 0.02;
        let cov = DMatrix::from_diagonal_element(4, 4, sigma * sigma);
        let gls = Gls::new(&axes, &times, &cov, BiasModel::Const, 1.0).unwrap();
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 40.0,
            azimuth_deg: 33.0,
        });
        let values: Vec<f64> = axes
            .iter()
            .map(|a| 5.0 + site_projection_dph(&site, a))
            .collect();
        let s = gls.solve(&values);
        assert!((s.azimuth_rad.to_degrees() - 33.0).abs() < 1e-9);
        let bound = sigma / (2f64.sqrt() * earth_rate_dph() * 40f64.to_radians().cos());
        assert!((s.azimuth_sigma_rad / bound - 1.0).abs() < 1e-9);
    }
}
