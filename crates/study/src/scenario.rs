//! A scenario: one [`Case`] of the model plus its road and road seed. This is what
//! `rollsweep simulate` runs and what a study's job runs.

use serde::{Deserialize, Serialize};

use rollsweep_model::{
    AmplitudeSource, Case, Contact, MagicFormula, Manoeuvre, ModelError, Recorder, ResolvedCase,
    RollEquation, Run, Scheme, SlipAngle, Status, Summary, Surface, Vehicle,
};
use rollsweep_road::{Road, RoadSpec};

use crate::StudyError;

/// A case, its road and the road's 64-bit seed. In TOML the case's keys sit at the top
/// level beside a `[road]` table and `seed`:
///
/// ```toml
/// tyre = "A"
/// speed_kmh = 54.0
/// seed = 7
/// [manoeuvre]
/// kind = "fishhook"
/// [road]
/// kind = "iso"
/// class = "C"
/// coherence = "coh3"
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Scenario {
    /// The vehicle, tyre, manoeuvre, speed, options and step.
    #[serde(flatten)]
    pub case: Case,
    /// The road (default: none).
    #[serde(default)]
    pub road: RoadSpec,
    /// Road seed (ISO roads only).
    #[serde(default)]
    pub seed: u64,
}

// Hand-written because serde's `flatten` silently drops `deny_unknown_fields`: the
// case is read from what is left after `road` and `seed`, so an unknown top-level key
// is still an error.
impl<'de> Deserialize<'de> for Scenario {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let road = match table.remove("road") {
            Some(v) => road_from_value(v).map_err(D::Error::custom)?,
            None => RoadSpec::default(),
        };
        let seed = match table.remove("seed") {
            Some(toml::Value::Integer(i)) if i >= 0 => i as u64,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "seed = {other}: must be an integer >= 0"
                )));
            }
            None => 0,
        };
        let case = from_value(toml::Value::Table(table), "").map_err(|e| {
            // An unknown top-level key: the case's own keys are listed; `road` and `seed`
            // are taken before the case is read, so name them too.
            let top_level = e.split(": ").next().is_some_and(|path| !path.contains('.'));
            if top_level && e.contains("unknown field") {
                D::Error::custom(e + ", `road`, `seed`")
            } else {
                D::Error::custom(e)
            }
        })?;
        Ok(Self { case, road, seed })
    }
}

/// Reads the `[road]` table. Read through its `kind` tag, serde buffers the table and
/// loses the key paths of errors, so the variant's own struct (each denies unknown keys)
/// is read directly.
fn road_from_value(v: toml::Value) -> Result<RoadSpec, String> {
    let toml::Value::Table(mut t) = v else {
        return from_value(v, "road");
    };
    let kind = t
        .get("kind")
        .and_then(toml::Value::as_str)
        .map(str::to_owned);
    match kind.as_deref() {
        Some("periodic") => {
            t.remove("kind");
            from_value(toml::Value::Table(t), "road").map(RoadSpec::Periodic)
        }
        Some("iso") => {
            t.remove("kind");
            from_value(toml::Value::Table(t), "road").map(RoadSpec::Iso)
        }
        _ => from_value(toml::Value::Table(t), "road"),
    }
}

/// Reads `T` from a detached TOML value (which has lost its positions) found at key
/// `at` ("" for the top level), naming the key path of an error:
/// `vehicle.cg_height_m: invalid type: ..`.
pub(crate) fn from_value<T: serde::de::DeserializeOwned>(
    v: toml::Value,
    at: &str,
) -> Result<T, String> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let inner = e.path().to_string();
        let message = e.into_inner().message().trim_end().to_string();
        let path = match (at, inner.as_str()) {
            (at, ".") => at.to_string(),
            ("", inner) => inner.to_string(),
            (at, inner) => format!("{at}.{inner}"),
        };
        if path.is_empty() {
            message
        } else {
            format!("{path}: {message}")
        }
    })
}

/// A scenario with its model resolved and its road generated.
#[derive(Debug, Clone)]
pub struct ResolvedScenario {
    /// The resolved model case.
    pub case: ResolvedCase,
    /// The generated road.
    pub road: Road,
}

impl Scenario {
    /// Resolves the case (NHTSA amplitude) and generates the road.
    pub fn resolve(&self) -> Result<ResolvedScenario, StudyError> {
        let case = self
            .case
            .resolve_on(self.surface())
            .map_err(StudyError::Model)?;
        let road = self.generate_road()?;
        Ok(ResolvedScenario { case, road })
    }

    /// The road as the case's default integration settings see it (smooth, or rough
    /// with its roughness).
    pub fn surface(&self) -> Surface {
        match self.road.gd_n0_m3() {
            Some(gd_n0_m3) => Surface::Rough { gd_n0_m3 },
            None => Surface::Smooth,
        }
    }

    /// Generates the road for this scenario's speed, wheelbase, duration and seed.
    pub fn generate_road(&self) -> Result<Road, StudyError> {
        let c = &self.case;
        if !(c.speed_kmh.is_finite() && c.speed_kmh > 0.0) {
            return Err(StudyError::Model(ModelError::invalid(
                "speed_kmh",
                c.speed_kmh,
                "must be > 0",
            )));
        }
        Road::generate(
            &self.road,
            c.speed_kmh / 3.6,
            c.vehicle.wheelbase_m(),
            c.duration_s,
            self.seed,
        )
        .map_err(StudyError::Road)
    }

    /// Parses TOML text; `origin` names the source in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, StudyError> {
        toml::from_str(text).map_err(|e| StudyError::Parse {
            origin: origin.into(),
            message: e.to_string().trim_end().to_string(),
        })
    }

    /// Serialises to a TOML value tree (for path overrides).
    pub fn to_value(&self) -> Result<toml::Value, StudyError> {
        Ok(toml::Value::try_from(self)?)
    }

    /// Rebuilds from a value tree, rejecting unknown keys and wrong types.
    pub fn from_value(value: toml::Value, origin: &str) -> Result<Self, StudyError> {
        value
            .try_into()
            .map_err(|e: toml::de::Error| StudyError::Parse {
                origin: origin.into(),
                message: e.to_string(),
            })
    }

    /// Sets `path` (dotted, e.g. `vehicle.cg_height_m` or `road.class`) to `value`.
    pub fn with_override(
        &self,
        path: &str,
        value: toml::Value,
        origin: &str,
    ) -> Result<Self, StudyError> {
        let mut tree = self.to_value()?;
        set_path(&mut tree, path, value.clone()).map_err(|reason| StudyError::Invalid {
            origin: origin.into(),
            key: path.into(),
            value: value.to_string(),
            reason,
        })?;
        Self::from_value(tree, origin).map_err(|e| match e {
            StudyError::Parse { origin, message } => {
                // The message names the key path too: say it once.
                let message = message.trim().replace('\n', " ");
                let reason = message
                    .strip_prefix(&format!("{path}: "))
                    .map_or(message.clone(), str::to_owned);
                StudyError::Invalid {
                    origin,
                    key: path.into(),
                    value: value.to_string(),
                    reason,
                }
            }
            other => other,
        })
    }
}

/// Sets a dotted path in a TOML tree. Intermediate tables must exist (every table of a
/// resolved scenario does); the leaf may be new (optional keys are omitted when unset).
pub fn set_path(tree: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), String> {
    let mut node = tree;
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("empty path segment".into());
    }
    let (leaf, parents) = parts.split_last().ok_or("empty path")?;
    for (depth, part) in parents.iter().enumerate() {
        node = match node {
            toml::Value::Table(t) => t.get_mut(*part).ok_or_else(|| {
                format!("no table `{}` in the scenario", parts[..=depth].join("."))
            })?,
            _ => return Err(format!("`{}` is not a table", parts[..depth].join("."))),
        };
    }
    match node {
        toml::Value::Table(t) => {
            t.insert((*leaf).to_string(), value);
            Ok(())
        }
        _ => Err(format!("`{}` is not a table", parents.join("."))),
    }
}

impl ResolvedScenario {
    /// Runs it, sampling into `recorder`.
    pub fn run<O: Recorder + ?Sized>(&self, recorder: &mut O) -> Run {
        let road = &self.road;
        self.case.run_on(|t| road.heights(t), recorder)
    }
}

/// A short hex hash of what this build of the model computes: every figure, to the
/// bit, of two reference runs (the paper's fishhook for 4 s without road, and on an
/// ISO class C coh3 road of seed 1). Two builds with the same fingerprint give the same
/// numbers on these runs; a change to the model, the road generator or the integration
/// changes it. Recorded in the lock, so a folder written by another build is never
/// resumed or merged into ([`crate::store::Lock::check_same_build`]). Computed once per
/// process (a few milliseconds).
pub fn model_fingerprint() -> &'static str {
    static FINGERPRINT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    FINGERPRINT.get_or_init(|| {
        use sha2::{Digest, Sha256};
        let flat = Scenario {
            case: Case {
                duration_s: 4.0,
                ..Case::default()
            },
            ..Scenario::default()
        };
        let mut rough = flat.clone();
        rough.road = RoadSpec::Iso(Default::default());
        rough.seed = 1;
        let mut h = Sha256::new();
        for s in [&flat, &rough] {
            match s.resolve() {
                Ok(r) => {
                    let run = r.run(&mut ());
                    h.update(RunReport::new(&run).status.as_bytes());
                    for f in rollsweep_model::FIGURES {
                        let bits = (f.get)(&run.summary).map_or(u64::MAX, f64::to_bits);
                        h.update(bits.to_le_bytes());
                    }
                }
                Err(e) => h.update(e.to_string().as_bytes()),
            }
        }
        h.finalize()[..8]
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    })
}

/// The per-run figures reported by `simulate --json` and stored per job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// "ok", "stopped_at_lift_off" or "diverged".
    pub status: &'static str,
    /// Why a run diverged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// When the run ended early \[s\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t_end_s: Option<f64>,
    /// The peaks.
    #[serde(flatten)]
    pub summary: Summary,
}

impl RunReport {
    /// From a run.
    pub fn new(run: &Run) -> Self {
        let (status, reason, t_end_s) = match &run.status {
            Status::Ok => ("ok", None, None),
            Status::StoppedAtLiftOff { t_s } => ("stopped_at_lift_off", None, Some(*t_s)),
            Status::Diverged { t_s, reason } => ("diverged", Some(reason.clone()), Some(*t_s)),
        };
        Self {
            status,
            reason,
            t_end_s,
            summary: run.summary.clone(),
        }
    }
}

/// The JSON object of `simulate --json`: the figures at the top level, then the
/// resolved inputs. The CLI and the Python `simulate()` print the same object.
#[derive(Debug, Serialize)]
pub struct SimulateJson<'a> {
    #[serde(flatten)]
    report: RunReport,
    tyre: &'a str,
    speed_kmh: f64,
    manoeuvre: &'a Manoeuvre,
    amplitude_deg: f64,
    amplitude_source: AmplitudeSource,
    steering_ratio: f64,
    contact: Contact,
    roll_equation: RollEquation,
    slip_angle: SlipAngle,
    dt_s: f64,
    duration_s: f64,
    /// Integration scheme, peak samples per step and the road-response integration, as
    /// resolved for the road.
    scheme: Scheme,
    peak_samples: u32,
    road_response: bool,
    road: &'a RoadSpec,
    seed: u64,
    tyre_coefficients: MagicFormula,
    vehicle: &'a Vehicle,
}

impl<'a> SimulateJson<'a> {
    /// The figures of `report`, a run of `resolved`, and the inputs of `scenario`.
    pub fn new(scenario: &'a Scenario, resolved: &'a ResolvedScenario, report: RunReport) -> Self {
        let c = &resolved.case;
        Self {
            report,
            tyre: &c.tyre_name,
            speed_kmh: scenario.case.speed_kmh,
            manoeuvre: &scenario.case.manoeuvre,
            amplitude_deg: c.amplitude_deg,
            amplitude_source: c.amplitude_source,
            steering_ratio: scenario.case.manoeuvre.steering_ratio,
            contact: scenario.case.contact,
            roll_equation: scenario.case.roll_equation,
            slip_angle: scenario.case.slip_angle,
            dt_s: c.integration.dt_s,
            duration_s: c.integration.duration_s,
            scheme: c.integration.scheme,
            peak_samples: c.integration.peak_samples,
            road_response: c.integration.road_response,
            road: &scenario.road,
            seed: scenario.seed,
            tyre_coefficients: c.model.tyre,
            vehicle: &scenario.case.vehicle,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_toml_with_road_table() {
        let s = Scenario::from_toml(
            "speed_kmh = 72.0\nseed = 9\n[vehicle]\ncg_height_m = 0.6\n[road]\nkind = \"iso\"\nclass = \"D\"\n",
            "test",
        )
        .unwrap();
        assert_eq!(s.case.speed_kmh, 72.0);
        assert_eq!(s.case.vehicle.cg_height_m, 0.6);
        assert_eq!(s.seed, 9);
        assert!(matches!(s.road, RoadSpec::Iso(_)));
    }

    #[test]
    fn unknown_keys_are_rejected_at_every_level() {
        for text in [
            "speed_kmh = 54.0\nspeed = 3.0",
            "[vehicle]\nmass = 3.0",
            "[road]\nkind = \"iso\"\nklass = \"C\"",
        ] {
            let e = Scenario::from_toml(text, "f.toml").unwrap_err().to_string();
            assert!(e.contains("f.toml") && e.contains("unknown"), "{text}: {e}");
        }
    }

    #[test]
    fn wrong_types_name_the_key_path() {
        for (text, path) in [
            ("speed_kmh = \"fast\"", "speed_kmh:"),
            ("[vehicle]\ncg_height_m = \"x\"", "vehicle.cg_height_m:"),
            (
                "[road]\nkind = \"iso\"\nenvelope_m = \"wide\"",
                "road.envelope_m:",
            ),
            (
                "[road]\nkind = \"periodic\"\namplitude_m = true",
                "road.amplitude_m:",
            ),
            ("[manoeuvre]\nstart_s = true", "manoeuvre.start_s:"),
        ] {
            let e = Scenario::from_toml(text, "f.toml").unwrap_err().to_string();
            assert!(e.contains("f.toml") && e.contains(path), "{text}: {e}");
        }
        // An unknown key's list of valid keys includes the two read beside the case.
        let e = Scenario::from_toml("sped_kmh = 5", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`road`, `seed`"), "{e}");
        let e = Scenario::from_toml("[vehicle]\nmass = 5", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("vehicle.mass") && !e.contains("`seed`"), "{e}");
    }

    #[test]
    fn overrides_by_path() {
        let base = Scenario::default();
        let s = base
            .with_override("vehicle.roll_arm_m", toml::Value::Float(0.3), "cli")
            .unwrap();
        assert_eq!(s.case.vehicle.roll_arm_m, 0.3);
        let s = base
            .with_override("manoeuvre.amplitude_deg", toml::Value::Float(200.0), "cli")
            .unwrap();
        assert_eq!(s.case.manoeuvre.amplitude_deg, Some(200.0));
        let e = base
            .with_override("vehicle.wheel_base", toml::Value::Float(3.0), "cli")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("vehicle.wheel_base") && e.contains("unknown"),
            "{e}"
        );
        let e = base
            .with_override("nothing.here", toml::Value::Float(3.0), "cli")
            .unwrap_err()
            .to_string();
        assert!(e.contains("nothing"), "{e}");
        let e = base
            .with_override("speed_kmh", toml::Value::String("fast".into()), "cli")
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed_kmh") && e.contains("fast"), "{e}");
    }

    #[test]
    fn a_road_run_differs_from_the_flat_run_and_is_reproducible() {
        let flat = Scenario::default().resolve().unwrap().run(&mut ());
        let rough = Scenario {
            road: toml::from_str("kind = \"iso\"\nclass = \"C\"").unwrap(),
            seed: 3,
            ..Scenario::default()
        };
        let (a, b) = (
            rough.resolve().unwrap().run(&mut ()),
            rough.resolve().unwrap().run(&mut ()),
        );
        assert_eq!(a, b);
        assert_ne!(a.summary.peak_rcf1n, flat.summary.peak_rcf1n);
    }
}
