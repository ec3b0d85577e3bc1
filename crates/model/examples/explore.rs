//! Scratch: regenerates data/tyres.toml (the CLI's `calibrate --write` does the same).
use rollsweep_model::calibrate::*;
use rollsweep_model::*;
fn main() {
    let cal = calibrate_grip(&Case::default(), TABLE6_REFERENCE_PEAK_RCF1N).unwrap();
    println!("{cal:?}");
    std::fs::write("crates/model/data/tyres.toml", presets_toml(&build_presets(cal.grip_scale))).unwrap();
}
