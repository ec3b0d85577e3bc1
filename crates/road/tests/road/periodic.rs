//! Periodic road (22)-(25).

use std::f64::consts::PI;

use rollsweep_road::{PeriodicRear, PeriodicSpec, Road, RoadSpec};

fn periodic(phase_deg: f64, rear: PeriodicRear) -> RoadSpec {
    RoadSpec::Periodic(PeriodicSpec {
        amplitude_m: 0.03,
        wavelength_m: Some(12.0),
        frequency_hz: None,
        phase_deg,
        road_phase_deg: 25.0,
        rear,
    })
}

/// (25): the left/right difference has amplitude 2 G0 |sin(sigma/2)|.
#[test]
fn left_right_difference_amplitude() {
    let vx = 15.0;
    for sigma in [0.0, 30.0, 90.0, 135.0, 180.0, 270.0, -60.0] {
        let road = Road::generate(&periodic(sigma, PeriodicRear::InPhase), vx, 2.642, 10.0, 0)
            .expect("valid");
        // f = vx / lambda = 1.25 Hz; sample 4 periods finely.
        let dt = 1e-4;
        let peak = (0..32_000)
            .map(|k| {
                let z = road.heights(k as f64 * dt);
                (z[0] - z[2]).abs()
            })
            .fold(0.0f64, f64::max);
        let want = 2.0 * 0.03 * (sigma.to_radians() / 2.0).sin().abs();
        assert!(
            (peak - want).abs() < 1e-6,
            "sigma {sigma}: {peak} vs {want}"
        );
    }
}

#[test]
fn frequency_phase_and_rear_tyres() {
    let (vx, l) = (15.0, 2.642);
    let road =
        Road::generate(&periodic(90.0, PeriodicRear::InPhase), vx, l, 10.0, 0).expect("valid");
    let f = vx / 12.0;
    for k in 0..500 {
        let t = k as f64 * 0.0137;
        let z = road.heights(t);
        // Right: G0 sin(2 pi f t + psi0); left lags by sigma.
        let right = 0.03 * (2.0 * PI * f * t + 25f64.to_radians()).sin();
        let left = 0.03 * (2.0 * PI * f * t + 25f64.to_radians() - PI / 2.0).sin();
        assert!((z[2] - right).abs() < 1e-12 && (z[0] - left).abs() < 1e-12);
        // In phase: rear = front (the paper's assumption).
        assert_eq!((z[1], z[3]), (z[0], z[2]));
    }
    let delayed = Road::generate(
        &periodic(90.0, PeriodicRear::WheelbaseDelay),
        vx,
        l,
        10.0,
        0,
    )
    .expect("valid");
    let td = l / vx;
    for k in 0..500 {
        let t = 0.5 + k as f64 * 0.0137;
        let (now, before) = (delayed.heights(t), delayed.heights(t - td));
        assert!((now[1] - before[0]).abs() < 1e-12 && (now[3] - before[2]).abs() < 1e-12);
    }
    // A frequency given directly does not depend on the speed.
    let by_freq = RoadSpec::Periodic(PeriodicSpec {
        amplitude_m: 0.01,
        wavelength_m: None,
        frequency_hz: Some(2.0),
        phase_deg: 0.0,
        road_phase_deg: 0.0,
        rear: PeriodicRear::InPhase,
    });
    for vx in [10.0, 25.0] {
        let r = Road::generate(&by_freq, vx, l, 5.0, 0).expect("valid");
        assert!(
            (r.heights(0.125)[0] - 0.01).abs() < 1e-15,
            "quarter period of 2 Hz"
        );
    }
}

#[test]
fn flat_road_is_zero() {
    let road = Road::generate(&RoadSpec::None, 15.0, 2.642, 10.0, 1).expect("valid");
    assert_eq!(road.heights(3.0), [0.0; 4]);
    assert!(road.grid().is_none());
    assert_eq!(Road::flat().heights(-1.0), [0.0; 4]);
    let s = road.sample(0.5, 2.0).expect("valid");
    assert_eq!(s.len(), 5);
    assert!(s.iter().all(|x| x.heights_m == [0.0; 4]));
}
