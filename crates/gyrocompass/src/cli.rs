//! Command-line arguments (clap derive). Each subcommand's arguments live beside its code in
//! `cmd/`; this file only lists the subcommands.

use clap::{Parser, Subcommand};

/// North finding and latitude from a single-axis gyro on an indexing table.
#[derive(Debug, Parser)]
#[command(
    name = "gyrocompass",
    version,
    about,
    // No wrapping: the examples of every `--help` are single command lines to paste, and the
    // prose around them is wrapped in the source (each help text keeps its own line breaks).
    term_width = 0,
    after_help = "EXIT STATUS:\n  0  success\n  1  bad data (the message names file:line:column)\n  2  bad usage\n  130  run: stopped by SIGINT/SIGTERM"
)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Process gyro logs of multi-position cycles into azimuth, latitude, bias and scale factor.
    Process(crate::cmd::process::ProcessArgs),
    /// Simulate gyro logs (sensor, indexing table, Earth) with a preset and write their truth.
    Simulate(crate::cmd::simulate::SimulateArgs),
    /// Simulate the paper's campaign, process it and compare with the paper's table.
    Demo(crate::cmd::demo::DemoArgs),
    /// Write one self-contained HTML report of a processing run (summary, cycles, plots, provenance).
    Report(crate::cmd::report::ReportArgs),
    /// Find the scale ratio k_h/k_v (eq. 11), biases and scales at a known latitude.
    Calibrate(crate::cmd::calibrate::CalibrateArgs),
    /// Gyro noise: Allan-family deviations with confidence intervals, noise types, IEEE 952 fit.
    Allan(crate::cmd::allan::AllanArgs),
    /// Static three-axis IMU gyrocompassing: heading, latitude, Earth rate, roll and pitch with uncertainty.
    Imu(crate::cmd::imu::ImuArgs),
    /// Predict the 1σ of azimuth and latitude of every estimator and the Cramér–Rao bound.
    Predict(crate::cmd::predict::PredictArgs),
    /// Monte Carlo of simulated cycles through the processing, against prediction and bound.
    Montecarlo(crate::cmd::montecarlo::MonteCarloArgs),
    /// Design the schedule with the smallest predicted azimuth error in a time budget.
    Design(crate::cmd::design::DesignArgs),
    /// Run the cyclogram live on a gyro and a table: journal every sample, results after each cycle, NMEA heading.
    Run(crate::cmd::run::RunArgs),
}
