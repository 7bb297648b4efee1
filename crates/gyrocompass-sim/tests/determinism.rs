//! Same seed, same bytes; independent streams: adding cycles or power-ons leaves earlier rows
//! alone.

mod common;

use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::preset;
use gyrocompass_sim::writer::{Columns, Layout};

fn read(path: &std::path::Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

/// The data rows of a log (no comments, no header).
fn rows(text: &str) -> Vec<&str> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .collect()
}

fn paper(cycles: u32, power_ons: u32) -> gyrocompass_sim::Model {
    let mut m = preset::cvg43_paper();
    m.campaign.cycles_per_power_on = cycles;
    m.campaign.power_ons = power_ons;
    m
}

#[test]
fn same_seed_gives_identical_files_and_another_seed_does_not() {
    let c = Cyclogram::paper();
    let (a, b, d) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let wa = common::simulate(a.path(), &paper(2, 2), &c, 11, Layout::default());
    let wb = common::simulate(b.path(), &paper(2, 2), &c, 11, Layout::default());
    let wd = common::simulate(d.path(), &paper(2, 2), &c, 12, Layout::default());
    for (x, y) in wa.logs.iter().zip(&wb.logs) {
        assert_eq!(read(x), read(y));
    }
    assert_eq!(read(&wa.truth_path), read(&wb.truth_path));
    assert_ne!(rows(&read(&wa.logs[0])), rows(&read(&wd.logs[0])));
}

#[test]
fn adding_cycles_keeps_the_earlier_rows() {
    let c = Cyclogram::paper();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let short = common::simulate(a.path(), &paper(3, 1), &c, 5, Layout::default());
    let long = common::simulate(b.path(), &paper(5, 1), &c, 5, Layout::default());
    let (s, l) = (read(&short.logs[0]), read(&long.logs[0]));
    let (s, l) = (rows(&s), rows(&l));
    assert!(l.len() > s.len());
    assert_eq!(&l[..s.len()], &s[..]);
    assert_eq!(
        &long.truth.dwells[..short.truth.dwells.len()],
        &short.truth.dwells[..]
    );
}

#[test]
fn adding_a_power_on_keeps_the_first() {
    let c = Cyclogram::paper();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let one = common::simulate(a.path(), &paper(2, 1), &c, 5, Layout::default());
    let two = common::simulate(b.path(), &paper(2, 2), &c, 5, Layout::default());
    assert_eq!(read(&one.logs[0]), read(&two.logs[0]));
    assert_eq!(two.logs.len(), 2);
}

#[test]
fn single_file_holds_every_power_on_with_a_run_column() {
    let c = Cyclogram::paper();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let split = common::simulate(a.path(), &paper(2, 2), &c, 5, Layout::default());
    let single = common::simulate(
        b.path(),
        &paper(2, 2),
        &c,
        5,
        Layout {
            single_file: true,
            ..Layout::default()
        },
    );
    assert_eq!(single.logs.len(), 1);
    let text = read(&single.logs[0]);
    let header = text.lines().find(|l| !l.starts_with('#')).unwrap();
    assert_eq!(header, "time_s,rate_dph,position,run,temperature_c");
    let parts: usize = split.logs.iter().map(|p| rows(&read(p)).len()).sum();
    assert_eq!(rows(&text).len(), parts);
    // The rows are the same as the split files' with the run number inserted.
    let first_split = read(&split.logs[0]);
    let first = rows(&first_split)[0];
    let (head, temp) = first.rsplit_once(',').unwrap();
    assert_eq!(rows(&text)[0], format!("{head},1,{temp}"));
    assert_eq!(single.truth.power_ons[1].files, ["campaign.csv"]);
}

#[test]
fn header_follows_the_log_contract_for_every_variant() {
    let c = Cyclogram::paper();
    let cases = [
        (Columns::default(), "time_s,rate_dph,position,temperature_c"),
        (
            Columns {
                labels: false,
                temperature: false,
                ..Columns::default()
            },
            "time_s,rate_dph",
        ),
        (
            Columns {
                table_angles: true,
                ..Columns::default()
            },
            "time_s,rate_dph,position,table_azimuth_deg,table_elevation_deg,temperature_c",
        ),
    ];
    for (columns, expected) in cases {
        let d = tempfile::tempdir().unwrap();
        let w = common::simulate(
            d.path(),
            &paper(1, 1),
            &c,
            5,
            Layout {
                columns,
                single_file: false,
            },
        );
        let text = read(&w.logs[0]);
        let header = text.lines().find(|l| !l.starts_with('#')).unwrap();
        assert_eq!(header, expected);
    }
}

#[test]
fn labels_are_empty_during_moves_and_settling_and_dwells_have_their_length() {
    let c = Cyclogram::paper();
    let d = tempfile::tempdir().unwrap();
    let w = common::simulate(d.path(), &paper(1, 1), &c, 5, Layout::default());
    let text = read(&w.logs[0]);
    let labels: Vec<&str> = rows(&text)
        .iter()
        .map(|r| r.split(',').nth(2).unwrap())
        .collect();
    // Maximal runs of the same non-empty label: the 8 steps, 120 rows each at 1 Hz.
    let mut runs: Vec<(&str, usize)> = Vec::new();
    for l in &labels {
        match runs.last_mut() {
            Some((last, n)) if last == l => *n += 1,
            _ => runs.push((l, 1)),
        }
    }
    let dwells: Vec<_> = runs.iter().filter(|(l, _)| !l.is_empty()).collect();
    let names: Vec<&str> = dwells.iter().map(|(l, _)| *l).collect();
    assert_eq!(names, ["U1", "U2", "U3", "U4", "U1", "U5", "U6", "U1"]);
    assert!(dwells.iter().all(|(_, n)| *n == 120));
    assert_eq!(labels[0], "", "the log starts with the re-homing move");
    // Truth: dwells are where the labels are.
    let truth = &w.truth.dwells;
    assert_eq!(truth.len(), 8);
    assert!(truth
        .iter()
        .all(|t| t.n == 120 && t.end_s - t.start_s == 119.0));
}

/// Keeps every row's rate bits, label and time; says whether it reads the moves' rates.
struct Rates {
    reads_moves: bool,
    rows: Vec<(u64, u64, Option<String>)>,
}

impl gyrocompass_sim::Sink for Rates {
    fn begin_power_on(&mut self, _: u32) -> Result<(), gyrocompass_sim::SimError> {
        Ok(())
    }
    fn row(&mut self, row: &gyrocompass_sim::Row<'_>) -> Result<(), gyrocompass_sim::SimError> {
        let label = row.label.map(str::to_string);
        self.rows
            .push((row.time_s.to_bits(), row.rate_dph.to_bits(), label));
        Ok(())
    }
    fn end_power_on(&mut self) -> Result<(), gyrocompass_sim::SimError> {
        Ok(())
    }
    fn reads_move_rates(&self) -> bool {
        self.reads_moves
    }
}

#[test]
fn a_sink_that_skips_the_moves_rates_gets_every_other_row_unchanged() {
    let c = Cyclogram::paper();
    let run = |reads_moves| {
        let mut sink = Rates {
            reads_moves,
            rows: Vec::new(),
        };
        gyrocompass_sim::simulate(&paper(2, 2), &c, 5, &mut sink).unwrap();
        sink.rows
    };
    let (all, dwells_only) = (run(true), run(false));
    assert_eq!(all.len(), dwells_only.len());
    let labelled = all.iter().filter(|r| r.2.is_some()).count();
    assert_eq!(labelled, 2 * 2 * 8 * 120, "8 dwells of 120 rows a cycle");
    // Every labelled row is the same; of the unlabelled ones only the moves' (not settling)
    // rows change.
    let mut changed = 0;
    for (x, y) in all.iter().zip(&dwells_only) {
        assert_eq!(x.0, y.0);
        assert_eq!(x.2, y.2);
        if x.2.is_some() {
            assert_eq!(x.1, y.1, "dwell row at {}", f64::from_bits(x.0));
        } else if x.1 != y.1 {
            changed += 1;
        }
    }
    assert!(changed > 2 * 2 * 8 * 5, "{changed} move rows changed");
}
