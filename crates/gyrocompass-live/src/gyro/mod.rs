//! Gyro protocols as pure incremental decoders: bytes in, [`Decoded`] events out, no I/O and no
//! clock. A decoder keeps whatever partial frame or line it has been given until the rest
//! arrives, so the bytes may be split anywhere (a serial read returns what the driver has).
//!
//! - [`kvh1750`]: KVH DSP-1750/1760 36-byte big-endian frames with CRC-32/MPEG-2.
//! - [`dsp3000`]: KVH DSP-3000 ASCII lines `"<value> <valid>\r\n"`.
//! - [`ascii`]: one reading a line, `rate` or `time_s,rate`.
//! - [`timestamp`]: host reception time corrected by the frame counter and the nominal rate.

pub mod ascii;
pub mod dsp3000;
pub mod kvh1750;
pub mod source;
pub mod timestamp;

use crate::uri::{GyroDevice, GyroFormat};

/// One reading, decoded but not yet timestamped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Angular rate about the sensitive axis, °/h (delta angles already divided by the interval).
    pub rate_dph: f64,
    /// False when the device flags the reading invalid (KVH status bit, DSP-3000 valid flag).
    pub valid: bool,
    /// How many output intervals passed since the previous reading, from the device's own
    /// counter (1 normally, more after lost frames); `None` when the format has no counter.
    pub frames_advanced: Option<u32>,
    /// Sensor temperature, °C, when the format carries it.
    pub temperature_c: Option<f64>,
    /// The device's own time stamp, s (the `time_s,rate` ASCII form).
    pub device_time_s: Option<f64>,
}

/// What a decoder finds in the bytes.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// A reading.
    Reading(Reading),
    /// A built-in-test frame, skipped (KVH 1750 `FE 81 00 AA` / `FE 81 00 AB`).
    BuiltInTest,
    /// A frame whose CRC does not match, dropped.
    BadCrc,
    /// The frame counter jumped: this many frames were lost before the next reading.
    LostFrames(u32),
    /// A line or frame that does not parse, dropped; the text says what was wrong.
    BadLine(String),
}

/// Counters a decoder keeps from its creation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DecodeCounters {
    /// Readings delivered (valid or not).
    pub readings: u64,
    /// Readings flagged invalid by the device.
    pub invalid: u64,
    /// Frames dropped for a bad CRC.
    pub bad_crc: u64,
    /// Frames lost according to the device's counter.
    pub lost: u64,
    /// Built-in-test frames skipped.
    pub built_in_test: u64,
    /// Lines that did not parse.
    pub bad_lines: u64,
    /// Bytes discarded while searching for a frame header.
    pub skipped_bytes: u64,
}

/// An incremental decoder.
pub trait Decoder: Send {
    /// Feeds bytes; appends what they complete to `out`.
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<Decoded>);
    /// The counters so far.
    fn counters(&self) -> DecodeCounters;
    /// Forgets any partial frame or line and the frame counter (after a reconnection).
    fn reset(&mut self);
}

/// The decoder for a device configuration.
pub fn decoder_for(device: &GyroDevice) -> Box<dyn Decoder> {
    match device.format {
        GyroFormat::Kvh1750 => Box::new(kvh1750::Kvh1750Decoder::new(kvh1750::Kvh1750Config {
            axis: device.axis,
            mode: device.mode,
            unit: device.unit,
            interval_s: device
                .interval_s()
                .unwrap_or(1.0 / crate::uri::KVH1750_DEFAULT_RATE_HZ),
        })),
        GyroFormat::Dsp3000 => Box::new(dsp3000::Dsp3000Decoder::new(
            device.mode,
            device.unit,
            device
                .interval_s()
                .unwrap_or(1.0 / crate::uri::DSP3000_DEFAULT_RATE_HZ),
        )),
        GyroFormat::Ascii => Box::new(ascii::AsciiDecoder::new(device.unit)),
    }
}

/// Splits complete lines out of a byte buffer (shared by the line formats). Lines end at `\n`;
/// a `\r` before it is dropped. A line longer than `MAX_LINE` is an error, and its bytes are
/// discarded up to the next newline.
#[derive(Debug, Default)]
pub(crate) struct LineSplitter {
    buf: Vec<u8>,
    overflow: bool,
}

/// The longest line a line format accepts, bytes.
pub(crate) const MAX_LINE: usize = 256;

impl LineSplitter {
    pub(crate) fn feed(&mut self, bytes: &[u8], mut line: impl FnMut(Result<&str, String>)) {
        for &b in bytes {
            if b == b'\n' {
                if self.overflow {
                    line(Err(format!("line longer than {MAX_LINE} bytes")));
                } else {
                    if self.buf.last() == Some(&b'\r') {
                        self.buf.pop();
                    }
                    match std::str::from_utf8(&self.buf) {
                        Ok(text) => line(Ok(text)),
                        Err(_) => line(Err("line is not UTF-8".to_string())),
                    }
                }
                self.buf.clear();
                self.overflow = false;
            } else if !self.overflow {
                if self.buf.len() >= MAX_LINE {
                    self.overflow = true;
                    self.buf.clear();
                } else {
                    self.buf.push(b);
                }
            }
        }
    }

    pub(crate) fn reset(&mut self) {
        self.buf.clear();
        self.overflow = false;
    }
}

/// The common part of the one-reading-per-line formats: the line splitter, the counters, and
/// the bookkeeping of each line's outcome; the format gives what a line means.
#[derive(Debug, Default)]
pub(crate) struct LineDecoder {
    lines: LineSplitter,
    counters: DecodeCounters,
}

impl LineDecoder {
    /// Feeds bytes; `parse` reads one complete line: a reading, nothing (a blank or comment
    /// line), or why the line is bad.
    pub(crate) fn feed(
        &mut self,
        bytes: &[u8],
        out: &mut Vec<Decoded>,
        mut parse: impl FnMut(&str) -> Result<Option<Reading>, String>,
    ) {
        let counters = &mut self.counters;
        self.lines.feed(bytes, |line| {
            let parsed = line.and_then(&mut parse);
            match parsed {
                Ok(None) => {}
                Ok(Some(reading)) => {
                    counters.readings += 1;
                    if !reading.valid {
                        counters.invalid += 1;
                    }
                    out.push(Decoded::Reading(reading));
                }
                Err(message) => {
                    counters.bad_lines += 1;
                    out.push(Decoded::BadLine(message));
                }
            }
        });
    }

    /// What the lines fed so far gave.
    pub(crate) fn counters(&self) -> DecodeCounters {
        self.counters
    }

    /// Drops a partial line (after a reconnection).
    pub(crate) fn reset(&mut self) {
        self.lines.reset();
    }
}
