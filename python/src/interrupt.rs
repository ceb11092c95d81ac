//! Long calls that answer Ctrl-C. The work runs on a thread of its own
//! while the calling thread waits for it in slices of at most
//! [`SLICE`], the GIL released during each, and runs Python's signal
//! handlers between them (`py.check_signals()`: on the main thread, where
//! SIGINT's handler raises `KeyboardInterrupt`). When a handler raises:
//!
//! - [`wait`] sets the library's stop flag and waits for the work to end —
//!   a batch in flight stops between lane groups (CPU) or dispatches (GPU),
//!   a tune at its last checkpoint — so the object it used is idle and
//!   usable when the exception reaches Python;
//! - [`wait_detached`] (work with nothing to stop and nothing to leave
//!   half-written: `simulate`) returns at once and lets the thread finish
//!   on its own, its result dropped.

use crate::errors::Failure;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::Duration;

/// The longest the caller goes without looking at Python's signals.
pub const SLICE: Duration = Duration::from_millis(100);

/// What the stop flag is set to: the signal a handler answered (the
/// library's `Interrupted` carries it; the result is dropped anyway).
const SIGINT: usize = 2;

/// Waits for `rx` in slices; Err(handler's exception) when a signal
/// handler raised, Ok(None) when the worker went away without a result.
fn slices<T: Send>(py: Python<'_>, mut rx: Receiver<T>) -> (Receiver<T>, PyResult<Option<T>>) {
    loop {
        let (r, back) = py.detach(move || {
            let r = rx.recv_timeout(SLICE);
            (r, rx)
        });
        rx = back;
        match r {
            Ok(v) => return (rx, Ok(Some(v))),
            Err(RecvTimeoutError::Disconnected) => return (rx, Ok(None)),
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    return (rx, Err(e));
                }
            }
        }
    }
}

fn lost() -> PyErr {
    Failure::Panic("the worker thread ended without a result".into()).into()
}

/// Runs `work` on a scoped thread and waits as the module explains; on a
/// signal sets `stop` (when given) and waits for the work to end before
/// raising the handler's exception.
pub fn wait<T: Send>(
    py: Python<'_>,
    stop: Option<&AtomicUsize>,
    work: impl FnOnce() -> Result<T, Failure> + Send,
) -> PyResult<T> {
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel();
        s.spawn(move || {
            let _ = tx.send(work());
        });
        let (rx, got) = slices(py, rx);
        match got {
            Ok(Some(r)) => Ok(r?),
            Ok(None) => Err(lost()),
            Err(signal) => {
                if let Some(f) = stop {
                    f.store(SIGINT, Ordering::SeqCst);
                }
                // The work's own outcome (most often "interrupted") is
                // dropped: the handler's exception is the answer.
                let _ = py.detach(move || rx.recv());
                Err(signal)
            }
        }
    })
}

/// Runs `work` on a thread of its own and waits as the module explains; on
/// a signal raises the handler's exception at once, the thread left to
/// finish with its result dropped.
pub fn wait_detached<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce() -> Result<T, Failure> + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("quadtune".into())
        .spawn(move || {
            let _ = tx.send(work());
        })
        .map_err(|e| Failure::Runtime(format!("cannot start a worker thread: {e}")))?;
    match slices(py, rx).1 {
        Ok(Some(r)) => Ok(r?),
        Ok(None) => Err(lost()),
        Err(signal) => Err(signal),
    }
}
