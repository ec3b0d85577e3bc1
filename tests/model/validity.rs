//! The model's range along a run (rollsweep_model::validity): the limits are checked
//! on the samples a run folds, so the first violation a run reports must be where its
//! own trace first crosses the limit, and the physics decides which runs cross.

use rollsweep_model::validity::{Assumption, Limits, TENSION_FRACTION, max_abs_roll_rad};
use rollsweep_model::*;
use rollsweep_road::{IsoClass, IsoSpec, Road, RoadSpec};

/// A run of `case` on an ISO road of `class` (54 km/h, 10 s), with its step trace.
fn on_iso(case: &Case, class: IsoClass, seed: u64) -> (Run, Vec<Sample>) {
    let spec = RoadSpec::Iso(IsoSpec {
        class,
        ..IsoSpec::default()
    });
    let road = Road::generate(
        &spec,
        case.speed_kmh / 3.6,
        case.vehicle.wheelbase_m(),
        case.duration_s,
        seed,
    )
    .unwrap();
    let surface = Surface::Rough {
        gd_n0_m3: spec.gd_n0_m3().unwrap(),
    };
    let resolved = case.resolve_on(surface).unwrap();
    let mut trace = Vec::new();
    let run = resolved.run_on(|t| road.heights(t), &mut trace);
    (run, trace)
}

#[test]
fn the_reference_fishhook_stays_in_the_models_range() {
    let run = Case::default().resolve().unwrap().run_flat(&mut ());
    assert_eq!(run.summary.validity, None, "{:?}", run.summary);
    // With margin: the largest roll is well inside the small-angle limit.
    let limit = max_abs_roll_rad(RollEquation::SmallAngle).to_degrees();
    assert!(run.summary.max_abs_roll_deg < 0.8 * limit);
}

#[test]
fn tension_is_reported_where_the_trace_first_crosses_the_limit() {
    let case = Case::default();
    let fzs = case.vehicle.static_loads_n();
    let mut flagged = 0;
    for seed in 1..=4 {
        let (run, trace) = on_iso(&case, IsoClass::E, seed);
        let s = &run.summary;
        // The first step sample past any limit, before two-wheel lift.
        let limits = Limits::of(&case.resolve().unwrap().model);
        let lift = s.t_two_wheel_lift_s.unwrap_or(f64::INFINITY);
        let first = trace
            .iter()
            .take_while(|x| x.t < lift)
            .find(|x| limits.check(&x.out.fz, x.state.phi).is_some());
        match (s.validity, first) {
            (None, None) => {}
            (Some(v), Some(x)) => {
                flagged += 1;
                // The run folds the step samples and the ones between them: its first
                // violation is at the trace's or at most one step earlier.
                let dt = trace[1].t - trace[0].t;
                assert!(
                    v.t_s <= x.t && v.t_s > x.t - dt - 1e-12,
                    "seed {seed}: {v:?} vs trace {}",
                    x.t
                );
                if v.assumption == Assumption::ContactTension {
                    let lightest = fzs.iter().cloned().fold(f64::INFINITY, f64::min);
                    assert!(v.value < -TENSION_FRACTION * lightest, "{v:?}");
                }
            }
            (v, x) => panic!("seed {seed}: run says {v:?}, trace {:?}", x.map(|x| x.t)),
        }
    }
    // Class E at 54 km/h is rough enough to make every realisation's wheels hop
    // (the linear spring then pulls them back: the paper's equations, not a tyre).
    assert!(flagged >= 3, "{flagged} of 4 class E runs flagged");
}

#[test]
fn unilateral_contact_has_no_tension_limit() {
    let uni = Case {
        contact: Contact::Unilateral,
        ..Case::default()
    };
    for seed in 1..=2 {
        let (run, _) = on_iso(&uni, IsoClass::E, seed);
        assert_ne!(
            run.summary.validity.map(|v| v.assumption),
            Some(Assumption::ContactTension)
        );
    }
}

#[test]
fn the_roll_limit_follows_the_roll_equation_and_lift_off_ends_the_check() {
    // The SUV-like vehicle of physics.rs lifts both inner wheels on a flat road. It
    // rolls past 11.5 deg on the way: the small-angle equation (8) leaves its 2 %
    // accuracy there, the full equation (7) (limit 19.8 deg, the linear geometry's)
    // does not, and after lift-off its linear springs pull hard, which no longer
    // counts: the rollover criterion came first.
    let tall = Case {
        vehicle: Vehicle {
            roll_arm_m: 0.7,
            cg_height_m: 0.75,
            ..Vehicle::default()
        },
        speed_kmh: 72.0,
        ..Case::default()
    };
    let small = tall.resolve().unwrap().run_flat(&mut ());
    let v = small
        .summary
        .validity
        .expect("the small-angle run leaves its range");
    let lift = small.summary.t_two_wheel_lift_s.unwrap();
    assert_eq!(v.assumption, Assumption::SmallAngleRoll);
    let limit = max_abs_roll_rad(RollEquation::SmallAngle).to_degrees();
    assert!(
        v.value.abs() > limit && v.value.abs() < limit + 0.5,
        "{v:?}"
    );
    assert!(v.t_s < lift);

    // (7) with the linear spring: the first inner wheel lifts and is pulled back
    // beyond 10 % of its static load before its partner lifts.
    let full = Case {
        roll_equation: RollEquation::Full,
        ..tall.clone()
    };
    let linear = full.resolve().unwrap().run_flat(&mut ());
    let v = linear
        .summary
        .validity
        .expect("the spring pulls before the lift");
    assert_eq!(v.assumption, Assumption::ContactTension);
    assert!(v.t_s < linear.summary.t_two_wheel_lift_s.unwrap());

    // (7) with unilateral contact stays in range until it lifts two wheels, and
    // leaves it after (it rolls on past the limit): that no longer counts.
    let resolved = Case {
        contact: Contact::Unilateral,
        ..full
    }
    .resolve()
    .unwrap();
    let limits = Limits::of(&resolved.model);
    let mut trace = Vec::new();
    let run = resolved.run_flat(&mut trace);
    let s = &run.summary;
    let lift = s.t_two_wheel_lift_s.expect("lifts two wheels");
    let after = trace
        .iter()
        .filter(|x| x.t > lift)
        .any(|x| limits.check(&x.out.fz, x.state.phi).is_some());
    assert!(after, "the limits are crossed after lift-off");
    assert_eq!(s.validity, None);
}
