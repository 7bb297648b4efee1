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
    /// next to it: its end is the start of the move after it (a move starts right at a dwell's
    /// end), its start its cyclogram time earlier, but not before the end of the move before it
    /// or the record's start. A dwell without a located move after it but ending with the data
    /// ends there. Absolute bins, and whether the start is only the end of the move before.
    pub(super) fn locate_dwell(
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
