//! `gyrocompass run` end to end, without hardware: the simulated bench, and the live crate's
//! KVH-1750 and GRBL emulators on pseudo-terminals in this process with the binary as a child.
//! Every run is checked against `gyrocompass process` on its own journal, cycle by cycle and
//! field by field, to the last digit; the clock runs 400–1000× faster than real time.

mod common;

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use gyrocompass_live::clock::ScaledClock;
use gyrocompass_live::emulator::grbl::{GrblEmulator, GrblFaults};
use gyrocompass_live::emulator::kvh::KvhEmulator;
use gyrocompass_live::emulator::signal::Signal;
use gyrocompass_live::table::motion::SharedMotion;
use gyrocompass_live::table::Pose;
use gyrocompass_pipeline::Cyclogram;
use serde_json::Value;

/// The simulator's site (presets `cvg43-paper`, `tactical-cvg`): the truth of the runs.
const TRUTH_AZIMUTH_DEG: f64 = 18.887;
const TRUTH_LATITUDE_DEG: f64 = 50.429;
/// k_h/k_v of `cvg43-paper` (scale_h 1.021 / scale_v 1.280), for eq. 12.
const CVG43_K_RATIO: &str = "0.79766";
/// A result is within this many of its own σ of the truth (a 4σ excursion has probability
/// 6e-5 for a Gaussian error; the seeds are fixed, so the test is deterministic anyway).
const TRUTH_SIGMAS: f64 = 4.0;
/// Longest any child may run before the test gives up, host time.
const CHILD_TIMEOUT: Duration = Duration::from_secs(40);

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gyrocompass"));
    c.current_dir(common::repo_root());
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run gyrocompass")
}

/// `run(args)`, which must succeed; its standard output.
fn run_ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read JSON")).expect("JSON")
}

fn events(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .expect("events.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("event JSON"))
        .collect()
}

/// Compares two values field by field, naming the first path that differs.
fn assert_same(a: &Value, b: &Value, path: &str) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let kx: Vec<&String> = x.keys().collect();
            let ky: Vec<&String> = y.keys().collect();
            assert_eq!(kx, ky, "{path}: fields differ");
            for (k, v) in x {
                assert_same(v, &y[k], &format!("{path}.{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths differ");
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                assert_same(u, v, &format!("{path}[{i}]"));
            }
        }
        _ => assert_eq!(a, b, "{path} differs"),
    }
}

/// `process DIR/raw.csv` with `flags` gives the cycles of the live `results.json` (and of the
/// `cycle_result` events) to the last digit; returns the live results.
fn assert_process_agrees(dir: &Path, flags: &[&str]) -> Value {
    let raw = dir.join("raw.csv");
    let mut args = vec!["process", raw.to_str().unwrap(), "--format", "json"];
    args.extend_from_slice(flags);
    let out = run(&args);
    assert!(
        out.status.success(),
        "process failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let processed: Value = serde_json::from_slice(&out.stdout).unwrap();
    let live = read_json(&dir.join("results.json"));
    assert!(!live["cycles"].as_array().unwrap().is_empty());
    assert_same(&live["cycles"], &processed["cycles"], "cycles");
    assert_same(&live["summary"], &processed["summary"], "summary");
    let told: Vec<Value> = events(dir)
        .into_iter()
        .filter(|e| e["event"] == "cycle_result")
        .map(|e| e["result"].clone())
        .collect();
    assert_same(
        &Value::Array(told),
        &processed["cycles"],
        "cycle_result events",
    );
    live
}

fn assert_truth_within_sigmas(cycle: &Value, corrected: bool) {
    let a = cycle["headline"]["azimuth_deg"].as_f64().unwrap();
    let sa = cycle["headline"]["azimuth_sigma_deg"].as_f64().unwrap();
    let d = (a - TRUTH_AZIMUTH_DEG + 180.0).rem_euclid(360.0) - 180.0;
    assert!(
        d.abs() <= TRUTH_SIGMAS * sa,
        "A = {a} ± {sa}, truth {TRUTH_AZIMUTH_DEG}"
    );
    if corrected {
        let p = cycle["headline"]["latitude_corrected_deg"]
            .as_f64()
            .unwrap();
        let sp = cycle["headline"]["latitude_sigma_deg"].as_f64().unwrap();
        assert!(
            (p - TRUTH_LATITUDE_DEG).abs() <= TRUTH_SIGMAS * sp,
            "φ = {p} ± {sp}, truth {TRUTH_LATITUDE_DEG}"
        );
    }
}

/// Every labelled run of rows in the journal is one whole dwell of `n` samples.
fn assert_whole_dwells(dir: &Path, dwells: usize, n: usize) {
    let raw = std::fs::read_to_string(dir.join("raw.csv")).unwrap();
    let mut runs: Vec<(String, usize)> = Vec::new();
    for l in raw.lines().skip(1) {
        let label = l.split(',').nth(2).unwrap().to_string();
        match runs.last_mut() {
            Some((last, k)) if *last == label => *k += 1,
            _ => runs.push((label, 1)),
        }
    }
    let labelled: Vec<&(String, usize)> = runs.iter().filter(|(l, _)| !l.is_empty()).collect();
    assert_eq!(labelled.len(), dwells, "{labelled:?}");
    assert!(labelled.iter().all(|(_, k)| *k == n), "{labelled:?}");
}

fn wait_with_timeout(child: &mut Child) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if start.elapsed() > CHILD_TIMEOUT {
            let _ = child.kill();
            panic!("gyrocompass run did not finish in {CHILD_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until an event satisfying `pred` is in the journal.
fn wait_for_event(dir: &Path, child: &mut Child, pred: impl Fn(&Value) -> bool) {
    let start = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(dir.join("events.jsonl")) {
            if text
                .lines()
                .filter_map(|l| serde_json::from_str::<Value>(l).ok())
                .any(|e| pred(&e))
            {
                return;
            }
        }
        if let Some(s) = child.try_wait().unwrap() {
            panic!("the run ended ({s}) before the awaited event");
        }
        assert!(start.elapsed() < CHILD_TIMEOUT, "no such event in time");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn max_gap_reaches_the_live_dwells_and_the_process_command_it_suggests() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("live-run");
    let d = dir.to_str().unwrap();
    let out = run(&[
        "run",
        "--gyro",
        "sim",
        "--table",
        "sim",
        "--speed",
        "1000",
        "-o",
        d,
        "--cycles",
        "1",
        "--max-gap",
        "3",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!("gyrocompass process {d}/raw.csv --max-gap 3")),
        "{stdout}"
    );
    let live = assert_process_agrees(&dir, &["--max-gap", "3"]);
    assert_eq!(live["cycles"][0]["complete"], true);
    // A gap that is not a positive number of seconds is bad usage, as in `process`.
    let other = tmp.path().join("other");
    let bad = run(&[
        "run",
        "--gyro",
        "sim",
        "--table",
        "sim",
        "-o",
        other.to_str().unwrap(),
        "--max-gap",
        "0",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(stderr.contains("--max-gap"), "{stderr}");
}

#[test]
fn simulated_bench_equals_process_on_its_journal_and_finds_the_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("live-run");
    let d = dir.to_str().unwrap();
    let flags = ["--latitude", "50.429", "--k-ratio", CVG43_K_RATIO];
    let mut args = vec![
        "run", "--gyro", "sim", "--table", "sim", "--speed", "1000", "-o", d, "--cycles", "2",
    ];
    args.extend_from_slice(&flags);
    let stdout = run_ok(&args);
    // Plain lines (stdout is a pipe): each cycle's result, the campaign, the summary.
    assert!(stdout.contains("cycle 1: A = "), "{stdout}");
    assert!(stdout.contains("cycle 2: A = "), "{stdout}");
    assert!(stdout.contains("done: 2 cycle(s)"), "{stdout}");
    assert!(
        stdout.contains(&format!(
            "gyrocompass process {d}/raw.csv --latitude 50.429"
        )),
        "{stdout}"
    );
    let live = assert_process_agrees(&dir, &flags);
    let cycles = live["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 2);
    for c in cycles {
        assert_eq!(c["complete"], true);
        assert_truth_within_sigmas(c, true);
    }
    assert_whole_dwells(&dir, 16, 120);
    let ev = events(&dir);
    assert_eq!(ev[0]["event"], "started");
    assert_eq!(ev.last().unwrap()["event"], "finished");
    // A second run into the same directory is refused (bad usage) unless resuming.
    let again = run(&["run", "--gyro", "sim", "--table", "sim", "-o", d]);
    assert_eq!(again.status.code(), Some(2));
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.starts_with("gyrocompass: ") && err.contains("--resume") && err.lines().count() == 1,
        "{err}"
    );
}

/// The emulated bench: a KVH 1750 and a GRBL controller on ptys sharing the table's motion.
struct Bench {
    _tmp: tempfile::TempDir,
    kvh: KvhEmulator,
    grbl: GrblEmulator,
    gyro: PathBuf,
    table: PathBuf,
    out: PathBuf,
    speed: f64,
    rate_hz: f64,
}

const BENCH_SPEED: f64 = 400.0;

fn bench(faults: GrblFaults) -> Bench {
    bench_with(BENCH_SPEED, 1.0, Cyclogram::paper().move_s(), faults)
}

/// The bench at `speed`, the gyro at `rate_hz`, the table's moves taking `move_s`.
fn bench_with(
    speed: f64,
    rate_hz: f64,
    move_s: gyrocompass_pipeline::cyclogram::MoveTime,
    faults: GrblFaults,
) -> Bench {
    let tmp = tempfile::tempdir().unwrap();
    let clock = ScaledClock::with_speed(speed).shared();
    let model = gyrocompass_sim::preset::tactical_cvg();
    let motion = SharedMotion::new(Pose::new(0.0, 0.0));
    let gyro = tmp.path().join("gyro");
    let table = tmp.path().join("table");
    let kvh = KvhEmulator::spawn(
        &gyro,
        clock.clone(),
        motion.clone(),
        Signal::new(&model, rate_hz, 7),
        rate_hz,
    )
    .unwrap();
    let grbl = GrblEmulator::spawn(&table, clock, motion, move_s, faults).unwrap();
    Bench {
        out: tmp.path().join("campaign"),
        _tmp: tmp,
        kvh,
        grbl,
        gyro,
        table,
        speed,
        rate_hz,
    }
}

fn bench_command(b: &Bench, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args([
        "run",
        "--gyro",
        &format!("kvh1750:{}?rate_hz={}", b.gyro.display(), b.rate_hz),
        "--table",
        &format!("grbl:{}", b.table.display()),
        "--speed",
        &b.speed.to_string(),
        "--settle",
        "3",
        "-o",
        b.out.to_str().unwrap(),
    ])
    .args(extra)
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

#[test]
fn kvh_and_grbl_emulators_with_bad_frames_and_a_cable_pull() {
    let b = bench(GrblFaults::default());
    // Corrupted and truncated frames from the start.
    b.kvh.faults.corrupt_next.store(3, Ordering::Relaxed);
    b.kvh.faults.truncate_next.store(2, Ordering::Relaxed);
    let mut child = bench_command(&b, &["--jsonl"]).spawn().unwrap();
    // Read standard output as it comes (a full pipe would block the child).
    let mut pipe = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut pipe, &mut text).unwrap();
        text
    });
    // 20 samples into U2's dwell the gyro's pty goes away for 20 s and comes back.
    wait_for_event(&b.out, &mut child, |e| {
        e["event"] == "dwell_started" && e["step"] == 1
    });
    std::thread::sleep(Duration::from_secs_f64(20.0 / BENCH_SPEED));
    b.kvh.faults.close_for(20.0);
    let status = wait_with_timeout(&mut child);
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "{stderr}");
    let ev = events(&b.out);
    let has = |name: &str| ev.iter().any(|e| e["event"] == name);
    assert!(has("gyro_lost") && has("gyro_reconnected"), "{ev:?}");
    assert!(
        ev.iter()
            .any(|e| e["event"] == "dwell_abandoned" && e["step"] == 1),
        "{ev:?}"
    );
    assert!(
        ev.iter()
            .any(|e| e["event"] == "dropped" && e["reason"] == "bad-crc"),
        "{ev:?}"
    );
    assert!(b.kvh.opens.load(Ordering::Relaxed) >= 2);
    // --jsonl: the journal's events and progress lines on stdout, each a JSON object.
    let stdout = reader.join().unwrap();
    let lines: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert!(lines.iter().any(|l| l["event"] == "progress"));
    assert!(lines.iter().any(|l| l["event"] == "cycle_result"));
    assert_eq!(lines.last().unwrap()["event"], "summary");
    let live = assert_process_agrees(&b.out, &[]);
    assert_whole_dwells(&b.out, 8, 120);
    let c = &live["cycles"][0];
    assert_eq!(c["complete"], true);
    assert_truth_within_sigmas(c, false);
}

#[test]
fn grbl_alarm_stops_the_run_with_exit_1_and_the_code_explained() {
    let b = bench(GrblFaults {
        alarm_on_move: Some((3, 1)),
        ..GrblFaults::default()
    });
    let mut child = bench_command(&b, &[]).spawn().unwrap();
    let status = wait_with_timeout(&mut child);
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("gyrocompass: table ")
            && stderr.contains("ALARM:1")
            && stderr.contains("Hard limit"),
        "{stderr}"
    );
    let ev = events(&b.out);
    assert!(
        ev.iter()
            .any(|e| e["event"] == "table_error" && e["kind"] == "alarm"),
        "{ev:?}"
    );
}

/// A short cyclogram (40 s dwells) so that a kill and a resume take a few seconds.
const SHORT_CYCLOGRAM: &str = r#"name = "short"
dwell_s = 40.0
move_s = { min = 1.0, max = 2.0 }
sequence = ["U1", "U2", "U3", "U4", "U1", "U5", "U6", "U1"]

[positions]
U1 = { theta_deg = 0.0 }
U2 = { theta_deg = 90.0 }
U3 = { theta_deg = 180.0 }
U4 = { theta_deg = 270.0 }
U5 = { elevation_deg = 90.0 }
U6 = { elevation_deg = -90.0 }
"#;

#[test]
fn kill_9_mid_dwell_then_resume_completes_the_campaign() {
    let (_tmp, cyclogram, dir) = campaign_with(SHORT_CYCLOGRAM);
    let (c, d) = (cyclogram.to_str().unwrap(), dir.to_str().unwrap());
    let args = sim_jsonl_args(c, d);
    // Read the progress lines (one per sample at 1 Hz) until U3's dwell (step 2) is 10
    // samples in, then kill -9.
    let last_progress_s = kill_9_when(&args, |v| v["step"] == 2 && v["n"].as_u64() >= Some(10))
        .expect("progress lines");
    let raw = std::fs::read_to_string(dir.join("raw.csv")).unwrap();
    let last_row_s: f64 = raw
        .lines()
        .rev()
        .find(|l| l.matches(',').count() == 6)
        .and_then(|l| l.split(',').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or(0.0);
    // Every row is handed to the OS as it is written, before its progress line: nothing the
    // child reported is lost, and what it did not report yet is less than one progress period
    // (1 s of instrument time). The two times are read back from two texts of the same sample
    // (seen: 98.49999999999999 in raw.csv, 98.5 in the progress line), so they are compared to
    // 1 µs, far below the 1 s between samples: a lost row would be a whole second short.
    const SAME_SAMPLE_S: f64 = 1e-6;
    assert!(
        last_row_s >= last_progress_s - SAME_SAMPLE_S,
        "lost: last row {last_row_s} s, last reported sample {last_progress_s} s"
    );
    // The same command without `--jsonl`, resuming.
    let mut resumed = args[..args.len() - 1].to_vec();
    resumed.push("--resume");
    run_ok(&resumed);
    let ev = events(&dir);
    assert!(ev
        .iter()
        .any(|e| e["event"] == "started" && e["resumed"] == true));
    // The interrupted dwell was measured again: 16 whole dwells, and step 2 of cycle 1 twice.
    assert_whole_dwells(&dir, 16, 40);
    assert_eq!(
        ev.iter()
            .filter(|e| e["event"] == "dwell_started" && e["cycle"] == 1 && e["step"] == 2)
            .count(),
        2
    );
    let live = assert_process_agrees(&dir, &["--cyclogram", c]);
    assert_eq!(live["cycles"].as_array().unwrap().len(), 2);
    assert!(live["cycles"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["complete"] == true));
    // Time goes on across the resume.
    let times: Vec<f64> = std::fs::read_to_string(dir.join("raw.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]));
}

/// A temporary directory with the cyclogram `text` and the campaign directory's path in it.
fn campaign_with(text: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let cyclogram = tmp.path().join("cyclogram.toml");
    std::fs::write(&cyclogram, text).unwrap();
    let dir = tmp.path().join("campaign");
    (tmp, cyclogram, dir)
}

/// Two cycles of the cyclogram `c` on the simulated bench at 100× into `d`, events on stdout.
fn sim_jsonl_args<'a>(c: &'a str, d: &'a str) -> [&'a str; 14] {
    [
        "run",
        "--gyro",
        "sim",
        "--table",
        "sim",
        "--speed",
        "100",
        "--cyclogram",
        c,
        "--cycles",
        "2",
        "-o",
        d,
        "--jsonl",
    ]
}

/// Runs `gyrocompass args` (with `--jsonl`) and kills it with SIGKILL at the first `progress` line
/// that satisfies `pred`; returns the time of the last progress line it printed (some may still
/// be in the pipe after the one that matched: the last sample it had).
fn kill_9_when(args: &[&str], pred: impl Fn(&Value) -> bool) -> Option<f64> {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut last_progress_s = None;
    let mut line = String::new();
    while stdout.read_line(&mut line).unwrap() > 0 {
        let v: Value = serde_json::from_str(line.trim()).unwrap();
        line.clear();
        if v["event"] == "progress" {
            last_progress_s = v["time_s"].as_f64();
            if pred(&v) {
                child.kill().unwrap();
                break;
            }
        }
    }
    child.wait().unwrap();
    while stdout.read_line(&mut line).unwrap() > 0 {
        if let Ok(v) = serde_json::from_str::<Value>(line.trim()) {
            if v["event"] == "progress" {
                last_progress_s = v["time_s"].as_f64();
            }
        }
        line.clear();
    }
    last_progress_s
}

/// `run` on the simulated bench at 1000× into `dir`, with `extra` flags.
fn sim_run(dir: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args([
        "run", "--gyro", "sim", "--table", "sim", "--speed", "1000", "-o",
    ])
    .arg(dir)
    .args(extra)
    .stderr(Stdio::piped());
    c
}

#[test]
fn sigterm_writes_the_results_prints_a_summary_and_exits_130() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("campaign");
    let mut child = sim_run(&dir, &["--until-stopped"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_event(&dir, &mut child, |e| e["event"] == "cycle_result");
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = wait_with_timeout(&mut child);
    let mut stdout = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    assert_eq!(status.code(), Some(130), "{stdout}");
    assert!(stdout.contains("stopped: "), "{stdout}");
    let ev = events(&dir);
    assert!(ev.iter().any(|e| e["event"] == "stopped"));
    assert_process_agrees(&dir, &[]);
}

/// The python with pynmea2 of the CI venv, if there is one.
fn pynmea2_python() -> Option<PathBuf> {
    let p = PathBuf::from("/tmp/venv-nmea/bin/python");
    let ok = p.exists()
        && Command::new(&p)
            .args(["-c", "import pynmea2"])
            .status()
            .is_ok_and(|s| s.success());
    ok.then_some(p)
}

#[test]
fn nmea_heading_on_udp_with_valid_checksums() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let port = socket.local_addr().unwrap().port();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("campaign");
    let target = format!("udp://127.0.0.1:{port}");
    let mut child = sim_run(&dir, &["--nmea", &target, "--nmea-period", "20"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut sentences = Vec::new();
    let mut buf = [0u8; 256];
    let start = Instant::now();
    loop {
        if let Ok(n) = socket.recv(&mut buf) {
            sentences.push(String::from_utf8(buf[..n].to_vec()).unwrap());
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        assert!(start.elapsed() < CHILD_TIMEOUT);
    }
    assert!(child.wait().unwrap().success());
    // After the cycle the heading goes out at once: drain what is left.
    while let Ok(n) = socket.recv(&mut buf) {
        sentences.push(String::from_utf8(buf[..n].to_vec()).unwrap());
    }
    assert!(sentences.len() >= 3, "{sentences:?}");
    for s in &sentences {
        // The checksum computed here: XOR of the bytes between '$' and '*', two hex digits.
        let body = s
            .strip_prefix('$')
            .and_then(|r| r.strip_suffix("\r\n"))
            .unwrap_or_else(|| panic!("framing: {s:?}"));
        let (text, sum) = body.split_once('*').unwrap();
        let xor = text.bytes().fold(0u8, |a, b| a ^ b);
        assert_eq!(sum, format!("{xor:02X}"), "{s:?}");
    }
    assert!(
        sentences[0].starts_with("$HETHS,0.0,V*"),
        "no valid heading before the first cycle: {sentences:?}"
    );
    let azimuth = read_json(&dir.join("results.json"))["cycles"][0]["headline"]["azimuth_deg"]
        .as_f64()
        .unwrap();
    let hdt = format!("$HEHDT,{:.1},T*", azimuth);
    let ths = format!("$HETHS,{:.1},A*", azimuth);
    assert!(
        sentences.iter().any(|s| s.starts_with(&hdt)),
        "{hdt} in {sentences:?}"
    );
    assert!(
        sentences.iter().any(|s| s.starts_with(&ths)),
        "{ths} in {sentences:?}"
    );
    if let Some(py) = pynmea2_python() {
        // pynmea2 has no THS class: its checksum function and sentence pattern check THS, and
        // its parser reads HDT.
        let script = r#"
import sys, pynmea2
for line in sys.stdin.read().split("\r\n"):
    if not line:
        continue
    if line.startswith("$HETHS"):
        m = pynmea2.NMEASentence.sentence_re.match(line)
        body, hh = line[1:].split("*")
        assert "%02X" % pynmea2.NMEASentence.checksum(body) == hh, line
        assert m.group("checksum") == hh
        print("THS", body.split(",")[1])
    else:
        m = pynmea2.parse(line, check=True)
        print("HDT", m.heading)
"#;
        let mut child = Command::new(py)
            .args(["-c", script])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        std::io::Write::write_all(child.stdin.as_mut().unwrap(), sentences.concat().as_bytes())
            .unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8(out.stdout).unwrap();
        assert_eq!(text.lines().count(), sentences.len(), "{text}");
        assert!(text.contains(&format!("HDT {:.1}", azimuth)), "{text}");
    } else {
        eprintln!("SKIPPED the pynmea2 check: no /tmp/venv-nmea/bin/python with pynmea2");
    }
}

/// The runs of labelled rows of a journal: (label, rows, first and last line's θ).
fn labelled_runs(dir: &Path) -> Vec<(String, usize, Vec<f64>)> {
    let raw = std::fs::read_to_string(dir.join("raw.csv")).unwrap();
    let mut runs: Vec<(String, usize, Vec<f64>)> = Vec::new();
    let mut previous = String::new();
    for l in raw.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let (label, theta) = (f[2].to_string(), f[3].parse::<f64>().unwrap_or(f64::NAN));
        if label.is_empty() {
            previous.clear();
            continue;
        }
        match runs.last_mut() {
            Some((last, k, thetas)) if *last == label && previous == label => {
                *k += 1;
                thetas.push(theta);
            }
            _ => runs.push((label.clone(), 1, vec![theta])),
        }
        previous = label;
    }
    runs
}

/// A carousel cycle's journal: one block of `n` turning rows (`ROT`), each θ in [0, 360) one
/// step of `step_deg` (± `tol_deg`) after the last (wrapped), then the static dwells of
/// `dwell_n` rows, `cycles` times.
fn assert_carousel_rows(
    dir: &Path,
    cycles: usize,
    n: std::ops::RangeInclusive<usize>,
    step_deg: f64,
    tol_deg: f64,
    dwell_n: usize,
) {
    let runs = labelled_runs(dir);
    let shape: Vec<(&str, usize)> = runs.iter().map(|(l, k, _)| (l.as_str(), *k)).collect();
    assert_eq!(shape.len(), 3 * cycles, "{shape:?}");
    for c in shape.chunks(3) {
        assert!(c[0].0 == "ROT" && n.contains(&c[0].1), "{shape:?}");
        assert_eq!(&c[1..], &[("UP", dwell_n), ("DN", dwell_n)], "{shape:?}");
    }
    for (_, _, thetas) in runs.iter().filter(|(l, _, _)| l == "ROT") {
        assert!(
            thetas.iter().all(|t| (0.0..360.0).contains(t)),
            "{thetas:?}"
        );
        for w in thetas.windows(2) {
            let step = (w[1] - w[0]).rem_euclid(360.0);
            assert!((step - step_deg).abs() <= tol_deg, "step {step}° in {w:?}");
        }
    }
}

#[test]
fn simulated_carousel_equals_process_on_its_journal_and_finds_the_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("carousel");
    let d = dir.to_str().unwrap();
    let flags = [
        "--cyclogram",
        "examples/carousel.cyclogram.toml",
        "--latitude",
        "50.429",
        "--k-ratio",
        CVG43_K_RATIO,
    ];
    let mut args = vec![
        "run", "--gyro", "sim", "--table", "sim", "--speed", "200", "-o", d, "--cycles", "2",
    ];
    args.extend_from_slice(&flags);
    let stdout = run_ok(&args);
    assert!(stdout.contains("cycle 1 step 1/3 ROT"), "{stdout}");
    assert!(stdout.contains("cycle 2: A = "), "{stdout}");
    let live = assert_process_agrees(&dir, &flags);
    let cycles = live["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 2);
    for c in cycles {
        // Ten whole turns of 60 rows at 1 Hz, none left over, and the two static dwells.
        let k = &c["carousel"];
        assert_eq!(k["revolutions"], 10, "{k}");
        assert_eq!(k["samples"], 600, "{k}");
        assert_eq!(k["samples_unused"], 0, "{k}");
        assert_eq!(k["dwells"], 2, "{k}");
        assert!(
            (k["mean_rate_dps"].as_f64().unwrap() - 6.0).abs() < 1e-9,
            "{k}"
        );
        // The azimuth within its σ's bound; the latitude of the UP/DN dwells is not checked
        // here (its σ does not hold the model's Gauss–Markov drift over two 120 s dwells:
        // `simulate`'s own carousel logs give the same scatter).
        assert_truth_within_sigmas(c, false);
    }
    // The simulated table's angle is exact: each turning row 6° after the last.
    assert_carousel_rows(&dir, 2, 600..=600, 6.0, 1e-9, 120);
    // The rotation is journalled as step 0 of each cycle, a dwell with the rotation's label.
    let ev = events(&dir);
    let rot: Vec<&Value> = ev
        .iter()
        .filter(|e| e["event"] == "dwell_ended" && e["label"] == "ROT")
        .collect();
    assert_eq!(rot.len(), 2);
    assert!(rot.iter().all(|e| e["step"] == 0 && e["samples"] == 600));
}

#[test]
fn a_manual_table_refuses_a_carousel_with_a_usage_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run(&[
        "run",
        "--gyro",
        "ascii:/dev/null",
        "--table",
        "manual",
        "--cyclogram",
        "examples/carousel.cyclogram.toml",
        "-o",
        tmp.path().join("c").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("gyrocompass: ")
            && err.contains("--table manual")
            && err.lines().count() == 1,
        "{err}"
    );
    assert!(!tmp.path().join("c").exists(), "nothing is written");
}

/// A short carousel cyclogram: `revolutions` turns at `rate_dps` from `start_deg`, then UP and
/// DN dwells of 40 s, moves of `move_s` = (min, max) s.
fn short_carousel(rate_dps: f64, start_deg: f64, revolutions: u32, move_s: (f64, f64)) -> String {
    format!(
        r#"name = "short-carousel"
dwell_s = 40.0
move_s = {{ min = {:?}, max = {:?} }}
rotation = {{ rate_dps = {rate_dps:?}, start_deg = {start_deg:?}, revolutions = {revolutions} }}
sequence = ["UP", "DN"]

[positions]
UP = {{ elevation_deg = 90.0 }}
DN = {{ elevation_deg = -90.0 }}
"#,
        move_s.0, move_s.1
    )
}

#[test]
fn kvh_and_grbl_emulators_run_a_carousel() {
    // 3 turns at 12 °/s (30 s a turn), the gyro at 10 Hz, the clock at ×20.
    let text = short_carousel(12.0, 30.0, 3, (2.0, 5.0));
    let c = Cyclogram::from_toml_str(&text, "short-carousel").unwrap();
    let b = bench_with(20.0, 10.0, c.move_s(), GrblFaults::default());
    let cyclogram = b.out.with_file_name("carousel.toml");
    std::fs::write(&cyclogram, text).unwrap();
    let dir = b.out.clone();
    let flags = ["--cyclogram", cyclogram.to_str().unwrap()];
    let mut child = bench_command(&b, &flags).spawn().unwrap();
    let status = wait_with_timeout(&mut child);
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    // The turn is one G1 feed move at 12 °/s = 720 °/min, after the settings were read.
    let lines = b.grbl.lines();
    assert!(lines.iter().any(|l| l == "$$"), "{lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("G1 X") && l.ends_with(" Y0.0000 F720.0000")),
        "{lines:?}"
    );
    let live = assert_process_agrees(&dir, &flags);
    let cycle = &live["cycles"][0];
    assert_eq!(cycle["carousel"]["revolutions"], 3, "{cycle}");
    assert_eq!(cycle["carousel"]["samples_unused"], 0, "{cycle}");
    // 3 turns of 300 rows at 10 Hz, each θ extrapolated from GRBL's status reports: 1.2° a
    // row but for the reports' errors (their stamps' host-time jitter, ×20 on this clock), so
    // the rows that make 3 whole turns by their angles are a few more or less than 900.
    assert_carousel_rows(&dir, 1, 890..=910, 1.2, 0.6, 400);
    let a = cycle["headline"]["azimuth_deg"].as_f64().unwrap();
    let d = (a - TRUTH_AZIMUTH_DEG + 180.0).rem_euclid(360.0) - 180.0;
    eprintln!(
        "emulated carousel: A = {a}, {d:+} from the truth, σ {}",
        cycle["headline"]["azimuth_sigma_deg"]
    );
    assert!(d.abs() < 2.0, "A = {a}, truth {TRUTH_AZIMUTH_DEG}");
}

#[test]
fn kill_9_mid_rotation_then_resume_turns_again_and_completes_the_campaign() {
    // 2 turns at 6 °/s: 120 rows at 1 Hz.
    let (_tmp, cyclogram, dir) = campaign_with(&short_carousel(6.0, 0.0, 2, (1.0, 2.0)));
    let (c, d) = (cyclogram.to_str().unwrap(), dir.to_str().unwrap());
    let args = sim_jsonl_args(c, d);
    // 30 turning rows into cycle 1's rotation (step 0), kill -9.
    kill_9_when(&args, |v| {
        v["step"] == 0 && v["label"] == "ROT" && v["n"].as_u64() >= Some(30)
    })
    .expect("progress lines");
    // The same command without `--jsonl`, resuming.
    let mut resumed = args[..args.len() - 1].to_vec();
    resumed.push("--resume");
    run_ok(&resumed);
    let ev = events(&dir);
    // The interrupted rotation was turned again from its start: step 0 of cycle 1 twice.
    assert_eq!(
        ev.iter()
            .filter(|e| e["event"] == "dwell_started" && e["cycle"] == 1 && e["step"] == 0)
            .count(),
        2
    );
    // Its rows were unlabelled: two whole rotations of 120 rows and their dwells remain.
    assert_carousel_rows(&dir, 2, 120..=120, 6.0, 1e-9, 40);
    let live = assert_process_agrees(&dir, &["--cyclogram", c]);
    let cycles = live["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 2);
    for cy in cycles {
        assert_eq!(cy["carousel"]["revolutions"], 2, "{cy}");
        assert_eq!(cy["carousel"]["samples_unused"], 0, "{cy}");
    }
}

#[test]
fn a_noise_free_simulated_carousel_gives_the_truth_to_rounding() {
    // `sim:ideal` has no noise and equal scale factors: the turning rows are the exact
    // interval means of the Earth rate at exact angles, so the carousel least squares returns
    // the site (a wrong interval mean, angle or time would show as a bias far above 1e-9°).
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ideal");
    let flags = ["--cyclogram", "examples/carousel.cyclogram.toml"];
    let mut args = vec![
        "run",
        "--gyro",
        "sim:ideal",
        "--table",
        "sim",
        "--speed",
        "400",
        "-o",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(&flags);
    run_ok(&args);
    let live = assert_process_agrees(&dir, &flags);
    let h = &live["cycles"][0]["headline"];
    let a = h["azimuth_deg"].as_f64().unwrap();
    let phi = h["latitude_deg"].as_f64().unwrap();
    assert!((a - TRUTH_AZIMUTH_DEG).abs() < 1e-9, "A = {a}");
    assert!((phi - TRUTH_LATITUDE_DEG).abs() < 1e-9, "φ = {phi}");
}
