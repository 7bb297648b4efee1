//! The threads that format and write a log beside the simulation.
//!
//! A 24-hour 1 kHz log is 8.6·10⁷ rows: making them, formatting them and the kernel's copy
//! into the page cache cost about the same order each (BENCHMARKS.md, `simulate`). The
//! simulating thread hands blocks of rows to a [`FormatThread`], which formats them into a
//! [`crate::writer::CsvSink`] whose full buffers a [`WriteThread`] writes: three stages on the
//! two cores instead of one. Every hand-over is a bounded channel (at most [`QUEUED`] blocks
//! waiting, so memory stays a few MB), blocks come back empty to be reused, and the bytes and
//! their order are those of doing everything in the simulating thread.

use std::io::Write;
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use crate::csv_format::OutBuf;
use crate::engine::{Row, Sink};
use crate::SimError;

/// Blocks waiting for a thread at most; one more is being worked on, one filled.
const QUEUED: usize = 2;

/// Rows in a block handed to the formatter (about 0.6 MB).
const BLOCK_ROWS: usize = 8192;

/// A row as the formatter receives it: the label as its index in the formatter's table.
#[derive(Debug, Clone, Copy)]
struct QueuedRow {
    time_s: f64,
    rate_dph: f64,
    counts: Option<i64>,
    label: Option<u32>,
    table_azimuth_deg: f64,
    table_elevation_deg: f64,
    temperature_c: f64,
    power_on: u32,
}

/// Rows for the formatter, and the labels first seen in them (appended to its table).
#[derive(Debug, Default)]
struct Block {
    rows: Vec<QueuedRow>,
    new_labels: Vec<String>,
}

/// The formatter thread of one log: rows in, formatted and written by the sink it owns.
pub(crate) struct FormatThread {
    block: Block,
    full: Option<SyncSender<Block>>,
    empty: Receiver<Block>,
    handle: Option<JoinHandle<Result<(), SimError>>>,
    /// The labels the formatter knows, in the order it learnt them.
    labels: Vec<String>,
    /// Address and length of the last label seen, and its index: the engine hands out the
    /// cyclogram's own strings, so the same address is the same label.
    last_label: Option<((usize, usize), u32)>,
}

impl FormatThread {
    /// Starts the thread that formats rows into `sink` and finishes it at the end.
    ///
    /// # Errors
    /// The operating system's, when it cannot start a thread.
    pub(crate) fn spawn<S>(sink: S) -> std::io::Result<Self>
    where
        S: Sink + Finish + Send + 'static,
    {
        let (full, full_rx) = sync_channel::<Block>(QUEUED);
        let (empty_tx, empty) = channel();
        let handle = std::thread::Builder::new()
            .name("log-formatter".into())
            .spawn(move || {
                let mut sink = sink;
                let mut labels: Vec<String> = Vec::new();
                for mut block in full_rx {
                    labels.append(&mut block.new_labels);
                    for r in &block.rows {
                        sink.row(&Row {
                            time_s: r.time_s,
                            rate_dph: r.rate_dph,
                            counts: r.counts,
                            label: r
                                .label
                                .and_then(|i| labels.get(i as usize))
                                .map(String::as_str),
                            table_azimuth_deg: r.table_azimuth_deg,
                            table_elevation_deg: r.table_elevation_deg,
                            temperature_c: r.temperature_c,
                            power_on: r.power_on,
                        })?;
                    }
                    block.rows.clear();
                    // The simulation may have finished: then nobody reuses the block.
                    let _ = empty_tx.send(block);
                }
                sink.finish()
            })?;
        Ok(Self {
            block: Block {
                rows: Vec::with_capacity(BLOCK_ROWS),
                new_labels: Vec::new(),
            },
            full: Some(full),
            empty,
            handle: Some(handle),
            labels: Vec::new(),
            last_label: None,
        })
    }

    /// The index of `label` in the formatter's table, added to the block when new.
    #[inline]
    fn label_index(&mut self, label: &str) -> u32 {
        let key = (label.as_ptr() as usize, label.len());
        if let Some((k, i)) = self.last_label {
            if k == key {
                return i;
            }
        }
        let i = match self.labels.iter().position(|l| l == label) {
            Some(i) => i,
            None => {
                self.labels.push(label.to_string());
                self.block.new_labels.push(label.to_string());
                self.labels.len() - 1
            }
        } as u32;
        self.last_label = Some((key, i));
        i
    }

    /// Queues one row; hands the block over when it is full.
    ///
    /// # Errors
    /// The formatter's error (a write error) once it has stopped on one.
    #[inline]
    pub(crate) fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        let label = row.label.map(|l| self.label_index(l));
        self.block.rows.push(QueuedRow {
            time_s: row.time_s,
            rate_dph: row.rate_dph,
            counts: row.counts,
            label,
            table_azimuth_deg: row.table_azimuth_deg,
            table_elevation_deg: row.table_elevation_deg,
            temperature_c: row.temperature_c,
            power_on: row.power_on,
        });
        if self.block.rows.len() >= BLOCK_ROWS {
            self.send()?;
        }
        Ok(())
    }

    fn send(&mut self) -> Result<(), SimError> {
        let spare = self.empty.try_recv().unwrap_or_else(|_| Block {
            rows: Vec::with_capacity(BLOCK_ROWS),
            new_labels: Vec::new(),
        });
        let block = std::mem::replace(&mut self.block, spare);
        let sent = self.full.as_ref().map(|full| full.send(block));
        match sent {
            Some(Ok(())) => Ok(()),
            // The thread has ended: only an error ends it early.
            _ => Err(self.stop().err().unwrap_or_else(stopped)),
        }
    }

    /// Formats and writes every row queued, finishes the sink and waits for it.
    ///
    /// # Errors
    /// The formatter's or the sink's error.
    pub(crate) fn finish(mut self) -> Result<(), SimError> {
        if !self.block.rows.is_empty() || !self.block.new_labels.is_empty() {
            self.send()?;
        }
        self.stop()
    }

    fn stop(&mut self) -> Result<(), SimError> {
        self.full = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(panicked()),
            None => Err(stopped()),
        }
    }
}

/// A sink that ends by flushing (a [`crate::writer::CsvSink`] into its file).
pub(crate) trait Finish {
    /// Flushes everything.
    ///
    /// # Errors
    /// A write error.
    fn finish(self) -> Result<(), SimError>;
}

fn stopped() -> SimError {
    SimError::write(std::io::Error::other("the log writer stopped"))
}

fn panicked() -> SimError {
    SimError::write(std::io::Error::other("the log writer panicked"))
}

/// The writer thread of one output.
pub(crate) struct WriteThread<W> {
    full: Option<SyncSender<(Vec<u8>, usize)>>,
    empty: Receiver<Vec<u8>>,
    handle: Option<JoinHandle<std::io::Result<W>>>,
}

impl<W: Write + Send + 'static> WriteThread<W> {
    /// Starts the thread that writes into `out`.
    ///
    /// # Errors
    /// The operating system's, when it cannot start a thread.
    pub(crate) fn spawn(out: W) -> std::io::Result<Self> {
        let (full, full_rx) = sync_channel::<(Vec<u8>, usize)>(QUEUED);
        let (empty_tx, empty) = channel();
        let handle = std::thread::Builder::new()
            .name("log-writer".into())
            .spawn(move || {
                let mut out = out;
                for (block, len) in full_rx {
                    out.write_all(&block[..len])?;
                    // The simulation may have finished: then nobody reuses the buffer.
                    let _ = empty_tx.send(block);
                }
                out.flush()?;
                Ok(out)
            })?;
        Ok(Self {
            full: Some(full),
            empty,
            handle: Some(handle),
        })
    }
}

impl<W> WriteThread<W> {
    /// Hands the bytes of `buf` to the thread and gives `buf` an empty buffer of the same size.
    ///
    /// # Errors
    /// [`SimError::Write`] when the thread stopped on a write error (that error).
    pub(crate) fn send(&mut self, buf: &mut OutBuf) -> Result<(), SimError> {
        let spare = self
            .empty
            .try_recv()
            .unwrap_or_else(|_| vec![0; buf.capacity()]);
        let block = buf.swap(spare);
        let sent = self.full.as_ref().map(|full| full.send(block));
        match sent {
            Some(Ok(())) => Ok(()),
            // The thread has ended: only a write error ends it early.
            _ => Err(self.stop().err().unwrap_or_else(stopped)),
        }
    }

    /// Waits for every buffer to be written and returns the output, flushed.
    ///
    /// # Errors
    /// [`SimError::Write`] with the thread's write error.
    pub(crate) fn finish(mut self) -> Result<W, SimError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<W, SimError> {
        self.full = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(Ok(out))) => Ok(out),
            Some(Ok(Err(e))) => Err(SimError::write(e)),
            Some(Err(_)) => Err(panicked()),
            None => Err(stopped()),
        }
    }
}
