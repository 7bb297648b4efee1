//! Writing a campaign as CSV logs in the format of `docs/log-format.md`, plus `truth.json`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use gyrocompass_pipeline::source::columns;
use gyrocompass_pipeline::Cyclogram;

use crate::engine::{simulate, Row, Sink};
use crate::model::Model;
use crate::tilt_sensor::TiltSensorKind;
use crate::truth::Truth;
use crate::SimError;
use gyrocompass_pipeline::source::TiltReading;

/// Which optional columns a log has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Columns {
    /// `position` (the dwell label, empty while the table moves or settles).
    pub labels: bool,
    /// `table_azimuth_deg` and `table_elevation_deg` (the indexer readings).
    pub table_angles: bool,
    /// `run` (the power-on number).
    pub run: bool,
    /// `temperature_c`.
    pub temperature: bool,
}

impl Default for Columns {
    fn default() -> Self {
        Self {
            labels: true,
            table_angles: false,
            run: false,
            temperature: true,
        }
    }
}

/// How a campaign is laid out on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Layout {
    /// Optional columns (`run` is added by itself with `single_file`).
    pub columns: Columns,
    /// One file for the whole campaign with a `run` column, instead of one per power-on.
    pub single_file: bool,
}

/// Name of the truth file in the output directory.
pub const TRUTH_FILE: &str = "truth.json";

/// Name of the single log of a `single_file` campaign.
pub const SINGLE_FILE: &str = "campaign.csv";

/// Name of the log of power-on `n` (from 1).
pub fn power_on_file(n: u32) -> String {
    format!("power-on-{n}.csv")
}

/// Size of the in-memory row buffer flushed to the file, bytes.
const BUFFER_BYTES: usize = 1 << 20;

/// A [`Sink`] that formats rows as CSV into any writer.
pub struct CsvSink<W: Write> {
    out: W,
    buf: Vec<u8>,
    columns: Columns,
    time_decimals: usize,
    counts: bool,
    /// Decimals of the rate when its quantization is a power of ten (fixed-point printing).
    rate_decimals: Option<usize>,
    header: String,
}

/// Decimals of a quantization step that is 10⁻ᵈ (d in 0..=9).
fn decimals_of(step: f64) -> Option<usize> {
    (0..=9).find(|&d| step > 0.0 && (step * 10f64.powi(d as i32) - 1.0).abs() < 1e-9)
}

/// Decimals of the table angles in a log.
const ANGLE_DECIMALS: usize = 4;
/// Decimals of the temperature in a log.
const TEMPERATURE_DECIMALS: usize = 2;

/// How many decimals a log of a model prints (the rest of the row's values are printed exactly).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogPrecision {
    /// Decimals of `time_s`.
    pub time_decimals: usize,
    /// Decimals of the rate when its quantization is a power of ten (fixed-point printing);
    /// `None`: the shortest text that reads back as the same number.
    pub rate_decimals: Option<usize>,
}

/// The values of a row as its log line states them: what a reader of the log gets back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedRow {
    /// Time, s.
    pub time_s: f64,
    /// Rate, °/h.
    pub rate_dph: f64,
    /// Indexer reading of θ, degrees.
    pub table_azimuth_deg: f64,
    /// Indexer elevation, degrees.
    pub table_elevation_deg: f64,
    /// Temperature, °C.
    pub temperature_c: f64,
}

impl LogPrecision {
    /// The precision of `model`'s logs.
    pub fn of(model: &Model) -> Self {
        let rate = model.output.rate_hz;
        // Row stamps are (n + ½)/rate: exact in d decimals when 10^d/(2 rate) is whole.
        let exact = (1..=9).find(|&d| {
            let q = 10f64.powi(d) / (2.0 * rate);
            (q - q.round()).abs() < 1e-9
        });
        Self {
            time_decimals: exact.unwrap_or(9) as usize,
            rate_decimals: decimals_of(model.output.quantization_dph),
        }
    }

    /// `row` as its log line states it (the simulator's arrays in the Python package are these,
    /// so that they equal the logs `gyrocompass simulate` writes).
    pub fn logged(&self, row: &Row<'_>) -> LoggedRow {
        LoggedRow {
            time_s: logged_fixed(row.time_s, self.time_decimals),
            rate_dph: self
                .rate_decimals
                .map_or(row.rate_dph, |d| logged_fixed(row.rate_dph, d)),
            table_azimuth_deg: logged_fixed(row.table_azimuth_deg, ANGLE_DECIMALS),
            table_elevation_deg: logged_fixed(row.table_elevation_deg, ANGLE_DECIMALS),
            temperature_c: logged_fixed(row.temperature_c, TEMPERATURE_DECIMALS),
        }
    }
}

/// The number that `push_fixed(x, decimals)`'s text reads back as: the ticks over 10^d, one
/// correctly rounded division, which is the correctly rounded value of the decimal.
fn logged_fixed(x: f64, decimals: usize) -> f64 {
    let scale = POW10[decimals];
    let ticks = (x * scale as f64).round() as i64;
    ticks as f64 / scale as f64
}

impl<W: Write> CsvSink<W> {
    /// A sink for `model`'s rows with `columns`; `comment` is written as `#` lines first.
    pub fn new(out: W, model: &Model, columns: Columns, comment: &str) -> Self {
        let precision = LogPrecision::of(model);
        let counts = model.output.counts_per_dph > 0.0;
        let mut header = String::new();
        for line in comment.lines() {
            header.push_str("# ");
            header.push_str(line);
            header.push('\n');
        }
        if counts {
            header.push_str(&format!(
                "# rate_counts: {} counts per deg/h (process with --rate-column rate_counts --rate-unit dph --rate-scale {})\n",
                model.output.counts_per_dph,
                1.0 / model.output.counts_per_dph
            ));
        }
        // Raw counts are not a rate of the contract: `rate_counts` is processed with
        // `--rate-column`, as the comment above says.
        let mut names = vec![
            columns::TIME_S,
            if counts {
                "rate_counts"
            } else {
                columns::RATE_DPH
            },
        ];
        if columns.labels {
            names.push(columns::POSITION);
        }
        if columns.table_angles {
            names.extend([columns::TABLE_AZIMUTH_DEG, columns::TABLE_ELEVATION_DEG]);
        }
        if columns.run {
            names.push(columns::RUN);
        }
        if columns.temperature {
            names.push(columns::TEMPERATURE_C);
        }
        // The tilt sensor's pair, after every other column, only when the model has one.
        match model.tilt_sensor.map(|t| t.kind) {
            Some(TiltSensorKind::Accelerometer) => {
                names.extend([columns::ACCEL_ALONG_MPS2, columns::ACCEL_CROSS_MPS2]);
            }
            Some(TiltSensorKind::Inclinometer) => {
                names.extend([columns::BASE_TILT_X_DEG, columns::BASE_TILT_Y_DEG]);
            }
            None => {}
        }
        header.push_str(&names.join(","));
        header.push('\n');
        Self {
            out,
            buf: Vec::with_capacity(BUFFER_BYTES + 256),
            columns,
            time_decimals: precision.time_decimals,
            counts,
            rate_decimals: precision.rate_decimals,
            header,
        }
    }

    /// Writes the comment lines and the header row.
    pub fn write_header(&mut self) -> Result<(), SimError> {
        self.buf.extend_from_slice(self.header.as_bytes());
        Ok(())
    }

    /// Flushes everything and returns the writer.
    pub fn finish(mut self) -> Result<W, SimError> {
        self.flush_buf()?;
        self.out.flush().map_err(SimError::write)?;
        Ok(self.out)
    }

    fn flush_buf(&mut self) -> Result<(), SimError> {
        self.out.write_all(&self.buf).map_err(SimError::write)?;
        self.buf.clear();
        Ok(())
    }

    fn push_f64(&mut self, x: f64) {
        let mut b = ryu::Buffer::new();
        let s = b.format_finite(x);
        // ryu writes whole numbers as "12.0"; keep them short as "12".
        let s = s.strip_suffix(".0").unwrap_or(s);
        self.buf.extend_from_slice(s.as_bytes());
    }

    fn push_time(&mut self, t: f64) {
        push_fixed(&mut self.buf, t, self.time_decimals);
    }
}

/// Powers of ten up to 10⁹.
const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// Appends `x` rounded to `decimals` (≤ 9) decimals, fixed point.
fn push_fixed(buf: &mut Vec<u8>, x: f64, decimals: usize) {
    let scale = POW10[decimals];
    let ticks = (x * scale as f64).round() as i64;
    if ticks < 0 {
        buf.push(b'-');
    }
    let ticks = ticks.unsigned_abs();
    push_digits(buf, ticks / scale, 1);
    if decimals > 0 {
        buf.push(b'.');
        push_digits(buf, ticks % scale, decimals);
    }
}

/// Appends the decimal digits of `x`, zero-padded to at least `width`.
fn push_digits(buf: &mut Vec<u8>, mut x: u64, width: usize) {
    let mut tmp = [0u8; 20];
    let mut i = tmp.len();
    loop {
        i -= 1;
        tmp[i] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    for _ in (tmp.len() - i)..width {
        buf.push(b'0');
    }
    buf.extend_from_slice(&tmp[i..]);
}

/// Appends a signed integer.
fn push_int(buf: &mut Vec<u8>, x: i64) {
    if x < 0 {
        buf.push(b'-');
    }
    push_digits(buf, x.unsigned_abs(), 1);
}

impl<W: Write> Sink for CsvSink<W> {
    fn begin_power_on(&mut self, _power_on: u32) -> Result<(), SimError> {
        Ok(())
    }

    #[inline]
    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        self.push_time(row.time_s);
        self.buf.push(b',');
        match (self.counts, row.counts) {
            (true, Some(c)) => push_int(&mut self.buf, c),
            _ => match self.rate_decimals {
                Some(d) => push_fixed(&mut self.buf, row.rate_dph, d),
                None => self.push_f64(row.rate_dph),
            },
        }
        if self.columns.labels {
            self.buf.push(b',');
            if let Some(l) = row.label {
                self.buf.extend_from_slice(l.as_bytes());
            }
        }
        if self.columns.table_angles {
            self.buf.push(b',');
            push_fixed(&mut self.buf, row.table_azimuth_deg, ANGLE_DECIMALS);
            self.buf.push(b',');
            push_fixed(&mut self.buf, row.table_elevation_deg, ANGLE_DECIMALS);
        }
        if self.columns.run {
            self.buf.push(b',');
            self.buf
                .extend_from_slice(row.power_on.to_string().as_bytes());
        }
        if self.columns.temperature {
            self.buf.push(b',');
            push_fixed(&mut self.buf, row.temperature_c, TEMPERATURE_DECIMALS);
        }
        if let Some(t) = &row.tilt {
            // 10⁻⁷ m/s² (0.01 µg) and 10⁻⁸° (0.04 mas): far below any sensor's noise.
            let (a, b, decimals) = match *t {
                TiltReading::Accel {
                    along_mps2,
                    cross_mps2,
                } => (along_mps2, cross_mps2, 7),
                TiltReading::Base { x_deg, y_deg } => (x_deg, y_deg, 8),
            };
            self.buf.push(b',');
            push_fixed(&mut self.buf, a, decimals);
            self.buf.push(b',');
            push_fixed(&mut self.buf, b, decimals);
        }
        self.buf.push(b'\n');
        if self.buf.len() >= BUFFER_BYTES {
            self.flush_buf()?;
        }
        Ok(())
    }

    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

/// A sink that writes one file per power-on, or one file for all, into a directory.
struct DirSink<'a> {
    dir: &'a Path,
    model: &'a Model,
    layout: Layout,
    comment: String,
    current: Option<CsvSink<BufWriter<File>>>,
    files: Vec<Vec<String>>,
}

impl DirSink<'_> {
    fn open(&mut self, name: &str) -> Result<(), SimError> {
        let path = self.dir.join(name);
        let file = File::create(&path).map_err(|source| SimError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut columns = self.layout.columns;
        columns.run |= self.layout.single_file;
        let mut sink = CsvSink::new(BufWriter::new(file), self.model, columns, &self.comment);
        sink.write_header()?;
        self.current = Some(sink);
        Ok(())
    }

    fn close(&mut self) -> Result<(), SimError> {
        if let Some(sink) = self.current.take() {
            sink.finish()?;
        }
        Ok(())
    }
}

impl Sink for DirSink<'_> {
    fn begin_power_on(&mut self, power_on: u32) -> Result<(), SimError> {
        let name = if self.layout.single_file {
            SINGLE_FILE.to_string()
        } else {
            power_on_file(power_on)
        };
        if self.current.is_none() {
            self.open(&name)?;
        }
        self.files.push(vec![name]);
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        match self.current.as_mut() {
            Some(sink) => sink.row(row),
            None => Ok(()),
        }
    }

    fn end_power_on(&mut self) -> Result<(), SimError> {
        if !self.layout.single_file {
            self.close()?;
        }
        Ok(())
    }
}

/// What [`write_campaign`] wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// The log files, in power-on order.
    pub logs: Vec<PathBuf>,
    /// The truth file.
    pub truth_path: PathBuf,
    /// The truth.
    pub truth: Truth,
}

/// Simulates the campaign and writes its logs and `truth.json` into `dir` (created if needed).
///
/// # Errors
/// [`SimError::Io`] when the directory or a file cannot be written; model errors as
/// [`simulate`].
pub fn write_campaign(
    dir: &Path,
    model: &Model,
    cyclogram: &Cyclogram,
    seed: u64,
    layout: Layout,
) -> Result<Written, SimError> {
    // Refuse an invalid or oversized campaign before anything is created on disk.
    model.validate("model")?;
    crate::engine::check_size(model, cyclogram)?;
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let comment = format!(
        "gyrocompass log, simulated, preset {}, seed {seed}, cyclogram {}\ntruth: {TRUTH_FILE}",
        model.preset,
        cyclogram.name()
    );
    let mut sink = DirSink {
        dir,
        model,
        layout,
        comment,
        current: None,
        files: Vec::new(),
    };
    let result = simulate(model, cyclogram, seed, &mut sink);
    let closed = sink.close();
    let mut truth = result?;
    closed?;
    for (po, files) in truth.power_ons.iter_mut().zip(&sink.files) {
        po.files.clone_from(files);
    }
    let mut logs: Vec<PathBuf> = Vec::new();
    for f in sink.files.iter().flatten() {
        let p = dir.join(f);
        if !logs.contains(&p) {
            logs.push(p);
        }
    }
    let truth_path = dir.join(TRUTH_FILE);
    let json = serde_json::to_string_pretty(&truth).map_err(|e| SimError::Io {
        path: truth_path.display().to_string(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(&truth_path, json + "\n").map_err(|source| SimError::Io {
        path: truth_path.display().to_string(),
        source,
    })?;
    Ok(Written {
        logs,
        truth_path,
        truth,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_and_times_format_exactly() {
        let mut b = Vec::new();
        push_int(&mut b, -1203);
        b.push(b' ');
        push_digits(&mut b, 7, 4);
        assert_eq!(String::from_utf8(b).unwrap(), "-1203 0007");
        let mut model = crate::preset::ideal();
        model.output.rate_hz = 1000.0;
        let mut sink = CsvSink::new(Vec::new(), &model, Columns::default(), "");
        sink.push_time(86_399.999_5);
        sink.push_time(0.0005);
        let text = String::from_utf8(sink.finish().unwrap()).unwrap();
        assert_eq!(text, "86399.99950.0005");
        let mut b = Vec::new();
        push_fixed(&mut b, -0.004, 2);
        b.push(b' ');
        push_fixed(&mut b, -28.78, 2);
        b.push(b' ');
        push_fixed(&mut b, 3.0, 0);
        assert_eq!(String::from_utf8(b).unwrap(), "0.00 -28.78 3");
        assert_eq!(decimals_of(0.01), Some(2));
        assert_eq!(decimals_of(0.0), None);
        assert_eq!(decimals_of(0.25), None);
    }
}
