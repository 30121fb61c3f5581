//! The centralised critic `Q(s, a)`: one network per robot over the inputs and actions of all
//! its actuated voxels, `D → 128 ReLU → 64 ReLU → 1` (SPEC §5.2).
//!
//! Input layout, per transition: `[obs_0 … obs_{n-1}, a_0 … a_{n-1}]`, voxels in row-major
//! body order, each `obs_j` that voxel's `I` inputs and `a_j ∈ [0, 1]` its raw sigmoid action.
//! The first layer is stored as one `D × 128` row-major block, but multiplied as two products
//! (`S·W1ₛ + A·W1ₐ`): the observations and actions then live in separate contiguous matrices,
//! which is the layout the actor reads (`B·n` rows of `I`) and writes (`B × n`), so no batch is
//! ever copied into a concatenated buffer.
//!
//! Parameters are one flat slice: `W1 (D×128), b1 (128), W2 (128×64), b2 (64), w3 (64), b3`.

use crate::learn::matrix::{Mat, gemm};
use crate::learn::nn::dot;
use rand::{Rng, RngExt};

/// Units of the first hidden layer.
pub const HIDDEN1: usize = 128;
/// Units of the second hidden layer.
pub const HIDDEN2: usize = 64;

/// The critic's shape; its parameters live in a separate flat slice so the target critic, the
/// Adam moments and the gradient share one layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Critic {
    /// Observation part of the input: `n · I`.
    pub d_obs: usize,
    /// Action part of the input: `n`.
    pub n_act: usize,
}

/// Activations and back-propagated signals of one batch, allocated once for the largest batch.
#[derive(Clone, Debug)]
pub struct CriticScratch {
    /// `B × 128` first-layer activations (after ReLU).
    pub h1: Vec<f32>,
    /// `B × 64` second-layer activations (after ReLU).
    pub h2: Vec<f32>,
    /// `B` outputs.
    pub q: Vec<f32>,
    /// `B` loss gradient with respect to the outputs.
    pub dq: Vec<f32>,
    dh1: Vec<f32>,
    dh2: Vec<f32>,
}

impl CriticScratch {
    /// Buffers for batches of up to `batch` transitions.
    pub fn new(batch: usize) -> CriticScratch {
        CriticScratch {
            h1: vec![0.0; batch * HIDDEN1],
            h2: vec![0.0; batch * HIDDEN2],
            q: vec![0.0; batch],
            dq: vec![0.0; batch],
            dh1: vec![0.0; batch * HIDDEN1],
            dh2: vec![0.0; batch * HIDDEN2],
        }
    }
}

impl Critic {
    /// Input width `D = n·I + n`.
    pub fn d_in(&self) -> usize {
        self.d_obs + self.n_act
    }

    /// Number of parameters.
    pub fn param_count(&self) -> usize {
        self.d_in() * HIDDEN1 + HIDDEN1 + HIDDEN1 * HIDDEN2 + HIDDEN2 + HIDDEN2 + 1
    }

    /// Where each tensor starts in the flat parameters: W1, b1, W2, b2, w3, b3.
    pub(super) fn offsets(&self) -> [usize; 6] {
        let w1 = 0;
        let b1 = self.d_in() * HIDDEN1;
        let w2 = b1 + HIDDEN1;
        let b2 = w2 + HIDDEN1 * HIDDEN2;
        let w3 = b2 + HIDDEN2;
        let b3 = w3 + HIDDEN2;
        [w1, b1, w2, b2, w3, b3]
    }

    /// Fresh parameters: weights `U(-0.1, 0.1)`, biases `U(-0.01, 0.01)` (SPEC §5.2), drawn in
    /// parameter order.
    pub fn init<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f32> {
        let [_, b1, w2, b2, w3, b3] = self.offsets();
        (0..self.param_count())
            .map(|i| {
                let bias = (b1..w2).contains(&i) || (b2..w3).contains(&i) || i == b3;
                let r = if bias { 0.01 } else { 0.1 };
                rng.random_range(-r..r)
            })
            .collect()
    }

    /// Forward pass of `b` transitions: `s` is `b × n·I`, `a` is `b × n`, both row-major and
    /// contiguous. Leaves the activations and `Q` in `w`.
    pub fn forward(&self, p: &[f32], s: &[f32], a: &[f32], b: usize, w: &mut CriticScratch) {
        let [w1, b1, w2, b2, w3, b3] = self.offsets();
        let (d_obs, n) = (self.d_obs, self.n_act);
        let h1 = &mut w.h1[..b * HIDDEN1];
        gemm(
            1.0,
            Mat::rm(s, b, d_obs),
            Mat::rm(&p[w1..], d_obs, HIDDEN1),
            0.0,
            h1,
        );
        gemm(
            1.0,
            Mat::rm(a, b, n),
            Mat::rm(&p[w1 + d_obs * HIDDEN1..], n, HIDDEN1),
            1.0,
            h1,
        );
        bias_relu(h1, &p[b1..w2]);
        let h2 = &mut w.h2[..b * HIDDEN2];
        gemm(
            1.0,
            Mat::rm(h1, b, HIDDEN1),
            Mat::rm(&p[w2..], HIDDEN1, HIDDEN2),
            0.0,
            h2,
        );
        bias_relu(h2, &p[b2..w3]);
        let (w3v, b3v) = (&p[w3..b3], p[b3]);
        for (q, row) in w.q[..b].iter_mut().zip(h2.chunks_exact(HIDDEN2)) {
            *q = dot(row, w3v) + b3v;
        }
    }

    /// Back-propagates `w.dq` (set by the caller, after [`Critic::forward`]) to the hidden
    /// layers and, when `grad` is given, writes the parameter gradient into it.
    pub fn backward(
        &self,
        p: &[f32],
        s: &[f32],
        a: &[f32],
        b: usize,
        w: &mut CriticScratch,
        grad: Option<&mut [f32]>,
    ) {
        let [w1, b1, w2, b2, w3, b3] = self.offsets();
        let (d_obs, n) = (self.d_obs, self.n_act);
        let w3v = &p[w3..b3];
        let h1 = &w.h1[..b * HIDDEN1];
        let h2 = &w.h2[..b * HIDDEN2];
        let dh2 = &mut w.dh2[..b * HIDDEN2];
        let dh1 = &mut w.dh1[..b * HIDDEN1];
        let mut grad = grad;
        // Output layer and ReLU mask of layer 2, fused in one pass over H2.
        let w3a: &[f32; HIDDEN2] = w3v.try_into().expect("w3 has 64 weights");
        match grad.as_deref_mut() {
            Some(g) => {
                let (gb2, rest) = g[b2..].split_at_mut(HIDDEN2);
                let (gw3, gb3) = rest.split_at_mut(HIDDEN2);
                let gb2: &mut [f32; HIDDEN2] = gb2.try_into().expect("64 biases");
                let gw3: &mut [f32; HIDDEN2] = gw3.try_into().expect("64 weights");
                gb2.fill(0.0);
                gw3.fill(0.0);
                let mut sum_dq = 0.0;
                for ((&dq, h), d) in w.dq[..b]
                    .iter()
                    .zip(h2.chunks_exact(HIDDEN2))
                    .zip(dh2.chunks_exact_mut(HIDDEN2))
                {
                    let h: &[f32; HIDDEN2] = h.try_into().expect("row");
                    let d: &mut [f32; HIDDEN2] = d.try_into().expect("row");
                    for k in 0..HIDDEN2 {
                        d[k] = keep_if_active(dq * w3a[k], h[k]);
                        gw3[k] += dq * h[k];
                        gb2[k] += d[k];
                    }
                    sum_dq += dq;
                }
                gb3[0] = sum_dq;
            }
            None => {
                for ((&dq, h), d) in w.dq[..b]
                    .iter()
                    .zip(h2.chunks_exact(HIDDEN2))
                    .zip(dh2.chunks_exact_mut(HIDDEN2))
                {
                    let h: &[f32; HIDDEN2] = h.try_into().expect("row");
                    let d: &mut [f32; HIDDEN2] = d.try_into().expect("row");
                    for k in 0..HIDDEN2 {
                        d[k] = keep_if_active(dq * w3a[k], h[k]);
                    }
                }
            }
        }
        if let Some(g) = grad.as_deref_mut() {
            // dW2 = H1ᵀ·dH2
            gemm(
                1.0,
                Mat::rm(h1, b, HIDDEN1).t(),
                Mat::rm(dh2, b, HIDDEN2),
                0.0,
                &mut g[w2..b2],
            );
        }
        // dH1 = (dH2·W2ᵀ) ⊙ [H1 > 0]
        gemm(
            1.0,
            Mat::rm(dh2, b, HIDDEN2),
            Mat::rm(&p[w2..b2], HIDDEN1, HIDDEN2).t(),
            0.0,
            dh1,
        );
        match grad {
            Some(g) => {
                let gb1: &mut [f32; HIDDEN1] = (&mut g[b1..w2]).try_into().expect("128 biases");
                gb1.fill(0.0);
                for (d, h) in dh1.chunks_exact_mut(HIDDEN1).zip(h1.chunks_exact(HIDDEN1)) {
                    let h: &[f32; HIDDEN1] = h.try_into().expect("row");
                    let d: &mut [f32; HIDDEN1] = d.try_into().expect("row");
                    for k in 0..HIDDEN1 {
                        d[k] = keep_if_active(d[k], h[k]);
                        gb1[k] += d[k];
                    }
                }
                let (gw1s, gw1a) = g[w1..b1].split_at_mut(d_obs * HIDDEN1);
                gemm(
                    1.0,
                    Mat::rm(s, b, d_obs).t(),
                    Mat::rm(dh1, b, HIDDEN1),
                    0.0,
                    gw1s,
                );
                gemm(
                    1.0,
                    Mat::rm(a, b, n).t(),
                    Mat::rm(dh1, b, HIDDEN1),
                    0.0,
                    gw1a,
                );
            }
            None => {
                for (d, h) in dh1.chunks_exact_mut(HIDDEN1).zip(h1.chunks_exact(HIDDEN1)) {
                    let h: &[f32; HIDDEN1] = h.try_into().expect("row");
                    let d: &mut [f32; HIDDEN1] = d.try_into().expect("row");
                    for k in 0..HIDDEN1 {
                        d[k] = keep_if_active(d[k], h[k]);
                    }
                }
            }
        }
    }

    /// After [`Critic::backward`]: the gradient with respect to the actions, `dA = dH1·W1ₐᵀ`
    /// (`b × n`, row-major).
    pub fn action_grad(&self, p: &[f32], b: usize, w: &CriticScratch, da: &mut [f32]) {
        let w1a = self.d_obs * HIDDEN1;
        gemm(
            1.0,
            Mat::rm(&w.dh1[..b * HIDDEN1], b, HIDDEN1),
            Mat::rm(&p[w1a..w1a + self.n_act * HIDDEN1], self.n_act, HIDDEN1).t(),
            0.0,
            &mut da[..b * self.n_act],
        );
    }

    /// Mean-squared TD loss `(1/b)·Σ (Q − y)²` and its parameter gradient in `grad`.
    #[allow(clippy::too_many_arguments)]
    pub fn loss_grad(
        &self,
        p: &[f32],
        s: &[f32],
        a: &[f32],
        y: &[f32],
        b: usize,
        w: &mut CriticScratch,
        grad: &mut [f32],
    ) -> f32 {
        self.forward(p, s, a, b, w);
        let mut loss = 0.0;
        let scale = 2.0 / b as f32;
        for ((dq, &q), &y) in w.dq[..b].iter_mut().zip(&w.q[..b]).zip(&y[..b]) {
            let e = q - y;
            loss += e * e;
            *dq = scale * e;
        }
        self.backward(p, s, a, b, w, Some(grad));
        loss / b as f32
    }
}

/// `d` where the ReLU output `h` is positive, else 0, as a bit mask rather than a branch so
/// the masking loops vectorise.
#[inline(always)]
fn keep_if_active(d: f32, h: f32) -> f32 {
    let mask = 0u32.wrapping_sub((h > 0.0) as u32);
    f32::from_bits(d.to_bits() & mask)
}

/// `x ← max(x + bias, 0)` row by row: the fused bias and ReLU pass.
fn bias_relu(x: &mut [f32], bias: &[f32]) {
    for row in x.chunks_exact_mut(bias.len()) {
        for (v, &c) in row.iter_mut().zip(bias) {
            *v = (*v + c).max(0.0);
        }
    }
}

#[cfg(test)]
pub(crate) mod reference {
    //! An independent `f64` implementation by plain loops: the oracle of the gradient tests.
    use super::*;

    /// `Q` of every transition, in f64.
    pub fn q(c: &Critic, p: &[f64], s: &[f64], a: &[f64], b: usize) -> Vec<f64> {
        let [w1, b1, w2, b2, w3, b3] = c.offsets();
        let d = c.d_in();
        (0..b)
            .map(|t| {
                let x: Vec<f64> = s[t * c.d_obs..(t + 1) * c.d_obs]
                    .iter()
                    .chain(&a[t * c.n_act..(t + 1) * c.n_act])
                    .copied()
                    .collect();
                let h1: Vec<f64> = (0..HIDDEN1)
                    .map(|k| {
                        let z: f64 = (0..d).map(|i| x[i] * p[w1 + i * HIDDEN1 + k]).sum();
                        (z + p[b1 + k]).max(0.0)
                    })
                    .collect();
                let h2: Vec<f64> = (0..HIDDEN2)
                    .map(|k| {
                        let z: f64 = (0..HIDDEN1).map(|i| h1[i] * p[w2 + i * HIDDEN2 + k]).sum();
                        (z + p[b2 + k]).max(0.0)
                    })
                    .collect();
                (0..HIDDEN2).map(|k| h2[k] * p[w3 + k]).sum::<f64>() + p[b3]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn f64s(x: &[f32]) -> Vec<f64> {
        x.iter().map(|&v| v as f64).collect()
    }

    fn setup(seed: u64) -> (Critic, Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>, usize) {
        let c = Critic {
            d_obs: 3 * 30,
            n_act: 3,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Larger weights than the init so that the ReLUs are far from all-on or all-off.
        let p: Vec<f32> = c.init(&mut rng).iter().map(|v| v * 3.0).collect();
        let b = 6;
        let s: Vec<f32> = (0..b * c.d_obs)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let a: Vec<f32> = (0..b * c.n_act)
            .map(|_| rng.random_range(0.0..1.0))
            .collect();
        let y: Vec<f32> = (0..b).map(|_| rng.random_range(-1.0..1.0)).collect();
        (c, p, s, a, y, b)
    }

    /// Relative check suited to f32: the analytic gradient is computed in f32 over sums of
    /// ~100 terms (relative error ~1e-6), the finite difference in f64 with h = 1e-6 (error
    /// ~1e-9), so 1e-3 of the gradient's scale separates a real error from rounding.
    fn close(analytic: f32, fd: f64, scale: f64) -> bool {
        (analytic as f64 - fd).abs() <= 1e-3 * fd.abs() + 1e-4 * scale
    }

    #[test]
    fn forward_matches_the_f64_reference() {
        let (c, p, s, a, _, b) = setup(1);
        let mut w = CriticScratch::new(b);
        c.forward(&p, &s, &a, b, &mut w);
        let r = reference::q(&c, &f64s(&p), &f64s(&s), &f64s(&a), b);
        for (q, r) in w.q[..b].iter().zip(&r) {
            assert!((*q as f64 - r).abs() < 1e-4 * (1.0 + r.abs()), "{q} vs {r}");
        }
        let active = w.h1[..b * HIDDEN1].iter().filter(|&&h| h > 0.0).count();
        assert!(
            active > b * HIDDEN1 / 5 && active < b * HIDDEN1 * 4 / 5,
            "{active}"
        );
    }

    #[test]
    fn parameter_gradient_matches_finite_differences() {
        let (c, p, s, a, y, b) = setup(2);
        let mut w = CriticScratch::new(b);
        let mut grad = vec![f32::NAN; c.param_count()];
        c.loss_grad(&p, &s, &a, &y, b, &mut w, &mut grad);
        let (p64, s64, a64) = (f64s(&p), f64s(&s), f64s(&a));
        let loss = |p: &[f64]| {
            let q = reference::q(&c, p, &s64, &a64, b);
            q.iter()
                .zip(&y)
                .map(|(q, &y)| (q - y as f64).powi(2))
                .sum::<f64>()
                / b as f64
        };
        let scale = grad.iter().fold(0.0f64, |m, g| m.max(g.abs() as f64));
        assert!(scale > 0.0);
        // Every block: a stride through W1 (both the observation and the action rows), all
        // of b1, a stride through W2, all of b2, w3 and b3.
        let [_, b1, w2, b2, _, _] = c.offsets();
        let idx: Vec<usize> = (0..b1)
            .step_by(37)
            .chain(c.d_obs * HIDDEN1..b1)
            .chain(b1..w2)
            .chain((w2..b2).step_by(29))
            .chain(b2..c.param_count())
            .collect();
        let h = 1e-6;
        let mut bad = Vec::new();
        for &i in &idx {
            let mut pp = p64.clone();
            pp[i] += h;
            let up = loss(&pp);
            pp[i] -= 2.0 * h;
            let down = loss(&pp);
            let fd = (up - down) / (2.0 * h);
            if !close(grad[i], fd, scale) {
                bad.push((i, grad[i], fd));
            }
        }
        assert!(
            bad.is_empty(),
            "{} of {} differ: {:?}",
            bad.len(),
            idx.len(),
            &bad[..bad.len().min(10)]
        );
    }

    #[test]
    fn action_gradient_matches_finite_differences() {
        let (c, p, s, a, _, b) = setup(3);
        let mut w = CriticScratch::new(b);
        c.forward(&p, &s, &a, b, &mut w);
        // d(Σ_t c_t·Q_t)/da with distinct weights per transition.
        let cw: Vec<f32> = (0..b).map(|t| 0.5 + t as f32).collect();
        w.dq[..b].copy_from_slice(&cw);
        c.backward(&p, &s, &a, b, &mut w, None);
        let mut da = vec![f32::NAN; b * c.n_act];
        c.action_grad(&p, b, &w, &mut da);
        let (p64, s64) = (f64s(&p), f64s(&s));
        let f = |a: &[f64]| {
            let q = reference::q(&c, &p64, &s64, a, b);
            q.iter().zip(&cw).map(|(q, &c)| q * c as f64).sum::<f64>()
        };
        let scale = da.iter().fold(0.0f64, |m, g| m.max(g.abs() as f64));
        assert!(scale > 0.0);
        let h = 1e-6;
        for i in 0..b * c.n_act {
            let mut aa = f64s(&a);
            aa[i] += h;
            let up = f(&aa);
            aa[i] -= 2.0 * h;
            let fd = (up - f(&aa)) / (2.0 * h);
            assert!(close(da[i], fd, scale), "action {i}: {} vs {fd}", da[i]);
        }
    }

    #[test]
    fn init_draws_weights_and_biases_from_their_ranges() {
        let c = Critic {
            d_obs: 60,
            n_act: 2,
        };
        let p = c.init(&mut ChaCha8Rng::seed_from_u64(9));
        let [_, b1, w2, b2, w3, b3] = c.offsets();
        let max = |r: std::ops::Range<usize>| p[r].iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(max(0..b1) <= 0.1 && max(0..b1) > 0.09);
        assert!(max(w2..b2) <= 0.1 && max(w3..b3) <= 0.1);
        assert!(max(b1..w2) <= 0.01 && max(b2..w3) <= 0.01 && p[b3].abs() <= 0.01);
        assert!(max(b1..w2) > 0.008);
        assert_eq!(p.len(), 62 * 128 + 128 + 128 * 64 + 64 + 64 + 1);
    }
}
