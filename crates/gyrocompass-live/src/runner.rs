//! The runner: drives a [`Table`] through a cyclogram's steps (move, in position, settle,
//! dwell), consumes the gyro's samples, labels them (the step's label in a dwell, none while
//! moving or settling), journals every one, and hands each to a [`SampleSink`] (the measurement
//! session implements it). Faults:
//! - gyro lost (EOF, I/O error, stall): the dwell in progress is abandoned, its rows unlabelled,
//!   the source reopens with back-off, and the step is repeated;
//! - table error or timeout: the table is stopped, the error journalled, [`RunError::Table`];
//! - stop request (the flag [`install_stop_handler`] sets on SIGINT/SIGTERM): the table is
//!   stopped, the journal synced, and the run returns with `stopped = true`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use gyrocompass_pipeline::Cyclogram;

use crate::clock::Clock;
use crate::gyro::source::{GyroSource, SourceEvent};
use crate::journal::{Event, Journal, JournalError, ResumePoint, Row};
use crate::table::{Error as _, ErrorKind, Pose, Table};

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

    /// Runs the cyclogram.
    ///
    /// # Errors
    /// [`RunError`]: a table failure (after stopping the table) or a journal failure.
    pub fn run(
        &mut self,
        cyclogram: &Cyclogram,
        options: &RunOptions,
    ) -> Result<RunSummary, RunError> {
        let mut summary = RunSummary::default();
        let interval = self.gyro.interval_s();
        let (mut cycle, mut step) = options.resume.map_or((1, 0), |r| (r.cycle, r.step));
        // Journal time: continue after the last row of a resumed journal, else start at 0.5 Δ.
        let mut offset: Option<f64> = None;
        let base = options
            .resume
            .and_then(|r| r.last_time_s)
            .map_or(0.5 * interval, |t| t + interval);
        let mut pose: Option<Pose> = None;
        let mut events = Vec::new();
        let mut last_table_poll = f64::NEG_INFINITY;
        let mut dwell_offset = 0u64;
        'cycles: while options.cycles.is_none_or(|n| cycle <= n) {
            while step < cyclogram.steps().len() {
                let s = &cyclogram.steps()[step];
                let target = cyclogram.positions()[s.position].clone();
                let label = s.label.clone();
                let dwell_n = ((s.dwell_s / interval).round() as u64).max(1);
                let now = self.clock.now_s();
                if let Err(e) = self.table.move_to(target.theta_deg, target.elevation_deg) {
                    return Err(self.table_error(&e, now));
                }
                self.journal.event(&Event::MoveStarted {
                    time_s: now,
                    cycle,
                    step,
                    label: label.clone(),
                    azimuth_deg: target.theta_deg,
                    elevation_deg: target.elevation_deg,
                })?;
                let mut phase = Phase::Moving { since_s: now };
                let mut outside_rows = 0u64;
                let mut repeat = false;
                loop {
                    if self.stop.load(Ordering::Relaxed) {
                        let _ = self.table.stop();
                        if let Phase::Dwell { .. } = phase {
                            self.journal.unlabel_from(dwell_offset)?;
                            self.journal.event(&Event::DwellAbandoned {
                                time_s: self.clock.now_s(),
                                cycle,
                                step,
                                label: label.clone(),
                                reason: "stop request".into(),
                            })?;
                            self.sink.dwell_abandoned(cycle, step);
                        }
                        self.journal_sink_events()?;
                        self.journal.event(&Event::Stopped {
                            time_s: self.clock.now_s(),
                        })?;
                        self.journal.sync()?;
                        summary.stopped = true;
                        return Ok(summary);
                    }
                    let now = self.clock.now_s();
                    // Table: poll while moving (GRBL limits its own query rate).
                    if let Phase::Moving { since_s } = phase {
                        if now - last_table_poll >= 0.05 {
                            last_table_poll = now;
                            match self.table.poll() {
                                Ok(st) => {
                                    pose = st.pose.or(pose);
                                    if st.in_position {
                                        self.journal.event(&Event::InPosition {
                                            time_s: now,
                                            cycle,
                                            step,
                                        })?;
                                        pose = st.pose.or(Some(Pose::new(
                                            target.theta_deg,
                                            target.elevation_deg,
                                        )));
                                        phase = Phase::Settling {
                                            until_s: now + options.settle_s,
                                        };
                                    } else if now - since_s > options.move_timeout_s {
                                        let e = self.table.timeout_error(now - since_s);
                                        return Err(self.table_error(&e, now));
                                    }
                                }
                                Err(e) => return Err(self.table_error(&e, now)),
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
                    events.clear();
                    self.gyro.poll(0.5 * interval.min(0.1), &mut events);
                    for ev in events.drain(..) {
                        match ev {
                            SourceEvent::Sample(smp) => {
                                if !smp.valid {
                                    summary.dropped += 1;
                                    self.journal.event(&Event::Dropped {
                                        time_s: smp.time_s,
                                        reason: "invalid".into(),
                                        count: 1,
                                    })?;
                                    continue;
                                }
                                let off = *offset.get_or_insert(base - smp.time_s);
                                let time_s = smp.time_s + off;
                                let in_dwell = matches!(phase, Phase::Dwell { .. });
                                if let Phase::Dwell { samples: 0 } = phase {
                                    self.journal.event(&Event::DwellStarted {
                                        time_s,
                                        cycle,
                                        step,
                                        label: label.clone(),
                                        raw_offset: dwell_offset,
                                    })?;
                                }
                                let lab = in_dwell.then_some(label.as_str());
                                if !in_dwell {
                                    outside_rows += 1;
                                }
                                self.journal.row(&Row {
                                    time_s,
                                    rate_dph: smp.rate_dph,
                                    position: lab,
                                    table_azimuth_deg: pose.map(|p| p.azimuth_deg),
                                    table_elevation_deg: pose.map(|p| p.elevation_deg),
                                    run: &options.run,
                                    temperature_c: smp.temperature_c,
                                })?;
                                summary.samples += 1;
                                self.sink.sample(&LabelledSample {
                                    time_s,
                                    rate_dph: smp.rate_dph,
                                    label: lab,
                                    cycle,
                                    step,
                                    pose,
                                    run: &options.run,
                                    temperature_c: smp.temperature_c,
                                });
                                let ended = match &mut phase {
                                    Phase::Dwell { samples } => {
                                        *samples += 1;
                                        (*samples >= dwell_n).then_some(*samples)
                                    }
                                    _ => None,
                                };
                                if let Some(samples) = ended {
                                    self.journal.event(&Event::DwellEnded {
                                        time_s,
                                        cycle,
                                        step,
                                        label: label.clone(),
                                        samples,
                                    })?;
                                    phase = Phase::Done;
                                    self.sink.dwell_completed(cycle, step);
                                }
                            }
                            SourceEvent::Dropped { reason, count } => {
                                summary.dropped += u64::from(count);
                                self.journal.event(&Event::Dropped {
                                    time_s: self.clock.now_s(),
                                    reason: reason.into(),
                                    count,
                                })?;
                            }
                            SourceEvent::Lost { reason } => {
                                let now = self.clock.now_s();
                                self.journal.event(&Event::GyroLost {
                                    time_s: now,
                                    reason: reason.clone(),
                                })?;
                                if let Phase::Dwell { .. } = phase {
                                    self.journal.unlabel_from(dwell_offset)?;
                                    self.journal.event(&Event::DwellAbandoned {
                                        time_s: now,
                                        cycle,
                                        step,
                                        label: label.clone(),
                                        reason,
                                    })?;
                                    self.sink.dwell_abandoned(cycle, step);
                                    summary.dwells_abandoned += 1;
                                    repeat = true;
                                }
                            }
                            SourceEvent::Reconnected { attempts } => {
                                summary.reconnections += 1;
                                self.journal.event(&Event::GyroReconnected {
                                    time_s: self.clock.now_s(),
                                    attempts,
                                })?;
                            }
                        }
                    }
                    self.journal_sink_events()?;
                    if matches!(phase, Phase::Done) || repeat {
                        break;
                    }
                    self.journal.tick()?;
                }
                // After an abandoned dwell the same step is measured again (move, settle, dwell).
                if !repeat {
                    step += 1;
                }
            }
            self.journal.event(&Event::CycleEnded {
                time_s: self.clock.now_s(),
                cycle,
            })?;
            self.sink.cycle_complete(cycle);
            self.journal_sink_events()?;
            summary.cycles_completed += 1;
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
        Ok(summary)
    }
}
