//! Critical-value search per job (`[critical]`, [`CriticalSpec`]): the smallest value of
//! one scenario parameter in a bracket at which an event happens, on the job's own road
//! realisation (its seed).
//!
//! The event need not be monotone in the parameter, so the bracket is scanned at
//! `scan` equally spaced points first; the first scan interval whose left end shows no
//! event and right end the event is then bisected until it is narrower than
//! `tolerance`. The reported value is the bisection's right end, a value at which the
//! event was seen: the first crossing lies in `(value - tolerance, value]`. Outcomes:
//!
//! - `found`: a crossing in the bracket (`multiple` when the scan also saw the event
//!   vanish again at a larger value, i.e. more than one crossing);
//! - `none_in_bracket`: no event at any scan point (right-censored: the critical value,
//!   if any, is above `hi`, or the event happens only between scan points);
//! - `below_bracket`: the event already at `lo` (left-censored);
//! - `failed`: a run the model or road refused (the reason is the job's `reason`).
//!
//! A run that diverges (leaves the model's range) counts as the event: past its range
//! the vehicle is not known to stay upright, so a critical value can only come out lower
//! (conservative).
//!
//! Every run of a search uses the job's road seed. The road is generated once per job
//! and reused for every run unless the parameter changes what the road is generated
//! from (speed, wheelbase, duration or a `road.*` key other than `road.scale`, which is
//! applied when the road is evaluated): the ISO road's coherence filters are discretised
//! in time (`dt = dx / vx`), so another speed is another profile from the same deviates.
//! The NHTSA amplitude is resolved per value (through one process-wide [`SisMemo`]): a
//! parameter that enters the SIS test (`vehicle.*`, `tyre`) moves the amplitude with it,
//! as a forward grid over that parameter would.

use std::sync::OnceLock;

use rollsweep_model::figures::figure;
use rollsweep_model::{Run, SisMemo, Status};
use rollsweep_road::{Road, RoadSpec};

use crate::StudyError;
use crate::plan::{Cell, Plan};
use crate::scenario::Scenario;
use crate::spec::critical::{CriticalSpec, Event};
use crate::table::{Table, Values};

/// How a search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchStatus {
    /// A crossing in the bracket.
    Found,
    /// No event at any scan point (right-censored).
    NoneInBracket,
    /// The event at the bracket's lower end (left-censored).
    BelowBracket,
    /// A run was refused.
    Failed,
}

impl SearchStatus {
    /// The `critical_status` text.
    pub fn as_str(self) -> &'static str {
        match self {
            SearchStatus::Found => "found",
            SearchStatus::NoneInBracket => "none_in_bracket",
            SearchStatus::BelowBracket => "below_bracket",
            SearchStatus::Failed => "failed",
        }
    }

    /// From the `critical_status` text.
    pub fn parse(s: &str) -> Option<Self> {
        [
            SearchStatus::Found,
            SearchStatus::NoneInBracket,
            SearchStatus::BelowBracket,
            SearchStatus::Failed,
        ]
        .into_iter()
        .find(|x| x.as_str() == s)
    }
}

/// The outcome of one search.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The critical value (`found` only), in the parameter's unit.
    pub value: Option<f64>,
    /// How the search ended.
    pub status: SearchStatus,
    /// More than one crossing seen in the scan.
    pub multiple: bool,
    /// Runs made (scan and bisection).
    pub runs: u64,
    /// Why it failed.
    pub reason: Option<String>,
}

impl Outcome {
    /// A search that could not start.
    pub fn failed(reason: String) -> Self {
        Self {
            value: None,
            status: SearchStatus::Failed,
            multiple: false,
            runs: 0,
            reason: Some(reason),
        }
    }
}

/// Scans then bisects `event(x)` over the spec's bracket (see the module docs); an
/// `Err` from `event` ends the search as `failed`.
pub fn search(spec: &CriticalSpec, mut event: impl FnMut(f64) -> Result<bool, String>) -> Outcome {
    let mut runs = 0u64;
    let mut eval = |x: f64| {
        runs += 1;
        event(x)
    };
    let xs = spec.scan_values();
    let mut seen = Vec::with_capacity(xs.len());
    for &x in &xs {
        match eval(x) {
            Ok(e) => seen.push(e),
            Err(reason) => {
                return Outcome {
                    runs,
                    ..Outcome::failed(reason)
                };
            }
        }
    }
    let crossings = seen.windows(2).filter(|w| w[0] != w[1]).count();
    let done = |value, status, runs| Outcome {
        value,
        status,
        multiple: crossings > 1,
        runs,
        reason: None,
    };
    let Some(first) = seen.iter().position(|&e| e) else {
        return done(None, SearchStatus::NoneInBracket, runs);
    };
    if first == 0 {
        return done(None, SearchStatus::BelowBracket, runs);
    }
    let (mut lo, mut hi) = (xs[first - 1], xs[first]);
    for _ in 0..spec.bisections() {
        if hi - lo <= spec.tolerance {
            break;
        }
        let mid = 0.5 * (lo + hi);
        match eval(mid) {
            Ok(true) => hi = mid,
            Ok(false) => lo = mid,
            Err(reason) => {
                return Outcome {
                    runs,
                    ..Outcome::failed(reason)
                };
            }
        }
    }
    done(Some(hi), SearchStatus::Found, runs)
}

/// Whether `run` shows the event (a diverged run does, see the module docs).
pub fn shows(event: &Event, run: &Run) -> bool {
    if matches!(run.status, Status::Diverged { .. }) {
        return true;
    }
    match event {
        Event::TwoWheelLift => run.summary.two_wheel_lift,
        Event::Reaches { metric, threshold } => figure(metric)
            .and_then(|f| f.value(&run.summary))
            .is_some_and(|v| v >= *threshold),
    }
}

/// The SIS results of every search in this process (keyed by the test's inputs).
fn memo() -> &'static SisMemo {
    static MEMO: OnceLock<SisMemo> = OnceLock::new();
    MEMO.get_or_init(SisMemo::default)
}

/// What a road is generated from (the scale is applied at evaluation, so not part of it).
fn road_inputs(s: &Scenario) -> (RoadSpec, u64, u64, u64) {
    let mut road = s.road.clone();
    if let RoadSpec::Iso(iso) = &mut road {
        iso.scale = 1.0;
    }
    let c = &s.case;
    (
        road,
        c.speed_kmh.to_bits(),
        c.vehicle.wheelbase_m().to_bits(),
        c.duration_s.to_bits(),
    )
}

/// Runs the search of one job: cell scenario `base` with road seed `seed`; `road` is
/// the job's road, already generated for `base` (reused when the parameter leaves it
/// unchanged).
pub fn search_job(spec: &CriticalSpec, base: &Scenario, seed: u64, road: Road) -> Outcome {
    let tree = match base.to_value() {
        Ok(t) => t,
        Err(e) => return Outcome::failed(e.to_string()),
    };
    let shared = road_inputs(base);
    let mut road = Some(road);
    search(spec, |x| {
        let mut s = spec.scenario_at(&tree, x)?;
        s.seed = seed;
        if spec.event == Event::TwoWheelLift {
            // The event is decided at lift-off: the rest of the run cannot undo it.
            s.case.stop_at_two_wheel_lift = true;
        }
        let case = s
            .case
            .resolve_with(s.surface(), memo())
            .map_err(|e| format!("critical {} = {x}: {e}", spec.parameter))?;
        let scale = match &s.road {
            RoadSpec::Iso(iso) => iso.scale,
            _ => 1.0,
        };
        let run = if road_inputs(&s) == shared
            && let Some(r) = road.take()
        {
            let r = r.with_scale(scale);
            let run = case.run_on(|t| r.heights(t), &mut ());
            road = Some(r);
            run
        } else {
            let r = s
                .generate_road()
                .map_err(|e| format!("critical {} = {x}: {e}", spec.parameter))?;
            case.run_on(|t| r.heights(t), &mut ())
        };
        Ok(shows(&spec.event, &run))
    })
}

/// The search of cell `cell` on a flat road (`road.kind = "none"`): the deterministic
/// reference its distribution is drawn against.
pub fn no_road(spec: &CriticalSpec, cell: &Cell) -> Outcome {
    let mut s = cell.scenario.clone();
    s.road = RoadSpec::None;
    s.seed = 0;
    search_job(spec, &s, 0, Road::flat())
}

/// The no-road reference of every cell of `plan` (in cell order; computed in parallel).
pub fn no_road_values(plan: &Plan) -> Vec<Option<f64>> {
    use rayon::prelude::*;
    let Some(spec) = &plan.study.critical else {
        return vec![None; plan.cells.len()];
    };
    plan.cells
        .par_iter()
        .map(|c| no_road(spec, c).value)
        .collect()
}

/// The jobs.parquet columns of `[critical]` (appended after the figures):
/// `critical_value` (null unless found), `critical_status`, `critical_multiple`,
/// `critical_runs` (a job whose own run failed did no search: `failed`, 0 runs).
pub fn push_job_columns(t: &mut Table, rows: &[Option<&Outcome>]) {
    fn c<'a>(r: &Option<&'a Outcome>) -> Option<&'a Outcome> {
        *r
    }
    t.push(
        "critical_value",
        Values::F64(rows.iter().map(|r| c(r).and_then(|o| o.value)).collect()),
    );
    t.push(
        "critical_status",
        Values::Str(
            rows.iter()
                .map(|r| {
                    Some(
                        c(r).map_or(SearchStatus::Failed, |o| o.status)
                            .as_str()
                            .into(),
                    )
                })
                .collect(),
        ),
    );
    t.push(
        "critical_multiple",
        Values::Bool(
            rows.iter()
                .map(|r| Some(c(r).is_some_and(|o| o.multiple)))
                .collect(),
        ),
    );
    t.push(
        "critical_runs",
        Values::U64(
            rows.iter()
                .map(|r| Some(c(r).map_or(0, |o| o.runs)))
                .collect(),
        ),
    );
}

/// The searches of the rows of a jobs.parquet batch: value, status, multiple.
pub fn read_job_columns(
    b: &arrow_array::RecordBatch,
) -> Result<Vec<(Option<f64>, SearchStatus, bool)>, StudyError> {
    use crate::table::BatchExt;
    let value = b.f64_col("critical_value")?;
    let status = b.str_col("critical_status")?;
    let multiple = b.bool_col("critical_multiple")?;
    Ok((0..b.num_rows())
        .map(|r| {
            let s = status[r].as_deref().and_then(SearchStatus::parse);
            (
                value[r],
                s.unwrap_or(SearchStatus::Failed),
                multiple[r].unwrap_or(false),
            )
        })
        .collect())
}

/// The distribution of a cell's critical values. Censoring is at the bracket's ends
/// only, beyond every observed value, so the Kaplan-Meier estimate reduces to the
/// empirical CDF of all searches with the right-censored ones at `+inf` (and the
/// left-censored at `-inf`); a quantile is reported when both order statistics it
/// interpolates (type 7) are observed values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CriticalStats {
    /// Searches with a value.
    pub n_found: u64,
    /// Right-censored searches.
    pub n_none: u64,
    /// Left-censored searches.
    pub n_below: u64,
    /// Failed searches.
    pub n_failed: u64,
    /// Searches that saw more than one crossing.
    pub n_multiple: u64,
    /// Mean, when no search was censored.
    pub mean: Option<f64>,
    /// Quantiles at [`QUANTILES`].
    pub quantiles: Vec<Option<f64>>,
    /// The cell's value on a flat road ([`no_road`]).
    pub no_road: Option<f64>,
}

/// Probabilities of the reported critical-value quantiles.
pub const QUANTILES: [(f64, &str); 5] = [
    (0.05, "p05"),
    (0.25, "p25"),
    (0.50, "p50"),
    (0.75, "p75"),
    (0.95, "p95"),
];

/// The distribution of a cell's searches (value, status, multiple) in replicate order.
pub fn cell_stats(searches: &[(Option<f64>, SearchStatus, bool)]) -> CriticalStats {
    let count = |s: SearchStatus| searches.iter().filter(|x| x.1 == s).count() as u64;
    let mut found: Vec<f64> = searches.iter().filter_map(|x| x.0).collect();
    found.sort_by(f64::total_cmp);
    let (n_below, n_none) = (
        count(SearchStatus::BelowBracket),
        count(SearchStatus::NoneInBracket),
    );
    let n = n_below as usize + found.len() + n_none as usize;
    let quantiles = QUANTILES
        .iter()
        .map(|&(p, _)| {
            if found.is_empty() {
                return None;
            }
            let h = (n - 1) as f64 * p;
            let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
            let b = n_below as usize;
            (lo >= b && hi < b + found.len())
                .then(|| found[lo - b] + (h - lo as f64) * (found[hi - b] - found[lo - b]))
        })
        .collect();
    CriticalStats {
        n_found: found.len() as u64,
        n_none,
        n_below,
        n_failed: count(SearchStatus::Failed),
        n_multiple: searches.iter().filter(|x| x.2).count() as u64,
        mean: (n_below + n_none == 0 && !found.is_empty()).then(|| crate::stats::mean(&found)),
        quantiles,
        no_road: None,
    }
}

/// The cells.parquet columns of `[critical]`: `critical_n_found`,
/// `critical_n_none_in_bracket`, `critical_n_below_bracket`, `critical_n_failed`,
/// `critical_n_multiple`, `critical_mean`, `critical_p05` .. `critical_p95`,
/// `critical_value_no_road`.
pub fn push_cell_columns(t: &mut Table, stats: &[CriticalStats]) {
    let u = |f: fn(&CriticalStats) -> u64| Values::U64(stats.iter().map(|s| Some(f(s))).collect());
    t.push("critical_n_found", u(|s| s.n_found));
    t.push("critical_n_none_in_bracket", u(|s| s.n_none));
    t.push("critical_n_below_bracket", u(|s| s.n_below));
    t.push("critical_n_failed", u(|s| s.n_failed));
    t.push("critical_n_multiple", u(|s| s.n_multiple));
    t.push(
        "critical_mean",
        Values::F64(stats.iter().map(|s| s.mean).collect()),
    );
    for (i, (_, name)) in QUANTILES.iter().enumerate() {
        t.push(
            format!("critical_{name}"),
            Values::F64(stats.iter().map(|s| s.quantiles[i]).collect()),
        );
    }
    t.push(
        "critical_value_no_road",
        Values::F64(stats.iter().map(|s| s.no_road).collect()),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(lo: f64, hi: f64, scan: u32, tol: f64) -> CriticalSpec {
        CriticalSpec {
            parameter: "speed_kmh".into(),
            bracket: [lo, hi],
            event: Event::TwoWheelLift,
            tolerance: tol,
            scan,
        }
    }

    #[test]
    fn bisection_finds_a_step_to_the_tolerance_in_the_promised_runs() {
        // Event for x >= 57.3: scan 13 points over [20, 140] (step 10), then
        // ceil(log2(10 / 0.1)) = 7 halvings.
        let s = spec(20.0, 140.0, 13, 0.1);
        let o = search(&s, |x| Ok(x >= 57.3));
        assert_eq!(o.status, SearchStatus::Found);
        let v = o.value.unwrap();
        assert!(v >= 57.3 && v - 57.3 < 0.1, "{v}");
        assert_eq!(o.runs, 13 + 7);
        assert_eq!(s.max_runs(), 20);
        assert!(!o.multiple);
    }

    #[test]
    fn quantiles_are_undefined_where_censoring_reaches() {
        use SearchStatus::*;
        // 1 left-censored, values 1..=6, 3 right-censored: n = 10, type-7 positions
        // 0.45 (p05, touches the left-censored one), 2.25 (p25 = 2.25), 4.5 (p50 = 4.5),
        // 6.75 (p75 touches +inf), 8.55.
        let mut v = vec![(None, BelowBracket, false)];
        v.extend((1..=6).map(|x| (Some(x as f64), Found, false)));
        v.extend([(None, NoneInBracket, true); 3]);
        v.push((None, Failed, false));
        let s = cell_stats(&v);
        assert_eq!(s.quantiles, vec![None, Some(2.25), Some(4.5), None, None]);
        assert_eq!((s.n_found, s.n_none, s.n_below, s.n_failed), (6, 3, 1, 1));
        assert_eq!((s.mean, s.n_multiple), (None, 3));
        let all: Vec<_> = (1..=5).map(|x| (Some(x as f64), Found, false)).collect();
        assert_eq!(cell_stats(&all).mean, Some(3.0));
    }

    #[test]
    fn censored_and_multiple_crossings_are_their_own_outcomes() {
        let s = spec(0.0, 10.0, 11, 0.01);
        assert_eq!(
            search(&s, |_| Ok(false)).status,
            SearchStatus::NoneInBracket
        );
        let below = search(&s, |_| Ok(true));
        assert_eq!(
            (below.status, below.value),
            (SearchStatus::BelowBracket, None)
        );
        // A window of events in [2.5, 4.5] and again from 8: the first crossing is
        // reported, and that there were more.
        let o = search(&s, |x| Ok((2.5..=4.5).contains(&x) || x >= 8.0));
        assert_eq!(o.status, SearchStatus::Found);
        assert!(o.multiple);
        assert!((o.value.unwrap() - 2.5).abs() < 0.01);
        let f = search(&s, |x| if x > 5.0 { Err("no".into()) } else { Ok(false) });
        assert_eq!(
            (f.status, f.reason.as_deref()),
            (SearchStatus::Failed, Some("no"))
        );
    }
}
