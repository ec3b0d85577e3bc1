//! Criterion bench: one 10 s reference fishhook (tyre A, 54 km/h, default step, summary
//! only) on a flat road, a periodic road and a class C coh3 ISO road, from a resolved
//! case (the SIS amplitude is resolved once, outside; the ISO road is generated once,
//! outside, and its generation is benched separately). The ISO road runs with the
//! rough-road settings studies use there (road response, four peak samples per step)
//! and, for comparison, with plain steps.
//! Run: `cargo bench -p rollsweep-model --bench fishhook`.

use criterion::{Criterion, criterion_group, criterion_main};
use rollsweep_model::{Case, Surface};
use rollsweep_road::{CoherenceSpec, IsoClass, IsoSpec, Road, RoadSpec};
use std::hint::black_box;

fn fishhook(c: &mut Criterion) {
    let case = Case::default().resolve().expect("reference case");
    c.bench_function("fishhook_10s_no_road", |b| {
        b.iter(|| black_box(case.run_flat(&mut ())).summary.peak_rcf1n)
    });
    let periodic_road = |t: f64| {
        let w = std::f64::consts::TAU * 15.0 / 13.0;
        let (l, r) = (0.02 * (w * t - 1.0).sin(), 0.02 * (w * t).sin());
        [l, l, r, r]
    };
    c.bench_function("fishhook_10s_periodic_road", |b| {
        b.iter(|| {
            black_box(case.run_on(periodic_road, &mut ()))
                .summary
                .peak_rcf1n
        })
    });
    let iso = RoadSpec::Iso(IsoSpec {
        class: IsoClass::C,
        coherence: CoherenceSpec::Coh3,
        ..IsoSpec::default()
    });
    let road = Road::generate(&iso, 15.0, 2.642, 10.0, 1).expect("ISO road");
    let rough = Case::default()
        .resolve_on(Surface::CLASS_C)
        .expect("reference case");
    c.bench_function("fishhook_10s_iso_c_coh3_road", |b| {
        b.iter(|| {
            black_box(rough.run_on(|t| road.heights(t), &mut ()))
                .summary
                .peak_rcf1n
        })
    });
    c.bench_function("fishhook_10s_iso_c_coh3_road_plain_steps", |b| {
        b.iter(|| {
            black_box(case.run_on(|t| road.heights(t), &mut ()))
                .summary
                .peak_rcf1n
        })
    });
    c.bench_function("generate_iso_c_coh3_road_10s", |b| {
        b.iter(|| black_box(Road::generate(&iso, 15.0, 2.642, 10.0, 1)))
    });
    c.bench_function("resolve_reference_case_with_sis", |b| {
        b.iter(|| black_box(Case::default().resolve()))
    });
}

criterion_group!(benches, fishhook);
criterion_main!(benches);
