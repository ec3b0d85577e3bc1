//! `rollsweep plan / run / merge` end to end, including a real kill -9 and resume.

use crate::bin::{bin, rollsweep};
use crate::common::{outputs, s};
use std::path::PathBuf;
use std::time::Duration;

const STUDY: &str = r#"
name = "cli-small"
seed = 5
replicates = 24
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

fn dir(name: &str) -> PathBuf {
    crate::common::fresh("cli-study", name)
}

fn study_file(name: &str, text: &str) -> PathBuf {
    crate::common::study_file("cli-study", name, text)
}

#[test]
fn plan_prints_counts_and_an_estimate() {
    let f = study_file("plan", STUDY);
    let o = rollsweep(&["plan", s(&f), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["plan"]["cells"], 2);
    assert_eq!(v["plan"]["jobs"], 48);
    assert_eq!(v["plan"]["chunks"], 16);
    assert!(v["estimated_seconds"].as_f64().unwrap() > 0.0);
    if cfg!(target_os = "linux") {
        // CPU time, so the estimate does not swing with the machine's load.
        assert_eq!(v["measured_as"], "CPU time");
    }
    let o = rollsweep(&["plan", s(&f)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("axis speed_kmh: 45.0, 60.0")
            && text.contains("estimated run time")
            && text.contains("16 chunks of 3 jobs")
            && text.contains("an estimate"),
        "{text}"
    );
    // A study smaller than one chunk: "1 chunk of 8 jobs", not "1 chunks of 1000 jobs".
    let small = study_file(
        "plan-small",
        &STUDY
            .replace("replicates = 24", "replicates = 4")
            .replace("chunk_size = 3", "chunk_size = 1000"),
    );
    let text = String::from_utf8_lossy(&rollsweep(&["plan", s(&small)]).stdout).into_owned();
    assert!(text.contains("jobs 8, 1 chunk of 8 jobs"), "{text}");
}

/// The README's study example (the first TOML block of its "Studies" section) plans:
/// a user copying it gets a valid study, with the cells it describes.
#[test]
fn the_readme_study_example_plans() {
    let readme = include_str!("../../README.md");
    let section = &readme[readme.find("## Studies").unwrap()..];
    let start = section.find("```toml\n").unwrap() + "```toml\n".len();
    let text = &section[start..start + section[start..].find("```").unwrap()];
    let f = study_file("readme", text);
    let o = rollsweep(&["plan", s(&f), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // 2 explicit cells x 3 speeds x 2 coherence profiles, 500 replicates each.
    assert_eq!(v["plan"]["cells"], 12);
    assert_eq!(v["plan"]["jobs"], 6000);
    // With the README's `[report]` example appended it runs and reports what it says.
    let report_start = section.find("```toml\n[report]").unwrap() + "```toml\n".len();
    let report =
        &section[report_start..report_start + section[report_start..].find("```").unwrap()];
    let f = study_file("readme-report", &format!("{text}\n{report}"));
    let out = dir("readme-report-out");
    let o = rollsweep(&[
        "run",
        s(&f),
        "--out",
        s(&out),
        "--replicates",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = rollsweep(&["report", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "## Table 6: peak RCF1n with different road excitation",
        "**peak RCF1n** (peak_rcf1n)",
        "| smooth, speed_kmh = 54",
        "0.7227",
        "peak_rcf1n against speed_kmh",
        "example-rcf1n.svg",
        "example-road.svg",
        "One sentence per known reason",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}:\n{md}");
    }
}

#[test]
fn threads_do_not_change_the_bytes() {
    let f = study_file("threads", STUDY);
    let (a, b) = (dir("threads-1"), dir("threads-2"));
    assert!(
        rollsweep(&["run", s(&f), "--out", s(&a), "--threads", "1", "--quiet"])
            .status
            .success()
    );
    assert!(
        rollsweep(&["run", s(&f), "--out", s(&b), "--threads", "2", "--quiet"])
            .status
            .success()
    );
    assert_eq!(outputs(&a), outputs(&b));
    // Running again into the same folder is refused; --resume of a finished run is a no-op.
    let o = rollsweep(&["run", s(&f), "--out", s(&a), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    let o = rollsweep(&["run", s(&f), "--out", s(&a), "--resume"]);
    assert!(o.status.success());
    // Nothing ran: no "0 jobs run (0 chunks, 0 reused)" line, a plain sentence instead.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("jobs run"), "{err}");
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("was already complete: nothing to run"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(outputs(&a), outputs(&b));
}

#[test]
fn kill_9_then_resume_loses_nothing() {
    let f = study_file(
        "kill",
        &STUDY.replace("replicates = 24", "replicates = 150"),
    );
    let clean = dir("kill-clean");
    assert!(
        rollsweep(&["run", s(&f), "--out", s(&clean), "--quiet"])
            .status
            .success()
    );
    let out = dir("kill-out");
    let mut child = bin()
        .args(["run", s(&f), "--out", s(&out), "--threads", "1", "--quiet"])
        .spawn()
        .unwrap();
    // Kill once some chunks exist (or after 20 s, whichever first).
    for _ in 0..400 {
        // Complete chunks only: a chunk being written is `chunk-K.parquet.tmp`.
        let n = std::fs::read_dir(out.join("chunks"))
            .map(|d| {
                d.filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".parquet"))
                })
                .count()
            })
            .unwrap_or(0);
        if n >= 3 {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !out.join("jobs.parquet").exists() || out.join("study.json").exists(),
        "no output that looks complete"
    );
    // `status` reads a plain run folder: its chunks, not finished (exit 1).
    let st = rollsweep(&["status", s(&out), "--json"]);
    assert_eq!(
        st.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["kind"], "run", "{v}");
    assert_eq!(v["finished"], false, "{v}");
    assert_eq!(v["chunks"], 100, "{v}");
    let present = v["chunks_present"].as_u64().unwrap();
    assert!(present >= 1, "{v}");
    let text = crate::bin::stdout(&rollsweep(&["status", s(&out)]));
    assert!(
        text.contains(&format!("chunks: {present}/100 present")) && text.contains("--resume"),
        "{text}"
    );
    let o = rollsweep(&["run", s(&f), "--out", s(&out), "--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(outputs(&clean), outputs(&out));
    // The resume line counts the chunks the killed run left (it said "0 reused").
    let err = String::from_utf8_lossy(&o.stderr);
    let run = match 100 - present {
        1 => "1 chunk".to_string(),
        n => format!("{n} chunks"),
    };
    assert!(
        err.contains(&format!(
            "({run}, {present} more reused from the earlier run)"
        )),
        "{err}"
    );
    let st = rollsweep(&["status", s(&out), "--json"]);
    assert_eq!(st.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(
        (v["finished"].clone(), v["jobs_done"].clone()),
        (true.into(), 300.into()),
        "{v}"
    );
}

#[test]
fn bad_studies_exit_2_and_write_nothing() {
    for (name, text, needle) in [
        (
            "neg-speed",
            STUDY.replace("values = [45.0, 60.0]", "values = [45.0, -60.0]"),
            "-60",
        ),
        (
            "unknown-key",
            STUDY.replace("seed = 5", "seed = 5\nreplicate = 3"),
            "replicate",
        ),
        (
            "bad-class",
            STUDY.replace("class = \"C\"", "class = \"K\""),
            "K",
        ),
        (
            "neg-reps",
            STUDY.replace("replicates = 24", "replicates = -24"),
            "replicates",
        ),
        (
            "too-big",
            STUDY.replace("replicates = 24", "replicates = 24\nmax_jobs = 20"),
            "max_jobs",
        ),
        // Grid expressions (issue 23): a range whose step does not fit, a zipped row of
        // the wrong length, an exclude that matches nothing.
        (
            "range-step",
            STUDY.replace("[45.0, 60.0]", "{ from = 45, to = 60, step = 10 }"),
            "the step does not fit",
        ),
        (
            "zip-row",
            STUDY.replace(
                "path = \"speed_kmh\"\nvalues = [45.0, 60.0]",
                "zip = [\"speed_kmh\", \"tyre\"]\nvalues = [[45.0, \"A\"], [60.0]]",
            ),
            "axis[0].values[1] = [60.0]",
        ),
        (
            "exclude-none",
            STUDY.replace("seed = 5", "seed = 5\nexclude = [{ speed_kmh = 50 }]"),
            "exclude[0] = { speed_kmh = 50 }: matches no cell",
        ),
        (
            "critical-bracket",
            format!(
                "{STUDY}[critical]\nparameter = \"road.scale\"\nbracket = [2.0, 1.0]\nevent = \"two_wheel_lift\"\ntolerance = 0.1\n"
            ),
            "critical.bracket = [2, 1]",
        ),
        (
            "paired-axis",
            format!("{STUDY}[paired]\naxis = \"tyre\"\nreference = \"A\"\n"),
            "paired.axis = tyre",
        ),
    ] {
        let f = study_file(name, &text);
        let out = dir(&format!("{name}-out"));
        let o = rollsweep(&["run", s(&f), "--out", s(&out), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains("study.toml") && err.contains(needle),
            "{name}: {err}"
        );
        assert!(!out.exists(), "{name}: nothing written");
    }
    let f = study_file("shard-flag", STUDY);
    let o = rollsweep(&[
        "run",
        s(&f),
        "--out",
        s(&dir("shard-flag-out")),
        "--shard",
        "4/4",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn shards_merge_like_a_single_run_and_merge_refuses_gaps() {
    let f = study_file("merge", STUDY);
    let whole = dir("merge-whole");
    assert!(
        rollsweep(&["run", s(&f), "--out", s(&whole), "--quiet"])
            .status
            .success()
    );
    let parts: Vec<PathBuf> = (0..3).map(|k| dir(&format!("merge-part{k}"))).collect();
    for (k, p) in parts.iter().enumerate() {
        let o = rollsweep(&[
            "run",
            s(&f),
            "--out",
            s(p),
            "--shard",
            &format!("{k}/3"),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let merged = dir("merge-merged");
    let o = rollsweep(&[
        "merge",
        "--out",
        s(&merged),
        s(&parts[0]),
        s(&parts[1]),
        s(&parts[2]),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(outputs(&whole), outputs(&merged));
    let o = rollsweep(&[
        "merge",
        "--out",
        s(&dir("merge-gap")),
        s(&parts[0]),
        s(&parts[2]),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
}

/// Exit codes as in ruff: a diverged job is a result (exit 0, counted on stderr) unless
/// `--fail-on-diverged`; a damaged output file is an I/O failure of the tool (exit 2),
/// not a bad result (1).
#[test]
fn diverged_jobs_are_results_and_a_damaged_file_exits_2() {
    // Class G at 36 km/h, coh1: the fishhook rolls some realisations past the model's
    // range (the Monte Carlo study's diverged cell), on a short run.
    let f = study_file(
        "diverged",
        r#"
name = "diverged"
seed = 20240909
replicates = 8
chunk_size = 4
[base]
speed_kmh = 36.0
[base.road]
kind = "iso"
class = "G"
coherence = "coh1"
"#,
    );
    let out = dir("diverged-out");
    let o = rollsweep(&["run", s(&f), "--out", s(&out), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("study.json")).unwrap()).unwrap();
    let diverged = manifest["jobs_diverged"].as_u64().unwrap();
    assert!(diverged > 0, "no job diverged; pick a rougher cell: {err}");
    assert_eq!(manifest["jobs_failed"], 0);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains(&format!("{diverged} job(s) diverged")),
        "{err}"
    );

    let strict = dir("diverged-strict");
    let o = rollsweep(&[
        "run",
        s(&f),
        "--out",
        s(&strict),
        "--quiet",
        "--fail-on-diverged",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(outputs(&out), outputs(&strict));

    // A jobs.parquet that is not Parquet: report cannot read it (exit 2, naming it).
    std::fs::write(strict.join("jobs.parquet"), b"not parquet").unwrap();
    let o = rollsweep(&["report", s(&strict)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("jobs.parquet"), "{err}");
}

/// Issue 25, item 5: a folder written by another build (here: its lock's model
/// fingerprint edited) is refused by `run --resume` and recomputed by `reproduce`.
#[test]
fn results_of_another_build_are_refused_or_recomputed_never_mixed() {
    let f = study_file("build", STUDY);
    let out = dir("build-out");
    let shard = ["--shard", "0/2", "--quiet"];
    let run = |extra: &[&str]| {
        let mut a = vec!["run", s(&f), "--out", s(&out)];
        a.extend_from_slice(&shard);
        a.extend_from_slice(extra);
        rollsweep(&a)
    };
    assert!(run(&[]).status.success());
    let lock_path = out.join("study.lock.json");
    let mut lock: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&lock_path).unwrap()).unwrap();
    assert_eq!(lock["tool_version"], env!("CARGO_PKG_VERSION"));
    lock["model_fingerprint"] = "0000000000000000".into();
    std::fs::write(&lock_path, lock.to_string()).unwrap();
    let o = run(&["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    let e = crate::bin::stderr(&o);
    assert!(
        e.contains("0000000000000000") && e.contains("must not be mixed"),
        "{e}"
    );

    let paper = dir("build-reproduce");
    let reproduce = || {
        rollsweep(&[
            "reproduce",
            "--replicates",
            "2",
            "--out",
            s(&paper),
            "--quiet",
        ])
    };
    assert!(reproduce().status.success());
    let table6 = paper.join("table6/study.lock.json");
    let mut lock: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&table6).unwrap()).unwrap();
    let fingerprint = lock["model_fingerprint"].clone();
    lock["model_fingerprint"] = "0000000000000000".into();
    std::fs::write(&table6, lock.to_string()).unwrap();
    let o = reproduce();
    assert!(o.status.success());
    let e = crate::bin::stderr(&o);
    assert!(
        e.contains("table6: recomputing") && e.contains("already complete"),
        "{e}"
    );
    let lock: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&table6).unwrap()).unwrap();
    assert_eq!(lock["model_fingerprint"], fingerprint);
}

/// Issue 20: bad input at the command line and in files exits 2 with a message that
/// names what was wrong, and leaves nothing behind.
#[test]
fn bad_input_exits_2_naming_it_and_writes_nothing() {
    let f = study_file("bad-input", STUDY);
    let out = dir("bad-input-out");
    let o = rollsweep(&["run", s(&f), "--out", s(&out), "--threads", "100000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(crate::bin::stderr(&o).contains("--threads 100000"));
    assert!(!out.exists(), "a refused run left {}", out.display());
    let o = rollsweep(&["simulate", "--road", "iso", "--class", "z"]);
    assert_eq!(o.status.code(), Some(2));
    let e = crate::bin::stderr(&o);
    assert!(e.contains("--class z") && !e.contains("\"Z\""), "{e}");
    // Not text, too large, a grid that would take a year.
    let bytes = study_file("bad-utf8", "name = \"x\"\n");
    let mut b = std::fs::read(&bytes).unwrap();
    b.extend_from_slice(b"description = \"\xff\"\n");
    std::fs::write(&bytes, b).unwrap();
    let o = rollsweep(&["plan", s(&bytes)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        crate::bin::stderr(&o).contains("line 2, column 16"),
        "{}",
        crate::bin::stderr(&o)
    );
    let o = rollsweep(&["plan", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(crate::bin::stderr(&o).contains("not a plain file"));
    let big = study_file("bad-big", "name = \"x\"\n");
    std::fs::File::options()
        .write(true)
        .open(&big)
        .unwrap()
        .set_len(17 << 20)
        .unwrap();
    let o = rollsweep(&["plan", s(&big)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(crate::bin::stderr(&o).contains("larger than 16 MiB"));
    let year = study_file(
        "bad-year",
        &STUDY
            .replace(
                "replicates = 24",
                "replicates = 40000000\nmax_jobs = 100000000000",
            )
            .replace("chunk_size = 3", "chunk_size = 100000"),
    );
    let o = rollsweep(&["run", s(&year), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        crate::bin::stderr(&o).contains("max_steps"),
        "{}",
        crate::bin::stderr(&o)
    );
    assert!(!out.exists());
    // An adaptive rule needs exactly one precision setting, each in its range.
    for (rule, key, value) in [
        (
            "half_width = 0.1, decide_below = 0.01",
            "risk.adaptive",
            "half_width, decide_below",
        ),
        ("batch = 10", "risk.adaptive", "(none)"),
        (
            "relative_half_width = 1.5",
            "risk.adaptive.relative_half_width",
            "1.5",
        ),
        ("decide_below = 0", "risk.adaptive.decide_below", "0"),
    ] {
        let f = study_file(
            "bad-adaptive",
            &format!(
                "name = \"x\"\n[base.road]\nkind = \"iso\"\n[risk]\nadaptive = {{ {rule}, max_replicates = 100 }}\n"
            ),
        );
        let o = rollsweep(&["run", s(&f), "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{rule}");
        let e = crate::bin::stderr(&o);
        assert!(
            e.contains(key) && e.contains(value) && e.contains("bad-adaptive"),
            "{rule}: {e}"
        );
        assert!(!out.exists());
    }
}

/// A reducer that spills every cell to sorted runs (a buffer of 3 values per figure,
/// forced by the test hook) writes the same bytes as the one that holds each cell in
/// memory: the statistics, the risk tails and counts, the relative changes against a
/// baseline and the paired comparisons, and leaves no run behind.
#[test]
fn a_spilling_reducer_writes_the_same_bytes() {
    let text = format!(
        "{}[risk]\nmetric = \"peak_rcf1n\"\nthresholds = [0.3, 0.5]\n[paired]\naxis = \"speed_kmh\"\nreference = 45.0\n",
        STUDY
            .replace("replicates = 24", "replicates = 40")
            .replace(
                "chunk_size = 3",
                "chunk_size = 7\nbaseline = { speed_kmh = 45.0 }"
            )
            .replace("values = [45.0, 60.0]", "values = [45.0, 60.0, 75.0]")
    );
    let f = study_file("spill", &text);
    let (a, b) = (dir("spill-memory"), dir("spill-runs"));
    let o = rollsweep(&["run", s(&f), "--out", s(&a), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .args(["run", s(&f), "--out", s(&b), "--quiet"])
        .env("ROLLSWEEP_REDUCE_SPILL_CAP", "3")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(outputs(&a), outputs(&b));
    assert!(!b.join(".reduce-spill").exists());
}
