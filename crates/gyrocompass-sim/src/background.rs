//! The thread that writes a log's full buffers while the simulation fills the next one.
//!
//! Writing 2.4 GB into the page cache costs the kernel 0.5–3 CPU-seconds (BENCHMARKS.md,
//! `simulate`), spent inside `write` in the calling thread; on a thread of its own it runs
//! beside the simulation and the formatting. Buffers go over a bounded channel (at most
//! [`QUEUED`] waiting, so memory stays a few MB) and come back empty to be reused; the bytes
//! and their order are those of writing in place.
//!
//! Formatting on a second thread too (rows handed over in blocks of 8192) was tried and
//! measured slower on the shared two-core machine: more CPU time (every row crosses between
//! the cores) and no shorter wall time under load (BENCHMARKS.md).

use std::io::Write;
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use crate::csv_format::OutBuf;
use crate::SimError;

/// Full buffers waiting for the writer at most; one more is being written, one filled.
const QUEUED: usize = 2;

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
