//! `gyrocompass calibrate`: the scale ratio k = k_h/k_v (paper eq. 11) and the biases and
//! scales (eq. 10) from logs taken at a known latitude, written as a calibration file that
//! `process --calibration` applies in eq. 12.

use std::path::{Path, PathBuf};

use clap::Args;
use gyrocompass_core::units::{deg_to_rad, rad_to_deg};
use gyrocompass_io::calibration::Calibration;

use super::pipeline_args::PipelineArgs;
use crate::exit::usage;

/// Arguments of `gyrocompass calibrate`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass calibrate examples/paper-campaign.csv --latitude 50.429 -o cal.toml
  gyrocompass process examples/paper-campaign.csv --calibration cal.toml

The ratio is the mean of the per-cycle k_h/k_v of the paper's closed forms (eq. 10, 11);
its σ is their standard deviation. --latitude is required; the ratio is what calibrate finds,
so it takes no --k-ratio or --calibration (give those to process or report).
The file (TOML) holds k_ratio and its σ, the biases and scales of eq. 10, the latitude, the
number of cycles, the inputs and, with --azimuth, the azimuth offset found.

EXIT STATUS:
  0  success
  1  bad data (file:line:column named; no cycle gave both k_h and k_v; the file cannot be written)
  2  bad usage (no --latitude, an option out of range, a missing input file)")]
pub struct CalibrateArgs {
    /// Pipeline options (the same as `process`; --latitude is required).
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Known azimuth of U1 at the calibration site, degrees (recorded with the offset found).
    #[arg(long, value_name = "DEG")]
    pub azimuth: Option<f64>,
    /// Where to write the calibration file (TOML).
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
}

/// Runs `calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let Some(latitude_deg) = args.pipeline.latitude else {
        return Err(usage("calibrate needs the site's --latitude DEG"));
    };
    if let Some(a) = args.azimuth {
        if !a.is_finite() {
            return Err(usage("--azimuth must be a finite number of degrees"));
        }
    }
    let logs: Vec<&Path> = args.pipeline.logs.iter().map(PathBuf::as_path).collect();
    crate::files::check_output_file(&args.output, "-o", &logs)?;
    let (report, inputs) = args.pipeline.run(false)?;
    let s = &report.summary;
    let Some(k_ratio) = s.k_ratio else {
        anyhow::bail!(
            "no cycle gave both k_h and k_v (the cycles need U1..U6 and a latitude away from the pole and the equator)"
        );
    };
    let azimuth_offset_deg = args
        .azimuth
        .zip(s.azimuth_mean_deg)
        .map(|(known, mean)| rad_to_deg(gyrocompass_core::math::wrap_pi(deg_to_rad(mean - known))));
    let cal = Calibration {
        k_ratio,
        k_ratio_std: s.k_ratio_std,
        scale_h: s.scale_h_mean,
        scale_h_std: s.scale_h_std,
        scale_v: s.scale_v_mean,
        scale_v_std: s.scale_v_std,
        bias_h_dph: s.bias_h_mean_dph,
        bias_v_dph: s.bias_v_mean_dph,
        latitude_deg,
        azimuth_deg: args.azimuth,
        azimuth_offset_deg,
        cycles: s.cycles,
        inputs: inputs.names.clone(),
        created: Some(crate::output::utc_now_rfc3339()),
        gyrocompass_version: Some(env!("CARGO_PKG_VERSION").to_string()),
    };
    // A value out of range comes from the logs, not from the file about to be written.
    cal.validate(&format!("the calibration of {}", inputs.names.join(", ")))?;
    std::fs::write(&args.output, cal.to_toml())
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.output.display()))?;
    let sd = cal
        .k_ratio_std
        .map_or(String::new(), |s| format!(" ± {s:.4}"));
    crate::exit::to_stdout(|o| {
        writeln!(
            o,
            "k = k_h/k_v = {:.4}{sd} from {} cycles at latitude {latitude_deg}°; written to {}",
            cal.k_ratio,
            cal.cycles,
            args.output.display()
        )?;
        Ok(())
    })
}
