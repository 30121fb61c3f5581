//! Parent selection (SPEC §6): tournaments drawn with replacement, best fitness wins.

use rand::{Rng, RngExt};

/// Index of the winner of one tournament of `size` entrants drawn with replacement from
/// `fitness`; among equal fitness the entrant drawn first wins, so the result depends only on
/// the random stream.
pub fn tournament<R: Rng + ?Sized>(fitness: &[f64], size: usize, rng: &mut R) -> usize {
    let mut best = rng.random_range(0..fitness.len());
    for _ in 1..size {
        let i = rng.random_range(0..fitness.len());
        if fitness[i] > fitness[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed;

    #[test]
    fn larger_tournaments_pick_fitter_parents() {
        let fitness: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let mean_winner = |size: usize| {
            let mut rng = seed::rng(9);
            (0..5000)
                .map(|_| fitness[tournament(&fitness, size, &mut rng)])
                .sum::<f64>()
                / 5000.0
        };
        let (m1, m4) = (mean_winner(1), mean_winner(4));
        // Size 1 is uniform (mean 49.5); the best of 4 draws has mean ≈ 99·4/5 ≈ 79.
        assert!((m1 - 49.5).abs() < 3.0, "{m1}");
        assert!((m4 - 79.2).abs() < 3.0, "{m4}");
    }
}
