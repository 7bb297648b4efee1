//! `process --lenient` on logs of very many rejected dwells: what it keeps is bounded (counts by
//! reason and the first `REJECTED_MESSAGES_KEPT` messages), and when every dwell is rejected the
//! one-line error says how many were found and why.

mod common;

use std::fmt::Write as _;

const ROWS: usize = 100_000;

/// `rows` rows of one-row dwells, alternating U2 and U3, from `t0` s, 1 s apart, in run `run`.
fn one_row_dwells(rows: usize, t0: f64, run: &str) -> String {
    let mut s = String::with_capacity(rows * 32);
    for i in 0..rows {
        let label = if i % 2 == 0 { "U2" } else { "U3" };
        let _ = writeln!(s, "{},1.0,{label},21.0,{run}", t0 + i as f64);
    }
    s
}

#[test]
fn every_one_row_dwell_rejected_names_how_many_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("alternating.csv");
    let mut log = String::from("time_s,rate_dph,position,temperature_c,run\n");
    log.push_str(&one_row_dwells(ROWS, 0.0, "p1"));
    std::fs::write(&path, log).unwrap();
    let p = path.to_str().unwrap();
    let out = common::run(&["process", p, "--lenient"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr,
        format!(
            "gyrocompass: {p}: no usable dwells: {ROWS} found, all rejected: {ROWS} for less than --min-dwell 30 s of samples; the first: {p}:2: dwell U2 from 0 s to 0 s has 1.0 s of samples, less than --min-dwell 30 s\n"
        )
    );
}

#[test]
fn rejected_dwells_are_counted_and_only_the_first_messages_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("example-plus-one-row-dwells.csv");
    let mut log =
        std::fs::read_to_string(common::repo_root().join("examples/paper-campaign.csv")).unwrap();
    log.push_str(&one_row_dwells(ROWS, 2_000_000.0, "p3"));
    std::fs::write(&path, log).unwrap();
    let v = common::run_json(&[
        "process",
        path.to_str().unwrap(),
        "--lenient",
        "--format",
        "json",
    ]);
    let input = &v["input"];
    assert_eq!(input["dwells_rejected_count"], ROWS);
    assert_eq!(input["dwells_rejected"].as_array().unwrap().len(), 10);
    assert_eq!(
        input["dwells_rejected_reasons"]["for less than --min-dwell 30 s of samples"],
        ROWS
    );
    assert_eq!(
        input["dwells_found"],
        ROWS + 48,
        "six cycles of eight dwells used"
    );
    assert_eq!(v["cycles"].as_array().unwrap().len(), 6);
}
