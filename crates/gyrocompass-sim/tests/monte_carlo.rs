//! Monte Carlo check of the error theory (docs/method.md §6): with white noise only, the `tactical-cvg`
//! preset's azimuth scatter is σ_A = σ_d / (√2 k_h Ω cos φ), σ_d = 60 N/√T.

mod common;

use gyrocompass_core::earth::earth_rate_dph;
use gyrocompass_core::reduction::Reduction;
use gyrocompass_io::process::process_paths;
use gyrocompass_pipeline::pipeline::SegmentationChoice;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::{preset, writer::Layout};

/// Number of simulated cycles.
const CYCLES: u32 = 300;

/// Tolerance on σ_A: four standard errors of a sample standard deviation of `CYCLES` normal
/// values, 4/√(2(n − 1)).
fn tolerance() -> f64 {
    4.0 / (2.0 * (f64::from(CYCLES) - 1.0)).sqrt()
}

#[test]
fn tactical_cvg_white_noise_azimuth_scatter_matches_the_bound() {
    let mut m = preset::tactical_cvg();
    // White noise only: no flicker, no turn-on changes, no table errors, no ringing.
    m.sensor.bias_instability_dph = 0.0;
    m.sensor.scale_turn_on_sigma = 0.0;
    m.sensor.misalignment_elevation_deg = 0.0;
    m.sensor.ring_amplitude_dph = 0.0;
    m.table.index_random_sigma_deg = 0.0;
    m.output.quantization_dph = 0.0;
    m.campaign.cycles_per_power_on = CYCLES;
    m.campaign.cycles_per_run = CYCLES;
    let c = Cyclogram::paper();
    let dir = tempfile::tempdir().unwrap();
    let w = common::simulate(dir.path(), &m, &c, 2024, Layout::default());
    let report = process_paths(
        &w.logs,
        &common::options(
            &c,
            m.site.latitude_deg,
            Reduction::Mean,
            SegmentationChoice::Label,
        ),
    )
    .unwrap();
    assert_eq!(report.cycles.len(), CYCLES as usize);
    let std_deg = report.summary.azimuth_std_deg.unwrap();
    let dwell_s = c.steps()[0].dwell_s;
    let sigma_d = 60.0 * m.sensor.arw_deg_per_rt_h / dwell_s.sqrt();
    let horizontal = m.sensor.scale_h * earth_rate_dph() * m.site.latitude_deg.to_radians().cos();
    let predicted_deg = (sigma_d / (2f64.sqrt() * horizontal)).to_degrees();
    let rel = std_deg / predicted_deg - 1.0;
    assert!(
        rel.abs() < tolerance(),
        "σ_A {std_deg}° vs {predicted_deg}° ({rel:+.3})"
    );
    // The mean is unbiased to its standard error (×4).
    let se = predicted_deg / f64::from(CYCLES).sqrt();
    let mean = report.summary.azimuth_mean_deg.unwrap();
    assert!((mean - m.site.azimuth_deg).abs() < 4.0 * se, "{mean}");
}
