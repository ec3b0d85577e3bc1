//! A finished study loaded for the analyses: its plan, its `[report]` table and the
//! job columns the report reads, with the cell groupings its tables and plots use.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use rollsweep_model::validity;
use rollsweep_study::plan::{Plan, display_value};
use rollsweep_study::spec::report::{ReportSpec, TableKind, TableSpec};
use rollsweep_study::stats::{Describe, describe};
use rollsweep_study::table::BatchExt;
use rollsweep_study::{FinishedStudy, Layout, StudyError};

/// A finished study, loaded for reporting.
#[derive(Debug)]
pub struct Finished {
    /// The output folder's files.
    pub layout: Layout,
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
    /// Per cell: why it is marked outside the model's range (cells.parquet
    /// `outside_range`), or None.
    pub outside: Vec<Option<Outside>>,
}

/// A cell with more than 5 % of its jobs outside the model's range.
#[derive(Debug, Clone, PartialEq)]
pub struct Outside {
    /// Share of its jobs outside the range.
    pub fraction: f64,
    /// Why, with counts (`contact_tension 40, diverged 2`).
    pub reasons: String,
}

/// A run whose slip angle passes this spun out \[deg\].
pub const SPIN_OUT_SLIP_DEG: f64 = 90.0;

/// The mark of a cell outside the model's range, in every table of the report.
pub const OUTSIDE_MARK: &str = " †";

impl Finished {
    /// Loads `dir` (a folder written by `rollsweep run` or `merge`).
    pub fn load(dir: &Path) -> Result<Self, StudyError> {
        let study = FinishedStudy::open(dir)?;
        let plan = study.lock.plan()?;
        let spec = plan.report.clone();
        let mut columns: BTreeMap<String, Vec<Option<f64>>> = BTreeMap::new();
        let (mut cell, mut replicate, mut ok) = (Vec::new(), Vec::new(), Vec::new());
        // A set: a metric named twice must be read once, or its column would run
        // ahead of the cell and replicate columns.
        let wanted: BTreeSet<String> = spec
            .table
            .iter()
            .map(|t| t.metric.clone())
            .chain(
                spec.table
                    .iter()
                    .filter_map(|t| t.rel_change_against.clone()),
            )
            .chain(spec.sweep.iter().map(|s| s.metric.clone()))
            .chain(
                [
                    "peak_rcf1n",
                    "peak_rcf3",
                    "max_abs_alpha_front_deg",
                    "max_abs_alpha_rear_deg",
                ]
                .map(String::from),
            )
            .chain(
                plan.study
                    .critical
                    .as_ref()
                    .map(|_| "critical_value".to_string()),
            )
            // Without a [report] table the report shows every per-cell figure.
            .chain(
                (spec == ReportSpec::default())
                    .then_some(rollsweep_model::CELL_FIGURES)
                    .into_iter()
                    .flatten()
                    .map(String::from),
            )
            .collect();
        for b in study.jobs()? {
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
        let mut outside = Vec::new();
        for b in study.cells()? {
            let (flag, fraction, reasons) = (
                b.bool_col("outside_range")?,
                b.f64_col("outside_fraction")?,
                b.str_col("outside_reasons")?,
            );
            outside.extend((0..b.num_rows()).map(|r| {
                (flag[r] == Some(true)).then(|| Outside {
                    fraction: fraction[r].unwrap_or(f64::NAN),
                    reasons: reasons[r].clone().unwrap_or_default(),
                })
            }));
        }
        outside.resize(plan.cells.len(), None);
        Ok(Self {
            layout: study.layout,
            plan,
            spec,
            columns,
            cell,
            replicate,
            ok,
            outside,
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

    /// Paired relative change [%] of `metric` in `cell` against the baseline's
    /// `against` (normally the same metric).
    pub fn rel_change(&self, metric: &str, against: &str, cell: usize) -> Option<Describe> {
        let b = self.plan.baseline?;
        let (v, base) = (self.values(metric, cell), self.values(against, b));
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

    /// A cell's name in the report: its label, with its axis values when cells of an
    /// axis grid share the label (each row and plot was `smooth`, the plots overwrote
    /// each other), else its key.
    /// [`OUTSIDE_MARK`] for a cell outside the model's range, else "".
    pub fn mark(&self, cell: usize) -> &'static str {
        if self.outside.get(cell).is_some_and(Option::is_some) {
            OUTSIDE_MARK
        } else {
            ""
        }
    }

    /// The report's paragraph on the cells outside the model's range ("" if none).
    pub fn outside_paragraph(&self) -> String {
        let marked: Vec<String> = self
            .outside
            .iter()
            .enumerate()
            .filter_map(|(c, o)| {
                let o = o.as_ref()?;
                Some(format!(
                    "- `{}`: {:.1} % of its jobs ({})",
                    self.row_label(c),
                    100.0 * o.fraction,
                    o.reasons
                ))
            })
            .collect();
        if marked.is_empty() {
            return String::new();
        }
        format!(
            "**Outside the model's range (†).** In {} of {} cells more than {} % of the jobs left an assumption of the model before any two-wheel lift-off (linear tyre spring pulling beyond {} % of a static load, roll past the small-angle equations' {} % accuracy, total vertical load off m g by a factor of {}; docs/model.md section 11) or diverged. Their figures describe the equations, not a vehicle: read their statistics as such. Probabilities count only the jobs inside the range; with a share f outside, the probability over all jobs lies between p (1 - f) and p (1 - f) + f.\n\n{}\n\n",
            marked.len(),
            self.plan.cells.len(),
            100.0 * rollsweep_study::reduce::OUTSIDE_LIMIT,
            100.0 * validity::TENSION_FRACTION,
            100.0 * validity::LINEARISATION_ERROR,
            validity::VERTICAL_LOAD_FACTOR,
            marked.join("\n")
        )
    }

    /// The report's paragraph naming the cells with runs that spun out (a slip angle
    /// past [`SPIN_OUT_SLIP_DEG`]), "" if none: the Magic Formula's pure lateral slip
    /// and the small-angle kinematics mean nothing there.
    pub fn spin_paragraph(&self) -> String {
        let (front, rear) = (
            &self.columns["max_abs_alpha_front_deg"],
            &self.columns["max_abs_alpha_rear_deg"],
        );
        let mut per_cell = vec![0usize; self.plan.cells.len()];
        for i in 0..self.cell.len() {
            let spun = [front[i], rear[i]]
                .iter()
                .any(|a| a.is_some_and(|a| a > SPIN_OUT_SLIP_DEG));
            if self.ok[i] && spun {
                per_cell[self.cell[i]] += 1;
            }
        }
        let named: Vec<String> = per_cell
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0)
            .map(|(c, n)| {
                format!(
                    "`{}` ({n} of {})",
                    self.row_label(c),
                    self.plan.cells[c].jobs
                )
            })
            .collect();
        if named.is_empty() {
            return String::new();
        }
        format!(
            "**Spin-outs.** Runs whose front or rear slip angle passed {SPIN_OUT_SLIP_DEG} deg spun out: the vehicle turned broadside, beyond any tyre data or the model's small-angle kinematics, and their peaks say nothing about rollover. Cells with such runs: {}.\n\n",
            named.join(", ")
        )
    }

    pub(crate) fn row_label(&self, cell: usize) -> String {
        let c = &self.plan.cells[cell];
        let Some(label) = &c.label else {
            return c.key.clone();
        };
        let shared = self
            .plan
            .cells
            .iter()
            .filter(|o| o.label.as_ref() == Some(label))
            .count()
            > 1;
        if !shared {
            return label.clone();
        }
        let axes: Vec<String> = self
            .plan
            .study
            .axes
            .iter()
            .filter_map(|a| {
                let p = self.plan.param_paths.iter().position(|p| *p == a.path)?;
                Some(format!("{} = {}", a.path, display_value(&c.params[p])))
            })
            .collect();
        format!("{label}, {}", axes.join(", "))
    }

    pub(crate) fn published(&self, map: &BTreeMap<String, f64>, cell: usize) -> Option<f64> {
        let c = &self.plan.cells[cell];
        c.label
            .as_ref()
            .and_then(|l| map.get(l))
            .or_else(|| map.get(&c.key))
            .copied()
    }
}

/// Categories of one parameter in first-appearance (axis) order, and each cell's index.
pub(crate) fn categories(f: &Finished, path: Option<usize>) -> (Vec<String>, Vec<usize>) {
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

/// The panel a cell belongs to: its label and every parameter not in `skip`.
pub(crate) fn panel_key(f: &Finished, c: usize, skip: &[Option<usize>]) -> String {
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

/// The cells grouped by [`panel_key`], panels in first-appearance order.
pub(crate) fn group(f: &Finished, skip: &[Option<usize>]) -> Vec<(String, Vec<usize>)> {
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
