//! Writes a long labelled log of the paper's cyclogram for the `process` benchmark
//! (BENCHMARKS.md): `cargo run --release -p gyrocompass-io --example make_big_log -- OUT.csv
//! [HOURS] [RATE_HZ]` (default 24 h at 1 kHz = 8.64e7 rows). Continuous cycles, 10 s moves with
//! an empty `position`, a 2.5 s ripple of 250 °/h and a deterministic pseudo-random white noise.

use std::io::{BufWriter, Write};

use gyrocompass_core::earth::{site_projection_dph, Site, SiteDeg};
use gyrocompass_pipeline::Cyclogram;

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).map_or("big.csv", String::as_str);
    let hours: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(24.0);
    let rate_hz: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1000.0);
    let cyclogram = Cyclogram::paper();
    let site = Site::from_deg(SiteDeg {
        latitude_deg: 50.429,
        azimuth_deg: 18.887,
    });
    let n = (hours * 3600.0 * rate_hz).round() as u64;
    let dt = 1.0 / rate_hz;
    let move_s = 10.0;
    let mut w = BufWriter::with_capacity(1 << 22, std::fs::File::create(out)?);
    writeln!(
        w,
        "# benchmark log: paper cyclogram, {hours} h at {rate_hz} Hz"
    )?;
    writeln!(w, "time_s,rate_dph,position")?;
    let step_len: Vec<f64> = cyclogram
        .steps()
        .iter()
        .map(|s| s.dwell_s + move_s)
        .collect();
    let cycle_len: f64 = step_len.iter().sum();
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for i in 0..n {
        let t = i as f64 * dt;
        let mut in_cycle = t % cycle_len;
        let mut step = 0;
        while in_cycle >= step_len[step] {
            in_cycle -= step_len[step];
            step += 1;
        }
        let s = &cyclogram.steps()[step];
        let axis = cyclogram.positions()[s.position].axis();
        // xorshift64*: a fast, deterministic noise source (not for statistics).
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        let rate = -38.0
            + 1.02 * site_projection_dph(&site, &axis)
            + 250.0 * (std::f64::consts::TAU * t / 2.5).sin()
            + (u - 0.5) * 2.0;
        let label = if in_cycle < move_s {
            ""
        } else {
            s.label.as_str()
        };
        writeln!(w, "{t:.3},{rate:.4},{label}")?;
    }
    w.flush()
}
