//! The Cramér–Rao bound of a carousel (continuous rotation) schedule, and the search for the
//! rotation rate that minimises it in a time budget (docs/accuracy.md §8).
//!
//! # The cycle
//! A carousel cycle ([`Cyclogram::rotation`]) is laid out on the simulator's row grid
//! (`gyrocompass_sim::timeline`): a spin-up move of the re-homing time
//! ([`timeline::rehome_move_s`]), then the rotation's rows, `revolutions · 360/|rate|` seconds in
//! whole samples, then the static steps of `sequence` as in indexing (a move from where the
//! rotation ended by the simulator's rule, `table_settle_s`, the dwell, the processing's settling
//! cut and the reduction's weights). A sample of the turning table is the mean of the rate over
//! its interval 1/f (the white noise of a sample, (60 N)² f, is that of an interval mean), so its
//! signal is g_x·mean cos θ + g_y·mean sin θ over the angle it covers.
//!
//! # Bins
//! The rotation is cut into bins of whole samples covering at most `bin_deg` of turn each (at
//! least one sample; at most [`MAX_BINS`] bins). A bin's mean rate follows the linear model
//! with the row [bias terms, mean cos θ, mean sin θ, 0] whose means over the bin are exact:
//! (sin θ₂ − sin θ₁)/(θ₂ − θ₁) and (cos θ₁ − cos θ₂)/(θ₂ − θ₁), the bias polynomial's mean over
//! the bin's time likewise. A bin is a dwell of equal weights for [`dwell_covariance`], which
//! sums the noise's covariance over its samples exactly (white, flicker bank, Gauss–Markov,
//! random walk, drift, rate quantization); the angle quantization of contiguous bins shares
//! their boundary, −(3600 Q)²/(T_i T_j) between neighbours. The static dwells follow as in
//! [`crate::predict`]. The bound is (Hᵀ C⁻¹ H)⁻¹ propagated to A and φ at the true g. Bins lose
//! the variation of cos θ inside them (the information falls by sinc²(δ/2) for a bin of δ), so
//! the bound of the bins converges to the bound of the samples from above as δ shrinks
//! (1 − 3·10⁻⁴ in σ at 5°), and is that bound when a bin is one sample.
//!
//! # White noise
//! With white noise of PSD q ((°/h)² s: a sample of Δt has σ² = q/Δt), a constant bias and whole
//! revolutions, Σ cos θ = Σ sin θ = Σ cos θ sin θ = 0 and Σ cos² θ = Σ sin² θ = n/2 over the
//! bins, so σ(g_x) = σ(g_y) = √(2q/T)/sinc(δ/2) and σ_A = σ(g_x)/|g_h|: four positions of T/4
//! each without their moves.

use gyrocompass_core::earth::{Site, SiteDeg};
use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::geometry::{Axis, Orientation};
use gyrocompass_core::reduction::preaverage_window;
use gyrocompass_pipeline::cyclogram::{
    CyclogramFile, MoveTime, PositionSpec, Rotation, StepSpec, MAX_ROTATION_RATE_DPS,
    ROTATION_LABEL,
};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::timeline::{self, Move};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::covariance::dwell_covariance;
use crate::estimators::Estimator;
use crate::gls::{AngleSigmas, Gls};
use crate::noise::NoiseModel;
use crate::predict::{check_geometry, Bound, EstimatorPrediction, Geometry, Prediction};
use crate::process_gls;
use crate::schedule::{reduction_weights, DwellTiming, Schedule, ScheduleOptions};
use crate::AccuracyError;
use gyrocompass_pipeline::carousel::CarouselGroup;
use gyrocompass_pipeline::pipeline::ProcessOptions;

/// The bin rule, shared with the GLS of `process` (the pipeline cuts a group's turning rows
/// by it as they arrive).
pub use gyrocompass_pipeline::carousel::{BinOptions, DEFAULT_BIN_DEG, MAX_BINS};

/// What a row of the linear model measures.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RowKind {
    /// A rotation bin: the mean sensing direction over it ((mean cos θ, mean sin θ, 0), exact,
    /// for the bound; the mean of its rows' interval directions for a processed group).
    Turning([f64; 3]),
    /// A static dwell at an axis.
    Static(Axis),
}

/// One row: what it measures and the time interval it covers, s from the cycle start.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Row {
    kind: RowKind,
    start_s: f64,
    end_s: f64,
}

impl Row {
    fn vertical(&self) -> bool {
        matches!(self.kind, RowKind::Static(a) if a.orientation() == Orientation::Vertical)
    }

    /// The sensing direction's components (x, y, z) as the row sees them.
    fn direction(&self) -> [f64; 3] {
        match self.kind {
            RowKind::Turning(d) => d,
            RowKind::Static(a) => a.unit_vector(),
        }
    }
}

/// One carousel cycle cut into bins and static dwells.
#[derive(Debug, Clone)]
pub struct CarouselSchedule {
    /// The bins (first; their `position` is `usize::MAX`, no cyclogram position) and the static
    /// dwells, as dwells of [`crate::covariance`].
    pub schedule: Schedule,
    rows: Vec<Row>,
    /// Number of rotation bins (the first rows).
    pub bins: usize,
    /// Samples per bin (the last bin may have fewer).
    pub samples_per_bin: usize,
    /// Turn of one bin, degrees.
    pub bin_deg: f64,
    /// Samples of the rotation.
    pub rotation_samples: usize,
    /// The rotation.
    pub rotation: Rotation,
}

impl CarouselSchedule {
    /// Lays out one cycle of the carousel `cyclogram`.
    ///
    /// # Errors
    /// [`AccuracyError::Invalid`] for an indexing cyclogram, bad options, a cycle of more than
    /// [`crate::schedule::MAX_CYCLE_SAMPLES`] samples, or a rotation of fewer than three samples.
    pub fn new(
        cyclogram: &Cyclogram,
        options: &ScheduleOptions,
        bins: &BinOptions,
    ) -> Result<Self, AccuracyError> {
        let rotation = cyclogram
            .rotation()
            .ok_or_else(|| {
                AccuracyError::invalid("cyclogram", "is not a carousel (it has no rotation)")
            })?
            .clone();
        options.check()?;
        let f = options.rate_hz;
        if !(bins.bin_deg.is_finite() && bins.bin_deg > 0.0) || bins.max_bins == 0 {
            return Err(AccuracyError::invalid(
                "bin_deg",
                "must be a positive angle, with at least one bin",
            ));
        }
        let spin_up_s = timeline::rehome_move_s(cyclogram.move_s(), options.rehome_s);
        let rotation_rows = timeline::rows_f64(rotation.duration_s(), f);
        let (move_rows, other_rows) =
            timeline::cycle_rows(cyclogram, f, 0.0, options.table_settle_s);
        let total = rotation_rows + move_rows + other_rows + timeline::rows_f64(spin_up_s, f);
        if total.is_nan() || total > crate::schedule::MAX_CYCLE_SAMPLES {
            return Err(AccuracyError::invalid(
                "cyclogram",
                &format!(
                    "one cycle has {total:.3e} samples at {f} Hz, more than the limit of {:.0e} (fewer revolutions, shorter dwells or a lower rate)",
                    crate::schedule::MAX_CYCLE_SAMPLES
                ),
            ));
        }
        let n_rot = rotation_rows as usize;
        if n_rot < 3 {
            return Err(AccuracyError::invalid(
                "rotation",
                "the rotation has fewer than three samples",
            ));
        }
        let sample_deg = rotation.rate_dps.abs() / f;
        let m = bins.samples_per_bin(sample_deg, n_rot);
        let mut row = timeline::move_rows(spin_up_s, f);
        let t0 = row as f64 / f;
        let mut dwells = Vec::new();
        let mut rows = Vec::new();
        let mut a = 0;
        while a < n_rot {
            let b = (a + m).min(n_rot);
            let (s1, s2) = (a as f64 / f, b as f64 / f);
            let th1 = rotation.theta_deg_at(s1).to_radians();
            let th2 = rotation.theta_deg_at(s2).to_radians();
            let d = th2 - th1;
            rows.push(Row {
                kind: RowKind::Turning([
                    (th2.sin() - th1.sin()) / d,
                    (th1.cos() - th2.cos()) / d,
                    0.0,
                ]),
                start_s: t0 + s1,
                end_s: t0 + s2,
            });
            dwells.push(DwellTiming {
                position: usize::MAX,
                axis: Axis::horizontal_deg(rotation.theta_deg_at(0.5 * (s1 + s2))),
                first_s: t0 + (a as f64 + 0.5) / f,
                interval_s: 1.0 / f,
                weights: vec![1.0 / (b - a) as f64; b - a],
            });
            a = b;
        }
        let n_bins = dwells.len();
        row += n_rot as u64;
        let end_deg = rotation.theta_deg_at(n_rot as f64 / f);
        let mut previous = (end_deg, 0.0);
        let window = preaverage_window(options.preaverage_s, 1.0 / f);
        for (i, step) in cyclogram.steps().iter().enumerate() {
            let p = &cyclogram.positions()[step.position];
            let to = (p.theta_deg, p.elevation_deg);
            let move_s = Move::between(previous, to).nominal_s(cyclogram.move_s());
            previous = to;
            row += timeline::move_rows(move_s, f) + timeline::rows(options.table_settle_s, f);
            let n = timeline::dwell_rows(step.dwell_s, f);
            let t_first = timeline::row_time_s(row, f);
            let cut = ((options.settle_cut_s * f).ceil() as u64).min(n);
            let used = (n - cut) as usize;
            if used < 2 {
                return Err(AccuracyError::invalid(
                    &format!("sequence[{i}]"),
                    "the dwell has fewer than two samples after the settling cut",
                ));
            }
            let first_s = t_first + cut as f64 / f;
            rows.push(Row {
                kind: RowKind::Static(p.axis()),
                start_s: first_s - 0.5 / f,
                end_s: first_s + (used as f64 - 0.5) / f,
            });
            dwells.push(DwellTiming {
                position: step.position,
                axis: p.axis(),
                first_s,
                interval_s: 1.0 / f,
                weights: reduction_weights(used, options.reduction, window),
            });
            row += n;
        }
        Ok(Self {
            schedule: Schedule {
                dwells,
                cycle_s: row as f64 / f,
                measurement_s: n_rot as f64 / f + cyclogram.dwell_total_s(),
            },
            rows,
            bins: n_bins,
            samples_per_bin: m,
            bin_deg: m as f64 * sample_deg,
            rotation_samples: n_rot,
            rotation,
        })
    }

    /// The schedule of a processed carousel group (docs/method.md §6.7): its bins of turning
    /// rows (each a dwell of equal weights, its mean direction as the pipeline measured it),
    /// then its static dwells as [`crate::process_gls`] times them, in s after the group's
    /// first turning row.
    ///
    /// # Errors
    /// [`AccuracyError::Invalid`] for an indexing cyclogram, a group without bins, or a bin
    /// whose time step is not positive.
    pub fn of_group(
        group: &CarouselGroup<'_>,
        options: &ProcessOptions,
    ) -> Result<Self, AccuracyError> {
        let rotation = options
            .cyclogram
            .rotation()
            .ok_or_else(|| {
                AccuracyError::invalid("cyclogram", "is not a carousel (it has no rotation)")
            })?
            .clone();
        let Some(first) = group.bins.first() else {
            return Err(AccuracyError::invalid(
                "carousel group",
                "has no whole turn of turning rows",
            ));
        };
        let mut dwells = Vec::with_capacity(group.bins.len() + group.dwells.len());
        let mut rows = Vec::with_capacity(dwells.capacity());
        let mut turning = 0;
        for b in group.bins {
            if !(b.interval_s.is_finite() && b.interval_s > 0.0 && b.samples > 0) {
                return Err(AccuracyError::invalid(
                    "carousel group",
                    &format!(
                        "the turning rows from {} s have no positive time step",
                        b.first_s
                    ),
                ));
            }
            let first_s = b.first_s - group.origin_s;
            let n = b.samples as f64;
            rows.push(Row {
                kind: RowKind::Turning(b.direction),
                start_s: first_s - 0.5 * b.interval_s,
                end_s: first_s + (n - 0.5) * b.interval_s,
            });
            dwells.push(DwellTiming {
                position: usize::MAX,
                axis: Axis::horizontal_deg(b.direction[1].atan2(b.direction[0]).to_degrees()),
                first_s,
                interval_s: b.interval_s,
                weights: vec![1.0 / n; b.samples],
            });
            turning += b.samples;
        }
        let mut end_s = rows.last().map_or(0.0, |r| r.end_s);
        let mut measurement_s = end_s - rows[0].start_s;
        for d in group.dwells {
            let timing = process_gls::dwell_timing(d, options, group.origin_s);
            let dt = timing.interval_s;
            let (start, end) = (
                timing.first_s - 0.5 * dt,
                timing.first_s + (timing.weights.len() as f64 - 0.5) * dt,
            );
            rows.push(Row {
                kind: RowKind::Static(timing.axis),
                start_s: start,
                end_s: end,
            });
            measurement_s += end - start;
            end_s = end_s.max(end);
            dwells.push(timing);
        }
        Ok(Self {
            schedule: Schedule {
                dwells,
                cycle_s: end_s - rows[0].start_s,
                measurement_s,
            },
            rows,
            bins: group.bins.len(),
            samples_per_bin: first.samples,
            bin_deg: first.samples as f64 * rotation.rate_dps.abs() * first.interval_s,
            rotation_samples: turning,
            rotation,
        })
    }

    /// Whether the static steps measure g_z (a position out of the horizontal plane).
    fn has_z(&self) -> bool {
        self.rows.iter().any(|r| r.direction()[2].abs() > 1e-9)
    }

    /// The design matrix of bias polynomial degree `degree` (0, 1, 2), with a separate bias for
    /// the vertical dwells when `split_hv`; columns: bias terms, g_x, g_y[, g_z]. The vertical
    /// dwells' direction is divided by the scale ratio `k_ratio` (κ = k_h/k_v, 1 for the bound),
    /// as in [`crate::gls::design_matrix`].
    fn design(&self, degree: usize, split_hv: bool, k_ratio: f64) -> (DMatrix<f64>, usize) {
        let split = split_hv && self.rows.iter().any(Row::vertical);
        let nb = degree + 1 + usize::from(split);
        let nz = usize::from(self.has_z());
        let t_min = self
            .rows
            .iter()
            .map(|r| r.start_s)
            .fold(f64::INFINITY, f64::min);
        let t_max = self
            .rows
            .iter()
            .map(|r| r.end_s)
            .fold(f64::NEG_INFINITY, f64::max);
        let t_ref = 0.5 * (t_min + t_max);
        let h = DMatrix::from_fn(self.rows.len(), nb + 2 + nz, |i, j| {
            let r = &self.rows[i];
            if j <= degree {
                // Exact mean of ((t − t_ref)/1 h)^j over the row's interval.
                let (a, b) = ((r.start_s - t_ref) / 3600.0, (r.end_s - t_ref) / 3600.0);
                let k = j as i32 + 1;
                return (b.powi(k) - a.powi(k)) / (f64::from(k) * (b - a));
            }
            if j < nb {
                return f64::from(u8::from(r.vertical()));
            }
            let s = if r.vertical() { 1.0 / k_ratio } else { 1.0 };
            s * r.direction()[j - nb]
        });
        (h, nb)
    }

    /// The n×n noise covariance of the bins' and dwells' values, (°/h)², with the measured
    /// tilt's error when `noise` has an accelerometer noise (docs/accuracy.md §7: each
    /// horizontal row carries (k_h Ω sin φ)² n² 10⁻¹²/(2T), independent between rows).
    pub fn covariance(&self, noise: &NoiseModel, geometry: &Geometry) -> DMatrix<f64> {
        let mut c = self.gyro_covariance(noise);
        let n = noise.accel_noise_ug_per_rt_hz;
        if n > 0.0 {
            let vertical_dph = geometry.scale_h
                * gyrocompass_core::earth::earth_rate_dph()
                * geometry.latitude_deg.to_radians().sin();
            for (i, r) in self.rows.iter().enumerate() {
                if !r.vertical() {
                    let sigma = vertical_dph * n * 1e-6 / (2.0 * (r.end_s - r.start_s)).sqrt();
                    c[(i, i)] += sigma * sigma;
                }
            }
        }
        c
    }

    /// The gyro's part of [`CarouselSchedule::covariance`] (no tilt sensor): every noise term
    /// of [`dwell_covariance`] over the bins and dwells, and the angle quantization shared by
    /// contiguous bins.
    fn gyro_covariance(&self, noise: &NoiseModel) -> DMatrix<f64> {
        let mut c = dwell_covariance(noise, &self.schedule);
        if noise.quantization_deg > 0.0 {
            let q2 = (3600.0 * noise.quantization_deg).powi(2);
            for i in 1..self.bins {
                let (a, b) = (&self.rows[i - 1], &self.rows[i]);
                let v = -q2 / ((a.end_s - a.start_s) * (b.end_s - b.start_s));
                c[(i - 1, i)] += v;
                c[(i, i - 1)] += v;
            }
        }
        c
    }
}

/// The true g = (k_h Ω cos φ cos A, −k_h Ω cos φ sin A, k_v Ω sin φ) of `geometry`, °/h.
fn true_g(geometry: &Geometry) -> [f64; 3] {
    let site = Site::from_deg(SiteDeg {
        latitude_deg: geometry.latitude_deg,
        azimuth_deg: geometry.azimuth_deg,
    });
    let e = site
        .earth_rate_table_rad_s()
        .map(gyrocompass_core::units::rad_per_s_to_dph);
    [
        geometry.scale_h * e[0],
        geometry.scale_h * e[1],
        geometry.scale_v * e[2],
    ]
}

/// σ_A and σ_φ (radians) from the covariance of the unknowns, the g block starting at `nb`.
fn angle_sigmas(cov: &DMatrix<f64>, nb: usize, g: &[f64; 3]) -> (f64, Option<f64>) {
    let s = crate::gls::angles_at(cov, nb, cov.nrows() - nb == 3, g);
    (s.azimuth_sigma_rad, s.latitude_sigma_rad)
}

/// GLS of a processed carousel group: the solution and what the `carousel` block reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupSolution {
    /// Azimuth, latitude and their σ from GLS's covariance (the noise model's, not scaled by
    /// the residuals).
    pub angles: AngleSigmas,
    /// |g_h|, °/h.
    pub amplitude_dph: f64,
    /// 1σ of |g_h|, °/h.
    pub amplitude_sigma_dph: f64,
    /// The (horizontal) bias, °/h.
    pub bias_dph: f64,
    /// 1σ of the bias, °/h.
    pub bias_sigma_dph: f64,
    /// The fit's χ² = rᵀ C⁻¹ r of the residuals r under the noise model's covariance C, and
    /// its degrees of freedom (rows − unknowns): χ²/dof ≈ 1 when the model describes the gyro.
    pub chi2: (f64, usize),
}

/// Solves a processed carousel group by GLS under `noise` (docs/method.md §6.7): the rows of
/// [`CarouselSchedule::of_group`], their covariance as the bound's (every noise term of
/// [`dwell_covariance`] and the angle quantization of contiguous bins), and the bound's
/// unknowns (a constant bias, and one for the vertical dwells when there are any; g_x, g_y and
/// g_z with vertical information), the vertical rows divided by the scale ratio `k_ratio`.
///
/// # Errors
/// As [`CarouselSchedule::of_group`]; [`AccuracyError::Degenerate`] when the covariance is not
/// positive definite or the rows do not determine the unknowns.
pub fn solve_group(
    group: &CarouselGroup<'_>,
    options: &ProcessOptions,
    noise: &NoiseModel,
    k_ratio: f64,
) -> Result<GroupSolution, AccuracyError> {
    let model = BoundModel::default();
    let schedule = CarouselSchedule::of_group(group, options)?;
    let (h, nb) = schedule.design(model.degree, model.split_hv, k_ratio);
    let chol = crate::gls::cholesky(
        &schedule.gyro_covariance(noise),
        "the covariance of the group's bins and dwells",
    )?;
    let bias_model = if nb == 2 {
        BiasModel::ConstHv
    } else {
        BiasModel::Const
    };
    let gls = Gls::from_design(&h, &chol, bias_model, nb, h.ncols() - nb == 3)?;
    let values: Vec<f64> = group
        .bins
        .iter()
        .map(|b| b.rate_dph)
        .chain(group.dwells.iter().map(|d| d.value_dph))
        .collect();
    let x = gls.unknowns(&values);
    let g = gls.g_of(&x);
    let c = &gls.covariance;
    let residuals = DVector::from_column_slice(&values) - &h * &x;
    let chi2 = residuals.dot(&chol.solve(&residuals));
    let dof = values.len().saturating_sub(h.ncols());
    let amplitude_dph = g[0].hypot(g[1]);
    let var_amplitude = (g[0] * g[0] * c[(nb, nb)]
        + 2.0 * g[0] * g[1] * c[(nb, nb + 1)]
        + g[1] * g[1] * c[(nb + 1, nb + 1)])
        / (amplitude_dph * amplitude_dph);
    Ok(GroupSolution {
        angles: gls.angles_at(&g),
        amplitude_dph,
        amplitude_sigma_dph: var_amplitude.max(0.0).sqrt(),
        bias_dph: x[0],
        bias_sigma_dph: c[(0, 0)].max(0.0).sqrt(),
        chi2: (chi2, dof),
    })
}

/// The bias model of the bound: its polynomial degree and whether the vertical dwells have a
/// bias of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoundModel {
    /// 0 (constant), 1 (linear) or 2 (quadratic) in time.
    pub degree: usize,
    /// A separate bias for the vertical dwells (when there are any).
    pub split_hv: bool,
}

impl Default for BoundModel {
    /// A constant bias, and one for the vertical dwells: the model of the indexing bound.
    fn default() -> Self {
        Self {
            degree: 0,
            split_hv: true,
        }
    }
}

impl BoundModel {
    /// The model of a least-squares bias model (`const-hv`: split, the others: not).
    pub fn of(model: BiasModel) -> Self {
        match model {
            BiasModel::Const => Self {
                degree: 0,
                split_hv: false,
            },
            BiasModel::ConstHv => Self {
                degree: 0,
                split_hv: true,
            },
            BiasModel::Linear => Self {
                degree: 1,
                split_hv: false,
            },
            BiasModel::Quadratic => Self {
                degree: 2,
                split_hv: false,
            },
        }
    }
}

/// A carousel schedule with its noise covariance, ready for bounds and estimator σ.
#[derive(Debug, Clone)]
pub struct CarouselSetup {
    /// The binned schedule.
    pub schedule: CarouselSchedule,
    /// The covariance of the rows' values, (°/h)².
    pub covariance: DMatrix<f64>,
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

impl CarouselSetup {
    /// The setup of the carousel `cyclogram` under `noise` at `geometry`.
    ///
    /// # Errors
    /// As [`CarouselSchedule::new`]; [`AccuracyError::Degenerate`] when the covariance is not
    /// positive definite (no white term).
    pub fn new(
        cyclogram: &Cyclogram,
        noise: &NoiseModel,
        geometry: &Geometry,
        options: &ScheduleOptions,
        bins: &BinOptions,
    ) -> Result<Self, AccuracyError> {
        noise.validate()?;
        check_geometry(geometry)?;
        let schedule = CarouselSchedule::new(cyclogram, options, bins)?;
        let covariance = schedule.covariance(noise, geometry);
        let chol = crate::gls::cholesky(&covariance, "the covariance of the rotation's samples")?;
        Ok(Self {
            schedule,
            covariance,
            chol,
        })
    }

    /// The Cramér–Rao bound (σ_A, σ_φ) in radians of `model` at `geometry`.
    ///
    /// # Errors
    /// [`AccuracyError::Degenerate`] when the rows do not determine the unknowns.
    pub fn bound_rad(
        &self,
        model: BoundModel,
        geometry: &Geometry,
    ) -> Result<(f64, Option<f64>), AccuracyError> {
        let (h, nb) = self.schedule.design(model.degree, model.split_hv, 1.0);
        let gls = Gls::from_design(&h, &self.chol, BiasModel::Const, nb, h.ncols() - nb == 3)?;
        Ok(angle_sigmas(&gls.covariance, nb, &true_g(geometry)))
    }

    /// σ (radians) of unweighted per-sample least squares with `model`: every bin and dwell
    /// weighted by its number of samples, covariance (HᵀWH)⁻¹ HᵀW C W H (HᵀWH)⁻¹.
    ///
    /// # Errors
    /// As [`CarouselSetup::bound_rad`].
    pub fn least_squares_rad(
        &self,
        model: BoundModel,
        geometry: &Geometry,
    ) -> Result<(f64, Option<f64>), AccuracyError> {
        let (h, nb) = self.schedule.design(model.degree, model.split_hv, 1.0);
        let mut wh = h.clone();
        for (i, d) in self.schedule.schedule.dwells.iter().enumerate() {
            let w = d.weights.len() as f64;
            wh.row_mut(i).scale_mut(w);
        }
        let inv = crate::gls::invert(h.transpose() * &wh)?;
        let middle = wh.transpose() * &self.covariance * &wh;
        let cov = &inv * middle * &inv;
        Ok(angle_sigmas(&cov, nb, &true_g(geometry)))
    }

    /// The prediction in the format of [`crate::predict::Prediction`]: `paper` cannot run on a
    /// carousel (null), `lsq-*` are per-sample least squares, `gls` attains the bound.
    ///
    /// # Errors
    /// As [`CarouselSetup::bound_rad`].
    pub fn prediction(&self, geometry: &Geometry) -> Result<Prediction, AccuracyError> {
        let cos_phi = geometry.latitude_deg.to_radians().cos();
        let bound_model = BoundModel::default();
        let (ba, bp) = self.bound_rad(bound_model, geometry)?;
        let estimators = Estimator::ALL
            .into_iter()
            .map(|kind| {
                let s = match kind {
                    Estimator::Paper => None,
                    Estimator::Lsq(m) => self.least_squares_rad(BoundModel::of(m), geometry).ok(),
                    Estimator::Gls => Some((ba, bp)),
                };
                let a = s.map(|s| s.0.to_degrees());
                EstimatorPrediction {
                    name: kind.name(),
                    azimuth_sigma_deg: a,
                    azimuth_sigma_secphi_deg: a.map(|a| a * cos_phi),
                    latitude_sigma_deg: s.and_then(|s| s.1).map(f64::to_degrees),
                    azimuth_sigma_over_crlb: s.map(|s| s.0 / ba),
                }
            })
            .collect();
        let has_vertical = self.schedule.rows.iter().any(Row::vertical);
        let bins = self.schedule.bins;
        Ok(Prediction {
            estimators,
            crlb: Bound {
                bias_model: if has_vertical { "const-hv" } else { "const" },
                azimuth_sigma_deg: ba.to_degrees(),
                azimuth_sigma_secphi_deg: ba.to_degrees() * cos_phi,
                latitude_sigma_deg: bp.map(f64::to_degrees),
            },
            dwell_sigma_dph: (bins..self.covariance.nrows())
                .map(|i| self.covariance[(i, i)].sqrt())
                .collect(),
            measurement_s: self.schedule.schedule.measurement_s,
            cycle_s: self.schedule.schedule.cycle_s,
        })
    }

    /// The rotation's part of the report (`carousel` of the JSON).
    pub fn info(&self) -> CarouselInfo {
        let s = &self.schedule;
        CarouselInfo {
            rate_dps: s.rotation.rate_dps,
            start_deg: s.rotation.start_deg,
            revolutions: s.rotation.revolutions,
            rotation_s: s.rotation_samples as f64 * s.schedule.dwells[0].interval_s,
            bins: s.bins,
            samples_per_bin: s.samples_per_bin,
            bin_deg: s.bin_deg,
            bin_sigma_dph: self.covariance[(0, 0)].sqrt(),
            static_dwells: s.schedule.dwells.len() - s.bins,
        }
    }
}

/// The rotation of a carousel prediction (`carousel` of the JSON).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CarouselInfo {
    /// Table rate, °/s.
    pub rate_dps: f64,
    /// θ at the start of the rotation, degrees.
    pub start_deg: f64,
    /// Whole turns.
    pub revolutions: u32,
    /// Time of the rotation's samples, s.
    pub rotation_s: f64,
    /// Number of bins of the rotation.
    pub bins: usize,
    /// Samples per bin.
    pub samples_per_bin: usize,
    /// Turn of one bin, degrees.
    pub bin_deg: f64,
    /// 1σ of the first bin's mean rate, °/h.
    pub bin_sigma_dph: f64,
    /// Number of static dwells after the rotation (`dwell_sigma_dph` holds their σ).
    pub static_dwells: usize,
}

/// A carousel prediction: the indexing prediction's fields and the rotation's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CarouselPrediction {
    /// Per estimator, the bound, the static dwells' σ, the times.
    #[serde(flatten)]
    pub prediction: Prediction,
    /// The rotation.
    pub carousel: CarouselInfo,
}

/// The document of `predict --format json` (and of the Python `predict`): the indexing
/// report's fields, and `carousel` for a carousel cyclogram.
#[derive(Debug, Serialize)]
pub struct PredictDocument<'a> {
    /// The prediction's fields, as for an indexing cyclogram.
    #[serde(flatten)]
    pub report: crate::predict::PredictReport<'a>,
    /// The rotation, for a carousel cyclogram.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carousel: Option<&'a CarouselInfo>,
}

/// Predicts the bound and the estimators' σ of the carousel `cyclogram` (with the default
/// bins): the function whose σ Monte Carlo compares its scatter with.
///
/// # Errors
/// As [`CarouselSetup::new`] and [`CarouselSetup::bound_rad`].
pub fn predict(
    cyclogram: &Cyclogram,
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &ScheduleOptions,
) -> Result<CarouselPrediction, AccuracyError> {
    predict_binned(cyclogram, noise, geometry, options, &BinOptions::default())
}

/// [`predict`] with bins of at most `bins.bin_deg` (`predict --bin-deg`).
///
/// # Errors
/// As [`predict`].
pub fn predict_binned(
    cyclogram: &Cyclogram,
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &ScheduleOptions,
    bins: &BinOptions,
) -> Result<CarouselPrediction, AccuracyError> {
    let setup = CarouselSetup::new(cyclogram, noise, geometry, options, bins)?;
    Ok(CarouselPrediction {
        prediction: setup.prediction(geometry)?,
        carousel: setup.info(),
    })
}

/// The carousel cyclogram of `revolutions` turns in `rotation_s` seconds from `start_deg`,
/// followed by `statics` (label, position, dwell s).
///
/// # Errors
/// [`AccuracyError::Invalid`] when the cyclogram does not validate (e.g. a rate out of range).
pub fn carousel_cyclogram(
    name: &str,
    rotation_s: f64,
    revolutions: u32,
    start_deg: f64,
    statics: &[(String, PositionSpec, f64)],
    move_s: MoveTime,
) -> Result<Cyclogram, AccuracyError> {
    let dwell_s = statics.first().map_or(60.0, |s| s.2);
    let file = CyclogramFile {
        name: Some(name.to_string()),
        dwell_s,
        move_s,
        sequence: statics
            .iter()
            .map(|(l, _, d)| {
                if *d == dwell_s {
                    StepSpec::Label(l.clone())
                } else {
                    StepSpec::Detailed {
                        label: l.clone(),
                        dwell_s: Some(*d),
                    }
                }
            })
            .collect(),
        positions: statics
            .iter()
            .map(|(l, p, _)| (l.clone(), p.clone()))
            .collect(),
        rotation: Some(Rotation {
            rate_dps: 360.0 * f64::from(revolutions) / rotation_s,
            start_deg,
            revolutions,
            label: ROTATION_LABEL.to_string(),
        }),
    };
    Cyclogram::from_file(file, name)
        .map_err(|e| AccuracyError::invalid("cyclogram", &e.to_string()))
}

/// The span of a carousel cycle from the rotation's start to the last dwell's end, s: the
/// rotation, then each static step's move (from where the rotation ended), settling and dwell.
pub fn span_s(cyclogram: &Cyclogram, schedule: &ScheduleOptions) -> f64 {
    let Some(r) = cyclogram.rotation() else {
        return 0.0;
    };
    let mut t = r.duration_s();
    let mut previous = (r.theta_deg_at(r.duration_s()), 0.0);
    for s in cyclogram.steps() {
        let p = &cyclogram.positions()[s.position];
        let to = (p.theta_deg, p.elevation_deg);
        t += Move::between(previous, to).nominal_s(cyclogram.move_s())
            + schedule.table_settle_s
            + s.dwell_s;
        previous = to;
    }
    t
}

/// What the rate search tries.
#[derive(Debug, Clone, PartialEq)]
pub struct CarouselSearch {
    /// Time from the rotation's start to the last dwell's end, s (the indexing budget).
    pub budget_s: f64,
    /// Fastest table rate, °/s.
    pub max_rate_dps: f64,
    /// Static steps after the rotation (label, position, dwell s), e.g. up and down.
    pub statics: Vec<(String, PositionSpec, f64)>,
    /// Move times of the table.
    pub move_s: MoveTime,
    /// Sampling, settling and reduction.
    pub schedule: ScheduleOptions,
    /// Binning.
    pub bins: BinOptions,
    /// Weight of σ_φ in the objective σ_A + w σ_φ.
    pub latitude_weight: f64,
}

/// One carousel evaluated by the search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CarouselCandidate {
    /// The cyclogram.
    #[serde(skip)]
    pub cyclogram: Cyclogram,
    /// Table rate, °/s.
    pub rate_dps: f64,
    /// Whole turns.
    pub revolutions: u32,
    /// Time of the rotation, s.
    pub rotation_s: f64,
    /// Dwell of each static step, s.
    pub static_dwell_s: Vec<f64>,
    /// First sample of the rotation to the end of the last dwell, s.
    pub span_s: f64,
    /// The bound on σ_A, degrees.
    pub azimuth_sigma_deg: f64,
    /// The bound on σ_φ, degrees.
    pub latitude_sigma_deg: Option<f64>,
    /// σ_A + w σ_φ.
    pub objective: f64,
}

/// The revolutions tried for at most `max` turns: 1…8, then a geometric grid (×√2), then the
/// whole numbers between the best's grid neighbours (see [`search`]).
fn revolution_grid(max: u32) -> Vec<u32> {
    let mut r: Vec<u32> = (1..=max.min(8)).collect();
    let mut x = 8.0f64;
    while (x * std::f64::consts::SQRT_2).round() <= f64::from(max) {
        x *= std::f64::consts::SQRT_2;
        r.push(x.round() as u32);
    }
    if max > 8 && r.last() != Some(&max) {
        r.push(max);
    }
    r.dedup();
    r
}

/// Searches the whole numbers of revolutions that fit the budget (rate = 360 R / T_rot up to
/// `max_rate_dps`) for the smallest bound: a grid, then every R between the best's neighbours.
///
/// # Errors
/// [`AccuracyError::Invalid`] when the static steps leave no room for a turn, or nothing is
/// within the rate limits; errors of [`CarouselSetup::new`].
pub fn search(
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &CarouselSearch,
) -> Result<(CarouselCandidate, usize), AccuracyError> {
    if !(options.max_rate_dps.is_finite()
        && options.max_rate_dps > 0.0
        && options.max_rate_dps <= MAX_ROTATION_RATE_DPS)
    {
        return Err(AccuracyError::invalid(
            "max-rate",
            &format!("must be within (0, {MAX_ROTATION_RATE_DPS}] °/s"),
        ));
    }
    // The static part's time: probe with one turn.
    let probe = carousel_cyclogram(
        "probe",
        options.budget_s,
        1,
        0.0,
        &options.statics,
        options.move_s,
    )?;
    let static_s = span_s(&probe, &options.schedule) - options.budget_s;
    let rotation_s = (options.budget_s - static_s).floor();
    if rotation_s < 3.0 {
        return Err(AccuracyError::invalid(
            "budget",
            "the static steps leave no time for the rotation",
        ));
    }
    let max_rev = (options.max_rate_dps * rotation_s / 360.0).floor();
    let min_rev = (gyrocompass_pipeline::cyclogram::MIN_ROTATION_RATE_DPS * rotation_s / 360.0)
        .ceil()
        .max(1.0);
    if max_rev < min_rev || max_rev > f64::from(u32::MAX) {
        return Err(AccuracyError::invalid(
            "max-rate",
            "no whole number of revolutions fits the budget at that rate",
        ));
    }
    let max_rev = max_rev as u32;
    let mut evaluated = std::collections::BTreeMap::<u32, CarouselCandidate>::new();
    let mut eval = |r: u32| -> Result<f64, AccuracyError> {
        if let Some(c) = evaluated.get(&r) {
            return Ok(c.objective);
        }
        let c = carousel_cyclogram(
            "carousel",
            rotation_s,
            r,
            0.0,
            &options.statics,
            options.move_s,
        )?;
        let setup = CarouselSetup::new(&c, noise, geometry, &options.schedule, &options.bins)?;
        let (a, p) = setup.bound_rad(BoundModel::default(), geometry)?;
        let cand = CarouselCandidate {
            rate_dps: c.rotation().map_or(0.0, |r| r.rate_dps),
            revolutions: r,
            rotation_s,
            static_dwell_s: options.statics.iter().map(|s| s.2).collect(),
            span_s: span_s(&c, &options.schedule),
            azimuth_sigma_deg: a.to_degrees(),
            latitude_sigma_deg: p.map(f64::to_degrees),
            objective: a.to_degrees() + options.latitude_weight * p.map_or(0.0, f64::to_degrees),
            cyclogram: c,
        };
        let o = cand.objective;
        evaluated.insert(r, cand);
        Ok(o)
    };
    let grid: Vec<u32> = revolution_grid(max_rev)
        .into_iter()
        .filter(|&r| f64::from(r) >= min_rev)
        .collect();
    let mut best = (f64::INFINITY, 0usize);
    for (i, &r) in grid.iter().enumerate() {
        let o = eval(r)?;
        if o < best.0 {
            best = (o, i);
        }
    }
    let lo = grid[best.1.saturating_sub(1)];
    let hi = grid[(best.1 + 1).min(grid.len() - 1)];
    for r in lo..=hi {
        eval(r)?;
    }
    let n = evaluated.len();
    let best = evaluated
        .into_values()
        .min_by(|a, b| a.objective.total_cmp(&b.objective))
        .ok_or_else(|| AccuracyError::invalid("budget", "no carousel fits"))?;
    Ok((best, n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocompass_core::earth::earth_rate_dph;

    fn geometry(latitude_deg: f64, azimuth_deg: f64) -> Geometry {
        Geometry {
            latitude_deg,
            azimuth_deg,
            scale_h: 1.0,
            scale_v: 1.0,
        }
    }

    fn carousel(rate_dps: f64, start_deg: f64, revolutions: u32, statics: &str) -> Cyclogram {
        Cyclogram::from_toml_str(
            &format!(
                "dwell_s = 120\nrotation = {{ rate_dps = {rate_dps}, start_deg = {start_deg}, revolutions = {revolutions} }}\n{statics}"
            ),
            "c",
        )
        .unwrap()
    }

    fn white(n: f64) -> NoiseModel {
        NoiseModel {
            arw_deg_per_rt_h: n,
            ..NoiseModel::default()
        }
    }

    fn bound_deg(c: &Cyclogram, noise: &NoiseModel, g: &Geometry, bins: &BinOptions) -> f64 {
        let s = CarouselSetup::new(c, noise, g, &ScheduleOptions::default(), bins).unwrap();
        s.bound_rad(BoundModel::default(), g)
            .unwrap()
            .0
            .to_degrees()
    }

    #[test]
    fn white_noise_is_the_closed_form() {
        // Hand computation: N = 0.01 °/√h is q = (60·0.01)² = 0.36 (°/h)²·s. 2 °/s for 5 turns:
        // T = 900 s, σ(g_x) = √(2q/T) = √(0.72/900) = 0.028284 °/h. At φ = 40°, |g_h| = Ω cos 40°
        // = 11.5222 °/h, σ_A = 0.028284/11.5222 rad = 0.14065°. A bin of δ degrees keeps
        // sinc(δ/2) of the signal: 1 sample = 2° → ×1/0.999949; 5° bins hold 2 samples, 4°.
        let c = carousel(2.0, 0.0, 5, "");
        let g = geometry(40.0, 33.0);
        let q = 0.36;
        let t: f64 = 900.0;
        let closed = (2.0 * q / t).sqrt() / (earth_rate_dph() * 40f64.to_radians().cos());
        assert!((closed.to_degrees() - 0.14065).abs() < 5e-5);
        for (bin_deg, delta_deg) in [(2.0, 2.0), (5.0, 4.0), (20.0, 20.0)] {
            let delta = f64::to_radians(delta_deg) / 2.0;
            let sinc = delta.sin() / delta;
            let b = bound_deg(
                &c,
                &white(0.01),
                &g,
                &BinOptions {
                    bin_deg,
                    max_bins: MAX_BINS,
                },
            );
            assert!(
                (b / (closed / sinc).to_degrees() - 1.0).abs() < 1e-9,
                "{bin_deg}: {b}"
            );
        }
    }

    #[test]
    fn the_bins_converge_to_the_samples_bound() {
        // Flicker and random walk as well: the bins' bound decreases to the samples' (one
        // sample per bin, 1° at 10 Hz and 10 °/s) as the bins shrink, the gap ~ δ².
        let c = carousel(10.0, 0.0, 4, "sequence = [\"UP\", \"DN\"]\n[positions]\nUP = { elevation_deg = 90 }\nDN = { elevation_deg = -90 }\n");
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.01,
            bias_instability_dph: 0.05,
            rrw_dph_per_rt_h: 0.1,
            ..NoiseModel::default()
        };
        let g = geometry(50.0, 200.0);
        let options = ScheduleOptions {
            rate_hz: 10.0,
            ..ScheduleOptions::default()
        };
        let b = |bin_deg: f64| {
            let s = CarouselSetup::new(
                &c,
                &noise,
                &g,
                &options,
                &BinOptions {
                    bin_deg,
                    max_bins: 10_000,
                },
            )
            .unwrap();
            s.bound_rad(BoundModel::default(), &g).unwrap().0
        };
        let exact = b(1.0);
        let mut previous_gap = f64::INFINITY;
        for bin_deg in [40.0, 20.0, 10.0, 5.0, 2.0] {
            let gap = b(bin_deg) / exact - 1.0;
            assert!(gap > 0.0 && gap < previous_gap, "{bin_deg}: {gap}");
            // sinc² of the information: δ²/24 in σ, the scale of the gap.
            let d = bin_deg.to_radians();
            assert!(gap < d * d / 24.0 * 1.5, "{bin_deg}: {gap}");
            previous_gap = gap;
        }
        assert!(previous_gap < 2e-4);
    }

    #[test]
    fn with_up_and_down_the_latitude_is_the_vertical_pair() {
        // Hand computation, white noise: the up/down dwells of 120 s give g_z with
        // σ = (60 N/√120)/√2 (their difference over 2), independent of the rotation's bias
        // (const-hv: the vertical dwells have their own bias). σ_φ of atan2(g_z, |g_h|) at the
        // truth, with var(|g_h|) = var(g_x) along the horizontal (σ_x = σ_y):
        // σ_φ² = (cos² φ σ_z² + sin² φ σ_x²)/Ω².
        let c = carousel(6.0, 0.0, 10, "sequence = [\"UP\", \"DN\"]\n[positions]\nUP = { elevation_deg = 90 }\nDN = { elevation_deg = -90 }\n");
        let g = geometry(50.429, 18.887);
        let p = predict(&c, &white(0.01), &g, &ScheduleOptions::default()).unwrap();
        let sinc = {
            let h = 3f64.to_radians();
            h.sin() / h
        };
        let sx = (2.0 * 0.36 / 600.0f64).sqrt() / sinc;
        let sz = 0.6 / 120f64.sqrt() / 2f64.sqrt();
        let phi = 50.429f64.to_radians();
        let om = earth_rate_dph();
        let sa = sx / (om * phi.cos());
        let sp = ((phi.cos() * sz).powi(2) + (phi.sin() * sx).powi(2)).sqrt() / om;
        assert!((p.prediction.crlb.azimuth_sigma_deg / sa.to_degrees() - 1.0).abs() < 1e-9);
        assert!(
            (p.prediction.crlb.latitude_sigma_deg.unwrap() / sp.to_degrees() - 1.0).abs() < 1e-9
        );
        assert_eq!(p.prediction.crlb.bias_model, "const-hv");
        assert_eq!(p.prediction.dwell_sigma_dph.len(), 2);
        assert_eq!(p.carousel.bins, 600);
        // GLS is the bound; paper cannot run; lsq-const-hv is GLS for white noise.
        let by = |n: &str| {
            p.prediction
                .estimators
                .iter()
                .find(|e| e.name == n)
                .unwrap()
        };
        assert!(by("paper").azimuth_sigma_deg.is_none());
        assert_eq!(by("gls").azimuth_sigma_over_crlb, Some(1.0));
        assert!((by("lsq-const-hv").azimuth_sigma_over_crlb.unwrap() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_revolution_grid_covers_the_range() {
        assert_eq!(revolution_grid(5), [1, 2, 3, 4, 5]);
        let g = revolution_grid(100);
        assert_eq!(&g[..8], &[1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(&g[8..], &[11, 16, 23, 32, 45, 64, 91, 100]);
    }

    #[test]
    fn an_indexing_cyclogram_is_refused() {
        let e = CarouselSchedule::new(
            &Cyclogram::paper(),
            &ScheduleOptions::default(),
            &BinOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("not a carousel"), "{e}");
    }

    #[test]
    fn flicker_favours_the_faster_rotation() {
        // Low-frequency noise: the same 600 s at 1 turn against 20 turns.
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.002,
            bias_instability_dph: 0.05,
            ..NoiseModel::default()
        };
        let g = geometry(45.0, 10.0);
        let slow = bound_deg(
            &carousel(0.6, 0.0, 1, ""),
            &noise,
            &g,
            &BinOptions::default(),
        );
        let fast = bound_deg(
            &carousel(12.0, 0.0, 20, ""),
            &noise,
            &g,
            &BinOptions::default(),
        );
        assert!(fast < 0.5 * slow, "{fast} {slow}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        #[test]
        fn whole_turns_make_sigma_a_independent_of_the_start_angle(
            start in -360.0f64..360.0,
            az in 0.0f64..360.0,
            revs in 1u32..4,
        ) {
            // Each bin's (mean cos, mean sin) turns by the start angle exactly, so σ_A depends on
            // A + θ₀ only; with white noise and whole turns the information of g_h is isotropic
            // (Σ cos² = Σ sin², Σ cos sin = 0), so σ_A depends on neither.
            let g = geometry(35.0, az);
            let rate = 3.0 * f64::from(revs);
            let reference = bound_deg(&carousel(rate, 0.0, revs, ""), &white(0.005), &geometry(35.0, 0.0), &BinOptions::default());
            let b = bound_deg(&carousel(rate, start, revs, ""), &white(0.005), &g, &BinOptions::default());
            proptest::prop_assert!((b / reference - 1.0).abs() < 1e-9, "{b} {reference}");
            // With flicker and random walk the start and the azimuth still enter as A + θ₀ only.
            let noise = NoiseModel {
                arw_deg_per_rt_h: 0.005,
                bias_instability_dph: 0.02,
                rrw_dph_per_rt_h: 0.05,
                ..NoiseModel::default()
            };
            let shifted = bound_deg(&carousel(rate, start, revs, ""), &noise, &geometry(35.0, az), &BinOptions::default());
            let same = bound_deg(&carousel(rate, 0.0, revs, ""), &noise, &geometry(35.0, az + start), &BinOptions::default());
            proptest::prop_assert!((shifted / same - 1.0).abs() < 1e-9, "{shifted} {same}");
        }
    }
}
