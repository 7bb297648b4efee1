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
    ("no-dwells.csv", &[], ": no dwells found (no rows with a position label or steady table reading)"),
    ("semicolon-decimal-comma.csv", &[], ": missing column time_s (the header is one field \"time_s;rate_dph;position\": wrong --delimiter?)"),
    ("semicolon-decimal-comma.csv", &["--delimiter", ";"], ":2:2: column rate_dph: \"1,5\" is not a number"),
    ("unknown-unit.csv", &["--rate-column", "counts"], ": unknown unit of rate column \"counts\": name it rate_dph/rate_dps/rate_radps or give --rate-unit dph|dps|radps"),
    ("wide-header.csv", &[], ":1: malformed CSV: the header has 1102 columns, more than the limit of 1024"),
    ("binary.csv", &[], ":3: malformed CSV: a NUL byte: binary data, not a text log"),
    ("long-field.csv", &[], ":3:2: column rate_dph: \"9999999999999999999999999999999999999999…\" is not a number"),
    ("escape-in-field.csv", &[], ":3:2: column rate_dph: \"\\u{1b}[31mred\" is not a number"),
    ("huge-time-backwards.csv", &[], ":3:1: time goes backwards: 1e299 s after 1e300 s"),
    ("huge-rate.csv", &[], ":103:2: column rate_dph: 1e308 °/h is beyond ±1e150 °/h, where the reduction's sums of squares overflow"),
];

/// Bad files of the other readers: (arguments with `{bad}` for tests/bad, the exact stderr after
/// `gyrocompass: `). All exit 1.
const OTHER_CASES: &[(&[&str], &str)] = &[
    (&["process", "examples/paper-campaign.csv", "--cyclogram", "{bad}/misspelt-step-key.cyclogram.toml"],
     "{bad}/misspelt-step-key.cyclogram.toml:2:12: unknown field `dwel_s` in a sequence step, expected `label` or `dwell_s`"),
    (&["process", "examples/paper-campaign.csv", "--calibration", "{bad}/control-chars.calibration.toml"],
     "{bad}/control-chars.calibration.toml:1:12: invalid basic string"),
    (&["allan", "{bad}/allan-empty.txt", "--rate-hz", "1"], "{bad}/allan-empty.txt: the file is empty (no values)"),
    (&["allan", "{bad}/allan-comments.txt", "--rate-hz", "1"], "{bad}/allan-comments.txt: the file is empty (no values)"),
    (&["allan", "{bad}/allan-comments.txt"], "{bad}/allan-comments.txt: the file is empty (no values)"),
    (&["allan", "{bad}/allan-one-sample.txt", "--rate-hz", "1"],
     "{bad}/allan-one-sample.txt: 1 sample(s): an Allan deviation needs at least 2"),
    (&["allan", "{bad}/allan-huge.txt", "--rate-hz", "1"], "{bad}/allan-huge.txt:2: |value| above 1e150 overflows the statistics"),
    (&["imu", "{bad}/psins-negative-g.imu"],
     "{bad}/psins-negative-g.imu:2:1: gravity g = -9.78 m/s² must be positive (the sixth value of header line 2)"),
    (&["imu", "{bad}/psins-binary.imu"], "{bad}/psins-binary.imu:2:1: a NUL byte: binary data, not a PSINS text file"),
    (&["imu", "/dev/zero"], "/dev/zero:1:1: a NUL byte: binary data, not a CSV log"),
    (&["allan", "/dev/zero", "--rate-hz", "1"], "/dev/zero:1: a NUL byte (not a text file of values)"),
    (&["process", "/dev/zero"], "/dev/zero:1: malformed CSV: a NUL byte: binary data, not a text log"),
];

#[test]
fn bad_files_of_the_other_readers_give_their_exact_message() {
    let bad = "crates/gyrocompass/tests/bad";
    for (args, expected) in OTHER_CASES {
        let args: Vec<String> = args.iter().map(|a| a.replace("{bad}", bad)).collect();
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = common::run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert_eq!(
            stderr,
            format!("gyrocompass: {}\n", expected.replace("{bad}", bad)),
            "{args:?}"
        );
    }
}

/// The example log as written, with a UTF-8 BOM, with CRLF and with CR-only line ends: the
/// same campaign.
#[test]
fn bom_and_every_line_end_give_the_same_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        std::fs::read_to_string(common::repo_root().join("examples/paper-campaign.csv")).unwrap();
    let plain = text.replace("\r\n", "\n");
    let variants = [
        ("bom.csv", format!("\u{feff}{plain}")),
        ("crlf.csv", plain.replace('\n', "\r\n")),
        ("cr.csv", plain.replace('\n', "\r")),
    ];
    let summary = |p: &str| {
        let v = common::run_json(&["process", p, "--latitude", "50.429", "--format", "json"]);
        v["summary"].to_string()
    };
    let reference = summary("examples/paper-campaign.csv");
    for (name, body) in variants {
        let path = dir.path().join(name);
        std::fs::write(&path, body).unwrap();
        assert_eq!(summary(path.to_str().unwrap()), reference, "{name}");
    }
}

/// A 10⁵-column header and a line without an end are refused at once (linear scan, capped).
#[test]
fn huge_headers_and_endless_lines_end_quickly() {
    let dir = tempfile::tempdir().unwrap();
    let wide = dir.path().join("wide.csv");
    let mut header = String::from("time_s,rate_dph");
    for i in 0..100_000 {
        header.push_str(&format!(",c{i}"));
    }
    std::fs::write(&wide, header + "\n0,1\n").unwrap();
    let endless = dir.path().join("endless.csv");
    std::fs::write(
        &endless,
        "time_s,rate_dph\n0,1\n1,".to_string() + &"1".repeat(3 << 20),
    )
    .unwrap();
    for (path, expected) in [
        (
            &wide,
            ":1: malformed CSV: the header has 100002 columns, more than the limit of 1024",
        ),
        (
            &endless,
            ":3: malformed CSV: a line longer than 1 MiB (not a text log?)",
        ),
    ] {
        let p = path.to_str().unwrap();
        let start = std::time::Instant::now();
        let out = common::run(&["process", p]);
        // Generous: the quadratic header scan took 9 s here; the linear one takes milliseconds.
        assert!(start.elapsed().as_secs_f64() < 5.0, "{p}");
        assert_eq!(out.status.code(), Some(1));
        assert_eq!(
            String::from_utf8_lossy(&out.stderr),
            format!("gyrocompass: {p}{expected}\n")
        );
    }
}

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
