//! One reading a line: `rate` or `time_s,rate` (comma, semicolon, tab or spaces between the
//! fields), in the unit of the URI's `unit=` (°/h by default). Empty lines and lines starting
//! with `#` are skipped; any other line that does not parse (a header, say) is counted and
//! dropped. A `time_s` column is the device's own clock, and the journal then uses it (shifted
//! to the run's time origin) instead of the host's reception time.

use gyrocompass_core::units::RateUnit;

use super::{DecodeCounters, Decoded, Decoder, LineDecoder, Reading};

/// The incremental decoder.
#[derive(Debug)]
pub struct AsciiDecoder {
    unit: RateUnit,
    lines: LineDecoder,
}

impl AsciiDecoder {
    /// A decoder for values in `unit`.
    pub fn new(unit: RateUnit) -> Self {
        Self {
            unit,
            lines: LineDecoder::default(),
        }
    }
}

fn number(line: &str, field: &str, what: &str) -> Result<f64, String> {
    match field.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{line:?}: {what} {field:?} is not a finite number")),
    }
}

/// Parses one line into (time_s, rate); `Ok(None)` for a blank or comment line.
fn parse_line(line: &str) -> Result<Option<(Option<f64>, f64)>, String> {
    let t = line.trim();
    if t.is_empty() || t.starts_with('#') {
        return Ok(None);
    }
    let fields: Vec<&str> = t
        .split([',', ';', '\t', ' '])
        .filter(|f| !f.is_empty())
        .collect();
    match fields.as_slice() {
        [rate] => Ok(Some((None, number(line, rate, "the rate")?))),
        [time, rate] => Ok(Some((
            Some(number(line, time, "the time")?),
            number(line, rate, "the rate")?,
        ))),
        _ => Err(format!(
            "{line:?}: expected `rate` or `time_s,rate`, found {} fields",
            fields.len()
        )),
    }
}

impl Decoder for AsciiDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<Decoded>) {
        let unit = self.unit;
        self.lines.feed(bytes, out, |line| {
            parse_line(line).map(|r| {
                r.map(|(time_s, rate)| Reading {
                    rate_dph: rate * unit.to_dph_factor(),
                    valid: true,
                    frames_advanced: None,
                    temperature_c: None,
                    device_time_s: time_s,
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

    #[test]
    fn both_forms_and_units() {
        let mut d = AsciiDecoder::new(RateUnit::Radps);
        let mut out = Vec::new();
        d.feed(
            b"# comment\n7.292115e-5\n12.5, -1e-5\r\n\ntime_s,rate_dph\n",
            &mut out,
        );
        assert_eq!(out.len(), 3);
        let Decoded::Reading(a) = &out[0] else {
            panic!()
        };
        assert!((a.rate_dph - 15.041_067).abs() < 1e-5, "{}", a.rate_dph);
        assert_eq!(a.device_time_s, None);
        let Decoded::Reading(b) = &out[1] else {
            panic!()
        };
        assert_eq!(b.device_time_s, Some(12.5));
        assert!(matches!(&out[2], Decoded::BadLine(m) if m.contains("time_s")));
    }

    #[test]
    fn rejects_non_finite_and_extra_fields() {
        let mut d = AsciiDecoder::new(RateUnit::Dph);
        let mut out = Vec::new();
        d.feed(b"nan\n1,2,3\ninf\n", &mut out);
        assert_eq!(d.counters().bad_lines, 3);
    }
}
