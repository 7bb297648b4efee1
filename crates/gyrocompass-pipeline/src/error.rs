//! Errors of reading and segmenting logs: every one names the file, and the line and column
//! where they apply, so that the command line can print `file:line:column: message`.

use std::fmt;

/// Where in the input an error is.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// The file as given on the command line.
    pub path: String,
    /// 1-based line, if the error is at one line.
    pub line: Option<u64>,
    /// 1-based column (field number), if the error is in one field.
    pub column: Option<usize>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.path)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        Ok(())
    }
}

pub use gyrocompass_core::text::Num;

/// What is wrong with the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InputErrorKind {
    /// The file could not be opened or read.
    #[error("{0}")]
    Io(String),
    /// No header or no data rows.
    #[error("the file is empty (no header or no data rows)")]
    Empty,
    /// A required column is not in the header.
    #[error("missing column {0}")]
    MissingColumn(String),
    /// More than one rate column and none chosen.
    #[error("more than one rate column ({0}): choose one with --rate-column")]
    AmbiguousRate(String),
    /// The rate column's unit cannot be told from its name.
    #[error("unknown unit of rate column {0:?}: name it rate_dph/rate_dps/rate_radps or give --rate-unit dph|dps|radps")]
    UnknownUnit(String),
    /// A column appears twice in the header.
    #[error("column {0} appears twice in the header")]
    DuplicateColumn(String),
    /// A required field is empty.
    #[error("empty field in column {0}")]
    EmptyField(String),
    /// A field is not a number.
    #[error("column {column}: {text:?} is not a number")]
    NotANumber {
        /// The column's name.
        column: String,
        /// The offending text.
        text: String,
    },
    /// NaN or infinity.
    #[error("column {0}: NaN or infinite value")]
    NonFinite(String),
    /// Time equal to the previous row's.
    #[error("duplicate time {} s (same as the previous row)", Num(*time_s))]
    DuplicateTime {
        /// The repeated time.
        time_s: f64,
    },
    /// Time smaller than the previous row's.
    #[error("time goes backwards: {} s after {} s", Num(*time_s), Num(*previous_s))]
    TimeNotIncreasing {
        /// This row's time.
        time_s: f64,
        /// The previous row's time.
        previous_s: f64,
    },
    /// A label not in the cyclogram.
    #[error("unknown position label {label:?} (the cyclogram has {known})")]
    UnknownLabel {
        /// The label found.
        label: String,
        /// The known labels, comma-separated.
        known: String,
    },
    /// Wrong number of fields or broken quoting.
    #[error("malformed CSV: {0}")]
    Csv(String),
    /// A dwell too short to use.
    #[error("dwell {label} from {start_s} s to {end_s} s has {duration_s:.1} s of samples, less than --min-dwell {min_s} s")]
    DwellTooShort {
        /// The dwell's label.
        label: String,
        /// Start time, s.
        start_s: f64,
        /// End time, s.
        end_s: f64,
        /// Duration covered by its samples, s.
        duration_s: f64,
        /// The minimum.
        min_s: f64,
    },
    /// A time gap inside a dwell.
    #[error("gap in time inside dwell {label}: {gap_s} s between samples at {from_s} s and {to_s} s (sampling interval {interval_s} s){}", gap_hint(.max_gap_s))]
    GapInDwell {
        /// The dwell's label.
        label: String,
        /// Time before the gap, s.
        from_s: f64,
        /// Time after the gap, s.
        to_s: f64,
        /// Gap length, s.
        gap_s: f64,
        /// The dwell's typical sampling interval, s.
        interval_s: f64,
        /// The `--max-gap` in force, s (`None`: no gap is accepted).
        max_gap_s: Option<f64>,
    },
    /// A dwell's reduced value or spread is not a finite number: its rates are so large that
    /// the sums overflow double precision (e.g. a wrong `--rate-scale`). Written as `null` it
    /// would break the JSON's promise of a number, so the dwell is refused.
    #[error("dwell {label} from {start_s} s to {end_s} s (lines {}–{}): its {quantity} is {value}, not a finite number: the rates are too large to reduce (check the rate unit and --rate-scale)", .lines[0], .lines[1])]
    NonFiniteDwell {
        /// The dwell's label.
        label: String,
        /// First sample time used, s.
        start_s: f64,
        /// Last sample time, s.
        end_s: f64,
        /// First and last line of the dwell's samples used.
        lines: [u64; 2],
        /// The quantity: `value`, `raw spread`, `reduced spread` or `σ of the value`.
        quantity: &'static str,
        /// Its value (±inf or NaN).
        value: f64,
    },
    /// A cycle misses positions of the cyclogram.
    #[error("cycle {cycle} of series {series} is missing position {missing} before {found} (the cyclogram order is {order})")]
    MissingPosition {
        /// Series number (from 1).
        series: usize,
        /// Cycle number within the series (from 1).
        cycle: usize,
        /// The label expected.
        missing: String,
        /// The label found instead.
        found: String,
        /// The cyclogram sequence.
        order: String,
    },
    /// The log could not be segmented with confidence.
    #[error("cannot segment the log: {0}")]
    Segmentation(String),
    /// The log has no usable dwell.
    #[error("no dwells found (no rows with a position label or steady table reading)")]
    NoDwells,
    /// Dwells were found, but every one was rejected (lenient mode).
    #[error("no usable dwells: {found} found, all rejected: {reasons}; the first: {first}")]
    DwellsRejected {
        /// Dwells found by the segmentation.
        found: usize,
        /// How many were rejected for what, e.g. `24 for a gap in time (see --max-gap)`.
        reasons: String,
        /// The first rejection's message.
        first: String,
    },
    /// Other invalid content.
    #[error("{0}")]
    Invalid(String),
}

/// The remedy named in a gap error.
fn gap_hint(max_gap_s: &Option<f64>) -> String {
    match max_gap_s {
        None => "; accept gaps with --max-gap SECONDS".to_string(),
        Some(m) => format!(", longer than --max-gap {m} s"),
    }
}

/// An input error with its location (boxed: errors are rare, results are hot).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{}", .0.location, .0.kind, .0.hint.as_deref().map_or(String::new(), |h| format!("; {h}")))]
pub struct InputError(Box<Inner>);

#[derive(Debug, Clone, PartialEq)]
struct Inner {
    location: Location,
    kind: InputErrorKind,
    /// A likely cause found by looking at more than the error's own place, with its remedy.
    hint: Option<String>,
}

impl InputError {
    /// An error at a file as a whole.
    pub fn file(path: &str, kind: InputErrorKind) -> Self {
        Self::new(
            Location {
                path: path.to_string(),
                line: None,
                column: None,
            },
            kind,
        )
    }

    /// An error at a line (and column) of a file.
    pub fn at(path: &str, line: u64, column: Option<usize>, kind: InputErrorKind) -> Self {
        Self::new(
            Location {
                path: path.to_string(),
                line: Some(line),
                column,
            },
            kind,
        )
    }

    /// An error at a location.
    pub fn new(location: Location, kind: InputErrorKind) -> Self {
        Self(Box::new(Inner {
            location,
            kind,
            hint: None,
        }))
    }

    /// The error with a hint appended to its message (`…; hint`).
    pub fn with_hint(mut self, hint: String) -> Self {
        self.0.hint = Some(hint);
        self
    }

    /// Where.
    pub fn location(&self) -> &Location {
        &self.0.location
    }

    /// Where, to amend.
    pub fn location_mut(&mut self) -> &mut Location {
        &mut self.0.location
    }

    /// What.
    pub fn kind(&self) -> &InputErrorKind {
        &self.0.kind
    }
}
