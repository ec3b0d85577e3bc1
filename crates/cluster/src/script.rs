//! The two sbatch scripts (shard array, merge), their `#SBATCH` directives and the job
//! file that records what was written and submitted.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::ClusterError;
use crate::layout::LOCK;

/// What `rollsweep slurm` was asked for (its flags).
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// The study file (copied to `DIR/slurm/study.toml`).
    pub study: PathBuf,
    /// Output folder `DIR`.
    pub out: PathBuf,
    /// Number of shards = array tasks (1 ..= the study's chunk count).
    pub shards: u64,
    /// Slurm partition.
    pub partition: Option<String>,
    /// Time limit per task, in sbatch syntax.
    pub time: Option<String>,
    /// CPUs per array task (>= 1).
    pub cpus_per_task: u32,
    /// Replicates override.
    pub replicates: Option<u64>,
    /// At most this many array tasks at once (`--array=0-(N-1)%M`).
    pub max_running: Option<u64>,
    /// Extra `#SBATCH` options for both scripts, each starting with `-`.
    pub sbatch_args: Vec<String>,
    /// The rollsweep binary the jobs run (default: the running executable).
    pub rollsweep: Option<PathBuf>,
    /// Submit both scripts.
    pub submit: bool,
}

/// `DIR/slurm/job.json`: what `rollsweep slurm` wrote, so `status` and a second
/// `rollsweep slurm` into the same folder know the study and the shard count.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JobFile {
    /// Study name.
    pub study: String,
    /// Study id (with any replicates override applied).
    pub study_id: String,
    /// Number of shards.
    pub shards: u64,
    /// Chunks of the study.
    pub chunks: u64,
    /// Jobs of the study.
    pub jobs: u64,
    /// Replicates override passed to every task, if any.
    pub replicates: Option<u64>,
    /// The binary the scripts call.
    pub rollsweep: PathBuf,
    /// Slurm job name of the array.
    pub array_job_name: String,
    /// Slurm job name of the merge job.
    pub merge_job_name: String,
    /// Job ids of the last `--submit`.
    pub submitted: Option<Submitted>,
}

/// Job ids of one submission.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Submitted {
    /// The shard array.
    pub array_job_id: String,
    /// The merge job (empty while only the array is submitted).
    pub merge_job_id: String,
}

/// A Slurm job name: `rollsweep-NAME-HASH`, HASH from the absolute output folder, so two
/// folders of one study never mistake each other's jobs (status finds tasks by name,
/// also those resubmitted by hand). FNV-1a 64: stable across builds and platforms.
pub fn job_name(study: &str, out: &str) -> String {
    let clean: String = study
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(40)
        .collect();
    let hash = out.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    format!("rollsweep-{clean}-{:08x}", hash >> 32)
}

/// Single-quotes `s` for bash.
pub(crate) fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A path written into `#SBATCH` lines and the scripts: absolute, UTF-8, and without the
/// characters sbatch's directive parser or its `%` patterns would misread.
pub(crate) fn script_path(p: &Path, what: &str) -> Result<String, ClusterError> {
    let unusable = |reason: String| ClusterError::UnusablePath {
        what: what.into(),
        path: p.to_path_buf(),
        reason,
    };
    let s = p.to_str().ok_or_else(|| unusable("not UTF-8".into()))?;
    if let Some(c) = s
        .chars()
        .find(|c| c.is_whitespace() || "%'\"\\$`".contains(*c))
    {
        return Err(unusable(format!(
            "contains {c:?}, which sbatch directives cannot carry; use another path"
        )));
    }
    Ok(s.to_string())
}

/// A value that goes into an `#SBATCH` line as is: one word, no quotes.
pub(crate) fn check_option(value: &str, flag: &str) -> Result<(), ClusterError> {
    if value.is_empty()
        || value
            .chars()
            .any(|c| c.is_whitespace() || c == '\'' || c == '"')
    {
        return Err(ClusterError::flag(
            flag,
            format!("{value:?}"),
            "must be one word without quotes",
        ));
    }
    Ok(())
}

/// The `#SBATCH` lines both scripts share.
fn common_directives(opts: &SlurmOptions) -> String {
    let mut s = String::new();
    if let Some(p) = &opts.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(t) = &opts.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    for a in &opts.sbatch_args {
        let _ = writeln!(s, "#SBATCH {a}");
    }
    s
}

/// Shell lines shared by both scripts: paths, and `state WORD [NOTE]` which replaces the
/// state file atomically with one line `WORD job=.. array=.. host=.. at=.. [NOTE]`.
fn script_prelude(exe: &str, out: &str, job: &JobFile) -> String {
    format!(
        r#"set -u
ROLLSWEEP={exe}
OUT={out}
STUDY="$OUT/slurm/study.toml"
SHARDS={shards}
state() {{
    local file="$OUT/slurm/state/$STATE_NAME.state"
    mkdir -p "$OUT/slurm/state" &&
        printf '%s job=%s array=%s host=%s at=%s%s\n' "$1" "${{SLURM_JOB_ID:-none}}" "$ARRAY_TASK" \
            "${{SLURMD_NODENAME:-$(uname -n)}}" "$(date -u +%Y-%m-%dT%H:%M:%SZ)" "${{2:+ $2}}" >"$file.tmp" &&
        mv -f "$file.tmp" "$file"
}}
trap 'state failed "exit=143 note=terminated by a signal (scancel, pre-emption or time limit)"; exit 143' TERM INT
"#,
        exe = sh_quote(exe),
        out = sh_quote(out),
        shards = job.shards,
    )
}

/// The shard array script `DIR/slurm/run.sbatch`: task K runs
/// `rollsweep run --shard K/N --resume` into `DIR/shard-K` and records its state.
/// `exe` and `out` are the binary and the absolute output folder, checked for use in
/// scripts; `job.shards` must be at least 1.
pub fn run_script(opts: &SlurmOptions, exe: &str, out: &str, job: &JobFile) -> String {
    let n = job.shards;
    let array = match opts.max_running {
        Some(m) => format!("0-{}%{m}", n - 1),
        None => format!("0-{}", n - 1),
    };
    format!(
        r#"#!/bin/bash
# rollsweep shard array for study "{study}" (id {id}): {n} shards over {chunks} chunks ({jobs} jobs).
# Written by `rollsweep slurm` {version}; regenerate it with the same command rather than editing.
#
# Every shard (array tasks 0-{last}):
#   sbatch {out}/slurm/run.sbatch
# Shard K alone (a failed or pre-empted task resumes from its last complete chunk):
#   sbatch --array=K {out}/slurm/run.sbatch
# Then the merge (`--submit` queues it with afterok on the array):
#   sbatch --dependency=afterok:JOBID {out}/slurm/merge.sbatch
# Which shards are done, running, failed or missing:
#   rollsweep status {out}
#SBATCH --job-name={name}
#SBATCH --array={array}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task={cpus}
#SBATCH --chdir={out}
#SBATCH --output={out}/slurm/logs/shard-%a.%A.out
#SBATCH --open-mode=append
{common}
K=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch: SLURM_ARRAY_TASK_ID is not set}}
STATE_NAME="shard-$K"
ARRAY_TASK="${{SLURM_ARRAY_JOB_ID:-none}}_$K"
{prelude}
SHARD_DIR="$OUT/shard-$K"
# A folder left without its lock (killed while being created) holds no results; remove
# it so that the run starts it afresh (rmdir removes empty folders only).
if [[ -d $SHARD_DIR && ! -e $SHARD_DIR/{lock} ]]; then
    rmdir "$SHARD_DIR/chunks" "$SHARD_DIR/traces" "$SHARD_DIR" 2>/dev/null
fi
state running
# Always --resume: a fresh folder starts, a resubmitted or requeued task continues.
"$ROLLSWEEP" run "$STUDY"{replicates} --out "$SHARD_DIR" --shard "$K/$SHARDS" \
    --threads "${{SLURM_CPUS_PER_TASK:-1}}" --resume
rc=$?
if [[ $rc == 1 ]] && "$ROLLSWEEP" status "$OUT" --shard "$K" --no-queue >/dev/null 2>&1; then
    # Every chunk is written: exit 1 meant jobs that failed, which are rows with a status
    # in jobs.parquet, not a failed shard; let the merge run. (Diverged jobs exit 0; an
    # I/O error or bad input exits 2 and fails the task.)
    state done "note=some jobs failed (status column of jobs.parquet)"
    exit 0
fi
if [[ $rc == 0 ]]; then state done; else state failed "exit=$rc"; fi
exit $rc
"#,
        study = job.study,
        id = job.study_id,
        chunks = job.chunks,
        jobs = job.jobs,
        version = env!("CARGO_PKG_VERSION"),
        last = n - 1,
        name = job.array_job_name,
        cpus = opts.cpus_per_task,
        common = common_directives(opts).trim_end(),
        prelude = script_prelude(exe, out, job).trim_end(),
        lock = LOCK,
        replicates = job
            .replicates
            .map(|r| format!(" --replicates {r}"))
            .unwrap_or_default(),
    )
}

/// The merge script `DIR/slurm/merge.sbatch`: `rollsweep merge` of every shard folder
/// into `DIR/merged`, unless that is already complete.
pub fn merge_script(opts: &SlurmOptions, exe: &str, out: &str, job: &JobFile) -> String {
    format!(
        r#"#!/bin/bash
# rollsweep merge for study "{study}" (id {id}): joins {out}/shard-0 .. shard-{last} into
# {out}/merged (jobs.parquet, cells.parquet, study.json: the bytes a single-machine run gives).
# Written by `rollsweep slurm` {version}. `--submit` queues it with --dependency=afterok on the
# array; if a task fails, Slurm drops this job (kill-on-invalid-dep): resubmit the task, then
#   sbatch --dependency=afterok:NEW_JOBID {out}/slurm/merge.sbatch
#SBATCH --job-name={name}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --chdir={out}
#SBATCH --output={out}/slurm/logs/merge.%j.out
#SBATCH --open-mode=append
#SBATCH --kill-on-invalid-dep=yes
{common}
STATE_NAME=merge
ARRAY_TASK=none
{prelude}
MERGED="$OUT/merged"
if [[ -f $MERGED/study.json ]]; then
    echo "$MERGED is already complete"
    state done "note=already merged"
    exit 0
fi
# A merge stopped half-way leaves a folder without study.json: rebuild it from the shards.
rm -rf -- "$MERGED"
shards=()
for ((k = 0; k < SHARDS; k++)); do shards+=("$OUT/shard-$k"); done
state running
"$ROLLSWEEP" merge --out "$MERGED" "${{shards[@]}}"
rc=$?
if [[ $rc == 1 && -f $MERGED/study.json ]]; then
    state done "note=some jobs failed (status column of jobs.parquet)"
    exit 0
fi
if [[ $rc == 0 ]]; then state done; else state failed "exit=$rc"; fi
exit $rc
"#,
        study = job.study,
        id = job.study_id,
        last = job.shards - 1,
        version = env!("CARGO_PKG_VERSION"),
        name = job.merge_job_name,
        common = common_directives(opts).trim_end(),
        prelude = script_prelude(exe, out, job).trim_end(),
    )
}

impl JobFile {
    /// Reads `DIR/slurm/job.json`; None when there is none.
    pub fn read(out: &Path) -> Result<Option<Self>, ClusterError> {
        let path = crate::layout::slurm_dir(out).join(crate::layout::JOB_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|source| ClusterError::BadJobFile { path, source }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(ClusterError::Io { path, source }),
        }
    }

    /// Writes `DIR/slurm/job.json` (atomically).
    pub(crate) fn write(&self, out: &Path) -> Result<(), ClusterError> {
        let path = crate::layout::slurm_dir(out).join(crate::layout::JOB_FILE);
        write_file(&path, &serde_json::to_string_pretty(self)?, false)
    }
}

/// Writes `path` through a temporary file and a rename, so that a reader never sees half
/// a file.
/// The temporary is created exclusively (a link planted at its name is not followed)
/// and made executable through its own handle.
pub(crate) fn write_file(path: &Path, text: &str, executable: bool) -> Result<(), ClusterError> {
    rollsweep_study::table::atomic_write(path, |mut file| {
        use std::io::Write;
        file.write_all(text.as_bytes())
            .map_err(rollsweep_study::StudyError::io(path))?;
        #[cfg(unix)]
        if executable {
            use std::os::unix::fs::PermissionsExt;
            file.set_permissions(std::fs::Permissions::from_mode(0o755))
                .map_err(rollsweep_study::StudyError::io(path))?;
        }
        #[cfg(not(unix))]
        let _ = executable;
        Ok(())
    })?;
    Ok(())
}
