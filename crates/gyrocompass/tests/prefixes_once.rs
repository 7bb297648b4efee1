//! Every error is one line with each prefix once: no "noise fit: noise fit:", no OS error
//! repeated after its context. The exact lines, for a missing file, a directory and a malformed
//! file given to the subcommands and options that read one.

mod common;

/// Runs and returns (exit code, stderr).
fn fails(args: &[&str]) -> (Option<i32>, String) {
    let out = common::run(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_fit_with_too_few_points_says_noise_fit_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.txt");
    let values: String = (0..20)
        .map(|i| format!("{}\n", (i % 7) as f64 - 3.0))
        .collect();
    std::fs::write(&path, values).unwrap();
    let (code, stderr) = fails(&["allan", path.to_str().unwrap(), "--rate-hz", "1", "--fit"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert_eq!(
        stderr,
        "gyrocompass: noise fit: 1 usable tau points, need at least 2\n"
    );
}

#[test]
fn noise_files_missing_a_directory_or_malformed_name_the_file_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap().to_string();
    let missing = format!("{d}/missing.json");
    let bad = format!("{d}/bad.json");
    std::fs::write(&bad, "{\"bad\": 1\n").unwrap();
    // A file that cannot be opened is bad usage (2), one that does not parse bad data (1).
    let cases = [
        (
            2,
            missing.clone(),
            format!("gyrocompass: {missing}: No such file or directory (os error 2)\n"),
        ),
        (
            2,
            d.clone(),
            format!("gyrocompass: {d}: Is a directory (os error 21)\n"),
        ),
        (
            1,
            bad.clone(),
            format!("gyrocompass: {bad}:2:0: EOF while parsing an object\n"),
        ),
    ];
    for (want, file, expected) in &cases {
        for args in [
            vec!["predict", "--latitude", "50", "--noise", file],
            vec![
                "design",
                "--latitude",
                "50",
                "--budget",
                "3600",
                "--noise",
                file,
            ],
            vec![
                "montecarlo",
                "--latitude",
                "50",
                "--runs",
                "2",
                "--noise",
                file,
            ],
            vec![
                "process",
                "examples/paper-campaign.csv",
                "--estimator",
                "gls",
                "--noise",
                file,
            ],
        ] {
            let (code, stderr) = fails(&args);
            assert_eq!(code, Some(*want), "{args:?}: {stderr}");
            assert_eq!(&stderr, expected, "{args:?}");
        }
    }
}

#[test]
fn logs_missing_or_a_directory_name_the_file_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap().to_string();
    let out = format!("{d}/out.toml");
    let missing = format!("{d}/missing.csv");
    for (file, expected) in [
        (&missing, format!("gyrocompass: {missing}: no such file\n")),
        (
            &d,
            format!("gyrocompass: {d}: is a directory, not a file\n"),
        ),
    ] {
        for args in [
            vec!["process", file],
            vec!["report", file, "-o", &out],
            vec!["calibrate", file, "--latitude", "50", "-o", &out],
            vec!["allan", file],
            vec!["allan", file, "--raw", "f64", "--rate-hz", "1"],
            vec!["imu", file],
        ] {
            let (code, stderr) = fails(&args);
            assert_eq!(code, Some(2), "{args:?}: {stderr}");
            assert_eq!(stderr, expected, "{args:?}");
        }
    }
}
