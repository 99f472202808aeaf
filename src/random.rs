//! Counter-based random numbers.
//!
//! Every random decision in diffusor is a pure function of (seed, purpose, indices):
//! no generator state is shared between threads, so results are identical whatever
//! the thread count or the order in which rayon runs the work.

/// SplitMix64 finaliser: a fast, well-mixed bijection on `u64`.
#[inline]
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hashes a seed and a list of indices into one well-mixed `u64`.
#[inline]
pub fn hash(seed: u64, keys: &[u64]) -> u64 {
    keys.iter().fold(mix(seed), |h, &k| mix(h ^ k))
}

/// A uniform number in [0, 1) from the top 24 bits of a hash.
#[inline]
pub fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Two independent uniform numbers in [0, 1) for (seed, keys).
#[inline]
pub fn unit_pair(seed: u64, keys: &[u64]) -> (f32, f32) {
    let h = hash(seed, keys);
    (unit_f32(h), unit_f32(mix(h)))
}

/// [`unit_pair`] of keys `[k₁ … kₙ, last]` from `prefix` = `hash(seed,
/// [k₁ … kₙ])`: the same two numbers, for loops whose keys differ only in
/// the last one.
#[inline]
pub fn unit_pair_after(prefix: u64, last: u64) -> (f32, f32) {
    let h = mix(prefix ^ last);
    (unit_f32(h), unit_f32(mix(h)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hashed_prefix_gives_the_whole_keys_pair() {
        for k in 0..100u64 {
            let prefix = hash(3, &[k, 1, 7]);
            assert_eq!(
                unit_pair_after(prefix, k * 5),
                unit_pair(3, &[k, 1, 7, k * 5])
            );
        }
    }

    #[test]
    fn unit_values_stay_in_range_and_fill_it() {
        let mut lo = 1.0f32;
        let mut hi = 0.0f32;
        for i in 0..10_000 {
            let u = unit_f32(hash(7, &[i]));
            assert!((0.0..1.0).contains(&u));
            lo = lo.min(u);
            hi = hi.max(u);
        }
        assert!(lo < 0.001 && hi > 0.999);
    }

    #[test]
    fn hash_depends_on_every_key() {
        assert_ne!(hash(1, &[2, 3]), hash(1, &[3, 2]));
        assert_ne!(hash(1, &[2, 3]), hash(2, &[2, 3]));
    }
}
