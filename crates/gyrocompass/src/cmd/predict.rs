//! `gyrocompass predict`: the analytic 1σ of azimuth and latitude of every estimator for a
//! schedule, a site and a noise model, and the Cramér–Rao bound (docs/accuracy.md).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use gyrocompass_accuracy::carousel::{self, CarouselInfo};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::predict::{self, Geometry, Prediction};

use super::accuracy_args::{cell, FormatArg, NoiseArgs, ReductionArgs};
use super::model_args::PlanSiteArgs;
use super::numbers;
use crate::exit::usage;

/// Arguments of `gyrocompass predict`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass predict --latitude 50.429 --arw 0.01
  gyrocompass predict --latitude 50.429 --azimuth 18.887 --noise fit.json --format json
  gyrocompass predict --latitude 45 --arw 0.002 --bias-instability 0.01 --cyclogram my.cyclogram.toml
  gyrocompass predict --latitude 50.429 --arw 0.01 --cyclogram examples/carousel.cyclogram.toml

The noise is a file (TOML or the JSON of `gyrocompass allan --fit --format json`) and/or the
flags, which override the file's fields. With white noise only the paper's estimator gives
docs/method.md §6: σ_A = σ_d/(√2 k_h Ω cos φ), σ_d = 60 N/√T. The Cramér–Rao bound is that of the
linear model with a horizontal and a vertical bias (one bias without vertical dwells) and the
noise covariance of the dwell values; GLS attains it.

A carousel cyclogram (`rotation = { rate_dps, start_deg, revolutions }`, e.g.
examples/carousel.cyclogram.toml) is binned into ≤ 5° of turn per bin (whole samples) with the
exact means of cos θ and sin θ; the bound is that of the bins and static dwells (docs/accuracy.md
§8): `paper` cannot run (null), `lsq-*` are per-sample least squares, `gls` is the bound. Its JSON
adds carousel {rate_dps, start_deg, revolutions, rotation_s, bins, samples_per_bin, bin_deg,
bin_sigma_dph, static_dwells}; dwell_sigma_dph[] are the static dwells'.

JSON: estimators[] {name, azimuth_sigma_deg, azimuth_sigma_secphi_deg, latitude_sigma_deg,
azimuth_sigma_over_crlb}, crlb {bias_model, azimuth_sigma_deg, azimuth_sigma_secphi_deg,
latitude_sigma_deg}, dwell_sigma_dph[], measurement_s, cycle_s, and the inputs: latitude_deg,
azimuth_deg, scale_h, scale_v, cyclogram, reduction, rate_hz, noise.

EXIT STATUS:
  0  success
  1  bad data (a noise or cyclogram file that does not parse; a schedule that cannot give azimuth)
  2  bad usage")]
pub struct PredictArgs {
    /// The site.
    #[command(flatten)]
    pub site: PlanSiteArgs,
    /// The noise.
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// Cyclogram file (default: the paper's).
    #[arg(long, value_name = "FILE.toml")]
    pub cyclogram: Option<PathBuf>,
    /// Horizontal scale factor k_h.
    #[arg(long, default_value_t = 1.0, value_name = "K", value_parser = numbers::positive)]
    pub scale_h: f64,
    /// Vertical scale factor k_v.
    #[arg(long, default_value_t = 1.0, value_name = "K", value_parser = numbers::positive)]
    pub scale_v: f64,
    /// Output sample rate, Hz.
    #[arg(long, default_value_t = 1.0, value_name = "F", value_parser = numbers::positive)]
    pub rate_hz: f64,
    /// The reduction.
    #[command(flatten)]
    pub reduction: ReductionArgs,
    /// Largest turn of one bin of a carousel's rotation, degrees (a bin holds at least one
    /// sample; the bound converges from above as the bins shrink, docs/accuracy.md §8).
    #[arg(long, default_value_t = carousel::DEFAULT_BIN_DEG, value_name = "DEG", value_parser = numbers::positive)]
    pub bin_deg: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
}

/// Runs `predict`.
pub fn run(args: PredictArgs) -> anyhow::Result<()> {
    let geometry = args.site.geometry(args.scale_h, args.scale_v)?;
    if !args.noise.any() {
        return Err(usage(
            "no noise given: use --arw, --bias-instability, --rrw, --drift or --noise FILE",
        ));
    }
    let noise = args.noise.apply(NoiseModel::default())?;
    if noise.arw_deg_per_rt_h == 0.0 && noise.rate_quantization_dph == 0.0 {
        return Err(usage(
            "the noise has no white term: give --arw (the bound needs a positive-definite covariance)",
        ));
    }
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1000.0) {
        return Err(usage("--rate-hz: must be within (0, 1000] Hz"));
    }
    args.reduction.check()?;
    let cyclogram = super::simulate::cyclogram(args.cyclogram.as_ref())?;
    let options = args.reduction.schedule(args.rate_hz);
    let (p, rotation) = if cyclogram.is_carousel() {
        let bins = carousel::BinOptions {
            bin_deg: args.bin_deg,
            ..carousel::BinOptions::default()
        };
        let c = carousel::predict_binned(&cyclogram, &noise, &geometry, &options, &bins)?;
        (c.prediction, Some(c.carousel))
    } else {
        (
            predict::predict(&cyclogram, &noise, &geometry, &options)?,
            None,
        )
    };
    crate::exit::to_stdout(|out| {
        match args.format {
            FormatArg::Json => {
                let report =
                    predict::PredictReport::new(&cyclogram, &noise, &geometry, &options, &p);
                serde_json::to_writer_pretty(
                    &mut *out,
                    &carousel::PredictDocument {
                        report,
                        carousel: rotation.as_ref(),
                    },
                )?;
                writeln!(out)?;
            }
            FormatArg::Csv => {
                writeln!(
                out,
                "name,azimuth_sigma_deg,azimuth_sigma_secphi_deg,latitude_sigma_deg,azimuth_sigma_over_crlb"
            )?;
                let c = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:e}"));
                for e in &p.estimators {
                    writeln!(
                        out,
                        "{},{},{},{},{}",
                        e.name,
                        c(e.azimuth_sigma_deg),
                        c(e.azimuth_sigma_secphi_deg),
                        c(e.latitude_sigma_deg),
                        c(e.azimuth_sigma_over_crlb)
                    )?;
                }
                writeln!(
                    out,
                    "crlb,{},{},{},1",
                    c(Some(p.crlb.azimuth_sigma_deg)),
                    c(Some(p.crlb.azimuth_sigma_secphi_deg)),
                    c(p.crlb.latitude_sigma_deg)
                )?;
            }
            FormatArg::Table => {
                write_table(out, cyclogram.name(), &geometry, &p, rotation.as_ref())?;
            }
        }
        Ok(())
    })
}

fn write_table(
    out: &mut dyn Write,
    name: &str,
    g: &Geometry,
    p: &Prediction,
    rotation: Option<&CarouselInfo>,
) -> std::io::Result<()> {
    if let Some(r) = rotation {
        writeln!(
            out,
            "cyclogram {name}: carousel {} °/s, {} turns from {}° ({:.0} s, {} bins of {:.3}°), then {} static dwells; {:.0} s of measurement, {:.0} s per cycle; latitude {}°, azimuth {}°",
            r.rate_dps,
            r.revolutions,
            r.start_deg,
            r.rotation_s,
            r.bins,
            r.bin_deg,
            r.static_dwells,
            p.measurement_s,
            p.cycle_s,
            g.latitude_deg,
            g.azimuth_deg
        )?;
    } else {
        writeln!(
            out,
            "cyclogram {name}: {} dwells, {:.0} s of measurement, {:.0} s per cycle; latitude {}°, azimuth {}°",
            p.dwell_sigma_dph.len(),
            p.measurement_s,
            p.cycle_s,
            g.latitude_deg,
            g.azimuth_deg
        )?;
    }
    writeln!(
        out,
        "{:<16} {:>12} {:>14} {:>12} {:>10}",
        "estimator", "σ_A °", "σ_A ° secφ", "σ_φ °", "σ_A/CRLB"
    )?;
    for e in &p.estimators {
        writeln!(
            out,
            "{:<16} {:>12} {:>14} {:>12} {:>10}",
            e.name,
            cell(e.azimuth_sigma_deg, 5),
            cell(e.azimuth_sigma_secphi_deg, 5),
            cell(e.latitude_sigma_deg, 5),
            cell(e.azimuth_sigma_over_crlb, 3)
        )?;
    }
    writeln!(
        out,
        "{:<16} {:>12} {:>14} {:>12} {:>10}",
        format!("CRLB ({})", p.crlb.bias_model),
        cell(Some(p.crlb.azimuth_sigma_deg), 5),
        cell(Some(p.crlb.azimuth_sigma_secphi_deg), 5),
        cell(p.crlb.latitude_sigma_deg, 5),
        "1.000"
    )
}
