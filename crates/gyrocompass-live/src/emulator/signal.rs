//! The gyro signal of the emulators and of the in-process simulated gyro: the simulator
//! model's turn-on bias, horizontal/vertical scale factors, Gauss–Markov bias terms and angle
//! random walk, on the Earth rate projected on the axis at the table's current pose
//! (`gyrocompass_core::earth`), quantized like the model's output. A sample is the mean rate over
//! its interval (what an integrating gyro's Δθ/Δt delivers, the log contract of a turning row):
//! while the table moves or turns, the Earth-rate projection is integrated over the interval by
//! three-point Gauss–Legendre on sub-intervals of at most [`NODE_STEP_RAD`] of table angle (the
//! simulator's rule: below 10⁻¹⁴ of the signal for the smooth parts; a ramp's start or end inside
//! an interval, on an unlabelled row, is integrated to about 10⁻⁶). It leaves out the terms that
//! need the simulator's whole timeline (ripple locked to the power-on, ringing after moves,
//! flicker bank, temperature drift): the live chain is tested on the physics that the
//! estimators see, with noise, not on a bit-exact replay of `simulate`.

use gyrocompass_core::earth::{Site, SiteDeg};
use gyrocompass_core::geometry::{Axis, AxisDeg};
use gyrocompass_core::units::rad_per_s_to_dph;
use gyrocompass_sim::engine::quantize;
use gyrocompass_sim::noise::{normal, stream, GaussMarkovProcess, Source};
use gyrocompass_sim::Model;
use rand_chacha::ChaCha8Rng;

use crate::table::motion::Motion;
use crate::table::Pose;

/// Largest table angle swept by one Gauss–Legendre sub-interval of a sample, rad (the
/// simulator's `timeline::ROTATION_NODE_STEP_RAD`).
pub const NODE_STEP_RAD: f64 = gyrocompass_sim::timeline::ROTATION_NODE_STEP_RAD;

/// Most sub-intervals of one sample (a move of 180° in one sample of 1 s is 63).
const MAX_SUBINTERVALS: f64 = 4096.0;

/// A running gyro signal.
#[derive(Debug, Clone)]
pub struct Signal {
    earth_dph: [f64; 3],
    bias_dph: f64,
    scale_h: f64,
    scale_v: f64,
    white_dph: f64,
    quantization_dph: f64,
    gauss_markov: Vec<GaussMarkovProcess>,
    white_rng: ChaCha8Rng,
    gm_rng: ChaCha8Rng,
}

impl Signal {
    /// The signal of `model` at `rate_hz`, seeded with `seed` (ChaCha8 streams of the
    /// simulator's first power-on).
    pub fn new(model: &Model, rate_hz: f64, seed: u64) -> Self {
        let site = Site::from_deg(SiteDeg {
            latitude_deg: model.site.latitude_deg,
            azimuth_deg: model.site.azimuth_deg,
        });
        let s = &model.sensor;
        let mut gm_rng = stream(seed, 0, Source::GaussMarkov);
        let gauss_markov = s
            .gauss_markov
            .iter()
            .map(|g| GaussMarkovProcess::new(g.sigma_dph, g.tau_s, 1.0 / rate_hz, &mut gm_rng))
            .collect();
        Self {
            earth_dph: site.earth_rate_table_rad_s().map(rad_per_s_to_dph),
            bias_dph: s.bias_dph,
            scale_h: s.scale_h,
            scale_v: s.scale_v,
            // A row of 1/f s of white rate noise N (°/√h) has σ = 60 N √f °/h.
            white_dph: 60.0 * s.arw_deg_per_rt_h * rate_hz.sqrt(),
            quantization_dph: model.output.quantization_dph,
            gauss_markov,
            white_rng: stream(seed, 0, Source::AngleRandomWalk),
            gm_rng,
        }
    }

    /// The noise-free output at `pose`: bias + k(d)·(d·Ω), °/h.
    pub fn expected_dph(&self, pose: Pose) -> f64 {
        let d = Axis::from_deg(AxisDeg {
            theta_deg: pose.azimuth_deg,
            elevation_deg: pose.elevation_deg,
        })
        .unit_vector();
        let dz2 = d[2] * d[2];
        let k = self.scale_h * (1.0 - dz2) + self.scale_v * dz2;
        let w = d[0] * self.earth_dph[0] + d[1] * self.earth_dph[1] + d[2] * self.earth_dph[2];
        self.bias_dph + k * w
    }

    /// The noise-free mean output over clock times `[t0_s, t1_s]` of a table in `motion`, °/h:
    /// the pose's value when the table is at rest, else the Gauss–Legendre integral (module
    /// documentation).
    pub fn mean_expected_dph(&self, motion: &Motion, t0_s: f64, t1_s: f64) -> f64 {
        let span = t1_s - t0_s;
        if motion.at_rest_during(t0_s, t1_s) || span <= 0.0 {
            return self.expected_dph(motion.pose_at(0.5 * (t0_s + t1_s)));
        }
        let swept = motion.peak_rate_dps().to_radians() * span;
        let m = (swept / NODE_STEP_RAD).ceil().clamp(1.0, MAX_SUBINTERVALS) as u32;
        let h = span / f64::from(m);
        // Nodes and weights of the three-point rule on [0, 1].
        let x = 0.5 * (0.6f64).sqrt();
        let rule = [
            (0.5 - x, 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.5 + x, 5.0 / 18.0),
        ];
        let mut sum = 0.0;
        for j in 0..m {
            let a = t0_s + f64::from(j) * h;
            for (node, w) in rule {
                sum += w * self.expected_dph(motion.pose_at(a + node * h));
            }
        }
        sum / f64::from(m)
    }

    /// The next output sample over clock times `[t0_s, t1_s]` of a table in `motion` (its mean
    /// rate, [`Signal::mean_expected_dph`], plus the noise advanced by the interval).
    pub fn next_mean_dph(&mut self, motion: &Motion, t0_s: f64, t1_s: f64) -> f64 {
        let expected = self.mean_expected_dph(motion, t0_s, t1_s);
        self.noisy(expected, t1_s - t0_s)
    }

    /// The next output sample at `pose`, advancing the noise by `dt_s`.
    pub fn next_dph(&mut self, pose: Pose, dt_s: f64) -> f64 {
        let expected = self.expected_dph(pose);
        self.noisy(expected, dt_s)
    }

    fn noisy(&mut self, expected_dph: f64, dt_s: f64) -> f64 {
        let mut v = expected_dph + self.white_dph * normal(&mut self.white_rng);
        for g in &mut self.gauss_markov {
            g.advance(dt_s, &mut self.gm_rng);
            v += g.value;
        }
        quantize(v, self.quantization_dph)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocompass_sim::preset;

    #[test]
    fn ideal_signal_is_the_earth_rate_projection() {
        let model = preset::ideal();
        let s = Signal::new(&model, 1.0, 1);
        let phi = model.site.latitude_deg.to_radians();
        let a = model.site.azimuth_deg.to_radians();
        let omega = 15.041_067;
        // U1 sees Ω cos φ cos A; U5 (up) sees Ω sin φ.
        let u1 = s.expected_dph(Pose::new(0.0, 0.0));
        assert!((u1 - omega * phi.cos() * a.cos()).abs() < 1e-4, "{u1}");
        let u5 = s.expected_dph(Pose::new(0.0, 90.0));
        assert!((u5 - omega * phi.sin()).abs() < 1e-4, "{u5}");
    }

    #[test]
    fn a_turning_sample_is_the_mean_over_its_interval() {
        // At a constant rate the mean of c + p cos θ + q sin θ over [θa, θb] has a closed form:
        // compare the quadrature with it.
        let model = preset::ideal();
        let s = Signal::new(&model, 1.0, 1);
        let m = Motion::turn(Pose::new(0.0, 0.0), 0.0, 3600.0, 6.0, 5.0);
        let (t0, t1) = (40.0, 41.0);
        let (a, b) = (m.pose_at(t0).azimuth_deg, m.pose_at(t1).azimuth_deg);
        assert!((b - a - 6.0).abs() < 1e-12);
        // expected(θ) = bias + k (d·Ω) with d horizontal = c + p cos θ + q sin θ; recover p, q
        // from three poses, then integrate in closed form.
        let f = |deg: f64| s.expected_dph(Pose::new(deg, 0.0));
        let c = 0.5 * (f(0.0) + f(180.0));
        let p = 0.5 * (f(0.0) - f(180.0));
        let q = 0.5 * (f(90.0) - f(270.0));
        let (ar, br) = (a.to_radians(), b.to_radians());
        let exact = c + (p * (br.sin() - ar.sin()) - q * (br.cos() - ar.cos())) / (br - ar);
        let mean = s.mean_expected_dph(&m, t0, t1);
        assert!((mean - exact).abs() < 1e-11, "{mean} vs {exact}");
        // The same as the value at the middle shortened by sinc(Δ/2), Δ the 6° step.
        let half = 0.5 * (br - ar);
        let shortened = c + (f(0.5 * (a + b)) - c) * half.sin() / half;
        assert!((mean - shortened).abs() < 1e-11, "{mean} vs {shortened}");
        // At rest it is the pose's value.
        let rest = Motion::at_rest(Pose::new(90.0, 0.0));
        assert_eq!(s.mean_expected_dph(&rest, 0.0, 1.0), f(90.0));
    }
}
