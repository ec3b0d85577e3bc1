//! The four-step Adams-Bashforth method (AB4) of the rough-road integrator, and its
//! stability check.
//!
//! # Why a multistep method on rough roads
//!
//! On an ISO road the peaks of the tyre loads and forces are sampling-limited: they
//! follow the road's fast content, so every quarter step `d = h/4` needs a full
//! evaluation of the model (Magic Formula included) to be sampled. RK4 at `h` spends
//! four evaluations per step on its stages and three more on the dense samples; AB4 at
//! `d` advances with the one evaluation per sample it needs anyway:
//!
//! `y_{j+1} = y_j + d/24 (55 f_j - 59 f_{j-1} + 37 f_{j-2} - 9 f_{j-3})`
//!
//! (local error `251/720 d^5 y^(5)`, against RK4's at `4d`). The road forcing is then
//! seen every `d` instead of every `h/2`, so at the same `h` the peaks are as close or
//! closer to a fine run (tests/model/convergence.rs), at 4 evaluations per step instead of 7.
//!
//! The history must be smooth: at the start and after each steer breakpoint (where the
//! handwheel rate jumps) the run loop restarts with three RK4 steps of `d`.
//!
//! # Stability
//!
//! AB4's region of absolute stability is small (it reaches -0.3 on the negative real
//! axis, against RK4's -2.79), so [`check_stability`] tests every eigenvalue `lambda`
//! of the model linearised at rest that decays: the root condition of
//! `zeta^4 - zeta^3 - z (55 zeta^3 - 59 zeta^2 + 37 zeta - 9) / 24` at
//! `z = MARGIN lambda d`. At the longest default step (12.5 ms) the wheel hop sits at
//! `|lambda d| = 0.23`; the lateral modes, `~(C_f + C_r)/(m vx)`, grow as the speed
//! falls and leave the region below 10-15 km/h, where a case that did not ask for AB4
//! by name falls back to RK4 ([`crate::Case::resolve_on`]).

use nalgebra::{Complex, SMatrix, Schur};

use crate::ModelError;
use crate::dynamics::{Inputs, Model, N_STATES, State};
use crate::lanes::Real;

/// AB4 weights of `f_j, f_{j-1}, f_{j-2}, f_{j-3}`, over 24.
const WEIGHTS: [f64; 4] = [55.0, -59.0, 37.0, -9.0];

/// Safety factor on `lambda d` in the stability check: the lateral modes' cornering
/// stiffness can rise with load transfer (up to the Magic Formula's `b3`), and a mode
/// at the edge of the region decays too slowly to be trusted.
pub const MARGIN: f64 = 1.5;

/// The deviation's rates at the last four points, a ring: each rate is written once.
/// `T` is `f64`, or `W` runs in lanes ([`crate::lanes`]).
#[derive(Debug, Clone)]
pub(crate) struct History<T = f64> {
    rates: [State<T>; 4],
    newest: usize,
}

impl<T: Real + Default> History<T> {
    pub(crate) fn new() -> Self {
        Self {
            rates: [State::default(); 4],
            newest: 0,
        }
    }

    /// Makes `f` the newest rate, dropping the oldest.
    #[inline(always)]
    pub(crate) fn push(&mut self, f: &State<T>) {
        self.newest = (self.newest + 1) & 3;
        self.rates[self.newest] = *f;
    }

    /// One AB4 step of `d` \[s\] from `y`, the newest rate being the one at `y`.
    #[inline(always)]
    pub(crate) fn step(&self, y: &State<T>, d: f64) -> State<T> {
        let j = self.newest;
        let rates = [0, 3, 2, 1].map(|back| &self.rates[(j + back) & 3]);
        crate::dynamics::ab4_combine(y, d / 24.0, WEIGHTS, rates)
    }
}

/// Largest root modulus of AB4's stability polynomial at `z = lambda d`: the method
/// is absolutely stable for this mode when it is below 1.
pub fn amplification(z: Complex<f64>) -> f64 {
    // Monic: zeta^4 + c3 zeta^3 + c2 zeta^2 + c1 zeta + c0, roots as the eigenvalues of
    // its companion matrix.
    let w = z / 24.0;
    let c = [
        -w * (-9.0),
        -w * 37.0,
        -w * (-59.0),
        -(Complex::new(1.0, 0.0) + w * 55.0),
    ];
    let zero = Complex::new(0.0, 0.0);
    let one = Complex::new(1.0, 0.0);
    let companion = SMatrix::<Complex<f64>, 4, 4>::from_row_slice(&[
        zero, zero, zero, -c[0], //
        one, zero, zero, -c[1], //
        zero, one, zero, -c[2], //
        zero, zero, one, -c[3],
    ]);
    // Bounded iterations: nalgebra's default never gives up on a non-finite matrix.
    Schur::try_new(companion, f64::EPSILON, MAX_SCHUR_ITERATIONS)
        .and_then(|s| s.eigenvalues())
        .map_or(f64::INFINITY, |e| {
            e.iter().map(|r| r.norm()).fold(0.0, f64::max)
        })
}

/// The states that drive the dynamics: all but the heading and the position (`psi`,
/// `x`, `y`, indices 2-4 of [`State::to_array`]), which are pure integrals that nothing
/// else depends on.
const DYNAMIC: [usize; N_DYNAMIC] = [0, 1, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18];
const N_DYNAMIC: usize = N_STATES - 3;

/// Eigenvalues \[1/s\] of the model linearised at rest on a flat road (central
/// differences of the state derivative), over the dynamic states (all but the heading
/// and the position, which nothing depends on): the 7 ride DOFs and the 2 lateral
/// states.
pub fn eigenvalues_at_rest(model: &Model) -> Vec<Complex<f64>> {
    let inputs = Inputs::new(0.0, [0.0; 4]);
    let base = State::default().to_array();
    let rate = |x: [f64; N_STATES]| model.derivative_at(&State::from_array(&x), &inputs).0;
    let mut jac = SMatrix::<f64, N_DYNAMIC, N_DYNAMIC>::zeros();
    for (c, &j) in DYNAMIC.iter().enumerate() {
        // The states are of order 1e-3..1 at most; 1e-7 keeps the central difference
        // within ~1e-8 relative of the (here linear) Jacobian.
        let e = 1e-7;
        let (mut up, mut down) = (base, base);
        up[j] += e;
        down[j] -= e;
        let (fu, fd) = (rate(up).to_array(), rate(down).to_array());
        for (r, &i) in DYNAMIC.iter().enumerate() {
            jac[(r, c)] = (fu[i] - fd[i]) / (2.0 * e);
        }
    }
    // Bounded iterations (nalgebra's `complex_eigenvalues` never gives up on a
    // non-finite matrix); a Jacobian that does not converge gives NaN eigenvalues,
    // which [`check_stability`] refuses.
    match Schur::try_new(jac, f64::EPSILON, MAX_SCHUR_ITERATIONS) {
        Some(s) => s.complex_eigenvalues().iter().copied().collect(),
        None => vec![Complex::new(f64::NAN, f64::NAN); N_DYNAMIC],
    }
}

/// Iterations of the Schur decomposition before it gives up (converged ones take a few
/// dozen).
const MAX_SCHUR_ITERATIONS: usize = 10_000;

/// Checks that AB4 at `d` \[s\] is stable, with [`MARGIN`], for every mode of `model`
/// at rest; the error names `dt_s` (the step `h = 4 d`) and the offending mode.
pub fn check_stability(model: &Model, d: f64) -> Result<(), ModelError> {
    // A mode that grows in the model itself (a vehicle unstable at rest, say) is the
    // physics, not the method: only decaying modes must decay in the scheme.
    let eigenvalues = eigenvalues_at_rest(model);
    if eigenvalues
        .iter()
        .any(|l| !(l.re.is_finite() && l.im.is_finite()))
    {
        return Err(ModelError::Invalid {
            key: "vehicle".into(),
            value: "(its parameters)".into(),
            reason: "the model linearised at rest is not finite or has no eigenvalues: some parameter is far outside any vehicle's (see docs/model.md section 10)".into(),
        });
    }
    for lambda in eigenvalues.into_iter().filter(|l| l.re < 0.0) {
        let z = lambda * (MARGIN * d);
        // NaN (a non-finite model) fails too.
        let stable = amplification(z) < 1.0;
        if !stable {
            return Err(ModelError::invalid(
                "dt_s",
                4.0 * d,
                &format!(
                    "too long for the Adams-Bashforth scheme of rough roads at {:.1} km/h: \
                     the mode at {:.1}{:+.1}i 1/s (|lambda| h/4 = {:.2}) is outside its \
                     stability region; use a shorter dt_s or scheme = \"rk4\"",
                    model.speed_mps * 3.6,
                    lambda.re,
                    lambda.im,
                    lambda.norm() * d,
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Case, Scheme};

    #[test]
    fn stability_region_matches_the_textbook_boundary() {
        // AB4's region meets the negative real axis at -3/10 (Hairer & Wanner, or the
        // boundary locus z(theta) at theta = pi: rho(-1)/sigma(-1) = 2 / (-160/24)).
        assert!(amplification(Complex::new(-0.29, 0.0)) < 1.0);
        assert!(amplification(Complex::new(-0.31, 0.0)) > 1.0);
        // Small z in the left half-plane is stable, in the right half-plane not.
        assert!(amplification(Complex::new(-0.01, 0.05)) < 1.0);
        assert!(amplification(Complex::new(0.01, 0.0)) > 1.0);
        // z = 0: the principal root is exactly 1 (consistency), the others are smaller.
        assert!((amplification(Complex::new(0.0, 0.0)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn reference_vehicle_modes_are_the_ride_and_lateral_ones() {
        let model = Case::default().resolve().unwrap().model;
        let eig = eigenvalues_at_rest(&model);
        // 7 ride DOFs (14 eigenvalues) and the 2 lateral states (vy, r), all decaying.
        assert_eq!(eig.len(), 16, "{eig:?}");
        assert!(eig.iter().all(|l| l.re < 0.0), "{eig:?}");
        // The fastest mode is wheel hop, ~12 Hz with heavy damping: |lambda| of order
        // 2 pi 12 = 75 1/s.
        let fastest = eig.iter().map(|l| l.norm()).fold(0.0, f64::max);
        assert!((50.0..150.0).contains(&fastest), "{fastest}");
    }

    #[test]
    fn default_rough_step_is_stable_and_low_speeds_are_refused() {
        let case = |kmh: f64| Case {
            speed_kmh: kmh,
            ..Case::default()
        };
        let d = 0.25 * crate::case::ROUGH_STEP_MAX_S;
        for kmh in [20.0, 54.0, 120.0] {
            let model = case(kmh).resolve().unwrap().model;
            assert!(check_stability(&model, d).is_ok(), "{kmh} km/h");
        }
        let slow = case(2.0).resolve().unwrap().model;
        let err = check_stability(&slow, d).unwrap_err().to_string();
        assert!(err.contains("dt_s") && err.contains("rk4"), "{err}");
    }

    #[test]
    fn the_rough_road_default_gives_way_to_rk4_where_adams_is_unstable() {
        let rough = |kmh: f64, scheme: Option<Scheme>| {
            Case {
                speed_kmh: kmh,
                scheme,
                ..Case::default()
            }
            .resolve_on(crate::Surface::CLASS_C)
        };
        assert_eq!(
            rough(54.0, None).unwrap().integration.scheme,
            Scheme::Adams4
        );
        assert_eq!(rough(2.0, None).unwrap().integration.scheme, Scheme::Rk4);
        let err = rough(2.0, Some(Scheme::Adams4)).unwrap_err().to_string();
        assert!(err.contains("dt_s"), "{err}");
        // And the fallback still runs: a slow fishhook on an ISO-like rough input.
        let case = rough(2.0, None).unwrap();
        let run = case.run_on(|t| [0.002 * (7.0 * t).sin(); 4], &mut ());
        assert_eq!(run.status, crate::Status::Ok);
    }
}
