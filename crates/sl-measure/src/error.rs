//! The measuring tools' errors: a render's own ([`RenderError`], an
//! interrupt among them) kept as it is, and what measuring adds — an
//! unblessed reference, a sidecar or settings that do not fit, a plot that
//! cannot be drawn. Messages name the file and the fix.

use sl_render::RenderError;
use std::path::{Path, PathBuf};

/// Why a measurement did not finish.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// A render, a config or an image file failed (or Ctrl-C stopped it).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A regression case's reference is missing or unreadable: bless it.
    #[error("{0} (run `cargo xtask regress --bless`)")]
    Unblessed(#[source] RenderError),
    /// A file the measurement reads is unfit (a reference's sidecar, a
    /// reference of another size).
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it and the fix.
        message: String,
    },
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
    /// The file at `path` is unfit: `message` says why and the fix.
    pub fn file(path: &Path, message: String) -> Self {
        MeasureError::File {
            path: path.to_path_buf(),
            message,
        }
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
