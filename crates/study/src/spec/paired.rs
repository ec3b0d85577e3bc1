//! The study file's `[paired]` table: which cells are compared on the same roads (the
//! statistics are [`crate::paired`]).
//!
//! ```toml
//! [paired]
//! axis = "tyre"       # the parameter that differs between the two cells of a pair
//! reference = "B"     # its value in the reference cell
//! ```
//!
//! Every cell is compared with the cell that has the same parameters except `axis`,
//! where it has `reference` (the reference cells themselves have no partner). Cells of
//! one study share their road realisations replicate by replicate (the job seed depends
//! on the replicate only), so the pairs are common random numbers.

use serde::{Deserialize, Serialize};

use crate::spec::same_value;

/// The `[paired]` table of a study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairedSpec {
    /// A parameter path of the study (an axis or explicit-cell key, or `label`).
    pub axis: String,
    /// The value of `axis` in the reference cell of every pair.
    pub reference: toml::Value,
}

/// The reference cell of every cell (None for the reference cells themselves), or the
/// key (`axis`, `reference`) and why the `[paired]` table selects none.
pub fn references(
    param_paths: &[String],
    cells: &[(Option<&str>, &[toml::Value])],
    spec: &PairedSpec,
) -> Result<Vec<Option<usize>>, (&'static str, String)> {
    let label = spec.axis == "label";
    let p = param_paths.iter().position(|q| *q == spec.axis);
    if p.is_none() && !label {
        return Err((
            "axis",
            format!(
                "is not one of the study's parameters ({}, label)",
                param_paths.join(", ")
            ),
        ));
    }
    let value = |c: &(Option<&str>, &[toml::Value])| match p {
        Some(p) => c.1[p].clone(),
        None => toml::Value::String(c.0.unwrap_or_default().to_string()),
    };
    // The cell without the paired parameter, as text.
    let rest = |c: &(Option<&str>, &[toml::Value])| {
        let params = (c.1.iter().enumerate())
            .filter(|(i, _)| Some(*i) != p)
            .map(|(_, v)| crate::spec::canonical(v))
            .collect::<Vec<_>>();
        let label = if label { None } else { c.0.map(str::to_string) };
        (label, params)
    };
    let mut refs = std::collections::HashMap::new();
    for (i, c) in cells.iter().enumerate() {
        if same_value(&value(c), &spec.reference) {
            refs.insert(rest(c), i);
        }
    }
    if refs.is_empty() {
        return Err((
            "reference",
            format!(
                "no cell has {} = {}",
                spec.axis,
                match &spec.reference {
                    toml::Value::String(s) => s.clone(),
                    v => v.to_string(),
                }
            ),
        ));
    }
    Ok((cells.iter().enumerate())
        .map(|(i, c)| refs.get(&rest(c)).copied().filter(|&r| r != i))
        .collect())
}
