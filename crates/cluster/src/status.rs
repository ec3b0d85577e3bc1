//! `rollsweep status`: where each shard of a cluster study stands, from its chunk files,
//! the state files the scripts write and (optionally) the scheduler's queue.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rollsweep_study::{Plan, Shard};
use serde::Serialize;

use crate::error::ClusterError;
use crate::layout::{JOB_FILE, LOCK, merged_dir, read_lock, shard_dir, slurm_dir, state_file};
use crate::scheduler::{QueueEntry, Scheduler};
use crate::script::JobFile;

/// What `rollsweep status` was asked for.
#[derive(Debug, Clone, Default)]
pub struct StatusOptions {
    /// The study folder `DIR`.
    pub dir: PathBuf,
    /// Report this shard only.
    pub shard: Option<u64>,
    /// Do not ask the scheduler's queue; trust the state files.
    pub no_queue: bool,
}

/// Where a shard stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ShardState {
    /// Every chunk of the shard is present.
    Done,
    /// Its task runs (per the queue, or per the state file when the queue is not checked).
    Running,
    /// Its task waits in the queue.
    Pending,
    /// Its task ended without finishing (exit code, signal, lost), or the folder is wrong.
    Failed,
    /// Started (a lock exists) outside these scripts and not finished.
    Incomplete,
    /// Nothing: never started (or queued, when the queue is not checked).
    Missing,
}

impl ShardState {
    /// The word `status` prints and its JSON holds (`done`, `running`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Done => "done",
            Self::Running => "running",
            Self::Pending => "pending",
            Self::Failed => "failed",
            Self::Incomplete => "incomplete",
            Self::Missing => "missing",
        }
    }

    /// True for the states whose shard must be (re)submitted.
    pub fn needs_resubmit(self) -> bool {
        matches!(self, Self::Failed | Self::Missing | Self::Incomplete)
    }
}

impl std::fmt::Display for ShardState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The parsed state file: `WORD key=value ... [note=free text]`.
#[derive(Debug, Clone, Default)]
pub(crate) struct StateFile {
    pub(crate) word: String,
    fields: BTreeMap<String, String>,
}

impl StateFile {
    fn read(path: &Path) -> Option<Self> {
        Self::parse(&std::fs::read_to_string(path).ok()?)
    }

    /// None for an empty file (as if there were none).
    pub(crate) fn parse(text: &str) -> Option<Self> {
        let line = text.lines().next()?.trim();
        let (word, mut rest) = line.split_once(' ').unwrap_or((line, ""));
        let mut fields = BTreeMap::new();
        while !rest.is_empty() {
            rest = rest.trim_start();
            if let Some(note) = rest.strip_prefix("note=") {
                fields.insert("note".into(), note.to_string());
                break;
            }
            let (tok, tail) = rest.split_once(' ').unwrap_or((rest, ""));
            if let Some((k, v)) = tok.split_once('=') {
                fields.insert(k.to_string(), v.to_string());
            }
            rest = tail;
        }
        Some(Self {
            word: word.to_string(),
            fields,
        })
    }

    pub(crate) fn get(&self, key: &str) -> Option<String> {
        self.fields
            .get(key)
            .filter(|v| v.as_str() != "none")
            .cloned()
    }
}

/// One shard's line of `status`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ShardReport {
    /// Shard index K.
    pub shard: u64,
    /// Where it stands.
    pub status: ShardState,
    /// Chunk files of the shard present in `DIR/shard-K`.
    pub chunks_present: u64,
    /// Chunks the shard owns.
    pub chunks_total: u64,
    /// Job id (state file, or the queue).
    pub job_id: Option<String>,
    /// `ARRAYJOB_K` from the state file.
    pub array_task: Option<String>,
    /// Host from the state file.
    pub host: Option<String>,
    /// When the state file was written.
    pub at: Option<String>,
    /// Exit code from the state file.
    pub exit_code: Option<i64>,
    /// Why, when it is not plain.
    pub note: Option<String>,
}

/// Where the merge job stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MergeState {
    /// `DIR/merged/study.json` exists.
    #[serde(rename = "done")]
    Done,
    /// The merge job runs.
    #[serde(rename = "running")]
    Running,
    /// The merge job waits (for the shards).
    #[serde(rename = "pending")]
    Pending,
    /// It ended without a result, or was lost.
    #[serde(rename = "failed")]
    Failed,
    /// No sign of a merge.
    #[serde(rename = "not started")]
    NotStarted,
}

impl MergeState {
    /// The words `status` prints and its JSON holds (`done`, ..., `not started`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Done => "done",
            Self::Running => "running",
            Self::Pending => "pending",
            Self::Failed => "failed",
            Self::NotStarted => "not started",
        }
    }
}

impl std::fmt::Display for MergeState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The merge's line of `status`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MergeReport {
    /// Where it stands.
    pub status: MergeState,
    /// `DIR/merged`.
    pub dir: PathBuf,
    /// Why, when it is not plain.
    pub note: Option<String>,
}

/// What to do next, as `status` suggests it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NextStep {
    /// Resubmit these shards (`sbatch --array=K,.. run.sbatch`), then, unless the merge
    /// still waits in the queue, the merge behind them.
    Resubmit {
        /// Shards to resubmit.
        shards: Vec<u64>,
        /// `DIR/slurm/run.sbatch`.
        run_script: PathBuf,
        /// `DIR/slurm/merge.sbatch`, when the merge must be resubmitted too.
        merge_script: Option<PathBuf>,
    },
    /// Every shard is done and no merge was seen: submit it.
    MergeNow {
        /// `DIR/slurm/merge.sbatch`.
        merge_script: PathBuf,
    },
}

/// The whole of `status`.
#[derive(Debug, Clone)]
pub struct StatusReport {
    /// The study folder.
    pub dir: PathBuf,
    /// Study name.
    pub study: String,
    /// Study id.
    pub study_id: String,
    /// Number of shards.
    pub shards: u64,
    /// Chunks of the study.
    pub chunks: u64,
    /// Jobs of the study.
    pub jobs: u64,
    /// True when the scheduler's queue was asked (and answered).
    pub queue_checked: bool,
    /// Shards per state (of those reported).
    pub counts: BTreeMap<ShardState, u64>,
    /// True when every reported shard is done.
    pub all_done: bool,
    /// One report per shard asked for, in shard order.
    pub shard_status: Vec<ShardReport>,
    /// The merge.
    pub merge: MergeReport,
    /// The suggested next step, when the scripts exist: resubmit (only when every shard
    /// was reported) or merge now (when every reported shard is done).
    pub next: Option<NextStep>,
}

/// The plan of `dir`'s study: from the first shard lock (as `merge` rebuilds it), else
/// from DIR/slurm/study.toml and job.json (nothing has started yet).
fn plan_of(dir: &Path, job: Option<&JobFile>) -> Result<(Plan, u64), ClusterError> {
    let mut shard_ks: Vec<u64> = std::fs::read_dir(dir)
        .map_err(|source| ClusterError::ReadFolder {
            dir: dir.to_path_buf(),
            source,
        })?
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str()?.strip_prefix("shard-")?.parse().ok())
        .collect();
    shard_ks.sort_unstable();
    for k in shard_ks {
        if let Some(lock) = read_lock(&shard_dir(dir, k))? {
            let (Some(shard), true) = (lock.shard, job.is_none_or(|j| j.study_id == lock.study_id))
            else {
                continue; // a foreign folder; reported per shard below
            };
            return Ok((lock.plan()?, job.map_or(shard.count, |j| j.shards)));
        }
    }
    let Some(job) = job else {
        return Err(ClusterError::NotAStudyFolder {
            dir: dir.to_path_buf(),
            job_file: JOB_FILE,
            lock: LOCK,
        });
    };
    let path = slurm_dir(dir).join("study.toml");
    Ok((Plan::read(&path, job.replicates)?, job.shards))
}

fn shard_report(
    dir: &Path,
    plan: &Plan,
    shard: Shard,
    queue: Option<&[QueueEntry]>,
    array_name: &str,
) -> ShardReport {
    let k = shard.index;
    let sdir = shard_dir(dir, k);
    let owned: Vec<u64> = (shard.index..plan.chunks())
        .step_by(shard.count.max(1) as usize)
        .collect();
    let state = StateFile::read(&state_file(dir, &format!("shard-{k}")));
    let get = |key: &str| state.as_ref().and_then(|s| s.get(key));
    let mut r = ShardReport {
        shard: k,
        status: ShardState::Missing,
        chunks_present: 0,
        chunks_total: owned.len() as u64,
        job_id: get("job"),
        array_task: get("array"),
        host: get("host"),
        at: get("at"),
        exit_code: get("exit").and_then(|e| e.parse().ok()),
        note: get("note"),
    };
    let lock = match read_lock(&sdir) {
        Ok(l) => l,
        Err(e) => {
            r.status = ShardState::Failed;
            r.note = Some(e.to_string());
            return r;
        }
    };
    if let Some(lock) = &lock {
        if lock.study_id != plan.study_id || lock.shard != Some(shard) {
            r.status = ShardState::Failed;
            r.note = Some(format!(
                "{} holds study {} shard {}, not {} shard {}/{}",
                sdir.display(),
                lock.study_id,
                lock.shard.map_or("none (a full run)".into(), |s| format!(
                    "{}/{}",
                    s.index, s.count
                )),
                plan.study_id,
                shard.index,
                shard.count
            ));
            return r;
        }
        // Complete and intact only: a damaged chunk is work still to do.
        let layout = rollsweep_study::Layout::new(&sdir);
        r.chunks_present = owned
            .iter()
            .filter(|&&c| layout.verify_chunk(plan, c).is_ok())
            .count() as u64;
        if r.chunks_present == r.chunks_total {
            r.status = ShardState::Done;
            return r;
        }
    }
    let in_queue = queue.and_then(|q| {
        q.iter().find(|e| {
            e.name == array_name
                && (e.task == Some(k) || r.job_id.as_deref() == Some(e.job_id.as_str()))
        })
    });
    if let Some(e) = in_queue {
        r.status = match e.state.as_str() {
            "PENDING" | "REQUEUED" | "REQUEUE_HOLD" | "REQUEUE_FED" => ShardState::Pending,
            _ => ShardState::Running,
        };
        r.job_id = Some(e.job_id.clone());
        if e.state != "RUNNING" && e.state != "PENDING" {
            r.note = Some(format!("squeue: {}", e.state));
        }
        return r;
    }
    r.status = match state.as_ref().map(|s| s.word.as_str()) {
        Some("running") if queue.is_some() => {
            r.note = Some(format!(
                "the state file says running, but job {} is no longer queued (killed without cleanup?)",
                r.job_id.as_deref().unwrap_or("?")
            ));
            ShardState::Failed
        }
        Some("running") => ShardState::Running,
        Some("failed") => ShardState::Failed,
        Some(other) => {
            r.note = Some(format!(
                "the task ended ({other}) with {} of {} chunks written",
                r.chunks_present, r.chunks_total
            ));
            ShardState::Failed
        }
        None if lock.is_some() => {
            r.note = Some(
                "started without the sbatch script (no state file); continue with `run --resume`"
                    .into(),
            );
            ShardState::Incomplete
        }
        None => ShardState::Missing,
    };
    r
}

fn merge_report(dir: &Path, queue: Option<&[QueueEntry]>, merge_name: &str) -> MergeReport {
    let merged = merged_dir(dir);
    let state = StateFile::read(&state_file(dir, "merge"));
    let (status, note) = if merged.join("study.json").is_file() {
        (MergeState::Done, state.as_ref().and_then(|s| s.get("note")))
    } else if let Some(e) = queue.and_then(|q| q.iter().find(|e| e.name == merge_name)) {
        if e.state == "PENDING" {
            (
                MergeState::Pending,
                Some(format!("job {} waits for the shards", e.job_id)),
            )
        } else {
            (MergeState::Running, None)
        }
    } else {
        match state {
            Some(s) if s.word == "failed" || (s.word == "running" && queue.is_some()) => {
                let exit = s
                    .get("exit")
                    .map(|c| format!("exit {c}"))
                    .unwrap_or_else(|| "lost".into());
                let log = s
                    .get("job")
                    .map(|j| format!("; see slurm/logs/merge.{j}.out"))
                    .unwrap_or_default();
                (MergeState::Failed, Some(format!("{exit}{log}")))
            }
            Some(s) if s.word == "running" => (MergeState::Running, None),
            _ => (MergeState::NotStarted, None),
        }
    };
    MergeReport {
        status,
        dir: merged,
        note,
    }
}

/// Where the study in `opts.dir` stands: one report per shard (or the one asked for) and
/// the merge. The queue is asked through `scheduler` only for folders written by
/// `rollsweep slurm` (they name their jobs) and unless `opts.no_queue`.
pub fn status(
    opts: &StatusOptions,
    scheduler: &dyn Scheduler,
) -> Result<StatusReport, ClusterError> {
    let dir = &opts.dir;
    let job = JobFile::read(dir)?;
    let (plan, shards) = plan_of(dir, job.as_ref())?;
    if let Some(j) = &job
        && j.study_id != plan.study_id
    {
        return Err(ClusterError::StudyMismatch {
            dir: dir.clone(),
            job_study_id: j.study_id.clone(),
            shard_study_id: plan.study_id.clone(),
        });
    }
    if let Some(k) = opts.shard
        && k >= shards
    {
        return Err(ClusterError::flag(
            "--shard",
            k,
            format!("the study has shards 0..{}", shards - 1),
        ));
    }
    // Only folders written by `rollsweep slurm` have jobs to look for.
    let (array_name, merge_name) = job
        .as_ref()
        .map(|j| (j.array_job_name.clone(), j.merge_job_name.clone()))
        .unwrap_or_default();
    // The queue first, then the files: a task that ends in between is then seen done.
    let q = if opts.no_queue || job.is_none() {
        None
    } else {
        scheduler.queue(&[&array_name, &merge_name])
    };
    let ks: Vec<u64> = match opts.shard {
        Some(k) => vec![k],
        None => (0..shards).collect(),
    };
    let reports: Vec<ShardReport> = ks
        .iter()
        .map(|&k| {
            shard_report(
                dir,
                &plan,
                Shard {
                    index: k,
                    count: shards,
                },
                q.as_deref(),
                &array_name,
            )
        })
        .collect();
    let merge = merge_report(dir, q.as_deref(), &merge_name);
    let mut counts: BTreeMap<ShardState, u64> = BTreeMap::new();
    for r in &reports {
        *counts.entry(r.status).or_default() += 1;
    }
    let all_done = reports.iter().all(|r| r.status == ShardState::Done);

    let redo: Vec<u64> = reports
        .iter()
        .filter(|r| r.status.needs_resubmit())
        .map(|r| r.shard)
        .collect();
    let run_sbatch = slurm_dir(dir).join("run.sbatch");
    let merge_sbatch = slurm_dir(dir).join("merge.sbatch");
    let next = if !redo.is_empty() && run_sbatch.is_file() && opts.shard.is_none() {
        Some(NextStep::Resubmit {
            shards: redo,
            run_script: run_sbatch,
            merge_script: (merge.status != MergeState::Pending).then_some(merge_sbatch),
        })
    } else if all_done && merge.status == MergeState::NotStarted && merge_sbatch.is_file() {
        Some(NextStep::MergeNow {
            merge_script: merge_sbatch,
        })
    } else {
        None
    };

    Ok(StatusReport {
        dir: dir.clone(),
        study: plan.study.name.clone(),
        study_id: plan.study_id.clone(),
        shards,
        chunks: plan.chunks(),
        jobs: plan.total_jobs,
        queue_checked: q.is_some(),
        counts,
        all_done,
        shard_status: reports,
        merge,
        next,
    })
}
