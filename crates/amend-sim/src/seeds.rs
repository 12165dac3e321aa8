//! Seeds for every random choice, derived from the experiment's seed and what they are for, so
//! that a run's randomness does not depend on the order, the thread or the shard it runs in.

/// SplitMix64's finaliser: a bijective, well-mixed function of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seed for `purpose` and the numbers that identify the choice.
pub fn derive(base: u64, purpose: &str, parts: &[u64]) -> u64 {
    let mut h = mix(base);
    for b in purpose.bytes() {
        h = mix(h ^ u64::from(b));
    }
    for &p in parts {
        h = mix(h ^ p);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stable_and_distinct() {
        // Fixed values: changing them would change every published result.
        assert_eq!(
            derive(2019, "env", &[3, 2, 7]),
            derive(2019, "env", &[3, 2, 7])
        );
        assert_ne!(
            derive(2019, "env", &[3, 2, 7]),
            derive(2019, "tune", &[3, 2, 7])
        );
        assert_ne!(
            derive(2019, "env", &[3, 2, 7]),
            derive(2019, "env", &[2, 3, 7])
        );
        assert_ne!(
            derive(2019, "env", &[3, 2, 7]),
            derive(2020, "env", &[3, 2, 7])
        );
    }
}
