//! Clocks: the runner, the simulated table and the emulators read time through [`Clock`], so a
//! test can run a whole paper cycle (≈ 1100 s of instrument time) in about a second with a speed
//! factor, on the same code path as the real instrument.

use std::sync::Arc;
use std::time::{Duration, Instant};

/// A monotonic clock in seconds, and a way to wait on it.
pub trait Clock: Send + Sync + std::fmt::Debug {
    /// Seconds of clock time since the clock's origin (monotonic, never decreasing).
    fn now_s(&self) -> f64;
    /// Waits `duration_s` of clock time (returns at once for a non-positive duration).
    fn sleep_s(&self, duration_s: f64);
    /// Converts a span of clock time into host (wall) time, for socket and serial timeouts.
    fn to_host(&self, duration_s: f64) -> Duration;
}

/// The host's monotonic clock, optionally running `speed` times faster than real time.
///
/// `speed = 1` is the instrument's clock; `speed = 1000` makes 1100 s of cyclogram take 1.1 s.
/// The emulators and the runner must share one `ScaledClock` (an [`Arc`]) so they agree on time.
#[derive(Debug, Clone)]
pub struct ScaledClock {
    origin: Instant,
    speed: f64,
}

impl ScaledClock {
    /// Real time (speed 1), origin now.
    pub fn real_time() -> Self {
        Self::with_speed(1.0)
    }

    /// `speed` times real time, origin now. A speed that is not finite and positive is taken as 1.
    pub fn with_speed(speed: f64) -> Self {
        let speed = if speed.is_finite() && speed > 0.0 {
            speed
        } else {
            1.0
        };
        Self {
            origin: Instant::now(),
            speed,
        }
    }

    /// The speed factor.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// The clock behind a shareable handle.
    pub fn shared(self) -> Arc<dyn Clock> {
        Arc::new(self)
    }
}

impl Clock for ScaledClock {
    fn now_s(&self) -> f64 {
        self.origin.elapsed().as_secs_f64() * self.speed
    }

    fn sleep_s(&self, duration_s: f64) {
        if duration_s > 0.0 {
            std::thread::sleep(self.to_host(duration_s));
        }
    }

    fn to_host(&self, duration_s: f64) -> Duration {
        let host_s = duration_s / self.speed;
        if host_s.is_finite() && host_s > 0.0 {
            Duration::from_secs_f64(host_s.min(1e9))
        } else {
            Duration::ZERO
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fast_clock_runs_ahead_of_real_time() {
        let clock = ScaledClock::with_speed(1000.0);
        let start = Instant::now();
        clock.sleep_s(50.0);
        let host = start.elapsed().as_secs_f64();
        // 50 s of clock time at 1000× is 50 ms of host time; the OS may oversleep a little.
        assert!((0.05..0.5).contains(&host), "slept {host} s");
        assert!(clock.now_s() >= 50.0);
        assert_eq!(clock.to_host(1.0), Duration::from_millis(1));
    }

    #[test]
    fn a_bad_speed_is_real_time() {
        assert_eq!(ScaledClock::with_speed(f64::NAN).speed(), 1.0);
        assert_eq!(ScaledClock::with_speed(-3.0).speed(), 1.0);
    }
}
