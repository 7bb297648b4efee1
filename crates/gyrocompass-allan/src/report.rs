//! The document of one analysis, as `gyrocompass allan --format json` writes it and the Python
//! package returns it: the rows in output units, the noise type smoothed over neighbouring taus,
//! and the fit if asked. Built here, from the analysis's rows, so that every caller gives the
//! same numbers.

use serde::Serialize;

use gyrocompass_core::units::S_PER_H;

use crate::analysis::TauRow;
use crate::deviation::Kind;
use crate::fit::NoiseFit;
use crate::noise_id;

/// The JSON document of an analysis (docs/allan.md).
#[derive(Debug, Clone, Serialize)]
pub struct AllanReport {
    /// The statistic's name (`oadev`, …).
    pub kind: &'static str,
    /// Unit of the deviations: `dph` (TDEV `deg`), or `raw` (TDEV `s`) for values not converted.
    pub unit: &'static str,
    /// Sample interval, s.
    pub tau0_s: f64,
    /// Samples analysed.
    pub n_samples: usize,
    /// Gaps in the record (stretches − 1).
    pub n_gaps: usize,
    /// Log rows left out because the table was moving (empty `position`).
    pub rows_moving: u64,
    /// One row per averaging time.
    pub taus: Vec<AllanRow>,
    /// The IEEE 952 fit, if asked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<NoiseFit>,
}

/// One averaging time of [`AllanReport`], in output units.
#[derive(Debug, Clone, Serialize)]
pub struct AllanRow {
    /// Averaging time, s.
    pub tau_s: f64,
    /// Averaging factor.
    pub m: usize,
    /// Terms in the estimator.
    pub n_terms: usize,
    /// The deviation.
    pub deviation: f64,
    /// Lower one-sigma confidence limit.
    pub ci_low: f64,
    /// Upper one-sigma confidence limit.
    pub ci_high: f64,
    /// Lower limit at the extra confidence level, if asked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ci95_low: Option<f64>,
    /// Upper limit at the extra confidence level, if asked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ci95_high: Option<f64>,
    /// Equivalent degrees of freedom.
    pub edf: f64,
    /// Identified noise α at this tau.
    pub noise_alpha: Option<i32>,
    /// α smoothed over neighbouring taus (`noise_id::smoothed_alphas`).
    pub noise_alpha_smoothed: Option<i32>,
    /// The smoothed type's name, power law and gyro noise.
    pub noise: &'static str,
}

/// What the record was, besides its rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordSummary {
    /// Sample interval, s.
    pub tau0_s: f64,
    /// Samples analysed.
    pub n_samples: usize,
    /// Gaps in the record.
    pub n_gaps: usize,
    /// Log rows left out (table moving).
    pub rows_moving: u64,
    /// Whether the values were left in their own units (`--unit raw`).
    pub raw_units: bool,
}

impl AllanReport {
    /// The document of `rows` of `kind`: TDEV, which comes out in phase units (°/h·s), is given
    /// in degrees unless the units are raw.
    pub fn new(kind: Kind, record: RecordSummary, rows: &[TauRow], fit: Option<NoiseFit>) -> Self {
        let unit = match (record.raw_units, kind == Kind::Tdev) {
            (true, true) => "s",
            (true, false) => "raw",
            (false, true) => "deg",
            (false, false) => "dph",
        };
        let scale = if kind == Kind::Tdev && !record.raw_units {
            1.0 / S_PER_H
        } else {
            1.0
        };
        let taus_s: Vec<f64> = rows.iter().map(|r| r.tau_s).collect();
        let alphas: Vec<Option<i32>> = rows.iter().map(|r| r.noise_alpha).collect();
        let smoothed = noise_id::smoothed_alphas(&taus_s, &alphas);
        Self {
            kind: kind.name(),
            unit,
            tau0_s: record.tau0_s,
            n_samples: record.n_samples,
            n_gaps: record.n_gaps,
            rows_moving: record.rows_moving,
            taus: rows
                .iter()
                .zip(smoothed)
                .map(|(r, a)| AllanRow::new(r, scale, a))
                .collect(),
            fit,
        }
    }
}

impl AllanRow {
    fn new(r: &TauRow, scale: f64, noise_alpha_smoothed: Option<i32>) -> Self {
        Self {
            tau_s: r.tau_s,
            m: r.m,
            n_terms: r.n_terms,
            deviation: r.deviation * scale,
            ci_low: r.ci_low * scale,
            ci_high: r.ci_high * scale,
            ci95_low: r.ci_extra.map(|c| c.0 * scale),
            ci95_high: r.ci_extra.map(|c| c.1 * scale),
            edf: r.edf,
            noise_alpha: r.noise_alpha,
            noise_alpha_smoothed,
            noise: noise_id::noise_label(noise_alpha_smoothed),
        }
    }
}
