//! Deterministic random streams for data-parallel work.
//!
//! A stream is keyed by (run seed, tick, purpose, chunk) and never by thread, so a
//! particle's noise is the same whatever the number of threads: chunks have a fixed
//! size, and each chunk's generator is seeded by hashing its key with SplitMix64
//! (Steele et al. 2014), the seeding function the xoshiro authors recommend.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Particles per chunk of parallel work (fixed, independent of the thread count).
pub const CHUNK: usize = 512;

/// One step of SplitMix64.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator for one chunk of one purpose at one tick.
pub fn stream(seed: u64, tick: u64, purpose: u64, chunk: u64) -> Xoshiro256PlusPlus {
    let k = splitmix64(splitmix64(splitmix64(seed ^ 0xB07_1AB) ^ tick) ^ purpose.rotate_left(32))
        ^ chunk;
    Xoshiro256PlusPlus::seed_from_u64(splitmix64(k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_by_key_and_repeat_by_key() {
        let a: u64 = stream(1, 2, 3, 4).random();
        assert_eq!(a, stream(1, 2, 3, 4).random::<u64>());
        assert_ne!(a, stream(1, 2, 3, 5).random::<u64>());
        assert_ne!(a, stream(1, 3, 3, 4).random::<u64>());
        assert_ne!(a, stream(2, 2, 3, 4).random::<u64>());
    }
}
