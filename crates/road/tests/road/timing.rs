//! Generation and evaluation cost (ignored by default; run with
//! `cargo test -p rollsweep-road --release --test road -- --ignored --nocapture timing`).

use std::hint::black_box;
use std::time::Instant;

use rollsweep_road::{CoherenceMode, IsoSpec, RearDelay, Road, RoadSpec};

#[test]
#[ignore = "timing report, not a check"]
fn generation_and_evaluation_cost() {
    for (mode, rear_delay, envelope_m) in [
        (CoherenceMode::Paper, RearDelay::Exact, 0.0),
        (CoherenceMode::Paper, RearDelay::Exact, 0.2),
        (CoherenceMode::PsdPreserving, RearDelay::Exact, 0.0),
        (CoherenceMode::PsdPreserving, RearDelay::Exact, 0.2),
        (CoherenceMode::PsdPreserving, RearDelay::Pade, 0.2),
    ] {
        let spec = RoadSpec::Iso(IsoSpec {
            mode,
            rear_delay,
            envelope_m,
            ..IsoSpec::default()
        });
        // The fastest of many generations: robust to other load on the machine.
        let reps = 300;
        let mut per = f64::INFINITY;
        for seed in 0..reps {
            let t = Instant::now();
            black_box(Road::generate(&spec, 15.0, 2.642, 10.0, seed).expect("valid"));
            per = per.min(t.elapsed().as_secs_f64());
        }
        let road = Road::generate(&spec, 15.0, 2.642, 10.0, 1).expect("valid");
        let n = 1_000_000;
        let t = Instant::now();
        let mut acc = 0.0;
        for k in 0..n {
            acc += road.heights(black_box(k as f64 * 1e-5))[1];
        }
        black_box(acc);
        let per_call = t.elapsed().as_secs_f64() / n as f64;
        eprintln!(
            "{mode:?} {rear_delay:?} envelope {envelope_m} m: generate 10 s at 15 m/s (dx 0.01 m): {:.0} us (fastest of {reps}); heights: {:.1} ns",
            per * 1e6,
            per_call * 1e9
        );
    }
}
