//! `rollsweep slurm` and `rollsweep status`: one study across a Slurm cluster (issue 8).
//!
//! `slurm` writes an sbatch array script (one array task per shard, each a
//! `rollsweep run --shard K/N --resume` into its own folder) and a merge script that
//! `--submit` queues behind the array with `afterok`. The scripts record each task's
//! state in a small file; `status` reads those and counts each shard's chunk files
//! against the plan rebuilt from the shard's lock. Layout of `DIR`:
//!
//! ```text
//! DIR/slurm/study.toml            the study file, copied (jobs do not read the submit dir)
//! DIR/slurm/run.sbatch            the shard array: --array=0-(N-1)
//! DIR/slurm/merge.sbatch          the merge job
//! DIR/slurm/job.json              what was written and submitted (study id, N, job ids)
//! DIR/slurm/logs/shard-K.JOBID.out, merge.JOBID.out
//! DIR/slurm/state/shard-K.state   "running job=.. array=.. host=.. at=.." / "done .." / "failed .. exit=.."
//! DIR/slurm/state/merge.state
//! DIR/shard-K/                    study.lock.json, chunks/chunk-XXXXXXXX.parquet
//! DIR/merged/                     jobs.parquet, cells.parquet, study.json (the result)
//! ```
//!
//! The state files live outside the shard folders on purpose: `run` refuses a non-empty
//! folder without a lock, so a file written there before the run would block it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use clap::Args;
use serde::{Deserialize, Serialize};

use rollsweep_study::run::{LOCK, chunk_path, read_lock};
use rollsweep_study::{Plan, Shard, StudyFile};

use crate::exit::{CmdResult, Failure};

/// `slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The study file (copied to DIR/slurm/study.toml).
    pub study: PathBuf,
    /// Output folder: shards go to DIR/shard-K, the merged result to DIR/merged.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of shards = array tasks (at most the study's chunk count).
    #[arg(long, value_name = "N")]
    pub shards: u64,
    /// Slurm partition (default: the cluster's default partition).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit per task, in sbatch syntax (e.g. 2:00:00 or 1-00:00:00).
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// CPUs per array task; each task runs that many worker threads.
    #[arg(long, value_name = "C", default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Override the file's replicate count.
    #[arg(long, value_name = "R")]
    pub replicates: Option<u64>,
    /// Run at most M array tasks at once (sbatch --array=0-(N-1)%M).
    #[arg(long, value_name = "M")]
    pub max_running: Option<u64>,
    /// Extra sbatch option for both scripts, e.g. `--sbatch-arg=--account=proj42`.
    /// Repeatable.
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// The rollsweep binary the jobs run (default: this one; it must be visible on the
    /// compute nodes under the same path).
    #[arg(long, value_name = "PATH")]
    pub rollsweep: Option<PathBuf>,
    /// Submit both scripts with sbatch and print the job ids.
    #[arg(long)]
    pub submit: bool,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// A study folder written by `rollsweep slurm` (or one holding DIR/shard-K folders).
    pub dir: PathBuf,
    /// Report shard K only (and exit 0 only when it is done).
    #[arg(long, value_name = "K")]
    pub shard: Option<u64>,
    /// Trust the state files: do not ask squeue which tasks are queued or still alive.
    #[arg(long)]
    pub no_queue: bool,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `DIR/slurm/job.json`: what `rollsweep slurm` wrote, so `status` and a second
/// `rollsweep slurm` into the same folder know the study and the shard count.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct JobFile {
    /// Study name.
    study: String,
    /// Study id (with any replicates override applied).
    study_id: String,
    /// Number of shards.
    shards: u64,
    /// Chunks of the study.
    chunks: u64,
    /// Jobs of the study.
    jobs: u64,
    /// Replicates override passed to every task, if any.
    replicates: Option<u64>,
    /// The binary the scripts call.
    rollsweep: PathBuf,
    /// Slurm job name of the array.
    array_job_name: String,
    /// Slurm job name of the merge job.
    merge_job_name: String,
    /// Job ids of the last `--submit`.
    submitted: Option<Submitted>,
}

/// Job ids of one submission.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Submitted {
    array_job_id: String,
    merge_job_id: String,
}

const JOB_FILE: &str = "job.json";

fn slurm_dir(out: &Path) -> PathBuf {
    out.join("slurm")
}

fn shard_dir(out: &Path, k: u64) -> PathBuf {
    out.join(format!("shard-{k}"))
}

fn read_job_file(out: &Path) -> Result<Option<JobFile>, Failure> {
    let path = slurm_dir(out).join(JOB_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Failure::Input(format!("{}: {e}", path.display()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Failure::Other(format!("{}: {e}", path.display()))),
    }
}

fn write_file(path: &Path, text: &str, executable: bool) -> Result<(), Failure> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| Failure::Other(format!("{}: {e}", tmp.display())))?;
    #[cfg(unix)]
    if executable {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(0o755))?;
    }
    #[cfg(not(unix))]
    let _ = executable;
    std::fs::rename(&tmp, path).map_err(|e| Failure::Other(format!("{}: {e}", path.display())))
}

/// A Slurm job name: `rollsweep-NAME-HASH`, HASH from the absolute output folder, so two
/// folders of one study never mistake each other's jobs (status finds tasks by name,
/// also those resubmitted by hand). FNV-1a 64: stable across builds and platforms.
fn job_name(study: &str, out: &str) -> String {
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
fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A path written into `#SBATCH` lines and the scripts: absolute, UTF-8, and without the
/// characters sbatch's directive parser or its `%` patterns would misread.
fn script_path(p: &Path, what: &str) -> Result<String, Failure> {
    let s = p
        .to_str()
        .ok_or_else(|| Failure::Input(format!("{what} {}: not UTF-8", p.display())))?;
    if let Some(c) = s
        .chars()
        .find(|c| c.is_whitespace() || "%'\"\\$`".contains(*c))
    {
        return Err(Failure::Input(format!(
            "{what} {s}: contains {c:?}, which sbatch directives cannot carry; use another path"
        )));
    }
    Ok(s.to_string())
}

fn check_option(value: &str, flag: &str) -> Result<(), Failure> {
    if value.is_empty()
        || value
            .chars()
            .any(|c| c.is_whitespace() || c == '\'' || c == '"')
    {
        return Err(Failure::Input(format!(
            "{flag} {value:?}: must be one word without quotes"
        )));
    }
    Ok(())
}

/// The `#SBATCH` lines both scripts share.
fn common_directives(args: &SlurmArgs) -> String {
    let mut s = String::new();
    if let Some(p) = &args.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(t) = &args.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    for a in &args.sbatch_args {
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

fn run_script(args: &SlurmArgs, exe: &str, out: &str, job: &JobFile) -> String {
    let n = job.shards;
    let array = match args.max_running {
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
    # Every chunk is written: exit 1 meant jobs that failed or diverged, which are rows
    # with a status in jobs.parquet, not a failed shard; let the merge run.
    state done "note=some jobs failed or diverged (status column of jobs.parquet)"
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
        cpus = args.cpus_per_task,
        common = common_directives(args).trim_end(),
        prelude = script_prelude(exe, out, job).trim_end(),
        lock = LOCK,
        replicates = job
            .replicates
            .map(|r| format!(" --replicates {r}"))
            .unwrap_or_default(),
    )
}

fn merge_script(args: &SlurmArgs, exe: &str, out: &str, job: &JobFile) -> String {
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
    state done "note=some jobs failed or diverged (status column of jobs.parquet)"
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
        common = common_directives(args).trim_end(),
        prelude = script_prelude(exe, out, job).trim_end(),
    )
}

/// Runs `sbatch --parsable ARGS` and returns the job id.
fn sbatch(args: &[&str]) -> Result<String, Failure> {
    let o = Command::new("sbatch").arg("--parsable").args(args).output().map_err(|e| {
        Failure::Other(format!(
            "sbatch: {e} (not on a Slurm login node? the scripts are written; submit them by hand)"
        ))
    })?;
    if !o.status.success() {
        return Err(Failure::Other(format!(
            "sbatch {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let text = String::from_utf8_lossy(&o.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(Failure::Other(format!(
            "sbatch printed {:?}, not a job id",
            text.trim()
        )));
    }
    Ok(id)
}

/// One line of `squeue -h -r -o '%A %K %T %j'`.
#[derive(Debug, Clone)]
struct QueueEntry {
    job_id: String,
    /// Array task index (None for a plain job).
    task: Option<u64>,
    /// PENDING, RUNNING, COMPLETING, ...
    state: String,
    name: String,
}

/// The queued and running jobs with these names, or None when squeue is absent or fails
/// (then `status` trusts the state files).
fn queue(names: &[&str]) -> Option<Vec<QueueEntry>> {
    let o = Command::new("squeue")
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
    let text = String::from_utf8_lossy(&o.stdout);
    Some(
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
            .collect(),
    )
}

pub fn slurm(args: &SlurmArgs) -> CmdResult {
    if args.shards == 0 {
        return Err(Failure::Input("--shards 0: must be >= 1".into()));
    }
    if args.cpus_per_task == 0 {
        return Err(Failure::Input("--cpus-per-task 0: must be >= 1".into()));
    }
    if args.max_running == Some(0) {
        return Err(Failure::Input("--max-running 0: must be >= 1".into()));
    }
    for (v, flag) in args
        .partition
        .iter()
        .map(|p| (p, "--partition"))
        .chain(args.time.iter().map(|t| (t, "--time")))
        .chain(args.sbatch_args.iter().map(|a| (a, "--sbatch-arg")))
    {
        check_option(v, flag)?;
    }
    if let Some(a) = args.sbatch_args.iter().find(|a| !a.starts_with('-')) {
        return Err(Failure::Input(format!(
            "--sbatch-arg {a:?}: expected an sbatch option such as --account=NAME"
        )));
    }
    let text = std::fs::read_to_string(&args.study)
        .map_err(|e| Failure::Input(format!("{}: {e}", args.study.display())))?;
    let study = StudyFile::from_toml(&text, &args.study.display().to_string())?;
    let plan = Plan::new(study, &args.study.display().to_string(), args.replicates)?;
    if plan.adaptive().is_some() {
        return Err(Failure::Input(format!(
            "{}: [risk.adaptive] studies decide their jobs round by round and cannot be sharded; run them on one machine",
            args.study.display()
        )));
    }
    // Every cell is validated now rather than in N queued tasks.
    plan.resolve_cells()?;
    let chunks = plan.chunks();
    if args.shards > chunks {
        return Err(Failure::Input(format!(
            "--shards {}: the study has only {chunks} chunks of {} jobs (a shard is a set of chunks); \
             use at most {chunks} shards or a smaller chunk_size",
            args.shards, plan.study.chunk_size
        )));
    }
    let out = std::path::absolute(&args.out)?;
    let out_s = script_path(&out, "--out")?;
    let exe = match &args.rollsweep {
        Some(p) => std::path::absolute(p)?,
        None => std::env::current_exe()?,
    };
    if !exe.is_file() {
        return Err(Failure::Input(format!(
            "--rollsweep {}: no such file",
            exe.display()
        )));
    }
    let exe_s = script_path(&exe, "rollsweep binary")?;

    let name = job_name(&plan.study.name, &out_s);
    let mut job = JobFile {
        study: plan.study.name.clone(),
        study_id: plan.study_id.clone(),
        shards: args.shards,
        chunks,
        jobs: plan.total_jobs,
        replicates: args.replicates,
        rollsweep: exe.clone(),
        merge_job_name: format!("{name}-merge"),
        array_job_name: name,
        submitted: None,
    };
    // A folder already prepared for this study and shard count may be rewritten (new
    // partition, time, ...); anything else is refused.
    if let Some(old) = read_job_file(&out)? {
        if old.study_id != job.study_id || old.shards != job.shards {
            return Err(Failure::Input(format!(
                "{} was prepared for study {} in {} shards, not {} in {}; use another --out",
                out.display(),
                old.study_id,
                old.shards,
                job.study_id,
                job.shards
            )));
        }
        if args.submit {
            let names = [old.array_job_name.as_str(), old.merge_job_name.as_str()];
            if let Some(q) = queue(&names).filter(|q| !q.is_empty()) {
                let ids: Vec<&str> = q.iter().map(|e| e.job_id.as_str()).collect();
                return Err(Failure::Input(format!(
                    "jobs of this study are still queued or running ({}); see `rollsweep status {}`",
                    ids.join(", "),
                    out.display()
                )));
            }
        }
        job.submitted = old.submitted;
    } else if out.exists() && std::fs::read_dir(&out)?.next().is_some() {
        return Err(Failure::Input(format!(
            "{}: exists and is not empty; use a new folder",
            out.display()
        )));
    }

    let sd = slurm_dir(&out);
    std::fs::create_dir_all(sd.join("logs"))?;
    std::fs::create_dir_all(sd.join("state"))?;
    write_file(&sd.join("study.toml"), &text, false)?;
    let run_path = sd.join("run.sbatch");
    let merge_path = sd.join("merge.sbatch");
    write_file(&run_path, &run_script(args, &exe_s, &out_s, &job), true)?;
    write_file(&merge_path, &merge_script(args, &exe_s, &out_s, &job), true)?;
    write_file(
        &sd.join(JOB_FILE),
        &serde_json::to_string_pretty(&job)?,
        false,
    )?;

    if args.submit {
        let run_s = run_path.to_string_lossy();
        let merge_s = merge_path.to_string_lossy();
        let array_id = sbatch(&[&run_s])?;
        // Record the array at once: if the merge submission fails, status still sees it.
        job.submitted = Some(Submitted {
            array_job_id: array_id.clone(),
            merge_job_id: String::new(),
        });
        write_file(
            &sd.join(JOB_FILE),
            &serde_json::to_string_pretty(&job)?,
            false,
        )?;
        let merge_id = sbatch(&[&format!("--dependency=afterok:{array_id}"), &merge_s])?;
        job.submitted = Some(Submitted {
            array_job_id: array_id,
            merge_job_id: merge_id,
        });
        write_file(
            &sd.join(JOB_FILE),
            &serde_json::to_string_pretty(&job)?,
            false,
        )?;
    }

    if args.json {
        let v = serde_json::json!({
            "dir": out,
            "run_script": run_path,
            "merge_script": merge_path,
            "merged_dir": out.join("merged"),
            "job": job,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "study {} (id {}): {} jobs in {chunks} chunks, {} shards (~{} chunks each), {} CPU(s) per task",
        job.study,
        job.study_id,
        job.jobs,
        job.shards,
        chunks.div_ceil(job.shards),
        args.cpus_per_task
    );
    println!("wrote {} and {}", run_path.display(), merge_path.display());
    match &job.submitted {
        Some(s) if args.submit => {
            println!(
                "submitted array job {} ({} tasks) and merge job {} (afterok)",
                s.array_job_id, job.shards, s.merge_job_id
            );
        }
        _ => {
            println!("submit: sbatch {}", run_path.display());
            println!(
                "  then: sbatch --dependency=afterok:ARRAY_JOBID {}",
                merge_path.display()
            );
        }
    }
    println!("watch:  rollsweep status {}", out.display());
    println!(
        "result: {}/merged (jobs.parquet, cells.parquet, study.json)",
        out.display()
    );
    if chunks < 2 * job.shards {
        eprintln!(
            "note: {chunks} chunks over {} shards is under 2 per shard; shards will be uneven \
             (consider fewer shards or a smaller chunk_size)",
            job.shards
        );
    }
    if job.shards > 1000 {
        eprintln!(
            "note: {} array tasks: many clusters cap arrays at MaxArraySize (default 1001)",
            job.shards
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Where a shard stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
enum ShardState {
    /// Every chunk of the shard is present.
    Done,
    /// Its task runs (per squeue, or per the state file when the queue is not checked).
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

/// The parsed state file: `WORD key=value ... [note=free text]`.
#[derive(Debug, Clone, Default)]
struct StateFile {
    word: String,
    fields: BTreeMap<String, String>,
}

impl StateFile {
    fn read(path: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(path).ok()?;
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

    fn get(&self, key: &str) -> Option<String> {
        self.fields
            .get(key)
            .filter(|v| v.as_str() != "none")
            .cloned()
    }
}

#[derive(Debug, Clone, Serialize)]
struct ShardReport {
    shard: u64,
    status: ShardState,
    chunks_present: u64,
    chunks_total: u64,
    job_id: Option<String>,
    array_task: Option<String>,
    host: Option<String>,
    at: Option<String>,
    exit_code: Option<i64>,
    note: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
struct MergeReport {
    /// done, running, pending, failed or "not started".
    status: String,
    dir: PathBuf,
    note: Option<String>,
}

/// The plan of `dir`'s study: from the first shard lock (as `merge` rebuilds it), else
/// from DIR/slurm/study.toml and job.json (nothing has started yet).
fn plan_of(dir: &Path, job: Option<&JobFile>) -> Result<(Plan, u64), Failure> {
    let mut shard_ks: Vec<u64> = std::fs::read_dir(dir)
        .map_err(|e| Failure::Input(format!("{}: {e}", dir.display())))?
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
            let study = StudyFile::from_toml(&lock.study_toml, &lock.origin)?;
            let plan = Plan::new(study, &lock.origin, None)?;
            return Ok((plan, job.map_or(shard.count, |j| j.shards)));
        }
    }
    let Some(job) = job else {
        return Err(Failure::Input(format!(
            "{}: neither DIR/slurm/{JOB_FILE} (from `rollsweep slurm`) nor shard folders DIR/shard-K with a {LOCK}",
            dir.display()
        )));
    };
    let path = slurm_dir(dir).join("study.toml");
    let study = StudyFile::read(&path)?;
    Ok((
        Plan::new(study, &path.display().to_string(), job.replicates)?,
        job.shards,
    ))
}

fn shard_report(
    dir: &Path,
    plan: &Plan,
    shard: Shard,
    queue: Option<&[QueueEntry]>,
    array_name: &str,
) -> Result<ShardReport, Failure> {
    let k = shard.index;
    let sdir = shard_dir(dir, k);
    let owned: Vec<u64> = (0..plan.chunks()).filter(|&c| shard.owns(c)).collect();
    let state = StateFile::read(
        &slurm_dir(dir)
            .join("state")
            .join(format!("shard-{k}.state")),
    );
    let mut r = ShardReport {
        shard: k,
        status: ShardState::Missing,
        chunks_present: 0,
        chunks_total: owned.len() as u64,
        job_id: state.as_ref().and_then(|s| s.get("job")),
        array_task: state.as_ref().and_then(|s| s.get("array")),
        host: state.as_ref().and_then(|s| s.get("host")),
        at: state.as_ref().and_then(|s| s.get("at")),
        exit_code: state
            .as_ref()
            .and_then(|s| s.get("exit"))
            .and_then(|e| e.parse().ok()),
        note: state.as_ref().and_then(|s| s.get("note")),
    };
    let lock = match read_lock(&sdir) {
        Ok(l) => l,
        Err(e) => {
            r.status = ShardState::Failed;
            r.note = Some(e.to_string());
            return Ok(r);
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
            return Ok(r);
        }
        r.chunks_present = owned
            .iter()
            .filter(|&&c| chunk_path(&sdir, c).exists())
            .count() as u64;
        if r.chunks_present == r.chunks_total {
            r.status = ShardState::Done;
            return Ok(r);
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
        return Ok(r);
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
    Ok(r)
}

fn merge_report(dir: &Path, queue: Option<&[QueueEntry]>, merge_name: &str) -> MergeReport {
    let merged = dir.join("merged");
    let state = StateFile::read(&slurm_dir(dir).join("state").join("merge.state"));
    let (status, note) = if merged.join("study.json").is_file() {
        (
            "done".to_string(),
            state.as_ref().and_then(|s| s.get("note")),
        )
    } else if let Some(e) = queue.and_then(|q| q.iter().find(|e| e.name == merge_name)) {
        let note = (e.state == "PENDING").then(|| format!("job {} waits for the shards", e.job_id));
        (
            if e.state == "PENDING" {
                "pending"
            } else {
                "running"
            }
            .to_string(),
            note,
        )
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
                ("failed".to_string(), Some(format!("{exit}{log}")))
            }
            Some(s) if s.word == "running" => ("running".to_string(), None),
            _ => ("not started".to_string(), None),
        }
    };
    MergeReport {
        status,
        dir: merged,
        note,
    }
}

pub fn status(args: &StatusArgs) -> CmdResult {
    let dir = &args.dir;
    let job = read_job_file(dir)?;
    let (plan, shards) = plan_of(dir, job.as_ref())?;
    if let Some(j) = &job
        && j.study_id != plan.study_id
    {
        return Err(Failure::Input(format!(
            "{}: job.json names study {}, the shards hold {}",
            dir.display(),
            j.study_id,
            plan.study_id
        )));
    }
    if let Some(k) = args.shard
        && k >= shards
    {
        return Err(Failure::Input(format!(
            "--shard {k}: the study has shards 0..{}",
            shards - 1
        )));
    }
    // Only folders written by `rollsweep slurm` have jobs to look for.
    let names = job
        .as_ref()
        .map(|j| (j.array_job_name.clone(), j.merge_job_name.clone()));
    let (array_name, merge_name) = names.clone().unwrap_or_default();
    // The queue first, then the files: a task that ends in between is then seen done.
    let q = if args.no_queue || names.is_none() {
        None
    } else {
        queue(&[&array_name, &merge_name])
    };
    let ks: Vec<u64> = match args.shard {
        Some(k) => vec![k],
        None => (0..shards).collect(),
    };
    let reports = ks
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
        .collect::<Result<Vec<_>, _>>()?;
    let merge = merge_report(dir, q.as_deref(), &merge_name);
    let mut counts: BTreeMap<ShardState, u64> = BTreeMap::new();
    for r in &reports {
        *counts.entry(r.status).or_default() += 1;
    }
    let all_done = reports.iter().all(|r| r.status == ShardState::Done);
    let code = if all_done {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    };

    if args.json {
        let counts: BTreeMap<String, u64> = counts
            .iter()
            .map(|(s, n)| {
                (
                    serde_json::to_value(s)
                        .ok()
                        .and_then(|v| v.as_str().map(String::from))
                        .unwrap_or_default(),
                    *n,
                )
            })
            .collect();
        let v = serde_json::json!({
            "dir": dir,
            "study": plan.study.name,
            "study_id": plan.study_id,
            "shards": shards,
            "chunks": plan.chunks(),
            "jobs": plan.total_jobs,
            "queue_checked": q.is_some(),
            "counts": counts,
            "all_done": all_done,
            "shard_status": reports,
            "merge": merge,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(code);
    }

    println!(
        "study {} (id {}): {} shards, {} chunks, {} jobs; queue {}",
        plan.study.name,
        plan.study_id,
        shards,
        plan.chunks(),
        plan.total_jobs,
        if q.is_some() {
            "checked with squeue"
        } else {
            "not checked"
        }
    );
    println!(
        "{:>6}  {:<10}  {:>9}  {:<10}  {:<12}  {:<20}  note",
        "shard", "status", "chunks", "job", "host", "at"
    );
    for r in &reports {
        let status = serde_json::to_value(r.status)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        let mut note = r.note.clone().unwrap_or_default();
        if let Some(c) = r.exit_code {
            note = format!("exit {c}{}{note}", if note.is_empty() { "" } else { "; " });
        }
        println!(
            "{:>6}  {:<10}  {:>9}  {:<10}  {:<12}  {:<20}  {note}",
            r.shard,
            status,
            format!("{}/{}", r.chunks_present, r.chunks_total),
            r.job_id.as_deref().unwrap_or("-"),
            r.host.as_deref().unwrap_or("-"),
            r.at.as_deref().unwrap_or("-"),
        );
    }
    let summary: Vec<String> = counts
        .iter()
        .map(|(s, n)| {
            format!(
                "{n} {}",
                serde_json::to_value(s)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            )
        })
        .collect();
    println!("shards: {}", summary.join(", "));
    println!(
        "merge: {}{}",
        merge.status,
        merge
            .note
            .as_deref()
            .map(|n| format!(" ({n})"))
            .unwrap_or_default()
    );
    let redo: Vec<String> = reports
        .iter()
        .filter(|r| {
            matches!(
                r.status,
                ShardState::Failed | ShardState::Missing | ShardState::Incomplete
            )
        })
        .map(|r| r.shard.to_string())
        .collect();
    let run_sbatch = slurm_dir(dir).join("run.sbatch");
    let merge_sbatch = slurm_dir(dir).join("merge.sbatch");
    if !redo.is_empty() && run_sbatch.is_file() && args.shard.is_none() {
        println!(
            "resubmit: sbatch --array={} {}",
            redo.join(","),
            run_sbatch.display()
        );
        if merge.status != "pending" {
            println!(
                "   merge: sbatch --dependency=afterok:NEW_JOBID {}",
                merge_sbatch.display()
            );
        }
    } else if all_done && merge.status == "not started" && merge_sbatch.is_file() {
        println!("merge now: sbatch {}", merge_sbatch.display());
    }
    Ok(code)
}
