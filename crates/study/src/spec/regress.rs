//! The study file's `[regress]` table: tolerances and distribution-test settings of
//! `rollsweep regress`, checked when the study is read.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use rollsweep_model::figures::CELL_FIGURES;

use crate::StudyError;

/// Default absolute tolerance [unit of the metric].
pub const DEFAULT_ABS_TOL: f64 = 0.0;
/// Default relative tolerance [-].
pub const DEFAULT_REL_TOL: f64 = 1e-9;
/// Default family-wise false-alarm rate of the distribution tests.
pub const DEFAULT_ALPHA: f64 = 0.01;
/// Default metrics of the distribution test.
pub const DEFAULT_KS_METRICS: [&str; 4] = [
    "peak_rcf1n",
    "peak_rcf3",
    "max_abs_roll_deg",
    "max_abs_ay_mps2",
];

/// The per-job figures compared and kept in a summary: the handwheel amplitude (SIS
/// rule), the figures of [`CELL_FIGURES`], and the final heading and lateral position
/// (integrals of the whole run, so they move with almost any change).
pub fn key_metrics() -> Vec<String> {
    std::iter::once(super::AMPLITUDE_COLUMN)
        .chain(CELL_FIGURES)
        .chain(["final_heading_deg", "final_y_m"])
        .map(String::from)
        .collect()
}

/// The study file's `[regress]` table: tolerances and distribution-test settings.
///
/// ```toml
/// [regress]
/// abs_tol = 0.0          # every metric without its own [unit of the metric]
/// rel_tol = 1e-9         # every metric without its own [-]
/// alpha = 0.01           # family-wise false-alarm rate of the distribution tests
/// ks_metrics = ["peak_rcf1n", "max_abs_roll_deg"]
/// [regress.tol]
/// min_fz4_n = { abs = 1e-6 }             # the other half (rel) stays the default
/// t_peak_rcf1n_s = { abs = 0.0, rel = 0.0 }
/// ```
/// Flags of `rollsweep regress` beat the file: `--tol M=..`, then `--abs-tol` /
/// `--rel-tol`, then `[regress.tol.M]`, then `abs_tol` / `rel_tol`, then the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RegressSpec {
    /// Absolute tolerance of every metric without its own [unit of the metric].
    /// Default [`DEFAULT_ABS_TOL`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abs_tol: Option<f64>,
    /// Relative tolerance of every metric without its own [-]. Default
    /// [`DEFAULT_REL_TOL`]; raise it for comparisons across platforms or compilers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rel_tol: Option<f64>,
    /// Family-wise false-alarm rate of the distribution tests, in (0, 1). Default
    /// [`DEFAULT_ALPHA`]; lower it for fewer false alarms and less power.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Metrics of the distribution test. Default [`DEFAULT_KS_METRICS`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks_metrics: Option<Vec<String>>,
    /// Per-metric tolerances.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tol: BTreeMap<String, MetricTol>,
}

/// One metric's tolerances; a missing half falls back to the global one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MetricTol {
    /// Absolute tolerance [unit of the metric].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abs: Option<f64>,
    /// Relative tolerance [-].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rel: Option<f64>,
}

/// Checks a tolerance named `key` of `origin`: finite and >= 0 (absent is fine).
pub fn check_tol(origin: &str, key: &str, v: Option<f64>) -> Result<(), StudyError> {
    match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(StudyError::Invalid {
            origin: origin.into(),
            key: key.into(),
            value: x.to_string(),
            reason: "a tolerance must be finite and >= 0".into(),
        }),
        _ => Ok(()),
    }
}

/// Checks a false-alarm rate named `key` of `origin`: in (0, 1) (absent is fine).
pub fn check_alpha(origin: &str, key: &str, a: Option<f64>) -> Result<(), StudyError> {
    match a {
        Some(a) if !(a > 0.0 && a < 1.0) => Err(StudyError::Invalid {
            origin: origin.into(),
            key: key.into(),
            value: a.to_string(),
            reason: "must lie in (0, 1)".into(),
        }),
        _ => Ok(()),
    }
}

/// Checks that `name`, given as `key` of `origin`, is a per-job metric.
pub fn check_metric(origin: &str, key: &str, name: &str) -> Result<(), StudyError> {
    if super::is_job_metric(name) {
        return Ok(());
    }
    Err(StudyError::Invalid {
        origin: origin.into(),
        key: key.into(),
        value: name.into(),
        reason: format!(
            "not a per-job metric; the compared ones are {}",
            key_metrics().join(", ")
        ),
    })
}

impl RegressSpec {
    /// Checks values and metric names.
    pub fn validate(&self, origin: &str) -> Result<(), StudyError> {
        check_tol(origin, "regress.abs_tol", self.abs_tol)?;
        check_tol(origin, "regress.rel_tol", self.rel_tol)?;
        check_alpha(origin, "regress.alpha", self.alpha)?;
        for m in self.ks_metrics.iter().flatten() {
            check_metric(origin, "regress.ks_metrics", m)?;
        }
        for (m, t) in &self.tol {
            check_metric(origin, &format!("regress.tol.{m}"), m)?;
            check_tol(origin, &format!("regress.tol.{m}.abs"), t.abs)?;
            check_tol(origin, &format!("regress.tol.{m}.rel"), t.rel)?;
        }
        Ok(())
    }
}
