//! The streaming state machine (steps 1, 5 and 6 of the module docs): records, the bins
//! samples go into, finding the phase, tracking, and the checks, trimming and notes of each
//! committed dwell.

use std::collections::VecDeque;

use super::evidence::{
    push_capped, InferredEvidence, LocatedDwell, Noise, PhaseEvidence, Placement,
};
use super::template::{fit_template, Elem, Fit, Kind, Window};
use super::{Bin, Held, InferredSegmenter};
use crate::error::{InputError, InputErrorKind};
use crate::segment::{FoundDwell, RawDwell, SegmentationMode, Segmenter};
use crate::source::Sample;

/// Margin, in σ² of a level difference, by which the best phase must beat every other phase to
/// be taken without the "record starts a cycle" rule (25: as if a 5σ level difference told them
/// apart).
const PHASE_MARGIN: f64 = 25.0;

/// A boundary scoring below this many times [`InferredOptions::min_score`] anchors its dwells
/// but is placed less well (in the tests, errors beyond the default trim came only from
/// boundaries below 10σ when the white noise was 65 times the paper's): the dwell's end next to
/// it is trimmed by half the move-time range more.
///
/// [`InferredOptions::min_score`]: super::InferredOptions::min_score
const CLEAR_SCORE_FACTOR: f64 = 2.0;

/// The committed state of a record once its phase is known.
#[derive(Debug, Clone, Copy)]
struct Track {
    /// The step of the next dwell.
    step: usize,
    /// Absolute bin where the previous dwell ended (before trimming).
    anchor: usize,
    /// Absolute bin where the previous dwell started.
    prev_start: usize,
    /// The previous dwell's step.
    prev_step: usize,
}

/// A stretch of the log without a gap.
#[derive(Debug)]
pub(super) struct Record {
    t0: f64,
    first_line: u64,
    pub(super) base: usize,
    pub(super) bins: VecDeque<Bin>,
    last_time_s: f64,
    run: Option<usize>,
    track: Option<Track>,
    anchored_any: bool,
    unanchored_streak: usize,
    dwells: usize,
    /// Largest level change seen at a boundary of the record so far, °/h: the scale of
    /// [`min_step_ratio`](super::InferredOptions::min_step_ratio).
    largest_step_dph: f64,
    /// How the phase was found, for the evidence of the record's first emitted dwell.
    phase: Option<PhaseEvidence>,
}

impl Record {
    fn new(s: &Sample) -> Self {
        Self {
            t0: s.time_s,
            first_line: s.line,
            base: 0,
            bins: VecDeque::new(),
            last_time_s: s.time_s,
            run: s.run,
            track: None,
            anchored_any: false,
            unanchored_streak: 0,
            dwells: 0,
            largest_step_dph: 0.0,
            phase: None,
        }
    }

    pub(super) fn end(&self) -> usize {
        self.base + self.bins.len()
    }
}

/// A dwell decided by a fit, in absolute bins, with its evidence.
#[derive(Debug, Clone, Copy)]
struct Decided {
    step: usize,
    start: usize,
    end: usize,
    truncated: bool,
    /// Cut by the start or the end of the record.
    partial: bool,
    /// The first or last dwell of a record: one of its ends is not seen.
    edge: bool,
    before: Option<f64>,
    after: Option<f64>,
    move_before_bins: Option<usize>,
    inside: Option<(f64, usize, f64)>,
    /// The dwell placed from the moves located next to it (see
    /// [`InferredSegmenter::locate_dwell`]).
    located: Option<LocatedDwell>,
}

impl InferredSegmenter {
    fn time_of(&self, rec: &Record, abs_bin: usize) -> f64 {
        rec.t0 + abs_bin as f64 * self.options.bin_s
    }

    fn line_at(&self, time_s: f64) -> u64 {
        let i = self.held.partition_point(|h| h.time_s < time_s);
        self.held.get(i).or(self.held.back()).map_or(0, |h| h.line)
    }

    fn refuse(&self, from_s: f64, to_s: f64, why: String) -> InputError {
        self.refuse_at(self.line_at(from_s), from_s, to_s, why)
    }

    fn refuse_at(&self, line: u64, from_s: f64, to_s: f64, why: String) -> InputError {
        InputError::at(
            &self.path,
            line,
            None,
            InputErrorKind::Segmentation(format!(
                "inferred segmentation from {from_s:.1} s to {to_s:.1} s: {why}"
            )),
        )
    }

    /// Fits the record's held bins; commits the next dwell, or all of them if `all`.
    fn step(
        &mut self,
        rec: &mut Record,
        all: bool,
        out: &mut Vec<FoundDwell>,
    ) -> Result<(), InputError> {
        let (from, fit, w, phase) = match rec.track {
            Some(t) => {
                let context = self.level_bins + 2 * self.half_bins;
                let from = t.prev_start.max(t.anchor.saturating_sub(context));
                let w = self.window(rec, from);
                let p = t.anchor - from;
                let mut first = Vec::new();
                if p > 0 {
                    first.push(Elem {
                        kind: Kind::Dwell(t.prev_step),
                        lo: p,
                        hi: p,
                    });
                }
                let elems = self.template(first, t.prev_step, w.len());
                let Some(fit) = fit_template(&w, &elems, self.move_penalty(&w), 0) else {
                    return Err(self.refuse(
                        self.time_of(rec, from),
                        rec.last_time_s,
                        "the cyclogram's template does not fit".into(),
                    ));
                };
                (from, fit, w, None)
            }
            None => {
                let from = rec.base;
                let w = self.window(rec, from);
                let (fit, phase) = self.acquire(rec, &w)?;
                (from, fit, w, phase)
            }
        };
        let noise = self.noise(&w, &fit);
        for i in 0..fit.spans.len() {
            if let Some((ml, mr)) = self.boundary_levels(&w, &fit, i) {
                if fit.spans[i].kind == Kind::Move {
                    rec.largest_step_dph = rec.largest_step_dph.max((mr - ml).abs());
                }
            }
        }
        let skip = usize::from(rec.track.is_some_and(|t| t.anchor > from));
        let mut decided = Vec::new();
        let last_dwell = fit
            .spans
            .iter()
            .rposition(|s| matches!(s.kind, Kind::Dwell(_)));
        for (i, s) in fit.spans.iter().enumerate().skip(skip) {
            let Kind::Dwell(k) = s.kind else { continue };
            let before = i
                .checked_sub(1)
                .and_then(|m| self.boundary_score(&w, &fit, m, noise));
            let after = self.boundary_score(&w, &fit, i + 1, noise);
            let move_before_bins = i
                .checked_sub(1)
                .and_then(|m| fit.spans.get(m))
                .filter(|m| m.kind == Kind::Move && m.start > 0)
                .map(|m| m.end - m.start);
            decided.push(Decided {
                step: k,
                start: s.start + from,
                end: s.end + from,
                truncated: s.truncated,
                partial: s.truncated || (rec.track.is_none() && s.start == 0),
                edge: (rec.track.is_none() && decided.is_empty()) || (all && Some(i) == last_dwell),
                before,
                after,
                move_before_bins,
                inside: self.inside_step(&w, s).map(|(d, p, f)| (d, p + from, f)),
                located: if self.options.locate_moves {
                    self.locate_dwell(rec, &fit, i, from)
                } else {
                    None
                },
            });
            // Pool this dwell's noise for later fits of the record.
            let (levels, spread) = self.dwell_noise(&w, s);
            for l in levels {
                push_capped(&mut self.level_pool, l);
            }
            if let Some(sp) = spread {
                push_capped(&mut self.spread_pool, sp);
            }
            if !all {
                break;
            }
        }
        if rec.track.is_none() {
            rec.phase = phase;
        }
        for d in &decided {
            self.commit(rec, d, noise, out)?;
        }
        Ok(())
    }

    /// Finds the phase of a record: the best template over every starting step.
    fn acquire(
        &self,
        rec: &Record,
        w: &Window,
    ) -> Result<(Fit, Option<PhaseEvidence>), InputError> {
        let n = w.len();
        let penalty = self.move_penalty(w);
        let mut fits: Vec<(f64, usize, Fit)> = Vec::new();
        for k0 in 0..self.n_steps() {
            let under_way = Elem {
                kind: Kind::Dwell(k0),
                lo: 1,
                hi: self.dwell_bins[k0] + self.slack_bins,
            };
            let (mlo, mhi) = self.move_into(k0);
            let variants = [
                vec![under_way],
                vec![
                    Elem {
                        kind: Kind::Move,
                        lo: mlo.max(1),
                        hi: mhi.max(1),
                    },
                    self.dwell_elem(k0),
                ],
            ];
            for first in variants {
                let elems = self.template(first, k0, n);
                if let Some(fit) = fit_template(w, &elems, penalty, 0) {
                    let j = fit.cost + self.repeat_penalty(w, &fit);
                    fits.push((j, k0, fit));
                }
            }
        }
        let from_s = self.time_of(rec, rec.base);
        let Some(best_i) = (0..fits.len()).min_by(|&a, &b| fits[a].0.total_cmp(&fits[b].0)) else {
            return Err(self.refuse(
                from_s,
                rec.last_time_s,
                "no template fits (too few samples)".into(),
            ));
        };
        let mid_step = |fit: &Fit| {
            fit.spans
                .iter()
                .find(|s| s.end > n / 2 && matches!(s.kind, Kind::Dwell(_)))
                .map(|s| s.kind)
        };
        let best_mid = mid_step(&fits[best_i].2);
        let noise = self.noise(w, &fits[best_i].2);
        // A level difference of z σ between two level windows costs z²·σ²·(window / 2).
        let unit = noise.sigma_level * noise.sigma_level * self.level_bins as f64 / 2.0;
        let margin = PHASE_MARGIN * unit;
        let best_j = fits[best_i].0;
        let rival = fits
            .iter()
            .filter(|f| mid_step(&f.2) != best_mid)
            .map(|f| f.0)
            .fold(f64::INFINITY, f64::min);
        let rival_sigma2 = (rival - best_j) / unit;
        if rival - best_j >= margin {
            let fit = fits.swap_remove(best_i).2;
            let phase = rival.is_finite().then_some(PhaseEvidence::BestFit {
                next_best_sigma2: rival_sigma2,
            });
            return Ok((fit, phase));
        }
        // Ambiguous: take the fit that starts a cycle, if it is among the best.
        let starts_cycle = |f: &Fit| {
            f.spans
                .iter()
                .find(|s| matches!(s.kind, Kind::Dwell(_)))
                .is_some_and(|s| s.kind == Kind::Dwell(0))
        };
        let start = fits
            .iter()
            .enumerate()
            .filter(|(_, f)| starts_cycle(&f.2) && f.0 - best_j < margin)
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .map(|(i, _)| i);
        match start {
            Some(i) => Ok((
                fits.swap_remove(i).2,
                Some(PhaseEvidence::Ambiguous {
                    next_best_sigma2: rival_sigma2,
                }),
            )),
            None => Err(self.refuse(
                from_s,
                rec.last_time_s,
                format!(
                    "cannot tell which step of the cyclogram the data start at (the best two phases differ by {rival_sigma2:.1}σ², need {PHASE_MARGIN})"
                ),
            )),
        }
    }

    /// Checks a decided dwell, trims it, emits it and moves the record's state past it.
    fn commit(
        &mut self,
        rec: &mut Record,
        d: &Decided,
        noise: Noise,
        out: &mut Vec<FoundDwell>,
    ) -> Result<(), InputError> {
        let o = self.options;
        let start_s = self.time_of(rec, d.start);
        let end_s = self.time_of(rec, d.end).min(rec.last_time_s + o.bin_s);
        let label = self.labels[d.step].clone();
        if let Some((step_dph, at, factor)) = d.inside {
            let sigma = noise.sigma_level * factor;
            let min_step_dph = o.min_step_ratio * rec.largest_step_dph;
            if step_dph > min_step_dph && step_dph > o.inside_score * sigma {
                return Err(self.refuse(
                    start_s,
                    end_s,
                    format!(
                        "the rate changes by {step_dph:.1} °/h ({:.1}σ) at {:.1} s inside the dwell fitted to step {} ({label}): the log's timing does not match the cyclogram",
                        step_dph / sigma,
                        self.time_of(rec, at),
                        d.step + 1
                    ),
                ));
            }
        }
        let score = |s: Option<f64>| s.map_or("none".to_string(), |s| format!("{s:.1}σ"));
        let anchored = [d.before, d.after]
            .iter()
            .any(|s| s.is_some_and(|s| s >= o.min_score));
        let mut trim_s = o.margin_s;
        let mut placement = Placement::TemplateFit;
        if d.edge {
            // With one end unseen, the smoothed flank of the one move it has can pull the dwell
            // toward that move by up to half the smoothing length.
            trim_s += self.half_bins as f64 * o.bin_s;
        }
        // A boundary seen but not clearly (below twice the anchoring score) is placed less
        // well: the dwell's end next to it gives up half the move-time range more.
        let half_range_s = (self.move_hi_bins - self.move_lo_bins) as f64 * o.bin_s / 2.0;
        let weak = |s: Option<f64>| {
            if s.is_some_and(|s| s < CLEAR_SCORE_FACTOR * o.min_score) {
                half_range_s
            } else {
                0.0
            }
        };
        let (weak_before_s, weak_after_s) = (weak(d.before), weak(d.after));
        if anchored {
            rec.anchored_any = true;
            rec.unanchored_streak = 0;
        } else {
            rec.unanchored_streak += 1;
            if rec.unanchored_streak >= 2 {
                return Err(self.refuse(
                    start_s,
                    end_s,
                    format!(
                        "no detectable boundary around two dwells in a row (scores {} / {}, need {}σ): the moves show neither a level change nor a transient",
                        score(d.before),
                        score(d.after),
                        o.min_score
                    ),
                ));
            }
            trim_s += (self.move_hi_bins - self.move_lo_bins) as f64 * o.bin_s;
            placement = Placement::TimingAlone;
        }
        rec.dwells += 1;
        let (mut trim_before_s, mut trim_after_s) = (trim_s + weak_before_s, trim_s + weak_after_s);
        let (mut start_s, mut end_s) = (start_s, end_s);
        if let (true, Some(located)) = (anchored, d.located) {
            // Placed from the located moves: the dwell is trimmed to the bounds their intervals
            // give (see `locate_dwell`), and only by the bin more.
            let (a, b) = located.placed;
            let (ka, kb) = located.kept;
            let end_cap = rec.last_time_s + o.bin_s;
            (start_s, end_s) = (self.time_of(rec, a), self.time_of(rec, b).min(end_cap));
            // A margin asked beyond the default trims these dwells too.
            let extra_s = (o.margin_s - super::DEFAULT_MARGIN_S).max(0.0);
            trim_before_s = self.time_of(rec, ka) - start_s + o.located_margin_s + extra_s;
            // The end gives up two bins more: the bins in which the next move starts hold the
            // table barely moving, which nothing tells from the dwell (one bin left move
            // samples in a dwell at seed 7 of `segment_sim`, 0.3 s at 100 Hz).
            trim_after_s = end_s - self.time_of(rec, kb).min(end_cap)
                + o.located_margin_s
                + 2.0 * o.bin_s
                + extra_s;
            placement = Placement::LocatedMoves;
        }
        let ta = start_s + trim_before_s;
        let tb = end_s - trim_after_s;
        let mut dwell = RawDwell::new(self.steps[d.step].0);
        while let Some(h) = self.held.front() {
            if h.time_s >= tb {
                break;
            }
            let h = *h;
            self.held.pop_front();
            if h.time_s >= ta {
                dwell.push(&h.sample());
            } else {
                self.outside += 1;
            }
        }
        let kept_s = dwell
            .times_s
            .first()
            .zip(dwell.times_s.last())
            .map_or(0.0, |(a, b)| b - a);
        let too_short = d.partial && kept_s < o.min_partial_s;
        if !dwell.is_empty() && !too_short {
            out.push(FoundDwell {
                dwell,
                mode: SegmentationMode::Inferred,
                evidence: Some(InferredEvidence {
                    step: d.step,
                    steps: self.n_steps(),
                    label,
                    start_s,
                    end_s,
                    score_before: d.before,
                    score_after: d.after,
                    move_before_s: d.move_before_bins.map(|m| m as f64 * o.bin_s),
                    placement,
                    cut_by_record_end: d.truncated,
                    trim_before_s,
                    trim_after_s,
                    phase: rec.phase.take(),
                }),
            });
        } else {
            // Too little of a cut dwell is left to be worth a value: its rows are outside.
            self.outside += dwell.len() as u64;
        }
        rec.track = Some(Track {
            step: (d.step + 1) % self.n_steps(),
            anchor: d.end,
            prev_start: d.start,
            prev_step: d.step,
        });
        // Bins before the context the next fit needs are no longer needed.
        let keep_from = d
            .start
            .max(d.end.saturating_sub(self.level_bins + 4 * self.half_bins));
        while rec.base < keep_from && !rec.bins.is_empty() {
            rec.bins.pop_front();
            rec.base += 1;
        }
        Ok(())
    }

    /// Segments what is left of the current record and closes it.
    fn close_record(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        let Some(mut rec) = self.record.take() else {
            return Ok(());
        };
        if !rec.bins.is_empty() {
            self.step(&mut rec, true, out)?;
        }
        self.outside += self.held.len() as u64;
        self.held.clear();
        self.level_pool.clear();
        self.spread_pool.clear();
        if rec.dwells > 0 && !rec.anchored_any {
            return Err(self.refuse_at(
                rec.first_line,
                rec.t0,
                rec.last_time_s,
                format!(
                    "no boundary between dwells could be detected (need a level change or a transient of {}σ)",
                    self.options.min_score
                ),
            ));
        }
        Ok(())
    }
}

impl Segmenter for InferredSegmenter {
    fn push(&mut self, sample: &Sample, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        let new_record = self.record.as_ref().is_none_or(|r| {
            sample.time_s - r.last_time_s > self.options.record_gap_s || sample.run != r.run
        });
        if new_record {
            self.close_record(out)?;
            self.record = Some(Record::new(sample));
        }
        let Some(mut rec) = self.record.take() else {
            return Ok(());
        };
        let bin = ((sample.time_s - rec.t0) / self.options.bin_s)
            .floor()
            .max(0.0) as usize;
        while rec.end() <= bin {
            rec.bins.push_back(Bin::default());
        }
        if let Some(b) = rec.bins.get_mut(bin - rec.base.min(bin)) {
            b.sum += sample.rate_dph;
            b.count += 1;
        }
        rec.last_time_s = sample.time_s;
        self.held.push_back(Held::new(sample));
        let result = loop {
            let ready = match rec.track {
                None => rec.bins.len() >= self.acquire_bins(),
                Some(t) => rec.end() >= t.anchor + self.track_bins(t.step),
            };
            if !ready {
                break Ok(());
            }
            if let Err(e) = self.step(&mut rec, false, out) {
                break Err(e);
            }
        };
        self.record = Some(rec);
        result
    }

    fn finish(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        self.close_record(out)
    }

    fn rows_outside_dwells(&self) -> u64 {
        self.outside
    }
}
