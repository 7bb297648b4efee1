//! The runner: drives a [`Table`] through a cyclogram's steps (move, in position, settle,
//! dwell), consumes the gyro's samples, labels them (the step's label in a dwell, none while
//! moving or settling), journals every one, and hands each to a [`SampleSink`] (the measurement
//! session implements it).
//!
//! A carousel cyclogram's cycle is its rotation, then its static steps ([`plan`]: step 0 is the
//! rotation). The rotation step: a move to the rotation's start angle (elevation 0), a move back
//! by the table's spin-up distance ([`Table::ramp_deg`], plus a lead for a table whose angle is
//! tracked from its readings), then one turn ([`Table::turn_to`]) through the revolutions and a
//! margin; the rows are unlabelled while it spins up, labelled with the rotation's label from
//! the first sample whose interval starts at or past the start angle (at the rate, its angle
//! known) for the revolutions (`round(duration·rate_hz)` samples on the simulated table), and
//! unlabelled again until the table stands still. A turning row's `table_azimuth_deg` is the angle at the sample's time (the middle of its
//! interval), wrapped into [0, 360): exact for the simulated table ([`Table::azimuth_at`]),
//! otherwise on the least-squares line through the turn's readings at the rate so far
//! ([`AzimuthTrack`]), and the labelled rows end when their written angles make the revolutions
//! whole as the session counts them ([`TurnCount`]). The turning rows are
//! journalled as a dwell (`dwell_started`/`dwell_ended` with the rotation's label), so an
//! abandoned rotation is unlabelled and repeated, and a resume repeats it, as any dwell.
//!
//! Faults:
//! - gyro lost (EOF, I/O error, stall): the dwell in progress is abandoned, its rows unlabelled,
//!   the source reopens with back-off, and the step is repeated;
//! - table error or timeout: the table is stopped, the error journalled, [`RunError::Table`];
//! - stop request (the flag [`install_stop_handler`] sets on SIGINT/SIGTERM): the table is
//!   stopped, the journal synced, and the run returns with `stopped = true`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use gyrocompass_core::math::{wrap_180_deg, wrap_360_deg};
use gyrocompass_pipeline::cyclogram::{Rotation, Step};
use gyrocompass_pipeline::Cyclogram;

use crate::clock::Clock;
use crate::gyro::source::{GyroSource, Sample, SourceEvent};
use crate::journal::{Event, Journal, JournalError, ResumePoint, Row};
use crate::table::{AzimuthTrack, Error as _, ErrorKind, Pose, Table};

/// One step of a cycle as the runner drives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanStep<'c> {
    /// A carousel's rotation (the first step of its cycle).
    Turn(&'c Rotation),
    /// A static step: move, settle, dwell.
    Dwell(&'c Step),
}

impl PlanStep<'_> {
    /// The step's label (the rotation's for a turn).
    pub fn label(&self) -> &str {
        match self {
            PlanStep::Turn(r) => &r.label,
            PlanStep::Dwell(s) => &s.label,
        }
    }

    /// Time spent labelled, s: the dwell, or the rotation's revolutions at its rate.
    pub fn labelled_s(&self) -> f64 {
        match self {
            PlanStep::Turn(r) => r.duration_s(),
            PlanStep::Dwell(s) => s.dwell_s,
        }
    }
}

/// The steps of one cycle: a carousel's rotation first, then the static steps (numbered from 0
/// in this order in the journal's events and the [`ResumePoint`]).
pub fn plan(cyclogram: &Cyclogram) -> Vec<PlanStep<'_>> {
    cyclogram
        .rotation()
        .map(PlanStep::Turn)
        .into_iter()
        .chain(cyclogram.steps().iter().map(PlanStep::Dwell))
        .collect()
}

/// A tracked table starts its turn at least this far, degrees, before the rotation's start
/// beyond its spin-up, and turns this far beyond the revolutions: room for two readings at the
/// rate before the first turning row (more when its readings are further apart: three reading
/// periods at the rate).
pub const TRACK_LEAD_DEG: f64 = 30.0;

/// A sample as the runner hands it on.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledSample<'a> {
    /// Journal time, s.
    pub time_s: f64,
    /// Rate, °/h.
    pub rate_dph: f64,
    /// The dwell's label, `None` while moving or settling.
    pub label: Option<&'a str>,
    /// Cycle from 1.
    pub cycle: u32,
    /// Step from 0.
    pub step: usize,
    /// The table's last reading.
    pub pose: Option<Pose>,
    /// Run identifier.
    pub run: &'a str,
    /// Temperature, °C.
    pub temperature_c: Option<f64>,
}

/// Where labelled samples go (the measurement session of `gyrocompass run`, a collector in
/// tests). Every sample the runner journals is handed on in the same order, labelled as its row
/// was written; a dwell's rows stay labelled unless [`SampleSink::dwell_abandoned`] says they
/// were unlabelled.
pub trait SampleSink {
    /// One sample, in time order.
    fn sample(&mut self, sample: &LabelledSample<'_>);
    /// The dwell of (`cycle`, `step`) was abandoned (gyro lost, stop request) and its rows
    /// unlabelled in the journal: forget its samples as a dwell.
    fn dwell_abandoned(&mut self, _cycle: u32, _step: usize) {}
    /// The dwell of (`cycle`, `step`) has all its samples (its last one was the previous
    /// [`SampleSink::sample`]); its rows stay labelled.
    fn dwell_completed(&mut self, _cycle: u32, _step: usize) {}
    /// A cycle's steps are complete.
    fn cycle_complete(&mut self, _cycle: u32) {}
    /// Events the sink wants journalled (e.g. a cycle's result), taken after each batch of
    /// samples and after each cycle.
    fn drain_events(&mut self, _out: &mut Vec<Event>) {}
}

/// Options of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Cycles to run (`None`: until stopped).
    pub cycles: Option<u32>,
    /// Settling after the table is in position, s.
    pub settle_s: f64,
    /// Longest a move may take, s.
    pub move_timeout_s: f64,
    /// The `run` column.
    pub run: String,
    /// Where to start (a resume point), or the beginning.
    pub resume: Option<ResumePoint>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            cycles: Some(1),
            settle_s: 0.0,
            move_timeout_s: 120.0,
            run: "1".to_string(),
            resume: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// Cycles completed.
    pub cycles_completed: u32,
    /// Samples journalled.
    pub samples: u64,
    /// Dwells abandoned.
    pub dwells_abandoned: u32,
    /// Gyro reconnections.
    pub reconnections: u32,
    /// Dropped frames/samples (bad CRC, lost, bad lines, invalid).
    pub dropped: u64,
    /// Ended by a stop request.
    pub stopped: bool,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The table failed; it was stopped.
    #[error("table {table}: {message}")]
    Table {
        /// The table's name.
        table: String,
        /// The error kind.
        kind: ErrorKind,
        /// The driver's message.
        message: String,
    },
    /// The journal could not be written.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// Registers SIGINT and SIGTERM to set `flag` (the runner checks it between samples).
///
/// # Errors
/// The handlers could not be installed.
pub fn install_stop_handler(flag: &Arc<AtomicBool>) -> std::io::Result<()> {
    signal_hook::flag::register(signal_hook::consts::SIGINT, flag.clone())?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, flag.clone())?;
    Ok(())
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Moving { since_s: f64 },
    Settling { until_s: f64 },
    Dwell { samples: u64 },
    Done,
}

/// The phases of a rotation step.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TurnPhase {
    /// Moving to the start angle, then to the turn's first angle (`back` true).
    Approach { back: bool, since_s: f64 },
    /// Turning, not yet labelled.
    SpinUp { since_s: f64 },
    /// Turning, labelled: samples so far, and their turns.
    Turning {
        samples: u64,
        since_s: f64,
        turns: Option<TurnCount>,
    },
    /// Turning or stopping after the labelled rows (or an abandoned rotation, `repeat`).
    Stopping { since_s: f64, repeat: bool },
}

/// The whole turns of a block of turning rows as the pipeline's carousel tracker counts them from
/// their written (wrapped) angles: unwrapped by the shortest step, a turn closed at the row that
/// reaches 360° less half a step from the turn's start (that row begins the next turn), the last
/// turn whole at the block's end when its rows cover 360° with the last step, less half a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnCount {
    sign: f64,
    first_deg: f64,
    last_deg: f64,
    last_wrapped_deg: f64,
    step_deg: f64,
}

impl TurnCount {
    /// The block's first row at `wrapped_deg`, turning in the direction of `sign`.
    pub fn new(wrapped_deg: f64, sign: f64) -> Self {
        Self {
            sign,
            first_deg: wrapped_deg,
            last_deg: wrapped_deg,
            last_wrapped_deg: wrapped_deg,
            step_deg: 0.0,
        }
    }

    /// The next row.
    pub fn push(&mut self, wrapped_deg: f64) {
        let step = wrap_180_deg(wrapped_deg - self.last_wrapped_deg);
        self.last_deg += step;
        self.last_wrapped_deg = wrapped_deg;
        self.step_deg = step.abs();
    }

    /// True when the block, ending at the last row, is `revolutions` whole turns.
    pub fn whole(&self, revolutions: u32) -> bool {
        let last_turn = (self.last_deg - self.first_deg) * self.sign
            - 360.0 * f64::from(revolutions.max(1) - 1);
        self.step_deg > 0.0 && last_turn + 1.5 * self.step_deg >= 360.0 * (1.0 - 1e-9)
    }
}

/// The `dwell_started` event (a rotation's turning rows alike).
fn dwell_started(time_s: f64, cycle: u32, step: usize, label: &str, raw_offset: u64) -> Event {
    Event::DwellStarted {
        time_s,
        cycle,
        step,
        label: label.to_string(),
        raw_offset,
    }
}

/// The `dwell_ended` event.
fn dwell_ended(time_s: f64, cycle: u32, step: usize, label: &str, samples: u64) -> Event {
    Event::DwellEnded {
        time_s,
        cycle,
        step,
        label: label.to_string(),
        samples,
    }
}

/// How a step ended.
enum StepEnd {
    Next,
    Repeat,
    Stopped,
}

/// Journal time: the gyro's clock time shifted so the first row is at `base`.
struct TimeBase {
    offset: Option<f64>,
    base: f64,
}

impl TimeBase {
    fn journal_s(&mut self, clock_s: f64) -> f64 {
        clock_s + *self.offset.get_or_insert(self.base - clock_s)
    }
}

/// The state a run carries from step to step.
struct RunState {
    summary: RunSummary,
    time: TimeBase,
    pose: Option<Pose>,
    last_table_poll: f64,
    /// Longest clock time seen between two fresh readings of the table while it moved.
    reading_period_s: f64,
    last_fresh_s: Option<f64>,
}

/// The runner's state and collaborators.
pub struct Runner<'a, T: Table, G: GyroSource, K: SampleSink> {
    /// The table.
    pub table: &'a mut T,
    /// The gyro.
    pub gyro: &'a mut G,
    /// The sink.
    pub sink: &'a mut K,
    /// The journal.
    pub journal: &'a mut Journal,
    /// The clock shared with the devices.
    pub clock: Arc<dyn Clock>,
    /// Set to stop.
    pub stop: Arc<AtomicBool>,
}

impl<T: Table, G: GyroSource, K: SampleSink> Runner<'_, T, G, K> {
    fn journal_sink_events(&mut self) -> Result<(), JournalError> {
        let mut events = Vec::new();
        self.sink.drain_events(&mut events);
        for e in &events {
            self.journal.event(e)?;
        }
        Ok(())
    }

    fn table_error(&mut self, e: &T::Error, now: f64) -> RunError {
        let _ = self.table.stop();
        let kind = e.kind();
        let message = e.to_string();
        let _ = self.journal.event(&Event::TableError {
            time_s: now,
            kind,
            message: message.clone(),
        });
        let _ = self.journal.sync();
        RunError::Table {
            table: self.table.name().to_string(),
            kind,
            message,
        }
    }

    /// Starts a move of the table to (`azimuth_deg`, `elevation_deg`) for step `step` and
    /// journals it.
    fn start_move(
        &mut self,
        cycle: u32,
        step: usize,
        label: &str,
        azimuth_deg: f64,
        elevation_deg: f64,
    ) -> Result<(), RunError> {
        let now = self.clock.now_s();
        if let Err(e) = self.table.move_to(azimuth_deg, elevation_deg) {
            return Err(self.table_error(&e, now));
        }
        self.journal.event(&Event::MoveStarted {
            time_s: now,
            cycle,
            step,
            label: label.to_string(),
            azimuth_deg,
            elevation_deg,
        })?;
        Ok(())
    }

    /// Unlabels the dwell (or rotation) of (`cycle`, `step`) that started at `dwell_offset`.
    fn abandon(
        &mut self,
        cycle: u32,
        step: usize,
        label: &str,
        dwell_offset: u64,
        reason: String,
    ) -> Result<(), RunError> {
        self.journal.unlabel_from(dwell_offset)?;
        self.journal.event(&Event::DwellAbandoned {
            time_s: self.clock.now_s(),
            cycle,
            step,
            label: label.to_string(),
            reason,
        })?;
        self.sink.dwell_abandoned(cycle, step);
        Ok(())
    }

    /// The stop request: the table stopped, a labelled run in progress (`open`: its label and
    /// offset) abandoned, `stopped` journalled.
    fn stop_now(
        &mut self,
        st: &mut RunState,
        cycle: u32,
        step: usize,
        open: Option<(&str, u64)>,
    ) -> Result<(), RunError> {
        let _ = self.table.stop();
        if let Some((label, offset)) = open {
            self.abandon(cycle, step, label, offset, "stop request".into())?;
        }
        self.journal_sink_events()?;
        self.journal.event(&Event::Stopped {
            time_s: self.clock.now_s(),
        })?;
        self.journal.sync()?;
        st.summary.stopped = true;
        Ok(())
    }

    /// Journals one sample's row and hands it to the sink.
    #[allow(clippy::too_many_arguments)]
    fn row(
        &mut self,
        st: &mut RunState,
        time_s: f64,
        smp: &Sample,
        label: Option<&str>,
        pose: Option<Pose>,
        cycle: u32,
        step: usize,
        run: &str,
    ) -> Result<(), RunError> {
        self.journal.row(&Row {
            time_s,
            rate_dph: smp.rate_dph,
            position: label,
            table_azimuth_deg: pose.map(|p| p.azimuth_deg),
            table_elevation_deg: pose.map(|p| p.elevation_deg),
            run,
            temperature_c: smp.temperature_c,
        })?;
        st.summary.samples += 1;
        self.sink.sample(&LabelledSample {
            time_s,
            rate_dph: smp.rate_dph,
            label,
            cycle,
            step,
            pose,
            run,
            temperature_c: smp.temperature_c,
        });
        Ok(())
    }

    /// Polls the gyro: its valid samples (`Ok`) and losses (`Err`, the reason), in order; the
    /// other events are journalled and counted.
    fn poll_gyro(
        &mut self,
        st: &mut RunState,
        events: &mut Vec<SourceEvent>,
    ) -> Result<Vec<Result<Sample, String>>, RunError> {
        events.clear();
        self.gyro
            .poll(0.5 * self.gyro.interval_s().min(0.1), events);
        let mut out = Vec::with_capacity(events.len());
        for ev in events.drain(..) {
            if let Some(item) = self.source_event(st, ev)? {
                out.push(item);
            }
        }
        Ok(out)
    }

    /// Journals a source event other than a valid sample.
    fn source_event(
        &mut self,
        st: &mut RunState,
        ev: SourceEvent,
    ) -> Result<Option<Result<Sample, String>>, RunError> {
        match ev {
            SourceEvent::Sample(smp) if smp.valid => return Ok(Some(Ok(smp))),
            SourceEvent::Sample(smp) => {
                st.summary.dropped += 1;
                self.journal.event(&Event::Dropped {
                    time_s: smp.time_s,
                    reason: "invalid".into(),
                    count: 1,
                })?;
            }
            SourceEvent::Dropped { reason, count } => {
                st.summary.dropped += u64::from(count);
                self.journal.event(&Event::Dropped {
                    time_s: self.clock.now_s(),
                    reason: reason.into(),
                    count,
                })?;
            }
            SourceEvent::Lost { reason } => {
                self.journal.event(&Event::GyroLost {
                    time_s: self.clock.now_s(),
                    reason: reason.clone(),
                })?;
                return Ok(Some(Err(reason)));
            }
            SourceEvent::Reconnected { attempts } => {
                st.summary.reconnections += 1;
                self.journal.event(&Event::GyroReconnected {
                    time_s: self.clock.now_s(),
                    attempts,
                })?;
            }
        }
        Ok(None)
    }

    /// Polls the table (at most every 0.05 s of clock time); records the reading period.
    fn poll_table(
        &mut self,
        st: &mut RunState,
        now: f64,
    ) -> Result<Option<crate::table::Status>, RunError> {
        if now - st.last_table_poll < 0.05 {
            return Ok(None);
        }
        st.last_table_poll = now;
        match self.table.poll() {
            Ok(status) => {
                if status.fresh && !status.in_position {
                    if let Some(last) = st.last_fresh_s {
                        st.reading_period_s = st.reading_period_s.max(now - last);
                    }
                    st.last_fresh_s = Some(now);
                } else if status.in_position {
                    st.last_fresh_s = None;
                }
                st.pose = status.pose.or(st.pose);
                Ok(Some(status))
            }
            Err(e) => Err(self.table_error(&e, now)),
        }
    }

    /// Runs the cyclogram.
    ///
    /// # Errors
    /// [`RunError`]: a table failure (after stopping the table) or a journal failure.
    pub fn run(
        &mut self,
        cyclogram: &Cyclogram,
        options: &RunOptions,
    ) -> Result<RunSummary, RunError> {
        let interval = self.gyro.interval_s();
        let (mut cycle, mut step) = options.resume.map_or((1, 0), |r| (r.cycle, r.step));
        // Journal time: continue after the last row of a resumed journal, else start at 0.5 Δ.
        let base = options
            .resume
            .and_then(|r| r.last_time_s)
            .map_or(0.5 * interval, |t| t + interval);
        let mut st = RunState {
            summary: RunSummary::default(),
            time: TimeBase { offset: None, base },
            pose: None,
            last_table_poll: f64::NEG_INFINITY,
            reading_period_s: 0.0,
            last_fresh_s: None,
        };
        let steps = plan(cyclogram);
        'cycles: while options.cycles.is_none_or(|n| cycle <= n) {
            while step < steps.len() {
                let end = match steps[step] {
                    PlanStep::Dwell(s) => {
                        self.dwell_step(&mut st, cyclogram, s, cycle, step, options)?
                    }
                    PlanStep::Turn(r) => self.turn_step(&mut st, r, cycle, step, options)?,
                };
                match end {
                    StepEnd::Next => step += 1,
                    // After an abandoned dwell the same step is measured again.
                    StepEnd::Repeat => {}
                    StepEnd::Stopped => return Ok(st.summary),
                }
            }
            self.journal.event(&Event::CycleEnded {
                time_s: self.clock.now_s(),
                cycle,
            })?;
            self.sink.cycle_complete(cycle);
            self.journal_sink_events()?;
            st.summary.cycles_completed += 1;
            cycle += 1;
            step = 0;
            if self.stop.load(Ordering::Relaxed) {
                break 'cycles;
            }
        }
        self.journal.event(&Event::Finished {
            time_s: self.clock.now_s(),
        })?;
        self.journal.sync()?;
        Ok(st.summary)
    }

    /// A static step: move, in position, settle, dwell.
    fn dwell_step(
        &mut self,
        st: &mut RunState,
        cyclogram: &Cyclogram,
        s: &Step,
        cycle: u32,
        step: usize,
        options: &RunOptions,
    ) -> Result<StepEnd, RunError> {
        let interval = self.gyro.interval_s();
        let target = cyclogram.positions()[s.position].clone();
        let label = s.label.clone();
        let dwell_n = ((s.dwell_s / interval).round() as u64).max(1);
        let now = self.clock.now_s();
        self.start_move(cycle, step, &label, target.theta_deg, target.elevation_deg)?;
        let mut phase = Phase::Moving { since_s: now };
        let mut outside_rows = 0u64;
        let mut dwell_offset = 0u64;
        let mut events = Vec::new();
        loop {
            if self.stop.load(Ordering::Relaxed) {
                let open =
                    matches!(phase, Phase::Dwell { .. }).then_some((label.as_str(), dwell_offset));
                self.stop_now(st, cycle, step, open)?;
                return Ok(StepEnd::Stopped);
            }
            let now = self.clock.now_s();
            // Table: poll while moving (GRBL limits its own query rate).
            if let Phase::Moving { since_s } = phase {
                if let Some(status) = self.poll_table(st, now)? {
                    if status.in_position {
                        self.journal.event(&Event::InPosition {
                            time_s: now,
                            cycle,
                            step,
                        })?;
                        st.pose = status
                            .pose
                            .or(Some(Pose::new(target.theta_deg, target.elevation_deg)));
                        phase = Phase::Settling {
                            until_s: now + options.settle_s,
                        };
                    } else if now - since_s > options.move_timeout_s {
                        let e = self.table.timeout_error(now - since_s);
                        return Err(self.table_error(&e, now));
                    }
                }
            }
            if let Phase::Settling { until_s } = phase {
                // At least one row outside the dwell first: the log contract has no
                // other boundary between two dwells at the same position (U1″ of one
                // cycle and U1 of the next, a move of zero size).
                if now >= until_s && outside_rows > 0 {
                    dwell_offset = self.journal.raw_offset();
                    phase = Phase::Dwell { samples: 0 };
                }
            }
            let mut repeat = false;
            for item in self.poll_gyro(st, &mut events)? {
                let smp = match item {
                    Ok(smp) => smp,
                    Err(reason) => {
                        if let Phase::Dwell { .. } = phase {
                            self.abandon(cycle, step, &label, dwell_offset, reason)?;
                            st.summary.dwells_abandoned += 1;
                            repeat = true;
                        }
                        continue;
                    }
                };
                let time_s = st.time.journal_s(smp.time_s);
                let in_dwell = matches!(phase, Phase::Dwell { .. });
                if let Phase::Dwell { samples: 0 } = phase {
                    self.journal.event(&dwell_started(
                        time_s,
                        cycle,
                        step,
                        &label,
                        dwell_offset,
                    ))?;
                }
                let lab = in_dwell.then_some(label.as_str());
                if !in_dwell {
                    outside_rows += 1;
                }
                let pose = st.pose;
                self.row(st, time_s, &smp, lab, pose, cycle, step, &options.run)?;
                let ended = match &mut phase {
                    Phase::Dwell { samples } => {
                        *samples += 1;
                        (*samples >= dwell_n).then_some(*samples)
                    }
                    _ => None,
                };
                if let Some(samples) = ended {
                    self.journal
                        .event(&dwell_ended(time_s, cycle, step, &label, samples))?;
                    phase = Phase::Done;
                    self.sink.dwell_completed(cycle, step);
                }
            }
            self.journal_sink_events()?;
            if repeat {
                return Ok(StepEnd::Repeat);
            }
            if matches!(phase, Phase::Done) {
                return Ok(StepEnd::Next);
            }
            self.journal.tick()?;
        }
    }

    /// A carousel's rotation step (module documentation).
    fn turn_step(
        &mut self,
        st: &mut RunState,
        rotation: &Rotation,
        cycle: u32,
        step: usize,
        options: &RunOptions,
    ) -> Result<StepEnd, RunError> {
        let interval = self.gyro.interval_s();
        let label = rotation.label.clone();
        let rate = rotation.rate_dps;
        let dir = rate.signum();
        let n = ((rotation.duration_s() / interval).round() as u64).max(1);
        let now = self.clock.now_s();
        let ramp = match self.table.ramp_deg(rate) {
            Ok(r) => r,
            Err(e) => return Err(self.table_error(&e, now)),
        };
        let exact = self.table.azimuth_at(now).is_some();
        let start = rotation.start_deg;
        self.start_move(cycle, step, &label, start, 0.0)?;
        let mut phase = TurnPhase::Approach {
            back: false,
            since_s: now,
        };
        // The turn's first angle and the angle past which readings are at the rate.
        let mut first_deg = start;
        let mut at_rate_deg = start;
        let mut track = AzimuthTrack::default();
        let mut outside_rows = 0u64;
        let mut dwell_offset = 0u64;
        let mut turn_timeout_s = f64::INFINITY;
        let past = |a: f64, b: f64| dir * (a - b) >= 0.0;
        let mut events = Vec::new();
        loop {
            if self.stop.load(Ordering::Relaxed) {
                let open = matches!(phase, TurnPhase::Turning { .. })
                    .then_some((label.as_str(), dwell_offset));
                self.stop_now(st, cycle, step, open)?;
                return Ok(StepEnd::Stopped);
            }
            let now = self.clock.now_s();
            let t0 = self.clock.now_s();
            if let Some(status) = self.poll_table(st, now)? {
                let t1 = self.clock.now_s();
                let turning = matches!(
                    phase,
                    TurnPhase::SpinUp { .. }
                        | TurnPhase::Turning { .. }
                        | TurnPhase::Stopping { .. }
                );
                // Readings at the rate only (past the spin-up, before the stop).
                if turning && status.fresh && !status.in_position {
                    if let Some(p) = status.pose {
                        if past(p.azimuth_deg, at_rate_deg)
                            && p.azimuth_deg != at_rate_deg
                            && !matches!(phase, TurnPhase::Stopping { .. })
                        {
                            track.push(0.5 * (t0 + t1), p.azimuth_deg);
                        }
                    }
                }
                match phase {
                    TurnPhase::Approach { back, .. } if status.in_position => {
                        self.journal.event(&Event::InPosition {
                            time_s: now,
                            cycle,
                            step,
                        })?;
                        if back {
                            // The turn: through the revolutions and a margin of two samples
                            // (where the first labelled sample falls), and for a tracked
                            // table the lead again, to the table's stop beyond.
                            let margin = 2.0 * rate.abs() * interval
                                + if exact { 0.0 } else { self.lead_deg(st, rate) };
                            let to = start
                                + dir * (360.0 * f64::from(rotation.revolutions) + margin + ramp);
                            if let Err(e) = self.table.turn_to(to, rate) {
                                return Err(self.table_error(&e, now));
                            }
                            turn_timeout_s =
                                2.0 * (to - first_deg).abs() / rate.abs() + options.move_timeout_s;
                            track.clear();
                            phase = TurnPhase::SpinUp { since_s: now };
                        } else {
                            let lead = if exact { 0.0 } else { self.lead_deg(st, rate) };
                            first_deg = start - dir * (ramp + lead);
                            at_rate_deg = first_deg + dir * ramp;
                            self.start_move(cycle, step, &label, first_deg, 0.0)?;
                            phase = TurnPhase::Approach {
                                back: true,
                                since_s: now,
                            };
                        }
                    }
                    TurnPhase::Approach { since_s, .. } => {
                        if now - since_s > options.move_timeout_s {
                            let e = self.table.timeout_error(now - since_s);
                            return Err(self.table_error(&e, now));
                        }
                    }
                    TurnPhase::Stopping { repeat, .. } if status.in_position => {
                        self.journal.event(&Event::InPosition {
                            time_s: now,
                            cycle,
                            step,
                        })?;
                        return Ok(if repeat {
                            StepEnd::Repeat
                        } else {
                            StepEnd::Next
                        });
                    }
                    TurnPhase::Turning { .. } if status.in_position => {
                        // The table stopped before the revolutions were labelled.
                        let e = self.table.timeout_error(now - self.turn_since(phase));
                        self.abandon(
                            cycle,
                            step,
                            &label,
                            dwell_offset,
                            "the table stopped before the end of the rotation".into(),
                        )?;
                        return Err(self.table_error(&e, now));
                    }
                    TurnPhase::SpinUp { since_s }
                    | TurnPhase::Turning { since_s, .. }
                    | TurnPhase::Stopping { since_s, .. } => {
                        if now - since_s > turn_timeout_s {
                            let e = self.table.timeout_error(now - since_s);
                            return Err(self.table_error(&e, now));
                        }
                    }
                }
            }
            let mut lost_now = None;
            for item in self.poll_gyro(st, &mut events)? {
                let smp = match item {
                    Ok(smp) => smp,
                    Err(reason) => {
                        lost_now = Some(reason);
                        continue;
                    }
                };
                let time_s = st.time.journal_s(smp.time_s);
                // The angle at the sample's time, and at the start of its interval.
                let angle = |t: f64| self.table.azimuth_at(t).or_else(|| track.at(t));
                let turning = !matches!(phase, TurnPhase::Approach { .. });
                let mut pose = st.pose;
                if turning {
                    if let Some(a) = angle(smp.time_s) {
                        pose = Some(Pose::new(
                            wrap_360_deg(a),
                            st.pose.map_or(0.0, |p| p.elevation_deg),
                        ));
                    }
                }
                if let TurnPhase::SpinUp { since_s } = phase {
                    let track_ready = exact || track.readings() >= 2;
                    let starts = angle(smp.time_s - 0.5 * interval).is_some_and(|a| past(a, start));
                    if track_ready && starts && outside_rows > 0 && lost_now.is_none() {
                        dwell_offset = self.journal.raw_offset();
                        self.journal.event(&dwell_started(
                            time_s,
                            cycle,
                            step,
                            &label,
                            dwell_offset,
                        ))?;
                        phase = TurnPhase::Turning {
                            samples: 0,
                            since_s,
                            turns: None,
                        };
                    }
                }
                let lab = matches!(phase, TurnPhase::Turning { .. }).then_some(label.as_str());
                if lab.is_none() {
                    outside_rows += 1;
                }
                self.row(st, time_s, &smp, lab, pose, cycle, step, &options.run)?;
                if let TurnPhase::Turning {
                    samples,
                    since_s,
                    turns,
                } = &mut phase
                {
                    *samples += 1;
                    // The revolutions as the session will count them from the written angles
                    // (a tracked angle's steps are not all equal); by count without an angle.
                    let done = match (pose, turns.as_mut()) {
                        (Some(p), Some(t)) => {
                            t.push(p.azimuth_deg);
                            t.whole(rotation.revolutions)
                        }
                        (Some(p), None) => {
                            *turns = Some(TurnCount::new(p.azimuth_deg, dir));
                            false
                        }
                        (None, _) => *samples >= n,
                    };
                    if done {
                        self.journal
                            .event(&dwell_ended(time_s, cycle, step, &label, *samples))?;
                        self.sink.dwell_completed(cycle, step);
                        phase = TurnPhase::Stopping {
                            since_s: *since_s,
                            repeat: false,
                        };
                    }
                }
            }
            if let Some(reason) = lost_now {
                match phase {
                    TurnPhase::Turning { since_s, .. } => {
                        self.abandon(cycle, step, &label, dwell_offset, reason)?;
                        st.summary.dwells_abandoned += 1;
                        // Let the turn end, then measure the rotation again.
                        phase = TurnPhase::Stopping {
                            since_s,
                            repeat: true,
                        };
                    }
                    TurnPhase::SpinUp { since_s } => {
                        phase = TurnPhase::Stopping {
                            since_s,
                            repeat: true,
                        };
                    }
                    _ => {}
                }
            }
            self.journal_sink_events()?;
            self.journal.tick()?;
        }
    }

    /// The lead of a tracked table's turn, degrees: [`TRACK_LEAD_DEG`], or three reading
    /// periods at the rate when the readings come further apart.
    fn lead_deg(&self, st: &RunState, rate_dps: f64) -> f64 {
        TRACK_LEAD_DEG.max(3.0 * rate_dps.abs() * st.reading_period_s)
    }

    fn turn_since(&self, phase: TurnPhase) -> f64 {
        match phase {
            TurnPhase::Approach { since_s, .. }
            | TurnPhase::SpinUp { since_s }
            | TurnPhase::Turning { since_s, .. }
            | TurnPhase::Stopping { since_s, .. } => since_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_are_counted_as_the_carousel_tracker_counts_them() {
        // 6° a row from 3°: 60 rows are one turn (the 60th at 357°, 354° from the first plus
        // one step: 360° with the last step), 120 rows two.
        let mut t = TurnCount::new(3.0, 1.0);
        let mut rows = 1;
        while !t.whole(2) {
            t.push(wrap_360_deg(3.0 + 6.0 * f64::from(rows)));
            rows += 1;
            assert!(rows < 200);
        }
        assert_eq!(rows, 120);
        // Backwards by 5.99° a row: the k-th row is whole when 5.99 (k − 1) + 1.5·5.99 ≥ 360,
        // k = 60 (at −353.41°, 359.4° with the last step; short of 357° where a turn closes).
        let mut t = TurnCount::new(0.0, -1.0);
        let mut rows = 1;
        while !t.whole(1) {
            t.push(wrap_360_deg(-5.99 * f64::from(rows)));
            rows += 1;
        }
        assert_eq!(rows, 60);
    }
}
