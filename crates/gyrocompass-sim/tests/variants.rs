//! The unlabelled, table-angle and single-file variants carry the same dwells: processing them
//! with the matching segmentation gives the labelled log's numbers.

mod common;

use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::preset;
use gyrocompass_sim::writer::{Columns, Layout};

/// Same rows, same arithmetic: the results agree to rounding.
const SAME_ROWS_TOL_DEG: f64 = 1e-9;

#[test]
fn table_readings_are_steady_at_the_position_in_dwells_and_move_between() {
    // (The pipeline does not yet wire table segmentation, so this checks the readings
    // themselves against the cyclogram.)
    let mut m = preset::cvg43_paper();
    m.campaign.power_ons = 1;
    m.campaign.cycles_per_power_on = 2;
    let c = Cyclogram::paper();
    let d = tempfile::tempdir().unwrap();
    let w = common::simulate(
        d.path(),
        &m,
        &c,
        9,
        Layout {
            columns: Columns {
                table_angles: true,
                ..Columns::default()
            },
            single_file: false,
        },
    );
    let text = std::fs::read_to_string(&w.logs[0]).unwrap();
    let mut moving = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (label, az, el): (&str, f64, f64) =
            (f[2], f[3].parse().unwrap(), f[4].parse().unwrap());
        if label.is_empty() {
            let at_rest = c.positions().iter().any(|p| {
                p.elevation_deg == el
                    && (p.theta_deg.rem_euclid(360.0) == az || p.elevation_deg.abs() == 90.0)
            });
            if !at_rest {
                moving += 1;
            }
            assert!(
                (0.0..360.0).contains(&az) && (-90.0..=90.0).contains(&el),
                "{line}"
            );
        } else {
            let p = &c.positions()[c.position_of(label).unwrap()];
            assert_eq!(el, p.elevation_deg, "{line}");
            assert_eq!(az, p.theta_deg.rem_euclid(360.0), "{line}");
        }
    }
    // Every move and re-homing shows readings between positions.
    assert!(moving > 0);
}

#[test]
fn single_file_run_column_makes_the_series() {
    let m = preset::cvg43_paper();
    let c = Cyclogram::paper();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let split = common::simulate(a.path(), &m, &c, 4, Layout::default());
    let single = common::simulate(
        b.path(),
        &m,
        &c,
        4,
        Layout {
            single_file: true,
            ..Layout::default()
        },
    );
    let rs = common::process(&split, &c, 50.429);
    let r1 = common::process(&single, &c, 50.429);
    assert_eq!(r1.series.len(), 2);
    for (x, y) in rs.series.iter().zip(&r1.series) {
        assert_eq!(x.cycles, y.cycles);
        let (ax, ay) = (x.azimuth_mean_deg.unwrap(), y.azimuth_mean_deg.unwrap());
        assert!((ax - ay).abs() < SAME_ROWS_TOL_DEG);
    }
}

/// The labelled and the table-angle or unlabelled log of the same seed are the same rows; the
/// segmenters may place a dwell's edges a row or two differently (table readings are steady
/// through the settling; inference finds edges from the rate), which moves a dwell value by a
/// fraction of the bias wander over those rows: well under 0.05° of azimuth for this preset.
const SEGMENTATION_EDGE_TOL_DEG: f64 = 0.05;

fn paper_layout(labels: bool, table_angles: bool) -> Layout {
    Layout {
        columns: Columns {
            labels,
            table_angles,
            ..Columns::default()
        },
        single_file: false,
    }
}

fn compare_segmentation(
    layout: Layout,
    segmentation: gyrocompass_pipeline::pipeline::SegmentationChoice,
    settle_s: f64,
) {
    use gyrocompass_core::reduction::Reduction;
    use gyrocompass_io::process::process_paths;
    use gyrocompass_pipeline::pipeline::SegmentationChoice;
    let mut m = preset::cvg43_paper();
    m.campaign.power_ons = 1;
    m.campaign.cycles_per_power_on = 4;
    let c = Cyclogram::paper();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let labelled = common::simulate(a.path(), &m, &c, 9, Layout::default());
    let other = common::simulate(b.path(), &m, &c, 9, layout);
    let lab = process_paths(
        &labelled.logs,
        &common::options(&c, 50.429, Reduction::Paper, SegmentationChoice::Label),
    )
    .unwrap();
    let mut options = common::options(&c, 50.429, Reduction::Paper, segmentation);
    options.dwell.settle_s = settle_s;
    let seg = process_paths(&other.logs, &options).unwrap();
    assert_eq!(seg.cycles.len(), lab.cycles.len());
    for (x, y) in lab.cycles.iter().zip(&seg.cycles) {
        assert_eq!(x.dwells.len(), y.dwells.len());
        let (ax, ay) = (x.azimuth_deg.unwrap(), y.azimuth_deg.unwrap());
        assert!((ax - ay).abs() < SEGMENTATION_EDGE_TOL_DEG, "{ax} vs {ay}");
    }
}

#[test]
fn table_angle_log_segments_like_the_labelled_one() {
    // The readings are steady through the settling too: cut it as a user would.
    let settle_s = preset::cvg43_paper().table.settle_s;
    compare_segmentation(
        paper_layout(false, true),
        gyrocompass_pipeline::pipeline::SegmentationChoice::Table,
        settle_s,
    );
}

#[test]
fn unlabelled_log_segments_like_the_labelled_one() {
    compare_segmentation(
        paper_layout(false, false),
        gyrocompass_pipeline::pipeline::SegmentationChoice::Inferred,
        0.0,
    );
}

#[test]
fn integer_counts_process_with_the_stated_scale() {
    use gyrocompass_core::reduction::Reduction;
    use gyrocompass_core::units::RateUnit;
    use gyrocompass_io::process::process_paths;
    use gyrocompass_pipeline::pipeline::SegmentationChoice;
    let mut m = preset::cvg43_paper();
    m.campaign.power_ons = 1;
    m.campaign.cycles_per_power_on = 2;
    // 1 count = 0.01 °/h: the same grid as the preset's quantization, so the two logs carry the
    // same numbers.
    m.output.counts_per_dph = 100.0;
    let c = Cyclogram::paper();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let counts = common::simulate(a.path(), &m, &c, 21, Layout::default());
    let text = std::fs::read_to_string(&counts.logs[0]).unwrap();
    assert!(text.contains("# rate_counts: 100 counts per deg/h"));
    assert!(text
        .lines()
        .any(|l| l == "time_s,rate_counts,position,temperature_c"));
    let first_row = text.lines().filter(|l| !l.starts_with('#')).nth(1).unwrap();
    assert!(
        first_row.split(',').nth(1).unwrap().parse::<i64>().is_ok(),
        "{first_row}"
    );
    m.output.counts_per_dph = 0.0;
    let dph = common::simulate(b.path(), &m, &c, 21, Layout::default());
    let mut options = common::options(&c, 50.429, Reduction::Paper, SegmentationChoice::Label);
    let plain = process_paths(&dph.logs, &options).unwrap();
    options.log.rate_column = Some("rate_counts".to_string());
    options.log.rate_unit = Some(RateUnit::Dph);
    options.log.rate_scale = 0.01;
    let scaled = process_paths(&counts.logs, &options).unwrap();
    for (x, y) in plain.cycles.iter().zip(&scaled.cycles) {
        // Counts × 0.01 and the quantized °/h are the same multiples of 0.01 up to one rounding.
        assert!((x.azimuth_deg.unwrap() - y.azimuth_deg.unwrap()).abs() < 1e-9);
    }
}
