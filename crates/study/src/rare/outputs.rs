//! The outputs of a `[rare]` study: six columns of cells.parquet and levels.parquet.
//!
//! cells.parquet, per cell: `rare_p` (the estimate of P(metric > threshold)),
//! `rare_p_lo`, `rare_p_hi` (95 %, lognormal with the CoV), `rare_cov`, `rare_levels`,
//! `rare_runs` (metric evaluations, level 0's `N` included). A deterministic cell (no
//! road randomness: periodic or no road) has no probability to estimate: its columns are
//! null, and its one job is in jobs.parquet as in every study.
//!
//! levels.parquet, one row per level of every stochastic cell: `cell`, `cell_key`,
//! `level` (0 = direct Monte Carlo), `threshold` (the intermediate `b_{j+1}`, or the
//! target at the last level), `conditional_probability`, `probability`
//! (`P(metric > threshold)`, the exceedance curve), `probability_cov`, `acceptance_rate`
//! (null at level 0), `runs`, `gamma` (the chains' correlation factor).

use std::path::PathBuf;

use super::runner::read_cell;
use super::subset::SubsetResult;
use crate::StudyError;
use crate::plan::Plan;
use crate::store::Layout;
use crate::table::{Table, Values};

/// File name of the levels table.
pub const LEVELS: &str = "levels.parquet";

/// The per-cell results of a `[rare]` study (`None` for a deterministic cell).
#[derive(Debug)]
pub struct RareOutputs {
    cells: Vec<Option<SubsetResult>>,
}

impl RareOutputs {
    /// Reads the cells' results from `chunks/`; `None` for a study without `[rare]`.
    pub fn read(plan: &Plan, layout: &Layout) -> Result<Option<Self>, StudyError> {
        if plan.study.rare.is_none() {
            return Ok(None);
        }
        let mut cells = Vec::with_capacity(plan.cells.len());
        for (c, cell) in plan.cells.iter().enumerate() {
            if !cell.stochastic {
                cells.push(None);
                continue;
            }
            let r = read_cell(plan, layout, c).ok_or_else(|| {
                StudyError::corrupt(
                    super::runner::cell_file(layout, c),
                    "missing or not of this study: the cell's subset simulation did not finish",
                )
            })?;
            cells.push(Some(r));
        }
        Ok(Some(Self { cells }))
    }

    /// Appends the six `rare_*` columns to cells.parquet's table.
    pub fn push_cell_columns(&self, t: &mut Table) {
        let col = |f: &dyn Fn(&SubsetResult) -> Option<f64>| {
            Values::F64(self.cells.iter().map(|r| r.as_ref().and_then(f)).collect())
        };
        t.push("rare_p", col(&|r| Some(r.p)));
        t.push("rare_p_lo", col(&|r| Some(r.p_lo)));
        t.push("rare_p_hi", col(&|r| Some(r.p_hi)));
        t.push("rare_cov", col(&|r| r.cov));
        let count = |f: &dyn Fn(&SubsetResult) -> usize| {
            Values::U64(
                self.cells
                    .iter()
                    .map(|r| r.as_ref().map(|r| f(r) as u64))
                    .collect(),
            )
        };
        t.push("rare_levels", count(&|r| r.levels.len()));
        t.push("rare_runs", count(&|r| r.runs));
    }

    /// Rows of levels.parquet.
    pub fn level_rows(&self) -> u64 {
        self.cells
            .iter()
            .flatten()
            .map(|r| r.levels.len() as u64)
            .sum()
    }

    /// Writes levels.parquet into the study folder; returns its path.
    pub fn write_levels(&self, plan: &Plan, layout: &Layout) -> Result<PathBuf, StudyError> {
        let rows: Vec<(usize, usize, &super::subset::Level)> = self
            .cells
            .iter()
            .enumerate()
            .filter_map(|(c, r)| r.as_ref().map(|r| (c, r)))
            .flat_map(|(c, r)| r.levels.iter().enumerate().map(move |(j, l)| (c, j, l)))
            .collect();
        let mut t = Table::default();
        t.push(
            "cell",
            Values::U64(rows.iter().map(|r| Some(r.0 as u64)).collect()),
        );
        t.push(
            "cell_key",
            Values::Str(
                rows.iter()
                    .map(|r| Some(plan.cells[r.0].key.clone()))
                    .collect(),
            ),
        );
        t.push(
            "level",
            Values::U64(rows.iter().map(|r| Some(r.1 as u64)).collect()),
        );
        let f64s = |f: &dyn Fn(&super::subset::Level) -> Option<f64>| {
            Values::F64(rows.iter().map(|r| f(r.2)).collect())
        };
        t.push("threshold", f64s(&|l| Some(l.threshold)));
        t.push(
            "conditional_probability",
            f64s(&|l| Some(l.conditional_probability)),
        );
        t.push("probability", f64s(&|l| Some(l.probability)));
        t.push("probability_cov", f64s(&|l| l.probability_cov));
        t.push("acceptance_rate", f64s(&|l| l.acceptance_rate));
        t.push(
            "runs",
            Values::U64(rows.iter().map(|r| Some(r.2.runs as u64)).collect()),
        );
        t.push("gamma", f64s(&|l| Some(l.gamma)));
        let path = layout.dir().join(LEVELS);
        t.write_parquet(&path)?;
        Ok(path)
    }
}
