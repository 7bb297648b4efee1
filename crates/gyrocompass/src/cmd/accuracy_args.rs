//! Options shared by `predict`, `montecarlo` and `design`: the noise flags and the reduction.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use gyrocompass_accuracy::noise::NoiseModel;
use gyrocompass_accuracy::schedule::ScheduleOptions;
use gyrocompass_core::reduction::Reduction;

use crate::exit::usage;

/// The noise flags (override the noise file, or the preset's noise in `montecarlo`).
#[derive(Debug, Clone, Args)]
pub struct NoiseArgs {
    /// Angle random walk N (white rate noise), °/√h.
    #[arg(long, value_name = "DEG_PER_SQRT_H", value_parser = super::numbers::non_negative)]
    pub arw: Option<f64>,
    /// Bias instability B (flicker floor / 0.664), °/h.
    #[arg(long, value_name = "DPH", value_parser = super::numbers::non_negative)]
    pub bias_instability: Option<f64>,
    /// Rate random walk K, °/h/√h.
    #[arg(long, value_name = "DPH_PER_SQRT_H", value_parser = super::numbers::non_negative)]
    pub rrw: Option<f64>,
    /// Linear drift, °/h per hour (in prediction: the RMS drift rate from cycle to cycle).
    #[arg(long, value_name = "DPH_PER_H", value_parser = super::numbers::non_negative)]
    pub drift: Option<f64>,
    /// White noise of the tilt accelerometers on the mount, µg/√Hz: the prediction includes
    /// the error of the measured tilt (docs/accuracy.md §7; a tactical MEMS part: 50).
    #[arg(long, value_name = "UG_PER_SQRT_HZ", value_parser = super::numbers::non_negative)]
    pub accel_noise: Option<f64>,
    /// Noise file: TOML (docs/accuracy.md) or the JSON of `gyrocompass allan --fit --format json`.
    #[arg(long, value_name = "FILE")]
    pub noise: Option<PathBuf>,
}

impl NoiseArgs {
    /// Whether any noise flag or file is given.
    pub fn any(&self) -> bool {
        self.arw.is_some()
            || self.bias_instability.is_some()
            || self.rrw.is_some()
            || self.drift.is_some()
            || self.accel_noise.is_some()
            || self.noise.is_some()
    }

    /// `base` (or the file's noise) with the flags applied.
    pub fn apply(&self, base: NoiseModel) -> anyhow::Result<NoiseModel> {
        let mut m = match &self.noise {
            Some(p) => NoiseModel::from_path(p)?,
            None => base,
        };
        for (flag, v, field) in [
            ("--arw", self.arw, &mut m.arw_deg_per_rt_h),
            (
                "--bias-instability",
                self.bias_instability,
                &mut m.bias_instability_dph,
            ),
            ("--rrw", self.rrw, &mut m.rrw_dph_per_rt_h),
            ("--drift", self.drift, &mut m.drift_dph_per_h),
            (
                "--accel-noise",
                self.accel_noise,
                &mut m.accel_noise_ug_per_rt_hz,
            ),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(usage(format!("{flag} {v}: must be a number >= 0")));
                }
                *field = v;
            }
        }
        Ok(m)
    }
}

/// Reductions the error prediction models exactly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PredictReductionArg {
    /// Plain mean (the efficient reduction for white noise; docs/method.md §6's σ_d = 60 N/√T).
    Mean,
    /// The paper's: 1-min moving average, then the mean (a trapezoidal weighting).
    Paper,
}

/// The reduction options.
#[derive(Debug, Clone, Args)]
pub struct ReductionArgs {
    /// Dwell reduction, as in `process --reduction`.
    #[arg(long, value_enum, default_value = "mean")]
    pub reduction: PredictReductionArg,
    /// Pre-averaging window of the paper's reduction, s.
    #[arg(long, default_value_t = 60.0, value_name = "S", value_parser = super::numbers::positive)]
    pub preaverage: f64,
    /// Time cut at the start of every dwell by the processing (`process --settle`), s.
    #[arg(long, default_value_t = 0.0, value_name = "S", value_parser = super::numbers::non_negative)]
    pub settle: f64,
}

impl ReductionArgs {
    /// The core reduction.
    pub fn reduction(&self) -> Reduction {
        match self.reduction {
            PredictReductionArg::Mean => Reduction::Mean,
            PredictReductionArg::Paper => Reduction::Paper,
        }
    }

    /// Checks the times.
    pub fn check(&self) -> anyhow::Result<()> {
        if !(self.preaverage.is_finite() && self.preaverage > 0.0) {
            return Err(usage("--preaverage: must be a positive number of seconds"));
        }
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            return Err(usage("--settle: must be a number of seconds >= 0"));
        }
        Ok(())
    }

    /// Schedule options at `rate_hz` with the simulator's default table timing.
    pub fn schedule(&self, rate_hz: f64) -> ScheduleOptions {
        ScheduleOptions {
            rate_hz,
            reduction: self.reduction(),
            preaverage_s: self.preaverage,
            settle_cut_s: self.settle,
            ..ScheduleOptions::default()
        }
    }
}

/// Output formats of the accuracy commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// A human-readable table.
    Table,
    /// One JSON object.
    Json,
    /// CSV, one row per estimator.
    Csv,
}

/// Formats an optional number for a table cell.
pub fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}
