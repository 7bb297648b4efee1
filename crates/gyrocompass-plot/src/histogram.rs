//! Monte Carlo error histograms, one panel per estimator: the density of the errors, the normal
//! density of the predicted σ over it, and ±σ (predicted) as dashed lines, with the empirical σ
//! in the caption.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::{self, colour, finite_range, padded};
use crate::{Figure, PlotError};

/// One estimator's errors.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorHistogram {
    /// Estimator name, e.g. "paper eq. 2".
    pub name: String,
    /// X-axis description with its unit, e.g. "azimuth error (°)".
    pub x_label: String,
    /// Errors (estimate − truth), in the label's unit.
    pub errors: Vec<f64>,
    /// The predicted 1σ (error theory or Cramér–Rao bound), if any.
    pub predicted_sigma: Option<f64>,
}

/// Histograms of several estimators.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloPlot {
    /// Caption.
    pub title: String,
    /// The panels.
    pub panels: Vec<ErrorHistogram>,
    /// Bins per histogram (at least 1).
    pub bins: usize,
}

impl MonteCarloPlot {
    fn grid(&self) -> (usize, usize) {
        let n = self.panels.len().max(1);
        let cols = n.min(2);
        (n.div_ceil(cols), cols)
    }
}

/// Mean and sample standard deviation.
fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

impl Figure for MonteCarloPlot {
    fn size_px(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        (
            450 * cols as u32 + 100 * u32::from(cols == 1),
            60 + 380 * rows as u32,
        )
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        if self.panels.is_empty() {
            return Err(PlotError::NoData("no estimator".into()));
        }
        let title = area.titled(&self.title, style::caption())?;
        let cells = title.split_evenly(self.grid());
        for (i, (h, cell)) in self.panels.iter().zip(cells.iter()).enumerate() {
            panel(cell, h, self.bins.max(1), colour(i))?;
        }
        Ok(())
    }
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &ErrorHistogram,
    bins: usize,
    c: RGBColor,
) -> Result<(), PlotError> {
    let errors: Vec<f64> = h.errors.iter().copied().filter(|e| e.is_finite()).collect();
    let (lo, hi) = finite_range(errors.iter().copied())
        .ok_or_else(|| PlotError::NoData(format!("{}: no finite error", h.name)))?;
    let (mean, std) = mean_std(&errors);
    let sigma = h.predicted_sigma.filter(|s| s.is_finite() && *s > 0.0);
    let reach = sigma.map_or(0.0, |s| 3.5 * s);
    let (x0, x1) = padded((lo.min(-reach), hi.max(reach)), 0.05);
    let width = (x1 - x0) / bins as f64;
    let mut counts = vec![0usize; bins];
    for e in &errors {
        let k = (((e - x0) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let scale = 1.0 / (errors.len() as f64 * width);
    let normal =
        |x: f64, s: f64| (-0.5 * (x / s).powi(2)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
    let peak = counts.iter().copied().max().unwrap_or(0) as f64 * scale;
    let y1 = 1.15 * peak.max(sigma.map_or(0.0, |s| normal(0.0, s)));
    let caption = format!(
        "{}: n = {}, mean {:.3e}, σ {:.3e}{}",
        h.name,
        errors.len(),
        mean,
        std,
        sigma.map_or(String::new(), |s| format!(", predicted σ {s:.3e}"))
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, style::note(13))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..y1.max(f64::MIN_POSITIVE))?;
    chart
        .configure_mesh()
        .light_line_style(style::LIGHT_GRID)
        .x_label_formatter(&style::linear_tick)
        .y_label_formatter(&style::linear_tick)
        .x_desc(&h.x_label)
        .y_desc("density (1/unit)")
        .axis_desc_style(style::note(13))
        .draw()?;
    chart
        .draw_series(counts.iter().enumerate().map(|(k, &n)| {
            let a = x0 + k as f64 * width;
            Rectangle::new(
                [(a, 0.0), (a + width, n as f64 * scale)],
                c.mix(0.45).filled(),
            )
        }))?
        .label("errors")
        .legend(style::box_key(c.mix(0.45).filled()));
    if let Some(s) = sigma {
        chart
            .draw_series(LineSeries::new(
                (0..=200).map(|k| {
                    let x = x0 + (x1 - x0) * f64::from(k) / 200.0;
                    (x, normal(x, s))
                }),
                BLACK.stroke_width(2),
            ))?
            .label("normal, predicted σ")
            .legend(style::line_key(BLACK.stroke_width(2)));
        for edge in [-s, s] {
            chart.draw_series(DashedLineSeries::new(
                [(edge, 0.0), (edge, y1)],
                6,
                4,
                BLACK.mix(0.7).stroke_width(1),
            ))?;
        }
    }
    style::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::render_both;

    /// Deterministic, roughly normal errors: the sum of 12 uniform-ish fractions (Irwin–Hall).
    fn errors(n: usize, sigma: f64) -> Vec<f64> {
        let mut state = 0x2545_f491_u64;
        (0..n)
            .map(|_| {
                let s: f64 = (0..12)
                    .map(|_| {
                        state = state
                            .wrapping_mul(6_364_136_223_846_793_005)
                            .wrapping_add(1);
                        (state >> 11) as f64 / (1u64 << 53) as f64
                    })
                    .sum();
                (s - 6.0) * sigma
            })
            .collect()
    }

    #[test]
    fn renders_a_panel_per_estimator() {
        let plot = MonteCarloPlot {
            title: "Monte Carlo azimuth errors".into(),
            panels: vec![
                ErrorHistogram {
                    name: "paper eq. 2".into(),
                    x_label: "azimuth error (°)".into(),
                    errors: errors(2000, 0.3),
                    predicted_sigma: Some(0.3),
                },
                ErrorHistogram {
                    name: "lsq const-hv".into(),
                    x_label: "azimuth error (°)".into(),
                    errors: errors(2000, 0.25),
                    predicted_sigma: None,
                },
            ],
            bins: 40,
        };
        assert_eq!(plot.grid(), (1, 2));
        let svg = render_both(&plot);
        assert!(svg.contains("paper eq. 2") && svg.contains("lsq const-hv"));
        assert!(svg.contains("predicted σ"));
    }

    #[test]
    fn sample_statistics() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((s - 1.0).abs() < 1e-15);
    }
}
