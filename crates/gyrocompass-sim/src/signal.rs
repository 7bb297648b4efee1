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
        };
        slow.v1 = slow.current(start_s);
        slow.v0 = slow.v1;
        slow
    }

    fn current(&self, t_s: f64) -> [f64; 2] {
        let bias = self.bank.iter().map(|g| g.value).sum::<f64>()
            + self.extra.iter().map(|g| g.value).sum::<f64>()
            + self.rrw;
        let tm = &self.model_temperature;
        let day_phase = core::f64::consts::TAU * (t_s / 3600.0 - tm.daily_peak_h) / 24.0;
        let temperature = tm.mean_c
            + self.offset_c
            + tm.daily_amplitude_c * libm::cos(day_phase)
            + tm.warmup_c * (1.0 - libm::exp(-(t_s - self.start_s) / tm.warmup_tau_s))
            + self.temp.value;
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

    #[test]
    fn quantize_gives_short_decimals() {
        assert_eq!(quantize(-28.781_234, 0.01), -28.78);
        assert_eq!(quantize(1.234_567, 0.0), 1.234_567);
        assert_eq!(quantize(7.0, 2.5), 7.5);
    }
}
