//! The streaming reader of gyro logs (`docs/log-format.md`).
//!
//! A background thread reads the file in blocks of whole lines and parses each block on both
//! cores ([`parse`]); the caller takes the rows one at a time with [`LogReader::next_sample`].
//! At most a few blocks are in flight, so memory does not grow with the length of the log.
//! Every row is checked (numbers, finiteness, strictly increasing time, known labels); a bad row
//! is an [`InputError`] naming file, line and column, or, in lenient mode, a counted skip that the
//! report lists ([`SkipLog`]).

mod parse;

use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};

pub use parse::{cut, escape_controls, excerpt, excerpt_escaped, EXCERPT_CHARS, MAX_ABS_RATE_DPH};
use parse::{Batch, Item, RowParser, RunField};

use gyrocompass_core::units::RateUnit;

use crate::error::{InputError, InputErrorKind};

pub use gyrocompass_pipeline::source::{
    columns, LogLayout, LogOptions, Sample, SkipLog, TimeUnit, SKIP_MESSAGES_KEPT,
};

/// Column indices found in the header.
#[derive(Debug, Clone)]
pub(crate) struct Columns {
    pub(crate) time: usize,
    pub(crate) rate: usize,
    pub(crate) position: Option<usize>,
    pub(crate) table_azimuth: Option<usize>,
    pub(crate) table_elevation: Option<usize>,
    pub(crate) run: Option<usize>,
    pub(crate) temperature: Option<usize>,
}

/// Bytes read per block: large enough to amortise the thread hand-off, small enough that the
/// blocks in flight stay a few MB.
const BLOCK_BYTES: usize = 1 << 20;
/// Parsed blocks that may wait for the consumer.
const BLOCKS_IN_FLIGHT: usize = 2;
/// The longest line accepted, bytes: far above any log row, small enough that a file without
/// line ends (a device such as `/dev/zero`, binary data) is refused after reading 1 MiB.
pub const MAX_LINE_BYTES: usize = 1 << 20;
/// The most header columns accepted (a log has seven known columns and a few extra ones).
pub const MAX_COLUMNS: usize = 1024;
/// The UTF-8 byte order mark some editors write at the start of a file; it is skipped.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// A streaming reader of one log file.
pub struct LogReader {
    path: String,
    header: Vec<String>,
    layout: LogLayout,
    labels: Vec<String>,
    runs: Vec<String>,
    last_time_s: Option<f64>,
    options: LogOptions,
    skipped: SkipLog,
    rows: u64,
    batches: Receiver<Batch>,
    recycle: SyncSender<Vec<Item>>,
    time_column: usize,
    batch: Batch,
    next: usize,
    finished: bool,
}

impl LogReader {
    /// Opens a log file. `labels` are the cyclogram's position labels: a `position` field must
    /// be one of them (or empty).
    pub fn open(path: &Path, labels: &[String], options: &LogOptions) -> Result<Self, InputError> {
        let name = path.display().to_string();
        let file = File::open(path)
            .map_err(|e| InputError::file(&name, InputErrorKind::Io(e.to_string())))?;
        Self::from_reader(Box::new(file), &name, labels, options)
    }

    /// Reads a log from any reader; `name` is used in messages.
    pub fn from_reader(
        mut input: Box<dyn Read + Send>,
        name: &str,
        labels: &[String],
        options: &LogOptions,
    ) -> Result<Self, InputError> {
        let io_err = |e: std::io::Error| InputError::file(name, InputErrorKind::Io(e.to_string()));
        // Find the header: the first line that is neither a comment nor blank. Each byte is
        // scanned once (`scan`), so a long header line costs linear time, and no line may grow
        // past MAX_LINE_BYTES: a file without line ends (a device, binary data) ends here.
        let mut buf: Vec<u8> = Vec::with_capacity(1 << 16);
        let mut line_no: u64 = 0;
        let mut start = 0;
        let mut scan = 0;
        let mut bom_checked = false;
        let mut line_ends_known = false;
        let header_fields = loop {
            if let Some(rel) = memchr::memchr(b'\n', &buf[scan..]) {
                let end = scan + rel;
                let line = &buf[start..end];
                line_no += 1;
                let next = end + 1;
                if !parse::is_skipped_line(line) {
                    let fields = parse::split_owned(line, options.delimiter)
                        .map_err(|kind| InputError::at(name, line_no, None, kind))?;
                    buf.drain(..next);
                    break fields;
                }
                start = next;
                scan = next;
                continue;
            }
            scan = buf.len();
            if buf.len() - start > MAX_LINE_BYTES {
                return Err(InputError::at(
                    name,
                    line_no + 1,
                    None,
                    parse::long_line_error(),
                ));
            }
            let mut before = buf.len();
            let got = read_more(&mut input, &mut buf, 1 << 16).map_err(io_err)?;
            if !bom_checked && (buf.len() >= UTF8_BOM.len() || got == 0) {
                bom_checked = true;
                if buf.starts_with(UTF8_BOM) {
                    buf.drain(..UTF8_BOM.len());
                    before = 0;
                    scan = 0;
                }
            }
            if !line_ends_known {
                if let Some(cr_only) = parse::cr_only_line_ends(&buf, got == 0) {
                    line_ends_known = true;
                    if cr_only {
                        // Classic Mac line ends: every CR is a line end from here on.
                        parse::cr_to_lf(&mut buf);
                        input = Box::new(parse::CrToLf(input));
                        scan = start;
                    }
                }
            }
            if let Some(at) = memchr::memchr(0, &buf[before..]) {
                let lines = memchr::memchr_iter(b'\n', &buf[start..before + at]).count();
                return Err(InputError::at(
                    name,
                    line_no + 1 + lines as u64,
                    None,
                    parse::binary_error(),
                ));
            }
            if got == 0 {
                // No newline at the end: the rest is the last line.
                let line = &buf[start..before];
                if before > start && !parse::is_skipped_line(line) {
                    line_no += 1;
                    let fields = parse::split_owned(line, options.delimiter)
                        .map_err(|kind| InputError::at(name, line_no, None, kind))?;
                    buf.clear();
                    break fields;
                }
                return Err(InputError::file(name, InputErrorKind::Empty));
            }
        };
        if header_fields.len() > MAX_COLUMNS {
            return Err(InputError::at(
                name,
                line_no,
                None,
                InputErrorKind::Csv(format!(
                    "the header has {} columns, more than the limit of {MAX_COLUMNS}",
                    header_fields.len()
                )),
            ));
        }
        let header: Vec<String> = header_fields
            .iter()
            .map(|f| String::from_utf8_lossy(f).trim().to_string())
            .collect();
        if header.is_empty() || header.len() == 1 && header[0].is_empty() {
            return Err(InputError::file(name, InputErrorKind::Empty));
        }
        let (columns, layout, rate_factor) = resolve_columns(name, line_no, &header, options)?;
        let time_column = columns.time;
        let parser = RowParser::new(
            columns,
            header.len(),
            options.delimiter,
            labels,
            rate_factor,
            &header,
        );
        let (tx, rx) = sync_channel::<Batch>(BLOCKS_IN_FLIGHT);
        let (recycle_tx, recycle_rx) = sync_channel::<Vec<Item>>(BLOCKS_IN_FLIGHT + 2);
        let first_line = line_no + 1;
        std::thread::Builder::new()
            .name("log-reader".into())
            .spawn(move || {
                parse::produce(input, buf, first_line, parser, BLOCK_BYTES, tx, recycle_rx)
            })
            .map_err(io_err)?;
        Ok(Self {
            path: name.to_string(),
            header,
            layout,
            labels: labels.to_vec(),
            runs: Vec::new(),
            last_time_s: None,
            options: options.clone(),
            skipped: SkipLog::default(),
            rows: 0,
            batches: rx,
            recycle: recycle_tx,
            time_column,
            batch: Batch::default(),
            next: 0,
            finished: false,
        })
    }

    /// The file's name as given.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The layout found in the header.
    pub fn layout(&self) -> &LogLayout {
        &self.layout
    }

    /// The header's column names.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Run identifiers seen so far, indexed by [`Sample::run`].
    pub fn runs(&self) -> &[String] {
        &self.runs
    }

    /// Rows skipped so far (lenient mode).
    pub fn skipped(&self) -> &SkipLog {
        &self.skipped
    }

    /// Data rows read so far (used and skipped).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The position labels a `position` field may hold.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The next valid sample, `Ok(None)` at the end.
    pub fn next_sample(&mut self) -> Result<Option<Sample>, InputError> {
        loop {
            if self.next == self.batch.items.len() {
                if let Some(e) = self.batch.io_error.take() {
                    return Err(InputError::file(&self.path, InputErrorKind::Io(e)));
                }
                if let Some((line, kind)) = self.batch.fatal.take() {
                    self.finished = true;
                    return Err(InputError::at(&self.path, line, None, kind));
                }
                if self.finished {
                    return Ok(None);
                }
                match self.batches.recv() {
                    Ok(b) => {
                        let mut used = std::mem::replace(&mut self.batch, b).items;
                        used.clear();
                        // A full return channel just drops the buffer.
                        let _ = self.recycle.try_send(used);
                        self.next = 0;
                    }
                    Err(_) => {
                        self.finished = true;
                        self.batch = Batch::default();
                        self.next = 0;
                        if self.rows == 0 {
                            return Err(InputError::file(&self.path, InputErrorKind::Empty));
                        }
                        return Ok(None);
                    }
                }
                continue;
            }
            // Rows are Copy: read in place; only the rare bad row is moved out.
            let index = self.next;
            self.next += 1;
            self.rows += 1;
            let result = match &self.batch.items[index] {
                Item::Row(row) => {
                    let row = *row;
                    self.accept(row)
                }
                Item::Bad(_) => {
                    match std::mem::replace(&mut self.batch.items[index], Item::Taken) {
                        Item::Bad(bad) => Err(InputError::at(
                            &self.path,
                            self.batch.first_line + bad.line,
                            bad.column,
                            bad.kind,
                        )),
                        _ => continue,
                    }
                }
                Item::Taken => continue,
            };
            match result {
                Ok(sample) => {
                    self.last_time_s = Some(sample.time_s);
                    return Ok(Some(sample));
                }
                Err(err) if self.options.lenient => self.skipped.record(&err),
                Err(err) => return Err(err),
            }
        }
    }

    /// Checks the order of time and resolves the run identifier of a parsed row.
    fn accept(&mut self, mut row: parse::Row) -> Result<Sample, InputError> {
        row.line += self.batch.first_line;
        if self.options.time_unit != TimeUnit::S {
            row.time_s *= self.options.time_unit.seconds();
        }
        if let Some(previous_s) = self.last_time_s {
            let kind = if row.time_s == previous_s {
                Some(InputErrorKind::DuplicateTime { time_s: row.time_s })
            } else if row.time_s < previous_s {
                Some(InputErrorKind::TimeNotIncreasing {
                    time_s: row.time_s,
                    previous_s,
                })
            } else {
                None
            };
            if let Some(kind) = kind {
                return Err(InputError::at(
                    &self.path,
                    row.line,
                    Some(self.time_column + 1),
                    kind,
                ));
            }
        }
        let run = match row.run() {
            None => None,
            Some(field) => {
                let bytes: &[u8] = match field {
                    RunField::Block(a, b) => &self.batch.block[a as usize..b as usize],
                    RunField::Extra(i) => &self.batch.extra[i as usize],
                };
                Some(intern(&mut self.runs, bytes))
            }
        };
        Ok(Sample {
            line: row.line,
            time_s: row.time_s,
            rate_dph: row.rate_dph,
            position: row.position(),
            table_azimuth_deg: row.table_azimuth_deg(),
            table_elevation_deg: row.table_elevation_deg(),
            run,
            temperature_c: row.temperature_c(),
        })
    }
}

/// Index of `bytes` among the run identifiers, adding it if new (latest first: runs change rarely).
fn intern(runs: &mut Vec<String>, bytes: &[u8]) -> usize {
    if let Some(last) = runs.last() {
        if last.as_bytes() == bytes {
            return runs.len() - 1;
        }
    }
    if let Some(i) = runs.iter().position(|r| r.as_bytes() == bytes) {
        return i;
    }
    runs.push(String::from_utf8_lossy(bytes).into_owned());
    runs.len() - 1
}

/// Appends up to `want` bytes; returns how many were read (0 at the end).
fn read_more(input: &mut dyn Read, buf: &mut Vec<u8>, want: usize) -> std::io::Result<usize> {
    let old = buf.len();
    buf.resize(old + want, 0);
    let n = loop {
        match input.read(&mut buf[old..]) {
            Ok(n) => break n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                buf.truncate(old);
                return Err(e);
            }
        }
    };
    buf.truncate(old + n);
    Ok(n)
}

/// Rate column names recognised by default, with their units.
const RATE_COLUMNS: [(&str, RateUnit); 3] = [
    (columns::RATE_DPH, RateUnit::Dph),
    (columns::RATE_DPS, RateUnit::Dps),
    (columns::RATE_RADPS, RateUnit::Radps),
];

fn resolve_columns(
    path: &str,
    header_line: u64,
    header: &[String],
    options: &LogOptions,
) -> Result<(Columns, LogLayout, f64), InputError> {
    let mut seen = std::collections::HashSet::with_capacity(header.len());
    for (i, name) in header.iter().enumerate() {
        if !name.is_empty() && !seen.insert(name.as_str()) {
            return Err(InputError::at(
                path,
                header_line,
                Some(i + 1),
                InputErrorKind::DuplicateColumn(parse::excerpt_escaped(name)),
            ));
        }
    }
    let find = |name: &str| header.iter().position(|h| h == name);
    let time = find(&options.time_column).ok_or_else(|| {
        let mut what = options.time_column.clone();
        if let [only] = header {
            if only.contains([';', '\t', ',']) {
                let only = parse::excerpt(only);
                what = format!("{what} (the header is one field {only:?}: wrong --delimiter?)");
            }
        }
        InputError::file(path, InputErrorKind::MissingColumn(what))
    })?;
    let (rate, unit) = match &options.rate_column {
        Some(name) => {
            let col = find(name).ok_or_else(|| {
                InputError::file(path, InputErrorKind::MissingColumn(name.clone()))
            })?;
            let unit = options
                .rate_unit
                .or_else(|| {
                    RATE_COLUMNS
                        .iter()
                        .find(|(n, _)| n == name)
                        .map(|(_, u)| *u)
                })
                .or_else(|| name.rsplit('_').next().and_then(RateUnit::parse))
                .ok_or_else(|| InputError::file(path, InputErrorKind::UnknownUnit(name.clone())))?;
            (col, unit)
        }
        None => {
            let present: Vec<_> = RATE_COLUMNS
                .iter()
                .filter_map(|(n, u)| find(n).map(|c| (c, *u, *n)))
                .collect();
            match present.as_slice() {
                [] => {
                    return Err(InputError::file(
                        path,
                        InputErrorKind::MissingColumn(format!(
                            "{} (or {}, {}; or give --rate-column)",
                            columns::RATE_DPH,
                            columns::RATE_DPS,
                            columns::RATE_RADPS
                        )),
                    ))
                }
                [(c, u, _)] => (*c, options.rate_unit.unwrap_or(*u)),
                many => {
                    let names: Vec<_> = many.iter().map(|(_, _, n)| *n).collect();
                    return Err(InputError::file(
                        path,
                        InputErrorKind::AmbiguousRate(names.join(", ")),
                    ));
                }
            }
        }
    };
    if !(options.rate_scale.is_finite() && options.rate_scale != 0.0) {
        return Err(InputError::file(
            path,
            InputErrorKind::Invalid("--rate-scale must be a finite non-zero number".into()),
        ));
    }
    let columns = Columns {
        time,
        rate,
        position: find(columns::POSITION),
        table_azimuth: find(columns::TABLE_AZIMUTH_DEG),
        table_elevation: find(columns::TABLE_ELEVATION_DEG),
        run: find(columns::RUN),
        temperature: find(columns::TEMPERATURE_C),
    };
    let used = [
        Some(columns.time),
        Some(columns.rate),
        columns.position,
        columns.table_azimuth,
        columns.table_elevation,
        columns.run,
        columns.temperature,
    ];
    let ignored_columns = header
        .iter()
        .enumerate()
        .filter(|(i, _)| !used.contains(&Some(*i)))
        .map(|(_, h)| h.clone())
        .collect();
    let layout = LogLayout {
        time_column: header[time].clone(),
        rate_column: header[rate].clone(),
        rate_unit: unit.name().to_string(),
        has_position: columns.position.is_some(),
        has_table_angles: columns.table_azimuth.is_some() || columns.table_elevation.is_some(),
        has_run: columns.run.is_some(),
        has_temperature: columns.temperature.is_some(),
        ignored_columns,
    };
    Ok((columns, layout, options.rate_scale * unit.to_dph_factor()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &str, options: &LogOptions) -> Result<(Vec<Sample>, SkipLog), InputError> {
        let labels = vec!["U1".to_string(), "U2".to_string()];
        let mut r = LogReader::from_reader(
            Box::new(std::io::Cursor::new(text.as_bytes().to_vec())),
            "t.csv",
            &labels,
            options,
        )?;
        let mut out = Vec::new();
        while let Some(s) = r.next_sample()? {
            out.push(s);
        }
        Ok((out, r.skipped().clone()))
    }

    #[test]
    fn reads_comments_units_and_labels() {
        let text = "# a comment\ntime_s,rate_dps,position,run\n# another\n0.5,0.01,U1,a\n1.5,0.02,,a\n2.5, 0.03 ,U2,b\n";
        let (s, _) = read_all(text, &LogOptions::default()).unwrap();
        assert_eq!(s.len(), 3);
        assert!((s[0].rate_dph - 36.0).abs() < 1e-12);
        assert_eq!(s[0].position, Some(0));
        assert_eq!(s[1].position, None);
        assert_eq!(s[2].position, Some(1));
        assert_eq!(s[2].run, Some(1));
        assert_eq!(s[0].line, 4);
        assert_eq!(s[2].line, 6);
    }

    #[test]
    fn errors_name_line_and_column() {
        let text = "time_s,rate_dph\n0,1\n1,x\n";
        let e = read_all(text, &LogOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.csv:3:2: column rate_dph: \"x\" is not a number"
        );
        let text = "time_s,rate_dph\n0,1\n0,2\n";
        let e = read_all(text, &LogOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.csv:3:1: duplicate time 0 s (same as the previous row)"
        );
    }

    #[test]
    fn lenient_mode_counts_skips() {
        let text = "time_s,rate_dph\n0,1\n1,nan\n2,3\n1.5,4\n3,5\n";
        let opts = LogOptions {
            lenient: true,
            ..LogOptions::default()
        };
        let (s, skipped) = read_all(text, &opts).unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(skipped.count, 2);
        assert_eq!(skipped.reasons["NaN or infinite"], 1);
        assert_eq!(skipped.reasons["time not increasing"], 1);
    }
}
