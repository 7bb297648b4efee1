//! The Allan-family deviations, computed from a phase record.
//!
//! With phase samples `x_0 … x_{n−1}` every `τ0`, averaging factor `m`, `τ = m·τ0`:
//!
//! | kind | estimator | terms |
//! |---|---|---|
//! | ADEV | `Σ (x_{i+2m} − 2x_{i+m} + x_i)² / (2τ²·K)`, i = 0, m, 2m, … | `⌊(n−1)/m⌋ − 1` |
//! | OADEV | same sum over every i | `n − 2m` |
//! | MDEV | `Σ_j (Σ_{i=j}^{j+m−1} (x_{i+2m} − 2x_{i+m} + x_i))² / (2m²τ²·K)` | `n − 3m + 1` |
//! | TDEV | `τ·MDEV/√3` (phase units) | as MDEV |
//! | HDEV | `Σ (x_{i+3m} − 3x_{i+2m} + 3x_{i+m} − x_i)² / (6τ²·K)`, i = 0, m, 2m, … | `⌊(n−1)/m⌋ − 2` |
//! | OHDEV | same sum over every i | `n − 3m` |
//! | TOTDEV | OADEV sum over i = 1 … n−2 of the record extended by reflection at both ends, `/(2τ²(n−2))` | `n − 2` |
//!
//! The sums run in blocks whose partial sums are combined with compensated summation (blocks
//! run in parallel with rayon on long records), so rounding does not grow with the length.
//!
//! # References
//! W. J. Riley, *Handbook of Frequency Stability Analysis*, NIST SP 1065 (2008), §5.2
//! (eqs. 7, 8, 10, 14, 17, 18, 25, 26; TOTVAR with reflection, eq. 25). IEEE Std 1139-2008.

use rayon::prelude::*;

use crate::phase::{NeumaierSum, PhaseRecord};

/// Which deviation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Non-overlapping Allan deviation.
    Adev,
    /// Overlapping Allan deviation (the IEEE 952 / 1431 default).
    Oadev,
    /// Modified Allan deviation.
    Mdev,
    /// Time deviation, τ·MDEV/√3, in phase units.
    Tdev,
    /// Non-overlapping Hadamard deviation.
    Hdev,
    /// Overlapping Hadamard deviation.
    Ohdev,
    /// Total deviation.
    Totdev,
}

impl Kind {
    /// All kinds, in the order of the docs.
    pub const ALL: [Kind; 7] = [
        Kind::Adev,
        Kind::Oadev,
        Kind::Mdev,
        Kind::Tdev,
        Kind::Hdev,
        Kind::Ohdev,
        Kind::Totdev,
    ];

    /// The lower-case name (`oadev`).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Adev => "adev",
            Kind::Oadev => "oadev",
            Kind::Mdev => "mdev",
            Kind::Tdev => "tdev",
            Kind::Hdev => "hdev",
            Kind::Ohdev => "ohdev",
            Kind::Totdev => "totdev",
        }
    }

    /// Order of the phase difference the statistic is built on (2 Allan, 3 Hadamard).
    pub fn difference_order(self) -> usize {
        match self {
            Kind::Hdev | Kind::Ohdev => 3,
            _ => 2,
        }
    }

    /// The largest averaging factor used for a record of `n` phase points, as Stable32 does:
    /// `⌊(n−1)/4⌋` for the overlapping and modified statistics, `m < (n−1)/5` for the
    /// non-overlapping ones, `⌊(n−1)/2⌋` for TOTDEV (checked against Stable32's all-tau tables of
    /// PHASE.DAT and Cs5071A). Returns 0 when no factor is usable.
    pub fn max_m(self, n: usize) -> usize {
        let span = n.saturating_sub(1);
        match self {
            Kind::Oadev | Kind::Mdev | Kind::Tdev | Kind::Ohdev => span / 4,
            Kind::Adev | Kind::Hdev => span.div_ceil(5).saturating_sub(1),
            Kind::Totdev => span / 2,
        }
    }
}

impl std::str::FromStr for Kind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Kind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!("unknown deviation {s:?} (adev, oadev, mdev, tdev, hdev, ohdev, totdev)")
            })
    }
}

/// One deviation value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DevPoint {
    /// Averaging factor.
    pub m: usize,
    /// Averaging time, s.
    pub tau_s: f64,
    /// Number of terms in the sum.
    pub n_terms: usize,
    /// The deviation (rate units; phase units for TDEV).
    pub deviation: f64,
}

/// Terms summed per block; blocks are the unit of parallel work and of compensated summation.
const BLOCK: usize = 1 << 15;
/// Below this many terms a statistic runs on one thread (rayon's overhead would dominate).
const PARALLEL_MIN_TERMS: usize = 1 << 18;

/// Sums `f(i)` over `i in 0..len`, block by block, blocks combined with Neumaier's sum.
fn block_sum(len: usize, f: impl Fn(std::ops::Range<usize>) -> f64 + Sync) -> f64 {
    let blocks = len.div_ceil(BLOCK);
    let block = |b: usize| f(b * BLOCK..((b + 1) * BLOCK).min(len));
    let mut total = NeumaierSum::new();
    if len >= PARALLEL_MIN_TERMS {
        let partial: Vec<f64> = (0..blocks).into_par_iter().map(block).collect();
        partial.into_iter().for_each(|p| total.add(p));
    } else {
        (0..blocks).for_each(|b| total.add(block(b)));
    }
    total.total()
}

/// Accumulators of the second-difference kernel: `ROWS` rows of `WIDTH`, 32 lanes that are
/// four AVX-512, eight AVX2 or sixteen SSE2 registers, enough independent chains to hide the
/// adder's latency on each.
const WIDTH: usize = 8;
const ROWS: usize = 4;
const LANES: usize = WIDTH * ROWS;

/// Σ ((c_i − 2b_i) + a_i)² over the common length of the three slices.
///
/// The body runs in [`LANES`] accumulators, then the tail, then a fixed pairwise reduction. Every
/// instruction set runs the same IEEE operations in the same order (no FMA, no reassociation), so
/// the sum is the same bits on every machine; the wider paths only do more lanes per
/// instruction. The OADEV passes spend nearly all their arithmetic here.
#[allow(unsafe_code)]
fn sum_sq_d2(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let len = a.len().min(b.len()).min(c.len());
    let body = len - len % LANES;
    let (ab, bb, cb) = (&a[..body], &b[..body], &c[..body]);
    let mut acc = [[0.0f64; WIDTH]; ROWS];
    #[cfg(target_arch = "x86_64")]
    let done = if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F, checked just above; that is the only requirement of a
        // `target_feature` function (its body is safe code). `dispatched_kernel_is_the_plain_
        // kernel` tests it against the plain build.
        unsafe { sum_sq_d2_body_avx512(ab, bb, cb, &mut acc) };
        true
    } else if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: as above, with AVX2 checked just above.
        unsafe { sum_sq_d2_body_avx2(ab, bb, cb, &mut acc) };
        true
    } else {
        false
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = false;
    if !done {
        sum_sq_d2_body(ab, bb, cb, &mut acc);
    }
    finish_sum_sq_d2(&a[body..len], &b[body..len], &c[body..len], acc)
}

/// [`sum_sq_d2`] without the instruction-set dispatch (the reference of its test).
#[cfg(test)]
fn sum_sq_d2_plain(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let len = a.len().min(b.len()).min(c.len());
    let body = len - len % LANES;
    let mut acc = [[0.0f64; WIDTH]; ROWS];
    sum_sq_d2_body(&a[..body], &b[..body], &c[..body], &mut acc);
    finish_sum_sq_d2(&a[body..len], &b[body..len], &c[body..len], acc)
}

/// The tail after the body, then the accumulators, pairwise in a fixed order.
fn finish_sum_sq_d2(a: &[f64], b: &[f64], c: &[f64], acc: [[f64; WIDTH]; ROWS]) -> f64 {
    let mut tail = 0.0;
    for ((a, b), c) in a.iter().zip(b).zip(c) {
        let d = (c - 2.0 * b) + a;
        tail += d * d;
    }
    let mut lanes = [0.0f64; LANES];
    for (j, row) in acc.iter().enumerate() {
        lanes[j * WIDTH..(j + 1) * WIDTH].copy_from_slice(row);
    }
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for k in 0..width {
            lanes[k] += lanes[k + width];
        }
    }
    lanes[0] + tail
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn sum_sq_d2_body_avx512(a: &[f64], b: &[f64], c: &[f64], acc: &mut [[f64; WIDTH]; ROWS]) {
    sum_sq_d2_body(a, b, c, acc);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sum_sq_d2_body_avx2(a: &[f64], b: &[f64], c: &[f64], acc: &mut [[f64; WIDTH]; ROWS]) {
    sum_sq_d2_body(a, b, c, acc);
}

/// The portable body: whole groups of [`LANES`] terms into the accumulators (the rows of `acc`
/// in memory let LLVM keep each row in one vector register of the widest enabled kind).
#[inline(always)]
fn sum_sq_d2_body(a: &[f64], b: &[f64], c: &[f64], acc: &mut [[f64; WIDTH]; ROWS]) {
    for ((a, b), c) in a
        .chunks_exact(LANES)
        .zip(b.chunks_exact(LANES))
        .zip(c.chunks_exact(LANES))
    {
        for (j, row) in acc.iter_mut().enumerate() {
            for (k, lane) in row.iter_mut().enumerate() {
                let i = j * WIDTH + k;
                let d = (c[i] - 2.0 * b[i]) + a[i];
                *lane += d * d;
            }
        }
    }
}

/// Σ (d_i − 3c_i + 3b_i − a_i)², as [`sum_sq_d2`] for third differences.
#[inline]
fn sum_sq_d3(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let n = a.len();
    let body = n - n % 4;
    for i in (0..body).step_by(4) {
        for (k, acc) in acc.iter_mut().enumerate() {
            let j = i + k;
            let v = d[j] - 3.0 * c[j] + 3.0 * b[j] - a[j];
            *acc += v * v;
        }
    }
    let mut tail = 0.0;
    for j in body..n {
        let v = d[j] - 3.0 * c[j] + 3.0 * b[j] - a[j];
        tail += v * v;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Σ over every i of the squared second difference at lag m (the OADEV sum), i = 0 … n−2m−1.
fn oadev_sum(x: &[f64], m: usize) -> f64 {
    let len = x.len() - 2 * m;
    block_sum(len, |r| {
        sum_sq_d2(
            &x[r.start..r.end],
            &x[r.start + m..r.end + m],
            &x[r.start + 2 * m..r.end + 2 * m],
        )
    })
}

/// Terms per block of the shared pass: every offset stream's block is 8 KiB, so a pass's
/// [`PASS_MAX_OFFSETS`] blocks (512 KiB) stay in a core's L2 cache while each factor reads three.
const PASS_BLOCK: usize = 1 << 10;
/// Terms per parallel chunk of the shared pass (a chunk runs its blocks in order on one thread).
const PASS_CHUNK: usize = 1 << 20;
/// Most distinct offsets (0, m and 2m of every factor) that one pass over the record reads.
pub const PASS_MAX_OFFSETS: usize = 64;

/// OADEV at many averaging factors in as few passes over the record as the offsets allow.
///
/// The term of factor m at i reads `x_i`, `x_(i+m)` and `x_(i+2m)`. One pass over i, in blocks,
/// serves a group of factors at once: each block reads the record at every distinct offset of
/// the group once and every factor sums its terms from those blocks while they are in cache. For
/// octave factors the offsets coincide (2m of factor m is m of factor 2m), so the 25 factors of
/// 10⁸ samples read 27 offset streams in one pass instead of 75 streams in 25; offsets within a
/// cache's reach of each other cost no extra memory traffic at all. Decade and log spacings share
/// fewer offsets; every set is cut into groups of at most [`PASS_MAX_OFFSETS`] offsets, one pass
/// each. Same values as [`deviation`] with `Kind::Oadev` to rounding (the same terms, summed in
/// other blocks, combined with compensated sums in a fixed order).
///
/// `progress` is called with the number of factors finished, as they finish.
pub fn oadev_many(
    record: &PhaseRecord,
    factors: &[usize],
    progress: &(dyn Fn(usize) + Sync),
) -> Vec<Option<DevPoint>> {
    let x = record.x();
    let n = x.len();
    if record.segment_count() > 1 {
        return factors
            .iter()
            .map(|&m| {
                let p = deviation(record, Kind::Oadev, m);
                progress(1);
                p
            })
            .collect();
    }
    let mut usable: Vec<usize> = factors
        .iter()
        .copied()
        .filter(|&m| m >= 1 && term_count(n, Kind::Oadev, m).is_some())
        .collect();
    usable.sort_unstable();
    usable.dedup();
    let mut sums = std::collections::HashMap::new();
    for group in offset_groups(&usable) {
        for (&m, sum) in group.iter().zip(oadev_pass(x, group)) {
            sums.insert(m, sum);
        }
        progress(group.len());
    }
    let unusable = factors.iter().filter(|m| !sums.contains_key(m)).count();
    if unusable > 0 {
        progress(unusable);
    }
    factors
        .iter()
        .map(|&m| {
            let &sum = sums.get(&m)?;
            Some(point(record, Kind::Oadev, m, sum, n - 2 * m, 2.0))
        })
        .collect()
}

/// Cuts increasing factors into consecutive groups of at most [`PASS_MAX_OFFSETS`] distinct
/// offsets (0, m, 2m of each).
fn offset_groups(factors: &[usize]) -> Vec<&[usize]> {
    let mut groups = Vec::new();
    let mut start = 0;
    let mut offsets = std::collections::BTreeSet::from([0usize]);
    for (i, &m) in factors.iter().enumerate() {
        let new = usize::from(!offsets.contains(&m)) + usize::from(!offsets.contains(&(2 * m)));
        if offsets.len() + new > PASS_MAX_OFFSETS && i > start {
            groups.push(&factors[start..i]);
            start = i;
            offsets = std::collections::BTreeSet::from([0usize]);
        }
        offsets.insert(m);
        offsets.insert(2 * m);
    }
    if start < factors.len() {
        groups.push(&factors[start..]);
    }
    groups
}

/// The OADEV sums of increasing factors `ms` (each with at least one term) in one blocked pass.
fn oadev_pass(x: &[f64], ms: &[usize]) -> Vec<f64> {
    let n = x.len();
    let Some(&smallest) = ms.first() else {
        return Vec::new();
    };
    let longest = n - 2 * smallest;
    let chunk = |c: usize| -> Vec<NeumaierSum> {
        let (start, end) = (c * PASS_CHUNK, ((c + 1) * PASS_CHUNK).min(longest));
        let mut sums = vec![NeumaierSum::new(); ms.len()];
        let mut s = start;
        while s < end {
            let e = (s + PASS_BLOCK).min(end);
            for (sum, &m) in sums.iter_mut().zip(ms) {
                let stop = e.min(n - 2 * m);
                if s >= stop {
                    // Increasing factors end earlier: no later one has a term here either.
                    break;
                }
                sum.add(sum_sq_d2(
                    &x[s..stop],
                    &x[s + m..stop + m],
                    &x[s + 2 * m..stop + 2 * m],
                ));
            }
            s = e;
        }
        sums
    };
    let chunks = longest.div_ceil(PASS_CHUNK);
    let parts: Vec<Vec<NeumaierSum>> = if longest >= PARALLEL_MIN_TERMS {
        (0..chunks).into_par_iter().map(chunk).collect()
    } else {
        (0..chunks).map(chunk).collect()
    };
    let mut totals = vec![NeumaierSum::new(); ms.len()];
    for part in &parts {
        for (t, p) in totals.iter_mut().zip(part) {
            t.add_sum(p);
        }
    }
    totals.iter().map(NeumaierSum::total).collect()
}

fn point(
    record: &PhaseRecord,
    kind: Kind,
    m: usize,
    sum: f64,
    n_terms: usize,
    scale: f64,
) -> DevPoint {
    let tau_s = m as f64 * record.tau0_s();
    let variance = sum / (scale * tau_s * tau_s * n_terms as f64);
    let mut deviation = variance.sqrt();
    if kind == Kind::Tdev {
        deviation *= tau_s / 3f64.sqrt();
    }
    DevPoint {
        m,
        tau_s,
        n_terms,
        deviation,
    }
}

/// Computes one deviation at averaging factor `m`; `None` when the record has no term for it.
///
/// A record with gaps ([`PhaseRecord::with_gaps`]) is gap-tolerant: the sums and term counts of
/// its stretches are pooled, so no term straddles a gap.
pub fn deviation(record: &PhaseRecord, kind: Kind, m: usize) -> Option<DevPoint> {
    if m == 0 {
        return None;
    }
    let mut total = NeumaierSum::new();
    let (mut n_terms, mut scale) = (0usize, 1.0);
    for seg in record.segments() {
        if let Some((s, t, sc)) = raw(&record.x()[seg], kind, m) {
            total.add(s);
            n_terms += t;
            scale = sc;
        }
    }
    (n_terms > 0).then(|| point(record, kind, m, total.total(), n_terms, scale))
}

/// The deviation of one contiguous stretch of phase (used by the noise identification).
pub(crate) fn deviation_of_slice(x: &[f64], tau0_s: f64, kind: Kind, m: usize) -> Option<f64> {
    let (sum, terms, scale) = raw(x, kind, m)?;
    let tau_s = m as f64 * tau0_s;
    let dev = (sum / (scale * tau_s * tau_s * terms as f64)).sqrt();
    Some(if kind == Kind::Tdev {
        dev * tau_s / 3f64.sqrt()
    } else {
        dev
    })
}

/// The number of terms of `kind` at `m` on a contiguous stretch of `n` phase points; `None` when
/// it has none (then [`deviation`] of such a stretch is `None` too). Costs nothing: the EDF of a
/// row asks which stretches take part without summing them again.
pub(crate) fn term_count(n: usize, kind: Kind, m: usize) -> Option<usize> {
    if m == 0 || n < 2 {
        return None;
    }
    let terms = match kind {
        Kind::Oadev => n.checked_sub(2 * m)?,
        Kind::Adev => ((n - 1) / m).checked_sub(1)?,
        Kind::Ohdev => n.checked_sub(3 * m)?,
        Kind::Hdev => ((n - 1) / m).checked_sub(2)?,
        Kind::Mdev | Kind::Tdev => (n + 1).checked_sub(3 * m)?,
        Kind::Totdev => {
            if n < 3 || 2 * m > n - 1 {
                return None;
            }
            n - 2
        }
    };
    (terms > 0).then_some(terms)
}

/// The sum of squared differences, the number of terms and the normalising factor of `kind` at
/// `m` on one contiguous stretch of phase; `None` when it has no term.
fn raw(x: &[f64], kind: Kind, m: usize) -> Option<(f64, usize, f64)> {
    let n = x.len();
    let terms = term_count(n, kind, m)?;
    Some(match kind {
        Kind::Oadev => (oadev_sum(x, m), terms, 2.0),
        Kind::Adev => {
            let sum = block_sum(terms, |r| {
                r.map(|k| {
                    let i = k * m;
                    let d = x[i + 2 * m] - 2.0 * x[i + m] + x[i];
                    d * d
                })
                .sum()
            });
            (sum, terms, 2.0)
        }
        Kind::Ohdev => {
            let sum = block_sum(terms, |r| {
                sum_sq_d3(
                    &x[r.start..r.end],
                    &x[r.start + m..r.end + m],
                    &x[r.start + 2 * m..r.end + 2 * m],
                    &x[r.start + 3 * m..r.end + 3 * m],
                )
            });
            (sum, terms, 6.0)
        }
        Kind::Hdev => {
            let sum = block_sum(terms, |r| {
                r.map(|k| {
                    let i = k * m;
                    let d = x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
                    d * d
                })
                .sum()
            });
            (sum, terms, 6.0)
        }
        Kind::Mdev | Kind::Tdev => (mdev_sum(x, m, terms), terms, 2.0 * (m * m) as f64),
        Kind::Totdev => (totdev_sum(x, m), terms, 2.0),
    })
}

/// The MDEV sum: a sliding window of m second differences, restarted exactly at every block.
fn mdev_sum(x: &[f64], m: usize, terms: usize) -> f64 {
    let d = |i: usize| x[i + 2 * m] - 2.0 * x[i + m] + x[i];
    // A block must be long against its start-up cost of m differences.
    let block = BLOCK.max(8 * m);
    let blocks = terms.div_ceil(block);
    let run = |b: usize| {
        let (start, end) = (b * block, ((b + 1) * block).min(terms));
        let mut s: f64 = (start..start + m).map(d).sum();
        let mut acc = s * s;
        for j in start + 1..end {
            s += d(j + m - 1) - d(j - 1);
            acc += s * s;
        }
        acc
    };
    let mut total = NeumaierSum::new();
    if terms >= PARALLEL_MIN_TERMS {
        let partial: Vec<f64> = (0..blocks).into_par_iter().map(run).collect();
        partial.into_iter().for_each(|p| total.add(p));
    } else {
        (0..blocks).for_each(|b| total.add(run(b)));
    }
    total.total()
}

/// The TOTVAR sum: the interior is the OADEV sum; the first and last m − 1 terms reach past the
/// ends, where the record is extended by reflection, `x*_{−j} = 2x_0 − x_j` and
/// `x*_{n−1+j} = 2x_{n−1} − x_{n−1−j}` (SP 1065 eq. 25).
fn totdev_sum(x: &[f64], m: usize) -> f64 {
    let n = x.len();
    let last = n - 1;
    let at = |k: isize| -> f64 {
        if k < 0 {
            2.0 * x[0] - x[k.unsigned_abs()]
        } else if k as usize > last {
            2.0 * x[last] - x[2 * last - k as usize]
        } else {
            x[k as usize]
        }
    };
    let mut total = NeumaierSum::new();
    total.add(oadev_sum(x, m));
    let mi = m as isize;
    for i in (1..m).chain(n - m..n - 1) {
        let i = i as isize;
        let d = at(i + mi) - 2.0 * at(i) + at(i - mi);
        total.add(d * d);
    }
    total.total()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straight from the definitions, one term at a time, for comparison.
    fn naive(x: &[f64], tau0: f64, kind: Kind, m: usize) -> f64 {
        let n = x.len();
        let tau = m as f64 * tau0;
        let d2 = |i: usize| x[i + 2 * m] - 2.0 * x[i + m] + x[i];
        let d3 = |i: usize| x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
        let mean = |v: Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
        match kind {
            Kind::Oadev => {
                (mean((0..n - 2 * m).map(|i| d2(i).powi(2)).collect()) / (2.0 * tau * tau)).sqrt()
            }
            Kind::Adev => (mean((0..n - 2 * m).step_by(m).map(|i| d2(i).powi(2)).collect())
                / (2.0 * tau * tau))
                .sqrt(),
            Kind::Ohdev => {
                (mean((0..n - 3 * m).map(|i| d3(i).powi(2)).collect()) / (6.0 * tau * tau)).sqrt()
            }
            Kind::Hdev => (mean((0..n - 3 * m).step_by(m).map(|i| d3(i).powi(2)).collect())
                / (6.0 * tau * tau))
                .sqrt(),
            Kind::Mdev => (mean(
                (0..=n - 3 * m)
                    .map(|j| (j..j + m).map(d2).sum::<f64>().powi(2))
                    .collect(),
            ) / (2.0 * (m * m) as f64 * tau * tau))
                .sqrt(),
            _ => unreachable!(),
        }
    }

    /// Independent arithmetic: direct summation in one loop agrees with the blocked kernels.
    const KERNEL_REL_TOL: f64 = 1e-12;

    #[test]
    fn kernels_match_the_definitions() {
        let x: Vec<f64> = (0..2000)
            .map(|i| ((i * 7919) % 1013) as f64 * 0.01 + (i as f64).sin())
            .collect();
        let rec = PhaseRecord::from_phase(x.clone(), 0.5).unwrap();
        for kind in [Kind::Oadev, Kind::Adev, Kind::Ohdev, Kind::Hdev, Kind::Mdev] {
            for m in [1, 2, 3, 7, 64, 333] {
                let got = deviation(&rec, kind, m).unwrap().deviation;
                let want = naive(&x, 0.5, kind, m);
                assert!(
                    ((got - want) / want).abs() < KERNEL_REL_TOL,
                    "{kind:?} m={m}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn counts_follow_stable32() {
        let rec =
            PhaseRecord::from_phase((0..1001).map(|i| (i as f64).cos()).collect(), 1.0).unwrap();
        let terms = |k, m| deviation(&rec, k, m).unwrap().n_terms;
        assert_eq!(terms(Kind::Adev, 2), 499);
        assert_eq!(terms(Kind::Oadev, 2), 997);
        assert_eq!(terms(Kind::Mdev, 128), 618);
        assert_eq!(terms(Kind::Hdev, 2), 498);
        assert_eq!(terms(Kind::Ohdev, 1), 998);
        assert_eq!(terms(Kind::Totdev, 64), 999);
        assert_eq!(Kind::Oadev.max_m(1001), 250);
        assert_eq!(Kind::Adev.max_m(1001), 199);
        assert_eq!(Kind::Totdev.max_m(1001), 500);
    }

    /// The shared pass sums the same terms in other blocks: agreement to rounding.
    const FUSED_REL_TOL: f64 = 1e-13;

    #[test]
    fn fused_oadev_matches_one_by_one() {
        let x: Vec<f64> = (0..300_000)
            .map(|i| ((i * 7919) % 1013) as f64 * 0.01 + (i as f64 * 0.001).sin())
            .collect();
        let rec = PhaseRecord::from_phase(x, 1.0).unwrap();
        let ms = [1, 3, 64, 1000, 1 << 15, (1 << 15) + 1, 70_000];
        for (m, got) in ms.iter().zip(oadev_many(&rec, &ms, &|_| {})) {
            let got = got.unwrap();
            let want = deviation(&rec, Kind::Oadev, *m).unwrap();
            assert_eq!(got.n_terms, want.n_terms);
            assert!(
                ((got.deviation - want.deviation) / want.deviation).abs() < FUSED_REL_TOL,
                "m={m}"
            );
        }
    }

    /// The instruction-set variants run the same operations in the same order as the plain
    /// kernel: the same bits, on every length (the body of 32 lanes and the tail).
    #[test]
    fn dispatched_kernel_is_the_plain_kernel() {
        let x: Vec<f64> = (0..5000)
            .map(|i| ((i * 7919) % 1013) as f64 * 0.01 + (i as f64 * 0.37).sin() * 1e3)
            .collect();
        for len in [0, 1, 31, 32, 33, 100, 1023, 1024, 4000] {
            let (a, b, c) = (&x[..len], &x[7..7 + len], &x[14..14 + len]);
            assert_eq!(
                sum_sq_d2(a, b, c).to_bits(),
                sum_sq_d2_plain(a, b, c).to_bits(),
                "len {len}"
            );
        }
        // Each build on its own, where the CPU has it (the dispatch above takes only the widest).
        #[cfg(target_arch = "x86_64")]
        #[allow(unsafe_code)]
        {
            let body = 4000 - 4000 % LANES;
            let (a, b, c) = (&x[..body], &x[7..7 + body], &x[14..14 + body]);
            let mut plain = [[0.0f64; WIDTH]; ROWS];
            sum_sq_d2_body(a, b, c, &mut plain);
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut acc = [[0.0f64; WIDTH]; ROWS];
                // SAFETY: AVX2 is checked just above.
                unsafe { sum_sq_d2_body_avx2(a, b, c, &mut acc) };
                assert_eq!(acc, plain);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                let mut acc = [[0.0f64; WIDTH]; ROWS];
                // SAFETY: AVX-512F is checked just above.
                unsafe { sum_sq_d2_body_avx512(a, b, c, &mut acc) };
                assert_eq!(acc, plain);
            }
        }
    }

    /// Groups hold at most `PASS_MAX_OFFSETS` offsets, cover every factor once, in order; octave
    /// factors of any record fit in one group.
    #[test]
    fn offset_groups_cover_the_factors() {
        let octave: Vec<usize> = (0..40).map(|k| 1usize << k).collect();
        assert_eq!(offset_groups(&octave).len(), 1);
        let all: Vec<usize> = (1..=500).collect();
        let groups = offset_groups(&all);
        assert!(groups.len() > 1);
        assert_eq!(groups.concat(), all);
        for g in &groups {
            let mut offsets: Vec<usize> = g.iter().flat_map(|&m| [m, 2 * m]).collect();
            offsets.push(0);
            offsets.sort_unstable();
            offsets.dedup();
            assert!(offsets.len() <= PASS_MAX_OFFSETS);
        }
        assert!(offset_groups(&[]).is_empty());
    }

    /// Pooling over stretches equals analysing the stretches apart and combining their sums
    /// (each stretch removes its own mean there: a linear phase ramp, invisible to every kind).
    #[test]
    fn gaps_pool_the_stretches() {
        let y: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1013) as f64 * 0.01 + (i as f64 * 0.1).sin())
            .collect();
        let gapped = PhaseRecord::from_rate(y.clone(), 1.0)
            .unwrap()
            .with_gaps(vec![400])
            .unwrap();
        let a = PhaseRecord::from_rate(y[..400].to_vec(), 1.0).unwrap();
        let b = PhaseRecord::from_rate(y[400..].to_vec(), 1.0).unwrap();
        for kind in Kind::ALL {
            for m in [1, 5, 33] {
                let g = deviation(&gapped, kind, m).unwrap();
                let (pa, pb) = (
                    deviation(&a, kind, m).unwrap(),
                    deviation(&b, kind, m).unwrap(),
                );
                assert_eq!(g.n_terms, pa.n_terms + pb.n_terms, "{kind:?} m={m}");
                let pooled = (pa.deviation.powi(2) * pa.n_terms as f64
                    + pb.deviation.powi(2) * pb.n_terms as f64)
                    / g.n_terms as f64;
                assert!(
                    (g.deviation.powi(2) / pooled - 1.0).abs() < 1e-9,
                    "{kind:?} m={m}"
                );
            }
        }
        // The shared pass falls back to the pooled one.
        let many = oadev_many(&gapped, &[1, 5], &|_| {});
        assert_eq!(
            many[1].unwrap().n_terms,
            deviation(&gapped, Kind::Oadev, 5).unwrap().n_terms
        );
    }

    #[test]
    fn too_large_m_is_none() {
        let rec = PhaseRecord::from_phase(vec![0.0, 1.0, 0.5, 2.0], 1.0).unwrap();
        assert!(deviation(&rec, Kind::Oadev, 2).is_none());
        assert!(deviation(&rec, Kind::Oadev, 0).is_none());
        assert!(deviation(&rec, Kind::Hdev, 2).is_none());
    }
}
