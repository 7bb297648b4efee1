//! An indexing table turned by hand. A move writes the prompt
//! `turn to U2 (θ = 90°) and press Enter` to the given writer (the terminal) and the table is in
//! position when a line arrives on the given reader. The runner's `--settle` then runs before
//! the dwell starts. Lines are read on a thread of their own, so polling never blocks. A hand
//! cannot turn a carousel at a constant rate: [`Table::ramp_deg`] and [`Table::turn_to`] refuse
//! (`gyrocompass run` refuses a carousel cyclogram with `--table manual` before it starts).

use std::io::{BufRead, BufReader, Read, Write};
use std::sync::mpsc::{self, Receiver, TryRecvError};

use gyrocompass_pipeline::Cyclogram;

use super::{ErrorKind, Pose, Status, Table};

/// Errors of the manual table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManualTableError {
    /// The input ended (Ctrl-D, or a closed pipe) before the confirmation.
    #[error("manual table: the input ended before the operator confirmed the position")]
    InputClosed,
    /// The prompt could not be written.
    #[error("manual table: cannot write the prompt: {reason}")]
    Prompt {
        /// The cause.
        reason: String,
    },
    /// Not confirmed in time.
    #[error("manual table: no confirmation within {waited_s:.0} s")]
    Timeout {
        /// Time waited, s.
        waited_s: f64,
    },
    /// Asked to turn continuously (a carousel).
    #[error("manual table: a table turned by hand cannot turn continuously at a constant rate (a carousel needs --table sim or grbl:PATH)")]
    CannotTurn,
}

impl super::Error for ManualTableError {
    fn kind(&self) -> ErrorKind {
        match self {
            ManualTableError::InputClosed => ErrorKind::Aborted,
            ManualTableError::Prompt { .. } => ErrorKind::Link,
            ManualTableError::Timeout { .. } => ErrorKind::Timeout,
            ManualTableError::CannotTurn => ErrorKind::Rejected,
        }
    }
}

/// The manual table.
pub struct ManualTable {
    positions: Vec<(String, Pose)>,
    prompt: Box<dyn Write + Send>,
    lines: Receiver<Option<String>>,
    target: Option<Pose>,
    in_position: bool,
    closed: bool,
}

impl std::fmt::Debug for ManualTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ManualTable")
            .field("target", &self.target)
            .finish()
    }
}

/// The prompt for a position.
pub fn prompt_for(label: Option<&str>, pose: Pose) -> String {
    let angles = if pose.elevation_deg == 0.0 {
        format!("θ = {}°", pose.azimuth_deg)
    } else if pose.azimuth_deg == 0.0 {
        format!("elevation = {:+}°", pose.elevation_deg)
    } else {
        format!(
            "θ = {}°, elevation = {:+}°",
            pose.azimuth_deg, pose.elevation_deg
        )
    };
    match label {
        Some(l) => format!("turn to {l} ({angles}) and press Enter"),
        None => format!("turn to {angles} and press Enter"),
    }
}

impl ManualTable {
    /// A manual table for `cyclogram`'s positions (to name them in the prompt), prompting on
    /// `prompt` and reading confirmations from `input`.
    pub fn new(
        cyclogram: &Cyclogram,
        prompt: Box<dyn Write + Send>,
        input: Box<dyn Read + Send>,
    ) -> Self {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut reader = BufReader::new(input);
            loop {
                let mut line = String::new();
                match reader.read_line(&mut line) {
                    Ok(0) | Err(_) => {
                        let _ = tx.send(None);
                        return;
                    }
                    Ok(_) => {
                        if tx.send(Some(line)).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        let positions = cyclogram
            .labels()
            .iter()
            .zip(cyclogram.positions())
            .map(|(l, p)| (l.clone(), Pose::new(p.theta_deg, p.elevation_deg)))
            .collect();
        Self {
            positions,
            prompt,
            lines: rx,
            target: None,
            in_position: true,
            closed: false,
        }
    }
}

impl Table for ManualTable {
    type Error = ManualTableError;

    fn move_to(&mut self, azimuth_deg: f64, elevation_deg: f64) -> Result<(), ManualTableError> {
        let pose = Pose::new(azimuth_deg, elevation_deg);
        let label = self
            .positions
            .iter()
            .find(|(_, p)| *p == pose)
            .map(|(l, _)| l.as_str());
        // Confirmations typed before the prompt do not count.
        while let Ok(Some(_)) = self.lines.try_recv() {}
        let text = prompt_for(label, pose);
        writeln!(self.prompt, "{text}")
            .and_then(|()| self.prompt.flush())
            .map_err(|e| ManualTableError::Prompt {
                reason: e.to_string(),
            })?;
        self.target = Some(pose);
        self.in_position = false;
        Ok(())
    }

    fn poll(&mut self) -> Result<Status, ManualTableError> {
        if !self.in_position {
            match self.lines.try_recv() {
                Ok(Some(_)) => self.in_position = true,
                Ok(None) | Err(TryRecvError::Disconnected) => {
                    self.closed = true;
                }
                Err(TryRecvError::Empty) => {}
            }
            if self.closed && !self.in_position {
                return Err(ManualTableError::InputClosed);
            }
        }
        Ok(Status {
            pose: if self.in_position { self.target } else { None },
            in_position: self.in_position,
            fresh: self.in_position,
        })
    }

    fn stop(&mut self) -> Result<(), ManualTableError> {
        Ok(())
    }

    fn name(&self) -> &str {
        "manual"
    }

    fn timeout_error(&self, waited_s: f64) -> ManualTableError {
        ManualTableError::Timeout { waited_s }
    }

    fn ramp_deg(&mut self, _rate_dps: f64) -> Result<f64, ManualTableError> {
        Err(ManualTableError::CannotTurn)
    }

    fn turn_to(&mut self, _to_azimuth_deg: f64, _rate_dps: f64) -> Result<(), ManualTableError> {
        Err(ManualTableError::CannotTurn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn prompts_name_the_position() {
        assert_eq!(
            prompt_for(Some("U2"), Pose::new(90.0, 0.0)),
            "turn to U2 (θ = 90°) and press Enter"
        );
        assert_eq!(
            prompt_for(Some("U5"), Pose::new(0.0, 90.0)),
            "turn to U5 (elevation = +90°) and press Enter"
        );
        assert_eq!(
            prompt_for(None, Pose::new(45.0, 10.0)),
            "turn to θ = 45°, elevation = +10° and press Enter"
        );
    }

    #[test]
    fn waits_for_a_line_then_reports_end_of_input() {
        let out = Shared::default();
        let (mut tx, rx) = std::os::unix::net::UnixStream::pair().unwrap();
        let mut t = ManualTable::new(&Cyclogram::paper(), Box::new(out.clone()), Box::new(rx));
        t.move_to(90.0, 0.0).unwrap();
        assert_eq!(
            String::from_utf8(out.0.lock().unwrap().clone()).unwrap(),
            "turn to U2 (θ = 90°) and press Enter\n"
        );
        assert!(!t.poll().unwrap().in_position);
        tx.write_all(b"\n").unwrap();
        let mut ok = false;
        for _ in 0..200 {
            if t.poll().unwrap().in_position {
                ok = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(ok);
        t.move_to(0.0, -90.0).unwrap();
        drop(tx);
        let mut err = None;
        for _ in 0..200 {
            if let Err(e) = t.poll() {
                err = Some(e);
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(err, Some(ManualTableError::InputClosed));
        assert_eq!(t.turn_to(360.0, 6.0), Err(ManualTableError::CannotTurn));
        assert_eq!(t.ramp_deg(6.0), Err(ManualTableError::CannotTurn));
    }
}
