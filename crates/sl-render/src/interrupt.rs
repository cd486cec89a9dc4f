//! Ctrl-C (SIGINT, SIGTERM): a process-wide flag that the tile loop and the
//! pipeline check, so an interrupted render stops between tiles and returns
//! an error *before* any output is written — an existing output is never
//! replaced by a partial image, and no temporary file is left behind.
//!
//! Only the `secondlight` binary installs a signal handler (one that calls
//! [`request`]); a library user keeps the default signal behaviour and may
//! call [`request`] to cancel a render from another thread.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks the running render to stop (what the handler does).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for.
#[inline]
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Err` naming the interruption once a stop was asked for.
pub fn check() -> Result<(), String> {
    if requested() {
        Err("interrupted (Ctrl-C): the render stopped before writing any output; existing outputs are unchanged".into())
    } else {
        Ok(())
    }
}
