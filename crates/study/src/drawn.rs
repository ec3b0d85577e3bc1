//! The study-level side of drawn parameters: a job's own case, the drawn columns of
//! jobs.parquet, sensitivity.parquet and the planner's notes ([`crate::uncertain`] holds
//! the draws themselves, free of the plan).

use std::path::Path;

use rollsweep_model::ResolvedCase;

use crate::StudyError;
use crate::plan::Plan;
use crate::scenario::Scenario;
use crate::uncertain::{Draws, sis_key};

impl Plan {
    /// The scenario and resolved case of `job`: its cell's, or with drawn values set
    /// (the SIS test rerun only when the draws change its inputs).
    pub fn job_case(
        &self,
        cases: &[ResolvedCase],
        job: crate::Job,
    ) -> Result<(Scenario, ResolvedCase), String> {
        let cell = &self.cells[job.cell];
        let Some(d) = &self.draws else {
            return Ok((cell.scenario.clone(), cases[job.cell].clone()));
        };
        let mut s = d
            .scenario(&cell.scenario, job.replicate)
            .map_err(|e| e.to_string())?;
        let own = &cases[job.cell];
        let same_sis =
            sis_key(&s.case).is_some() && sis_key(&s.case) == sis_key(&cell.scenario.case);
        let saved = s.case.manoeuvre.amplitude_deg;
        if same_sis {
            s.case.manoeuvre.amplitude_deg = Some(own.amplitude_deg);
        }
        let mut case = s.case.resolve_on(s.surface()).map_err(|e| e.to_string())?;
        if same_sis {
            case.amplitude_source = own.amplitude_source;
            s.case.manoeuvre.amplitude_deg = saved;
        }
        Ok((s, case))
    }
}

/// The jobs.parquet columns of drawn values (studies with drawn parameters only): one
/// per drawn key (dots as underscores), then for a sensitivity design `design_row`
/// (the base row or trajectory) and `design_matrix` (`A`, `AB_<group>`, `B`; Morris:
/// `start` or the group moved).
pub fn push_drawn_columns(t: &mut crate::Table, d: &Draws, replicates: impl Iterator<Item = u64>) {
    use crate::Values;
    let reps: Vec<u64> = replicates.collect();
    let values: Vec<Vec<f64>> = reps.iter().map(|&r| d.values(r)).collect();
    for (i, path) in d.paths.iter().enumerate() {
        t.push(
            Plan::param_column(path),
            Values::F64(values.iter().map(|v| Some(v[i])).collect()),
        );
    }
    if d.position(0).is_some() {
        let pos: Vec<_> = reps.iter().filter_map(|&r| d.position(r)).collect();
        t.push(
            "design_row",
            Values::U64(pos.iter().map(|p| Some(p.0)).collect()),
        );
        t.push(
            "design_matrix",
            Values::Str(pos.into_iter().map(|p| Some(p.1)).collect()),
        );
    }
}

/// File name of the sensitivity indices in a finished study's folder.
pub const SENSITIVITY_FILE: &str = "sensitivity.parquet";

/// One metric's per-job values of every cell, in replicate order, from jobs.parquet:
/// NaN for a job that failed or diverged (its base row or trajectory is left out).
fn metric_values(
    plan: &Plan,
    jobs: &Path,
    metric: &crate::spec::uncertain::Metric,
) -> Result<Vec<Vec<f64>>, StudyError> {
    use crate::spec::uncertain::Metric;
    use crate::table::BatchExt;
    let per_cell = plan.draws.as_ref().map_or(0, |d| d.jobs_per_cell) as usize;
    let mut y = vec![vec![f64::NAN; per_cell]; plan.cells.len()];
    for b in crate::table::read_parquet(jobs)? {
        let cols = || -> Result<_, StudyError> {
            let figure = match metric {
                Metric::Figure(f) | Metric::Exceeds(f, _) => Some(b.f64_col(f)?),
                Metric::TwoWheelLift => None,
            };
            Ok((
                b.u64_col("cell")?,
                b.u64_col("replicate")?,
                b.str_col("status")?,
                b.bool_col("two_wheel_lift")?,
                figure,
            ))
        };
        let (cell, rep, status, lift, figure) = cols().map_err(|e| e.in_file(jobs))?;
        for r in 0..b.num_rows() {
            let ok = matches!(status[r].as_deref(), Some("ok" | "stopped_at_lift_off"));
            let f = figure.as_ref().and_then(|f| f[r]);
            let v = match (ok, metric) {
                (false, _) => None,
                (true, Metric::Figure(_)) => f,
                (true, Metric::Exceeds(_, t)) => f.map(|x| f64::from(u8::from(x > *t))),
                (true, Metric::TwoWheelLift) => lift[r].map(|l| f64::from(u8::from(l))),
            };
            if let Some(slot) = y
                .get_mut(cell[r] as usize)
                .and_then(|c| c.get_mut(rep[r] as usize))
            {
                *slot = v.unwrap_or(f64::NAN);
            }
        }
    }
    Ok(y)
}

/// Writes `sensitivity.parquet` of a finished study with `[sensitivity]` from its
/// jobs.parquet; returns the file and its rows (None without `[sensitivity]`).
///
/// Columns: cell, cell_key, parameter (a drawn key or `road`), metric, index (`S1`,
/// `ST`; Morris: `mu_star`, `mu`, `sigma`), value, lo, hi (95 % bootstrap; null for mu
/// and sigma), n (base rows or trajectories used).
pub fn write_sensitivity(
    plan: &Plan,
    dir: &Path,
) -> Result<Option<(std::path::PathBuf, u64)>, StudyError> {
    use crate::Values;
    use crate::spec::uncertain::Metric;
    let (Some(spec), Some(d)) = (&plan.study.sensitivity, &plan.draws) else {
        return Ok(None);
    };
    let jobs = crate::store::Layout::new(dir).jobs();
    let groups = d.groups();
    let k = groups.len();
    type Row = (
        usize,
        String,
        String,
        &'static str,
        f64,
        Option<f64>,
        Option<f64>,
        u64,
    );
    let mut out: Vec<Row> = Vec::new();
    for name in &spec.metrics {
        let metric = Metric::parse(name).map_err(|reason| StudyError::Invalid {
            origin: plan.origin.clone(),
            key: "sensitivity.metrics".into(),
            value: name.clone(),
            reason,
        })?;
        let y = metric_values(plan, &jobs, &metric)?;
        for (c, y) in y.iter().enumerate() {
            // The bootstrap seed: the study's, so the intervals are reproducible.
            let seed = plan.study.seed ^ crate::seed::mix(c as u64);
            let mut push = |g: usize,
                            index: &'static str,
                            v: f64,
                            lo: Option<f64>,
                            hi: Option<f64>,
                            n: usize| {
                out.push((
                    c,
                    groups[g].clone(),
                    name.clone(),
                    index,
                    v,
                    lo,
                    hi,
                    n as u64,
                ));
            };
            if let Some(t) = d.trajectories() {
                let Some(m) =
                    crate::sensitivity::morris_indices(t, y, spec.bootstrap as usize, seed)
                else {
                    // No complete trajectory: the indices are undefined (null), not absent.
                    for g in 0..k {
                        push(g, "mu_star", f64::NAN, None, None, 0);
                    }
                    continue;
                };
                {
                    for g in 0..k {
                        let e = m.mu_star[g];
                        push(
                            g,
                            "mu_star",
                            e.value,
                            Some(e.lo),
                            Some(e.hi),
                            m.trajectories,
                        );
                        push(g, "mu", m.mu[g], None, None, m.trajectories);
                        push(g, "sigma", m.sigma[g], None, None, m.trajectories);
                    }
                }
            } else if let Some(s) =
                crate::sensitivity::sobol_indices(y, k, spec.bootstrap as usize, seed)
            {
                for g in 0..k {
                    for (index, e) in [("S1", s.first[g]), ("ST", s.total[g])] {
                        push(g, index, e.value, Some(e.lo), Some(e.hi), s.rows);
                    }
                }
            } else {
                // The metric does not vary (e.g. no run lifted a wheel): the indices are
                // undefined, written as nulls.
                for g in 0..k {
                    for index in ["S1", "ST"] {
                        push(g, index, f64::NAN, None, None, 0);
                    }
                }
            }
        }
    }
    let finite = |v: f64| Some(v).filter(|v| v.is_finite());
    let mut t = crate::Table::default();
    t.push(
        "cell",
        Values::U64(out.iter().map(|r| Some(r.0 as u64)).collect()),
    );
    t.push(
        "cell_key",
        Values::Str(
            out.iter()
                .map(|r| Some(plan.cells[r.0].key.clone()))
                .collect(),
        ),
    );
    t.push(
        "parameter",
        Values::Str(out.iter().map(|r| Some(r.1.clone())).collect()),
    );
    t.push(
        "metric",
        Values::Str(out.iter().map(|r| Some(r.2.clone())).collect()),
    );
    t.push(
        "index",
        Values::Str(out.iter().map(|r| Some(r.3.to_string())).collect()),
    );
    t.push(
        "value",
        Values::F64(out.iter().map(|r| finite(r.4)).collect()),
    );
    t.push(
        "lo",
        Values::F64(out.iter().map(|r| r.5.and_then(finite)).collect()),
    );
    t.push(
        "hi",
        Values::F64(out.iter().map(|r| r.6.and_then(finite)).collect()),
    );
    t.push("n", Values::U64(out.iter().map(|r| Some(r.7)).collect()));
    let path = dir.join(SENSITIVITY_FILE);
    t.write_parquet(&path)?;
    Ok(Some((path, out.len() as u64)))
}
