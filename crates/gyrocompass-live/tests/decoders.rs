//! Property tests of the decoders: arbitrary byte noise around valid frames and lines, split
//! at arbitrary points, never panics and yields exactly the embedded readings.

use gyrocompass_core::units::RateUnit;
use gyrocompass_live::gyro::ascii::AsciiDecoder;
use gyrocompass_live::gyro::dsp3000::Dsp3000Decoder;
use gyrocompass_live::gyro::kvh1750::{Frame, Kvh1750Config, Kvh1750Decoder};
use gyrocompass_live::gyro::{Decoded, Decoder};
use gyrocompass_live::uri::{GyroAxis, OutputMode};
use proptest::prelude::*;

fn feed_split(d: &mut dyn Decoder, bytes: &[u8], cuts: &[usize]) -> Vec<Decoded> {
    let mut out = Vec::new();
    let mut cuts: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    cuts.sort_unstable();
    let mut start = 0;
    for c in cuts {
        d.feed(&bytes[start..c], &mut out);
        start = c;
    }
    d.feed(&bytes[start..], &mut out);
    out
}

fn rates(out: &[Decoded]) -> Vec<f64> {
    out.iter()
        .filter_map(|e| match e {
            Decoded::Reading(r) => Some(r.rate_dph),
            _ => None,
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn kvh_frames_in_noise(
        noise in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..80), 1..8),
        values in proptest::collection::vec(-10.0f32..10.0, 0..7),
        cuts in proptest::collection::vec(any::<usize>(), 0..12),
    ) {
        let mut bytes = noise[0].clone();
        for (i, v) in values.iter().enumerate() {
            let f = Frame { gyro: [0.0, 0.0, *v], accel: [0.0; 3], status: 7, sequence: i as u8, temperature_c: 20 };
            bytes.extend_from_slice(&f.encode());
            if let Some(n) = noise.get(i + 1) {
                bytes.extend_from_slice(n);
            }
        }
        let mut d = Kvh1750Decoder::new(Kvh1750Config { axis: GyroAxis::Z, mode: OutputMode::Rate, unit: RateUnit::Dph, interval_s: 0.001 });
        let out = feed_split(&mut d, &bytes, &cuts);
        let want: Vec<f64> = values.iter().map(|v| f64::from(*v)).collect();
        prop_assert_eq!(rates(&out), want);
    }

    #[test]
    fn kvh_pure_noise_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..2000), cuts in proptest::collection::vec(any::<usize>(), 0..12)) {
        let mut d = Kvh1750Decoder::new(Kvh1750Config { axis: GyroAxis::X, mode: OutputMode::Delta, unit: RateUnit::Radps, interval_s: 0.001 });
        let _ = feed_split(&mut d, &bytes, &cuts);
    }

    #[test]
    fn dsp3000_lines_after_noise(
        noise in proptest::collection::vec(any::<u8>(), 0..200),
        values in proptest::collection::vec(-100.0f64..100.0, 0..10),
        cuts in proptest::collection::vec(any::<usize>(), 0..12),
    ) {
        // Noise then a newline (a line boundary is how a line format resynchronises).
        let mut bytes = noise.clone();
        bytes.extend_from_slice(b"\r\n");
        for v in &values {
            bytes.extend_from_slice(format!("  {v:.6}   1\r\n").as_bytes());
        }
        let mut d = Dsp3000Decoder::new(OutputMode::Rate, RateUnit::Dph, 0.01);
        let out = feed_split(&mut d, &bytes, &cuts);
        let got = rates(&out);
        // Noise may itself hold a parseable line; the embedded lines are the last ones.
        prop_assert!(got.len() >= values.len());
        let tail = &got[got.len() - values.len()..];
        for (g, v) in tail.iter().zip(&values) {
            prop_assert!((g - v).abs() <= 5e-7, "{} vs {}", g, v);
        }
    }

    #[test]
    fn ascii_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..2000), cuts in proptest::collection::vec(any::<usize>(), 0..12)) {
        let mut d = AsciiDecoder::new(RateUnit::Dps);
        let _ = feed_split(&mut d, &bytes, &cuts);
    }
}
