//! The binary's error: a message and an exit code.

use std::process::ExitCode;

use rollsweep_study::StudyError;

/// A failure of a command.
#[derive(Debug)]
pub enum Failure {
    /// Bad input (file, key, value): exit 2.
    Input(String),
    /// Anything else (I/O): exit 1.
    Other(String),
}

impl Failure {
    /// The message printed after `error: `.
    pub fn message(&self) -> &str {
        match self {
            Self::Input(m) | Self::Other(m) => m,
        }
    }

    /// Process exit code.
    pub fn code(&self) -> ExitCode {
        match self {
            Self::Input(_) => ExitCode::from(2),
            Self::Other(_) => ExitCode::from(1),
        }
    }
}

impl From<StudyError> for Failure {
    fn from(e: StudyError) -> Self {
        if e.is_input_error() {
            Self::Input(e.to_string())
        } else {
            Self::Other(e.to_string())
        }
    }
}

impl From<rollsweep_model::ModelError> for Failure {
    fn from(e: rollsweep_model::ModelError) -> Self {
        Self::Input(e.to_string())
    }
}

impl From<rollsweep_road::RoadError> for Failure {
    fn from(e: rollsweep_road::RoadError) -> Self {
        Self::Input(e.to_string())
    }
}

impl From<std::io::Error> for Failure {
    fn from(e: std::io::Error) -> Self {
        Self::Other(e.to_string())
    }
}

impl From<serde_json::Error> for Failure {
    fn from(e: serde_json::Error) -> Self {
        Self::Other(e.to_string())
    }
}

/// Result of a command.
pub type CmdResult = Result<ExitCode, Failure>;
