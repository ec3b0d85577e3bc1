//! Tyre enveloping: the enveloped road is the raw road smoothed by the triangle of base
//! 2a, evaluated exactly between grid points, and twice continuously differentiable.

use rollsweep_road::{CoherenceMode, IsoSpec, RearDelay, Road, RoadSpec};

const L: f64 = 2.642;
const VX: f64 = 15.0;

fn spec(envelope_m: f64, mode: CoherenceMode, rear_delay: RearDelay) -> RoadSpec {
    RoadSpec::Iso(IsoSpec {
        mode,
        rear_delay,
        envelope_m,
        ..IsoSpec::default()
    })
}

/// The raw grid of an enveloped road starts `a` earlier, with the same random sequence,
/// so the enveloped road at distance s is the raw road of the same seed at s + a,
/// smoothed: `y(s) = int r(s + a - u) T_a(u) du`. Checked by quadrature of the raw
/// road's `heights` at times off the grid, for every track, both coherence modes; the
/// Hermite evaluation between grid points is exact (to the quadrature's error).
#[test]
fn enveloped_road_is_the_smoothed_raw_road_everywhere() {
    let a = 0.2;
    for mode in [CoherenceMode::Paper, CoherenceMode::PsdPreserving] {
        let raw =
            Road::generate(&spec(0.0, mode, RearDelay::Exact), VX, L, 10.0, 77).expect("valid");
        let env = Road::generate(&spec(a, mode, RearDelay::Exact), VX, L, 10.0, 77).expect("valid");
        let scale = (0..1000)
            .map(|k| env.heights(k as f64 * 0.01)[0].abs())
            .fold(0.0, f64::max);
        // (The raw road reaches 2a / vx less far than needed beyond 9.97 s.)
        for t in [0.0, 0.012_345, 1.0 + 1e-4, 4.567_89, 9.97] {
            // Midpoint rule over the triangle, 40 000 points: exact for the raw road's
            // linear pieces, O(h^2) at its 40 kinks and the triangle's apex.
            let k = 40_000;
            let h = 2.0 * a / k as f64;
            let mut want = [0.0; 4];
            for i in 0..k {
                let u = -a + (i as f64 + 0.5) * h;
                let w = (a - u.abs()) / (a * a) * h;
                let z = raw.heights(t + (a - u) / VX);
                for (acc, zi) in want.iter_mut().zip(z) {
                    *acc += w * zi;
                }
            }
            let got = env.heights(t);
            for track in 0..4 {
                assert!(
                    (got[track] - want[track]).abs() < 1e-9 * scale,
                    "{mode:?} t {t} track {}: {} vs {}",
                    track + 1,
                    got[track],
                    want[track]
                );
            }
        }
    }
}

/// One-sided difference quotients at a grid point of the road's time history: the first
/// derivative jumps on the raw road (a kink at every grid point) and is continuous on
/// the enveloped one, and so is the second.
#[test]
fn enveloped_road_is_twice_continuously_differentiable() {
    let raw = Road::generate(
        &spec(0.0, CoherenceMode::Paper, RearDelay::Exact),
        VX,
        L,
        10.0,
        3,
    )
    .expect("valid");
    let env = Road::generate(
        &spec(0.2, CoherenceMode::Paper, RearDelay::Exact),
        VX,
        L,
        10.0,
        3,
    )
    .expect("valid");
    let dt = 0.01 / VX; // grid step in time
    let h = dt * 1e-3;
    let (mut raw_kink, mut env_kink, mut env_slope) = (0.0f64, 0.0f64, 0.0f64);
    let (mut env_curv_jump, mut env_curv) = (0.0f64, 0.0f64);
    for k in (1000..14_000).step_by(97) {
        let t = k as f64 * dt;
        for (road, kink) in [(&raw, &mut raw_kink), (&env, &mut env_kink)] {
            for track in 0..4 {
                let z = |s: f64| road.heights(s)[track];
                let left = (z(t) - z(t - h)) / h;
                let right = (z(t + h) - z(t)) / h;
                *kink = kink.max((right - left).abs());
            }
        }
        for track in 0..4 {
            let z = |s: f64| env.heights(s)[track];
            env_slope = env_slope.max(((z(t + h) - z(t - h)) / (2.0 * h)).abs());
            // Second derivative from each side, over a fiftieth of a grid step.
            let g = dt * 0.02;
            let left = (z(t) - 2.0 * z(t - g) + z(t - 2.0 * g)) / (g * g);
            let right = (z(t + 2.0 * g) - 2.0 * z(t + g) + z(t)) / (g * g);
            env_curv = env_curv.max(left.abs()).max(right.abs());
            env_curv_jump = env_curv_jump.max((right - left).abs());
        }
    }
    eprintln!(
        "raw slope jump {raw_kink:.3e} m/s; enveloped: slope jump {env_kink:.3e} m/s (max slope {env_slope:.3e}), \
         curvature jump {env_curv_jump:.3e} m/s^2 (max curvature {env_curv:.3e})"
    );
    assert!(raw_kink > 0.01, "the raw road has kinks: {raw_kink}");
    // One-sided quotients differ by ~ h z'' for a C^1 function.
    assert!(env_kink < 1e-3 * raw_kink, "{env_kink} vs {raw_kink}");
    // Across the knot the one-sided second differences are 2 g apart: ~ 2 g z''' (z'''
    // jumps, z'' does not), a small fraction of the curvature itself.
    assert!(
        env_curv_jump < 0.03 * env_curv,
        "{env_curv_jump} vs {env_curv}"
    );
}

/// The rear tracks are the front ones delayed by L / vx on the enveloped road too (the
/// window acts before the delay), and the Pade rear is smoothed like the front.
#[test]
fn enveloped_rear_is_the_delayed_enveloped_front() {
    let road = Road::generate(
        &spec(0.2, CoherenceMode::PsdPreserving, RearDelay::Exact),
        VX,
        2.6457,
        10.0,
        8,
    )
    .expect("valid");
    let td = 2.6457 / VX;
    for k in 0..500 {
        let t = 0.0 + k as f64 * 0.0193;
        let (now, before) = (road.heights(t), road.heights(t - td));
        assert!((now[1] - before[0]).abs() < 1e-15, "t {t}: left");
        assert!((now[3] - before[2]).abs() < 1e-15, "t {t}: right");
    }
    let pade = Road::generate(
        &spec(0.2, CoherenceMode::PsdPreserving, RearDelay::Pade),
        VX,
        L,
        10.0,
        8,
    )
    .expect("valid");
    let exact = Road::generate(
        &spec(0.2, CoherenceMode::PsdPreserving, RearDelay::Exact),
        VX,
        L,
        10.0,
        8,
    )
    .expect("valid");
    let (gp, ge) = (pade.grid().expect("iso"), exact.grid().expect("iso"));
    assert_eq!(gp.tracks_m[0], ge.tracks_m[0], "same front");
    // Pade and exact rear agree at low frequency: their difference is small against the
    // track (the Pade phase error grows above ~1 Hz).
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let diff: Vec<f64> = gp.tracks_m[1]
        .iter()
        .zip(&ge.tracks_m[1])
        .map(|(a, b)| a - b)
        .collect();
    assert!(rms(&diff) < 0.2 * rms(&ge.tracks_m[1]));
}
