//! `gyrocompass imu` run as a binary on files: the real RLG record (PSINS format), simulated CSV
//! logs in FRD axes with unit flags and suffixes, calibration files, the level-mount fallback, and
//! the exit codes for bad data and bad usage. JSON is decoded into test-owned types.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gyrocompass_core::math::wrap_pi;
use gyrocompass_core::units::{deg_to_rad, rad_per_s_to_dph, rad_to_deg};
use gyrocompass_imu::axes::AxisConvention;
use gyrocompass_imu::reference::{shared_data_path, LASERGYRO_IMU};
use gyrocompass_imu::sim::{simulate, ImuSimConfig};
use serde::Deserialize;

/// Noise-free simulated logs written with 17 significant digits and read back: the round trip is
/// exact to ~1e-16 relative, so 1e-7° covers it with a wide margin.
const CSV_EXACT_DEG: f64 = 1e-7;

#[derive(Debug, Deserialize)]
struct Bias {
    source: String,
    gyro_misalignment_corrected: bool,
}

#[derive(Debug, Deserialize)]
struct Excluded {
    start_s: f64,
    end_s: f64,
    reasons: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct Window {
    heading_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct Input {
    format: String,
    header: Option<serde_json::Value>,
}

#[derive(Debug, Deserialize)]
struct Report {
    heading_deg: f64,
    heading_sigma_deg: Option<f64>,
    latitude_deg: f64,
    latitude_sigma_deg: Option<f64>,
    earth_rate_dph: f64,
    roll_deg: f64,
    pitch_deg: f64,
    levelling: String,
    bias: Bias,
    windows: Vec<Window>,
    excluded: Vec<Excluded>,
    notes: Vec<String>,
    input: Input,
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
        .args(args)
        .output()
        .expect("run gyrocompass")
}

fn json(args: &[&str]) -> Report {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("decode JSON")
}

fn shared_record() -> PathBuf {
    let repo_root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    shared_data_path(&repo_root, LASERGYRO_IMU).unwrap_or_else(|e| panic!("{e}"))
}

/// Writes a simulated record as CSV in FRD axes: gyro in °/s (suffix), accel in g (flag).
fn write_csv(dir: &Path, cfg: &ImuSimConfig, with_accel: bool) -> PathBuf {
    let rec = simulate(cfg).unwrap();
    let path = dir.join("imu.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    writeln!(f, "# simulated, seed {}", cfg.seed).unwrap();
    if with_accel {
        writeln!(f, "time_s,wx_dps,wy_dps,wz_dps,fx,fy,fz,temperature_c").unwrap();
    } else {
        writeln!(f, "time_s,gx_dps,gy_dps,gz_dps").unwrap();
    }
    let accel = rec.accel_mps2.as_ref().unwrap();
    for ((t, w), a) in rec.time_s.iter().zip(&rec.gyro_rad_s).zip(accel) {
        let w = w.map(|v| rad_per_s_to_dph(v) / 3600.0);
        write!(f, "{t:.17e},{:.17e},{:.17e},{:.17e}", w.x, w.y, w.z).unwrap();
        if with_accel {
            let a = a / gyrocompass_imu::csv_log::STANDARD_GRAVITY_MPS2;
            write!(f, ",{:.17e},{:.17e},{:.17e},21.5", a.x, a.y, a.z).unwrap();
        }
        writeln!(f).unwrap();
    }
    path
}

#[test]
fn rlg_record_through_the_binary() {
    let path = shared_record();
    let r = json(&["imu", path.to_str().unwrap(), "--format", "json"]);
    assert!((r.latitude_deg - 34.246).abs() < 0.2, "{}", r.latitude_deg);
    assert!((r.heading_deg - 90.6).abs() < 1.0, "{}", r.heading_deg);
    assert!((r.earth_rate_dph / 15.041 - 1.0).abs() < 0.02);
    assert!(r.heading_sigma_deg.is_some() && r.latitude_sigma_deg.is_some());
    assert_eq!(r.input.format, "psins");
    let header = r.input.header.expect("PSINS header in the input block");
    assert_eq!(header["yaw0_deg"], -90.6);
    assert!(r.excluded[0].start_s < 1.0 && r.excluded[0].end_s > 60.0);
    assert!(r.excluded[0].reasons.iter().any(|s| s == "gyro variance"));
    assert!(r.windows.iter().filter(|w| w.heading_deg.is_some()).count() >= 5);
    assert_eq!(r.bias.source, "zero");

    // The table names the same numbers.
    let out = run(&["imu", path.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&format!("heading     {:.3} ±", r.heading_deg)),
        "{text}"
    );
    assert!(text.contains("excluded intervals"));
}

#[test]
fn csv_in_frd_axes_with_unit_flags_and_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = ImuSimConfig {
        latitude_deg: 60.2,
        heading_deg: 317.0,
        roll_deg: -5.0,
        pitch_deg: 8.0,
        axes: AxisConvention::Frd,
        sample_rate_hz: 10.0,
        duration_s: 200.0,
        gyro_bias_dph: [0.2, -0.1, 0.05],
        gyro_misalignment: [[0.0, 5e-4, 0.0], [0.0, 0.0, -3e-4], [2e-4, 0.0, 0.0]],
        ..ImuSimConfig::default()
    };
    let path = write_csv(dir.path(), &cfg, true);
    let p = path.to_str().unwrap();
    let cal = dir.path().join("cal.toml");
    std::fs::write(
        &cal,
        "[gyro]\nbias_dph = [0.2, -0.1, 0.05]\nmisalignment = [[0.0, 5e-4, 0.0], [0.0, 0.0, -3e-4], [2e-4, 0.0, 0.0]]\n",
    )
    .unwrap();
    let args = [
        "imu",
        p,
        "--axes",
        "frd",
        "--gyro-columns",
        "wx_dps,wy_dps,wz_dps",
        "--accel-columns",
        "fx,fy,fz",
        "--accel-unit",
        "g",
        "--format",
        "json",
        "--calibration",
        cal.to_str().unwrap(),
    ];
    let r = json(&args);
    let herr = rad_to_deg(wrap_pi(deg_to_rad(r.heading_deg - 317.0)));
    assert!(herr.abs() < CSV_EXACT_DEG, "{}", r.heading_deg);
    assert!((r.latitude_deg - 60.2).abs() < CSV_EXACT_DEG);
    assert!((r.roll_deg + 5.0).abs() < CSV_EXACT_DEG && (r.pitch_deg - 8.0).abs() < CSV_EXACT_DEG);
    assert_eq!(r.bias.source, "file");
    assert!(r.bias.gyro_misalignment_corrected);
    assert_eq!(r.levelling, "accelerometer");
    assert_eq!(r.input.format, "csv");

    // Given biases only (misalignment left in): close but not exact; stated as "given".
    let mut given = args[..args.len() - 2].to_vec();
    given.extend(["--gyro-bias-dph", "0.2,-0.1,0.05"]);
    let r = json(&given);
    assert_eq!(r.bias.source, "given");
    assert!(!r.bias.gyro_misalignment_corrected);

    // Wrong axis convention: a different, wrong answer, not an error.
    let mut rfu = args.to_vec();
    rfu[3] = "rfu";
    let r = json(&rfu);
    assert!((r.heading_deg - 317.0).abs() > 1.0);
}

#[test]
fn gyro_only_csv_assumes_level_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = ImuSimConfig {
        heading_deg: 12.5,
        sample_rate_hz: 10.0,
        duration_s: 120.0,
        ..ImuSimConfig::default()
    };
    let path = write_csv(dir.path(), &cfg, false);
    let r = json(&["imu", path.to_str().unwrap(), "--format", "json"]);
    assert_eq!(r.levelling, "assumed-level");
    assert!(r.notes.iter().any(|n| n.contains("assumed level")));
    assert!((r.heading_deg - 12.5).abs() < CSV_EXACT_DEG);
    assert_eq!(r.roll_deg, 0.0);
}

#[test]
fn bad_data_exits_1_and_bad_usage_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time_s,gx_dph,gy_dph,gz_dph\n0,1,2,3\n1,1,inf,3\n").unwrap();
    let out = run(&["imu", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.starts_with("gyrocompass: ") && err.contains("bad.csv:3:3:"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1);

    let bad_imu = dir.path().join("bad.imu");
    std::fs::write(
        &bad_imu,
        "0 0 -90 0 0 0\n34 108 380 0 10 9.78\n0.1 0.1 0.1 125 125 125\n1 2 x 0 0 80\n",
    )
    .unwrap();
    let out = run(&["imu", bad_imu.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.imu:4:5:"));

    let ok = dir.path().join("ok.csv");
    std::fs::write(&ok, "time_s,gx,gy,gz\n0,1,2,3\n").unwrap();
    // No unit: a usage error naming the flag.
    let out = run(&["imu", ok.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--gyro-unit"));
    let out = run(&["imu", ok.to_str().unwrap(), "--window", "10parsecs"]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&[
        "imu",
        ok.to_str().unwrap(),
        "--calibration",
        "c.toml",
        "--gyro-bias-dph",
        "1,2,3",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&["imu", ok.to_str().unwrap(), "--gyro-bias-dph", "1,2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("three comma-separated"));
    // A missing input file is bad usage, as in every subcommand.
    let out = run(&["imu", "/nonexistent/x.imu"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "gyrocompass: /nonexistent/x.imu: no such file\n"
    );
}
