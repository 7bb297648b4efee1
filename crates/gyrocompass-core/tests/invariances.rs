//! Property tests of the estimators' physics: invariance to bias and scale, equivariance under a
//! table rotation, hemisphere symmetry, and exact recovery without noise.

use gyrocompass_core::earth::{site_projection_dph, Site, SiteDeg};
use gyrocompass_core::estimate::least_squares::{self, BiasModel, LsqOptions};
use gyrocompass_core::estimate::paper::{self, PaperRates};
use gyrocompass_core::estimate::Observation;
use gyrocompass_core::geometry::{Axis, AxisDeg};
use gyrocompass_core::units::rad_to_deg;
use proptest::prelude::*;

/// Noise-free recovery: the forward model and the inverse agree to rounding; over |g| ≈ 15 °/h
/// and unit-scale arithmetic a few 1e-14 rad, so 1e-9° leaves margin.
const EXACT_DEG: f64 = 1e-9;

fn paper_rates(site: &Site, bias_h: f64, k_h: f64, bias_v: f64, k_v: f64) -> PaperRates {
    let h = |t: f64| bias_h + k_h * site_projection_dph(site, &Axis::horizontal_deg(t));
    PaperRates {
        u1_dph: h(0.0),
        u2_dph: h(90.0),
        u3_dph: h(180.0),
        u4_dph: h(270.0),
        u5_dph: Some(bias_v + k_v * site_projection_dph(site, &Axis::up())),
        u6_dph: Some(bias_v + k_v * site_projection_dph(site, &Axis::down())),
    }
}

/// Angular difference in degrees, wrapped to (−180, 180].
fn angle_diff_deg(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

fn paper_cycle(site: &Site, bias: f64, k: f64, theta0_deg: f64) -> Vec<Observation> {
    let steps = [
        (0.0, 0.0),
        (90.0, 0.0),
        (180.0, 0.0),
        (270.0, 0.0),
        (0.0, 0.0),
        (0.0, 90.0),
        (0.0, -90.0),
        (0.0, 0.0),
    ];
    steps
        .iter()
        .enumerate()
        .map(|(i, &(t, e))| {
            let axis = Axis::from_deg(AxisDeg {
                theta_deg: t + theta0_deg,
                elevation_deg: e,
            });
            Observation {
                axis,
                time_s: 130.0 * i as f64,
                value_dph: bias + k * site_projection_dph(site, &axis),
                sigma_dph: None,
            }
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn exact_recovery_for_any_site(az in 0.0f64..360.0, lat in -89.0f64..89.0,
                                   bh in -1000.0f64..1000.0, kh in 0.5f64..2.0,
                                   bv in -1000.0f64..1000.0, kv in 0.5f64..2.0) {
        let site = Site::from_deg(SiteDeg { latitude_deg: lat, azimuth_deg: az });
        let r = paper_rates(&site, bh, kh, bv, kv);
        let sol = paper::solve(&r, Some(kh / kv)).unwrap();
        prop_assert!(angle_diff_deg(sol.azimuth_deg(), az).abs() < EXACT_DEG);
        prop_assert!((sol.latitude_corrected_deg().unwrap() - lat).abs() < EXACT_DEG);
        let bs = paper::bias_scale(&r, lat.to_radians());
        prop_assert!((bs.scale_h.unwrap() - kh).abs() < 1e-9);
        prop_assert!((bs.bias_h_dph - bh).abs() < 1e-9);
        // LSQ const on a single-bias gyro recovers it too.
        let obs = paper_cycle(&site, bh, kh, 0.0);
        let lsq = least_squares::solve(&obs, &LsqOptions { bias_model: BiasModel::Const, k_ratio: 1.0 }).unwrap();
        prop_assert!(angle_diff_deg(rad_to_deg(lsq.azimuth_rad), az).abs() < EXACT_DEG);
        prop_assert!((rad_to_deg(lsq.latitude_rad.unwrap()) - lat).abs() < EXACT_DEG);
        prop_assert!((lsq.scale.unwrap() - kh).abs() < 1e-9);
    }

    #[test]
    fn invariant_to_bias_and_scale(az in 0.0f64..360.0, lat in -80.0f64..80.0,
                                   a in 0.01f64..100.0, b in -1e4f64..1e4) {
        let site = Site::from_deg(SiteDeg { latitude_deg: lat, azimuth_deg: az });
        let r = paper_rates(&site, 0.0, 1.0, 0.0, 1.0);
        let t = |u: f64| a * u + b;
        let r2 = PaperRates {
            u1_dph: t(r.u1_dph), u2_dph: t(r.u2_dph), u3_dph: t(r.u3_dph), u4_dph: t(r.u4_dph),
            u5_dph: r.u5_dph.map(t), u6_dph: r.u6_dph.map(t),
        };
        let s1 = paper::solve(&r, None).unwrap();
        let s2 = paper::solve(&r2, None).unwrap();
        // b up to 1e4 °/h over a signal of ~a·20 °/h costs log10(1e4/0.2) ≈ 5 digits of 16.
        prop_assert!(angle_diff_deg(s1.azimuth_deg(), s2.azimuth_deg()).abs() < 1e-7);
        prop_assert!((s1.latitude_deg().unwrap() - s2.latitude_deg().unwrap()).abs() < 1e-7);
    }

    #[test]
    fn table_offset_shifts_azimuth(az in 0.0f64..360.0, lat in -80.0f64..80.0, offset in -180.0f64..180.0) {
        // Starting the cyclogram at θ0 = offset measures the azimuth of that direction: A + θ0.
        let site = Site::from_deg(SiteDeg { latitude_deg: lat, azimuth_deg: az });
        let obs = paper_cycle(&site, 3.0, 1.1, offset);
        let shifted: Vec<Observation> = obs.iter().map(|o| Observation {
            axis: Axis { theta_rad: o.axis.theta_rad - offset.to_radians(), ..o.axis }, ..*o
        }).collect();
        let lsq = least_squares::solve(&shifted, &LsqOptions { bias_model: BiasModel::Const, k_ratio: 1.0 }).unwrap();
        prop_assert!(angle_diff_deg(rad_to_deg(lsq.azimuth_rad), az + offset).abs() < 1e-6);
    }

    #[test]
    fn hemisphere_symmetry(az in 0.0f64..360.0, lat in 0.5f64..89.0, bias in -100.0f64..100.0) {
        // Mirroring the site to −φ flips the vertical signal only: same azimuth, latitude −φ.
        let north = paper::solve(&paper_rates(&Site::from_deg(SiteDeg { latitude_deg: lat, azimuth_deg: az }), bias, 1.0, bias, 1.0), None).unwrap();
        let south = paper::solve(&paper_rates(&Site::from_deg(SiteDeg { latitude_deg: -lat, azimuth_deg: az }), bias, 1.0, bias, 1.0), None).unwrap();
        prop_assert!(angle_diff_deg(north.azimuth_deg(), south.azimuth_deg()).abs() < 1e-9);
        prop_assert!((north.latitude_deg().unwrap() + south.latitude_deg().unwrap()).abs() < 1e-9);
    }
}
