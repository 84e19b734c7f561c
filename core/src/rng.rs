//! The one random-number generator of sisl (worlds, datasets, every role's draws), and how seeds are derived from (seed, stream).

use rand::SeedableRng;

/// ChaCha8: fast, and its output is fixed by its specification, so datasets are reproducible across builds.
pub type SislRng = rand_chacha::ChaCha8Rng;

/// A generator for `stream` (a pair index, an episode number) of run seed `seed`: independent
/// streams, and the same bytes whatever order or thread the streams are used in.
pub fn seeded(seed: u64, stream: u64) -> SislRng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&stream.to_le_bytes());
    key[16..24].copy_from_slice(b"sisl-rng");
    SislRng::from_seed(key)
}
