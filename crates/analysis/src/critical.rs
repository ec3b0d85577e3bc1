//! The report's critical-value section (`[critical]`) and its "same roads" comparison
//! (`[paired]`): a table of each cell's distribution, an ECDF plot per cell with the
//! flat-road value marked, and the paired differences with McNemar's exact test.

use std::collections::BTreeMap;
use std::fmt::Write;

use rollsweep_study::StudyError;
use rollsweep_study::table::{BatchExt, read_parquet};

use crate::finished::Finished;
use crate::plots::Plots;
use crate::svg::{Chart, Layer};
use crate::text::{f4, slug};

/// The cells.parquet columns the section reads (f64 or u64 read as f64).
const F64: [&str; 12] = [
    "peak_rcf1n_paired_diff",
    "peak_rcf1n_paired_diff_ci95_lo",
    "peak_rcf1n_paired_diff_ci95_hi",
    "critical_p05",
    "critical_p50",
    "critical_p95",
    "critical_value_no_road",
    "critical_value_paired_diff",
    "critical_value_paired_diff_ci95_lo",
    "critical_value_paired_diff_ci95_hi",
    "critical_reached_mcnemar_p",
    "two_wheel_lift_mcnemar_p",
];
const U64: [&str; 10] = [
    "n_pairs",
    "critical_n_found",
    "critical_n_none_in_bracket",
    "critical_n_below_bracket",
    "critical_n_multiple",
    "paired_reference",
    "critical_reached_n01",
    "critical_reached_n10",
    "two_wheel_lift_n01",
    "two_wheel_lift_n10",
];

/// The columns of [`F64`] and [`U64`] that cells.parquet holds, as f64 by cell.
fn cell_columns(f: &Finished) -> Result<BTreeMap<&'static str, Vec<Option<f64>>>, StudyError> {
    let mut col: BTreeMap<&'static str, Vec<Option<f64>>> = BTreeMap::new();
    for b in read_parquet(&f.layout.cells())? {
        for c in F64 {
            if b.column_by_name(c).is_some() {
                col.entry(c).or_default().extend(b.f64_col(c)?);
            }
        }
        for c in U64 {
            if b.column_by_name(c).is_some() {
                let v = b.u64_col(c)?.into_iter().map(|x| Some(x as f64));
                col.entry(c).or_default().extend(v);
            }
        }
    }
    Ok(col)
}

/// A `[paired]` study without `[critical]`: each cell against its reference on the
/// same roads, by peak RCF1n (paired difference, scatter) and two-wheel lift (McNemar).
fn paired_section(f: &Finished, plots: &Plots) -> Result<String, StudyError> {
    if f.plan.study.paired.is_none() {
        return Ok(String::new());
    }
    let col = cell_columns(f)?;
    let get = |c: &str, cell: usize| col.get(c).and_then(|v| v.get(cell).copied().flatten());
    let n = |c: &str, cell: usize| get(c, cell).map_or(0, |x| x as u64);
    let mut md = String::new();
    let _ = writeln!(md, "### Same roads, A vs B\n");
    let _ = writeln!(
        md,
        "Each cell against its reference on the same road realisations: the mean paired difference of peak RCF1n (cell minus reference) with its 95 % t interval, and McNemar's exact test on two-wheel lift's discordant pairs (n01 = in the cell only, n10 = in the reference only; pairs of jobs inside the model's range).\n"
    );
    let _ = writeln!(
        md,
        "| cell | reference | pairs | peak RCF1n diff [95 %] | lift n01 / n10 | McNemar p |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for (c, cell) in f.plan.cells.iter().enumerate() {
        let r = n("paired_reference", c) as usize;
        if r == c || r >= f.plan.cells.len() {
            continue;
        }
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} [{}, {}] | {} / {} | {} |",
            cell.key,
            f.plan.cells[r].key,
            n("n_pairs", c),
            f4(get("peak_rcf1n_paired_diff", c)),
            f4(get("peak_rcf1n_paired_diff_ci95_lo", c)),
            f4(get("peak_rcf1n_paired_diff_ci95_hi", c)),
            n("two_wheel_lift_n01", c),
            n("two_wheel_lift_n10", c),
            p_value(get("two_wheel_lift_mcnemar_p", c)),
        );
    }
    md.push('\n');
    md.push_str(&same_roads_scatter(f, plots, &n, "peak_rcf1n")?);
    Ok(md)
}

/// The section, or "" for a study without `[critical]` or `[paired]`.
pub(crate) fn critical_section(f: &Finished, plots: &Plots) -> Result<String, StudyError> {
    let Some(spec) = &f.plan.study.critical else {
        return paired_section(f, plots);
    };
    let paired = f.plan.study.paired.is_some();
    let col = cell_columns(f)?;
    let get = |c: &str, cell: usize| col.get(c).and_then(|v| v.get(cell).copied().flatten());
    let n = |c: &str, cell: usize| get(c, cell).map_or(0, |x| x as u64);
    let p = &spec.parameter;
    let mut md = String::new();
    let _ = writeln!(md, "### Critical {p}\n");
    let _ = writeln!(
        md,
        "Per job, the smallest `{p}` in [{}, {}] at which {} on the job's own road: {} scan points, then bisection to {}. `none` searches saw no event in the bracket (right-censored), `below` saw it at the lower end; quantiles are of all searches (censored ones beyond the ends), `-` where censoring reaches them. The flat-road value is the same search without road.\n",
        spec.bracket[0],
        spec.bracket[1],
        event_text(spec),
        spec.scan,
        spec.tolerance
    );
    let _ = writeln!(
        md,
        "| cell | found | none | below | multiple | p05 | p50 | p95 | flat road |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for (c, cell) in f.plan.cells.iter().enumerate() {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            cell.key,
            n("critical_n_found", c),
            n("critical_n_none_in_bracket", c),
            n("critical_n_below_bracket", c),
            n("critical_n_multiple", c),
            f4(get("critical_p05", c)),
            f4(get("critical_p50", c)),
            f4(get("critical_p95", c)),
            get("critical_value_no_road", c).map_or("none in bracket".into(), |v| f4(Some(v))),
        );
    }
    md.push('\n');
    let name = &f.plan.study.name;
    for (c, cell) in f.plan.cells.iter().enumerate() {
        let mut v: Vec<f64> = f
            .values("critical_value", c)
            .into_iter()
            .flatten()
            .collect();
        v.sort_by(f64::total_cmp);
        let total = cell.jobs as f64;
        if v.is_empty() {
            continue;
        }
        // A step ECDF over all searches: it ends below 1 by the censored share.
        let (mut x, mut y) = (vec![v[0]], vec![0.0]);
        for (i, &val) in v.iter().enumerate() {
            x.extend([val, val]);
            y.extend([i as f64 / total, (i + 1) as f64 / total]);
        }
        let mut layers = vec![Layer::Line {
            name: "ECDF over the roads".into(),
            x,
            y,
        }];
        if let Some(flat) = get("critical_value_no_road", c) {
            layers.push(Layer::VLine {
                name: "flat road".into(),
                x: flat,
            });
        }
        let chart = Chart {
            title: format!("Critical {p}: {}", cell.key),
            x_label: p.clone(),
            y_label: "share of roads with the event at or below".into(),
            layers,
            ..Chart::default()
        };
        let link = plots.write(
            &format!("{name}-critical-{}-{c}.svg", slug(p)),
            &chart.render(),
        )?;
        let _ = writeln!(md, "![critical {p}, {}]({link})\n", cell.key);
    }
    if paired {
        md.push_str(&same_roads(f, &get, &n, p));
        md.push_str(&same_roads_scatter(f, plots, &n, "critical_value")?);
    }
    Ok(md)
}

/// Per paired cell, the per-job `figure` (a jobs.parquet column the report loads:
/// `critical_value`, `peak_rcf1n`) against its reference's on the same roads, one point
/// per replicate where both have it, with the diagonal: points below it are roads on
/// which the cell's value is lower.
fn same_roads_scatter(
    f: &Finished,
    plots: &Plots,
    n: &dyn Fn(&str, usize) -> u64,
    p: &str,
) -> Result<String, StudyError> {
    let name = &f.plan.study.name;
    let mut links = Vec::new();
    for (c, cell) in f.plan.cells.iter().enumerate() {
        let r = n("paired_reference", c) as usize;
        if r == c || r >= f.plan.cells.len() || n("n_pairs", c) == 0 {
            continue;
        }
        let (mine, theirs) = (f.values(p, c), f.values(p, r));
        let (x, y): (Vec<f64>, Vec<f64>) = theirs
            .iter()
            .zip(&mine)
            .filter_map(|(a, b)| Some(((*a)?, (*b)?)))
            .unzip();
        if x.is_empty() {
            continue;
        }
        let lo = x.iter().chain(&y).copied().fold(f64::INFINITY, f64::min);
        let hi = x
            .iter()
            .chain(&y)
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let chart = Chart {
            title: format!("{p} on the same roads: {}", cell.key),
            x_label: format!("{p}, reference {}", f.plan.cells[r].key),
            y_label: format!("{p}, this cell"),
            layers: vec![
                Layer::Points {
                    name: format!("{} roads", x.len()),
                    x,
                    y,
                },
                Layer::Line {
                    name: "equal".into(),
                    x: vec![lo, hi],
                    y: vec![lo, hi],
                },
            ],
            equal_aspect: true,
            ..Chart::default()
        };
        let link = plots.write(
            &format!("{name}-same-roads-{}-{c}.svg", slug(p)),
            &chart.render(),
        )?;
        links.push(format!("![same roads, {}]({link})", cell.key));
    }
    Ok(if links.is_empty() {
        String::new()
    } else {
        format!("{}\n\n", links.join(" "))
    })
}

fn event_text(spec: &rollsweep_study::spec::critical::CriticalSpec) -> String {
    use rollsweep_study::spec::critical::Event;
    match &spec.event {
        Event::TwoWheelLift => "two wheels lift".into(),
        Event::Reaches { metric, threshold } => format!("`{metric}` reaches {threshold}"),
    }
}

/// A p-value: four decimals, or two significant digits below 0.001.
fn p_value(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 1e-3 => format!("{p:.1e}"),
        p => f4(p),
    }
}

/// The "same roads, A vs B" table.
fn same_roads(
    f: &Finished,
    get: &dyn Fn(&str, usize) -> Option<f64>,
    n: &dyn Fn(&str, usize) -> u64,
    p: &str,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "### Same roads, A vs B\n");
    let _ = writeln!(
        md,
        "Each cell against its reference on the same road realisations (replicate r is the same seed in both): the mean paired difference of the critical {p} (cell minus reference, pairs where both searches found one) with its 95 % t interval, and McNemar's exact test on the discordant pairs: n01 = event in the cell only, n10 = in the reference only.\n"
    );
    let _ = writeln!(
        md,
        "| cell | reference | critical diff [95 %] | reached n01 / n10 | McNemar p | lift n01 / n10 | McNemar p |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (c, cell) in f.plan.cells.iter().enumerate() {
        if get("critical_value_paired_diff", c).is_none()
            && n("critical_reached_n01", c) + n("critical_reached_n10", c) == 0
            && get("two_wheel_lift_mcnemar_p", c).is_none()
        {
            continue;
        }
        let r = n("paired_reference", c) as usize;
        let _ = writeln!(
            md,
            "| {} | {} | {} [{}, {}] | {} / {} | {} | {} / {} | {} |",
            cell.key,
            f.plan.cells.get(r).map_or("-", |x| x.key.as_str()),
            f4(get("critical_value_paired_diff", c)),
            f4(get("critical_value_paired_diff_ci95_lo", c)),
            f4(get("critical_value_paired_diff_ci95_hi", c)),
            n("critical_reached_n01", c),
            n("critical_reached_n10", c),
            p_value(get("critical_reached_mcnemar_p", c)),
            n("two_wheel_lift_n01", c),
            n("two_wheel_lift_n10", c),
            p_value(get("two_wheel_lift_mcnemar_p", c)),
        );
    }
    md.push('\n');
    md
}
