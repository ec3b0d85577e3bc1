//! Magic Formula tyre, pure lateral slip (paper eq. 1), the Table 2 fit and the presets.
//!
//! ```text
//! Fy = D sin(C atan(B alpha - E (B alpha - atan(B alpha))))
//! C  = b0
//! D  = b1 Fz^2 + b2 Fz                 \[N\], Fz in kN
//! B  = b3 sin(2 atan(Fz / b4)) / (C D) [1/rad]
//! E  = b5 Fz + b6
//! ```
//! This is the form of docs/model.md section 2 with D in newtons instead of kilonewtons
//! (b1, b2 are the same numbers; the paper divides by 1000 to get kN). `b3` is the peak cornering
//! stiffness in N/rad, `b4` the load in kN at which it is reached, so
//! `BCD = b3 sin(2 atan(Fz/b4))` is the cornering stiffness. `sin(2 atan x) = 2x/(1+x^2)`
//! is evaluated algebraically.

use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::lanes::Real;
use crate::math;

/// One Magic Formula lateral coefficient set (units in the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagicFormula {
    /// Shape factor C [-].
    pub b0: f64,
    /// Load-squared peak term [N/kN^2]; negative for a peak coefficient falling with load.
    pub b1: f64,
    /// Linear peak term [N/kN]; b2/1000 is the peak coefficient at vanishing load.
    pub b2: f64,
    /// Peak cornering stiffness [N/rad], reached at the load `b4` (it falls on either side).
    pub b3: f64,
    /// Load at which the cornering stiffness peaks \[kN\].
    pub b4: f64,
    /// Load dependence of the curvature E [1/kN].
    pub b5: f64,
    /// Curvature E at zero load [-].
    pub b6: f64,
}

impl MagicFormula {
    /// Lateral force \[N\] at slip angle `alpha` \[rad\] and vertical load `fz` \[N\].
    /// Positive slip gives positive force; zero or negative load gives zero force.
    /// Same bits as lane `i` of [`MagicFormula::lateral_forces`], which the model's hot
    /// loop calls.
    #[inline]
    pub fn lateral_force(&self, alpha_rad: f64, fz_n: f64) -> f64 {
        self.lateral_force_lane(alpha_rad, fz_n)
    }

    /// The four tyres' lateral forces \[N\] at once (slip angles \[rad\], loads \[N\]); lane
    /// `i` equals `lateral_force(alpha[i], fz[i])` bit for bit. `atan` and `sin` are
    /// [`crate::math`]'s branch-free versions (within 2 ulp, the same bits on every
    /// platform), so the four lanes inline into one straight-line, vectorisable block.
    #[inline(always)]
    pub fn lateral_forces(&self, alpha_rad: [f64; 4], fz_n: [f64; 4]) -> [f64; 4] {
        // A plain loop, not `array::from_fn`: from_fn's closure is not inlined here,
        // which makes the four lanes four opaque calls (measured 1.7x slower per run).
        let mut fy = [0.0; 4];
        for i in 0..4 {
            fy[i] = self.lateral_force_lane(alpha_rad[i], fz_n[i]);
        }
        fy
    }

    /// [`MagicFormula::lateral_forces`] on any [`Real`].
    #[inline(always)]
    pub(crate) fn lateral_forces_l<T: Real>(&self, alpha_rad: [T; 4], fz_n: [T; 4]) -> [T; 4] {
        let mut fy = alpha_rad;
        for i in 0..4 {
            fy[i] = self.lateral_force_l(alpha_rad[i], fz_n[i]);
        }
        fy
    }

    #[inline(always)]
    fn lateral_force_lane(&self, alpha_rad: f64, fz_n: f64) -> f64 {
        self.lateral_force_l(alpha_rad, fz_n)
    }

    /// One tyre's lateral force \[N\] on any [`Real`] (lane by lane the bits of
    /// [`MagicFormula::lateral_forces`]).
    #[inline(always)]
    pub(crate) fn lateral_force_l<T: Real>(&self, alpha_rad: T, fz_n: T) -> T {
        let fz = fz_n * T::splat(1e-3);
        let c = T::splat(self.b0);
        let d = (T::splat(self.b1) * fz + T::splat(self.b2)) * fz;
        let x = fz / T::splat(self.b4);
        // B = BCD / (C D), BCD = b3 2x / (1 + x^2): one division on the latency chain.
        let b = (T::splat(self.b3 * 2.0) * x) / ((T::splat(1.0) + x * x) * (c * d));
        let e = T::splat(self.b5) * fz + T::splat(self.b6);
        let ba = b * alpha_rad;
        let fy = d * math::sin_pi_l(c * math::atan_l(ba - e * (ba - math::atan_l(ba))));
        // A lifted (or unloaded) tyre carries no force; a select, not a branch.
        T::select(fz_n.gt(T::splat(0.0)), fy, T::splat(0.0))
    }

    /// Peak lateral force D \[N\] at load `fz` \[N\].
    pub fn peak_force_n(&self, fz_n: f64) -> f64 {
        let fz = fz_n * 1e-3;
        (self.b1 * fz + self.b2) * fz
    }

    /// Cornering stiffness BCD = dFy/dalpha at alpha = 0 [N/rad], load `fz` \[N\].
    pub fn cornering_stiffness_n_per_rad(&self, fz_n: f64) -> f64 {
        let x = fz_n * 1e-3 / self.b4;
        self.b3 * 2.0 * x / (1.0 + x * x)
    }

    /// Slip angle of the peak force \[rad\] at load `fz` \[N\] (closed form: the curve peaks
    /// where C atan(phi) = pi/2, phi = B alpha - E (B alpha - atan(B alpha))).
    pub fn peak_slip_rad(&self, fz_n: f64) -> f64 {
        let fz = fz_n * 1e-3;
        let c = self.b0;
        let d = self.peak_force_n(fz_n);
        let b = self.cornering_stiffness_n_per_rad(fz_n) / (c * d);
        peak_shape_argument(c, self.b5 * fz + self.b6) / b
    }

    /// The same tyre with its grip (peak force D and, to keep the peak slip angle,
    /// cornering stiffness) scaled by `factor`.
    pub fn with_grip_scaled(&self, factor: f64) -> Self {
        Self {
            b1: self.b1 * factor,
            b2: self.b2 * factor,
            b3: self.b3 * factor,
            ..*self
        }
    }

    /// Checks the set gives a single-peaked, physical curve at loads up to 12 kN:
    /// 1 < C < 2, `b3`, `b4` > 0, and D > 0 and E < 1 at 0.5, 2, 4, 8 and 12 kN.
    pub fn validate(&self, key: &str) -> Result<(), ModelError> {
        if !(self.b0 > 1.0 && self.b0 < 2.0) {
            return Err(ModelError::invalid(
                &format!("{key}.b0"),
                self.b0,
                "shape factor C must be in (1, 2)",
            ));
        }
        if !(self.b3 > 0.0 && self.b3.is_finite()) {
            return Err(ModelError::invalid(
                &format!("{key}.b3"),
                self.b3,
                "must be > 0",
            ));
        }
        if !(self.b4 > 0.0 && self.b4.is_finite()) {
            return Err(ModelError::invalid(
                &format!("{key}.b4"),
                self.b4,
                "must be > 0",
            ));
        }
        for fz_kn in [0.5, 2.0, 4.0, 8.0, 12.0] {
            let d = self.peak_force_n(fz_kn * 1e3);
            if d.is_nan() || d <= 0.0 {
                return Err(ModelError::invalid(
                    &format!("{key}.b1"),
                    self.b1,
                    &format!("peak force D must stay > 0 up to 12 kN (D({fz_kn} kN) = {d:.1} N)"),
                ));
            }
            let e = self.b5 * fz_kn + self.b6;
            if e.is_nan() || e >= 1.0 {
                return Err(ModelError::invalid(
                    &format!("{key}.b6"),
                    self.b6,
                    &format!("curvature E must stay < 1 up to 12 kN (E({fz_kn} kN) = {e:.3})"),
                ));
            }
        }
        Ok(())
    }
}

/// Solves `(1 - E) x + E atan(x) = tan(pi / (2 C))` for x = B alpha at the peak
/// (Newton; the left side is increasing in x for E < 1).
fn peak_shape_argument(c: f64, e: f64) -> f64 {
    let target = (std::f64::consts::FRAC_PI_2 / c).tan();
    let mut x = target;
    for _ in 0..50 {
        let f = (1.0 - e) * x + e * x.atan() - target;
        let df = (1.0 - e) + e / (1.0 + x * x);
        let step = f / df;
        x -= step;
        if step.abs() < 1e-15 * x.abs() {
            break;
        }
    }
    x
}

/// What Table 2 of the paper gives for a tyre, at a reference load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table2Target {
    /// Slip angle at peak lateral force \[deg\].
    pub peak_slip_deg: f64,
    /// Peak lateral force over vertical load [-].
    pub peak_mu: f64,
    /// Load at which the target holds \[N\]: the static front wheel load b mv g/(2(a+b)).
    pub reference_load_n: f64,
}

/// The curve's shape, which Table 2 does not determine: chosen, not fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeChoice {
    /// Shape factor C; 1.3 is the usual passenger-car lateral value.
    pub c: f64,
    /// Curvature E at the reference load, taken load-independent (b5 = 0).
    pub e: f64,
    /// Relative fall of the peak coefficient with load, -(dmu/dFz)/mu [1/kN].
    pub mu_load_sensitivity_per_kn: f64,
    /// Load at which cornering stiffness peaks \[kN\] (b4): above the loads of a
    /// rollover manoeuvre, so stiffness rises with load and saturates.
    pub stiffness_peak_load_kn: f64,
}

impl ShapeChoice {
    /// The shape used for both of the paper's tyres: C = 1.3, E = -0.35, peak
    /// coefficient falling 2.5 %/kN, stiffness peaking at 8 kN (about twice the
    /// static load). Values typical of published passenger-car lateral '89 fits.
    pub const PASSENGER_CAR: Self = Self {
        c: 1.3,
        e: -0.35,
        mu_load_sensitivity_per_kn: 0.025,
        stiffness_peak_load_kn: 8.0,
    };
}

/// Fits b0..b6 so that at the reference load the curve peaks at exactly the Table 2
/// slip angle with exactly the Table 2 peak coefficient. Closed form: D fixes b1, b2;
/// the peak argument x_p = B alpha_p then fixes B and so b3.
pub fn fit_table2(target: &Table2Target, shape: &ShapeChoice) -> MagicFormula {
    let fz = target.reference_load_n * 1e-3;
    let mu0 = target.peak_mu * 1e3; // D/Fz in N/kN
    let b1 = -shape.mu_load_sensitivity_per_kn * mu0;
    let b2 = mu0 - b1 * fz;
    let d = (b1 * fz + b2) * fz;
    let alpha_p = target.peak_slip_deg.to_radians();
    let x_p = peak_shape_argument(shape.c, shape.e);
    let bcd = x_p * shape.c * d / alpha_p;
    let x = fz / shape.stiffness_peak_load_kn;
    let b3 = bcd / (2.0 * x / (1.0 + x * x));
    MagicFormula {
        b0: shape.c,
        b1,
        b2,
        b3,
        b4: shape.stiffness_peak_load_kn,
        b5: 0.0,
        b6: shape.e,
    }
}

/// A named tyre: its coefficients and where they came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TyrePreset {
    /// Preset name used on the command line and in study files ("A", "B", ...).
    pub name: String,
    /// One-line provenance.
    pub description: String,
    /// The Table 2 target the fit meets.
    pub target: Table2Target,
    /// The chosen shape.
    pub shape: ShapeChoice,
    /// Grip scale over the Table 2 fit (1 = Table 2 exactly); see `calibrate`.
    pub grip_scale: f64,
    /// The coefficients shipped (the fit times `grip_scale`).
    pub coefficients: MagicFormula,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PresetFile {
    tyre: Vec<TyrePreset>,
}

/// The shipped tyre presets (data/tyres.toml), embedded at compile time.
pub const PRESETS_TOML: &str = include_str!("../data/tyres.toml");

/// All shipped presets: "A" and "B" (grip-calibrated, A the default), "A-table2" and
/// "B-table2" (Table 2 exactly).
pub fn presets() -> Vec<TyrePreset> {
    // Parsed once per process: every cell of a plan looks its tyre up (a million-cell
    // plan spent a third of its time re-reading this file).
    static PRESETS: std::sync::OnceLock<Vec<TyrePreset>> = std::sync::OnceLock::new();
    PRESETS
        .get_or_init(|| {
            // The file is compiled in and checked by a unit test, so a parse failure is
            // a build defect, not an input error.
            #[allow(clippy::expect_used)]
            toml::from_str::<PresetFile>(PRESETS_TOML)
                .expect("data/tyres.toml is valid")
                .tyre
        })
        .clone()
}

/// Looks a preset up by name (case-insensitive).
pub fn preset(name: &str) -> Result<TyrePreset, ModelError> {
    let all = presets();
    let names: Vec<String> = all.iter().map(|p| p.name.clone()).collect();
    all.into_iter()
        .find(|p| p.name.eq_ignore_ascii_case(name))
        .ok_or_else(|| ModelError::UnknownName {
            key: "tyre".into(),
            value: name.into(),
            known: names.join(", "),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vehicle;

    fn table2(name: &str) -> MagicFormula {
        let p = preset(name).unwrap();
        fit_table2(&p.target, &p.shape)
    }

    /// Dense numerical search of the peak: independent of the closed form.
    fn numeric_peak(t: &MagicFormula, fz: f64) -> (f64, f64) {
        (0..=40_000)
            .map(|i| {
                let a = (i as f64) * 1e-5;
                (a, t.lateral_force(a, fz))
            })
            .fold(
                (0.0, f64::MIN),
                |best, p| if p.1 > best.1 { p } else { best },
            )
    }

    #[test]
    fn presets_parse_and_validate() {
        let all = presets();
        assert!(all.len() >= 3);
        for p in &all {
            p.coefficients.validate(&p.name).unwrap();
        }
    }

    #[test]
    fn shipped_coefficients_equal_the_fit_times_the_grip_scale() {
        for p in presets() {
            let fit = fit_table2(&p.target, &p.shape).with_grip_scaled(p.grip_scale);
            for (got, want) in [
                (p.coefficients.b0, fit.b0),
                (p.coefficients.b1, fit.b1),
                (p.coefficients.b2, fit.b2),
                (p.coefficients.b3, fit.b3),
                (p.coefficients.b4, fit.b4),
                (p.coefficients.b5, fit.b5),
                (p.coefficients.b6, fit.b6),
            ] {
                assert!(
                    (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                    "{}: {got} vs {want}",
                    p.name
                );
            }
        }
    }

    #[test]
    fn table2_peaks_are_met() {
        let fz = Vehicle::default().static_loads_n()[0];
        for (name, slip_deg, mu) in [("A-table2", 8.0, 0.9064), ("B-table2", 12.0, 0.6564)] {
            let t = preset(name).unwrap().coefficients;
            let (a, f) = numeric_peak(&t, fz);
            assert!(
                (a.to_degrees() / slip_deg - 1.0).abs() < 0.01,
                "{name}: peak at {} deg",
                a.to_degrees()
            );
            assert!((f / fz / mu - 1.0).abs() < 0.01, "{name}: mu {}", f / fz);
            // The fit itself is exact; the 1 % above is Table 2's tolerance.
            let exact = table2(name);
            assert!((exact.peak_slip_rad(fz).to_degrees() - slip_deg).abs() < 1e-9);
        }
    }

    #[test]
    fn zero_slip_zero_load_and_odd_symmetry() {
        let t = preset("A").unwrap().coefficients;
        assert_eq!(t.lateral_force(0.0, 4000.0), 0.0);
        assert_eq!(t.lateral_force(0.1, 0.0), 0.0);
        assert_eq!(t.lateral_force(0.1, -50.0), 0.0);
        for a in [1e-4, 0.01, 0.05, 0.14, 0.3, 1.0] {
            for fz in [500.0, 4320.0, 9000.0] {
                assert_eq!(t.lateral_force(-a, fz), -t.lateral_force(a, fz));
                assert!(t.lateral_force(a, fz) > 0.0, "force acts with the slip");
            }
        }
    }

    #[test]
    fn small_slip_slope_is_the_cornering_stiffness() {
        let t = table2("A-table2");
        let fz = 4320.0;
        let a = 1e-6;
        let slope = t.lateral_force(a, fz) / a;
        assert!((slope / t.cornering_stiffness_n_per_rad(fz) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn saturates_beyond_the_peak() {
        let t = table2("A-table2");
        let fz = 4320.0;
        let peak = t.peak_force_n(fz);
        // Past the peak the force falls but stays a large fraction of the peak.
        for deg in [15.0_f64, 25.0, 45.0, 89.0] {
            let f = t.lateral_force(deg.to_radians(), fz);
            assert!(f < peak && f > 0.6 * peak, "{deg} deg: {f} vs peak {peak}");
        }
    }

    #[test]
    fn load_sensitivity_is_sensible() {
        let t = table2("A-table2");
        let mu = |fz: f64| t.peak_force_n(fz) / fz;
        let cs = |fz: f64| t.cornering_stiffness_n_per_rad(fz);
        assert!(mu(2000.0) > mu(4320.0) && mu(4320.0) > mu(8000.0));
        // Peak coefficient falls slowly: under 25 % from 2 to 8 kN.
        assert!(mu(8000.0) / mu(2000.0) > 0.75);
        // Stiffness rises with load and saturates.
        assert!(cs(2000.0) < cs(4320.0) && cs(4320.0) < cs(7000.0));
        assert!((cs(8000.0) - cs(7000.0)) < 0.2 * (cs(4320.0) - cs(2000.0)));
    }

    #[test]
    fn unknown_tyre_lists_the_known_ones() {
        let e = preset("Z").unwrap_err().to_string();
        assert!(e.contains("\"Z\"") && e.contains("A-table2"), "{e}");
    }
}
