//! KVH DSP-3000 ASCII output: one line per sample, `"<value> <valid>\r\n"`, the value a rate or
//! an incremental angle (by the unit's configuration, degrees by default) and `valid` 1 or 0.
//! Fields may be padded with any number of spaces or tabs. The default link is 38400 baud at
//! 100 Hz.
//!
//! # References
//! KVH Industries, *DSP-3000 Fiber Optic Gyro Technical Manual* (output formats).

use gyrocompass_core::units::RateUnit;

use super::{DecodeCounters, Decoded, Decoder, LineDecoder, Reading};
use crate::uri::OutputMode;

/// The incremental decoder.
#[derive(Debug)]
pub struct Dsp3000Decoder {
    mode: OutputMode,
    unit: RateUnit,
    interval_s: f64,
    lines: LineDecoder,
}

impl Dsp3000Decoder {
    /// A decoder for `mode` in `unit` at a nominal interval of `interval_s`.
    pub fn new(mode: OutputMode, unit: RateUnit, interval_s: f64) -> Self {
        Self {
            mode,
            unit,
            interval_s,
            lines: LineDecoder::default(),
        }
    }
}

/// Parses one line; `Ok(None)` for an empty line.
fn parse_line(line: &str) -> Result<Option<(f64, bool)>, String> {
    let mut fields = line.split_ascii_whitespace();
    let Some(value) = fields.next() else {
        return Ok(None);
    };
    let value: f64 = value
        .parse()
        .map_err(|_| format!("{line:?}: the value {value:?} is not a number"))?;
    if !value.is_finite() {
        return Err(format!("{line:?}: the value is not finite"));
    }
    let valid = match fields.next() {
        Some("1") => true,
        Some("0") => false,
        Some(other) => return Err(format!("{line:?}: the valid flag {other:?} is not 0 or 1")),
        None => return Err(format!("{line:?}: missing the valid flag")),
    };
    if let Some(extra) = fields.next() {
        return Err(format!("{line:?}: unexpected field {extra:?}"));
    }
    Ok(Some((value, valid)))
}

impl Decoder for Dsp3000Decoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<Decoded>) {
        let (mode, unit, interval_s) = (self.mode, self.unit, self.interval_s);
        self.lines.feed(bytes, out, |line| {
            parse_line(line).map(|r| {
                r.map(|(value, valid)| {
                    let per_s = match mode {
                        OutputMode::Rate => value,
                        OutputMode::Delta => value / interval_s,
                    };
                    Reading {
                        rate_dph: per_s * unit.to_dph_factor(),
                        valid,
                        frames_advanced: None,
                        temperature_c: None,
                        device_time_s: None,
                    }
                })
            })
        });
    }

    fn counters(&self) -> DecodeCounters {
        self.lines.counters()
    }

    fn reset(&mut self) {
        self.lines.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn readings(d: &mut Dsp3000Decoder, bytes: &[u8]) -> Vec<Decoded> {
        let mut out = Vec::new();
        d.feed(bytes, &mut out);
        out
    }

    #[test]
    fn rate_lines_with_padding() {
        let mut d = Dsp3000Decoder::new(OutputMode::Rate, RateUnit::Dps, 0.01);
        let out = readings(&mut d, b"   0.004178    1\r\n  -0.000500 0\r\n");
        assert_eq!(out.len(), 2);
        let Decoded::Reading(a) = &out[0] else {
            panic!()
        };
        assert!((a.rate_dph - 0.004178 * 3600.0).abs() < 1e-9);
        assert!(a.valid);
        let Decoded::Reading(b) = &out[1] else {
            panic!()
        };
        assert!(!b.valid);
        assert_eq!(d.counters().invalid, 1);
    }

    #[test]
    fn incremental_angle_is_divided_by_the_interval() {
        let mut d = Dsp3000Decoder::new(OutputMode::Delta, RateUnit::Dps, 0.01);
        let out = readings(&mut d, b"0.0000417 1\r\n");
        let Decoded::Reading(a) = &out[0] else {
            panic!()
        };
        assert!((a.rate_dph - 0.0000417 / 0.01 * 3600.0).abs() < 1e-9);
    }

    #[test]
    fn a_line_split_anywhere_and_bad_lines() {
        let mut d = Dsp3000Decoder::new(OutputMode::Rate, RateUnit::Dps, 0.01);
        assert!(readings(&mut d, b"0.1").is_empty());
        assert_eq!(readings(&mut d, b"0 1\r").len(), 0);
        assert_eq!(readings(&mut d, b"\n").len(), 1);
        let out = readings(&mut d, b"abc 1\r\n0.1 2\r\n0.1\r\n\r\n");
        assert_eq!(
            out.iter()
                .filter(|e| matches!(e, Decoded::BadLine(_)))
                .count(),
            3
        );
        assert_eq!(d.counters().bad_lines, 3);
    }
}
