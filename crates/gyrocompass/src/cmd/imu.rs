//! `gyrocompass imu`: static three-axis IMU gyrocompassing (heading, latitude, Earth rate, roll,
//! pitch and their uncertainty) from a PSINS `.imu` file or a three-axis CSV log.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use gyrocompass_core::units::RateUnit;
use gyrocompass_imu::analysis::{analyse, AnalysisConfig, ImuDocument, ImuReport, InputDocument};
use gyrocompass_imu::axes::AxisConvention;
use gyrocompass_imu::bias::SensorCorrection;
use gyrocompass_imu::csv_log::{AccelUnit, CsvOptions};
use gyrocompass_imu::record::RecordSource;
use gyrocompass_imu::{ImuError, InputFormat};

use crate::exit::usage;

/// Output formats of `imu`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ImuFormat {
    /// A summary, the excluded intervals and the windows, for people.
    Table,
    /// Everything, with the field names of docs/imu.md.
    Json,
}

/// Input formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputArg {
    /// `.imu` is PSINS, anything else CSV.
    Auto,
    /// PSINS `.imu` text (header + pulse counts).
    Psins,
    /// CSV with a time column and three gyro (+ three accelerometer) columns.
    Csv,
}

/// Axis conventions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AxesArg {
    /// x right, y forward, z up (PSINS).
    Rfu,
    /// x forward, y right, z down (aerospace).
    Frd,
}

/// Gyro column units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GyroUnitArg {
    /// °/h.
    Dph,
    /// °/s.
    Dps,
    /// rad/s.
    Radps,
}

/// Accelerometer column units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AccelUnitArg {
    /// m/s².
    Mps2,
    /// Standard gravities (9.80665 m/s²).
    G,
}

/// Arguments of `gyrocompass imu`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass imu testdata/data/psins-lasergyro/lasergyro.imu
  gyrocompass imu log.csv --gyro-columns wx,wy,wz --gyro-unit dps --accel-columns fx,fy,fz --accel-unit g --axes frd
  gyrocompass imu log.csv --calibration imu-cal.toml --window 120s --format json
  gyrocompass imu gyro-only.csv --no-accel          # level mount assumed, and said so

JSON fields (docs/imu.md): heading_deg, heading_sigma_deg, latitude_deg, latitude_sigma_deg,
earth_rate_dph, earth_rate_sigma_dph, earth_rate_ratio, roll_deg, pitch_deg (+ _sigma_deg),
levelling, axes, bias {source, ...}, used_s, excluded_s, gyro_mean_dph, accel_mean_mps2,
quiet_level, detection, windows[], window_scatter, excluded[] {start_s, end_s, reasons, ...},
notes[], input.

EXIT STATUS: 0 success, 1 bad data (file:line:column named), 2 bad usage.")]
pub struct ImuArgs {
    /// The record: a PSINS `.imu` file or a CSV log.
    pub log: PathBuf,
    /// Input format.
    #[arg(long, value_enum, default_value = "auto")]
    pub input: InputArg,
    /// Axis convention of the record's x, y, z.
    #[arg(long, value_enum, default_value = "rfu")]
    pub axes: AxesArg,
    /// CSV gyro columns x,y,z (default: gx, gy, gz with any unit suffix).
    #[arg(long, value_delimiter = ',', value_name = "X,Y,Z")]
    pub gyro_columns: Option<Vec<String>>,
    /// CSV accelerometer columns x,y,z (default: ax, ay, az if present).
    #[arg(long, value_delimiter = ',', value_name = "X,Y,Z")]
    pub accel_columns: Option<Vec<String>>,
    /// Unit of the gyro columns (default: from their suffix).
    #[arg(long, value_enum, value_name = "UNIT")]
    pub gyro_unit: Option<GyroUnitArg>,
    /// Unit of the accelerometer columns (default: from their suffix).
    #[arg(long, value_enum, value_name = "UNIT")]
    pub accel_unit: Option<AccelUnitArg>,
    /// CSV time column (default: time_s).
    #[arg(long, value_name = "NAME")]
    pub time_column: Option<String>,
    /// Make sample times from this rate (for a CSV without a time column; a `time_s` column is then ignored).
    #[arg(long, value_name = "HZ")]
    pub sample_rate_hz: Option<f64>,
    /// CSV field delimiter: one character or `tab`.
    #[arg(long, default_value = ",", value_name = "CHAR")]
    pub delimiter: String,
    /// Ignore the accelerometers: level mount assumed (the output says so).
    #[arg(long)]
    pub no_accel: bool,
    /// Gyro biases to subtract, °/h, sensor axes x,y,z.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        value_name = "X,Y,Z",
        conflicts_with = "calibration"
    )]
    pub gyro_bias_dph: Option<Vec<f64>>,
    /// Accelerometer biases to subtract, m/s², sensor axes x,y,z.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        value_name = "X,Y,Z",
        conflicts_with = "calibration"
    )]
    pub accel_bias_mps2: Option<Vec<f64>>,
    /// Calibration file (TOML: [gyro] bias_dph, misalignment; [accel] bias_mps2, misalignment).
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// Window length for the windowed estimates (e.g. 60s, 2min).
    #[arg(long, default_value = "60s", value_parser = parse_duration_s, value_name = "DURATION")]
    pub window: f64,
    /// Block length of the disturbance statistics.
    #[arg(long, default_value = "1s", value_parser = parse_duration_s, value_name = "DURATION")]
    pub block: f64,
    /// Batch length for the noise of the mean (the uncertainty).
    #[arg(long, default_value = "10s", value_parser = parse_duration_s, value_name = "DURATION")]
    pub noise_batch: f64,
    /// A block whose rate or specific-force variance exceeds this many times the quiet level is disturbed.
    #[arg(long, default_value_t = 6.0, value_name = "FACTOR")]
    pub variance_factor: f64,
    /// A block whose mean rate is this many robust σ from the median is disturbed.
    #[arg(long, default_value_t = 4.0, value_name = "SIGMA")]
    pub rate_sigma: f64,
    /// Widening of each disturbed interval on each side.
    #[arg(long, default_value = "3s", value_parser = parse_duration_s, value_name = "DURATION")]
    pub guard: f64,
    /// Quiet stretches shorter than this between disturbances are excluded too.
    #[arg(long, default_value = "10s", value_parser = parse_duration_s, value_name = "DURATION")]
    pub min_quiet: f64,
    /// Use every sample: no disturbance detection (the output says so).
    #[arg(long)]
    pub no_detect: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: ImuFormat,
}

/// Parses `60s`, `60`, `500ms`, `2min`, `1h` into seconds.
pub fn parse_duration_s(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a duration (e.g. 60s, 500ms, 2min, 1h)"))?;
    let factor = match unit {
        "" | "s" => 1.0,
        "ms" => 1e-3,
        "min" | "m" => 60.0,
        "h" => 3600.0,
        _ => {
            return Err(format!(
                "unknown unit `{unit}` in `{text}` (use ms, s, min, h)"
            ))
        }
    };
    let seconds = value * factor;
    if seconds.is_finite() && seconds >= 0.0 {
        Ok(seconds)
    } else {
        Err(format!("`{text}` must be a finite, non-negative duration"))
    }
}

/// Three comma-separated values of a flag, or a usage error naming the flag.
fn triple<T: Clone>(v: &Option<Vec<T>>, flag: &str) -> anyhow::Result<Option<[T; 3]>> {
    match v.as_deref() {
        None => Ok(None),
        Some([x, y, z]) => Ok(Some([x.clone(), y.clone(), z.clone()])),
        Some(other) => Err(usage(format!(
            "{flag} takes three comma-separated values x,y,z, got {}",
            other.len()
        ))),
    }
}

/// Runs `imu`.
pub fn run(args: ImuArgs) -> anyhow::Result<()> {
    crate::files::check_input(&args.log)?;
    let delimiter = super::pipeline_args::parse_delimiter(&args.delimiter)?;
    let csv_options = CsvOptions {
        delimiter,
        time_column: args.time_column.clone(),
        sample_rate_hz: args.sample_rate_hz,
        gyro_columns: triple(&args.gyro_columns, "--gyro-columns")?,
        gyro_unit: args.gyro_unit.map(|u| match u {
            GyroUnitArg::Dph => RateUnit::Dph,
            GyroUnitArg::Dps => RateUnit::Dps,
            GyroUnitArg::Radps => RateUnit::Radps,
        }),
        accel_columns: triple(&args.accel_columns, "--accel-columns")?,
        accel_unit: args.accel_unit.map(|u| match u {
            AccelUnitArg::Mps2 => AccelUnit::Mps2,
            AccelUnitArg::G => AccelUnit::G,
        }),
    };
    let correction = match (
        &args.calibration,
        &args.gyro_bias_dph,
        &args.accel_bias_mps2,
    ) {
        (Some(path), _, _) => SensorCorrection::from_file(path).map_err(classify)?,
        (None, None, None) => SensorCorrection::zero(),
        (None, g, a) => SensorCorrection::given(
            triple(g, "--gyro-bias-dph")?.unwrap_or([0.0; 3]),
            triple(a, "--accel-bias-mps2")?.unwrap_or([0.0; 3]),
        ),
    };
    let format = match args.input {
        InputArg::Auto => InputFormat::Auto,
        InputArg::Psins => InputFormat::Psins,
        InputArg::Csv => InputFormat::Csv,
    };
    let record = if crate::files::is_stdin(&args.log) {
        if format == InputFormat::Psins {
            return Err(usage(
                "a PSINS record is read from a file: standard input is CSV",
            ));
        }
        let name = Path::new(crate::files::STDIN_NAME);
        gyrocompass_imu::csv_log::read_from(std::io::stdin().lock(), name, &csv_options)
    } else {
        gyrocompass_imu::read(&args.log, format, &csv_options)
    }
    .map_err(classify)?;
    let config = AnalysisConfig {
        axes: match args.axes {
            AxesArg::Rfu => AxisConvention::Rfu,
            AxesArg::Frd => AxisConvention::Frd,
        },
        correction,
        use_accel: !args.no_accel,
        block_s: args.block,
        window_s: args.window,
        noise_batch_s: args.noise_batch,
        detect: !args.no_detect,
        variance_factor: args.variance_factor,
        rate_sigma: args.rate_sigma,
        guard_s: args.guard,
        min_quiet_s: args.min_quiet,
    };
    let report = analyse(&record, &config)
        .map_err(classify)
        .with_context(|| args.log.display().to_string())?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match args.format {
        ImuFormat::Json => {
            let doc = ImuDocument {
                input: InputDocument {
                    path: args.log.display().to_string(),
                    source: &record.source,
                },
                report: &report,
            };
            serde_json::to_writer_pretty(&mut out, &doc)?;
            writeln!(out)?;
        }
        ImuFormat::Table => write_table(&args, &record.source, &report, &mut out)?,
    }
    out.flush()?;
    Ok(())
}

/// Settings out of range are usage errors (exit 2); everything else is bad data (exit 1).
fn classify(e: ImuError) -> anyhow::Error {
    match e {
        ImuError::InvalidConfig { .. } | ImuError::UnknownUnit { .. } => usage(e.to_string()),
        other => anyhow::Error::new(other),
    }
}

fn pm(value: f64, sigma: Option<f64>, digits: usize) -> String {
    match sigma {
        Some(s) => format!("{value:.digits$} ± {s:.digits$}"),
        None => format!("{value:.digits$}"),
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.digits$}"))
}

fn write_table(
    args: &ImuArgs,
    source: &RecordSource,
    r: &ImuReport,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let format = match source {
        RecordSource::Psins { .. } => "psins",
        RecordSource::Csv { .. } => "csv",
        RecordSource::Simulated { .. } => "simulated",
        RecordSource::Arrays { .. } => "arrays",
    };
    writeln!(
        out,
        "{}: {format}, {} samples, {:.1} s at {:.3} Hz, axes {}",
        args.log.display(),
        r.samples,
        r.duration_s,
        1.0 / r.sample_interval_s,
        r.axes.name()
    )?;
    writeln!(
        out,
        "heading     {} °  (forward axis, clockwise from true north)",
        pm(r.heading_deg, r.heading_sigma_deg, 3)
    )?;
    writeln!(
        out,
        "latitude    {} °",
        pm(r.latitude_deg, r.latitude_sigma_deg, 3)
    )?;
    writeln!(
        out,
        "earth rate  {} °/h  ({:.4} of 15.041 °/h)",
        pm(r.earth_rate_dph, r.earth_rate_sigma_dph, 3),
        r.earth_rate_ratio
    )?;
    writeln!(
        out,
        "roll        {} °  (right side down +)",
        pm(r.roll_deg, r.roll_sigma_deg, 3)
    )?;
    writeln!(
        out,
        "pitch       {} °  (nose up +)",
        pm(r.pitch_deg, r.pitch_sigma_deg, 3)
    )?;
    let levelling = serde_json::to_value(r.levelling)?;
    writeln!(out, "levelling   {}", levelling.as_str().unwrap_or("?"))?;
    let b = &r.bias;
    writeln!(
        out,
        "bias        {}{}: gyro [{:.4}, {:.4}, {:.4}] °/h, accel [{:.4}, {:.4}, {:.4}] m/s²{}",
        b.source,
        b.path.as_ref().map_or(String::new(), |p| format!(" ({p})")),
        b.gyro_bias_dph[0],
        b.gyro_bias_dph[1],
        b.gyro_bias_dph[2],
        b.accel_bias_mps2[0],
        b.accel_bias_mps2[1],
        b.accel_bias_mps2[2],
        if b.gyro_misalignment_corrected || b.accel_misalignment_corrected {
            ", misalignment corrected"
        } else {
            ""
        }
    )?;
    writeln!(
        out,
        "used        {:.1} s of {:.1} s; excluded {:.1} s in {} intervals",
        r.used_s,
        r.duration_s,
        r.excluded_s,
        r.excluded.len()
    )?;
    if let Some(w) = &r.window_scatter {
        writeln!(
            out,
            "windows     {} of {:.0} s: scatter heading {:.3}°, latitude {:.3}°, earth rate {:.3} °/h (σ of mean {:.3}°, {:.3}°)",
            w.count,
            args.window,
            w.heading_std_deg,
            w.latitude_std_deg,
            w.earth_rate_std_dph,
            w.heading_sigma_of_mean_deg,
            w.latitude_sigma_of_mean_deg
        )?;
    }
    if !r.excluded.is_empty() {
        writeln!(out, "\nexcluded intervals")?;
        writeln!(
            out,
            "{:>10} {:>10} {:>8} {:>9} {:>9} {:>8}  reasons",
            "start_s", "end_s", "dur_s", "gyro_var", "acc_var", "rate_σ"
        )?;
        for e in &r.excluded {
            writeln!(
                out,
                "{:>10.1} {:>10.1} {:>8.1} {:>9.1} {:>9.1} {:>8.1}  {}",
                e.start_s,
                e.end_s,
                e.duration_s,
                e.peak_gyro_variance_ratio,
                e.peak_accel_variance_ratio,
                e.peak_rate_deviation_sigma,
                e.reasons.join(", ")
            )?;
        }
    }
    writeln!(out, "\nwindows")?;
    writeln!(
        out,
        "{:>10} {:>10} {:>8} {:>10} {:>10} {:>10} {:>8} {:>8}",
        "start_s", "end_s", "used_s", "heading", "latitude", "rate_dph", "roll", "pitch"
    )?;
    for w in &r.windows {
        writeln!(
            out,
            "{:>10.1} {:>10.1} {:>8.1} {:>10} {:>10} {:>10} {:>8} {:>8}",
            w.start_s,
            w.end_s,
            w.used_s,
            opt(w.heading_deg, 3),
            opt(w.latitude_deg, 3),
            opt(w.earth_rate_dph, 3),
            opt(w.roll_deg, 3),
            opt(w.pitch_deg, 3)
        )?;
    }
    if !r.notes.is_empty() {
        writeln!(out, "\nnotes")?;
        for n in &r.notes {
            writeln!(out, "  - {n}")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration_s("60s"), Ok(60.0));
        assert_eq!(parse_duration_s("60"), Ok(60.0));
        assert_eq!(parse_duration_s("2min"), Ok(120.0));
        assert_eq!(parse_duration_s("500ms"), Ok(0.5));
        assert_eq!(parse_duration_s("1h"), Ok(3600.0));
        assert!(parse_duration_s("10 parsecs").is_err());
        assert!(parse_duration_s("-3s").is_err());
        assert!(parse_duration_s("s").is_err());
    }
}
