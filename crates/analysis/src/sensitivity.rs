//! The report's sensitivity section (`[sensitivity]`): per cell and metric, the indices
//! of sensitivity.parquet as a table and as a bar chart with their 95 % bootstrap
//! intervals (Sobol' S1 and ST side by side, or Morris mu*), the road one bar among
//! the parameters.

use std::collections::BTreeMap;
use std::fmt::Write;

use rollsweep_study::StudyError;
use rollsweep_study::drawn::SENSITIVITY_FILE;
use rollsweep_study::table::{BatchExt, read_parquet};

use crate::finished::Finished;
use crate::plots::Plots;
use crate::svg::{Chart, Layer};
use crate::text::{f4, slug};

/// One row of sensitivity.parquet.
#[derive(Debug, Clone)]
struct Index {
    parameter: String,
    index: String,
    value: Option<f64>,
    lo: Option<f64>,
    hi: Option<f64>,
    n: u64,
}

/// The section, or "" for a study without `[sensitivity]`.
pub(crate) fn sensitivity_section(f: &Finished, plots: &Plots) -> Result<String, StudyError> {
    let Some(spec) = &f.plan.study.sensitivity else {
        return Ok(String::new());
    };
    let path = f.layout.dir().join(SENSITIVITY_FILE);
    if !path.exists() {
        return Ok(String::new());
    }
    // (cell key, metric) -> rows in file order (parameters in the study's order).
    let mut groups: BTreeMap<(u64, String, String), Vec<Index>> = BTreeMap::new();
    for b in read_parquet(&path)? {
        let (cell, key, parameter, metric, index) = (
            b.u64_col("cell")?,
            b.str_col("cell_key")?,
            b.str_col("parameter")?,
            b.str_col("metric")?,
            b.str_col("index")?,
        );
        let (value, lo, hi, n) = (
            b.f64_col("value")?,
            b.f64_col("lo")?,
            b.f64_col("hi")?,
            b.u64_col("n")?,
        );
        for r in 0..b.num_rows() {
            groups
                .entry((
                    cell[r],
                    key[r].clone().unwrap_or_default(),
                    metric[r].clone().unwrap_or_default(),
                ))
                .or_default()
                .push(Index {
                    parameter: parameter[r].clone().unwrap_or_default(),
                    index: index[r].clone().unwrap_or_default(),
                    value: value[r],
                    lo: lo[r],
                    hi: hi[r],
                    n: n[r],
                });
        }
    }
    let morris = spec.method == "morris";
    let shown: &[&str] = if morris { &["mu_star"] } else { &["S1", "ST"] };
    let mut md = String::new();
    let _ = writeln!(md, "### Sensitivity\n");
    let _ = writeln!(
        md,
        "{} Intervals are 95 % percentile bootstraps; `road` is the road realisation as one more parameter group (its seed). A bar without an interval has too few finite outputs; an empty table means the metric never varied.\n",
        if morris {
            "Morris elementary effects: mu* (mean absolute effect, in the metric's unit per unit of the parameter's range) ranks the parameters, sigma says how non-linear or interacting their effect is."
        } else {
            "Sobol' indices: S1 (Saltelli 2010) is the share of the metric's variance a parameter explains alone, ST (Jansen 1999) with all its interactions; ST - S1 is what it does together with the others."
        }
    );
    let name = &f.plan.study.name;
    for ((cell, key, metric), rows) in &groups {
        let params: Vec<String> = rows.iter().fold(Vec::new(), |mut v, r| {
            if !v.contains(&r.parameter) {
                v.push(r.parameter.clone());
            }
            v
        });
        let get = |p: &str, i: &str| rows.iter().find(|r| r.parameter == p && r.index == i);
        let indices: Vec<&str> = rows.iter().fold(Vec::new(), |mut v, r| {
            if !v.contains(&r.index.as_str()) {
                v.push(r.index.as_str());
            }
            v
        });
        let n = rows.iter().map(|r| r.n).max().unwrap_or(0);
        let _ = writeln!(
            md,
            "**`{metric}`**, cell `{key}` ({n} base rows or trajectories)\n"
        );
        let _ = writeln!(
            md,
            "| parameter | {} |",
            indices
                .iter()
                .map(|i| format!("{i} [95 %]"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|".repeat(indices.len()));
        for p in &params {
            let cells: Vec<String> = indices
                .iter()
                .map(|i| match get(p, i) {
                    Some(r) if r.lo.is_some() => {
                        format!("{} [{}, {}]", f4(r.value), f4(r.lo), f4(r.hi))
                    }
                    Some(r) => f4(r.value),
                    None => "-".into(),
                })
                .collect();
            let _ = writeln!(md, "| {p} | {} |", cells.join(" | "));
        }
        md.push('\n');
        // Bars: one series per shown index, side by side at each parameter.
        let width = 0.8 / shown.len() as f64;
        let mut layers = Vec::new();
        for (s, index) in shown.iter().enumerate() {
            let offset = (s as f64 - 0.5 * (shown.len() - 1) as f64) * width;
            let pick = |fld: fn(&Index) -> Option<f64>| -> Vec<f64> {
                params
                    .iter()
                    .map(|p| get(p, index).and_then(fld).unwrap_or(f64::NAN))
                    .collect()
            };
            layers.push(Layer::Bars {
                name: (*index).to_string(),
                x: (0..params.len()).map(|i| i as f64 + offset).collect(),
                y: pick(|r| r.value),
                lo: pick(|r| r.lo),
                hi: pick(|r| r.hi),
                width: 0.9 * width,
            });
        }
        let chart = Chart {
            title: format!("{metric}: sensitivity, {key}"),
            x_label: "parameter".into(),
            y_label: if morris {
                "mu* (95 % bootstrap)".into()
            } else {
                "Sobol' index (95 % bootstrap)".into()
            },
            layers,
            x_tick_labels: params
                .iter()
                .enumerate()
                .map(|(i, p)| (i as f64, p.clone()))
                .collect(),
            ..Chart::default()
        };
        let link = plots.write(
            &format!("{name}-sensitivity-{}-{cell}.svg", slug(metric)),
            &chart.render(),
        )?;
        let _ = writeln!(md, "![sensitivity of {metric}, {key}]({link})\n");
    }
    Ok(md)
}
