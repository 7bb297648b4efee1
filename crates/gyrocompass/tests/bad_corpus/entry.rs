//! The entry points of the fuzz targets (`fuzz/fuzz_targets/*.rs` include this file), shared with
//! the stable regression test `tests/bad_corpus.rs`, which feeds every committed corpus file
//! through the same function. Each one reads arbitrary bytes as its reader would read a file and
//! checks what a user would see: no panic, and either a result or an error of one printable line
//! of bounded length.

#![allow(dead_code)]

use std::io::Cursor;
use std::path::Path;

use gyrocompass_io::log::LogReader;
use gyrocompass_io::process::process_readers;
use gyrocompass_pipeline::cyclogram::Cyclogram;
use gyrocompass_pipeline::pipeline::{ProcessOptions, SegmentationChoice};

/// The longest error message accepted (the path, a location, a 40-character excerpt and prose).
pub const MAX_MESSAGE_CHARS: usize = 600;

/// Panics unless `message` is one line of printable text of bounded length.
pub fn check_message(message: &str) {
    assert!(
        message.chars().count() <= MAX_MESSAGE_CHARS,
        "message of {} chars: {}…",
        message.chars().count(),
        message.chars().take(200).collect::<String>()
    );
    assert!(
        !message.chars().any(char::is_control),
        "control character in message: {message:?}"
    );
}

fn paper_options(lenient: bool, segmentation: SegmentationChoice) -> ProcessOptions {
    // Short dwells, so that small inputs reach the reduction and the estimators.
    let dwell = gyrocompass_pipeline::dwell::DwellOptions {
        min_dwell_s: 2.0,
        settle_s: 0.0,
        ..Default::default()
    };
    let mut options = ProcessOptions::labelled(Cyclogram::paper(), dwell);
    options.log.lenient = lenient;
    options.estimate.latitude_deg = Some(45.0);
    options.segmentation = segmentation;
    options
}

fn reader(data: &[u8], options: &ProcessOptions) -> Result<LogReader, String> {
    LogReader::from_reader(
        Box::new(Cursor::new(data.to_vec())),
        "fuzz.csv",
        options.cyclogram.labels(),
        &options.log,
    )
    .map_err(|e| e.to_string())
}

/// The log reader alone, strict and lenient: every row it returns is finite and in time order.
pub fn log_reader(data: &[u8]) {
    for lenient in [false, true] {
        let options = paper_options(lenient, SegmentationChoice::Auto);
        let mut log = match reader(data, &options) {
            Ok(r) => r,
            Err(m) => {
                check_message(&m);
                continue;
            }
        };
        let mut last = f64::NEG_INFINITY;
        loop {
            match log.next_sample() {
                Ok(Some(s)) => {
                    assert!(s.time_s.is_finite() && s.rate_dph.is_finite());
                    assert!(s.time_s > last, "time order");
                    last = s.time_s;
                }
                Ok(None) => break,
                Err(e) => {
                    check_message(&e.to_string());
                    break;
                }
            }
        }
        for m in &log.skipped().first {
            check_message(m);
        }
    }
}

/// The whole `process` pipeline (reader, segmenter, dwells, cycles, estimators); the first byte
/// chooses the segmenter and lenient mode. A report never holds NaN.
pub fn pipeline(data: &[u8]) {
    let Some((&mode, data)) = data.split_first() else {
        return;
    };
    let segmentation = match mode & 3 {
        0 => SegmentationChoice::Auto,
        1 => SegmentationChoice::Label,
        2 => SegmentationChoice::Table,
        _ => SegmentationChoice::Inferred,
    };
    let options = paper_options(mode & 4 != 0, segmentation);
    let log = match reader(data, &options) {
        Ok(r) => r,
        Err(m) => return check_message(&m),
    };
    match process_readers(vec![log], &options) {
        Ok(report) => {
            let json = serde_json::to_string(&report).expect("a report serialises");
            assert!(!json.contains("NaN"), "NaN in the report");
        }
        Err(e) => check_message(&e.to_string()),
    }
}

/// A cyclogram TOML file.
pub fn cyclogram_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = Cyclogram::from_toml_str(text, "fuzz.toml") {
        check_message(&e.to_string());
    }
}

/// A calibration TOML file.
pub fn calibration_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = gyrocompass_io::calibration::Calibration::from_toml_str(text, "fuzz.toml") {
        check_message(&e.to_string());
    }
}

/// A noise model (TOML or `allan --fit` JSON).
pub fn noise_model(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = gyrocompass_accuracy::noise::NoiseModel::from_str_named(text, "fuzz.toml") {
        check_message(&e.to_string());
    }
}

/// A PSINS `.imu` file, through to the heading.
pub fn imu_psins(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match gyrocompass_imu::psins::parse(text, Path::new("fuzz.imu")) {
        Ok(record) => imu_analysis(record),
        Err(e) => check_message(&e.to_string()),
    }
}

/// A three-axis CSV IMU log, through to the heading.
pub fn imu_csv(data: &[u8]) {
    let options = gyrocompass_imu::csv_log::CsvOptions::default();
    match gyrocompass_imu::csv_log::read_from(Cursor::new(data), Path::new("fuzz.csv"), &options) {
        Ok(record) => imu_analysis(record),
        Err(e) => check_message(&e.to_string()),
    }
}

fn imu_analysis(record: gyrocompass_imu::ImuRecord) {
    let config = gyrocompass_imu::analysis::AnalysisConfig::default();
    match gyrocompass_imu::analysis::analyse(&record, &config) {
        Ok(report) => {
            let json = serde_json::to_string(&report).expect("a report serialises");
            assert!(!json.contains("NaN"), "NaN in the IMU report");
        }
        Err(e) => check_message(&e.to_string()),
    }
}

/// A text file of values for `allan`, plain or gzip (the reader decides from the magic bytes).
pub fn allan_text(data: &[u8]) {
    let path = Path::new("fuzz.txt");
    let mut reader = match gyrocompass_allan::input::maybe_gzip(Cursor::new(data.to_vec()), path) {
        Ok(r) => r,
        Err(e) => return check_message(&e.to_string()),
    };
    match gyrocompass_allan::input::looks_like_plain_values(&mut reader, path) {
        Ok(true) => match gyrocompass_allan::input::read_text(reader, path, 1.0, &mut |_| {}) {
            Ok(values) => assert!(values.iter().all(|v| v.is_finite())),
            Err(e) => check_message(&e.to_string()),
        },
        Ok(false) => {}
        Err(e) => check_message(&e.to_string()),
    }
}

/// A raw `f32` or `f64` file for `allan` (the first byte chooses).
pub fn allan_raw(data: &[u8]) {
    let Some((&kind, data)) = data.split_first() else {
        return;
    };
    let raw = if kind & 1 == 0 {
        gyrocompass_allan::input::RawType::F32
    } else {
        gyrocompass_allan::input::RawType::F64
    };
    let path = Path::new("fuzz.raw");
    match gyrocompass_allan::input::read_raw_from(
        Cursor::new(data),
        data.len() as u64,
        path,
        raw,
        1.0,
        &mut |_| {},
    ) {
        Ok(values) => assert!(values.iter().all(|v| v.is_finite())),
        Err(e) => check_message(&e.to_string()),
    }
}

/// An entry point: bytes in, a panic on a finding.
pub type Entry = fn(&[u8]);

/// Every entry point by its fuzz target's name.
pub const TARGETS: &[(&str, Entry)] = &[
    ("log_reader", log_reader),
    ("pipeline", pipeline),
    ("cyclogram_toml", cyclogram_toml),
    ("calibration_toml", calibration_toml),
    ("noise_model", noise_model),
    ("imu_psins", imu_psins),
    ("imu_csv", imu_csv),
    ("allan_text", allan_text),
    ("allan_raw", allan_raw),
];
