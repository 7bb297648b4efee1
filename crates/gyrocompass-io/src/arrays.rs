//! Samples from columns held in memory (the Python package's arrays, a data frame's columns):
//! a [`SampleSource`] that checks every row as the log reader does — finite time and rate, the
//! rate limit, strictly increasing time, known position labels — with the same error kinds and
//! messages, so that an array and the log holding the same numbers give the same report.
//!
//! A row is named `NAME:ROW:COLUMN` in messages: `ROW` is the 1-based row (array index + 1),
//! `COLUMN` the 1-based place of the column among those given, in the log's column order
//! (`time_s`, the rate, `position`, `table_azimuth_deg`, `table_elevation_deg`, `run`,
//! `temperature_c`). A NaN in an optional numeric column is an empty field.

use gyrocompass_core::units::RateUnit;
use gyrocompass_pipeline::source::{columns, LogLayout, Sample, SampleSource, SkipLog};

use crate::log::{excerpt, MAX_ABS_RATE_DPH};
use crate::{InputError, InputErrorKind};

/// The columns of a record in memory; every given column has the length of `time_s`.
#[derive(Debug, Clone, Copy)]
pub struct Columns<'a> {
    /// Sample times, s.
    pub time_s: &'a [f64],
    /// Rates in `rate_unit`.
    pub rate: &'a [f64],
    /// Unit of `rate`: its column is named `rate_dph`, `rate_dps` or `rate_radps` after it.
    pub rate_unit: RateUnit,
    /// Dwell labels (`None`: the table moves), each one of the cyclogram's labels.
    pub position: Option<&'a [Option<String>]>,
    /// Indexer readings θ, degrees.
    pub table_azimuth_deg: Option<&'a [f64]>,
    /// Indexer elevations, degrees.
    pub table_elevation_deg: Option<&'a [f64]>,
    /// Run identifiers: indices into `run_names`.
    pub run: Option<&'a [usize]>,
    /// The run identifiers' names, in order of appearance.
    pub run_names: &'a [String],
    /// Temperatures, °C.
    pub temperature_c: Option<&'a [f64]>,
}

/// A [`SampleSource`] over [`Columns`].
#[derive(Debug)]
pub struct ArraySource<'a> {
    name: String,
    columns: Columns<'a>,
    labels: &'a [String],
    layout: LogLayout,
    rate_factor: f64,
    lenient: bool,
    next: usize,
    last_time_s: Option<f64>,
    skipped: SkipLog,
    runs: Vec<String>,
}

/// Place of each column among those given (1-based), in the log's column order.
#[derive(Debug, Clone, Copy)]
struct Places {
    position: usize,
    table_azimuth: usize,
    table_elevation: usize,
    temperature: usize,
}

impl<'a> ArraySource<'a> {
    /// A source named `name` over `columns`; `labels` are the cyclogram's position labels and
    /// `rate_scale` multiplies the rate first (as `--rate-scale`). In `lenient` mode bad rows are
    /// counted skips.
    ///
    /// # Errors
    /// [`InputErrorKind::Invalid`] for columns of different lengths or an index of `run`
    /// beyond `run_names`, [`InputErrorKind::Empty`] for no rows.
    pub fn new(
        name: &str,
        columns: Columns<'a>,
        labels: &'a [String],
        rate_scale: f64,
        lenient: bool,
    ) -> Result<Self, InputError> {
        let n = columns.time_s.len();
        let invalid = |what: String| InputError::file(name, InputErrorKind::Invalid(what));
        let rate_column = match columns.rate_unit {
            RateUnit::Dph => columns::RATE_DPH,
            RateUnit::Dps => columns::RATE_DPS,
            RateUnit::Radps => columns::RATE_RADPS,
        };
        let lengths = [
            (rate_column, Some(columns.rate.len())),
            (columns::POSITION, columns.position.map(<[_]>::len)),
            (
                columns::TABLE_AZIMUTH_DEG,
                columns.table_azimuth_deg.map(<[_]>::len),
            ),
            (
                columns::TABLE_ELEVATION_DEG,
                columns.table_elevation_deg.map(<[_]>::len),
            ),
            (columns::RUN, columns.run.map(<[_]>::len)),
            (
                columns::TEMPERATURE_C,
                columns.temperature_c.map(<[_]>::len),
            ),
        ];
        for (column, len) in lengths {
            if let Some(len) = len.filter(|&l| l != n) {
                return Err(invalid(format!(
                    "column {column} has {len} rows where {} has {n}",
                    columns::TIME_S
                )));
            }
        }
        if n == 0 {
            return Err(InputError::file(name, InputErrorKind::Empty));
        }
        if let Some(run) = columns.run {
            if let Some(bad) = run.iter().find(|&&r| r >= columns.run_names.len()) {
                return Err(invalid(format!(
                    "run index {bad} beyond the {} run names",
                    columns.run_names.len()
                )));
            }
        }
        if !(rate_scale.is_finite() && rate_scale != 0.0) {
            return Err(invalid(
                "the rate scale must be a finite non-zero number".into(),
            ));
        }
        let layout = LogLayout {
            time_column: columns::TIME_S.into(),
            rate_column: rate_column.into(),
            rate_unit: columns.rate_unit.name().into(),
            has_position: columns.position.is_some(),
            has_table_angles: columns.table_azimuth_deg.is_some()
                && columns.table_elevation_deg.is_some(),
            has_run: columns.run.is_some(),
            has_temperature: columns.temperature_c.is_some(),
            ignored_columns: Vec::new(),
            tilt_columns: None,
        };
        Ok(Self {
            name: name.to_string(),
            columns,
            labels,
            layout,
            rate_factor: rate_scale * columns.rate_unit.to_dph_factor(),
            lenient,
            next: 0,
            last_time_s: None,
            skipped: SkipLog::default(),
            runs: Vec::new(),
        })
    }

    fn places(&self) -> Places {
        let c = &self.columns;
        let mut place = 2;
        let mut next = |present: bool| {
            if present {
                place += 1;
            }
            place
        };
        let position = next(c.position.is_some());
        let table_azimuth = next(c.table_azimuth_deg.is_some());
        let table_elevation = next(c.table_elevation_deg.is_some());
        next(c.run.is_some());
        let temperature = next(c.temperature_c.is_some());
        Places {
            position,
            table_azimuth,
            table_elevation,
            temperature,
        }
    }

    /// Row `i` checked, as the log reader checks a parsed row.
    fn row(&mut self, i: usize) -> Result<Sample, InputError> {
        let c = self.columns;
        let line = i as u64 + 1;
        let at = |column: usize, kind| InputError::at(&self.name, line, Some(column), kind);
        let places = self.places();
        let time_s = c.time_s[i];
        if !time_s.is_finite() {
            return Err(at(1, InputErrorKind::NonFinite(columns::TIME_S.into())));
        }
        let rate_dph = c.rate[i] * self.rate_factor;
        if !rate_dph.is_finite() {
            return Err(at(
                2,
                InputErrorKind::NonFinite(self.layout.rate_column.clone()),
            ));
        }
        if rate_dph.abs() > MAX_ABS_RATE_DPH {
            return Err(at(
                2,
                InputErrorKind::Invalid(format!(
                    "column {}: {} °/h is beyond ±{} °/h, where the reduction's sums of squares overflow",
                    excerpt(&self.layout.rate_column),
                    gyrocompass_core::text::Num(rate_dph),
                    gyrocompass_core::text::Num(MAX_ABS_RATE_DPH)
                )),
            ));
        }
        let position = match c.position.and_then(|p| p[i].as_deref()) {
            None | Some("") => None,
            Some(label) => match self.labels.iter().position(|l| l == label) {
                Some(k) => Some(k),
                None => {
                    return Err(at(
                        places.position,
                        InputErrorKind::UnknownLabel {
                            label: excerpt(label),
                            known: self.labels.join(", "),
                        },
                    ))
                }
            },
        };
        let optional = |values: Option<&[f64]>, place: usize, name: &str| match values {
            None => Ok(None),
            Some(v) if v[i].is_nan() => Ok(None),
            Some(v) if v[i].is_finite() => Ok(Some(v[i])),
            Some(_) => Err(at(place, InputErrorKind::NonFinite(name.into()))),
        };
        let table_azimuth_deg = optional(
            c.table_azimuth_deg,
            places.table_azimuth,
            columns::TABLE_AZIMUTH_DEG,
        )?;
        let table_elevation_deg = optional(
            c.table_elevation_deg,
            places.table_elevation,
            columns::TABLE_ELEVATION_DEG,
        )?;
        let temperature_c = optional(c.temperature_c, places.temperature, columns::TEMPERATURE_C)?;
        if let Some(previous_s) = self.last_time_s {
            let kind = if time_s == previous_s {
                Some(InputErrorKind::DuplicateTime { time_s })
            } else if time_s < previous_s {
                Some(InputErrorKind::TimeNotIncreasing { time_s, previous_s })
            } else {
                None
            };
            if let Some(kind) = kind {
                return Err(at(1, kind));
            }
        }
        let run = c.run.map(|r| {
            let name = &c.run_names[r[i]];
            match self.runs.iter().position(|known| known == name) {
                Some(k) => k,
                None => {
                    self.runs.push(name.clone());
                    self.runs.len() - 1
                }
            }
        });
        Ok(Sample {
            line,
            time_s,
            rate_dph,
            position,
            table_azimuth_deg,
            table_elevation_deg,
            run,
            temperature_c,
            tilt: None,
        })
    }
}

impl SampleSource for ArraySource<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn layout(&self) -> &LogLayout {
        &self.layout
    }

    fn next_sample(&mut self) -> Result<Option<Sample>, InputError> {
        while self.next < self.columns.time_s.len() {
            let i = self.next;
            self.next += 1;
            match self.row(i) {
                Ok(sample) => {
                    self.last_time_s = Some(sample.time_s);
                    return Ok(Some(sample));
                }
                Err(err) if self.lenient => self.skipped.record(&err),
                Err(err) => return Err(err),
            }
        }
        Ok(None)
    }

    fn runs(&self) -> &[String] {
        &self.runs
    }

    fn rows(&self) -> u64 {
        self.next as u64
    }

    fn skipped(&self) -> &SkipLog {
        &self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns<'a>(time_s: &'a [f64], rate: &'a [f64]) -> Columns<'a> {
        Columns {
            time_s,
            rate,
            rate_unit: RateUnit::Dph,
            position: None,
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: None,
            run_names: &[],
            temperature_c: None,
        }
    }

    #[test]
    fn rows_are_checked_like_log_rows() {
        let labels = vec!["U1".to_string()];
        let t = [0.5, 1.5, 1.5];
        let r = [1.0, 2.0, 3.0];
        let mut s = ArraySource::new("arrays", columns(&t, &r), &labels, 1.0, false).unwrap();
        assert_eq!(s.next_sample().unwrap().unwrap().time_s, 0.5);
        assert_eq!(s.next_sample().unwrap().unwrap().rate_dph, 2.0);
        let e = s.next_sample().unwrap_err().to_string();
        assert!(e.starts_with("arrays:3:1: duplicate time"), "{e}");

        let r = [1.0, f64::NAN, 3.0];
        let t = [0.5, 1.5, 2.5];
        let mut s = ArraySource::new("arrays", columns(&t, &r), &labels, 1.0, true).unwrap();
        let mut n = 0;
        while s.next_sample().unwrap().is_some() {
            n += 1;
        }
        assert_eq!((n, s.skipped().count, s.rows()), (2, 1, 3));
    }

    #[test]
    fn labels_and_lengths_are_checked() {
        let labels = vec!["U1".to_string()];
        let t = [0.5, 1.5];
        let r = [1.0, 2.0];
        let p = [Some("U1".to_string()), Some("U9".to_string())];
        let mut c = columns(&t, &r);
        c.position = Some(&p);
        let mut s = ArraySource::new("arrays", c, &labels, 1.0, false).unwrap();
        assert_eq!(s.next_sample().unwrap().unwrap().position, Some(0));
        let e = s.next_sample().unwrap_err().to_string();
        assert!(e.starts_with("arrays:2:3: unknown position label"), "{e}");
        let short = [1.0];
        let e = ArraySource::new("arrays", columns(&t, &short), &labels, 1.0, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("rate_dph has 1 rows where time_s has 2"), "{e}");
    }
}
