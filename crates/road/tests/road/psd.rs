//! Each track's PSD follows the ISO 8608 line, times the tyre envelope's PSD gain
//! (psd_preserving mode, all four tracks).

use rollsweep_road::{
    CheckOptions, CoherenceMode, CoherenceSpec, Cutoff, IsoClass, IsoSpec, RearDelay, Road,
    RoadSpec, check, envelope_psd_gain,
};

const WHEELBASE_M: f64 = 1.178 + 1.464;

/// Averaged over 16 roads of 900 m (320 Hann segments of 81.92 m per track), every
/// octave band from 0.078 cycles/m up is within 10 % of the expected PSD for every
/// track: the ISO line Gd(n0) (n/n0)^-2 for the raw road (envelope_m = 0, 7 octaves to
/// 10 cycles/m), the ISO line times the envelope's PSD gain sinc^4(pi n a) for the
/// default 0.2 m envelope (6 octaves, to its first zero at 5 cycles/m). A spatial cut-off
/// of 0.011 cycles/m keeps the lowest band (7 x n00) short; the temporal cut-off is
/// tested below. Statistical error of a band: about 2-3 % (1 sigma).
#[test]
fn psd_of_every_track_matches_the_iso_line() {
    let cases = [
        (IsoClass::A, 15.0, CoherenceSpec::Coh3, RearDelay::Exact),
        (IsoClass::A, 25.0, CoherenceSpec::Coh2, RearDelay::Pade),
        (IsoClass::C, 15.0, CoherenceSpec::Coh1, RearDelay::Exact),
        (IsoClass::C, 25.0, CoherenceSpec::Coh4, RearDelay::Exact),
        (IsoClass::E, 15.0, CoherenceSpec::Coh2, RearDelay::Pade),
        (IsoClass::E, 25.0, CoherenceSpec::Coh3, RearDelay::Exact),
    ];
    for (envelope, top, n_bands) in [(0.0, 10.0, 7), (0.2, 5.0, 6)] {
        for (class, vx, coherence, rear_delay) in cases {
            let spec = RoadSpec::Iso(IsoSpec {
                class,
                cutoff: Cutoff::SpatialCpm(0.011),
                coherence,
                mode: CoherenceMode::PsdPreserving,
                rear_delay,
                envelope_m: envelope,
                ..IsoSpec::default()
            });
            let duration = 900.0 / vx;
            let opts = CheckOptions {
                base_seed: 1000,
                n_seeds: 16,
                segment_samples: Some(8192),
            };
            let r = check(&spec, vx, WHEELBASE_M, duration, &opts).expect("check runs");
            let tag =
                format!("{class:?} {vx} m/s {coherence:?} {rear_delay:?} envelope {envelope}");
            assert_eq!(r.envelope_m, envelope);
            let first = &r.psd_bands[0];
            let last = &r.psd_bands[r.psd_bands.len() - 1];
            assert!(
                first.lo_cpm < 0.08 && (last.hi_cpm - top).abs() < 1e-9,
                "{tag}: bands"
            );
            assert_eq!(r.psd_bands.len(), n_bands, "{tag}: octaves");
            for b in &r.psd_bands {
                let gain = envelope_psd_gain(envelope, b.centre_cpm);
                assert_eq!(b.envelope_gain_at_centre, gain);
                assert_eq!(b.expected_at_centre_m3, b.iso_at_centre_m3 * gain);
                for (track, d) in b.deviation_pct.iter().enumerate() {
                    assert!(
                        d.abs() < 10.0,
                        "{tag}: track {} band {:.3}-{:.3} cpm deviates {d:.1} %",
                        track + 1,
                        b.lo_cpm,
                        b.hi_cpm
                    );
                }
            }
            eprintln!(
                "{tag}: worst {:.2} %; top band {:.2}-{:.2} cpm: expected {:.3e} m^3 at the centre (ISO x {:.3}), deviations {:?} %",
                r.worst_psd_deviation_pct,
                last.lo_cpm,
                last.hi_cpm,
                last.expected_at_centre_m3,
                last.envelope_gain_at_centre,
                last.deviation_pct.map(|d| (d * 100.0).round() / 100.0)
            );
            assert!(r.worst_psd_deviation_pct < 10.0);
        }
    }
}

/// The paper's temporal cut-off f0 maps to the spatial n00 = f0 / vx: the road generated
/// with `temporal_hz = f0` at speed vx is the road generated with `spatial_cpm = f0/vx`.
#[test]
fn temporal_cutoff_maps_to_spatial() {
    for vx in [15.0, 25.0] {
        let f0 = 0.01;
        assert_eq!(Cutoff::TemporalHz(f0).spatial_cpm(vx), f0 / vx);
        assert_eq!(Cutoff::SpatialCpm(0.011).spatial_cpm(vx), 0.011);
        let mk = |cutoff| {
            RoadSpec::Iso(IsoSpec {
                cutoff,
                mode: CoherenceMode::PsdPreserving,
                ..IsoSpec::default()
            })
        };
        let a = Road::generate(&mk(Cutoff::TemporalHz(f0)), vx, WHEELBASE_M, 5.0, 9)
            .expect("valid")
            .grid()
            .expect("iso");
        let b = Road::generate(&mk(Cutoff::SpatialCpm(f0 / vx)), vx, WHEELBASE_M, 5.0, 9)
            .expect("valid")
            .grid()
            .expect("iso");
        assert_eq!(
            a,
            b,
            "temporal {f0} Hz at {vx} m/s = spatial {} cpm",
            f0 / vx
        );
        let c = Road::generate(&mk(Cutoff::SpatialCpm(0.011)), vx, WHEELBASE_M, 5.0, 9)
            .expect("valid")
            .grid()
            .expect("iso");
        assert_ne!(a, c);
    }
    // And the check reports the mapped cut-off.
    let spec = RoadSpec::Iso(IsoSpec::default());
    let opts = CheckOptions {
        base_seed: 0,
        n_seeds: 2,
        segment_samples: Some(4096),
    };
    let r = check(&spec, 15.0, WHEELBASE_M, 20.0, &opts).expect("check runs");
    assert_eq!(r.cutoff_cpm, 0.01 / 15.0);
}

/// With the paper's temporal cut-off (0.01 Hz, the default) the shaped PSD is flat below
/// n00 = f0/vx; the PSD still follows the ISO line from 5 n00 up.
#[test]
fn psd_with_the_papers_temporal_cutoff() {
    let spec = RoadSpec::Iso(IsoSpec {
        class: IsoClass::D,
        mode: CoherenceMode::PsdPreserving,
        ..IsoSpec::default()
    });
    let opts = CheckOptions {
        base_seed: 77,
        n_seeds: 12,
        segment_samples: Some(16384),
    };
    let r = check(&spec, 15.0, WHEELBASE_M, 120.0, &opts).expect("check runs");
    assert!(r.psd_bands[0].lo_cpm < 0.04 + 1e-12, "{:?}", r.psd_bands[0]);
    eprintln!("temporal cut-off: worst {:.2} %", r.worst_psd_deviation_pct);
    assert!(r.worst_psd_deviation_pct < 10.0, "{:#?}", r.psd_bands);
}
