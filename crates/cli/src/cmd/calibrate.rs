//! `rollsweep calibrate`: the joint fit of the parameters the paper leaves open to its
//! no-road figures; with --write, the regenerated tyres.toml and calibration.toml.

use std::process::ExitCode;

use rollsweep_model::Case;
use rollsweep_model::calibrate::{
    CalibrationFile, Knob, build_presets, calibrate, presets_toml, shipped,
};
use rollsweep_study::StudyError;

use crate::cli::CalibrateArgs;
use crate::exit::{CmdResult, Failure};

pub fn run(args: &CalibrateArgs) -> CmdResult {
    let free = args
        .free
        .iter()
        .map(|name| {
            Knob::from_cli(name).ok_or_else(|| {
                Failure::Input(format!(
                    "--free {name}: unknown parameter (known: grip, sis, rate, ratio)"
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let cal = calibrate(&Case::default(), &free)?;
    let file = CalibrationFile::from_calibration(&cal);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "calibration": cal, "shipped": shipped() })
            )?
        );
    } else {
        let p = cal.params;
        println!("Joint calibration of the reference case (tyre A, 54 km/h, fishhook 1a, no road)");
        println!(
            "  free: {}; weighted least squares, cost {:.4} (uncalibrated {:.4}), {} iterations",
            free.iter()
                .map(|k| k.cli_name())
                .collect::<Vec<_>>()
                .join(", "),
            cal.cost,
            cal.cost_uncalibrated,
            cal.iterations
        );
        println!(
            "  grip scale {:.6} ({:+.2} %), SIS multiplier {:.4} (NHTSA 6.5), fishhook rate {:.1} deg/s (NHTSA 720; {:.2} deg/s at the road wheels), steering ratio {:.3}, amplitude {:.1} deg",
            p.grip_scale,
            (p.grip_scale - 1.0) * 100.0,
            p.sis_multiplier,
            p.fishhook_rate_dps,
            p.fishhook_rate_dps / p.steering_ratio,
            p.steering_ratio,
            cal.amplitude_deg
        );
        println!(
            "  {:<16} {:>10} {:>10} {:>10} {:>9} {:>8}  source",
            "figure", "paper", "sigma", "engine", "rel. %", "resid."
        );
        for r in &cal.residuals {
            println!(
                "  {:<16} {:>10.4} {:>10.4} {:>10.4} {:>+9.2} {:>+8.2}  {}",
                r.target.figure,
                r.target.value,
                r.target.sigma,
                r.predicted,
                r.relative_pct,
                r.weighted,
                r.target.source
            );
        }
        let s = shipped();
        println!(
            "  shipped (crates/model/data/calibration.toml): grip {:.6}, SIS multiplier {:.6}, fishhook rate {}, ratio {}",
            s.params.grip_scale,
            s.params.sis_multiplier,
            s.params.fishhook_rate_dps,
            s.params.steering_ratio
        );
    }
    if let Some(dir) = &args.write {
        for (name, text) in [
            (
                "tyres.toml",
                presets_toml(&build_presets(file.params.grip_scale)),
            ),
            ("calibration.toml", file.to_toml()),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(StudyError::io(&path))?;
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
