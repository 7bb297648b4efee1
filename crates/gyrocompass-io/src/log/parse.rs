//! Line-level parsing of log blocks, off the consumer's thread.
//!
//! The producer reads blocks of whole lines and has each block parsed in two halves as rayon tasks
//! while it reads the next, so both cores split and convert fields while the consumer segments and
//! reduces. A line of the commonest layout goes the fastest way first ([`super::fast`]); a plain
//! line (no quote, plain decimals, known labels, the header's field count, values in range) is
//! parsed in one pass over its bytes ([`RowParser::plain_row`]); any other line goes the general way
//! ([`RowParser::parse_line`]), which alone decides errors: fields split with `memchr` on the
//! delimiter, or for a line with a quote by a quote-aware splitter (RFC 4180 quoting by
//! [`split_quoted`], one line at a time: quoted fields may not span lines). Both ways give the
//! same row bit for bit (tested). Time order and run identifiers are left to the consumer, which
//! sees the rows in file order.

use std::io::Read;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;

use super::{read_more, Columns};
use crate::InputErrorKind;
use gyrocompass_pipeline::source::{Sample, TiltColumns, TiltReading};

/// A field of the `run` column: a byte range of the block, or (from a quoted line) an owned copy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum RunField {
    /// `block[a..b]`.
    Block(u32, u32),
    /// `extra[i]`.
    Extra(u32),
}

/// A parsed row before the time-order check, packed into 80 bytes (rows are the bulk of what
/// crosses between threads): absent optional numbers are NaN (parsed values are always finite),
/// an absent position is `u32::MAX`; the tilt pair is NaN without tilt columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Row {
    pub line: u64,
    pub time_s: f64,
    pub rate_dph: f64,
    table_azimuth_deg: f64,
    table_elevation_deg: f64,
    temperature_c: f64,
    position: u32,
    run_a: u32,
    run_b: u32,
    /// 0: no run, 1: `Block(run_a, run_b)`, 2: `Extra(run_a)`.
    run_kind: u8,
    /// 0: no tilt reading, 1: accelerometers, 2: inclinometer.
    tilt_kind: u8,
    /// The tilt pair (along, cross m/s²; or x, y degrees).
    tilt: [f64; 2],
}

fn packed(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

fn unpacked(v: f64) -> Option<f64> {
    (!v.is_nan()).then_some(v)
}

impl Row {
    #[allow(clippy::too_many_arguments)]
    fn new(
        line: u64,
        time_s: f64,
        rate_dph: f64,
        position: Option<usize>,
        table_azimuth_deg: Option<f64>,
        table_elevation_deg: Option<f64>,
        temperature_c: Option<f64>,
        run: Option<RunField>,
        tilt: Option<TiltReading>,
    ) -> Self {
        let (run_kind, run_a, run_b) = match run {
            None => (0, 0, 0),
            Some(RunField::Block(a, b)) => (1, a, b),
            Some(RunField::Extra(i)) => (2, i, 0),
        };
        Self {
            line,
            time_s,
            rate_dph,
            table_azimuth_deg: packed(table_azimuth_deg),
            table_elevation_deg: packed(table_elevation_deg),
            temperature_c: packed(temperature_c),
            // Labels are a cyclogram's few positions: far below u32::MAX.
            position: position.map_or(u32::MAX, |p| p as u32),
            run_a,
            run_b,
            run_kind,
            tilt_kind: match tilt {
                None => 0,
                Some(TiltReading::Accel { .. }) => 1,
                Some(TiltReading::Base { .. }) => 2,
            },
            tilt: match tilt {
                None => [f64::NAN; 2],
                Some(TiltReading::Accel {
                    along_mps2,
                    cross_mps2,
                }) => [along_mps2, cross_mps2],
                Some(TiltReading::Base { x_deg, y_deg }) => [x_deg, y_deg],
            },
        }
    }

    /// The temperature, NaN without one (NaN is never a row's reading).
    #[inline]
    pub fn temperature_or_nan(&self) -> f64 {
        self.temperature_c
    }

    /// Whether the row goes into a batch's plain runs ([`PlainRun`]): no run identifier, table
    /// angles or tilt reading.
    #[inline]
    pub fn continues_plainly(&self) -> bool {
        self.run_kind == 0
            && self.tilt_kind == 0
            && self.table_azimuth_deg.is_nan()
            && self.table_elevation_deg.is_nan()
    }

    /// Whether the row has no run identifier (its sample needs nothing from the consumer but
    /// the time-order check).
    #[inline]
    pub fn plain(&self) -> bool {
        self.run_kind == 0
    }

    /// The row's sample at file line `line`, with the run index `run`.
    #[inline]
    pub fn sample(&self, line: u64, run: Option<usize>) -> Sample {
        Sample {
            line,
            time_s: self.time_s,
            rate_dph: self.rate_dph,
            position: self.position(),
            table_azimuth_deg: self.table_azimuth_deg(),
            table_elevation_deg: self.table_elevation_deg(),
            run,
            temperature_c: self.temperature_c(),
            tilt: self.tilt(),
        }
    }

    pub fn tilt(&self) -> Option<TiltReading> {
        let [a, b] = self.tilt;
        match self.tilt_kind {
            1 => Some(TiltReading::Accel {
                along_mps2: a,
                cross_mps2: b,
            }),
            2 => Some(TiltReading::Base { x_deg: a, y_deg: b }),
            _ => None,
        }
    }

    pub fn position(&self) -> Option<usize> {
        (self.position != u32::MAX).then_some(self.position as usize)
    }

    pub fn table_azimuth_deg(&self) -> Option<f64> {
        unpacked(self.table_azimuth_deg)
    }

    pub fn table_elevation_deg(&self) -> Option<f64> {
        unpacked(self.table_elevation_deg)
    }

    pub fn temperature_c(&self) -> Option<f64> {
        unpacked(self.temperature_c)
    }

    pub fn run(&self) -> Option<RunField> {
        match self.run_kind {
            1 => Some(RunField::Block(self.run_a, self.run_b)),
            2 => Some(RunField::Extra(self.run_a)),
            _ => None,
        }
    }
}

/// A bad row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BadRow {
    pub line: u64,
    pub column: Option<usize>,
    pub kind: InputErrorKind,
}

/// One line's outcome, or a run of plain rows.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Item {
    /// A row with a run identifier, table angles or a tilt reading.
    Row(Row),
    Bad(Box<BadRow>),
    /// Rows in the batch's columns ([`PlainRun`]).
    Plain(PlainRun),
    /// Already handed to the consumer.
    Taken,
}

/// Consecutive rows of a batch held in its columns ([`PlainColumns`], from `start`): of one
/// position label (or none), without a run identifier, table angles or a tilt reading, each
/// later in time than the one before (times already in seconds). They need nothing from the
/// consumer but the time-order check of the first one that it accepts: the rest follow it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlainRun {
    /// The label's index, `u32::MAX` for none.
    pub position: u32,
    pub start: u32,
    pub len: u32,
}

impl PlainRun {
    /// The label's index.
    pub fn position(&self) -> Option<usize> {
        (self.position != u32::MAX).then_some(self.position as usize)
    }
}

/// The plain rows of a batch, column by column.
#[derive(Debug, Default, Clone)]
pub(crate) struct PlainColumns {
    /// Times in seconds (converted from the log's unit).
    pub times_s: Vec<f64>,
    /// Rates in °/h.
    pub rates_dph: Vec<f64>,
    /// Lines relative to the batch's first line.
    pub lines: Vec<u32>,
    /// Temperatures, NaN for none; empty when the layout has no temperature column.
    pub temperatures_c: Vec<f64>,
}

impl PlainColumns {
    fn clear(&mut self) {
        self.times_s.clear();
        self.rates_dph.clear();
        self.lines.clear();
        self.temperatures_c.clear();
    }

    fn reserve(&mut self, rows: usize, temperatures: bool) {
        self.times_s.reserve(rows);
        self.rates_dph.reserve(rows);
        self.lines.reserve(rows);
        if temperatures {
            self.temperatures_c.reserve(rows);
        }
    }

    /// Whether every time is later than the one before (the runs were formed by label only).
    fn ordered(&self) -> bool {
        // Compared in lanes, the whole way: no early exit to wait on.
        self.times_s
            .windows(2)
            .fold(true, |ordered, w| ordered & (w[1] > w[0]))
    }
}

/// Splits the plain runs of `items` where a time is not later than the one before (the runs are
/// formed by label only, while the fastest way's times are still mantissas).
fn split_disordered_runs(items: &mut Vec<Item>, times_s: &[f64]) {
    let formed = std::mem::take(items);
    for item in formed {
        let Item::Plain(run) = item else {
            items.push(item);
            continue;
        };
        let (start, end) = (run.start as usize, (run.start + run.len) as usize);
        let mut from = start;
        for i in start + 1..end {
            if times_s[i] <= times_s[i - 1] {
                items.push(Item::Plain(PlainRun {
                    start: from as u32,
                    len: (i - from) as u32,
                    ..run
                }));
                from = i;
            }
        }
        items.push(Item::Plain(PlainRun {
            start: from as u32,
            len: (end - from) as u32,
            ..run
        }));
    }
}

/// The plain run being filled: its label and its first row in the columns.
struct OpenRun {
    position: u32,
    start: usize,
}

/// A number as a signed mantissa and its count of fraction digits (the fastest way's form, in
/// which the division by the power of ten is yet to be made).
type Mantissa = (f64, u8);

/// A plain row on its way into the columns: time (s) and rate (°/h), the label's index, the
/// temperature or NaN.
type PlainRow = (f64, f64, u32, f64);

/// Ends the `open` run as an [`Item::Plain`] of the rows from its start to the columns' end.
fn close_run(items: &mut Vec<Item>, plain: &PlainColumns, open: Option<OpenRun>) {
    if let Some(run) = open {
        // A block's rows are far fewer than u32::MAX.
        items.push(Item::Plain(PlainRun {
            position: run.position,
            start: run.start as u32,
            len: (plain.times_s.len() - run.start) as u32,
        }));
    }
}

/// Lines taken the fastest way in one go ([`RowParser::fast_chunk`]).
const FAST_CHUNK: usize = 128;

/// Up to [`FAST_CHUNK`] lines taken the fastest way, held in fixed arrays until they join the
/// columns together ([`append_chunk`]): the loop over lines then writes to its own memory, with
/// no capacity check or length store per row and column.
struct FastChunk {
    times: [Mantissa; FAST_CHUNK],
    rates: [Mantissa; FAST_CHUNK],
    positions: [u32; FAST_CHUNK],
}

impl Default for FastChunk {
    fn default() -> Self {
        Self {
            times: [(0.0, 0); FAST_CHUNK],
            rates: [(0.0, 0); FAST_CHUNK],
            positions: [0; FAST_CHUNK],
        }
    }
}

/// Appends the first `n` rows of `chunk` (lines `line_no..`) to the columns and their runs, as
/// [`RowParser::push_plain`] of each would. The mantissas become values here, as the one-pass
/// way forms them (the division by the power of ten, then the time's unit and the rate's
/// factor): in a loop of their own, the divisions do not wait on each other, where in the
/// parsing loop each one's latency held up the row.
fn append_chunk(
    items: &mut Vec<Item>,
    plain: &mut PlainColumns,
    open: &mut Option<OpenRun>,
    (chunk, n): (&FastChunk, usize),
    line_no: u64,
    (time_scale, rate_factor): (Option<f64>, f64),
) {
    let base = plain.times_s.len();
    for (i, &position) in chunk.positions[..n].iter().enumerate() {
        if open.as_ref().is_none_or(|run| run.position != position) {
            if let Some(run) = open.take() {
                items.push(Item::Plain(PlainRun {
                    position: run.position,
                    start: run.start as u32,
                    len: (base + i - run.start) as u32,
                }));
            }
            *open = Some(OpenRun {
                position,
                start: base + i,
            });
        }
    }
    let value = |&(m, k): &Mantissa| m / EXACT_POW10[usize::from(k & 15)];
    let times = chunk.times[..n].iter().map(value);
    match time_scale {
        Some(scale) => plain.times_s.extend(times.map(|t| t * scale)),
        None => plain.times_s.extend(times),
    }
    let rates = chunk.rates[..n].iter().map(value);
    plain.rates_dph.extend(rates.map(|r| r * rate_factor));
    // A block's lines are far fewer than u32::MAX (a block is a few MiB).
    let first = line_no as u32;
    plain.lines.extend(first..first + n as u32);
}

/// A batch's buffers, handed back by the consumer to be filled again (no fresh pages per block).
#[derive(Debug, Default)]
pub(crate) struct Buffers {
    pub items: Vec<Item>,
    pub plain: PlainColumns,
    /// A block's bytes that nothing points into any more, to read a later block into.
    pub block: Option<Vec<u8>>,
}

/// Parsed lines of one block, in order.
#[derive(Debug, Default)]
pub(crate) struct Batch {
    pub items: Vec<Item>,
    /// The rows of the [`Item::Plain`] runs.
    pub plain: PlainColumns,
    /// The bytes the rows' run ranges point into (shared by the two halves of a block).
    pub block: Arc<Vec<u8>>,
    pub extra: Vec<Vec<u8>>,
    /// The 1-based file line of the batch's first line; item lines are relative to it. Set by
    /// the consumer, which counts the lines of the batches before ([`Batch::newlines`]).
    pub first_line: u64,
    /// The newlines of the batch's text.
    pub newlines: u64,
    pub io_error: Option<String>,
    /// An error that ends the reading even in lenient mode, at the line after all the batches
    /// before.
    pub fatal: Option<InputErrorKind>,
}

/// A batch on its way: parsed on the rayon pool and sent when ready; the consumer takes these in
/// file order, so that reading the next block and parsing go on at once.
pub(crate) type PendingBatch = Receiver<Batch>;

/// A batch that is ready at once (an error).
fn ready_batch(batch: Batch) -> PendingBatch {
    let (tx, rx) = sync_channel(1);
    // The receiver is alive here, and the channel has room for one.
    let _ = tx.send(batch);
    rx
}

pub use gyrocompass_core::text::EXCERPT_CHARS;
pub use gyrocompass_pipeline::text::{cut, escape_controls, excerpt, excerpt_escaped};

/// [`excerpt`] of raw bytes (invalid UTF-8 replaced).
pub(crate) fn excerpt_bytes(bytes: &[u8]) -> String {
    let head = &bytes[..bytes.len().min(4 * EXCERPT_CHARS + 4)];
    let text = String::from_utf8_lossy(head);
    let short = excerpt(&text);
    if head.len() < bytes.len() && !short.ends_with('…') {
        format!("{short}…")
    } else {
        short
    }
}

/// The error of a line longer than [`super::MAX_LINE_BYTES`].
pub(crate) fn long_line_error() -> InputErrorKind {
    InputErrorKind::Csv(format!(
        "a line longer than {} MiB (not a text log?)",
        super::MAX_LINE_BYTES >> 20
    ))
}

/// The error of a NUL byte before the header.
pub(crate) fn binary_error() -> InputErrorKind {
    InputErrorKind::Csv("a NUL byte: binary data, not a text log".into())
}

/// Whether the line ends are CR only (classic Mac): the first line end is a CR not followed by
/// LF. `None` while `buf` holds no line end yet that decides it (and more is to come).
pub(crate) fn cr_only_line_ends(buf: &[u8], at_end: bool) -> Option<bool> {
    match memchr::memchr2(b'\r', b'\n', buf) {
        None => at_end.then_some(false),
        Some(i) if buf[i] == b'\n' => Some(false),
        Some(i) => match buf.get(i + 1) {
            Some(&next) => Some(next != b'\n'),
            None => at_end.then_some(true),
        },
    }
}

/// Replaces every CR by LF.
pub(crate) fn cr_to_lf(bytes: &mut [u8]) {
    for b in bytes.iter_mut().filter(|b| **b == b'\r') {
        *b = b'\n';
    }
}

/// A reader that turns CR line ends into LF.
pub(crate) struct CrToLf(pub Box<dyn Read + Send>);

impl Read for CrToLf {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.0.read(buf)?;
        cr_to_lf(&mut buf[..n]);
        Ok(n)
    }
}

/// Whether a line is a comment (`#` first) or blank; such lines are skipped but counted.
pub(crate) fn is_skipped_line(line: &[u8]) -> bool {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    line.first().is_none_or(|&b| b == b'#')
}

/// Splits one line (without its newline) into owned fields, honouring quotes.
pub(crate) fn split_owned(line: &[u8], delimiter: u8) -> Result<Vec<Vec<u8>>, InputErrorKind> {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    let mut ranges = Vec::new();
    let mut scratch = Vec::new();
    let data = split(line, delimiter, &mut ranges, &mut scratch)?;
    Ok(ranges.iter().map(|&(a, b)| data[a..b].to_vec()).collect())
}

/// Splits a line into field ranges of the returned slice (the line itself, or `scratch` holding
/// the unquoted fields of a quoted line).
fn split<'a>(
    line: &'a [u8],
    delimiter: u8,
    ranges: &mut Vec<(usize, usize)>,
    scratch: &'a mut Vec<u8>,
) -> Result<&'a [u8], InputErrorKind> {
    ranges.clear();
    if memchr::memchr(b'"', line).is_none() {
        let mut start = 0;
        for i in memchr::memchr_iter(delimiter, line) {
            ranges.push((start, i));
            start = i + 1;
        }
        ranges.push((start, line.len()));
        return Ok(line);
    }
    split_quoted(line, delimiter, ranges, scratch)?;
    Ok(&scratch[..])
}

/// RFC 4180 splitting of one line with quotes: `"a,b"` is one field, `""` inside quotes is a quote.
fn split_quoted(
    line: &[u8],
    delimiter: u8,
    ranges: &mut Vec<(usize, usize)>,
    out: &mut Vec<u8>,
) -> Result<(), InputErrorKind> {
    out.clear();
    let mut i = 0;
    loop {
        let start = out.len();
        // Spaces before an opening quote are allowed (and dropped).
        let lead = line[i..].iter().take_while(|b| **b == b' ').count();
        if line.get(i + lead) == Some(&b'"') {
            i += lead + 1;
            loop {
                match (line.get(i), line.get(i + 1)) {
                    (None, _) => {
                        return Err(InputErrorKind::Csv(
                            "unclosed quote (quoted fields may not span lines)".into(),
                        ))
                    }
                    (Some(b'"'), Some(b'"')) => {
                        out.push(b'"');
                        i += 2;
                    }
                    (Some(b'"'), _) => {
                        i += 1;
                        break;
                    }
                    (Some(&b), _) => {
                        out.push(b);
                        i += 1;
                    }
                }
            }
        }
        while let Some(&b) = line.get(i) {
            if b == delimiter {
                break;
            }
            out.push(b);
            i += 1;
        }
        ranges.push((start, out.len()));
        if i >= line.len() {
            return Ok(());
        }
        i += 1;
    }
}

/// Bytes asked of the input per read while a block fills.
const READ_STEP_BYTES: usize = 1 << 16;

/// The largest rate magnitude accepted, °/h: finite rates above about 1e154 overflow the squares
/// and sums of the dwell reduction and the estimators into infinities and NaN, which would give a
/// result built on garbage. Real gyros stay below 1e7 °/h.
pub const MAX_ABS_RATE_DPH: f64 = 1e150;

/// Parses the lines of blocks.
#[derive(Debug, Clone)]
pub(crate) struct RowParser {
    columns: Columns,
    n_fields: usize,
    delimiter: u8,
    labels: Vec<Vec<u8>>,
    rate_factor: f64,
    names: Vec<String>,
    /// What each column of a row is, for [`RowParser::plain_row`].
    roles: Vec<Role>,
    /// [`short_key`] of each label.
    label_keys: Vec<Option<u64>>,
    /// For a `time, rate` (false) or `time, rate, position` (true) layout, the fastest way
    /// ([`super::fast`]) is tried first.
    fast_label: Option<bool>,
    /// The factor from the log's time unit to seconds, `None` for seconds: the plain runs hold
    /// seconds, converted as the consumer converts a row.
    time_scale: Option<f64>,
    /// Whether every mantissa the fastest way takes (below 2⁵³) gives a rate within
    /// ±[`MAX_ABS_RATE_DPH`] under `rate_factor`, so that its range needs no check per row.
    fast_rates_in_range: bool,
}

/// What a column holds, for the fast path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// A column the reader does not use.
    Ignored,
    Time,
    Rate,
    Position,
    Run,
    /// A number stored in [`PlainFields::numbers`] at this index: table azimuth (0), elevation
    /// (1), temperature (2), the tilt pair (3, 4).
    Number(u8),
}

/// The outcome of one numeric field on the fast path.
#[derive(Clone, Copy)]
enum Plain {
    Empty,
    Value(f64),
}

/// The outcome of parsing one field as a number.
enum Num {
    Empty,
    Value(f64),
    Bad(InputErrorKind),
}

/// Powers of ten that are exact in f64.
pub(crate) const EXACT_POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The common case of a log field, a plain decimal such as `-28.1234` or `12345.678`, parsed
/// without `str` validation. Exact by Clinger's fast path: a mantissa below 2⁵³ and a power of
/// ten up to 10²² are both exact in f64, so one IEEE division rounds correctly — the same value
/// as `str::parse`. Anything else (exponents, long mantissas, text) returns `None` and goes the
/// general way.
fn fast_decimal(b: &[u8]) -> Option<f64> {
    let (negative, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    // The integer digits, then after a dot the fraction digits: two tight loops without a
    // "seen the dot" state per character. The mantissa wraps past 19 digits, which the count
    // check below rejects (19 digits always fit in u64; the 2⁵³ check decides exactness).
    let (mut i, mut mantissa) = digit_run(digits, 0, 0);
    let integer = i;
    let mut fraction = 0;
    if digits.get(i) == Some(&b'.') {
        let start = i + 1;
        (i, mantissa) = digit_run(digits, start, mantissa);
        fraction = i - start;
    }
    let count = integer + fraction;
    if i != digits.len()
        || count == 0
        || count > 19
        || mantissa >= 1 << 53
        || fraction >= EXACT_POW10.len()
    {
        return None;
    }
    let v = mantissa as f64 / EXACT_POW10[fraction];
    Some(if negative { -v } else { v })
}

/// Appends the decimal digits of `b` from `i` on to `mantissa` (wrapping); returns where they
/// end and the mantissa.
#[inline(always)]
fn digit_run(b: &[u8], mut i: usize, mut mantissa: u64) -> (usize, u64) {
    while let Some(&c) = b.get(i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    (i, mantissa)
}

/// Up to 7 bytes and their number as one integer: equal keys are equal byte strings (the
/// length sits above the bytes, so that each length has its own range of keys).
#[inline]
fn short_key(bytes: &[u8]) -> Option<u64> {
    (bytes.len() <= 7).then(|| {
        bytes
            .iter()
            .fold(bytes.len() as u64, |k, &b| (k << 8) | u64::from(b))
    })
}

/// The role of each of a row's `n_fields` columns.
fn roles(c: &Columns, n_fields: usize) -> Vec<Role> {
    let mut roles = vec![Role::Ignored; n_fields];
    let mut set = |col: Option<usize>, role| {
        if let Some(r) = col.and_then(|col| roles.get_mut(col)) {
            *r = role;
        }
    };
    set(Some(c.time), Role::Time);
    set(Some(c.rate), Role::Rate);
    set(c.position, Role::Position);
    set(c.run, Role::Run);
    set(c.table_azimuth, Role::Number(0));
    set(c.table_elevation, Role::Number(1));
    set(c.temperature, Role::Number(2));
    set(c.tilt.map(|t| t.1), Role::Number(3));
    set(c.tilt.map(|t| t.2), Role::Number(4));
    roles
}

/// The numeric field of `line` that starts at `at`, on the fast path: empty (the field ends at
/// once) or a plain decimal as [`fast_decimal`] takes it. Returns where the field's characters
/// end (the delimiter or the end of the line is for the caller to check) and the value; `None`
/// for anything else (spaces, exponents, long mantissas, text).
#[inline(always)]
fn plain_number(line: &[u8], at: usize) -> Option<(usize, Plain)> {
    let (negative, digits_at) = match line.get(at) {
        Some(b'-') => (true, at + 1),
        Some(b'+') => (false, at + 1),
        Some(b'0'..=b'9' | b'.') => (false, at),
        _ => return Some((at, Plain::Empty)),
    };
    let (mut i, mut mantissa) = digit_run(line, digits_at, 0);
    let integer = i - digits_at;
    let mut fraction = 0;
    if line.get(i) == Some(&b'.') {
        let start = i + 1;
        (i, mantissa) = digit_run(line, start, mantissa);
        fraction = i - start;
    }
    let count = integer + fraction;
    if count == 0 || count > 19 || mantissa >= 1 << 53 || fraction >= EXACT_POW10.len() {
        return None;
    }
    let v = mantissa as f64 / EXACT_POW10[fraction];
    Some((i, Plain::Value(if negative { -v } else { v })))
}

fn trim(bytes: &[u8]) -> &[u8] {
    bytes.trim_ascii()
}

impl RowParser {
    /// A parser of rows with `n_fields` fields in the header's `columns`; `time_scale` converts
    /// the log's time unit to seconds (`None` for seconds).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        columns: Columns,
        n_fields: usize,
        delimiter: u8,
        labels: &[String],
        rate_factor: f64,
        header: &[String],
        time_scale: Option<f64>,
    ) -> Self {
        let roles = roles(&columns, n_fields);
        // The fast ways find fields by their delimiter: one that can stand in a plain decimal
        // or end a line leaves every line to the general way.
        let plain_delimiter = !(delimiter.is_ascii_digit() || b".+-\"\r\n".contains(&delimiter));
        let fast_label = match roles.as_slice() {
            _ if !plain_delimiter => None,
            [Role::Time, Role::Rate] => Some(false),
            [Role::Time, Role::Rate, Role::Position] => Some(true),
            _ => None,
        };
        Self {
            n_fields,
            delimiter,
            labels: labels.iter().map(|l| l.as_bytes().to_vec()).collect(),
            rate_factor,
            names: header.to_vec(),
            roles,
            label_keys: labels.iter().map(|l| short_key(l.as_bytes())).collect(),
            columns,
            fast_label,
            time_scale,
            fast_rates_in_range: (rate_factor.abs() * 2f64.powi(53)) <= MAX_ABS_RATE_DPH,
        }
    }

    /// The index of the label equal to `field` (the first, as `position` finds it): short ones
    /// compared as one integer each.
    #[inline]
    fn label_index(&self, field: &[u8]) -> Option<usize> {
        let key = short_key(field);
        self.labels
            .iter()
            .zip(&self.label_keys)
            .position(|(label, k)| match (key, k) {
                (Some(a), Some(b)) => a == *b,
                _ => label.as_slice() == field,
            })
    }

    /// One line without quotes and with fields in their plainest form (numbers as plain
    /// decimals without spaces, a known label, a run identifier without surrounding spaces),
    /// parsed in one pass over its bytes. `None` for any other line, which then goes the general
    /// way ([`RowParser::parse_line`]): this path never decides an error, and its rows are the
    /// general way's bit for bit (the numbers are [`fast_decimal`]'s, the checks the same).
    #[inline]
    fn plain_row(&self, line: &[u8], line_no: u64, line_offset: usize) -> Option<Row> {
        let delimiter = self.delimiter;
        let mut time_s = None;
        let mut rate = None;
        let mut position = None;
        let mut run = None;
        let mut numbers = [Plain::Empty; 5];
        let mut at = 0;
        for (col, role) in self.roles.iter().enumerate() {
            if col > 0 {
                // The previous field ended at a delimiter (checked below).
                at += 1;
            }
            let start = at;
            match role {
                Role::Time | Role::Rate | Role::Number(_) => {
                    let (end, v) = plain_number(line, at)?;
                    at = end;
                    match (role, v) {
                        (Role::Time, Plain::Value(v)) => time_s = Some(v),
                        (Role::Rate, Plain::Value(v)) => rate = Some(v),
                        (Role::Number(i), v) => numbers[usize::from(*i)] = v,
                        _ => return None,
                    }
                }
                Role::Position | Role::Run | Role::Ignored => {
                    while let Some(&b) = line.get(at) {
                        if b == delimiter {
                            break;
                        }
                        if b == b'"' {
                            return None;
                        }
                        at += 1;
                    }
                    let field = &line[start..at];
                    if let (Role::Position | Role::Run, Some(first), Some(last)) =
                        (role, field.first(), field.last())
                    {
                        // The general way trims; a label or run is compared as it stands here.
                        if first.is_ascii_whitespace() || last.is_ascii_whitespace() {
                            return None;
                        }
                        if *role == Role::Position {
                            position = Some(self.label_index(field)?);
                        } else if *role == Role::Run {
                            let a = line_offset + start;
                            run = Some(RunField::Block(a as u32, (a + field.len()) as u32));
                        }
                    }
                }
            }
            // Each field ends at a delimiter, the last at the end of the line.
            let last = col + 1 == self.roles.len();
            match line.get(at) {
                None if last => {}
                Some(&b) if b == delimiter && !last => {}
                _ => return None,
            }
        }
        let rate_dph = rate? * self.rate_factor;
        if !rate_dph.is_finite() || rate_dph.abs() > MAX_ABS_RATE_DPH {
            return None;
        }
        let number = |i: usize| match numbers[i] {
            Plain::Empty => None,
            Plain::Value(v) => Some(v),
        };
        let tilt = match self.columns.tilt {
            None => None,
            Some((kind, ca, cb)) => tilt_pair(
                kind,
                [number(3), number(4)],
                [&self.names[ca], &self.names[cb]],
            )
            .ok()?,
        };
        Some(Row::new(
            line_no,
            time_s?,
            rate_dph,
            position,
            number(0),
            number(1),
            number(2),
            run,
            tilt,
        ))
    }

    fn number(&self, bytes: &[u8], col: usize) -> Num {
        let bytes = trim(bytes);
        if bytes.is_empty() {
            return Num::Empty;
        }
        if let Some(v) = fast_decimal(bytes) {
            return Num::Value(v);
        }
        match std::str::from_utf8(bytes)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
        {
            Some(v) if v.is_finite() => Num::Value(v),
            Some(_) => Num::Bad(InputErrorKind::NonFinite(self.names[col].clone())),
            None => Num::Bad(InputErrorKind::NotANumber {
                column: self.names[col].clone(),
                text: excerpt_bytes(bytes),
            }),
        }
    }

    /// Parses the lines of `block`; `offset` is the block's offset in the batch's bytes, for run
    /// ranges. Line numbers are relative to the block's first line (0), so that the two halves
    /// need no counting pass before they start; the consumer adds [`Batch::first_line`]. Fills
    /// `buffers` (cleared first) with the items and plain rows; returns the owned run fields and
    /// the number of newlines seen.
    fn parse_block(
        &self,
        block: &[u8],
        offset: usize,
        buffers: &mut Buffers,
    ) -> (Vec<Vec<u8>>, u64) {
        let Buffers { items, plain, .. } = buffers;
        items.clear();
        plain.clear();
        let temperatures = self.columns.temperature.is_some();
        plain.reserve(block.len() / 16 + 1, temperatures);
        let mut extra = Vec::new();
        let mut ranges = Vec::with_capacity(self.n_fields + 1);
        let mut scratch = Vec::new();
        // The last short label met the fastest way: its key and index.
        let mut last_label = (0u64, u32::MAX);
        let mut open: Option<OpenRun> = None;
        let mut line_no = 0u64;
        let mut at = 0;
        let mut chunk = FastChunk::default();
        let mut template = super::window::Template::default();
        while at < block.len() {
            if let Some(with_label) = self.fast_label {
                let taken = self.fast_chunk(
                    block,
                    with_label,
                    &mut at,
                    &mut chunk,
                    (&mut last_label, &mut template),
                );
                if taken > 0 {
                    append_chunk(
                        items,
                        plain,
                        &mut open,
                        (&chunk, taken),
                        line_no,
                        (self.time_scale, self.rate_factor),
                    );
                    line_no += taken as u64;
                    continue;
                }
            }
            // Each line goes the one-pass way ([`RowParser::plain_row`]: fields parsed as they
            // are met) or, for anything else, the general way, which gives every error.
            let end = memchr::memchr(b'\n', &block[at..]).map_or(block.len(), |i| at + i);
            let raw = &block[at..end];
            let line = raw.strip_suffix(b"\r").unwrap_or(raw);
            if !is_skipped_line(line) {
                let start = offset + at;
                let item = match self.plain_row(line, line_no, start) {
                    Some(row) => Item::Row(row),
                    None => {
                        self.parse_line(line, line_no, start, &mut ranges, &mut scratch, &mut extra)
                    }
                };
                match item {
                    Item::Row(row) if row.continues_plainly() => {
                        let time_s = self.time_scale.map_or(row.time_s, |f| row.time_s * f);
                        let row = (time_s, row.rate_dph, row.position, row.temperature_or_nan());
                        self.push_plain(items, plain, &mut open, row, line_no);
                    }
                    item => {
                        close_run(items, plain, open.take());
                        items.push(item);
                    }
                }
            }
            if end < block.len() {
                line_no += 1;
            }
            at = end + 1;
        }
        close_run(items, plain, open.take());
        if !plain.ordered() {
            split_disordered_runs(items, &plain.times_s);
        }
        (extra, line_no)
    }

    /// Lines from `at` taken the fastest way ([`RowParser::fast_row`]) into `chunk`, until it
    /// is full or a line declines: their count. `at` is moved past them.
    #[inline(always)]
    fn fast_chunk(
        &self,
        block: &[u8],
        with_label: bool,
        at: &mut usize,
        chunk: &mut FastChunk,
        (last_label, template): (&mut (u64, u32), &mut super::window::Template),
    ) -> usize {
        let mut n = 0;
        while n < FAST_CHUNK {
            let Some(row) = self.fast_row(block, *at, with_label, last_label, template) else {
                break;
            };
            let (time, rate, position, next) = row;
            chunk.times[n] = time;
            chunk.rates[n] = rate;
            chunk.positions[n] = position;
            n += 1;
            *at = next;
        }
        n
    }

    /// The line at `at` the fastest way ([`super::fast::line`]): its time and rate as
    /// mantissas with their counts of fraction digits (made values by [`append_chunk`]),
    /// label index and where the next line starts, with the one-pass way's checks; `None` where
    /// that way would decline it or another way must decide. `last_label` caches the last short
    /// label's key and index.
    #[inline(always)]
    fn fast_row(
        &self,
        block: &[u8],
        at: usize,
        with_label: bool,
        last_label: &mut (u64, u32),
        template: &mut super::window::Template,
    ) -> Option<(Mantissa, Mantissa, u32, usize)> {
        let line = super::window::line(block, at, self.delimiter, with_label, template)
            .or_else(|| super::fast::line(block, at, self.delimiter, with_label))?;
        if !self.fast_rates_in_range {
            let (m, k) = line.rate;
            let rate_dph = m / EXACT_POW10[usize::from(k & 15)] * self.rate_factor;
            if !rate_dph.is_finite() || rate_dph.abs() > MAX_ABS_RATE_DPH {
                return None;
            }
        }
        let position = match line.key {
            // The empty label (or none in the layout): no position.
            Some(0) => u32::MAX,
            Some(key) if key == last_label.0 => last_label.1,
            key => {
                let (start, newline) = line.label;
                let stop = match key {
                    Some(_) => super::fast::check_label(block, start, newline, self.delimiter)?,
                    None => newline - usize::from(block[newline - 1] == b'\r'),
                };
                let field = &block[start..stop];
                let index = match (field.first(), field.last()) {
                    (None, _) | (_, None) => u32::MAX,
                    // The one-pass way compares a label as it stands, and declines one with
                    // spaces.
                    (Some(a), Some(b)) if a.is_ascii_whitespace() || b.is_ascii_whitespace() => {
                        return None;
                    }
                    _ => self.label_index(field)? as u32,
                };
                if let Some(key) = key {
                    *last_label = (key, index);
                }
                index
            }
        };
        Some((line.time, line.rate, position, line.next))
    }

    /// Appends a plain row to the `open` run if it continues its label, else to a new one (runs
    /// are split where time does not increase after the block: [`split_disordered_runs`]).
    #[inline(always)]
    fn push_plain(
        &self,
        items: &mut Vec<Item>,
        plain: &mut PlainColumns,
        open: &mut Option<OpenRun>,
        (time_s, rate_dph, position, temperature_c): PlainRow,
        line_no: u64,
    ) {
        if open.as_ref().is_none_or(|run| run.position != position) {
            close_run(items, plain, open.take());
            *open = Some(OpenRun {
                position,
                start: plain.times_s.len(),
            });
        }
        plain.times_s.push(time_s);
        plain.rates_dph.push(rate_dph);
        // A block's lines are far fewer than u32::MAX (a block is a few MiB).
        plain.lines.push(line_no as u32);
        if self.columns.temperature.is_some() {
            plain.temperatures_c.push(temperature_c);
        }
    }

    /// Parses one line the general way (any quoting, every error).
    fn parse_line(
        &self,
        line: &[u8],
        line_no: u64,
        line_offset: usize,
        ranges: &mut Vec<(usize, usize)>,
        scratch: &mut Vec<u8>,
        extra: &mut Vec<Vec<u8>>,
    ) -> Item {
        let bad = |column: Option<usize>, kind| {
            Item::Bad(Box::new(BadRow {
                line: line_no,
                column,
                kind,
            }))
        };
        let quoted = memchr::memchr(b'"', line).is_some();
        let data = match split(line, self.delimiter, ranges, scratch) {
            Ok(d) => d,
            Err(kind) => return bad(None, kind),
        };
        if ranges.len() != self.n_fields {
            return bad(
                None,
                InputErrorKind::Csv(format!(
                    "{} fields where the header has {}",
                    ranges.len(),
                    self.n_fields
                )),
            );
        }
        let field = |col: usize| {
            let (a, b) = ranges[col];
            &data[a..b]
        };
        let c = &self.columns;
        let required = |col: usize| match self.number(field(col), col) {
            Num::Value(v) => Ok(v),
            Num::Empty => Err((col, InputErrorKind::EmptyField(self.names[col].clone()))),
            Num::Bad(k) => Err((col, k)),
        };
        let optional = |col: Option<usize>| match col {
            None => Ok(None),
            Some(col) => match self.number(field(col), col) {
                Num::Value(v) => Ok(Some(v)),
                Num::Empty => Ok(None),
                Num::Bad(k) => Err((col, k)),
            },
        };
        let parsed = (|| {
            let time_s = required(c.time)?;
            let rate_dph = required(c.rate)? * self.rate_factor;
            if !rate_dph.is_finite() {
                return Err((
                    c.rate,
                    InputErrorKind::NonFinite(self.names[c.rate].clone()),
                ));
            }
            if rate_dph.abs() > MAX_ABS_RATE_DPH {
                return Err((
                    c.rate,
                    InputErrorKind::Invalid(format!(
                        "column {}: {} °/h is beyond ±{} °/h, where the reduction's sums of squares overflow",
                        excerpt(&self.names[c.rate]),
                        gyrocompass_core::text::Num(rate_dph),
                        gyrocompass_core::text::Num(MAX_ABS_RATE_DPH)
                    )),
                ));
            }
            let position = match c.position {
                None => None,
                Some(col) => {
                    let bytes = trim(field(col));
                    if bytes.is_empty() {
                        None
                    } else {
                        match self.labels.iter().position(|l| l.as_slice() == bytes) {
                            Some(i) => Some(i),
                            None => {
                                return Err((
                                    col,
                                    InputErrorKind::UnknownLabel {
                                        label: excerpt_bytes(bytes),
                                        known: self
                                            .labels
                                            .iter()
                                            .map(|l| String::from_utf8_lossy(l).into_owned())
                                            .collect::<Vec<_>>()
                                            .join(", "),
                                    },
                                ))
                            }
                        }
                    }
                }
            };
            let table_azimuth_deg = optional(c.table_azimuth)?;
            let table_elevation_deg = optional(c.table_elevation)?;
            let temperature_c = optional(c.temperature)?;
            let tilt = match c.tilt {
                None => None,
                Some((kind, ca, cb)) => tilt_pair(
                    kind,
                    [optional(Some(ca))?, optional(Some(cb))?],
                    [&self.names[ca], &self.names[cb]],
                )
                .map_err(|(second, kind)| (if second { cb } else { ca }, kind))?,
            };
            let run = c.run.and_then(|col| {
                let (a, b) = ranges[col];
                let raw = &data[a..b];
                let t = trim(raw);
                if t.is_empty() {
                    return None;
                }
                if quoted {
                    extra.push(t.to_vec());
                    Some(RunField::Extra((extra.len() - 1) as u32))
                } else {
                    let lead = raw.len() - raw.trim_ascii_start().len();
                    let s = line_offset + a + lead;
                    Some(RunField::Block(s as u32, (s + t.len()) as u32))
                }
            });
            Ok(Row::new(
                line_no,
                time_s,
                rate_dph,
                position,
                table_azimuth_deg,
                table_elevation_deg,
                temperature_c,
                run,
                tilt,
            ))
        })();
        match parsed {
            Ok(row) => Item::Row(row),
            Err((col, kind)) => bad(Some(col + 1), kind),
        }
    }
}

/// The largest |reading| of an accelerometer column accepted, m/s²: 10 g. A static table reads
/// about 1 g; far more is a column in another unit.
pub const MAX_ABS_ACCEL_MPS2: f64 = 98.066_5;

/// One row's tilt pair (`None`: an empty field) under its columns' `names`: both values or
/// neither, each within its sensor's range. The error says which of the two is bad (`true`: the
/// second) and why, as the log reader reports it.
pub(crate) fn tilt_pair(
    kind: TiltColumns,
    values: [Option<f64>; 2],
    names: [&str; 2],
) -> Result<Option<TiltReading>, (bool, InputErrorKind)> {
    match values {
        [None, None] => Ok(None),
        [Some(_), None] => Err((true, InputErrorKind::EmptyField(names[1].to_string()))),
        [None, Some(_)] => Err((false, InputErrorKind::EmptyField(names[0].to_string()))),
        [Some(a), Some(b)] => tilt_reading(kind, a, b)
            .map(Some)
            .map_err(|(second, reason)| {
                (
                    second,
                    InputErrorKind::Invalid(format!(
                        "column {}: {reason}",
                        excerpt(names[usize::from(second)])
                    )),
                )
            }),
    }
}

/// The tilt reading of one row's pair, or which of the two is bad (`true`: the second) and why.
fn tilt_reading(kind: TiltColumns, a: f64, b: f64) -> Result<TiltReading, (bool, String)> {
    match kind {
        TiltColumns::Accel => {
            for (second, v) in [(false, a), (true, b)] {
                if v.abs() > MAX_ABS_ACCEL_MPS2 {
                    return Err((
                        second,
                        format!(
                            "{} m/s² is beyond ±{} m/s² (10 g): not an accelerometer in m/s²",
                            gyrocompass_core::text::Num(v),
                            gyrocompass_core::text::Num(MAX_ABS_ACCEL_MPS2)
                        ),
                    ));
                }
            }
            Ok(TiltReading::Accel {
                along_mps2: a,
                cross_mps2: b,
            })
        }
        TiltColumns::Inclinometer => {
            for (second, v) in [(false, a), (true, b)] {
                if v.abs() >= 90.0 {
                    return Err((
                        second,
                        format!(
                            "a base tilt of {}° is not within (−90°, 90°)",
                            gyrocompass_core::text::Num(v)
                        ),
                    ));
                }
            }
            Ok(TiltReading::Base { x_deg: a, y_deg: b })
        }
    }
}

/// Hands an I/O error to the consumer as the last batch.
fn send_io_error(tx: &SyncSender<PendingBatch>, e: &std::io::Error) {
    // The consumer may have hung up already; then nobody needs the error.
    let _ = tx.send(ready_batch(Batch {
        io_error: Some(e.to_string()),
        ..Batch::default()
    }));
}

/// How the producer decides that a block is complete (see the module doc of [`super`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Delivery {
    /// A regular file: fill the block (the end of the input ends the last one).
    Blocks,
    /// A stream (pipe, FIFO, tty, socket, any reader): a read that returned fewer bytes than
    /// asked ends the block at its last newline, so a slow writer's lines go out as they come.
    Prompt,
}

/// The producer: reads whole-line blocks from `input` (after the `carry` already read), has each
/// block's two halves parsed on the rayon pool while it reads the next, and sends the pending
/// batches in order. Stops at the end, on an I/O error (sent as the last batch) or when the
/// consumer hangs up.
pub(crate) fn produce(
    mut input: Box<dyn Read + Send>,
    mut carry: Vec<u8>,
    parser: RowParser,
    block_bytes: usize,
    delivery: Delivery,
    tx: SyncSender<PendingBatch>,
    recycle: Receiver<Buffers>,
) {
    let parser = Arc::new(parser);
    let prompt = delivery == Delivery::Prompt;
    let mut eof = false;
    // Whole lines that a short read left in `carry` go out before the next read: the header's
    // reads have returned already, so the lines they brought are handed over at once.
    let mut ready = prompt && memchr::memchr(b'\n', &carry).is_some();
    loop {
        while !eof && !ready && carry.len() < block_bytes {
            // In steps of 64 KiB: a small input does not pay for zeroing a whole block.
            let want = (block_bytes - carry.len()).min(READ_STEP_BYTES);
            let got = if prompt {
                read_more(&mut input, &mut carry, want)
            } else {
                // A file: up to `want` bytes (fewer only at its end) into the buffer's spare
                // room, which `read_to_end` does not zero first.
                (&mut input).take(want as u64).read_to_end(&mut carry)
            };
            match got {
                Ok(0) => eof = true,
                // A short read: the writer has nothing more for now; do not wait to fill.
                Ok(n) => ready = prompt && n < want && memchr::memrchr(b'\n', &carry).is_some(),
                Err(e) => return send_io_error(&tx, &e),
            }
        }
        ready = false;
        if carry.is_empty() {
            return;
        }
        let cut = if eof {
            carry.len()
        } else {
            match memchr::memrchr(b'\n', &carry) {
                Some(i) => i + 1,
                None if carry.len() > super::MAX_LINE_BYTES => {
                    let _ = tx.send(ready_batch(Batch {
                        fatal: Some(long_line_error()),
                        ..Batch::default()
                    }));
                    return;
                }
                // A line longer than a block: read on until it ends.
                None => {
                    let more = carry.len();
                    match read_more(&mut input, &mut carry, more) {
                        Ok(0) => eof = true,
                        Ok(_) => {}
                        Err(e) => return send_io_error(&tx, &e),
                    }
                    continue;
                }
            }
        };
        // The next block of a file starts with the cut line's head, in a buffer that already
        // has a block's room: growing it by doubling while it fills would copy it several
        // times. (A stream's blocks are often short: they grow as they come, as before.)
        let room = if prompt {
            carry.len() - cut
        } else {
            block_bytes.max(carry.len() - cut) + READ_STEP_BYTES
        };
        // Buffers come back from the consumer: no fresh pages per block, for the parsed rows
        // nor (when one has come back with room enough) for the bytes.
        let mut halves = [
            recycle.try_recv().unwrap_or_default(),
            recycle.try_recv().unwrap_or_default(),
        ];
        let spare = halves
            .iter_mut()
            .filter_map(|b| b.block.take())
            .find(|b| b.capacity() >= room);
        let mut rest = match spare {
            Some(mut spare) => {
                spare.clear();
                spare
            }
            None => Vec::with_capacity(room),
        };
        rest.extend_from_slice(&carry[cut..]);
        carry.truncate(cut);
        let block = std::mem::replace(&mut carry, rest);
        let half = block.len() / 2;
        let mid = memchr::memchr(b'\n', &block[half..]).map_or(block.len(), |i| half + i + 1);
        let block = Arc::new(block);
        for (range, mut buffers) in [0..mid, mid..block.len()].into_iter().zip(halves) {
            let (done, pending) = sync_channel(1);
            let (parser, block) = (Arc::clone(&parser), Arc::clone(&block));
            rayon::spawn(move || {
                let offset = range.start;
                let (extra, newlines) = parser.parse_block(&block[range], offset, &mut buffers);
                let Buffers { items, plain, .. } = buffers;
                // The consumer may have hung up; then nobody needs the batch.
                let _ = done.send(Batch {
                    items,
                    plain,
                    block,
                    extra,
                    first_line: 0,
                    newlines,
                    io_error: None,
                    fatal: None,
                });
            });
            if tx.send(pending).is_err() {
                return;
            }
        }
        if eof && carry.is_empty() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{fast_decimal, is_skipped_line, Buffers, Item, RowParser};
    use crate::log::{resolve_columns, LogOptions};
    use proptest::prelude::*;

    /// A parser for `header` with the paper's labels, and the header's field count.
    fn parser(header: &str, options: &LogOptions) -> RowParser {
        let header: Vec<String> = header
            .split(char::from(options.delimiter))
            .map(str::to_string)
            .collect();
        let (columns, _, factor) = resolve_columns("t.csv", 1, &header, options).unwrap();
        let labels: Vec<String> = ["U1", "U2", "U1\u{2033}", "U 3", "LONGLABEL9"]
            .map(String::from)
            .to_vec();
        RowParser::new(
            columns,
            header.len(),
            options.delimiter,
            &labels,
            factor,
            &header,
            None,
        )
    }

    /// The general way's outcome of one line.
    fn general(p: &RowParser, line: &[u8]) -> Item {
        p.parse_line(
            line,
            7,
            100,
            &mut Vec::new(),
            &mut Vec::new(),
            &mut Vec::new(),
        )
    }

    /// An item as text: the shortest round-trip form of every number, so that equal texts are
    /// equal bits (NaN, the absent value, included; `PartialEq` would call two NaN unequal).
    fn bits(item: &Item) -> String {
        format!("{item:?}")
    }

    /// The fast way takes the plain lines, declines the rest, and where it takes a line its row
    /// is the general way's, bit for bit.
    fn check(p: &RowParser, line: &str, taken: bool) {
        let fast = p.plain_row(line.as_bytes(), 7, 100);
        assert_eq!(fast.is_some(), taken, "{line:?}: {fast:?}");
        if let Some(row) = fast {
            assert_eq!(
                bits(&Item::Row(row)),
                bits(&general(p, line.as_bytes())),
                "{line:?}"
            );
        }
    }

    #[test]
    fn plain_lines_take_the_fast_way_with_the_general_rows() {
        let all = "time_s,rate_dph,position,table_azimuth_deg,table_elevation_deg,temperature_c,run,extra,accel_along_mps2,accel_cross_mps2";
        let p = parser(all, &LogOptions::default());
        check(
            &p,
            "0.001,-29.6473,U1,0.5,-1.25,21.5,p1,anything,0.1,9.8",
            true,
        );
        check(&p, "0.001,-29.6473,,,,,,,,", true);
        check(&p, "1,2,U1\u{2033},,,,,,,", true);
        check(&p, "1,2,LONGLABEL9,,,,,x y,,", true);
        check(&p, "1,2,U 3,,,,,,,", true);
        check(&p, "+1.,.5,U2,,,,run 7,,,", true);
        for declined in [
            // For the general way: spaces, exponents, quotes, field counts, text, errors.
            "1, 2,U1,,,,,,,",
            "1,2 ,U1,,,,,,,",
            "1,2, U1,,,,,,,",
            "1,2,U1,,,, p1,,,",
            "1,1e3,U1,,,,,,,",
            "1,2,U1,,,,,\"x\",,",
            "1,2,U1,,,,,,",
            "1,2,U1,,,,,,,,",
            "1,2,U9,,,,,,,",
            ",2,U1,,,,,,,",
            "1,,U1,,,,,,,",
            "1,-,U1,,,,,,,",
            "1,2,U1,,,,,,0.1,",
            "1,2,U1,,,,,,999,1",
            "1,12345678901234567890,U1,,,,,,,",
            "1,1e999,U1,,,,,,,",
            "1,2,U1,,,,,,,\r",
        ] {
            check(&p, declined, false);
        }
        // A rate beyond the overflow bound, and a delimiter of its own.
        let dps = parser("time_s,rate_dps", &LogOptions::default());
        check(&dps, "1,123456789012345678", false);
        check(&dps, "1,0.5", true);
        let semicolon = LogOptions {
            delimiter: b';',
            ..LogOptions::default()
        };
        let p = parser("time_s;rate_dph;position", &semicolon);
        check(&p, "1;2,5;U1", false);
        check(&p, "1;2.5;U1", true);
    }

    proptest! {
        #[test]
        fn fast_way_equals_general_way(
            fields in proptest::collection::vec("[-+0-9.e \"U12]{0,7}", 4),
        ) {
            let p = parser("time_s,rate_dph,position,temperature_c", &LogOptions::default());
            let line = fields.join(",");
            if let Some(row) = p.plain_row(line.as_bytes(), 7, 100) {
                prop_assert_eq!(bits(&Item::Row(row)), bits(&general(&p, line.as_bytes())), "{}", line);
            }
        }
    }

    /// Each line of `block` as the consumer will see it: a plain row's line, time, rate, label
    /// and temperature bits, or any other item as [`bits`].
    fn outcomes(p: &RowParser, block: &[u8]) -> Vec<String> {
        let mut buffers = Buffers::default();
        let (_, newlines) = p.parse_block(block, 0, &mut buffers);
        assert_eq!(newlines as usize, memchr::memchr_iter(b'\n', block).count());
        let plain = &buffers.plain;
        let mut out = Vec::new();
        for item in &buffers.items {
            match item {
                Item::Plain(run) => {
                    let rows = run.start as usize..(run.start + run.len) as usize;
                    for i in rows.clone() {
                        let temperature = plain.temperatures_c.get(i).map(|t| t.to_bits());
                        out.push(format!(
                            "line {} t {:x} r {:x} p {:?} temp {temperature:?}",
                            plain.lines[i],
                            plain.times_s[i].to_bits(),
                            plain.rates_dph[i].to_bits(),
                            run.position(),
                        ));
                    }
                    // A run is one label, each row later than the one before.
                    assert!(plain.times_s[rows].windows(2).all(|w| w[1] > w[0]));
                }
                other => out.push(bits(other)),
            }
        }
        out
    }

    /// The same lines one at a time by the one-pass and general ways, as [`outcomes`] gives them.
    fn line_by_line(p: &RowParser, block: &[u8], scale: f64) -> Vec<String> {
        let mut out = Vec::new();
        for (line_no, raw) in block.split(|&b| b == b'\n').enumerate() {
            let line = raw.strip_suffix(b"\r").unwrap_or(raw);
            if is_skipped_line(line) {
                continue;
            }
            let item = p
                .plain_row(line, line_no as u64, 0)
                .map_or_else(|| general_at(p, line, line_no as u64), Item::Row);
            match item {
                Item::Row(row) if row.continues_plainly() => out.push(format!(
                    "line {line_no} t {:x} r {:x} p {:?} temp {:?}",
                    (row.time_s * scale).to_bits(),
                    row.rate_dph.to_bits(),
                    row.position(),
                    p.columns
                        .temperature
                        .map(|_| row.temperature_or_nan().to_bits()),
                )),
                other => out.push(bits(&other)),
            }
        }
        out
    }

    fn general_at(p: &RowParser, line: &[u8], line_no: u64) -> Item {
        p.parse_line(
            line,
            line_no,
            0,
            &mut Vec::new(),
            &mut Vec::new(),
            &mut Vec::new(),
        )
    }

    /// A line of a `time,rate,position` log: mostly plain, sometimes not.
    fn log_line() -> impl Strategy<Value = String> {
        let number = prop_oneof![
            8 => "-?[0-9]{1,6}\\.[0-9]{1,6}",
            1 => "[0-9]{8,12}\\.[0-9]{1,9}",
            1 => "[-+0-9. e]{0,6}",
        ];
        let label = prop_oneof![
            6 => Just("U1".to_string()),
            2 => Just(String::new()),
            1 => Just("U2".to_string()),
            1 => Just("LONGLABEL9".to_string()),
            1 => Just("U1\u{2033}".to_string()),
            1 => "[U12 \"]{0,3}",
        ];
        let end = prop_oneof![8 => Just(""), 1 => Just("\r"), 1 => Just(",x")];
        prop_oneof![
            20 => (number.clone(), number, label, end).prop_map(|(t, r, l, e)| format!("{t},{r},{l}{e}")),
            1 => Just("# a comment".to_string()),
            1 => Just(String::new()),
        ]
    }

    /// Lines of a few layouts (digit counts, signs, labels), each line's digits drawn afresh:
    /// the lines a real log is made of, which the fastest way reads by template.
    fn repeated_layouts() -> impl Strategy<Value = String> {
        proptest::collection::vec(log_line(), 1..4).prop_flat_map(|layouts| {
            let n = layouts.len();
            proptest::collection::vec((0..n, any::<u64>(), 0..40u8), 1..80).prop_map(move |picks| {
                let mut lines = Vec::new();
                for (i, seed, odd) in picks {
                    let mut s = seed;
                    let mut line: String = layouts[i]
                        .chars()
                        .map(|c| {
                            s = s.rotate_left(5) ^ 0x9E37_79B9_7F4A_7C15;
                            if c.is_ascii_digit() {
                                char::from(b'0' + (s % 10) as u8)
                            } else {
                                c
                            }
                        })
                        .collect();
                    // Now and then a byte of the layout changed.
                    if odd == 0 && !line.is_empty() {
                        let at = (seed as usize) % line.len();
                        if line.is_char_boundary(at) && line.is_char_boundary(at + 1) {
                            line.replace_range(at..at + 1, "x");
                        }
                    }
                    lines.push(line);
                }
                lines.join("\n")
            })
        })
    }

    #[test]
    fn a_log_of_one_layout_is_read_by_template() {
        let p = parser("time_s,rate_dph,position", &LogOptions::default());
        let mut text = String::new();
        for i in 0..200 {
            text.push_str(&format!(
                "{}.{:03},-{}.{:04},U{}\n",
                1000 + i / 7,
                i % 1000,
                29 - i % 3,
                (i * 7919) % 10_000,
                1 + i / 100
            ));
        }
        let before = super::super::window::tests::TEMPLATE_HITS.with(std::cell::Cell::get);
        prop_assert_eq_outcomes(&p, &text);
        let hits = super::super::window::tests::TEMPLATE_HITS.with(std::cell::Cell::get) - before;
        // Every line but the first and the last few (the window needs 48 bytes) by template.
        assert!(hits >= 195, "{hits} of 200");
    }

    fn prop_assert_eq_outcomes(p: &RowParser, text: &str) {
        assert_eq!(
            outcomes(p, text.as_bytes()),
            line_by_line(p, text.as_bytes(), 1.0)
        );
    }

    proptest! {
        /// Blocks of repeated layouts: every line's outcome of the one-pass and general ways.
        #[test]
        fn blocks_of_repeated_layouts_give_the_rows_of_line_by_line_parsing(
            text in repeated_layouts(),
            delimiter in prop_oneof![Just(b','), Just(b';'), Just(b'\t'), Just(b'.'), Just(b'1')],
        ) {
            let options = LogOptions { delimiter, ..LogOptions::default() };
            let d = char::from(delimiter).to_string();
            let p = parser(&["time_s", "rate_dph", "position"].join(&d), &options);
            let text = if delimiter == b',' { text } else { text.replace(',', &d) };
            prop_assert_eq!(outcomes(&p, text.as_bytes()), line_by_line(&p, text.as_bytes(), 1.0));
        }

        /// Whole blocks: the plain runs and items give every line's outcome of the one-pass and
        /// general ways, bit for bit, in order, also with a time unit to convert.
        #[test]
        fn blocks_give_the_rows_of_line_by_line_parsing(
            lines in proptest::collection::vec(log_line(), 1..60),
            newline_at_end in any::<bool>(),
            milliseconds in any::<bool>(),
        ) {
            let options = LogOptions::default();
            let mut p = parser("time_s,rate_dph,position", &options);
            let scale = if milliseconds { 1e-3 } else { 1.0 };
            if milliseconds {
                p.time_scale = Some(scale);
            }
            let mut text = lines.join("\n");
            if newline_at_end {
                text.push('\n');
            }
            prop_assert_eq!(outcomes(&p, text.as_bytes()), line_by_line(&p, text.as_bytes(), scale));
        }
    }

    #[test]
    fn blocks_by_hand() {
        let options = LogOptions::default();
        let p = parser("time_s,rate_dph,position,temperature_c", &options);
        let block = b"1.5,-2.25,U1,20.5\n# c\n2,3,U1,\n2,3,U1,\n3, 4,U2,21\n4,5,U9,1\n5,6,,7";
        assert_eq!(outcomes(&p, block), line_by_line(&p, block, 1.0));
        let mut buffers = Buffers::default();
        p.parse_block(block, 0, &mut buffers);
        // A repeated time and a label change start new runs; the bad label is an item.
        let kinds: Vec<&str> = buffers
            .items
            .iter()
            .map(|i| match i {
                Item::Plain(_) => "plain",
                Item::Bad(_) => "bad",
                _ => "other",
            })
            .collect();
        assert_eq!(kinds, ["plain", "plain", "plain", "bad", "plain"]);
        let fast = parser("time_s,rate_dph,position", &options);
        let block = b"0.000,-29.6473,\n0.001,-28.4623,U1\n0.002,-27.1816,U1\r\n0.003,1,U2\n";
        assert_eq!(outcomes(&fast, block), line_by_line(&fast, block, 1.0));
        // These lines take the fastest way.
        let mut last = (0, u32::MAX);
        let row = fast.fast_row(block, 16, true, &mut last, &mut Default::default());
        assert_eq!(row, Some(((1.0, 3), (-284623.0, 4), 0, 34)));
        assert_eq!(
            fast.fast_row(block, 34, true, &mut last, &mut Default::default()),
            Some(((2.0, 3), (-271816.0, 4), 0, 53))
        );
    }

    #[test]
    fn fast_path_cases() {
        assert_eq!(fast_decimal(b"-28.1234"), Some(-28.1234));
        assert_eq!(fast_decimal(b"0.1"), Some(0.1));
        assert_eq!(fast_decimal(b"5."), Some(5.0));
        assert_eq!(fast_decimal(b".5"), Some(0.5));
        assert_eq!(fast_decimal(b"-0").map(f64::is_sign_negative), Some(true));
        for bad in [
            &b""[..],
            b"-",
            b".",
            b"1e5",
            b"1.2.3",
            b"nan",
            b"12345678901234567890",
            b"123456789012345678901234",
            b"1,5",
            b"--1",
            b"-+1",
            b"1-",
            b" 1",
            b"1.5 ",
        ] {
            assert_eq!(
                fast_decimal(bad),
                None,
                "{:?}",
                String::from_utf8_lossy(bad)
            );
        }
    }

    /// Every byte string of a few characters from the decimal alphabet: the fast path either
    /// declines or gives `str::parse`'s bits, and declines nothing plain it used to accept.
    #[test]
    fn fast_path_on_every_short_string() {
        let alphabet = b"0159.-+e ";
        let mut text = Vec::new();
        for len in 1..=5u32 {
            for mut code in 0..alphabet.len().pow(len) {
                text.clear();
                for _ in 0..len {
                    text.push(alphabet[code % alphabet.len()]);
                    code /= alphabet.len();
                }
                let parsed = std::str::from_utf8(&text).unwrap().parse::<f64>().ok();
                match fast_decimal(&text) {
                    Some(v) => assert_eq!(Some(v.to_bits()), parsed.map(f64::to_bits), "{text:?}"),
                    None => assert!(
                        text.iter().any(|b| matches!(b, b'e' | b' '))
                            || parsed.is_none()
                            || text[1..].iter().any(|b| matches!(b, b'-' | b'+')),
                        "{:?} declined",
                        String::from_utf8_lossy(&text)
                    ),
                }
            }
        }
    }

    proptest! {
        #[test]
        fn fast_path_equals_std(int in 0u64..10_000_000_000, frac in "[0-9]{0,12}", neg in any::<bool>()) {
            let text = format!("{}{int}.{frac}", if neg { "-" } else { "" });
            if let Some(v) = fast_decimal(text.as_bytes()) {
                prop_assert_eq!(v.to_bits(), text.parse::<f64>().unwrap().to_bits(), "{}", text);
            }
        }
    }
}
