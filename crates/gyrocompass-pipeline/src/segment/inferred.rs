//! Segmentation inferred from the rate alone and the cyclogram's timing.
//!
//! A log without labels or table angles still holds the cycle: the table turns the sensitive axis
//! about an axis perpendicular to it, so an ideal gyro does not see the move itself, but a real one
//! shows it through cross-axis coupling and the mount's ringing (a transient), and the level of
//! the rate changes from one position to the next (Earth rate projected on a new axis). Both are
//! buried in a fast ripple that can be hundreds of °/h at 1 s. What the log does not hide is the
//! timing: every dwell lasts exactly its cyclogram time, and every move takes between the
//! cyclogram's shortest and longest move time.
//!
//! # Algorithm
//! 1. **Records.** A gap in time longer than [`InferredOptions::record_gap_s`] (or a change of the
//!    `run` column) is a strong boundary: what comes before it is segmented to its end, and what
//!    follows is a new record, whose phase in the cycle is found afresh.
//! 2. **Bins.** Samples are averaged into bins of [`InferredOptions::bin_s`] (1 s), so a 1 kHz log
//!    costs the same to fit as a 1 Hz one. Empty bins (dropouts) count as time, not as data.
//! 3. **Smoothing.** The bins are smoothed by a centred moving average of
//!    [`InferredOptions::smooth_s`] applied twice (a triangle twice as wide). A ripple of period
//!    P is attenuated by about (P / (π·smooth_s))², so a few-second ripple of hundreds of °/h
//!    drops below the 10–30 °/h level changes between positions, while a move's transient and a
//!    level change stay visible. Near the ends of a record the smoothing is one-sided and leaves
//!    the ripple in: those bins carry no weight.
//! 4. **Template fit.** The cyclogram becomes a template of alternating elements, each with a
//!    length range: dwell k lasts its dwell time (± [`InferredOptions::dwell_slack_s`]), a move
//!    takes from `move_s.min` to `move_s.max` + [`InferredOptions::extra_move_s`] (settling),
//!    and between the last step of a cycle and the first of the next up to
//!    [`InferredOptions::cycle_gap_max_s`] (re-homing). Dynamic programming places the elements
//!    on the smoothed bins so that the total cost is least: a dwell costs its squared deviations
//!    from its own mean, a move its squared deviations from its own straight line (the level
//!    ramps while the axis sweeps) plus 4σ² per bin (so that only bins off by ~2σ go to a
//!    move). A transient or a level change inside a dwell costs; inside a move it does not. The
//!    last element may be cut by the end of the data.
//! 5. **Phase.** At the start of a record the step the data begins with is unknown: every step
//!    is tried, both as a dwell already under way and as a move then a full dwell. Each fit is
//!    charged, on top of its cost, for repeated positions (U1, U1′, U1″) that do not show the same
//!    level. The best fit wins if it beats every fit that puts another step in the middle of the
//!    window by a clear margin; otherwise a record is assumed to start with the first step (a
//!    cycle starts the log or follows a gap) if that fits as well, and is refused if not.
//! 6. **Tracking.** With the phase known, each further fit covers the end of the previous dwell,
//!    the next move, the next dwell, the move after it and the dwell after that; only the next
//!    dwell is committed. So the template needs a full cycle of samples once per record and two
//!    dwells after that.
//! 7. **Checks and trimming.** Each boundary gets a score in σ: the larger of the level change
//!    across the move (means of [`InferredOptions::level_window_s`] on either side, against the
//!    spread of such differences inside dwells) and the transient (how far the smoothed rate
//!    leaves the range of the two levels during the move, against the spread of the smoothed rate
//!    inside dwells). A dwell is *anchored* if a boundary next to it scores at least
//!    [`InferredOptions::min_score`]. An unanchored dwell was placed by the timing of its
//!    neighbours alone: it is trimmed further by the width of the move-time range; two unanchored
//!    dwells in a row, or a record with no anchored boundary at all, are refused. A dwell whose
//!    inside shows a level change larger than [`InferredOptions::min_step_ratio`] of the largest
//!    level change at a boundary of the record and [`InferredOptions::inside_score`] σ means the log's timing does not match the cyclogram: the
//!    log is refused. Every dwell is trimmed by [`InferredOptions::margin_s`] at both ends so
//!    that no move or settling sample enters it, the first and last dwell of a record (one end
//!    unseen) by half the smoothing length more, and an end next to a boundary scoring below
//!    twice [`InferredOptions::min_score`] by half the move-time range more. A dwell cut by a record's start or end is
//!    kept only if [`InferredOptions::min_partial_s`] of it is left.
//!
//! # Memory
//! The samples of at most one cycle (the cyclogram's dwell time plus its longest moves) are held,
//! once per record to find the phase; after that about two dwells. Memory does not grow with the
//! length of the log.
//!
//! # Limits
//! The timing must be the cyclogram's: dwell times as written, moves within the move range. A
//! position whose level equals both neighbours' and whose moves show no transient cannot be found
//! by its own evidence; it is placed by timing and flagged in its note. A record shorter than one
//! boundary cannot be segmented.

use std::collections::VecDeque;

use super::{FoundDwell, RawDwell, SegmentationMode, Segmenter};
use crate::cyclogram::Cyclogram;
use gyrocompass_core::stats::{median, MAD_TO_SIGMA};

use crate::error::{InputError, InputErrorKind};
use crate::source::Sample;

/// How many recent level differences and spreads are pooled for the noise scales (about eight
/// dwells' worth: enough for a median that one odd dwell does not move, few enough to follow a
/// change of the noise over hours).
const NOISE_POOL: usize = 64;

/// Margin, in σ² of a level difference, by which the best phase must beat every other phase to
/// be taken without the "record starts a cycle" rule (25: as if a 5σ level difference told them
/// apart).
const PHASE_MARGIN: f64 = 25.0;

/// Cost of putting one bin into a move instead of a dwell, in units of the smoothed rate's
/// variance: a bin goes to a move only if it deviates from the dwell's level by more than about
/// 2σ, which a move's transient does and noise rarely does. Without it a move, having its own
/// mean, would always be at least as cheap as a dwell and the fit would stretch every move to its
/// longest.
const MOVE_PENALTY_SIGMA2: f64 = 4.0;

/// A boundary scoring below this many times [`InferredOptions::min_score`] anchors its dwells
/// but is placed less well (in the tests, errors beyond the default trim came only from
/// boundaries below 10σ when the white noise was 65 times the paper's): the dwell's end next to
/// it is trimmed by half the move-time range more.
const CLEAR_SCORE_FACTOR: f64 = 2.0;

/// Options of the inferred segmenter. Every time is in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InferredOptions {
    /// Bin width samples are averaged into before fitting, s. Default 1 s.
    pub bin_s: f64,
    /// Length of the moving average applied twice to the bins, s. Default 10 s.
    pub smooth_s: f64,
    /// Length of the windows whose means give a boundary's level change, s. Default 30 s.
    pub level_window_s: f64,
    /// Trimmed from both ends of every dwell, s. Default 8 s: the boundaries are found to about
    /// 2 s where a move shows a transient, to about 7 s where only the level ramps (see
    /// `docs/segmentation.md`), and up to 3 s of settling after a move look like the dwell.
    pub margin_s: f64,
    /// Place each dwell from the moves located next to it by a model fit (see
    /// `InferredSegmenter::locate_move`) instead of the template fit's placement with its trims.
    /// Default false: on the simulator's presets it keeps 96–98 % of each dwell instead of 86 %,
    /// but some moves are still located 2–7 s late, which lets move samples into dwells (see
    /// `docs/segmentation.md`).
    pub locate_moves: bool,
    /// Trimmed from both ends of a dwell placed from the located moves, s. Default 1 s (the
    /// bin).
    pub located_margin_s: f64,
    /// Settling beyond the cyclogram's longest move that may precede a dwell, s. Default 5 s.
    pub extra_move_s: f64,
    /// Longest pause between the last dwell of a cycle and the first of the next within one
    /// record (re-homing), s. Default 60 s.
    pub cycle_gap_max_s: f64,
    /// A gap in time longer than this ends a record, s. Default 30 s.
    pub record_gap_s: f64,
    /// Tolerance on a dwell's duration, s. Default 0 s: dwell times are the cyclogram's, and any
    /// slack lets the fit shorten dwells to hide noisy bins in the moves.
    pub dwell_slack_s: f64,
    /// A dwell cut by the start or the end of a record (the log starts or stops inside it) is
    /// kept only if at least this much of it is left after trimming, s. Default 30 s (the
    /// pipeline's default `--min-dwell`).
    pub min_partial_s: f64,
    /// Score (σ) a boundary needs to anchor the dwells next to it. Default 5.
    pub min_score: f64,
    /// Score (σ) of a level change inside a dwell above which the log is refused. Default 5.
    pub inside_score: f64,
    /// Smallest level change inside a dwell that refuses the log, as a fraction of the largest
    /// level change seen at a boundary of the record so far. Default 0.1 (3 °/h in the paper's
    /// cyclogram, whose positions differ by up to 30 °/h). A ratio of rate differences, so that
    /// the gyro's bias and scale change nothing (an absolute threshold in °/h refused a log at
    /// scale 3.2 that it accepted at scale 1).
    pub min_step_ratio: f64,
    /// Floor of the noise scales as a fraction of the range of the smoothed rate in the fitted
    /// window, so that a noise-free log does not give infinite scores. Default 10⁻⁴ (0.02 °/h on
    /// the paper's logs, whose smoothed rate spans ~200 °/h with the moves' transients).
    pub noise_floor_ratio: f64,
}

impl Default for InferredOptions {
    fn default() -> Self {
        Self {
            bin_s: 1.0,
            smooth_s: 10.0,
            level_window_s: 30.0,
            margin_s: 8.0,
            locate_moves: false,
            located_margin_s: 1.0,
            extra_move_s: 5.0,
            cycle_gap_max_s: 60.0,
            record_gap_s: 30.0,
            dwell_slack_s: 0.0,
            min_partial_s: 30.0,
            min_score: 5.0,
            inside_score: 5.0,
            min_step_ratio: 0.1,
            noise_floor_ratio: 1e-4,
        }
    }
}

/// A held sample: the fields a dwell needs in 40 bytes instead of a [`Sample`]'s 104 (a cycle
/// of a 1 kHz log is a million of them). Absent values are NaN and `u32::MAX`.
#[derive(Debug, Clone, Copy)]
struct Held {
    time_s: f64,
    rate_dph: f64,
    line: u64,
    temperature_c: f64,
    run: u32,
}

impl Held {
    fn new(s: &Sample) -> Self {
        Self {
            time_s: s.time_s,
            rate_dph: s.rate_dph,
            line: s.line,
            temperature_c: s.temperature_c.unwrap_or(f64::NAN),
            // Run indices count distinct identifiers in one file: far below u32::MAX.
            run: s
                .run
                .map_or(u32::MAX, |r| u32::try_from(r).unwrap_or(u32::MAX - 1)),
        }
    }

    fn sample(&self) -> Sample {
        Sample {
            line: self.line,
            time_s: self.time_s,
            rate_dph: self.rate_dph,
            position: None,
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: (self.run != u32::MAX).then_some(self.run as usize),
            temperature_c: (!self.temperature_c.is_nan()).then_some(self.temperature_c),
        }
    }
}

/// Sum and count of the samples in one bin.
#[derive(Debug, Clone, Copy, Default)]
struct Bin {
    sum: f64,
    count: u32,
}

/// What an element of the template is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A dwell at step `k` of the sequence.
    Dwell(usize),
    /// A move (or settling, or re-homing).
    Move,
}

/// One element of the template with its length range, bins.
#[derive(Debug, Clone, Copy)]
struct Elem {
    kind: Kind,
    lo: usize,
    hi: usize,
}

/// A placed element, window-relative bins `[start, end)`.
#[derive(Debug, Clone, Copy)]
struct Span {
    kind: Kind,
    start: usize,
    end: usize,
    /// Cut by the end of the data.
    truncated: bool,
}

/// A template placed on a window.
#[derive(Debug, Clone)]
struct Fit {
    cost: f64,
    spans: Vec<Span>,
}

/// Noise scales of a fit, °/h.
#[derive(Debug, Clone, Copy)]
struct Noise {
    /// Spread of the smoothed rate inside dwells.
    sigma_y: f64,
    /// Spread of the difference of two adjacent level windows inside dwells.
    sigma_level: f64,
}

/// The smoothed bins of a window with prefix sums for O(1) segment costs.
#[derive(Debug)]
struct Window {
    y: Vec<f64>,
    valid: Vec<bool>,
    s1: Vec<f64>,
    s2: Vec<f64>,
    c: Vec<f64>,
    /// Prefix sums of j, j² and j·y over valid bins, for the straight-line fit of a move.
    sj: Vec<f64>,
    sjj: Vec<f64>,
    sjy: Vec<f64>,
    reference: f64,
}

impl Window {
    fn new(y: Vec<f64>, valid: Vec<bool>) -> Self {
        let mut vals: Vec<f64> = y
            .iter()
            .zip(&valid)
            .filter(|(_, v)| **v)
            .map(|(y, _)| *y)
            .collect();
        let reference = median(&mut vals).unwrap_or(0.0);
        let n = y.len();
        let (mut s1, mut s2, mut c) = (vec![0.0; n + 1], vec![0.0; n + 1], vec![0.0; n + 1]);
        let (mut sj, mut sjj, mut sjy) = (vec![0.0; n + 1], vec![0.0; n + 1], vec![0.0; n + 1]);
        for j in 0..n {
            let (d, w) = if valid[j] {
                (y[j] - reference, 1.0)
            } else {
                (0.0, 0.0)
            };
            let x = j as f64 * w;
            s1[j + 1] = s1[j] + d;
            s2[j + 1] = s2[j] + d * d;
            c[j + 1] = c[j] + w;
            sj[j + 1] = sj[j] + x;
            sjj[j + 1] = sjj[j] + x * j as f64;
            sjy[j + 1] = sjy[j] + x * d;
        }
        Self {
            y,
            valid,
            s1,
            s2,
            c,
            sj,
            sjj,
            sjy,
            reference,
        }
    }

    fn len(&self) -> usize {
        self.y.len()
    }

    /// Sum of squared deviations from the mean over `[a, b)`.
    fn cost(&self, a: usize, b: usize) -> f64 {
        let c = self.c[b] - self.c[a];
        if c <= 0.0 {
            return 0.0;
        }
        let s1 = self.s1[b] - self.s1[a];
        (self.s2[b] - self.s2[a] - s1 * s1 / c).max(0.0)
    }

    /// Sum of squared deviations from the best straight line over `[a, b)`: a move sweeps the
    /// axis, so the level ramps from one dwell's to the next, which a constant would fit only
    /// in the middle (and the fit would then cut every move to half its length).
    fn line_cost(&self, a: usize, b: usize) -> f64 {
        let c = self.c[b] - self.c[a];
        if c < 3.0 {
            return self.cost(a, b);
        }
        let s1 = self.s1[b] - self.s1[a];
        let sj = self.sj[b] - self.sj[a];
        let var_j = self.sjj[b] - self.sjj[a] - sj * sj / c;
        let cov = self.sjy[b] - self.sjy[a] - sj * s1 / c;
        let flat = self.s2[b] - self.s2[a] - s1 * s1 / c;
        if var_j <= 0.0 {
            return flat.max(0.0);
        }
        (flat - cov * cov / var_j).max(0.0)
    }

    /// Largest minus smallest valid value, °/h (0 without valid values).
    fn range(&self) -> f64 {
        let valid = self.y.iter().zip(&self.valid).filter(|(_, v)| **v);
        let (lo, hi) = valid.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (y, _)| {
            (lo.min(*y), hi.max(*y))
        });
        if hi >= lo {
            hi - lo
        } else {
            0.0
        }
    }

    /// Number of valid bins in `[a, b)`.
    fn count(&self, a: usize, b: usize) -> f64 {
        self.c[b] - self.c[a]
    }

    /// A robust spread of the smoothed rate from differences `lag` bins apart (far enough to be
    /// independent, few enough of them straddle a boundary for the median not to care).
    fn lag_sigma(&self, lag: usize) -> Option<f64> {
        let mut d: Vec<f64> = (lag..self.len())
            .filter(|&j| self.valid[j] && self.valid[j - lag])
            .map(|j| (self.y[j] - self.y[j - lag]).abs())
            .collect();
        median(&mut d).map(|m| MAD_TO_SIGMA * m / std::f64::consts::SQRT_2)
    }

    /// Mean over `[a, b)` and the number of valid bins.
    fn mean(&self, a: usize, b: usize) -> Option<(f64, f64)> {
        let c = self.c[b] - self.c[a];
        (c > 0.0).then(|| ((self.s1[b] - self.s1[a]) / c + self.reference, c))
    }
}

/// The segmenter's smoothing of `v` (bins weighted by `counts`): a centred moving average of
/// 2h + 1 bins over the bins with samples, then one over the first pass's values; a bin no first
/// window reaches stays 0.
fn smooth_twice(v: &[f64], counts: &[f64], h: usize) -> Vec<f64> {
    let n = v.len();
    let (mut ps, mut pc) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for j in 0..n {
        ps[j + 1] = ps[j] + v[j] * counts[j];
        pc[j + 1] = pc[j] + counts[j];
    }
    let (mut zs, mut zc) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for j in 0..n {
        let (a, b) = (j.saturating_sub(h), (j + h + 1).min(n));
        let c = pc[b] - pc[a];
        let (z, w) = if c > 0.0 {
            ((ps[b] - ps[a]) / c, 1.0)
        } else {
            (0.0, 0.0)
        };
        zs[j + 1] = zs[j] + z;
        zc[j + 1] = zc[j] + w;
    }
    (0..n)
        .map(|j| {
            let (a, b) = (j.saturating_sub(h), (j + h + 1).min(n));
            let c = zc[b] - zc[a];
            if c > 0.0 {
                (zs[b] - zs[a]) / c
            } else {
                0.0
            }
        })
        .collect()
}

/// Fraction of a move's accelerating (and decelerating) time in the model of
/// [`InferredSegmenter::locate_move`]: a trapezoidal speed profile, as indexing tables move.
const MOVE_ACCEL_FRACTION: f64 = 0.25;

/// At the fraction `x` of a move, the table's speed relative to its top speed (a trapezoid) and
/// the fraction of the angle swept so far (its integral), which is how the level changes.
fn trapezoid_move(x: f64) -> (f64, f64) {
    let a = MOVE_ACCEL_FRACTION;
    let speed = (x / a).min(1.0).min((1.0 - x) / a).max(0.0);
    let swept = if x < a {
        x * x / (2.0 * a)
    } else if x < 1.0 - a {
        a / 2.0 + (x - a)
    } else {
        (1.0 - a) - (1.0 - x) * (1.0 - x) / (2.0 * a)
    };
    (speed, swept / (1.0 - a))
}

/// Residual sum of squares of the least-squares fit of `y` by the four `basis` vectors over
/// `[lo, hi)`, bins without samples within `reach` excluded; `None` if the fit is degenerate.
fn least_squares_rss(
    basis: &[Vec<f64>; 4],
    y: &[f64],
    counts: &[f64],
    (lo, hi): (usize, usize),
    reach: usize,
) -> Option<f64> {
    let mut has = vec![0.0; counts.len() + 1];
    for (j, c) in counts.iter().enumerate() {
        has[j + 1] = has[j] + if *c > 0.0 { 1.0 } else { 0.0 };
    }
    let full = |j: usize| {
        let (a, b) = (j.saturating_sub(reach), (j + reach + 1).min(counts.len()));
        has[b] - has[a] == (b - a) as f64
    };
    let mut ata = [[0.0; 4]; 4];
    let mut aty = [0.0; 4];
    let mut yy = 0.0;
    for j in (lo..hi).filter(|&j| full(j)) {
        for r in 0..4 {
            aty[r] += basis[r][j] * y[j];
            for c in 0..4 {
                ata[r][c] += basis[r][j] * basis[c][j];
            }
        }
        yy += y[j] * y[j];
    }
    let x = solve4(ata, aty)?;
    let fitted: f64 = (0..4).map(|r| x[r] * aty[r]).sum();
    Some((yy - fitted).max(0.0))
}

/// Solves the 4×4 symmetric system `a·x = b` by Gaussian elimination with partial pivoting;
/// `None` if it is singular to working precision.
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    let scale = (0..4).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    for col in 0..4 {
        let piv = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot_row = a[col];
        for r in col + 1..4 {
            let f = a[r][col] / pivot_row[col];
            for (x, p) in a[r].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let s: f64 = (r + 1..4).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// Places `elems` on `w` by dynamic programming: every bin belongs to one element, each element's
/// length is within its range, the last element may be cut short by the end of the window.
///
/// A dwell is judged on its inside only, `guard` bins away from both ends: the smoothing spreads a
/// move's transient that far, and judging those bins would pull a dwell whose other end is free
/// (the first one of a record) away from the move by the spread.
fn fit_template(w: &Window, elems: &[Elem], move_penalty: f64, guard: usize) -> Option<Fit> {
    let cost = |kind: Kind, a: usize, b: usize| match kind {
        Kind::Move => w.line_cost(a, b) + move_penalty * w.count(a, b),
        Kind::Dwell(_) => {
            let (a, b) = (a + guard, b.saturating_sub(guard));
            if b > a {
                w.cost(a, b)
            } else {
                0.0
            }
        }
    };
    let n = w.len();
    let e = elems.len();
    let idx = |i: usize, j: usize| i * (n + 1) + j;
    let mut f = vec![f64::INFINITY; (e + 1) * (n + 1)];
    let mut back = vec![0usize; (e + 1) * (n + 1)];
    f[idx(0, 0)] = 0.0;
    let mut best: Option<(f64, usize, usize, bool)> = None; // (cost, elements used, start, truncated)
    for (i, el) in elems.iter().enumerate() {
        for j in 0..=n {
            let base = f[idx(i, j)];
            if !base.is_finite() {
                continue;
            }
            if j < n && n - j < el.lo.max(1) {
                let cand = base + cost(el.kind, j, n);
                if best.is_none_or(|b| cand < b.0) {
                    best = Some((cand, i + 1, j, true));
                }
            }
            for len in el.lo..=el.hi {
                let k = j + len;
                if k > n {
                    break;
                }
                let cand = base + cost(el.kind, j, k);
                if cand < f[idx(i + 1, k)] {
                    f[idx(i + 1, k)] = cand;
                    back[idx(i + 1, k)] = len;
                }
            }
        }
        let done = f[idx(i + 1, n)];
        if done.is_finite() && best.is_none_or(|b| done < b.0) {
            best = Some((done, i + 1, n, false));
        }
    }
    let (cost, used, start, truncated) = best?;
    let mut spans = Vec::with_capacity(used);
    let mut i = used;
    let mut j = start;
    if truncated {
        spans.push(Span {
            kind: elems[used - 1].kind,
            start,
            end: n,
            truncated: true,
        });
        i -= 1;
    } else {
        j = n;
    }
    while i > 0 {
        let len = back[idx(i, j)];
        spans.push(Span {
            kind: elems[i - 1].kind,
            start: j - len,
            end: j,
            truncated: false,
        });
        j -= len;
        i -= 1;
    }
    spans.reverse();
    Some(Fit { cost, spans })
}

/// The committed state of a record once its phase is known.
#[derive(Debug, Clone, Copy)]
struct Track {
    /// The step of the next dwell.
    step: usize,
    /// Absolute bin where the previous dwell ended (before trimming).
    anchor: usize,
    /// Absolute bin where the previous dwell started.
    prev_start: usize,
    /// The previous dwell's step.
    prev_step: usize,
}

/// A stretch of the log without a gap.
#[derive(Debug)]
struct Record {
    t0: f64,
    first_line: u64,
    base: usize,
    bins: VecDeque<Bin>,
    last_time_s: f64,
    run: Option<usize>,
    track: Option<Track>,
    anchored_any: bool,
    unanchored_streak: usize,
    dwells: usize,
    /// Largest level change seen at a boundary of the record so far, °/h: the scale of
    /// [`InferredOptions::min_step_ratio`].
    largest_step_dph: f64,
    /// How the phase was found, for the note of the record's first emitted dwell.
    phase_note: String,
}

impl Record {
    fn new(s: &Sample) -> Self {
        Self {
            t0: s.time_s,
            first_line: s.line,
            base: 0,
            bins: VecDeque::new(),
            last_time_s: s.time_s,
            run: s.run,
            track: None,
            anchored_any: false,
            unanchored_streak: 0,
            dwells: 0,
            largest_step_dph: 0.0,
            phase_note: String::new(),
        }
    }

    fn end(&self) -> usize {
        self.base + self.bins.len()
    }
}

/// A dwell decided by a fit, in absolute bins, with its evidence.
#[derive(Debug, Clone, Copy)]
struct Decided {
    step: usize,
    start: usize,
    end: usize,
    truncated: bool,
    /// Cut by the start or the end of the record.
    partial: bool,
    /// The first or last dwell of a record: one of its ends is not seen.
    edge: bool,
    before: Option<f64>,
    after: Option<f64>,
    move_before_bins: Option<usize>,
    inside: Option<(f64, usize, f64)>,
    /// The dwell placed from the moves located next to it (see [`InferredSegmenter::locate_move`]),
    /// absolute bins `[start, end)`, and whether its start is only the end of the move before
    /// (settling there is unseen).
    located: Option<(usize, usize, bool)>,
}

/// The inferred segmenter.
#[derive(Debug)]
pub struct InferredSegmenter {
    path: String,
    options: InferredOptions,
    labels: Vec<String>,
    steps: Vec<(usize, usize)>,
    dwell_bins: Vec<usize>,
    slack_bins: usize,
    move_lo_bins: usize,
    move_hi_bins: usize,
    wrap_lo_bins: usize,
    wrap_hi_bins: usize,
    half_bins: usize,
    level_bins: usize,
    held: VecDeque<Held>,
    record: Option<Record>,
    outside: u64,
    level_pool: VecDeque<f64>,
    spread_pool: VecDeque<f64>,
}

impl InferredSegmenter {
    /// A segmenter for `cyclogram`'s timing; `path` names the file in errors.
    ///
    /// # Errors
    /// [`InputErrorKind::Invalid`] if an option is not a positive finite number (the margin and
    /// the extra move time may be 0), or if the cyclogram's times are too short for the bins.
    pub fn new(
        cyclogram: &Cyclogram,
        options: InferredOptions,
        path: &str,
    ) -> Result<Self, InputError> {
        let invalid = |what: String| InputError::file(path, InputErrorKind::Invalid(what));
        let o = options;
        for (name, v) in [
            ("bin", o.bin_s),
            ("smoothing", o.smooth_s),
            ("level window", o.level_window_s),
            ("cycle gap", o.cycle_gap_max_s),
            ("record gap", o.record_gap_s),
            ("minimum boundary score", o.min_score),
            ("inside score", o.inside_score),
            ("minimum step ratio", o.min_step_ratio),
            ("noise floor ratio", o.noise_floor_ratio),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(format!(
                    "inferred segmentation: {name} must be a positive number, got {v}"
                )));
            }
        }
        for (name, v) in [
            ("margin", o.margin_s),
            ("located margin", o.located_margin_s),
            ("extra move time", o.extra_move_s),
            ("dwell slack", o.dwell_slack_s),
            ("minimum partial dwell", o.min_partial_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(format!(
                    "inferred segmentation: {name} must be a number >= 0, got {v}"
                )));
            }
        }
        let bins = |s: f64| (s / o.bin_s).round() as usize;
        let dwell_bins: Vec<usize> = cyclogram.steps.iter().map(|s| bins(s.dwell_s)).collect();
        let level_bins = bins(o.level_window_s).max(2);
        let half_bins = bins(o.smooth_s / 2.0);
        if let Some(s) = cyclogram
            .steps
            .iter()
            .find(|s| bins(s.dwell_s) < 2 * level_bins)
        {
            return Err(invalid(format!(
                "inferred segmentation needs dwells of at least twice the level window ({} s); step {} has {} s",
                o.level_window_s, s.label, s.dwell_s
            )));
        }
        let first = cyclogram.steps.first().map_or(0, |s| s.position);
        let last = cyclogram.steps.last().map_or(0, |s| s.position);
        let move_lo_bins = (cyclogram.move_s.min / o.bin_s).floor() as usize;
        let move_hi_bins = ((cyclogram.move_s.max + o.extra_move_s) / o.bin_s).ceil() as usize;
        let wrap_hi_bins = move_hi_bins.max((o.cycle_gap_max_s / o.bin_s).ceil() as usize);
        Ok(Self {
            path: path.to_string(),
            options,
            labels: cyclogram.steps.iter().map(|s| s.label.clone()).collect(),
            steps: cyclogram
                .steps
                .iter()
                .map(|s| (s.position, bins(s.dwell_s)))
                .collect(),
            dwell_bins,
            slack_bins: (o.dwell_slack_s / o.bin_s).ceil() as usize,
            move_lo_bins,
            move_hi_bins: move_hi_bins.max(move_lo_bins),
            wrap_lo_bins: if first == last { 0 } else { move_lo_bins },
            wrap_hi_bins,
            half_bins,
            level_bins,
            held: VecDeque::new(),
            record: None,
            outside: 0,
            level_pool: VecDeque::new(),
            spread_pool: VecDeque::new(),
        })
    }

    /// Number of samples held at the moment (at most about one cycle's worth; see the module
    /// docs): lets callers and tests check that memory does not grow with the log.
    pub fn held_samples(&self) -> usize {
        self.held.len()
    }

    fn n_steps(&self) -> usize {
        self.steps.len()
    }

    /// Length range of the move into step `k`, bins.
    fn move_into(&self, k: usize) -> (usize, usize) {
        if k == 0 {
            (self.wrap_lo_bins, self.wrap_hi_bins)
        } else {
            (self.move_lo_bins, self.move_hi_bins)
        }
    }

    fn dwell_elem(&self, k: usize) -> Elem {
        let d = self.dwell_bins[k];
        Elem {
            kind: Kind::Dwell(k),
            lo: d.saturating_sub(self.slack_bins).max(1),
            hi: d + self.slack_bins,
        }
    }

    /// The template from step `k` on (a move into it first if `with_move`), long enough to cover
    /// `n` bins.
    fn template(&self, first: Vec<Elem>, mut k: usize, n: usize) -> Vec<Elem> {
        let mut elems = first;
        let mut covered: usize = elems.iter().map(|e| e.lo).sum();
        loop {
            k = (k + 1) % self.n_steps();
            let (lo, hi) = self.move_into(k);
            elems.push(Elem {
                kind: Kind::Move,
                lo,
                hi,
            });
            let d = self.dwell_elem(k);
            covered += lo + d.lo;
            elems.push(d);
            if covered > n {
                return elems;
            }
        }
    }

    /// Bins to hold before committing the first dwell of a record: one full cycle.
    fn acquire_bins(&self) -> usize {
        (0..self.n_steps())
            .map(|k| self.dwell_bins[k] + self.slack_bins + self.move_into(k).1)
            .sum()
    }

    /// Bins after the anchor to hold before committing the dwell of step `k`.
    fn track_bins(&self, k: usize) -> usize {
        let k1 = (k + 1) % self.n_steps();
        self.move_into(k).1
            + self.dwell_bins[k]
            + self.move_into(k1).1
            + self.dwell_bins[k1]
            + 2 * self.slack_bins
    }

    /// Smoothed bins of the record from absolute bin `from` to the end.
    fn window(&self, rec: &Record, from: usize) -> Window {
        let h = self.half_bins;
        let n_all = rec.bins.len();
        let mut ps = vec![0.0; n_all + 1];
        let mut pc = vec![0.0; n_all + 1];
        for (j, b) in rec.bins.iter().enumerate() {
            ps[j + 1] = ps[j] + b.sum;
            pc[j + 1] = pc[j] + f64::from(b.count);
        }
        let z: Vec<Option<f64>> = (0..n_all)
            .map(|j| {
                let (a, b) = (j.saturating_sub(h), (j + h + 1).min(n_all));
                let c = pc[b] - pc[a];
                (c > 0.0).then(|| (ps[b] - ps[a]) / c)
            })
            .collect();
        let mut zs = vec![0.0; n_all + 1];
        let mut zc = vec![0.0; n_all + 1];
        for j in 0..n_all {
            let (v, c) = z[j].map_or((0.0, 0.0), |v| (v, 1.0));
            zs[j + 1] = zs[j] + v;
            zc[j + 1] = zc[j] + c;
        }
        let lo = from - rec.base;
        let mut y = Vec::with_capacity(n_all - lo);
        let mut valid = Vec::with_capacity(n_all - lo);
        // Near the edges of the data the smoothing is one-sided and leaves most of the ripple:
        // such bins carry no weight, so that the fit is not pulled toward hiding them in a move.
        // (The second pass reaches 2h bins, the first pass's window at the edge is one short.)
        let (edge_lo, edge_hi) = (2 * h + 1, rec.end().saturating_sub(2 * h + 1));
        for j in lo..n_all {
            let (a, b) = (j.saturating_sub(h), (j + h + 1).min(n_all));
            let c = zc[b] - zc[a];
            let abs = rec.base + j;
            let ok = c > 0.0 && rec.bins[j].count > 0 && abs >= edge_lo && abs < edge_hi;
            y.push(if c > 0.0 { (zs[b] - zs[a]) / c } else { 0.0 });
            valid.push(ok);
        }
        Window::new(y, valid)
    }

    /// The cost of a bin in a move (see [`MOVE_PENALTY_SIGMA2`]), from the window's own spread.
    fn move_penalty(&self, w: &Window) -> f64 {
        let sigma = w
            .lag_sigma(4 * self.half_bins + 1)
            .unwrap_or(0.0)
            .max(self.noise_floor(w));
        MOVE_PENALTY_SIGMA2 * sigma * sigma
    }

    /// The inside of a dwell span: away from its ends by the smoothing's reach.
    fn interior(&self, s: &Span) -> Option<(usize, usize)> {
        let g = 2 * self.half_bins;
        let a = if s.start == 0 { 0 } else { s.start + g };
        let b = if s.truncated {
            s.end
        } else {
            s.end.saturating_sub(g)
        };
        (b > a).then_some((a, b))
    }

    /// Floor of the noise scales in `w`, °/h: a fraction of the range of its smoothed rate (a
    /// scale of the data itself, not a number in °/h; the smallest positive number for a constant
    /// rate, whose scores are then 0).
    fn noise_floor(&self, w: &Window) -> f64 {
        (self.options.noise_floor_ratio * w.range()).max(f64::MIN_POSITIVE)
    }

    /// Noise scales from the dwells of a fit, pooled with recent dwells of the record.
    fn noise(&self, w: &Window, fit: &Fit) -> Noise {
        let mut levels: Vec<f64> = self.level_pool.iter().copied().collect();
        let mut spreads: Vec<f64> = self.spread_pool.iter().copied().collect();
        for s in fit
            .spans
            .iter()
            .filter(|s| matches!(s.kind, Kind::Dwell(_)))
        {
            let (l, sp) = self.dwell_noise(w, s);
            levels.extend(l);
            spreads.extend(sp);
        }
        let floor = self.noise_floor(w);
        let sigma_y = median(&mut spreads).map_or(floor, |m| m.max(floor));
        let sigma_level = median(&mut levels).map_or(sigma_y, |m| (MAD_TO_SIGMA * m).max(floor));
        Noise {
            sigma_y,
            sigma_level,
        }
    }

    /// Absolute differences of adjacent level windows inside a dwell, and its robust spread.
    fn dwell_noise(&self, w: &Window, s: &Span) -> (Vec<f64>, Option<f64>) {
        let Some((a, b)) = self.interior(s) else {
            return (Vec::new(), None);
        };
        let l = self.level_bins;
        let mut diffs = Vec::new();
        let mut x = a;
        while x + 2 * l <= b {
            if let (Some((m1, _)), Some((m2, _))) = (w.mean(x, x + l), w.mean(x + l, x + 2 * l)) {
                diffs.push((m2 - m1).abs());
            }
            x += l;
        }
        let mut vals: Vec<f64> = (a..b).filter(|&j| w.valid[j]).map(|j| w.y[j]).collect();
        let spread = median(&mut vals).and_then(|m| {
            let mut dev: Vec<f64> = vals.iter().map(|v| (v - m).abs()).collect();
            median(&mut dev).map(|d| MAD_TO_SIGMA * d)
        });
        (diffs, spread)
    }

    /// Score of the boundary made by the move span at index `i` of a fit (dwells on both sides
    /// needed), σ.
    fn boundary_score(&self, w: &Window, fit: &Fit, i: usize, noise: Noise) -> Option<f64> {
        let (ml, mr) = self.boundary_levels(w, fit, i)?;
        let mv = fit.spans.get(i)?;
        let level = (mr - ml).abs() / noise.sigma_level;
        let (lo, hi) = (ml.min(mr), ml.max(mr));
        let h = self.half_bins;
        let peak = (mv.start.saturating_sub(h)..(mv.end + h).min(w.len()))
            .filter(|&j| w.valid[j])
            .map(|j| {
                let y = w.y[j];
                (lo - y).max(y - hi).max(0.0)
            })
            .fold(0.0, f64::max);
        Some(level.max(peak / noise.sigma_y))
    }

    /// The levels (°/h) of the two level windows on either side of the move span at index `i`
    /// of a fit, outside the smoothing's reach.
    fn boundary_levels(&self, w: &Window, fit: &Fit, i: usize) -> Option<(f64, f64)> {
        let left = fit.spans.get(i.checked_sub(1)?)?;
        let right = fit.spans.get(i + 1)?;
        let g = 2 * self.half_bins;
        let l = self.level_bins;
        let la_end = left.end.saturating_sub(g).max(left.start + 1).min(left.end);
        let la = la_end.saturating_sub(l).max(left.start);
        let rb_start = (right.start + g)
            .min(right.end.saturating_sub(1))
            .max(right.start);
        let rb = (rb_start + l).min(right.end);
        let (ml, _) = w.mean(la, la_end)?;
        let (mr, _) = w.mean(rb_start, rb)?;
        Some((ml, mr))
    }

    /// The largest level change inside a dwell span (°/h) and where (window bin).
    ///
    /// Both parts must have a third of a level window at least, so that a true boundary close to
    /// a fitted end is examined too; the change is weighed by how much noisier than two level
    /// windows the two parts' means are (`factor` ≥ 1, in the returned triple).
    fn inside_step(&self, w: &Window, s: &Span) -> Option<(f64, usize, f64)> {
        let (a, b) = self.interior(s)?;
        let l = self.level_bins;
        let side = (l / 3).max(2);
        if b < a + 2 * side {
            return None;
        }
        let mut best: Option<(f64, usize, f64)> = None;
        for p in (a + side)..=(b - side) {
            if let (Some((m1, n1)), Some((m2, n2))) = (w.mean(a, p), w.mean(p, b)) {
                if n1 < side as f64 || n2 < side as f64 {
                    continue;
                }
                let d = (m2 - m1).abs();
                let factor = (l as f64 / 2.0 * (1.0 / n1 + 1.0 / n2)).sqrt().max(1.0);
                if best.is_none_or(|(bd, _, bf)| d / factor > bd / bf) {
                    best = Some((d, p, factor));
                }
            }
        }
        best
    }

    /// Extra cost of a fit for repeated positions whose dwells do not show the same level.
    fn repeat_penalty(&self, w: &Window, fit: &Fit) -> f64 {
        let mut by_position: Vec<Vec<(f64, f64)>> = vec![Vec::new(); self.labels.len().max(1)];
        for s in &fit.spans {
            if let Kind::Dwell(k) = s.kind {
                if let Some((a, b)) = self.interior(s) {
                    if let Some(m) = w.mean(a, b) {
                        by_position[self.steps[k].0].push(m);
                    }
                }
            }
        }
        by_position
            .iter()
            .filter(|g| g.len() > 1)
            .map(|g| {
                let n: f64 = g.iter().map(|(_, c)| c).sum();
                let mean = g.iter().map(|(m, c)| m * c).sum::<f64>() / n;
                g.iter().map(|(m, c)| c * (m - mean).powi(2)).sum::<f64>()
            })
            .sum()
    }

    /// Places the dwell span at index `i` of `fit` (window offset `from`) from the moves located
    /// next to it: its end is the start of the move after it (a move starts right at a dwell's
    /// end), its start its cyclogram time earlier, but not before the end of the move before it
    /// or the record's start. A dwell without a located move after it but ending with the data
    /// ends there. Absolute bins, and whether the start is only the end of the move before.
    fn locate_dwell(
        &self,
        rec: &Record,
        fit: &Fit,
        i: usize,
        from: usize,
    ) -> Option<(usize, usize, bool)> {
        let span = fit.spans.get(i)?;
        let Kind::Dwell(k) = span.kind else {
            return None;
        };
        let d = self.dwell_bins[k];
        let abs = |j: usize| j + from;
        let near = |m: usize| -> Option<(usize, usize)> {
            let (left, mv, right) = (
                fit.spans.get(m.checked_sub(1)?)?,
                fit.spans.get(m)?,
                fit.spans.get(m + 1)?,
            );
            if mv.kind != Kind::Move || mv.start == 0 {
                return None;
            }
            let Kind::Dwell(next) = right.kind else {
                return None;
            };
            let lo = abs(left.start).max(rec.base);
            let hi = abs(right.end).min(rec.end());
            self.locate_move(rec, (lo, hi), abs(mv.start), self.move_into(next))
        };
        let before = i.checked_sub(1).and_then(near).map(|(_, q)| q);
        let record_start = rec.base.max(abs(span.start));
        let floor = before.unwrap_or(record_start);
        let end = match near(i + 1) {
            Some((p, _)) => p,
            None if abs(span.end) >= rec.end() && before.is_some() => rec.end(),
            None => return None,
        };
        let start = end.saturating_sub(d);
        if before.is_none() && start < record_start && span.start > 0 {
            return None;
        }
        (end > floor).then_some((start.max(floor), end, start <= floor && before.is_some()))
    }

    /// Locates a move from the evidence: the raw bins of `[lo, hi)` (absolute) are modelled as
    /// one level, a move from bin p to q, and another level; during the move the level ramps
    /// between the two (the axis sweeps) with a trapezoidal transient (the table's rate through
    /// cross-coupling) and a bow (the projection's curvature) of free amplitudes. The model is
    /// smoothed exactly as the data are and compared with the smoothed data away from the
    /// segment's ends; the (p, q) with the least squared residual win, p within twice the
    /// smoothing's half width of `p_guess`, q − p within `len_range`. Unlike the template fit on
    /// the smoothed bins, this does not blur the move's ends by the smoothing's width.
    fn locate_move(
        &self,
        rec: &Record,
        (lo, hi): (usize, usize),
        p_guess: usize,
        (len_lo, len_hi): (usize, usize),
    ) -> Option<(usize, usize)> {
        let h = self.half_bins;
        let reach = 2 * h;
        let n = hi.checked_sub(lo)?;
        let bins: Vec<Bin> = rec
            .bins
            .range(lo - rec.base..hi - rec.base)
            .copied()
            .collect();
        let counts: Vec<f64> = bins.iter().map(|b| f64::from(b.count)).collect();
        let smooth = |v: &[f64]| smooth_twice(v, &counts, h);
        let means: Vec<f64> = bins
            .iter()
            .map(|b| {
                if b.count > 0 {
                    b.sum / f64::from(b.count)
                } else {
                    0.0
                }
            })
            .collect();
        let y = smooth(&means);
        let (cmp_lo, cmp_hi) = (reach, n.saturating_sub(reach));
        let p_lo = p_guess.saturating_sub(reach).max(lo + reach + 2);
        let p_hi = (p_guess + reach).min(hi.saturating_sub(reach + 2));
        let mut best: Option<(f64, usize, usize)> = None;
        for p in p_lo..=p_hi {
            for len in len_lo.max(1)..=len_hi.max(1) {
                let q = p + len;
                if q + reach + 2 > hi {
                    break;
                }
                let (pl, ql) = (p - lo, q - lo);
                let basis = |f: &dyn Fn(f64) -> [f64; 4]| -> [Vec<f64>; 4] {
                    let mut raw = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
                    for j in 0..n {
                        let v = if j < pl {
                            [1.0, 0.0, 0.0, 0.0]
                        } else if j >= ql {
                            [0.0, 1.0, 0.0, 0.0]
                        } else {
                            f((j - pl) as f64 + 0.5)
                        };
                        for (r, v) in raw.iter_mut().zip(v) {
                            r[j] = v;
                        }
                    }
                    raw.map(|r| smooth(&r))
                };
                let l = len as f64;
                let b = basis(&|t| {
                    let x = t / l;
                    let (trapezoid, swept) = trapezoid_move(x);
                    [1.0 - swept, swept, trapezoid, 4.0 * x * (1.0 - x)]
                });
                let Some(rss) = least_squares_rss(&b, &y, &counts, (cmp_lo, cmp_hi), reach) else {
                    continue;
                };
                if best.is_none_or(|(r, _, _)| rss < r) {
                    best = Some((rss, p, q));
                }
            }
        }
        best.map(|(_, p, q)| (p, q))
    }

    fn time_of(&self, rec: &Record, abs_bin: usize) -> f64 {
        rec.t0 + abs_bin as f64 * self.options.bin_s
    }

    fn line_at(&self, time_s: f64) -> u64 {
        let i = self.held.partition_point(|h| h.time_s < time_s);
        self.held.get(i).or(self.held.back()).map_or(0, |h| h.line)
    }

    fn refuse(&self, from_s: f64, to_s: f64, why: String) -> InputError {
        self.refuse_at(self.line_at(from_s), from_s, to_s, why)
    }

    fn refuse_at(&self, line: u64, from_s: f64, to_s: f64, why: String) -> InputError {
        InputError::at(
            &self.path,
            line,
            None,
            InputErrorKind::Segmentation(format!(
                "inferred segmentation from {from_s:.1} s to {to_s:.1} s: {why}"
            )),
        )
    }

    /// Fits the record's held bins; commits the next dwell, or all of them if `all`.
    fn step(
        &mut self,
        rec: &mut Record,
        all: bool,
        out: &mut Vec<FoundDwell>,
    ) -> Result<(), InputError> {
        let (from, fit, w, phase_note) = match rec.track {
            Some(t) => {
                let context = self.level_bins + 2 * self.half_bins;
                let from = t.prev_start.max(t.anchor.saturating_sub(context));
                let w = self.window(rec, from);
                let p = t.anchor - from;
                let mut first = Vec::new();
                if p > 0 {
                    first.push(Elem {
                        kind: Kind::Dwell(t.prev_step),
                        lo: p,
                        hi: p,
                    });
                }
                let elems = self.template(first, t.prev_step, w.len());
                let Some(fit) = fit_template(&w, &elems, self.move_penalty(&w), 0) else {
                    return Err(self.refuse(
                        self.time_of(rec, from),
                        rec.last_time_s,
                        "the cyclogram's template does not fit".into(),
                    ));
                };
                (from, fit, w, String::new())
            }
            None => {
                let from = rec.base;
                let w = self.window(rec, from);
                let (fit, note) = self.acquire(rec, &w)?;
                (from, fit, w, note)
            }
        };
        let noise = self.noise(&w, &fit);
        for i in 0..fit.spans.len() {
            if let Some((ml, mr)) = self.boundary_levels(&w, &fit, i) {
                if fit.spans[i].kind == Kind::Move {
                    rec.largest_step_dph = rec.largest_step_dph.max((mr - ml).abs());
                }
            }
        }
        let skip = usize::from(rec.track.is_some_and(|t| t.anchor > from));
        let mut decided = Vec::new();
        let last_dwell = fit
            .spans
            .iter()
            .rposition(|s| matches!(s.kind, Kind::Dwell(_)));
        for (i, s) in fit.spans.iter().enumerate().skip(skip) {
            let Kind::Dwell(k) = s.kind else { continue };
            let before = i
                .checked_sub(1)
                .and_then(|m| self.boundary_score(&w, &fit, m, noise));
            let after = self.boundary_score(&w, &fit, i + 1, noise);
            let move_before_bins = i
                .checked_sub(1)
                .and_then(|m| fit.spans.get(m))
                .filter(|m| m.kind == Kind::Move && m.start > 0)
                .map(|m| m.end - m.start);
            decided.push(Decided {
                step: k,
                start: s.start + from,
                end: s.end + from,
                truncated: s.truncated,
                partial: s.truncated || (rec.track.is_none() && s.start == 0),
                edge: (rec.track.is_none() && decided.is_empty()) || (all && Some(i) == last_dwell),
                before,
                after,
                move_before_bins,
                inside: self.inside_step(&w, s).map(|(d, p, f)| (d, p + from, f)),
                located: if self.options.locate_moves {
                    self.locate_dwell(rec, &fit, i, from)
                } else {
                    None
                },
            });
            // Pool this dwell's noise for later fits of the record.
            let (levels, spread) = self.dwell_noise(&w, s);
            for l in levels {
                push_capped(&mut self.level_pool, l);
            }
            if let Some(sp) = spread {
                push_capped(&mut self.spread_pool, sp);
            }
            if !all {
                break;
            }
        }
        if rec.track.is_none() {
            rec.phase_note = phase_note;
        }
        for d in &decided {
            self.commit(rec, d, noise, out)?;
        }
        Ok(())
    }

    /// Finds the phase of a record: the best template over every starting step.
    fn acquire(&self, rec: &Record, w: &Window) -> Result<(Fit, String), InputError> {
        let n = w.len();
        let penalty = self.move_penalty(w);
        let mut fits: Vec<(f64, usize, Fit)> = Vec::new();
        for k0 in 0..self.n_steps() {
            let under_way = Elem {
                kind: Kind::Dwell(k0),
                lo: 1,
                hi: self.dwell_bins[k0] + self.slack_bins,
            };
            let (mlo, mhi) = self.move_into(k0);
            let variants = [
                vec![under_way],
                vec![
                    Elem {
                        kind: Kind::Move,
                        lo: mlo.max(1),
                        hi: mhi.max(1),
                    },
                    self.dwell_elem(k0),
                ],
            ];
            for first in variants {
                let elems = self.template(first, k0, n);
                if let Some(fit) = fit_template(w, &elems, penalty, 0) {
                    let j = fit.cost + self.repeat_penalty(w, &fit);
                    fits.push((j, k0, fit));
                }
            }
        }
        let from_s = self.time_of(rec, rec.base);
        let Some(best_i) = (0..fits.len()).min_by(|&a, &b| fits[a].0.total_cmp(&fits[b].0)) else {
            return Err(self.refuse(
                from_s,
                rec.last_time_s,
                "no template fits (too few samples)".into(),
            ));
        };
        let mid_step = |fit: &Fit| {
            fit.spans
                .iter()
                .find(|s| s.end > n / 2 && matches!(s.kind, Kind::Dwell(_)))
                .map(|s| s.kind)
        };
        let best_mid = mid_step(&fits[best_i].2);
        let noise = self.noise(w, &fits[best_i].2);
        // A level difference of z σ between two level windows costs z²·σ²·(window / 2).
        let unit = noise.sigma_level * noise.sigma_level * self.level_bins as f64 / 2.0;
        let margin = PHASE_MARGIN * unit;
        let best_j = fits[best_i].0;
        let rival = fits
            .iter()
            .filter(|f| mid_step(&f.2) != best_mid)
            .map(|f| f.0)
            .fold(f64::INFINITY, f64::min);
        let rival_sigma2 = (rival - best_j) / unit;
        if rival - best_j >= margin {
            let fit = fits.swap_remove(best_i).2;
            let note = if rival.is_finite() {
                format!("; phase by best fit (next best phase +{rival_sigma2:.0}σ²)")
            } else {
                String::new()
            };
            return Ok((fit, note));
        }
        // Ambiguous: take the fit that starts a cycle, if it is among the best.
        let starts_cycle = |f: &Fit| {
            f.spans
                .iter()
                .find(|s| matches!(s.kind, Kind::Dwell(_)))
                .is_some_and(|s| s.kind == Kind::Dwell(0))
        };
        let start = fits
            .iter()
            .enumerate()
            .filter(|(_, f)| starts_cycle(&f.2) && f.0 - best_j < margin)
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .map(|(i, _)| i);
        match start {
            Some(i) => Ok((
                fits.swap_remove(i).2,
                format!(
                    "; phase ambiguous (next best +{rival_sigma2:.1}σ²), record taken to start a cycle"
                ),
            )),
            None => Err(self.refuse(
                from_s,
                rec.last_time_s,
                format!(
                    "cannot tell which step of the cyclogram the data start at (the best two phases differ by {rival_sigma2:.1}σ², need {PHASE_MARGIN})"
                ),
            )),
        }
    }

    /// Checks a decided dwell, trims it, emits it and moves the record's state past it.
    fn commit(
        &mut self,
        rec: &mut Record,
        d: &Decided,
        noise: Noise,
        out: &mut Vec<FoundDwell>,
    ) -> Result<(), InputError> {
        let o = self.options;
        let start_s = self.time_of(rec, d.start);
        let end_s = self.time_of(rec, d.end).min(rec.last_time_s + o.bin_s);
        let label = self.labels[d.step].clone();
        if let Some((step_dph, at, factor)) = d.inside {
            let sigma = noise.sigma_level * factor;
            let min_step_dph = o.min_step_ratio * rec.largest_step_dph;
            if step_dph > min_step_dph && step_dph > o.inside_score * sigma {
                return Err(self.refuse(
                    start_s,
                    end_s,
                    format!(
                        "the rate changes by {step_dph:.1} °/h ({:.1}σ) at {:.1} s inside the dwell fitted to step {} ({label}): the log's timing does not match the cyclogram",
                        step_dph / sigma,
                        self.time_of(rec, at),
                        d.step + 1
                    ),
                ));
            }
        }
        let score = |s: Option<f64>| s.map_or("none".to_string(), |s| format!("{s:.1}σ"));
        let anchored = [d.before, d.after]
            .iter()
            .any(|s| s.is_some_and(|s| s >= o.min_score));
        let mut trim_s = o.margin_s;
        let mut how = String::new();
        if d.edge {
            // With one end unseen, the smoothed flank of the one move it has can pull the dwell
            // toward that move by up to half the smoothing length.
            trim_s += self.half_bins as f64 * o.bin_s;
        }
        // A boundary seen but not clearly (below twice the anchoring score) is placed less
        // well: the dwell's end next to it gives up half the move-time range more.
        let half_range_s = (self.move_hi_bins - self.move_lo_bins) as f64 * o.bin_s / 2.0;
        let weak = |s: Option<f64>| {
            if s.is_some_and(|s| s < CLEAR_SCORE_FACTOR * o.min_score) {
                half_range_s
            } else {
                0.0
            }
        };
        let (weak_before_s, weak_after_s) = (weak(d.before), weak(d.after));
        if anchored {
            rec.anchored_any = true;
            rec.unanchored_streak = 0;
        } else {
            rec.unanchored_streak += 1;
            if rec.unanchored_streak >= 2 {
                return Err(self.refuse(
                    start_s,
                    end_s,
                    format!(
                        "no detectable boundary around two dwells in a row (scores {} / {}, need {}σ): the moves show neither a level change nor a transient",
                        score(d.before),
                        score(d.after),
                        o.min_score
                    ),
                ));
            }
            trim_s += (self.move_hi_bins - self.move_lo_bins) as f64 * o.bin_s;
            how = ", placed by timing alone".to_string();
        }
        rec.dwells += 1;
        let (mut trim_before_s, mut trim_after_s) = (trim_s + weak_before_s, trim_s + weak_after_s);
        let (mut start_s, mut end_s) = (start_s, end_s);
        if let (true, Some((a, b, settle_unseen))) = (anchored, d.located) {
            // Placed from the located moves: only their uncertainty is trimmed, and at the start
            // the settling the gyro does not see if the start is only the end of the move before.
            (start_s, end_s) = (
                self.time_of(rec, a),
                self.time_of(rec, b).min(rec.last_time_s + o.bin_s),
            );
            trim_before_s = o.located_margin_s + if settle_unseen { o.extra_move_s } else { 0.0 };
            trim_after_s = o.located_margin_s;
            how.push_str(", placed from the located moves");
        }
        let ta = start_s + trim_before_s;
        let tb = end_s - trim_after_s;
        let mut dwell = RawDwell::new(self.steps[d.step].0);
        while let Some(h) = self.held.front() {
            if h.time_s >= tb {
                break;
            }
            let h = *h;
            self.held.pop_front();
            if h.time_s >= ta {
                dwell.push(&h.sample());
            } else {
                self.outside += 1;
            }
        }
        let move_note = d.move_before_bins.map_or(String::new(), |m| {
            format!(", move before {:.0} s", m as f64 * o.bin_s)
        });
        let cut = if d.truncated {
            ", cut by the end of the record"
        } else {
            ""
        };
        let kept_s = dwell
            .times_s
            .first()
            .zip(dwell.times_s.last())
            .map_or(0.0, |(a, b)| b - a);
        let too_short = d.partial && kept_s < o.min_partial_s;
        if !dwell.is_empty() && !too_short {
            let phase_note = std::mem::take(&mut rec.phase_note);
            out.push(FoundDwell {
                dwell,
                mode: SegmentationMode::Inferred,
                note: format!(
                    "template fit step {}/{} ({label}) {start_s:.1}–{end_s:.1} s; boundary scores {} before, {} after{move_note}{how}{cut}; trimmed {trim_before_s:.1} s at the start, {trim_after_s:.1} s at the end{phase_note}",
                    d.step + 1,
                    self.n_steps(),
                    score(d.before),
                    score(d.after),
                ),
            });
        } else {
            // Too little of a cut dwell is left to be worth a value: its rows are outside.
            self.outside += dwell.len() as u64;
        }
        rec.track = Some(Track {
            step: (d.step + 1) % self.n_steps(),
            anchor: d.end,
            prev_start: d.start,
            prev_step: d.step,
        });
        // Bins before the context the next fit needs are no longer needed.
        let keep_from = d
            .start
            .max(d.end.saturating_sub(self.level_bins + 4 * self.half_bins));
        while rec.base < keep_from && !rec.bins.is_empty() {
            rec.bins.pop_front();
            rec.base += 1;
        }
        Ok(())
    }

    /// Segments what is left of the current record and closes it.
    fn close_record(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        let Some(mut rec) = self.record.take() else {
            return Ok(());
        };
        if !rec.bins.is_empty() {
            self.step(&mut rec, true, out)?;
        }
        self.outside += self.held.len() as u64;
        self.held.clear();
        self.level_pool.clear();
        self.spread_pool.clear();
        if rec.dwells > 0 && !rec.anchored_any {
            return Err(self.refuse_at(
                rec.first_line,
                rec.t0,
                rec.last_time_s,
                format!(
                    "no boundary between dwells could be detected (need a level change or a transient of {}σ)",
                    self.options.min_score
                ),
            ));
        }
        Ok(())
    }
}

fn push_capped(pool: &mut VecDeque<f64>, v: f64) {
    if pool.len() == NOISE_POOL {
        pool.pop_front();
    }
    pool.push_back(v);
}

impl Segmenter for InferredSegmenter {
    fn push(&mut self, sample: &Sample, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        let new_record = self.record.as_ref().is_none_or(|r| {
            sample.time_s - r.last_time_s > self.options.record_gap_s || sample.run != r.run
        });
        if new_record {
            self.close_record(out)?;
            self.record = Some(Record::new(sample));
        }
        let Some(mut rec) = self.record.take() else {
            return Ok(());
        };
        let bin = ((sample.time_s - rec.t0) / self.options.bin_s)
            .floor()
            .max(0.0) as usize;
        while rec.end() <= bin {
            rec.bins.push_back(Bin::default());
        }
        if let Some(b) = rec.bins.get_mut(bin - rec.base.min(bin)) {
            b.sum += sample.rate_dph;
            b.count += 1;
        }
        rec.last_time_s = sample.time_s;
        self.held.push_back(Held::new(sample));
        let result = loop {
            let ready = match rec.track {
                None => rec.bins.len() >= self.acquire_bins(),
                Some(t) => rec.end() >= t.anchor + self.track_bins(t.step),
            };
            if !ready {
                break Ok(());
            }
            if let Err(e) = self.step(&mut rec, false, out) {
                break Err(e);
            }
        };
        self.record = Some(rec);
        result
    }

    fn finish(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        self.close_record(out)
    }

    fn rows_outside_dwells(&self) -> u64 {
        self.outside
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(y: &[f64]) -> Window {
        Window::new(y.to_vec(), vec![true; y.len()])
    }

    #[test]
    fn fit_template_recovers_noiseless_boundaries() {
        // Dwell at 0 (30 bins), move at 50 (5), dwell at 10 (40), move at 50 (5), dwell at 0
        // cut by the end after 30 of its 40 bins.
        let mut y = vec![0.0; 30];
        y.extend([50.0; 5]);
        y.extend([10.0; 40]);
        y.extend([50.0; 5]);
        y.extend([0.0; 30]);
        let dwell = |k, d| Elem {
            kind: Kind::Dwell(k),
            lo: d,
            hi: d,
        };
        let mv = Elem {
            kind: Kind::Move,
            lo: 3,
            hi: 8,
        };
        let elems = [dwell(0, 30), mv, dwell(1, 40), mv, dwell(2, 40), mv];
        let fit = fit_template(&window(&y), &elems, 1.0, 0).unwrap();
        let got: Vec<_> = fit
            .spans
            .iter()
            .map(|s| (s.kind, s.start, s.end, s.truncated))
            .collect();
        assert_eq!(
            got,
            [
                (Kind::Dwell(0), 0, 30, false),
                (Kind::Move, 30, 35, false),
                (Kind::Dwell(1), 35, 75, false),
                (Kind::Move, 75, 80, false),
                (Kind::Dwell(2), 80, 110, true),
            ]
        );
        // The pieces are exact: only the moves' per-bin penalty is left.
        assert!((fit.cost - 10.0).abs() < 1e-9, "{}", fit.cost);
    }

    #[test]
    fn a_ramp_costs_nothing_as_a_move_and_a_constant_nothing_as_a_dwell() {
        let ramp: Vec<f64> = (0..20).map(|j| 3.0 - 0.5 * j as f64).collect();
        let w = window(&ramp);
        // Sums of squares of numbers of order 10²: rounding far below 1e-9.
        assert!(w.line_cost(0, 20) < 1e-9);
        assert!(w.cost(0, 20) > 100.0);
        let flat = window(&[7.0; 10]);
        assert!(flat.cost(0, 10) < 1e-12);
        assert_eq!(flat.mean(2, 5), Some((7.0, 3.0)));
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
    }

    #[test]
    fn options_and_cyclogram_are_checked() {
        let bad = InferredOptions {
            bin_s: 0.0,
            ..InferredOptions::default()
        };
        let err = InferredSegmenter::new(&Cyclogram::paper(), bad, "x.csv").unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.csv: inferred segmentation: bin must be a positive number, got 0"
        );
        let short = Cyclogram::from_toml_str(
            "dwell_s = 40\nsequence = [\"A\", \"B\"]\n[positions]\nA = {}\nB = { theta_deg = 90 }\n",
            "c.toml",
        )
        .unwrap();
        let err = InferredSegmenter::new(&short, InferredOptions::default(), "x.csv").unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.csv: inferred segmentation needs dwells of at least twice the level window (30 s); step A has 40 s"
        );
    }

    #[test]
    fn a_record_too_short_for_a_boundary_is_refused() {
        let mut seg =
            InferredSegmenter::new(&Cyclogram::paper(), InferredOptions::default(), "x.csv")
                .unwrap();
        let mut out = Vec::new();
        for i in 0..100u32 {
            let s = Sample {
                line: u64::from(i) + 2,
                time_s: f64::from(i),
                rate_dph: -30.0,
                position: None,
                table_azimuth_deg: None,
                table_elevation_deg: None,
                run: None,
                temperature_c: None,
            };
            seg.push(&s, &mut out).unwrap();
        }
        let err = seg.finish(&mut out).unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.csv:2: cannot segment the log: inferred segmentation from 0.0 s to 99.0 s: no boundary between dwells could be detected (need a level change or a transient of 5σ)"
        );
        assert_eq!(seg.held_samples(), 0);
    }
}
