//! The campaign directory: `raw.csv` (every sample in the log contract, `docs/log-format.md`),
//! `events.jsonl` (typed events, one JSON object a line) and `results.json` (rewritten
//! atomically). Both journals are appended, flushed and `fsync`'d at least once a second, so a
//! `kill -9` loses at most the last second; [`Journal::open`] with resume cuts a partial last
//! line, finds the interrupted step from the events, and clears the labels of the interrupted
//! dwell's rows so the journal stays a valid log whose every labelled run is a whole dwell.

use std::fs::{File, OpenOptions};
use std::io::{self, BufRead, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use gyrocompass_io::log::columns;
use serde::{Deserialize, Serialize};

/// The journal's columns, in the log contract's names.
pub const RAW_COLUMNS: [&str; 7] = [
    columns::TIME_S,
    columns::RATE_DPH,
    columns::POSITION,
    columns::TABLE_AZIMUTH_DEG,
    columns::TABLE_ELEVATION_DEG,
    columns::RUN,
    columns::TEMPERATURE_C,
];
/// File names in the campaign directory.
pub const RAW_FILE: &str = "raw.csv";
/// The events file.
pub const EVENTS_FILE: &str = "events.jsonl";
/// The results file.
pub const RESULTS_FILE: &str = "results.json";
/// Longest time between two `fsync`s of the journals while writing.
pub const SYNC_PERIOD: Duration = Duration::from_secs(1);

/// A journal error, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// An I/O failure.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The directory holds a campaign and resume was not asked for.
    #[error("{path}: the directory is not empty (use --resume to continue its campaign)")]
    NotEmpty {
        /// The directory.
        path: PathBuf,
    },
    /// Resume was asked for but there is no journal.
    #[error("{path}: nothing to resume (no {RAW_FILE})")]
    NothingToResume {
        /// The directory.
        path: PathBuf,
    },
    /// A line of `events.jsonl` does not parse.
    #[error("{path}:{line}: bad event: {message}")]
    BadEvent {
        /// The file.
        path: PathBuf,
        /// Line number from 1.
        line: usize,
        /// The parser's message.
        message: String,
    },
}

fn io_err(path: &Path) -> impl Fn(io::Error) -> JournalError + '_ {
    move |source| JournalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// One journal row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row<'a> {
    /// Time, s.
    pub time_s: f64,
    /// Rate, °/h.
    pub rate_dph: f64,
    /// Dwell label, `None` while moving or settling.
    pub position: Option<&'a str>,
    /// Table reading θ, degrees (`None`: no reading).
    pub table_azimuth_deg: Option<f64>,
    /// Table reading of the elevation, degrees.
    pub table_elevation_deg: Option<f64>,
    /// Run (power-on) identifier.
    pub run: &'a str,
    /// Temperature, °C.
    pub temperature_c: Option<f64>,
}

/// The typed events of `events.jsonl` (field `event` names the variant, snake case).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The run started (or resumed).
    Started {
        /// Time, s.
        time_s: f64,
        /// The gyro URI.
        gyro: String,
        /// The table URI.
        table: String,
        /// How samples are stamped (see `gyro::timestamp`).
        time_source: String,
        /// Resumed from a previous run.
        resumed: bool,
    },
    /// A move was commanded.
    MoveStarted {
        /// Time, s.
        time_s: f64,
        /// Cycle from 1.
        cycle: u32,
        /// Step index in the cyclogram from 0.
        step: usize,
        /// Label.
        label: String,
        /// Target θ, degrees.
        azimuth_deg: f64,
        /// Target elevation, degrees.
        elevation_deg: f64,
    },
    /// The table reported in position.
    InPosition {
        /// Time, s.
        time_s: f64,
        /// Cycle.
        cycle: u32,
        /// Step.
        step: usize,
    },
    /// The dwell's first sample.
    DwellStarted {
        /// Time, s.
        time_s: f64,
        /// Cycle.
        cycle: u32,
        /// Step.
        step: usize,
        /// Label.
        label: String,
        /// Byte offset in `raw.csv` of the dwell's first row.
        raw_offset: u64,
    },
    /// The dwell is complete.
    DwellEnded {
        /// Time, s.
        time_s: f64,
        /// Cycle.
        cycle: u32,
        /// Step.
        step: usize,
        /// Label.
        label: String,
        /// Samples in the dwell.
        samples: u64,
    },
    /// The dwell was abandoned (gyro lost) and its rows unlabelled; the step is repeated.
    DwellAbandoned {
        /// Time, s.
        time_s: f64,
        /// Cycle.
        cycle: u32,
        /// Step.
        step: usize,
        /// Label.
        label: String,
        /// Why.
        reason: String,
    },
    /// Frames or samples dropped.
    Dropped {
        /// Time, s.
        time_s: f64,
        /// `bad-crc`, `lost`, `bad-line`, `invalid`.
        reason: String,
        /// How many.
        count: u32,
    },
    /// The gyro stream stopped.
    GyroLost {
        /// Time, s.
        time_s: f64,
        /// Why.
        reason: String,
    },
    /// The gyro is back.
    GyroReconnected {
        /// Time, s.
        time_s: f64,
        /// Failed attempts before.
        attempts: u32,
    },
    /// A table error stopped the run.
    TableError {
        /// Time, s.
        time_s: f64,
        /// The error kind.
        kind: crate::table::ErrorKind,
        /// The message.
        message: String,
    },
    /// A cycle's steps are complete.
    CycleEnded {
        /// Time, s.
        time_s: f64,
        /// Cycle.
        cycle: u32,
    },
    /// A cycle's result (the session's JSON for it).
    CycleResult {
        /// Time, s.
        time_s: f64,
        /// Cycle.
        cycle: u32,
        /// The result.
        result: serde_json::Value,
    },
    /// A stop request (SIGINT/SIGTERM) ended the run.
    Stopped {
        /// Time, s.
        time_s: f64,
    },
    /// All requested cycles are done.
    Finished {
        /// Time, s.
        time_s: f64,
    },
}

/// Where a resumed campaign continues.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResumePoint {
    /// Cycle from 1.
    pub cycle: u32,
    /// Step from 0.
    pub step: usize,
    /// Time of the last row kept, s (new rows continue after it).
    pub last_time_s: Option<f64>,
    /// True when a dwell was interrupted (it is measured again).
    pub interrupted_dwell: bool,
}

/// The open journals.
pub struct Journal {
    dir: PathBuf,
    raw: BufWriter<File>,
    raw_offset: u64,
    events: BufWriter<File>,
    last_sync: Instant,
    flush_period: Duration,
    last_flush: Instant,
    echo: Option<Box<dyn Write + Send>>,
    line: String,
}

impl std::fmt::Debug for Journal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Journal")
            .field("dir", &self.dir)
            .field("raw_offset", &self.raw_offset)
            .finish()
    }
}

/// Cuts a partial last line (no final newline) off `path`; returns the new length.
fn cut_partial_line(path: &Path) -> Result<u64, JournalError> {
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .map_err(io_err(path))?;
    let len = f.metadata().map_err(io_err(path))?.len();
    let mut keep = len;
    let chunk = 4096u64;
    let mut buf = vec![0u8; chunk as usize];
    while keep > 0 {
        let start = keep.saturating_sub(chunk);
        f.seek(SeekFrom::Start(start)).map_err(io_err(path))?;
        let n = (keep - start) as usize;
        f.read_exact(&mut buf[..n]).map_err(io_err(path))?;
        if keep == len && buf[n - 1] == b'\n' {
            break;
        }
        if let Some(i) = buf[..n].iter().rposition(|&b| b == b'\n') {
            keep = start + i as u64 + 1;
            break;
        }
        keep = start;
    }
    if keep != len {
        f.set_len(keep).map_err(io_err(path))?;
        f.sync_all().map_err(io_err(path))?;
    }
    Ok(keep)
}

/// Clears the `position` field of every row of `path` from byte `offset` on.
fn unlabel_from(path: &Path, offset: u64) -> Result<(), JournalError> {
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .map_err(io_err(path))?;
    f.seek(SeekFrom::Start(offset)).map_err(io_err(path))?;
    let mut tail = String::new();
    f.read_to_string(&mut tail).map_err(io_err(path))?;
    let mut out = String::with_capacity(tail.len());
    for line in tail.split_inclusive('\n') {
        let mut fields: Vec<&str> = line.trim_end_matches('\n').split(',').collect();
        if fields.len() > 2 {
            fields[2] = "";
        }
        out.push_str(&fields.join(","));
        if line.ends_with('\n') {
            out.push('\n');
        }
    }
    f.set_len(offset).map_err(io_err(path))?;
    f.seek(SeekFrom::Start(offset)).map_err(io_err(path))?;
    f.write_all(out.as_bytes()).map_err(io_err(path))?;
    f.sync_all().map_err(io_err(path))
}

/// Reads the events of a journal (a partial last line must have been cut).
pub fn read_events(path: &Path) -> Result<Vec<Event>, JournalError> {
    let f = File::open(path).map_err(io_err(path))?;
    let mut events = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(io_err(path))?;
        if line.trim().is_empty() {
            continue;
        }
        events.push(
            serde_json::from_str(&line).map_err(|e| JournalError::BadEvent {
                path: path.to_path_buf(),
                line: i + 1,
                message: e.to_string(),
            })?,
        );
    }
    Ok(events)
}

/// The last time in a raw journal, s.
fn last_time(path: &Path) -> Result<Option<f64>, JournalError> {
    let f = File::open(path).map_err(io_err(path))?;
    let mut last = None;
    for line in BufReader::new(f).lines() {
        let line = line.map_err(io_err(path))?;
        if let Some(t) = line.split(',').next().and_then(|t| t.parse::<f64>().ok()) {
            last = Some(t);
        }
    }
    Ok(last)
}

/// Where to continue after these events, for a cyclogram of `steps` steps; and the raw offset
/// of an interrupted dwell.
pub fn resume_point(events: &[Event], steps: usize) -> (u32, usize, Option<u64>) {
    let mut next = (1u32, 0usize);
    let mut open: Option<u64> = None;
    for e in events {
        match e {
            Event::DwellStarted {
                cycle,
                step,
                raw_offset,
                ..
            } => {
                next = (*cycle, *step);
                open = Some(*raw_offset);
            }
            Event::DwellEnded { cycle, step, .. } => {
                open = None;
                next = if step + 1 >= steps {
                    (cycle + 1, 0)
                } else {
                    (*cycle, step + 1)
                };
            }
            Event::DwellAbandoned { .. } => open = None,
            _ => {}
        }
    }
    (next.0, next.1, open)
}

impl Journal {
    /// Creates the journals in `dir` (made if missing; refused if it holds files unless
    /// `resume`), or reopens them for a resume. Returns the resume point when resuming.
    ///
    /// # Errors
    /// [`JournalError`].
    pub fn open(
        dir: &Path,
        resume: bool,
        steps: usize,
    ) -> Result<(Journal, Option<ResumePoint>), JournalError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let raw_path = dir.join(RAW_FILE);
        let events_path = dir.join(EVENTS_FILE);
        let mut point = None;
        if resume {
            if !raw_path.exists() {
                return Err(JournalError::NothingToResume {
                    path: dir.to_path_buf(),
                });
            }
            cut_partial_line(&raw_path)?;
            if events_path.exists() {
                cut_partial_line(&events_path)?;
            }
            let events = if events_path.exists() {
                read_events(&events_path)?
            } else {
                Vec::new()
            };
            let (cycle, step, open) = resume_point(&events, steps);
            if let Some(offset) = open {
                let len = std::fs::metadata(&raw_path)
                    .map_err(io_err(&raw_path))?
                    .len();
                if offset <= len {
                    unlabel_from(&raw_path, offset)?;
                }
            }
            point = Some(ResumePoint {
                cycle,
                step,
                last_time_s: last_time(&raw_path)?,
                interrupted_dwell: open.is_some(),
            });
        } else if std::fs::read_dir(dir)
            .map_err(io_err(dir))?
            .next()
            .is_some()
        {
            return Err(JournalError::NotEmpty {
                path: dir.to_path_buf(),
            });
        }
        let raw_file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&raw_path)
            .map_err(io_err(&raw_path))?;
        let events_file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&events_path)
            .map_err(io_err(&events_path))?;
        let raw_offset = raw_file.metadata().map_err(io_err(&raw_path))?.len();
        let mut j = Journal {
            dir: dir.to_path_buf(),
            raw: BufWriter::new(raw_file),
            raw_offset,
            events: BufWriter::new(events_file),
            last_sync: Instant::now(),
            flush_period: SYNC_PERIOD,
            last_flush: Instant::now(),
            echo: None,
            line: String::new(),
        };
        if raw_offset == 0 {
            let header = format!("{}\n", RAW_COLUMNS.join(","));
            j.raw
                .write_all(header.as_bytes())
                .map_err(io_err(&raw_path))?;
            j.raw_offset += header.len() as u64;
            j.sync()?;
        }
        Ok((j, point))
    }

    /// Hands the rows to the operating system at least every `period` of host time (a `kill -9`
    /// loses only what was not handed over; a power cut, what was not `fsync`'d, at most
    /// [`SYNC_PERIOD`]). `gyrocompass run --speed X` sets `SYNC_PERIOD / X`, so the loss stays
    /// within one second of instrument time. Never longer than [`SYNC_PERIOD`].
    pub fn set_flush_period(&mut self, period: Duration) {
        self.flush_period = period.min(SYNC_PERIOD);
    }

    /// Also writes every event line to `echo` (`gyrocompass run --jsonl`: standard output).
    pub fn set_echo(&mut self, echo: Box<dyn Write + Send>) {
        self.echo = Some(echo);
    }

    /// The campaign directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Bytes in `raw.csv` so far (the offset of the next row).
    pub fn raw_offset(&self) -> u64 {
        self.raw_offset
    }

    /// Appends a row (syncing if the last sync is a second old).
    ///
    /// # Errors
    /// The write failed.
    pub fn row(&mut self, row: &Row<'_>) -> Result<(), JournalError> {
        use std::fmt::Write as _;
        self.line.clear();
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let _ = writeln!(
            self.line,
            "{},{},{},{},{},{},{}",
            row.time_s,
            row.rate_dph,
            row.position.unwrap_or(""),
            opt(row.table_azimuth_deg),
            opt(row.table_elevation_deg),
            row.run,
            opt(row.temperature_c)
        );
        let path = self.dir.join(RAW_FILE);
        self.raw
            .write_all(self.line.as_bytes())
            .map_err(io_err(&path))?;
        self.raw_offset += self.line.len() as u64;
        self.tick()
    }

    /// Appends an event (flushed to the OS at once; synced with the rows).
    ///
    /// # Errors
    /// The write failed.
    pub fn event(&mut self, event: &Event) -> Result<(), JournalError> {
        let path = self.dir.join(EVENTS_FILE);
        let mut text =
            serde_json::to_string(event).map_err(|e| io_err(&path)(io::Error::other(e)))?;
        text.push('\n');
        self.events
            .write_all(text.as_bytes())
            .map_err(io_err(&path))?;
        self.events.flush().map_err(io_err(&path))?;
        if let Some(echo) = &mut self.echo {
            // The echo is a view: a closed standard output does not stop the journal.
            if echo
                .write_all(text.as_bytes())
                .and_then(|()| echo.flush())
                .is_err()
            {
                self.echo = None;
            }
        }
        self.tick()
    }

    /// Syncs if the last sync is [`SYNC_PERIOD`] old, else hands the rows to the OS if the last
    /// flush is the flush period old (call it when idle too).
    ///
    /// # Errors
    /// The sync failed.
    pub fn tick(&mut self) -> Result<(), JournalError> {
        if self.last_sync.elapsed() >= SYNC_PERIOD {
            self.sync()?;
        } else if self.last_flush.elapsed() >= self.flush_period {
            let raw = self.dir.join(RAW_FILE);
            self.raw.flush().map_err(io_err(&raw))?;
            self.last_flush = Instant::now();
        }
        Ok(())
    }

    /// Flushes and `fsync`s both journals now.
    ///
    /// # Errors
    /// The sync failed.
    pub fn sync(&mut self) -> Result<(), JournalError> {
        let raw = self.dir.join(RAW_FILE);
        let ev = self.dir.join(EVENTS_FILE);
        self.raw.flush().map_err(io_err(&raw))?;
        self.raw.get_ref().sync_data().map_err(io_err(&raw))?;
        self.events.flush().map_err(io_err(&ev))?;
        self.events.get_ref().sync_data().map_err(io_err(&ev))?;
        self.last_sync = Instant::now();
        self.last_flush = self.last_sync;
        Ok(())
    }

    /// Clears the labels of the rows from `offset` (an abandoned dwell's first row) on.
    ///
    /// # Errors
    /// The rewrite failed.
    pub fn unlabel_from(&mut self, offset: u64) -> Result<(), JournalError> {
        self.sync()?;
        unlabel_from(&self.dir.join(RAW_FILE), offset)
    }

    /// Writes `results.json` atomically: a temporary file in the same directory, `fsync`, then
    /// rename over the old one, so a reader sees the old or the new file, never a mix.
    ///
    /// # Errors
    /// The write or the rename failed.
    pub fn write_results<T: Serialize>(&self, results: &T) -> Result<(), JournalError> {
        write_atomic(&self.dir.join(RESULTS_FILE), results)
    }
}

/// Writes `value` as pretty JSON to `path` atomically (temp file + rename).
///
/// # Errors
/// The write or the rename failed.
pub fn write_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), JournalError> {
    let tmp = path.with_extension("json.tmp");
    let text =
        serde_json::to_string_pretty(value).map_err(|e| io_err(path)(io::Error::other(e)))?;
    let mut f = File::create(&tmp).map_err(io_err(&tmp))?;
    f.write_all(text.as_bytes()).map_err(io_err(&tmp))?;
    f.write_all(b"\n").map_err(io_err(&tmp))?;
    f.sync_all().map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))?;
    if let Some(dir) = path.parent() {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, label: Option<&str>) -> Row<'_> {
        Row {
            time_s: t,
            rate_dph: -28.5,
            position: label,
            table_azimuth_deg: Some(0.0),
            table_elevation_deg: Some(0.0),
            run: "1",
            temperature_c: None,
        }
    }

    #[test]
    fn refuses_a_non_empty_directory_and_writes_the_contract_header() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("x"), "").unwrap();
        assert!(matches!(
            Journal::open(dir.path(), false, 8),
            Err(JournalError::NotEmpty { .. })
        ));
        let d2 = dir.path().join("c");
        let (mut j, p) = Journal::open(&d2, false, 8).unwrap();
        assert_eq!(p, None);
        j.row(&row(0.5, Some("U1"))).unwrap();
        j.sync().unwrap();
        let text = std::fs::read_to_string(d2.join(RAW_FILE)).unwrap();
        assert_eq!(
            text,
            "time_s,rate_dph,position,table_azimuth_deg,table_elevation_deg,run,temperature_c\n0.5,-28.5,U1,0,0,1,\n"
        );
    }

    #[test]
    fn resume_cuts_the_partial_line_and_unlabels_the_interrupted_dwell() {
        let dir = tempfile::tempdir().unwrap();
        let (mut j, _) = Journal::open(dir.path(), false, 8).unwrap();
        let started = j.raw_offset();
        j.event(&Event::DwellStarted {
            time_s: 0.5,
            cycle: 1,
            step: 0,
            label: "U1".into(),
            raw_offset: started,
        })
        .unwrap();
        j.row(&row(0.5, Some("U1"))).unwrap();
        j.event(&Event::DwellEnded {
            time_s: 0.5,
            cycle: 1,
            step: 0,
            label: "U1".into(),
            samples: 1,
        })
        .unwrap();
        j.row(&row(1.5, None)).unwrap();
        let off = j.raw_offset();
        j.event(&Event::DwellStarted {
            time_s: 2.5,
            cycle: 1,
            step: 1,
            label: "U2".into(),
            raw_offset: off,
        })
        .unwrap();
        j.row(&row(2.5, Some("U2"))).unwrap();
        j.row(&row(3.5, Some("U2"))).unwrap();
        j.sync().unwrap();
        drop(j);
        // A kill -9 in the middle of a row and of an event.
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.path().join(RAW_FILE))
            .unwrap();
        f.write_all(b"4.5,-28").unwrap();
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.path().join(EVENTS_FILE))
            .unwrap();
        f.write_all(b"{\"event\":\"dwe").unwrap();
        let (_, p) = Journal::open(dir.path(), true, 8).unwrap();
        assert_eq!(
            p,
            Some(ResumePoint {
                cycle: 1,
                step: 1,
                last_time_s: Some(3.5),
                interrupted_dwell: true
            })
        );
        let text = std::fs::read_to_string(dir.path().join(RAW_FILE)).unwrap();
        let labels: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap())
            .collect();
        assert_eq!(labels, vec!["U1", "", "", ""]);
        assert!(text.ends_with("3.5,-28.5,,0,0,1,\n"));
    }

    #[test]
    fn resume_after_the_last_step_goes_to_the_next_cycle() {
        let ev = vec![Event::DwellEnded {
            time_s: 1.0,
            cycle: 2,
            step: 7,
            label: "U1".into(),
            samples: 120,
        }];
        assert_eq!(resume_point(&ev, 8), (3, 0, None));
    }

    #[test]
    fn results_are_replaced_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(RESULTS_FILE);
        write_atomic(&p, &serde_json::json!({"cycles": 1})).unwrap();
        write_atomic(&p, &serde_json::json!({"cycles": 2})).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(v["cycles"], 2);
        assert!(!dir.path().join("results.json.tmp").exists());
    }
}
