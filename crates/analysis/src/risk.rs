//! The risk section of the report: exceedance probabilities with their Wilson
//! intervals per cell, curves against road class, heat maps over class x speed, and
//! where each probability first passes a level.

use std::collections::BTreeMap;
use std::fmt::Write;

use rollsweep_study::StudyError;
use rollsweep_study::spec::risk::{RiskSpec, Rule, Target, probability_column};
use rollsweep_study::table::BatchExt;

use crate::finished::{Finished, categories, group};
use crate::plots::Plots;
use crate::svg::{Chart, HeatMap, Layer};
use crate::text::{f4, pct, slug};

/// One probability of the risk section: its name and `cells.parquet` column stem.
#[derive(Debug, Clone, PartialEq)]
pub struct RiskColumn {
    /// Reader-facing name, e.g. `peak_rcf1n > 0.9`.
    pub name: String,
    /// Column stem (with `_ci95_lo`, `_ci95_hi`).
    pub column: String,
}

/// The probabilities a risk study reports: two-wheel lift, then each threshold.
pub fn risk_columns(risk: &RiskSpec) -> Vec<RiskColumn> {
    let mut v = vec![RiskColumn {
        name: "two-wheel lift".into(),
        column: "p_two_wheel_lift".into(),
    }];
    for &t in &risk.thresholds {
        v.push(RiskColumn {
            name: format!("{} > {t}", risk.metric),
            column: probability_column(&risk.metric, t),
        });
    }
    v
}

/// Where a probability first passes a level: the lowest value of `first` (in axis order)
/// at which any cell passes, and at that value the lowest `second`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Passing {
    /// Level (0.01 = 1 %).
    pub level: f64,
    /// (first, second) values, or None when no cell passes.
    pub at: Option<(String, String)>,
}

/// The lowest (first, second) at which `p` (per cell, by the cells listed in order)
/// exceeds each level; `order_first` / `order_second` give each cell's position on the
/// two axes.
pub fn first_passing(
    cells: &[(usize, usize, Option<f64>)],
    names_first: &[String],
    names_second: &[String],
    levels: &[f64],
) -> Vec<Passing> {
    levels
        .iter()
        .map(|&level| {
            let best = cells
                .iter()
                .filter(|(_, _, p)| p.is_some_and(|p| p > level))
                .map(|(a, b, _)| (*a, *b))
                .min();
            Passing {
                level,
                at: best.map(|(a, b)| (names_first[a].clone(), names_second[b].clone())),
            }
        })
        .collect()
}

/// The risk section of the report (studies with `[risk]`): probabilities with Wilson
/// intervals per cell, as tables grouped by the parameters other than road class and
/// coherence, as curves against road class (one per coherence, with interval bands), as
/// heat maps over class x speed, and where each probability first passes 1 %, 10 % and
/// 50 %. The figures are read from `cells.parquet`, so the report and the table agree.
pub(crate) fn risk_section(f: &Finished, plots: &Plots) -> Result<String, StudyError> {
    let Some(risk) = &f.plan.study.risk else {
        return Ok(String::new());
    };
    let name = &f.plan.study.name;
    let probs = risk_columns(risk);
    let mut col: BTreeMap<String, Vec<Option<f64>>> = BTreeMap::new();
    let mut n_jobs: Vec<u64> = Vec::new();
    let mut n_valid: Vec<u64> = Vec::new();
    let mut hit: Vec<Option<bool>> = Vec::new();
    let mut stop: Vec<Option<String>> = Vec::new();
    let metric_cols: Vec<String> = ["_p50", "_p95", "_p99"]
        .iter()
        .map(|q| format!("{}{q}", risk.metric))
        .collect();
    let adaptive = f.plan.adaptive();
    for b in rollsweep_study::table::read_parquet(&f.layout.cells())? {
        n_jobs.extend(b.u64_col("n_jobs")?);
        n_valid.extend(b.u64_col("n_valid")?);
        if adaptive.is_some() {
            hit.extend(b.bool_col("hit_budget")?);
            stop.extend(b.str_col("adaptive_stop")?);
            col.entry("target_half_width".into())
                .or_default()
                .extend(b.f64_col("target_half_width")?);
        }
        for p in &probs {
            for suffix in ["", "_ci95_lo", "_ci95_hi"] {
                let c = format!("{}{suffix}", p.column);
                col.entry(c.clone()).or_default().extend(b.f64_col(&c)?);
            }
        }
        for c in &metric_cols {
            col.entry(c.clone()).or_default().extend(b.f64_col(c)?);
        }
    }
    let get = |c: &str, cell: usize| col.get(c).and_then(|v| v.get(cell).copied().flatten());
    let idx = |path: &str| f.plan.param_paths.iter().position(|p| p == path);
    let x_path = idx("road.class").or_else(|| f.plan.study.axes.last().and_then(|a| idx(&a.path)));
    let series_path = idx("road.coherence").filter(|s| Some(*s) != x_path);
    let speed_path = idx("speed_kmh").filter(|s| Some(*s) != x_path && Some(*s) != series_path);
    let x_label = x_path
        .map(|p| f.plan.param_paths[p].clone())
        .unwrap_or_else(|| "cell".into());
    let (x_names, x_of) = categories(f, x_path);
    let (s_names, s_of) = categories(f, series_path);
    let (v_names, v_of) = categories(f, speed_path);

    let mut md = String::new();
    let _ = writeln!(md, "### Rollover risk\n");
    let _ = writeln!(
        md,
        "Probabilities per cell over its road realisations, in %, with the 95 % Wilson score interval in brackets (it stays meaningful at 0 of n and n of n: for 0 of n the upper end is z^2 / (n + z^2) = 3.84 / (n + 3.84)). Events: two-wheel lift, and `{}` strictly above each threshold; jobs that failed, diverged or left the model's range before lifting two wheels do not count (n is the count of the rest). Quantiles are type 7 over the realisations. Common random numbers: replicate r sees the same road seed in every cell.\n",
        risk.metric
    );
    let not_ok: Vec<(u64, usize)> = (0..n_jobs.len())
        .map(|c| (n_jobs[c] - n_valid.get(c).copied().unwrap_or(0), c))
        .filter(|x| x.0 > 0)
        .collect();
    if !not_ok.is_empty() {
        let mut worst = not_ok.clone();
        worst.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        let list: Vec<String> = worst
            .iter()
            .take(5)
            .map(|(k, c)| format!("`{}` ({k} of {})", f.plan.cells[*c].key, n_jobs[*c]))
            .collect();
        let _ = writeln!(
            md,
            "{} job(s) in {} cell(s) failed, diverged or left the model's range and are left out of n (see `status`, `reason`, `validity` in jobs.parquet); most in {}.\n",
            not_ok.iter().map(|x| x.0).sum::<u64>(),
            not_ok.len(),
            list.join(", ")
        );
    }
    if let Some(a) = adaptive {
        let hits: Vec<usize> = (0..f.plan.cells.len())
            .filter(|&c| hit.get(c).copied().flatten() == Some(true))
            .collect();
        let _ = writeln!(
            md,
            "Adaptive replicates: each stochastic cell ran {} realisations, then batches of {} until the Wilson interval of `{}` met `{}` or {} realisations (the budget) were reached; `n` below is the count used.\n",
            f.plan.study.replicates,
            a.batch,
            a.target,
            a.rule_text(),
            a.max_replicates
        );
        if let Rule::DecideBelow(level) = a.rule() {
            let count = |what: &str| stop.iter().filter(|s| s.as_deref() == Some(what)).count();
            let _ = writeln!(
                md,
                "Decision at {} %: {} cell(s) below, {} above, {} undecided at the budget.\n",
                100.0 * level,
                count("below"),
                count("above"),
                count("budget")
            );
        }
        if hits.is_empty() {
            let _ = writeln!(md, "No cell hit the budget.\n");
        } else {
            let _ = writeln!(
                md,
                "{} cell(s) hit the budget of {} realisations before the rule was met:\n",
                hits.len(),
                a.max_replicates
            );
            let target = adaptive_target_column(risk);
            let mut no_event = 0;
            for c in hits {
                let none = target
                    .as_deref()
                    .and_then(|t| get(t, c))
                    .is_some_and(|p| p == 0.0);
                no_event += usize::from(none);
                let _ = writeln!(
                    md,
                    "- `{}` (half-width {} %{})",
                    f.plan.cells[c].key,
                    pct(get("target_half_width", c)),
                    if none { ", no event" } else { "" }
                );
            }
            md.push('\n');
            if no_event > 0 {
                let _ = writeln!(
                    md,
                    "{no_event} of them saw no event at all: their probability is only bounded (below the Wilson upper end, about 3.84 / n). Probabilities this small need the rare-event mode (`[rare]`, subset simulation), not more crude realisations.\n"
                );
            }
        }
    }

    // Where each probability first passes 1 %, 10 %, 50 %.
    let levels = [0.01, 0.10, 0.50];
    let heat_panels = group(f, &[x_path, speed_path]);
    let _ = writeln!(
        md,
        "**Where the risk starts** (point estimates; the lowest {x_label} in axis order at which any {} passes the level, and at that {x_label} the lowest {}):\n",
        speed_path.map_or("cell", |_| "speed"),
        speed_path.map_or("-", |_| "speed_kmh")
    );
    let _ = writeln!(md, "| cells | probability | > 1 % | > 10 % | > 50 % |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for (panel, cells) in &heat_panels {
        for p in &probs {
            let pts: Vec<(usize, usize, Option<f64>)> = cells
                .iter()
                .map(|&c| (x_of[c], v_of[c], get(&p.column, c)))
                .collect();
            let passing = first_passing(&pts, &x_names, &v_names, &levels);
            let cellstr: Vec<String> = passing
                .iter()
                .map(|q| match &q.at {
                    Some((x, v)) if speed_path.is_some() => format!("{x} @ {v} km/h"),
                    Some((x, _)) => x.clone(),
                    None => "never".into(),
                })
                .collect();
            let _ = writeln!(md, "| {panel} | {} | {} |", p.name, cellstr.join(" | "));
        }
    }
    md.push('\n');

    // Tables and curves per panel (all parameters but class and coherence).
    for (panel, cells) in group(f, &[x_path, series_path]) {
        let _ = writeln!(md, "#### {panel}\n");
        let mut head = format!(
            "| {x_label} | {} | n |",
            series_path.map_or("-".into(), |p| f.plan.param_paths[p].clone())
        );
        let mut rule = "|---|---|---|".to_string();
        for p in &probs {
            let _ = write!(head, " P({}) % [95 % CI] |", p.name);
            rule.push_str("---|");
        }
        let _ = writeln!(
            md,
            "{head} {m} p50 | p95 | p99 |\n{rule}---|---|---|",
            m = risk.metric
        );
        for &c in &cells {
            let (nj, no) = (
                n_jobs.get(c).copied().unwrap_or(0),
                n_valid.get(c).copied().unwrap_or(0),
            );
            let n_text = if nj == no {
                nj.to_string()
            } else {
                format!("{no} of {nj}")
            };
            let mut row = format!(
                "| {}{} | {} | {n_text}{} |",
                x_names[x_of[c]],
                f.mark(c),
                s_names[s_of[c]],
                if hit.get(c).copied().flatten() == Some(true) {
                    " (budget)"
                } else {
                    ""
                }
            );
            for p in &probs {
                let lo = get(&format!("{}_ci95_lo", p.column), c);
                let hi = get(&format!("{}_ci95_hi", p.column), c);
                let _ = write!(
                    row,
                    " {} [{}, {}] |",
                    pct(get(&p.column, c)),
                    pct(lo),
                    pct(hi)
                );
            }
            for m in &metric_cols {
                let _ = write!(row, " {} |", f4(get(m, c)));
            }
            let _ = writeln!(md, "{row}");
        }
        md.push('\n');
        let ticks: Vec<(f64, String)> = x_names
            .iter()
            .enumerate()
            .map(|(i, n)| (i as f64, n.clone()))
            .collect();
        let mut links = Vec::new();
        for p in &probs {
            let mut layers = Vec::new();
            let mut colours = Vec::new();
            for (si, sname) in s_names.iter().enumerate() {
                let mut pts: Vec<(usize, f64, f64, f64)> = cells
                    .iter()
                    .filter(|&&c| s_of[c] == si)
                    .filter_map(|&c| {
                        Some((
                            x_of[c],
                            get(&p.column, c)?,
                            get(&format!("{}_ci95_lo", p.column), c)?,
                            get(&format!("{}_ci95_hi", p.column), c)?,
                        ))
                    })
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                pts.sort_by_key(|q| q.0);
                let x: Vec<f64> = pts.iter().map(|q| q.0 as f64).collect();
                layers.push(Layer::Band {
                    name: String::new(),
                    x: x.clone(),
                    lo: pts.iter().map(|q| 100.0 * q.2).collect(),
                    hi: pts.iter().map(|q| 100.0 * q.3).collect(),
                });
                layers.push(Layer::Line {
                    name: if sname.is_empty() {
                        p.name.clone()
                    } else {
                        sname.clone()
                    },
                    x,
                    y: pts.iter().map(|q| 100.0 * q.1).collect(),
                });
                colours.extend([si, si]);
            }
            let chart = Chart {
                title: format!("P({}) — {panel}", p.name),
                x_label: x_label.clone(),
                y_label: "probability [%] (95 % Wilson band)".into(),
                layers,
                x_tick_labels: ticks.clone(),
                colours,
                ..Chart::default()
            };
            let link = plots.write(
                &format!("{name}-risk-{}-{}.svg", slug(&p.column), slug(&panel)),
                &chart.render(),
            )?;
            links.push(format!("![P({}), {panel}]({link})", p.name));
            // The same on a log axis, where 0.1-5 % are not squashed against zero.
            let log = Chart {
                log_y: true,
                y_label: "probability [%], log axis (0 at the floor)".into(),
                ..chart
            };
            let link = plots.write(
                &format!("{name}-risk-{}-{}-log.svg", slug(&p.column), slug(&panel)),
                &log.render(),
            )?;
            links.push(format!("![P({}), {panel}, log axis]({link})", p.name));
        }
        let _ = writeln!(md, "{}\n", links.join(" "));
    }

    // Heat maps over class x speed, per remaining panel.
    if speed_path.is_some() {
        let _ = writeln!(
            md,
            "#### Heat maps: probability [%] over {x_label} x speed\n"
        );
        for (panel, cells) in &heat_panels {
            let mut links = Vec::new();
            for p in &probs {
                let mut values = vec![vec![None; v_names.len()]; x_names.len()];
                let mut hatched = vec![vec![false; v_names.len()]; x_names.len()];
                for &c in cells {
                    values[x_of[c]][v_of[c]] = get(&p.column, c);
                    hatched[x_of[c]][v_of[c]] = !f.mark(c).is_empty();
                }
                let h = HeatMap {
                    title: format!("P({}) — {panel}", p.name),
                    x_label: "speed_kmh".into(),
                    y_label: x_label.clone(),
                    columns: v_names.clone(),
                    rows: x_names.clone(),
                    values,
                    lo: 0.0,
                    hi: 1.0,
                    percent: true,
                    hatched,
                };
                let link = plots.write(
                    &format!("{name}-heat-{}-{}.svg", slug(&p.column), slug(panel)),
                    &h.render(),
                )?;
                links.push(format!("![P({}), {panel}]({link})", p.name));
            }
            let _ = writeln!(md, "{}\n", links.join(" "));
        }
    }
    // Tyre A against B: one curve per tyre in each panel of the other parameters, for
    // the first probability (two-wheel lift).
    let tyre_path = idx("tyre").filter(|t| Some(*t) != x_path);
    let (t_names, t_of) = categories(f, tyre_path);
    if let (Some(_), Some(p)) = (tyre_path.filter(|_| t_names.len() >= 2), probs.first()) {
        let _ = writeln!(md, "#### Tyres side by side: P({})\n", p.name);
        let ticks: Vec<(f64, String)> = x_names
            .iter()
            .enumerate()
            .map(|(i, n)| (i as f64, n.clone()))
            .collect();
        let mut links = Vec::new();
        for (panel, cells) in group(f, &[x_path, tyre_path]) {
            let mut layers = Vec::new();
            let mut colours = Vec::new();
            for (ti, tname) in t_names.iter().enumerate() {
                let mut pts: Vec<(usize, f64, f64, f64)> = cells
                    .iter()
                    .filter(|&&c| t_of[c] == ti)
                    .filter_map(|&c| {
                        Some((
                            x_of[c],
                            get(&p.column, c)?,
                            get(&format!("{}_ci95_lo", p.column), c)?,
                            get(&format!("{}_ci95_hi", p.column), c)?,
                        ))
                    })
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                pts.sort_by_key(|q| q.0);
                let x: Vec<f64> = pts.iter().map(|q| q.0 as f64).collect();
                layers.push(Layer::Band {
                    name: String::new(),
                    x: x.clone(),
                    lo: pts.iter().map(|q| 100.0 * q.2).collect(),
                    hi: pts.iter().map(|q| 100.0 * q.3).collect(),
                });
                layers.push(Layer::Line {
                    name: format!("tyre {tname}"),
                    x,
                    y: pts.iter().map(|q| 100.0 * q.1).collect(),
                });
                colours.extend([ti, ti]);
            }
            let chart = Chart {
                title: format!("P({}), tyres — {panel}", p.name),
                x_label: x_label.clone(),
                y_label: "probability [%] (95 % Wilson band)".into(),
                layers,
                x_tick_labels: ticks.clone(),
                colours,
                ..Chart::default()
            };
            let link = plots.write(
                &format!("{name}-tyres-{}-{}.svg", slug(&p.column), slug(&panel)),
                &chart.render(),
            )?;
            links.push(format!("![P({}) by tyre, {panel}]({link})", p.name));
        }
        let _ = writeln!(md, "{}\n", links.join(" "));
    }
    Ok(md)
}

/// The cells.parquet column of an adaptive study's target probability.
fn adaptive_target_column(risk: &RiskSpec) -> Option<String> {
    Some(match risk.target().ok()? {
        Target::TwoWheelLift => "p_two_wheel_lift".into(),
        Target::Exceeds(i) => probability_column(&risk.metric, risk.thresholds[i]),
    })
}
