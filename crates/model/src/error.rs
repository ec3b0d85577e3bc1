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
        "the slowly increasing steer test at {speed_kmh} km/h never reached {ay_g} g; give manoeuvre.amplitude_deg"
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
            value: format!("{value}"),
            reason: reason.into(),
        }
    }
}
