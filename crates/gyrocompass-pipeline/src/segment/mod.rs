//! Segmentation: cutting a stream of samples into dwells, one static position each.
//!
//! Three segmenters share one interface ([`Segmenter`]): by the `position` labels
//! ([`label::LabelSegmenter`]), by the indexer's angle readings ([`table::TableSegmenter`]), and
//! inferred from the rate itself and the cyclogram's timing ([`inferred::InferredSegmenter`]).
//! Each dwell says how it was found ([`SegmentationMode`]). Moves and settling rows are not part of
//! any dwell; they are counted, never silently dropped.

pub mod inferred;
pub mod label;
pub mod table;

use crate::error::InputError;
use crate::source::{Sample, SampleRun};
use inferred::InferredEvidence;

/// How a dwell was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SegmentationMode {
    /// From the `position` column.
    Label,
    /// From the `table_azimuth_deg` / `table_elevation_deg` readings.
    Table,
    /// Inferred from the rate and the cyclogram's timing.
    Inferred,
}

impl SegmentationMode {
    /// The mode's name as in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            SegmentationMode::Label => "label",
            SegmentationMode::Table => "table",
            SegmentationMode::Inferred => "inferred",
        }
    }
}

/// The samples of one dwell before reduction.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawDwell {
    /// Index of the position in the cyclogram's labels.
    pub position: usize,
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// Rates, °/h.
    pub rates_dph: Vec<f64>,
    /// Line of each sample.
    pub lines: Vec<u64>,
    /// Sum and count of the temperature readings.
    pub temperature_sum_c: f64,
    /// Number of temperature readings.
    pub temperature_count: u64,
    /// Run identifier index of the dwell's first sample.
    pub run: Option<usize>,
    /// Sums of the tilt readings and their count (see [`TiltSums`]).
    pub tilt: TiltSums,
}

/// Sums of a dwell's tilt readings: the mean of each column over the samples that have it, as
/// the temperature.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TiltSums {
    /// Sensor of the readings (`None` while no sample had one).
    pub kind: Option<crate::source::TiltColumns>,
    /// Sums of the two readings (along, cross in m/s²; or x, y in degrees).
    pub sum: [f64; 2],
    /// Samples summed.
    pub count: u64,
}

impl TiltSums {
    /// Adds one reading.
    #[inline]
    pub fn push(&mut self, reading: &crate::source::TiltReading) {
        use crate::source::{TiltColumns, TiltReading};
        let (kind, a, b) = match *reading {
            TiltReading::Accel {
                along_mps2,
                cross_mps2,
            } => (TiltColumns::Accel, along_mps2, cross_mps2),
            TiltReading::Base { x_deg, y_deg } => (TiltColumns::Inclinometer, x_deg, y_deg),
        };
        self.kind = Some(kind);
        self.sum[0] += a;
        self.sum[1] += b;
        self.count += 1;
    }

    /// The mean reading, `None` without readings.
    pub fn mean(&self) -> Option<(crate::source::TiltColumns, [f64; 2])> {
        let n = self.count as f64;
        self.kind
            .filter(|_| self.count > 0)
            .map(|k| (k, [self.sum[0] / n, self.sum[1] / n]))
    }
}

impl RawDwell {
    /// An empty dwell at a position.
    pub fn new(position: usize) -> Self {
        Self {
            position,
            ..Self::default()
        }
    }

    /// An empty dwell at a position with room for `capacity` samples.
    pub fn with_capacity(position: usize, capacity: usize) -> Self {
        Self {
            position,
            times_s: Vec::with_capacity(capacity),
            rates_dph: Vec::with_capacity(capacity),
            lines: Vec::with_capacity(capacity),
            ..Self::default()
        }
    }

    /// This dwell's buffers emptied for a new dwell at `position` with room for `capacity`
    /// samples.
    pub fn reused(mut self, position: usize, capacity: usize) -> Self {
        for v in [&mut self.times_s, &mut self.rates_dph] {
            v.clear();
            v.reserve(capacity);
        }
        self.lines.clear();
        self.lines.reserve(capacity);
        Self {
            position,
            times_s: self.times_s,
            rates_dph: self.rates_dph,
            lines: self.lines,
            ..Self::default()
        }
    }

    /// Adds a sample.
    #[inline]
    pub fn push(&mut self, s: &Sample) {
        if self.times_s.is_empty() {
            self.run = s.run;
        }
        self.times_s.push(s.time_s);
        self.rates_dph.push(s.rate_dph);
        self.lines.push(s.line);
        if let Some(t) = s.temperature_c {
            self.temperature_sum_c += t;
            self.temperature_count += 1;
        }
        if let Some(t) = &s.tilt {
            self.tilt.push(t);
        }
    }

    /// Appends samples `from..to` of a run (none of them has a tilt reading), as
    /// [`RawDwell::push`] of each would.
    pub fn extend(&mut self, run: &SampleRun, from: usize, to: usize) {
        if self.times_s.is_empty() {
            self.run = run.head.run;
        }
        self.times_s.extend_from_slice(&run.times_s[from..to]);
        self.rates_dph.extend_from_slice(&run.rates_dph[from..to]);
        self.lines.extend_from_slice(&run.lines[from..to]);
        if !run.temperatures_c.is_empty() {
            for t in run.temperatures_c[from..to].iter().filter(|t| !t.is_nan()) {
                self.temperature_sum_c += t;
                self.temperature_count += 1;
            }
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times_s.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.times_s.is_empty()
    }
}

/// A dwell found by a segmenter, with how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundDwell {
    /// The samples.
    pub dwell: RawDwell,
    /// How it was found.
    pub mode: SegmentationMode,
    /// For inferred dwells, the evidence they were found on.
    pub evidence: Option<InferredEvidence>,
}

impl FoundDwell {
    /// The evidence as text (`segmentation_note` in the JSON; empty without evidence).
    pub fn note(&self) -> String {
        self.evidence
            .as_ref()
            .map_or_else(String::new, ToString::to_string)
    }
}

/// A segmenter: fed samples in time order, yields dwells as they end.
pub trait Segmenter {
    /// Feeds one sample; returns the dwells that this sample completed (usually none).
    fn push(&mut self, sample: &Sample, out: &mut Vec<FoundDwell>) -> Result<(), InputError>;
    /// Takes samples `from..to` of `run` right after sample `from − 1` of it was pushed, as far
    /// as they continue what that sample started without ending a dwell, and returns how many
    /// it took: their pushes would have changed nothing but the dwell's samples and counts. The
    /// caller pushes the next one ([`Segmenter::push`]). By default none is taken.
    fn extend(&mut self, run: &SampleRun, from: usize, to: usize) -> usize {
        let _ = (run, from, to);
        0
    }
    /// Takes back a dwell it found, once reduced, to hold a later one in its buffers; by
    /// default it is dropped.
    fn recycle(&mut self, dwell: RawDwell) {
        drop(dwell);
    }
    /// Ends the stream (end of a file or of a series) and returns what is left.
    fn finish(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError>;
    /// Rows that belonged to no dwell (moves, settling, unsteady readings).
    fn rows_outside_dwells(&self) -> u64;
}
