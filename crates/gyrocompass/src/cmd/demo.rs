//! `gyrocompass demo`: simulates the paper's campaign with the `cvg43-paper` preset, processes
//! it the paper's way and prints the paper's table beside this run's numbers and the truth.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;
use gyrocompass_accuracy::demo::{paper_campaign, DemoNumbers, DemoRow};
use gyrocompass_io::process::process_paths;
use serde::Serialize;

/// Arguments of `gyrocompass demo`.
#[derive(Debug, Args)]
#[command(after_help = "EXAMPLES:
  gyrocompass demo
  gyrocompass demo --seed 7 --dir demo-files
  gyrocompass demo --format json

Simulates the paper's campaign (preset cvg43-paper: two power-ons 300 h apart, cycles 4 h apart,
the paper's cyclogram, 1 s output), processes it with the paper's method (1-min pre-averaging,
eqs. 2, 3, 10-12; the scale ratio of eq. 11 from the first series, as the paper did) and prints,
for every row of the paper's table, the paper's value, this run's value and the simulation's
truth. Deterministic for a given --seed.

EXIT STATUS:
  0  success
  1  a file could not be written or read
  2  bad usage")]
pub struct DemoArgs {
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub seed: u64,
    /// Where to write the logs (default: a folder in the system's temporary directory).
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: DemoFormat,
}

/// Output formats of `demo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DemoFormat {
    /// The side-by-side table.
    Table,
    /// The same rows and the headline numbers as JSON.
    Json,
}

/// The whole demo output.
#[derive(Debug, Clone, Serialize)]
pub struct DemoOutput {
    /// The seed.
    pub seed: u64,
    /// Where the logs are.
    pub dir: String,
    /// The log files.
    pub logs: Vec<String>,
    /// The comparison rows.
    pub rows: Vec<DemoRow>,
    /// The numbers.
    pub numbers: DemoNumbers,
    /// Commands that reproduce this run.
    pub reproduce: Vec<String>,
}

/// Runs the demo into `dir` and returns its output.
pub fn demo(seed: u64, dir: &Path) -> anyhow::Result<DemoOutput> {
    let run = paper_campaign(seed, dir, |logs, options| -> anyhow::Result<_> {
        Ok(process_paths(logs, options)?)
    })?;
    let latitude = run.latitude_deg;
    let k = run.numbers.k_ratio;
    let (rows, numbers) = (run.rows, run.numbers);
    let logs: Vec<String> = run.logs.iter().map(|p| p.display().to_string()).collect();
    let d = dir.display();
    let mut reproduce = vec![
        format!("gyrocompass demo --seed {seed}"),
        format!("gyrocompass simulate --preset cvg43-paper --seed {seed} -o {d}"),
        format!(
            "gyrocompass process {} --latitude {latitude}",
            logs.join(" ")
        ),
    ];
    if let Some(k) = k {
        reproduce.push(format!(
            "gyrocompass process {} --latitude {latitude} --k-ratio {k}",
            logs.join(" ")
        ));
    }
    Ok(DemoOutput {
        seed,
        dir: d.to_string(),
        logs,
        rows,
        numbers,
        reproduce,
    })
}

/// Lays the output out as a table.
pub fn render(out: &DemoOutput) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "gyrocompass demo: preset cvg43-paper, seed {} — two power-ons 300 h apart, cycles 4 h apart, \
         the paper's cyclogram, 1 s output, processed with the paper's method",
        out.seed
    );
    let _ = writeln!(s);
    let widths = [
        out.rows
            .iter()
            .map(|r| r.quantity.chars().count())
            .max()
            .unwrap_or(0)
            .max(8),
        out.rows
            .iter()
            .map(|r| r.paper.chars().count())
            .max()
            .unwrap_or(0)
            .max(5),
        out.rows
            .iter()
            .map(|r| r.this_run.chars().count())
            .max()
            .unwrap_or(0)
            .max(8),
    ];
    let pad = |text: &str, w: usize| {
        format!(
            "{text}{}",
            " ".repeat(w.saturating_sub(text.chars().count()))
        )
    };
    let _ = writeln!(
        s,
        "{}  {}  {}  truth",
        pad("quantity", widths[0]),
        pad("paper", widths[1]),
        pad("this run", widths[2])
    );
    for r in &out.rows {
        let _ = writeln!(
            s,
            "{}  {}  {}  {}",
            pad(&r.quantity, widths[0]),
            pad(&r.paper, widths[1]),
            pad(&r.this_run, widths[2]),
            r.truth
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "The series differ through the table's level creep and the bias wander of the preset (docs/simulator.md)."
    );
    let _ = writeln!(
        s,
        "files: {} ({}, truth.json)",
        out.dir,
        out.logs
            .iter()
            .map(|l| Path::new(l)
                .file_name()
                .map_or(l.clone(), |f| f.to_string_lossy().into_owned()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(s, "reproduce:");
    for c in &out.reproduce {
        let _ = writeln!(s, "  {c}");
    }
    s
}

/// Runs `demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let dir = args.dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("gyrocompass-demo-seed{}", args.seed))
    });
    let out = demo(args.seed, &dir)?;
    let text = match args.format {
        DemoFormat::Table => render(&out),
        DemoFormat::Json => serde_json::to_string_pretty(&out)? + "\n",
    };
    crate::exit::to_stdout(|o| Ok(o.write_all(text.as_bytes())?))
}
