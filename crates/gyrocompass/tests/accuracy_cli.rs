//! CLI tests of `predict`, `montecarlo` and `design`: JSON fields decoded into test-owned
//! types, docs/method.md §6's closed forms, exit codes, and a designed cyclogram that `simulate`
//! and `process` accept.

mod common;

use serde::Deserialize;

#[derive(Debug, Deserialize)]
struct EstimatorSigma {
    name: String,
    azimuth_sigma_deg: Option<f64>,
    latitude_sigma_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Crlb {
    azimuth_sigma_deg: f64,
    latitude_sigma_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct PredictJson {
    estimators: Vec<EstimatorSigma>,
    crlb: Crlb,
    latitude_deg: f64,
    azimuth_deg: f64,
    noise: serde_json::Value,
}

#[derive(Debug, Deserialize)]
struct McEstimator {
    name: String,
    azimuth_error_mean_deg: f64,
    azimuth_error_std_deg: f64,
    azimuth_error_q95_deg: f64,
    latitude_error_mean_deg: Option<f64>,
    latitude_error_std_deg: Option<f64>,
    predicted_azimuth_sigma_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct McJson {
    runs: u64,
    seed: u64,
    estimators: Vec<McEstimator>,
    crlb: Option<Crlb>,
}

/// Earth rate, °/h (sidereal, docs/method.md §1).
const OMEGA_DPH: f64 = 15.041_067;

/// The closed forms against central differences (see the library's tests).
const CLOSED_FORM: f64 = 1e-6;

#[test]
fn predict_white_noise_is_the_closed_form() {
    let p: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "50.429",
        "--azimuth",
        "18.887",
        "--arw",
        "0.01",
        "--format",
        "json",
    ]))
    .unwrap();
    assert_eq!(p.latitude_deg, 50.429);
    assert_eq!(p.azimuth_deg, 18.887);
    assert_eq!(p.noise["arw_deg_per_rt_h"], 0.01);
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
    let sigma_d = 60.0 * 0.01 / 120f64.sqrt();
    let sa = (sigma_d / (2f64.sqrt() * OMEGA_DPH * 50.429f64.to_radians().cos())).to_degrees();
    let sp = (sigma_d / (2f64.sqrt() * OMEGA_DPH)).to_degrees();
    let paper = &p.estimators[0];
    assert!((paper.azimuth_sigma_deg.unwrap() / sa - 1.0).abs() < CLOSED_FORM);
    assert!((paper.latitude_sigma_deg.unwrap() / sp - 1.0).abs() < CLOSED_FORM);
    let gls = &p.estimators[5];
    assert!((gls.azimuth_sigma_deg.unwrap() / p.crlb.azimuth_sigma_deg - 1.0).abs() < 1e-6);
    assert!(p.crlb.latitude_sigma_deg.is_some());
}

#[test]
fn predict_reads_the_allan_fit_json_and_a_noise_toml() {
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("noise.toml");
    std::fs::write(
        &toml,
        "arw_deg_per_rt_h = 0.002\nbias_instability_dph = 0.01\n",
    )
    .unwrap();
    let json = dir.path().join("fit.json");
    std::fs::write(
        &json,
        r#"{"fit":{"quantization_deg":{"value":0,"sigma":0},"arw_deg_per_sqrt_h":{"value":0.002,"sigma":0},
        "bias_instability_dph":{"value":0.01,"sigma":0},"rrw_dph_per_sqrt_h":{"value":0,"sigma":0},
        "rate_ramp_dph_per_h":{"value":0,"sigma":0},"tau_min_s":10,"tau_max_s":10000}}"#,
    )
    .unwrap();
    let a: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "45",
        "--noise",
        toml.to_str().unwrap(),
        "--format",
        "json",
    ]))
    .unwrap();
    let b: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "45",
        "--noise",
        json.to_str().unwrap(),
        "--format",
        "json",
    ]))
    .unwrap();
    assert_eq!(a.crlb.azimuth_sigma_deg, b.crlb.azimuth_sigma_deg);
    // Flicker raises the bound above the white-noise one.
    let white: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "45",
        "--arw",
        "0.002",
        "--format",
        "json",
    ]))
    .unwrap();
    assert!(a.crlb.azimuth_sigma_deg > 1.3 * white.crlb.azimuth_sigma_deg);
}

#[test]
fn bad_usage_and_bad_data_exit_codes() {
    let out = common::run(&["predict", "--latitude", "45"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("gyrocompass: no noise given"), "{err}");
    let out = common::run(&["predict", "--latitude", "95", "--arw", "0.01"]);
    assert_eq!(out.status.code(), Some(2));
    let out = common::run(&[
        "montecarlo",
        "--preset",
        "ideal",
        "--arw",
        "0.01",
        "--estimators",
        "paper,nope",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown estimator \"nope\""));
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "arw_deg_per_rt_h = \"x\"\n").unwrap();
    let out = common::run(&[
        "predict",
        "--latitude",
        "45",
        "--noise",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("gyrocompass: ") && err.contains("bad.toml"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1);
}

#[test]
fn montecarlo_json_is_the_same_for_any_thread_count() {
    let args = |threads: &'static str| {
        [
            "montecarlo",
            "--preset",
            "ideal",
            "--arw",
            "0.01",
            "--runs",
            "300",
            "--seed",
            "7",
            "--threads",
            threads,
            "--format",
            "json",
        ]
    };
    let mut one = common::run_json(&args("1"));
    let mut two = common::run_json(&args("2"));
    for v in [&mut one, &mut two] {
        let o = v.as_object_mut().unwrap();
        for k in ["threads", "elapsed_s", "cycles_per_s"] {
            o.remove(k);
        }
    }
    assert_eq!(one, two);
    let mc: McJson = serde_json::from_value(one).unwrap();
    assert_eq!((mc.runs, mc.seed), (300, 7));
    assert_eq!(mc.estimators.len(), 6);
    let crlb = mc.crlb.unwrap();
    // Four standard errors of a sample σ of 300 values.
    let tol = 4.0 / (2.0f64 * 299.0).sqrt();
    for e in &mc.estimators {
        let pred = e.predicted_azimuth_sigma_deg.unwrap();
        assert!(
            (e.azimuth_error_std_deg / pred - 1.0).abs() < tol,
            "{}: {} vs {pred}",
            e.name,
            e.azimuth_error_std_deg
        );
        assert!(e.azimuth_error_q95_deg > e.azimuth_error_std_deg);
        assert!(e.azimuth_error_mean_deg.abs() < 4.0 * pred / 300f64.sqrt());
        assert!(e.latitude_error_mean_deg.is_some() && e.latitude_error_std_deg.is_some());
    }
    let gls = mc.estimators.iter().find(|e| e.name == "gls").unwrap();
    assert!((gls.azimuth_error_std_deg / crlb.azimuth_sigma_deg - 1.0).abs() < tol);
}

#[test]
fn montecarlo_csv_has_one_row_per_estimator() {
    let out = common::run(&[
        "montecarlo",
        "--preset",
        "ideal",
        "--arw",
        "0.01",
        "--runs",
        "20",
        "--estimators",
        "paper,gls",
        "--format",
        "csv",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0].starts_with("name,runs_ok,azimuth_error_mean_deg,azimuth_error_std_deg"));
    assert!(lines[1].starts_with("paper,20,"));
    assert!(lines[2].starts_with("gls,20,"));
}

#[test]
fn designed_cyclogram_beats_the_paper_and_runs_through_simulate_and_process() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("designed.toml");
    let j = common::run_json(&[
        "design",
        "--latitude",
        "50.429",
        "--preset",
        "cvg43-paper",
        "-o",
        file.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let best = j["best"]["azimuth_sigma_deg"].as_f64().unwrap();
    let paper = j["paper"]["azimuth_sigma_deg"].as_f64().unwrap();
    assert!(best < paper, "{best} vs {paper}");
    assert!(j["best"]["span_s"].as_f64().unwrap() <= j["budget_s"].as_f64().unwrap() + 1e-9);
    let sim = dir.path().join("sim");
    let out = common::run(&[
        "simulate",
        "--preset",
        "cvg43-paper",
        "--cyclogram",
        file.to_str().unwrap(),
        "--power-ons",
        "1",
        "--cycles",
        "2",
        "-o",
        sim.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = common::run_json(&[
        "process",
        sim.join("power-on-1.csv").to_str().unwrap(),
        "--cyclogram",
        file.to_str().unwrap(),
        "--latitude",
        "50.429",
        "--min-dwell",
        "10",
        "--format",
        "json",
    ]);
    let cycles = report["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 2);
    assert!(cycles.iter().all(|c| c["complete"] == true));
}

#[test]
fn process_with_gls_on_white_noise_is_least_squares_with_the_noise_sigma() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("white.toml");
    std::fs::write(&model, "[sensor]\narw_deg_per_rt_h = 0.01\n").unwrap();
    let noise = dir.path().join("noise.toml");
    std::fs::write(&noise, "arw_deg_per_rt_h = 0.01\n").unwrap();
    let sim = dir.path().join("sim");
    let out = common::run(&[
        "simulate",
        "--preset",
        "ideal",
        "--model",
        model.to_str().unwrap(),
        "--cycles",
        "3",
        "-o",
        sim.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = sim.join("power-on-1.csv");
    let base = [
        "process",
        log.to_str().unwrap(),
        "--latitude",
        "50.429",
        "--reduction",
        "mean",
        "--format",
        "json",
    ];
    let mut gls_args = base.to_vec();
    gls_args.extend(["--estimator", "gls", "--noise", noise.to_str().unwrap()]);
    let gls = common::run_json(&gls_args);
    let mut lsq_args = base.to_vec();
    lsq_args.extend(["--estimator", "lsq-const-hv"]);
    let lsq = common::run_json(&lsq_args);
    assert_eq!(gls["estimator"], "gls");
    assert_eq!(gls["summary"]["estimator"], "gls");
    let p: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "50.429",
        "--azimuth",
        "18.887",
        "--arw",
        "0.01",
        "--format",
        "json",
    ]))
    .unwrap();
    for (g, l) in gls["cycles"]
        .as_array()
        .unwrap()
        .iter()
        .zip(lsq["cycles"].as_array().unwrap())
    {
        let (g, l) = (&g["headline"], &l["headline"]);
        assert_eq!(g["estimator"], "gls");
        // Equal white weights: GLS is ordinary least squares.
        let d = g["azimuth_deg"].as_f64().unwrap() - l["azimuth_deg"].as_f64().unwrap();
        assert!(d.abs() < 1e-9, "{d}");
        // Its σ is the noise model's, the bound at the estimate (close to the truth).
        let s = g["azimuth_sigma_deg"].as_f64().unwrap();
        assert!((s / p.crlb.azimuth_sigma_deg - 1.0).abs() < 0.05, "{s}");
    }
    let out = common::run(&["process", log.to_str().unwrap(), "--estimator", "gls"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--estimator gls needs --noise FILE"));
}

/// Issue 11 §2: `--estimator gls` is a first-class estimator of the session, so the options echo
/// says `gls` like the headline and the statistics (it said `lsq-const-hv`).
#[test]
fn process_with_gls_echoes_gls_in_the_options() {
    let log = common::repo_root().join("examples/paper-campaign.csv");
    let noise = common::repo_root().join("examples/cvg43-paper.noise.toml");
    let report = common::run_json(&[
        "process",
        log.to_str().unwrap(),
        "--latitude",
        "50.429",
        "--estimator",
        "gls",
        "--noise",
        noise.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(report["estimator"], "gls");
    assert_eq!(report["summary"]["estimator"], "gls");
    assert_eq!(report["input"]["options"]["estimator"], "gls");
    for s in report["series"].as_array().unwrap() {
        assert_eq!(s["estimator"], "gls");
    }
    for c in report["cycles"].as_array().unwrap() {
        assert_eq!(c["headline"]["estimator"], "gls");
    }
}

#[test]
fn predict_takes_the_noise_that_allan_fits_from_a_static_record() {
    let dir = tempfile::tempdir().unwrap();
    let cyclogram = dir.path().join("static.toml");
    std::fs::write(
        &cyclogram,
        "dwell_s = 20000.0\nsequence = [\"U1\"]\n[positions]\nU1 = { theta_deg = 0.0 }\n",
    )
    .unwrap();
    let model = dir.path().join("m.toml");
    std::fs::write(
        &model,
        "[sensor]\narw_deg_per_rt_h = 0.01\nbias_instability_dph = 0.02\n[campaign]\npower_ons = 1\ncycles_per_power_on = 1\n",
    )
    .unwrap();
    let sim = dir.path().join("sim");
    let out = common::run(&[
        "simulate",
        "--preset",
        "ideal",
        "--model",
        model.to_str().unwrap(),
        "--cyclogram",
        cyclogram.to_str().unwrap(),
        "-o",
        sim.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = common::run(&[
        "allan",
        sim.join("power-on-1.csv").to_str().unwrap(),
        "--fit",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fit = dir.path().join("fit.json");
    std::fs::write(&fit, &out.stdout).unwrap();
    let p: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "50",
        "--noise",
        fit.to_str().unwrap(),
        "--format",
        "json",
    ]))
    .unwrap();
    // The fitted N is within a few per cent of 0.01 (20 000 samples) and the flicker adds to it.
    let n = p.noise["arw_deg_per_rt_h"].as_f64().unwrap();
    assert!((n / 0.01 - 1.0).abs() < 0.2, "{n}");
    assert!(p.noise["bias_instability_dph"].as_f64().unwrap() > 0.0);
    let white: PredictJson = serde_json::from_value(common::run_json(&[
        "predict",
        "--latitude",
        "50",
        "--arw",
        "0.01",
        "--format",
        "json",
    ]))
    .unwrap();
    assert!(p.crlb.azimuth_sigma_deg > white.crlb.azimuth_sigma_deg);
}

#[test]
fn montecarlo_and_design_tables_name_the_systematic_error() {
    let text = common::run_text;
    let mc = text(&[
        "montecarlo",
        "--preset",
        "cvg43-paper",
        "--runs",
        "200",
        "--seed",
        "1",
        "--estimators",
        "paper,gls",
    ]);
    assert!(
        mc.contains("A mean err °") && mc.contains("φ mean err °"),
        "{mc}"
    );
    // The tilted table and misaligned axis of cvg43-paper bias the azimuth by ~0.4°, well
    // beyond 3 standard errors of 200 runs (σ_A ≈ 0.2–0.3°): a line says so in units of σ.
    let line = mc
        .lines()
        .find(|l| l.contains("systematic error of paper: azimuth +0."))
        .unwrap_or_else(|| panic!("no systematic line: {mc}"));
    assert!(line.contains(" σ_A"), "{line}");
    assert!(
        mc.contains("systematic terms of the model: tilt_x_deg = 0.211"),
        "{mc}"
    );
    // White noise only: no systematic terms, and (for this seed) no mean error beyond 3
    // standard errors.
    let ideal = text(&[
        "montecarlo",
        "--preset",
        "ideal",
        "--arw",
        "0.01",
        "--runs",
        "200",
        "--seed",
        "1",
    ]);
    assert!(!ideal.contains("systematic terms of the model"), "{ideal}");
    assert!(!ideal.contains("systematic error of"), "{ideal}");

    let design = text(&["design", "--latitude", "50.429", "--preset", "cvg43-paper"]);
    assert!(
        design.contains("the model also has systematic terms (tilt_x_deg"),
        "{design}"
    );
    let design = text(&["design", "--latitude", "50.429", "--arw", "0.01"]);
    assert!(!design.contains("systematic terms"), "{design}");
}
