//! Helpers shared by the integration tests: simulate into a temporary directory and process
//! the logs with the real pipeline.

#![allow(dead_code)]

use std::path::Path;

use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::reduction::Reduction;
use gyrocompass_io::process::process_paths;
use gyrocompass_pipeline::cycle::{EstimateOptions, Estimator};
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::pipeline::{ProcessOptions, ProcessReport, SegmentationChoice};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::writer::{self, Layout, Written};
use gyrocompass_sim::Model;

/// Simulates `model` through `cyclogram` into `dir`.
pub fn simulate(
    dir: &Path,
    model: &Model,
    cyclogram: &Cyclogram,
    seed: u64,
    layout: Layout,
) -> Written {
    writer::write_campaign(dir, model, cyclogram, seed, layout).expect("simulation writes")
}

/// Options of the paper's method with a known latitude.
pub fn options(
    cyclogram: &Cyclogram,
    latitude_deg: f64,
    reduction: Reduction,
    segmentation: SegmentationChoice,
) -> ProcessOptions {
    ProcessOptions {
        log: Default::default(),
        cyclogram: cyclogram.clone(),
        dwell: DwellOptions {
            reduction,
            ..Default::default()
        },
        estimate: EstimateOptions {
            estimator: Estimator::Paper,
            bias_model: BiasModel::ConstHv,
            k_ratio: None,
            latitude_deg: Some(latitude_deg),
            dwell_sigma_dph: None,
            typeset_latitude: false,
        },
        series_gap_h: None,
        segmentation,
        segment: Default::default(),
        k_ratio_source: None,
    }
}

/// Processes the written logs with the paper's method.
pub fn process(written: &Written, cyclogram: &Cyclogram, latitude_deg: f64) -> ProcessReport {
    process_paths(
        &written.logs,
        &options(
            cyclogram,
            latitude_deg,
            Reduction::Paper,
            SegmentationChoice::Auto,
        ),
    )
    .expect("the simulated logs process")
}

/// A cyclogram of one static position held for `dwell_s` (for long noise records).
pub fn static_cyclogram(dwell_s: f64) -> Cyclogram {
    Cyclogram::from_toml_str(
        &format!("name = \"static\"\ndwell_s = {dwell_s}\nsequence = [\"S\"]\n[positions]\nS = {{ theta_deg = 0.0 }}\n"),
        "static",
    )
    .expect("valid cyclogram")
}

/// The rate column of a simulated log, rows in the dwells only (labelled rows).
pub fn dwell_rates(path: &Path) -> Vec<f64> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .expect("log opens");
    let headers = reader.headers().expect("header").clone();
    let rate = headers
        .iter()
        .position(|h| h == "rate_dph")
        .expect("rate_dph column");
    let label = headers.iter().position(|h| h == "position");
    reader
        .records()
        .map(|r| r.expect("row"))
        .filter(|r| label.is_none_or(|l| !r[l].is_empty()))
        .map(|r| r[rate].parse::<f64>().expect("number"))
        .collect()
}
