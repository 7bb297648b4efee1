//! Clap blocks shared by the subcommands that start from a simulator model: `ModelArgs`
//! (`--preset`, `--model`) and `SiteArgs` (`--latitude`, `--azimuth` overriding the model's
//! site). A command whose help says something else changes it with `mut_arg`, so the flags stay
//! one definition. `predict` and `design` plan a schedule with no model to default from: they
//! share `PlanSiteArgs`, a required latitude and an azimuth of 0 by default.

use std::path::PathBuf;

use clap::Args;
use gyrocompass_accuracy::predict::{self, Geometry};
use gyrocompass_sim::tilt_sensor::{self, TiltSensorKind, TiltSensorModel};
use gyrocompass_sim::Model;

use super::numbers;
use crate::exit::usage;

/// `--preset NAME` and `--model FILE.toml`.
#[derive(Debug, Clone, Args)]
pub struct ModelArgs {
    /// The model to start from.
    #[arg(long, default_value = "cvg43-paper", value_name = "NAME")]
    pub preset: String,
    /// A TOML model file whose fields override the preset (layout of --print-model).
    #[arg(long, value_name = "FILE.toml")]
    pub model: Option<PathBuf>,
    /// Give the logs a tilt sensor's columns (docs/log-format.md, "Measured tilt"): the
    /// preset's accelerometer pair on the mount (accel_along_mps2, accel_cross_mps2; 50 µg/√Hz,
    /// 1 mg bias) or a base inclinometer (base_tilt_x_deg, base_tilt_y_deg; 0.5 arcsec/√Hz,
    /// 1 arcsec bias). A model file's [tilt_sensor] keeps its numbers. Off by default.
    #[arg(long, value_name = "KIND", value_parser = ["accelerometer", "inclinometer"])]
    pub tilt_sensor: Option<String>,
}

impl ModelArgs {
    /// The preset with the model file's overrides (an unknown preset is bad usage, a bad file
    /// bad data).
    pub fn load(&self) -> anyhow::Result<Model> {
        let mut model = super::simulate::load_model(&self.preset, self.model.as_deref())?;
        if let Some(name) = &self.tilt_sensor {
            let kind = if name == "inclinometer" {
                TiltSensorKind::Inclinometer
            } else {
                TiltSensorKind::Accelerometer
            };
            model.tilt_sensor = Some(match model.tilt_sensor {
                Some(t) => TiltSensorModel { kind, ..t },
                None => tilt_sensor::for_preset(&self.preset, kind),
            });
        }
        Ok(model)
    }
}

/// `--latitude DEG` and `--azimuth DEG`, each overriding the model's site when given.
#[derive(Debug, Clone, Args)]
pub struct SiteArgs {
    /// Site latitude, degrees.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true, value_parser = numbers::finite)]
    pub latitude: Option<f64>,
    /// True azimuth of the U1 axis, degrees clockwise from north.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true, value_parser = numbers::finite)]
    pub azimuth: Option<f64>,
}

impl SiteArgs {
    /// Sets the model's site from the flags given (bad values are bad usage).
    pub fn apply(&self, model: &mut Model) -> anyhow::Result<()> {
        super::simulate::set_site(model, self.latitude, self.azimuth)
    }
}

/// `--latitude DEG` (required) and `--azimuth DEG` (default 0) of the commands that plan a
/// schedule without a model: `predict` and `design`.
#[derive(Debug, Clone, Args)]
pub struct PlanSiteArgs {
    /// Site latitude, degrees.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true, value_parser = numbers::finite)]
    pub latitude: f64,
    /// True azimuth of U1, degrees.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "DEG",
        allow_negative_numbers = true,
        value_parser = numbers::finite
    )]
    pub azimuth: f64,
}

impl PlanSiteArgs {
    /// The geometry of the flags with the scale factors, checked (a bad value is bad usage).
    pub fn geometry(&self, scale_h: f64, scale_v: f64) -> anyhow::Result<Geometry> {
        let g = Geometry {
            latitude_deg: self.latitude,
            azimuth_deg: self.azimuth,
            scale_h,
            scale_v,
        };
        predict::check_geometry(&g).map_err(|e| usage(format!("--{e}")))?;
        Ok(g)
    }
}
