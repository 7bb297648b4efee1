//! Throughput of the simulator: rows generated per second with no output, and the
//! time to write a 24-hour 1 kHz log (8.64·10⁷ rows) as CSV.
//!
//! `cargo bench -p gyrocompass-sim --bench throughput` — environment:
//! `GYRO_BENCH_HOURS` (default 24) of logged time at `GYRO_BENCH_RATE_HZ` (default 1000),
//! `GYRO_BENCH_DIR` (default a temporary directory) for the CSV file.

use std::time::Instant;

use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::engine::{simulate, Row, Sink};
use gyrocompass_sim::writer::{self, Layout};
use gyrocompass_sim::{preset, Model, SimError};

/// Counts rows and keeps a checksum so the optimiser cannot drop the work.
#[derive(Default)]
struct Null {
    rows: u64,
    checksum: f64,
}

impl Sink for Null {
    fn begin_power_on(&mut self, _: u32) -> Result<(), SimError> {
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        self.rows += 1;
        self.checksum += row.rate_dph;
        Ok(())
    }
    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

/// CPU time of this thread, s, from Linux's `/proc/thread-self/schedstat` (time on a CPU, ns):
/// the machine is shared, so rows per CPU-second is the per-core figure; `None` elsewhere.
fn cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn per_cpu(rows: u64, cpu0: Option<f64>) -> String {
    match (cpu0, cpu_s()) {
        (Some(a), Some(b)) if b > a => format!(
            ", {:.3} s on the CPU = {:.3e} rows per CPU-second",
            b - a,
            rows as f64 / (b - a)
        ),
        _ => String::new(),
    }
}

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The `cvg43-paper` sensor at `rate_hz`, one power-on of back-to-back cycles logging at least
/// `hours` (the number of cycles from the rows of a one-cycle run).
fn model(hours: f64, rate_hz: f64, cyclogram: &Cyclogram) -> Model {
    let mut m = preset::cvg43_paper();
    m.output.rate_hz = rate_hz;
    m.output.internal_rate_hz = m.output.internal_rate_hz.max(rate_hz);
    m.campaign.power_ons = 1;
    m.campaign.warmup_s = 0.0;
    m.campaign.run_gap_s = 0.0;
    m.campaign.cycles_per_power_on = 1;
    m.campaign.cycles_per_run = 1;
    let mut one = Null::default();
    if let Err(e) = simulate(&m, cyclogram, 1, &mut one) {
        eprintln!("simulate: {e}");
        std::process::exit(1);
    }
    let target = (hours * 3600.0 * rate_hz).ceil();
    let cycles = ((target / one.rows.max(1) as f64).ceil() as u32).max(1);
    m.campaign.cycles_per_power_on = cycles;
    m.campaign.cycles_per_run = cycles;
    m
}

fn main() {
    let hours = env_f64("GYRO_BENCH_HOURS", 24.0);
    let rate_hz = env_f64("GYRO_BENCH_RATE_HZ", 1000.0);
    let cyclogram = Cyclogram::paper();
    let model = model(hours, rate_hz, &cyclogram);

    let cpu0 = cpu_s();
    let start = Instant::now();
    let mut null = Null::default();
    let truth = match simulate(&model, &cyclogram, 1, &mut null) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("simulate: {e}");
            std::process::exit(1);
        }
    };
    let gen_s = start.elapsed().as_secs_f64();
    println!(
        "generate: {} rows ({:.2} h logged at {rate_hz} Hz, {} dwells) in {gen_s:.3} s = {:.3e} rows/s{} (checksum {:.6e})",
        null.rows,
        null.rows as f64 / rate_hz / 3600.0,
        truth.dwells.len(),
        null.rows as f64 / gen_s,
        per_cpu(null.rows, cpu0),
        null.checksum
    );

    let tmp;
    let dir = match std::env::var("GYRO_BENCH_DIR") {
        Ok(d) => std::path::PathBuf::from(d),
        Err(_) => {
            tmp = tempfile::tempdir().expect("a temporary directory");
            tmp.path().to_path_buf()
        }
    };
    let cpu0 = cpu_s();
    let start = Instant::now();
    let written = match writer::write_campaign(&dir, &model, &cyclogram, 1, Layout::default()) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("write: {e}");
            std::process::exit(1);
        }
    };
    let write_s = start.elapsed().as_secs_f64();
    let bytes: u64 = written
        .logs
        .iter()
        .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
        .sum();
    println!(
        "write csv: {} rows, {:.1} MB in {write_s:.3} s = {:.3e} rows/s, {:.1} MB/s{}",
        null.rows,
        bytes as f64 / 1e6,
        null.rows as f64 / write_s,
        bytes as f64 / 1e6 / write_s,
        per_cpu(null.rows, cpu0)
    );
}
