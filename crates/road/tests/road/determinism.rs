//! Seeds, purity and grid-step independence.

use rollsweep_road::{
    CoherenceMode, CoherenceSpec, Cutoff, IsoSpec, RearDelay, Road, RoadSpec, envelope_psd_gain,
    shaped_psd, track_sigma,
};

const L: f64 = 2.642;

fn spec(dx: f64, mode: CoherenceMode, rear_delay: RearDelay) -> RoadSpec {
    RoadSpec::Iso(IsoSpec {
        cutoff: Cutoff::SpatialCpm(0.011),
        coherence: CoherenceSpec::Coh2,
        mode,
        rear_delay,
        grid_dx_m: dx,
        ..IsoSpec::default()
    })
}

#[test]
fn same_seed_same_road_different_seed_different_road() {
    for (mode, delay) in [
        (CoherenceMode::Paper, RearDelay::Exact),
        (CoherenceMode::PsdPreserving, RearDelay::Pade),
    ] {
        let s = spec(0.01, mode, delay);
        let a = Road::generate(&s, 15.0, L, 10.0, 123)
            .expect("valid")
            .grid();
        let b = Road::generate(&s, 15.0, L, 10.0, 123)
            .expect("valid")
            .grid();
        let c = Road::generate(&s, 15.0, L, 10.0, 124)
            .expect("valid")
            .grid();
        assert_eq!(a, b, "bit-identical");
        let (a, c) = (a.expect("iso"), c.expect("iso"));
        for track in 0..4 {
            let differ = a.tracks_m[track]
                .iter()
                .zip(&c.tracks_m[track])
                .filter(|(x, y)| x != y)
                .count();
            assert!(differ > a.tracks_m[track].len() * 99 / 100, "track {track}");
        }
    }
}

/// The seed-to-road mapping is a contract. These values were computed once by this code
/// (default ISO spec but psd_preserving and the raw road, envelope_m = 0; 15 m/s,
/// L = 2.642 m, seed 2024): a change means every stored study result naming a seed would
/// silently change meaning. Unchanged since before the tyre envelope existed: the raw
/// road is bit-identical to the road of earlier versions.
#[test]
fn pinned_samples_of_a_fixed_seed() {
    let s = RoadSpec::Iso(IsoSpec {
        mode: CoherenceMode::PsdPreserving,
        envelope_m: 0.0,
        ..IsoSpec::default()
    });
    let road = Road::generate(&s, 15.0, L, 10.0, 2024).expect("valid");
    let got: Vec<[f64; 4]> = [0.0, 1.0, 3.3, 9.99]
        .iter()
        .map(|&t| road.heights(t))
        .collect();
    assert_eq!(got, PINNED, "{got:?}");
}

/// The same contract for the enveloped default road (default ISO spec but
/// psd_preserving, so envelope_m = 0.2 m; 15 m/s, L = 2.642 m, seed 2024), computed once
/// by this code when the envelope was introduced.
#[test]
fn pinned_samples_of_a_fixed_seed_enveloped() {
    let s = RoadSpec::Iso(IsoSpec {
        mode: CoherenceMode::PsdPreserving,
        ..IsoSpec::default()
    });
    let road = Road::generate(&s, 15.0, L, 10.0, 2024).expect("valid");
    let got: Vec<[f64; 4]> = [0.0, 1.0, 3.3, 9.99]
        .iter()
        .map(|&t| road.heights(t))
        .collect();
    assert_eq!(got, PINNED_ENVELOPED, "{got:?}");
}

const PINNED_ENVELOPED: [[f64; 4]; 4] = [
    [
        -0.049922419713735504,
        -0.06795603572265724,
        -0.05237105844493262,
        -0.07599657930964428,
    ],
    [
        -0.06341695812860278,
        -0.06359333536402213,
        -0.06659674385869731,
        -0.0698881729443055,
    ],
    [
        -0.0551582874979801,
        -0.06017559717289538,
        -0.056709389173883816,
        -0.06236990978270294,
    ],
    [
        -0.1435931863453813,
        -0.14194759691418493,
        -0.14137725808135254,
        -0.15051418078467133,
    ],
];

const PINNED: [[f64; 4]; 4] = [
    [
        -0.05359833772163266,
        -0.07307658268571375,
        -0.05179360282323628,
        -0.07515510510508266,
    ],
    [
        -0.06387651274275803,
        -0.06821750926331197,
        -0.06069759199099,
        -0.06959292183170813,
    ],
    [
        -0.05341118181842631,
        -0.06204742228437343,
        -0.054284882647147016,
        -0.06173278207992412,
    ],
    [
        -0.14006930540773146,
        -0.14282383860024925,
        -0.14209790175722692,
        -0.15331689581437744,
    ],
];

/// `heights` is a pure function of t: the same value whatever the order or grid of the
/// queries, and equal to the grid samples at grid times.
#[test]
fn heights_is_a_pure_function_of_time() {
    let road = Road::generate(
        &spec(0.01, CoherenceMode::PsdPreserving, RearDelay::Exact),
        15.0,
        L,
        10.0,
        5,
    )
    .expect("valid");
    let times: Vec<f64> = (0..5000).map(|k| k as f64 * 0.002 + 0.0001).collect();
    let forward: Vec<[f64; 4]> = times.iter().map(|&t| road.heights(t)).collect();
    // Reverse order, interleaved with queries at other times (a different integrator).
    let mut backward = vec![[0.0; 4]; times.len()];
    for (i, &t) in times.iter().enumerate().rev() {
        let _ = road.heights(t * 0.37);
        backward[i] = road.heights(t);
    }
    assert_eq!(forward, backward);
    let clone = road.clone();
    assert_eq!(clone.heights(4.321), road.heights(4.321));
    // Outside the grid the tracks hold their end values.
    assert_eq!(road.heights(1e6), road.heights(2e6));
    assert_eq!(road.heights(-1e6), road.heights(-2e6));
    assert!(road.heights(-1e6).iter().all(|z| z.is_finite()));
    // `sample` is `heights` on a time grid.
    let s = road.sample(0.01, 10.0).expect("valid");
    assert_eq!(s.len(), 1001);
    for x in s.iter().step_by(97) {
        assert_eq!(x.heights_m, road.heights(x.t_s));
    }
}

/// Halving the grid step does not change the road's statistics, raw or enveloped: over
/// 400 roads of 300 m, the variance of every track (sampled every metre) and the left
/// track's structure function at a 0.5 m lag match for dx = 0.02 and 0.01 m, and the
/// theory: `sigma^2` and `2 sigma^2 (1 - exp(-2 pi n00 0.5 m))` for the raw road, the
/// integrals `int G sinc^4` and `2 int G sinc^4 (1 - cos(2 pi n 0.5 m))` of the shaped
/// PSD `G` for the enveloped one (0.2 m: 10 and 20 grid steps).
/// Statistical tolerance: about 4 standard errors (each variance pools ~ 400 x 10
/// correlation lengths: relative error 2.2 % -> 9 %; the structure function pools
/// 400 x 300 nearly independent increments: 0.4 % -> 2 %).
#[test]
fn statistics_do_not_depend_on_the_grid_step() {
    let n00 = 0.011;
    let gd = 256e-6;
    for envelope in [0.0, 0.2] {
        let (var_theory, d_theory) = if envelope == 0.0 {
            let sigma2 = track_sigma(gd, n00).powi(2);
            let d = 2.0 * sigma2 * (1.0 - (-2.0 * std::f64::consts::PI * n00 * 0.5).exp());
            (sigma2, d)
        } else {
            let var = integrate(&|n| shaped_psd(gd, n00, n) * envelope_psd_gain(envelope, n));
            let d = integrate(&|n| {
                let c = 1.0 - (2.0 * std::f64::consts::PI * n * 0.5).cos();
                2.0 * shaped_psd(gd, n00, n) * envelope_psd_gain(envelope, n) * c
            });
            (var, d)
        };
        let mut results = Vec::new();
        for dx in [0.02, 0.01] {
            let s = match spec(dx, CoherenceMode::PsdPreserving, RearDelay::Exact) {
                RoadSpec::Iso(iso) => RoadSpec::Iso(IsoSpec {
                    envelope_m: envelope,
                    ..iso
                }),
                other => other,
            };
            let mut var = [0.0; 4];
            let mut count = 0.0;
            let (mut d, mut d_count) = (0.0, 0.0);
            for seed in 0..400 {
                let road = Road::generate(&s, 15.0, L, 20.0, 10_000 + seed).expect("valid");
                for m in 0..300 {
                    let z = road.heights(m as f64 / 15.0);
                    for (v, zi) in var.iter_mut().zip(z) {
                        *v += zi * zi;
                    }
                    count += 1.0;
                    let z2 = road.heights((m as f64 + 0.5) / 15.0);
                    d += (z2[0] - z[0]).powi(2);
                    d_count += 1.0;
                }
            }
            let var = var.map(|v| v / count / var_theory);
            let d = d / d_count / d_theory;
            eprintln!(
                "envelope {envelope} dx {dx}: var / theory {var:?}, D(0.5 m) / theory {d:.4}"
            );
            for v in var {
                assert!(
                    (v - 1.0).abs() < 0.09,
                    "envelope {envelope} dx {dx}: variance ratio {v}"
                );
            }
            assert!(
                (d - 1.0).abs() < 0.02,
                "envelope {envelope} dx {dx}: structure function ratio {d}"
            );
            results.push((var, d));
        }
        for track in 0..4 {
            let (a, b) = (results[0].0[track], results[1].0[track]);
            assert!((a / b - 1.0).abs() < 0.12, "track {track}: {a} vs {b}");
        }
        assert!((results[0].1 / results[1].1 - 1.0).abs() < 0.03);
    }
}

/// `int_0^inf f(n) dn` by the trapezoid rule on a log grid from 1e-7 to 1e3 cycles/m.
fn integrate(f: &dyn Fn(f64) -> f64) -> f64 {
    let m = 200_000;
    let (lo, hi) = (1e-7f64.ln(), 1e3f64.ln());
    let h = (hi - lo) / m as f64;
    (0..=m)
        .map(|i| {
            let x = lo + h * i as f64;
            let w = if i == 0 || i == m { 0.5 } else { 1.0 };
            w * f(x.exp()) * x.exp() * h
        })
        .sum()
}
