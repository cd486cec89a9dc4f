//! What a render reports while it runs — progress through a stage and
//! warnings — as typed events for an [`Observer`] that the caller
//! installs. The library never prints: the `secondlight` binary installs
//! an observer that draws progress bars and words the warnings on stderr;
//! without one, the events go nowhere.

use std::path::PathBuf;
use std::sync::OnceLock;

/// A warning a render gives without failing.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// `render --tile` with a reference: a tile has no error metrics.
    TileHasNoMetrics,
    /// The scene has no lights: the image is black.
    NoLights {
        /// The scene file.
        scene: PathBuf,
    },
}

/// Progress through one stage: `len` steps, advanced one at a time.
pub trait StageProgress: Send + Sync {
    /// One more step done.
    fn advance(&self);
    /// The stage ended (all steps done, or stopped).
    fn finish(&self);
}

/// Receives what renders report. Installed once per process
/// ([`install`]); called from any thread.
pub trait Observer: Send + Sync {
    /// A stage of `len` steps named `what` (e.g. a job's label, "irradiance
    /// cache") counted in `unit`s ("tiles", "passes") starts. `len` 0: the
    /// number of steps is not known ahead (progressive passes to a time
    /// budget).
    fn stage(&self, what: &str, unit: &str, len: u64) -> Box<dyn StageProgress>;
    /// A warning.
    fn warning(&self, warning: &Warning);
}

static OBSERVER: OnceLock<Box<dyn Observer>> = OnceLock::new();

/// Installs `observer` for the rest of the process; `Err` if one already is.
pub fn install(observer: Box<dyn Observer>) -> Result<(), &'static str> {
    OBSERVER
        .set(observer)
        .map_err(|_| "a progress observer is already installed")
}

struct Silent;

impl StageProgress for Silent {
    fn advance(&self) {}
    fn finish(&self) {}
}

/// Starts a stage with the installed observer (a silent one if none is).
pub(crate) fn stage(what: &str, unit: &str, len: u64) -> Box<dyn StageProgress> {
    match OBSERVER.get() {
        Some(o) => o.stage(what, unit, len),
        None => Box::new(Silent),
    }
}

/// Reports `warning` to the installed observer.
pub(crate) fn warn(warning: Warning) {
    if let Some(o) = OBSERVER.get() {
        o.warning(&warning);
    }
}
