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
//! Every number is computed from `jobs.parquet` with the functions of [`crate::stats`],
//! the same ones that fill `cells.parquet`.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::StudyError;
use crate::plan::{Plan, display_value};
use crate::run::read_lock;
use crate::stats::{Describe, describe, percentile_of};
use crate::svg::{Chart, HeatMap, Layer, histogram};
use crate::table::{BatchExt, read_parquet};

/// How a table row's figure is formed from the metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TableKind {
    /// The metric itself.
    #[default]
    Value,
    /// 100 x metric / baseline metric, paired by replicate [%] (Table 8).
    RatioToBaselinePct,
}

/// One compared table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// jobs.parquet column.
    pub metric: String,
    /// Caption.
    #[serde(default)]
    pub caption: String,
    /// Figure formed from the metric.
    #[serde(default)]
    pub kind: TableKind,
    /// Published values by cell label or key.
    #[serde(default)]
    pub published: BTreeMap<String, f64>,
    /// Published relative changes [%] by cell label or key.
    #[serde(default)]
    pub published_rel_change_pct: BTreeMap<String, f64>,
}

/// A metric against one parameter, min/mean/max over another.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// jobs.parquet column.
    pub metric: String,
    /// Parameter path on the x axis.
    pub x: String,
    /// Parameter path reduced over.
    #[serde(default)]
    pub over: Option<String>,
}

/// Trace plots (the paper's figures).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TracePlot {
    /// RCF1n time history (Figures 13, 16, 24, 25).
    Rcf1n,
    /// Front and rear slip angles (Figures 8, 11).
    Slip,
    /// Roll rate against roll angle (Figures 9, 12).
    RollPhase,
    /// Ground trajectory (Figures 10, 14).
    Trajectory,
    /// Road heights zg1, zg3 (Figures 20-23).
    Road,
    /// Tyre 4 load and lateral force (Figure 26).
    Tyre4,
}

impl TracePlot {
    /// All plots.
    pub const ALL: [TracePlot; 6] = [
        Self::Rcf1n,
        Self::Slip,
        Self::RollPhase,
        Self::Trajectory,
        Self::Road,
        Self::Tyre4,
    ];

    /// File-name stem.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rcf1n => "rcf1n",
            Self::Slip => "slip",
            Self::RollPhase => "roll_phase",
            Self::Trajectory => "trajectory",
            Self::Road => "road",
            Self::Tyre4 => "tyre4",
        }
    }

    /// Parses a name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// The `[report]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    /// Section title.
    pub title: String,
    /// Known reasons for disagreement, one sentence each with the evidence.
    pub notes: Vec<String>,
    /// Trace plots to draw from kept traces.
    pub plots: Vec<TracePlot>,
    /// Tables.
    pub table: Vec<TableSpec>,
    /// Sweeps.
    pub sweep: Vec<SweepSpec>,
}

impl ReportSpec {
    /// Reads and checks a study's `[report]` table: its keys and plot names, and that
    /// every table and sweep names a jobs.parquet metric. [`Plan::new`] runs it (and
    /// checks the sweep axes), so that `plan` and `run` refuse a report that `report`
    /// would refuse later.
    pub fn parse(table: &toml::Table, origin: &str) -> Result<Self, StudyError> {
        let spec: ReportSpec =
            crate::scenario::from_value(toml::Value::Table(table.clone()), "report").map_err(
                |message| StudyError::Parse {
                    origin: origin.into(),
                    message,
                },
            )?;
        let metrics = spec
            .table
            .iter()
            .enumerate()
            .map(|(i, t)| (format!("report.table[{i}].metric"), &t.metric));
        let sweeps = spec
            .sweep
            .iter()
            .enumerate()
            .map(|(i, s)| (format!("report.sweep[{i}].metric"), &s.metric));
        for (key, m) in metrics.chain(sweeps) {
            if !crate::jobs::is_job_metric(m) {
                return Err(StudyError::Invalid {
                    origin: origin.into(),
                    key,
                    value: m.clone(),
                    reason: format!(
                        "not a jobs.parquet metric; those are amplitude_deg, {}",
                        crate::jobs::metrics()
                            .iter()
                            .map(|m| m.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
        }
        Ok(spec)
    }
}

/// A finished study, loaded for reporting.
#[derive(Debug)]
pub struct Finished {
    /// Output folder.
    pub dir: PathBuf,
    /// The plan (rebuilt from the lock file).
    pub plan: Plan,
    /// Report spec.
    pub spec: ReportSpec,
    /// Per cell, per replicate: status ok and the metric columns, by column name.
    pub columns: BTreeMap<String, Vec<Option<f64>>>,
    /// Cell of each job row.
    pub cell: Vec<usize>,
    /// Replicate of each job row.
    pub replicate: Vec<u64>,
    /// Whether each job row is ok.
    pub ok: Vec<bool>,
}

impl Finished {
    /// Loads `dir` (a folder written by `rollsweep run` or `merge`).
    pub fn load(dir: &Path) -> Result<Self, StudyError> {
        let not_study = |reason: &str| StudyError::Invalid {
            origin: dir.display().to_string(),
            key: "DIR".into(),
            value: dir.display().to_string(),
            reason: reason.into(),
        };
        let lock = read_lock(dir)?
            .ok_or_else(|| not_study("has no study.lock.json: not a rollsweep output folder"))?;
        if !dir.join("jobs.parquet").exists() {
            return Err(not_study(
                "has no jobs.parquet: the study has not finished (or is a shard; merge first)",
            ));
        }
        let study = crate::StudyFile::from_toml(&lock.study_toml, &lock.origin)?;
        let plan = Plan::new(study, &lock.origin, None)?;
        let spec = plan.report.clone();
        let mut columns: BTreeMap<String, Vec<Option<f64>>> = BTreeMap::new();
        let (mut cell, mut replicate, mut ok) = (Vec::new(), Vec::new(), Vec::new());
        // A set: a metric named twice must be read once, or its column would run
        // ahead of the cell and replicate columns.
        let wanted: std::collections::BTreeSet<String> = spec
            .table
            .iter()
            .map(|t| t.metric.clone())
            .chain(spec.sweep.iter().map(|s| s.metric.clone()))
            .chain(["peak_rcf1n".to_string(), "peak_rcf3".to_string()])
            .collect();
        for b in read_parquet(&dir.join("jobs.parquet"))? {
            cell.extend(b.u64_col("cell")?.into_iter().map(|c| c as usize));
            replicate.extend(b.u64_col("replicate")?);
            ok.extend(
                b.str_col("status")?
                    .into_iter()
                    .map(|s| matches!(s.as_deref(), Some("ok" | "stopped_at_lift_off"))),
            );
            for m in &wanted {
                columns.entry(m.clone()).or_default().extend(b.f64_col(m)?);
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            plan,
            spec,
            columns,
            cell,
            replicate,
            ok,
        })
    }

    /// Values of `metric` in `cell` by replicate (None where not ok).
    pub fn values(&self, metric: &str, cell: usize) -> Vec<Option<f64>> {
        let col = &self.columns[metric];
        let mut out = vec![None; self.plan.cells[cell].jobs as usize];
        for i in 0..self.cell.len() {
            if self.cell[i] == cell {
                out[self.replicate[i] as usize] = if self.ok[i] { col[i] } else { None };
            }
        }
        out
    }

    /// The figure of a table row by replicate: the metric, or 100 x metric / baseline.
    pub fn figure(&self, t: &TableSpec, cell: usize) -> Vec<f64> {
        let v = self.values(&t.metric, cell);
        match t.kind {
            TableKind::Value => v.into_iter().flatten().collect(),
            TableKind::RatioToBaselinePct => {
                let Some(b) = self.plan.baseline else {
                    return Vec::new();
                };
                let base = self.values(&t.metric, b);
                v.iter()
                    .enumerate()
                    .filter_map(|(r, x)| match (x, base[r % base.len().max(1)]) {
                        (Some(x), Some(y)) if y != 0.0 => Some(100.0 * x / y),
                        _ => None,
                    })
                    .collect()
            }
        }
    }

    /// Paired relative change [%] of `metric` in `cell` against the baseline.
    pub fn rel_change(&self, metric: &str, cell: usize) -> Option<Describe> {
        let b = self.plan.baseline?;
        let (v, base) = (self.values(metric, cell), self.values(metric, b));
        let d: Vec<f64> = v
            .iter()
            .enumerate()
            .filter_map(|(r, x)| match (x, base[r % base.len().max(1)]) {
                (Some(x), Some(y)) if y != 0.0 => Some(100.0 * (x / y - 1.0)),
                _ => None,
            })
            .collect();
        Some(describe(&d))
    }

    fn row_label(&self, cell: usize) -> String {
        let c = &self.plan.cells[cell];
        c.label.clone().unwrap_or_else(|| c.key.clone())
    }

    fn published(&self, map: &BTreeMap<String, f64>, cell: usize) -> Option<f64> {
        let c = &self.plan.cells[cell];
        c.label
            .as_ref()
            .and_then(|l| map.get(l))
            .or_else(|| map.get(&c.key))
            .copied()
    }
}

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
    /// Plain verdict.
    pub verdict: String,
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
            let verdict = verdict(paper, deterministic, &stats, paper_percentile);
            Row {
                row: f.row_label(c),
                paper,
                deterministic,
                stats,
                paper_percentile,
                rel_change: if t.kind == TableKind::Value {
                    f.rel_change(&t.metric, c)
                } else {
                    None
                },
                paper_rel_change: f.published(&t.published_rel_change_pct, c),
                verdict,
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

fn f4(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.4}"))
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect::<String>()
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// Writes the plots of `f` into `plots_dir` and returns the report's Markdown (plot
/// links relative to `link_prefix`).
pub fn render(f: &Finished, plots_dir: &Path, link_prefix: &str) -> Result<String, StudyError> {
    std::fs::create_dir_all(plots_dir)
        .map_err(|e| StudyError::Output(format!("{}: {e}", plots_dir.display())))?;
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
    let write_svg = |file: &str, chart: &Chart| -> Result<String, StudyError> {
        let path = plots_dir.join(file);
        std::fs::write(&path, chart.render())
            .map_err(|e| StudyError::Output(format!("{}: {e}", path.display())))?;
        Ok(format!("{link_prefix}{file}"))
    };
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
            "| row | paper | engine (deterministic) | mean | p05 | p50 | p95 | 95 % CI of mean | paper percentile | rel. change % (paired, 95 % CI) | paper rel. change % | verdict |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &rows {
            let s = &r.stats;
            let stoch = r.deterministic.is_none();
            let ci = match (s.ci95_lo, s.ci95_hi) {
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
            let dist = |x: Option<f64>| if stoch { f4(x) } else { "-".into() };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {ci} | {} | {rel} | {} | {} |",
                r.row,
                f4(r.paper),
                f4(r.deterministic),
                dist(s.mean),
                dist(s.p05),
                dist(s.p50),
                dist(s.p95),
                r.paper_percentile.map_or("-".into(), |p| format!("{p:.1}")),
                r.paper_rel_change
                    .map_or("-".into(), |p| format!("{p:+.2}")),
                r.verdict
            );
        }
        md.push('\n');
        for (c, r) in rows.iter().enumerate() {
            if r.deterministic.is_some() || r.stats.n == 0 {
                continue;
            }
            let v = f.figure(t, c);
            let (edges, counts) = histogram(&v, 30);
            let mut layers = vec![Layer::Histogram {
                name: format!("{} realisations", v.len()),
                edges,
                counts,
            }];
            if let Some(p) = r.paper {
                layers.push(Layer::VLine {
                    name: format!("paper {p}"),
                    x: p,
                });
            }
            let chart = Chart {
                title: format!("{name}: {} — {}", r.row, t.metric),
                x_label: unit.clone(),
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
        md.push('\n');
    }
    for s in &f.spec.sweep {
        let link = write_svg(
            &format!("{name}-sweep-{}-{}.svg", slug(&s.metric), slug(&s.x)),
            &sweep_chart(f, s)?,
        )?;
        let _ = writeln!(md, "![{} against {}]({link})\n", s.metric, s.x);
    }
    if f.plan.study.risk.is_some() {
        md.push_str(&risk_section(f, plots_dir, link_prefix)?);
    }
    let traces = kept_traces(f);
    for p in &f.spec.plots {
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

fn sweep_chart(f: &Finished, s: &SweepSpec) -> Result<Chart, StudyError> {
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
    let xs: Vec<f64> = by_x.values().map(|v| v.0).collect();
    let stat = |g: fn(&Describe) -> Option<f64>| {
        by_x.values()
            .map(|v| g(&describe(&v.1)).unwrap_or(f64::NAN))
            .collect::<Vec<f64>>()
    };
    let over = s.over.clone().unwrap_or_else(|| "replicates".into());
    Ok(Chart {
        title: format!("{}: {} against {}", f.plan.study.name, s.metric, s.x),
        x_label: s.x.clone(),
        y_label: s.metric.clone(),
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
        .map(|c| {
            (
                f.row_label(c),
                f.dir.join("traces").join(crate::jobs::trace_name(c, 0)),
            )
        })
        .filter(|(_, p)| p.exists())
        .collect()
}

/// One of the paper's figures from one or more trace files, overlaid.
pub fn trace_chart(
    kind: TracePlot,
    traces: &[(String, PathBuf)],
    title_prefix: &str,
) -> Result<Chart, StudyError> {
    let mut layers = Vec::new();
    for (label, path) in traces {
        let b = read_parquet(path)?;
        let col = |n: &str| -> Result<Vec<f64>, StudyError> {
            Ok(b.iter()
                .map(|x| x.f64_col(n))
                .collect::<Result<Vec<_>, _>>()?
                .into_iter()
                .flatten()
                .map(|v| v.unwrap_or(f64::NAN))
                .collect())
        };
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
        ..Chart::default()
    })
}

/// Writes `DIR/report.md` and `DIR/plots/*.svg`; returns the Markdown.
pub fn write_report(dir: &Path) -> Result<String, StudyError> {
    let f = Finished::load(dir)?;
    let md = format!(
        "# rollsweep report\n\n{}",
        render(&f, &dir.join("plots"), "plots/")?
    );
    crate::table::atomic_write_bytes(&dir.join("report.md"), md.as_bytes())?;
    Ok(md)
}

/// Display helper for parameter values in tests and tables.
pub fn param_text(v: &toml::Value) -> String {
    display_value(v)
}

/// One probability of the risk section: its name and `cells.parquet` column stem.
#[derive(Debug, Clone, PartialEq)]
pub struct RiskColumn {
    /// Reader-facing name, e.g. `peak_rcf1n > 0.9`.
    pub name: String,
    /// Column stem (with `_ci95_lo`, `_ci95_hi`).
    pub column: String,
}

/// The probabilities a risk study reports: two-wheel lift, then each threshold.
pub fn risk_columns(risk: &crate::risk::RiskSpec) -> Vec<RiskColumn> {
    let mut v = vec![RiskColumn {
        name: "two-wheel lift".into(),
        column: "p_two_wheel_lift".into(),
    }];
    for &t in &risk.thresholds {
        v.push(RiskColumn {
            name: format!("{} > {t}", risk.metric),
            column: crate::risk::probability_column(&risk.metric, t),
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

fn pct(x: Option<f64>) -> String {
    match x {
        Some(v) if v == 0.0 || v == 1.0 => format!("{:.0}", 100.0 * v),
        Some(v) if v < 0.1 => format!("{:.2}", 100.0 * v),
        Some(v) => format!("{:.1}", 100.0 * v),
        None => "-".into(),
    }
}

/// Categories of one parameter in first-appearance (axis) order, and each cell's index.
fn categories(f: &Finished, path: Option<usize>) -> (Vec<String>, Vec<usize>) {
    let mut names: Vec<String> = Vec::new();
    let mut of = Vec::with_capacity(f.plan.cells.len());
    for c in &f.plan.cells {
        let v = path
            .map(|p| display_value(&c.params[p]))
            .unwrap_or_default();
        let i = names.iter().position(|n| *n == v).unwrap_or_else(|| {
            names.push(v);
            names.len() - 1
        });
        of.push(i);
    }
    (names, of)
}

fn panel_key(f: &Finished, c: usize, skip: &[Option<usize>]) -> String {
    let cell = &f.plan.cells[c];
    let mut parts: Vec<String> = cell.label.iter().cloned().collect();
    for (p, path) in f.plan.param_paths.iter().enumerate() {
        if !skip.contains(&Some(p)) {
            parts.push(format!("{path} = {}", display_value(&cell.params[p])));
        }
    }
    if parts.is_empty() {
        "all cells".into()
    } else {
        parts.join(", ")
    }
}

fn group(f: &Finished, skip: &[Option<usize>]) -> Vec<(String, Vec<usize>)> {
    let mut out: Vec<(String, Vec<usize>)> = Vec::new();
    for c in 0..f.plan.cells.len() {
        let k = panel_key(f, c, skip);
        match out.iter_mut().find(|(n, _)| *n == k) {
            Some((_, v)) => v.push(c),
            None => out.push((k, vec![c])),
        }
    }
    out
}

/// The risk section of the report (studies with `[risk]`): probabilities with Wilson
/// intervals per cell, as tables grouped by the parameters other than road class and
/// coherence, as curves against road class (one per coherence, with interval bands), as
/// heat maps over class x speed, and where each probability first passes 1 %, 10 % and
/// 50 %. The figures are read from `cells.parquet`, so the report and the table agree.
fn risk_section(f: &Finished, plots_dir: &Path, link_prefix: &str) -> Result<String, StudyError> {
    let Some(risk) = &f.plan.study.risk else {
        return Ok(String::new());
    };
    let write_svg = |file: &str, svg: String| -> Result<String, StudyError> {
        let path = plots_dir.join(file);
        std::fs::write(&path, svg)
            .map_err(|e| StudyError::Output(format!("{}: {e}", path.display())))?;
        Ok(format!("{link_prefix}{file}"))
    };
    let name = &f.plan.study.name;
    let probs = risk_columns(risk);
    let mut col: BTreeMap<String, Vec<Option<f64>>> = BTreeMap::new();
    let mut n_jobs: Vec<u64> = Vec::new();
    let mut n_ok: Vec<u64> = Vec::new();
    let mut hit: Vec<Option<bool>> = Vec::new();
    let metric_cols: Vec<String> = ["_p50", "_p95", "_p99"]
        .iter()
        .map(|q| format!("{}{q}", risk.metric))
        .collect();
    let adaptive = f.plan.adaptive();
    for b in read_parquet(&f.dir.join("cells.parquet"))? {
        n_jobs.extend(b.u64_col("n_jobs")?);
        n_ok.extend(b.u64_col("n_ok")?);
        if adaptive.is_some() {
            hit.extend(b.bool_col("hit_budget")?);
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
        "Probabilities per cell over its road realisations, in %, with the 95 % Wilson score interval in brackets (it stays meaningful at 0 of n and n of n: for 0 of n the upper end is z^2 / (n + z^2) = 3.84 / (n + 3.84)). Events: two-wheel lift, and `{}` strictly above each threshold; jobs that failed or diverged do not count. Quantiles are type 7 over the realisations. Common random numbers: replicate r sees the same road seed in every cell.\n",
        risk.metric
    );
    let not_ok: Vec<(u64, usize)> = (0..n_jobs.len())
        .map(|c| (n_jobs[c] - n_ok.get(c).copied().unwrap_or(0), c))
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
            "{} job(s) in {} cell(s) failed or diverged and are left out of n (see `status`, `reason` in jobs.parquet); most in {}.\n",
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
            "Adaptive replicates: each stochastic cell ran {} realisations, then batches of {} until the Wilson half-width of `{}` was below {} or {} realisations (the budget) were reached; `n` below is the count used.\n",
            f.plan.study.replicates, a.batch, a.target, a.half_width, a.max_replicates
        );
        if hits.is_empty() {
            let _ = writeln!(md, "No cell hit the budget.\n");
        } else {
            let _ = writeln!(
                md,
                "{} cell(s) hit the budget of {} realisations without reaching the half-width:\n",
                hits.len(),
                a.max_replicates
            );
            for c in hits {
                let _ = writeln!(
                    md,
                    "- `{}` (half-width {} %)",
                    f.plan.cells[c].key,
                    pct(get("target_half_width", c))
                );
            }
            md.push('\n');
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
                n_ok.get(c).copied().unwrap_or(0),
            );
            let n_text = if nj == no {
                nj.to_string()
            } else {
                format!("{no} of {nj}")
            };
            let mut row = format!(
                "| {} | {} | {n_text}{} |",
                x_names[x_of[c]],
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
            let link = write_svg(
                &format!("{name}-risk-{}-{}.svg", slug(&p.column), slug(&panel)),
                chart.render(),
            )?;
            links.push(format!("![P({}), {panel}]({link})", p.name));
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
                for &c in cells {
                    values[x_of[c]][v_of[c]] = get(&p.column, c);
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
                };
                let link = write_svg(
                    &format!("{name}-heat-{}-{}.svg", slug(&p.column), slug(panel)),
                    h.render(),
                )?;
                links.push(format!("![P({}), {panel}]({link})", p.name));
            }
            let _ = writeln!(md, "{}\n", links.join(" "));
        }
    }
    Ok(md)
}
