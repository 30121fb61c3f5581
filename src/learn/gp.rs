//! The Gaussian-process surrogate of Bayesian optimisation (SPEC §5.1).
//!
//! It reproduces scikit-learn's `GaussianProcessRegressor(kernel=Matern(nu=2.5, length_scale=l,
//! fixed), alpha, normalize_y=True, optimizer=None)`, because the study's Python code used it and
//! the reference vectors in `tests/data/gp_matern52_sklearn.json` come from it: the same
//! standardisation of targets, the same Cholesky-based posterior, the same clipping of negative
//! variances, and mean and std returned in the targets' original units.
//!
//! Everything here is f64. Single-point prediction ([`Gp::predict`], [`Gp::predict_grad`])
//! computes distances from exact coordinate differences, so a test point equal to a training
//! point has distance exactly 0 as in scikit-learn's `cdist`; the batched paths
//! ([`Gp::predict_batch`] in f64, [`Scorer32`] in f32 for candidate screening) form squared
//! distances with a GEMM as `‖c‖² + ‖x‖² − 2 c·x`, which is what makes scoring 10 000 candidates
//! cheap, at the price of cancellation error near training points (see their docs).

use crate::exit::{Exit, ExitClass};
use thiserror::Error;

use crate::learn::matrix::{Mat, gemm};

/// √5, the scale of the Matérn 5/2 argument.
const SQRT5: f64 = 2.236_067_977_499_79;

/// Factor by which the diagonal jitter grows when the Cholesky factorisation fails.
const JITTER_GROWTH: f64 = 100.0;

/// The largest jitter tried. With a unit-diagonal Gram matrix (positive semi-definite) plus
/// `1 × I` every eigenvalue is at least 1, so the ladder always ends in a factorisation for
/// finite inputs.
const MAX_JITTER: f64 = 1.0;

/// Why a GP could not be fitted.
#[derive(Debug, Error, PartialEq)]
pub enum GpError {
    /// No training point.
    #[error("a Gaussian process needs at least one training point, got none")]
    Empty,
    /// Inputs and targets disagree in number.
    #[error("{points} training points but {targets} targets; they must match")]
    Count {
        /// Number of points.
        points: usize,
        /// Number of targets.
        targets: usize,
    },
    /// A point with the wrong number of coordinates.
    #[error("training point {index} has {got} coordinates; the GP's dimension is {dim}")]
    Dimension {
        /// Index of the point.
        index: usize,
        /// Its length.
        got: usize,
        /// The expected length (that of the first point).
        dim: usize,
    },
    /// A NaN or infinite coordinate or target.
    #[error("training {what} {index} is {value}; it must be finite")]
    NotFinite {
        /// "point" or "target".
        what: &'static str,
        /// Index of the offending point or target.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A length scale that is not a positive finite number.
    #[error("length scale {0} is invalid; it must be positive and finite")]
    LengthScale(f64),
    /// A jitter that is not a positive finite number.
    #[error("alpha {0} is invalid; it must be positive and finite (1e-10 by default)")]
    Alpha(f64),
    /// The Gram matrix could not be factorised even with the largest jitter.
    #[error("the Gram matrix is not positive definite even with jitter {0}")]
    NotPositiveDefinite(f64),
}

/// The GP is fitted from what the learner gathered, never from the user's input directly, so a
/// failure is a runtime one.
impl ExitClass for GpError {
    fn exit_class(&self) -> Exit {
        Exit::Runtime
    }
}

/// The Matérn 5/2 correlation as a function of `s = √5 r / l`.
#[inline]
pub fn matern52(s: f64) -> f64 {
    (1.0 + s + s * s / 3.0) * (-s).exp()
}

/// A fitted GP posterior over `R^dim`.
#[derive(Clone, Debug)]
pub struct Gp {
    dim: usize,
    n: usize,
    length_scale: f64,
    /// The jitter the factorisation succeeded with.
    alpha: f64,
    /// Training points, row-major `n × dim`.
    x: Vec<f64>,
    /// `‖x_i‖²` of every training point, for batched distances.
    x_sq: Vec<f64>,
    y_mean: f64,
    y_std: f64,
    /// Lower Cholesky factor `L` of `K + αI`, row-major `n × n`.
    chol: Vec<f64>,
    /// `L⁻¹`, row-major `n × n` (lower), so the batched variance is one GEMM.
    chol_inv: Vec<f64>,
    /// `(K + αI)⁻¹ y_standardised`.
    weights: Vec<f64>,
}

/// Posterior mean and standard deviation with their gradients w.r.t. the input, in the
/// targets' original units.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictionGrad {
    /// Posterior mean.
    pub mean: f64,
    /// Posterior standard deviation.
    pub std: f64,
    /// ∂mean/∂x.
    pub d_mean: Vec<f64>,
    /// ∂std/∂x; zero where the variance is clipped to 0 (std is not differentiable there).
    pub d_std: Vec<f64>,
}

impl Gp {
    /// Fits the posterior to `points` (each of the same length) and `targets`.
    ///
    /// Targets are standardised to zero mean and unit variance (population std; a std below
    /// `10 ε` counts as 1, as scikit-learn's `_handle_zeros_in_scale`). The jitter starts at
    /// `alpha` and is multiplied by 100 only if the factorisation fails.
    pub fn fit(
        points: &[Vec<f64>],
        targets: &[f64],
        length_scale: f64,
        alpha: f64,
    ) -> Result<Gp, GpError> {
        if !(length_scale.is_finite() && length_scale > 0.0) {
            return Err(GpError::LengthScale(length_scale));
        }
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(GpError::Alpha(alpha));
        }
        if points.len() != targets.len() {
            return Err(GpError::Count {
                points: points.len(),
                targets: targets.len(),
            });
        }
        let n = points.len();
        if n == 0 {
            return Err(GpError::Empty);
        }
        let dim = points[0].len();
        let mut x = Vec::with_capacity(n * dim);
        for (index, p) in points.iter().enumerate() {
            if p.len() != dim {
                return Err(GpError::Dimension {
                    index,
                    got: p.len(),
                    dim,
                });
            }
            if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
                return Err(GpError::NotFinite {
                    what: "point",
                    index,
                    value,
                });
            }
            x.extend_from_slice(p);
        }
        if let Some((index, &value)) = targets.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GpError::NotFinite {
                what: "target",
                index,
                value,
            });
        }

        let y_mean = targets.iter().sum::<f64>() / n as f64;
        let var = targets.iter().map(|t| (t - y_mean).powi(2)).sum::<f64>() / n as f64;
        let mut y_std = var.sqrt();
        if y_std < 10.0 * f64::EPSILON {
            y_std = 1.0;
        }
        let y: Vec<f64> = targets.iter().map(|t| (t - y_mean) / y_std).collect();

        // Gram matrix from exact differences (n² d / 2 flops: negligible next to scoring).
        let scale = SQRT5 / length_scale;
        let mut gram = vec![0.0; n * n];
        let mut d2 = vec![0.0; n];
        for i in 0..n {
            sq_dists(&x[i * dim..(i + 1) * dim], &x[..i * dim], &mut d2[..i]);
            gram[i * n + i] = 1.0;
            for j in 0..i {
                let k = matern52(scale * d2[j].sqrt());
                gram[i * n + j] = k;
                gram[j * n + i] = k;
            }
        }

        let mut jitter = alpha;
        let chol = loop {
            let mut a = gram.clone();
            for i in 0..n {
                a[i * n + i] += jitter;
            }
            if cholesky_in_place(&mut a, n) {
                break a;
            }
            if jitter >= MAX_JITTER {
                return Err(GpError::NotPositiveDefinite(jitter));
            }
            jitter *= JITTER_GROWTH;
        };

        let mut weights = y;
        forward_solve(&chol, n, &mut weights);
        backward_solve_transposed(&chol, n, &mut weights);

        // L⁻¹ column by column: L z = e_j.
        let mut chol_inv = vec![0.0; n * n];
        let mut col = vec![0.0; n];
        for j in 0..n {
            col.iter_mut().for_each(|c| *c = 0.0);
            col[j] = 1.0;
            forward_solve(&chol, n, &mut col);
            for i in 0..n {
                chol_inv[i * n + j] = col[i];
            }
        }

        let x_sq = x.chunks_exact(dim).map(|r| dot(r, r)).collect();
        Ok(Gp {
            dim,
            n,
            length_scale,
            alpha: jitter,
            x,
            x_sq,
            y_mean,
            y_std,
            chol,
            chol_inv,
            weights,
        })
    }

    /// The input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The number of training points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a fitted GP has at least one point.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The jitter the Cholesky factorisation succeeded with (`alpha` unless it had to grow).
    pub fn jitter(&self) -> f64 {
        self.alpha
    }

    /// The targets' mean and (clamped) standard deviation used for standardisation.
    pub fn target_scale(&self) -> (f64, f64) {
        (self.y_mean, self.y_std)
    }

    /// Posterior mean and standard deviation at `x` (length [`Gp::dim`]).
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        debug_assert_eq!(x.len(), self.dim);
        let scale = SQRT5 / self.length_scale;
        let mut k = vec![0.0; self.n];
        sq_dists(x, &self.x, &mut k);
        k.iter_mut().for_each(|v| *v = matern52(scale * v.sqrt()));
        let mean_n = dot(&k, &self.weights);
        forward_solve(&self.chol, self.n, &mut k);
        let var_n = (1.0 - dot(&k, &k)).max(0.0);
        (mean_n * self.y_std + self.y_mean, var_n.sqrt() * self.y_std)
    }

    /// Posterior mean and std at `x` with their analytic gradients.
    ///
    /// With `s_i = √5 ‖x − x_i‖ / l`, `∂k_i/∂x = −5/(3l²) (1 + s_i) e^{−s_i} (x − x_i)`, smooth at
    /// `x = x_i`; `∂σ²/∂x = −2 (K⁻¹k)ᵀ ∂k/∂x` and `∂σ/∂x = ∂σ²/∂x / (2σ)`.
    pub fn predict_grad(&self, x: &[f64]) -> PredictionGrad {
        debug_assert_eq!(x.len(), self.dim);
        let (n, d) = (self.n, self.dim);
        let scale = SQRT5 / self.length_scale;
        let dk_factor = 5.0 / (3.0 * self.length_scale * self.length_scale);
        let mut k = vec![0.0; n];
        sq_dists(x, &self.x, &mut k);
        // −∂k_i/∂x = c_i (x − x_i); keep c_i and rebuild the differences when summing.
        let mut c = vec![0.0; n];
        for i in 0..n {
            let s = scale * k[i].sqrt();
            let e = (-s).exp();
            k[i] = (1.0 + s + s * s / 3.0) * e;
            c[i] = dk_factor * (1.0 + s) * e;
        }
        let mean_n = dot(&k, &self.weights);
        let mut v = k;
        forward_solve(&self.chol, n, &mut v);
        let var_n = 1.0 - dot(&v, &v);
        let std_n = var_n.max(0.0).sqrt();
        let mut u = v; // K⁻¹ k = L⁻ᵀ v
        backward_solve_transposed(&self.chol, n, &mut u);

        // ∂mean_n/∂x = Σ w_i ∂k_i/∂x; ∂σ_n/∂x = −Σ u_i ∂k_i/∂x / σ_n.
        let differentiable = var_n > 0.0;
        let wm: Vec<f64> = c.iter().zip(&self.weights).map(|(c, w)| -c * w).collect();
        let ws: Vec<f64> = c
            .iter()
            .zip(&u)
            .map(|(c, u)| if differentiable { c * u / std_n } else { 0.0 })
            .collect();
        let mut d_mean = vec![0.0; d];
        let mut d_std = vec![0.0; d];
        accumulate_grad(x, &self.x, &wm, &ws, &mut d_mean, &mut d_std);
        d_mean.iter_mut().for_each(|g| *g *= self.y_std);
        d_std.iter_mut().for_each(|g| *g *= self.y_std);
        PredictionGrad {
            mean: mean_n * self.y_std + self.y_mean,
            std: std_n * self.y_std,
            d_mean,
            d_std,
        }
    }

    /// Posterior mean and std of many points at once: `points` is row-major `m × dim`; writes
    /// `mean[i]`, `std[i]` in original units.
    ///
    /// Squared distances come from one GEMM (`‖c‖² + ‖x‖² − 2 C Xᵀ`, clamped at 0) and the
    /// variance from a second (`V = K_* L⁻ᵀ`, `σ² = 1 − Σ_k V_ik²`), so there is no per-pair
    /// loop over the dimension. The cancellation in the distance costs about `ε ‖x‖²` absolute in
    /// `d²`, which matters only for the std of points within ~1e-6 of a training point. The
    /// acquisition's candidate screening uses the f32 twin of this, [`Scorer32`].
    pub fn predict_batch(&self, points: &[f64], mean: &mut [f64], std: &mut [f64]) {
        let mut scratch = BatchScratch::default();
        self.predict_batch_with(points, mean, std, &mut scratch);
    }

    /// [`Gp::predict_batch`] reusing the caller's buffers across calls.
    pub fn predict_batch_with(
        &self,
        points: &[f64],
        mean: &mut [f64],
        std: &mut [f64],
        scratch: &mut BatchScratch,
    ) {
        let (n, d) = (self.n, self.dim);
        assert_eq!(points.len() % d, 0, "points must be rows of length dim");
        let m = points.len() / d;
        assert!(
            mean.len() == m && std.len() == m,
            "one mean and std per point"
        );
        if m == 0 {
            return;
        }
        let kmat = &mut scratch.kmat;
        kmat.resize(m * n, 0.0);
        // kmat ← C Xᵀ (m × n); X is n×d row-major, read transposed.
        gemm(
            1.0,
            Mat::rm(points, m, d),
            Mat::rm(&self.x, n, d).t(),
            0.0,
            kmat,
        );
        let scale = SQRT5 / self.length_scale;
        for (i, (row, c)) in kmat
            .chunks_exact_mut(n)
            .zip(points.chunks_exact(d))
            .enumerate()
        {
            let c_sq = dot(c, c);
            let mut mean_n = 0.0;
            for ((g, &x_sq), &w) in row.iter_mut().zip(&self.x_sq).zip(&self.weights) {
                let d2 = (c_sq + x_sq - 2.0 * *g).max(0.0);
                *g = matern52(scale * d2.sqrt());
                mean_n += *g * w;
            }
            mean[i] = mean_n * self.y_std + self.y_mean;
        }
        let vmat = &mut scratch.vmat;
        vmat.resize(m * n, 0.0);
        // vmat ← K_* L⁻ᵀ (m × n), L⁻ᵀ read from the row-major L⁻¹.
        gemm(
            1.0,
            Mat::rm(kmat, m, n),
            Mat::rm(&self.chol_inv, n, n).t(),
            0.0,
            vmat,
        );
        for (s, row) in std.iter_mut().zip(vmat.chunks_exact(n)) {
            let var_n = (1.0 - dot(row, row)).max(0.0);
            *s = var_n.sqrt() * self.y_std;
        }
    }
}

/// The f32 candidate scorer of a [`Gp`]: standardised UCB `μ_n + κσ_n` (a monotone transform of
/// `μ + κσ` in original units, so it ranks candidates the same) for blocks of points.
///
/// Why f32: scoring 10 000 candidates in 321-D is two GEMMs and 500 000 kernel values per
/// suggestion, and f32 halves the GEMM and packing time and lets the kernel loop run twice the
/// lanes. Its rounding (about 1e-7 relative in `d²`, 1e-6 absolute in `σ_n²`) can only swap
/// candidates whose scores agree to ~1e-3 σ; the winner is re-scored in f64 and polished by
/// L-BFGS-B in f64, so no f32 value reaches a suggestion.
#[derive(Clone, Debug)]
pub struct Scorer32 {
    n: usize,
    dim: usize,
    scale: f32,
    kappa: f32,
    x: Vec<f32>,
    x_sq: Vec<f32>,
    weights: Vec<f32>,
    chol_inv: Vec<f32>,
    kmat: Vec<f32>,
    vmat: Vec<f32>,
}

impl Scorer32 {
    /// A scorer of `gp`'s UCB with exploration weight `kappa`.
    pub fn new(gp: &Gp, kappa: f64) -> Scorer32 {
        let x: Vec<f32> = gp.x.iter().map(|&v| v as f32).collect();
        let x_sq = x.chunks_exact(gp.dim).map(|r| dot(r, r)).collect();
        Scorer32 {
            n: gp.n,
            dim: gp.dim,
            scale: (SQRT5 / gp.length_scale) as f32,
            kappa: kappa as f32,
            x,
            x_sq,
            weights: gp.weights.iter().map(|&v| v as f32).collect(),
            chol_inv: gp.chol_inv.iter().map(|&v| v as f32).collect(),
            kmat: Vec::new(),
            vmat: Vec::new(),
        }
    }

    /// Standardised UCB of every row of `points` (row-major, `dim` columns) into `out`.
    pub fn score(&mut self, points: &[f32], out: &mut [f32]) {
        let (n, d) = (self.n, self.dim);
        assert_eq!(
            points.len(),
            out.len() * d,
            "one output per row of length dim"
        );
        let m = out.len();
        if m == 0 {
            return;
        }
        self.kmat.resize(m * n, 0.0);
        // kmat ← C Xᵀ, as in `Gp::predict_batch_with`.
        gemm(
            1.0,
            Mat::rm(points, m, d),
            Mat::rm(&self.x, n, d).t(),
            0.0,
            &mut self.kmat,
        );
        matern_rows_f32(
            &mut self.kmat,
            points,
            &self.x_sq,
            &self.weights,
            self.scale,
            out,
        );
        self.vmat.resize(m * n, 0.0);
        // vmat ← K_* L⁻ᵀ.
        gemm(
            1.0,
            Mat::rm(&self.kmat, m, n),
            Mat::rm(&self.chol_inv, n, n).t(),
            0.0,
            &mut self.vmat,
        );
        add_std_f32(&self.vmat, n, self.kappa, out);
    }
}

/// Reusable buffers of [`Gp::predict_batch_with`].
#[derive(Clone, Debug, Default)]
pub struct BatchScratch {
    kmat: Vec<f64>,
    vmat: Vec<f64>,
}

/// Defines a function whose body is compiled twice, for the baseline target and for AVX2, and
/// picks the AVX2 build at run time when the CPU has it (the crate is built for baseline
/// x86-64, i.e. SSE2, so the hot loops would otherwise run 2 f64 lanes on an AVX-512 machine).
///
/// Both builds run the same operations in the same order (sums use explicit lane accumulators,
/// and Rust never contracts `a * b + c` into an FMA), so the result is bit-identical on every
/// x86-64 CPU: determinism does not depend on the machine's vector width.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn generic($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    generic($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            generic($($arg),*)
        }
    };
}
pub(crate) use multiversion;

multiversion! {
    /// `out[i] = ‖x − x_i‖²` for every row `x_i` of `xs` (row-major, `x.len()` columns), from
    /// exact differences.
    fn sq_dists(x: &[f64], xs: &[f64], out: &mut [f64]) {
        for (o, xi) in out.iter_mut().zip(xs.chunks_exact(x.len())) {
            *o = sq_dist(x, xi);
        }
    }
}

multiversion! {
    /// `ga += Σ_i a_i (x − x_i)` and `gb += Σ_i b_i (x − x_i)` over the rows `x_i` of `xs`,
    /// four rows per pass so the accumulators are loaded and stored a quarter as often.
    fn accumulate_grad(x: &[f64], xs: &[f64], a: &[f64], b: &[f64], ga: &mut [f64], gb: &mut [f64]) {
        let d = x.len();
        let quads = a.len() / 4;
        for q in 0..quads {
            let r = &xs[4 * q * d..4 * (q + 1) * d];
            let (r0, r1, r2, r3) = (&r[..d], &r[d..2 * d], &r[2 * d..3 * d], &r[3 * d..]);
            let [a0, a1, a2, a3] = [a[4 * q], a[4 * q + 1], a[4 * q + 2], a[4 * q + 3]];
            let [b0, b1, b2, b3] = [b[4 * q], b[4 * q + 1], b[4 * q + 2], b[4 * q + 3]];
            for p in 0..d {
                let (e0, e1, e2, e3) = (x[p] - r0[p], x[p] - r1[p], x[p] - r2[p], x[p] - r3[p]);
                ga[p] += a0 * e0 + a1 * e1 + a2 * e2 + a3 * e3;
                gb[p] += b0 * e0 + b1 * e1 + b2 * e2 + b3 * e3;
            }
        }
        for i in 4 * quads..a.len() {
            let r = &xs[i * d..(i + 1) * d];
            for p in 0..d {
                let e = x[p] - r[p];
                ga[p] += a[i] * e;
                gb[p] += b[i] * e;
            }
        }
    }
}

multiversion! {
    /// Turns each row of `g = C Xᵀ` (f32, `x_sq.len()` columns) into Matérn 5/2 values, using
    /// `‖c‖² + ‖x‖² − 2g` for the squared distance, and writes each row's dot with `weights`
    /// (the standardised mean) to `mean`.
    fn matern_rows_f32(
        g: &mut [f32],
        points: &[f32],
        x_sq: &[f32],
        weights: &[f32],
        scale: f32,
        mean: &mut [f32],
    ) {
        let n = x_sq.len();
        let d = points.len() / mean.len();
        for (row, (c, o)) in g.chunks_exact_mut(n).zip(points.chunks_exact(d).zip(mean.iter_mut())) {
            let c_sq = dot(c, c);
            for (v, &xs) in row.iter_mut().zip(x_sq) {
                let d2 = c_sq + xs - 2.0 * *v;
                let s = scale * (if d2 > 0.0 { d2 } else { 0.0 }).sqrt();
                *v = (1.0 + s + s * s * (1.0 / 3.0)) * exp_neg_f32(s);
            }
            *o = dot(row, weights);
        }
    }
}

multiversion! {
    /// `out_i += κ √max(0, 1 − ‖v_i‖²)` for the rows `v_i` of `v` (`n` columns).
    fn add_std_f32(v: &[f32], n: usize, kappa: f32, out: &mut [f32]) {
        for (o, row) in out.iter_mut().zip(v.chunks_exact(n)) {
            let var = 1.0 - dot(row, row);
            *o += kappa * (if var > 0.0 { var } else { 0.0 }).sqrt();
        }
    }
}

/// Lanes of the reductions below: independent accumulators let the compiler vectorise a sum
/// it may not reassociate.
const LANES: usize = 8;

/// The two precisions the reductions run in: the GP's `f64` and the acquisition's `f32`.
trait Real:
    Copy
    + Default
    + std::ops::Add<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::AddAssign
    + std::iter::Sum
{
}

impl Real for f32 {}
impl Real for f64 {}

/// `a · b` in [`LANES`] lanes (lane `l` sums the products `l`, `l + LANES`, … in order), then the
/// lanes in order, then the tail: the one summation order of every dot product here.
#[inline(always)]
fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    debug_assert_eq!(a.len(), b.len());
    let (ca, ra) = a.as_chunks::<LANES>();
    let (cb, rb) = b.as_chunks::<LANES>();
    let mut acc = [T::default(); LANES];
    for (x, y) in ca.iter().zip(cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: T = ra.iter().zip(rb).map(|(&x, &y)| x * y).sum();
    acc.into_iter().sum::<T>() + tail
}

#[inline(always)]
fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let (ca, ra) = a.as_chunks::<LANES>();
    let (cb, rb) = b.as_chunks::<LANES>();
    let mut acc = [0.0; LANES];
    for (x, y) in ca.iter().zip(cb) {
        for l in 0..LANES {
            let d = x[l] - y[l];
            acc[l] += d * d;
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| (x - y) * (x - y)).sum();
    acc.iter().sum::<f64>() + tail
}

/// `e^{-s}` for `s ≥ 0` in f32, branch-free so that loops over it vectorise (libm's `expf`
/// is a call per element): `2^n · p(r)` with `r = −s − n ln 2 ∈ [−ln2/2, ln2/2]` and `p` the
/// degree-6 Taylor polynomial (relative error below 3e-7); `s` beyond 87 gives `e^{-87}`.
#[inline(always)]
fn exp_neg_f32(s: f32) -> f32 {
    // 1.5 · 2²³: adding it rounds to an integer held in the low mantissa bits.
    const MAGIC: f32 = 12_582_912.0;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = if s < 87.0 { -s } else { -87.0 };
    let kf = x * std::f32::consts::LOG2_E + MAGIC;
    let n = kf - MAGIC;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2^n: n + 127 in the exponent field (n = kf's bits minus MAGIC's bits).
    let bits = kf.to_bits().wrapping_sub(0x4B40_0000).wrapping_add(127) << 23;
    p * f32::from_bits(bits)
}

/// Lower Cholesky factor of the row-major `n × n` matrix `a`, in place (upper part zeroed);
/// false if a pivot is not positive.
fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut diag = a[j * n + j];
        for k in 0..j {
            diag -= a[j * n + k] * a[j * n + k];
        }
        if !(diag > 0.0 && diag.is_finite()) {
            return false;
        }
        let ljj = diag.sqrt();
        a[j * n + j] = ljj;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / ljj;
        }
        for k in j + 1..n {
            a[j * n + k] = 0.0;
        }
    }
    true
}

/// Solves `L z = b` in place.
fn forward_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        let s = b[i] - dot(row, &b[..i]);
        b[i] = s / l[i * n + i];
    }
}

/// Solves `Lᵀ z = b` in place, walking `L` by rows (contiguous) rather than by columns.
fn backward_solve_transposed(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..n).rev() {
        let row = &l[i * n..i * n + i];
        let zi = b[i] / l[i * n + i];
        b[i] = zi;
        for (bk, &lik) in b[..i].iter_mut().zip(row) {
            *bk -= lik * zi;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_point_interpolates_its_target() {
        let gp = Gp::fit(&[vec![0.5, -0.5]], &[3.0], 1.0, 1e-10).unwrap();
        let (m, s) = gp.predict(&[0.5, -0.5]);
        assert!((m - 3.0).abs() < 1e-12, "mean {m}");
        // All targets equal: unit scale, and the posterior std at the point is ~sqrt(alpha).
        assert_eq!(gp.target_scale(), (3.0, 1.0));
        assert!(s < 1e-4, "std {s}");
        // Far away the prior returns: mean 3, std 1.
        let (m, s) = gp.predict(&[100.0, 100.0]);
        assert!((m - 3.0).abs() < 1e-12 && (s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn duplicate_points_are_accepted() {
        let p = vec![
            vec![0.1, 0.2],
            vec![0.1, 0.2],
            vec![0.1, 0.2],
            vec![-0.3, 0.9],
        ];
        let gp = Gp::fit(&p, &[1.0, 1.0, 1.0, 2.0], 10.0, 1e-10).unwrap();
        let (m, _) = gp.predict(&[0.1, 0.2]);
        assert!((m - 1.0).abs() < 1e-3, "mean {m}");
    }

    #[test]
    fn jitter_grows_only_when_needed() {
        // Three copies of one point: the Gram matrix is all ones (rank 1). With a jitter far
        // below rounding (1e-300) the second pivot is exactly 0, so the ladder must climb (by
        // ×100 steps) to a jitter that survives rounding, yet stay far below 1e-10.
        let p = vec![vec![0.3, 0.1]; 3];
        let gp = Gp::fit(&p, &[0.0, 1.0, 2.0], 1.0, 1e-300).unwrap();
        assert!(
            gp.jitter() > 1e-300 && gp.jitter() < 1e-10,
            "{}",
            gp.jitter()
        );
        let steps = (gp.jitter() / 1e-300).log(100.0);
        assert!(
            (steps - steps.round()).abs() < 1e-6,
            "not a ×100 step: {steps}"
        );
        let ok = Gp::fit(&[vec![0.0], vec![1.0]], &[0.0, 1.0], 1.0, 1e-10).unwrap();
        assert_eq!(ok.jitter(), 1e-10);
    }

    #[test]
    fn bad_input_is_an_error_naming_the_value() {
        assert_eq!(Gp::fit(&[], &[], 1.0, 1e-10).unwrap_err(), GpError::Empty);
        let e = Gp::fit(&[vec![0.0], vec![0.0, 1.0]], &[0.0, 1.0], 1.0, 1e-10).unwrap_err();
        assert!(e.to_string().contains("training point 1 has 2"), "{e}");
        let e = Gp::fit(&[vec![0.0]], &[f64::NAN], 1.0, 1e-10).unwrap_err();
        assert!(e.to_string().contains("NaN"), "{e}");
        let e = Gp::fit(&[vec![0.0]], &[0.0], -2.0, 1e-10).unwrap_err();
        assert!(e.to_string().contains("-2"), "{e}");
        let e = Gp::fit(&[vec![0.0]], &[0.0], 1.0, 0.0).unwrap_err();
        assert_eq!(e, GpError::Alpha(0.0));
    }

    #[test]
    fn fast_exp_is_accurate_in_f32() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let s = i as f32 * 1e-4; // 0 .. 20
            let exact = (-(s as f64)).exp();
            worst = worst.max(((exp_neg_f32(s) as f64) - exact).abs() / exact);
        }
        assert!(worst < 3e-7, "relative error {worst}");
        assert!(exp_neg_f32(1e9) > 0.0 && exp_neg_f32(1e9) < 1e-37);
        assert_eq!(exp_neg_f32(0.0), 1.0);
    }

    #[test]
    fn the_f32_scorer_agrees_with_the_f64_posterior() {
        let pts: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                (0..37)
                    .map(|j| ((i * 37 + j) as f64 * 0.61).sin())
                    .collect()
            })
            .collect();
        let y: Vec<f64> = (0..12).map(|i| 3.0 + (i as f64 * 0.9).cos()).collect();
        let gp = Gp::fit(&pts, &y, 3.0, 1e-10).unwrap();
        let (y_mean, y_std) = gp.target_scale();
        let test: Vec<f32> = (0..20 * 37)
            .map(|k| (k as f64 * 0.377).cos() as f32)
            .collect();
        let mut out = vec![0.0f32; 20];
        let mut scorer = Scorer32::new(&gp, 3.0);
        scorer.score(&test, &mut out);
        for (row, &u) in test.chunks_exact(37).zip(&out) {
            let x: Vec<f64> = row.iter().map(|&v| v as f64).collect();
            let (m, s) = gp.predict(&x);
            let want = (m - y_mean) / y_std + 3.0 * s / y_std;
            assert!((u as f64 - want).abs() < 1e-4, "{u} vs {want}");
        }
    }

    #[test]
    fn cholesky_reconstructs_the_matrix() {
        let a = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let mut l = a;
        assert!(cholesky_in_place(&mut l, 3));
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| l[i * 3 + k] * l[j * 3 + k]).sum();
                assert!((s - a[i * 3 + j]).abs() < 1e-12);
            }
        }
        let mut not_pd = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut not_pd, 2));
    }
}
