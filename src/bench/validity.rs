//! Validity measures of the world (issue 10, docs/WORLD.md): how far a robot that holds a
//! constant action travels (creep), how much a body and its mirror image differ (handedness),
//! and how smooth fitness is under small genome changes (landscape roughness).
//!
//! Each measure is a pure function of its bodies and seeds, so the figures in `lamarck bench`
//! and in docs/WORLD.md can be reproduced exactly.

use crate::body::Body;
use crate::brain::{Brain, HIDDEN, INPUTS, param_count};
use crate::episode::{self, EpisodeSpec, Goal};
use crate::seed;
use crate::terrain::Terrain;
use crate::world::{VOXEL, World};
use rand::RngExt;
use serde::Serialize;

/// Output-bias genes of the three constant actions: `u = 0.6 + sigmoid(g)` gives
/// u = 0.869, 1.100 and 1.331 (the issue's 0.87, 1.10, 1.33).
pub const CONSTANT_BIASES: [f64; 3] = [-1.0, 0.0, 1.0];

/// Noise scales of the landscape measure.
pub const SIGMAS: [f64; 3] = [0.01, 0.1, 0.3];

/// Episodes whose original distance is at most this many voxels are left out of the mirror
/// measure: a relative difference of a robot that barely moves is mostly noise.
pub const MIRROR_MIN_DISTANCE: f64 = 1.0;

/// A genome (no sensor) whose only non-zero gene is the output bias: every actuator holds
/// `u = 0.6 + sigmoid(bias)` for the whole episode, whatever it senses.
pub fn constant_genome(bias: f64) -> Vec<f64> {
    let mut g = vec![0.0; param_count(INPUTS)];
    *g.last_mut().expect("genome is not empty") = bias;
    g
}

/// Indices of the genes a clock-only controller uses: each hidden unit's weights on the two
/// time inputs (the last two inputs), the hidden biases, the output weights and the output bias.
pub fn clock_only_genes() -> Vec<usize> {
    let n1 = HIDDEN * INPUTS;
    let mut idx: Vec<usize> = (0..HIDDEN)
        .flat_map(|k| [k * INPUTS + INPUTS - 2, k * INPUTS + INPUTS - 1])
        .collect();
    idx.extend(n1..param_count(INPUTS));
    idx
}

/// A random clock-only genome: the genes of [`clock_only_genes`] uniform in [-1, 1], all others
/// zero, so the controller is a pure function of time (an open-loop gait).
pub fn clock_only_genome<R: rand::Rng + ?Sized>(rng: &mut R) -> Vec<f64> {
    let mut g = vec![0.0; param_count(INPUTS)];
    for i in clock_only_genes() {
        g[i] = rng.random_range(-1.0..=1.0);
    }
    g
}

/// `n` random valid bodies (SPEC §1) drawn from `seed`.
pub fn random_bodies(n: usize, seed: u64) -> Vec<Body> {
    let mut rng = seed::rng(seed);
    (0..n).map(|_| Body::random(&mut rng)).collect()
}

/// Step after which travel counts as late: by then a body has sagged, leaned or toppled into
/// the pose its constant action gives it (the transients of the first 100-200 steps).
pub const LATE_FROM: usize = 250;

/// Travel of one constant-action episode, in voxels (goal +x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Travel {
    /// Signed displacement of the mean corner x over the whole episode.
    pub total: f64,
    /// Signed displacement from step [`LATE_FROM`] to the end (0 for shorter episodes): what a
    /// body that has settled into its pose still travels, which is creep proper.
    pub late: f64,
}

/// Travel of `body` holding each constant action of [`CONSTANT_BIASES`] for `steps` steps on
/// flat ground.
pub fn constant_action_travel(body: &Body, steps: usize) -> [Travel; 3] {
    let spec = EpisodeSpec {
        steps,
        ..EpisodeSpec::default()
    };
    CONSTANT_BIASES.map(|b| {
        let mut brain = Brain::decode(&constant_genome(b), INPUTS).expect("in the box");
        // The observer sees the world after building (call 0) and after every step, so call
        // t sees it after t steps.
        let mut t = 0;
        let (mut x_late, mut x_end) = (None, 0.0);
        let mut observe = |w: &World| {
            if t == LATE_FROM {
                x_late = Some(w.mean_x());
            }
            x_end = w.mean_x();
            t += 1;
        };
        let total = episode::run(body, &Terrain::Flat, &spec, &mut brain, Some(&mut observe));
        let late = x_late.map_or(0.0, |x| (x_end - x) / f64::from(VOXEL));
        Travel { total, late }
    })
}

/// Creep figures: |travel| of constant-action episodes, in voxels.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CreepFigures {
    /// Median of |total travel| over every body × action.
    pub median_voxels: f64,
    /// 90th percentile.
    pub p90_voxels: f64,
    /// Maximum.
    pub max_voxels: f64,
    /// Median of |late travel| (steps [`LATE_FROM`]..500): creep once the start's transients
    /// (sagging, leaning, toppling) are over.
    pub late_median_voxels: f64,
    /// 90th percentile of |late travel|.
    pub late_p90_voxels: f64,
    /// Maximum of |late travel|.
    pub late_max_voxels: f64,
}

/// Creep over `bodies` × the three constant actions, 500 steps on flat ground.
pub fn creep(bodies: &[Body]) -> CreepFigures {
    let travel: Vec<Travel> = bodies
        .iter()
        .flat_map(|b| constant_action_travel(b, 500))
        .collect();
    let total: Vec<f64> = travel.iter().map(|t| t.total.abs()).collect();
    let late: Vec<f64> = travel.iter().map(|t| t.late.abs()).collect();
    CreepFigures {
        median_voxels: quantile(&total, 0.5),
        p90_voxels: quantile(&total, 0.9),
        max_voxels: quantile(&total, 1.0),
        late_median_voxels: quantile(&late, 0.5),
        late_p90_voxels: quantile(&late, 0.9),
        late_max_voxels: quantile(&late, 1.0),
    }
}

/// Mirror figures: relative difference of a body's distance and its mirror image's.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MirrorFigures {
    /// Median of `|d_mirror - d| / |d|` over episodes with `|d| >` [`MIRROR_MIN_DISTANCE`].
    pub median_rel: f64,
    /// 90th percentile of the same.
    pub p90_rel: f64,
    /// How many episodes moved far enough to count.
    pub episodes: usize,
}

/// Relative differences `|d_mirror - d| / |d|` of each body driven by a random clock-only
/// controller (drawn from `seed`) toward +x against its mirror image driven by the same
/// controller toward -x, both as goal-signed distances, over 500 steps on flat ground; only
/// episodes whose original moved more than [`MIRROR_MIN_DISTANCE`] are kept.
pub fn mirror_differences(bodies: &[Body], seed: u64) -> Vec<f64> {
    let mut rng = seed::rng(seed);
    let right = EpisodeSpec::default();
    let left = EpisodeSpec {
        goal: Goal::Left,
        ..EpisodeSpec::default()
    };
    let mut rel = Vec::new();
    for body in bodies {
        let g = clock_only_genome(&mut rng);
        let d = episode::evaluate_genome(body, &Terrain::Flat, &right, &g).expect("in the box");
        let m = episode::evaluate_genome(&body.mirror(), &Terrain::Flat, &left, &g)
            .expect("in the box");
        if d.abs() > MIRROR_MIN_DISTANCE {
            rel.push((m - d).abs() / d.abs());
        }
    }
    rel
}

/// The mirror figures of [`mirror_differences`].
pub fn mirror(bodies: &[Body], seed: u64) -> MirrorFigures {
    let rel = mirror_differences(bodies, seed);
    MirrorFigures {
        median_rel: quantile(&rel, 0.5),
        p90_rel: quantile(&rel, 0.9),
        episodes: rel.len(),
    }
}

/// Landscape figures: Spearman correlation of distance under g and g + N(0, σ), per σ.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LandscapeFigures {
    /// σ = 0.01, mean over the seeds.
    pub sigma_0_01: f64,
    /// σ = 0.1.
    pub sigma_0_1: f64,
    /// σ = 0.3.
    pub sigma_0_3: f64,
    /// Per seed: the three correlations in the order of [`SIGMAS`].
    pub per_seed: Vec<[f64; 3]>,
}

/// Spearman rank correlations, one per σ of [`SIGMAS`], between the distance of each body with
/// a random clock-only genome g and with g plus N(0, σ) noise on its active genes (clamped to
/// the box), 500 steps on flat ground; genomes and noise from `seed`.
pub fn landscape_correlations(bodies: &[Body], seed: u64) -> [f64; 3] {
    let mut rng = seed::rng(seed);
    let spec = EpisodeSpec::default();
    let active = clock_only_genes();
    let mut base = Vec::with_capacity(bodies.len());
    let mut noisy = vec![Vec::with_capacity(bodies.len()); SIGMAS.len()];
    for body in bodies {
        let g = clock_only_genome(&mut rng);
        base.push(episode::evaluate_genome(body, &Terrain::Flat, &spec, &g).expect("in the box"));
        for (s, &sigma) in SIGMAS.iter().enumerate() {
            let mut h = g.clone();
            for &i in &active {
                h[i] = (h[i] + sigma * seed::standard_normal(&mut rng)).clamp(-1.0, 1.0);
            }
            noisy[s]
                .push(episode::evaluate_genome(body, &Terrain::Flat, &spec, &h).expect("in box"));
        }
    }
    [0, 1, 2].map(|s| spearman(&base, &noisy[s]))
}

/// The landscape figures over several seeds.
pub fn landscape(bodies: &[Body], seeds: &[u64]) -> LandscapeFigures {
    let per_seed: Vec<[f64; 3]> = seeds
        .iter()
        .map(|&s| landscape_correlations(bodies, s))
        .collect();
    let mean = |k: usize| per_seed.iter().map(|c| c[k]).sum::<f64>() / per_seed.len() as f64;
    LandscapeFigures {
        sigma_0_01: mean(0),
        sigma_0_1: mean(1),
        sigma_0_3: mean(2),
        per_seed,
    }
}

/// The `q`-quantile of `v` with linear interpolation between order statistics (NumPy's
/// default); NaN for an empty slice.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    s[lo] + (s[hi] - s[lo]) * (pos - lo as f64)
}

/// Mid-ranks (1-based) of `v`, ties sharing their mean rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
            j += 1;
        }
        let mid = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = mid;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation: Pearson's correlation of the mid-ranks (SciPy's definition).
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::sigmoid;

    #[test]
    fn constant_genomes_hold_the_issues_actions() {
        for (b, u) in CONSTANT_BIASES.iter().zip([0.87f32, 1.10, 1.33]) {
            let brain = Brain::decode(&constant_genome(*b), INPUTS).unwrap();
            let obs = [0.7f32; INPUTS];
            let mut a = [0.0f32];
            brain.act(&obs, &mut a);
            assert!((a[0] - u).abs() < 0.002, "bias {b}: u = {}", a[0]);
            assert!((a[0] - 0.6 - sigmoid(*b as f32)).abs() < 1e-6);
        }
    }

    #[test]
    fn clock_only_genomes_ignore_every_input_but_time() {
        let mut rng = seed::rng(3);
        let brain = Brain::decode(&clock_only_genome(&mut rng), INPUTS).unwrap();
        let mut obs = [0.0f32; INPUTS];
        obs[INPUTS - 2] = 0.4;
        obs[INPUTS - 1] = -0.9;
        let mut a = [0.0f32];
        brain.act(&obs, &mut a);
        for v in &mut obs[..INPUTS - 2] {
            *v = 0.8;
        }
        let mut b = [0.0f32];
        brain.act(&obs, &mut b);
        assert_eq!(a, b);
        assert_eq!(clock_only_genes().len(), 2 * HIDDEN + 2 * HIDDEN + 1);
    }

    #[test]
    fn spearman_and_quantile_match_scipy_and_numpy() {
        // Mid-ranks [1, 2.5, 2.5, 5, 4] and [2, 1, 3.5, 3.5, 5]: Pearson of those is 5.75 / 9.5
        // (what scipy.stats.spearmanr gives).
        let r = spearman(&[1.0, 2.0, 2.0, 5.0, 3.0], &[2.0, 1.0, 4.0, 4.0, 9.0]);
        assert!((r - 5.75 / 9.5).abs() < 1e-12, "{r}");
        assert!((spearman(&[1.0, 2.0, 3.0], &[30.0, 20.0, 10.0]) + 1.0).abs() < 1e-12);
        // numpy.quantile([3, 1, 4, 1, 5], [0.5, 0.9, 1.0])
        let v = [3.0, 1.0, 4.0, 1.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert!((quantile(&v, 0.9) - 4.6).abs() < 1e-12);
        assert_eq!(quantile(&v, 1.0), 5.0);
    }
}
