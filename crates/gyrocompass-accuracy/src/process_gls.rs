//! GLS as the headline estimator of `process` (`--estimator gls --noise FILE`).
//!
//! [`GlsEstimator`] is the value of the registry's `gls` entry
//! ([`gyrocompass_pipeline::estimator::REGISTRY`]), built here from the noise model, and the
//! session's [`CycleEstimator`]: every cycle is solved by GLS with the
//! covariance of *its own* dwells (their actual start, length, sampling interval and the
//! reduction's weights, [`crate::covariance`]) under the stated noise model, and that is the
//! cycle's headline; the campaign statistics are computed once, of it. The σ reported is GLS's own covariance
//! from the noise model (not from the residuals), so it is only as right as the noise model.
//!
//! A carousel group ([`CycleEstimator::carousel_headline`]) is solved the same way from its
//! bins of turning rows and its static dwells ([`crate::carousel::solve_group`]).

use gyrocompass_pipeline::carousel::{BinOptions, CarouselGroup, CarouselHeadline};
use gyrocompass_pipeline::cycle::{CycleReport, Headline};
use gyrocompass_pipeline::dwell::DwellReport;
use gyrocompass_pipeline::estimator::{CycleEstimator, Estimator};
use gyrocompass_pipeline::pipeline::ProcessOptions;

use crate::covariance::dwell_covariance;
use crate::gls::{default_bias_model, AngleSigmas, Gls};
use crate::noise::NoiseModel;
use crate::schedule::{reduction_weights, DwellTiming, Schedule};

/// The timing of a reduced dwell for [`dwell_covariance`]: its first used sample (s after
/// `origin_s`), sampling interval and the reduction's weights.
pub(crate) fn dwell_timing(
    d: &DwellReport,
    options: &ProcessOptions,
    origin_s: f64,
) -> DwellTiming {
    let window = gyrocompass_core::reduction::preaverage_window(
        options.dwell.preaverage_s,
        d.sample_interval_s,
    );
    DwellTiming {
        position: d.position,
        axis: options.cyclogram.positions()[d.position].axis(),
        first_s: d.start_s - origin_s,
        interval_s: d.sample_interval_s,
        weights: reduction_weights(d.n, options.dwell.reduction, window),
    }
}

/// Solves one cycle by GLS with scale ratio `k_ratio`.
fn solve_cycle(
    c: &CycleReport,
    options: &ProcessOptions,
    noise: &NoiseModel,
    k_ratio: f64,
) -> Result<AngleSigmas, String> {
    let dwells: Vec<DwellTiming> = c
        .dwells
        .iter()
        .map(|d| dwell_timing(d, options, 0.0))
        .collect();
    let mut axes: Vec<_> = dwells.iter().map(|d| d.axis).collect();
    let times: Vec<f64> = c.dwells.iter().map(|d| d.mid_time_s()).collect();
    let mut values: Vec<f64> = c.dwells.iter().map(|d| d.value_dph).collect();
    // With a measured tilt, the cycle's observations in the level frame (docs/method.md §7.1).
    if let Some(t) = c.tilt.as_ref().filter(|t| t.levelled.len() == axes.len()) {
        axes = t.levelled.iter().map(|o| o.axis).collect();
        values = t.levelled.iter().map(|o| o.value_dph).collect();
    }
    let schedule = Schedule {
        dwells,
        cycle_s: c.end_s - c.start_s,
        measurement_s: 0.0,
    };
    let cov = dwell_covariance(noise, &schedule);
    let gls = Gls::new(&axes, &times, &cov, default_bias_model(&axes), k_ratio)
        .map_err(|e| e.to_string())?;
    Ok(gls.solve(&values))
}

/// GLS under a noise model as the headline estimator of a session.
#[derive(Debug, Clone)]
pub struct GlsEstimator {
    /// The noise model of the dwells.
    pub noise: NoiseModel,
    /// The bins of a carousel group's turning rows (`process --bin-deg`).
    pub bins: BinOptions,
}

impl GlsEstimator {
    /// GLS under `noise` with the default bins of a carousel.
    pub fn new(noise: NoiseModel) -> Self {
        Self {
            noise,
            bins: BinOptions::default(),
        }
    }
}

impl CycleEstimator for GlsEstimator {
    fn name(&self) -> &'static str {
        Estimator::Gls.name()
    }

    fn headline(&self, c: &CycleReport, options: &ProcessOptions) -> Result<Headline, String> {
        let (headline, _) = headline_of(
            self.name(),
            options.estimate.k_ratio,
            |k| solve_cycle(c, options, &self.noise, k),
            |s| s,
        )?;
        Ok(headline)
    }

    fn carousel_bins(&self) -> Option<BinOptions> {
        Some(self.bins)
    }

    fn carousel_headline(
        &self,
        group: &CarouselGroup<'_>,
        options: &ProcessOptions,
    ) -> Result<CarouselHeadline, String> {
        let (headline, plain) = headline_of(
            self.name(),
            options.estimate.k_ratio,
            |k| {
                crate::carousel::solve_group(group, options, &self.noise, k)
                    .map_err(|e| e.to_string())
            },
            |s| &s.angles,
        )?;
        Ok(CarouselHeadline {
            headline,
            amplitude_dph: plain.amplitude_dph,
            amplitude_sigma_dph: Some(plain.amplitude_sigma_dph),
            bias_dph: plain.bias_dph,
            bias_sigma_dph: Some(plain.bias_sigma_dph),
            chi2: Some(plain.chi2),
        })
    }
}

/// The headline of a GLS solve (`solve(κ)`, its angles by `angles`): the azimuth and the
/// latitude with κ = 1, the latitude corrected with `k_ratio` when given, the latitude's σ of
/// the latitude shown; and the solution with κ = 1.
fn headline_of<T>(
    name: &'static str,
    k_ratio: Option<f64>,
    solve: impl Fn(f64) -> Result<T, String>,
    angles: impl Fn(&T) -> &AngleSigmas,
) -> Result<(Headline, T), String> {
    let plain = solve(1.0)?;
    let corrected = k_ratio.map(&solve);
    let p = angles(&plain);
    let shown = match &corrected {
        Some(Ok(s)) => angles(s),
        _ => p,
    };
    let headline = Headline {
        estimator: name,
        azimuth_deg: Some(p.azimuth_rad.to_degrees()),
        azimuth_sigma_deg: Some(p.azimuth_sigma_rad.to_degrees()),
        latitude_deg: p.latitude_rad.map(f64::to_degrees),
        latitude_corrected_deg: match &corrected {
            Some(Ok(s)) => angles(s).latitude_rad.map(f64::to_degrees),
            _ => None,
        },
        latitude_sigma_deg: shown.latitude_sigma_rad.map(f64::to_degrees),
    };
    Ok((headline, plain))
}
