//! The `ideal` preset processed by the real pipeline recovers A, φ, k_h, k_v and U0 to 1e-9
//! for any A and φ in (−89°, 89°).

mod common;

use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::{preset, writer::Layout};
use proptest::prelude::*;

/// Recovery tolerance of the issue. The logs carry every rate with ryu's shortest round-trip
/// digits (no loss); what is left is the rounding of the moving-average sums, ~1e-15 of the
/// rate, which over a horizontal signal of 2Ω cos 89° ≈ 0.5 °/h is far below 1e-9.
const RECOVERY_TOL: f64 = 1e-9;

fn check(azimuth_deg: f64, latitude_deg: f64) {
    let dir = tempfile::tempdir().unwrap();
    let mut model = preset::ideal();
    model.site.azimuth_deg = azimuth_deg;
    model.site.latitude_deg = latitude_deg;
    model.campaign.cycles_per_power_on = 1;
    let cyclogram = Cyclogram::paper();
    let written = common::simulate(dir.path(), &model, &cyclogram, 3, Layout::default());
    let report = common::process(&written, &cyclogram, latitude_deg);
    let c = &report.cycles[0];
    let az = c.azimuth_deg.unwrap();
    let d_az = (az - azimuth_deg.rem_euclid(360.0) + 180.0).rem_euclid(360.0) - 180.0;
    assert!(d_az.abs() < RECOVERY_TOL, "A {az} vs {azimuth_deg}");
    assert!(
        (c.latitude_deg.unwrap() - latitude_deg).abs() < RECOVERY_TOL,
        "φ {:?}",
        c.latitude_deg
    );
    assert!(
        c.bias_h_dph.unwrap().abs() < RECOVERY_TOL,
        "U0_h {:?}",
        c.bias_h_dph
    );
    assert!(
        c.bias_v_dph.unwrap().abs() < RECOVERY_TOL,
        "U0_v {:?}",
        c.bias_v_dph
    );
    assert!(
        (c.scale_h.unwrap() - 1.0).abs() < RECOVERY_TOL,
        "k_h {:?}",
        c.scale_h
    );
    assert!(
        (c.scale_v.unwrap() - 1.0).abs() < RECOVERY_TOL,
        "k_v {:?}",
        c.scale_v
    );
}

#[test]
fn paper_site_is_recovered_exactly() {
    check(18.887, 50.429);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn any_site_is_recovered_exactly(azimuth_deg in 0.0f64..360.0, latitude_deg in -88.9f64..88.9) {
        // k_v = (U5 − U6)/(2Ω sin φ) needs sin φ away from 0 (the core refuses |sin φ| < 1e-3).
        prop_assume!(latitude_deg.abs() > 0.1);
        check(azimuth_deg, latitude_deg);
    }
}

#[test]
fn ideal_bias_and_scale_with_other_outputs_are_exact_too() {
    // A different rate and a non-zero ideal bias/scale: the invariance still gives A and φ.
    let dir = tempfile::tempdir().unwrap();
    let mut model = preset::ideal();
    model.output.rate_hz = 100.0;
    model.output.internal_rate_hz = 100.0;
    model.sensor.bias_dph = -38.15;
    model.sensor.scale_h = 1.021;
    model.sensor.scale_v = 1.021;
    model.campaign.cycles_per_power_on = 1;
    let cyclogram = Cyclogram::paper();
    let written = common::simulate(dir.path(), &model, &cyclogram, 3, Layout::default());
    let report = common::process(&written, &cyclogram, 50.429);
    let c = &report.cycles[0];
    assert!((c.azimuth_deg.unwrap() - 18.887).abs() < RECOVERY_TOL);
    assert!((c.latitude_deg.unwrap() - 50.429).abs() < RECOVERY_TOL);
    assert!((c.bias_h_dph.unwrap() + 38.15).abs() < RECOVERY_TOL);
    assert!((c.scale_h.unwrap() - 1.021).abs() < RECOVERY_TOL);
}
