//! The schedule optimiser: a search over position orders, repeats and dwell
//! lengths for the smallest predicted σ_A of GLS (its Cramér–Rao bound) within a time budget.
//!
//! The budget is the time from the start of the first dwell to the end of the last: dwells,
//! moves (the simulator's rule, [`gyrocompass_sim::timeline::move_time_s`]) and settling. The families
//! searched, with H the horizontal positions in order and V = up, down:
//!
//! - `paper`: H, then the first position again, V, the first position again (the paper's);
//! - `blocks`: H repeated r times, then V;
//! - `symmetric`: (H, reversed H) repeated r times with V in the middle (V reversed on the way
//!   back, so that the sequence is a palindrome and a linear drift cancels);
//! - `pairs`: opposite positions back to back, (U1 U3 U3 U1 U2 U4 U4 U2) r times, V in the middle.
//!
//! For each, r = 1, 2, … while the dwells stay above the minimum, and vertical dwells of
//! ¼, ½ or 1 times the horizontal dwell. Dwell lengths are whole seconds.

use std::collections::BTreeMap;

use gyrocompass_core::geometry::is_vertical_deg;
use gyrocompass_pipeline::cyclogram::{CyclogramFile, MoveTime, PositionSpec, StepSpec};
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::timeline::move_time_s;
use serde::Serialize;

use crate::carousel::{self, BinOptions, CarouselCandidate, CarouselSearch};
use crate::noise::NoiseModel;
use crate::predict::{Geometry, Setup};
use crate::schedule::ScheduleOptions;
use crate::AccuracyError;

/// What the table can do and what to minimise.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignOptions {
    /// Time from the start of the first dwell to the end of the last, s.
    pub budget_s: f64,
    /// Move time range of the table, s.
    pub move_s: MoveTime,
    /// Horizontal positions the table reaches, θ in degrees (in the order they are visited).
    pub horizontal_deg: Vec<f64>,
    /// Whether to include the vertical positions (needed for latitude).
    pub vertical: bool,
    /// Shortest dwell allowed, s.
    pub min_dwell_s: f64,
    /// Weight of σ_φ in the objective σ_A + w σ_φ.
    pub latitude_weight: f64,
    /// Sampling, settling and reduction.
    pub schedule: ScheduleOptions,
}

/// One evaluated schedule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Family and parameters, e.g. `symmetric r=2 v=0.5`.
    pub description: String,
    /// The cyclogram.
    #[serde(skip)]
    pub cyclogram: Cyclogram,
    /// The sequence of labels.
    pub sequence: Vec<String>,
    /// Horizontal dwell, s.
    pub dwell_h_s: f64,
    /// Vertical dwell, s.
    pub dwell_v_s: f64,
    /// Sum of the dwells, s.
    pub measurement_s: f64,
    /// First dwell start to last dwell end, s.
    pub span_s: f64,
    /// Predicted σ_A of GLS (= the bound), degrees.
    pub azimuth_sigma_deg: f64,
    /// Predicted σ_φ of GLS, degrees.
    pub latitude_sigma_deg: Option<f64>,
    /// Predicted σ_A of the paper's estimator on this schedule, degrees (when it applies).
    pub paper_azimuth_sigma_deg: Option<f64>,
    /// The objective.
    pub objective: f64,
}

/// The result of a search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignResult {
    /// The best schedule.
    pub best: Candidate,
    /// The paper's cyclogram fitted to the same budget.
    pub paper: Option<Candidate>,
    /// The next best schedules, best first.
    pub runners_up: Vec<Candidate>,
    /// Number of schedules evaluated.
    pub evaluated: usize,
}

/// The span of a sequence (labels into `positions`) with dwells `dwell(label)`: dwells plus
/// moves and settling between them, s.
fn span_s(c: &Cyclogram, schedule: &ScheduleOptions) -> f64 {
    let mut t = 0.0;
    for (i, s) in c.steps().iter().enumerate() {
        if i > 0 {
            t += move_time_s(c, c.steps()[i - 1].position, s.position) + schedule.table_settle_s;
        }
        t += s.dwell_s;
    }
    t
}

/// Builds a cyclogram from labels with dwell `dwell_h_s` (horizontal) and `dwell_v_s`.
fn cyclogram(
    name: &str,
    sequence: &[String],
    positions: &BTreeMap<String, PositionSpec>,
    dwell_h_s: f64,
    dwell_v_s: f64,
    move_s: MoveTime,
) -> Result<Cyclogram, AccuracyError> {
    let file = CyclogramFile {
        name: Some(name.to_string()),
        dwell_s: dwell_h_s,
        move_s,
        sequence: sequence
            .iter()
            .map(|l| {
                if is_vertical_deg(positions[l].elevation_deg) && dwell_v_s != dwell_h_s {
                    StepSpec::Detailed {
                        label: l.clone(),
                        dwell_s: Some(dwell_v_s),
                    }
                } else {
                    StepSpec::Label(l.clone())
                }
            })
            .collect(),
        positions: positions.clone(),
        rotation: None,
    };
    Cyclogram::from_file(file, name)
        .map_err(|e| AccuracyError::invalid("cyclogram", &e.to_string()))
}

/// The sequences of every family for `r` repeats: (description, labels).
fn families(h: &[String], v: &[String], r: usize) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    let rev_h: Vec<String> = h.iter().rev().cloned().collect();
    let rev_v: Vec<String> = v.iter().rev().cloned().collect();
    if r == 1 {
        let mut paper = h.to_vec();
        paper.push(h[0].clone());
        paper.extend(v.iter().cloned());
        if !v.is_empty() {
            paper.push(h[0].clone());
        }
        out.push(("paper".to_string(), paper));
    }
    let mut blocks: Vec<String> = (0..r).flat_map(|_| h.iter().cloned()).collect();
    blocks.extend(v.iter().cloned());
    out.push((format!("blocks r={r}"), blocks));
    let mut sym = Vec::new();
    for _ in 0..r {
        sym.extend(h.iter().cloned());
        sym.extend(rev_h.iter().cloned());
    }
    // Half the passes on each side of V: a palindrome, so a linear drift cancels.
    let half = &sym[..sym.len() / 2];
    let mut symmetric = half.to_vec();
    symmetric.extend(v.iter().cloned());
    symmetric.extend(rev_v.iter().cloned());
    symmetric.extend(half.iter().rev().cloned());
    out.push((format!("symmetric r={r}"), symmetric));
    if h.len() == 4 {
        let pair = [&h[0], &h[2], &h[2], &h[0], &h[1], &h[3], &h[3], &h[1]];
        let mut p = Vec::new();
        for _ in 0..r {
            p.extend(pair.iter().map(|s| (*s).clone()));
        }
        let mid = p.len() / 2;
        let mut pairs = p[..mid].to_vec();
        pairs.extend(v.iter().cloned());
        pairs.extend(rev_v.iter().cloned());
        pairs.extend(p[mid..].iter().cloned());
        out.push((format!("pairs r={r}"), pairs));
    }
    out
}

/// Vertical-to-horizontal dwell ratios tried.
const VERTICAL_RATIOS: [f64; 3] = [0.25, 0.5, 1.0];

/// Longest time budget searched, s (one day): every candidate is laid out sample by sample at
/// 1 Hz, so the search grows with the budget.
pub const MAX_BUDGET_S: f64 = 86_400.0;

/// Most repeats tried per family.
const MAX_REPEATS: usize = 40;

/// Searches the families for the best schedule under `noise` at `geometry`.
///
/// # Errors
/// [`AccuracyError::Invalid`] for a bad budget or position set, or when no schedule fits.
pub fn design(
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &DesignOptions,
) -> Result<DesignResult, AccuracyError> {
    if !(options.budget_s.is_finite() && options.budget_s > 0.0) {
        return Err(AccuracyError::invalid(
            "budget",
            "must be a positive number of seconds",
        ));
    }
    if options.budget_s > MAX_BUDGET_S {
        return Err(AccuracyError::invalid(
            "budget",
            &format!(
                "{:e} s is longer than the limit of {MAX_BUDGET_S} s (one day)",
                options.budget_s
            ),
        ));
    }
    if options.horizontal_deg.len() < 3 {
        return Err(AccuracyError::invalid(
            "horizontal",
            "needs at least three horizontal positions to determine azimuth",
        ));
    }
    let mut positions = BTreeMap::new();
    let mut h = Vec::new();
    for (i, &t) in options.horizontal_deg.iter().enumerate() {
        let label = format!("U{}", i + 1);
        positions.insert(
            label.clone(),
            PositionSpec {
                theta_deg: t,
                elevation_deg: 0.0,
            },
        );
        h.push(label);
    }
    let mut v = Vec::new();
    if options.vertical {
        for (k, e) in [90.0, -90.0].into_iter().enumerate() {
            let label = format!("U{}", h.len() + k + 1);
            positions.insert(
                label.clone(),
                PositionSpec {
                    theta_deg: 0.0,
                    elevation_deg: e,
                },
            );
            v.push(label);
        }
    }
    let mut all: Vec<Candidate> = Vec::new();
    let mut paper = None;
    for r in 1..=MAX_REPEATS {
        let mut fitted_any = false;
        for (description, sequence) in families(&h, &v, r) {
            for ratio in VERTICAL_RATIOS {
                if v.is_empty() && ratio != 1.0 {
                    continue;
                }
                let Some(c) = evaluate(
                    &description,
                    &sequence,
                    &positions,
                    ratio,
                    noise,
                    geometry,
                    options,
                )?
                else {
                    continue;
                };
                fitted_any = true;
                if description == "paper" && ratio == 1.0 {
                    paper = Some(c.clone());
                }
                all.push(c);
            }
        }
        if !fitted_any {
            break;
        }
    }
    all.sort_by(|a, b| a.objective.total_cmp(&b.objective));
    let evaluated = all.len();
    let mut it = all.into_iter();
    let best = it.next().ok_or_else(|| {
        AccuracyError::invalid(
            "budget",
            "no schedule fits: the budget is too short for the moves and the minimum dwell",
        )
    })?;
    Ok(DesignResult {
        best,
        paper,
        runners_up: it.take(5).collect(),
        evaluated,
    })
}

/// Evaluates one sequence with vertical dwells `ratio` × the horizontal; `None` if the dwells
/// fall below the minimum.
fn evaluate(
    description: &str,
    sequence: &[String],
    positions: &BTreeMap<String, PositionSpec>,
    ratio: f64,
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &DesignOptions,
) -> Result<Option<Candidate>, AccuracyError> {
    let is_v = |l: &String| is_vertical_deg(positions[l].elevation_deg);
    let n_v = sequence.iter().filter(|l| is_v(l)).count() as f64;
    let n_h = sequence.len() as f64 - n_v;
    // Span with unit dwells gives the move and settling overhead.
    let probe = cyclogram("designed", sequence, positions, 1.0, 1.0, options.move_s)?;
    let overhead = span_s(&probe, &options.schedule) - sequence.len() as f64;
    let dwell_h = ((options.budget_s - overhead) / (n_h + ratio * n_v)).floor();
    let dwell_v = (ratio * dwell_h).floor();
    if dwell_h < options.min_dwell_s || (n_v > 0.0 && dwell_v < options.min_dwell_s) {
        return Ok(None);
    }
    let c = cyclogram(
        "designed",
        sequence,
        positions,
        dwell_h,
        dwell_v,
        options.move_s,
    )?;
    let setup = match Setup::new(&c, noise, &options.schedule)
        .and_then(|s| s.with_tilt_noise(noise, geometry))
    {
        Ok(s) => s,
        Err(AccuracyError::Degenerate(_)) => return Ok(None),
        Err(e) => return Err(e),
    };
    let (a, p) = setup.bound_rad(geometry);
    let paper_sigma = setup
        .sigmas_rad(crate::estimators::Estimator::Paper, geometry)
        .map(|s| s.0.to_degrees());
    let a_deg = a.to_degrees();
    let p_deg = p.map(f64::to_degrees);
    Ok(Some(Candidate {
        description: format!("{description} v={ratio}"),
        sequence: sequence.to_vec(),
        dwell_h_s: dwell_h,
        dwell_v_s: if n_v > 0.0 { dwell_v } else { 0.0 },
        measurement_s: c.dwell_total_s(),
        span_s: span_s(&c, &options.schedule),
        azimuth_sigma_deg: a_deg,
        latitude_sigma_deg: p_deg,
        paper_azimuth_sigma_deg: paper_sigma,
        objective: a_deg + options.latitude_weight * p_deg.unwrap_or(0.0),
        cyclogram: c,
    }))
}

/// The span of the paper's cyclogram (first dwell start to last dwell end) under `schedule`, s.
pub fn paper_span_s(schedule: &ScheduleOptions) -> f64 {
    span_s(&Cyclogram::paper(), schedule)
}

/// The carousel beside an indexing schedule in the same budget (`design --compare-carousel`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CarouselComparison {
    /// The carousel whose rate minimises the bound, with the indexing schedule's vertical dwells.
    pub carousel: CarouselCandidate,
    /// Rates evaluated.
    pub evaluated: usize,
    /// The indexing schedule's bound on σ_A, degrees.
    pub indexing_azimuth_sigma_deg: f64,
    /// Indexing σ_A over the carousel's (> 1: the carousel is better).
    pub indexing_over_carousel: f64,
    /// `carousel` or `indexing`, whichever has the smaller objective.
    pub winner: &'static str,
}

/// The best carousel in the budget of `options`, with the same static vertical dwells as
/// `indexing` (so the same time goes to the latitude), its rate searched up to `max_rate_dps`
/// (whole revolutions: [`carousel::search`]).
///
/// # Errors
/// As [`carousel::search`].
pub fn compare_carousel(
    noise: &NoiseModel,
    geometry: &Geometry,
    options: &DesignOptions,
    indexing: &Candidate,
    max_rate_dps: f64,
) -> Result<CarouselComparison, AccuracyError> {
    let c = &indexing.cyclogram;
    let statics: Vec<(String, PositionSpec, f64)> = c
        .steps()
        .iter()
        .filter(|s| is_vertical_deg(c.positions()[s.position].elevation_deg))
        .map(|s| {
            (
                c.labels()[s.position].clone(),
                c.positions()[s.position].clone(),
                s.dwell_s,
            )
        })
        .collect();
    let search = CarouselSearch {
        budget_s: options.budget_s,
        max_rate_dps,
        statics,
        move_s: options.move_s,
        schedule: options.schedule,
        bins: BinOptions::default(),
        latitude_weight: options.latitude_weight,
    };
    let (carousel, evaluated) = carousel::search(noise, geometry, &search)?;
    Ok(CarouselComparison {
        indexing_azimuth_sigma_deg: indexing.azimuth_sigma_deg,
        indexing_over_carousel: indexing.azimuth_sigma_deg / carousel.azimuth_sigma_deg,
        winner: if carousel.objective < indexing.objective {
            "carousel"
        } else {
            "indexing"
        },
        carousel,
        evaluated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(budget_s: f64) -> DesignOptions {
        DesignOptions {
            budget_s,
            move_s: MoveTime {
                min: 5.0,
                max: 15.0,
            },
            horizontal_deg: vec![0.0, 90.0, 180.0, 270.0],
            vertical: true,
            min_dwell_s: 20.0,
            latitude_weight: 0.0,
            schedule: ScheduleOptions::default(),
        }
    }

    #[test]
    fn paper_family_in_the_paper_budget_is_the_paper_cyclogram() {
        let o = options(paper_span_s(&ScheduleOptions::default()));
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.01,
            ..NoiseModel::default()
        };
        let g = Geometry {
            latitude_deg: 50.0,
            azimuth_deg: 10.0,
            scale_h: 1.0,
            scale_v: 1.0,
        };
        let r = design(&noise, &g, &o).unwrap();
        let p = r.paper.unwrap();
        assert_eq!(p.dwell_h_s, 120.0);
        assert_eq!(p.measurement_s, 960.0);
        assert!(r.best.objective <= p.objective);
    }

    #[test]
    fn too_short_a_budget_is_an_error() {
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.01,
            ..NoiseModel::default()
        };
        let g = Geometry {
            latitude_deg: 50.0,
            azimuth_deg: 10.0,
            scale_h: 1.0,
            scale_v: 1.0,
        };
        assert!(design(&noise, &g, &options(60.0)).is_err());
    }
}
