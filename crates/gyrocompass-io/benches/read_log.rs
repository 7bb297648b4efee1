//! The log reader alone, against the machine's limit: how fast `LogReader` hands a log's
//! samples over (read, split, parse, time order; no segmentation or reduction), and how fast the
//! same file is merely read.
//!
//! `cargo bench -p gyrocompass-io --bench read_log -- LOG.csv [REPEAT]` (default: 3 repeats; a
//! log of `cargo run --release -p gyrocompass-io --example make_big_log -- LOG.csv 5.555556
//! 1000`). Each line gives the wall time and the CPU time of the whole process (user + system,
//! from `/proc/self/stat`) spent in the stage: on a shared machine the CPU time is the steady
//! figure. The labels are the paper's cyclogram's (U1–U6).

use std::io::Read;
use std::path::Path;
use std::time::Instant;

use gyrocompass_io::log::{LogOptions, LogReader, SampleRun};

/// User + system time of this process, s (Linux's `/proc/self/stat`, in 1/100 s; `None`
/// elsewhere).
fn cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = text.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let user: f64 = fields.get(11)?.parse().ok()?;
    let system: f64 = fields.get(12)?.parse().ok()?;
    Some((user + system) / 100.0)
}

/// Runs `f`, prints its wall and CPU time and its rows per second under `label`.
fn stage(label: &str, f: impl FnOnce() -> u64) {
    let (t0, c0) = (Instant::now(), cpu_s());
    let rows = f();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (c0, cpu_s()) {
        (Some(a), Some(b)) => format!("{:6.2}", b - a),
        _ => "     -".into(),
    };
    println!(
        "{label:<28} wall {wall:6.3} s  cpu {cpu} s  {rows:>10} rows  {:9.3e} rows/s",
        rows as f64 / wall
    );
}

fn main() {
    // `cargo bench` passes `--bench`; the first other argument is the log.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let Some(path) = args.first() else {
        eprintln!("usage: cargo bench -p gyrocompass-io --bench read_log -- LOG.csv [REPEAT]");
        return;
    };
    let repeat: usize = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(3);
    let labels: Vec<String> = (1..=6).map(|i| format!("U{i}")).collect();
    for _ in 0..repeat {
        stage("limit: read 1 MiB blocks", || {
            let mut file = std::fs::File::open(path).expect("the log opens");
            let mut buf = vec![0u8; 1 << 20];
            let mut lines = 0u64;
            loop {
                let n = file.read(&mut buf).expect("the log reads");
                if n == 0 {
                    break lines;
                }
                lines += memchr::memchr_iter(b'\n', &buf[..n]).count() as u64;
            }
        });
        stage("LogReader::next_run", || {
            let mut reader = LogReader::open(Path::new(path), &labels, &LogOptions::default())
                .expect("the log opens");
            let mut run = SampleRun::default();
            let mut rows = 0u64;
            let mut sum = 0.0;
            while reader.next_run(&mut run).expect("the log parses") {
                rows += run.len() as u64;
                sum += run.rates_dph.iter().sum::<f64>();
            }
            std::hint::black_box(sum);
            rows
        });
    }
}
