//! `gyrocompass allan` end to end: the real binary on files, JSON decoded into test-owned types,
//! values checked against Stable32's tables and the NBS14 suite (`allan-vectors`).

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Stable32 prints 5 significant digits (see `allan-vectors/README.md`).
const S32_DEV_REL_TOL: f64 = 1e-4;
/// Confidence limits against Stable32 with the same alpha.
const S32_CI_REL_TOL: f64 = 1e-3;
/// NBS14 published values have 7 significant digits.
const NBS_REL_TOL: f64 = 1e-6;

#[derive(Debug, Deserialize)]
struct Report {
    kind: String,
    unit: String,
    tau0_s: f64,
    n_samples: usize,
    n_gaps: usize,
    taus: Vec<Row>,
    fit: Option<Fit>,
}

#[derive(Debug, Deserialize)]
struct Row {
    tau_s: f64,
    m: usize,
    n_terms: usize,
    deviation: f64,
    ci_low: f64,
    ci_high: f64,
    ci95_low: Option<f64>,
    ci95_high: Option<f64>,
    edf: f64,
    noise_alpha: Option<i32>,
}

#[derive(Debug, Deserialize)]
struct Coef {
    value: f64,
    sigma: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Fit {
    quantization_deg: Coef,
    arw_deg_per_sqrt_h: Coef,
    bias_instability_dph: Coef,
    rrw_dph_per_sqrt_h: Coef,
    rate_ramp_dph_per_h: Coef,
    n_points: usize,
    readoff: Readoff,
}

#[derive(Debug, Deserialize)]
struct Readoff {
    arw_deg_per_sqrt_h: Option<f64>,
    floor_dph: f64,
    bias_instability_dph: f64,
}

fn vectors() -> PathBuf {
    let root = common::repo_root();
    [
        std::env::var_os("GYROCOMPASS_SHARED").map(|d| PathBuf::from(d).join("allan-vectors")),
        Some(root.join("testdata/allan-vectors")),
        Some(root.join("../shared/allan-vectors")),
    ]
    .into_iter()
    .flatten()
    .find(|p| p.join("index.csv").exists())
    .expect("allan-vectors not found")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(args: &[&str]) -> Report {
    let out = common::run(args);
    assert!(
        out.status.success(),
        "gyrocompass {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "no progress bar when stderr is not a terminal"
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn nbs1000() -> Vec<f64> {
    std::fs::read_to_string(vectors().join("nbs14/nbs14_1000point_freq.txt"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.trim().parse().unwrap())
        .collect()
}

#[test]
fn phase_dat_as_angle_text_matches_stable32() {
    let phase = vectors().join("phasedat/PHASE.DAT");
    let r = json(&[
        "allan",
        s(&phase),
        "--input",
        "angle",
        "--unit",
        "raw",
        "--tau0",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(
        (r.kind.as_str(), r.unit.as_str(), r.tau0_s, r.n_samples),
        ("oadev", "raw", 1.0, 1001)
    );
    // phase_dat_oadev_octave.txt: AF 1 and 64.
    let first = &r.taus[0];
    assert_eq!(
        (first.m, first.n_terms, first.noise_alpha),
        (1, 999, Some(0))
    );
    assert_eq!(first.tau_s, 1.0);
    assert!(rel(first.deviation, 2.9223e-01) < S32_DEV_REL_TOL);
    assert!(rel(first.ci_low, 2.8515e-01) < S32_CI_REL_TOL);
    assert!(rel(first.ci_high, 2.9987e-01) < S32_CI_REL_TOL);
    assert!(first.edf > 700.0 && first.ci95_low.is_none());
    let r64 = r.taus.iter().find(|t| t.m == 64).unwrap();
    assert_eq!(r64.n_terms, 873);
    assert!(rel(r64.deviation, 3.6237e-02) < S32_DEV_REL_TOL);
    assert!(rel(r64.ci_low, 3.1755e-02) < S32_CI_REL_TOL);
}

#[test]
fn nbs14_frequency_text_gives_the_published_values() {
    let f = vectors().join("nbs14/nbs14_1000point_freq.txt");
    for (kind, want) in [
        ("adev", [2.922319e-01, 9.965736e-02, 3.897804e-02]),
        ("mdev", [2.922319e-01, 6.172376e-02, 2.170921e-02]),
        ("totdev", [2.922319e-01, 9.134743e-02, 3.406530e-02]),
        ("ohdev", [2.943883e-01, 9.581083e-02, 3.237638e-02]),
    ] {
        let r = json(&[
            "allan",
            s(&f),
            "--unit",
            "raw",
            "--rate-hz",
            "1",
            "--kind",
            kind,
            "--taus",
            "1,10,100",
            "--format",
            "json",
            "--ci",
            "0.95",
        ]);
        assert_eq!(r.n_samples, 1000);
        for (row, w) in r.taus.iter().zip(want) {
            assert!(
                rel(row.deviation, w) < NBS_REL_TOL,
                "{kind} {}: {}",
                row.tau_s,
                row.deviation
            );
            let (lo95, hi95) = (row.ci95_low.unwrap(), row.ci95_high.unwrap());
            assert!(
                lo95 < row.ci_low && row.ci_high < hi95,
                "95 % limits enclose 68 %"
            );
        }
    }
}

#[test]
fn gzip_and_raw_inputs_agree_with_text() {
    let dir = tempfile::tempdir().unwrap();
    let y = nbs1000();
    let text = vectors().join("nbs14/nbs14_1000point_freq.txt");
    let gz = dir.path().join("y.txt.gz");
    let mut enc = flate2::write::GzEncoder::new(
        std::fs::File::create(&gz).unwrap(),
        flate2::Compression::default(),
    );
    enc.write_all(&std::fs::read(&text).unwrap()).unwrap();
    enc.finish().unwrap();
    let f64_path = dir.path().join("y.f64");
    std::fs::write(
        &f64_path,
        y.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>(),
    )
    .unwrap();
    let f32_path = dir.path().join("y.f32");
    std::fs::write(
        &f32_path,
        y.iter()
            .flat_map(|v| (*v as f32).to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();

    let base = [
        "allan",
        "--rate-hz",
        "1",
        "--taus",
        "decade",
        "--format",
        "json",
    ];
    let with = |file: &Path, extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.insert(1, s(file));
        a.extend_from_slice(extra);
        json(&a)
    };
    let t = with(&text, &[]);
    let g = with(&gz, &[]);
    let d = with(&f64_path, &["--raw", "f64"]);
    let f = with(&f32_path, &["--raw", "f32"]);
    assert_eq!(t.unit, "dph");
    for i in 0..t.taus.len() {
        assert_eq!(t.taus[i].deviation, g.taus[i].deviation);
        assert_eq!(t.taus[i].deviation, d.taus[i].deviation);
        // f32 keeps 24 bits: 6e-8 relative per sample.
        assert!(rel(f.taus[i].deviation, t.taus[i].deviation) < 1e-6);
    }
}

fn write_log(path: &Path, header: &str, rows: impl Iterator<Item = (f64, f64)>) {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(w, "# static record").unwrap();
    writeln!(w, "{header}").unwrap();
    for (t, r) in rows {
        writeln!(w, "{t},{r}").unwrap();
    }
}

#[test]
fn csv_logs_use_the_time_column_and_the_unit_suffix() {
    let dir = tempfile::tempdir().unwrap();
    let y = nbs1000();
    let log = dir.path().join("static.csv");
    // rate_dps at 10 Hz: deviations come out in °/h (×3600), taus in seconds (m × 0.1 s).
    write_log(
        &log,
        "time_s,rate_dps",
        y.iter()
            .enumerate()
            .map(|(i, v)| (100.0 + i as f64 * 0.1, *v)),
    );
    let r = json(&[
        "allan",
        s(&log),
        "--kind",
        "adev",
        "--taus",
        "0.1,1,10",
        "--format",
        "json",
    ]);
    assert!(rel(r.tau0_s, 0.1) < 1e-12);
    let want = [2.922319e-01, 9.965736e-02, 3.897804e-02];
    for (row, w) in r.taus.iter().zip(want) {
        // The deviation of the same rate numbers does not depend on the time axis: ×3600 for °/s.
        assert!(rel(row.deviation, w * 3600.0) < NBS_REL_TOL, "{row:?}");
    }
    let named = dir.path().join("named.csv");
    write_log(
        &named,
        "time_s,gyro_z",
        y.iter().enumerate().map(|(i, v)| (i as f64, *v)),
    );
    let r = json(&[
        "allan",
        s(&named),
        "--column",
        "gyro_z",
        "--unit",
        "dph",
        "--kind",
        "adev",
        "--taus",
        "1",
        "--format",
        "json",
    ]);
    assert!(rel(r.taus[0].deviation, want[0]) < NBS_REL_TOL);
}

#[test]
fn a_gap_in_a_log_is_an_error_that_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("gap.csv");
    // Line 1 comment, line 2 header, data from line 3; sample 50 is missing, so the jump shows at
    // sample 51, line 53.
    write_log(
        &log,
        "time_s,rate_dph",
        (0..100)
            .filter(|&i| i != 50)
            .map(|i| (i as f64, (i % 7) as f64)),
    );
    let out = common::run(&["allan", s(&log)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("gyrocompass: "), "{err}");
    assert!(err.contains("gap.csv:53:"), "{err}");
    assert_eq!(err.lines().count(), 1);
}

#[test]
fn with_gaps_the_stretches_are_pooled() {
    let dir = tempfile::tempdir().unwrap();
    let y = nbs1000();
    let log = dir.path().join("gap.csv");
    // Samples 400..=402 are missing: a 4 s step after t = 399 s.
    write_log(
        &log,
        "time_s,rate_dph",
        y.iter()
            .enumerate()
            .filter(|(i, _)| !(400..=402).contains(i))
            .map(|(i, v)| (i as f64, *v)),
    );
    let out = common::run(&["allan", s(&log)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--gaps"));
    let r = json(&[
        "allan",
        s(&log),
        "--gaps",
        "--kind",
        "oadev",
        "--taus",
        "1,10",
        "--format",
        "json",
    ]);
    assert_eq!((r.n_gaps, r.n_samples, r.tau0_s), (1, 997, 1.0));
    // Stretches of 400 and 597 samples (401 and 598 phase points): 2·(n − 2m) terms pooled.
    assert_eq!(r.taus[0].n_terms, (401 - 2) + (598 - 2));
    assert_eq!(r.taus[1].n_terms, (401 - 20) + (598 - 20));
    // The same white noise without the gap: the deviation agrees within its own 68 % interval.
    let whole = vectors().join("nbs14/nbs14_1000point_freq.txt");
    let full = json(&[
        "allan",
        s(&whole),
        "--rate-hz",
        "1",
        "--taus",
        "1,10",
        "--format",
        "json",
    ]);
    for (g, f) in r.taus.iter().zip(&full.taus) {
        assert!(
            g.ci_low < f.deviation && f.deviation < g.ci_high,
            "{g:?} vs {f:?}"
        );
    }
}

#[test]
fn bad_values_and_bad_usage_have_their_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "# c\n1.0\n2.0\n  x3\n").unwrap();
    let out = common::run(&["allan", s(&bad), "--rate-hz", "1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.txt:4:3:"));

    let phase = vectors().join("phasedat/PHASE.DAT");
    let p = s(&phase);
    for args in [
        vec!["allan", p],
        vec!["allan", p, "--tau0", "1", "--taus", "log:x"],
        vec!["allan", p, "--tau0", "1", "--taus", "1.5"],
        vec!["allan", p, "--tau0", "1", "--fit", "--kind", "mdev"],
        vec!["allan", p, "--tau0", "-1"],
        vec!["allan", p, "--tau0", "1", "--ci", "1.5"],
        vec!["allan", p, "--tau0", "1", "--kind", "theo1"],
    ] {
        let out = common::run(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn fit_reports_coefficients_with_unit_names() {
    // NBS14 as a gyro's 1 Hz rate in °/h: white rate noise, σ_y = 0.2885 °/h, so
    // N = σ_y·√(1 s)/60 = 4.81e-3 °/√h; the fit and the read-off must both find it.
    let f = vectors().join("nbs14/nbs14_1000point_freq.txt");
    let r = json(&[
        "allan",
        s(&f),
        "--rate-hz",
        "1",
        "--taus",
        "all",
        "--fit",
        "--format",
        "json",
    ]);
    let fit = r.fit.expect("fit block");
    let want_n = 0.2884664 / 60.0;
    // 1000 samples: the relative standard error of N is about 1/√(2·1000·0.66) ≈ 2.8 %; allow 4σ.
    assert!(rel(fit.arw_deg_per_sqrt_h.value, want_n) < 0.11, "{fit:?}");
    assert!(
        rel(fit.readoff.arw_deg_per_sqrt_h.unwrap(), want_n) < 0.11,
        "{fit:?}"
    );
    assert!(fit.arw_deg_per_sqrt_h.sigma.unwrap() > 0.0);
    assert!(fit.n_points > 5);
    assert!(
        fit.readoff.floor_dph > 0.0 && fit.readoff.bias_instability_dph > fit.readoff.floor_dph
    );
    for c in [
        &fit.quantization_deg,
        &fit.bias_instability_dph,
        &fit.rrw_dph_per_sqrt_h,
        &fit.rate_ramp_dph_per_h,
    ] {
        assert!(c.value >= 0.0);
    }
}

#[test]
fn table_and_csv_outputs() {
    let phase = vectors().join("phasedat/PHASE.DAT");
    let out = common::run(&[
        "allan",
        s(&phase),
        "--input",
        "angle",
        "--unit",
        "raw",
        "--tau0",
        "1",
        "--format",
        "csv",
        "-q",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("tau_s,m,n_terms,deviation,ci_low,ci_high,edf,noise_alpha")
    );
    let first: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&first[..3], &["1", "1", "999"]);
    assert!(rel(first[3].parse().unwrap(), 2.9223e-01) < S32_DEV_REL_TOL);

    let out = common::run(&[
        "allan",
        s(&phase),
        "--input",
        "angle",
        "--unit",
        "raw",
        "--tau0",
        "1",
        "--kind",
        "tdev",
        "--fit",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = common::run(&[
        "allan",
        s(&phase),
        "--input",
        "angle",
        "--unit",
        "raw",
        "--tau0",
        "1",
        "--kind",
        "tdev",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("TDEV of 1001 samples, tau0 = 1 s, unit s"),
        "{text}"
    );
    assert!(text.contains("white FM"));
}

#[test]
fn values_that_overflow_the_statistics_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    // A rate of 1e300 °/h in a log: beyond the readers' ±1e150, the squared differences would
    // overflow and the deviations be NaN.
    let huge = dir.path().join("huge.csv");
    write_log(
        &huge,
        "time_s,rate_dph",
        (0..50).map(|i| (i as f64, if i == 7 { 1e300 } else { 0.1 })),
    );
    // Values within the limit over a time axis so long that the integrated phase overflows:
    // the deviations are not finite, which is refused instead of printed.
    let long = dir.path().join("long.csv");
    write_log(
        &long,
        "time_s,rate_dph",
        (0..50).map(|i| (i as f64 * 1e200, if i % 2 == 0 { 1e150 } else { -1e150 })),
    );
    for (log, needle) in [(&huge, "huge.csv:10:"), (&long, "not a finite number")] {
        let out = common::run(&["allan", s(log), "-q"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.starts_with("gyrocompass: ") && err.contains(needle),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(out.stdout.is_empty());
    }
}
