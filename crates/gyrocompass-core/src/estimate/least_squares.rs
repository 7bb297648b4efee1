//! General weighted least squares over the dwells of a cycle (docs/method.md §6).
//!
//! Every dwell i gives U_i = b(t_i) + s_i·(d_i · g) + e_i, with d_i the axis in the table frame,
//! g = k_h·Ω in the table frame (°/h), s_i = 1 for horizontal dwells and 1/κ for vertical ones
//! (κ = k_h/k_v, 1 when not calibrated), and a bias model b(t):
//!
//! | model | unknowns | use |
//! |---|---|---|
//! | `Const` | b | one bias for all dwells |
//! | `ConstHv` | b_h, b_v | separate horizontal and vertical bias (the paper's U0_h, U0_v) |
//! | `Linear` | b₀ + b₁ t | drift in time, identified by repeated positions (U1′, U1″) |
//! | `Quadratic` | b₀ + b₁ t + b₂ t² | curved drift, needs ≥ 3 occurrences of a position |
//!
//! Time t is in hours from the midpoint of the observation times, so `bias_dph` is the bias at
//! mid-cycle. From g: A = atan2(−g_y, g_x), φ = atan2(g_z, |g_h|), k_h = |g|/Ω.
//! For the six positions U1…U6 with `ConstHv` the solution is the paper's closed form.
//!
//! Any number of positions works, and any set that spans the horizontal plane. Without a dwell
//! out of the horizontal plane (e.g. eight horizontal positions every 45°) g_z, and with it the
//! latitude and k_h, is not observable: the solution gives the azimuth alone (`latitude_rad`
//! and `scale` are `None`), and `ConstHv` has no vertical bias to separate, so it is `Const`.
//!
//! The solver accumulates the normal equations row by row (no allocation; any number of dwells)
//! and solves them by Cholesky in a fixed 6×6 system in which unused unknowns are pinned to 0.

use nalgebra::{SMatrix, SVector};

use super::propagation;
use super::Observation;
use crate::earth::earth_rate_dph;
use crate::geometry::Orientation;
use crate::math;
use crate::CoreError;

pub(super) const P: usize = 6;
pub(super) const IDX_GX: usize = 3;

/// A component of g is unobservable when its column explains less than this fraction of its own
/// norm after the earlier columns (squared Cholesky pivot over the diagonal element).
const PIVOT_RATIO_MIN: f64 = 1e-10;

/// The bias model of the least-squares estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BiasModel {
    /// One constant bias.
    #[cfg_attr(feature = "serde", serde(rename = "const"))]
    Const,
    /// Separate constant biases for horizontal and vertical dwells.
    #[cfg_attr(feature = "serde", serde(rename = "const-hv"))]
    ConstHv,
    /// Constant plus linear drift in time.
    #[cfg_attr(feature = "serde", serde(rename = "linear"))]
    Linear,
    /// Constant, linear and quadratic terms in time.
    #[cfg_attr(feature = "serde", serde(rename = "quadratic"))]
    Quadratic,
}

impl BiasModel {
    /// All models, in order of increasing complexity.
    pub const ALL: [BiasModel; 4] = [
        BiasModel::Const,
        BiasModel::ConstHv,
        BiasModel::Linear,
        BiasModel::Quadratic,
    ];

    /// The model's name as on the command line (`const`, `const-hv`, `linear`, `quadratic`).
    pub fn name(self) -> &'static str {
        match self {
            BiasModel::Const => "const",
            BiasModel::ConstHv => "const-hv",
            BiasModel::Linear => "linear",
            BiasModel::Quadratic => "quadratic",
        }
    }

    /// Parses a model name.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    pub(super) fn bias_unknowns(self) -> usize {
        match self {
            BiasModel::Const => 1,
            BiasModel::ConstHv | BiasModel::Linear => 2,
            BiasModel::Quadratic => 3,
        }
    }
}

/// Options of the least-squares solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LsqOptions {
    /// The bias model.
    pub bias_model: BiasModel,
    /// κ = k_h/k_v applied to the vertical rows (1 = uncalibrated).
    pub k_ratio: f64,
}

impl Default for LsqOptions {
    fn default() -> Self {
        Self {
            bias_model: BiasModel::ConstHv,
            k_ratio: 1.0,
        }
    }
}

/// The least-squares solution of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LsqSolution {
    /// The bias model used.
    pub bias_model: BiasModel,
    /// g = k_h Ω in the table frame, °/h (g_z = 0 when no dwell sees the vertical).
    pub g_dph: [f64; 3],
    /// Whether any dwell has a vertical component, so that latitude and |g| are determined.
    pub has_vertical: bool,
    /// True azimuth of U1, radians in [0, 2π).
    pub azimuth_rad: f64,
    /// Latitude, radians (`None` without vertical information).
    pub latitude_rad: Option<f64>,
    /// Horizontal scale factor k_h = |g|/Ω (`None` without vertical information).
    pub scale: Option<f64>,
    /// Bias at mid-cycle (horizontal bias for `ConstHv`), °/h.
    pub bias_dph: f64,
    /// Vertical bias for `ConstHv`, °/h.
    pub bias_v_dph: Option<f64>,
    /// Linear drift of the bias, °/h per hour (`Linear`, `Quadratic`).
    pub drift_dph_per_h: Option<f64>,
    /// Quadratic term, °/h per hour² (`Quadratic`).
    pub drift_quadratic_dph_per_h2: Option<f64>,
    /// Number of observations.
    pub n_observations: usize,
    /// Degrees of freedom n − p.
    pub dof: usize,
    /// Root-mean-square of the (unweighted) residuals, °/h.
    pub residual_rms_dph: f64,
    /// A posteriori 1σ of a unit-weight observation √(Σ w r² / dof), `None` for dof = 0.
    pub residual_sigma: Option<f64>,
    /// 1σ of azimuth from the residuals (covariance scaled by the a-posteriori variance), rad.
    pub azimuth_sigma_rad: Option<f64>,
    /// 1σ of latitude from the residuals, rad.
    pub latitude_sigma_rad: Option<f64>,
    /// 1σ of azimuth from the stated dwell σ (unscaled covariance), rad; `None` unless every
    /// observation states its σ.
    pub azimuth_sigma_stated_rad: Option<f64>,
    /// 1σ of latitude from the stated dwell σ, rad.
    pub latitude_sigma_stated_rad: Option<f64>,
    /// Time origin of the bias polynomial (midpoint of the observation times), s.
    pub time_reference_s: f64,
    /// The horizontal signal is not clearly above its own uncertainty (σ_A above
    /// [`WEAK_AZIMUTH_SIGMA_RAD`]): near a pole or a very noisy cycle. The azimuth is reported
    /// but should not be trusted.
    pub weak_horizontal: bool,
}

/// σ_A above which a solution is flagged `weak_horizontal`: 0.5 rad ≈ 29°, where the
/// horizontal signal is only about twice its own standard deviation.
pub const WEAK_AZIMUTH_SIGMA_RAD: f64 = 0.5;

/// Solves for g and the bias terms.
///
/// # Errors
/// [`CoreError::TooFewObservations`] when there are fewer dwells than unknowns,
/// [`CoreError::NonFinite`] for NaN/∞ values, times or σ, [`CoreError::InvalidParameter`] for
/// a bad κ or a non-positive σ, and [`CoreError::DegenerateGeometry`] when the positions do not
/// determine the horizontal Earth rate or the bias model (e.g. drift without repeats).
pub fn solve(obs: &[Observation], options: &LsqOptions) -> Result<LsqSolution, CoreError> {
    let kappa = checked_k_ratio(options.k_ratio)?;
    for (index, o) in obs.iter().enumerate() {
        let sigma_ok = o.sigma_dph.is_none_or(|s| s.is_finite());
        if !(o.value_dph.is_finite() && o.time_s.is_finite() && sigma_ok) {
            return Err(CoreError::NonFinite { index });
        }
        if o.sigma_dph.is_some_and(|s| s <= 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "sigma_dph",
                reason: "a stated dwell sigma must be positive",
            });
        }
    }
    let model = options.bias_model;
    let has_vertical = obs.iter().any(|o| o.axis.unit_vector()[2].abs() > 1e-9);
    // const-hv separates a vertical bias only if there are vertical dwells to carry it.
    let split_hv = model == BiasModel::ConstHv
        && obs
            .iter()
            .any(|o| o.axis.orientation() == Orientation::Vertical);
    let bias_unknowns = if model == BiasModel::ConstHv && !split_hv {
        1
    } else {
        model.bias_unknowns()
    };
    let n_unknowns = bias_unknowns + if has_vertical { 3 } else { 2 };
    if obs.len() < n_unknowns {
        return Err(CoreError::TooFewObservations {
            got: obs.len(),
            need: n_unknowns,
        });
    }
    let stated = obs.iter().all(|o| o.sigma_dph.is_some());
    let (t_min, t_max) = obs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), o| {
            (a.min(o.time_s), b.max(o.time_s))
        });
    let t_ref = 0.5 * (t_min + t_max);
    let weight = |o: &Observation| match (stated, o.sigma_dph) {
        (true, Some(s)) => 1.0 / (s * s),
        _ => 1.0,
    };

    let active = active_unknowns(bias_unknowns, has_vertical);

    let mut normal = SMatrix::<f64, P, P>::zeros();
    let mut rhs = SVector::<f64, P>::zeros();
    for o in obs {
        let h = design_row(o, model, kappa, t_ref);
        let w = weight(o);
        normal += h * h.transpose() * w;
        rhs += h * (w * o.value_dph);
    }
    let (x, inverse) = solve_active(&mut normal, &mut rhs, &active, model)?;

    let mut rss_w = 0.0;
    let mut rss = 0.0;
    for o in obs {
        let r = o.value_dph - (design_row(o, model, kappa, t_ref).transpose() * x)[(0, 0)];
        rss += r * r;
        rss_w += weight(o) * r * r;
    }
    let dof = obs.len() - n_unknowns;
    let residual_sigma = (dof > 0).then(|| math::sqrt(rss_w / dof as f64));

    let g = [x[IDX_GX], x[IDX_GX + 1], x[IDX_GX + 2]];
    let mut cov_g = [[0.0; 3]; 3];
    for (a, row) in cov_g.iter_mut().enumerate() {
        for (b, c) in row.iter_mut().enumerate() {
            *c = inverse[(IDX_GX + a, IDX_GX + b)];
        }
    }
    let var_a = propagation::quadratic_form(&propagation::azimuth_gradient(&g), &cov_g);
    let var_phi = has_vertical
        .then(|| propagation::quadratic_form(&propagation::latitude_gradient(&g), &cov_g));
    if math::hypot(g[0], g[1]) == 0.0 {
        return Err(CoreError::DegenerateGeometry {
            reason: "no horizontal Earth-rate signal: azimuth is undefined (at a pole?)",
        });
    }
    let scaled = |v: f64| residual_sigma.map(|s| s * math::sqrt(v.max(0.0)));
    let unscaled = |v: f64| stated.then(|| math::sqrt(v.max(0.0)));
    let norm = math::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    let azimuth_sigma_rad = scaled(var_a).or(unscaled(var_a));

    Ok(LsqSolution {
        bias_model: model,
        g_dph: g,
        has_vertical,
        azimuth_rad: propagation::azimuth_rad(&g),
        latitude_rad: has_vertical.then(|| propagation::latitude_rad(&g)),
        scale: has_vertical.then(|| norm / earth_rate_dph()),
        bias_dph: x[0],
        bias_v_dph: split_hv.then_some(x[1]),
        drift_dph_per_h: matches!(model, BiasModel::Linear | BiasModel::Quadratic).then_some(x[1]),
        drift_quadratic_dph_per_h2: (model == BiasModel::Quadratic).then_some(x[2]),
        n_observations: obs.len(),
        dof,
        residual_rms_dph: math::sqrt(rss / obs.len() as f64),
        residual_sigma,
        azimuth_sigma_rad: scaled(var_a),
        latitude_sigma_rad: var_phi.and_then(scaled),
        azimuth_sigma_stated_rad: unscaled(var_a),
        latitude_sigma_stated_rad: var_phi.and_then(unscaled),
        time_reference_s: t_ref,
        weak_horizontal: azimuth_sigma_rad.is_some_and(|s| s > WEAK_AZIMUTH_SIGMA_RAD),
    })
}

/// κ = k_h/k_v checked: positive and finite.
pub(super) fn checked_k_ratio(kappa: f64) -> Result<f64, CoreError> {
    if kappa.is_finite() && kappa > 0.0 {
        Ok(kappa)
    } else {
        Err(CoreError::InvalidParameter {
            name: "k_ratio",
            reason: "the scale ratio k_h/k_v must be a positive finite number",
        })
    }
}

/// The unknowns in use: the first `bias_unknowns` bias terms, g_x and g_y, and g_z when
/// something sees the vertical.
pub(super) fn active_unknowns(bias_unknowns: usize, has_vertical: bool) -> [bool; P] {
    let mut active = [false; P];
    active[..bias_unknowns].iter_mut().for_each(|a| *a = true);
    active[IDX_GX] = true;
    active[IDX_GX + 1] = true;
    active[IDX_GX + 2] = has_vertical;
    active
}

/// Solves the normal equations for the `active` unknowns: the others are pinned to 0 in
/// `normal` and `rhs` (in place), each active one is checked against those before it (to name
/// what the data cannot determine), and Cholesky gives the solution and the inverse.
///
/// # Errors
/// [`CoreError::DegenerateGeometry`] as [`check_identifiable`], or when the system is not
/// positive definite.
pub(super) fn solve_active(
    normal: &mut SMatrix<f64, P, P>,
    rhs: &mut SVector<f64, P>,
    active: &[bool; P],
    model: BiasModel,
) -> Result<(SVector<f64, P>, SMatrix<f64, P, P>), CoreError> {
    for (i, &on) in active.iter().enumerate() {
        if !on {
            normal.row_mut(i).fill(0.0);
            normal.column_mut(i).fill(0.0);
            normal[(i, i)] = 1.0;
            rhs[i] = 0.0;
        }
    }
    check_identifiable(normal, active, model)?;
    let chol = normal.cholesky().ok_or(CoreError::DegenerateGeometry {
        reason: "the normal equations are not positive definite",
    })?;
    Ok((chol.solve(rhs), chol.inverse()))
}

/// The design row of one observation: bias terms, then s·d.
pub(super) fn design_row(
    o: &Observation,
    model: BiasModel,
    kappa: f64,
    t_ref: f64,
) -> SVector<f64, P> {
    let mut h = SVector::<f64, P>::zeros();
    let t_h = (o.time_s - t_ref) / 3600.0;
    let vertical = o.axis.orientation() == Orientation::Vertical;
    match model {
        BiasModel::Const => h[0] = 1.0,
        BiasModel::ConstHv => h[usize::from(vertical)] = 1.0,
        BiasModel::Linear => {
            h[0] = 1.0;
            h[1] = t_h;
        }
        BiasModel::Quadratic => {
            h[0] = 1.0;
            h[1] = t_h;
            h[2] = t_h * t_h;
        }
    }
    let s = if vertical { 1.0 / kappa } else { 1.0 };
    let d = o.axis.unit_vector();
    for k in 0..3 {
        h[IDX_GX + k] = s * d[k];
    }
    h
}

/// Checks each active unknown against the ones before it with an unpivoted Cholesky
/// factorisation, to say *which* part of the model the dwells cannot determine.
fn check_identifiable(
    normal: &SMatrix<f64, P, P>,
    active: &[bool; P],
    model: BiasModel,
) -> Result<(), CoreError> {
    let mut l = SMatrix::<f64, P, P>::zeros();
    for j in 0..P {
        let mut d = normal[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if active[j] && !(d > PIVOT_RATIO_MIN * normal[(j, j)] && d > 0.0) {
            return Err(CoreError::DegenerateGeometry {
                reason: if j < IDX_GX {
                    match model {
                        BiasModel::ConstHv => "const-hv needs both horizontal and vertical dwells",
                        BiasModel::Linear | BiasModel::Quadratic => {
                            "the drift terms are not determined: repeat a position at other times"
                        }
                        BiasModel::Const => "the bias is not determined",
                    }
                } else if j < IDX_GX + 2 {
                    "the horizontal positions do not span the horizontal plane: azimuth is undefined"
                } else {
                    "the vertical Earth rate is not separable from the bias terms"
                },
            });
        }
        let d = math::sqrt(d.max(0.0));
        l[(j, j)] = d;
        for i in j + 1..P {
            let mut s = normal[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = if d > 0.0 { s / d } else { 0.0 };
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::earth::{site_projection_dph, Site, SiteDeg};
    use crate::estimate::paper;
    use crate::geometry::Axis;
    use crate::units::rad_to_deg;

    fn paper_axes() -> [Axis; 8] {
        [
            Axis::horizontal_deg(0.0),
            Axis::horizontal_deg(90.0),
            Axis::horizontal_deg(180.0),
            Axis::horizontal_deg(270.0),
            Axis::horizontal_deg(0.0),
            Axis::up(),
            Axis::down(),
            Axis::horizontal_deg(0.0),
        ]
    }

    fn cycle(site: &Site, bias: impl Fn(f64) -> f64, kh: f64, kv: f64) -> [Observation; 8] {
        let axes = paper_axes();
        core::array::from_fn(|i| {
            let t = 60.0 + 130.0 * i as f64;
            let k = if axes[i].orientation() == Orientation::Vertical {
                kv
            } else {
                kh
            };
            Observation {
                axis: axes[i],
                time_s: t,
                value_dph: bias(t) + k * site_projection_dph(site, &axes[i]),
                sigma_dph: None,
            }
        })
    }

    #[test]
    fn exact_recovery_with_each_model() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: -33.0,
            azimuth_deg: 251.0,
        });
        for model in BiasModel::ALL {
            let obs = cycle(&site, |t| 7.0 + 0.001 * t, 1.05, 1.05);
            let opts = LsqOptions {
                bias_model: model,
                k_ratio: 1.0,
            };
            let sol = solve(&obs, &opts);
            if model == BiasModel::Quadratic {
                // Only U1 repeats (three times): still identifiable.
                assert!(sol.is_ok(), "{sol:?}");
            }
            let sol = sol.unwrap();
            if matches!(model, BiasModel::Linear | BiasModel::Quadratic) {
                assert!((rad_to_deg(sol.azimuth_rad) - 251.0).abs() < 1e-9);
                assert!((rad_to_deg(sol.latitude_rad.unwrap()) + 33.0).abs() < 1e-9);
                assert!((sol.scale.unwrap() - 1.05).abs() < 1e-9);
                assert!((sol.drift_dph_per_h.unwrap() - 3.6).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn const_hv_on_six_positions_is_the_paper_closed_form() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.429,
            azimuth_deg: 18.887,
        });
        let obs = cycle(&site, |t| -38.0 + 1e-4 * (t * 0.37).sin(), 1.021, 1.28);
        let six = [obs[0], obs[1], obs[2], obs[3], obs[5], obs[6]];
        let lsq = solve(&six, &LsqOptions::default()).unwrap();
        let p = paper::solve(
            &paper::PaperRates {
                u1_dph: six[0].value_dph,
                u2_dph: six[1].value_dph,
                u3_dph: six[2].value_dph,
                u4_dph: six[3].value_dph,
                u5_dph: Some(six[4].value_dph),
                u6_dph: Some(six[5].value_dph),
            },
            None,
        )
        .unwrap();
        assert!((lsq.azimuth_rad - p.azimuth_rad).abs() < 1e-12);
        assert!((lsq.latitude_rad.unwrap() - p.latitude_rad.unwrap()).abs() < 1e-12);
        assert_eq!(lsq.dof, 1);
    }

    #[test]
    fn drift_without_repeats_is_degenerate() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 45.0,
            azimuth_deg: 10.0,
        });
        let obs = cycle(&site, |_| 1.0, 1.0, 1.0);
        let four = [obs[0], obs[1], obs[2], obs[3]];
        let opts = LsqOptions {
            bias_model: BiasModel::Quadratic,
            k_ratio: 1.0,
        };
        assert!(matches!(
            solve(&four, &opts),
            Err(CoreError::TooFewObservations { got: 4, need: 5 })
        ));
        let collinear = [obs[0], obs[2], obs[4], obs[7]];
        let opts = LsqOptions {
            bias_model: BiasModel::Const,
            k_ratio: 1.0,
        };
        assert!(matches!(
            solve(&collinear, &opts),
            Err(CoreError::DegenerateGeometry { .. })
        ));
    }

    #[test]
    fn stated_sigma_gives_white_noise_bound() {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 50.0,
            azimuth_deg: 30.0,
        });
        let mut obs = cycle(&site, |_| 0.0, 1.0, 1.0);
        obs.iter_mut().for_each(|o| o.sigma_dph = Some(0.01));
        let four = [obs[0], obs[1], obs[2], obs[3]];
        let opts = LsqOptions {
            bias_model: BiasModel::Const,
            k_ratio: 1.0,
        };
        let sol = solve(&four, &opts).unwrap();
        let expected = 0.01 / (2f64.sqrt() * earth_rate_dph() * (50f64).to_radians().cos());
        assert!((sol.azimuth_sigma_stated_rad.unwrap() / expected - 1.0).abs() < 1e-12);
    }

    #[test]
    fn eight_horizontal_positions_give_the_azimuth_with_every_model() {
        // Every 45°, twice round (so that the drift terms are determined), no vertical dwell:
        // the azimuth is exact, latitude and scale are not observable, and const-hv is const.
        let site = Site::from_deg(SiteDeg {
            latitude_deg: 47.0,
            azimuth_deg: 123.0,
        });
        let obs: [Observation; 16] = core::array::from_fn(|i| {
            let axis = Axis::horizontal_deg(45.0 * (i % 8) as f64);
            let t = 60.0 + 130.0 * i as f64;
            Observation {
                axis,
                time_s: t,
                value_dph: 5.0 + 2e-4 * t + 1.1 * site_projection_dph(&site, &axis),
                sigma_dph: None,
            }
        });
        for model in BiasModel::ALL {
            let opts = LsqOptions {
                bias_model: model,
                k_ratio: 1.0,
            };
            let sol = solve(&obs, &opts).unwrap();
            if matches!(model, BiasModel::Linear | BiasModel::Quadratic) {
                assert!(
                    (rad_to_deg(sol.azimuth_rad) - 123.0).abs() < 1e-9,
                    "{model:?}"
                );
            }
            assert_eq!(
                (sol.latitude_rad, sol.scale, sol.bias_v_dph),
                (None, None, None)
            );
            assert!(
                sol.azimuth_sigma_rad.is_some(),
                "{model:?}: σ from the residuals"
            );
            let unknowns = 2 + if model == BiasModel::ConstHv {
                1
            } else {
                model.bias_unknowns()
            };
            assert_eq!(sol.dof, 16 - unknowns, "{model:?}");
        }
    }
}
