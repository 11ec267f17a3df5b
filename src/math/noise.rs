//! MPPI's seeded Gaussian perturbations: one random stream per rollout and tick.
//!
//! Rollout n of tick k draws its perturbations from a SplitMix64 generator started at
//! `mix(mix(mix(seed) ^ k) ^ n)` (Steele, Lea and Flood's 64-bit mixer), turned into standard
//! normals by `rand_distr`'s ziggurat. A rollout's draws thus depend only on (seed, tick,
//! rollout), not on the order the rollouts are evaluated in: chunks and worker threads give
//! the same commands bit for bit. SplitMix64 passes BigCrush, is one add and two multiplies per
//! 64-bit word, and needs no state beyond one `u64`, so starting a stream per rollout is free.
//! (It replaced one PCG64 stream per controller: with the ziggurat, 1,200 draws fell from
//! about 3.8 us to about 2 us on the bench machine, and the streams can be split over threads.)

use std::convert::Infallible;

use rand::TryRng;

/// The golden-ratio increment of SplitMix64.
pub const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 output function (a bijection of u64 with good avalanche).
#[inline(always)]
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64 (Steele, Lea and Flood 2014): state += gamma, output mix(state).
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose first output is `mix(state + gamma)`.
    pub fn new(state: u64) -> Self {
        Self { state }
    }

    #[inline(always)]
    fn next(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }
}

impl TryRng for SplitMix64 {
    type Error = Infallible;

    #[inline(always)]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.next() >> 32) as u32)
    }

    #[inline(always)]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let word = self.next().to_le_bytes();
            chunk.copy_from_slice(&word[..chunk.len()]);
        }
        Ok(())
    }
}

/// The key of tick `tick` (counted from the last reset) of a controller seeded with `seed`.
#[inline]
pub fn tick_key(seed: u64, tick: u64) -> u64 {
    mix(mix(seed) ^ tick.wrapping_mul(GAMMA))
}

/// The stream of rollout `rollout` in the tick with key `key`.
#[inline(always)]
pub fn rollout_stream(key: u64, rollout: usize) -> SplitMix64 {
    SplitMix64::new(mix(key ^ (rollout as u64).wrapping_mul(GAMMA)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn splitmix_matches_the_reference_output() {
        // First outputs of the reference C implementation seeded with 1234567.
        let mut g = SplitMix64::new(1_234_567);
        assert_eq!(g.next_u64(), 6_457_827_717_110_365_317);
        assert_eq!(g.next_u64(), 3_203_168_211_198_807_973);
    }

    #[test]
    fn streams_differ_and_repeat() {
        let draw = |key, n| {
            let mut g = rollout_stream(key, n);
            [g.next_u64(), g.next_u64()]
        };
        let key = tick_key(0, 0);
        assert_eq!(draw(key, 3), draw(key, 3));
        assert_ne!(draw(key, 3), draw(key, 4));
        assert_ne!(draw(key, 3), draw(tick_key(0, 1), 3));
        assert_ne!(draw(key, 3), draw(tick_key(1, 0), 3));
    }

    #[test]
    fn normals_have_unit_moments_across_streams() {
        // 200 rollouts x 6 draws x 100 ticks, as MPPI draws them.
        let (mut sum, mut sum_sq, mut count) = (0.0, 0.0, 0.0);
        for tick in 0..100 {
            let key = tick_key(7, tick);
            for n in 0..200 {
                let mut g = rollout_stream(key, n);
                for _ in 0..6 {
                    let x: f64 = StandardNormal.sample(&mut g);
                    sum += x;
                    sum_sq += x * x;
                    count += 1.0;
                }
            }
        }
        let mean = sum / count;
        let variance = sum_sq / count - mean * mean;
        // 120,000 draws: the standard error of the mean is 0.003, of the variance 0.004;
        // 5 standard errors.
        assert!(mean.abs() < 0.015, "mean {mean}");
        assert!((variance - 1.0).abs() < 0.02, "variance {variance}");
    }
}
