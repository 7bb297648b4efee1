//! `gyrocompass process`: logs → per-cycle azimuth, latitude, bias, scale and campaign
//! statistics, as a table, JSON or CSV.

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gyrocompass_pipeline::pipeline::ProcessReport;

use super::pipeline_args::{PipelineArgs, ScaleRatioArgs};
use crate::output;
use crate::output::plots::{PlotArgs, PlotFormat};

/// Output formats of `process`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProcessFormat {
    /// Per-cycle table and a campaign summary laid out like the paper's results.
    Table,
    /// Everything, with the field names of docs/output.md.
    Json,
    /// One row per cycle.
    Csv,
}

/// Arguments of `gyrocompass process`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass process examples/paper-campaign.csv --latitude 50.429
  gyrocompass process a.csv b.csv --k-ratio 0.797 --format json
  gyrocompass process log.csv --estimator lsq-linear --settle 10 --format csv
  gyrocompass process examples/paper-campaign.csv --latitude 50.429 --plot plots/
  gyrocompass process carousel.csv --cyclogram examples/carousel.cyclogram.toml --revolutions 5
  gyrocompass process carousel.csv --cyclogram examples/carousel.cyclogram.toml --estimator gls --noise noise.toml

PLOTS (--plot DIR): campaign-azimuth, campaign-latitude, campaign-bias, campaign-scale (per cycle
with 1σ, series means and bands), and for --plot-cycles cycles cycle-sS-cC (time series, dwells
shaded, full range and a zoom with the moving average) and dwell-sS-cC-NN-LABEL (raw and
pre-averaged); for a carousel log also carousel-sS-cC (rate against table angle in 5° bins,
with the fitted sinusoid and its maximum at θ = −A); as .svg and .png (--plot-format).

JSON fields (docs/output.md): cycles[] {series, index, start_s, end_s, complete, dwells[],
azimuth_deg, azimuth_sigma_deg, latitude_deg, latitude_corrected_deg, latitude_sigma_deg,
bias_h_dph, bias_v_dph, scale_h, scale_v, lsq {...}, tilt {...} (only for a log with tilt columns:
accel_along_mps2/accel_cross_mps2 or base_tilt_x_deg/base_tilt_y_deg; every estimator then
solves in the level frame, docs/log-format.md), carousel {...} (only for a carousel cyclogram:
revolutions, mean_rate_dps, amplitude_dph, iq_*, sigma_source ..., docs/output.md)}, series[],
summary, input.

EXIT STATUS: 0 success, 1 bad data (file:line:column named), 2 bad usage.")]
pub struct ProcessArgs {
    /// Pipeline options.
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// The scale ratio of eq. 12.
    #[command(flatten)]
    pub scale_ratio: ScaleRatioArgs,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: ProcessFormat,
    /// Also write the plots of the run into this directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// File format of the plots.
    #[arg(long, value_enum, default_value = "both", requires = "plot")]
    pub plot_format: PlotFormat,
    /// Plot options.
    #[command(flatten)]
    pub plots: PlotArgs,
    /// Whole turns per group of a carousel log (a cyclogram with `rotation`); default: the
    /// cyclogram's `rotation.revolutions`.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub revolutions: Option<u32>,
    /// Largest turn of one bin of a carousel group's turning rows for --estimator gls, degrees
    /// (default 5; a bin holds at least one sample, at most 1000 bins; as `predict --bin-deg`,
    /// docs/method.md §6.7).
    #[arg(long, value_name = "DEG", value_parser = super::numbers::positive)]
    pub bin_deg: Option<f64>,
}

/// Runs `process`.
pub fn run(mut args: ProcessArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.plot {
        crate::files::check_output_dir(dir, "--plot")?;
    }
    args.scale_ratio.apply_to(&mut args.pipeline);
    args.pipeline.allow_carousel = true;
    args.pipeline.revolutions = args.revolutions;
    args.pipeline.bin_deg = args.bin_deg;
    let columns = match args.pipeline.rate_column.as_deref() {
        Some(c) if c.contains(',') => Some(two_columns(c)?),
        _ => None,
    };
    let (report, inputs) = match &columns {
        None => args.pipeline.run(args.plot.is_some())?,
        Some([x, y]) => {
            if args.pipeline.logs.iter().any(|p| p.as_os_str() == "-") {
                return Err(crate::exit::usage(
                    "--rate-column X,Y reads each log twice: give files, not - (standard input)",
                ));
            }
            args.pipeline.rate_column = Some(x.clone());
            let (first, inputs) = args.pipeline.run(args.plot.is_some())?;
            args.pipeline.rate_column = Some(y.clone());
            args.pipeline.second_axis = true;
            let (second, _) = args.pipeline.run(false)?;
            args.pipeline.rate_column = Some(x.clone());
            args.pipeline.second_axis = false;
            let report = gyrocompass_pipeline::channels::combine(first, second, [x, y])
                .map_err(anyhow::Error::new)?;
            (report, inputs)
        }
    };
    if let Some(dir) = &args.plot {
        let options = args.pipeline.to_options()?;
        let plots = output::plots::run_plots(&report, &inputs.paths, &options, &args.plots)?;
        output::plots::write_plots(&plots, dir, args.plot_format)?;
    }
    crate::exit::to_stdout(|out| write_report(&report, args.format, out))
}

/// The two names of `--rate-column X,Y`.
fn two_columns(value: &str) -> anyhow::Result<[String; 2]> {
    let names: Vec<&str> = value.split(',').map(str::trim).collect();
    match names.as_slice() {
        [x, y] if !x.is_empty() && !y.is_empty() && x != y => Ok([x.to_string(), y.to_string()]),
        _ => Err(crate::exit::usage(format!(
            "--rate-column: give one column, or two different ones X,Y for two gyros of one device, not {value:?}"
        ))),
    }
}

/// Writes the report in a format.
pub fn write_report(
    report: &ProcessReport,
    format: ProcessFormat,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    match format {
        ProcessFormat::Table => output::table::write_process(report, out)?,
        ProcessFormat::Json => {
            serde_json::to_writer_pretty(&mut *out, report)?;
            writeln!(out)?;
        }
        ProcessFormat::Csv => output::csv::write_cycles(report, out)?,
    }
    Ok(())
}
