//! Campaign statistics over cycles, per series and over all: the structure of the paper's
//! eqs. 5–16 (mean and σ of azimuth, σ in ° secφ, mean latitude by eq. 3 and eq. 12, Δφ against
//! the known latitude, biases and scales by eq. 10, and the scale ratio k_h/k_v).

use gyrocompass_core::stats::{AngleStats, RunningStats};
use gyrocompass_core::units::{deg_to_rad, rad_to_deg};

use crate::cycle::CycleReport;

/// Statistics of a set of cycles (`series[]` entries and `summary` in the JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CampaignStats {
    /// Series number (absent in the summary).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub series: Option<usize>,
    /// Where the series came from (file, run identifier).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// The headline estimator these statistics are of.
    pub estimator: &'static str,
    /// Number of cycles with an azimuth.
    pub cycles: usize,
    /// Of those, complete cycles.
    pub complete_cycles: usize,
    /// Circular mean of the azimuth, degrees in [0, 360).
    pub azimuth_mean_deg: Option<f64>,
    /// Standard deviation of the azimuth about its circular mean, degrees.
    pub azimuth_std_deg: Option<f64>,
    /// σ_A · cos φ, "° secφ" (φ = the known latitude if given, else the mean estimate).
    pub azimuth_std_secphi_deg: Option<f64>,
    /// Mean latitude, eq. 3, degrees.
    pub latitude_mean_deg: Option<f64>,
    /// σ of the eq. 3 latitude, degrees.
    pub latitude_std_deg: Option<f64>,
    /// Mean latitude, eq. 12, degrees.
    pub latitude_corrected_mean_deg: Option<f64>,
    /// σ of the eq. 12 latitude, degrees.
    pub latitude_corrected_std_deg: Option<f64>,
    /// Δφ = mean eq. 3 latitude − known latitude, degrees.
    pub latitude_error_deg: Option<f64>,
    /// Δφ of the eq. 12 latitude, degrees.
    pub latitude_corrected_error_deg: Option<f64>,
    /// Mean U0_h, °/h.
    pub bias_h_mean_dph: Option<f64>,
    /// σ of U0_h, °/h.
    pub bias_h_std_dph: Option<f64>,
    /// Mean U0_v, °/h.
    pub bias_v_mean_dph: Option<f64>,
    /// σ of U0_v, °/h.
    pub bias_v_std_dph: Option<f64>,
    /// Mean k_h.
    pub scale_h_mean: Option<f64>,
    /// σ of k_h.
    pub scale_h_std: Option<f64>,
    /// Mean k_v.
    pub scale_v_mean: Option<f64>,
    /// σ of k_v.
    pub scale_v_std: Option<f64>,
    /// Mean of the per-cycle ratios k_h/k_v (eq. 11).
    pub k_ratio: Option<f64>,
    /// σ of the per-cycle ratios.
    pub k_ratio_std: Option<f64>,
}

/// Accumulates [`CampaignStats`] cycle by cycle.
#[derive(Debug, Clone, Default)]
pub struct StatsAccumulator {
    azimuth: AngleStats,
    complete: usize,
    latitude: RunningStats,
    latitude_corrected: RunningStats,
    bias_h: RunningStats,
    bias_v: RunningStats,
    scale_h: RunningStats,
    scale_v: RunningStats,
    k_ratio: RunningStats,
}

fn push(s: &mut RunningStats, v: Option<f64>) {
    if let Some(v) = v {
        s.push(v);
    }
}

impl StatsAccumulator {
    /// Adds a cycle (its headline numbers and eq. 10 values). Cycles without azimuth are not
    /// counted.
    pub fn push(&mut self, c: &CycleReport) {
        let Some(az) = c.headline.azimuth_deg else {
            return;
        };
        self.azimuth.push(deg_to_rad(az));
        self.complete += usize::from(c.complete);
        push(&mut self.latitude, c.headline.latitude_deg);
        push(
            &mut self.latitude_corrected,
            c.headline.latitude_corrected_deg,
        );
        push(&mut self.bias_h, c.bias_h_dph);
        push(&mut self.bias_v, c.bias_v_dph);
        push(&mut self.scale_h, c.scale_h);
        push(&mut self.scale_v, c.scale_v);
        push(&mut self.k_ratio, c.k_ratio);
    }

    /// The statistics; `known_latitude_deg` gives Δφ and the secφ normalisation.
    pub fn finish(
        &self,
        estimator: &'static str,
        known_latitude_deg: Option<f64>,
    ) -> CampaignStats {
        let lat_mean = self.latitude.mean();
        let lat_c_mean = self.latitude_corrected.mean();
        let azimuth_std_deg = self.azimuth.std_rad().map(rad_to_deg);
        let phi_for_secphi = known_latitude_deg.or(lat_c_mean).or(lat_mean);
        CampaignStats {
            series: None,
            source: None,
            estimator,
            cycles: self.azimuth.count() as usize,
            complete_cycles: self.complete,
            azimuth_mean_deg: self.azimuth.mean_rad().map(rad_to_deg),
            azimuth_std_deg,
            azimuth_std_secphi_deg: azimuth_std_deg
                .zip(phi_for_secphi)
                .map(|(s, phi)| s * deg_to_rad(phi).cos()),
            latitude_mean_deg: lat_mean,
            latitude_std_deg: self.latitude.std(),
            latitude_corrected_mean_deg: lat_c_mean,
            latitude_corrected_std_deg: self.latitude_corrected.std(),
            latitude_error_deg: lat_mean.zip(known_latitude_deg).map(|(m, k)| m - k),
            latitude_corrected_error_deg: lat_c_mean.zip(known_latitude_deg).map(|(m, k)| m - k),
            bias_h_mean_dph: self.bias_h.mean(),
            bias_h_std_dph: self.bias_h.std(),
            bias_v_mean_dph: self.bias_v.mean(),
            bias_v_std_dph: self.bias_v.std(),
            scale_h_mean: self.scale_h.mean(),
            scale_h_std: self.scale_h.std(),
            scale_v_mean: self.scale_v.mean(),
            scale_v_std: self.scale_v.std(),
            k_ratio: self.k_ratio.mean(),
            k_ratio_std: self.k_ratio.std(),
        }
    }
}
