//! The study file's `[critical]` table: a critical-value search per job (the search
//! itself is [`crate::critical`]).
//!
//! ```toml
//! [critical]
//! parameter = "speed_kmh"        # any numeric scenario key: road.scale, vehicle.cg_height_m, ...
//! bracket = [20.0, 140.0]        # lo < hi, in the parameter's unit
//! event = { metric = "peak_rcf1n", threshold = 1.0 }   # metric >= threshold; or "two_wheel_lift"
//! tolerance = 0.1                # bisection stops at a bracket this narrow
//! scan = 13                      # grid points over the bracket before bisection (>= 2)
//! ```

use serde::{Deserialize, Serialize};

use rollsweep_model::figures::CELL_FIGURES;

use crate::StudyError;
use crate::scenario::{Scenario, set_path};

/// The `[critical]` table of a study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CriticalSpec {
    /// Dotted scenario path of the searched parameter (a number).
    pub parameter: String,
    /// Search interval `[lo, hi]` in the parameter's unit.
    pub bracket: [f64; 2],
    /// What counts as the event.
    pub event: Event,
    /// Width of the final bisection bracket, in the parameter's unit (> 0).
    pub tolerance: f64,
    /// Equally spaced scan points over the bracket, ends included (2..=[`MAX_SCAN`]).
    #[serde(default = "default_scan")]
    pub scan: u32,
}

/// Most scan points a search may ask for.
pub const MAX_SCAN: u32 = 1000;

fn default_scan() -> u32 {
    13
}

/// The event of a critical search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "toml::Value", into = "toml::Value")]
pub enum Event {
    /// Two-wheel lift-off (the run's `two_wheel_lift` flag).
    TwoWheelLift,
    /// `metric >= threshold` for a figure of [`CELL_FIGURES`].
    Reaches {
        /// The figure.
        metric: String,
        /// The threshold, in the figure's unit.
        threshold: f64,
    },
}

impl TryFrom<toml::Value> for Event {
    type Error = String;
    fn try_from(v: toml::Value) -> Result<Self, String> {
        let shape = "expected \"two_wheel_lift\" or { metric = \"peak_rcf1n\", threshold = 1.0 }";
        match v {
            toml::Value::String(s) if s == "two_wheel_lift" => Ok(Event::TwoWheelLift),
            toml::Value::Table(t) => {
                let metric = t.get("metric").and_then(toml::Value::as_str);
                let threshold = t
                    .get("threshold")
                    .and_then(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)));
                match (metric, threshold, t.len()) {
                    (Some(m), Some(th), 2) => Ok(Event::Reaches {
                        metric: m.into(),
                        threshold: th,
                    }),
                    _ => Err(format!("event = {t}: {shape}")),
                }
            }
            other => Err(format!("event = {other}: {shape}")),
        }
    }
}

impl From<Event> for toml::Value {
    fn from(e: Event) -> Self {
        match e {
            Event::TwoWheelLift => toml::Value::String("two_wheel_lift".into()),
            Event::Reaches { metric, threshold } => {
                let mut t = toml::Table::new();
                t.insert("metric".into(), toml::Value::String(metric));
                t.insert("threshold".into(), toml::Value::Float(threshold));
                toml::Value::Table(t)
            }
        }
    }
}

impl CriticalSpec {
    /// Checks the table's own constraints (the parameter is checked against every cell
    /// by the planner, [`CriticalSpec::check_cells`]).
    pub fn validate(&self, origin: &str, axis_paths: &[&str]) -> Result<(), StudyError> {
        let bad = |key: &str, value: String, reason: &str| StudyError::Invalid {
            origin: origin.into(),
            key: format!("critical.{key}"),
            value,
            reason: reason.into(),
        };
        let p = &self.parameter;
        if p.is_empty() || p.split('.').any(str::is_empty) || p == "seed" {
            return Err(bad(
                "parameter",
                p.clone(),
                "must be the dotted path of a numeric scenario key (speed_kmh, road.scale, ...)",
            ));
        }
        if axis_paths.contains(&p.as_str()) {
            return Err(bad(
                "parameter",
                p.clone(),
                "is also an axis or cell key; the search sets it itself",
            ));
        }
        let [lo, hi] = self.bracket;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad(
                "bracket",
                format!("[{lo}, {hi}]"),
                "must be two finite numbers, lo < hi",
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < hi - lo) {
            return Err(bad(
                "tolerance",
                self.tolerance.to_string(),
                &format!("must be > 0 and below the bracket's width {}", hi - lo),
            ));
        }
        if !(2..=MAX_SCAN).contains(&self.scan) {
            return Err(bad(
                "scan",
                self.scan.to_string(),
                &format!("must be in 2..={MAX_SCAN} (the bracket's ends are scanned)"),
            ));
        }
        if let Event::Reaches { metric, threshold } = &self.event {
            if !CELL_FIGURES.contains(&metric.as_str()) {
                return Err(bad(
                    "event.metric",
                    metric.clone(),
                    &format!("not a per-cell figure; one of {}", CELL_FIGURES.join(", ")),
                ));
            }
            if !threshold.is_finite() {
                return Err(bad(
                    "event.threshold",
                    threshold.to_string(),
                    "must be finite",
                ));
            }
        }
        Ok(())
    }

    /// The scan points: `scan` values equally spaced over the bracket, ends exact.
    pub fn scan_values(&self) -> Vec<f64> {
        let [lo, hi] = self.bracket;
        let n = self.scan as usize;
        (0..n)
            .map(|i| match i {
                0 => lo,
                i if i == n - 1 => hi,
                i => lo + (hi - lo) * i as f64 / (n - 1) as f64,
            })
            .collect()
    }

    /// Bisection steps after the scan: halvings of one scan interval down to the
    /// tolerance, `ceil(log2(width / tolerance))`, at least 0.
    pub fn bisections(&self) -> u32 {
        let width = (self.bracket[1] - self.bracket[0]) / (self.scan - 1) as f64;
        (width / self.tolerance).log2().ceil().max(0.0) as u32
    }

    /// Most runs of one search (the scan, then the bisection).
    pub fn max_runs(&self) -> u64 {
        self.scan as u64 + self.bisections() as u64
    }

    /// The scenario `base` with the searched parameter set to `x`.
    pub fn scenario_at(&self, tree: &toml::Value, x: f64) -> Result<Scenario, String> {
        let spec = self;
        let mut tree = tree.clone();
        set_path(&mut tree, &spec.parameter, toml::Value::Float(x))?;
        Scenario::from_value(tree, "").map_err(|e| e.to_string())
    }

    /// Refuses a `[critical]` table whose parameter is not a number every cell accepts at
    /// both ends of the bracket (named by cell and value), and an adaptive study (whose
    /// batches stop on the forward runs' event, not on the search's).
    pub fn check_cells(
        &self,
        cells: &[(&str, &Scenario)],
        study: &crate::StudyFile,
        origin: &str,
    ) -> Result<(), StudyError> {
        let spec = self;
        let bad = |key: &str, value: String, reason: String| StudyError::Invalid {
            origin: origin.into(),
            key: format!("critical.{key}"),
            value,
            reason,
        };
        if study.risk.as_ref().is_some_and(|r| r.adaptive.is_some()) {
            return Err(bad(
                "parameter",
                spec.parameter.clone(),
                "a critical search cannot be combined with [risk.adaptive]".into(),
            ));
        }
        for (key, scenario) in cells {
            let tree = scenario.to_value()?;
            match get_path(&tree, &spec.parameter) {
                Some(toml::Value::Float(_) | toml::Value::Integer(_)) => {}
                Some(other) => {
                    return Err(bad(
                        "parameter",
                        spec.parameter.clone(),
                        format!("is {other} in cell {}, not a number", key),
                    ));
                }
                // An optional key left unset (manoeuvre.amplitude_deg): accepted if the
                // scenario reads a number there (checked below).
                None => {}
            }
            for x in spec.bracket {
                let s = spec.scenario_at(&tree, x).map_err(|e| {
                    bad(
                        "bracket",
                        x.to_string(),
                        format!("{} = {x} in cell {}: {e}", spec.parameter, key),
                    )
                })?;
                let refused = |e: String| {
                    bad(
                        "bracket",
                        x.to_string(),
                        format!("{} = {x} in cell {}: {e}", spec.parameter, key),
                    )
                };
                s.road.validate().map_err(|e| refused(e.to_string()))?;
                if !s.case.allow_out_of_range {
                    rollsweep_model::range::check(&s.case).map_err(|e| refused(e.to_string()))?;
                }
                if !(s.case.speed_kmh.is_finite() && s.case.speed_kmh > 0.0) {
                    return Err(refused("speed must be > 0".into()));
                }
                let moved = get_path(&s.to_value()?, &spec.parameter)
                    .and_then(|v| v.as_float())
                    .is_some_and(|v| v == x);
                if !moved {
                    return Err(refused(
                        "the scenario does not read this key as a number".into(),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Runs of a job of `plan`: its own run plus the search's most.
pub fn runs_per_job(plan_study: &crate::StudyFile) -> f64 {
    plan_study
        .critical
        .as_ref()
        .map_or(1.0, |c| 1.0 + c.max_runs() as f64)
}

/// Reads a dotted path in a TOML tree (as `crate::plan::get_path`, which this layer
/// sits below).
fn get_path<'a>(tree: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    path.split('.').try_fold(tree, |node, part| node.get(part))
}
