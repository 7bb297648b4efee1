//! Readers of the sample files a noise analysis starts from, besides the CSV log (which
//! `gyrocompass_io::log` reads): plain text with one value per line (the layout of Stable32 and
//! AllanTools data files, `#` comments, optionally gzip-compressed) and raw little-endian
//! `f32`/`f64`. Like `gyrocompass-imu`'s readers, they live beside the analysis because they are
//! not the single-axis log contract.
//!
//! Both fill a [`SampleBuffer`]-backed vector with one spare slot, so the phase record can be
//! built in place (8 bytes per sample in all).

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use crate::phase::SampleBuffer;

/// A sample file that cannot be used; every variant names the file, and the line and column or
/// the byte offset where that applies.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
    /// A line is not a number.
    #[error("{path}:{line}:{column}: {text:?} is not a number")]
    NotANumber {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column where the value starts.
        column: usize,
        /// The text found.
        text: String,
    },
    /// A value is NaN or infinite.
    #[error("{path}:{line}:{column}: {text:?} is not a finite number")]
    NonFinite {
        /// The file.
        path: String,
        /// 1-based line (text) or 0 (raw).
        line: usize,
        /// 1-based column (text) or 0 (raw).
        column: usize,
        /// The text found, or the sample index and byte offset of a raw value.
        text: String,
    },
    /// A raw file whose length is not a whole number of samples.
    #[error("{path}: {len} bytes is not a whole number of {size}-byte samples")]
    RawLength {
        /// The file.
        path: String,
        /// Its length, bytes.
        len: u64,
        /// The sample size, bytes.
        size: usize,
    },
    /// No values at all.
    #[error("{path}: the file is empty (no values)")]
    Empty {
        /// The file.
        path: String,
    },
    /// Fewer samples than a deviation needs.
    #[error("{path}: {count} sample(s): an Allan deviation needs at least {MIN_SAMPLES}")]
    TooFew {
        /// The file.
        path: String,
        /// Samples found.
        count: usize,
    },
    /// A value so large that its squared differences overflow.
    #[error("{path}{at}: |value| above {MAX_ABS_VALUE:e} overflows the statistics")]
    TooLarge {
        /// The file.
        path: String,
        /// Where: `:L` (text line) or `: sample I at byte offset B` (raw).
        at: String,
    },
    /// More samples than [`MAX_SAMPLES`].
    #[error("{path}: more than {limit} samples, the most one analysis holds")]
    TooManySamples {
        /// The file.
        path: String,
        /// The limit, [`MAX_SAMPLES`].
        limit: usize,
    },
    /// A line longer than [`MAX_LINE_BYTES`] or a NUL byte: not a text file of values.
    #[error("{path}:{line}: {what} (not a text file of values)")]
    NotText {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What was found.
        what: String,
    },
}

/// The most samples read from one file: 10⁹ (8 GB as `f64`, the capacity the analysis is built
/// for). A longer record, or a compressed file that expands past it, is refused before its
/// samples exhaust the memory.
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// The fewest samples analysed: two rates make one difference, the shortest Allan variance.
pub const MIN_SAMPLES: usize = 2;

/// The largest magnitude of a value (after the unit factor): the analysis integrates, squares
/// and sums differences, which overflow `f64` (about 1.8e308) above roughly 1e150.
pub const MAX_ABS_VALUE: f64 = 1e150;

/// Checks the sample count of a finished read.
fn enough(values: Vec<f64>, path: &Path) -> Result<Vec<f64>, ReadError> {
    match values.len() {
        0 => Err(ReadError::Empty {
            path: path.display().to_string(),
        }),
        n if n < MIN_SAMPLES => Err(ReadError::TooFew {
            path: path.display().to_string(),
            count: n,
        }),
        _ => Ok(values),
    }
}

/// The longest line of a text file, bytes; a file without line ends (a device, binary data) is
/// refused after reading this much.
pub const MAX_LINE_BYTES: usize = 1 << 16;

/// A bad value as quoted in a message with `{:?}` (which escapes control characters): its
/// first characters.
fn excerpt(text: &str) -> String {
    gyrocompass_core::text::Excerpt {
        escape: false,
        ..gyrocompass_core::text::Excerpt::new(text)
    }
    .to_string()
}

/// The element type of a raw file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RawType {
    /// 4-byte IEEE 754, little-endian.
    F32,
    /// 8-byte IEEE 754, little-endian.
    F64,
}

impl RawType {
    /// Bytes per sample.
    pub fn size(self) -> usize {
        match self {
            RawType::F32 => 4,
            RawType::F64 => 8,
        }
    }
}

fn io_error(path: &Path, e: &std::io::Error) -> ReadError {
    ReadError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Opens a file for reading, decompressing it when it starts with the gzip magic bytes.
pub fn open_maybe_gzip(path: &Path) -> Result<Box<dyn BufRead + Send>, ReadError> {
    let file = File::open(path).map_err(|e| io_error(path, &e))?;
    maybe_gzip(BufReader::with_capacity(1 << 20, file), path)
}

/// `reader`, decompressed when it starts with the gzip magic bytes; `path` only names the
/// source in errors.
pub fn maybe_gzip<R: BufRead + Send + 'static>(
    mut reader: R,
    path: &Path,
) -> Result<Box<dyn BufRead + Send>, ReadError> {
    let magic = reader.fill_buf().map_err(|e| io_error(path, &e))?;
    if magic.starts_with(&[0x1f, 0x8b]) {
        Ok(Box::new(BufReader::with_capacity(
            1 << 20,
            flate2::bufread::MultiGzDecoder::new(reader),
        )))
    } else {
        Ok(Box::new(reader))
    }
}

/// Whether the first data line (not blank, not `#`) in the buffered head is a single number:
/// plain values rather than a CSV header. Consumes nothing. A short head (the whole of a small
/// file) without any data line is an empty file, [`ReadError::Empty`].
pub fn looks_like_plain_values(reader: &mut dyn BufRead, path: &Path) -> Result<bool, ReadError> {
    let head = reader.fill_buf().map_err(|e| io_error(path, &e))?;
    let head = head.strip_prefix(UTF8_BOM).unwrap_or(head);
    if let Some(at) = head.iter().position(|&b| b == 0) {
        return Err(ReadError::NotText {
            path: path.display().to_string(),
            line: 1 + head[..at].iter().filter(|&&b| b == b'\n').count(),
            what: "a NUL byte".into(),
        });
    }
    let text = String::from_utf8_lossy(head);
    let first = text
        .split(['\n', '\r'])
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    match first {
        None if head.len() < SMALL_HEAD_BYTES => Err(ReadError::Empty {
            path: path.display().to_string(),
        }),
        None => Ok(false),
        Some(line) => Ok(line.parse::<f64>().is_ok()),
    }
}

/// A head shorter than this that holds no data line is taken as the whole file.
const SMALL_HEAD_BYTES: usize = 1 << 16;

/// The UTF-8 byte order mark some editors write first; it is skipped.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Reads one value per line, multiplied by `factor`; `progress` gets the count now and then.
/// Lines end with LF, CRLF or CR; at most [`MAX_SAMPLES`] values and lines of at most
/// [`MAX_LINE_BYTES`] are read.
pub fn read_text(
    mut reader: impl BufRead,
    path: &Path,
    factor: f64,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<f64>, ReadError> {
    let name = || path.display().to_string();
    let mut buf = SampleBuffer::new();
    let mut chunk = Vec::with_capacity(256);
    let mut line_no = 0usize;
    let mut first = true;
    loop {
        chunk.clear();
        let got = (&mut reader)
            .take(MAX_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut chunk)
            .map_err(|e| io_error(path, &e))?;
        if got == 0 {
            break;
        }
        let mut bytes = &chunk[..];
        if first {
            first = false;
            bytes = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
        }
        let ended = bytes.last() == Some(&b'\n');
        let at_line = line_no + 1 + bytes.iter().filter(|&&b| b == b'\r').count();
        if !ended && chunk.len() > MAX_LINE_BYTES {
            return Err(ReadError::NotText {
                path: name(),
                line: at_line,
                what: format!("a line longer than {MAX_LINE_BYTES} bytes"),
            });
        }
        if bytes.contains(&0) {
            return Err(ReadError::NotText {
                path: name(),
                line: at_line,
                what: "a NUL byte".into(),
            });
        }
        let bytes = bytes.strip_suffix(b"\n").unwrap_or(bytes);
        let bytes = bytes.strip_suffix(b"\r").unwrap_or(bytes);
        // CR alone also ends a line (classic Mac files).
        for piece in bytes.split(|&b| b == b'\r') {
            line_no += 1;
            let line = String::from_utf8_lossy(piece);
            let trimmed = line.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let column = line.len() - line.trim_start().len() + 1;
            let value: f64 = trimmed.parse().map_err(|_| ReadError::NotANumber {
                path: name(),
                line: line_no,
                column,
                text: excerpt(trimmed),
            })?;
            if !value.is_finite() {
                return Err(ReadError::NonFinite {
                    path: name(),
                    line: line_no,
                    column,
                    text: excerpt(trimmed),
                });
            }
            if (value * factor).abs() > MAX_ABS_VALUE {
                return Err(ReadError::TooLarge {
                    path: name(),
                    at: format!(":{line_no}"),
                });
            }
            if buf.len() == MAX_SAMPLES {
                return Err(ReadError::TooManySamples {
                    path: name(),
                    limit: MAX_SAMPLES,
                });
            }
            buf.push(value * factor);
            if buf.len() % (1 << 20) == 0 {
                progress(buf.len());
            }
        }
    }
    enough(buf.into_vec(1), path)
}

/// Reads a raw little-endian file, multiplied by `factor`, into a vector of exactly its sample
/// count plus one spare slot.
pub fn read_raw(
    path: &Path,
    raw: RawType,
    factor: f64,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<f64>, ReadError> {
    let file = File::open(path).map_err(|e| io_error(path, &e))?;
    let len = file.metadata().map_err(|e| io_error(path, &e))?.len();
    read_raw_from(file, len, path, raw, factor, progress)
}

/// [`read_raw`] from any reader that holds `len` bytes; `path` only names the source in errors.
pub fn read_raw_from(
    mut file: impl Read,
    len: u64,
    path: &Path,
    raw: RawType,
    factor: f64,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<f64>, ReadError> {
    let size = raw.size();
    if len % size as u64 != 0 {
        return Err(ReadError::RawLength {
            path: path.display().to_string(),
            len,
            size,
        });
    }
    if len / size as u64 > MAX_SAMPLES as u64 {
        return Err(ReadError::TooManySamples {
            path: path.display().to_string(),
            limit: MAX_SAMPLES,
        });
    }
    let count = (len / size as u64) as usize;
    if count == 0 {
        return Err(ReadError::Empty {
            path: path.display().to_string(),
        });
    }
    let mut values = Vec::with_capacity(count + 1);
    // 2¹⁷ samples a read: the chunk (1 MiB of f64) is still in the L2 cache when it is
    // converted, and the converted samples when they are checked.
    let mut chunk = vec![0u8; (size << 17).min(len as usize)];
    while values.len() < count {
        let want = ((count - values.len()) * size).min(chunk.len());
        file.read_exact(&mut chunk[..want])
            .map_err(|e| io_error(path, &e))?;
        let start = values.len();
        match raw {
            RawType::F32 => values.extend(
                chunk[..want]
                    .chunks_exact(4)
                    .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])) * factor),
            ),
            RawType::F64 => values.extend(chunk[..want].chunks_exact(8).map(|b| {
                f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) * factor
            })),
        }
        // One comparison finds both kinds of bad sample (a NaN compares false); the first of
        // each kind is looked for only then, in the order of the messages.
        let all_good = values[start..]
            .iter()
            .fold(true, |ok, v: &f64| ok & (v.abs() <= MAX_ABS_VALUE));
        if all_good {
            progress(values.len());
            continue;
        }
        if let Some(bad) = values[start..].iter().position(|v: &f64| !v.is_finite()) {
            let index = start + bad;
            return Err(ReadError::NonFinite {
                path: path.display().to_string(),
                line: 0,
                column: 0,
                text: format!("sample {index} at byte offset {}", index * size),
            });
        }
        if let Some(big) = values[start..]
            .iter()
            .position(|v: &f64| v.abs() > MAX_ABS_VALUE)
        {
            let index = start + big;
            return Err(ReadError::TooLarge {
                path: path.display().to_string(),
                at: format!(": sample {index} at byte offset {}", index * size),
            });
        }
        progress(values.len());
    }
    enough(values, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn temp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!(
            "gyrocompass-allan-input-{}-{name}",
            std::process::id()
        ));
        std::fs::File::create(&p).unwrap().write_all(bytes).unwrap();
        p
    }

    #[test]
    fn text_with_comments_gzip_and_errors() {
        let p = temp("a.txt", b"# header\n1.5\n\n  -2\n");
        let mut r = open_maybe_gzip(&p).unwrap();
        assert!(looks_like_plain_values(&mut r, &p).unwrap());
        assert_eq!(read_text(r, &p, 2.0, &mut |_| {}).unwrap(), vec![3.0, -4.0]);
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(b"7\n8\n").unwrap();
        let g = temp("a.txt.gz", &gz.finish().unwrap());
        let r = open_maybe_gzip(&g).unwrap();
        assert_eq!(read_text(r, &g, 1.0, &mut |_| {}).unwrap(), vec![7.0, 8.0]);
        let bad = temp("b.txt", b"1\n  x\n");
        let err = read_text(open_maybe_gzip(&bad).unwrap(), &bad, 1.0, &mut |_| {}).unwrap_err();
        assert!(
            matches!(
                err,
                ReadError::NotANumber {
                    line: 2,
                    column: 3,
                    ..
                }
            ),
            "{err}"
        );
        let inf = temp("c.txt", b"1\ninf\n");
        let err = read_text(open_maybe_gzip(&inf).unwrap(), &inf, 1.0, &mut |_| {}).unwrap_err();
        assert!(matches!(err, ReadError::NonFinite { line: 2, .. }));
        let csv = temp("d.csv", b"# c\ntime_s,rate_dph\n0,1\n");
        assert!(!looks_like_plain_values(&mut open_maybe_gzip(&csv).unwrap(), &csv).unwrap());
        for f in [p, g, bad, inf, csv] {
            std::fs::remove_file(f).unwrap();
        }
    }

    #[test]
    fn raw_files() {
        let p = temp(
            "a.f32",
            &[1.5f32.to_le_bytes(), (-2f32).to_le_bytes()].concat(),
        );
        let v = read_raw(&p, RawType::F32, 1.0, &mut |_| {}).unwrap();
        assert_eq!(v, vec![1.5, -2.0]);
        assert!(v.capacity() > v.len());
        let short = temp("b.f64", &[0u8; 12]);
        assert!(matches!(
            read_raw(&short, RawType::F64, 1.0, &mut |_| {}),
            Err(ReadError::RawLength {
                len: 12,
                size: 8,
                ..
            })
        ));
        let nan = temp("c.f64", &f64::NAN.to_le_bytes());
        assert!(matches!(
            read_raw(&nan, RawType::F64, 1.0, &mut |_| {}),
            Err(ReadError::NonFinite { .. })
        ));
        for f in [p, short, nan] {
            std::fs::remove_file(f).unwrap();
        }
    }
}
