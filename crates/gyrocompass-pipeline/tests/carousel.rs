//! Carousel logs through the session: synthetic logs written straight from the ideal gyro of
//! docs/method.md §2, rate = b + k·Ω·(cos φ cos e cos(A+θ) + sin φ sin e), each turning row the
//! mean over its interval (the log contract: cos(A+θ) of the mid-interval θ times
//! sinc(Δ/2) for a turn of Δ in the interval), and the expected numbers from that formula, not
//! from the code.

use gyrocompass_pipeline::carousel::CarouselSigmaSource;
use gyrocompass_pipeline::cyclogram::Cyclogram;
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::pipeline::ProcessOptions;
use gyrocompass_pipeline::pipeline::ProcessReport;
use gyrocompass_pipeline::session::{Event, PositionKind, Session, SourceEnd, SourceInfo};
use gyrocompass_pipeline::source::{LogLayout, Sample};
use proptest::prelude::*;

/// Ω = 7.292115e-5 rad/s in °/h.
const OMEGA_DPH: f64 = 7.292_115e-5 * 180.0 / std::f64::consts::PI * 3600.0;

#[derive(Clone, Copy)]
struct Truth {
    a_deg: f64,
    phi_deg: f64,
    bias_dph: f64,
    drift_dph_per_s: f64,
    k: f64,
}

impl Truth {
    /// The mean rate of a row centred at `t`, θ during which the axis turns by `step_deg`.
    fn rate(&self, t: f64, theta_deg: f64, e_deg: f64, step_deg: f64) -> f64 {
        let half = 0.5 * step_deg.to_radians();
        let sinc = if half == 0.0 { 1.0 } else { half.sin() / half };
        let (a, phi, th, e) = (
            self.a_deg.to_radians(),
            self.phi_deg.to_radians(),
            theta_deg.to_radians(),
            e_deg.to_radians(),
        );
        self.bias_dph
            + self.drift_dph_per_s * t
            + self.k
                * OMEGA_DPH
                * (phi.cos() * e.cos() * (a + th).cos() * sinc + phi.sin() * e.sin())
    }
}

/// How the log is written.
#[derive(Clone, Copy)]
struct Log {
    rate_dps: f64,
    start_deg: f64,
    /// Turns per block of turning rows.
    turns: f64,
    per_turn: usize,
    cycles: usize,
    /// Write `table_azimuth_deg` (wrapped into [0, 360)); without it θ comes from the rate.
    angle: bool,
    /// UP and DN dwells after each block.
    vertical: bool,
    /// Rows with an empty position after each cycle (0: the next turns follow the last dwell
    /// at once).
    idle_rows: usize,
}

const ROT: usize = 2; // after UP, DN in the cyclogram's labels

fn cyclogram(log: &Log, revolutions: u32) -> Cyclogram {
    let sequence = if log.vertical {
        "[\"UP\", \"DN\"]"
    } else {
        "[]"
    };
    let positions = if log.vertical {
        "\n[positions]\nUP = { elevation_deg = 90.0 }\nDN = { elevation_deg = -90.0 }\n"
    } else {
        ""
    };
    let text = format!(
        "name = \"c\"\ndwell_s = 60.0\nrotation = {{ rate_dps = {}, start_deg = {}, revolutions = {revolutions} }}\nsequence = {sequence}\n{positions}",
        log.rate_dps, log.start_deg
    );
    let c = Cyclogram::from_toml_str(&text, "c.toml").unwrap();
    assert_eq!(c.rotation_index(), Some(if log.vertical { ROT } else { 0 }));
    c
}

fn samples(truth: &Truth, log: &Log) -> Vec<Sample> {
    let rot = if log.vertical { ROT } else { 0 };
    let dt = 360.0 / log.rate_dps.abs() / log.per_turn as f64;
    let rows = (log.turns * log.per_turn as f64).round() as usize;
    let mut out = Vec::new();
    let mut t = 100.0;
    let step_deg = log.rate_dps * dt;
    let push = |out: &mut Vec<Sample>, t: f64, theta: f64, e: f64, position: Option<usize>| {
        let turning = position == Some(rot);
        out.push(Sample {
            line: out.len() as u64 + 2,
            time_s: t,
            rate_dph: truth.rate(t, theta, e, if turning { step_deg } else { 0.0 }),
            position,
            table_azimuth_deg: log.angle.then(|| theta.rem_euclid(360.0)),
            table_elevation_deg: log.angle.then_some(e),
            run: None,
            temperature_c: None,
            tilt: None,
        });
    };
    for _ in 0..log.cycles {
        let t0 = t;
        for _ in 0..rows {
            let theta = log.start_deg + log.rate_dps * (t - t0);
            push(&mut out, t, theta, 0.0, Some(rot));
            t += dt;
        }
        if log.vertical {
            for (e, label) in [(90.0, 0), (-90.0, 1)] {
                for _ in 0..20 {
                    push(&mut out, t, 0.0, e / 2.0, None);
                    t += 0.5;
                }
                for _ in 0..120 {
                    push(&mut out, t, 0.0, e, Some(label));
                    t += 0.5;
                }
            }
        }
        for _ in 0..log.idle_rows {
            push(&mut out, t, 0.0, 0.0, None);
            t += 0.5;
        }
    }
    out
}

fn options(cyclogram: Cyclogram) -> ProcessOptions {
    let dwell = DwellOptions {
        min_dwell_s: 10.0,
        preaverage_s: 5.0,
        ..DwellOptions::default()
    };
    ProcessOptions::labelled(cyclogram, dwell)
}

fn run(options: &ProcessOptions, samples: &[Sample], has_position: bool) -> ProcessReport {
    try_run(options, samples, has_position).unwrap()
}

fn try_run(
    options: &ProcessOptions,
    samples: &[Sample],
    has_position: bool,
) -> Result<ProcessReport, gyrocompass_pipeline::InputError> {
    let mut s = Session::new(options);
    let mut events = Vec::new();
    let mut layout = LogLayout::labelled();
    layout.has_position = has_position;
    layout.has_table_angles = samples
        .first()
        .is_some_and(|x| x.table_azimuth_deg.is_some());
    s.begin_source(
        SourceInfo {
            name: "c.csv".into(),
            layout,
            position: PositionKind::Line,
        },
        &mut events,
    )?;
    for x in samples {
        let mut x = *x;
        if !has_position {
            x.position = None;
        }
        s.push(&x, &mut events)?;
    }
    s.end_source(SourceEnd::default(), &mut events)?;
    s.finish()
}

fn dangle(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

const TRUTH: Truth = Truth {
    a_deg: 18.887,
    phi_deg: 50.429,
    bias_dph: -38.0,
    drift_dph_per_s: 0.0,
    k: 1.021,
};

const LOG: Log = Log {
    rate_dps: 6.0,
    start_deg: 0.0,
    turns: 4.0,
    per_turn: 120,
    cycles: 2,
    angle: true,
    vertical: true,
    idle_rows: 10,
};

#[test]
fn noise_free_carousel_with_and_without_the_angle_column_is_exact() {
    for angle in [true, false] {
        let log = Log { angle, ..LOG };
        let r = run(&options(cyclogram(&log, 4)), &samples(&TRUTH, &log), true);
        assert_eq!(r.cycles.len(), 2, "angle {angle}");
        assert_eq!(r.estimator, "lsq-const-hv");
        for c in &r.cycles {
            let h = &c.headline;
            assert!(dangle(h.azimuth_deg.unwrap(), 18.887).abs() < 1e-9, "{h:?}");
            assert!((h.latitude_deg.unwrap() - 50.429).abs() < 1e-9, "{h:?}");
            assert!(c.complete, "{:?}", c.warnings);
            let k = c.carousel.as_ref().unwrap();
            assert_eq!((k.revolutions, k.revolutions_requested), (4, 4));
            assert_eq!((k.samples, k.samples_unused, k.dwells), (480, 0, 2));
            assert!((k.mean_rate_dps - 6.0).abs() < 1e-9);
            // |g_h| = k Ω cos φ.
            let gh = 1.021 * OMEGA_DPH * 50.429f64.to_radians().cos();
            assert!((k.amplitude_dph.unwrap() - gh).abs() < 1e-9);
            assert!(dangle(k.iq_azimuth_deg.unwrap(), 18.887).abs() < 1e-9);
            assert_eq!(k.sigma_source, CarouselSigmaSource::BatchMeans);
            assert_eq!(k.revolution_azimuths_deg.len(), 4);
            assert!((c.lsq.as_ref().unwrap().scale.unwrap() - 1.021).abs() < 1e-9);
            assert!((k.bias_dph.unwrap() + 38.0).abs() < 1e-9);
            // The paper's closed forms do not apply to a carousel.
            assert_eq!((c.azimuth_deg, c.bias_h_dph, c.scale_h), (None, None, None));
        }
        let f = &r.input.files[0];
        assert_eq!(f.rows_turning, Some(960));
        assert_eq!(f.rows_in_dwells, 4 * 120);
        assert!((r.summary.azimuth_mean_deg.unwrap() - 18.887).abs() < 1e-9);
    }
}

#[test]
fn a_dwell_followed_at_once_by_the_next_turns_joins_its_group() {
    // The DN dwell ends on the first turning row of the next cycle, which the label segmenter
    // never sees: it must still be reduced before the next group begins.
    let log = Log {
        idle_rows: 0,
        cycles: 3,
        ..LOG
    };
    let r = run(&options(cyclogram(&log, 4)), &samples(&TRUTH, &log), true);
    assert_eq!(r.cycles.len(), 3);
    for c in &r.cycles {
        let labels: Vec<&str> = c.dwells.iter().map(|d| d.label.as_str()).collect();
        assert_eq!(labels, ["UP", "DN"]);
        assert!(c.complete);
        assert!((c.headline.latitude_deg.unwrap() - 50.429).abs() < 1e-9);
    }
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn a_log_without_a_position_column_is_all_turning_rows() {
    let log = Log {
        vertical: false,
        turns: 6.0,
        cycles: 1,
        ..LOG
    };
    let mut rows = samples(&TRUTH, &log);
    rows.retain(|x| x.position.is_some());
    let r = run(&options(cyclogram(&log, 3)), &rows, false);
    assert_eq!(r.cycles.len(), 2);
    for c in &r.cycles {
        assert!(dangle(c.headline.azimuth_deg.unwrap(), 18.887).abs() < 1e-9);
        assert_eq!(c.headline.latitude_deg, None, "no vertical information");
        assert!(c.complete);
    }
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("latitude is not observable")));
}

#[test]
fn groups_split_a_block_and_the_dwells_join_its_last_group() {
    // One block of 10 turns grouped by 3: 3, 3, 3 and a last group of 1 turn with a warning,
    // which gets the UP and DN dwells (the latitude).
    let log = Log {
        turns: 10.0,
        cycles: 1,
        ..LOG
    };
    let r = run(&options(cyclogram(&log, 3)), &samples(&TRUTH, &log), true);
    let turns: Vec<u32> = r
        .cycles
        .iter()
        .map(|c| c.carousel.as_ref().unwrap().revolutions)
        .collect();
    assert_eq!(turns, [3, 3, 3, 1]);
    let dwells: Vec<usize> = r.cycles.iter().map(|c| c.dwells.len()).collect();
    assert_eq!(dwells, [0, 0, 0, 2]);
    assert!(r.cycles[..3]
        .iter()
        .all(|c| c.complete && c.missing.is_empty()));
    let last = &r.cycles[3];
    assert!(!last.complete);
    assert!(last.warnings.iter().any(|w| w.to_string()
        == "carousel: 1 of 3 whole turns: the block of turning rows ended; estimated from them"));
    assert!((last.headline.latitude_deg.unwrap() - 50.429).abs() < 1e-9);
    // One turn: no batch means, σ from the residuals.
    let k = last.carousel.as_ref().unwrap();
    assert_eq!(k.sigma_source, CarouselSigmaSource::Residuals);
    assert_eq!(k.azimuth_sigma_batch_deg, None);
    assert_eq!(
        r.cycles.iter().map(|c| c.index).collect::<Vec<_>>(),
        [1, 2, 3, 4]
    );
}

#[test]
fn a_partial_last_turn_is_counted_and_a_group_of_no_whole_turn_is_skipped_by_name() {
    // 2.5 turns grouped by 2: the half turn (60 rows) is not used and is said to be.
    let log = Log {
        turns: 2.5,
        cycles: 1,
        ..LOG
    };
    let r = run(&options(cyclogram(&log, 2)), &samples(&TRUTH, &log), true);
    assert_eq!(r.cycles.len(), 1);
    let c = &r.cycles[0];
    let k = c.carousel.as_ref().unwrap();
    assert_eq!((k.revolutions, k.samples, k.samples_unused), (2, 240, 60));
    assert_eq!(
        c.dwells.len(),
        2,
        "the dwells join the group the half turn ends"
    );
    assert!(c
        .warnings
        .iter()
        .any(|w| w.to_string() == "carousel: 60 samples of a partial last turn are not used"));
    // Half a turn alone: no group can be estimated, and the warning names the rows.
    let log = Log {
        turns: 0.5,
        cycles: 2,
        ..LOG
    };
    let err = try_run(&options(cyclogram(&log, 1)), &samples(&TRUTH, &log), true).unwrap_err();
    assert!(
        err.to_string().starts_with(
            "c.csv: no carousel group of at least one whole turn in 120 turning row(s) (position \"ROT\", or every row without a position column): series 1: the turning rows at lines 2–61 make 0.492 turn(s)"
        ),
        "{err}"
    );
    let log = Log {
        turns: 1.0,
        cycles: 1,
        ..LOG
    };
    let mut rows = samples(&TRUTH, &log);
    let tail = samples(&TRUTH, &Log { turns: 0.5, ..log });
    let t_end = rows.last().unwrap().time_s;
    let n = rows.len() as u64;
    rows.extend(tail.into_iter().map(|mut x| {
        x.time_s += t_end + 10.0;
        x.line += n;
        x
    }));
    let r = run(&options(cyclogram(&log, 1)), &rows, true);
    assert_eq!(r.cycles.len(), 1);
    let skipped = r
        .warnings
        .iter()
        .find(|w| w.contains("less than one whole turn"))
        .unwrap_or_else(|| panic!("{:?}", r.warnings));
    assert!(
        skipped.starts_with("series 1: the turning rows at lines ")
            // 60 rows 3° apart: 59 steps, 177°, 0.492 of a turn.
            && skipped.contains("make 0.492 turn(s)")
            && skipped.contains("skipped (60 samples and 2 dwell(s))"),
        "{skipped}"
    );
}

#[test]
fn unwrapped_angles_read_like_wrapped_ones() {
    let log = Log { cycles: 1, ..LOG };
    let wrapped = samples(&TRUTH, &log);
    let dt = 360.0 / 6.0 / 120.0;
    let unwrapped: Vec<Sample> = wrapped
        .iter()
        .enumerate()
        .map(|(i, x)| Sample {
            table_azimuth_deg: x.table_azimuth_deg.map(|a| {
                if x.position == Some(ROT) {
                    6.0 * dt * i as f64
                } else {
                    a
                }
            }),
            ..*x
        })
        .collect();
    let c = cyclogram(&log, 4);
    let a = run(&options(c.clone()), &wrapped, true);
    let b = run(&options(c), &unwrapped, true);
    let (ha, hb) = (&a.cycles[0].headline, &b.cycles[0].headline);
    assert!(dangle(ha.azimuth_deg.unwrap(), hb.azimuth_deg.unwrap()).abs() < 1e-9);
}

#[test]
fn bad_angles_are_typed_errors_naming_the_line() {
    let log = Log { cycles: 1, ..LOG };
    let c = cyclogram(&log, 4);
    let mut rows = samples(&TRUTH, &log);
    // Unwrapped values (not in [0, 360)) that jump by more than 180°.
    for (i, x) in rows.iter_mut().enumerate().take(100) {
        x.table_azimuth_deg = Some(1000.0 + 3.0 * i as f64);
    }
    rows[50].table_azimuth_deg = Some(1500.0);
    let err = try_run(&options(c.clone()), &rows, true).unwrap_err();
    assert_eq!(
        err.to_string(),
        "c.csv:52: table_azimuth_deg jumps by 353° (from 1147 to 1500) between turning rows: more than 180° and not a wrap of [0, 360)"
    );
    let mut rows = samples(&TRUTH, &log);
    rows[30].table_azimuth_deg = Some(10.0);
    let err = try_run(&options(c.clone()), &rows, true).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("c.csv:32: table_azimuth_deg steps back by "),
        "{err}"
    );
    let mut rows = samples(&TRUTH, &log);
    rows[7].table_azimuth_deg = None;
    let err = try_run(&options(c), &rows, true).unwrap_err();
    assert_eq!(
        err.to_string(),
        "c.csv:9: table_azimuth_deg is empty on some turning rows and not on others"
    );
}

#[test]
fn groups_are_told_as_events_when_they_close_and_the_snapshot_grows() {
    let log = LOG;
    let opts = options(cyclogram(&log, 4));
    let rows = samples(&TRUTH, &log);
    let mut s = Session::new(&opts);
    let mut events = Vec::new();
    s.begin_source(
        SourceInfo {
            name: "c.csv".into(),
            layout: LogLayout::labelled(),
            position: PositionKind::Line,
        },
        &mut events,
    )
    .unwrap();
    let mut told = Vec::new();
    for (i, x) in rows.iter().enumerate() {
        s.push(x, &mut events).unwrap();
        for e in events.drain(..) {
            if let Event::CycleEstimated(c) = e {
                told.push(i);
                assert!(c.carousel.is_some());
                assert_eq!(s.snapshot().unwrap().cycles.len(), told.len());
            }
        }
    }
    // Each group closes with its DN dwell, before the end of the log.
    assert_eq!(told.len(), 2);
    assert!(told[0] < rows.len() / 2, "{told:?}");
}

#[test]
fn hemispheres_mirror_in_latitude() {
    let south = Truth {
        phi_deg: -50.429,
        ..TRUTH
    };
    let c = cyclogram(&LOG, 4);
    let n = run(&options(c.clone()), &samples(&TRUTH, &LOG), true);
    let s = run(&options(c), &samples(&south, &LOG), true);
    for (a, b) in n.cycles.iter().zip(&s.cycles) {
        let (ha, hb) = (&a.headline, &b.headline);
        assert!(dangle(ha.azimuth_deg.unwrap(), hb.azimuth_deg.unwrap()).abs() < 1e-9);
        assert!((ha.latitude_deg.unwrap() + hb.latitude_deg.unwrap()).abs() < 1e-9);
    }
}

#[test]
fn a_linear_drift_is_recovered_with_the_linear_model() {
    let truth = Truth {
        drift_dph_per_s: 2e-3,
        ..TRUTH
    };
    let mut opts = options(cyclogram(&LOG, 4));
    opts.estimate.bias_model = gyrocompass_core::estimate::least_squares::BiasModel::Linear;
    let r = run(&opts, &samples(&truth, &LOG), true);
    assert_eq!(r.estimator, "lsq-linear");
    for c in &r.cycles {
        assert!(dangle(c.headline.azimuth_deg.unwrap(), 18.887).abs() < 1e-9);
        assert!((c.headline.latitude_deg.unwrap() - 50.429).abs() < 1e-9);
        let k = c.carousel.as_ref().unwrap();
        // 2e-3 °/h per second = 7.2 °/h per hour.
        assert!((k.drift_dph_per_h.unwrap() - 7.2).abs() < 1e-6, "{k:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Exact recovery over A, φ, table rate and start angle, whatever the bias and scale.
    #[test]
    fn any_site_rate_start_bias_and_scale_is_recovered(
        a in 0.0f64..360.0,
        phi in -80.0f64..80.0,
        rate in prop_oneof![-30.0f64..-1.0, 1.0f64..30.0],
        start in 0.0f64..360.0,
        bias in -500.0f64..500.0,
        k in 0.5f64..1.5,
        angle in any::<bool>(),
    ) {
        let truth = Truth { a_deg: a, phi_deg: phi, bias_dph: bias, drift_dph_per_s: 0.0, k };
        let log = Log {
            rate_dps: rate,
            start_deg: start,
            turns: 2.0,
            per_turn: 90,
            cycles: 1,
            angle,
            vertical: true,
            idle_rows: 0,
        };
        let r = run(&options(cyclogram(&log, 2)), &samples(&truth, &log), true);
        prop_assert_eq!(r.cycles.len(), 1);
        let h = &r.cycles[0].headline;
        prop_assert!(dangle(h.azimuth_deg.unwrap(), a).abs() < 1e-9, "{:?}", h);
        prop_assert!((h.latitude_deg.unwrap() - phi).abs() < 1e-9, "{:?}", h);
        let k_fit = r.cycles[0].lsq.as_ref().unwrap().scale.unwrap();
        prop_assert!((k_fit - k).abs() < 1e-9);
    }
}
