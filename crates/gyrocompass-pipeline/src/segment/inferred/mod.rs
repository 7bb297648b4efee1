//! Segmentation inferred from the rate alone and the cyclogram's timing.
//!
//! A log without labels or table angles still holds the cycle: the table turns the sensitive axis
//! about an axis perpendicular to it, so an ideal gyro does not see the move itself, but a real one
//! shows it through cross-axis coupling and the mount's ringing (a transient), and the level of
//! the rate changes from one position to the next (Earth rate projected on a new axis). Both are
//! buried in a fast ripple that can be hundreds of °/h at 1 s. What the log does not hide is the
//! timing: every dwell lasts exactly its cyclogram time, and every move takes between the
//! cyclogram's shortest and longest move time.
//!
//! # Algorithm
//! 1. **Records.** A gap in time longer than [`InferredOptions::record_gap_s`] (or a change of the
//!    `run` column) is a strong boundary: what comes before it is segmented to its end, and what
//!    follows is a new record, whose phase in the cycle is found afresh.
//! 2. **Bins.** Samples are averaged into bins of [`InferredOptions::bin_s`] (1 s), so a 1 kHz log
//!    costs the same to fit as a 1 Hz one. Empty bins (dropouts) count as time, not as data.
//! 3. **Smoothing.** The bins are smoothed by a centred moving average of
//!    [`InferredOptions::smooth_s`] applied twice (a triangle twice as wide). A ripple of period
//!    P is attenuated by about (P / (π·smooth_s))², so a few-second ripple of hundreds of °/h
//!    drops below the 10–30 °/h level changes between positions, while a move's transient and a
//!    level change stay visible. Near the ends of a record the smoothing is one-sided and leaves
//!    the ripple in: those bins carry no weight.
//! 4. **Template fit.** The cyclogram becomes a template of alternating elements, each with a
//!    length range: dwell k lasts its dwell time (± [`InferredOptions::dwell_slack_s`]), a move
//!    takes from `move_s.min` to `move_s.max` + [`InferredOptions::extra_move_s`] (settling),
//!    and between the last step of a cycle and the first of the next up to
//!    [`InferredOptions::cycle_gap_max_s`] (re-homing). Dynamic programming places the elements
//!    on the smoothed bins so that the total cost is least: a dwell costs its squared deviations
//!    from its own mean, a move its squared deviations from its own straight line (the level
//!    ramps while the axis sweeps) plus 4σ² per bin (so that only bins off by ~2σ go to a
//!    move). A transient or a level change inside a dwell costs; inside a move it does not. The
//!    last element may be cut by the end of the data.
//! 5. **Phase.** At the start of a record the step the data begins with is unknown: every step
//!    is tried, both as a dwell already under way and as a move then a full dwell. Each fit is
//!    charged, on top of its cost, for repeated positions (U1, U1′, U1″) that do not show the same
//!    level. The best fit wins if it beats every fit that puts another step in the middle of the
//!    window by a clear margin; otherwise a record is assumed to start with the first step (a
//!    cycle starts the log or follows a gap) if that fits as well, and is refused if not.
//! 6. **Tracking.** With the phase known, each further fit covers the end of the previous dwell,
//!    the next move, the next dwell, the move after it and the dwell after that; only the next
//!    dwell is committed. So the template needs a full cycle of samples once per record and two
//!    dwells after that.
//! 7. **Checks and trimming.** Each boundary gets a score in σ: the larger of the level change
//!    across the move (means of [`InferredOptions::level_window_s`] on either side, against the
//!    spread of such differences inside dwells) and the transient (how far the smoothed rate
//!    leaves the range of the two levels during the move, against the spread of the smoothed rate
//!    inside dwells). A dwell is *anchored* if a boundary next to it scores at least
//!    [`InferredOptions::min_score`]. An unanchored dwell was placed by the timing of its
//!    neighbours alone: it is trimmed further by the width of the move-time range; two unanchored
//!    dwells in a row, or a record with no anchored boundary at all, are refused. A dwell whose
//!    inside shows a level change larger than [`InferredOptions::min_step_ratio`] of the largest
//!    level change at a boundary of the record and [`InferredOptions::inside_score`] σ means the log's timing does not match the cyclogram: the
//!    log is refused. Every dwell is trimmed by [`InferredOptions::margin_s`] at both ends so
//!    that no move or settling sample enters it, the first and last dwell of a record (one end
//!    unseen) by half the smoothing length more, and an end next to a boundary scoring below
//!    twice [`InferredOptions::min_score`] by half the move-time range more. A dwell cut by a record's start or end is
//!    kept only if [`InferredOptions::min_partial_s`] of it is left.
//! 8. **Located moves** ([`InferredOptions::locate_moves`], the default). Each move next to an
//!    anchored dwell is located on the bins filtered over one period of the ripple (not the
//!    10 s triangle): a model of level, move and level is fitted, and every start p and end q
//!    whose residual is within a few standard errors of the best bounds the move. A dwell
//!    lasts its cyclogram time and a move starts at a dwell's end, so the move after bounds
//!    the dwell's end from below (p's interval) and its start from above (p − d), and the move
//!    before bounds its start (q's interval plus unseen settling) and its end (q + d); the
//!    dwell keeps what lies inside every bound, less one bin (two at the end). The dwell's last
//!    bins must sit at its level, or the end moves back past them; a sharp start or end of the
//!    move in the data (a filtered bin far off the level next to it) widens its interval to
//!    include it.
//!
//! # Memory
//! The samples of at most one cycle (the cyclogram's dwell time plus its longest moves) are held,
//! once per record to find the phase; after that about two dwells. Memory does not grow with the
//! length of the log.
//!
//! # Limits
//! The timing must be the cyclogram's: dwell times as written, moves within the move range. A
//! position whose level equals both neighbours' and whose moves show no transient cannot be found
//! by its own evidence; it is placed by timing and flagged in its note. A record shorter than one
//! boundary cannot be segmented.

mod evidence;
mod stream;
mod template;

use std::collections::VecDeque;

use crate::cyclogram::Cyclogram;
use crate::error::{InputError, InputErrorKind};
use crate::source::Sample;
pub use evidence::{InferredEvidence, PhaseEvidence, Placement};
use stream::Record;

use gyrocompass_core::stats::{median, MAD_TO_SIGMA};

/// The default of [`InferredOptions::margin_s`], s.
pub const DEFAULT_MARGIN_S: f64 = 8.0;

/// Options of the inferred segmenter. Every time is in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InferredOptions {
    /// Bin width samples are averaged into before fitting, s. Default 1 s.
    pub bin_s: f64,
    /// Length of the moving average applied twice to the bins, s. Default 10 s.
    pub smooth_s: f64,
    /// Length of the windows whose means give a boundary's level change, s. Default 30 s.
    pub level_window_s: f64,
    /// Trimmed from both ends of every dwell, s. Default 8 s: the boundaries are found to about
    /// 2 s where a move shows a transient, to about 7 s where only the level ramps (see
    /// `docs/segmentation.md`), and up to 3 s of settling after a move look like the dwell.
    /// A dwell placed from the located moves ([`locate_moves`](Self::locate_moves)) is
    /// trimmed by what exceeds [`DEFAULT_MARGIN_S`] on top of its own bounds, so that a larger
    /// margin (`--segment-margin`) trims every dwell more.
    pub margin_s: f64,
    /// Place each dwell from the moves located next to it by a model fit (see
    /// `InferredSegmenter::locate_dwell`) instead of the template fit's placement with its
    /// trims. Default true: on the simulator's presets it keeps 95–96 % of each dwell on average
    /// (at least 90 %) instead of 86 % (78 %), with no move sample in any dwell (see
    /// `docs/segmentation.md`). A dwell next to no move that can be located (a ripple the
    /// filter does not remove, a move too weak to stand clear of the noise) keeps the template
    /// fit's placement.
    pub locate_moves: bool,
    /// Trimmed from both ends of a dwell placed from the located moves, beyond the bounds the
    /// moves' intervals give, s; the end gives up two bins more (the bins in which the next move
    /// starts). Default 1 s (the bin).
    pub located_margin_s: f64,
    /// Settling beyond the cyclogram's longest move that may precede a dwell, s. Default 5 s.
    pub extra_move_s: f64,
    /// Longest pause between the last dwell of a cycle and the first of the next within one
    /// record (re-homing), s. Default 60 s.
    pub cycle_gap_max_s: f64,
    /// A gap in time longer than this ends a record, s. Default 30 s.
    pub record_gap_s: f64,
    /// Tolerance on a dwell's duration, s. Default 0 s: dwell times are the cyclogram's, and any
    /// slack lets the fit shorten dwells to hide noisy bins in the moves.
    pub dwell_slack_s: f64,
    /// A dwell cut by the start or the end of a record (the log starts or stops inside it) is
    /// kept only if at least this much of it is left after trimming, s. Default 30 s (the
    /// pipeline's default `--min-dwell`).
    pub min_partial_s: f64,
    /// Score (σ) a boundary needs to anchor the dwells next to it. Default 5.
    pub min_score: f64,
    /// Score (σ) of a level change inside a dwell above which the log is refused. Default 5.
    pub inside_score: f64,
    /// Smallest level change inside a dwell that refuses the log, as a fraction of the largest
    /// level change seen at a boundary of the record so far. Default 0.1 (3 °/h in the paper's
    /// cyclogram, whose positions differ by up to 30 °/h). A ratio of rate differences, so that
    /// the gyro's bias and scale change nothing (an absolute threshold in °/h refused a log at
    /// scale 3.2 that it accepted at scale 1).
    pub min_step_ratio: f64,
    /// Floor of the noise scales as a fraction of the range of the smoothed rate in the fitted
    /// window, so that a noise-free log does not give infinite scores. Default 10⁻⁴ (0.02 °/h on
    /// the paper's logs, whose smoothed rate spans ~200 °/h with the moves' transients).
    pub noise_floor_ratio: f64,
}

impl Default for InferredOptions {
    fn default() -> Self {
        Self {
            bin_s: 1.0,
            smooth_s: 10.0,
            level_window_s: 30.0,
            margin_s: DEFAULT_MARGIN_S,
            locate_moves: true,
            located_margin_s: 1.0,
            extra_move_s: 5.0,
            cycle_gap_max_s: 60.0,
            record_gap_s: 30.0,
            dwell_slack_s: 0.0,
            min_partial_s: 30.0,
            min_score: 5.0,
            inside_score: 5.0,
            min_step_ratio: 0.1,
            noise_floor_ratio: 1e-4,
        }
    }
}

/// A held sample: the fields a dwell needs in 40 bytes instead of a [`Sample`]'s 104 (a cycle
/// of a 1 kHz log is a million of them). Absent values are NaN and `u32::MAX`.
#[derive(Debug, Clone, Copy)]
struct Held {
    time_s: f64,
    rate_dph: f64,
    line: u64,
    temperature_c: f64,
    run: u32,
}

impl Held {
    fn new(s: &Sample) -> Self {
        Self {
            time_s: s.time_s,
            rate_dph: s.rate_dph,
            line: s.line,
            temperature_c: s.temperature_c.unwrap_or(f64::NAN),
            // Run indices count distinct identifiers in one file: far below u32::MAX.
            run: s
                .run
                .map_or(u32::MAX, |r| u32::try_from(r).unwrap_or(u32::MAX - 1)),
        }
    }

    fn sample(&self) -> Sample {
        Sample {
            line: self.line,
            time_s: self.time_s,
            rate_dph: self.rate_dph,
            position: None,
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: (self.run != u32::MAX).then_some(self.run as usize),
            temperature_c: (!self.temperature_c.is_nan()).then_some(self.temperature_c),
            tilt: None,
        }
    }
}

/// Sum and count of the samples in one bin.
#[derive(Debug, Clone, Copy, Default)]
struct Bin {
    sum: f64,
    count: u32,
}

/// The inferred segmenter.
#[derive(Debug)]
pub struct InferredSegmenter {
    path: String,
    options: InferredOptions,
    labels: Vec<String>,
    steps: Vec<(usize, usize)>,
    dwell_bins: Vec<usize>,
    slack_bins: usize,
    move_lo_bins: usize,
    move_hi_bins: usize,
    wrap_lo_bins: usize,
    wrap_hi_bins: usize,
    half_bins: usize,
    level_bins: usize,
    held: VecDeque<Held>,
    record: Option<Record>,
    outside: u64,
    level_pool: VecDeque<f64>,
    spread_pool: VecDeque<f64>,
}

impl InferredSegmenter {
    /// A segmenter for `cyclogram`'s timing; `path` names the file in errors.
    ///
    /// # Errors
    /// [`InputErrorKind::Invalid`] if an option is not a positive finite number (the margin and
    /// the extra move time may be 0), or if the cyclogram's times are too short for the bins.
    pub fn new(
        cyclogram: &Cyclogram,
        options: InferredOptions,
        path: &str,
    ) -> Result<Self, InputError> {
        let invalid = |what: String| InputError::file(path, InputErrorKind::Invalid(what));
        let o = options;
        for (name, v) in [
            ("bin", o.bin_s),
            ("smoothing", o.smooth_s),
            ("level window", o.level_window_s),
            ("cycle gap", o.cycle_gap_max_s),
            ("record gap", o.record_gap_s),
            ("minimum boundary score", o.min_score),
            ("inside score", o.inside_score),
            ("minimum step ratio", o.min_step_ratio),
            ("noise floor ratio", o.noise_floor_ratio),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(format!(
                    "inferred segmentation: {name} must be a positive number, got {v}"
                )));
            }
        }
        for (name, v) in [
            ("margin", o.margin_s),
            ("located margin", o.located_margin_s),
            ("extra move time", o.extra_move_s),
            ("dwell slack", o.dwell_slack_s),
            ("minimum partial dwell", o.min_partial_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(format!(
                    "inferred segmentation: {name} must be a number >= 0, got {v}"
                )));
            }
        }
        let bins = |s: f64| (s / o.bin_s).round() as usize;
        let dwell_bins: Vec<usize> = cyclogram.steps().iter().map(|s| bins(s.dwell_s)).collect();
        let level_bins = bins(o.level_window_s).max(2);
        let half_bins = bins(o.smooth_s / 2.0);
        if let Some(s) = cyclogram
            .steps()
            .iter()
            .find(|s| bins(s.dwell_s) < 2 * level_bins)
        {
            return Err(invalid(format!(
                "inferred segmentation needs dwells of at least twice the level window ({} s); step {} has {} s",
                o.level_window_s, s.label, s.dwell_s
            )));
        }
        let first = cyclogram.steps().first().map_or(0, |s| s.position);
        let last = cyclogram.steps().last().map_or(0, |s| s.position);
        let move_lo_bins = (cyclogram.move_s().min / o.bin_s).floor() as usize;
        let move_hi_bins = ((cyclogram.move_s().max + o.extra_move_s) / o.bin_s).ceil() as usize;
        let wrap_hi_bins = move_hi_bins.max((o.cycle_gap_max_s / o.bin_s).ceil() as usize);
        Ok(Self {
            path: path.to_string(),
            options,
            labels: cyclogram.steps().iter().map(|s| s.label.clone()).collect(),
            steps: cyclogram
                .steps()
                .iter()
                .map(|s| (s.position, bins(s.dwell_s)))
                .collect(),
            dwell_bins,
            slack_bins: (o.dwell_slack_s / o.bin_s).ceil() as usize,
            move_lo_bins,
            move_hi_bins: move_hi_bins.max(move_lo_bins),
            wrap_lo_bins: if first == last { 0 } else { move_lo_bins },
            wrap_hi_bins,
            half_bins,
            level_bins,
            held: VecDeque::new(),
            record: None,
            outside: 0,
            level_pool: VecDeque::new(),
            spread_pool: VecDeque::new(),
        })
    }

    /// Number of samples held at the moment (at most about one cycle's worth; see the module
    /// docs): lets callers and tests check that memory does not grow with the log.
    pub fn held_samples(&self) -> usize {
        self.held.len()
    }

    fn n_steps(&self) -> usize {
        self.steps.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::Segmenter;

    #[test]
    fn options_and_cyclogram_are_checked() {
        let bad = InferredOptions {
            bin_s: 0.0,
            ..InferredOptions::default()
        };
        let err = InferredSegmenter::new(&Cyclogram::paper(), bad, "x.csv").unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.csv: inferred segmentation: bin must be a positive number, got 0"
        );
        let short = Cyclogram::from_toml_str(
            "dwell_s = 40\nsequence = [\"A\", \"B\"]\n[positions]\nA = {}\nB = { theta_deg = 90 }\n",
            "c.toml",
        )
        .unwrap();
        let err = InferredSegmenter::new(&short, InferredOptions::default(), "x.csv").unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.csv: inferred segmentation needs dwells of at least twice the level window (30 s); step A has 40 s"
        );
    }

    #[test]
    fn a_record_too_short_for_a_boundary_is_refused() {
        let mut seg =
            InferredSegmenter::new(&Cyclogram::paper(), InferredOptions::default(), "x.csv")
                .unwrap();
        let mut out = Vec::new();
        for i in 0..100u32 {
            let s = Sample {
                line: u64::from(i) + 2,
                time_s: f64::from(i),
                rate_dph: -30.0,
                position: None,
                table_azimuth_deg: None,
                table_elevation_deg: None,
                run: None,
                temperature_c: None,
                tilt: None,
            };
            seg.push(&s, &mut out).unwrap();
        }
        let err = seg.finish(&mut out).unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.csv:2: cannot segment the log: inferred segmentation from 0.0 s to 99.0 s: no boundary between dwells could be detected (need a level change or a transient of 5σ)"
        );
        assert_eq!(seg.held_samples(), 0);
    }
}
