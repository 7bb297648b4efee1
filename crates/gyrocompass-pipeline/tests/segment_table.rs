//! Table segmentation on the simulator's indexer readings (`gyrocompass-sim`, preset
//! `cvg43-paper`, whose re-homing at each cycle start adds a full turn). The simulator's labels
//! are the truth; the segmenter sees only the angles.

use gyrocompass_pipeline::segment::table::{TableOptions, TableSegmenter};
use gyrocompass_pipeline::segment::{FoundDwell, SegmentationMode, Segmenter};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::engine::simulate;
use gyrocompass_sim::preset;

mod common;
use common::{Collect, Keep};

/// Rows a found dwell may have before its labelled start, s: the simulator leaves the 3 s of
/// settling after a move unlabelled while the table is already at rest there, and the table
/// segmenter counts rest as dwell (the settling cut is `--settle`'s job).
const SETTLE_S: f64 = 3.0;

/// Rows a found dwell may have after its labelled end, s: the trapezoidal start of the next move
/// stays within `steady_deg` = 0.05° of rest for √(2 · 0.05° / a) ≈ 0.14 s with the preset's
/// acceleration (a 90° move in 10 s, a quarter of it accelerating: a ≈ 4.8 °/s²).
const MOVE_START_S: f64 = 0.2;

fn simulated(rate_hz: f64, cycles: u32, cyclogram: &Cyclogram, drop_elevation: bool) -> Collect {
    let mut model = preset::cvg43_paper();
    model.output.rate_hz = rate_hz;
    model.output.internal_rate_hz = model.output.internal_rate_hz.max(rate_hz);
    model.campaign.power_ons = 1;
    model.campaign.cycles_per_power_on = cycles;
    let mut sink = Collect::keeping(if drop_elevation {
        Keep::TableAzimuth
    } else {
        Keep::TableAngles
    });
    simulate(&model, cyclogram, 11, &mut sink).unwrap();
    sink
}

fn segment(sink: &Collect, cyclogram: &Cyclogram) -> Vec<FoundDwell> {
    let mut seg = TableSegmenter::new(cyclogram, TableOptions::default(), "sim.csv").unwrap();
    let mut out = Vec::new();
    for s in &sink.samples {
        seg.push(s, &mut out).unwrap();
    }
    seg.finish(&mut out).unwrap();
    out
}

/// One found dwell per labelled dwell, at its position, covering it, starting at most the
/// settling time (plus one steadiness window) before it.
fn check(found: &[FoundDwell], sink: &Collect, cyclogram: &Cyclogram) {
    let got: Vec<_> = found
        .iter()
        .map(|f| {
            (
                cyclogram.labels()[f.dwell.position].clone(),
                f.dwell.times_s[0],
                *f.dwell.times_s.last().unwrap(),
            )
        })
        .collect();
    assert_eq!(found.len(), sink.truth.len(), "{got:?} vs {:?}", sink.truth);
    let window_s = TableOptions::default().steady_window_s;
    for (f, t) in found.iter().zip(&sink.truth) {
        assert_eq!(f.mode, SegmentationMode::Table);
        assert_eq!(cyclogram.labels()[f.dwell.position], t.label);
        let first = f.dwell.times_s[0];
        let last = *f.dwell.times_s.last().unwrap();
        assert!(
            first <= t.start_s && last >= t.end_s,
            "{first}..{last} vs {t:?}"
        );
        assert!(t.start_s - first <= SETTLE_S + window_s, "{first} vs {t:?}");
        assert!(last - t.end_s <= MOVE_START_S, "{last} vs {t:?}");
    }
}

#[test]
fn simulated_readings_at_1_hz_give_the_labelled_dwells() {
    let cyclogram = Cyclogram::paper();
    let sink = simulated(1.0, 4, &cyclogram, false);
    check(&segment(&sink, &cyclogram), &sink, &cyclogram);
}

#[test]
fn simulated_readings_at_100_hz_give_the_labelled_dwells() {
    let cyclogram = Cyclogram::paper();
    let sink = simulated(100.0, 1, &cyclogram, false);
    check(&segment(&sink, &cyclogram), &sink, &cyclogram);
}

#[test]
fn a_missing_elevation_column_means_horizontal() {
    let cyclogram = Cyclogram::from_toml_str(
        "dwell_s = 60\nsequence = [\"N\", \"E\", \"S\", \"W\"]\n[positions]\nN = {}\nE = { theta_deg = 90 }\nS = { theta_deg = 180 }\nW = { theta_deg = 270 }\n",
        "four.toml",
    )
    .unwrap();
    let sink = simulated(1.0, 2, &cyclogram, true);
    check(&segment(&sink, &cyclogram), &sink, &cyclogram);
}
