//! Named models. `docs/simulator.md` justifies every number of `cvg43-paper`; the others are
//! classes of gyro described by their datasheet figures.

use crate::model::{
    CampaignModel, GaussMarkov, Model, OutputModel, RateRipple, RippleShape, SensorModel,
    SiteModel, TableModel, TemperatureModel,
};
use crate::SimError;

/// The preset names, in the order `--help` lists them.
pub const NAMES: [&str; 5] = ["cvg43-paper", "ideal", "tactical-cvg", "mems", "fog-nav"];

/// The paper's site latitude, degrees (Zamorskyi et al. 2022; docs/method.md §5).
pub const PAPER_LATITUDE_DEG: f64 = 50.429;

/// The paper's all-cycles mean azimuth, degrees (eq. 5), used as the simulated true azimuth.
pub const PAPER_AZIMUTH_DEG: f64 = 18.887;

/// The preset called `name`.
///
/// # Errors
/// [`SimError::UnknownPreset`] for a name not in [`NAMES`].
pub fn by_name(name: &str) -> Result<Model, SimError> {
    match name {
        "cvg43-paper" => Ok(cvg43_paper()),
        "ideal" => Ok(ideal()),
        "tactical-cvg" => Ok(tactical_cvg()),
        "mems" => Ok(mems()),
        "fog-nav" => Ok(fog_nav()),
        _ => Err(SimError::UnknownPreset {
            name: name.to_string(),
        }),
    }
}

/// Counts per revolution of a precision table's encoder (2²⁰: 1.24″ per count).
pub const PRECISION_ENCODER_COUNTS: u64 = 1 << 20;

/// A precision rate table's ripple: 10⁻⁴ of the rate once per revolution (a bearing's
/// eccentricity) and 3·10⁻⁵ eight times per revolution (the motor's poles).
pub fn precision_rate_ripple() -> Vec<RateRipple> {
    vec![
        RateRipple {
            fraction: 1.0e-4,
            per_rev: 1,
            phase_deg: 0.0,
        },
        RateRipple {
            fraction: 3.0e-5,
            per_rev: 8,
            phase_deg: 30.0,
        },
    ]
}

/// A noise-free gyro with bias 0 and scale 1 on a perfect table: for exact-recovery tests.
pub fn ideal() -> Model {
    Model {
        preset: "ideal".to_string(),
        site: SiteModel {
            latitude_deg: PAPER_LATITUDE_DEG,
            azimuth_deg: PAPER_AZIMUTH_DEG,
        },
        sensor: SensorModel {
            bias_dph: 0.0,
            bias_turn_on_sigma_dph: 0.0,
            scale_h: 1.0,
            scale_v: 1.0,
            scale_turn_on_sigma: 0.0,
            scale_asymmetry: 0.0,
            scale_quadratic_per_dps: 0.0,
            arw_deg_per_rt_h: 0.0,
            bias_instability_dph: 0.0,
            flicker_tau_min_s: 10.0,
            flicker_tau_max_s: 10_000.0,
            gauss_markov: Vec::new(),
            rrw_dph_per_rt_h: 0.0,
            drift_dph_per_h: 0.0,
            bias_dph_per_c: 0.0,
            scale_h_ppm_per_c: 0.0,
            scale_v_ppm_per_c: 0.0,
            g_along_dph_per_g: 0.0,
            g_across_dph_per_g: 0.0,
            misalignment_azimuth_deg: 0.0,
            misalignment_elevation_deg: 0.0,
            ripple_amplitude_dph: 0.0,
            ripple_period_s: 2.0,
            ripple_shape: RippleShape::Square,
            ring_amplitude_dph: 0.0,
            ring_frequency_hz: 4.0,
            ring_decay_s: 1.0,
        },
        table: TableModel {
            settle_s: 3.0,
            rehome_s: 20.0,
            move_jitter_s: 0.0,
            accel_fraction: 0.25,
            index_random_sigma_deg: 0.0,
            index_systematic_sigma_deg: 0.0,
            rehome_sigma_deg: 0.0,
            tilt_x_deg: 0.0,
            tilt_y_deg: 0.0,
            tilt_creep_x_deg_per_day: 0.0,
            tilt_creep_y_deg_per_day: 0.0,
            encoder_counts_per_rev: 0,
            rate_ripple: Vec::new(),
        },
        temperature: TemperatureModel {
            mean_c: 20.0,
            reference_c: 20.0,
            daily_amplitude_c: 0.0,
            daily_peak_h: 15.0,
            turn_on_sigma_c: 0.0,
            warmup_c: 0.0,
            warmup_tau_s: 1800.0,
            random_sigma_c: 0.0,
            random_tau_s: 3600.0,
        },
        output: OutputModel {
            rate_hz: 1.0,
            internal_rate_hz: 100.0,
            quantization_dph: 0.0,
            counts_per_dph: 0.0,
        },
        campaign: CampaignModel {
            power_ons: 1,
            cycles_per_power_on: 2,
            cycles_per_run: 1,
            run_gap_s: 0.0,
            power_on_gap_s: 0.0,
            warmup_s: 0.0,
        },
        tilt_sensor: None,
    }
}

/// The CVG-43 of Zamorskyi et al. 2022 on its table, tuned so that the paper's campaign
/// reproduces the paper's table (docs/method.md §5); see `docs/simulator.md`.
pub fn cvg43_paper() -> Model {
    let base = ideal();
    Model {
        preset: "cvg43-paper".to_string(),
        sensor: SensorModel {
            bias_dph: -37.87,
            bias_turn_on_sigma_dph: 0.3,
            scale_h: 1.021,
            scale_v: 1.280,
            scale_turn_on_sigma: 0.002,
            scale_asymmetry: 0.0,
            scale_quadratic_per_dps: 0.0,
            arw_deg_per_rt_h: 0.002,
            bias_instability_dph: 0.01,
            flicker_tau_min_s: 10.0,
            flicker_tau_max_s: 3600.0,
            gauss_markov: vec![
                GaussMarkov {
                    sigma_dph: 0.5,
                    tau_s: 28_800.0,
                },
                GaussMarkov {
                    sigma_dph: 0.12,
                    tau_s: 1200.0,
                },
            ],
            rrw_dph_per_rt_h: 0.0,
            drift_dph_per_h: 0.0,
            bias_dph_per_c: 0.05,
            scale_h_ppm_per_c: 0.0,
            scale_v_ppm_per_c: 0.0,
            g_along_dph_per_g: 0.0,
            g_across_dph_per_g: -0.28,
            misalignment_azimuth_deg: 0.0,
            misalignment_elevation_deg: 0.2,
            ripple_amplitude_dph: 253.0,
            ripple_period_s: 2.0,
            ripple_shape: RippleShape::Square,
            ring_amplitude_dph: 30.0,
            ring_frequency_hz: 4.0,
            ring_decay_s: 1.0,
        },
        table: TableModel {
            move_jitter_s: 1.0,
            index_random_sigma_deg: 0.005,
            index_systematic_sigma_deg: 0.01,
            rehome_sigma_deg: 0.01,
            tilt_x_deg: 0.211,
            tilt_y_deg: 0.301,
            tilt_creep_x_deg_per_day: -0.0643,
            tilt_creep_y_deg_per_day: -0.0293,
            encoder_counts_per_rev: PRECISION_ENCODER_COUNTS,
            rate_ripple: precision_rate_ripple(),
            ..base.table
        },
        temperature: TemperatureModel {
            mean_c: 21.0,
            reference_c: 21.0,
            daily_amplitude_c: 1.5,
            daily_peak_h: 15.0,
            turn_on_sigma_c: 1.0,
            warmup_c: 3.0,
            warmup_tau_s: 1800.0,
            random_sigma_c: 0.2,
            random_tau_s: 3600.0,
        },
        output: OutputModel {
            quantization_dph: 0.01,
            ..base.output
        },
        campaign: CampaignModel {
            power_ons: 2,
            cycles_per_power_on: 12,
            cycles_per_run: 2,
            run_gap_s: 4.0 * 3600.0,
            power_on_gap_s: 300.0 * 3600.0,
            warmup_s: 1800.0,
        },
        ..base
    }
}

/// A tactical CVG of the class advertised for 0.06° secφ north finders: N = 0.01 °/√h,
/// B = 0.01 °/h (Innalabs, cited by the paper as [6]).
pub fn tactical_cvg() -> Model {
    let base = ideal();
    Model {
        preset: "tactical-cvg".to_string(),
        sensor: SensorModel {
            bias_dph: 2.0,
            bias_turn_on_sigma_dph: 1.0,
            scale_turn_on_sigma: 0.0005,
            arw_deg_per_rt_h: 0.01,
            bias_instability_dph: 0.01,
            flicker_tau_min_s: 10.0,
            flicker_tau_max_s: 10_000.0,
            misalignment_elevation_deg: 0.1,
            ring_amplitude_dph: 10.0,
            ..base.sensor
        },
        table: TableModel {
            move_jitter_s: 1.0,
            index_random_sigma_deg: 0.002,
            encoder_counts_per_rev: PRECISION_ENCODER_COUNTS,
            rate_ripple: precision_rate_ripple(),
            ..base.table
        },
        output: OutputModel {
            quantization_dph: 0.001,
            ..base.output
        },
        campaign: CampaignModel {
            power_ons: 1,
            cycles_per_power_on: 8,
            cycles_per_run: 1,
            run_gap_s: 0.0,
            power_on_gap_s: 0.0,
            warmup_s: 600.0,
        },
        ..base
    }
}

/// A tactical MEMS gyro (STIM210-class datasheet figures: N = 0.15 °/√h, bias instability
/// 0.5 °/h, turn-on repeatability several °/h, g-sensitivity a few °/h/g).
pub fn mems() -> Model {
    let base = tactical_cvg();
    Model {
        preset: "mems".to_string(),
        sensor: SensorModel {
            bias_dph: 5.0,
            bias_turn_on_sigma_dph: 4.0,
            scale_turn_on_sigma: 0.0005,
            scale_asymmetry: 0.0002,
            arw_deg_per_rt_h: 0.15,
            bias_instability_dph: 0.5,
            rrw_dph_per_rt_h: 0.3,
            bias_dph_per_c: 0.2,
            g_along_dph_per_g: 7.0,
            g_across_dph_per_g: 3.0,
            misalignment_elevation_deg: 0.3,
            ring_amplitude_dph: 50.0,
            ..base.sensor
        },
        // A low-cost carousel: a 16-bit magnetic encoder and a motor with cogging.
        table: TableModel {
            encoder_counts_per_rev: 1 << 16,
            rate_ripple: vec![
                RateRipple {
                    fraction: 1.0e-3,
                    per_rev: 1,
                    phase_deg: 0.0,
                },
                RateRipple {
                    fraction: 3.0e-4,
                    per_rev: 4,
                    phase_deg: 45.0,
                },
            ],
            ..base.table.clone()
        },
        output: OutputModel {
            quantization_dph: 0.01,
            ..base.output
        },
        ..base
    }
}

/// A navigation-grade FOG: N = 0.001 °/√h, B = 0.001 °/h, bias repeatability 0.01 °/h.
pub fn fog_nav() -> Model {
    let base = tactical_cvg();
    Model {
        preset: "fog-nav".to_string(),
        sensor: SensorModel {
            bias_dph: 0.05,
            bias_turn_on_sigma_dph: 0.01,
            scale_turn_on_sigma: 0.00002,
            arw_deg_per_rt_h: 0.001,
            bias_instability_dph: 0.001,
            misalignment_elevation_deg: 0.02,
            ring_amplitude_dph: 2.0,
            ..base.sensor
        },
        output: OutputModel {
            quantization_dph: 0.0001,
            ..base.output
        },
        ..base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_and_named() {
        for name in NAMES {
            let m = by_name(name).unwrap();
            assert_eq!(m.preset, name);
            m.validate(name).unwrap();
        }
        assert!(by_name("hrg").is_err());
    }
}
