//! The road as a pure function of its vector of standard normals.

use rollsweep_road::{
    CoherenceMode, CoherenceSpec, IsoSpec, Noise, PeriodicRear, PeriodicSpec, RearDelay, Road,
    RoadError, RoadSpec,
};

const L: f64 = 2.642;

fn iso(mode: CoherenceMode, rear_delay: RearDelay, envelope_m: f64) -> RoadSpec {
    RoadSpec::Iso(IsoSpec {
        coherence: CoherenceSpec::Coh3,
        mode,
        rear_delay,
        envelope_m,
        ..IsoSpec::default()
    })
}

/// Every combination of the generator's branches (second chain, Pade filters, envelope).
fn specs() -> Vec<RoadSpec> {
    let mut v = Vec::new();
    for mode in [CoherenceMode::Paper, CoherenceMode::PsdPreserving] {
        for delay in [RearDelay::Exact, RearDelay::Pade] {
            for envelope in [0.0, 0.2] {
                v.push(iso(mode, delay, envelope));
            }
        }
    }
    v
}

fn heights(road: &Road) -> Vec<[f64; 4]> {
    (0..2000)
        .map(|k| road.heights(-0.3 + k as f64 * 1.7e-3))
        .collect()
}

/// The seeded road equals the road of the seed's own deviates, bit for bit: crude Monte
/// Carlo is unchanged, and the vector's layout is the order the generator reads.
#[test]
fn seeded_road_is_the_road_of_its_noise_vector() {
    for s in specs() {
        let (vx, t) = (17.0, 3.0);
        let u = Road::seed_noise(&s, vx, L, t, 99).unwrap();
        assert_eq!(u.len(), Road::noise_dimension(&s, vx, L, t).unwrap());
        let seeded = Road::generate(&s, vx, L, t, 99).unwrap();
        let from_u = Road::generate_from(&s, vx, L, t, Noise::Vector(&u)).unwrap();
        assert_eq!(seeded.grid(), from_u.grid(), "{s:?}");
        // Rear tracks (interpolated or Pade-filtered) and the between-grid reads too.
        let (a, b) = (heights(&seeded), heights(&from_u));
        assert!(
            a.iter()
                .zip(&b)
                .all(|(x, y)| x.map(f64::to_bits) == y.map(f64::to_bits))
        );
    }
}

/// The road is linear in its noise (AR(1), filters and the stationary start all are),
/// and IEEE negation is exact: `road(-u) = -road(u)` bit for bit. So every part of every
/// track is driven by `u` and nothing else.
#[test]
fn road_is_odd_in_its_noise() {
    for s in specs() {
        let u = Road::seed_noise(&s, 15.0, L, 2.0, 5).unwrap();
        let neg: Vec<f64> = u.iter().map(|x| -x).collect();
        let a = Road::generate_from(&s, 15.0, L, 2.0, Noise::Vector(&u)).unwrap();
        let b = Road::generate_from(&s, 15.0, L, 2.0, Noise::Vector(&neg)).unwrap();
        for (x, y) in heights(&a).iter().zip(&heights(&b)) {
            assert_eq!(x.map(|v| (-v).to_bits()), y.map(f64::to_bits), "{s:?}");
        }
    }
}

/// Dimension: one deviate per raw grid sample and track stream, plus the filter states;
/// a vector of another length is refused; deterministic roads have none.
#[test]
fn noise_dimension_and_length_check() {
    let paper = iso(CoherenceMode::Paper, RearDelay::Exact, 0.0);
    let psd = iso(CoherenceMode::PsdPreserving, RearDelay::Exact, 0.0);
    let (np, nq) = (
        Road::noise_dimension(&paper, 20.0, L, 5.0).unwrap(),
        Road::noise_dimension(&psd, 20.0, L, 5.0).unwrap(),
    );
    // Grid: ceil(L / dx) + ceil(vx T / dx) + 2 samples; a few filter states on top.
    let dx = IsoSpec::default().grid_dx_m;
    let grid = (L / dx).ceil() as usize + (20.0 * 5.0 / dx).ceil() as usize + 2;
    assert!(np > grid && np < grid + 8, "paper {np} vs grid {grid}");
    assert!(nq > 2 * grid && nq < 2 * grid + 16, "psd-preserving {nq}");
    let short = vec![0.0; np - 1];
    let e = Road::generate_from(&paper, 20.0, L, 5.0, Noise::Vector(&short)).unwrap_err();
    assert!(
        matches!(e, RoadError::NoiseLength { len, dimension } if len == np - 1 && dimension == np)
    );
    let periodic = RoadSpec::Periodic(PeriodicSpec {
        amplitude_m: 0.03,
        wavelength_m: Some(12.0),
        frequency_hz: None,
        phase_deg: 90.0,
        road_phase_deg: 0.0,
        rear: PeriodicRear::InPhase,
    });
    assert_eq!(Road::noise_dimension(&periodic, 20.0, L, 5.0).unwrap(), 0);
    assert_eq!(
        Road::noise_dimension(&RoadSpec::None, 20.0, L, 5.0).unwrap(),
        0
    );
}
