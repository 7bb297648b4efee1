//! The measurement session: pushed samples one at a time, it emits an [`Event`] as each dwell is
//! reduced, each cycle estimated and each series ended, holds the campaign so far
//! ([`Session::snapshot`]) and gives the [`ProcessReport`] at the end ([`Session::finish`]).
//!
//! Every caller drives the same session: the log files of `process` (a reader per file, one
//! source each), the simulator's rows in Monte Carlo, a live instrument. A source is opened with
//! [`Session::begin_source`] and closed with [`Session::end_source`]; within it, a change of the
//! `run` identifier or a gap longer than `--series-gap` starts a new series, the segmenter is
//! chosen from the source's columns, and lenient mode turns rejected dwells into warnings.
//!
//! The hot path ([`Session::push`]) allocates nothing per sample: events go into the caller's
//! vector, which is touched only when a dwell ends. A source that delivers its samples in runs
//! ([`SampleRun`]: the rows of one label between two label changes) goes through
//! [`Session::push_run`]: each run's first sample and any sample that may start a series or end
//! a dwell are pushed one at a time, the rest are appended to the open dwell as slices
//! ([`Segmenter::extend`]): the same events, errors and report.

use std::fmt;

use gyrocompass_core::estimate::least_squares::BiasModel;

use crate::campaign::{
    cycle_outliers, series_and_summary, CampaignStats, CycleOutlier, StatsAccumulator,
};
use crate::carousel::{estimate_group, CarouselTracker, Group};
use crate::cycle::{
    estimate_cycle, CycleAssembler, CycleDwells, CycleReport, EstimateOptions, Estimator,
    PaperRoles,
};
use crate::cyclogram::Cyclogram;
use crate::dwell::{reduce_found, DwellOptions, DwellReport};
use crate::error::{InputError, InputErrorKind};
pub use crate::estimator::CycleEstimator;
use crate::pipeline::{
    make_segmenter, FileReport, InputReport, OptionsEcho, ProcessOptions, ProcessReport,
    SegmentOptions, SegmentationChoice, REJECTED_MESSAGES_KEPT,
};
use crate::segment::{FoundDwell, SegmentationMode, Segmenter};
use crate::source::{LogLayout, LogOptions, Sample, SampleRun, SampleSource, SkipLog, TimeUnit};

/// How the position of a sample ([`Sample::line`]) is counted in a source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PositionKind {
    /// A 1-based line of a file: errors name `file:line:column`.
    #[default]
    Line,
    /// A sequence number of a device's samples: errors name `device:seq`.
    Sequence,
}

/// What is known about a source when it is opened.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceInfo {
    /// The file as given, or the device's name; every message about its samples starts with it.
    pub name: String,
    /// The columns the source has (they choose the segmenter in `--segmentation auto`).
    pub layout: LogLayout,
    /// How its samples' positions are counted.
    pub position: PositionKind,
}

/// Where a sample came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Position {
    /// A line of a file.
    Line(u64),
    /// A device's sequence number.
    Sequence(u64),
}

/// A sample's origin: the source and the position in it (`file:line`, `device:seq`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Source {
    /// The source's name.
    pub name: String,
    /// The position in it.
    pub position: Position,
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Position::Line(n) | Position::Sequence(n) => write!(f, "{}:{n}", self.name),
        }
    }
}

/// What the source's reader counted, given when it is closed.
#[derive(Debug, Clone, Copy, Default)]
pub struct SourceEnd<'a> {
    /// Data rows read, used and skipped (`None`: the samples pushed).
    pub rows: Option<u64>,
    /// Rows skipped in lenient mode.
    pub skipped: Option<&'a SkipLog>,
}

/// A quality warning that is not an error.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Warning {
    /// A dwell rejected in lenient mode (too short, a gap in time), with the error.
    DwellRejected(InputError),
    /// A dwell out of the cyclogram's order, in lenient mode: the message.
    OutOfOrder(String),
    /// A cycle that closed without every step of the cyclogram.
    IncompleteCycle {
        /// Series number, from 1.
        series: usize,
        /// Cycle number within the series, from 1.
        cycle: usize,
        /// The labels of the missing steps.
        missing: Vec<String>,
    },
    /// A whole cycle whose azimuth, latitude, bias or scale is far from the campaign's robust
    /// centre (see [`campaign::cycle_outliers`](crate::campaign::cycle_outliers)).
    CycleOutlier(CycleOutlier),
    /// A carousel's turning rows or dwell that no group could use (less than one whole turn, a
    /// dwell before any rotation): the message names the lines.
    Carousel(String),
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::DwellRejected(e) => write!(f, "{e}"),
            Warning::OutOfOrder(m) => f.write_str(m),
            Warning::IncompleteCycle {
                series,
                cycle,
                missing,
            } => write!(
                f,
                "series {series} cycle {cycle} is incomplete (missing {})",
                missing.join(" ")
            ),
            Warning::CycleOutlier(o) => write!(f, "{o}"),
            Warning::Carousel(m) => f.write_str(m),
        }
    }
}

/// What the session tells as it goes.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// A dwell was reduced (before it is placed in a cycle: `step` is 0).
    DwellReduced(DwellReport),
    /// A cycle was closed and estimated.
    CycleEstimated(Box<CycleReport>),
    /// A series ended (a new run, a gap, the end of a source): its statistics (not told by a
    /// [`Session::dwells_only`] session).
    SeriesEnded(CampaignStats),
    /// A warning.
    Warning(Warning),
}

/// The state of the source being read.
struct Open {
    name: String,
    segmenter: Box<dyn Segmenter>,
    report: FileReport,
    last: Option<(f64, Option<usize>)>,
    pushed: u64,
    /// The shortest time between two samples of this source, s (for the time-unit hint).
    min_interval_s: Option<f64>,
}

/// A measurement session (see the module documentation).
pub struct Session<'a> {
    options: &'a ProcessOptions,
    headline: &'a dyn CycleEstimator,
    cycles_too: bool,
    roles: PaperRoles,
    assembler: CycleAssembler,
    parts: Parts,
    runs: Vec<String>,
    open: Option<Open>,
    found: Vec<FoundDwell>,
    done: Vec<CycleDwells>,
    /// Carousel mode (the cyclogram declares a rotation): the turning rows' grouping.
    carousel: Option<CarouselTracker>,
    groups: Vec<Group>,
    /// The next group's number in its series.
    group_index: usize,
}

impl<'a> Session<'a> {
    /// A new session with the options of `process`.
    pub fn new(options: &'a ProcessOptions) -> Self {
        Self {
            options,
            headline: options.estimate.estimator.value(),
            cycles_too: true,
            roles: PaperRoles::of(&options.cyclogram),
            assembler: CycleAssembler::new(&options.cyclogram, options.log.lenient),
            parts: Parts::default(),
            runs: Vec::new(),
            open: None,
            found: Vec::new(),
            done: Vec::new(),
            carousel: CarouselTracker::new(&options.cyclogram),
            groups: Vec::new(),
            group_index: 1,
        }
    }

    /// The same session with another headline estimator than the registry's value of the
    /// options' estimator (one built from a noise model, GLS, or one of the caller's own).
    pub fn with_estimator(mut self, estimator: &'a dyn CycleEstimator) -> Self {
        self.headline = estimator;
        if let Some(t) = self.carousel.as_mut() {
            t.set_bins(estimator.carousel_bins());
        }
        self
    }

    /// The same session stopping at the reduced dwells: no cycles are assembled or estimated
    /// (for callers that solve the dwells themselves, as Monte Carlo does with every estimator).
    pub fn dwells_only(mut self) -> Self {
        self.cycles_too = false;
        self.carousel = None;
        self
    }

    /// The options.
    pub fn options(&self) -> &'a ProcessOptions {
        self.options
    }

    /// The name of the headline estimator.
    pub fn estimator_name(&self) -> &'static str {
        match (&self.carousel, self.options.estimate.estimator) {
            // A carousel's headline is its least squares (docs/method.md §6.7), or the
            // headline estimator's own solve of the group's bins (GLS).
            (Some(_), _) if self.headline.carousel_bins().is_some() => self.headline.name(),
            (Some(_), Estimator::Lsq(m)) => Estimator::Lsq(m).name(),
            (Some(_), _) => Estimator::Lsq(self.options.estimate.bias_model).name(),
            (None, _) => self.headline.name(),
        }
    }

    /// The origin of a sample of the open source.
    pub fn origin(&self, sample: &Sample, kind: PositionKind) -> Source {
        Source {
            name: self.open.as_ref().map_or(String::new(), |o| o.name.clone()),
            position: match kind {
                PositionKind::Line => Position::Line(sample.line),
                PositionKind::Sequence => Position::Sequence(sample.line),
            },
        }
    }

    /// Names a run identifier for [`Sample::run`] (files do it as they read the `run` column);
    /// returns its index.
    pub fn name_run(&mut self, run: &str) -> usize {
        match self.runs.iter().position(|r| r == run) {
            Some(i) => i,
            None => {
                self.runs.push(run.to_string());
                self.runs.len() - 1
            }
        }
    }

    /// Opens a source: a new series, and the segmenter for its columns. A source still open is
    /// closed first.
    ///
    /// # Errors
    /// A segmentation the columns cannot support ([`InputErrorKind::MissingColumn`]) or invalid
    /// segmenter options.
    pub fn begin_source(
        &mut self,
        info: SourceInfo,
        out: &mut Vec<Event>,
    ) -> Result<(), InputError> {
        if self.open.is_some() {
            self.end_source(SourceEnd::default(), out)?;
        }
        let (segmenter, mode) = match self.carousel.as_mut() {
            Some(tracker) => {
                tracker.begin_source(info.layout.has_position);
                carousel_segmenter(self.options, &info.name)?
            }
            None => make_segmenter(self.options, &info.layout, &info.name)?,
        };
        if !self.parts.modes.contains(&mode) {
            self.parts.modes.push(mode);
        }
        let report = FileReport {
            path: info.name.clone(),
            rows: 0,
            rows_in_dwells: 0,
            rows_outside_dwells: 0,
            rows_turning: self.carousel.as_ref().map(|_| 0),
            rows_settle_cut: 0,
            rows_skipped: 0,
            layout: info.layout,
            segmentation: mode,
            sample_interval_s: None,
            series: Vec::new(),
        };
        self.runs.clear();
        self.open = Some(Open {
            name: info.name,
            segmenter,
            report,
            last: None,
            pushed: 0,
            min_interval_s: None,
        });
        self.new_series(None, out);
        Ok(())
    }

    /// Feeds one sample of the open source, in time order; the events it causes go to `out`.
    ///
    /// # Errors
    /// No open source ([`InputErrorKind::Invalid`]), a segmentation error, a dwell error or a
    /// cycle out of order (not in lenient mode).
    #[inline]
    pub fn push(&mut self, sample: &Sample, out: &mut Vec<Event>) -> Result<(), InputError> {
        let gap_s = self.options.series_gap_h.map(|h| h * 3600.0);
        let Some(open) = self.open.as_mut() else {
            return Err(InputError::file(
                "",
                InputErrorKind::Invalid("a sample was pushed before begin_source".into()),
            ));
        };
        open.pushed += 1;
        match open.last {
            Some((time_s, run)) => {
                let dt = sample.time_s - time_s;
                open.min_interval_s = Some(open.min_interval_s.map_or(dt, |m| m.min(dt)));
                let run_changed = sample.run != run;
                let gap = gap_s.is_some_and(|g| sample.time_s - time_s > g);
                if run_changed || gap {
                    self.end_series(out)?;
                    self.new_series(sample.run, out);
                }
            }
            None if sample.run.is_some() => {
                // Name the first series after its run.
                let src = self.series_source(sample.run);
                if let Some(last) = self.parts.series_sources.last_mut() {
                    *last = src;
                }
            }
            None => {}
        }
        let Some(open) = self.open.as_mut() else {
            return Ok(());
        };
        open.last = Some((sample.time_s, sample.run));
        if let Some(tracker) = self.carousel.as_mut() {
            if tracker.is_turning(sample) {
                if !tracker.in_block() {
                    // A static dwell right before the turns ends here (its segmenter never
                    // sees the turning rows): reduce it now, so that it joins its group.
                    open.segmenter.finish(&mut self.found)?;
                    if !self.found.is_empty() {
                        self.dwells(out)?;
                    }
                }
                let (Some(tracker), Some(open)) = (self.carousel.as_mut(), self.open.as_ref())
                else {
                    return Ok(());
                };
                tracker.push(sample, &open.name, &mut self.groups)?;
                if !self.groups.is_empty() {
                    self.estimate(out);
                }
                return Ok(());
            }
            tracker.end_block(self.options.cyclogram.steps().len(), &mut self.groups);
        }
        let Some(open) = self.open.as_mut() else {
            return Ok(());
        };
        open.segmenter.push(sample, &mut self.found)?;
        if !self.found.is_empty() {
            self.dwells(out)?;
        }
        Ok(())
    }

    /// Feeds a run of samples of the open source ([`SampleRun`]), as [`Session::push`] of each
    /// in turn would: the samples that can change nothing but the open dwell go to the
    /// segmenter as slices ([`Segmenter::extend`]), every other one through `push`.
    ///
    /// # Errors
    /// As [`Session::push`]; `out` then holds the events of the samples before the failing one.
    pub fn push_run(&mut self, run: &SampleRun, out: &mut Vec<Event>) -> Result<(), InputError> {
        let n = run.len();
        let mut i = 0;
        while i < n {
            let before = out.len();
            if let Err(e) = self.push(&run.sample(i), out) {
                out.truncate(before);
                return Err(e);
            }
            i += 1;
            if i < n {
                i += self.extend_open(run, i);
            }
        }
        Ok(())
    }

    /// Hands the samples `from..` of `run` that follow sample `from − 1` (just pushed) without a
    /// series gap to the open segmenter's [`Segmenter::extend`], and counts those it took as
    /// [`Session::push`] would; returns how many. None in carousel mode (each row may turn).
    fn extend_open(&mut self, run: &SampleRun, from: usize) -> usize {
        if self.carousel.is_some() {
            return 0;
        }
        let gap_s = self.options.series_gap_h.map(|h| h * 3600.0);
        let Some(open) = self.open.as_mut() else {
            return 0;
        };
        let times = &run.times_s;
        let to = match gap_s {
            Some(g) => from + crate::steps::steps_within(&times[from - 1..], g),
            None => times.len(),
        };
        let taken = open.segmenter.extend(run, from, to);
        if taken > 0 {
            let last = from + taken - 1;
            let least = crate::steps::least_step_s(&times[from - 1..=last]);
            open.min_interval_s = Some(open.min_interval_s.map_or(least, |m| m.min(least)));
            open.pushed += taken as u64;
            open.last = Some((times[last], run.head.run));
        }
        taken
    }

    /// Closes the open source: what its segmenter holds is reduced, the last cycle estimated and
    /// the series ended. Without an open source it does nothing.
    ///
    /// # Errors
    /// As [`Session::push`].
    pub fn end_source(
        &mut self,
        end: SourceEnd<'_>,
        out: &mut Vec<Event>,
    ) -> Result<(), InputError> {
        if self.open.is_none() {
            return Ok(());
        }
        self.end_series(out)?;
        let Some(open) = self.open.take() else {
            return Ok(());
        };
        let mut report = open.report;
        report.rows = end.rows.unwrap_or(open.pushed);
        if let Some(skipped) = end.skipped {
            report.rows_skipped = skipped.count;
            self.parts.skipped.merge(skipped);
        }
        // As it always was: the segmenter's count (rows of rejected dwells are not added).
        report.rows_outside_dwells = open.segmenter.rows_outside_dwells();
        report.rows_turning = self.carousel.as_ref().map(CarouselTracker::rows);
        self.parts.last_min_interval_s = open.min_interval_s;
        self.parts.files.push(report);
        Ok(())
    }

    /// Reads a whole source through the session: `begin_source`, every sample, `end_source`.
    /// `on_event` is called for each event as it happens.
    ///
    /// # Errors
    /// The source's errors and those of [`Session::push`].
    pub fn read_source(
        &mut self,
        source: &mut dyn SampleSource,
        on_event: &mut dyn FnMut(Event),
    ) -> Result<(), InputError> {
        let result = self.read_source_inner(source, on_event);
        result.map_err(|e| {
            // On every error path the failing source is still open, with its intervals so far.
            let interval_s = self.open.as_ref().and_then(|o| o.min_interval_s);
            time_unit_error_hint(self.options, interval_s, e)
        })
    }

    fn read_source_inner(
        &mut self,
        source: &mut dyn SampleSource,
        on_event: &mut dyn FnMut(Event),
    ) -> Result<(), InputError> {
        let mut events = Vec::new();
        let info = SourceInfo {
            name: source.name().to_string(),
            layout: source.layout().clone(),
            position: PositionKind::Line,
        };
        self.begin_source(info, &mut events)?;
        let mut run = SampleRun::default();
        while source.next_run(&mut run)? {
            if run.head.run.is_some_and(|r| r >= self.runs.len()) {
                self.runs.clear();
                self.runs.extend_from_slice(source.runs());
            }
            let pushed = self.push_run(&run, &mut events);
            if !events.is_empty() {
                events.drain(..).for_each(&mut *on_event);
            }
            pushed?;
        }
        let end = SourceEnd {
            rows: Some(source.rows()),
            skipped: Some(source.skipped()),
        };
        self.end_source(end, &mut events)?;
        events.drain(..).for_each(on_event);
        Ok(())
    }

    /// The cycles estimated so far.
    pub fn cycles(&self) -> &[CycleReport] {
        &self.parts.cycles
    }

    /// The campaign so far, as [`Session::finish`] would give it now (the open source counted
    /// with the samples pushed so far, its last cycle not yet closed).
    ///
    /// # Errors
    /// [`InputErrorKind::NoDwells`] before the first cycle.
    pub fn snapshot(&self) -> Result<ProcessReport, InputError> {
        let mut parts = self.parts.clone();
        if let Some(open) = &self.open {
            let mut r = open.report.clone();
            r.rows = open.pushed;
            r.rows_outside_dwells = open.segmenter.rows_outside_dwells();
            r.rows_turning = self.carousel.as_ref().map(CarouselTracker::rows);
            parts.files.push(r);
        }
        build_report(self.options, self.estimator_name(), self.bin_deg(), parts)
    }

    /// Ends the session (closing a source still open) and gives the report.
    ///
    /// # Errors
    /// [`InputErrorKind::NoDwells`] if no cycle was found, else as [`Session::end_source`].
    pub fn finish(mut self) -> Result<ProcessReport, InputError> {
        let mut events = Vec::new();
        self.end_source(SourceEnd::default(), &mut events)?;
        let estimator = self.estimator_name();
        let bin_deg = self.bin_deg();
        build_report(self.options, estimator, bin_deg, self.parts)
    }

    /// The bin width of a carousel's weighted solve, when the headline estimator bins the turns.
    fn bin_deg(&self) -> Option<f64> {
        self.carousel
            .as_ref()
            .and(self.headline.carousel_bins())
            .map(|b| b.bin_deg)
    }

    fn series_source(&self, run: Option<usize>) -> String {
        let name = self.open.as_ref().map_or("", |o| o.name.as_str());
        series_source(
            name,
            run.map(|r| self.runs.get(r).map_or("?", String::as_str)),
        )
    }

    fn new_series(&mut self, run: Option<usize>, out: &mut Vec<Event>) {
        self.assembler.start_series(&mut self.done);
        self.estimate(out);
        let series = self.assembler.series();
        if let Some(tracker) = self.carousel.as_mut() {
            tracker.start_series(series);
            self.group_index = 1;
        }
        let src = self.series_source(run);
        if let Some(open) = self.open.as_mut() {
            open.report.series.push(series);
        }
        self.parts.series_sources.push(src);
    }

    /// Flushes the segmenter and the assembler, and tells the series' statistics.
    fn end_series(&mut self, out: &mut Vec<Event>) -> Result<(), InputError> {
        if let Some(open) = self.open.as_mut() {
            open.segmenter.finish(&mut self.found)?;
        }
        self.dwells(out)?;
        if !self.cycles_too {
            return Ok(());
        }
        self.assembler.finish(&mut self.done);
        if let Some(tracker) = self.carousel.as_mut() {
            tracker.finish_series(self.options.cyclogram.steps().len(), &mut self.groups);
        }
        self.estimate(out);
        let series = self.assembler.series();
        let mut acc = StatsAccumulator::default();
        for c in self
            .parts
            .cycles
            .iter()
            .rev()
            .take_while(|c| c.series == series)
        {
            acc.push(c);
        }
        let mut stats = acc.finish(self.estimator_name(), self.options.estimate.latitude_deg);
        stats.series = Some(series);
        stats.source = self
            .parts
            .series_sources
            .get(series.wrapping_sub(1))
            .cloned();
        out.push(Event::SeriesEnded(stats));
        Ok(())
    }

    fn dwells(&mut self, out: &mut Vec<Event>) -> Result<(), InputError> {
        let Some(open) = self.open.as_mut() else {
            self.found.clear();
            return Ok(());
        };
        for mut f in self.found.drain(..) {
            let n = f.dwell.len() as u64;
            self.parts.dwells_found += 1;
            let reduced = reduce_found(
                &mut f,
                &self.options.cyclogram,
                &self.options.dwell,
                &open.name,
            );
            // The segmenter may fill the buffers again (no fresh pages for every dwell).
            open.segmenter.recycle(f.dwell);
            match reduced {
                Ok(d) => {
                    let report = &mut open.report;
                    report.rows_in_dwells += d.n as u64;
                    report.rows_settle_cut += d.settle_cut as u64;
                    report.sample_interval_s.get_or_insert(d.sample_interval_s);
                    self.parts.slowest_interval_s =
                        self.parts.slowest_interval_s.max(d.sample_interval_s);
                    self.parts.longest_dwell_s = self.parts.longest_dwell_s.max(d.covered_s);
                    if let Some(tracker) = self.carousel.as_mut() {
                        out.push(Event::DwellReduced(d.clone()));
                        tracker.push_dwell(d, &self.options.cyclogram, &mut self.groups);
                    } else if self.cycles_too {
                        out.push(Event::DwellReduced(d.clone()));
                        self.assembler.push(d, &open.name, &mut self.done)?;
                    } else {
                        out.push(Event::DwellReduced(d));
                    }
                }
                Err(e) if self.options.log.lenient => {
                    open.report.rows_outside_dwells += n;
                    self.parts.rejected_by[match e.kind() {
                        InputErrorKind::GapInDwell { .. } => 0,
                        InputErrorKind::DwellTooShort { .. } => 1,
                        _ => 2,
                    }] += 1;
                    if self.parts.dwells_rejected.len() < REJECTED_MESSAGES_KEPT {
                        self.parts.dwells_rejected.push(e.to_string());
                    }
                    out.push(Event::Warning(Warning::DwellRejected(e)));
                }
                Err(e) => return Err(e),
            }
        }
        for w in self.assembler.take_warnings() {
            out.push(Event::Warning(Warning::OutOfOrder(w.clone())));
            self.parts.warnings.push(w);
        }
        self.estimate(out);
        Ok(())
    }

    fn estimate(&mut self, out: &mut Vec<Event>) {
        if let Some(tracker) = self.carousel.as_mut() {
            let mut skipped = tracker.take_warnings();
            let mut reports = Vec::new();
            for g in self.groups.drain(..) {
                match g.skipped() {
                    Some(message) => skipped.push(message),
                    None => {
                        reports.push(estimate_group(
                            g,
                            self.group_index,
                            self.options,
                            self.headline,
                        ));
                        self.group_index += 1;
                    }
                }
            }
            for m in skipped {
                out.push(Event::Warning(Warning::Carousel(m.clone())));
                self.parts.warnings.push(m);
            }
            for report in reports {
                self.publish(report, out);
            }
            return;
        }
        if self.done.is_empty() {
            return;
        }
        for c in std::mem::take(&mut self.done) {
            let report = estimate_cycle(c, &self.roles, self.options, self.headline);
            self.publish(report, out);
        }
    }

    /// Tells an estimated cycle (or carousel group) and keeps it.
    fn publish(&mut self, report: CycleReport, out: &mut Vec<Event>) {
        out.push(Event::CycleEstimated(Box::new(report.clone())));
        if !report.complete {
            out.push(Event::Warning(Warning::IncompleteCycle {
                series: report.series,
                cycle: report.index,
                missing: report.missing.clone(),
            }));
        }
        self.parts.cycles.push(report);
    }
}

impl ProcessOptions {
    /// The options of a session over labelled samples: label segmentation, the given dwell
    /// reduction, the paper's closed forms with a const-hv `lsq` block, no latitude or scale
    /// ratio, no series gap, not lenient.
    pub fn labelled(cyclogram: Cyclogram, dwell: DwellOptions) -> Self {
        Self {
            log: LogOptions::default(),
            cyclogram,
            dwell,
            estimate: EstimateOptions {
                estimator: Estimator::Paper,
                bias_model: BiasModel::ConstHv,
                k_ratio: None,
                latitude_deg: None,
                dwell_sigma_dph: None,
                typeset_latitude: false,
            },
            series_gap_h: None,
            segmentation: SegmentationChoice::Label,
            segment: SegmentOptions::default(),
            k_ratio_source: None,
        }
    }
}

/// The segmenter of a carousel log's static rows: their labels (turning rows never reach it).
fn carousel_segmenter(
    options: &ProcessOptions,
    path: &str,
) -> Result<(Box<dyn Segmenter>, SegmentationMode), InputError> {
    match options.segmentation {
        SegmentationChoice::Auto | SegmentationChoice::Label => Ok((
            Box::new(crate::segment::label::LabelSegmenter::new(
                (2.0 * options.cyclogram.move_s().max)
                    .max(30.0)
                    .max(options.dwell.max_gap_s.unwrap_or(0.0)),
            )),
            SegmentationMode::Label,
        )),
        other => Err(InputError::file(
            path,
            InputErrorKind::Invalid(format!(
                "a carousel log is segmented by its position labels (--segmentation auto or label), not {}",
                match other {
                    SegmentationChoice::Table => "table",
                    _ => "inferred",
                }
            )),
        )),
    }
}

/// Where a series came from: the source, and its run identifier if the log has one.
fn series_source(name: &str, run: Option<&str>) -> String {
    match run {
        Some(r) => format!("{name} run {r}"),
        None => name.to_string(),
    }
}

/// What the report is made of.
#[derive(Clone, Default)]
struct Parts {
    cycles: Vec<CycleReport>,
    files: Vec<FileReport>,
    skipped: SkipLog,
    dwells_found: usize,
    /// The first [`REJECTED_MESSAGES_KEPT`] rejection messages.
    dwells_rejected: Vec<String>,
    /// Rejections by reason: a gap, too short, other.
    rejected_by: [usize; 3],
    /// The longest sampling interval and the longest covered time of the dwells used, s.
    slowest_interval_s: f64,
    longest_dwell_s: f64,
    /// The shortest time between two samples of the last source closed, s.
    last_min_interval_s: Option<f64>,
    warnings: Vec<String>,
    series_sources: Vec<String>,
    modes: Vec<SegmentationMode>,
}

/// The report: campaign statistics per series and over all, computed once, and the echo.
fn build_report(
    opts: &ProcessOptions,
    estimator: &'static str,
    bin_deg: Option<f64>,
    parts: Parts,
) -> Result<ProcessReport, InputError> {
    if parts.cycles.is_empty() {
        let path = parts
            .files
            .first()
            .map_or(String::new(), |f| f.path.clone());
        let turning: u64 = parts.files.iter().filter_map(|f| f.rows_turning).sum();
        if let Some(rotation) = opts.cyclogram.rotation() {
            let why = parts
                .warnings
                .iter()
                .find(|w| w.contains("whole turn"))
                .map_or(String::new(), |w| format!(": {w}"));
            return Err(InputError::file(
                &path,
                InputErrorKind::Invalid(format!(
                    "no carousel group of at least one whole turn in {turning} turning row(s) (position {:?}, or every row without a position column){why}",
                    rotation.label
                )),
            ));
        }
        let e = match parts.dwells_rejected.first() {
            Some(first) => InputError::file(
                &path,
                InputErrorKind::DwellsRejected {
                    found: parts.dwells_found,
                    reasons: rejection_reasons(&parts.rejected_by, opts),
                    first: first.clone(),
                },
            ),
            None => InputError::file(&path, InputErrorKind::NoDwells),
        };
        return Err(time_unit_error_hint(opts, parts.last_min_interval_s, e));
    }
    let known = opts.estimate.latitude_deg;
    let mut warnings = parts.warnings;
    warnings.extend(time_unit_hint(
        opts,
        parts.slowest_interval_s,
        parts.longest_dwell_s,
    ));
    if !opts
        .cyclogram
        .positions()
        .iter()
        .any(|p| p.axis().unit_vector()[2].abs() > 1e-9)
    {
        warnings.push(format!(
            "latitude is not observable: the cyclogram {:?} has no position out of the horizontal plane, so only the azimuth is estimated (latitude, k_h and k_v are null)",
            opts.cyclogram.name()
        ));
    }
    for c in &parts.cycles {
        if !c.complete {
            warnings.push(
                Warning::IncompleteCycle {
                    series: c.series,
                    cycle: c.index,
                    missing: c.missing.clone(),
                }
                .to_string(),
            );
        }
    }
    // Whole cycles far from the rest are named, not dropped: the statistics keep their meaning.
    warnings.extend(
        cycle_outliers(&parts.cycles)
            .into_iter()
            .map(|o| Warning::CycleOutlier(o).to_string()),
    );
    let (mut series, summary) = series_and_summary(&parts.cycles, estimator, known);
    for st in &mut series {
        st.source = st
            .series
            .and_then(|s| parts.series_sources.get(s - 1).cloned());
    }
    let e = &opts.estimate;
    let input = InputReport {
        rows_read: parts.files.iter().map(|f| f.rows).sum(),
        rows_skipped: parts.skipped.count,
        skipped: parts.skipped,
        dwells_found: parts.dwells_found,
        dwells_rejected: parts.dwells_rejected,
        dwells_rejected_count: parts.rejected_by.iter().sum(),
        dwells_rejected_reasons: rejection_counts(&parts.rejected_by, opts)
            .into_iter()
            .collect(),
        sample_rate_hz: parts
            .files
            .first()
            .and_then(|f| f.sample_interval_s)
            .map(|dt| 1.0 / dt),
        segmentation: parts
            .modes
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(","),
        files: parts.files,
        options: OptionsEcho {
            cyclogram: opts.cyclogram.name().to_string(),
            sequence: opts
                .cyclogram
                .steps()
                .iter()
                .map(|s| s.label.clone())
                .collect(),
            reduction: opts.dwell.reduction.name(),
            preaverage_s: opts.dwell.preaverage_s,
            settle_s: opts.dwell.settle_s,
            min_dwell_s: opts.dwell.min_dwell_s,
            max_gap_s: opts.dwell.max_gap_s,
            time_unit: opts.log.time_unit,
            latitude_deg: e.latitude_deg,
            k_ratio: e.k_ratio,
            k_ratio_source: opts.k_ratio_source.clone(),
            bias_model: e.bias_model.name(),
            estimator,
            series_gap_h: opts.series_gap_h,
            dwell_sigma_dph: e.dwell_sigma_dph,
            lenient: opts.log.lenient,
            segmentation: opts.segmentation,
            revolutions: opts.cyclogram.rotation().map(|r| r.revolutions),
            bin_deg,
        },
    };
    Ok(ProcessReport {
        estimator,
        summary,
        series,
        cycles: parts.cycles,
        warnings,
        channels: None,
        input,
    })
}

/// A sampling interval longer than this, s, is slower than any gyro logger this reads (the
/// paper's is 1 s): with the time in seconds it suggests milliseconds read as seconds.
pub const SLOWEST_PLAUSIBLE_INTERVAL_S: f64 = 2.0;

/// A dwell covering more than this many times the cyclogram's longest dwell suggests times in
/// milliseconds (×1000) read as seconds; 100 leaves a factor 10 for dwells longer than planned.
pub const DWELL_LENGTH_RATIO_MAX: f64 = 100.0;

/// The hint when the times look like milliseconds read as seconds (time unit `s` only).
fn time_unit_hint(
    options: &ProcessOptions,
    slowest_interval_s: f64,
    longest_dwell_s: f64,
) -> Option<String> {
    if options.log.time_unit != TimeUnit::S {
        return None;
    }
    let planned_s = options
        .cyclogram
        .steps()
        .iter()
        .map(|s| s.dwell_s)
        .fold(0.0, f64::max);
    let slow = slowest_interval_s > SLOWEST_PLAUSIBLE_INTERVAL_S;
    let long = planned_s > 0.0 && longest_dwell_s > DWELL_LENGTH_RATIO_MAX * planned_s;
    (slow || long).then(|| {
        format!(
            "time column: sampling interval up to {slowest_interval_s} s and dwells up to {longest_dwell_s:.0} s (the cyclogram plans {planned_s} s): if the times are milliseconds, give --time-unit ms"
        )
    })
}

/// Why dwells were rejected, by reason, naming the option that decides each.
fn rejection_reasons(by: &[usize; 3], options: &ProcessOptions) -> String {
    rejection_counts(by, options)
        .iter()
        .map(|(why, n)| format!("{n} {why}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The rejections by reason (only the reasons that occurred), in the order gap, short, bad values.
fn rejection_counts(by: &[usize; 3], options: &ProcessOptions) -> Vec<(String, usize)> {
    let gap = match options.dwell.max_gap_s {
        None => "for a gap in time (accept gaps with --max-gap SECONDS)".to_string(),
        Some(m) => format!("for a gap in time longer than --max-gap {m} s"),
    };
    let short = format!(
        "for less than --min-dwell {} s of samples",
        options.dwell.min_dwell_s
    );
    [gap, short, "for bad values".to_string()]
        .into_iter()
        .zip(by.iter().copied())
        .filter(|&(_, n)| n > 0)
        .collect()
}

/// Adds the time-unit hint to an error when the samples of a source are implausibly far apart.
fn time_unit_error_hint(
    options: &ProcessOptions,
    min_interval_s: Option<f64>,
    e: InputError,
) -> InputError {
    match min_interval_s {
        Some(dt) if options.log.time_unit == TimeUnit::S && dt > SLOWEST_PLAUSIBLE_INTERVAL_S => e
            .with_hint(format!(
                "the rows are at least {dt} s apart: if the times are milliseconds, give --time-unit ms"
            )),
        _ => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycle::{Estimator, Headline};
    use crate::cyclogram::Cyclogram;
    use crate::dwell::DwellOptions;
    use gyrocompass_core::estimate::least_squares::BiasModel;

    fn options() -> ProcessOptions {
        let mut o = ProcessOptions::labelled(Cyclogram::paper(), DwellOptions::default());
        o.estimate.estimator = Estimator::Lsq(BiasModel::ConstHv);
        o
    }

    fn device() -> SourceInfo {
        SourceInfo {
            name: "gyro0".into(),
            layout: LogLayout::labelled(),
            position: PositionKind::Sequence,
        }
    }

    /// One cycle of the paper's cyclogram at 1 Hz, 10 s moves, with the Earth rate of a site
    /// (any values with a horizontal signal do: the test is about events, not numbers).
    fn cycle_samples(t0: f64, seq0: u64) -> Vec<Sample> {
        let c = Cyclogram::paper();
        let mut out = Vec::new();
        let mut t = t0;
        for step in c.steps() {
            let p = &c.positions()[step.position];
            let level =
                10.0 * p.theta_deg.to_radians().cos() + 7.0 * p.elevation_deg.to_radians().sin();
            for k in 0..(step.dwell_s as usize + 10) {
                out.push(Sample {
                    line: seq0 + out.len() as u64,
                    time_s: t,
                    rate_dph: level + 0.01 * (k % 3) as f64,
                    position: (k < step.dwell_s as usize).then_some(step.position),
                    table_azimuth_deg: None,
                    table_elevation_deg: None,
                    run: None,
                    temperature_c: None,
                    tilt: None,
                });
                t += 1.0;
            }
        }
        out
    }

    #[test]
    fn events_come_as_dwells_and_cycles_complete_and_the_snapshot_grows() {
        let opts = options();
        let mut s = Session::new(&opts);
        let mut events = Vec::new();
        s.begin_source(device(), &mut events).unwrap();
        assert!(s.snapshot().is_err(), "no cycle yet");
        let mut dwells = 0;
        let mut cycles = 0;
        for (i, sample) in cycle_samples(0.0, 1)
            .iter()
            .chain(&cycle_samples(1040.0, 1041))
            .enumerate()
        {
            s.push(sample, &mut events).unwrap();
            for e in events.drain(..) {
                match e {
                    Event::DwellReduced(_) => dwells += 1,
                    Event::CycleEstimated(c) => {
                        cycles += 1;
                        assert!(c.complete);
                        // The cycle is told as soon as its last dwell ends, not at the end.
                        assert!(i < 2080, "{i}");
                        assert_eq!(s.snapshot().unwrap().cycles.len(), cycles);
                    }
                    other => panic!("unexpected {other:?}"),
                }
            }
        }
        s.end_source(SourceEnd::default(), &mut events).unwrap();
        assert!(matches!(events.last(), Some(Event::SeriesEnded(st)) if st.series == Some(1)));
        assert_eq!(dwells, 16);
        assert_eq!(cycles, 2);
        let report = s.finish().unwrap();
        assert_eq!(report.cycles.len(), 2);
        assert_eq!(report.input.files[0].rows, 2080);
        assert_eq!(report.input.options.estimator, "lsq-const-hv");
    }

    /// Cuts samples into runs as a reader may: consecutive samples of one label and run, no
    /// table angles or tilt after the head, at most `longest` each.
    fn runs_of(samples: &[Sample], longest: usize) -> Vec<SampleRun> {
        let mut runs: Vec<SampleRun> = Vec::new();
        for s in samples {
            let continues = runs.last().is_some_and(|r| {
                r.len() < longest
                    && r.head.position == s.position
                    && r.head.run == s.run
                    && s.table_azimuth_deg.is_none()
                    && s.tilt.is_none()
            });
            if continues {
                let r = runs.last_mut().unwrap();
                r.times_s.push(s.time_s);
                r.rates_dph.push(s.rate_dph);
                r.lines.push(s.line);
                r.temperatures_c.push(s.temperature_c.unwrap_or(f64::NAN));
            } else {
                let mut r = SampleRun::default();
                r.start(*s, true);
                runs.push(r);
            }
        }
        runs
    }

    #[test]
    fn runs_give_the_events_and_the_report_of_single_samples() {
        // Three cycles, a gap that splits a dwell (40 s, over the label segmenter's 30 s), a
        // gap that starts a new series (400 s over --series-gap 0.1 h), temperatures on some
        // rows, a table reading on one.
        let mut samples = cycle_samples(0.0, 1);
        samples.extend(cycle_samples(1040.0, 1041));
        samples.extend(cycle_samples(2480.0, 2081));
        for (i, s) in samples.iter_mut().enumerate() {
            if i % 7 < 3 {
                s.temperature_c = Some(20.0 + 0.1 * (i % 5) as f64);
            }
            if i >= 50 {
                s.time_s += 40.0;
            }
        }
        samples[300].table_azimuth_deg = Some(90.0);
        let opts = ProcessOptions {
            series_gap_h: Some(0.1),
            ..options()
        };
        let by_sample = {
            let mut s = Session::new(&opts);
            let mut events = Vec::new();
            s.begin_source(device(), &mut events).unwrap();
            for sample in &samples {
                s.push(sample, &mut events).unwrap();
            }
            s.end_source(SourceEnd::default(), &mut events).unwrap();
            (events, s.finish().unwrap())
        };
        assert_eq!(by_sample.1.input.files[0].series.len(), 2);
        for longest in [1, 2, 7, 1000] {
            let mut s = Session::new(&opts);
            let mut events = Vec::new();
            s.begin_source(device(), &mut events).unwrap();
            for run in runs_of(&samples, longest) {
                s.push_run(&run, &mut events).unwrap();
            }
            s.end_source(SourceEnd::default(), &mut events).unwrap();
            assert_eq!(events, by_sample.0, "runs of at most {longest}");
            assert_eq!(
                s.finish().unwrap(),
                by_sample.1,
                "runs of at most {longest}"
            );
        }
    }

    #[test]
    fn errors_of_a_device_name_its_sequence_number() {
        let opts = ProcessOptions {
            dwell: DwellOptions {
                min_dwell_s: 500.0,
                ..DwellOptions::default()
            },
            ..options()
        };
        let mut s = Session::new(&opts);
        let mut events = Vec::new();
        s.begin_source(device(), &mut events).unwrap();
        let samples = cycle_samples(0.0, 101);
        let err = samples
            .iter()
            .try_for_each(|x| s.push(x, &mut events))
            .unwrap_err();
        assert!(err.to_string().starts_with("gyro0:101: dwell U1 "), "{err}");
        let origin = s.origin(&samples[3], PositionKind::Sequence);
        assert_eq!(origin.to_string(), "gyro0:104");
    }

    struct Fixed;

    impl CycleEstimator for Fixed {
        fn name(&self) -> &'static str {
            "fixed"
        }

        fn headline(&self, _: &CycleReport, _: &ProcessOptions) -> Result<Headline, String> {
            Ok(Headline {
                estimator: "fixed",
                azimuth_deg: Some(42.0),
                azimuth_sigma_deg: None,
                latitude_deg: None,
                latitude_corrected_deg: None,
                latitude_sigma_deg: None,
            })
        }
    }

    #[test]
    fn a_cycle_estimator_gives_the_headline_the_statistics_and_the_echo() {
        let opts = options();
        let fixed = Fixed;
        let mut s = Session::new(&opts).with_estimator(&fixed);
        let mut events = Vec::new();
        s.begin_source(device(), &mut events).unwrap();
        for x in cycle_samples(0.0, 1) {
            s.push(&x, &mut events).unwrap();
        }
        let report = s.finish().unwrap();
        assert_eq!(report.estimator, "fixed");
        assert_eq!(report.input.options.estimator, "fixed");
        assert_eq!(report.summary.estimator, "fixed");
        assert_eq!(report.summary.azimuth_mean_deg.map(f64::round), Some(42.0));
    }

    #[test]
    fn an_estimator_that_needs_a_noise_model_and_was_not_given_one_warns_in_every_cycle() {
        let mut opts = options();
        opts.estimate.estimator = Estimator::Gls;
        let mut s = Session::new(&opts);
        let mut events = Vec::new();
        s.begin_source(device(), &mut events).unwrap();
        for x in cycle_samples(0.0, 1) {
            s.push(&x, &mut events).unwrap();
        }
        let report = s.finish().unwrap();
        assert_eq!(report.input.options.estimator, "gls");
        let c = &report.cycles[0];
        assert_eq!(c.headline, Headline::empty("gls"));
        assert!(c.lsq.is_some(), "the lsq block is still solved");
        assert!(
            c.warnings
                .iter()
                .any(|w| w.to_string() == "gls: needs a noise model (--noise FILE)"),
            "{:?}",
            c.warnings
        );
    }
}
