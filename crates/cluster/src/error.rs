//! [`ClusterError`]: what can go wrong, classified by [`ErrorKind`] so that a caller can
//! tell bad input from failed I/O from a scheduler that is missing or refuses.

use std::path::PathBuf;

use rollsweep_study::StudyError;
use thiserror::Error;

/// What kind of failure a [`ClusterError`] is. All of them mean the tool could not do
/// its work; the kind says whose side the problem is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// What the user gave: a flag value, a study file, a folder that is not (or is
    /// another) study folder.
    Input,
    /// Reading or writing files failed.
    Io,
    /// An outside program (`sbatch`) could not be started: not installed, not on PATH.
    MissingProgram,
    /// The scheduler ran and refused the submission or answered something unreadable.
    Scheduler,
}

/// Errors of `rollsweep-cluster`. Each names the path, flag or value it is about; the
/// messages are those the CLI prints after `error: ` (so they include the source's text,
/// and the source is also kept for callers that walk the chain).
#[derive(Debug, Error)]
pub enum ClusterError {
    /// A flag value that is not allowed (`--shards 0`, `--partition "a b"`, ...).
    #[error("{flag} {value}: {reason}")]
    InvalidFlag {
        /// The flag, e.g. `--shards`.
        flag: String,
        /// The value as shown in the message (free strings are quoted).
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A path that cannot go into `#SBATCH` lines or the scripts.
    #[error("{what} {}: {reason}", path.display())]
    UnusablePath {
        /// What the path is (`--out`, `rollsweep binary`).
        what: String,
        /// The path.
        path: PathBuf,
        /// Why (not UTF-8, or the character that sbatch would misread).
        reason: String,
    },
    /// The study file could not be read.
    #[error("{}: {source}", path.display())]
    ReadStudy {
        /// The study file.
        path: PathBuf,
        /// The read error.
        #[source]
        source: std::io::Error,
    },
    /// A `[risk.adaptive]` study, which cannot be sharded.
    #[error(
        "{}: [risk.adaptive] studies decide their jobs round by round and cannot be sharded; run them on one machine",
        path.display()
    )]
    Adaptive {
        /// The study file.
        path: PathBuf,
    },
    /// The output folder exists, is not empty and was not prepared by `rollsweep slurm`.
    #[error("{}: exists and is not empty; use a new folder", dir.display())]
    NotEmpty {
        /// The output folder.
        dir: PathBuf,
    },
    /// The output folder was prepared for another study or shard count.
    #[error(
        "{} was prepared for study {old_study_id} in {old_shards} shards, not {study_id} in {shards}; use another --out",
        dir.display()
    )]
    PreparedForOther {
        /// The output folder.
        dir: PathBuf,
        /// Study id in its job file.
        old_study_id: String,
        /// Shard count in its job file.
        old_shards: u64,
        /// Study id asked for now.
        study_id: String,
        /// Shard count asked for now.
        shards: u64,
    },
    /// Resubmitting while jobs of the folder are still queued or running.
    #[error(
        "jobs of this study are still queued or running ({}); see `rollsweep status {}`",
        job_ids.join(", "),
        dir.display()
    )]
    StillQueued {
        /// The output folder.
        dir: PathBuf,
        /// The queued job ids.
        job_ids: Vec<String>,
    },
    /// `DIR/slurm/job.json` does not parse.
    #[error("{}: {source}", path.display())]
    BadJobFile {
        /// The job file.
        path: PathBuf,
        /// The parse error.
        #[source]
        source: serde_json::Error,
    },
    /// A folder that holds neither a job file nor shard folders.
    #[error(
        "{}: neither DIR/slurm/{job_file} (from `rollsweep slurm`) nor shard folders DIR/shard-K with a {lock}",
        dir.display()
    )]
    NotAStudyFolder {
        /// The folder.
        dir: PathBuf,
        /// The job file name.
        job_file: &'static str,
        /// The lock file name.
        lock: &'static str,
    },
    /// A folder that cannot be listed (missing, not a folder, no permission).
    #[error("{}: {source}", dir.display())]
    ReadFolder {
        /// The folder.
        dir: PathBuf,
        /// The read error.
        #[source]
        source: std::io::Error,
    },
    /// The job file and the shard folders name different studies.
    #[error("{}: job.json names study {job_study_id}, the shards hold {shard_study_id}", dir.display())]
    StudyMismatch {
        /// The folder.
        dir: PathBuf,
        /// Study id in `DIR/slurm/job.json`.
        job_study_id: String,
        /// Study id in the shard locks.
        shard_study_id: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The job file could not be serialised.
    #[error("job file: {0}")]
    Json(#[from] serde_json::Error),
    /// The study engine refused the study or failed reading its files.
    #[error("{0}")]
    Study(#[from] StudyError),
    /// An outside program could not be started.
    #[error(
        "{program}: {source} (not on a Slurm login node? the scripts are written; submit them by hand)"
    )]
    ProgramNotFound {
        /// The program, as it was called.
        program: String,
        /// The spawn error.
        #[source]
        source: std::io::Error,
    },
    /// The scheduler refused a submission.
    #[error("{command}: {stderr}")]
    Rejected {
        /// The command line (`sbatch ARGS`).
        command: String,
        /// What it printed on stderr.
        stderr: String,
    },
    /// The scheduler answered something that is not a job id.
    #[error("{program} printed {output:?}, not a job id")]
    BadJobId {
        /// The program.
        program: String,
        /// Its output, trimmed.
        output: String,
    },
}

impl ClusterError {
    /// The kind of failure.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::InvalidFlag { .. }
            | Self::UnusablePath { .. }
            | Self::ReadStudy { .. }
            | Self::Adaptive { .. }
            | Self::NotEmpty { .. }
            | Self::PreparedForOther { .. }
            | Self::StillQueued { .. }
            | Self::BadJobFile { .. }
            | Self::NotAStudyFolder { .. }
            | Self::ReadFolder { .. }
            | Self::StudyMismatch { .. } => ErrorKind::Input,
            Self::Study(e) if e.is_input_error() => ErrorKind::Input,
            Self::Study(_) | Self::Io { .. } | Self::Json(_) => ErrorKind::Io,
            Self::ProgramNotFound { .. } => ErrorKind::MissingProgram,
            Self::Rejected { .. } | Self::BadJobId { .. } => ErrorKind::Scheduler,
        }
    }

    /// True for errors in what the user gave (flags, files, folders).
    pub fn is_input_error(&self) -> bool {
        self.kind() == ErrorKind::Input
    }

    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }

    pub(crate) fn flag(flag: &str, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::InvalidFlag {
            flag: flag.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}
