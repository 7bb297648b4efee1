//! The gyro signal of the emulators and of the in-process simulated gyro: the simulator
//! model's turn-on bias, horizontal/vertical scale factors, Gauss–Markov bias terms and angle
//! random walk, on the Earth rate projected on the axis at the table's current pose
//! (`gyrocompass_core::earth`), quantized like the model's output. It leaves out the terms that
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

use crate::table::Pose;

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

    /// The next output sample at `pose`, advancing the noise by `dt_s`.
    pub fn next_dph(&mut self, pose: Pose, dt_s: f64) -> f64 {
        let mut v = self.expected_dph(pose) + self.white_dph * normal(&mut self.white_rng);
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
}
