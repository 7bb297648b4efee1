//! `gyrocompass run`: the live instrument. Drives the table through the cyclogram, acquires the
//! gyro, journals every sample in `-o DIR`, computes each dwell and cycle as it completes with
//! the same session as `process`, writes `results.json` after each cycle, publishes the heading
//! over NMEA 0183, and shows the campaign on the terminal (docs/live.md).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use clap::{Args, Parser, ValueEnum};
use gyrocompass_live::clock::{Clock, ScaledClock};
use gyrocompass_live::emulator::signal::Signal;
use gyrocompass_live::gyro::source::{DeviceSource, GyroSource, SimSource, SourceEvent};
use gyrocompass_live::gyro::DecodeCounters;
use gyrocompass_live::journal::{Event, Journal, JournalError, RAW_FILE, RESULTS_FILE};
use gyrocompass_live::nmea::{self, Publisher};
use gyrocompass_live::runner::{
    install_stop_handler, LabelledSample, RunError, RunOptions, RunSummary, Runner,
};
use gyrocompass_live::session::{Observer, SessionSink};
use gyrocompass_live::table::grbl::{GrblOptions, GrblTable};
use gyrocompass_live::table::manual::ManualTable;
use gyrocompass_live::table::motion::SharedMotion;
use gyrocompass_live::table::sim::SimTable;
use gyrocompass_live::table::{Pose, Status, Table};
use gyrocompass_live::transport::SerialPort;
use gyrocompass_live::uri::{GyroUri, NmeaUri, TableUri};
use gyrocompass_pipeline::cycle::{CycleReport, Estimator};
use gyrocompass_pipeline::dwell::DwellReport;
use gyrocompass_pipeline::pipeline::ProcessReport;
use gyrocompass_pipeline::session::Session;
use gyrocompass_pipeline::Cyclogram;

use super::pipeline_args::{
    BiasModelArg, LatitudeFormArg, PipelineArgs, ReductionArg, ScaleRatioArgs,
};
use crate::exit::{usage, Interrupted};

/// The simulator preset of `--gyro sim` without a name.
pub const DEFAULT_PRESET: &str = "cvg43-paper";
/// Seed of the simulated gyro (the noise streams of the simulator's first power-on).
const SIM_SEED: u64 = 1;
/// Longest time between two redraws of the terminal status, host time.
const REDRAW: Duration = Duration::from_millis(100);
/// The `progress` lines of `--jsonl`: at most one per this much instrument time.
const PROGRESS_PERIOD_S: f64 = 1.0;

/// Arguments of `gyrocompass run`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass run --gyro sim --table sim --speed 200 -o live-run
  gyrocompass run --gyro 'kvh1750:/dev/ttyUSB0?baud=921600&axis=z' --table grbl:/dev/ttyACM0 -o bench-1 --cycles 3 --latitude 50.45 --nmea udp://127.0.0.1:10110
  gyrocompass run --gyro 'dsp3000:/dev/ttyUSB0' --table manual --settle 10 -o hand-turned
  gyrocompass run --gyro sim --table sim --speed 200 -o live-run --resume --cycles 2
  gyrocompass process live-run/raw.csv --format json          # the same cycles, to the last digit

DEVICES (docs/live.md): --gyro sim[:PRESET] | kvh1750:PATH[?baud=&axis=x|y|z&mode=rate|delta&unit=radps|dps|dph&rate_hz=]
| tcp://HOST:PORT?format=kvh1750[&...] | dsp3000:PATH[?...] | ascii:PATH[?baud=&unit=&rate_hz=];
--table sim | grbl:PATH[?baud=] | manual; --nmea udp://HOST:PORT | tcp-listen://HOST:PORT | serial:PATH[?baud=].

DIR: raw.csv (every sample, the log contract), events.jsonl (moves, dwells, drops, reconnections,
errors, cycle results), results.json (the JSON of `process --format json`, rewritten after each
cycle). A non-empty DIR is refused unless --resume, which continues at the interrupted step.
--settle is the wait after the table is in position (its rows are unlabelled in raw.csv), not
process's cut inside a dwell: process the journal without it.

EXIT STATUS: 0 success, 1 bad data, device or table failure (one line says what), 2 bad usage,
130 stopped by SIGINT/SIGTERM (results written, summary printed).")]
pub struct RunArgs {
    /// The gyro: sim[:PRESET], kvh1750:PATH, tcp://HOST:PORT?format=kvh1750, dsp3000:PATH, ascii:PATH.
    #[arg(long, value_name = "URI")]
    pub gyro: String,
    /// The table: sim, grbl:PATH, manual.
    #[arg(long, value_name = "URI")]
    pub table: String,
    /// The campaign directory (journal, events, results).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: PathBuf,
    /// Cyclogram TOML file (default: the paper's U1 U2 U3 U4 U1 U5 U6 U1, 120 s dwells).
    #[arg(long, value_name = "FILE")]
    pub cyclogram: Option<PathBuf>,
    /// Cycles to run (a resumed campaign counts the cycles already done).
    #[arg(long, value_name = "N", conflicts_with = "until_stopped")]
    pub cycles: Option<u32>,
    /// Run cycles until SIGINT/SIGTERM.
    #[arg(long)]
    pub until_stopped: bool,
    /// Known latitude of the site, degrees (eq. 10 bias and scale, and Δφ).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub latitude: Option<f64>,
    /// The scale ratio of eq. 12.
    #[command(flatten)]
    pub scale_ratio: ScaleRatioArgs,
    /// Estimator of the headline numbers (the names of `process`).
    #[arg(long, value_parser = super::estimator_arg::parser(), default_value = "paper")]
    pub estimator: Estimator,
    /// Noise model for `--estimator gls` (as `process --noise`).
    #[arg(long, value_name = "FILE")]
    pub noise: Option<PathBuf>,
    /// Bias model of the least-squares block (as `process`).
    #[arg(long, value_enum, default_value = "const-hv")]
    pub bias_model: BiasModelArg,
    /// Dwell reduction (as `process`).
    #[arg(long, value_enum, default_value = "paper")]
    pub reduction: ReductionArg,
    /// Stated 1σ noise of each dwell value, °/h (as `process`).
    #[arg(long, value_name = "DPH")]
    pub dwell_sigma: Option<f64>,
    /// Latitude formula form (as `process`).
    #[arg(long, value_enum, default_value = "physical")]
    pub latitude_form: LatitudeFormArg,
    /// Wait after the table reports in position (manual: after Enter) before the dwell, seconds.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub settle: f64,
    /// Longest gap in time accepted inside a dwell, seconds (as `process`): a gyro that delivers
    /// in bursts; default: a gap (an interval over 2.5× the median) refuses the dwell.
    #[arg(long, value_name = "SECONDS")]
    pub max_gap: Option<f64>,
    /// NMEA 0183 heading output (repeatable): udp://HOST:PORT, tcp-listen://HOST:PORT, serial:PATH?baud=.
    #[arg(long, value_name = "URI")]
    pub nmea: Vec<String>,
    /// Seconds between NMEA sentences (besides one after each cycle), of instrument time.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub nmea_period: f64,
    /// Print the events as JSON lines on standard output instead of the terminal view.
    #[arg(long)]
    pub jsonl: bool,
    /// Run the clock this many times faster than real time (simulated devices, emulators).
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    pub speed: f64,
    /// Continue the campaign in DIR at its interrupted step.
    #[arg(long)]
    pub resume: bool,
    /// GRBL: a move is complete within this many degrees of the command.
    #[arg(long, default_value_t = 0.01, value_name = "DEG")]
    pub table_tolerance: f64,
    /// GRBL: send `$X` to unlock a controller in the alarm state (check its position first).
    #[arg(long)]
    pub table_unlock: bool,
    /// Longest a move may take before the run stops with a table timeout, seconds.
    #[arg(long, default_value_t = 120.0, value_name = "S")]
    pub move_timeout: f64,
}

/// `process`'s options with their defaults, to fill in what `run` has no flag for.
#[derive(Debug, Parser)]
struct Defaults {
    #[command(flatten)]
    pipeline: PipelineArgs,
}

impl RunArgs {
    /// The options of `process DIR/raw.csv` with the same flags.
    fn pipeline(&self, raw: &Path) -> anyhow::Result<PipelineArgs> {
        let mut p = Defaults::try_parse_from([std::ffi::OsStr::new("run"), raw.as_os_str()])
            .map_err(|e| usage(e.to_string()))?
            .pipeline;
        p.cyclogram = self.cyclogram.clone();
        p.allow_carousel = true;
        p.latitude = self.latitude;
        p.k_ratio = self.scale_ratio.k_ratio;
        p.calibration = self.scale_ratio.calibration.clone();
        p.estimator = self.estimator;
        p.noise = self.noise.clone();
        p.bias_model = self.bias_model;
        p.reduction = self.reduction;
        p.dwell_sigma = self.dwell_sigma;
        p.latitude_form = self.latitude_form;
        p.max_gap = self.max_gap;
        Ok(p)
    }

    /// The flags to give `process` on the journal for the same cycles.
    fn process_flags(&self) -> String {
        let mut f = String::new();
        let name = |v: &dyn Fn() -> Option<clap::builder::PossibleValue>| {
            v().map(|p| p.get_name().to_string()).unwrap_or_default()
        };
        if let Some(c) = &self.cyclogram {
            f += &format!(" --cyclogram {}", c.display());
        }
        if let Some(l) = self.latitude {
            f += &format!(" --latitude {l}");
        }
        if let Some(k) = self.scale_ratio.k_ratio {
            f += &format!(" --k-ratio {k}");
        }
        if let Some(c) = &self.scale_ratio.calibration {
            f += &format!(" --calibration {}", c.display());
        }
        if self.estimator != Estimator::Paper {
            f += &format!(" --estimator {}", self.estimator.name());
        }
        if let Some(n) = &self.noise {
            f += &format!(" --noise {}", n.display());
        }
        if self.bias_model != BiasModelArg::ConstHv {
            f += &format!(
                " --bias-model {}",
                name(&|| self.bias_model.to_possible_value())
            );
        }
        if self.reduction != ReductionArg::Paper {
            f += &format!(
                " --reduction {}",
                name(&|| self.reduction.to_possible_value())
            );
        }
        if let Some(s) = self.dwell_sigma {
            f += &format!(" --dwell-sigma {s}");
        }
        if self.latitude_form != LatitudeFormArg::Physical {
            f += " --latitude-form typeset";
        }
        if let Some(g) = self.max_gap {
            f += &format!(" --max-gap {g}");
        }
        f
    }
}

/// Runs `gyrocompass run`.
pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let gyro_uri = GyroUri::parse(&args.gyro).map_err(|e| usage(e.to_string()))?;
    let table_uri = TableUri::parse(&args.table).map_err(|e| usage(e.to_string()))?;
    let nmea_uris = args
        .nmea
        .iter()
        .map(|u| NmeaUri::parse(u).map_err(|e| usage(e.to_string())))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(usage(format!("{name} must be a positive number, got {v}")))
        }
    };
    positive("--speed", args.speed)?;
    positive("--nmea-period", args.nmea_period)?;
    positive("--table-tolerance", args.table_tolerance)?;
    positive("--move-timeout", args.move_timeout)?;
    if !(args.settle.is_finite() && args.settle >= 0.0) {
        return Err(usage(format!(
            "--settle must be >= 0 seconds, got {}",
            args.settle
        )));
    }
    if args.cycles == Some(0) {
        return Err(usage("--cycles must be at least 1"));
    }
    if matches!(gyro_uri, GyroUri::Sim { .. }) && table_uri != TableUri::Sim {
        return Err(usage(
            "--gyro sim needs --table sim (the simulated gyro turns with the simulated table)",
        ));
    }
    let raw = args.out.join(RAW_FILE);
    let pipeline = args.pipeline(&raw)?;
    let options = pipeline.to_options()?;
    let model = match &gyro_uri {
        GyroUri::Sim { preset } => {
            gyrocompass_sim::preset::by_name(preset.as_deref().unwrap_or(DEFAULT_PRESET))
                .map_err(|e| usage(format!("--gyro {:?}: {e}", args.gyro)))?
        }
        GyroUri::Device(_) => gyrocompass_sim::preset::by_name(DEFAULT_PRESET)?,
    };
    let gls = args
        .noise
        .as_ref()
        .map(|p| gyrocompass_accuracy::noise::NoiseModel::from_path(p))
        .transpose()?
        .map(gyrocompass_accuracy::process_gls::GlsEstimator::new);

    let cyclogram = options.cyclogram.clone();
    if cyclogram.is_carousel() && table_uri == TableUri::Manual {
        return Err(usage(format!(
            "--table manual cannot turn the carousel of the cyclogram {:?} (continuous rotation at a constant rate): use --table sim or grbl:PATH",
            cyclogram.name()
        )));
    }
    let plan_len = gyrocompass_live::runner::plan(&cyclogram).len();
    let (mut journal, resume) =
        Journal::open(&args.out, args.resume, plan_len).map_err(|e| match e {
            JournalError::NotEmpty { .. } | JournalError::NothingToResume { .. } => {
                usage(e.to_string())
            }
            e => anyhow::Error::new(e),
        })?;
    // Every row goes to the OS as it is written (one write a row: 1000/s for a KVH at 1 kHz), so
    // a kill -9 loses nothing written and a power cut at most the last second (the fsync).
    journal.set_flush_period(Duration::ZERO);
    let mode = if args.jsonl {
        journal.set_echo(Box::new(std::io::stdout()));
        ViewMode::Jsonl
    } else if std::io::stdout().is_terminal() {
        ViewMode::Tty
    } else {
        ViewMode::Plain
    };

    let clock = ScaledClock::with_speed(args.speed).shared();
    let stop = Arc::new(AtomicBool::new(false));
    install_stop_handler(&stop)?;
    let nmea = if nmea_uris.is_empty() {
        None
    } else {
        let publishers = nmea_uris
            .iter()
            .zip(&args.nmea)
            .map(|(u, text)| nmea::open(u).map_err(|e| anyhow::anyhow!("--nmea {text:?}: {e}")))
            .collect::<anyhow::Result<Vec<_>>>()?;
        Some(NmeaOut::start(
            publishers,
            clock.clone(),
            args.nmea_period,
            nominal_cycle_s(&cyclogram),
        ))
    };

    let mut session = Session::new(&options);
    if let Some(g) = &gls {
        session = session.with_estimator(g);
    }
    let counters = Arc::new(Mutex::new(Counters::default()));
    let table_state = Arc::new(Mutex::new(String::from("connecting")));
    let view = View::new(
        mode,
        &cyclogram,
        args.cycles,
        counters.clone(),
        table_state.clone(),
        nmea,
    );
    let mut sink = SessionSink::open(session, &raw, "1", resume.is_some(), stop.clone(), view)?;
    let final_cycle = if args.until_stopped {
        None
    } else {
        Some(args.cycles.unwrap_or(1))
    };
    sink.set_final_cycle(final_cycle);
    let run_options = RunOptions {
        cycles: final_cycle,
        settle_s: args.settle,
        move_timeout_s: args.move_timeout,
        run: "1".to_string(),
        resume,
    };

    let motion = SharedMotion::new(Pose::new(0.0, 0.0));
    let outcome = {
        let mut gyro: Box<dyn GyroSource> = match &gyro_uri {
            GyroUri::Sim { .. } => {
                let hz = model.output.rate_hz;
                Box::new(SimSource::new(
                    clock.clone(),
                    motion.clone(),
                    Signal::new(&model, hz, SIM_SEED),
                    hz,
                ))
            }
            GyroUri::Device(device) => Box::new(DeviceSource::new(device.clone(), clock.clone())),
        };
        let time_source = gyro.time_source();
        journal.event(&Event::Started {
            time_s: clock.now_s(),
            gyro: args.gyro.clone(),
            table: args.table.clone(),
            time_source: serde_json::to_value(time_source)?
                .as_str()
                .unwrap_or_default()
                .to_string(),
            resumed: resume.is_some(),
        })?;
        let mut gyro = Watched {
            inner: gyro.as_mut(),
            counters: counters.clone(),
        };
        let mut drive = Drive {
            gyro: &mut gyro,
            sink: &mut sink,
            journal: &mut journal,
            clock: clock.clone(),
            stop: stop.clone(),
            cyclogram: &cyclogram,
            options: &run_options,
            state: table_state,
        };
        match &table_uri {
            TableUri::Sim => drive.run(SimTable::from_model(
                clock.clone(),
                motion.clone(),
                cyclogram.move_s(),
                &model,
            )),
            TableUri::Grbl { path, baud } => {
                let link = SerialPort::open(path, *baud)
                    .map_err(|e| anyhow::anyhow!("--table {:?}: {e}", args.table))?;
                let table = GrblTable::connect(
                    Box::new(link),
                    GrblOptions {
                        tolerance_deg: args.table_tolerance,
                        unlock: args.table_unlock,
                        ..GrblOptions::default()
                    },
                )
                .map_err(|e| anyhow::anyhow!("--table {:?}: {e}", args.table))?;
                drive.run(table)
            }
            TableUri::Manual => drive.run(ManualTable::new(
                &cyclogram,
                Box::new(std::io::stderr()),
                Box::new(std::io::stdin()),
            )),
        }
    };

    let (report, events, mut view) = sink.finish();
    for e in &events {
        journal.event(e)?;
    }
    journal.sync()?;
    let summary = match &outcome {
        Ok(s) => s.clone(),
        Err(_) => RunSummary::default(),
    };
    let report = match report {
        Ok(r) => Some(r),
        // No cycle yet is not an error of a stopped or failed run; a refused dwell is.
        Err(gyrocompass_live::session::SinkError::Input(e))
            if matches!(e.kind(), gyrocompass_pipeline::InputErrorKind::NoDwells) =>
        {
            None
        }
        Err(e) => return Err(e.into()),
    };
    let outcome = outcome?;
    view.summary(
        &summary,
        report.as_ref(),
        &args.out,
        &args.process_flags(),
        outcome.stopped,
    );
    if outcome.stopped {
        return Err(anyhow::Error::new(Interrupted(format!(
            "stopped: {} cycle(s) this run; results in {}",
            outcome.cycles_completed,
            args.out.join(RESULTS_FILE).display()
        ))));
    }
    Ok(())
}

/// The nominal duration of a cycle, s: the dwells (a carousel's rotation) and the longest move
/// per step.
fn nominal_cycle_s(c: &Cyclogram) -> f64 {
    gyrocompass_live::runner::plan(c)
        .iter()
        .map(|s| s.labelled_s() + c.move_s().max)
        .sum()
}

/// The runner's collaborators except the table, whose type the `--table` URI chooses.
struct Drive<'a, 'b, G: GyroSource, K: gyrocompass_live::runner::SampleSink> {
    gyro: &'a mut G,
    sink: &'a mut K,
    journal: &'a mut Journal,
    clock: Arc<dyn Clock>,
    stop: Arc<AtomicBool>,
    cyclogram: &'b Cyclogram,
    options: &'b RunOptions,
    state: Arc<Mutex<String>>,
}

impl<G: GyroSource, K: gyrocompass_live::runner::SampleSink> Drive<'_, '_, G, K> {
    fn run<T: Table>(&mut self, table: T) -> anyhow::Result<RunSummary> {
        let mut table = WatchedTable {
            inner: table,
            state: self.state.clone(),
        };
        let result = Runner {
            table: &mut table,
            gyro: self.gyro,
            sink: self.sink,
            journal: self.journal,
            clock: self.clock.clone(),
            stop: self.stop.clone(),
        }
        .run(self.cyclogram, self.options);
        match result {
            Ok(s) => Ok(s),
            Err(RunError::Table { table, message, .. }) => Err(anyhow::anyhow!(
                "table {table}: {message} (the table was stopped)"
            )),
            Err(e) => Err(e.into()),
        }
    }
}

/// Drop, loss and reconnection counters of the gyro link, for the view.
#[derive(Debug, Default, Clone, Copy)]
struct Counters {
    bad_crc: u64,
    lost: u64,
    bad_lines: u64,
    invalid: u64,
    gyro_lost: u64,
    reconnections: u64,
}

/// The gyro with its events counted on the way to the runner.
struct Watched<'a> {
    inner: &'a mut dyn GyroSource,
    counters: Arc<Mutex<Counters>>,
}

impl GyroSource for Watched<'_> {
    fn poll(&mut self, max_wait_s: f64, out: &mut Vec<SourceEvent>) {
        let from = out.len();
        self.inner.poll(max_wait_s, out);
        let mut c = self.counters.lock().unwrap_or_else(|e| e.into_inner());
        for e in &out[from..] {
            match e {
                SourceEvent::Sample(s) if !s.valid => c.invalid += 1,
                SourceEvent::Dropped { reason, count } => {
                    let n = u64::from(*count);
                    match *reason {
                        "bad-crc" => c.bad_crc += n,
                        "lost" => c.lost += n,
                        "invalid" => c.invalid += n,
                        _ => c.bad_lines += n,
                    }
                }
                SourceEvent::Lost { .. } => c.gyro_lost += 1,
                SourceEvent::Reconnected { .. } => c.reconnections += 1,
                SourceEvent::Sample(_) => {}
            }
        }
    }
    fn counters(&self) -> DecodeCounters {
        self.inner.counters()
    }
    fn time_source(&self) -> gyrocompass_live::gyro::timestamp::TimeSource {
        self.inner.time_source()
    }
    fn interval_s(&self) -> f64 {
        self.inner.interval_s()
    }
}

/// The table with its state written down for the view.
struct WatchedTable<T: Table> {
    inner: T,
    state: Arc<Mutex<String>>,
}

impl<T: Table> WatchedTable<T> {
    fn set(&self, s: String) {
        *self.state.lock().unwrap_or_else(|e| e.into_inner()) = s;
    }
}

impl<T: Table> Table for WatchedTable<T> {
    type Error = T::Error;
    fn move_to(&mut self, azimuth_deg: f64, elevation_deg: f64) -> Result<(), T::Error> {
        self.set(format!("moving to θ {azimuth_deg}° el {elevation_deg}°"));
        self.inner.move_to(azimuth_deg, elevation_deg)
    }
    fn poll(&mut self) -> Result<Status, T::Error> {
        let s = self.inner.poll()?;
        if s.in_position {
            self.set("in position".into());
        }
        Ok(s)
    }
    fn stop(&mut self) -> Result<(), T::Error> {
        self.set("stopped".into());
        self.inner.stop()
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn timeout_error(&self, waited_s: f64) -> T::Error {
        self.inner.timeout_error(waited_s)
    }
    fn ramp_deg(&mut self, rate_dps: f64) -> Result<f64, T::Error> {
        self.inner.ramp_deg(rate_dps)
    }
    fn turn_to(&mut self, to_azimuth_deg: f64, rate_dps: f64) -> Result<(), T::Error> {
        self.set(format!("turning to θ {to_azimuth_deg}° at {rate_dps} °/s"));
        self.inner.turn_to(to_azimuth_deg, rate_dps)
    }
    fn azimuth_at(&self, t_s: f64) -> Option<f64> {
        self.inner.azimuth_at(t_s)
    }
}

/// The heading shared with the NMEA thread.
#[derive(Debug, Clone, Copy)]
struct Heading {
    azimuth_deg: Option<f64>,
    /// Clock time of the result, s.
    at_s: f64,
    /// Duration of a cycle, s (the last cycle's, else the cyclogram's nominal one).
    cycle_s: f64,
}

/// NMEA 0183 output: a thread that publishes every period and on each new result.
struct NmeaOut {
    heading: Arc<Mutex<Heading>>,
    now: Sender<()>,
    clock: Arc<dyn Clock>,
}

impl NmeaOut {
    fn start(
        mut publishers: Vec<Box<dyn Publisher>>,
        clock: Arc<dyn Clock>,
        period_s: f64,
        cycle_s: f64,
    ) -> Self {
        let heading = Arc::new(Mutex::new(Heading {
            azimuth_deg: None,
            at_s: 0.0,
            cycle_s,
        }));
        let (tx, rx) = mpsc::channel::<()>();
        let (h, c) = (heading.clone(), clock.clone());
        std::thread::spawn(move || loop {
            let wait = c.to_host(period_s).max(Duration::from_millis(1));
            match rx.recv_timeout(wait) {
                Ok(()) | Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
            let now = *h.lock().unwrap_or_else(|e| e.into_inner());
            let valid =
                nmea::heading_valid(now.azimuth_deg.map(|_| c.now_s() - now.at_s), now.cycle_s);
            let mut sentences = Vec::with_capacity(2);
            if let (Some(a), true) = (now.azimuth_deg, valid) {
                sentences.push(nmea::hdt(a));
            }
            sentences.push(nmea::ths(now.azimuth_deg.unwrap_or(0.0), valid));
            for p in &mut publishers {
                for s in &sentences {
                    // An output that fails (a serial port unplugged) must not stop the run.
                    let _ = p.publish(s);
                }
            }
        });
        Self {
            heading,
            now: tx,
            clock,
        }
    }

    fn cycle(&self, c: &CycleReport) {
        {
            let mut h = self.heading.lock().unwrap_or_else(|e| e.into_inner());
            h.azimuth_deg = c.headline.azimuth_deg;
            h.at_s = self.clock.now_s();
            if c.end_s > c.start_s {
                h.cycle_s = c.end_s - c.start_s;
            }
        }
        let _ = self.now.send(());
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ViewMode {
    Tty,
    Plain,
    Jsonl,
}

/// The running dwell: Welford's mean and variance.
#[derive(Debug, Default, Clone, Copy)]
struct Running {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Running {
    fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }
    /// The standard deviation of the samples, °/h.
    fn std(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt())
    }
}

/// What a person at the bench sees (or another program reads, with `--jsonl`).
struct View {
    mode: ViewMode,
    steps: Vec<(String, f64)>,
    cycles: Option<u32>,
    counters: Arc<Mutex<Counters>>,
    table: Arc<Mutex<String>>,
    nmea: Option<NmeaOut>,
    key: Option<(u32, usize)>,
    running: Running,
    interval_s: Option<f64>,
    last_time_s: Option<f64>,
    last_draw: Option<Instant>,
    last_progress_s: f64,
    status_shown: bool,
}

impl View {
    fn new(
        mode: ViewMode,
        cyclogram: &Cyclogram,
        cycles: Option<u32>,
        counters: Arc<Mutex<Counters>>,
        table: Arc<Mutex<String>>,
        nmea: Option<NmeaOut>,
    ) -> Self {
        Self {
            mode,
            steps: gyrocompass_live::runner::plan(cyclogram)
                .iter()
                .map(|s| (s.label().to_string(), s.labelled_s()))
                .collect(),
            cycles,
            counters,
            table,
            nmea,
            key: None,
            running: Running::default(),
            interval_s: None,
            last_time_s: None,
            last_draw: None,
            last_progress_s: f64::NEG_INFINITY,
            status_shown: false,
        }
    }

    /// Writes a line to standard output (a closed or full stdout does not stop the run).
    fn line(&mut self, text: &str) {
        let mut out = std::io::stdout().lock();
        if self.status_shown {
            let _ = write!(out, "\r\x1b[2K");
            self.status_shown = false;
        }
        let _ = writeln!(out, "{text}");
        let _ = out.flush();
    }

    fn status(&mut self, s: &LabelledSample<'_>) {
        let (label, dwell_s) = self
            .steps
            .get(s.step)
            .cloned()
            .unwrap_or_else(|| (String::new(), 0.0));
        let dt = self.interval_s.unwrap_or(1.0);
        let in_dwell = s.label.is_some();
        let left_dwell = if in_dwell {
            (dwell_s - self.running.n as f64 * dt).max(0.0)
        } else {
            dwell_s
        };
        let left_cycle: f64 = left_dwell
            + self
                .steps
                .iter()
                .skip(s.step + 1)
                .map(|(_, d)| d)
                .sum::<f64>();
        let c = *self.counters.lock().unwrap_or_else(|e| e.into_inner());
        let table = self.table.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let running = match (in_dwell, self.running.std()) {
            (true, Some(sd)) => format!(
                "mean {:.4} ± {:.4} °/h (σ {:.4}, n {})",
                self.running.mean,
                sd / (self.running.n as f64).sqrt(),
                sd,
                self.running.n
            ),
            (true, None) => "mean –".into(),
            (false, _) => format!("{table}, settling or moving"),
        };
        let cycles = self.cycles.map_or("∞".to_string(), |n| n.to_string());
        let text = format!(
            "cycle {}/{cycles} step {}/{} {label} | {running} | dwell left {left_dwell:.0} s, cycle ≥ {left_cycle:.0} s | crc {} lost {} bad {} invalid {} reconnects {}",
            s.cycle,
            s.step + 1,
            self.steps.len(),
            c.bad_crc,
            c.lost,
            c.bad_lines,
            c.invalid,
            c.reconnections
        );
        let mut out = std::io::stdout().lock();
        let _ = write!(out, "\r\x1b[2K{text}");
        let _ = out.flush();
        self.status_shown = true;
    }

    fn summary(
        &mut self,
        s: &RunSummary,
        report: Option<&ProcessReport>,
        dir: &Path,
        flags: &str,
        stopped: bool,
    ) {
        let c = *self.counters.lock().unwrap_or_else(|e| e.into_inner());
        let raw = dir.join(RAW_FILE);
        if self.mode == ViewMode::Jsonl {
            let v = serde_json::json!({
                "event": "summary",
                "stopped": stopped,
                "cycles_completed": s.cycles_completed,
                "samples": s.samples,
                "dwells_abandoned": s.dwells_abandoned,
                "reconnections": s.reconnections,
                "dropped": s.dropped,
                "bad_crc": c.bad_crc,
                "lost": c.lost,
                "campaign": report.map(|r| &r.summary),
                "results": dir.join(RESULTS_FILE),
            });
            self.line(&v.to_string());
            return;
        }
        if let Some(r) = report {
            self.line(&campaign_line(r));
        }
        self.line(&format!(
            "{}: {} cycle(s), {} samples, {} dwell(s) abandoned, {} reconnection(s), {} dropped (crc {}, lost {}, bad {}, invalid {})",
            if stopped { "stopped" } else { "done" },
            s.cycles_completed,
            s.samples,
            s.dwells_abandoned,
            s.reconnections,
            s.dropped,
            c.bad_crc,
            c.lost,
            c.bad_lines,
            c.invalid
        ));
        self.line(&format!(
            "journal {}, results {}; the same cycles: gyrocompass process {}{flags}",
            raw.display(),
            dir.join(RESULTS_FILE).display(),
            raw.display()
        ));
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".to_string(), |x| format!("{x:.digits$}"))
}

fn cycle_line(c: &CycleReport) -> String {
    let h = &c.headline;
    format!(
        "cycle {}{}: A = {}° ± {}°, φ = {}° ± {}° ({})",
        c.index,
        if c.complete { "" } else { " (incomplete)" },
        fmt_opt(h.azimuth_deg, 4),
        fmt_opt(h.azimuth_sigma_deg, 4),
        fmt_opt(h.latitude_corrected_deg.or(h.latitude_deg), 4),
        fmt_opt(h.latitude_sigma_deg, 4),
        h.estimator
    )
}

fn campaign_line(r: &ProcessReport) -> String {
    let s = &r.summary;
    format!(
        "campaign: {} cycle(s), A = {}° (σ {}°), φ = {}° (σ {}°) ({})",
        s.cycles,
        fmt_opt(s.azimuth_mean_deg, 4),
        fmt_opt(s.azimuth_std_deg, 4),
        fmt_opt(s.latitude_corrected_mean_deg.or(s.latitude_mean_deg), 4),
        fmt_opt(
            s.latitude_corrected_std_deg
                .or(s.latitude_std_deg)
                .filter(|_| s.cycles > 1),
            4
        ),
        r.estimator
    )
}

impl Observer for View {
    fn sample(&mut self, s: &LabelledSample<'_>) {
        if let Some(t) = self.last_time_s {
            let dt = s.time_s - t;
            if dt > 0.0 {
                self.interval_s = Some(self.interval_s.map_or(dt, |i: f64| i.min(dt)));
            }
        }
        self.last_time_s = Some(s.time_s);
        let key = (s.cycle, s.step);
        if self.key != Some(key) || s.label.is_none() {
            if self.key != Some(key) && self.mode == ViewMode::Plain {
                let (label, _) = self.steps.get(s.step).cloned().unwrap_or_default();
                self.line(&format!(
                    "cycle {} step {}/{} {label}: moving",
                    s.cycle,
                    s.step + 1,
                    self.steps.len()
                ));
            }
            self.key = Some(key);
            self.running = Running::default();
        }
        if s.label.is_some() {
            self.running.push(s.rate_dph);
        }
        match self.mode {
            ViewMode::Tty => {
                if self.last_draw.is_none_or(|t| t.elapsed() >= REDRAW) {
                    self.last_draw = Some(Instant::now());
                    self.status(s);
                }
            }
            ViewMode::Jsonl => {
                if s.label.is_some() && s.time_s - self.last_progress_s >= PROGRESS_PERIOD_S {
                    self.last_progress_s = s.time_s;
                    let v = serde_json::json!({
                        "event": "progress",
                        "time_s": s.time_s,
                        "cycle": s.cycle,
                        "step": s.step,
                        "label": s.label,
                        "n": self.running.n,
                        "mean_dph": self.running.mean,
                        "std_dph": self.running.std(),
                    });
                    self.line(&v.to_string());
                }
            }
            ViewMode::Plain => {}
        }
    }

    fn dwell(&mut self, d: &DwellReport) {
        if self.mode == ViewMode::Jsonl {
            return;
        }
        self.line(&format!(
            "  {} dwell: {} samples, {:.4} ± {} °/h",
            d.label,
            d.n,
            d.value_dph,
            fmt_opt(d.value_sigma_dph, 4)
        ));
    }

    fn cycle(&mut self, c: &CycleReport, campaign: Option<&ProcessReport>) {
        if let Some(n) = &self.nmea {
            n.cycle(c);
        }
        if self.mode == ViewMode::Jsonl {
            // The cycle's result is an event of the journal, echoed there.
            return;
        }
        self.line(&cycle_line(c));
        if let Some(r) = campaign.filter(|r| r.cycles.len() > 1) {
            self.line(&campaign_line(r));
        }
    }
}
