//! From a segmented dwell's samples to its reduced value: settling cut, checks (too short, gaps
//! in time) and the reduction of `gyrocompass_core::reduction`.
//!
//! A logger that records in bursts leaves gaps inside a dwell. A gap is a sampling interval
//! longer than [`GAP_FACTOR`] times the dwell's median interval; by default a gap refuses the
//! dwell, and with `--max-gap SECONDS` ([`DwellOptions::max_gap_s`]) gaps up to that length are
//! accepted: every sample is placed on its slot of the regular time grid so that the reduction's
//! windows are windows of time ([`reduction::reduce_on_grid`]), and the dwell reports its gaps
//! and the time its samples cover.

use gyrocompass_core::reduction::{self, Reduction};
use gyrocompass_core::stats;
use gyrocompass_core::text::Num;

use crate::cyclogram::Cyclogram;
use crate::error::{InputError, InputErrorKind};
use crate::segment::inferred::InferredEvidence;
use crate::segment::{FoundDwell, SegmentationMode};

/// A sampling interval larger than this many times the dwell's median interval is a gap in time.
/// 2.5 lets one missing sample (2×) through, as a lenient skip of one bad row makes.
pub const GAP_FACTOR: f64 = 2.5;

/// Options of the dwell reduction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwellOptions {
    /// The reduction.
    pub reduction: Reduction,
    /// Pre-averaging window, s (the paper's 1 min).
    pub preaverage_s: f64,
    /// Time cut at the start of every dwell, s.
    pub settle_s: f64,
    /// Minimum time covered by samples after the cut, s.
    pub min_dwell_s: f64,
    /// The longest gap in time accepted inside a dwell, s (`--max-gap`); `None`: none is.
    pub max_gap_s: Option<f64>,
}

impl Default for DwellOptions {
    fn default() -> Self {
        Self {
            reduction: Reduction::Paper,
            preaverage_s: 60.0,
            settle_s: 0.0,
            min_dwell_s: 30.0,
            max_gap_s: None,
        }
    }
}

/// One reduced dwell (the `dwells[]` entries of the JSON output).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DwellReport {
    /// The position's label.
    pub label: String,
    /// Table angle θ of the position, degrees.
    pub theta_deg: f64,
    /// Elevation of the position, degrees.
    pub elevation_deg: f64,
    /// Time of the first sample used, s.
    pub start_s: f64,
    /// Time of the last sample used, s.
    pub end_s: f64,
    /// Samples used.
    pub n: usize,
    /// Gaps in time inside the dwell (intervals over 2.5× the median interval), after the cut.
    pub gap_count: usize,
    /// The longest of those gaps, s (`None` without gaps).
    pub longest_gap_s: Option<f64>,
    /// Time covered by the samples used: the span plus one interval, less the gaps, s.
    pub covered_s: f64,
    /// The dwell value, °/h.
    pub value_dph: f64,
    /// Standard deviation of the raw samples, °/h.
    pub raw_std_dph: Option<f64>,
    /// Standard deviation after pre-averaging, °/h.
    pub reduced_std_dph: Option<f64>,
    /// Standard error of the value (batch means over pre-averaging blocks), °/h.
    pub value_sigma_dph: Option<f64>,
    /// Mean temperature, °C.
    pub temperature_c: Option<f64>,
    /// The tilt sensor's means over the dwell and the sensing axis in the level frame (only
    /// when the log has tilt columns; `tilt` in the JSON).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt: Option<DwellTilt>,
    /// How the dwell was found: `label`, `table` or `inferred`.
    pub segmentation: SegmentationMode,
    /// Evidence for an inferred dwell, written as its text.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segmentation_note: Option<InferredEvidence>,
    /// Samples cut by `--settle`.
    pub settle_cut: usize,
    /// Median sampling interval, s.
    pub sample_interval_s: f64,
    /// First and last line of the dwell in its file.
    pub lines: [u64; 2],
    /// Step of the cyclogram (1-based), set when the dwell is placed in a cycle.
    pub step: usize,
    /// Whether the step repeats an earlier position of the cycle.
    pub repeat: bool,
    /// Samples far from the dwell's median (see [`outlier_warning`]): the warning naming the
    /// worst, for the cycle's `warnings`; `None` for a clean dwell (not in the JSON).
    #[serde(skip)]
    pub outliers: Option<String>,
    /// Index of the position in the cyclogram's labels.
    #[serde(skip)]
    pub position: usize,
    /// Run identifier of the dwell, if the log has a `run` column.
    #[serde(skip)]
    pub run: Option<usize>,
}

/// A dwell's tilt-sensor means and, once its cycle is estimated, its sensing axis in the level
/// frame (`dwells[].tilt` in the JSON).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DwellTilt {
    /// Mean of `accel_along_mps2`, m/s².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel_along_mps2: Option<f64>,
    /// Mean of `accel_cross_mps2`, m/s².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel_cross_mps2: Option<f64>,
    /// Mean of `base_tilt_x_deg`, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_tilt_x_deg: Option<f64>,
    /// Mean of `base_tilt_y_deg`, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_tilt_y_deg: Option<f64>,
    /// Table angle of the sensing axis in the level frame, degrees (from the cycle's tilt).
    pub level_theta_deg: Option<f64>,
    /// Elevation of the sensing axis in the level frame, degrees.
    pub level_elevation_deg: Option<f64>,
}

impl DwellTilt {
    /// The means of a dwell's tilt readings, `None` without readings.
    pub fn of(sums: &crate::segment::TiltSums) -> Option<Self> {
        use crate::source::TiltColumns;
        let (kind, [a, b]) = sums.mean()?;
        let accel = kind == TiltColumns::Accel;
        Some(Self {
            accel_along_mps2: accel.then_some(a),
            accel_cross_mps2: accel.then_some(b),
            base_tilt_x_deg: (!accel).then_some(a),
            base_tilt_y_deg: (!accel).then_some(b),
            level_theta_deg: None,
            level_elevation_deg: None,
        })
    }
}

impl DwellReport {
    /// Mid-dwell time, s.
    pub fn mid_time_s(&self) -> f64 {
        0.5 * (self.start_s + self.end_s)
    }
}

/// A sample further than this many robust σ (MAD × [`stats::MAD_TO_SIGMA`]) from its dwell's
/// median is an outlier. Gaussian noise exceeds 10 σ with probability ~10⁻²³, ripple (a sine of
/// amplitude a has a robust σ of 1.05 a) never, so no simulator preset's normal log and not the
/// example campaign fires it; a single 1e12 °/h in a 1 Hz dwell (that moves its mean by 1e10) does.
pub const OUTLIER_ROBUST_SIGMAS: f64 = 10.0;

/// The least distance from the median, °/h, that is an outlier, whatever the spread: the Earth
/// rate Ω. A noiseless dwell (robust σ 0) flags nothing smaller.
pub const OUTLIER_FLOOR_DPH: f64 = 15.041_067;

/// The warning for samples of a dwell beyond [`OUTLIER_ROBUST_SIGMAS`] robust σ (and at least
/// [`OUTLIER_FLOOR_DPH`]) from its median: how many, and the worst one's line and value. `rates`
/// and `lines` are the dwell's samples after the settle cut, `scratch` as long as `rates` and
/// holding the same values in any order (only their median is read; then they are overwritten).
/// `None` when no sample is that far.
pub fn outlier_warning(
    label: &str,
    rates: &[f64],
    lines: &[u64],
    scratch: &mut [f64],
) -> Option<String> {
    if no_outlier_without_the_median(rates) {
        return None;
    }
    outlier_scan(label, rates, lines, scratch)
}

/// [`outlier_warning`] without the histogram's proof: the median, the deviations and, where
/// they do not decide, the MAD.
fn outlier_scan(label: &str, rates: &[f64], lines: &[u64], scratch: &mut [f64]) -> Option<String> {
    let median = stats::median(scratch)?;
    let max_dev = deviations(scratch, rates, median);
    if no_outlier_without_the_mad(scratch, max_dev) {
        return None;
    }
    let sigma = stats::median(scratch)? * stats::MAD_TO_SIGMA;
    let limit = (OUTLIER_ROBUST_SIGMAS * sigma).max(OUTLIER_FLOOR_DPH);
    let mut count = 0usize;
    let mut worst: Option<(usize, f64)> = None;
    for (i, &x) in rates.iter().enumerate() {
        let d = (x - median).abs();
        if d > limit {
            count += 1;
            if worst.is_none_or(|(_, w)| d > w) {
                worst = Some((i, d));
            }
        }
    }
    let (i, _) = worst?;
    Some(format!(
        "outlier in dwell {label} (lines {}–{}): {count} sample(s) beyond {} robust σ of the dwell's median {} °/h (robust σ {} °/h); the worst: line {}, {} °/h (the dwell's value includes it)",
        lines.first().copied().unwrap_or(0),
        lines.last().copied().unwrap_or(0),
        Num(OUTLIER_ROBUST_SIGMAS),
        Num(rounded(median)),
        Num(rounded(sigma)),
        lines.get(i).copied().unwrap_or(0),
        Num(rates[i]),
    ))
}

/// Writes |x − median| of `rates` into `devs` (as far as both go) and returns the largest, 0
/// without any (a NaN is passed over, as `f64::max` does).
///
/// The largest is kept in [`DEVIATION_LANES`] lanes: one running maximum is a chain of
/// dependent `max`es, one per sample; lanes are independent and the compiler vectorizes them.
/// The deviations are ≥ 0 (`abs`), so the largest is one number whatever the order.
fn deviations(devs: &mut [f64], rates: &[f64], median: f64) -> f64 {
    let n = devs.len().min(rates.len());
    let (devs, rates) = (&mut devs[..n], &rates[..n]);
    let mut lanes = [0.0_f64; DEVIATION_LANES];
    let mut dev_chunks = devs.chunks_exact_mut(DEVIATION_LANES);
    let mut rate_chunks = rates.chunks_exact(DEVIATION_LANES);
    for (d, x) in (&mut dev_chunks).zip(&mut rate_chunks) {
        for i in 0..DEVIATION_LANES {
            d[i] = (x[i] - median).abs();
            lanes[i] = lanes[i].max(d[i]);
        }
    }
    let tail = dev_chunks.into_remainder().iter_mut();
    for (d, &x) in tail.zip(rate_chunks.remainder()) {
        *d = (x - median).abs();
        lanes[0] = lanes[0].max(*d);
    }
    lanes.into_iter().fold(0.0, f64::max)
}

/// The running maxima of [`deviations`].
const DEVIATION_LANES: usize = 8;

/// Whether the deviations `devs` (largest `max_dev`) hold no outlier, decided without their
/// median where that is cheap: none when the largest is within the floor, or when more than
/// half the deviations reach the largest one's share of the limit, t = max_dev / (10 · 1.4826)
/// (then both middle values, hence the MAD, are ≥ t, and the limit ≥ max_dev; the factor
/// 1 + 10⁻⁹ covers the rounding of the limit's two products). Otherwise `false`, and the caller
/// takes the MAD (a Monte Carlo dwell saves one selection of its two: 7 % of a cycle).
fn no_outlier_without_the_mad(devs: &[f64], max_dev: f64) -> bool {
    if max_dev <= OUTLIER_FLOOR_DPH {
        return true;
    }
    let share = max_dev / (OUTLIER_ROBUST_SIGMAS * stats::MAD_TO_SIGMA) * (1.0 + 1e-9);
    devs.iter().filter(|&&d| d >= share).count() > devs.len() / 2
}

/// Buckets of the histogram by which [`no_outlier_without_the_median`] brackets the median (one
/// more holds the maximum).
const OUTLIER_BUCKETS: usize = 256;

/// The least dwell that [`no_outlier_without_the_median`] tries to prove quiet.
const OUTLIER_HISTOGRAM_MIN_SAMPLES: usize = 2048;

/// Interleaved histograms: consecutive samples, often in one bucket, do not wait on each other's
/// count.
const HISTOGRAM_LANES: usize = 4;

/// The least, the largest and whether all are finite, in [`DEVIATION_LANES`] independent lanes
/// that the compiler vectorizes (NaNs are passed over by the comparisons and caught by the flag).
fn finite_extremes(xs: &[f64]) -> (f64, f64, bool) {
    let mut lo = [f64::INFINITY; DEVIATION_LANES];
    let mut hi = [f64::NEG_INFINITY; DEVIATION_LANES];
    let mut finite = [true; DEVIATION_LANES];
    let mut chunks = xs.chunks_exact(DEVIATION_LANES);
    for chunk in &mut chunks {
        for i in 0..DEVIATION_LANES {
            let x = chunk[i];
            lo[i] = if x < lo[i] { x } else { lo[i] };
            hi[i] = if x > hi[i] { x } else { hi[i] };
            finite[i] &= x.abs() < f64::INFINITY;
        }
    }
    for &x in chunks.remainder() {
        lo[0] = if x < lo[0] { x } else { lo[0] };
        hi[0] = if x > hi[0] { x } else { hi[0] };
        finite[0] &= x.abs() < f64::INFINITY;
    }
    let least = lo.into_iter().fold(f64::INFINITY, f64::min);
    let largest = hi.into_iter().fold(f64::NEG_INFINITY, f64::max);
    (least, largest, finite.into_iter().all(|f| f))
}

/// Whether the samples `rates` hold no outlier, proved from their range and a histogram, without
/// their median (a selection, most of the scan's cost); `false` where that does not prove it
/// (then the scan takes the median and decides).
///
/// Every deviation from the median (which lies in [min, max]) is at most the range, so a range
/// within the floor holds none. Otherwise the histogram's buckets bracket the median, m ∈ [a, b],
/// so that every deviation is at most D = max(max − a, b − min); and when fewer than half the
/// samples lie within t = D / (10 · 1.4826) of [a, b], at least half the deviations are ≥ t, so
/// the MAD is ≥ t and the limit ≥ D. A sample's bucket is its offset from the minimum in
/// buckets, rounded to an integer in floating point: monotone in the sample and within one of
/// the exact floor (the rounding errors are far below a unit). The bracket takes two buckets of
/// slack on each side and the bounds a relative margin of 10⁻⁶. Typical dwells (noise, ripple)
/// are proved quiet this way; a dwell with a sample near or beyond the limit is left to the scan.
fn no_outlier_without_the_median(rates: &[f64]) -> bool {
    let n = rates.len();
    // Below this the histogram's fixed cost (8 KiB of counts) is more than the selection's.
    if n < OUTLIER_HISTOGRAM_MIN_SAMPLES {
        return false;
    }
    let (lo, hi, finite) = finite_extremes(rates);
    if !finite {
        return false;
    }
    let range = hi - lo;
    if range <= OUTLIER_FLOOR_DPH {
        return true;
    }
    let buckets = OUTLIER_BUCKETS as f64;
    let per_dph = buckets / range;
    // Offsets in 0..=256 buckets: 2⁵² added rounds one to an integer in the low mantissa bits.
    let two_52 = 4_503_599_627_370_496.0_f64;
    let bucket = |x: f64| (((x - lo) * per_dph + two_52).to_bits() & 511) as usize;
    let mut lanes = [[0u32; 512]; HISTOGRAM_LANES];
    let mut chunks = rates.chunks_exact(HISTOGRAM_LANES);
    for chunk in &mut chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            lane[bucket(x)] += 1;
        }
    }
    for &x in chunks.remainder() {
        lanes[0][bucket(x)] += 1;
    }
    let mut counts = [0usize; OUTLIER_BUCKETS + 1];
    for (b, count) in counts.iter_mut().enumerate() {
        *count = lanes.iter().map(|lane| lane[b] as usize).sum();
    }
    // The buckets of the two middle samples (ranks n/2 − 1 and n/2 in order).
    let rank_bucket = |rank: usize| {
        let mut seen = 0usize;
        counts
            .iter()
            .position(|&c| {
                seen += c;
                seen > rank
            })
            .unwrap_or(OUTLIER_BUCKETS)
    };
    let (first, last) = (rank_bucket((n / 2).saturating_sub(1)), rank_bucket(n / 2));
    let width = range / buckets;
    let edge = |b: f64| lo + b * width;
    let a = edge(first as f64 - 2.0).max(lo);
    let b = edge(last as f64 + 3.0).min(hi);
    let margin = 1.0 + 1e-6;
    let most = (hi - a).max(b - lo) * margin;
    let t = most / (OUTLIER_ROBUST_SIGMAS * stats::MAD_TO_SIGMA) * margin;
    // The samples within t of [a, b], counted generously: whole buckets, two more each side.
    let from = ((a - t - lo) / width).floor() - 2.0;
    let to = ((b + t - lo) / width).floor() + 2.0;
    let (from, to) = (from.max(0.0) as usize, to.min(buckets) as usize);
    let near: usize = counts[from..=to.max(from)].iter().sum();
    near < n / 2
}

/// `x` to 4 decimals when that is short, for a message.
fn rounded(x: f64) -> f64 {
    if x.abs() < 1e9 {
        (x * 1e4).round() / 1e4
    } else {
        x
    }
}

/// A dwell of at least this many samples after the cut scans for outliers on a second thread
/// while it is reduced (1 kHz dwells of a minute and more); shorter ones, as in Monte Carlo, do
/// both on the caller's thread, where a thread's start would cost more than it saves.
pub const PARALLEL_SCAN_SAMPLES: usize = 1 << 16;

/// Reduces a found dwell. `path` names the file in errors.
///
/// # Errors
/// [`InputErrorKind::DwellTooShort`] (time range named), [`InputErrorKind::GapInDwell`],
/// [`InputErrorKind::NonFiniteDwell`] when the value or a spread overflows.
pub fn reduce_dwell(
    mut found: FoundDwell,
    cyclogram: &Cyclogram,
    options: &DwellOptions,
    path: &str,
) -> Result<DwellReport, InputError> {
    reduce_found(&mut found, cyclogram, options, path)
}

/// [`reduce_dwell`] of a dwell the caller keeps (its buffers can then hold the next dwell). The
/// dwell's rates after the settle cut may be left reordered (a dwell proved free of outliers is
/// reduced in place, without a copy).
///
/// # Errors
/// As [`reduce_dwell`].
pub fn reduce_found(
    found: &mut FoundDwell,
    cyclogram: &Cyclogram,
    options: &DwellOptions,
    path: &str,
) -> Result<DwellReport, InputError> {
    let FoundDwell {
        dwell,
        mode,
        evidence,
    } = found;
    let (mode, evidence) = (*mode, evidence.clone());
    let label = cyclogram.labels()[dwell.position].clone();
    let spec = &cyclogram.positions()[dwell.position];
    let times = &dwell.times_s;
    let first_line = dwell.lines.first().copied().unwrap_or(0);
    let at = |line: u64, kind| InputError::at(path, line, None, kind);
    let Some(&t0) = times.first() else {
        return Err(at(first_line, InputErrorKind::NoDwells));
    };
    let interval_s = median_interval(times);
    let cut = times.partition_point(|&t| t - t0 < options.settle_s);
    let used_times = &times[cut..];
    let end_s = *times.last().unwrap_or(&t0);
    let gap_threshold_s = GAP_FACTOR * interval_s;
    let mut gap_count = 0usize;
    let mut longest_gap_s: Option<f64> = None;
    let mut gap_excess_s = 0.0;
    let mut refused: Option<usize> = None;
    // Step i is from sample i to i + 1. The stretches without a gap are passed over eight steps
    // at a time (`steps_within`); the gaps are then met one by one, in order.
    let steps = used_times.len().saturating_sub(1);
    let mut i = 0;
    while i < steps {
        i += crate::steps::steps_within(&used_times[i..], gap_threshold_s);
        if i >= steps {
            break;
        }
        let dt = used_times[i + 1] - used_times[i];
        if dt > gap_threshold_s {
            gap_count += 1;
            gap_excess_s += dt - interval_s;
            longest_gap_s = Some(longest_gap_s.map_or(dt, |l| l.max(dt)));
            if refused.is_none() && options.max_gap_s.is_none_or(|m| dt > m) {
                refused = Some(i);
            }
        }
        i += 1;
    }
    let covered_s = match (used_times.first(), used_times.last()) {
        (Some(a), Some(b)) => b - a + interval_s - gap_excess_s,
        _ => 0.0,
    };
    if covered_s < options.min_dwell_s || used_times.len() < 2 {
        return Err(at(
            first_line,
            InputErrorKind::DwellTooShort {
                label,
                start_s: t0,
                end_s,
                duration_s: covered_s,
                min_s: options.min_dwell_s,
            },
        ));
    }
    if let Some(i) = refused {
        return Err(at(
            dwell.lines[cut + i + 1],
            InputErrorKind::GapInDwell {
                label,
                from_s: used_times[i],
                to_s: used_times[i + 1],
                gap_s: used_times[i + 1] - used_times[i],
                interval_s,
                max_gap_s: options.max_gap_s,
            },
        ));
    }
    let window = reduction::preaverage_window(options.preaverage_s, interval_s);
    let used_rates = &dwell.rates_dph[cut..];
    let used_lines = &dwell.lines[cut..];
    // The scan's scratch is then the reduction's copy of the samples.
    let scan = |scratch: &mut [f64]| outlier_scan(&label, used_rates, used_lines, scratch);
    // `rates` holds the used samples (the dwell's own, or a copy), to be reordered.
    let reduce = |rates: &mut [f64]| {
        if gap_count == 0 {
            reduction::reduce(rates, options.reduction, window)
        } else {
            let slots = grid_slots(used_times, interval_s, gap_threshold_s);
            reduction::reduce_on_grid(rates, &|k| slots[k], options.reduction, window)
        }
    };
    // The outlier scan and the reduction are independent functions of the same samples: for a
    // long dwell the scan runs on a second thread meanwhile (when one can be started), on its
    // own copy, which takes it off the path of the samples; the values are the same either way.
    let (outliers, r) = if no_outlier_without_the_median(used_rates) {
        // Proved quiet from a histogram: no scan, no second thread, and the samples reduced in
        // place (nothing reads them after).
        (None, reduce(&mut dwell.rates_dph[cut..]))
    } else if used_rates.len() >= PARALLEL_SCAN_SAMPLES {
        let mut rates = used_rates.to_vec();
        std::thread::scope(|s| {
            let handle =
                std::thread::Builder::new().spawn_scoped(s, || scan(&mut used_rates.to_vec()));
            let r = reduce(&mut rates);
            let outliers = match handle {
                Ok(h) => h.join().unwrap_or_else(|_| scan(&mut used_rates.to_vec())),
                Err(_) => scan(&mut used_rates.to_vec()),
            };
            (outliers, r)
        })
    } else {
        // The reduction first: the scan takes only the median of its scratch, which the
        // reduction's reordering (the median's and trimmed mean's sort) does not change, so the
        // samples need no second copy (and a sorted scratch is the quickest to select in).
        let mut rates = used_rates.to_vec();
        let r = reduce(&mut rates);
        (scan(&mut rates), r)
    };
    let r = r.map_err(|e| at(first_line, InputErrorKind::Invalid(e.to_string())))?;
    let last_line = dwell.lines.last().copied().unwrap_or(first_line);
    let non_finite = [
        ("value", Some(r.value)),
        ("raw spread", r.raw_std),
        ("reduced spread", r.reduced_std),
        ("σ of the value", r.value_sigma),
    ]
    .into_iter()
    .find_map(|(quantity, v)| v.filter(|v| !v.is_finite()).map(|v| (quantity, v)));
    if let Some((quantity, value)) = non_finite {
        return Err(at(
            dwell.lines[cut],
            InputErrorKind::NonFiniteDwell {
                label,
                start_s: used_times[0],
                end_s,
                lines: [dwell.lines[cut], last_line],
                quantity,
                value,
            },
        ));
    }
    Ok(DwellReport {
        label,
        theta_deg: spec.theta_deg,
        elevation_deg: spec.elevation_deg,
        start_s: used_times[0],
        end_s,
        n: r.n,
        gap_count,
        longest_gap_s,
        covered_s,
        value_dph: r.value,
        raw_std_dph: r.raw_std,
        reduced_std_dph: r.reduced_std,
        value_sigma_dph: r.value_sigma,
        temperature_c: (dwell.temperature_count > 0)
            .then(|| dwell.temperature_sum_c / dwell.temperature_count as f64),
        tilt: DwellTilt::of(&dwell.tilt),
        segmentation: mode,
        segmentation_note: evidence,
        settle_cut: cut,
        sample_interval_s: interval_s,
        lines: [dwell.lines[cut], last_line],
        step: 0,
        repeat: false,
        outliers,
        position: dwell.position,
        run: dwell.run,
    })
}

/// The slot of every sample on the regular grid of step `interval_s`: one slot per interval, and
/// for a gap as many as the gap holds intervals.
fn grid_slots(times: &[f64], interval_s: f64, gap_threshold_s: f64) -> Vec<u64> {
    let mut slot = 0u64;
    let mut slots = Vec::with_capacity(times.len());
    slots.push(0);
    for w in times.windows(2) {
        let dt = w[1] - w[0];
        slot += if dt > gap_threshold_s {
            ((dt / interval_s).round() as u64).max(1)
        } else {
            1
        };
        slots.push(slot);
    }
    slots
}

/// Median of the sampling intervals (1 s for a single sample: a dwell of one sample has no
/// interval, and 1 s only sizes its pre-averaging window, which one sample fills anyway).
fn median_interval(times: &[f64]) -> f64 {
    if let Some(m) = few_values_upper_median(times.windows(2).map(|w| w[1] - w[0])) {
        return m;
    }
    let mut dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    stats::upper_median(&mut dts).unwrap_or(1.0)
}

/// The most distinct values [`few_values_upper_median`] counts.
const FEW_VALUES: usize = 16;

/// [`stats::upper_median`] of `values` when they take at most [`FEW_VALUES`] distinct values
/// (the intervals of a logger's grid: a handful of neighbouring doubles), by counting each: the
/// same value, without a copy or a selection; `None` when empty or with more distinct values.
fn few_values_upper_median(values: impl Iterator<Item = f64>) -> Option<f64> {
    // Equal in `total_cmp`'s order means equal bits.
    let mut distinct = [(0u64, 0usize); FEW_VALUES];
    let mut used = 0;
    let mut last = 0;
    let mut n = 0usize;
    // The current run of equal values is counted in a register and added to its value's count
    // when it ends: an increment in memory per value chains every value to the last one's store.
    let (mut run_bits, mut run) = (0u64, 0usize);
    for v in values {
        let bits = v.to_bits();
        n += 1;
        if run > 0 && run_bits == bits {
            run += 1;
            continue;
        }
        if run > 0 {
            distinct[last].1 += run;
        }
        match distinct[..used].iter().position(|&(b, _)| b == bits) {
            Some(i) => last = i,
            None if used < FEW_VALUES => {
                distinct[used] = (bits, 0);
                last = used;
                used += 1;
            }
            None => return None,
        }
        (run_bits, run) = (bits, 1);
    }
    if run > 0 {
        distinct[last].1 += run;
    }
    let distinct = &mut distinct[..used];
    distinct.sort_unstable_by(|a, b| f64::from_bits(a.0).total_cmp(&f64::from_bits(b.0)));
    // The value at index n/2 in order: the first whose cumulative count passes n/2.
    let mid = n / 2;
    let mut below = 0;
    distinct.iter().find_map(|&(bits, count)| {
        below += count;
        (below > mid).then(|| f64::from_bits(bits))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::RawDwell;

    /// The outlier scan with the MAD always taken: what the shortcut must reproduce.
    fn outliers_with_the_mad(rates: &[f64]) -> Option<(usize, usize)> {
        let mut s = rates.to_vec();
        let median = stats::median(&mut s)?;
        let mut devs: Vec<f64> = rates.iter().map(|x| (x - median).abs()).collect();
        let sigma = stats::median(&mut devs)? * stats::MAD_TO_SIGMA;
        let limit = (OUTLIER_ROBUST_SIGMAS * sigma).max(OUTLIER_FLOOR_DPH);
        let beyond: Vec<usize> = (0..rates.len())
            .filter(|&i| (rates[i] - median).abs() > limit)
            .collect();
        let worst = beyond.iter().copied().max_by(|&a, &b| {
            let (da, db) = ((rates[a] - median).abs(), (rates[b] - median).abs());
            da.total_cmp(&db).then(b.cmp(&a))
        })?;
        Some((beyond.len(), worst))
    }

    proptest::proptest! {
        /// The scan's shortcut (no MAD when the deviations decide) gives the full scan's answer:
        /// a ripple of any size, gaussian-ish noise, and outliers from just inside to far beyond
        /// the limit, with ties (repeated values) and even and odd lengths.
        #[test]
        fn the_outlier_scan_without_the_mad_is_the_full_scan(
            n in 1usize..200,
            ripple in 0.0f64..400.0,
            noise in 0.0f64..30.0,
            outliers in proptest::collection::vec((0usize..200, -3000.0f64..3000.0), 0..4),
            quantum in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.01f64..5.0],
            seed in 0u64..1000,
        ) {
            let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let mut uniform = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let mut rates: Vec<f64> = (0..n)
                .map(|i| {
                    let x = 100.0 + if i % 2 == 0 { ripple } else { -ripple } + noise * uniform();
                    if quantum > 0.0 { (x / quantum).round() * quantum } else { x }
                })
                .collect();
            for (i, v) in outliers {
                if i < n {
                    rates[i] += v;
                }
            }
            let lines: Vec<u64> = (2..).take(n).collect();
            let mut scratch = rates.clone();
            let got = outlier_warning("U1", &rates, &lines, &mut scratch);
            let want = outliers_with_the_mad(&rates);
            proptest::prop_assert_eq!(got.is_some(), want.is_some(), "{:?} against {:?}", got, want);
            if let (Some(text), Some((count, worst))) = (got, want) {
                let expected_count = format!("{count} sample(s) beyond");
                let expected_line = format!("the worst: line {}", lines[worst]);
                proptest::prop_assert!(text.contains(&expected_count), "{}", text);
                proptest::prop_assert!(text.contains(&expected_line), "{}", text);
            }
        }
    }

    /// A dwell of `n` samples: a ripple, noise from a sum of uniforms (near normal) or a cube of
    /// one (heavy-tailed), readings quantized, and outliers added.
    fn dwell_rates(
        n: usize,
        (ripple, noise, heavy): (f64, f64, bool),
        quantum: f64,
        outliers: &[(usize, f64)],
        seed: u64,
    ) -> Vec<f64> {
        let mut state = seed | 1;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut rates: Vec<f64> = (0..n)
            .map(|i| {
                let e = if heavy {
                    8.0 * uniform().powi(3)
                } else {
                    uniform() + uniform() + uniform() + uniform()
                };
                let x = -29.6 + ripple * (i as f64 * 0.37).sin() + noise * e;
                if quantum > 0.0 {
                    (x / quantum).round() * quantum
                } else {
                    x
                }
            })
            .collect();
        for &(i, v) in outliers {
            if let Some(r) = rates.get_mut(i) {
                *r += v;
            }
        }
        rates
    }

    #[test]
    fn typical_dwells_are_proved_quiet_without_the_median() {
        for (ripple, noise, heavy) in [
            (0.0, 3.0, false),
            (250.0, 0.5, false),
            (0.0, 0.01, false),
            (5.0, 2.0, true),
        ] {
            let rates = dwell_rates(120_000, (ripple, noise, heavy), 1e-4, &[], 7);
            assert!(
                no_outlier_without_the_median(&rates),
                "{ripple} {noise} {heavy}"
            );
            assert_eq!(outliers_with_the_mad(&rates), None);
        }
        // One sample far out: left to the scan, which finds it.
        let rates = dwell_rates(120_000, (0.0, 3.0, false), 1e-4, &[(500, 400.0)], 7);
        assert!(!no_outlier_without_the_median(&rates));
        assert_eq!(outliers_with_the_mad(&rates), Some((1, 500)));
        // Too few samples, or a NaN: not decided here.
        assert!(!no_outlier_without_the_median(&[1.0, 2.0, 3.0]));
        let mut with_nan = dwell_rates(3000, (0.0, 1.0, false), 0.0, &[], 3);
        with_nan[10] = f64::NAN;
        assert!(!no_outlier_without_the_median(&with_nan));
    }

    proptest::proptest! {
        /// Where the histogram proves a dwell quiet, the full scan finds no outlier: dwells of 2048
        /// to 6000 samples, near-normal and heavy-tailed noise, ripples, quantized readings, and
        /// outliers from well inside to far beyond the limit.
        #[test]
        fn a_dwell_proved_quiet_has_no_outlier(
            n in OUTLIER_HISTOGRAM_MIN_SAMPLES..6000,
            ripple in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0f64..400.0],
            noise in 0.0f64..40.0,
            heavy in proptest::prelude::any::<bool>(),
            quantum in proptest::prop_oneof![proptest::strategy::Just(0.0), 1e-4f64..3.0],
            outliers in proptest::collection::vec((0usize..6000, -3000.0f64..3000.0), 0..4),
            seed in proptest::prelude::any::<u64>(),
        ) {
            let rates = dwell_rates(n, (ripple, noise, heavy), quantum, &outliers, seed);
            if no_outlier_without_the_median(&rates) {
                proptest::prop_assert_eq!(outliers_with_the_mad(&rates), None);
            }
        }
    }

    proptest::proptest! {
        /// The lane-wise deviations are the single running maximum's, bit for bit, with NaNs,
        /// infinities, signed zeros and a scratch shorter or longer than the rates.
        #[test]
        fn deviations_in_lanes_are_the_running_maximum(
            rates in proptest::collection::vec(
                proptest::prop_oneof![
                    -1e3f64..1e3,
                    proptest::sample::select(vec![0.0, -0.0, f64::NAN, f64::INFINITY, -1e300]),
                ],
                0..100,
            ),
            median in proptest::prop_oneof![-1e3f64..1e3, proptest::strategy::Just(f64::NAN)],
            extra in -3isize..3,
        ) {
            let len = (rates.len() as isize + extra).max(0) as usize;
            let mut want_devs = vec![7.0; len];
            let mut want = 0.0_f64;
            for (d, &x) in want_devs.iter_mut().zip(&rates) {
                *d = (x - median).abs();
                want = want.max(*d);
            }
            let mut got_devs = vec![7.0; len];
            let got = deviations(&mut got_devs, &rates, median);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            proptest::prop_assert_eq!(got.to_bits(), want.to_bits());
            proptest::prop_assert_eq!(bits(&got_devs), bits(&want_devs));
        }

        /// Counting in runs gives the selection's upper median: values from a few distinct ones
        /// (more than [`FEW_VALUES`] at times), in runs of any length.
        #[test]
        fn counted_runs_give_the_upper_median(
            runs in proptest::collection::vec((0usize..20, 1usize..6), 0..60),
            palette in proptest::collection::vec(-1e3f64..1e3, 20),
        ) {
            let values: Vec<f64> = runs
                .iter()
                .flat_map(|&(i, len)| std::iter::repeat_n(palette[i], len))
                .collect();
            let mut distinct: Vec<u64> = values.iter().map(|v| v.to_bits()).collect();
            distinct.sort_unstable();
            distinct.dedup();
            let counted = few_values_upper_median(values.iter().copied()).map(f64::to_bits);
            if distinct.len() <= FEW_VALUES {
                let selected = stats::upper_median(&mut values.clone()).map(f64::to_bits);
                proptest::prop_assert_eq!(counted, selected);
            } else {
                proptest::prop_assert_eq!(counted, None);
            }
        }
    }

    #[test]
    fn few_values_median_is_the_upper_median() {
        // Hand cases: the value at index n/2 in order.
        assert_eq!(
            few_values_upper_median([3.0, 1.0, 2.0].into_iter()),
            Some(2.0)
        );
        assert_eq!(few_values_upper_median([1.0, 2.0].into_iter()), Some(2.0));
        assert_eq!(
            few_values_upper_median([0.5, 0.5, 0.25, 0.5].into_iter()),
            Some(0.5)
        );
        assert_eq!(
            few_values_upper_median([-0.0, 0.0].into_iter()).map(f64::to_bits),
            Some(0.0f64.to_bits())
        );
        assert_eq!(few_values_upper_median(std::iter::empty()), None);
        let many: Vec<f64> = (0..=FEW_VALUES).map(|i| i as f64).collect();
        assert_eq!(few_values_upper_median(many.iter().copied()), None);
        // Against the selection on a logger's grid: 1 kHz times over a binade boundary.
        for start in [0.0, 99.997, 8191.9, 16383.95] {
            let times: Vec<f64> = (0..120_000)
                .map(|k| format!("{:.3}", start + k as f64 * 1e-3).parse().unwrap())
                .collect();
            let mut dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
            let selected = stats::upper_median(&mut dts).unwrap();
            let counted = few_values_upper_median(times.windows(2).map(|w| w[1] - w[0]));
            assert_eq!(
                counted.map(f64::to_bits),
                Some(selected.to_bits()),
                "from {start}"
            );
        }
        // With many distinct values the selection decides, as before.
        let times: Vec<f64> = (0..1000).map(|k| (k * k) as f64).collect();
        assert_eq!(median_interval(&times), 999.0);
    }

    fn found(times: &[f64], rates: &[f64]) -> FoundDwell {
        FoundDwell {
            dwell: RawDwell {
                position: 1,
                times_s: times.to_vec(),
                rates_dph: rates.to_vec(),
                lines: (0..times.len() as u64).map(|l| l + 10).collect(),
                ..RawDwell::default()
            },
            mode: SegmentationMode::Label,
            evidence: None,
        }
    }

    /// A dwell long enough for the outlier scan's own thread gives the values of the two
    /// functions called one after the other, bit for bit, with and without a gap.
    #[test]
    fn a_long_dwell_scans_beside_the_reduction_with_the_same_values() {
        let n = PARALLEL_SCAN_SAMPLES + 1000;
        let mut times: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let rates: Vec<f64> = (0..n)
            .map(|i| {
                if i == 5000 {
                    1e6
                } else {
                    (i as f64 * 0.37).sin()
                }
            })
            .collect();
        let lines: Vec<u64> = (0..n as u64).map(|l| l + 10).collect();
        for gap in [false, true] {
            if gap {
                times.iter_mut().skip(n / 2).for_each(|t| *t += 0.004);
            }
            let opts = DwellOptions {
                max_gap_s: Some(1.0),
                ..DwellOptions::default()
            };
            let d =
                reduce_dwell(found(&times, &rates), &Cyclogram::paper(), &opts, "f.csv").unwrap();
            let mut scratch = rates.clone();
            let warning = outlier_warning("U2", &rates, &lines, &mut scratch);
            assert!(warning.as_deref().is_some_and(|w| w.contains("line 5010")));
            assert_eq!(d.outliers, warning);
            let interval = median_interval(&times);
            let window = reduction::preaverage_window(opts.preaverage_s, interval);
            let mut samples = rates.clone();
            let r = if gap {
                let slots = grid_slots(&times, interval, GAP_FACTOR * interval);
                reduction::reduce_on_grid(&mut samples, &|k| slots[k], opts.reduction, window)
            } else {
                reduction::reduce(&mut samples, opts.reduction, window)
            }
            .unwrap();
            assert_eq!(d.gap_count, usize::from(gap));
            assert_eq!(d.value_dph.to_bits(), r.value.to_bits());
            assert_eq!(
                d.value_sigma_dph.map(f64::to_bits),
                r.value_sigma.map(f64::to_bits)
            );
            assert_eq!(
                d.reduced_std_dph.map(f64::to_bits),
                r.reduced_std.map(f64::to_bits)
            );
        }
    }

    /// A short dwell is reduced, then scanned on the reduction's (sorted, for the median and
    /// the trimmed mean) copy: the warning and the values are those of the two functions on
    /// copies of their own, for every reduction, with and without an outlier.
    #[test]
    fn a_short_dwell_scans_the_reductions_copy_with_the_same_values() {
        let n = 300;
        let times: Vec<f64> = (0..n).map(f64::from).collect();
        let lines: Vec<u64> = (0..n as u64).map(|l| l + 10).collect();
        let reductions = [
            Reduction::Paper,
            Reduction::Mean,
            Reduction::Median,
            Reduction::Trimmed { fraction: 0.1 },
        ];
        for spike in [None, Some(1e5)] {
            let rates: Vec<f64> = (0..n)
                .map(|i| match spike {
                    Some(v) if i == 123 => v,
                    _ => 20.0 + 30.0 * (f64::from(i) * 0.37).sin(),
                })
                .collect();
            for reduction in reductions {
                let opts = DwellOptions {
                    reduction,
                    ..DwellOptions::default()
                };
                let d = reduce_dwell(found(&times, &rates), &Cyclogram::paper(), &opts, "f.csv")
                    .unwrap();
                let warning = outlier_warning("U2", &rates, &lines, &mut rates.clone());
                assert_eq!(warning.is_some(), spike.is_some());
                assert_eq!(d.outliers, warning);
                let window = reduction::preaverage_window(opts.preaverage_s, 1.0);
                let r = reduction::reduce(&mut rates.clone(), reduction, window).unwrap();
                assert_eq!(d.value_dph.to_bits(), r.value.to_bits());
                assert_eq!(d.raw_std_dph.map(f64::to_bits), r.raw_std.map(f64::to_bits));
            }
        }
    }

    #[test]
    fn settle_cut_and_value() {
        let times: Vec<f64> = (0..120).map(|i| i as f64 + 0.5).collect();
        let rates: Vec<f64> = (0..120)
            .map(|i| if i < 10 { 1000.0 } else { 5.0 })
            .collect();
        let opts = DwellOptions {
            settle_s: 10.0,
            ..DwellOptions::default()
        };
        let d = reduce_dwell(found(&times, &rates), &Cyclogram::paper(), &opts, "f.csv").unwrap();
        assert_eq!(d.label, "U2");
        assert_eq!(d.theta_deg, 90.0);
        assert_eq!(d.settle_cut, 10);
        assert_eq!(d.n, 110);
        assert!((d.value_dph - 5.0).abs() < 1e-12);
        assert_eq!(d.lines, [20, 129]);
    }

    #[test]
    fn a_dwell_whose_spread_overflows_is_refused() {
        // ±1e200 °/h: finite samples whose squares overflow (the spread comes out NaN), which
        // would be written as null.
        let times: Vec<f64> = (0..60).map(f64::from).collect();
        let rates: Vec<f64> = (0..60)
            .map(|i| if i % 2 == 0 { 1e200 } else { -1e200 })
            .collect();
        let e = reduce_dwell(
            found(&times, &rates),
            &Cyclogram::paper(),
            &DwellOptions::default(),
            "f.csv",
        )
        .unwrap_err();
        assert!(matches!(e.kind(), InputErrorKind::NonFiniteDwell { .. }));
        assert_eq!(
            e.to_string(),
            "f.csv:10: dwell U2 from 0 s to 59 s (lines 10–69): its raw spread is NaN, not a finite number: the rates are too large to reduce (check the rate unit and --rate-scale)"
        );
        // A sum that overflows (the compensated sum gives NaN) is named as the value.
        let e = reduce_dwell(
            found(&times, &[f64::MAX; 60]),
            &Cyclogram::paper(),
            &DwellOptions::default(),
            "f.csv",
        )
        .unwrap_err();
        assert!(e.to_string().contains("its value is NaN,"), "{e}");
    }

    #[test]
    fn short_dwell_and_gap_are_errors() {
        let times: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let e = reduce_dwell(
            found(&times, &[0.0; 20]),
            &Cyclogram::paper(),
            &DwellOptions::default(),
            "f.csv",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:10: dwell U2 from 0 s to 19 s has 20.0 s of samples, less than --min-dwell 30 s"
        );
        let mut times: Vec<f64> = (0..60).map(|i| i as f64).collect();
        times[30..].iter_mut().for_each(|t| *t += 5.0);
        let e = reduce_dwell(
            found(&times, &[0.0; 60]),
            &Cyclogram::paper(),
            &DwellOptions::default(),
            "f.csv",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.csv:40: gap in time inside dwell U2: 6 s between samples at 29 s and 35 s (sampling interval 1 s); accept gaps with --max-gap SECONDS"
        );
        let opts = DwellOptions {
            max_gap_s: Some(5.0),
            ..DwellOptions::default()
        };
        let e = reduce_dwell(
            found(&times, &[0.0; 60]),
            &Cyclogram::paper(),
            &opts,
            "f.csv",
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .ends_with("(sampling interval 1 s), longer than --max-gap 5 s"),
            "{e}"
        );
    }

    #[test]
    fn accepted_gaps_are_reported_and_reduced_by_time() {
        // 1 Hz, 100 samples, a gap of 6 s after the 40th: rate 1 before, 3 after.
        let times: Vec<f64> = (0..100)
            .map(|i| i as f64 + if i >= 40 { 5.0 } else { 0.0 })
            .collect();
        let rates: Vec<f64> = (0..100).map(|i| if i >= 40 { 3.0 } else { 1.0 }).collect();
        let opts = DwellOptions {
            max_gap_s: Some(7.0),
            preaverage_s: 10.0,
            ..DwellOptions::default()
        };
        let d = reduce_dwell(found(&times, &rates), &Cyclogram::paper(), &opts, "f.csv").unwrap();
        assert_eq!(d.n, 100);
        assert_eq!(d.gap_count, 1);
        assert_eq!(d.longest_gap_s, Some(6.0));
        // Span 104 s + one interval, less the 5 s without samples.
        assert_eq!(d.covered_s, 100.0);
        // The paper's value by its definition on the 105-slot grid with 10-slot windows:
        // positions 0..=95, the ones on slots 0..=39 and the threes on 45..=104.
        let overlap =
            |p: i32, lo: i32, hi: i32| f64::from(((p + 9).min(hi) - p.max(lo) + 1).max(0));
        let sum: f64 = (0..=95)
            .map(|p| {
                let (ones, threes) = (overlap(p, 0, 39), overlap(p, 45, 104));
                (ones + 3.0 * threes) / (ones + threes)
            })
            .sum();
        assert!((d.value_dph - sum / 96.0).abs() < 1e-12, "{}", d.value_dph);
        // Gap-free dwells report no gap and their span.
        let plain: Vec<f64> = (0..60).map(f64::from).collect();
        let d = reduce_dwell(
            found(&plain, &[0.0; 60]),
            &Cyclogram::paper(),
            &opts,
            "f.csv",
        )
        .unwrap();
        assert_eq!((d.gap_count, d.longest_gap_s, d.covered_s), (0, None, 60.0));
    }
}
