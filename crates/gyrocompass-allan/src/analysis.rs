//! One call that turns a phase record into a table: deviation, noise type, EDF and confidence
//! limits at every averaging time of a set.

use rayon::prelude::*;

use crate::deviation::{self, Kind};
use crate::edf::{self, ONE_SIGMA};
use crate::error::AllanError;
use crate::noise_id::{self, Method};
use crate::phase::PhaseRecord;
use crate::taus::TauSet;

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The statistic.
    pub kind: Kind,
    /// The averaging times.
    pub taus: TauSet,
    /// A second confidence level besides one sigma (e.g. 0.95), if wanted.
    pub extra_confidence: Option<f64>,
}

/// One row of the result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TauRow {
    /// Averaging time, s.
    pub tau_s: f64,
    /// Averaging factor.
    pub m: usize,
    /// Terms in the estimator.
    pub n_terms: usize,
    /// The deviation.
    pub deviation: f64,
    /// Lower one-sigma (68.3 %) confidence limit.
    pub ci_low: f64,
    /// Upper one-sigma confidence limit.
    pub ci_high: f64,
    /// Limits at [`Options::extra_confidence`], if asked.
    pub ci_extra: Option<(f64, f64)>,
    /// Equivalent degrees of freedom.
    pub edf: f64,
    /// Identified noise α (`None` if the record is too short at this tau).
    pub noise_alpha: Option<i32>,
    /// How the noise was identified.
    pub noise_method: Option<Method>,
}

/// The noise assumed for the EDF when it cannot be identified: white FM (angle random walk),
/// the dominant gyro noise at short tau and the assumption under which Allan's tables are drawn.
pub const DEFAULT_ALPHA: i32 = 0;

/// Computes every row. `progress` is called with the work done, in phase points: half a record
/// per deviation and half per noise identification, so the total is `record.len() × number of
/// taus`.
pub fn analyse(
    record: &PhaseRecord,
    options: &Options,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<TauRow>, AllanError> {
    if let Some(level) = options.extra_confidence {
        if !(level > 0.0 && level < 1.0) {
            return Err(AllanError::BadConfidence(level));
        }
    }
    let n = record.len();
    let factors = options.taus.factors(
        options.kind,
        record.longest_segment().len(),
        record.tau0_s(),
    )?;
    if factors.is_empty() {
        return Err(AllanError::TooFewSamples {
            got: n,
            need: minimum_points(options.kind),
        });
    }
    let points: Vec<Option<deviation::DevPoint>> = if options.kind == Kind::Oadev {
        deviation::oadev_many(record, &factors, &|done| {
            progress(n as u64 * done as u64 / 2)
        })
    } else {
        factors
            .par_iter()
            .map(|&m| {
                let p = deviation::deviation(record, options.kind, m);
                progress(n as u64 / 2);
                p
            })
            .collect()
    };
    points
        .into_par_iter()
        .filter_map(|point| {
            let row = point.map(|p| finish_row(record, options, p));
            progress(n as u64 / 2);
            row
        })
        .collect::<Result<Vec<_>, _>>()
}

/// Planned number of rows (for a progress bar's length).
pub fn planned_rows(record: &PhaseRecord, options: &Options) -> Result<usize, AllanError> {
    Ok(options
        .taus
        .factors(
            options.kind,
            record.longest_segment().len(),
            record.tau0_s(),
        )?
        .len())
}

fn minimum_points(kind: Kind) -> usize {
    (1..).find(|&n| kind.max_m(n) >= 1).unwrap_or(usize::MAX)
}

/// One row; `Ok(None)` when the statistic has no term at this m.
pub fn row(
    record: &PhaseRecord,
    options: &Options,
    m: usize,
) -> Result<Option<TauRow>, AllanError> {
    deviation::deviation(record, options.kind, m)
        .map(|p| finish_row(record, options, p))
        .transpose()
}

/// Noise type, EDF and confidence limits for one computed deviation.
fn finish_row(
    record: &PhaseRecord,
    options: &Options,
    point: deviation::DevPoint,
) -> Result<TauRow, AllanError> {
    if !point.deviation.is_finite() {
        return Err(AllanError::NonFiniteDeviation {
            kind: options.kind.name(),
            tau_s: point.tau_s,
        });
    }
    let m = point.m;
    let id = noise_id::identify(record, options.kind, m);
    let alpha = id.map_or(DEFAULT_ALPHA, |i| i.alpha);
    // Stretches separated by gaps are independent: their degrees of freedom add.
    let edf = record
        .segments()
        .filter(|r| deviation::term_count(r.len(), options.kind, m).is_some())
        .map(|r| edf::edf(options.kind, alpha, m, r.len()))
        .sum();
    let (ci_low, ci_high) = edf::confidence_interval(point.deviation, edf, ONE_SIGMA)?;
    let ci_extra = options
        .extra_confidence
        .map(|level| edf::confidence_interval(point.deviation, edf, level))
        .transpose()?;
    Ok(TauRow {
        tau_s: point.tau_s,
        m,
        n_terms: point.n_terms,
        deviation: point.deviation,
        ci_low,
        ci_high,
        ci_extra,
        edf,
        noise_alpha: id.map(|i| i.alpha),
        noise_method: id.map(|i| i.method),
    })
}
