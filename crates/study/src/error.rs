//! The engine's error type.

use std::path::PathBuf;

use rollsweep_model::ModelError;
use rollsweep_road::RoadError;
use thiserror::Error;

/// Errors of the study engine. Input errors name the file (`origin`), the key and the
/// value; the others name the file and keep the error that caused them as their
/// `source`. The CLI maps every one of them to exit code 2 (the tool could not do its
/// work); exit code 1 is kept for results that are bad (failed jobs, drift).
#[derive(Debug, Error)]
pub enum StudyError {
    /// A TOML file that does not parse or has unknown keys / wrong types.
    #[error("{origin}: {message}")]
    Parse {
        /// File or flag the text came from.
        origin: String,
        /// The parser's message (names key, line and column).
        message: String,
    },
    /// A value that parses but is not allowed.
    #[error("{origin}: {key} = {value}: {reason}")]
    Invalid {
        /// File or flag.
        origin: String,
        /// Dotted key.
        key: String,
        /// The value as written.
        value: String,
        /// Why.
        reason: String,
    },
    /// The model rejected a case.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The road rejected its spec.
    #[error(transparent)]
    Road(#[from] RoadError),
    /// A file or folder could not be read or written.
    #[error("{}{source}", at(path))]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A Parquet file could not be written or read.
    #[error("{}{source}", at(path))]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The Parquet error.
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// An Arrow batch could not be built or read.
    #[error("{}{source}", at(path))]
    Arrow {
        /// The file the batch belongs to (empty while it is built in memory).
        path: PathBuf,
        /// The Arrow error.
        #[source]
        source: arrow_schema::ArrowError,
    },
    /// A JSON file (lock, manifest) could not be written or read.
    #[error("{}{source}", at(path))]
    Json {
        /// The file.
        path: PathBuf,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },
    /// A study could not be written as TOML (for its lock and id).
    #[error("the study as TOML: {0}")]
    Toml(#[from] toml::ser::Error),
    /// A results file that does not hold what rollsweep writes (another version, a
    /// damaged or foreign file).
    #[error("{}{reason}", at(path))]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The front end asked the run to stop ([`crate::Progress::cancelled`]): the chunks
    /// written so far are complete, and the folder resumes from them.
    #[error(
        "{}interrupted; the chunks written so far are kept, resume to continue",
        at(dir)
    )]
    Interrupted {
        /// The study folder.
        dir: PathBuf,
    },
}

impl StudyError {
    /// True for errors in what the user gave (a file, key or flag), false for failures
    /// to read or write results.
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            Self::Parse { .. } | Self::Invalid { .. } | Self::Model(_) | Self::Road(_)
        )
    }

    /// An I/O error on `path`, for `map_err`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }

    /// A Parquet error on `path`, for `map_err`.
    pub fn parquet(path: impl Into<PathBuf>) -> impl FnOnce(parquet::errors::ParquetError) -> Self {
        let path = path.into();
        move |source| Self::Parquet { path, source }
    }

    /// Names `path` on an error about a file's contents raised where the file was not
    /// known (a column of a record batch).
    pub fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            Self::Corrupt { path: p, reason } if p.as_os_str().is_empty() => Self::Corrupt {
                path: path.to_path_buf(),
                reason,
            },
            e => e,
        }
    }

    /// A damaged or foreign results file.
    pub fn corrupt(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Corrupt {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

/// `path: ` before a message, or nothing for an in-memory value.
fn at(path: &std::path::Path) -> String {
    if path.as_os_str().is_empty() {
        String::new()
    } else {
        format!("{}: ", path.display())
    }
}
