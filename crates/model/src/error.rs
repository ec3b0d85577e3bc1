use thiserror::Error;

/// Errors of the model crate; each names the offending key and value.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// A parameter outside its valid range.
    #[error("{key} = {value}: {reason}")]
    Invalid {
        /// Dotted key, e.g. `vehicle.cg_height_m`.
        key: String,
        /// The value as given.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A name that is not one of the known ones.
    #[error("{key} = \"{value}\": unknown; known: {known}")]
    UnknownName {
        /// Key.
        key: String,
        /// Name given.
        value: String,
        /// Comma-separated known names.
        known: String,
    },
    /// The SIS test never reached the lateral acceleration of the NHTSA rule.
    #[error(
        "manoeuvre.sis.ay_g = {ay_g}: the slowly increasing steer test at manoeuvre.sis.speed_kmh = {speed_kmh} km/h never reached it (45 deg of road-wheel angle) with this vehicle and tyre (see tyre, tyre_grip_scale, vehicle.*); lower manoeuvre.sis.ay_g or give manoeuvre.amplitude_deg"
    )]
    SisUnreached {
        /// Target \[g\].
        ay_g: f64,
        /// SIS speed [km/h].
        speed_kmh: f64,
    },
}

impl ModelError {
    /// An `Invalid` error for a numeric value.
    pub fn invalid(key: &str, value: f64, reason: &str) -> Self {
        Self::Invalid {
            key: key.into(),
            value: number(value),
            reason: reason.into(),
        }
    }
}

/// A number as messages show it: as written for ordinary magnitudes, in exponent form
/// beyond them (`1e308`, not 309 digits).
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e7).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
