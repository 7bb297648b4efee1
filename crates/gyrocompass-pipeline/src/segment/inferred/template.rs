//! The template fit (step 4 of the module docs): the cyclogram as a template of dwells and
//! moves with their length ranges, the smoothed window it is placed on, and the dynamic
//! programming that places it.

use super::stream::Record;
use super::{median, InferredSegmenter, MAD_TO_SIGMA};

/// Cost of putting one bin into a move instead of a dwell, in units of the smoothed rate's
/// variance: a bin goes to a move only if it deviates from the dwell's level by more than about
/// 2σ, which a move's transient does and noise rarely does. Without it a move, having its own
/// mean, would always be at least as cheap as a dwell and the fit would stretch every move to its
/// longest.
const MOVE_PENALTY_SIGMA2: f64 = 4.0;

/// What an element of the template is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    /// A dwell at step `k` of the sequence.
    Dwell(usize),
    /// A move (or settling, or re-homing).
    Move,
}

/// One element of the template with its length range, bins.
#[derive(Debug, Clone, Copy)]
pub(super) struct Elem {
    pub(super) kind: Kind,
    pub(super) lo: usize,
    pub(super) hi: usize,
}

/// A placed element, window-relative bins `[start, end)`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Span {
    pub(super) kind: Kind,
    pub(super) start: usize,
    pub(super) end: usize,
    /// Cut by the end of the data.
    pub(super) truncated: bool,
}

/// A template placed on a window.
#[derive(Debug, Clone)]
pub(super) struct Fit {
    pub(super) cost: f64,
    pub(super) spans: Vec<Span>,
}

/// The smoothed bins of a window with prefix sums for O(1) segment costs.
#[derive(Debug)]
pub(super) struct Window {
    pub(super) y: Vec<f64>,
    pub(super) valid: Vec<bool>,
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

    pub(super) fn len(&self) -> usize {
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
    pub(super) fn range(&self) -> f64 {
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
    pub(super) fn mean(&self, a: usize, b: usize) -> Option<(f64, f64)> {
        let c = self.c[b] - self.c[a];
        (c > 0.0).then(|| ((self.s1[b] - self.s1[a]) / c + self.reference, c))
    }
}

/// Places `elems` on `w` by dynamic programming: every bin belongs to one element, each element's
/// length is within its range, the last element may be cut short by the end of the window.
///
/// A dwell is judged on its inside only, `guard` bins away from both ends: the smoothing spreads a
/// move's transient that far, and judging those bins would pull a dwell whose other end is free
/// (the first one of a record) away from the move by the spread.
pub(super) fn fit_template(
    w: &Window,
    elems: &[Elem],
    move_penalty: f64,
    guard: usize,
) -> Option<Fit> {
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

impl InferredSegmenter {
    /// Length range of the move into step `k`, bins.
    pub(super) fn move_into(&self, k: usize) -> (usize, usize) {
        if k == 0 {
            (self.wrap_lo_bins, self.wrap_hi_bins)
        } else {
            (self.move_lo_bins, self.move_hi_bins)
        }
    }

    pub(super) fn dwell_elem(&self, k: usize) -> Elem {
        let d = self.dwell_bins[k];
        Elem {
            kind: Kind::Dwell(k),
            lo: d.saturating_sub(self.slack_bins).max(1),
            hi: d + self.slack_bins,
        }
    }

    /// The template from step `k` on (a move into it first if `with_move`), long enough to cover
    /// `n` bins.
    pub(super) fn template(&self, first: Vec<Elem>, mut k: usize, n: usize) -> Vec<Elem> {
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
    pub(super) fn acquire_bins(&self) -> usize {
        (0..self.n_steps())
            .map(|k| self.dwell_bins[k] + self.slack_bins + self.move_into(k).1)
            .sum()
    }

    /// Bins after the anchor to hold before committing the dwell of step `k`.
    pub(super) fn track_bins(&self, k: usize) -> usize {
        let k1 = (k + 1) % self.n_steps();
        self.move_into(k).1
            + self.dwell_bins[k]
            + self.move_into(k1).1
            + self.dwell_bins[k1]
            + 2 * self.slack_bins
    }

    /// Smoothed bins of the record from absolute bin `from` to the end.
    pub(super) fn window(&self, rec: &Record, from: usize) -> Window {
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
    pub(super) fn move_penalty(&self, w: &Window) -> f64 {
        let sigma = w
            .lag_sigma(4 * self.half_bins + 1)
            .unwrap_or(0.0)
            .max(self.noise_floor(w));
        MOVE_PENALTY_SIGMA2 * sigma * sigma
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn window(y: &[f64]) -> Window {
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
}
