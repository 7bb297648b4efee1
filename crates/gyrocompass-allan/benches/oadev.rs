//! Where the time of `gyrocompass allan --raw f64 --taus octave` goes, stage by stage, against
//! the machine's limit: one plain summing pass over the same array.
//!
//! `cargo bench -p gyrocompass-allan --bench oadev` — environment:
//! `GYRO_ALLAN_BENCH_FILE` (raw little-endian f64 rate samples; default: `GYRO_ALLAN_BENCH_N`
//! samples, default 10⁸, of seeded white noise made here), `GYRO_ALLAN_BENCH_TAUS` (default
//! `octave`), `GYRO_ALLAN_BENCH_REPEAT` (default 3: the deviation passes are run this many times).
//!
//! Each line gives the wall time and the CPU time of the whole process (user + system, from
//! `/proc/self/stat`) spent in the stage: on a shared machine the CPU time is the steady figure.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use gyrocompass_allan::deviation::{oadev_many, Kind};
use gyrocompass_allan::input::{self, RawType};
use gyrocompass_allan::{analyse, Options, PhaseRecord, TauSet};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// User + system time of this process, s (Linux's `/proc/self/stat`, in 1/100 s; `None`
/// elsewhere).
fn cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command name, which is in parentheses and may hold spaces.
    let rest = text.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let user: f64 = fields.get(11)?.parse().ok()?;
    let system: f64 = fields.get(12)?.parse().ok()?;
    Some((user + system) / 100.0)
}

/// Runs `f`, prints its wall and CPU time under `label`, returns its value.
fn stage<T>(label: &str, bytes: usize, f: impl FnOnce() -> T) -> T {
    let (t0, c0) = (Instant::now(), cpu_s());
    let out = f();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (c0, cpu_s()) {
        (Some(a), Some(b)) => format!("{:7.2}", b - a),
        _ => "      ?".to_string(),
    };
    let rate = if bytes > 0 {
        format!("  {:6.2} GB/s", bytes as f64 / wall / 1e9)
    } else {
        String::new()
    };
    println!("{label:<44} wall {wall:7.3} s  cpu {cpu} s{rate}");
    out
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Seeded unit white noise.
fn white_noise(n: usize) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20261213);
    (0..n).map(|_| StandardNormal.sample(&mut rng)).collect()
}

/// The plain pass: four independent sums so that the adder's latency does not hide the memory.
fn plain_sum(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let tail: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    acc.iter().sum::<f64>() + tail
}

fn main() {
    let taus: TauSet = std::env::var("GYRO_ALLAN_BENCH_TAUS")
        .unwrap_or_else(|_| "octave".to_string())
        .parse()
        .unwrap_or(TauSet::Octave);
    let repeat = env_usize("GYRO_ALLAN_BENCH_REPEAT", 3);
    let loadavg = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "gyrocompass-allan oadev bench: {} threads, load average {}",
        rayon::current_num_threads(),
        loadavg
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    let values = match std::env::var_os("GYRO_ALLAN_BENCH_FILE") {
        Some(path) => {
            let path = PathBuf::from(path);
            let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) as usize;
            stage("read raw f64 (input::read_raw)", len, || {
                input::read_raw(&path, RawType::F64, 1.0, &mut |_| {})
            })
            .unwrap_or_else(|e| {
                eprintln!("{e}");
                std::process::exit(1)
            })
        }
        None => {
            let n = env_usize("GYRO_ALLAN_BENCH_N", 100_000_000);
            stage("make white noise", 0, || white_noise(n))
        }
    };
    let n = values.len();
    println!("{n} samples, {} MB", n * 8 / 1_000_000);
    for _ in 0..repeat {
        let s = stage("limit: one plain summing pass", n * 8, || {
            plain_sum(black_box(&values))
        });
        black_box(s);
    }
    let record = stage("integrate (PhaseRecord::from_rate)", n * 8, || {
        PhaseRecord::from_rate(values, 1.0)
    })
    .unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let factors = taus
        .factors(Kind::Oadev, record.len(), 1.0)
        .unwrap_or_default();
    let mut last = Vec::new();
    for _ in 0..repeat {
        let label = format!("OADEV, {} factors (oadev_many)", factors.len());
        last = stage(&label, 0, || oadev_many(&record, &factors, &|_| {}));
    }
    let options = Options {
        kind: Kind::Oadev,
        taus,
        extra_confidence: None,
    };
    let rows = stage("whole analysis (analyse: + noise id, EDF)", 0, || {
        analyse(&record, &options, &|_| {})
    });
    let first = last
        .first()
        .copied()
        .flatten()
        .map_or(f64::NAN, |p| p.deviation);
    let count = rows.map_or(0, |r| r.len());
    println!(
        "OADEV(m = {}) = {first:.11}, {count} rows",
        factors.first().unwrap_or(&0)
    );
}
