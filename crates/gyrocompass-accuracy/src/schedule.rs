//! The timeline of one cycle as the simulator runs it, and the weight that the dwell reduction
//! gives each sample.
//!
//! The cycle is laid out by the simulator's own timeline (`gyrocompass_sim::timeline`, without
//! the move jitter): re-homing, then for each step a move, `table_settle_s` of settling and the
//! dwell, every duration in whole output samples, sample k stamped (k + ½)/f. The processing cuts `settle_cut_s` at the start of each dwell and
//! reduces the rest: the plain mean weighs every sample 1/n; the paper's reduction (w-sample
//! moving average, then the mean of the n − w + 1 averages) weighs sample k by
//! min(k + 1, w, n − k, n − w + 1)/(w (n − w + 1)), a trapezoid.

use gyrocompass_core::geometry::Axis;
use gyrocompass_core::reduction::{preaverage_window, Reduction};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::timeline::{self, CycleTiming};

use crate::AccuracyError;

/// How the schedule is run and reduced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleOptions {
    /// Output sample rate, Hz.
    pub rate_hz: f64,
    /// Settling of the table after each move before the dwell's rows start, s.
    pub table_settle_s: f64,
    /// Re-homing time at the start of a cycle, s.
    pub rehome_s: f64,
    /// The reduction (`Mean` or `Paper`; the median and trimmed means are taken as the mean).
    pub reduction: Reduction,
    /// Pre-averaging window of the paper's reduction, s.
    pub preaverage_s: f64,
    /// Time cut by the processing at the start of each dwell (`process --settle`), s.
    pub settle_cut_s: f64,
}

impl Default for ScheduleOptions {
    /// 1 Hz, the simulator's default 3 s settling and 20 s re-homing, the plain mean.
    fn default() -> Self {
        Self {
            rate_hz: 1.0,
            table_settle_s: 3.0,
            rehome_s: 20.0,
            reduction: Reduction::Mean,
            preaverage_s: 60.0,
            settle_cut_s: 0.0,
        }
    }
}

impl ScheduleOptions {
    /// Checks the options: a positive finite rate, finite non-negative times.
    ///
    /// # Errors
    /// [`AccuracyError::Invalid`] naming the option.
    pub fn check(&self) -> Result<(), AccuracyError> {
        let f = self.rate_hz;
        if !(f.is_finite() && f > 0.0) {
            return Err(AccuracyError::invalid("rate_hz", "must be positive"));
        }
        for (name, v) in [
            ("table_settle_s", self.table_settle_s),
            ("rehome_s", self.rehome_s),
            ("settle_cut_s", self.settle_cut_s),
            ("preaverage_s", self.preaverage_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(AccuracyError::invalid(name, "must be a finite number >= 0"));
            }
        }
        Ok(())
    }

    /// The timing of a simulator model (rate, settling, re-homing) with a reduction.
    pub fn from_sim_model(
        model: &gyrocompass_sim::Model,
        reduction: Reduction,
        preaverage_s: f64,
        settle_cut_s: f64,
    ) -> Self {
        Self {
            rate_hz: model.output.rate_hz,
            table_settle_s: model.table.settle_s,
            rehome_s: model.table.rehome_s,
            reduction,
            preaverage_s,
            settle_cut_s,
        }
    }
}

/// One dwell of the schedule as the estimators see it.
#[derive(Debug, Clone, PartialEq)]
pub struct DwellTiming {
    /// Index of the position in the cyclogram's labels.
    pub position: usize,
    /// The nominal axis.
    pub axis: Axis,
    /// Time of the first used sample, s from the start of the cycle.
    pub first_s: f64,
    /// Sampling interval, s.
    pub interval_s: f64,
    /// Reduction weight of each used sample (summing to 1).
    pub weights: Vec<f64>,
}

impl DwellTiming {
    /// Time of used sample k, s.
    pub fn time_s(&self, k: usize) -> f64 {
        self.first_s + k as f64 * self.interval_s
    }

    /// Time of the last used sample, s.
    pub fn last_s(&self) -> f64 {
        self.time_s(self.weights.len().saturating_sub(1))
    }

    /// Mid-dwell time as `process` reports it (midpoint of first and last sample), s.
    pub fn mid_s(&self) -> f64 {
        0.5 * (self.first_s + self.last_s())
    }

    /// Weighted mean time of the samples, s.
    pub fn weighted_time_s(&self) -> f64 {
        self.weights
            .iter()
            .enumerate()
            .map(|(k, w)| w * self.time_s(k))
            .sum()
    }
}

/// The dwells of one cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// The dwells in order.
    pub dwells: Vec<DwellTiming>,
    /// Length of the cycle from the start of the re-homing to the end of the last dwell, s.
    pub cycle_s: f64,
    /// Sum of the dwell times, s.
    pub measurement_s: f64,
}

/// Most samples of one cycle (moves, settling and dwells) that a prediction lays out: the
/// paper's cyclogram at 1 kHz is 1.1·10⁶. Each used sample holds a weight, so a bigger schedule
/// is refused before anything is allocated.
pub const MAX_CYCLE_SAMPLES: f64 = 1.0e7;

impl Schedule {
    /// The schedule of `cyclogram` under `options`.
    ///
    /// # Errors
    /// [`AccuracyError::Invalid`] for a non-positive rate, a negative settling time or a dwell
    /// that the settling cut leaves with fewer than two samples.
    pub fn new(cyclogram: &Cyclogram, options: &ScheduleOptions) -> Result<Self, AccuracyError> {
        options.check()?;
        let f = options.rate_hz;
        // The cycle's length in samples, counted in f64 so that no input overflows.
        let (move_rows, other_rows) =
            timeline::cycle_rows(cyclogram, f, options.rehome_s, options.table_settle_s);
        let total = move_rows + other_rows;
        if total.is_nan() || total > MAX_CYCLE_SAMPLES {
            return Err(AccuracyError::invalid(
                "cyclogram",
                &format!(
                    "one cycle has {total:.3e} samples at {f} Hz, more than the limit of {MAX_CYCLE_SAMPLES:.0e} (shorter dwells or a lower rate)"
                ),
            ));
        }
        let timing = CycleTiming {
            rate_hz: f,
            rehome_s: options.rehome_s,
            settle_s: options.table_settle_s,
        };
        let mut end_row: u64 = 0;
        let mut dwells = Vec::with_capacity(cyclogram.steps().len());
        for slot in timeline::nominal_steps(cyclogram, &timing) {
            let step = &cyclogram.steps()[slot.step];
            let n = slot.dwell_rows;
            let t0 = timeline::row_time_s(slot.dwell_first_row, f);
            // process cuts samples with t − t0 < settle.
            let cut = ((options.settle_cut_s * f).ceil() as u64).min(n);
            let used = (n - cut) as usize;
            if used < 2 {
                return Err(AccuracyError::invalid(
                    &format!("sequence[{}]", slot.step),
                    "the dwell has fewer than two samples after the settling cut",
                ));
            }
            dwells.push(DwellTiming {
                position: step.position,
                axis: cyclogram.positions()[step.position].axis(),
                first_s: t0 + cut as f64 / f,
                interval_s: 1.0 / f,
                weights: weights(used, options, f),
            });
            end_row = slot.end_row();
        }
        Ok(Self {
            dwells,
            cycle_s: end_row as f64 / f,
            measurement_s: cyclogram.dwell_total_s(),
        })
    }
}

/// Reduction weights of `n` samples.
fn weights(n: usize, options: &ScheduleOptions, rate_hz: f64) -> Vec<f64> {
    let window = preaverage_window(options.preaverage_s, 1.0 / rate_hz);
    reduction_weights(n, options.reduction, window)
}

/// The weight of each of `n` samples in the value of `reduction` with a pre-averaging window of
/// `window` samples (the median and trimmed means are taken as the mean).
pub fn reduction_weights(n: usize, reduction: Reduction, window: usize) -> Vec<f64> {
    match reduction {
        Reduction::Paper => {
            let w = window.clamp(1, n.max(1));
            let windows = n + 1 - w;
            let norm = (w * windows) as f64;
            (0..n)
                .map(|k| (k + 1).min(w).min(n - k).min(windows) as f64 / norm)
                .collect()
        }
        Reduction::Mean | Reduction::Median | Reduction::Trimmed { .. } => {
            vec![1.0 / n as f64; n]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_timeline_matches_the_simulator() {
        let c = Cyclogram::paper();
        let s = Schedule::new(&c, &ScheduleOptions::default()).unwrap();
        assert_eq!(s.dwells.len(), 8);
        // Re-home 20 s, settle 3 s: U1 starts at row 23.
        assert_eq!(s.dwells[0].first_s, 23.5);
        // 90° move = 5 + 10·0.5 = 10 s, settle 3 s after U1's 120 rows.
        assert_eq!(s.dwells[1].first_s, 23.5 + 120.0 + 13.0);
        assert!(s.dwells.iter().all(|d| d.weights.len() == 120));
    }

    #[test]
    fn paper_weights_are_the_reduction() {
        let opts = ScheduleOptions {
            reduction: Reduction::Paper,
            preaverage_s: 3.0,
            ..ScheduleOptions::default()
        };
        let w = weights(5, &opts, 1.0);
        // 1..=5 with w = 3: the moving averages 2, 3, 4 average to 3 = Σ w_k x_k.
        let v: f64 = w.iter().zip(1..=5).map(|(w, x)| w * x as f64).sum();
        assert!((v - 3.0).abs() < 1e-15);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }
}
