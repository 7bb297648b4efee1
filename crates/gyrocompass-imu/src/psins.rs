//! The PSINS `.imu` text format (Gongmin Yan's PSINS toolbox).
//!
//! Lines starting with `%` are comments and blank lines are skipped. The first three other lines
//! are the header, six numbers each:
//! 1. `pitch0 roll0 yaw0 VE0 VN0 VU0`: initial attitude in degrees (PSINS yaw is counter-clockwise
//!    positive, so a heading ψ clockwise from north is yaw = −ψ) and velocity in m/s, "maybe
//!    inaccurate";
//! 2. `latitude0 longitude0 height0 t0 sampling_interval_ms g`: degrees, metres, seconds,
//!    milliseconds, m/s²;
//! 3. `gf_x gf_y gf_z af_x af_y af_z`: gyro pulse weights in arcsec per count and accelerometer
//!    pulse weights in µg·s per count.
//!
//! Then one line per sample interval: `gx gy gz ax ay az`, pulse counts accumulated over that
//! interval. A gyro count c over an interval Δt is an angle c·gf arcsec, i.e. a mean rate of
//! c·gf/Δt arcsec/s (= °/h); an accelerometer count is a velocity increment c·af µg·s, i.e. a
//! mean specific force c·af·10⁻⁶·g/Δt m/s² with the header's g. Axes are X right, Y forward, Z up.
//!
//! # References
//! - PSINS toolbox, `imufile.m` / `lasergyro.imu` (G. Yan, NWPU; BSD 2-clause).

use std::path::Path;

use nalgebra::Vector3;
use serde::Serialize;

use gyrocompass_core::text::{Excerpt, Num};

use crate::error::ImuError;
use crate::record::{ImuRecord, RecordSource};

/// Arcseconds per radian.
const ARCSEC_PER_RAD: f64 = 648_000.0 / core::f64::consts::PI;
/// Milliseconds per second.
const MS_PER_S: f64 = 1000.0;
/// Micro-g per g.
const MICRO_PER_UNIT: f64 = 1e6;

/// The three header lines of a PSINS `.imu` file, all fields kept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PsinsHeader {
    /// Initial pitch, degrees (the file calls it "maybe inaccurate").
    pub pitch0_deg: f64,
    /// Initial roll, degrees.
    pub roll0_deg: f64,
    /// Initial yaw, degrees, PSINS convention: counter-clockwise positive from north.
    pub yaw0_deg: f64,
    /// Initial velocity east, m/s.
    pub ve0_mps: f64,
    /// Initial velocity north, m/s.
    pub vn0_mps: f64,
    /// Initial velocity up, m/s.
    pub vu0_mps: f64,
    /// Latitude, degrees north.
    pub latitude0_deg: f64,
    /// Longitude, degrees east.
    pub longitude0_deg: f64,
    /// Height, metres.
    pub height0_m: f64,
    /// Time of the start of the first interval, seconds.
    pub t0_s: f64,
    /// Sampling interval, milliseconds.
    pub sampling_interval_ms: f64,
    /// Gravity used for the accelerometer pulse weight, m/s².
    pub g_mps2: f64,
    /// Gyro pulse weights x, y, z, arcsec per count.
    pub gyro_pulse_arcsec: [f64; 3],
    /// Accelerometer pulse weights x, y, z, µg·s per count.
    pub accel_pulse_ug_s: [f64; 3],
}

impl PsinsHeader {
    /// The header heading, clockwise from north in [0°, 360°): −yaw0.
    pub fn heading_deg(&self) -> f64 {
        (-self.yaw0_deg).rem_euclid(360.0)
    }
}

/// Reads a PSINS `.imu` file.
pub fn read(path: &Path) -> Result<ImuRecord, ImuError> {
    let io = |source| ImuError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let refuse = |line: usize, message: String| ImuError::Parse {
        path: path.to_path_buf(),
        line: line as u64,
        column: 1,
        message,
    };
    // Read in blocks, checking each as it comes: a device or binary file ends at its first block.
    let mut bytes = Vec::new();
    let mut block = vec![0u8; 1 << 20];
    loop {
        let n = match std::io::Read::read(&mut file, &mut block) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(io(e)),
        };
        if let Some(at) = block[..n].iter().position(|&b| b == 0) {
            bytes.extend_from_slice(&block[..at]);
            let line = 1 + bytes.iter().filter(|&&b| b == b'\n').count();
            return Err(refuse(
                line,
                "a NUL byte: binary data, not a PSINS text file".into(),
            ));
        }
        if (bytes.len() + n) as u64 > MAX_FILE_BYTES {
            return Err(refuse(
                1,
                format!("the file is larger than {} GiB", MAX_FILE_BYTES >> 30),
            ));
        }
        bytes.extend_from_slice(&block[..n]);
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
        refuse(line, "invalid UTF-8".into())
    })?;
    parse(&text, path)
}

/// The largest PSINS file read, bytes (1 GiB: some 17 million samples, two days at 100 Hz); a
/// larger file or a device is refused before it fills the memory.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Parses the text of a PSINS `.imu` file; `path` only names the file in errors.
pub fn parse(text: &str, path: &Path) -> Result<ImuRecord, ImuError> {
    let err = |line: usize, column: usize, message: String| ImuError::Parse {
        path: path.to_path_buf(),
        line: line as u64,
        column: column as u64,
        message,
    };
    let mut header_rows: Vec<[f64; 6]> = Vec::with_capacity(3);
    let mut header: Option<PsinsHeader> = None;
    let mut time_s = Vec::new();
    let mut gyro = Vec::new();
    let mut accel = Vec::new();
    // Per-sample factors, fixed once the header is read.
    let mut gyro_factor = [0.0; 3];
    let mut accel_factor = [0.0; 3];
    let mut t0_s = 0.0;
    let mut dt_s = 0.0;
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('%') {
            continue;
        }
        let mut row = [0.0f64; 6];
        let mut count = 0;
        for token in raw.split_ascii_whitespace() {
            let column = || column_of(raw, token);
            let quoted = Excerpt::new(token);
            if count == 6 {
                return Err(err(
                    line_no,
                    column(),
                    format!("more than 6 fields (`{quoted}`)"),
                ));
            }
            // Pulse counts are integers: the integer parse is the fast path, decimals still work.
            let value = match token.parse::<i64>() {
                Ok(v) => v as f64,
                Err(_) => token
                    .parse::<f64>()
                    .map_err(|_| err(line_no, column(), format!("`{quoted}` is not a number")))?,
            };
            if !value.is_finite() {
                return Err(err(line_no, column(), format!("`{quoted}` is not finite")));
            }
            row[count] = value;
            count += 1;
        }
        if count != 6 {
            return Err(err(
                line_no,
                raw.chars().count() + 1,
                format!("{count} fields, a PSINS line has 6"),
            ));
        }
        if header.is_none() {
            header_rows.push(row);
            if header_rows.len() == 3 {
                let [a, b, c] = [header_rows[0], header_rows[1], header_rows[2]];
                let h = PsinsHeader {
                    pitch0_deg: a[0],
                    roll0_deg: a[1],
                    yaw0_deg: a[2],
                    ve0_mps: a[3],
                    vn0_mps: a[4],
                    vu0_mps: a[5],
                    latitude0_deg: b[0],
                    longitude0_deg: b[1],
                    height0_m: b[2],
                    t0_s: b[3],
                    sampling_interval_ms: b[4],
                    g_mps2: b[5],
                    gyro_pulse_arcsec: [c[0], c[1], c[2]],
                    accel_pulse_ug_s: [c[3], c[4], c[5]],
                };
                if h.sampling_interval_ms <= 0.0 {
                    return Err(err(
                        line_no - 1,
                        1,
                        format!(
                            "sampling interval {} ms must be positive",
                            Num(h.sampling_interval_ms)
                        ),
                    ));
                }
                if h.g_mps2 <= 0.0 {
                    return Err(err(
                        line_no - 1,
                        1,
                        format!(
                            "gravity g = {} m/s² must be positive (the sixth value of header line 2)",
                            Num(h.g_mps2)
                        ),
                    ));
                }
                dt_s = h.sampling_interval_ms / MS_PER_S;
                t0_s = h.t0_s;
                for k in 0..3 {
                    gyro_factor[k] = h.gyro_pulse_arcsec[k] / ARCSEC_PER_RAD / dt_s;
                    accel_factor[k] = h.accel_pulse_ug_s[k] / MICRO_PER_UNIT * h.g_mps2 / dt_s;
                }
                header = Some(h);
            }
            continue;
        }
        // Counts accumulate over an interval; its end time stamps the sample (PSINS convention).
        time_s.push(t0_s + (time_s.len() + 1) as f64 * dt_s);
        gyro.push(Vector3::new(
            row[0] * gyro_factor[0],
            row[1] * gyro_factor[1],
            row[2] * gyro_factor[2],
        ));
        accel.push(Vector3::new(
            row[3] * accel_factor[0],
            row[4] * accel_factor[1],
            row[5] * accel_factor[2],
        ));
    }
    let header = header.ok_or_else(|| {
        err(
            text.lines().count().max(1),
            1,
            format!(
                "only {} of the 3 PSINS header lines found",
                header_rows.len()
            ),
        )
    })?;
    Ok(ImuRecord {
        time_s,
        gyro_rad_s: gyro,
        accel_mps2: Some(accel),
        source: RecordSource::Psins { header },
    })
}

/// The 1-based character column of `token`, a subslice of `line`.
fn column_of(line: &str, token: &str) -> usize {
    let byte = (token.as_ptr() as usize).saturating_sub(line.as_ptr() as usize);
    line.get(..byte)
        .map_or(byte, |before| before.chars().count())
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocompass_core::units::rad_per_s_to_dph;

    const SAMPLE: &str = "% PSINS-format SIMU log file.\n\
        \n\
        0.000000 0.000000 -90.600000 0.000000 0.000000 0.000000\n\
        34.24604800 108.90966400 380.000 0.00000000 10.00000000 9.780327\n\
        0.100000 0.100000 0.100000 125.000 125.000 125.000 \n\
        0 0 2 0 0 80\n\
        -1 3 7 0 2 80\n";

    /// Conversions of exact decimal inputs: a few ulps.
    const CONVERSION_REL: f64 = 1e-13;

    #[test]
    fn header_fields_and_pulse_weights() {
        let rec = parse(SAMPLE, Path::new("x.imu")).unwrap();
        let RecordSource::Psins { header } = &rec.source else {
            panic!("not psins")
        };
        assert_eq!(header.yaw0_deg, -90.6);
        assert!((header.heading_deg() - 90.6).abs() < 1e-12);
        assert_eq!(header.latitude0_deg, 34.246048);
        assert_eq!(header.sampling_interval_ms, 10.0);
        assert_eq!(header.accel_pulse_ug_s, [125.0; 3]);
        assert_eq!(rec.len(), 2);
        assert!((rec.time_s[1] - 0.02).abs() < 1e-15);
        // README: a gyro count per 10 ms is 10 °/h (0.1″ / 0.01 s = 10″/s = 10 °/h).
        let g = rec.gyro_rad_s[1];
        assert!((rad_per_s_to_dph(g.x) / -10.0 - 1.0).abs() < CONVERSION_REL);
        assert!((rad_per_s_to_dph(g.z) / 70.0 - 1.0).abs() < CONVERSION_REL);
        // 80 counts of 125 µg·s per 10 ms = 1 g.
        let a = rec.accel_mps2.as_ref().unwrap()[0];
        assert!((a.z / 9.780327 - 1.0).abs() < CONVERSION_REL);
    }

    #[test]
    fn errors_name_line_and_column() {
        let bad = SAMPLE.replace("-1 3 7", "-1 x 7");
        let e = parse(&bad, Path::new("x.imu")).unwrap_err().to_string();
        assert!(e.starts_with("x.imu:7:4:"), "{e}");
        let short = SAMPLE.replace("-1 3 7 0 2 80", "-1 3 7 0 2");
        let e = parse(&short, Path::new("x.imu")).unwrap_err().to_string();
        assert!(e.contains("x.imu:7:") && e.contains("5 fields"), "{e}");
        let nan = SAMPLE.replace("0 0 2 0 0 80", "0 0 2 0 0 NaN");
        let e = parse(&nan, Path::new("x.imu")).unwrap_err().to_string();
        assert!(e.contains("x.imu:6:11:") && e.contains("not finite"), "{e}");
        let e = parse("% only\n1 2 3 4 5 6\n", Path::new("h.imu"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1 of the 3"), "{e}");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_is_a_record_or_an_error(body in "[ -~\t\n]{0,300}") {
            // After a valid header and on its own: a result, never a panic.
            let header: String = SAMPLE.lines().take(5).map(|l| format!("{l}\n")).collect();
            let _ = parse(&format!("{header}{body}"), Path::new("p.imu"));
            let _ = parse(&body, Path::new("p.imu"));
        }
    }

    #[test]
    fn columns_count_characters() {
        let line = "  12 -3\t4 µ 5";
        let cols: Vec<_> = line
            .split_ascii_whitespace()
            .map(|t| column_of(line, t))
            .collect();
        assert_eq!(cols, vec![3, 6, 9, 11, 13]);
    }
}
