//! The state of a simulated or emulated table's motion, shared between the table (which
//! commands moves) and the gyro signal (which needs the axis direction at any time).

use std::sync::{Arc, Mutex};

use super::Pose;

/// One move: from `from` at `start_s` to `to` at `start_s + duration_s`, clock time.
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
        }
    }

    /// The pose at clock time `t_s`: a straight interpolation between the two poses (both axes
    /// arrive together, as GRBL's G0 does for a coordinated move).
    pub fn pose_at(&self, t_s: f64) -> Pose {
        let t_s = self.held_at_s.map_or(t_s, |h| t_s.min(h));
        if self.duration_s <= 0.0 || t_s >= self.start_s + self.duration_s {
            return self.to;
        }
        let f = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        Pose::new(
            self.from.azimuth_deg + f * (self.to.azimuth_deg - self.from.azimuth_deg),
            self.from.elevation_deg + f * (self.to.elevation_deg - self.from.elevation_deg),
        )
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
        });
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
}
