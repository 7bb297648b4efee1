//! The processing pipeline: log files → samples → dwells → cycles → estimates → campaign.
//!
//! It streams: only the samples of the dwell being read are held (plus, for inferred
//! segmentation, at most one cycle), so memory does not grow with the length of a log.

use crate::campaign::{CampaignStats, StatsAccumulator};
use crate::cycle::{
    estimate_cycle, CycleAssembler, CycleDwells, CycleReport, EstimateOptions, PaperRoles,
};
use crate::cyclogram::Cyclogram;
use crate::dwell::{reduce_dwell, DwellOptions};
use crate::error::{InputError, InputErrorKind};
use crate::segment::inferred::{InferredOptions, InferredSegmenter};
use crate::segment::label::LabelSegmenter;
use crate::segment::table::{TableOptions, TableSegmenter};
use crate::segment::{FoundDwell, Segmenter};
use crate::source::{LogLayout, LogOptions, Sample, SampleSource, SkipLog};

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

/// Processes sources in order; each is one series (split further by `run` and `--series-gap`).
/// A source is opened only when the previous one is done, so the first error is the first met.
///
/// # Errors
/// The first [`InputError`] (not in lenient mode for row and dwell errors).
pub fn process_sources<S: SampleSource>(
    sources: impl IntoIterator<Item = Result<S, InputError>>,
    options: &ProcessOptions,
) -> Result<ProcessReport, InputError> {
    let mut run = Run::new(options);
    for source in sources {
        run.file(&mut source?)?;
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
    dwells_rejected: Vec<String>,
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
            dwells_rejected: Vec::new(),
            warnings: Vec::new(),
            series_sources: Vec::new(),
            modes: Vec::new(),
        }
    }

    fn file(&mut self, reader: &mut dyn SampleSource) -> Result<(), InputError> {
        let path = reader.name().to_string();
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
        self.new_series(&path, None, reader, &mut report, &mut done);
        while let Some(sample) = reader.next_sample()? {
            if let Some(prev) = &last {
                let run_changed = sample.run != prev.run;
                let gap = gap_s.is_some_and(|g| sample.time_s - prev.time_s > g);
                if run_changed || gap {
                    segmenter.finish(&mut found)?;
                    self.dwells(&mut found, &path, &mut report, &mut done)?;
                    self.new_series(&path, sample.run, reader, &mut report, &mut done);
                }
            } else if sample.run.is_some() {
                // Name the first series after its run.
                if let Some(src) = self.series_sources.last_mut() {
                    *src = series_source(&path, sample.run, reader);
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
        reader: &dyn SampleSource,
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
            match reduce_dwell(f, &self.options.cyclogram, &self.options.dwell, path) {
                Ok(d) => {
                    report.rows_in_dwells += d.n as u64;
                    report.rows_settle_cut += d.settle_cut as u64;
                    report.sample_interval_s.get_or_insert(d.sample_interval_s);
                    self.assembler.push(d, path, done)?;
                }
                Err(e) if self.options.log.lenient => {
                    report.rows_outside_dwells += n;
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
            return Err(InputError::file(&path, InputErrorKind::NoDwells));
        }
        let estimator = opts.estimate.estimator.name();
        let known = opts.estimate.latitude_deg;
        let mut all = StatsAccumulator::default();
        let mut per_series: Vec<(usize, StatsAccumulator)> = Vec::new();
        let mut warnings = self.warnings;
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

/// Where a series came from: the file, and its run identifier if the log has one.
fn series_source(path: &str, run: Option<usize>, reader: &dyn SampleSource) -> String {
    match run {
        Some(r) => format!("{path} run {}", reader.runs()[r]),
        None => path.to_string(),
    }
}

/// A gap longer than this inside a run of one label is a cycle boundary, not missing data: twice
/// the longest move (a re-homing turn may take two moves' time), at least 30 s.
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
            Box::new(LabelSegmenter::new(label_split_gap_s(&options.cyclogram))),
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
