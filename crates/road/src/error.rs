//! Errors of road specification, generation and analysis. Every variant names the field
//! (as its TOML path, e.g. `road.grid_dx_m`) and carries the offending numbers.

/// What went wrong, with the field and the numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoadError {
    /// A scalar outside its domain.
    #[error("{field} = {value} is invalid: it must be {requirement}")]
    InvalidValue {
        /// The field, e.g. `road.amplitude_m` or `speed_mps`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The domain, in words, e.g. `finite and > 0`.
        requirement: &'static str,
    },
    /// A periodic road needs exactly one of `wavelength_m` and `frequency_hz`.
    #[error(
        "periodic road needs exactly one of wavelength_m and frequency_hz (got {})",
        given(&[("wavelength_m", *.wavelength_m), ("frequency_hz", *.frequency_hz)])
    )]
    PeriodicFrequency {
        /// `wavelength_m` as given.
        wavelength_m: Option<f64>,
        /// `frequency_hz` as given.
        frequency_hz: Option<f64>,
    },
    /// An explicit Gd(n0) outside ISO 8608 classes A..H.
    #[error(
        "road.gd_n0_m3 = {value:e} m^3 is outside the ISO 8608 class A..H range \
         (0, {max:e}] m^3; set road.allow_out_of_range = true to use it anyway"
    )]
    RoughnessOutOfRange {
        /// The value given [m^3].
        value: f64,
        /// The upper bound of class H [m^3].
        max: f64,
    },
    /// A transfer-function denominator with a root in the closed right half-plane.
    #[error(
        "{field}: the denominator b0 + b1 s + b2 s^2 with (b0, b1, b2) = ({b0}, {b1}, {b2}) \
         is not stable: every coefficient up to the highest non-zero one must be non-zero \
         and all must have one sign"
    )]
    UnstableDenominator {
        /// The field, e.g. `road.coherence.custom`.
        field: &'static str,
        /// Constant coefficient.
        b0: f64,
        /// Coefficient of s \[s\].
        b1: f64,
        /// Coefficient of s^2 [s^2].
        b2: f64,
    },
    /// A coherence transfer function whose gain exceeds one somewhere.
    #[error(
        "{field}: |G31(j w)| reaches {max_gain} at {at_hz} Hz; a coherence must not exceed 1 \
         at any frequency"
    )]
    CoherenceAboveOne {
        /// The field, e.g. `road.coherence.custom`.
        field: &'static str,
        /// The largest gain found (infinite for an improper transfer function).
        max_gain: f64,
        /// Where it is reached \[Hz\] (infinite: as the frequency goes to infinity).
        at_hz: f64,
    },
    /// A road that would need an unreasonable number of grid samples.
    #[error(
        "{field}: the road grid would need {samples} samples (limit {limit}); \
         increase the grid step or shorten the road"
    )]
    GridTooLarge {
        /// The field that sets the step (`road.grid_dx_m` or `dt_s`).
        field: &'static str,
        /// Samples needed.
        samples: u64,
        /// The limit.
        limit: u64,
    },
    /// A noise vector whose length is not the road's noise dimension.
    #[error("a road noise vector has {len} values; this road needs {dimension}")]
    NoiseLength {
        /// Values given.
        len: usize,
        /// [`crate::Road::noise_dimension`] of the road.
        dimension: usize,
    },
    /// A Welch segment length that is not a power of two of at least 16.
    #[error("segment_samples = {segment_samples} is invalid: it must be a power of two >= 16")]
    SegmentLength {
        /// The value given.
        segment_samples: usize,
    },
    /// A signal shorter than one Welch segment.
    #[error("the signal has {samples} samples, fewer than one segment of {segment_samples}")]
    SignalTooShort {
        /// Samples in the signal.
        samples: usize,
        /// Samples per segment.
        segment_samples: usize,
    },
    /// Two signals of different lengths given to a cross-spectrum.
    #[error("cross-spectrum signals differ in length: {x} and {y} samples")]
    LengthMismatch {
        /// Length of x.
        x: usize,
        /// Length of y.
        y: usize,
    },
    /// A road check asked of a road that is not an ISO 8608 road.
    #[error("the road check needs an ISO 8608 road (kind = \"iso\"), got kind = \"{kind}\"")]
    NotStochastic {
        /// The kind given.
        kind: &'static str,
    },
    /// A road check whose settings leave no analysis band.
    #[error(
        "no {what} band fits between {lo} and {hi} (raise duration_s or segment_samples, \
         or lower the cut-off)"
    )]
    NoBands {
        /// `psd` [cycles/m] or `coherence` \[Hz\].
        what: &'static str,
        /// Lowest usable frequency.
        lo: f64,
        /// Highest usable frequency.
        hi: f64,
    },
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            field,
            value,
            requirement: "finite and > 0",
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            field,
            value,
            requirement: "finite and >= 0",
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, RoadError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(RoadError::InvalidValue {
            field,
            value,
            requirement: "finite",
        })
    }
}

/// `a = 1, b = 2` of the given fields, or `neither`.
fn given(fields: &[(&str, Option<f64>)]) -> String {
    let set: Vec<String> = fields
        .iter()
        .filter_map(|(name, v)| v.map(|v| format!("{name} = {v}")))
        .collect();
    if set.is_empty() {
        "neither".into()
    } else {
        set.join(", ")
    }
}
