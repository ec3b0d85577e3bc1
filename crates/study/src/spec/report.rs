//! The study file's `[report]` table: what `rollsweep report` compares with the paper
//! (tables, sweeps, trace plots), checked when the study is read.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::StudyError;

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
    /// The baseline cell's metric the relative change is taken against (default: the
    /// same metric). Table 6's "peak 2" is relative to the no-road run's peak 1.
    #[serde(default)]
    pub rel_change_against: Option<String>,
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
    /// every table and sweep names a jobs.parquet metric. [`crate::plan::Plan::new`] runs it (and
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
            .map(|(i, t)| (format!("report.table[{i}].metric"), &t.metric))
            .chain(spec.table.iter().enumerate().filter_map(|(i, t)| {
                let m = t.rel_change_against.as_ref()?;
                Some((format!("report.table[{i}].rel_change_against"), m))
            }));
        let sweeps = spec
            .sweep
            .iter()
            .enumerate()
            .map(|(i, s)| (format!("report.sweep[{i}].metric"), &s.metric));
        for (key, m) in metrics.chain(sweeps) {
            if !super::is_job_metric(m) {
                return Err(StudyError::Invalid {
                    origin: origin.into(),
                    key,
                    value: m.clone(),
                    reason: format!(
                        "not a jobs.parquet metric; those are {}",
                        super::job_metric_names()
                    ),
                });
            }
        }
        Ok(spec)
    }
}
