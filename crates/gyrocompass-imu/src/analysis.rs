//! The whole static analysis of an IMU record: correction, blocks, disturbance detection,
//! the alignment over the quiet data, its uncertainty from the measured noise, and windowed
//! estimates with their scatter.
//!
//! 1. Every sample is corrected ([`crate::bias`]) and mapped into the canonical RFU frame.
//! 2. The record is cut into blocks of `block_s` (default 1 s) on the time axis; each block keeps
//!    its sums and per-axis variances.
//! 3. *Quiet level*: the per-axis median of the block variances (rate and specific force) and the
//!    median and MAD of the block mean rates; at least half of the record must be quiet for this to
//!    be the quiet level. A block is *disturbed* when a variance exceeds `variance_factor` times
//!    the quiet level (vibration, motion), or a mean rate lies more than `rate_sigma` robust
//!    standard deviations from the median (slow rocking that raises the mean but not the
//!    variance). Disturbed blocks are widened by `guard_s` on each side, and quiet stretches
//!    shorter than `min_quiet_s` between them are dropped too. The result is a list of excluded
//!    intervals with the reasons and peak ratios: they are reported, never used.
//! 4. The alignment ([`crate::align`]) is computed from the mean rate and specific force of all
//!    quiet samples.
//! 5. Its uncertainty comes from the measured noise: the quiet runs are cut into batches of
//!    `noise_batch_s` (default 10 s, long enough that the short-term correlated quantisation /
//!    dither noise of an RLG averages out, see `docs/imu.md`), the covariance S of the batch means
//!    is scaled to the covariance of the overall mean, Σ = S·m̄/N (m̄ samples per batch, N used
//!    samples; exact for white noise), and propagated to first order.
//! 6. Windows of `window_s` on the time axis give independent estimates; their scatter is the
//!    empirical check of the propagated uncertainty.
//!
//! # References
//! - IEEE Std 952-2020, annex C (Allan variance; the batch-means view of the noise of a mean).
//! - G. Yan, PSINS toolbox `alignsb.m`; D. H. Titterton, J. L. Weston, §10.3.

use gyrocompass_core::stats::{self, AngleStats, RunningStats, MAD_TO_SIGMA};
use gyrocompass_core::units::{rad_per_s_to_dph, rad_to_deg};
use nalgebra::{Matrix6, Vector3, Vector6};
use serde::Serialize;

use crate::align::{align, propagate, Alignment, AlignmentSigma, Levelling};
use crate::axes::AxisConvention;
use crate::bias::{BiasReport, SensorCorrection};
use crate::error::ImuError;
use crate::record::ImuRecord;

/// Relative noise floor for the detection statistics: a noise-free record has zero variances, and
/// its block means differ only by rounding (~1e-16 relative); 1e-9 of the signal keeps such a
/// record from being flagged while being far below any real sensor noise.
const NOISE_FLOOR_REL: f64 = 1e-9;

/// A window counts only if at least this fraction of it is quiet data.
pub const MIN_WINDOW_FRACTION: f64 = 0.5;

/// At least this many noise batches are needed for a covariance of the mean (with two the
/// covariance has one degree of freedom and is useless as an error bar).
pub const MIN_NOISE_BATCHES: usize = 3;

/// The reasons an interval can be excluded for, in the order they are listed.
pub const REASONS: [&str; 4] = [
    "gyro variance",
    "accel variance",
    "gyro rate level",
    "guard / short quiet gap",
];

/// Settings of [`analyse`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisConfig {
    /// The record's sensor-axis convention.
    pub axes: AxisConvention,
    /// Bias (and misalignment) correction applied first.
    pub correction: SensorCorrection,
    /// Use the accelerometers for levelling (when the record has them).
    pub use_accel: bool,
    /// Block length for the detection statistics, seconds.
    pub block_s: f64,
    /// Window length for the windowed estimates, seconds.
    pub window_s: f64,
    /// Batch length for the noise of the mean, seconds.
    pub noise_batch_s: f64,
    /// Detect and exclude disturbed intervals.
    pub detect: bool,
    /// A block variance this many times the quiet level is disturbed.
    pub variance_factor: f64,
    /// A block mean rate this many robust standard deviations from the median is disturbed.
    pub rate_sigma: f64,
    /// Widening of each disturbed interval on each side, seconds.
    pub guard_s: f64,
    /// Quiet stretches shorter than this between disturbances are excluded too, seconds.
    pub min_quiet_s: f64,
}

impl Default for AnalysisConfig {
    /// The defaults documented in `docs/imu.md` (chosen on the PSINS record, see there).
    fn default() -> Self {
        Self {
            axes: AxisConvention::Rfu,
            correction: SensorCorrection::zero(),
            use_accel: true,
            block_s: 1.0,
            window_s: 60.0,
            noise_batch_s: 10.0,
            detect: true,
            variance_factor: 6.0,
            rate_sigma: 4.0,
            guard_s: 3.0,
            min_quiet_s: 10.0,
        }
    }
}

/// An excluded (disturbed) interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExcludedInterval {
    /// Start, seconds (record time).
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// Length, seconds.
    pub duration_s: f64,
    /// Why: any of `gyro variance`, `accel variance`, `gyro rate level`, and `guard / short quiet
    /// gap` for time excluded only because it borders a disturbance.
    pub reasons: Vec<&'static str>,
    /// Largest block gyro variance over the quiet level inside the interval.
    pub peak_gyro_variance_ratio: f64,
    /// Largest block specific-force variance over the quiet level (0 without accelerometers).
    pub peak_accel_variance_ratio: f64,
    /// Largest block mean-rate deviation, in robust standard deviations.
    pub peak_rate_deviation_sigma: f64,
}

/// One windowed estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowEstimate {
    /// Window start, seconds.
    pub start_s: f64,
    /// Window end, seconds.
    pub end_s: f64,
    /// Quiet data used inside the window, seconds.
    pub used_s: f64,
    /// Heading, degrees; `None` when the window has too little quiet data.
    pub heading_deg: Option<f64>,
    /// Latitude, degrees.
    pub latitude_deg: Option<f64>,
    /// Earth-rate magnitude, °/h.
    pub earth_rate_dph: Option<f64>,
    /// Roll, degrees.
    pub roll_deg: Option<f64>,
    /// Pitch, degrees.
    pub pitch_deg: Option<f64>,
}

/// Scatter of the windowed estimates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowScatter {
    /// Windows with an estimate.
    pub count: u64,
    /// Standard deviation of the window headings, degrees.
    pub heading_std_deg: f64,
    /// Standard deviation of the window latitudes, degrees.
    pub latitude_std_deg: f64,
    /// Standard deviation of the window Earth rates, °/h.
    pub earth_rate_std_dph: f64,
    /// Heading scatter over √count: the empirical σ of the overall heading if windows were
    /// independent, degrees.
    pub heading_sigma_of_mean_deg: f64,
    /// Latitude scatter over √count, degrees.
    pub latitude_sigma_of_mean_deg: f64,
}

/// The quiet level the detection compared against.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuietLevel {
    /// √(median block variance) of each gyro axis (RFU), °/h: the per-sample noise.
    pub gyro_sample_std_dph: [f64; 3],
    /// √(median block variance) of each specific-force axis, m/s².
    pub accel_sample_std_mps2: Option<[f64; 3]>,
    /// Robust standard deviation of the block mean rates, °/h.
    pub gyro_block_mean_std_dph: [f64; 3],
}

/// The detection settings as used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectionSettings {
    /// Whether detection ran.
    pub enabled: bool,
    /// Block length, seconds.
    pub block_s: f64,
    /// Variance factor.
    pub variance_factor: f64,
    /// Rate-level threshold, robust σ.
    pub rate_sigma: f64,
    /// Guard, seconds.
    pub guard_s: f64,
    /// Minimum quiet stretch, seconds.
    pub min_quiet_s: f64,
    /// Noise batch length, seconds.
    pub noise_batch_s: f64,
    /// Noise batches used for the covariance of the mean.
    pub noise_batches: usize,
}

/// The document of `gyrocompass imu --format json` (and of the Python package's `imu`): what
/// was read, then the report's fields.
#[derive(Debug, Clone, Serialize)]
pub struct ImuDocument<'a> {
    /// The input.
    pub input: InputDocument<'a>,
    /// The report.
    #[serde(flatten)]
    pub report: &'a ImuReport,
}

/// The `input` block of [`ImuDocument`].
#[derive(Debug, Clone, Serialize)]
pub struct InputDocument<'a> {
    /// The record's path as given.
    pub path: String,
    /// Its format and columns.
    #[serde(flatten)]
    pub source: &'a crate::record::RecordSource,
}

/// The result of [`analyse`]: degrees, °/h, m/s² and seconds at this interface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImuReport {
    /// Heading of the forward axis, clockwise from true north, [0°, 360°).
    pub heading_deg: f64,
    /// One-sigma heading uncertainty from the measured noise, degrees (`None`: too little data).
    pub heading_sigma_deg: Option<f64>,
    /// Latitude, degrees.
    pub latitude_deg: f64,
    /// One-sigma latitude uncertainty, degrees.
    pub latitude_sigma_deg: Option<f64>,
    /// Magnitude of the measured Earth rate, °/h (the gyro scale check).
    pub earth_rate_dph: f64,
    /// Its one-sigma uncertainty, °/h.
    pub earth_rate_sigma_dph: Option<f64>,
    /// Measured Earth rate over the sidereal 15.041 °/h.
    pub earth_rate_ratio: f64,
    /// Roll, degrees, right side down positive (0 when assumed level).
    pub roll_deg: f64,
    /// Roll uncertainty, degrees.
    pub roll_sigma_deg: Option<f64>,
    /// Pitch, degrees, nose up positive (0 when assumed level).
    pub pitch_deg: f64,
    /// Pitch uncertainty, degrees.
    pub pitch_sigma_deg: Option<f64>,
    /// How the vertical was found.
    pub levelling: Levelling,
    /// The record's axis convention.
    pub axes: AxisConvention,
    /// The correction applied.
    pub bias: BiasReport,
    /// Samples in the record.
    pub samples: usize,
    /// Samples used.
    pub used_samples: usize,
    /// Record duration, seconds.
    pub duration_s: f64,
    /// Quiet time used, seconds.
    pub used_s: f64,
    /// Time excluded as disturbed, seconds.
    pub excluded_s: f64,
    /// Median sample interval, seconds.
    pub sample_interval_s: f64,
    /// Mean corrected rate over the used data, RFU, °/h.
    pub gyro_mean_dph: [f64; 3],
    /// Its one-sigma uncertainty per axis, °/h.
    pub gyro_mean_sigma_dph: Option<[f64; 3]>,
    /// Mean corrected specific force, RFU, m/s².
    pub accel_mean_mps2: Option<[f64; 3]>,
    /// The quiet level.
    pub quiet_level: QuietLevel,
    /// The detection settings.
    pub detection: DetectionSettings,
    /// Windowed estimates.
    pub windows: Vec<WindowEstimate>,
    /// Their scatter (`None` with fewer than two estimated windows).
    pub window_scatter: Option<WindowScatter>,
    /// Excluded intervals.
    pub excluded: Vec<ExcludedInterval>,
    /// Warnings and statements about the method (level-mount assumption, zero biases, ...).
    pub notes: Vec<String>,
}

/// Per-block statistics, RFU, corrected.
#[derive(Debug, Clone)]
struct Block {
    /// Block number on the time axis: start = t0 + index·block_s.
    index: i64,
    n: usize,
    sum_w: Vector3<f64>,
    sum_f: Vector3<f64>,
    var_w: [f64; 3],
    var_f: [f64; 3],
    // Detection outcome.
    gyro_ratio: f64,
    accel_ratio: f64,
    rate_dev: f64,
    flagged: bool,
    quiet: bool,
}

impl Block {
    fn mean_w(&self) -> Vector3<f64> {
        self.sum_w / self.n as f64
    }
}

/// The median of `v`, 0 for none (a record without full blocks has no noise to report).
fn median(mut v: Vec<f64>) -> f64 {
    stats::median(&mut v).unwrap_or(0.0)
}

/// Analyses a static record.
pub fn analyse(record: &ImuRecord, config: &AnalysisConfig) -> Result<ImuReport, ImuError> {
    ImuError::require_positive("block_s", config.block_s)?;
    ImuError::require_positive("window_s", config.window_s)?;
    ImuError::require_positive("noise_batch_s", config.noise_batch_s)?;
    ImuError::require_positive("variance_factor", config.variance_factor)?;
    ImuError::require_positive("rate_sigma", config.rate_sigma)?;
    if !(config.guard_s >= 0.0 && config.min_quiet_s >= 0.0) {
        return Err(ImuError::InvalidConfig {
            name: "guard_s / min_quiet_s",
            value: format!("{} / {}", config.guard_s, config.min_quiet_s),
            reason: "must be zero or positive",
        });
    }
    const MIN_SAMPLES: usize = 4;
    if record.len() < MIN_SAMPLES {
        return Err(ImuError::TooFewSamples {
            got: record.len(),
            need: MIN_SAMPLES,
        });
    }
    let dt_s = record.median_interval_s().unwrap_or(config.block_s);
    if config.block_s < 2.0 * dt_s {
        return Err(ImuError::InvalidConfig {
            name: "block_s",
            value: config.block_s.to_string(),
            reason: "must hold at least two samples",
        });
    }
    let accel = record.accel_mps2.as_ref().filter(|_| config.use_accel);
    let t0 = record.time_s[0];

    // 1–2. Correct, map, and accumulate blocks.
    let mut blocks: Vec<Block> = Vec::new();
    let mut stats = [RunningStats::new(); 6];
    for i in 0..record.len() {
        let index = ((record.time_s[i] - t0) / config.block_s).floor() as i64;
        if blocks.last().is_none_or(|b| b.index != index) {
            if let Some(b) = blocks.last_mut() {
                finish_block(b, &stats);
            }
            stats = [RunningStats::new(); 6];
            blocks.push(Block {
                index,
                n: 0,
                sum_w: Vector3::zeros(),
                sum_f: Vector3::zeros(),
                var_w: [0.0; 3],
                var_f: [0.0; 3],
                gyro_ratio: 0.0,
                accel_ratio: 0.0,
                rate_dev: 0.0,
                flagged: false,
                quiet: true,
            });
        }
        let w = config
            .axes
            .to_rfu(&config.correction.gyro(&record.gyro_rad_s[i]));
        let f = accel.map(|a| config.axes.to_rfu(&config.correction.accel(&a[i])));
        let b = blocks.last_mut().ok_or(ImuError::TooFewSamples {
            got: 0,
            need: MIN_SAMPLES,
        })?;
        b.n += 1;
        b.sum_w += w;
        for k in 0..3 {
            stats[k].push(w[k]);
        }
        if let Some(f) = f {
            b.sum_f += f;
            for k in 0..3 {
                stats[3 + k].push(f[k]);
            }
        }
    }
    if let Some(b) = blocks.last_mut() {
        finish_block(b, &stats);
    }

    // 3. Quiet level and detection.
    let full: Vec<&Block> = blocks.iter().filter(|b| b.n >= 2).collect();
    let axis_median = |get: &dyn Fn(&Block) -> f64| median(full.iter().map(|b| get(b)).collect());
    let var_w_q: [f64; 3] = std::array::from_fn(|k| axis_median(&|b| b.var_w[k]));
    let var_f_q: [f64; 3] = std::array::from_fn(|k| axis_median(&|b| b.var_f[k]));
    let centre: [f64; 3] = std::array::from_fn(|k| axis_median(&|b| b.mean_w()[k]));
    let spread: [f64; 3] =
        std::array::from_fn(|k| MAD_TO_SIGMA * axis_median(&|b| (b.mean_w()[k] - centre[k]).abs()));
    let rate_scale = Vector3::from(centre).norm();
    let force_scale = full.first().map_or(0.0, |b| (b.sum_f / b.n as f64).norm());
    let rate_floor = NOISE_FLOOR_REL * rate_scale + f64::MIN_POSITIVE;
    let force_floor = NOISE_FLOOR_REL * force_scale + f64::MIN_POSITIVE;
    if config.detect {
        for b in blocks.iter_mut().filter(|b| b.n >= 2) {
            let mean = b.mean_w();
            b.gyro_ratio = (0..3)
                .map(|k| b.var_w[k] / var_w_q[k].max(rate_floor * rate_floor))
                .fold(0.0, f64::max);
            b.accel_ratio = if accel.is_some() {
                (0..3)
                    .map(|k| b.var_f[k] / var_f_q[k].max(force_floor * force_floor))
                    .fold(0.0, f64::max)
            } else {
                0.0
            };
            b.rate_dev = (0..3)
                .map(|k| (mean[k] - centre[k]).abs() / spread[k].max(rate_floor))
                .fold(0.0, f64::max);
            b.flagged = b.gyro_ratio > config.variance_factor
                || b.accel_ratio > config.variance_factor
                || b.rate_dev > config.rate_sigma;
        }
        mark_quiet(&mut blocks, config);
    }

    // 4. Overall means over the quiet blocks.
    let quiet: Vec<&Block> = blocks.iter().filter(|b| b.quiet).collect();
    let used_samples: usize = quiet.iter().map(|b| b.n).sum();
    let excluded = excluded_intervals(&blocks, config, t0, record);
    let excluded_s: f64 = excluded.iter().map(|e| e.duration_s).sum();
    if used_samples < MIN_SAMPLES {
        return Err(ImuError::NoQuietData {
            excluded_s,
            duration_s: record.duration_s(),
        });
    }
    let n_used = used_samples as f64;
    let mean_w = quiet.iter().map(|b| b.sum_w).sum::<Vector3<f64>>() / n_used;
    let mean_f = accel.map(|_| quiet.iter().map(|b| b.sum_f).sum::<Vector3<f64>>() / n_used);
    let alignment = align(&mean_w, mean_f.as_ref())?;

    // 5. Noise batches → covariance of the mean → uncertainty.
    let (covariance, batches) = mean_covariance(&blocks, config, n_used);
    let sigma = covariance
        .map(|c| propagate(&mean_w, mean_f.as_ref(), &c))
        .transpose()?;

    // 6. Windows.
    let (windows, window_scatter) = windowed(&blocks, config, t0, dt_s, accel.is_some());

    let mut notes = Vec::new();
    if alignment.levelling == Levelling::AssumedLevel {
        notes.push(
            "no accelerometers used: the mount is assumed level (z up); roll and pitch are not \
             measured, a tilt δ biases latitude by up to δ and heading by about δ·tan(latitude)"
                .to_owned(),
        );
    }
    if matches!(config.correction.source, crate::bias::BiasSource::Zero) {
        notes.push(
            "gyro and accelerometer biases taken as zero: a horizontal gyro bias b shifts the \
             heading by about b/(15.041 °/h · cos latitude) rad"
                .to_owned(),
        );
    }
    if !config.detect {
        notes.push("disturbance detection off: every sample is used".to_owned());
    }
    if sigma.is_none() {
        notes.push(format!(
            "fewer than {MIN_NOISE_BATCHES} quiet noise batches of {} s: no uncertainty",
            config.noise_batch_s
        ));
    }
    let earth = gyrocompass_core::earth::EARTH_RATE_RAD_S;
    let ratio = alignment.earth_rate_rad_s / earth;
    if let Some(s) = &sigma {
        let off = (alignment.earth_rate_rad_s - earth).abs();
        if off > 3.0 * s.earth_rate_rad_s {
            notes.push(format!(
                "measured Earth rate is {:+.2} % off 15.041 °/h ({:.1} σ): gyro scale, biases or residual motion",
                100.0 * (ratio - 1.0),
                off / s.earth_rate_rad_s.max(f64::MIN_POSITIVE)
            ));
        }
        if let Some(ws) = &window_scatter {
            let propagated = rad_to_deg(s.heading_rad);
            if ws.heading_sigma_of_mean_deg > 2.0 * propagated {
                notes.push(format!(
                    "window scatter ({:.3}° over √{}) is more than twice the noise-propagated heading σ ({:.3}°): the error is correlated beyond {} s (drift, residual motion)",
                    ws.heading_sigma_of_mean_deg, ws.count, propagated, config.noise_batch_s
                ));
            }
        }
    }
    Ok(build_report(BuildParts {
        record,
        config,
        alignment,
        sigma,
        covariance,
        mean_w,
        mean_f,
        used_samples,
        dt_s,
        excluded,
        excluded_s,
        windows,
        window_scatter,
        notes,
        batches,
        quiet_level: QuietLevel {
            gyro_sample_std_dph: var_w_q.map(|v| rad_per_s_to_dph(v.sqrt())),
            accel_sample_std_mps2: accel.map(|_| var_f_q.map(f64::sqrt)),
            gyro_block_mean_std_dph: spread.map(rad_per_s_to_dph),
        },
    }))
}

fn finish_block(b: &mut Block, stats: &[RunningStats; 6]) {
    for k in 0..3 {
        b.var_w[k] = stats[k].std().map_or(0.0, |s| s * s);
        b.var_f[k] = stats[3 + k].std().map_or(0.0, |s| s * s);
    }
}

/// Widens flagged blocks by the guard and drops short quiet stretches.
fn mark_quiet(blocks: &mut [Block], config: &AnalysisConfig) {
    let guard = (config.guard_s / config.block_s).ceil() as i64;
    let flagged: Vec<i64> = blocks
        .iter()
        .filter(|b| b.flagged)
        .map(|b| b.index)
        .collect();
    for b in blocks.iter_mut() {
        // `flagged` is sorted: find the nearest flagged index.
        let pos = flagged.partition_point(|&k| k < b.index - guard);
        b.quiet = flagged.get(pos).is_none_or(|&k| k > b.index + guard);
    }
    // Quiet runs: consecutive indices, all quiet.
    let min_blocks = (config.min_quiet_s / config.block_s).ceil() as usize;
    let mut i = 0;
    while i < blocks.len() {
        if !blocks[i].quiet {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < blocks.len() && blocks[j].quiet && blocks[j].index == blocks[j - 1].index + 1 {
            j += 1;
        }
        if j - i < min_blocks {
            blocks[i..j].iter_mut().for_each(|b| b.quiet = false);
        }
        i = j;
    }
}

/// Maximal runs of non-quiet blocks as time intervals with reasons and peaks.
fn excluded_intervals(
    blocks: &[Block],
    config: &AnalysisConfig,
    t0: f64,
    record: &ImuRecord,
) -> Vec<ExcludedInterval> {
    let t_end = record.time_s.last().copied().unwrap_or(t0);
    let mut out: Vec<ExcludedInterval> = Vec::new();
    let mut last_index: Option<i64> = None;
    for b in blocks.iter().filter(|b| !b.quiet) {
        let start = t0 + b.index as f64 * config.block_s;
        let end = (start + config.block_s).min(t_end);
        let contiguous = last_index == Some(b.index - 1);
        last_index = Some(b.index);
        if !contiguous || out.is_empty() {
            out.push(ExcludedInterval {
                start_s: start,
                end_s: end,
                duration_s: 0.0,
                reasons: Vec::new(),
                peak_gyro_variance_ratio: 0.0,
                peak_accel_variance_ratio: 0.0,
                peak_rate_deviation_sigma: 0.0,
            });
        }
        let Some(e) = out.last_mut() else { continue };
        e.end_s = end;
        e.duration_s = e.end_s - e.start_s;
        e.peak_gyro_variance_ratio = e.peak_gyro_variance_ratio.max(b.gyro_ratio);
        e.peak_accel_variance_ratio = e.peak_accel_variance_ratio.max(b.accel_ratio);
        e.peak_rate_deviation_sigma = e.peak_rate_deviation_sigma.max(b.rate_dev);
        let mut add = |r: &'static str| {
            if !e.reasons.contains(&r) {
                e.reasons.push(r);
                e.reasons
                    .sort_by_key(|r| REASONS.iter().position(|k| k == r));
            }
        };
        if b.gyro_ratio > config.variance_factor {
            add(REASONS[0]);
        }
        if b.accel_ratio > config.variance_factor {
            add(REASONS[1]);
        }
        if b.rate_dev > config.rate_sigma {
            add(REASONS[2]);
        }
        if !b.flagged {
            add(REASONS[3]);
        }
    }
    out
}

/// Covariance of the overall mean (ω, f) from batch means over the quiet runs.
fn mean_covariance(
    blocks: &[Block],
    config: &AnalysisConfig,
    n_used: f64,
) -> (Option<Matrix6<f64>>, usize) {
    let per_batch = ((config.noise_batch_s / config.block_s).round() as usize).max(1);
    let mut means: Vec<Vector6<f64>> = Vec::new();
    let mut samples = 0usize;
    let mut run: Vec<&Block> = Vec::new();
    let mut flush = |run: &mut Vec<&Block>| {
        for chunk in run.chunks_exact(per_batch) {
            let n: usize = chunk.iter().map(|b| b.n).sum();
            let w: Vector3<f64> = chunk.iter().map(|b| b.sum_w).sum();
            let f: Vector3<f64> = chunk.iter().map(|b| b.sum_f).sum();
            let mut v = Vector6::zeros();
            v.fixed_rows_mut::<3>(0).copy_from(&(w / n as f64));
            v.fixed_rows_mut::<3>(3).copy_from(&(f / n as f64));
            means.push(v);
            samples += n;
        }
        run.clear();
    };
    for b in blocks {
        let breaks = !b.quiet || run.last().is_some_and(|p| p.index + 1 != b.index);
        if breaks {
            flush(&mut run);
        }
        if b.quiet {
            run.push(b);
        }
    }
    flush(&mut run);
    let count = means.len();
    if count < MIN_NOISE_BATCHES {
        return (None, count);
    }
    let mean: Vector6<f64> = means.iter().sum::<Vector6<f64>>() / count as f64;
    let s: Matrix6<f64> = means
        .iter()
        .map(|m| (m - mean) * (m - mean).transpose())
        .sum::<Matrix6<f64>>()
        / (count - 1) as f64;
    let samples_per_batch = samples as f64 / count as f64;
    (Some(s * (samples_per_batch / n_used)), count)
}

/// Windowed estimates and their scatter.
fn windowed(
    blocks: &[Block],
    config: &AnalysisConfig,
    t0: f64,
    dt_s: f64,
    has_accel: bool,
) -> (Vec<WindowEstimate>, Option<WindowScatter>) {
    let mut windows: Vec<WindowEstimate> = Vec::new();
    let mut heading = AngleStats::new();
    let mut latitude = RunningStats::new();
    let mut rate = RunningStats::new();
    let window_of =
        |b: &Block| ((b.index as f64 * config.block_s) / config.window_s).floor() as i64;
    let mut i = 0;
    while i < blocks.len() {
        let w = window_of(&blocks[i]);
        let mut j = i;
        while j < blocks.len() && window_of(&blocks[j]) == w {
            j += 1;
        }
        let used: Vec<&Block> = blocks[i..j].iter().filter(|b| b.quiet).collect();
        let n: usize = used.iter().map(|b| b.n).sum();
        let used_s = n as f64 * dt_s;
        let start_s = t0 + w as f64 * config.window_s;
        let mut est = WindowEstimate {
            start_s,
            end_s: start_s + config.window_s,
            used_s,
            heading_deg: None,
            latitude_deg: None,
            earth_rate_dph: None,
            roll_deg: None,
            pitch_deg: None,
        };
        if used_s >= MIN_WINDOW_FRACTION * config.window_s && n > 0 {
            let mw = used.iter().map(|b| b.sum_w).sum::<Vector3<f64>>() / n as f64;
            let mf =
                has_accel.then(|| used.iter().map(|b| b.sum_f).sum::<Vector3<f64>>() / n as f64);
            if let Ok(a) = align(&mw, mf.as_ref()) {
                heading.push(a.heading_rad);
                latitude.push(a.latitude_rad);
                rate.push(a.earth_rate_rad_s);
                est.heading_deg = Some(rad_to_deg(a.heading_rad));
                est.latitude_deg = Some(rad_to_deg(a.latitude_rad));
                est.earth_rate_dph = Some(rad_per_s_to_dph(a.earth_rate_rad_s));
                est.roll_deg = Some(rad_to_deg(a.roll_rad));
                est.pitch_deg = Some(rad_to_deg(a.pitch_rad));
            }
        }
        windows.push(est);
        i = j;
    }
    let scatter = heading.std_rad().map(|h| {
        let count = heading.count();
        let root = (count as f64).sqrt();
        let lat = latitude.std().unwrap_or(0.0);
        WindowScatter {
            count,
            heading_std_deg: rad_to_deg(h),
            latitude_std_deg: rad_to_deg(lat),
            earth_rate_std_dph: rad_per_s_to_dph(rate.std().unwrap_or(0.0)),
            heading_sigma_of_mean_deg: rad_to_deg(h) / root,
            latitude_sigma_of_mean_deg: rad_to_deg(lat) / root,
        }
    });
    (windows, scatter)
}

struct BuildParts<'a> {
    record: &'a ImuRecord,
    config: &'a AnalysisConfig,
    alignment: Alignment,
    sigma: Option<AlignmentSigma>,
    covariance: Option<Matrix6<f64>>,
    mean_w: Vector3<f64>,
    mean_f: Option<Vector3<f64>>,
    used_samples: usize,
    dt_s: f64,
    excluded: Vec<ExcludedInterval>,
    excluded_s: f64,
    windows: Vec<WindowEstimate>,
    window_scatter: Option<WindowScatter>,
    notes: Vec<String>,
    batches: usize,
    quiet_level: QuietLevel,
}

fn build_report(p: BuildParts<'_>) -> ImuReport {
    let a = &p.alignment;
    let deg = |f: fn(&AlignmentSigma) -> f64| p.sigma.as_ref().map(|s| rad_to_deg(f(s)));
    let assumed = a.levelling == Levelling::AssumedLevel;
    let attitude_sigma = |f: fn(&AlignmentSigma) -> f64| if assumed { None } else { deg(f) };
    ImuReport {
        heading_deg: rad_to_deg(a.heading_rad),
        heading_sigma_deg: deg(|s| s.heading_rad),
        latitude_deg: rad_to_deg(a.latitude_rad),
        latitude_sigma_deg: deg(|s| s.latitude_rad),
        earth_rate_dph: rad_per_s_to_dph(a.earth_rate_rad_s),
        earth_rate_sigma_dph: p
            .sigma
            .as_ref()
            .map(|s| rad_per_s_to_dph(s.earth_rate_rad_s)),
        earth_rate_ratio: a.earth_rate_rad_s / gyrocompass_core::earth::EARTH_RATE_RAD_S,
        roll_deg: rad_to_deg(a.roll_rad),
        roll_sigma_deg: attitude_sigma(|s| s.roll_rad),
        pitch_deg: rad_to_deg(a.pitch_rad),
        pitch_sigma_deg: attitude_sigma(|s| s.pitch_rad),
        levelling: a.levelling,
        axes: p.config.axes,
        bias: p.config.correction.report(),
        samples: p.record.len(),
        used_samples: p.used_samples,
        duration_s: p.record.duration_s(),
        used_s: p.used_samples as f64 * p.dt_s,
        excluded_s: p.excluded_s,
        sample_interval_s: p.dt_s,
        gyro_mean_dph: p.mean_w.map(rad_per_s_to_dph).into(),
        gyro_mean_sigma_dph: p
            .covariance
            .map(|c| std::array::from_fn(|k| rad_per_s_to_dph(c[(k, k)].max(0.0).sqrt()))),
        accel_mean_mps2: p.mean_f.map(Into::into),
        quiet_level: p.quiet_level,
        detection: DetectionSettings {
            enabled: p.config.detect,
            block_s: p.config.block_s,
            variance_factor: p.config.variance_factor,
            rate_sigma: p.config.rate_sigma,
            guard_s: p.config.guard_s,
            min_quiet_s: p.config.min_quiet_s,
            noise_batch_s: p.config.noise_batch_s,
            noise_batches: p.batches,
        },
        windows: p.windows,
        window_scatter: p.window_scatter,
        excluded: p.excluded,
        notes: p.notes,
    }
}
