//! Carousel logs through the real binary: a CSV written here, its azimuth worked out by hand, the
//! JSON's `carousel` block, the table, and the refusals and errors (one line, exit 1 for bad
//! data, 2 for bad usage).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde::Deserialize;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn fails(args: &[&str], code: i32) -> String {
    let o = run(args);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {o:?}");
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    err
}

#[derive(Debug, Deserialize)]
struct Report {
    estimator: String,
    cycles: Vec<Cycle>,
    summary: Summary,
    input: Input,
}

#[derive(Debug, Deserialize)]
struct Summary {
    cycles: usize,
    azimuth_mean_deg: f64,
}

#[derive(Debug, Deserialize)]
struct Input {
    files: Vec<File>,
}

#[derive(Debug, Deserialize)]
struct File {
    rows: u64,
    rows_turning: Option<u64>,
}

#[derive(Debug, Deserialize)]
struct Cycle {
    complete: bool,
    azimuth_deg: Option<f64>,
    lsq: Option<Lsq>,
    carousel: Option<Carousel>,
    headline: Headline,
}

#[derive(Debug, Deserialize)]
struct Lsq {
    azimuth_deg: f64,
    bias_dph: f64,
    sigma_source: Option<String>,
}

#[derive(Debug, Deserialize)]
struct Headline {
    estimator: String,
    azimuth_deg: Option<f64>,
    latitude_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Carousel {
    revolutions: u32,
    revolutions_requested: u32,
    mean_rate_dps: f64,
    samples: u64,
    samples_unused: u64,
    dwells: usize,
    amplitude_dph: Option<f64>,
    iq_i_dph: Option<f64>,
    iq_q_dph: Option<f64>,
    iq_azimuth_deg: Option<f64>,
    iq_amplitude_dph: Option<f64>,
    residual_sigma_dph: Option<f64>,
    azimuth_sigma_batch_deg: Option<f64>,
    sigma_source: String,
    revolution_azimuths_deg: Vec<f64>,
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "gyrocompass-carousel-{name}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Turns at 90 °/s sampled once a second: four rows a turn, at θ = 0, 90, 180, 270°, with rates
/// −31, −45, −45, −31 °/h. By hand: G_x = (r(0) − r(180))/2 = 7, G_y = (r(90) − r(270))/2 = −7,
/// so A = atan2(−G_y, G_x) = atan2(7, 7) = 45° and the bias is the mean, −38 °/h. A row is the
/// mean rate over its interval (the log contract), a quarter turn here, so the Earth-rate
/// components are those differences over sinc(45°) = sin(π/4)/(π/4) = 0.900316: G_x = 7.775,
/// |g_h| = 7√2/0.900316 = 10.9956 °/h.
fn write_log(d: &Path, turns: usize, angle: bool) -> PathBuf {
    let mut text = String::from(if angle {
        "time_s,rate_dph,position,table_azimuth_deg\n"
    } else {
        "time_s,rate_dph,position\n"
    });
    let rates = [-31.0, -45.0, -45.0, -31.0];
    for i in 0..4 * turns {
        let theta = 90 * (i % 4);
        if angle {
            text += &format!("{i},{},ROT,{theta}\n", rates[i % 4]);
        } else {
            text += &format!("{i},{},ROT\n", rates[i % 4]);
        }
    }
    let path = d.join(if angle { "log.csv" } else { "log-noangle.csv" });
    std::fs::write(&path, text).unwrap();
    path
}

fn write_cyclogram(d: &Path) -> PathBuf {
    let path = d.join("carousel.toml");
    std::fs::write(
        &path,
        "name = \"c90\"\ndwell_s = 60.0\nrotation = { rate_dps = 90.0, revolutions = 3 }\nsequence = []\n",
    )
    .unwrap();
    path
}

/// The example carousel cyclogram.
const EXAMPLE_CAROUSEL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../examples/carousel.cyclogram.toml"
);

/// Simulates two cycles of the example carousel with `preset` into `d/sim` (`extra` flags
/// added); returns the directory and its logs, sorted.
fn simulate_example(d: &Path, preset: &str, extra: &[&str]) -> (PathBuf, Vec<PathBuf>) {
    let out = d.join("sim");
    let mut args = vec![
        "simulate",
        "--preset",
        preset,
        "--cyclogram",
        EXAMPLE_CAROUSEL,
        "--cycles",
        "2",
        "--force",
        "-o",
        s(&out),
    ];
    args.extend_from_slice(extra);
    ok(&args);
    let mut logs: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    logs.sort();
    (out, logs)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_carousel_log_gives_the_azimuth_worked_out_by_hand() {
    let d = dir("hand");
    let cyc = write_cyclogram(&d);
    for angle in [true, false] {
        let log = write_log(&d, 3, angle);
        let out = ok(&[
            "process",
            s(&log),
            "--cyclogram",
            s(&cyc),
            "--format",
            "json",
        ]);
        let r: Report = serde_json::from_str(&out).unwrap();
        assert_eq!(r.estimator, "lsq-const-hv");
        assert_eq!(r.cycles.len(), 1);
        let c = &r.cycles[0];
        assert!(c.complete);
        assert_eq!(c.azimuth_deg, None, "the paper's closed forms are null");
        assert_eq!(c.headline.estimator, "lsq-const-hv");
        assert!((c.headline.azimuth_deg.unwrap() - 45.0).abs() < 1e-9);
        assert_eq!(c.headline.latitude_deg, None, "no vertical information");
        let l = c.lsq.as_ref().unwrap();
        assert!((l.azimuth_deg - 45.0).abs() < 1e-9);
        assert!((l.bias_dph + 38.0).abs() < 1e-9);
        assert_eq!(l.sigma_source.as_deref(), Some("batch-means"));
        let k = c.carousel.as_ref().unwrap();
        assert_eq!((k.revolutions, k.revolutions_requested), (3, 3));
        assert_eq!((k.samples, k.samples_unused, k.dwells), (12, 0, 0));
        assert!((k.mean_rate_dps - 90.0).abs() < 1e-9);
        let quarter = std::f64::consts::FRAC_PI_4;
        let g = 7.0 / (quarter.sin() / quarter);
        let gh = g * 2f64.sqrt();
        assert!((k.amplitude_dph.unwrap() - gh).abs() < 1e-9);
        assert!((k.iq_i_dph.unwrap() - g).abs() < 1e-9);
        assert!((k.iq_q_dph.unwrap() + g).abs() < 1e-9);
        assert!((k.iq_azimuth_deg.unwrap() - 45.0).abs() < 1e-9);
        assert!((k.iq_amplitude_dph.unwrap() - gh).abs() < 1e-9);
        assert!(k.residual_sigma_dph.unwrap() < 1e-6);
        assert!(k.azimuth_sigma_batch_deg.unwrap() < 1e-9);
        assert_eq!(k.sigma_source, "batch-means");
        assert_eq!(k.revolution_azimuths_deg.len(), 3);
        assert!((r.summary.azimuth_mean_deg - 45.0).abs() < 1e-9);
        assert_eq!(r.input.files[0].rows, 12);
        assert_eq!(r.input.files[0].rows_turning, Some(12));
    }
}

#[test]
fn revolutions_group_the_turns_and_the_table_shows_the_carousel_columns() {
    let d = dir("groups");
    let cyc = write_cyclogram(&d);
    let log = write_log(&d, 3, true);
    let out = ok(&[
        "process",
        s(&log),
        "--cyclogram",
        s(&cyc),
        "--revolutions",
        "1",
        "--format",
        "json",
    ]);
    let r: Report = serde_json::from_str(&out).unwrap();
    assert_eq!(r.summary.cycles, 3);
    for c in &r.cycles {
        let k = c.carousel.as_ref().unwrap();
        assert_eq!(
            (k.revolutions, k.revolutions_requested, k.samples),
            (1, 1, 4)
        );
        // One turn: no batch means.
        assert_eq!(k.sigma_source, "residuals");
        assert!((c.headline.azimuth_deg.unwrap() - 45.0).abs() < 1e-9);
    }
    let table = ok(&["process", s(&log), "--cyclogram", s(&cyc)]);
    assert!(
        table.starts_with("Carousel groups (headline estimator: lsq-const-hv;"),
        "{table}"
    );
    let row = table.lines().nth(2).unwrap();
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(
        cells,
        [
            "1", "1", "yes", "45.000", "0.0000", "batch", "–", "–", "3", "90.000", "10.996",
            "-38.000", "45.000"
        ],
        "{table}"
    );
    assert!(table.contains("  12 turning row(s)"), "{table}");
    let csv = ok(&[
        "process",
        s(&log),
        "--cyclogram",
        s(&cyc),
        "--format",
        "csv",
    ]);
    let header = csv.lines().next().unwrap();
    assert!(
        header.ends_with(",carousel_residual_sigma_dph,carousel_sigma_source"),
        "{header}"
    );
    assert!(
        csv.lines().nth(1).unwrap().ends_with(",batch-means"),
        "{csv}"
    );
}

#[test]
fn refusals_and_bad_input_are_one_line_with_the_right_exit_code() {
    let d = dir("errors");
    let cyc = write_cyclogram(&d);
    let log = write_log(&d, 3, true);
    // --revolutions needs a carousel cyclogram.
    let err = fails(&["process", s(&log), "--revolutions", "2"], 2);
    assert!(
        err.contains("--revolutions groups the turns of a carousel"),
        "{err}"
    );
    let o = run(&[
        "process",
        s(&log),
        "--cyclogram",
        s(&cyc),
        "--revolutions",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    // --bin-deg is the bins of a carousel's GLS.
    let err = fails(
        &[
            "process",
            s(&log),
            "--cyclogram",
            s(&cyc),
            "--bin-deg",
            "10",
        ],
        2,
    );
    assert!(
        err.contains("--bin-deg sets the bins of a carousel's GLS"),
        "{err}"
    );
    let err = fails(
        &[
            "process",
            s(&log),
            "--cyclogram",
            s(&cyc),
            "--segmentation",
            "table",
        ],
        2,
    );
    assert!(err.contains("segmented by its position labels"), "{err}");
    // calibrate and report still refuse a carousel in one line.
    for (cmd, out) in [("calibrate", "cal.toml"), ("report", "report.html")] {
        let out = d.join(out);
        let o = run(&[
            cmd,
            s(&log),
            "--cyclogram",
            s(&cyc),
            "--latitude",
            "50",
            "--output",
            s(&out),
        ]);
        assert!(!o.status.success());
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(
            err.contains("handles an indexing table only, not continuous rotation"),
            "{cmd}: {err}"
        );
    }
    // A jump of more than 180° that is not a wrap names file and line.
    let bad = d.join("jump.csv");
    std::fs::write(
        &bad,
        "time_s,rate_dph,position,table_azimuth_deg\n0,-31,ROT,400\n1,-45,ROT,490\n2,-45,ROT,900\n",
    )
    .unwrap();
    let err = fails(&["process", s(&bad), "--cyclogram", s(&cyc)], 1);
    assert!(
        err.trim_end().ends_with(&format!(
            "{}:4: table_azimuth_deg jumps by 410° (from 490 to 900) between turning rows: more than 180° and not a wrap of [0, 360)",
            bad.display()
        )),
        "{err}"
    );
    // Less than one whole turn anywhere: the typed error says so.
    let short = d.join("short.csv");
    std::fs::write(
        &short,
        "time_s,rate_dph,position,table_azimuth_deg\n0,-31,ROT,0\n1,-45,ROT,90\n",
    )
    .unwrap();
    let err = fails(&["process", s(&short), "--cyclogram", s(&cyc)], 1);
    assert!(
        err.contains("no carousel group of at least one whole turn in 2 turning row(s)"),
        "{err}"
    );
}

/// The simulator's carousel (`ideal`: no noise, no tilt, k_h = k_v = 1) through `process`: every
/// group has its ten whole turns and gives the site of `truth.json` to float precision, which
/// needs the rows' interval averaging undone (without it φ is 0.013° off, see method.md §6.7).
#[test]
fn the_simulated_ideal_carousel_comes_back_exactly() {
    let d = dir("sim-ideal");
    let cyc = EXAMPLE_CAROUSEL;
    let (out, logs) = simulate_example(&d, "ideal", &[]);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let mut args = vec!["process"];
    args.extend(logs.iter().map(|p| s(p)));
    args.extend(["--cyclogram", cyc, "--format", "json"]);
    let r: Report = serde_json::from_str(&ok(&args)).unwrap();
    let rotations = truth["rotations"].as_array().unwrap();
    assert_eq!(r.cycles.len(), rotations.len());
    assert!(!r.cycles.is_empty());
    for (c, t) in r.cycles.iter().zip(rotations) {
        let k = c.carousel.as_ref().unwrap();
        assert_eq!((k.revolutions, k.samples_unused, k.dwells), (10, 0, 2));
        assert!(c.complete);
        let a = c.headline.azimuth_deg.unwrap();
        let phi = c.headline.latitude_deg.unwrap();
        let a_true = t["effective_azimuth_deg"].as_f64().unwrap();
        let phi_true = t["latitude_deg"].as_f64().unwrap();
        assert!((a - a_true).abs() < 1e-9, "A {a} against {a_true}");
        assert!((phi - phi_true).abs() < 1e-9, "φ {phi} against {phi_true}");
    }
}

/// GLS of the simulator's noise-free carousel (`process --estimator gls --noise`): every group
/// gives the site to float precision, and its σ_A is `predict --cyclogram`'s bound for the same
/// noise model (the bins of the group are the bound's, the covariance the bound's: the same
/// problem), with `carousel.sigma_source` `noise-model`. With the bound's reduction (the mean)
/// σ_φ is the bound's to 10⁻⁵ (measured 3·10⁻⁶: the static dwells are the simulated ones).
#[test]
fn gls_of_the_simulated_ideal_carousel_is_exact_and_its_sigma_is_the_bound() {
    let d = dir("gls-ideal");
    let cyc = EXAMPLE_CAROUSEL;
    let (out, logs) = simulate_example(
        &d,
        "ideal",
        &["--latitude", "50.429", "--azimuth", "18.887"],
    );
    let noise = d.join("noise.toml");
    std::fs::write(
        &noise,
        "arw_deg_per_rt_h = 0.002\nrrw_dph_per_rt_h = 1.0\nbias_instability_dph = 0.01\n",
    )
    .unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let mut args = vec!["process"];
    args.extend(logs.iter().map(|p| s(p)));
    args.extend([
        "--cyclogram",
        cyc,
        "--estimator",
        "gls",
        "--noise",
        s(&noise),
        "--reduction",
        "mean",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
    assert_eq!(v["estimator"], "gls");
    args.truncate(args.len() - 2);
    let table = ok(&args);
    assert!(
        table.contains("headline estimator: gls; GLS of bins of the turns and the dwells, σ from the noise model"),
        "{table}"
    );
    let predicted: serde_json::Value = serde_json::from_str(&ok(&[
        "predict",
        "--latitude",
        "50.429",
        "--azimuth",
        "18.887",
        "--noise",
        s(&noise),
        "--cyclogram",
        cyc,
        "--format",
        "json",
    ]))
    .unwrap();
    let bound = predicted["crlb"]["azimuth_sigma_deg"].as_f64().unwrap();
    let bound_phi = predicted["crlb"]["latitude_sigma_deg"].as_f64().unwrap();
    let rotations = truth["rotations"].as_array().unwrap();
    let cycles = v["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), rotations.len());
    for (c, t) in cycles.iter().zip(rotations) {
        let h = &c["headline"];
        assert_eq!(h["estimator"], "gls");
        assert_eq!(c["carousel"]["sigma_source"], "noise-model");
        // The bins are the bound's: one 6° row each, 600 of them.
        assert_eq!(c["carousel"]["bins"], predicted["carousel"]["bins"]);
        assert_eq!(
            c["carousel"]["samples_per_bin"],
            predicted["carousel"]["samples_per_bin"]
        );
        let a = h["azimuth_deg"].as_f64().unwrap();
        let phi = h["latitude_deg"].as_f64().unwrap();
        let a_true = t["effective_azimuth_deg"].as_f64().unwrap();
        let phi_true = t["latitude_deg"].as_f64().unwrap();
        assert!((a - a_true).abs() < 1e-9, "A {a} against {a_true}");
        assert!((phi - phi_true).abs() < 1e-9, "φ {phi} against {phi_true}");
        let sigma = h["azimuth_sigma_deg"].as_f64().unwrap();
        assert!(
            (sigma / bound - 1.0).abs() < 1e-9,
            "σ_A {sigma} against {bound}"
        );
        let sigma_phi = h["latitude_sigma_deg"].as_f64().unwrap();
        assert!(
            (sigma_phi / bound_phi - 1.0).abs() < 1e-5,
            "σ_φ {sigma_phi} against {bound_phi}"
        );
        // The lsq block is still the least squares of --bias-model.
        assert_eq!(c["lsq"]["bias_model"], "const-hv");
    }
}

/// A signal the noise model leaves out is flagged: `cvg43-paper`'s ±253 °/h square wave of
/// period 2 s alternates between one-row bins (6° at 6 °/s and 1 Hz), so the GLS residuals'
/// χ² under the preset's noise model is far beyond its tail and every group warns; bins of two
/// rows (`--bin-deg 12`) cancel the wave and no group warns.
#[test]
fn gls_warns_when_the_residuals_are_not_the_noise_models() {
    let d = dir("gls-chi2");
    let (_, logs) = simulate_example(&d, "cvg43-paper", &["--seed", "5"]);
    let noise = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/cvg43-paper.noise.toml"
    );
    let warned = |bin_deg: &str| {
        let mut args = vec!["process"];
        args.extend(logs.iter().map(|p| s(p)));
        args.extend([
            "--cyclogram",
            EXAMPLE_CAROUSEL,
            "--estimator",
            "gls",
            "--noise",
            noise,
            "--bin-deg",
            bin_deg,
            "--format",
            "json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
        // The echo says which bins and groups gave these numbers.
        let options = &v["input"]["options"];
        assert_eq!(options["bin_deg"].as_f64(), bin_deg.parse::<f64>().ok());
        assert_eq!(options["revolutions"], 10);
        let cycles = v["cycles"].as_array().unwrap().clone();
        let n = cycles
            .iter()
            .filter(|c| {
                c["warnings"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|w| w.to_string().contains("times the noise model's"))
            })
            .count();
        (n, cycles.len())
    };
    let (n, total) = warned("5");
    assert!(total >= 2);
    assert_eq!(n, total, "one-row bins: every group warns");
    assert_eq!(warned("12").0, 0, "two-row bins: none warns");
}

/// Monte Carlo of a short carousel (two turns at 6 °/s, 60 s up and down) on white noise and a
/// strong rate random walk (`ideal`, N = 0.002 °/√h, K = 1 °/h/√h), where GLS's bound is 0.74 of
/// the least squares' σ: gls's scatter is its bound (`predict`'s `gls`, the CRLB) and
/// lsq-const-hv's its sandwich σ, each within four sampling σ of a standard deviation,
/// σ/√(2(n − 1)) (6.3 % at 2000 runs); the two differ by 36 %, so the test tells them apart.
#[test]
fn montecarlo_gls_of_a_carousel_attains_the_bound() {
    let d = dir("mc-gls");
    let cyc = d.join("short.cyclogram.toml");
    std::fs::write(
        &cyc,
        "name = \"carousel-short\"\ndwell_s = 60.0\nmove_s = { min = 5.0, max = 15.0 }\nrotation = { rate_dps = 6.0, start_deg = 0.0, revolutions = 2 }\nsequence = [\"UP\", \"DN\"]\n\n[positions]\nUP = { elevation_deg = 90.0 }\nDN = { elevation_deg = -90.0 }\n",
    )
    .unwrap();
    let runs = 2000.0_f64;
    let v: serde_json::Value = serde_json::from_str(&ok(&[
        "montecarlo",
        "--preset",
        "ideal",
        "--arw",
        "0.002",
        "--rrw",
        "1",
        "--cyclogram",
        s(&cyc),
        "--runs",
        "2000",
        "--seed",
        "3",
        "--estimators",
        "lsq-const-hv,gls",
        "--format",
        "json",
    ]))
    .unwrap();
    let by = |name: &str| {
        v["estimators"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name)
            .unwrap()
            .clone()
    };
    let crlb = v["crlb"]["azimuth_sigma_deg"].as_f64().unwrap();
    let (gls, lsq) = (by("gls"), by("lsq-const-hv"));
    assert_eq!(gls["predicted_azimuth_sigma_deg"].as_f64().unwrap(), crlb);
    let tolerance = 4.0 / (2.0 * (runs - 1.0)).sqrt();
    for e in [&gls, &lsq] {
        assert_eq!(e["runs_ok"].as_f64().unwrap(), runs);
        let s = e["azimuth_error_std_deg"].as_f64().unwrap();
        let p = e["predicted_azimuth_sigma_deg"].as_f64().unwrap();
        assert!(
            (s / p - 1.0).abs() < tolerance,
            "{}: σ_A {s} against {p}",
            e["name"]
        );
    }
    let lsq_predicted = lsq["predicted_azimuth_sigma_deg"].as_f64().unwrap();
    assert!(crlb / lsq_predicted < 0.75, "{crlb} {lsq_predicted}");
}

/// Monte Carlo of the example carousel on white noise (`ideal`, 0.05 °/√h): every least-squares
/// estimator's scatter matches its prediction (`gyrocompass_accuracy::carousel::predict`) within
/// four sampling σ of a standard deviation, σ/√(2(n − 1)), and its mean error is within four σ/√n
/// of zero (white noise and an ideal table: no systematic error).
#[test]
fn montecarlo_of_a_carousel_matches_its_prediction() {
    let cyc = EXAMPLE_CAROUSEL;
    let runs = 400.0_f64;
    let out = ok(&[
        "montecarlo",
        "--preset",
        "ideal",
        "--arw",
        "0.05",
        "--cyclogram",
        cyc,
        "--runs",
        "400",
        "--seed",
        "7",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let estimators = v["estimators"].as_array().unwrap();
    let names: Vec<&str> = estimators
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "lsq-const",
            "lsq-const-hv",
            "lsq-linear",
            "lsq-quadratic",
            "gls"
        ]
    );
    for e in estimators {
        assert_eq!(e["runs_ok"].as_f64().unwrap(), runs);
        for (std, pred, mean) in [
            (
                "azimuth_error_std_deg",
                "predicted_azimuth_sigma_deg",
                "azimuth_error_mean_deg",
            ),
            (
                "latitude_error_std_deg",
                "predicted_latitude_sigma_deg",
                "latitude_error_mean_deg",
            ),
        ] {
            let (s, p, m) = (
                e[std].as_f64().unwrap(),
                e[pred].as_f64().unwrap(),
                e[mean].as_f64().unwrap(),
            );
            assert!(
                (s - p).abs() < 4.0 * p / (2.0 * (runs - 1.0)).sqrt(),
                "{}: {std} {s} against {p}",
                e["name"]
            );
            assert!(m.abs() < 4.0 * p / runs.sqrt(), "{}: {mean} {m}", e["name"]);
        }
    }
    let refused = fails(
        &[
            "montecarlo",
            "--preset",
            "ideal",
            "--cyclogram",
            cyc,
            "--runs",
            "10",
            "--estimators",
            "paper,lsq-const",
        ],
        2,
    );
    assert!(
        refused.contains("least-squares estimators (lsq-*) and gls, not paper"),
        "{refused}"
    );
}

/// `process --plot` on a simulated carousel draws each chosen group's rate against table angle
/// with its fitted sinusoid, beside the campaign figures and the static dwells'.
#[test]
fn plot_draws_the_rate_against_the_table_angle() {
    let d = dir("plot");
    let cyc = EXAMPLE_CAROUSEL;
    let (_, logs) = simulate_example(&d, "tactical-cvg", &["--single-file"]);
    let log = &logs[0];
    let plots = d.join("plots");
    ok(&[
        "process",
        s(log),
        "--cyclogram",
        cyc,
        "--plot",
        s(&plots),
        "--plot-format",
        "svg",
    ]);
    let svg = std::fs::read_to_string(plots.join("carousel-s1-c1.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") || svg.starts_with("<?xml"),
        "{}",
        &svg[..80]
    );
    assert!(svg.contains("axis north"), "the maximum θ = −A is marked");
    assert!(plots.join("campaign-azimuth.svg").exists());
}
