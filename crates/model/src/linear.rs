//! Linear analyses of the 7-DOF ride/roll model: undamped modes (16) and damped
//! frequency responses to lateral acceleration and to road input.
//!
//! Generalised coordinates q = [z, theta, phi, zu1, zu2, zu3, zu4]. With H the 4x3
//! geometry matrix (14), Ks, Cs, Kt diagonal:
//! M = diag(ms, Iy, Ix, mu_i), K = [[H'KsH, -H'Ks], [-KsH, Ks+Kt]], C likewise with Cs.
//! Inputs: lateral acceleration ay enters as the roll moment ms d ay; road heights zg
//! enter the unsprung equations as Kt zg.

use nalgebra::{Complex, SMatrix, SVector, SymmetricEigen};
use serde::Serialize;

use crate::dynamics::State;
use crate::vehicle::Vehicle;

type Mat7 = SMatrix<f64, 7, 7>;

/// Names of the seven DOFs, in order.
pub const DOF_NAMES: [&str; 7] = ["z", "theta", "phi", "zu1", "zu2", "zu3", "zu4"];

/// Whether the gravity (overturning) term ms g d phi of the roll equation counts as a
/// (negative) roll stiffness. The paper's (16) leaves it out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GravityStiffness {
    /// As the paper's modal analysis (16).
    #[default]
    Excluded,
    /// K[phi, phi] -= ms g d, consistent with the time-domain roll equation (8).
    Included,
}

/// Mass, stiffness and damping matrices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matrices {
    /// Mass matrix M (diagonal).
    pub m: Mat7,
    /// Stiffness matrix K.
    pub k: Mat7,
    /// Damping matrix C.
    pub c: Mat7,
}

impl Matrices {
    /// Assembles M, K, C for `vehicle`.
    pub fn new(v: &Vehicle, gravity: GravityStiffness) -> Self {
        let mut m = Mat7::zeros();
        m[(0, 0)] = v.sprung_mass_kg;
        m[(1, 1)] = v.pitch_inertia_kgm2;
        m[(2, 2)] = v.roll_inertia_kgm2;
        for i in 0..4 {
            m[(3 + i, 3 + i)] = v.unsprung_mass_kg.0[i];
        }
        let assemble = |spring: &[f64; 4], tyre: &[f64; 4]| {
            let mut k = Mat7::zeros();
            for i in 0..4 {
                let h = v.corner_geometry(i);
                for r in 0..3 {
                    for c in 0..3 {
                        k[(r, c)] += h[r] * spring[i] * h[c];
                    }
                    k[(r, 3 + i)] -= h[r] * spring[i];
                    k[(3 + i, r)] -= spring[i] * h[r];
                }
                k[(3 + i, 3 + i)] += spring[i] + tyre[i];
            }
            k
        };
        let mut k = assemble(
            &v.suspension_stiffness_n_per_m.0,
            &v.tyre_vertical_stiffness_n_per_m.0,
        );
        if gravity == GravityStiffness::Included {
            k[(2, 2)] -= v.sprung_mass_kg * v.gravity_mps2 * v.roll_arm_m;
        }
        let c = assemble(&v.suspension_damping_ns_per_m.0, &[0.0; 4]);
        Self { m, k, c }
    }
}

/// The state at rest on constant road heights `zg` \[m\]: the static solution of
/// K q = [0, 0, 0, Kt zg] with the gravity term in K (consistent with the small-angle
/// roll equation (8)); lateral states zero. Exactly the zero state on a flat road.
pub fn static_equilibrium(v: &Vehicle, zg: &[f64; 4]) -> State {
    if zg.iter().all(|z| *z == 0.0) {
        return State::default();
    }
    let mats = Matrices::new(v, GravityStiffness::Included);
    let kt = &v.tyre_vertical_stiffness_n_per_m.0;
    let f = SVector::<f64, 7>::from_fn(|i, _| if i >= 3 { kt[i - 3] * zg[i - 3] } else { 0.0 });
    // K is symmetric positive definite whenever the roll stiffness exceeds ms g d; for a
    // statically unstable vehicle there is no rest state: start from zero.
    match mats.k.cholesky() {
        Some(c) => {
            let q = c.solve(&f);
            State {
                z: q[0],
                theta: q[1],
                phi: q[2],
                zu: [q[3], q[4], q[5], q[6]],
                ..State::default()
            }
        }
        None => State::default(),
    }
}

/// One undamped mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// Share of the mode's kinetic energy in each DOF [%], in [`DOF_NAMES`] order.
    pub energy_pct: [f64; 7],
}

/// Undamped modes (16), sorted by frequency. With M diagonal, the mass-normalised
/// problem M^-1/2 K M^-1/2 u = w^2 u is symmetric and u_i^2 is DOF i's share of the
/// kinetic energy.
pub fn modes(v: &Vehicle, gravity: GravityStiffness) -> Vec<Mode> {
    let mats = Matrices::new(v, gravity);
    let s: SVector<f64, 7> = SVector::from_fn(|i, _| 1.0 / mats.m[(i, i)].sqrt());
    let a = Mat7::from_fn(|r, c| s[r] * mats.k[(r, c)] * s[c]);
    // Bounded iterations: nalgebra's `new` never gives up on a non-finite matrix, whose
    // modes come out NaN instead.
    let Some(eig) = SymmetricEigen::try_new(a, f64::EPSILON, 10_000) else {
        return (0..7)
            .map(|_| Mode {
                frequency_hz: f64::NAN,
                energy_pct: [f64::NAN; 7],
            })
            .collect();
    };
    let mut out: Vec<Mode> = (0..7)
        .map(|j| {
            let u = eig.eigenvectors.column(j);
            let norm: f64 = u.iter().map(|x| x * x).sum();
            Mode {
                frequency_hz: eig.eigenvalues[j].max(0.0).sqrt() / std::f64::consts::TAU,
                energy_pct: std::array::from_fn(|i| 100.0 * u[i] * u[i] / norm),
            }
        })
        .collect();
    out.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    out
}

/// Input of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Input {
    /// Lateral acceleration [m/s^2], as the roll moment ms d ay.
    LateralAcceleration,
    /// Road: unit amplitude on the right track, the left lagging by `phase_deg`
    /// (zg1 = e^{-j sigma}, zg3 = 1), rear tracks in phase with the front.
    Road {
        /// Left/right phase difference sigma \[deg\].
        phase_deg: f64,
    },
}

/// Output of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Output {
    /// Roll angle phi \[rad\].
    Roll,
    /// Left-front wheel bounce zu1 \[m\].
    WheelBounce,
}

/// Complex response q(jw) of all 7 DOFs to `input` at `f_hz`.
pub fn response(mats: &Matrices, v: &Vehicle, input: Input, f_hz: f64) -> [Complex<f64>; 7] {
    let w = std::f64::consts::TAU * f_hz;
    let a = SMatrix::<Complex<f64>, 7, 7>::from_fn(|r, c| {
        Complex::new(mats.k[(r, c)] - w * w * mats.m[(r, c)], w * mats.c[(r, c)])
    });
    let mut f = SVector::<Complex<f64>, 7>::zeros();
    match input {
        Input::LateralAcceleration => f[2] = Complex::new(v.sprung_mass_kg * v.roll_arm_m, 0.0),
        Input::Road { phase_deg } => {
            let left = Complex::from_polar(1.0, -phase_deg.to_radians());
            let kt = &v.tyre_vertical_stiffness_n_per_m.0;
            for (i, zg) in [left, left, Complex::new(1.0, 0.0), Complex::new(1.0, 0.0)]
                .into_iter()
                .enumerate()
            {
                f[3 + i] = zg * kt[i];
            }
        }
    }
    // K - w^2 M + jwC is non-singular for w > 0 with any damping; at an undamped
    // resonance the caller gets infinities, which is the truth.
    let q = a
        .lu()
        .solve(&f)
        .unwrap_or_else(|| SVector::from_element(Complex::new(f64::INFINITY, 0.0)));
    std::array::from_fn(|i| q[i])
}

/// Magnitudes at or below this (in SI units, see [`FrequencyResponse::magnitude_unit`])
/// are the round-off of a response that is zero (about 1e-17 for roll on an in-phase
/// road); the smallest the model does give over 0.1-100 Hz are about 8e-8 (wheel bounce
/// to lateral acceleration).
pub const ROUND_OFF_MAGNITUDE: f64 = 1e-12;

/// A frequency response curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencyResponse {
    /// Input.
    pub input: Input,
    /// Output.
    pub output: Output,
    /// Frequency of the largest magnitude \[Hz\]: the refined resonance where the
    /// largest is an interior maximum, else the grid's end point.
    pub peak_hz: f64,
    /// Largest magnitude, in [`FrequencyResponse::magnitude_unit`].
    pub peak_magnitude: f64,
    /// SI unit of the magnitudes: `rad/(m/s^2)`, `rad/m`, `m/(m/s^2)` or `m/m`.
    pub magnitude_unit: &'static str,
    /// Every local maximum of the magnitude above round-off
    /// ([`ROUND_OFF_MAGNITUDE`]) \[Hz\], ascending: none for an output the input
    /// does not excite (roll on an in-phase road). Each is found on the grid and
    /// refined by golden-section search on the response between its grid
    /// neighbours ([`refine_maximum`]), so it does not depend on the grid's density.
    pub resonances_hz: Vec<f64>,
    /// Frequencies \[Hz\], log-spaced.
    pub frequency_hz: Vec<f64>,
    /// |output/input|.
    pub magnitude: Vec<f64>,
    /// Phase of output/input \[deg\].
    pub phase_deg: Vec<f64>,
}

/// A mode as `rollsweep modal --json` and the Python `modal()` give it: the energy
/// shares keyed by DOF name.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeReport {
    /// Natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// Share of the kinetic energy per DOF [%], by [`DOF_NAMES`] name.
    pub energy_pct: std::collections::BTreeMap<&'static str, f64>,
}

impl From<&Mode> for ModeReport {
    fn from(m: &Mode) -> Self {
        Self {
            frequency_hz: m.frequency_hz,
            energy_pct: DOF_NAMES.iter().copied().zip(m.energy_pct).collect(),
        }
    }
}

/// A frequency response as `rollsweep freq-response --json` and the Python
/// `freq_response()` give it: the input by name, its road phase difference apart.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResponseReport<'a> {
    /// `lateral_acceleration` or `road`.
    pub input: &'static str,
    /// The road input's left/right phase difference \[deg\] (none for lateral acceleration).
    pub road_phase_difference_deg: Option<f64>,
    /// Output.
    pub output: Output,
    /// Frequency of the largest magnitude \[Hz\].
    pub peak_hz: f64,
    /// Largest magnitude.
    pub peak_magnitude: f64,
    /// SI unit of the magnitudes.
    pub magnitude_unit: &'static str,
    /// Resonances \[Hz\].
    pub resonances_hz: &'a [f64],
    /// Frequencies \[Hz\].
    pub frequency_hz: &'a [f64],
    /// |output/input|.
    pub magnitude: &'a [f64],
    /// Phase \[deg\].
    pub phase_deg: &'a [f64],
}

impl<'a> From<&'a FrequencyResponse> for ResponseReport<'a> {
    fn from(r: &'a FrequencyResponse) -> Self {
        let (input, road_phase_difference_deg) = match r.input {
            Input::LateralAcceleration => ("lateral_acceleration", None),
            Input::Road { phase_deg } => ("road", Some(phase_deg)),
        };
        Self {
            input,
            road_phase_difference_deg,
            output: r.output,
            peak_hz: r.peak_hz,
            peak_magnitude: r.peak_magnitude,
            magnitude_unit: r.magnitude_unit,
            resonances_hz: &r.resonances_hz,
            frequency_hz: &r.frequency_hz,
            magnitude: &r.magnitude,
            phase_deg: &r.phase_deg,
        }
    }
}

/// The maximum of a function `g` unimodal on \[lo, hi\] (Hz), by golden-section search
/// on log f (the grid is log-spaced) to a relative width of 1e-10: (f, g(f)).
pub fn refine_maximum(g: &impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo.ln(), hi.ln());
    let mut c = b - inv_phi * (b - a);
    let mut d = a + inv_phi * (b - a);
    let (mut gc, mut gd) = (g(c.exp()), g(d.exp()));
    while b - a > 1e-10 {
        if gc >= gd {
            b = d;
            d = c;
            gd = gc;
            c = b - inv_phi * (b - a);
            gc = g(c.exp());
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + inv_phi * (b - a);
            gd = g(d.exp());
        }
    }
    let f = (0.5 * (a + b)).exp();
    (f, g(f))
}

/// Frequency responses of roll and wheel bounce to `input`, `points` log-spaced
/// frequencies over [f_min, f_max] Hz.
pub fn frequency_responses(
    v: &Vehicle,
    input: Input,
    f_min: f64,
    f_max: f64,
    points: usize,
) -> Vec<FrequencyResponse> {
    let mats = Matrices::new(v, GravityStiffness::Included);
    let freqs: Vec<f64> = (0..points)
        .map(|i| f_min * (f_max / f_min).powf(i as f64 / (points.max(2) - 1) as f64))
        .collect();
    let q: Vec<[Complex<f64>; 7]> = freqs
        .iter()
        .map(|&f| response(&mats, v, input, f))
        .collect();
    [(Output::Roll, 2), (Output::WheelBounce, 3)]
        .into_iter()
        .map(|(output, dof)| {
            let magnitude: Vec<f64> = q.iter().map(|x| x[dof].norm()).collect();
            let phase_deg = q.iter().map(|x| x[dof].arg().to_degrees()).collect();
            let dof_magnitude = |f: f64| response(&mats, v, input, f)[dof].norm();
            // Grid local maxima above round-off, each refined on the response itself.
            let resonances: Vec<(f64, f64)> = (1..magnitude.len().saturating_sub(1))
                .filter(|&i| magnitude[i] > magnitude[i - 1] && magnitude[i] >= magnitude[i + 1])
                .filter(|&i| magnitude[i] > ROUND_OFF_MAGNITUDE)
                .map(|i| refine_maximum(&dof_magnitude, freqs[i - 1], freqs[i + 1]))
                .collect();
            let resonances_hz = resonances.iter().map(|r| r.0).collect();
            let (ipk, &grid_peak) = magnitude
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap_or((0, &0.0));
            // The largest refined resonance, or the grid's largest point where the
            // largest magnitude is at an end of the grid (no interior maximum beats it).
            let (peak_hz, peak_magnitude) = resonances
                .iter()
                .copied()
                .filter(|r| r.1 >= grid_peak)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((freqs[ipk], grid_peak));
            let magnitude_unit = match (input, output) {
                (Input::LateralAcceleration, Output::Roll) => "rad/(m/s^2)",
                (Input::LateralAcceleration, Output::WheelBounce) => "m/(m/s^2)",
                (Input::Road { .. }, Output::Roll) => "rad/m",
                (Input::Road { .. }, Output::WheelBounce) => "m/m",
            };
            FrequencyResponse {
                input,
                output,
                peak_hz,
                peak_magnitude,
                magnitude_unit,
                resonances_hz,
                frequency_hz: freqs.clone(),
                magnitude,
                phase_deg,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wheel_hop_frequency_is_sqrt_ks_plus_kt_over_mu() {
        let v = Vehicle::default();
        let want =
            ((20_000.0_f64 + 200_000.0) / v.unsprung_mass_kg.0[0]).sqrt() / std::f64::consts::TAU;
        let modes = modes(&v, GravityStiffness::Excluded);
        let hop: Vec<&Mode> = modes
            .iter()
            .filter(|m| m.energy_pct[3..].iter().sum::<f64>() > 90.0)
            .collect();
        assert_eq!(hop.len(), 4, "four wheel-hop modes");
        for m in hop {
            assert!(
                (m.frequency_hz / want - 1.0).abs() < 0.01,
                "{} vs {want}",
                m.frequency_hz
            );
        }
    }

    #[test]
    fn roll_mode_is_almost_pure_roll() {
        let v = Vehicle::default();
        let modes = modes(&v, GravityStiffness::Excluded);
        let roll = modes
            .iter()
            .max_by(|a, b| a.energy_pct[2].total_cmp(&b.energy_pct[2]))
            .unwrap();
        assert!(roll.energy_pct[2] > 95.0, "{:?}", roll);
        // Quasi-static roll frequency with the tyre springs in series: about 1.4 Hz.
        let k_roll = v.roll_stiffness_nm_per_rad();
        let series = 1.0 / (1.0 / 20_000.0 + 1.0 / 200_000.0) / 20_000.0;
        let want = (k_roll * series / v.roll_inertia_kgm2).sqrt() / std::f64::consts::TAU;
        assert!(
            (roll.frequency_hz / want - 1.0).abs() < 0.02,
            "{} vs {want}",
            roll.frequency_hz
        );
    }

    #[test]
    fn frequencies_do_not_depend_on_damping() {
        let v = Vehicle::default();
        let stiff = Vehicle {
            suspension_damping_ns_per_m: crate::PerCorner::all(9_000.0),
            ..v
        };
        let (a, b) = (
            modes(&v, GravityStiffness::Excluded),
            modes(&stiff, GravityStiffness::Excluded),
        );
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.frequency_hz, y.frequency_hz);
        }
    }

    #[test]
    fn static_equilibrium_balances_every_force() {
        use crate::dynamics::{Model, ModelOptions};
        let v = Vehicle::default();
        let tyre = crate::tyre::preset("A").unwrap().coefficients;
        let m = Model::new(v, tyre, ModelOptions::default(), 15.0).unwrap();
        let zg = [0.031, -0.012, 0.004, 0.02];
        let x = static_equilibrium(&v, &zg);
        let (rate, out) = m.derivative(&x, 0.0, &zg);
        for a in [rate.z_dot, rate.theta_dot, rate.phi_dot] {
            assert!(a.abs() < 1e-9, "{rate:?}");
        }
        assert!(rate.zu_dot.iter().all(|a| a.abs() < 1e-6), "{rate:?}");
        // The loads still carry the weight; a uniform lift moves everything up rigidly.
        assert!((out.fz.iter().sum::<f64>() - v.total_mass_kg * v.gravity_mps2).abs() < 1e-6);
        let up = static_equilibrium(&v, &[0.05; 4]);
        assert!(
            (up.z - 0.05).abs() < 1e-12
                && up.zu.iter().all(|z| (z - 0.05).abs() < 1e-12)
                && up.phi.abs() < 1e-12
        );
        assert_eq!(static_equilibrium(&v, &[0.0; 4]), State::default());
    }

    #[test]
    fn golden_section_finds_a_known_maximum() {
        // A unit-mass oscillator's displacement to force: the maximum of
        // 1/sqrt((k - w^2)^2 + (c w)^2) is at w^2 = k - c^2/2.
        let (k, c) = (40.0_f64, 1.5_f64);
        let g = |f: f64| {
            let w = std::f64::consts::TAU * f;
            1.0 / ((k - w * w).powi(2) + (c * w).powi(2)).sqrt()
        };
        let want = (k - c * c / 2.0).sqrt() / std::f64::consts::TAU;
        let (f, m) = refine_maximum(&g, 0.8, 1.3);
        assert!((f / want - 1.0).abs() < 1e-8, "{f} vs {want}");
        assert!(m >= g(want * (1.0 + 1e-6)) && m >= g(want * (1.0 - 1e-6)));
    }

    #[test]
    fn refined_resonances_do_not_depend_on_the_grid() {
        let v = Vehicle::default();
        for input in [Input::LateralAcceleration, Input::Road { phase_deg: 180.0 }] {
            let coarse = frequency_responses(&v, input, 0.1, 30.0, 60);
            let fine = frequency_responses(&v, input, 0.1, 30.0, 6000);
            for (a, b) in coarse.iter().zip(&fine) {
                assert_eq!(a.resonances_hz.len(), b.resonances_hz.len(), "{input:?}");
                for (x, y) in a.resonances_hz.iter().zip(&b.resonances_hz) {
                    assert!((x / y - 1.0).abs() < 1e-7, "{input:?}: {x} vs {y}");
                }
                assert!((a.peak_hz / b.peak_hz - 1.0).abs() < 1e-7);
                // The refined peak is at least the best grid point.
                let grid_best = b.magnitude.iter().copied().fold(0.0, f64::max);
                assert!(b.peak_magnitude >= grid_best);
            }
        }
    }

    #[test]
    fn energy_shares_sum_to_100() {
        for m in modes(&Vehicle::default(), GravityStiffness::Included) {
            assert!((m.energy_pct.iter().sum::<f64>() - 100.0).abs() < 1e-9);
        }
    }

    #[test]
    fn roll_response_to_ay_tends_to_the_static_roll_gain() {
        let v = Vehicle::default();
        let fr = frequency_responses(&v, Input::LateralAcceleration, 0.001, 20.0, 200);
        let roll = &fr[0];
        let ms_d = v.sprung_mass_kg * v.roll_arm_m;
        // Static roll gain of the small-angle model with tyre compliance in series.
        let mats = Matrices::new(&v, GravityStiffness::Included);
        let q = response(&mats, &v, Input::LateralAcceleration, 1e-6);
        assert!((roll.magnitude[0] / q[2].norm() - 1.0).abs() < 1e-3);
        let rigid = ms_d / (v.roll_stiffness_nm_per_rad() - ms_d * v.gravity_mps2);
        assert!(roll.magnitude[0] > rigid, "tyre compliance adds roll");
        assert!(
            (1.0..2.0).contains(&roll.peak_hz),
            "roll resonance {}",
            roll.peak_hz
        );
        let road = frequency_responses(&v, Input::Road { phase_deg: 0.0 }, 0.2, 20.0, 200);
        assert!(
            road[0].peak_magnitude < ROUND_OFF_MAGNITUDE && road[0].resonances_hz.is_empty(),
            "in-phase road excites no roll: {} {:?}",
            road[0].peak_magnitude,
            road[0].resonances_hz
        );
        assert!(road[1].peak_magnitude > 1e3 * ROUND_OFF_MAGNITUDE);
        let hop = frequency_responses(&v, Input::Road { phase_deg: 180.0 }, 0.2, 20.0, 400);
        assert!(
            (10.0..14.0).contains(&hop[1].peak_hz),
            "wheel hop {}",
            hop[1].peak_hz
        );
    }
}
