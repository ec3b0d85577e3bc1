//! `rollsweep report`: a finished study against the paper's published values, as
//! Markdown with SVG plots next to it.
//!
//! What to compare comes from the study file's `[report]` table:
//!
//! ```toml
//! [report]
//! title = "Table 6: peak RCF1n with different road excitation"
//! notes = ["One sentence per known reason the engine cannot match the paper."]
//! plots = ["rcf1n", "road"]            # trace plots from kept traces (see `TracePlot`)
//! [[report.table]]
//! metric = "peak_rcf1n"                 # a jobs.parquet column
//! kind = "value"                        # or "ratio_to_baseline_pct" (100 x / baseline)
//! published = { "without road" = 0.7227 }            # by cell label (or cell key)
//! published_rel_change_pct = { "coh3, class C" = 12.15 }
//! [[report.sweep]]
//! metric = "peak_rcf1n"
//! x = "road.phase_deg"                  # parameter on the x axis
//! over = "road.road_phase_deg"          # min / mean / max over this parameter
//! ```
//! Every number is computed from `jobs.parquet` with the functions of [`rollsweep_study::stats`],
//! the same ones that fill `cells.parquet`.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

use rollsweep_study::StudyError;
use rollsweep_study::spec::report::{ReportSpec, SweepSpec, TableKind, TracePlot};
use rollsweep_study::stats::{Describe, describe};
use rollsweep_study::store::Layout;
use rollsweep_study::table::{BatchExt, atomic_write_bytes, read_parquet};

use crate::finished::{Finished, OUTSIDE_MARK};
use crate::plots::{Plots, metric_label};
use crate::risk::risk_section;
use crate::svg::{Chart, Layer, histogram_clipped};
use crate::text::{f4, slug};

pub use crate::fidelity::{Row, table_rows};

/// Writes the plots of `f` into `plots_dir` and returns the report's Markdown (plot
/// links relative to `link_prefix`).
pub fn render(f: &Finished, plots_dir: &Path, link_prefix: &str) -> Result<String, StudyError> {
    let plots = Plots::create(plots_dir, link_prefix)?;
    let name = &f.plan.study.name;
    let mut md = String::new();
    let title = if f.spec.title.is_empty() {
        format!("Study {name}")
    } else {
        f.spec.title.clone()
    };
    let _ = writeln!(md, "## {title}\n");
    let stoch = f.plan.cells.iter().filter(|c| c.stochastic).count();
    let _ = writeln!(
        md,
        "Study `{name}` (id `{}`): {} cells ({stoch} on stochastic roads), {} jobs, {} road realisations per stochastic cell, study seed {}.{}\n",
        f.plan.study_id,
        f.plan.cells.len(),
        f.cell.len(),
        match f.plan.adaptive() {
            Some(a) => format!(
                "{} to {} (adaptive)",
                f.plan.study.replicates, a.max_replicates
            ),
            None => f.plan.study.replicates.to_string(),
        },
        f.plan.study.seed,
        f.plan
            .baseline
            .map(|b| format!(
                " Relative changes are paired by replicate against `{}`.",
                f.row_label(b)
            ))
            .unwrap_or_default()
    );
    md.push_str(&f.outside_paragraph());
    md.push_str(&f.spin_paragraph());
    let write_svg = |file: &str, chart: &Chart| plots.write(file, &chart.render());
    for t in &f.spec.table {
        let rows = table_rows(f, t);
        let unit = if t.kind == TableKind::RatioToBaselinePct {
            format!("{} [% of baseline]", t.metric)
        } else {
            t.metric.clone()
        };
        if !t.caption.is_empty() {
            let _ = writeln!(md, "**{}** ({unit})\n", t.caption);
        } else {
            let _ = writeln!(md, "**{unit}**\n");
        }
        let _ = writeln!(
            md,
            "| row | paper | engine (deterministic) | mean | p05 | p50 | p95 | 95 % CI of mean | paper percentile | rel. change % (paired, 95 % CI) | paper rel. change % | role | verdict |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &rows {
            let s = &r.stats;
            let stoch = r.deterministic.is_none();
            // A cell outside the model's range shows no mean: its jobs describe the
            // equations (class E's RCF3 "mean" of 12,536 % is no vehicle's).
            let ci = match (s.ci95_lo, s.ci95_hi) {
                _ if r.outside_range => "†".into(),
                (Some(a), Some(b)) => format!("[{a:.4}, {b:.4}]"),
                _ => "-".into(),
            };
            let rel = r
                .rel_change
                .as_ref()
                .and_then(|d| {
                    d.mean.map(|m| match (d.ci95_lo, d.ci95_hi) {
                        (Some(a), Some(b)) => format!("{m:+.2} [{a:+.2}, {b:+.2}]"),
                        _ => format!("{m:+.2}"),
                    })
                })
                .unwrap_or("-".into());
            let rel = if r.outside_range && rel != "-" {
                "†".into()
            } else {
                rel
            };
            let dist = |x: Option<f64>| if stoch { f4(x) } else { "-".into() };
            let mean = if r.outside_range {
                "†".into()
            } else {
                dist(s.mean)
            };
            let _ = writeln!(
                md,
                "| {}{} | {} | {} | {mean} | {} | {} | {} | {ci} | {} | {rel} | {} | {} | {} |",
                r.row,
                if r.outside_range { OUTSIDE_MARK } else { "" },
                f4(r.paper),
                f4(r.deterministic),
                dist(s.p05),
                dist(s.p50),
                dist(s.p95),
                r.paper_percentile.map_or("-".into(), |p| format!("{p:.1}")),
                r.paper_rel_change
                    .map_or("-".into(), |p| format!("{p:+.2}")),
                match (r.paper, r.role) {
                    (None, _) => "-",
                    (_, crate::fidelity::Role::CalibrationTarget) => "calibration target",
                    (_, crate::fidelity::Role::Prediction) => "prediction",
                },
                r.verdict
            );
        }
        md.push('\n');
        md.push_str(&crate::fidelity::table_paragraph(&rows));
        let axis = match t.kind {
            TableKind::RatioToBaselinePct => {
                format!("{}, % of the baseline cell's", metric_label(&t.metric))
            }
            TableKind::Value => metric_label(&t.metric),
        };
        let mut stochastic_rows = Vec::new();
        for (c, r) in rows.iter().enumerate() {
            if r.deterministic.is_some() || r.stats.n == 0 {
                continue;
            }
            let v = f.figure(t, c);
            stochastic_rows.push((r.row.clone(), v.clone()));
            let h = histogram_clipped(&v, 30);
            let mut layers = vec![Layer::Histogram {
                name: h.legend(v.len()),
                edges: h.edges,
                counts: h.counts,
            }];
            if let Some(p) = r.paper {
                layers.push(Layer::VLine {
                    name: format!("paper {p}"),
                    x: p,
                });
            }
            let chart = Chart {
                title: format!("{name}: {} — {}", r.row, t.metric),
                x_label: axis.clone(),
                y_label: "realisations".into(),
                layers,
                ..Chart::default()
            };
            let link = write_svg(
                &format!("{name}-{}-{}.svg", slug(&t.metric), slug(&r.row)),
                &chart,
            )?;
            let _ = writeln!(md, "![{} distribution of {}]({link})", t.metric, r.row);
        }
        if stochastic_rows.len() >= 2 {
            let chart = overlay_chart(
                &format!("{name}: {} — every row", t.metric),
                &axis,
                &stochastic_rows,
            );
            let link = write_svg(&format!("{name}-{}-rows.svg", slug(&t.metric)), &chart)?;
            let _ = writeln!(md, "\n![{} distributions of every row]({link})", t.metric);
        }
        md.push('\n');
    }
    if f.spec == ReportSpec::default() {
        md.push_str(&by_cell_section(f, &plots)?);
    }
    for s in &f.spec.sweep {
        let link = write_svg(
            &format!("{name}-sweep-{}-{}.svg", slug(&s.metric), slug(&s.x)),
            &sweep_chart(f, s)?,
        )?;
        let _ = writeln!(md, "![{} against {}]({link})\n", s.metric, s.x);
        md.push_str(&sweep_reading(f, s)?);
    }
    if f.plan.study.risk.is_some() {
        md.push_str(&risk_section(f, &plots)?);
    }
    md.push_str(&crate::rare::rare_section(f, &plots)?);
    md.push_str(&crate::critical::critical_section(f, &plots)?);
    md.push_str(&crate::sensitivity::sensitivity_section(f, &plots)?);
    let traces = kept_traces(f);
    let trace_plots: &[TracePlot] = if f.spec == ReportSpec::default() {
        &TracePlot::ALL
    } else {
        &f.spec.plots
    };
    for p in trace_plots {
        if traces.is_empty() {
            break;
        }
        let chart = trace_chart(*p, &traces, &format!("{name}: "))?;
        let link = write_svg(&format!("{name}-{}.svg", p.name()), &chart)?;
        let _ = writeln!(md, "![{}]({link})\n", p.name());
    }
    if !f.spec.notes.is_empty() {
        let _ = writeln!(md, "Why the engine and the paper can differ here:\n");
        for n in &f.spec.notes {
            let _ = writeln!(md, "- {n}");
        }
        md.push('\n');
    }
    Ok(md)
}

/// The distributions of several rows on one pair of axes (tyre A against B, the
/// coherence profiles), as histogram outlines over common bins.
fn overlay_chart(title: &str, x_label: &str, rows: &[(String, Vec<f64>)]) -> Chart {
    let all: Vec<f64> = rows.iter().flat_map(|r| r.1.iter().copied()).collect();
    let pooled = histogram_clipped(&all, 40);
    let edges = pooled.edges;
    let (lo, hi) = (edges[0], edges[edges.len() - 1]);
    let bins = edges.len() - 1;
    let w = (hi - lo) / bins as f64;
    let mut layers = Vec::new();
    for (label, v) in rows {
        let mut counts = vec![0.0; bins];
        let mut outside = 0;
        for &x in v.iter().filter(|x| x.is_finite()) {
            if x < lo || x > hi {
                outside += 1;
                continue;
            }
            counts[(((x - lo) / w) as usize).min(bins - 1)] += 1.0;
        }
        // The outline of the bars: up and across each bin.
        let (mut xs, mut ys) = (vec![lo], vec![0.0]);
        for (k, n) in counts.iter().enumerate() {
            xs.extend([edges[k], edges[k + 1]]);
            ys.extend([*n, *n]);
        }
        xs.push(hi);
        ys.push(0.0);
        layers.push(Layer::Line {
            name: if outside > 0 {
                format!("{label} ({outside} outside, not shown)")
            } else {
                label.clone()
            },
            x: xs,
            y: ys,
        });
    }
    Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: "realisations per bin".into(),
        layers,
        ..Chart::default()
    }
}

/// A study without a `[report]` table: every per-cell figure of cells.parquet by cell,
/// as a table (mean, p05, p50, p95 over the realisations; the value of a deterministic
/// cell) and a plot.
fn by_cell_section(f: &Finished, plots: &Plots) -> Result<String, StudyError> {
    let name = &f.plan.study.name;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "The study file has no `[report]` table, so this report shows every per-cell figure by cell; a `[report]` table adds comparisons with published values (see the README, Studies).\n"
    );
    let ticks: Vec<(f64, String)> = (0..f.plan.cells.len())
        .map(|c| (c as f64, f.row_label(c)))
        .collect();
    for m in rollsweep_model::CELL_FIGURES {
        let label = metric_label(m);
        let _ = writeln!(md, "**{label}** (`{m}`)\n");
        let _ = writeln!(md, "| cell | n ok | mean or value | p05 | p50 | p95 |");
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        let (mut x, mut mean, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut any_spread = false;
        for c in 0..f.plan.cells.len() {
            let v: Vec<f64> = f.values(m, c).into_iter().flatten().collect();
            let d = describe(&v);
            let stochastic = f.plan.cells[c].stochastic;
            let dist = |q: Option<f64>| if stochastic { f4(q) } else { "-".into() };
            let _ = writeln!(
                md,
                "| {}{} | {} | {} | {} | {} | {} |",
                f.row_label(c),
                f.mark(c),
                d.n,
                f4(d.mean),
                dist(d.p05),
                dist(d.p50),
                dist(d.p95)
            );
            if let Some(mu) = d.mean {
                x.push(c as f64);
                mean.push(mu);
                lo.push(d.p05.unwrap_or(mu));
                hi.push(d.p95.unwrap_or(mu));
                any_spread |= stochastic;
            }
        }
        md.push('\n');
        let mut layers = Vec::new();
        if any_spread {
            layers.push(Layer::Band {
                name: "p05-p95 over realisations".into(),
                x: x.clone(),
                lo,
                hi,
            });
        }
        layers.push(Layer::Line {
            name: "mean (value of a deterministic cell)".into(),
            x,
            y: mean,
        });
        let colours = if any_spread { vec![0, 0] } else { vec![0] };
        let chart = Chart {
            title: format!("{name}: {m} by cell"),
            x_label: "cell".into(),
            y_label: label.clone(),
            layers,
            x_tick_labels: ticks.clone(),
            colours,
            ..Chart::default()
        };
        let link = plots.write(&format!("{name}-cells-{}.svg", slug(m)), &chart.render())?;
        let _ = writeln!(md, "![{m} by cell]({link})\n");
    }
    Ok(md)
}

/// The values of a sweep's metric grouped by its x parameter: (x, values), ascending.
fn sweep_groups(f: &Finished, s: &SweepSpec) -> Result<Vec<(f64, Vec<f64>)>, StudyError> {
    let px = f
        .plan
        .param_paths
        .iter()
        .position(|p| *p == s.x)
        .ok_or_else(|| StudyError::Invalid {
            origin: f.plan.origin.clone(),
            key: "report.sweep.x".into(),
            value: s.x.clone(),
            reason: "is not an axis or cell parameter of the study".into(),
        })?;
    let mut by_x: BTreeMap<i64, (f64, Vec<f64>)> = BTreeMap::new();
    for c in 0..f.plan.cells.len() {
        let xv = &f.plan.cells[c].params[px];
        let x = xv
            .as_float()
            .or_else(|| xv.as_integer().map(|i| i as f64))
            .unwrap_or(f64::NAN);
        let vals: Vec<f64> = f.values(&s.metric, c).into_iter().flatten().collect();
        by_x.entry((x * 1e6).round() as i64)
            .or_insert((x, Vec::new()))
            .1
            .extend(vals);
    }
    Ok(by_x.into_values().collect())
}

/// The numbers behind a sweep plot: a table of mean, min and max per x, where the
/// mean is largest and smallest, how much x and the reduced-over parameter each move
/// it; for the left/right phase difference of a periodic road, the check against the
/// road's roll excitation, which grows as |sin(sigma / 2)| (largest at 180 deg).
fn sweep_reading(f: &Finished, s: &SweepSpec) -> Result<String, StudyError> {
    let groups = sweep_groups(f, s)?;
    let rows: Vec<(f64, Describe)> = groups.iter().map(|(x, v)| (*x, describe(v))).collect();
    let valid: Vec<(f64, f64, f64, f64)> = rows
        .iter()
        .filter_map(|(x, d)| Some((*x, d.mean?, d.min?, d.max?)))
        .collect();
    if valid.is_empty() {
        return Ok(String::new());
    }
    let over = s.over.clone().unwrap_or_else(|| "replicates".into());
    let mut md = format!(
        "| {} | mean {} | min over {over} | max over {over} |\n|---|---|---|---|\n",
        s.x, s.metric
    );
    for (x, mean, lo, hi) in &valid {
        let _ = writeln!(md, "| {x} | {mean:.4} | {lo:.4} | {hi:.4} |");
    }
    let by_mean = |a: &&(f64, f64, f64, f64), b: &&(f64, f64, f64, f64)| a.1.total_cmp(&b.1);
    let (Some(top), Some(bottom)) = (valid.iter().max_by(by_mean), valid.iter().min_by(by_mean))
    else {
        return Ok(md);
    };
    let spread = valid.iter().map(|v| v.3 - v.2).fold(0.0, f64::max);
    let _ = write!(
        md,
        "\n**Reading.** The mean {} is largest at {} = {} ({:.4}) and smallest at {} ({:.4}): {} moves it by {:+.1} %. At one {}, {over} moves it by up to {spread:.4}.",
        s.metric,
        s.x,
        top.0,
        top.1,
        bottom.0,
        bottom.1,
        s.x,
        100.0 * (top.1 / bottom.1 - 1.0),
        s.x,
    );
    if s.x == "road.phase_deg" {
        let anti = (top.0.rem_euclid(360.0) - 180.0).abs() <= 30.0;
        let _ = write!(
            md,
            " Check: a periodic road's roll input grows as |sin(sigma / 2)|, largest at 180 deg out of phase and zero in phase; the engine's maximum at {} deg {}.",
            top.0,
            if anti {
                "agrees (within 30 deg of 180)"
            } else {
                "does not (more than 30 deg from 180)"
            }
        );
    }
    md.push_str("\n\n");
    Ok(md)
}

fn sweep_chart(f: &Finished, s: &SweepSpec) -> Result<Chart, StudyError> {
    let groups = sweep_groups(f, s)?;
    let xs: Vec<f64> = groups.iter().map(|v| v.0).collect();
    let stat = |g: fn(&Describe) -> Option<f64>| {
        groups
            .iter()
            .map(|v| g(&describe(&v.1)).unwrap_or(f64::NAN))
            .collect::<Vec<f64>>()
    };
    let over = s.over.clone().unwrap_or_else(|| "replicates".into());
    Ok(Chart {
        title: format!("{}: {} against {}", f.plan.study.name, s.metric, s.x),
        x_label: s.x.clone(),
        y_label: metric_label(&s.metric),
        layers: vec![
            Layer::Band {
                name: format!("min-max over {over}"),
                x: xs.clone(),
                lo: stat(|d| d.min),
                hi: stat(|d| d.max),
            },
            Layer::Line {
                name: format!("mean over {over}"),
                x: xs.clone(),
                y: stat(|d| d.mean),
            },
        ],
        ..Chart::default()
    })
}

/// Replicate-0 traces of every cell: (label, path).
pub fn kept_traces(f: &Finished) -> Vec<(String, PathBuf)> {
    (0..f.plan.cells.len())
        .map(|c| (f.row_label(c), f.layout.trace(c, 0)))
        .filter(|(_, p)| p.exists())
        .collect()
}

/// A trace file as `simulate --trace` writes it: Parquet, or CSV (a header row of column
/// names, one row of numbers per step).
enum TraceFile {
    Parquet(Vec<arrow_array::RecordBatch>),
    Csv {
        path: PathBuf,
        header: Vec<String>,
        rows: Vec<Vec<String>>,
    },
}

impl TraceFile {
    fn read(path: &Path) -> Result<Self, StudyError> {
        if path.extension().and_then(|e| e.to_str()) != Some("csv") {
            return Ok(Self::Parquet(read_parquet(path)?));
        }
        let text = std::fs::read_to_string(path).map_err(StudyError::io(path))?;
        let mut lines = text.lines();
        let split = |l: &str| {
            l.split(',')
                .map(|c| c.trim().to_string())
                .collect::<Vec<_>>()
        };
        let header = lines.next().map(split).unwrap_or_default();
        Ok(Self::Csv {
            path: path.to_path_buf(),
            header,
            rows: lines.filter(|l| !l.trim().is_empty()).map(split).collect(),
        })
    }

    /// Column `name` as numbers (an empty cell is NaN).
    fn column(&self, name: &str) -> Result<Vec<f64>, StudyError> {
        match self {
            Self::Parquet(b) => Ok(b
                .iter()
                .map(|x| x.f64_col(name))
                .collect::<Result<Vec<_>, _>>()?
                .into_iter()
                .flatten()
                .map(|v| v.unwrap_or(f64::NAN))
                .collect()),
            Self::Csv { path, header, rows } => {
                let i = header.iter().position(|h| h == name).ok_or_else(|| {
                    StudyError::corrupt(
                        path.clone(),
                        format!("no column `{name}`: not a trace of `simulate --trace`"),
                    )
                })?;
                rows.iter()
                    .enumerate()
                    .map(|(r, row)| match row.get(i).map(String::as_str) {
                        None | Some("") => Ok(f64::NAN),
                        Some(cell) => cell.parse().map_err(|_| {
                            StudyError::corrupt(
                                path.clone(),
                                format!("row {}, column `{name}`: `{cell}` is not a number", r + 2),
                            )
                        }),
                    })
                    .collect()
            }
        }
    }
}

/// One of the paper's figures from one or more trace files, overlaid.
pub fn trace_chart(
    kind: TracePlot,
    traces: &[(String, PathBuf)],
    title_prefix: &str,
) -> Result<Chart, StudyError> {
    let mut layers = Vec::new();
    // A pair of series of one trace (left and right track, front and rear, load and
    // force) share its colour, the second dashed.
    let (mut colours, mut dashed) = (Vec::new(), Vec::new());
    for (k, (label, path)) in traces.iter().enumerate() {
        let pair = matches!(kind, TracePlot::Slip | TracePlot::Road | TracePlot::Tyre4);
        colours.extend(if pair { vec![k, k] } else { vec![k] });
        dashed.extend(if pair { vec![false, true] } else { vec![false] });
        let trace = TraceFile::read(path)?;
        let col = |n: &str| trace.column(n);
        let deg = |v: Vec<f64>| v.into_iter().map(f64::to_degrees).collect::<Vec<_>>();
        let t = col("t_s")?;
        let line = |name: String, x: Vec<f64>, y: Vec<f64>| Layer::Line { name, x, y };
        match kind {
            TracePlot::Rcf1n => layers.push(line(label.clone(), t, col("rcf1n")?)),
            TracePlot::Slip => {
                layers.push(line(
                    format!("{label} front"),
                    t.clone(),
                    deg(col("alpha_front_rad")?),
                ));
                layers.push(line(
                    format!("{label} rear"),
                    t,
                    deg(col("alpha_rear_rad")?),
                ));
            }
            TracePlot::RollPhase => layers.push(line(
                label.clone(),
                deg(col("phi_rad")?),
                deg(col("phi_rate_radps")?),
            )),
            TracePlot::Trajectory => layers.push(line(label.clone(), col("x_m")?, col("y_m")?)),
            TracePlot::Road => {
                layers.push(line(
                    format!("{label} zg1 (left)"),
                    t.clone(),
                    col("zg1_m")?,
                ));
                layers.push(line(format!("{label} zg3 (right)"), t, col("zg3_m")?));
            }
            TracePlot::Tyre4 => {
                layers.push(line(format!("{label} Fz4"), t.clone(), col("fz4_n")?));
                layers.push(line(format!("{label} Fy4"), t, col("fy4_n")?));
            }
        }
    }
    let (title, x, y) = match kind {
        TracePlot::Rcf1n => ("RCF1n time history", "t [s]", "RCF1n [-]"),
        TracePlot::Slip => ("slip angles", "t [s]", "alpha [deg]"),
        TracePlot::RollPhase => (
            "roll phase portrait",
            "roll angle [deg]",
            "roll rate [deg/s]",
        ),
        TracePlot::Trajectory => ("trajectory", "X [m]", "Y [m]"),
        TracePlot::Road => ("road heights", "t [s]", "zg [m]"),
        TracePlot::Tyre4 => ("tyre 4 (right rear) forces", "t [s]", "force [N]"),
    };
    Ok(Chart {
        title: format!("{title_prefix}{title}"),
        x_label: x.into(),
        y_label: y.into(),
        layers,
        equal_aspect: kind == TracePlot::Trajectory,
        colours,
        dashed,
        ..Chart::default()
    })
}

/// Writes `DIR/report.md` and `DIR/plots/*.svg`; returns the Markdown.
pub fn write_report(dir: &Path) -> Result<String, StudyError> {
    let f = Finished::load(dir)?;
    let layout = Layout::new(dir);
    let md = format!(
        "# rollsweep report\n\n{}{}",
        crate::fidelity::summary_section(&crate::fidelity::summary_lines(&f)),
        render(&f, &layout.plots_dir(), "plots/")?
    );
    atomic_write_bytes(&layout.report(), md.as_bytes())?;
    Ok(md)
}
