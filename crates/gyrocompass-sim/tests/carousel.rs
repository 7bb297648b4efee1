//! The carousel (continuous rotation) schedule: the logged θ, the rate on an ideal gyro against
//! the closed form computed here, the rows' labels and the static dwells, determinism.

mod common;

use gyrocompass_core::earth::earth_rate_dph;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::model::RateRipple;
use gyrocompass_sim::writer::Layout;
use gyrocompass_sim::{preset, simulate, Model, Row, SimError, Sink};
use proptest::prelude::*;

/// The rows of a simulation, owned.
#[derive(Debug, Clone, PartialEq)]
struct Owned {
    time_s: f64,
    rate_dph: f64,
    label: Option<String>,
    theta_deg: f64,
    elevation_deg: f64,
}

#[derive(Default)]
struct Collect(Vec<Owned>);

impl Sink for Collect {
    fn begin_power_on(&mut self, _: u32) -> Result<(), SimError> {
        Ok(())
    }
    fn row(&mut self, r: &Row<'_>) -> Result<(), SimError> {
        self.0.push(Owned {
            time_s: r.time_s,
            rate_dph: r.rate_dph,
            label: r.label.map(str::to_string),
            theta_deg: r.table_azimuth_deg,
            elevation_deg: r.table_elevation_deg,
        });
        Ok(())
    }
    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

fn carousel(rate_dps: f64, start_deg: f64, revolutions: u32, sequence: &str) -> Cyclogram {
    let text = format!(
        "name = \"c\"\ndwell_s = 120.0\nmove_s = {{ min = 5.0, max = 15.0 }}\n\
         rotation = {{ rate_dps = {rate_dps:?}, start_deg = {start_deg:?}, revolutions = {revolutions} }}\n\
         sequence = {sequence}\n[positions]\nUP = {{ elevation_deg = 90.0 }}\nDN = {{ elevation_deg = -90.0 }}\n"
    );
    Cyclogram::from_toml_str(&text, "c.toml").unwrap()
}

fn run(model: &Model, cyclogram: &Cyclogram, seed: u64) -> (Vec<Owned>, gyrocompass_sim::Truth) {
    let mut sink = Collect::default();
    let truth = simulate(model, cyclogram, seed, &mut sink).unwrap();
    (sink.0, truth)
}

/// Blocks of consecutive rows with the same label: (label, first index, length).
fn runs(rows: &[Owned]) -> Vec<(Option<String>, usize, usize)> {
    let mut out: Vec<(Option<String>, usize, usize)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        match out.last_mut() {
            Some((l, _, n)) if *l == r.label => *n += 1,
            _ => out.push((r.label.clone(), i, 1)),
        }
    }
    out
}

/// x − y wrapped into [−180, 180), degrees.
fn diff_deg(x: f64, y: f64) -> f64 {
    (x - y + 180.0).rem_euclid(360.0) - 180.0
}

/// The row average of cos(a + θ(t)) for θ linear from `theta_a` to `theta_b` (radians), in the
/// form that loses no digits: cos(a + θ_mid)·sin(Δ/2)/(Δ/2).
fn mean_cos(a: f64, theta_a: f64, theta_b: f64) -> f64 {
    let half = 0.5 * (theta_b - theta_a);
    let mid = 0.5 * (theta_a + theta_b);
    let sinc = if half.abs() < 1e-8 {
        1.0 - half * half / 6.0
    } else {
        half.sin() / half
    };
    (a + mid).cos() * sinc
}

/// The expected output of an ideal gyro on every ROT row, with a sensor misaligned by `mq_rad`
/// out of the table's plane: [Ω cos φ cos(A+θ) + m Ω sin φ − m θ̇] / √(1 + m²).
fn check_ideal_rows(
    rows: &[Owned],
    rate_hz: f64,
    rate_dps: f64,
    start_deg: f64,
    azimuth_deg: f64,
    latitude_deg: f64,
    mq_rad: f64,
) -> usize {
    let omega = earth_rate_dph();
    let (a, phi) = (azimuth_deg.to_radians(), latitude_deg.to_radians());
    let norm = (1.0 + mq_rad * mq_rad).sqrt();
    let dt = 1.0 / rate_hz;
    let mut checked = 0;
    for (label, first, n) in runs(rows) {
        if label.as_deref() != Some("ROT") {
            continue;
        }
        let t0 = rows[first].time_s - 0.5 * dt;
        for r in &rows[first..first + n] {
            let ta = (start_deg + rate_dps * (r.time_s - 0.5 * dt - t0)).to_radians();
            let tb = (start_deg + rate_dps * (r.time_s + 0.5 * dt - t0)).to_radians();
            let expected = (omega * phi.cos() * mean_cos(a, ta, tb) + mq_rad * omega * phi.sin()
                - mq_rad * rate_dps * 3600.0)
                / norm;
            let tol = 1e-9 * (1.0 + expected.abs());
            assert!(
                (r.rate_dph - expected).abs() < tol,
                "t {}: {} vs {expected}",
                r.time_s,
                r.rate_dph
            );
            checked += 1;
        }
    }
    checked
}

#[test]
fn ideal_rate_is_the_earth_rate_projection_row_averaged() {
    let mut model = preset::ideal();
    model.site.azimuth_deg = 123.0;
    model.site.latitude_deg = -33.0;
    model.campaign.cycles_per_power_on = 2;
    // 1 kHz: one node a row (the sinc rule); 1 and 10 Hz: Gauss–Legendre.
    for rate_hz in [1.0, 10.0, 1000.0] {
        model.output.rate_hz = rate_hz;
        model.output.internal_rate_hz = rate_hz.max(100.0);
        let c = carousel(6.0, 30.0, 3, "[]");
        let (rows, truth) = run(&model, &c, 1);
        let n = check_ideal_rows(&rows, rate_hz, 6.0, 30.0, 123.0, -33.0, 0.0);
        assert_eq!(n as f64, 2.0 * 180.0 * rate_hz);
        assert_eq!(truth.rotations.len(), 2);
        // The truth's harmonics give back the site: no tilt, no misalignment.
        let r = &truth.rotations[0];
        assert!((r.effective_azimuth_deg - 123.0).abs() < 1e-9);
        let h = earth_rate_dph() * 33f64.to_radians().cos();
        assert!((r.earth_rate_dph[1] - h * 123f64.to_radians().cos()).abs() < 1e-12);
        assert!((r.earth_rate_dph[2] + h * 123f64.to_radians().sin()).abs() < 1e-12);
        assert_eq!(r.table_rate_coupling, 0.0);
    }
}

#[test]
fn a_misaligned_axis_senses_the_table_rate() {
    let mut model = preset::ideal();
    model.sensor.misalignment_elevation_deg = 0.2;
    model.campaign.cycles_per_power_on = 1;
    let c = carousel(-12.0, 200.0, 2, "[]");
    let (rows, truth) = run(&model, &c, 3);
    let mq = 0.2f64.to_radians();
    let n = check_ideal_rows(&rows, 1.0, -12.0, 200.0, 18.887, 50.429, mq);
    assert_eq!(n, 60);
    // θ̇ = −12 °/s turns anticlockwise: the gyro sees +m·43 200 °/h ≈ +150.8 °/h.
    let r = &truth.rotations[0];
    let expected = 12.0 * 3600.0 * mq / (1.0 + mq * mq).sqrt();
    assert!(
        (r.table_rate_dph - expected).abs() < 1e-9,
        "{}",
        r.table_rate_dph
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn ideal_rows_match_the_closed_form(
        azimuth_deg in -180.0f64..180.0,
        latitude_deg in -80.0f64..80.0,
        rate_dps in prop_oneof![-90.0f64..-2.0, 2.0f64..90.0],
        start_deg in 0.0f64..360.0,
        rate_hz in prop_oneof![Just(1.0), Just(10.0), Just(50.0)],
    ) {
        let mut model = preset::ideal();
        model.site.azimuth_deg = azimuth_deg;
        model.site.latitude_deg = latitude_deg;
        model.output.rate_hz = rate_hz;
        model.campaign.cycles_per_power_on = 1;
        let c = carousel(rate_dps, start_deg, 1, "[]");
        let (rows, _) = run(&model, &c, 9);
        let n = check_ideal_rows(&rows, rate_hz, rate_dps, start_deg, azimuth_deg, latitude_deg, 0.0);
        prop_assert!(n >= 4);
    }
}

/// The logged θ of every ROT row against start + rate·t: within half a count plus the ripple's
/// angle amplitude Σ fraction/per_rev (radians), plus the 10⁻⁶° of the log's decimals.
fn max_theta_error(model: &Model, rate_dps: f64, start_deg: f64) -> (f64, f64) {
    let c = carousel(rate_dps, start_deg, 2, "[\"UP\", \"DN\"]");
    let (rows, _) = run(model, &c, 5);
    let dt = 1.0 / model.output.rate_hz;
    let counts = model.table.encoder_counts_per_rev;
    let quantum = if counts > 0 {
        360.0 / counts as f64
    } else {
        0.0
    };
    let ripple_deg: f64 = model
        .table
        .rate_ripple
        .iter()
        .map(|r| (r.fraction / f64::from(r.per_rev)).abs().to_degrees())
        .sum();
    let bound = 0.5 * quantum + ripple_deg + 1e-6;
    let mut worst: f64 = 0.0;
    for (label, first, n) in runs(&rows) {
        if label.as_deref() != Some("ROT") {
            continue;
        }
        let t0 = rows[first].time_s - 0.5 * dt;
        for r in &rows[first..first + n] {
            assert!((0.0..360.0).contains(&r.theta_deg), "{}", r.theta_deg);
            assert_eq!(r.elevation_deg, 0.0);
            let nominal = start_deg + rate_dps * (r.time_s - t0);
            worst = worst.max(diff_deg(r.theta_deg, nominal).abs());
            if counts > 0 {
                let k = r.theta_deg / quantum;
                assert!((k - k.round()).abs() < 1e-6 * counts as f64 / 360.0 + 1e-9);
            }
        }
    }
    (worst, bound)
}

#[test]
fn logged_theta_follows_the_rotation_within_quantum_and_ripple() {
    let mut model = preset::mems();
    model.output.rate_hz = 10.0;
    model.campaign.cycles_per_power_on = 2;
    let (worst, bound) = max_theta_error(&model, 6.0, 10.0);
    assert!(worst <= bound, "{worst} > {bound}");
    // The ripple is visible: mems' 10⁻³ once per revolution moves θ by up to 0.057°.
    assert!(worst > 0.05, "{worst}");
    // No ripple: only the 16-bit encoder's half count (0.00275°).
    model.table.rate_ripple.clear();
    let (worst, bound) = max_theta_error(&model, -3.0, 359.0);
    assert!(worst <= bound && bound < 0.0028, "{worst} > {bound}");
    assert!(worst > 0.002, "the quantization shows: {worst}");
    // The ripple alone, with a finer encoder: 2·10⁻³ at twice per revolution, 0.0573°.
    model.table.encoder_counts_per_rev = 0;
    model.table.rate_ripple = vec![RateRipple {
        fraction: 2e-3,
        per_rev: 2,
        phase_deg: 0.0,
    }];
    let (worst, bound) = max_theta_error(&model, 6.0, 0.0);
    assert!(
        worst <= bound && worst > 0.99 * (1e-3f64).to_degrees(),
        "{worst} {bound}"
    );
}

#[test]
fn labels_moves_and_static_dwells_follow_the_cycle() {
    let mut model = preset::ideal();
    model.campaign.cycles_per_power_on = 2;
    let c = carousel(6.0, 0.0, 10, "[\"UP\", \"DN\"]");
    let (rows, truth) = run(&model, &c, 1);
    let blocks = runs(&rows);
    let runs: Vec<(Option<&str>, usize)> =
        blocks.iter().map(|(l, _, n)| (l.as_deref(), *n)).collect();
    // By hand at 1 Hz: spin-up max(20 s re-homing, 15 s) = 20 rows; 10 turns at 6 °/s = 600
    // rows; stop 5 s (to θ = 3600 + 15 = 15°); move to UP (15° and 90°: size ½, 10 s) + 3 s
    // settling; UP 120; move to DN (180°: 15 s) + 3 s; DN 120; then the next cycle.
    let cycle = [
        (None, 20),
        (Some("ROT"), 600),
        (None, 5 + 10 + 3),
        (Some("UP"), 120),
        (None, 15 + 3),
        (Some("DN"), 120),
    ];
    let expected: Vec<(Option<&str>, usize)> = cycle.iter().chain(cycle.iter()).copied().collect();
    assert_eq!(runs, expected);
    // Every row's θ is in [0, 360), the spin-up's and the stop's too.
    assert!(rows.iter().all(|r| (0.0..360.0).contains(&r.theta_deg)));
    // Rows sit on the grid, back to back from t = 0.5 s.
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.time_s, i as f64 + 0.5);
    }
    // The static dwells of an ideal gyro read ±Ω sin φ exactly; their truth is there.
    let up = earth_rate_dph() * model.site.latitude_deg.to_radians().sin();
    for r in &rows {
        match r.label.as_deref() {
            Some("UP") => assert!((r.rate_dph - up).abs() < 1e-11, "{}", r.rate_dph),
            Some("DN") => assert!((r.rate_dph + up).abs() < 1e-11, "{}", r.rate_dph),
            _ => {}
        }
    }
    let labels: Vec<&str> = truth.dwells.iter().map(|d| d.label.as_str()).collect();
    assert_eq!(labels, ["UP", "DN", "UP", "DN"]);
    assert_eq!(truth.rotations.len(), 2);
    let r = &truth.rotations[1];
    assert_eq!((r.cycle, r.n, r.revolutions), (2, 600, 10));
    assert_eq!(
        r.start_s,
        20.0 + 600.0 + 18.0 + 120.0 + 18.0 + 120.0 + 20.0 + 0.5
    );
    assert_eq!(r.end_s, r.start_s + 599.0);
    assert_eq!(truth.rotation.as_ref().unwrap().label, "ROT");
    // The layout of the timeline says the same.
    let layout = gyrocompass_sim::timeline::carousel_layout(
        &c,
        &gyrocompass_sim::timeline::CycleTiming::of_model(&model),
    )
    .unwrap();
    assert_eq!(layout.rotation_first_row, 20);
    assert_eq!(layout.steps[0].dwell_first_row, 20 + 600 + 18);
    assert_eq!(layout.steps[1].dwell_first_row, 20 + 600 + 18 + 120 + 18);
    assert_eq!(layout.cycle_rows, 20 + 600 + 18 + 120 + 18 + 120);
}

#[test]
fn an_empty_sequence_is_rotations_only() {
    let mut model = preset::tactical_cvg();
    model.campaign.cycles_per_power_on = 3;
    let c = carousel(6.0, 0.0, 1, "[]");
    let (rows, truth) = run(&model, &c, 2);
    let blocks = runs(&rows);
    let labelled: Vec<(Option<&str>, usize)> =
        blocks.iter().map(|(l, _, n)| (l.as_deref(), *n)).collect();
    // Spin-up 20 rows, one turn (60 rows), stop 5 rows, three times: a stop and the next
    // spin-up are one unlabelled block of 25 rows.
    let expected = [
        (None, 20),
        (Some("ROT"), 60),
        (None, 25),
        (Some("ROT"), 60),
        (None, 25),
        (Some("ROT"), 60),
        (None, 5),
    ];
    assert_eq!(labelled, expected);
    assert!(truth.dwells.is_empty());
    assert_eq!(truth.rotations.len(), 3);
}

#[test]
fn same_seed_same_bytes_and_more_cycles_keep_the_earlier_rows() {
    let c = Cyclogram::from_path(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/carousel.cyclogram.toml"),
    )
    .unwrap();
    let mut model = preset::cvg43_paper();
    model.campaign.power_ons = 1;
    model.campaign.cycles_per_power_on = 2;
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    let a = common::simulate(dirs[0].path(), &model, &c, 4, Layout::default());
    let b = common::simulate(dirs[1].path(), &model, &c, 4, Layout::default());
    model.campaign.cycles_per_power_on = 3;
    let longer = common::simulate(dirs[2].path(), &model, &c, 4, Layout::default());
    let read = |p: &std::path::Path| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(&a.logs[0]), read(&b.logs[0]));
    assert_eq!(read(&a.truth_path), read(&b.truth_path));
    let (short, long) = (read(&a.logs[0]), read(&longer.logs[0]));
    assert!(long.len() > short.len() && long.starts_with(&short));
    assert_eq!(longer.truth.rotations[..2], a.truth.rotations[..]);
    // A carousel log always has the encoder's columns.
    let header = short.lines().find(|l| !l.starts_with('#')).unwrap();
    assert_eq!(
        header,
        "time_s,rate_dph,position,table_azimuth_deg,table_elevation_deg,temperature_c"
    );
}
