//! The numbers behind the study's curves (SPEC §7): percentiles across repetitions and the
//! centred moving window that smooths them over generations.
//!
//! # Percentiles
//! [`percentile`] interpolates linearly between order statistics (Hyndman & Fan type 7,
//! numpy's and R's default): for `n` sorted values `x₀ ≤ … ≤ xₙ₋₁` and `p ∈ [0, 1]`, with
//! `h = (n − 1)·p`, `k = ⌊h⌋`, the percentile is `x_k + (h − k)·(x_{k+1} − x_k)`. So the median
//! of an even count is the mean of the two middle values, and one value is its own band.
//!
//! # Centred moving window
//! [`smooth_with`] replaces each generation's value by a weighted mean over a window of `w`
//! generations centred *on that generation*. An odd `w = 2m + 1` is the plain mean of
//! generations `g − m … g + m`. An even `w = 2m` cannot be centred on a generation with `w`
//! equal weights (it would sit half a generation off), so it is the classical centred
//! "2×w" moving average: generations `g − m … g + m` with weight 1, except the two outermost,
//! which get ½ (total weight `w`). For the paper's windows: `w = 4` weighs `g−2 … g+2` as
//! ½, 1, 1, 1, ½ (÷ 4); `w = 2` weighs `g−1, g, g+1` as ½, 1, ½ (÷ 2), which also gives even
//! and odd generations of the bidirectional environment (whose goal alternates) equal weight.
//! At the ends, window positions outside the series are dropped and the weighted mean is
//! taken over what remains (the weights are renormalised), so the smoothed series has the
//! same length and the first and last points are not pulled towards zero. `w ≤ 1` leaves the
//! series unchanged.
//!
//! # The authors' window
//! [`Smoothing::Authors`] is the authors' plotting code instead (`analysis/baseline_plot.py:
//! smooth`): `half = ⌊w / 2⌋` and the plain mean of generations `g − half … g + half`, truncated
//! at the ends. So their "window size of 4 generations" averages 5 points with equal weights,
//! and `w = 2` averages 3. It is a report option (`lamarck report --smoothing authors`), not a
//! scenario field: it changes only how stored results are drawn.

/// The `p`-quantile (`p ∈ [0, 1]`) of `sorted` (ascending, non-empty, no NaN) by linear
/// interpolation between order statistics (numpy's default; see the module doc).
///
/// # Panics
/// If `sorted` is empty or `p` is outside `[0, 1]`: callers build both.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    assert!(!sorted.is_empty(), "percentile of no values");
    assert!(
        (0.0..=1.0).contains(&p),
        "percentile p = {p} outside [0, 1]"
    );
    let h = (sorted.len() - 1) as f64 * p;
    let k = h.floor() as usize;
    let frac = h - k as f64;
    match sorted.get(k + 1) {
        Some(&next) if frac > 0.0 => sorted[k] + frac * (next - sorted[k]),
        _ => sorted[k],
    }
}

/// Median and interquartile band of a set of values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// 50th percentile.
    pub median: f64,
    /// 25th percentile.
    pub q25: f64,
    /// 75th percentile.
    pub q75: f64,
}

impl Band {
    /// The band of `values` (any order, non-empty, no NaN).
    pub fn of(values: &[f64]) -> Band {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Band {
            median: percentile(&v, 0.5),
            q25: percentile(&v, 0.25),
            q75: percentile(&v, 0.75),
        }
    }
}

/// Which centred moving window smooths the curves (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Smoothing {
    /// Lamarck's: a `w`-generation window, the classical "2×w" average for even `w`.
    #[default]
    Centred2xw,
    /// The authors' plotting code: `2·⌊w/2⌋ + 1` points with equal weights.
    Authors,
    /// None: every generation's own value, whatever the window.
    None,
}

impl Smoothing {
    /// The name of the `--smoothing` option value.
    pub fn as_str(self) -> &'static str {
        match self {
            Smoothing::Centred2xw => "centred-2xw",
            Smoothing::Authors => "authors",
            Smoothing::None => "none",
        }
    }
}

/// The weights of `mode`'s centred window of `w` generations, from offset `−m` to `+m`.
pub fn window_weights_with(w: usize, mode: Smoothing) -> Vec<f64> {
    if w <= 1 || mode == Smoothing::None {
        return vec![1.0];
    }
    let m = w / 2;
    let mut out = vec![1.0; 2 * m + 1];
    if mode == Smoothing::Centred2xw && w.is_multiple_of(2) {
        out[0] = 0.5;
        out[2 * m] = 0.5;
    }
    out
}

/// `series` smoothed with `mode`'s centred moving window of `w` generations.
pub fn smooth_with(series: &[f64], w: usize, mode: Smoothing) -> Vec<f64> {
    let weights = window_weights_with(w, mode);
    let m = (weights.len() / 2) as isize;
    let n = series.len() as isize;
    (0..n)
        .map(|g| {
            let (mut sum, mut total) = (0.0, 0.0);
            for (j, wt) in weights.iter().enumerate() {
                let i = g + j as isize - m;
                if (0..n).contains(&i) {
                    sum += wt * series[i as usize];
                    total += wt;
                }
            }
            sum / total
        })
        .collect()
}

/// Pearson's correlation of two equally long samples: how far fitness towards one goal
/// predicts fitness towards the other (the fixed-robot analysis). NaN when either sample has
/// no spread (or fewer than two values), where no correlation is defined.
pub fn correlation(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(
        x.len(),
        y.len(),
        "correlation of samples of different lengths"
    );
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    sxy / (sxx * syy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlation_is_pearsons() {
        // numpy.corrcoef([1, 2, 3, 4], [2, 1, 4, 3])[0, 1] = 0.6
        let r = correlation(&[1.0, 2.0, 3.0, 4.0], &[2.0, 1.0, 4.0, 3.0]);
        assert!((r - 0.6).abs() < 1e-12, "{r}");
        let x = [0.3, -1.2, 2.5, 0.0];
        let minus: Vec<f64> = x.iter().map(|v| -2.0 * v + 1.0).collect();
        assert!((correlation(&x, &minus) + 1.0).abs() < 1e-12);
        assert!(
            correlation(&x, &[1.0; 4]).is_nan(),
            "no spread, no correlation"
        );
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        // numpy.percentile([1, 2, 3, 10], [25, 50, 75]) = [1.75, 2.5, 4.75]
        let v = [1.0, 2.0, 3.0, 10.0];
        assert_eq!(percentile(&v, 0.25), 1.75);
        assert_eq!(percentile(&v, 0.5), 2.5);
        assert_eq!(percentile(&v, 0.75), 4.75);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 1.0), 10.0);
        // numpy.percentile([4, 1, 2], [25, 50, 75]) = [1.5, 2, 3]
        let b = Band::of(&[4.0, 1.0, 2.0]);
        assert_eq!((b.q25, b.median, b.q75), (1.5, 2.0, 3.0));
        let one = Band::of(&[-0.5]);
        assert_eq!((one.q25, one.median, one.q75), (-0.5, -0.5, -0.5));
    }

    #[test]
    fn even_windows_are_centred_with_half_weights_at_the_edges() {
        assert_eq!(
            window_weights_with(4, Smoothing::Centred2xw),
            vec![0.5, 1.0, 1.0, 1.0, 0.5]
        );
        assert_eq!(
            window_weights_with(2, Smoothing::Centred2xw),
            vec![0.5, 1.0, 0.5]
        );
        assert_eq!(
            window_weights_with(3, Smoothing::Centred2xw),
            vec![1.0, 1.0, 1.0]
        );
        assert_eq!(window_weights_with(1, Smoothing::Centred2xw), vec![1.0]);
        assert_eq!(window_weights_with(0, Smoothing::Centred2xw), vec![1.0]);
    }

    #[test]
    fn smoothing_keeps_a_line_in_the_interior_and_renormalises_at_the_ends() {
        let line: Vec<f64> = (0..8).map(|g| g as f64).collect();
        let s = smooth_with(&line, 4, Smoothing::Centred2xw);
        for (g, v) in s.iter().enumerate().take(6).skip(2) {
            assert_eq!(*v, g as f64, "interior point {g}");
        }
        // g = 0 keeps offsets 0, +1, +2 with weights 1, 1, ½: (0 + 1 + 1) / 2.5.
        assert_eq!(s[0], 0.8);
        // g = 7 keeps offsets −2, −1, 0 with weights ½, 1, 1: (2.5 + 6 + 7) / 2.5.
        assert_eq!(s[7], 6.2);
        // An alternating series (bidirectional goal flips) averages out with w = 2.
        let alt = [1.0, -1.0, 1.0, -1.0, 1.0];
        let s = smooth_with(&alt, 2, Smoothing::Centred2xw);
        assert_eq!(&s[1..4], &[0.0, 0.0, 0.0]);
        assert_eq!(s[0], (1.0 - 0.5) / 1.5);
        assert_eq!(smooth_with(&alt, 1, Smoothing::Centred2xw), alt.to_vec());
        assert!(smooth_with(&[], 4, Smoothing::Centred2xw).is_empty());
    }

    #[test]
    fn the_authors_window_is_an_unweighted_mean_of_2_half_plus_1_points_truncated_at_the_ends() {
        use Smoothing::Authors;
        assert_eq!(window_weights_with(4, Authors), vec![1.0; 5]);
        assert_eq!(window_weights_with(2, Authors), vec![1.0; 3]);
        assert_eq!(window_weights_with(5, Authors), vec![1.0; 5]);
        assert_eq!(window_weights_with(1, Authors), vec![1.0]);
        let x = [0.0, 10.0, 0.0, 0.0, 20.0, 0.0];
        let a = smooth_with(&x, 4, Authors);
        // g = 0: mean of x0..x2; g = 1: x0..x3; g = 2: x0..x4; g = 3: x1..x5; g = 4: x2..x5;
        // g = 5: x3..x5.
        let want = [10.0 / 3.0, 2.5, 6.0, 6.0, 5.0, 20.0 / 3.0];
        for (g, (&got, &w)) in a.iter().zip(&want).enumerate() {
            assert!((got - w).abs() < 1e-12, "g = {g}: {got} vs {w}");
        }
        // Lamarck's 2×w window weighs the same interior point differently: at g = 2,
        // (½·0 + 10 + 0 + 0 + ½·20) / 4 = 5, not 6.
        assert_eq!(smooth_with(&x, 4, Smoothing::Centred2xw)[2], 5.0);
        // w = 2: the mean of three neighbours, so an alternating series does not cancel.
        let alt = [1.0, -1.0, 1.0, -1.0, 1.0];
        let s = smooth_with(&alt, 2, Authors);
        assert!((s[1] - 1.0 / 3.0).abs() < 1e-12 && (s[2] + 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(s[0], 0.0);
        assert_eq!(smooth_with(&alt, 1, Authors), alt.to_vec());
    }

    #[test]
    fn no_smoothing_keeps_every_value_whatever_the_window() {
        let x = [4.97, 8.0, 9.5, 9.0, 12.0];
        assert_eq!(window_weights_with(4, Smoothing::None), vec![1.0]);
        assert_eq!(smooth_with(&x, 4, Smoothing::None), x.to_vec());
        // The edge a centred window moves: generation 0 of a rising curve.
        assert!(smooth_with(&x, 4, Smoothing::Centred2xw)[0] > x[0]);
    }
}
