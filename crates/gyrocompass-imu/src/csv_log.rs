//! Three-axis CSV logs: a time column, three gyro columns and optionally three accelerometer
//! columns.
//!
//! The syntax is the project's log syntax (`docs/log-format.md`): a header row, `#` comment lines,
//! `,` or another one-byte delimiter, quoted fields allowed, surrounding spaces allowed, `nan` and
//! `inf` rejected with file:line:column. Columns:
//! - time: `time_s` (or `--time-column`); without one, `--sample-rate-hz` makes the times;
//! - gyro: `--gyro-columns gx,gy,gz`, default: the header's `gx`, `gy`, `gz` columns with or
//!   without a unit suffix (`gx_dph`, `gx_dps`, `gx_radps`);
//! - accelerometer: `--accel-columns ax,ay,az`, default: `ax`, `ay`, `az` with or without a suffix
//!   (`ax_mps2`, `ax_g`); a log without them is a gyro-only record.
//!
//! A unit flag (`--gyro-unit`, `--accel-unit`) wins over a suffix; without either the column is
//! rejected rather than guessed.

use std::path::Path;

use gyrocompass_core::text::Excerpt;
use gyrocompass_core::units::RateUnit;
use nalgebra::Vector3;
use serde::Serialize;

use crate::error::ImuError;
use crate::record::{ImuRecord, RecordSource};

/// The longest line of a CSV IMU log, bytes: a file without line ends (a device such as
/// `/dev/zero`, binary data) is refused after this much, not read into memory whole.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Why [`TextGuard`] stopped the reading, at a 1-based line.
#[derive(Debug)]
struct NotText {
    line: u64,
    what: &'static str,
}

impl std::fmt::Display for NotText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}: {}", self.line, self.what)
    }
}

impl std::error::Error for NotText {}

/// A reader that fails on a NUL byte or a line longer than [`MAX_LINE_BYTES`].
struct TextGuard<R> {
    inner: R,
    line: u64,
    since_newline: usize,
}

impl<R: std::io::Read> std::io::Read for TextGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            let what = match b {
                b'\n' => {
                    self.line += 1;
                    self.since_newline = 0;
                    continue;
                }
                0 => "a NUL byte: binary data, not a CSV log",
                _ if self.since_newline >= MAX_LINE_BYTES => {
                    "a line longer than 1 MiB (not a CSV log?)"
                }
                _ => {
                    self.since_newline += 1;
                    continue;
                }
            };
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                NotText {
                    line: self.line,
                    what,
                },
            ));
        }
        Ok(n)
    }
}

/// The most characters of the header quoted in a message.
const HEADER_EXCERPT_CHARS: usize = 200;

/// Standard gravity, m/s² (CGPM 1901), for accelerometer columns in g.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// The unit of an accelerometer column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AccelUnit {
    /// Metres per second squared.
    Mps2,
    /// Standard gravities (9.80665 m/s²).
    G,
}

impl AccelUnit {
    /// The factor that turns a value in this unit into m/s².
    pub fn to_mps2_factor(self) -> f64 {
        match self {
            AccelUnit::Mps2 => 1.0,
            AccelUnit::G => STANDARD_GRAVITY_MPS2,
        }
    }

    /// The short name used on the command line and as a column suffix.
    pub fn name(self) -> &'static str {
        match self {
            AccelUnit::Mps2 => "mps2",
            AccelUnit::G => "g",
        }
    }

    /// Parses `mps2` or `g`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "mps2" => Some(AccelUnit::Mps2),
            "g" => Some(AccelUnit::G),
            _ => None,
        }
    }
}

/// How to read a three-axis CSV log.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvOptions {
    /// Field delimiter (one byte).
    pub delimiter: u8,
    /// The time column; `None` means `time_s` if present.
    pub time_column: Option<String>,
    /// Sample rate used to make times when the log has no time column, Hz.
    pub sample_rate_hz: Option<f64>,
    /// Gyro columns x, y, z; `None` means the header's `gx`, `gy`, `gz` (any unit suffix).
    pub gyro_columns: Option<[String; 3]>,
    /// Gyro unit; `None` means from the columns' suffix.
    pub gyro_unit: Option<RateUnit>,
    /// Accelerometer columns x, y, z; `None` means `ax`, `ay`, `az` if all three are present.
    pub accel_columns: Option<[String; 3]>,
    /// Accelerometer unit; `None` means from the columns' suffix.
    pub accel_unit: Option<AccelUnit>,
}

impl Default for CsvOptions {
    fn default() -> Self {
        Self {
            delimiter: b',',
            time_column: None,
            sample_rate_hz: None,
            gyro_columns: None,
            gyro_unit: None,
            accel_columns: None,
            accel_unit: None,
        }
    }
}

/// Finds the column called `base` or `base_<suffix>`; more than one match is ambiguous (None).
fn find_default(headers: &[String], base: &str) -> Option<String> {
    let prefix = format!("{base}_");
    let mut hits = headers
        .iter()
        .filter(|h| h.as_str() == base || h.starts_with(&prefix));
    let first = hits.next()?;
    hits.next().is_none().then(|| first.clone())
}

/// The unit suffix of a column name: the text after the last `_`.
fn suffix(name: &str) -> Option<&str> {
    name.rsplit_once('_').map(|(_, s)| s)
}

/// Resolves one unit for three columns: the flag, or a suffix shared by all three.
fn resolve_unit<U: Copy + PartialEq>(
    path: &Path,
    columns: &[String; 3],
    flag_value: Option<U>,
    parse: fn(&str) -> Option<U>,
    flag: &'static str,
    suffixes: &'static str,
) -> Result<U, ImuError> {
    if let Some(u) = flag_value {
        return Ok(u);
    }
    let mut unit = None;
    for c in columns {
        let found = suffix(c).and_then(parse);
        match (found, unit) {
            (None, _) => {
                return Err(ImuError::UnknownUnit {
                    path: path.to_path_buf(),
                    column: Excerpt::new(c).to_string(),
                    flag,
                    suffixes,
                })
            }
            (Some(u), None) => unit = Some(u),
            (Some(u), Some(prev)) if u != prev => {
                return Err(ImuError::UnknownUnit {
                    path: path.to_path_buf(),
                    column: Excerpt::new(c).to_string(),
                    flag,
                    suffixes,
                })
            }
            _ => {}
        }
    }
    unit.ok_or_else(|| ImuError::UnknownUnit {
        path: path.to_path_buf(),
        column: Excerpt::new(&columns[0]).to_string(),
        flag,
        suffixes,
    })
}

/// Reads a three-axis CSV log.
pub fn read(path: &Path, options: &CsvOptions) -> Result<ImuRecord, ImuError> {
    let file = std::fs::File::open(path).map_err(|source| ImuError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_from(std::io::BufReader::new(file), path, options)
}

/// Reads a three-axis CSV log from any reader; `path` only names the source in errors.
pub fn read_from<R: std::io::Read>(
    reader: R,
    path: &Path,
    options: &CsvOptions,
) -> Result<ImuRecord, ImuError> {
    let csv_error = |e: csv::Error| {
        let line = e.position().map_or(0, |p| p.line());
        let parse = |column: u64, message: String| ImuError::Parse {
            path: path.to_path_buf(),
            line,
            column,
            message,
        };
        match e.into_kind() {
            csv::ErrorKind::Io(source)
                if source.get_ref().is_some_and(|inner| inner.is::<NotText>()) =>
            {
                let inner = source.into_inner().expect("checked above");
                let not_text = inner.downcast::<NotText>().expect("checked above");
                ImuError::Parse {
                    path: path.to_path_buf(),
                    line: not_text.line,
                    column: 1,
                    message: not_text.what.to_owned(),
                }
            }
            csv::ErrorKind::Io(source) => ImuError::Io {
                path: path.to_path_buf(),
                source,
            },
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => parse(
                len + 1,
                format!("{len} fields, the header has {expected_len}"),
            ),
            csv::ErrorKind::Utf8 { err, .. } => {
                parse(err.field() as u64 + 1, "invalid UTF-8".to_owned())
            }
            kind => parse(1, format!("{kind:?}")),
        }
    };
    let mut rdr = csv::ReaderBuilder::new()
        .delimiter(options.delimiter)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(TextGuard {
            inner: reader,
            line: 1,
            since_newline: 0,
        });
    let headers: Vec<String> = rdr
        .headers()
        .map_err(csv_error)?
        .iter()
        .map(str::to_owned)
        .collect();
    // Escaped first, then cut: an escape is up to six characters.
    let escaped = Excerpt {
        text: &headers.join(","),
        chars: usize::MAX,
        escape: true,
    }
    .to_string();
    let available = Excerpt {
        text: &escaped,
        chars: HEADER_EXCERPT_CHARS,
        escape: false,
    }
    .to_string();
    let index_of = |name: &str| -> Result<usize, ImuError> {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| ImuError::MissingColumn {
                path: path.to_path_buf(),
                column: Excerpt::new(name).to_string(),
                available: available.clone(),
            })
    };
    let defaults = |bases: [&str; 3]| -> Option<[String; 3]> {
        let [x, y, z] = bases.map(|b| find_default(&headers, b));
        Some([x?, y?, z?])
    };
    let gyro_columns = match &options.gyro_columns {
        Some(c) => c.clone(),
        None => defaults(["gx", "gy", "gz"]).ok_or_else(|| ImuError::MissingColumn {
            path: path.to_path_buf(),
            column: "gx,gy,gz (give --gyro-columns)".to_owned(),
            available: available.clone(),
        })?,
    };
    let accel_columns = match &options.accel_columns {
        Some(c) => Some(c.clone()),
        None => defaults(["ax", "ay", "az"]),
    };
    let gyro_unit = resolve_unit(
        path,
        &gyro_columns,
        options.gyro_unit,
        RateUnit::parse,
        "--gyro-unit",
        "_dph, _dps, _radps",
    )?;
    let accel_unit = accel_columns
        .as_ref()
        .map(|c| {
            resolve_unit(
                path,
                c,
                options.accel_unit,
                AccelUnit::parse,
                "--accel-unit",
                "_mps2, _g",
            )
        })
        .transpose()?;
    let time_name = options.time_column.clone().or_else(|| {
        (options.sample_rate_hz.is_none() && headers.iter().any(|h| h == "time_s"))
            .then(|| "time_s".to_owned())
    });
    let time_source = match (&time_name, options.sample_rate_hz) {
        (Some(name), _) => TimeSource::Column(index_of(name)?),
        (None, Some(rate)) => {
            ImuError::require_positive("sample_rate_hz", rate)?;
            TimeSource::Rate(rate)
        }
        (None, None) => {
            return Err(ImuError::MissingColumn {
                path: path.to_path_buf(),
                column: "time_s (or give --time-column / --sample-rate-hz)".to_owned(),
                available,
            })
        }
    };
    let gyro_index = [
        index_of(&gyro_columns[0])?,
        index_of(&gyro_columns[1])?,
        index_of(&gyro_columns[2])?,
    ];
    let accel_index = match &accel_columns {
        Some(c) => Some([index_of(&c[0])?, index_of(&c[1])?, index_of(&c[2])?]),
        None => None,
    };
    let mut used: Vec<usize> = gyro_index.to_vec();
    if let TimeSource::Column(i) = time_source {
        used.push(i);
    }
    used.extend(accel_index.iter().flatten());
    let unused_columns = headers
        .iter()
        .enumerate()
        .filter(|(i, _)| !used.contains(i))
        .map(|(_, h)| h.clone())
        .collect();

    let gyro_factor = gyro_unit.to_dph_factor() / gyrocompass_core::units::DPH_PER_RAD_PER_S;
    let accel_factor = accel_unit.map_or(1.0, AccelUnit::to_mps2_factor);
    let mut time_s = Vec::new();
    let mut gyro = Vec::new();
    let mut accel = accel_index.map(|_| Vec::new());
    let mut record = csv::StringRecord::new();
    let mut previous: Option<f64> = None;
    while rdr.read_record(&mut record).map_err(csv_error)? {
        let line = record.position().map_or(0, |p| p.line());
        let field = |i: usize| -> Result<f64, ImuError> {
            let text = record.get(i).unwrap_or("");
            let parse_err = |message: String| ImuError::Parse {
                path: path.to_path_buf(),
                line,
                column: i as u64 + 1,
                message,
            };
            let v: f64 = text.parse().map_err(|_| {
                parse_err(format!(
                    "`{}` in column `{}` is not a number",
                    Excerpt::new(text),
                    Excerpt::new(&headers[i])
                ))
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(parse_err(format!(
                    "`{}` in column `{}` is not finite",
                    Excerpt::new(text),
                    Excerpt::new(&headers[i])
                )))
            }
        };
        let t = match time_source {
            TimeSource::Column(i) => field(i)?,
            TimeSource::Rate(rate_hz) => time_s.len() as f64 / rate_hz,
        };
        if let Some(p) = previous {
            if t <= p {
                return Err(ImuError::TimeNotIncreasing {
                    path: path.to_path_buf(),
                    line,
                    time_s: t,
                    previous_s: p,
                });
            }
        }
        previous = Some(t);
        time_s.push(t);
        gyro.push(
            Vector3::new(
                field(gyro_index[0])?,
                field(gyro_index[1])?,
                field(gyro_index[2])?,
            ) * gyro_factor,
        );
        if let (Some(idx), Some(acc)) = (accel_index, accel.as_mut()) {
            acc.push(Vector3::new(field(idx[0])?, field(idx[1])?, field(idx[2])?) * accel_factor);
        }
    }
    Ok(ImuRecord {
        time_s,
        gyro_rad_s: gyro,
        accel_mps2: accel,
        source: RecordSource::Csv {
            time_column: time_name,
            gyro_columns,
            gyro_unit: gyro_unit.name().to_owned(),
            accel_columns,
            accel_unit: accel_unit.map(|u| u.name().to_owned()),
            unused_columns,
        },
    })
}

/// Where sample times come from.
#[derive(Debug, Clone, Copy)]
enum TimeSource {
    /// A column, by index.
    Column(usize),
    /// Sample `i` is at `i / rate_hz`.
    Rate(f64),
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocompass_core::units::rad_per_s_to_dph;

    fn read_str(text: &str, options: &CsvOptions) -> Result<ImuRecord, ImuError> {
        read_from(text.as_bytes(), Path::new("t.csv"), options)
    }

    /// Unit conversions of short decimals: a few ulps.
    const CONVERSION_REL: f64 = 1e-13;

    #[test]
    fn suffix_units_and_default_columns() {
        let text = "# comment\ntime_s,gx_dps,gy_dps,gz_dps,ax_g,ay_g,az_g,temp_c\n\
                    0.0,0.001,0.002,0.003,0,0,1,20\n0.1,0.001,0.002,0.003,0,0,1,20\n";
        let rec = read_str(text, &CsvOptions::default()).unwrap();
        assert_eq!(rec.len(), 2);
        assert!((rad_per_s_to_dph(rec.gyro_rad_s[0].x) / 3.6 - 1.0).abs() < CONVERSION_REL);
        let a = rec.accel_mps2.as_ref().unwrap()[1];
        assert!((a.z / STANDARD_GRAVITY_MPS2 - 1.0).abs() < CONVERSION_REL);
        let RecordSource::Csv {
            unused_columns,
            gyro_unit,
            ..
        } = &rec.source
        else {
            panic!("not csv")
        };
        assert_eq!(unused_columns, &vec!["temp_c".to_owned()]);
        assert_eq!(gyro_unit, "dps");
    }

    #[test]
    fn flags_name_columns_and_units_and_sample_rate_makes_time() {
        let text = "wx;wy;wz\n1;2;3\n4;5;6\n";
        let options = CsvOptions {
            delimiter: b';',
            sample_rate_hz: Some(50.0),
            gyro_columns: Some(["wx".into(), "wy".into(), "wz".into()]),
            gyro_unit: Some(RateUnit::Dph),
            ..CsvOptions::default()
        };
        let rec = read_str(text, &options).unwrap();
        assert!(rec.accel_mps2.is_none());
        assert_eq!(rec.time_s, vec![0.0, 0.02]);
        assert!((rad_per_s_to_dph(rec.gyro_rad_s[1].z) - 6.0).abs() < 1e-12);
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_is_a_record_or_an_error(text in "[ -~\n]{0,200}") {
            // Any printable input: a result, never a panic.
            let _ = read_str(&format!("time_s,gx_dph,gy_dph,gz_dph,ax_g,ay_g,az_g\n{text}"), &CsvOptions::default());
            let _ = read_str(&text, &CsvOptions::default());
        }
    }

    #[test]
    fn errors_say_what_and_where() {
        let err = |text: &str| {
            read_str(text, &CsvOptions::default())
                .unwrap_err()
                .to_string()
        };
        let cases = [
            (
                "time_s,gx,gy,gz\n0,1,2,3\n",
                &["unit of column `gx`", "--gyro-unit"][..],
            ),
            (
                "time_s,gx_dph,gy_dph,gz_dph\n0,1,nan,3\n",
                &["t.csv:2:3:", "not finite"],
            ),
            (
                "time_s,gx_dph,gy_dph,gz_dph\n0,1,2,3\n0,1,2,3\n",
                &["t.csv:3:", "does not increase"],
            ),
            ("time_s,gx_dph,gy_dph\n0,1,2\n", &["--gyro-columns"]),
            ("gx_dph,gy_dph,gz_dph\n0,1,2\n", &["time_s"]),
            ("time_s,gx_dph,gy_dph,gz_dps\n0,1,2,3\n", &["`gz_dps`"]),
            (
                "time_s,gx_dph,gy_dph,gz_dph\n0,1,x,3\n",
                &["t.csv:2:3:", "not a number"],
            ),
        ];
        for (text, wanted) in cases {
            let e = err(text);
            assert!(wanted.iter().all(|w| e.contains(w)), "{text:?}: {e}");
        }
    }
}
