//! Measured tilt through the real binary: `simulate --tilt-sensor` writes the tilt columns,
//! `process` reads them and solves every cycle in the level frame; bad values in the columns
//! are errors naming file:line:column. JSON decoded into test-owned types.

use std::path::Path;
use std::process::{Command, Output};

use serde::Deserialize;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrocompass"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[derive(Debug, Deserialize)]
struct Report {
    series: Vec<Series>,
    summary: Series,
    cycles: Vec<Cycle>,
}

#[derive(Debug, Deserialize)]
struct Series {
    azimuth_mean_deg: f64,
}

#[derive(Debug, Deserialize)]
struct Cycle {
    tilt: Option<CycleTilt>,
    dwells: Vec<Dwell>,
}

#[derive(Debug, Deserialize)]
struct CycleTilt {
    source: String,
    tilt_x_deg: f64,
    tilt_y_deg: f64,
    vertical_rate_from: String,
}

#[derive(Debug, Deserialize)]
struct Dwell {
    tilt: Option<DwellTilt>,
}

#[derive(Debug, Deserialize)]
struct DwellTilt {
    level_elevation_deg: Option<f64>,
}

fn simulate(dir: &Path, extra: &[&str]) {
    let out = dir.to_str().unwrap();
    let mut args = vec![
        "simulate",
        "--preset",
        "cvg43-paper",
        "--seed",
        "3",
        "-o",
        out,
    ];
    args.extend_from_slice(extra);
    ok(&args);
}

fn process(dir: &Path, extra: &[&str]) -> Report {
    let a = dir.join("power-on-1.csv");
    let b = dir.join("power-on-2.csv");
    let mut args = vec![
        "process",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    serde_json::from_slice(&ok(&args).stdout).unwrap()
}

/// The cvg43-paper campaign: without the tilt columns its two series sit 0.8° apart (the
/// table's tilt and creep, docs/simulator.md); with them both are on the true azimuth within
/// their scatter (σ_A ≈ 0.3° per cycle, 12 cycles: a standard error of 0.09°; 0.35° is four).
#[test]
fn simulate_with_tilt_columns_then_process() {
    let tmp = tempfile::tempdir().unwrap();
    let plain = tmp.path().join("plain");
    let accel = tmp.path().join("accel");
    let incl = tmp.path().join("incl");
    simulate(&plain, &[]);
    simulate(&accel, &["--tilt-sensor", "accelerometer"]);
    simulate(&incl, &["--tilt-sensor", "inclinometer"]);
    let header = std::fs::read_to_string(accel.join("power-on-1.csv")).unwrap();
    assert!(header.contains(",accel_along_mps2,accel_cross_mps2\n"));
    let header = std::fs::read_to_string(incl.join("power-on-1.csv")).unwrap();
    assert!(header.contains(",base_tilt_x_deg,base_tilt_y_deg\n"));

    let truth = 18.887;
    let level = process(&plain, &["--latitude", "50.429"]);
    assert!(level.cycles.iter().all(|c| c.tilt.is_none()));
    let gap = level.series[0].azimuth_mean_deg - level.series[1].azimuth_mean_deg;
    assert!(gap > 0.5, "series gap without tilt {gap}");

    for (dir, source) in [(&accel, "accel"), (&incl, "inclinometer")] {
        let r = process(dir, &["--latitude", "50.429"]);
        for s in r.series.iter().chain([&r.summary]) {
            assert!(
                (s.azimuth_mean_deg - truth).abs() < 0.35,
                "{source}: {}",
                s.azimuth_mean_deg
            );
        }
        let first = r.cycles[0].tilt.as_ref().unwrap();
        assert_eq!(first.source, source);
        assert_eq!(first.vertical_rate_from, "latitude");
        // The preset's level (0.211°, 0.301°) crept by −0.0643, −0.0293 °/day for the
        // campaign's first 40 min (−0.002°); the accelerometers turn with the mount and so also
        // see its indexing errors in elevation (0.01° systematic per position, 0.005° per
        // dwell): 0.03° is three of those.
        assert!(
            (first.tilt_x_deg - 0.211).abs() < 0.03,
            "{}",
            first.tilt_x_deg
        );
        assert!(
            (first.tilt_y_deg - 0.301).abs() < 0.03,
            "{}",
            first.tilt_y_deg
        );
        let e = r.cycles[0].dwells[0].tilt.as_ref().unwrap();
        // U1 points along the table's x axis, whose end is tilt_x low (for the inclinometer
        // the cycle's tilt is the mean of the dwells', which differ by its noise, 0.03 arcsec).
        let el = e.level_elevation_deg.unwrap();
        assert!((el + first.tilt_x_deg).abs() < 1e-3, "{el}");
    }
    // The headline of a least-squares estimator solves the levelled dwells too.
    let r = process(
        &accel,
        &["--latitude", "50.429", "--estimator", "lsq-linear"],
    );
    for s in r.series.iter().chain([&r.summary]) {
        assert!(
            (s.azimuth_mean_deg - truth).abs() < 0.35,
            "lsq-linear: {}",
            s.azimuth_mean_deg
        );
    }
    // Without --latitude the vertical dwells give the vertical rate.
    let r = process(&accel, &[]);
    assert_eq!(
        r.cycles[0].tilt.as_ref().unwrap().vertical_rate_from,
        "vertical-dwells"
    );
}

#[test]
fn bad_tilt_values_name_file_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("log.csv");
    let write = |body: &str| std::fs::write(&path, body).unwrap();
    let p = path.to_str().unwrap();
    write("time_s,rate_dph,position,accel_along_mps2,accel_cross_mps2\n0.5,1.0,U1,0.01,x\n");
    let o = run(&["process", p]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("log.csv:2:5:"), "{err}");
    write("time_s,rate_dph,position,base_tilt_x_deg,base_tilt_y_deg\n0.5,1.0,U1,95,0.1\n");
    let err = String::from_utf8_lossy(&run(&["process", p]).stderr).into_owned();
    assert!(
        err.contains("log.csv:2:4:") && err.contains("(−90°, 90°)"),
        "{err}"
    );
    write("time_s,rate_dph,position,accel_along_mps2,accel_cross_mps2\n0.5,1.0,U1,500,0\n");
    let err = String::from_utf8_lossy(&run(&["process", p]).stderr).into_owned();
    assert!(
        err.contains("log.csv:2:4:") && err.contains("10 g"),
        "{err}"
    );
    write("time_s,rate_dph,position,accel_along_mps2,accel_cross_mps2\n0.5,1.0,U1,,0.2\n");
    let err = String::from_utf8_lossy(&run(&["process", p]).stderr).into_owned();
    assert!(err.contains("log.csv:2:4:"), "{err}");
    write("time_s,rate_dph,position,accel_along_mps2\n0.5,1.0,U1,0.1\n");
    let err = String::from_utf8_lossy(&run(&["process", p]).stderr).into_owned();
    assert!(err.contains("come in pairs"), "{err}");
}
