//! `rollsweep plan`, `run` and `merge`.

use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use rollsweep_study::job::run_job;
use rollsweep_study::run::{execute, merge as merge_shards};
use rollsweep_study::{Plan, Progress, RunOptions, Shard, Silent};

use crate::cli::{MergeArgs, PlanArgs, RunArgs};
use crate::exit::{BAD_RESULT, CmdResult, Failure};

fn load(path: &std::path::Path, replicates: Option<u64>) -> Result<Plan, Failure> {
    Ok(Plan::read(path, replicates)?)
}

/// The most worker threads a run may ask for.
const MAX_THREADS: usize = 1024;

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Failure> {
    if let Some(n) = threads.filter(|n| !(1..=MAX_THREADS).contains(n)) {
        return Err(Failure::Input(format!(
            "--threads {n}: must be in 1..={MAX_THREADS}"
        )));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Other(e.to_string()))
}

/// CPU seconds per job on one thread, from a few jobs spread over the plan, and whether
/// they are CPU time (Linux) or wall time (elsewhere). CPU time does not grow when other
/// programs share the cores, as wall time did (3-5 x on a loaded machine).
fn time_per_job(plan: &Plan) -> Result<(f64, bool), Failure> {
    let cases = plan.resolve_cells()?;
    let samples = plan.total_jobs.clamp(1, 6);
    let (cpu0, wall0) = (thread_cpu_s(), Instant::now());
    for i in 0..samples {
        let j = i * plan.total_jobs / samples;
        run_job(plan, &cases, plan.job(j), None);
    }
    let per = |secs: f64| secs / samples as f64;
    Ok(match (cpu0, thread_cpu_s()) {
        (Some(a), Some(b)) if b > a => (per(b - a), true),
        _ => (per(wall0.elapsed().as_secs_f64()), false),
    })
}

/// The CPU time this thread has run [s], from Linux's `/proc/thread-self/schedstat`
/// (its first field, nanoseconds on a CPU); None where there is no such file.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// `1 chunk`, `3 chunks`: a count and its noun, plural unless 1.
pub fn count(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// `1 chunk of 8 jobs`, `16 chunks of 3 jobs`, `4 chunks of up to 1000 jobs`.
fn chunks_text(chunks: u64, jobs: u64, chunk_size: u64) -> String {
    match chunks {
        1 => format!("1 chunk of {jobs} jobs"),
        n if jobs.is_multiple_of(chunk_size) => format!("{n} chunks of {chunk_size} jobs"),
        n => format!("{n} chunks of up to {chunk_size} jobs"),
    }
}

fn human(secs: f64) -> String {
    match secs {
        s if s < 120.0 => format!("{s:.1} s"),
        s if s < 7200.0 => format!("{:.1} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86400.0),
    }
}

pub fn plan(args: &PlanArgs) -> CmdResult {
    let plan = load(&args.study, args.replicates)?;
    let threads = pool(args.threads)?.current_num_threads();
    let (per_job, cpu_time) = time_per_job(&plan)?;
    let estimate = per_job * plan.total_jobs as f64 / threads as f64;
    let s = plan.summary();
    let basis = if cpu_time { "CPU time" } else { "wall time" };
    if args.json {
        let v = serde_json::json!({ "plan": s, "seconds_per_job": per_job, "measured_as": basis, "threads": threads, "estimated_seconds": estimate });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("study {} (id {})", s.name, s.study_id);
    println!(
        "  cells {} ({} on stochastic roads), jobs {}, {}",
        s.cells,
        s.stochastic_cells,
        s.jobs,
        chunks_text(s.chunks, s.jobs, plan.study.chunk_size)
    );
    if !s.labels.is_empty() {
        println!("  explicit cells: {}", s.labels.join(" | "));
    }
    for (path, values) in &s.axes {
        println!("  axis {path}: {}", values.join(", "));
    }
    println!(
        "  replicates per stochastic cell {}, study seed {}",
        plan.study.replicates, plan.study.seed
    );
    if let Some(b) = &s.baseline {
        println!("  baseline cell: {b}");
    }
    for n in &s.notes {
        println!("  note: {n}");
    }
    println!(
        "  estimated run time on {threads} thread(s): {} ({:.2} ms of {basis} per job on {} sample job(s); an estimate: jobs differ, and other programs on the cores slow the run)",
        human(estimate),
        per_job * 1e3,
        plan.total_jobs.clamp(1, 6)
    );
    Ok(ExitCode::SUCCESS)
}

/// A progress bar on a terminal; otherwise (Slurm logs, CI) a plain line every 10 s and
/// at the end, each with jobs done/total, rate, elapsed time and ETA.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    plain: Mutex<Plain>,
}

/// The state of the plain-line reporter.
struct Plain {
    /// When the run started, and when the last line was printed.
    start: Instant,
    last: Instant,
    /// Jobs complete at the start (resume), complete now, and in all.
    done_at_start: u64,
    done: u64,
    total: u64,
}

impl Plain {
    /// `1200/5000 jobs (24.0 %), 410 jobs/s, elapsed 2.9 s, ETA 9.3 s`: the rate counts
    /// only the jobs run since the start, so a resumed run does not look fast.
    fn line(&self) -> String {
        let elapsed = self.start.elapsed().as_secs_f64();
        let run = self.done - self.done_at_start;
        let rate = run as f64 / elapsed.max(1e-9);
        let eta = if run == 0 {
            "-".to_string()
        } else {
            human((self.total - self.done) as f64 / rate)
        };
        format!(
            "{}/{} jobs ({:.1} %), {rate:.0} jobs/s, elapsed {}, ETA {eta}",
            self.done,
            self.total,
            100.0 * self.done as f64 / self.total.max(1) as f64,
            human(elapsed)
        )
    }
}

impl Reporter {
    fn new() -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} jobs  {per_sec}  ETA {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        let now = Instant::now();
        Self {
            bar,
            plain: Mutex::new(Plain {
                start: now,
                last: now,
                done_at_start: 0,
                done: 0,
                total: 0,
            }),
        }
    }
}

impl Progress for Reporter {
    fn start(&self, total: u64, done: u64) {
        if let Some(b) = &self.bar {
            b.set_length(total);
            b.set_position(done);
            b.reset_eta();
        } else if let Ok(mut p) = self.plain.lock() {
            let now = Instant::now();
            *p = Plain {
                start: now,
                last: now,
                done_at_start: done,
                done,
                total,
            };
            eprintln!("{done}/{total} jobs done at start");
        }
    }
    fn advance(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        } else if let Ok(mut p) = self.plain.lock() {
            p.done += n;
            if p.last.elapsed() >= Duration::from_secs(10) || p.done == p.total {
                eprintln!("{}", p.line());
                p.last = Instant::now();
            }
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

pub fn run(args: &RunArgs) -> CmdResult {
    let plan = load(&args.study, args.replicates)?;
    if let Some(lanes) = args.lanes {
        rollsweep_study::job::set_lanes(lanes == crate::cli::Lanes::On);
    }
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let options = RunOptions {
        resume: args.resume,
        shard,
    };
    let pool = pool(args.threads)?;
    let start = Instant::now();
    let reporter = Reporter::new();
    let progress: &dyn Progress = if args.quiet { &Silent } else { &reporter };
    let (stats, manifest) = pool.install(|| execute(&plan, &args.out, &options, progress))?;
    let secs = start.elapsed().as_secs_f64();
    for (path, why) in &stats.chunks_damaged {
        eprintln!("recomputed {}: {why}", path.display());
    }
    let already_complete = manifest.is_none() && shard.is_none();
    if !args.quiet && !already_complete {
        eprintln!(
            "{}: {} jobs run ({}{}) in {} on {} thread(s), {:.0} jobs/s",
            plan.study.name,
            stats.jobs_run,
            count(stats.chunks_run, "chunk"),
            if stats.chunks_reused > 0 {
                format!(", {} more reused from the earlier run", stats.chunks_reused)
            } else {
                String::new()
            },
            human(secs),
            pool.current_num_threads(),
            stats.jobs_run as f64 / secs.max(1e-9)
        );
    }
    let (failed, diverged) = match &manifest {
        Some(m) => {
            println!(
                "wrote {}/jobs.parquet, cells.parquet, study.json (content hash {})",
                args.out.display(),
                &m.content_hash[..16]
            );
            model_range_notes(m);
            (m.jobs_failed, m.jobs_diverged)
        }
        None => {
            if let Some(s) = shard {
                println!(
                    "shard {}/{} complete in {}; join the shards with `rollsweep merge`",
                    s.index,
                    s.count,
                    args.out.display()
                );
            } else {
                println!(
                    "{} was already complete: nothing to run (its outputs are unchanged)",
                    args.out.display()
                );
            }
            (stats.jobs_failed, stats.jobs_diverged)
        }
    };
    Ok(outcome(failed, diverged, args.fail_on_diverged))
}

/// Says which jobs and cells left the model's range and which adaptive cells only
/// bound their probability (stderr; the report says the same).
fn model_range_notes(m: &rollsweep_study::reduce::Manifest) {
    if m.jobs_invalid > 0 {
        eprintln!(
            "{} job(s) left the model's range before two-wheel lift (`validity`, `t_invalid_s` in jobs.parquet); probabilities leave them out",
            m.jobs_invalid
        );
    }
    if !m.cells_outside_range.is_empty() {
        eprintln!(
            "{} cell(s) have more than {} % of their jobs outside the model's range (cells.parquet `outside_range`, marked in the report): {}",
            m.cells_outside_range.len(),
            100.0 * rollsweep_study::reduce::OUTSIDE_LIMIT,
            m.cells_outside_range.join("; ")
        );
    }
    for key in &m.cells_no_event_at_budget {
        eprintln!(
            "cell `{key}`: no event in its whole budget, so its probability is only bounded (cells.parquet `_ci95_hi`); use the rare-event mode ([rare], subset simulation) for probabilities this small"
        );
    }
}

/// The exit code of a finished run or merge, after saying what was not ok: failed jobs
/// are a bad result (exit 1); diverged ones are results, and exit 1 only when asked.
fn outcome(failed: u64, diverged: u64, fail_on_diverged: bool) -> ExitCode {
    if diverged > 0 {
        eprintln!(
            "{diverged} job(s) diverged (left the model's range): results, with status `diverged` and the reason in jobs.parquet{}",
            if fail_on_diverged {
                ""
            } else {
                "; --fail-on-diverged makes them exit 1"
            }
        );
    }
    if failed > 0 {
        eprintln!(
            "warning: {failed} job(s) failed; see the status and reason columns of jobs.parquet"
        );
    }
    if failed > 0 || (fail_on_diverged && diverged > 0) {
        ExitCode::from(BAD_RESULT)
    } else {
        ExitCode::SUCCESS
    }
}

pub fn merge(args: &MergeArgs) -> CmdResult {
    let m = merge_shards(&args.shards, &args.out)?;
    model_range_notes(&m);
    println!(
        "merged {} shard folders into {} ({} jobs, {} cells, content hash {})",
        args.shards.len(),
        args.out.display(),
        m.jobs,
        m.cells,
        &m.content_hash[..16]
    );
    Ok(outcome(
        m.jobs_failed,
        m.jobs_diverged,
        args.fail_on_diverged,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 500 jobs run in 10 s after a resume at 100 of 1100: 50 jobs/s, 10 s to go.
    #[test]
    fn a_plain_progress_line_has_done_total_rate_elapsed_and_eta() {
        let ten_s_ago = Instant::now()
            .checked_sub(Duration::from_secs(10))
            .expect("the clock is past 10 s");
        let p = Plain {
            start: ten_s_ago,
            last: ten_s_ago,
            done_at_start: 100,
            done: 600,
            total: 1100,
        };
        let line = p.line();
        assert!(
            line.starts_with("600/1100 jobs (54.5 %), 50 jobs/s, elapsed 10.0 s, ETA 10.0 s"),
            "{line}"
        );
        let fresh = Plain { done: 100, ..p };
        assert!(fresh.line().ends_with("ETA -"), "{}", fresh.line());
    }

    #[test]
    fn the_chunk_count_reads_right_for_one_chunk_and_a_short_last_one() {
        assert_eq!(chunks_text(1, 8, 1000), "1 chunk of 8 jobs");
        assert_eq!(chunks_text(16, 48, 3), "16 chunks of 3 jobs");
        assert_eq!(chunks_text(4, 3500, 1000), "4 chunks of up to 1000 jobs");
        assert_eq!(
            (count(1, "chunk"), count(0, "chunk")),
            ("1 chunk".into(), "0 chunks".into())
        );
    }

    #[test]
    fn thread_cpu_time_grows_with_work_on_linux() {
        let Some(a) = thread_cpu_s() else {
            assert!(
                !std::path::Path::new("/proc/thread-self").exists(),
                "a /proc with thread-self has its schedstat"
            );
            return;
        };
        let mut x = 0u64;
        for i in 0..50_000_000u64 {
            x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(i));
        }
        let b = thread_cpu_s().unwrap_or(0.0);
        assert!(b > a, "{a} -> {b} (x {x})");
    }
}
