//! The signal model's building blocks that do not depend on the table's timeline: the fast
//! output ripple in closed form, the quantizer, and the slow random processes (bias
//! instability, Gauss–Markov terms, rate random walk, temperature), stepped every
//! [`SLOW_STEP_S`] and interpolated. [`crate::engine`] combines them with the Earth rate and the
//! table's poses along [`crate::timeline`].

use rand_chacha::ChaCha8Rng;

use crate::model::{Model, RippleShape};
use crate::noise::{self, stream, GaussMarkovProcess, Source, Ziggurat};

/// Step of the slow processes (bias instability, Gauss–Markov, random walk, temperature), s.
pub const SLOW_STEP_S: f64 = 1.0;

/// The fast output ripple with its constants worked out once.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ripple {
    pub(crate) amplitude_dph: f64,
    pub(crate) period_s: f64,
    pub(crate) inv_period: f64,
    pub(crate) shape: RippleShape,
    pub(crate) phase_rad: f64,
}

impl Ripple {
    /// ∫₀ᵗ ripple: a triangle for the square wave, a cosine for the sine.
    #[inline]
    pub(crate) fn antiderivative(&self, t: f64) -> f64 {
        let p = self.period_s;
        match self.shape {
            RippleShape::Square => {
                let u = t - p * exact_floor(t * self.inv_period);
                self.amplitude_dph * if u < 0.5 * p { u } else { p - u }
            }
            RippleShape::Sine => {
                let w = core::f64::consts::TAU * self.inv_period;
                -self.amplitude_dph / w * libm::cos(w * t + self.phase_rad)
            }
        }
    }
}

/// 2⁵²: every double of at least this magnitude is a whole number.
const WHOLE_FROM: f64 = 4_503_599_627_370_496.0;

/// Correctly rounded IEEE operations: the same on every platform (unlike the transcendental
/// functions, which go through `libm`).
///
/// `f64::round` and `f64::floor` are calls into the compiler's runtime on the x86-64 baseline
/// (no SSE4.1 `roundsd`), three to four per output row. These give the same doubles, signed
/// zeros included, from a truncating conversion: for |x| < 2⁵², t = trunc(x) is exact and so is
/// x − t (Sterbenz), and t ± 1 is exact; larger values, infinities and NaN are returned as they
/// are, as `round` and `floor` return them.
#[inline]
pub(crate) fn exact_round(x: f64) -> f64 {
    if x.abs() < WHOLE_FROM {
        let t = x as i64 as f64;
        let f = x - t;
        // Selects rather than branches: the fraction of a noisy value is as likely to be above
        // ½ as below, and a mispredicted branch costs more than the whole rounding.
        let up = if f >= 0.5 { 1.0 } else { 0.0 };
        let down = if f <= -0.5 { 1.0 } else { 0.0 };
        // A zero result keeps the sign of x, as `round(-0.3)` = −0.
        (t + up - down).copysign(x)
    } else {
        x
    }
}

#[inline]
pub(crate) fn exact_floor(x: f64) -> f64 {
    if x.abs() < WHOLE_FROM {
        let t = x as i64 as f64;
        let down = if x < t { 1.0 } else { 0.0 };
        // Only 0 ≤ x < 1 and x = −0 give 0: `floor(-0.0)` = −0.
        (t - down).copysign(x)
    } else {
        x
    }
}

#[inline]
pub(crate) fn exact_sqrt(x: f64) -> f64 {
    x.sqrt()
}

/// [`quantize`] with its step's inverse worked out once.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Quantizer {
    None,
    /// Round to n/inv (1/step whole).
    Inverse(f64),
    /// Round to n·step.
    Step(f64),
}

impl Quantizer {
    pub(crate) fn new(step: f64) -> Self {
        if step <= 0.0 {
            return Quantizer::None;
        }
        let inv = 1.0 / step;
        let inv_round = exact_round(inv);
        if (inv - inv_round).abs() < 1e-9 * inv {
            Quantizer::Inverse(inv_round)
        } else {
            Quantizer::Step(step)
        }
    }

    #[inline]
    pub(crate) fn apply(self, x: f64) -> f64 {
        match self {
            Quantizer::None => x,
            Quantizer::Inverse(inv) => exact_round(x * inv) / inv,
            Quantizer::Step(step) => exact_round(x / step) * step,
        }
    }
}

/// Rounds `x` to a multiple of `step` (no rounding for 0). When 1/step is a whole number the
/// result is computed as n/(1/step), the double nearest the decimal, so that it prints short.
pub fn quantize(x: f64, step: f64) -> f64 {
    Quantizer::new(step).apply(x)
}

/// Most knots of a power-on whose temperature terms [`KnotMemo`] keeps: 4.5 h of 1 s knots
/// (393 kB), several times a Monte Carlo cycle; later knots are computed as they come.
const MEMO_KNOTS: usize = 1 << 14;

/// The deterministic temperature terms at the slow knots of the last power-on on this thread —
/// the daily term A·cos(2π(t/3600 − peak)/24) and the warm-up W·(1 − e^(−(t − t₀)/τ)) at each
/// knot time t — so that the next power-on with the same temperature model and start, whose
/// knots fall at the same times, takes them instead of two `libm` calls per knot. Monte Carlo
/// simulates one power-on per run with the same model, start and knot times (the slow grid
/// does not depend on the table's random timeline), so every run after a thread's first
/// finds them all. A knot is taken only if its time has the same bits as the one stored at
/// its place: the values are those the calls give, bit for bit.
#[derive(Debug, Default)]
struct KnotMemo {
    /// The bits of the daily amplitude and peak, the warm-up amplitude and time constant, and
    /// the power-on's start.
    key: [u64; 5],
    /// Knot time's bits, daily term, warm-up term, in the order the knots came.
    knots: Vec<(u64, f64, f64)>,
}

thread_local! {
    static LAST_KNOTS: std::cell::RefCell<KnotMemo> =
        std::cell::RefCell::new(KnotMemo::default());
}

impl KnotMemo {
    /// The thread's memo for `tm` and `start_s` (emptied when it was another's).
    fn take(tm: &crate::model::TemperatureModel, start_s: f64) -> Self {
        let key = [
            tm.daily_amplitude_c.to_bits(),
            tm.daily_peak_h.to_bits(),
            tm.warmup_c.to_bits(),
            tm.warmup_tau_s.to_bits(),
            start_s.to_bits(),
        ];
        let mut memo = LAST_KNOTS
            .try_with(|m| std::mem::take(&mut *m.borrow_mut()))
            .unwrap_or_default();
        if memo.key != key {
            memo.key = key;
            memo.knots.clear();
        }
        memo
    }

    /// The daily and warm-up terms of knot number `index` at `t_s`: the stored ones when that
    /// knot came at the same time, else `compute`'s (stored in its place, the later ones
    /// dropped).
    #[inline]
    fn terms(
        &mut self,
        index: usize,
        t_s: f64,
        compute: impl FnOnce() -> (f64, f64),
    ) -> (f64, f64) {
        let bits = t_s.to_bits();
        if let Some(&(b, daily, warmup)) = self.knots.get(index) {
            if b == bits {
                return (daily, warmup);
            }
        }
        let (daily, warmup) = compute();
        if index < MEMO_KNOTS && index <= self.knots.len() {
            self.knots.truncate(index);
            self.knots.push((bits, daily, warmup));
        }
        (daily, warmup)
    }
}

/// The slow random processes, stepped every [`SLOW_STEP_S`] and interpolated linearly.
pub(crate) struct Slow {
    model_temperature: crate::model::TemperatureModel,
    start_s: f64,
    offset_c: f64,
    h: f64,
    t0: f64,
    t1: f64,
    v0: [f64; 2],
    v1: [f64; 2],
    /// 1/(t1 − t0), or 0 when the knots coincide.
    inv_span: f64,
    bank: Vec<GaussMarkovProcess>,
    extra: Vec<GaussMarkovProcess>,
    rrw_per_rt_s: f64,
    rrw: f64,
    temp: GaussMarkovProcess,
    flicker_rng: ChaCha8Rng,
    gm_rng: ChaCha8Rng,
    rrw_rng: ChaCha8Rng,
    temp_rng: ChaCha8Rng,
    zig: &'static Ziggurat,
    /// The temperature terms of the knots ([`KnotMemo`]) and the number of the next knot.
    memo: KnotMemo,
    knot: usize,
}

impl Drop for Slow {
    fn drop(&mut self) {
        let memo = std::mem::take(&mut self.memo);
        // During the thread's own teardown the memo is simply dropped.
        let _ = LAST_KNOTS.try_with(|m| *m.borrow_mut() = memo);
    }
}

impl Slow {
    pub(crate) fn new(model: &Model, seed: u64, index: u32, start_s: f64, offset_c: f64) -> Self {
        let s = &model.sensor;
        let h = SLOW_STEP_S.max(1.0 / model.output.rate_hz);
        let mut flicker_rng = stream(seed, index, Source::Flicker);
        let mut gm_rng = stream(seed, index, Source::GaussMarkov);
        let mut temp_rng = stream(seed, index, Source::Temperature);
        let bank = if s.bias_instability_dph > 0.0 {
            let (taus, sigma) = noise::flicker_bank(
                s.bias_instability_dph,
                s.flicker_tau_min_s,
                s.flicker_tau_max_s,
            );
            taus.iter()
                .map(|&tau| GaussMarkovProcess::new(sigma, tau, h, &mut flicker_rng))
                .collect()
        } else {
            Vec::new()
        };
        let extra = s
            .gauss_markov
            .iter()
            .map(|gm| GaussMarkovProcess::new(gm.sigma_dph, gm.tau_s, h, &mut gm_rng))
            .collect();
        let tm = &model.temperature;
        let temp = GaussMarkovProcess::new(tm.random_sigma_c, tm.random_tau_s, h, &mut temp_rng);
        let mut slow = Self {
            model_temperature: tm.clone(),
            start_s,
            offset_c,
            h,
            t0: start_s,
            t1: start_s,
            v0: [0.0; 2],
            v1: [0.0; 2],
            inv_span: 0.0,
            bank,
            extra,
            rrw_per_rt_s: s.rrw_dph_per_rt_h / 60.0,
            rrw: 0.0,
            temp,
            flicker_rng,
            gm_rng,
            rrw_rng: stream(seed, index, Source::RateRandomWalk),
            temp_rng,
            zig: Ziggurat::tables(),
            memo: KnotMemo::take(tm, start_s),
            knot: 0,
        };
        slow.v1 = slow.current(start_s);
        slow.v0 = slow.v1;
        slow
    }

    /// The processes' values at knot time `t_s` (the next knot).
    fn current(&mut self, t_s: f64) -> [f64; 2] {
        let bias = self.bank.iter().map(|g| g.value).sum::<f64>()
            + self.extra.iter().map(|g| g.value).sum::<f64>()
            + self.rrw;
        let tm = &self.model_temperature;
        let start_s = self.start_s;
        let (daily, warmup) = self.memo.terms(self.knot, t_s, || {
            let day_phase = core::f64::consts::TAU * (t_s / 3600.0 - tm.daily_peak_h) / 24.0;
            (
                tm.daily_amplitude_c * libm::cos(day_phase),
                tm.warmup_c * (1.0 - libm::exp(-(t_s - start_s) / tm.warmup_tau_s)),
            )
        });
        self.knot += 1;
        // Summed in the order of the model's formula: mean, offset, daily, warm-up, random.
        let temperature = tm.mean_c + self.offset_c + daily + warmup + self.temp.value;
        [bias, temperature]
    }

    /// One step of every slow process; each draws its normals from its own stream in the same
    /// order as always (the bank's terms in turn), with the ziggurat's fast path inlined.
    fn step(&mut self, dt_s: f64) {
        let z = self.zig;
        for g in &mut self.bank {
            g.advance_by(dt_s, z.sample(&mut self.flicker_rng));
        }
        for g in &mut self.extra {
            g.advance_by(dt_s, z.sample(&mut self.gm_rng));
        }
        if self.rrw_per_rt_s > 0.0 {
            self.rrw += self.rrw_per_rt_s * exact_sqrt(dt_s) * z.sample(&mut self.rrw_rng);
        }
        self.temp.advance_by(dt_s, z.sample(&mut self.temp_rng));
    }

    #[inline]
    pub(crate) fn value(&mut self, t_s: f64) -> [f64; 2] {
        while t_s > self.t1 {
            let dt = if t_s - self.t1 > 2.0 * self.h {
                t_s - self.t1
            } else {
                self.h
            };
            self.t0 = self.t1;
            self.v0 = self.v1;
            self.t1 += dt;
            self.step(dt);
            self.v1 = self.current(self.t1);
            self.inv_span = 1.0 / dt;
        }
        let w = if self.inv_span > 0.0 {
            (t_s - self.t0) * self.inv_span
        } else {
            1.0
        };
        [
            self.v0[0] + w * (self.v1[0] - self.v0[0]),
            self.v0[1] + w * (self.v1[1] - self.v0[1]),
        ]
    }
}

/// Doubles of every magnitude from 10⁻¹⁰ to 10²⁹ and both signs, and quarter-integer ties, by
/// a fixed linear congruential walk (two per step): inputs for the tests of the exact rounding
/// and of the CSV formatting.
#[cfg(test)]
pub(crate) fn awkward_doubles(steps: usize) -> Vec<f64> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut values = Vec::with_capacity(2 * steps);
    for _ in 0..steps {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let m = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        values.push(m * 10f64.powi(((state >> 3) % 40) as i32 - 10));
        values.push(((state % 4_000_001) as f64 - 2e6) * 0.25);
    }
    values
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_round_and_floor_are_the_std_functions() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.499_999_999_999_999_94,
            -0.499_999_999_999_999_94,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_497.0,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        values.extend(awkward_doubles(100_000));
        for x in values {
            assert_eq!(exact_round(x).to_bits(), x.round().to_bits(), "round {x:e}");
            assert_eq!(exact_floor(x).to_bits(), x.floor().to_bits(), "floor {x:e}");
        }
        assert!(exact_round(f64::NAN).is_nan() && exact_floor(f64::NAN).is_nan());
    }

    /// The slow values at `times` of a power-on of `model` starting at `start_s`.
    fn slow_values(model: &Model, start_s: f64, times: &[f64]) -> Vec<[u64; 2]> {
        let mut slow = Slow::new(model, 5, 0, start_s, 0.25);
        times
            .iter()
            .map(|&t| slow.value(t).map(f64::to_bits))
            .collect()
    }

    #[test]
    fn the_knot_memo_gives_the_bits_of_the_calls() {
        let model = crate::preset::cvg43_paper();
        // At 1 Hz after the warm-up gap (one irregular step), as a Monte Carlo cycle runs.
        let times: Vec<f64> = (0..3000).map(|k| 1800.5 + f64::from(k)).collect();
        // Knots at other times: a gap after 1000 rows, then rows at 2 Hz, past the memo's end.
        let shifted: Vec<f64> = times[..1000]
            .iter()
            .copied()
            .chain((0..40_000).map(|k| 4000.25 + 0.5 * f64::from(k)))
            .collect();
        // On fresh threads the memo is empty: every term comes from `libm`.
        let fresh = |start_s: f64, t: Vec<f64>| {
            let model = model.clone();
            std::thread::spawn(move || slow_values(&model, start_s, &t))
                .join()
                .unwrap()
        };
        let (plain, plain_shifted) = (fresh(0.0, times.clone()), fresh(0.0, shifted.clone()));
        let plain_other_start = fresh(7.0, times.clone());
        let mut warm = model.clone();
        warm.temperature.warmup_tau_s *= 2.0;
        let plain_other_model = std::thread::spawn({
            let (warm, times) = (warm.clone(), times.clone());
            move || slow_values(&warm, 0.0, &times)
        })
        .join()
        .unwrap();
        // On one thread, one power-on after another: each finds the previous one's knots.
        std::thread::spawn(move || {
            assert_eq!(slow_values(&model, 0.0, &times), plain);
            let stored = LAST_KNOTS.with(|m| m.borrow().knots.len());
            assert_eq!(stored, times.len() + 1, "the start's knot and one per row");
            assert_eq!(slow_values(&model, 0.0, &times), plain);
            assert_eq!(slow_values(&model, 0.0, &shifted), plain_shifted);
            assert_eq!(
                LAST_KNOTS.with(|m| m.borrow().knots.len()),
                MEMO_KNOTS,
                "the memo stops at its size"
            );
            assert_eq!(slow_values(&model, 0.0, &times), plain);
            assert_eq!(slow_values(&model, 7.0, &times), plain_other_start);
            assert_eq!(slow_values(&warm, 0.0, &times), plain_other_model);
            assert_ne!(plain_other_model, plain);
        })
        .join()
        .unwrap();
    }

    #[test]
    fn quantize_gives_short_decimals() {
        assert_eq!(quantize(-28.781_234, 0.01), -28.78);
        assert_eq!(quantize(1.234_567, 0.0), 1.234_567);
        assert_eq!(quantize(7.0, 2.5), 7.5);
    }
}
