//! Where things live in a cluster study folder `DIR` (the scripts, the shard folders,
//! the merged result), and the one place that reaches into a shard folder, through the
//! study crate's [`Layout`].

use std::path::{Path, PathBuf};

use rollsweep_study::{Layout, StudyError};

pub(crate) use rollsweep_study::Lock;

/// The study engine's lock file name (`study.lock.json`).
pub(crate) const LOCK: &str = Layout::LOCK;

/// `DIR/slurm/job.json`.
pub(crate) const JOB_FILE: &str = "job.json";

/// Reads the lock of a shard folder, if any.
pub(crate) fn read_lock(dir: &Path) -> Result<Option<Lock>, StudyError> {
    Layout::new(dir).read_lock()
}

/// Path of chunk `k` under a shard folder (the tests remove chunks through it).
#[cfg(test)]
pub(crate) fn chunk_path(dir: &Path, k: u64) -> PathBuf {
    Layout::new(dir).chunk(k)
}

/// `DIR/slurm`: scripts, study copy, job file, logs and state files.
pub(crate) fn slurm_dir(out: &Path) -> PathBuf {
    out.join("slurm")
}

/// `DIR/shard-K`.
pub(crate) fn shard_dir(out: &Path, k: u64) -> PathBuf {
    out.join(format!("shard-{k}"))
}

/// `DIR/merged`: the merged result.
pub(crate) fn merged_dir(out: &Path) -> PathBuf {
    out.join("merged")
}

/// `DIR/slurm/state/NAME.state`.
pub(crate) fn state_file(out: &Path, name: &str) -> PathBuf {
    slurm_dir(out).join("state").join(format!("{name}.state"))
}
