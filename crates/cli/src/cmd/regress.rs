//! `rollsweep regress`: a finished study against a baseline (folder or committed
//! summary), or `--write-baseline` to write that summary. Exit 0 no drift, 1 drift,
//! 2 cannot compare. The comparison itself is `rollsweep_analysis::regress`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use rollsweep_analysis::regress::{
    Finding, Overrides, Report, Results, Tolerances, Verdict, compare, parse_tol,
};
use rollsweep_study::StudyError;
use rollsweep_study::table::atomic_write_bytes;

use crate::exit::{CmdResult, Failure};

/// `regress`.
#[derive(Debug, Args)]
pub struct RegressArgs {
    /// A finished study folder (from `rollsweep run` or `merge`).
    pub dir: PathBuf,
    /// Baseline: a previous output folder or a summary file from --write-baseline.
    #[arg(
        long,
        value_name = "DIR|FILE",
        required_unless_present = "write_baseline"
    )]
    pub baseline: Option<PathBuf>,
    /// Write DIR's summary (per-job key figures, per-cell statistics; TOML) to FILE, to
    /// commit as a baseline. With --baseline, the comparison runs first.
    #[arg(long, value_name = "FILE")]
    pub write_baseline: Option<PathBuf>,
    /// Absolute tolerance of every metric [its unit] (beats the study's [regress]).
    #[arg(long, value_name = "ABS")]
    pub abs_tol: Option<f64>,
    /// Relative tolerance of every metric [-] (beats the study's [regress]).
    #[arg(long, value_name = "REL")]
    pub rel_tol: Option<f64>,
    /// One metric's tolerances, e.g. `min_fz4_n=1e-6,1e-9`. Repeatable; beats all else.
    #[arg(long = "tol", value_name = "METRIC=ABS,REL")]
    pub tol: Vec<String>,
    /// Bit-for-bit comparison (same platform and build); needs the same seeds and replicates.
    #[arg(long)]
    pub exact: bool,
    /// Family-wise false-alarm rate of the distribution tests (default 0.01, or the study's).
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Print one JSON object (verdict, drift table, tests, notes) instead of the text.
    #[arg(long)]
    pub json: bool,
    /// Also print the tolerances, the test method and the full table of findings (every
    /// column) after the summary.
    #[arg(long, short)]
    pub verbose: bool,
}

pub fn run(args: &RegressArgs) -> CmdResult {
    let overrides = Overrides {
        abs_tol: args.abs_tol,
        rel_tol: args.rel_tol,
        tol: args
            .tol
            .iter()
            .map(|t| parse_tol(t))
            .collect::<Result<_, _>>()?,
        alpha: args.alpha,
        exact: args.exact,
    };
    let new = match Results::from_dir(&args.dir) {
        Ok(r) => r,
        Err(e) => return cannot_read(args, &overrides, e),
    };
    let mut code = ExitCode::SUCCESS;
    if let Some(path) = &args.baseline {
        let baseline = match Results::load(path) {
            Ok(r) => r,
            Err(e) => return cannot_read(args, &overrides, e),
        };
        let tolerances = Tolerances::resolve(new.regress.as_ref(), &overrides)?;
        let report = compare(&baseline, &new, &tolerances);
        if args.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print_report(&report, args.verbose);
        }
        code = ExitCode::from(report.exit_code);
        if report.verdict == Verdict::CannotCompare {
            return Ok(code);
        }
    }
    if let Some(file) = &args.write_baseline {
        let text = new.to_summary()?;
        atomic_write_bytes(file, text.as_bytes())?;
        let msg = format!(
            "wrote {} ({} cells, {} jobs, {} metrics; study `{}`, id {})",
            file.display(),
            new.cells.len(),
            new.jobs(),
            new.metrics.len(),
            new.name,
            new.study_id
        );
        if args.json && args.baseline.is_some() {
            eprintln!("{msg}");
        } else if args.json {
            println!(
                "{}",
                serde_json::json!({ "wrote": file, "cells": new.cells.len(), "jobs": new.jobs(), "study_id": new.study_id })
            );
        } else {
            println!("{msg}");
        }
    }
    Ok(code)
}

/// A side that cannot be read: exit 2, as JSON too when asked.
fn cannot_read(args: &RegressArgs, overrides: &Overrides, e: StudyError) -> CmdResult {
    if !args.json {
        return Err(Failure::Input(format!("cannot compare: {e}")));
    }
    let tolerances = Tolerances::resolve(None, overrides)?;
    let report = Report::cannot_compare(vec![e.to_string()], tolerances);
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(ExitCode::from(report.exit_code))
}

/// A tolerance or alpha: plain when readable, else with an exponent.
fn g(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn num(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v}"))
}

fn change(f: &Finding) -> String {
    match (f.change, f.rel_change) {
        (Some(c), Some(r)) => format!("{c:+.3e} ({:+.2e} rel)", r),
        (Some(c), None) => format!("{c:+.3e}"),
        _ => "-".into(),
    }
}

fn tolerance(f: &Finding) -> String {
    match f.check {
        "distribution" => "KS, Holm".into(),
        _ => f.tolerance.map_or("-".into(), |t| format!("{t:.3e}")),
    }
}

/// The comparison as text: the headline first (what drifted, the largest relative
/// drift), then the findings largest first (cell, metric, check, change, where), then
/// the notes; `verbose` adds the settings and the full table with every column.
fn print_report(r: &Report, verbose: bool) {
    println!(
        "regress `{}`: {} ({} cells, {} jobs) against baseline {} ({} cells, {} jobs)",
        r.new.name,
        r.new.origin,
        r.new.cells,
        r.new.jobs,
        r.baseline.origin,
        r.baseline.cells,
        r.baseline.jobs
    );
    if r.verdict == Verdict::CannotCompare {
        for p in &r.problems {
            println!("cannot compare: {p}");
        }
        print_notes(r);
        println!("CANNOT COMPARE: {} problem(s) (exit 2)", r.problems.len());
        return;
    }
    let c = &r.checked;
    let counts = format!(
        "{} cells x {} metrics: {} jobs paired ({} figures), {} cell statistics, {} distribution tests in {} cell(s)",
        c.cells,
        c.metrics,
        c.jobs_paired,
        c.values_compared,
        c.cell_stats_compared,
        c.distribution_tests,
        c.cells_distribution_only
    );
    if r.verdict == Verdict::Drift {
        let mut names = r.metrics_drifted();
        let more = names.len().saturating_sub(6);
        names.truncate(6);
        let largest = r.largest_relative_drift().map_or(String::new(), |f| {
            format!(
                "; largest relative drift {:+.2e} ({}, {})",
                f.rel_change.unwrap_or(f64::NAN),
                f.cell,
                f.metric
            )
        });
        println!(
            "DRIFT: {} finding(s) in {} cell(s), metric(s) {}{}{largest} ({counts}) (exit 1)",
            r.drift.len(),
            r.cells_drifted().len(),
            names.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        );
        println!("findings, largest first:");
        for f in r.findings_by_size() {
            println!(
                "{}  {}  {}  {}  {}",
                f.cell,
                f.metric,
                f.check,
                change(f),
                f.detail
            );
        }
    } else {
        println!("NO DRIFT: everything within tolerance ({counts})");
    }
    print_notes(r);
    if verbose {
        print_settings(r);
        print_table(r);
    } else if r.verdict == Verdict::Drift {
        println!("(--verbose: tolerances, test method and the full table)");
    }
}

fn print_notes(r: &Report) {
    for n in &r.notes {
        println!("note: {n}");
    }
}

/// The tolerances and the distribution test of a comparison.
fn print_settings(r: &Report) {
    let t = &r.tolerances;
    if t.exact {
        println!("mode: exact (bit for bit)");
    } else {
        // Metrics with the same tolerance on one entry.
        let mut groups: Vec<((String, String), Vec<&str>)> = Vec::new();
        for (m, x) in &t.per_metric {
            let k = (g(x.abs), g(x.rel));
            match groups.iter_mut().find(|(key, _)| *key == k) {
                Some((_, ms)) => ms.push(m),
                None => groups.push((k, vec![m])),
            }
        }
        let per: Vec<String> = groups
            .iter()
            .map(|((a, r), ms)| format!("{} abs {a} rel {r}", ms.join(" ")))
            .collect();
        println!(
            "tolerances: |change| <= abs + rel |baseline|, default abs {} rel {}{}",
            g(t.default.abs),
            g(t.default.rel),
            if per.is_empty() {
                String::new()
            } else {
                format!("; {}", per.join("; "))
            }
        );
    }
    println!("distribution test: {}", r.method);
}

/// Every finding with every column, largest first.
fn print_table(r: &Report) {
    if r.drift.is_empty() {
        return;
    }
    let header = [
        "cell",
        "metric",
        "check",
        "baseline",
        "new",
        "change",
        "tolerance",
        "detail",
    ];
    let rows: Vec<[String; 8]> = r
        .findings_by_size()
        .into_iter()
        .map(|f| {
            [
                f.cell.clone(),
                f.metric.clone(),
                f.check.to_string(),
                num(f.baseline),
                num(f.new),
                change(f),
                tolerance(f),
                f.detail.clone(),
            ]
        })
        .collect();
    let mut width = header.map(str::len);
    for row in &rows {
        for (w, c) in width.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: &[String]| {
        let mut s = String::new();
        for (k, (c, w)) in cells.iter().zip(width).enumerate() {
            if k + 1 == cells.len() {
                s.push_str(c);
            } else {
                s.push_str(&format!("{c:<w$}  "));
            }
        }
        println!("{}", s.trim_end());
    };
    println!();
    line(&header.map(String::from));
    for row in &rows {
        line(row);
    }
}
