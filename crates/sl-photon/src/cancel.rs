//! Cancelling pass 1 from another thread: a [`Cancel`] lends long loops a
//! flag the caller owns (a driver's Ctrl-C flag, a GUI's stop button), so a
//! stop is noticed within one block of photons instead of after the pass.
//!
//! The flag is only read: it never enters a random stream or an order, so
//! a pass that is not cancelled is bit-identical to one traced without a
//! `Cancel`. This crate (and sl-gather above it) knows no signal handler
//! and no global: the caller decides what raises the flag.

use std::sync::atomic::{AtomicBool, Ordering};

/// A stop that someone may ask for while a pass runs; [`Cancel::NEVER`]
/// when no one can.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cancel<'a>(Option<&'a AtomicBool>);

/// The pass stopped because its [`Cancel`] was raised; what it built so far
/// is dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cancelled;

impl std::fmt::Display for Cancelled {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("cancelled before it finished")
    }
}

impl std::error::Error for Cancelled {}

impl<'a> Cancel<'a> {
    /// No one can stop the pass.
    pub const NEVER: Cancel<'static> = Cancel(None);

    /// The pass stops once `flag` is true.
    pub fn on(flag: &'a AtomicBool) -> Self {
        Cancel(Some(flag))
    }

    /// Whether a stop was asked for.
    #[inline]
    pub fn requested(&self) -> bool {
        self.0.is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// [`Cancelled`] once a stop was asked for.
    #[inline]
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.requested() { Err(Cancelled) } else { Ok(()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_raised_flag_cancels_and_never_does_not() {
        let flag = AtomicBool::new(false);
        let cancel = Cancel::on(&flag);
        assert_eq!(cancel.check(), Ok(()));
        flag.store(true, Ordering::SeqCst);
        assert_eq!(cancel.check(), Err(Cancelled));
        assert!(!Cancel::NEVER.requested());
    }
}
