//! Turning an error into one line on stderr and a documented exit code, and writing results to
//! standard output without a panic.

use std::fmt;
use std::io::{self, ErrorKind, Write};

/// Exit code for bad data (malformed log, degenerate geometry, ...).
pub const EXIT_DATA: i32 = 1;
/// Exit code for bad usage (unknown option value, conflicting flags, missing input file).
pub const EXIT_USAGE: i32 = 2;

/// Exit code of a run ended by SIGINT or SIGTERM (128 + SIGINT, the shell's convention).
pub const EXIT_INTERRUPTED: i32 = 130;

/// A run stopped by a signal after writing its results: its line, and exit code 130.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// An error in the user's invocation rather than in their data: exit code 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Shorthand to build a usage error inside `anyhow` code.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

/// Runs `write` on the locked, buffered standard output and flushes it. Results never go
/// through `print!`, which panics when stdout is closed or full; a write error here becomes an
/// ordinary error (and a closed pipe, through [`report`], a quiet success).
pub fn to_stdout(write: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>) -> anyhow::Result<()> {
    let stdout = io::stdout();
    let mut out = io::BufWriter::new(stdout.lock());
    let written = write(&mut out).and_then(|()| Ok(out.flush()?));
    written.map_err(|e| {
        if e.chain().any(|c| io_kind(c).is_some()) {
            e.context("standard output")
        } else {
            e
        }
    })
}

/// The kind of the I/O error behind a cause, also when it hides inside a JSON serializer error
/// (whose `source()` skips the `io::Error` itself).
fn io_kind(cause: &(dyn std::error::Error + 'static)) -> Option<ErrorKind> {
    if let Some(io) = cause.downcast_ref::<io::Error>() {
        return Some(io.kind());
    }
    cause
        .downcast_ref::<serde_json::Error>()
        .and_then(serde_json::Error::io_error_kind)
}

/// Whether an I/O error kind means that the user named a path that cannot be an input here: a
/// missing file, a directory where a file is needed, or the reverse. These are bad usage.
fn is_usage_kind(kind: ErrorKind) -> bool {
    matches!(
        kind,
        ErrorKind::NotFound | ErrorKind::IsADirectory | ErrorKind::NotADirectory
    )
}

/// The causes of an error joined by ": " on one line, leaving out a cause whose text the line
/// already holds (errors that print their source and also return it from `source()`).
pub fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string().replace(['\n', '\r'], " ");
        if text.is_empty() || line.ends_with(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// Prints the error (if any) as one line prefixed `gyrocompass:` and returns the exit code.
///
/// A broken pipe (e.g. `gyrocompass process ... | head`) is not an error: exit 0, no message.
/// A missing input file (or a directory given for a file) is bad usage: exit 2.
pub fn report(result: anyhow::Result<()>) -> i32 {
    let Err(err) = result else { return 0 };
    let kinds: Vec<ErrorKind> = err.chain().filter_map(io_kind).collect();
    if kinds.contains(&ErrorKind::BrokenPipe) {
        return 0;
    }
    // A failing stderr has nowhere to report to; the exit code still says what happened.
    let _ = writeln!(io::stderr().lock(), "gyrocompass: {}", one_line(&err));
    if err
        .chain()
        .any(|c| c.downcast_ref::<Interrupted>().is_some())
    {
        EXIT_INTERRUPTED
    } else if err
        .chain()
        .any(|c| c.downcast_ref::<UsageError>().is_some())
        || kinds.into_iter().any(is_usage_kind)
    {
        EXIT_USAGE
    } else {
        EXIT_DATA
    }
}
