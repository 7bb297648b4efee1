//! Reducing a dwell's samples to one value, with its spreads.
//!
//! The paper (Zamorskyi et al. 2022, §"results") reduces each 2-min dwell of 1 s samples by
//! "pre-averaging over 1 min, then the mean of the pre-averaged values". We read that as a
//! moving average of window w = 60 s (full windows only: n − w + 1 values) followed by the mean of
//! those values; the reported spreads are the standard deviation of the raw samples (±253.8 °/h)
//! and of the moving averages (±0.018 °/h). The mean of the moving averages is a weighted mean of
//! the samples with a trapezoidal weight; for w = 1 it is the plain mean.
//!
//! All reductions report the same spreads so that dwells reduced differently can be compared:
//! `raw_std` (samples), `reduced_std` (w-sample moving averages) and `value_sigma`, a standard
//! error of the value by the method of batch means over non-overlapping w-sample blocks, which
//! stays honest when the fast ripple is strongly correlated from sample to sample.
//!
//! A logger that drops samples leaves holes in the time grid; [`reduce_on_grid`] places every
//! sample on its grid slot so that the windows and blocks above are windows of *time* (w slots),
//! the empty ones skipped, while the mean, median and trimmed mean stay over the samples.

use crate::math;
use crate::stats::CompensatedSum;
use crate::CoreError;

/// How a dwell is reduced to one value.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Reduction {
    /// The paper's: w-sample moving average, then the mean of the moving averages.
    Paper,
    /// Plain arithmetic mean.
    Mean,
    /// Median (robust to spikes).
    Median,
    /// Symmetric trimmed mean, cutting this fraction of the sorted samples at each end.
    Trimmed {
        /// Fraction cut at each end, in [0, 0.5).
        fraction: f64,
    },
}

impl Reduction {
    /// Default trimming fraction per side of [`Reduction::Trimmed`]: 10 %.
    pub const DEFAULT_TRIM_FRACTION: f64 = 0.1;

    /// The reduction's command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Reduction::Paper => "paper",
            Reduction::Mean => "mean",
            Reduction::Median => "median",
            Reduction::Trimmed { .. } => "trimmed",
        }
    }
}

/// One dwell reduced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedDwell {
    /// Number of samples used.
    pub n: usize,
    /// The dwell value, in the samples' unit.
    pub value: f64,
    /// Sample standard deviation of the raw samples (`None` for n < 2).
    pub raw_std: Option<f64>,
    /// Sample standard deviation of the w-sample moving averages (`None` with fewer than two).
    pub reduced_std: Option<f64>,
    /// Standard error of `value` by batch means over w-sample blocks (or raw_std/√n with fewer
    /// than two blocks); `None` for n < 2.
    pub value_sigma: Option<f64>,
}

/// The pre-averaging window of the paper's reduction in samples: `window_s` at the sampling
/// interval `interval_s`, rounded, at least one.
pub fn preaverage_window(window_s: f64, interval_s: f64) -> usize {
    (math::round(window_s / interval_s) as usize).max(1)
}

/// Reduces `samples` (in time order, evenly spaced) with `reduction`, pre-averaging window
/// `window` samples (the paper's 1 min; clamped to n).
///
/// `samples` is reordered in place by the median and trimmed reductions (they sort); the spreads
/// are computed before that.
///
/// # Errors
/// [`CoreError::NoSamples`] for an empty slice, [`CoreError::NonFinite`] for NaN or ±∞ (index of
/// the first), [`CoreError::InvalidParameter`] for a zero window or a trim fraction outside
/// [0, 0.5).
pub fn reduce(
    samples: &mut [f64],
    reduction: Reduction,
    window: usize,
) -> Result<ReducedDwell, CoreError> {
    reduce_slots(samples, |k| k as u64, reduction, window, true)
}

/// Reduces samples that sit on a regular time grid with holes (a logger that drops samples):
/// `slot(k)` is the grid slot of sample k (slot 0 for the first, strictly increasing; a gap of
/// m missing samples advances the slot by m + 1), and `window` counts slots, i.e. time.
///
/// The mean, median and trimmed mean are over the samples. The paper's moving average is over
/// time windows of `window` slots at every slot position (full windows only), each the mean of
/// the samples it holds; windows that hold none are skipped. The batch-means σ is over
/// non-overlapping time blocks of `window` slots (empty ones skipped), not over blocks of
/// `window` samples. Without holes (`slot(k) = k`) this is [`reduce`], to the last bit.
///
/// # Errors
/// As [`reduce`], and [`CoreError::InvalidParameter`] when the slots do not start at 0 or do
/// not increase.
pub fn reduce_on_grid(
    samples: &mut [f64],
    slot: &impl Fn(usize) -> u64,
    reduction: Reduction,
    window: usize,
) -> Result<ReducedDwell, CoreError> {
    reduce_slots(samples, slot, reduction, window, false)
}

/// [`reduce_on_grid`] for any slot function; `regular` says that `slot(k) = k` ([`reduce`]),
/// whose moving average then runs on indices alone.
fn reduce_slots<S: Fn(usize) -> u64 + Copy>(
    samples: &mut [f64],
    slot: S,
    reduction: Reduction,
    window: usize,
    regular: bool,
) -> Result<ReducedDwell, CoreError> {
    let n = samples.len();
    if n == 0 {
        return Err(CoreError::NoSamples);
    }
    if window == 0 {
        return Err(CoreError::InvalidParameter {
            name: "window",
            reason: "the pre-averaging window must be at least one sample",
        });
    }
    if !all_finite(samples) {
        let index = samples.iter().position(|x| !x.is_finite()).unwrap_or(0);
        return Err(CoreError::NonFinite { index });
    }
    if slot(0) != 0 || (1..n).any(|k| slot(k) <= slot(k - 1)) {
        return Err(CoreError::InvalidParameter {
            name: "slot",
            reason: "grid slots must start at 0 and increase strictly",
        });
    }
    let slots = slot(n - 1) + 1;
    let w = (window as u64).min(slots);
    let (mean, blocks) = mean_and_block_means(samples, slot, w);
    let spreads = if regular {
        moving_average_regular(samples, w as usize, mean)
    } else {
        moving_average_on_grid(samples, slot, w, mean)
    };
    let value_sigma = batch_means_sigma(&blocks, samples, slot, w, mean)
        .or_else(|| spreads.raw_std.map(|s| s / math::sqrt(n as f64)));

    let value = match reduction {
        Reduction::Paper => spreads.ma_mean,
        Reduction::Mean => mean,
        Reduction::Median => {
            sort(samples);
            if n % 2 == 1 {
                samples[n / 2]
            } else {
                0.5 * (samples[n / 2 - 1] + samples[n / 2])
            }
        }
        Reduction::Trimmed { fraction } => {
            if !(0.0..0.5).contains(&fraction) {
                return Err(CoreError::InvalidParameter {
                    name: "trim fraction",
                    reason: "must be in [0, 0.5)",
                });
            }
            sort(samples);
            let cut = math::floor(fraction * n as f64) as usize;
            mean_of(&samples[cut..n - cut])
        }
    };
    Ok(ReducedDwell {
        n,
        value,
        raw_std: spreads.raw_std,
        reduced_std: spreads.reduced_std,
        value_sigma,
    })
}

/// Whether no sample is NaN or ±∞, in chunks without an early exit inside, which the compiler
/// vectorizes (a search for the first stops at every sample); the search runs only for an error.
fn all_finite(xs: &[f64]) -> bool {
    xs.chunks(64)
        .all(|chunk| chunk.iter().fold(true, |ok, x| ok & x.is_finite()))
}

fn sort(samples: &mut [f64]) {
    // Finite values only reach here, so total_cmp orders them numerically.
    samples.sort_unstable_by(f64::total_cmp);
}

fn mean_of(xs: &[f64]) -> f64 {
    let mut s = CompensatedSum::new();
    xs.iter().for_each(|&x| s.add(x));
    s.total() / xs.len() as f64
}

/// Sample standard deviation from the compensated sum of squared deviations of n values.
fn std_from(squares: &CompensatedSum, n: usize) -> Option<f64> {
    (n > 1).then(|| math::sqrt(squares.total() / (n - 1) as f64))
}

/// The most block means kept on the stack; with more (windows under 1/64 of the dwell) they are
/// summed again from the samples when needed.
const KEPT_BLOCK_MEANS: usize = 64;

/// The means of the full, non-empty w-slot time blocks, in order: how many, and the first
/// [`KEPT_BLOCK_MEANS`] of them.
struct BlockMeans {
    count: usize,
    kept: [f64; KEPT_BLOCK_MEANS],
}

/// The mean of the samples and the means of the blocks, in one pass: the dwell's sum and the
/// block's are independent chains of compensated adds that overlap, each fed the same terms in
/// the same order as a pass of its own.
fn mean_and_block_means<S: Fn(usize) -> u64 + Copy>(
    xs: &[f64],
    slot: S,
    w: u64,
) -> (f64, BlockMeans) {
    let mut total = CompensatedSum::new();
    let mut blocks = BlockMeans {
        count: 0,
        kept: [0.0; KEPT_BLOCK_MEANS],
    };
    let mut end = 0;
    for range in block_ranges(xs.len(), slot, w) {
        let block = if range.start == 0 {
            // The first block's sum is the dwell's so far: the same terms from an empty sum.
            xs[range.clone()].iter().for_each(|&x| total.add(x));
            total
        } else {
            let mut block = CompensatedSum::new();
            for &x in &xs[range.clone()] {
                total.add(x);
                block.add(x);
            }
            block
        };
        if let Some(kept) = blocks.kept.get_mut(blocks.count) {
            *kept = block.total() / range.len() as f64;
        }
        blocks.count += 1;
        end = range.end;
    }
    // The samples after the last full block.
    xs[end..].iter().for_each(|&x| total.add(x));
    (total.total() / xs.len() as f64, blocks)
}

/// The spreads that come out of the moving average's pass.
struct Spreads {
    /// Mean of the moving averages.
    ma_mean: f64,
    /// Sample std of the moving averages.
    reduced_std: Option<f64>,
    /// Sample std of the samples about their mean.
    raw_std: Option<f64>,
}

/// The moving averages' mean and sample std as the grid's run-by-run pass
/// ([`moving_average_on_grid`]) gives them for `slot(k) = k`, where every run is one position
/// long: the factors of one and the slot arithmetic drop out, the compensated sums get the same
/// terms in the same order. The squared deviations of the raw std ride on the entering samples.
fn moving_average_regular(xs: &[f64], w: usize, mean: f64) -> Spreads {
    let n = xs.len();
    let mut window = CompensatedSum::new();
    let mut squares = CompensatedSum::new();
    for &x in &xs[..w] {
        let d = x - mean;
        window.add(d);
        squares.add(d * d);
    }
    let size = w as f64;
    let shift = window.total() / size;
    let (mut sum, mut sq, mut lin) = (
        CompensatedSum::new(),
        CompensatedSum::new(),
        CompensatedSum::new(),
    );
    // Position p's window holds samples p ..= p + w − 1; sample p + w enters, then p leaves.
    for (&leaving, &entering) in xs.iter().zip(&xs[w..]) {
        let average = window.total() / size;
        sum.add(average);
        let d = average - shift;
        lin.add(d);
        sq.add(d * d);
        let e = entering - mean;
        window.add(e);
        squares.add(e * e);
        window.add(-(leaving - mean));
    }
    // The last position.
    let average = window.total() / size;
    sum.add(average);
    let d = average - shift;
    lin.add(d);
    sq.add(d * d);
    let count = (n - w + 1) as u64;
    ma_spreads(mean, &sum, &lin, &sq, count, std_from(&squares, n))
}

/// The spreads from the moving averages' sums (`lin`, `sq` about the first average) over
/// `count` positions.
fn ma_spreads(
    mean: f64,
    sum: &CompensatedSum,
    lin: &CompensatedSum,
    sq: &CompensatedSum,
    count: u64,
    raw_std: Option<f64>,
) -> Spreads {
    let ma_mean = mean + sum.total() / count as f64;
    let reduced_std = (count > 1).then(|| {
        let c = count as f64;
        let var = (sq.total() - lin.total() * lin.total() / c) / (c - 1.0);
        math::sqrt(var.max(0.0))
    });
    Spreads {
        ma_mean,
        reduced_std,
        raw_std,
    }
}

/// Mean and sample std of the moving averages over w-slot time windows (full windows only, empty
/// ones skipped; see [`reduce_on_grid`]), and the raw std. Works on deviations from `mean` so
/// that a large bias does not cost digits in the running window sum.
///
/// The window content changes only where a sample enters or leaves it, so the positions are
/// visited in runs of equal content: O(n) whatever the length of the gaps. Every sample enters
/// once, in order, which is where its squared deviation joins the raw std's sum.
fn moving_average_on_grid<S: Fn(usize) -> u64>(xs: &[f64], slot: S, w: u64, mean: f64) -> Spreads {
    let n = xs.len();
    let last = slot(n - 1) + 1 - w;
    let mut window = CompensatedSum::new();
    let mut squares = CompensatedSum::new();
    // The window at position p holds samples lo..hi (slots p ..= p + w − 1).
    let (mut lo, mut hi) = (0usize, 0usize);
    let mut enter = |hi: &mut usize, window: &mut CompensatedSum| {
        let d = xs[*hi] - mean;
        window.add(d);
        squares.add(d * d);
        *hi += 1;
    };
    while hi < n && slot(hi) < w {
        enter(&mut hi, &mut window);
    }
    let mut p = 0u64;
    let mut count = 0u64;
    let mut sum = CompensatedSum::new();
    // Second moments are accumulated about the first moving average (shifted data).
    let shift = window.total() / (hi - lo) as f64;
    let mut sq = CompensatedSum::new();
    let mut lin = CompensatedSum::new();
    loop {
        let enters = if hi < n { slot(hi) + 1 - w } else { u64::MAX };
        let leaves = if lo < hi { slot(lo) + 1 } else { u64::MAX };
        let next = enters.min(leaves).min(last + 1);
        if hi > lo {
            let run = next - p;
            let r = run as f64;
            let average = window.total() / (hi - lo) as f64;
            sum.add(average * r);
            let d = average - shift;
            lin.add(d * r);
            sq.add(d * d * r);
            count += run;
        }
        if next > last {
            break;
        }
        p = next;
        // Entering before leaving, as a sliding sum over evenly spaced samples does.
        while hi < n && slot(hi) < p + w {
            enter(&mut hi, &mut window);
        }
        while lo < hi && slot(lo) < p {
            window.add(-(xs[lo] - mean));
            lo += 1;
        }
    }
    ma_spreads(mean, &sum, &lin, &sq, count, std_from(&squares, n))
}

/// The sample ranges of the full, non-empty time blocks of w slots, in order.
fn block_ranges<S: Fn(usize) -> u64>(
    n: usize,
    slot: S,
    w: u64,
) -> impl Iterator<Item = core::ops::Range<usize>> {
    let blocks = (slot(n - 1) + 1) / w;
    let mut k = 0;
    core::iter::from_fn(move || {
        if k >= n {
            return None;
        }
        let b = slot(k) / w;
        if b >= blocks {
            return None;
        }
        let start = k;
        k = first_at_or_after(&slot, start, n, (b + 1) * w);
        Some(start..k)
    })
}

/// The first index in `start..n` whose slot is at least `end_slot` (n if none), for
/// `slot(start) < end_slot`, by bisection: slots increase by at least one per sample, so it is
/// at most `end_slot − slot(start)` samples on, which bounds the search to a block's length.
fn first_at_or_after<S: Fn(usize) -> u64>(
    slot: &S,
    start: usize,
    n: usize,
    end_slot: u64,
) -> usize {
    let reach = usize::try_from(end_slot - slot(start)).unwrap_or(usize::MAX);
    // slot(lo) < end_slot <= slot(hi) (n counting as past the end).
    let (mut lo, mut hi) = (start, start.saturating_add(reach).min(n));
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if slot(mid) < end_slot {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// Standard error of the mean from the means of non-overlapping w-slot time blocks (empty ones
/// skipped); `None` with < 2 blocks. The means are `blocks`' when it kept them all, else summed
/// again from `xs`.
fn batch_means_sigma<S: Fn(usize) -> u64 + Copy>(
    blocks: &BlockMeans,
    xs: &[f64],
    slot: S,
    w: u64,
    mean: f64,
) -> Option<f64> {
    let count = blocks.count;
    if count < 2 {
        return None;
    }
    let block_means = || {
        let again = (count > KEPT_BLOCK_MEANS)
            .then(|| block_ranges(xs.len(), slot, w).map(|r| mean_of(&xs[r])));
        let kept = (count <= KEPT_BLOCK_MEANS).then(|| &blocks.kept[..count]);
        kept.into_iter()
            .flatten()
            .copied()
            .chain(again.into_iter().flatten())
    };
    let mut s = CompensatedSum::new();
    block_means().for_each(|m| s.add(m - mean));
    let block_mean = mean + s.total() / count as f64;
    let mut squares = CompensatedSum::new();
    block_means().for_each(|m| {
        let d = m - block_mean;
        squares.add(d * d);
    });
    std_from(&squares, count).map(|s| s / math::sqrt(count as f64))
}

/// The reduction as it was before the fused passes (commit 744430b), verbatim: what the fused
/// passes must give bit for bit.
#[cfg(test)]
mod reference {
    use crate::math;
    use crate::reduction::{ReducedDwell, Reduction};
    use crate::stats::CompensatedSum;
    use crate::CoreError;

    /// [`reduce_on_grid`] for any slot function: [`reduce`]'s identity is inlined, with no call
    /// per sample.
    pub(super) fn reduce_slots<S: Fn(usize) -> u64 + Copy>(
        samples: &mut [f64],
        slot: S,
        reduction: Reduction,
        window: usize,
    ) -> Result<ReducedDwell, CoreError> {
        let n = samples.len();
        if n == 0 {
            return Err(CoreError::NoSamples);
        }
        if window == 0 {
            return Err(CoreError::InvalidParameter {
                name: "window",
                reason: "the pre-averaging window must be at least one sample",
            });
        }
        if let Some(index) = samples.iter().position(|x| !x.is_finite()) {
            return Err(CoreError::NonFinite { index });
        }
        if slot(0) != 0 || (1..n).any(|k| slot(k) <= slot(k - 1)) {
            return Err(CoreError::InvalidParameter {
                name: "slot",
                reason: "grid slots must start at 0 and increase strictly",
            });
        }
        let slots = slot(n - 1) + 1;
        let w = (window as u64).min(slots);
        let mean = mean_of(samples);
        let raw_std = std_about(samples.iter().copied(), mean);
        let (ma_mean, reduced_std) = moving_average_stats(samples, slot, w, mean);
        let value_sigma = batch_means_sigma(samples, slot, w, mean)
            .or_else(|| raw_std.map(|s| s / math::sqrt(n as f64)));

        let value = match reduction {
            Reduction::Paper => ma_mean,
            Reduction::Mean => mean,
            Reduction::Median => {
                sort(samples);
                if n % 2 == 1 {
                    samples[n / 2]
                } else {
                    0.5 * (samples[n / 2 - 1] + samples[n / 2])
                }
            }
            Reduction::Trimmed { fraction } => {
                if !(0.0..0.5).contains(&fraction) {
                    return Err(CoreError::InvalidParameter {
                        name: "trim fraction",
                        reason: "must be in [0, 0.5)",
                    });
                }
                sort(samples);
                let cut = math::floor(fraction * n as f64) as usize;
                mean_of(&samples[cut..n - cut])
            }
        };
        Ok(ReducedDwell {
            n,
            value,
            raw_std,
            reduced_std,
            value_sigma,
        })
    }

    fn sort(samples: &mut [f64]) {
        // Finite values only reach here, so total_cmp orders them numerically.
        samples.sort_unstable_by(f64::total_cmp);
    }

    fn mean_of(xs: &[f64]) -> f64 {
        let mut s = CompensatedSum::new();
        xs.iter().for_each(|&x| s.add(x));
        s.total() / xs.len() as f64
    }

    /// Sample standard deviation about a given mean (two-pass form, accurate for any offset).
    fn std_about(xs: impl Iterator<Item = f64>, mean: f64) -> Option<f64> {
        let mut n = 0usize;
        let mut ss = CompensatedSum::new();
        for x in xs {
            let d = x - mean;
            ss.add(d * d);
            n += 1;
        }
        (n > 1).then(|| math::sqrt(ss.total() / (n - 1) as f64))
    }

    /// Mean and sample std of the moving averages over w-slot time windows (full windows only, empty
    /// ones skipped; see [`reduce_on_grid`]). Works on deviations from `mean` so that a large bias
    /// does not cost digits in the running window sum.
    ///
    /// The window content changes only where a sample enters or leaves it, so the positions are
    /// visited in runs of equal content: O(n) whatever the length of the gaps.
    fn moving_average_stats<S: Fn(usize) -> u64>(
        xs: &[f64],
        slot: S,
        w: u64,
        mean: f64,
    ) -> (f64, Option<f64>) {
        let n = xs.len();
        let last = slot(n - 1) + 1 - w;
        let mut window = CompensatedSum::new();
        // The window at position p holds samples lo..hi (slots p ..= p + w − 1).
        let (mut lo, mut hi) = (0usize, 0usize);
        while hi < n && slot(hi) < w {
            window.add(xs[hi] - mean);
            hi += 1;
        }
        let mut p = 0u64;
        let mut count = 0u64;
        let mut sum = CompensatedSum::new();
        // Second moments are accumulated about the first moving average (shifted data).
        let shift = window.total() / (hi - lo) as f64;
        let mut sq = CompensatedSum::new();
        let mut lin = CompensatedSum::new();
        loop {
            let enter = if hi < n { slot(hi) + 1 - w } else { u64::MAX };
            let leave = if lo < hi { slot(lo) + 1 } else { u64::MAX };
            let next = enter.min(leave).min(last + 1);
            if hi > lo {
                let run = next - p;
                let r = run as f64;
                let average = window.total() / (hi - lo) as f64;
                sum.add(average * r);
                let d = average - shift;
                lin.add(d * r);
                sq.add(d * d * r);
                count += run;
            }
            if next > last {
                break;
            }
            p = next;
            // Entering before leaving, as a sliding sum over evenly spaced samples does.
            while hi < n && slot(hi) < p + w {
                window.add(xs[hi] - mean);
                hi += 1;
            }
            while lo < hi && slot(lo) < p {
                window.add(-(xs[lo] - mean));
                lo += 1;
            }
        }
        let ma_mean = mean + sum.total() / count as f64;
        let std = (count > 1).then(|| {
            let c = count as f64;
            let var = (sq.total() - lin.total() * lin.total() / c) / (c - 1.0);
            math::sqrt(var.max(0.0))
        });
        (ma_mean, std)
    }

    /// The sample ranges of the full, non-empty time blocks of w slots, in order.
    fn block_ranges<S: Fn(usize) -> u64>(
        n: usize,
        slot: S,
        w: u64,
    ) -> impl Iterator<Item = core::ops::Range<usize>> {
        let blocks = (slot(n - 1) + 1) / w;
        let mut k = 0;
        core::iter::from_fn(move || {
            if k >= n {
                return None;
            }
            let b = slot(k) / w;
            if b >= blocks {
                return None;
            }
            // Slots increase: the block's samples are those before its end slot.
            let end = (b + 1) * w;
            let start = k;
            while k < n && slot(k) < end {
                k += 1;
            }
            Some(start..k)
        })
    }

    /// Standard error of the mean from the means of non-overlapping w-slot time blocks (empty ones
    /// skipped); `None` with < 2 blocks.
    fn batch_means_sigma<S: Fn(usize) -> u64 + Copy>(
        xs: &[f64],
        slot: S,
        w: u64,
        mean: f64,
    ) -> Option<f64> {
        let block_means = || block_ranges(xs.len(), slot, w).map(|r| mean_of(&xs[r]));
        let blocks = block_ranges(xs.len(), slot, w).count();
        if blocks < 2 {
            return None;
        }
        let block_mean = {
            let mut s = CompensatedSum::new();
            block_means().for_each(|m| s.add(m - mean));
            mean + s.total() / blocks as f64
        };
        std_about(block_means(), block_mean).map(|s| s / math::sqrt(blocks as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preaverage_window_rounds_to_whole_samples() {
        assert_eq!(preaverage_window(60.0, 1.0), 60);
        assert_eq!(preaverage_window(60.0, 0.001), 60_000);
        assert_eq!(preaverage_window(0.2, 1.0), 1);
        assert_eq!(preaverage_window(2.5, 1.0), 3);
    }

    #[test]
    fn paper_reduction_by_hand() {
        // 1..=5 with w = 3: moving averages 2, 3, 4 -> mean 3, sample std 1.
        let mut xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        let r = reduce(&mut xs, Reduction::Paper, 3).unwrap();
        assert_eq!(r.n, 5);
        assert!((r.value - 3.0).abs() < 1e-15);
        assert!((r.reduced_std.unwrap() - 1.0).abs() < 1e-15);
        assert!((r.raw_std.unwrap() - 2.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn paper_weights_are_trapezoidal() {
        // 0,0,0,6 with w = 2: moving averages 0, 0, 3 -> 1 (the plain mean is 1.5).
        let mut xs = [0.0, 0.0, 0.0, 6.0];
        let r = reduce(&mut xs, Reduction::Paper, 2).unwrap();
        assert!((r.value - 1.0).abs() < 1e-15);
        let mut xs = [0.0, 0.0, 0.0, 6.0];
        assert!((reduce(&mut xs, Reduction::Mean, 2).unwrap().value - 1.5).abs() < 1e-15);
    }

    #[test]
    fn robust_reductions_ignore_a_spike() {
        let mut xs = [1.0, 1.0, 1.0, 1000.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        assert_eq!(reduce(&mut xs, Reduction::Median, 5).unwrap().value, 1.0);
        let mut xs = [1.0, 1.0, 1.0, 1000.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let t = reduce(&mut xs, Reduction::Trimmed { fraction: 0.1 }, 5).unwrap();
        assert_eq!(t.value, 1.0);
    }

    #[test]
    fn large_offset_costs_no_digits() {
        // Alternating ±1 on a 1e9 offset: the moving-average spread is exact.
        let mut xs: [f64; 8] = core::array::from_fn(|i| 1e9 + if i % 2 == 0 { 1.0 } else { -1.0 });
        let r = reduce(&mut xs, Reduction::Paper, 2).unwrap();
        assert_eq!(r.reduced_std, Some(0.0));
        assert!((r.value - 1e9).abs() < 1e-6);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert_eq!(
            reduce(&mut [], Reduction::Mean, 1),
            Err(CoreError::NoSamples)
        );
        assert_eq!(
            reduce(&mut [1.0, f64::NAN], Reduction::Mean, 1),
            Err(CoreError::NonFinite { index: 1 })
        );
        assert!(reduce(&mut [1.0], Reduction::Mean, 0).is_err());
        assert!(reduce(&mut [1.0, 2.0], Reduction::Trimmed { fraction: 0.5 }, 1).is_err());
    }

    #[test]
    fn moving_average_over_time_windows_with_a_hole() {
        // Samples 1, 2, (missing), 4, 5 on slots 0, 1, 3, 4 with a 2-slot window: the windows
        // hold {1, 2}, {2}, {4}, {4, 5} -> 1.5, 2, 4, 4.5 -> mean 3.
        let slots = [0u64, 1, 3, 4];
        let mut xs = [1.0, 2.0, 4.0, 5.0];
        let r = reduce_on_grid(&mut xs, &|k| slots[k], Reduction::Paper, 2).unwrap();
        assert_eq!(r.n, 4);
        assert!((r.value - 3.0).abs() < 1e-15);
        // The plain mean is over the samples.
        let mut xs = [1.0, 2.0, 4.0, 5.0];
        let m = reduce_on_grid(&mut xs, &|k| slots[k], Reduction::Mean, 2).unwrap();
        assert!((m.value - 3.0).abs() < 1e-15);
    }

    #[test]
    fn empty_windows_are_skipped() {
        // Two samples 5 slots apart, window 2: positions 0..=4, of which only 0 ({7}) and
        // 4 ({9}) hold a sample; the three empty windows between them do not count.
        let slots = [0u64, 5];
        let mut xs = [7.0, 9.0];
        let r = reduce_on_grid(&mut xs, &|k| slots[k], Reduction::Paper, 2).unwrap();
        assert!((r.value - 8.0).abs() < 1e-15);
        assert!((r.reduced_std.unwrap() - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn batch_means_are_over_time_blocks() {
        // Blocks of 4 slots; the second block lost three of its samples. By sample count the
        // blocks would be {0,0,0,0}, {6,0,0,0}; by time they are {0,0,0,0} and {6} -> means 0, 6:
        // σ = std(0, 6)/√2 = 3.
        let slots = [0u64, 1, 2, 3, 7, 8, 9, 10, 11];
        let mut xs = [0.0, 0.0, 0.0, 0.0, 6.0, 0.0, 0.0, 0.0, 0.0];
        let r = reduce_on_grid(&mut xs, &|k| slots[k], Reduction::Mean, 4).unwrap();
        // Slots 0..=11 make three full blocks: {0,0,0,0}, {6}, {0,0,0,0}.
        let means = [0.0, 6.0, 0.0];
        let mean_of_means = 2.0;
        let var = means
            .iter()
            .map(|m| (m - mean_of_means) * (m - mean_of_means))
            .sum::<f64>()
            / 2.0;
        assert!((r.value_sigma.unwrap() - (var / 3.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn slots_must_increase_from_zero() {
        let mut xs = [1.0, 2.0];
        assert!(reduce_on_grid(&mut xs, &|k| [1u64, 2][k], Reduction::Mean, 1).is_err());
        assert!(reduce_on_grid(&mut xs, &|_| 0, Reduction::Mean, 1).is_err());
    }

    /// The definition of the paper's value on a grid, by brute force: every full window of w
    /// slots, the mean of the samples it holds, empty windows skipped.
    fn paper_by_definition(xs: &[f64], slots: &[u64], window: u64) -> f64 {
        let total = slots[slots.len() - 1] + 1;
        let w = window.min(total);
        let (mut sum, mut count) = (0.0, 0.0);
        for p in 0..=total - w {
            let inside: (f64, f64) = xs
                .iter()
                .zip(slots)
                .filter(|(_, &s)| s >= p && s < p + w)
                .fold((0.0, 0.0), |(a, c), (x, _)| (a + x, c + 1.0));
            if inside.1 > 0.0 {
                sum += inside.0 / inside.1;
                count += 1.0;
            }
        }
        sum / count
    }

    /// A reduction's result as bits: every f64 field (the `Option`s included), or the error.
    fn bits(r: Result<ReducedDwell, CoreError>) -> Result<[Option<u64>; 5], CoreError> {
        r.map(|r| {
            [
                Some(r.n as u64),
                Some(r.value.to_bits()),
                r.raw_std.map(f64::to_bits),
                r.reduced_std.map(f64::to_bits),
                r.value_sigma.map(f64::to_bits),
            ]
        })
    }

    /// Seeded uniform numbers in [−0.5, 0.5) (an LCG: the tests' data, not statistics).
    fn uniforms(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed ^ 0x9e37_79b9_7f4a_7c15;
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(600))]
        /// The fused passes give today's reduction bit for bit: every kind, regular grids (by
        /// [`reduce`] and by [`reduce_on_grid`] with `slot(k) = k`) and grids with holes, small
        /// and large offsets, constant, quantized (ties, zero deviations) and heavy-tailed data
        /// (magnitudes over up to 19 decades, where every rounding counts), windows
        /// from 1 to beyond n, and the same errors for NaN, ±∞ and bad parameters.
        #[test]
        fn fused_passes_are_the_reference_bit_for_bit(
            n in 1usize..3000,
            window_draw in 0usize..usize::MAX,
            small_window in proptest::bool::ANY,
            kind in 0usize..5,
            fraction in -0.05f64..0.55,
            offset in proptest::prop_oneof![
                proptest::strategy::Just(0.0),
                proptest::strategy::Just(1e6),
                -1e9f64..1e9,
            ],
            scale in proptest::prop_oneof![proptest::strategy::Just(0.0), 1e-6f64..1e3],
            quantum in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.01f64..10.0],
            decades in proptest::prop_oneof![proptest::strategy::Just(0u32), 1u32..20],
            holes in proptest::prop_oneof![
                proptest::strategy::Just(0u64),
                1u64..3,
                1u64..200,
            ],
            bad in proptest::option::of((0usize..3000, 0usize..3)),
            seed in 0u64..u64::MAX,
        ) {
            let window = 1 + window_draw % if small_window { 8 } else { n + 4 };
            let reduction = match kind {
                0 => Reduction::Paper,
                1 => Reduction::Mean,
                2 => Reduction::Median,
                3 => Reduction::Trimmed { fraction },
                _ => Reduction::Trimmed { fraction: Reduction::DEFAULT_TRIM_FRACTION },
            };
            let mut uniform = uniforms(seed);
            let mut xs: Vec<f64> = (0..n)
                .map(|_| {
                    // Magnitudes over `decades` decades, where the compensations matter.
                    let x = scale * uniform() * 10f64.powf(decades as f64 * uniform());
                    offset + if quantum > 0.0 { (x / quantum).round() * quantum } else { x }
                })
                .collect();
            if let Some((i, which)) = bad {
                xs[i % n] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][which];
            }
            // A hole after one sample in eight, of up to `holes` missing slots.
            let mut slot = 0u64;
            let slots: Vec<u64> = (0..n)
                .map(|k| {
                    if k > 0 {
                        let draw = ((uniform() + 0.5) * 8.0 * holes as f64) as u64;
                        slot += 1 + if draw < holes { draw } else { 0 };
                    }
                    slot
                })
                .collect();
            let on_grid = |k: usize| slots[k];
            let identity = |k: usize| k as u64;
            let mut want_xs = xs.clone();
            let mut got_xs = xs.clone();
            if holes == 0 {
                let want = bits(reference::reduce_slots(&mut want_xs, identity, reduction, window));
                let got = reduce(&mut got_xs, reduction, window);
                let mut grid_xs = xs.clone();
                let grid = reduce_on_grid(&mut grid_xs, &identity, reduction, window);
                proptest::prop_assert_eq!(bits(got), want.clone());
                proptest::prop_assert_eq!(bits(grid), want);
            } else {
                let want = reference::reduce_slots(&mut want_xs, on_grid, reduction, window);
                let got = reduce_on_grid(&mut got_xs, &on_grid, reduction, window);
                proptest::prop_assert_eq!(bits(got), bits(want));
            }
            let order = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            proptest::prop_assert_eq!(order(&got_xs), order(&want_xs));
        }
    }

    /// Sums of up to 200 values of |x| < 1e3 in plain f64: 1e-9 bounds the difference between
    /// the running compensated window sums and the direct sums.
    const BRUTE_FORCE_TOL: f64 = 1e-9;

    proptest::proptest! {
        /// The run-by-run moving average is the brute-force definition, with and without holes.
        #[test]
        fn grid_moving_average_is_the_definition(
            xs_steps in proptest::collection::vec((-1e3f64..1e3, 1u64..4), 1..120),
            window in 1u64..40,
            holes in proptest::bool::ANY,
        ) {
            let xs: Vec<f64> = xs_steps.iter().map(|p| p.0).collect();
            let slots: Vec<u64> = xs_steps
                .iter()
                .scan(0u64, |s, p| {
                    let here = *s;
                    *s += if holes { p.1 } else { 1 };
                    Some(here)
                })
                .collect();
            let mut work = xs.clone();
            let r = reduce_on_grid(&mut work, &|k| slots[k], Reduction::Paper, window as usize)
                .unwrap();
            let expected = paper_by_definition(&xs, &slots, window);
            proptest::prop_assert!((r.value - expected).abs() < BRUTE_FORCE_TOL, "{} vs {}", r.value, expected);
        }
    }
}
