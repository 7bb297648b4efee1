//! Inferred segmentation on synthetic, seeded logs: the paper's cyclogram at 1 Hz and 100 Hz,
//! a 250 °/h ripple, moves with a cross-coupling transient and ringing, 4-hour gaps between
//! cycles, a log that starts mid-cycle, and logs that must be refused.

use gyrocompass_pipeline::segment::inferred::{InferredOptions, InferredSegmenter};
use gyrocompass_pipeline::segment::{FoundDwell, SegmentationMode, Segmenter};
use gyrocompass_pipeline::source::Sample;
use gyrocompass_pipeline::{Cyclogram, InputErrorKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Earth rate, °/h (sidereal; docs/method.md §1).
const EARTH_RATE_DPH: f64 = 15.041067;

/// Largest error of a found boundary against the truth where moves show a transient, s: 1 s
/// bins (±1 bin), plus the 3 s of settling after a move that look like the dwell once the
/// ringing is smoothed away, plus up to 2 s by which the smoothed flank of a move pulls a
/// record's first or last dwell, whose other end is not seen (the same as `segment_sim.rs`).
const BOUNDARY_TOLERANCE_S: f64 = 6.0;

/// The same where moves show only the level's ramp (no coupling, no ringing), s: a ramp of a
/// few °/h smoothed over 20 s locates a move's ends less well; measured up to 6.5 s over the
/// seeds here, and the default 8 s trim must still keep every move sample out.
const LEVEL_ONLY_TOLERANCE_S: f64 = 7.5;

/// A dwell of the truth: step index in the sequence and its labelled time range.
#[derive(Debug, Clone, Copy)]
struct TrueDwell {
    step: usize,
    start_s: f64,
    end_s: f64,
}

/// How the synthetic log is made.
#[derive(Debug, Clone)]
struct Synth {
    seed: u64,
    rate_hz: f64,
    cycles: usize,
    /// Gap in time between cycles, s (0: back to back with `rehome_s` of unlabelled rows).
    cycle_gap_s: f64,
    rehome_s: f64,
    /// Dwell times per step, s (the cyclogram's unless the test wants a mismatch).
    dwell_s: Vec<f64>,
    /// Range of move times, s.
    move_s: (f64, f64),
    /// Settling after a move, s (unlabelled, the ringing).
    settle_s: f64,
    /// Peak of the cross-coupling seen during a move, °/h.
    coupling_dph: f64,
    /// Amplitude of the ringing after a move, °/h.
    ring_dph: f64,
    /// Standard deviation of the ripple (sum of sinusoids of 3, 4, 5, 6 s periods), °/h.
    ripple_std_dph: f64,
    /// White noise, °/h per sample at 1 Hz (scaled by √rate).
    white_dph: f64,
    /// Levels per position are flat (true) or the paper's (false).
    flat: bool,
    /// Drop the first this many seconds (start mid-cycle).
    skip_s: f64,
}

impl Synth {
    fn paper(seed: u64, rate_hz: f64) -> Self {
        Self {
            seed,
            rate_hz,
            cycles: 3,
            cycle_gap_s: 4.0 * 3600.0,
            rehome_s: 20.0,
            dwell_s: vec![120.0; 8],
            move_s: (5.0, 15.0),
            settle_s: 3.0,
            coupling_dph: 150.0,
            ring_dph: 100.0,
            ripple_std_dph: 250.0,
            white_dph: 1.0,
            flat: false,
            skip_s: 0.0,
        }
    }

    /// Level of a position, °/h: the paper's eq. 10 numbers (U0_h, k_h, U0_v, k_v at φ = 50.429°,
    /// A = 18.887°), with a slow bias drift.
    fn level_dph(&self, position: usize, t_s: f64) -> f64 {
        let drift = 0.2 * t_s / 3600.0;
        if self.flat {
            return -30.0 + drift;
        }
        let (lat, az) = (50.429_f64.to_radians(), 18.887_f64.to_radians());
        let h = 1.021 * EARTH_RATE_DPH * lat.cos();
        let v = 1.280 * EARTH_RATE_DPH * lat.sin();
        drift
            + match position {
                0..=3 => -38.15 + h * (az + (position as f64 * 90.0).to_radians()).cos(),
                4 => -37.87 + v,
                _ => -37.87 - v,
            }
    }

    /// The samples and the truth.
    fn generate(&self) -> (Vec<Sample>, Vec<TrueDwell>) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let positions = [0usize, 1, 2, 3, 0, 4, 5, 0];
        let amplitude = self.ripple_std_dph / 2.0_f64.sqrt(); // four sinusoids: var = 4·a²/2
        let periods = [3.0, 4.0, 5.0, 6.0];
        let phases: Vec<f64> = periods
            .iter()
            .map(|_| rng.random::<f64>() * std::f64::consts::TAU)
            .collect();
        // The timeline: (start, end, what) with what = dwell(step) / move(from, to, len) / idle.
        #[derive(Clone, Copy)]
        enum Seg {
            Dwell(usize),
            Move(usize, usize),
            Settle(usize),
            Gap,
        }
        let mut timeline: Vec<(f64, f64, Seg)> = Vec::new();
        let mut t = 0.0;
        let mut truth = Vec::new();
        for c in 0..self.cycles {
            if c > 0 {
                if self.cycle_gap_s > 0.0 {
                    timeline.push((t, t + self.cycle_gap_s, Seg::Gap));
                    t += self.cycle_gap_s;
                }
                timeline.push((t, t + self.rehome_s, Seg::Settle(0)));
                t += self.rehome_s;
            } else {
                timeline.push((t, t + 10.0, Seg::Settle(0)));
                t += 10.0;
            }
            for (k, &d) in self.dwell_s.iter().enumerate() {
                if k > 0 {
                    let m = self.move_s.0 + (self.move_s.1 - self.move_s.0) * rng.random::<f64>();
                    timeline.push((t, t + m, Seg::Move(positions[k - 1], positions[k])));
                    t += m;
                    timeline.push((t, t + self.settle_s, Seg::Settle(positions[k])));
                    t += self.settle_s;
                }
                timeline.push((t, t + d, Seg::Dwell(k)));
                truth.push(TrueDwell {
                    step: k,
                    start_s: t,
                    end_s: t + d,
                });
                t += d;
            }
        }
        let dt = 1.0 / self.rate_hz;
        let white = self.white_dph * self.rate_hz.sqrt();
        let mut samples = Vec::new();
        let mut seg_i = 0;
        let mut i: u64 = 0;
        loop {
            let time = i as f64 * dt;
            i += 1;
            while seg_i < timeline.len() && time >= timeline[seg_i].1 {
                seg_i += 1;
            }
            if seg_i == timeline.len() {
                break;
            }
            let (s0, s1, seg) = timeline[seg_i];
            if time < self.skip_s {
                continue;
            }
            let base = match seg {
                Seg::Gap => continue,
                Seg::Dwell(k) => self.level_dph(positions[k], time),
                Seg::Settle(p) => {
                    let since = time - s0;
                    self.level_dph(p, time)
                        + self.ring_dph
                            * (-since / 1.0).exp()
                            * (std::f64::consts::TAU * 0.37 * since).sin()
                }
                Seg::Move(a, b) => {
                    // Trapezoidal turn: the coupling follows the table rate; the level sweeps.
                    let x = (time - s0) / (s1 - s0);
                    let profile = (x / 0.25).min(1.0).min((1.0 - x) / 0.25);
                    let la = self.level_dph(a, time);
                    let lb = self.level_dph(b, time);
                    la + (lb - la) * x + self.coupling_dph * profile
                }
            };
            let ripple: f64 = periods
                .iter()
                .zip(&phases)
                .map(|(p, ph)| amplitude * (std::f64::consts::TAU * time / p + ph).sin())
                .sum();
            let noise = white * gaussian(&mut rng);
            samples.push(Sample {
                line: samples.len() as u64 + 2,
                time_s: time,
                rate_dph: base + ripple + noise,
                position: None,
                table_azimuth_deg: None,
                table_elevation_deg: None,
                run: None,
                temperature_c: Some(21.0),
                tilt: None,
            });
        }
        truth.retain(|d| d.start_s >= self.skip_s);
        (samples, truth)
    }
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn segment(
    samples: &[Sample],
    options: InferredOptions,
) -> (
    Result<Vec<FoundDwell>, gyrocompass_pipeline::InputError>,
    usize,
) {
    let mut seg = InferredSegmenter::new(&Cyclogram::paper(), options, "synth.csv").unwrap();
    let mut out = Vec::new();
    let mut most_held = 0;
    for s in samples {
        if let Err(e) = seg.push(s, &mut out) {
            return (Err(e), most_held);
        }
        most_held = most_held.max(seg.held_samples());
    }
    (seg.finish(&mut out).map(|()| out), most_held)
}

/// The trims a dwell's note reports at its start and end, s.
fn trims_s(d: &FoundDwell) -> (f64, f64) {
    let number = |key: &str| -> f64 {
        let at = d.note().find(key).expect("note names the trims") + key.len();
        d.note()[at..]
            .split(' ')
            .next()
            .and_then(|v| v.parse().ok())
            .expect("trim is a number")
    };
    (number("trimmed "), number("s at the start, "))
}

/// Checks every found dwell against the truth; returns the largest boundary error, s.
fn check(found: &[FoundDwell], truth: &[TrueDwell], rate_hz: f64) -> f64 {
    let positions = [0usize, 1, 2, 3, 0, 4, 5, 0];
    assert_eq!(
        found.len(),
        truth.len(),
        "one dwell per true dwell: {:#?}",
        found.iter().map(|d| d.note()).collect::<Vec<_>>()
    );
    let mut worst: f64 = 0.0;
    for (f, t) in found.iter().zip(truth) {
        assert_eq!(f.mode, SegmentationMode::Inferred);
        assert_eq!(f.dwell.position, positions[t.step], "{}", f.note());
        assert!(
            f.note().contains(&format!("step {}/8", t.step + 1)),
            "{}",
            f.note()
        );
        let first = f.dwell.times_s[0];
        let last = *f.dwell.times_s.last().unwrap();
        // No move or settling sample may enter a dwell.
        assert!(
            first >= t.start_s && last < t.end_s,
            "dwell {first}..{last} outside truth {}..{}: {}",
            t.start_s,
            t.end_s,
            f.note()
        );
        let (trim_start, trim_end) = trims_s(f);
        let start_err = first - trim_start - t.start_s;
        let end_err = last + 1.0 / rate_hz + trim_end - t.end_s;
        if std::env::var_os("SEGMENT_DEBUG").is_some() {
            eprintln!("{start_err:+.2} {end_err:+.2} {}", f.note());
        }
        worst = worst.max(start_err.abs()).max(end_err.abs());
    }
    worst
}

#[test]
fn paper_cyclogram_at_1_hz_with_gaps_between_cycles() {
    let synth = Synth::paper(1, 1.0);
    let (samples, truth) = synth.generate();
    let (found, held) = segment(&samples, InferredOptions::default());
    let found = found.unwrap();
    let worst = check(&found, &truth, 1.0);
    assert!(
        worst <= BOUNDARY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    // One cycle (960 s of dwells + moves) at 1 Hz, never the whole log.
    assert!(held <= 1300, "held {held} samples");
    eprintln!(
        "1 Hz worst boundary error {worst:.2} s; {}",
        found[1].note()
    );
}

#[test]
fn paper_cyclogram_at_100_hz() {
    let mut synth = Synth::paper(2, 100.0);
    synth.cycles = 2;
    let (samples, truth) = synth.generate();
    let (found, held) = segment(&samples, InferredOptions::default());
    let worst = check(&found.unwrap(), &truth, 100.0);
    assert!(
        worst <= BOUNDARY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    assert!(held <= 130_000, "held {held} samples");
    eprintln!("100 Hz worst boundary error {worst:.2} s");
}

#[test]
fn back_to_back_cycles_and_a_log_that_starts_mid_cycle() {
    let mut synth = Synth::paper(3, 1.0);
    synth.cycle_gap_s = 0.0;
    synth.cycles = 4;
    synth.skip_s = 333.0; // inside the third dwell (U3)
    let (samples, truth) = synth.generate();
    let (found, _) = segment(&samples, InferredOptions::default());
    let found = found.unwrap();
    // The partly logged U3 is found too (from the log start); the truth list starts at U4.
    let (partial, rest) = found.split_first().unwrap();
    assert_eq!(partial.dwell.position, 2, "{}", partial.note());
    let worst = check(rest, &truth, 1.0);
    assert!(
        worst <= BOUNDARY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    eprintln!("mid-cycle start worst boundary error {worst:.2} s");
}

#[test]
fn levels_alone_without_transients_suffice() {
    let mut synth = Synth::paper(4, 1.0);
    synth.coupling_dph = 0.0;
    synth.ring_dph = 0.0;
    let (samples, truth) = synth.generate();
    let (found, _) = segment(&samples, InferredOptions::default());
    let worst = check(&found.unwrap(), &truth, 1.0);
    assert!(
        worst <= LEVEL_ONLY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    eprintln!("level-only worst boundary error {worst:.2} s");
}

#[test]
fn random_timing_is_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut synth = Synth::paper(5, 1.0);
    synth.dwell_s = (0..8).map(|_| 60.0 + 140.0 * rng.random::<f64>()).collect();
    let (samples, _) = synth.generate();
    let err = segment(&samples, InferredOptions::default()).0.unwrap_err();
    assert!(
        matches!(err.kind(), InputErrorKind::Segmentation(_)),
        "{err}"
    );
    assert!(err.to_string().starts_with("synth.csv:"), "{err}");
    eprintln!("{err}");
}

#[test]
fn a_log_without_boundaries_is_refused() {
    let mut synth = Synth::paper(6, 1.0);
    synth.flat = true;
    synth.coupling_dph = 0.0;
    synth.ring_dph = 0.0;
    let (samples, _) = synth.generate();
    let err = segment(&samples, InferredOptions::default()).0.unwrap_err();
    assert!(
        err.to_string().contains("no detectable boundary")
            || err.to_string().contains("no boundary"),
        "{err}"
    );
}

/// The first sample time of every found dwell.
fn starts(found: &[FoundDwell]) -> Vec<f64> {
    found.iter().map(|d| d.dwell.times_s[0]).collect()
}

proptest::proptest! {
    // Integration tests have no lib.rs beside them for proptest's default persistence: name
    // the regression file (relative to the crate, where `cargo test` runs).
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 8,
        failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::Direct(
            "proptest-regressions/segment_inferred.txt",
        ))),
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// The segmentation does not depend on the gyro's bias or scale: U → a·U + b (a > 0) moves
    /// no boundary (every score and test is a ratio of rate differences).
    #[test]
    fn bias_and_scale_do_not_move_boundaries(
        seed in 10u64..1000,
        bias_dph in -500.0f64..500.0,
        scale in 0.5f64..4.0,
    ) {
        let mut synth = Synth::paper(seed, 1.0);
        synth.cycles = 1;
        let (samples, _) = synth.generate();
        let reference = segment(&samples, InferredOptions::default()).0.unwrap();
        let changed: Vec<Sample> = samples
            .iter()
            .map(|s| Sample { rate_dph: scale * s.rate_dph + bias_dph, ..*s })
            .collect();
        let found = segment(&changed, InferredOptions::default()).0.unwrap();
        proptest::prop_assert_eq!(starts(&found), starts(&reference));
    }
}

/// 1 kHz, two cycles 4 h apart (2.2 million rows): slow in a debug build, so behind
/// `slow_tests` (release builds) like the other long tests of the workspace.
#[test]
fn paper_cyclogram_at_1_khz() {
    if !slow_tests() {
        return;
    }
    let mut synth = Synth::paper(9, 1000.0);
    synth.cycles = 2;
    let (samples, truth) = synth.generate();
    let started = std::time::Instant::now();
    let (found, held) = segment(&samples, InferredOptions::default());
    let elapsed_s = started.elapsed().as_secs_f64();
    let worst = check(&found.unwrap(), &truth, 1000.0);
    assert!(
        worst <= BOUNDARY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    // One cycle of samples at most (1160 s of template at 1 kHz).
    assert!(held <= 1_300_000, "held {held} samples");
    eprintln!(
        "1 kHz worst boundary error {worst:.2} s; {:.1e} rows/s; held at most {held} samples",
        samples.len() as f64 / elapsed_s
    );
}

/// The long checks run in release builds (the README's `cargo test --workspace --release`) and
/// in debug builds only with `GYROCOMPASS_SLOW_TESTS=1`; `GYROCOMPASS_QUICK_TESTS=1` skips them.
fn slow_tests() -> bool {
    if std::env::var_os("GYROCOMPASS_QUICK_TESTS").is_some() {
        return false;
    }
    !cfg!(debug_assertions) || std::env::var_os("GYROCOMPASS_SLOW_TESTS").is_some()
}

/// The case proptest found (seed 954, no bias, scale 3.2026): a 1 °/h step inside U1 at 5.8σ
/// passed an absolute 3 °/h threshold at scale 1 and not at scale 3.2, so the log was refused.
#[test]
fn scale_of_seed_954_moves_no_boundary() {
    let mut synth = Synth::paper(954, 1.0);
    synth.cycles = 1;
    let (samples, _) = synth.generate();
    let reference = segment(&samples, InferredOptions::default()).0.unwrap();
    let changed: Vec<Sample> = samples
        .iter()
        .map(|s| Sample {
            rate_dph: 3.2026 * s.rate_dph,
            ..*s
        })
        .collect();
    let found = segment(&changed, InferredOptions::default()).0.unwrap();
    assert_eq!(starts(&found), starts(&reference));
}
