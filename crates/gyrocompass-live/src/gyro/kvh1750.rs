//! KVH DSP-1750 / DSP-1760 binary output.
//!
//! A data frame is 36 bytes, big-endian:
//!
//! | bytes | content |
//! |---|---|
//! | 0–3 | header `FE 81 FF 55` |
//! | 4–15 | gyro x, y, z, IEEE-754 float32 (rate or delta angle, rad or ° by configuration) |
//! | 16–27 | accelerometer x, y, z, float32 |
//! | 28 | status: bits 0–2 = gyro x/y/z valid |
//! | 29 | sequence number 0–127 |
//! | 30–31 | temperature, int16, °C |
//! | 32–35 | CRC-32/MPEG-2 (poly 0x04C11DB7, init 0xFFFFFFFF, no reflection, no final XOR) of bytes 0–31 |
//!
//! Built-in-test frames begin `FE 81 00 AA` or `FE 81 00 AB`; their header is skipped and the
//! search for the next data header goes on through their body. A data frame whose CRC does not
//! match is dropped and counted, and the search resumes one byte after its header (so a false
//! header in line noise never hides the real frame that follows it). A jump of the sequence
//! number counts the frames lost in between; a clear status bit for the selected axis marks the
//! reading invalid.
//!
//! # References
//! KVH Industries, *DSP-1750 Single-, Dual- and Three-Axis FOG Technical Manual* (message
//! formats); the public ROS `kvh_1750` driver sources describe the same layout.

use crc::{Crc, CRC_32_MPEG_2};
use gyrocompass_core::units::RateUnit;

use super::{DecodeCounters, Decoded, Decoder, Reading};
use crate::uri::{GyroAxis, OutputMode};

/// Length of a data frame, bytes.
pub const FRAME_LEN: usize = 36;
/// Header of a data frame.
pub const DATA_HEADER: [u8; 4] = [0xFE, 0x81, 0xFF, 0x55];
/// Headers of the two built-in-test frames.
pub const BIT_HEADERS: [[u8; 4]; 2] = [[0xFE, 0x81, 0x00, 0xAA], [0xFE, 0x81, 0x00, 0xAB]];
/// Sequence numbers run 0..=127 and wrap.
pub const SEQUENCE_MODULUS: u8 = 128;
/// The frame checksum: CRC-32/MPEG-2.
pub const FRAME_CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_MPEG_2);

/// How to read the numbers of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kvh1750Config {
    /// Which gyro is the sensitive axis.
    pub axis: GyroAxis,
    /// Rate or delta angle.
    pub mode: OutputMode,
    /// The unit configured in the device.
    pub unit: RateUnit,
    /// Nominal frame interval, s (delta mode divides by it).
    pub interval_s: f64,
}

/// The decoded content of a data frame (all fields, for tests and emulators).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Gyro x, y, z as sent.
    pub gyro: [f32; 3],
    /// Accelerometer x, y, z as sent.
    pub accel: [f32; 3],
    /// Status byte.
    pub status: u8,
    /// Sequence number.
    pub sequence: u8,
    /// Temperature, °C.
    pub temperature_c: i16,
}

impl Frame {
    /// Encodes the frame with its CRC.
    pub fn encode(&self) -> [u8; FRAME_LEN] {
        let mut b = [0u8; FRAME_LEN];
        b[..4].copy_from_slice(&DATA_HEADER);
        for (i, v) in self.gyro.iter().chain(self.accel.iter()).enumerate() {
            b[4 + 4 * i..8 + 4 * i].copy_from_slice(&v.to_be_bytes());
        }
        b[28] = self.status;
        b[29] = self.sequence;
        b[30..32].copy_from_slice(&self.temperature_c.to_be_bytes());
        let crc = FRAME_CRC.checksum(&b[..32]);
        b[32..].copy_from_slice(&crc.to_be_bytes());
        b
    }

    /// Decodes 36 bytes that begin with the data header, checking the CRC. `None` for a bad
    /// header or CRC.
    pub fn decode(b: &[u8]) -> Option<Frame> {
        if b.len() < FRAME_LEN || b[..4] != DATA_HEADER {
            return None;
        }
        let crc = u32::from_be_bytes([b[32], b[33], b[34], b[35]]);
        if FRAME_CRC.checksum(&b[..32]) != crc {
            return None;
        }
        let f = |i: usize| f32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        Some(Frame {
            gyro: [f(4), f(8), f(12)],
            accel: [f(16), f(20), f(24)],
            status: b[28],
            sequence: b[29],
            temperature_c: i16::from_be_bytes([b[30], b[31]]),
        })
    }
}

/// The incremental decoder.
#[derive(Debug)]
pub struct Kvh1750Decoder {
    config: Kvh1750Config,
    buf: Vec<u8>,
    last_sequence: Option<u8>,
    counters: DecodeCounters,
}

impl Kvh1750Decoder {
    /// A decoder with no bytes and no frame seen yet.
    pub fn new(config: Kvh1750Config) -> Self {
        Self {
            config,
            buf: Vec::with_capacity(4 * FRAME_LEN),
            last_sequence: None,
            counters: DecodeCounters::default(),
        }
    }

    fn frame(&mut self, frame: &Frame, out: &mut Vec<Decoded>) {
        if frame.sequence >= SEQUENCE_MODULUS {
            self.counters.bad_lines += 1;
            out.push(Decoded::BadLine(format!(
                "sequence number {} out of 0..=127",
                frame.sequence
            )));
            return;
        }
        let advanced = match self.last_sequence {
            None => 1,
            Some(prev) => {
                let d = (frame.sequence + SEQUENCE_MODULUS - prev) % SEQUENCE_MODULUS;
                // A repeated number is a whole turn of the counter.
                if d == 0 {
                    u32::from(SEQUENCE_MODULUS)
                } else {
                    u32::from(d)
                }
            }
        };
        self.last_sequence = Some(frame.sequence);
        if advanced > 1 {
            self.counters.lost += u64::from(advanced - 1);
            out.push(Decoded::LostFrames(advanced - 1));
        }
        let axis = self.config.axis.index();
        let raw = f64::from(frame.gyro[axis]);
        let per_s = match self.config.mode {
            OutputMode::Rate => raw,
            OutputMode::Delta => raw / self.config.interval_s,
        };
        let rate_dph = per_s * self.config.unit.to_dph_factor();
        let valid = frame.status & (1 << axis) != 0 && rate_dph.is_finite();
        self.counters.readings += 1;
        if !valid {
            self.counters.invalid += 1;
        }
        out.push(Decoded::Reading(Reading {
            rate_dph: if rate_dph.is_finite() { rate_dph } else { 0.0 },
            valid,
            frames_advanced: Some(advanced),
            temperature_c: Some(f64::from(frame.temperature_c)),
            device_time_s: None,
        }));
    }
}

impl Decoder for Kvh1750Decoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<Decoded>) {
        self.buf.extend_from_slice(bytes);
        let mut i = 0;
        let mut consumed_to = 0;
        while i + 4 <= self.buf.len() {
            let head = [
                self.buf[i],
                self.buf[i + 1],
                self.buf[i + 2],
                self.buf[i + 3],
            ];
            if head == DATA_HEADER {
                if i + FRAME_LEN > self.buf.len() {
                    break;
                }
                self.counters.skipped_bytes += (i - consumed_to) as u64;
                match Frame::decode(&self.buf[i..i + FRAME_LEN]) {
                    Some(frame) => {
                        self.frame(&frame, out);
                        i += FRAME_LEN;
                    }
                    None => {
                        self.counters.bad_crc += 1;
                        out.push(Decoded::BadCrc);
                        self.counters.skipped_bytes += 1;
                        i += 1;
                    }
                }
                consumed_to = i;
            } else if BIT_HEADERS.contains(&head) {
                self.counters.skipped_bytes += (i - consumed_to) as u64;
                self.counters.built_in_test += 1;
                out.push(Decoded::BuiltInTest);
                i += 4;
                consumed_to = i;
            } else {
                i += 1;
            }
        }
        // Keep from the first byte that may still begin a header.
        let keep_from = if i + 4 > self.buf.len() {
            i.min(self.buf.len())
        } else {
            i
        };
        self.counters.skipped_bytes += (keep_from - consumed_to) as u64;
        self.buf.drain(..keep_from);
    }

    fn counters(&self) -> DecodeCounters {
        self.counters
    }

    fn reset(&mut self) {
        self.buf.clear();
        self.last_sequence = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The test vector of the issue (a frame as a DSP-1750 sends it).
    const VECTOR_HEX: &str =
        "FE81FF55 37A96A6E 38586C1F B75BF862 BF803E78 BB650D28 3B0A37AC 77 3D 0028 4BFA34D8";

    fn vector() -> Vec<u8> {
        let hex: String = VECTOR_HEX.split_whitespace().collect();
        (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
            .collect()
    }

    fn config() -> Kvh1750Config {
        Kvh1750Config {
            axis: GyroAxis::Z,
            mode: OutputMode::Rate,
            unit: RateUnit::Radps,
            interval_s: 0.001,
        }
    }

    #[test]
    fn the_test_vector_has_a_valid_crc() {
        let b = vector();
        assert_eq!(b.len(), FRAME_LEN);
        assert_eq!(FRAME_CRC.checksum(&b[..32]), 0x4BFA_34D8);
        let f = Frame::decode(&b).expect("valid frame");
        assert_eq!(f.status, 0x77);
        assert_eq!(f.sequence, 0x3D);
        assert_eq!(f.temperature_c, 40);
        assert_eq!(f.gyro[0], f32::from_bits(0x37A9_6A6E));
        assert_eq!(f.accel[0], f32::from_bits(0xBF80_3E78));
        // Re-encoding gives the same bytes.
        assert_eq!(f.encode().to_vec(), b);
    }

    #[test]
    fn crc_is_mpeg2_check_value() {
        // The catalogue check value of CRC-32/MPEG-2 over "123456789".
        assert_eq!(FRAME_CRC.checksum(b"123456789"), 0x0376_E6E7);
    }

    #[test]
    fn the_test_vector_decodes_on_each_axis() {
        for (axis, bits) in [
            (GyroAxis::X, 0x37A9_6A6E_u32),
            (GyroAxis::Y, 0x3858_6C1F),
            (GyroAxis::Z, 0xB75B_F862),
        ] {
            let mut d = Kvh1750Decoder::new(Kvh1750Config { axis, ..config() });
            let mut out = Vec::new();
            d.feed(&vector(), &mut out);
            let want = f64::from(f32::from_bits(bits)) * RateUnit::Radps.to_dph_factor();
            assert_eq!(
                out,
                vec![Decoded::Reading(Reading {
                    rate_dph: want,
                    valid: true,
                    frames_advanced: Some(1),
                    temperature_c: Some(40.0),
                    device_time_s: None,
                })]
            );
        }
    }

    #[test]
    fn bad_crc_is_dropped_and_the_next_frame_found() {
        let mut bad = vector();
        bad[10] ^= 0x01;
        let mut bytes = bad.clone();
        bytes.extend_from_slice(&vector());
        let mut d = Kvh1750Decoder::new(config());
        let mut out = Vec::new();
        for chunk in bytes.chunks(7) {
            d.feed(chunk, &mut out);
        }
        assert_eq!(
            out.iter().filter(|e| matches!(e, Decoded::BadCrc)).count(),
            1
        );
        assert_eq!(
            out.iter()
                .filter(|e| matches!(e, Decoded::Reading(_)))
                .count(),
            1
        );
        assert_eq!(d.counters().bad_crc, 1);
    }

    #[test]
    fn bit_frames_are_skipped_and_sequence_jumps_counted() {
        let mut f = Frame::decode(&vector()).unwrap();
        let mut bytes = Vec::new();
        f.sequence = 126;
        bytes.extend_from_slice(&f.encode());
        bytes.extend_from_slice(&[0xFE, 0x81, 0x00, 0xAA, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]);
        f.sequence = 127;
        bytes.extend_from_slice(&f.encode());
        bytes.extend_from_slice(&[0xFE, 0x81, 0x00, 0xAB, 0, 0, 0]);
        f.sequence = 3; // 0, 1, 2 lost across the wrap
        bytes.extend_from_slice(&f.encode());
        let mut d = Kvh1750Decoder::new(config());
        let mut out = Vec::new();
        d.feed(&bytes, &mut out);
        let advanced: Vec<u32> = out
            .iter()
            .filter_map(|e| match e {
                Decoded::Reading(r) => r.frames_advanced,
                _ => None,
            })
            .collect();
        assert_eq!(advanced, vec![1, 1, 4]);
        assert!(out.contains(&Decoded::LostFrames(3)));
        let c = d.counters();
        assert_eq!((c.built_in_test, c.lost, c.readings), (2, 3, 3));
    }

    #[test]
    fn invalid_status_marks_the_reading_bad() {
        let mut f = Frame::decode(&vector()).unwrap();
        f.status = 0b011; // z invalid
        let mut d = Kvh1750Decoder::new(config());
        let mut out = Vec::new();
        d.feed(&f.encode(), &mut out);
        assert!(matches!(
            out[0],
            Decoded::Reading(Reading { valid: false, .. })
        ));
        let mut d = Kvh1750Decoder::new(Kvh1750Config {
            axis: GyroAxis::X,
            ..config()
        });
        out.clear();
        d.feed(&f.encode(), &mut out);
        assert!(matches!(
            out[0],
            Decoded::Reading(Reading { valid: true, .. })
        ));
    }

    #[test]
    fn delta_mode_divides_by_the_interval() {
        let f = Frame {
            gyro: [0.0, 0.0, 1e-6],
            accel: [0.0; 3],
            status: 7,
            sequence: 0,
            temperature_c: 25,
        };
        let mut d = Kvh1750Decoder::new(Kvh1750Config {
            mode: OutputMode::Delta,
            unit: RateUnit::Dps,
            interval_s: 0.01,
            ..config()
        });
        let mut out = Vec::new();
        d.feed(&f.encode(), &mut out);
        let Decoded::Reading(r) = &out[0] else {
            panic!()
        };
        // 1e-6 ° per 10 ms = 1e-4 °/s = 0.36 °/h.
        let want = f64::from(1e-6_f32) / 0.01 * 3600.0;
        assert!((r.rate_dph - want).abs() < 1e-12, "{}", r.rate_dph);
    }
}
