//! The road description, as read from a study file, and its validation.
//!
//! TOML form (internally tagged by `kind`; every field but the periodic road's amplitude
//! and wavelength-or-frequency has a default):
//!
//! ```toml
//! [road]
//! kind = "iso"
//! class = "C"                      # "A".."H"; default "C"
//! # gd_n0_m3 = 3.0e-4              # explicit Gd(n0) [m^3], overrides class
//! allow_out_of_range = false
//! cutoff = { temporal_hz = 0.01 }  # or { spatial_cpm = 0.011 }; default: the paper's 0.01 Hz
//! coherence = "coh3"               # coh1..coh4 or { custom = { a0 = 1.0, b0 = 1.0, b1 = 0.1 } }
//! mode = "paper"                   # or "psd_preserving"
//! rear_delay = "exact"             # or "pade"
//! grid_dx_m = 0.01
//! envelope_m = 0.2                 # tyre enveloping length; 0 = the paper's raw road
//! scale = 1.0                      # heights multiplied (roughness scale); default 1
//! ```
//!
//! ```toml
//! [road]
//! kind = "periodic"
//! amplitude_m = 0.02
//! wavelength_m = 10.0              # or frequency_hz = 1.5
//! phase_deg = 90.0                 # left/right phase difference sigma
//! road_phase_deg = 0.0             # phase of the road at t = 0
//! rear = "in_phase"                # or "wheelbase_delay"
//! ```
//!
//! and `kind = "none"` for a flat road.

use serde::{Deserialize, Serialize};

use crate::error::{RoadError, finite, non_negative, positive};
use crate::iso_class::{GD_MAX_M3, IsoClass};

/// A road: flat, periodic (22)-(25) or ISO 8608 random (26)-(30).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(
    tag = "kind",
    rename_all = "snake_case",
    deny_unknown_fields,
    from = "RoadSpecRepr"
)]
pub enum RoadSpec {
    /// A flat road: all heights zero.
    #[default]
    None,
    /// Sinusoidal tracks, eqs (22)-(25).
    Periodic(PeriodicSpec),
    /// ISO 8608 random tracks with left/right coherence, eqs (26)-(30).
    Iso(IsoSpec),
}

/// Deserialisation form of [`RoadSpec`]: serde ignores extra fields beside the tag of a
/// unit variant, so `none` is read as an empty struct variant, which rejects them.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum RoadSpecRepr {
    None {},
    Periodic(PeriodicSpec),
    Iso(IsoSpec),
}

impl From<RoadSpecRepr> for RoadSpec {
    fn from(r: RoadSpecRepr) -> Self {
        match r {
            RoadSpecRepr::None {} => RoadSpec::None,
            RoadSpecRepr::Periodic(p) => RoadSpec::Periodic(p),
            RoadSpecRepr::Iso(s) => RoadSpec::Iso(s),
        }
    }
}

impl RoadSpec {
    /// True for roads with content up to the tyre envelope's cut-off (ISO): the
    /// integrator then needs its rough-road settings (the model's
    /// `Integration::for_rough_road`). Flat and periodic roads are smooth.
    pub fn is_rough(&self) -> bool {
        self.gd_n0_m3().is_some()
    }

    /// The roughness Gd(n0) \[m^3\] of an ISO road as driven (its class's or the given
    /// value, times the scale squared); `None` for smooth roads.
    pub fn gd_n0_m3(&self) -> Option<f64> {
        match self {
            RoadSpec::Iso(iso) => Some(iso.scaled_gd_n0()),
            _ => None,
        }
    }

    /// The TOML `kind` of this road.
    pub fn kind(&self) -> &'static str {
        match self {
            RoadSpec::None => "none",
            RoadSpec::Periodic(_) => "periodic",
            RoadSpec::Iso(_) => "iso",
        }
    }

    /// Checks every field; the error names the field and the value.
    pub fn validate(&self) -> Result<(), RoadError> {
        match self {
            RoadSpec::None => Ok(()),
            RoadSpec::Periodic(p) => p.validate(),
            RoadSpec::Iso(s) => s.validate(),
        }
    }
}

/// How the rear tyres of a periodic road follow the front ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PeriodicRear {
    /// Rear in phase with the front: the paper's assumption (wavelength >> wheelbase).
    #[default]
    InPhase,
    /// Rear delayed by the wheelbase travel time `td = L / vx`.
    WheelbaseDelay,
}

/// Periodic road, eqs (22)-(25):
/// `zg1 = G0 sin(2 pi f t - sigma + psi0)`, `zg3 = G0 sin(2 pi f t + psi0)`, `f = vx / lambda`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriodicSpec {
    /// Amplitude G0 \[m\], >= 0. Required.
    pub amplitude_m: f64,
    /// Wavelength lambda \[m\], > 0; the frequency is `vx / lambda`. Give this or
    /// `frequency_hz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wavelength_m: Option<f64>,
    /// Frequency f \[Hz\], > 0, whatever the speed. Give this or `wavelength_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    /// Left/right phase difference sigma \[deg\] (left lags right by sigma). Default 0.
    #[serde(default)]
    pub phase_deg: f64,
    /// Road phase psi0 \[deg\]: the phase of the right track at t = 0 (the paper does not
    /// give it; studies sweep it). Default 0.
    #[serde(default)]
    pub road_phase_deg: f64,
    /// Rear tyres in phase (default, the paper) or delayed by the wheelbase.
    #[serde(default)]
    pub rear: PeriodicRear,
}

impl PeriodicSpec {
    /// Checks the fields.
    pub fn validate(&self) -> Result<(), RoadError> {
        non_negative("road.amplitude_m", self.amplitude_m)?;
        match (self.wavelength_m, self.frequency_hz) {
            (Some(l), None) => {
                positive("road.wavelength_m", l)?;
            }
            (None, Some(f)) => {
                positive("road.frequency_hz", f)?;
            }
            (wavelength_m, frequency_hz) => {
                return Err(RoadError::PeriodicFrequency {
                    wavelength_m,
                    frequency_hz,
                });
            }
        }
        finite("road.phase_deg", self.phase_deg)?;
        finite("road.road_phase_deg", self.road_phase_deg)?;
        Ok(())
    }

    /// The temporal frequency at speed `speed_mps` \[Hz\] (validated spec assumed).
    pub fn frequency_at(&self, speed_mps: f64) -> f64 {
        match (self.frequency_hz, self.wavelength_m) {
            (Some(f), _) => f,
            (None, Some(l)) => speed_mps / l,
            (None, None) => 0.0,
        }
    }
}

/// Low-frequency cut-off of the ISO shaping filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Cutoff {
    /// Temporal cut-off f0 \[Hz\]; the spatial one is `n00 = f0 / vx`. The paper: 0.01 Hz.
    TemporalHz(f64),
    /// Spatial cut-off n00 [cycles/m], whatever the speed (0.011 is common in the
    /// literature).
    SpatialCpm(f64),
}

impl Default for Cutoff {
    /// The paper's temporal f0 = 0.01 Hz (we reproduce the paper).
    fn default() -> Self {
        Cutoff::TemporalHz(0.01)
    }
}

impl Cutoff {
    /// The spatial cut-off n00 [cycles/m] at speed `speed_mps` [m/s].
    pub fn spatial_cpm(&self, speed_mps: f64) -> f64 {
        match *self {
            Cutoff::TemporalHz(f0) => f0 / speed_mps,
            Cutoff::SpatialCpm(n00) => n00,
        }
    }

    fn validate(&self) -> Result<(), RoadError> {
        match *self {
            Cutoff::TemporalHz(f) => positive("road.cutoff.temporal_hz", f).map(|_| ()),
            Cutoff::SpatialCpm(n) => positive("road.cutoff.spatial_cpm", n).map(|_| ()),
        }
    }
}

/// Coefficients of `G31(s) = (a0 + a1 s + a2 s^2) / (b0 + b1 s + b2 s^2)`, eq (27); s in
/// rad/s (time domain at the vehicle's speed), so `a1, b1` are in s and `a2, b2` in s^2.
/// Missing fields default to 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TfCoefficients {
    /// Numerator constant [-].
    pub a0: f64,
    /// Numerator s coefficient \[s\].
    pub a1: f64,
    /// Numerator s^2 coefficient [s^2].
    pub a2: f64,
    /// Denominator constant [-].
    pub b0: f64,
    /// Denominator s coefficient \[s\].
    pub b1: f64,
    /// Denominator s^2 coefficient [s^2].
    pub b2: f64,
}

/// Left/right coherence `|G31(j w)|`, eqs (27), (31)-(34). See [`crate::coherence`] for the
/// built-in profiles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum CoherenceSpec {
    /// Low (0.15) over the whole band.
    Coh1,
    /// Low around the roll mode (about 1.4 Hz), high elsewhere (a notch).
    Coh2,
    /// High at low frequency, low around the wheel-hop mode (about 12 Hz): a low-pass;
    /// the most common road. The default.
    #[default]
    Coh3,
    /// High (0.95) everywhere.
    Coh4,
    /// User coefficients; validated (stable denominator, `|G31| <= 1` at every frequency).
    Custom(TfCoefficients),
}

/// How the right track is made from the left.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CoherenceMode {
    /// The paper's eq (27): `zg3 = G31 zg1`, so `PSD3 = |G31|^2 PSD1`. The default (we
    /// reproduce the paper).
    #[default]
    Paper,
    /// `zg3 = G31 zg1 + H zg1'` with `zg1'` an independent track of the same PSD and
    /// `|G31|^2 + |H|^2 = 1`: both tracks have the ISO PSD and the coherence is `|G31|`.
    PsdPreserving,
}

/// How the rear tracks are delayed from the front ones, eq (28)-(30).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RearDelay {
    /// The front track evaluated at the distance `s - L` (linear interpolation on the
    /// road grid): exact to the grid's resolution. The default (more accurate than (29)).
    #[default]
    Exact,
    /// The paper's second-order Pade approximation (29) of `exp(-s td)`, run as a filter.
    Pade,
}

/// ISO 8608 random road, eqs (26)-(30).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IsoSpec {
    /// Road class; its geometric-mean Gd(n0) is used unless `gd_n0_m3` is given.
    /// Default C.
    pub class: IsoClass,
    /// Explicit Gd(n0) [m^3] at n0 = 0.1 cycles/m; overrides `class`. Must lie in
    /// (0, 524288e-6] (classes A..H) unless `allow_out_of_range`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gd_n0_m3: Option<f64>,
    /// Accept an explicit Gd(n0) above class H. Default false.
    pub allow_out_of_range: bool,
    /// Low-frequency cut-off of the shaping filter. Default: temporal 0.01 Hz (the paper).
    pub cutoff: Cutoff,
    /// Left/right coherence. Default coh3.
    pub coherence: CoherenceSpec,
    /// Paper (default) or PSD-preserving right track.
    pub mode: CoherenceMode,
    /// Exact (default) or Pade rear delay.
    pub rear_delay: RearDelay,
    /// Spacing of the road's own distance grid \[m\], in (0, 1]. Default 0.01 m: the
    /// linearly interpolated road's PSD is the ISO line times `sinc^2(n dx)` (aliasing of
    /// the sampled track and the interpolation's low-pass nearly cancel), 3 % low at
    /// 10 cycles/m; [`crate::analysis::check`] goes up to `min(10, 0.1/dx)` cycles/m.
    pub grid_dx_m: f64,
    /// Tyre enveloping length `a` \[m\], >= 0 (at most [`MAX_ENVELOPE_M`]). Every track
    /// is smoothed along distance by a moving average over `a` applied twice: the
    /// zero-phase triangle of base `2a`, transfer function `sinc^2(pi n a)`, PSD gain
    /// `sinc^4(pi n a)` (half power at `0.319 / a`, zero at `1 / a` cycles/m), after
    /// the left/right coherence filter and before the rear delay, so the same filter acts
    /// on all four tracks (coherence unchanged; rear = delayed front still exact). The
    /// smoothed road is a C^2 piecewise cubic, evaluated exactly by cubic Hermite
    /// interpolation of its grid values and slopes (see [`crate::envelope`]), so tyre
    /// loads are smooth and sampled peaks converge with the integration step. `a` is
    /// rounded to a whole number of grid steps (at least one).
    ///
    /// `0` is the paper's raw point-contact road: the ISO line up to the grid's
    /// resolution, linearly interpolated, bit-identical to the road of earlier versions
    /// for the same seed. That profile is nowhere differentiable, and a point-contact
    /// tyre spring passes its roughness to the tyre load (about 140 N between 0.01 m grid
    /// points on class C), so no affordable step converges its peaks.
    ///
    /// Default [`DEFAULT_ENVELOPE_M`] = 0.2 m, a passenger-car contact patch: the
    /// model's tyre (200 kN/m, radius ~0.3 m) at its static loads of 3.5-4.3 kN deflects
    /// 17-22 mm, a geometric contact chord `2 sqrt(2 R delta)` of 0.20-0.23 m (the real
    /// patch is somewhat shorter, and longer on the loaded outer tyres in a manoeuvre).
    /// The triangle of 0.2 m has the noise bandwidth `1 / (3a)` of a single moving average
    /// of 0.3 m, close to the 0.25 m moving average that the IRI (ASTM E1926, Sayers)
    /// applies to a measured profile to represent the tyre's enveloping. Effect: the PSD
    /// is 16 % lower at the 12 Hz wheel hop at 54 km/h (0.8 cycles/m), 2 % at 0.3
    /// cycles/m; the ISO 8608 band ends at 2.83 cycles/m, where the gain is 0.09.
    pub envelope_m: f64,
    /// Roughness scale `k` [-], in (0, [`MAX_SCALE`]]: every height of the generated
    /// road multiplied by `k`, the same realisation with `Gd(n0)` times `k^2` (the
    /// tracks are linear in the white noise, eq. (27)). Applied when the road is
    /// evaluated, so a road generated once serves every scale ([`crate::Road::with_scale`]).
    /// Default 1, absent from the serialised spec at 1 (study ids unchanged).
    #[serde(skip_serializing_if = "is_unit_scale")]
    pub scale: f64,
}

fn is_unit_scale(k: &f64) -> bool {
    *k == 1.0
}

/// Largest roughness scale accepted: the classes' amplitudes span a factor 2^7 (A..H).
pub const MAX_SCALE: f64 = 100.0;

impl Default for IsoSpec {
    fn default() -> Self {
        Self {
            class: IsoClass::C,
            gd_n0_m3: None,
            allow_out_of_range: false,
            cutoff: Cutoff::default(),
            coherence: CoherenceSpec::default(),
            mode: CoherenceMode::default(),
            rear_delay: RearDelay::default(),
            grid_dx_m: DEFAULT_GRID_DX_M,
            envelope_m: DEFAULT_ENVELOPE_M,
            scale: 1.0,
        }
    }
}

/// Default road grid step \[m\].
pub const DEFAULT_GRID_DX_M: f64 = 0.01;

/// Largest road grid step accepted \[m\].
pub const MAX_GRID_DX_M: f64 = 1.0;

/// Default tyre enveloping length \[m\] (see [`IsoSpec::envelope_m`]).
pub const DEFAULT_ENVELOPE_M: f64 = 0.2;

/// Largest tyre enveloping length accepted \[m\]: several contact patches of the
/// largest tyres; beyond it the filter would remove the road, not envelope it.
pub const MAX_ENVELOPE_M: f64 = 5.0;

impl IsoSpec {
    /// Grid steps `m` of the envelope actually used (0: raw road).
    pub fn envelope_steps(&self) -> usize {
        crate::envelope::envelope_steps(self.envelope_m, self.grid_dx_m)
    }

    /// Envelope length actually used, `m dx` \[m\] (0: raw road).
    pub fn effective_envelope_m(&self) -> f64 {
        self.envelope_steps() as f64 * self.grid_dx_m
    }

    /// Gd(n0) in use [m^3]: the explicit value, else the class's geometric mean.
    pub fn gd_n0(&self) -> f64 {
        self.gd_n0_m3.unwrap_or_else(|| self.class.gd_n0_m3())
    }

    /// Gd(n0) of the road as evaluated, `k^2 Gd(n0)` with `k` the [`IsoSpec::scale`] [m^3].
    pub fn scaled_gd_n0(&self) -> f64 {
        self.gd_n0() * self.scale * self.scale
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), RoadError> {
        if let Some(gd) = self.gd_n0_m3 {
            positive("road.gd_n0_m3", gd)?;
            if gd > GD_MAX_M3 && !self.allow_out_of_range {
                return Err(RoadError::RoughnessOutOfRange {
                    value: gd,
                    max: GD_MAX_M3,
                });
            }
        }
        let k = positive("road.scale", self.scale)?;
        if k > MAX_SCALE {
            return Err(RoadError::InvalidValue {
                field: "road.scale",
                value: k,
                requirement: "<= 100",
            });
        }
        if self.scaled_gd_n0() > GD_MAX_M3 && !self.allow_out_of_range {
            return Err(RoadError::RoughnessOutOfRange {
                value: self.scaled_gd_n0(),
                max: GD_MAX_M3,
            });
        }
        self.cutoff.validate()?;
        self.coherence.validate()?;
        let dx = positive("road.grid_dx_m", self.grid_dx_m)?;
        if dx > MAX_GRID_DX_M {
            return Err(RoadError::InvalidValue {
                field: "road.grid_dx_m",
                value: dx,
                requirement: "<= 1 m",
            });
        }
        let a = non_negative("road.envelope_m", self.envelope_m)?;
        if a > MAX_ENVELOPE_M {
            return Err(RoadError::InvalidValue {
                field: "road.envelope_m",
                value: a,
                requirement: "<= 5 m",
            });
        }
        Ok(())
    }
}
