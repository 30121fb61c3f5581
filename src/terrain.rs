//! Ground shapes (SPEC §4): flat ground and rugged voxel height profiles that change from one
//! generation to the next with probability `c` per step.
//!
//! Heights are in voxel units (one voxel is [`crate::world::VOXEL`] metres); column `i` spans
//! `x ∈ [i·L, (i+1)·L)`. A profile is stored as its steps, because the per-generation change is
//! defined on steps, and the heights are derived from them.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// Columns in a rugged profile.
pub const COLUMNS: usize = 100;
/// Leading columns held at height 1, where the robot starts.
pub const FLAT_START: usize = 10;
/// Lowest allowed height, in voxels.
pub const MIN_HEIGHT: i32 = 1;
/// Highest allowed height, in voxels.
pub const MAX_HEIGHT: i32 = 10;
/// Column where the robot's bottom-left corner starts on rugged ground.
pub const RUGGED_START_COLUMN: usize = 1;
/// Half-width of flat ground in voxels: room for at least 50 voxels of travel either way from
/// the middle, plus the body itself.
pub const FLAT_HALF_WIDTH: usize = 60;

/// A rugged height profile.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RuggedProfile {
    /// `steps[i] = height[i] - height[i-1]` for every column; `steps[0..FLAT_START]` are 0.
    steps: Vec<i8>,
}

/// The steps allowed after a previous step `prev` at height `h` (SPEC §4): 0 always, ±1 only
/// after a flat step and when the height stays within bounds. Ordered -1, 0, +1.
fn allowed(prev: i8, h: i32) -> ([i8; 3], usize) {
    let mut out = [0i8; 3];
    let mut n = 0;
    for d in [-1i8, 0, 1] {
        let ok = d == 0 || (prev == 0 && (MIN_HEIGHT..=MAX_HEIGHT).contains(&(h + d as i32)));
        if ok {
            out[n] = d;
            n += 1;
        }
    }
    (out, n)
}

impl RuggedProfile {
    /// Generation 0: a fresh profile.
    pub fn random<R: Rng + ?Sized>(rng: &mut R) -> RuggedProfile {
        RuggedProfile::random_with(FLAT_START, rng)
    }

    /// The profile of one seed outside any experiment: what `lamarck evaluate --terrain rugged
    /// --seed S` and `lamarck learn` walk on, and Python's `terrain="rugged", seed=S`, so both
    /// draw the same ground from the same number.
    pub fn from_seed(seed: u64) -> RuggedProfile {
        RuggedProfile::random(&mut crate::seed::rng(crate::seed::derive(
            seed,
            0,
            0,
            crate::seed::Purpose::Environment,
        )))
    }

    /// A fresh profile whose first `flat_start` columns are flat (the paper says 10, the
    /// authors' generator makes 11). `flat_start` must be at least 1.
    pub fn random_with<R: Rng + ?Sized>(flat_start: usize, rng: &mut R) -> RuggedProfile {
        let mut steps = vec![0i8; COLUMNS];
        let mut h = MIN_HEIGHT;
        for i in flat_start.max(1)..COLUMNS {
            let (opts, n) = allowed(steps[i - 1], h);
            steps[i] = opts[rng.random_range(0..n)];
            h += steps[i] as i32;
        }
        RuggedProfile { steps }
    }

    /// The next generation's profile: each step is kept with probability `1 - c` when it is
    /// still allowed after the (possibly changed) steps before it, else redrawn uniformly from
    /// the allowed ones. `c = 0` copies the profile exactly.
    pub fn changed<R: Rng + ?Sized>(&self, c: f64, rng: &mut R) -> RuggedProfile {
        self.changed_with(FLAT_START, c, rng)
    }

    /// [`RuggedProfile::changed`] keeping the first `flat_start` columns flat.
    pub fn changed_with<R: Rng + ?Sized>(
        &self,
        flat_start: usize,
        c: f64,
        rng: &mut R,
    ) -> RuggedProfile {
        let mut steps = vec![0i8; COLUMNS];
        let mut h = MIN_HEIGHT;
        for i in flat_start.max(1)..COLUMNS {
            let (opts, n) = allowed(steps[i - 1], h);
            let old = self.steps[i];
            let still_allowed = opts[..n].contains(&old);
            // Draw the keep decision for every step, so the stream does not depend on history.
            let keep = rng.random::<f64>() >= c;
            steps[i] = if still_allowed && keep {
                old
            } else {
                opts[rng.random_range(0..n)]
            };
            h += steps[i] as i32;
        }
        RuggedProfile { steps }
    }

    /// Builds a profile from stored steps, checking every rule of SPEC §4.
    pub fn from_steps(steps: Vec<i8>) -> Result<RuggedProfile, String> {
        if steps.len() != COLUMNS {
            return Err(format!(
                "a rugged profile has {COLUMNS} steps, found {}",
                steps.len()
            ));
        }
        let p = RuggedProfile { steps };
        p.check()?;
        Ok(p)
    }

    /// Checks the rules of SPEC §4; the error names the first column that breaks one.
    pub fn check(&self) -> Result<(), String> {
        let mut h = MIN_HEIGHT;
        for (i, &s) in self.steps.iter().enumerate() {
            if i < FLAT_START {
                if s != 0 {
                    return Err(format!(
                        "column {i}: the first {FLAT_START} columns are flat"
                    ));
                }
                continue;
            }
            let (opts, n) = allowed(self.steps[i - 1], h);
            if !opts[..n].contains(&s) {
                return Err(format!("column {i}: step {s} is not allowed at height {h}"));
            }
            h += s as i32;
        }
        Ok(())
    }

    /// The per-column steps.
    pub fn steps(&self) -> &[i8] {
        &self.steps
    }

    /// Height of each column in voxels.
    pub fn heights(&self) -> Vec<i32> {
        let mut h = MIN_HEIGHT;
        self.steps
            .iter()
            .enumerate()
            .map(|(i, &s)| {
                if i >= FLAT_START {
                    h += s as i32;
                }
                h
            })
            .collect()
    }

    /// Number of steps that differ from `other`.
    pub fn changed_steps(&self, other: &RuggedProfile) -> usize {
        self.steps
            .iter()
            .zip(&other.steps)
            .filter(|(a, b)| a != b)
            .count()
    }
}

/// The ground a robot walks on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Terrain {
    /// Flat ground at height 0, [`FLAT_HALF_WIDTH`] voxels either side of the start.
    Flat,
    /// A rugged voxel profile.
    Rugged(RuggedProfile),
}

impl Terrain {
    /// Column heights in voxels and the x (in voxels) of the left edge of column 0.
    /// Flat ground is one long column run at height 0.
    pub fn columns(&self) -> (Vec<i32>, i32) {
        match self {
            Terrain::Flat => (vec![0; 2 * FLAT_HALF_WIDTH], -(FLAT_HALF_WIDTH as i32)),
            Terrain::Rugged(p) => (p.heights(), 0),
        }
    }

    /// Where the body's bottom-left corner starts, in voxels: column 1 on rugged ground, the
    /// middle of flat ground (the body is centred on x = 0).
    pub fn start(&self, body_width: usize) -> (f64, f64) {
        match self {
            Terrain::Flat => (-(body_width as f64) / 2.0, 0.0),
            Terrain::Rugged(p) => (
                RUGGED_START_COLUMN as f64,
                p.heights()[RUGGED_START_COLUMN] as f64,
            ),
        }
    }

    /// Surface height in voxels at x (in voxels); outside the profile the end columns extend.
    pub fn height_at(&self, x: f64) -> f64 {
        let (h, x0) = self.columns();
        let i = (x - x0 as f64).floor();
        let i = i.clamp(0.0, (h.len() - 1) as f64) as usize;
        h[i] as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_seed_names_one_valid_profile() {
        let a = RuggedProfile::from_seed(3);
        assert_eq!(a, RuggedProfile::from_seed(3));
        assert_ne!(a, RuggedProfile::from_seed(4));
        rules_hold(&a);
    }

    fn rules_hold(p: &RuggedProfile) {
        p.check().unwrap();
        let h = p.heights();
        assert_eq!(h.len(), COLUMNS);
        assert!(h[..FLAT_START].iter().all(|&x| x == 1));
        assert!(h.iter().all(|&x| (MIN_HEIGHT..=MAX_HEIGHT).contains(&x)));
        for i in 1..COLUMNS {
            let d = h[i] - h[i - 1];
            assert!(d.abs() <= 1);
            if d != 0 && i >= 2 {
                assert_eq!(h[i - 1], h[i - 2], "two non-flat steps in a row at {i}");
            }
        }
    }

    #[test]
    fn profiles_obey_every_rule_over_1000_seeds_and_all_c() {
        let mut changed_fraction = Vec::new();
        for &c in &[0.0, 0.1, 0.2, 0.4, 1.0] {
            let mut changed = 0usize;
            for seed in 0..1000u64 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let p = RuggedProfile::random(&mut rng);
                rules_hold(&p);
                let q = p.changed(c, &mut rng);
                rules_hold(&q);
                if c == 0.0 {
                    assert_eq!(q, p, "c = 0 must copy the profile");
                }
                changed += q.changed_steps(&p);
            }
            changed_fraction.push(changed as f64 / (1000 * (COLUMNS - FLAT_START)) as f64);
        }
        assert_eq!(changed_fraction[0], 0.0);
        for w in changed_fraction.windows(2) {
            assert!(w[1] > w[0], "{changed_fraction:?}");
        }
    }

    /// The expected number of steps of `old` that `changed(c)` alters, computed exactly by
    /// propagating the distribution of the new profile's state (previous step, height) column
    /// by column, from SPEC §4 alone: at each column the allowed steps are 0, and ±1 only after
    /// a flat step within the height bounds; the old step is kept with probability 1 - c if it
    /// is allowed, and otherwise (or with probability c) the step is drawn uniformly from the
    /// allowed ones, which may draw the old step again.
    fn expected_changed_steps(old: &RuggedProfile, c: f64) -> f64 {
        let levels = (MAX_HEIGHT - MIN_HEIGHT + 1) as usize;
        // p[prev + 1][h - MIN_HEIGHT]: probability of the state after the previous column.
        let mut p = vec![[0.0f64; 16]; 3];
        p[1][0] = 1.0; // the flat start: last step 0, height 1
        let mut expected = 0.0;
        for i in FLAT_START..COLUMNS {
            let o = old.steps()[i];
            let mut next = vec![[0.0f64; 16]; 3];
            for (prev, row) in (-1i32..=1).zip(&p) {
                for (hi, &q) in row.iter().enumerate().take(levels) {
                    if q == 0.0 {
                        continue;
                    }
                    let h = MIN_HEIGHT + hi as i32;
                    let opts: Vec<i32> = (-1..=1)
                        .filter(|&d| {
                            d == 0 || (prev == 0 && (MIN_HEIGHT..=MAX_HEIGHT).contains(&(h + d)))
                        })
                        .collect();
                    let n = opts.len() as f64;
                    let old_allowed = opts.contains(&i32::from(o));
                    for &d in &opts {
                        let pd = if !old_allowed {
                            1.0 / n
                        } else if d == i32::from(o) {
                            (1.0 - c) + c / n
                        } else {
                            c / n
                        };
                        if d != i32::from(o) {
                            expected += q * pd;
                        }
                        next[(d + 1) as usize][(h + d - MIN_HEIGHT) as usize] += q * pd;
                    }
                }
            }
            p = next;
        }
        expected
    }

    #[test]
    fn the_changed_step_count_matches_the_exact_expectation_for_every_c() {
        // 10 000 profiles per c; the per-profile counts are independent, so the sum of
        // (observed - expected) over profiles, divided by the root of the summed squared
        // residuals, is a z score. |z| <= 5 fails a correct implementation with probability
        // below 6e-7 per c (normal approximation, which 10 000 profiles make accurate); the
        // seeds are fixed, so the test is deterministic anyway. The standard error is about
        // 0.4 % of the expected count at c = 0.1, so a keep probability off by a tenth of c
        // (or a redraw that excludes the old step) is tens of standard errors away.
        for &c in &[0.05, 0.1, 0.2, 0.4, 1.0] {
            let (mut observed, mut expected, mut residual2) = (0.0, 0.0, 0.0);
            for seed in 0..10_000u64 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7e77a1);
                let p = RuggedProfile::random(&mut rng);
                let q = p.changed(c, &mut rng);
                let x = q.changed_steps(&p) as f64;
                let e = expected_changed_steps(&p, c);
                observed += x;
                expected += e;
                residual2 += (x - e) * (x - e);
            }
            let z = (observed - expected) / residual2.sqrt();
            let steps = (10_000 * (COLUMNS - FLAT_START)) as f64;
            println!(
                "c = {c}: changed rate {:.5}, expected {:.5}, z = {z:.2}",
                observed / steps,
                expected / steps
            );
            assert!(
                z.abs() <= 5.0,
                "c = {c}: {observed} steps changed, {expected:.1} expected (z = {z:.2})"
            );
        }
    }

    #[test]
    fn stored_steps_are_checked() {
        let mut steps = vec![0i8; COLUMNS];
        steps[3] = 1;
        assert!(
            RuggedProfile::from_steps(steps)
                .unwrap_err()
                .contains("column 3")
        );
        let mut steps = vec![0i8; COLUMNS];
        steps[20] = 1;
        steps[21] = 1;
        assert!(
            RuggedProfile::from_steps(steps)
                .unwrap_err()
                .contains("column 21")
        );
        let mut steps = vec![0i8; COLUMNS];
        steps[20] = -1;
        assert!(
            RuggedProfile::from_steps(steps).is_err(),
            "height 0 is below the minimum"
        );
    }
}
