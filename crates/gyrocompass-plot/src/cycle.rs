//! A whole cycle as a time series (the paper's Fig. 3): every dwell shaded and labelled (repeats
//! primed: U1′, U1″), moves left unshaded, the dwell values drawn as levels. Two panels: the raw
//! samples at full range, and a zoom on the dwell levels where the raw samples are faint dots and
//! the pre-averaged (moving-average) series is bold — the paper's 1 s data spread ±250 °/h around
//! −28 °/h, so at full range the Earth-rate signal between positions is invisible.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::series::{envelope, finite, moving_average};
use crate::style::{self, colour, finite_range, padded, RAW};
use crate::{Figure, PlotError};

/// Raw samples are decimated to this many min/max bins per panel.
const RAW_BINS: usize = 1500;

/// One dwell of a cycle, as placed on the time axis.
#[derive(Debug, Clone, PartialEq)]
pub struct DwellSpan {
    /// The position's label (`U1`); repeats are primed on the plot.
    pub label: String,
    /// First sample time used, s.
    pub start_s: f64,
    /// Last sample time used, s.
    pub end_s: f64,
    /// The dwell value, °/h.
    pub value_dph: f64,
    /// The step repeats an earlier position of the cycle.
    pub repeat: bool,
    /// The axis is vertical (up or down).
    pub vertical: bool,
}

/// A cycle's samples and dwells.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleSeries {
    /// Caption, e.g. "Series 1, cycle 1".
    pub title: String,
    /// Every sample of the cycle, moves included: (time_s, rate_dph), in time order.
    pub samples: Vec<(f64, f64)>,
    /// The dwells in time order.
    pub dwells: Vec<DwellSpan>,
    /// Pre-averaging window of the bold series, s (the paper's 60 s).
    pub preaverage_s: f64,
    /// Description of the time axis with its unit, e.g. "time from cycle start (s)".
    pub time_label: String,
}

impl CycleSeries {
    /// Display labels: repeats of a label get one prime per earlier occurrence (U1′, U1″).
    pub fn display_labels(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.dwells.len());
        for (i, d) in self.dwells.iter().enumerate() {
            let earlier = self.dwells[..i]
                .iter()
                .filter(|e| e.label == d.label)
                .count();
            let primes = match (d.repeat || earlier > 0, earlier) {
                (false, _) | (true, 0) => String::new(),
                (true, 1) => "′".to_string(),
                (true, 2) => "″".to_string(),
                (true, n) => "′".repeat(n),
            };
            out.push(format!("{}{primes}", d.label));
        }
        out
    }

    /// The moving average of each dwell's samples (not across moves).
    fn dwell_averages(&self) -> Vec<Vec<(f64, f64)>> {
        self.dwells
            .iter()
            .map(|d| {
                let inside: Vec<(f64, f64)> = self
                    .samples
                    .iter()
                    .copied()
                    .filter(|(t, v)| *t >= d.start_s && *t <= d.end_s && v.is_finite())
                    .collect();
                // Decimated like the raw samples: a 1 kHz dwell has 10⁵ averages.
                envelope(&moving_average(&inside, self.preaverage_s), RAW_BINS / 8)
            })
            .collect()
    }
}

impl Figure for CycleSeries {
    fn size_px(&self) -> (u32, u32) {
        (1100, 760)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let samples = finite(&self.samples);
        let x = finite_range(
            samples
                .iter()
                .map(|p| p.0)
                .chain(self.dwells.iter().flat_map(|d| [d.start_s, d.end_s])),
        )
        .ok_or_else(|| PlotError::NoData("the cycle has no samples".into()))?;
        let x = padded(x, 0.01);
        let full_y = finite_range(
            samples
                .iter()
                .map(|p| p.1)
                .chain(self.dwells.iter().map(|d| d.value_dph)),
        )
        .ok_or_else(|| PlotError::NoData("the cycle has no finite rate".into()))?;
        let averages = self.dwell_averages();
        let zoom_y = finite_range(
            averages
                .iter()
                .flatten()
                .map(|p| p.1)
                .chain(self.dwells.iter().map(|d| d.value_dph)),
        )
        .unwrap_or(full_y);
        let labels = self.display_labels();
        let raw = envelope(&samples, RAW_BINS);
        let title = area.titled(&self.title, style::caption())?;
        let panels = title.split_evenly((2, 1));
        self.panel(
            &panels[0],
            "raw samples, full range",
            x,
            padded(full_y, 0.12),
            &labels,
            |chart| {
                chart
                    .draw_series(LineSeries::new(raw.iter().copied(), RAW.stroke_width(1)))?
                    .label("raw samples")
                    .legend(style::line_key(RAW));
                Ok(())
            },
        )?;
        // Room below the lowest level for the legend (lower right), a little above for labels.
        let (zlo, zhi) = padded(zoom_y, 0.2);
        let zlo = zlo - 0.45 * (zhi - zlo);
        let faint: Vec<(f64, f64)> = raw
            .iter()
            .copied()
            .filter(|p| p.1 >= zlo && p.1 <= zhi)
            .collect();
        let preaverage_s = self.preaverage_s;
        self.panel(
            &panels[1],
            &format!("zoom on the dwell levels: raw faint, {preaverage_s} s moving average bold"),
            x,
            (zlo, zhi),
            &labels,
            |chart| {
                chart
                    .draw_series(
                        faint
                            .iter()
                            .map(|&p| Circle::new(p, 1, RAW.mix(0.5).filled())),
                    )?
                    .label("raw samples (in range)")
                    .legend(style::dot_key(RAW.filled(), 2));
                let bold = colour(0);
                for (i, avg) in averages.iter().enumerate() {
                    let series = chart
                        .draw_series(LineSeries::new(avg.iter().copied(), bold.stroke_width(3)))?;
                    if i == 0 {
                        series
                            .label(format!("{preaverage_s} s moving average"))
                            .legend(style::line_key(bold.stroke_width(3)));
                    }
                }
                Ok(())
            },
        )
    }
}

/// The chart type of one cycle panel.
type CycleChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

impl CycleSeries {
    /// One panel: shading and labels of the dwells, `data` on top, the dwell levels, a legend.
    #[allow(clippy::too_many_arguments)]
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
        labels: &[String],
        data: impl FnOnce(&mut CycleChart<'_, DB>) -> Result<(), PlotError>,
    ) -> Result<(), PlotError> {
        let mut chart = ChartBuilder::on(area)
            .caption(caption, style::note(style::LABEL_PX))
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(75)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .light_line_style(style::LIGHT_GRID)
            .disable_x_mesh()
            .x_label_formatter(&style::linear_tick)
            .y_label_formatter(&style::linear_tick)
            .x_desc(&self.time_label)
            .y_desc("rate (°/h)")
            .axis_desc_style(style::note(style::LABEL_PX))
            .draw()?;
        let horizontal = colour(5).mix(0.18);
        let vertical = colour(4).mix(0.25);
        for d in &self.dwells {
            let fill = if d.vertical { vertical } else { horizontal };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(d.start_s, y0), (d.end_s, y1)],
                fill.filled(),
            )))?;
        }
        let label_style = style::note(13).pos(Pos::new(HPos::Center, VPos::Top));
        chart.draw_series(self.dwells.iter().zip(labels).map(|(d, l)| {
            Text::new(
                l.clone(),
                (0.5 * (d.start_s + d.end_s), y1 - 0.02 * (y1 - y0)),
                label_style.clone(),
            )
        }))?;
        let level = colour(1);
        chart
            .draw_series(self.dwells.iter().map(|d| {
                PathElement::new(
                    [(d.start_s, d.value_dph), (d.end_s, d.value_dph)],
                    level.stroke_width(2),
                )
            }))?
            .label("dwell value")
            .legend(style::line_key(level.stroke_width(2)));
        // The data go over the levels, so the bold moving average stays visible on its level.
        data(&mut chart)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x0, y0)],
                horizontal.filled(),
            )))?
            .label("horizontal dwell")
            .legend(style::box_key(horizontal.filled()));
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x0, y0)],
                vertical.filled(),
            )))?
            .label("vertical dwell")
            .legend(style::box_key(vertical.filled()));
        style::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::render_both;

    /// A paper-like cycle: 1 Hz, 8 dwells of 120 s with 10 s moves, ±250 °/h ripple.
    pub fn paper_like() -> CycleSeries {
        let seq = [
            ("U1", 0.0, false, false),
            ("U2", -40.0, false, false),
            ("U3", -47.0, false, false),
            ("U4", -36.0, false, false),
            ("U1", -28.8, true, false),
            ("U5", -23.0, false, true),
            ("U6", -52.6, false, true),
            ("U1", -28.8, true, false),
        ];
        let mut samples = Vec::new();
        let mut dwells = Vec::new();
        let mut t = 0.0;
        for (i, (label, value, repeat, vertical)) in seq.iter().enumerate() {
            let value = if i == 0 { -28.8 } else { *value };
            let start = t;
            for k in 0..120 {
                let ripple = 250.0 * (1.7 * f64::from(k)).sin();
                samples.push((t, value + ripple));
                t += 1.0;
            }
            dwells.push(DwellSpan {
                label: label.to_string(),
                start_s: start,
                end_s: t - 1.0,
                value_dph: value,
                repeat: *repeat,
                vertical: *vertical,
            });
            for _ in 0..10 {
                samples.push((t, 0.0));
                t += 1.0;
            }
        }
        CycleSeries {
            title: "Series 1, cycle 1".into(),
            samples,
            dwells,
            preaverage_s: 60.0,
            time_label: "time (s)".into(),
        }
    }

    #[test]
    fn repeats_are_primed() {
        assert_eq!(
            paper_like().display_labels(),
            ["U1", "U2", "U3", "U4", "U1′", "U5", "U6", "U1″"]
        );
    }

    #[test]
    fn renders_both_panels_with_labels() {
        let svg = render_both(&paper_like());
        for label in [
            "U1′",
            "U1″",
            "U5",
            "U6",
            "time (s)",
            "rate (°/h)",
            "moving average",
        ] {
            assert!(svg.contains(label), "missing {label}");
        }
    }

    #[test]
    fn an_empty_cycle_is_a_typed_error() {
        let mut c = paper_like();
        c.samples.clear();
        c.dwells.clear();
        assert!(matches!(crate::svg(&c), Err(PlotError::NoData(_))));
    }
}
