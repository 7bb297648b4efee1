//! A GRBL 1.1 controller as an indexing table over a serial line.
//!
//! X is the table azimuth θ in degrees and Y the elevation in degrees (steps per degree are the
//! user's `$100`/`$101` settings). On connection the driver reads the welcome banner
//! `Grbl 1.1x ['$' for help]` (and any `[MSG:...]`), sends `$X` only when unlocking was asked
//! for, then `G90` (absolute coordinates) once. A step is `G0 X<θ> Y<el>`; every line is
//! answered `ok` or `error:N`. While moving, the real-time status `?` is sent at most every
//! [`STATUS_PERIOD`] (5 Hz) and the move is complete when the report reads
//! `<Idle|MPos:x,y,z|...>` (or `WPos`) with x and y within the tolerance of the command.
//! `ALARM:N`, `error:N` or an `Alarm` state is an error carrying GRBL 1.1's explanation of the
//! code; [`Table::stop`] sends the feed hold `!`.
//!
//! # A carousel's turn
//! A turn is one `G1 X<θ> Y<el> F<rate·60>` feed move of the azimuth axis (degrees are the
//! machine unit, so the feed in units/min is the rate in °/min; this assumes `$100` is set to
//! steps per degree). GRBL plans the move with its acceleration `$120` (°/s²): it spins up over
//! rate²/(2·`$120`) degrees, turns at the feed rate, and stops over the same distance at the
//! target. [`Table::ramp_deg`] reads `$110` and `$120` once with `$$`, refuses a rate above
//! `$110`, and returns that distance, so the runner starts the turn far enough before the
//! rotation's start that the ramps lie outside the rows labelled as turning. The angle while
//! turning is each status report's `MPos` X (polled at [`STATUS_PERIOD`]).
//!
//! # References
//! GRBL 1.1 documentation, "Interface" (line protocol, `ok`/`error:`, real-time commands,
//! status reports, messages) and the error/alarm code tables.

use std::time::{Duration, Instant};

use super::grbl_codes::{alarm_message, error_message};
use super::{ErrorKind, Pose, Status, Table};
use crate::transport::{ByteStream, ReadOutcome};

/// Shortest interval between two status queries (GRBL 1.1 recommends ≤ 5 Hz).
pub const STATUS_PERIOD: Duration = Duration::from_millis(200);
/// Default position tolerance, degrees.
pub const DEFAULT_TOLERANCE_DEG: f64 = 0.01;

/// Options of the GRBL driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrblOptions {
    /// A move is complete when both axes are this close to the command, degrees.
    pub tolerance_deg: f64,
    /// Send `$X` (kill alarm lock) after the banner. Off unless the user asks: an alarm often
    /// means the position is lost.
    pub unlock: bool,
    /// How long to wait for the banner and for each `ok`, host time.
    pub reply_timeout: Duration,
}

impl Default for GrblOptions {
    fn default() -> Self {
        Self {
            tolerance_deg: DEFAULT_TOLERANCE_DEG,
            unlock: false,
            reply_timeout: Duration::from_secs(5),
        }
    }
}

/// A GRBL error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GrblError {
    /// `error:N` in reply to a command.
    #[error("GRBL rejected {command:?}: error:{code}: {}", error_message(*code))]
    Rejected {
        /// The command sent.
        command: String,
        /// GRBL's error code.
        code: u32,
    },
    /// `ALARM:N`.
    #[error("GRBL alarm ALARM:{code}: {}", alarm_message(*code))]
    Alarm {
        /// GRBL's alarm code.
        code: u32,
    },
    /// The status report says `Alarm` (e.g. locked at power-up after a homing requirement).
    #[error("GRBL is in the Alarm state ({message}); home or unlock it (--table-unlock sends $X), then retry")]
    AlarmState {
        /// The last `[MSG:...]` seen, if any.
        message: String,
    },
    /// No reply in time.
    #[error("GRBL: no {what} within {waited_s:.1} s")]
    Timeout {
        /// What was awaited.
        what: &'static str,
        /// Time waited, s.
        waited_s: f64,
    },
    /// The serial line failed or closed.
    #[error("GRBL link {device}: {reason}")]
    Link {
        /// The device.
        device: String,
        /// What happened.
        reason: String,
    },
    /// A setting makes the carousel's turn impossible, or could not be read.
    #[error("GRBL setting ${setting} ({what}): {reason}")]
    Setting {
        /// The setting's number.
        setting: u32,
        /// What it is.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An unexpected line (for example a new banner: the controller reset).
    #[error("GRBL: {reason}: {line:?}")]
    Protocol {
        /// What is wrong.
        reason: &'static str,
        /// The line.
        line: String,
    },
}

impl super::Error for GrblError {
    fn kind(&self) -> ErrorKind {
        match self {
            GrblError::Rejected { .. } | GrblError::Setting { .. } => ErrorKind::Rejected,
            GrblError::Alarm { .. } | GrblError::AlarmState { .. } => ErrorKind::Alarm,
            GrblError::Timeout { .. } => ErrorKind::Timeout,
            GrblError::Link { .. } => ErrorKind::Link,
            GrblError::Protocol { .. } => ErrorKind::Protocol,
        }
    }
}

/// One line from GRBL, classified.
#[derive(Debug, Clone, PartialEq)]
pub enum GrblLine {
    /// `ok`.
    Ok,
    /// `error:N`.
    Error(u32),
    /// `ALARM:N`.
    Alarm(u32),
    /// A status report `<State|MPos:x,y,z|...>`.
    Status {
        /// The machine state (`Idle`, `Run`, `Hold:0`, `Alarm`, ...).
        state: String,
        /// X and Y of `MPos` or `WPos`.
        position: Option<(f64, f64)>,
    },
    /// The welcome banner `Grbl 1.1x ['$' for help]`.
    Banner(String),
    /// A feedback message `[MSG:...]` (or any other `[...]` line).
    Message(String),
    /// Anything else.
    Other(String),
}

/// Classifies a GRBL line (without its line ending).
pub fn parse_line(line: &str) -> GrblLine {
    let line = line.trim();
    if line == "ok" {
        return GrblLine::Ok;
    }
    if let Some(code) = line.strip_prefix("error:") {
        if let Ok(c) = code.trim().parse() {
            return GrblLine::Error(c);
        }
    }
    if let Some(code) = line.strip_prefix("ALARM:") {
        if let Ok(c) = code.trim().parse() {
            return GrblLine::Alarm(c);
        }
    }
    if line.starts_with("Grbl ") {
        return GrblLine::Banner(line.to_string());
    }
    if let Some(body) = line.strip_prefix('<').and_then(|l| l.strip_suffix('>')) {
        let mut fields = body.split('|');
        let state = fields.next().unwrap_or("").to_string();
        let position = fields
            .filter_map(|f| f.strip_prefix("MPos:").or_else(|| f.strip_prefix("WPos:")))
            .find_map(|p| {
                let mut v = p.split(',').map(|x| x.trim().parse::<f64>());
                match (v.next(), v.next()) {
                    (Some(Ok(x)), Some(Ok(y))) => Some((x, y)),
                    _ => None,
                }
            });
        return GrblLine::Status { state, position };
    }
    if line.starts_with('[') && line.ends_with(']') {
        let inner = &line[1..line.len() - 1];
        return GrblLine::Message(inner.strip_prefix("MSG:").unwrap_or(inner).to_string());
    }
    GrblLine::Other(line.to_string())
}

/// The GRBL table.
pub struct GrblTable {
    link: Box<dyn ByteStream>,
    name: String,
    options: GrblOptions,
    pending: Vec<u8>,
    target: Option<Pose>,
    last_status: Option<Instant>,
    last_pose: Option<Pose>,
    in_position: bool,
    last_message: String,
    fresh: bool,
    settings: Option<Vec<(u32, f64)>>,
    /// The banner read at connection.
    pub banner: Option<String>,
}

impl std::fmt::Debug for GrblTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GrblTable")
            .field("name", &self.name)
            .field("target", &self.target)
            .finish()
    }
}

impl GrblTable {
    /// Connects over `link`: waits for the banner (or, if the controller does not reset on
    /// open, for the reply to a status query), unlocks if asked, sends `G90`.
    ///
    /// # Errors
    /// [`GrblError`]: no banner, `error:`, `ALARM:`, or a link failure.
    pub fn connect(link: Box<dyn ByteStream>, options: GrblOptions) -> Result<Self, GrblError> {
        let name = link.name().to_string();
        let mut t = Self {
            link,
            name,
            options,
            pending: Vec::new(),
            target: None,
            last_status: None,
            last_pose: None,
            in_position: true,
            last_message: String::new(),
            fresh: false,
            settings: None,
            banner: None,
        };
        // Many boards reset when the port opens and print the banner; some do not. A soft
        // reset (Ctrl-X) would stop a moving table, so ask for a status report instead.
        let start = Instant::now();
        let mut asked = false;
        while t.banner.is_none() && t.last_pose.is_none() {
            if start.elapsed() > options.reply_timeout {
                return Err(GrblError::Timeout {
                    what: "banner or status report",
                    waited_s: start.elapsed().as_secs_f64(),
                });
            }
            if !asked && start.elapsed() > Duration::from_millis(500) {
                t.send_raw(b"?")?;
                asked = true;
            }
            if let Some(line) = t.read_line(Duration::from_millis(50))? {
                match parse_line(&line) {
                    GrblLine::Banner(b) => t.banner = Some(b),
                    GrblLine::Status { state, position } => {
                        t.last_pose = position.map(|(x, y)| Pose::new(x, y));
                        if state.starts_with("Alarm") && !options.unlock {
                            return Err(GrblError::AlarmState {
                                message: t.last_message.clone(),
                            });
                        }
                    }
                    GrblLine::Message(m) => t.last_message = m,
                    GrblLine::Alarm(code) if !options.unlock => {
                        return Err(GrblError::Alarm { code })
                    }
                    _ => {}
                }
            }
        }
        // Messages right after the banner (e.g. `[MSG:'$H'|'$X' to unlock]`).
        while let Some(line) = t.read_line(Duration::from_millis(100))? {
            if let GrblLine::Message(m) = parse_line(&line) {
                t.last_message = m;
            }
        }
        if options.unlock {
            t.command("$X")?;
        } else if t.last_message.contains("to unlock") {
            return Err(GrblError::AlarmState {
                message: t.last_message.clone(),
            });
        }
        t.command("G90")?;
        Ok(t)
    }

    fn link_error(&self, reason: impl Into<String>) -> GrblError {
        GrblError::Link {
            device: self.name.clone(),
            reason: reason.into(),
        }
    }

    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), GrblError> {
        self.link
            .write_all_bytes(bytes)
            .map_err(|e| self.link_error(e.to_string()))
    }

    /// Reads one line, waiting at most `timeout`; `None` on timeout.
    fn read_line(&mut self, timeout: Duration) -> Result<Option<String>, GrblError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(i) = self.pending.iter().position(|&b| b == b'\n') {
                let raw: Vec<u8> = self.pending.drain(..=i).collect();
                let line = String::from_utf8_lossy(&raw).trim().to_string();
                if line.is_empty() {
                    continue;
                }
                return Ok(Some(line));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            let mut buf = [0u8; 256];
            match self.link.read_timeout(&mut buf, left) {
                Ok(ReadOutcome::Data(n)) => self.pending.extend_from_slice(&buf[..n]),
                Ok(ReadOutcome::Timeout) => return Ok(None),
                Ok(ReadOutcome::Closed) => return Err(self.link_error("closed")),
                Err(e) => return Err(self.link_error(e.to_string())),
            }
            if Instant::now() >= deadline && !self.pending.contains(&b'\n') {
                return Ok(None);
            }
        }
    }

    /// Handles a line that is not the awaited reply.
    fn side_line(&mut self, line: GrblLine, raw: &str) -> Result<(), GrblError> {
        match line {
            GrblLine::Alarm(code) => Err(GrblError::Alarm { code }),
            GrblLine::Banner(_) => Err(GrblError::Protocol {
                reason: "the controller reset (new banner)",
                line: raw.to_string(),
            }),
            GrblLine::Message(m) => {
                self.last_message = m;
                Ok(())
            }
            GrblLine::Status { state, position } => self.status(&state, position),
            _ => Ok(()),
        }
    }

    fn status(&mut self, state: &str, position: Option<(f64, f64)>) -> Result<(), GrblError> {
        if let Some((x, y)) = position {
            self.last_pose = Some(Pose::new(x, y));
            self.fresh = true;
        }
        if state.starts_with("Alarm") {
            return Err(GrblError::AlarmState {
                message: self.last_message.clone(),
            });
        }
        if let (Some(target), Some(pose)) = (self.target, self.last_pose) {
            let tol = self.options.tolerance_deg;
            self.in_position = state == "Idle"
                && (pose.azimuth_deg - target.azimuth_deg).abs() <= tol
                && (pose.elevation_deg - target.elevation_deg).abs() <= tol;
        }
        Ok(())
    }

    /// The controller's settings (`$$`: lines `$N=value`, then `ok`), read once.
    fn settings(&mut self) -> Result<&[(u32, f64)], GrblError> {
        if self.settings.is_none() {
            let mut out = Vec::new();
            self.command_with("$$", |line| {
                let parsed = line
                    .strip_prefix('$')
                    .and_then(|l| l.split_once('='))
                    .and_then(|(n, v)| Some((n.trim().parse().ok()?, v.trim().parse().ok()?)));
                if let Some(setting) = parsed {
                    out.push(setting);
                }
            })?;
            self.settings = Some(out);
        }
        Ok(self.settings.as_deref().unwrap_or_default())
    }

    /// The value of setting `n`, which must be positive.
    fn positive_setting(&mut self, n: u32, what: &'static str) -> Result<f64, GrblError> {
        let value = self
            .settings()?
            .iter()
            .find(|(k, _)| *k == n)
            .map(|(_, v)| *v);
        match value {
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => Err(GrblError::Setting {
                setting: n,
                what,
                reason: format!("{v} is not a positive number"),
            }),
            None => Err(GrblError::Setting {
                setting: n,
                what,
                reason: "not in the reply to $$".to_string(),
            }),
        }
    }

    /// Sends one line and waits for its `ok`.
    fn command(&mut self, command: &str) -> Result<(), GrblError> {
        self.command_with(command, |_| {})
    }

    /// Sends one line and waits for its `ok`, handing every other unclassified line of the
    /// reply to `other`.
    fn command_with(
        &mut self,
        command: &str,
        mut other: impl FnMut(&str),
    ) -> Result<(), GrblError> {
        self.send_raw(format!("{command}\n").as_bytes())?;
        let start = Instant::now();
        loop {
            let left = self.options.reply_timeout.saturating_sub(start.elapsed());
            let Some(raw) = self.read_line(left)? else {
                return Err(GrblError::Timeout {
                    what: "ok",
                    waited_s: start.elapsed().as_secs_f64(),
                });
            };
            match parse_line(&raw) {
                GrblLine::Ok => return Ok(()),
                GrblLine::Error(code) => {
                    return Err(GrblError::Rejected {
                        command: command.to_string(),
                        code,
                    })
                }
                GrblLine::Other(line) => other(&line),
                line => self.side_line(line, &raw)?,
            }
        }
    }
}

impl Table for GrblTable {
    type Error = GrblError;

    fn move_to(&mut self, azimuth_deg: f64, elevation_deg: f64) -> Result<(), GrblError> {
        self.target = Some(Pose::new(azimuth_deg, elevation_deg));
        self.in_position = false;
        self.command(&format!("G0 X{azimuth_deg:.4} Y{elevation_deg:.4}"))?;
        self.last_status = None;
        Ok(())
    }

    fn poll(&mut self) -> Result<Status, GrblError> {
        self.fresh = false;
        let due = self
            .last_status
            .is_none_or(|t| t.elapsed() >= STATUS_PERIOD);
        if due && !self.in_position {
            self.send_raw(b"?")?;
            self.last_status = Some(Instant::now());
            let start = Instant::now();
            // The report comes back within a few ms; read until it or a short timeout.
            while start.elapsed() < Duration::from_millis(100) {
                let Some(raw) = self.read_line(Duration::from_millis(100))? else {
                    break;
                };
                let line = parse_line(&raw);
                let was_status = matches!(line, GrblLine::Status { .. });
                match line {
                    GrblLine::Error(code) => {
                        return Err(GrblError::Rejected {
                            command: "?".to_string(),
                            code,
                        })
                    }
                    other => self.side_line(other, &raw)?,
                }
                if was_status {
                    break;
                }
            }
        } else {
            while let Some(raw) = self.read_line(Duration::ZERO)? {
                let line = parse_line(&raw);
                self.side_line(line, &raw)?;
            }
        }
        Ok(Status {
            pose: self.last_pose,
            in_position: self.in_position,
            fresh: self.fresh,
        })
    }

    fn stop(&mut self) -> Result<(), GrblError> {
        self.in_position = false;
        self.target = None;
        self.send_raw(b"!")
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn timeout_error(&self, waited_s: f64) -> GrblError {
        GrblError::Timeout {
            what: "in-position status",
            waited_s,
        }
    }

    fn ramp_deg(&mut self, rate_dps: f64) -> Result<f64, GrblError> {
        let max_dpm = self.positive_setting(110, "X max rate, °/min")?;
        let accel = self.positive_setting(120, "X acceleration, °/s²")?;
        let rate = rate_dps.abs();
        if rate * 60.0 > max_dpm {
            return Err(GrblError::Setting {
                setting: 110,
                what: "X max rate, °/min",
                reason: format!(
                    "{max_dpm} is below the carousel's {} °/min ({rate} °/s)",
                    rate * 60.0
                ),
            });
        }
        Ok(rate * rate / (2.0 * accel))
    }

    fn turn_to(&mut self, to_azimuth_deg: f64, rate_dps: f64) -> Result<(), GrblError> {
        let elevation = self
            .target
            .or(self.last_pose)
            .map_or(0.0, |p| p.elevation_deg);
        self.target = Some(Pose::new(to_azimuth_deg, elevation));
        self.in_position = false;
        let feed = rate_dps.abs() * 60.0;
        self.command(&format!(
            "G1 X{to_azimuth_deg:.4} Y{elevation:.4} F{feed:.4}"
        ))?;
        self.last_status = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_as_grbl_1_1_documents_them() {
        assert_eq!(parse_line("ok\r"), GrblLine::Ok);
        assert_eq!(parse_line("error:9"), GrblLine::Error(9));
        assert_eq!(parse_line("ALARM:1"), GrblLine::Alarm(1));
        assert_eq!(
            parse_line("Grbl 1.1h ['$' for help]"),
            GrblLine::Banner("Grbl 1.1h ['$' for help]".into())
        );
        assert_eq!(
            parse_line("[MSG:'$H'|'$X' to unlock]"),
            GrblLine::Message("'$H'|'$X' to unlock".into())
        );
        // The examples of the GRBL 1.1 interface documentation.
        assert_eq!(
            parse_line("<Idle|MPos:0.000,0.000,0.000|FS:0.0,0>"),
            GrblLine::Status {
                state: "Idle".into(),
                position: Some((0.0, 0.0))
            }
        );
        assert_eq!(
            parse_line("<Hold:0|MPos:5.000,-3.250,0.000|Bf:15,128|FS:0,0|WCO:0.000,0.000,0.000>"),
            GrblLine::Status {
                state: "Hold:0".into(),
                position: Some((5.0, -3.25))
            }
        );
        assert_eq!(
            parse_line("<Run|WPos:90.000,0.000,0.000|FS:500,0>"),
            GrblLine::Status {
                state: "Run".into(),
                position: Some((90.0, 0.0))
            }
        );
        assert!(matches!(
            parse_line("[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]"),
            GrblLine::Message(_)
        ));
    }

    #[test]
    fn errors_explain_the_code() {
        let e = GrblError::Alarm { code: 1 };
        assert!(e.to_string().contains("Hard limit"), "{e}");
        let e = GrblError::Rejected {
            command: "G0 X90 Y0".into(),
            code: 9,
        };
        assert!(e.to_string().contains("G-code lock"), "{e}");
        assert_eq!(super::super::Error::kind(&e), ErrorKind::Rejected);
    }
}
