//! Gyro sources for the runner: a device (serial or TCP) with decoding, time stamps and
//! reconnection, and the in-process simulated gyro of `--gyro sim`.
//!
//! # Cable pull
//! A device stream is considered lost on EOF or hang-up, on an I/O error, or when no reading
//! arrives for [`STALL_INTERVALS`] nominal intervals (and at least [`STALL_MIN_HOST`] of host
//! time, the worst latency of a USB serial stack). The source then reports
//! [`SourceEvent::Lost`], closes the device and tries to reopen it with [`Backoff`]: the same
//! path may come back (a replugged adapter, a new pty behind the same symlink).

use std::sync::Arc;
use std::time::Duration;

use super::timestamp::{TimeSource, Timestamper};
use super::{decoder_for, DecodeCounters, Decoded, Decoder};
use crate::clock::Clock;
use crate::emulator::signal::Signal;
use crate::table::motion::SharedMotion;
use crate::transport::{open_link, Backoff, ByteStream, ReadOutcome};
use crate::uri::{GyroDevice, GyroFormat};

/// Readings missing for this many nominal intervals mean the stream stopped.
pub const STALL_INTERVALS: f64 = 5.0;
/// …and at least this much host time.
pub const STALL_MIN_HOST: Duration = Duration::from_millis(250);

/// A time-stamped sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Clock time, s.
    pub time_s: f64,
    /// Rate about the sensitive axis, °/h.
    pub rate_dph: f64,
    /// False when the device flagged it invalid.
    pub valid: bool,
    /// Sensor temperature, °C.
    pub temperature_c: Option<f64>,
}

/// What a source reports.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceEvent {
    /// A sample.
    Sample(Sample),
    /// Frames dropped for a bad CRC, lost by the counter, or lines that did not parse.
    Dropped {
        /// Why.
        reason: &'static str,
        /// How many.
        count: u32,
    },
    /// The stream stopped.
    Lost {
        /// What happened.
        reason: String,
    },
    /// The device is open again.
    Reconnected {
        /// Failed attempts before this one.
        attempts: u32,
    },
}

/// A gyro source.
pub trait GyroSource {
    /// Waits at most `max_wait_s` of clock time for something to happen; appends it to `out`.
    fn poll(&mut self, max_wait_s: f64, out: &mut Vec<SourceEvent>);
    /// Decoder counters since the start.
    fn counters(&self) -> DecodeCounters;
    /// How samples are stamped.
    fn time_source(&self) -> TimeSource;
    /// Nominal sample interval, s.
    fn interval_s(&self) -> f64;
}

/// A real (or emulated) device.
pub struct DeviceSource {
    device: GyroDevice,
    clock: Arc<dyn Clock>,
    stream: Option<Box<dyn ByteStream>>,
    decoder: Box<dyn Decoder>,
    stamper: Timestamper,
    backoff: Backoff,
    next_attempt_s: f64,
    failed_attempts: u32,
    was_lost: bool,
    last_sample_s: f64,
    decoded: Vec<Decoded>,
    interval_s: f64,
}

impl std::fmt::Debug for DeviceSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DeviceSource")
            .field("device", &self.device)
            .finish()
    }
}

impl DeviceSource {
    /// A source for `device`; the device is opened on the first poll. An ASCII device without
    /// `rate_hz` is taken as 1 Hz for the stall rule.
    pub fn new(device: GyroDevice, clock: Arc<dyn Clock>) -> Self {
        let interval_s = device.interval_s().unwrap_or(1.0);
        let modulus = (device.format == GyroFormat::Kvh1750).then_some(128);
        Self {
            decoder: decoder_for(&device),
            stamper: Timestamper::new(interval_s, modulus),
            device,
            clock,
            stream: None,
            backoff: Backoff::standard(),
            next_attempt_s: f64::NEG_INFINITY,
            failed_attempts: 0,
            was_lost: false,
            last_sample_s: 0.0,
            decoded: Vec::new(),
            interval_s,
        }
    }

    fn stall_s(&self) -> f64 {
        let host_min =
            STALL_MIN_HOST.as_secs_f64() / self.clock.to_host(1.0).as_secs_f64().max(1e-12);
        (STALL_INTERVALS * self.interval_s).max(host_min)
    }

    fn lose(&mut self, reason: String, out: &mut Vec<SourceEvent>) {
        self.stream = None;
        self.decoder.reset();
        self.stamper.reset();
        self.was_lost = true;
        self.next_attempt_s = self.clock.now_s() + self.backoff.next_delay_s();
        out.push(SourceEvent::Lost { reason });
    }
}

impl GyroSource for DeviceSource {
    fn poll(&mut self, max_wait_s: f64, out: &mut Vec<SourceEvent>) {
        let now = self.clock.now_s();
        if self.stream.is_none() {
            if now < self.next_attempt_s {
                self.clock
                    .sleep_s((self.next_attempt_s - now).min(max_wait_s));
                return;
            }
            match open_link(&self.device.link, Duration::from_secs(2)) {
                Ok(s) => {
                    self.stream = Some(s);
                    self.backoff.reset();
                    self.last_sample_s = self.clock.now_s();
                    if self.was_lost {
                        out.push(SourceEvent::Reconnected {
                            attempts: self.failed_attempts,
                        });
                    }
                    self.failed_attempts = 0;
                }
                Err(_) => {
                    self.failed_attempts += 1;
                    self.was_lost = true;
                    self.next_attempt_s = self.clock.now_s() + self.backoff.next_delay_s();
                    return;
                }
            }
        }
        let timeout = self.clock.to_host(max_wait_s).max(Duration::from_millis(1));
        let mut buf = [0u8; 4096];
        let outcome = match self.stream.as_mut() {
            Some(s) => s.read_timeout(&mut buf, timeout),
            None => return,
        };
        let arrival = self.clock.now_s();
        match outcome {
            Ok(ReadOutcome::Data(n)) => {
                self.decoded.clear();
                self.decoder.feed(&buf[..n], &mut self.decoded);
                for d in std::mem::take(&mut self.decoded) {
                    match d {
                        Decoded::Reading(r) => {
                            // A reading is sent at the end of the interval it integrates: its
                            // time is that interval's middle (what the table angle is read at).
                            let time_s = match r.device_time_s {
                                Some(t) => self.stamper.stamp_device(arrival, t),
                                None => self.stamper.stamp(arrival, r.frames_advanced),
                            } - 0.5 * self.interval_s;
                            self.last_sample_s = arrival;
                            out.push(SourceEvent::Sample(Sample {
                                time_s,
                                rate_dph: r.rate_dph,
                                valid: r.valid,
                                temperature_c: r.temperature_c,
                            }));
                        }
                        Decoded::BadCrc => out.push(SourceEvent::Dropped {
                            reason: "bad-crc",
                            count: 1,
                        }),
                        Decoded::LostFrames(n) => out.push(SourceEvent::Dropped {
                            reason: "lost",
                            count: n,
                        }),
                        Decoded::BadLine(_) => out.push(SourceEvent::Dropped {
                            reason: "bad-line",
                            count: 1,
                        }),
                        Decoded::BuiltInTest => {}
                    }
                }
            }
            Ok(ReadOutcome::Timeout) => {}
            Ok(ReadOutcome::Closed) => return self.lose("end of stream".to_string(), out),
            Err(e) => return self.lose(format!("I/O error: {e}"), out),
        }
        if arrival - self.last_sample_s > self.stall_s() {
            let silent = arrival - self.last_sample_s;
            self.lose(format!("no sample for {silent:.2} s"), out);
        }
    }

    fn counters(&self) -> DecodeCounters {
        self.decoder.counters()
    }

    fn time_source(&self) -> TimeSource {
        match self.device.format {
            GyroFormat::Kvh1750 => TimeSource::HostFrameCounter,
            _ => TimeSource::HostReadingCount,
        }
    }

    fn interval_s(&self) -> f64 {
        self.interval_s
    }
}

/// The simulated gyro in process (`--gyro sim`): the emulators' [`Signal`] at the simulated
/// table's pose, one sample per interval of clock time, stamped on the exact grid at the middle
/// of its interval, whose mean rate it is (the table's motion over the interval is known when the
/// sample is made: a turn is commanded before it starts).
#[derive(Debug)]
pub struct SimSource {
    clock: Arc<dyn Clock>,
    motion: SharedMotion,
    signal: Signal,
    interval_s: f64,
    next_s: f64,
    count: u64,
}

impl SimSource {
    /// A simulated gyro at `rate_hz` on `motion`.
    pub fn new(clock: Arc<dyn Clock>, motion: SharedMotion, signal: Signal, rate_hz: f64) -> Self {
        let next_s = clock.now_s();
        Self {
            clock,
            motion,
            signal,
            interval_s: 1.0 / rate_hz,
            next_s,
            count: 0,
        }
    }
}

impl GyroSource for SimSource {
    fn poll(&mut self, max_wait_s: f64, out: &mut Vec<SourceEvent>) {
        let now = self.clock.now_s();
        if now < self.next_s {
            self.clock.sleep_s((self.next_s - now).min(max_wait_s));
        }
        let now = self.clock.now_s();
        while self.next_s <= now {
            // The sample stamped `next_s` is the mean over the interval around it.
            let half = 0.5 * self.interval_s;
            let motion = self.motion.get();
            let rate_dph =
                self.signal
                    .next_mean_dph(&motion, self.next_s - half, self.next_s + half);
            out.push(SourceEvent::Sample(Sample {
                time_s: self.next_s,
                rate_dph,
                valid: true,
                temperature_c: None,
            }));
            self.count += 1;
            self.next_s += self.interval_s;
        }
    }

    fn counters(&self) -> DecodeCounters {
        DecodeCounters {
            readings: self.count,
            ..DecodeCounters::default()
        }
    }

    fn time_source(&self) -> TimeSource {
        TimeSource::HostFrameCounter
    }

    fn interval_s(&self) -> f64 {
        self.interval_s
    }
}
