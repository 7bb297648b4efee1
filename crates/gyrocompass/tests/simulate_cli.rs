//! `gyrocompass simulate` and `gyrocompass demo`, run as the real binary in temporary
//! directories; JSON decoded into test-owned types.

use std::path::Path;
use std::process::{Command, Output};

use serde::Deserialize;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Runs and asserts success (printing stderr otherwise).
fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(o.status.success(), "{:?}: {}", args, stderr(&o));
    o
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// The truth-file fields the issue names (a test-owned view of `truth.json`).
#[derive(Debug, Deserialize)]
struct Truth {
    azimuth_deg: f64,
    latitude_deg: f64,
    k_ratio: f64,
    seed: u64,
    preset: String,
    power_ons: Vec<PowerOn>,
    dwells: Vec<Dwell>,
}

#[derive(Debug, Deserialize)]
struct PowerOn {
    bias_dph: f64,
    scale_h: f64,
    scale_v: f64,
    files: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct Dwell {
    label: String,
    start_s: f64,
    end_s: f64,
    true_rate_dph: f64,
    true_bias_dph: f64,
}

fn truth(dir: &Path) -> Truth {
    serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap()
}

#[test]
fn simulate_writes_logs_and_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = ok(&[
        "simulate",
        "--preset",
        "cvg43-paper",
        "--cycles",
        "2",
        "--seed",
        "7",
        "-o",
        out.to_str().unwrap(),
    ]);
    let t = truth(&out);
    assert_eq!((t.preset.as_str(), t.seed), ("cvg43-paper", 7));
    assert_eq!((t.azimuth_deg, t.latitude_deg), (18.887, 50.429));
    assert!((t.k_ratio - 1.021 / 1.280).abs() < 1e-12);
    assert_eq!(t.power_ons.len(), 2);
    assert_eq!(t.power_ons[0].files, ["power-on-1.csv"]);
    assert!(t
        .power_ons
        .iter()
        .all(|p| p.bias_dph < -36.0 && p.scale_h > 1.0 && p.scale_v > 1.2));
    assert_eq!(t.dwells.len(), 2 * 2 * 8);
    let d = &t.dwells[0];
    assert_eq!(d.label, "U1");
    assert!(d.end_s > d.start_s && d.true_rate_dph.abs() < 15.05 && d.true_bias_dph < -36.0);
    let log = std::fs::read_to_string(out.join("power-on-2.csv")).unwrap();
    assert!(log.starts_with("# gyrocompass log, simulated, preset cvg43-paper, seed 7"));
    assert!(log
        .lines()
        .any(|l| l == "time_s,rate_dph,position,temperature_c"));
    assert!(stdout(&o).contains("next:  gyrocompass process"));
}

#[test]
fn ideal_log_processed_by_the_binary_recovers_the_site() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ideal");
    ok(&[
        "simulate",
        "--preset",
        "ideal",
        "--azimuth",
        "-123.4",
        "--latitude",
        "-33.9",
        "--rate-hz",
        "10",
        "-o",
        out.to_str().unwrap(),
    ]);
    let log = out.join("power-on-1.csv");
    let o = ok(&[
        "process",
        log.to_str().unwrap(),
        "--latitude",
        "-33.9",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let c = &v["cycles"][0];
    // Exact recovery (see the sim crate's ideal_recovery test for the 1e-9 budget).
    let tol = 1e-9;
    assert!(
        (c["azimuth_deg"].as_f64().unwrap() - (360.0 - 123.4)).abs() < tol,
        "{c}"
    );
    assert!((c["latitude_deg"].as_f64().unwrap() + 33.9).abs() < tol);
    assert!((c["scale_h"].as_f64().unwrap() - 1.0).abs() < tol);
}

#[test]
fn print_model_round_trips_through_a_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = ok(&[
        "simulate",
        "--preset",
        "mems",
        "--rate-hz",
        "100",
        "--print-model",
    ]);
    let text = stdout(&o);
    assert!(text.contains("preset = \"mems\"") && text.contains("rate_hz = 100.0"));
    let file = dir.path().join("m.toml");
    std::fs::write(&file, &text).unwrap();
    let again = ok(&[
        "simulate",
        "--preset",
        "ideal",
        "--model",
        file.to_str().unwrap(),
        "--print-model",
    ]);
    assert_eq!(stdout(&again), text);
}

#[test]
fn bad_model_file_is_bad_data_naming_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("m.toml");
    // Writes the model file, runs `simulate --model FILE --print-model`, expects exit 1.
    let error_for = |text: &str| {
        std::fs::write(&file, text).unwrap();
        let o = run(&[
            "simulate",
            "--model",
            file.to_str().unwrap(),
            "--print-model",
        ]);
        assert_eq!(o.status.code(), Some(1));
        stderr(&o)
    };
    let err = error_for("[sensor]\narw = 0.1\n");
    assert_eq!(err.lines().count(), 1, "{err}");
    let expected = format!(
        "gyrocompass: {}:2:1: unknown field `arw`, expected one of",
        file.display()
    );
    assert!(err.starts_with(&expected), "{err}");
    assert_eq!(
        error_for("[output]\nrate_hz = -1\n").trim_end(),
        format!(
            "gyrocompass: {}: output.rate_hz: must be within (0, 1000] Hz",
            file.display()
        )
    );
}

#[test]
fn bad_usage_exits_2() {
    let o = run(&["simulate", "--preset", "hrg", "--print-model"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).starts_with("gyrocompass: unknown preset \"hrg\""),
        "{}",
        stderr(&o)
    );
    let o = run(&["simulate", "--latitude", "95", "--print-model"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim_end(),
        "gyrocompass: --latitude 95: must be within (-90, 90) degrees"
    );
    let o = run(&["simulate", "--preset", "ideal"]);
    assert_eq!(o.status.code(), Some(2), "-o is required");
}

/// Test-owned view of `demo --format json`.
#[derive(Debug, Deserialize)]
struct Demo {
    rows: Vec<Row>,
    numbers: Numbers,
    logs: Vec<String>,
    reproduce: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct Row {
    quantity: String,
    paper: String,
    this_run: String,
    truth: String,
}

#[derive(Debug, Deserialize)]
struct Numbers {
    azimuth_std_deg: f64,
    series_azimuth_mean_deg: Vec<f64>,
    latitude_eq3_first_deg: f64,
    latitude_eq12_all_deg: f64,
    k_ratio: f64,
    u1_raw_std_dph: f64,
    u1_reduced_std_dph: f64,
}

#[test]
fn demo_is_deterministic_and_covers_every_row_of_the_paper_table() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let oa = ok(&[
        "demo",
        "--seed",
        "3",
        "--dir",
        a.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let ob = run(&[
        "demo",
        "--seed",
        "3",
        "--dir",
        b.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let da: Demo = serde_json::from_str(&stdout(&oa)).unwrap();
    let db: Demo = serde_json::from_str(&stdout(&ob)).unwrap();
    assert_eq!(
        da.rows.iter().map(|r| &r.this_run).collect::<Vec<_>>(),
        db.rows.iter().map(|r| &r.this_run).collect::<Vec<_>>()
    );
    for (x, y) in da.logs.iter().zip(&db.logs) {
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
    }
    // Every row of docs/method.md §5 by its equation number, each with a paper value, a run value
    // and a truth.
    for eq in [
        "eq. 4", "eq. 5", "eq. 6", "eq. 7", "eq. 9", "eq. 10", "eq. 11", "eq. 13", "eq. 14",
        "eq. 15",
    ] {
        let r = da
            .rows
            .iter()
            .find(|r| r.quantity.contains(&format!("({eq})")))
            .unwrap_or_else(|| panic!("{eq}"));
        assert!(
            !r.paper.is_empty() && !r.this_run.contains('–') && !r.truth.is_empty(),
            "{r:?}"
        );
    }
    let n = &da.numbers;
    // Coarse places (the sim crate's paper_preset test holds the tight bands).
    assert!((0.3..0.8).contains(&n.azimuth_std_deg));
    assert!((n.series_azimuth_mean_deg[0] - n.series_azimuth_mean_deg[1]).abs() > 0.4);
    assert!((56.0..57.0).contains(&n.latitude_eq3_first_deg));
    assert!((n.latitude_eq12_all_deg - 50.429).abs() < 0.5);
    assert!((n.k_ratio - 0.797).abs() < 0.01);
    assert!((240.0..265.0).contains(&n.u1_raw_std_dph) && n.u1_reduced_std_dph < 0.05);
    assert!(da.reproduce[0] == "gyrocompass demo --seed 3");
}

#[test]
fn demo_table_says_where_the_files_are_and_how_to_reproduce() {
    let dir = tempfile::tempdir().unwrap();
    let o = ok(&["demo", "--dir", dir.path().to_str().unwrap()]);
    let text = stdout(&o);
    assert!(
        text.contains("quantity")
            && text.contains("paper")
            && text.contains("this run")
            && text.contains("truth")
    );
    assert!(text.contains("18.887 ± 0.506"));
    assert!(text.contains(&format!("files: {}", dir.path().display())));
    assert!(text.contains("gyrocompass simulate --preset cvg43-paper --seed 1"));
    assert!(dir.path().join("truth.json").exists());
}
