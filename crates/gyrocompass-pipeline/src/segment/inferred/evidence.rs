//! Boundary evidence (step 7 of the module docs): the noise scales, the scores of a boundary
//! (level change, transient), a level change inside a dwell, the phase's repeat penalty, and
//! the model fit that locates a move.

use std::collections::VecDeque;

use super::stream::Record;
use super::template::{Fit, Kind, Span, Window};
use super::{median, Bin, InferredSegmenter, MAD_TO_SIGMA};

/// How many recent level differences and spreads are pooled for the noise scales (about eight
/// dwells' worth: enough for a median that one odd dwell does not move, few enough to follow a
/// change of the noise over hours).
const NOISE_POOL: usize = 64;

/// Noise scales of a fit, °/h.
#[derive(Debug, Clone, Copy)]
pub(super) struct Noise {
    /// Spread of the smoothed rate inside dwells.
    sigma_y: f64,
    /// Spread of the difference of two adjacent level windows inside dwells.
    pub(super) sigma_level: f64,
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
/// `[lo, hi)`, bins without samples within `reach` excluded, and the number of bins compared;
/// `None` if the fit is degenerate.
fn least_squares_rss(
    basis: &[Vec<f64>; 4],
    y: &[f64],
    counts: &[f64],
    (lo, hi): (usize, usize),
    reach: usize,
) -> Option<(f64, usize, [f64; 4])> {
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
    let mut compared = 0;
    for j in (lo..hi).filter(|&j| full(j)) {
        compared += 1;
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
    Some(((yy - fitted).max(0.0), compared, x))
}

/// The four basis vectors of [`InferredSegmenter::locate_move`]'s model of `n` bins with a move
/// over `[pl, ql)` (window bins), filtered by `smooth`: the level before, the level after (both
/// ramping through the move with the swept angle), the trapezoidal transient and the bow.
fn move_basis(
    n: usize,
    (pl, ql): (usize, usize),
    smooth: &dyn Fn(&[f64]) -> Vec<f64>,
) -> [Vec<f64>; 4] {
    let l = (ql - pl) as f64;
    let mut raw = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for j in 0..n {
        let v = if j < pl {
            [1.0, 0.0, 0.0, 0.0]
        } else if j >= ql {
            [0.0, 1.0, 0.0, 0.0]
        } else {
            let x = ((j - pl) as f64 + 0.5) / l;
            let (trapezoid, swept) = trapezoid_move(x);
            [1.0 - swept, swept, trapezoid, 4.0 * x * (1.0 - x)]
        };
        for (r, v) in raw.iter_mut().zip(v) {
            r[j] = v;
        }
    }
    raw.map(|r| smooth(&r))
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

impl InferredSegmenter {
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
    pub(super) fn noise_floor(&self, w: &Window) -> f64 {
        (self.options.noise_floor_ratio * w.range()).max(f64::MIN_POSITIVE)
    }

    /// Noise scales from the dwells of a fit, pooled with recent dwells of the record.
    pub(super) fn noise(&self, w: &Window, fit: &Fit) -> Noise {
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
    pub(super) fn dwell_noise(&self, w: &Window, s: &Span) -> (Vec<f64>, Option<f64>) {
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
    pub(super) fn boundary_score(
        &self,
        w: &Window,
        fit: &Fit,
        i: usize,
        noise: Noise,
    ) -> Option<f64> {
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
    pub(super) fn boundary_levels(&self, w: &Window, fit: &Fit, i: usize) -> Option<(f64, f64)> {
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
    pub(super) fn inside_step(&self, w: &Window, s: &Span) -> Option<(f64, usize, f64)> {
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
    pub(super) fn repeat_penalty(&self, w: &Window, fit: &Fit) -> f64 {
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
    /// next to it. The dwell lasts its cyclogram time d exactly and a move starts right at a
    /// dwell's end, so the start p of the move after it and the end q of the move before it
    /// (each known within an interval, see [`InferredSegmenter::locate_move`]) bound the dwell
    /// both ways: its end lies at or after max(p_lo, q_lo + d) and its start at or before
    /// min(p_hi − d, q_hi + settling), settling being at most
    /// [`extra_move_s`](super::InferredOptions::extra_move_s) and unseen. The dwell kept is
    /// between those bounds (cut to the record), so that it holds no sample of either move
    /// unless the true move lies outside its interval; `None` without any located move next
    /// to it or when nothing is left.
    pub(super) fn locate_dwell(
        &self,
        rec: &Record,
        fit: &Fit,
        i: usize,
        from: usize,
    ) -> Option<LocatedDwell> {
        let span = fit.spans.get(i)?;
        let Kind::Dwell(k) = span.kind else {
            return None;
        };
        // The dwell's length, at its shortest and longest.
        let d_lo = self.dwell_bins[k].saturating_sub(self.slack_bins);
        let d_hi = self.dwell_bins[k] + self.slack_bins;
        let settle = (self.options.extra_move_s / self.options.bin_s).ceil() as usize;
        let abs = |j: usize| j + from;
        let near = |m: usize| -> Option<LocatedMove> {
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
        // The move into the first step is the re-homing (a full turn and back, or anything a
        // table does between cycles), which the one-move model does not describe past its
        // start: its end bounds nothing.
        let before = i.checked_sub(1).filter(|_| k != 0).and_then(near);
        let after = near(i + 1);
        if before.is_none() && after.is_none() {
            return None;
        }
        let record = (rec.base.max(abs(span.start)), rec.end());
        // Upper bounds of the true start and lower bounds of the true end.
        let start_bounds = [
            after.map(|a| a.p_hi.saturating_sub(d_lo)),
            before.map(|b| b.q_hi + settle),
        ];
        // A dwell that the fit runs to the end of the data (or to the last bins, which the
        // smoothing leaves without weight), with no move after it: it lasts as long as its
        // bins stay at its level.
        let edge = 2 * self.half_bins + 1;
        let runs_to_end = after.is_none()
            && fit.spans.len() <= i + 2
            && (span.truncated || abs(span.end) + edge >= rec.end());
        let end_bounds = [
            after.map(|a| a.p_lo),
            before.map(|b| b.q_lo + d_lo),
            runs_to_end
                .then(|| {
                    self.end_of_level(rec, (record.0, rec.end()), abs(span.end).min(rec.end()))
                })
                .flatten(),
        ];
        // A dwell that ends within the data (it is not cut by their end) ends at or before
        // where its bins leave its level, so it starts at or before that less its length.
        let level_end = end_bounds[2].filter(|_| !span.truncated);
        let start_bounds = [
            start_bounds[0],
            start_bounds[1],
            level_end.map(|e| e.saturating_sub(d_hi)),
        ];
        let kept_start = start_bounds.iter().flatten().copied().min()?.max(record.0);
        let mut kept_end = end_bounds.iter().flatten().copied().max()?.min(record.1);
        // Where the fit's last element is a dwell cut by the end of the data right after this
        // one (the next cycle's first step at the same level behind a re-homing of no length:
        // an artefact of the cut, not a move seen), the fit's end of this dwell caps nothing
        // and the bounds of the move before decide (a record's last U1″ kept 16 s short at
        // seeds 16 and 20 of `segment_sim::coverage_sweep` without this).
        let cut_after = fit.spans.len() == i + 3 && fit.spans[i + 2].truncated;
        if after.is_none()
            && !runs_to_end
            && !cut_after
            && abs(span.end) < rec.end()
            && !span.truncated
        {
            // A move follows that could not be located: end no later than the fit puts it.
            kept_end = kept_end.min(abs(span.end));
        }
        // The dwell as placed, for the note: from the best estimates.
        let placed_end = after.map_or(
            before.map_or(kept_end, |b| (b.q + d_hi).min(rec.end())),
            |a| a.p,
        );
        let placed_start = match (after, before) {
            (Some(a), _) => a.p.saturating_sub(d_lo),
            (None, Some(b)) => b.q,
            (None, None) => placed_end.saturating_sub(d_hi),
        };
        (kept_end > kept_start).then_some(LocatedDwell {
            placed: (placed_start.min(kept_start), placed_end.max(kept_end)),
            kept: (kept_start, kept_end),
        })
    }

    /// The first bin from `from` on (absolute) whose filtered value leaves the level of the
    /// dwell `[a, b)` (its bins before `from`, away from its start), or `b`; `None` if the
    /// dwell has too few bins for a level.
    fn end_of_level(&self, rec: &Record, (a, b): (usize, usize), from: usize) -> Option<usize> {
        let f = self.filtered(rec, (a, b));
        let reach = 2 * self.half_bins;
        let level = f.level((reach + f.period, from.checked_sub(a)?))?;
        let mut j = from - a;
        while j < f.y.len() && f.at_level(j, level) {
            j += 1;
        }
        Some(a + j)
    }

    /// The raw bins of `[lo, hi)` (absolute), their counts, and their values filtered over one
    /// period of the ripple (see [`ripple_period_bins`]).
    fn filtered(&self, rec: &Record, (lo, hi): (usize, usize)) -> Filtered {
        let bins: Vec<Bin> = rec
            .bins
            .range(lo - rec.base..hi - rec.base)
            .copied()
            .collect();
        let counts: Vec<f64> = bins.iter().map(|b| f64::from(b.count)).collect();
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
        let period = ripple_period_bins(&means, &counts, 2 * self.half_bins + 1);
        let y = box_filter(&means, &counts, period);
        let floor = self.options.noise_floor_ratio * y_range(&y, &counts);
        Filtered {
            counts,
            y,
            period,
            floor,
        }
    }

    /// Locates a move from the evidence: the raw bins of `[lo, hi)` (absolute) are modelled as
    /// one level, a move from bin p to q, and another level; during the move the level ramps
    /// between the two (the axis sweeps) with a trapezoidal transient (the table's rate through
    /// cross-coupling) and a bow (the projection's curvature) of free amplitudes. The model is
    /// smoothed exactly as the data are and compared with the smoothed data away from the
    /// segment's ends; the (p, q) with the least squared residual win, p within twice the
    /// smoothing's half width of `p_guess`, q − p within `len_range`. Unlike the template fit on
    /// the smoothed bins, this does not blur the move's ends by the smoothing's width.
    ///
    /// The uncertainty of p and q is the profile of that residual: every (p, q) whose residual
    /// exceeds the least by at most [`LOCATE_SIGMAS`]² times the residual's variance per
    /// independent bin (its mean square times the smoothing's correlation length) is as good
    /// within the noise, and p's and q's ranges over those are their intervals. A move that
    /// only ramps the level slowly (an elevation move seen through the Earth rate alone) has a
    /// flat profile and a wide interval; one with a transient a narrow one.
    pub(super) fn locate_move(
        &self,
        rec: &Record,
        (lo, hi): (usize, usize),
        p_guess: usize,
        (len_lo, len_hi): (usize, usize),
    ) -> Option<LocatedMove> {
        let h = self.half_bins;
        let reach = 2 * h;
        let n = hi.checked_sub(lo)?;
        // Not the fit's 2·smooth_s triangle, which blurs a move's ends over ten bins: a moving
        // average over one period of the ripple, which removes a periodic ripple whole and
        // leaves the move as sharp as the period allows.
        let f = self.filtered(rec, (lo, hi));
        let (counts, period, y) = (&f.counts, f.period, &f.y);
        let smooth = |v: &[f64]| box_filter(v, counts, period);
        let (cmp_lo, cmp_hi) = (reach, n.saturating_sub(reach));
        let p_lo = p_guess.saturating_sub(reach).max(lo + reach + 2);
        let p_hi = (p_guess + reach).min(hi.saturating_sub(reach + 2));
        let mut tried: Vec<(f64, usize, usize)> = Vec::new();
        let mut compared = 0usize;
        for p in p_lo..=p_hi {
            for len in len_lo.max(1)..=len_hi.max(1) {
                let q = p + len;
                if q + reach + 2 > hi {
                    break;
                }
                let b = move_basis(n, (p - lo, q - lo), &smooth);
                let Some((rss, m, _)) = least_squares_rss(&b, y, counts, (cmp_lo, cmp_hi), reach)
                else {
                    continue;
                };
                compared = compared.max(m);
                tried.push((rss, p, q));
            }
        }
        let &(best, p, q) = tried.iter().min_by(|a, b| a.0.total_cmp(&b.0))?;
        // Mean square of the residual per bin (4 parameters fitted), times the number of bins
        // one independent value of the smoothed noise spans.
        let per_bin = best / (compared.saturating_sub(4).max(1)) as f64;
        let allowed = best + LOCATE_SIGMAS * LOCATE_SIGMAS * per_bin * period as f64;
        let near: Vec<&(f64, usize, usize)> = tried.iter().filter(|t| t.0 <= allowed).collect();
        let range = |f: fn(&(f64, usize, usize)) -> usize| {
            let lo = near.iter().map(|t| f(t)).min().unwrap_or(0);
            let hi = near.iter().map(|t| f(t)).max().unwrap_or(0);
            (lo, hi)
        };
        let (pi_lo, pi_hi) = range(|t| t.1);
        let (qi_lo, qi_hi) = range(|t| t.2);
        // An interval that reaches the end of the searched range may go on beyond it: the
        // bound there is widened by the smoothing's reach (for q no further than the longest
        // move from the latest start).
        let q_max = tried.iter().map(|t| t.2).max().unwrap_or(q);
        let p_lo_bound = if pi_lo == p_lo {
            pi_lo.saturating_sub(reach)
        } else {
            pi_lo
        };
        let q_hi_bound = if qi_hi == q_max {
            (qi_hi + reach).min(pi_hi + len_hi.max(1)).max(qi_hi)
        } else {
            qi_hi
        };
        // The model is a sketch: where a move starts or ends very gently (an elevation move
        // off the vertical changes the projection with the fourth power of time) its best
        // fit can still be a bin or two late. The data say it directly: the dwell's bins next
        // to the move must sit at the dwell's level, within the filtered noise.
        let rel = |abs: usize| abs - lo;
        let level_of = |a: usize, b: usize| f.level((a, b));
        let at_level = |j: usize, level: (f64, f64)| f.at_level(j, level);
        let mut p_safe = p_lo_bound;
        if let Some(left) = level_of(reach + period, rel(p_lo_bound).saturating_sub(reach)) {
            while p_safe > lo + reach + period && !at_level(rel(p_safe) - 1, left) {
                p_safe -= 1;
            }
        }
        let mut q_safe = q_hi_bound;
        if let Some(right) = level_of(rel(q_hi_bound) + reach + period, n.saturating_sub(reach)) {
            while q_safe + period < hi.saturating_sub(reach)
                && !at_level(rel(q_safe) + period - 1, right)
            {
                q_safe += 1;
            }
        }
        // How many bins the best model's own onset stays within the noise of the level before:
        // a move that starts that gently could have started as many bins before its fit.
        let mut onset = 0;
        if let (Some(left), Some((_, _, x))) = (
            level_of(reach + period, rel(p_lo_bound).saturating_sub(reach)),
            least_squares_rss(
                &move_basis(n, (rel(p), rel(q)), &smooth),
                y,
                counts,
                (cmp_lo, cmp_hi),
                reach,
            ),
        ) {
            let b = move_basis(n, (rel(p), rel(q)), &smooth);
            let model = |j: usize| (0..4).map(|r| x[r] * b[r][j]).sum::<f64>();
            while rel(p) + onset < rel(q)
                && (model(rel(p) + onset) - x[0]).abs() <= LEVEL_SIGMAS * left.1
            {
                onset += 1;
            }
        }
        let p_safe = p_safe.min(p.saturating_sub(onset.min((q - p) / 2)));
        // The filter must have left the move standing clear of the noise: a ripple it does not
        // remove (periods that are no whole number of bins) leaves nothing to locate, and the
        // dwell is then placed by the template fit.
        let left = level_of(reach + period, rel(p_lo_bound).saturating_sub(reach))?;
        let right = level_of(rel(q_hi_bound) + reach + period, n.saturating_sub(reach))?;
        let peak = (rel(p)..rel(q) + period)
            .filter(|&j| j < n && counts[j] > 0.0)
            .map(|j| (y[j] - left.0).abs().min((y[j] - right.0).abs()))
            .fold((right.0 - left.0).abs(), f64::max);
        if peak <= LOCATE_CLEAR_SIGMAS * left.1.max(right.1) {
            return None;
        }
        // Where the fit itself is weak evidence of the move's ends, the intervals are widened
        // towards the cyclogram's move times. A move without a transient (its fitted transient
        // no larger than twice its level change: an elevation move, seen through the Earth rate
        // alone) may end unseen where the projection is flat (at a position where the level
        // is stationary in the swept angle): its end may lie up to half its fitted length
        // beyond the fit, within the longest move. A move fitted at the shortest move time
        // would be shorter still if it could: part of it is unseen, and it may have started as
        // early as the longest move before its end.
        let x = least_squares_rss(
            &move_basis(n, (rel(p), rel(q)), &smooth),
            y,
            counts,
            (cmp_lo, cmp_hi),
            reach,
        )
        .map_or([0.0; 4], |t| t.2);
        let mut q_hi = q_safe;
        if x[2].abs() <= WEAK_TRANSIENT_RATIO * (right.0 - left.0).abs() {
            q_hi = q_hi.max((q + (q - p) / 2).min(pi_hi + len_hi));
        }
        let mut p_lo = p_safe;
        if q - p <= len_lo.max(1) {
            p_lo = p_lo.min(qi_lo.saturating_sub(len_hi));
        }
        // A sharp end of the move in the data overrules the model: the move started by the
        // first filtered bin off the level before it, and ended after the last filtered bin off
        // the level after it (a filtered bin holds the `period` raw bins up to it), when that
        // bin stands [`SHARP_SIGMAS`] clear of the level. A model that misses the shape of a
        // move (a level change from the first bin of an elevation move off the vertical) puts
        // its start a bin or two early, or its end late, with a narrow interval.
        let sharp = |j: usize, (m, sd): (f64, f64)| (y[j] - m).abs() > SHARP_SIGMAS * sd;
        let mut p_hi = pi_hi;
        if let Some(j) = (rel(p_lo)..rel(q).min(n))
            .find(|&j| !at_level(j, left))
            .filter(|&j| sharp(j, left))
        {
            p_hi = p_hi.max(lo + j);
        }
        let mut q_lo = qi_lo;
        let last = (rel(q_hi) + period).min(n);
        if let Some(j) = (rel(p).max(period)..last)
            .rev()
            .find(|&j| !at_level(j, right))
            .filter(|&j| sharp(j, right))
        {
            q_lo = q_lo.min((lo + j + 2).saturating_sub(period).max(p_hi));
        }
        Some(LocatedMove {
            p,
            q,
            p_lo,
            p_hi,
            q_lo,
            q_hi,
        })
    }
}

/// Bins of a stretch of a record filtered over one ripple period.
struct Filtered {
    counts: Vec<f64>,
    y: Vec<f64>,
    period: usize,
    /// Floor of the noise scale: a fraction of the range of `y`.
    floor: f64,
}

impl Filtered {
    /// Median and robust σ (floored) of the filtered bins with samples in `[a, b)`.
    fn level(&self, (a, b): (usize, usize)) -> Option<(f64, f64)> {
        let mut v: Vec<f64> = (a..b.min(self.y.len()))
            .filter(|&j| self.counts[j] > 0.0)
            .map(|j| self.y[j])
            .collect();
        let m = median(&mut v)?;
        let mut dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
        let s = median(&mut dev).map_or(0.0, |d| MAD_TO_SIGMA * d);
        Some((m, s.max(self.floor).max(f64::MIN_POSITIVE)))
    }

    /// Whether bin `j` is empty or within [`LEVEL_SIGMAS`] of `level` (median, σ).
    fn at_level(&self, j: usize, (m, s): (f64, f64)) -> bool {
        self.counts[j] == 0.0 || (self.y[j] - m).abs() <= LEVEL_SIGMAS * s
    }
}

/// Largest minus smallest of the bins with samples (0 without any).
fn y_range(y: &[f64], counts: &[f64]) -> f64 {
    let (lo, hi) = y
        .iter()
        .zip(counts)
        .filter(|(_, c)| **c > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (v, _)| {
            (lo.min(*v), hi.max(*v))
        });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

/// A located move is used only if its level change or its transient stands this many robust σ
/// of the filtered dwells clear of the noise (a ripple the filter does not remove leaves
/// nothing to locate).
const LOCATE_CLEAR_SIGMAS: f64 = 20.0;

/// A filtered bin next to a located move that leaves the level by this many robust σ marks a
/// sharp start or end of the move, which the move's interval is widened to include (see
/// [`InferredSegmenter::locate_move`]); a gentler first or last bin (white noise of a few σ per
/// bin over a slow change) is left to the model's own interval.
const SHARP_SIGMAS: f64 = 20.0;

/// A dwell's bin next to a located move is at the dwell's level if it lies within this many
/// robust σ (of the filtered bins inside the dwell) of their median; the located end of the
/// dwell moves back past every bin that is not.
const LEVEL_SIGMAS: f64 = 5.0;

/// Half-width, in standard errors, of the interval of a located move's start and end: a
/// (p, q) within [`LOCATE_SIGMAS`]² residual variances of the best is kept in the interval.
/// The residual is not only noise (the model's ramp is a sketch of the projection, the ripple
/// is not white), so the value is set on the simulator's presets: the smallest that keeps every
/// move sample out of every dwell at the measured seeds (`docs/segmentation.md`).
pub(super) const LOCATE_SIGMAS: f64 = 3.0;

/// A located move whose fitted transient is at most this many times its level change is taken
/// to show no transient (its ends are seen through the level alone), and the interval of its
/// end is widened (see [`InferredSegmenter::locate_move`]).
const WEAK_TRANSIENT_RATIO: f64 = 2.0;

/// The lag, 1 to `max` bins, over which the bins with samples differ least (a robust spread
/// of the differences, so that the few bins of moves in the window do not count): the period of
/// a periodic ripple (a 2 s square wave read at 1 Hz alternates two values; differences two bins
/// apart are noise alone), or 1 for white noise, where every lag is alike. A longer lag is taken
/// only if it is clearly better (by a fifth), so that white noise keeps the sharpest filter.
fn ripple_period_bins(v: &[f64], counts: &[f64], max: usize) -> usize {
    let spread = |lag: usize| {
        let mut d: Vec<f64> = (lag..v.len())
            .filter(|&j| counts[j] > 0.0 && counts[j - lag] > 0.0)
            .map(|j| (v[j] - v[j - lag]).abs())
            .collect();
        median(&mut d)
    };
    let mut best: Option<(usize, f64)> = None;
    for lag in 1..=max.max(1) {
        if let Some(s) = spread(lag) {
            if best.is_none_or(|(_, b)| s < 0.8 * b) {
                best = Some((lag, s));
            }
        }
    }
    best.map_or(1, |(lag, _)| lag)
}

/// Moving average of `p` bins ending at each bin, over the bins with samples (weighted by
/// `counts`); a bin no window reaches stays 0. `p` = 1 gives the bins.
fn box_filter(v: &[f64], counts: &[f64], p: usize) -> Vec<f64> {
    let n = v.len();
    let (mut ps, mut pc) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for j in 0..n {
        ps[j + 1] = ps[j] + v[j] * counts[j];
        pc[j + 1] = pc[j] + counts[j];
    }
    (0..n)
        .map(|j| {
            let a = (j + 1).saturating_sub(p.max(1));
            let c = pc[j + 1] - pc[a];
            if c > 0.0 {
                (ps[j + 1] - ps[a]) / c
            } else {
                0.0
            }
        })
        .collect()
}

/// A move located by [`InferredSegmenter::locate_move`], absolute bins: its best start and end
/// and the intervals they lie in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct LocatedMove {
    p: usize,
    q: usize,
    p_lo: usize,
    p_hi: usize,
    q_lo: usize,
    q_hi: usize,
}

/// A dwell placed by [`InferredSegmenter::locate_dwell`], absolute bins `[start, end)`: as the
/// best estimates place it, and the part kept (inside every bound).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct LocatedDwell {
    pub(super) placed: (usize, usize),
    pub(super) kept: (usize, usize),
}

pub(super) fn push_capped(pool: &mut VecDeque<f64>, v: f64) {
    if pool.len() == NOISE_POOL {
        pool.pop_front();
    }
    pool.push_back(v);
}

/// The evidence an inferred dwell was found on (`segmentation_note` in the JSON, as the text of
/// its [`Display`](std::fmt::Display)).
#[derive(Debug, Clone, PartialEq)]
pub struct InferredEvidence {
    /// The cyclogram step the dwell was fitted to, from 0.
    pub step: usize,
    /// Number of steps of the cyclogram.
    pub steps: usize,
    /// The step's label.
    pub label: String,
    /// Start of the dwell as placed, before trimming, s.
    pub start_s: f64,
    /// End of the dwell as placed, before trimming, s.
    pub end_s: f64,
    /// Score of the boundary before the dwell, σ (`None`: no boundary seen there).
    pub score_before: Option<f64>,
    /// Score of the boundary after the dwell, σ.
    pub score_after: Option<f64>,
    /// Length of the move before the dwell as fitted, s.
    pub move_before_s: Option<f64>,
    /// How the dwell was placed.
    pub placement: Placement,
    /// Cut by the end of the record.
    pub cut_by_record_end: bool,
    /// Trimmed at the start, s.
    pub trim_before_s: f64,
    /// Trimmed at the end, s.
    pub trim_after_s: f64,
    /// How the record's phase was found (the record's first dwell only).
    pub phase: Option<PhaseEvidence>,
}

/// How an inferred dwell was placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// By the template fit, next to an anchoring boundary.
    TemplateFit,
    /// By the timing of its neighbours alone (no anchoring boundary next to it).
    TimingAlone,
    /// From the moves located next to it ([`InferredOptions::locate_moves`](super::InferredOptions::locate_moves)).
    LocatedMoves,
}

/// How the phase of a record (the step its data begin with) was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhaseEvidence {
    /// The best fit beat every fit with another phase by a clear margin.
    BestFit {
        /// The next best phase's extra cost, σ² of a level difference.
        next_best_sigma2: f64,
    },
    /// No clear winner: the record was taken to start a cycle.
    Ambiguous {
        /// The next best phase's extra cost, σ² of a level difference.
        next_best_sigma2: f64,
    },
}

impl std::fmt::Display for InferredEvidence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let score = |s: Option<f64>| s.map_or("none".to_string(), |s| format!("{s:.1}σ"));
        write!(
            f,
            "template fit step {}/{} ({}) {:.1}–{:.1} s; boundary scores {} before, {} after",
            self.step + 1,
            self.steps,
            self.label,
            self.start_s,
            self.end_s,
            score(self.score_before),
            score(self.score_after),
        )?;
        if let Some(m) = self.move_before_s {
            write!(f, ", move before {m:.0} s")?;
        }
        match self.placement {
            Placement::TemplateFit => {}
            Placement::TimingAlone => f.write_str(", placed by timing alone")?,
            Placement::LocatedMoves => f.write_str(", placed from the located moves")?,
        }
        if self.cut_by_record_end {
            f.write_str(", cut by the end of the record")?;
        }
        write!(
            f,
            "; trimmed {:.1} s at the start, {:.1} s at the end",
            self.trim_before_s, self.trim_after_s
        )?;
        match self.phase {
            None => Ok(()),
            Some(PhaseEvidence::BestFit { next_best_sigma2 }) => {
                write!(f, "; phase by best fit (next best phase +{next_best_sigma2:.0}σ²)")
            }
            Some(PhaseEvidence::Ambiguous { next_best_sigma2 }) => write!(
                f,
                "; phase ambiguous (next best +{next_best_sigma2:.1}σ²), record taken to start a cycle"
            ),
        }
    }
}

impl serde::Serialize for InferredEvidence {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evidence_reads_as_the_segmentation_note() {
        let mut e = InferredEvidence {
            step: 0,
            steps: 8,
            label: "U1".into(),
            start_s: 1822.5,
            end_s: 1942.5,
            score_before: None,
            score_after: Some(408.46),
            move_before_s: Some(9.0),
            placement: Placement::TemplateFit,
            cut_by_record_end: false,
            trim_before_s: 8.0,
            trim_after_s: 8.0,
            phase: Some(PhaseEvidence::BestFit {
                next_best_sigma2: 181_424.2,
            }),
        };
        assert_eq!(
            e.to_string(),
            "template fit step 1/8 (U1) 1822.5–1942.5 s; boundary scores none before, 408.5σ after, move before 9 s; trimmed 8.0 s at the start, 8.0 s at the end; phase by best fit (next best phase +181424σ²)"
        );
        e.placement = Placement::TimingAlone;
        e.cut_by_record_end = true;
        e.move_before_s = None;
        e.phase = Some(PhaseEvidence::Ambiguous {
            next_best_sigma2: 3.04,
        });
        assert_eq!(
            e.to_string(),
            "template fit step 1/8 (U1) 1822.5–1942.5 s; boundary scores none before, 408.5σ after, placed by timing alone, cut by the end of the record; trimmed 8.0 s at the start, 8.0 s at the end; phase ambiguous (next best +3.0σ²), record taken to start a cycle"
        );
        e.placement = Placement::LocatedMoves;
        e.phase = None;
        assert_eq!(
            serde_json::to_string(&e).unwrap(),
            "\"template fit step 1/8 (U1) 1822.5–1942.5 s; boundary scores none before, 408.5σ after, placed from the located moves, cut by the end of the record; trimmed 8.0 s at the start, 8.0 s at the end\""
        );
    }
}
