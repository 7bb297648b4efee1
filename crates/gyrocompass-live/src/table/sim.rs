//! The simulator's table: a move takes the cyclogram's move time for its size (the
//! simulator's rule: `min + (max − min)·size/180°`, size the larger of the azimuth and
//! elevation changes), then the model's `settle_s` of mechanical settling; it is in position
//! after both. A carousel's turn spins up and stops at a constant acceleration in the cyclogram's
//! shortest move time `move_s.min` each (the simulator's stop), at the rate in between; the
//! angle at any time is exact ([`Table::azimuth_at`]). Time is read from a [`Clock`], so a test
//! at 1000× runs a cycle in a second.

use std::sync::Arc;

use gyrocompass_pipeline::cyclogram::MoveTime;
use gyrocompass_sim::Model;

use super::motion::SharedMotion;
use super::{ErrorKind, Pose, Status, Table};
use crate::clock::Clock;

/// The simulated table never fails, except for a timeout in [`super::wait_in_position`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimTableError {
    /// Not in position in time.
    #[error("simulated table: not in position after {waited_s:.1} s")]
    Timeout {
        /// Time waited, s.
        waited_s: f64,
    },
}

impl super::Error for SimTableError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Timeout
    }
}

/// The simulated table.
#[derive(Debug)]
pub struct SimTable {
    clock: Arc<dyn Clock>,
    motion: SharedMotion,
    move_s: MoveTime,
    settle_s: f64,
    in_position_at_s: f64,
}

impl SimTable {
    /// A table at rest at U1 (θ = 0, elevation 0) whose motion is `motion` (share it with the
    /// simulated gyro), with the cyclogram's move times and `settle_s` of settling.
    pub fn new(
        clock: Arc<dyn Clock>,
        motion: SharedMotion,
        move_s: MoveTime,
        settle_s: f64,
    ) -> Self {
        Self {
            clock,
            motion,
            move_s,
            settle_s: settle_s.max(0.0),
            in_position_at_s: 0.0,
        }
    }

    /// A table with the simulator model's settling time.
    pub fn from_model(
        clock: Arc<dyn Clock>,
        motion: SharedMotion,
        move_s: MoveTime,
        model: &Model,
    ) -> Self {
        Self::new(clock, motion, move_s, model.table.settle_s)
    }

    /// The move time for a move between two poses, s (the simulator's rule, without jitter).
    pub fn move_time_s(&self, from: Pose, to: Pose) -> f64 {
        let d_az = (to.azimuth_deg - from.azimuth_deg).abs();
        let d_el = (to.elevation_deg - from.elevation_deg).abs();
        let size = (d_az.max(d_el) / 180.0).min(1.0);
        if size == 0.0 {
            return 0.0;
        }
        self.move_s.min + (self.move_s.max - self.move_s.min) * size
    }
}

impl Table for SimTable {
    type Error = SimTableError;

    fn move_to(&mut self, azimuth_deg: f64, elevation_deg: f64) -> Result<(), SimTableError> {
        let now = self.clock.now_s();
        let to = Pose::new(azimuth_deg, elevation_deg);
        let duration = self.move_time_s(self.motion.pose_at(now), to);
        self.motion.start_move(now, to, duration);
        self.in_position_at_s = now + duration + if duration > 0.0 { self.settle_s } else { 0.0 };
        Ok(())
    }

    fn poll(&mut self) -> Result<Status, SimTableError> {
        let now = self.clock.now_s();
        Ok(Status {
            pose: Some(self.motion.pose_at(now)),
            in_position: now >= self.in_position_at_s,
            fresh: true,
        })
    }

    fn stop(&mut self) -> Result<(), SimTableError> {
        self.motion.hold(self.clock.now_s());
        self.in_position_at_s = f64::INFINITY;
        Ok(())
    }

    fn name(&self) -> &str {
        "sim"
    }

    fn timeout_error(&self, waited_s: f64) -> SimTableError {
        SimTableError::Timeout { waited_s }
    }

    fn ramp_deg(&mut self, rate_dps: f64) -> Result<f64, SimTableError> {
        Ok(0.5 * rate_dps.abs() * self.ramp_s())
    }

    fn turn_to(&mut self, to_azimuth_deg: f64, rate_dps: f64) -> Result<(), SimTableError> {
        let now = self.clock.now_s();
        self.motion
            .start_turn(now, to_azimuth_deg, rate_dps, self.ramp_s());
        self.in_position_at_s = now + self.motion.get().duration_s;
        Ok(())
    }

    fn azimuth_at(&self, t_s: f64) -> Option<f64> {
        Some(self.motion.pose_at(t_s).azimuth_deg)
    }
}

impl SimTable {
    /// The spin-up (and stop) time of a turn, s: the cyclogram's shortest move.
    fn ramp_s(&self) -> f64 {
        self.move_s.min.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ScaledClock;
    use crate::table::wait_in_position;

    #[test]
    fn a_quarter_turn_takes_the_cyclogram_time_plus_settling() {
        let clock = ScaledClock::with_speed(1000.0).shared();
        let motion = SharedMotion::new(Pose::new(0.0, 0.0));
        let mut t = SimTable::new(
            clock.clone(),
            motion,
            MoveTime {
                min: 5.0,
                max: 15.0,
            },
            3.0,
        );
        assert_eq!(
            t.move_time_s(Pose::new(0.0, 0.0), Pose::new(90.0, 0.0)),
            10.0
        );
        assert_eq!(
            t.move_time_s(Pose::new(0.0, 0.0), Pose::new(270.0, 0.0)),
            15.0
        );
        let start = clock.now_s();
        t.move_to(90.0, 0.0).unwrap();
        assert!(!t.poll().unwrap().in_position);
        let pose = wait_in_position(&mut t, clock.as_ref(), 0.2, 60.0).unwrap();
        let took = clock.now_s() - start;
        assert_eq!(pose, Some(Pose::new(90.0, 0.0)));
        // 10 s move + 3 s settling; the polling period adds at most 0.2 s, and host jitter on a
        // loaded machine more (1 ms of host time is 1 s on this clock).
        assert!((13.0..20.0).contains(&took), "took {took} s");
    }

    #[test]
    fn a_turn_is_at_rate_between_its_ramps() {
        let clock = ScaledClock::with_speed(1000.0).shared();
        let motion = SharedMotion::new(Pose::new(0.0, 0.0));
        let range = MoveTime {
            min: 5.0,
            max: 15.0,
        };
        let mut t = SimTable::new(clock.clone(), motion, range, 3.0);
        // 6 °/s reached in 5 s: 15° of spin-up.
        assert_eq!(t.ramp_deg(-6.0).unwrap(), 15.0);
        t.turn_to(390.0, 6.0).unwrap();
        let start = t.motion.get().start_s;
        // 15° of spin-up, 360° at 6 °/s (60 s), 15° of stop: 70 s.
        let at = |u: f64| t.azimuth_at(start + u).unwrap();
        assert!((at(5.0) - 15.0).abs() < 1e-9, "{}", at(5.0));
        assert!((at(35.0) - 195.0).abs() < 1e-9);
        assert!((at(70.0) - 390.0).abs() < 1e-9);
        let pose = wait_in_position(&mut t, clock.as_ref(), 0.2, 120.0).unwrap();
        assert_eq!(pose, Some(Pose::new(390.0, 0.0)));
        assert!(clock.now_s() - start >= 70.0);
    }
}
