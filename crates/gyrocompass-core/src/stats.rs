//! Streaming statistics: compensated sums, mean and standard deviation (Welford), and angle
//! statistics that are correct across the 0°/360° wrap.

use crate::math;

/// The factor that turns a median absolute deviation into the standard deviation of a normal
/// distribution: 1/Φ⁻¹(3/4) = 1.482 602 218 505 602.
///
/// # References
/// P. J. Rousseeuw and C. Croux, "Alternatives to the median absolute deviation", JASA 88
/// (1993), 1273–1283.
pub const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// The median of `values` (the mean of the two middle values for an even count), reordering
/// them in place without allocating; `None` for an empty slice. Values are ordered by
/// [`f64::total_cmp`], so a NaN sorts to an end instead of panicking.
pub fn median(values: &mut [f64]) -> Option<f64> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mid = n / 2;
    let (lower, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    let m = *m;
    if n % 2 == 1 {
        return Some(m);
    }
    // The largest of the lower half is the other middle value.
    let below = max_in_total_order(lower).unwrap_or(m);
    Some((below + m) / 2.0)
}

/// The largest of `values` in [`f64::total_cmp`]'s order, `None` for an empty slice: the value
/// of `max_by(f64::total_cmp)`, from the integer keys that order compares, kept in independent
/// lanes that the compiler vectorizes (a single running maximum chains every value to the
/// last). Equal keys are equal bits, so the largest is one number whatever the order.
fn max_in_total_order(values: &[f64]) -> Option<f64> {
    const LANES: usize = 8;
    // `total_cmp`'s key: negative values' magnitude bits flipped, then a signed comparison.
    let key = |x: f64| {
        let bits = x.to_bits() as i64;
        bits ^ (((bits >> 63) as u64) >> 1) as i64
    };
    let first = key(*values.first()?);
    let mut lanes = [first; LANES];
    let mut chunks = values.chunks_exact(LANES);
    for chunk in &mut chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            *lane = (*lane).max(key(x));
        }
    }
    let tail = chunks.remainder().iter().map(|&x| key(x));
    let largest = lanes.into_iter().chain(tail).max().unwrap_or(first);
    // The key's transform is its own inverse (it keeps the sign bit).
    Some(f64::from_bits(
        (largest ^ (((largest >> 63) as u64) >> 1) as i64) as u64,
    ))
}

/// The upper median of `values` (the value at index n/2 in order: an element, never a mean),
/// reordering them in place; `None` for an empty slice. This is the median of sampling
/// intervals: an interval that occurs, so that a logger's grid is recovered exactly.
pub fn upper_median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// A Neumaier (improved Kahan–Babuška) compensated sum: the error does not grow with the number
/// of terms, so a month of 1 kHz samples with a 1000 °/h bias sums to the last digit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CompensatedSum {
    sum: f64,
    compensation: f64,
}

impl CompensatedSum {
    /// An empty sum.
    pub const fn new() -> Self {
        Self {
            sum: 0.0,
            compensation: 0.0,
        }
    }

    /// Adds a term.
    ///
    /// The rounding error of `sum + x` comes from Knuth's branch-free TwoSum. It is exact, so it
    /// is the same number as Neumaier's `(big − t) + small` after comparing magnitudes, without
    /// the data-dependent branch (it sits in every dwell reduction's inner loops).
    #[inline]
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        let x_part = t - self.sum;
        let sum_part = t - x_part;
        self.compensation += (self.sum - sum_part) + (x - x_part);
        self.sum = t;
    }

    /// The compensated total.
    #[inline]
    pub fn total(&self) -> f64 {
        self.sum + self.compensation
    }
}

/// Mean and sample standard deviation in one pass (Welford's algorithm).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunningStats {
    n: u64,
    mean: f64,
    m2: f64,
}

impl RunningStats {
    /// No values yet.
    pub const fn new() -> Self {
        Self {
            n: 0,
            mean: 0.0,
            m2: 0.0,
        }
    }

    /// Adds a value.
    #[inline]
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let delta = x - self.mean;
        self.mean += delta / self.n as f64;
        self.m2 += delta * (x - self.mean);
    }

    /// Number of values.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The mean, `None` without values.
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// The sample standard deviation (divisor n − 1), `None` with fewer than two values.
    pub fn std(&self) -> Option<f64> {
        (self.n > 1).then(|| math::sqrt(self.m2 / (self.n - 1) as f64))
    }
}

/// Mean and spread of angles (radians) that may straddle 0/2π, e.g. azimuths near north.
///
/// Each angle is unwrapped to within ±π of the first one before it enters a [`RunningStats`], so
/// for spreads well below π this equals the circular mean and the linear standard deviation about
/// it, and it streams.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AngleStats {
    reference: Option<f64>,
    deviations: RunningStats,
}

impl AngleStats {
    /// No angles yet.
    pub const fn new() -> Self {
        Self {
            reference: None,
            deviations: RunningStats::new(),
        }
    }

    /// Adds an angle in radians.
    pub fn push(&mut self, angle_rad: f64) {
        let reference = *self.reference.get_or_insert(angle_rad);
        self.deviations.push(math::wrap_pi(angle_rad - reference));
    }

    /// Number of angles.
    pub fn count(&self) -> u64 {
        self.deviations.count()
    }

    /// Mean angle in [0, 2π).
    pub fn mean_rad(&self) -> Option<f64> {
        let reference = self.reference?;
        self.deviations
            .mean()
            .map(|d| math::wrap_two_pi(reference + d))
    }

    /// Sample standard deviation in radians.
    pub fn std_rad(&self) -> Option<f64> {
        self.deviations.std()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_even_and_empty_slices() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0]), Some(3.0));
        assert_eq!(median(&mut [5.0, 1.0, 3.0]), Some(3.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(upper_median(&mut []), None);
        assert_eq!(upper_median(&mut [4.0, 1.0, 3.0, 2.0]), Some(3.0));
        assert_eq!(upper_median(&mut [0.5, 0.5, 0.7]), Some(0.5));
        // A NaN is ordered, not a panic.
        assert!(median(&mut [f64::NAN, 1.0, 2.0]).is_some());
        assert!((MAD_TO_SIGMA - 1.0 / 0.674_489_750_196_081_7).abs() < 1e-12);
    }
    use crate::units::{deg_to_rad, rad_to_deg};

    proptest::proptest! {
        /// The lane-wise maximum is `max_by(f64::total_cmp)` bit for bit: signed zeros, NaNs of
        /// both signs, infinities, subnormals, ties, any length.
        #[test]
        fn max_in_total_order_is_max_by_total_cmp(
            values in proptest::collection::vec(
                proptest::prop_oneof![
                    proptest::num::f64::ANY,
                    proptest::sample::select(vec![
                        0.0, -0.0, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY,
                        f64::MIN_POSITIVE / 4.0, -f64::MIN_POSITIVE / 4.0, 1.0, -1.0,
                    ]),
                ],
                0..100,
            ),
        ) {
            let want = values.iter().copied().max_by(f64::total_cmp).map(f64::to_bits);
            proptest::prop_assert_eq!(max_in_total_order(&values).map(f64::to_bits), want);
        }
    }

    #[test]
    fn running_stats_match_two_pass() {
        let xs = [
            892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0,
        ];
        let mut s = RunningStats::new();
        xs.iter().for_each(|&x| s.push(x));
        let mean = xs.iter().sum::<f64>() / 9.0;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / 8.0;
        assert!((s.mean().unwrap() - mean).abs() < 1e-12);
        assert!((s.std().unwrap() - var.sqrt()).abs() < 1e-12);
        assert_eq!(RunningStats::new().std(), None);
    }

    /// TwoSum's error term is Neumaier's: the same bits, step by step, on terms that cancel,
    /// grow and mix magnitudes from 1e-20 to 1e20 (and signed zeros).
    #[test]
    fn two_sum_is_neumaier_bit_for_bit() {
        let neumaier = |s: &mut (f64, f64), x: f64| {
            let t = s.0 + x;
            if s.0.abs() >= x.abs() {
                s.1 += (s.0 - t) + x;
            } else {
                s.1 += (x - t) + s.0;
            }
            s.0 = t;
        };
        let mut a = CompensatedSum::new();
        let mut b = (0.0, 0.0);
        let mut terms = [0.0, -0.0, 1e-300, -1e-300].to_vec();
        for i in 0..20_000u32 {
            let v = math::sin(f64::from(i) * 0.7) * 10f64.powi((i % 41) as i32 - 20) + 1e3;
            terms.push(v);
            terms.push(-v * 0.999);
            terms.push(-0.0);
        }
        for x in terms {
            a.add(x);
            neumaier(&mut b, x);
            assert_eq!(
                (a.sum.to_bits(), a.compensation.to_bits()),
                (b.0.to_bits(), b.1.to_bits())
            );
        }
    }

    #[test]
    fn compensated_sum_keeps_small_terms() {
        let mut s = CompensatedSum::new();
        s.add(1e16);
        for _ in 0..1000 {
            s.add(1.0);
        }
        s.add(-1e16);
        assert_eq!(s.total(), 1000.0);
    }

    #[test]
    fn angle_mean_across_north() {
        let mut a = AngleStats::new();
        for deg in [359.0, 1.0, 358.0, 2.0] {
            a.push(deg_to_rad(deg));
        }
        let mean = rad_to_deg(a.mean_rad().unwrap());
        assert!(mean.abs() < 1e-9 || (mean - 360.0).abs() < 1e-9, "{mean}");
        let std = rad_to_deg(a.std_rad().unwrap());
        // Deviations -1, 1, -2, 2 → sample std sqrt(10/3).
        assert!((std - (10.0f64 / 3.0).sqrt()).abs() < 1e-9);
    }
}
