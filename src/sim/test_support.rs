//! Fixtures shared by the simulator's unit tests: a walled room, a seeded RNG and the
//! sample mean and standard deviation (with the `n − 1` denominator).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::world::{AsciiWorld, World};

/// An empty room of 0.05 m cells whose free interior spans
/// `[0.05, 0.05 (w + 1)] × [0.05, 0.05 (h + 1)]` metres.
pub fn room(width_cells: usize, height_cells: usize) -> World {
    AsciiWorld::empty_room(width_cells, height_cells, 0.05)
        .to_world()
        .unwrap()
}

/// The crate's RNG from a seed.
pub fn seeded(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// Sample mean and standard deviation.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}
