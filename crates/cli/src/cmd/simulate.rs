//! `rollsweep simulate`: one scenario, its summary, JSON and trace.

use std::process::ExitCode;

use rollsweep_model::{AmplitudeSource, Summary};
use rollsweep_study::scenario::SimulateJson;
use rollsweep_study::{ResolvedScenario, RunReport, Scenario, TraceRecorder};

use super::scenario::{build, name_flag};
use crate::cli::SimulateArgs;
use crate::exit::{BAD_RESULT, CmdResult, Failure};

/// Builds and resolves a scenario from flags, naming the flag in errors.
pub fn resolve(args: &crate::cli::ScenarioArgs) -> Result<(Scenario, ResolvedScenario), Failure> {
    let scenario = build(args)?;
    let resolved = scenario
        .resolve()
        .map_err(|e| Failure::Input(name_flag(e.to_string())))?;
    Ok((scenario, resolved))
}

pub fn run(args: &SimulateArgs) -> CmdResult {
    if let Some(path) = &args.trace {
        rollsweep_study::table::check_table_path(path, "--trace")?;
    }
    let (scenario, resolved) = resolve(&args.scenario)?;
    let mut trace = TraceRecorder::default();
    let run = if args.trace.is_some() {
        resolved.run(&mut trace)
    } else {
        resolved.run(&mut ())
    };
    if let Some(path) = &args.trace {
        trace.table().write(path)?;
    }
    let report = RunReport::new(&run);
    let failed = args.fail_on_diverged && report.status == "diverged";
    if args.json {
        let json = SimulateJson::new(&scenario, &resolved, report);
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        print_summary(&scenario, &resolved, &report);
    }
    Ok(if failed {
        ExitCode::from(BAD_RESULT)
    } else {
        ExitCode::SUCCESS
    })
}

fn print_summary(s: &Scenario, r: &ResolvedScenario, report: &RunReport) {
    let c = &r.case;
    let m = &s.case.manoeuvre;
    let source = match c.amplitude_source {
        AmplitudeSource::SisRule {
            sis_handwheel_deg,
            multiplier,
            speed_kmh,
            ay_g,
            ..
        } => format!(
            "NHTSA rule: {multiplier} x {sis_handwheel_deg:.2} deg (SIS at {speed_kmh} km/h reaching {ay_g} g)"
        ),
        AmplitudeSource::Given => "given".into(),
        AmplitudeSource::None => "-".into(),
    };
    println!("rollsweep simulate");
    println!(
        "  tyre {}  speed {} km/h  manoeuvre {}  direction {}",
        c.tyre_name,
        s.case.speed_kmh,
        m.kind.name(),
        super::input_name(&m.direction)
    );
    println!(
        "  handwheel amplitude {:.2} deg ({source}), steering ratio {}",
        c.amplitude_deg, m.steering_ratio
    );
    println!(
        "  road {}  seed {}  contact {}  {} dt {} s  duration {} s  peak samples/step {}{}",
        s.road.kind(),
        s.seed,
        super::input_name(&s.case.contact),
        super::input_name(&c.integration.scheme),
        c.integration.dt_s,
        c.integration.duration_s,
        c.integration.peak_samples,
        if c.integration.road_response {
            "  road response"
        } else {
            ""
        }
    );
    println!(
        "  status {}{}",
        report.status,
        report
            .reason
            .as_deref()
            .map(|r| format!(" ({r})"))
            .unwrap_or_default()
    );
    let x: &Summary = &report.summary;
    println!();
    println!(
        "  peak RCF1n            {:>10.4}   at {:.3} s",
        x.peak_rcf1n, x.t_peak_rcf1n_s
    );
    println!("  min RCF1              {:>10.4}   m/s^2", x.min_rcf1_mps2);
    println!("  peak RCF2             {:>10.4}", x.peak_rcf2);
    println!(
        "  peak RCF3 (LTR)       {:>10.4}   at {:.3} s",
        x.peak_rcf3, x.t_peak_rcf3_s
    );
    println!(
        "  max |ay|              {:>10.3}   m/s^2",
        x.max_abs_ay_mps2
    );
    println!("  max |roll|            {:>10.3}   deg", x.max_abs_roll_deg);
    println!(
        "  max |roll rate|       {:>10.3}   deg/s",
        x.max_abs_roll_rate_dps
    );
    println!(
        "  max |alpha| front     {:>10.3}   deg",
        x.max_abs_alpha_front_deg
    );
    println!(
        "  max |alpha| rear      {:>10.3}   deg",
        x.max_abs_alpha_rear_deg
    );
    println!(
        "  two-wheel lift-off    {:>10}{}",
        x.two_wheel_lift,
        x.t_two_wheel_lift_s
            .map(|t| format!("   at {t:.3} s"))
            .unwrap_or_default()
    );
    println!("  model's range         {:>10}", validity_text(x));
    println!();
    println!("  tyre        min Fz [N]   max Fz [N]   min Fy [N]   max Fy [N]");
    for (i, name) in ["1 LF", "2 LR", "3 RF", "4 RR"].iter().enumerate() {
        println!(
            "  {name:<8} {:>12.0} {:>12.0} {:>12.0} {:>12.0}",
            x.min_fz_n[i], x.max_fz_n[i], x.min_fy_n[i], x.max_fy_n[i]
        );
    }
}

/// "ok", or the first assumption the run left, when, and the value past the limit.
fn validity_text(x: &Summary) -> String {
    use rollsweep_model::validity::Assumption;
    match &x.validity {
        None => "ok".into(),
        Some(v) => {
            let value = match v.assumption {
                Assumption::SmallAngleRoll => format!("roll {:.2} deg", v.value),
                Assumption::ContactTension => format!("tyre load {:.0} N", v.value),
                Assumption::VerticalLoad => format!("total load {:.0} N", v.value),
            };
            format!("left: {} at {:.3} s ({value})", v.assumption.name(), v.t_s)
        }
    }
}
