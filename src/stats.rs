//! Significance tests for comparing conditions across repetitions.
//!
//! The study compares conditions by their runs (repetitions), which are few (5-20), so the
//! Mann-Whitney U test is computed *exactly* for small samples (all rank splits enumerated by
//! dynamic programming, ties given mid-ranks and the null distribution built from those same
//! mid-ranks), and by the normal approximation with tie correction only when both samples are
//! large. This matches `scipy.stats.mannwhitneyu(method="exact")` when there are no ties.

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

/// Two-sided Mann-Whitney U test. Returns `None` when either sample is empty or holds NaN.
pub fn mann_whitney(a: &[f64], b: &[f64]) -> Option<MannWhitney> {
    if a.is_empty() || b.is_empty() || a.iter().chain(b).any(|v| v.is_nan()) {
        return None;
    }
    let (n1, n2) = (a.len(), b.len());
    let u = u_statistic(a, b);
    let mean = (n1 * n2) as f64 / 2.0;
    if n1 + n2 <= EXACT_LIMIT {
        // Mid-ranks of the pooled sample, doubled to stay integral.
        let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
        let ranks2 = doubled_midranks(&pooled);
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
        // U = R1 - n1(n1+1)/2, so |U - mean| orders like |R1 - E[R1]|, in doubled units.
        let observed2: usize = ranks2[..n1].iter().sum();
        let expected2 = n1 * (n1 + n2 + 1); // 2·E[R1]
        let dev = (observed2 as i64 - expected2 as i64).abs();
        let extreme: f64 = count[n1]
            .iter()
            .enumerate()
            .filter(|(s, _)| (*s as i64 - expected2 as i64).abs() >= dev)
            .map(|(_, c)| c)
            .sum();
        return Some(MannWhitney {
            u,
            p: (extreme / total).min(1.0),
            exact: true,
        });
    }
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let n = (n1 + n2) as f64;
    let tie_term: f64 = tie_groups(&pooled)
        .into_iter()
        .map(|t| (t * t * t - t) as f64)
        .sum();
    let var = (n1 * n2) as f64 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
    if var <= 0.0 {
        return Some(MannWhitney {
            u,
            p: 1.0,
            exact: false,
        });
    }
    // Continuity correction, as scipy's default.
    let z = ((u - mean).abs() - 0.5).max(0.0) / var.sqrt();
    Some(MannWhitney {
        u,
        p: (2.0 * normal_sf(z)).min(1.0),
        exact: false,
    })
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

/// Upper tail of the standard normal, via the complementary error function.
fn normal_sf(z: f64) -> f64 {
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
