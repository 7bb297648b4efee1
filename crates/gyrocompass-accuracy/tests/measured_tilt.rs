//! Measured tilt (docs/method.md §7.1, docs/accuracy.md §7): every estimator recovers the
//! azimuth of a tilted table from simulated cycles with a tilt sensor, and on `cvg43-paper`
//! the systematic azimuth error of the tilt is gone.
//!
//! Tolerances: the noise-free cases are exact up to the rounding of a few hundred operations
//! on numbers of order 10 °/h; the Monte Carlo's mean error is compared with its standard error
//! σ/√n (four of them) and its σ with its relative standard error 1/√(2(n − 1)).

use gyrocompass_accuracy::estimators::{self, Estimator};
use gyrocompass_accuracy::montecarlo::{self, Config};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::predict::{Geometry, Setup};
use gyrocompass_accuracy::schedule::ScheduleOptions;
use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::reduction::Reduction;
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::tilt_sensor::{self, TiltSensorKind};
use gyrocompass_sim::{preset, Model};
use proptest::prelude::*;

/// Noise-free recovery of A: the level correction is exact, so what is left is rounding, 1e-12
/// relative on a 10 °/h signal, far below this (1e-9°).
const EXACT_DEG: f64 = 1e-9;

const ESTIMATORS: [Estimator; 5] = [
    Estimator::Paper,
    Estimator::Lsq(BiasModel::Const),
    Estimator::Lsq(BiasModel::ConstHv),
    Estimator::Lsq(BiasModel::Linear),
    Estimator::Gls,
];

/// A noise-free gyro on a tilted table with a noise-free accelerometer pair whose biases are
/// 1 mg and −2 mg (they cancel between opposite positions) or an exact inclinometer.
fn tilted(tilt_x_deg: f64, tilt_y_deg: f64, lat: f64, az: f64, kind: TiltSensorKind) -> Model {
    tilted_misaligned(tilt_x_deg, tilt_y_deg, lat, az, kind, 0.0)
}

/// [`tilted`] with the gyro's axis tipped out of the table plane by `misalignment_deg` (a
/// constant of the mount: a bias for the horizontal dwells and part of the along
/// accelerometer's bias; on the vertical dwells a horizontal part that the bias models sharing
/// one bias between horizontal and vertical dwells, `const` and `linear`, do not separate,
/// tilt or no tilt).
fn tilted_misaligned(
    tilt_x_deg: f64,
    tilt_y_deg: f64,
    lat: f64,
    az: f64,
    kind: TiltSensorKind,
    misalignment_deg: f64,
) -> Model {
    let mut m = preset::ideal();
    m.site.latitude_deg = lat;
    m.site.azimuth_deg = az;
    m.table.tilt_x_deg = tilt_x_deg;
    m.table.tilt_y_deg = tilt_y_deg;
    m.sensor.bias_dph = -38.0;
    m.sensor.misalignment_elevation_deg = misalignment_deg;
    m.campaign.cycles_per_power_on = 1;
    m.tilt_sensor = Some(tilt_sensor::TiltSensorModel {
        accel_noise_ug_per_rt_hz: 0.0,
        accel_bias_ug: 1000.0,
        inclinometer_noise_arcsec_per_rt_hz: 0.0,
        inclinometer_bias_arcsec: 0.0,
        ..tilt_sensor::tactical_mems(kind)
    });
    m
}

/// The azimuth of every estimator on one simulated noise-free cycle, degrees.
fn azimuths(model: &Model, cyclogram: &Cyclogram, known_latitude: bool) -> Vec<f64> {
    let dwell = DwellOptions {
        reduction: Reduction::Mean,
        min_dwell_s: 0.0,
        ..DwellOptions::default()
    };
    let options = montecarlo::session_options(cyclogram, &dwell);
    let (obs, dwells) = montecarlo::simulate_dwells(model, &options, 7).unwrap();
    let lat = known_latitude.then_some(model.site.latitude_deg);
    let lev = montecarlo::levelled(&obs, &dwells.unwrap(), cyclogram, lat).unwrap();
    let noise = NoiseModel {
        arw_deg_per_rt_h: 0.01,
        ..NoiseModel::default()
    };
    let schedule = ScheduleOptions::from_sim_model(model, Reduction::Mean, 60.0, 0.0);
    let setup = Setup::new(cyclogram, &noise, &schedule).unwrap();
    let axes: Vec<_> = lev.iter().map(|o| o.axis).collect();
    let gls = setup.gls.for_axes(&axes).unwrap();
    let roles = estimators::paper_dwells(cyclogram);
    ESTIMATORS
        .iter()
        .map(|&k| {
            estimators::estimate_levelled(k, &lev, &roles, Some(&gls))
                .unwrap()
                .azimuth_rad
                .to_degrees()
        })
        .collect()
}

fn azimuth_error_deg(a: f64, truth: f64) -> f64 {
    (a - truth + 540.0).rem_euclid(360.0) - 180.0
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Across tilts of up to 2° either way, sites and azimuths, every estimator recovers A
    /// from the accelerometer-levelled cycle (k_h = k_v, so both sources of the vertical rate
    /// are exact), and from the inclinometer with the latitude known.
    #[test]
    fn measured_tilt_recovers_the_azimuth(
        tx in -2.0f64..2.0,
        ty in -2.0f64..2.0,
        lat in -70.0f64..70.0,
        az in 0.0f64..360.0,
    ) {
        let paper = Cyclogram::paper();
        for (kind, known) in [
            (TiltSensorKind::Accelerometer, false),
            (TiltSensorKind::Accelerometer, true),
            (TiltSensorKind::Inclinometer, true),
        ] {
            for misalignment_deg in [0.0, 0.2] {
                let m = tilted_misaligned(tx, ty, lat, az, kind, misalignment_deg);
                for (e, a) in ESTIMATORS.iter().zip(azimuths(&m, &paper, known)) {
                    let shared_bias = matches!(
                        e,
                        Estimator::Lsq(BiasModel::Const) | Estimator::Lsq(BiasModel::Linear)
                    );
                    if misalignment_deg != 0.0 && shared_bias {
                        continue;
                    }
                    let err = azimuth_error_deg(a, az);
                    // A levelled horizontal dwell's bias is b/cos ε (docs/method.md §7.1): it
                    // cancels between opposite positions, exactly for a horizontal bias of its
                    // own; a drift model, or one bias shared with the vertical dwells, sees a
                    // pattern of at most |b| τ²/2, δA ≤ |b| τ²/(k Ω cos φ) rad.
                    let tau = tx.abs().max(ty.abs()).to_radians();
                    let mut tolerance = if shared_bias {
                        (38.0 * tau * tau / (15.041 * lat.to_radians().cos())).to_degrees()
                            + EXACT_DEG
                    } else {
                        EXACT_DEG
                    };
                    // From the vertical dwells, the vertical rate carries the misalignment's
                    // m·k Ω cos φ (the up and down axes tip opposite ways), which the tilt
                    // multiplies: δA ≤ 2 m τ rad (both tilt axes). A known latitude has no such term.
                    let m = misalignment_deg.to_radians();
                    if !known {
                        tolerance += (2.0 * m * tau).to_degrees();
                    }
                    // An accelerometer along the tipped axis sees the tilt times cos m: a
                    // scale error m²/2 of the tilt's δA ≈ tan φ τ √2 (docs/method.md §7),
                    // bounded by m² τ (1 + |tan φ|) rad.
                    if kind == TiltSensorKind::Accelerometer {
                        let tan_phi = lat.to_radians().tan().abs();
                        tolerance += (m * m * tau * (1.0 + tan_phi)).to_degrees();
                    }
                    prop_assert!(
                        err.abs() < tolerance,
                        "{kind:?} {known} {misalignment_deg} {}: {err}",
                        e.name()
                    );
                }
            }
        }
    }
}

#[test]
fn without_the_sensor_the_tilt_moves_the_azimuth() {
    // The same cycle without levelling: δA = tan φ (sin A τx + cos A τy) to first order
    // (docs/method.md §7): 0.40° for (0.211°, 0.301°) at the paper's site.
    let m = tilted(0.211, 0.301, 50.429, 18.887, TiltSensorKind::Accelerometer);
    let dwell = DwellOptions {
        reduction: Reduction::Mean,
        min_dwell_s: 0.0,
        ..DwellOptions::default()
    };
    let c = Cyclogram::paper();
    let options = montecarlo::session_options(&c, &dwell);
    let (obs, _) = montecarlo::simulate_dwells(&m, &options, 7).unwrap();
    let roles = estimators::paper_dwells(&c);
    let a = estimators::estimate(Estimator::Paper, &obs, &roles, None).unwrap();
    let phi = 50.429f64.to_radians();
    let (sa, ca) = (18.887f64.to_radians().sin(), 18.887f64.to_radians().cos());
    let first_order = phi.tan() * (sa * 0.211 + ca * 0.301);
    let err = azimuth_error_deg(a.azimuth_rad.to_degrees(), 18.887);
    // First order in a 0.005 rad tilt: the second-order rest is about τ·tan φ of it.
    assert!(
        (err - first_order).abs() < 0.01 * first_order,
        "{err} vs {first_order}"
    );
}

fn slow_tests() -> bool {
    if std::env::var_os("GYROCOMPASS_QUICK_TESTS").is_some() {
        return false;
    }
    !cfg!(debug_assertions) || std::env::var_os("GYROCOMPASS_SLOW_TESTS").is_some()
}

/// Fixed-seed Monte Carlo of `cvg43-paper` on the designed schedule: without the tilt columns
/// GLS's mean error is the tilt's +0.43°; with accelerometers and the latitude known it is
/// within four standard errors of zero (and so within 0.2 σ_A, the goal, at these
/// sample sizes), and its RMS within 1.1 σ_A of the prediction.
#[test]
fn cvg43_paper_tilt_error_is_removed() {
    let n: u64 = if slow_tests() { 4_000 } else { 1_000 };
    let cyclogram = Cyclogram::from_path(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/designed-cvg43.cyclogram.toml"
    )))
    .unwrap();
    let run = |tilt: bool| {
        let mut model = preset::cvg43_paper();
        if tilt {
            model.tilt_sensor = Some(tilt_sensor::for_preset(
                "cvg43-paper",
                TiltSensorKind::Accelerometer,
            ));
        }
        let noise = NoiseModel::from_sim_model(&model);
        let options = ScheduleOptions::from_sim_model(&model, Reduction::Mean, 60.0, 0.0);
        let geometry = Geometry {
            latitude_deg: model.site.latitude_deg,
            azimuth_deg: model.site.azimuth_deg,
            scale_h: model.sensor.scale_h,
            scale_v: model.sensor.scale_v,
        };
        let setup = Setup::new(&cyclogram, &noise, &options)
            .unwrap()
            .with_tilt_noise(&noise, &geometry)
            .unwrap();
        let predicted = setup.prediction(&geometry).crlb.azimuth_sigma_deg;
        let config = Config {
            model,
            cyclogram: cyclogram.clone(),
            runs: n,
            seed: 20_261_215,
            estimators: vec![Estimator::Gls],
            dwell: DwellOptions {
                reduction: Reduction::Mean,
                min_dwell_s: 0.0,
                ..DwellOptions::default()
            },
            gls: Some(setup.gls),
            carousel_gls: None,
            known_latitude: true,
        };
        (montecarlo::run(&config, &|| ()).unwrap(), predicted)
    };
    let (level, _) = run(false);
    assert!(level.estimators[0].azimuth_error_mean_deg > 0.3);
    let (mc, predicted) = run(true);
    let e = &mc.estimators[0];
    let se = e.azimuth_error_std_deg / (n as f64).sqrt();
    assert!(
        e.azimuth_error_mean_deg.abs() < 4.0 * se,
        "mean {}",
        e.azimuth_error_mean_deg
    );
    let rel = 4.0 / (2.0 * (n as f64 - 1.0)).sqrt();
    assert!(
        e.azimuth_error_rms_deg < 1.1 * predicted * (1.0 + rel),
        "RMS {} vs predicted σ_A {predicted}",
        e.azimuth_error_rms_deg
    );
}
