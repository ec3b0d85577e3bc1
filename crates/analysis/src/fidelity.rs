//! The report reading its own results: each published figure against the engine, by
//! rules stated once ([`VERDICT_RULES`]), calibration targets told apart from
//! predictions, a generated paragraph per table and the summary that opens a report.

use std::fmt::Write;

use rollsweep_model::Case;
use rollsweep_model::calibrate::TARGETS;
use rollsweep_study::spec::report::{TableKind, TableSpec};

use rollsweep_study::stats::{Describe, describe, percentile_of};

use crate::finished::Finished;

/// How the report judges an engine figure against a published one.
pub const VERDICT_RULES: &str = "Verdicts: a deterministic row (no stochastic road) **matches** when the engine is within 1 % of the paper, else it **differs** by the printed amount. A stochastic row is **within** when the paper's single realisation lies between the engine's 5th and 95th percentiles over the road realisations (a one-realisation value falls there 90 % of the time if the two models agree), else **outside** by its distance to the nearer percentile. A published relative change is judged the same way against the distribution of the paired relative changes (same road, with and without it). A **calibration target** is a figure the defaults were fitted to (`rollsweep calibrate`): its agreement shows the fit, not a prediction. A row marked † had more than 5 % of its jobs leave the model's range: its statistics describe the equations, not a vehicle, and are not judged.";

/// One row of a compared table (what the report prints, for tests and JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    /// Cell label or key.
    pub row: String,
    /// Published value.
    pub paper: Option<f64>,
    /// Deterministic value (cells off a stochastic road).
    pub deterministic: Option<f64>,
    /// Distribution over replicates.
    pub stats: Describe,
    /// Percentile of the paper's value in the distribution [%].
    pub paper_percentile: Option<f64>,
    /// Paired relative change [%].
    pub rel_change: Option<Describe>,
    /// Published relative change [%].
    pub paper_rel_change: Option<f64>,
    /// Plain verdict ([`VERDICT_RULES`]).
    pub verdict: String,
    /// Calibration target or prediction.
    pub role: Role,
    /// More than 5 % of the cell's jobs left the model's range.
    pub outside_range: bool,
}

/// The rows of table `t`.
pub fn table_rows(f: &Finished, t: &TableSpec) -> Vec<Row> {
    (0..f.plan.cells.len())
        .map(|c| {
            let v = f.figure(t, c);
            let stats = describe(&v);
            let stochastic = f.plan.cells[c].stochastic;
            let paper = f.published(&t.published, c);
            let deterministic = if stochastic { None } else { stats.mean };
            let paper_percentile = paper
                .filter(|_| stochastic)
                .and_then(|p| percentile_of(&v, p));
            let outside_range = !f.mark(c).is_empty();
            let verdict = if outside_range && paper.is_some() {
                "not judged (†)".into()
            } else {
                verdict(paper, deterministic, &stats, paper_percentile)
            };
            Row {
                row: f.row_label(c),
                paper,
                deterministic,
                stats,
                paper_percentile,
                rel_change: if t.kind == TableKind::Value {
                    f.rel_change(
                        &t.metric,
                        t.rel_change_against.as_deref().unwrap_or(&t.metric),
                        c,
                    )
                } else {
                    None
                },
                paper_rel_change: f.published(&t.published_rel_change_pct, c),
                verdict,
                role: role(f, t, c),
                outside_range,
            }
        })
        .collect()
}

fn verdict(paper: Option<f64>, det: Option<f64>, s: &Describe, pct: Option<f64>) -> String {
    let Some(p) = paper else { return "-".into() };
    if let Some(d) = det {
        let rel = 100.0 * (d / p - 1.0);
        return if rel.abs() <= 1.0 {
            format!("matches ({rel:+.2} %)")
        } else {
            format!("differs by {rel:+.1} %")
        };
    }
    match (s.p05, s.p95, pct) {
        (Some(lo), Some(hi), Some(q)) if (lo..=hi).contains(&p) => {
            format!("within the distribution (paper at p{q:.0})")
        }
        (Some(_), Some(hi), Some(q)) if p > hi => {
            format!("outside: {:.3} above p95 (paper at p{q:.1})", p - hi)
        }
        (Some(lo), Some(_), Some(q)) => {
            format!("outside: {:.3} below p05 (paper at p{q:.1})", lo - p)
        }
        _ => "no ok jobs".into(),
    }
}

/// Whether a published figure was fitted or predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// One of the joint calibration's targets ([`rollsweep_model::calibrate::TARGETS`]).
    CalibrationTarget,
    /// Everything else.
    Prediction,
}

/// The role of the figure of table `t` in `cell`: a calibration target when the cell
/// is the reference case (the default case without road) and the metric one of the
/// calibration's figures.
pub fn role(f: &Finished, t: &TableSpec, cell: usize) -> Role {
    let s = &f.plan.cells[cell].scenario;
    // The default road is no road.
    let reference = s.case == Case::default() && s.road == Default::default();
    if reference && TARGETS.iter().any(|x| x.figure == t.metric) {
        Role::CalibrationTarget
    } else {
        Role::Prediction
    }
}

/// How one published figure fares: `Some(true)` agrees (matches / within), `Some(false)`
/// disagrees, `None` not judged (no published value, no data, or outside the range).
pub fn agrees(r: &Row) -> Option<bool> {
    r.paper?;
    if r.outside_range {
        return None;
    }
    if r.verdict.starts_with("matches") || r.verdict.starts_with("within") {
        Some(true)
    } else if r.verdict.starts_with("differs") || r.verdict.starts_with("outside") {
        Some(false)
    } else {
        None
    }
}

/// The verdict on a published relative change against the paired changes' 5-95 %
/// range, with the engine's mean and its 95 % CI.
/// The second part says whether the paper's change agrees (`None`: not judged), as
/// [`agrees`] does for values.
pub fn rel_change_verdict(r: &Row) -> Option<(String, Option<bool>)> {
    let (paper, d) = (r.paper_rel_change?, r.rel_change.as_ref()?);
    if r.outside_range {
        return Some(("not judged (†)".into(), None));
    }
    let (lo, hi, mean) = (d.p05?, d.p95?, d.mean?);
    let ci = match (d.ci95_lo, d.ci95_hi) {
        (Some(a), Some(b)) => format!(" [{a:+.2}, {b:+.2}]"),
        _ => String::new(),
    };
    let inside = (lo..=hi).contains(&paper);
    let place = if inside {
        "within p05-p95".to_string()
    } else if paper > hi {
        format!("outside: {:.2} points above p95", paper - hi)
    } else {
        format!("outside: {:.2} points below p05", lo - paper)
    };
    // The paper's one realisation can sit inside the spread while the average change
    // is far from it: say which, from the mean's interval.
    let mean_note = match (d.ci95_lo, d.ci95_hi) {
        (Some(a), Some(b)) if (a..=b).contains(&paper) => {
            "; the mean change's CI holds it".to_string()
        }
        (Some(_), Some(_)) if paper != 0.0 => {
            format!(
                "; the mean change is {:.2} x the paper's (its CI excludes it)",
                mean / paper
            )
        }
        _ => String::new(),
    };
    Some((
        format!("paper {paper:+.2} %, engine {mean:+.2} %{ci}: {place}{mean_note}"),
        Some(inside),
    ))
}

/// The paragraph under a table: rows inside and outside, the largest deviations, the
/// calibration targets apart from the predictions, the relative changes.
pub fn table_paragraph(rows: &[Row]) -> String {
    let published: Vec<(usize, &Row)> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.paper.is_some())
        .collect();
    if published.is_empty() {
        return String::new();
    }
    let (targets, predictions): (Vec<_>, Vec<_>) = published
        .iter()
        .partition(|(_, r)| r.role == Role::CalibrationTarget);
    let mut out = String::new();
    let count = |rows: &[&(usize, &Row)]| {
        let agree = rows.iter().filter(|(_, r)| agrees(r) == Some(true)).count();
        let disagree = rows
            .iter()
            .filter(|(_, r)| agrees(r) == Some(false))
            .count();
        let outside = rows.iter().filter(|(_, r)| r.outside_range).count();
        (agree, disagree, outside)
    };
    let targets: Vec<&(usize, &Row)> = targets.iter().collect();
    let predictions: Vec<&(usize, &Row)> = predictions.iter().collect();
    if !targets.is_empty() {
        let (a, _, _) = count(&targets);
        let _ = write!(
            out,
            "**Reading.** {} of the {} published values {} calibration target{} ({a} within 1 %: the fit, not a prediction). ",
            targets.len(),
            published.len(),
            if targets.len() == 1 { "is a" } else { "are" },
            if targets.len() == 1 { "" } else { "s" },
        );
    } else {
        out.push_str("**Reading.** ");
    }
    if !predictions.is_empty() {
        let (a, d, o) = count(&predictions);
        let _ = write!(
            out,
            "Of {} prediction{}, {a} agree{} with the paper, {d} do{} not{}.",
            predictions.len(),
            if predictions.len() == 1 { "" } else { "s" },
            if a == 1 { "s" } else { "" },
            if d == 1 { "es" } else { "" },
            if o > 0 {
                format!(
                    " and {o} {} outside the model's range (†, not judged)",
                    if o == 1 { "is" } else { "are" }
                )
            } else {
                String::new()
            }
        );
        // The largest deviations, by distance in the engine's own spread (stochastic)
        // or relative difference (deterministic).
        let mut worst: Vec<(f64, String)> = predictions
            .iter()
            .filter(|(_, r)| agrees(r) == Some(false))
            .map(|(_, r)| (deviation_size(r), format!("`{}` ({})", r.row, r.verdict)))
            .collect();
        worst.sort_by(|a, b| b.0.total_cmp(&a.0));
        if !worst.is_empty() {
            let names: Vec<String> = worst.into_iter().take(3).map(|w| w.1).collect();
            let _ = write!(out, " Largest deviations: {}.", names.join("; "));
        }
    }
    let rels: Vec<String> = rows
        .iter()
        .filter_map(|r| rel_change_verdict(r).map(|(v, _)| format!("`{}`: {v}", r.row)))
        .collect();
    if !rels.is_empty() {
        let _ = write!(
            out,
            " Relative changes (paired by replicate, 95 % CI of the mean): {}.",
            rels.join("; ")
        );
    }
    out.push_str("\n\n");
    out
}

/// How far a disagreeing row is from agreeing, for ranking: relative difference of a
/// deterministic row, distance to the nearer percentile over the 5-95 % width of a
/// stochastic one.
fn deviation_size(r: &Row) -> f64 {
    let Some(p) = r.paper else { return 0.0 };
    if let Some(d) = r.deterministic {
        return (d / p - 1.0).abs();
    }
    match (r.stats.p05, r.stats.p95) {
        (Some(lo), Some(hi)) if hi > lo => (p - p.clamp(lo, hi)).abs() / (hi - lo),
        _ => 0.0,
    }
}

/// One published figure in the report's opening summary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SummaryLine {
    /// Study name.
    pub study: String,
    /// The table's metric.
    pub table: String,
    /// Row.
    pub row: String,
    /// Published value.
    pub paper: f64,
    /// The engine's value or distribution, as printed.
    pub engine: String,
    /// Fitted or predicted.
    pub role: Role,
    /// The verdict.
    pub verdict: String,
    /// Whether it agrees with the paper (`None`: not judged; [`agrees`]).
    pub agrees: Option<bool>,
}

/// Every published figure of `f` as summary lines (values and relative changes).
pub fn summary_lines(f: &Finished) -> Vec<SummaryLine> {
    let mut out = Vec::new();
    for t in &f.spec.table {
        let rows = table_rows(f, t);
        let table = t.metric.clone();
        for r in &rows {
            let Some(paper) = r.paper else { continue };
            let engine = match (r.deterministic, r.outside_range) {
                (_, true) => "† outside the model's range".to_string(),
                (Some(d), _) => format!("{d:.4}"),
                (None, _) => match (r.stats.p50, r.stats.p05, r.stats.p95) {
                    (Some(m), Some(a), Some(b)) => format!("p50 {m:.4} (p05 {a:.4}, p95 {b:.4})"),
                    _ => "-".into(),
                },
            };
            out.push(SummaryLine {
                study: f.plan.study.name.clone(),
                table: table.clone(),
                row: r.row.clone(),
                paper,
                engine,
                role: r.role,
                // table_rows already says "not judged (†)" for a cell outside the range.
                verdict: r.verdict.clone(),
                agrees: agrees(r),
            });
            if let (Some(p), Some((v, agrees))) = (r.paper_rel_change, rel_change_verdict(r)) {
                out.push(SummaryLine {
                    study: f.plan.study.name.clone(),
                    table: format!("{table}: relative change %"),
                    row: r.row.clone(),
                    paper: p,
                    engine: r
                        .rel_change
                        .as_ref()
                        .and_then(|d| d.mean)
                        .map_or("-".into(), |m| format!("mean {m:+.2}")),
                    role: Role::Prediction,
                    verdict: v,
                    agrees,
                });
            }
        }
    }
    out
}

/// The summary that opens a report: counts, then one line per published figure.
pub fn summary_section(lines: &[SummaryLine]) -> String {
    if lines.is_empty() {
        return String::new();
    }
    let targets: Vec<&SummaryLine> = lines
        .iter()
        .filter(|l| l.role == Role::CalibrationTarget)
        .collect();
    let predictions: Vec<&SummaryLine> = lines
        .iter()
        .filter(|l| l.role == Role::Prediction)
        .collect();
    let count =
        |v: &[&SummaryLine], want: Option<bool>| v.iter().filter(|l| l.agrees == want).count();
    let mut md = String::from("## Summary\n\n");
    let _ = writeln!(
        md,
        "{} published figures: {} calibration targets ({} within 1 %), {} predictions, of which {} agree, {} do not and {} are not judged (outside the model's range).\n",
        lines.len(),
        targets.len(),
        count(&targets, Some(true)),
        predictions.len(),
        count(&predictions, Some(true)),
        count(&predictions, Some(false)),
        count(&predictions, None),
    );
    let _ = writeln!(md, "{VERDICT_RULES}\n");
    let _ = writeln!(
        md,
        "| study | figure | row | paper | engine | role | verdict |\n|---|---|---|---|---|---|---|"
    );
    for l in lines {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            l.study,
            l.table,
            l.row,
            l.paper,
            l.engine,
            match l.role {
                Role::CalibrationTarget => "calibration target",
                Role::Prediction => "prediction",
            },
            l.verdict
        );
    }
    md.push('\n');
    md
}
