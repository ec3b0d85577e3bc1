//! Rear tracks: exact delay line and the Pade filter (28)-(30).

use std::f64::consts::PI;

use rollsweep_road::{CoherenceMode, CrossSpectrum, IsoSpec, RearDelay, Road, RoadSpec};

fn iso(rear_delay: RearDelay) -> RoadSpec {
    RoadSpec::Iso(IsoSpec {
        mode: CoherenceMode::PsdPreserving,
        rear_delay,
        ..IsoSpec::default()
    })
}

fn raw_iso(rear_delay: RearDelay) -> RoadSpec {
    RoadSpec::Iso(IsoSpec {
        mode: CoherenceMode::PsdPreserving,
        rear_delay,
        envelope_m: 0.0,
        ..IsoSpec::default()
    })
}

/// Exact mode: zg2(t) = zg1(t - td) and zg4(t) = zg3(t - td), td = (a+b)/vx, for a
/// wheelbase that is a whole number of grid steps and two that are not, on the enveloped
/// (default) and the raw road; and on the raw road the rear track at a grid time is the
/// linear interpolation of the two front grid samples around distance s - L (checked by
/// hand from the grid).
#[test]
fn exact_rear_is_the_front_shifted_by_the_wheelbase() {
    let vx = 15.0;
    for (l, spec) in [
        (2.642, iso(RearDelay::Exact)),
        (2.6457, iso(RearDelay::Exact)),
        (2.0, iso(RearDelay::Exact)),
        (2.642, raw_iso(RearDelay::Exact)),
        (2.6457, raw_iso(RearDelay::Exact)),
        (2.0, raw_iso(RearDelay::Exact)),
    ] {
        let road = Road::generate(&spec, vx, l, 10.0, 11).expect("valid");
        let td = l / vx;
        assert_eq!(road.delay_s(), td);
        let scale = road.grid().expect("iso").tracks_m[0]
            .iter()
            .fold(0.0f64, |m, z| m.max(z.abs()));
        for k in 0..2000 {
            let t = 0.2 + k as f64 * 0.004_87;
            let now = road.heights(t);
            let before = road.heights(t - td);
            assert!(
                (now[1] - before[0]).abs() <= 1e-12 * scale,
                "L {l} t {t}: left"
            );
            assert!(
                (now[3] - before[2]).abs() <= 1e-12 * scale,
                "L {l} t {t}: right"
            );
        }
        let RoadSpec::Iso(p) = &spec else { panic!() };
        if p.envelope_m > 0.0 {
            continue;
        }
        // By hand from the grid: vehicle position s_k = k dx, rear at s_k - L.
        let g = road.grid().expect("iso");
        let dx = g.dx_m;
        let n = g.tracks_m[0].len();
        for k in [300usize, 1234, 3 * n / 5, n - 100] {
            let s = k as f64 * dx - l;
            let j = (s / dx).floor() as usize;
            let f = s / dx - j as f64;
            for (rear, front) in [(1, 0), (3, 2)] {
                let want = g.tracks_m[front][j] * (1.0 - f) + g.tracks_m[front][j + 1] * f;
                let got = g.tracks_m[rear][k];
                assert!(
                    (got - want).abs() <= 1e-9 * scale,
                    "L {l} k {k}: {got} vs {want}"
                );
            }
            if (l / dx - (l / dx).round()).abs() > 0.05 {
                assert!(
                    f > 0.01 && f < 0.99,
                    "L {l}: a fractional delay is exercised"
                );
            }
        }
    }
}

/// Pade mode: the rear track is the front track through the discrete Pade filter (29).
/// Its actual response relative to the exact delay, estimated from generated tracks of
/// the same seed as `S_{e,p} / S_{e,e}` (e: exact rear, p: Pade rear; estimating against
/// the exact rear rather than the front cancels the Welch leakage bias of a delay
/// estimate on this steep spectrum), has unit gain and zero phase within 0.01 rad for
/// `w td <= 1` (0.9 Hz at 15 m/s): the Pade phase matches `exp(-j w td)` there.
/// The front tracks are the same in both modes.
#[test]
fn pade_rear_has_the_delay_phase_at_low_frequency() {
    let (vx, l) = (15.0, 2.642);
    let td = l / vx;
    let mut cs = CrossSpectrum::new(1 << 14, 0.01).expect("valid");
    for seed in 0..6 {
        let exact = Road::generate(&iso(RearDelay::Exact), vx, l, 60.0, seed).expect("valid");
        let pade = Road::generate(&iso(RearDelay::Pade), vx, l, 60.0, seed).expect("valid");
        let (ge, gp) = (exact.grid().expect("iso"), pade.grid().expect("iso"));
        cs.add(&ge.tracks_m[1], &gp.tracks_m[1])
            .expect("same length");
    }
    let (see, sep) = (cs.psd_x(), cs.cross());
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for k in 1..cs.bins() {
        let f_hz = cs.frequency(k) * vx;
        let w_td = 2.0 * PI * f_hz * td;
        if w_td > 1.0 {
            break;
        }
        let (re, im) = (sep[k].0 / see[k], sep[k].1 / see[k]);
        let gain = re.hypot(im);
        assert!((gain - 1.0).abs() < 0.01, "{f_hz} Hz: gain {gain}");
        worst = worst.max(im.atan2(re).abs());
        checked += 1;
    }
    assert!(checked >= 8, "{checked} bins below w td = 1");
    assert!(worst < 0.01, "Pade phase error vs exact delay: {worst} rad");
    eprintln!("Pade phase error below w td = 1: {worst:.2e} rad");

    let pade = Road::generate(&iso(RearDelay::Pade), vx, l, 10.0, 3).expect("valid");
    let exact = Road::generate(&iso(RearDelay::Exact), vx, l, 10.0, 3).expect("valid");
    let (gp, ge) = (pade.grid().expect("iso"), exact.grid().expect("iso"));
    assert_eq!(gp.tracks_m[0], ge.tracks_m[0], "left front identical");
    let scale = ge.tracks_m[2].iter().fold(0.0f64, |m, z| m.max(z.abs()));
    for (a, b) in gp.tracks_m[2].iter().zip(&ge.tracks_m[2]) {
        assert!(
            (a - b).abs() <= 1e-9 * scale,
            "right front equal to rounding"
        );
    }
    // Beyond w td = 1 the Pade phase departs from the delay: at w td = 4 by ~0.9 rad.
    // (This documents why the exact line is the default.)
    let x: f64 = 4.0;
    let pade_phase = -2.0 * ((x / 2.0) / (1.0 - x * x / 12.0)).atan();
    assert!((pade_phase + x).abs() > 0.5);
}
