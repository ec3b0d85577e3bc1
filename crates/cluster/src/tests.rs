//! Unit tests: status against the FakeScheduler for every shard and merge state, on
//! study folders written by the real engine (a tiny study: 8 one-job chunks of 0.5 s
//! simulated each); script generation, refusals and the Slurm stand-ins.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use rollsweep_study::{Plan, RunOptions, Shard, Silent, StudyFile};

use crate::layout::{LOCK, shard_dir, slurm_dir};
use crate::script::sh_quote;
use crate::status::StateFile;
use crate::*;

/// 2 cells x 4 replicates = 8 jobs in 8 chunks: with 4 shards, shard K owns chunks K
/// and K+4.
const TINY: &str = r#"
name = "cluster-tiny"
seed = 5
replicates = 4
chunk_size = 1
[base]
duration_s = 0.5
dt_s = 0.002
[base.road]
kind = "iso"
class = "C"
[[axis]]
path = "speed_kmh"
values = [45.0, 60.0]
"#;

fn tmp(name: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let d = std::env::temp_dir().join(format!(
        "rollsweep-cluster-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A source folder with the study file and a stand-in rollsweep binary.
fn source(name: &str, study: &str) -> (PathBuf, PathBuf) {
    let src = tmp(&format!("{name}-src"));
    std::fs::create_dir_all(&src).unwrap();
    let f = src.join("study.toml");
    std::fs::write(&f, study).unwrap();
    let exe = src.join("rollsweep");
    std::fs::write(&exe, "#!/bin/sh\n").unwrap();
    (f, exe)
}

fn options(name: &str, study: &str, shards: u64) -> SlurmOptions {
    let (f, exe) = source(name, study);
    SlurmOptions {
        study: f,
        out: tmp(name),
        shards,
        cpus_per_task: 1,
        rollsweep: Some(exe),
        ..SlurmOptions::default()
    }
}

/// A folder prepared by `prepare` (not submitted), with the plan the tasks would run.
struct Fixture {
    dir: PathBuf,
    plan: Plan,
    job: JobFile,
    fake: FakeScheduler,
}

impl Fixture {
    fn new(name: &str) -> Self {
        let fake = FakeScheduler::new();
        let p = prepare(&options(name, TINY, 4), &fake).unwrap();
        let copy = slurm_dir(&p.dir).join("study.toml");
        let plan = Plan::new(
            StudyFile::read(&copy).unwrap(),
            &copy.display().to_string(),
            None,
        )
        .unwrap();
        assert_eq!(plan.study_id, p.job.study_id);
        Self {
            dir: p.dir,
            plan,
            job: p.job,
            fake,
        }
    }

    /// Runs shard K with the real engine, then removes the chunks listed.
    fn run_shard(&self, k: u64, remove: &[u64]) {
        let d = shard_dir(&self.dir, k);
        let opt = RunOptions {
            resume: false,
            shard: Some(Shard { index: k, count: 4 }),
        };
        rollsweep_study::run::execute(&self.plan, &d, &opt, &Silent).unwrap();
        for &c in remove {
            std::fs::remove_file(crate::layout::chunk_path(&d, c)).unwrap();
        }
    }

    fn state(&self, name: &str, line: &str) {
        std::fs::write(
            slurm_dir(&self.dir).join(format!("state/{name}.state")),
            line,
        )
        .unwrap();
    }

    fn entry(&self, task: Option<u64>, job_id: &str, state: &str) -> QueueEntry {
        QueueEntry {
            job_id: job_id.into(),
            task,
            state: state.into(),
            name: self.job.array_job_name.clone(),
        }
    }

    fn merge_entry(&self, job_id: &str, state: &str) -> QueueEntry {
        QueueEntry {
            job_id: job_id.into(),
            task: None,
            state: state.into(),
            name: self.job.merge_job_name.clone(),
        }
    }

    /// `status` with the queue answering `queue` (None: cannot be asked).
    fn status(&self, queue: Option<Vec<QueueEntry>>) -> StatusReport {
        self.fake.set_queue(queue);
        status(
            &StatusOptions {
                dir: self.dir.clone(),
                shard: None,
                no_queue: false,
            },
            &self.fake,
        )
        .unwrap()
    }

    fn no_queue(&self) -> StatusReport {
        status(
            &StatusOptions {
                dir: self.dir.clone(),
                shard: None,
                no_queue: true,
            },
            &self.fake,
        )
        .unwrap()
    }
}

fn states(r: &StatusReport) -> Vec<ShardState> {
    r.shard_status.iter().map(|s| s.status).collect()
}

#[test]
fn status_from_the_files_alone() {
    use ShardState::*;
    let f = Fixture::new("files");
    // Prepared, nothing run: every shard missing, the merge not started.
    let r = f.no_queue();
    assert_eq!(states(&r), [Missing, Missing, Missing, Missing]);
    assert_eq!((r.shards, r.chunks, r.jobs), (4, 8, 8));
    assert!(!r.queue_checked && !r.all_done);
    assert_eq!(r.merge.status, MergeState::NotStarted);
    assert!(
        f.fake.queue_calls().is_empty(),
        "--no-queue asked the queue"
    );

    // 0 done; 1 failed with exit code and note; 2 missing; 3 running per its state file.
    f.run_shard(0, &[]);
    f.state(
        "shard-0",
        "done job=10 array=9_0 host=n1 at=2025-01-01T00:00:00Z\n",
    );
    f.run_shard(1, &[5]);
    f.state(
        "shard-1",
        "failed job=11 array=9_1 host=n2 at=2025-01-01T00:01:00Z exit=137 note=out of memory?\n",
    );
    f.run_shard(3, &[7]);
    f.state(
        "shard-3",
        "running job=13 array=9_3 host=n4 at=2025-01-01T00:02:00Z\n",
    );
    let r = f.no_queue();
    assert_eq!(states(&r), [Done, Failed, Missing, Running]);
    let s0 = &r.shard_status[0];
    assert_eq!((s0.chunks_present, s0.chunks_total), (2, 2));
    assert_eq!(s0.job_id.as_deref(), Some("10"));
    let s1 = &r.shard_status[1];
    assert_eq!((s1.chunks_present, s1.chunks_total), (1, 2));
    assert_eq!(s1.exit_code, Some(137));
    assert_eq!(s1.host.as_deref(), Some("n2"));
    assert_eq!(s1.array_task.as_deref(), Some("9_1"));
    assert_eq!(s1.at.as_deref(), Some("2025-01-01T00:01:00Z"));
    assert_eq!(s1.note.as_deref(), Some("out of memory?"));
    assert_eq!(r.counts.get(&Failed), Some(&1));
    assert_eq!(r.counts.get(&Missing), Some(&1));
    assert_eq!(
        r.next,
        Some(NextStep::Resubmit {
            shards: vec![1, 2],
            run_script: slurm_dir(&f.dir).join("run.sbatch"),
            merge_script: Some(slurm_dir(&f.dir).join("merge.sbatch")),
        })
    );

    // A task that says done with a chunk missing is failed; a lock without a state file
    // (run by hand) is incomplete; an empty state file counts as none.
    f.state(
        "shard-3",
        "done job=13 array=9_3 host=n4 at=2025-01-01T00:03:00Z\n",
    );
    f.run_shard(2, &[6]);
    f.state("shard-2", "");
    let r = f.no_queue();
    assert_eq!(states(&r), [Done, Failed, Incomplete, Failed]);
    assert_eq!(
        r.shard_status[3].note.as_deref(),
        Some("the task ended (done) with 1 of 2 chunks written")
    );
    assert!(
        r.shard_status[2]
            .note
            .as_deref()
            .unwrap()
            .contains("started without the sbatch script"),
        "{:?}",
        r.shard_status[2]
    );

    // One shard only: no resubmit advice; --shard out of range is an input error.
    let one = status(
        &StatusOptions {
            dir: f.dir.clone(),
            shard: Some(0),
            no_queue: true,
        },
        &f.fake,
    )
    .unwrap();
    assert_eq!(states(&one), [Done]);
    assert!(one.all_done);
    // Inherited from the CLI code: `all_done` covers the shards reported, so a single
    // done shard gets the "merge now" advice (a quirk kept by the move; see the report).
    assert!(matches!(one.next, Some(NextStep::MergeNow { .. })));
    let e = status(
        &StatusOptions {
            dir: f.dir.clone(),
            shard: Some(4),
            no_queue: true,
        },
        &f.fake,
    )
    .unwrap_err();
    assert!(e.is_input_error(), "{e}");
    assert_eq!(e.to_string(), "--shard 4: the study has shards 0..3");
}

#[test]
fn status_from_the_queue() {
    use ShardState::*;
    let f = Fixture::new("queue");
    f.run_shard(0, &[]);
    f.run_shard(1, &[5]);
    f.state(
        "shard-1",
        "running job=21 array=20_1 host=n2 at=2025-01-01T00:00:00Z\n",
    );
    f.state(
        "shard-3",
        "running job=555 array=none host=n4 at=2025-01-01T00:00:00Z\n",
    );

    // The queue cannot be asked: the state files are trusted.
    let r = f.status(None);
    assert!(!r.queue_checked);
    assert_eq!(states(&r), [Done, Running, Missing, Running]);
    assert_eq!(
        f.fake.queue_calls(),
        [vec![
            f.job.array_job_name.clone(),
            f.job.merge_job_name.clone()
        ]]
    );

    // An empty queue: the tasks the state files call running were lost.
    let r = f.status(Some(vec![]));
    assert!(r.queue_checked);
    assert_eq!(states(&r), [Done, Failed, Missing, Failed]);
    assert!(
        r.shard_status[1]
            .note
            .as_deref()
            .unwrap()
            .contains("job 21 is no longer queued"),
        "{:?}",
        r.shard_status[1]
    );

    // Found by array index or by the job id of the state file; files win for a shard
    // whose chunks are all there; another study's array of the same index is ignored.
    let other = QueueEntry {
        job_id: "99".into(),
        task: Some(2),
        state: "RUNNING".into(),
        name: "rollsweep-other-00000000".into(),
    };
    let r = f.status(Some(vec![
        f.entry(Some(0), "20", "RUNNING"),
        f.entry(Some(1), "20", "PENDING"),
        other.clone(),
        f.entry(None, "555", "RUNNING"),
    ]));
    assert_eq!(states(&r), [Done, Pending, Missing, Running]);
    assert_eq!(r.shard_status[1].job_id.as_deref(), Some("20"));
    assert_eq!(r.shard_status[1].note, None);
    assert_eq!(r.shard_status[3].job_id.as_deref(), Some("555"));

    // Requeued counts as pending, completing as running, both with the word as a note.
    let r = f.status(Some(vec![
        f.entry(Some(1), "20", "REQUEUED"),
        f.entry(Some(2), "20", "COMPLETING"),
        f.entry(Some(3), "20", "REQUEUE_HOLD"),
    ]));
    assert_eq!(states(&r), [Done, Pending, Running, Pending]);
    assert_eq!(r.shard_status[1].note.as_deref(), Some("squeue: REQUEUED"));
    assert_eq!(
        r.shard_status[2].note.as_deref(),
        Some("squeue: COMPLETING")
    );

    // A queued merge is not resubmitted with the shards.
    let r = f.status(Some(vec![f.merge_entry("30", "PENDING"), other]));
    assert_eq!(r.merge.status, MergeState::Pending);
    assert_eq!(r.merge.note.as_deref(), Some("job 30 waits for the shards"));
    assert!(matches!(
        r.next,
        Some(NextStep::Resubmit { ref shards, merge_script: None, .. }) if shards == &[1, 2, 3]
    ));
}

#[test]
fn status_of_the_merge() {
    let f = Fixture::new("merge");
    for k in 0..4 {
        f.run_shard(k, &[]);
    }
    // Every shard done, no merge yet: the advice is to submit it.
    let r = f.status(Some(vec![]));
    assert!(r.all_done);
    assert_eq!(r.counts.get(&ShardState::Done), Some(&4));
    assert_eq!(r.merge.status, MergeState::NotStarted);
    assert_eq!(
        r.next,
        Some(NextStep::MergeNow {
            merge_script: slurm_dir(&f.dir).join("merge.sbatch")
        })
    );
    // Queued or running per the queue.
    let r = f.status(Some(vec![f.merge_entry("40", "RUNNING")]));
    assert_eq!((r.merge.status, r.merge.note), (MergeState::Running, None));
    // Running per its state file: trusted without the queue, lost with it.
    f.state(
        "merge",
        "running job=41 array=none host=n1 at=2025-01-01T00:00:00Z\n",
    );
    assert_eq!(f.no_queue().merge.status, MergeState::Running);
    let r = f.status(Some(vec![]));
    assert_eq!(r.merge.status, MergeState::Failed);
    assert_eq!(
        r.merge.note.as_deref(),
        Some("lost; see slurm/logs/merge.41.out")
    );
    assert_eq!(r.next, None);
    // Failed with its exit code.
    f.state(
        "merge",
        "failed job=42 array=none host=n1 at=2025-01-01T00:00:00Z exit=2\n",
    );
    let r = f.no_queue();
    assert_eq!(r.merge.status, MergeState::Failed);
    assert_eq!(
        r.merge.note.as_deref(),
        Some("exit 2; see slurm/logs/merge.42.out")
    );
    // Done once DIR/merged/study.json exists (the real merge of the four shards).
    let shards: Vec<PathBuf> = (0..4).map(|k| shard_dir(&f.dir, k)).collect();
    rollsweep_study::run::merge(&shards, &f.dir.join("merged")).unwrap();
    f.state(
        "merge",
        "done job=43 array=none host=n1 at=2025-01-01T00:00:00Z note=already merged\n",
    );
    let r = f.status(Some(vec![f.merge_entry("43", "COMPLETING")]));
    assert_eq!(r.merge.status, MergeState::Done);
    assert_eq!(r.merge.note.as_deref(), Some("already merged"));
    assert_eq!(r.merge.dir, f.dir.join("merged"));
    assert_eq!(r.next, None);
}

#[test]
fn status_of_foreign_and_broken_shard_folders() {
    use ShardState::*;
    let f = Fixture::new("foreign");
    f.run_shard(0, &[]);
    // Shard 1: a corrupt lock. Shard 2: another study's shard 2/4. Shard 3: a full run
    // of this very study.
    let d1 = shard_dir(&f.dir, 1);
    std::fs::create_dir_all(&d1).unwrap();
    std::fs::write(d1.join(LOCK), "{ not json").unwrap();
    let other = Plan::new(
        StudyFile::from_toml(&TINY.replace("seed = 5", "seed = 6"), "other.toml").unwrap(),
        "other.toml",
        None,
    )
    .unwrap();
    rollsweep_study::run::execute(
        &other,
        &shard_dir(&f.dir, 2),
        &RunOptions {
            resume: false,
            shard: Some(Shard { index: 2, count: 4 }),
        },
        &Silent,
    )
    .unwrap();
    rollsweep_study::run::execute(
        &f.plan,
        &shard_dir(&f.dir, 3),
        &RunOptions::default(),
        &Silent,
    )
    .unwrap();
    let r = f.status(Some(vec![f.entry(Some(2), "50", "RUNNING")]));
    assert_eq!(states(&r), [Done, Failed, Failed, Failed]);
    assert!(r.shard_status[1].note.as_deref().unwrap().contains(LOCK));
    let n2 = r.shard_status[2].note.as_deref().unwrap();
    assert!(
        n2.contains(&format!("holds study {} shard 2/4", other.study_id)),
        "{n2}"
    );
    let n3 = r.shard_status[3].note.as_deref().unwrap();
    assert!(n3.contains("shard none (a full run)"), "{n3}");
}

#[test]
fn status_refuses_folders_that_are_not_studies() {
    let fake = FakeScheduler::new();
    let opts = |dir: &Path| StatusOptions {
        dir: dir.to_path_buf(),
        shard: None,
        no_queue: false,
    };
    let empty = tmp("status-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = status(&opts(&empty), &fake).unwrap_err();
    assert!(
        matches!(e, ClusterError::NotAStudyFolder { .. }) && e.is_input_error(),
        "{e}"
    );
    let e = status(&opts(&tmp("status-nowhere")), &fake).unwrap_err();
    assert!(
        matches!(e, ClusterError::ReadFolder { .. }) && e.is_input_error(),
        "{e}"
    );
    // A job file naming another study than the one its shards and study copy hold.
    let f = Fixture::new("mismatch");
    f.run_shard(0, &[]);
    let path = slurm_dir(&f.dir).join("job.json");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace(&f.job.study_id, "0123456789abcdef");
    std::fs::write(&path, text).unwrap();
    let e = status(&opts(&f.dir), &fake).unwrap_err();
    assert!(
        matches!(e, ClusterError::StudyMismatch { .. }) && e.is_input_error(),
        "{e}"
    );
    std::fs::write(&path, "{").unwrap();
    let e = status(&opts(&f.dir), &fake).unwrap_err();
    assert!(
        matches!(e, ClusterError::BadJobFile { .. }) && e.is_input_error(),
        "{e}"
    );
}

#[test]
fn status_of_shards_run_by_hand_does_not_ask_the_queue() {
    // DIR/shard-K folders without DIR/slurm: the plan and shard count come from a lock.
    let f = Fixture::new("by-hand");
    let dir = tmp("by-hand-bare");
    std::fs::create_dir_all(&dir).unwrap();
    let opt = |k| RunOptions {
        resume: false,
        shard: Some(Shard { index: k, count: 4 }),
    };
    rollsweep_study::run::execute(&f.plan, &shard_dir(&dir, 1), &opt(1), &Silent).unwrap();
    let fake = FakeScheduler::new();
    fake.set_queue(Some(vec![]));
    let r = status(
        &StatusOptions {
            dir: dir.clone(),
            shard: None,
            no_queue: false,
        },
        &fake,
    )
    .unwrap();
    assert!(fake.queue_calls().is_empty());
    assert!(!r.queue_checked);
    assert_eq!(r.study_id, f.plan.study_id);
    use ShardState::*;
    assert_eq!(states(&r), [Missing, Done, Missing, Missing]);
    // No scripts to resubmit with.
    assert_eq!(r.next, None);
}

#[test]
fn state_file_lines() {
    let s =
        StateFile::parse("failed job=12 array=none host=n1 at=T exit=143 note=a b=c d\n").unwrap();
    assert_eq!(s.word, "failed");
    assert_eq!(s.get("job").as_deref(), Some("12"));
    assert_eq!(s.get("array"), None, "none reads as absent");
    assert_eq!(s.get("exit").as_deref(), Some("143"));
    assert_eq!(s.get("note").as_deref(), Some("a b=c d"));
    assert!(StateFile::parse("").is_none());
    assert_eq!(StateFile::parse("done").unwrap().word, "done");
}

#[test]
fn prepare_writes_the_scripts_and_the_job_file() {
    let fake = FakeScheduler::new();
    let mut o = options("scripts", TINY, 4);
    o.partition = Some("debug".into());
    o.time = Some("1-00:00:00".into());
    o.cpus_per_task = 4;
    o.max_running = Some(2);
    o.replicates = Some(3);
    o.sbatch_args = vec!["--account=proj42".into(), "--qos=low".into()];
    let p = prepare(&o, &fake).unwrap();
    assert!(fake.submissions().is_empty() && fake.queue_calls().is_empty());
    assert!(!p.submitted_now);
    let out = p.dir.to_str().unwrap().to_string();
    assert_eq!(p.dir, std::path::absolute(&o.out).unwrap());
    assert_eq!(p.merged_dir, p.dir.join("merged"));
    // 2 cells x 3 replicates (the override) = 6 one-job chunks.
    assert_eq!((p.job.shards, p.job.chunks, p.job.jobs), (4, 6, 6));
    assert_eq!(p.job.array_job_name, job_name("cluster-tiny", &out));
    assert_eq!(
        p.job.merge_job_name,
        format!("{}-merge", p.job.array_job_name)
    );
    assert_eq!(JobFile::read(&p.dir).unwrap().as_ref(), Some(&p.job));
    assert_eq!(
        std::fs::read_to_string(slurm_dir(&p.dir).join("study.toml")).unwrap(),
        TINY
    );
    for d in ["logs", "state"] {
        assert!(slurm_dir(&p.dir).join(d).is_dir(), "{d}");
    }
    let run = std::fs::read_to_string(&p.run_script).unwrap();
    let exe = o.rollsweep.as_ref().unwrap().to_str().unwrap();
    for line in [
        "#!/bin/bash\n".to_string(),
        format!("\n#SBATCH --job-name={}\n", p.job.array_job_name),
        "\n#SBATCH --array=0-3%2\n".into(),
        "\n#SBATCH --cpus-per-task=4\n".into(),
        format!("\n#SBATCH --chdir={out}\n"),
        format!("\n#SBATCH --output={out}/slurm/logs/shard-%a.%A.out\n"),
        "\n#SBATCH --partition=debug\n#SBATCH --time=1-00:00:00\n#SBATCH --account=proj42\n#SBATCH --qos=low\n".into(),
        format!("\nROLLSWEEP='{exe}'\nOUT='{out}'\n"),
        "\nSHARDS=4\n".into(),
        " --replicates 3 --out \"$SHARD_DIR\" --shard \"$K/$SHARDS\"".into(),
        format!("! -e $SHARD_DIR/{LOCK} ]]"),
    ] {
        assert!(run.contains(&line), "run.sbatch lacks {line:?}:\n{run}");
    }
    let merge = std::fs::read_to_string(&p.merge_script).unwrap();
    for line in [
        format!("\n#SBATCH --job-name={}\n", p.job.merge_job_name),
        "\n#SBATCH --kill-on-invalid-dep=yes\n".into(),
        "\n#SBATCH --cpus-per-task=1\n".into(),
        format!("\n#SBATCH --output={out}/slurm/logs/merge.%j.out\n"),
        "\n#SBATCH --partition=debug\n#SBATCH --time=1-00:00:00\n#SBATCH --account=proj42\n#SBATCH --qos=low\n".into(),
        "\"$ROLLSWEEP\" merge --out \"$MERGED\" \"${shards[@]}\"".into(),
    ] {
        assert!(merge.contains(&line), "merge.sbatch lacks {line:?}:\n{merge}");
    }
    assert!(!merge.contains("--array"), "{merge}");
    // Directives come before the first command (sbatch stops reading them there).
    for script in [&run, &merge] {
        let last_directive = script.rfind("\n#SBATCH").unwrap();
        let first_command = script.find("\nset -u").unwrap();
        assert!(last_directive < first_command, "{script}");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&p.run_script)
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o755);
    }
    // Without max_running, the plain array; with notes on uneven shards.
    assert_eq!(
        p.notes,
        [Note::Uneven {
            chunks: 6,
            shards: 4
        }]
    );
    let p2 = prepare(&options("scripts-plain", TINY, 1), &fake).unwrap();
    let run2 = std::fs::read_to_string(&p2.run_script).unwrap();
    assert!(run2.contains("\n#SBATCH --array=0-0\n"), "{run2}");
    assert!(
        !run2.contains("--partition") && !run2.contains("--replicates"),
        "{run2}"
    );
    assert!(p2.notes.is_empty());
}

#[test]
fn quoting_and_job_names() {
    assert_eq!(sh_quote("plain"), "'plain'");
    assert_eq!(sh_quote("it's"), r"'it'\''s'");
    assert_eq!(sh_quote(""), "''");
    let a = job_name("road roughness/€", "/data/a");
    assert!(a.starts_with("rollsweep-road_roughness__-"), "{a}");
    assert_eq!(a, job_name("road roughness/€", "/data/a"), "stable");
    assert_ne!(a, job_name("road roughness/€", "/data/b"));
    let long = job_name(&"x".repeat(100), "/d");
    assert_eq!(long.len(), "rollsweep-".len() + 40 + 1 + 8, "{long}");
}

#[test]
fn prepare_refuses_bad_flags_before_writing() {
    let fake = FakeScheduler::new();
    let refuse = |change: &dyn Fn(&mut SlurmOptions), want: &str| {
        let mut o = options("refuse", TINY, 2);
        change(&mut o);
        let e = prepare(&o, &fake).unwrap_err();
        assert!(e.is_input_error(), "{want}: {e} ({:?})", e.kind());
        assert!(e.to_string().contains(want), "{want}: {e}");
        assert!(!o.out.exists(), "{want}: wrote {}", o.out.display());
    };
    refuse(&|o| o.shards = 0, "--shards 0: must be >= 1");
    refuse(&|o| o.cpus_per_task = 0, "--cpus-per-task 0: must be >= 1");
    refuse(
        &|o| o.max_running = Some(0),
        "--max-running 0: must be >= 1",
    );
    refuse(
        &|o| o.partition = Some("a b".into()),
        r#"--partition "a b": must be one word without quotes"#,
    );
    refuse(
        &|o| o.time = Some(String::new()),
        r#"--time "": must be one word"#,
    );
    refuse(
        &|o| o.sbatch_args = vec!["--comment='x'".into()],
        "--sbatch-arg \"--comment='x'\": must be one word",
    );
    refuse(
        &|o| o.sbatch_args = vec!["account=x".into()],
        r#"--sbatch-arg "account=x": expected an sbatch option"#,
    );
    refuse(
        &|o| o.shards = 9,
        "--shards 9: the study has only 8 chunks of 1 jobs",
    );
    refuse(&|o| o.out = o.out.join("with space"), "contains ' '");
    refuse(&|o| o.out = o.out.join("p%a"), "contains '%'");
    refuse(&|o| o.out = o.out.join("$HOME"), "contains '$'");
    refuse(
        &|o| o.rollsweep = Some("/nonexistent/rollsweep".into()),
        "--rollsweep /nonexistent/rollsweep: no such file",
    );
    refuse(
        &|o| o.study = o.study.with_file_name("missing.toml"),
        "missing.toml",
    );
    refuse(
        &|o| std::fs::write(&o.study, "name = 3\n").unwrap(),
        "study.toml",
    );
    let adaptive = TINY.replace(
        "[[axis]]",
        "[risk]\nadaptive = { target = \"two_wheel_lift\", half_width = 0.1, batch = 2, max_replicates = 8 }\n[[axis]]",
    );
    refuse(
        &|o| std::fs::write(&o.study, &adaptive).unwrap(),
        "[risk.adaptive] studies decide their jobs round by round",
    );
    let e = prepare(
        &SlurmOptions {
            shards: 0,
            ..options("kinds", TINY, 1)
        },
        &fake,
    )
    .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    assert!(matches!(e, ClusterError::InvalidFlag { ref flag, .. } if flag == "--shards"));
}

#[test]
fn prepare_refuses_other_folders_and_rewrites_its_own() {
    let fake = FakeScheduler::new();
    let o = options("again", TINY, 2);
    // A non-empty folder that `prepare` did not write.
    std::fs::create_dir_all(&o.out).unwrap();
    std::fs::write(o.out.join("notes.txt"), "mine").unwrap();
    let e = prepare(&o, &fake).unwrap_err();
    assert!(
        matches!(e, ClusterError::NotEmpty { .. }) && e.is_input_error(),
        "{e}"
    );
    std::fs::remove_file(o.out.join("notes.txt")).unwrap();
    // An empty existing folder is fine; the same study and count may be rewritten.
    let first = prepare(&o, &fake).unwrap();
    let again = prepare(
        &SlurmOptions {
            partition: Some("long".into()),
            ..o.clone()
        },
        &fake,
    )
    .unwrap();
    assert_eq!(first.job, again.job);
    assert!(
        std::fs::read_to_string(&again.run_script)
            .unwrap()
            .contains("#SBATCH --partition=long")
    );
    // Another shard count, or another study, is refused.
    let e = prepare(
        &SlurmOptions {
            shards: 4,
            ..o.clone()
        },
        &fake,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ClusterError::PreparedForOther {
                old_shards: 2,
                shards: 4,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("use another --out"), "{e}");
    let other = options("again-other", &TINY.replace("seed = 5", "seed = 6"), 2);
    let e = prepare(
        &SlurmOptions {
            out: o.out.clone(),
            ..other
        },
        &fake,
    )
    .unwrap_err();
    assert!(matches!(e, ClusterError::PreparedForOther { .. }), "{e}");
}

#[test]
fn submit_queues_the_merge_behind_the_array() {
    let fake = FakeScheduler::new();
    let o = SlurmOptions {
        submit: true,
        ..options("submit", TINY, 2)
    };
    let p = prepare(&o, &fake).unwrap();
    assert!(p.submitted_now);
    let subs = fake.submissions();
    assert_eq!(subs.len(), 2);
    assert_eq!(
        (subs[0].script.as_path(), subs[0].after_ok.as_deref()),
        (p.run_script.as_path(), None)
    );
    assert_eq!(
        (subs[1].script.as_path(), subs[1].after_ok.as_deref()),
        (p.merge_script.as_path(), Some(subs[0].job_id.as_str()))
    );
    assert!(subs[0].text.contains("#SBATCH --array=0-1"));
    let want = Submitted {
        array_job_id: "1000".into(),
        merge_job_id: "1001".into(),
    };
    assert_eq!(p.job.submitted.as_ref(), Some(&want));
    assert_eq!(
        JobFile::read(&p.dir).unwrap().unwrap().submitted,
        Some(want.clone())
    );
    // A first submit asks no queue (nothing of this folder can be queued yet).
    assert!(fake.queue_calls().is_empty());

    // Again while jobs of the folder are queued: refused, nothing submitted.
    fake.set_queue(Some(vec![QueueEntry {
        job_id: "1000".into(),
        task: Some(1),
        state: "RUNNING".into(),
        name: p.job.array_job_name.clone(),
    }]));
    let e = prepare(&o, &fake).unwrap_err();
    assert!(matches!(e, ClusterError::StillQueued { ref job_ids, .. } if job_ids == &["1000"]));
    assert!(e.is_input_error());
    assert_eq!(fake.submissions().len(), 2);
    // Rewritten without submitting: the old job ids stay.
    let p = prepare(
        &SlurmOptions {
            submit: false,
            ..o.clone()
        },
        &fake,
    )
    .unwrap();
    assert_eq!(p.job.submitted, Some(want));

    // The merge submission refused: the array's id is recorded all the same.
    let fake = FakeScheduler::new();
    fake.refuse_submissions_from(1);
    let o = SlurmOptions {
        submit: true,
        ..options("submit-half", TINY, 2)
    };
    let e = prepare(&o, &fake).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Scheduler, "{e}");
    let job = JobFile::read(&std::path::absolute(&o.out).unwrap())
        .unwrap()
        .unwrap();
    assert_eq!(
        job.submitted,
        Some(Submitted {
            array_job_id: "1000".into(),
            merge_job_id: String::new(),
        })
    );
}

#[test]
fn sbatch_and_squeue_output() {
    assert_eq!(parse_sbatch_parsable("sbatch", "123\n").unwrap(), "123");
    assert_eq!(
        parse_sbatch_parsable("sbatch", "123;cluster1\n").unwrap(),
        "123"
    );
    for bad in ["", "\n", "Submitted batch job 5", "12a"] {
        let e = parse_sbatch_parsable("sbatch", bad).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Scheduler, "{bad:?}");
    }
    let q = parse_squeue("7 0 RUNNING rollsweep-a\n8 N/A PENDING rollsweep-a-merge\nshort line\n");
    assert_eq!(
        q,
        [
            QueueEntry {
                job_id: "7".into(),
                task: Some(0),
                state: "RUNNING".into(),
                name: "rollsweep-a".into(),
            },
            QueueEntry {
                job_id: "8".into(),
                task: None,
                state: "PENDING".into(),
                name: "rollsweep-a-merge".into(),
            },
        ]
    );
}

/// The real `Slurm` against stand-in `sbatch` and `squeue` scripts that log their
/// arguments: the same command lines as before the move, and their failures classified.
#[cfg(unix)]
#[test]
fn slurm_calls_sbatch_and_squeue_with_these_arguments() {
    use std::os::unix::fs::PermissionsExt;
    let d = tmp("standins");
    std::fs::create_dir_all(&d).unwrap();
    let script = |name: &str, body: &str| {
        let p = d.join(name);
        std::fs::write(
            &p,
            format!(
                "#!/bin/sh\necho \"$@\" >>'{}/{name}.log'\n{body}",
                d.display()
            ),
        )
        .unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        p
    };
    let sbatch = script("sbatch", "echo '4242;cl'\n");
    let squeue = script("squeue", "echo '7 1 PENDING a'\necho '8 N/A RUNNING b'\n");
    let s = Slurm::with_programs(&sbatch, &squeue);
    let job = Path::new("/x/run.sbatch");
    assert_eq!(s.submit(job, None).unwrap(), "4242");
    assert_eq!(s.submit(job, Some("41")).unwrap(), "4242");
    let log = std::fs::read_to_string(d.join("sbatch.log")).unwrap();
    assert_eq!(
        log,
        "--parsable /x/run.sbatch\n--parsable --dependency=afterok:41 /x/run.sbatch\n"
    );
    let q = s.queue(&["a", "b"]).unwrap();
    assert_eq!(q.len(), 2);
    assert_eq!(
        std::fs::read_to_string(d.join("squeue.log")).unwrap(),
        "-h -r -o %A %K %T %j --name=a,b\n"
    );

    let refusing = script("sbatch-no", "echo 'invalid partition' >&2\nexit 1\n");
    let failing_queue = script("squeue-no", "exit 1\n");
    let s = Slurm::with_programs(&refusing, &failing_queue);
    let e = s.submit(job, Some("41")).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Scheduler);
    assert_eq!(
        e.to_string(),
        format!(
            "{} --dependency=afterok:41 /x/run.sbatch: invalid partition",
            refusing.display()
        )
    );
    assert_eq!(s.queue(&["a"]), None);

    let s = Slurm::with_programs(d.join("absent-sbatch"), d.join("absent-squeue"));
    let e = s.submit(job, None).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::MissingProgram, "{e}");
    assert!(!e.is_input_error());
    assert!(std::error::Error::source(&e).is_some());
    assert!(e.to_string().contains("submit them by hand"), "{e}");
    assert_eq!(s.queue(&["a"]), None);
}
