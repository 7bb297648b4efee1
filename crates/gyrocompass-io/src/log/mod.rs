//! The streaming reader of gyro logs (`docs/log-format.md`).
//!
//! A background thread reads the file in blocks of whole lines and has each block's halves parsed
//! on the rayon pool while it reads on (`parse`; the commonest layout the fastest way,
//! `fast`); the caller takes the rows one at a time with [`LogReader::next_sample`], or a label's
//! run of plain rows at once with [`LogReader::next_run`]. At most a few blocks are in flight, so
//! memory does not grow with the length of the log.
//! Every row is checked (numbers, finiteness, strictly increasing time, known labels); a bad row
//! is an [`InputError`] naming file, line and column, or, in lenient mode, a counted skip that the
//! report lists ([`SkipLog`]).
//!
//! When a block is complete depends on the input:
//! - a regular file ([`LogReader::open`] of a file): the block is filled to 1 MiB (reads of 64 KiB)
//!   and ends at its last newline; the end of the file ends the last one;
//! - a stream (`open` of a FIFO, tty or other non-regular file, and [`LogReader::from_reader`] of
//!   any reader, standard input included): **a read that returned fewer bytes than asked ends the
//!   block at its last newline**. A short read means the writer has nothing more for now, so the
//!   whole lines read so far are parsed and handed over at once instead of waiting for 1 MiB (a
//!   1 Hz serial line delivers each sample when its line ends); a partial line waits for its end.
//!   The lines that came with the header are handed over before the first read after it. A fast
//!   writer (full reads) still gives full blocks.
//!
//! The rule changes only where blocks end: the same lines are parsed the same way, with the same
//! line numbers, samples and errors (tested against the file path on the example log).

mod fast;
mod parse;
mod window;

pub(crate) use parse::tilt_pair;

use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;

pub use parse::{cut, escape_controls, excerpt, excerpt_escaped, EXCERPT_CHARS, MAX_ABS_RATE_DPH};
use parse::{Batch, Buffers, Delivery, Item, PendingBatch, PlainRun, RowParser, RunField};

use gyrocompass_core::units::RateUnit;

use crate::{InputError, InputErrorKind};

pub use gyrocompass_pipeline::source::{
    columns, LogLayout, LogOptions, Sample, SampleRun, SkipLog, TiltColumns, TiltReading, TimeUnit,
    SKIP_MESSAGES_KEPT,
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
    /// The tilt sensor's pair of columns: (sensor, first, second).
    pub(crate) tilt: Option<(TiltColumns, usize, usize)>,
}

/// Bytes read per block: large enough to amortise the thread hand-off, small enough that the
/// blocks in flight stay a few MB.
const BLOCK_BYTES: usize = 1 << 20;
/// Parsed blocks that may wait for the consumer.
const BLOCKS_IN_FLIGHT: usize = 8;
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
    batches: Receiver<PendingBatch>,
    /// The file line of the next batch's first line.
    next_line: u64,
    recycle: SyncSender<Buffers>,
    time_column: usize,
    batch: Batch,
    /// The cursor: the item, and within an [`Item::Plain`] run the row.
    next: usize,
    sub: usize,
    /// Whether the rows of the current plain run from the cursor on follow the last sample (one
    /// of the run before them was accepted), so that they need no time-order check.
    trusted: bool,
    finished: bool,
    /// Whether the time column is in seconds (no conversion).
    seconds: bool,
}

impl LogReader {
    /// Opens a log file. `labels` are the cyclogram's position labels: a `position` field must
    /// be one of them (or empty).
    pub fn open(path: &Path, labels: &[String], options: &LogOptions) -> Result<Self, InputError> {
        let name = path.display().to_string();
        let io_err = |e: std::io::Error| InputError::file(&name, InputErrorKind::Io(e.to_string()));
        let file = File::open(path).map_err(io_err)?;
        // A FIFO, a tty or a character device is a stream: its lines go out as they come.
        let delivery = if file.metadata().map_err(io_err)?.is_file() {
            Delivery::Blocks
        } else {
            Delivery::Prompt
        };
        Self::from_input(Box::new(file), &name, labels, options, delivery)
    }

    /// Reads a log from any reader; `name` is used in messages. The reader is treated as a
    /// stream: the whole lines of a read that returned fewer bytes than asked are delivered at
    /// once (module doc), so a slow writer's samples come out as they are written.
    pub fn from_reader(
        input: Box<dyn Read + Send>,
        name: &str,
        labels: &[String],
        options: &LogOptions,
    ) -> Result<Self, InputError> {
        Self::from_input(input, name, labels, options, Delivery::Prompt)
    }

    fn from_input(
        mut input: Box<dyn Read + Send>,
        name: &str,
        labels: &[String],
        options: &LogOptions,
        delivery: Delivery,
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
            (options.time_unit != TimeUnit::S).then(|| options.time_unit.seconds()),
        );
        let (tx, rx) = sync_channel::<PendingBatch>(BLOCKS_IN_FLIGHT);
        let (recycle_tx, recycle_rx) = sync_channel::<Buffers>(BLOCKS_IN_FLIGHT + 2);
        let first_line = line_no + 1;
        std::thread::Builder::new()
            .name("log-reader".into())
            .spawn(move || {
                parse::produce(input, buf, parser, BLOCK_BYTES, delivery, tx, recycle_rx)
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
            next_line: first_line,
            recycle: recycle_tx,
            time_column,
            batch: Batch::default(),
            next: 0,
            sub: 0,
            trusted: false,
            finished: false,
            seconds: options.time_unit == TimeUnit::S,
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
    #[inline]
    pub fn next_sample(&mut self) -> Result<Option<Sample>, InputError> {
        match self.batch.items.get(self.next) {
            // A plain row that follows the last sample (or one of its run that did).
            Some(Item::Plain(run)) => {
                let run = *run;
                let time_s = self.batch.plain.times_s[run.start as usize + self.sub];
                if self.trusted || self.last_time_s.is_none_or(|p| time_s > p) {
                    return Ok(Some(self.take_plain(run)));
                }
            }
            // A row in seconds, without a run, after the previous one in time:
            // [`LogReader::accept`] would find nothing to say about it and give this sample.
            Some(Item::Row(row))
                if row.plain()
                    && self.last_time_s.is_none_or(|p| row.time_s > p)
                    && self.seconds =>
            {
                let sample = row.sample(self.batch.first_line + row.line, None);
                self.next += 1;
                self.rows += 1;
                self.last_time_s = Some(sample.time_s);
                return Ok(Some(sample));
            }
            _ => {}
        }
        self.next_sample_slow()
    }

    /// The next samples as a run ([`SampleRun`]), `Ok(false)` at the end: the next sample and,
    /// when it is a plain row of a batch (`PlainRun`), the rest of its run (same label, no run,
    /// table angles or tilt, later in time). The same samples, errors and skips as
    /// [`LogReader::next_sample`], in the same order.
    ///
    /// # Errors
    /// As [`LogReader::next_sample`].
    pub fn next_run(&mut self, run: &mut SampleRun) -> Result<bool, InputError> {
        let Some(head) = self.next_sample()? else {
            run.clear();
            return Ok(false);
        };
        let temperatures = self.layout.has_temperature;
        run.start(head, temperatures);
        // The head was a plain row with more of its run after it: they all follow it.
        if let (true, Some(Item::Plain(plain_run))) =
            (self.trusted, self.batch.items.get(self.next))
        {
            let from = plain_run.start as usize + self.sub;
            let to = (plain_run.start + plain_run.len) as usize;
            let plain = &mut self.batch.plain;
            if from == 1 && to == plain.times_s.len() {
                // The head and the rest are all the batch's plain rows: the run takes the
                // columns themselves (its old vectors go back to be filled again).
                std::mem::swap(&mut run.times_s, &mut plain.times_s);
                std::mem::swap(&mut run.rates_dph, &mut plain.rates_dph);
                if temperatures {
                    std::mem::swap(&mut run.temperatures_c, &mut plain.temperatures_c);
                }
            } else {
                run.times_s.extend_from_slice(&plain.times_s[from..to]);
                run.rates_dph.extend_from_slice(&plain.rates_dph[from..to]);
                if temperatures {
                    run.temperatures_c
                        .extend_from_slice(&plain.temperatures_c[from..to]);
                }
            }
            let first_line = self.batch.first_line;
            run.lines.extend(
                plain.lines[from..to]
                    .iter()
                    .map(|&l| first_line + u64::from(l)),
            );
            self.rows += (to - from) as u64;
            self.last_time_s = run.times_s.last().copied();
            self.next += 1;
            self.sub = 0;
            self.trusted = false;
        }
        Ok(true)
    }

    /// The plain row at the cursor as a sample, accepted (its time follows the last sample's).
    #[inline]
    fn take_plain(&mut self, run: PlainRun) -> Sample {
        let i = run.start as usize + self.sub;
        let plain = &self.batch.plain;
        let sample = Sample {
            line: self.batch.first_line + u64::from(plain.lines[i]),
            time_s: plain.times_s[i],
            rate_dph: plain.rates_dph[i],
            position: run.position(),
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: None,
            temperature_c: plain.temperatures_c.get(i).copied().filter(|t| !t.is_nan()),
            tilt: None,
        };
        self.last_time_s = Some(sample.time_s);
        // The rest of the run follows this sample.
        self.trusted = self.step_plain(run);
        sample
    }

    /// Moves the cursor past the plain row at it (counted as read); returns whether rows of
    /// `run` remain.
    #[inline]
    fn step_plain(&mut self, run: PlainRun) -> bool {
        self.rows += 1;
        self.sub += 1;
        let more = self.sub < run.len as usize;
        if !more {
            self.next += 1;
            self.sub = 0;
        }
        more
    }

    fn next_sample_slow(&mut self) -> Result<Option<Sample>, InputError> {
        loop {
            if self.next == self.batch.items.len() {
                if let Some(e) = self.batch.io_error.take() {
                    return Err(InputError::file(&self.path, InputErrorKind::Io(e)));
                }
                if let Some(kind) = self.batch.fatal.take() {
                    self.finished = true;
                    return Err(InputError::at(&self.path, self.next_line, None, kind));
                }
                if self.finished {
                    return Ok(None);
                }
                // A pending batch whose parser is gone (it cannot panic on any input) would be
                // an I/O error of the reader's own.
                let received = self.batches.recv().map(|pending| {
                    pending.recv().unwrap_or_else(|_| Batch {
                        io_error: Some("the log's parsing thread stopped".into()),
                        ..Batch::default()
                    })
                });
                match received {
                    Ok(mut b) => {
                        b.first_line = self.next_line;
                        self.next_line += b.newlines;
                        // The producer clears the buffers when it fills them again: dropping
                        // the items visits each, which is the parsing threads' time, not ours.
                        let used = std::mem::replace(&mut self.batch, b);
                        // A full return channel just drops the buffers.
                        let _ = self.recycle.try_send(Buffers {
                            items: used.items,
                            plain: used.plain,
                            // The block's bytes, once both of its halves are done with.
                            block: Arc::try_unwrap(used.block).ok(),
                        });
                        self.next = 0;
                        self.sub = 0;
                        self.trusted = false;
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
            let result = match &self.batch.items[index] {
                Item::Plain(run) => {
                    let run = *run;
                    let i = run.start as usize + self.sub;
                    let time_s = self.batch.plain.times_s[i];
                    match self.order_error(time_s) {
                        None => Ok(self.take_plain(run)),
                        Some(kind) => {
                            // Refused: the next row of the run is checked in turn.
                            let line = self.batch.first_line + u64::from(self.batch.plain.lines[i]);
                            self.step_plain(run);
                            Err(InputError::at(
                                &self.path,
                                line,
                                Some(self.time_column + 1),
                                kind,
                            ))
                        }
                    }
                }
                Item::Row(row) => {
                    let row = *row;
                    self.next += 1;
                    self.rows += 1;
                    self.accept(row)
                }
                Item::Bad(_) => {
                    self.next += 1;
                    self.rows += 1;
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
                Item::Taken => {
                    self.next += 1;
                    self.rows += 1;
                    continue;
                }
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

    /// Why a sample at `time_s` may not follow the last one (a duplicate or earlier time).
    fn order_error(&self, time_s: f64) -> Option<InputErrorKind> {
        let previous_s = self.last_time_s?;
        if time_s == previous_s {
            Some(InputErrorKind::DuplicateTime { time_s })
        } else if time_s < previous_s {
            Some(InputErrorKind::TimeNotIncreasing { time_s, previous_s })
        } else {
            None
        }
    }

    /// Checks the order of time and resolves the run identifier of a parsed row.
    fn accept(&mut self, mut row: parse::Row) -> Result<Sample, InputError> {
        row.line += self.batch.first_line;
        if self.options.time_unit != TimeUnit::S {
            row.time_s *= self.options.time_unit.seconds();
        }
        if let Some(kind) = self.order_error(row.time_s) {
            return Err(InputError::at(
                &self.path,
                row.line,
                Some(self.time_column + 1),
                kind,
            ));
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
        Ok(row.sample(row.line, run))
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

pub(crate) fn resolve_columns(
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
        tilt: tilt_columns(path, &find)?,
    };
    let used = [
        Some(columns.time),
        Some(columns.rate),
        columns.position,
        columns.table_azimuth,
        columns.table_elevation,
        columns.run,
        columns.temperature,
        columns.tilt.map(|t| t.1),
        columns.tilt.map(|t| t.2),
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
        tilt_columns: columns.tilt.map(|t| t.0),
        ignored_columns,
    };
    Ok((columns, layout, options.rate_scale * unit.to_dph_factor()))
}

/// The tilt sensor's pair of columns, if the header has one: both columns of a pair, and one pair
/// only (docs/log-format.md, "Measured tilt").
pub(crate) fn tilt_columns(
    path: &str,
    find: &dyn Fn(&str) -> Option<usize>,
) -> Result<Option<(TiltColumns, usize, usize)>, InputError> {
    let pairs = [
        (
            TiltColumns::Accel,
            columns::ACCEL_ALONG_MPS2,
            columns::ACCEL_CROSS_MPS2,
        ),
        (
            TiltColumns::Inclinometer,
            columns::BASE_TILT_X_DEG,
            columns::BASE_TILT_Y_DEG,
        ),
    ];
    let mut found = None;
    for (kind, a, b) in pairs {
        match (find(a), find(b)) {
            (None, None) => {}
            (Some(ca), Some(cb)) => {
                if found.is_some() {
                    return Err(InputError::file(
                        path,
                        InputErrorKind::Invalid(
                            "the header has both accelerometer and inclinometer tilt columns: keep one pair"
                                .into(),
                        ),
                    ));
                }
                found = Some((kind, ca, cb));
            }
            (Some(_), None) | (None, Some(_)) => {
                let (have, missing) = if find(a).is_some() { (a, b) } else { (b, a) };
                return Err(InputError::file(
                    path,
                    InputErrorKind::Invalid(format!(
                        "the header has {have} but not {missing}: tilt columns come in pairs"
                    )),
                ));
            }
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reader of `text` as `t.csv` with the labels U1 and U2.
    fn reader(text: &str, options: &LogOptions) -> Result<LogReader, InputError> {
        let labels = vec!["U1".to_string(), "U2".to_string()];
        LogReader::from_reader(
            Box::new(std::io::Cursor::new(text.as_bytes().to_vec())),
            "t.csv",
            &labels,
            options,
        )
    }

    fn read_all(text: &str, options: &LogOptions) -> Result<(Vec<Sample>, SkipLog), InputError> {
        let mut r = reader(text, options)?;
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

    /// The samples of `next_run` flattened, then its error (or `None` at the end).
    fn read_runs(text: &str, options: &LogOptions) -> (Vec<Sample>, usize, Option<String>) {
        let mut r = reader(text, options).unwrap();
        let mut run = SampleRun::default();
        let mut out = Vec::new();
        let mut runs = 0;
        loop {
            match r.next_run(&mut run) {
                Ok(true) => {
                    runs += 1;
                    out.extend((0..run.len()).map(|i| run.sample(i)));
                }
                Ok(false) => return (out, runs, None),
                Err(e) => return (out, runs, Some(e.to_string())),
            }
        }
    }

    /// A reader that hands its bytes over in reads of the given sizes (then the rest), so that
    /// blocks end at arbitrary lines.
    struct Pieces {
        bytes: Vec<u8>,
        sizes: Vec<usize>,
        at: usize,
        read: usize,
    }

    impl Read for Pieces {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let size = self.sizes.get(self.read).copied().unwrap_or(usize::MAX);
            self.read += 1;
            let n = size.min(buf.len()).min(self.bytes.len() - self.at);
            buf[..n].copy_from_slice(&self.bytes[self.at..self.at + n]);
            self.at += n;
            Ok(n)
        }
    }

    /// One generated data row: a time step (0: the previous time again; negative: backwards),
    /// how the rate is written, the label, and whether the line ends with CR LF.
    fn generated_row() -> impl proptest::strategy::Strategy<Value = (i32, u32, u8, bool, u8)> {
        use proptest::prelude::*;
        (
            prop_oneof![20 => 1i32..3, 1 => Just(0), 1 => -3i32..0],
            0u32..2_000_000,
            0u8..6,
            proptest::bool::weighted(0.1),
            0u8..20,
        )
    }

    proptest::proptest! {
        /// Against a reference written here with `str::parse`: the reader's samples (by runs,
        /// with blocks ending anywhere) are those of the log's good rows, in order, with their
        /// lines; in lenient mode the bad rows are skipped, else the first is the error, at its
        /// line. Times in milliseconds when `ms`.
        #[test]
        fn runs_are_the_rows_of_a_reference_parse(
            rows in proptest::collection::vec(generated_row(), 1..400),
            sizes in proptest::collection::vec(1usize..300, 0..40),
            lenient in proptest::bool::ANY,
            ms in proptest::bool::ANY,
        ) {
            let labels = ["U1", "U2", ""];
            let mut text = String::from(if ms { "# generated\ntime_ms,rate_dph,position\n" } else { "time_s,rate_dph,position\n" });
            let mut tick = 1000i64;
            let mut line = 1u64 + u64::from(ms);
            // (line, time text, rate text, label, good?)
            let mut expected: Vec<(u64, String, String, &str)> = Vec::new();
            let mut bad_lines = Vec::new();
            for (step, rate, label, crlf, kind) in rows {
                tick += i64::from(step);
                let time = format!("{}.{:03}", tick / 1000, tick % 1000);
                let rate_text = format!("{}{}.{:04}", if rate % 3 == 0 { "-" } else { "" }, rate / 10_000, rate % 10_000);
                let (rate_text, label) = match kind {
                    0 => ("x".to_string(), labels[0]),
                    1 => (rate_text, "U9"),
                    _ => (rate_text, labels[usize::from(label % 3)]),
                };
                text.push_str(&format!("{time},{rate_text},{label}{}\n", if crlf { "\r" } else { "" }));
                line += 1;
                if kind % 7 == 3 {
                    text.push_str("# a comment\n");
                    line += 1;
                }
                expected.push((line - u64::from(kind % 7 == 3), time, rate_text, label));
            }
            // The reference: good rows in order; a row whose time is not after the last good
            // row's, a bad number or an unknown label is bad.
            let scale = if ms { 1e-3 } else { 1.0 };
            let mut good: Vec<(u64, f64, f64, Option<usize>)> = Vec::new();
            let mut last: Option<f64> = None;
            for (line, time, rate, label) in &expected {
                let t = time.parse::<f64>().unwrap() * scale;
                let r = rate.parse::<f64>().ok();
                let position = match *label {
                    "" => Some(None),
                    "U1" => Some(Some(0)),
                    "U2" => Some(Some(1)),
                    _ => None,
                };
                match (r, position) {
                    (Some(r), Some(p)) if last.is_none_or(|l| t > l) => {
                        good.push((*line, t, r, p));
                        last = Some(t);
                    }
                    _ => bad_lines.push(*line),
                }
            }
            let options = LogOptions {
                lenient,
                time_unit: if ms { TimeUnit::Ms } else { TimeUnit::S },
                time_column: if ms { "time_ms".into() } else { columns::TIME_S.into() },
                ..LogOptions::default()
            };
            let input = Pieces { bytes: text.into_bytes(), sizes, at: 0, read: 0 };
            let labels = vec!["U1".to_string(), "U2".to_string()];
            let mut reader = LogReader::from_reader(Box::new(input), "t.csv", &labels, &options).unwrap();
            let mut run = SampleRun::default();
            let mut got = Vec::new();
            let error = loop {
                match reader.next_run(&mut run) {
                    Ok(true) => got.extend((0..run.len()).map(|i| {
                        let s = run.sample(i);
                        (s.line, s.time_s, s.rate_dph, s.position)
                    })),
                    Ok(false) => break None,
                    Err(e) => break Some(e),
                }
            };
            let bits = |v: &[(u64, f64, f64, Option<usize>)]| {
                v.iter().map(|&(l, t, r, p)| (l, t.to_bits(), r.to_bits(), p)).collect::<Vec<_>>()
            };
            if lenient || bad_lines.is_empty() {
                proptest::prop_assert!(error.is_none(), "{:?}", error);
                proptest::prop_assert_eq!(bits(&got), bits(&good));
                proptest::prop_assert_eq!(reader.skipped().count, bad_lines.len() as u64);
            } else {
                let first_bad = bad_lines[0];
                let before: Vec<_> = good.iter().copied().filter(|g| g.0 < first_bad).collect();
                proptest::prop_assert_eq!(bits(&got), bits(&before));
                let message = error.map(|e| e.to_string()).unwrap_or_default();
                let at_line = format!("t.csv:{first_bad}:");
                proptest::prop_assert!(message.starts_with(&at_line), "{}", message);
            }
        }
    }

    #[test]
    fn runs_are_the_samples_and_errors_of_next_sample() {
        let texts = [
            // Labels, empty labels, a run column, a temperature on some rows, a table angle.
            "time_s,rate_dph,position,temperature_c\n0,1,U1,20\n1,2,U1,\n2,3,U1,21\n3,4,,\n4,5,,\n5,6,U2,\n6,7,U2,22\n",
            "time_s,rate_dph,position,run\n0,1,U1,a\n1,2,U1,a\n2,3,U1,b\n3,4,U2,\n4,5,U2,\n",
            "time_s,rate_dph,position,table_azimuth_deg\n0,1,U1,\n1,2,U1,\n2,3,U1,90\n3,4,U1,\n",
            // Bad rows: skipped in lenient mode, the error otherwise, after the same samples.
            "time_s,rate_dph,position\n0,1,U1\n1,2,U1\n2,x,U1\n3,4,U1\n3,5,U1\n2.5,5,U1\n4,6,U3\n5,7,U1\n6,8,U1\n",
        ];
        for text in texts {
            for lenient in [false, true] {
                let options = LogOptions {
                    lenient,
                    ..LogOptions::default()
                };
                let one_by_one = read_all(text, &options);
                let (samples, runs, error) = read_runs(text, &options);
                match one_by_one {
                    Ok((expected, _)) => {
                        assert_eq!(samples, expected, "{text:?}");
                        assert_eq!(error, None);
                        assert!(runs < expected.len(), "rows are taken in runs: {text:?}");
                    }
                    Err(e) => {
                        assert_eq!(error, Some(e.to_string()), "{text:?}");
                        assert_eq!(samples.len(), 2, "{text:?}");
                    }
                }
            }
        }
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

    /// A stream that returns at most one queued chunk per read and blocks until the next one
    /// is queued (0 bytes once the sender is gone): the slowest writer a reader can meet.
    struct ChunkReader {
        chunks: std::sync::mpsc::Receiver<Vec<u8>>,
        pending: Vec<u8>,
        at: usize,
    }

    impl ChunkReader {
        fn new(chunks: std::sync::mpsc::Receiver<Vec<u8>>) -> Self {
            Self {
                chunks,
                pending: Vec::new(),
                at: 0,
            }
        }
    }

    impl Read for ChunkReader {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.at == self.pending.len() {
                match self.chunks.recv() {
                    Ok(chunk) => {
                        self.pending = chunk;
                        self.at = 0;
                    }
                    Err(_) => return Ok(0),
                }
            }
            let n = buf.len().min(self.pending.len() - self.at);
            buf[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
            self.at += n;
            Ok(n)
        }
    }

    /// Runs `next_sample` on its own thread and forwards each outcome (`None` at the end), so
    /// that a reader that waits for more input fails the test instead of hanging it.
    fn forward_samples(
        mut reader: LogReader,
    ) -> std::sync::mpsc::Receiver<Result<Option<Sample>, String>> {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || loop {
            let got = reader.next_sample().map_err(|e| e.to_string());
            let end = !matches!(got, Ok(Some(_)));
            if tx.send(got).is_err() || end {
                return;
            }
        });
        rx
    }

    /// Only a reader that failed to deliver waits this long (the handshakes decide the order).
    const STUCK: std::time::Duration = std::time::Duration::from_secs(60);

    /// Takes `n` samples, letting the writer go on (`go`) only after each has arrived, then
    /// the end of the input.
    fn each_before_the_writer_goes_on(
        samples: std::sync::mpsc::Receiver<Result<Option<Sample>, String>>,
        go: &std::sync::mpsc::Sender<()>,
        n: usize,
    ) -> Vec<Sample> {
        let mut got = Vec::with_capacity(n);
        for _ in 0..n {
            let sample = samples.recv_timeout(STUCK);
            got.push(
                sample
                    .expect("a sample before the writer wrote on")
                    .unwrap()
                    .unwrap(),
            );
            go.send(()).unwrap();
        }
        assert_eq!(samples.recv_timeout(STUCK).unwrap(), Ok(None));
        got
    }

    #[test]
    fn a_pipe_delivers_each_sample_before_the_writer_writes_the_next() {
        let (pipe_in, mut pipe_out) = std::io::pipe().unwrap();
        let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
        let writer = std::thread::spawn(move || {
            use std::io::Write;
            pipe_out.write_all(b"time_s,rate_dph\n0,10\n").unwrap();
            for i in 1..4 {
                // Wait until the reader has handed over the previous sample.
                go_rx.recv().unwrap();
                pipe_out
                    .write_all(format!("{i},{}\n", 10 + i).as_bytes())
                    .unwrap();
            }
            go_rx.recv().unwrap();
            // Dropping the pipe's end closes it.
        });
        let labels: Vec<String> = Vec::new();
        let reader =
            LogReader::from_reader(Box::new(pipe_in), "pipe", &labels, &LogOptions::default())
                .unwrap();
        let got = each_before_the_writer_goes_on(forward_samples(reader), &go_tx, 4);
        let got: Vec<_> = got.iter().map(|s| (s.line, s.time_s, s.rate_dph)).collect();
        assert_eq!(
            got,
            [
                (2, 0.0, 10.0),
                (3, 1.0, 11.0),
                (4, 2.0, 12.0),
                (5, 3.0, 13.0)
            ]
        );
        writer.join().unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn open_of_a_fifo_delivers_each_sample_before_the_writer_writes_the_next() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("gyro.fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("no mkfifo: skipped");
            return;
        }
        let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
        let path = fifo.clone();
        let writer = std::thread::spawn(move || {
            use std::io::Write;
            // Opening for writing waits for the reader's open.
            let mut out = std::fs::OpenOptions::new().write(true).open(path).unwrap();
            out.write_all(b"time_s,rate_dph\n0,10\n").unwrap();
            go_rx.recv().unwrap();
            out.write_all(b"1,11\n").unwrap();
            go_rx.recv().unwrap();
        });
        let labels: Vec<String> = Vec::new();
        let reader = LogReader::open(&fifo, &labels, &LogOptions::default()).unwrap();
        let got = each_before_the_writer_goes_on(forward_samples(reader), &go_tx, 2);
        let got: Vec<_> = got.iter().map(|s| (s.line, s.rate_dph)).collect();
        assert_eq!(got, [(2, 10.0), (3, 11.0)]);
        writer.join().unwrap();
    }

    #[test]
    fn a_one_line_per_read_stream_delivers_before_the_writer_closes() {
        let (chunks_tx, chunks_rx) = std::sync::mpsc::channel();
        for line in [
            "# note\n",
            "time_s,rate_dph,position\n",
            "0.5,1,U1\n",
            "1.5,2,U2\n",
        ] {
            chunks_tx.send(line.as_bytes().to_vec()).unwrap();
        }
        let labels = vec!["U1".to_string(), "U2".to_string()];
        let reader = LogReader::from_reader(
            Box::new(ChunkReader::new(chunks_rx)),
            "serial",
            &labels,
            &LogOptions::default(),
        )
        .unwrap();
        let samples = forward_samples(reader);
        let first = samples.recv_timeout(STUCK).unwrap().unwrap().unwrap();
        assert_eq!((first.line, first.position), (3, Some(0)));
        let second = samples.recv_timeout(STUCK).unwrap().unwrap().unwrap();
        assert_eq!((second.line, second.position), (4, Some(1)));
        // A line in two pieces is one sample, delivered when its end comes.
        chunks_tx.send(b"2.5,".to_vec()).unwrap();
        chunks_tx.send(b"3,U1\n".to_vec()).unwrap();
        let third = samples.recv_timeout(STUCK).unwrap().unwrap().unwrap();
        assert_eq!((third.line, third.rate_dph), (5, 3.0));
        drop(chunks_tx);
        assert_eq!(samples.recv_timeout(STUCK).unwrap(), Ok(None));
    }

    /// Everything a reader gives: the samples, the runs, the rows, the skips and the error.
    type Outcome = (Vec<Sample>, Vec<String>, u64, SkipLog, Option<String>);

    fn drain(mut r: LogReader) -> Outcome {
        let mut samples = Vec::new();
        let error = loop {
            match r.next_sample() {
                Ok(Some(s)) => samples.push(s),
                Ok(None) => break None,
                Err(e) => break Some(e.to_string()),
            }
        };
        (
            samples,
            r.runs().to_vec(),
            r.rows(),
            r.skipped().clone(),
            error,
        )
    }

    /// The outcome through `open` of a file and through a stream that gives one line per read.
    fn file_and_stream(text: &[u8], options: &LogOptions) -> (Outcome, Outcome) {
        let labels: Vec<String> = (1..=6).map(|i| format!("U{i}")).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        std::fs::write(&path, text).unwrap();
        let name = path.display().to_string();
        let from_file = drain(LogReader::open(&path, &labels, options).unwrap());
        let (tx, rx) = std::sync::mpsc::channel();
        for line in text.split_inclusive(|&b| b == b'\n') {
            tx.send(line.to_vec()).unwrap();
        }
        drop(tx);
        let stream =
            LogReader::from_reader(Box::new(ChunkReader::new(rx)), &name, &labels, options);
        (from_file, drain(stream.unwrap()))
    }

    #[test]
    fn the_stream_path_gives_the_file_path_samples_lines_and_errors() {
        let example = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/paper-campaign.csv"
        ))
        .unwrap();
        let (file, stream) = file_and_stream(&example, &LogOptions::default());
        assert_eq!(file.0.len(), 6240);
        assert_eq!(file.4, None);
        assert_eq!(file, stream);
        // Bad rows: the same message at the same line and column, fatal or skipped.
        let text = String::from_utf8(example).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines[3000] = "1e999,1,U1,21.0,p1";
        lines[4000] = "5.5,x,U2,21.0,p1";
        lines[5000] = "0.5,1,U2,21.0,p1";
        let bad = lines.join("\n");
        let (file, stream) = file_and_stream(bad.as_bytes(), &LogOptions::default());
        assert!(
            file.4.as_deref().is_some_and(|e| e.contains(":3001:1:")),
            "{:?}",
            file.4
        );
        assert_eq!(file, stream);
        let lenient = LogOptions {
            lenient: true,
            ..LogOptions::default()
        };
        let (file, stream) = file_and_stream(bad.as_bytes(), &lenient);
        assert_eq!(file.3.count, 3, "{:?}", file.3);
        assert_eq!(file, stream);
    }
}
