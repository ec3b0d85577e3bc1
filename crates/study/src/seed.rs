//! Job seeds: a documented, stable function of (study seed, replicate, stream).
//!
//! ```text
//! mix(x)   = SplitMix64 finaliser: x += 0x9E3779B97F4A7C15;
//!            x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9;
//!            x = (x ^ (x >> 27)) * 0x94D049BB133111EB;
//!            x ^ (x >> 31)                                  (wrapping arithmetic)
//! seed(study, replicate, stream) = mix(study ^ mix(replicate ^ mix(stream))) & (2^63 - 1)
//! ```
//! The road seed uses stream [`ROAD_STREAM`]. A job's seed does not depend on its cell,
//! so replicate r sees the same road in every cell with the same road spec, speed,
//! wheelbase and duration (common random numbers), and adding a value to an axis
//! changes no existing job. Seeds keep 63 bits so that every job can be replayed with
//! `rollsweep simulate --seed` (TOML integers are signed 64-bit).
//! This mapping is part of the output format: changing it changes every stochastic result.

/// Stream of the road realisation.
pub const ROAD_STREAM: u64 = 0x524F_4144; // "ROAD"

/// SplitMix64's output function.
pub const fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The seed of `stream` for `replicate` of a study seeded `study`.
pub const fn job_seed(study: u64, replicate: u64, stream: u64) -> u64 {
    mix(study ^ mix(replicate ^ mix(stream))) & (u64::MAX >> 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinned_values() {
        // SplitMix64 reference: the first output of seed 0 is 0xE220A8397B1DCDAF.
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
        // Computed with an independent Python transcription of the formula in the docs.
        assert_eq!(
            job_seed(20130501, 0, ROAD_STREAM),
            8_877_295_407_500_511_231
        );
        assert_eq!(
            job_seed(20130501, 1, ROAD_STREAM),
            4_049_001_753_457_321_059
        );
    }

    #[test]
    fn replicates_and_studies_differ() {
        let s: std::collections::BTreeSet<u64> =
            (0..1000).map(|r| job_seed(7, r, ROAD_STREAM)).collect();
        assert_eq!(s.len(), 1000);
        assert_ne!(job_seed(7, 0, ROAD_STREAM), job_seed(8, 0, ROAD_STREAM));
    }
}
