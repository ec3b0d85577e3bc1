//! The study file (TOML), the one owner of its schema: a base scenario, axes, explicit
//! cells, replicates, baseline, and the optional `[risk]` ([`risk`]), `[rare]`
//! ([`rare`]), `[regress]` ([`regress`]), `[report]` ([`report`]), `[critical]`
//! ([`critical`]), `[paired]` ([`paired`]) and `[[uncertain]]`/`design`/`[sensitivity]`
//! ([`uncertain`]) tables. Everything here is checked when
//! the file is read, before anything runs.
//!
//! ```toml
//! name = "table6"                # required; names the output
//! seed = 20130501                # study seed: job seeds derive from it (crate::seed)
//! replicates = 2000              # road realisations per stochastic cell (ISO road)
//! baseline = "without road"      # a cell label, or { label = "..", "road.class" = "B" }
//! chunk_size = 1000              # jobs per chunk (= Parquet row group, resume unit)
//! max_jobs = 5000000             # refuse bigger grids
//! max_steps = 1e11               # refuse more integration steps (jobs x steps per job)
//! [keep]
//! traces = 1                     # full traces of the first k replicates of every cell
//! [base]                         # a scenario: case keys, [base.road], [base.vehicle] ...
//! tyre = "A"
//! [[cell]]                       # optional explicit cells (rows of a table)
//! label = "without road"
//! set = { road = { kind = "none" } }
//! [[axis]]                       # optional grid axes; cells x axes, last axis fastest
//! path = "speed_kmh"
//! values = [36.0, 54.0, 72.0]    # or a range { from = 36, to = 72, step = 18 } (spec::grid)
//! [[axis]]
//! zip = ["road.class", "road.coherence"]   # varied together: one row per point
//! values = [["B", "coh2"], ["C", "coh3"]]
//! # exclude = [{ "road.class" = "C", speed_kmh = 72 }]  (top level: cells dropped)
//! # [critical]  a critical-value search per job (critical::CriticalSpec)
//! # [paired]    every cell against a reference on the same roads (paired::PairedSpec)
//! [rare]                         # optional: P(metric > threshold) by subset simulation
//! metric = "max_abs_roll_deg"    # (replicates = samples_per_level; see rare::RareSpec)
//! threshold = 2.7
//! samples_per_level = 1700
//! ```
//!
//! Uncertain parameters ([`uncertain`]): `design = "random" | "lhs" | "sobol"` or
//! `[design] file = "points.csv"`, `[[uncertain]]` tables (`path`, `dist`, its
//! parameters, `unit`) and `[sensitivity]` (`method = "sobol" | "morris"`, `metrics`,
//! `bootstrap`, `levels`, `pool`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use rollsweep_model::figures::FIGURES;

use crate::StudyError;
use crate::scenario::Scenario;

pub mod critical;
pub mod grid;
pub mod paired;
pub mod rare;
pub mod regress;
pub mod report;
pub mod risk;
pub mod uncertain;

/// The jobs.parquet column of the handwheel amplitude \[deg\]: the one numeric per-job
/// column that is not a figure of the run's summary.
pub const AMPLITUDE_COLUMN: &str = "amplitude_deg";

/// Whether `name` is a numeric jobs.parquet column a study may name (in `[report]`,
/// `[regress]`): the handwheel amplitude or a figure of [`FIGURES`].
pub fn is_job_metric(name: &str) -> bool {
    name == AMPLITUDE_COLUMN || rollsweep_model::figures::is_figure(name)
}

/// Every numeric per-job column, in jobs.parquet order, for messages.
pub fn job_metric_names() -> String {
    std::iter::once(AMPLITUDE_COLUMN)
        .chain(FIGURES.iter().map(|f| f.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Default job limit.
pub const DEFAULT_MAX_JOBS: u64 = 5_000_000;
/// Largest `max_jobs` a study may set: 10^12 jobs is a year of a 32-core machine.
pub const MAX_JOBS_LIMIT: u64 = 1_000_000_000_000;
/// Default work budget in integration steps (jobs x steps per job): 10^11 is about a
/// day of one core (~10^6 steps/s), or ten million 10-s runs at the 12.5 ms step.
pub const DEFAULT_MAX_STEPS: f64 = 1e11;
/// Longest study name, in characters.
pub const MAX_NAME_CHARS: usize = 200;
/// Default chunk size.
pub const DEFAULT_CHUNK_SIZE: u64 = 1000;

/// What to keep besides the summaries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Keep {
    /// Write full traces for replicates 0..traces of every cell (traces/ folder).
    pub traces: u64,
}

/// One explicit cell: a label and path overrides of the base scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Row label (unique).
    pub label: String,
    /// Overrides: dotted path -> value (applied in key order, so `road` before `road.class`).
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

/// A grid axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Dotted path into the scenario: `tyre`, `road.class`, `road.coherence`,
    /// `road.phase_deg`, `speed_kmh`, `vehicle.cg_height_m`, ... (empty for a zipped axis).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub path: String,
    /// Paths varied together, one row of `values` per point ([`grid`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zip: Vec<String>,
    /// Values, in order (non-empty, no duplicates): a list, or a range
    /// `{ from, to, step }` expanded to its list when read ([`grid`]).
    #[serde(deserialize_with = "crate::spec::grid::deserialize_values")]
    pub values: Vec<toml::Value>,
}

/// The baseline cell for relative changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Baseline {
    /// Label of an explicit cell.
    Label(String),
    /// Path -> value selector (plus `label`) that must match exactly one cell.
    Select(BTreeMap<String, toml::Value>),
}

/// A parsed study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Study name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Study seed (0 .. 2^63-1).
    #[serde(default)]
    pub seed: u64,
    /// Realisations per stochastic cell (cells on a deterministic road run once).
    #[serde(default = "one")]
    pub replicates: u64,
    /// Baseline cell.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Baseline>,
    /// Jobs per chunk.
    #[serde(default = "default_chunk")]
    pub chunk_size: u64,
    /// Job limit.
    #[serde(default = "default_max_jobs")]
    pub max_jobs: u64,
    /// Work budget: total integration steps (jobs x steps per job) above which the
    /// planner refuses the study. Absent from the serialised study when at its default,
    /// so study ids do not change.
    #[serde(
        default = "default_max_steps",
        skip_serializing_if = "is_default_max_steps"
    )]
    pub max_steps: f64,
    /// Traces to keep.
    #[serde(default)]
    pub keep: Keep,
    /// Base scenario.
    #[serde(default)]
    pub base: Scenario,
    /// Explicit cells.
    #[serde(default, rename = "cell", skip_serializing_if = "Vec::is_empty")]
    pub cells: Vec<CellSpec>,
    /// Grid axes.
    #[serde(default, rename = "axis", skip_serializing_if = "Vec::is_empty")]
    pub axes: Vec<Axis>,
    /// Cells dropped from the grid: every cell whose parameters match all keys of one
    /// entry ([`grid`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exclude: Vec<toml::Table>,
    /// Report annotations (published values etc.), kept verbatim for `rollsweep report`.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub report: toml::Table,
    /// Tolerances and test settings of `rollsweep regress` ([`regress::RegressSpec`]).
    /// Absent from the serialised study when not given, so existing study ids do not change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regress: Option<regress::RegressSpec>,
    /// Risk figures and adaptive replicates ([`risk::RiskSpec`]). Absent from the
    /// serialised study when not given, so existing study ids do not change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub risk: Option<risk::RiskSpec>,
    /// Rare-event probabilities by subset simulation ([`rare::RareSpec`]). Absent from
    /// the serialised study when not given, so existing study ids do not change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rare: Option<rare::RareSpec>,
    /// Critical-value search per job ([`critical::CriticalSpec`]). Absent from the
    /// serialised study when not given, so existing study ids do not change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critical: Option<critical::CriticalSpec>,
    /// Paired comparisons on the same roads ([`paired::PairedSpec`]). Absent from the
    /// serialised study when not given, so existing study ids do not change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paired: Option<paired::PairedSpec>,
    /// Parameter distributions ([`uncertain::Uncertain`]); absent from the serialised
    /// study when empty, so existing study ids do not change.
    #[serde(default, rename = "uncertain", skip_serializing_if = "Vec::is_empty")]
    pub uncertain: Vec<uncertain::Uncertain>,
    /// How uncertain values are drawn (`"random"`, `"lhs"`, `"sobol"`) or an external
    /// design file ([`uncertain::DesignSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<uncertain::DesignSpec>,
    /// Global sensitivity analysis over the uncertain parameters and the road
    /// ([`uncertain::SensitivitySpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<uncertain::SensitivitySpec>,
}

fn one() -> u64 {
    1
}
fn default_chunk() -> u64 {
    DEFAULT_CHUNK_SIZE
}
fn default_max_jobs() -> u64 {
    DEFAULT_MAX_JOBS
}
fn default_max_steps() -> f64 {
    DEFAULT_MAX_STEPS
}
fn is_default_max_steps(v: &f64) -> bool {
    *v == DEFAULT_MAX_STEPS
}

impl StudyFile {
    /// Parses and checks the file's own constraints (cells are checked by the planner).
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, StudyError> {
        let study: Self = toml::from_str(text).map_err(|e| StudyError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        study.validate(origin)?;
        Ok(study)
    }

    /// Reads a file.
    pub fn read(path: &std::path::Path) -> Result<Self, StudyError> {
        let text = crate::input::read_text(path)?;
        Self::from_toml(&text, &path.display().to_string())
    }

    fn validate(&self, origin: &str) -> Result<(), StudyError> {
        let bad = |key: &str, value: String, reason: &str| StudyError::Invalid {
            origin: origin.into(),
            key: key.into(),
            value,
            reason: reason.into(),
        };
        if self.name.trim().is_empty() {
            return Err(bad("name", format!("{:?}", self.name), "must not be empty"));
        }
        // The name heads the report and titles its plots: one line of text. (File names
        // made from it are slugs, see rollsweep-analysis.)
        if let Some(c) = self.name.chars().find(|c| c.is_control()) {
            return Err(bad(
                "name",
                format!("{:?}", self.name),
                &format!("must be one line of text; it holds the control character {c:?}"),
            ));
        }
        if self.name.chars().count() > MAX_NAME_CHARS {
            return Err(bad(
                "name",
                format!("{:?}...", self.name.chars().take(40).collect::<String>()),
                &format!("must be at most {MAX_NAME_CHARS} characters"),
            ));
        }
        if self.seed > i64::MAX as u64 {
            return Err(bad("seed", self.seed.to_string(), "must be at most 2^63-1"));
        }
        if self.replicates == 0 {
            return Err(bad("replicates", "0".into(), "must be >= 1"));
        }
        if self.chunk_size == 0 || self.chunk_size > 1_000_000 {
            return Err(bad(
                "chunk_size",
                self.chunk_size.to_string(),
                "must be in 1..=1000000",
            ));
        }
        if self.max_jobs == 0 || self.max_jobs > MAX_JOBS_LIMIT {
            return Err(bad(
                "max_jobs",
                self.max_jobs.to_string(),
                &format!(
                    "must be in 1..={MAX_JOBS_LIMIT} (10^12 jobs is a year of a 32-core machine)"
                ),
            ));
        }
        if !(self.max_steps.is_finite() && self.max_steps >= 1.0) {
            return Err(bad(
                "max_steps",
                self.max_steps.to_string(),
                "must be a finite number >= 1",
            ));
        }
        if let Some(r) = &self.regress {
            r.validate(origin)?;
        }
        if let Some(r) = &self.risk {
            r.validate(origin)?;
        }
        if let Some(r) = &self.rare {
            r.validate(origin)?;
            self.validate_rare(r, origin)?;
        }
        if let Some(c) = &self.critical {
            let set: Vec<&str> = (self.cells.iter().flat_map(|c| c.set.keys()))
                .chain(self.axes.iter().map(|a| &a.path))
                .map(String::as_str)
                .collect();
            c.validate(origin, &set)?;
        }
        uncertain::validate(self, origin)?;
        let mut labels = std::collections::BTreeSet::new();
        for (i, c) in self.cells.iter().enumerate() {
            if c.label.chars().any(char::is_control) || c.label.trim().is_empty() {
                return Err(bad(
                    &format!("cell[{i}].label"),
                    format!("{:?}", c.label),
                    "must be one non-empty line of text",
                ));
            }
            if !labels.insert(c.label.as_str()) {
                return Err(bad(
                    &format!("cell[{i}].label"),
                    format!("{:?}", c.label),
                    "duplicate label",
                ));
            }
            for path in c.set.keys() {
                check_path(path)
                    .map_err(|r| bad(&format!("cell[{i}].set.{path}"), path.clone(), &r))?;
            }
        }
        for (i, a) in self.axes.iter().enumerate() {
            crate::spec::grid::check_axis(i, a).map_err(|(k, v, r)| bad(&k, v, &r))?;
            for path in crate::spec::grid::axis_paths(a) {
                let key = if a.zip.is_empty() { "path" } else { "zip" };
                check_path(path)
                    .map_err(|r| bad(&format!("axis[{i}].{key}"), path.to_string(), &r))?;
            }
            if a.values.is_empty() {
                return Err(bad(
                    &format!("axis[{i}].values"),
                    "[]".into(),
                    &format!("axis `{}` is empty", a.path),
                ));
            }
            let mut seen = std::collections::HashMap::with_capacity(a.values.len());
            for (j, v) in a.values.iter().enumerate() {
                if let Some(&first) = seen.get(&canonical(v)) {
                    return Err(bad(
                        &format!("axis[{i}].values[{j}]"),
                        v.to_string(),
                        &format!(
                            "duplicate value (the same as values[{first}] = {})",
                            a.values[first]
                        ),
                    ));
                }
                seen.insert(canonical(v), j);
            }
            let earlier: Vec<&str> = self.axes[..i]
                .iter()
                .flat_map(crate::spec::grid::axis_paths)
                .collect();
            if let Some(p) = crate::spec::grid::axis_paths(a)
                .iter()
                .find(|p| earlier.contains(p))
            {
                return Err(bad(
                    &format!("axis[{i}].path"),
                    p.to_string(),
                    "two axes over the same path",
                ));
            }
        }
        Ok(())
    }
}

impl StudyFile {
    /// What `[rare]` asks of the rest of the file: level 0 is the study's own crude
    /// Monte Carlo (`replicates = samples_per_level`), and no adaptive replicates.
    fn validate_rare(&self, r: &rare::RareSpec, origin: &str) -> Result<(), StudyError> {
        if self.replicates != r.samples_per_level as u64 {
            return Err(StudyError::Invalid {
                origin: origin.into(),
                key: "replicates".into(),
                value: self.replicates.to_string(),
                reason: format!(
                    "a [rare] study's level 0 is its crude Monte Carlo: set replicates = rare.samples_per_level = {}",
                    r.samples_per_level
                ),
            });
        }
        if let Some(a) = self.risk.as_ref().and_then(|k| k.adaptive.as_ref()) {
            return Err(StudyError::Invalid {
                origin: origin.into(),
                key: "risk.adaptive".into(),
                value: a.target.clone(),
                reason: "cannot be combined with [rare] (which fixes the replicates of level 0)"
                    .into(),
            });
        }
        // A subset simulation moves one cell's road; a job of its own vehicle (drawn
        // parameters) or a search over a parameter per job is not a limit state of
        // the road alone.
        let other = [
            ("uncertain", !self.uncertain.is_empty()),
            ("critical", self.critical.is_some()),
            ("design", self.design.is_some()),
        ];
        if let Some((key, _)) = other.iter().find(|(_, set)| *set) {
            return Err(StudyError::Invalid {
                origin: origin.into(),
                key: (*key).into(),
                value: "(given)".into(),
                reason: "cannot be combined with [rare]: subset simulation moves the road of one cell's scenario, not a job's own vehicle or a per-job search".into(),
            });
        }
        Ok(())
    }
}

/// Whether two values written in a study are the same value: integers and floats by
/// number (`54` and `54.0`), strings without regard to case (tyre `"A"` and `"a"` name
/// one preset, and no two names the model reads differ only in case), arrays and
/// tables element by element.
/// (The planner also refuses two cells whose scenarios come out equal, whatever was
/// written.)
pub fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    canonical(a) == canonical(b)
}

/// The text [`same_value`] compares: numbers by value (`54`, `54.0` and `5.4e1` alike,
/// `-0.0` as `0.0`), strings in lower case, tables by sorted key.
pub fn canonical(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::Integer(i) => format!("n{:?}", *i as f64 + 0.0),
        V::Float(x) => format!("n{:?}", *x + 0.0),
        V::String(s) => format!("s{}", s.to_lowercase()),
        V::Boolean(b) => format!("b{b}"),
        V::Datetime(d) => format!("d{d}"),
        V::Array(a) => format!(
            "[{}]",
            a.iter().map(canonical).collect::<Vec<_>>().join(",")
        ),
        V::Table(t) => {
            let mut parts: Vec<String> = t
                .iter()
                .map(|(k, v)| format!("{k:?}={}", canonical(v)))
                .collect();
            parts.sort();
            format!("{{{}}}", parts.join(","))
        }
    }
}

fn check_path(path: &str) -> Result<(), String> {
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err("not a dotted path".into());
    }
    if path == "seed" {
        return Err(
            "the road seed comes from the study seed and the replicate; it cannot be an axis"
                .into(),
        );
    }
    Ok(())
}
