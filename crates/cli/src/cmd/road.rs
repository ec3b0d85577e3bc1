//! `rollsweep road`: write a road profile, or check its statistics over many seeds.

use std::process::ExitCode;

use rollsweep_road::{CheckOptions, RoadSpec, check};
use rollsweep_study::road_table;

use super::scenario::build;
use crate::cli::RoadArgs;
use crate::exit::{CmdResult, Failure};

pub fn run(args: &RoadArgs) -> CmdResult {
    let scenario = build(&args.scenario)?;
    let c = &scenario.case;
    if matches!(scenario.road, RoadSpec::None) {
        // A flat road has no profile to write and no statistics to check.
        return Err(Failure::Input(
            "road: no road given (road = none); choose one with --road iso|periodic, or a \
             case file or study cell with a [road] table"
                .into(),
        ));
    }
    if args.check {
        let n_seeds = u32::try_from(args.seeds)
            .ok()
            .filter(|&n| n <= 100_000)
            .ok_or_else(|| Failure::Input(format!("--seeds {}: at most 100000", args.seeds)))?;
        let options = CheckOptions {
            base_seed: scenario.seed,
            n_seeds,
            segment_samples: None,
        };
        let report = check(
            &scenario.road,
            c.speed_kmh / 3.6,
            c.vehicle.wheelbase_m(),
            c.duration_s,
            &options,
        )?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            println!(
                "ISO 8608 check: {} roads of {} s at {} km/h, Gd(n0) = {:.3e} m^3, cut-off {:.4} cycles/m, sigma {:.4} m",
                report.n_seeds,
                report.duration_s,
                c.speed_kmh,
                report.gd_n0_m3,
                report.cutoff_cpm,
                report.sigma_m
            );
            println!(
                "PSD per octave band: estimate / (ISO line x envelope gain, x |G31|^2 for the right tracks in paper mode) - 1 [%]"
            );
            println!(
                "  {:>9} {:>9} {:>8} {:>8} {:>8} {:>8}",
                "n [c/m]", "f [Hz]", "zg1", "zg2", "zg3", "zg4"
            );
            for b in &report.psd_bands {
                let d = b.deviation_pct;
                println!(
                    "  {:>9.3} {:>9.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2}",
                    b.centre_cpm, b.centre_hz, d[0], d[1], d[2], d[3]
                );
            }
            println!(
                "Left/right ({}) per octave band",
                super::input_name(&report.coherence_quantity)
            );
            println!(
                "  {:>8} {:>8} {:>10} {:>10} {:>10}",
                "f [Hz]", "|G31|", "expected", "estimated", "deviation"
            );
            for b in &report.coherence_bands {
                println!(
                    "  {:>8.2} {:>8.3} {:>10.4} {:>10.4} {:>10.4}",
                    b.centre_hz, b.g31_at_centre, b.expected, b.estimated, b.deviation
                );
            }
            println!(
                "worst PSD deviation {:.2} %, worst coherence deviation {:.4}",
                report.worst_psd_deviation_pct, report.worst_coherence_deviation
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let path = args.out.as_ref().ok_or_else(|| {
        Failure::Input("road: give --out FILE.parquet|FILE.csv, or --check".into())
    })?;
    rollsweep_study::table::check_table_path(path, "--out")?;
    let road = scenario.generate_road()?;
    let dt = args.sample_dt.unwrap_or(c.step_on(scenario.surface()));
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(Failure::Input(format!("--sample-dt {dt}: must be > 0")));
    }
    let table = road_table(&road, dt, c.duration_s);
    table.write(path)?;
    if args.json {
        let v = serde_json::json!({
            "file": path,
            "rows": table.rows(),
            "sample_dt_s": dt,
            "duration_s": c.duration_s,
            "road": scenario.road.kind(),
            "seed": scenario.seed,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    }
    eprintln!(
        "wrote {} ({} rows, road {}, seed {})",
        path.display(),
        table.rows(),
        scenario.road.kind(),
        scenario.seed
    );
    Ok(ExitCode::SUCCESS)
}
