//! Seeds: one per run, split deterministically per game or worker.

use mctf::GameRng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// The seed of a run. Every random draw of the run comes from generators derived from it by
/// [`Seed::derive`], keyed by what they are for (a game index, a worker), never by thread
/// timing — so results do not depend on the number of threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Seed(pub u64);

impl Seed {
    /// A child seed for stream `key` (SplitMix64 of the pair): distinct keys give
    /// independent-looking streams.
    pub fn derive(self, key: u64) -> Seed {
        Seed(splitmix64(
            self.0 ^ splitmix64(key.wrapping_add(0x9E37_79B9_7F4A_7C15)),
        ))
    }

    /// The generator of stream `key`.
    pub fn rng(self, key: u64) -> GameRng {
        GameRng::seed_from_u64(self.derive(key).0)
    }
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn derived_streams_are_distinct_and_reproducible() {
        let s = Seed(7);
        assert_eq!(s.derive(3), s.derive(3));
        assert_ne!(s.derive(3), s.derive(4));
        assert_ne!(Seed(8).derive(3), s.derive(3));
        let a: u64 = s.rng(1).random();
        let b: u64 = s.rng(1).random();
        assert_eq!(a, b);
    }
}
