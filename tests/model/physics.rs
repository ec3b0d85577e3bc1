//! Physics checks of the coupled model against analytic results and limits.

use rollsweep_model::Surface;
use rollsweep_model::dynamics::{Model, ModelOptions, State};
use rollsweep_model::manoeuvre::{Manoeuvre, ManoeuvreKind};
use rollsweep_model::*;

fn reference() -> ResolvedCase {
    Case::default().resolve().expect("reference case resolves")
}

/// A J-turn with a small handwheel amplitude held to the end: a steady turn.
fn steady_turn(
    amplitude_deg: f64,
    speed_kmh: f64,
    vehicle: Vehicle,
    dt_s: f64,
) -> (ResolvedCase, Vec<Sample>) {
    let case = Case {
        vehicle,
        dt_s: Some(dt_s),
        speed_kmh,
        duration_s: 12.0,
        manoeuvre: Manoeuvre {
            amplitude_deg: Some(amplitude_deg),
            ..Manoeuvre::new(ManoeuvreKind::JTurn)
        },
        // The near-rigid tyres of the static-roll check are outside any road tyre's.
        allow_out_of_range: true,
        ..Case::default()
    };
    let r = case.resolve().expect("resolves");
    let mut trace = Vec::new();
    r.run_flat(&mut trace);
    (r, trace)
}

#[test]
fn no_input_no_motion_and_static_loads() {
    let r = reference();
    let mut trace = Vec::new();
    let case = Case {
        manoeuvre: Manoeuvre {
            amplitude_deg: Some(1e-300),
            ..Manoeuvre::fishhook()
        },
        ..Case::default()
    };
    let flat = case.resolve().unwrap();
    let model = flat.model;
    let idle = Steer {
        sign: 0.0,
        ..r.steer
    };
    let run = simulate(
        &model,
        &idle,
        |_| [0.0; 4],
        &Integration::default(),
        &mut trace,
    );
    assert_eq!(run.status, Status::Ok);
    let v = Vehicle::default();
    let w = v.total_mass_kg * v.gravity_mps2;
    let (front, rear) = (
        v.b_m * w / (2.0 * v.wheelbase_m()),
        v.a_m * w / (2.0 * v.wheelbase_m()),
    );
    for s in &trace {
        assert_eq!(
            s.state,
            State {
                x: s.state.x,
                ..State::default()
            },
            "only X advances"
        );
        assert_eq!(s.out.fz, [front, rear, front, rear]);
        assert!((s.out.fz.iter().sum::<f64>() - w).abs() < 1e-9);
        assert_eq!(s.rcf.rcf1n, 0.0);
    }
    let last = trace.last().unwrap();
    assert!((last.state.x - 15.0 * 10.0).abs() < 1e-9, "straight at vx");
}

#[test]
fn steady_turn_gives_the_static_roll_angle() {
    // Near-rigid tyres (kt = 1e9 N/m, ks/kt = 2e-5; the step resolves their 800 Hz
    // wheel hop): the formula phi = ms ay d / (K_roll - ms g d).
    let rigid = Vehicle {
        tyre_vertical_stiffness_n_per_m: PerCorner::all(1e9),
        ..Vehicle::default()
    };
    for (v, series, dt) in [(rigid, false, 1e-4), (Vehicle::default(), true, 1e-3)] {
        let (_, trace) = steady_turn(20.0, 54.0, v, dt);
        let s = trace.last().unwrap();
        assert!(
            s.state.phi_dot.abs() < 1e-6
                && (s.state.vy - trace[trace.len() - 100].state.vy).abs() < 1e-6,
            "steady"
        );
        let ms_d = v.sprung_mass_kg * v.roll_arm_m;
        let k_roll: f64 = if series {
            // Suspension and tyre springs in series at each corner.
            (0..4)
                .map(|i| {
                    let (ks, kt) = (
                        v.suspension_stiffness_n_per_m.0[i],
                        v.tyre_vertical_stiffness_n_per_m.0[i],
                    );
                    let y = v.corner_geometry(i)[2];
                    ks * kt / (ks + kt) * y * y
                })
                .sum()
        } else {
            v.roll_stiffness_nm_per_rad()
        };
        let want = ms_d * s.out.ay / (k_roll - ms_d * v.gravity_mps2);
        assert!(s.out.ay > 1.0, "a real turn: ay = {}", s.out.ay);
        assert!(
            (s.state.phi / want - 1.0).abs() < 1e-4,
            "phi {} vs {want} (series tyre: {series})",
            s.state.phi
        );
    }
}

#[test]
fn small_steer_matches_the_linear_bicycle_model() {
    let v = Vehicle::default();
    for speed_kmh in [36.0, 54.0, 90.0] {
        let (r, trace) = steady_turn(4.0, speed_kmh, v, 1e-3);
        let s = trace.last().unwrap();
        let vx = speed_kmh / 3.6;
        let l = v.wheelbase_m();
        let fzs = v.static_loads_n();
        let cf = 2.0 * r.model.tyre.cornering_stiffness_n_per_rad(fzs[0]);
        let cr = 2.0 * r.model.tyre.cornering_stiffness_n_per_rad(fzs[1]);
        // Understeer gradient [rad/(m/s^2)] from the axle loads and cornering stiffness.
        let k_us = v.total_mass_kg / l * (v.b_m / cf - v.a_m / cr);
        let delta = s.delta;
        let yaw_rate = vx * delta / (l + k_us * vx * vx);
        assert!(k_us > 0.0, "the sedan understeers");
        assert!(
            (s.state.r / yaw_rate - 1.0).abs() < 2e-3,
            "{speed_kmh} km/h: r {} vs {yaw_rate}",
            s.state.r
        );
        // Steady state: ay = vx r.
        assert!((s.out.ay / (vx * s.state.r) - 1.0).abs() < 1e-6);
    }
}

#[test]
fn undamped_free_vibration_conserves_energy() {
    let v = Vehicle {
        suspension_damping_ns_per_m: PerCorner::all(0.0),
        ..Vehicle::default()
    };
    let tyre = tyre::preset("A").unwrap().coefficients;
    let model = Model::new(v, tyre, ModelOptions::default(), 15.0).unwrap();
    let energy = |x: &State| {
        let mut e = 0.5 * v.sprung_mass_kg * x.z_dot.powi(2)
            + 0.5 * v.pitch_inertia_kgm2 * x.theta_dot.powi(2)
            + 0.5 * v.roll_inertia_kgm2 * x.phi_dot.powi(2)
            - 0.5 * v.sprung_mass_kg * v.gravity_mps2 * v.roll_arm_m * x.phi.powi(2);
        for i in 0..4 {
            let h = v.corner_geometry(i);
            let zs = h[0] * x.z + h[1] * x.theta + h[2] * x.phi;
            e += 0.5 * v.unsprung_mass_kg.0[i] * x.zu_dot[i].powi(2)
                + 0.5 * v.suspension_stiffness_n_per_m.0[i] * (x.zu[i] - zs).powi(2)
                + 0.5 * v.tyre_vertical_stiffness_n_per_m.0[i] * x.zu[i].powi(2);
        }
        e
    };
    let mut x = State {
        z: 0.02,
        phi: 0.03,
        theta: -0.01,
        zu: [0.004, -0.002, 0.0, 0.003],
        ..State::default()
    };
    let e0 = energy(&x);
    let h = 1e-3;
    let (no_steer, no_road) = (|_: f64| 0.0, |_: f64| [0.0; 4]);
    // 60 s: ~80 roll periods and ~700 wheel-hop periods.
    for k in 0..60_000 {
        let (k1, _) = model.derivative(&x, 0.0, &[0.0; 4]);
        x = model.rk4_step(k as f64 * h, &x, &k1, h, &no_steer, &no_road);
        if k % 1000 == 0 {
            assert!(
                (energy(&x) / e0 - 1.0).abs() < 1e-4,
                "t = {} s: {} vs {e0}",
                k as f64 * h,
                energy(&x)
            );
        }
    }
    assert!(x.z.abs() > 1e-4, "still oscillating");
    // With damping the same start decays.
    let damped = Model::new(Vehicle::default(), tyre, ModelOptions::default(), 15.0).unwrap();
    let mut y = State {
        z: 0.02,
        phi: 0.03,
        ..State::default()
    };
    for k in 0..10_000 {
        let (k1, _) = damped.derivative(&y, 0.0, &[0.0; 4]);
        y = damped.rk4_step(k as f64 * h, &y, &k1, h, &no_steer, &no_road);
    }
    assert!(energy(&y) < 1e-6 * e0);
}

#[test]
fn default_step_is_converged_on_the_reference_case() {
    let base = reference();
    let fine = Case {
        dt_s: Some(Integration::default().dt_s / 10.0),
        ..Case::default()
    }
    .resolve()
    .unwrap();
    let (a, b) = (
        base.run_flat(&mut ()).summary,
        fine.run_flat(&mut ()).summary,
    );
    let rel = |x: f64, y: f64| (x / y - 1.0).abs();
    assert!(
        rel(a.peak_rcf1n, b.peak_rcf1n) < 1e-3,
        "{} vs {}",
        a.peak_rcf1n,
        b.peak_rcf1n
    );
    assert!(rel(a.peak_rcf3, b.peak_rcf3) < 1e-3);
    for i in 0..4 {
        assert!(
            rel(a.min_fz_n[i], b.min_fz_n[i]) < 1e-3 && rel(a.max_fy_n[i], b.max_fy_n[i]) < 1e-3
        );
    }
}

#[test]
fn runs_are_bit_identical() {
    let r = reference();
    let (mut t1, mut t2) = (Vec::new(), Vec::new());
    let (a, b) = (r.run_flat(&mut t1), r.run_flat(&mut t2));
    assert_eq!(a, b);
    assert_eq!(t1, t2);
}

/// Every field of a Summary as bits (`None` as a marker no f64 has; destructured
/// without `..`, so a new field fails to compile until it is compared too).
fn summary_bits(s: &Summary) -> Vec<u64> {
    let Summary {
        peak_rcf1n,
        t_peak_rcf1n_s,
        min_rcf1_mps2,
        peak_rcf2,
        peak_rcf3,
        t_peak_rcf3_s,
        max_abs_alpha_front_deg,
        max_abs_alpha_rear_deg,
        max_abs_roll_deg,
        max_abs_roll_rate_dps,
        max_abs_ay_mps2,
        min_fz_n,
        max_fz_n,
        min_fy_n,
        max_fy_n,
        t_lift_off_s,
        two_wheel_lift,
        t_two_wheel_lift_s,
        final_heading_deg,
        final_x_m,
        final_y_m,
        validity,
        peak2_rcf1n,
        t_peak2_rcf1n_s,
    } = s;
    let opt = |t: &Option<f64>| t.map_or(u64::MAX, f64::to_bits);
    let mut v: Vec<u64> = [
        peak_rcf1n,
        t_peak_rcf1n_s,
        min_rcf1_mps2,
        peak_rcf2,
        peak_rcf3,
        t_peak_rcf3_s,
        max_abs_alpha_front_deg,
        max_abs_alpha_rear_deg,
        max_abs_roll_deg,
        max_abs_roll_rate_dps,
        max_abs_ay_mps2,
        final_heading_deg,
        final_x_m,
        final_y_m,
    ]
    .iter()
    .map(|f| f.to_bits())
    .collect();
    for a in [min_fz_n, max_fz_n, min_fy_n, max_fy_n] {
        v.extend(a.iter().map(|f| f.to_bits()));
    }
    v.extend(t_lift_off_s.iter().map(opt));
    v.extend([u64::from(*two_wheel_lift), opt(t_two_wheel_lift_s)]);
    v.extend([opt(peak2_rcf1n), opt(t_peak2_rcf1n_s)]);
    v.extend(validity.map_or([u64::MAX; 3], |x| {
        [x.assumption as u64, x.t_s.to_bits(), x.value.to_bits()]
    }));
    v
}

/// Every field of a recorded sample as bits (destructured without `..`, as above).
fn sample_bits(s: &Sample) -> Vec<u64> {
    let Sample {
        t,
        handwheel,
        delta,
        zg,
        state,
        out,
        rcf,
    } = s;
    let Outputs {
        ay,
        alpha_front,
        alpha_rear,
        fz,
        fy,
        phi_ddot,
    } = out;
    let Rcf {
        rcf1,
        rcf1n,
        rcf2,
        rcf3,
    } = rcf;
    let mut v: Vec<u64> = [t, handwheel, delta, ay, alpha_front, alpha_rear, phi_ddot]
        .iter()
        .chain([rcf1, rcf1n, rcf2, rcf3].iter())
        .map(|f| f.to_bits())
        .collect();
    v.extend(zg.iter().chain(fz).chain(fy).map(|f| f.to_bits()));
    v.extend(state.to_array().iter().map(|f| f.to_bits()));
    v
}

/// A road as the run loops take it: heights `[zg1..zg4]` \[m\] at time t \[s\].
type RoadFn<'a> = dyn Fn(f64) -> [f64; 4] + 'a;

/// How a run ended, with its time as bits.
fn status_bits(s: &Status) -> (u8, u64, String) {
    match s {
        Status::Ok => (0, 0, String::new()),
        Status::StoppedAtLiftOff { t_s } => (1, t_s.to_bits(), String::new()),
        Status::Diverged { t_s, reason } => (2, t_s.to_bits(), reason.clone()),
    }
}

/// The reference case with every model option off its default (unilateral contact, full
/// roll equation, atan slip) at 80 km/h: the other half of the bit-identity tests.
fn other_options_case() -> Case {
    Case {
        contact: Contact::Unilateral,
        roll_equation: RollEquation::Full,
        slip_angle: SlipAngle::Atan,
        speed_kmh: 80.0,
        ..Case::default()
    }
}

/// The AVX2 copy of the run loop (the one `simulate` takes on CPUs that have AVX2) and
/// the baseline copy (`simulate_portable`), each called explicitly, give the same bits:
/// every field of the Summary, the status and every field of every recorded sample,
/// compared with `f64::to_bits`. For each of the three stepping loops, with the default
/// model options and with the unilateral contact, full roll equation and atan slip:
/// plain RK4 (flat road, and a smooth sinusoidal road), Adams-Bashforth 4 (the
/// rough-road settings on an ISO class C, coh3 road) and RK4 on the quarter-step grid
/// with the road response (the same road, `scheme = "rk4"`). No fused multiply-add, no
/// reassociation, no libm in the tyre. Skipped, with a message, on a CPU without AVX2.
#[test]
fn every_instruction_set_gives_the_same_bits() {
    use rollsweep_model::simulate::{SteppingLoop, simulate_avx2_if_supported, stepping_loop};
    use rollsweep_road::{CoherenceSpec, IsoClass, IsoSpec, Road, RoadSpec};

    // A sum of incommensurate sinusoids, different per wheel, 2-4 cm: rough enough to
    // exercise lift-off, contact switching and large slips.
    let sines = |t: f64| -> [f64; 4] {
        std::array::from_fn(|i| {
            let k = i as f64;
            0.02 * (7.3 * t + k).sin()
                + 0.01 * (41.0 * t + 2.0 * k).sin()
                + 0.005 * (97.0 * t).cos()
        })
    };
    let full = other_options_case();
    let mut compared = 0;
    for case in [Case::default(), full] {
        let options = (case.contact, case.roll_equation, case.slip_angle);
        // Class C coh3 at the case's speed, as tests/model/convergence.rs builds it.
        let spec = RoadSpec::Iso(IsoSpec {
            class: IsoClass::C,
            coherence: CoherenceSpec::Coh3,
            ..IsoSpec::default()
        });
        let iso = Road::generate(&spec, case.speed_kmh / 3.6, 2.642, 10.0, 1).unwrap();
        let smooth = case.resolve().unwrap();
        let rough = case.resolve_on(Surface::CLASS_C).unwrap();
        let quarter = Integration {
            scheme: Scheme::Rk4,
            ..rough.integration
        };
        let runs: [(&str, &ResolvedCase, Integration, &RoadFn<'_>); 4] = [
            ("plain RK4, flat", &smooth, smooth.integration, &|_| {
                [0.0; 4]
            }),
            ("plain RK4, sines", &smooth, smooth.integration, &sines),
            ("Adams 4, ISO C", &rough, rough.integration, &|t| {
                iso.heights(t)
            }),
            ("quarter RK4, ISO C", &rough, quarter, &|t| iso.heights(t)),
        ];
        let loops = runs.map(|(_, _, i, _)| stepping_loop(&i));
        use SteppingLoop::*;
        assert_eq!(
            loops,
            [Rk4Plain, Rk4Plain, Adams4, Rk4Quarter],
            "{options:?}"
        );
        assert!(quarter.road_response && quarter.peak_samples == 4);
        for (name, case, integration, road) in runs {
            let (mut fast, mut portable) = (Vec::new(), Vec::new());
            let Some(a) =
                simulate_avx2_if_supported(&case.model, &case.steer, road, &integration, &mut fast)
            else {
                eprintln!("SKIPPED every_instruction_set_gives_the_same_bits: no AVX2 on this CPU");
                return;
            };
            let b = simulate_portable(&case.model, &case.steer, road, &integration, &mut portable);
            let what = format!("{name}, {options:?}");
            assert_eq!(status_bits(&a.status), status_bits(&b.status), "{what}");
            assert_eq!(summary_bits(&a.summary), summary_bits(&b.summary), "{what}");
            assert_eq!(fast.len(), portable.len(), "{what}");
            assert!(fast.len() > 100, "{what}: {} samples", fast.len());
            for (x, y) in fast.iter().zip(&portable) {
                assert_eq!(sample_bits(x), sample_bits(y), "{what} at t = {}", x.t);
            }
            compared += 1;
        }
    }
    assert_eq!(compared, 8);
}

#[test]
fn right_fishhook_mirrors_the_left_one() {
    let left = reference();
    let mut case = Case::default();
    case.manoeuvre.direction = Direction::Right;
    let right = case.resolve().unwrap();
    let (mut tl, mut tr) = (Vec::new(), Vec::new());
    let (a, b) = (left.run_flat(&mut tl), right.run_flat(&mut tr));
    assert!((a.summary.peak_rcf1n - b.summary.peak_rcf1n).abs() < 1e-12);
    // Mirror image up to rounding (sums run in a different order on each side).
    let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * scale;
    for (l, r) in tl.iter().zip(&tr) {
        assert!(close(l.state.phi, -r.state.phi, 1.0));
        assert!(close(l.out.fz[0], r.out.fz[2], 1e4) && close(l.out.fz[1], r.out.fz[3], 1e4));
        assert!(close(l.out.fy[3], -r.out.fy[1], 1e4));
    }
}

#[test]
fn left_fishhook_loads_the_right_tyres_first() {
    let mut trace = Vec::new();
    reference().run_flat(&mut trace);
    // During the first (left) steer the body rolls to the right (phi > 0 lifts the left)
    // and tyres 3, 4 carry more load.
    let s = trace.iter().find(|s| s.t >= 1.35).unwrap();
    assert!(
        s.out.ay > 0.0
            && s.state.phi > 0.0
            && s.out.fz[2] > s.out.fz[0]
            && s.out.fz[3] > s.out.fz[1]
    );
    // After the counter-steer it is the other way round.
    let s = trace.iter().find(|s| s.t >= 3.0).unwrap();
    assert!(s.out.ay < 0.0 && s.state.phi < 0.0 && s.out.fz[0] > s.out.fz[2]);
}

#[test]
fn rcf_definitions() {
    let mut trace = Vec::new();
    reference().run_flat(&mut trace);
    let v = Vehicle::default();
    let r0 = v.gravity_mps2 * (v.track_front_m + v.track_rear_m) / 4.0;
    for s in trace.iter().step_by(97) {
        let rcf1 = r0
            - s.state.phi.abs() * v.roll_arm_m * v.gravity_mps2
            - s.out.ay.abs() * (v.cg_height_m + s.state.z)
            - s.out.phi_ddot.abs() * v.roll_inertia_kgm2 / v.sprung_mass_kg;
        assert!((s.rcf.rcf1 - rcf1).abs() < 1e-12);
        // RCF1n = x / (2 - x) with x = 1 - RCF1/r0: 0 at rest, 1 at RCF1 = 0.
        let x = 1.0 - rcf1 / r0;
        assert!((s.rcf.rcf1n - x / (2.0 - x)).abs() < 1e-12);
        let f = s.out.fz;
        assert!(
            (s.rcf.rcf3 - ((f[0] + f[1] - f[2] - f[3]) / f.iter().sum::<f64>()).abs()).abs()
                < 1e-12
        );
    }
}

#[test]
fn lift_off_is_recorded_and_can_stop_the_run() {
    // This model transfers load only through the suspension (roll moment ms ay d, no
    // roll centre), so the sedan keeps its wheels down; a vehicle with a long roll arm
    // (an SUV-like d = 0.7 m) lifts both inner wheels.
    let tall = Vehicle {
        roll_arm_m: 0.7,
        cg_height_m: 0.75,
        ..Vehicle::default()
    };
    let case = Case {
        vehicle: tall,
        speed_kmh: 72.0,
        ..Case::default()
    };
    let run = case.resolve().unwrap().run_flat(&mut ());
    let s = &run.summary;
    assert!(s.two_wheel_lift, "{s:?}");
    let t = s.t_two_wheel_lift_s.unwrap();
    // One side's two tyres lifted, the later of them at t.
    let side_lift = |a: usize, b: usize| match (s.t_lift_off_s[a], s.t_lift_off_s[b]) {
        (Some(x), Some(y)) => Some(x.max(y)),
        _ => None,
    };
    assert!(
        side_lift(0, 1) == Some(t) || side_lift(2, 3) == Some(t),
        "{:?} at {t}",
        s.t_lift_off_s
    );
    let stop = Case {
        stop_at_two_wheel_lift: true,
        ..case.clone()
    }
    .resolve()
    .unwrap()
    .run_flat(&mut ());
    assert_eq!(stop.status, Status::StoppedAtLiftOff { t_s: t });
    // Linear and unilateral contact agree until the first wheel lifts, then differ.
    let uni = Case {
        contact: Contact::Unilateral,
        ..case.clone()
    }
    .resolve()
    .unwrap();
    let (mut tl, mut tu) = (Vec::new(), Vec::new());
    case.resolve().unwrap().run_flat(&mut tl);
    uni.run_flat(&mut tu);
    let first = s
        .t_lift_off_s
        .iter()
        .flatten()
        .fold(f64::INFINITY, |a, &b| a.min(b));
    // (RK4's inner stages of the step that ends at `first` may already see Fz < 0.)
    let dt = case.step_on(Surface::Smooth);
    let before = tl.iter().zip(&tu).take_while(|(a, _)| a.t + dt < first);
    for (a, b) in before {
        assert_eq!(a.state, b.state);
    }
    assert_ne!(tl.last().unwrap().state, tu.last().unwrap().state);
}

#[test]
fn diverged_runs_are_reported_not_panicked() {
    // Roll stiffness below ms g d: the body falls over, past the model's range.
    let soft = Vehicle {
        suspension_stiffness_n_per_m: PerCorner::all(1000.0),
        ..Vehicle::default()
    };
    let run = Case {
        vehicle: soft,
        ..Case::default()
    }
    .resolve()
    .unwrap()
    .run_flat(&mut ());
    match run.status {
        Status::Diverged { t_s, reason } => {
            assert!(t_s > 1.0 && reason.contains("roll angle"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    // A non-finite input is caught at once.
    let r = reference();
    let run = r.run_on(|t| if t > 3.0 { [f64::NAN; 4] } else { [0.0; 4] }, &mut ());
    match run.status {
        Status::Diverged { t_s, reason } => {
            // Caught within the step after t = 3 s, whatever the default step.
            let dt = Integration::default().dt_s;
            assert!((3.0..=3.0 + dt * (1.0 + 1e-9)).contains(&t_s) && reason.contains("non-finite"))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_run_starts_at_rest_on_the_road_under_it() {
    // A road that stands still at uneven heights: the car starts in equilibrium on it
    // and never moves vertically, whatever the offsets.
    let r = reference();
    let idle = Steer {
        sign: 0.0,
        ..r.steer
    };
    let zg = [0.04, 0.01, -0.02, 0.015];
    let mut trace = Vec::new();
    simulate(&r.model, &idle, |_| zg, &Integration::default(), &mut trace);
    let first = trace[0].state;
    let static_loads = r.model.static_loads_n();
    for s in &trace {
        assert!(
            (s.state.phi - first.phi).abs() < 1e-12 && (s.state.zu[0] - first.zu[0]).abs() < 1e-12
        );
        let w: f64 = s.out.fz.iter().sum();
        assert!((w - static_loads.iter().sum::<f64>()).abs() < 1e-6);
    }
    assert!(first.phi != 0.0, "uneven road: the car stands rolled");
}

/// The natural scales line up with the peaks: a tyre's static load for its forces, RCF1's
/// rest value for min RCF1, 0 (purely relative) elsewhere.
#[test]
fn peak_scales_line_up_with_the_peaks() {
    let v = Vehicle::default();
    let run = reference().run_flat(&mut ());
    let (peaks, scales) = (run.summary.peaks(), Summary::peak_scales(&v));
    assert_eq!(peaks.len(), scales.len());
    let fzs = v.static_loads_n();
    for ((name, _), scale) in peaks.iter().zip(&scales) {
        let want = match name.as_str() {
            "min_rcf1_mps2" => v.rcf1_reference(),
            n if n.starts_with("min_f") || n.starts_with("max_f") => {
                fzs[n[n.len() - 3..n.len() - 2].parse::<usize>().unwrap() - 1]
            }
            _ => 0.0,
        };
        assert_eq!(*scale, want, "{name}");
    }
    // A 1 N difference in a 500 N load minimum counts 1 N / Fzs, not 1 / 500.
    let mut other = run.summary.clone();
    other.min_fz_n[0] += 1.0;
    let (w, which) = other.worst_scaled_difference(&run.summary, &v);
    assert_eq!(which, "min_fz1_n");
    assert!(
        (w - 1.0 / fzs[0].max(run.summary.min_fz_n[0].abs())).abs() < 1e-12,
        "{w}"
    );
}

/// `vehicle.cg_height_m` enters only the criteria (docs/model.md section 5): the
/// equations of motion use the roll arm d, not h. So a taller CG leaves every state,
/// tyre load (RCF3) and the SIS amplitude bit-identical, scales RCF2 = |4 h ay / ((m+n)
/// g)| by exactly h'/h, and lowers RCF1 (raises RCF1n). What `rollsweep plan` notes
/// (rollsweep_study::uncertain::CRITERIA_ONLY).
#[test]
fn cg_height_enters_only_the_criteria() {
    let run = |h: f64| {
        let mut case = Case::default();
        case.vehicle.cg_height_m = h;
        let r = case.resolve().unwrap();
        (r.amplitude_deg, r.run_on(|_| [0.0; 4], &mut ()).summary)
    };
    let (a0, s0) = run(0.506);
    let (a1, s1) = run(0.6);
    assert_eq!(a0.to_bits(), a1.to_bits(), "SIS amplitude");
    assert_eq!(s0.peak_rcf3.to_bits(), s1.peak_rcf3.to_bits());
    assert_eq!(s0.max_abs_roll_deg.to_bits(), s1.max_abs_roll_deg.to_bits());
    assert_eq!(s0.max_abs_ay_mps2.to_bits(), s1.max_abs_ay_mps2.to_bits());
    assert_eq!(s0.min_fz_n, s1.min_fz_n);
    assert_eq!(s0.max_fz_n, s1.max_fz_n);
    assert_eq!(s0.final_y_m.to_bits(), s1.final_y_m.to_bits());
    // RCF2 is linear in h at the same ay peak: the ratio to rounding (1e-12).
    assert!((s1.peak_rcf2 / s0.peak_rcf2 - 0.6 / 0.506).abs() < 1e-12);
    assert!(
        s1.peak_rcf1n > s0.peak_rcf1n + 0.01,
        "{} {}",
        s0.peak_rcf1n,
        s1.peak_rcf1n
    );
}

/// A run's bits do not depend on its batch: each job of a cell run alone
/// (`simulate_portable`), in a batch of strangers at every lane kernel the CPU has
/// (portable 4 and 8 lanes, AVX2 x 4, AVX-512 x 8), and alone in a batch of one, gives
/// the same status and Summary, compared with `f64::to_bits`. All three stepping loops:
/// plain RK4 on smooth roads (flat to 6 cm sines with per-job phases), Adams-Bashforth 4
/// on the quarter-step grid with the road response (the rough-road settings, on 12 ISO
/// class C coh3 roads, so batches are ragged) and RK4 on the quarter-step grid (the same
/// roads, `scheme = "rk4"`: dense samples, breakpoint knots). In each set some runs stop
/// at two-wheel lift where others run on, and one road turns non-finite at 1.5 s so
/// that run diverges mid-batch. With the default options and with unilateral contact,
/// full roll and atan slip; with and without the stop at lift-off.
#[test]
fn a_run_has_the_same_bits_alone_and_in_any_batch_of_lanes() {
    use rollsweep_model::simulate::{LaneKernel, SteppingLoop, simulate_lanes_with, stepping_loop};
    use rollsweep_road::{CoherenceSpec, IsoClass, IsoSpec, Road, RoadSpec};

    type BoxedRoad<'a> = Box<dyn Fn(f64) -> [f64; 4] + 'a>;
    // Job 5 of each set turns NaN at 1.5 s, before any lift-off, so it diverges in
    // every configuration.
    let nan_after =
        |j: usize, z: [f64; 4], t: f64| if j == 5 && t > 1.5 { [f64::NAN; 4] } else { z };
    // Smooth road of job `j`: sines scaled by `j`, with a per-job phase.
    let sines = |j: usize| -> BoxedRoad<'static> {
        Box::new(move |t: f64| {
            let (a, p) = (0.01 * (j % 7) as f64, 0.37 * j as f64);
            nan_after(
                j,
                std::array::from_fn(|i| {
                    let k = i as f64 + p;
                    a * (7.3 * t + k).sin() + 0.5 * a * (41.0 * t + 2.0 * k).sin()
                }),
                t,
            )
        })
    };
    let kernels = [
        LaneKernel::Portable(4),
        LaneKernel::Portable(8),
        LaneKernel::Avx2,
        LaneKernel::Avx512,
    ];
    let spec = RoadSpec::Iso(IsoSpec {
        class: IsoClass::C,
        coherence: CoherenceSpec::Coh3,
        ..IsoSpec::default()
    });
    let full = other_options_case();
    let (mut compared, mut stopped, mut diverged, mut skipped) = (0, 0, 0, Vec::new());
    for case in [Case::default(), full] {
        let smooth = case.resolve().unwrap();
        let rough = case.resolve_on(Surface::CLASS_C).unwrap();
        let isos: Vec<Road> = (1..13)
            .map(|seed| Road::generate(&spec, case.speed_kmh / 3.6, 2.642, 4.0, seed).unwrap())
            .collect();
        let iso_road = |j: usize| -> BoxedRoad<'_> {
            let road = &isos[j];
            Box::new(move |t: f64| nan_after(j, road.heights(t), t))
        };
        let rough_4s = Integration {
            duration_s: 4.0,
            ..rough.integration
        };
        let quarter = Integration {
            scheme: Scheme::Rk4,
            ..rough_4s
        };
        let sets: [(&_, Integration, Vec<BoxedRoad<'_>>); 3] = [
            (&smooth, smooth.integration, (0..13).map(sines).collect()),
            (&rough, rough_4s, (0..12).map(iso_road).collect()),
            (&rough, quarter, (0..12).map(iso_road).collect()),
        ];
        let loops = sets.each_ref().map(|(_, i, _)| stepping_loop(i));
        assert_eq!(
            loops,
            [
                SteppingLoop::Rk4Plain,
                SteppingLoop::Adams4,
                SteppingLoop::Rk4Quarter
            ]
        );
        for (resolved, integration, roads) in &sets {
            for stop in [false, true] {
                let integration = Integration {
                    stop_at_two_wheel_lift: stop,
                    ..*integration
                };
                let (m, s) = (&resolved.model, &resolved.steer);
                let alone: Vec<Run> = roads
                    .iter()
                    .map(|r| simulate_portable(m, s, r, &integration, &mut ()))
                    .collect();
                stopped += alone
                    .iter()
                    .filter(|r| matches!(r.status, Status::StoppedAtLiftOff { .. }))
                    .count();
                diverged += alone
                    .iter()
                    .filter(|r| matches!(r.status, Status::Diverged { .. }))
                    .count();
                for kernel in kernels {
                    let Some(batched) = simulate_lanes_with(kernel, m, s, roads, &integration)
                    else {
                        skipped.push(kernel);
                        continue;
                    };
                    let singles: Vec<Run> = roads
                        .iter()
                        .flat_map(|r| {
                            simulate_lanes_with(kernel, m, s, std::slice::from_ref(r), &integration)
                                .unwrap()
                        })
                        .collect();
                    assert_eq!(batched.len(), roads.len());
                    for (j, ((a, b), c)) in alone.iter().zip(&batched).zip(&singles).enumerate() {
                        let what = format!(
                            "job {j}, {kernel:?}, {:?}, stop {stop}, {:?}",
                            stepping_loop(&integration),
                            case.contact
                        );
                        assert_eq!(status_bits(&a.status), status_bits(&b.status), "{what}");
                        assert_eq!(summary_bits(&a.summary), summary_bits(&b.summary), "{what}");
                        assert_eq!(status_bits(&a.status), status_bits(&c.status), "{what}");
                        assert_eq!(summary_bits(&a.summary), summary_bits(&c.summary), "{what}");
                        compared += 1;
                    }
                }
            }
        }
    }
    assert!(
        stopped >= 6 && diverged >= 12,
        "{stopped} stopped, {diverged} diverged"
    );
    if !skipped.is_empty() {
        eprintln!("lanes: kernels not on this CPU, not compared: {skipped:?}");
    }
    assert!(compared >= 3 * 2 * 2 * 2 * 12, "{compared}");
}
