//! The paper's campaign, simulated and processed the paper's way (`gyrocompass demo`): the
//! `cvg43-paper` preset on the paper's cyclogram, processed with the closed forms (eqs. 2, 3,
//! 10–12) in two passes — the first gives the scale ratio κ = k_h/k_v of eq. 11 from the first
//! series, as the paper did, the second uses it for eq. 12 — and every row of the paper's table
//! beside this run's value and the simulation's truth.
//!
//! It lives here, beside Monte Carlo, because it is the same join of the simulator and the
//! pipeline against the truth; the logs are written to files and read back by a caller-given
//! `process` (the binary passes `gyrocompass_io::process::process_paths`), so this crate reads no
//! log format and the demo exercises the reader a user's logs go through.
//!
//! # References
//! The paper's table and equations: docs/method.md.

use std::path::{Path, PathBuf};

use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::geometry::{AxisDeg, Orientation};
use gyrocompass_pipeline::campaign::CampaignStats;
use gyrocompass_pipeline::cycle::{EstimateOptions, Estimator};
use gyrocompass_pipeline::pipeline::{ProcessOptions, ProcessReport, SegmentationChoice};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::truth::DwellTruth;
use gyrocompass_sim::writer::{self, Layout};
use gyrocompass_sim::{preset, SimError, Truth};
use serde::Serialize;

/// One row of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct DemoRow {
    /// What is compared, with the paper's equation number.
    pub quantity: String,
    /// The paper's reported value.
    pub paper: String,
    /// This run's value.
    pub this_run: String,
    /// The simulation's truth.
    pub truth: String,
}

/// The numbers behind the rows (for scripts and tests).
#[derive(Debug, Clone, Serialize)]
pub struct DemoNumbers {
    /// Mean azimuth over all cycles, degrees.
    pub azimuth_mean_deg: Option<f64>,
    /// σ_A over all cycles, degrees.
    pub azimuth_std_deg: Option<f64>,
    /// Mean azimuth per series, degrees.
    pub series_azimuth_mean_deg: Vec<Option<f64>>,
    /// σ_A per series, degrees.
    pub series_azimuth_std_deg: Vec<Option<f64>>,
    /// Latitude by eq. 3, first series, degrees.
    pub latitude_eq3_first_deg: Option<f64>,
    /// Latitude by eq. 12, per series, degrees.
    pub series_latitude_eq12_deg: Vec<Option<f64>>,
    /// Latitude by eq. 12, all cycles, degrees.
    pub latitude_eq12_all_deg: Option<f64>,
    /// U0_h, first series, °/h.
    pub bias_h_dph: Option<f64>,
    /// U0_v, first series, °/h.
    pub bias_v_dph: Option<f64>,
    /// k_h, first series.
    pub scale_h: Option<f64>,
    /// k_v, first series.
    pub scale_v: Option<f64>,
    /// k = k_h/k_v, first series (eq. 11), used for eq. 12.
    pub k_ratio: Option<f64>,
    /// Raw 1 s spread of the first U1 dwell, °/h.
    pub u1_raw_std_dph: Option<f64>,
    /// Spread after the 1-min pre-averaging of the first U1 dwell, °/h.
    pub u1_reduced_std_dph: Option<f64>,
}

/// A finished demo: the comparison and what the caller needs to reproduce it.
#[derive(Debug, Clone)]
pub struct PaperCampaign {
    /// The log files written, in order.
    pub logs: Vec<PathBuf>,
    /// The comparison rows.
    pub rows: Vec<DemoRow>,
    /// The numbers.
    pub numbers: DemoNumbers,
    /// The site latitude the campaign was processed with, degrees.
    pub latitude_deg: f64,
}

/// The latitude that eq. 3 gives without the scale ratio κ from a perfect gyro at
/// `latitude_deg`: atan(tan φ · k_v/k_h) = atan(tan φ / κ), degrees (eq. 12 divides κ out).
pub fn eq3_latitude_without_kappa_deg(latitude_deg: f64, k_ratio: f64) -> f64 {
    (latitude_deg.to_radians().tan() / k_ratio)
        .atan()
        .to_degrees()
}

/// Processing options of the paper's method with a known latitude and optional κ.
fn paper_options(cyclogram: &Cyclogram, latitude_deg: f64, k_ratio: Option<f64>) -> ProcessOptions {
    ProcessOptions {
        log: Default::default(),
        cyclogram: cyclogram.clone(),
        dwell: Default::default(),
        estimate: EstimateOptions {
            estimator: Estimator::Paper,
            bias_model: BiasModel::ConstHv,
            k_ratio,
            latitude_deg: Some(latitude_deg),
            dwell_sigma_dph: None,
            typeset_latitude: false,
        },
        series_gap_h: None,
        segmentation: SegmentationChoice::Auto,
        segment: Default::default(),
        k_ratio_source: k_ratio.map(|_| "eq. 11 on the first series (demo)".to_string()),
    }
}

fn f(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.decimals$}"))
}

fn pm(mean: Option<f64>, std: Option<f64>, decimals: usize) -> String {
    format!("{} ± {}", f(mean, decimals), f(std, decimals))
}

fn lat(s: Option<&CampaignStats>, corrected: bool) -> String {
    let Some(s) = s else { return "–".to_string() };
    let (mean, err, std) = if corrected {
        (
            s.latitude_corrected_mean_deg,
            s.latitude_corrected_error_deg,
            s.latitude_corrected_std_deg,
        )
    } else {
        (
            s.latitude_mean_deg,
            s.latitude_error_deg,
            s.latitude_std_deg,
        )
    };
    format!("{}, Δφ {}, σ {}", f(mean, 3), f(err, 3), f(std, 3))
}

/// A row of eq. 10: "mean ± σ" of this run against the truth, with `decimals`.
fn eq10_row(
    quantity: &str,
    paper: &str,
    [mean, std]: [Option<f64>; 2],
    decimals: usize,
    truth: Option<f64>,
) -> DemoRow {
    DemoRow {
        quantity: quantity.into(),
        paper: paper.into(),
        this_run: pm(mean, std, decimals),
        truth: f(truth, decimals),
    }
}

/// Mean of `value` over the first-series dwells of one orientation (first occurrences only,
/// as eq. 10 uses them).
fn truth_mean(
    truth: &Truth,
    orientation: Orientation,
    value: impl Fn(&DwellTruth) -> f64,
) -> Option<f64> {
    let v: Vec<f64> = truth
        .dwells
        .iter()
        .filter(|d| d.power_on == 1 && !d.repeat)
        .filter(|d| {
            gyrocompass_core::geometry::Axis::from_deg(AxisDeg {
                theta_deg: d.theta_deg,
                elevation_deg: d.elevation_deg,
            })
            .orientation()
                == orientation
        })
        .map(value)
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Simulates the paper's campaign with `seed` into `dir` and processes its logs twice with
/// `process` (without κ, then with the first series' κ).
///
/// # Errors
/// The simulator's (the directory or a file cannot be written) and `process`'s.
pub fn paper_campaign<E: From<SimError>>(
    seed: u64,
    dir: &Path,
    mut process: impl FnMut(&[PathBuf], &ProcessOptions) -> Result<ProcessReport, E>,
) -> Result<PaperCampaign, E> {
    let model = preset::cvg43_paper();
    let cyclogram = Cyclogram::paper();
    let written = writer::write_campaign(dir, &model, &cyclogram, seed, Layout::default())?;
    let truth = &written.truth;
    let latitude = model.site.latitude_deg;
    let first = process(&written.logs, &paper_options(&cyclogram, latitude, None))?;
    let s1 = first.series.first();
    let k = s1.and_then(|s| s.k_ratio);
    let second = process(&written.logs, &paper_options(&cyclogram, latitude, k))?;
    let c1 = second.series.first();
    let c2 = second.series.get(1);
    let all = &second.summary;

    let dwell = |label: &str| {
        first
            .cycles
            .first()
            .and_then(|c| c.dwells.iter().find(|d| d.label == label))
    };
    let truth_dwell = |label: &str| truth.dwells.iter().find(|d| d.label == label);
    let spread = |label: &str| {
        dwell(label).map_or_else(
            || "–".to_string(),
            |d| {
                format!(
                    "{:.2} ± {} raw; ± {} pre-averaged",
                    d.value_dph,
                    f(d.raw_std_dph, 1),
                    f(d.reduced_std_dph, 3)
                )
            },
        )
    };
    let truth_value = |label: &str| {
        truth_dwell(label).map_or_else(
            || "–".to_string(),
            |d| format!("{:.2} (noise-free dwell mean)", d.expected_value_dph),
        )
    };
    let az = format!("{:.3}", truth.azimuth_deg);
    let phi = format!("{latitude:.3}");
    let eq3_truth = format!(
        "{latitude:.3} (eq. 3 without κ expects {:.3})",
        eq3_latitude_without_kappa_deg(latitude, truth.k_ratio)
    );
    let secphi = |s: Option<&CampaignStats>| f(s.and_then(|s| s.azimuth_std_secphi_deg), 3);
    let rows = vec![
        DemoRow {
            quantity: "U1, 1 s raw; after 1-min pre-averaging (eq. 4), °/h".into(),
            paper: "-28.78 ± 253.8 raw; ± 0.018 pre-averaged".into(),
            this_run: spread("U1"),
            truth: truth_value("U1"),
        },
        DemoRow {
            quantity: "U6, 1 s raw; after 1-min pre-averaging (eq. 8), °/h".into(),
            paper: "-52.63 ± 251.9 raw; ± 0.018 pre-averaged".into(),
            this_run: spread("U6"),
            truth: truth_value("U6"),
        },
        DemoRow {
            quantity: "A ± σ_A, all cycles (eq. 5), °".into(),
            paper: "18.887 ± 0.506".into(),
            this_run: pm(all.azimuth_mean_deg, all.azimuth_std_deg, 3),
            truth: az.clone(),
        },
        DemoRow {
            quantity: "A′ ± σ′_A, first series (eq. 6), °".into(),
            paper: "19.284 ± 0.301".into(),
            this_run: pm(
                c1.and_then(|s| s.azimuth_mean_deg),
                c1.and_then(|s| s.azimuth_std_deg),
                3,
            ),
            truth: az.clone(),
        },
        DemoRow {
            quantity: "A″ ± σ″_A, second series (eq. 6), °".into(),
            paper: "18.489 ± 0.310".into(),
            this_run: pm(
                c2.and_then(|s| s.azimuth_mean_deg),
                c2.and_then(|s| s.azimuth_std_deg),
                3,
            ),
            truth: az,
        },
        DemoRow {
            quantity: "σ_A in ° secφ: all; first; second (eq. 7)".into(),
            paper: "0.322; 0.197; 0.193".into(),
            this_run: format!("{}; {}; {}", secphi(Some(all)), secphi(c1), secphi(c2)),
            truth: "–".into(),
        },
        DemoRow {
            quantity: "φ by eq. 3, first series (eq. 9), °".into(),
            paper: "56.070, Δφ 5.641, σ 0.448".into(),
            this_run: lat(s1, false),
            truth: eq3_truth,
        },
        eq10_row(
            "U0_h, first series (eq. 10), °/h",
            "-38.15 ± 0.46",
            [
                s1.and_then(|s| s.bias_h_mean_dph),
                s1.and_then(|s| s.bias_h_std_dph),
            ],
            2,
            truth_mean(truth, Orientation::Horizontal, |d| d.mean_bias_dph),
        ),
        eq10_row(
            "U0_v, first series (eq. 10), °/h",
            "-37.87 ± 0.46",
            [
                s1.and_then(|s| s.bias_v_mean_dph),
                s1.and_then(|s| s.bias_v_std_dph),
            ],
            2,
            truth_mean(truth, Orientation::Vertical, |d| d.mean_bias_dph),
        ),
        eq10_row(
            "k_h, first series (eq. 10)",
            "1.021 ± 0.051",
            [
                s1.and_then(|s| s.scale_h_mean),
                s1.and_then(|s| s.scale_h_std),
            ],
            3,
            truth_mean(truth, Orientation::Horizontal, |d| d.scale),
        ),
        eq10_row(
            "k_v, first series (eq. 10)",
            "1.280 ± 0.021",
            [
                s1.and_then(|s| s.scale_v_mean),
                s1.and_then(|s| s.scale_v_std),
            ],
            3,
            truth_mean(truth, Orientation::Vertical, |d| d.scale),
        ),
        DemoRow {
            quantity: "k = k_h/k_v, first series (eq. 11)".into(),
            paper: "0.797 ± 0.058".into(),
            this_run: pm(k, s1.and_then(|s| s.k_ratio_std), 3),
            truth: format!("{:.3}", truth.k_ratio),
        },
        DemoRow {
            quantity: "φ by eq. 12, first series (eq. 13), °".into(),
            paper: "50.435, Δφ 0.006, σ 0.483".into(),
            this_run: lat(c1, true),
            truth: phi.clone(),
        },
        DemoRow {
            quantity: "φ by eq. 12, second series (eq. 14), °".into(),
            paper: "49.744, Δφ 0.685, σ 0.119".into(),
            this_run: lat(c2, true),
            truth: phi.clone(),
        },
        DemoRow {
            quantity: "φ by eq. 12, all cycles (eq. 15), °".into(),
            paper: "50.089, Δφ 0.340, σ 0.492".into(),
            this_run: lat(Some(all), true),
            truth: phi,
        },
    ];
    let u1 = dwell("U1");
    let numbers = DemoNumbers {
        azimuth_mean_deg: all.azimuth_mean_deg,
        azimuth_std_deg: all.azimuth_std_deg,
        series_azimuth_mean_deg: second.series.iter().map(|s| s.azimuth_mean_deg).collect(),
        series_azimuth_std_deg: second.series.iter().map(|s| s.azimuth_std_deg).collect(),
        latitude_eq3_first_deg: s1.and_then(|s| s.latitude_mean_deg),
        series_latitude_eq12_deg: second
            .series
            .iter()
            .map(|s| s.latitude_corrected_mean_deg)
            .collect(),
        latitude_eq12_all_deg: all.latitude_corrected_mean_deg,
        bias_h_dph: s1.and_then(|s| s.bias_h_mean_dph),
        bias_v_dph: s1.and_then(|s| s.bias_v_mean_dph),
        scale_h: s1.and_then(|s| s.scale_h_mean),
        scale_v: s1.and_then(|s| s.scale_v_mean),
        k_ratio: k,
        u1_raw_std_dph: u1.and_then(|d| d.raw_std_dph),
        u1_reduced_std_dph: u1.and_then(|d| d.reduced_std_dph),
    };
    Ok(PaperCampaign {
        logs: written.logs,
        rows,
        numbers,
        latitude_deg: latitude,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq3_without_kappa() {
        // Rounding of tan/atan through degrees: a few ulps of 50°.
        const DEG_TOL: f64 = 1e-12;
        assert!((eq3_latitude_without_kappa_deg(50.429, 1.0) - 50.429).abs() < DEG_TOL);
        // κ < 1 (k_h < k_v, the paper's 0.797) overestimates φ: the paper's 56.070° at 50.429°.
        let phi = eq3_latitude_without_kappa_deg(50.429, 0.797);
        assert!((phi - 56.5).abs() < 0.5, "{phi}");
    }
}
