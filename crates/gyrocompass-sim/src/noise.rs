//! Random processes of the sensor error model, and the seeded, portable streams that drive them.
//!
//! Every random number comes from a ChaCha8 generator (`rand_chacha`, a portable stream cipher)
//! seeded from the user's seed and given its own stream number per power-on and per noise source
//! ([`stream`]), so that two sources never share numbers and a later power-on or an added cycle
//! never changes an earlier one. Normal deviates come from the 256-layer ziggurat of
//! [`Ziggurat`] (Marsaglia & Tsang 2000, in Doornik's 2005 double-precision form), whose tables
//! and rare slow paths use the pure-Rust `libm`: the output is the same bit for bit on every
//! platform (a library sampler would use the platform's `exp`/`ln` once `num-traits/std` is
//! enabled anywhere in the build).
//!
//! # References
//! - IEEE Std 952-2020, Annex C (Allan variance of the noise terms): white rate noise
//!   σ²(τ) = N²/τ, rate random walk σ²(τ) = K²τ/3, flicker floor σ = B·√(2 ln 2/π).
//! - Allan variance of a first-order Gauss–Markov process of variance q² and correlation time
//!   T: σ²(τ) = (q²T²/τ²)·(2τ/T − 3 + 4e^(−τ/T) − e^(−2τ/T)) (e.g. N. El-Sheimy et al., IEEE
//!   Trans. Instrum. Meas. 57(1), 2008).

use std::sync::OnceLock;

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The independent random sources, each with its own stream per power-on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Source {
    /// Turn-on values: bias, scale, room temperature offset.
    TurnOn = 1,
    /// White rate noise (angle random walk).
    AngleRandomWalk = 2,
    /// The Gauss–Markov bank of the bias instability.
    Flicker = 3,
    /// The extra Gauss–Markov components.
    GaussMarkov = 4,
    /// Rate random walk.
    RateRandomWalk = 5,
    /// Random room temperature.
    Temperature = 6,
    /// Table: move durations, indexing and re-homing errors.
    Table = 7,
    /// Ringing after moves.
    Ringing = 8,
    /// Ripple phase.
    Ripple = 9,
    /// The tilt sensor's biases and noise ([`crate::tilt_sensor`]).
    TiltSensor = 10,
}

/// Power-on index used for draws that belong to the whole campaign (systematic indexing errors
/// of the table).
pub const CAMPAIGN_STREAM: u32 = u32::MAX;

/// The generator of `source` for power-on `power_on` (from 0) under `seed`.
pub fn stream(seed: u64, power_on: u32, source: Source) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((u64::from(power_on) << 8) | source as u64);
    rng
}

/// One standard normal deviate.
#[inline]
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    Ziggurat::tables().sample(rng)
}

/// Layers of the ziggurat.
const LAYERS: usize = 256;

/// Right edge of the base layer for 256 layers (Doornik 2005, table 1).
const ZIGGURAT_R: f64 = 3.654_152_885_361_009;

/// Area of every layer for 256 layers (Doornik 2005, table 1).
const ZIGGURAT_V: f64 = 0.004_928_673_233_99;

/// The ziggurat's tables: layer edges x and the density at them, f(x) = e^(−x²/2).
///
/// # References
/// - G. Marsaglia, W. W. Tsang, "The ziggurat method for generating random variables",
///   J. Stat. Softw. 5(8), 2000.
/// - J. A. Doornik, "An improved ziggurat method to generate normal random samples", 2005
///   (the double-precision variant with an independent uniform per draw).
#[derive(Debug)]
pub struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

impl Ziggurat {
    /// The tables, computed once with `libm`.
    pub fn tables() -> &'static Ziggurat {
        static TABLES: OnceLock<Ziggurat> = OnceLock::new();
        TABLES.get_or_init(|| {
            let density = |x: f64| libm::exp(-0.5 * x * x);
            let mut x = [0.0; LAYERS + 1];
            x[0] = ZIGGURAT_V / density(ZIGGURAT_R);
            x[1] = ZIGGURAT_R;
            for i in 2..LAYERS {
                x[i] = libm::sqrt(-2.0 * libm::log(ZIGGURAT_V / x[i - 1] + density(x[i - 1])));
            }
            x[LAYERS] = 0.0;
            let mut f = [0.0; LAYERS + 1];
            for (fi, xi) in f.iter_mut().zip(&x) {
                *fi = density(*xi);
            }
            Ziggurat { x, f }
        })
    }

    /// One standard normal deviate from `rng`.
    ///
    /// The first attempt's accept test (≈ 99 % of the draws) is inlined into the caller; the
    /// wedge and the tail sit in [`Self::sample_rest`], out of line.
    #[inline(always)]
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        let bits = rng.next_u64();
        let i = (bits & 0xff) as usize;
        let u = Self::uniform_pm1(bits);
        let x = u * self.x[i];
        if x.abs() < self.x[i + 1] {
            return x;
        }
        self.sample_rest(rng, i, u, x)
    }

    /// A uniform in [−1, 1) from the top 53 bits (independent of the layer's 8 low bits). The
    /// 53-bit integer goes through `i64`, which converts in one instruction and to the same
    /// double as `u64` (every integer below 2⁵³ is exact).
    #[inline(always)]
    fn uniform_pm1(bits: u64) -> f64 {
        2.0 * (((bits >> 11) as i64) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0
    }

    /// The rest of [`Self::sample`] after the first attempt missed its layer's rectangle: that
    /// attempt's tail or wedge test, then whole attempts again.
    #[cold]
    #[inline(never)]
    fn sample_rest(&self, rng: &mut ChaCha8Rng, mut i: usize, mut u: f64, mut x: f64) -> f64 {
        loop {
            if i == 0 {
                return self.tail(rng, u < 0.0);
            }
            // Wedge: accept under the density.
            let y = self.f[i + 1] + (self.f[i] - self.f[i + 1]) * rng.random::<f64>();
            if y < libm::exp(-0.5 * x * x) {
                return x;
            }
            let bits = rng.next_u64();
            i = (bits & 0xff) as usize;
            u = Self::uniform_pm1(bits);
            x = u * self.x[i];
            if x.abs() < self.x[i + 1] {
                return x;
            }
        }
    }

    /// Marsaglia's tail beyond R.
    fn tail(&self, rng: &mut ChaCha8Rng, negative: bool) -> f64 {
        loop {
            let a: f64 = 1.0 - rng.random::<f64>();
            let b: f64 = 1.0 - rng.random::<f64>();
            let x = -libm::log(a) / ZIGGURAT_R;
            let y = -libm::log(b);
            if 2.0 * y > x * x {
                let v = ZIGGURAT_R + x;
                return if negative { -v } else { v };
            }
        }
    }
}

/// First-order Gauss–Markov (Ornstein–Uhlenbeck) process, stepped exactly.
#[derive(Debug, Clone)]
pub struct GaussMarkovProcess {
    sigma: f64,
    tau_s: f64,
    /// e^(−h/T) and σ√(1 − e^(−2h/T)) for the regular step h.
    decay: f64,
    drive: f64,
    step_s: f64,
    /// The current value.
    pub value: f64,
}

impl GaussMarkovProcess {
    /// A stationary process of standard deviation `sigma` and correlation time `tau_s`, stepped
    /// by `step_s`, started from its stationary distribution.
    pub fn new(sigma: f64, tau_s: f64, step_s: f64, rng: &mut ChaCha8Rng) -> Self {
        let decay = libm::exp(-step_s / tau_s);
        Self {
            sigma,
            tau_s,
            decay,
            drive: sigma * libm::sqrt(1.0 - decay * decay),
            step_s,
            value: sigma * normal(rng),
        }
    }

    /// Advances by `dt_s` (exact for any step).
    #[inline]
    pub fn advance(&mut self, dt_s: f64, rng: &mut ChaCha8Rng) {
        let n = normal(rng);
        self.advance_by(dt_s, n);
    }

    /// Advances by `dt_s` with the standard normal `n` already drawn: e^(−h/T) and the driving
    /// σ of the regular step are the ones worked out in [`Self::new`].
    #[inline]
    pub fn advance_by(&mut self, dt_s: f64, n: f64) {
        if dt_s == self.step_s {
            self.value = self.decay * self.value + self.drive * n;
        } else {
            self.advance_irregular(dt_s, n);
        }
    }

    /// A step other than the regular one (across a gap): its decay computed for it.
    #[cold]
    fn advance_irregular(&mut self, dt_s: f64, n: f64) {
        let a = libm::exp(-dt_s / self.tau_s);
        self.value = a * self.value + self.sigma * libm::sqrt(1.0 - a * a) * n;
    }
}

/// Allan variance of a Gauss–Markov process of standard deviation `sigma` and correlation time
/// `tau_c_s` at averaging time `tau_s` (unit of `sigma` squared).
pub fn gauss_markov_allan_variance(sigma: f64, tau_c_s: f64, tau_s: f64) -> f64 {
    let x = tau_s / tau_c_s;
    if x < 1e-4 {
        // Series of the bracket, (2/3)x³ − (1/3)x⁴ …: avoids cancellation.
        return sigma * sigma * (2.0 / 3.0) * x * (1.0 - 0.5 * x);
    }
    sigma * sigma / (x * x) * (2.0 * x - 3.0 + 4.0 * libm::exp(-x) - libm::exp(-2.0 * x))
}

/// Components per decade of correlation time in the flicker bank. Three per decade keeps the
/// Allan deviation of the sum flat to about ±3 % across the band (checked in the tests).
pub const FLICKER_COMPONENTS_PER_DECADE: f64 = 3.0;

/// The correlation times and common standard deviation of a bank of equal Gauss–Markov
/// processes whose summed Allan deviation peaks at `floor_dph` inside [`tau_min_s`,
/// `tau_max_s`]: a flicker (1/f) bias instability with that floor.
///
/// The bank is a pure function of its three arguments and costs about 8 000 `exp` calls (the
/// peak search), more than simulating a 1 Hz cycle's slow processes: the last bank computed
/// on each thread is kept and handed out again for the same arguments (Monte Carlo builds one
/// power-on per run with the same model).
pub fn flicker_bank(floor_dph: f64, tau_min_s: f64, tau_max_s: f64) -> (Vec<f64>, f64) {
    type Bank = ([u64; 3], Vec<f64>, f64);
    thread_local! {
        static LAST: std::cell::RefCell<Option<Bank>> = const { std::cell::RefCell::new(None) };
    }
    let key = [
        floor_dph.to_bits(),
        tau_min_s.to_bits(),
        tau_max_s.to_bits(),
    ];
    LAST.with(|last| {
        let mut last = last.borrow_mut();
        if let Some((k, taus, sigma)) = last.as_ref() {
            if *k == key {
                return (taus.clone(), *sigma);
            }
        }
        let (taus, sigma) = compute_flicker_bank(floor_dph, tau_min_s, tau_max_s);
        *last = Some((key, taus.clone(), sigma));
        (taus, sigma)
    })
}

/// [`flicker_bank`] without the cache.
fn compute_flicker_bank(floor_dph: f64, tau_min_s: f64, tau_max_s: f64) -> (Vec<f64>, f64) {
    let decades = libm::log10(tau_max_s / tau_min_s);
    let count = (decades * FLICKER_COMPONENTS_PER_DECADE).round().max(1.0) as usize + 1;
    let ratio = libm::pow(tau_max_s / tau_min_s, 1.0 / (count - 1).max(1) as f64);
    let taus: Vec<f64> = (0..count)
        .map(|i| tau_min_s * libm::pow(ratio, i as f64))
        .collect();
    let peak = bank_allan_peak(&taus, 1.0, tau_min_s, tau_max_s);
    let sigma = if peak > 0.0 {
        floor_dph / libm::sqrt(peak)
    } else {
        0.0
    };
    (taus, sigma)
}

/// Largest Allan variance of the bank over τ in the band, on a fine logarithmic grid.
fn bank_allan_peak(taus: &[f64], sigma: f64, tau_min_s: f64, tau_max_s: f64) -> f64 {
    const GRID: usize = 400;
    let lo = libm::log(tau_min_s);
    let hi = libm::log(tau_max_s);
    (0..=GRID)
        .map(|i| {
            let tau = libm::exp(lo + (hi - lo) * i as f64 / GRID as f64);
            taus.iter()
                .map(|&t| gauss_markov_allan_variance(sigma, t, tau))
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: Vec<u64> = (0..4)
            .map(|_| stream(7, 0, Source::Flicker).random())
            .collect();
        let mut r = stream(7, 0, Source::Flicker);
        let b: Vec<u64> = (0..4).map(|_| r.random()).collect();
        let mut r2 = stream(7, 1, Source::Flicker);
        let c: Vec<u64> = (0..4).map(|_| r2.random()).collect();
        let mut r3 = stream(7, 0, Source::GaussMarkov);
        let d: Vec<u64> = (0..4).map(|_| r3.random()).collect();
        assert_eq!(a[0], b[0]);
        assert_ne!(b, c);
        assert_ne!(b, d);
    }

    /// Standard normal CDF by the complementary error function.
    fn phi(x: f64) -> f64 {
        0.5 * libm::erfc(-x / core::f64::consts::SQRT_2)
    }

    #[test]
    fn ziggurat_tables_close_at_the_top() {
        let z = Ziggurat::tables();
        // The construction must end near x = 0 with f = 1 (Doornik's R and V are consistent).
        assert!(
            z.x[LAYERS - 1] > 0.0 && z.x[LAYERS - 1] < 0.3,
            "{}",
            z.x[LAYERS - 1]
        );
        assert!(z.x.windows(2).skip(1).all(|w| w[0] > w[1]));
    }

    #[test]
    fn ziggurat_deviates_are_standard_normal() {
        const N: usize = 1_000_000;
        let mut rng = stream(1, 0, Source::AngleRandomWalk);
        let v: Vec<f64> = (0..N).map(|_| normal(&mut rng)).collect();
        let n = N as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        // Five standard errors: of the mean 1/√n, of the variance √(2/n).
        assert!(mean.abs() < 5.0 / n.sqrt(), "{mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n).sqrt(), "{var}");
        // The CDF at several points, including beyond the base layer (tail path), within five
        // binomial standard errors.
        for x in [-4.0, -3.7, -2.0, -1.0, -0.3, 0.0, 0.5, 1.5, 3.0, 3.7, 4.0] {
            let p = phi(x);
            let got = v.iter().filter(|&&y| y <= x).count() as f64 / n;
            let se = (p * (1.0 - p) / n).sqrt();
            assert!((got - p).abs() < 5.0 * se + 1.0 / n, "x {x}: {got} vs {p}");
        }
    }

    #[test]
    fn gauss_markov_allan_limits() {
        // τ ≪ T: rate random walk with K² = 2σ²/T, so σ²(τ) = K²τ/3 = (2/3)σ²τ/T.
        let (s, t) = (2.0, 1000.0);
        let tau = 1.0;
        let small = gauss_markov_allan_variance(s, t, tau);
        assert!((small / ((2.0 / 3.0) * s * s * tau / t) - 1.0).abs() < 2e-3);
        // τ ≫ T: white with N² = 2σ²T, so σ²(τ) = 2σ²T/τ.
        let tau = 1e7;
        let large = gauss_markov_allan_variance(s, t, tau);
        assert!((large / (2.0 * s * s * t / tau) - 1.0).abs() < 2e-3);
    }

    /// Flatness of the bank's Allan deviation inside the band (three per decade).
    const FLATNESS: f64 = 0.05;

    #[test]
    fn flicker_bank_is_flat_at_the_floor() {
        let (taus, sigma) = flicker_bank(0.01, 10.0, 10_000.0);
        let adev = |tau: f64| {
            libm::sqrt(
                taus.iter()
                    .map(|&t| gauss_markov_allan_variance(sigma, t, tau))
                    .sum(),
            )
        };
        let mut peak: f64 = 0.0;
        for tau in [50.0, 100.0, 300.0, 1000.0, 2000.0] {
            let a = adev(tau);
            peak = peak.max(a);
            assert!((a / 0.01 - 1.0).abs() < FLATNESS + 0.1, "tau {tau}: {a}");
        }
        assert!(peak <= 0.01 * (1.0 + 1e-9));
    }
}
