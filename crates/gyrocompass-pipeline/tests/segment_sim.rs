//! Inferred segmentation on the simulator's unlabelled logs (`gyrocompass-sim`, preset
//! `cvg43-paper`: a 253 °/h square ripple of 2 s, 0.2° misalignment that makes azimuth turns
//! visible, 30 °/h ringing at 4 Hz, re-homing at every cycle start, 4 h between runs of two
//! cycles, two power-ons 300 h apart). The simulator's labels are the truth; the segmenter never
//! sees them.

use gyrocompass_pipeline::segment::inferred::{InferredOptions, InferredSegmenter};
use gyrocompass_pipeline::segment::{FoundDwell, Segmenter};
use gyrocompass_pipeline::{Cyclogram, InputError};
use gyrocompass_sim::engine::simulate;
use gyrocompass_sim::preset;

mod common;
use common::{Collect, Keep};

/// Largest error of a found boundary against the simulator's labels, s: 1 s bins (±1 bin) plus
/// the 3 s of settling after every move (unlabelled in the truth, but static and so invisible
/// once the ringing has been smoothed away) plus up to 2 s by which the smoothed flank of a move
/// pulls a record's first or last dwell, whose other end is not seen (measured 6 s at most over
/// these seeds; the segmenter trims such dwells by half the smoothing length more).
const BOUNDARY_TOLERANCE_S: f64 = 6.0;

fn run(rate_hz: f64, power_ons: u32, cycles: u32, seed: u64) -> (Vec<FoundDwell>, Collect) {
    let (found, sink) = run_preset(
        "cvg43-paper",
        rate_hz,
        power_ons,
        cycles,
        seed,
        InferredOptions::default(),
    );
    (found.unwrap(), sink)
}

fn run_preset(
    name: &str,
    rate_hz: f64,
    power_ons: u32,
    cycles: u32,
    seed: u64,
    options: InferredOptions,
) -> (Result<Vec<FoundDwell>, InputError>, Collect) {
    let mut model = preset::by_name(name).unwrap();
    model.output.rate_hz = rate_hz;
    model.output.internal_rate_hz = model.output.internal_rate_hz.max(rate_hz);
    model.campaign.power_ons = power_ons;
    model.campaign.cycles_per_power_on = cycles;
    let cyclogram = Cyclogram::paper();
    let mut sink = Collect::keeping(Keep::Run);
    simulate(&model, &cyclogram, seed, &mut sink).unwrap();
    let mut seg = InferredSegmenter::new(&cyclogram, options, "sim.csv").unwrap();
    let mut out = Vec::new();
    let result = sink
        .samples
        .iter()
        .try_for_each(|s| seg.push(s, &mut out))
        .and_then(|()| seg.finish(&mut out))
        .map(|()| out);
    (result, sink)
}

/// Every true dwell is found once, at its position, with no sample outside it; returns the
/// largest boundary error, s.
fn check(found: &[FoundDwell], sink: &Collect) -> f64 {
    let cyclogram = Cyclogram::paper();
    assert_eq!(
        found.len(),
        sink.truth.len(),
        "one dwell per labelled dwell"
    );
    let mut worst: f64 = 0.0;
    for (f, t) in found.iter().zip(&sink.truth) {
        assert_eq!(
            cyclogram.labels()[f.dwell.position],
            t.label,
            "{}",
            f.note()
        );
        let first = f.dwell.times_s[0];
        let last = *f.dwell.times_s.last().unwrap();
        assert!(
            first >= t.start_s && last <= t.end_s,
            "{first}..{last} outside {t:?}: {}",
            f.note()
        );
        let number = |key: &str| -> f64 {
            let at = f.note().find(key).unwrap() + key.len();
            f.note()[at..].split(' ').next().unwrap().parse().unwrap()
        };
        let (trim_start, trim_end) = (number("trimmed "), number("s at the start, "));
        if std::env::var_os("SEGMENT_DEBUG").is_some() {
            eprintln!(
                "{:+.2} {:+.2} {}",
                first - trim_start - t.start_s,
                last + trim_end - t.end_s,
                f.note()
            );
        }
        worst = worst
            .max((first - trim_start - t.start_s).abs())
            .max((last + trim_end - t.end_s).abs());
    }
    worst
}

#[test]
fn simulated_paper_campaign_at_1_hz() {
    let (found, sink) = run(1.0, 2, 4, 7);
    let worst = check(&found, &sink);
    assert!(
        worst <= BOUNDARY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    eprintln!(
        "sim 1 Hz: {} dwells, worst boundary error {worst:.2} s",
        found.len()
    );
}

#[test]
fn simulated_paper_cycles_at_100_hz() {
    let (found, sink) = run(100.0, 1, 2, 8);
    let worst = check(&found, &sink);
    assert!(
        worst <= BOUNDARY_TOLERANCE_S,
        "worst boundary error {worst} s"
    );
    eprintln!(
        "sim 100 Hz: {} dwells, worst boundary error {worst:.2} s",
        found.len()
    );
}

/// Goal of the mean fraction of a true dwell's samples that its found dwell keeps (Issue 10).
const MEAN_COVERAGE: f64 = 0.95;

/// Goal of the smallest fraction of a true dwell's samples that its found dwell keeps (Issue
/// 10). The measured figures are exact counts of samples at fixed seeds, so the goal itself is
/// the tolerance: 90 % of a 120 s dwell at 1 Hz is 108 samples, and `tactical-cvg` keeps exactly
/// that many of its worst dwell.
const MIN_COVERAGE: f64 = 0.90;

/// `mems` misses the goal (see `docs/segmentation.md`): its elevation moves show level changes
/// of 2–8σ only, so U5 between two of them is placed by timing alone (49 % kept) and seed 11 is
/// refused (two dwells in a row without a boundary of 5σ). Its mean is pinned at the measured
/// value less a point, so that a change that loses coverage there is seen.
const MEMS_MEAN_COVERAGE: f64 = 0.86;

/// Mean and smallest fraction of each labelled dwell's samples kept by the found dwell, and the
/// number of found samples outside the labelled dwell (moves, settling).
fn coverage(found: &[FoundDwell], sink: &Collect) -> (f64, f64, usize) {
    assert_eq!(
        found.len(),
        sink.truth.len(),
        "one dwell per labelled dwell"
    );
    let (mut sum, mut min, mut foreign) = (0.0, f64::INFINITY, 0);
    for (f, t) in found.iter().zip(&sink.truth) {
        let inside = |time: f64| time >= t.start_s && time <= t.end_s;
        let true_count = sink.samples.iter().filter(|s| inside(s.time_s)).count();
        let kept = f.dwell.times_s.iter().filter(|&&x| inside(x)).count();
        foreign += f.dwell.times_s.len() - kept;
        let fraction = kept as f64 / true_count as f64;
        if std::env::var_os("SEGMENT_DEBUG").is_some() {
            let first = f.dwell.times_s.first().copied().unwrap_or(f64::NAN);
            let last = f.dwell.times_s.last().copied().unwrap_or(f64::NAN);
            eprintln!(
                "{} {fraction:.3} start {:+.1} end {:+.1} {}",
                t.label,
                first - t.start_s,
                t.end_s - last,
                f.note()
            );
        }
        sum += fraction;
        min = min.min(fraction);
    }
    (sum / found.len() as f64, min, foreign)
}

/// Every preset, two seeds, two power-ons of three cycles at 1 Hz, measured against the labels,
/// with the default placement (from the located moves) and, for comparison, the template fit's
/// placement with its fixed trims (`locate_moves: false`, the default before). Neither keeps a
/// move or settling sample in any dwell; the default meets Issue 10's goal (mean ≥
/// [`MEAN_COVERAGE`], every dwell ≥ [`MIN_COVERAGE`]) on every preset but `mems`. The figures
/// are in `docs/segmentation.md` (`SEGMENT_DEBUG=1` prints every dwell).
#[test]
fn coverage_of_the_true_dwells_on_every_preset() {
    for name in preset::NAMES {
        for seed in [11, 12] {
            let located = InferredOptions::default();
            let template = InferredOptions {
                locate_moves: false,
                ..located
            };
            let (found_t, sink_t) = run_preset(name, 1.0, 2, 3, seed, template);
            let (found, sink) = run_preset(name, 1.0, 2, 3, seed, located);
            let (Ok(found), Ok(found_t)) = (found, found_t) else {
                assert_eq!((name, seed), ("mems", 11), "refused");
                eprintln!("{name:12} seed {seed}: refused");
                continue;
            };
            let (mean_t, min_t, foreign_t) = coverage(&found_t, &sink_t);
            let (mean, min, foreign) = coverage(&found, &sink);
            eprintln!(
                "{name:12} seed {seed}: {} dwells; template fit: mean {:.1} %, min {:.1} %, foreign {foreign_t}; located (default): mean {:.1} %, min {:.1} %, foreign {foreign}",
                found.len(),
                100.0 * mean_t,
                100.0 * min_t,
                100.0 * mean,
                100.0 * min,
            );
            assert_eq!(foreign_t, 0, "{name} seed {seed}: template fit");
            if name == "mems" {
                assert_eq!(foreign, 0, "{name} seed {seed}: move samples");
                assert!(mean >= MEMS_MEAN_COVERAGE, "{name} seed {seed}: {mean}");
            } else {
                assert_goal(name, seed, (mean, min, foreign));
            }
        }
    }
}

/// Issue 10's goal on one log: no move sample, mean ≥ [`MEAN_COVERAGE`], every dwell ≥
/// [`MIN_COVERAGE`].
fn assert_goal(name: &str, seed: u64, (mean, min, foreign): (f64, f64, usize)) {
    assert_eq!(foreign, 0, "{name} seed {seed}: move samples");
    assert!(mean >= MEAN_COVERAGE, "{name} seed {seed}: mean {mean}");
    assert!(min >= MIN_COVERAGE, "{name} seed {seed}: min {min}");
}

/// `cvg43-paper` at the seeds of the sweep where the goal was missed before the sharp-end
/// check and the cut-record rule of `locate_move` / `locate_dwell` (seed 6: a move sample in
/// U6, its next move located 2 s early; seeds 16 and 20: a record's last U1″ kept 84 % and
/// 88 %): the default placement now meets the goal there (`docs/segmentation.md`).
#[test]
fn coverage_goal_at_the_seeds_fixed_on_the_paper_preset() {
    for seed in [6, 16, 20] {
        let (found, sink) = run_preset("cvg43-paper", 1.0, 2, 3, seed, InferredOptions::default());
        let found = found.unwrap();
        let (mean, min, foreign) = coverage(&found, &sink);
        eprintln!(
            "cvg43-paper  seed {seed}: mean {:.1} %, min {:.1} %, move samples {foreign}",
            100.0 * mean,
            100.0 * min
        );
        assert_goal("cvg43-paper", seed, (mean, min, foreign));
    }
}

/// The seeds of [`coverage_sweep`]: `SEGMENT_SEEDS` as `A-B` (inclusive) or a comma-separated
/// list, 1–20 without it.
fn sweep_seeds() -> Vec<u64> {
    let Ok(text) = std::env::var("SEGMENT_SEEDS") else {
        return (1..=20).collect();
    };
    text.split(',')
        .flat_map(|part| {
            let part = part.trim();
            let (a, b) = part.split_once('-').unwrap_or((part, part));
            let parse = |s: &str| -> u64 {
                s.trim()
                    .parse()
                    .unwrap_or_else(|_| panic!("SEGMENT_SEEDS: not a seed or range: {part:?}"))
            };
            parse(a)..=parse(b)
        })
        .collect()
}

/// The coverage sweep of `docs/segmentation.md` over many seeds (1–20, or `SEGMENT_SEEDS`,
/// e.g. `SEGMENT_SEEDS=1-40` or `SEGMENT_SEEDS=6,17`), every preset, the default placement:
/// one line per preset and seed (mean, smallest dwell, move samples, or the refusal) and per
/// preset the number of seeds that meet Issue 10's goal; `SEGMENT_PRESETS=cvg43-paper,mems`
/// sweeps those presets only, and `SEGMENT_LEVEL_WINDOW_S=60` sets
/// [`InferredOptions::level_window_s`]. It measures and does not assert (the
/// pinned seeds are asserted by [`coverage_of_the_true_dwells_on_every_preset`]); run it with
/// `cargo test -p gyrocompass-pipeline --release --test segment_sim coverage_sweep --
/// --ignored --nocapture`.
#[test]
#[ignore = "a measurement over many seeds; run with --ignored"]
fn coverage_sweep() {
    let seeds = sweep_seeds();
    let mut options = InferredOptions::default();
    if let Ok(v) = std::env::var("SEGMENT_LEVEL_WINDOW_S") {
        options.level_window_s = v
            .parse()
            .unwrap_or_else(|_| panic!("SEGMENT_LEVEL_WINDOW_S: not a number: {v:?}"));
    }
    let presets = std::env::var("SEGMENT_PRESETS").ok();
    let chosen = |name: &str| {
        presets
            .as_ref()
            .is_none_or(|p| p.split(',').any(|p| p.trim() == name))
    };
    for name in preset::NAMES.iter().filter(|n| chosen(n)) {
        let mut met = 0;
        let mut segmented = 0;
        let (mut mean_lo, mut mean_hi, mut worst, mut move_samples) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, 0);
        for &seed in &seeds {
            let (found, sink) = run_preset(name, 1.0, 2, 3, seed, options);
            let found = match found {
                Ok(found) => found,
                Err(e) => {
                    eprintln!("sweep {name:12} seed {seed:3}: refused: {e}");
                    continue;
                }
            };
            let (mean, min, foreign) = coverage(&found, &sink);
            segmented += 1;
            let ok = foreign == 0 && mean >= MEAN_COVERAGE && min >= MIN_COVERAGE;
            met += usize::from(ok);
            (mean_lo, mean_hi) = (mean_lo.min(mean), mean_hi.max(mean));
            worst = worst.min(min);
            move_samples += foreign;
            eprintln!(
                "sweep {name:12} seed {seed:3}: mean {:5.1} %, min {:5.1} %, move samples {foreign}{}",
                100.0 * mean,
                100.0 * min,
                if ok { "" } else { "  (goal missed)" }
            );
        }
        eprintln!(
            "sweep {name:12} goal met at {met} of {} seeds ({segmented} segmented): mean {:.1}–{:.1} %, worst dwell {:.1} %, move samples {move_samples}",
            seeds.len(),
            100.0 * mean_lo,
            100.0 * mean_hi,
            100.0 * worst,
        );
    }
}
