//! The analytic prediction against Monte Carlo of full simulated cycles, for white, flicker and
//! random-walk noise separately, and the thread-count independence of the Monte
//! Carlo.
//!
//! Tolerances come from the number of runs: the sample standard deviation of n normal values
//! has a relative standard error 1/√(2(n − 1)); the checks allow four of those. The prediction
//! is first order in the dwell errors, whose size here (≤ 0.3 °/h against a 20 °/h signal)
//! makes the second-order terms a fraction of a per cent.

use gyrocompass_accuracy::estimators::Estimator;
use gyrocompass_accuracy::montecarlo::{self, Config, McResult};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::predict::{Geometry, Prediction, Setup};
use gyrocompass_accuracy::schedule::ScheduleOptions;
use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::reduction::Reduction;
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::{preset, Model};

/// Runs per noise type: 0.2 ms of CPU each in release.
fn runs() -> u64 {
    if slow_tests() {
        10_000
    } else {
        2_500
    }
}

/// Four relative standard errors of a sample standard deviation of n values.
fn tolerance(n: u64) -> f64 {
    4.0 / (2.0 * (n as f64 - 1.0)).sqrt()
}

const ESTIMATORS: [Estimator; 4] = [
    Estimator::Paper,
    Estimator::Lsq(BiasModel::ConstHv),
    Estimator::Lsq(BiasModel::Linear),
    Estimator::Gls,
];

fn model(edit: impl Fn(&mut Model)) -> Model {
    let mut m = preset::ideal();
    edit(&mut m);
    m
}

fn run(
    model: &Model,
    cyclogram: &Cyclogram,
    runs: u64,
    reduction: Reduction,
) -> (McResult, Prediction) {
    let noise = NoiseModel::from_sim_model(model);
    let options = ScheduleOptions::from_sim_model(model, reduction, 60.0, 0.0);
    let setup = Setup::new(cyclogram, &noise, &options).unwrap();
    let geometry = Geometry {
        latitude_deg: model.site.latitude_deg,
        azimuth_deg: model.site.azimuth_deg,
        scale_h: model.sensor.scale_h,
        scale_v: model.sensor.scale_v,
    };
    let prediction = setup.prediction(&geometry);
    let config = Config {
        model: model.clone(),
        cyclogram: cyclogram.clone(),
        runs,
        seed: 20_261_213,
        estimators: ESTIMATORS.to_vec(),
        dwell: DwellOptions {
            reduction,
            min_dwell_s: 0.0,
            ..DwellOptions::default()
        },
        gls: Some(setup.gls),
        carousel_gls: None,
        known_latitude: false,
    };
    (montecarlo::run(&config, &|| ()).unwrap(), prediction)
}

/// Checks every estimator's σ_A, σ_φ and mean against the prediction; returns the run.
fn check(label: &str, model: &Model, reduction: Reduction) -> (McResult, Prediction) {
    let n = runs();
    let (mc, p) = run(model, &Cyclogram::paper(), n, reduction);
    for e in &mc.estimators {
        assert_eq!(e.runs_ok, n, "{label} {}", e.name);
        let pred = p.estimators.iter().find(|x| x.name == e.name).unwrap();
        let ratio = e.azimuth_error_std_deg / pred.azimuth_sigma_deg.unwrap();
        assert!(
            (ratio - 1.0).abs() < tolerance(n),
            "{label} {}: σ_A {} vs predicted {} ({ratio:.3})",
            e.name,
            e.azimuth_error_std_deg,
            pred.azimuth_sigma_deg.unwrap()
        );
        let ratio = e.latitude_error_std_deg.unwrap() / pred.latitude_sigma_deg.unwrap();
        assert!(
            (ratio - 1.0).abs() < tolerance(n),
            "{label} {}: σ_φ ratio {ratio:.3}",
            e.name
        );
        // Unbiased: the mean within four standard errors.
        let se = e.azimuth_error_std_deg / (n as f64).sqrt();
        assert!(
            e.azimuth_error_mean_deg.abs() < 4.0 * se,
            "{label} {}: mean",
            e.name
        );
    }
    (mc, p)
}

#[test]
fn white_noise_matches_prediction_and_gls_the_bound() {
    let m = model(|m| m.sensor.arw_deg_per_rt_h = 0.01);
    let (mc, p) = check("white", &m, Reduction::Mean);
    let n = runs();
    let gls = mc.estimators.iter().find(|e| e.name == "gls").unwrap();
    let ratio = gls.azimuth_error_std_deg / p.crlb.azimuth_sigma_deg;
    assert!((ratio - 1.0).abs() < tolerance(n), "GLS / CRLB = {ratio}");
}

#[test]
fn white_noise_through_the_paper_reduction_matches_prediction() {
    let m = model(|m| m.sensor.arw_deg_per_rt_h = 0.01);
    let _ = check("white, paper reduction", &m, Reduction::Paper);
}

#[test]
fn flicker_matches_prediction() {
    let m = model(|m| {
        m.sensor.arw_deg_per_rt_h = 0.001;
        m.sensor.bias_instability_dph = 0.05;
    });
    let _ = check("flicker", &m, Reduction::Mean);
}

#[test]
fn random_walk_matches_prediction() {
    let m = model(|m| {
        m.sensor.arw_deg_per_rt_h = 0.001;
        m.sensor.rrw_dph_per_rt_h = 0.3;
    });
    let _ = check("random walk", &m, Reduction::Mean);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let m = model(|m| {
        m.sensor.arw_deg_per_rt_h = 0.01;
        m.sensor.bias_instability_dph = 0.02;
    });
    let go = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&m, &Cyclogram::paper(), 64, Reduction::Paper).0)
    };
    assert_eq!(go(1), go(3));
}

/// The recorded `cvg43-paper` claims of docs/accuracy.md §6 at a smaller n: GLS within 1.2× of
/// its bound on the paper's cyclogram and on the designed one, and GLS on the designed schedule
/// at least 3× below eq. 2 on the paper's cyclogram in the same total time.
#[test]
fn cvg43_paper_designed_schedule_and_gls_against_the_bound() {
    let n = runs() / 2;
    let m = preset::cvg43_paper();
    let designed = Cyclogram::from_path(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/designed-cvg43.cyclogram.toml"),
    )
    .unwrap();
    let paper_span = gyrocompass_accuracy::design::paper_span_s(&ScheduleOptions::default());
    let d = gyrocompass_accuracy::schedule::Schedule::new(&designed, &ScheduleOptions::default())
        .unwrap();
    let first = d.dwells[0].first_s;
    let span = d.dwells.last().unwrap().last_s() + 1.0 - first;
    assert!(span <= paper_span + 1e-9, "{span} > {paper_span}");
    let (on_paper, p_paper) = run(&m, &Cyclogram::paper(), n, Reduction::Mean);
    let (on_designed, p_designed) = run(&m, &designed, n, Reduction::Mean);
    let std = |r: &McResult, name: &str| {
        r.estimators
            .iter()
            .find(|e| e.name == name)
            .unwrap()
            .azimuth_error_std_deg
    };
    // The goal ratios are far from the measured ones (1.01, 1.04; 5.3×), so the sampling
    // error (≈ 2 % at n = 1 250) cannot flip them.
    assert!(std(&on_paper, "gls") / p_paper.crlb.azimuth_sigma_deg < 1.2);
    assert!(std(&on_designed, "gls") / p_designed.crlb.azimuth_sigma_deg < 1.2);
    assert!(std(&on_paper, "paper") / std(&on_designed, "gls") > 3.0);
}

/// The long checks run in release builds (the README's `cargo test --workspace --release`) and
/// in debug builds only with `GYROCOMPASS_SLOW_TESTS=1`; `GYROCOMPASS_QUICK_TESTS=1` skips them.
fn slow_tests() -> bool {
    if std::env::var_os("GYROCOMPASS_QUICK_TESTS").is_some() {
        return false;
    }
    !cfg!(debug_assertions) || std::env::var_os("GYROCOMPASS_SLOW_TESTS").is_some()
}
