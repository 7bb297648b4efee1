//! The measurement session of a live run: a [`SampleSink`] that feeds the runner's samples to
//! the same [`Session`] as `gyrocompass process`, so that processing the journal afterwards
//! gives the live results to the last digit.
//!
//! The session is given exactly the rows of `raw.csv`, in order and with the same numbers:
//! - a dwell's samples (a carousel's turning rows alike: the session's carousel tracker takes
//!   them, as `process` does) are held until the dwell completes, then pushed labelled; an abandoned
//!   dwell's samples (gyro lost, stop request) are pushed unlabelled, as the journal rewrote
//!   its rows;
//! - a sample carries the `f64` values that its row parses back to (the journal writes floats
//!   with Rust's shortest round-trip formatting) and the row's line number in `raw.csv` (the
//!   header is line 1), so the dwells' `lines` are those of the file;
//! - on resume, the journal's rows (its interrupted dwell already unlabelled) are replayed
//!   through the session first, read by the same [`LogReader`] as `process`.
//!
//! A cycle closes when the session sees the sample after its last dwell (the label segmenter
//! ends a dwell at the first unlabelled row): the result of a cycle is therefore told one
//! sample after the cycle, during the next move, except the last cycle of a run, whose source
//! is closed at once ([`SessionSink::set_final_cycle`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use gyrocompass_io::log::LogReader;
use gyrocompass_pipeline::cycle::CycleReport;
use gyrocompass_pipeline::dwell::DwellReport;
use gyrocompass_pipeline::pipeline::ProcessReport;
use gyrocompass_pipeline::session::{
    Event as SessionEvent, PositionKind, Session, SourceEnd, SourceInfo,
};
use gyrocompass_pipeline::source::{Sample, SampleSource};
use gyrocompass_pipeline::InputError;

use crate::journal::{write_atomic, Event, JournalError, RESULTS_FILE};
use crate::runner::{LabelledSample, SampleSink};

/// What a live view is told, beside the samples.
pub trait Observer {
    /// A sample as the runner handed it on.
    fn sample(&mut self, _sample: &LabelledSample<'_>) {}
    /// A dwell reduced by the session.
    fn dwell(&mut self, _dwell: &DwellReport) {}
    /// A cycle estimated by the session, with the campaign so far (what `results.json` holds).
    fn cycle(&mut self, _cycle: &CycleReport, _campaign: Option<&ProcessReport>) {}
}

/// An observer that is told nothing.
#[derive(Debug, Default)]
pub struct Quiet;

impl Observer for Quiet {}

/// Why the session sink stopped the run.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// The session refused the data (as `process` would refuse the journal).
    #[error(transparent)]
    Input(#[from] InputError),
    /// `results.json` could not be written.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// The session behind the runner (see the module documentation).
pub struct SessionSink<'a, O: Observer> {
    session: Session<'a>,
    labels: Vec<String>,
    run: usize,
    next_line: u64,
    dwell: Vec<Sample>,
    events: Vec<SessionEvent>,
    journal_events: Vec<Event>,
    results_path: PathBuf,
    last_time_s: f64,
    final_cycle: Option<u32>,
    source_open: bool,
    cycles: usize,
    error: Option<SinkError>,
    stop: Arc<AtomicBool>,
    /// The view.
    pub observer: O,
}

impl<'a, O: Observer> SessionSink<'a, O> {
    /// Opens the session's source on the journal `raw_path` (its header written) and, when
    /// `replay`, pushes the rows already in it. `run` is the journal's `run` column; `stop` is
    /// set when the session refuses the data, so the runner ends (the error is in
    /// [`SessionSink::finish`]). Results go to `results.json` beside `raw_path`.
    ///
    /// # Errors
    /// The journal does not read as a log, or the session refuses its rows.
    pub fn open(
        mut session: Session<'a>,
        raw_path: &Path,
        run: &str,
        replay: bool,
        stop: Arc<AtomicBool>,
        observer: O,
    ) -> Result<Self, SinkError> {
        let options = session.options();
        let labels = options.cyclogram.log_labels();
        let mut reader = LogReader::open(raw_path, &labels, &options.log)?;
        let mut events = Vec::new();
        // The positions are the journal's line numbers, so a message names `raw.csv:line`.
        session.begin_source(
            SourceInfo {
                name: reader.name().to_string(),
                layout: reader.layout().clone(),
                position: PositionKind::Line,
            },
            &mut events,
        )?;
        let mut sink = Self {
            labels,
            run: 0,
            next_line: 2,
            dwell: Vec::new(),
            events,
            journal_events: Vec::new(),
            results_path: raw_path
                .parent()
                .map_or_else(|| PathBuf::from(RESULTS_FILE), |d| d.join(RESULTS_FILE)),
            last_time_s: 0.0,
            final_cycle: None,
            source_open: true,
            cycles: 0,
            error: None,
            stop,
            observer,
            session,
        };
        if replay {
            while let Some(mut sample) = reader.next_sample()? {
                sample.run = sample
                    .run
                    .and_then(|r| reader.runs().get(r))
                    .map(|name| sink.session.name_run(name));
                sink.next_line = sample.line + 1;
                sink.last_time_s = sample.time_s;
                sink.session.push(&sample, &mut sink.events)?;
                sink.handle_events()?;
            }
        }
        sink.run = sink.session.name_run(run);
        Ok(sink)
    }

    /// Closes the source when `cycle` completes (the last cycle of a run of `--cycles N`), so
    /// its result is told at once.
    pub fn set_final_cycle(&mut self, cycle: Option<u32>) {
        self.final_cycle = cycle;
    }

    /// Cycles estimated so far (replayed ones included).
    pub fn cycles(&self) -> usize {
        self.cycles
    }

    /// The campaign so far.
    ///
    /// # Errors
    /// No cycle yet.
    pub fn snapshot(&self) -> Result<ProcessReport, InputError> {
        self.session.snapshot()
    }

    /// Ends the session: a dwell still held is given unlabelled (the runner ended inside it
    /// and unlabelled its rows), the source is closed, and the final report and the events
    /// still to journal are returned; `results.json` is rewritten when there is a cycle.
    ///
    /// # Errors
    /// The error that stopped the run, or the session's (no cycle at all: the report is an
    /// error too, [`gyrocompass_pipeline::InputErrorKind::NoDwells`]).
    pub fn finish(mut self) -> (Result<ProcessReport, SinkError>, Vec<Event>, O) {
        if let Some(e) = self.error.take() {
            return (Err(e), self.journal_events, self.observer);
        }
        let result = self.close().and_then(|()| {
            let report = self.session.finish()?;
            write_atomic(&self.results_path, &report)?;
            Ok(report)
        });
        (result, self.journal_events, self.observer)
    }

    fn close(&mut self) -> Result<(), SinkError> {
        self.push_dwell(false)?;
        if self.source_open {
            self.source_open = false;
            self.session
                .end_source(SourceEnd::default(), &mut self.events)?;
        }
        self.handle_events()
    }

    fn push_dwell(&mut self, labelled: bool) -> Result<(), InputError> {
        for mut s in std::mem::take(&mut self.dwell) {
            if !labelled {
                s.position = None;
            }
            self.session.push(&s, &mut self.events)?;
        }
        Ok(())
    }

    fn handle_events(&mut self) -> Result<(), SinkError> {
        for e in std::mem::take(&mut self.events) {
            match e {
                SessionEvent::DwellReduced(d) => self.observer.dwell(&d),
                SessionEvent::CycleEstimated(c) => {
                    self.cycles += 1;
                    let result = serde_json::to_value(&*c).unwrap_or(serde_json::Value::Null);
                    self.journal_events.push(Event::CycleResult {
                        time_s: self.last_time_s,
                        cycle: u32::try_from(c.index).unwrap_or(u32::MAX),
                        result,
                    });
                    let snapshot = self.session.snapshot().ok();
                    if let Some(s) = &snapshot {
                        write_atomic(&self.results_path, s)?;
                    }
                    self.observer.cycle(&c, snapshot.as_ref());
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn fail(&mut self, e: SinkError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        self.stop.store(true, Ordering::Relaxed);
    }

    fn step<F: FnOnce(&mut Self) -> Result<(), SinkError>>(&mut self, f: F) {
        if self.error.is_some() {
            return;
        }
        let r = f(self).and_then(|()| self.handle_events());
        if let Err(e) = r {
            self.fail(e);
        }
    }
}

impl<O: Observer> SampleSink for SessionSink<'_, O> {
    fn sample(&mut self, s: &LabelledSample<'_>) {
        let sample = Sample {
            line: self.next_line,
            time_s: s.time_s,
            rate_dph: s.rate_dph,
            position: s
                .label
                .and_then(|l| self.labels.iter().position(|x| x == l)),
            table_azimuth_deg: s.pose.map(|p| p.azimuth_deg),
            table_elevation_deg: s.pose.map(|p| p.elevation_deg),
            run: Some(self.run),
            temperature_c: s.temperature_c,
            tilt: None,
        };
        self.next_line += 1;
        self.last_time_s = s.time_s;
        if sample.position.is_some() {
            self.dwell.push(sample);
        } else {
            self.step(|me| {
                // A labelled run never ends without `dwell_completed`/`dwell_abandoned`; if it
                // did, the journal kept its labels.
                me.push_dwell(true)?;
                Ok(me.session.push(&sample, &mut me.events)?)
            });
        }
        // After the session: the dwell and cycle this sample closed are told first.
        self.observer.sample(s);
    }

    fn dwell_completed(&mut self, _cycle: u32, _step: usize) {
        self.step(|me| Ok(me.push_dwell(true)?));
    }

    fn dwell_abandoned(&mut self, _cycle: u32, _step: usize) {
        self.step(|me| Ok(me.push_dwell(false)?));
    }

    fn cycle_complete(&mut self, cycle: u32) {
        if self.final_cycle == Some(cycle) {
            self.step(Self::close);
        }
    }

    fn drain_events(&mut self, out: &mut Vec<Event>) {
        out.append(&mut self.journal_events);
    }
}
