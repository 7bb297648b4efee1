//! Plots of gyrocompass data as SVG and PNG, from plain data.
//!
//! Every figure is a plain struct of numbers and labels (no dependency on the pipeline's report
//! types), so any command can draw one: [`CycleSeries`] (a whole cycle as a time series with its
//! dwells shaded, labelled and drawn as levels, plus a zoomed view for when the ripple dwarfs the
//! Earth rate), [`DwellDetail`] (one dwell raw and pre-averaged, with its value and spreads),
//! [`CampaignChart`] (a quantity per cycle with 1σ bars, per-series means and bands and reference
//! values), [`AllanPlot`] (log-log Allan deviation with its confidence band and fitted noise
//! lines), [`MonteCarloPlot`] (error histograms per estimator with the predicted σ),
//! [`TiltChart`] (each dwell's sensing-axis elevation and level azimuth offset as a tilt sensor
//! measured them, against the nominal) and [`CarouselPlot`] (a carousel's rate against table
//! angle, binned, with the fitted sinusoid and the angle of its maximum, θ = −A).
//!
//! [`svg`] and [`png`] render any [`Figure`]. Text is drawn with a bundled font (DejaVu Sans,
//! `assets/DejaVuSans.ttf`, Bitstream Vera licence beside it), so PNGs render without any system
//! font installed.
//!
//! ```
//! use gyrocompass_plot::{svg, CampaignChart, CampaignPoint, CampaignSet, Reference};
//!
//! let chart = CampaignChart {
//!     title: "Azimuth per cycle".into(),
//!     y_label: "azimuth A (°)".into(),
//!     sets: vec![CampaignSet {
//!         name: "eq. 2".into(),
//!         points: vec![
//!             CampaignPoint { cycle: 1, series: 1, value: 19.1, sigma: Some(0.3) },
//!             CampaignPoint { cycle: 2, series: 1, value: 19.5, sigma: Some(0.3) },
//!         ],
//!         bands: vec![],
//!     }],
//!     references: vec![Reference { label: "mean".into(), value: 19.3 }],
//! };
//! let text = svg(&chart).unwrap();
//! assert!(text.starts_with("<svg"));
//! assert!(text.contains("Azimuth per cycle"));
//! ```

mod allan;
mod campaign;
mod carousel;
mod cycle;
mod dwell;
mod histogram;
pub mod series;
mod style;
mod tilt;

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

pub use allan::{AllanPlot, NoiseLine};
pub use campaign::{CampaignChart, CampaignPoint, CampaignSet, Reference, SeriesBand};
pub use carousel::{AngleBin, AngleBins, CarouselPlot, Sinusoid};
pub use cycle::{CycleSeries, DwellSpan};
pub use dwell::DwellDetail;
pub use histogram::{ErrorHistogram, MonteCarloPlot};
pub use tilt::{TiltChart, TiltDwell};

/// The bundled font (DejaVu Sans 2.37, Bitstream Vera licence: `assets/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure has nothing finite to draw; the message names what is missing.
    #[error("nothing to plot: {0}")]
    NoData(String),
    /// The figure's data are inconsistent (e.g. columns of different lengths).
    #[error("inconsistent plot data: {0}")]
    BadData(String),
    /// The drawing backend failed (e.g. a font could not be loaded).
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(#[from] png::EncodingError),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw(e.to_string())
    }
}

/// A figure: something that draws itself on a plotters drawing area of any backend.
pub trait Figure {
    /// Size in pixels (width, height) the figure is designed for.
    fn size_px(&self) -> (u32, u32);

    /// Draws the figure on `area` (already sized to [`Figure::size_px`]).
    ///
    /// # Errors
    /// [`PlotError::NoData`] when nothing finite is left to draw, or a backend error.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// Any of the figures, for code that handles a list of plots of different kinds.
#[derive(Debug, Clone, PartialEq)]
pub enum Plot {
    /// A cycle time series.
    Cycle(CycleSeries),
    /// One dwell in detail.
    Dwell(DwellDetail),
    /// A quantity per cycle over a campaign.
    Campaign(CampaignChart),
    /// An Allan deviation curve.
    Allan(AllanPlot),
    /// Monte Carlo error histograms.
    MonteCarlo(MonteCarloPlot),
    /// The measured sensing-axis directions of a campaign's dwells.
    Tilt(TiltChart),
    /// A carousel's rate against table angle with the fitted sinusoid.
    Carousel(CarouselPlot),
}

impl Figure for Plot {
    fn size_px(&self) -> (u32, u32) {
        match self {
            Plot::Cycle(f) => f.size_px(),
            Plot::Dwell(f) => f.size_px(),
            Plot::Campaign(f) => f.size_px(),
            Plot::Allan(f) => f.size_px(),
            Plot::MonteCarlo(f) => f.size_px(),
            Plot::Tilt(f) => f.size_px(),
            Plot::Carousel(f) => f.size_px(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        match self {
            Plot::Cycle(f) => f.draw(area),
            Plot::Dwell(f) => f.draw(area),
            Plot::Campaign(f) => f.draw(area),
            Plot::Allan(f) => f.draw(area),
            Plot::MonteCarlo(f) => f.draw(area),
            Plot::Tilt(f) => f.draw(area),
            Plot::Carousel(f) => f.draw(area),
        }
    }
}

/// Registers the bundled font as `sans-serif` (once per process).
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw(
            "the bundled font could not be loaded".into(),
        ))
    }
}

/// Renders a figure as an SVG document (starts with `<svg`, carries a `viewBox`).
///
/// # Errors
/// As [`Figure::draw`].
pub fn svg(figure: &impl Figure) -> Result<String, PlotError> {
    ensure_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, figure.size_px()).into_drawing_area();
        root.fill(&WHITE)?;
        figure.draw(&root)?;
        root.present()?;
    }
    Ok(out)
}

/// Renders a figure as a PNG image (8-bit RGB) at its design size.
///
/// # Errors
/// As [`Figure::draw`], or [`PlotError::Png`].
pub fn png(figure: &impl Figure) -> Result<Vec<u8>, PlotError> {
    ensure_font()?;
    let (w, h) = figure.size_px();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        figure.draw(&root)?;
        root.present()?;
    }
    let mut out = Vec::new();
    {
        let mut enc = ::png::Encoder::new(&mut out, w, h);
        enc.set_color(::png::ColorType::Rgb);
        enc.set_depth(::png::BitDepth::Eight);
        // Plots are flat colours and thin lines: adaptive filtering with default deflate makes
        // them ~6× smaller than the crate's defaults (the example's 22 PNGs: 10.3 → 1.6 MB) for
        // ~30 ms more each; `Best` saves 2 % more at twice the time.
        enc.set_compression(::png::Compression::Default);
        enc.set_adaptive_filter(::png::AdaptiveFilterType::Adaptive);
        let mut writer = enc.write_header()?;
        writer.write_image_data(&rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod test_support {
    //! Checks shared by the figure tests: the SVG parses as having drawn content and the PNG
    //! decodes to an image that is not blank.

    use super::*;

    /// Renders both formats and checks they are non-trivial; returns the SVG.
    pub fn render_both(figure: &impl Figure) -> String {
        let s = svg(figure).expect("svg");
        assert!(s.starts_with("<svg"), "{}", &s[..s.len().min(200)]);
        assert!(s.contains("<polyline") || s.contains("<path") || s.contains("<rect"));
        let bytes = png(figure).expect("png");
        // To look at the test figures: GYROCOMPASS_PLOT_DUMP=DIR cargo test -p gyrocompass-plot
        if let Some(dir) = std::env::var_os("GYROCOMPASS_PLOT_DUMP") {
            let name: String = figure_name(&s);
            std::fs::write(
                std::path::Path::new(&dir).join(format!("{name}.png")),
                &bytes,
            )
            .expect("dump png");
        }
        let decoder = ::png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().expect("png header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("png frame");
        let (w, h) = figure.size_px();
        assert_eq!((info.width, info.height), (w, h));
        let non_white = buf[..info.buffer_size()]
            .iter()
            .filter(|&&b| b < 200)
            .count();
        // Axes, text and data ink: well above a few stray pixels.
        assert!(non_white > 2_000, "PNG looks blank: {non_white} dark bytes");
        s
    }

    /// A file name from the first text of the SVG (the caption).
    fn figure_name(svg: &str) -> String {
        let text = svg
            .split("<text")
            .nth(1)
            .and_then(|t| t.split('>').nth(1))
            .and_then(|t| t.split('<').next())
            .unwrap_or("figure");
        text.chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect()
    }
}
