//! The shipped calibration re-derives from code: the Table 2 fits, the joint fit of the
//! grip scale and the fishhook's SIS multiplier and rate, and the two generated data files.

use rollsweep_model::Case;
use rollsweep_model::calibrate::{
    CALIBRATION_TOML, CalibrationFile, Knob, TARGETS, build_presets, calibrate, presets_toml,
    shipped, shipped_grip_scale,
};
use rollsweep_model::tyre::{PRESETS_TOML, preset};

#[test]
fn the_joint_fit_rederives_the_shipped_files() {
    let cal = calibrate(
        &Case::default(),
        &[Knob::GripScale, Knob::SisMultiplier, Knob::FishhookRate],
    )
    .unwrap();
    let file = CalibrationFile::from_calibration(&cal);
    assert_eq!(
        file.to_toml(),
        CALIBRATION_TOML,
        "run `rollsweep calibrate --write crates/model/data`"
    );
    assert_eq!(
        presets_toml(&build_presets(file.params.grip_scale)),
        PRESETS_TOML,
        "run `rollsweep calibrate --write crates/model/data`"
    );
    // The fit is an improvement on Table 2 with NHTSA's multiplier, by a wide margin.
    assert!(
        cal.cost < 0.5 * cal.cost_uncalibrated,
        "{} vs {}",
        cal.cost,
        cal.cost_uncalibrated
    );
    assert_eq!(cal.residuals.len(), TARGETS.len());
    // Every published no-road figure within a weighted residual of 1 (1 % of its value,
    // 0.144 s for the peak time).
    for r in &cal.residuals {
        assert!(
            r.weighted.abs() < 1.0,
            "{}: {}",
            r.target.figure,
            r.weighted
        );
    }
}

#[test]
fn a_fishhook_rate_is_a_steering_ratio() {
    // Only the road-wheel rate and amplitude enter the fishhook: rate R at ratio 16 is
    // rate 720 at ratio 720 x 16 / R, so fitting the ratio instead finds the same
    // manoeuvre (the SIS test's road-wheel rate differs slightly, hence the tolerance).
    let by_rate = shipped();
    let by_ratio = calibrate(
        &Case::default(),
        &[Knob::GripScale, Knob::SisMultiplier, Knob::SteeringRatio],
    )
    .unwrap();
    let want_ratio = 720.0 * 16.0 / by_rate.params.fishhook_rate_dps;
    assert!(
        (by_ratio.params.steering_ratio / want_ratio - 1.0).abs() < 0.01,
        "{} vs {want_ratio}",
        by_ratio.params.steering_ratio
    );
    assert!((by_ratio.params.grip_scale / by_rate.params.grip_scale - 1.0).abs() < 0.01);
}

#[test]
fn the_shipped_defaults_are_the_fit() {
    // Tyre A and B carry the same grip scale (one rule), and the default fishhook the
    // fitted multiplier: the reference case reproduces the record's predictions.
    let s = shipped();
    assert_eq!(shipped_grip_scale(), s.params.grip_scale);
    assert_eq!(preset("B").unwrap().grip_scale, s.params.grip_scale);
    assert_eq!(preset("A-table2").unwrap().grip_scale, 1.0);
    assert_eq!(preset("B-table2").unwrap().grip_scale, 1.0);
    let r = Case::default().resolve().unwrap();
    let summary = r.run_flat(&mut ()).summary;
    assert!((r.amplitude_deg - s.amplitude_deg).abs() < 1e-3);
    let peak = s.target.iter().find(|t| t.figure == "peak_rcf1n").unwrap();
    assert!((summary.peak_rcf1n - peak.predicted).abs() < 1e-4);
    // Table 6's reference value is met within the report's 1 % "matches" tolerance.
    assert!(
        (summary.peak_rcf1n / 0.7227 - 1.0).abs() < 0.01,
        "{}",
        summary.peak_rcf1n
    );
}
