//! Errors of the noise analysis.

/// What went wrong in an Allan-family analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AllanError {
    /// The record is too short for the statistic: `got` samples, `need` at least.
    #[error("record too short: {got} samples, need at least {need}")]
    TooFewSamples {
        /// Samples in the record.
        got: usize,
        /// Minimum needed.
        need: usize,
    },
    /// A sample is NaN or infinite (0-based index into the record).
    #[error("sample {index} is not a finite number")]
    NonFinite {
        /// 0-based sample index.
        index: usize,
    },
    /// The sample interval is not a positive finite number of seconds.
    #[error("sample interval tau0 = {tau0_s} s is not a positive finite number")]
    BadTau0 {
        /// The interval given, s.
        tau0_s: f64,
    },
    /// A requested averaging time is not usable.
    #[error("tau = {tau_s} s: {reason}")]
    BadTau {
        /// The averaging time asked for, s.
        tau_s: f64,
        /// Why it cannot be used.
        reason: String,
    },
    /// A tau specification could not be parsed.
    #[error("bad tau set {spec:?}: {reason}")]
    BadTauSpec {
        /// The text given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A confidence level outside (0, 1).
    #[error("confidence level {0} is not in (0, 1)")]
    BadConfidence(f64),
    /// Gap positions that do not describe the record.
    #[error("bad gaps: {reason}")]
    BadGaps {
        /// What is wrong.
        reason: String,
    },
    /// A deviation that is not a finite number: the record's values or its length overflow the
    /// sums of squared differences (`f64` tops out near 1.8e308).
    #[error("the {kind} at tau = {tau_s:e} s is not a finite number (the values overflow the statistics)")]
    NonFiniteDeviation {
        /// The statistic's name.
        kind: &'static str,
        /// The averaging time, s.
        tau_s: f64,
    },
    /// The noise fit has too few usable points.
    #[error("noise fit: {got} usable tau points, need at least {need}")]
    FitTooFewPoints {
        /// Usable points.
        got: usize,
        /// Needed.
        need: usize,
    },
}
