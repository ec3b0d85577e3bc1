use super::*;

/// The first eight unscrambled points in dimensions 1..8, as Joe & Kuo's generator
/// (and scipy.stats.qmc.Sobol(scramble=False), which uses the same file) gives them.
#[test]
fn first_points_are_the_published_sequence() {
    #[rustfmt::skip]
    let published: [[f64; 8]; 8] = [
        [0.0; 8],
        [0.5; 8],
        [0.75, 0.25, 0.25, 0.25, 0.75, 0.75, 0.25, 0.75],
        [0.25, 0.75, 0.75, 0.75, 0.25, 0.25, 0.75, 0.25],
        [0.375, 0.375, 0.625, 0.875, 0.375, 0.125, 0.375, 0.875],
        [0.875, 0.875, 0.125, 0.375, 0.875, 0.625, 0.875, 0.375],
        [0.625, 0.125, 0.875, 0.625, 0.625, 0.875, 0.125, 0.125],
        [0.125, 0.625, 0.375, 0.125, 0.125, 0.375, 0.625, 0.625],
    ];
    for (i, row) in published.iter().enumerate() {
        for (d, &x) in row.iter().enumerate() {
            assert_eq!(
                f64::from(sobol_point(i as u64, d)) / 2f64.powi(32),
                x,
                "{i} {d}"
            );
        }
    }
}

/// Far points exercise the direction-number recurrence (bits beyond each s, up to the
/// degree-10 polynomial of dimension 128). Reference: scipy 1.17
/// `qmc.Sobol(d=128, scramble=False, bits=32)` fast-forwarded, times 2^32.
#[test]
fn far_points_match_the_reference_generator() {
    let dims = [0, 1, 7, 63, 127];
    let reference: [(u64, [u32; 5]); 3] = [
        (
            1000,
            [943718400, 415236096, 3862953984, 1916796928, 2336227328],
        ),
        (
            123456,
            [113803264, 784891904, 1993113600, 4089413632, 2489417728],
        ),
        (
            (1 << 20) + 7,
            [536877056, 3623909376, 3052640256, 1467090944, 1939707904],
        ),
    ];
    for (i, want) in reference {
        for (d, w) in dims.iter().zip(want) {
            assert_eq!(sobol_point(i, *d), w, "point {i} dim {d}");
        }
    }
}

/// Every elementary interval of volume 2^-m of the first two dimensions holds exactly
/// one of the first 2^m points (they form a (0, m, 2)-net), and every dimension alone is
/// a (0, m, 1)-net; Owen scrambling keeps both (it permutes elementary intervals).
#[test]
fn unscrambled_and_scrambled_points_are_nets() {
    let m = 10;
    let n = 1u64 << m;
    for scramble in [None, Some(20130501u64), Some(7)] {
        let coord = |i: u64, d: usize| {
            let x = sobol_point(i, d);
            scramble.map_or(x, |s| owen_scramble(x, dim_seed(s, d)))
        };
        for a in 0..=m {
            let mut boxes = vec![0u32; n as usize];
            for i in 0..n {
                let x = u64::from(coord(i, 0)) >> (32 - a);
                let y = u64::from(coord(i, 1)) >> (32 - (m - a));
                boxes[((x << (m - a)) | y) as usize] += 1;
            }
            assert!(boxes.iter().all(|&c| c == 1), "{scramble:?} a = {a}");
        }
        for d in 0..SOBOL_MAX_DIM {
            let mut strata = vec![false; n as usize];
            for i in 0..n {
                strata[(coord(i, d) >> (32 - m)) as usize] = true;
            }
            assert!(strata.iter().all(|&s| s), "{scramble:?} dim {d}");
        }
    }
}

/// Centred L2 discrepancy squared (Hickernell 1998, eq. 5.1b) of `points`.
fn centred_discrepancy2(points: &[Vec<f64>]) -> f64 {
    let n = points.len() as f64;
    let d = points[0].len() as i32;
    let single: f64 = points
        .iter()
        .map(|p| {
            p.iter()
                .map(|&x| {
                    let a = (x - 0.5).abs();
                    1.0 + 0.5 * a - 0.5 * a * a
                })
                .product::<f64>()
        })
        .sum();
    let mut pairs = 0.0;
    for p in points {
        for q in points {
            pairs += p
                .iter()
                .zip(q)
                .map(|(&x, &y)| {
                    1.0 + 0.5 * (x - 0.5).abs() + 0.5 * (y - 0.5).abs() - 0.5 * (x - y).abs()
                })
                .product::<f64>();
        }
    }
    (13.0f64 / 12.0).powi(d) - 2.0 / n * single + pairs / (n * n)
}

/// E[CD^2] of n independent uniform points in d dimensions:
/// ((5/4)^d - (13/12)^d) / n (the kernel's mean on the diagonal minus its mean).
fn random_expectation(n: usize, d: i32) -> f64 {
    (1.25f64.powi(d) - (13.0f64 / 12.0).powi(d)) / n as f64
}

/// The discrepancy code itself against the closed-form expectation for random points:
/// the mean of 200 sets of 64 points in 4 dimensions within 10 % (the CD^2 of one set
/// has a coefficient of variation of about 0.6, so the mean's is about 0.04).
#[test]
fn discrepancy_of_random_points_has_its_expectation() {
    let (n, d, sets) = (64, 4, 200);
    let mean = (0..sets)
        .map(|s| {
            let pts: Vec<Vec<f64>> = (0..n)
                .map(|i| (0..d).map(|k| random_unit(s, i, k)).collect())
                .collect();
            centred_discrepancy2(&pts)
        })
        .sum::<f64>()
        / sets as f64;
    let want = random_expectation(n as usize, d as i32);
    assert!((mean / want - 1.0).abs() < 0.1, "{mean} vs {want}");
}

/// A scrambled Sobol' set of 1024 points in 8 dimensions is far more uniform than
/// random points: its CD^2 is below a tenth of the random expectation (scrambled nets
/// converge like n^-3 (log n)^(d-1) against n^-1 for random points),
/// and a Latin hypercube is no worse than twice the random expectation.
#[test]
fn scrambled_sobol_beats_random_discrepancy() {
    let (n, d) = (1024usize, 8usize);
    let want = random_expectation(n, d as i32);
    for seed in [1u64, 20130501] {
        let pts: Vec<Vec<f64>> = (0..n as u64)
            .map(|i| (0..d).map(|k| scrambled_sobol(seed, i, k)).collect())
            .collect();
        let cd2 = centred_discrepancy2(&pts);
        assert!(cd2 < 0.1 * want, "seed {seed}: {cd2} vs random {want}");
    }
    let lhs = LatinHypercube::new(3, n as u64, d);
    let pts: Vec<Vec<f64>> = (0..n as u64)
        .map(|i| (0..d).map(|k| lhs.point(i, k)).collect())
        .collect();
    assert!(centred_discrepancy2(&pts) < 2.0 * want);
}

#[test]
fn scrambled_points_are_deterministic_open_and_seed_dependent() {
    let a = scrambled_sobol(5, 17, 3);
    assert_eq!(a, scrambled_sobol(5, 17, 3));
    assert_ne!(a, scrambled_sobol(6, 17, 3));
    for i in 0..4096 {
        let x = scrambled_sobol(9, i, 0);
        assert!(x > 0.0 && x < 1.0);
    }
}

#[test]
fn latin_hypercube_has_one_point_per_stratum() {
    let n = 97;
    let lhs = LatinHypercube::new(11, n, 5);
    for d in 0..5 {
        let mut seen = vec![false; n as usize];
        for i in 0..n {
            let x = lhs.point(i, d);
            assert!(x > 0.0 && x < 1.0);
            seen[(x * n as f64) as usize] = true;
        }
        assert!(seen.iter().all(|&s| s), "dim {d}");
    }
}

#[test]
fn morris_trajectories_move_each_coordinate_once_by_delta_on_the_grid() {
    for levels in [4u32, 6] {
        let delta = morris_delta(levels);
        let step = 1.0 / f64::from(levels - 1);
        for t in morris_trajectories(3, 10, 40, 7, levels) {
            assert_eq!(t.points.len(), 8);
            let mut moved = t.moved.clone();
            moved.sort_unstable();
            assert_eq!(moved, (0..7).collect::<Vec<_>>());
            for (s, &i) in t.moved.iter().enumerate() {
                let (p, q) = (&t.points[s], &t.points[s + 1]);
                for k in 0..7 {
                    let on_grid = (q[k] / step - (q[k] / step).round()).abs() < 1e-9;
                    assert!(on_grid && (0.0..=1.0).contains(&q[k]));
                    let change = (q[k] - p[k]).abs();
                    let want = if k == i { delta } else { 0.0 };
                    assert!((change - want).abs() < 1e-12);
                }
            }
        }
    }
}

/// Campolongo's selection spreads the trajectories more than the first r of the pool.
#[test]
fn campolongo_selection_increases_the_spread() {
    let objective = |ts: &[Trajectory]| {
        let mut s = 0.0;
        for i in 0..ts.len() {
            for j in i + 1..ts.len() {
                s += spread(&ts[i], &ts[j]).powi(2);
            }
        }
        s
    };
    let plain = morris_trajectories(4, 8, 0, 6, 4);
    let chosen = morris_trajectories(4, 8, 64, 6, 4);
    assert!(objective(&chosen) > objective(&plain));
}
