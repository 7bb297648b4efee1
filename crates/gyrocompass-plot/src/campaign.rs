//! A quantity per cycle over a campaign: every cycle's value with its 1σ bar, each series' mean
//! as a line with a ±1σ band over the cycles of that series, and reference values (the known
//! latitude, the campaign mean) as dashed lines. Several sets share one chart (latitude by eq. 3
//! and eq. 12; horizontal and vertical bias or scale) and are offset a little along x.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::{self, colour, finite_range, padded, Key, StripEntry};
use crate::{Figure, PlotError};

/// One cycle's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CampaignPoint {
    /// Cycle number in campaign order, from 1 (the x axis).
    pub cycle: usize,
    /// Series (power-on) number, from 1.
    pub series: usize,
    /// The value, in the chart's unit.
    pub value: f64,
    /// Its 1σ, if known.
    pub sigma: Option<f64>,
}

/// A series' mean and spread over its cycles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesBand {
    /// Series number, from 1.
    pub series: usize,
    /// First and last cycle (campaign order) of the series.
    pub cycles: (usize, usize),
    /// Mean over the series.
    pub mean: f64,
    /// Standard deviation over the series.
    pub std: Option<f64>,
}

/// One quantity drawn on the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignSet {
    /// Legend name, e.g. "φ eq. 3".
    pub name: String,
    /// Values per cycle.
    pub points: Vec<CampaignPoint>,
    /// Per-series means and bands.
    pub bands: Vec<SeriesBand>,
}

/// A horizontal reference line.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Legend text, e.g. "known latitude 50.429°".
    pub label: String,
    /// The value, in the chart's unit.
    pub value: f64,
}

/// A campaign chart.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignChart {
    /// Caption.
    pub title: String,
    /// Y-axis description with its unit, e.g. "azimuth A (°)".
    pub y_label: String,
    /// The quantities.
    pub sets: Vec<CampaignSet>,
    /// Reference lines.
    pub references: Vec<Reference>,
}

/// Size of the plot itself, px; the legend gets a strip of its own below it.
const PLOT_PX: (u32, u32) = (900, 520);

impl CampaignChart {
    /// The legend entries in drawing order: (text, colour, key).
    fn legend(&self) -> Vec<StripEntry> {
        let sets = self.sets.iter().enumerate().map(|(i, set)| {
            let bars = set
                .points
                .iter()
                .any(|p| p.sigma.is_some_and(f64::is_finite));
            let text = match (bars, set.bands.is_empty()) {
                (true, true) => format!("{} (bar: 1σ)", set.name),
                (true, false) => format!("{} (bar: 1σ; band: series mean ± 1σ)", set.name),
                (false, true) => set.name.clone(),
                (false, false) => format!("{} (band: series mean ± 1σ)", set.name),
            };
            (text, colour(i).to_rgba(), Key::Dot)
        });
        let references = self
            .references
            .iter()
            .enumerate()
            .map(|(i, r)| (r.label.clone(), reference_colour(i), Key::Dashed));
        sets.chain(references).collect()
    }

    /// Height of the legend strip, px.
    fn legend_px(&self) -> u32 {
        style::strip_px(self.legend().len())
    }
}

/// Colour of the `i`-th reference line.
fn reference_colour(i: usize) -> RGBAColor {
    colour(6 - i.min(1) * 3).mix(0.8)
}

impl Figure for CampaignChart {
    fn size_px(&self) -> (u32, u32) {
        (PLOT_PX.0, PLOT_PX.1 + self.legend_px())
    }

    fn draw<DB: DrawingBackend>(&self, whole: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let (area, legend) = whole.split_vertically(PLOT_PX.1);
        let area = &area;
        let points = || {
            self.sets
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| p.value.is_finite())
        };
        let last_cycle = points()
            .map(|p| p.cycle)
            .chain(
                self.sets
                    .iter()
                    .flat_map(|s| s.bands.iter().map(|b| b.cycles.1)),
            )
            .max()
            .ok_or_else(|| PlotError::NoData(format!("{}: no finite values", self.title)))?;
        let y = finite_range(
            points()
                .flat_map(|p| {
                    let s = p.sigma.filter(|s| s.is_finite()).unwrap_or(0.0);
                    [p.value - s, p.value + s]
                })
                .chain(self.sets.iter().flat_map(|s| {
                    s.bands.iter().flat_map(|b| {
                        let s = b.std.filter(|s| s.is_finite()).unwrap_or(0.0);
                        [b.mean - s, b.mean + s]
                    })
                }))
                .chain(self.references.iter().map(|r| r.value)),
        )
        .ok_or_else(|| PlotError::NoData(format!("{}: no finite values", self.title)))?;
        let (y0, y1) = padded(y, 0.12);
        let (x0, x1) = (0.4, last_cycle as f64 + 0.6);
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, style::caption())
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .light_line_style(style::LIGHT_GRID)
            .x_labels(last_cycle.min(20) + 1)
            .x_label_formatter(&style::cycle_tick)
            .y_label_formatter(&style::linear_tick)
            .x_desc("cycle (campaign order)")
            .y_desc(&self.y_label)
            .axis_desc_style(style::note(style::LABEL_PX))
            .draw()?;
        let n = self.sets.len().max(1) as f64;
        for (i, set) in self.sets.iter().enumerate() {
            let c = colour(i);
            let offset = if n > 1.0 {
                (i as f64 - (n - 1.0) / 2.0) * 0.12
            } else {
                0.0
            };
            for b in set.bands.iter().filter(|b| b.mean.is_finite()) {
                let (a, z) = (b.cycles.0 as f64 - 0.35, b.cycles.1 as f64 + 0.35);
                if let Some(s) = b.std.filter(|s| s.is_finite() && *s > 0.0) {
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(a, b.mean - s), (z, b.mean + s)],
                        c.mix(0.12).filled(),
                    )))?;
                }
                chart.draw_series(std::iter::once(PathElement::new(
                    [(a, b.mean), (z, b.mean)],
                    c.mix(0.8).stroke_width(2),
                )))?;
            }
            let finite: Vec<&CampaignPoint> =
                set.points.iter().filter(|p| p.value.is_finite()).collect();
            chart.draw_series(finite.iter().filter_map(|p| {
                let s = p.sigma.filter(|s| s.is_finite())?;
                Some(ErrorBar::new_vertical(
                    p.cycle as f64 + offset,
                    p.value - s,
                    p.value,
                    p.value + s,
                    c.stroke_width(1),
                    8,
                ))
            }))?;
            chart.draw_series(
                finite
                    .iter()
                    .map(|p| Circle::new((p.cycle as f64 + offset, p.value), 4, c.filled())),
            )?;
        }
        for (i, r) in self.references.iter().enumerate() {
            chart.draw_series(DashedLineSeries::new(
                [(x0, r.value), (x1, r.value)],
                8,
                5,
                reference_colour(i).stroke_width(2),
            ))?;
        }
        style::draw_strip(&legend, &self.legend())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::render_both;

    fn latitude() -> CampaignChart {
        let pts = |base: f64| -> Vec<CampaignPoint> {
            (1..=6)
                .map(|c| CampaignPoint {
                    cycle: c,
                    series: 1 + (c - 1) / 3,
                    value: base + 0.3 * (c as f64).sin(),
                    sigma: Some(0.2),
                })
                .collect()
        };
        let bands = |m: f64| {
            vec![
                SeriesBand {
                    series: 1,
                    cycles: (1, 3),
                    mean: m,
                    std: Some(0.3),
                },
                SeriesBand {
                    series: 2,
                    cycles: (4, 6),
                    mean: m + 0.2,
                    std: Some(0.1),
                },
            ]
        };
        CampaignChart {
            title: "Latitude per cycle".into(),
            y_label: "latitude φ (°)".into(),
            sets: vec![
                CampaignSet {
                    name: "φ eq. 3".into(),
                    points: pts(56.0),
                    bands: bands(56.0),
                },
                CampaignSet {
                    name: "φ eq. 12".into(),
                    points: pts(50.4),
                    bands: bands(50.4),
                },
            ],
            references: vec![Reference {
                label: "known latitude 50.429°".into(),
                value: 50.429,
            }],
        }
    }

    #[test]
    fn renders_sets_bands_and_references() {
        let svg = render_both(&latitude());
        for s in [
            "φ eq. 3",
            "φ eq. 12",
            "known latitude",
            "latitude φ (°)",
            "cycle (campaign order)",
        ] {
            assert!(svg.contains(s), "missing {s}");
        }
    }

    #[test]
    fn the_legend_sits_below_the_plot_area() {
        let c = latitude();
        let (_, h) = c.size_px();
        assert_eq!(h, PLOT_PX.1 + c.legend_px());
        let svg = crate::svg(&c).expect("svg");
        // Every legend text is drawn in the strip below the plot (y > the plot's height).
        for name in ["φ eq. 3 (bar", "φ eq. 12 (bar", "known latitude 50.429°"] {
            let at = svg.find(name).unwrap_or_else(|| panic!("missing {name}"));
            let tag = &svg[svg[..at].rfind("<text").expect("text tag")..at];
            let y: f64 = tag
                .split("y=\"")
                .nth(1)
                .and_then(|r| r.split('"').next())
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("no y in {tag}"));
            assert!(y > f64::from(PLOT_PX.1), "{name} at y = {y}");
        }
    }

    #[test]
    fn the_legend_mentions_bars_only_for_sets_that_have_them() {
        let mut c = latitude();
        for p in &mut c.sets[0].points {
            p.sigma = None;
        }
        let svg = crate::svg(&c).expect("svg");
        assert!(svg.contains("φ eq. 3 (band: series mean ± 1σ)"));
        assert!(svg.contains("φ eq. 12 (bar: 1σ; band"));
    }

    #[test]
    fn no_finite_value_is_a_typed_error() {
        let mut c = latitude();
        for s in &mut c.sets {
            s.bands.clear();
            for p in &mut s.points {
                p.value = f64::NAN;
            }
        }
        c.references.clear();
        assert!(matches!(crate::svg(&c), Err(PlotError::NoData(_))));
    }
}
