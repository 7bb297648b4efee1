//! Measured tilt over a campaign: each dwell's sensing-axis elevation as the tilt sensor
//! measured it, less the nominal elevation of its cyclogram position (zero on a level table),
//! with the cycle's tilt fit at the dwell and its 1σ where there is one; below it, the axis's
//! level azimuth offset from its nominal table angle for the horizontal dwells.
//!
//! One figure for the whole campaign rather than one per cycle: the tilt and its creep are
//! campaign-scale (they are what sets power-ons apart), and a position's colour follows it
//! from cycle to cycle. Within a cycle the dwells are spread along x in cyclogram order.
//! Each panel is in arcseconds or degrees as its values need ([`crate::style::angle_unit`]).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::{self, colour, finite_range, padded, Key, StripEntry};
use crate::{Figure, PlotError};

/// One dwell's sensing axis as measured, relative to its nominal direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltDwell {
    /// Cycle number in campaign order, from 1.
    pub cycle: usize,
    /// The dwell's place in its cycle, from 0 (cyclogram order).
    pub slot: usize,
    /// The dwell's position: an index into [`TiltChart::positions`] (its colour).
    pub position: usize,
    /// Elevation from the dwell's own reading (an along accelerometer less its fitted bias, or
    /// an inclinometer's frame) less the nominal elevation, degrees.
    pub measured_offset_deg: Option<f64>,
    /// Elevation of the axis in the cycle's fitted tilt plane less the nominal, degrees.
    pub fitted_offset_deg: Option<f64>,
    /// 1σ of `fitted_offset_deg`, degrees.
    pub fitted_sigma_deg: Option<f64>,
    /// Level azimuth angle of the axis less its nominal table angle, degrees (horizontal
    /// dwells).
    pub azimuth_offset_deg: Option<f64>,
}

/// The measured tilt of a campaign's dwells.
#[derive(Debug, Clone, PartialEq)]
pub struct TiltChart {
    /// Caption.
    pub title: String,
    /// What the dwell's own reading is, for the legend, e.g. "accelerometer" (short: a legend
    /// column is ~40 characters).
    pub measured_by: String,
    /// What the fit is, for the legend, e.g. "cycle's tilt fit".
    pub fitted_by: String,
    /// Legend names of the positions (e.g. the cyclogram's labels).
    pub positions: Vec<String>,
    /// Dwells per cycle: the spacing of the slots along x.
    pub slots: usize,
    /// The dwells.
    pub dwells: Vec<TiltDwell>,
}

/// Width and height of the elevation panel, px.
const ELEVATION_PX: (u32, u32) = (900, 420);

/// Height of the azimuth panel, px.
const AZIMUTH_PX: u32 = 240;

/// Black, for the marker kinds in the legend.
const INK: RGBColor = RGBColor(0, 0, 0);

impl TiltChart {
    /// Whether any dwell has a finite azimuth offset (the lower panel).
    fn has_azimuth(&self) -> bool {
        self.dwells
            .iter()
            .any(|d| d.azimuth_offset_deg.is_some_and(f64::is_finite))
    }

    /// Whether any dwell has a finite measured or fitted elevation.
    fn has(&self, value: fn(&TiltDwell) -> Option<f64>) -> bool {
        self.dwells
            .iter()
            .any(|d| value(d).is_some_and(f64::is_finite))
    }

    /// The legend entries: positions, then marker kinds, then the nominal.
    fn legend(&self) -> Vec<StripEntry> {
        let used = |p: usize| self.dwells.iter().any(|d| d.position == p);
        let mut out: Vec<StripEntry> = self
            .positions
            .iter()
            .enumerate()
            .filter(|(p, _)| used(*p))
            .map(|(p, name)| (name.clone(), colour(p).to_rgba(), Key::Dot))
            .collect();
        if self.has(|d| d.measured_offset_deg) {
            out.push((
                format!("filled: {}, per dwell", self.measured_by),
                INK.to_rgba(),
                Key::Dot,
            ));
        }
        if self.has(|d| d.fitted_offset_deg) {
            let bars = self
                .dwells
                .iter()
                .any(|d| d.fitted_sigma_deg.is_some_and(f64::is_finite));
            out.push((
                format!(
                    "open: {}{}",
                    self.fitted_by,
                    if bars { " (bar: 1σ)" } else { "" }
                ),
                INK.to_rgba(),
                Key::Ring,
            ));
        }
        out.push((
            "nominal (the cyclogram's direction)".to_string(),
            INK.mix(0.6),
            Key::Dashed,
        ));
        out
    }

    /// x of a dwell: its cycle, spread over ±0.4 by its slot.
    fn x(&self, d: &TiltDwell) -> f64 {
        let slots = self.slots.max(d.slot + 1) as f64;
        d.cycle as f64 - 0.4 + 0.8 * (d.slot as f64 + 0.5) / slots
    }
}

/// One kind of marker on a panel: `value(d)` of every dwell with its bar `sigma(d)`, hollow or
/// filled.
struct Series<'a> {
    value: &'a dyn Fn(&TiltDwell) -> Option<f64>,
    sigma: &'a dyn Fn(&TiltDwell) -> Option<f64>,
    filled: bool,
}

impl Figure for TiltChart {
    fn size_px(&self) -> (u32, u32) {
        let azimuth = if self.has_azimuth() { AZIMUTH_PX } else { 0 };
        (
            ELEVATION_PX.0,
            ELEVATION_PX.1 + azimuth + style::strip_px(self.legend().len()),
        )
    }

    fn draw<DB: DrawingBackend>(&self, whole: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let azimuth = if self.has_azimuth() { AZIMUTH_PX } else { 0 };
        let (plots, legend) = whole.split_vertically(ELEVATION_PX.1 + azimuth);
        let (top, bottom) = plots.split_vertically(ELEVATION_PX.1);
        let measured = |d: &TiltDwell| d.measured_offset_deg;
        let fitted = |d: &TiltDwell| d.fitted_offset_deg;
        let sigma = |d: &TiltDwell| d.fitted_sigma_deg;
        let none = |_: &TiltDwell| None;
        self.panel(
            &top,
            &self.title,
            "elevation − nominal",
            &[
                Series {
                    value: &fitted,
                    sigma: &sigma,
                    filled: false,
                },
                Series {
                    value: &measured,
                    sigma: &none,
                    filled: true,
                },
            ],
        )?;
        if azimuth > 0 {
            let offset = |d: &TiltDwell| d.azimuth_offset_deg;
            self.panel(
                &bottom,
                "level azimuth offset of the horizontal dwells",
                "θ level − θ nominal",
                &[Series {
                    value: &offset,
                    sigma: &none,
                    filled: true,
                }],
            )?;
        }
        style::draw_strip(&legend, &self.legend())
    }
}

impl TiltChart {
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        quantity: &str,
        series: &[Series<'_>],
    ) -> Result<(), PlotError> {
        let values = || {
            self.dwells.iter().flat_map(|d| {
                series.iter().filter_map(move |s| {
                    let v = (s.value)(d).filter(|v| v.is_finite())?;
                    Some((d, v, (s.sigma)(d).filter(|s| s.is_finite()), s.filled))
                })
            })
        };
        let extent = finite_range(values().flat_map(|(_, v, s, _)| {
            let s = s.unwrap_or(0.0);
            [v - s, v + s]
        }))
        .ok_or_else(|| PlotError::NoData(format!("{caption}: no measured direction")))?;
        let (factor, unit) = style::angle_unit(extent.0.abs().max(extent.1.abs()));
        let (y0, y1) = padded((extent.0.min(0.0), extent.1.max(0.0)), 0.1);
        let (y0, y1) = (y0 * factor, y1 * factor);
        let last = self.dwells.iter().map(|d| d.cycle).max().unwrap_or(1);
        let (x0, x1) = (0.5, last as f64 + 0.5);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, style::caption())
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .light_line_style(style::LIGHT_GRID)
            .x_labels(last.min(20) + 1)
            .x_label_formatter(&style::cycle_tick)
            .y_label_formatter(&style::linear_tick)
            .x_desc("cycle (campaign order; its dwells in cyclogram order)")
            .y_desc(format!("{quantity} ({unit})"))
            .axis_desc_style(style::note(style::LABEL_PX))
            .draw()?;
        chart.draw_series(DashedLineSeries::new(
            [(x0, 0.0), (x1, 0.0)],
            8,
            5,
            INK.mix(0.6).stroke_width(1),
        ))?;
        for (d, v, s, filled) in values() {
            let c = colour(d.position);
            let x = self.x(d);
            if let Some(s) = s.filter(|s| *s > 0.0) {
                chart.draw_series(std::iter::once(ErrorBar::new_vertical(
                    x,
                    (v - s) * factor,
                    v * factor,
                    (v + s) * factor,
                    c.stroke_width(1),
                    6,
                )))?;
            }
            let style = if filled {
                c.filled()
            } else {
                c.stroke_width(1)
            };
            let radius = if filled { 3 } else { 5 };
            chart.draw_series(std::iter::once(Circle::new((x, v * factor), radius, style)))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::render_both;

    /// Two cycles of the paper's cyclogram on a table tilted 0.211°, 0.301° (cvg43-paper),
    /// accelerometers: U1…U1″ measured, all fitted.
    fn chart() -> TiltChart {
        let (tx, ty) = (0.211_f64, 0.301_f64);
        let tau = tx.hypot(ty);
        // (position, θ, vertical sign)
        let steps = [
            (0, 0.0, 0.0),
            (1, 90.0, 0.0),
            (2, 180.0, 0.0),
            (3, 270.0, 0.0),
            (0, 0.0, 0.0),
            (4, 0.0, 1.0),
            (5, 0.0, -1.0),
            (0, 0.0, 0.0),
        ];
        let mut dwells = Vec::new();
        for cycle in 1..=2 {
            for (slot, &(position, theta, up)) in steps.iter().enumerate() {
                let t: f64 = f64::to_radians(theta);
                let horizontal = up == 0.0;
                let plane = if horizontal {
                    -(tx * t.cos() + ty * t.sin())
                } else {
                    -up * tau
                };
                dwells.push(TiltDwell {
                    cycle,
                    slot,
                    position,
                    measured_offset_deg: horizontal.then_some(plane + 0.01),
                    fitted_offset_deg: Some(plane),
                    fitted_sigma_deg: Some(0.004),
                    azimuth_offset_deg: horizontal.then_some(1e-4 * (slot as f64 - 2.0)),
                });
            }
        }
        TiltChart {
            title: "Measured sensing-axis elevation".into(),
            measured_by: "accelerometer".into(),
            fitted_by: "cycle's tilt fit".into(),
            positions: ["U1", "U2", "U3", "U4", "U5", "U6"]
                .map(String::from)
                .to_vec(),
            slots: 8,
            dwells,
        }
    }

    #[test]
    fn renders_both_panels_with_units_by_scale() {
        let c = chart();
        let svg = render_both(&c);
        for s in [
            "Measured sensing-axis elevation",
            // ±0.37°: degrees; the azimuth offsets of 10⁻⁴°: arcseconds.
            "elevation − nominal (°)",
            "θ level − θ nominal (arcsec)",
            "level azimuth offset of the horizontal dwells",
            "filled: accelerometer, per dwell",
            "open: cycle",
            "s tilt fit (bar: 1σ)",
            "nominal (the cyclogram",
            "U6",
        ] {
            assert!(svg.contains(s), "missing {s}");
        }
        assert_eq!(
            c.size_px(),
            (900, ELEVATION_PX.1 + AZIMUTH_PX + style::strip_px(9))
        );
    }

    #[test]
    fn a_small_tilt_is_drawn_in_arcseconds_and_without_fit_or_azimuth() {
        let mut c = chart();
        for d in &mut c.dwells {
            d.measured_offset_deg = d.fitted_offset_deg.map(|v| v / 100.0);
            d.fitted_offset_deg = None;
            d.fitted_sigma_deg = None;
            d.azimuth_offset_deg = None;
        }
        let svg = crate::svg(&c).unwrap();
        assert!(svg.contains("elevation − nominal (arcsec)"));
        assert!(!svg.contains("open:") && !svg.contains("azimuth offset"));
        assert_eq!(c.size_px().1, ELEVATION_PX.1 + style::strip_px(8));
    }

    #[test]
    fn dwells_spread_within_their_cycle() {
        let c = chart();
        let xs: Vec<f64> = c.dwells.iter().map(|d| c.x(d)).collect();
        assert!((xs[0] - 0.65).abs() < 1e-12 && (xs[7] - 1.35).abs() < 1e-12);
        assert!(xs.windows(2).all(|w| w[0] < w[1]));
        assert!((xs[8] - 1.65).abs() < 1e-12);
    }

    #[test]
    fn no_finite_direction_is_a_typed_error() {
        let mut c = chart();
        for d in &mut c.dwells {
            d.measured_offset_deg = None;
            d.fitted_offset_deg = Some(f64::NAN);
        }
        assert!(matches!(crate::svg(&c), Err(PlotError::NoData(_))));
    }
}
