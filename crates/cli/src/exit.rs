//! The binary's error and exit codes, as in ruff: 0 success; 1 the result is bad (a job
//! failed, `--fail-on-diverged` and a job diverged, drift found); 2 the tool could not
//! do its work (bad input, an I/O error, a missing outside program). A [`Failure`] is
//! always the last kind; commands return the first two as `Ok(ExitCode)`.

use std::process::ExitCode;

use rollsweep_study::StudyError;

/// A command that could not do its work (exit 2).
#[derive(Debug)]
pub enum Failure {
    /// Bad input (file, key, value).
    Input(String),
    /// Anything else that stopped the work: I/O, the thread pool, an outside program.
    Other(String),
}

/// Exit code of a result that is bad: a job failed, drift was found.
pub const BAD_RESULT: u8 = 1;
/// Exit code of a command that could not do its work.
pub const CANNOT: u8 = 2;

impl Failure {
    /// The message printed after `error: `.
    pub fn message(&self) -> &str {
        match self {
            Self::Input(m) | Self::Other(m) => m,
        }
    }

    /// Process exit code: [`CANNOT`] for every failure.
    pub fn code(&self) -> ExitCode {
        ExitCode::from(CANNOT)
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

impl From<serde_json::Error> for Failure {
    fn from(e: serde_json::Error) -> Self {
        Self::Other(e.to_string())
    }
}

/// Result of a command.
pub type CmdResult = Result<ExitCode, Failure>;
