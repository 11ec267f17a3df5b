//! Seeded, counter-keyed random streams: MPPI's perturbations and the robot's sensor noise.
//!
//! Rollout n of tick k draws from the SplitMix64 stream (Steele, Lea and Flood's 64-bit mixer)
//! that starts at `mix(mix(mix(seed) ^ k) ^ n)`. SplitMix64 is itself counter-based (word i of
//! a stream is `mix(start + (i + 1) gamma)`), so MPPI's pair h of standard normals is a pure
//! function of ([`stream_start`], h) through [`pair_counter`], computed in lanes by
//! [`super::normal`]'s Box-Muller. A rollout's draws thus depend only on (seed, tick,
//! rollout), not on the order the rollouts are evaluated in: chunks and worker threads give
//! the same commands bit for bit. SplitMix64 passes BigCrush and needs no state beyond one
//! `u64`, so starting a stream per rollout is free. (The perturbations were drawn by
//! `rand_distr`'s scalar ziggurat from [`rollout_stream`] until the vectorised generator
//! replaced it: the paper's tick draws 600 normals, 100 mirrored pairs' streams x 3 steps x 2
//! actuators, about 3 us with the copies to the mirrors, now about 1 us as 300 Box-Muller
//! pairs. The robot's sensor noise still uses the
//! generator with the ziggurat.)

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

/// The starting state of stream `stream` in the tick with key `key` (a rollout's, or a
/// mirrored pair's).
#[inline(always)]
pub fn stream_start(key: u64, stream: usize) -> u64 {
    mix(key ^ (stream as u64).wrapping_mul(GAMMA))
}

/// The stream of rollout `rollout` in the tick with key `key`, as a generator.
#[inline(always)]
pub fn rollout_stream(key: u64, rollout: usize) -> SplitMix64 {
    SplitMix64::new(stream_start(key, rollout))
}

/// The counter of normal pair `pair` of the stream that starts at `start`: its words 2 pair
/// and 2 pair + 1 are `mix(counter)` and `mix(counter + GAMMA)` ([`super::normal`]).
#[inline(always)]
pub fn pair_counter(start: u64, pair: usize) -> u64 {
    start.wrapping_add((2 * pair as u64 + 1).wrapping_mul(GAMMA))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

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
    fn pair_counters_are_the_streams_words() {
        // Pair h of a stream is its words 2h and 2h + 1: the generator's own sequence.
        let start = stream_start(tick_key(7, 3), 11);
        let mut g = SplitMix64::new(start);
        for h in 0..4 {
            let c = pair_counter(start, h);
            assert_eq!(g.next_u64(), mix(c));
            assert_eq!(g.next_u64(), mix(c.wrapping_add(GAMMA)));
        }
        assert_eq!(
            rollout_stream(tick_key(7, 3), 11).next_u64(),
            mix(pair_counter(start, 0))
        );
    }
}
