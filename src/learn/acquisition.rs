//! The acquisition function of BO and its maximisation over the genome box (SPEC §5.1).
//!
//! UCB `μ + κσ` is maximised as in the study's Python code: score many uniform random points,
//! then polish with bounded L-BFGS-B (analytic gradient) from the best of them and from a few
//! random starts; the best point found wins. The authors' bayes_opt 2.0.4 differs in two ways,
//! each a scenario field ([`Polish`]): it starts L-BFGS-B from the random starts only, and it
//! drops a run that scipy stops unconverged, which with finite-difference gradients in 321
//! dimensions is most early runs (docs/FIDELITY.md, row 4).
//!
//! Candidates are ranked in f32 ([`Scorer32`]: two `sgemm`s per block, see its doc for why);
//! the winning candidate is re-scored in f64, and L-BFGS-B runs in f64 on the exact posterior.

use super::gp::{Gp, Scorer32, multiversion};
use lbfgsb_rs_pure::{IterationControl, LBFGSB};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Lower bound of every genome coordinate.
pub const LOWER: f64 = -1.0;
/// Upper bound of every genome coordinate.
pub const UPPER: f64 = 1.0;

/// Candidates scored per GEMM block: big enough to amortise packing, small enough that the
/// block (1024 × 321 f32 = 1.3 MB) and its kernel matrix stay near the cache.
const BLOCK: usize = 1024;

/// L-BFGS-B settings, scipy's `fmin_l_bfgs_b` defaults (the Python code used scipy): 10
/// corrections, projected-gradient tolerance 1e-5, relative reduction tolerance
/// `factr · ε = 1e7 · 2.2e-16`.
const CORRECTIONS: usize = 10;
const PGTOL: f64 = 1e-5;
const FTOL: f64 = 1e7 * f64::EPSILON;
/// Iteration cap. scipy's is 15 000; UCB on a 50-point GP converges in far fewer, and the cap
/// only bounds the time of a pathological run.
const MAX_ITER: usize = 1000;

/// The upper confidence bound `μ(x) + κ σ(x)` of a fitted GP.
#[derive(Clone, Copy, Debug)]
pub struct Ucb<'a> {
    gp: &'a Gp,
    kappa: f64,
}

impl<'a> Ucb<'a> {
    /// UCB of `gp` with exploration weight `kappa`.
    pub fn new(gp: &'a Gp, kappa: f64) -> Self {
        Ucb { gp, kappa }
    }

    /// The GP it scores.
    pub fn gp(&self) -> &'a Gp {
        self.gp
    }

    /// UCB at `x`, in the targets' units.
    pub fn value(&self, x: &[f64]) -> f64 {
        let (m, s) = self.gp.predict(x);
        m + self.kappa * s
    }

    /// UCB at `x` and its gradient.
    pub fn value_grad(&self, x: &[f64]) -> (f64, Vec<f64>) {
        let p = self.gp.predict_grad(x);
        let g = p
            .d_mean
            .iter()
            .zip(&p.d_std)
            .map(|(m, s)| m + self.kappa * s)
            .collect();
        (p.mean + self.kappa * p.std, g)
    }
}

/// Fills `out` with uniform draws in `[-1, 1)` (full f64 resolution): restart points and
/// suggestions without a GP.
pub fn uniform_box<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    for x in out {
        *x = rng.random_range(LOWER..UPPER);
    }
}

/// Fills `out` with uniform candidate coordinates in `[-1, 1)` on the grid `k / 2¹⁵ − 1`,
/// `k < 2¹⁶`.
///
/// Why 16 bits: a suggestion draws 3.2 million coordinates, and ChaCha8's output is a
/// measurable share of its time; 16 bits a coordinate is a quarter of a 53-bit f64 draw's bytes,
/// and a grid of spacing 3e-5 is far finer than anything random screening resolves in `[-1, 1]`
/// (L-BFGS-B then moves continuously). Every grid value is exact in f32 and f64, so the f64
/// re-scoring sees the very point the f32 scorer ranked.
pub fn uniform_candidates<R: Rng + ?Sized>(rng: &mut R, out: &mut [f32]) {
    let mut bytes = [0u8; 2 * 512];
    for chunk in out.chunks_mut(512) {
        let b = &mut bytes[..2 * chunk.len()];
        rng.fill_bytes(b);
        grid_from_bytes(b, chunk);
    }
}

multiversion! {
    /// `out[i] = k_i / 2¹⁵ − 1` for the little-endian u16 `k_i` in `bytes`.
    fn grid_from_bytes(bytes: &[u8], out: &mut [f32]) {
        for (x, w) in out.iter_mut().zip(bytes.as_chunks::<2>().0) {
            *x = u16::from_le_bytes(*w) as f32 * (1.0 / 32768.0) - 1.0;
        }
    }
}

/// The best of `count` uniform random candidates by UCB: (point, UCB in f64). `None` if
/// `count == 0`. Candidates are ranked by the f32 [`Scorer32`] in blocks; the winner is
/// re-scored in f64 with the exact-difference path.
pub fn best_candidate<R: Rng + ?Sized>(
    ucb: &Ucb,
    count: usize,
    rng: &mut R,
) -> Option<(Vec<f64>, f64)> {
    let d = ucb.gp.dim();
    let mut scorer = Scorer32::new(ucb.gp, ucb.kappa);
    let mut block = vec![0.0f32; BLOCK.min(count) * d];
    let mut scores = vec![0.0f32; BLOCK.min(count)];
    let mut best: Option<(Vec<f32>, f32)> = None;
    let mut left = count;
    while left > 0 {
        let m = left.min(BLOCK);
        let pts = &mut block[..m * d];
        uniform_candidates(rng, pts);
        scorer.score(pts, &mut scores[..m]);
        for (i, &s) in scores[..m].iter().enumerate() {
            // Strictly greater: the earliest candidate wins ties; NaN never wins.
            if best.as_ref().is_none_or(|b| s > b.1) {
                best = Some((pts[i * d..(i + 1) * d].to_vec(), s));
            }
        }
        left -= m;
    }
    let (x, _) = match best {
        Some(b) => b,
        // All scores NaN (impossible for a finite GP): take the first candidate.
        None if count > 0 => (block[..d].to_vec(), 0.0),
        None => return None,
    };
    let x: Vec<f64> = x.into_iter().map(f64::from).collect();
    let u = ucb.value(&x);
    Some((x, u))
}

/// scipy's default `maxfun` of L-BFGS-B: function evaluations, where a finite-difference
/// gradient costs `dim` more (bayes_opt 2.0.4 passes no gradient).
pub const SCIPY_MAX_EVALUATIONS: usize = 15_000;

/// The result of one L-BFGS-B run.
#[derive(Clone, Debug)]
pub struct LocalSearch {
    /// The final point, clamped into the box.
    pub x: Vec<f64>,
    /// UCB at `x`.
    pub ucb: f64,
    /// Objective evaluations made.
    pub evaluations: usize,
    /// Whether the run stopped by a convergence test (projected gradient or relative
    /// reduction), not by the budget, a failed line search or the iteration cap.
    pub converged: bool,
    /// Whether the run was stopped by the evaluation budget of [`local_maximise_within`].
    pub over_budget: bool,
}

/// Maximises UCB from `x0` with bounded L-BFGS-B on `[-1, 1]^dim`. `on_eval` sees every point
/// the solver evaluates (tests use it to check the box is never left).
pub fn local_maximise(ucb: &Ucb, x0: &[f64], on_eval: &mut dyn FnMut(&[f64])) -> LocalSearch {
    local_maximise_within(ucb, x0, None, on_eval)
}

/// [`local_maximise`], stopped (unconverged) at the end of the first iteration after which
/// more than `budget` evaluations were made, if a budget is given: scipy's `maxfun` test.
pub fn local_maximise_within(
    ucb: &Ucb,
    x0: &[f64],
    budget: Option<usize>,
    on_eval: &mut dyn FnMut(&[f64]),
) -> LocalSearch {
    let d = x0.len();
    let (y_mean, y_std) = ucb.gp.target_scale();
    let lower = vec![LOWER; d];
    let upper = vec![UPPER; d];
    let mut x = x0.iter().map(|v| v.clamp(LOWER, UPPER)).collect::<Vec<_>>();
    let mut evaluations = 0usize;
    // Minimise the negated UCB in standardised units, so the tolerances do not depend on the
    // scale of the fitness.
    let mut objective = |p: &[f64]| {
        evaluations += 1;
        on_eval(p);
        let (u, g) = ucb.value_grad(p);
        (
            -(u - y_mean) / y_std,
            g.into_iter().map(|v| -v / y_std).collect::<Vec<_>>(),
        )
    };
    let mut previous: Option<f64> = None;
    let mut stop_on_small_reduction = |info: &lbfgsb_rs_pure::IterationInfo, _: &[f64]| {
        let f = info.f;
        let done = previous.is_some_and(|p: f64| (p - f) <= FTOL * p.abs().max(f.abs()).max(1.0));
        previous = Some(f);
        // The convergence tests come first, as in L-BFGS-B itself; scipy tests `maxfun` only
        // at a new iterate that did not converge.
        if done || info.proj_grad_norm <= PGTOL {
            IterationControl::StopConverged
        } else if budget.is_some_and(|b| info.n_func_evals > b) {
            IterationControl::StopCustom
        } else {
            IterationControl::Continue
        }
    };
    let mut solver = LBFGSB::new(CORRECTIONS)
        .with_pgtol(PGTOL)
        .with_max_iter(MAX_ITER);
    let result = solver.minimize_with_callback(
        &mut x,
        &lower,
        &upper,
        &mut objective,
        &mut stop_on_small_reduction,
    );
    // Errors are only bound/length mismatches, impossible here; keep the start then.
    let (mut best, converged) = match result {
        Ok(sol) => (sol.x, sol.status == lbfgsb_rs_pure::Status::Converged),
        Err(_) => (x0.to_vec(), false),
    };
    // Only the budget test stops a run before `MAX_ITER` without converging or failing.
    let over_budget = !converged && budget.is_some_and(|b| evaluations > b);
    for v in &mut best {
        *v = v.clamp(LOWER, UPPER);
    }
    let u = ucb.value(&best);
    LocalSearch {
        x: best,
        ucb: u,
        evaluations,
        converged,
        over_budget,
    }
}

/// Where L-BFGS-B starts (scenario field `bo.lbfgsb_starts`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LbfgsbStarts {
    /// From the best random candidate and from `restarts` uniform random points; the best of
    /// candidate, polished candidate and polished restarts wins (earliest among equals).
    #[default]
    BestAndRandom,
    /// From `restarts` uniform random points only; the best polished restart wins unless the
    /// best candidate is strictly better (bayes_opt 2.0.4 `acquisition.py: _acq_min`).
    RandomOnly,
}

/// What happens to an L-BFGS-B run that does not converge (scenario field
/// `bo.lbfgsb_unconverged`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Unconverged {
    /// Every run's result is a contender, however it stopped (within `MAX_ITER` iterations).
    #[default]
    Keep,
    /// As bayes_opt 2.0.4 with scipy's defaults: a run is stopped once it has made more than
    /// 15 000 function evaluations, each gradient counted as the `dim + 1` evaluations of
    /// scipy's finite differences, and a run so stopped is dropped (`_l_bfgs_b_minimize`:
    /// `if not res.success: continue`). scipy also drops a run whose line search fails; this
    /// solver ends many runs that way after real progress (a unit test's 6-D UCB: every one of
    /// 26 starts), more than scipy is known to, so those are kept.
    Drop,
}

impl Unconverged {
    /// The evaluation budget of one L-BFGS-B run over `dim` coordinates, if any.
    pub fn budget(self, dim: usize) -> Option<usize> {
        match self {
            Unconverged::Keep => None,
            Unconverged::Drop => Some(SCIPY_MAX_EVALUATIONS / (dim + 1)),
        }
    }
}

/// How [`maximise_with`] polishes the best candidate; `Default` is lamarck's (paper) reading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Polish {
    /// Where L-BFGS-B starts.
    pub starts: LbfgsbStarts,
    /// What happens to a run that does not converge.
    pub unconverged: Unconverged,
}

/// Where one acquisition maximisation spent its time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile {
    /// Drawing and scoring the random candidates.
    pub scoring: Duration,
    /// All L-BFGS-B runs.
    pub local: Duration,
    /// Objective evaluations over all L-BFGS-B runs.
    pub local_evaluations: usize,
    /// L-BFGS-B runs made.
    pub local_runs: usize,
    /// Runs dropped because they ran out of the budget ([`Unconverged::Drop`]).
    pub dropped: usize,
}

/// The maximiser of UCB found by [`maximise`].
#[derive(Clone, Debug)]
pub struct Maximum {
    /// The point, inside `[-1, 1]^dim`.
    pub x: Vec<f64>,
    /// UCB at `x`.
    pub ucb: f64,
    /// Time split.
    pub profile: Profile,
}

/// Maximises UCB over `[-1, 1]^dim`: the best of `candidates` uniform points, then L-BFGS-B
/// from it and from `restarts` uniform random starts; the best point found wins (earliest among
/// equals: candidate, its polish, then the restarts in order).
///
/// Draw order from `rng`: the restart points first, then the candidates, so changing the
/// candidate count does not move the restarts. With `candidates == 0` and `restarts == 0`
/// the result is a uniform random point.
pub fn maximise<R: Rng + ?Sized>(
    ucb: &Ucb,
    candidates: usize,
    restarts: usize,
    rng: &mut R,
) -> Maximum {
    maximise_with(ucb, candidates, restarts, Polish::default(), rng)
}

/// [`maximise`] with a choice of L-BFGS-B starts and of what happens to unconverged runs.
/// With [`LbfgsbStarts::RandomOnly`] the polished restarts come first and the best candidate
/// last, so a tie goes to L-BFGS-B, as in bayes_opt; a dropped run is no contender. The draws
/// are the same in every mode.
pub fn maximise_with<R: Rng + ?Sized>(
    ucb: &Ucb,
    candidates: usize,
    restarts: usize,
    polish: Polish,
    rng: &mut R,
) -> Maximum {
    let d = ucb.gp.dim();
    let budget = polish.unconverged.budget(d);
    let mut starts = vec![0.0; restarts * d];
    uniform_box(rng, &mut starts);
    let mut profile = Profile::default();

    let t = Instant::now();
    let candidate = best_candidate(ucb, candidates, rng);
    profile.scoring = t.elapsed();

    let t = Instant::now();
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut consider = |x: Vec<f64>, u: f64| {
        if best.as_ref().is_none_or(|b| u > b.1) {
            best = Some((x, u));
        }
    };
    let mut no_op = |_: &[f64]| {};
    let mut run = |x0: &[f64], profile: &mut Profile| {
        let r = local_maximise_within(ucb, x0, budget, &mut no_op);
        profile.local_evaluations += r.evaluations;
        profile.local_runs += 1;
        if !r.over_budget || polish.unconverged == Unconverged::Keep {
            Some(r)
        } else {
            profile.dropped += 1;
            None
        }
    };
    match polish.starts {
        LbfgsbStarts::BestAndRandom => {
            if let Some((x, u)) = candidate {
                let polished = run(&x, &mut profile);
                consider(x, u);
                if let Some(p) = polished {
                    consider(p.x, p.ucb);
                }
            }
            for s in starts.chunks_exact(d) {
                if let Some(p) = run(s, &mut profile) {
                    consider(p.x, p.ucb);
                }
            }
        }
        LbfgsbStarts::RandomOnly => {
            for s in starts.chunks_exact(d) {
                if let Some(p) = run(s, &mut profile) {
                    consider(p.x, p.ucb);
                }
            }
            if let Some((x, u)) = candidate {
                consider(x, u);
            }
        }
    }
    profile.local = t.elapsed();
    let (x, u) = best.unwrap_or_else(|| {
        let mut x = vec![0.0; d];
        uniform_box(rng, &mut x);
        let u = ucb.value(&x);
        (x, u)
    });
    Maximum { x, ucb: u, profile }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed;

    #[test]
    fn uniform_draws_fill_the_box() {
        let mut rng = seed::rng(7);
        let mut x = vec![0.0; 20_000];
        uniform_box(&mut rng, &mut x);
        assert!(x.iter().all(|v| (-1.0..1.0).contains(v)));
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!(x.iter().any(|&v| v < -0.99) && x.iter().any(|&v| v > 0.99));
        let mut c = vec![0.0f32; 20_000];
        uniform_candidates(&mut rng, &mut c);
        assert!(c.iter().all(|v| (-1.0..1.0).contains(v)));
        let mean = c.iter().map(|&v| v as f64).sum::<f64>() / c.len() as f64;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!(c.iter().any(|&v| v < -0.99) && c.iter().any(|&v| v > 0.99));
        assert!(c.iter().all(|&v| ((v + 1.0) * 32768.0).fract() == 0.0));
    }

    #[test]
    fn the_best_candidate_is_the_arg_max_of_its_batch() {
        let pts: Vec<Vec<f64>> = (0..6).map(|i| vec![i as f64 / 6.0 - 0.5; 3]).collect();
        let y: Vec<f64> = (0..6).map(|i| (i as f64).sin()).collect();
        let gp = Gp::fit(&pts, &y, 0.5, 1e-10).unwrap();
        let ucb = Ucb::new(&gp, 3.0);
        let (x, u) = best_candidate(&ucb, 500, &mut seed::rng(3)).unwrap();
        // Replay the same draws and score each point one at a time in f64: the f32 ranking may
        // only swap near-ties.
        let mut rng = seed::rng(3);
        let mut all = vec![0.0f32; 500 * 3];
        uniform_candidates(&mut rng, &mut all);
        let best = all
            .chunks_exact(3)
            .map(|p| ucb.value(&p.iter().map(|&v| v as f64).collect::<Vec<_>>()))
            .fold(f64::NEG_INFINITY, f64::max);
        let (_, y_std) = gp.target_scale();
        assert!(u <= best && best - u < 1e-4 * y_std, "{u} vs {best}");
        assert!(
            all.chunks_exact(3)
                .any(|p| p.iter().zip(&x).all(|(&a, &b)| a as f64 == b))
        );
        assert!((ucb.value(&x) - u).abs() < 1e-12);
    }

    /// A GP over `dim` coordinates with `n` scattered points and a length scale at which the
    /// UCB has a real slope everywhere in the box.
    fn sloped(dim: usize, n: usize, length_scale: f64) -> Gp {
        let mut rng = seed::rng(90);
        let pts: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                let mut x = vec![0.0; dim];
                uniform_box(&mut rng, &mut x);
                x
            })
            .collect();
        let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.9).sin()).collect();
        Gp::fit(&pts, &y, length_scale, 1e-10).unwrap()
    }

    #[test]
    fn random_only_never_polishes_the_best_candidate() {
        let gp = sloped(4, 8, 0.7);
        let ucb = Ucb::new(&gp, 3.0);
        let random_only = Polish {
            starts: LbfgsbStarts::RandomOnly,
            ..Polish::default()
        };
        // Without restarts, random-only is the best candidate itself; the default polishes it.
        let raw = maximise_with(&ucb, 200, 0, random_only, &mut seed::rng(12));
        let (x, u) = best_candidate(&ucb, 200, &mut seed::rng(12)).unwrap();
        assert_eq!((raw.x.clone(), raw.ucb), (x.clone(), u));
        assert_eq!(raw.profile.local_runs, 0);
        let polished = maximise_with(&ucb, 200, 0, Polish::default(), &mut seed::rng(12));
        assert!(polished.ucb > u, "{} vs {u}", polished.ucb);
        assert_eq!(polished.profile.local_runs, 1);
        // With one restart: one L-BFGS-B run from the random start, which beats the raw
        // candidate here; the default makes two runs and is at least as good.
        let one = maximise_with(&ucb, 200, 1, random_only, &mut seed::rng(13));
        assert_eq!(one.profile.local_runs, 1);
        let mut rng = seed::rng(13);
        let mut start = vec![0.0; 4];
        uniform_box(&mut rng, &mut start);
        let from_start = local_maximise(&ucb, &start, &mut |_| {});
        let (_, cand) = best_candidate(&ucb, 200, &mut rng).unwrap();
        let want = if cand > from_start.ucb {
            cand
        } else {
            from_start.ucb
        };
        assert_eq!(one.ucb, want);
        let both = maximise_with(&ucb, 200, 1, Polish::default(), &mut seed::rng(13));
        assert_eq!(both.profile.local_runs, 2);
        assert!(both.ucb >= one.ucb);
    }

    #[test]
    fn an_unconverged_run_is_stopped_by_the_budget_and_dropped() {
        // The budget is scipy's 15 000 evaluations over the dim + 1 of a difference gradient.
        assert_eq!(Unconverged::Drop.budget(321), Some(46));
        assert_eq!(Unconverged::Drop.budget(331), Some(45));
        assert_eq!(Unconverged::Keep.budget(321), None);
        let gp = sloped(6, 10, 1.5);
        let ucb = Ucb::new(&gp, 3.0);
        let mut x0 = vec![0.0; 6];
        uniform_box(&mut seed::rng(14), &mut x0);
        let free = local_maximise(&ucb, &x0, &mut |_| {});
        assert!(!free.over_budget && free.evaluations > 20, "{free:?}");
        let cut = local_maximise_within(&ucb, &x0, Some(3), &mut |_| {});
        assert!(cut.over_budget && !cut.converged, "{cut:?}");
        assert!(
            cut.evaluations > 3 && cut.evaluations < free.evaluations,
            "{cut:?}"
        );
        // Unbudgeted, the same search is the same as before the budget existed.
        let same = local_maximise_within(&ucb, &x0, None, &mut |_| {});
        assert_eq!((same.x, same.evaluations), (free.x, free.evaluations));
        // In 7499 dimensions the budget is 2 evaluations: every run is dropped, and the
        // suggestion is the raw best candidate.
        let d = 7499;
        assert_eq!(Unconverged::Drop.budget(d), Some(2));
        let gp = sloped(d, 5, 100.0);
        let ucb = Ucb::new(&gp, 3.0);
        let authors = Polish {
            starts: LbfgsbStarts::RandomOnly,
            unconverged: Unconverged::Drop,
        };
        let m = maximise_with(&ucb, 20, 2, authors, &mut seed::rng(15));
        assert_eq!((m.profile.local_runs, m.profile.dropped), (2, 2));
        let mut rng = seed::rng(15);
        let mut skip = vec![0.0; 2 * d];
        uniform_box(&mut rng, &mut skip);
        let (x, _) = best_candidate(&ucb, 20, &mut rng).unwrap();
        assert_eq!(m.x, x);
        let kept = maximise_with(
            &ucb,
            20,
            2,
            Polish {
                unconverged: Unconverged::Keep,
                ..authors
            },
            &mut seed::rng(15),
        );
        assert_eq!(kept.profile.dropped, 0);
        assert!(kept.ucb > m.ucb);
    }

    #[test]
    fn maximise_is_at_least_as_good_as_its_best_candidate() {
        let pts: Vec<Vec<f64>> = (0..8).map(|i| vec![(i as f64 * 0.37).sin(); 4]).collect();
        let y: Vec<f64> = (0..8).map(|i| (i as f64 * 1.3).cos()).collect();
        let gp = Gp::fit(&pts, &y, 0.7, 1e-10).unwrap();
        let ucb = Ucb::new(&gp, 3.0);
        let m = maximise(&ucb, 200, 1, &mut seed::rng(11));
        let mut rng = seed::rng(11);
        let mut skip = vec![0.0; 4];
        uniform_box(&mut rng, &mut skip); // the restart
        let (_, u) = best_candidate(&ucb, 200, &mut rng).unwrap();
        assert!(m.ucb >= u, "{} < {u}", m.ucb);
        assert!(m.x.iter().all(|v| (LOWER..=UPPER).contains(v)));
        assert!(m.profile.local_evaluations > 0);
    }
}
