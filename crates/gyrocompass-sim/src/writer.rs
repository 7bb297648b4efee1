//! Writing a campaign as CSV logs in the format of `docs/log-format.md`, plus `truth.json`.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use gyrocompass_pipeline::source::columns;
use gyrocompass_pipeline::Cyclogram;

use crate::background::WriteThread;
use crate::csv_format::{push_fixed, push_int, OutBuf, POW10};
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
    out: Out<W>,
    buf: OutBuf,
    columns: Columns,
    time_decimals: usize,
    counts: bool,
    /// Decimals of the rate when its quantization is a power of ten (fixed-point printing).
    rate_decimals: Option<usize>,
    /// Decimals of the table angles.
    angle_decimals: usize,
    header: String,
}

/// Where a [`CsvSink`]'s full buffers go.
enum Out<W> {
    /// Written by the simulating thread.
    Here(W),
    /// Handed to a writer thread.
    Thread(WriteThread<W>),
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
    /// Decimals of the table angles (4; a carousel's encoder readings
    /// [`crate::engine::CAROUSEL_ANGLE_DECIMALS`]).
    pub angle_decimals: usize,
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
            angle_decimals: ANGLE_DECIMALS,
        }
    }

    /// The precision of `model`'s logs through `cyclogram`: a carousel's table angles have
    /// [`crate::engine::CAROUSEL_ANGLE_DECIMALS`].
    pub fn of_campaign(model: &Model, cyclogram: &Cyclogram) -> Self {
        let mut p = Self::of(model);
        if cyclogram.is_carousel() {
            p.angle_decimals = crate::engine::CAROUSEL_ANGLE_DECIMALS;
        }
        p
    }

    /// `row` as its log line states it (the simulator's arrays in the Python package are these,
    /// so that they equal the logs `gyrocompass simulate` writes).
    pub fn logged(&self, row: &Row<'_>) -> LoggedRow {
        LoggedRow {
            time_s: logged_fixed(row.time_s, self.time_decimals),
            rate_dph: self
                .rate_decimals
                .map_or(row.rate_dph, |d| logged_fixed(row.rate_dph, d)),
            table_azimuth_deg: logged_fixed(row.table_azimuth_deg, self.angle_decimals),
            table_elevation_deg: logged_fixed(row.table_elevation_deg, self.angle_decimals),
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
        Self::with_precision(out, model, columns, comment, LogPrecision::of(model))
    }

    /// [`CsvSink::new`] with the numbers printed to `precision` (a carousel's:
    /// [`LogPrecision::of_campaign`]).
    pub fn with_precision(
        out: W,
        model: &Model,
        columns: Columns,
        comment: &str,
        precision: LogPrecision,
    ) -> Self {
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
            out: Out::Here(out),
            buf: OutBuf::with_capacity(BUFFER_BYTES + 256),
            columns,
            time_decimals: precision.time_decimals,
            counts,
            rate_decimals: precision.rate_decimals,
            angle_decimals: precision.angle_decimals,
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
        match self.out {
            Out::Here(mut out) => {
                out.flush().map_err(SimError::write)?;
                Ok(out)
            }
            Out::Thread(thread) => thread.finish(),
        }
    }

    fn flush_buf(&mut self) -> Result<(), SimError> {
        match &mut self.out {
            Out::Here(out) => {
                out.write_all(self.buf.as_slice())
                    .map_err(SimError::write)?;
                self.buf.clear();
                Ok(())
            }
            Out::Thread(thread) => thread.send(&mut self.buf),
        }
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

impl<W: Write + Send + 'static> CsvSink<W> {
    /// Writes into the writer on a thread of its own, so that the kernel's copy of the bytes
    /// runs beside the simulation (the same bytes in the same order).
    ///
    /// # Errors
    /// The operating system's, when it cannot start a thread.
    fn in_background(self) -> std::io::Result<Self> {
        let out = match self.out {
            Out::Here(out) => Out::Thread(WriteThread::spawn(out)?),
            thread @ Out::Thread(_) => thread,
        };
        Ok(Self { out, ..self })
    }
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
            push_fixed(&mut self.buf, row.table_azimuth_deg, self.angle_decimals);
            self.buf.push(b',');
            push_fixed(&mut self.buf, row.table_elevation_deg, self.angle_decimals);
        }
        if self.columns.run {
            self.buf.push(b',');
            push_int(&mut self.buf, i64::from(row.power_on));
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
    precision: LogPrecision,
    comment: String,
    current: Option<CsvSink<File>>,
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
        let thread_error = |source| SimError::Io {
            path: path.display().to_string(),
            source,
        };
        let mut sink =
            CsvSink::with_precision(file, self.model, columns, &self.comment, self.precision)
                .in_background()
                .map_err(thread_error)?;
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
    // A carousel's logs carry the encoder's θ: the processor needs it.
    let mut layout = layout;
    layout.columns.table_angles |= cyclogram.is_carousel();
    let mut sink = DirSink {
        dir,
        model,
        layout,
        precision: LogPrecision::of_campaign(model, cyclogram),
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
    fn times_format_exactly() {
        let mut model = crate::preset::ideal();
        model.output.rate_hz = 1000.0;
        let mut sink = CsvSink::new(Vec::new(), &model, Columns::default(), "");
        sink.push_time(86_399.999_5);
        sink.push_time(0.0005);
        let text = String::from_utf8(sink.finish().unwrap()).unwrap();
        assert_eq!(text, "86399.99950.0005");
        assert_eq!(decimals_of(0.01), Some(2));
        assert_eq!(decimals_of(0.0), None);
        assert_eq!(decimals_of(0.25), None);
    }

    #[test]
    fn the_writer_thread_writes_the_same_bytes() {
        let model = crate::preset::cvg43_paper();
        let rows: Vec<Row<'static>> = (0..300_000u32)
            .map(|i| Row {
                time_s: (f64::from(i) + 0.5) * 1e-3,
                rate_dph: f64::from(i % 2000) * 0.01 - 10.0,
                counts: None,
                label: (i % 3 == 0).then_some("U1"),
                table_azimuth_deg: 0.0,
                table_elevation_deg: 0.0,
                temperature_c: 21.0 + f64::from(i) * 1e-5,
                power_on: 1,
                tilt: None,
            })
            .collect();
        let write = |background: bool| {
            let mut sink = CsvSink::new(Vec::new(), &model, Columns::default(), "test");
            if background {
                sink = sink.in_background().unwrap();
            }
            sink.write_header().unwrap();
            for r in &rows {
                sink.row(r).unwrap();
            }
            sink.finish().unwrap()
        };
        let (here, there) = (write(false), write(true));
        assert!(here.len() > 3 * BUFFER_BYTES);
        assert!(here == there);
    }

    /// A writer that fails after some bytes, like a full disk.
    struct Full(usize);

    impl Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.0 < buf.len() {
                return Err(std::io::Error::other("no space left"));
            }
            self.0 -= buf.len();
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_write_error_on_the_writer_thread_is_returned() {
        let model = crate::preset::cvg43_paper();
        let row = Row {
            time_s: 1.5,
            rate_dph: -28.78,
            counts: None,
            label: Some("U2"),
            table_azimuth_deg: 0.0,
            table_elevation_deg: 0.0,
            temperature_c: 21.0,
            power_on: 1,
            tilt: None,
        };
        let mut sink = CsvSink::new(Full(3 * BUFFER_BYTES / 2), &model, Columns::default(), "")
            .in_background()
            .unwrap();
        let mut error = None;
        for _ in 0..1_000_000 {
            if let Err(e) = sink.row(&row) {
                error = Some(e);
                break;
            }
        }
        let error = match error {
            Some(e) => e,
            None => sink.finish().err().expect("the write fails"),
        };
        assert!(error.to_string().contains("no space left"), "{error}");
    }
}
