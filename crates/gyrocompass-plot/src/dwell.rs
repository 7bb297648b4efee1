//! One dwell in detail (the paper's Figs. 4–5): the raw samples with the dwell value and the raw
//! spread, and the pre-averaged series with the value and the spread after pre-averaging.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::series::{envelope, finite, moving_average};
use crate::style::{self, colour, finite_range, padded, RAW};
use crate::{Figure, PlotError};

/// Raw samples are decimated to this many min/max bins.
const RAW_BINS: usize = 1500;

/// A dwell's samples and its reduction.
#[derive(Debug, Clone, PartialEq)]
pub struct DwellDetail {
    /// Caption, e.g. "U1 — series 1, cycle 1".
    pub title: String,
    /// The samples used for the value (after the settling cut): (time_s, rate_dph).
    pub samples: Vec<(f64, f64)>,
    /// Pre-averaging window, s.
    pub preaverage_s: f64,
    /// Description of the time axis with its unit, e.g. "time from dwell start (s)".
    pub time_label: String,
    /// The dwell value, °/h.
    pub value_dph: f64,
    /// Standard deviation of the raw samples, °/h.
    pub raw_std_dph: Option<f64>,
    /// Standard deviation after pre-averaging, °/h.
    pub reduced_std_dph: Option<f64>,
}

impl Figure for DwellDetail {
    fn size_px(&self) -> (u32, u32) {
        (900, 640)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let samples = finite(&self.samples);
        let x = finite_range(samples.iter().map(|p| p.0))
            .ok_or_else(|| PlotError::NoData("the dwell has no samples".into()))?;
        let x = padded(x, 0.02);
        let pre = envelope(&moving_average(&samples, self.preaverage_s), RAW_BINS);
        let title = area.titled(&self.title, style::caption())?;
        let panels = title.split_evenly((2, 1));
        let raw = envelope(&samples, RAW_BINS);
        let fmt = |s: Option<f64>| s.map_or("–".to_string(), |s| format!("{s:.4}"));
        panel(
            &panels[0],
            &format!(
                "raw samples: value {:.4} °/h, σ {} °/h",
                self.value_dph,
                fmt(self.raw_std_dph)
            ),
            (x, &self.time_label),
            &raw,
            RAW,
            1,
            "raw samples",
            self.value_dph,
            self.raw_std_dph,
        )?;
        // A dwell shorter than the window has no pre-averaged series: the panel says so and
        // still shows the value.
        let caption = if pre.is_empty() {
            format!(
                "shorter than the {} s pre-averaging window: value {:.4} °/h only",
                self.preaverage_s, self.value_dph
            )
        } else {
            format!(
                "after {} s pre-averaging: value {:.4} °/h, σ {} °/h",
                self.preaverage_s,
                self.value_dph,
                fmt(self.reduced_std_dph)
            )
        };
        panel(
            &panels[1],
            &caption,
            (x, &self.time_label),
            &pre,
            colour(0),
            2,
            "pre-averaged",
            self.value_dph,
            self.reduced_std_dph,
        )
    }
}

/// One panel: a series, the value as a line and value ± σ as a band.
#[allow(clippy::too_many_arguments)]
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    ((x0, x1), time_label): ((f64, f64), &str),
    points: &[(f64, f64)],
    line: RGBColor,
    width: u32,
    name: &str,
    value: f64,
    sigma: Option<f64>,
) -> Result<(), PlotError> {
    let s = sigma.filter(|s| s.is_finite()).unwrap_or(0.0);
    let y = finite_range(
        points
            .iter()
            .map(|p| p.1)
            .chain([value - s, value + s, value]),
    )
    .ok_or_else(|| PlotError::NoData(format!("{name}: no finite values")))?;
    let (y0, y1) = padded(y, 0.1);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, style::note(style::LABEL_PX))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(85)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .light_line_style(style::LIGHT_GRID)
        .x_label_formatter(&style::linear_tick)
        .y_label_formatter(&style::linear_tick)
        .x_desc(time_label)
        .y_desc("rate (°/h)")
        .axis_desc_style(style::note(style::LABEL_PX))
        .draw()?;
    let band = colour(1).mix(0.18);
    if s > 0.0 {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, value - s), (x1, value + s)],
                band.filled(),
            )))?
            .label("value ± σ")
            .legend(style::box_key(band.filled()));
    }
    chart
        .draw_series(LineSeries::new(
            points.iter().copied(),
            line.stroke_width(width),
        ))?
        .label(name)
        .legend(style::line_key(line.stroke_width(width)));
    let level = colour(1);
    chart
        .draw_series(std::iter::once(PathElement::new(
            [(x0, value), (x1, value)],
            level.stroke_width(2),
        )))?
        .label("dwell value")
        .legend(style::line_key(level.stroke_width(2)));
    style::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::render_both;

    fn dwell() -> DwellDetail {
        DwellDetail {
            title: "U1 — series 1, cycle 1".into(),
            samples: (0..120)
                .map(|k| (f64::from(k), -28.78 + 250.0 * (1.7 * f64::from(k)).sin()))
                .collect(),
            preaverage_s: 60.0,
            time_label: "time from dwell start (s)".into(),
            value_dph: -28.78,
            raw_std_dph: Some(176.0),
            reduced_std_dph: Some(0.5),
        }
    }

    #[test]
    fn renders_raw_and_pre_averaged_panels() {
        let svg = render_both(&dwell());
        assert!(svg.contains("after 60 s pre-averaging"));
        assert!(svg.contains("-28.7800"));
    }

    #[test]
    fn a_dwell_shorter_than_the_window_still_draws_and_says_so() {
        let mut d = dwell();
        d.samples.truncate(30);
        d.reduced_std_dph = None;
        let svg = render_both(&d);
        assert!(svg.contains("shorter than the 60 s pre-averaging window"));
        d.samples.clear();
        assert!(matches!(crate::svg(&d), Err(PlotError::NoData(_))));
    }
}
