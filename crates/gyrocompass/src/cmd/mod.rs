//! One module per subcommand.

pub mod accuracy_args;
pub mod allan;
pub mod calibrate;
pub mod demo;
pub mod design;
pub mod estimator_arg;
pub mod imu;
pub mod model_args;
pub mod montecarlo;
pub mod numbers;
pub mod pipeline_args;
pub mod predict;
pub mod process;
pub mod report;
pub mod run;
pub mod simulate;

use crate::cli::{Cli, Command};

/// Dispatches to the subcommand.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Process(args) => process::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Report(args) => report::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Allan(args) => allan::run(args),
        Command::Imu(args) => imu::run(args),
        Command::Predict(args) => predict::run(args),
        Command::Montecarlo(args) => montecarlo::run(args),
        Command::Design(args) => design::run(args),
        Command::Run(args) => run::run(args),
    }
}
