//! Time of one dwell's reduction ([`reduce`], [`reduce_on_grid`]) on the dwells that
//! `gyrocompass process` reduces: a 1 kHz log's 2-min dwell (120 000 samples, 60 000-sample
//! pre-averaging window), the same with holes in its grid, and a Monte Carlo cycle's 1 Hz dwell
//! (120 samples, 60-sample window).
//!
//! `cargo bench -p gyrocompass-core --bench reduction`; criterion's figures are per dwell.

use std::hint::black_box;

use criterion::{criterion_main, BatchSize, Criterion};
use gyrocompass_core::reduction::{reduce, reduce_on_grid, Reduction};

/// A dwell's rates, °/h: a bias of 1e2 with a ±250 °/h ripple and seeded uniform noise.
fn dwell(n: usize) -> Vec<f64> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    (0..n)
        .map(|k| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let noise = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            100.0 + 250.0 * (k as f64 * 0.37).sin() + 10.0 * noise
        })
        .collect()
}

/// Each case on a fresh copy of its samples (the median sorts them).
fn bench(c: &mut Criterion) {
    let long = dwell(120_000);
    let short = dwell(120);
    // One sample in 50 lost: slots advance by 2 there.
    let slots: Vec<u64> = (0..long.len() as u64).map(|k| k + k / 50).collect();
    let cases = [
        ("paper 120k w60k", &long, Reduction::Paper, 60_000, false),
        ("median 120k w60k", &long, Reduction::Median, 60_000, false),
        (
            "paper 120k w60k holes",
            &long,
            Reduction::Paper,
            60_000,
            true,
        ),
        ("paper 120 w60", &short, Reduction::Paper, 60, false),
    ];
    for (name, xs, reduction, window, holes) in cases {
        c.bench_function(name, |b| {
            b.iter_batched_ref(
                || xs.to_vec(),
                |work| {
                    let r = if holes {
                        reduce_on_grid(work, &|k| slots[k], reduction, window)
                    } else {
                        reduce(work, reduction, window)
                    };
                    black_box(r)
                },
                BatchSize::LargeInput,
            )
        });
    }
}

/// The group (in a module of its own: the macro's function has no documentation).
mod group {
    criterion::criterion_group!(benches, super::bench);
}
criterion_main!(group::benches);
