//! Hardening: what the planner refuses before anything runs (overflowing counts,
//! unbounded work, parameters outside the model, duplicate cells), and how a study
//! folder defends its results (chunk records against damage, the run lock against a
//! second writer, the build check against mixing, exclusive temporaries against links).

use std::path::{Path, PathBuf};

use crate::common::outputs;
// The engine tests' own: plan `text`, or the error of planning and resolving it.
use crate::engine::{err as refusal, plan};
use rollsweep_study::run::{execute, merge};
use rollsweep_study::{Layout, RunOptions, Shard, Silent};

const STUDY: &str = r#"
name = "integrity"
seed = 7
replicates = 6
chunk_size = 3
[base]
duration_s = 1.0
[base.road]
kind = "iso"
class = "C"
[[axis]]
path = "tyre"
values = ["A", "B"]
"#;

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh("integrity", name)
}

fn shard_options(resume: bool) -> RunOptions {
    RunOptions {
        resume,
        shard: Some(Shard { index: 0, count: 1 }),
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

#[test]
fn counts_that_overflow_or_exceed_the_limits_are_refused_with_the_key() {
    // 64 axes of 2 values: 2^64 cells, which wraps a u64.
    let mut text = String::from("name = \"x\"\n");
    for i in 0..64 {
        text.push_str(&format!(
            "[[axis]]\npath = \"vehicle.a{i}\"\nvalues = [1.0, 1.1]\n"
        ));
    }
    let e = refusal(&text);
    assert!(e.contains("about 1.84e19") && e.contains("cells"), "{e}");
    // 2^62 replicates over 4 stochastic cells: 2^64 jobs; once planned "0 jobs".
    let e = refusal(
        "name = \"x\"\nreplicates = 4611686018427387904\nmax_jobs = 1000000000000\n[base.road]\nkind = \"iso\"\n[[axis]]\npath = \"speed_kmh\"\nvalues = [40.0, 50.0, 60.0, 70.0]",
    );
    assert!(
        e.contains("max_jobs") && e.contains("about 1.84e19 jobs"),
        "{e}"
    );
    // A grid beyond the cell cap, with max_jobs raised: refused before any allocation.
    let axis = |p: &str| {
        let v: Vec<String> = (0..200).map(|i| format!("{}.0", 30 + i)).collect();
        format!("[[axis]]\npath = \"{p}\"\nvalues = [{}]\n", v.join(", "))
    };
    let e = refusal(&format!(
        "name = \"x\"\nmax_jobs = 1000000000000\n{}{}{}",
        axis("speed_kmh"),
        axis("manoeuvre.amplitude_deg"),
        axis("road.phase_deg")
    ));
    assert!(
        e.contains("8000000") && e.contains("at most 1000000"),
        "{e}"
    );
    let e = refusal("name = \"x\"\nmax_jobs = 18446744073709551615");
    assert!(
        e.contains("max_jobs") && e.contains("1..=1000000000000"),
        "{e}"
    );
    // The work budget: jobs x steps.
    let e = refusal(&STUDY.replace("chunk_size = 3", "chunk_size = 3\nmax_steps = 100"));
    assert!(
        e.contains("max_steps") && e.contains("integration steps"),
        "{e}"
    );
}

#[test]
fn unbounded_work_is_refused_before_it_starts() {
    for (set, key) in [
        ("dt_s = 1e-9", "dt_s"),
        ("dt_s = 0.02\nduration_s = 0.005", "0 steps"),
        (
            "allow_out_of_range = true\n[base.manoeuvre]\nkind = \"fishhook\"\nsteering_ratio = 1e9",
            "SIS tests",
        ),
        (
            "allow_out_of_range = true\n[base.manoeuvre]\nkind = \"fishhook\"\n[base.manoeuvre.sis]\nrate_dps = 1e-6",
            "manoeuvre.sis.rate_dps",
        ),
        (
            "[base.manoeuvre]\nkind = \"fishhook\"\nsteering_ratio = 1e9",
            "manoeuvre.steering_ratio",
        ),
        ("[base.vehicle]\na_m = 1e308", "vehicle.a_m = 1e308"),
        ("speed_kmh = 1e6", "speed_kmh = 1000000"),
        ("[base.vehicle]\ncg_height_m = 1e308", "vehicle.cg_height_m"),
    ] {
        let text = format!("name = \"x\"\n[base]\n{set}");
        let e = refusal(&text);
        assert!(e.contains(key) && e.contains("bad.toml"), "{set}: {e}");
    }
}

#[test]
fn out_of_range_on_purpose_runs_but_nonsense_is_never_ok() {
    // cg height 1e308 gives RCF1 = -inf with a finite state: diverged, not ok.
    let p = plan(
        "name = \"x\"\n[base]\nallow_out_of_range = true\nduration_s = 2.0\n[base.vehicle]\ncg_height_m = 1e308",
    );
    let cases = p.resolve_cells().unwrap();
    let row = rollsweep_study::job::run_job(&p, &cases, p.job(0), None);
    assert_eq!(row.status, "diverged", "{row:?}");
    assert!(row.reason.unwrap().contains("not finite"));
    // A wheelbase of 1e308 on an ISO road ends (refused by the road) instead of hanging.
    let p = plan(
        "name = \"x\"\n[base]\nallow_out_of_range = true\nduration_s = 1.0\n[base.vehicle]\na_m = 1e308\n[base.road]\nkind = \"iso\"",
    );
    if let Ok(cases) = p.resolve_cells() {
        let row = rollsweep_study::job::run_job(&p, &cases, p.job(0), None);
        assert_ne!(row.status, "ok", "{row:?}");
    }
}

#[test]
fn values_written_differently_are_one_value() {
    for (values, what) in [("[54, 54.0]", "speed_kmh"), ("[\"A\", \"a\"]", "tyre")] {
        let e = refusal(&format!(
            "name = \"x\"\n[[axis]]\npath = \"{what}\"\nvalues = {values}"
        ));
        assert!(
            e.contains("duplicate value") && e.contains("values[0]"),
            "{e}"
        );
    }
    // Two cells that come out the same, however they were written.
    let e = refusal(
        "name = \"x\"\n[[cell]]\nlabel = \"one\"\nset = { speed_kmh = 60 }\n[[cell]]\nlabel = \"two\"\nset = { speed_kmh = 60.0 }",
    );
    assert!(e.contains("same scenario as cell label=one"), "{e}");
}

#[test]
fn names_and_labels_are_one_line() {
    let e = refusal("name = \"x\\n# injected\"");
    assert!(e.contains("name") && e.contains("one line"), "{e}");
    let e = refusal("name = \"x\"\n[[cell]]\nlabel = \"a\\nb\"\nset = {}");
    assert!(e.contains("cell[0].label"), "{e}");
}

/// What each kind of damage does to a chunk of a shard folder (kept chunks): merge must
/// refuse it naming the file, resume must recompute it and give the undamaged bytes.
#[test]
fn damaged_swapped_and_truncated_chunks_are_never_trusted() {
    let p = plan(STUDY);
    assert_eq!(p.chunks(), 4);
    let whole = tmp("whole");
    execute(&p, &whole, &RunOptions::default(), &Silent).unwrap();
    let shard = tmp("shard");
    execute(&p, &shard, &shard_options(false), &Silent).unwrap();
    let layout = Layout::new(&shard);
    let size = std::fs::metadata(layout.chunk(1)).unwrap().len();
    type Damage = Box<dyn Fn(&Layout)>;
    let flip = |at: u64| -> Damage {
        Box::new(move |l: &Layout| {
            let mut b = std::fs::read(l.chunk(1)).unwrap();
            let i = (at as usize).min(b.len() - 1);
            b[i] ^= 0x10;
            std::fs::write(l.chunk(1), b).unwrap();
        })
    };
    let mut damages: Vec<(String, Damage)> = [0, 4, size / 3, size / 2, size - 9, size - 1]
        .into_iter()
        .map(|at| (format!("flip byte {at}"), flip(at)))
        .collect();
    damages.push((
        "truncate".into(),
        Box::new(|l: &Layout| {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(l.chunk(1))
                .unwrap();
            f.set_len(f.metadata().unwrap().len() / 2).unwrap();
        }),
    ));
    damages.push((
        "another chunk's file in its place".into(),
        Box::new(|l: &Layout| {
            std::fs::copy(l.chunk(2), l.chunk(1)).unwrap();
        }),
    ));
    damages.push((
        "another chunk's file and record".into(),
        Box::new(|l: &Layout| {
            std::fs::copy(l.chunk(2), l.chunk(1)).unwrap();
            std::fs::copy(l.chunk_record(2), l.chunk_record(1)).unwrap();
        }),
    ));
    damages.push((
        "record missing (killed between the writes)".into(),
        Box::new(|l: &Layout| std::fs::remove_file(l.chunk_record(1)).unwrap()),
    ));
    let n = damages.len();
    for (i, (what, damage)) in damages.into_iter().enumerate() {
        let d = tmp(&format!("damaged-{i}"));
        copy_dir(&shard, &d);
        damage(&Layout::new(&d));
        let e = merge(std::slice::from_ref(&d), &tmp(&format!("merge-{i}")))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("chunk-00000001.parquet"),
            "{what}: merge said {e}"
        );
        let (stats, _) = execute(&p, &d, &shard_options(true), &Silent).unwrap();
        assert_eq!(stats.chunks_damaged.len(), 1, "{what}: {stats:?}");
        assert_eq!((stats.chunks_run, stats.chunks_reused), (1, 3), "{what}");
        let merged = tmp(&format!("merged-{i}"));
        merge(&[d], &merged).unwrap();
        assert_eq!(outputs(&merged), outputs(&whole), "{what}");
    }
    eprintln!("damage injection: {n} of {n} refused by merge, recomputed by resume, bytes equal");
}

#[test]
fn a_second_writer_another_build_and_planted_links_are_refused() {
    let p = plan(STUDY);
    let d = tmp("locked");
    execute(&p, &d, &shard_options(false), &Silent).unwrap();
    // Another process (here: another open file) holds the run lock.
    let guard = Layout::new(&d).lock_for_writing().unwrap();
    let e = execute(&p, &d, &shard_options(true), &Silent)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another rollsweep run is writing"), "{e}");
    drop(guard);
    execute(&p, &d, &shard_options(true), &Silent).unwrap();

    // A folder of another build is neither resumed nor merged.
    let old = tmp("old-build");
    copy_dir(&d, &old);
    let lock_path = Layout::new(&old).lock();
    let text = std::fs::read_to_string(&lock_path).unwrap();
    let mut lock: serde_json::Value = serde_json::from_str(&text).unwrap();
    lock["model_fingerprint"] = "0123456789abcdef".into();
    std::fs::write(&lock_path, lock.to_string()).unwrap();
    let e = execute(&p, &old, &shard_options(true), &Silent)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("0123456789abcdef") && e.contains("must not be mixed"),
        "{e}"
    );
    let e = merge(&[old], &tmp("old-merged")).unwrap_err().to_string();
    assert!(e.contains("must not be mixed"), "{e}");

    // Nor one whose roads came from another seed -> road mapping (same build otherwise).
    let other_roads = tmp("other-road-generator");
    copy_dir(&d, &other_roads);
    let lock_path = Layout::new(&other_roads).lock();
    let text = std::fs::read_to_string(&lock_path).unwrap();
    let mut lock: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        lock["road_generator_version"],
        rollsweep_road::ROAD_GENERATOR_VERSION
    );
    lock["road_generator_version"] = (rollsweep_road::ROAD_GENERATOR_VERSION + 1).into();
    std::fs::write(&lock_path, lock.to_string()).unwrap();
    let e = execute(&p, &other_roads, &shard_options(true), &Silent)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("road generator version") && e.contains("must not be mixed"),
        "{e}"
    );
    let e = merge(&[other_roads], &tmp("other-roads-merged"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("must not be mixed"), "{e}");

    // A link planted at a temporary's name: the run writes its own file, never the target.
    let planted = tmp("planted");
    copy_dir(&d, &planted);
    let l = Layout::new(&planted);
    std::fs::remove_file(l.chunk(0)).unwrap();
    let outside = crate::common::tmp_file("integrity", "outside.txt");
    std::fs::write(&outside, "keep").unwrap();
    let tmp_name = l.chunks_dir().join("chunk-00000000.parquet.tmp");
    std::os::unix::fs::symlink(&outside, &tmp_name).unwrap();
    let (stats, _) = execute(&p, &planted, &shard_options(true), &Silent).unwrap();
    assert_eq!(stats.chunks_run, 1);
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
    assert!(l.verify_chunk(&p, 0).is_ok());
}

#[test]
fn records_links_and_refusals_leave_nothing_to_trust_or_clean_up() {
    let p = plan(STUDY);
    let d = tmp("records");
    execute(&p, &d, &shard_options(false), &Silent).unwrap();
    // A record whose hash is not hex (a multi-byte character at the cut) is damaged, not a panic.
    let l = Layout::new(&d);
    let text = std::fs::read_to_string(l.chunk_record(2)).unwrap();
    let mut r: serde_json::Value = serde_json::from_str(&text).unwrap();
    r["sha256"] = "a€€€€€€".into();
    std::fs::write(l.chunk_record(2), r.to_string()).unwrap();
    assert!(l.verify_chunk(&p, 2).unwrap_err().contains("64 hex digits"));
    let (stats, _) = execute(&p, &d, &shard_options(true), &Silent).unwrap();
    assert_eq!(stats.chunks_damaged.len(), 1);

    // A run lock planted as a link is refused and its target never created.
    let linked = tmp("linked");
    std::fs::create_dir_all(&linked).unwrap();
    let target = tmp("link-target");
    std::os::unix::fs::symlink(&target, linked.join(".run.lock")).unwrap();
    let e = execute(&p, &linked, &RunOptions::default(), &Silent)
        .unwrap_err()
        .to_string();
    assert!(e.contains("is a link"), "{e}");
    assert!(!target.exists());

    // A refusal leaves the folder as it was: no run lock, no chunks/.
    let foreign = tmp("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::copy(l.lock(), Layout::new(&foreign).lock()).unwrap();
    let other = plan(&STUDY.replace("seed = 7", "seed = 8"));
    let e = execute(&other, &foreign, &shard_options(true), &Silent)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another study"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&foreign)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("study.lock.json")]);
    // A merge that fails leaves no half-merged folder; one that succeeds no chunks/.
    let out = tmp("merge-fail");
    std::fs::remove_file(l.chunk(3)).unwrap();
    assert!(merge(std::slice::from_ref(&d), &out).is_err());
    assert!(!out.exists());
    execute(&p, &d, &shard_options(true), &Silent).unwrap();
    merge(std::slice::from_ref(&d), &out).unwrap();
    assert!(!Layout::new(&out).chunks_dir().exists());
}

#[test]
fn lists_that_would_not_fit_are_refused_and_equal_cells_are_found() {
    // 1e12 jobs of one chunk each: a list of 1e12 chunks is never built.
    let e = refusal(
        "name = \"x\"\nreplicates = 1000000000000\nmax_jobs = 1000000000000\nmax_steps = 1e20\nchunk_size = 1\n[base.road]\nkind = \"iso\"",
    );
    assert!(e.contains("chunk_size") && e.contains("chunks"), "{e}");
    let e = refusal(
        "name = \"x\"\n[base.road]\nkind = \"iso\"\n[risk]\nthresholds = [1.0]\n[risk.adaptive]\ntarget = \"two_wheel_lift\"\nhalf_width = 0.05\nbatch = 18446744073709551615\nmax_replicates = 1000",
    );
    assert!(e.contains("adaptive.batch"), "{e}");
    for (a, b) in [
        ("tyre = \"A\"", "tyre = \"a\""),
        ("dt_s = 0.01", "speed_kmh = 54.0"),
        ("scheme = \"rk4\"", "peak_samples = 1"),
    ] {
        let e = refusal(&format!(
            "name = \"x\"\n[[cell]]\nlabel = \"one\"\nset = {{ {a} }}\n[[cell]]\nlabel = \"two\"\nset = {{ {b} }}"
        ));
        assert!(e.contains("same scenario"), "{a} / {b}: {e}");
    }
}
