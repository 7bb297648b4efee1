//! The carousel (continuous rotation) estimator over samples (docs/method.md §6.7).
//!
//! While the table turns, every sample i has its own sensing direction s_i (table angle θ_i,
//! elevation e_i, s = (cos e cos θ, cos e sin θ, sin e)) and gives
//! r_i = b(t_i) + G·s_i + noise, with G = k·Ω in the table frame (°/h) and the bias model b(t) of
//! [`BiasModel`] over the group. Static dwells of the same cycle (e.g. UP and DN for the
//! latitude) enter as observations of weight n, their sample count: under white noise a dwell
//! mean of n samples has the variance of one sample over n.
//!
//! **Streaming normal equations.** A [`CarouselAccumulator`] sums the normal equations of the
//! turning samples in a model-free basis (1, t, t², s_x, s_y, s_z; t in hours from the group's
//! origin) as they arrive: a 1 kHz group of ten one-minute turns is 600 000 samples, and holding
//! them as [`super::Observation`]s for [`super::least_squares::solve`] would make the memory of
//! a session grow with the group (and break the core's no-allocation rule for a caller without a
//! buffer), while 6×6 sums are 400 bytes whatever the group. Accumulators of the same origin and
//! offset add ([`CarouselAccumulator::merge`]): one per revolution gives the per-revolution
//! azimuths of the batch-means σ and, summed, the group. The bias model is chosen only at
//! [`solve`], which maps the basis onto the least-squares unknowns (so one accumulation serves
//! every model) and adds the few dwell rows with the scale ratio κ on the vertical ones. The
//! residual sum of squares comes from the sums (Σ w y² − xᵀ Hᵀ W y); the rates are summed
//! minus the group's first rate (`offset_dph`) so that a large bias does not cancel digits; the
//! residual σ so found has a floor of about √ε·|r − offset| (1e-7 °/h for rates 10 °/h from the
//! first), far below a gyro's noise.
//!
//! **Demodulation.** For whole revolutions at a constant rate and uniform sampling,
//! I = (2/N) Σ (r − r̄) cos θ and Q = (2/N) Σ (r − r̄) sin θ are G_x and G_y
//! ([`CarouselAccumulator::demodulate`]): A = atan2(−Q, I), |g_h| = √(I² + Q²). Removing the
//! mean r̄ changes nothing on whole turns (Σ cos θ = 0) and keeps a large bias out of a turn that
//! is not quite whole.
//!
//! **Honest σ.** [`solve`] gives σ from the residuals (white noise: optimistic for flicker or
//! random walk); [`batch_means_sigma_rad`] gives the scatter of per-revolution azimuths over √N,
//! which holds for noise correlated over less than a turn.

use nalgebra::{SMatrix, SVector};

use super::least_squares::{
    active_unknowns, checked_k_ratio, design_row, solve_active, BiasModel, LsqOptions, IDX_GX, P,
    WEAK_AZIMUTH_SIGMA_RAD,
};
use super::propagation;
use super::Observation;
use crate::earth::earth_rate_dph;
use crate::geometry::{Axis, Orientation};
use crate::math;
use crate::stats::AngleStats;
use crate::CoreError;

/// Size of the accumulated basis: 1, t, t², s_x, s_y, s_z.
const B: usize = 6;

/// Seconds per hour: the bias polynomial's time is in hours, like the least squares'.
const S_PER_H: f64 = 3600.0;

/// Streaming normal equations of a carousel's turning samples (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarouselAccumulator {
    origin_s: f64,
    offset_dph: f64,
    normal: [[f64; B]; B],
    rhs: [f64; B],
    sum_y2: f64,
    samples: u64,
    t_min_s: f64,
    t_max_s: f64,
    vertical: bool,
}

/// A static dwell that joins a carousel group: its axis, mid time, value and weight (its sample
/// count under white noise, relative to one turning sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarouselDwell {
    /// The sensing axis of the dwell.
    pub axis: Axis,
    /// Mid-dwell time, s (same origin as the samples).
    pub time_s: f64,
    /// The dwell value, °/h.
    pub value_dph: f64,
    /// Weight relative to one turning sample (the number of samples averaged).
    pub weight: f64,
}

/// The demodulation (I/Q at the rotation frequency) of a group's turning samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demodulation {
    /// I = (2/N) Σ (r − r̄) s_x: G_x on whole turns, °/h.
    pub i_dph: f64,
    /// Q = (2/N) Σ (r − r̄) s_y: G_y on whole turns, °/h.
    pub q_dph: f64,
    /// atan2(−Q, I), radians in [0, 2π).
    pub azimuth_rad: f64,
    /// √(I² + Q²), °/h.
    pub amplitude_dph: f64,
}

impl CarouselAccumulator {
    /// An empty accumulator: times are counted from `origin_s` and rates summed minus
    /// `offset_dph` (any values near the group's first sample; accumulators to be merged must
    /// share them).
    pub fn new(origin_s: f64, offset_dph: f64) -> Self {
        Self {
            origin_s,
            offset_dph,
            normal: [[0.0; B]; B],
            rhs: [0.0; B],
            sum_y2: 0.0,
            samples: 0,
            t_min_s: f64::INFINITY,
            t_max_s: f64::NEG_INFINITY,
            vertical: false,
        }
    }

    /// Adds one turning sample: its sensing axis, time and rate.
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] (with the sample's index in this accumulator) for a NaN or
    /// infinite time, rate or angle.
    #[inline]
    pub fn push(&mut self, axis: &Axis, time_s: f64, rate_dph: f64) -> Result<(), CoreError> {
        if !(axis.theta_rad.is_finite() && axis.elevation_rad.is_finite()) {
            return Err(CoreError::NonFinite {
                index: self.samples as usize,
            });
        }
        self.push_direction(axis.unit_vector(), time_s, rate_dph)
    }

    /// Adds one sample whose sensing direction over its interval is `d` (table frame): e.g. a
    /// rate averaged while the axis turned by Δ has the mean direction of its interval, the
    /// horizontal components of the mid-interval axis times sinc(Δ/2).
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] for a NaN or infinite time, rate or direction.
    #[inline]
    pub fn push_direction(
        &mut self,
        d: [f64; 3],
        time_s: f64,
        rate_dph: f64,
    ) -> Result<(), CoreError> {
        if !(time_s.is_finite() && rate_dph.is_finite() && d.iter().all(|c| c.is_finite())) {
            return Err(CoreError::NonFinite {
                index: self.samples as usize,
            });
        }
        let t = (time_s - self.origin_s) / S_PER_H;
        let h = [1.0, t, t * t, d[0], d[1], d[2]];
        let y = rate_dph - self.offset_dph;
        for a in 0..B {
            for b in a..B {
                self.normal[a][b] += h[a] * h[b];
            }
            self.rhs[a] += h[a] * y;
        }
        self.sum_y2 += y * y;
        self.samples += 1;
        self.t_min_s = self.t_min_s.min(time_s);
        self.t_max_s = self.t_max_s.max(time_s);
        self.vertical |= d[2].abs() > 1e-9;
        Ok(())
    }

    /// Adds another accumulator's sums (e.g. one revolution's) to this one.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when the two do not share origin and offset.
    pub fn merge(&mut self, other: &Self) -> Result<(), CoreError> {
        if other.origin_s.to_bits() != self.origin_s.to_bits()
            || other.offset_dph.to_bits() != self.offset_dph.to_bits()
        {
            return Err(CoreError::InvalidParameter {
                name: "accumulator",
                reason: "accumulators merged must share their time origin and rate offset",
            });
        }
        for a in 0..B {
            for b in a..B {
                self.normal[a][b] += other.normal[a][b];
            }
            self.rhs[a] += other.rhs[a];
        }
        self.sum_y2 += other.sum_y2;
        self.samples += other.samples;
        self.t_min_s = self.t_min_s.min(other.t_min_s);
        self.t_max_s = self.t_max_s.max(other.t_max_s);
        self.vertical |= other.vertical;
        Ok(())
    }

    /// Turning samples added.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The time origin, s.
    pub fn origin_s(&self) -> f64 {
        self.origin_s
    }

    /// The rate offset, °/h.
    pub fn offset_dph(&self) -> f64 {
        self.offset_dph
    }

    /// I/Q demodulation of the turning samples (`None` with fewer than two samples or no
    /// horizontal turn): I = Σ (r − r̄) d_x / Σ (d_x − d̄_x)², Q likewise with d_y, where d is each
    /// sample's direction. For whole turns of unit directions Σ d_x² = N/2, the classical
    /// I = (2/N) Σ r cos θ; for rows that are interval means (directions shortened by sinc) it
    /// undoes the averaging as the least squares does.
    pub fn demodulate(&self) -> Option<Demodulation> {
        if self.samples < 2 {
            return None;
        }
        let n = self.samples as f64;
        let mean_y = self.rhs[0] / n;
        let spread = |k: usize| self.normal[k][k] - self.normal[0][k] * self.normal[0][k] / n;
        let (sx, sy) = (spread(3), spread(4));
        if !(sx > 0.0 && sy > 0.0) {
            return None;
        }
        let i_dph = (self.rhs[3] - mean_y * self.normal[0][3]) / sx;
        let q_dph = (self.rhs[4] - mean_y * self.normal[0][4]) / sy;
        let g = [i_dph, q_dph, 0.0];
        Some(Demodulation {
            i_dph,
            q_dph,
            azimuth_rad: propagation::azimuth_rad(&g),
            amplitude_dph: math::hypot(i_dph, q_dph),
        })
    }
}

/// The least-squares solution of one carousel group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarouselSolution {
    /// The bias model used (`ConstHv` without a vertical dwell is solved as `Const`).
    pub bias_model: BiasModel,
    /// G = k·Ω in the table frame, °/h (g_z = 0 without vertical information).
    pub g_dph: [f64; 3],
    /// Whether any sample or dwell sees the vertical (latitude and scale determined).
    pub has_vertical: bool,
    /// True azimuth of θ = 0, radians in [0, 2π).
    pub azimuth_rad: f64,
    /// 1σ of the azimuth from the residuals, rad (`None` for dof = 0).
    pub azimuth_sigma_rad: Option<f64>,
    /// Latitude, radians (`None` without vertical information).
    pub latitude_rad: Option<f64>,
    /// 1σ of the latitude from the residuals, rad.
    pub latitude_sigma_rad: Option<f64>,
    /// k_h = |G|/Ω (`None` without vertical information).
    pub scale: Option<f64>,
    /// |g_h| = √(G_x² + G_y²), °/h.
    pub amplitude_dph: f64,
    /// 1σ of |g_h| from the residuals, °/h.
    pub amplitude_sigma_dph: Option<f64>,
    /// Bias at the group's mid time (horizontal bias for `ConstHv`), °/h.
    pub bias_dph: f64,
    /// 1σ of the bias, °/h.
    pub bias_sigma_dph: Option<f64>,
    /// The static dwells' own bias, °/h: the vertical bias of `ConstHv` with vertical dwells;
    /// under `Linear` with static dwells, the turning bias at mid-group plus the dwells' offset.
    pub bias_v_dph: Option<f64>,
    /// 1σ of the vertical bias, °/h.
    pub bias_v_sigma_dph: Option<f64>,
    /// Drift at mid time, °/h per hour (`Linear`, `Quadratic`).
    pub drift_dph_per_h: Option<f64>,
    /// 1σ of the drift, °/h per hour.
    pub drift_sigma_dph_per_h: Option<f64>,
    /// Quadratic term, °/h per hour² (`Quadratic`).
    pub drift_quadratic_dph_per_h2: Option<f64>,
    /// Turning samples used.
    pub samples: u64,
    /// Dwells used.
    pub dwells: usize,
    /// Degrees of freedom (samples + dwells − unknowns).
    pub dof: u64,
    /// A posteriori σ of one turning sample √(Σ w r² / dof), °/h (`None` for dof = 0).
    pub residual_sigma_dph: Option<f64>,
    /// Weighted RMS of the residuals √(Σ w r² / Σ w), °/h.
    pub residual_rms_dph: f64,
    /// Mid time of the group (the bias and drift are given there), s.
    pub time_reference_s: f64,
    /// σ_A above [`WEAK_AZIMUTH_SIGMA_RAD`]: the azimuth should not be trusted.
    pub weak_horizontal: bool,
}

/// The slot of the least-squares unknowns (bias terms 0..3, G 3..6) that basis element `k` of
/// a turning sample's row feeds under `model`, if any.
fn slot(k: usize, model: BiasModel) -> Option<usize> {
    match k {
        0 => Some(0),
        1 if matches!(model, BiasModel::Linear | BiasModel::Quadratic) => Some(1),
        2 if model == BiasModel::Quadratic => Some(2),
        3..=5 => Some(k),
        _ => None,
    }
}

/// Solves a carousel group: the turning samples of `acc` and the static `dwells` with the bias
/// model and κ of `options` (κ divides the vertical dwells' Earth-rate row, as in
/// [`super::least_squares`]). Turning samples are horizontal-bias rows under `ConstHv`.
///
/// # Errors
/// [`CoreError::TooFewObservations`] when there are fewer samples and dwells than unknowns,
/// [`CoreError::NonFinite`] for a NaN/∞ dwell, [`CoreError::InvalidParameter`] for a bad κ or
/// dwell weight, and [`CoreError::DegenerateGeometry`] when the directions do not determine the
/// horizontal Earth rate or the bias model.
pub fn solve(
    acc: &CarouselAccumulator,
    dwells: &[CarouselDwell],
    options: &LsqOptions,
) -> Result<CarouselSolution, CoreError> {
    let kappa = checked_k_ratio(options.k_ratio)?;
    for (index, d) in dwells.iter().enumerate() {
        if !(d.value_dph.is_finite() && d.time_s.is_finite() && d.weight.is_finite()) {
            return Err(CoreError::NonFinite { index });
        }
        if d.weight <= 0.0 {
            return Err(CoreError::InvalidParameter {
                name: "weight",
                reason: "a dwell's weight must be positive",
            });
        }
    }
    let model = options.bias_model;
    let has_vertical = acc.vertical || dwells.iter().any(|d| d.axis.unit_vector()[2].abs() > 1e-9);
    let split_hv = model == BiasModel::ConstHv
        && dwells
            .iter()
            .any(|d| d.axis.orientation() == Orientation::Vertical);
    let used_model = if model == BiasModel::ConstHv && !split_hv {
        BiasModel::Const
    } else {
        model
    };
    // Under `Linear` the static dwells get an offset of their own (the free slot 2): a bias seen
    // only while the table turns — its rate through a misaligned axis, θ̇·m, tens of °/h — would
    // otherwise be fitted as drift between the turns and the dwells and move A and φ by degrees.
    // `ConstHv` separates it through the vertical bias; `Const` and `Quadratic` (no free slot)
    // share one bias, as their names say.
    let static_offset = used_model == BiasModel::Linear && !dwells.is_empty();
    let bias_unknowns = used_model.bias_unknowns() + usize::from(static_offset);
    let n_unknowns = bias_unknowns + if has_vertical { 3 } else { 2 };
    let n_obs = acc.samples + dwells.len() as u64;
    if n_obs < n_unknowns as u64 {
        return Err(CoreError::TooFewObservations {
            got: n_obs as usize,
            need: n_unknowns,
        });
    }

    let mut normal = SMatrix::<f64, P, P>::zeros();
    let mut rhs = SVector::<f64, P>::zeros();
    for a in 0..B {
        let Some(sa) = slot(a, used_model) else {
            continue;
        };
        rhs[sa] += acc.rhs[a];
        for b in 0..B {
            let Some(sb) = slot(b, used_model) else {
                continue;
            };
            let v = if a <= b {
                acc.normal[a][b]
            } else {
                acc.normal[b][a]
            };
            normal[(sa, sb)] += v;
        }
    }
    let mut sum_wy2 = acc.sum_y2;
    let mut sum_w = acc.samples as f64;
    let (mut t_min, mut t_max) = (acc.t_min_s, acc.t_max_s);
    for d in dwells {
        let mut h = dwell_row(d, used_model, kappa, acc.origin_s);
        if static_offset {
            h[2] = 1.0;
        }
        let y = d.value_dph - acc.offset_dph;
        normal += h * h.transpose() * d.weight;
        rhs += h * (d.weight * y);
        sum_wy2 += d.weight * y * y;
        sum_w += d.weight;
        t_min = t_min.min(d.time_s);
        t_max = t_max.max(d.time_s);
    }
    let active = active_unknowns(bias_unknowns, has_vertical);
    let (x, inverse) = solve_active(&mut normal, &mut rhs, &active, used_model)?;
    let rss = (sum_wy2 - (x.transpose() * rhs)[(0, 0)]).max(0.0);
    let dof = n_obs - n_unknowns as u64;
    let residual_sigma = (dof > 0).then(|| math::sqrt(rss / dof as f64));

    let g = [x[IDX_GX], x[IDX_GX + 1], x[IDX_GX + 2]];
    let amplitude = math::hypot(g[0], g[1]);
    if amplitude == 0.0 {
        return Err(CoreError::DegenerateGeometry {
            reason: "no horizontal Earth-rate signal: azimuth is undefined (at a pole?)",
        });
    }
    // σ of a linear combination Σ c_k x_k of the unknowns, from the residuals.
    let sigma_of = |c: &[(usize, f64)]| {
        residual_sigma.map(|s| {
            let mut v = 0.0;
            for &(i, ci) in c {
                for &(j, cj) in c {
                    v += ci * inverse[(i, j)] * cj;
                }
            }
            s * math::sqrt(v.max(0.0))
        })
    };
    let grad = |j: [f64; 3]| [(IDX_GX, j[0]), (IDX_GX + 1, j[1]), (IDX_GX + 2, j[2])];
    let azimuth_sigma_rad = sigma_of(&grad(propagation::azimuth_gradient(&g)));
    let latitude_sigma_rad = has_vertical
        .then(|| sigma_of(&grad(propagation::latitude_gradient(&g))))
        .flatten();
    let amplitude_sigma_dph = sigma_of(&grad([g[0] / amplitude, g[1] / amplitude, 0.0]));

    let t_ref = 0.5 * (t_min + t_max);
    let tau = (t_ref - acc.origin_s) / S_PER_H;
    let polynomial = matches!(used_model, BiasModel::Linear | BiasModel::Quadratic);
    let (bias, bias_sigma) = match used_model {
        BiasModel::Const | BiasModel::ConstHv => (x[0], sigma_of(&[(0, 1.0)])),
        BiasModel::Linear => (x[0] + x[1] * tau, sigma_of(&[(0, 1.0), (1, tau)])),
        BiasModel::Quadratic => (
            x[0] + x[1] * tau + x[2] * tau * tau,
            sigma_of(&[(0, 1.0), (1, tau), (2, tau * tau)]),
        ),
    };
    let (drift, drift_sigma) = match used_model {
        BiasModel::Linear => (Some(x[1]), sigma_of(&[(1, 1.0)])),
        BiasModel::Quadratic => (
            Some(x[1] + 2.0 * x[2] * tau),
            sigma_of(&[(1, 1.0), (2, 2.0 * tau)]),
        ),
        _ => (None, None),
    };
    let norm = math::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    Ok(CarouselSolution {
        bias_model: used_model,
        g_dph: g,
        has_vertical,
        azimuth_rad: propagation::azimuth_rad(&g),
        azimuth_sigma_rad,
        latitude_rad: has_vertical.then(|| propagation::latitude_rad(&g)),
        latitude_sigma_rad,
        scale: has_vertical.then(|| norm / earth_rate_dph()),
        amplitude_dph: amplitude,
        amplitude_sigma_dph,
        bias_dph: bias + acc.offset_dph,
        bias_sigma_dph: bias_sigma,
        bias_v_dph: if static_offset {
            Some(bias + x[2] + acc.offset_dph)
        } else {
            split_hv.then(|| x[1] + acc.offset_dph)
        },
        bias_v_sigma_dph: if static_offset {
            sigma_of(&[(0, 1.0), (1, tau), (2, 1.0)])
        } else {
            split_hv.then(|| sigma_of(&[(1, 1.0)])).flatten()
        },
        drift_dph_per_h: drift.filter(|_| polynomial),
        drift_sigma_dph_per_h: drift_sigma.filter(|_| polynomial),
        drift_quadratic_dph_per_h2: (used_model == BiasModel::Quadratic).then_some(x[2]),
        samples: acc.samples,
        dwells: dwells.len(),
        dof,
        residual_sigma_dph: residual_sigma,
        residual_rms_dph: math::sqrt(rss / sum_w),
        time_reference_s: t_ref,
        weak_horizontal: azimuth_sigma_rad.is_some_and(|s| s > WEAK_AZIMUTH_SIGMA_RAD),
    })
}

/// The row of a static dwell in the least-squares unknowns: the least squares' own row (bias
/// terms in hours from the group's origin, then s·d with s = 1/κ on a vertical dwell).
fn dwell_row(d: &CarouselDwell, model: BiasModel, kappa: f64, origin_s: f64) -> SVector<f64, P> {
    let o = Observation {
        axis: d.axis,
        time_s: d.time_s,
        value_dph: d.value_dph,
        sigma_dph: None,
    };
    design_row(&o, model, kappa, origin_s)
}

/// The batch-means σ of a group's azimuth from its per-revolution azimuths: their sample
/// standard deviation about their circular mean over √N, radians. `None` for fewer than three
/// revolutions (two blocks give one degree of freedom: not an estimate worth a headline).
pub fn batch_means_sigma_rad(azimuths_rad: &[f64]) -> Option<f64> {
    over_root_n(azimuths_rad.len(), || {
        let mut stats = AngleStats::default();
        azimuths_rad.iter().for_each(|&a| stats.push(a));
        stats.std_rad()
    })
}

/// The batch-means σ of a linear quantity (e.g. |g_h|) from its per-revolution values, in their
/// unit; `None` for fewer than three.
pub fn batch_means_sigma(values: &[f64]) -> Option<f64> {
    over_root_n(values.len(), || {
        let mut stats = crate::stats::RunningStats::new();
        values.iter().for_each(|&v| stats.push(v));
        stats.std()
    })
}

/// A standard deviation of `n` ≥ 3 batches over √n.
fn over_root_n(n: usize, std: impl FnOnce() -> Option<f64>) -> Option<f64> {
    if n < 3 {
        return None;
    }
    std().map(|s| s / math::sqrt(n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::AxisDeg;
    use proptest::prelude::*;

    /// Ω = 7.292115e-5 rad/s (WGS 84) in °/h, ≈ 15.041067.
    const OMEGA_DPH: f64 = 7.292_115e-5 * 180.0 / core::f64::consts::PI * 3600.0;

    /// The ideal gyro of docs/method.md §2, written out: b + k·Ω·(cos φ cos e cos(A+θ) + sin φ sin e).
    fn ideal(a_deg: f64, phi_deg: f64, k: f64, theta_deg: f64, e_deg: f64) -> f64 {
        let (a, phi, th, e) = (
            a_deg.to_radians(),
            phi_deg.to_radians(),
            theta_deg.to_radians(),
            e_deg.to_radians(),
        );
        k * OMEGA_DPH * (phi.cos() * e.cos() * (a + th).cos() + phi.sin() * e.sin())
    }

    struct Group {
        acc: CarouselAccumulator,
        revolutions: Vec<CarouselAccumulator>,
        dwells: Vec<CarouselDwell>,
    }

    /// `turns` whole turns at `rate_dps` from `start_deg`, `per_turn` samples a turn, then UP and
    /// DN dwells of `dwell_n` samples each when `vertical`; `noise(i)` is added to sample i.
    #[allow(clippy::too_many_arguments)]
    fn group(
        a_deg: f64,
        phi_deg: f64,
        k: f64,
        bias: impl Fn(f64) -> f64,
        rate_dps: f64,
        start_deg: f64,
        turns: usize,
        per_turn: usize,
        vertical: bool,
        noise: &mut dyn FnMut() -> f64,
    ) -> Group {
        let dt = 360.0 / rate_dps.abs() / per_turn as f64;
        let t0 = 1000.0;
        let first = bias(t0) + ideal(a_deg, phi_deg, k, start_deg, 0.0);
        let mut acc = CarouselAccumulator::new(t0, first);
        let mut revolutions = Vec::new();
        for r in 0..turns {
            let mut rev = CarouselAccumulator::new(t0, first);
            for j in 0..per_turn {
                let i = r * per_turn + j;
                let t = t0 + i as f64 * dt;
                let theta = start_deg + rate_dps * (t - t0);
                let axis = Axis::horizontal_deg(theta);
                let y = bias(t) + ideal(a_deg, phi_deg, k, theta, 0.0) + noise();
                rev.push(&axis, t, y).unwrap();
                acc.push(&axis, t, y).unwrap();
            }
            revolutions.push(rev);
        }
        let end = t0 + (turns * per_turn) as f64 * dt;
        let dwells = if vertical {
            [(90.0, 60.0), (-90.0, 200.0)]
                .iter()
                .map(|&(e, after)| {
                    let t = end + after;
                    CarouselDwell {
                        axis: Axis::from_deg(AxisDeg {
                            theta_deg: 0.0,
                            elevation_deg: e,
                        }),
                        time_s: t,
                        value_dph: bias(t) + ideal(a_deg, phi_deg, k, 0.0, e),
                        weight: 1200.0,
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        Group {
            acc,
            revolutions,
            dwells,
        }
    }

    fn model(bias_model: BiasModel) -> LsqOptions {
        LsqOptions {
            bias_model,
            k_ratio: 1.0,
        }
    }

    fn deg(rad: f64) -> f64 {
        rad.to_degrees()
    }

    /// Angle difference in degrees, wrapped to (−180, 180].
    fn dangle(a: f64, b: f64) -> f64 {
        (a - b + 540.0).rem_euclid(360.0) - 180.0
    }

    /// Normal deviates from a fixed xorshift stream (Box–Muller).
    fn gauss(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        move || {
            let u1 = next().max(1e-300);
            let u2 = next();
            (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
        }
    }

    #[test]
    fn noise_free_group_is_recovered_exactly_with_each_model() {
        for m in BiasModel::ALL {
            let g = group(
                251.0,
                -33.0,
                1.05,
                |t| 7.0 + 1e-3 * t + 2e-8 * t * t,
                6.0,
                17.0,
                4,
                360,
                true,
                &mut || 0.0,
            );
            let s = solve(&g.acc, &g.dwells, &model(m)).unwrap();
            if matches!(m, BiasModel::Quadratic) {
                assert!(
                    dangle(deg(s.azimuth_rad), 251.0).abs() < 1e-9,
                    "{m:?} {s:?}"
                );
                assert!((deg(s.latitude_rad.unwrap()) + 33.0).abs() < 1e-9, "{m:?}");
                assert!((s.scale.unwrap() - 1.05).abs() < 1e-11);
                // b(t) = 7 + 1e-3 t + 2e-8 t² at the mid time, and its slope per hour.
                let tm = s.time_reference_s;
                assert!((s.bias_dph - (7.0 + 1e-3 * tm + 2e-8 * tm * tm)).abs() < 1e-8);
                let slope = (1e-3 + 4e-8 * tm) * 3600.0;
                assert!((s.drift_dph_per_h.unwrap() - slope).abs() < 1e-6, "{s:?}");
                // The residuals come from the sums, Σ w y² − xᵀHᵀWy: their floor is about
                // √ε·|y| ≈ 1e-8·10 °/h here, far below any gyro's noise.
                assert!(s.residual_sigma_dph.unwrap() < 1e-6);
            }
            assert_eq!(s.samples, 1440);
            assert_eq!(s.dwells, 2);
        }
        // A constant bias: every model recovers it.
        for m in BiasModel::ALL {
            let g = group(
                3.0,
                61.0,
                0.9,
                |_| -400.0,
                -12.0,
                0.0,
                3,
                90,
                true,
                &mut || 0.0,
            );
            let s = solve(&g.acc, &g.dwells, &model(m)).unwrap();
            assert!(dangle(deg(s.azimuth_rad), 3.0).abs() < 1e-9, "{m:?}");
            assert!((deg(s.latitude_rad.unwrap()) - 61.0).abs() < 1e-9, "{m:?}");
            assert!((s.bias_dph + 400.0).abs() < 1e-9, "{m:?}");
            let gh = 0.9 * OMEGA_DPH * 61f64.to_radians().cos();
            assert!((s.amplitude_dph - gh).abs() < 1e-9);
        }
    }

    #[test]
    fn without_dwells_only_the_azimuth_and_const_hv_is_const() {
        let g = group(
            123.0,
            47.0,
            1.0,
            |_| 5.0,
            6.0,
            0.0,
            2,
            60,
            false,
            &mut || 0.0,
        );
        let s = solve(&g.acc, &g.dwells, &model(BiasModel::ConstHv)).unwrap();
        assert_eq!(s.bias_model, BiasModel::Const);
        assert_eq!((s.latitude_rad, s.scale, s.bias_v_dph), (None, None, None));
        assert!(dangle(deg(s.azimuth_rad), 123.0).abs() < 1e-9);
        assert_eq!(s.dof, 120 - 3);
    }

    #[test]
    fn hemispheres_mirror_in_latitude_and_keep_the_azimuth() {
        for m in [BiasModel::ConstHv, BiasModel::Linear] {
            let [north, south] = [50.4, -50.4]
                .map(|phi| group(40.0, phi, 1.0, |_| 1.0, 6.0, 5.0, 2, 120, true, &mut || 0.0));
            let n = solve(&north.acc, &north.dwells, &model(m)).unwrap();
            let s = solve(&south.acc, &south.dwells, &model(m)).unwrap();
            assert!(dangle(n.azimuth_rad.to_degrees(), s.azimuth_rad.to_degrees()).abs() < 1e-9);
            assert!((n.latitude_rad.unwrap() + s.latitude_rad.unwrap()).abs() < 1e-12);
            assert!((n.amplitude_dph - s.amplitude_dph).abs() < 1e-12);
        }
    }

    #[test]
    fn demodulation_and_least_squares_agree_on_white_noise_within_sigma() {
        // σ_A of either estimator on white noise σ over N uniform samples of whole turns is
        // σ / (|g_h| √(N/2)); with a constant bias the columns 1, cos θ, sin θ are orthogonal on
        // whole turns, so LSQ and I/Q are the same linear estimator (to rounding), and with a
        // linear drift the LSQ differs from I/Q by much less than σ_A.
        let sigma = 2.0;
        let (phi, turns, per_turn) = (50.0_f64, 10, 600);
        let n = (turns * per_turn) as f64;
        let gh = OMEGA_DPH * phi.to_radians().cos();
        let sigma_a_deg = (sigma / (gh * (n / 2.0).sqrt())).to_degrees();
        for seed in 1..=5 {
            let mut noise = gauss(seed);
            let mut draw = || sigma * noise();
            let g = group(
                77.0,
                phi,
                1.0,
                |_| 30.0,
                6.0,
                0.0,
                turns,
                per_turn,
                false,
                &mut draw,
            );
            let iq = g.acc.demodulate().unwrap();
            let c = solve(&g.acc, &g.dwells, &model(BiasModel::Const)).unwrap();
            let l = solve(&g.acc, &g.dwells, &model(BiasModel::Linear)).unwrap();
            let d_const = dangle(deg(iq.azimuth_rad), deg(c.azimuth_rad)).abs();
            let d_lin = dangle(deg(iq.azimuth_rad), deg(l.azimuth_rad)).abs();
            assert!(
                d_const < 1e-6 * sigma_a_deg,
                "{d_const} vs σ_A {sigma_a_deg}"
            );
            assert!(d_lin < 0.5 * sigma_a_deg, "{d_lin} vs σ_A {sigma_a_deg}");
            assert!((iq.amplitude_dph - c.amplitude_dph).abs() < 1e-6 * sigma);
            // Both are within 4 σ_A of the truth, and the LSQ σ is σ_A to within 5 %.
            assert!(dangle(deg(iq.azimuth_rad), 77.0).abs() < 4.0 * sigma_a_deg);
            let s = deg(c.azimuth_sigma_rad.unwrap());
            assert!((s / sigma_a_deg - 1.0).abs() < 0.05, "{s} vs {sigma_a_deg}");
            assert!((c.residual_sigma_dph.unwrap() / sigma - 1.0).abs() < 0.05);
        }
    }

    /// The residual σ_A and the batch-means σ_A of a group with `noise`.
    fn sigmas(noise: &mut dyn FnMut() -> f64) -> (f64, f64) {
        let g = group(10.0, 45.0, 1.0, |_| 3.0, 6.0, 0.0, 10, 360, false, noise);
        let s = solve(&g.acc, &[], &model(BiasModel::Const)).unwrap();
        let per_rev: Vec<f64> = g
            .revolutions
            .iter()
            .map(|r| solve(r, &[], &model(BiasModel::Const)).unwrap().azimuth_rad)
            .collect();
        (
            s.azimuth_sigma_rad.unwrap(),
            batch_means_sigma_rad(&per_rev).unwrap(),
        )
    }

    #[test]
    fn batch_means_agree_with_the_residuals_on_white_noise_and_not_on_correlated_noise() {
        // White noise: the ratio batch/residual has the spread of a χ with 9 dof (≈ 24 %), so
        // its mean over 16 groups is 1 within ±6 % (one σ): accept 0.85 to 1.15.
        let mut ratio = 0.0;
        for seed in 0..16 {
            let mut n = gauss(100 + seed);
            let (r, b) = sigmas(&mut || 0.3 * n());
            ratio += b / r / 16.0;
        }
        assert!((0.85..1.15).contains(&ratio), "white: {ratio}");
        // AR(1) noise with ρ = 0.99 per sample (correlated over ~100 samples, a quarter turn):
        // the variance of a mean is (1 + ρ)/(1 − ρ) ≈ 199 times the white one, so the residual
        // σ is optimistic by about √199 ≈ 14; the batch means see it (ratio well above 3).
        let mut n = gauss(7);
        let mut x = 0.0;
        let rho: f64 = 0.99;
        let (r, b) = sigmas(&mut || {
            x = rho * x + (1.0 - rho * rho).sqrt() * 0.3 * n();
            x
        });
        assert!(b / r > 3.0, "correlated: batch {b} residual {r}");
    }

    #[test]
    fn revolutions_merge_into_the_group() {
        let g = group(
            200.0,
            10.0,
            1.0,
            |t| t * 1e-4,
            3.0,
            30.0,
            3,
            50,
            false,
            &mut || 0.0,
        );
        let mut merged = CarouselAccumulator::new(g.acc.origin_s(), g.acc.offset_dph());
        for r in &g.revolutions {
            merged.merge(r).unwrap();
        }
        let a = solve(&merged, &[], &model(BiasModel::Linear)).unwrap();
        let b = solve(&g.acc, &[], &model(BiasModel::Linear)).unwrap();
        assert!((a.azimuth_rad - b.azimuth_rad).abs() < 1e-12);
        let other = CarouselAccumulator::new(0.0, 0.0);
        assert!(matches!(
            merged.merge(&other),
            Err(CoreError::InvalidParameter { .. })
        ));
        // Each revolution alone gives the azimuth.
        for r in &g.revolutions {
            let s = solve(r, &[], &model(BiasModel::Linear)).unwrap();
            assert!(dangle(deg(s.azimuth_rad), 200.0).abs() < 1e-9);
        }
    }

    #[test]
    fn batch_means_sigma_is_the_scatter_over_root_n() {
        let expected = 0.1 / 3f64.sqrt();
        let s = batch_means_sigma_rad(&[0.1, 0.2, 0.3]).unwrap();
        assert!((s - expected).abs() < 1e-15);
        let tau = 2.0 * core::f64::consts::PI;
        let s = batch_means_sigma_rad(&[tau - 0.1, 0.0, 0.1]).unwrap();
        assert!((s - expected).abs() < 1e-12, "{s}");
        assert_eq!(batch_means_sigma_rad(&[0.1, 0.2]), None);
        assert!((batch_means_sigma(&[1.0, 2.0, 3.0]).unwrap() - 1.0 / 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let mut acc = CarouselAccumulator::new(0.0, 0.0);
        assert!(matches!(
            acc.push(&Axis::horizontal_deg(0.0), 0.0, f64::NAN),
            Err(CoreError::NonFinite { index: 0 })
        ));
        assert!(matches!(
            solve(&acc, &[], &model(BiasModel::Const)),
            Err(CoreError::TooFewObservations { got: 0, need: 3 })
        ));
        // All samples at one angle: the horizontal plane is not spanned.
        for i in 0..10 {
            acc.push(&Axis::horizontal_deg(45.0), f64::from(i), 1.0)
                .unwrap();
        }
        assert!(matches!(
            solve(&acc, &[], &model(BiasModel::Const)),
            Err(CoreError::DegenerateGeometry { .. })
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Exact recovery over A, φ, rate, start angle, bias and scale: the azimuth and latitude
        /// do not depend on the bias or the scale factor.
        #[test]
        fn recovers_any_site_rate_start_bias_and_scale(
            a in 0.0f64..360.0,
            phi in -80.0f64..80.0,
            rate in prop_oneof![-60.0f64..-0.5, 0.5f64..60.0],
            start in -720.0f64..720.0,
            b in -1000.0f64..1000.0,
            k in 0.5f64..2.0,
        ) {
            let g = group(a, phi, k, |_| b, rate, start, 2, 72, true, &mut || 0.0);
            let s = solve(&g.acc, &g.dwells, &model(BiasModel::ConstHv)).unwrap();
            prop_assert!(dangle(deg(s.azimuth_rad), a).abs() < 1e-9);
            prop_assert!((deg(s.latitude_rad.unwrap()) - phi).abs() < 1e-9);
            prop_assert!((s.scale.unwrap() - k).abs() < 1e-9);
            let iq = g.acc.demodulate().unwrap();
            prop_assert!(dangle(deg(iq.azimuth_rad), a).abs() < 1e-9);
        }
    }
}
