//! End-to-end runs of the live chain without hardware: the simulated bench, and the KVH and
//! GRBL emulators on pseudo-terminals with faults.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use gyrocompass_core::units::RateUnit;
use gyrocompass_live::clock::{Clock, ScaledClock};
use gyrocompass_live::emulator::grbl::{GrblEmulator, GrblFaults};
use gyrocompass_live::emulator::kvh::KvhEmulator;
use gyrocompass_live::emulator::signal::Signal;
use gyrocompass_live::gyro::source::{DeviceSource, SimSource};
use gyrocompass_live::journal::{read_events, Event, Journal, RAW_FILE};
use gyrocompass_live::runner::{LabelledSample, RunError, RunOptions, Runner, SampleSink};
use gyrocompass_live::table::grbl::{GrblOptions, GrblTable};
use gyrocompass_live::table::motion::SharedMotion;
use gyrocompass_live::table::sim::SimTable;
use gyrocompass_live::table::{ErrorKind, Pose};
use gyrocompass_live::transport::SerialPort;
use gyrocompass_live::uri::{GyroAxis, GyroDevice, GyroFormat, Link, OutputMode};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::preset;

/// Collects the dwell samples per (cycle, step).
#[derive(Default)]
struct Collect {
    dwells: BTreeMap<(u32, usize), (String, Vec<f64>)>,
    unlabelled: usize,
    abandoned: Vec<(u32, usize)>,
    cycles: Vec<u32>,
    last_time_s: f64,
    /// Faults injected when U2's dwell (step 1) reaches 30 samples, once.
    inject: Option<Arc<gyrocompass_live::emulator::kvh::KvhFaults>>,
}

impl SampleSink for Collect {
    fn sample(&mut self, s: &LabelledSample<'_>) {
        assert!(s.time_s > self.last_time_s, "time goes forward");
        self.last_time_s = s.time_s;
        match s.label {
            Some(l) => self
                .dwells
                .entry((s.cycle, s.step))
                .or_insert_with(|| (l.to_string(), Vec::new()))
                .1
                .push(s.rate_dph),
            None => self.unlabelled += 1,
        }
        if s.step == 1
            && self
                .dwells
                .get(&(s.cycle, 1))
                .is_some_and(|d| d.1.len() == 30)
        {
            if let Some(f) = self.inject.take() {
                f.corrupt_next
                    .store(3, std::sync::atomic::Ordering::Relaxed);
                f.truncate_next
                    .store(2, std::sync::atomic::Ordering::Relaxed);
                f.close_for(20.0);
            }
        }
    }
    fn dwell_abandoned(&mut self, cycle: u32, step: usize) {
        self.abandoned.push((cycle, step));
        self.dwells.remove(&(cycle, step));
    }
    fn cycle_complete(&mut self, cycle: u32) {
        self.cycles.push(cycle);
    }
}

impl Collect {
    fn mean(&self, cycle: u32, step: usize) -> f64 {
        let v = &self.dwells[&(cycle, step)].1;
        v.iter().sum::<f64>() / v.len() as f64
    }
    /// Eq. 2 of the paper on the dwell means: A = atan2(U4 − U2, U1 − U3).
    fn azimuth_deg(&self, cycle: u32) -> f64 {
        let (u1, u2, u3, u4) = (
            self.mean(cycle, 0),
            self.mean(cycle, 1),
            self.mean(cycle, 2),
            self.mean(cycle, 3),
        );
        (u4 - u2).atan2(u1 - u3).to_degrees().rem_euclid(360.0)
    }
}

#[test]
fn simulated_bench_runs_a_paper_cycle_in_about_a_second() {
    let clock = ScaledClock::with_speed(2000.0).shared();
    let model = preset::ideal();
    let cyclogram = Cyclogram::paper();
    let motion = SharedMotion::new(Pose::new(0.0, 0.0));
    let mut table = SimTable::from_model(clock.clone(), motion.clone(), cyclogram.move_s(), &model);
    let mut gyro = SimSource::new(clock.clone(), motion, Signal::new(&model, 1.0, 1), 1.0);
    let dir = tempfile::tempdir().unwrap();
    let (mut journal, _) =
        Journal::open(&dir.path().join("run"), false, cyclogram.steps().len()).unwrap();
    let mut sink = Collect::default();
    let host = std::time::Instant::now();
    let summary = Runner {
        table: &mut table,
        gyro: &mut gyro,
        sink: &mut sink,
        journal: &mut journal,
        clock: clock.clone(),
        stop: Arc::new(AtomicBool::new(false)),
    }
    .run(
        &cyclogram,
        &RunOptions {
            settle_s: 2.0,
            ..RunOptions::default()
        },
    )
    .unwrap();
    eprintln!(
        "paper cycle: {:.2} s host, {:?}",
        host.elapsed().as_secs_f64(),
        summary
    );
    assert_eq!(summary.cycles_completed, 1);
    assert_eq!(sink.cycles, vec![1]);
    assert_eq!(sink.dwells.len(), 8);
    let labels: Vec<&str> = sink.dwells.values().map(|(l, _)| l.as_str()).collect();
    assert_eq!(labels, vec!["U1", "U2", "U3", "U4", "U1", "U5", "U6", "U1"]);
    assert!(sink.dwells.values().all(|(_, v)| v.len() == 120));
    // The ideal gyro is noise-free: the azimuth is the model's to the quantization.
    let a = sink.azimuth_deg(1);
    assert!((a - model.site.azimuth_deg).abs() < 0.05, "A = {a}");
    // The journal is in the log contract and every row is there.
    let raw = std::fs::read_to_string(dir.path().join("run").join(RAW_FILE)).unwrap();
    let mut lines = raw.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,rate_dph,position,table_azimuth_deg,table_elevation_deg,run,temperature_c"
    );
    assert_eq!(lines.count() as u64, summary.samples);
    let events = read_events(&dir.path().join("run").join("events.jsonl")).unwrap();
    assert!(matches!(events.last(), Some(Event::Finished { .. })));
}

fn kvh_device(path: &std::path::Path) -> GyroDevice {
    GyroDevice {
        format: GyroFormat::Kvh1750,
        link: Link::Serial {
            path: path.to_path_buf(),
            baud: 921_600,
        },
        axis: GyroAxis::Z,
        mode: OutputMode::Rate,
        unit: RateUnit::Radps,
        rate_hz: Some(1.0),
    }
}

struct Bench {
    clock: Arc<dyn Clock>,
    _dir: tempfile::TempDir,
    kvh: KvhEmulator,
    grbl: GrblEmulator,
    table: GrblTable,
    gyro: DeviceSource,
    journal: Journal,
    out: std::path::PathBuf,
}

fn bench(speed: f64, faults: GrblFaults) -> Bench {
    let clock = ScaledClock::with_speed(speed).shared();
    let dir = tempfile::tempdir().unwrap();
    let model = preset::tactical_cvg();
    let cyclogram = Cyclogram::paper();
    let motion = SharedMotion::new(Pose::new(0.0, 0.0));
    let kvh_path = dir.path().join("gyro");
    let grbl_path = dir.path().join("table");
    let kvh = KvhEmulator::spawn(
        &kvh_path,
        clock.clone(),
        motion.clone(),
        Signal::new(&model, 1.0, 3),
        1.0,
    )
    .unwrap();
    let grbl = GrblEmulator::spawn(
        &grbl_path,
        clock.clone(),
        motion,
        cyclogram.move_s(),
        faults,
    )
    .unwrap();
    let link = SerialPort::open(&grbl_path, 115_200).unwrap();
    let table = GrblTable::connect(Box::new(link), GrblOptions::default()).unwrap();
    assert_eq!(table.banner.as_deref(), Some("Grbl 1.1h ['$' for help]"));
    let gyro = DeviceSource::new(kvh_device(&kvh_path), clock.clone());
    let out = dir.path().join("campaign");
    let (journal, _) = Journal::open(&out, false, cyclogram.steps().len()).unwrap();
    Bench {
        clock,
        _dir: dir,
        kvh,
        grbl,
        table,
        gyro,
        journal,
        out,
    }
}

#[test]
fn emulated_kvh_and_grbl_survive_bad_frames_and_a_cable_pull() {
    let mut b = bench(400.0, GrblFaults::default());
    let cyclogram = Cyclogram::paper();
    let mut sink = Collect {
        inject: Some(b.kvh.faults.clone()),
        ..Collect::default()
    };
    // 30 samples into U2's dwell: corrupted and truncated frames queued, then the cable pulled
    // for 20 s; the frames go out after the reconnection.
    let summary = Runner {
        table: &mut b.table,
        gyro: &mut b.gyro,
        sink: &mut sink,
        journal: &mut b.journal,
        clock: b.clock.clone(),
        stop: Arc::new(AtomicBool::new(false)),
    }
    .run(
        &cyclogram,
        &RunOptions {
            settle_s: 3.0,
            ..RunOptions::default()
        },
    )
    .unwrap();
    eprintln!("{summary:?}");
    assert_eq!(summary.cycles_completed, 1);
    assert!(summary.dwells_abandoned >= 1, "{summary:?}");
    assert!(summary.reconnections >= 1, "{summary:?}");
    assert!(summary.dropped >= 3, "{summary:?}");
    assert_eq!(sink.dwells.len(), 8);
    assert!(sink.dwells.values().all(|(_, v)| v.len() == 120));
    assert!(b.kvh.opens.load(std::sync::atomic::Ordering::Relaxed) >= 2);
    // GRBL saw G90 once, then one G0 per step, and was polled.
    let lines = b.grbl.lines();
    assert_eq!(lines[0], "G90");
    assert_eq!(
        lines.iter().filter(|l| l.starts_with("G0 ")).count(),
        8 + summary.dwells_abandoned as usize
    );
    assert_eq!(lines[1], "G0 X0.0000 Y0.0000");
    assert!(
        b.grbl
            .status_queries
            .load(std::sync::atomic::Ordering::Relaxed)
            > 0
    );
    // The abandoned dwell's rows are unlabelled: each labelled run in the journal is whole.
    let raw = std::fs::read_to_string(b.out.join(RAW_FILE)).unwrap();
    let mut runs: Vec<(String, usize)> = Vec::new();
    for l in raw.lines().skip(1) {
        let label = l.split(',').nth(2).unwrap().to_string();
        match runs.last_mut() {
            Some((last, n)) if *last == label => *n += 1,
            _ => runs.push((label, 1)),
        }
    }
    let dwells: Vec<&(String, usize)> = runs.iter().filter(|(l, _)| !l.is_empty()).collect();
    assert_eq!(dwells.len(), 8, "{runs:?}");
    assert!(dwells.iter().all(|(_, n)| *n == 120), "{runs:?}");
    let events = read_events(&b.out.join("events.jsonl")).unwrap();
    assert!(events
        .iter()
        .any(|e| matches!(e, Event::DwellAbandoned { .. })));
    assert!(events
        .iter()
        .any(|e| matches!(e, Event::Dropped { reason, .. } if reason == "bad-crc")));
}

fn failing_run(faults: GrblFaults) -> (RunError, Bench) {
    let mut b = bench(400.0, faults);
    let mut sink = Collect::default();
    let err = Runner {
        table: &mut b.table,
        gyro: &mut b.gyro,
        sink: &mut sink,
        journal: &mut b.journal,
        clock: b.clock.clone(),
        stop: Arc::new(AtomicBool::new(false)),
    }
    .run(&Cyclogram::paper(), &RunOptions::default())
    .unwrap_err();
    (err, b)
}

#[test]
fn grbl_error_stops_the_run_with_the_code_explained() {
    let (err, b) = failing_run(GrblFaults {
        error_on_move: Some((2, 9)),
        ..GrblFaults::default()
    });
    let RunError::Table { kind, message, .. } = &err else {
        panic!("{err}")
    };
    assert_eq!(*kind, ErrorKind::Rejected);
    assert!(
        message.contains("error:9") && message.contains("G-code lock"),
        "{message}"
    );
    assert!(
        b.grbl.holds.load(std::sync::atomic::Ordering::Relaxed) >= 1,
        "feed hold sent"
    );
    let events = read_events(&b.out.join("events.jsonl")).unwrap();
    assert!(events.iter().any(|e| matches!(
        e,
        Event::TableError {
            kind: ErrorKind::Rejected,
            ..
        }
    )));
}

#[test]
fn grbl_alarm_mid_move_stops_the_run() {
    let (err, _b) = failing_run(GrblFaults {
        alarm_on_move: Some((3, 1)),
        ..GrblFaults::default()
    });
    let RunError::Table { kind, message, .. } = &err else {
        panic!("{err}")
    };
    assert_eq!(*kind, ErrorKind::Alarm);
    assert!(message.contains("Hard limit"), "{message}");
}

#[test]
fn a_locked_grbl_is_not_unlocked_unless_asked() {
    let clock = ScaledClock::with_speed(100.0).shared();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grbl");
    let motion = SharedMotion::new(Pose::new(0.0, 0.0));
    let faults = GrblFaults {
        start_locked: true,
        ..GrblFaults::default()
    };
    let emu = GrblEmulator::spawn(
        &path,
        clock.clone(),
        motion.clone(),
        Cyclogram::paper().move_s(),
        faults,
    )
    .unwrap();
    let e = GrblTable::connect(
        Box::new(SerialPort::open(&path, 115_200).unwrap()),
        GrblOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("unlock"), "{e}");
    assert!(!emu.lines().contains(&"$X".to_string()));
    drop(emu);
    let emu =
        GrblEmulator::spawn(&path, clock, motion, Cyclogram::paper().move_s(), faults).unwrap();
    let opts = GrblOptions {
        unlock: true,
        ..GrblOptions::default()
    };
    GrblTable::connect(Box::new(SerialPort::open(&path, 115_200).unwrap()), opts).unwrap();
    assert_eq!(emu.lines(), vec!["$X".to_string(), "G90".to_string()]);
}

#[test]
fn grbl_turns_at_the_feed_rate_and_reports_its_angle_while_turning() {
    use gyrocompass_live::table::grbl::GrblError;
    use gyrocompass_live::table::{Error as _, Table};
    let mut b = bench(10.0, GrblFaults::default());
    // The emulator's $120 = 10 °/s²: 6 °/s is reached over 6²/(2·10) = 1.8°.
    let ramp = b.table.ramp_deg(6.0).unwrap();
    assert!((ramp - 1.8).abs() < 1e-12, "{ramp}");
    // Above $110 = 7200 °/min the turn is refused, naming the setting.
    let e = b.table.ramp_deg(200.0).unwrap_err();
    assert!(matches!(e, GrblError::Setting { setting: 110, .. }), "{e}");
    assert_eq!(e.kind(), ErrorKind::Rejected);
    b.table.turn_to(90.0, 6.0).unwrap();
    assert!(
        b.grbl
            .lines()
            .iter()
            .any(|l| l == "G1 X90.0000 Y0.0000 F360.0000"),
        "{:?}",
        b.grbl.lines()
    );
    // 1.8° of spin-up in 0.6 s, 86.4° at 6 °/s in 14.4 s, 1.8° of stop: 15.6 s.
    let start = b.clock.now_s();
    let mut readings = Vec::new();
    loop {
        let s = b.table.poll().unwrap();
        if s.fresh && !s.in_position {
            readings.push((b.clock.now_s(), s.pose.unwrap().azimuth_deg));
        }
        if s.in_position {
            break;
        }
        assert!(b.clock.now_s() - start < 60.0, "the turn did not end");
        b.clock.sleep_s(0.05);
    }
    let took = b.clock.now_s() - start;
    assert!((15.6..20.0).contains(&took), "took {took} s");
    assert_eq!(b.table.poll().unwrap().pose, Some(Pose::new(90.0, 0.0)));
    // The readings at the rate (between the ramps) advance at 6 °/s: over their span, the
    // stamps' error (one exchange of a few ms of host time, ×10 on this clock) is a few
    // hundredths of a second of a span of seconds.
    let at_rate: Vec<&(f64, f64)> = readings
        .iter()
        .filter(|(_, a)| (2.0..88.0).contains(a))
        .collect();
    assert!(at_rate.len() >= 3, "{readings:?}");
    let (first, last) = (at_rate[0], at_rate[at_rate.len() - 1]);
    let rate = (last.1 - first.1) / (last.0 - first.0);
    assert!((rate - 6.0).abs() < 0.3, "{rate} °/s from {readings:?}");
}
