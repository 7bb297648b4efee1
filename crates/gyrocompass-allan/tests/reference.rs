//! Reference tests against numbers nobody here computed: the NBS14 test suite (NIST SP 1065
//! Table 31, Riley's 1995 test suite) and Stable32's result tables for PHASE.DAT and a real
//! Cs5071A caesium-clock record (`../shared/allan-vectors`, README there).
//!
//! The Cs5071A tables (556 990 points, hundreds of taus; ~30 s in a debug build) run when
//! the build is a release build (see `slow_tests`).

use std::io::Read;
use std::path::PathBuf;

use gyrocompass_allan::{analysis, edf, Kind, Options, PhaseRecord, TauSet};

/// Stable32 prints 5 significant digits: half a unit in the 5th digit is ≤ 5e-5 relative, so
/// 1e-4 holds for every printed deviation (the README's tolerance).
const DEV_REL_TOL: f64 = 1e-4;
/// Confidence limits: Stable32's χ² quantiles and EDF approximations agree with ours to this
/// (the README's tolerance for limits computed with the table's alpha).
const CI_REL_TOL: f64 = 1e-3;
/// Published NBS14 values have 7 significant digits (SP 1065 Table 31).
const NBS_REL_TOL: f64 = 1e-6;

fn vectors() -> PathBuf {
    // GYROCOMPASS_ALLAN_VECTORS or GYROCOMPASS_SHARED/allan-vectors when set, else the
    // repository's vendored testdata/allan-vectors (a fresh clone needs no variable).
    std::env::var_os("GYROCOMPASS_ALLAN_VECTORS")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("GYROCOMPASS_SHARED").map(|d| PathBuf::from(d).join("allan-vectors"))
        })
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata/allan-vectors")
        })
}

fn read_values(rel: &str) -> Vec<f64> {
    let path = vectors().join(rel);
    let mut text = String::new();
    let file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if rel.ends_with(".gz") {
        flate2::read::GzDecoder::new(file)
            .read_to_string(&mut text)
            .unwrap();
    } else {
        std::io::BufReader::new(file)
            .read_to_string(&mut text)
            .unwrap();
    }
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| l.parse::<f64>().unwrap())
        .collect()
}

struct S32Row {
    m: usize,
    n_terms: usize,
    alpha: i32,
    min: f64,
    sigma: f64,
    max: f64,
}

fn read_table(rel: &str) -> Vec<S32Row> {
    let bytes = std::fs::read(vectors().join(rel)).unwrap();
    String::from_utf8_lossy(&bytes)
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            S32Row {
                m: f[0].parse().unwrap(),
                n_terms: f[2].parse().unwrap(),
                alpha: f[3].parse().unwrap(),
                min: f[4].parse().unwrap(),
                sigma: f[5].parse().unwrap(),
                max: f[6].parse().unwrap(),
            }
        })
        .collect()
}

fn rel(got: f64, want: f64) -> f64 {
    ((got - want) / want).abs()
}

/// Checks one Stable32 table row by row; returns the number of rows checked.
fn check_table(record: &PhaseRecord, kind: Kind, table: &str) -> usize {
    check_table_alpha(record, kind, table, false)
}

/// As [`check_table`]; with `alpha_everywhere` the noise type is compared beyond N/m = 30 too.
fn check_table_alpha(
    record: &PhaseRecord,
    kind: Kind,
    table: &str,
    alpha_everywhere: bool,
) -> usize {
    let rows = read_table(table);
    let n = record.len();
    let options = Options {
        kind,
        taus: TauSet::Explicit(rows.iter().map(|r| r.m as f64 * record.tau0_s()).collect()),
        extra_confidence: None,
    };
    let ours = analysis::analyse(record, &options, &|_| {}).unwrap();
    assert_eq!(ours.len(), rows.len(), "{table}: row count");
    for (s32, row) in rows.iter().zip(&ours) {
        let at = format!("{table} m={}", s32.m);
        assert_eq!(row.m, s32.m, "{at}");
        assert_eq!(row.n_terms, s32.n_terms, "{at}: number of terms");
        assert!(
            rel(row.deviation, s32.sigma) < DEV_REL_TOL,
            "{at}: {} vs {}",
            row.deviation,
            s32.sigma
        );
        if s32.min > 0.0 {
            // Limits from the table's own alpha, so that they test the EDF, not the noise ID.
            let nu = edf::edf(kind, s32.alpha, s32.m, n);
            let (lo, hi) = edf::confidence_interval(row.deviation, nu, edf::ONE_SIGMA).unwrap();
            assert!(
                rel(lo, s32.min) < CI_REL_TOL,
                "{at}: low {lo} vs {}",
                s32.min
            );
            assert!(
                rel(hi, s32.max) < CI_REL_TOL,
                "{at}: high {hi} vs {}",
                s32.max
            );
        }
        // Stable32 identifies the noise with the lag-1 ACF where N/m >= 30; its TOTDEV tables
        // carry alpha = 0 throughout (no identification), so they are not compared.
        if kind != Kind::Totdev && (n / s32.m >= 30 || alpha_everywhere) {
            assert_eq!(row.noise_alpha, Some(s32.alpha), "{at}: noise alpha");
        }
    }
    rows.len()
}

fn phase_dat() -> PhaseRecord {
    PhaseRecord::from_phase(read_values("phasedat/PHASE.DAT"), 1.0).unwrap()
}

#[test]
fn phase_dat_tables_with_confidence_limits() {
    let rec = phase_dat();
    assert_eq!(rec.len(), 1001);
    for (kind, table) in [
        (Kind::Adev, "phasedat/phase_dat_adev_octave.txt"),
        (Kind::Oadev, "phasedat/phase_dat_oadev_octave.txt"),
        (Kind::Mdev, "phasedat/phase_dat_mdev_octave.txt"),
        (Kind::Tdev, "phasedat/phase_dat_tdev_octave.txt"),
        (Kind::Hdev, "phasedat/phase_dat_hdev_octave.txt"),
        (Kind::Ohdev, "phasedat/phase_dat_ohdev_octave.txt"),
        (Kind::Totdev, "phasedat/phase_dat_totdev_octave.txt"),
    ] {
        assert!(check_table(&rec, kind, table) >= 8);
    }
}

#[test]
fn phase_dat_all_tau_tables() {
    let rec = phase_dat();
    for (kind, table) in [
        (Kind::Adev, "phasedat/phase_dat_adev.txt"),
        (Kind::Oadev, "phasedat/phase_dat_oadev.txt"),
        (Kind::Mdev, "phasedat/phase_dat_mdev.txt"),
        (Kind::Tdev, "phasedat/phase_dat_tdev.txt"),
        (Kind::Hdev, "phasedat/phase_dat_hdev.txt"),
        (Kind::Ohdev, "phasedat/phase_dat_ohdev.txt"),
        (Kind::Totdev, "phasedat/phase_dat_totdev.txt"),
    ] {
        assert!(check_table(&rec, kind, table) > 100);
    }
}

/// Stable32's all-tau AF column is the `all` rule: density 71 for PHASE.DAT, and the tau set
/// ends where Stable32's does for each statistic.
#[test]
fn all_tau_rule_reproduces_stable32_factors() {
    let rec = phase_dat();
    for (kind, table) in [
        (Kind::Oadev, "phasedat/phase_dat_oadev.txt"),
        (Kind::Adev, "phasedat/phase_dat_adev.txt"),
        (Kind::Totdev, "phasedat/phase_dat_totdev.txt"),
    ] {
        let want: Vec<usize> = read_table(table).iter().map(|r| r.m).collect();
        let got = TauSet::All(71).factors(kind, rec.len(), 1.0).unwrap();
        assert_eq!(got, want, "{table}");
    }
}

fn nbs14_expected(dataset: &str) -> Vec<(Kind, f64, f64)> {
    let text = std::fs::read_to_string(vectors().join("nbs14/expected_nbs14.csv")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("dataset"))
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let kind: Kind = f[1].to_lowercase().parse().ok()?;
            (f[0] == dataset && f[5] == "none" && f[6] == "yes")
                .then(|| (kind, f[2].parse().unwrap(), f[3].parse().unwrap()))
        })
        .collect()
}

fn check_nbs14(rec: &PhaseRecord, dataset: &str) {
    let expected = nbs14_expected(dataset);
    assert!(expected.len() >= 14, "{dataset}: {} rows", expected.len());
    for (kind, tau_s, want) in expected {
        let m = tau_s as usize;
        let got = gyrocompass_allan::deviation(rec, kind, m)
            .unwrap()
            .deviation;
        assert!(
            rel(got, want) < NBS_REL_TOL,
            "{dataset} {kind:?} tau={tau_s}: {got} vs {want}"
        );
    }
}

#[test]
fn nbs14_1000_point_from_frequency() {
    let y = read_values("nbs14/nbs14_1000point_freq.txt");
    assert_eq!(y.len(), 1000);
    check_nbs14(&PhaseRecord::from_rate(y, 1.0).unwrap(), "nbs14_1000");
}

#[test]
fn nbs14_10_point_from_frequency() {
    let y = vec![
        892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0,
    ];
    check_nbs14(&PhaseRecord::from_rate(y, 1.0).unwrap(), "nbs14_10");
}

/// PHASE.DAT is the NBS14 1000-point set as phase: both paths give the same deviations.
#[test]
fn phase_and_frequency_inputs_agree() {
    let y = read_values("nbs14/nbs14_1000point_freq.txt");
    let from_rate = PhaseRecord::from_rate(y, 1.0).unwrap();
    let from_phase = phase_dat();
    for kind in Kind::ALL {
        for m in [1, 10, 100] {
            let a = gyrocompass_allan::deviation(&from_rate, kind, m)
                .unwrap()
                .deviation;
            let b = gyrocompass_allan::deviation(&from_phase, kind, m)
                .unwrap()
                .deviation;
            // PHASE.DAT is printed with 16 digits: 1e-9 covers its rounding.
            assert!(rel(a, b) < 1e-9, "{kind:?} m={m}: {a} vs {b}");
        }
    }
}

#[test]
fn cs5071a_decade_and_all_tau_tables() {
    if !slow_tests() {
        eprintln!("Cs5071A tables skipped: set GYROCOMPASS_SLOW_TESTS=1");
        return;
    }
    let rec = PhaseRecord::from_phase(read_values("Cs5071A/5071A_phase.txt.gz"), 1.0).unwrap();
    assert_eq!(rec.len(), 556_990);
    for kind in Kind::ALL {
        let name = kind.name();
        check_table_alpha(&rec, kind, &format!("Cs5071A/{name}_decade.txt"), true);
        // Beyond N/m = 30 the all-tau ADEV/HDEV tables flip between two B1 types from one tau to
        // the next (the ratio sits on a boundary); there only the decade rows are compared.
        let b1 = matches!(kind, Kind::Adev | Kind::Hdev);
        check_table_alpha(&rec, kind, &format!("Cs5071A/{name}_all.txt"), !b1);
    }
    let want: Vec<usize> = read_table("Cs5071A/oadev_all.txt")
        .iter()
        .map(|r| r.m)
        .collect();
    assert_eq!(
        TauSet::All(35)
            .factors(Kind::Oadev, rec.len(), 1.0)
            .unwrap(),
        want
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
