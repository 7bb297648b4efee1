//! `gyrocompass simulate`: writes simulated gyro logs and their truth.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::writer::{self, Columns, Layout};
use gyrocompass_sim::{preset, Model, SimError};

use super::model_args::{ModelArgs, SiteArgs};

/// Arguments of `gyrocompass simulate`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass simulate --preset cvg43-paper --seed 1 -o sim
  gyrocompass process sim/power-on-1.csv sim/power-on-2.csv --latitude 50.429
  gyrocompass simulate --preset ideal --azimuth 123 --latitude -33 --rate-hz 100 -o ideal
  gyrocompass simulate --preset cvg43-paper --print-model > my-gyro.toml
  gyrocompass simulate --preset cvg43-paper --model my-gyro.toml --single-file --no-labels -o sim
  gyrocompass simulate --preset cvg43-paper --tilt-sensor accelerometer -o sim-tilt
  gyrocompass simulate --preset tactical-cvg --cyclogram examples/carousel.cyclogram.toml -o carousel

Writes DIR/power-on-N.csv (one per power-on; DIR/campaign.csv with a `run` column with
--single-file) in the log format of docs/log-format.md, and DIR/truth.json (every parameter per
power-on, and per dwell the true axis, Earth-rate projection and bias). A carousel cyclogram
(`rotation = { rate_dps, start_deg, revolutions }`) turns the table continuously: rows labelled
with the rotation's label (ROT), the encoder's table_azimuth_deg and table_elevation_deg always
logged, and per rotation its truth in truth.json's rotations[]. Same seed, same bytes.
Presets: cvg43-paper, ideal, tactical-cvg, mems, fog-nav (docs/simulator.md).

EXIT STATUS:
  0  success
  1  bad data (a model or cyclogram file that does not parse or is out of range; a write error)
  2  bad usage")]
pub struct SimulateArgs {
    /// The preset and the model file.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Cyclogram file (default: the paper's U1 U2 U3 U4 U1 U5 U6 U1, 120 s dwells); a carousel
    /// cyclogram (with `rotation`) simulates continuous rotation.
    #[arg(long, value_name = "FILE.toml")]
    pub cyclogram: Option<PathBuf>,
    /// Cycles per power-on.
    #[arg(long, value_name = "N")]
    pub cycles: Option<u32>,
    /// Number of power-ons (series).
    #[arg(long, value_name = "N")]
    pub power_ons: Option<u32>,
    /// The site.
    #[command(flatten)]
    pub site: SiteArgs,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
    /// Output rate, Hz (up to 1000).
    #[arg(long, value_name = "F", value_parser = super::numbers::positive)]
    pub rate_hz: Option<f64>,
    /// Output directory (created if needed).
    #[arg(
        short = 'o',
        long = "output",
        value_name = "DIR",
        required_unless_present = "print_model"
    )]
    pub output: Option<PathBuf>,
    /// One file for the whole campaign with a `run` column.
    #[arg(long)]
    pub single_file: bool,
    /// Leave out the `position` column (unlabelled logs: segmentation must infer the dwells).
    #[arg(long)]
    pub no_labels: bool,
    /// Add the indexer readings `table_azimuth_deg`, `table_elevation_deg` (always on a carousel).
    #[arg(long)]
    pub table_angles: bool,
    /// Leave out the `temperature_c` column.
    #[arg(long)]
    pub no_temperature: bool,
    /// Write into an output directory that is not empty (files of the same name are replaced).
    #[arg(long)]
    pub force: bool,
    /// Print the effective model as TOML and exit.
    #[arg(long)]
    pub print_model: bool,
}

/// A preset with a model file's overrides: an unknown preset is bad usage (exit 2), a bad model
/// file bad data (exit 1). Shared by the subcommands that take `--preset` and `--model`.
pub fn load_model(preset_name: &str, model_file: Option<&Path>) -> anyhow::Result<Model> {
    let mut model = match preset::by_name(preset_name) {
        Ok(m) => m,
        Err(e @ SimError::UnknownPreset { .. }) => return Err(crate::exit::usage(e.to_string())),
        Err(e) => return Err(e.into()),
    };
    if let Some(path) = model_file {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read the model file", path.display()))?;
        model = model.with_overrides(&text, &path.display().to_string())?;
    }
    Ok(model)
}

/// Applies `--latitude` and `--azimuth` (bad values are bad usage).
pub fn set_site(
    model: &mut Model,
    latitude_deg: Option<f64>,
    azimuth_deg: Option<f64>,
) -> anyhow::Result<()> {
    if let Some(v) = latitude_deg {
        if !(v.is_finite() && v.abs() < 90.0) {
            return Err(crate::exit::usage(format!(
                "--latitude {v}: must be within (-90, 90) degrees"
            )));
        }
        model.site.latitude_deg = v;
    }
    if let Some(v) = azimuth_deg {
        if !v.is_finite() {
            return Err(crate::exit::usage(
                "--azimuth: must be a finite number of degrees",
            ));
        }
        model.site.azimuth_deg = v;
    }
    Ok(())
}

/// The model of `args`: preset, then the model file, then the flags.
pub fn effective_model(args: &SimulateArgs) -> anyhow::Result<Model> {
    let mut model = args.model.load()?;
    args.site.apply(&mut model)?;
    if let Some(v) = args.rate_hz {
        if !(v.is_finite() && v > 0.0 && v <= gyrocompass_sim::model::MAX_RATE_HZ) {
            return Err(crate::exit::usage(format!(
                "--rate-hz {v}: must be within (0, 1000] Hz"
            )));
        }
        model.output.rate_hz = v;
        model.output.internal_rate_hz = model.output.internal_rate_hz.max(v);
    }
    if let Some(n) = args.cycles {
        if n == 0 {
            return Err(crate::exit::usage("--cycles: must be at least 1"));
        }
        model.campaign.cycles_per_power_on = n;
    }
    if let Some(n) = args.power_ons {
        if n == 0 {
            return Err(crate::exit::usage("--power-ons: must be at least 1"));
        }
        model.campaign.power_ons = n;
    }
    model.validate("model")?;
    Ok(model)
}

/// The cyclogram of `path` or the paper's.
pub fn cyclogram(path: Option<&PathBuf>) -> anyhow::Result<Cyclogram> {
    Ok(match path {
        Some(p) => Cyclogram::from_path(p)?,
        None => Cyclogram::paper(),
    })
}

/// An output directory must be a directory (or not exist yet) and, without `--force`, empty, so
/// that a simulation never mixes its logs with other files.
fn check_output_dir(dir: &Path, force: bool) -> anyhow::Result<()> {
    let shown = dir.display();
    match std::fs::metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(anyhow::Error::new(e).context(format!("{shown}"))),
        Ok(m) if !m.is_dir() => Err(crate::exit::usage(format!(
            "{shown}: exists and is not a directory (-o names the output directory)"
        ))),
        Ok(_) => {
            let mut entries = std::fs::read_dir(dir).with_context(|| format!("{shown}"))?;
            if !force && entries.next().is_some() {
                return Err(crate::exit::usage(format!(
                    "{shown}: the output directory is not empty (give --force to write into it)"
                )));
            }
            Ok(())
        }
    }
}

/// Runs `simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let model = effective_model(&args)?;
    if args.print_model {
        let text = model.to_toml();
        return crate::exit::to_stdout(|o| Ok(o.write_all(text.as_bytes())?));
    }
    let cyclogram = cyclogram(args.cyclogram.as_ref())?;
    let Some(dir) = &args.output else {
        return Err(crate::exit::usage("simulate: -o DIR is required"));
    };
    check_output_dir(dir, args.force)?;
    let layout = Layout {
        columns: Columns {
            labels: !args.no_labels,
            table_angles: args.table_angles,
            run: false,
            temperature: !args.no_temperature,
        },
        single_file: args.single_file,
    };
    let written = match writer::write_campaign(dir, &model, &cyclogram, args.seed, layout) {
        // Asking for more than the simulator writes is a request to change, not bad data.
        Err(e @ SimError::TooLarge { .. }) => return Err(crate::exit::usage(e.to_string())),
        r => r?,
    };
    let logs: Vec<String> = written
        .logs
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let cyclogram_flag = args
        .cyclogram
        .as_ref()
        .map(|p| format!(" --cyclogram {}", p.display()))
        .unwrap_or_default();
    crate::exit::to_stdout(|o| {
        let truth = &written.truth;
        let cycles = if cyclogram.is_carousel() {
            truth.rotations.len()
        } else {
            truth.dwells.len() / cyclogram.steps().len().max(1)
        };
        write!(
            o,
            "simulated preset {} (seed {}): {} power-on(s), {} dwells, ",
            model.preset,
            args.seed,
            truth.power_ons.len(),
            truth.dwells.len(),
        )?;
        if let Some(r) = cyclogram.rotation() {
            write!(
                o,
                "{} rotations of {} turns at {} deg/s, ",
                truth.rotations.len(),
                r.revolutions,
                r.rate_dps
            )?;
        }
        writeln!(o, "{cycles} cycles at {} Hz", model.output.rate_hz)?;
        for log in &logs {
            writeln!(o, "log:   {log}")?;
        }
        writeln!(o, "truth: {}", written.truth_path.display())?;
        writeln!(
            o,
            "next:  gyrocompass process {}{cyclogram_flag} --latitude {}",
            logs.join(" "),
            model.site.latitude_deg
        )?;
        Ok(())
    })
}
