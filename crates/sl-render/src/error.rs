//! The driver's errors, by kind: what a caller branches on (an interrupt
//! ends a process with exit code 130, a bad config is the user's to fix, a
//! bug is to be reported) is the variant; what a person reads is its
//! message, which names the file, the place in it and the fix, as each
//! stage words it.

use std::path::{Path, PathBuf};

/// Why a render, or one of the driver's other jobs, did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The config file, a `--set` override or a command-line flag is wrong.
    #[error("{message}")]
    Config {
        /// The config file it is about (`None`: a flag or an override alone).
        file: Option<PathBuf>,
        /// The dotted key at fault, when one is (`image.width`).
        key: Option<String>,
        /// The whole message: file and line, key, what is wrong, the fix.
        message: String,
    },
    /// The scene cannot be imported.
    #[error(transparent)]
    Scene(#[from] sl_scene::SceneError),
    /// The operating system refused to read, write, create or move a file.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was attempted ("cannot write the EXR").
        action: String,
        /// Why it failed.
        source: std::io::Error,
    },
    /// A file the job reads or writes is unfit: a reference image, an
    /// environment map, a photon, cache, tile, checkpoint or report file, a
    /// file the scene names, an image the encoder refused.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it and the fix.
        message: String,
    },
    /// What was asked cannot be done as asked: settings, flags or files
    /// that do not go together (a progressive render with passes, a tile
    /// count over the image's tile rows, tiles of different renders).
    #[error("{message}")]
    Invalid {
        /// What does not go together, and the fix.
        message: String,
    },
    /// Ctrl-C or SIGTERM stopped the job ([`crate::interrupt::request`]):
    /// it wrote no output; `partial` says what it kept.
    #[error("{}", interrupted_message(partial))]
    Interrupted {
        /// What survives the interrupt.
        partial: Partial,
    },
    /// The worker threads cannot be started.
    #[error("cannot start {threads} worker threads: {source}")]
    Threads {
        /// How many were asked for.
        threads: usize,
        /// Why they could not start.
        source: rayon::ThreadPoolBuildError,
    },
    /// An invariant of the renderer broke: a bug to report.
    #[error("{message}")]
    Bug {
        /// What broke.
        message: String,
    },
}

/// What an interrupted job kept.
#[derive(Debug)]
pub enum Partial {
    /// Nothing: the job stopped before writing any output.
    Nothing,
    /// A progressive render without `--checkpoint`: its finished passes
    /// are lost.
    PassesLost,
    /// A progressive render's finished passes, saved to resume from.
    Checkpoint {
        /// Passes saved.
        passes: u32,
        /// The checkpoint file (`render --resume` it).
        file: PathBuf,
    },
    /// A progressive render whose checkpoint could not be saved.
    CheckpointFailed(Box<RenderError>),
}

fn interrupted_message(partial: &Partial) -> String {
    match partial {
        Partial::Nothing => "interrupted (Ctrl-C): the render stopped before writing any output; existing outputs \
                             are unchanged"
            .into(),
        Partial::PassesLost => "interrupted (Ctrl-C/SIGTERM): the render stopped before writing any output; \
                                existing outputs are unchanged (give --checkpoint FILE to keep the finished passes)"
            .into(),
        Partial::Checkpoint { passes, file } => format!(
            "interrupted (Ctrl-C/SIGTERM) after {passes} passes: they are saved in {}; continue with the same \
             command and --resume {}",
            file.display(),
            file.display()
        ),
        Partial::CheckpointFailed(e) => format!("interrupted, and the checkpoint could not be saved: {e}"),
    }
}

impl RenderError {
    /// A config error about `file` (its message names the file itself).
    pub fn config(file: &Path, message: String) -> Self {
        RenderError::Config {
            file: Some(file.to_path_buf()),
            key: None,
            message,
        }
    }

    /// A flag or override error that no file is to blame for.
    pub fn flag(message: String) -> Self {
        RenderError::Config {
            file: None,
            key: None,
            message,
        }
    }

    /// The file at `path` is unfit: `message` says why and the fix.
    pub fn file(path: &Path, message: String) -> Self {
        RenderError::File {
            path: path.to_path_buf(),
            message,
        }
    }

    /// The OS refused `action` on `path`.
    pub fn io(path: &Path, action: impl Into<String>, source: std::io::Error) -> Self {
        RenderError::Io {
            path: path.to_path_buf(),
            action: action.into(),
            source,
        }
    }

    /// A request that cannot be done as asked.
    pub fn invalid(message: impl Into<String>) -> Self {
        RenderError::Invalid {
            message: message.into(),
        }
    }

    /// The scene at `path` cannot be imported: `message` says why and the fix.
    pub fn scene(path: &Path, message: String) -> Self {
        RenderError::Scene(sl_scene::SceneError {
            file: path.to_path_buf(),
            message,
        })
    }

    /// A broken invariant.
    pub fn bug(message: impl Into<String>) -> Self {
        RenderError::Bug {
            message: message.into(),
        }
    }

    /// Whether Ctrl-C or SIGTERM stopped the job.
    pub fn is_interrupted(&self) -> bool {
        matches!(self, RenderError::Interrupted { .. })
    }
}

/// For callers that only show the message (tests, tools): the error's words.
impl From<RenderError> for String {
    fn from(e: RenderError) -> String {
        e.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_and_the_fix() {
        let e = RenderError::file(Path::new("a.photons"), "corrupt. Re-create it.".into());
        assert_eq!(e.to_string(), "a.photons: corrupt. Re-create it.");
        let source = std::io::Error::from(std::io::ErrorKind::NotFound);
        let e = RenderError::io(Path::new("out/a.exr"), "cannot write the EXR", source);
        assert!(e.to_string().starts_with("out/a.exr: cannot write the EXR: "), "{e}");
        let saved = RenderError::Interrupted {
            partial: Partial::Checkpoint {
                passes: 3,
                file: "c.ckpt".into(),
            },
        };
        assert!(
            saved.is_interrupted() && saved.to_string().contains("after 3 passes"),
            "{saved}"
        );
        assert!(saved.to_string().ends_with("--resume c.ckpt"), "{saved}");
        assert!(!e.is_interrupted());
    }
}
