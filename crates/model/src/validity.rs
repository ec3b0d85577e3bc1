//! The model's range, checked along every run: which of the model's assumptions a run
//! left first, and when (docs/model.md section 11).
//!
//! The equations of docs/model.md are a linear tyre spring, the small-angle body
//! geometry (and, by default, the small-angle roll equation (8)), and a vertical model
//! that knows no wheel leaving the road. A run that leaves one of these is still
//! integrated (the paper's runs continue past lift-off), but its figures from then on
//! describe the equations, not a vehicle. Three limits, each derived from the term the
//! model linearises or drops:
//!
//! | assumption | violated when | limit | why |
//! |---|---|---|---|
//! | `contact_tension` | linear contact, some `Fz_i < -f Fzs_i` | f = [`TENSION_FRACTION`] = 0.1 | the linear spring pulls the wheel onto the road; a unilateral tyre would carry 0 N, so the force on the wheel is wrong by `|Fz_i|`, here 10 % of the corner's static load |
//! | `small_angle_roll` | `\|phi\| > phi_max` | small-angle (8): `1 - cos(phi_max) = e`, 11.48 deg; full (7): `phi_max^2 / 6 = e`, 19.85 deg; e = [`LINEARISATION_ERROR`] = 2 % | (8) replaces `cos(phi)` by 1 in the lateral roll moment (relative error `1 - cos phi ~ phi^2/2`); both forms keep the linear corner geometry `zs = z +- (m/2) phi` (relative error `1 - sin(phi)/phi ~ phi^2/6`) |
//! | `vertical_load` | `sum Fz` outside `[m g / k, k m g]` | k = [`VERTICAL_LOAD_FACTOR`] = 2 | `sum Fz - m g` is the vehicle's vertical inertia force: below `m g / 2` it falls at more than g/2 (half airborne), above `2 m g` it is pressed down at more than g; the linear suspension (no bump stops, no travel limits) and Table 2's tyres are not for that |
//!
//! The check runs until two-wheel lift-off (the paper's rollover criterion): a run
//! whose tyres pull or whose body rolls past the limit *after* it has lifted two wheels
//! has already rolled over, inside the model's range, and stays valid; its later peaks
//! (RCF values above 1, as the paper reports) describe the rolled-over equations.
//! A unilateral-contact run has no tension limit: its wheels leave the road.

use serde::{Deserialize, Serialize};

use crate::dynamics::{Contact, Model, RollEquation};
use crate::lanes::Real;

/// Tension a linear tyre spring may carry before a run leaves the model, as a fraction
/// of the corner's static load.
pub const TENSION_FRACTION: f64 = 0.1;
/// Relative error of a linearised term (cos, sin) at which the small-angle equations
/// stop holding.
pub const LINEARISATION_ERROR: f64 = 0.02;
/// Factor by which the total vertical tyre load may differ from the vehicle's weight.
pub const VERTICAL_LOAD_FACTOR: f64 = 2.0;

/// An assumption of the model that a run can leave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Assumption {
    /// The linear tyre spring pulled beyond [`TENSION_FRACTION`] of a static load.
    ContactTension,
    /// The roll angle passed the small-angle equations' accuracy.
    SmallAngleRoll,
    /// The total vertical load left `[m g / k, k m g]`.
    VerticalLoad,
}

impl Assumption {
    /// Every assumption, in the order a sample is checked.
    pub const ALL: [Assumption; 3] = [
        Assumption::ContactTension,
        Assumption::SmallAngleRoll,
        Assumption::VerticalLoad,
    ];

    /// The name in jobs.parquet's `validity` column and in messages.
    pub fn name(self) -> &'static str {
        match self {
            Assumption::ContactTension => "contact_tension",
            Assumption::SmallAngleRoll => "small_angle_roll",
            Assumption::VerticalLoad => "vertical_load",
        }
    }
}

/// The first assumption a run left: which, when, and the offending value (the tyre
/// load \[N\], roll angle \[deg\] or total vertical load \[N\]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// The assumption.
    pub assumption: Assumption,
    /// Time of the first sample past the limit \[s\].
    pub t_s: f64,
    /// The value past the limit: `Fz_i` \[N\], `phi` \[deg\] or `sum Fz` \[N\].
    pub value: f64,
}

/// The limits of one model (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest tyre load per corner \[N\] (`-inf` with unilateral contact).
    pub min_fz_n: [f64; 4],
    /// Largest |roll angle| \[rad\].
    pub max_abs_roll_rad: f64,
    /// Range of the total vertical tyre load \[N\].
    pub total_fz_n: (f64, f64),
}

impl Limits {
    /// The limits of `model`'s vehicle, contact and roll equation.
    pub fn of(model: &Model) -> Self {
        let fzs = model.vehicle.static_loads_n();
        let weight: f64 = fzs.iter().sum();
        let min_fz_n = match model.options.contact {
            Contact::Linear => fzs.map(|f| -TENSION_FRACTION * f),
            Contact::Unilateral => [f64::NEG_INFINITY; 4],
        };
        Self {
            min_fz_n,
            max_abs_roll_rad: max_abs_roll_rad(model.options.roll_equation),
            total_fz_n: (weight / VERTICAL_LOAD_FACTOR, weight * VERTICAL_LOAD_FACTOR),
        }
    }

    /// Per lane, whether tyre loads `fz` \[N\] and roll `phi` \[rad\] break a limit
    /// (on `f64`: whether [`Limits::check`] finds one), on any [`Real`]: the lanes' test
    /// in one pass.
    #[inline(always)]
    pub(crate) fn broken_l<T: Real>(&self, fz: &[T; 4], phi: T) -> T::Mask {
        let total = fz[0] + fz[1] + fz[2] + fz[3];
        let mut broken = phi.abs().gt(T::splat(self.max_abs_roll_rad));
        for (f, min) in fz.iter().zip(self.min_fz_n) {
            broken = T::mask_or(broken, f.lt(T::splat(min)));
        }
        let load = T::mask_or(
            total.lt(T::splat(self.total_fz_n.0)),
            total.gt(T::splat(self.total_fz_n.1)),
        );
        T::mask_or(broken, load)
    }

    /// The first limit that tyre loads `fz` \[N\] and roll angle `phi` \[rad\] break.
    #[inline(always)]
    pub fn check(&self, fz: &[f64; 4], phi: f64) -> Option<(Assumption, f64)> {
        // Nearly always within range: one branch. (NaN compares false: a non-finite
        // state is the divergence check's business.)
        if !self.broken_l(fz, phi) {
            return None;
        }
        if let Some(i) = (0..4).find(|&i| fz[i] < self.min_fz_n[i]) {
            Some((Assumption::ContactTension, fz[i]))
        } else if phi.abs() > self.max_abs_roll_rad {
            Some((Assumption::SmallAngleRoll, phi.to_degrees()))
        } else {
            Some((Assumption::VerticalLoad, fz[0] + fz[1] + fz[2] + fz[3]))
        }
    }
}

/// The largest |roll angle| of a roll equation \[rad\] (module docs).
pub fn max_abs_roll_rad(roll: RollEquation) -> f64 {
    match roll {
        RollEquation::SmallAngle => (1.0 - LINEARISATION_ERROR).acos(),
        RollEquation::Full => (6.0 * LINEARISATION_ERROR).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_limits_meet_the_stated_error() {
        let small = max_abs_roll_rad(RollEquation::SmallAngle);
        assert!((1.0 - small.cos() - LINEARISATION_ERROR).abs() < 1e-15);
        assert!((small.to_degrees() - 11.48).abs() < 0.01);
        let full = max_abs_roll_rad(RollEquation::Full);
        // The series' leading term is the stated error; the exact one is a little less.
        let exact = 1.0 - full.sin() / full;
        assert!(exact < LINEARISATION_ERROR && exact > 0.99 * LINEARISATION_ERROR);
        assert!((full.to_degrees() - 19.85).abs() < 0.01);
    }

    #[test]
    fn first_broken_limit_is_named_with_its_value() {
        let l = Limits {
            min_fz_n: [-300.0; 4],
            max_abs_roll_rad: 0.2,
            total_fz_n: (6000.0, 24000.0),
        };
        assert_eq!(l.check(&[3000.0; 4], 0.1), None);
        assert_eq!(
            l.check(&[3000.0, 3000.0, -400.0, 3000.0], 0.1),
            Some((Assumption::ContactTension, -400.0))
        );
        let (a, v) = l.check(&[3000.0; 4], -0.25).unwrap();
        assert_eq!(a, Assumption::SmallAngleRoll);
        assert!((v + 0.25f64.to_degrees()).abs() < 1e-12);
        assert_eq!(
            l.check(&[1000.0; 4], 0.0),
            Some((Assumption::VerticalLoad, 4000.0))
        );
        assert_eq!(l.check(&[f64::NAN; 4], f64::NAN), None);
    }
}
