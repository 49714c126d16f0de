//! Seeded random streams. Every random draw in the rig comes from a ChaCha8 generator seeded
//! from the user's seed and a fixed stream number naming its purpose, so that changing one
//! source of randomness (say, the image noise) leaves the others (the true robot) unchanged,
//! and results are bit-identical on every machine and thread count.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The generator type used throughout.
pub type Rng = ChaCha8Rng;

/// Stream numbers: one per purpose.
pub mod stream {
    /// The perturbation that makes the true robot.
    pub const TRUTH: u64 = 1;
    /// Point noise of synthetic measurements.
    pub const POINT_NOISE: u64 = 2;
    /// Random test configurations and calibration motions.
    pub const CONFIGURATIONS: u64 = 3;
    /// The configurations a visibility-aware plan draws (`crate::experiment::visible`), kept
    /// apart from [`CONFIGURATIONS`] so that a joint plan's other draws stay what they were.
    pub const VISIBLE_CONFIGURATIONS: u64 = 4;
    /// The candidates `rig design --select` draws (`crate::experiment::select`).
    pub const DESIGN_CANDIDATES: u64 = 6;
    /// The configurations a selection minimises the predicted held-out error over.
    pub const DESIGN_EVALUATION: u64 = 7;
    /// The configurations a selection's predicted error is checked on, drawn apart from those
    /// it was chosen for.
    pub const DESIGN_CHECK: u64 = 8;
    /// The random choices a selection is compared with.
    pub const DESIGN_RANDOM: u64 = 9;
}

/// A generator for `seed` and the purpose `stream`.
pub fn rng(seed: u64, stream: u64) -> Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// One standard normal draw.
pub fn normal(rng: &mut Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// One uniform draw in `[lo, hi)`.
pub fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    use rand::RngExt;
    lo + (hi - lo) * rng.random::<f64>()
}
