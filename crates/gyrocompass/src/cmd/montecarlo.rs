//! `gyrocompass montecarlo`: many simulated cycles (full time series through the reduction of
//! `process`) solved by every estimator, next to the prediction and the Cramér–Rao bound.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use gyrocompass_accuracy::estimators::Estimator;
use gyrocompass_accuracy::montecarlo::{self, Config, McResult};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::predict::{Bound, Geometry, Setup};
use gyrocompass_accuracy::schedule::ScheduleOptions;
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_sim::Model;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use super::accuracy_args::{cell, FormatArg, NoiseArgs, ReductionArgs};
use super::model_args::{ModelArgs, SiteArgs};
use crate::exit::usage;

/// Arguments of `gyrocompass montecarlo`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass montecarlo --preset ideal --arw 0.01 --runs 10000 --seed 1
  gyrocompass montecarlo --preset cvg43-paper --runs 2000 --estimators paper,lsq-linear,gls
  gyrocompass montecarlo --preset cvg43-paper --cyclogram designed.toml --estimators gls --format json
  gyrocompass montecarlo --preset cvg43-paper --cyclogram examples/carousel.cyclogram.toml --runs 2000

Each run is one cycle simulated from its own seed (derived from --seed and the run number), cut
into dwells by label and reduced like `process` (--reduction, --settle), then solved by every
estimator. Results are the same for any number of threads. The noise flags override the
preset's noise terms (--preset ideal --arw 0.01 is white noise only); the prediction and GLS
use the model's noise (or --noise FILE). The azimuth truth is the model's; table tilt and
misalignment show as a mean error, not as scatter.

A carousel cyclogram (examples/carousel.cyclogram.toml) simulates one carousel cycle per run and
solves its rows through `process`'s carousel mode with each least-squares estimator (lsq-*) and
gls (the GLS of the group's bins under the model's noise or --noise, as `process --estimator gls`
does); the default list keeps those, naming paper is a usage error; the prediction is the
carousel's bound (`predict --cyclogram`).

JSON: runs, seed, threads, elapsed_s, cycles_per_s, preset, cyclogram, latitude_deg,
azimuth_deg, estimators[] {name, runs_ok, azimuth_error_mean_deg, azimuth_error_std_deg,
azimuth_error_std_sigma_deg, azimuth_error_rms_deg, azimuth_error_q50_deg, azimuth_error_q95_deg,
azimuth_error_max_deg, latitude_error_mean_deg, latitude_error_std_deg, latitude_error_q50_deg,
latitude_error_q95_deg, latitude_error_max_deg, predicted_azimuth_sigma_deg,
predicted_latitude_sigma_deg}, crlb {azimuth_sigma_deg, latitude_sigma_deg, ...}.

EXIT STATUS:
  0  success
  1  bad data (a model, noise or cyclogram file that does not parse or is out of range)
  2  bad usage")]
#[command(
    mut_arg("preset", |a| a.help("The simulator preset")),
    mut_arg("model", |a| a.help(
        "A TOML model file whose fields override the preset (layout of `simulate --print-model`)"
    )),
    mut_arg("latitude", |a| a.help("Site latitude, degrees (default: the model's)")),
    mut_arg("azimuth", |a| a.help("True azimuth of U1, degrees (default: the model's)")),
)]
pub struct MonteCarloArgs {
    /// The preset and the model file.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Cyclogram file (default: the paper's).
    #[arg(long, value_name = "FILE.toml")]
    pub cyclogram: Option<PathBuf>,
    /// Number of simulated cycles.
    #[arg(
        long,
        default_value_t = 1000,
        value_name = "N",
        value_parser = clap::value_parser!(u64).range(2..=montecarlo::MAX_RUNS)
    )]
    pub runs: u64,
    /// Base seed.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
    /// Estimators, comma-separated (the registry's names; default: all of them).
    #[arg(
        long,
        value_delimiter = ',',
        help = super::estimator_arg::list_help(),
        default_value = super::estimator_arg::ALL_NAMES.as_str()
    )]
    pub estimators: Vec<String>,
    /// The site (default: the model's).
    #[command(flatten)]
    pub site: SiteArgs,
    /// The noise flags (override the model's noise terms).
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// The reduction.
    #[command(flatten)]
    pub reduction: ReductionArgs,
    /// Largest turn of one bin of a carousel's rotation, degrees: the bins of its gls and of
    /// its prediction (as `predict --bin-deg` and `process --bin-deg`).
    #[arg(long, default_value_t = gyrocompass_accuracy::carousel::DEFAULT_BIN_DEG, value_name = "DEG", value_parser = super::numbers::positive)]
    pub bin_deg: f64,
    /// With --tilt-sensor: the estimators' tilt correction takes the site's latitude as known
    /// (as `process --latitude`) instead of the vertical dwells' rate with κ = 1.
    #[arg(long)]
    pub known_latitude: bool,
    /// Worker threads (default: all cores; the results do not depend on it).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
}

/// The JSON document.
#[derive(Debug, Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    result: &'a McResult,
    threads: usize,
    elapsed_s: f64,
    cycles_per_s: f64,
    preset: &'a str,
    cyclogram: &'a str,
    latitude_deg: f64,
    azimuth_deg: f64,
    noise: &'a NoiseModel,
    crlb: Option<Bound>,
}

/// The model of the flags: preset, model file, site, noise flags.
fn model_of(args: &MonteCarloArgs) -> anyhow::Result<Model> {
    let mut model = args.model.load()?;
    args.site.apply(&mut model)?;
    let flags = NoiseArgs {
        noise: None,
        ..args.noise.clone()
    };
    let n = flags.apply(NoiseModel::default())?;
    let s = &mut model.sensor;
    if flags.arw.is_some() {
        s.arw_deg_per_rt_h = n.arw_deg_per_rt_h;
    }
    if flags.bias_instability.is_some() {
        s.bias_instability_dph = n.bias_instability_dph;
    }
    if flags.rrw.is_some() {
        s.rrw_dph_per_rt_h = n.rrw_dph_per_rt_h;
    }
    if flags.drift.is_some() {
        s.drift_dph_per_h = n.drift_dph_per_h;
    }
    if let (Some(a), Some(t)) = (flags.accel_noise, model.tilt_sensor.as_mut()) {
        t.accel_noise_ug_per_rt_hz = a;
    }
    model.validate("model")?;
    Ok(model)
}

/// Runs `montecarlo`.
pub fn run(args: MonteCarloArgs) -> anyhow::Result<()> {
    let model = model_of(&args)?;
    let mut kinds = super::estimator_arg::parse_list("--estimators", &args.estimators)?;
    if args.runs < 2 {
        return Err(usage("--runs: needs at least 2"));
    }
    args.reduction.check()?;
    let cyclogram = super::simulate::cyclogram(args.cyclogram.as_ref())?;
    if cyclogram.is_carousel() {
        // A carousel is solved by the least squares and GLS (docs/method.md §6.7): the default
        // list leaves paper out; a list that names it is refused.
        let default = super::estimator_arg::ALL_NAMES
            .split(',')
            .collect::<Vec<_>>();
        if args
            .estimators
            .iter()
            .map(|s| s.trim())
            .eq(default.iter().copied())
        {
            kinds.retain(|k| *k != Estimator::Paper);
        } else if kinds.contains(&Estimator::Paper) {
            return Err(usage(
                "--estimators: a carousel cyclogram is solved by the least-squares estimators (lsq-*) and gls, not paper",
            ));
        }
    }
    let noise = match &args.noise.noise {
        Some(_) => args.noise.apply(NoiseModel::default())?,
        None => NoiseModel::from_sim_model(&model),
    };
    let options = ScheduleOptions::from_sim_model(
        &model,
        args.reduction.reduction(),
        args.reduction.preaverage,
        args.reduction.settle,
    );
    let geometry = Geometry {
        latitude_deg: model.site.latitude_deg,
        azimuth_deg: model.site.azimuth_deg,
        scale_h: model.sensor.scale_h,
        scale_v: model.sensor.scale_v,
    };
    // A carousel has no indexing schedule to set up (its gls is solved per run from the noise).
    let setup = (!cyclogram.is_carousel()).then(|| {
        Setup::new(&cyclogram, &noise, &options).and_then(|s| s.with_tilt_noise(&noise, &geometry))
    });
    let setup = match (setup, kinds.contains(&Estimator::Gls)) {
        (None, _) => None,
        (Some(Ok(s)), _) => Some(s),
        (Some(Err(e)), true) => {
            return Err(usage(format!(
                "--estimators gls needs a noise model with a white term (--arw): {e}"
            )))
        }
        (Some(Err(_)), false) => None,
    };
    let bins = gyrocompass_accuracy::carousel::BinOptions {
        bin_deg: args.bin_deg,
        ..Default::default()
    };
    let prediction = if cyclogram.is_carousel() {
        match (
            gyrocompass_accuracy::carousel::predict_binned(
                &cyclogram, &noise, &geometry, &options, &bins,
            ),
            kinds.contains(&Estimator::Gls),
        ) {
            (Ok(p), _) => Some(p.prediction),
            (Err(e), true) => {
                return Err(usage(format!(
                    "--estimators gls needs a noise model with a white term (--arw): {e}"
                )))
            }
            (Err(_), false) => None,
        }
    } else {
        setup.as_ref().map(|s| s.prediction(&geometry))
    };
    let carousel_gls = (cyclogram.is_carousel() && kinds.contains(&Estimator::Gls)).then(|| {
        gyrocompass_accuracy::process_gls::GlsEstimator {
            noise: noise.clone(),
            bins,
        }
    });
    let config = Config {
        model: model.clone(),
        cyclogram: cyclogram.clone(),
        runs: args.runs,
        seed: args.seed,
        estimators: kinds,
        dwell: DwellOptions {
            reduction: args.reduction.reduction(),
            preaverage_s: args.reduction.preaverage,
            settle_s: args.reduction.settle,
            min_dwell_s: 0.0,
            max_gap_s: None,
        },
        gls: setup.map(|s| s.gls),
        carousel_gls,
        known_latitude: args.known_latitude,
    };
    let threads = match args.threads {
        Some(0) => return Err(usage("--threads: must be at least 1")),
        Some(n) => n,
        None => rayon::current_num_threads(),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let bar = progress_bar(args.runs);
    let start = Instant::now();
    let mut result = pool.install(|| montecarlo::run(&config, &|| bar.inc(1)))?;
    let elapsed_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if let Some(p) = &prediction {
        result.join_prediction(p);
    }
    let crlb = prediction.as_ref().map(|p| p.crlb);
    crate::exit::to_stdout(|out| {
        match args.format {
            FormatArg::Json => {
                let r = Report {
                    result: &result,
                    threads,
                    elapsed_s,
                    cycles_per_s: args.runs as f64 / elapsed_s,
                    preset: &model.preset,
                    cyclogram: cyclogram.name(),
                    latitude_deg: model.site.latitude_deg,
                    azimuth_deg: model.site.azimuth_deg,
                    noise: &noise,
                    crlb,
                };
                serde_json::to_writer_pretty(&mut *out, &r)?;
                writeln!(out)?;
            }
            FormatArg::Csv => write_csv(out, &result)?,
            FormatArg::Table => {
                writeln!(
                    out,
                    "{} runs of {} on cyclogram {} (seed {}), {} threads, {:.1} s ({:.0} cycles/s)",
                    result.runs,
                    model.preset,
                    cyclogram.name(),
                    result.seed,
                    threads,
                    elapsed_s,
                    args.runs as f64 / elapsed_s
                )?;
                writeln!(
                    out,
                    "{:<14} {:>13} {:>18} {:>9} {:>9} {:>10} {:>8} {:>13} {:>9} {:>10}",
                    "estimator",
                    "A mean err °",
                    "σ_A ° (±1σ)",
                    "q95 °",
                    "max °",
                    "pred σ_A",
                    "σ/CRLB",
                    "φ mean err °",
                    "σ_φ °",
                    "pred σ_φ"
                )?;
                let bound = crlb.map(|b| b.azimuth_sigma_deg);
                for e in &result.estimators {
                    writeln!(
                        out,
                        "{:<14} {:>13.5} {:>18} {:>9.5} {:>9.5} {:>10} {:>8} {:>13} {:>9} {:>10}",
                        e.name,
                        e.azimuth_error_mean_deg,
                        format!(
                            "{:.5} ± {:.5}",
                            e.azimuth_error_std_deg, e.azimuth_error_std_sigma_deg
                        ),
                        e.azimuth_error_q95_deg,
                        e.azimuth_error_max_deg,
                        cell(e.predicted_azimuth_sigma_deg, 5),
                        cell(bound.map(|b| e.azimuth_error_std_deg / b), 3),
                        cell(e.latitude_error_mean_deg, 5),
                        cell(e.latitude_error_std_deg, 5),
                        cell(e.predicted_latitude_sigma_deg, 5)
                    )?;
                }
                if let Some(b) = crlb {
                    writeln!(
                        out,
                        "CRLB ({}): σ_A {:.5}° ({:.5}° secφ), σ_φ {}°",
                        b.bias_model,
                        b.azimuth_sigma_deg,
                        b.azimuth_sigma_secphi_deg,
                        cell(b.latitude_sigma_deg, 5)
                    )?;
                }
                writeln!(
                    out,
                    "mean err = mean of (estimate − truth) over the runs: the systematic error, which \
                     σ (the scatter about it), the prediction and the CRLB do not contain"
                )?;
                for line in systematic_lines(&result) {
                    writeln!(out, "{line}")?;
                }
                if let Some(terms) = systematic_terms(&model) {
                    writeln!(out, "systematic terms of the model: {terms}")?;
                }
            }
        }
        Ok(())
    })
}

/// How many standard errors of the mean a mean error must exceed to be called systematic.
const SYSTEMATIC_STANDARD_ERRORS: f64 = 3.0;

/// One line per estimator whose mean error is systematic (beyond
/// [`SYSTEMATIC_STANDARD_ERRORS`] standard errors σ/√runs), saying how it compares with σ.
fn systematic_lines(result: &McResult) -> Vec<String> {
    let significant = |mean: f64, std: f64, n: u64| {
        n > 1 && mean.abs() > SYSTEMATIC_STANDARD_ERRORS * std / (n as f64).sqrt()
    };
    result
        .estimators
        .iter()
        .filter_map(|e| {
            let mut parts = Vec::new();
            if significant(e.azimuth_error_mean_deg, e.azimuth_error_std_deg, e.runs_ok) {
                parts.push(format!(
                    "azimuth {:+.5}° = {:.2} σ_A",
                    e.azimuth_error_mean_deg,
                    e.azimuth_error_mean_deg.abs() / e.azimuth_error_std_deg
                ));
            }
            if let (Some(m), Some(s)) = (e.latitude_error_mean_deg, e.latitude_error_std_deg) {
                if significant(m, s, e.runs_ok) {
                    parts.push(format!("latitude {m:+.5}° = {:.2} σ_φ", m.abs() / s));
                }
            }
            (!parts.is_empty())
                .then(|| format!("  systematic error of {}: {}", e.name, parts.join(", ")))
        })
        .collect()
}

/// The model's terms that bias the estimates rather than scatter them (table level and
/// indexing, axis misalignment, g-sensitivity, a horizontal/vertical scale difference), as
/// `name = value` for the non-zero ones; `None` when there are none.
pub fn systematic_terms(model: &Model) -> Option<String> {
    let (s, t) = (&model.sensor, &model.table);
    let terms: Vec<String> = [
        ("tilt_x_deg", t.tilt_x_deg),
        ("tilt_y_deg", t.tilt_y_deg),
        ("tilt_creep_x_deg_per_day", t.tilt_creep_x_deg_per_day),
        ("tilt_creep_y_deg_per_day", t.tilt_creep_y_deg_per_day),
        ("index_systematic_sigma_deg", t.index_systematic_sigma_deg),
        ("misalignment_azimuth_deg", s.misalignment_azimuth_deg),
        ("misalignment_elevation_deg", s.misalignment_elevation_deg),
        ("g_along_dph_per_g", s.g_along_dph_per_g),
        ("g_across_dph_per_g", s.g_across_dph_per_g),
        ("scale_asymmetry", s.scale_asymmetry),
        ("scale_v - scale_h", s.scale_v - s.scale_h),
    ]
    .into_iter()
    .filter(|(_, v)| *v != 0.0)
    // Five significant digits, printed as the shortest decimal (0.259, not 0.25900000000000006).
    .map(|(name, v)| {
        let rounded: f64 = format!("{v:.4e}").parse().unwrap_or(v);
        format!("{name} = {rounded}")
    })
    .collect();
    (!terms.is_empty()).then(|| terms.join(", "))
}

fn progress_bar(runs: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(runs), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("cycles [{bar:40}] {pos}/{len} {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

fn write_csv(out: &mut dyn Write, r: &McResult) -> std::io::Result<()> {
    writeln!(
        out,
        "name,runs_ok,azimuth_error_mean_deg,azimuth_error_std_deg,azimuth_error_std_sigma_deg,azimuth_error_rms_deg,azimuth_error_q50_deg,azimuth_error_q95_deg,azimuth_error_max_deg,latitude_error_mean_deg,latitude_error_std_deg,latitude_error_q95_deg,predicted_azimuth_sigma_deg,predicted_latitude_sigma_deg"
    )?;
    let c = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:e}"));
    for e in &r.estimators {
        writeln!(
            out,
            "{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{},{},{}",
            e.name,
            e.runs_ok,
            e.azimuth_error_mean_deg,
            e.azimuth_error_std_deg,
            e.azimuth_error_std_sigma_deg,
            e.azimuth_error_rms_deg,
            e.azimuth_error_q50_deg,
            e.azimuth_error_q95_deg,
            e.azimuth_error_max_deg,
            c(e.latitude_error_mean_deg),
            c(e.latitude_error_std_deg),
            c(e.latitude_error_q95_deg),
            c(e.predicted_azimuth_sigma_deg),
            c(e.predicted_latitude_sigma_deg)
        )?;
    }
    Ok(())
}
