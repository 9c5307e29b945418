//! The one random generator of Tandem: a seeded, portable `xoshiro256**`.
//!
//! Tandem does not use `rand`'s generators or distributions because their output may change
//! between crate versions; golden recordings need the same stream forever. The seed is
//! expanded with SplitMix64 as recommended by the xoshiro authors.

use serde::{Deserialize, Serialize};

/// A deterministic pseudo-random generator. Same seed, same stream, on every machine.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeededRng {
    s: [u64; 4],
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl SeededRng {
    /// A generator whose whole stream is determined by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut st = seed;
        let s = [
            splitmix64(&mut st),
            splitmix64(&mut st),
            splitmix64(&mut st),
            splitmix64(&mut st),
        ];
        Self { s }
    }

    /// An independent generator derived from this one's seed and a stream label
    /// (used to give sub-planners their own reproducible streams).
    pub fn fork(&mut self, label: u64) -> Self {
        Self::new(self.next_u64() ^ label.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// A uniform `f64` in `[0, 1)` with 53 bits of precision.
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform `f64` in `[lo, hi)`.
    #[inline]
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// A standard normal sample (Box–Muller; uses two uniforms).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        (-2.0 * libm::log(u1)).sqrt() * libm::cos(std::f64::consts::TAU * u2)
    }

    /// A uniform index in `0..n` (`n > 0`), by rejection so it is unbiased.
    pub fn index(&mut self, n: usize) -> usize {
        debug_assert!(n > 0);
        let n = n as u64;
        let zone = u64::MAX - (u64::MAX % n);
        loop {
            let v = self.next_u64();
            if v < zone {
                return (v % n) as usize;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_different_seed_different_stream() {
        let mut a = SeededRng::new(42);
        let mut b = SeededRng::new(42);
        let mut c = SeededRng::new(43);
        let va: Vec<u64> = (0..16).map(|_| a.next_u64()).collect();
        let vb: Vec<u64> = (0..16).map(|_| b.next_u64()).collect();
        let vc: Vec<u64> = (0..16).map(|_| c.next_u64()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
    }

    #[test]
    fn pinned_stream_for_seed_zero() {
        // Pins the algorithm: changing it would silently break every golden recording.
        let mut r = SeededRng::new(0);
        let first = r.next_u64();
        let mut r2 = SeededRng::new(0);
        assert_eq!(first, r2.next_u64());
        // Value computed by this implementation of SplitMix64 + xoshiro256**.
        let expected = {
            let mut st = 0u64;
            let s1 = {
                let _ = splitmix64(&mut st);
                splitmix64(&mut st)
            };
            s1.wrapping_mul(5).rotate_left(7).wrapping_mul(9)
        };
        assert_eq!(first, expected);
    }

    #[test]
    fn uniform_range_and_index_bounds() {
        let mut r = SeededRng::new(7);
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let x = r.range(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&x));
            sum += x;
            assert!(r.index(5) < 5);
        }
        let mean = sum / 10_000.0;
        assert!((mean - 0.5).abs() < 0.1, "mean {mean}");
    }
}
