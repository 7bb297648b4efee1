//! Identification of the dominant power-law noise at one averaging time.
//!
//! The noise is named by α in `S_y(f) ∝ f^α`: +2 white PM, +1 flicker PM, 0 white FM, −1 flicker
//! FM, −2 random-walk FM (for a gyro: "PM" is angle noise, "FM" rate noise; white FM is angle
//! random walk, flicker FM bias instability, random-walk FM rate random walk), −3 and −4 for the
//! Hadamard family.
//!
//! - With at least [`ACF_MIN_POINTS`] points after decimation by m: the lag-1 autocorrelation
//!   method. The phase is decimated by m, a quadratic is removed, and the series is differenced
//!   (at least once) until the lag-1 autocorrelation r₁ gives δ = r₁/(1+r₁) < 0.25 (or the difference order reaches
//!   the statistic's own, 2 Allan / 3 Hadamard); then α = 2 − 2d − round(2δ).
//! - Otherwise, for the non-overlapping ADEV and HDEV, the B1 ratio (standard variance over Allan
//!   variance of the m-averages) against its theoretical values for each noise, and between
//!   white and flicker PM the R(n) ratio (modified over normal Allan variance); for the
//!   overlapping statistics the type found at the longest tau that the lag-1 method covers.
//!   Both reproduce the alpha columns of Stable32's Cs5071A tables beyond N/m = 30.
//!
//! # References
//! W. J. Riley, C. A. Greenhall, "Power law noise identification using the lag 1
//! autocorrelation", EFTF 2004. NIST SP 1065 §5.6 (B1 and R(n) ratios, Table 11).
//! D. A. Howe, R. L. Beard, C. A. Greenhall, W. J. Riley, "Enhancements to GPS operations and
//! clock evaluations using a total Hadamard deviation", IEEE UFFC 52 (2005).

use rayon::prelude::*;

use crate::deviation::{self, Kind};
use crate::phase::PhaseRecord;

/// Fewest decimated points for the lag-1 autocorrelation method (Riley & Greenhall 2004).
pub const ACF_MIN_POINTS: usize = 30;

/// Fewest differencings of the decimated phase before the lag-1 test may stop: 1, i.e. the test
/// starts on the m-averaged rate (what Stable32 does: on the Cs5071A record at m = 10⁴ the
/// decimated phase alone looks white and would be called white PM, Stable32 says white FM;
/// phase noise is still found, as δ = −1 and −½ of the differenced series give α = +2 and +1).
pub const ACF_MIN_DIFFERENCES: usize = 1;

/// How the noise type was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Lag-1 autocorrelation.
    Lag1Acf,
    /// B1 ratio (and R(n) between the two PM noises).
    B1,
    /// Lag-1 autocorrelation at the longest tau it covers, carried to longer taus.
    Lag1AcfLongestTau,
}

/// An identified noise type.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseId {
    /// α of `S_y(f) ∝ f^α`, an integer from +2 down to −2 (−4 for Hadamard).
    pub alpha: i32,
    /// How it was found.
    pub method: Method,
}

use serde::Serialize;

/// Identifies the noise at averaging factor `m` for the statistic `kind`; `None` when the
/// record is too short at this m for either method. A record with gaps is identified on its
/// longest stretch.
pub fn identify(record: &PhaseRecord, kind: Kind, m: usize) -> Option<NoiseId> {
    let d_max = kind.difference_order();
    let x = record.longest_segment();
    let points = x.len().div_ceil(m);
    if points >= ACF_MIN_POINTS {
        let alpha = lag1_acf_alpha(x, m, d_max);
        return Some(NoiseId {
            alpha,
            method: Method::Lag1Acf,
        });
    }
    if matches!(kind, Kind::Adev | Kind::Hdev) {
        return b1_alpha(x, record.tau0_s(), m, d_max).map(|alpha| NoiseId {
            alpha,
            method: Method::B1,
        });
    }
    // Overlapping statistics: keep the type found at the longest tau the lag-1 method still
    // covers (what Stable32's tables show); a B1 ratio of a handful of averages is too noisy
    // to overrule it, and the overlapping EDF leans on the type heavily.
    let m_last = x.len().div_ceil(ACF_MIN_POINTS).max(1);
    let m_last = (m_last..)
        .find(|&k| x.len().div_ceil(k) < ACF_MIN_POINTS)
        .map_or(m_last, |k| k - 1);
    (m_last >= 1 && x.len().div_ceil(m_last) >= ACF_MIN_POINTS).then(|| NoiseId {
        alpha: lag1_acf_alpha(x, m_last, d_max),
        method: Method::Lag1AcfLongestTau,
    })
}

/// Most decimated points the lag-1 statistic looks at (the first ones): its standard error is
/// then 1/√(2²⁰) ≈ 10⁻³, against decision steps of 0.25 in δ, and the cost of identifying the
/// noise at short tau on 10⁹ samples stays a fraction of the deviation's own. Records up to
/// 10⁶ points (every Stable32 reference) use all their points.
pub const ACF_MAX_POINTS: usize = 1 << 20;

/// Decimated points per parallel block of the lag-1 statistics.
const ACF_BLOCK: usize = 1 << 16;

/// Sums over one block of the differenced series: Σz, Σz², Σ z_k·z_(k+1) inside the block,
/// and its first and last values (to join the blocks).
#[derive(Clone, Copy)]
struct AcfSums {
    sum: f64,
    sum_sq: f64,
    lag1: f64,
    first: f64,
    last: f64,
}

/// The lag-1 autocorrelation method on the phase decimated by m.
///
/// The decimated points are gathered once (at most [`ACF_MAX_POINTS`], 8 MiB, whatever the
/// record's length), so the fit and the passes per difference order read them from cache instead
/// of striding through the record again; then one pass per difference order, in parallel blocks.
fn lag1_acf_alpha(x: &[f64], m: usize, d_max: usize) -> i32 {
    let k_len = x.len().div_ceil(m).min(ACF_MAX_POINTS);
    let points: Vec<f64> = (0..k_len).into_par_iter().map(|k| x[k * m]).collect();
    let trend = QuadraticFit::of(|k| points[k], k_len);
    let residual = |k: usize| points[k] - trend.at(k);
    let mut d = ACF_MIN_DIFFERENCES;
    loop {
        let len = k_len - d;
        // d-th difference with binomial weights (−1)^(d−j)·C(d, j), j = 0 … d.
        let mut weights = vec![0.0f64; d + 1];
        let mut c = 1.0f64;
        for (j, w) in weights.iter_mut().enumerate() {
            *w = if (d - j) % 2 == 0 { c } else { -c };
            c = c * (d - j) as f64 / (j + 1) as f64;
        }
        let block = |b: usize| -> AcfSums {
            let (start, end) = (b * ACF_BLOCK, ((b + 1) * ACF_BLOCK).min(len));
            // The last d + 1 residuals, oldest first (d ≤ 3).
            let mut window = [0.0f64; 4];
            for (j, w) in window.iter_mut().take(d).enumerate() {
                *w = residual(start + j);
            }
            let mut out = AcfSums {
                sum: 0.0,
                sum_sq: 0.0,
                lag1: 0.0,
                first: 0.0,
                last: 0.0,
            };
            for k in start..end {
                window[d] = residual(k + d);
                let z: f64 = weights.iter().zip(&window).map(|(w, r)| w * r).sum();
                window.copy_within(1..=d, 0);
                if k == start {
                    out.first = z;
                } else {
                    out.lag1 += out.last * z;
                }
                out.sum += z;
                out.sum_sq += z * z;
                out.last = z;
            }
            out
        };
        let blocks: Vec<AcfSums> = (0..len.div_ceil(ACF_BLOCK))
            .into_par_iter()
            .map(block)
            .collect();
        let (mut sum, mut sum_sq, mut lag1) = (0.0, 0.0, 0.0);
        for (i, b) in blocks.iter().enumerate() {
            sum += b.sum;
            sum_sq += b.sum_sq;
            lag1 += b.lag1;
            if i > 0 {
                lag1 += blocks[i - 1].last * b.first;
            }
        }
        let n = len as f64;
        let mean = sum / n;
        let (first, last) = (blocks[0].first, blocks[blocks.len() - 1].last);
        // Σ(z_k − μ)(z_(k+1) − μ) and Σ(z_k − μ)² from the raw sums.
        let num = lag1 - mean * (2.0 * sum - first - last) + (n - 1.0) * mean * mean;
        let den = sum_sq - n * mean * mean;
        let r1 = if den > 0.0 { num / den } else { 0.0 };
        let delta = r1 / (1.0 + r1);
        if delta < 0.25 || d >= d_max {
            let alpha = 2 - 2 * d as i32 - (2.0 * delta).round_ties_even() as i32;
            return alpha.clamp(lowest_alpha(d_max), 2);
        }
        d += 1;
    }
}

/// The most negative α a statistic of difference order `d` converges for (α + 2d > 1).
pub fn lowest_alpha(d: usize) -> i32 {
    2 - 2 * d as i32
}

/// Least-squares quadratic in k over k = 0 … len−1 (on t ∈ [−1, 1] for conditioning).
struct QuadraticFit {
    c: [f64; 3],
    scale: f64,
}

impl QuadraticFit {
    fn of(v: impl Fn(usize) -> f64 + Sync, len: usize) -> Self {
        let scale = if len > 1 { 2.0 / (len - 1) as f64 } else { 0.0 };
        let sums = |range: std::ops::Range<usize>| {
            let mut acc = [0.0f64; 8];
            for k in range {
                let t = k as f64 * scale - 1.0;
                let (t2, y) = (t * t, v(k));
                acc[0] += 1.0;
                acc[1] += t;
                acc[2] += t2;
                acc[3] += t2 * t;
                acc[4] += t2 * t2;
                acc[5] += y;
                acc[6] += y * t;
                acc[7] += y * t2;
            }
            acc
        };
        let total = (0..len.div_ceil(ACF_BLOCK))
            .into_par_iter()
            .map(|b| sums(b * ACF_BLOCK..((b + 1) * ACF_BLOCK).min(len)))
            .reduce(|| [0.0; 8], |a, b| std::array::from_fn(|i| a[i] + b[i]));
        let s = [total[0], total[1], total[2], total[3], total[4]];
        let r = [total[5], total[6], total[7]];
        let a = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
        let c = solve3(a, r).unwrap_or([r[0] / s[0].max(1.0), 0.0, 0.0]);
        Self { c, scale }
    }

    fn at(&self, k: usize) -> f64 {
        let t = k as f64 * self.scale - 1.0;
        self.c[0] + t * (self.c[1] + t * self.c[2])
    }
}

/// Solves a 3×3 system by Cramer's rule; `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if d.abs() < f64::MIN_POSITIVE || !d.is_finite() {
        return None;
    }
    let mut out = [0.0; 3];
    for (col, o) in out.iter_mut().enumerate() {
        let mut m = a;
        for row in 0..3 {
            m[row][col] = b[row];
        }
        *o = det(m) / d;
    }
    Some(out)
}

/// Theoretical B1 for `n` averages and τ exponent μ of the Allan variance (SP 1065 eq. 73).
fn b1_theory(n: f64, mu: i32) -> f64 {
    match mu {
        2 => n * (n + 1.0) / 6.0,
        1 => n / 2.0,
        0 => n * n.ln() / (2.0 * (n - 1.0) * std::f64::consts::LN_2),
        -1 => 1.0,
        -2 => (n * n - 1.0) / (1.5 * n * (n - 1.0)),
        _ => {
            let mu = mu as f64;
            n * (1.0 - n.powf(mu)) / (2.0 * (n - 1.0) * (1.0 - 2f64.powf(mu)))
        }
    }
}

/// The B1 / R(n) method.
fn b1_alpha(x: &[f64], tau0_s: f64, m: usize, d_max: usize) -> Option<i32> {
    let tau = m as f64 * tau0_s;
    let count = (x.len() - 1) / m;
    if count < 2 {
        return None;
    }
    let avg = |k: usize| (x[(k + 1) * m] - x[k * m]) / tau;
    let mean = (0..count).map(avg).sum::<f64>() / count as f64;
    let var = (0..count).map(|k| (avg(k) - mean).powi(2)).sum::<f64>() / (count - 1) as f64;
    let avar = (0..count - 1)
        .map(|k| (avg(k + 1) - avg(k)).powi(2))
        .sum::<f64>()
        / (2.0 * (count - 1) as f64);
    if avar <= 0.0 {
        return None;
    }
    let b1 = var / avar;
    let n = count as f64;
    // μ of the Allan variance for each α: α = −μ − 1 for FM noises, μ = −2 for both PM noises.
    let mus: Vec<i32> = (-2..=(2 * d_max as i32 - 3)).collect();
    let theory: Vec<f64> = mus.iter().map(|&mu| b1_theory(n, mu)).collect();
    let mut mu = *mus.last()?;
    for (i, pair) in theory.windows(2).enumerate() {
        if b1 < (pair[0] * pair[1]).sqrt() {
            mu = mus[i];
            break;
        }
    }
    if mu != -2 {
        return Some(-mu - 1);
    }
    // White or flicker PM: R(n) = MVAR/AVAR, 1/m for white PM and the flicker-PM value with the
    // measurement bandwidth f_h = 1/(2τ0) (SP 1065 §5.6.2).
    let mvar = deviation::deviation_of_slice(x, tau0_s, Kind::Mdev, m)?.powi(2);
    let rn = mvar / (avar.max(f64::MIN_POSITIVE));
    let pi2 = std::f64::consts::PI.powi(2);
    let rn_white = 1.0 / m as f64;
    let rn_flicker = (3.0 * (256.0f64 / 27.0).ln() / (8.0 * pi2))
        / ((1.038 + 3.0 * (std::f64::consts::PI * m as f64).ln()) / (4.0 * pi2));
    Some(if rn < (rn_white * rn_flicker).sqrt() {
        2
    } else {
        1
    })
}

/// The name of a power-law noise type α, and beside it what it is for a gyro (IEEE Std 952): the
/// label of the `noise` column of `gyrocompass allan`.
pub fn noise_label(alpha: Option<i32>) -> &'static str {
    match alpha {
        Some(2) => "white PM (quantization / angle white noise)",
        Some(1) => "flicker PM (flicker angle noise)",
        Some(0) => "white FM (ARW: angle random walk)",
        Some(-1) => "flicker FM (bias instability)",
        Some(-2) => "RW FM (RRW: rate random walk)",
        Some(-3) => "flicker walk FM (rate ramp slope)",
        Some(-4) => "RR FM (random run, above rate ramp)",
        _ => "-",
    }
}

/// Widest ratio between a tau and its neighbours that take part in the smoothing of
/// [`smoothed_alphas`]: one octave either side.
pub const SMOOTHING_TAU_RATIO: f64 = 2.0;

/// The noise type per tau, smoothed so that the label does not jump between neighbouring taus:
/// the median of the identified α over the taus within a factor [`SMOOTHING_TAU_RATIO`] of this
/// one (itself included; taus without an α left out), the lower (redder) of the two middle values
/// for an even count. A single odd row among agreeing neighbours takes their type; a run of two or
/// more octaves of one type is kept; a tau with at most one neighbour in its window keeps its own
/// α (two values are no majority). The raw α stays what Stable32's tables are compared with.
///
/// `taus_s` and `alphas` are the rows in increasing tau; a length mismatch gives the raw values.
pub fn smoothed_alphas(taus_s: &[f64], alphas: &[Option<i32>]) -> Vec<Option<i32>> {
    if taus_s.len() != alphas.len() {
        return alphas.to_vec();
    }
    taus_s
        .iter()
        .zip(alphas)
        .map(|(&tau, own)| {
            own.as_ref()?;
            let mut window: Vec<i32> = taus_s
                .iter()
                .zip(alphas)
                .filter(|(t, _)| {
                    **t >= tau / SMOOTHING_TAU_RATIO && **t <= tau * SMOOTHING_TAU_RATIO
                })
                .filter_map(|(_, a)| *a)
                .collect();
            if window.len() <= 2 {
                return *own;
            }
            window.sort_unstable();
            window.get((window.len() - 1) / 2).copied()
        })
        .collect()
}

#[cfg(test)]
mod tests {

    #[test]
    fn smoothing_removes_isolated_jumps_and_keeps_runs() {
        let taus: Vec<f64> = (0..10).map(|k| 2f64.powi(k)).collect();
        let a = |v: &[i32]| v.iter().map(|&x| Some(x)).collect::<Vec<_>>();
        // One odd row between agreeing neighbours takes their type.
        assert_eq!(
            smoothed_alphas(&taus, &a(&[0, 0, 0, -1, 0, 0, -2, -2, -2, -2])),
            a(&[0, 0, 0, 0, 0, 0, -2, -2, -2, -2])
        );
        // A monotonic change of type stays where it is.
        let steps = a(&[2, 2, 0, 0, 0, -1, -1, -2, -2, -2]);
        assert_eq!(smoothed_alphas(&taus, &steps), steps);
        // The first and last rows have one neighbour: they keep their own type.
        let ends = a(&[2, 0, 0, 0, 0, 0, 0, 0, 0, -2]);
        assert_eq!(smoothed_alphas(&taus, &ends), ends);
        // Constant types are unchanged; taus without a type stay without.
        let mut gaps = a(&[0; 10]);
        gaps[4] = None;
        assert_eq!(smoothed_alphas(&taus, &gaps), gaps);
    }

    #[test]
    fn smoothing_on_dense_taus_does_not_alternate() {
        // All-tau sets: 0 and -1 alternating row by row settle on one type.
        let taus: Vec<f64> = (1..=40).map(f64::from).collect();
        let raw: Vec<Option<i32>> = (0..40).map(|k| Some(-(k % 2))).collect();
        let smooth = smoothed_alphas(&taus, &raw);
        let changes = smooth.windows(2).filter(|w| w[0] != w[1]).count();
        assert!(changes <= 2, "{smooth:?}");
    }

    #[test]
    fn labels_name_the_gyro_noise_beside_the_power_law() {
        assert_eq!(noise_label(Some(0)), "white FM (ARW: angle random walk)");
        assert_eq!(noise_label(Some(-1)), "flicker FM (bias instability)");
        assert_eq!(noise_label(Some(-2)), "RW FM (RRW: rate random walk)");
        assert!(noise_label(Some(2)).contains("quantization"));
        assert!(noise_label(Some(-3)).contains("rate ramp"));
        assert_eq!(noise_label(None), "-");
    }
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    fn noise(seed: u64, n: usize) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| StandardNormal.sample(&mut rng)).collect()
    }

    #[test]
    fn white_and_random_walk_are_told_apart() {
        let white = PhaseRecord::from_phase(noise(1, 4000), 1.0).unwrap();
        assert_eq!(identify(&white, Kind::Oadev, 1).unwrap().alpha, 2);
        let wfm = PhaseRecord::from_rate(noise(2, 4000), 1.0).unwrap();
        assert_eq!(identify(&wfm, Kind::Oadev, 4).unwrap().alpha, 0);
        let mut y = noise(3, 4000);
        for i in 1..y.len() {
            y[i] += y[i - 1];
        }
        let rwfm = PhaseRecord::from_rate(y, 1.0).unwrap();
        assert_eq!(identify(&rwfm, Kind::Oadev, 2).unwrap().alpha, -2);
    }

    #[test]
    fn short_records_fall_back_to_b1() {
        let wfm = PhaseRecord::from_rate(noise(4, 3000), 1.0).unwrap();
        let id = identify(&wfm, Kind::Adev, 150).unwrap();
        assert_eq!(id.method, Method::B1);
        assert!((-1..=1).contains(&id.alpha), "{id:?}");
        let white = PhaseRecord::from_phase(noise(5, 3000), 1.0).unwrap();
        assert_eq!(identify(&white, Kind::Adev, 150).unwrap().alpha, 2);
    }

    #[test]
    fn quadratic_fit_is_exact_on_a_quadratic() {
        let f = QuadraticFit::of(|k| 3.0 - 0.5 * k as f64 + 0.01 * (k * k) as f64, 100);
        for k in [0, 17, 99] {
            let want = 3.0 - 0.5 * k as f64 + 0.01 * (k * k) as f64;
            assert!((f.at(k) - want).abs() < 1e-9);
        }
    }
}
