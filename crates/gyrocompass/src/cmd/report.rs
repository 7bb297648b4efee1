//! `gyrocompass report`: the processing of `process` rendered as one self-contained HTML file
//! (summary, per-cycle table, every plot inline as SVG, warnings, provenance).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;

use super::pipeline_args::{PipelineArgs, ScaleRatioArgs};
use crate::output::html::{self, Provenance};
use crate::output::plots::{self, PlotArgs};

/// Arguments of `gyrocompass report`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass report examples/paper-campaign.csv --latitude 50.429 -o report.html
  gyrocompass report a.csv b.csv --k-ratio 0.797 --plot-cycles 4 -o campaign.html

The file needs no network: CSS and plots (SVG) are inline, there is no script. It holds the
campaign summary laid out like the paper's results, the per-cycle table, the campaign plots
(azimuth, latitude eq. 3 / eq. 12, bias and scale h vs v), the time series and dwell details of
--plot-cycles cycles (re-read from the logs), warnings and skipped rows, and the provenance
(input files with size and SHA-256, options, version, date, command line).

EXIT STATUS: 0 success, 1 bad data (file:line:column named), 2 bad usage.")]
pub struct ReportArgs {
    /// Pipeline options (the same as `process`).
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// The scale ratio of eq. 12.
    #[command(flatten)]
    pub scale_ratio: ScaleRatioArgs,
    /// The HTML file to write.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Plot options.
    #[command(flatten)]
    pub plots: PlotArgs,
}

/// Runs `report`.
pub fn run(mut args: ReportArgs) -> anyhow::Result<()> {
    let logs: Vec<&Path> = args.pipeline.logs.iter().map(PathBuf::as_path).collect();
    crate::files::check_output_file(&args.output, "-o", &logs)?;
    args.scale_ratio.apply_to(&mut args.pipeline);
    let (report, inputs) = args.pipeline.run(true)?;
    let options = args.pipeline.to_options()?;
    let plots = plots::run_plots(&report, &inputs.paths, &options, &args.plots)?;
    let mut provenance = Provenance::collect(&inputs.paths)?;
    // The scratch copies of standard input or a FIFO carry the names the user gave.
    for (file, name) in provenance.files.iter_mut().zip(&inputs.names) {
        file.0.clone_from(name);
    }
    let page = html::render(&report, &plots, &provenance)?;
    std::fs::write(&args.output, &page).with_context(|| format!("{}", args.output.display()))?;
    crate::exit::to_stdout(|out| {
        writeln!(
            out,
            "report of {} cycles written to {} ({} bytes)",
            report.cycles.len(),
            args.output.display(),
            page.len()
        )?;
        Ok(())
    })
}
