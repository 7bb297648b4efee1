//! `allan`'s table as a person reads it, on a static record made by `simulate` with the committed
//! `examples/static.cyclogram.toml` (the recipe of docs/allan.md): decimal taus and deviations in
//! the rate unit, gyro noise names beside the power-law names, and the smoothed type in the JSON.

mod common;

use std::path::Path;

/// Simulates the static record at `rate_hz` into `dir`; returns the log's path.
fn static_record(dir: &Path, rate_hz: &str, dwell_s: &str) -> String {
    let cyclogram =
        std::fs::read_to_string(common::repo_root().join("examples/static.cyclogram.toml"))
            .expect("example cyclogram")
            .replace("dwell_s = 21600.0", &format!("dwell_s = {dwell_s}"));
    let cyc = dir.join("static.toml");
    std::fs::write(&cyc, cyclogram).expect("cyclogram");
    let out = dir.join("static");
    let sim = common::run(&[
        "simulate",
        "--preset",
        "tactical-cvg",
        "--cyclogram",
        cyc.to_str().expect("utf-8"),
        "--cycles",
        "1",
        "--power-ons",
        "1",
        "--rate-hz",
        rate_hz,
        "--seed",
        "1",
        "-o",
        out.to_str().expect("utf-8"),
    ]);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    out.join("power-on-1.csv")
        .to_str()
        .expect("utf-8")
        .to_string()
}

#[test]
fn the_table_reads_as_decimals_with_gyro_noise_names() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = static_record(dir.path(), "1", "21600.0");
    let table = common::run_text(&["allan", &log, "--fit"]);
    assert!(table.contains("tau0 = 1 s, unit dph"), "{table}");
    let rows: Vec<&str> = table
        .lines()
        .skip_while(|l| !l.contains("tau (s)"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .collect();
    assert!(rows.len() >= 10, "{table}");
    for row in &rows {
        let cells: Vec<&str> = row.split_whitespace().collect();
        // tau, m, terms, deviation and its limits: plain decimals, no exponent.
        for cell in &cells[..6] {
            assert!(!cell.contains('e'), "exponent in {row:?}");
            cell.parse::<f64>()
                .unwrap_or_else(|_| panic!("{cell} in {row:?}"));
        }
    }
    assert_eq!(rows[0].split_whitespace().next(), Some("1"));
    // tactical-cvg is white rate noise at short taus: ARW named beside white FM.
    assert!(
        rows[3].ends_with("white FM (ARW: angle random walk)"),
        "{}",
        rows[3]
    );
    assert!(table.contains("N angle random walk"), "{table}");

    let json: serde_json::Value =
        serde_json::from_str(&common::run_text(&["allan", &log, "--format", "json"]))
            .expect("json");
    for row in json["taus"].as_array().expect("taus") {
        assert!(row["noise_alpha"].is_i64() && row["noise_alpha_smoothed"].is_i64());
        assert!(
            row["noise"].as_str().expect("noise").contains(" FM")
                || row["noise"].as_str().expect("noise").contains(" PM")
        );
    }
}

#[test]
fn a_100_hz_record_has_a_decimal_tau0() {
    let dir = tempfile::tempdir().expect("tempdir");
    let log = static_record(dir.path(), "100", "60.0");
    let table = common::run_text(&["allan", &log]);
    assert!(table.contains("tau0 = 0.01 s"), "{table}");
    let first = table
        .lines()
        .skip_while(|l| !l.contains("tau (s)"))
        .nth(1)
        .expect("a row");
    assert_eq!(first.split_whitespace().next(), Some("0.01"), "{first}");
}
