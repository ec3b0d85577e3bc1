//! Regression check: a finished study compared with a baseline, cell by cell and metric
//! by metric (what `rollsweep regress` and the nightly sweep run).
//!
//! Both sides are [`Results`]: read from a finished output folder (`study.json`,
//! `study.lock.json`, `jobs.parquet`, `cells.parquet`) or from a committed summary file
//! (TOML, below). Cells are matched by cell key; jobs by cell key + replicate + road
//! seed (deterministic cells by cell key alone: their seed drives nothing).
//!
//! Three checks, each per cell and metric:
//!
//! 1. **Per job.** Jobs present on both sides must agree: same status, same two-wheel
//!    lift-off flag, and every figure within `abs + rel * |baseline|` (or bit for bit with
//!    `exact`). Missing values (failed jobs) must be missing on both sides.
//! 2. **Cell statistics** (stochastic cells whose jobs all pair up): mean, std, min,
//!    p05, p50, p95, max of `cells.parquet` within `abs + rel * scale`, where scale is the
//!    metric's magnitude in the cell, `max(|stat|, |min|, |max|)` of the baseline (so a
//!    std near zero is not held to a relative tolerance of itself); `n_ok` and
//!    `n_two_wheel_lift` equal.
//! 3. **Distribution** (stochastic cells whose jobs do *not* all pair up: another study
//!    seed or another replicate count): a two-sample Kolmogorov-Smirnov test per cell
//!    and main metric ([`RegressSpec::ks_metrics`]) on the ok jobs' values, with exact
//!    p-values (the permutation distribution given the pooled sample, ties included,
//!    for n*m <= [`crate::ks::KS_EXACT_LIMIT`]; else the asymptotic Kolmogorov law), and the
//!    Holm-Bonferroni step-down procedure over all tests of the comparison: the chance
//!    of flagging any cell when no distribution changed (family-wise false-alarm rate)
//!    is at most `alpha` (default 0.01), whatever the dependence between metrics. With
//!    discrete data the exact test is conservative, so the realised rate is below alpha.
//!    A stochastic cell where jobs fail or diverge and the baseline had none is flagged.
//!
//! The committed summary (`rollsweep regress DIR --write-baseline FILE`) is TOML: one
//! line per job (figures in the order of `metrics`, shortest round-trip decimals, `nan`
//! for a missing value), one line per metric of each stochastic cell's statistics, then
//! the resolved study. TOML because its parser rounds decimals correctly, so `exact`
//! works against the file as against a folder; a changed figure changes one line.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use rollsweep_model::figures::CELL_FIGURES;
use rollsweep_study::spec::regress::{
    DEFAULT_ABS_TOL, DEFAULT_ALPHA, DEFAULT_KS_METRICS, DEFAULT_REL_TOL, RegressSpec, check_alpha,
    check_metric, check_tol, key_metrics,
};
use rollsweep_study::stats::mean;
use rollsweep_study::table::BatchExt;
use rollsweep_study::{FinishedStudy, StudyError};

use crate::ks::{Ks, holm, ks_two_sample};

/// Format tag of the committed summary file.
pub const FORMAT: &str = "rollsweep-regress-baseline/1";
/// Statistics of a stochastic cell kept per metric (columns `{metric}_{stat}` of
/// `cells.parquet`).
pub const STATS: [&str; 7] = ["mean", "std", "min", "p05", "p50", "p95", "max"];
// ---------------------------------------------------------------------------------
// Tolerances
// ---------------------------------------------------------------------------------

/// An absolute and a relative tolerance: `|new - baseline| <= abs + rel * scale`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tol {
    /// Absolute part [unit of the metric].
    pub abs: f64,
    /// Relative part [-].
    pub rel: f64,
}

impl Tol {
    /// The allowed difference at `scale`.
    pub fn width(&self, scale: f64) -> f64 {
        self.abs + self.rel * scale.abs()
    }
}

/// Tolerances given on the command line.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--abs-tol`.
    pub abs_tol: Option<f64>,
    /// `--rel-tol`.
    pub rel_tol: Option<f64>,
    /// `--tol METRIC=ABS,REL`, parsed with [`parse_tol`].
    pub tol: Vec<(String, Tol)>,
    /// `--alpha`.
    pub alpha: Option<f64>,
    /// `--exact`.
    pub exact: bool,
}

/// Parses `METRIC=ABS,REL` (the `--tol` flag).
pub fn parse_tol(text: &str) -> Result<(String, Tol), StudyError> {
    let bad = |reason: String| StudyError::Invalid {
        origin: "--tol".into(),
        key: "tol".into(),
        value: text.into(),
        reason,
    };
    let (metric, rest) = text
        .split_once('=')
        .ok_or_else(|| bad("expected METRIC=ABS,REL, e.g. peak_rcf1n=0,1e-6".into()))?;
    let (a, r) = rest
        .split_once(',')
        .ok_or_else(|| bad("expected METRIC=ABS,REL (both numbers)".into()))?;
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(format!("`{}` is not a number", s.trim())))
    };
    let tol = Tol {
        abs: num(a)?,
        rel: num(r)?,
    };
    let metric = metric.trim().to_string();
    check_metric("--tol", "tol", &metric)?;
    check_tol("--tol", &format!("tol {metric} abs"), Some(tol.abs))?;
    check_tol("--tol", &format!("tol {metric} rel"), Some(tol.rel))?;
    Ok((metric, tol))
}

/// Resolved settings of one comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerances {
    /// Tolerance of metrics without their own.
    pub default: Tol,
    /// Per-metric tolerances.
    pub per_metric: BTreeMap<String, Tol>,
    /// Bit-for-bit comparison (tolerances unused).
    pub exact: bool,
    /// Family-wise false-alarm rate of the distribution tests.
    pub alpha: f64,
    /// Metrics of the distribution test.
    pub ks_metrics: Vec<String>,
}

impl Tolerances {
    /// Flags over the study's `[regress]` table over the defaults (see [`RegressSpec`]).
    pub fn resolve(spec: Option<&RegressSpec>, o: &Overrides) -> Result<Self, StudyError> {
        check_tol("--abs-tol", "abs-tol", o.abs_tol)?;
        check_tol("--rel-tol", "rel-tol", o.rel_tol)?;
        check_alpha("--alpha", "alpha", o.alpha)?;
        let empty = RegressSpec::default();
        let s = spec.unwrap_or(&empty);
        let default = Tol {
            abs: o.abs_tol.or(s.abs_tol).unwrap_or(DEFAULT_ABS_TOL),
            rel: o.rel_tol.or(s.rel_tol).unwrap_or(DEFAULT_REL_TOL),
        };
        let mut per_metric = BTreeMap::new();
        for (m, t) in &s.tol {
            let t = Tol {
                abs: o.abs_tol.or(t.abs).or(s.abs_tol).unwrap_or(DEFAULT_ABS_TOL),
                rel: o.rel_tol.or(t.rel).or(s.rel_tol).unwrap_or(DEFAULT_REL_TOL),
            };
            per_metric.insert(m.clone(), t);
        }
        for (m, t) in &o.tol {
            per_metric.insert(m.clone(), *t);
        }
        Ok(Self {
            default,
            per_metric,
            exact: o.exact,
            alpha: o.alpha.or(s.alpha).unwrap_or(DEFAULT_ALPHA),
            ks_metrics: s
                .ks_metrics
                .clone()
                .unwrap_or_else(|| DEFAULT_KS_METRICS.iter().map(|m| m.to_string()).collect()),
        })
    }

    /// The tolerance of `metric`.
    pub fn of(&self, metric: &str) -> Tol {
        self.per_metric.get(metric).copied().unwrap_or(self.default)
    }
}

// ---------------------------------------------------------------------------------
// Results: one side of a comparison
// ---------------------------------------------------------------------------------

/// One job's key figures.
#[derive(Debug, Clone, PartialEq)]
pub struct JobResult {
    /// Replicate.
    pub replicate: u64,
    /// Road seed.
    pub seed: u64,
    /// "ok", "stopped_at_lift_off", "diverged" or "failed".
    pub status: String,
    /// Two-wheel lift-off (false for a failed job).
    pub two_wheel_lift: bool,
    /// Figures in the order of [`Results::metrics`]; NaN where missing.
    pub values: Vec<f64>,
}

impl JobResult {
    fn ok(&self) -> bool {
        self.status == "ok" || self.status == "stopped_at_lift_off"
    }
}

/// One cell's jobs and statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct CellResults {
    /// Cell key (the identity across runs).
    pub key: String,
    /// Explicit cell label.
    pub label: Option<String>,
    /// On an ISO road (replicated).
    pub stochastic: bool,
    /// Jobs.
    pub n_jobs: u64,
    /// Ok jobs.
    pub n_ok: u64,
    /// Ok jobs with two-wheel lift-off.
    pub n_two_wheel_lift: u64,
    /// Stochastic cells: metric -> [`STATS`] (NaN where undefined).
    pub stats: BTreeMap<String, [f64; 7]>,
    /// Jobs in replicate order.
    pub jobs: Vec<JobResult>,
}

/// What is compared: a study's key figures, from a folder or a summary file.
#[derive(Debug, Clone, PartialEq)]
pub struct Results {
    /// Folder or file it was read from.
    pub origin: String,
    /// Study name.
    pub name: String,
    /// Study id.
    pub study_id: String,
    /// Content hash of the outputs.
    pub content_hash: String,
    /// Study seed.
    pub seed: u64,
    /// Replicates per stochastic cell.
    pub replicates: u64,
    /// The resolved study (TOML tree).
    pub study: toml::Table,
    /// The study's `[regress]` table.
    pub regress: Option<RegressSpec>,
    /// Per-job figures held.
    pub metrics: Vec<String>,
    /// Cells in plan order.
    pub cells: Vec<CellResults>,
}

fn invalid(
    origin: &Path,
    key: &str,
    value: impl Into<String>,
    reason: impl Into<String>,
) -> StudyError {
    StudyError::Invalid {
        origin: origin.display().to_string(),
        key: key.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

fn need_columns(
    path: &Path,
    batch: &arrow_array::RecordBatch,
    names: &[&str],
) -> Result<(), StudyError> {
    for name in names {
        if batch.schema().column_with_name(name).is_none() {
            return Err(invalid(
                path,
                "column",
                *name,
                "missing: schema mismatch (written by another version of rollsweep?)",
            ));
        }
    }
    Ok(())
}

impl Results {
    /// Reads a finished output folder or a summary file.
    pub fn load(path: &Path) -> Result<Self, StudyError> {
        if path.is_dir() {
            Self::from_dir(path)
        } else {
            let text = rollsweep_study::input::read_text(path)?;
            Self::from_summary(&text, &path.display().to_string())
        }
    }

    /// Reads a finished output folder.
    pub fn from_dir(dir: &Path) -> Result<Self, StudyError> {
        let finished = FinishedStudy::open(dir)?;
        let manifest_path = finished.layout.manifest();
        let manifest = finished.manifest()?;
        let field = |k: &str| manifest.get(k).and_then(|v| v.as_str()).map(str::to_string);
        let name = field("name")
            .ok_or_else(|| invalid(&manifest_path, "name", "", "missing: schema mismatch"))?;
        let study_id = field("study_id")
            .ok_or_else(|| invalid(&manifest_path, "study_id", "", "missing: schema mismatch"))?;
        let content_hash = field("content_hash").unwrap_or_default();
        let lock = &finished.lock;
        let study_file = lock.study()?;
        let study: toml::Table =
            toml::from_str(&lock.study_toml).map_err(|e| StudyError::Parse {
                origin: finished.layout.lock().display().to_string(),
                message: e.to_string(),
            })?;

        // cells.parquet: identity, counts and statistics.
        let cells_path = finished.layout.cells();
        let mut cells = Vec::new();
        let mut index = BTreeMap::new();
        for b in &finished.cells()? {
            need_columns(
                &cells_path,
                b,
                &[
                    "cell_key",
                    "label",
                    "stochastic",
                    "n_jobs",
                    "n_ok",
                    "n_two_wheel_lift",
                ],
            )?;
            let keys = b.str_col("cell_key")?;
            let labels = b.str_col("label")?;
            let stochastic = b.bool_col("stochastic")?;
            let (n_jobs, n_ok, n_lift) = (
                b.u64_col("n_jobs")?,
                b.u64_col("n_ok")?,
                b.u64_col("n_two_wheel_lift")?,
            );
            let mut stat_cols = Vec::new();
            for m in CELL_FIGURES {
                let mut cols = Vec::new();
                for s in STATS {
                    let name = format!("{m}_{s}");
                    need_columns(&cells_path, b, &[&name])?;
                    cols.push(b.f64_col(&name)?);
                }
                stat_cols.push((m, cols));
            }
            for r in 0..b.num_rows() {
                let key = keys[r].clone().unwrap_or_default();
                let st = stochastic[r].unwrap_or(false);
                let stats = if st {
                    stat_cols
                        .iter()
                        .map(|(m, cols)| {
                            let mut a = [f64::NAN; 7];
                            for (k, c) in cols.iter().enumerate() {
                                a[k] = c[r].unwrap_or(f64::NAN);
                            }
                            (m.to_string(), a)
                        })
                        .collect()
                } else {
                    BTreeMap::new()
                };
                index.insert(key.clone(), cells.len());
                cells.push(CellResults {
                    key,
                    label: labels[r].clone(),
                    stochastic: st,
                    n_jobs: n_jobs[r],
                    n_ok: n_ok[r],
                    n_two_wheel_lift: n_lift[r],
                    stats,
                    jobs: Vec::new(),
                });
            }
        }

        // jobs.parquet: the key figures present in this schema.
        let jobs_path = finished.layout.jobs();
        let batches = finished.jobs()?;
        let metrics: Vec<String> = match batches.first() {
            Some(b) => key_metrics()
                .into_iter()
                .filter(|m| b.schema().column_with_name(m).is_some())
                .collect(),
            None => key_metrics(),
        };
        for b in &batches {
            need_columns(
                &jobs_path,
                b,
                &["cell_key", "replicate", "seed", "status", "two_wheel_lift"],
            )?;
            let keys = b.str_col("cell_key")?;
            let (reps, seeds) = (b.u64_col("replicate")?, b.u64_col("seed")?);
            let status = b.str_col("status")?;
            let lift = b.bool_col("two_wheel_lift")?;
            let cols: Vec<Vec<Option<f64>>> = metrics
                .iter()
                .map(|m| b.f64_col(m))
                .collect::<Result<_, _>>()?;
            for r in 0..b.num_rows() {
                let key = keys[r].clone().unwrap_or_default();
                let c = *index.get(&key).ok_or_else(|| {
                    invalid(
                        &jobs_path,
                        "cell_key",
                        key.clone(),
                        "a job of a cell that cells.parquet does not list",
                    )
                })?;
                cells[c].jobs.push(JobResult {
                    replicate: reps[r],
                    seed: seeds[r],
                    status: status[r].clone().unwrap_or_default(),
                    two_wheel_lift: lift[r].unwrap_or(false),
                    values: cols.iter().map(|col| col[r].unwrap_or(f64::NAN)).collect(),
                });
            }
        }
        Ok(Self {
            origin: dir.display().to_string(),
            name,
            study_id,
            content_hash,
            seed: study_file.seed,
            replicates: study_file.replicates,
            study,
            regress: study_file.regress,
            metrics,
            cells,
        })
    }

    /// Total jobs.
    pub fn jobs(&self) -> usize {
        self.cells.iter().map(|c| c.jobs.len()).sum()
    }

    /// The summary file's text (see the module docs).
    pub fn to_summary(&self) -> Result<String, StudyError> {
        let q = |s: &str| toml::Value::String(s.to_string()).to_string();
        let list = |v: &[String]| v.iter().map(|s| q(s)).collect::<Vec<_>>().join(", ");
        let mut t = String::new();
        let w = &mut t;
        // Writing to a String cannot fail.
        let _ = writeln!(
            w,
            "# rollsweep regress baseline: key figures of every job and statistics of every"
        );
        let _ = writeln!(
            w,
            "# stochastic cell of one run of study `{}`. Written by",
            self.name
        );
        let _ = writeln!(w, "#   rollsweep regress DIR --write-baseline FILE");
        let _ = writeln!(
            w,
            "# and read by `rollsweep regress DIR --baseline FILE`. Job figures follow `metrics`;"
        );
        let _ = writeln!(w, "# `nan` marks a missing value (a failed job has none).");
        let _ = writeln!(w, "format = {}", q(FORMAT));
        let _ = writeln!(w, "name = {}", q(&self.name));
        let _ = writeln!(w, "study_id = {}", q(&self.study_id));
        let _ = writeln!(w, "content_hash = {}", q(&self.content_hash));
        let _ = writeln!(w, "tool_version = {}", q(env!("CARGO_PKG_VERSION")));
        let _ = writeln!(w, "seed = {}", self.seed);
        let _ = writeln!(w, "replicates = {}", self.replicates);
        let _ = writeln!(w, "metrics = [{}]", list(&self.metrics));
        let _ = writeln!(w, "stats = [{}]", list(&STATS.map(String::from)));
        for c in &self.cells {
            let _ = writeln!(w, "\n[[cell]]");
            let _ = writeln!(w, "key = {}", q(&c.key));
            if let Some(l) = &c.label {
                let _ = writeln!(w, "label = {}", q(l));
            }
            let _ = writeln!(w, "stochastic = {}", c.stochastic);
            let _ = writeln!(
                w,
                "n_jobs = {}\nn_ok = {}\nn_two_wheel_lift = {}",
                c.n_jobs, c.n_ok, c.n_two_wheel_lift
            );
            let _ = writeln!(w, "jobs = [");
            for j in &c.jobs {
                let values: Vec<String> = if j.values.iter().all(|v| v.is_nan()) {
                    Vec::new()
                } else {
                    j.values.iter().map(|v| toml_f64(*v)).collect()
                };
                let _ = writeln!(
                    w,
                    "  {{ replicate = {}, seed = {}, status = {}, lift = {}, values = [{}] }},",
                    j.replicate,
                    j.seed,
                    q(&j.status),
                    j.two_wheel_lift,
                    values.join(", ")
                );
            }
            let _ = writeln!(w, "]");
            if !c.stats.is_empty() {
                let _ = writeln!(w, "[cell.stats]");
                for (m, s) in &c.stats {
                    let v: Vec<String> = s.iter().map(|x| toml_f64(*x)).collect();
                    let _ = writeln!(w, "{m} = [{}]", v.join(", "));
                }
            }
        }
        let mut root = toml::Table::new();
        root.insert("study".into(), toml::Value::Table(self.study.clone()));
        let study = toml::to_string(&root)?;
        let _ = writeln!(
            w,
            "\n# The resolved study of the run (for naming what differs)."
        );
        t.push_str(&study);
        Ok(t)
    }

    /// Parses a summary file's text.
    pub fn from_summary(text: &str, origin: &str) -> Result<Self, StudyError> {
        let o = Path::new(origin);
        let parse = |e: toml::de::Error| StudyError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        };
        let table: toml::Table = toml::from_str(text).map_err(parse)?;
        match table.get("format").and_then(|v| v.as_str()) {
            Some(FORMAT) => {}
            Some(other) => {
                return Err(invalid(
                    o,
                    "format",
                    other,
                    format!("schema mismatch: this rollsweep reads {FORMAT}"),
                ));
            }
            None => {
                return Err(invalid(
                    o,
                    "format",
                    "",
                    "missing: not a rollsweep regress baseline",
                ));
            }
        }
        let f: SummaryFile = toml::Value::Table(table).try_into().map_err(parse)?;
        if f.stats != STATS {
            return Err(invalid(
                o,
                "stats",
                f.stats.join(","),
                format!("schema mismatch: expected {}", STATS.join(",")),
            ));
        }
        let regress = match f.study.get("regress") {
            Some(v) => Some(v.clone().try_into().map_err(parse)?),
            None => None,
        };
        let mut cells = Vec::with_capacity(f.cell.len());
        for c in f.cell {
            let mut jobs = Vec::with_capacity(c.jobs.len());
            for j in c.jobs {
                let values = match j.values.len() {
                    0 => vec![f64::NAN; f.metrics.len()],
                    n if n == f.metrics.len() => j.values,
                    n => {
                        return Err(invalid(
                            o,
                            "values",
                            format!("cell {:?} replicate {}", c.key, j.replicate),
                            format!("{n} values for {} metrics", f.metrics.len()),
                        ));
                    }
                };
                jobs.push(JobResult {
                    replicate: j.replicate,
                    seed: j.seed,
                    status: j.status,
                    two_wheel_lift: j.lift,
                    values,
                });
            }
            let mut stats = BTreeMap::new();
            for (m, v) in c.stats {
                let a: [f64; 7] = v.try_into().map_err(|v: Vec<f64>| {
                    invalid(
                        o,
                        "stats",
                        format!("cell {:?} {m}", c.key),
                        format!("{} values for 7 statistics", v.len()),
                    )
                })?;
                stats.insert(m, a);
            }
            cells.push(CellResults {
                key: c.key,
                label: c.label,
                stochastic: c.stochastic,
                n_jobs: c.n_jobs,
                n_ok: c.n_ok,
                n_two_wheel_lift: c.n_two_wheel_lift,
                stats,
                jobs,
            });
        }
        Ok(Self {
            origin: origin.into(),
            name: f.name,
            study_id: f.study_id,
            content_hash: f.content_hash,
            seed: f.seed,
            replicates: f.replicates,
            study: f.study,
            regress,
            metrics: f.metrics,
            cells,
        })
    }
}

/// A float as a TOML literal that parses back to the same bits (shortest round trip).
fn toml_f64(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SummaryFile {
    #[allow(dead_code)] // checked before deserialising
    format: String,
    name: String,
    study_id: String,
    #[serde(default)]
    content_hash: String,
    #[allow(dead_code)] // informative
    #[serde(default)]
    tool_version: String,
    seed: u64,
    replicates: u64,
    metrics: Vec<String>,
    stats: Vec<String>,
    #[serde(default)]
    cell: Vec<CellFile>,
    #[serde(default)]
    study: toml::Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CellFile {
    key: String,
    label: Option<String>,
    stochastic: bool,
    n_jobs: u64,
    n_ok: u64,
    n_two_wheel_lift: u64,
    jobs: Vec<JobFile>,
    #[serde(default)]
    stats: BTreeMap<String, Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JobFile {
    replicate: u64,
    seed: u64,
    status: String,
    lift: bool,
    values: Vec<f64>,
}

// ---------------------------------------------------------------------------------
// The comparison
// ---------------------------------------------------------------------------------

/// Outcome of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Everything within tolerance: exit 0.
    NoDrift,
    /// Something outside tolerance: exit 1.
    Drift,
    /// Different study, missing cells, schema mismatch: exit 2.
    CannotCompare,
}

impl Verdict {
    /// Process exit code.
    pub fn exit_code(self) -> u8 {
        match self {
            Self::NoDrift => 0,
            Self::Drift => 1,
            Self::CannotCompare => 2,
        }
    }
}

/// One side's identity.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Side {
    /// Folder or file.
    pub origin: String,
    /// Study name.
    pub name: String,
    /// Study id.
    pub study_id: String,
    /// Study seed.
    pub seed: u64,
    /// Replicates.
    pub replicates: u64,
    /// Cells.
    pub cells: usize,
    /// Jobs.
    pub jobs: usize,
}

impl Side {
    fn of(r: &Results) -> Self {
        Self {
            origin: r.origin.clone(),
            name: r.name.clone(),
            study_id: r.study_id.clone(),
            seed: r.seed,
            replicates: r.replicates,
            cells: r.cells.len(),
            jobs: r.jobs(),
        }
    }
}

/// A cell and metric outside tolerance (the worst case of its check).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Cell key.
    pub cell: String,
    /// Metric (or `status`, `two_wheel_lift`, `n_ok`, `n_two_wheel_lift`).
    pub metric: String,
    /// `job`, `cell_stats`, `distribution` or `count`.
    pub check: &'static str,
    /// Baseline value of the worst case (the sample mean for `distribution`).
    pub baseline: Option<f64>,
    /// New value of the worst case.
    pub new: Option<f64>,
    /// new - baseline.
    pub change: Option<f64>,
    /// (new - baseline) / |baseline|.
    pub rel_change: Option<f64>,
    /// Allowed |change| of the worst case (0 in exact mode; none for `distribution`).
    pub tolerance: Option<f64>,
    /// Values outside tolerance.
    pub outside: usize,
    /// Values compared.
    pub compared: usize,
    /// Where and what: the replicate, the statistic, or the test.
    pub detail: String,
}

/// One distribution test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KsTest {
    /// Cell key.
    pub cell: String,
    /// Metric.
    pub metric: String,
    /// The test.
    pub ks: Ks,
    /// Holm threshold of its p-value.
    pub threshold: f64,
    /// Flagged.
    pub drift: bool,
}

/// What was compared.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Checked {
    /// Cells compared.
    pub cells: usize,
    /// Metrics compared.
    pub metrics: usize,
    /// Jobs matched by cell key + replicate + seed.
    pub jobs_paired: usize,
    /// Figures compared job by job.
    pub values_compared: usize,
    /// Cell statistics compared.
    pub cell_stats_compared: usize,
    /// Stochastic cells compared by distribution (not all jobs paired).
    pub cells_distribution_only: usize,
    /// Distribution tests.
    pub distribution_tests: usize,
}

/// The whole comparison: what `--json` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Verdict.
    pub verdict: Verdict,
    /// Exit code of the verdict.
    pub exit_code: u8,
    /// The baseline.
    pub baseline: Side,
    /// The run under test.
    pub new: Side,
    /// Tolerances and test settings used.
    pub tolerances: Tolerances,
    /// The distribution test, in words.
    pub method: String,
    /// Why the two cannot be compared (verdict `cannot_compare`).
    pub problems: Vec<String>,
    /// Facts worth knowing (different seeds, changed study definition, ...).
    pub notes: Vec<String>,
    /// Counts.
    pub checked: Checked,
    /// Everything outside tolerance.
    pub drift: Vec<Finding>,
    /// Every distribution test.
    pub distribution_tests: Vec<KsTest>,
}

/// Top-level study keys that do not define results (sampling is reported separately).
const NOT_DEFINING: [&str; 8] = [
    "description",
    "seed",
    "replicates",
    "chunk_size",
    "max_jobs",
    "keep",
    "report",
    "regress",
];

fn method(alpha: f64) -> String {
    format!(
        "two-sample Kolmogorov-Smirnov test (exact p-values, ties included) per stochastic cell and main metric, \
         run where the jobs do not pair up (other seed or replicate count); Holm-Bonferroni over all tests: \
         family-wise false-alarm rate <= alpha = {alpha}"
    )
}

impl Report {
    /// The findings, largest first: by |relative change|, findings without one (a
    /// changed status or count, a baseline of zero, a distribution test) ahead of all,
    /// ties in the comparison's order (cell, then metric).
    pub fn findings_by_size(&self) -> Vec<&Finding> {
        let size = |f: &Finding| match f.rel_change {
            Some(r) if r.is_finite() => r.abs(),
            _ => f64::INFINITY,
        };
        let mut v: Vec<&Finding> = self.drift.iter().collect();
        v.sort_by(|a, b| size(b).total_cmp(&size(a)));
        v
    }

    /// The cells with a finding, in the order first found.
    pub fn cells_drifted(&self) -> Vec<&str> {
        let mut v: Vec<&str> = Vec::new();
        for f in &self.drift {
            if !v.contains(&f.cell.as_str()) {
                v.push(&f.cell);
            }
        }
        v
    }

    /// The metrics with a finding, in the order first found.
    pub fn metrics_drifted(&self) -> Vec<&str> {
        let mut v: Vec<&str> = Vec::new();
        for f in &self.drift {
            if !v.contains(&f.metric.as_str()) {
                v.push(&f.metric);
            }
        }
        v
    }

    /// The finding with the largest finite relative change, if any has one.
    pub fn largest_relative_drift(&self) -> Option<&Finding> {
        self.drift
            .iter()
            .filter(|f| f.rel_change.is_some_and(f64::is_finite))
            .max_by(|a, b| {
                let r = |f: &Finding| f.rel_change.map_or(0.0, f64::abs);
                r(a).total_cmp(&r(b))
            })
    }

    /// A report of inputs that could not be read.
    pub fn cannot_compare(problems: Vec<String>, tolerances: Tolerances) -> Self {
        Self {
            verdict: Verdict::CannotCompare,
            exit_code: Verdict::CannotCompare.exit_code(),
            baseline: Side::default(),
            new: Side::default(),
            method: method(tolerances.alpha),
            tolerances,
            problems,
            notes: Vec::new(),
            checked: Checked::default(),
            drift: Vec::new(),
            distribution_tests: Vec::new(),
        }
    }
}

fn short_list(items: &[String]) -> String {
    let shown: Vec<String> = items.iter().take(5).map(|s| format!("`{s}`")).collect();
    if items.len() > 5 {
        format!("{} and {} more", shown.join(", "), items.len() - 5)
    } else {
        shown.join(", ")
    }
}

/// Paths where two TOML trees differ, as `path: baseline -> new`.
fn diff_tree(path: &str, a: Option<&toml::Value>, b: Option<&toml::Value>, out: &mut Vec<String>) {
    match (a, b) {
        (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
            let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                if path.is_empty() && NOT_DEFINING.contains(&k.as_str()) {
                    continue;
                }
                diff_tree(&p, x.get(k), y.get(k), out);
            }
        }
        (x, y) if x == y => {}
        (x, y) => {
            let show =
                |v: Option<&toml::Value>| v.map_or("(absent)".to_string(), |v| v.to_string());
            out.push(format!("{path}: {} -> {}", show(x), show(y)));
        }
    }
}

/// Compares two values: (within tolerance, badness = |change| / tolerance).
fn within(b: f64, n: f64, tol: Tol, scale: f64, exact: bool) -> (bool, f64) {
    if b.is_nan() && n.is_nan() {
        return (true, 0.0);
    }
    if b.is_nan() || n.is_nan() {
        return (false, f64::INFINITY);
    }
    if exact {
        return if b.to_bits() == n.to_bits() {
            (true, 0.0)
        } else {
            (false, (n - b).abs().max(f64::MIN_POSITIVE))
        };
    }
    if b == n {
        return (true, 0.0);
    }
    let d = (n - b).abs();
    let w = tol.width(scale);
    (d <= w, if w > 0.0 { d / w } else { f64::INFINITY })
}

#[derive(Default)]
struct Agg {
    outside: usize,
    compared: usize,
    worst: Option<(f64, f64, f64, f64, String)>, // badness, baseline, new, tolerance, where
}

impl Agg {
    fn add(&mut self, ok: bool, bad: f64, b: f64, n: f64, tol: f64, at: impl FnOnce() -> String) {
        self.compared += 1;
        if ok {
            return;
        }
        self.outside += 1;
        if self.worst.as_ref().is_none_or(|w| bad > w.0) {
            self.worst = Some((bad, b, n, tol, at()));
        }
    }

    fn finding(
        self,
        cell: &str,
        metric: &str,
        check: &'static str,
        exact: bool,
        what: &str,
    ) -> Option<Finding> {
        let (_, b, n, tol, at) = self.worst?;
        let num = |x: f64| x.is_finite().then_some(x);
        let change = n - b;
        Some(Finding {
            cell: cell.into(),
            metric: metric.into(),
            check,
            baseline: num(b),
            new: num(n),
            change: num(change),
            rel_change: (b != 0.0).then(|| change / b.abs()).and_then(num),
            tolerance: Some(if exact { 0.0 } else { tol }),
            outside: self.outside,
            compared: self.compared,
            detail: format!(
                "{} of {} {what} outside; worst: {at}",
                self.outside, self.compared
            ),
        })
    }
}

fn count_finding(cell: &str, metric: &str, b: u64, n: u64, detail: String) -> Finding {
    Finding {
        cell: cell.into(),
        metric: metric.into(),
        check: "count",
        baseline: Some(b as f64),
        new: Some(n as f64),
        change: Some(n as f64 - b as f64),
        rel_change: (b != 0).then(|| (n as f64 - b as f64) / b as f64),
        tolerance: Some(0.0),
        outside: 1,
        compared: 1,
        detail,
    }
}

/// Compares `new` with `baseline` (module docs). Never fails: what cannot be compared
/// is the report's `problems`, with verdict [`Verdict::CannotCompare`].
pub fn compare(baseline: &Results, new: &Results, tol: &Tolerances) -> Report {
    let mut notes = Vec::new();
    let mut problems = comparability_problems(baseline, new, tol, &mut notes);
    let pairing = pair_cells(baseline, new);
    if tol.exact {
        problems.extend(exact_problem(baseline, new, &pairing));
    }
    let mut report = Report {
        verdict: Verdict::CannotCompare,
        exit_code: Verdict::CannotCompare.exit_code(),
        baseline: Side::of(baseline),
        new: Side::of(new),
        tolerances: tol.clone(),
        method: method(tol.alpha),
        problems: Vec::new(),
        notes: Vec::new(),
        checked: Checked::default(),
        drift: Vec::new(),
        distribution_tests: Vec::new(),
    };
    if !problems.is_empty() {
        report.problems = problems;
        report.notes = notes;
        return report;
    }
    notes.extend(context_notes(baseline, new, &pairing, tol));

    // The metrics both sides hold, as (baseline index, new index, name).
    let metrics: Vec<(usize, usize, &str)> = baseline
        .metrics
        .iter()
        .enumerate()
        .filter_map(|(bi, m)| {
            new.metrics
                .iter()
                .position(|x| x == m)
                .map(|ni| (bi, ni, m.as_str()))
        })
        .collect();
    let mut found = Found {
        checked: Checked {
            cells: pairing.len(),
            metrics: metrics.len(),
            ..Checked::default()
        },
        notes,
        ..Found::default()
    };
    for pair in &pairing {
        found.jobs(pair, &metrics, tol);
        if !pair.new.stochastic {
            continue;
        }
        if pair.full {
            found.cell_stats(pair, &metrics, tol);
        } else {
            found.checked.cells_distribution_only += 1;
            found.distributions(pair, baseline, new, tol);
        }
    }
    found.decide_distributions(tol.alpha);
    report.verdict = if found.drift.is_empty() {
        Verdict::NoDrift
    } else {
        Verdict::Drift
    };
    report.exit_code = report.verdict.exit_code();
    report.notes = found.notes;
    report.checked = found.checked;
    report.drift = found.drift;
    report.distribution_tests = found.tests;
    report
}

/// Why the two sides cannot be compared at all: another study, metrics or cells
/// missing on one side, a cell whose road changed kind. Metrics only the new side has
/// are a note.
fn comparability_problems(
    baseline: &Results,
    new: &Results,
    tol: &Tolerances,
    notes: &mut Vec<String>,
) -> Vec<String> {
    let mut problems = Vec::new();
    if baseline.name != new.name {
        problems.push(format!(
            "different study: the baseline is study `{}` (id {}), {} is study `{}` (id {})",
            baseline.name, baseline.study_id, new.origin, new.name, new.study_id
        ));
    }
    let not_in = |a: &[String], b: &[String]| -> Vec<String> {
        a.iter().filter(|m| !b.contains(m)).cloned().collect()
    };
    let missing_metrics = not_in(&baseline.metrics, &new.metrics);
    if !missing_metrics.is_empty() {
        problems.push(format!(
            "schema mismatch: metric(s) of the baseline missing in {}: {}",
            new.origin,
            short_list(&missing_metrics)
        ));
    }
    let extra_metrics = not_in(&new.metrics, &baseline.metrics);
    if !extra_metrics.is_empty() {
        notes.push(format!(
            "metric(s) not in the baseline, not compared: {}",
            short_list(&extra_metrics)
        ));
    }
    let bad_ks = not_in(&tol.ks_metrics, &baseline.metrics);
    if !bad_ks.is_empty() {
        problems.push(format!(
            "distribution-test metric(s) not held by the baseline: {}",
            short_list(&bad_ks)
        ));
    }
    let base_cells: BTreeMap<&str, &CellResults> =
        baseline.cells.iter().map(|c| (c.key.as_str(), c)).collect();
    let new_keys: BTreeSet<&str> = new.cells.iter().map(|c| c.key.as_str()).collect();
    let missing: Vec<String> = baseline
        .cells
        .iter()
        .filter(|c| !new_keys.contains(c.key.as_str()))
        .map(|c| c.key.clone())
        .collect();
    if !missing.is_empty() {
        problems.push(format!(
            "missing cells: {} cell(s) of the baseline are not in {}: {}",
            missing.len(),
            new.origin,
            short_list(&missing)
        ));
    }
    let extra: Vec<String> = new
        .cells
        .iter()
        .filter(|c| !base_cells.contains_key(c.key.as_str()))
        .map(|c| c.key.clone())
        .collect();
    if !extra.is_empty() {
        problems.push(format!(
            "missing cells: {} cell(s) of {} are not in the baseline (refresh it with --write-baseline if the study grew on purpose): {}",
            extra.len(),
            new.origin,
            short_list(&extra)
        ));
    }
    let kind = |stochastic: bool| {
        if stochastic {
            "stochastic"
        } else {
            "deterministic"
        }
    };
    for c in &new.cells {
        if let Some(b) = base_cells.get(c.key.as_str())
            && b.stochastic != c.stochastic
        {
            problems.push(format!(
                "cell `{}` is {} in the baseline but {} here (its road changed)",
                c.key,
                kind(b.stochastic),
                kind(c.stochastic)
            ));
        }
    }
    problems
}

/// One cell on both sides, with its jobs paired by replicate and road seed
/// (deterministic cells by replicate alone: their seed drives nothing).
struct CellPair<'a> {
    base: &'a CellResults,
    new: &'a CellResults,
    jobs: Vec<(&'a JobResult, &'a JobResult)>,
    /// Every job of both sides paired.
    full: bool,
}

/// The cells of `new` that the baseline also has, in `new`'s order, jobs paired.
fn pair_cells<'a>(baseline: &'a Results, new: &'a Results) -> Vec<CellPair<'a>> {
    let base_cells: BTreeMap<&str, &CellResults> =
        baseline.cells.iter().map(|c| (c.key.as_str(), c)).collect();
    let mut pairing = Vec::new();
    for c in &new.cells {
        let Some(b) = base_cells.get(c.key.as_str()) else {
            continue;
        };
        let key = |j: &JobResult| (j.replicate, if c.stochastic { j.seed } else { 0 });
        let bj: BTreeMap<(u64, u64), &JobResult> = b.jobs.iter().map(|j| (key(j), j)).collect();
        let jobs: Vec<_> = c
            .jobs
            .iter()
            .filter_map(|j| bj.get(&key(j)).map(|bj| (*bj, j)))
            .collect();
        let full = jobs.len() == b.jobs.len() && jobs.len() == c.jobs.len();
        pairing.push(CellPair {
            base: b,
            new: c,
            jobs,
            full,
        });
    }
    pairing
}

/// `--exact` needs every job on both sides.
fn exact_problem(baseline: &Results, new: &Results, pairing: &[CellPair]) -> Option<String> {
    let unpaired: Vec<String> = pairing
        .iter()
        .filter(|p| !p.full)
        .map(|p| p.new.key.clone())
        .collect();
    (!unpaired.is_empty()).then(|| {
        format!(
            "--exact needs the same jobs (study seed and replicates) on both sides: baseline seed {} x {} replicates, \
             {} seed {} x {}; {} cell(s) differ: {}",
            baseline.seed,
            baseline.replicates,
            new.origin,
            new.seed,
            new.replicates,
            unpaired.len(),
            short_list(&unpaired)
        )
    })
}

/// What explains a difference: changed study keys, identical outputs, and cells whose
/// jobs do not all pair up (another seed or replicate count).
fn context_notes(
    baseline: &Results,
    new: &Results,
    pairing: &[CellPair],
    tol: &Tolerances,
) -> Vec<String> {
    let mut notes = Vec::new();
    let mut defs = Vec::new();
    diff_tree(
        "",
        Some(&toml::Value::Table(baseline.study.clone())),
        Some(&toml::Value::Table(new.study.clone())),
        &mut defs,
    );
    if !defs.is_empty() {
        notes.push(format!(
            "the study definitions differ ({} key(s)), which can explain drift: {}{}",
            defs.len(),
            defs.iter().take(8).cloned().collect::<Vec<_>>().join("; "),
            if defs.len() > 8 { "; ..." } else { "" }
        ));
    }
    if !baseline.content_hash.is_empty() && baseline.content_hash == new.content_hash {
        notes.push("identical outputs (same content hash)".into());
    }
    let partial: Vec<&CellPair> = pairing
        .iter()
        .filter(|p| p.new.stochastic && !p.full)
        .collect();
    if !partial.is_empty() {
        let why = match (
            baseline.seed != new.seed,
            baseline.replicates != new.replicates,
        ) {
            (true, _) => format!(
                "the study seed differs (baseline {}, here {})",
                baseline.seed, new.seed
            ),
            (false, true) => format!(
                "the replicate count differs (baseline {}, here {})",
                baseline.replicates, new.replicates
            ),
            _ => "their jobs differ".to_string(),
        };
        let paired: usize = partial.iter().map(|p| p.jobs.len()).sum();
        notes.push(format!(
            "{why}: in {} stochastic cell(s) the jobs do not all pair up, so {} and the distribution test \
             decides (KS on {}, Holm, family-wise alpha {})",
            partial.len(),
            if paired == 0 {
                "the per-job comparison is skipped there".to_string()
            } else {
                format!("per-job comparison covers only the {paired} common jobs, cell statistics are skipped,")
            },
            tol.ks_metrics.join(", "),
            tol.alpha
        ));
    }
    notes
}

/// What the checks found, cell by cell.
#[derive(Default)]
struct Found {
    checked: Checked,
    drift: Vec<Finding>,
    notes: Vec<String>,
    /// Distribution tests, their thresholds set by [`Found::decide_distributions`].
    tests: Vec<KsTest>,
    /// The sample means (baseline, new) of each test.
    test_means: Vec<(f64, f64)>,
}

impl Found {
    /// Check 1: status, lift-off and every figure, job by job.
    fn jobs(&mut self, pair: &CellPair, metrics: &[(usize, usize, &str)], tol: &Tolerances) {
        let (cell, exact) = (pair.new.key.as_str(), tol.exact);
        self.checked.jobs_paired += pair.jobs.len();
        let mut status = Agg::default();
        let mut lift = Agg::default();
        let mut status_at = String::new();
        for (bj, nj) in &pair.jobs {
            let same = bj.status == nj.status;
            if !same && status_at.is_empty() {
                status_at = format!("replicate {}: {} -> {}", nj.replicate, bj.status, nj.status);
            }
            status.add(same, 1.0, 0.0, 0.0, 0.0, String::new);
            let l = bj.two_wheel_lift == nj.two_wheel_lift;
            lift.add(
                l,
                1.0,
                bj.two_wheel_lift as u8 as f64,
                nj.two_wheel_lift as u8 as f64,
                0.0,
                || format!("replicate {}", nj.replicate),
            );
        }
        if status.outside > 0 {
            self.drift.push(Finding {
                cell: cell.into(),
                metric: "status".into(),
                check: "job",
                baseline: None,
                new: None,
                change: None,
                rel_change: None,
                tolerance: None,
                outside: status.outside,
                compared: status.compared,
                detail: format!(
                    "{} of {} jobs changed status; first: {status_at}",
                    status.outside, status.compared
                ),
            });
        }
        self.drift
            .extend(lift.finding(cell, "two_wheel_lift", "job", true, "jobs"));
        for &(bi, ni, m) in metrics {
            let t = tol.of(m);
            let mut agg = Agg::default();
            for (bj, nj) in &pair.jobs {
                let (x, y) = (bj.values[bi], nj.values[ni]);
                let (ok, bad) = within(x, y, t, x, exact);
                agg.add(ok, bad, x, y, t.width(x), || {
                    if pair.new.stochastic {
                        format!("replicate {} (seed {})", nj.replicate, nj.seed)
                    } else {
                        "the cell's job".into()
                    }
                });
            }
            self.checked.values_compared += agg.compared;
            self.drift
                .extend(agg.finding(cell, m, "job", exact, "jobs"));
        }
    }

    /// Check 2 (a stochastic cell whose jobs all pair up): its counts and statistics.
    fn cell_stats(&mut self, pair: &CellPair, metrics: &[(usize, usize, &str)], tol: &Tolerances) {
        let (b, c, cell) = (pair.base, pair.new, pair.new.key.as_str());
        if b.n_ok != c.n_ok {
            self.drift.push(count_finding(
                cell,
                "n_ok",
                b.n_ok,
                c.n_ok,
                "ok jobs in the cell".into(),
            ));
        }
        if b.n_two_wheel_lift != c.n_two_wheel_lift {
            self.drift.push(count_finding(
                cell,
                "n_two_wheel_lift",
                b.n_two_wheel_lift,
                c.n_two_wheel_lift,
                "jobs with two-wheel lift-off".into(),
            ));
        }
        for &(_, _, m) in metrics {
            let (Some(bs), Some(ns)) = (b.stats.get(m), c.stats.get(m)) else {
                continue;
            };
            let t = tol.of(m);
            let scale = [bs[0], bs[2], bs[6]]
                .iter()
                .filter(|x| x.is_finite())
                .fold(0.0f64, |a, x| a.max(x.abs()));
            let mut agg = Agg::default();
            for (k, s) in STATS.iter().enumerate() {
                let (ok, bad) = within(bs[k], ns[k], t, scale, tol.exact);
                agg.add(ok, bad, bs[k], ns[k], t.width(scale), || s.to_string());
            }
            self.checked.cell_stats_compared += agg.compared;
            self.drift
                .extend(agg.finding(cell, m, "cell_stats", tol.exact, "statistics"));
        }
    }

    /// Check 3 (a stochastic cell whose jobs do not all pair up): new failures, and a KS
    /// test per distribution metric (decided over all cells by Holm afterwards).
    fn distributions(
        &mut self,
        pair: &CellPair,
        baseline: &Results,
        new: &Results,
        tol: &Tolerances,
    ) {
        let (b, c, cell) = (pair.base, pair.new, pair.new.key.as_str());
        let not_ok = |cr: &CellResults| cr.jobs.iter().filter(|j| !j.ok()).count();
        let (bn, nn) = (not_ok(b), not_ok(c));
        if nn > 0 && bn == 0 {
            self.drift.push(count_finding(
                cell,
                "status",
                0,
                nn as u64,
                format!(
                    "{nn} of {} jobs failed or diverged; none of the baseline's {} did",
                    c.jobs.len(),
                    b.jobs.len()
                ),
            ));
        }
        for m in &tol.ks_metrics {
            let (Some(bi), Some(ni)) = (
                baseline.metrics.iter().position(|x| x == m),
                new.metrics.iter().position(|x| x == m),
            ) else {
                continue;
            };
            let sample = |cr: &CellResults, i: usize| -> Vec<f64> {
                cr.jobs
                    .iter()
                    .filter(|j| j.ok())
                    .map(|j| j.values[i])
                    .filter(|v| v.is_finite())
                    .collect()
            };
            let (x, y) = (sample(b, bi), sample(c, ni));
            match ks_two_sample(&x, &y) {
                Some(ks) => {
                    self.tests.push(KsTest {
                        cell: cell.into(),
                        metric: m.clone(),
                        ks,
                        threshold: 0.0,
                        drift: false,
                    });
                    self.test_means.push((mean(&x), mean(&y)));
                }
                None => self.notes.push(format!(
                    "cell `{cell}`, {m}: no ok values on one side; distribution not tested"
                )),
            }
        }
    }

    /// Holm's step-down procedure over every distribution test of the comparison:
    /// the rejected ones are findings.
    fn decide_distributions(&mut self, alpha: f64) {
        let decisions = holm(
            &self.tests.iter().map(|t| t.ks.p).collect::<Vec<_>>(),
            alpha,
        );
        for ((t, (threshold, reject)), (mb, mn)) in
            self.tests.iter_mut().zip(decisions).zip(&self.test_means)
        {
            t.threshold = threshold;
            t.drift = reject;
            if reject {
                self.drift.push(Finding {
                    cell: t.cell.clone(),
                    metric: t.metric.clone(),
                    check: "distribution",
                    baseline: Some(*mb),
                    new: Some(*mn),
                    change: Some(mn - mb),
                    rel_change: (*mb != 0.0).then(|| (mn - mb) / mb.abs()),
                    tolerance: None,
                    outside: 1,
                    compared: 1,
                    detail: format!(
                        "KS D = {:.3}, p = {:.2e} <= Holm threshold {:.2e} (n = {} vs {}; baseline/new are sample means)",
                        t.ks.d, t.ks.p, threshold, t.ks.n, t.ks.m
                    ),
                });
            }
        }
        self.checked.distribution_tests = self.tests.len();
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // tests: a panic is the failure report
    use super::*;

    #[test]
    fn summary_floats_round_trip_bit_for_bit() {
        let mut x = 0x1234_5678_9abc_def0u64;
        for _ in 0..2000 {
            x = rollsweep_study::seed::mix(x);
            let v = f64::from_bits(x);
            if !v.is_finite() {
                continue;
            }
            let back: f64 = toml::from_str::<toml::Table>(&format!("v = {}", toml_f64(v))).unwrap()
                ["v"]
                .as_float()
                .unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v:?}");
        }
    }

    fn finding(cell: &str, metric: &str, rel_change: Option<f64>) -> Finding {
        Finding {
            cell: cell.into(),
            metric: metric.into(),
            check: "job",
            baseline: Some(1.0),
            new: rel_change.map(|r| 1.0 + r),
            change: rel_change,
            rel_change,
            tolerance: Some(1e-9),
            outside: 1,
            compared: 1,
            detail: String::new(),
        }
    }

    #[test]
    fn the_headline_names_what_drifted_and_the_largest_relative_drift() {
        let tol = Tolerances::resolve(None, &Overrides::default()).unwrap();
        let mut r = Report::cannot_compare(Vec::new(), tol);
        r.drift = vec![
            finding("a", "peak_rcf1n", Some(1e-3)),
            finding("a", "min_fz1_n", Some(-0.2)),
            finding("b", "status", None),
            finding("b", "peak_rcf1n", Some(0.05)),
        ];
        let order: Vec<(&str, &str)> = r
            .findings_by_size()
            .iter()
            .map(|f| (f.cell.as_str(), f.metric.as_str()))
            .collect();
        // No relative change (a changed status) first, then by |rel| descending.
        assert_eq!(
            order,
            [
                ("b", "status"),
                ("a", "min_fz1_n"),
                ("b", "peak_rcf1n"),
                ("a", "peak_rcf1n")
            ]
        );
        assert_eq!(r.cells_drifted(), ["a", "b"]);
        assert_eq!(r.metrics_drifted(), ["peak_rcf1n", "min_fz1_n", "status"]);
        let largest = r.largest_relative_drift().unwrap();
        assert_eq!(
            (largest.cell.as_str(), largest.metric.as_str()),
            ("a", "min_fz1_n")
        );
    }

    #[test]
    fn tolerance_precedence() {
        let spec: RegressSpec =
            toml::from_str("rel_tol = 1e-6\nabs_tol = 2.0\n[tol]\nmin_fz4_n = { abs = 5.0 }")
                .unwrap();
        let t = Tolerances::resolve(Some(&spec), &Overrides::default()).unwrap();
        assert_eq!(
            t.of("min_fz4_n"),
            Tol {
                abs: 5.0,
                rel: 1e-6
            }
        );
        assert_eq!(
            t.of("peak_rcf1n"),
            Tol {
                abs: 2.0,
                rel: 1e-6
            }
        );
        let o = Overrides {
            rel_tol: Some(1e-3),
            tol: vec![parse_tol("peak_rcf1n=0,0.1").unwrap()],
            ..Overrides::default()
        };
        let t = Tolerances::resolve(Some(&spec), &o).unwrap();
        assert_eq!(
            t.of("min_fz4_n"),
            Tol {
                abs: 5.0,
                rel: 1e-3
            }
        );
        assert_eq!(t.of("peak_rcf1n"), Tol { abs: 0.0, rel: 0.1 });
        assert!(
            parse_tol("nope=0,1").is_err()
                && parse_tol("peak_rcf1n=1").is_err()
                && parse_tol("peak_rcf1n=-1,0").is_err()
        );
    }
}
