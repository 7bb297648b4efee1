//! Segmentation by the indexer's readings `table_azimuth_deg` / `table_elevation_deg`.
//!
//! A dwell is a maximal run of samples whose readings are *steady* and within a tolerance of one
//! cyclogram position. Closeness is the angle between the read axis and the position's axis (a
//! great-circle distance), so θ is compared modulo 360° and is irrelevant when the axis is
//! vertical. Steady means the readings spread by no more than `steady_deg` over the last
//! `steady_window_s`: a table passing *through* a position on its way elsewhere (0° → 180° passes
//! 90°) or still creeping into it is moving, not dwelling. Rows while moving belong to no dwell.
//!
//! A missing elevation reading means horizontal. A missing azimuth reading leaves only the
//! elevation to tell positions apart; if that is ambiguous the row is an error. Readings that match
//! no position for longer than the cyclogram's longest move are an error naming the line where
//! the stretch began.

use std::collections::VecDeque;

use gyrocompass_core::math::wrap_180_deg;

use super::{FoundDwell, RawDwell, SegmentationMode, Segmenter};
use crate::cyclogram::{Cyclogram, PositionSpec};
use crate::error::{InputError, InputErrorKind};
use crate::source::Sample;

/// Relative slack on the steadiness window so that a 1 Hz log's previous sample, exactly
/// `steady_window_s` = 1 s earlier, counts as inside the window despite rounding of the times
/// (times are decimal text; 1e-9 relative is far above f64 rounding and far below any sampling
/// interval).
const WINDOW_SLACK: f64 = 1e-9;

/// Options of the table segmenter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableOptions {
    /// Largest angle between the read axis and a position's axis for the row to be at that
    /// position, degrees. Default 0.5°.
    pub tolerance_deg: f64,
    /// Largest spread of the readings over `steady_window_s` for the table to be at rest,
    /// degrees. Default 0.05°.
    pub steady_deg: f64,
    /// Window over which steadiness is judged, s. Default 1 s.
    pub steady_window_s: f64,
    /// A gap in time longer than this ends a dwell even if the readings did not change (the
    /// table could have moved and come back unseen), s. `None`: the cyclogram's shortest move
    /// time (or its longest, if the shortest is 0).
    pub gap_s: Option<f64>,
    /// Longest stretch of readings matching no position before it is an error, s. `None`:
    /// twice the cyclogram's longest move — a move takes the short way (at most 180°) within
    /// `move_s.max`, and re-homing at a cycle start may add a full turn at that speed.
    pub unmatched_max_s: Option<f64>,
}

impl Default for TableOptions {
    fn default() -> Self {
        Self {
            tolerance_deg: 0.5,
            steady_deg: 0.05,
            steady_window_s: 1.0,
            gap_s: None,
            unmatched_max_s: None,
        }
    }
}

/// Running minimum and maximum over a time window (monotonic deques: O(1) amortised per sample,
/// so a 1 kHz log costs the same per row as a 1 Hz one).
#[derive(Debug, Default)]
struct WindowExtrema {
    min: VecDeque<(f64, f64)>,
    max: VecDeque<(f64, f64)>,
    /// Time of the first reading since the last clear.
    since_s: Option<f64>,
}

impl WindowExtrema {
    fn clear(&mut self) {
        self.min.clear();
        self.max.clear();
        self.since_s = None;
    }

    /// Whether the readings cover a whole window (else steadiness is not known yet).
    fn full(&self, time_s: f64, window_s: f64) -> bool {
        self.since_s
            .is_some_and(|t0| time_s - t0 >= window_s * (1.0 - WINDOW_SLACK) - WINDOW_SLACK)
    }

    fn push(&mut self, time_s: f64, value: f64, window_s: f64) {
        self.since_s.get_or_insert(time_s);
        while self.min.back().is_some_and(|&(_, v)| v >= value) {
            self.min.pop_back();
        }
        self.min.push_back((time_s, value));
        while self.max.back().is_some_and(|&(_, v)| v <= value) {
            self.max.pop_back();
        }
        self.max.push_back((time_s, value));
        let oldest = time_s - window_s * (1.0 + WINDOW_SLACK) - WINDOW_SLACK;
        while self.min.front().is_some_and(|&(t, _)| t < oldest) {
            self.min.pop_front();
        }
        while self.max.front().is_some_and(|&(t, _)| t < oldest) {
            self.max.pop_front();
        }
    }

    fn span(&self) -> f64 {
        match (self.min.front(), self.max.front()) {
            (Some(&(_, lo)), Some(&(_, hi))) => hi - lo,
            _ => 0.0,
        }
    }
}

/// A stretch of rows that matched no position.
#[derive(Debug, Clone, Copy)]
struct Unmatched {
    time_s: f64,
    line: u64,
    azimuth_deg: Option<f64>,
    elevation_deg: Option<f64>,
}

/// The table segmenter.
#[derive(Debug)]
pub struct TableSegmenter {
    path: String,
    labels: Vec<String>,
    positions: Vec<PositionSpec>,
    options: TableOptions,
    gap_s: f64,
    unmatched_max_s: f64,
    current: Option<RawDwell>,
    last_time_s: Option<f64>,
    outside: u64,
    azimuth: WindowExtrema,
    elevation: WindowExtrema,
    /// Last raw and unwrapped azimuth reading (unwrapping makes 359.99° → 0.01° a 0.02° step).
    last_azimuth: Option<(f64, f64)>,
    unmatched: Option<Unmatched>,
}

/// The great-circle angle between two axes given as (θ, elevation), radians in and out
/// (haversine form: accurate for the small angles a tolerance is about).
fn axis_angle_rad(theta1: f64, el1: f64, theta2: f64, el2: f64) -> f64 {
    let s_el = ((el2 - el1) / 2.0).sin();
    let s_th = ((theta2 - theta1) / 2.0).sin();
    let h = (s_el * s_el + el1.cos() * el2.cos() * s_th * s_th).clamp(0.0, 1.0);
    2.0 * h.sqrt().asin()
}

impl TableSegmenter {
    /// A segmenter for `cyclogram`'s positions; `path` names the file in errors.
    ///
    /// # Errors
    /// [`InputErrorKind::Invalid`] if an option is not a positive finite number, or if two
    /// positions are so close that one reading could match both (closer than twice the
    /// tolerance).
    pub fn new(
        cyclogram: &Cyclogram,
        options: TableOptions,
        path: &str,
    ) -> Result<Self, InputError> {
        let invalid = |what: String| InputError::file(path, InputErrorKind::Invalid(what));
        for (name, v) in [
            ("table tolerance", options.tolerance_deg),
            ("table steadiness", options.steady_deg),
            ("table steadiness window", options.steady_window_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(format!(
                    "{name} must be a positive number, got {v}"
                )));
            }
        }
        for (name, v) in [
            ("table gap", options.gap_s),
            ("table unmatched time", options.unmatched_max_s),
        ] {
            if let Some(g) = v {
                if !(g.is_finite() && g > 0.0) {
                    return Err(invalid(format!(
                        "{name} must be a positive number of seconds, got {g}"
                    )));
                }
            }
        }
        let tol = options.tolerance_deg.to_radians();
        for (i, a) in cyclogram.positions().iter().enumerate() {
            for (j, b) in cyclogram.positions().iter().enumerate().skip(i + 1) {
                let d = axis_angle_rad(
                    a.theta_deg.to_radians(),
                    a.elevation_deg.to_radians(),
                    b.theta_deg.to_radians(),
                    b.elevation_deg.to_radians(),
                );
                if d <= 2.0 * tol {
                    return Err(invalid(format!(
                        "positions {} and {} are {:.3}° apart, not more than twice the table tolerance {}°: a reading could match both",
                        cyclogram.labels()[i],
                        cyclogram.labels()[j],
                        d.to_degrees(),
                        options.tolerance_deg
                    )));
                }
            }
        }
        let move_s = cyclogram.move_s();
        let default_gap = if move_s.min > 0.0 {
            move_s.min
        } else if move_s.max > 0.0 {
            move_s.max
        } else {
            f64::INFINITY
        };
        Ok(Self {
            path: path.to_string(),
            labels: cyclogram.labels().to_vec(),
            positions: cyclogram.positions().to_vec(),
            options,
            gap_s: options.gap_s.unwrap_or(default_gap),
            unmatched_max_s: options.unmatched_max_s.unwrap_or(2.0 * move_s.max),
            current: None,
            last_time_s: None,
            outside: 0,
            azimuth: WindowExtrema::default(),
            elevation: WindowExtrema::default(),
            last_azimuth: None,
            unmatched: None,
        })
    }

    fn close(&mut self, out: &mut Vec<FoundDwell>) {
        if let Some(dwell) = self.current.take() {
            out.push(FoundDwell {
                dwell,
                mode: SegmentationMode::Table,
                evidence: None,
            });
        }
    }

    /// The position a reading is at, if any.
    fn classify(&self, s: &Sample) -> Result<Option<usize>, InputError> {
        let tol = self.options.tolerance_deg.to_radians();
        match (s.table_azimuth_deg, s.table_elevation_deg) {
            (None, None) => Ok(None),
            (Some(az), el) => {
                let (th, el) = (az.to_radians(), el.unwrap_or(0.0).to_radians());
                Ok(self.positions.iter().position(|p| {
                    axis_angle_rad(
                        th,
                        el,
                        p.theta_deg.to_radians(),
                        p.elevation_deg.to_radians(),
                    ) <= tol
                }))
            }
            (None, Some(el_deg)) => {
                let mut found: Option<usize> = None;
                for (i, p) in self.positions.iter().enumerate() {
                    if (p.elevation_deg - el_deg).abs() > self.options.tolerance_deg {
                        continue;
                    }
                    if let Some(j) = found {
                        return Err(InputError::at(
                            &self.path,
                            s.line,
                            None,
                            InputErrorKind::Invalid(format!(
                                "no table_azimuth_deg reading and elevation {el_deg}° matches both {} and {}: positions that differ only in θ need the azimuth reading",
                                self.labels[j], self.labels[i]
                            )),
                        ));
                    }
                    found = Some(i);
                }
                Ok(found)
            }
        }
    }

    /// Updates the steadiness windows with this row; true if the table is at rest.
    fn steady(&mut self, s: &Sample) -> bool {
        let window = self.options.steady_window_s;
        if s.table_azimuth_deg.is_none() && s.table_elevation_deg.is_none() {
            self.azimuth.clear();
            self.elevation.clear();
            self.last_azimuth = None;
            return false;
        }
        let el = s.table_elevation_deg.unwrap_or(0.0);
        self.elevation.push(s.time_s, el, window);
        // At rest means at rest over a whole window: the first rows after the log starts (or
        // after a gap, or rows without readings) could be the slow start of a move.
        let known = self.elevation.full(s.time_s, window);
        let mut spread = self.elevation.span();
        match s.table_azimuth_deg {
            Some(az) => {
                let unwrapped = match self.last_azimuth {
                    Some((raw, unw)) => unw + wrap_180_deg(az - raw),
                    None => az,
                };
                self.last_azimuth = Some((az, unwrapped));
                self.azimuth.push(s.time_s, unwrapped, window);
                // A turn in θ moves the axis by Δθ·cos(elevation): nothing when vertical.
                spread = spread.max(self.azimuth.span() * el.to_radians().cos().abs());
            }
            None => {
                self.azimuth.clear();
                self.last_azimuth = None;
            }
        }
        known && spread <= self.options.steady_deg
    }
}

impl Segmenter for TableSegmenter {
    fn push(&mut self, sample: &Sample, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        if self
            .last_time_s
            .is_some_and(|t| sample.time_s - t > self.gap_s)
        {
            self.close(out);
            self.azimuth.clear();
            self.elevation.clear();
            self.last_azimuth = None;
            self.unmatched = None;
        }
        self.last_time_s = Some(sample.time_s);
        let position = self.classify(sample)?;
        let steady = self.steady(sample);
        match position {
            None => match self.unmatched {
                None => {
                    self.unmatched = Some(Unmatched {
                        time_s: sample.time_s,
                        line: sample.line,
                        azimuth_deg: sample.table_azimuth_deg,
                        elevation_deg: sample.table_elevation_deg,
                    })
                }
                Some(u) if sample.time_s - u.time_s > self.unmatched_max_s => {
                    let show = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v}°"));
                    return Err(InputError::at(
                        &self.path,
                        u.line,
                        None,
                        InputErrorKind::Segmentation(format!(
                            "table readings (azimuth {}, elevation {}) match no cyclogram position within {}° from {} s to {} s, longer than a move can take ({} s)",
                            show(u.azimuth_deg),
                            show(u.elevation_deg),
                            self.options.tolerance_deg,
                            u.time_s,
                            sample.time_s,
                            self.unmatched_max_s
                        )),
                    ));
                }
                Some(_) => {}
            },
            Some(_) => self.unmatched = None,
        }
        match position.filter(|_| steady) {
            Some(p) => {
                if self.current.as_ref().is_some_and(|d| d.position != p) {
                    self.close(out);
                }
                self.current
                    .get_or_insert_with(|| RawDwell::new(p))
                    .push(sample);
            }
            None => {
                self.outside += 1;
                self.close(out);
            }
        }
        Ok(())
    }

    fn finish(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        self.close(out);
        self.last_time_s = None;
        self.azimuth.clear();
        self.elevation.clear();
        self.last_azimuth = None;
        self.unmatched = None;
        Ok(())
    }

    fn rows_outside_dwells(&self) -> u64 {
        self.outside
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample(line: u64, t: f64, az: Option<f64>, el: Option<f64>) -> Sample {
        Sample {
            line,
            time_s: t,
            rate_dph: 1.0,
            position: None,
            table_azimuth_deg: az,
            table_elevation_deg: el,
            run: None,
            temperature_c: None,
            tilt: None,
        }
    }

    fn run(
        seg: &mut TableSegmenter,
        rows: &[(f64, Option<f64>, Option<f64>)],
    ) -> Result<Vec<FoundDwell>, InputError> {
        let mut out = Vec::new();
        for (i, &(t, az, el)) in rows.iter().enumerate() {
            seg.push(&sample(i as u64 + 2, t, az, el), &mut out)?;
        }
        seg.finish(&mut out)?;
        Ok(out)
    }

    fn summary(out: &[FoundDwell]) -> Vec<(usize, usize)> {
        out.iter()
            .map(|d| (d.dwell.position, d.dwell.len()))
            .collect()
    }

    fn paper_segmenter() -> TableSegmenter {
        TableSegmenter::new(&Cyclogram::paper(), TableOptions::default(), "t.csv").unwrap()
    }

    #[test]
    fn steady_readings_at_positions_become_dwells_and_moves_do_not() {
        // 1 Hz: 5 s at U1 (reading 359.9°, i.e. −0.1°), a move through 45°, 4 s at U2.
        let mut rows = Vec::new();
        for t in 0..5 {
            rows.push((t as f64, Some(359.9), None));
        }
        rows.push((5.0, Some(45.0), None));
        rows.push((6.0, Some(89.8), None));
        for t in 7..11 {
            rows.push((t as f64, Some(89.8), None));
        }
        let out = run(&mut paper_segmenter(), &rows).unwrap();
        // The log's first row has no window behind it yet; the first row at 89.8° follows the
        // move (spread 44.8° in the window): neither is steady.
        assert_eq!(summary(&out), [(0, 4), (1, 4)]);
        assert!(out.iter().all(|d| d.mode == SegmentationMode::Table));
    }

    #[test]
    fn passing_through_a_position_is_not_a_dwell() {
        // 100 Hz: 2 s at rest, then a move from 0° to 180° at 18°/s: 0.1 s within 0.5° of U2 at
        // 90°, never steady.
        let mut rows = Vec::new();
        let mut t = 0.0;
        for _ in 0..200 {
            rows.push((t, Some(0.0), Some(0.0)));
            t += 0.01;
        }
        let mut az = 0.0;
        while az < 180.0 {
            az = (az + 0.18_f64).min(180.0);
            rows.push((t, Some(az), Some(0.0)));
            t += 0.01;
        }
        for _ in 0..300 {
            rows.push((t, Some(180.0), Some(0.0)));
            t += 0.01;
        }
        let out = run(&mut paper_segmenter(), &rows).unwrap();
        let positions: Vec<_> = out.iter().map(|d| d.dwell.position).collect();
        assert_eq!(positions, [0, 2]);
        // The first steady sample at 180° is one window (1 s = 100 rows) after arrival.
        assert!(
            (199..=201).contains(&out[1].dwell.len()),
            "{}",
            out[1].dwell.len()
        );
    }

    #[test]
    fn vertical_positions_ignore_theta() {
        let rows = [
            (0.0, Some(123.0), Some(90.0)),
            (1.0, Some(123.0), Some(89.7)),
            (2.0, Some(123.0), Some(89.7)),
            (3.0, Some(10.0), Some(-90.0)),
            (4.0, Some(10.0), Some(-90.0)),
            (5.0, Some(10.0), Some(-90.0)),
        ];
        let out = run(&mut paper_segmenter(), &rows).unwrap();
        // U5 is position 4, U6 position 5; a 0.3° elevation change is a move, not steady (and
        // the first row has no window behind it).
        assert_eq!(summary(&out), [(4, 1), (5, 2)]);
    }

    #[test]
    fn elevation_only_tells_vertical_positions_and_refuses_ambiguous_ones() {
        let c = Cyclogram::from_toml_str(
            "dwell_s = 60\nsequence = [\"H\", \"Up\", \"Dn\"]\n[positions]\nH = {}\nUp = { elevation_deg = 90 }\nDn = { elevation_deg = -90 }\n",
            "c.toml",
        )
        .unwrap();
        let mut seg = TableSegmenter::new(&c, TableOptions::default(), "e.csv").unwrap();
        let out = run(
            &mut seg,
            &[
                (0.0, None, Some(0.0)),
                (1.0, None, Some(0.0)),
                (2.0, None, Some(90.0)),
                (3.0, None, Some(90.0)),
            ],
        )
        .unwrap();
        assert_eq!(summary(&out), [(0, 1), (1, 1)]);
        let err = run(&mut paper_segmenter(), &[(0.0, None, Some(0.0))]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.csv:2: no table_azimuth_deg reading and elevation 0° matches both U1 and U2: positions that differ only in θ need the azimuth reading"
        );
    }

    #[test]
    fn readings_off_every_position_longer_than_a_move_name_the_line() {
        let mut rows = vec![(0.0, Some(0.0), None), (1.0, Some(0.0), None)];
        for t in 2..40 {
            rows.push((t as f64, Some(45.0), None));
        }
        let err = run(&mut paper_segmenter(), &rows).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.csv:4: cannot segment the log: table readings (azimuth 45°, elevation none) match no cyclogram position within 0.5° from 2 s to 33 s, longer than a move can take (30 s)"
        );
        // A move no longer than that is fine.
        let mut rows = vec![(0.0, Some(0.0), None), (1.0, Some(0.0), None)];
        for t in 2..32 {
            rows.push((t as f64, Some(45.0), None));
        }
        rows.push((32.0, Some(90.0), None));
        rows.push((33.0, Some(90.0), None));
        let out = run(&mut paper_segmenter(), &rows).unwrap();
        assert_eq!(summary(&out), [(0, 1), (1, 1)]);
    }

    #[test]
    fn a_gap_in_time_splits_a_dwell() {
        let rows = [
            (0.0, Some(0.0), None),
            (1.0, Some(0.0), None),
            (14_400.0, Some(0.0), None),
            (14_401.0, Some(0.0), None),
        ];
        let out = run(&mut paper_segmenter(), &rows).unwrap();
        // After the gap the window starts afresh: its first row is not known to be at rest.
        assert_eq!(summary(&out), [(0, 1), (0, 1)]);
    }

    #[test]
    fn options_and_close_positions_are_checked() {
        let bad = TableOptions {
            tolerance_deg: -1.0,
            ..TableOptions::default()
        };
        let err = TableSegmenter::new(&Cyclogram::paper(), bad, "t.csv").unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.csv: table tolerance must be a positive number, got -1"
        );
        let wide = TableOptions {
            tolerance_deg: 50.0,
            ..TableOptions::default()
        };
        let err = TableSegmenter::new(&Cyclogram::paper(), wide, "t.csv").unwrap_err();
        assert!(
            err.to_string().contains("U1 and U2 are 90.000° apart"),
            "{err}"
        );
    }

    #[test]
    fn rows_outside_are_counted() {
        let mut seg = paper_segmenter();
        let rows = [
            (0.0, Some(0.0), None),
            (1.0, None, None),
            (2.0, Some(30.0), None),
            (3.0, Some(90.0), None),
            (4.0, Some(90.0), None),
        ];
        let out = run(&mut seg, &rows).unwrap();
        assert_eq!(summary(&out), [(1, 1)]);
        assert_eq!(seg.rows_outside_dwells(), 4);
    }

    proptest! {
        /// The classification does not depend on how θ is written: θ + 360·n is the same axis.
        #[test]
        fn theta_is_compared_modulo_360(n in -3i32..4, off in -0.4f64..0.4, k in 0usize..4) {
            let theta = 90.0 * k as f64 + off + 360.0 * f64::from(n);
            let seg = paper_segmenter();
            let got = seg.classify(&sample(2, 0.0, Some(theta), Some(0.0))).unwrap();
            prop_assert_eq!(got, Some(k));
        }

        /// Within the tolerance of a vertical position, any θ reading matches it.
        #[test]
        fn vertical_matches_any_theta(theta in -720.0f64..720.0, off in -0.45f64..0.45) {
            let seg = paper_segmenter();
            let up = seg.classify(&sample(2, 0.0, Some(theta), Some(90.0 - off.abs()))).unwrap();
            prop_assert_eq!(up, Some(4));
        }
    }
}
