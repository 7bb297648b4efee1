//! Sample time stamps that carry no jitter of the USB/serial stack.
//!
//! # The rule
//! A reading that arrives at host time `a_n` (the monotonic clock when its last byte was read)
//! is the `n`-th output interval since the stream was (re)opened, `n` counted by the device's
//! frame counter (KVH 1750: the sequence number, so lost frames still advance `n`) or, for a
//! format without one, one per reading (more when the host gap says intervals went by without a
//! reading). Its time stamp is
//!
//! `t_n = n·Δ + min { a_k − k·Δ : k in the last W readings }`
//!
//! with Δ the nominal interval and W = [`WINDOW_S`] of readings. Transport delays only ever make
//! a reading late, so the smallest offset in the window is the one with the least latency, and
//! every stamp is on the nominal grid: a dwell's samples are equally spaced whatever the driver
//! did. The sliding window lets the offset follow a device clock that runs slow against the host
//! (at 100 ppm the stamp lags by at most 1 ms per 10 s window); a device clock that runs fast
//! pulls the minimum down at once. Stamps are strictly increasing. A long silence on a
//! counter that wraps (128 frames for the KVH 1750) is resolved with the host gap: the number of
//! whole counter turns that best matches it is added.
//!
//! A device that sends its own time (`time_s,rate` ASCII lines) is stamped with that time,
//! shifted so that its first reading sits at its host arrival time.

use std::collections::VecDeque;

/// Width of the window of the minimum-offset rule, s of readings.
pub const WINDOW_S: f64 = 10.0;
/// Fewest readings in the window, whatever the rate.
pub const MIN_WINDOW: usize = 8;

/// Which rule stamped the samples (it is written to the journal's events).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeSource {
    /// Host monotonic clock at reception, corrected by the frame counter and the nominal rate.
    HostFrameCounter,
    /// Host monotonic clock at reception, corrected by the reading count and the nominal rate.
    HostReadingCount,
    /// The device's own time column.
    Device,
}

/// The stamping state of one connection.
#[derive(Debug, Clone)]
pub struct Timestamper {
    interval_s: f64,
    counter_modulus: Option<u32>,
    window: usize,
    n: u64,
    started: bool,
    last_arrival_s: f64,
    last_stamp_s: f64,
    /// (k, a_k − k·Δ), increasing offsets: the front is the window's minimum.
    offsets: VecDeque<(u64, f64)>,
    device_origin: Option<(f64, f64)>,
}

impl Timestamper {
    /// A stamper for a nominal interval `interval_s` and a frame counter that wraps at
    /// `counter_modulus` (`None`: no counter, one interval per reading).
    pub fn new(interval_s: f64, counter_modulus: Option<u32>) -> Self {
        let window = ((WINDOW_S / interval_s).round() as usize).max(MIN_WINDOW);
        Self {
            interval_s,
            counter_modulus,
            window,
            n: 0,
            started: false,
            last_arrival_s: 0.0,
            last_stamp_s: f64::NEG_INFINITY,
            offsets: VecDeque::new(),
            device_origin: None,
        }
    }

    /// Forgets the counter and the offsets (after a reconnection); stamps stay increasing.
    pub fn reset(&mut self) {
        self.n = 0;
        self.started = false;
        self.offsets.clear();
        self.device_origin = None;
    }

    /// Stamps a reading that arrived at `arrival_s` and advanced the device counter by
    /// `frames_advanced` intervals (`None`: the format has no counter).
    pub fn stamp(&mut self, arrival_s: f64, frames_advanced: Option<u32>) -> f64 {
        let dt = self.interval_s;
        if self.started {
            let gap_intervals = (arrival_s - self.last_arrival_s) / dt;
            let step = match (frames_advanced, self.counter_modulus) {
                (Some(k), Some(m)) => {
                    let (k, m) = (f64::from(k), f64::from(m));
                    // Whole counter turns hidden in a long silence.
                    let turns = ((gap_intervals - k) / m).round().max(0.0);
                    k + turns * m
                }
                (Some(k), None) => f64::from(k),
                (None, _) => gap_intervals.round().max(1.0),
            };
            self.n += step as u64;
        }
        self.started = true;
        self.last_arrival_s = arrival_s;
        let n = self.n;
        let offset = arrival_s - n as f64 * dt;
        while self.offsets.back().is_some_and(|&(_, o)| o >= offset) {
            self.offsets.pop_back();
        }
        self.offsets.push_back((n, offset));
        while self
            .offsets
            .front()
            .is_some_and(|&(k, _)| n - k >= self.window as u64)
        {
            self.offsets.pop_front();
        }
        let min_offset = self.offsets.front().map_or(offset, |&(_, o)| o);
        let stamp = min_offset + n as f64 * dt;
        self.finish(stamp)
    }

    /// Stamps a reading that carries the device's own time `device_time_s`.
    pub fn stamp_device(&mut self, arrival_s: f64, device_time_s: f64) -> f64 {
        let (host0, dev0) = *self.device_origin.get_or_insert((arrival_s, device_time_s));
        self.finish(host0 + (device_time_s - dev0))
    }

    fn finish(&mut self, stamp: f64) -> f64 {
        // Never repeat or go back (a reconnection, or a device clock stepping backwards).
        let floor = self.last_stamp_s + 1e-3 * self.interval_s;
        let stamp = if stamp > floor { stamp } else { floor };
        self.last_stamp_s = stamp;
        stamp
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn jitter_is_removed() {
        // 100 Hz, latency 2 ms + up to 8 ms of uniform jitter: stamps land on the grid of the
        // least-delayed reading, within the smallest latency seen (≤ 2 ms + a small fraction
        // of the jitter once a near-zero draw has been seen).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let dt = 0.01;
        let mut ts = Timestamper::new(dt, Some(128));
        let mut stamps = Vec::new();
        for k in 0..2000u64 {
            let arrival = 5.0 + k as f64 * dt + 0.002 + rng.random::<f64>() * 0.008;
            stamps.push(ts.stamp(arrival, Some(1)));
        }
        for w in stamps[1000..].windows(2) {
            assert!((w[1] - w[0] - dt).abs() < 1e-4, "spacing {}", w[1] - w[0]);
        }
        let err = stamps[1500] - (5.0 + 1500.0 * dt);
        assert!((0.002..0.0025).contains(&err), "offset {err}");
    }

    #[test]
    fn lost_frames_keep_the_grid() {
        let mut ts = Timestamper::new(0.001, Some(128));
        let a = ts.stamp(1.0, Some(1));
        let b = ts.stamp(1.001, Some(1));
        let c = ts.stamp(1.004, Some(3));
        assert!((b - a - 0.001).abs() < 1e-12);
        assert!((c - b - 0.003).abs() < 1e-12);
        // A silence of 1 s (1000 frames) with the counter showing 1000 mod 128 = 104.
        let d = ts.stamp(2.004, Some(104));
        assert!((d - c - 1.0).abs() < 1e-9, "{}", d - c);
    }

    #[test]
    fn readings_without_counter_use_the_host_gap() {
        let mut ts = Timestamper::new(1.0, None);
        let a = ts.stamp(10.3, None);
        let b = ts.stamp(11.2, None);
        let c = ts.stamp(14.4, None); // two readings missed
                                      // b arrived with less latency than a: the grid moves to b's offset (10.2 s) from then on.
        assert_eq!(a, 10.3);
        assert!((b - 11.2).abs() < 1e-12);
        assert!((c - 14.2).abs() < 1e-12, "{c}");
    }

    #[test]
    fn device_time_and_monotonicity() {
        let mut ts = Timestamper::new(0.1, None);
        assert_eq!(ts.stamp_device(50.0, 1000.0), 50.0);
        assert!((ts.stamp_device(50.5, 1000.1) - 50.1).abs() < 1e-9);
        let back = ts.stamp_device(50.6, 999.0);
        assert!(back > 50.1);
    }
}
