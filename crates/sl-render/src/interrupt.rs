//! Ctrl-C (SIGINT, SIGTERM): a process-wide flag that the tile loop, the
//! cache passes and the pipeline check, so an interrupted render stops
//! between tiles and returns [`RenderError::Interrupted`] *before* any
//! output is written — an existing output is never replaced by a partial
//! image, and no temporary file is left behind. Callers branch on that
//! variant (the binary exits with 130), not on the flag.
//!
//! Only the `secondlight` binary installs a signal handler (one that calls
//! [`request`]); a library user keeps the default signal behaviour and may
//! call [`request`] to cancel a render from another thread.

use crate::error::{Partial, RenderError};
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

/// [`RenderError::Interrupted`] once a stop was asked for.
pub fn check() -> Result<(), RenderError> {
    if requested() {
        Err(RenderError::Interrupted {
            partial: Partial::Nothing,
        })
    } else {
        Ok(())
    }
}
