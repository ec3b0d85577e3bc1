//! A complete single-run case as users write it, and its resolution to numbers.

use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::dynamics::{Contact, Model, ModelOptions, RollEquation, SlipAngle};
use crate::manoeuvre::{Manoeuvre, Steer};
use crate::simulate::{Integration, Recorder, Run, Scheme, simulate, sis_road_wheel_deg};
use crate::tyre::{MagicFormula, preset};
use crate::vehicle::Vehicle;

/// The tyre on all four corners: a preset name or explicit coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TyreSpec {
    /// A shipped preset: "A" (default, grip-calibrated), "A-table2", "B".
    Preset(String),
    /// Explicit Magic Formula coefficients.
    Custom(MagicFormula),
}

impl TyreSpec {
    /// Coefficients and a display name.
    pub fn resolve(&self) -> Result<(String, MagicFormula), ModelError> {
        match self {
            Self::Preset(name) => {
                let p = preset(name)?;
                Ok((p.name, p.coefficients))
            }
            Self::Custom(c) => Ok(("custom".into(), *c)),
        }
    }
}

/// One case: vehicle, tyre, manoeuvre, speed, model options and integration.
/// `Default` is the paper's reference case (tyre A, 54 km/h, fishhook 1a, no road).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Case {
    /// Vehicle parameters (preset: the paper's sedan; any field can be overridden).
    pub vehicle: Vehicle,
    /// Tyre.
    pub tyre: TyreSpec,
    /// Multiplier on the tyre's grip (peak force and cornering stiffness) [-].
    pub tyre_grip_scale: f64,
    /// Steering input.
    pub manoeuvre: Manoeuvre,
    /// Forward speed [km/h], constant.
    pub speed_kmh: f64,
    /// Contact model.
    pub contact: Contact,
    /// Roll equation.
    pub roll_equation: RollEquation,
    /// Slip-angle kinematics.
    pub slip_angle: SlipAngle,
    /// Fixed step \[s\]; unset: [`Case::step_on`]'s default for the road (10 ms on a
    /// smooth road, [`rough_road_step_s`] on a rough one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_s: Option<f64>,
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// Stop at two-wheel lift-off.
    pub stop_at_two_wheel_lift: bool,
    /// Peak samples per step (1, 2 or 4, see [`Integration::peak_samples`]); unset:
    /// 4 on a rough (ISO) road, 1 otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_samples: Option<u32>,
    /// Integrate against the wheels' road response (see
    /// [`Integration::road_response`]); unset: on a rough (ISO) road only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub road_response: Option<bool>,
    /// Integration scheme (see [`Scheme`]); unset: `adams4` on a rough (ISO) road where
    /// it is stable at the step (above ~10-15 km/h, [`crate::adams::check_stability`]),
    /// `rk4` otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scheme: Option<Scheme>,
}

impl Default for Case {
    fn default() -> Self {
        let integration = Integration::default();
        Self {
            vehicle: Vehicle::default(),
            tyre: TyreSpec::Preset("A".into()),
            tyre_grip_scale: 1.0,
            manoeuvre: Manoeuvre::fishhook(),
            speed_kmh: 54.0,
            contact: Contact::default(),
            roll_equation: RollEquation::default(),
            slip_angle: SlipAngle::default(),
            dt_s: None,
            duration_s: integration.duration_s,
            stop_at_two_wheel_lift: integration.stop_at_two_wheel_lift,
            peak_samples: None,
            road_response: None,
            scheme: None,
        }
    }
}

/// Where a handwheel amplitude came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case")]
pub enum AmplitudeSource {
    /// Given in the case.
    Given,
    /// NHTSA rule: multiplier x handwheel at `ay_g` in a simulated SIS test.
    SisRule {
        /// Road-wheel angle at which the SIS test reached `ay_g` \[deg\].
        sis_road_wheel_deg: f64,
        /// The SIS handwheel angle (road-wheel x steering ratio) \[deg\].
        sis_handwheel_deg: f64,
        /// Multiplier applied.
        multiplier: f64,
        /// SIS test speed [km/h].
        speed_kmh: f64,
        /// Lateral acceleration of the reading \[g\].
        ay_g: f64,
    },
    /// The manoeuvre has no amplitude (SIS ramp, straight).
    None,
}

/// A case with every number fixed, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedCase {
    /// The prepared model.
    pub model: Model,
    /// Tyre display name.
    pub tyre_name: String,
    /// The steering input.
    pub steer: Steer,
    /// Handwheel amplitude \[deg\] (0 for SIS).
    pub amplitude_deg: f64,
    /// How the amplitude was obtained.
    pub amplitude_source: AmplitudeSource,
    /// Step, duration, stop rule.
    pub integration: Integration,
}

impl Case {
    /// Model options of this case.
    pub fn options(&self) -> ModelOptions {
        ModelOptions {
            contact: self.contact,
            roll_equation: self.roll_equation,
            slip_angle: self.slip_angle,
        }
    }

    /// Integration settings of this case on a smooth road (flat or periodic).
    pub fn integration(&self) -> Integration {
        self.integration_on(false)
    }

    /// Integration settings of this case on a road that is `rough` (ISO: content up to
    /// the tyre envelope's cut-off) or not: unset options take the road's defaults
    /// ([`Integration::for_rough_road`]).
    pub fn integration_on(&self, rough: bool) -> Integration {
        let base = Integration {
            dt_s: self.step_on(rough),
            duration_s: self.duration_s,
            stop_at_two_wheel_lift: self.stop_at_two_wheel_lift,
            ..Integration::default()
        };
        let road_default = if rough { base.for_rough_road() } else { base };
        Integration {
            peak_samples: self.peak_samples.unwrap_or(road_default.peak_samples),
            road_response: self.road_response.unwrap_or(road_default.road_response),
            scheme: self.scheme.unwrap_or(road_default.scheme),
            ..road_default
        }
    }

    /// The step \[s\] on a `rough` road or a smooth one: `dt_s` if set, else the road's
    /// default.
    pub fn step_on(&self, rough: bool) -> f64 {
        self.dt_s.unwrap_or_else(|| {
            if rough {
                rough_road_step_s(self.speed_kmh)
            } else {
                Integration::default().dt_s
            }
        })
    }

    /// The tyre coefficients in force (preset times grip scale).
    pub fn tyre_coefficients(&self) -> Result<(String, MagicFormula), ModelError> {
        if !(self.tyre_grip_scale.is_finite() && self.tyre_grip_scale > 0.0) {
            return Err(ModelError::invalid(
                "tyre_grip_scale",
                self.tyre_grip_scale,
                "must be > 0",
            ));
        }
        let (name, mf) = self.tyre.resolve()?;
        Ok((name, mf.with_grip_scaled(self.tyre_grip_scale)))
    }

    /// Validates everything and fixes the steering amplitude (running the SIS test if
    /// the amplitude is not given), for a smooth road.
    pub fn resolve(&self) -> Result<ResolvedCase, ModelError> {
        self.resolve_on(false)
    }

    /// [`Case::resolve`] for a road that is `rough` or not (see [`Case::integration_on`]).
    pub fn resolve_on(&self, rough: bool) -> Result<ResolvedCase, ModelError> {
        if !(self.speed_kmh.is_finite() && self.speed_kmh > 0.0) {
            return Err(ModelError::invalid(
                "speed_kmh",
                self.speed_kmh,
                "must be > 0",
            ));
        }
        let mut integration = self.integration_on(rough);
        integration.validate()?;
        self.manoeuvre.validate()?;
        let (tyre_name, tyre) = self.tyre_coefficients()?;
        let model = Model::new(self.vehicle, tyre, self.options(), self.speed_kmh / 3.6)?;
        if integration.scheme == Scheme::Adams4
            && let Err(e) = crate::adams::check_stability(&model, 0.25 * integration.dt_s)
        {
            // Asked for by name, the scheme must be stable; as the rough-road default it
            // gives way to RK4 (slow speeds, where the lateral modes are fast).
            match self.scheme {
                Some(_) => return Err(e),
                None => integration.scheme = Scheme::Rk4,
            }
        }
        let m = &self.manoeuvre;
        let (amplitude_deg, amplitude_source) = match (m.kind, m.amplitude_deg) {
            (kind, _) if !kind.has_amplitude() => (0.0, AmplitudeSource::None),
            (_, Some(a)) => (a, AmplitudeSource::Given),
            (_, None) => {
                let sis_model = model.at_speed(m.sis.speed_kmh / 3.6)?;
                let rw = sis_road_wheel_deg(
                    &sis_model,
                    m.sis.ay_g,
                    m.sis.rate_dps / m.steering_ratio,
                    self.step_on(false),
                )?;
                let hw = rw * m.steering_ratio;
                let multiplier = m.sis_multiplier();
                (
                    multiplier * hw,
                    AmplitudeSource::SisRule {
                        sis_road_wheel_deg: rw,
                        sis_handwheel_deg: hw,
                        multiplier,
                        speed_kmh: m.sis.speed_kmh,
                        ay_g: m.sis.ay_g,
                    },
                )
            }
        };
        Ok(ResolvedCase {
            model,
            tyre_name,
            steer: m.resolve(amplitude_deg),
            amplitude_deg,
            amplitude_source,
            integration,
        })
    }
}

impl ResolvedCase {
    /// Runs on the given road heights `road(t)` \[m\].
    pub fn run_on<R, O>(&self, road: R, recorder: &mut O) -> Run
    where
        R: Fn(f64) -> [f64; 4],
        O: Recorder + ?Sized,
    {
        simulate(&self.model, &self.steer, road, &self.integration, recorder)
    }

    /// Runs on a flat road.
    pub fn run_flat<O: Recorder + ?Sized>(&self, recorder: &mut O) -> Run {
        self.run_on(|_| [0.0; 4], recorder)
    }
}

/// Speed [km/h] up to which a rough road's default step is [`ROUGH_STEP_MAX_S`].
pub const ROUGH_STEP_SPEED_KMH: f64 = 54.0;

/// The longest default step on a rough road \[s\] (Adams-Bashforth at 3.1 ms, inside
/// its stability region at wheel hop with the margin of [`crate::adams::MARGIN`]).
pub const ROUGH_STEP_MAX_S: f64 = 0.0125;

/// The default step \[s\] on a rough (ISO) road at `speed_kmh`: [`ROUGH_STEP_MAX_S`] up
/// to [`ROUGH_STEP_SPEED_KMH`], then falling as `speed^-1.5` (72 km/h: 8.1 ms, 90
/// km/h: 5.8 ms, 120 km/h: 3.8 ms). The tyre-load and force peaks on a rough road are
/// sampling-limited, and the road's content sweeps up in frequency and grows in
/// amplitude with the speed; with this rule every peak of the reference fishhook stays
/// within 0.1 % of a run at a ten times smaller step at 36-120 km/h
/// (tests/convergence.rs).
pub fn rough_road_step_s(speed_kmh: f64) -> f64 {
    // x^1.5 as x sqrt(x): sqrt is correctly rounded everywhere, libm's pow is not (the
    // step, and so every result, must be the same bits on every platform).
    let x = (ROUGH_STEP_SPEED_KMH / speed_kmh).min(1.0);
    ROUGH_STEP_MAX_S * (x * x.sqrt())
}
