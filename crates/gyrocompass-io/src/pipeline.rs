//! The processing pipeline: log files → samples → dwells → cycles → estimates → campaign.
//!
//! It streams: only the samples of the dwell being read are held (plus, for inferred
//! segmentation, at most one cycle), so memory does not grow with the length of a log.

use std::path::PathBuf;

use crate::campaign::{CampaignStats, StatsAccumulator};
use crate::cycle::{
    estimate_cycle, CycleAssembler, CycleDwells, CycleReport, EstimateOptions, PaperRoles,
};
use crate::cyclogram::Cyclogram;
use crate::dwell::{reduce_dwell, DwellOptions};
use crate::error::{InputError, InputErrorKind};
use crate::log::{LogLayout, LogOptions, LogReader, Sample, SkipLog, TimeUnit};
use crate::segment::inferred::{InferredOptions, InferredSegmenter};
use crate::segment::label::LabelSegmenter;
use crate::segment::table::{TableOptions, TableSegmenter};
use crate::segment::{FoundDwell, Segmenter};

/// Which segmentation to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SegmentationChoice {
    /// Labels if there is a `position` column, else table angles, else inferred.
    Auto,
    /// The `position` column.
    Label,
    /// The table-angle columns.
    Table,
    /// Inferred from the rate.
    Inferred,
}

/// Options of the segmenters that have any (labels need none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SegmentOptions {
    /// Segmentation by table angles.
    pub table: TableOptions,
    /// Segmentation inferred from the rate.
    pub inferred: InferredOptions,
}

/// Everything `process` needs to know.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessOptions {
    /// How to read the logs.
    pub log: LogOptions,
    /// The cyclogram.
    pub cyclogram: Cyclogram,
    /// Dwell reduction.
    pub dwell: DwellOptions,
    /// Per-cycle estimation.
    pub estimate: EstimateOptions,
    /// A gap in time longer than this starts a new series, hours.
    pub series_gap_h: Option<f64>,
    /// Segmentation mode.
    pub segmentation: SegmentationChoice,
    /// Options of the table-angle and inferred segmenters.
    pub segment: SegmentOptions,
    /// Where the scale ratio came from (for the report).
    pub k_ratio_source: Option<String>,
}

/// What was read from one file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FileReport {
    /// The file as given.
    pub path: String,
    /// Data rows read.
    pub rows: u64,
    /// Rows that went into dwells.
    pub rows_in_dwells: u64,
    /// Rows outside any dwell (moves, settling, empty label).
    pub rows_outside_dwells: u64,
    /// Rows cut by `--settle`.
    pub rows_settle_cut: u64,
    /// Rows skipped in lenient mode.
    pub rows_skipped: u64,
    /// The header's layout.
    pub layout: LogLayout,
    /// Segmentation used: `label`, `table` or `inferred`.
    pub segmentation: &'static str,
    /// Median sampling interval of the dwells, s.
    pub sample_interval_s: Option<f64>,
    /// Series numbers in this file.
    pub series: Vec<usize>,
}

/// The options as used, echoed in the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OptionsEcho {
    /// Cyclogram name.
    pub cyclogram: String,
    /// Cyclogram sequence.
    pub sequence: Vec<String>,
    /// Reduction name.
    pub reduction: &'static str,
    /// Pre-averaging window, s.
    pub preaverage_s: f64,
    /// Settling cut, s.
    pub settle_s: f64,
    /// Minimum dwell, s.
    pub min_dwell_s: f64,
    /// Longest gap in time accepted inside a dwell, s (`--max-gap`; null: none).
    pub max_gap_s: Option<f64>,
    /// Unit of the time column (`s`, `ms`, `us`, `ns`).
    pub time_unit: TimeUnit,
    /// Known latitude, degrees.
    pub latitude_deg: Option<f64>,
    /// Scale ratio κ = k_h/k_v.
    pub k_ratio: Option<f64>,
    /// Where κ came from.
    pub k_ratio_source: Option<String>,
    /// Bias model of the `lsq` block.
    pub bias_model: &'static str,
    /// Headline estimator.
    pub estimator: &'static str,
    /// Series gap, hours.
    pub series_gap_h: Option<f64>,
    /// Stated dwell σ, °/h.
    pub dwell_sigma_dph: Option<f64>,
    /// Lenient mode.
    pub lenient: bool,
    /// Requested segmentation.
    pub segmentation: SegmentationChoice,
}

/// The `input` block of the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct InputReport {
    /// Per file.
    pub files: Vec<FileReport>,
    /// Data rows read in all files.
    pub rows_read: u64,
    /// Rows skipped in lenient mode.
    pub rows_skipped: u64,
    /// The skipped rows by reason, with the first messages.
    pub skipped: SkipLog,
    /// Dwells the segmentation found (used and rejected).
    pub dwells_found: usize,
    /// Dwells rejected in lenient mode (too short, gap), with reasons.
    pub dwells_rejected: Vec<String>,
    /// Sampling rate of the first file's dwells, Hz.
    pub sample_rate_hz: Option<f64>,
    /// Segmentation modes used, comma-separated.
    pub segmentation: String,
    /// The options.
    pub options: OptionsEcho,
}

/// The whole result of `process` (serialises to the JSON of `docs/output.md`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ProcessReport {
    /// Name of the headline estimator.
    pub estimator: &'static str,
    /// Per cycle.
    pub cycles: Vec<CycleReport>,
    /// Per series.
    pub series: Vec<CampaignStats>,
    /// Over all.
    pub summary: CampaignStats,
    /// Campaign-level warnings (out-of-order dwells in lenient mode, incomplete cycles ...).
    pub warnings: Vec<String>,
    /// What was read.
    pub input: InputReport,
}

/// Processes log files; each file is one series (split further by `run` and `--series-gap`).
///
/// # Errors
/// The first [`InputError`] (not in lenient mode for row and dwell errors).
pub fn process_paths(
    paths: &[PathBuf],
    options: &ProcessOptions,
) -> Result<ProcessReport, InputError> {
    let mut run = Run::new(options);
    for path in paths {
        let reader = LogReader::open(path, &options.cyclogram.labels, &options.log)?;
        run.file(reader)?;
    }
    run.finish()
}

/// Processes already-opened readers (e.g. in-memory logs), in order.
pub fn process_readers(
    readers: Vec<LogReader>,
    options: &ProcessOptions,
) -> Result<ProcessReport, InputError> {
    let mut run = Run::new(options);
    for reader in readers {
        run.file(reader)?;
    }
    run.finish()
}

struct Run<'a> {
    options: &'a ProcessOptions,
    roles: PaperRoles,
    assembler: CycleAssembler,
    cycles: Vec<CycleReport>,
    files: Vec<FileReport>,
    skipped: SkipLog,
    dwells_found: usize,
    dwells_rejected: Vec<String>,
    /// Rejections by reason: a gap, too short, other.
    rejected_by: [usize; 3],
    /// The longest sampling interval and the longest covered time of the dwells used, s.
    slowest_interval_s: f64,
    longest_dwell_s: f64,
    /// The shortest time between two rows of the file being read, s.
    file_interval_s: Option<f64>,
    warnings: Vec<String>,
    series_sources: Vec<String>,
    modes: Vec<&'static str>,
}

impl<'a> Run<'a> {
    fn new(options: &'a ProcessOptions) -> Self {
        Self {
            options,
            roles: PaperRoles::of(&options.cyclogram),
            assembler: CycleAssembler::new(&options.cyclogram, options.log.lenient),
            cycles: Vec::new(),
            files: Vec::new(),
            skipped: SkipLog::default(),
            dwells_found: 0,
            dwells_rejected: Vec::new(),
            rejected_by: [0; 3],
            slowest_interval_s: 0.0,
            longest_dwell_s: 0.0,
            file_interval_s: None,
            warnings: Vec::new(),
            series_sources: Vec::new(),
            modes: Vec::new(),
        }
    }

    fn file(&mut self, reader: LogReader) -> Result<(), InputError> {
        self.file_interval_s = None;
        let result = self.read_file(reader);
        result.map_err(|e| self.hint(e))
    }

    /// Adds the time-unit hint to an error when the rows of the file are implausibly far apart.
    fn hint(&self, e: InputError) -> InputError {
        match self.file_interval_s {
            Some(dt)
                if self.options.log.time_unit == TimeUnit::S
                    && dt > SLOWEST_PLAUSIBLE_INTERVAL_S =>
            {
                e.with_hint(format!(
                    "the rows are at least {dt} s apart: if the times are milliseconds, give --time-unit ms"
                ))
            }
            _ => e,
        }
    }

    fn read_file(&mut self, mut reader: LogReader) -> Result<(), InputError> {
        let path = reader.path().to_string();
        let layout = reader.layout().clone();
        let (mut segmenter, mode) = make_segmenter(self.options, &layout, &path)?;
        if !self.modes.contains(&mode) {
            self.modes.push(mode);
        }
        let mut report = FileReport {
            path: path.clone(),
            rows: 0,
            rows_in_dwells: 0,
            rows_outside_dwells: 0,
            rows_settle_cut: 0,
            rows_skipped: 0,
            layout,
            segmentation: mode,
            sample_interval_s: None,
            series: Vec::new(),
        };
        let gap_s = self.options.series_gap_h.map(|h| h * 3600.0);
        let mut found = Vec::new();
        let mut done = Vec::new();
        let mut last: Option<Sample> = None;
        self.new_series(&path, None, &reader, &mut report, &mut done);
        while let Some(sample) = reader.next_sample()? {
            if let Some(prev) = &last {
                let dt = sample.time_s - prev.time_s;
                self.file_interval_s = Some(self.file_interval_s.map_or(dt, |m| m.min(dt)));
                let run_changed = sample.run != prev.run;
                let gap = gap_s.is_some_and(|g| sample.time_s - prev.time_s > g);
                if run_changed || gap {
                    segmenter.finish(&mut found)?;
                    self.dwells(&mut found, &path, &mut report, &mut done)?;
                    self.new_series(&path, sample.run, &reader, &mut report, &mut done);
                }
            } else if sample.run.is_some() {
                // Name the first series after its run.
                if let Some(src) = self.series_sources.last_mut() {
                    *src = series_source(&path, sample.run, &reader);
                }
            }
            segmenter.push(&sample, &mut found)?;
            if !found.is_empty() {
                self.dwells(&mut found, &path, &mut report, &mut done)?;
            }
            last = Some(sample);
        }
        segmenter.finish(&mut found)?;
        self.dwells(&mut found, &path, &mut report, &mut done)?;
        self.assembler.finish(&mut done);
        self.estimate(&mut done);
        report.rows = reader.rows();
        report.rows_skipped = reader.skipped().count;
        report.rows_outside_dwells = segmenter.rows_outside_dwells();
        self.skipped.merge(reader.skipped());
        self.files.push(report);
        Ok(())
    }

    fn new_series(
        &mut self,
        path: &str,
        run: Option<usize>,
        reader: &LogReader,
        report: &mut FileReport,
        done: &mut Vec<CycleDwells>,
    ) {
        self.assembler.start_series(done);
        self.estimate(done);
        let series = self.assembler.series();
        report.series.push(series);
        self.series_sources.push(series_source(path, run, reader));
    }

    fn dwells(
        &mut self,
        found: &mut Vec<FoundDwell>,
        path: &str,
        report: &mut FileReport,
        done: &mut Vec<CycleDwells>,
    ) -> Result<(), InputError> {
        for f in found.drain(..) {
            let n = f.dwell.len() as u64;
            self.dwells_found += 1;
            match reduce_dwell(f, &self.options.cyclogram, &self.options.dwell, path) {
                Ok(d) => {
                    report.rows_in_dwells += d.n as u64;
                    report.rows_settle_cut += d.settle_cut as u64;
                    report.sample_interval_s.get_or_insert(d.sample_interval_s);
                    self.slowest_interval_s = self.slowest_interval_s.max(d.sample_interval_s);
                    self.longest_dwell_s = self.longest_dwell_s.max(d.covered_s);
                    self.assembler.push(d, path, done)?;
                }
                Err(e) if self.options.log.lenient => {
                    report.rows_outside_dwells += n;
                    self.rejected_by[match e.kind() {
                        InputErrorKind::GapInDwell { .. } => 0,
                        InputErrorKind::DwellTooShort { .. } => 1,
                        _ => 2,
                    }] += 1;
                    self.dwells_rejected.push(e.to_string());
                }
                Err(e) => return Err(e),
            }
        }
        self.warnings.extend(self.assembler.take_warnings());
        self.estimate(done);
        Ok(())
    }

    fn estimate(&mut self, done: &mut Vec<CycleDwells>) {
        for c in done.drain(..) {
            self.cycles.push(estimate_cycle(
                c,
                &self.options.cyclogram,
                &self.roles,
                &self.options.estimate,
            ));
        }
    }

    fn finish(self) -> Result<ProcessReport, InputError> {
        let opts = self.options;
        if self.cycles.is_empty() {
            let path = self.files.first().map_or(String::new(), |f| f.path.clone());
            let e = match self.dwells_rejected.first() {
                Some(first) => InputError::file(
                    &path,
                    InputErrorKind::DwellsRejected {
                        found: self.dwells_found,
                        reasons: rejection_reasons(&self.rejected_by, opts),
                        first: first.clone(),
                    },
                ),
                None => InputError::file(&path, InputErrorKind::NoDwells),
            };
            return Err(self.hint(e));
        }
        let estimator = opts.estimate.estimator.name();
        let known = opts.estimate.latitude_deg;
        let mut all = StatsAccumulator::default();
        let mut per_series: Vec<(usize, StatsAccumulator)> = Vec::new();
        let mut warnings = self.warnings;
        warnings.extend(time_unit_hint(
            opts,
            self.slowest_interval_s,
            self.longest_dwell_s,
        ));
        if !opts
            .cyclogram
            .positions
            .iter()
            .any(|p| p.axis().unit_vector()[2].abs() > 1e-9)
        {
            warnings.push(format!(
                "latitude is not observable: the cyclogram {:?} has no position out of the horizontal plane, so only the azimuth is estimated (latitude, k_h and k_v are null)",
                opts.cyclogram.name
            ));
        }
        for c in &self.cycles {
            all.push(c);
            match per_series.last_mut() {
                Some((s, acc)) if *s == c.series => acc.push(c),
                _ => {
                    let mut acc = StatsAccumulator::default();
                    acc.push(c);
                    per_series.push((c.series, acc));
                }
            }
            if !c.complete {
                warnings.push(format!(
                    "series {} cycle {} is incomplete (missing {})",
                    c.series,
                    c.index,
                    c.missing.join(" ")
                ));
            }
        }
        let series = per_series
            .into_iter()
            .map(|(s, acc)| {
                let mut st = acc.finish(estimator, known);
                st.series = Some(s);
                st.source = self.series_sources.get(s - 1).cloned();
                st
            })
            .collect();
        let e = &opts.estimate;
        let input = InputReport {
            rows_read: self.files.iter().map(|f| f.rows).sum(),
            rows_skipped: self.skipped.count,
            skipped: self.skipped,
            dwells_found: self.dwells_found,
            dwells_rejected: self.dwells_rejected,
            sample_rate_hz: self
                .files
                .first()
                .and_then(|f| f.sample_interval_s)
                .map(|dt| 1.0 / dt),
            segmentation: self.modes.join(","),
            files: self.files,
            options: OptionsEcho {
                cyclogram: opts.cyclogram.name.clone(),
                sequence: opts
                    .cyclogram
                    .steps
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
            },
        };
        Ok(ProcessReport {
            estimator,
            summary: all.finish(estimator, known),
            series,
            cycles: self.cycles,
            warnings,
            input,
        })
    }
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
        .steps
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
    let gap = match options.dwell.max_gap_s {
        None => "for a gap in time (accept gaps with --max-gap SECONDS)".to_string(),
        Some(m) => format!("for a gap in time longer than --max-gap {m} s"),
    };
    let short = format!(
        "for less than --min-dwell {} s of samples",
        options.dwell.min_dwell_s
    );
    [gap, short, "for bad values".to_string()]
        .iter()
        .zip(by)
        .filter(|(_, &n)| n > 0)
        .map(|(why, n)| format!("{n} {why}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where a series came from: the file, and its run identifier if the log has one.
fn series_source(path: &str, run: Option<usize>, reader: &LogReader) -> String {
    match run {
        Some(r) => format!("{path} run {}", reader.runs()[r]),
        None => path.to_string(),
    }
}

/// A gap longer than this inside a run of one label is a cycle boundary, not missing data: twice
/// the longest move (a re-homing turn may take two moves' time), at least 30 s, and never less
/// than the `--max-gap` accepted inside a dwell.
fn label_split_gap_s(cyclogram: &Cyclogram) -> f64 {
    (2.0 * cyclogram.move_s.max).max(30.0)
}

fn make_segmenter(
    options: &ProcessOptions,
    layout: &LogLayout,
    path: &str,
) -> Result<(Box<dyn Segmenter>, &'static str), InputError> {
    use SegmentationChoice as S;
    let choice = match options.segmentation {
        S::Auto if layout.has_position => S::Label,
        S::Auto if layout.has_table_angles => S::Table,
        S::Auto => S::Inferred,
        other => other,
    };
    match choice {
        S::Label if layout.has_position => Ok((
            Box::new(LabelSegmenter::new(
                label_split_gap_s(&options.cyclogram).max(options.dwell.max_gap_s.unwrap_or(0.0)),
            )),
            "label",
        )),
        S::Label => Err(InputError::file(
            path,
            InputErrorKind::MissingColumn("position".into()),
        )),
        S::Table if layout.has_table_angles => Ok((
            Box::new(TableSegmenter::new(
                &options.cyclogram,
                options.segment.table,
                path,
            )?),
            "table",
        )),
        S::Table => Err(InputError::file(
            path,
            InputErrorKind::MissingColumn("table_azimuth_deg (or table_elevation_deg)".into()),
        )),
        S::Inferred | S::Auto => Ok((
            Box::new(InferredSegmenter::new(
                &options.cyclogram,
                options.segment.inferred,
                path,
            )?),
            "inferred",
        )),
    }
}
