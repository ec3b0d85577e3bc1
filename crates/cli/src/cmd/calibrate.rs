//! `rollsweep calibrate`: re-derives tyre A's grip scale and, with --write, the tyre file.

use std::process::ExitCode;

use rollsweep_model::calibrate::{
    TABLE6_REFERENCE_PEAK_RCF1N, build_presets, calibrate_grip, presets_toml, shipped_grip_scale,
};
use rollsweep_model::{Case, Surface};
use rollsweep_study::StudyError;

use crate::cli::CalibrateArgs;
use crate::exit::CmdResult;

pub fn run(args: &CalibrateArgs) -> CmdResult {
    let cal = calibrate_grip(&Case::default(), TABLE6_REFERENCE_PEAK_RCF1N)?;
    let shipped = shipped_grip_scale();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "calibration": cal, "shipped_grip_scale": shipped })
            )?
        );
    } else {
        let step = Case::default().step_on(Surface::Smooth);
        println!(
            "Reference case: tyre A, 54 km/h, fishhook 1a (NHTSA SIS amplitude), no road, dt {} ms",
            step * 1e3
        );
        println!("  target peak RCF1n (Table 6)        {:.4}", cal.target);
        println!(
            "  with the Table 2 tyre (grip x1)    {:.4}",
            cal.peak_rcf1n_table2
        );
        println!(
            "  grip scale found                   {:.6}  ({:+.2} % peak force and cornering stiffness)",
            cal.grip_scale,
            (cal.grip_scale - 1.0) * 100.0
        );
        println!(
            "  peak RCF1n with it                 {:.4}",
            cal.peak_rcf1n_calibrated
        );
        println!("  shipped grip scale (data/tyres.toml) {shipped:.6}");
    }
    if let Some(path) = &args.write {
        std::fs::write(path, presets_toml(&build_presets(cal.grip_scale)))
            .map_err(StudyError::io(path))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
