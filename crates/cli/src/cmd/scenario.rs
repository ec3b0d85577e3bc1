//! From flags to a validated [`Scenario`]: each flag is a path override, so errors name
//! the flag and the value.

use rollsweep_study::{Scenario, StudyError};

use crate::cli::ScenarioArgs;
use crate::exit::Failure;

/// One flag as a scenario override.
struct Override {
    flag: &'static str,
    path: &'static str,
    value: toml::Value,
}

fn float(flag: &'static str, path: &'static str, v: Option<f64>) -> Option<Override> {
    v.map(|x| Override {
        flag,
        path,
        value: toml::Value::Float(x),
    })
}

fn string(flag: &'static str, path: &'static str, v: &Option<String>) -> Option<Override> {
    v.as_ref().map(|x| Override {
        flag,
        path,
        value: toml::Value::String(x.clone()),
    })
}

/// Parses the value of `--set KEY=VALUE`: TOML syntax, or a bare word as a string.
pub fn parse_set(item: &str) -> Result<(String, toml::Value), Failure> {
    let (key, raw) = item
        .split_once('=')
        .ok_or_else(|| Failure::Input(format!("--set {item}: expected KEY=VALUE")))?;
    let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    Ok((key.trim().to_string(), value))
}

/// `--class`'s value as a file writes it (a capital), refusing anything but one letter
/// A..H as typed, so that the message echoes what the user wrote.
fn iso_class_flag(class: Option<&str>) -> Result<Option<String>, Failure> {
    let Some(c) = class else { return Ok(None) };
    let upper = c.to_uppercase();
    if matches!(
        upper.as_str(),
        "A" | "B" | "C" | "D" | "E" | "F" | "G" | "H"
    ) {
        Ok(Some(upper))
    } else {
        Err(Failure::Input(format!(
            "--class {c}: not an ISO 8608 road class; known: A, B, C, D, E, F, G, H (either case)"
        )))
    }
}

/// Builds the scenario from an optional file and the flags, in this order: file, --road
/// (which resets the road table), the other flags, then each --set.
pub fn build(args: &ScenarioArgs) -> Result<Scenario, Failure> {
    let mut scenario = match &args.case {
        Some(path) => {
            let text = rollsweep_study::input::read_text(path)?;
            Scenario::from_toml(&text, &path.display().to_string())?
        }
        None => Scenario::default(),
    };
    if let Some(kind) = &road_kind(args, &scenario)? {
        let mut road = toml::Table::new();
        road.insert("kind".into(), toml::Value::String(kind.clone()));
        if kind == "periodic" {
            // A periodic road needs an amplitude and a wavelength (or a frequency, given
            // by --set): the paper's section 4.1.
            road.insert("amplitude_m".into(), toml::Value::Float(0.02));
            let sets_frequency = args
                .set
                .iter()
                .any(|s| parse_set(s).is_ok_and(|(key, _)| key == "road.frequency_hz"));
            if !sets_frequency {
                road.insert("wavelength_m".into(), toml::Value::Float(13.0));
            }
        }
        scenario = apply(&scenario, "--road", "road", toml::Value::Table(road))?;
    }
    let flags = [
        string("--tyre", "tyre", &args.tyre),
        float("--speed-kmh", "speed_kmh", args.speed_kmh),
        string("--manoeuvre", "manoeuvre.kind", &args.manoeuvre),
        float(
            "--amplitude-deg",
            "manoeuvre.amplitude_deg",
            args.amplitude_deg,
        ),
        float(
            "--steering-ratio",
            "manoeuvre.steering_ratio",
            args.steering_ratio,
        ),
        float("--start-s", "manoeuvre.start_s", args.start_s),
        string("--direction", "manoeuvre.direction", &args.direction),
        float("--dt", "dt_s", args.dt),
        float("--duration", "duration_s", args.duration),
        string("--contact", "contact", &args.contact),
        string("--roll-equation", "roll_equation", &args.roll_equation),
        string("--slip-angle", "slip_angle", &args.slip_angle),
        // Classes are capitals in files; the flag takes `c` as `--tyre` takes `a`.
        string(
            "--class",
            "road.class",
            &iso_class_flag(args.class.as_deref())?,
        ),
        string("--coherence", "road.coherence", &args.coherence),
        string("--mode", "road.mode", &args.mode),
        float("--phase-deg", "road.phase_deg", args.phase_deg),
        float(
            "--road-phase-deg",
            "road.road_phase_deg",
            args.road_phase_deg,
        ),
        float("--wavelength-m", "road.wavelength_m", args.wavelength_m),
        float("--amplitude-m", "road.amplitude_m", args.amplitude_m),
    ];
    for o in flags.into_iter().flatten() {
        scenario = apply(&scenario, o.flag, o.path, o.value)?;
    }
    if args.stop_at_lift_off {
        scenario.case.stop_at_two_wheel_lift = true;
    }
    // In range: `cli::parse_seed` checked it.
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    for item in &args.set {
        let (key, value) = parse_set(item)?;
        scenario = scenario
            .with_override(&key, value, "--set")
            .map_err(|e| Failure::Input(e.to_string()))?;
    }
    Ok(scenario)
}

/// The road `--road` names or, on a scenario without a road, the one the road flags
/// imply: `--class`, `--coherence` or `--mode` an ISO road, `--phase-deg`,
/// `--road-phase-deg`, `--wavelength-m` or `--amplitude-m` a periodic one (said on
/// stderr). Flags of both kinds without `--road` are refused.
fn road_kind(args: &ScenarioArgs, scenario: &Scenario) -> Result<Option<String>, Failure> {
    if args.road.is_some() || !matches!(scenario.road, rollsweep_road::RoadSpec::None) {
        return Ok(args.road.clone());
    }
    let given = |flags: &[(&'static str, bool)]| -> Vec<&'static str> {
        flags.iter().filter(|f| f.1).map(|f| f.0).collect()
    };
    let iso = given(&[
        ("--class", args.class.is_some()),
        ("--coherence", args.coherence.is_some()),
        ("--mode", args.mode.is_some()),
    ]);
    let periodic = given(&[
        ("--phase-deg", args.phase_deg.is_some()),
        ("--road-phase-deg", args.road_phase_deg.is_some()),
        ("--wavelength-m", args.wavelength_m.is_some()),
        ("--amplitude-m", args.amplitude_m.is_some()),
    ]);
    match (iso.is_empty(), periodic.is_empty()) {
        (true, true) => Ok(None),
        (false, false) => Err(Failure::Input(format!(
            "{} (ISO road) and {} (periodic road) without --road: choose one with --road iso|periodic",
            iso.join(", "),
            periodic.join(", ")
        ))),
        (false, true) => {
            eprintln!("note: {} implies --road iso", iso.join(", "));
            Ok(Some("iso".into()))
        }
        (true, false) => {
            eprintln!("note: {} implies --road periodic", periodic.join(", "));
            Ok(Some("periodic".into()))
        }
    }
}

fn apply(s: &Scenario, flag: &str, path: &str, value: toml::Value) -> Result<Scenario, Failure> {
    s.with_override(path, value.clone(), flag)
        .map_err(|e| match e {
            StudyError::Invalid { reason, .. } => {
                Failure::Input(format!("{flag} {value}: {reason}"))
            }
            other => Failure::from(other),
        })
}

/// Maps a validation error's key back to the flag that set it, for the message.
pub fn name_flag(message: String) -> String {
    const KEYS: [(&str, &str); 10] = [
        ("speed_kmh", "--speed-kmh"),
        ("dt_s", "--dt"),
        ("duration_s", "--duration"),
        ("manoeuvre.amplitude_deg", "--amplitude-deg"),
        ("manoeuvre.steering_ratio", "--steering-ratio"),
        ("manoeuvre.start_s", "--start-s"),
        ("road.amplitude_m", "--amplitude-m"),
        ("road.wavelength_m", "--wavelength-m"),
        ("road.phase_deg", "--phase-deg"),
        ("tyre", "--tyre"),
    ];
    for (key, flag) in KEYS {
        if message.starts_with(&format!("{key} ")) || message.contains(&format!(": {key} ")) {
            return format!("{message} (flag {flag})");
        }
    }
    message
}
