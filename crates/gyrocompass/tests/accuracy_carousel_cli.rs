//! CLI tests of the carousel prediction (`predict --cyclogram` with a `rotation`) and of
//! `design --compare-carousel`: the JSON fields, white-noise closed forms computed here by hand,
//! the written carousel cyclogram read back, and the exit codes.

mod common;

use serde::Deserialize;

#[derive(Debug, Deserialize)]
struct EstimatorSigma {
    name: String,
    azimuth_sigma_deg: Option<f64>,
    latitude_sigma_deg: Option<f64>,
    azimuth_sigma_over_crlb: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Crlb {
    bias_model: String,
    azimuth_sigma_deg: f64,
    latitude_sigma_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CarouselInfo {
    rate_dps: f64,
    start_deg: f64,
    revolutions: u32,
    rotation_s: f64,
    bins: usize,
    samples_per_bin: usize,
    bin_deg: f64,
    bin_sigma_dph: f64,
    static_dwells: usize,
}

#[derive(Debug, Deserialize)]
struct PredictJson {
    estimators: Vec<EstimatorSigma>,
    crlb: Crlb,
    dwell_sigma_dph: Vec<f64>,
    measurement_s: f64,
    cycle_s: f64,
    cyclogram: String,
    carousel: CarouselInfo,
}

/// Earth rate, °/h (sidereal, docs/method.md §1).
const OMEGA_DPH: f64 = 15.041_067;

/// Ω above is rounded to 8 digits (3·10⁻⁸ relative); the binary's is 7.292115·10⁻⁵ rad/s.
const CLOSED_FORM: f64 = 1e-6;

/// sinc(x) = sin x / x.
fn sinc(x: f64) -> f64 {
    x.sin() / x
}

/// σ_A of a carousel with white noise N (°/√h) over `rotation_s` with bins of `bin_deg`,
/// degrees: σ(g_x) = √(2q/T)/sinc(δ/2), q = (60 N)², over |g_h| = Ω cos φ.
fn white_carousel_sigma_a_deg(n: f64, rotation_s: f64, bin_deg: f64, latitude_deg: f64) -> f64 {
    let q = (60.0 * n) * (60.0 * n);
    let sx = (2.0 * q / rotation_s).sqrt() / sinc(bin_deg.to_radians() / 2.0);
    (sx / (OMEGA_DPH * latitude_deg.to_radians().cos())).to_degrees()
}

#[test]
fn predict_reads_the_example_carousel_and_gives_the_closed_form() {
    let v = common::run_json(&[
        "predict",
        "--latitude",
        "50.429",
        "--azimuth",
        "18.887",
        "--arw",
        "0.01",
        "--cyclogram",
        "examples/carousel.cyclogram.toml",
        "--format",
        "json",
    ]);
    let p: PredictJson = serde_json::from_value(v).unwrap();
    assert_eq!(p.cyclogram, "carousel-6dps");
    let c = &p.carousel;
    // 6 °/s for 10 turns at 1 Hz: 600 one-sample bins of 6°, then UP and DN.
    assert_eq!((c.rate_dps, c.start_deg, c.revolutions), (6.0, 0.0, 10));
    assert_eq!((c.rotation_s, c.bins, c.samples_per_bin), (600.0, 600, 1));
    assert_eq!((c.bin_deg, c.static_dwells), (6.0, 2));
    // One 1 s sample of N = 0.01 °/√h: 60 N = 0.6 °/h.
    assert!((c.bin_sigma_dph - 0.6).abs() < 1e-12);
    // The 120 s static dwells: 0.6/√120.
    assert_eq!(p.dwell_sigma_dph.len(), 2);
    assert!((p.dwell_sigma_dph[0] - 0.6 / 120f64.sqrt()).abs() < 1e-12);
    assert_eq!(p.measurement_s, 840.0);
    // Spin-up 20 s, 600 s of turning, 10 s up + 3 s settling + 120 s, 15 s + 3 s + 120 s.
    assert_eq!(p.cycle_s, 891.0);
    // By hand: σ_x = √(2·0.36/600)/sinc(3°) = 0.0346569 °/h; |g_h| = Ω cos 50.429° = 9.58157;
    // σ_A = 0.20724°. σ_z = (0.6/√120)/√2, σ_φ² = (cos² φ σ_z² + sin² φ σ_x²)/Ω².
    let sa = white_carousel_sigma_a_deg(0.01, 600.0, 6.0, 50.429);
    assert!((sa - 0.20724).abs() < 1e-5, "{sa}");
    assert!((p.crlb.azimuth_sigma_deg / sa - 1.0).abs() < CLOSED_FORM);
    let phi = 50.429f64.to_radians();
    let sx = (2.0 * 0.36 / 600.0f64).sqrt() / sinc(3f64.to_radians());
    let sz = 0.6 / 120f64.sqrt() / 2f64.sqrt();
    let sp =
        (((phi.cos() * sz).powi(2) + (phi.sin() * sx).powi(2)).sqrt() / OMEGA_DPH).to_degrees();
    assert!((p.crlb.latitude_sigma_deg.unwrap() / sp - 1.0).abs() < CLOSED_FORM);
    assert_eq!(p.crlb.bias_model, "const-hv");
    let names: Vec<&str> = p.estimators.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "paper",
            "lsq-const",
            "lsq-const-hv",
            "lsq-linear",
            "lsq-quadratic",
            "gls"
        ]
    );
    assert!(p.estimators[0].azimuth_sigma_deg.is_none());
    let gls = &p.estimators[5];
    assert_eq!(gls.azimuth_sigma_over_crlb, Some(1.0));
    assert_eq!(gls.latitude_sigma_deg, p.crlb.latitude_sigma_deg);
    // A linear bias costs a little: above the bound.
    assert!(p.estimators[3].azimuth_sigma_over_crlb.unwrap() > 1.0);
}

#[test]
fn predict_table_names_the_rotation_and_an_azimuth_only_carousel_has_no_latitude() {
    let dir = std::env::temp_dir().join(format!("gc-crbrot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("az.cyclogram.toml");
    std::fs::write(
        &path,
        "name = \"az\"\ndwell_s = 60\nrotation = { rate_dps = 2.0, start_deg = 37.0, revolutions = 5 }\nsequence = []\n",
    )
    .unwrap();
    let p = path.to_str().unwrap();
    let text = common::run_text(&[
        "predict",
        "--latitude",
        "40",
        "--arw",
        "0.01",
        "--cyclogram",
        p,
    ]);
    assert!(
        text.contains(
            "carousel 2 °/s, 5 turns from 37° (900 s, 450 bins of 4.000°), then 0 static dwells"
        ),
        "{text}"
    );
    assert!(text.contains("CRLB (const)"), "{text}");
    let v = common::run_json(&[
        "predict",
        "--latitude",
        "40",
        "--arw",
        "0.01",
        "--cyclogram",
        p,
        "--format",
        "json",
    ]);
    let j: PredictJson = serde_json::from_value(v).unwrap();
    // 5° bins hold two 2° samples: δ = 4°. By hand σ_A = √(0.72/900)/sinc(2°)/(Ω cos 40°).
    let sa = white_carousel_sigma_a_deg(0.01, 900.0, 4.0, 40.0);
    assert!((sa - 0.14067).abs() < 1e-4, "{sa}");
    assert!((j.crlb.azimuth_sigma_deg / sa - 1.0).abs() < CLOSED_FORM);
    assert!(j.crlb.latitude_sigma_deg.is_none());
    assert!(j.dwell_sigma_dph.is_empty());
    let csv = common::run_text(&[
        "predict",
        "--latitude",
        "40",
        "--arw",
        "0.01",
        "--cyclogram",
        p,
        "--format",
        "csv",
    ]);
    assert!(csv.lines().any(|l| l.starts_with("crlb,")), "{csv}");
    std::fs::remove_dir_all(&dir).ok();
}

#[derive(Debug, Deserialize)]
struct CarouselCandidate {
    rate_dps: f64,
    revolutions: u32,
    rotation_s: f64,
    static_dwell_s: Vec<f64>,
    span_s: f64,
    azimuth_sigma_deg: f64,
    latitude_sigma_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Comparison {
    carousel: CarouselCandidate,
    evaluated: usize,
    indexing_azimuth_sigma_deg: f64,
    indexing_over_carousel: f64,
    winner: String,
    cyclogram_toml: String,
}

#[derive(Debug, Deserialize)]
struct Best {
    azimuth_sigma_deg: f64,
    dwell_v_s: f64,
}

#[derive(Debug, Deserialize)]
struct DesignJson {
    budget_s: f64,
    best: Best,
    carousel: Comparison,
}

#[test]
fn design_compares_the_carousel_in_the_same_budget() {
    let dir = std::env::temp_dir().join(format!("gc-crbrot-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("carousel.cyclogram.toml");
    let v = common::run_json(&[
        "design",
        "--latitude",
        "45",
        "--arw",
        "0.01",
        "--no-vertical",
        "--compare-carousel",
        "--max-rate",
        "12",
        "--carousel-output",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let d: DesignJson = serde_json::from_value(v).unwrap();
    let c = &d.carousel;
    let k = &c.carousel;
    assert!(d.best.dwell_v_s == 0.0 && k.static_dwell_s.is_empty());
    assert!(k.rate_dps <= 12.0 && k.revolutions >= 1);
    assert!((k.rate_dps * k.rotation_s / 360.0 - f64::from(k.revolutions)).abs() < 1e-9);
    assert!(k.span_s <= d.budget_s);
    assert!(k.latitude_sigma_deg.is_none());
    assert!(c.evaluated >= 8);
    // White noise: the bound is the closed form at the chosen rate's bins (1 Hz: one sample of
    // rate·1 s, or ⌊5°/sample⌋ samples when a sample turns less than 5°).
    let m = (5.0 / k.rate_dps).floor().max(1.0);
    let sa = white_carousel_sigma_a_deg(0.01, k.rotation_s, m * k.rate_dps, 45.0);
    assert!((k.azimuth_sigma_deg / sa - 1.0).abs() < CLOSED_FORM);
    // Indexing loses its moves' time; with white noise the two stay within 15 %.
    assert_eq!(c.indexing_azimuth_sigma_deg, d.best.azimuth_sigma_deg);
    assert!(
        (c.indexing_over_carousel - d.best.azimuth_sigma_deg / k.azimuth_sigma_deg).abs() < 1e-12
    );
    assert!(c.indexing_over_carousel > 1.0 && c.indexing_over_carousel < 1.15);
    assert_eq!(c.winner, "carousel");
    assert!(c.cyclogram_toml.contains("rotation"));
    // The written cyclogram gives the same bound through predict.
    let v = common::run_json(&[
        "predict",
        "--latitude",
        "45",
        "--arw",
        "0.01",
        "--cyclogram",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let p: PredictJson = serde_json::from_value(v).unwrap();
    assert!((p.crlb.azimuth_sigma_deg / k.azimuth_sigma_deg - 1.0).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn flicker_makes_the_carousel_win_by_far() {
    let v = common::run_json(&[
        "design",
        "--latitude",
        "50.429",
        "--arw",
        "0.002",
        "--bias-instability",
        "0.05",
        "--compare-carousel",
        "--format",
        "json",
    ]);
    let d: DesignJson = serde_json::from_value(v).unwrap();
    let c = &d.carousel;
    assert_eq!(c.winner, "carousel");
    assert!(
        c.indexing_over_carousel > 2.0,
        "{}",
        c.indexing_over_carousel
    );
    // The same vertical dwells after the rotation as the best indexing schedule.
    assert_eq!(c.carousel.static_dwell_s, vec![d.best.dwell_v_s; 2]);
    assert!(c.carousel.latitude_sigma_deg.is_some());
}

#[test]
fn bad_carousel_usage_exits_two() {
    for args in [
        &[
            "design",
            "--latitude",
            "45",
            "--arw",
            "0.01",
            "--max-rate",
            "10",
        ][..],
        &[
            "design",
            "--latitude",
            "45",
            "--arw",
            "0.01",
            "--compare-carousel",
            "--max-rate",
            "5000",
        ],
        &[
            "predict",
            "--latitude",
            "45",
            "--bias-instability",
            "0.01",
            "--cyclogram",
            "examples/carousel.cyclogram.toml",
        ],
    ] {
        let out = common::run(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}
