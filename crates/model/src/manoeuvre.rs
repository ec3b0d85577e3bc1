//! Steering manoeuvres: the handwheel angle as a function of time.
//!
//! A [`Manoeuvre`] is what a user writes (flat, TOML-friendly, kind-specific defaults);
//! [`Steer`] is its resolved form with every number fixed, evaluated in the hot loop.
//! Angles in the spec are handwheel degrees; `Steer` works in handwheel radians. The
//! road-wheel angle is handwheel / `steering_ratio`. A positive handwheel angle is a
//! LEFT steer (delta1 > 0 gives a force to the left).

use serde::{Deserialize, Serialize};

use crate::ModelError;

/// Which manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ManoeuvreKind {
    /// NHTSA fishhook 1a (fixed timing): ramp to +A, dwell T1, ramp to -A, hold T2, return.
    Fishhook,
    /// Slowly increasing steer (NHTSA SIS): a constant-rate handwheel ramp.
    Sis,
    /// NHTSA J-turn: ramp to A and hold.
    JTurn,
    /// Sine with dwell (FMVSS 126): 3/4 of a sine cycle, dwell at the second peak, finish.
    SineWithDwell,
    /// Step steer (ISO 7401): a fast ramp to A and hold.
    StepSteer,
    /// Constant sine steer (slalom).
    Slalom,
    /// No steering: straight ahead (for road-only responses, Table 8).
    Straight,
}

impl ManoeuvreKind {
    /// Handwheel rate default [deg/s]: the fishhook's calibrated one
    /// (data/calibration.toml; NHTSA: 720), NHTSA's or ISO's elsewhere.
    pub fn default_rate_dps(self) -> f64 {
        match self {
            Self::Fishhook => crate::reference::fishhook_rate_dps(),
            Self::Sis => 13.5,
            Self::JTurn => 1000.0,
            Self::StepSteer => 500.0,
            Self::SineWithDwell | Self::Slalom | Self::Straight => f64::NAN, // no ramp
        }
    }

    /// The default amplitude multiplier on the SIS handwheel angle at 0.3 g: the
    /// fishhook's calibrated one (data/calibration.toml, [`crate::calibrate`]), NHTSA's
    /// elsewhere ([`ManoeuvreKind::nhtsa_sis_multiplier`]).
    pub fn default_sis_multiplier(self) -> f64 {
        match self {
            Self::Fishhook => crate::reference::fishhook_sis_multiplier(),
            other => other.nhtsa_sis_multiplier(),
        }
    }

    /// NHTSA-style amplitude multiplier on the SIS handwheel angle at 0.3 g:
    /// 6.5 fishhook and sine with dwell's largest step, 8 J-turn; 1 elsewhere (a
    /// nominal 0.3 g steer).
    pub fn nhtsa_sis_multiplier(self) -> f64 {
        match self {
            Self::Fishhook | Self::SineWithDwell => 6.5,
            Self::JTurn => 8.0,
            Self::StepSteer | Self::Slalom | Self::Sis | Self::Straight => 1.0,
        }
    }

    /// True for kinds that steer with an amplitude (all but SIS and straight).
    pub fn has_amplitude(self) -> bool {
        !matches!(self, Self::Sis | Self::Straight)
    }

    /// Name as written in study files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fishhook => "fishhook",
            Self::Sis => "sis",
            Self::JTurn => "j_turn",
            Self::SineWithDwell => "sine_with_dwell",
            Self::StepSteer => "step_steer",
            Self::Slalom => "slalom",
            Self::Straight => "straight",
        }
    }
}

/// Steer direction of the first (or only) steer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Handwheel positive first (the paper's fishhook).
    #[default]
    Left,
    /// Mirror image.
    Right,
}

impl Direction {
    /// +1 for left, -1 for right.
    pub fn sign(self) -> f64 {
        match self {
            Self::Left => 1.0,
            Self::Right => -1.0,
        }
    }
}

/// The NHTSA rule that derives a handwheel amplitude from a slowly increasing steer test:
/// A = `multiplier` x the handwheel angle at which |ay| reaches `ay_g` g.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SisRule {
    /// Multiplier on the SIS angle; `None` takes the manoeuvre's NHTSA default.
    pub multiplier: Option<f64>,
    /// Lateral acceleration of the SIS reading \[g\]. NHTSA: 0.3.
    pub ay_g: f64,
    /// Speed of the SIS test [km/h]. Default 54 km/h, the paper's reference speed
    /// (the only speed the paper uses); NHTSA tests at 50 mph = 80.47 km/h. The
    /// amplitude is a property of the vehicle, as in NHTSA practice: it does not follow
    /// the case's speed.
    pub speed_kmh: f64,
    /// Handwheel rate of the SIS ramp [deg/s]. NHTSA: 13.5.
    pub rate_dps: f64,
}

impl Default for SisRule {
    fn default() -> Self {
        Self {
            multiplier: None,
            ay_g: 0.3,
            speed_kmh: 54.0,
            rate_dps: 13.5,
        }
    }
}

/// A manoeuvre as written in a study file or on the command line.
///
/// ```toml
/// [manoeuvre]
/// kind = "fishhook"        # fishhook | sis | j_turn | sine_with_dwell | step_steer | slalom | straight
/// # amplitude_deg = 220.0  # handwheel; omit to derive it by the NHTSA SIS rule
/// steering_ratio = 16.0
/// start_s = 1.0
/// direction = "left"
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manoeuvre {
    /// Which manoeuvre.
    pub kind: ManoeuvreKind,
    /// Handwheel amplitude \[deg\]; `None` derives it from a simulated SIS test.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_deg: Option<f64>,
    /// The SIS rule used when `amplitude_deg` is not given.
    #[serde(default)]
    pub sis: SisRule,
    /// Handwheel rate [deg/s] of the ramps (fishhook, J-turn, step, SIS); `None` takes
    /// the kind's default (fishhook: calibrated, data/calibration.toml; J-turn 1000,
    /// step 500, SIS 13.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_dps: Option<f64>,
    /// Fishhook dwell after the first steer, T1 \[s\]. Default 0.25.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dwell_s: Option<f64>,
    /// Hold: fishhook T2 after the counter-steer (default 3 s); J-turn and step: hold
    /// before returning to zero (default: to the end); sine with dwell: the dwell
    /// (default 0.5 s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold_s: Option<f64>,
    /// Sine frequency \[Hz\]: sine with dwell (default 0.7), slalom (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    /// Slalom cycles; `None` runs to the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<f64>,
    /// Handwheel to road-wheel ratio [-]. Default 16 (not in the paper; typical of a
    /// compact sedan). It sets the road-wheel rate of the ramps (720/16 = 45 deg/s);
    /// an amplitude from the SIS rule is a road-wheel angle times the ratio, so the
    /// road-wheel amplitude does not depend on it.
    #[serde(default = "default_ratio")]
    pub steering_ratio: f64,
    /// Time of the first steer \[s\]. Default 1 s (the paper's plots show a straight run-in).
    #[serde(default = "default_start")]
    pub start_s: f64,
    /// First steer direction. Default left (the paper's fishhook).
    #[serde(default)]
    pub direction: Direction,
}

fn default_ratio() -> f64 {
    16.0
}
fn default_start() -> f64 {
    1.0
}

impl Manoeuvre {
    /// A manoeuvre of `kind` with every default, amplitude by the SIS rule.
    pub fn new(kind: ManoeuvreKind) -> Self {
        Self {
            kind,
            amplitude_deg: None,
            sis: SisRule::default(),
            rate_dps: None,
            dwell_s: None,
            hold_s: None,
            frequency_hz: None,
            cycles: None,
            steering_ratio: default_ratio(),
            start_s: default_start(),
            direction: Direction::Left,
        }
    }

    /// The paper's manoeuvre: NHTSA fishhook 1a, left first.
    pub fn fishhook() -> Self {
        Self::new(ManoeuvreKind::Fishhook)
    }

    /// Checks values and that no field is set that the kind does not use.
    pub fn validate(&self) -> Result<(), ModelError> {
        use ManoeuvreKind as K;
        let k = self.kind;
        let unused = |name: &str, set: bool, used: bool| -> Result<(), ModelError> {
            if set && !used {
                Err(ModelError::Invalid {
                    key: format!("manoeuvre.{name}"),
                    value: "set".into(),
                    reason: format!("is not a parameter of the {} manoeuvre", k.name()),
                })
            } else {
                Ok(())
            }
        };
        unused(
            "rate_dps",
            self.rate_dps.is_some(),
            matches!(k, K::Fishhook | K::Sis | K::JTurn | K::StepSteer),
        )?;
        unused("dwell_s", self.dwell_s.is_some(), k == K::Fishhook)?;
        unused(
            "hold_s",
            self.hold_s.is_some(),
            matches!(k, K::Fishhook | K::JTurn | K::StepSteer | K::SineWithDwell),
        )?;
        unused(
            "frequency_hz",
            self.frequency_hz.is_some(),
            matches!(k, K::SineWithDwell | K::Slalom),
        )?;
        unused("cycles", self.cycles.is_some(), k == K::Slalom)?;
        unused(
            "amplitude_deg",
            self.amplitude_deg.is_some(),
            k.has_amplitude(),
        )?;
        if let Some(a) = self.amplitude_deg
            && !(a.is_finite() && a > 0.0)
        {
            return Err(ModelError::invalid(
                "manoeuvre.amplitude_deg",
                a,
                "must be > 0 (use direction for the sign)",
            ));
        }
        let positive = [
            ("rate_dps", self.rate_dps),
            ("frequency_hz", self.frequency_hz),
            ("cycles", self.cycles),
            ("steering_ratio", Some(self.steering_ratio)),
            ("sis.ay_g", Some(self.sis.ay_g)),
            ("sis.speed_kmh", Some(self.sis.speed_kmh)),
            ("sis.rate_dps", Some(self.sis.rate_dps)),
            ("sis.multiplier", self.sis.multiplier),
        ];
        let non_negative = [
            ("dwell_s", self.dwell_s),
            ("hold_s", self.hold_s),
            ("start_s", Some(self.start_s)),
        ];
        for (name, v) in positive {
            if let Some(x) = v.filter(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(ModelError::invalid(
                    &format!("manoeuvre.{name}"),
                    x,
                    "must be > 0",
                ));
            }
        }
        for (name, v) in non_negative {
            if let Some(x) = v.filter(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(ModelError::invalid(
                    &format!("manoeuvre.{name}"),
                    x,
                    "must be >= 0",
                ));
            }
        }
        Ok(())
    }

    /// The SIS multiplier in force.
    pub fn sis_multiplier(&self) -> f64 {
        self.sis
            .multiplier
            .unwrap_or_else(|| self.kind.default_sis_multiplier())
    }

    /// Resolves the manoeuvre with a known handwheel amplitude \[deg\].
    pub fn resolve(&self, amplitude_deg: f64) -> Steer {
        use ManoeuvreKind as K;
        let rate = self
            .rate_dps
            .unwrap_or_else(|| self.kind.default_rate_dps())
            .to_radians();
        let amplitude = amplitude_deg.to_radians();
        let shape = match self.kind {
            K::Fishhook => SteerShape::Fishhook {
                amplitude,
                rate,
                dwell: self.dwell_s.unwrap_or(0.25),
                hold: self.hold_s.unwrap_or(3.0),
            },
            K::Sis => SteerShape::Ramp { rate },
            K::JTurn | K::StepSteer => SteerShape::RampHold {
                amplitude,
                rate,
                hold: self.hold_s.unwrap_or(f64::INFINITY),
            },
            K::SineWithDwell => SteerShape::SineWithDwell {
                amplitude,
                omega: std::f64::consts::TAU * self.frequency_hz.unwrap_or(0.7),
                dwell: self.hold_s.unwrap_or(0.5),
            },
            K::Straight => SteerShape::Ramp { rate: 0.0 },
            K::Slalom => {
                let f = self.frequency_hz.unwrap_or(0.5);
                SteerShape::Sine {
                    amplitude,
                    omega: std::f64::consts::TAU * f,
                    end: self.cycles.map_or(f64::INFINITY, |c| c / f),
                }
            }
        };
        Steer {
            shape,
            start_s: self.start_s,
            sign: self.direction.sign(),
            ratio: self.steering_ratio,
        }
    }
}

/// A fully resolved steering input (handwheel radians, seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steer {
    /// The time shape.
    pub shape: SteerShape,
    /// First steer time \[s\].
    pub start_s: f64,
    /// +1 left first, -1 right first.
    pub sign: f64,
    /// Handwheel / road-wheel ratio.
    pub ratio: f64,
}

/// Handwheel time shapes, relative to the start time, for a left steer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SteerShape {
    /// Fishhook 1a: ramp to the amplitude, dwell, ramp through zero to minus the
    /// amplitude, hold, return to zero.
    Fishhook {
        /// Handwheel amplitude \[rad\].
        amplitude: f64,
        /// Handwheel rate of the ramps [rad/s].
        rate: f64,
        /// Dwell T1 at the first peak \[s\].
        dwell: f64,
        /// Hold T2 at the reversed peak \[s\].
        hold: f64,
    },
    /// Unbounded ramp (the slowly increasing steer test).
    Ramp {
        /// Handwheel rate [rad/s].
        rate: f64,
    },
    /// Ramp to the amplitude, hold, ramp back to zero.
    RampHold {
        /// Handwheel amplitude \[rad\].
        amplitude: f64,
        /// Handwheel rate of the ramps [rad/s].
        rate: f64,
        /// Hold at the amplitude \[s\].
        hold: f64,
    },
    /// A sin(omega t) up to the second peak (t = 3/4 period), a dwell, then the last
    /// quarter.
    SineWithDwell {
        /// Handwheel amplitude A \[rad\].
        amplitude: f64,
        /// Angular frequency omega [rad/s].
        omega: f64,
        /// Dwell at the second peak \[s\].
        dwell: f64,
    },
    /// A sin(omega t) until `end`.
    Sine {
        /// Handwheel amplitude A \[rad\].
        amplitude: f64,
        /// Angular frequency omega [rad/s].
        omega: f64,
        /// End time, relative to the start \[s\].
        end: f64,
    },
}

impl Steer {
    /// Handwheel angle \[rad\] at time `t` \[s\].
    #[inline]
    pub fn handwheel(&self, t: f64) -> f64 {
        let tau = t - self.start_s;
        if tau <= 0.0 {
            return 0.0;
        }
        self.sign * self.shape.at(tau)
    }

    /// Road-wheel (front tyre) steer angle delta1 \[rad\] at time `t` \[s\].
    #[inline]
    pub fn road_wheel(&self, t: f64) -> f64 {
        self.handwheel(t) / self.ratio
    }

    /// Time \[s\] after which the handwheel stays at its final value (infinite for
    /// open-ended shapes).
    pub fn end_s(&self) -> f64 {
        self.start_s + self.shape.duration()
    }

    /// Times \[s\] at which the handwheel angle is not smooth (its rate or a higher
    /// derivative jumps: the start, the ends of ramps, dwells and holds), in increasing
    /// order. A fixed-step integrator that steps across one loses its order there, and a
    /// peak sitting on one (the front slip angle at the end of a ramp) falls between
    /// samples; the run loops step onto them and sample them.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut times: Vec<f64> = self
            .shape
            .breakpoints()
            .into_iter()
            .filter(|tau| tau.is_finite())
            .map(|tau| self.start_s + tau)
            .collect();
        times.dedup();
        times
    }
}

impl SteerShape {
    #[inline]
    fn at(&self, tau: f64) -> f64 {
        match *self {
            Self::Fishhook {
                amplitude: a,
                rate: w,
                ..
            } => {
                let [t_up, t_dwell, t_counter, t_hold, ..] = self.phase_ends().0;
                if tau < t_up {
                    w * tau
                } else if tau < t_dwell {
                    a
                } else if tau < t_counter {
                    a - w * (tau - t_dwell)
                } else if tau < t_hold {
                    -a
                } else {
                    (-a + w * (tau - t_hold)).min(0.0)
                }
            }
            Self::Ramp { rate } => rate * tau,
            Self::RampHold {
                amplitude: a,
                rate: w,
                hold,
            } => {
                let t_up = self.phase_ends().0[0];
                if tau < t_up {
                    w * tau
                } else if tau < t_up + hold {
                    a
                } else {
                    (a - w * (tau - t_up - hold)).max(0.0)
                }
            }
            Self::SineWithDwell {
                amplitude: a,
                omega,
                dwell,
            } => {
                let [t_peak, _, t_end, ..] = self.phase_ends().0;
                if tau < t_peak {
                    a * (omega * tau).sin()
                } else if tau < t_peak + dwell {
                    -a
                } else if tau < t_end {
                    a * (omega * (tau - dwell)).sin()
                } else {
                    0.0
                }
            }
            Self::Sine {
                amplitude: a,
                omega,
                end,
            } => {
                if tau < end {
                    a * (omega * tau).sin()
                } else {
                    0.0
                }
            }
        }
    }

    /// The times after the start [s] at which the shape's phases end, in order, and
    /// how many there are; the last is the shape's end (infinite for an open-ended one).
    /// The one definition of the timing that `at`, the breakpoints and the duration use.
    #[inline]
    fn phase_ends(&self) -> ([f64; 5], usize) {
        let inf = f64::INFINITY;
        match *self {
            Self::Fishhook {
                amplitude: a,
                rate: w,
                dwell,
                hold,
            } => {
                let t_up = a / w;
                let t_dwell = t_up + dwell;
                let t_counter = t_dwell + 2.0 * a / w;
                let t_hold = t_counter + hold;
                ([t_up, t_dwell, t_counter, t_hold, t_hold + t_up], 5)
            }
            Self::Ramp { .. } => ([inf; 5], 1),
            Self::RampHold {
                amplitude: a,
                rate: w,
                hold,
            } => {
                let t_up = a / w;
                ([t_up, t_up + hold, t_up + hold + t_up, inf, inf], 3)
            }
            Self::SineWithDwell { omega, dwell, .. } => {
                let t_peak = 1.5 * std::f64::consts::PI / omega;
                let t_end = std::f64::consts::TAU / omega + dwell;
                ([t_peak, t_peak + dwell, t_end, inf, inf], 3)
            }
            Self::Sine { end, .. } => ([end, inf, inf, inf, inf], 1),
        }
    }

    /// [`Steer::breakpoints`] relative to the start: the start and every finite phase
    /// end.
    fn breakpoints(&self) -> Vec<f64> {
        let (ends, n) = self.phase_ends();
        std::iter::once(0.0)
            .chain(ends[..n].iter().copied())
            .collect()
    }

    fn duration(&self) -> f64 {
        let (ends, n) = self.phase_ends();
        ends[n - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// NHTSA's fishhook 1a timing (720 deg/s), which these tests check.
    fn fishhook(amplitude_deg: f64) -> Steer {
        Manoeuvre {
            amplitude_deg: Some(amplitude_deg),
            rate_dps: Some(720.0),
            ..Manoeuvre::fishhook()
        }
        .resolve(amplitude_deg)
    }

    /// Each breakpoint is a jump in the handwheel rate (or, for the sine's peak, in its
    /// curvature), and between breakpoints the rate changes smoothly.
    #[test]
    fn breakpoints_are_where_the_handwheel_is_not_smooth() {
        let e = 1e-6;
        let rate = |s: &Steer, t: f64| (s.handwheel(t + e) - s.handwheel(t)) / e;
        let sine_with_dwell = Manoeuvre {
            amplitude_deg: Some(100.0),
            ..Manoeuvre::new(ManoeuvreKind::SineWithDwell)
        }
        .resolve(100.0);
        for (steer, n) in [(fishhook(200.0), 6), (sine_with_dwell, 4)] {
            let b = steer.breakpoints();
            assert_eq!(b.len(), n, "{b:?}");
            assert!(b.windows(2).all(|w| w[0] < w[1]), "{b:?}");
            for &t in &b {
                let (before, after) = (rate(&steer, t - 1e-3), rate(&steer, t + 1e-3));
                let curvature_before = (rate(&steer, t - 1e-3) - rate(&steer, t - 2e-3)) / 1e-3;
                let curvature_after = (rate(&steer, t + 2e-3) - rate(&steer, t + 1e-3)) / 1e-3;
                let jump =
                    (after - before).abs() + 1e-3 * (curvature_after - curvature_before).abs();
                assert!(jump > 1e-3, "no kink at {t}: rate {before} -> {after}");
            }
            // Halfway between breakpoints the rate is continuous: its change shrinks with
            // the interval (a jump would not).
            for w in b.windows(2) {
                let t = 0.5 * (w[0] + w[1]);
                let change = |dt: f64| (rate(&steer, t + dt) - rate(&steer, t - dt)).abs();
                assert!(change(1e-4) <= 0.05 * change(1e-2) + 1e-6, "jump at {t}");
            }
        }
        let s = fishhook(200.0);
        let t_up = 200.0 / 720.0;
        let expected = [
            0.0,
            t_up,
            t_up + 0.25,
            3.0 * t_up + 0.25,
            3.0 * t_up + 3.25,
            4.0 * t_up + 3.25,
        ];
        for (b, x) in s.breakpoints().iter().zip(expected) {
            assert!((b - (1.0 + x)).abs() < 1e-12, "{b} vs {}", 1.0 + x);
        }
    }

    #[test]
    fn fishhook_timing_rates_and_levels() {
        let a = 200.0_f64;
        let s = fishhook(a);
        let hw = |t: f64| s.handwheel(t).to_degrees();
        let t_up = a / 720.0;
        // Straight run-in, then 720 deg/s ramp.
        assert_eq!(hw(0.5), 0.0);
        assert!((hw(1.0 + 0.5 * t_up) - 0.5 * a).abs() < 1e-9);
        let dt = 1e-4;
        assert!(((hw(1.0 + 0.3 * t_up + dt) - hw(1.0 + 0.3 * t_up)) / dt - 720.0).abs() < 1e-6);
        // Dwell T1 = 0.25 s at +A.
        for f in [0.01, 0.5, 0.99] {
            assert!((hw(1.0 + t_up + f * 0.25) - a).abs() < 1e-9);
        }
        // Counter-steer at -720 deg/s through zero to -A.
        let t_cs = 1.0 + t_up + 0.25;
        assert!(((hw(t_cs + 0.1 + dt) - hw(t_cs + 0.1)) / dt + 720.0).abs() < 1e-6);
        assert!(hw(t_cs + t_up).abs() < 1e-9);
        // Hold T2 = 3 s at -A.
        let t_hold = t_cs + 2.0 * t_up;
        for f in [0.01, 0.5, 0.99] {
            assert!((hw(t_hold + f * 3.0) + a).abs() < 1e-9);
        }
        // Return at 720 deg/s, then zero.
        assert!((hw(t_hold + 3.0 + 0.5 * t_up) + 0.5 * a).abs() < 1e-9);
        assert_eq!(hw(t_hold + 3.0 + t_up + 0.01), 0.0);
        assert!((s.end_s() - (t_hold + 3.0 + t_up)).abs() < 1e-12);
        // Road wheel = handwheel / ratio.
        assert!((s.road_wheel(1.2) - s.handwheel(1.2) / 16.0).abs() < 1e-15);
    }

    #[test]
    fn right_steer_mirrors_left() {
        let l = fishhook(150.0);
        let r = Steer { sign: -1.0, ..l };
        for i in 0..100 {
            let t = i as f64 * 0.07;
            assert_eq!(l.handwheel(t), -r.handwheel(t));
        }
    }

    #[test]
    fn sine_with_dwell_dwells_at_the_second_peak() {
        let m = Manoeuvre {
            amplitude_deg: Some(100.0),
            ..Manoeuvre::new(ManoeuvreKind::SineWithDwell)
        };
        let s = m.resolve(100.0);
        let hw = |t: f64| s.handwheel(t).to_degrees();
        let quarter = 0.25 / 0.7;
        assert!((hw(1.0 + quarter) - 100.0).abs() < 1e-9);
        assert!((hw(1.0 + 3.0 * quarter) + 100.0).abs() < 1e-9);
        assert!((hw(1.0 + 3.0 * quarter + 0.4) + 100.0).abs() < 1e-9);
        assert!(hw(1.0 + 4.0 * quarter + 0.5).abs() < 1e-9);
        assert_eq!(hw(1.0 + 4.0 * quarter + 0.6), 0.0);
    }

    #[test]
    fn j_turn_and_slalom() {
        let j = Manoeuvre {
            amplitude_deg: Some(100.0),
            ..Manoeuvre::new(ManoeuvreKind::JTurn)
        }
        .resolve(100.0);
        assert!((j.handwheel(1.05).to_degrees() - 50.0).abs() < 1e-9);
        assert!((j.handwheel(9.0).to_degrees() - 100.0).abs() < 1e-9);
        let s = Manoeuvre {
            amplitude_deg: Some(30.0),
            cycles: Some(2.0),
            ..Manoeuvre::new(ManoeuvreKind::Slalom)
        }
        .resolve(30.0);
        assert!((s.handwheel(1.5).to_degrees() - 30.0).abs() < 1e-9);
        assert_eq!(s.handwheel(5.5), 0.0);
    }

    #[test]
    fn straight_never_steers_and_takes_no_amplitude() {
        let m = Manoeuvre::new(ManoeuvreKind::Straight);
        m.validate().unwrap();
        let s = m.resolve(0.0);
        assert!((0..200).all(|i| s.handwheel(i as f64 * 0.05) == 0.0));
        let e = Manoeuvre {
            amplitude_deg: Some(10.0),
            ..m
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("amplitude_deg") && e.contains("straight"), "{e}");
    }

    #[test]
    fn unused_field_is_named() {
        let m = Manoeuvre {
            cycles: Some(2.0),
            ..Manoeuvre::fishhook()
        };
        let e = m.validate().unwrap_err().to_string();
        assert!(
            e.contains("manoeuvre.cycles") && e.contains("fishhook"),
            "{e}"
        );
        let m = Manoeuvre {
            amplitude_deg: Some(-5.0),
            ..Manoeuvre::fishhook()
        };
        assert!(m.validate().unwrap_err().to_string().contains("-5"));
    }
}
