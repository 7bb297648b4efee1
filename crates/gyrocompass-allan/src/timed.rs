//! A static record from timed rate samples: the `(time_s, rate)` rows of a CSV log, whose
//! sample interval comes from the time column instead of `--rate-hz`.
//!
//! [`TimedRecord`] is pushed one sample at a time (a log of 10⁹ rows streams through it holding
//! one `f64` per sample, as [`SampleBuffer`] does), checks that the steps are uniform, records
//! whole-multiple steps as gaps when asked to, counts the rows left out (the table moving), and
//! [`TimedRecord::finish`] gives the values with τ0 as the mean step. The log reader itself is
//! `gyrocompass_io::log`: this crate takes the pairs, not the file.
//!
//! ```
//! use gyrocompass_allan::timed::TimedRecord;
//!
//! let mut record = TimedRecord::new(true);
//! for (i, rate_dph) in [0.1, -0.2, 0.3, 0.0, 0.2].into_iter().enumerate() {
//!     let time_s = if i < 3 { i as f64 } else { i as f64 + 2.0 }; // two samples missing
//!     record.push(time_s, rate_dph).unwrap();
//! }
//! let record = record.finish().unwrap();
//! assert_eq!(record.gaps, vec![3]);
//! assert_eq!(record.tau0_s, 1.0);
//! ```

use crate::input::{MAX_ABS_VALUE, MAX_SAMPLES};
use crate::phase::SampleBuffer;

/// Relative spread of a log's time steps accepted as uniform sampling: printed timestamps are
/// rounded to far less than 1 % of a step, while a missing sample is a 100 % jump.
pub const UNIFORM_STEP_REL_TOL: f64 = 0.01;

/// The position labels a static log may carry: the paper's six positions (a static record is
/// often one long dwell of a campaign log). A row with an empty label is the table moving.
pub const LOG_POSITION_LABELS: [&str; 6] = ["U1", "U2", "U3", "U4", "U5", "U6"];

/// Why timed samples do not make a static record. The caller adds where (file:line for a push,
/// the file for [`TimedRecord::finish`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimedError {
    /// A step that is not the sample interval (a gap without `gaps`, or non-uniform sampling).
    #[error(
        "time step {step_s} s after {prev_s} s differs from the sample interval {interval_s} s \
         ({}); the Allan statistics need uniform samples",
        if *.whole { "a gap: --gaps analyses the stretches between gaps" } else { "non-uniform sampling" }
    )]
    NotUniform {
        /// The step found, s.
        step_s: f64,
        /// The time before it, s.
        prev_s: f64,
        /// The sample interval (the first step), s.
        interval_s: f64,
        /// Whether the step is a whole multiple of the interval (a gap).
        whole: bool,
    },
    /// A time or rate that is NaN or infinite.
    #[error("time {time_s} s, rate {rate}: not a finite number")]
    NonFinite {
        /// The time, s.
        time_s: f64,
        /// The rate.
        rate: f64,
    },
    /// A rate so large that its squared differences overflow (the limit of the text reader).
    #[error("|rate| {rate:e} above {MAX_ABS_VALUE:e} overflows the statistics")]
    TooLarge {
        /// The rate.
        rate: f64,
    },
    /// More samples than [`MAX_SAMPLES`].
    #[error("more than {limit} samples, the most one analysis holds")]
    TooManySamples {
        /// The limit.
        limit: usize,
    },
    /// Too few samples to find the sample interval.
    #[error("{count} samples: need at least 3 to find the sample interval")]
    TooFew {
        /// Samples kept.
        count: usize,
    },
}

/// A static record being built from timed samples.
#[derive(Debug)]
pub struct TimedRecord {
    accept_gaps: bool,
    max_samples: usize,
    buf: SampleBuffer,
    first_s: Option<f64>,
    prev_s: f64,
    step_s: Option<f64>,
    gaps: Vec<usize>,
    gap_time_s: f64,
    rows_left_out: u64,
}

/// The finished record: the rates in push order (with one spare slot, so the phase record is
/// built in place), its sample interval and its gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct Timed {
    /// The rates, in the unit pushed.
    pub values: Vec<f64>,
    /// The sample interval: the mean step with the gaps left out, s.
    pub tau0_s: f64,
    /// Indices of the samples that follow a gap (`PhaseRecord::with_gaps`).
    pub gaps: Vec<usize>,
    /// Rows left out ([`TimedRecord::leave_out`]): the table moving.
    pub rows_left_out: u64,
}

impl TimedRecord {
    /// An empty record; with `accept_gaps`, steps that are whole multiples (≥ 2) of the interval
    /// are gaps instead of errors.
    pub fn new(accept_gaps: bool) -> Self {
        Self::with_max_samples(accept_gaps, MAX_SAMPLES)
    }

    /// [`TimedRecord::new`] with another sample limit than [`MAX_SAMPLES`] (tests, smaller
    /// machines).
    pub fn with_max_samples(accept_gaps: bool, max_samples: usize) -> Self {
        Self {
            accept_gaps,
            max_samples,
            buf: SampleBuffer::new(),
            first_s: None,
            prev_s: 0.0,
            step_s: None,
            gaps: Vec::new(),
            gap_time_s: 0.0,
            rows_left_out: 0,
        }
    }

    /// Samples kept so far.
    pub fn len(&self) -> usize {
        self.buf.len()
    }

    /// Whether no sample is kept yet.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Counts a row that is not part of the static record (the table moving). Its time is not
    /// used: an interior move leaves a gap.
    pub fn leave_out(&mut self) {
        self.rows_left_out += 1;
    }

    /// Adds one sample at `time_s` (increasing; the reader checks the order).
    pub fn push(&mut self, time_s: f64, rate: f64) -> Result<(), TimedError> {
        if !time_s.is_finite() || !rate.is_finite() {
            return Err(TimedError::NonFinite { time_s, rate });
        }
        if rate.abs() > MAX_ABS_VALUE {
            return Err(TimedError::TooLarge { rate });
        }
        if self.buf.len() >= self.max_samples {
            return Err(TimedError::TooManySamples {
                limit: self.max_samples,
            });
        }
        match (self.first_s, self.step_s) {
            (None, _) => self.first_s = Some(time_s),
            (Some(_), None) => self.step_s = Some(time_s - self.prev_s),
            (Some(_), Some(dt)) => {
                let this = time_s - self.prev_s;
                let missing = (this / dt).round();
                let whole =
                    missing >= 2.0 && (this - missing * dt).abs() <= UNIFORM_STEP_REL_TOL * dt;
                if self.accept_gaps && whole {
                    self.gaps.push(self.buf.len());
                    self.gap_time_s += this;
                } else if ((this - dt) / dt).abs() > UNIFORM_STEP_REL_TOL {
                    return Err(TimedError::NotUniform {
                        step_s: this,
                        prev_s: self.prev_s,
                        interval_s: dt,
                        whole,
                    });
                }
            }
        }
        self.prev_s = time_s;
        self.buf.push(rate);
        Ok(())
    }

    /// The record, with τ0 the mean step over the whole record (gaps left out), which is more
    /// precise than any one printed difference.
    pub fn finish(self) -> Result<Timed, TimedError> {
        let n = self.buf.len();
        let (Some(t0), Some(_)) = (self.first_s, self.step_s) else {
            return Err(TimedError::TooFew { count: n });
        };
        let tau0_s = (self.prev_s - t0 - self.gap_time_s) / (n - 1 - self.gaps.len()) as f64;
        Ok(Timed {
            values: self.buf.into_vec(1),
            tau0_s,
            gaps: self.gaps,
            rows_left_out: self.rows_left_out,
        })
    }
}

/// A static record from `(time_s, rate)` pairs, none left out; the error names the 0-based
/// index of the pair that is refused (`None` for the record as a whole).
pub fn from_pairs(
    pairs: impl IntoIterator<Item = (f64, f64)>,
    accept_gaps: bool,
) -> Result<Timed, (Option<usize>, TimedError)> {
    let mut record = TimedRecord::new(accept_gaps);
    for (i, (time_s, rate)) in pairs.into_iter().enumerate() {
        record.push(time_s, rate).map_err(|e| (Some(i), e))?;
    }
    record.finish().map_err(|e| (None, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(n: usize) -> impl Iterator<Item = (f64, f64)> {
        (0..n).map(|i| (i as f64 * 0.01, (i % 7) as f64))
    }

    #[test]
    fn mean_step_and_gaps() {
        let record = from_pairs(uniform(100), false).unwrap();
        assert_eq!(record.values.len(), 100);
        assert!(record.gaps.is_empty());
        // The mean of 99 printed steps of 0.01 s: within a few ulps of 0.01.
        const STEP_TOL: f64 = 1e-15;
        assert!((record.tau0_s - 0.01).abs() < STEP_TOL);

        let with_gap = || uniform(10).chain((13..20).map(|i| (i as f64 * 0.01, 1.0)));
        let (at, e) = from_pairs(with_gap(), false).unwrap_err();
        assert_eq!(at, Some(10));
        assert!(matches!(e, TimedError::NotUniform { whole: true, .. }));
        assert!(e.to_string().contains("--gaps"), "{e}");
        let record = from_pairs(with_gap(), true).unwrap();
        assert_eq!(record.gaps, vec![10]);
        assert!((record.tau0_s - 0.01).abs() < STEP_TOL);

        let jitter = [(0.0, 0.0), (1.0, 0.0), (2.5, 0.0)];
        let (_, e) = from_pairs(jitter, true).unwrap_err();
        assert!(e.to_string().contains("non-uniform sampling"), "{e}");
    }

    #[test]
    fn too_few_left_out_and_bounds() {
        let (at, e) = from_pairs(uniform(1), false).unwrap_err();
        assert_eq!((at, e), (None, TimedError::TooFew { count: 1 }));

        let mut record = TimedRecord::new(false);
        record.leave_out();
        uniform(5).for_each(|(t, r)| record.push(t, r).unwrap());
        assert_eq!(record.finish().unwrap().rows_left_out, 1);

        // A rate beyond the text reader's limit: its squared differences would overflow and
        // give NaN deviations.
        let (at, e) = from_pairs([(0.0, 0.0), (1.0, 1e300)], false).unwrap_err();
        assert_eq!((at, e), (Some(1), TimedError::TooLarge { rate: 1e300 }));
        let (_, e) = from_pairs([(0.0, f64::NAN)], false).unwrap_err();
        assert!(matches!(e, TimedError::NonFinite { .. }));

        // The sample limit (MAX_SAMPLES in use; a small one here): an endless stream, such as
        // a gzip bomb of CSV lines, stops at it.
        let mut record = TimedRecord::with_max_samples(false, 1000);
        let e = uniform(usize::MAX)
            .map(|(t, r)| record.push(t, r))
            .find_map(Result::err)
            .unwrap();
        assert_eq!(e, TimedError::TooManySamples { limit: 1000 });
        assert_eq!(record.len(), 1000);
    }
}
