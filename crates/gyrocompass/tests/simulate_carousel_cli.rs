//! `gyrocompass simulate` with a carousel cyclogram, run as the real binary; and the indexing
//! logs, byte for byte the ones the simulator wrote before the carousel existed.

mod common;

use std::path::{Path, PathBuf};

use common::{run, run_text as ok};
use sha2::{Digest, Sha256};

fn repo(path: &str) -> PathBuf {
    common::repo_root().join(path)
}

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// SHA-256 of logs written by `gyrocompass simulate` at commit 5972fe4, before the carousel
/// (`sha256sum` of the files): the carousel must not change one byte of an indexing log.
#[test]
fn indexing_logs_are_the_bytes_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let d = |name: &str| dir.path().join(name).display().to_string();
    let designed = repo("examples/designed-cvg43.cyclogram.toml")
        .display()
        .to_string();
    let cases: [(Vec<String>, &str, &str); 4] = [
        (
            vec!["--preset", "cvg43-paper", "--seed", "1", "-o", &d("a")]
                .into_iter()
                .map(String::from)
                .collect(),
            "a/power-on-2.csv",
            "37133d36f012c262181c9d3d60266463cf292095bf49b7e04aafe4e3c874920a",
        ),
        (
            vec![
                "--preset",
                "tactical-cvg",
                "--seed",
                "7",
                "--table-angles",
                "--single-file",
                "-o",
                &d("b"),
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "b/campaign.csv",
            "b0f08f1f80a8c906db1df7a1a3c84fdd81593c73e2d6fb6d09eec2fac8a906a7",
        ),
        (
            vec![
                "--preset",
                "mems",
                "--seed",
                "3",
                "--rate-hz",
                "10",
                "--tilt-sensor",
                "accelerometer",
                "--table-angles",
                "-o",
                &d("c"),
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "c/power-on-1.csv",
            "80258f7526e1a6bde15d062d589705178fbea0d76fedd242fe17edea2e91694f",
        ),
        (
            vec![
                "--preset",
                "fog-nav",
                "--seed",
                "2",
                "--no-labels",
                "--no-temperature",
                "--cyclogram",
                &designed,
                "-o",
                &d("d"),
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "d/power-on-1.csv",
            "1113263d390027ebae19919e0c9c1e9338457b5450be665b9a9ef8c07e28dbb5",
        ),
    ];
    for (args, file, expected) in &cases {
        let mut all = vec!["simulate"];
        all.extend(args.iter().map(String::as_str));
        ok(&all);
        assert_eq!(sha256(&dir.path().join(file)), *expected, "{file}");
    }
    // And the first power-on of the paper's campaign.
    assert_eq!(
        sha256(&dir.path().join("a/power-on-1.csv")),
        "c55fe089ff5f0069ecfaed4d25d48fa609d4f2bfa49f2294834fcf5259a3bb2b"
    );
}

#[test]
fn a_carousel_cyclogram_writes_rotation_rows_and_their_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("car");
    let cyclogram = repo("examples/carousel.cyclogram.toml");
    let stdout = ok(&[
        "simulate",
        "--preset",
        "tactical-cvg",
        "--cyclogram",
        cyclogram.to_str().unwrap(),
        "--cycles",
        "2",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(
        stdout.contains("2 rotations of 10 turns at 6 deg/s, 2 cycles at 1 Hz"),
        "{stdout}"
    );
    let log = std::fs::read_to_string(out.join("power-on-1.csv")).unwrap();
    let mut lines = log.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(
        lines.next().unwrap(),
        "time_s,rate_dph,position,table_azimuth_deg,table_elevation_deg,temperature_c"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Every row, turning, moving or still, reads the encoder into [0, 360) with 6 decimals.
    for r in &rows {
        let theta: f64 = r[3].parse().unwrap();
        assert!((0.0..360.0).contains(&theta), "{r:?}");
        assert_eq!(r[3].split('.').nth(1).unwrap().len(), 6, "{r:?}");
    }
    let rot: Vec<&Vec<&str>> = rows.iter().filter(|r| r[2] == "ROT").collect();
    assert_eq!(rot.len(), 2 * 600);
    assert_eq!(rows.iter().filter(|r| r[2] == "UP").count(), 2 * 120);
    assert_eq!(rows.iter().filter(|r| r[2] == "DN").count(), 2 * 120);
    for r in &rot {
        let theta: f64 = r[3].parse().unwrap();
        assert!((0.0..360.0).contains(&theta), "{theta}");
        assert_eq!(r[4], "0.000000");
        // Six decimals: the 2²⁰ encoder's count is 0.000343°.
        assert_eq!(r[3].split('.').nth(1).unwrap().len(), 6);
    }
    // Consecutive ROT rows one second apart turn by 6° (the shortest step), give or take the
    // ripple (10⁻⁴ and 3·10⁻⁵ of the rate) and a count.
    for w in rot.windows(2) {
        let (a, b): (f64, f64) = (w[0][3].parse().unwrap(), w[1][3].parse().unwrap());
        let step = (b - a + 180.0).rem_euclid(360.0) - 180.0;
        let (ta, tb): (f64, f64) = (w[0][0].parse().unwrap(), w[1][0].parse().unwrap());
        if tb - ta == 1.0 {
            assert!((step - 6.0).abs() < 6.0 * 1.4e-4 + 0.001, "{step}");
        }
    }
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    assert_eq!(truth["rotation"]["rate_dps"], 6.0);
    assert_eq!(truth["rotation"]["revolutions"], 10);
    assert_eq!(truth["rotation"]["label"], "ROT");
    let rotations = truth["rotations"].as_array().unwrap();
    assert_eq!(rotations.len(), 2);
    for field in [
        "azimuth_deg",
        "latitude_deg",
        "effective_azimuth_deg",
        "earth_rate_dph",
        "axis_level",
        "table_rate_coupling",
        "true_bias_dph",
        "mean_bias_dph",
        "table_rate_dph",
        "start_s",
        "end_s",
        "rehome_deg",
    ] {
        assert!(!rotations[0][field].is_null(), "{field}");
    }
    assert_eq!(truth["model"]["table"]["encoder_counts_per_rev"], 1 << 20);
    assert_eq!(truth["dwells"].as_array().unwrap().len(), 4);
}

#[test]
fn a_carousel_without_labels_keeps_the_encoder_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("nolabels");
    let cyclogram = repo("examples/carousel.cyclogram.toml");
    ok(&[
        "simulate",
        "--preset",
        "ideal",
        "--cyclogram",
        cyclogram.to_str().unwrap(),
        "--no-labels",
        "--no-temperature",
        "--cycles",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    let log = std::fs::read_to_string(out.join("power-on-1.csv")).unwrap();
    let header = log.lines().find(|l| !l.starts_with('#')).unwrap();
    assert_eq!(
        header,
        "time_s,rate_dph,table_azimuth_deg,table_elevation_deg"
    );
}

#[test]
fn print_model_shows_the_table_parameters_and_bad_ones_are_refused() {
    let text = ok(&["simulate", "--preset", "mems", "--print-model"]);
    assert!(text.contains("encoder_counts_per_rev = 65536"), "{text}");
    assert!(text.contains("[[table.rate_ripple]]"), "{text}");
    assert!(text.contains("fraction = 0.001"), "{text}");
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.toml");
    std::fs::write(
        &model,
        "[[table.rate_ripple]]\nfraction = 0.1\nper_rev = 1\nphase_deg = 0.0\n",
    )
    .unwrap();
    let o = run(&[
        "simulate",
        "--model",
        model.to_str().unwrap(),
        "-o",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("table.rate_ripple"), "{err}");
}
