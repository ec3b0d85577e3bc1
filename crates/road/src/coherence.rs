//! Left/right coherence `G31(s)`, eq (27), its built-in profiles, validation and the
//! spectral factor of the PSD-preserving mode.
//!
//! `s` is the time-domain Laplace variable [rad/s] at the vehicle's speed, as in the
//! paper. The four profiles (the paper describes them, eqs (31)-(34), but does not print
//! their coefficients), designed against the roll mode (~1.4 Hz) and the wheel-hop mode
//! (~12 Hz) of docs/model.md, all with `|G31(j w)| <= 1` at every `w`:
//!
//! | profile | `G31(s)` | shape |
//! |---|---|---|
//! | coh1 | `0.15` | low (0.15) at every frequency |
//! | coh2 | `(1 + s^2/wn^2) / (1 + 2 zeta s/wn + s^2/wn^2)`, `fn = sqrt(2) Hz`, `zeta = 1.9` | notch: < 0.2 on 1-2 Hz, > 0.8 below 0.25 Hz and above 8 Hz |
//! | coh3 | `1 / (1 + sqrt(2) s/wc + s^2/wc^2)`, `fc = 3.2 Hz` | Butterworth low-pass: > 0.8 up to 2.77 Hz, < 0.2 above 7.08 Hz |
//! | coh4 | `0.95` | high (0.95) at every frequency |
//!
//! `|G31|` at 0.5, 1.4, 5, 12, 20 Hz: coh1 0.15 throughout; coh2 0.546, 0.005, 0.650,
//! 0.911, 0.965; coh3 1.000, 0.982, 0.379, 0.071, 0.026; coh4 0.95 throughout.
//!
//! coh2 is a wide notch rather than a plain high-pass so that it is "high elsewhere" on
//! both sides of the roll band, docs/model.md's wording: with the paper's 0.01 Hz
//! cut-off most of a track's variance lies below 0.1 Hz, and a high-pass coherence
//! would make the two tracks' long-wavelength content (decimetres on class E)
//! independent, i.e. a large random cross-slope. A high-pass variant is one custom TF away:
//! `{ a2 = 1/wc^2, b0 = 1, b1 = sqrt(2)/wc, b2 = 1/wc^2 }`.
//!
//! # Spectral factorisation
//!
//! For the PSD-preserving mode the right track is `G31 zg1 + H zg1'` with
//! `|H(j w)|^2 = 1 - |G31(j w)|^2`. With `G31 = N/D`,
//! `|D(jw)|^2 - |N(jw)|^2 = c0 + c1 w^2 + c2 w^4` where `c0 = b0^2 - a0^2`,
//! `c1 = (b1^2 - 2 b0 b2) - (a1^2 - 2 a0 a2)`, `c2 = b2^2 - a2^2` (this is
//! `D(s)D(-s) - N(s)N(-s)` at `s^2 = -w^2`, an even polynomial). It equals `|E(jw)|^2` for
//! `E(s) = e0 + e1 s + e2 s^2` with `e0 = sqrt(c0)`, `e2 = sqrt(c2)`,
//! `e1 = sqrt(c1 + 2 sqrt(c0 c2))`, all `>= 0`, so `E` has its roots in the closed left
//! half-plane and `H = E / D` is stable and minimum-phase. The same inequality
//! `c1 + 2 sqrt(c0 c2) >= 0` (with `c0, c2 >= 0`) is exactly the condition
//! `|G31(j w)| <= 1` for all `w`, which is how [`TfCoefficients::validate`] checks it:
//! exactly, not on a grid (the grid is only used to report where the gain exceeds one).
//! A constant `G31 = k` gives the constant `H = sqrt(1 - k^2)`.

use std::f64::consts::{PI, SQRT_2};

use crate::error::RoadError;
use crate::filter::Tf2;
use crate::spec::{CoherenceSpec, TfCoefficients};

/// coh1's constant gain.
pub const COH1_GAIN: f64 = 0.15;
/// coh2's notch centre \[Hz\] (geometric centre of 1-2 Hz, at the roll mode).
pub const COH2_NOTCH_HZ: f64 = SQRT_2;
/// coh2's notch damping ratio (sets the width: < 0.2 from 1 to 2 Hz).
pub const COH2_DAMPING: f64 = 1.9;
/// coh3's Butterworth corner \[Hz\].
pub const COH3_CORNER_HZ: f64 = 3.2;
/// coh4's constant gain.
pub const COH4_GAIN: f64 = 0.95;

/// Relative tolerance of the `|G31| <= 1` test (rounding of the coefficients).
const GAIN_TOL: f64 = 1e-12;

impl TfCoefficients {
    /// A constant gain `k`.
    pub fn gain(k: f64) -> Self {
        Self {
            a0: k,
            b0: 1.0,
            ..Self::default()
        }
    }

    pub(crate) fn tf(&self) -> Tf2 {
        Tf2 {
            num: [self.a0, self.a1, self.a2],
            den: [self.b0, self.b1, self.b2],
        }
    }

    /// `|G(j 2 pi f)|` at `f_hz` \[Hz\].
    pub fn magnitude(&self, f_hz: f64) -> f64 {
        self.tf().magnitude(2.0 * PI * f_hz)
    }

    /// `c0, c1, c2` of `|D|^2 - |N|^2 = c0 + c1 w^2 + c2 w^4` (module docs), and the
    /// scales of the three terms for the rounding tolerance.
    fn complement_poly(&self) -> ([f64; 3], [f64; 3]) {
        let TfCoefficients {
            a0,
            a1,
            a2,
            b0,
            b1,
            b2,
        } = *self;
        let c = [
            b0 * b0 - a0 * a0,
            (b1 * b1 - 2.0 * b0 * b2) - (a1 * a1 - 2.0 * a0 * a2),
            b2 * b2 - a2 * a2,
        ];
        let scale = [
            b0 * b0 + a0 * a0,
            b1 * b1 + 2.0 * (b0 * b2).abs() + a1 * a1 + 2.0 * (a0 * a2).abs(),
            b2 * b2 + a2 * a2,
        ];
        (c, scale)
    }

    /// Checks finiteness, a stable denominator and `|G(j w)| <= 1` at every `w`; `field`
    /// names the coefficients in the error.
    pub fn validate(&self, field: &'static str) -> Result<(), RoadError> {
        let all = [self.a0, self.a1, self.a2, self.b0, self.b1, self.b2];
        if let Some(&value) = all.iter().find(|v| !v.is_finite()) {
            return Err(RoadError::InvalidValue {
                field,
                value,
                requirement: "finite (every coefficient a0..b2)",
            });
        }
        let b = [self.b0, self.b1, self.b2];
        let deg = if b[2] != 0.0 {
            2
        } else if b[1] != 0.0 {
            1
        } else {
            0
        };
        let sign = b[0].signum();
        let stable = b[0] != 0.0 && b[..=deg].iter().all(|&x| x != 0.0 && x.signum() == sign);
        if !stable {
            return Err(RoadError::UnstableDenominator {
                field,
                b0: self.b0,
                b1: self.b1,
                b2: self.b2,
            });
        }
        let (c, scale) = self.complement_poly();
        let ok0 = c[0] >= -GAIN_TOL * scale[0];
        let ok2 = c[2] >= -GAIN_TOL * scale[2];
        let ok1 = c[1] + 2.0 * (c[0].max(0.0) * c[2].max(0.0)).sqrt() >= -GAIN_TOL * scale[1];
        if ok0 && ok1 && ok2 {
            Ok(())
        } else {
            let (max_gain, at_hz) = self.max_gain();
            Err(RoadError::CoherenceAboveOne {
                field,
                max_gain,
                at_hz,
            })
        }
    }

    /// The largest gain over DC, a dense log grid 1e-4..1e5 Hz and infinity, and where.
    fn max_gain(&self) -> (f64, f64) {
        let tf = self.tf();
        let mut best = (tf.magnitude(0.0), 0.0);
        let m = 9000;
        for i in 0..=m {
            let f = 10f64.powf(-4.0 + 9.0 * i as f64 / m as f64);
            let g = tf.magnitude(2.0 * PI * f);
            if g > best.0 {
                best = (g, f);
            }
        }
        let inf = tf.gain_at_infinity();
        if inf > best.0 {
            best = (inf, f64::INFINITY);
        }
        best
    }

    /// The stable minimum-phase `H = E / D` with `|H|^2 = 1 - |G|^2` (module docs). The
    /// coefficients must be valid.
    pub fn complementary(&self) -> TfCoefficients {
        let (c, _) = self.complement_poly();
        let e0 = c[0].max(0.0).sqrt();
        let e2 = c[2].max(0.0).sqrt();
        let e1 = (c[1] + 2.0 * e0 * e2).max(0.0).sqrt();
        TfCoefficients {
            a0: e0,
            a1: e1,
            a2: e2,
            b0: self.b0,
            b1: self.b1,
            b2: self.b2,
        }
    }
}

impl CoherenceSpec {
    /// The coefficients of `G31(s)` (module docs for the built-in profiles).
    pub fn coefficients(&self) -> TfCoefficients {
        match *self {
            CoherenceSpec::Coh1 => TfCoefficients::gain(COH1_GAIN),
            CoherenceSpec::Coh2 => {
                let wn = 2.0 * PI * COH2_NOTCH_HZ;
                TfCoefficients {
                    a0: 1.0,
                    a1: 0.0,
                    a2: 1.0 / (wn * wn),
                    b0: 1.0,
                    b1: 2.0 * COH2_DAMPING / wn,
                    b2: 1.0 / (wn * wn),
                }
            }
            CoherenceSpec::Coh3 => {
                let wc = 2.0 * PI * COH3_CORNER_HZ;
                TfCoefficients {
                    a0: 1.0,
                    a1: 0.0,
                    a2: 0.0,
                    b0: 1.0,
                    b1: SQRT_2 / wc,
                    b2: 1.0 / (wc * wc),
                }
            }
            CoherenceSpec::Coh4 => TfCoefficients::gain(COH4_GAIN),
            CoherenceSpec::Custom(c) => c,
        }
    }

    /// `|G31(j 2 pi f)|` at `f_hz` \[Hz\]: the prescribed left/right coherence.
    pub fn coherence_magnitude(&self, f_hz: f64) -> f64 {
        self.coefficients().magnitude(f_hz)
    }

    /// Checks the transfer function (custom coefficients; the built-ins are valid).
    pub fn validate(&self) -> Result<(), RoadError> {
        self.coefficients().validate("road.coherence.custom")
    }

    /// `G31` as a validated continuous filter.
    pub(crate) fn tf(&self, field: &'static str) -> Result<Tf2, RoadError> {
        let c = self.coefficients();
        c.validate(field)?;
        Ok(c.tf())
    }

    /// The PSD-preserving complement `H` as a validated continuous filter.
    pub(crate) fn complementary_tf(&self, field: &'static str) -> Result<Tf2, RoadError> {
        let c = self.coefficients();
        c.validate(field)?;
        Ok(c.complementary().tf())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_grid(lo: f64, hi: f64, m: usize) -> impl Iterator<Item = f64> {
        (0..=m).map(move |i| lo * (hi / lo).powf(i as f64 / m as f64))
    }

    #[test]
    fn builtin_profiles_are_valid_and_bounded() {
        for c in [
            CoherenceSpec::Coh1,
            CoherenceSpec::Coh2,
            CoherenceSpec::Coh3,
            CoherenceSpec::Coh4,
        ] {
            c.validate().expect("built-in profile valid");
            for f in log_grid(1e-4, 1e5, 5000) {
                assert!(c.coherence_magnitude(f) <= 1.0 + 1e-12, "{c:?} at {f} Hz");
            }
        }
    }

    #[test]
    fn profiles_meet_their_descriptions() {
        let m = |c: CoherenceSpec, lo: f64, hi: f64| -> (f64, f64) {
            log_grid(lo, hi, 400)
                .map(|f| c.coherence_magnitude(f))
                .fold((f64::INFINITY, 0.0), |(mn, mx), g| (mn.min(g), mx.max(g)))
        };
        // coh1: low over the whole band.
        assert!(m(CoherenceSpec::Coh1, 0.1, 50.0).1 < 0.2);
        // coh2: low around the roll mode, high elsewhere.
        assert!(m(CoherenceSpec::Coh2, 1.0, 2.0).1 < 0.2);
        assert!(m(CoherenceSpec::Coh2, 8.0, 50.0).0 > 0.8);
        assert!(m(CoherenceSpec::Coh2, 0.01, 0.25).0 > 0.8);
        // coh3: high at low frequency, low around wheel hop.
        assert!(m(CoherenceSpec::Coh3, 0.1, 2.0).0 > 0.8);
        assert!(m(CoherenceSpec::Coh3, 10.0, 15.0).1 < 0.2);
        assert!(m(CoherenceSpec::Coh3, 8.0, 50.0).1 < 0.2);
        // coh4: high everywhere.
        assert!(m(CoherenceSpec::Coh4, 0.1, 50.0).0 > 0.8);
    }

    #[test]
    fn complement_is_power_complementary_stable_and_handles_constants() {
        let customs = [
            CoherenceSpec::Coh1.coefficients(),
            CoherenceSpec::Coh2.coefficients(),
            CoherenceSpec::Coh3.coefficients(),
            CoherenceSpec::Coh4.coefficients(),
            TfCoefficients {
                a0: 0.5,
                a1: 0.02,
                a2: 0.001,
                b0: 1.0,
                b1: 0.3,
                b2: 0.002,
            },
            TfCoefficients {
                a0: 0.9,
                a1: 0.0,
                a2: 0.0,
                b0: 1.0,
                b1: 0.1,
                b2: 0.0,
            },
        ];
        for g in customs {
            g.validate("test").expect("valid");
            let h = g.complementary();
            assert!(h.a0 >= 0.0 && h.a1 >= 0.0 && h.a2 >= 0.0);
            for f in log_grid(1e-3, 1e4, 2000) {
                let s = g.magnitude(f).powi(2) + h.magnitude(f).powi(2);
                assert!((s - 1.0).abs() < 1e-9, "{g:?} at {f} Hz: {s}");
            }
        }
        let h = TfCoefficients::gain(0.6).complementary();
        assert!((h.a0 - 0.8).abs() < 1e-15 && h.a1 == 0.0 && h.a2 == 0.0);
    }

    #[test]
    fn custom_errors_name_field_and_numbers() {
        let unstable = TfCoefficients {
            a0: 1.0,
            b0: 1.0,
            b1: -0.1,
            b2: 0.01,
            ..Default::default()
        };
        assert_eq!(
            unstable.validate("road.coherence.custom"),
            Err(RoadError::UnstableDenominator {
                field: "road.coherence.custom",
                b0: 1.0,
                b1: -0.1,
                b2: 0.01
            })
        );
        // Missing damping term: poles on the imaginary axis.
        let marginal = TfCoefficients {
            a0: 0.5,
            b0: 1.0,
            b2: 0.01,
            ..Default::default()
        };
        assert!(matches!(
            marginal.validate("f"),
            Err(RoadError::UnstableDenominator { .. })
        ));
        // Resonant low-pass: gain 1/(2 zeta) = 2.5 at 1/(2 pi sqrt(b2)) = 1.59 Hz.
        let peaky = TfCoefficients {
            a0: 1.0,
            b0: 1.0,
            b1: 0.02,
            b2: 0.01,
            ..Default::default()
        };
        match peaky.validate("road.coherence.custom") {
            Err(RoadError::CoherenceAboveOne {
                field,
                max_gain,
                at_hz,
            }) => {
                assert_eq!(field, "road.coherence.custom");
                assert!((max_gain - 5.0).abs() < 0.05, "{max_gain}");
                assert!((at_hz - 1.59).abs() < 0.02, "{at_hz}");
            }
            other => panic!("{other:?}"),
        }
        // Improper: gain grows without bound.
        let improper = TfCoefficients {
            a0: 0.5,
            a1: 0.1,
            b0: 1.0,
            ..Default::default()
        };
        match improper.validate("f") {
            Err(RoadError::CoherenceAboveOne {
                at_hz, max_gain, ..
            }) => {
                assert!(at_hz.is_infinite() && max_gain.is_infinite());
            }
            other => panic!("{other:?}"),
        }
        // DC gain above one.
        let dc = TfCoefficients::gain(1.2);
        match dc.validate("f") {
            Err(RoadError::CoherenceAboveOne {
                at_hz, max_gain, ..
            }) => {
                assert_eq!(at_hz, 0.0);
                assert!((max_gain - 1.2).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
        let nan = TfCoefficients {
            a1: f64::NAN,
            ..TfCoefficients::gain(0.5)
        };
        assert!(matches!(
            nan.validate("f"),
            Err(RoadError::InvalidValue { .. })
        ));
        // Gain exactly one at DC is accepted (coh3-like).
        CoherenceSpec::Coh3
            .coefficients()
            .validate("f")
            .expect("unit DC gain is allowed");
    }
}
