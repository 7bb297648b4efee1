//! `process --rate-column X,Y`: two gyros of one device on the paper's cyclogram, the second
//! horizontal and 90° clockwise of the first (docs/log-format.md). The log is written here from
//! the ideal gyro of docs/method.md §2 with each gyro's own bias and scale and a little
//! deterministic noise, and the expected numbers come from that formula.

use std::path::PathBuf;
use std::process::Command;

/// Ω = 7.292115e-5 rad/s in °/h.
const OMEGA_DPH: f64 = 7.292_115e-5 * 180.0 / std::f64::consts::PI * 3600.0;
const A_DEG: f64 = 37.0;
const PHI_DEG: f64 = 50.429;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
}

/// The rate of a gyro at (θ, e) with bias b and scale k.
fn rate(theta_deg: f64, e_deg: f64, b: f64, k: f64) -> f64 {
    let (a, phi, th, e) = (
        A_DEG.to_radians(),
        PHI_DEG.to_radians(),
        theta_deg.to_radians(),
        e_deg.to_radians(),
    );
    b + k * OMEGA_DPH * (phi.cos() * e.cos() * (a + th).cos() + phi.sin() * e.sin())
}

/// Three paper cycles at 1 Hz (120 s dwells, 10 s moves), columns gyro_x (the cyclogram's
/// axis) and gyro_y (level, θ + 90°), with a uniform noise of ±0.1 °/h from a fixed LCG.
fn write_log() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrocompass-two-axes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let steps = [
        ("U1", 0.0, 0.0),
        ("U2", 90.0, 0.0),
        ("U3", 180.0, 0.0),
        ("U4", 270.0, 0.0),
        ("U1", 0.0, 0.0),
        ("U5", 0.0, 90.0),
        ("U6", 0.0, -90.0),
        ("U1", 0.0, 0.0),
    ];
    let mut seed: u64 = 20261215;
    let mut noise = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2
    };
    let mut text = String::from("time_s,gyro_x,gyro_y,position\n");
    let mut t = 0.5;
    for _cycle in 0..3 {
        for (label, theta, e) in steps {
            for _ in 0..10 {
                text += &format!("{t},0,0,\n");
                t += 1.0;
            }
            for _ in 0..120 {
                let x = rate(theta, e, 12.0, 1.02) + noise();
                let y = rate(theta + 90.0, 0.0, -7.0, 0.97) + noise();
                text += &format!("{t},{x:.6},{y:.6},{label}\n");
                t += 1.0;
            }
        }
    }
    let path = dir.join("two.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn two_gyros_of_one_device_give_one_azimuth_weighted_by_their_sigma() {
    let log = write_log();
    let log = log.to_str().unwrap();
    let common = [
        "--rate-unit",
        "dph",
        "--estimator",
        "lsq-const-hv",
        "--format",
        "json",
    ];
    let mut args = vec!["process", log, "--rate-column", "gyro_x,gyro_y"];
    args.extend(common);
    let r = json(&args);
    assert_eq!(r["channels"], serde_json::json!(["gyro_x", "gyro_y"]));
    let cycles = r["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 3);
    for c in cycles {
        let h = &c["headline"];
        let ch = c["channels"].as_array().unwrap();
        let (ax, sx) = (
            ch[0]["headline"]["azimuth_deg"].as_f64().unwrap(),
            ch[0]["headline"]["azimuth_sigma_deg"].as_f64().unwrap(),
        );
        let (ay, sy) = (
            ch[1]["headline"]["azimuth_deg"].as_f64().unwrap(),
            ch[1]["headline"]["azimuth_sigma_deg"].as_f64().unwrap(),
        );
        // Each gyro finds the same U1 azimuth within its σ (noise σ 0.058 °/h a sample).
        for (a, s) in [(ax, sx), (ay, sy)] {
            assert!((a - A_DEG).abs() < 5.0 * s, "{a} ± {s}");
        }
        // The combination by hand: weights 1/σ², σ = (1/σx² + 1/σy²)^(-1/2).
        let (wx, wy) = (1.0 / (sx * sx), 1.0 / (sy * sy));
        let expect = (wx * ax + wy * ay) / (wx + wy);
        let a = h["azimuth_deg"].as_f64().unwrap();
        let s = h["azimuth_sigma_deg"].as_f64().unwrap();
        assert!((a - expect).abs() < 1e-6, "{a} against {expect}");
        assert!((s - (wx + wy).sqrt().recip()).abs() < 1e-12);
        assert!(s < sx.min(sy));
        // The latitude is the first gyro's; the second, level at U5 and U6, has none.
        assert_eq!(h["latitude_deg"], ch[0]["headline"]["latitude_deg"]);
        assert!(ch[1]["headline"]["latitude_deg"].is_null());
        assert!((h["latitude_deg"].as_f64().unwrap() - PHI_DEG).abs() < 0.5);
    }
    // One column alone gives that column's numbers, and no `channels`.
    let mut one = vec!["process", log, "--rate-column", "gyro_y"];
    one.extend(common);
    let y = json(&one);
    assert!(y.get("channels").is_none());
    let bad = bin()
        .args(["process", log, "--rate-column", "gyro_x,gyro_x"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("two different ones"));
}

/// A carousel with two gyros: the second axis is the encoder's θ + 90°. Noise-free turns at
/// 6 °/s, one row a second (each row the mean over its 6° of turn: sinc(3°)), three turns: both
/// gyros give A exactly, and so does their combination.
#[test]
fn a_carousel_with_two_gyros_gives_the_azimuth_of_each() {
    let dir = std::env::temp_dir().join(format!("gyrocompass-two-car-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cyc = dir.join("c.toml");
    std::fs::write(
        &cyc,
        "dwell_s = 60\nrotation = { rate_dps = 6.0, revolutions = 3 }\nsequence = []\n",
    )
    .unwrap();
    let half = 3f64.to_radians();
    let sinc = half.sin() / half;
    let mut text = String::from("time_s,gx,gy,position,table_azimuth_deg\n");
    for i in 0..180 {
        let theta = 6.0 * i as f64;
        let horizontal = |offset: f64| {
            OMEGA_DPH
                * PHI_DEG.to_radians().cos()
                * (A_DEG + theta + offset).to_radians().cos()
                * sinc
        };
        let x = 3.0 + 1.01 * horizontal(0.0);
        let y = -4.0 + 0.99 * horizontal(90.0);
        text += &format!("{i},{x},{y},ROT,{}\n", theta.rem_euclid(360.0));
    }
    let log = dir.join("car.csv");
    std::fs::write(&log, text).unwrap();
    let r = json(&[
        "process",
        log.to_str().unwrap(),
        "--cyclogram",
        cyc.to_str().unwrap(),
        "--rate-column",
        "gx,gy",
        "--rate-unit",
        "dph",
        "--format",
        "json",
    ]);
    let c = &r["cycles"][0];
    for h in [
        &c["headline"],
        &c["channels"][0]["headline"],
        &c["channels"][1]["headline"],
    ] {
        let a = h["azimuth_deg"].as_f64().unwrap();
        assert!((a - A_DEG).abs() < 1e-6, "{a}");
    }
}
