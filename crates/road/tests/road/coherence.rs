//! The generated left/right coherence matches |G31| (PSD-preserving mode), and in paper
//! mode the right track's PSD is |G31|^2 times the left's.

use rollsweep_road::{
    CheckOptions, CheckReport, CoherenceMode, CoherenceQuantity, CoherenceSpec, IsoSpec, RoadSpec,
    TfCoefficients, check,
};

const WHEELBASE_M: f64 = 2.642;
const VX: f64 = 15.0;

fn run(coherence: CoherenceSpec, mode: CoherenceMode, n_seeds: u32) -> CheckReport {
    let spec = RoadSpec::Iso(IsoSpec {
        coherence,
        mode,
        ..IsoSpec::default()
    });
    // Roads of 120 s (1800 m), Welch segments of 2^15 samples (327.68 m, 21.8 s at
    // 15 m/s): bins every 0.046 Hz, octave bands centred 0.5 .. 32 Hz.
    let opts = CheckOptions {
        base_seed: 5000,
        n_seeds,
        segment_samples: Some(1 << 15),
    };
    check(&spec, VX, WHEELBASE_M, 120.0, &opts).expect("check runs")
}

fn profiles() -> [CoherenceSpec; 5] {
    // The fifth: a custom Butterworth high-pass at 3 Hz with 0.9 high-frequency gain.
    let wc = 2.0 * std::f64::consts::PI * 3.0;
    [
        CoherenceSpec::Coh1,
        CoherenceSpec::Coh2,
        CoherenceSpec::Coh3,
        CoherenceSpec::Coh4,
        CoherenceSpec::Custom(TfCoefficients {
            a2: 0.9 / (wc * wc),
            b0: 1.0,
            b1: std::f64::consts::SQRT_2 / wc,
            b2: 1.0 / (wc * wc),
            ..TfCoefficients::default()
        }),
    ]
}

/// 24 roads x 10 segments = 240 averages per bin: the coherence estimate's bias for a
/// true coherence near 0 is about sqrt(pi / (4 x 240)) = 0.06, below the 0.1 tolerance.
#[test]
fn psd_preserving_coherence_matches_g31() {
    for coh in profiles() {
        let r = run(coh, CoherenceMode::PsdPreserving, 24);
        assert_eq!(r.coherence_quantity, CoherenceQuantity::Coherence);
        let centres: Vec<f64> = r.coherence_bands.iter().map(|b| b.centre_hz).collect();
        assert!(
            centres.first().is_some_and(|&c| c <= 0.5)
                && centres.last().is_some_and(|&c| c >= 16.0),
            "{coh:?}: band centres {centres:?}"
        );
        for b in &r.coherence_bands {
            assert!(
                b.deviation.abs() < 0.1,
                "{coh:?}: {} Hz band: estimated {:.3} vs |G31| {:.3}",
                b.centre_hz,
                b.estimated,
                b.expected
            );
        }
        eprintln!(
            "{coh:?}: worst coherence deviation {:.3}",
            r.worst_coherence_deviation
        );
        // Both right tracks keep the ISO PSD.
        assert!(
            r.worst_psd_deviation_pct < 10.0,
            "{coh:?}: {:.1} %",
            r.worst_psd_deviation_pct
        );
    }
}

/// Paper mode: zg3 is a filtered copy of zg1, so the meaningful check is
/// PSD3 / PSD1 = |G31|^2 (within 10 %), band by band from 0.5 to 32 Hz.
#[test]
fn paper_mode_right_psd_is_g31_squared_times_left() {
    for coh in profiles() {
        let r = run(coh, CoherenceMode::Paper, 4);
        assert_eq!(r.coherence_quantity, CoherenceQuantity::PsdRatio);
        assert!(r.coherence_bands.len() >= 7, "{coh:?}");
        for b in &r.coherence_bands {
            assert!(
                b.deviation.abs() < 0.1,
                "{coh:?}: {} Hz band: PSD3/PSD1 {:.4} vs |G31|^2 {:.4}",
                b.centre_hz,
                b.estimated,
                b.expected
            );
        }
        eprintln!(
            "{coh:?} paper: worst ratio deviation {:.3}",
            r.worst_coherence_deviation
        );
    }
}
