//! Where a Monte Carlo cycle's time goes: the whole cycle as `montecarlo` runs it (simulator
//! rows into the session, dwells reduced), the simulator alone (rows into a sink that only
//! counts them; once reading the moves' rates, once declining them as Monte Carlo's session
//! does), and the limit below which a faster simulator cannot take a cycle — the
//! session and the estimators alone on the same rows, simulated beforehand and held in memory.
//!
//! `cargo bench -p gyrocompass-accuracy --bench montecarlo_limit` — environment:
//! `GYRO_BENCH_PRESET` (default `cvg43-paper`), `GYRO_BENCH_RUNS` (default 3000). One thread;
//! CPU time of the thread from `/proc/thread-self/schedstat`, so that the figures per core
//! hold on a shared machine.

use std::time::Instant;

use gyrocompass_accuracy::estimators::{self, Estimator};
use gyrocompass_accuracy::montecarlo::{run_seed, session_options, simulate_cycle_with};
use gyrocompass_core::estimate::Observation;
use gyrocompass_pipeline::dwell::DwellOptions;
use gyrocompass_pipeline::session::{Event, PositionKind, Session, SourceEnd, SourceInfo};
use gyrocompass_pipeline::source::{LogLayout, Sample};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::{preset, Row, SimError, Sink};

/// CPU time of this thread, s (Linux); wall time elsewhere.
fn cpu_s(start: Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse::<f64>().ok())
        .map_or_else(|| start.elapsed().as_secs_f64(), |ns| ns * 1e-9)
}

/// Counts rows and sums the rates so that the work is not optimised away; reads the moves'
/// rates or, as Monte Carlo's session, declines them.
#[derive(Default)]
struct Count(u64, f64, bool);

impl Sink for Count {
    fn begin_power_on(&mut self, _: u32) -> Result<(), SimError> {
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        self.0 += 1;
        self.1 += row.rate_dph;
        Ok(())
    }
    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    fn reads_move_rates(&self) -> bool {
        !self.2
    }
}

/// Keeps the rows as the session's samples.
struct Record<'a>(&'a Cyclogram, Vec<Sample>);

impl Sink for Record<'_> {
    fn begin_power_on(&mut self, _: u32) -> Result<(), SimError> {
        Ok(())
    }
    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        self.1.push(Sample {
            line: self.1.len() as u64 + 1,
            time_s: row.time_s,
            rate_dph: row.rate_dph,
            position: row.label.and_then(|l| self.0.position_of(l)),
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: None,
            temperature_c: None,
            tilt: row.tilt,
        });
        Ok(())
    }
    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

fn main() {
    let name = std::env::var("GYRO_BENCH_PRESET").unwrap_or_else(|_| "cvg43-paper".into());
    let runs: u64 = std::env::var("GYRO_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3000);
    let Ok(mut model) = preset::by_name(&name) else {
        eprintln!("unknown preset {name}");
        std::process::exit(2);
    };
    // The model of `montecarlo::run`: one cycle, moves at one sub-step per row.
    model.campaign.power_ons = 1;
    model.campaign.cycles_per_power_on = 1;
    model.campaign.cycles_per_run = 1;
    model.output.internal_rate_hz = model.output.rate_hz;
    let cyclogram = Cyclogram::paper();
    let options = session_options(&cyclogram, &DwellOptions::default());
    let roles = estimators::paper_dwells(&cyclogram);
    // GLS needs the noise model's gain; the other five are solved as `montecarlo` solves them.
    let kinds: Vec<Estimator> = Estimator::ALL
        .iter()
        .copied()
        .filter(|k| *k != Estimator::Gls)
        .collect();
    let seeds: Vec<u64> = (0..runs).map(|i| run_seed(1, i)).collect();
    let per_cycle = |s: f64| s / runs as f64 * 1e3;

    let t = Instant::now();
    let c0 = cpu_s(t);
    let mut dwells = 0usize;
    for &seed in &seeds {
        match simulate_cycle_with(&model, &options, seed) {
            Ok(obs) => dwells += obs.len(),
            Err(e) => {
                eprintln!("cycle: {e}");
                std::process::exit(1);
            }
        }
    }
    let whole = cpu_s(t) - c0;

    let simulate_all = |count: &mut Count| {
        let c0 = cpu_s(t);
        for &seed in &seeds {
            if let Err(e) = gyrocompass_sim::simulate(&model, &cyclogram, seed, count) {
                eprintln!("simulate: {e}");
                std::process::exit(1);
            }
        }
        cpu_s(t) - c0
    };
    let mut count = Count::default();
    let sim = simulate_all(&mut count);
    let mut dwells_count = Count(0, 0.0, true);
    let sim_dwells = simulate_all(&mut dwells_count);

    let recorded: Vec<Vec<Sample>> = seeds
        .iter()
        .map(|&seed| {
            let mut rec = Record(&cyclogram, Vec::new());
            let _ = gyrocompass_sim::simulate(&model, &cyclogram, seed, &mut rec);
            rec.1
        })
        .collect();
    let c0 = cpu_s(t);
    let mut solved = 0usize;
    let mut events = Vec::new();
    for samples in &recorded {
        let mut session = Session::new(&options).dwells_only();
        let info = SourceInfo {
            name: "<recorded>".into(),
            layout: LogLayout::labelled(),
            position: PositionKind::Sequence,
        };
        let mut obs: Vec<Observation> = Vec::with_capacity(cyclogram.steps().len());
        let mut keep = |events: &mut Vec<Event>| {
            for e in events.drain(..) {
                if let Event::DwellReduced(d) = e {
                    obs.push(Observation {
                        axis: cyclogram.positions()[d.position].axis(),
                        time_s: d.mid_time_s(),
                        value_dph: d.value_dph,
                        sigma_dph: None,
                    });
                }
            }
        };
        let ok = session.begin_source(info, &mut events).is_ok()
            && samples.iter().all(|s| {
                let r = session.push(s, &mut events);
                keep(&mut events);
                r.is_ok()
            })
            && session
                .end_source(SourceEnd::default(), &mut events)
                .is_ok();
        keep(&mut events);
        if ok {
            solved += kinds
                .iter()
                .filter(|&&k| estimators::estimate(k, &obs, &roles, None).is_some())
                .count();
        }
    }
    let consumer = cpu_s(t) - c0;

    println!(
        "{name}, {runs} cycles, {} rows each, one thread (CPU time per cycle):",
        count.0 / runs
    );
    println!(
        "  whole cycle (simulate + session): {:.4} ms = {:.0} cycles per CPU-second ({dwells} dwells)",
        per_cycle(whole),
        runs as f64 / whole
    );
    println!(
        "  simulator alone:                  {:.4} ms (checksum {:.6e})",
        per_cycle(sim),
        count.1
    );
    println!(
        "  simulator alone, moves' rates declined (as montecarlo): {:.4} ms",
        per_cycle(sim_dwells),
    );
    println!(
        "  limit, session + {} estimators on recorded rows: {:.4} ms = {:.0} cycles per CPU-second ({solved} solutions)",
        kinds.len(),
        per_cycle(consumer),
        runs as f64 / consumer
    );
}
