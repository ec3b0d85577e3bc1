//! The seam to the batch system: [`Scheduler`] submits a script and reads the queue.
//! [`Slurm`] calls `sbatch` and `squeue`; [`FakeScheduler`] keeps everything in memory
//! for tests.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use crate::error::ClusterError;

/// One queued or running job (for an array: one array task), as `squeue` lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueueEntry {
    /// Job id (`%A`: for an array task, the array's job id).
    pub job_id: String,
    /// Array task index (None for a plain job).
    pub task: Option<u64>,
    /// Scheduler state: PENDING, RUNNING, COMPLETING, REQUEUED, ...
    pub state: String,
    /// Job name.
    pub name: String,
}

/// A batch scheduler, as `rollsweep slurm` and `rollsweep status` need it.
pub trait Scheduler {
    /// Submits the batch script at `script` (its directives say array, resources, ...);
    /// with `after_ok`, the job starts only once that job id has ended successfully
    /// (for an array: every task). Returns the new job id.
    fn submit(&self, script: &Path, after_ok: Option<&str>) -> Result<String, ClusterError>;

    /// The queued and running jobs with any of these names, or None when the queue
    /// cannot be asked (no scheduler here, or it does not answer): callers then trust
    /// the state files.
    fn queue(&self, names: &[&str]) -> Option<Vec<QueueEntry>>;
}

/// The real Slurm: `sbatch --parsable` and `squeue -h -r -o '%A %K %T %j'`.
#[derive(Debug, Clone)]
pub struct Slurm {
    sbatch: PathBuf,
    squeue: PathBuf,
}

impl Default for Slurm {
    fn default() -> Self {
        Self::new()
    }
}

impl Slurm {
    /// `sbatch` and `squeue` from PATH.
    pub fn new() -> Self {
        Self::with_programs("sbatch", "squeue")
    }

    /// Other `sbatch` and `squeue` programs (wrappers, or stand-ins in tests).
    pub fn with_programs(sbatch: impl Into<PathBuf>, squeue: impl Into<PathBuf>) -> Self {
        Self {
            sbatch: sbatch.into(),
            squeue: squeue.into(),
        }
    }
}

impl Scheduler for Slurm {
    fn submit(&self, script: &Path, after_ok: Option<&str>) -> Result<String, ClusterError> {
        let mut args = Vec::new();
        if let Some(id) = after_ok {
            args.push(format!("--dependency=afterok:{id}"));
        }
        args.push(script.to_string_lossy().into_owned());
        let program = self.sbatch.display().to_string();
        let o = Command::new(&self.sbatch)
            .arg("--parsable")
            .args(&args)
            .output()
            .map_err(|source| ClusterError::ProgramNotFound {
                program: program.clone(),
                source,
            })?;
        if !o.status.success() {
            return Err(ClusterError::Rejected {
                command: format!("{program} {}", args.join(" ")),
                stderr: String::from_utf8_lossy(&o.stderr).trim().to_string(),
            });
        }
        parse_sbatch_parsable(&program, &String::from_utf8_lossy(&o.stdout))
    }

    fn queue(&self, names: &[&str]) -> Option<Vec<QueueEntry>> {
        let o = Command::new(&self.squeue)
            .args([
                "-h",
                "-r",
                "-o",
                "%A %K %T %j",
                &format!("--name={}", names.join(",")),
            ])
            .output()
            .ok()?;
        if !o.status.success() {
            return None;
        }
        Some(parse_squeue(&String::from_utf8_lossy(&o.stdout)))
    }
}

/// The job id in `sbatch --parsable` output: `jobid` or `jobid;cluster`.
pub fn parse_sbatch_parsable(program: &str, text: &str) -> Result<String, ClusterError> {
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(ClusterError::BadJobId {
            program: program.into(),
            output: text.trim().into(),
        });
    }
    Ok(id)
}

/// The lines of `squeue -h -r -o '%A %K %T %j'`; a line without a numeric task (`%K`
/// is `N/A` for a plain job) gives `task: None`, a line with fewer fields is skipped.
pub fn parse_squeue(text: &str) -> Vec<QueueEntry> {
    text.lines()
        .filter_map(|l| {
            let mut f = l.split_whitespace();
            Some(QueueEntry {
                job_id: f.next()?.to_string(),
                task: f.next()?.parse().ok(),
                state: f.next()?.to_string(),
                name: f.next()?.to_string(),
            })
        })
        .collect()
}

/// One submission a [`FakeScheduler`] received.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submission {
    /// The script's path.
    pub script: PathBuf,
    /// The script's text when it was submitted (empty if it could not be read).
    pub text: String,
    /// The `afterok` dependency.
    pub after_ok: Option<String>,
    /// The job id it was given.
    pub job_id: String,
}

#[derive(Debug, Default)]
struct FakeState {
    submissions: Vec<Submission>,
    queue: Option<Vec<QueueEntry>>,
    queue_calls: Vec<Vec<String>>,
    next_id: u64,
    refuse_from: Option<usize>,
}

/// An in-memory scheduler for tests: records what is submitted (giving job ids 1000,
/// 1001, ...) and answers `queue` with the entries it was given, filtered by name.
/// Without [`FakeScheduler::set_queue`] it behaves as a host without Slurm (queue
/// unavailable), but still accepts submissions.
#[derive(Debug, Default)]
pub struct FakeScheduler {
    state: Mutex<FakeState>,
}

impl FakeScheduler {
    /// An empty scheduler whose queue cannot be asked.
    pub fn new() -> Self {
        let s = Self::default();
        s.lock().next_id = 1000;
        s
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, FakeState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The queue answers these entries from now on (`Some(vec![])`: an empty queue;
    /// `None`: the queue cannot be asked).
    pub fn set_queue(&self, entries: Option<Vec<QueueEntry>>) {
        self.lock().queue = entries;
    }

    /// Submissions number `n` (0-based) and later are refused.
    pub fn refuse_submissions_from(&self, n: usize) {
        self.lock().refuse_from = Some(n);
    }

    /// What was submitted, in order.
    pub fn submissions(&self) -> Vec<Submission> {
        self.lock().submissions.clone()
    }

    /// The names each `queue` call asked for, in order.
    pub fn queue_calls(&self) -> Vec<Vec<String>> {
        self.lock().queue_calls.clone()
    }
}

impl Scheduler for FakeScheduler {
    fn submit(&self, script: &Path, after_ok: Option<&str>) -> Result<String, ClusterError> {
        let mut s = self.lock();
        if s.refuse_from.is_some_and(|n| s.submissions.len() >= n) {
            return Err(ClusterError::Rejected {
                command: format!("fake-sbatch {}", script.display()),
                stderr: "submission refused (FakeScheduler)".into(),
            });
        }
        let job_id = s.next_id.to_string();
        s.next_id += 1;
        s.submissions.push(Submission {
            script: script.to_path_buf(),
            text: std::fs::read_to_string(script).unwrap_or_default(),
            after_ok: after_ok.map(String::from),
            job_id: job_id.clone(),
        });
        Ok(job_id)
    }

    fn queue(&self, names: &[&str]) -> Option<Vec<QueueEntry>> {
        let mut s = self.lock();
        s.queue_calls
            .push(names.iter().map(|n| n.to_string()).collect());
        let q = s.queue.as_ref()?;
        Some(
            q.iter()
                .filter(|e| names.contains(&e.name.as_str()))
                .cloned()
                .collect(),
        )
    }
}
