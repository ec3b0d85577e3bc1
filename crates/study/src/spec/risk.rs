//! The study file's `[risk]` table: the figure and thresholds of the exceedance
//! probabilities, and the adaptive-replicates settings (the rule itself is
//! [`crate::risk`]).

use serde::{Deserialize, Serialize};

use rollsweep_model::figures::CELL_FIGURES;

use crate::StudyError;

/// The `[risk]` table of a study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RiskSpec {
    /// Figure whose exceedance probabilities are reported (a column of
    /// [`CELL_FIGURES`]). Default `peak_rcf1n`.
    #[serde(default = "default_metric")]
    pub metric: String,
    /// Thresholds t of P(metric > t), in the order given (distinct, finite).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub thresholds: Vec<f64>,
    /// Adaptive replicates; absent: every stochastic cell runs `replicates` jobs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<Adaptive>,
}

/// Settings of adaptive replicates (see [`crate::risk`] for the rule). Exactly one of
/// `half_width`, `relative_half_width` and `decide_below` says when a cell may stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Adaptive {
    /// `two_wheel_lift` (default), or `METRIC_gt_T` with T one of the thresholds
    /// (`peak_rcf1n_gt_0.9`; `0p9` for the point also works).
    #[serde(default = "default_target")]
    pub target: String,
    /// Stop once the 95 % Wilson half-width of the target is below this (0 < h < 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// Stop once the half-width is below this fraction of the estimate (0 < r < 1; a
    /// cell with no event yet never stops on it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_half_width: Option<f64>,
    /// Stop as soon as the 95 % Wilson interval lies wholly below or wholly above this
    /// decision level (0 < level < 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decide_below: Option<f64>,
    /// Realisations added per step (>= 1; default 100).
    #[serde(default = "default_batch")]
    pub batch: u64,
    /// Per-cell budget: never more realisations than this (>= the study's `replicates`).
    pub max_replicates: u64,
}

/// When an adaptive cell may stop: the one precision setting of [`Adaptive`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Wilson half-width below this.
    HalfWidth(f64),
    /// Wilson half-width below this fraction of the estimate.
    RelativeHalfWidth(f64),
    /// Wilson interval wholly on one side of this level.
    DecideBelow(f64),
}

impl Adaptive {
    /// The stopping rule (checked by [`RiskSpec::validate`]: exactly one is set).
    pub fn rule(&self) -> Rule {
        match (self.half_width, self.relative_half_width, self.decide_below) {
            (_, Some(r), _) => Rule::RelativeHalfWidth(r),
            (_, _, Some(l)) => Rule::DecideBelow(l),
            (h, _, _) => Rule::HalfWidth(h.unwrap_or(f64::NAN)),
        }
    }

    /// The rule's setting as written in the study file: `half_width = 0.02`.
    pub fn rule_text(&self) -> String {
        match self.rule() {
            Rule::HalfWidth(h) => format!("half_width = {h}"),
            Rule::RelativeHalfWidth(r) => format!("relative_half_width = {r}"),
            Rule::DecideBelow(l) => format!("decide_below = {l}"),
        }
    }
}

fn default_target() -> String {
    "two_wheel_lift".into()
}

fn default_batch() -> u64 {
    100
}

fn default_metric() -> String {
    "peak_rcf1n".into()
}

/// What a cell's probability counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// The `two_wheel_lift` flag.
    TwoWheelLift,
    /// Metric > threshold, with the threshold's position in `thresholds`.
    Exceeds(usize),
}

/// A threshold as a Parquet-friendly column fragment: `0.9` -> `0p9`, `1.0` -> `1`,
/// `-0.25` -> `m0p25`.
pub fn threshold_tag(t: f64) -> String {
    format!("{t}").replace('-', "m").replace('.', "p")
}

/// Column stem of P(metric > t): `p_peak_rcf1n_gt_0p9`.
pub fn probability_column(metric: &str, t: f64) -> String {
    format!("p_{metric}_gt_{}", threshold_tag(t))
}

impl RiskSpec {
    /// Checks the table; `origin` names the study file.
    pub fn validate(&self, origin: &str) -> Result<(), StudyError> {
        let bad = |key: &str, value: String, reason: &str| StudyError::Invalid {
            origin: origin.into(),
            key: format!("risk.{key}"),
            value,
            reason: reason.into(),
        };
        if !CELL_FIGURES.contains(&self.metric.as_str()) {
            return Err(bad(
                "metric",
                self.metric.clone(),
                &format!("not a per-cell figure; one of {}", CELL_FIGURES.join(", ")),
            ));
        }
        for (i, t) in self.thresholds.iter().enumerate() {
            if !t.is_finite() {
                return Err(bad(
                    &format!("thresholds[{i}]"),
                    t.to_string(),
                    "must be finite",
                ));
            }
            if self.thresholds[..i]
                .iter()
                .any(|u| threshold_tag(*u) == threshold_tag(*t))
            {
                return Err(bad(
                    &format!("thresholds[{i}]"),
                    t.to_string(),
                    "duplicate threshold",
                ));
            }
        }
        if let Some(a) = &self.adaptive {
            self.target()
                .map_err(|r| bad("adaptive.target", a.target.clone(), &r))?;
            let set = [
                ("half_width", a.half_width, 0.5),
                ("relative_half_width", a.relative_half_width, 1.0),
                ("decide_below", a.decide_below, 1.0),
            ];
            let given: Vec<&str> = set
                .iter()
                .filter(|(_, v, _)| v.is_some())
                .map(|(k, _, _)| *k)
                .collect();
            if given.len() != 1 {
                return Err(bad(
                    "adaptive",
                    if given.is_empty() {
                        "(none)".into()
                    } else {
                        given.join(", ")
                    },
                    "give exactly one of half_width, relative_half_width, decide_below",
                ));
            }
            for (key, value, hi) in set {
                if let Some(v) = value
                    && !(v > 0.0 && v < hi)
                {
                    return Err(bad(
                        &format!("adaptive.{key}"),
                        v.to_string(),
                        &format!("must be in (0, {hi})"),
                    ));
                }
            }
            if a.batch == 0 {
                return Err(bad("adaptive.batch", "0".into(), "must be >= 1"));
            }
            if a.max_replicates == 0 {
                return Err(bad("adaptive.max_replicates", "0".into(), "must be >= 1"));
            }
            if a.batch > a.max_replicates {
                return Err(bad(
                    "adaptive.batch",
                    a.batch.to_string(),
                    &format!("must be at most max_replicates = {}", a.max_replicates),
                ));
            }
        }
        Ok(())
    }

    /// The adaptive target, resolved against the thresholds.
    pub fn target(&self) -> Result<Target, String> {
        let Some(a) = &self.adaptive else {
            return Err("no [risk.adaptive]".into());
        };
        if a.target == "two_wheel_lift" {
            return Ok(Target::TwoWheelLift);
        }
        let t = a
            .target
            .strip_prefix(&format!("{}_gt_", self.metric))
            .and_then(|t| t.replace('p', ".").replace('m', "-").parse::<f64>().ok())
            .ok_or_else(|| {
                format!(
                    "expected `two_wheel_lift` or `{}_gt_T` with T one of the thresholds",
                    self.metric
                )
            })?;
        self.thresholds
            .iter()
            .position(|u| threshold_tag(*u) == threshold_tag(t))
            .map(Target::Exceeds)
            .ok_or_else(|| format!("{t} is not one of risk.thresholds {:?}", self.thresholds))
    }
}
