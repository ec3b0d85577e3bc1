//! Generation and evaluation cost (ignored by default; run with
//! `cargo test -p rollsweep-road --release --test timing -- --ignored --nocapture`).

use std::hint::black_box;
use std::time::Instant;

use rollsweep_road::{CoherenceMode, IsoSpec, RearDelay, Road, RoadSpec};

#[test]
#[ignore = "timing report, not a check"]
fn generation_and_evaluation_cost() {
    for (mode, rear_delay) in [
        (CoherenceMode::Paper, RearDelay::Exact),
        (CoherenceMode::PsdPreserving, RearDelay::Exact),
        (CoherenceMode::PsdPreserving, RearDelay::Pade),
    ] {
        let spec = RoadSpec::Iso(IsoSpec {
            mode,
            rear_delay,
            ..IsoSpec::default()
        });
        let reps = 300;
        let t = Instant::now();
        for seed in 0..reps {
            black_box(Road::generate(&spec, 15.0, 2.642, 10.0, seed).expect("valid"));
        }
        let per = t.elapsed().as_secs_f64() / reps as f64;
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
            "{mode:?} {rear_delay:?}: generate 10 s at 15 m/s (dx 0.01 m): {:.0} us; heights: {:.1} ns",
            per * 1e6,
            per_call * 1e9
        );
    }
}
