//! Samples from columns held in memory (the Python package's arrays, a data frame's columns):
//! a [`SampleSource`] that checks every row as the log reader does — finite time and rate, the
//! rate limit, strictly increasing time, known position labels — with the same error kinds and
//! messages, so that an array and the log holding the same numbers give the same report.
//!
//! A row is named `NAME:ROW:COLUMN` in messages: `ROW` is the 1-based row (array index + 1),
//! `COLUMN` the 1-based place of the column among those given, in the log's column order
//! (`time_s`, the rate, `position`, `table_azimuth_deg`, `table_elevation_deg`, `run`,
//! `temperature_c`, then the tilt pair: `accel_along_mps2`, `accel_cross_mps2` or
//! `base_tilt_x_deg`, `base_tilt_y_deg`). A NaN in an optional numeric column is an empty field.
//! The tilt pair follows the log's rules with its messages: both columns of a pair and one pair
//! only, and on each row both values or neither, each within its sensor's range.

use gyrocompass_core::units::RateUnit;
use gyrocompass_pipeline::source::{
    columns, LogLayout, Sample, SampleSource, SkipLog, TiltColumns,
};

use crate::log::{excerpt, tilt_columns, tilt_pair, MAX_ABS_RATE_DPH};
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
    /// Accelerometer on the mount along the sensitive axis, m/s² (a pair with
    /// `accel_cross_mps2`).
    pub accel_along_mps2: Option<&'a [f64]>,
    /// Accelerometer on the mount, horizontal 90° clockwise of the sensitive axis, m/s².
    pub accel_cross_mps2: Option<&'a [f64]>,
    /// Inclinometer on the base towards θ = 0, degrees (a pair with `base_tilt_y_deg`).
    pub base_tilt_x_deg: Option<&'a [f64]>,
    /// Inclinometer on the base towards θ = 90°, degrees.
    pub base_tilt_y_deg: Option<&'a [f64]>,
}

/// The tilt pair given: its sensor, and each column's values, place and name.
#[derive(Debug, Clone, Copy)]
struct TiltArrays<'a> {
    kind: TiltColumns,
    values: [&'a [f64]; 2],
    places: [usize; 2],
    names: [&'static str; 2],
}

/// The place of each column given (1-based), in the log's column order.
fn places(c: &Columns<'_>) -> Places {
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
    let tilt = [
        (columns::ACCEL_ALONG_MPS2, c.accel_along_mps2),
        (columns::ACCEL_CROSS_MPS2, c.accel_cross_mps2),
        (columns::BASE_TILT_X_DEG, c.base_tilt_x_deg),
        (columns::BASE_TILT_Y_DEG, c.base_tilt_y_deg),
    ]
    .map(|(name, v)| (name, v.is_some().then(|| next(true))));
    Places {
        position,
        table_azimuth,
        table_elevation,
        temperature,
        tilt,
    }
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
    places: Places,
    tilt: Option<TiltArrays<'a>>,
}

/// Place of each column among those given (1-based), in the log's column order.
#[derive(Debug, Clone, Copy)]
struct Places {
    position: usize,
    table_azimuth: usize,
    table_elevation: usize,
    temperature: usize,
    /// The tilt columns given, in the log's order, each with its place.
    tilt: [(&'static str, Option<usize>); 4],
}

impl<'a> ArraySource<'a> {
    /// A source named `name` over `columns`; `labels` are the cyclogram's position labels and
    /// `rate_scale` multiplies the rate first (as `--rate-scale`). In `lenient` mode bad rows are
    /// counted skips.
    ///
    /// # Errors
    /// [`InputErrorKind::Invalid`] for columns of different lengths, one column of a tilt pair
    /// without the other or both pairs, or an index of `run` beyond `run_names`,
    /// [`InputErrorKind::Empty`] for no rows.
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
            (
                columns::ACCEL_ALONG_MPS2,
                columns.accel_along_mps2.map(<[_]>::len),
            ),
            (
                columns::ACCEL_CROSS_MPS2,
                columns.accel_cross_mps2.map(<[_]>::len),
            ),
            (
                columns::BASE_TILT_X_DEG,
                columns.base_tilt_x_deg.map(<[_]>::len),
            ),
            (
                columns::BASE_TILT_Y_DEG,
                columns.base_tilt_y_deg.map(<[_]>::len),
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
        let places = places(&columns);
        let find = |column: &str| {
            places
                .tilt
                .iter()
                .find(|(name, _)| *name == column)
                .and_then(|&(_, place)| place)
        };
        let tilt = tilt_columns(name, &find)?.map(|(kind, a, b)| {
            let (names, values) = match kind {
                TiltColumns::Accel => (
                    [columns::ACCEL_ALONG_MPS2, columns::ACCEL_CROSS_MPS2],
                    [columns.accel_along_mps2, columns.accel_cross_mps2],
                ),
                TiltColumns::Inclinometer => (
                    [columns::BASE_TILT_X_DEG, columns::BASE_TILT_Y_DEG],
                    [columns.base_tilt_x_deg, columns.base_tilt_y_deg],
                ),
            };
            TiltArrays {
                kind,
                values: values.map(|v| v.unwrap_or_default()),
                places: [a, b],
                names,
            }
        });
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
            tilt_columns: tilt.map(|t| t.kind),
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
            places,
            tilt,
        })
    }

    /// Row `i` checked, as the log reader checks a parsed row.
    fn row(&mut self, i: usize) -> Result<Sample, InputError> {
        let c = self.columns;
        let line = i as u64 + 1;
        let at = |column: usize, kind| InputError::at(&self.name, line, Some(column), kind);
        let places = self.places;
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
        let tilt = match self.tilt {
            None => None,
            Some(t) => tilt_pair(
                t.kind,
                [
                    optional(Some(t.values[0]), t.places[0], t.names[0])?,
                    optional(Some(t.values[1]), t.places[1], t.names[1])?,
                ],
                t.names,
            )
            .map_err(|(second, kind)| at(t.places[usize::from(second)], kind))?,
        };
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
            tilt,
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
            accel_along_mps2: None,
            accel_cross_mps2: None,
            base_tilt_x_deg: None,
            base_tilt_y_deg: None,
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

    #[test]
    fn tilt_pairs_follow_the_log_rules() {
        use gyrocompass_pipeline::source::TiltReading;
        let labels = vec!["U1".to_string()];
        let t = [0.5, 1.5, 2.5, 3.5];
        let r = [1.0; 4];
        let along = [0.1, f64::NAN, 0.2, 200.0];
        let cross = [0.3, f64::NAN, f64::NAN, 0.0];
        let err = |c: Columns<'_>| {
            ArraySource::new("arrays", c, &labels, 1.0, false)
                .unwrap_err()
                .to_string()
        };
        let mut c = columns(&t, &r);
        c.accel_along_mps2 = Some(&along);
        let e = err(c);
        assert!(
            e.contains("has accel_along_mps2 but not accel_cross_mps2: tilt columns come in pairs"),
            "{e}"
        );
        c.accel_cross_mps2 = Some(&cross);
        c.base_tilt_x_deg = Some(&along);
        c.base_tilt_y_deg = Some(&cross);
        let e = err(c);
        assert!(e.contains("both accelerometer and inclinometer"), "{e}");
        c.base_tilt_x_deg = None;
        c.base_tilt_y_deg = None;
        c.temperature_c = Some(&r);
        let mut s = ArraySource::new("arrays", c, &labels, 1.0, false).unwrap();
        assert_eq!(s.layout().tilt_columns, Some(TiltColumns::Accel));
        assert_eq!(
            s.next_sample().unwrap().unwrap().tilt,
            Some(TiltReading::Accel {
                along_mps2: 0.1,
                cross_mps2: 0.3
            })
        );
        assert_eq!(s.next_sample().unwrap().unwrap().tilt, None);
        let e = s.next_sample().unwrap_err().to_string();
        assert!(e.starts_with("arrays:3:5: "), "{e}");
        assert!(e.contains("accel_cross_mps2"), "{e}");
        let mut c = columns(&t[3..], &r[3..]);
        c.accel_along_mps2 = Some(&along[3..]);
        c.accel_cross_mps2 = Some(&cross[3..]);
        let mut s = ArraySource::new("arrays", c, &labels, 1.0, false).unwrap();
        let e = s.next_sample().unwrap_err().to_string();
        assert!(e.starts_with("arrays:1:3: "), "{e}");
        assert!(
            e.contains("column accel_along_mps2: 200 m/s² is beyond"),
            "{e}"
        );
        let x = [95.0];
        let mut c = columns(&t[..1], &r[..1]);
        c.base_tilt_x_deg = Some(&cross[..1]);
        c.base_tilt_y_deg = Some(&x);
        let mut s = ArraySource::new("arrays", c, &labels, 1.0, false).unwrap();
        let e = s.next_sample().unwrap_err().to_string();
        assert!(e.starts_with("arrays:1:4: "), "{e}");
        assert!(e.contains("not within (−90°, 90°)"), "{e}");
    }
}
