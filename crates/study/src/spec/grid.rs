//! Grid expressions of a study file: value ranges, zipped axes and `exclude` filters.
//!
//! ```toml
//! [[axis]]
//! path = "speed_kmh"
//! values = { from = 20, to = 120, step = 10 }   # 20, 30, .., 120 (end included)
//! [[axis]]
//! zip = ["speed_kmh", "manoeuvre.amplitude_deg"] # varied together, one row per value
//! values = [[54.0, 200.0], [72.0, 180.0]]
//! exclude = [{ tyre = "A", "road.class" = "D" }] # (top level) drop the cells matching all keys
//! ```
//!
//! A range is shorthand for its list: it is expanded when the file is read, so a study
//! written with a range has the id of the same study written with the list. Values are
//! `from + i step` rounded to the decimals of `from` and `step` (so `0.1` steps give
//! `0.3`, not `0.30000000000000004`); integers stay integers. The end is included when
//! `(to - from) / step` is a whole number to 1e-9 of itself; any other step is refused,
//! as are a step <= 0, `to < from` and more than [`MAX_CELLS`] values.

use serde::Deserialize;

use crate::spec::{Axis, same_value};

/// The most cells a plan may hold: each is planned (its scenario built and checked) and
/// held in memory, about 1 kB and 2 us of one core apiece (re-exported by the planner).
pub const MAX_CELLS: u64 = 1_000_000;

/// Reads an axis's `values`: a list, or a range `{ from, to, step }` expanded to one.
pub fn deserialize_values<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Vec<toml::Value>, D::Error> {
    use serde::de::Error;
    match toml::Value::deserialize(d)? {
        toml::Value::Array(a) => Ok(a),
        toml::Value::Table(t) => expand_range(&t).map_err(D::Error::custom),
        other => Err(D::Error::custom(format!(
            "values = {other}: expected a list or {{ from = .., to = .., step = .. }}"
        ))),
    }
}

/// The list of a range table `{ from, to, step }` (see the module docs).
pub fn expand_range(t: &toml::Table) -> Result<Vec<toml::Value>, String> {
    let shown = toml::Value::Table(t.clone());
    let num = |key: &str| -> Result<(f64, bool), String> {
        match t.get(key) {
            Some(toml::Value::Integer(i)) => Ok((*i as f64, true)),
            Some(toml::Value::Float(x)) if x.is_finite() => Ok((*x, false)),
            Some(other) => Err(format!(
                "values = {shown}: `{key}` = {other} is not a finite number"
            )),
            None => Err(format!("values = {shown}: needs `from`, `to` and `step`")),
        }
    };
    if let Some(k) = t
        .keys()
        .find(|k| !["from", "to", "step"].contains(&k.as_str()))
    {
        return Err(format!(
            "values = {shown}: unknown key `{k}` (a range has from, to, step)"
        ));
    }
    let ((from, fi), (to, ti), (step, si)) = (num("from")?, num("to")?, num("step")?);
    if step <= 0.0 {
        return Err(format!("values = {shown}: step must be > 0"));
    }
    if to < from {
        return Err(format!("values = {shown}: to must be >= from"));
    }
    let n = (to - from) / step;
    if n + 1.0 > MAX_CELLS as f64 {
        return Err(format!(
            "values = {shown}: {:.0} values, more than a plan's {MAX_CELLS} cells",
            n.floor() + 1.0
        ));
    }
    if (n - n.round()).abs() > 1e-9 * n.max(1.0) {
        return Err(format!(
            "values = {shown}: the step does not fit: (to - from) / step = {n}, not a whole number"
        ));
    }
    let count = n.round() as u64 + 1;
    if fi && ti && si {
        let (f, s) = (from as i64, step as i64);
        return Ok((0..count as i64)
            .map(|i| toml::Value::Integer(f + i * s))
            .collect());
    }
    let digits = decimals(from).max(decimals(step));
    Ok((0..count)
        .map(|i| {
            let x = from + i as f64 * step;
            toml::Value::Float(format!("{x:.digits$}").parse().unwrap_or(x))
        })
        .collect())
}

/// The fewest decimals (<= 15) that print `x` back as itself.
fn decimals(x: f64) -> usize {
    (0..15)
        .find(|&d| format!("{x:.d$}").parse::<f64>() == Ok(x))
        .unwrap_or(15)
}

/// The paths an axis sets: its `path`, or its `zip` paths.
pub fn axis_paths(a: &Axis) -> Vec<&str> {
    if a.zip.is_empty() {
        vec![a.path.as_str()]
    } else {
        a.zip.iter().map(String::as_str).collect()
    }
}

/// The (path, value) pairs of value `k` of axis `a` (a zipped axis's row `k`).
pub fn assignments(a: &Axis, k: usize) -> Vec<(&str, &toml::Value)> {
    match (&a.values[k], a.zip.is_empty()) {
        (toml::Value::Array(row), false) => a.zip.iter().map(String::as_str).zip(row).collect(),
        (v, _) => vec![(a.path.as_str(), v)],
    }
}

/// Checks axis `i`'s shape: `path` or `zip` (not both), and a zipped axis's rows as
/// long as its paths. Errors are (key, value, reason).
pub fn check_axis(i: usize, a: &Axis) -> Result<(), (String, String, String)> {
    match (a.path.is_empty(), a.zip.is_empty()) {
        (true, true) => Err((
            format!("axis[{i}]"),
            "{}".into(),
            "needs `path` (one parameter) or `zip` (parameters varied together)".into(),
        )),
        (false, false) => Err((
            format!("axis[{i}].zip"),
            format!("{:?}", a.zip),
            "give `path` or `zip`, not both".into(),
        )),
        (false, true) => Ok(()),
        (true, false) => {
            if a.zip.len() < 2 {
                return Err((
                    format!("axis[{i}].zip"),
                    format!("{:?}", a.zip),
                    "zips at least two paths (one path is `path`)".into(),
                ));
            }
            for (j, v) in a.values.iter().enumerate() {
                let fits = v.as_array().is_some_and(|r| r.len() == a.zip.len());
                if !fits {
                    return Err((
                        format!("axis[{i}].values[{j}]"),
                        v.to_string(),
                        format!("must be a list of {} values, one per zip path", a.zip.len()),
                    ));
                }
            }
            Ok(())
        }
    }
}

/// Whether a cell with parameter values `params` (at `paths`, plus its `label`) is
/// matched by an `exclude` entry (every key of it equal).
pub fn matches(
    entry: &toml::Table,
    paths: &[String],
    params: &[toml::Value],
    label: Option<&str>,
) -> bool {
    entry.iter().all(|(k, v)| match k.as_str() {
        "label" => label.is_some_and(|l| v.as_str() == Some(l)),
        _ => paths
            .iter()
            .position(|p| p == k)
            .is_some_and(|i| same_value(&params[i], v)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn range(text: &str) -> Result<Vec<toml::Value>, String> {
        let t: toml::Table = toml::from_str(text).unwrap();
        expand_range(&t)
    }

    #[test]
    fn ranges_include_their_end_and_round_float_steps() {
        let v = range("from = 20\nto = 120\nstep = 10").unwrap();
        assert_eq!(v.len(), 11);
        assert_eq!(
            (v[0].as_integer(), v[10].as_integer()),
            (Some(20), Some(120))
        );
        let v = range("from = 0.0\nto = 1.0\nstep = 0.1").unwrap();
        assert_eq!(v.len(), 11);
        assert_eq!(v[3].as_float(), Some(0.3));
        assert_eq!(v[10].as_float(), Some(1.0));
        assert_eq!(range("from = 5\nto = 5\nstep = 1").unwrap().len(), 1);
        for bad in [
            "from = 0\nto = 1\nstep = 0.3",
            "from = 0\nto = 1\nstep = 0",
            "from = 0\nto = 1\nstep = -0.5",
            "from = 2\nto = 1\nstep = 1",
            "from = 0\nto = 1e9\nstep = 1e-3",
            "from = 0\nto = 1\nstep = 0.5\nstop = 3",
            "from = 0\nto = 1",
        ] {
            assert!(range(bad).is_err(), "{bad}");
        }
    }
}
