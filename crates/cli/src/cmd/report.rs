//! `rollsweep report`, `plot` and `reproduce`.

use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;

use rollsweep_analysis::Finished;
use rollsweep_analysis::fidelity::{summary_lines, summary_section};
use rollsweep_analysis::report::{render, trace_chart, write_report};
use rollsweep_study::StudyError;
use rollsweep_study::run::execute;
use rollsweep_study::spec::report::TracePlot;
use rollsweep_study::{Layout, Plan, RunOptions, Silent, StudyFile};

use crate::exit::{CmdResult, Failure};

/// `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A finished study folder.
    pub dir: PathBuf,
    /// Do not print the report.
    #[arg(long)]
    pub quiet: bool,
}

/// `plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Trace files (.parquet or .csv from `simulate --trace`, or a study's traces/), overlaid.
    #[arg(required = true)]
    pub traces: Vec<PathBuf>,
    /// rcf1n | slip | roll_phase | trajectory | road | tyre4.
    #[arg(long)]
    pub kind: String,
    /// Output SVG file.
    #[arg(long)]
    pub out: PathBuf,
}

/// `reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output folder: one sub-folder per study, report.md and plots/ at the top.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Road realisations per stochastic row (default: each study's own, 2000).
    #[arg(long)]
    pub replicates: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Do not print the report.
    #[arg(long)]
    pub quiet: bool,
}

/// The paper studies, compiled in so `reproduce` works from any directory.
pub const PAPER_STUDIES: [(&str, &str); 5] = [
    (
        "table6",
        include_str!("../../../../studies/paper/table6.toml"),
    ),
    (
        "table7",
        include_str!("../../../../studies/paper/table7.toml"),
    ),
    (
        "table8",
        include_str!("../../../../studies/paper/table8.toml"),
    ),
    (
        "tyres",
        include_str!("../../../../studies/paper/tyres.toml"),
    ),
    (
        "periodic",
        include_str!("../../../../studies/paper/periodic.toml"),
    ),
];

pub fn report(args: &ReportArgs) -> CmdResult {
    let md = write_report(&args.dir)?;
    if !args.quiet {
        println!("{md}");
    }
    eprintln!("wrote {}", Layout::new(&args.dir).report().display());
    Ok(ExitCode::SUCCESS)
}

pub fn plot(args: &PlotArgs) -> CmdResult {
    let kind = TracePlot::parse(&args.kind).ok_or_else(|| {
        let names: Vec<&str> = TracePlot::ALL.iter().map(|p| p.name()).collect();
        Failure::Input(format!(
            "--kind {}: unknown; known: {}",
            args.kind,
            names.join(", ")
        ))
    })?;
    let traces: Vec<(String, PathBuf)> = args
        .traces
        .iter()
        .map(|p| {
            (
                p.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                p.clone(),
            )
        })
        .collect();
    for (_, p) in &traces {
        if !p.exists() {
            return Err(Failure::Input(format!(
                "{}: no such trace file",
                p.display()
            )));
        }
        if !matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("parquet" | "csv")
        ) {
            return Err(Failure::Input(format!(
                "{}: plot reads traces as .parquet or .csv (simulate --trace FILE.parquet|FILE.csv, or a study's traces/)",
                p.display()
            )));
        }
    }
    let chart = trace_chart(kind, &traces, "")?;
    std::fs::write(&args.out, chart.render()).map_err(StudyError::io(&args.out))?;
    eprintln!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn run_embedded(
    name: &str,
    text: &str,
    dir: &Path,
    replicates: Option<u64>,
    pool: &rayon::ThreadPool,
) -> Result<(), Failure> {
    let origin = format!("studies/paper/{name}.toml (embedded)");
    let plan = Plan::new(StudyFile::from_toml(text, &origin)?, &origin, replicates)?;
    if let Some(lock) = Layout::new(dir).read_lock()? {
        if lock.study_id != plan.study_id {
            return Err(Failure::Input(format!(
                "{} holds another version of study {name} (other --replicates?); choose another --out",
                dir.display()
            )));
        }
        // Results of another build are recomputed, never mixed with this one's or
        // reported as if they were its own.
        if let Err(why) = lock.check_same_build(dir) {
            eprintln!("  {name}: recomputing: {why}");
            std::fs::remove_dir_all(dir).map_err(StudyError::io(dir))?;
        }
    }
    let start = Instant::now();
    let options = RunOptions {
        resume: true,
        shard: None,
    };
    let (stats, _) = pool.install(|| execute(&plan, dir, &options, &Silent))?;
    if stats.jobs_run == 0 {
        eprintln!("  {name}: already complete (written by this build), reused");
    } else {
        eprintln!(
            "  {name}: {} jobs in {:.1} s",
            stats.jobs_run,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

pub fn reproduce(args: &ReproduceArgs) -> CmdResult {
    if args.replicates == Some(0) {
        return Err(Failure::Input("--replicates 0: must be >= 1".into()));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::Other(e.to_string()))?;
    std::fs::create_dir_all(&args.out).map_err(StudyError::io(&args.out))?;
    let start = Instant::now();
    eprintln!(
        "reproducing the paper's studies into {} on {} thread(s)",
        args.out.display(),
        pool.current_num_threads()
    );
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# rollsweep: reproducing Li et al. (2013), Tables 6-8 and sections 3.3, 4.1\n"
    );
    let _ = writeln!(
        md,
        "Generated by `rollsweep reproduce{}` (rollsweep {}). Each stochastic row is a distribution over seeded road realisations; the paper's single value is placed in it.\n",
        args.replicates
            .map(|r| format!(" --replicates {r}"))
            .unwrap_or_default(),
        env!("CARGO_PKG_VERSION")
    );
    let plots = args.out.join("plots");
    let (mut sections, mut lines) = (String::new(), Vec::new());
    for (name, text) in PAPER_STUDIES {
        let dir = args.out.join(name);
        run_embedded(name, text, &dir, args.replicates, &pool)?;
        let f = Finished::load(&dir)?;
        lines.extend(summary_lines(&f));
        sections.push_str(&render(&f, &plots, "plots/")?);
        // Each study folder also gets its own report.
        write_report(&dir)?;
    }
    // The summary opens the report: every published figure, reproduced or not.
    md.push_str(&summary_section(&lines));
    md.push_str(&sections);
    let report = args.out.join("report.md");
    rollsweep_study::table::atomic_write_bytes(&report, md.as_bytes())?;
    if !args.quiet {
        println!("{md}");
    }
    eprintln!(
        "wrote {} in {:.1} s",
        args.out.join("report.md").display(),
        start.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}
