//! Carousel mode of the session (docs/method.md §6.7, docs/log-format.md "Carousel logs"):
//! turning rows grouped by whole revolutions, the static dwells of the cycle joined to their
//! group, and each group estimated by the core's streaming least squares into a `cycles[]` entry.
//!
//! **Rows.** A row whose `position` is the rotation's label (`ROT`), or every row of a log
//! without a `position` column, is a turning row; consecutive turning rows are a *block*. θ is
//! the `table_azimuth_deg` column unwrapped by the shortest step between consecutive rows (a raw
//! jump of more than 180° is accepted only as a wrap of [0, 360)), or without that column
//! θ(t) = start_deg + rate_dps·(t − t0) with t0 the first row of the block; e is
//! `table_elevation_deg`, or 0. Other rows go to the label segmenter and its dwell reduction
//! (settle cut, gap and length checks) exactly as in an indexing log.
//!
//! **Groups.** A group is N = `--revolutions` (default `rotation.revolutions`) whole turns of
//! one block, counted from the group's first row: a turn is complete when the angle has turned
//! 360° from its start, or at the end of a block when its rows cover 360° with the last step.
//! A block of more turns than N gives several groups; the rows of a last partial turn are
//! counted (`carousel.samples_unused`) and left out, so that every revolution used is whole
//! (the I/Q demodulation and the per-revolution azimuths need it). **Static dwells join the
//! group whose block ended last before them** (the cyclogram's order: the turns, then the static
//! steps), in sequence order, until the sequence is complete or the next block starts: so the UP
//! and DN of a cycle give the latitude of the group of its last N turns. A group of fewer than N
//! but at least one whole turn at the end of a block is estimated with a warning; one of no whole
//! turn is skipped with a campaign warning naming its lines. Nothing is dropped silently.

use gyrocompass_core::estimate::carousel::{
    self, batch_means_sigma, batch_means_sigma_rad, CarouselAccumulator, CarouselDwell,
    CarouselSolution,
};
use gyrocompass_core::estimate::least_squares::WEAK_AZIMUTH_SIGMA_RAD;
use gyrocompass_core::estimate::least_squares::{BiasModel, LsqOptions};
use gyrocompass_core::geometry::{is_vertical_deg, Axis, AxisDeg};
use gyrocompass_core::math::{self, wrap_180_deg, wrap_360_deg};
use gyrocompass_core::units::{deg_to_rad, rad_to_deg};

use crate::cycle::{CycleReport, Headline, LsqReport, LsqSigmaSource};
use crate::cyclogram::{Cyclogram, Rotation};
use crate::dwell::DwellReport;
use crate::error::{InputError, InputErrorKind};
use crate::estimator::{CycleEstimator, Estimator};
use crate::pipeline::ProcessOptions;
use crate::plausibility::{self, MeasuredEarthRate};
use crate::source::Sample;
use crate::warning::CycleWarning;

/// A step of the angle against the rotation's direction larger than this, degrees, between two
/// turning rows is an error (encoder jitter is far smaller).
pub const MAX_BACKWARD_STEP_DEG: f64 = 5.0;

/// A turn is whole when it covers 360° to this relative tolerance.
const TURN_TOLERANCE: f64 = 1e-9;

/// Whether rows spanning `covered_deg` of turn, one row's step `step_deg` apart, make a whole
/// turn: within half a step of 360° (a real table's rate ripple and encoder put the row after a
/// turn a fraction of a count short of or past 360°; a row is a sample of its step, so half a
/// step is where the next row would belong to the next turn anyway).
fn turn_is_whole(covered_deg: f64, step_deg: f64) -> bool {
    covered_deg >= 360.0 * (1.0 - TURN_TOLERANCE) - 0.5 * step_deg
}

/// Default largest turn of one bin of a carousel's turning rows, degrees: the bins of GLS
/// (`process --estimator gls`) and of the bound (`predict --cyclogram`, `--bin-deg`).
pub const DEFAULT_BIN_DEG: f64 = 5.0;

/// Most bins of one rotation (or group): GLS and the bound solve a dense system of one row per
/// bin (about 0.1 s at 1000 bins). A rotation with more bins of `bin_deg` gets longer bins.
pub const MAX_BINS: usize = 1000;

/// How a rotation's samples are cut into bins (docs/accuracy.md §8, docs/method.md §6.7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinOptions {
    /// Largest turn of one bin, degrees (a bin holds at least one sample).
    pub bin_deg: f64,
    /// Most bins.
    pub max_bins: usize,
}

impl Default for BinOptions {
    fn default() -> Self {
        Self {
            bin_deg: DEFAULT_BIN_DEG,
            max_bins: MAX_BINS,
        }
    }
}

impl BinOptions {
    /// The one bin rule: samples per bin of a rotation of `rotation_samples` samples turning
    /// `sample_deg` each: as many whole samples as fit in `bin_deg` (at least one), more when
    /// that would make more than `max_bins` bins. (A relative 10⁻⁹ keeps a bin of exactly
    /// `bin_deg` whole against the round-off of `sample_deg`.)
    pub fn samples_per_bin(&self, sample_deg: f64, rotation_samples: usize) -> usize {
        let ratio = self.bin_deg / sample_deg * (1.0 + 1e-9);
        let by_angle = if ratio.is_finite() && ratio >= 1.0 {
            ratio.floor().min(usize::MAX as f64) as usize
        } else {
            1
        };
        by_angle.max(rotation_samples.div_ceil(self.max_bins.max(1)))
    }
}

/// A bin of a carousel group's turning rows (docs/method.md §6.7): consecutive rows whose mean
/// rate and mean sensing direction are one row of an estimator weighted by a noise model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarouselBin {
    /// Time of its first row, s (the log's time).
    pub first_s: f64,
    /// Time step between its rows, s (the block's step for a bin of one row).
    pub interval_s: f64,
    /// Its rows.
    pub samples: usize,
    /// Mean rate of its rows, °/h.
    pub rate_dph: f64,
    /// Mean of its rows' directions, each the mean over its interval (sinc of its step), in
    /// the table frame: (mean cos θ, mean sin θ) for a level axis.
    pub direction: [f64; 3],
}

/// A carousel group as an estimator weighted by a noise model sees it
/// ([`crate::estimator::CycleEstimator::carousel_headline`]): its bins, in time order, then
/// its static dwells.
#[derive(Debug, Clone, Copy)]
pub struct CarouselGroup<'a> {
    /// The turning rows' bins (whole revolutions only).
    pub bins: &'a [CarouselBin],
    /// The static dwells joined to the group.
    pub dwells: &'a [DwellReport],
    /// Time of the group's first turning row, s.
    pub origin_s: f64,
}

/// The headline of a carousel group solved by an estimator of its own, with the fit's
/// horizontal amplitude and bias for the `carousel` block.
#[derive(Debug, Clone, PartialEq)]
pub struct CarouselHeadline {
    /// The headline numbers.
    pub headline: Headline,
    /// |g_h|, °/h.
    pub amplitude_dph: f64,
    /// 1σ of |g_h|, °/h.
    pub amplitude_sigma_dph: Option<f64>,
    /// The (horizontal) bias, °/h.
    pub bias_dph: f64,
    /// 1σ of the bias, °/h.
    pub bias_sigma_dph: Option<f64>,
    /// The fit's χ² under the estimator's noise model and its degrees of freedom, when the
    /// estimator weights by one: a χ² beyond its 0.1 % tail warns (the model lacks a term).
    pub chi2: Option<(f64, usize)>,
}

/// The 0.999 quantile of χ² with `dof` degrees of freedom (Wilson–Hilferty, within 1 % of the
/// exact quantile from 10 degrees of freedom up).
fn chi2_upper_tail(dof: usize) -> f64 {
    const Z_0999: f64 = 3.090_232;
    let k = dof as f64;
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + Z_0999 * a.sqrt()).powi(3)
}

/// The warning of a weighted fit whose residuals the noise model does not explain.
fn chi2_warning(name: &'static str, chi2: f64, dof: usize) -> Option<CycleWarning> {
    if dof == 0 || !chi2.is_finite() || chi2 <= chi2_upper_tail(dof) {
        return None;
    }
    Some(CycleWarning::Estimator {
        name,
        message: format!(
            "the residuals are {:.1} times the noise model's (χ² = {chi2:.0} for {dof} degrees of freedom, beyond its 0.1 % tail): the gyro has a term the model lacks, such as a ripple at the bins' rate, so the estimate may be biased and its σ is too small; try wider bins (--bin-deg) or an lsq-* estimator",
            chi2 / dof as f64,
        ),
    })
}

/// A bin being filled: sums of its rows.
#[derive(Debug, Clone, Copy, Default)]
struct OpenBin {
    first_s: f64,
    last_s: f64,
    samples: usize,
    /// Σ (rate − the group's first rate), °/h.
    sum_rate_dph: f64,
    sum_direction: [f64; 3],
}

/// The bins of a group's turning rows, cut by the one bin rule ([`BinOptions::samples_per_bin`])
/// as the rows arrive: a few dozen bytes per bin, at most `max_bins` bins for a group of the
/// cyclogram's revolutions.
#[derive(Debug, Clone)]
struct Binner {
    /// The bin rule.
    options: BinOptions,
    /// Samples per bin (0 until the group's first row with a step).
    per_bin: usize,
    /// The block's time step when `per_bin` was set, s.
    step_s: f64,
    offset_dph: f64,
    bins: Vec<CarouselBin>,
    open: OpenBin,
    /// The bins and the open bin at the last whole turn: a partial last turn is left out.
    whole: (usize, OpenBin),
}

impl Binner {
    fn new(options: BinOptions, offset_dph: f64) -> Self {
        Self {
            options,
            per_bin: 0,
            step_s: 0.0,
            offset_dph,
            bins: Vec::new(),
            open: OpenBin::default(),
            whole: (0, OpenBin::default()),
        }
    }

    /// A row of direction `d` (its interval's mean), with the block's time step and the
    /// rotation (for the bin rule: `revolutions` whole turns at `rate_dps`).
    fn push(&mut self, d: [f64; 3], time_s: f64, rate_dph: f64, step_s: f64, rotation: &Rotation) {
        if self.per_bin == 0 {
            let sample_deg = rotation.rate_dps.abs() * step_s;
            let turns = 360.0 * f64::from(rotation.revolutions) / sample_deg;
            let samples = if turns.is_finite() {
                turns.round() as usize
            } else {
                1
            };
            self.per_bin = if step_s > 0.0 {
                self.options.samples_per_bin(sample_deg, samples)
            } else {
                1
            };
            self.step_s = step_s;
        }
        let o = &mut self.open;
        if o.samples == 0 {
            o.first_s = time_s;
        }
        o.last_s = time_s;
        o.samples += 1;
        o.sum_rate_dph += rate_dph - self.offset_dph;
        for (s, c) in o.sum_direction.iter_mut().zip(d) {
            *s += c;
        }
        if o.samples >= self.per_bin {
            self.close();
        }
    }

    fn close(&mut self) {
        let o = std::mem::take(&mut self.open);
        if o.samples == 0 {
            return;
        }
        let n = o.samples as f64;
        self.bins.push(CarouselBin {
            first_s: o.first_s,
            interval_s: if o.samples > 1 {
                (o.last_s - o.first_s) / (n - 1.0)
            } else {
                self.step_s
            },
            samples: o.samples,
            rate_dph: self.offset_dph + o.sum_rate_dph / n,
            direction: o.sum_direction.map(|c| c / n),
        });
    }

    /// A whole turn ends here.
    fn turn_done(&mut self) {
        self.whole = (self.bins.len(), self.open);
    }

    /// The bins of the whole turns.
    fn finish(mut self) -> Vec<CarouselBin> {
        self.bins.truncate(self.whole.0);
        self.open = self.whole.1;
        self.close();
        self.bins
    }
}

/// Where the headline σ of a carousel group comes from (`carousel.sigma_source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CarouselSigmaSource {
    /// The scatter of the per-revolution azimuths over √N (≥ 3 revolutions): `batch-means`.
    BatchMeans,
    /// The least-squares residuals (white noise): `residuals`.
    Residuals,
    /// The covariance of GLS under the stated noise model (`--estimator gls`): `noise-model`.
    NoiseModel,
}

impl CarouselSigmaSource {
    /// Its name in the JSON and CSV (`batch-means`, `residuals`, `noise-model`).
    pub fn name(self) -> &'static str {
        match self {
            Self::BatchMeans => "batch-means",
            Self::Residuals => "residuals",
            Self::NoiseModel => "noise-model",
        }
    }
}

/// The `carousel` block of a group's `cycles[]` entry (absent for an indexing log).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CarouselReport {
    /// Whole revolutions used.
    pub revolutions: u32,
    /// Whole revolutions a group should have (`--revolutions`).
    pub revolutions_requested: u32,
    /// Mean table rate over the turns used, °/s (signed like θ).
    pub mean_rate_dps: f64,
    /// Turning samples used.
    pub samples: u64,
    /// Turning samples of a partial last turn, not used.
    pub samples_unused: u64,
    /// Static dwells joined to the group.
    pub dwells: usize,
    /// |g_h| = √(G_x² + G_y²) of the headline fit, °/h.
    pub amplitude_dph: Option<f64>,
    /// 1σ of |g_h| (from `sigma_source`), °/h.
    pub amplitude_sigma_dph: Option<f64>,
    /// Bias at the group's mid time, °/h (horizontal bias for const-hv).
    pub bias_dph: Option<f64>,
    /// 1σ of the bias from the residuals, °/h.
    pub bias_sigma_dph: Option<f64>,
    /// Drift at mid time, °/h per hour (linear, quadratic).
    pub drift_dph_per_h: Option<f64>,
    /// 1σ of the drift from the residuals, °/h per hour.
    pub drift_sigma_dph_per_h: Option<f64>,
    /// I = (2/N) Σ (r − r̄) cos θ over the turns used, °/h (G_x).
    pub iq_i_dph: Option<f64>,
    /// Q = (2/N) Σ (r − r̄) sin θ, °/h (G_y).
    pub iq_q_dph: Option<f64>,
    /// atan2(−Q, I), degrees in [0, 360).
    pub iq_azimuth_deg: Option<f64>,
    /// √(I² + Q²), °/h.
    pub iq_amplitude_dph: Option<f64>,
    /// A posteriori σ of one turning sample, °/h.
    pub residual_sigma_dph: Option<f64>,
    /// 1σ of the azimuth from the residuals, degrees.
    pub azimuth_sigma_residuals_deg: Option<f64>,
    /// 1σ of the azimuth by batch means over revolutions, degrees (≥ 3 revolutions).
    pub azimuth_sigma_batch_deg: Option<f64>,
    /// Which σ the headline uses: `batch-means` (≥ 3 revolutions) or `residuals`.
    pub sigma_source: CarouselSigmaSource,
    /// The azimuth of each revolution alone, degrees.
    pub revolution_azimuths_deg: Vec<f64>,
    /// Bins of the turning rows the headline solved (GLS, `sigma_source` `noise-model`; null
    /// for the least squares).
    pub bins: Option<usize>,
    /// Rows in each bin but perhaps the last (null for the least squares).
    pub samples_per_bin: Option<usize>,
}

/// The consecutive turning rows being read.
#[derive(Debug, Clone, Copy)]
struct Block {
    t0_s: f64,
    last_raw_deg: Option<f64>,
    theta_deg: f64,
    step_deg: f64,
    /// Time of the last row, s.
    last_s: f64,
    /// Time step between the last two rows, s (0 after one row).
    step_s: f64,
    /// The block's first row (direction, time, rate), held until the second gives the step
    /// its interval turned through.
    held: Option<([f64; 3], f64, f64)>,
}

/// The mean direction over a row's interval from its mid-interval axis and the turn of one row:
/// the horizontal part shortened by sinc(step/2).
fn interval_direction(mut d: [f64; 3], step_deg: f64) -> [f64; 3] {
    let half_step_rad = 0.5 * deg_to_rad(step_deg);
    if half_step_rad > 0.0 {
        let sinc = math::sin(half_step_rad) / half_step_rad;
        d[0] *= sinc;
        d[1] *= sinc;
    }
    d
}

/// A group being filled: its revolutions, the one in progress and its static dwells.
#[derive(Debug, Clone)]
pub(crate) struct Group {
    origin_s: f64,
    offset_dph: f64,
    rev_start_deg: f64,
    revs: Vec<CarouselAccumulator>,
    current: CarouselAccumulator,
    first: (f64, f64),
    last: (f64, f64),
    used_last: Option<(f64, f64)>,
    lines: [u64; 2],
    turning_done: bool,
    unused: u64,
    dwells: Vec<DwellReport>,
    expected: usize,
    missing: Vec<String>,
    series: usize,
    /// Closed inside its block, by the next group's whole turn: the static steps come after the
    /// block's last group, so none is missing from this one.
    mid_block: bool,
    /// The turning rows' bins, for an estimator weighted by a noise model (when it asks for
    /// them).
    binner: Option<Binner>,
}

/// Groups the turning rows and the dwells of a carousel log (see the module documentation).
#[derive(Debug)]
pub(crate) struct CarouselTracker {
    rotation: Rotation,
    /// The sensing axis from the encoder's θ, degrees ([`Cyclogram::axis_offset_deg`]).
    axis_offset_deg: f64,
    rot_index: usize,
    every_row: bool,
    block: Option<Block>,
    group: Option<Group>,
    /// A group of N whole turns, held until the next one has a whole turn or the block ends.
    pending: Option<Group>,
    series: usize,
    warnings: Vec<String>,
    rows: u64,
    /// The bins of the headline estimator's own solve, if it has one.
    bins: Option<BinOptions>,
}

impl CarouselTracker {
    /// A tracker for a carousel cyclogram (`None` for an indexing one).
    pub(crate) fn new(cyclogram: &Cyclogram) -> Option<Self> {
        Some(Self {
            rotation: cyclogram.rotation()?.clone(),
            axis_offset_deg: cyclogram.axis_offset_deg(),
            rot_index: cyclogram.rotation_index()?,
            every_row: false,
            block: None,
            group: None,
            pending: None,
            series: 0,
            warnings: Vec::new(),
            rows: 0,
            bins: None,
        })
    }

    /// Cut each group's turning rows into bins of `bins` for the headline estimator
    /// ([`CycleEstimator::carousel_bins`]; `None`: no bins).
    pub(crate) fn set_bins(&mut self, bins: Option<BinOptions>) {
        self.bins = bins;
    }

    /// A new source: without a `position` column every row is a turning row.
    pub(crate) fn begin_source(&mut self, has_position: bool) {
        self.every_row = !has_position;
        self.rows = 0;
    }

    /// A new series (its number): the open group is closed first by [`Self::finish_series`].
    pub(crate) fn start_series(&mut self, series: usize) {
        self.series = series;
    }

    /// Turning rows of the open source so far.
    pub(crate) fn rows(&self) -> u64 {
        self.rows
    }

    /// Campaign warnings (skipped groups, dwells outside any group).
    pub(crate) fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    /// Whether a block of turning rows is being read.
    pub(crate) fn in_block(&self) -> bool {
        self.block.is_some()
    }

    /// Whether `sample` is a turning row.
    pub(crate) fn is_turning(&self, sample: &Sample) -> bool {
        self.every_row || sample.position == Some(self.rot_index)
    }

    /// A turning row; groups that close go to `out`.
    pub(crate) fn push(
        &mut self,
        sample: &Sample,
        path: &str,
        out: &mut Vec<Group>,
    ) -> Result<(), InputError> {
        self.rows += 1;
        let sign = self.rotation.rate_dps.signum();
        let err = |message: String| {
            InputError::at(path, sample.line, None, InputErrorKind::Invalid(message))
        };
        let theta_deg = match self.block.as_mut() {
            None => {
                // A new block: the previous group's turns are over, and its dwells in.
                if let Some(g) = self.group.take() {
                    out.push(g);
                }
                let theta = match sample.table_azimuth_deg {
                    Some(a) => a,
                    None => self.rotation.start_deg,
                };
                self.block = Some(Block {
                    t0_s: sample.time_s,
                    last_raw_deg: sample.table_azimuth_deg,
                    theta_deg: theta,
                    step_deg: 0.0,
                    last_s: sample.time_s,
                    step_s: 0.0,
                    held: None,
                });
                theta
            }
            Some(b) => {
                let theta = match (sample.table_azimuth_deg, b.last_raw_deg) {
                    (Some(a), Some(prev)) => {
                        let raw = a - prev;
                        let wrapped = (0.0..=360.0).contains(&a) && (0.0..=360.0).contains(&prev);
                        let step = if raw.abs() <= 180.0 {
                            raw
                        } else if wrapped {
                            wrap_180_deg(raw)
                        } else {
                            return Err(err(format!(
                                "table_azimuth_deg jumps by {raw}° (from {prev} to {a}) between turning rows: more than 180° and not a wrap of [0, 360)"
                            )));
                        };
                        if step * sign < -MAX_BACKWARD_STEP_DEG {
                            return Err(err(format!(
                                "table_azimuth_deg steps back by {}° (from {prev} to {a}) against the rotation at {} °/s",
                                step.abs(),
                                self.rotation.rate_dps
                            )));
                        }
                        b.theta_deg + step
                    }
                    (None, None) => self.rotation.theta_deg_at(sample.time_s - b.t0_s),
                    _ => {
                        return Err(err(
                            "table_azimuth_deg is empty on some turning rows and not on others"
                                .into(),
                        ))
                    }
                };
                b.step_deg = theta - b.theta_deg;
                b.theta_deg = theta;
                b.step_s = sample.time_s - b.last_s;
                b.last_s = sample.time_s;
                b.last_raw_deg = sample.table_azimuth_deg;
                theta
            }
        };
        let group = match self.group.as_mut() {
            Some(g) => g,
            None => self
                .group
                .insert(Group::new(sample, theta_deg, self.series, self.bins)),
        };
        let step_deg = self.block.as_ref().map_or(0.0, |b| b.step_deg.abs());
        let step_s = self.block.as_ref().map_or(0.0, |b| b.step_s);
        if turn_is_whole((theta_deg - group.rev_start_deg) * sign, step_deg) {
            group.close_turn(sign);
            if group.revs.len() == 1 {
                // The group before it in this block is final: this one has a whole turn.
                out.extend(self.pending.take());
            }
            if group.revs.len() as u32 >= self.rotation.revolutions {
                group.turning_done = true;
                group.mid_block = true;
                // Held until the next group has a whole turn: a block that ends a few rows
                // later leaves those rows to this group (unused) and its dwells too.
                self.pending = self.group.take();
                self.group = Some(Group::new(sample, theta_deg, self.series, self.bins));
            }
        }
        let Some(group) = self.group.as_mut() else {
            return Ok(());
        };
        let axis = Axis::from_deg(AxisDeg {
            theta_deg: wrap_360_deg(theta_deg + self.axis_offset_deg),
            elevation_deg: sample.table_elevation_deg.unwrap_or(0.0),
        });
        // A row is the mean rate over its interval (docs/log-format.md), during which the axis
        // turned by one step: its mean direction is the mid-interval axis with the horizontal
        // part shortened by sinc(step/2) (0.046 % at 6° a row; without it |g_h| and φ are
        // biased, the azimuth is not). The block's first row waits for the second's step.
        let held = self.block.as_mut().map(|b| &mut b.held);
        if let Some(slot) =
            held.filter(|h| h.is_none() && group.current.samples() == 0 && step_deg == 0.0)
        {
            *slot = Some((axis.unit_vector(), sample.time_s, sample.rate_dph));
        } else {
            let rotation = &self.rotation;
            if let Some((d, t, r)) = self.block.as_mut().and_then(|b| b.held.take()) {
                group
                    .push_row(interval_direction(d, step_deg), t, r, step_s, rotation)
                    .map_err(|e| err(format!("turning row: {e}")))?;
            }
            group
                .push_row(
                    interval_direction(axis.unit_vector(), step_deg),
                    sample.time_s,
                    sample.rate_dph,
                    step_s,
                    rotation,
                )
                .map_err(|e| err(format!("turning row: {e}")))?;
        }
        group.last = (sample.time_s, theta_deg);
        group.lines[1] = sample.line;
        Ok(())
    }

    /// A row that is not a turning row: the block, if any, ends (its last turn is whole if its
    /// rows cover 360° with the last step). With an empty sequence the group closes.
    pub(crate) fn end_block(&mut self, steps: usize, out: &mut Vec<Group>) {
        let Some(block) = self.block.take() else {
            return;
        };
        let sign = self.rotation.rate_dps.signum();
        if let Some(g) = self.group.as_mut() {
            if let Some((d, t, r)) = block.held {
                // A block of one row: no step to correct by. Finite by the checks of `push`.
                let _ = g.push_row(d, t, r, 0.0, &self.rotation);
            }
            let covered = (g.last.1 - g.rev_start_deg) * sign + block.step_deg.abs();
            if g.current.samples() > 0 && turn_is_whole(covered, block.step_deg.abs()) {
                g.close_turn(sign);
            } else {
                g.unused += g.current.samples();
                g.current = CarouselAccumulator::new(g.origin_s, g.offset_dph);
            }
            g.turning_done = true;
        }
        if let Some(mut p) = self.pending.take() {
            match self.group.take() {
                Some(g) if g.revs.is_empty() => {
                    p.mid_block = false;
                    p.unused += g.unused;
                    p.lines[1] = g.lines[1];
                    self.group = Some(p);
                }
                g => {
                    out.push(p);
                    self.group = g;
                }
            }
        }
        if steps == 0 {
            out.extend(self.group.take());
        }
    }

    /// A reduced static dwell: it joins the group whose block ended last, in sequence order.
    pub(crate) fn push_dwell(
        &mut self,
        mut dwell: DwellReport,
        cyclogram: &Cyclogram,
        out: &mut Vec<Group>,
    ) {
        let steps = cyclogram.steps();
        let Some(g) = self.group.as_mut().filter(|g| g.turning_done) else {
            self.warnings.push(format!(
                "dwell {} at lines {}–{} is not after a rotation: not used",
                dwell.label, dwell.lines[0], dwell.lines[1]
            ));
            return;
        };
        let Some(k) = steps[g.expected.min(steps.len())..]
            .iter()
            .position(|s| s.position == dwell.position)
            .map(|k| g.expected + k)
        else {
            self.warnings.push(format!(
                "dwell {} at lines {}–{} is out of the sequence {} after a rotation: not used",
                dwell.label,
                dwell.lines[0],
                dwell.lines[1],
                steps
                    .iter()
                    .map(|s| s.label.as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            ));
            return;
        };
        g.missing
            .extend(steps[g.expected..k].iter().map(|s| s.label.clone()));
        dwell.step = k + 1;
        dwell.repeat = steps[k].repeat;
        g.dwells.push(dwell);
        g.expected = k + 1;
        if g.expected == steps.len() {
            out.extend(self.group.take());
        }
    }

    /// The end of a series: the block ends and the open group closes.
    pub(crate) fn finish_series(&mut self, steps: usize, out: &mut Vec<Group>) {
        self.end_block(steps, out);
        out.extend(self.group.take());
    }
}

impl Group {
    fn new(sample: &Sample, theta_deg: f64, series: usize, bins: Option<BinOptions>) -> Self {
        Self {
            origin_s: sample.time_s,
            offset_dph: sample.rate_dph,
            rev_start_deg: theta_deg,
            revs: Vec::new(),
            current: CarouselAccumulator::new(sample.time_s, sample.rate_dph),
            first: (sample.time_s, theta_deg),
            last: (sample.time_s, theta_deg),
            used_last: None,
            lines: [sample.line, sample.line],
            turning_done: false,
            unused: 0,
            dwells: Vec::new(),
            expected: 0,
            missing: Vec::new(),
            series,
            mid_block: false,
            binner: bins.map(|b| Binner::new(b, sample.rate_dph)),
        }
    }

    /// A turning row into the revolution in progress and the bins.
    fn push_row(
        &mut self,
        d: [f64; 3],
        time_s: f64,
        rate_dph: f64,
        step_s: f64,
        rotation: &Rotation,
    ) -> Result<(), gyrocompass_core::CoreError> {
        self.current.push_direction(d, time_s, rate_dph)?;
        if let Some(b) = self.binner.as_mut() {
            b.push(d, time_s, rate_dph, step_s, rotation);
        }
        Ok(())
    }

    fn close_turn(&mut self, sign: f64) {
        let done = std::mem::replace(
            &mut self.current,
            CarouselAccumulator::new(self.origin_s, self.offset_dph),
        );
        self.revs.push(done);
        if let Some(b) = self.binner.as_mut() {
            b.turn_done();
        }
        self.rev_start_deg += 360.0 * sign;
        self.used_last = Some(self.last);
    }

    /// Why the group cannot be estimated (no whole turn), naming its lines.
    pub(crate) fn skipped(&self) -> Option<String> {
        self.revs.is_empty().then(|| {
            let turned = (self.last.1 - self.first.1).abs() / 360.0;
            format!(
                "series {}: the turning rows at lines {}–{} make {turned:.3} turn(s), less than one whole turn: skipped ({} samples{})",
                self.series,
                self.lines[0],
                self.lines[1],
                self.unused + self.current.samples(),
                if self.dwells.is_empty() {
                    String::new()
                } else {
                    format!(" and {} dwell(s)", self.dwells.len())
                }
            )
        })
    }
}

/// The bias model of one revolution alone (no vertical dwell to split a vertical bias from).
fn revolution_model(model: BiasModel) -> BiasModel {
    match model {
        BiasModel::ConstHv => BiasModel::Const,
        m => m,
    }
}

/// Estimates a closed group (with at least one whole turn) as the `index`-th cycle of its series.
/// The headline is `estimator`'s when it solves carousels (GLS, from the bins), else the least
/// squares'.
pub(crate) fn estimate_group(
    mut group: Group,
    index: usize,
    options: &ProcessOptions,
    estimator: &dyn CycleEstimator,
) -> CycleReport {
    let cyclogram = &options.cyclogram;
    let e = &options.estimate;
    let requested = cyclogram.rotation().map_or(0, |r| r.revolutions);
    let mut warnings = Vec::new();
    let mut acc = CarouselAccumulator::new(group.origin_s, group.offset_dph);
    for r in &group.revs {
        // Same origin and offset by construction.
        let _ = acc.merge(r);
    }
    let dwells: Vec<CarouselDwell> = group
        .dwells
        .iter()
        .map(|d| CarouselDwell {
            axis: cyclogram.positions()[d.position].axis(),
            time_s: d.mid_time_s(),
            value_dph: d.value_dph,
            weight: d.n as f64,
        })
        .collect();
    let kappa = e.k_ratio.unwrap_or(1.0);
    let solve = |bias_model: BiasModel, k_ratio: f64| {
        carousel::solve(
            &acc,
            &dwells,
            &LsqOptions {
                bias_model,
                k_ratio,
            },
        )
    };
    // Per-revolution azimuths and amplitudes with a model, for the batch-means σ.
    let per_revolution = |model: BiasModel| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let options = LsqOptions {
            bias_model: revolution_model(model),
            k_ratio: 1.0,
        };
        let solved: Vec<CarouselSolution> = group
            .revs
            .iter()
            .filter_map(|r| carousel::solve(r, &[], &options).ok())
            .collect();
        (
            solved.iter().map(|s| s.azimuth_rad).collect(),
            solved.iter().map(|s| s.amplitude_dph).collect(),
            solved.iter().map(|s| s.bias_dph).collect(),
        )
    };
    let head_model = match e.estimator {
        Estimator::Lsq(m) => m,
        _ => e.bias_model,
    };
    let lsq = solve(e.bias_model, kappa);
    let head = solve(head_model, kappa);
    let lsq = match lsq {
        Ok(s) => Some(s),
        Err(error) => {
            warnings.push(CycleWarning::Lsq {
                bias_model: e.bias_model,
                error,
            });
            None
        }
    };
    let head = match head {
        Ok(s) => Some(s),
        Err(error) if head_model != e.bias_model => {
            warnings.push(CycleWarning::Lsq {
                bias_model: head_model,
                error,
            });
            None
        }
        Err(_) => None,
    };
    let batch = |model: BiasModel| {
        let (az, amp, bias) = per_revolution(model);
        (
            batch_means_sigma_rad(&az),
            batch_means_sigma(&amp),
            az.into_iter().map(rad_to_deg).collect::<Vec<_>>(),
            bias,
        )
    };
    let lsq_report = lsq.as_ref().map(|s| {
        let (az_batch, _, _, _) = batch(e.bias_model);
        lsq_report(s, az_batch)
    });
    let (az_batch, amp_batch, rev_az, rev_bias) = batch(head_model);
    let revolution_s = cyclogram
        .rotation()
        .map_or(0.0, |r| 360.0 / r.rate_dps.abs());
    let sigma_source = if az_batch.is_some() {
        CarouselSigmaSource::BatchMeans
    } else {
        CarouselSigmaSource::Residuals
    };
    let headline = match &head {
        Some(h) => {
            let uncorrected = if e.k_ratio.is_some() {
                solve(head_model, 1.0).ok().and_then(|s| s.latitude_rad)
            } else {
                h.latitude_rad
            };
            Headline {
                estimator: Estimator::Lsq(head_model).name(),
                azimuth_deg: Some(rad_to_deg(h.azimuth_rad)),
                azimuth_sigma_deg: az_batch.or(h.azimuth_sigma_rad).map(rad_to_deg),
                latitude_deg: uncorrected.map(rad_to_deg),
                latitude_corrected_deg: e.k_ratio.and(h.latitude_rad).map(rad_to_deg),
                latitude_sigma_deg: match (az_batch, amp_batch) {
                    (Some(_), Some(amp_sigma)) => latitude_sigma_batch_rad(
                        h,
                        amp_sigma,
                        &group.dwells,
                        cyclogram,
                        kappa,
                        &BiasWander {
                            revolution_biases_dph: &rev_bias,
                            revolution_s,
                        },
                    )
                    .or(h.latitude_sigma_rad),
                    _ => h.latitude_sigma_rad,
                }
                .map(rad_to_deg),
            }
        }
        None => Headline::empty(Estimator::Lsq(head_model).name()),
    };
    // An estimator of its own (GLS from the bins and the noise model) gives the headline.
    let mut binned = None;
    let weighted = group.binner.take().map(|binner| {
        let bins = binner.finish();
        binned = Some((bins.len(), bins.first().map_or(0, |b| b.samples)));
        estimator.carousel_headline(
            &CarouselGroup {
                bins: &bins,
                dwells: &group.dwells,
                origin_s: group.first.0,
            },
            options,
        )
    });
    let headline = match &weighted {
        None => headline,
        Some(Ok(w)) => {
            if let Some(warning) = w
                .chi2
                .and_then(|(c, dof)| chi2_warning(estimator.name(), c, dof))
            {
                warnings.push(warning);
            }
            w.headline.clone()
        }
        Some(Err(message)) => {
            warnings.push(CycleWarning::Estimator {
                name: estimator.name(),
                message: message.clone(),
            });
            Headline::empty(estimator.name())
        }
    };
    // Weak when the headline σ (batch means when there are enough turns) says so: the
    // residuals' σ of a gyro with a large high-frequency ripple is not the azimuth's.
    let weak = headline
        .azimuth_sigma_deg
        .map_or(head.as_ref().is_some_and(|h| h.weak_horizontal), |s| {
            deg_to_rad(s) > WEAK_AZIMUTH_SIGMA_RAD
        });
    if weak {
        warnings.push(CycleWarning::WeakHorizontal);
    }
    if !dwells.is_empty()
        && (head_model == BiasModel::Quadratic || e.bias_model == BiasModel::Quadratic)
    {
        warnings.push(CycleWarning::Estimator {
            name: "carousel",
            message: "quadratic: the static dwells share the turning rows' bias (no room for an offset of their own), so a bias seen only while turning (the table's rate through a misaligned axis) moves A and φ; const-hv and linear separate it".into(),
        });
    }
    let revolutions = group.revs.len() as u32;
    if revolutions < requested {
        warnings.push(CycleWarning::Estimator {
            name: "carousel",
            message: format!(
                "{revolutions} of {requested} whole turns: the block of turning rows ended; estimated from them"
            ),
        });
    }
    if group.unused > 0 {
        warnings.push(CycleWarning::Estimator {
            name: "carousel",
            message: format!(
                "{} samples of a partial last turn are not used",
                group.unused
            ),
        });
    }
    let iq = acc.demodulate();
    let (t_used, theta_used) = group.used_last.unwrap_or(group.last);
    let mean_rate_dps = if t_used > group.first.0 {
        (theta_used - group.first.1) / (t_used - group.first.0)
    } else {
        group.rotation_rate_fallback()
    };
    let mut carousel = CarouselReport {
        revolutions,
        revolutions_requested: requested,
        mean_rate_dps,
        samples: acc.samples(),
        samples_unused: group.unused,
        dwells: dwells.len(),
        amplitude_dph: head.as_ref().map(|h| h.amplitude_dph),
        amplitude_sigma_dph: head
            .as_ref()
            .and_then(|h| amp_batch.or(h.amplitude_sigma_dph)),
        bias_dph: head.as_ref().map(|h| h.bias_dph),
        bias_sigma_dph: head.as_ref().and_then(|h| h.bias_sigma_dph),
        drift_dph_per_h: head.as_ref().and_then(|h| h.drift_dph_per_h),
        drift_sigma_dph_per_h: head.as_ref().and_then(|h| h.drift_sigma_dph_per_h),
        iq_i_dph: iq.map(|d| d.i_dph),
        iq_q_dph: iq.map(|d| d.q_dph),
        iq_azimuth_deg: iq.map(|d| rad_to_deg(d.azimuth_rad)),
        iq_amplitude_dph: iq.map(|d| d.amplitude_dph),
        residual_sigma_dph: head.as_ref().and_then(|h| h.residual_sigma_dph),
        azimuth_sigma_residuals_deg: head
            .as_ref()
            .and_then(|h| h.azimuth_sigma_rad)
            .map(rad_to_deg),
        azimuth_sigma_batch_deg: az_batch.map(rad_to_deg),
        sigma_source,
        revolution_azimuths_deg: rev_az,
        bins: binned.map(|b| b.0),
        samples_per_bin: binned.map(|b| b.1),
    };
    if let Some(w) = &weighted {
        carousel.sigma_source = CarouselSigmaSource::NoiseModel;
        carousel.drift_dph_per_h = None;
        carousel.drift_sigma_dph_per_h = None;
        carousel.amplitude_dph = w.as_ref().ok().map(|w| w.amplitude_dph);
        carousel.amplitude_sigma_dph = w.as_ref().ok().and_then(|w| w.amplitude_sigma_dph);
        carousel.bias_dph = w.as_ref().ok().map(|w| w.bias_dph);
        carousel.bias_sigma_dph = w.as_ref().ok().and_then(|w| w.bias_sigma_dph);
    }
    if let Some(h) = &head {
        warnings.extend(
            plausibility::warning(&MeasuredEarthRate {
                horizontal_dph: Some(h.amplitude_dph),
                vertical_dph: h.has_vertical.then_some(h.g_dph[2]),
                scale_h: None,
                scale_v: None,
            })
            .map(CycleWarning::ImplausibleEarthRate),
        );
    }
    let mut missing = group.missing;
    if !group.mid_block {
        missing.extend(
            cyclogram.steps()[group.expected.min(cyclogram.steps().len())..]
                .iter()
                .map(|s| s.label.clone()),
        );
    }
    let end_s = group.dwells.iter().map(|d| d.end_s).fold(t_used, f64::max);
    CycleReport {
        series: group.series.max(1),
        index,
        start_s: group.first.0,
        end_s,
        complete: revolutions >= requested && missing.is_empty(),
        missing,
        dwells: group.dwells,
        azimuth_deg: None,
        azimuth_sigma_deg: None,
        latitude_deg: None,
        latitude_corrected_deg: None,
        latitude_sigma_deg: None,
        latitude_typeset_deg: None,
        sigma_source: None,
        dwell_sigma_dph: None,
        bias_h_dph: None,
        bias_h_sigma_dph: None,
        bias_v_dph: None,
        bias_v_sigma_dph: None,
        scale_h: None,
        scale_v: None,
        k_ratio: None,
        lsq: lsq_report,
        tilt: None,
        carousel: Some(carousel),
        headline,
        channels: None,
        warnings,
    }
}

/// The bias's wander seen by a group's turns: each revolution's fitted bias, and a revolution's
/// time.
struct BiasWander<'a> {
    revolution_biases_dph: &'a [f64],
    revolution_s: f64,
}

impl BiasWander<'_> {
    /// The variance (°/h²) of the difference of two adjacent means of `dwell_s` each, as the
    /// revolutions' biases show it: twice their Allan variance at τ = m revolutions, m the
    /// whole number of revolutions nearest `dwell_s` (block means of m consecutive revolution
    /// biases, their adjacent differences). This is what separates the UP and DN means of a
    /// slowly wandering bias (a Gauss–Markov term of 20 min, flicker), which each dwell's own
    /// batch-means σ cannot see. `None` with fewer than two blocks.
    fn pair_difference_var_dph2(&self, dwell_s: f64) -> Option<f64> {
        if !(self.revolution_s > 0.0 && dwell_s > 0.0) {
            return None;
        }
        let m = ((dwell_s / self.revolution_s).round() as usize).max(1);
        let means: Vec<f64> = self
            .revolution_biases_dph
            .chunks_exact(m)
            .map(|c| c.iter().sum::<f64>() / m as f64)
            .collect();
        if means.len() < 2 {
            return None;
        }
        let sum: f64 = means.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
        let avar = sum / (2.0 * (means.len() - 1) as f64);
        let var = 2.0 * avar;
        var.is_finite().then_some(var)
    }
}

/// 1σ of the latitude when the azimuth's σ comes from batch means: the horizontal amplitude's
/// σ from the scatter of the per-revolution amplitudes (`amplitude_sigma_dph`), and g_z's from
/// the vertical dwells' own σ (`value_sigma_dph`, the reduction's batch means) through the
/// least squares of (b_v, g_z) on those dwells, or, when larger, from the bias's wander between
/// the dwells as the revolutions show it ([`BiasWander`]: κ² · var(ȳ_UP − ȳ_DN) / Δd_z²);
/// φ = atan2(g_z, |g_h|) propagated to first order. `None` without two vertical dwells of
/// different sign that state their σ (then the residuals' σ stands).
fn latitude_sigma_batch_rad(
    head: &CarouselSolution,
    amplitude_sigma_dph: f64,
    dwells: &[DwellReport],
    cyclogram: &Cyclogram,
    kappa: f64,
    wander: &BiasWander<'_>,
) -> Option<f64> {
    if !head.has_vertical {
        return None;
    }
    // Normal equations of rows [1, d_z/κ] with weights 1/σ².
    let (mut n00, mut n01, mut n11) = (0.0, 0.0, 0.0);
    let (mut up, mut down) = (false, false);
    let mut dz_range = (f64::INFINITY, f64::NEG_INFINITY);
    let mut vertical_s = Vec::new();
    for d in dwells {
        let position = &cyclogram.positions()[d.position];
        if !is_vertical_deg(position.elevation_deg) {
            continue;
        }
        let dz = position.axis().unit_vector()[2];
        let sigma = d.value_sigma_dph.filter(|s| s.is_finite() && *s > 0.0)?;
        let w = 1.0 / (sigma * sigma);
        let h1 = dz / kappa;
        n00 += w;
        n01 += w * h1;
        n11 += w * h1 * h1;
        up |= dz > 0.0;
        down |= dz < 0.0;
        dz_range = (dz_range.0.min(dz), dz_range.1.max(dz));
        vertical_s.push(d.end_s - d.start_s);
    }
    let det = n00 * n11 - n01 * n01;
    if !(up && down && det > 0.0) {
        return None;
    }
    let dwell_s = vertical_s.iter().sum::<f64>() / vertical_s.len() as f64;
    let dz_span = dz_range.1 - dz_range.0;
    let var_gz_wander = wander
        .pair_difference_var_dph2(dwell_s)
        .map_or(0.0, |v| kappa * kappa * v / (dz_span * dz_span));
    let var_gz = (n00 / det).max(var_gz_wander);
    let [gx, gy, gz] = head.g_dph;
    let gh = gx.hypot(gy);
    let g2 = gh * gh + gz * gz;
    let var = (gh * gh * var_gz + gz * gz * amplitude_sigma_dph * amplitude_sigma_dph) / (g2 * g2);
    var.is_finite().then(|| var.sqrt())
}

impl Group {
    /// The mean rate when the turns used have a single row's time: the rows' own θ over time.
    fn rotation_rate_fallback(&self) -> f64 {
        let dt = self.last.0 - self.first.0;
        if dt > 0.0 {
            (self.last.1 - self.first.1) / dt
        } else {
            0.0
        }
    }
}

/// The `lsq` block of a group: the carousel fit, its σ by batch means when there are ≥ 3
/// revolutions, else from the residuals.
fn lsq_report(s: &CarouselSolution, azimuth_batch_rad: Option<f64>) -> LsqReport {
    let (azimuth_sigma, source) = match (azimuth_batch_rad, s.azimuth_sigma_rad) {
        (Some(b), _) => (Some(b), Some(LsqSigmaSource::BatchMeans)),
        (None, Some(r)) => (Some(r), Some(LsqSigmaSource::Residuals)),
        (None, None) => (None, None),
    };
    LsqReport {
        bias_model: s.bias_model.name(),
        azimuth_deg: rad_to_deg(s.azimuth_rad),
        azimuth_sigma_deg: azimuth_sigma.map(rad_to_deg),
        latitude_deg: s.latitude_rad.map(rad_to_deg),
        latitude_sigma_deg: s.latitude_sigma_rad.map(rad_to_deg),
        scale: s.scale,
        bias_dph: s.bias_dph,
        bias_v_dph: s.bias_v_dph,
        drift_dph_per_h: s.drift_dph_per_h,
        drift_quadratic_dph_per_h2: s.drift_quadratic_dph_per_h2,
        residual_rms_dph: s.residual_rms_dph,
        dof: usize::try_from(s.dof).unwrap_or(usize::MAX),
        sigma_source: source,
        weak_horizontal: s.weak_horizontal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_wander_is_the_allan_variance_of_the_revolution_biases_worked_by_hand() {
        let w = |b: &'static [f64]| BiasWander {
            revolution_biases_dph: b,
            revolution_s: 60.0,
        };
        // m = 2 (120 s dwells, 60 s turns): block means 0, 1, 2; differences 1, 1; AVAR =
        // 2 / (2·2) = 0.5; the pair difference's variance 2·AVAR = 1.
        let ramp = w(&[0.0, 0.0, 1.0, 1.0, 2.0, 2.0]);
        assert_eq!(ramp.pair_difference_var_dph2(120.0), Some(1.0));
        // m = 1: differences 0, 1, 0, 1, 0; AVAR = 2 / (2·5) = 0.2; variance 0.4.
        assert!((ramp.pair_difference_var_dph2(60.0).unwrap() - 0.4).abs() < 1e-15);
        // An alternation within each block averages out.
        let alternating = w(&[0.0, 1.0, 0.0, 1.0, 0.0, 1.0]);
        assert_eq!(alternating.pair_difference_var_dph2(120.0), Some(0.0));
        // Fewer than two blocks, or no time: nothing to say.
        assert_eq!(w(&[0.0, 1.0, 2.0]).pair_difference_var_dph2(120.0), None);
        assert_eq!(ramp.pair_difference_var_dph2(0.0), None);
    }

    #[test]
    fn bias_wander_of_white_revolution_biases_is_the_variance_of_a_mean_difference() {
        use rand::{Rng, SeedableRng};
        // White biases of σ = 0.3 °/h a turn: the difference of two means of m = 2 turns has
        // variance 2σ²/m = 0.09. 20 000 turns give 9 999 differences of adjacent block means,
        // neighbours correlated by −½ (var d² = 2σ_d⁴, neighbours' covariance ½σ_d⁴), so their
        // mean square has a relative standard error of √(3/9 999) = 1.7 %; the tolerance is
        // 2.3 of those.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        // Box–Muller: the workspace's rand_distr is not a dependency of this crate.
        let biases: Vec<f64> = (0..20_000)
            .map(|_| {
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                0.3 * (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
            })
            .collect();
        let w = BiasWander {
            revolution_biases_dph: &biases,
            revolution_s: 60.0,
        };
        let var = w.pair_difference_var_dph2(120.0).unwrap();
        assert!((var / 0.09 - 1.0).abs() < 0.04, "{var}");
    }

    #[test]
    fn the_chi2_tail_is_the_published_quantile() {
        // χ²₀.₉₉₉ from the tables (NIST/SEMATECH e-Handbook 1.3.6.7.4): 10 → 29.588,
        // 100 → 149.449; Wilson–Hilferty is within 1 % from 10 degrees of freedom up.
        for (dof, table) in [(10, 29.588), (100, 149.449)] {
            let q = chi2_upper_tail(dof);
            assert!((q / table - 1.0).abs() < 0.01, "{dof}: {q} against {table}");
        }
    }

    #[test]
    fn residuals_beyond_the_noise_model_warn_and_within_it_do_not() {
        assert!(chi2_warning("gls", 600.0, 597).is_none());
        assert!(chi2_warning("gls", 0.0, 0).is_none());
        let Some(CycleWarning::Estimator { name, message }) = chi2_warning("gls", 2000.0, 597)
        else {
            panic!("no warning for χ²/dof = 3.4");
        };
        assert_eq!(name, "gls");
        assert!(message.starts_with("the residuals are 3.4 times the noise model's (χ² = 2000 for 597 degrees of freedom"), "{message}");
    }

    #[test]
    fn the_bin_rule_counts_whole_samples() {
        let five = BinOptions::default();
        // 6° a sample: a 5° bin is one sample; 0.006° a sample (6 °/s at 1 kHz): 833.
        assert_eq!(five.samples_per_bin(6.0, 600), 1);
        assert_eq!(five.samples_per_bin(0.006, 600_000), 833);
        // Exactly 5° of two samples stays two (the 10⁻⁹ against round-off).
        assert_eq!(five.samples_per_bin(5.0 / 2.0, 1000), 2);
        assert_eq!(five.samples_per_bin(0.1 + 0.2 + 2.2, 1000), 2);
        // The cap: 10 turns of 0.006° in bins of 0.06° would be 60 000 bins; at most 1000.
        let fine = BinOptions {
            bin_deg: 0.06,
            max_bins: 1000,
        };
        assert_eq!(fine.samples_per_bin(0.006, 600_000), 600);
        assert_eq!(five.samples_per_bin(0.0, 10), 1);
    }

    #[test]
    fn bins_keep_whole_turns_only() {
        // Four rows a turn at 90 °/s and 1 Hz, two rows a bin (bin_deg 180°): one whole turn,
        // then three rows of a partial one, which are left out, bin by bin.
        let rotation = Rotation {
            rate_dps: 90.0,
            start_deg: 0.0,
            revolutions: 1,
            label: "ROT".into(),
        };
        let mut b = Binner::new(
            BinOptions {
                bin_deg: 180.0,
                max_bins: 1000,
            },
            10.0,
        );
        let theta = |k: usize| (90.0 * k as f64).to_radians();
        for k in 0..4 {
            let d = [theta(k).cos(), theta(k).sin(), 0.0];
            b.push(d, k as f64, 10.0 + k as f64, 1.0, &rotation);
        }
        b.turn_done();
        for k in 4..7 {
            b.push([1.0, 0.0, 0.0], k as f64, 0.0, 1.0, &rotation);
        }
        let bins = b.finish();
        assert_eq!(bins.len(), 2);
        assert_eq!(bins[0].samples, 2);
        assert_eq!(bins[1].first_s, 2.0);
        assert_eq!(bins[1].interval_s, 1.0);
        // Rates 12 and 13: mean 12.5; directions (−1, 0) and (0, −1): mean (−0.5, −0.5).
        assert!((bins[1].rate_dph - 12.5).abs() < 1e-12);
        assert!((bins[1].direction[0] + 0.5).abs() < 1e-12);
        assert!((bins[1].direction[1] + 0.5).abs() < 1e-12);
    }
}
