//! The work of a call runs on a worker thread with the GIL released; the calling thread waits
//! for it and, every [`POLL`], takes the GIL to run Python's signal handlers, so that Ctrl-C
//! (`KeyboardInterrupt`) ends the wait.
//!
//! [`run`] hands the worker a stop flag that the streaming calls (`process`, `simulate`) check
//! every few thousand samples: they stop within milliseconds. [`run_owned`] is for work without
//! such a point (the Allan analysis): the call returns at once and the worker, which owns its
//! data, runs to its end in the background and its result is dropped.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::Duration;

use pyo3::panic::PanicException;
use pyo3::prelude::*;

/// How often the waiting thread looks at the signals.
const POLL: Duration = Duration::from_millis(50);

/// Samples between two looks at the stop flag in a streaming loop.
pub const STOP_CHECK_SAMPLES: u64 = 1 << 14;

/// The message of the error a stopped loop returns (replaced by `KeyboardInterrupt`).
pub const STOPPED: &str = "interrupted";

/// Waits for `rx`, running the signal handlers every [`POLL`]; on a Python exception sets `stop`.
fn wait<T>(rx: &Receiver<T>, stop: &AtomicBool) -> PyResult<Option<T>> {
    loop {
        match rx.recv_timeout(POLL) {
            Ok(v) => return Ok(Some(v)),
            Err(RecvTimeoutError::Disconnected) => return Ok(None),
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    stop.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
        }
    }
}

/// Runs `work` on a scoped worker thread without the GIL; `work` should return soon after the
/// flag it is given is set. A signal handler's exception (Ctrl-C) is returned once the worker
/// has stopped.
pub fn run<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&AtomicBool) -> T + Send,
{
    let stop = AtomicBool::new(false);
    py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = channel();
            let stop = &stop;
            let worker = scope.spawn(move || {
                // A closed channel only means the caller stopped waiting.
                let _ = tx.send(work(stop));
            });
            let waited = wait(&rx, stop);
            match waited {
                Ok(Some(v)) => Ok(v),
                Ok(None) => match worker.join() {
                    Err(panic) => std::panic::resume_unwind(panic),
                    Ok(()) => Err(PanicException::new_err(
                        "the worker thread ended without a result",
                    )),
                },
                Err(e) => {
                    // Wait for the worker to see the flag: it borrows the caller's data.
                    let _ = worker.join();
                    Err(e)
                }
            }
        })
    })
}

/// Runs `work`, which owns its data, on a detached thread without the GIL. On Ctrl-C the call
/// returns `KeyboardInterrupt` at once; the worker finishes in the background.
pub fn run_owned<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> T + Send + 'static,
{
    let stop = AtomicBool::new(false);
    py.detach(|| {
        let (tx, rx) = channel();
        let worker = std::thread::spawn(move || {
            let _ = tx.send(work());
        });
        match wait(&rx, &stop)? {
            Some(v) => Ok(v),
            None => match worker.join() {
                Err(panic) => std::panic::resume_unwind(panic),
                Ok(()) => Err(PanicException::new_err(
                    "the worker thread ended without a result",
                )),
            },
        }
    })
}
