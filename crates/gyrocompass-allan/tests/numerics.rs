//! Numerics: a 1000 °/h bias costs no accuracy, and the invariances of the statistics hold.
//!
//! The reference for OADEV is computed here independently, from the rate samples, in
//! double-double arithmetic (Dekker/Knuth error-free sums, ~32 digits): prefix sums of the rates
//! P_k, and the m-average differences P_(i+2m) − 2P_(i+m) + P_i, whose squares are summed with
//! Neumaier's compensation. 10⁶ samples in debug builds; 10⁸ in release (see `slow_tests`).

use gyrocompass_allan::{deviation, Kind, PhaseRecord};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The bound: OADEV on a record with a 1000 °/h bias within 1e-12 of an extended-
/// precision reference.
const OADEV_REL_TOL: f64 = 1e-12;

/// A double-double number hi + lo.
#[derive(Clone, Copy, Default)]
struct Dd {
    hi: f64,
    lo: f64,
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

impl Dd {
    fn add(self, o: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, o.hi);
        let (t, f) = two_sum(self.lo, o.lo);
        let (s, e) = two_sum(s, e + t);
        let (hi, lo) = two_sum(s, e + f);
        Dd { hi, lo }
    }
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
    fn twice(self) -> Dd {
        Dd {
            hi: 2.0 * self.hi,
            lo: 2.0 * self.lo,
        }
    }
}

fn rates(seed: u64, n: usize, bias_dph: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| bias_dph + Distribution::<f64>::sample(&StandardNormal, &mut rng))
        .collect()
}

/// OADEV at m from the rates, in double-double.
fn reference_oadev(y: &[f64], m: usize) -> f64 {
    let mut prefix = Vec::with_capacity(y.len() + 1);
    let mut acc = Dd::default();
    prefix.push(acc);
    for &v in y {
        acc = acc.add(Dd { hi: v, lo: 0.0 });
        prefix.push(acc);
    }
    let n = prefix.len();
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    for i in 0..n - 2 * m {
        let d = prefix[i + 2 * m]
            .add(prefix[i + m].twice().neg())
            .add(prefix[i]);
        let d = d.hi + d.lo;
        let sq = d * d;
        let t = sum + sq;
        comp += if sum.abs() >= sq.abs() {
            (sum - t) + sq
        } else {
            (sq - t) + sum
        };
        sum = t;
    }
    let tau = m as f64;
    ((sum + comp) / (2.0 * tau * tau * (n - 2 * m) as f64)).sqrt()
}

fn check_accuracy(n: usize, factors: &[usize]) {
    let y = rates(7, n, 1000.0);
    let record = PhaseRecord::from_rate(y.clone(), 1.0).unwrap();
    for &m in factors {
        let got = deviation(&record, Kind::Oadev, m).unwrap().deviation;
        let want = reference_oadev(&y, m);
        let rel = ((got - want) / want).abs();
        assert!(
            rel < OADEV_REL_TOL,
            "n={n} m={m}: {got:e} vs {want:e} (rel {rel:e})"
        );
    }
}

#[test]
fn a_large_bias_costs_no_accuracy() {
    check_accuracy(1_000_000, &[1, 2, 16, 256, 4096, 65536, 249_999]);
}

#[test]
fn a_large_bias_costs_no_accuracy_on_1e8_samples() {
    if !slow_tests() {
        eprintln!("1e8-sample accuracy test skipped: set GYROCOMPASS_SLOW_TESTS=1");
        return;
    }
    check_accuracy(100_000_000, &[1, 64, 1 << 14, 1 << 22]);
}

/// Invariances hold to rounding: a few ulps of the values involved over a few thousand terms.
const INVARIANCE_REL_TOL: f64 = 1e-9;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A constant rate (bias) changes no statistic; scaling the rate scales every deviation;
    /// reversing the record in time leaves the symmetric (overlapping) ones unchanged.
    #[test]
    fn invariances(seed in 0u64..1000, bias in -1e4f64..1e4, scale in 1e-3f64..1e3, m in 1usize..50) {
        let y = rates(seed, 600, 0.0);
        let base = PhaseRecord::from_rate(y.clone(), 0.5).unwrap();
        let biased = PhaseRecord::from_rate(y.iter().map(|v| v + bias).collect(), 0.5).unwrap();
        let scaled = PhaseRecord::from_rate(y.iter().map(|v| v * scale).collect(), 0.5).unwrap();
        let reversed = PhaseRecord::from_rate(y.iter().rev().copied().collect(), 0.5).unwrap();
        for kind in Kind::ALL {
            let Some(d0) = deviation(&base, kind, m) else { continue };
            let d0 = d0.deviation;
            let db = deviation(&biased, kind, m).unwrap().deviation;
            let ds = deviation(&scaled, kind, m).unwrap().deviation;
            prop_assert!(((db - d0) / d0).abs() < INVARIANCE_REL_TOL, "{kind:?} bias");
            prop_assert!(((ds - scale * d0) / (scale * d0)).abs() < INVARIANCE_REL_TOL, "{kind:?} scale");
            if matches!(kind, Kind::Oadev | Kind::Mdev | Kind::Tdev | Kind::Ohdev | Kind::Totdev) {
                let dr = deviation(&reversed, kind, m).unwrap().deviation;
                prop_assert!(((dr - d0) / d0).abs() < INVARIANCE_REL_TOL, "{kind:?} reversal");
            }
        }
    }
}

/// The long checks run in release builds (the README's `cargo test --workspace --release`) and
/// in debug builds only with `GYROCOMPASS_SLOW_TESTS=1`; `GYROCOMPASS_QUICK_TESTS=1` skips them.
fn slow_tests() -> bool {
    if std::env::var_os("GYROCOMPASS_QUICK_TESTS").is_some() {
        return false;
    }
    !cfg!(debug_assertions) || std::env::var_os("GYROCOMPASS_SLOW_TESTS").is_some()
}
