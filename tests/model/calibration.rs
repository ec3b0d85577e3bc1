//! The shipped tyre data re-derive from code: the Table 2 fit and the grip calibration.

use rollsweep_model::Case;
use rollsweep_model::calibrate::{
    TABLE6_REFERENCE_PEAK_RCF1N, build_presets, calibrate_grip, presets_toml, shipped_grip_scale,
};
use rollsweep_model::tyre::PRESETS_TOML;

#[test]
fn reference_case_reproduces_table6_within_one_percent() {
    let peak = Case::default()
        .resolve()
        .unwrap()
        .run_flat(&mut ())
        .summary
        .peak_rcf1n;
    assert!(
        (peak / TABLE6_REFERENCE_PEAK_RCF1N - 1.0).abs() < 0.01,
        "peak RCF1n {peak}"
    );
}

#[test]
fn calibration_rederives_the_shipped_tyre_file() {
    let cal = calibrate_grip(&Case::default(), TABLE6_REFERENCE_PEAK_RCF1N).unwrap();
    assert!(
        (cal.grip_scale - shipped_grip_scale()).abs() < 2e-6,
        "{} vs shipped {}",
        cal.grip_scale,
        shipped_grip_scale()
    );
    // The Table 2 tyre alone saturates well below the paper's value (the known gap).
    assert!(cal.peak_rcf1n_table2 < 0.68, "{}", cal.peak_rcf1n_table2);
    assert_eq!(
        presets_toml(&build_presets(cal.grip_scale)),
        PRESETS_TOML,
        "run `rollsweep calibrate --write`"
    );
}
