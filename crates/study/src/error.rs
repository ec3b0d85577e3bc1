use rollsweep_model::ModelError;
use rollsweep_road::RoadError;
use thiserror::Error;

/// Errors of the study engine. Input errors name the file (`origin`), the key and the
/// value; the CLI maps them to exit code 2.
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
    #[error("{0}")]
    Model(ModelError),
    /// The road rejected its spec.
    #[error("{0}")]
    Road(RoadError),
    /// Writing or reading results failed.
    #[error("output: {0}")]
    Output(String),
}

impl StudyError {
    /// True for errors in what the user gave (exit code 2), false for I/O failures.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, Self::Output(_))
    }
}
