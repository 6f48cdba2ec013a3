//! Per-component random streams.
//!
//! Every component owns a generator seeded from `(master seed, component
//! name)` through a fixed hash (FNV-1a 64 of the UTF-8 name, mixed with the
//! master seed by SplitMix64), never through std's randomised hasher. Adding,
//! removing or reordering components therefore never changes another
//! component's noise, and the same seed gives bit-identical output.
//!
//! The generator is xoshiro256++ (`rand_xoshiro`); normal deviates come from
//! the ziggurat of `rand_distr::StandardNormal`. Versions are pinned by
//! `Cargo.lock`: bit-identity is promised for one build, not across upgrades
//! of those crates.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_distr::{Open01, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// FNV-1a, 64 bit: a fixed, platform-independent string hash.
pub const fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The 64-bit seed of component `name`'s stream under `master_seed`.
pub fn stream_seed(master_seed: u64, name: &str) -> u64 {
    splitmix64(master_seed ^ splitmix64(fnv1a64(name.as_bytes())))
}

/// One component's random stream.
#[derive(Debug, Clone)]
pub struct Stream {
    rng: Xoshiro256PlusPlus,
}

impl Stream {
    /// The stream of component `name` under `master_seed`.
    pub fn new(master_seed: u64, name: &str) -> Self {
        Stream { rng: Xoshiro256PlusPlus::seed_from_u64(stream_seed(master_seed, name)) }
    }

    /// A standard normal deviate.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    /// Three independent standard normal deviates.
    #[inline]
    pub fn normal3(&mut self) -> Vector3<f64> {
        let x = self.normal();
        let y = self.normal();
        let z = self.normal();
        Vector3::new(x, y, z)
    }

    /// Uniform in the open interval (0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        self.rng.sample(Open01)
    }

    /// Exponential deviate of the given mean.
    #[inline]
    pub fn exponential(&mut self, mean: f64) -> f64 {
        -mean * self.uniform().ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn streams_depend_on_name_and_seed_only() {
        let a1: Vec<f64> = { let mut s = Stream::new(7, "gyro"); (0..5).map(|_| s.normal()).collect() };
        let a2: Vec<f64> = { let mut s = Stream::new(7, "gyro"); (0..5).map(|_| s.normal()).collect() };
        let b: Vec<f64> = { let mut s = Stream::new(7, "star_tracker"); (0..5).map(|_| s.normal()).collect() };
        let c: Vec<f64> = { let mut s = Stream::new(8, "gyro"); (0..5).map(|_| s.normal()).collect() };
        assert_eq!(a1, a2);
        assert_ne!(a1, b);
        assert_ne!(a1, c);
    }
}
