//! `rollsweep bench`: runs per second per core of the reference cases at 1 and 2 threads,
//! and the convergence error of the default step, in one table.

use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use rayon::prelude::*;
use serde::Serialize;

use rollsweep_model::{Case, Scheme, Summary};
use rollsweep_road::{Road, RoadSpec};
use rollsweep_study::Scenario;

use crate::exit::{CmdResult, Failure};

/// `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Runs per case and thread count.
    #[arg(long, default_value_t = 2000)]
    pub runs: usize,
    /// Thread counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Timed batches per row, taken in rounds over all rows (so that a slow stretch of
    /// a shared host hits every row alike); each row reports the median and the range.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
    /// Rows with jobs in SIMD lanes (`on`), one by one (`off`), or both, measured in the
    /// same rounds so that their ratio is not skewed by a shared host's load.
    #[arg(long, value_enum, default_value_t = LanesArg::Both)]
    pub lanes: LanesArg,
}

/// `--lanes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LanesArg {
    /// Jobs in SIMD lanes (every case's loop has a lane kernel).
    On,
    /// One job at a time.
    Off,
    /// A row of each.
    Both,
}

#[derive(Debug, Serialize)]
struct CaseResult {
    name: &'static str,
    road: &'static str,
    threads: usize,
    /// Runs per instruction stream: the lane width where lanes are on, else 1.
    lanes: usize,
    /// True on the row measured with lanes forced off.
    lanes_off: bool,
    runs: usize,
    /// Timed batches; `runs_per_s` is their median, `seconds` the median batch's time.
    repeats: usize,
    seconds: f64,
    runs_per_s: f64,
    runs_per_s_per_core: f64,
    /// The slowest and the fastest batch.
    runs_per_s_min: f64,
    runs_per_s_max: f64,
    /// The integration settings the case resolved to (the rough-road ones on ISO).
    dt_s: f64,
    scheme: Scheme,
    peak_samples: u32,
    road_response: bool,
}

#[derive(Debug, Serialize)]
struct Convergence {
    case: &'static str,
    /// `|peak / peak at dt/10 - 1|`, on the peak's natural scale where it is near zero
    /// (`Summary::worst_scaled_difference`).
    worst_rel_err: f64,
    peak: String,
    /// The same, relative to the value itself for every peak.
    worst_unscaled_rel_err: f64,
    unscaled_peak: String,
}

/// The three reference cases: the paper's fishhook (tyre A, 54 km/h, 10 s) on no road,
/// a class C coh3 ISO road (a new realisation per run, generation included) and the
/// periodic road of section 4.1.
fn cases() -> Result<Vec<(&'static str, &'static str, Scenario)>, Failure> {
    let road = |text: &str| -> Result<RoadSpec, Failure> {
        toml::from_str(text).map_err(|e| Failure::Other(e.to_string()))
    };
    Ok(vec![
        ("fishhook_no_road", "none", Scenario::default()),
        (
            "fishhook_iso_c_coh3",
            "iso",
            Scenario {
                road: road("kind = \"iso\"\nclass = \"C\"\ncoherence = \"coh3\"")?,
                ..Scenario::default()
            },
        ),
        (
            "fishhook_periodic",
            "periodic",
            Scenario {
                road: road(
                    "kind = \"periodic\"\namplitude_m = 0.02\nwavelength_m = 13.0\nphase_deg = 90.0",
                )?,
                ..Scenario::default()
            },
        ),
    ])
}

/// One job as a study runs it: generate the road for `seed`, simulate, keep the summary.
fn job(s: &Scenario, case: &rollsweep_model::ResolvedCase, seed: u64) -> Result<Summary, Failure> {
    let c = &s.case;
    let road = Road::generate(
        &s.road,
        c.speed_kmh / 3.6,
        c.vehicle.wheelbase_m(),
        c.duration_s,
        seed,
    )?;
    Ok(case.run_on(|t| road.heights(t), &mut ()).summary)
}

/// Jobs `seeds` as the study runner batches them: roads generated per job, then
/// simulated in SIMD lanes ([`rollsweep_model::simulate::simulate_lanes`]).
fn lane_jobs(
    s: &Scenario,
    case: &rollsweep_model::ResolvedCase,
    seeds: std::ops::Range<u64>,
) -> Result<Vec<Summary>, Failure> {
    let c = &s.case;
    let roads = seeds
        .map(|seed| {
            Road::generate(
                &s.road,
                c.speed_kmh / 3.6,
                c.vehicle.wheelbase_m(),
                c.duration_s,
                seed,
            )
        })
        .collect::<Result<Vec<Road>, _>>()?;
    let heights: Vec<_> = roads.iter().map(|r| move |t: f64| r.heights(t)).collect();
    let runs = rollsweep_model::simulate::simulate_lanes(
        &case.model,
        &case.steer,
        &heights,
        &case.integration,
    );
    Ok(runs.into_iter().map(|r| r.summary).collect())
}

/// Jobs per lane batch in the bench, as the study runner groups them.
const LANE_GROUP: u64 = 16;

/// The median of `v` (not empty).
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One row of the table: a case at a thread count, with its pool and its timed rates.
struct Row {
    name: &'static str,
    road: &'static str,
    scenario: Scenario,
    case: rollsweep_model::ResolvedCase,
    threads: usize,
    /// Lanes on for this row.
    lanes: bool,
    pool: rayon::ThreadPool,
    rates: Vec<f64>,
}

impl Row {
    /// Times one batch of `runs` jobs [runs/s].
    fn time(&self, runs: usize) -> Result<f64, Failure> {
        let start = Instant::now();
        let runs_u = runs as u64;
        let sink: f64 = self.pool.install(|| {
            // In lane batches of LANE_GROUP jobs, as the study runner groups them.
            if self.lanes {
                (0..runs_u.div_ceil(LANE_GROUP))
                    .into_par_iter()
                    .map(|g| {
                        let seeds = g * LANE_GROUP..((g + 1) * LANE_GROUP).min(runs_u);
                        lane_jobs(&self.scenario, &self.case, seeds)
                            .map(|v| v.iter().map(|s| s.peak_rcf1n).sum::<f64>())
                    })
                    .sum::<Result<f64, Failure>>()
            } else {
                (0..runs_u)
                    .into_par_iter()
                    .map(|i| job(&self.scenario, &self.case, i).map(|s| s.peak_rcf1n))
                    .sum::<Result<f64, Failure>>()
            }
        })?;
        let seconds = start.elapsed().as_secs_f64();
        std::hint::black_box(sink);
        Ok(runs as f64 / seconds)
    }
}

pub fn run(args: &BenchArgs) -> CmdResult {
    if args.runs == 0 || args.repeat == 0 || args.threads.contains(&0) {
        return Err(Failure::Input(
            "bench: --runs, --repeat and --threads must be >= 1".into(),
        ));
    }
    let mut rows = Vec::new();
    for (name, road, scenario) in cases()? {
        let case = scenario.case.resolve_on(scenario.surface())?;
        for &threads in &args.threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| Failure::Other(e.to_string()))?;
            // Warm-up.
            pool.install(|| {
                (0..threads.max(4) as u64)
                    .into_par_iter()
                    .try_for_each(|i| job(&scenario, &case, i).map(drop))
            })?;
            let modes: &[bool] = match args.lanes {
                LanesArg::On => &[true],
                LanesArg::Off => &[false],
                LanesArg::Both => &[true, false],
            };
            for &lanes in modes {
                rows.push(Row {
                    name,
                    road,
                    scenario: scenario.clone(),
                    case: case.clone(),
                    threads,
                    lanes,
                    pool: rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .map_err(|e| Failure::Other(e.to_string()))?,
                    rates: Vec::with_capacity(args.repeat),
                });
            }
            drop(pool);
        }
    }
    for _ in 0..args.repeat {
        for row in &mut rows {
            let rate = row.time(args.runs)?;
            row.rates.push(rate);
        }
    }
    let results: Vec<CaseResult> = rows
        .iter()
        .map(|r| {
            let runs_per_s = median(&r.rates);
            let i = &r.case.integration;
            let width = if r.lanes {
                rollsweep_model::simulate::LaneKernel::best().width()
            } else {
                1
            };
            CaseResult {
                name: r.name,
                road: r.road,
                threads: r.threads,
                lanes: width,
                lanes_off: !r.lanes,
                runs: args.runs,
                repeats: args.repeat,
                seconds: args.runs as f64 / runs_per_s,
                runs_per_s,
                runs_per_s_per_core: runs_per_s / r.threads as f64,
                runs_per_s_min: r.rates.iter().copied().fold(f64::INFINITY, f64::min),
                runs_per_s_max: r.rates.iter().copied().fold(0.0, f64::max),
                dt_s: i.dt_s,
                scheme: i.scheme,
                peak_samples: i.peak_samples,
                road_response: i.road_response,
            }
        })
        .collect();
    // Convergence of the default step: every peak against a run at a step ten times smaller.
    let mut convergence = Vec::new();
    for (name, _, scenario) in cases()? {
        let surface = scenario.surface();
        let fine = Scenario {
            case: Case {
                dt_s: Some(scenario.case.step_on(surface) / 10.0),
                ..scenario.case.clone()
            },
            ..scenario.clone()
        };
        let (a, b) = (
            job(&scenario, &scenario.case.resolve_on(surface)?, 1)?,
            job(&fine, &fine.case.resolve_on(surface)?, 1)?,
        );
        let (worst_rel_err, peak) = a.worst_scaled_difference(&b, &scenario.case.vehicle);
        let (worst_unscaled_rel_err, unscaled_peak) = a.worst_relative_difference(&b);
        convergence.push(Convergence {
            case: name,
            worst_rel_err,
            peak,
            worst_unscaled_rel_err,
            unscaled_peak,
        });
    }
    let max_of = |f: fn(&Convergence) -> f64| convergence.iter().map(f).fold(0.0, f64::max);
    let max_err = max_of(|c| c.worst_rel_err);
    let max_unscaled = max_of(|c| c.worst_unscaled_rel_err);
    if args.json {
        let v = serde_json::json!({ "cases": results, "convergence": convergence, "convergence_max_rel_err": max_err, "convergence_max_unscaled_rel_err": max_unscaled });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    let batches = if args.repeat > 1 {
        format!("; the median of {} batches, and their range", args.repeat)
    } else {
        String::new()
    };
    println!(
        "rollsweep bench: 10 s fishhook 1a, tyre A, 54 km/h, summaries only ({} runs per batch{batches})",
        args.runs
    );
    let range_header = if args.repeat > 1 { "range runs/s" } else { "" };
    println!(
        "{:<22} {:>9} {:>8} {:>6} {:>12} {:>16} {range_header:>13}  integration",
        "case", "road", "threads", "lanes", "runs/s", "runs/s per core"
    );
    for r in &results {
        let scheme = match r.scheme {
            Scheme::Rk4 => "RK4",
            Scheme::Adams4 => "Adams-Bashforth 4 at dt/4",
        };
        let settings = if r.road_response {
            format!(
                "{scheme}, dt {} ms, road response, {} peak samples/step",
                r.dt_s * 1e3,
                r.peak_samples
            )
        } else {
            format!(
                "{scheme}, dt {} ms, {} peak sample/step",
                r.dt_s * 1e3,
                r.peak_samples
            )
        };
        let range = if args.repeat > 1 {
            format!("{:.0}-{:.0}", r.runs_per_s_min, r.runs_per_s_max)
        } else {
            String::new()
        };
        let lanes = if r.lanes_off {
            "off".to_string()
        } else {
            r.lanes.to_string()
        };
        println!(
            "{:<22} {:>9} {:>8} {lanes:>6} {:>12.0} {:>16.0} {range:>13}  {settings}",
            r.name, r.road, r.threads, r.runs_per_s, r.runs_per_s_per_core
        );
    }
    println!(
        "convergence of the default settings (worst |peak / peak at dt/10 - 1| over every reported peak, seed 1;"
    );
    println!("  on the natural scale of peaks near zero, then relative to the value itself):");
    for c in &convergence {
        println!(
            "  {:<22} {:.2e} ({})   {:.2e} ({})",
            c.case, c.worst_rel_err, c.peak, c.worst_unscaled_rel_err, c.unscaled_peak
        );
    }
    println!("convergence_max_rel_err {max_err:.2e} (unscaled {max_unscaled:.2e})");
    Ok(ExitCode::SUCCESS)
}
