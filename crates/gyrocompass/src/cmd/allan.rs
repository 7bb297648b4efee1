//! `gyrocompass allan`: noise characterisation of a static record (Allan-family deviations with
//! confidence intervals and noise identification, and the IEEE Std 952 noise-coefficient fit).

use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use gyrocompass_allan::fit;
use gyrocompass_allan::timed::LOG_POSITION_LABELS;
use gyrocompass_allan::{
    analysis, AllanError, AllanReport as Report, InputKind, Kind, Options, PhaseRecord,
    RecordSummary, TauSet, TimedRecord,
};
use gyrocompass_allan::{input, noise_id};
use gyrocompass_core::units::RateUnit;
use gyrocompass_io::log::{LogOptions, LogReader};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::exit::usage;

/// Arguments of `gyrocompass allan`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass allan static.csv --fit
  gyrocompass allan rate.txt.gz --rate-hz 100 --kind mdev --taus decade --format json
  gyrocompass allan rate.f32 --raw f32 --rate-hz 1000 --unit dps --taus all
  gyrocompass allan PHASE.DAT --input angle --unit raw --tau0 1 --taus octave
  gyrocompass allan static.csv --fit --plot allan.svg

INPUT: a CSV log (docs/log-format.md; the sample interval comes from the time column and must be
uniform; --gaps accepts missing samples), plain text with one value per line ('#' comments; .gz or gzip content is recognised),
or raw little-endian f32/f64 (--raw). Text and raw need --rate-hz or --tau0.
--unit is the unit of the values: dph, dps, radps for rates; for --input angle, dph and dps
mean degrees and radps radians. Deviations are in °/h (TDEV in degrees); with --unit raw nothing is
converted: deviations are in the values' own units per second of averaging (TDEV in seconds).
Rate is integrated to angle after removing its mean, with compensated summation.

TAUS: octave (1,2,4,..), decade (1,2,4,10,20,40,..), log:N (N per decade), all (every m up to 35,
then steps of 1+m/35: Stable32's all-tau rule), all:D, every, or seconds T1,T2,...

JSON: kind, unit, tau0_s, n_samples, n_gaps, taus[] {tau_s, m, n_terms, deviation, ci_low, ci_high, edf,
noise_alpha (S_y ∝ f^alpha: 2 white PM/angle noise, 0 white FM/ARW, -1 flicker FM/bias instability,
-2 random-walk FM/RRW), noise_alpha_smoothed and noise (its name: the type over neighbouring taus,
docs/allan.md), ci95_low/ci95_high with --ci}; fit {quantization_deg, arw_deg_per_sqrt_h,
bias_instability_dph, rrw_dph_per_sqrt_h, rate_ramp_dph_per_h, each {value, sigma}; readoff}.
See docs/allan.md.

EXIT STATUS: 0 success, 1 bad data (file:line[:column] named), 2 bad usage.")]
pub struct AllanArgs {
    /// The record: CSV log, text (one value per line, optionally gzip), or raw binary with --raw.
    pub input: PathBuf,
    /// Rate column of a CSV log (default: whichever of rate_dph, rate_dps, rate_radps exists).
    #[arg(long, value_name = "NAME")]
    pub column: Option<String>,
    /// Unit of the values (see below); default: from a log column's suffix, else dph.
    #[arg(long, value_enum)]
    pub unit: Option<UnitArg>,
    /// Whether the values are rate (integrated to angle) or angle (phase).
    #[arg(long = "input", value_enum, default_value_t = InputArg::Rate)]
    pub input_kind: InputArg,
    /// The deviation: oadev, adev, mdev, tdev, hdev, ohdev or totdev.
    #[arg(long, default_value = "oadev", value_parser = parse_kind)]
    pub kind: Kind,
    /// The averaging times (see below).
    #[arg(long, default_value = "octave")]
    pub taus: String,
    /// Also fit the IEEE 952 noise coefficients (Q, N, B, K, R); needs adev, oadev or totdev.
    #[arg(long)]
    pub fit: bool,
    /// A second confidence level for the limits besides 68.3 %, e.g. 0.95.
    #[arg(long, value_name = "LEVEL")]
    pub ci: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Raw little-endian binary samples of this type.
    #[arg(long, value_enum)]
    pub raw: Option<RawType>,
    /// Sample rate of text or raw input, Hz.
    #[arg(long, value_name = "HZ", conflicts_with = "tau0")]
    pub rate_hz: Option<f64>,
    /// Sample interval of text or raw input, s.
    #[arg(long, value_name = "SECONDS")]
    pub tau0: Option<f64>,
    /// A CSV log's time steps that are whole multiples of the sample interval are gaps: the
    /// statistics pool the stretches between them (no term straddles a gap) instead of stopping.
    #[arg(long)]
    pub gaps: bool,
    /// CSV log field delimiter: a character, or `tab`.
    #[arg(long, default_value = ",")]
    pub delimiter: String,
    /// Also draw the deviation with its 68 % band (and the fitted noise lines) to FILE.svg or
    /// FILE.png.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Hide the progress bar (it is also hidden when stderr is not a terminal).
    #[arg(short, long)]
    pub quiet: bool,
}

/// Units of the input values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum UnitArg {
    /// °/h (angle: degrees).
    Dph,
    /// °/s (angle: degrees).
    Dps,
    /// rad/s (angle: radians).
    Radps,
    /// No conversion.
    Raw,
}

/// Rate or angle samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputArg {
    /// Rate samples.
    Rate,
    /// Angle (phase) samples.
    Angle,
}

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned text.
    Table,
    /// One JSON document.
    Json,
    /// CSV, one row per tau.
    Csv,
}

/// Raw sample types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RawType {
    /// 4-byte IEEE float.
    F32,
    /// 8-byte IEEE float.
    F64,
}

impl UnitArg {
    /// The rate unit, `None` for raw values.
    fn rate_unit(self) -> Option<RateUnit> {
        match self {
            UnitArg::Dph => Some(RateUnit::Dph),
            UnitArg::Dps => Some(RateUnit::Dps),
            UnitArg::Radps => Some(RateUnit::Radps),
            UnitArg::Raw => None,
        }
    }
}

fn input_kind(arg: InputArg) -> InputKind {
    match arg {
        InputArg::Rate => InputKind::Rate,
        InputArg::Angle => InputKind::Angle,
    }
}

fn parse_kind(s: &str) -> Result<Kind, String> {
    s.parse()
}

/// Runs `allan`.
pub fn run(args: AllanArgs) -> anyhow::Result<()> {
    crate::files::check_input(&args.input)?;
    let taus: TauSet = args
        .taus
        .parse()
        .map_err(|e: AllanError| usage(e.to_string()))?;
    if let Some(level) = args.ci {
        if !(level > 0.0 && level < 1.0) {
            return Err(usage(format!(
                "--ci {level}: a confidence level is in (0, 1)"
            )));
        }
    }
    if args.fit && !matches!(args.kind, Kind::Adev | Kind::Oadev | Kind::Totdev) {
        return Err(usage(format!(
            "--fit models the Allan variance: use --kind oadev, adev or totdev, not {}",
            args.kind.name()
        )));
    }
    if args.fit && args.unit == Some(UnitArg::Raw) {
        return Err(usage(
            "--fit needs physical units (°/h): not with --unit raw",
        ));
    }
    let plot_png = match args
        .plot
        .as_ref()
        .map(|p| p.extension().and_then(|e| e.to_str()))
    {
        None => None,
        Some(Some("svg")) => Some(false),
        Some(Some("png")) => Some(true),
        Some(_) => return Err(usage("--plot FILE must end in .svg or .png")),
    };
    let given_tau0 = match (args.rate_hz, args.tau0) {
        (Some(hz), None) if hz.is_finite() && hz > 0.0 => Some(1.0 / hz),
        (None, Some(t)) if t.is_finite() && t > 0.0 => Some(t),
        (None, None) => None,
        _ => return Err(usage("--rate-hz and --tau0 take one positive number")),
    };
    let progress = Progress::new(args.quiet);

    let loaded = load(&args, given_tau0, &progress)?;
    let n_samples = loaded.values.len();
    let kind = input_kind(args.input_kind);
    let n_gaps = loaded.gaps.len();
    let record = PhaseRecord::new(loaded.values, kind, loaded.tau0_s)
        .and_then(|r| r.with_gaps(loaded.gaps))
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.input.display()))?;
    let options = Options {
        kind: args.kind,
        taus,
        extra_confidence: args.ci,
    };
    let planned =
        analysis::planned_rows(&record, &options).map_err(|e| allan_error(e, &args.input))?;
    progress.start_analysis(planned as u64 * record.len() as u64, args.kind);
    let rows = analysis::analyse(&record, &options, &|done| progress.inc(done))
        .map_err(|e| allan_error(e, &args.input))?;
    progress.finish();
    drop(record);

    let fit = if args.fit {
        Some(fit::fit(&rows).map_err(|e| allan_error(e, &args.input))?)
    } else {
        None
    };
    let summary = RecordSummary {
        tau0_s: loaded.tau0_s,
        n_samples,
        n_gaps,
        rows_moving: loaded.rows_moving,
        raw_units: loaded.raw_units,
    };
    let report = Report::new(args.kind, summary, &rows, fit);
    if let (Some(path), Some(png)) = (&args.plot, plot_png) {
        write_plot(&report, path, png)?;
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    match args.format {
        Format::Json => {
            serde_json::to_writer_pretty(&mut out, &report)?;
            writeln!(out)?;
        }
        Format::Csv => write_csv(&report, args.ci.is_some(), &mut out)?,
        Format::Table => write_table(&report, args.ci, &mut out)?,
    }
    out.flush()?;
    Ok(())
}

/// Errors of the analysis: a bad tau request is the user's, the rest is the data's.
fn allan_error(e: AllanError, path: &Path) -> anyhow::Error {
    match e {
        AllanError::BadTau { .. }
        | AllanError::BadTauSpec { .. }
        | AllanError::BadConfidence(_) => usage(e.to_string()),
        AllanError::NonFiniteDeviation { .. } => anyhow::anyhow!("{}: {e}", path.display()),
        other => anyhow::Error::new(other),
    }
}

/// Samples read from the input, in the units the statistics work in.
struct Loaded {
    values: Vec<f64>,
    tau0_s: f64,
    raw_units: bool,
    /// Rate samples that follow a gap (`--gaps`).
    gaps: Vec<usize>,
    /// Log rows left out because their `position` was empty (the table moving).
    rows_moving: u64,
}

impl Loaded {
    /// A record from a plain-text or raw file: no gaps, no log rows left out.
    fn contiguous(values: Vec<f64>, tau0_s: f64, raw_units: bool) -> Self {
        Self {
            values,
            tau0_s,
            raw_units,
            gaps: Vec::new(),
            rows_moving: 0,
        }
    }
}

fn load(args: &AllanArgs, given_tau0: Option<f64>, progress: &Progress) -> anyhow::Result<Loaded> {
    let path = &args.input;
    let unit = args.unit.unwrap_or(UnitArg::Dph);
    let factor = input_kind(args.input_kind).factor(unit.rate_unit());
    let mut tick = |n: usize| progress.read(n);
    let stdin = crate::files::is_stdin(path);
    if stdin && args.raw.is_some() {
        return Err(usage(
            "raw input is read from a file (its size gives the sample count): not from standard input",
        ));
    }
    if let Some(raw) = args.raw {
        let tau0_s = given_tau0.ok_or_else(|| usage("raw input needs --rate-hz or --tau0"))?;
        let raw = match raw {
            RawType::F32 => input::RawType::F32,
            RawType::F64 => input::RawType::F64,
        };
        progress.start_reading(path);
        let values = input::read_raw(path, raw, factor, &mut tick)?;
        return Ok(Loaded::contiguous(values, tau0_s, unit == UnitArg::Raw));
    }
    let mut reader: Box<dyn std::io::BufRead + Send> = if stdin {
        Box::new(std::io::BufReader::with_capacity(1 << 20, std::io::stdin()))
    } else {
        input::open_maybe_gzip(path)?
    };
    if input::looks_like_plain_values(&mut reader, path)? {
        let tau0_s = given_tau0.ok_or_else(|| usage("text input needs --rate-hz or --tau0"))?;
        progress.start_reading(path);
        let values = input::read_text(reader, path, factor, &mut tick)?;
        return Ok(Loaded::contiguous(values, tau0_s, unit == UnitArg::Raw));
    }
    if given_tau0.is_some() {
        return Err(usage(
            "a CSV log has a time column: do not give --rate-hz or --tau0",
        ));
    }
    if args.input_kind == InputArg::Angle {
        return Err(usage(
            "a CSV log holds rates: --input angle is for text or raw input",
        ));
    }
    read_log(args, reader, progress)
}

fn read_log(
    args: &AllanArgs,
    reader: Box<dyn BufRead + Send>,
    progress: &Progress,
) -> anyhow::Result<Loaded> {
    let path = &args.input;
    let delimiter = super::pipeline_args::parse_delimiter(&args.delimiter)?;
    let options = LogOptions {
        delimiter,
        rate_column: args.column.clone(),
        // `--unit raw` reads the column's numbers as they are: the reader's °/h converts nothing.
        rate_unit: args.unit.map(|u| u.rate_unit().unwrap_or(RateUnit::Dph)),
        ..LogOptions::default()
    };
    let labels: Vec<String> = LOG_POSITION_LABELS.map(String::from).to_vec();
    let name = path.display().to_string();
    let mut log = LogReader::from_reader(Box::new(reader), &name, &labels, &options)?;
    progress.start_reading(path);
    let mut record = TimedRecord::new(args.gaps);
    // In a log with a `position` column, rows with an empty label are table moves, not part of
    // the static record: they are left out and counted (an interior move leaves a gap in time,
    // which is an error unless --gaps).
    let labelled = log.layout().has_position;
    while let Some(s) = log.next_sample()? {
        if labelled && s.position.is_none() {
            record.leave_out();
            continue;
        }
        record
            .push(s.time_s, s.rate_dph)
            .map_err(|e| anyhow::anyhow!("{name}:{}: {e}", s.line))?;
        if record.len() % (1 << 20) == 0 {
            progress.read(record.len());
        }
    }
    let timed = record
        .finish()
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    Ok(Loaded {
        values: timed.values,
        tau0_s: timed.tau0_s,
        raw_units: args.unit == Some(UnitArg::Raw),
        gaps: timed.gaps,
        rows_moving: timed.rows_left_out,
    })
}

/// The progress bar on stderr, hidden with `-q` or when stderr is not a terminal.
struct Progress {
    bar: ProgressBar,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
        };
        Self { bar }
    }

    fn start_reading(&self, path: &Path) {
        self.bar.set_style(
            ProgressStyle::with_template("{spinner} reading {msg}: {pos} samples")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        self.bar.set_message(path.display().to_string());
    }

    fn read(&self, samples: usize) {
        self.bar.set_position(samples as u64);
    }

    fn start_analysis(&self, total: u64, kind: Kind) {
        self.bar.set_length(total);
        self.bar.set_position(0);
        self.bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {percent}% eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        self.bar.set_message(kind.name());
    }

    fn inc(&self, done: u64) {
        self.bar.inc(done);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Builds a noise line from its coefficient.
type LineOf = fn(f64) -> gyrocompass_plot::NoiseLine;

/// The figure: deviation, its one-sigma band, and the fitted noise lines that are not zero.
fn write_plot(r: &Report, path: &Path, png: bool) -> anyhow::Result<()> {
    use gyrocompass_plot::{AllanPlot, NoiseLine};
    let mut fits = Vec::new();
    if let Some(f) = &r.fit {
        let terms: [(f64, LineOf); 5] = [
            (f.quantization_deg.value, NoiseLine::quantization),
            (f.arw_deg_per_sqrt_h.value, NoiseLine::angle_random_walk),
            (f.bias_instability_dph.value, NoiseLine::bias_instability),
            (f.rrw_dph_per_sqrt_h.value, NoiseLine::rate_random_walk),
            (f.rate_ramp_dph_per_h.value, NoiseLine::rate_ramp),
        ];
        fits.extend(
            terms
                .into_iter()
                .filter(|(v, _)| *v > 0.0)
                .map(|(v, line)| line(v)),
        );
    }
    let figure = AllanPlot {
        title: format!(
            "{} of {} samples, tau0 = {} s",
            r.kind.to_uppercase(),
            r.n_samples,
            short(r.tau0_s)
        ),
        deviation_label: format!("{} ({})", r.kind.to_uppercase(), r.unit),
        taus_s: r.taus.iter().map(|t| t.tau_s).collect(),
        deviations: r.taus.iter().map(|t| t.deviation).collect(),
        ci_low: r.taus.iter().map(|t| t.ci_low).collect(),
        ci_high: r.taus.iter().map(|t| t.ci_high).collect(),
        band_label: "68 % confidence".to_string(),
        fits,
    };
    let bytes = if png {
        gyrocompass_plot::png(&figure)?
    } else {
        gyrocompass_plot::svg(&figure)?.into_bytes()
    };
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// `digits` significant digits in decimal notation (`0.0856334`, `357.796`), an exponent only
/// below 10⁻⁴ or from 10⁹ on, so that a column reads as numbers in its unit.
fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let exponent = v.abs().log10().floor() as i32;
    if !(-4..9).contains(&exponent) {
        return format!("{v:.*e}", digits.saturating_sub(1));
    }
    let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
    format!("{v:.decimals$}")
}

/// The shortest decimal of `v` rounded to 12 significant digits: a tau of 0.01 s, not
/// 0.009999999999999998 s (τ0 = 1/rate carries binary rounding).
fn short(v: f64) -> String {
    format!("{v:.11e}")
        .parse::<f64>()
        .map_or_else(|_| format!("{v}"), |r| format!("{r}"))
}

fn write_csv(r: &Report, extra: bool, out: &mut dyn Write) -> std::io::Result<()> {
    write!(out, "tau_s,m,n_terms,deviation,ci_low,ci_high")?;
    if extra {
        write!(out, ",ci95_low,ci95_high")?;
    }
    writeln!(out, ",edf,noise_alpha")?;
    for row in &r.taus {
        write!(
            out,
            "{},{},{},{:e},{:e},{:e}",
            row.tau_s, row.m, row.n_terms, row.deviation, row.ci_low, row.ci_high
        )?;
        if extra {
            write!(
                out,
                ",{:e},{:e}",
                row.ci95_low.unwrap_or(f64::NAN),
                row.ci95_high.unwrap_or(f64::NAN)
            )?;
        }
        let alpha = row.noise_alpha.map(|a| a.to_string()).unwrap_or_default();
        writeln!(out, ",{},{alpha}", row.edf)?;
    }
    Ok(())
}

fn write_table(r: &Report, extra: Option<f64>, out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(
        out,
        "{} of {} samples, tau0 = {} s, unit {}",
        r.kind.to_uppercase(),
        r.n_samples,
        short(r.tau0_s),
        r.unit
    )?;
    if r.rows_moving > 0 {
        writeln!(
            out,
            "({} log rows with an empty position, the table moving, left out)",
            r.rows_moving
        )?;
    }
    write!(
        out,
        "{:>12} {:>9} {:>10} {:>12} {:>12} {:>12}",
        "tau (s)", "m", "terms", "deviation", "68% low", "68% high"
    )?;
    if let Some(level) = extra {
        let pct = format!("{:.0}%", level * 100.0);
        write!(
            out,
            " {:>12} {:>12}",
            format!("{pct} low"),
            format!("{pct} high")
        )?;
    }
    writeln!(out, " {:>10} {:>6}  noise", "edf", "alpha")?;
    for row in &r.taus {
        write!(
            out,
            "{:>12} {:>9} {:>10} {:>12} {:>12} {:>12}",
            short(row.tau_s),
            row.m,
            row.n_terms,
            sig(row.deviation, 6),
            sig(row.ci_low, 6),
            sig(row.ci_high, 6)
        )?;
        if extra.is_some() {
            write!(
                out,
                " {:>12} {:>12}",
                sig(row.ci95_low.unwrap_or(f64::NAN), 6),
                sig(row.ci95_high.unwrap_or(f64::NAN), 6)
            )?;
        }
        let alpha = row
            .noise_alpha
            .map(|a| a.to_string())
            .unwrap_or_else(|| "-".into());
        writeln!(
            out,
            " {:>10.1} {:>6}  {}",
            row.edf,
            alpha,
            noise_id::noise_label(row.noise_alpha_smoothed)
        )?;
    }
    if let Some(f) = &r.fit {
        writeln!(out)?;
        writeln!(
            out,
            "IEEE 952 fit over tau {} .. {} s ({} points, reduced chi2 {:.2}):",
            f.tau_min_s, f.tau_max_s, f.n_points, f.reduced_chi2
        )?;
        let line = |out: &mut dyn Write, name: &str, c: &fit::Coefficient, unit: &str| {
            writeln!(
                out,
                "  {name:<22} {:>12} ± {:<12} {unit}",
                sig(c.value, 6),
                sig(c.sigma, 4)
            )
        };
        line(out, "Q quantization", &f.quantization_deg, "°")?;
        line(out, "N angle random walk", &f.arw_deg_per_sqrt_h, "°/√h")?;
        line(out, "B bias instability", &f.bias_instability_dph, "°/h")?;
        line(out, "K rate random walk", &f.rrw_dph_per_sqrt_h, "°/h/√h")?;
        line(out, "R rate ramp", &f.rate_ramp_dph_per_h, "°/h²")?;
        let ro = &f.readoff;
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| sig(v, 6));
        writeln!(out, "Read-offs:")?;
        writeln!(
            out,
            "  N at tau = 1 h on the -1/2 line   {} °/√h (from tau = {} s)",
            opt(ro.arw_deg_per_sqrt_h),
            ro.arw_tau_s.map_or("-".to_string(), short)
        )?;
        writeln!(
            out,
            "  K at tau = 3 h on the +1/2 line   {} °/h/√h (from tau = {} s)",
            opt(ro.rrw_dph_per_sqrt_h),
            ro.rrw_tau_s.map_or("-".to_string(), short)
        )?;
        writeln!(
            out,
            "  floor {} °/h at tau = {} s -> B = floor/0.664 = {} °/h",
            sig(ro.floor_dph, 6),
            short(ro.floor_tau_s),
            sig(ro.bias_instability_dph, 6)
        )?;
    }
    Ok(())
}
