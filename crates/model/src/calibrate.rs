//! The calibration of what the paper leaves open, jointly against every published
//! no-road figure (docs/model.md section 12).
//!
//! The paper prints Table 2's tyre characteristics but not its Magic Formula fit, and
//! names the NHTSA fishhook 1a but not its handwheel amplitude. With a tyre that meets
//! Table 2 exactly (peak coefficient 0.9064 at 8 deg) the reference case (54 km/h,
//! fishhook 1a, no road) saturates at the tyres' grip, and its peak RCF1n stays well
//! below Table 6's 0.7227 whatever the amplitude; Table 7's 4664 N lateral force at no
//! more than 5040 N load also needs a coefficient of at least 0.925. So three numbers are
//! fitted, by weighted least squares over the six published no-road figures
//! ([`TARGETS`]):
//!
//! - the **grip scale** g over the Table 2 fits (peak force and cornering stiffness, so
//!   the peak slip angle stays Table 2's). One rule for both tyres: A and B are the
//!   Table 2 fits times the same g, the excess grip being a property of the paper's
//!   unprinted fit, not of one tyre; B is never fitted to a B result;
//! - the fishhook's **SIS multiplier** k: amplitude = k x the handwheel angle of a
//!   simulated SIS test at 0.3 g (NHTSA: 6.5);
//! - the fishhook's **handwheel rate** (NHTSA: 720 deg/s), which with the amplitude
//!   sets when the counter-steer hold starts, hence the peak's time.
//!
//! For the fishhook a handwheel rate R at steering ratio r is the same manoeuvre as the
//! rate 720 at the ratio 720 r / R (only the road-wheel rate R / r and the road-wheel
//! amplitude enter; `--free grip,sis,ratio` finds the same optimum as a ratio, 26.2).
//! The rate is shipped, the ratio stays 16: the ratio is a vehicle-wide default that
//! every given handwheel amplitude of every manoeuvre divides by, and it is part of
//! every study's identity.
//!
//! Weights: each residual is (prediction - target) / sigma. Sigma is 1 % of the value
//! for the five printed figures (the report's "matches" tolerance: a 1 % miss costs one
//! unit) and 0.144 s for the peak time, the standard deviation of rounding to the half
//! second ("about 2.5 s" read off a plot: 0.5 / sqrt 12). The minimiser is
//! Levenberg-Marquardt on central-difference Jacobians, started from a coarse grid.
//! `rollsweep calibrate --write` regenerates data/tyres.toml and data/calibration.toml
//! from this code; a test checks the shipped files are what it writes.

use serde::Serialize;

use crate::ModelError;
use crate::case::{Case, TyreSpec};
use crate::simulate::Summary;
use crate::tyre::{self, ShapeChoice, Table2Target, TyrePreset, fit_table2};
use crate::vehicle::Vehicle;

pub use crate::reference::{
    CALIBRATION_TOML, CalibrationFile, Knob, NHTSA_FISHHOOK_MULTIPLIER, NHTSA_FISHHOOK_RATE_DPS,
    Params, TargetRecord, fishhook_rate_dps, fishhook_sis_multiplier, shipped,
};

/// Table 6, "without road": the reference case's peak RCF1n.
pub const TABLE6_REFERENCE_PEAK_RCF1N: f64 = 0.7227;

/// A published no-road figure of the reference case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Target {
    /// jobs.parquet column of the figure.
    pub figure: &'static str,
    /// Where the paper gives it.
    pub source: &'static str,
    /// The published value, in the figure's unit.
    pub value: f64,
    /// The residual's scale (its weight is 1/sigma^2), same unit.
    pub sigma: f64,
}

/// Every published no-road figure of the reference case, with its weight.
pub const TARGETS: [Target; 6] = [
    Target {
        figure: "peak_rcf1n",
        source: "Table 6, without road",
        value: TABLE6_REFERENCE_PEAK_RCF1N,
        sigma: 0.01 * TABLE6_REFERENCE_PEAK_RCF1N,
    },
    Target {
        figure: "t_peak_rcf1n_s",
        source: "Section 5.2: most dangerous instant without road, about 2.5 s",
        value: 2.5,
        sigma: 0.144,
    },
    Target {
        figure: "max_fz4_n",
        source: "Table 7, without road: max tyre load",
        value: 5040.0,
        sigma: 50.4,
    },
    Target {
        figure: "min_fz4_n",
        source: "Table 7, without road: min tyre load",
        value: 1653.0,
        sigma: 16.53,
    },
    Target {
        figure: "max_fy4_n",
        source: "Table 7, without road: max lateral force",
        value: 4664.0,
        sigma: 46.64,
    },
    Target {
        figure: "min_fy4_n",
        source: "Table 7, without road: min lateral force",
        value: -2439.0,
        sigma: 24.39,
    },
];

/// The figure `name` of a run's summary, through the figures table (NaN for a name
/// it does not have or a figure the run did not produce).
fn figure(s: &Summary, name: &str) -> f64 {
    crate::figures::figure(name)
        .and_then(|f| f.value(s))
        .unwrap_or(f64::NAN)
}

impl Params {
    /// The values before any calibration: Table 2, NHTSA's 6.5 and 720 deg/s, ratio 16.
    pub fn uncalibrated() -> Self {
        Self {
            grip_scale: 1.0,
            sis_multiplier: NHTSA_FISHHOOK_MULTIPLIER,
            fishhook_rate_dps: NHTSA_FISHHOOK_RATE_DPS,
            steering_ratio: Case::default().manoeuvre.steering_ratio,
        }
    }

    /// `case` with its tyre replaced by "A-table2" times the grip scale and its
    /// manoeuvre's SIS multiplier and ratio set (amplitude by the SIS rule).
    pub fn apply(&self, case: &Case) -> Case {
        let mut c = Case {
            tyre: TyreSpec::Preset("A-table2".into()),
            tyre_grip_scale: self.grip_scale,
            ..case.clone()
        };
        c.manoeuvre.amplitude_deg = None;
        c.manoeuvre.sis.multiplier = Some(self.sis_multiplier);
        c.manoeuvre.rate_dps = Some(self.fishhook_rate_dps);
        c.manoeuvre.steering_ratio = self.steering_ratio;
        c
    }
}

/// The prediction of one target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Residual {
    /// The target.
    pub target: Target,
    /// The engine's value with the fitted parameters.
    pub predicted: f64,
    /// (predicted - value) / sigma.
    pub weighted: f64,
    /// predicted / value - 1 [%].
    pub relative_pct: f64,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The fitted parameters (the fixed ones at their start).
    pub params: Params,
    /// Which parameters were free.
    pub free: Vec<Knob>,
    /// Every target's residual.
    pub residuals: Vec<Residual>,
    /// Sum of squared weighted residuals.
    pub cost: f64,
    /// The same at the uncalibrated parameters ([`Params::uncalibrated`]).
    pub cost_uncalibrated: f64,
    /// Levenberg-Marquardt iterations taken.
    pub iterations: usize,
    /// The handwheel amplitude the fitted SIS rule gives \[deg\].
    pub amplitude_deg: f64,
}

/// Runs the reference case `base` with `p` and returns its summary and amplitude.
fn run(base: &Case, p: &Params) -> Result<(Summary, f64), ModelError> {
    let resolved = p.apply(base).resolve()?;
    Ok((resolved.run_flat(&mut ()).summary, resolved.amplitude_deg))
}

/// The weighted residuals of every target at `p`.
fn residuals(base: &Case, p: &Params) -> Result<Vec<f64>, ModelError> {
    let (s, _) = run(base, p)?;
    Ok(TARGETS
        .iter()
        .map(|t| (figure(&s, t.figure) - t.value) / t.sigma)
        .collect())
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

/// Fits the `free` parameters of `base` (normally [`Case::default`]) to [`TARGETS`]:
/// the best point of a coarse grid (5 points per free knob), then Levenberg-Marquardt
/// until the cost changes by less than 1e-9 relative.
pub fn calibrate(base: &Case, free: &[Knob]) -> Result<Calibration, ModelError> {
    let start = Params::uncalibrated();
    let cost_uncalibrated = sum_sq(&residuals(base, &start)?);
    let mut p = coarse_grid(base, free, start)?;
    let mut r = residuals(base, &p)?;
    let mut cost = sum_sq(&r);
    let mut lambda = 1e-2;
    let mut iterations = 0;
    while iterations < 60 {
        iterations += 1;
        let jac = jacobian(base, free, &p)?;
        let n = free.len();
        // Normal equations (J^T J + lambda diag(J^T J)) d = -J^T r.
        let jtj = nalgebra::DMatrix::from_fn(n, n, |a, b| {
            (0..r.len()).map(|i| jac[a][i] * jac[b][i]).sum::<f64>()
        });
        let jtr = nalgebra::DVector::from_fn(n, |a, _| {
            (0..r.len()).map(|i| jac[a][i] * r[i]).sum::<f64>()
        });
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(d) = a.lu().solve(&(-&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let mut q = p;
            for (k, knob) in free.iter().enumerate() {
                knob.set(&mut q, knob.get(&p) + d[k]);
            }
            let rq = residuals(base, &q)?;
            let cq = sum_sq(&rq);
            if cq < cost {
                let converged = (cost - cq) <= 1e-9 * cost.max(1e-300);
                p = q;
                r = rq;
                cost = cq;
                lambda = (lambda / 3.0).max(1e-9);
                improved = !converged;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    let (s, amplitude_deg) = run(base, &p)?;
    Ok(Calibration {
        params: p,
        free: free.to_vec(),
        residuals: TARGETS
            .iter()
            .map(|t| {
                let predicted = figure(&s, t.figure);
                Residual {
                    target: *t,
                    predicted,
                    weighted: (predicted - t.value) / t.sigma,
                    relative_pct: 100.0 * (predicted / t.value - 1.0),
                }
            })
            .collect(),
        cost,
        cost_uncalibrated,
        iterations,
        amplitude_deg,
    })
}

/// The best point of a grid of 5 values per free knob over its bounds.
fn coarse_grid(base: &Case, free: &[Knob], start: Params) -> Result<Params, ModelError> {
    let mut best = (f64::INFINITY, start);
    let n = 5usize.pow(free.len() as u32);
    for i in 0..n {
        let mut p = start;
        let mut idx = i;
        for knob in free {
            let (lo, hi) = knob.bounds();
            knob.set(&mut p, lo + (hi - lo) * (idx % 5) as f64 / 4.0);
            idx /= 5;
        }
        let c = sum_sq(&residuals(base, &p)?);
        if c < best.0 {
            best = (c, p);
        }
    }
    Ok(best.1)
}

/// d residual / d knob by central differences (steps 1e-4 of each knob's bounds' width,
/// one-sided at a bound), per free knob.
fn jacobian(base: &Case, free: &[Knob], p: &Params) -> Result<Vec<Vec<f64>>, ModelError> {
    free.iter()
        .map(|knob| {
            let (lo, hi) = knob.bounds();
            let h = 1e-4 * (hi - lo);
            let x = knob.get(p);
            let (a, b) = ((x - h).max(lo), (x + h).min(hi));
            let (mut pa, mut pb) = (*p, *p);
            knob.set(&mut pa, a);
            knob.set(&mut pb, b);
            let (ra, rb) = (residuals(base, &pa)?, residuals(base, &pb)?);
            Ok(ra.iter().zip(&rb).map(|(x, y)| (y - x) / (b - a)).collect())
        })
        .collect()
}

/// The shipped presets, rebuilt from the Table 2 targets, the shape choice and the grip
/// scale (rounded to 6 decimals, as shipped): "A" and "B" are the Table 2 fits times
/// the same grip scale, "A-table2" and "B-table2" the fits exactly.
pub fn build_presets(grip_scale: f64) -> Vec<TyrePreset> {
    let reference_load_n = Vehicle::default().static_loads_n()[0];
    let shape = ShapeChoice::PASSENGER_CAR;
    let a = Table2Target {
        peak_slip_deg: 8.0,
        peak_mu: 0.9064,
        reference_load_n,
    };
    let b = Table2Target {
        peak_slip_deg: 12.0,
        peak_mu: 0.6564,
        reference_load_n,
    };
    let scale = (grip_scale * 1e6).round() / 1e6;
    let make =
        |name: &str, description: String, target: Table2Target, grip_scale: f64| TyrePreset {
            name: name.into(),
            description,
            target,
            shape,
            grip_scale,
            coefficients: fit_table2(&target, &shape).with_grip_scaled(grip_scale),
        };
    let calibrated = |which: &str| {
        format!(
            "{which}: the Table 2 fit with grip x{scale} ({:+.2} %), the grip scale of the joint calibration to the paper's no-road figures (calibrate.rs), the same for both tyres",
            (scale - 1.0) * 100.0
        )
    };
    vec![
        make(
            "A",
            calibrated("Tyre A, the reference vehicle's tyre"),
            a,
            scale,
        ),
        make(
            "A-table2",
            "Tyre A exactly as Table 2: peak coefficient 0.9064 at 8 deg".into(),
            a,
            1.0,
        ),
        make("B", calibrated("Tyre B, low adhesion"), b, scale),
        make(
            "B-table2",
            "Tyre B exactly as Table 2: peak coefficient 0.6564 at 12 deg".into(),
            b,
            1.0,
        ),
    ]
}

/// Renders presets as the text of data/tyres.toml.
pub fn presets_toml(presets: &[TyrePreset]) -> String {
    #[derive(serde::Serialize)]
    struct File<'a> {
        tyre: &'a [TyrePreset],
    }
    let body = toml::to_string(&File { tyre: presets }).unwrap_or_default();
    format!(
        "# Magic Formula tyre presets (rollsweep-model). GENERATED by `rollsweep calibrate --write`;\n\
         # do not edit by hand. Units: b1 N/kN^2, b2 N/kN, b3 N/rad, b4 kN, b5 1/kN, b0 and b6 -.\n\
         # See crates/model/src/tyre.rs (fit) and calibrate.rs (grip scale).\n\n{body}"
    )
}

/// Rounds to `digits` decimals (what the files ship, so re-deriving is bit-exact).
fn round(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (x * s).round() / s
}

impl CalibrationFile {
    /// The record of `c` with parameters rounded as shipped.
    pub fn from_calibration(c: &Calibration) -> Self {
        let p = c.params;
        Self {
            params: Params {
                grip_scale: round(p.grip_scale, 6),
                sis_multiplier: round(p.sis_multiplier, 6),
                fishhook_rate_dps: round(p.fishhook_rate_dps, 4),
                steering_ratio: round(p.steering_ratio, 6),
            },
            free: c.free.clone(),
            cost: round(c.cost, 4),
            amplitude_deg: round(c.amplitude_deg, 3),
            target: c
                .residuals
                .iter()
                .map(|r| TargetRecord {
                    figure: r.target.figure.into(),
                    source: r.target.source.into(),
                    value: r.target.value,
                    sigma: r.target.sigma,
                    predicted: round(r.predicted, 4),
                    relative_pct: round(r.relative_pct, 3),
                })
                .collect(),
        }
    }
}

/// The shipped tyre A grip scale.
pub fn shipped_grip_scale() -> f64 {
    tyre::presets()
        .iter()
        .find(|p| p.name == "A")
        .map_or(f64::NAN, |p| p.grip_scale)
}
