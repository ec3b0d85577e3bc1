//! Criterion bench: one 10 s reference fishhook (tyre A, 54 km/h, default step, summary
//! only) on a flat road, a periodic road and a class C coh3 ISO road, from a resolved
//! case (the SIS amplitude is resolved once, outside; the ISO road is generated once,
//! outside, and its generation is benched separately). The ISO road runs with the
//! rough-road settings studies use there (road response, four peak samples per step)
//! and, for comparison, with plain steps. `iso_value_sampling_floor` is the cost of the
//! ISO run's peak samples alone, without the integrator, and `iso_model_evaluations`
//! that of its model evaluations alone (see their comments). `fishhook_10s_periodic_x16_*`
//! runs a study's batch of 16 jobs in SIMD lanes and one by one.
//! Run: `cargo bench -p rollsweep-model --bench fishhook`.

use criterion::{Criterion, criterion_group, criterion_main};
use rollsweep_model::dynamics::N_STATES;
use rollsweep_model::simulate::{LaneKernel, N_PEAKS, peak_signals, simulate_lanes_with};
use rollsweep_model::{Case, Inputs, Sample, Surface};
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
    // The floor of value sampling: what every 3.125 ms peak sample of the ISO run needs
    // (the model's outputs with the Magic Formula, the RCFs, the 25 running maxima; the
    // rates are not used, so the compiler drops them), with no integration, road lookup
    // or wheel filter. The states are the run's own,
    // each recorded one (every 12.5 ms) standing for its step's four samples. Compare
    // with fishhook_10s_iso_c_coh3_road: the run's loop is compiled for AVX2 + FMA, so
    // build this one alike for a fair floor: RUSTFLAGS="-C target-cpu=x86-64-v3".
    let mut trace: Vec<Sample> = Vec::new();
    rough.run_on(|t| road.heights(t), &mut trace);
    let samples: Vec<&Sample> = trace.iter().flat_map(|s| [s; 4]).collect();
    c.bench_function("iso_value_sampling_floor", |b| {
        b.iter(|| {
            let mut best = [f64::NEG_INFINITY; N_PEAKS];
            for s in &samples {
                let inputs = Inputs::new(s.delta, s.zg);
                let (_, out) = rough.model.derivative_at(&s.state, &inputs);
                let sample = Sample {
                    out,
                    rcf: rough.model.rcf(&s.state, &out),
                    ..**s
                };
                for (b, v) in best.iter_mut().zip(peak_signals(&sample)) {
                    *b = b.max(v);
                }
            }
            black_box(best)
        })
    });
    // The model's 3,204 evaluations of the same run, rates included (what the Adams
    // scheme needs at every quarter step), with no outputs folded.
    c.bench_function("iso_model_evaluations", |b| {
        b.iter(|| {
            let mut sum = [0.0; N_STATES];
            for s in &samples {
                let (f, _) = rough
                    .model
                    .derivative_at(&s.state, &Inputs::new(s.delta, s.zg));
                for (a, v) in sum.iter_mut().zip(f.to_array()) {
                    *a += v;
                }
            }
            black_box(sum)
        })
    });
    // Sixteen runs of one cell on periodic roads of different phases (a study's batch):
    // in SIMD lanes at the CPU's widest kernel, and one by one. Divide by 16 for a run.
    let phases: Vec<f64> = (0..16).map(|j| 0.4 * j as f64).collect();
    let batch: Vec<_> = phases
        .iter()
        .map(|&p| {
            move |t: f64| {
                let w = std::f64::consts::TAU * 15.0 / 13.0;
                let (l, r) = (0.02 * (w * t - p).sin(), 0.02 * (w * t).sin());
                [l, l, r, r]
            }
        })
        .collect();
    let (m, s, i) = (&case.model, &case.steer, &case.integration);
    c.bench_function("fishhook_10s_periodic_x16_lanes", |b| {
        b.iter(|| black_box(simulate_lanes_with(LaneKernel::best(), m, s, &batch, i)))
    });
    c.bench_function("fishhook_10s_periodic_x16_one_by_one", |b| {
        b.iter(|| black_box(simulate_lanes_with(LaneKernel::Off, m, s, &batch, i)))
    });
    c.bench_function("generate_iso_c_coh3_road_10s", |b| {
        b.iter(|| black_box(Road::generate(&iso, 15.0, 2.642, 10.0, 1)))
    });
    // The same road's standard normals alone (all it draws from its streams: the ChaCha8
    // keystream and the ziggurat), without the filters and the envelope.
    c.bench_function("generate_iso_c_coh3_road_10s_normals", |b| {
        b.iter(|| black_box(Road::seed_noise(&iso, 15.0, 2.642, 10.0, 1)))
    });
    c.bench_function("resolve_reference_case_with_sis", |b| {
        b.iter(|| black_box(Case::default().resolve()))
    });
}

criterion_group!(benches, fishhook);
criterion_main!(benches);
