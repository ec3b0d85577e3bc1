//! Step convergence of the reference fishhook: every Summary peak at the default step is
//! within 0.1 % of a run at a ten times smaller step, on the same road.
//!
//! Flat and periodic roads meet it with plain RK4 at 10 ms and one peak sample per step.
//! An ISO road (class C, coh3, paper mode, the default 0.2 m tyre envelope) has content
//! up to ~75 Hz at 54 km/h: there plain RK4 at 10 ms misses tyre-load minima by up to
//! 12-30 % (sampling at the steps, and the wheel-hop forcing integrated at 5 ms; tested
//! below). The rough-road settings (`Integration::for_rough_road`, the default for ISO
//! roads in studies) integrate the deviation from the wheels' exact road response with
//! Adams-Bashforth 4 at a quarter step, every quarter step a refined peak sample, at the
//! rough-road default step (`rough_road_step_s`: 12.5 ms up to 54 km/h and class C,
//! shorter faster or rougher).
//! Every peak is then within 0.1 % of the ten times finer run measured on its natural
//! scale (`Summary::worst_scaled_difference`: a tyre's static load for its forces,
//! RCF1's rest value for min RCF1, the value itself otherwise), at 36-120 km/h. Relative
//! to the value itself the few peaks near zero (a 750 N tyre-load minimum, a 0.07 m/s^2
//! RCF1) are 0.3-0.8 % off (printed).

use rollsweep_model::{
    Case, Integration, ManoeuvreKind, ResolvedCase, Sample, Scheme, Summary, Surface,
};

const TOL: f64 = 1e-3;
use rollsweep_road::{CoherenceSpec, IsoClass, IsoSpec, PeriodicSpec, Road, RoadSpec};

/// Worst relative difference over all peaks, and its name.
fn worst(a: &Summary, b: &Summary) -> (f64, String) {
    a.worst_relative_difference(b)
}

fn case_at(dt_s: f64) -> ResolvedCase {
    Case {
        dt_s: Some(dt_s),
        ..Case::default()
    }
    .resolve()
    .unwrap()
}

/// Class C, coh3, paper mode, the default tyre envelope.
fn iso_spec() -> IsoSpec {
    IsoSpec {
        class: IsoClass::C,
        coherence: CoherenceSpec::Coh3,
        ..IsoSpec::default()
    }
}

fn iso_road(seed: u64) -> Road {
    class_road(IsoClass::C, seed)
}

/// Road `seed` of `class` at 54 km/h, otherwise as [`iso_spec`].
fn class_road(class: IsoClass, seed: u64) -> Road {
    let spec = RoadSpec::Iso(IsoSpec {
        class,
        ..iso_spec()
    });
    Road::generate(&spec, 15.0, 2.642, 10.0, seed).unwrap()
}

fn periodic_road() -> Road {
    let spec = RoadSpec::Periodic(PeriodicSpec {
        amplitude_m: 0.02,
        wavelength_m: Some(13.0),
        frequency_hz: None,
        phase_deg: 90.0,
        road_phase_deg: 0.0,
        rear: Default::default(),
    });
    Road::generate(&spec, 15.0, 2.642, 10.0, 0).unwrap()
}

fn run(case: &ResolvedCase, road: &Road) -> Summary {
    case.run_on(|t| road.heights(t), &mut ()).summary
}

/// The reference case at `speed_kmh` with the rough-road settings, at step `dt_s` or
/// (`None`) the rough-road default.
fn rough_case(speed_kmh: f64, dt_s: Option<f64>) -> Case {
    Case {
        dt_s,
        speed_kmh,
        ..Case::default()
    }
}

/// [`rough_case`] at 54 km/h, resolved.
fn rough_case_at(dt_s: Option<f64>) -> ResolvedCase {
    rough_case(54.0, dt_s).resolve_on(Surface::CLASS_C).unwrap()
}

/// The rough-road default step and its tenth, resolved, at `speed_kmh`.
fn rough_pair(speed_kmh: f64) -> (ResolvedCase, ResolvedCase) {
    let coarse = rough_case(speed_kmh, None)
        .resolve_on(Surface::CLASS_C)
        .unwrap();
    let dt = coarse.integration.dt_s;
    let fine = rough_case(speed_kmh, Some(dt / 10.0))
        .resolve_on(Surface::CLASS_C)
        .unwrap();
    assert_eq!(coarse.integration.scheme, Scheme::Adams4);
    (coarse, fine)
}

/// Class C coh3 road `seed` at `speed_kmh`.
fn iso_road_at(speed_kmh: f64, seed: u64) -> Road {
    Road::generate(
        &RoadSpec::Iso(iso_spec()),
        speed_kmh / 3.6,
        2.642,
        10.0,
        seed,
    )
    .unwrap()
}

/// Survey of the error against the step (release: `cargo test --release -p
/// rollsweep-model --test convergence -- --ignored --nocapture`).
#[test]
#[ignore]
fn survey() {
    let roads: Vec<(String, Road)> = vec![
        ("flat".into(), Road::flat()),
        ("iso1".into(), iso_road(1)),
        ("iso2".into(), iso_road(2)),
        ("iso3".into(), iso_road(3)),
        ("periodic".into(), periodic_road()),
    ];
    let dts: Vec<f64> = std::env::var("DTS")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![1e-3, 2e-3, 4e-3, 5e-3]);
    for (name, road) in &roads {
        for &dt in &dts {
            let (a, b) = (run(&case_at(dt), road), run(&case_at(dt / 10.0), road));
            let (w, which) = worst(&a, &b);
            println!(
                "{name:9} dt {dt:.4}: worst {w:.2e} ({which}); rcf1n {:.6} vs {:.6}",
                a.peak_rcf1n, b.peak_rcf1n
            );
        }
    }
}

/// The Summary's peak signals of one sample in [`Summary::peaks`]'s order, each as a
/// maximum (a minimum negated; angles in degrees), and the signs that turn the maxima
/// back into the peaks.
fn peak_signals(s: &Sample) -> (Vec<f64>, Vec<f64>) {
    let (x, o, r) = (&s.state, &s.out, &s.rcf);
    let mut v = vec![
        r.rcf1n,
        -r.rcf1,
        r.rcf2,
        r.rcf3,
        o.alpha_front.abs().to_degrees(),
        o.alpha_rear.abs().to_degrees(),
        x.phi.abs().to_degrees(),
        x.phi_dot.abs().to_degrees(),
        o.ay.abs(),
    ];
    let mut sign = vec![1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    for i in 0..4 {
        v.extend([-o.fz[i], o.fz[i], -o.fy[i], o.fy[i]]);
        sign.extend([-1.0, 1.0, -1.0, 1.0]);
    }
    (v, sign)
}

/// The largest of the cubic Hermite through `(0, y0)`, `(1, y1)` with slopes `d0`, `d1`
/// (per unit of the interval) on `[0, 1]`, where it has an interior maximum.
fn hermite_max(y0: f64, y1: f64, d0: f64, d1: f64) -> Option<f64> {
    if !(d0 > 0.0 && d1 < 0.0) {
        return None;
    }
    let dy = y1 - y0;
    let (c2, c3) = (3.0 * dy - 2.0 * d0 - d1, d0 + d1 - 2.0 * dy);
    let p = |s: f64| y0 + s * (d0 + s * (c2 + s * c3));
    // p'(s) = d0 + 2 c2 s + 3 c3 s^2 changes sign on (0, 1): bisect it.
    let dp = |s: f64| d0 + s * (2.0 * c2 + 3.0 * c3 * s);
    let (mut a, mut b) = (0.0, 1.0);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if dp(m) > 0.0 { a = m } else { b = m }
    }
    Some(p(0.5 * (a + b)))
}

/// Survey: on an ISO road the peaks' error is set by the spacing of the peak samples,
/// not by the integration step; and samples that carry their exact slopes would find
/// the peaks about three times better than the parabola through three values. Prints
/// (release: `cargo test --release -p rollsweep-model --test convergence --
/// --ignored sampling_survey --nocapture`):
///
/// 1. the loops (RK4 with dense samples, and the Adams default) at steps h with
///    `peak_samples` p, i.e. a sample every h/p, against a run at 0.3125 ms;
/// 2. offline, from that run's trace: samples every d, their peaks refined by the
///    parabola through three values (what the RK4 loops do; the Adams loop evaluates
///    the model at the vertex instead) or by the cubic Hermite through
///    two values and their slopes (slopes from the trace by fourth-order differences).
#[test]
#[ignore]
fn sampling_survey() {
    let fine = 0.3125e-3;
    let reference = rough_case_at(Some(fine));
    let vehicle = reference.model.vehicle;
    let scales = Summary::peak_scales(&vehicle);
    for seed in 1..=3 {
        let road = iso_road(seed);
        let mut trace: Vec<Sample> = Vec::new();
        let truth = reference.run_on(|t| road.heights(t), &mut trace).summary;
        for (scheme, h, p) in [
            (Scheme::Adams4, 12.5e-3, 4),
            (Scheme::Rk4, 3.125e-3, 1),
            (Scheme::Rk4, 6.25e-3, 2),
            (Scheme::Rk4, 12.5e-3, 4),
            (Scheme::Rk4, 6.25e-3, 1),
            (Scheme::Rk4, 12.5e-3, 2),
        ] {
            let case = Case {
                scheme: Some(scheme),
                peak_samples: Some(p),
                ..rough_case(54.0, Some(h))
            };
            let s = run(&case.resolve_on(Surface::CLASS_C).unwrap(), &road);
            let (w, which) = s.worst_scaled_difference(&truth, &vehicle);
            println!(
                "road {seed} {scheme:?} step {:5.3} ms, a sample every {:5.3} ms: worst {w:.2e} ({which})",
                h * 1e3,
                h / p as f64 * 1e3
            );
        }
        let (signals, sign): (Vec<Vec<f64>>, Vec<f64>) = {
            let all: Vec<_> = trace.iter().map(peak_signals).collect();
            let sign = all[0].1.clone();
            (all.into_iter().map(|(v, _)| v).collect(), sign)
        };
        let n = signals.len();
        let slope = |k: usize, q: usize| {
            let y = |j: usize| signals[j][q];
            if k < 2 || k + 2 >= n {
                0.0
            } else {
                (8.0 * (y(k + 1) - y(k - 1)) - (y(k + 2) - y(k - 2))) / (12.0 * fine)
            }
        };
        let truth: Vec<f64> = truth.peaks().into_iter().map(|(_, v)| v).collect();
        for stride in [10, 16, 20] {
            let d = stride as f64 * fine;
            let at: Vec<usize> = (0..n).step_by(stride).collect();
            let (mut parabola, mut hermite) =
                (vec![f64::MIN; sign.len()], vec![f64::MIN; sign.len()]);
            for j in 0..at.len() {
                for q in 0..sign.len() {
                    let b = signals[at[j]][q];
                    parabola[q] = parabola[q].max(b);
                    hermite[q] = hermite[q].max(b);
                    if j == 0 || j + 1 == at.len() {
                        continue;
                    }
                    let (a, c) = (signals[at[j - 1]][q], signals[at[j + 1]][q]);
                    let k = a - 2.0 * b + c;
                    if b > a && b >= c && k < 0.0 {
                        parabola[q] = parabola[q].max(b - (c - a) * (c - a) / (8.0 * k));
                    }
                    let (d0, d1) = (slope(at[j], q) * d, slope(at[j + 1], q) * d);
                    if let Some(m) = hermite_max(b, c, d0, d1) {
                        hermite[q] = hermite[q].max(m);
                    }
                }
            }
            // Slip-angle peaks sit on steer breakpoints, which the loops sample: left out.
            let worst = |best: &[f64]| {
                (0..sign.len())
                    .filter(|&q| !(4..6).contains(&q))
                    .map(|q| (sign[q] * best[q] - truth[q]).abs() / truth[q].abs().max(scales[q]))
                    .fold(0.0, f64::max)
            };
            println!(
                "road {seed} offline, a sample every {:5.3} ms: parabola {:.2e}, Hermite with slopes {:.2e}",
                d * 1e3,
                worst(&parabola),
                worst(&hermite)
            );
        }
    }
}

/// Default step against a ten times smaller one on `road`.
fn check(road: &Road, label: &str) {
    let dt = Integration::default().dt_s;
    let (a, b) = (run(&case_at(dt), road), run(&case_at(dt / 10.0), road));
    let (w, which) = worst(&a, &b);
    println!("{label}: worst relative peak error {w:.2e} ({which})");
    assert!(w < TOL, "{label}: {which} off by {w:.2e}\n{a:?}\n{b:?}");
}

#[test]
fn converged_without_road() {
    check(&Road::flat(), "flat");
}

#[test]
fn converged_on_a_periodic_road() {
    check(&periodic_road(), "periodic 0.02 m, 13 m, 90 deg");
}

/// The rough-road settings at the default step against the same at a ten times smaller
/// step, on five ISO class C coh3 roads.
#[test]
fn converged_on_iso_class_c_coh3_roads() {
    let vehicle = Case::default().vehicle;
    let (coarse, fine) = rough_pair(54.0);
    for seed in 1..=5 {
        let road = iso_road(seed);
        let (a, b) = (run(&coarse, &road), run(&fine, &road));
        let (w, which) = a.worst_scaled_difference(&b, &vehicle);
        let (r, rel_which) = a.worst_relative_difference(&b);
        println!(
            "ISO C coh3 seed {seed}: worst scaled {w:.2e} ({which}), relative {r:.2e} ({rel_which})"
        );
        assert!(w < TOL, "seed {seed}: {which} off by {w:.2e}\n{a:?}\n{b:?}");
    }
}

/// The 0.1 % holds on every realisation, not only on a typical one. Of 100 class C
/// roads at 54 km/h, 6 were 1.1-3.6e-3 off when a peak next to a steer breakpoint (the
/// fishhook's 1.557 s and 2.171 s) was taken from the raw samples; and at 90 km/h a
/// 5.8 ms step that did not divide 10 s ended the run 2.3 ms early, so a peak still
/// growing at the end was 2.5e-3 off (seed 30). Now the worst of seeds 1-80 is
/// 4.9e-4 at 54 km/h; 72 km/h has the thinnest margin (8.0e-4 on seed 59 of 60).
#[test]
fn iso_peaks_converge_on_every_realisation() {
    let vehicle = Case::default().vehicle;
    for (kmh, seeds) in [(54.0, 1..=80), (72.0, 50..=65), (90.0, 25..=40)] {
        let (coarse, fine) = rough_pair(kmh);
        let mut worst = (0.0, 0, String::new());
        for seed in seeds {
            let road = iso_road_at(kmh, seed);
            let (w, which) =
                run(&coarse, &road).worst_scaled_difference(&run(&fine, &road), &vehicle);
            if w > worst.0 {
                worst = (w, seed, which);
            }
        }
        let (w, seed, which) = worst;
        println!("{kmh} km/h: worst scaled {w:.2e} (seed {seed}, {which})");
        assert!(w < TOL, "{kmh} km/h, seed {seed}: {which} off by {w:.2e}");
    }
}

/// The rough-road default step holds the 0.1 % at the paper's other speeds and beyond:
/// faster, the road's content rises and the step shrinks (72 km/h: 8.1 ms, 90 km/h: 5.8
/// ms, 120 km/h: 3.8 ms); slower, the 12.5 ms cap leaves margin.
#[test]
fn iso_roads_converge_at_the_default_step_at_every_speed() {
    let vehicle = Case::default().vehicle;
    for kmh in [36.0, 72.0, 90.0, 120.0] {
        let (coarse, fine) = rough_pair(kmh);
        for seed in 1..=3 {
            let road = iso_road_at(kmh, seed);
            let (w, which) =
                run(&coarse, &road).worst_scaled_difference(&run(&fine, &road), &vehicle);
            println!(
                "{kmh} km/h, dt {:.2} ms, seed {seed}: worst scaled {w:.2e} ({which})",
                coarse.integration.dt_s * 1e3
            );
            assert!(w < TOL, "{kmh} km/h, seed {seed}: {which} off by {w:.2e}");
        }
    }
}

/// Rougher roads take a shorter default step (`Gd^-1/2`: class D half, class E a
/// quarter of class C's 12.5 ms) and hold the 0.1 %, turning or not (the fishhook, and
/// straight ahead as in Table 8, whose road-only peaks are all road). At 12.5 ms class
/// D was 1.8e-3 (fishhook) and 3.3e-3 (straight) off, class E up to 3.5e-2 (worst of
/// eight seeds, [`roughness_survey`]).
#[test]
fn rougher_roads_converge_at_their_shorter_default_step() {
    let vehicle = Case::default().vehicle;
    for (class, steps) in [(IsoClass::D, 6.25e-3), (IsoClass::E, 3.125e-3)] {
        let roads: Vec<Road> = (1..=3).map(|seed| class_road(class, seed)).collect();
        let surface = Surface::Rough {
            gd_n0_m3: class.gd_n0_m3(),
        };
        for kind in [ManoeuvreKind::Fishhook, ManoeuvreKind::Straight] {
            let mut case = Case::default();
            case.manoeuvre.kind = kind;
            let coarse = case.resolve_on(surface).unwrap();
            assert_eq!(coarse.integration.dt_s, steps, "{class:?}");
            let fine = Case {
                dt_s: Some(steps / 10.0),
                ..case.clone()
            }
            .resolve_on(surface)
            .unwrap();
            for (road, seed) in roads.iter().zip(1..) {
                let (w, which) =
                    run(&coarse, road).worst_scaled_difference(&run(&fine, road), &vehicle);
                println!("class {class:?} {kind:?} seed {seed}: worst scaled {w:.2e} ({which})");
                assert!(
                    w < TOL,
                    "class {class:?} {kind:?} seed {seed}: {which} off by {w:.2e}"
                );
            }
        }
    }
}

/// Survey behind the roughness rule of `rough_road_step_s`: the worst scaled error over
/// eight seeds against a ten times smaller step, by class, step and manoeuvre, at 54
/// km/h (release: `cargo test --release -p rollsweep-model --test convergence --
/// --ignored roughness_survey --nocapture`). Measured: class C fishhook 7.9e-4 at 12.5
/// ms (straight: 2.5e-3; 6.6e-4 at 10 ms); class D 1.8e-3 / 3.3e-3 at 12.5 ms, 7.0e-4
/// / 1.1e-3 at 8.33 ms, 3.3e-4 / 7.1e-4 at 6.25 ms; class E 6.2e-3 / 5.8e-3 at 8.33 ms,
/// 7.7e-4 / 7.1e-4 at 5 ms, 6.5e-4 / 4.9e-4 at 3.125 ms. Above class E (and class E
/// above 54 km/h) the linear tyre springs can carry the whole car in tension: the sum
/// of the loads crosses zero and RCF3 and RCF1n, ratios over it, have no finite peak to
/// converge to.
#[test]
#[ignore]
fn roughness_survey() {
    let vehicle = Case::default().vehicle;
    for (class, steps) in [
        (IsoClass::C, vec![12.5e-3, 10e-3]),
        (IsoClass::D, vec![12.5e-3, 8.333e-3, 6.25e-3]),
        (IsoClass::E, vec![8.333e-3, 5e-3, 3.125e-3]),
    ] {
        let roads: Vec<Road> = (1..=8).map(|seed| class_road(class, seed)).collect();
        for h in steps {
            for kind in [ManoeuvreKind::Fishhook, ManoeuvreKind::Straight] {
                let mut case = rough_case(54.0, Some(h));
                case.manoeuvre.kind = kind;
                let fine = Case {
                    dt_s: Some(h / 10.0),
                    ..case.clone()
                };
                let (coarse, fine) = (
                    case.resolve_on(Surface::CLASS_C).unwrap(),
                    fine.resolve_on(Surface::CLASS_C).unwrap(),
                );
                let (w, which) = roads
                    .iter()
                    .map(|road| {
                        run(&coarse, road).worst_scaled_difference(&run(&fine, road), &vehicle)
                    })
                    .fold((0.0, String::new()), |w, p| if p.0 > w.0 { p } else { w });
                println!(
                    "class {class:?} step {:6.3} ms {kind:?}: worst of 8 seeds {w:.2e} ({which})",
                    h * 1e3
                );
            }
        }
    }
}

/// The two schemes on the quarter grid, Adams-Bashforth 4 and RK4 with dense samples,
/// agree closely at a fine step on an ISO road: an independent check of each.
#[test]
fn adams_and_rk4_agree_on_an_iso_road() {
    let vehicle = Case::default().vehicle;
    let road = iso_road(2);
    let scheme = |scheme| {
        Case {
            dt_s: Some(1e-3),
            scheme: Some(scheme),
            ..Case::default()
        }
        .resolve_on(Surface::CLASS_C)
        .unwrap()
    };
    let (ab, rk) = (
        run(&scheme(Scheme::Adams4), &road),
        run(&scheme(Scheme::Rk4), &road),
    );
    let (w, which) = ab.worst_scaled_difference(&rk, &vehicle);
    println!("Adams against RK4 at 1 ms: worst scaled {w:.2e} ({which})");
    assert!(w < 0.1 * TOL, "{which}: {w:.2e}");
}

/// The reference case at handwheel amplitude `amplitude_deg` and step `dt_s`, with the
/// rough-road settings or not.
fn case_with_amplitude(amplitude_deg: f64, dt_s: f64, rough: bool) -> ResolvedCase {
    let mut case = Case {
        dt_s: Some(dt_s),
        ..Case::default()
    };
    case.manoeuvre.amplitude_deg = Some(amplitude_deg);
    // NHTSA's 720 deg/s: the breakpoint positions below are worked out for it.
    case.manoeuvre.rate_dps = Some(720.0);
    let surface = if rough {
        Surface::CLASS_C
    } else {
        Surface::Smooth
    };
    case.resolve_on(surface).unwrap()
}

/// Wherever the steer's breakpoints fall inside a step, the peaks converge: the loops
/// split the step there and sample it (and the Adams scheme restarts). At these
/// amplitudes (720 deg/s) the ramps end 0.42, 0.28, 0.83 and 0.61 of a 10 ms step after
/// a step point on the flat road, and 0.33, 0.89, 0.67 and 0.56 of a 3.125 ms quarter
/// step on the rough one; stepping across them put max |alpha1| 3.3 % off at 75 deg on
/// a flat road.
#[test]
fn converged_wherever_the_steer_breakpoints_fall() {
    let vehicle = Case::default().vehicle;
    let roads = [
        ("flat", Road::flat(), false, Integration::default().dt_s),
        (
            "ISO seed 1",
            iso_road(1),
            true,
            rough_case_at(None).integration.dt_s,
        ),
    ];
    for (label, road, rough, dt) in &roads {
        for amplitude in [75.0, 110.0, 150.0, 170.0] {
            let a = run(&case_with_amplitude(amplitude, *dt, *rough), road);
            let b = run(&case_with_amplitude(amplitude, dt / 10.0, *rough), road);
            let (w, which) = a.worst_scaled_difference(&b, &vehicle);
            println!("{label}, {amplitude} deg: worst scaled {w:.2e} ({which})");
            assert!(w < TOL, "{label}, {amplitude} deg: {which} off by {w:.2e}");
        }
    }
}

/// A breakpoint on a dense sample, to rounding: at 270 deg (720 deg/s from 1 s) the ramp
/// ends at 1.375 s, which is the midpoint of a 10 ms RK4 step, so that step's dense
/// sample and the breakpoint's own sample lie a few ulps apart. No parabola is taken
/// between them (their slope would be rounding over nothing, and a peak could come out
/// infinite), and the peaks converge as elsewhere.
#[test]
fn a_breakpoint_on_a_dense_sample_adds_no_false_peak() {
    let vehicle = Case::default().vehicle;
    let road = iso_road(1);
    let at = |dt_s: f64| {
        let mut case = Case {
            dt_s: Some(dt_s),
            scheme: Some(Scheme::Rk4),
            peak_samples: Some(4),
            road_response: Some(true),
            ..Case::default()
        };
        case.manoeuvre.amplitude_deg = Some(270.0);
        case.manoeuvre.rate_dps = Some(720.0);
        let case = case.resolve_on(Surface::CLASS_C).unwrap();
        assert!(
            case.steer.breakpoints().contains(&1.375),
            "{:?}",
            case.steer.breakpoints()
        );
        run(&case, &road)
    };
    let (a, b) = (at(0.01), at(0.001));
    assert!(a.peaks().iter().all(|(_, v)| v.is_finite()), "{a:?}");
    let (w, which) = a.worst_scaled_difference(&b, &vehicle);
    println!("breakpoint on a dense sample: worst scaled {w:.2e} ({which})");
    assert!(w < TOL, "{which} off by {w:.2e}");
}

/// A short phase that puts two breakpoints inside one quarter step converges like any
/// other: a 1 ms fishhook dwell at 150 deg puts the ramp's end and the dwell's end 0.67
/// and 0.99 of the way through the same 3.125 ms quarter step (both are stepped onto
/// and sampled; stepping across the second one instead costs little here, 1 ms of
/// RK4, so this checks the split sub-steps rather than the second split itself).
#[test]
fn two_breakpoints_in_one_quarter_step_both_count() {
    let vehicle = Case::default().vehicle;
    let case = |dt_s: Option<f64>| {
        let mut c = rough_case(54.0, dt_s);
        c.manoeuvre.amplitude_deg = Some(150.0);
        c.manoeuvre.rate_dps = Some(720.0);
        c.manoeuvre.dwell_s = Some(1e-3);
        c.resolve_on(Surface::CLASS_C).unwrap()
    };
    let coarse = case(None);
    let d = 0.25 * coarse.integration.dt_s;
    let cuts = coarse.steer.breakpoints();
    assert!(
        cuts.windows(2)
            .any(|w| (w[0] / d).floor() == (w[1] / d).floor()),
        "no two breakpoints share a quarter step: {cuts:?}"
    );
    let fine = case(Some(coarse.integration.dt_s / 10.0));
    let road = iso_road(1);
    let (w, which) = run(&coarse, &road).worst_scaled_difference(&run(&fine, &road), &vehicle);
    println!("two breakpoints in one quarter step: worst scaled {w:.2e} ({which})");
    assert!(w < TOL, "{which} off by {w:.2e}");
}

/// Plain RK4 with one peak sample per step is not converged on the same roads (so the
/// test above can fail), and the fine rough-road run agrees with a plain run at 0.1 ms.
#[test]
fn plain_steps_miss_iso_road_peaks() {
    let vehicle = Case::default().vehicle;
    let dt = Integration::default().dt_s;
    let road = iso_road(1);
    let fine = run(&rough_case_at(Some(dt / 10.0)), &road);
    let (w, which) = run(&case_at(dt), &road).worst_scaled_difference(&fine, &vehicle);
    println!("plain 10 ms: worst scaled {w:.2e} ({which})");
    assert!(w > 10.0 * TOL, "plain steps: {w:.2e}");
    let reference = run(&case_at(dt / 100.0), &road);
    let (w, which) = fine.worst_scaled_difference(&reference, &vehicle);
    println!("rough 1 ms against plain 0.1 ms: worst scaled {w:.2e} ({which})");
    assert!(w < 0.1 * TOL, "{which}: {w:.2e}");
}

/// The rough-road settings cost nothing in accuracy on a flat road: the same peaks as
/// plain steps to well within the tolerance.
#[test]
fn rough_settings_agree_with_plain_steps_on_a_flat_road() {
    let dt = Integration::default().dt_s;
    let flat = Road::flat();
    let (w, which) =
        run(&rough_case_at(None), &flat).worst_relative_difference(&run(&case_at(dt), &flat));
    assert!(w < TOL, "{which}: {w:.2e}");
}

/// The check can fail: twice the default step (the largest step accepted) is off by
/// more than 0.1 %.
#[test]
fn the_check_detects_an_unconverged_step() {
    let dt = 2.0 * Integration::default().dt_s;
    let road = periodic_road();
    let (w, _) = worst(&run(&case_at(dt), &road), &run(&case_at(dt / 10.0), &road));
    assert!(w > TOL, "{w:e}");
}
