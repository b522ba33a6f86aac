//! The error type of the run support.

use std::path::PathBuf;
use xdem_cfd::CfdError;
use xdem_core::CoreError;

use crate::options::OptionError;

/// What can go wrong around a run: options, output files, thread pool, analysis input.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A bad command line.
    #[error(transparent)]
    Options(#[from] OptionError),
    /// A file or folder could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// Output data that cannot be written as asked (lengths that disagree, a bad name …).
    #[error("{path}: {reason}")]
    Output {
        /// The file concerned.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// The rayon thread pool could not be built.
    #[error("cannot build a pool of {threads} threads: {reason}")]
    ThreadPool {
        /// Requested number of threads.
        threads: usize,
        /// rayon's reason.
        reason: String,
    },
    /// The gas-phase crate refused (VTK of the mesh, mesh addressing).
    #[error(transparent)]
    Cfd(#[from] CfdError),
    /// A bad value given to an analysis function (named in the error).
    #[error(transparent)]
    Core(#[from] CoreError),
}

impl RunError {
    /// An [`RunError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        RunError::Io {
            path: path.into(),
            source,
        }
    }

    /// An [`RunError::Output`] for `path`.
    pub fn output(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        RunError::Output {
            path: path.into(),
            reason: reason.into(),
        }
    }
}
