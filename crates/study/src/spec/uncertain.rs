//! The study file's `[[uncertain]]`, `design` and `[sensitivity]` tables: parameter
//! distributions, how their values are drawn, and which global sensitivity analysis
//! runs over them (the drawing is [`crate::uncertain`], the estimators
//! [`crate::sensitivity`]).
//!
//! ```toml
//! design = "sobol"              # "random" (default), "lhs" or "sobol" (scrambled)
//! [[uncertain]]
//! path = "vehicle.cg_height_m"  # any numeric scenario key
//! dist = "uniform"              # uniform | normal | truncated_normal | lognormal | triangular
//! lo = 0.48                     # parameters in the key's own unit
//! hi = 0.53
//! unit = "m"                    # optional; checked against the model's unit of the key
//! [sensitivity]
//! method = "sobol"              # or "morris"
//! metrics = ["peak_rcf1n", "two_wheel_lift", "peak_rcf3_gt_0.9"]
//! ```
//!
//! Parameters per distribution: `uniform` lo, hi; `normal` mean, sd (optional lo, hi
//! truncate it); `truncated_normal` mean, sd, lo, hi; `lognormal` median, log_sd
//! (optional lo, hi); `triangular` lo, mode, hi. A distribution's support must lie in
//! the model's documented range of the key (crates/model/src/case/range.rs): an
//! unbounded tail (a normal's, a lognormal's) must be truncated with lo/hi inside it,
//! unless the base sets `allow_out_of_range = true`. So no drawn value is ever refused
//! when its job runs.

use serde::{Deserialize, Serialize};

use crate::StudyError;

/// One `[[uncertain]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uncertain {
    /// Dotted scenario key.
    pub path: String,
    /// Distribution name.
    pub dist: String,
    /// Lower bound (uniform, triangular, truncation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lo: Option<f64>,
    /// Upper bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hi: Option<f64>,
    /// Mean of a normal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
    /// Standard deviation of a normal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sd: Option<f64>,
    /// Mode of a triangular distribution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<f64>,
    /// Median of a lognormal (exp of the log's mean).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub median: Option<f64>,
    /// Standard deviation of the log of a lognormal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_sd: Option<f64>,
    /// The key's unit as the user means it (checked against the model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
}

/// A checked distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal(mean, sd), truncated to [lo, hi] (infinite for none).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower truncation.
        lo: f64,
        /// Upper truncation.
        hi: f64,
    },
    /// exp(Normal(ln median, log_sd)), truncated to [lo, hi].
    Lognormal {
        /// Median.
        median: f64,
        /// Standard deviation of the log.
        log_sd: f64,
        /// Lower truncation (0 for none).
        lo: f64,
        /// Upper truncation.
        hi: f64,
    },
    /// Triangular on [lo, hi] with its mode.
    Triangular {
        /// Lower end.
        lo: f64,
        /// Mode.
        mode: f64,
        /// Upper end.
        hi: f64,
    },
}

/// Standard normal CDF.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Standard normal quantile, Wichura (1988) AS 241 PPND16 (relative error about 1e-16).
// The coefficients as published, all their digits.
#[allow(clippy::excessive_precision)]
pub fn normal_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let poly = |c: &[f64], x: f64| c.iter().rev().fold(0.0, |acc, &k| acc * x + k);
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        let a = [
            3.387_132_872_796_366_5,
            133.141_667_891_784_38,
            1_971.590_950_306_551_3,
            13_731.693_765_509_461,
            45_921.953_931_549_87,
            67_265.770_927_008_7,
            33_430.575_583_588_13,
            2_509.080_928_730_122_7,
        ];
        let b = [
            1.0,
            42.313_330_701_600_91,
            687.187_007_492_057_9,
            5_394.196_021_424_751,
            21_213.794_301_586_597,
            39_307.895_800_092_71,
            28_729.085_735_721_943,
            5_226.495_278_852_545,
        ];
        return q * poly(&a, r) / poly(&b, r);
    }
    let r = if q < 0.0 { p } else { 1.0 - p };
    let r = (-r.ln()).sqrt();
    let x = if r <= 5.0 {
        let r = r - 1.6;
        let c = [
            1.423_437_110_749_683_5,
            4.630_337_846_156_546,
            5.769_497_221_460_691,
            3.647_848_324_763_204_5,
            1.270_458_252_452_368_4,
            0.241_780_725_177_450_6,
            0.022_723_844_989_269_184,
            7.745_450_142_783_414e-4,
        ];
        let d = [
            1.0,
            2.053_191_626_637_759,
            1.676_384_830_183_803_8,
            0.689_767_334_985_1,
            0.148_103_976_427_480_08,
            0.015_198_666_563_616_457,
            5.475_938_084_995_345e-4,
            1.050_750_071_644_416_9e-9,
        ];
        poly(&c, r) / poly(&d, r)
    } else {
        let r = r - 5.0;
        let e = [
            6.657_904_643_501_103,
            5.463_784_911_164_114,
            1.784_826_539_917_291_3,
            0.296_560_571_828_504_9,
            0.026_532_189_526_576_124,
            0.001_242_660_947_388_078_4,
            2.711_555_568_743_487_6e-5,
            2.010_334_399_292_288_1e-7,
        ];
        let f = [
            1.0,
            0.599_832_206_555_888,
            0.136_929_880_922_735_8,
            0.014_875_361_290_850_615,
            7.868_691_311_456_133e-4,
            1.846_318_317_510_054_8e-5,
            1.421_511_758_316_446e-7,
            2.044_263_103_389_939_7e-15,
        ];
        poly(&e, r) / poly(&f, r)
    };
    if q < 0.0 { -x } else { x }
}

/// The quantile of a standard normal truncated to [a, b] (standardised) at u in (0, 1),
/// computed on the side of the smaller tail so that a truncation far out keeps its
/// digits.
fn truncated_standard(a: f64, b: f64, u: f64) -> f64 {
    if a > 0.0 {
        // Mirror: the upper tail as a lower one.
        return -truncated_standard(-b, -a, 1.0 - u);
    }
    let (pa, pb) = (normal_cdf(a), normal_cdf(b));
    normal_quantile(pa + u * (pb - pa)).clamp(a, b)
}

impl Distribution {
    /// The value at probability `u` in (0, 1) (the inverse CDF).
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            Self::Uniform { lo, hi } => lo + u * (hi - lo),
            Self::Normal { mean, sd, lo, hi } => {
                mean + sd * truncated_standard((lo - mean) / sd, (hi - mean) / sd, u)
            }
            Self::Lognormal {
                median,
                log_sd,
                lo,
                hi,
            } => {
                let m = median.ln();
                let z = truncated_standard((lo.ln() - m) / log_sd, (hi.ln() - m) / log_sd, u);
                (m + log_sd * z).exp().clamp(lo, hi)
            }
            Self::Triangular { lo, mode, hi } => {
                let f = (mode - lo) / (hi - lo);
                if u < f {
                    lo + (u * (hi - lo) * (mode - lo)).sqrt()
                } else {
                    hi - ((1.0 - u) * (hi - lo) * (hi - mode)).sqrt()
                }
            }
        }
    }

    /// The smallest and largest value the distribution can take.
    pub fn support(&self) -> (f64, f64) {
        match *self {
            Self::Uniform { lo, hi }
            | Self::Normal { lo, hi, .. }
            | Self::Lognormal { lo, hi, .. }
            | Self::Triangular { lo, hi, .. } => (lo, hi),
        }
    }

    /// The median (a representative value, e.g. to check that the key takes numbers).
    pub fn median(&self) -> f64 {
        self.quantile(0.5)
    }
}

/// The distribution names, for messages.
pub const DISTRIBUTIONS: &str = "uniform, normal, truncated_normal, lognormal, triangular";

impl Uncertain {
    /// The checked distribution; `at` names the table (`uncertain[2]`) in errors.
    pub fn distribution(&self, origin: &str, at: &str) -> Result<Distribution, StudyError> {
        let bad = |key: &str, value: String, reason: String| StudyError::Invalid {
            origin: origin.into(),
            key: format!("{at}.{key}"),
            value,
            reason,
        };
        let given = [
            ("lo", self.lo),
            ("hi", self.hi),
            ("mean", self.mean),
            ("sd", self.sd),
            ("mode", self.mode),
            ("median", self.median),
            ("log_sd", self.log_sd),
        ];
        let (required, optional): (&[&str], &[&str]) = match self.dist.as_str() {
            "uniform" => (&["lo", "hi"], &[]),
            "normal" => (&["mean", "sd"], &["lo", "hi"]),
            "truncated_normal" => (&["mean", "sd", "lo", "hi"], &[]),
            "lognormal" => (&["median", "log_sd"], &["lo", "hi"]),
            "triangular" => (&["lo", "mode", "hi"], &[]),
            other => {
                return Err(bad(
                    "dist",
                    format!("{other:?}"),
                    format!("not a distribution; one of {DISTRIBUTIONS}"),
                ));
            }
        };
        for (key, v) in given {
            match v {
                Some(x) if !required.contains(&key) && !optional.contains(&key) => {
                    return Err(bad(
                        key,
                        x.to_string(),
                        format!(
                            "is not a parameter of a {} distribution (it takes {})",
                            self.dist,
                            required
                                .iter()
                                .chain(optional)
                                .copied()
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
                Some(x) if !x.is_finite() => {
                    return Err(bad(key, x.to_string(), "must be finite".into()));
                }
                None if required.contains(&key) => {
                    return Err(bad(
                        key,
                        "(absent)".into(),
                        format!("a {} distribution needs {}", self.dist, required.join(", ")),
                    ));
                }
                _ => {}
            }
        }
        let g = |v: Option<f64>| v.unwrap_or(f64::NAN);
        let (lo, hi) = (g(self.lo), g(self.hi));
        let ordered = |lo: f64, hi: f64| -> Result<(), StudyError> {
            if lo < hi {
                Ok(())
            } else {
                Err(bad(
                    "hi",
                    hi.to_string(),
                    format!("must be above lo = {lo}"),
                ))
            }
        };
        let positive = |key: &str, v: f64| -> Result<(), StudyError> {
            if v > 0.0 {
                Ok(())
            } else {
                Err(bad(key, v.to_string(), "must be > 0".into()))
            }
        };
        let d = match self.dist.as_str() {
            "uniform" => {
                ordered(lo, hi)?;
                Distribution::Uniform { lo, hi }
            }
            "normal" | "truncated_normal" => {
                positive("sd", g(self.sd))?;
                let (lo, hi) = (
                    self.lo.unwrap_or(f64::NEG_INFINITY),
                    self.hi.unwrap_or(f64::INFINITY),
                );
                ordered(lo, hi)?;
                Distribution::Normal {
                    mean: g(self.mean),
                    sd: g(self.sd),
                    lo,
                    hi,
                }
            }
            "lognormal" => {
                positive("median", g(self.median))?;
                positive("log_sd", g(self.log_sd))?;
                let (lo, hi) = (self.lo.unwrap_or(0.0), self.hi.unwrap_or(f64::INFINITY));
                if lo < 0.0 {
                    return Err(bad("lo", lo.to_string(), "a lognormal is positive".into()));
                }
                ordered(lo, hi)?;
                Distribution::Lognormal {
                    median: g(self.median),
                    log_sd: g(self.log_sd),
                    lo,
                    hi,
                }
            }
            _ => {
                let mode = g(self.mode);
                ordered(lo, hi)?;
                if !(lo..=hi).contains(&mode) {
                    return Err(bad(
                        "mode",
                        mode.to_string(),
                        format!("must lie in [lo, hi] = [{lo}, {hi}]"),
                    ));
                }
                Distribution::Triangular { lo, mode, hi }
            }
        };
        Ok(d)
    }

    /// Checks the distribution's support against the model's range of the key (when it
    /// has one) and the unit as written.
    pub fn check_range(
        &self,
        d: &Distribution,
        allow_out_of_range: bool,
        origin: &str,
        at: &str,
    ) -> Result<(), StudyError> {
        let Some(r) = rollsweep_model::range::range(&self.path) else {
            return Ok(());
        };
        if let Some(u) = &self.unit
            && u != r.unit
        {
            return Err(StudyError::Invalid {
                origin: origin.into(),
                key: format!("{at}.unit"),
                value: format!("{u:?}"),
                reason: format!("{} is in {:?}", self.path, r.unit),
            });
        }
        if allow_out_of_range {
            return Ok(());
        }
        let (lo, hi) = d.support();
        if lo >= r.lo && hi <= r.hi {
            return Ok(());
        }
        let tail = if lo.is_infinite() || hi.is_infinite() || (lo == 0.0 && r.lo > 0.0) {
            " (its tail is unbounded: truncate it with lo and hi inside the range, or use truncated_normal)"
        } else {
            ""
        };
        Err(StudyError::Invalid {
            origin: origin.into(),
            key: format!("{at}.dist"),
            value: format!("{} on [{lo}, {hi}]", self.dist),
            reason: format!(
                "its support leaves the model's range of {} [{}, {}] {}{tail}; set allow_out_of_range = true in [base] to draw outside it anyway",
                self.path, r.lo, r.hi, r.unit
            ),
        })
    }
}

/// How the uncertain values are drawn: a point set, or an external design file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DesignSpec {
    /// `design = "random" | "lhs" | "sobol"`.
    Points(String),
    /// `[design] file = "points.csv"`: one row per replicate, a column per scenario key.
    File {
        /// The CSV file, relative to the study file's folder.
        file: String,
        /// Its content, read by the planner and kept in the study (so the study id
        /// covers it, and a run folder's lock re-plans without the file).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        points: Option<DesignTable>,
    },
}

/// An external design as read: scenario keys, rows of their values, and the road
/// seeds of an optional `seed` column.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignTable {
    /// Scenario keys.
    pub columns: Vec<String>,
    /// Rows of values, one per job of a cell.
    pub rows: Vec<Vec<f64>>,
    /// Road seeds, one per row.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
}

/// The point sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointSet {
    /// Independent uniforms (SplitMix64 of study seed, replicate and dimension).
    Random,
    /// Latin hypercube over the replicates.
    Lhs,
    /// Owen-scrambled Sobol' points.
    Sobol,
}

impl DesignSpec {
    /// The point set (None for a file).
    pub fn points(&self, origin: &str) -> Result<Option<PointSet>, StudyError> {
        match self {
            Self::File { .. } => Ok(None),
            Self::Points(s) => match s.as_str() {
                "random" => Ok(Some(PointSet::Random)),
                "lhs" => Ok(Some(PointSet::Lhs)),
                "sobol" => Ok(Some(PointSet::Sobol)),
                other => Err(StudyError::Invalid {
                    origin: origin.into(),
                    key: "design".into(),
                    value: format!("{other:?}"),
                    reason: "one of \"random\", \"lhs\", \"sobol\", or a table { file = \"points.csv\" }".into(),
                }),
            },
        }
    }
}

/// The `[sensitivity]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySpec {
    /// "sobol" (first-order and total indices) or "morris" (elementary effects).
    pub method: String,
    /// Per-job figures, `two_wheel_lift`, or events `FIGURE_gt_T` (`peak_rcf3_gt_0.9`).
    pub metrics: Vec<String>,
    /// Bootstrap resamples of the intervals.
    #[serde(default = "default_bootstrap")]
    pub bootstrap: u64,
    /// Morris: grid levels (even, >= 2).
    #[serde(default = "default_levels")]
    pub levels: u32,
    /// Morris: trajectories drawn for Campolongo's selection (0: none; else >=
    /// replicates).
    #[serde(default)]
    pub pool: u64,
}

fn default_bootstrap() -> u64 {
    1000
}
fn default_levels() -> u32 {
    4
}

/// A sensitivity metric: a per-job figure or an event indicator.
#[derive(Debug, Clone, PartialEq)]
pub enum Metric {
    /// A jobs.parquet figure column.
    Figure(String),
    /// 1 when the run lifted two wheels, else 0.
    TwoWheelLift,
    /// 1 when the figure exceeds the threshold.
    Exceeds(String, f64),
}

impl Metric {
    /// Reads `name` (`peak_rcf1n`, `two_wheel_lift`, `peak_rcf3_gt_0.9` or `_gt_0p9`).
    pub fn parse(name: &str) -> Result<Self, String> {
        if name == "two_wheel_lift" {
            return Ok(Self::TwoWheelLift);
        }
        if rollsweep_model::figures::is_figure(name) {
            return Ok(Self::Figure(name.into()));
        }
        if let Some((figure, t)) = name.rsplit_once("_gt_")
            && rollsweep_model::figures::is_figure(figure)
        {
            let t: f64 = t
                .replacen('p', ".", 1)
                .replacen('m', "-", 1)
                .parse()
                .map_err(|_| format!("the threshold {t:?} is not a number"))?;
            return Ok(Self::Exceeds(figure.into(), t));
        }
        Err(format!(
            "not a per-job figure, `two_wheel_lift` or FIGURE_gt_T; figures: {}",
            super::job_metric_names()
        ))
    }
}

impl SensitivitySpec {
    /// Checks the table.
    pub fn validate(&self, origin: &str) -> Result<(), StudyError> {
        let bad = |key: &str, value: String, reason: String| StudyError::Invalid {
            origin: origin.into(),
            key: format!("sensitivity.{key}"),
            value,
            reason,
        };
        if !matches!(self.method.as_str(), "sobol" | "morris") {
            return Err(bad(
                "method",
                format!("{:?}", self.method),
                "one of \"sobol\", \"morris\"".into(),
            ));
        }
        if self.metrics.is_empty() {
            return Err(bad(
                "metrics",
                "[]".into(),
                "name at least one metric".into(),
            ));
        }
        for (i, m) in self.metrics.iter().enumerate() {
            Metric::parse(m).map_err(|r| bad(&format!("metrics[{i}]"), format!("{m:?}"), r))?;
        }
        if !(10..=100_000).contains(&self.bootstrap) {
            return Err(bad(
                "bootstrap",
                self.bootstrap.to_string(),
                "must be in 10..=100000".into(),
            ));
        }
        if self.levels < 2 || self.levels % 2 == 1 || self.levels > 100 {
            return Err(bad(
                "levels",
                self.levels.to_string(),
                "must be even, in 2..=100 (Morris 1991)".into(),
            ));
        }
        if self.pool > 10_000 {
            return Err(bad(
                "pool",
                self.pool.to_string(),
                "must be at most 10000 (the selection compares every pair)".into(),
            ));
        }
        Ok(())
    }
}

/// The file-level checks of `[[uncertain]]`, `design` and `[sensitivity]` (the planner
/// checks what needs the scenario: that a key takes numbers, the design's size).
pub fn validate(study: &super::StudyFile, origin: &str) -> Result<(), StudyError> {
    let bad = |key: String, value: String, reason: &str| StudyError::Invalid {
        origin: origin.into(),
        key,
        value,
        reason: reason.into(),
    };
    let allow = study.base.case.allow_out_of_range;
    for (i, u) in study.uncertain.iter().enumerate() {
        let at = format!("uncertain[{i}]");
        if u.path.is_empty() || u.path.split('.').any(str::is_empty) {
            return Err(bad(
                format!("{at}.path"),
                format!("{:?}", u.path),
                "not a dotted path",
            ));
        }
        if u.path == "seed" {
            return Err(bad(
                format!("{at}.path"),
                "\"seed\"".into(),
                "the road seed is drawn with the replicate; with [sensitivity] the road is a parameter group of its own",
            ));
        }
        if study.uncertain[..i].iter().any(|v| v.path == u.path) {
            return Err(bad(format!("{at}.path"), u.path.clone(), "drawn twice"));
        }
        let on_grid = study.axes.iter().any(|a| a.path == u.path)
            || study.cells.iter().any(|c| c.set.contains_key(&u.path));
        if on_grid {
            return Err(bad(
                format!("{at}.path"),
                u.path.clone(),
                "is also an axis or cell parameter; a key is either gridded or drawn",
            ));
        }
        let d = u.distribution(origin, &at)?;
        u.check_range(&d, allow, origin, &at)?;
    }
    let adaptive = study.risk.as_ref().is_some_and(|r| r.adaptive.is_some());
    let file = matches!(study.design, Some(DesignSpec::File { .. }));
    if let Some(d) = &study.design {
        d.points(origin)?;
        if !file && study.uncertain.is_empty() {
            return Err(bad(
                "design".into(),
                format!("{d:?}"),
                "draws [[uncertain]] parameters, and the study has none",
            ));
        }
        if file && !study.uncertain.is_empty() {
            return Err(bad(
                "design.file".into(),
                format!("{d:?}"),
                "an external design gives the values itself; remove the [[uncertain]] tables",
            ));
        }
    }
    if (file || !study.uncertain.is_empty()) && adaptive {
        return Err(bad(
            "risk.adaptive".into(),
            "(present)".into(),
            "adaptive replicates stop a cell by its own counts, which would cut a design short; drop one of them",
        ));
    }
    if let Some(s) = &study.sensitivity {
        s.validate(origin)?;
        if study.uncertain.is_empty() {
            return Err(bad(
                "sensitivity".into(),
                s.method.clone(),
                "needs [[uncertain]] parameters to rank (an external design is analysed outside, e.g. with SALib)",
            ));
        }
        if s.method == "morris" && study.design.is_some() {
            return Err(bad(
                "design".into(),
                format!("{:?}", study.design),
                "Morris runs its own trajectories; remove `design`",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_quantile_inverts_the_cdf() {
        // Reference quantiles (Abramowitz & Stegun 26.2, to their 10 digits).
        for (p, z) in [
            (0.975, 1.959_963_985),
            (0.5, 0.0),
            (0.1, -1.281_551_566),
            (1e-10, -6.361_340_902),
        ] {
            assert!((normal_quantile(p) - z).abs() < 1e-8, "{p}");
        }
        for p in [1e-300, 1e-12, 0.01, 0.3, 0.77, 1.0 - 1e-9] {
            let z = normal_quantile(p);
            assert!((normal_cdf(z) / p - 1.0).abs() < 1e-12, "{p}");
        }
    }

    fn table(dist: &str, kv: &[(&str, f64)]) -> Uncertain {
        let mut t = toml::Table::new();
        t.insert("path".into(), "vehicle.cg_height_m".into());
        t.insert("dist".into(), dist.into());
        for (k, v) in kv {
            t.insert((*k).into(), (*v).into());
        }
        toml::Value::Table(t).try_into().unwrap()
    }

    /// Each quantile function against its distribution's closed-form CDF.
    #[test]
    fn quantiles_have_the_right_distribution() {
        let cases = [
            table("uniform", &[("lo", 1.0), ("hi", 3.0)]),
            table("normal", &[("mean", 1.0), ("sd", 0.1)]),
            table(
                "truncated_normal",
                &[("mean", 1.0), ("sd", 0.1), ("lo", 1.05), ("hi", 1.3)],
            ),
            table("lognormal", &[("median", 2.0), ("log_sd", 0.2)]),
            table("triangular", &[("lo", 0.0), ("mode", 1.0), ("hi", 4.0)]),
        ];
        for u in &cases {
            let d = u.distribution("t", "uncertain[0]").unwrap();
            for p in [0.01, 0.2, 0.5, 0.9, 0.999] {
                let x = d.quantile(p);
                let cdf = match d {
                    Distribution::Uniform { lo, hi } => (x - lo) / (hi - lo),
                    Distribution::Normal { mean, sd, lo, hi } => {
                        let f = |v: f64| normal_cdf((v - mean) / sd);
                        (f(x) - f(lo)) / (f(hi) - f(lo))
                    }
                    Distribution::Lognormal { median, log_sd, .. } => {
                        normal_cdf((x / median).ln() / log_sd)
                    }
                    Distribution::Triangular { lo, mode, hi } => {
                        if x < mode {
                            (x - lo).powi(2) / ((hi - lo) * (mode - lo))
                        } else {
                            1.0 - (hi - x).powi(2) / ((hi - lo) * (hi - mode))
                        }
                    }
                };
                assert!(
                    (cdf - p).abs() < 1e-12,
                    "{} at {p}: {x} has cdf {cdf}",
                    u.dist
                );
            }
        }
    }

    #[test]
    fn bad_tables_name_their_key() {
        let e = |u: Uncertain| {
            u.distribution("s.toml", "uncertain[0]")
                .unwrap_err()
                .to_string()
        };
        assert!(e(table("uniform", &[("lo", 1.0)])).contains("uncertain[0].hi = (absent)"));
        assert!(e(table("uniform", &[("lo", 1.0), ("hi", 0.5)])).contains("must be above lo"));
        assert!(
            e(table("uniform", &[("lo", 0.0), ("hi", 1.0), ("sd", 1.0)]))
                .contains("uncertain[0].sd = 1: is not a parameter of a uniform")
        );
        assert!(e(table("gamma", &[])).contains("not a distribution"));
        assert!(
            e(table(
                "triangular",
                &[("lo", 0.0), ("mode", 2.0), ("hi", 1.0)]
            ))
            .contains("uncertain[0].mode")
        );
    }

    #[test]
    fn supports_must_lie_in_the_model_range() {
        let check = |u: &Uncertain| {
            let d = u.distribution("s.toml", "uncertain[0]").unwrap();
            u.check_range(&d, false, "s.toml", "uncertain[0]")
        };
        // cg height: [0.2, 2.5] m.
        assert!(check(&table("uniform", &[("lo", 0.48), ("hi", 0.53)])).is_ok());
        let e = check(&table("normal", &[("mean", 0.5), ("sd", 0.01)]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("[0.2, 2.5] m") && e.contains("truncate"), "{e}");
        assert!(
            check(&table(
                "normal",
                &[("mean", 0.5), ("sd", 0.01), ("lo", 0.4), ("hi", 0.6)]
            ))
            .is_ok()
        );
        assert!(check(&table("uniform", &[("lo", 0.1), ("hi", 0.53)])).is_err());
        let mut u = table("uniform", &[("lo", 0.48), ("hi", 0.53)]);
        u.unit = Some("mm".into());
        assert!(
            check(&u)
                .unwrap_err()
                .to_string()
                .contains("uncertain[0].unit")
        );
        // allow_out_of_range lifts the range, not the unit.
        let u = table("normal", &[("mean", 0.5), ("sd", 0.01)]);
        let d = u.distribution("s", "u").unwrap();
        assert!(u.check_range(&d, true, "s", "u").is_ok());
    }

    #[test]
    fn metrics_parse() {
        assert_eq!(Metric::parse("two_wheel_lift"), Ok(Metric::TwoWheelLift));
        assert_eq!(
            Metric::parse("peak_rcf1n"),
            Ok(Metric::Figure("peak_rcf1n".into()))
        );
        assert_eq!(
            Metric::parse("peak_rcf3_gt_0p9"),
            Ok(Metric::Exceeds("peak_rcf3".into(), 0.9))
        );
        assert!(Metric::parse("peak_rcf3_gt_x").is_err());
        assert!(Metric::parse("nonsense").is_err());
    }
}
