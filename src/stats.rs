//! Significance tests for comparing conditions across repetitions.
//!
//! The study compares conditions by their runs (repetitions), which are few (5-20), so the
//! Mann-Whitney U test is computed *exactly* for small samples (all rank splits enumerated by
//! dynamic programming, ties given mid-ranks and the null distribution built from those same
//! mid-ranks), and by the normal approximation with tie correction only when both samples are
//! large. This matches `scipy.stats.mannwhitneyu(method="exact")` when there are no ties.
//!
//! Beside it, what turns several tests into a verdict (docs/REPLICATION.md, "The fair
//! analysis"): the same test's one-sided mid-p ([`Alternative::GreaterMidP`]) and its p from a
//! reported U and n ([`u_test_p`], for tables that kept U but not the runs), Holm's step-down
//! correction within one experiment ([`holm`]) and Stouffer's weighted Z across independent
//! samples of one finding ([`stouffer`]).

/// The result of a two-sided Mann-Whitney U test of `a` against `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MannWhitney {
    /// U statistic of `a`: the number of pairs (x in a, y in b) with x > y, ties counting ½.
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Whether `p` is exact (enumeration) or from the normal approximation.
    pub exact: bool,
}

/// Largest `len(a) + len(b)` for which the exact distribution is enumerated.
const EXACT_LIMIT: usize = 40;

/// U statistic of `a`: pairs with a > b, ties counting one half.
pub fn u_statistic(a: &[f64], b: &[f64]) -> f64 {
    let mut u = 0.0;
    for &x in a {
        for &y in b {
            if x > y {
                u += 1.0;
            } else if x == y {
                u += 0.5;
            }
        }
    }
    u
}

/// Which way a Mann-Whitney test looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alternative {
    /// `a` and `b` differ, either way (the study's per-experiment tests).
    TwoSided,
    /// `a` tends to be larger than `b`, as a one-sided *mid-p*: P(U' > U) + ½·P(U' = U) under
    /// the null. These are the one-sided tests a finding predicts, which Stouffer's method
    /// combines: an exact rank test's plain one-sided p is discrete and is 1 for a complete
    /// reversal, which Stouffer's normal quantile turns into −∞; the mid-p lies strictly
    /// inside (0, 1) and is uniform on average under the null (Lancaster 1961), so combined
    /// p-values are neither too large nor infinite. For large samples it is the normal
    /// approximation without continuity correction.
    GreaterMidP,
}

/// Two-sided Mann-Whitney U test. Returns `None` when either sample is empty or holds NaN.
pub fn mann_whitney(a: &[f64], b: &[f64]) -> Option<MannWhitney> {
    mann_whitney_with(a, b, Alternative::TwoSided)
}

/// The Mann-Whitney U test of `a` against `b` in the direction `alternative`: exact for
/// `len(a) + len(b) <= 40` (over the observed mid-ranks), else the tie-corrected normal
/// approximation with continuity correction. `None` when either sample is empty or holds NaN.
pub fn mann_whitney_with(a: &[f64], b: &[f64], alternative: Alternative) -> Option<MannWhitney> {
    if a.is_empty() || b.is_empty() || a.iter().chain(b).any(|v| v.is_nan()) {
        return None;
    }
    let u = u_statistic(a, b);
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let (p, exact) = u_p_value(u, a.len(), b.len(), &pooled, alternative);
    Some(MannWhitney { u, p, exact })
}

/// The p-value of a reported `U` of `n1` against `n2` runs, as [`mann_whitney_with`] computes
/// it for samples without ties: what a table that gives U and n (and not the runs) lets anyone
/// recompute. `None` when `u` is not a whole number in `0..=n1·n2` (a half means ties, whose
/// distribution depends on the values) or a sample is empty.
pub fn u_test_p(u: f64, n1: usize, n2: usize, alternative: Alternative) -> Option<MannWhitney> {
    if n1 == 0 || n2 == 0 || u.fract() != 0.0 || !(0.0..=(n1 * n2) as f64).contains(&u) {
        return None;
    }
    // Distinct values 1..=n1+n2: any samples with this U have these ranks' distribution.
    let pooled: Vec<f64> = (1..=n1 + n2).map(|r| r as f64).collect();
    let (p, exact) = u_p_value(u, n1, n2, &pooled, alternative);
    Some(MannWhitney { u, p, exact })
}

/// The p-value of `u` (the U of the first `n1` of `pooled` against the other `n2`) and whether
/// it is exact. For the exact test only the multiset of mid-ranks matters, and `u` fixes the
/// first sample's rank sum.
fn u_p_value(
    u: f64,
    n1: usize,
    n2: usize,
    pooled: &[f64],
    alternative: Alternative,
) -> (f64, bool) {
    let mean = (n1 * n2) as f64 / 2.0;
    if n1 + n2 <= EXACT_LIMIT {
        // Mid-ranks of the pooled sample, doubled to stay integral.
        let ranks2 = doubled_midranks(pooled);
        // Distribution of the doubled rank sum of n1 items drawn from the pooled ranks:
        // count[k][s] = ways to choose k items with doubled rank sum s.
        let max: usize = ranks2.iter().sum();
        let mut count = vec![vec![0f64; max + 1]; n1 + 1];
        count[0][0] = 1.0;
        for &r in &ranks2 {
            for k in (1..=n1).rev() {
                for s in (r..=max).rev() {
                    let add = count[k - 1][s - r];
                    if add != 0.0 {
                        count[k][s] += add;
                    }
                }
            }
        }
        let total: f64 = count[n1].iter().sum();
        // U = R1 - n1(n1+1)/2, so in doubled units R1 = 2U + n1(n1+1), and |U - mean| orders
        // like |R1 - E[R1]|.
        let observed2 = (2.0 * u) as i64 + (n1 * (n1 + 1)) as i64;
        let expected2 = (n1 * (n1 + n2 + 1)) as i64; // 2·E[R1]
        let dev = (observed2 - expected2).abs();
        let extreme: f64 = count[n1]
            .iter()
            .enumerate()
            .filter(|(s, _)| match alternative {
                Alternative::TwoSided => (*s as i64 - expected2).abs() >= dev,
                Alternative::GreaterMidP => *s as i64 >= observed2,
            })
            .map(|(s, c)| match alternative {
                Alternative::GreaterMidP if s as i64 == observed2 => 0.5 * c,
                _ => *c,
            })
            .sum();
        return ((extreme / total).min(1.0), true);
    }
    let n = (n1 + n2) as f64;
    let tie_term: f64 = tie_groups(pooled)
        .into_iter()
        .map(|t| (t * t * t - t) as f64)
        .sum();
    let var = (n1 * n2) as f64 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
    if var <= 0.0 {
        return (1.0, false);
    }
    // Continuity correction, as scipy's default.
    let p = match alternative {
        Alternative::TwoSided => {
            let z = ((u - mean).abs() - 0.5).max(0.0) / var.sqrt();
            2.0 * normal_sf(z)
        }
        Alternative::GreaterMidP => normal_sf((u - mean) / var.sqrt()),
    };
    (p.min(1.0), false)
}

/// Twice the mid-rank of every value (ranks from 1), in input order.
fn doubled_midranks(v: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
    let mut out = vec![0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        // Ranks i+1 ..= j+1; twice their mean is i + j + 2.
        for &k in &idx[i..=j] {
            out[k] = i + j + 2;
        }
        i = j + 1;
    }
    out
}

fn tie_groups(v: &[f64]) -> Vec<usize> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let mut j = i;
        while j + 1 < s.len() && s[j + 1] == s[i] {
            j += 1;
        }
        out.push(j - i + 1);
        i = j + 1;
    }
    out
}

/// Holm's step-down correction of `p` (any order; the result is in the same order): the
/// smallest p times m, the next times m − 1, ..., each corrected value at least the one
/// before it (the step-down's monotonicity) and at most 1.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| p[i].total_cmp(&p[j]));
    let mut out = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (k, &i) in order.iter().enumerate() {
        running = running.max(((m - k) as f64 * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// The result of Stouffer's weighted Z method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stouffer {
    /// Z = Σ wᵢ zᵢ / √(Σ wᵢ²), with zᵢ = Φ⁻¹(1 − pᵢ).
    pub z: f64,
    /// The combined one-sided p-value, 1 − Φ(Z).
    pub p: f64,
}

/// Stouffer's weighted Z method over independent one-sided p-values (Whitlock 2005; scipy's
/// `combine_pvalues(method="stouffer")`): each p becomes the normal quantile it cuts off,
/// the quantiles are summed with `weights`, and the sum, rescaled to unit variance, is
/// referred to the normal again. `None` for no tests, unequal lengths, a p outside (0, 1)
/// (whose quantile is infinite) or a weight that is not positive and finite.
pub fn stouffer(p: &[f64], weights: &[f64]) -> Option<Stouffer> {
    let valid = |x: &f64| *x > 0.0 && *x < 1.0;
    if p.is_empty()
        || p.len() != weights.len()
        || !p.iter().all(valid)
        || !weights.iter().all(|w| w.is_finite() && *w > 0.0)
    {
        return None;
    }
    let sum: f64 = p.iter().zip(weights).map(|(p, w)| w * normal_isf(*p)).sum();
    let norm = weights.iter().map(|w| w * w).sum::<f64>().sqrt();
    let z = sum / norm;
    Some(Stouffer { z, p: normal_sf(z) })
}

/// The z with upper tail `p` (Φ⁻¹(1 − p)) for `p` in (0, 1), by bisection on [`normal_sf`] to
/// its own precision (relative 1.2e-7 in the tail), within ±40.
pub fn normal_isf(p: f64) -> f64 {
    let (mut lo, mut hi) = (-40.0_f64, 40.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        // normal_sf falls with z: a tail above p means z lies further right.
        if normal_sf(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Upper tail of the standard normal, via the complementary error function.
pub fn normal_sf(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// erfc by the Numerical Recipes Chebyshev fit (relative error < 1.2e-7): plenty for p-values.
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complete_separation_of_five_and_five_gives_the_smallest_p() {
        let a = [6.0, 7.0, 8.0, 9.0, 10.0];
        let b = [1.0, 2.0, 3.0, 4.0, 5.0];
        let r = mann_whitney(&a, &b).unwrap();
        assert_eq!(r.u, 25.0);
        assert!(r.exact);
        // 2 / C(10, 5) = 2 / 252.
        assert!((r.p - 2.0 / 252.0).abs() < 1e-12, "{}", r.p);
        assert_eq!(mann_whitney(&b, &a).unwrap().p, r.p);
    }

    #[test]
    fn matches_scipy_exact_values() {
        // Values from scipy 1.x, mannwhitneyu(a, b, method="exact"):
        // [1,4,6,8,9] vs [2,3,5,7,10] -> U = 13, p = 1.0.
        let r = mann_whitney(&[1.0, 4.0, 6.0, 8.0, 9.0], &[2.0, 3.0, 5.0, 7.0, 10.0]).unwrap();
        assert_eq!(r.u, 13.0);
        assert!((r.p - 1.0).abs() < 1e-12, "{}", r.p);
        // [1,2,5] vs [3,4,6,7] -> U = 2, p = 0.228571.
        let r = mann_whitney(&[1.0, 2.0, 5.0], &[3.0, 4.0, 6.0, 7.0]).unwrap();
        assert_eq!(r.u, 2.0);
        assert!((r.p - 0.228_571_428).abs() < 1e-6, "{}", r.p);
    }

    #[test]
    fn ties_and_identical_samples() {
        let r = mann_whitney(&[1.0, 1.0, 1.0], &[1.0, 1.0, 1.0]).unwrap();
        assert_eq!(r.u, 4.5);
        assert_eq!(r.p, 1.0);
        // With ties the null distribution is over the mid-ranks actually observed; brute-force
        // enumeration of all 70 splits in Python gives p = 12/70 (scipy's "exact" ignores ties
        // and reports 0.114).
        let r = mann_whitney(&[2.0, 2.0, 3.0, 3.0], &[1.0, 1.0, 2.0, 2.0]).unwrap();
        assert_eq!(r.u, 14.0);
        assert!((r.p - 12.0 / 70.0).abs() < 1e-12, "{}", r.p);
        assert!(mann_whitney(&[], &[1.0]).is_none());
        assert!(mann_whitney(&[f64::NAN], &[1.0]).is_none());
    }

    #[test]
    fn a_reported_u_and_n_give_the_p_of_samples_without_ties() {
        let a = [1.0, 4.0, 6.0, 8.0, 9.0];
        let b = [2.0, 3.0, 5.0, 7.0, 10.0];
        let runs = mann_whitney(&a, &b).unwrap();
        assert_eq!(u_test_p(13.0, 5, 5, Alternative::TwoSided), Some(runs));
        // The 20-run follow-up's table (docs/REPLICATION.md): U = 113 and 59 of 20 against 20.
        let p = |u| u_test_p(u, 20, 20, Alternative::TwoSided).unwrap().p;
        assert_eq!(format!("{:.3}", p(113.0)), "0.018");
        assert_eq!(format!("{:.1e}", p(59.0)), "6.0e-5");
        // 20 + 21 runs: the normal approximation, as for runs.
        let (x, y): (Vec<f64>, Vec<f64>) = (
            (0..20).map(f64::from).collect(),
            (0..21).map(|i| f64::from(i) + 7.5).collect(),
        );
        let runs = mann_whitney(&x, &y).unwrap();
        assert_eq!(u_test_p(runs.u, 20, 21, Alternative::TwoSided), Some(runs));
        assert!(
            u_test_p(12.5, 5, 5, Alternative::TwoSided).is_none(),
            "a half U means ties"
        );
        assert!(u_test_p(26.0, 5, 5, Alternative::TwoSided).is_none());
        assert!(u_test_p(0.0, 0, 5, Alternative::TwoSided).is_none());
    }

    #[test]
    fn the_one_sided_mid_p_counts_half_the_observed_outcome() {
        let hi = [6.0, 7.0, 8.0, 9.0, 10.0];
        let lo = [1.0, 2.0, 3.0, 4.0, 5.0];
        // Complete separation in the predicted direction: 1 of C(10, 5) = 252 splits, halved.
        let r = mann_whitney_with(&hi, &lo, Alternative::GreaterMidP).unwrap();
        assert!(r.exact);
        assert!((r.p - 1.0 / 504.0).abs() < 1e-15, "{}", r.p);
        // Reversed: everything else plus half of itself, never 1.
        let r = mann_whitney_with(&lo, &hi, Alternative::GreaterMidP).unwrap();
        assert!((r.p - 503.0 / 504.0).abs() < 1e-15, "{}", r.p);
        // U at the null's centre (12.5 is impossible without ties; 13 of 25): symmetric
        // neighbours, so the mid-p of U and of 25 − U sum to 1.
        let up = u_test_p(13.0, 5, 5, Alternative::GreaterMidP).unwrap().p;
        let down = u_test_p(12.0, 5, 5, Alternative::GreaterMidP).unwrap().p;
        assert!((up + down - 1.0).abs() < 1e-12 && up < 0.5, "{up} {down}");
        // Large samples: the normal approximation without continuity correction,
        // 1 − Φ((U − n₁n₂/2) / σ); for 30 against 30, U = 640: z = 190 / √4575.
        let a: Vec<f64> = (0..30).map(|i| f64::from(i) + 10.5).collect();
        let b: Vec<f64> = (0..30).map(f64::from).collect();
        let r = mann_whitney_with(&a, &b, Alternative::GreaterMidP).unwrap();
        assert_eq!(r.u, 710.0);
        assert!(!r.exact);
        let z = (710.0 - 450.0) / (900.0_f64 * 61.0 / 12.0).sqrt();
        assert!((r.p - normal_sf(z)).abs() < 1e-15);
    }

    #[test]
    fn holm_multiplies_by_rank_and_keeps_the_step_down_monotone() {
        // The 20-run follow-up's four rugged tests (docs/REPLICATION.md).
        let h = holm(&[0.018, 6.0e-5, 0.0195, 0.0026]);
        let want = [0.036, 2.4e-4, 0.036, 0.0078];
        for (got, w) in h.iter().zip(want) {
            assert!((got - w).abs() < 1e-12, "{h:?}");
        }
        // The largest would be 0.0195 × 1 but may not fall below the 0.018 × 2 before it.
        assert_eq!(holm(&[0.6, 0.9]), vec![1.0, 1.0], "capped at 1");
        assert!(holm(&[]).is_empty());
    }

    #[test]
    fn stouffer_matches_the_normal_quantiles_it_is_defined_by() {
        // By hand from the normal table: Φ⁻¹(0.95) = 1.644854, Φ⁻¹(0.975) = 1.959964, so for
        // p = 0.05 and 0.025 with equal weights Z = 3.604818 / √2 = 2.548991, p = 0.0054018.
        let s = stouffer(&[0.05, 0.025], &[1.0, 1.0]).unwrap();
        assert!((s.z - 2.548_991).abs() < 1e-5, "{}", s.z);
        assert!((s.p - 0.005_401_8).abs() < 1e-6, "{}", s.p);
        // Weighted (p = 0.1, 0.05, 0.02, 0.3 with weights 1, 2, 3, 4), by the formula of
        // scipy's combine_pvalues(method="stouffer") evaluated with Python's
        // statistics.NormalDist (Wichura's AS241 quantile): Z = 2.3424464, p = 0.0095789.
        // (scipy itself was not at hand to run; its documented example was not checked.)
        let s = stouffer(&[0.1, 0.05, 0.02, 0.3], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!((s.z - 2.342_446_4).abs() < 1e-5, "{}", s.z);
        assert!((s.p - 0.009_578_9).abs() < 1e-6, "{}", s.p);
        // A single test is itself; scaling all weights changes nothing.
        let one = stouffer(&[0.03], &[7.0]).unwrap();
        assert!((one.p - 0.03).abs() < 1e-8, "{}", one.p);
        let scaled = stouffer(&[0.1, 0.05, 0.02, 0.3], &[2.0, 4.0, 6.0, 8.0]).unwrap();
        assert!((scaled.z - s.z).abs() < 1e-12);
        assert!((normal_isf(0.025) - 1.959_964).abs() < 1e-6);
        assert!((normal_isf(1e-9) - 5.997_807).abs() < 1e-5);
        assert!(stouffer(&[1.0], &[1.0]).is_none(), "an infinite quantile");
        assert!(stouffer(&[0.5], &[0.0]).is_none());
        assert!(stouffer(&[], &[]).is_none());
    }

    #[test]
    fn large_samples_use_the_normal_approximation() {
        let a: Vec<f64> = (0..30).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..30).map(|i| i as f64 + 10.5).collect();
        let r = mann_whitney(&a, &b).unwrap();
        assert!(!r.exact);
        // scipy mannwhitneyu(method="asymptotic"), continuity-corrected: U = 190, p = 1.2477e-4.
        assert_eq!(r.u, 190.0);
        assert!((r.p - 1.2477e-4).abs() < 1e-6, "{}", r.p);
    }
}
