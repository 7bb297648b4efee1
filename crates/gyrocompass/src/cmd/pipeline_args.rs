//! The options shared by every command that runs the processing pipeline (`process`,
//! `calibrate`, `report`), and their translation into [`ProcessOptions`].

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::reduction::Reduction;
use gyrocompass_core::units::RateUnit;
use gyrocompass_io::calibration::Calibration;
use gyrocompass_io::log::{LogOptions, LogReader, TimeUnit};
use gyrocompass_pipeline::cycle::{EstimateOptions, Estimator};
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::pipeline::{ProcessOptions, SegmentOptions, SegmentationChoice};
use gyrocompass_pipeline::segment::inferred::InferredOptions;
use gyrocompass_pipeline::segment::table::TableOptions;
use gyrocompass_pipeline::session::Session;
use gyrocompass_pipeline::Cyclogram;

use crate::exit::usage;
use crate::files::Inputs;

/// Dwell reductions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReductionArg {
    /// 1-min moving average, then the mean (the paper's).
    Paper,
    /// Plain mean.
    Mean,
    /// Median.
    Median,
    /// Trimmed mean (--trim-fraction at each end).
    Trimmed,
}

/// Rate units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RateUnitArg {
    /// Degrees per hour.
    Dph,
    /// Degrees per second.
    Dps,
    /// Radians per second.
    Radps,
}

/// Units of the time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeUnitArg {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds.
    Ns,
}

/// Bias models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BiasModelArg {
    /// One constant bias.
    Const,
    /// Separate horizontal and vertical bias.
    ConstHv,
    /// Constant + linear drift.
    Linear,
    /// Constant + linear + quadratic drift.
    Quadratic,
}

/// Segmentation modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SegmentationArg {
    /// Labels, else table angles, else inferred.
    Auto,
    /// The `position` column.
    Label,
    /// The table-angle columns.
    Table,
    /// Inferred from the rate and the cyclogram timing.
    Inferred,
}

/// Forms of the latitude formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LatitudeFormArg {
    /// cos A inside the arctangent (the physical form; default).
    Physical,
    /// Also report the paper's typeset form (cos A outside the arctangent) to reproduce it.
    Typeset,
}

/// Parses a `--delimiter` value: one ASCII character, or `tab`.
pub fn parse_delimiter(text: &str) -> anyhow::Result<u8> {
    match text {
        "tab" | "\\t" | "\t" => Ok(b'\t'),
        s if s.len() == 1 && s.is_ascii() => Ok(s.as_bytes()[0]),
        s => Err(usage(format!(
            "--delimiter {s:?}: give one ASCII character or `tab`"
        ))),
    }
}

/// The scale ratio of eq. 12, for the subcommands that apply one (`process`, `report`).
#[derive(Debug, Args)]
pub struct ScaleRatioArgs {
    /// Scale ratio k = k_h/k_v for the corrected latitude (eq. 12).
    #[arg(long, value_name = "K", conflicts_with = "calibration")]
    pub k_ratio: Option<f64>,
    /// Calibration file from `gyrocompass calibrate` (gives k for eq. 12).
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
}

impl ScaleRatioArgs {
    /// Hands the ratio to the pipeline options.
    pub fn apply_to(self, pipeline: &mut PipelineArgs) {
        pipeline.k_ratio = self.k_ratio;
        pipeline.calibration = self.calibration;
    }
}

/// Options of the processing pipeline.
#[derive(Debug, Args)]
pub struct PipelineArgs {
    /// Log files (CSV, see docs/log-format.md); each file is one series.
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,
    /// Cyclogram TOML file (default: the paper's U1 U2 U3 U4 U1 U5 U6 U1, 120 s dwells).
    #[arg(long, value_name = "FILE")]
    pub cyclogram: Option<PathBuf>,
    /// Field delimiter: a single character, or `tab`.
    #[arg(long, default_value = ",", value_name = "CHAR")]
    pub delimiter: String,
    /// Name of the time column.
    #[arg(long, default_value = "time_s", value_name = "NAME")]
    pub time_column: String,
    /// Unit of the time column (times are converted to seconds on reading).
    #[arg(long, value_enum, default_value = "s", value_name = "UNIT")]
    pub time_unit: TimeUnitArg,
    /// Name of the rate column (default: rate_dph, rate_dps or rate_radps); in `process`, two
    /// names X,Y for two gyros of one device, Y horizontal and 90° clockwise of X.
    #[arg(long, value_name = "NAME")]
    pub rate_column: Option<String>,
    /// Unit of the rate column (default: from its suffix).
    #[arg(long, value_enum, value_name = "UNIT")]
    pub rate_unit: Option<RateUnitArg>,
    /// Factor applied to the rate column first (e.g. counts to the unit).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    pub rate_scale: f64,
    /// Dwell reduction.
    #[arg(long, value_enum, default_value = "paper")]
    pub reduction: ReductionArg,
    /// Fraction cut at each end by --reduction trimmed.
    #[arg(long, default_value_t = Reduction::DEFAULT_TRIM_FRACTION, value_name = "F")]
    pub trim_fraction: f64,
    /// Pre-averaging window of the paper's reduction and of the reduced spread, seconds.
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    pub preaverage: f64,
    /// Time cut at the start of every dwell, seconds.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    pub settle: f64,
    /// Minimum dwell duration after the cut, seconds.
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS")]
    pub min_dwell: f64,
    /// Longest gap in time accepted inside a dwell, seconds (loggers that record in bursts);
    /// default: a gap (an interval over 2.5× the median) refuses the dwell.
    #[arg(long, value_name = "SECONDS")]
    pub max_gap: Option<f64>,
    /// Known latitude of the site, degrees (enables eq. 10 bias and scale, and Δφ).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub latitude: Option<f64>,
    /// Scale ratio k = k_h/k_v for eq. 12: not an argument here, set from [`ScaleRatioArgs`] by
    /// the subcommands that take one (`calibrate` finds it and has no such option).
    #[arg(skip)]
    pub k_ratio: Option<f64>,
    /// Calibration file giving k (see `k_ratio`).
    #[arg(skip)]
    pub calibration: Option<PathBuf>,
    /// Bias model of the least-squares block.
    #[arg(long, value_enum, default_value = "const-hv")]
    pub bias_model: BiasModelArg,
    /// Estimator of the headline numbers and the campaign statistics.
    #[arg(long, value_parser = super::estimator_arg::parser(), default_value = "paper")]
    pub estimator: Estimator,
    /// Noise model for `--estimator gls`: TOML (docs/accuracy.md) or `allan --fit --format json`.
    #[arg(long, value_name = "FILE")]
    pub noise: Option<PathBuf>,
    /// A gap in time longer than this starts a new series, hours.
    #[arg(long, value_name = "HOURS")]
    pub series_gap: Option<f64>,
    /// Stated 1σ noise of each dwell value, °/h (weights and σ from it instead of residuals).
    #[arg(long, value_name = "DPH")]
    pub dwell_sigma: Option<f64>,
    /// How dwells are found.
    #[arg(long, value_enum, default_value = "auto")]
    pub segmentation: SegmentationArg,
    /// Table-angle segmentation: largest angle between the indexer reading and a position, degrees.
    #[arg(long, default_value_t = TableOptions::default().tolerance_deg, value_name = "DEG")]
    pub table_tolerance: f64,
    /// Inferred segmentation: time trimmed from both ends of every dwell, seconds.
    #[arg(long, default_value_t = InferredOptions::default().margin_s, value_name = "SECONDS")]
    pub segment_margin: f64,
    /// Latitude formula form.
    #[arg(long, value_enum, default_value = "physical")]
    pub latitude_form: LatitudeFormArg,
    /// Turn bad rows and dwells into counted, reported skips instead of errors.
    #[arg(long)]
    pub lenient: bool,
    /// Whether the command handles a carousel cyclogram (`process`; set by the command, not an
    /// option): the others refuse one in one line.
    #[arg(skip)]
    pub allow_carousel: bool,
    /// Whole turns per carousel group (`process --revolutions N`; set by the command).
    #[arg(skip)]
    pub revolutions: Option<u32>,
    /// Largest turn of one bin of a carousel group's turning rows for `--estimator gls`
    /// (`process --bin-deg`; set by the command; `None`: the default).
    #[arg(skip)]
    pub bin_deg: Option<f64>,
    /// Process the rate column as the second gyro of a pair (`process --rate-column X,Y`: the
    /// cyclogram's [`Cyclogram::second_axis`]; set by the command).
    #[arg(skip)]
    pub second_axis: bool,
}

impl PipelineArgs {
    /// Validates the arguments and builds the pipeline options.
    pub fn to_options(&self) -> anyhow::Result<ProcessOptions> {
        let delimiter = parse_delimiter(&self.delimiter)?;
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(usage(format!("{name} must be a positive number, got {v}")))
            }
        };
        positive("--preaverage", self.preaverage)?;
        positive("--table-tolerance", self.table_tolerance)?;
        if !(self.segment_margin.is_finite() && self.segment_margin >= 0.0) {
            return Err(usage(format!(
                "--segment-margin must be >= 0 seconds, got {}",
                self.segment_margin
            )));
        }
        positive("--min-dwell", self.min_dwell)?;
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            return Err(usage(format!(
                "--settle must be >= 0 seconds, got {}",
                self.settle
            )));
        }
        if let Some(g) = self.max_gap {
            positive("--max-gap", g)?;
        }
        if let Some(g) = self.series_gap {
            positive("--series-gap", g)?;
        }
        if let Some(s) = self.dwell_sigma {
            positive("--dwell-sigma", s)?;
        }
        if let Some(lat) = self.latitude {
            if !(lat.is_finite() && lat.abs() < 90.0) {
                return Err(usage(format!(
                    "--latitude must be in (-90, 90) degrees, got {lat}"
                )));
            }
        }
        if !(0.0..0.5).contains(&self.trim_fraction) {
            return Err(usage(format!(
                "--trim-fraction must be in [0, 0.5), got {}",
                self.trim_fraction
            )));
        }
        let (k_ratio, k_ratio_source) = match (&self.calibration, self.k_ratio) {
            (Some(path), _) => {
                let cal = Calibration::from_path(path)?;
                (
                    Some(cal.k_ratio),
                    Some(format!("calibration {}", path.display())),
                )
            }
            (None, Some(k)) => {
                let (lo, hi) = gyrocompass_io::calibration::K_RATIO_RANGE;
                if !(k.is_finite() && k > lo && k < hi) {
                    return Err(usage(format!("--k-ratio must be in ({lo}, {hi}), got {k}")));
                }
                (Some(k), Some("--k-ratio".to_string()))
            }
            (None, None) => (None, None),
        };
        let mut cyclogram = match &self.cyclogram {
            Some(p) => Cyclogram::from_path(p)?,
            None => Cyclogram::paper(),
        };
        if self.second_axis {
            cyclogram = cyclogram.second_axis();
        }
        if self.allow_carousel && cyclogram.is_carousel() {
            if let Some(n) = self.revolutions {
                cyclogram = cyclogram.with_revolutions(n)?;
            }
            self.check_carousel()?;
        } else {
            if self.revolutions.is_some() {
                return Err(usage(format!(
                    "--revolutions groups the turns of a carousel: the cyclogram {:?} declares no rotation",
                    cyclogram.name()
                )));
            }
            cyclogram.require_indexing("this command")?;
        }
        let bias_model = match self.bias_model {
            BiasModelArg::Const => BiasModel::Const,
            BiasModelArg::ConstHv => BiasModel::ConstHv,
            BiasModelArg::Linear => BiasModel::Linear,
            BiasModelArg::Quadratic => BiasModel::Quadratic,
        };
        let estimator = self.estimator;
        if self.bin_deg.is_some() && !(cyclogram.is_carousel() && estimator.info().needs_noise) {
            return Err(usage(
                "--bin-deg sets the bins of a carousel's GLS: it needs a carousel cyclogram and --estimator gls",
            ));
        }
        // The built-in value of `gls` only warns; `run` gives the session the GLS of the noise model.
        match (estimator.info().needs_noise, self.noise.is_some()) {
            (true, false) => return Err(usage("--estimator gls needs --noise FILE")),
            (false, true) => return Err(usage("--noise is used only with --estimator gls")),
            _ => {}
        }
        if estimator == Estimator::Paper
            && !cyclogram.is_carousel()
            && !gyrocompass_pipeline::cycle::PaperRoles::of(&cyclogram).has_horizontal()
        {
            return Err(usage(format!(
                "the cyclogram {:?} has no positions at 0, 90, 180 and 270 degrees for the paper's estimator: use --estimator lsq-const-hv (or another lsq-*)",
                cyclogram.name()
            )));
        }
        let reduction = match self.reduction {
            ReductionArg::Paper => Reduction::Paper,
            ReductionArg::Mean => Reduction::Mean,
            ReductionArg::Median => Reduction::Median,
            ReductionArg::Trimmed => Reduction::Trimmed {
                fraction: self.trim_fraction,
            },
        };
        if !(self.rate_scale.is_finite() && self.rate_scale != 0.0) {
            return Err(usage("--rate-scale must be a finite non-zero number"));
        }
        Ok(ProcessOptions {
            log: LogOptions {
                delimiter,
                time_column: self.time_column.clone(),
                rate_column: self.rate_column.clone(),
                rate_unit: self.rate_unit.map(|u| match u {
                    RateUnitArg::Dph => RateUnit::Dph,
                    RateUnitArg::Dps => RateUnit::Dps,
                    RateUnitArg::Radps => RateUnit::Radps,
                }),
                rate_scale: self.rate_scale,
                time_unit: match self.time_unit {
                    TimeUnitArg::S => TimeUnit::S,
                    TimeUnitArg::Ms => TimeUnit::Ms,
                    TimeUnitArg::Us => TimeUnit::Us,
                    TimeUnitArg::Ns => TimeUnit::Ns,
                },
                lenient: self.lenient,
            },
            cyclogram,
            dwell: DwellOptions {
                reduction,
                preaverage_s: self.preaverage,
                settle_s: self.settle,
                min_dwell_s: self.min_dwell,
                max_gap_s: self.max_gap,
            },
            estimate: EstimateOptions {
                estimator,
                bias_model,
                k_ratio,
                latitude_deg: self.latitude,
                dwell_sigma_dph: self.dwell_sigma,
                typeset_latitude: self.latitude_form == LatitudeFormArg::Typeset,
            },
            series_gap_h: self.series_gap,
            segmentation: match self.segmentation {
                SegmentationArg::Auto => SegmentationChoice::Auto,
                SegmentationArg::Label => SegmentationChoice::Label,
                SegmentationArg::Table => SegmentationChoice::Table,
                SegmentationArg::Inferred => SegmentationChoice::Inferred,
            },
            segment: SegmentOptions {
                table: TableOptions {
                    tolerance_deg: self.table_tolerance,
                    ..TableOptions::default()
                },
                inferred: InferredOptions {
                    margin_s: self.segment_margin,
                    ..InferredOptions::default()
                },
            },
            k_ratio_source,
        })
    }

    /// Runs the pipeline on the logs (`-` is standard input), each read once; with `reread`
    /// the logs that can be read only once are first copied to scratch files, so that the
    /// returned [`Inputs`] can be opened again (plots, provenance).
    /// The options a carousel log cannot take: its rows are labelled. (Its headline is the
    /// carousel least squares, `--bias-model` or the model of `--estimator lsq-*`, or GLS of its
    /// bins with `--estimator gls --noise FILE`.)
    fn check_carousel(&self) -> anyhow::Result<()> {
        if matches!(
            self.segmentation,
            SegmentationArg::Table | SegmentationArg::Inferred
        ) {
            return Err(usage(
                "a carousel log is segmented by its position labels: --segmentation auto or label",
            ));
        }
        Ok(())
    }

    pub fn run(
        &self,
        reread: bool,
    ) -> anyhow::Result<(gyrocompass_pipeline::pipeline::ProcessReport, Inputs)> {
        let options = self.to_options()?;
        let inputs = Inputs::prepare(&self.logs, reread)?;
        let gls = self
            .noise
            .as_ref()
            .map(|p| gyrocompass_accuracy::noise::NoiseModel::from_path(p))
            .transpose()?
            .map(|noise| gyrocompass_accuracy::process_gls::GlsEstimator {
                noise,
                bins: gyrocompass_pipeline::carousel::BinOptions {
                    bin_deg: self
                        .bin_deg
                        .unwrap_or(gyrocompass_pipeline::carousel::DEFAULT_BIN_DEG),
                    ..Default::default()
                },
            });
        let mut session = Session::new(&options);
        if let Some(gls) = &gls {
            session = session.with_estimator(gls);
        }
        let report = if inputs.as_given() {
            // Files open one at a time, as the pipeline reaches them.
            gyrocompass_io::process::process_paths_with(&inputs.paths, session)?
        } else {
            let readers = (0..inputs.paths.len())
                .map(|i| {
                    Ok(LogReader::from_reader(
                        inputs.open(i)?,
                        &inputs.names[i],
                        &options.cyclogram.log_labels(),
                        &options.log,
                    )?)
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            gyrocompass_io::process::process_readers_with(readers, session)?
        };
        Ok((report, inputs))
    }
}
