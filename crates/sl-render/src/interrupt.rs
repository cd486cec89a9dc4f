//! Ctrl-C (SIGINT, SIGTERM): a process-wide flag that the tile loop, the
//! cache passes and the pipeline check, so an interrupted render stops
//! between tiles and returns [`RenderError::Interrupted`] *before* any
//! output is written — an existing output is never replaced by a partial
//! image, and no temporary file is left behind. Callers branch on that
//! variant (the binary exits with 130), not on the flag.
//!
//! Pass 1 lives in the library crates, which know no driver: the pipeline
//! lends them this flag as an `sl_photon::Cancel` ([`cancel`]), which photon
//! tracing reads per block of photons and `PhotonPass::build_until` before
//! each later stage, so a stop during pass 1 is noticed there, not after
//! it.
//!
//! Only the `secondlight` binary installs a signal handler (one that calls
//! [`request`]); a library user keeps the default signal behaviour and may
//! call [`request`] to cancel a render from another thread.
//!
//! A request stays raised until [`reset`]: every render and batch job
//! started after it stops at once, so a Ctrl-C between two jobs of a batch
//! still stops the batch. A library user who cancelled one render and wants
//! to start another calls [`reset`] first; the binary never does (it exits).

use crate::error::{Partial, RenderError};
use sl_photon::{Cancel, Cancelled};
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks the running render to stop (what the handler does).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Lowers the flag [`request`] raised, so the next render runs: for a
/// library user who cancelled one render and starts another in the same
/// process. Call it only when no render is running, or that render may miss
/// the stop.
pub fn reset() {
    REQUESTED.store(false, Ordering::SeqCst);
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

/// The flag as pass 1's stop ([`sl_photon::Cancel`]).
pub fn cancel() -> Cancel<'static> {
    Cancel::on(&REQUESTED)
}

/// Pass 1 stopped by [`cancel`] is an interrupt that kept nothing.
impl From<Cancelled> for RenderError {
    fn from(_: Cancelled) -> Self {
        RenderError::Interrupted {
            partial: Partial::Nothing,
        }
    }
}
