//! `rollsweep slurm`, `status` and `merge` on a cluster: the Slurm tests submit to a real
//! Slurm (scripts/slurm-up.sh starts a single-node one), the others need none.
//!
//! The two that need a Slurm are `#[ignore]`d, so `cargo test` lists them as "ignored"
//! rather than passing them unseen; `cargo test --workspace --test cli -- --ignored
//! external_` runs them (.ci/run does, after scripts/slurm-up.sh), and there a missing
//! Slurm is a failure, never a skip.

use crate::bin::{bin, rollsweep};
use crate::common::{outputs, s};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// 2 cells x 20 replicates = 40 jobs in 14 chunks: 3 or 4 chunks per shard of 4.
const SMALL: &str = r#"
name = "slurm-small"
seed = 11
replicates = 20
chunk_size = 3
[base]
duration_s = 3.0
dt_s = 0.002
[base.road]
kind = "iso"
class = "C"
[[axis]]
path = "speed_kmh"
values = [45.0, 60.0]
"#;

/// The Slurm tests share one small cluster; one at a time keeps their timing honest.
static SLURM: Mutex<()> = Mutex::new(());

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn dir(name: &str) -> PathBuf {
    crate::common::fresh("slurm", name)
}

fn study_file(name: &str, text: &str) -> PathBuf {
    crate::common::study_file("slurm", name, text)
}

fn status_json(d: &Path, extra: &[&str]) -> (Option<i32>, serde_json::Value) {
    let mut args = vec!["status", s(d), "--json"];
    args.extend_from_slice(extra);
    let o = rollsweep(&args);
    let v = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("status --json: {e}\n{}", String::from_utf8_lossy(&o.stderr)));
    (o.status.code(), v)
}

fn shard_status(v: &serde_json::Value, k: usize) -> String {
    v["shard_status"][k]["status"].as_str().unwrap().to_string()
}

/// True when `sinfo` answers (asked once: without a controller it takes ~9 s to give up).
fn slurm_answers() -> bool {
    static UP: OnceLock<bool> = OnceLock::new();
    *UP.get_or_init(|| {
        Command::new("sinfo")
            .args(["-h", "-o", "%T"])
            .output()
            .is_ok_and(|o| o.status.success() && !o.stdout.trim_ascii().is_empty())
    })
}

/// Fails the test unless a Slurm answers: it runs only when asked for (`--ignored`), so a
/// missing Slurm is an error, not a skip.
fn need_slurm(test: &str) {
    assert!(
        slurm_answers(),
        "{test}: no Slurm (`sinfo` does not answer); start one with scripts/slurm-up.sh (root), or leave out --ignored"
    );
}

fn sbatch(args: &[&str]) -> String {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .unwrap();
    ok(&o).trim().split(';').next().unwrap().to_string()
}

fn queued(names: &[&str]) -> Vec<String> {
    let o = Command::new("squeue")
        .args([
            "-h",
            "-r",
            "-o",
            "%i %T",
            &format!("--name={}", names.join(",")),
        ])
        .output()
        .unwrap();
    // A controller that stops answering must fail the test, not read as "nothing queued".
    assert!(
        o.status.success(),
        "squeue: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// The job names `rollsweep slurm` gave this folder.
fn job_names(out: &Path) -> (String, String) {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("slurm/job.json")).unwrap())
            .unwrap();
    (
        v["array_job_name"].as_str().unwrap().into(),
        v["merge_job_name"].as_str().unwrap().into(),
    )
}

fn logs(out: &Path) -> String {
    let mut text = String::new();
    if let Ok(entries) = std::fs::read_dir(out.join("slurm/logs")) {
        for e in entries.flatten() {
            text += &format!(
                "--- {}\n{}\n",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    text
}

/// Polls squeue until no job of `out`'s study is queued or running; on timeout cancels
/// them (by id) and fails with the logs.
fn wait_for_queue(out: &Path, timeout: Duration) {
    let (a, m) = job_names(out);
    let start = Instant::now();
    loop {
        let q = queued(&[&a, &m]);
        if q.is_empty() {
            return;
        }
        if start.elapsed() > timeout {
            for line in &q {
                let id = line.split_whitespace().next().unwrap();
                let _ = Command::new("scancel").arg(id).status();
            }
            panic!("jobs still queued after {timeout:?}: {q:?}\n{}", logs(out));
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

#[test]
#[ignore = "needs a running Slurm (scripts/slurm-up.sh): cargo test --workspace --test cli -- --ignored external_"]
fn external_four_shards_on_slurm_match_a_single_run() {
    let _guard = SLURM.lock().unwrap_or_else(|e| e.into_inner());
    need_slurm("external_four_shards_on_slurm_match_a_single_run");
    let f = study_file("four", SMALL);
    let single = dir("four-single");
    ok(&rollsweep(&["run", s(&f), "--out", s(&single), "--quiet"]));

    let out = dir("four-out");
    let v: serde_json::Value = serde_json::from_str(&ok(&rollsweep(&[
        "slurm",
        s(&f),
        "--out",
        s(&out),
        "--shards",
        "4",
        "--time",
        "10:00",
        "--submit",
        "--json",
    ])))
    .unwrap();
    let array_id = v["job"]["submitted"]["array_job_id"].as_str().unwrap();
    assert!(
        !v["job"]["submitted"]["merge_job_id"]
            .as_str()
            .unwrap()
            .is_empty()
    );
    let script = std::fs::read_to_string(out.join("slurm/run.sbatch")).unwrap();
    assert!(
        script.contains("#SBATCH --array=0-3") && script.contains(env!("CARGO_BIN_EXE_rollsweep")),
        "{script}"
    );
    // The jobs read the copy, not the submit directory's file.
    std::fs::remove_file(&f).unwrap();

    wait_for_queue(&out, Duration::from_secs(240));
    assert!(
        out.join("merged/study.json").is_file(),
        "no merged result\n{}",
        logs(&out)
    );
    assert_eq!(
        outputs(&single),
        outputs(&out.join("merged")),
        "merged bytes differ from the single run"
    );
    for k in 0..4 {
        assert!(
            out.join(format!("slurm/logs/shard-{k}.{array_id}.out"))
                .is_file(),
            "{}",
            logs(&out)
        );
        let state =
            std::fs::read_to_string(out.join(format!("slurm/state/shard-{k}.state"))).unwrap();
        assert!(state.starts_with("done job="), "shard {k}: {state}");
    }
    let (code, st) = status_json(&out, &[]);
    assert_eq!(code, Some(0), "{st}");
    assert_eq!(st["counts"]["done"], 4, "{st}");
    assert_eq!(st["merge"]["status"], "done", "{st}");
    assert_eq!(st["queue_checked"], true, "{st}");
}

#[test]
#[ignore = "needs a running Slurm (scripts/slurm-up.sh): cargo test --workspace --test cli -- --ignored external_"]
fn external_a_cancelled_task_resubmitted_alone_gives_the_same_bytes() {
    let _guard = SLURM.lock().unwrap_or_else(|e| e.into_inner());
    need_slurm("external_a_cancelled_task_resubmitted_alone_gives_the_same_bytes");
    // 6000 jobs in 80 chunks: each shard is a few seconds on one thread, long enough to
    // cancel one in the middle.
    let study = SMALL
        .replace("replicates = 20", "replicates = 3000")
        .replace("chunk_size = 3", "chunk_size = 75");
    let f = study_file("cancel", &study);
    // The single-machine reference runs beside the cluster (one thread; it also slows the
    // shards, which widens the window for the cancel).
    let single = dir("cancel-single");
    let reference = bin()
        .args([
            "run",
            s(&f),
            "--out",
            s(&single),
            "--threads",
            "1",
            "--quiet",
        ])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();

    let out = dir("cancel-out");
    let v: serde_json::Value = serde_json::from_str(&ok(&rollsweep(&[
        "slurm",
        s(&f),
        "--out",
        s(&out),
        "--shards",
        "4",
        "--cpus-per-task",
        "1",
        "--submit",
        "--json",
    ])))
    .unwrap();
    let array_id = v["job"]["submitted"]["array_job_id"]
        .as_str()
        .unwrap()
        .to_string();
    let (array_name, _) = job_names(&out);

    // Cancel task 2 once it has written a couple of its 20 chunks. Only complete chunk
    // files count: a task killed while writing leaves its `chunk-K.parquet.tmp` behind,
    // which status (rightly) does not count.
    let chunks2 = || {
        std::fs::read_dir(out.join("shard-2/chunks"))
            .map(|d| {
                d.flatten()
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".parquet"))
                    .count()
            })
            .unwrap_or(0)
    };
    let start = Instant::now();
    while chunks2() < 2 {
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "task 2 never started\n{}",
            logs(&out)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("scancel")
        .arg(format!("{array_id}_2"))
        .status()
        .unwrap();
    assert!(st.success());
    let start = Instant::now();
    while queued(&[&array_name])
        .iter()
        .any(|l| l.starts_with(&format!("{array_id}_2 ")))
    {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "task 2 does not stop"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let cut = chunks2();
    assert!(
        cut < 20,
        "task 2 finished before the cancel landed; the test needs a slower shard"
    );
    // The merge is dropped (afterok can never be met; kill-on-invalid-dep) once the rest ends.
    wait_for_queue(&out, Duration::from_secs(240));
    assert!(
        !out.join("merged/study.json").exists(),
        "merged despite a cancelled shard"
    );

    let (code, st) = status_json(&out, &[]);
    assert_eq!(code, Some(1), "{st}");
    assert_eq!(shard_status(&st, 2), "failed", "{st}");
    for k in [0, 1, 3] {
        assert_eq!(shard_status(&st, k), "done", "{st}");
    }
    assert_eq!(st["shard_status"][2]["chunks_present"], cut as u64, "{st}");
    // The script's TERM trap recorded the cancel (exit 143), not just a lost task.
    assert_eq!(st["shard_status"][2]["exit_code"], 143, "{st}");
    assert_ne!(st["merge"]["status"], "done", "{st}");
    let o = rollsweep(&["status", s(&out)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("resubmit: sbatch --array=2 "), "{text}");

    // What users do: resubmit the task alone, then the merge behind it.
    let run = out.join("slurm/run.sbatch");
    let merge = out.join("slurm/merge.sbatch");
    let again = sbatch(&["--array=2", s(&run)]);
    sbatch(&[&format!("--dependency=afterok:{again}"), s(&merge)]);
    wait_for_queue(&out, Duration::from_secs(240));
    assert!(
        out.join("merged/study.json").is_file(),
        "no merged result\n{}",
        logs(&out)
    );
    let reference = reference.wait_with_output().unwrap();
    assert!(reference.status.success(), "reference run failed");
    assert_eq!(
        outputs(&single),
        outputs(&out.join("merged")),
        "merged bytes differ from the single run"
    );
    // The resubmitted task resumed: it reused the chunks written before the cancel.
    let log = std::fs::read_to_string(out.join(format!("slurm/logs/shard-2.{again}.out"))).unwrap();
    assert!(log.contains(&format!("{cut} more reused")), "{log}");
    let (code, st) = status_json(&out, &[]);
    assert_eq!(
        (code, st["counts"]["done"].as_u64()),
        (Some(0), Some(4)),
        "{st}"
    );
}

#[test]
fn merge_refuses_missing_duplicate_and_foreign_shards_with_exit_2() {
    let f = study_file("refuse", SMALL);
    let shards: Vec<PathBuf> = (0..3)
        .map(|k| {
            let d = dir(&format!("refuse-{k}"));
            ok(&rollsweep(&[
                "run",
                s(&f),
                "--out",
                s(&d),
                "--shard",
                &format!("{k}/3"),
                "--quiet",
            ]));
            d
        })
        .collect();
    let other = study_file("refuse-other", &SMALL.replace("seed = 11", "seed = 12"));
    let foreign = dir("refuse-foreign");
    ok(&rollsweep(&[
        "run",
        s(&other),
        "--out",
        s(&foreign),
        "--shard",
        "2/3",
        "--quiet",
    ]));
    let refuse = |args: &[&Path], what: &str| {
        let m = dir("refuse-merged");
        let mut a = vec!["merge", "--out", s(&m)];
        a.extend(args.iter().map(|p| s(p)));
        let o = rollsweep(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(what), "{what}: {err}");
        assert!(!m.join("study.json").exists());
    };
    refuse(&[&shards[0], &shards[1]], "missing");
    refuse(
        &[&shards[0], &shards[1], &shards[2], &shards[1]],
        "duplicate",
    );
    refuse(&[&shards[0], &shards[1], &foreign], "belongs to study");
    // And the complete set merges to the single-run bytes.
    let single = dir("refuse-single");
    ok(&rollsweep(&["run", s(&f), "--out", s(&single), "--quiet"]));
    let merged = dir("refuse-ok");
    ok(&rollsweep(&[
        "merge",
        "--out",
        s(&merged),
        s(&shards[0]),
        s(&shards[1]),
        s(&shards[2]),
    ]));
    assert_eq!(outputs(&single), outputs(&merged));
}

#[test]
fn status_reports_done_failed_running_incomplete_and_missing() {
    let f = study_file("status", SMALL);
    let out = dir("status-out");
    // Written, not submitted: needs no Slurm.
    let text = ok(&rollsweep(&[
        "slurm",
        s(&f),
        "--out",
        s(&out),
        "--shards",
        "5",
        "--partition",
        "debug",
    ]));
    assert!(
        text.contains("sbatch") && text.contains("run.sbatch"),
        "{text}"
    );
    for file in ["run.sbatch", "merge.sbatch", "study.toml", "job.json"] {
        assert!(out.join("slurm").join(file).is_file(), "{file}");
    }
    let script = std::fs::read_to_string(out.join("slurm/run.sbatch")).unwrap();
    assert!(
        script.contains("#SBATCH --array=0-4") && script.contains("#SBATCH --partition=debug"),
        "{script}"
    );
    let copy = out.join("slurm/study.toml");
    let run_shard = |k: u64| {
        let d = out.join(format!("shard-{k}"));
        ok(&rollsweep(&[
            "run",
            s(&copy),
            "--out",
            s(&d),
            "--shard",
            &format!("{k}/5"),
            "--quiet",
        ]));
        d
    };
    let state = |k: u64, line: &str| {
        std::fs::write(out.join(format!("slurm/state/shard-{k}.state")), line).unwrap()
    };
    // 14 chunks over 5 shards: shards 0..3 own 3 chunks, shard 4 owns 2.
    // 0 done; 1 failed (a chunk missing, exit 137); 2 missing; 3 running; 4 started by hand.
    run_shard(0);
    state(0, "done job=10 array=9_0 host=n1 at=2025-01-01T00:00:00Z\n");
    let d1 = run_shard(1);
    std::fs::remove_file(d1.join("chunks/chunk-00000006.parquet")).unwrap();
    state(
        1,
        "failed job=11 array=9_1 host=n2 at=2025-01-01T00:01:00Z exit=137 note=out of memory?\n",
    );
    let d3 = run_shard(3);
    std::fs::remove_file(d3.join("chunks/chunk-00000013.parquet")).unwrap();
    state(
        3,
        "running job=999999 array=9_3 host=n4 at=2025-01-01T00:02:00Z\n",
    );
    let d4 = run_shard(4);
    std::fs::remove_file(d4.join("chunks/chunk-00000004.parquet")).unwrap();

    let (code, v) = status_json(&out, &["--no-queue"]);
    assert_eq!(code, Some(1), "{v}");
    assert_eq!(v["shards"], 5);
    assert_eq!(v["chunks"], 14);
    assert_eq!(v["queue_checked"], false);
    let got: Vec<String> = (0..5).map(|k| shard_status(&v, k)).collect();
    assert_eq!(
        got,
        ["done", "failed", "missing", "running", "incomplete"],
        "{v}"
    );
    let r1 = &v["shard_status"][1];
    assert_eq!(
        (r1["chunks_present"].as_u64(), r1["chunks_total"].as_u64()),
        (Some(2), Some(3)),
        "{v}"
    );
    assert_eq!(
        (r1["exit_code"].as_i64(), r1["host"].as_str()),
        (Some(137), Some("n2")),
        "{v}"
    );
    assert_eq!(r1["note"], "out of memory?");
    assert_eq!(v["shard_status"][0]["chunks_present"], 3);
    assert_eq!(v["merge"]["status"], "not started");
    // With a live Slurm the queue is asked: job 999999 is gone, so shard 3 was lost.
    if slurm_answers() {
        let (_, v) = status_json(&out, &[]);
        assert_eq!(
            (v["queue_checked"].as_bool(), shard_status(&v, 3).as_str()),
            (Some(true), "failed"),
            "{v}"
        );
    }
    // One shard: exit 0 when it is done, 1 when not.
    assert_eq!(
        rollsweep(&["status", s(&out), "--shard", "0", "--no-queue"])
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        rollsweep(&["status", s(&out), "--shard", "1", "--no-queue"])
            .status
            .code(),
        Some(1)
    );
    assert_eq!(
        rollsweep(&["status", s(&out), "--shard", "5"])
            .status
            .code(),
        Some(2)
    );
    // The text form names the shards to resubmit.
    let o = rollsweep(&["status", s(&out), "--no-queue"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("resubmit: sbatch --array=1,2,4 "), "{text}");
    // Preparing the same folder again for another shard count is refused; a foreign shard
    // folder is reported as failed.
    let o = rollsweep(&["slurm", s(&f), "--out", s(&out), "--shards", "4"]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let other = study_file("status-other", &SMALL.replace("seed = 11", "seed = 12"));
    ok(&rollsweep(&[
        "run",
        s(&other),
        "--out",
        s(&out.join("shard-2")),
        "--shard",
        "2/5",
        "--quiet",
    ]));
    let (_, v) = status_json(&out, &["--no-queue"]);
    assert_eq!(shard_status(&v, 2), "failed", "{v}");
    assert!(
        v["shard_status"][2]["note"]
            .as_str()
            .unwrap()
            .contains("holds study"),
        "{v}"
    );
    // Not a study folder: exit 2.
    let empty = dir("status-empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_eq!(rollsweep(&["status", s(&empty)]).status.code(), Some(2));
    // More shards than chunks is refused before anything is written.
    let o = rollsweep(&[
        "slurm",
        s(&f),
        "--out",
        s(&dir("status-many")),
        "--shards",
        "15",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
