//! `rollsweep modal` and `rollsweep freq-response`.

use std::process::ExitCode;

use rollsweep_model::linear::{
    DOF_NAMES, GravityStiffness, Input, ModeReport, ResponseReport, frequency_responses, modes,
};

use super::scenario::build;
use crate::cli::{FreqArgs, ModalArgs};
use crate::exit::{CmdResult, Failure};

/// The most frequency points `freq-response` computes.
const MAX_POINTS: usize = 100_000;

/// The vehicle's own checks and the model's documented ranges (unless the case allows
/// going outside them): modal analysis of a 1e308 inertia is a table of NaN.
fn checked(scenario: &rollsweep_study::Scenario) -> Result<(), Failure> {
    scenario.case.vehicle.validate()?;
    if !scenario.case.allow_out_of_range {
        rollsweep_model::range::check(&scenario.case)?;
    }
    Ok(())
}

pub fn modal(args: &ModalArgs) -> CmdResult {
    let scenario = build(&args.scenario)?;
    let v = scenario.case.vehicle;
    checked(&scenario)?;
    let gravity = if args.with_gravity {
        GravityStiffness::Included
    } else {
        GravityStiffness::Excluded
    };
    let modes = modes(&v, gravity);
    if args.json {
        let list: Vec<ModeReport> = modes.iter().map(ModeReport::from).collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "modes": list }))?
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "Undamped modes of the 7-DOF ride/roll model (16){}",
        if args.with_gravity {
            ", gravity term included"
        } else {
            ""
        }
    );
    println!("share of kinetic energy per DOF [%]");
    print!("{:>4} {:>9}", "mode", "f [Hz]");
    for n in DOF_NAMES {
        print!(" {n:>7}");
    }
    println!("  dominant");
    for (i, m) in modes.iter().enumerate() {
        print!("{:>4} {:>9.3}", i + 1, m.frequency_hz);
        for e in m.energy_pct {
            print!(" {e:>7.2}");
        }
        // Every DOF within 1 point of the largest share: the wheel-hop modes share
        // their energy between two or four wheels alike.
        let top = m.energy_pct.iter().copied().fold(0.0, f64::max);
        let dominant: Vec<&str> = DOF_NAMES
            .iter()
            .zip(m.energy_pct)
            .filter(|&(_, e)| e >= top - 1.0)
            .map(|(n, _)| *n)
            .collect();
        println!("  {}", dominant.join("+"));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn freq_response(args: &FreqArgs) -> CmdResult {
    // `--phase-deg` is the road input's left/right phase difference here, the same
    // quantity as a periodic road's (the scenario itself has no road).
    let mut scenario_args = args.scenario.clone();
    let road_phase_difference_deg = scenario_args.phase_deg.take().unwrap_or(180.0);
    let scenario = build(&scenario_args)?;
    let v = scenario.case.vehicle;
    checked(&scenario)?;
    if !(args.f_min > 0.0 && args.f_max > args.f_min && (3..=MAX_POINTS).contains(&args.points)) {
        return Err(Failure::Input(format!(
            "--f-min {} --f-max {} --points {}: need 0 < f_min < f_max and 3..={MAX_POINTS} points",
            args.f_min, args.f_max, args.points
        )));
    }
    let mut all = frequency_responses(
        &v,
        Input::LateralAcceleration,
        args.f_min,
        args.f_max,
        args.points,
    );
    all.extend(frequency_responses(
        &v,
        Input::Road {
            phase_deg: road_phase_difference_deg,
        },
        args.f_min,
        args.f_max,
        args.points,
    ));
    if args.json {
        let rows: Vec<ResponseReport> = all.iter().map(ResponseReport::from).collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "responses": rows }))?
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "Frequency responses of the damped ride/roll model, {}-{} Hz",
        args.f_min, args.f_max
    );
    println!(
        "(road input: unit right track, left lagging by {} deg; wheel bounce is zu1)",
        road_phase_difference_deg
    );
    for r in &all {
        let (input, unit) = match (r.input, r.output) {
            (Input::LateralAcceleration, rollsweep_model::linear::Output::Roll) => {
                ("lateral acceleration", "deg per m/s^2")
            }
            (Input::LateralAcceleration, _) => ("lateral acceleration", "mm per m/s^2"),
            (Input::Road { .. }, rollsweep_model::linear::Output::Roll) => ("road", "deg per m"),
            (Input::Road { .. }, _) => ("road", "m per m"),
        };
        let scale = match (r.input, r.output) {
            (_, rollsweep_model::linear::Output::Roll) => 180.0 / std::f64::consts::PI,
            (Input::LateralAcceleration, _) => 1000.0,
            _ => 1.0,
        };
        let res: Vec<String> = r.resonances_hz.iter().map(|f| format!("{f:.3}")).collect();
        println!();
        if r.peak_magnitude <= rollsweep_model::linear::ROUND_OFF_MAGNITUDE {
            println!(
                "{} <- {input}: no response (this input does not excite it; magnitudes are round-off)",
                super::input_name(&r.output)
            );
            continue;
        }
        println!(
            "{} <- {input}: peak {:.4} {unit} at {:.3} Hz; resonances [Hz]: {}",
            super::input_name(&r.output),
            r.peak_magnitude * scale,
            r.peak_hz,
            if res.is_empty() {
                "none".into()
            } else {
                res.join(", ")
            }
        );
        println!(
            "  {:>8} {:>14} {:>10}",
            "f [Hz]", "magnitude", "phase [deg]"
        );
        let step = (r.frequency_hz.len() / 12).max(1);
        for i in (0..r.frequency_hz.len()).step_by(step) {
            println!(
                "  {:>8.3} {:>14.6} {:>10.1}",
                r.frequency_hz[i],
                r.magnitude[i] * scale,
                r.phase_deg[i]
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
