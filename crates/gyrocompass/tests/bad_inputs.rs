//! The corpus of bad inputs: each file in tests/bad gives exactly one line on stderr naming
//! file:line(:column) and exit code 1; bad usage gives exit code 2.

mod common;

/// (file under tests/bad, extra arguments, the exact message after `gyrocompass: <path>`).
const CASES: &[(&str, &[&str], &str)] = &[
    ("empty.csv", &[], ": the file is empty (no header or no data rows)"),
    ("header-only.csv", &[], ": the file is empty (no header or no data rows)"),
    ("comments-only.csv", &[], ": the file is empty (no header or no data rows)"),
    ("missing-time.csv", &[], ": missing column time_s"),
    ("missing-rate.csv", &[], ": missing column rate_dph (or rate_dps, rate_radps; or give --rate-column)"),
    ("two-rates.csv", &[], ": more than one rate column (rate_dph, rate_dps): choose one with --rate-column"),
    ("not-a-number.csv", &[], ":3:2: column rate_dph: \"abc\" is not a number"),
    ("empty-rate.csv", &[], ":3:2: empty field in column rate_dph"),
    ("empty-time.csv", &[], ":3:1: empty field in column time_s"),
    ("nan-rate.csv", &[], ":3:2: column rate_dph: NaN or infinite value"),
    ("inf-time.csv", &[], ":3:1: column time_s: NaN or infinite value"),
    ("time-not-number.csv", &[], ":3:1: column time_s: \"1.0.0\" is not a number"),
    ("time-backwards.csv", &[], ":4:1: time goes backwards: 1 s after 2 s"),
    ("duplicate-time.csv", &[], ":5:1: duplicate time 1 s (same as the previous row)"),
    ("unknown-label.csv", &[], ":3:3: unknown position label \"U9\" (the cyclogram has U1, U2, U3, U4, U5, U6)"),
    ("ragged.csv", &[], ":3: malformed CSV: 2 fields where the header has 3"),
    ("duplicate-column.csv", &[], ":1:3: column time_s appears twice in the header"),
    ("bad-temperature.csv", &[], ":3:4: column temperature_c: \"warm\" is not a number"),
    ("short-dwell.csv", &[], ":2: dwell U1 from 0 s to 9 s has 10.0 s of samples, less than --min-dwell 30 s"),
    ("gap-in-dwell.csv", &[], ":42: gap in time inside dwell U1: 6 s between samples at 39 s and 45 s (sampling interval 1 s); accept gaps with --max-gap SECONDS"),
    ("missing-position.csv", &[], ":92: cycle 1 of series 1 is missing position U3 before U4 (the cyclogram order is U1 U2 U3 U4 U1 U5 U6 U1)"),
    ("huge-rate.csv", &[], ":2: dwell U1 from 0 s to 59 s (lines 2–61): its raw spread is NaN, not a finite number: the rates are too large to reduce (check the rate unit and --rate-scale)"),
    ("no-dwells.csv", &[], ": no dwells found (no rows with a position label or steady table reading)"),
    ("semicolon-decimal-comma.csv", &[], ": missing column time_s (the header is one field \"time_s;rate_dph;position\": wrong --delimiter?)"),
    ("semicolon-decimal-comma.csv", &["--delimiter", ";"], ":2:2: column rate_dph: \"1,5\" is not a number"),
    ("unknown-unit.csv", &["--rate-column", "counts"], ": unknown unit of rate column \"counts\": name it rate_dph/rate_dps/rate_radps or give --rate-unit dph|dps|radps"),
];

#[test]
fn every_bad_file_gives_its_exact_message() {
    for (file, extra, expected) in CASES {
        let rel = format!("crates/gyrocompass/tests/bad/{file}");
        let mut args = vec!["process", rel.as_str()];
        args.extend_from_slice(extra);
        let out = common::run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{file}: {stderr}");
        assert_eq!(stderr, format!("gyrocompass: {rel}{expected}\n"), "{file}");
        assert!(out.stdout.is_empty(), "{file}: nothing on stdout");
    }
}

#[test]
fn bad_side_files_name_the_field() {
    let out = common::run(&[
        "process",
        "examples/paper-campaign.csv",
        "--cyclogram",
        "crates/gyrocompass/tests/bad/bad-cyclogram.toml",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "gyrocompass: crates/gyrocompass/tests/bad/bad-cyclogram.toml: sequence[1]: label \"U7\" is not defined under [positions]\n"
    );
    let out = common::run(&[
        "process",
        "examples/paper-campaign.csv",
        "--calibration",
        "crates/gyrocompass/tests/bad/bad-calibration.toml",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "gyrocompass: crates/gyrocompass/tests/bad/bad-calibration.toml: field k_ratio: 12 is outside (0.1, 10)\n"
    );
}

#[test]
fn bad_usage_exits_2() {
    for args in [
        &[
            "process",
            "examples/paper-campaign.csv",
            "--delimiter",
            "ab",
        ][..],
        &["process", "examples/paper-campaign.csv", "--latitude", "95"],
        &["process", "no/such/file.csv"],
        &[
            "process",
            "examples/paper-campaign.csv",
            "--estimator",
            "magic",
        ],
        &["process"],
    ] {
        let out = common::run(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn lenient_mode_reports_skips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("holes.csv");
    let text =
        std::fs::read_to_string(common::repo_root().join("examples/paper-campaign.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[100] = lines[100].replace(",U1,", ",U9,");
    lines[300] = "oops".to_string();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let p = path.to_str().unwrap();
    assert_eq!(common::run(&["process", p]).status.code(), Some(1));
    let v = common::run_json(&["process", p, "--lenient", "--format", "json"]);
    assert_eq!(v["input"]["rows_skipped"], 2);
    assert_eq!(v["input"]["skipped"]["reasons"]["unknown label"], 1);
    assert_eq!(v["input"]["skipped"]["reasons"]["malformed CSV"], 1);
    assert_eq!(v["input"]["skipped"]["first"].as_array().unwrap().len(), 2);
}
