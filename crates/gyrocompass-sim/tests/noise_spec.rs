//! Each noise term against its specification, on long static records, with tolerances from
//! the sample size: the Allan deviation's confidence interval from Greenhall's
//! equivalent degrees of freedom (`gyrocompass-allan`), or the standard error of a variance.

mod common;

use gyrocompass_allan::{analyse, Kind, Options, PhaseRecord, TauSet};
use gyrocompass_sim::model::{GaussMarkov, Model, RippleShape};
use gyrocompass_sim::{noise, preset, writer::Layout};

/// Confidence of the Allan-deviation intervals the spec must fall in: 99.9 % (≈ 3.3σ), so a
/// correct model fails one check in a thousand, and with fixed seeds never flakes.
const CONFIDENCE: f64 = 0.999;

/// Length of every static record, s.
const RECORD_S: f64 = 200_000.0;

fn quiet(rate_hz: f64) -> Model {
    let mut m = preset::ideal();
    m.output.rate_hz = rate_hz;
    m.output.internal_rate_hz = rate_hz.max(m.output.internal_rate_hz);
    m.campaign.cycles_per_power_on = 1;
    m
}

/// The dwell rows of a static record of `model`.
fn record(model: &Model, seed: u64) -> Vec<f64> {
    let dir = tempfile::tempdir().unwrap();
    let c = common::static_cyclogram(RECORD_S);
    let w = common::simulate(dir.path(), model, &c, seed, Layout::default());
    common::dwell_rates(&w.logs[0])
}

/// Asserts that `expected(τ)` lies in the 99.9 % interval of the overlapping ADEV at each τ,
/// widened by the relative `model_tol` where the model itself is only approximately flat.
fn assert_adev(
    y: Vec<f64>,
    rate_hz: f64,
    taus: &[f64],
    expected: impl Fn(f64) -> f64,
    model_tol: f64,
) {
    let record = PhaseRecord::from_rate(y, 1.0 / rate_hz).unwrap();
    let options = Options {
        kind: Kind::Oadev,
        taus: TauSet::Explicit(taus.to_vec()),
        extra_confidence: Some(CONFIDENCE),
    };
    let rows = analyse(&record, &options, &|_| {}).unwrap();
    assert_eq!(rows.len(), taus.len());
    for r in rows {
        let (lo, hi) = r.ci_extra.unwrap();
        let e = expected(r.tau_s);
        assert!(
            e >= lo * (1.0 - model_tol) && e <= hi * (1.0 + model_tol),
            "τ = {} s: ADEV {} (99.9 % CI {lo}..{hi}) vs spec {e}",
            r.tau_s,
            r.deviation
        );
    }
}

#[test]
fn white_rate_noise_has_the_stated_arw() {
    let n = 0.1; // °/√h
    let rate_hz = 10.0;
    let mut m = quiet(rate_hz);
    m.sensor.arw_deg_per_rt_h = n;
    let y = record(&m, 1);
    // IEEE 952: σ(τ) = N/√τ with τ in hours, i.e. 60 N/√τ_s in °/h.
    assert_adev(
        y,
        rate_hz,
        &[0.1, 1.0, 10.0, 100.0, 1000.0],
        |tau| 60.0 * n / tau.sqrt(),
        0.0,
    );
}

/// Flatness of the flicker bank's Allan deviation inside its band (three Gauss–Markov
/// components per decade; see `noise::flicker_bank`'s unit test).
const FLICKER_FLATNESS: f64 = 0.1;

#[test]
fn bias_instability_floor_is_near_b() {
    let b = 0.05; // °/h
    let mut m = quiet(1.0);
    m.sensor.bias_instability_dph = b;
    m.sensor.flicker_tau_min_s = 10.0;
    m.sensor.flicker_tau_max_s = 10_000.0;
    let y = record(&m, 2);
    assert_adev(
        y,
        1.0,
        &[100.0, 300.0, 1000.0, 3000.0],
        |_| b,
        FLICKER_FLATNESS,
    );
}

#[test]
fn rate_random_walk_has_the_stated_slope() {
    let k = 2.0; // °/h/√h
    let mut m = quiet(1.0);
    m.sensor.rrw_dph_per_rt_h = k;
    let y = record(&m, 3);
    // IEEE 952: σ(τ) = K √(τ/3) with τ in hours.
    assert_adev(
        y,
        1.0,
        &[100.0, 1000.0, 10_000.0],
        |tau| k * (tau / 3600.0 / 3.0).sqrt(),
        0.0,
    );
}

#[test]
fn gauss_markov_has_the_stated_allan_curve() {
    let (sigma, tau_c) = (1.0, 200.0);
    let mut m = quiet(1.0);
    m.sensor.gauss_markov = vec![GaussMarkov {
        sigma_dph: sigma,
        tau_s: tau_c,
    }];
    let y = record(&m, 4);
    assert_adev(
        y,
        1.0,
        &[10.0, 100.0, 1000.0],
        |tau| noise::gauss_markov_allan_variance(sigma, tau_c, tau).sqrt(),
        0.0,
    );
}

#[test]
fn square_ripple_has_its_amplitude_at_1_s_and_cancels_in_a_minute() {
    let mut m = quiet(1.0);
    m.sensor.ripple_amplitude_dph = 253.0;
    m.sensor.ripple_shape = RippleShape::Square;
    let y = record(&m, 5);
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let std = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (y.len() - 1) as f64).sqrt();
    // ±a alternation: sample std a·√(n/(n − 1)), to the rounding of the sums.
    let n = y.len() as f64;
    let expected = 253.0 * (n / (n - 1.0)).sqrt();
    assert!(
        (std - expected).abs() < 1e-9 * expected,
        "{std} vs {expected}"
    );
    // Every 1-min average is the Earth-rate projection alone (the rest of the ideal gyro).
    for w in y.windows(60).step_by(7) {
        assert!((w.iter().sum::<f64>() / 60.0 - mean).abs() < 1e-9);
    }
}

#[test]
fn quantization_puts_every_value_on_the_grid() {
    let mut m = quiet(1.0);
    m.sensor.arw_deg_per_rt_h = 0.5;
    m.output.quantization_dph = 0.01;
    let y = record(&m, 6);
    assert!(y
        .iter()
        .all(|v| ((v / 0.01) - (v / 0.01).round()).abs() < 1e-6));
}
