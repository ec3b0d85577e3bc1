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
//! rough-road default step (`rough_road_step_s`: 12.5 ms up to 54 km/h, shorter above).
//! Every peak is then within 0.1 % of the ten times finer run measured on its natural
//! scale (`Summary::worst_scaled_difference`: a tyre's static load for its forces,
//! RCF1's rest value for min RCF1, the value itself otherwise), at 36-120 km/h. Relative
//! to the value itself the few peaks near zero (a 750 N tyre-load minimum, a 0.07 m/s^2
//! RCF1) are 0.3-0.8 % off (printed).

#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

use rollsweep_model::{Case, Integration, ResolvedCase, Scheme, Summary};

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
    Road::generate(&RoadSpec::Iso(iso_spec()), 15.0, 2.642, 10.0, seed).unwrap()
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
    rough_case(54.0, dt_s).resolve_on(true).unwrap()
}

/// The rough-road default step and its tenth, resolved, at `speed_kmh`.
fn rough_pair(speed_kmh: f64) -> (ResolvedCase, ResolvedCase) {
    let coarse = rough_case(speed_kmh, None).resolve_on(true).unwrap();
    let dt = coarse.integration.dt_s;
    let fine = rough_case(speed_kmh, Some(dt / 10.0))
        .resolve_on(true)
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
        .resolve_on(true)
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
    case.resolve_on(rough).unwrap()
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
        c.manoeuvre.dwell_s = Some(1e-3);
        c.resolve_on(true).unwrap()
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
