//! The processing pipeline's options and report: samples → dwells → cycles → estimates →
//! campaign, run by [`crate::session::Session`].
//!
//! It streams: only the samples of the dwell being read are held (plus, for inferred
//! segmentation, at most one cycle), so memory does not grow with the length of a log.

use crate::campaign::CampaignStats;
use crate::cycle::{CycleReport, EstimateOptions};
use crate::cyclogram::Cyclogram;
use crate::dwell::DwellOptions;
use crate::error::{InputError, InputErrorKind};
use crate::segment::inferred::{InferredOptions, InferredSegmenter};
use crate::segment::label::LabelSegmenter;
use crate::segment::table::{TableOptions, TableSegmenter};
use crate::segment::{SegmentationMode, Segmenter};
use crate::source::{columns, LogLayout, LogOptions, SkipLog, TimeUnit};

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
    /// Turning rows of a carousel log (the rotation's label, or every row without a `position`
    /// column); not in the JSON of an indexing log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows_turning: Option<u64>,
    /// Rows cut by `--settle`.
    pub rows_settle_cut: u64,
    /// Rows skipped in lenient mode.
    pub rows_skipped: u64,
    /// The header's layout.
    pub layout: LogLayout,
    /// Segmentation used: `label`, `table` or `inferred`.
    pub segmentation: SegmentationMode,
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
    /// Whole turns per carousel group (`--revolutions`, else the cyclogram's); null for an
    /// indexing cyclogram.
    pub revolutions: Option<u32>,
    /// Largest turn of one bin of the carousel's weighted solve (`--bin-deg`), degrees; null
    /// unless the headline estimator bins a carousel's turns (GLS).
    pub bin_deg: Option<f64>,
}

/// How many rejected-dwell messages are kept verbatim (the rest are counted by reason), like
/// [`crate::source::SKIP_MESSAGES_KEPT`] for skipped rows: a log of millions of one-row dwells
/// holds ten messages, not millions.
pub const REJECTED_MESSAGES_KEPT: usize = 10;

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
    /// The first [`REJECTED_MESSAGES_KEPT`] messages of the dwells rejected in lenient mode (too
    /// short, gap); `dwells_rejected_count` says how many there were.
    pub dwells_rejected: Vec<String>,
    /// Dwells rejected in lenient mode, all of them.
    pub dwells_rejected_count: usize,
    /// The rejected dwells by reason (only reasons that occurred).
    pub dwells_rejected_reasons: std::collections::BTreeMap<String, usize>,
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
    /// The two rate columns of a two-column run (`--rate-column X,Y`), first and second axis;
    /// not in the JSON otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channels: Option<Vec<String>>,
    /// What was read.
    pub input: InputReport,
}

/// A gap longer than this inside a run of one label is a cycle boundary, not missing data: twice
/// the longest move (a re-homing turn may take two moves' time), at least 30 s, and never less
/// than the `--max-gap` accepted inside a dwell.
fn label_split_gap_s(cyclogram: &Cyclogram) -> f64 {
    (2.0 * cyclogram.move_s().max).max(30.0)
}

pub(crate) fn make_segmenter(
    options: &ProcessOptions,
    layout: &LogLayout,
    path: &str,
) -> Result<(Box<dyn Segmenter>, SegmentationMode), InputError> {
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
            SegmentationMode::Label,
        )),
        S::Label => Err(InputError::file(
            path,
            InputErrorKind::MissingColumn(columns::POSITION.into()),
        )),
        S::Table if layout.has_table_angles => Ok((
            Box::new(TableSegmenter::new(
                &options.cyclogram,
                options.segment.table,
                path,
            )?),
            SegmentationMode::Table,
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
            SegmentationMode::Inferred,
        )),
    }
}
