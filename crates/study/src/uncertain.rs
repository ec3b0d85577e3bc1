//! Uncertain parameters in a study: which values every job draws, its scenario and
//! resolved case, and the sensitivity indices of the finished jobs.
//!
//! A job's values are a pure function of the study seed and its replicate, so they are
//! the same at any thread count and across resume. Replicate r of every cell draws the
//! same point (common random numbers across the grid, as for the road seed).
//!
//! - Plain designs (`design = "random" | "lhs" | "sobol"` without `[sensitivity]`):
//!   replicate r takes point r of the set; the road seed is the usual job seed.
//! - `[sensitivity] method = "sobol"`: `replicates` = N base rows; every base row runs
//!   A, AB_1..AB_G, B (SALib's `calc_second_order = False` order), G groups = the
//!   parameters, then the road when a cell is on an ISO road. The road's "coordinate"
//!   is its seed: A's and B's rows have a realisation of their own, AB_road takes B's.
//! - `method = "morris"`: `replicates` = r trajectories of G + 1 points; a step of the
//!   road moves to a new realisation.
//! - `[design] file`: one row per job, values as written.
//!
//! The handwheel amplitude of the NHTSA rule follows each drawn vehicle: a job whose
//! drawn values change the vehicle, tyre or SIS rule runs its own SIS test (about the
//! cost of a short run); one whose draws leave them alone (a road key, the speed,
//! `vehicle.cg_height_m`, which enters only the criteria) reuses its cell's amplitude.

use std::path::Path;

use rollsweep_model::Case;

use crate::StudyError;
use crate::design::{
    LatinHypercube, Trajectory, morris_trajectories, random_unit, scrambled_sobol,
};
use crate::scenario::Scenario;
use crate::seed::job_seed;
use crate::spec::StudyFile;
use crate::spec::uncertain::{DesignSpec, Distribution, PointSet};

/// Stream of the road seeds of a sensitivity design.
pub const DESIGN_ROAD_STREAM: u64 = 0x4453_4E52; // "DSNR"

/// Name of the road's parameter group.
pub const ROAD_GROUP: &str = "road";

/// Parameters that enter the rollover criteria (RCF1, RCF2) but no equation of motion,
/// and so no tyre load, state or SIS amplitude (docs/model.md; tested in
/// tests/model): varying them rescales the criteria only.
pub const CRITERIA_ONLY: &[&str] = &["vehicle.cg_height_m"];

/// How a study's points are laid out.
#[derive(Debug, Clone)]
enum Layout {
    /// Point r of a set in K dimensions.
    Plain(Points),
    /// N base rows of G + 2 jobs; the set has 2G dimensions.
    Sobol(Points),
    /// Morris trajectories of G + 1 jobs.
    Morris(Vec<Trajectory>),
    /// Rows of an external file, and the road seeds it gives.
    File(Vec<Vec<f64>>, Option<Vec<u64>>),
}

#[derive(Debug, Clone)]
enum Points {
    Random,
    Lhs(LatinHypercube),
    Sobol,
}

impl Points {
    fn new(set: PointSet, seed: u64, n: u64, dims: usize) -> Self {
        match set {
            PointSet::Random => Self::Random,
            PointSet::Lhs => Self::Lhs(LatinHypercube::new(seed, n, dims)),
            PointSet::Sobol => Self::Sobol,
        }
    }

    fn at(&self, seed: u64, index: u64, dim: usize) -> f64 {
        match self {
            Self::Random => random_unit(seed, index, dim),
            Self::Lhs(l) => l.point(index, dim),
            Self::Sobol => scrambled_sobol(seed, index, dim),
        }
    }
}

/// The drawn parameters of a study.
#[derive(Debug, Clone)]
pub struct Draws {
    /// Drawn scenario keys, in order (the jobs.parquet columns).
    pub paths: Vec<String>,
    dists: Vec<Distribution>,
    layout: Layout,
    /// A road group (sensitivity designs on ISO roads).
    pub road_group: bool,
    seed: u64,
    /// Jobs per cell.
    pub jobs_per_cell: u64,
}

fn invalid(origin: &str, key: &str, value: String, reason: String) -> StudyError {
    StudyError::Invalid {
        origin: origin.into(),
        key: key.into(),
        value,
        reason,
    }
}

impl Draws {
    /// The draws of `study` (None without `[[uncertain]]` or a design file): checks
    /// that every key takes a number, and gives every cell its jobs. A design file is
    /// read relative to the folder of `origin` and embedded in the study, so the study
    /// id covers its content and a lock re-plans without it.
    pub fn plan(
        study: &mut StudyFile,
        origin: &str,
        iso: bool,
    ) -> Result<Option<Self>, StudyError> {
        let (paths, dists, layout, road_group) = match &mut study.design {
            Some(DesignSpec::File { file, points }) => {
                if points.is_none() {
                    let dir = Path::new(origin).parent().unwrap_or(Path::new("."));
                    *points = Some(read_design(&dir.join(&*file), file)?);
                }
                let t = points.clone().unwrap_or_default();
                (t.columns, Vec::new(), Layout::File(t.rows, t.seeds), false)
            }
            _ if study.uncertain.is_empty() => return Ok(None),
            design => {
                let set = match design {
                    Some(d) => d.points(origin)?.unwrap_or(PointSet::Random),
                    None => PointSet::Random,
                };
                let paths: Vec<String> = study.uncertain.iter().map(|u| u.path.clone()).collect();
                let dists = study
                    .uncertain
                    .iter()
                    .enumerate()
                    .map(|(i, u)| u.distribution(origin, &format!("uncertain[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                let n = study.replicates;
                let (layout, road) = match study.sensitivity.as_ref().map(|s| s.method.as_str()) {
                    None => {
                        check_dims(origin, paths.len(), set)?;
                        (
                            Layout::Plain(Points::new(set, study.seed, n, paths.len())),
                            false,
                        )
                    }
                    Some("morris") => {
                        let s = study.sensitivity.as_ref().map(|s| (s.levels, s.pool));
                        let (levels, pool) = s.unwrap_or((4, 0));
                        if pool != 0 && pool < n {
                            return Err(invalid(
                                origin,
                                "sensitivity.pool",
                                pool.to_string(),
                                format!(
                                    "must be 0 or at least replicates = {n} (the trajectories kept)"
                                ),
                            ));
                        }
                        for (i, d) in dists.iter().enumerate() {
                            let (lo, hi) = d.support();
                            if !(lo.is_finite() && hi.is_finite()) {
                                return Err(invalid(
                                    origin,
                                    &format!("uncertain[{i}].dist"),
                                    study.uncertain[i].dist.clone(),
                                    "Morris steps to the ends of the support, so it needs a bounded one: give lo and hi".into(),
                                ));
                            }
                        }
                        let g = paths.len() + usize::from(iso);
                        let t =
                            morris_trajectories(study.seed, n as usize, pool as usize, g, levels);
                        (Layout::Morris(t), iso)
                    }
                    Some(_) => {
                        let g = paths.len() + usize::from(iso);
                        check_dims(origin, 2 * g, set)?;
                        (Layout::Sobol(Points::new(set, study.seed, n, 2 * g)), iso)
                    }
                };
                (paths, dists, layout, road)
            }
        };
        let g = paths.len() + usize::from(road_group);
        let jobs_per_cell = match &layout {
            Layout::Plain(_) => study.replicates,
            Layout::Sobol(_) => study.replicates * (g as u64 + 2),
            Layout::Morris(t) => t.len() as u64 * (g as u64 + 1),
            Layout::File(rows, _) => rows.len() as u64,
        };
        let draws = Self {
            paths,
            dists,
            layout,
            road_group,
            seed: study.seed,
            jobs_per_cell,
        };
        draws.check_keys(study, origin)?;
        Ok(Some(draws))
    }

    /// Every drawn key takes a number: the base scenario with the first job's values
    /// (every row of a design file, whose values are checked against the model's
    /// ranges here, before anything runs).
    fn check_keys(&self, study: &StudyFile, origin: &str) -> Result<(), StudyError> {
        let rows = match &self.layout {
            Layout::File(rows, _) => rows.len() as u64,
            _ => 1,
        };
        for r in 0..rows {
            let s = self.scenario(&study.base, r).map_err(|e| match e {
                StudyError::Parse { message, .. } => StudyError::Parse {
                    origin: origin.into(),
                    message: format!("drawn values of replicate {r}: {message}"),
                },
                other => other,
            })?;
            if !s.case.allow_out_of_range
                && let Err(e) = rollsweep_model::range::check(&s.case)
            {
                return Err(StudyError::Parse {
                    origin: origin.into(),
                    message: format!("design row {r}: {e}"),
                });
            }
        }
        Ok(())
    }

    /// Parameter groups: the drawn keys, then `road` when it is one.
    pub fn groups(&self) -> Vec<String> {
        let mut g = self.paths.clone();
        if self.road_group {
            g.push(ROAD_GROUP.into());
        }
        g
    }

    /// The unit-hypercube coordinates of replicate r's groups.
    fn unit(&self, r: u64) -> Vec<f64> {
        let g = self.groups().len();
        match &self.layout {
            Layout::Plain(p) => (0..g).map(|d| p.at(self.seed, r, d)).collect(),
            Layout::Sobol(p) => {
                let (j, m) = (r / (g as u64 + 2), (r % (g as u64 + 2)) as usize);
                (0..g)
                    .map(|i| {
                        crate::sensitivity::saltelli_coordinate(m, i, g, |c| p.at(self.seed, j, c))
                    })
                    .collect()
            }
            Layout::Morris(t) => {
                let (j, s) = (r / (g as u64 + 1), (r % (g as u64 + 1)) as usize);
                t[j as usize].points[s].clone()
            }
            Layout::File(..) => Vec::new(),
        }
    }

    /// The drawn values of replicate r, one per path.
    pub fn values(&self, r: u64) -> Vec<f64> {
        if let Layout::File(rows, _) = &self.layout {
            return rows[r as usize].clone();
        }
        let u = self.unit(r);
        self.dists
            .iter()
            .zip(&u)
            .map(|(d, &u)| d.quantile(u))
            .collect()
    }

    /// The road seed of replicate r when the design sets it (sensitivity designs,
    /// files with a `seed` column); None: the study's usual job seed.
    pub fn road_seed(&self, r: u64) -> Option<u64> {
        let g = self.groups().len() as u64;
        match &self.layout {
            Layout::Plain(_) => None,
            Layout::File(_, seeds) => seeds.as_ref().map(|s| s[r as usize]),
            Layout::Sobol(_) => {
                let (j, m) = (r / (g + 2), r % (g + 2));
                // A's realisation, or B's for AB_road (the last AB) and B.
                let from_b = self.road_group && m >= g;
                Some(job_seed(
                    self.seed,
                    2 * j + u64::from(from_b),
                    DESIGN_ROAD_STREAM,
                ))
            }
            Layout::Morris(t) => {
                let (j, s) = (r / (g + 1), (r % (g + 1)) as usize);
                let road = g as usize - 1;
                let moved = self.road_group && t[j as usize].moved[..s].contains(&road);
                Some(job_seed(
                    self.seed,
                    2 * j + u64::from(moved),
                    DESIGN_ROAD_STREAM,
                ))
            }
        }
    }

    /// Where replicate r sits in a sensitivity design: its base row (trajectory) and
    /// its matrix (`A`, `AB_<group>`, `B`; Morris: `start` or the group just moved).
    pub fn position(&self, r: u64) -> Option<(u64, String)> {
        let groups = self.groups();
        let g = groups.len() as u64;
        match &self.layout {
            Layout::Sobol(_) => {
                let (j, m) = (r / (g + 2), (r % (g + 2)) as usize);
                let name = match m {
                    0 => "A".to_string(),
                    m if m as u64 == g + 1 => "B".to_string(),
                    m => format!("AB_{}", groups[m - 1]),
                };
                Some((j, name))
            }
            Layout::Morris(t) => {
                let (j, s) = (r / (g + 1), (r % (g + 1)) as usize);
                let name = match s {
                    0 => "start".to_string(),
                    s => groups[t[j as usize].moved[s - 1]].clone(),
                };
                Some((j, name))
            }
            _ => None,
        }
    }

    /// `base` with replicate r's values set.
    pub fn scenario(&self, base: &Scenario, r: u64) -> Result<Scenario, StudyError> {
        let mut tree = base.to_value()?;
        for (path, v) in self.paths.iter().zip(self.values(r)) {
            crate::scenario::set_path(&mut tree, path, toml::Value::Float(v)).map_err(|e| {
                StudyError::Parse {
                    origin: String::new(),
                    message: format!("{path}: {e}"),
                }
            })?;
        }
        Scenario::from_value(tree, "").map_err(|e| match e {
            StudyError::Parse { message, .. } => StudyError::Parse {
                origin: String::new(),
                message,
            },
            other => other,
        })
    }

    /// The trajectories of a Morris design.
    pub fn trajectories(&self) -> Option<&[Trajectory]> {
        match &self.layout {
            Layout::Morris(t) => Some(t),
            _ => None,
        }
    }
}

fn check_dims(origin: &str, dims: usize, set: PointSet) -> Result<(), StudyError> {
    if set == PointSet::Sobol && dims > crate::design::SOBOL_MAX_DIM {
        return Err(invalid(
            origin,
            "uncertain",
            format!("{dims} dimensions"),
            format!(
                "scrambled Sobol' points are embedded for up to {} dimensions (a Sobol' sensitivity design takes two per parameter group); use design = \"lhs\" or fewer parameters",
                crate::design::SOBOL_MAX_DIM
            ),
        ));
    }
    Ok(())
}

/// The SIS rule's inputs of a case: two cases with the same key have the same NHTSA
/// amplitude (None when the amplitude is given or the manoeuvre has none).
pub fn sis_key(case: &Case) -> Option<String> {
    let m = &case.manoeuvre;
    if m.amplitude_deg.is_some() || !m.kind.has_amplitude() {
        return None;
    }
    serde_json::to_string(&(
        &case.vehicle,
        &case.tyre,
        case.tyre_grip_scale,
        (case.contact, case.roll_equation, case.slip_angle),
        &m.sis,
        m.steering_ratio,
        case.dt_s,
    ))
    .ok()
}

pub use crate::spec::uncertain::DesignTable;

/// Most rows of a design file.
pub const MAX_DESIGN_ROWS: usize = 1_000_000;

/// Reads a CSV design: a header of scenario keys (dotted, or SALib's names as written),
/// then rows of numbers; `written` is the name as the study gives it.
pub fn read_design(path: &Path, written: &str) -> Result<DesignTable, StudyError> {
    let text = crate::input::read_text(path)?;
    let bad = |line: usize, reason: String| StudyError::Invalid {
        origin: path.display().to_string(),
        key: format!("design.file line {line}"),
        value: written.into(),
        reason,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| bad(1, "is empty".into()))?;
    let columns: Vec<String> = header
        .split(',')
        .map(|c| c.trim().trim_matches('"').to_string())
        .collect();
    for (i, c) in columns.iter().enumerate() {
        if c.is_empty() || columns[..i].contains(c) {
            return Err(bad(1, format!("column {c:?} is empty or repeated")));
        }
    }
    let seed_col = columns.iter().position(|c| c == "seed");
    let mut rows = Vec::new();
    let mut seeds = Vec::new();
    for (n, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != columns.len() {
            return Err(bad(
                n + 1,
                format!("has {} values for {} columns", cells.len(), columns.len()),
            ));
        }
        let mut row = Vec::with_capacity(cells.len());
        for (c, v) in cells.iter().enumerate() {
            if Some(c) == seed_col {
                let s = v.parse::<u64>().ok().filter(|&s| s <= i64::MAX as u64);
                seeds.push(s.ok_or_else(|| {
                    bad(n + 1, format!("seed {v:?} is not an integer in 0..2^63"))
                })?);
                continue;
            }
            let x = v.parse::<f64>().ok().filter(|x| x.is_finite());
            row.push(x.ok_or_else(|| {
                bad(
                    n + 1,
                    format!("{}: {v:?} is not a finite number", columns[c]),
                )
            })?);
        }
        rows.push(row);
        if rows.len() > MAX_DESIGN_ROWS {
            return Err(bad(n + 1, format!("more than {MAX_DESIGN_ROWS} rows")));
        }
    }
    if rows.is_empty() {
        return Err(bad(2, "has no rows".into()));
    }
    let columns = columns.into_iter().filter(|c| c != "seed").collect();
    Ok(DesignTable {
        columns,
        rows,
        seeds: seed_col.map(|_| seeds),
    })
}

impl Draws {
    /// The design of one cell in job order (SALib's order for a Sobol' design: per base
    /// row A, AB_1..AB_G, B), physical values: a column per drawn key (named by its
    /// dotted path), then `seed` when the design sets the road seeds. Read back as
    /// `[design] file`, it runs the same jobs.
    pub fn table(&self) -> crate::Table {
        use crate::Values;
        let rows: Vec<Vec<f64>> = (0..self.jobs_per_cell).map(|r| self.values(r)).collect();
        let mut t = crate::Table::default();
        for (i, p) in self.paths.iter().enumerate() {
            t.push(
                p.clone(),
                Values::F64(rows.iter().map(|v| Some(v[i])).collect()),
            );
        }
        if self.road_seed(0).is_some() {
            t.push(
                "seed",
                Values::U64((0..self.jobs_per_cell).map(|r| self.road_seed(r)).collect()),
            );
        }
        t
    }
}
