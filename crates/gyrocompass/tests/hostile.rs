//! Hostile input to the binary, the simulator and the accuracy commands: each case ends in one
//! line on stderr and exit 1 (bad data) or 2 (bad usage), in bounded time and memory, with no
//! panic. Results go to standard output through a writer, so a full disk is an error and a
//! closed pipe a quiet success.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The paper's example log.
const EXAMPLE: &str = "examples/paper-campaign.csv";

/// Longest a refusal may take: it happens before any work starts.
const REFUSAL_TIME: Duration = Duration::from_secs(10);

/// Runs, asserts the exit code, an empty stdout and the exact one-line stderr, in bounded time.
fn refused(args: &[&str], code: i32, message: &str) {
    let start = Instant::now();
    let out = common::run(args);
    let elapsed = start.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
    assert_eq!(stderr, format!("gyrocompass: {message}\n"), "{args:?}");
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    assert!(elapsed < REFUSAL_TIME, "{args:?} took {elapsed:?}");
}

/// Runs with stdout on a device that is always full.
fn to_dev_full(args: &[&str]) -> Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
        .args(args)
        .current_dir(common::repo_root())
        .stdout(full)
        .stderr(Stdio::piped())
        .output()
        .expect("run gyrocompass")
}

/// Runs with stdout on a pipe whose reading end is closed before anything is written.
fn to_closed_pipe(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
        .args(args)
        .current_dir(common::repo_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run gyrocompass");
    drop(child.stdout.take());
    child.wait_with_output().expect("wait")
}

/// `predict` with a white noise and a cyclogram file.
fn predict(cyclogram: &str) -> [&str; 7] {
    [
        "predict",
        "--latitude",
        "50",
        "--arw",
        "0.01",
        "--cyclogram",
        cyclogram,
    ]
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A four-position cyclogram with a dwell and a move range.
fn cyclogram(dir: &Path, name: &str, dwell_s: &str, move_max_s: &str) -> String {
    let path = dir.join(name);
    std::fs::write(
        &path,
        format!(
            "dwell_s = {dwell_s}\nmove_s = {{ min = 5.0, max = {move_max_s} }}\nsequence = [\"U1\", \"U2\", \"U3\", \"U4\"]\n[positions]\nU1 = {{ theta_deg = 0 }}\nU2 = {{ theta_deg = 90 }}\nU3 = {{ theta_deg = 180 }}\nU4 = {{ theta_deg = 270 }}\n"
        ),
    )
    .expect("write cyclogram");
    path.to_str().expect("utf-8").to_string()
}

#[test]
fn design_budgets_are_bounded_and_checked_at_parse_time() {
    let base = [
        "design",
        "--latitude",
        "50.429",
        "--arw",
        "0.01",
        "--budget",
    ];
    let with = |b: &'static str| {
        let mut v = base.to_vec();
        v.push(b);
        v
    };
    refused(
        &with("1e19"),
        1,
        "budget: 1e19 s is longer than the limit of 86400 s (one day)",
    );
    refused(
        &with("1e12"),
        1,
        "budget: 1e12 s is longer than the limit of 86400 s (one day)",
    );
    refused(
        &with("nan"),
        2,
        "invalid value 'nan' for '--budget <S>': \"nan\" is not a finite number",
    );
    refused(
        &with("0"),
        2,
        "invalid value '0' for '--budget <S>': \"0\" is not a positive number",
    );
}

#[test]
fn cyclogram_sizes_are_bounded_before_allocating() {
    let dir = tempfile::tempdir().expect("tempdir");
    let huge = cyclogram(dir.path(), "huge.toml", "1e300", "15.0");
    let long = cyclogram(dir.path(), "long.toml", "1e9", "15.0");
    let far = cyclogram(dir.path(), "far.toml", "120", "1e300");
    let dense = cyclogram(dir.path(), "dense.toml", "1e6", "15.0");
    let dwell_msg = ": dwell_s: must be a positive number of seconds up to 1e7";
    for c in [&huge, &long] {
        refused(&predict(c), 1, &format!("{c}{dwell_msg}"));
        refused(
            &["montecarlo", "--runs", "10", "--cyclogram", c],
            1,
            &format!("{c}{dwell_msg}"),
        );
    }
    refused(
        &["montecarlo", "--runs", "10", "--cyclogram", &far],
        1,
        &format!("{far}: move_s: needs 0 <= min <= max <= 3600 seconds"),
    );
    refused(
        &[
            "predict",
            "--latitude",
            "50",
            "--arw",
            "0.01",
            "--rate-hz",
            "1000",
            "--cyclogram",
            &dense,
        ],
        1,
        "cyclogram: one cycle has 4.000e9 samples at 1000 Hz, more than the limit of 1e7 (shorter dwells or a lower rate)",
    );
}

#[test]
fn a_cyclogram_of_a_hundred_thousand_steps_is_refused_at_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("many.toml");
    let mut text = String::from("dwell_s = 60\nsequence = [");
    for i in 0..100_000 {
        text.push_str(&format!("\"P{i}\","));
    }
    text.push_str("]\n[positions]\n");
    for i in 0..100_000 {
        text.push_str(&format!("P{i} = {{ theta_deg = {} }}\n", i % 360));
    }
    std::fs::write(&path, text).expect("write");
    let p = s(&path);
    refused(
        &predict(p),
        1,
        &format!("{p}: sequence: has 100000 steps, more than the limit of 1000"),
    );
}

#[test]
fn montecarlo_runs_are_bounded() {
    refused(
        &["montecarlo", "--runs", "1000000000000"],
        2,
        "invalid value '1000000000000' for '--runs <N>': 1000000000000 is not in 2..=1000000",
    );
}

#[test]
fn simulations_are_bounded_before_the_first_row() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("sim");
    let o = s(&out);
    refused(
        &["simulate", "--rate-hz", "1e-300", "-o", o],
        2,
        "the simulation would be too large: a campaign of 3.840e302 s, longer than the limit of 1e8 s (shorter gaps, fewer cycles, or a higher rate)",
    );
    refused(
        &["simulate", "--cycles", "4294967295", "-o", o],
        2,
        "the simulation would be too large: 9.526e12 rows, more than the limit of 1e8 (fewer cycles or power-ons, shorter dwells or settling, or a lower rate)",
    );
    let model = dir.path().join("settle.toml");
    std::fs::write(&model, "[table]\nsettle_s = 1e300\n").expect("write");
    refused(
        &["simulate", "--model", s(&model), "-o", o],
        2,
        "the simulation would be too large: 1.920e302 rows, more than the limit of 1e8 (fewer cycles or power-ons, shorter dwells or settling, or a lower rate)",
    );
    let huge = cyclogram(dir.path(), "huge.toml", "1e300", "15.0");
    refused(
        &["simulate", "--cyclogram", &huge, "-o", o],
        1,
        &format!("{huge}: dwell_s: must be a positive number of seconds up to 1e7"),
    );
    assert!(!out.exists(), "nothing is created for a refused simulation");
}

#[test]
fn simulate_refuses_a_file_or_a_non_empty_directory_unless_forced() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("f");
    std::fs::write(&file, "x").expect("write");
    refused(
        &["simulate", "-o", s(&file)],
        2,
        &format!(
            "{}: exists and is not a directory (-o names the output directory)",
            s(&file)
        ),
    );
    let out = dir.path().join("sim");
    let small = ["--cycles", "1", "--power-ons", "1", "-o", s(&out)];
    let mut args = vec!["simulate"];
    args.extend_from_slice(&small);
    assert_eq!(common::run(&args).status.code(), Some(0));
    refused(
        &args,
        2,
        &format!(
            "{}: the output directory is not empty (give --force to write into it)",
            s(&out)
        ),
    );
    args.push("--force");
    assert_eq!(common::run(&args).status.code(), Some(0));
}

/// Commands that write results to standard output (in a scratch directory `dir`), one of each
/// writer: the model TOML, the simulation summary, the demo table and JSON, the calibration
/// summary, the process JSON and CSV, the design table and JSON.
fn writers(dir: &Path) -> Vec<Vec<String>> {
    let cases = [
        "simulate --print-model",
        "simulate --cycles 1 --power-ons 1 -o {dir}/sim",
        "demo --dir {dir}/demo",
        "demo --dir {dir}/demo --format json",
        "calibrate examples/paper-campaign.csv --latitude 50.429 -o {dir}/cal.toml",
        "process examples/paper-campaign.csv --format json",
        "process examples/paper-campaign.csv --format csv",
        "design --latitude 50.429 --arw 0.01",
        "design --latitude 50.429 --arw 0.01 --format json",
    ];
    cases
        .iter()
        .map(|c| {
            c.split_whitespace()
                .map(|a| a.replace("{dir}", s(dir)))
                .collect()
        })
        .collect()
}

#[test]
fn a_full_disk_is_one_line_and_exit_1() {
    let dir = tempfile::tempdir().expect("tempdir");
    for args in writers(dir.path()) {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = to_dev_full(&args);
        assert_eq!(
            String::from_utf8_lossy(&out.stderr),
            "gyrocompass: standard output: No space left on device (os error 28)\n",
            "{args:?}"
        );
        assert_eq!(out.status.code(), Some(1), "{args:?}");
    }
}

#[test]
fn a_closed_pipe_is_a_quiet_success() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cases = writers(dir.path());
    cases.push(vec!["--help".into()]);
    for args in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = to_closed_pipe(&args);
        assert_eq!(String::from_utf8_lossy(&out.stderr), "", "{args:?}");
        assert_eq!(out.status.code(), Some(0), "{args:?}");
    }
}

#[test]
fn a_missing_input_file_is_bad_usage_named_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let o = s(&out);
    for args in [
        &["process", "no/such.csv"][..],
        &["report", "no/such.csv", "-o", o],
        &["calibrate", "no/such.csv", "--latitude", "50", "-o", o],
    ] {
        refused(args, 2, "no/such.csv: no such file");
    }
    for args in [&["allan", "no/such.csv"][..], &["imu", "no/such.csv"]] {
        refused(args, 2, "no/such.csv: no such file");
    }
    for args in [
        &["imu", "crates"][..],
        &["allan", "crates"],
        &["process", "crates"],
    ] {
        refused(args, 2, "crates: is a directory, not a file");
    }
}

/// Runs with `input` on standard input.
fn with_stdin(args: &[&str], input: &[u8]) -> Output {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
        .args(args)
        .current_dir(common::repo_root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run gyrocompass");
    let mut stdin = child.stdin.take().expect("stdin");
    let input = input.to_vec();
    let feeder = std::thread::spawn(move || {
        // The command may stop reading early (an error): a closed pipe is fine here.
        let _ = stdin.write_all(&input);
    });
    let out = child.wait_with_output().expect("wait");
    feeder.join().expect("feeder");
    out
}

#[test]
fn a_dash_reads_standard_input() {
    let root = common::repo_root();
    let log = std::fs::read(root.join(EXAMPLE)).expect("example");
    let from_file = common::run_json(&["process", EXAMPLE, "--format", "json"]);
    let out = with_stdin(&["process", "-", "--format", "json"], &log);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let from_stdin: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(from_stdin["cycles"], from_file["cycles"]);
    assert_eq!(from_stdin["summary"], from_file["summary"]);
    assert_eq!(from_stdin["input"]["files"][0]["path"], "<stdin>");

    let bad = b"time_s,rate_dph,position\n0,abc,U1\n";
    let out = with_stdin(&["process", "-"], bad);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "gyrocompass: <stdin>:2:2: column rate_dph: \"abc\" is not a number\n"
    );
    refused(
        &["process", "-", "-"],
        2,
        "standard input (-) can be read only once",
    );

    let dir = tempfile::tempdir().expect("tempdir");
    let html = dir.path().join("r.html");
    let out = with_stdin(
        &["report", "-", "--latitude", "50.429", "-o", s(&html)],
        &log,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(&html).expect("report");
    assert!(
        page.contains("&lt;stdin&gt;"),
        "the provenance names standard input"
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        format!(
            "report of 6 cycles written to {} ({} bytes)\n",
            s(&html),
            page.len()
        )
    );

    let cal = dir.path().join("cal.toml");
    let out = with_stdin(
        &["calibrate", "-", "--latitude", "50.429", "-o", s(&cal)],
        &log,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&cal).expect("calibration");
    assert!(text.contains("\"<stdin>\""), "{text}");

    let values: String = (0..4096)
        .map(|i| format!("{}\n", (i % 7) as f64 * 0.01))
        .collect();
    let from_stdin = with_stdin(&["allan", "-", "--rate-hz", "1"], values.as_bytes());
    let file = dir.path().join("values.txt");
    std::fs::write(&file, &values).expect("write");
    let from_file = common::run(&["allan", s(&file), "--rate-hz", "1"]);
    assert!(
        from_stdin.status.success(),
        "{}",
        String::from_utf8_lossy(&from_stdin.stderr)
    );
    assert_eq!(from_stdin.stdout, from_file.stdout);
}

#[test]
fn a_report_from_a_fifo_reads_it_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fifo = dir.path().join("log.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(made.success());
    let log = std::fs::read(common::repo_root().join(EXAMPLE)).expect("example");
    let writer_path = fifo.clone();
    // Writes the log into the FIFO once; a second open by the reader would block for ever.
    let writer = std::thread::spawn(move || std::fs::write(writer_path, log).expect("fifo"));
    let html = dir.path().join("r.html");
    let start = Instant::now();
    let out = common::run(&["report", s(&fifo), "--latitude", "50.429", "-o", s(&html)]);
    writer.join().expect("writer");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(start.elapsed() < Duration::from_secs(60));
    let page = std::fs::read_to_string(&html).expect("report");
    assert!(page.contains(s(&fifo)), "the provenance names the FIFO");
}

#[test]
fn outputs_never_overwrite_an_input_and_say_what_is_wrong() {
    let dir = tempfile::tempdir().expect("tempdir");
    let copy = dir.path().join("log.csv");
    std::fs::copy(common::repo_root().join(EXAMPLE), &copy).expect("copy");
    let before = std::fs::read(&copy).expect("read");
    let c = s(&copy);
    for cmd in ["report", "calibrate"] {
        refused(
            &[cmd, c, "--latitude", "50.429", "-o", c],
            2,
            &format!("{c}: is the input {c}: refusing to overwrite it (give -o another file)"),
        );
    }
    assert_eq!(
        std::fs::read(&copy).expect("read"),
        before,
        "the log is intact"
    );
    let d = s(dir.path());
    refused(
        &["report", c, "-o", d],
        2,
        &format!("{d}: is a directory (-o names a file)"),
    );
    refused(
        &["process", c, "--plot", c],
        2,
        &format!("{c}: exists and is not a directory (--plot names a directory)"),
    );
}

#[test]
fn imu_reads_a_csv_record_from_standard_input() {
    // A level gyro triad (right, forward, up) facing north at 45°: ω = Ω (0, cos φ, sin φ), with
    // a small deterministic ripple so that the measured noise is not zero.
    let earth_dps = 15.041_067 / 3600.0;
    let (c, s45) = (45f64.to_radians().cos(), 45f64.to_radians().sin());
    let mut csv = String::from("time_s,gx_dps,gy_dps,gz_dps\n");
    for k in 0..1200 {
        let wiggle = 1e-6 * ((k * 7919 % 13) as f64 - 6.0);
        csv.push_str(&format!(
            "{},{},{},{}\n",
            k as f64 * 0.1,
            wiggle,
            earth_dps * c - wiggle,
            earth_dps * s45 + 0.5 * wiggle
        ));
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("imu.csv");
    std::fs::write(&file, &csv).expect("write");
    let from_file = common::run_json(&["imu", s(&file), "--format", "json"]);
    let out = with_stdin(&["imu", "-", "--format", "json"], csv.as_bytes());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let from_stdin: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for field in ["heading_deg", "latitude_deg", "earth_rate_dph"] {
        assert!(from_stdin[field].is_f64(), "{field}");
        assert_eq!(from_stdin[field], from_file[field], "{field}");
    }
    refused(
        &["imu", "-", "--input", "psins"],
        2,
        "a PSINS record is read from a file: standard input is CSV",
    );
}
