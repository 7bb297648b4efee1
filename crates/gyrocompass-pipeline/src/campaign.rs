//! Campaign statistics over cycles, per series and over all: the structure of the paper's
//! eqs. 5–16 (mean and σ of azimuth, σ in ° secφ, mean latitude by eq. 3 and eq. 12, Δφ against
//! the known latitude, biases and scales by eq. 10, and the scale ratio k_h/k_v).

use gyrocompass_core::math::{wrap_180_deg, wrap_360_deg};
use gyrocompass_core::stats::{median, AngleStats, RunningStats, MAD_TO_SIGMA};
use gyrocompass_core::text::Num;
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

/// Fewest cycles with a value of a quantity for the campaign's outlier check: below this the
/// median and the MAD of the cycles are too loose to call any one of them far from the rest.
pub const CYCLE_OUTLIER_MIN_CYCLES: usize = 5;

/// A cycle whose value lies further than this many robust σ from the campaign's median is
/// flagged. The robust σ is MAD × [`MAD_TO_SIGMA`], floored at the median of the cycles' own
/// 1σ where the quantity has one (a cycle within its own uncertainty is no outlier, and with
/// 5–10 cycles the MAD alone can come out several times smaller than the scatter). 5: a normal
/// scatter exceeds it with probability ~6·10⁻⁷; the example campaign's cycles lie within 1.2.
pub const CYCLE_OUTLIER_ROBUST_SIGMAS: f64 = 5.0;

/// A cycle's value of one quantity far from the campaign's robust centre (a campaign warning:
/// the cycle stays in the statistics).
#[derive(Debug, Clone, PartialEq)]
pub struct CycleOutlier {
    /// Series number, from 1.
    pub series: usize,
    /// Cycle number within the series, from 1.
    pub cycle: usize,
    /// What is far: `azimuth`, `latitude (eq. 3)`, `latitude (eq. 12)`, `U0_h`, `U0_v`, `k_h`,
    /// `k_v`.
    pub quantity: &'static str,
    /// The quantity's unit as written after a value (`°`, ` °/h`, empty for a scale).
    pub unit: &'static str,
    /// The cycle's value.
    pub value: f64,
    /// The campaign's median of the quantity (for the azimuth, the circular median near the
    /// circular mean, in [0, 360)).
    pub median: f64,
    /// The robust σ the distance is measured in.
    pub robust_sigma: f64,
    /// |value − median| / robust σ.
    pub distance_sigmas: f64,
    /// Number of cycles with a value of the quantity.
    pub cycles: usize,
}

impl std::fmt::Display for CycleOutlier {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let u = self.unit;
        write!(
            f,
            "cycle outlier: series {} cycle {}: {} {}{u} is {:.1} robust σ from the campaign's median {}{u} (robust σ {}{u} over {} cycles, flagged beyond {}); the cycle is kept in the statistics",
            self.series,
            self.cycle,
            self.quantity,
            Num(round_sig(self.value)),
            self.distance_sigmas,
            Num(round_sig(self.median)),
            Num(round_sig(self.robust_sigma)),
            self.cycles,
            Num(CYCLE_OUTLIER_ROBUST_SIGMAS),
        )
    }
}

/// `x` to 6 significant digits, for a message.
fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() || !(1e-6..1e15).contains(&x.abs()) {
        return x;
    }
    let decimals = (5 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}").parse().unwrap_or(x)
}

/// One quantity of every cycle: (series, cycle, value, the cycle's own 1σ).
type Values = Vec<(usize, usize, f64, Option<f64>)>;

/// The statistics of each series of `cycles` (in order, `series` set) and of all of them, of the
/// headline `estimator`; `known_latitude_deg` as in [`StatsAccumulator::finish`].
pub fn series_and_summary(
    cycles: &[CycleReport],
    estimator: &'static str,
    known_latitude_deg: Option<f64>,
) -> (Vec<CampaignStats>, CampaignStats) {
    let mut all = StatsAccumulator::default();
    let mut per_series: Vec<(usize, StatsAccumulator)> = Vec::new();
    for c in cycles {
        all.push(c);
        match per_series.last_mut() {
            Some((s, acc)) if *s == c.series => acc.push(c),
            _ => {
                let mut acc = StatsAccumulator::default();
                acc.push(c);
                per_series.push((c.series, acc));
            }
        }
    }
    let series = per_series
        .into_iter()
        .map(|(s, acc)| {
            let mut st = acc.finish(estimator, known_latitude_deg);
            st.series = Some(s);
            st
        })
        .collect();
    (series, all.finish(estimator, known_latitude_deg))
}

/// The cycles far from the campaign's robust centre, quantity by quantity, in the order of the
/// cycles within each quantity. Nothing with fewer than [`CYCLE_OUTLIER_MIN_CYCLES`] values.
pub fn cycle_outliers(cycles: &[CycleReport]) -> Vec<CycleOutlier> {
    type Get = fn(&CycleReport) -> (Option<f64>, Option<f64>);
    let quantities: [(&'static str, &'static str, bool, Get); 7] = [
        ("azimuth", "°", true, |c| {
            (c.headline.azimuth_deg, c.headline.azimuth_sigma_deg)
        }),
        ("latitude (eq. 3)", "°", false, |c| {
            (c.headline.latitude_deg, c.headline.latitude_sigma_deg)
        }),
        ("latitude (eq. 12)", "°", false, |c| {
            (
                c.headline.latitude_corrected_deg,
                c.headline.latitude_sigma_deg,
            )
        }),
        ("U0_h", " °/h", false, |c| {
            (c.bias_h_dph, c.bias_h_sigma_dph)
        }),
        ("U0_v", " °/h", false, |c| {
            (c.bias_v_dph, c.bias_v_sigma_dph)
        }),
        ("k_h", "", false, |c| (c.scale_h, None)),
        ("k_v", "", false, |c| (c.scale_v, None)),
    ];
    let mut out = Vec::new();
    for (quantity, unit, circular, get) in quantities {
        let values: Values = cycles
            .iter()
            .filter_map(|c| {
                let (v, s) = get(c);
                v.filter(|v| v.is_finite())
                    .map(|v| (c.series, c.index, v, s))
            })
            .collect();
        out.extend(far_values(&values, circular).into_iter().map(
            |(i, median, robust_sigma, distance_sigmas)| CycleOutlier {
                series: values[i].0,
                cycle: values[i].1,
                quantity,
                unit,
                value: values[i].2,
                median,
                robust_sigma,
                distance_sigmas,
                cycles: values.len(),
            },
        ));
    }
    out
}

/// Indices of the values beyond [`CYCLE_OUTLIER_ROBUST_SIGMAS`] from their median, with the
/// median, the robust σ and the distance in σ. `circular`: degrees on a circle (deviations are
/// taken from the circular mean, wrapped to ±180°, and their median is the centre).
fn far_values(values: &Values, circular: bool) -> Vec<(usize, f64, f64, f64)> {
    if values.len() < CYCLE_OUTLIER_MIN_CYCLES {
        return Vec::new();
    }
    let reference = if circular {
        let mut a = AngleStats::default();
        for v in values {
            a.push(deg_to_rad(v.2));
        }
        a.mean_rad().map_or(0.0, rad_to_deg)
    } else {
        0.0
    };
    let offset = |v: f64| {
        if circular {
            wrap_180_deg(v - reference)
        } else {
            v
        }
    };
    let mut dev: Vec<f64> = values.iter().map(|v| offset(v.2)).collect();
    let Some(centre) = median(&mut dev) else {
        return Vec::new();
    };
    for (d, v) in dev.iter_mut().zip(values) {
        *d = (offset(v.2) - centre).abs();
    }
    let mad_sigma = median(&mut dev).map_or(0.0, |m| MAD_TO_SIGMA * m);
    let mut own: Vec<f64> = values.iter().filter_map(|v| v.3).collect();
    let own_sigma = median(&mut own).unwrap_or(0.0);
    // Differences below a billionth of the values are rounding, not scatter.
    let rounding = 1e-9 * centre.abs().max(1.0);
    let sigma = mad_sigma.max(own_sigma).max(rounding);
    let median_value = if circular {
        wrap_360_deg(reference + centre)
    } else {
        centre
    };
    values
        .iter()
        .enumerate()
        .filter_map(|(i, v)| {
            let z = (offset(v.2) - centre).abs() / sigma;
            (z > CYCLE_OUTLIER_ROBUST_SIGMAS).then_some((i, median_value, sigma, z))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(v: &[f64]) -> Values {
        v.iter()
            .enumerate()
            .map(|(i, &x)| (1, i + 1, x, None))
            .collect()
    }

    #[test]
    fn a_far_value_is_flagged_with_its_distance() {
        let v = values(&[19.2, 19.4, 18.7, 18.8, 18.8, 19.4, 25.0]);
        let far = far_values(&v, false);
        assert_eq!(far.len(), 1, "{far:?}");
        let (i, median, sigma, z) = far[0];
        assert_eq!(i, 6);
        assert!((median - 19.2).abs() < 1e-12);
        // MAD of |x − 19.2| = {0, 0.2, 0.5, 0.4, 0.4, 0.2, 5.8} is 0.4.
        assert!((sigma - 0.4 * MAD_TO_SIGMA).abs() < 1e-12);
        assert!((z - 5.8 / sigma).abs() < 1e-9);
        // The example campaign's azimuths: nothing.
        let clean = values(&[19.212, 19.419, 18.721, 18.810, 18.836, 19.371]);
        assert!(far_values(&clean, false).is_empty());
    }

    #[test]
    fn azimuths_are_compared_across_the_wrap_and_few_cycles_give_nothing() {
        let v = values(&[359.8, 0.1, 359.9, 0.2, 0.0, 359.7, 5.0]);
        let far = far_values(&v, true);
        assert_eq!(far.len(), 1, "{far:?}");
        assert_eq!(far[0].0, 6);
        // The median of the deviations is the 0.0 cycle's (to rounding, on either side of 0°).
        assert!(wrap_180_deg(far[0].1).abs() < 1e-9, "{far:?}");
        assert!(far_values(&values(&[1.0, 1.1, 0.9, 50.0]), false).is_empty());
    }

    #[test]
    fn the_cycles_own_sigma_floors_the_spread() {
        // Five equal values and one 0.5 away: the MAD is 0, but the cycles' σ of 1 says that is
        // no outlier; without it the rounding floor would flag it.
        let mut v = values(&[3.0, 3.0, 3.0, 3.0, 3.0, 3.5]);
        assert_eq!(far_values(&v, false).len(), 1);
        for x in &mut v {
            x.3 = Some(1.0);
        }
        assert!(far_values(&v, false).is_empty());
    }

    #[test]
    fn the_warning_names_cycle_quantity_value_and_distance() {
        let o = CycleOutlier {
            series: 2,
            cycle: 1,
            quantity: "azimuth",
            unit: "°",
            value: 24.061_234_5,
            median: 19.0612,
            robust_sigma: 0.383_456_7,
            distance_sigmas: 13.04,
            cycles: 6,
        };
        assert_eq!(
            o.to_string(),
            "cycle outlier: series 2 cycle 1: azimuth 24.0612° is 13.0 robust σ from the campaign's median 19.0612° (robust σ 0.383457° over 6 cycles, flagged beyond 5); the cycle is kept in the statistics"
        );
    }
}
