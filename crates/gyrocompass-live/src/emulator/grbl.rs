//! A GRBL 1.1 controller on a pty, driving the emulated table's [`SharedMotion`]: the banner
//! on start, `ok` to `G90`, `G0 X.. Y..` (a coordinated move taking the cyclogram's move time
//! for its size), `G1 X.. Y.. F..` (a carousel's turn: the azimuth axis spins up at
//! [`ACCEL_DPS2`], turns at the feed rate F °/min and stops at X, the shared motion's
//! [`Motion::turn`](crate::table::motion::Motion::turn)), `$X`, `$$` (the settings `$110`/`$111`
//! max rate [`MAX_RATE_DPM`] and `$120`/`$121` acceleration), and the real-time commands `?`
//! (status report `<Idle|MPos:x,y,0.000|FS:f,0>` with the position at the time of the query and
//! the current feed f, `Run`, `Hold:0` or `Alarm`), `!` (feed hold) and `~` (resume). Faults: `error:N` in reply to the n-th move, `ALARM:N` half-way through the n-th
//! move, or starting locked (`[MSG:'$H'|'$X' to unlock]`, state `Alarm` until `$X`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use gyrocompass_pipeline::cyclogram::MoveTime;

use super::Pty;
use crate::clock::Clock;
use crate::table::motion::SharedMotion;
use crate::table::Pose;

/// The emulated axes' acceleration, °/s² (`$120`, `$121`; GRBL's default is 10 mm/s²).
pub const ACCEL_DPS2: f64 = 10.0;

/// The emulated axes' maximum rate, °/min (`$110`, `$111`).
pub const MAX_RATE_DPM: f64 = 7200.0;

/// What the emulator does wrong, and when.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GrblFaults {
    /// Answer the n-th `G0` (from 1) with `error:code`: `(n, code)`.
    pub error_on_move: Option<(u32, u32)>,
    /// Raise `ALARM:code` half-way through the n-th `G0`: `(n, code)`.
    pub alarm_on_move: Option<(u32, u32)>,
    /// Start in the Alarm state, locked until `$X`.
    pub start_locked: bool,
}

/// A running GRBL emulator.
#[derive(Debug)]
pub struct GrblEmulator {
    /// The stable device path.
    pub path: PathBuf,
    /// Every line received, in order (without line endings; real-time bytes excluded).
    pub received: Arc<Mutex<Vec<String>>>,
    /// Status queries received.
    pub status_queries: Arc<AtomicU32>,
    /// Feed holds received.
    pub holds: Arc<AtomicU32>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

#[derive(Debug, PartialEq)]
enum State {
    Idle,
    Alarm,
}

impl GrblEmulator {
    /// Starts a controller at `path`.
    ///
    /// # Errors
    /// The pty could not be made.
    pub fn spawn(
        path: &Path,
        clock: Arc<dyn Clock>,
        motion: SharedMotion,
        move_s: MoveTime,
        faults: GrblFaults,
    ) -> std::io::Result<Self> {
        let mut pty = Pty::open(path)?;
        let received = Arc::new(Mutex::new(Vec::new()));
        let status_queries = Arc::new(AtomicU32::new(0));
        let holds = Arc::new(AtomicU32::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (rx, sq, ho, st) = (
            received.clone(),
            status_queries.clone(),
            holds.clone(),
            stop.clone(),
        );
        let thread = std::thread::spawn(move || {
            pty.send(b"\r\nGrbl 1.1h ['$' for help]\r\n");
            let mut state = State::Idle;
            if faults.start_locked {
                pty.send(b"[MSG:'$H'|'$X' to unlock]\r\n");
                state = State::Alarm;
            }
            let mut line = Vec::new();
            let mut moves = 0u32;
            let mut alarm_at: Option<(f64, u32)> = None;
            let mut held = false;
            let mut buf = [0u8; 256];
            while !st.load(Ordering::Relaxed) {
                if let Some((t, code)) = alarm_at {
                    if clock.now_s() >= t {
                        motion.hold(clock.now_s());
                        pty.send(format!("ALARM:{code}\r\n").as_bytes());
                        state = State::Alarm;
                        alarm_at = None;
                    }
                }
                let n = match crate::transport::read_fd_timeout(
                    &mut pty.master,
                    &mut buf,
                    std::time::Duration::from_millis(5),
                ) {
                    Ok(crate::transport::ReadOutcome::Data(n)) => n,
                    _ => continue,
                };
                for &b in &buf[..n] {
                    match b {
                        b'?' => {
                            sq.fetch_add(1, Ordering::Relaxed);
                            let now = clock.now_s();
                            let m = motion.get();
                            let p = m.pose_at(now);
                            let s = match (&state, held, m.done_at(now)) {
                                (State::Alarm, _, _) => "Alarm",
                                (_, true, _) => "Hold:0",
                                (_, false, true) => "Idle",
                                (_, false, false) => "Run",
                            };
                            // The current feed, °/min, from the motion's rate now.
                            let dt = 1e-3;
                            let feed = if s == "Run" {
                                let q = m.pose_at(now + dt);
                                (q.azimuth_deg - p.azimuth_deg)
                                    .abs()
                                    .max((q.elevation_deg - p.elevation_deg).abs())
                                    / dt
                                    * 60.0
                            } else {
                                0.0
                            };
                            pty.send(
                                format!(
                                    "<{s}|MPos:{:.3},{:.3},0.000|FS:{feed:.0},0>\r\n",
                                    p.azimuth_deg, p.elevation_deg
                                )
                                .as_bytes(),
                            );
                        }
                        b'!' => {
                            ho.fetch_add(1, Ordering::Relaxed);
                            held = true;
                            motion.hold(clock.now_s());
                        }
                        b'~' => held = false,
                        b'\r' | b'\n' => {
                            if line.is_empty() {
                                continue;
                            }
                            let text = String::from_utf8_lossy(&line).trim().to_string();
                            line.clear();
                            rx.lock()
                                .unwrap_or_else(|e| e.into_inner())
                                .push(text.clone());
                            let reply = if text == "$X" {
                                state = State::Idle;
                                "[MSG:Caution: Unlocked]\r\nok\r\n".to_string()
                            } else if text == "$$" {
                                format!(
                                    "$100=100.000\r\n$101=100.000\r\n$110={MAX_RATE_DPM:.3}\r\n$111={MAX_RATE_DPM:.3}\r\n$120={ACCEL_DPS2:.3}\r\n$121={ACCEL_DPS2:.3}\r\nok\r\n"
                                )
                            } else if state == State::Alarm {
                                "error:9\r\n".to_string()
                            } else if text == "G90" {
                                "ok\r\n".to_string()
                            } else if let Some(target) = parse_g0(&text) {
                                moves += 1;
                                match faults.error_on_move {
                                    Some((k, code)) if k == moves => format!("error:{code}\r\n"),
                                    _ => {
                                        let now = clock.now_s();
                                        let from = motion.pose_at(now);
                                        let d = (target.azimuth_deg - from.azimuth_deg)
                                            .abs()
                                            .max((target.elevation_deg - from.elevation_deg).abs());
                                        let size = (d / 180.0).min(1.0);
                                        let duration = if size > 0.0 {
                                            move_s.min + (move_s.max - move_s.min) * size
                                        } else {
                                            0.0
                                        };
                                        motion.start_move(now, target, duration);
                                        held = false;
                                        if let Some((k, code)) = faults.alarm_on_move {
                                            if k == moves {
                                                alarm_at = Some((now + 0.5 * duration, code));
                                            }
                                        }
                                        "ok\r\n".to_string()
                                    }
                                }
                            } else if let Some((x, y, feed_dpm)) = parse_g1(&text) {
                                let now = clock.now_s();
                                if motion.pose_at(now).elevation_deg != y {
                                    // A turn of the azimuth axis alone.
                                    "error:20\r\n".to_string()
                                } else {
                                    let rate = feed_dpm / 60.0;
                                    motion.start_turn(now, x, rate, rate / ACCEL_DPS2);
                                    held = false;
                                    "ok\r\n".to_string()
                                }
                            } else if text.starts_with('$') {
                                "error:3\r\n".to_string()
                            } else {
                                "error:20\r\n".to_string()
                            };
                            pty.send(reply.as_bytes());
                        }
                        other => line.push(other),
                    }
                }
            }
        });
        Ok(Self {
            path: path.to_path_buf(),
            received,
            status_queries,
            holds,
            stop,
            thread: Some(thread),
        })
    }

    /// The lines received so far.
    pub fn lines(&self) -> Vec<String> {
        self.received
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
}

/// Parses `G0 X<θ> Y<el>` (either word may be missing: that axis keeps 0).
fn parse_g0(text: &str) -> Option<Pose> {
    let mut words = text.split_ascii_whitespace();
    if words.next()? != "G0" {
        return None;
    }
    let mut pose = Pose::new(0.0, 0.0);
    for w in words {
        let (axis, value) = w.split_at(1);
        let v: f64 = value.parse().ok()?;
        match axis {
            "X" => pose.azimuth_deg = v,
            "Y" => pose.elevation_deg = v,
            _ => return None,
        }
    }
    Some(pose)
}

/// Parses `G1 X<θ> Y<el> F<feed>` (X and F required; Y defaults to 0): (θ, el, feed °/min).
fn parse_g1(text: &str) -> Option<(f64, f64, f64)> {
    let mut words = text.split_ascii_whitespace();
    if words.next()? != "G1" {
        return None;
    }
    let (mut x, mut y, mut f) = (None, 0.0, None);
    for w in words {
        let (axis, value) = w.split_at(1);
        let v: f64 = value.parse().ok()?;
        match axis {
            "X" => x = Some(v),
            "Y" => y = v,
            "F" if v > 0.0 => f = Some(v),
            _ => return None,
        }
    }
    Some((x?, y, f?))
}

impl Drop for GrblEmulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}
