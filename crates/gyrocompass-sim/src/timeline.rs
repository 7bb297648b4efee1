//! The timeline of a simulated campaign: the row grid, how long a move, the settling and a dwell
//! take, the trapezoidal move profile, and what a campaign costs. The simulator walks it
//! ([`crate::engine`], with the move jitter drawn there), and the prediction, Monte Carlo and the
//! schedule design lay out a cycle with it (`gyrocompass_accuracy::schedule`), so the two cannot
//! drift apart.
//!
//! # Time
//! All rows of a campaign sit on one grid: row n covers [n/f, (n+1)/f) of campaign time (f the
//! output rate) and is stamped at its middle, (n + ½)/f. Every duration (dwell, move, settling,
//! gaps) is rounded to whole rows, so that a dwell of 120 s at 1 Hz is exactly 120 labelled rows;
//! a move and a dwell have at least one row.
//!
//! # Moves
//! A cycle starts with a re-homing move of `max(rehome_s, move_s.max)` (a full turn and the way
//! back). Every other move takes `move_s.min + (move_s.max − move_s.min)·min(1, size/180°)`, size
//! the larger of the azimuth change (the shorter way round) and the elevation change; the
//! simulator adds its `move_jitter_s` and clamps to the range. The table follows a trapezoidal
//! rate profile ([`trapezoid`]). After each move it settles for `settle_s`, then dwells.

use gyrocompass_pipeline::cyclogram::{MoveTime, Rotation};
use gyrocompass_pipeline::Cyclogram;

use crate::model::Model;
use crate::SimError;

/// Whole rows in `duration_s` at `rate_hz` (negative durations are no rows).
pub fn rows(duration_s: f64, rate_hz: f64) -> u64 {
    (duration_s * rate_hz).round().max(0.0) as u64
}

/// [`rows`] counted in `f64`, so that no input overflows (for the size checks).
pub fn rows_f64(duration_s: f64, rate_hz: f64) -> f64 {
    (duration_s * rate_hz).round().max(0.0)
}

/// Rows of a move of `duration_s` (at least one).
pub fn move_rows(duration_s: f64, rate_hz: f64) -> u64 {
    rows(duration_s, rate_hz).max(1)
}

/// Rows of a dwell of `dwell_s` (at least one).
pub fn dwell_rows(dwell_s: f64, rate_hz: f64) -> u64 {
    rows(dwell_s, rate_hz).max(1)
}

/// The stamp of row `n`: the middle of its interval, s.
pub fn row_time_s(n: u64, rate_hz: f64) -> f64 {
    (n as f64 + 0.5) / rate_hz
}

/// The angles a move turns through, degrees: θ the shorter way round (in [−180, 180]), the
/// elevation as it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// Change of θ, degrees.
    pub d_theta_deg: f64,
    /// Change of elevation, degrees.
    pub d_elevation_deg: f64,
}

impl Move {
    /// The move from (θ, elevation) `from` to `to`, degrees.
    pub fn between(from_deg: (f64, f64), to_deg: (f64, f64)) -> Self {
        let mut d_theta_deg = to_deg.0 - from_deg.0;
        d_theta_deg -= 360.0 * (d_theta_deg / 360.0).round();
        Self {
            d_theta_deg,
            d_elevation_deg: to_deg.1 - from_deg.1,
        }
    }

    /// The move's size as a fraction of a half turn, in [0, 1].
    pub fn size(&self) -> f64 {
        (self.d_theta_deg.abs().max(self.d_elevation_deg.abs()) / 180.0).min(1.0)
    }

    /// The move's duration without jitter, s (may leave the range by an ulp: the simulator
    /// clamps after adding its jitter).
    pub fn nominal_s(&self, range: MoveTime) -> f64 {
        range.min + (range.max - range.min) * self.size()
    }
}

/// Duration of the re-homing move that starts every cycle, s.
pub fn rehome_move_s(range: MoveTime, rehome_s: f64) -> f64 {
    rehome_s.max(range.max)
}

/// Move time between two positions of `cyclogram` (indices into its positions) by the
/// simulator's rule without jitter, s.
pub fn move_time_s(cyclogram: &Cyclogram, from: usize, to: usize) -> f64 {
    let a = &cyclogram.positions()[from];
    let b = &cyclogram.positions()[to];
    Move::between(
        (a.theta_deg, a.elevation_deg),
        (b.theta_deg, b.elevation_deg),
    )
    .nominal_s(cyclogram.move_s())
}

/// The timing of a table that a cycle is laid out with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleTiming {
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// Re-homing time at the start of a cycle, s.
    pub rehome_s: f64,
    /// Settling after each move, s.
    pub settle_s: f64,
}

impl CycleTiming {
    /// The timing of a simulator model.
    pub fn of_model(model: &Model) -> Self {
        Self {
            rate_hz: model.output.rate_hz,
            rehome_s: model.table.rehome_s,
            settle_s: model.table.settle_s,
        }
    }
}

/// One step of a cycle laid out without jitter, rows counted from the start of the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalStep {
    /// Index of the step in the cyclogram's sequence.
    pub step: usize,
    /// First row of the dwell.
    pub dwell_first_row: u64,
    /// Rows of the dwell.
    pub dwell_rows: u64,
}

impl NominalStep {
    /// The row after the dwell's last.
    pub fn end_row(&self) -> u64 {
        self.dwell_first_row + self.dwell_rows
    }
}

/// The steps of one cycle of `cyclogram` with nominal moves (no jitter): re-homing, then for
/// each step its move, settling and dwell.
pub fn nominal_steps<'a>(
    cyclogram: &'a Cyclogram,
    timing: &'a CycleTiming,
) -> impl Iterator<Item = NominalStep> + 'a {
    let f = timing.rate_hz;
    let mut row: u64 = 0;
    let mut previous = cyclogram.steps().first().map_or(0, |s| s.position);
    cyclogram.steps().iter().enumerate().map(move |(i, step)| {
        let move_s = if i == 0 {
            rehome_move_s(cyclogram.move_s(), timing.rehome_s)
        } else {
            move_time_s(cyclogram, previous, step.position)
        };
        previous = step.position;
        row += move_rows(move_s, f);
        row += rows(timing.settle_s, f);
        let n = dwell_rows(step.dwell_s, f);
        let out = NominalStep {
            step: i,
            dwell_first_row: row,
            dwell_rows: n,
        };
        row += n;
        out
    })
}

/// Rows of one cycle at `rate_hz`, counted in `f64` so that no input overflows: (rows of the
/// moves at their longest, `move_s.max`, and of the first re-homing; rows of settling and
/// dwells), with the simulator's rounding and at least one row per move and dwell.
pub fn cycle_rows(cyclogram: &Cyclogram, rate_hz: f64, rehome_s: f64, settle_s: f64) -> (f64, f64) {
    let mut move_rows = 0.0;
    let mut other_rows = 0.0;
    for (i, step) in cyclogram.steps().iter().enumerate() {
        let move_s = if i == 0 {
            rehome_move_s(cyclogram.move_s(), rehome_s)
        } else {
            cyclogram.move_s().max
        };
        move_rows += rows_f64(move_s, rate_hz).max(1.0);
        other_rows += rows_f64(settle_s, rate_hz) + rows_f64(step.dwell_s, rate_hz).max(1.0);
    }
    (move_rows, other_rows)
}

/// Rows of a carousel's rotation at `rate_hz`: its `revolutions` turns, rounded to whole rows
/// (at least one).
pub fn rotation_rows(rotation: &Rotation, rate_hz: f64) -> u64 {
    dwell_rows(rotation.duration_s(), rate_hz)
}

/// Duration of the spin-up move that starts a carousel cycle, s: the table returns to the
/// rotation's start and reaches its rate, in the time of a re-homing.
pub fn spin_up_move_s(range: MoveTime, rehome_s: f64) -> f64 {
    rehome_move_s(range, rehome_s)
}

/// Duration of the stop after a carousel's rotation, s: a constant deceleration in `move_s.min`
/// (at least one row).
pub fn stop_move_s(range: MoveTime) -> f64 {
    range.min
}

/// Largest change of phase (the table angle, or `per_rev` times it for the rate ripple) over
/// which the engine integrates a rotation row with one three-point Gauss–Legendre rule, rad:
/// the rule's error is below 10⁻¹⁴ of the signal.
pub const ROTATION_NODE_STEP_RAD: f64 = 0.05;

/// Gauss–Legendre sub-intervals per row of a rotation at `rate_dps` with a rate ripple up to
/// `max_per_rev` cycles per revolution (at least one).
pub fn rotation_subintervals(rate_dps: f64, max_per_rev: u32, rate_hz: f64) -> u32 {
    let phase_rad = rate_dps.abs().to_radians() / rate_hz * f64::from(max_per_rev.max(1));
    (phase_rad / ROTATION_NODE_STEP_RAD)
        .ceil()
        .clamp(1.0, f64::from(u32::MAX)) as u32
}

/// θ where a carousel's stop leaves the table (not wrapped), degrees: the rotation's whole rows
/// at the rate, then half the rate over the stop (a constant deceleration).
pub fn stop_theta_deg(rotation: &Rotation, range: MoveTime, rate_hz: f64) -> f64 {
    let turned_s = rotation_rows(rotation, rate_hz) as f64 / rate_hz;
    let stop_s = move_rows(stop_move_s(range), rate_hz) as f64 / rate_hz;
    rotation.theta_deg_at(turned_s) + 0.5 * rotation.rate_dps * stop_s
}

/// One carousel cycle laid out without jitter, rows counted from the start of the cycle: the
/// spin-up, the rotation, the stop, then the static steps (move, settle, dwell).
#[derive(Debug, Clone, PartialEq)]
pub struct CarouselLayout {
    /// Rows of the spin-up move (the cycle's first rows).
    pub spin_up_rows: u64,
    /// First row of the rotation (`position` = the rotation's label).
    pub rotation_first_row: u64,
    /// Rows of the rotation.
    pub rotation_rows: u64,
    /// Rows of the stop after the rotation.
    pub stop_rows: u64,
    /// The static steps after the stop.
    pub steps: Vec<NominalStep>,
    /// Rows of the whole cycle.
    pub cycle_rows: u64,
}

/// The layout of one cycle of a carousel `cyclogram` with nominal moves (no jitter); `None` for
/// an indexing cyclogram.
pub fn carousel_layout(cyclogram: &Cyclogram, timing: &CycleTiming) -> Option<CarouselLayout> {
    let rotation = cyclogram.rotation()?;
    let f = timing.rate_hz;
    let range = cyclogram.move_s();
    let spin_up_rows = move_rows(spin_up_move_s(range, timing.rehome_s), f);
    let rotation_rows = rotation_rows(rotation, f);
    let stop_rows = move_rows(stop_move_s(range), f);
    let mut row = spin_up_rows + rotation_rows + stop_rows;
    let mut from = (stop_theta_deg(rotation, range, f), 0.0);
    let mut steps = Vec::with_capacity(cyclogram.steps().len());
    for (i, step) in cyclogram.steps().iter().enumerate() {
        let spec = &cyclogram.positions()[step.position];
        let to = (spec.theta_deg, spec.elevation_deg);
        row += move_rows(Move::between(from, to).nominal_s(range), f);
        row += rows(timing.settle_s, f);
        let n = dwell_rows(step.dwell_s, f);
        steps.push(NominalStep {
            step: i,
            dwell_first_row: row,
            dwell_rows: n,
        });
        row += n;
        from = to;
    }
    Some(CarouselLayout {
        spin_up_rows,
        rotation_first_row: spin_up_rows,
        rotation_rows,
        stop_rows,
        steps,
        cycle_rows: row,
    })
}

/// Rows of one carousel cycle, counted in `f64` so that no input overflows: (rows of the moves
/// at their longest — spin-up, stop, static moves at `move_s.max` —, rows of the rotation, of
/// settling and of the dwells, quadrature nodes of the rotation).
fn carousel_cycle_rows(
    cyclogram: &Cyclogram,
    rotation: &Rotation,
    model: &Model,
) -> (f64, f64, f64) {
    let f = model.output.rate_hz;
    let t = &model.table;
    let range = cyclogram.move_s();
    let mut move_rows = rows_f64(spin_up_move_s(range, t.rehome_s), f).max(1.0)
        + rows_f64(stop_move_s(range), f).max(1.0);
    let rotation_rows = rows_f64(rotation.duration_s(), f).max(1.0);
    let mut other_rows = rotation_rows;
    for step in cyclogram.steps() {
        move_rows += rows_f64(range.max, f).max(1.0);
        other_rows += rows_f64(t.settle_s, f) + rows_f64(step.dwell_s, f).max(1.0);
    }
    let max_per_rev = t.rate_ripple.iter().map(|r| r.per_rev).max().unwrap_or(1);
    let nodes = 3.0 * f64::from(rotation_subintervals(rotation.rate_dps, max_per_rev, f));
    (move_rows, other_rows, rotation_rows * nodes)
}

/// Trapezoidal move profile at normalised time τ ∈ [0, 1] with acceleration fraction `f`:
/// (fraction of the angle done, rate in angle per unit τ).
pub fn trapezoid(tau: f64, f: f64) -> (f64, f64) {
    let tau = tau.clamp(0.0, 1.0);
    let v = 1.0 / (1.0 - f);
    if f <= 0.0 {
        return (tau, 1.0);
    }
    let acc = v / f;
    if tau < f {
        (0.5 * acc * tau * tau, acc * tau)
    } else if tau <= 1.0 - f {
        (0.5 * v * f + v * (tau - f), v)
    } else {
        let r = 1.0 - tau;
        (1.0 - 0.5 * acc * r * r, acc * r)
    }
}

/// Cubic Hermite curve at τ ∈ [0, 1] from 0 at rate `m0` to `d` at rate `m1` (rates in angle
/// per unit τ): (angle, rate per unit τ). With `m1 = 0` and `d = m0/2` it is a constant
/// deceleration (a carousel's stop); with `m0 = 0` a spin-up from rest.
pub fn hermite(tau: f64, d: f64, m0: f64, m1: f64) -> (f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    let pos = (t3 - 2.0 * t2 + t) * m0 + (3.0 * t2 - 2.0 * t3) * d + (t3 - t2) * m1;
    let vel =
        (3.0 * t2 - 4.0 * t + 1.0) * m0 + (6.0 * t - 6.0 * t2) * d + (3.0 * t2 - 2.0 * t) * m1;
    (pos, vel)
}

/// Most rows one simulation writes (a 24 h log at 1 kHz is 8.64·10⁷ rows): a bigger request is
/// refused before the first row, instead of filling the disk.
pub const MAX_ROWS: f64 = 1.0e8;

/// Longest simulated campaign, from the first row to the last, s (about 3.2 years): the slow
/// processes step through every second of it, gaps included.
pub const MAX_SPAN_S: f64 = 1.0e8;

/// Most integration sub-steps of the table moves in one simulation (rows of moves times
/// `internal_rate_hz / rate_hz`, plus a carousel's quadrature nodes: rows of rotation times
/// three per [`rotation_subintervals`]).
pub const MAX_MOVE_SUBSTEPS: f64 = 1.0e9;

/// What a simulation of `model` through `cyclogram` costs, counted in `f64` so that no input
/// overflows: (rows written, campaign span in s, move and rotation sub-steps). Moves are counted
/// at their longest (`move_s.max`), an upper bound of the jittered moves.
pub fn campaign_size(model: &Model, cyclogram: &Cyclogram) -> (f64, f64, f64) {
    let f = model.output.rate_hz;
    let t = &model.table;
    let c = &model.campaign;
    let (move_rows, other_rows, rotation_nodes) = match cyclogram.rotation() {
        Some(rotation) => carousel_cycle_rows(cyclogram, rotation, model),
        None => {
            let (m, o) = cycle_rows(cyclogram, f, t.rehome_s, t.settle_s);
            (m, o, 0.0)
        }
    };
    let cycles = f64::from(c.power_ons) * f64::from(c.cycles_per_power_on);
    let rows = cycles * (move_rows + other_rows);
    let runs_per_power_on = f64::from(c.cycles_per_power_on.div_ceil(c.cycles_per_run));
    let gaps_s = f64::from(c.power_ons) * (c.warmup_s + (runs_per_power_on - 1.0) * c.run_gap_s)
        + f64::from(c.power_ons - 1) * c.power_on_gap_s;
    let span_s = rows / f + gaps_s;
    let substeps = (model.output.internal_rate_hz / f).round().max(1.0);
    (
        rows,
        span_s,
        cycles * (move_rows * substeps + rotation_nodes),
    )
}

/// Refuses a simulation larger than [`MAX_ROWS`], [`MAX_SPAN_S`] or [`MAX_MOVE_SUBSTEPS`].
///
/// # Errors
/// [`SimError::TooLarge`] saying which limit and by how much.
pub fn check_size(model: &Model, cyclogram: &Cyclogram) -> Result<(), SimError> {
    let (rows, span_s, substeps) = campaign_size(model, cyclogram);
    let too_large = |what: String| Err(SimError::TooLarge { what });
    if rows.is_nan() || rows > MAX_ROWS {
        return too_large(format!(
            "{rows:.3e} rows, more than the limit of {MAX_ROWS:.0e} (fewer cycles or power-ons, shorter dwells or settling, or a lower rate)"
        ));
    }
    if span_s.is_nan() || span_s > MAX_SPAN_S {
        return too_large(format!(
            "a campaign of {span_s:.3e} s, longer than the limit of {MAX_SPAN_S:.0e} s (shorter gaps, fewer cycles, or a higher rate)"
        ));
    }
    if substeps.is_nan() || substeps > MAX_MOVE_SUBSTEPS {
        return too_large(format!(
            "{substeps:.3e} move and rotation integration sub-steps, more than the limit of {MAX_MOVE_SUBSTEPS:.0e} (a lower output.internal_rate_hz, a slower rotation, or fewer cycles)"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_covers_the_angle_with_zero_end_rates() {
        for f in [0.0, 0.1, 0.25, 0.5] {
            assert!((trapezoid(1.0, f).0 - 1.0).abs() < 1e-12);
            assert_eq!(trapezoid(0.0, f).0, 0.0);
            // The mean rate over τ ∈ [0, 1] is the whole angle.
            let n = 10_000;
            let mean: f64 = (0..n)
                .map(|i| trapezoid((i as f64 + 0.5) / n as f64, f).1)
                .sum::<f64>()
                / n as f64;
            assert!((mean - 1.0).abs() < 1e-6, "f {f}: {mean}");
        }
    }

    #[test]
    fn moves_go_the_shorter_way_round() {
        let m = Move::between((0.0, 0.0), (270.0, 0.0));
        assert_eq!(m.d_theta_deg, -90.0);
        assert_eq!(m.size(), 0.5);
        let range = MoveTime {
            min: 5.0,
            max: 15.0,
        };
        assert_eq!(m.nominal_s(range), 10.0);
        assert_eq!(
            Move::between((0.0, 0.0), (0.0, 90.0)).nominal_s(range),
            10.0
        );
        assert_eq!(
            Move::between((0.0, 0.0), (180.0, 0.0)).nominal_s(range),
            15.0
        );
        assert_eq!(rehome_move_s(range, 20.0), 20.0);
    }

    #[test]
    fn paper_cycle_rows() {
        let c = Cyclogram::paper();
        let timing = CycleTiming {
            rate_hz: 1.0,
            rehome_s: 20.0,
            settle_s: 3.0,
        };
        let steps: Vec<_> = nominal_steps(&c, &timing).collect();
        assert_eq!(steps.len(), 8);
        // Re-home 20 s, settle 3 s: U1 starts at row 23; a 90° move is 10 s.
        assert_eq!(steps[0].dwell_first_row, 23);
        assert_eq!(steps[1].dwell_first_row, 23 + 120 + 13);
        assert_eq!(row_time_s(steps[0].dwell_first_row, 1.0), 23.5);
        assert_eq!(rows(-1.0, 1.0), 0);
        assert_eq!(dwell_rows(0.1, 1.0), 1);
    }

    #[test]
    fn hermite_spins_up_and_stops() {
        // Ends: angle and rate.
        assert_eq!(hermite(0.0, 30.0, 0.0, 120.0), (0.0, 0.0));
        let (p, v) = hermite(1.0, 30.0, 0.0, 120.0);
        assert!((p - 30.0).abs() < 1e-12 && (v - 120.0).abs() < 1e-12);
        // A stop from rate m0 over half of m0 is a constant deceleration: m0 (τ − τ²/2).
        for tau in [0.1, 0.25, 0.5, 0.9] {
            let (p, v) = hermite(tau, 15.0, 30.0, 0.0);
            assert!((p - 30.0 * (tau - 0.5 * tau * tau)).abs() < 1e-12);
            assert!((v - 30.0 * (1.0 - tau)).abs() < 1e-12);
        }
    }

    #[test]
    fn carousel_timing_by_hand() {
        // 6 °/s: 0.1047 rad a row at 1 Hz → 3 sub-intervals of ≤ 0.05 rad; with an 8/rev ripple
        // 0.838 rad → 17; at 1 kHz one.
        assert_eq!(rotation_subintervals(6.0, 1, 1.0), 3);
        assert_eq!(rotation_subintervals(6.0, 8, 1.0), 17);
        assert_eq!(rotation_subintervals(-6.0, 8, 1000.0), 1);
        let c = Cyclogram::from_toml_str(
            "dwell_s = 120\nmove_s = { min = 5.0, max = 15.0 }\nrotation = { rate_dps = 6.0, revolutions = 10 }\nsequence = []\n",
            "c.toml",
        )
        .unwrap();
        let r = c.rotation().unwrap();
        assert_eq!(rotation_rows(r, 1.0), 600);
        // 10 turns, then 5 s of deceleration from 6 °/s: 15° more.
        assert_eq!(stop_theta_deg(r, c.move_s(), 1.0), 3615.0);
        let timing = CycleTiming {
            rate_hz: 1.0,
            rehome_s: 20.0,
            settle_s: 3.0,
        };
        let layout = carousel_layout(&c, &timing).unwrap();
        assert_eq!(
            (layout.spin_up_rows, layout.rotation_rows, layout.stop_rows),
            (20, 600, 5)
        );
        assert_eq!(layout.cycle_rows, 625);
        assert!(carousel_layout(&Cyclogram::paper(), &timing).is_none());
    }
}
