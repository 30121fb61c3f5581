//! The GP against scikit-learn's `GaussianProcessRegressor` (SPEC §5.1: mean and std to 1e-6
//! relative), and the UCB's gradient and box constraints.
//!
//! Reference vectors: every `*.json` in the folder named by `LAMARCK_GP_VECTORS`, by default the
//! copy in `tests/data` (so a clean clone is self-contained).

use lamarck::learn::acquisition::{self, LOWER, UPPER, Ucb};
use lamarck::learn::gp::Gp;
use lamarck::seed;
use rand::RngExt;
use serde::Deserialize;
use std::path::PathBuf;

#[derive(Deserialize)]
struct Vectors {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct Case {
    d: usize,
    length_scale: f64,
    alpha: f64,
    normalize_y: bool,
    kappa: f64,
    X: Vec<Vec<f64>>,
    y: Vec<f64>,
    test: Vec<Vec<f64>>,
    mean: Vec<f64>,
    std: Vec<f64>,
    ucb: Vec<f64>,
}

const REL: f64 = 1e-6;

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

/// How far a reference std can be off from f64 rounding alone. Both scikit-learn and this GP
/// form the standardised variance as `1 − vᵀv`, which carries a few ulps of 1 (here 4ε) of
/// absolute rounding error whatever the variance; at a test point that duplicates a training
/// point the variance is ~α = 1e-10, and those ulps are ~1e-6 of it. (Computed at 40 digits with
/// mpmath, scikit-learn's own std there is off by 1.07e-6 and 1.15e-6 relative in cases 0 and
/// 1; see `reference_std_at_duplicates_matches_the_exact_posterior`.) In original units:
/// `Δσ ≈ Δσ_n² · y_std / (2 σ_n)`.
fn std_floor(std: f64, y_std: f64) -> f64 {
    let std_n = std / y_std;
    4.0 * f64::EPSILON * y_std / (2.0 * std_n)
}

/// A std within 1e-6 relative, or within the rounding floor of the `1 − vᵀv` formula.
fn std_close(got: f64, want: f64, y_std: f64) -> bool {
    (got - want).abs() <= (REL * want.abs()).max(std_floor(want, y_std))
}

fn cases() -> Vec<(String, Case)> {
    let dir = std::env::var_os("LAMARCK_GP_VECTORS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data"));
    // Every *.json at the folder's top level is a GP vector file; other tools' fixtures
    // (tests/data/ddpg/) live in subfolders.
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read GP vector folder {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no *.json in {}", dir.display());
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let v: Vectors = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{} is not a GP vector file: {e}", f.display()));
        for (i, c) in v.cases.into_iter().enumerate() {
            out.push((format!("{} case {i}", f.display()), c));
        }
    }
    out
}

fn fit(c: &Case) -> Gp {
    assert!(c.normalize_y, "the GP always standardises targets");
    assert!(c.X.iter().chain(&c.test).all(|p| p.len() == c.d));
    Gp::fit(&c.X, &c.y, c.length_scale, c.alpha).unwrap()
}

#[test]
fn mean_std_and_ucb_match_sklearn() {
    let mut checked = 0;
    let mut floored = 0;
    for (name, c) in cases() {
        let gp = fit(&c);
        let (_, y_std) = gp.target_scale();
        let ucb = Ucb::new(&gp, c.kappa);
        for (j, x) in c.test.iter().enumerate() {
            let (m, s) = gp.predict(x);
            assert!(
                close(m, c.mean[j], REL),
                "{name} point {j}: mean {m} vs {}",
                c.mean[j]
            );
            assert!(
                std_close(s, c.std[j], y_std),
                "{name} point {j}: std {s} vs {}",
                c.std[j]
            );
            let u = ucb.value(x);
            let u_tol = REL * c.ucb[j].abs() + c.kappa * std_floor(c.std[j], y_std);
            assert!(
                (u - c.ucb[j]).abs() <= u_tol,
                "{name} point {j}: ucb {u} vs {}",
                c.ucb[j]
            );
            // The gradient path computes the same posterior.
            let p = gp.predict_grad(x);
            assert!(close(p.mean, c.mean[j], REL), "{name} {j}: {}", p.mean);
            assert!(std_close(p.std, c.std[j], y_std), "{name} {j}: {}", p.std);
            floored += usize::from(std_floor(c.std[j], y_std) > REL * c.std[j]);
            checked += 1;
        }
    }
    assert!(checked >= 50, "only {checked} test points");
    // The floor must stay the exception (test points that duplicate a training point).
    assert!(
        floored <= 3,
        "{floored} std values needed the rounding floor"
    );
}

/// The batched (GEMM) posterior used for candidate scoring: the mean to 1e-6 relative like the
/// single-point path; the std to 1e-6 relative *or* 1e-6 of the prior std, because
/// `‖c‖² + ‖x‖² − 2c·x` loses about `ε‖x‖²` to cancellation, which shows in the std of test
/// points that coincide with a training point (std ~1e-5 there).
#[test]
fn the_batched_posterior_matches_sklearn() {
    for (name, c) in cases() {
        let gp = fit(&c);
        let (_, y_std) = gp.target_scale();
        let flat: Vec<f64> = c.test.iter().flatten().copied().collect();
        let mut mean = vec![0.0; c.test.len()];
        let mut std = vec![0.0; c.test.len()];
        gp.predict_batch(&flat, &mut mean, &mut std);
        for j in 0..c.test.len() {
            assert!(
                close(mean[j], c.mean[j], REL),
                "{name} {j}: mean {} vs {}",
                mean[j],
                c.mean[j]
            );
            let tol = (REL * c.std[j]).max(1e-6 * y_std);
            assert!(
                (std[j] - c.std[j]).abs() <= tol,
                "{name} {j}: std {} vs {}",
                std[j],
                c.std[j]
            );
        }
    }
}

#[test]
fn ucb_gradient_matches_central_differences() {
    let mut rng = seed::rng(seed::derive(1, 0, 0, seed::Purpose::Analysis));
    let mut checked = 0;
    for (name, c) in cases() {
        let gp = fit(&c);
        let ucb = Ucb::new(&gp, c.kappa);
        for t in 0..5 {
            // Random points in the box, and near (not at) a training point where σ is small.
            let x: Vec<f64> = if t < 4 {
                (0..c.d).map(|_| rng.random_range(-1.0..1.0)).collect()
            } else {
                c.X[0]
                    .iter()
                    .map(|v| v + rng.random_range(-0.05..0.05))
                    .collect()
            };
            let (_, g) = ucb.value_grad(&x);
            let h = 1e-5;
            let fd: Vec<f64> = (0..c.d)
                .map(|p| {
                    let mut a = x.clone();
                    let mut b = x.clone();
                    a[p] += h;
                    b[p] -= h;
                    (ucb.value(&a) - ucb.value(&b)) / (2.0 * h)
                })
                .collect();
            let norm = fd.iter().map(|v| v * v).sum::<f64>().sqrt();
            let err = g
                .iter()
                .zip(&fd)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(norm > 0.0, "{name}: flat acquisition");
            assert!(
                err / norm < 1e-4,
                "{name} point {t}: relative gradient error {}",
                err / norm
            );
            checked += 1;
        }
    }
    assert!(checked >= 15);
}

/// A GP whose UCB pulls outward (targets grow with ‖x‖), so L-BFGS-B presses on the bounds.
fn outward_gp(dim: usize, n: usize, length_scale: f64, stream: u64) -> Gp {
    let mut rng = seed::rng(stream);
    let pts: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect())
        .collect();
    let y: Vec<f64> = pts
        .iter()
        .map(|p| {
            p.iter()
                .enumerate()
                .map(|(i, v)| v * if i % 2 == 0 { 3.0 } else { -2.0 })
                .sum()
        })
        .collect();
    Gp::fit(&pts, &y, length_scale, 1e-10).unwrap()
}

#[test]
fn lbfgsb_never_evaluates_outside_the_box() {
    for (dim, n, ls, runs) in [(321, 50, 10.0, 3), (2, 10, 0.5, 40), (10, 30, 1.0, 20)] {
        let mut pressed = 0u64;
        for run in 0..runs {
            let gp = outward_gp(dim, n, ls, 1000 + run);
            let ucb = Ucb::new(&gp, 3.0);
            let mut rng = seed::rng(run);
            // Starts on, inside and (deliberately) outside the box: the solver projects them.
            let x0: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.3..1.3)).collect();
            let mut evaluations = 0usize;
            let mut outside = 0usize;
            let mut on_bound = 0usize;
            let r = acquisition::local_maximise(&ucb, &x0, &mut |p: &[f64]| {
                evaluations += 1;
                outside += p.iter().filter(|v| !(LOWER..=UPPER).contains(*v)).count();
                on_bound += p.iter().filter(|v| v.abs() == 1.0).count();
            });
            assert_eq!(
                outside, 0,
                "{dim}-D run {run}: {outside} coordinates left the box"
            );
            assert!(evaluations > 1 && evaluations == r.evaluations);
            pressed += u64::from(on_bound > 0);
            assert!(r.x.iter().all(|v| (LOWER..=UPPER).contains(v)));
            let start: Vec<f64> = x0.iter().map(|v| v.clamp(LOWER, UPPER)).collect();
            assert!(
                r.ucb >= ucb.value(&start),
                "{dim}-D run {run}: L-BFGS-B made UCB worse"
            );
        }
        // The check has teeth only if the solver pushes against the bounds.
        assert!(
            2 * pressed >= runs,
            "{dim}-D: bounds active in only {pressed} of {runs} runs"
        );
    }
}

#[test]
fn maximise_returns_points_in_the_box() {
    for run in 0..3 {
        let gp = outward_gp(321, 50, 10.0, 77 + run);
        let ucb = Ucb::new(&gp, 3.0);
        let m = acquisition::maximise(&ucb, 2000, 1, &mut seed::rng(run));
        assert!(m.x.len() == 321 && m.x.iter().all(|v| (LOWER..=UPPER).contains(v)));
        assert!((ucb.value(&m.x) - m.ucb).abs() < 1e-12);
    }
}

/// At the three test points that duplicate a training point the variance is at the rounding
/// floor of `1 − vᵀv`, so the comparison with scikit-learn above can only be as tight as its
/// rounding. Against the exact posterior (40-digit mpmath, `tests/data/exact_duplicate_std.py`)
/// this GP is still within 1e-6 relative.
#[test]
fn reference_std_at_duplicates_matches_the_exact_posterior() {
    const EXACT: [(usize, usize, f64); 3] = [
        (0, 0, 1.962_691_367_884_194_3e-5),
        (1, 0, 2.344_254_907_751_585_6e-5),
        (2, 0, 1.613_384_275_373_946_4e-5),
    ];
    let default_dir = std::env::var_os("LAMARCK_GP_VECTORS").is_none();
    if !default_dir {
        return; // the constants belong to the bundled vectors only
    }
    let all = cases();
    for (case, point, exact) in EXACT {
        let c = &all[case].1;
        assert!(
            c.X.contains(&c.test[point]),
            "case {case} point {point} is not a duplicate"
        );
        let (_, s) = fit(c).predict(&c.test[point]);
        assert!(
            close(s, exact, REL),
            "case {case}: std {s} vs exact {exact}"
        );
    }
}
