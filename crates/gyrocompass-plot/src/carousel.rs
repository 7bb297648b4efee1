//! A carousel log (the table turning continuously) as rate against table angle: the samples
//! binned by angle (mean and spread per bin: a carousel log has millions of samples), the fitted
//! sinusoid over them, and the angle at which the fitted rate is largest, where the sensing axis
//! points north (θ = −A).
//!
//! The samples are binned as they stream past ([`AngleBins::push`]), so a caller never holds a
//! whole log; [`CarouselPlot::from_samples`] does the same over slices.
//!
//! ```
//! use gyrocompass_plot::{svg, CarouselPlot, Sinusoid};
//!
//! // A horizontal axis at A = 30° reads b + kΩ cos φ cos(A + θ).
//! let fit = Sinusoid { offset_dph: 2.0, amplitude_dph: 9.6, phase_deg: 30.0 };
//! let theta: Vec<f64> = (0..36_000).map(|i| i as f64 * 0.01).collect();
//! let rate: Vec<f64> = theta.iter().map(|&t| fit.rate_dph(t)).collect();
//! let plot = CarouselPlot::from_samples("Carousel, revolutions 1–10", &theta, &rate, &fit, 360)
//!     .unwrap();
//! assert_eq!(plot.bins.len(), 360);
//! assert!((fit.peak_deg() - 330.0).abs() < 1e-9); // θ = −A
//! let text = svg(&plot).unwrap();
//! assert!(text.starts_with("<svg"));
//! assert!(text.contains("A = 30.00°"));
//! ```

use gyrocompass_core::math::wrap_360_deg;
use gyrocompass_core::stats::RunningStats;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::{self, colour, finite_range, padded, Key, StripEntry, RAW};
use crate::{Figure, PlotError};

/// A fitted first harmonic in the table angle: rate = offset + amplitude · cos(θ + phase).
///
/// For a horizontal axis, rate = b + k Ω cos φ cos(A + θ), so `phase_deg` is the azimuth A
/// (with a positive amplitude). The I/Q form offset + I cos θ + Q sin θ is
/// [`Sinusoid::from_iq`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinusoid {
    /// Constant part (the bias b), °/h.
    pub offset_dph: f64,
    /// Amplitude (k Ω cos φ), °/h.
    pub amplitude_dph: f64,
    /// Phase, degrees: the reference direction's azimuth A.
    pub phase_deg: f64,
}

impl Sinusoid {
    /// From the in-phase and quadrature parts: rate = offset + I cos θ + Q sin θ, so
    /// amplitude = √(I² + Q²) and phase = atan2(−Q, I).
    pub fn from_iq(offset_dph: f64, i_dph: f64, q_dph: f64) -> Self {
        Self {
            offset_dph,
            amplitude_dph: i_dph.hypot(q_dph),
            phase_deg: wrap_360_deg((-q_dph).atan2(i_dph).to_degrees()),
        }
    }

    /// The fitted rate at table angle `theta_deg`, °/h.
    pub fn rate_dph(&self, theta_deg: f64) -> f64 {
        self.offset_dph + self.amplitude_dph * (theta_deg + self.phase_deg).to_radians().cos()
    }

    /// The table angle in [0°, 360°) where the fitted rate is largest: −phase (half a turn on
    /// from it with a negative amplitude). For a horizontal axis the axis then points north,
    /// θ = −A.
    pub fn peak_deg(&self) -> f64 {
        let half_turn = if self.amplitude_dph < 0.0 { 180.0 } else { 0.0 };
        wrap_360_deg(half_turn - self.phase_deg)
    }
}

/// One angle bin's samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleBin {
    /// Centre of the bin, degrees in [0, 360).
    pub centre_deg: f64,
    /// Number of samples in the bin.
    pub count: u64,
    /// Mean rate of the bin's samples, °/h.
    pub mean_dph: f64,
    /// Sample standard deviation of the bin's rates, °/h (`None` with fewer than two).
    pub std_dph: Option<f64>,
}

impl AngleBin {
    /// 1σ of the bin mean, std / √count, °/h.
    pub fn mean_sigma_dph(&self) -> Option<f64> {
        self.std_dph.map(|s| s / (self.count as f64).sqrt())
    }
}

/// Streaming accumulator of (table angle, rate) samples into equal angle bins over a turn.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleBins {
    stats: Vec<RunningStats>,
    skipped: u64,
}

impl AngleBins {
    /// `bins` equal bins over [0°, 360°), the first from 0° to 360°/bins.
    ///
    /// # Errors
    /// [`PlotError::BadData`] for no bins.
    pub fn new(bins: usize) -> Result<Self, PlotError> {
        if bins == 0 {
            return Err(PlotError::BadData("a turn needs at least one bin".into()));
        }
        Ok(Self {
            stats: vec![RunningStats::new(); bins],
            skipped: 0,
        })
    }

    /// Adds a sample; the angle is taken modulo 360°. A non-finite angle or rate is counted in
    /// [`AngleBins::skipped`] and not binned.
    pub fn push(&mut self, theta_deg: f64, rate_dph: f64) {
        if !(theta_deg.is_finite() && rate_dph.is_finite()) {
            self.skipped += 1;
            return;
        }
        let n = self.stats.len();
        // floor(θ / width) modulo n: no floating remainder (an fmod costs more than the rest of
        // the push), and a bin index is whole turns away from the wrapped angle's.
        let k = ((theta_deg * (n as f64 / 360.0)).floor() as i64).rem_euclid(n as i64) as usize;
        self.stats[k].push(rate_dph);
    }

    /// Samples left out because their angle or rate was not finite.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// The bins that hold at least one sample, in angle order.
    pub fn bins(&self) -> Vec<AngleBin> {
        let width = 360.0 / self.stats.len() as f64;
        self.stats
            .iter()
            .enumerate()
            .filter_map(|(k, s)| {
                Some(AngleBin {
                    centre_deg: (k as f64 + 0.5) * width,
                    count: s.count(),
                    mean_dph: s.mean()?,
                    std_dph: s.std(),
                })
            })
            .collect()
    }
}

/// A carousel figure: binned rate against table angle with the fitted sinusoid.
#[derive(Debug, Clone, PartialEq)]
pub struct CarouselPlot {
    /// Caption.
    pub title: String,
    /// The non-empty angle bins ([`AngleBins::bins`]).
    pub bins: Vec<AngleBin>,
    /// Width of a bin, degrees.
    pub bin_width_deg: f64,
    /// The fitted sinusoid.
    pub fit: Sinusoid,
}

impl CarouselPlot {
    /// Bins `theta_deg[i]`, `rate_dph[i]` into `bins` bins over a turn.
    ///
    /// # Errors
    /// [`PlotError::BadData`] for slices of different lengths or no bins.
    pub fn from_samples(
        title: &str,
        theta_deg: &[f64],
        rate_dph: &[f64],
        fit: &Sinusoid,
        bins: usize,
    ) -> Result<Self, PlotError> {
        if theta_deg.len() != rate_dph.len() {
            return Err(PlotError::BadData(format!(
                "{} table angles for {} rates",
                theta_deg.len(),
                rate_dph.len()
            )));
        }
        let mut acc = AngleBins::new(bins)?;
        for (&t, &r) in theta_deg.iter().zip(rate_dph) {
            acc.push(t, r);
        }
        Ok(Self {
            title: title.to_string(),
            bins: acc.bins(),
            bin_width_deg: 360.0 / bins as f64,
            fit: *fit,
        })
    }

    /// The bins with a finite mean.
    fn finite_bins(&self) -> Vec<&AngleBin> {
        self.bins
            .iter()
            .filter(|b| b.mean_dph.is_finite())
            .collect()
    }

    /// The fitted curve over a turn.
    fn curve(&self) -> Vec<(f64, f64)> {
        (0..CURVE_POINTS)
            .map(|i| {
                let t = 360.0 * i as f64 / (CURVE_POINTS - 1) as f64;
                (t, self.fit.rate_dph(t))
            })
            .collect()
    }

    /// The rate axis: the means with their bars and the fit (`None` when nothing is finite).
    /// The sample spread, often far wider than the Earth rate on a MEMS gyro, is drawn clipped
    /// to it.
    fn rate_range(&self) -> Option<(f64, f64)> {
        let bars = self.finite_bins().into_iter().flat_map(|b| {
            let s = b.mean_sigma_dph().unwrap_or(0.0);
            [b.mean_dph - s, b.mean_dph + s]
        });
        let range = finite_range(bars.chain(self.curve().into_iter().map(|p| p.1)))?;
        Some(padded(range, 0.08))
    }

    /// The largest sample spread (1σ) of a bin, when some bin's spread leaves the rate axis.
    fn clipped_spread_dph(&self) -> Option<f64> {
        let (y0, y1) = self.rate_range()?;
        let spreads = self.finite_bins().into_iter().filter_map(|b| {
            let s = b.std_dph.filter(|s| s.is_finite())?;
            Some((s, b.mean_dph - s < y0 || b.mean_dph + s > y1))
        });
        let (widest, clipped) =
            spreads.fold((0.0_f64, false), |(w, c), (s, out)| (w.max(s), c || out));
        clipped.then_some(widest)
    }

    /// The legend entries: bins, spread, fit, maximum.
    fn legend(&self) -> Vec<StripEntry> {
        let f = &self.fit;
        let spread = match self.clipped_spread_dph() {
            Some(s) => format!("sample spread ± 1σ per bin (to {s:.3} °/h: clipped)"),
            None => "sample spread ± 1σ per bin".to_string(),
        };
        vec![
            (
                format!(
                    "bin mean ({:.3}° bins; bar: 1σ of the mean)",
                    self.bin_width_deg
                ),
                colour(0).to_rgba(),
                Key::Dot,
            ),
            (spread, RAW.mix(0.35), Key::Band),
            (
                format!(
                    "fit {:.4} + {:.4} cos(θ + {:.2}°) °/h",
                    f.offset_dph, f.amplitude_dph, f.phase_deg
                ),
                colour(1).to_rgba(),
                Key::Line,
            ),
            (
                format!(
                    "fitted maximum θ = {:.2}°: axis north, A = {:.2}°",
                    f.peak_deg(),
                    wrap_360_deg(-f.peak_deg())
                ),
                colour(6).mix(0.8),
                Key::Dashed,
            ),
        ]
    }
}

/// Size of the plot itself, px; the legend gets a strip of its own below it.
const PLOT_PX: (u32, u32) = (900, 520);

/// Points of the fitted curve over a turn.
const CURVE_POINTS: usize = 721;

impl Figure for CarouselPlot {
    fn size_px(&self) -> (u32, u32) {
        (PLOT_PX.0, PLOT_PX.1 + style::strip_px(self.legend().len()))
    }

    fn draw<DB: DrawingBackend>(&self, whole: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let (area, legend) = whole.split_vertically(PLOT_PX.1);
        let bins = self.finite_bins();
        if bins.is_empty() {
            return Err(PlotError::NoData(format!("{}: no samples", self.title)));
        }
        let curve = self.curve();
        let (y0, y1) = self
            .rate_range()
            .ok_or_else(|| PlotError::NoData(format!("{}: no finite rate", self.title)))?;
        let mut chart = ChartBuilder::on(&area)
            .caption(&self.title, style::caption())
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..360.0, y0..y1)?;
        chart
            .configure_mesh()
            .light_line_style(style::LIGHT_GRID)
            .x_labels(9)
            .x_label_formatter(&style::linear_tick)
            .y_label_formatter(&style::linear_tick)
            .x_desc("table angle θ (°, clockwise from U1)")
            .y_desc("rate (°/h)")
            .axis_desc_style(style::note(style::LABEL_PX))
            .draw()?;
        let clip = |v: f64| v.clamp(y0, y1);
        let half = 0.5 * self.bin_width_deg;
        chart.draw_series(bins.iter().filter_map(|b| {
            let s = b.std_dph.filter(|s| s.is_finite())?;
            Some(Rectangle::new(
                [
                    (b.centre_deg - half, clip(b.mean_dph - s)),
                    (b.centre_deg + half, clip(b.mean_dph + s)),
                ],
                RAW.mix(0.35).filled(),
            ))
        }))?;
        let c = colour(0);
        chart.draw_series(bins.iter().filter_map(|b| {
            let s = b.mean_sigma_dph().filter(|s| s.is_finite() && *s > 0.0)?;
            Some(ErrorBar::new_vertical(
                b.centre_deg,
                b.mean_dph - s,
                b.mean_dph,
                b.mean_dph + s,
                c.stroke_width(1),
                4,
            ))
        }))?;
        chart.draw_series(
            bins.iter()
                .map(|b| Circle::new((b.centre_deg, b.mean_dph), 2, c.filled())),
        )?;
        chart.draw_series(LineSeries::new(curve, colour(1).stroke_width(2)))?;
        let peak = self.fit.peak_deg();
        chart.draw_series(DashedLineSeries::new(
            [(peak, y0), (peak, y1)],
            8,
            5,
            colour(6).mix(0.8).stroke_width(2),
        ))?;
        style::draw_strip(&legend, &self.legend())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::render_both;

    /// A = 18.887°, φ = 50.429°, k = 1, b = 3 °/h: the cvg43-paper site on a level carousel.
    fn paper_fit() -> Sinusoid {
        let omega_dph = gyrocompass_core::earth::earth_rate_dph();
        Sinusoid {
            offset_dph: 3.0,
            amplitude_dph: omega_dph * 50.429_f64.to_radians().cos(),
            phase_deg: 18.887,
        }
    }

    #[test]
    fn bin_means_follow_the_sinusoid() {
        let fit = paper_fit();
        // 10 revolutions of a noise-free gyro at 1000 samples per degree, set symmetrically
        // about the bin centres, from −720° so that the wrap is exercised.
        let theta: Vec<f64> = (0..3_600_000)
            .map(|i| -720.0 + (i as f64 + 0.5) * 1e-3)
            .collect();
        let rate: Vec<f64> = theta.iter().map(|&t| fit.rate_dph(t)).collect();
        let plot = CarouselPlot::from_samples("paper site", &theta, &rate, &fit, 360).unwrap();
        assert_eq!(plot.bins.len(), 360);
        for (k, b) in plot.bins.iter().enumerate() {
            assert!((b.centre_deg - (k as f64 + 0.5)).abs() < 1e-12);
            assert_eq!(b.count, 10_000, "bin {k}");
            // The mean of cos over a bin of width w is its centre's value times sinc(w/2).
            let w = 1f64.to_radians();
            let sinc = (w / 2.0).sin() / (w / 2.0);
            let expected = fit.offset_dph
                + fit.amplitude_dph * sinc * (b.centre_deg + fit.phase_deg).to_radians().cos();
            assert!(
                (b.mean_dph - expected).abs() < 1e-6,
                "bin {k}: {} vs {expected}",
                b.mean_dph
            );
        }
        // The peak: θ = −A.
        assert!((fit.peak_deg() - (360.0 - 18.887)).abs() < 1e-9);
        let best = plot
            .bins
            .iter()
            .max_by(|a, b| a.mean_dph.total_cmp(&b.mean_dph))
            .unwrap();
        assert!(
            (best.centre_deg - 341.5).abs() < 1e-9,
            "{}",
            best.centre_deg
        );
    }

    #[test]
    fn bin_spread_is_the_noise() {
        // Two values alternating in every bin: std = |a − b| / 2 · √(n/(n−1)).
        let mut acc = AngleBins::new(4).unwrap();
        for i in 0..400 {
            let t = (i / 2) as f64 * 1.8; // 0 … 358.2°
            acc.push(t, if i % 2 == 0 { 1.0 } else { 3.0 });
        }
        acc.push(f64::NAN, 1.0);
        acc.push(10.0, f64::INFINITY);
        assert_eq!(acc.skipped(), 2);
        let bins = acc.bins();
        assert_eq!(bins.len(), 4);
        for b in &bins {
            assert_eq!(b.count, 100);
            assert!((b.mean_dph - 2.0).abs() < 1e-12);
            let std = (100.0_f64 / 99.0).sqrt();
            assert!((b.std_dph.unwrap() - std).abs() < 1e-12);
            assert!((b.mean_sigma_dph().unwrap() - std / 10.0).abs() < 1e-12);
        }
        assert_eq!(
            bins.iter().map(|b| b.centre_deg).collect::<Vec<_>>(),
            [45.0, 135.0, 225.0, 315.0]
        );
    }

    #[test]
    fn angles_fall_in_their_bin_modulo_a_turn() {
        let mut acc = AngleBins::new(360).unwrap();
        // (angle, rate): the rate names the bin expected.
        for (theta, bin) in [
            (-1e-15, 359.0),
            (360.0, 0.0),
            (359.999, 359.0),
            (725.5, 5.0),
            (-0.5, 359.0),
            (-359.5, 0.0),
            (1e6 + 0.25, 280.0),
        ] {
            acc.push(theta, bin);
        }
        for b in acc.bins() {
            assert!((b.centre_deg - (b.mean_dph + 0.5)).abs() < 1e-12, "{b:?}");
        }
        assert_eq!(acc.bins().iter().map(|b| b.count).sum::<u64>(), 7);
    }

    #[test]
    fn iq_form_is_the_same_curve() {
        let f = paper_fit();
        let a = f.phase_deg.to_radians();
        let iq = Sinusoid::from_iq(
            f.offset_dph,
            f.amplitude_dph * a.cos(),
            -f.amplitude_dph * a.sin(),
        );
        assert!((iq.amplitude_dph - f.amplitude_dph).abs() < 1e-12);
        assert!((iq.phase_deg - f.phase_deg).abs() < 1e-9);
        for t in [0.0, 33.0, 190.0, 341.113] {
            assert!((iq.rate_dph(t) - f.rate_dph(t)).abs() < 1e-12);
        }
        let negative = Sinusoid {
            amplitude_dph: -1.0,
            ..f
        };
        assert!((negative.peak_deg() - (180.0 - 18.887)).abs() < 1e-9);
    }

    #[test]
    fn renders_bins_fit_and_the_north_mark() {
        let fit = paper_fit();
        // Noisy: a deterministic ±4 °/h pattern, larger than the 9.6 °/h amplitude's bins'
        // differences.
        let theta: Vec<f64> = (0..72_000).map(|i| i as f64 * 0.005).collect();
        let rate: Vec<f64> = theta
            .iter()
            .enumerate()
            .map(|(i, &t)| fit.rate_dph(t) + 4.0 * ((i * 7919 % 13) as f64 / 6.0 - 1.0))
            .collect();
        let plot = CarouselPlot::from_samples("Carousel test", &theta, &rate, &fit, 360).unwrap();
        let svg = render_both(&plot);
        for s in [
            "Carousel test",
            "table angle θ",
            "rate (°/h)",
            "fitted maximum θ = 341.11°: axis north, A = 18.89°",
            "1.000° bins",
        ] {
            assert!(svg.contains(s), "missing {s}");
        }
        // The legend is drawn in its strip below the plot.
        let at = svg.find("fitted maximum").unwrap();
        let tag = &svg[svg[..at].rfind("<text").unwrap()..at];
        let y: f64 = tag
            .split("y=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap();
        assert!(y > f64::from(PLOT_PX.1), "{y}");
    }

    #[test]
    fn a_spread_wider_than_the_axis_is_said_to_be_clipped() {
        let fit = paper_fit();
        let theta: Vec<f64> = (0..36_000).map(|i| (i as f64 + 0.5) * 0.01).collect();
        let quiet: Vec<f64> = theta.iter().map(|&t| fit.rate_dph(t)).collect();
        let plot = CarouselPlot::from_samples("quiet", &theta, &quiet, &fit, 360).unwrap();
        assert_eq!(plot.clipped_spread_dph(), None);
        let text = crate::svg(&plot).unwrap();
        assert!(text.contains("sample spread ± 1σ per bin") && !text.contains("clipped"));
        // ±50 °/h alternating: σ = 50 √(100/99) per bin, five times the amplitude.
        let loud: Vec<f64> = quiet
            .iter()
            .enumerate()
            .map(|(i, r)| r + if i % 2 == 0 { 50.0 } else { -50.0 })
            .collect();
        let plot = CarouselPlot::from_samples("loud", &theta, &loud, &fit, 360).unwrap();
        let widest = plot.clipped_spread_dph().expect("clipped");
        assert!(
            (widest - 50.0 * (100.0_f64 / 99.0).sqrt()).abs() < 1e-3,
            "{widest}"
        );
        let (y0, y1) = plot.rate_range().unwrap();
        // The axis holds the means ± their σ (5 °/h) and the fit, not the spread.
        assert!(y1 - y0 < widest, "{y0} … {y1}");
        let text = crate::svg(&plot).unwrap();
        let at = text.find("sample spread").expect("spread entry");
        assert!(
            text[at..].starts_with(&format!(
                "sample spread ± 1σ per bin (to {widest:.3} °/h: clipped)"
            )),
            "{}",
            &text[at..at + 80]
        );
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let fit = paper_fit();
        assert!(matches!(
            CarouselPlot::from_samples("x", &[1.0], &[], &fit, 360),
            Err(PlotError::BadData(_))
        ));
        assert!(matches!(AngleBins::new(0), Err(PlotError::BadData(_))));
        let empty = CarouselPlot::from_samples("x", &[], &[], &fit, 360).unwrap();
        assert!(matches!(crate::svg(&empty), Err(PlotError::NoData(_))));
    }
}
