//! A complete single-run case as users write it, and its resolution to numbers;
//! [`range`]: the documented range of its parameters.

pub mod range;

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
    /// Run parameters outside their documented range ([`crate::range::RANGES`]).
    /// Default false: such a case is refused. Absent from the serialised case when
    /// false, so study ids do not change.
    #[serde(skip_serializing_if = "is_false")]
    pub allow_out_of_range: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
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
            allow_out_of_range: false,
        }
    }
}

/// Results of SIS tests by their inputs, shared by the cells of a plan (thread-safe; a
/// test two threads start at once runs twice, with the same result).
#[derive(Debug, Default)]
pub struct SisMemo {
    results: std::sync::Mutex<std::collections::HashMap<String, Result<f64, ModelError>>>,
}

impl SisMemo {
    /// The result stored under `key`, or `test()`'s, stored.
    fn get_or(
        &self,
        key: String,
        test: impl FnOnce() -> Result<f64, ModelError>,
    ) -> Result<f64, ModelError> {
        let lock = || self.results.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(r) = lock().get(&key) {
            return r.clone();
        }
        let r = test();
        lock().insert(key, r.clone());
        r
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
    /// Step, duration, stop rule, peak samples, road response and scheme, as resolved
    /// for the road (Adams-Bashforth may have fallen back to RK4, see
    /// [`Case::resolve_on`]).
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
        self.integration_on(Surface::Smooth)
    }

    /// Integration settings of this case on `surface`: unset options take the road's
    /// defaults (on a rough road [`Integration::for_rough_road`]).
    pub fn integration_on(&self, surface: Surface) -> Integration {
        let base = Integration {
            dt_s: self.step_on(surface),
            duration_s: self.duration_s,
            stop_at_two_wheel_lift: self.stop_at_two_wheel_lift,
            ..Integration::default()
        };
        let road_default = match surface {
            Surface::Rough { .. } => base.for_rough_road(),
            Surface::Smooth => base,
        };
        Integration {
            peak_samples: self.peak_samples.unwrap_or(road_default.peak_samples),
            road_response: self.road_response.unwrap_or(road_default.road_response),
            scheme: self.scheme.unwrap_or(road_default.scheme),
            ..road_default
        }
    }

    /// The step \[s\] on `surface`: `dt_s` if set, else the road's default
    /// ([`rough_road_step_s`] on a rough road, shortened to a whole number of steps in
    /// `duration_s`, see [`whole_steps`]).
    pub fn step_on(&self, surface: Surface) -> f64 {
        self.dt_s.unwrap_or_else(|| match surface {
            Surface::Rough { gd_n0_m3 } => {
                whole_steps(rough_road_step_s(self.speed_kmh, gd_n0_m3), self.duration_s)
            }
            Surface::Smooth => Integration::default().dt_s,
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
        self.resolve_on(Surface::Smooth)
    }

    /// [`Case::resolve`] for a road of `surface` (see [`Case::integration_on`]).
    pub fn resolve_on(&self, surface: Surface) -> Result<ResolvedCase, ModelError> {
        self.resolve_memo(surface, None)
    }

    /// [`Case::resolve_on`], taking the SIS test's result from `memo` when a case with
    /// the same SIS inputs (vehicle, tyre, options, SIS rule, ratio, step) ran it: the
    /// planner resolves every cell, and cells that differ only in speed or road share
    /// one test.
    pub fn resolve_with(
        &self,
        surface: Surface,
        memo: &SisMemo,
    ) -> Result<ResolvedCase, ModelError> {
        self.resolve_memo(surface, Some(memo))
    }

    fn resolve_memo(
        &self,
        surface: Surface,
        memo: Option<&SisMemo>,
    ) -> Result<ResolvedCase, ModelError> {
        if !(self.speed_kmh.is_finite() && self.speed_kmh > 0.0) {
            return Err(ModelError::invalid(
                "speed_kmh",
                self.speed_kmh,
                "must be > 0",
            ));
        }
        let mut integration = self.integration_on(surface);
        integration.validate()?;
        self.manoeuvre.validate()?;
        if !self.allow_out_of_range {
            crate::range::check(self)?;
        }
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
                let rate_dps = m.sis.rate_dps / m.steering_ratio;
                let dt_s = self.step_on(Surface::Smooth);
                let test = || sis_road_wheel_deg(&sis_model, m.sis.ay_g, rate_dps, dt_s);
                let rw = match memo {
                    None => test(),
                    Some(memo) => memo.get_or(
                        format!("{sis_model:?} {:?} {rate_dps:?} {dt_s:?}", m.sis.ay_g),
                        test,
                    ),
                }?;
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

/// What a case's default integration settings depend on in its road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    /// Flat or periodic: content at a few frequencies, well inside the default step.
    Smooth,
    /// An ISO 8608 road with displacement PSD `Gd(n0)` \[m^3\] at n0 = 0.1 cycles/m:
    /// content up to the tyre envelope's cut-off, growing with the roughness.
    Rough {
        /// Gd(n0) \[m^3\].
        gd_n0_m3: f64,
    },
}

impl Surface {
    /// An ISO road of class C's geometric-mean roughness (the reference case's road).
    pub const CLASS_C: Surface = Surface::Rough {
        gd_n0_m3: ROUGH_STEP_GD_N0_M3,
    };
}

/// Speed [km/h] up to which a rough road's default step is [`ROUGH_STEP_MAX_S`].
pub const ROUGH_STEP_SPEED_KMH: f64 = 54.0;

/// Roughness Gd(n0) \[m^3\] up to which a rough road's default step is
/// [`ROUGH_STEP_MAX_S`]: ISO class C's geometric mean.
pub const ROUGH_STEP_GD_N0_M3: f64 = 256e-6;

/// The longest default step on a rough road \[s\] (Adams-Bashforth at 3.125 ms, inside
/// its stability region at wheel hop with the margin of [`crate::adams::MARGIN`]).
pub const ROUGH_STEP_MAX_S: f64 = 0.0125;

/// The default step \[s\] on a rough (ISO) road at `speed_kmh` with roughness
/// `gd_n0_m3` \[m^3\]: [`ROUGH_STEP_MAX_S`] up to [`ROUGH_STEP_SPEED_KMH`] and
/// [`ROUGH_STEP_GD_N0_M3`], falling as `speed^-1.5` above that speed (72 km/h: 8.1 ms,
/// 90 km/h: 5.8 ms, 120 km/h: 3.8 ms) and as `Gd^-1/2`, i.e. inversely with the road's
/// amplitude, above that roughness (class D: half, class E: a quarter; rougher roads
/// keep class E's quarter). The tyre-load and force peaks on a rough road are
/// sampling-limited, and the road's content sweeps up in frequency and grows in
/// amplitude with the speed, and grows in amplitude with the roughness; with this rule
/// every peak of the reference fishhook stays within 0.1 % of a run at a ten times
/// smaller step at 36-120 km/h on class C, and on classes D and E at 54 km/h, fishhook
/// and straight ahead (tests/model/convergence.rs; at 12.5 ms class D was up to 0.33 % off and
/// class E 3.5 %). Smoother roads keep the longest step, so classes A-C run as before.
/// Above class E (and on class E above 54 km/h) the linear tyre springs can carry the
/// whole car in tension: the sum of the loads crosses zero, and RCF3 and RCF1n, ratios
/// over it, have no finite peak that a shorter step would converge to.
pub fn rough_road_step_s(speed_kmh: f64, gd_n0_m3: f64) -> f64 {
    // x^1.5 as x sqrt(x): sqrt is correctly rounded everywhere, libm's pow is not (the
    // step, and so every result, must be the same bits on every platform). At or below
    // the reference roughness r = 1 and sqrt(1) = 1: the factor changes no bit there.
    let x = (ROUGH_STEP_SPEED_KMH / speed_kmh).min(1.0);
    let r = (ROUGH_STEP_GD_N0_M3 / gd_n0_m3).clamp(1.0 / 16.0, 1.0);
    ROUGH_STEP_MAX_S * (x * x.sqrt()) * r.sqrt()
}

/// The longest step \[s\] not above `step_s` that fits a whole number of times into
/// `duration_s` \[s\] (`step_s` itself when it already does, to the bit, or when the
/// duration is not positive and finite). A run takes `round(duration / dt)` steps, so
/// a step that does not divide the duration ends the run up to half a step early or
/// late: at 90 km/h (5.8 ms) a run of 10 s ended at 9.9977 s while its ten times finer
/// reference ended at 10.0000 s, and a peak still growing at the end differed by
/// 0.25 %.
pub fn whole_steps(step_s: f64, duration_s: f64) -> f64 {
    if !duration_s.is_finite() || duration_s <= 0.0 {
        return step_s;
    }
    // The tolerance keeps 10 s / 12.5 ms at 800 steps when the quotient rounds up.
    let steps = (duration_s / step_s * (1.0 - 1e-12)).ceil().max(1.0);
    if (duration_s / steps - step_s).abs() <= 1e-12 * step_s {
        step_s
    } else {
        duration_s / steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default rough-road step divides the duration; steps that already do (12.5,
    /// 6.25, 3.125 ms into 10 s) keep every bit.
    #[test]
    fn the_rough_step_fits_the_duration() {
        for step in [0.0125, 0.00625, 0.003125] {
            assert_eq!(whole_steps(step, 10.0).to_bits(), step.to_bits());
        }
        for (step, duration) in [(rough_road_step_s(90.0, 256e-6), 10.0), (0.0125, 3.33)] {
            let dt = whole_steps(step, duration);
            let n = (duration / dt).round();
            assert!(dt <= step && dt > 0.99 * step, "{dt} from {step}");
            assert!(
                (n * dt - duration).abs() < 1e-12,
                "{n} x {dt} != {duration}"
            );
        }
        assert_eq!(whole_steps(0.0125, 0.0), 0.0125);
        assert_eq!(whole_steps(0.0125, f64::INFINITY), 0.0125);
        assert_eq!(whole_steps(0.0125, 0.001), 0.001);
    }

    /// Up to class C's roughness the rule changes no bit of the step (so those roads
    /// run as before it depended on roughness); above, the step falls with the road's
    /// amplitude, class D half and class E a quarter, and no further (classes F-H).
    #[test]
    fn the_rough_step_falls_with_the_roughness_above_class_c() {
        for gd in [16e-6, 64e-6, 200e-6, ROUGH_STEP_GD_N0_M3] {
            assert_eq!(
                rough_road_step_s(54.0, gd).to_bits(),
                ROUGH_STEP_MAX_S.to_bits()
            );
            assert_eq!(
                rough_road_step_s(90.0, gd).to_bits(),
                rough_road_step_s(90.0, ROUGH_STEP_GD_N0_M3).to_bits()
            );
        }
        assert_eq!(
            rough_road_step_s(54.0, 4.0 * ROUGH_STEP_GD_N0_M3),
            0.5 * ROUGH_STEP_MAX_S
        );
        for classes_above_c in [2, 3, 4] {
            let gd = 4f64.powi(classes_above_c) * ROUGH_STEP_GD_N0_M3;
            assert_eq!(rough_road_step_s(54.0, gd), 0.25 * ROUGH_STEP_MAX_S);
        }
        let at_90 = rough_road_step_s(90.0, ROUGH_STEP_GD_N0_M3);
        assert!((rough_road_step_s(90.0, 4.0 * ROUGH_STEP_GD_N0_M3) / at_90 - 0.5).abs() < 1e-15);
        assert_eq!(
            Case::default().step_on(Surface::Rough { gd_n0_m3: 1024e-6 }),
            0.00625
        );
        assert_eq!(Case::default().step_on(Surface::Smooth), 0.01);
    }
}
