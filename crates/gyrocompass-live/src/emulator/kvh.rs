//! A KVH DSP-1750 on a pty: 36-byte frames at the configured rate, the gyro z axis (the
//! sensitive axis) in rad/s carrying the [`Signal`]: the mean over the interval each frame ends of
//! the emulated table's pose (turning or not),
//! x and y carrying zero, the accelerometers 1 g on z, status 0x77, sequence 0–127, 25 °C.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use gyrocompass_core::units::dph_to_rad_per_s;

use super::signal::Signal;
use super::Pty;
use crate::clock::Clock;
use crate::gyro::kvh1750::{Frame, SEQUENCE_MODULUS};
use crate::table::motion::SharedMotion;

/// Faults to inject, set at any time from the test.
#[derive(Debug, Default)]
pub struct KvhFaults {
    /// Corrupt one byte of the payload of this many next frames (bad CRC).
    pub corrupt_next: AtomicU32,
    /// Send only the first half of this many next frames.
    pub truncate_next: AtomicU32,
    /// Skip this many next frames (the sequence number still advances: lost frames).
    pub skip_next: AtomicU32,
    /// Close the pty now and make a new one after this many seconds of clock time.
    close_for_s: Mutex<Option<f64>>,
}

impl KvhFaults {
    /// Closes the pty (the instrument sees a hang-up) and brings a new one up under the same
    /// path after `down_s` of clock time.
    pub fn close_for(&self, down_s: f64) {
        *self.close_for_s.lock().unwrap_or_else(|e| e.into_inner()) = Some(down_s);
    }
}

/// A running KVH emulator.
#[derive(Debug)]
pub struct KvhEmulator {
    /// The stable device path (a symlink to the current pty slave).
    pub path: PathBuf,
    /// Fault injection.
    pub faults: Arc<KvhFaults>,
    /// Frames written so far.
    pub frames_sent: Arc<AtomicU64>,
    /// Times the pty was (re)opened.
    pub opens: Arc<AtomicU32>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl KvhEmulator {
    /// Starts an emulator at `path` sending `rate_hz` frames per second of clock time.
    ///
    /// # Errors
    /// The pty could not be made.
    pub fn spawn(
        path: &Path,
        clock: Arc<dyn Clock>,
        motion: SharedMotion,
        mut signal: Signal,
        rate_hz: f64,
    ) -> std::io::Result<Self> {
        let mut pty = Some(Pty::open(path)?);
        let faults = Arc::new(KvhFaults::default());
        let frames_sent = Arc::new(AtomicU64::new(0));
        let opens = Arc::new(AtomicU32::new(1));
        let stop = Arc::new(AtomicBool::new(false));
        let (f, sent, op, st, link) = (
            faults.clone(),
            frames_sent.clone(),
            opens.clone(),
            stop.clone(),
            path.to_path_buf(),
        );
        let thread = std::thread::spawn(move || {
            let dt = 1.0 / rate_hz;
            let mut k: u64 = 0;
            let mut t_next = clock.now_s();
            while !st.load(Ordering::Relaxed) {
                let close = f
                    .close_for_s
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .take();
                if let Some(down_s) = close {
                    drop(pty.take());
                    let _ = std::fs::remove_file(&link);
                    clock.sleep_s(down_s);
                    pty = Pty::open(&link).ok();
                    op.fetch_add(1, Ordering::Relaxed);
                    t_next = clock.now_s();
                }
                let now = clock.now_s();
                if t_next > now {
                    clock.sleep_s(t_next - now);
                    continue;
                }
                // The frame sent at t_next is the mean rate over the interval it ends.
                let rate_dph = signal.next_mean_dph(&motion.get(), t_next - dt, t_next);
                let frame = Frame {
                    gyro: [0.0, 0.0, dph_to_rad_per_s(rate_dph) as f32],
                    accel: [0.0, 0.0, 1.0],
                    status: 0x77,
                    sequence: (k % u64::from(SEQUENCE_MODULUS)) as u8,
                    temperature_c: 25,
                };
                k += 1;
                t_next += dt;
                if take(&f.skip_next) {
                    continue;
                }
                let mut bytes = frame.encode();
                let mut len = bytes.len();
                if take(&f.corrupt_next) {
                    bytes[9] ^= 0x5A;
                }
                if take(&f.truncate_next) {
                    len /= 2;
                }
                if let Some(p) = pty.as_mut() {
                    p.send(&bytes[..len]);
                    sent.fetch_add(1, Ordering::Relaxed);
                }
            }
        });
        Ok(Self {
            path: path.to_path_buf(),
            faults,
            frames_sent,
            opens,
            stop,
            thread: Some(thread),
        })
    }
}

/// Decrements a fault counter; true if it was positive.
fn take(counter: &AtomicU32) -> bool {
    counter
        .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1))
        .is_ok()
}

impl Drop for KvhEmulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}
