//! `gyrocompass design`: the schedule with the smallest predicted σ_A (GLS, at its
//! Cramér–Rao bound) in a time budget, written as a cyclogram TOML, beside the paper's.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use gyrocompass_accuracy::design::{
    self, Candidate, CarouselComparison, DesignOptions, DesignResult,
};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_pipeline::cyclogram::MoveTime;
use serde::Serialize;

use super::accuracy_args::{cell, FormatArg, NoiseArgs, ReductionArgs};
use super::model_args::PlanSiteArgs;
use super::numbers;
use crate::exit::usage;

/// Arguments of `gyrocompass design`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass design --latitude 50.429 --preset cvg43-paper -o designed.cyclogram.toml
  gyrocompass design --latitude 45 --arw 0.01 --bias-instability 0.01 --budget 1800 --move-min 5 --move-max 5
  gyrocompass montecarlo --preset cvg43-paper --cyclogram designed.cyclogram.toml --estimators gls
  gyrocompass design --latitude 50.429 --arw 0.002 --bias-instability 0.05 --compare-carousel

Searches position orders (the paper's, repeated blocks, palindromes such as
U1 U2 U3 U4 U5 U6 U6 U5 U4 U3 U2 U1, opposite pairs U1 U3 U3 U1 U2 U4 U4 U2), repeats and
vertical/horizontal dwell ratios; the budget is the time from the first dwell's start to the
last dwell's end (dwells, moves by the simulator's rule, settling). Default budget: the paper's
cyclogram's (960 s of dwells + its moves). The objective is the predicted σ_A of GLS (its
bound) + --latitude-weight × σ_φ. The noise is --preset's, a --noise file, and/or the flags.

JSON: budget_s, evaluated, best and paper {description, sequence, dwell_h_s, dwell_v_s,
measurement_s, span_s, azimuth_sigma_deg, latitude_sigma_deg, paper_azimuth_sigma_deg,
objective, cyclogram_toml}, runners_up[]; with --compare-carousel also carousel {carousel
{rate_dps, revolutions, rotation_s, static_dwell_s[], span_s, azimuth_sigma_deg,
latitude_sigma_deg, objective}, evaluated, indexing_azimuth_sigma_deg, indexing_over_carousel,
winner, cyclogram_toml}.

--compare-carousel: the carousel of the same budget (the rotation's start to the last dwell's
end) with the best indexing schedule's vertical dwells after the rotation, at the whole number of
turns whose rate (up to --max-rate, 30 °/s) gives the smallest bound (docs/accuracy.md §8).

EXIT STATUS:
  0  success
  1  bad data (a noise file that does not parse; nothing fits the budget)
  2  bad usage")]
#[command(mut_arg("azimuth", |a| a.help(
    "True azimuth of U1, degrees (the bound depends on it weakly through the repeats)"
)))]
pub struct DesignArgs {
    /// The site.
    #[command(flatten)]
    pub site: PlanSiteArgs,
    /// Take the noise (and the scale factors) of a simulator preset.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// The noise flags (override the preset's or the file's).
    #[command(flatten)]
    pub noise: NoiseArgs,
    /// Time budget from the first dwell's start to the last dwell's end, s.
    #[arg(long, value_name = "S", value_parser = numbers::positive)]
    pub budget: Option<f64>,
    /// Shortest move, s.
    #[arg(long, default_value_t = 5.0, value_name = "S", value_parser = numbers::non_negative)]
    pub move_min: f64,
    /// Longest move (a 180° turn), s.
    #[arg(long, default_value_t = 15.0, value_name = "S", value_parser = numbers::non_negative)]
    pub move_max: f64,
    /// Horizontal positions the table reaches, degrees, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,90,180,270",
        allow_negative_numbers = true
    )]
    pub horizontal: Vec<f64>,
    /// Leave out the vertical positions (no latitude).
    #[arg(long)]
    pub no_vertical: bool,
    /// Shortest dwell, s.
    #[arg(long, default_value_t = 20.0, value_name = "S", value_parser = numbers::positive)]
    pub min_dwell: f64,
    /// Weight of σ_φ in the objective.
    #[arg(long, default_value_t = 0.0, value_name = "W", value_parser = numbers::non_negative)]
    pub latitude_weight: f64,
    /// The reduction.
    #[command(flatten)]
    pub reduction: ReductionArgs,
    /// Also search the carousel (continuous rotation) of the same budget and vertical dwells
    /// for the rate with the smallest bound, and compare it with the best indexing schedule.
    #[arg(long)]
    pub compare_carousel: bool,
    /// Fastest table rate of the carousel search, °/s.
    #[arg(long, default_value_t = 30.0, value_name = "DPS", value_parser = numbers::positive, requires = "compare_carousel")]
    pub max_rate: f64,
    /// Write the best carousel's cyclogram here (with --compare-carousel).
    #[arg(long, value_name = "FILE.toml", requires = "compare_carousel")]
    pub carousel_output: Option<PathBuf>,
    /// Write the best cyclogram here.
    #[arg(short = 'o', long = "output", value_name = "FILE.toml")]
    pub output: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
}

/// A candidate with its TOML.
#[derive(Debug, Serialize)]
struct JsonCandidate<'a> {
    #[serde(flatten)]
    candidate: &'a Candidate,
    cyclogram_toml: String,
}

impl<'a> JsonCandidate<'a> {
    fn new(candidate: &'a Candidate) -> Self {
        Self {
            candidate,
            cyclogram_toml: candidate.cyclogram.to_toml(),
        }
    }
}

/// The JSON document.
#[derive(Debug, Serialize)]
struct Report<'a> {
    latitude_deg: f64,
    azimuth_deg: f64,
    budget_s: f64,
    noise: &'a NoiseModel,
    evaluated: usize,
    best: JsonCandidate<'a>,
    paper: Option<JsonCandidate<'a>>,
    runners_up: Vec<JsonCandidate<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    carousel: Option<JsonCarousel<'a>>,
}

/// The carousel comparison with the carousel's TOML.
#[derive(Debug, Serialize)]
struct JsonCarousel<'a> {
    #[serde(flatten)]
    comparison: &'a CarouselComparison,
    cyclogram_toml: String,
}

/// Runs `design`.
pub fn run(args: DesignArgs) -> anyhow::Result<()> {
    let (base, scale_h, scale_v, systematic) = match &args.preset {
        Some(name) => {
            let m = gyrocompass_sim::preset::by_name(name).map_err(|e| usage(e.to_string()))?;
            (
                NoiseModel::from_sim_model(&m),
                m.sensor.scale_h,
                m.sensor.scale_v,
                super::montecarlo::systematic_terms(&m),
            )
        }
        None => (NoiseModel::default(), 1.0, 1.0, None),
    };
    if args.preset.is_none() && !args.noise.any() {
        return Err(usage(
            "no noise given: use --preset, --arw, --bias-instability, --rrw, --drift or --noise FILE",
        ));
    }
    let inputs: Vec<&std::path::Path> = args.noise.noise.iter().map(PathBuf::as_path).collect();
    if let Some(path) = &args.output {
        crate::files::check_output_file(path, "-o", &inputs)?;
    }
    if let Some(path) = &args.carousel_output {
        crate::files::check_output_file(path, "--carousel-output", &inputs)?;
        if args.output.as_ref() == Some(path) {
            return Err(usage("--carousel-output: must differ from -o"));
        }
    }
    if args.compare_carousel
        && !(args.max_rate.is_finite()
            && args.max_rate <= gyrocompass_pipeline::cyclogram::MAX_ROTATION_RATE_DPS)
    {
        return Err(usage(format!(
            "--max-rate: must be within (0, {}] °/s",
            gyrocompass_pipeline::cyclogram::MAX_ROTATION_RATE_DPS
        )));
    }
    let noise = args.noise.apply(base)?;
    let geometry = args.site.geometry(scale_h, scale_v)?;
    args.reduction.check()?;
    if !(args.move_min.is_finite() && args.move_min >= 0.0 && args.move_max >= args.move_min) {
        return Err(usage("--move-min/--move-max: need 0 <= min <= max seconds"));
    }
    if !(args.min_dwell.is_finite() && args.min_dwell >= 2.0) {
        return Err(usage("--min-dwell: must be at least 2 s"));
    }
    if !(args.latitude_weight.is_finite() && args.latitude_weight >= 0.0) {
        return Err(usage("--latitude-weight: must be a number >= 0"));
    }
    let schedule = args.reduction.schedule(1.0);
    let budget_s = args
        .budget
        .unwrap_or_else(|| design::paper_span_s(&schedule));
    let options = DesignOptions {
        budget_s,
        move_s: MoveTime {
            min: args.move_min,
            max: args.move_max,
        },
        horizontal_deg: args.horizontal.clone(),
        vertical: !args.no_vertical,
        min_dwell_s: args.min_dwell,
        latitude_weight: args.latitude_weight,
        schedule,
    };
    let r = design::design(&noise, &geometry, &options)?;
    let comparison = if args.compare_carousel {
        Some(design::compare_carousel(
            &noise,
            &geometry,
            &options,
            &r.best,
            args.max_rate,
        )?)
    } else {
        None
    };
    if let (Some(path), Some(c)) = (&args.carousel_output, &comparison) {
        let text = format!(
            "# Designed by `gyrocompass design --compare-carousel`: {} turns at {:.4} °/s; predicted GLS σ_A {:.5}° at latitude {}°.\n{}",
            c.carousel.revolutions,
            c.carousel.rate_dps,
            c.carousel.azimuth_sigma_deg,
            args.site.latitude,
            c.carousel.cyclogram.to_toml()
        );
        std::fs::write(path, text)
            .with_context(|| format!("{}: cannot write the cyclogram", path.display()))?;
    }
    if let Some(path) = &args.output {
        let text = format!(
            "# Designed by `gyrocompass design`: {}; predicted GLS σ_A {:.5}° at latitude {}°.\n{}",
            r.best.description,
            r.best.azimuth_sigma_deg,
            args.site.latitude,
            r.best.cyclogram.to_toml()
        );
        std::fs::write(path, text)
            .with_context(|| format!("{}: cannot write the cyclogram", path.display()))?;
    }
    crate::exit::to_stdout(|out| {
        match args.format {
            FormatArg::Json => {
                let report = Report {
                    latitude_deg: args.site.latitude,
                    azimuth_deg: args.site.azimuth,
                    budget_s,
                    noise: &noise,
                    evaluated: r.evaluated,
                    best: JsonCandidate::new(&r.best),
                    paper: r.paper.as_ref().map(JsonCandidate::new),
                    runners_up: r.runners_up.iter().map(JsonCandidate::new).collect(),
                    carousel: comparison.as_ref().map(|c| JsonCarousel {
                        comparison: c,
                        cyclogram_toml: c.carousel.cyclogram.to_toml(),
                    }),
                };
                serde_json::to_writer_pretty(&mut *out, &report)?;
                writeln!(out)?;
            }
            FormatArg::Table | FormatArg::Csv => {
                write_table(out, budget_s, &r)?;
                if let Some(c) = &comparison {
                    write_carousel(out, c)?;
                }
                if let Some(terms) = &systematic {
                    writeln!(
                        out,
                        "The σ above are the noise's only: the model also has systematic terms \
                         ({terms}), which add a mean error that no schedule averages away \
                         (`gyrocompass montecarlo` shows it as \"mean err\")."
                    )?;
                }
            }
        }
        Ok(())
    })
}

fn write_carousel(out: &mut dyn Write, c: &CarouselComparison) -> std::io::Result<()> {
    let k = &c.carousel;
    let statics: Vec<String> = k.static_dwell_s.iter().map(|d| format!("{d:.0}")).collect();
    writeln!(
        out,
        "{:<8} {:<26} {:>7.0} {:>7} {:>8.0} {:>11.5} {:>11} {:>12}  ROT{}",
        "carousel",
        format!("{} turns at {:.4} °/s", k.revolutions, k.rate_dps),
        k.rotation_s,
        statics.first().map_or("-", String::as_str),
        k.rotation_s + k.static_dwell_s.iter().sum::<f64>(),
        k.azimuth_sigma_deg,
        cell(k.latitude_sigma_deg, 5),
        "-",
        k.cyclogram
            .steps()
            .iter()
            .map(|s| format!(" {}", k.cyclogram.labels()[s.position]))
            .collect::<String>()
    )?;
    writeln!(
        out,
        "best indexing σ_A / carousel σ_A = {:.3}: {} wins ({} rates evaluated, whole turns up to the --max-rate; the carousel's T_h is its rotation)",
        c.indexing_over_carousel, c.winner, c.evaluated
    )
}

fn write_table(out: &mut dyn Write, budget_s: f64, r: &DesignResult) -> std::io::Result<()> {
    writeln!(
        out,
        "budget {budget_s:.0} s, {} schedules evaluated",
        r.evaluated
    )?;
    writeln!(
        out,
        "{:<8} {:<26} {:>7} {:>7} {:>8} {:>11} {:>11} {:>12}  sequence",
        "", "schedule", "T_h s", "T_v s", "meas. s", "GLS σ_A °", "GLS σ_φ °", "paper σ_A °"
    )?;
    let row = |out: &mut dyn Write, tag: &str, c: &Candidate| {
        writeln!(
            out,
            "{:<8} {:<26} {:>7.0} {:>7.0} {:>8.0} {:>11.5} {:>11} {:>12}  {}",
            tag,
            c.description,
            c.dwell_h_s,
            c.dwell_v_s,
            c.measurement_s,
            c.azimuth_sigma_deg,
            cell(c.latitude_sigma_deg, 5),
            cell(c.paper_azimuth_sigma_deg, 5),
            c.sequence.join(" ")
        )
    };
    row(out, "best", &r.best)?;
    for c in &r.runners_up {
        row(out, "", c)?;
    }
    if let Some(p) = &r.paper {
        row(out, "paper", p)?;
    }
    Ok(())
}
