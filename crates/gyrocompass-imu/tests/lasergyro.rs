//! Validation on real data nobody in this project produced: the PSINS ring-laser-gyro record
//! `lasergyro.imu` (30 min at 100 Hz, latitude 34.246048°, heading about 90.6°, a disturbed first
//! ~300 s). The file lives outside the repository, in `../shared/data/psins-lasergyro/`; CI sets
//! `GYROCOMPASS_SHARED` to a copy with the same layout ([`gyrocompass_imu::reference`]). A
//! missing file fails the test with a message saying where it was looked for.

use std::path::{Path, PathBuf};

use gyrocompass_imu::analysis::{analyse, AnalysisConfig, ImuReport};
use gyrocompass_imu::psins;
use gyrocompass_imu::record::RecordSource;
use gyrocompass_imu::reference::{shared_data_path, LASERGYRO_IMU};

/// Site latitude from the file header (34.246048°) and README (34.246°).
const LATITUDE_DEG: f64 = 34.246;
/// The acceptance band for latitude.
const LATITUDE_TOL_DEG: f64 = 0.2;
/// Heading from the header's yaw0 = −90.6° (the file calls it "maybe inaccurate").
const HEADING_DEG: f64 = 90.6;
/// The acceptance band for heading.
const HEADING_TOL_DEG: f64 = 1.0;
/// Sidereal Earth rate, °/h (docs/method.md §1).
const EARTH_RATE_DPH: f64 = 15.041;
/// The acceptance band for the Earth-rate magnitude, relative.
const EARTH_RATE_TOL_REL: f64 = 0.02;
/// The README says the first ~300 s carry disturbances.
const DISTURBED_START_S: f64 = 300.0;

fn record_path() -> PathBuf {
    let repo_root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    shared_data_path(&repo_root, LASERGYRO_IMU).unwrap_or_else(|e| panic!("{e}"))
}

fn report() -> ImuReport {
    let record = psins::read(&record_path()).expect("read lasergyro.imu");
    analyse(&record, &AnalysisConfig::default()).expect("analyse")
}

#[test]
fn header_is_read_and_record_has_the_documented_length() {
    let record = psins::read(&record_path()).unwrap();
    let RecordSource::Psins { header } = &record.source else {
        panic!("not a PSINS record")
    };
    assert_eq!(header.latitude0_deg, 34.246048);
    assert_eq!(header.yaw0_deg, -90.6);
    assert_eq!(header.gyro_pulse_arcsec, [0.1; 3]);
    // README: 184 718 data lines ≈ 1847 s.
    assert!(
        (184_700..184_730).contains(&record.len()),
        "{}",
        record.len()
    );
}

#[test]
fn rlg_record_gives_latitude_heading_and_earth_rate() {
    let r = report();
    eprintln!(
        "lasergyro.imu: heading {:.3} ± {:.3}°, latitude {:.3} ± {:.3}°, Earth rate {:.3} ± {:.3} °/h \
         (ratio {:.4}), roll {:.3}°, pitch {:.3}°, used {:.0} s, excluded {:.0} s in {} intervals, \
         window scatter {:?}",
        r.heading_deg,
        r.heading_sigma_deg.unwrap_or(f64::NAN),
        r.latitude_deg,
        r.latitude_sigma_deg.unwrap_or(f64::NAN),
        r.earth_rate_dph,
        r.earth_rate_sigma_dph.unwrap_or(f64::NAN),
        r.earth_rate_ratio,
        r.roll_deg,
        r.pitch_deg,
        r.used_s,
        r.excluded_s,
        r.excluded.len(),
        r.window_scatter
    );
    assert!(
        (r.latitude_deg - LATITUDE_DEG).abs() < LATITUDE_TOL_DEG,
        "latitude {}",
        r.latitude_deg
    );
    assert!(
        (r.heading_deg - HEADING_DEG).abs() < HEADING_TOL_DEG,
        "heading {}",
        r.heading_deg
    );
    assert!(
        (r.earth_rate_dph / EARTH_RATE_DPH - 1.0).abs() < EARTH_RATE_TOL_REL,
        "Earth rate {}",
        r.earth_rate_dph
    );
    assert!(r.heading_sigma_deg.is_some() && r.latitude_sigma_deg.is_some());
}

#[test]
fn disturbed_first_minutes_are_detected_and_excluded() {
    let r = report();
    let first = r.excluded.first().expect("no excluded interval");
    assert!(
        first.start_s < 1.0,
        "first exclusion starts at {}",
        first.start_s
    );
    let early: f64 = r
        .excluded
        .iter()
        .map(|e| (e.end_s.min(DISTURBED_START_S) - e.start_s).max(0.0))
        .sum();
    // Most of the disturbed start is excluded (the rest are short quiet spells between events).
    assert!(
        early > 0.5 * DISTURBED_START_S,
        "only {early} s of the first 300 s excluded"
    );
    // Both the variance and the rate-level tests fire there.
    assert!(r.excluded[0].reasons.contains(&"gyro variance"));
    assert!(r.excluded.iter().all(|e| e.duration_s > 0.0));
    assert!(r.used_s > 600.0, "only {} s used", r.used_s);
}
