//! The measuring tools' errors: sl-render's own ([`RenderError`]: a
//! render, a config, an unfit file, an interrupt) kept as it is, and what
//! measuring adds — an unblessed reference, settings that do not go
//! together, a plot that cannot be drawn. Messages name the file and the
//! fix.

use sl_render::RenderError;
use std::path::Path;

/// Why a measurement did not finish.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// A render, a config or a file failed (or Ctrl-C stopped the render).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A regression case's reference is missing or unreadable: bless it.
    #[error("{0} (run `cargo xtask regress --bless`)")]
    Unblessed(#[source] RenderError),
    /// The measurement's settings do not go together.
    #[error("{message}")]
    Invalid {
        /// What, and the fix.
        message: String,
    },
    /// plotters could not draw a plot.
    #[error("cannot draw the plot: {message}")]
    Plot {
        /// plotters' words.
        message: String,
    },
}

impl MeasureError {
    /// The file at `path` (a reference's sidecar, a reference of another
    /// size) is unfit: `message` says why and the fix.
    pub fn file(path: &Path, message: String) -> Self {
        MeasureError::Render(RenderError::file(path, message))
    }

    /// Settings that do not go together.
    pub fn invalid(message: impl Into<String>) -> Self {
        MeasureError::Invalid {
            message: message.into(),
        }
    }

    /// Whether Ctrl-C or SIGTERM stopped the render being measured.
    pub fn is_interrupted(&self) -> bool {
        matches!(self, MeasureError::Render(e) if e.is_interrupted())
    }
}

/// For callers that only show the message (tests, tools): the error's words.
impl From<MeasureError> for String {
    fn from(e: MeasureError) -> String {
        e.to_string()
    }
}
