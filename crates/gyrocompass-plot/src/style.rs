//! Colours, fonts and axis-range helpers shared by the figures.

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::RGBColor;

use crate::PlotError;

/// A pixel position on the backend, (x, y).
type BackendCoord = (i32, i32);

/// Font family of every text (the bundled DejaVu Sans is registered under this name).
pub const FAMILY: &str = "sans-serif";

/// Caption font size, px.
pub const CAPTION_PX: u32 = 18;

/// Axis-description font size, px.
pub const LABEL_PX: u32 = 14;

/// A colour-blind-friendly palette (Okabe & Ito 2008).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// The `i`-th palette colour, cycling.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The minor grid: lighter than plotters' default so that dense minor lines stay background.
pub const LIGHT_GRID: RGBColor = RGBColor(242, 242, 242);

/// Grey for raw samples drawn faintly.
pub const RAW: RGBColor = RGBColor(150, 150, 150);

/// Caption style.
pub fn caption() -> TextStyle<'static> {
    (FAMILY, CAPTION_PX).into_font().into()
}

/// Style of in-plot annotations.
pub fn note(px: u32) -> TextStyle<'static> {
    (FAMILY, px).into_font().into()
}

/// The finite minimum and maximum of `values`, or `None` if there are none.
pub fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Pads a range by `fraction` of its width each side; a zero-width range gets a width of its own
/// magnitude (or 1) so that plotters can draw an axis.
pub fn padded((lo, hi): (f64, f64), fraction: f64) -> (f64, f64) {
    let width = hi - lo;
    if width > 0.0 {
        (lo - fraction * width, hi + fraction * width)
    } else {
        let half = if lo.abs() > 0.0 { 0.05 * lo.abs() } else { 0.5 };
        (lo - half, hi + half)
    }
}

/// A tick label on a linear axis: the shortest decimal of the tick value (`200`, not `200.0`;
/// `0.25`, not `0.250000`), with an exponent only for magnitudes below 10⁻⁴ or from 10⁷ on.
pub fn linear_tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() < 1e-4 || v.abs() >= 1e7 {
        let s = format!("{v:.3e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    // Ticks are round numbers; six decimals remove the binary noise (0.30000000000000004).
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// A tick label on a cycle axis: whole cycle numbers from 1, nothing between them.
pub fn cycle_tick(x: &f64) -> String {
    if (x - x.round()).abs() < 1e-6 && *x >= 1.0 {
        format!("{x:.0}")
    } else {
        String::new()
    }
}

/// A legend key: a short line in `style`.
pub fn line_key(
    style: impl Into<ShapeStyle>,
) -> impl Fn(BackendCoord) -> PathElement<BackendCoord> {
    let style = style.into();
    move |(x, y)| PathElement::new([(x, y), (x + 18, y)], style)
}

/// A legend key: a small filled box in `style`.
pub fn box_key(style: impl Into<ShapeStyle>) -> impl Fn(BackendCoord) -> Rectangle<BackendCoord> {
    let style = style.into();
    move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], style)
}

/// A legend key: a dot of `radius_px` in `style`.
pub fn dot_key(
    style: impl Into<ShapeStyle>,
    radius_px: u32,
) -> impl Fn(BackendCoord) -> Circle<BackendCoord, u32> {
    let style = style.into();
    move |(x, y)| Circle::new((x + 9, y), radius_px, style)
}

/// Draws the legend of a chart at `position` in the house style.
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(note(12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;
    Ok(())
}

/// Legend entries per row of a legend strip below a plot.
pub const STRIP_COLUMNS: usize = 3;

/// Height of one row of a legend strip, px.
pub const STRIP_ROW_PX: u32 = 22;

/// How an entry of a legend strip is keyed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// A dot with a vertical bar (a value with its 1σ).
    Dot,
    /// A dashed line (a reference).
    Dashed,
    /// A solid line.
    Line,
    /// A filled box (a band).
    Band,
    /// A hollow circle with a vertical bar (a fitted value with its 1σ).
    Ring,
}

/// One entry of a legend strip: text, colour, key.
pub type StripEntry = (String, RGBAColor, Key);

/// Height of the legend strip of `entries` entries in [`STRIP_COLUMNS`] columns, px.
pub fn strip_px(entries: usize) -> u32 {
    entries.div_ceil(STRIP_COLUMNS) as u32 * STRIP_ROW_PX + 10
}

/// Draws a legend into its own strip below the plot area, so that it never hides data.
pub fn draw_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[StripEntry],
) -> Result<(), PlotError> {
    let (width, _) = area.dim_in_pixel();
    let column_px = (width as i32 - 20) / STRIP_COLUMNS as i32;
    for (k, (text, c, key)) in entries.iter().enumerate() {
        let x = 10 + (k % STRIP_COLUMNS) as i32 * column_px;
        let y = 12 + (k / STRIP_COLUMNS) as i32 * STRIP_ROW_PX as i32;
        match key {
            Key::Dot => {
                area.draw(&PathElement::new(
                    [(x + 9, y - 7), (x + 9, y + 7)],
                    c.stroke_width(1),
                ))?;
                area.draw(&Circle::new((x + 9, y), 4, c.filled()))?;
            }
            Key::Dashed => {
                for a in [0, 10] {
                    area.draw(&PathElement::new(
                        [(x + a, y), (x + a + 7, y)],
                        c.stroke_width(2),
                    ))?;
                }
            }
            Key::Line => {
                area.draw(&PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)))?;
            }
            Key::Ring => {
                area.draw(&PathElement::new(
                    [(x + 9, y - 8), (x + 9, y + 8)],
                    c.stroke_width(1),
                ))?;
                area.draw(&Circle::new((x + 9, y), 5, c.stroke_width(1)))?;
            }
            Key::Band => {
                area.draw(&Rectangle::new([(x, y - 5), (x + 18, y + 5)], c.filled()))?;
            }
        }
        let style = note(12).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(text.as_str(), (x + 24, y), style))?;
    }
    Ok(())
}

/// An angle axis's unit chosen by the scale of the values: arcseconds when every magnitude is
/// below `ARCSEC_BELOW_DEG`, degrees otherwise. Returns (factor from degrees, unit for the
/// axis label: `arcsec`, written out because ″ and ° look alike at label size, or `°`).
pub fn angle_unit(max_abs_deg: f64) -> (f64, &'static str) {
    if max_abs_deg < ARCSEC_BELOW_DEG {
        (3600.0, "arcsec")
    } else {
        (1.0, "°")
    }
}

/// Magnitudes below this (degrees) are drawn in arcseconds (0.1° = 360″).
pub const ARCSEC_BELOW_DEG: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_ignores_non_finite_values() {
        assert_eq!(
            finite_range([f64::NAN, 2.0, -1.0, f64::INFINITY]),
            Some((-1.0, 2.0))
        );
        assert_eq!(finite_range([f64::NAN]), None);
    }

    #[test]
    fn linear_ticks_are_the_shortest_decimal() {
        assert_eq!(linear_tick(&200.0), "200");
        assert_eq!(linear_tick(&-37.5), "-37.5");
        assert_eq!(linear_tick(&0.30000000000000004), "0.3");
        assert_eq!(linear_tick(&0.0), "0");
        assert_eq!(linear_tick(&-1e-12), "-1e-12");
        assert_eq!(linear_tick(&2.5e-5), "2.5e-5");
        assert_eq!(linear_tick(&3e8), "3e8");
    }

    #[test]
    fn cycle_ticks_are_whole_cycles() {
        assert_eq!(cycle_tick(&3.0), "3");
        assert_eq!(cycle_tick(&2.5), "");
        assert_eq!(cycle_tick(&0.0), "");
    }

    #[test]
    fn padding_widens_degenerate_ranges() {
        assert_eq!(padded((0.0, 10.0), 0.1), (-1.0, 11.0));
        let (lo, hi) = padded((20.0, 20.0), 0.1);
        assert!(lo < 20.0 && hi > 20.0);
        let (lo, hi) = padded((0.0, 0.0), 0.1);
        assert!(lo < 0.0 && hi > 0.0);
    }

    #[test]
    fn small_angles_are_in_arcseconds() {
        assert_eq!(angle_unit(0.05), (3600.0, "arcsec"));
        assert_eq!(angle_unit(0.1), (1.0, "°"));
        assert_eq!(angle_unit(2.0), (1.0, "°"));
        assert_eq!(strip_px(1), STRIP_ROW_PX + 10);
        assert_eq!(strip_px(4), 2 * STRIP_ROW_PX + 10);
    }
}
