//! The state of a simulated or emulated table's motion, shared between the table (which
//! commands moves) and the gyro signal (which needs the axis direction at any time, and its mean
//! over a sample's interval while the table turns).
//!
//! Two kinds of motion: a *move* (both axes along a straight interpolation, as GRBL's `G0` for a
//! coordinated move, in a given time) and a *turn* (a carousel's continuous rotation of the
//! azimuth axis: a constant acceleration from rest to the rate in `ramp_s`, the rate, and a
//! constant deceleration to rest in `ramp_s` at the commanded angle, as GRBL's `G1` feed move
//! with its acceleration setting). Either gives the exact angle as a function of time.

use std::sync::{Arc, Mutex};

use super::Pose;

/// One move or turn: from `from` at `start_s` to `to` at `start_s + duration_s`, clock time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Pose at the start.
    pub from: Pose,
    /// Commanded pose.
    pub to: Pose,
    /// Clock time the move started, s.
    pub start_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Set by a feed hold: the time the table froze.
    pub held_at_s: Option<f64>,
    /// A turn's spin-up (and stop) time, s; `None`: a move.
    pub ramp_s: Option<f64>,
}

impl Motion {
    /// A table at rest at `pose`.
    pub fn at_rest(pose: Pose) -> Self {
        Self {
            from: pose,
            to: pose,
            start_s: 0.0,
            duration_s: 0.0,
            held_at_s: None,
            ramp_s: None,
        }
    }

    /// A turn of the azimuth axis from `from` at `start_s` to the azimuth `to_azimuth_deg` (not
    /// wrapped; the sign of the change is the direction) at `rate_dps` (its magnitude is used),
    /// reaching the rate in `ramp_s` at a constant acceleration and stopping in `ramp_s` at a
    /// constant deceleration. A turn too short to reach the rate ramps for half its length
    /// each way (a triangular profile of the same acceleration).
    pub fn turn(from: Pose, start_s: f64, to_azimuth_deg: f64, rate_dps: f64, ramp_s: f64) -> Self {
        let sweep = (to_azimuth_deg - from.azimuth_deg).abs();
        let rate = rate_dps.abs();
        let to = Pose::new(to_azimuth_deg, from.elevation_deg);
        if !(rate > 0.0 && rate.is_finite()) || sweep == 0.0 {
            return Self {
                from,
                to,
                start_s,
                duration_s: 0.0,
                held_at_s: None,
                ramp_s: None,
            };
        }
        let mut ramp = ramp_s.max(0.0);
        let mut rate = rate;
        if sweep < rate * ramp {
            // Same acceleration, peak rate below the commanded one: ramps of √(sweep/a) each.
            let accel = rate / ramp;
            ramp = (sweep / accel).sqrt();
            rate = accel * ramp;
        }
        Self {
            from,
            to,
            start_s,
            duration_s: sweep / rate + ramp,
            held_at_s: None,
            ramp_s: Some(ramp),
        }
    }

    /// The pose at clock time `t_s`: for a move a straight interpolation between the two poses
    /// (both axes arrive together, as GRBL's G0 does for a coordinated move); for a turn the
    /// trapezoidal rate profile.
    pub fn pose_at(&self, t_s: f64) -> Pose {
        let t_s = self.held_at_s.map_or(t_s, |h| t_s.min(h));
        if self.duration_s <= 0.0 || t_s >= self.start_s + self.duration_s {
            return self.to;
        }
        let u = (t_s - self.start_s).max(0.0);
        let d_az = self.to.azimuth_deg - self.from.azimuth_deg;
        if let Some(ramp) = self.ramp_s {
            let (d, total) = (self.duration_s, d_az);
            let omega = total / (d - ramp);
            let turned = if ramp > 0.0 && u < ramp {
                0.5 * omega * u * u / ramp
            } else if u <= d - ramp {
                omega * (u - 0.5 * ramp)
            } else {
                let left = d - u;
                total - 0.5 * omega * left * left / ramp
            };
            return Pose::new(self.from.azimuth_deg + turned, self.from.elevation_deg);
        }
        let f = (u / self.duration_s).clamp(0.0, 1.0);
        Pose::new(
            self.from.azimuth_deg + f * d_az,
            self.from.elevation_deg + f * (self.to.elevation_deg - self.from.elevation_deg),
        )
    }

    /// The fastest angular rate of either axis during the motion, °/s (0 at rest).
    pub fn peak_rate_dps(&self) -> f64 {
        if self.duration_s <= 0.0 {
            return 0.0;
        }
        let d_az = (self.to.azimuth_deg - self.from.azimuth_deg).abs();
        match self.ramp_s {
            Some(ramp) => d_az / (self.duration_s - ramp),
            None => {
                d_az.max((self.to.elevation_deg - self.from.elevation_deg).abs()) / self.duration_s
            }
        }
    }

    /// True when the table does not move at any time in `[t0_s, t1_s]`.
    pub fn at_rest_during(&self, t0_s: f64, t1_s: f64) -> bool {
        let end = self.start_s + self.duration_s;
        self.duration_s <= 0.0
            || t1_s <= self.start_s
            || t0_s >= end
            || self.held_at_s.is_some_and(|h| t0_s >= h)
    }

    /// True once the move is over at `t_s` (a held move is never over).
    pub fn done_at(&self, t_s: f64) -> bool {
        self.held_at_s.is_none() && t_s >= self.start_s + self.duration_s
    }
}

/// Motion state shared by a table and a gyro signal.
#[derive(Debug, Clone)]
pub struct SharedMotion(Arc<Mutex<Motion>>);

impl SharedMotion {
    /// At rest at `pose`.
    pub fn new(pose: Pose) -> Self {
        Self(Arc::new(Mutex::new(Motion::at_rest(pose))))
    }

    /// A copy of the current motion.
    pub fn get(&self) -> Motion {
        *self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Replaces the motion.
    pub fn set(&self, motion: Motion) {
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = motion;
    }

    /// The pose at `t_s`.
    pub fn pose_at(&self, t_s: f64) -> Pose {
        self.get().pose_at(t_s)
    }

    /// Starts a move from wherever the table is at `now_s` to `to`, taking `duration_s`.
    pub fn start_move(&self, now_s: f64, to: Pose, duration_s: f64) {
        let from = self.pose_at(now_s);
        self.set(Motion {
            from,
            to,
            start_s: now_s,
            duration_s,
            held_at_s: None,
            ramp_s: None,
        });
    }

    /// Starts a turn from wherever the table is at `now_s` ([`Motion::turn`]).
    pub fn start_turn(&self, now_s: f64, to_azimuth_deg: f64, rate_dps: f64, ramp_s: f64) {
        let from = self.pose_at(now_s);
        self.set(Motion::turn(from, now_s, to_azimuth_deg, rate_dps, ramp_s));
    }

    /// Freezes the table where it is at `now_s`.
    pub fn hold(&self, now_s: f64) {
        let mut m = self.get();
        if !m.done_at(now_s) {
            m.held_at_s = Some(now_s);
        }
        self.set(m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let s = SharedMotion::new(Pose::new(0.0, 0.0));
        s.start_move(10.0, Pose::new(90.0, 0.0), 10.0);
        assert_eq!(s.pose_at(15.0), Pose::new(45.0, 0.0));
        assert!(!s.get().done_at(19.9));
        assert!(s.get().done_at(20.0));
        s.start_move(20.0, Pose::new(90.0, 90.0), 4.0);
        s.hold(21.0);
        assert_eq!(s.pose_at(30.0), Pose::new(90.0, 22.5));
        assert!(!s.get().done_at(30.0));
    }

    #[test]
    fn a_turn_ramps_turns_at_rate_and_stops_at_the_target() {
        // 6 °/s with 5 s ramps from 10° to 400°: 15° in each ramp, 360° at the rate in 60 s.
        let m = Motion::turn(Pose::new(10.0, 0.0), 100.0, 400.0, 6.0, 5.0);
        assert_eq!(m.duration_s, 70.0);
        assert_eq!(m.pose_at(100.0).azimuth_deg, 10.0);
        // Half-way through the spin-up: ω u²/(2T) = 6·2.5²/10 = 3.75°.
        assert!((m.pose_at(102.5).azimuth_deg - 13.75).abs() < 1e-12);
        assert!((m.pose_at(105.0).azimuth_deg - 25.0).abs() < 1e-12);
        // At rate: 6° a second.
        assert!((m.pose_at(135.0).azimuth_deg - 205.0).abs() < 1e-12);
        assert!((m.pose_at(165.0).azimuth_deg - 385.0).abs() < 1e-12);
        assert!((m.pose_at(167.5).azimuth_deg - (400.0 - 3.75)).abs() < 1e-12);
        assert_eq!(m.pose_at(170.0).azimuth_deg, 400.0);
        assert!(m.done_at(170.0) && !m.done_at(169.9));
        assert!((m.peak_rate_dps() - 6.0).abs() < 1e-12);
        assert!(m.at_rest_during(170.0, 171.0) && !m.at_rest_during(99.0, 100.5));
        // Backwards and too short to reach the rate: a triangle of the same 1.2 °/s².
        let m = Motion::turn(Pose::new(0.0, 0.0), 0.0, -7.5, 6.0, 5.0);
        assert!((m.duration_s - 5.0).abs() < 1e-12, "{}", m.duration_s);
        assert!((m.pose_at(2.5).azimuth_deg + 3.75).abs() < 1e-12);
        assert_eq!(m.pose_at(5.0).azimuth_deg, -7.5);
    }
}
