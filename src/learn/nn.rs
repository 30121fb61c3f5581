//! Small dense-network kernels for DDPG: Adam, global-norm gradient clipping, soft target
//! updates and the reductions they use (matrix products are in [`crate::learn::matrix`]).
//!
//! Everything is `f32` over flat parameter slices, so one network's parameters are one slice
//! and Adam, clipping and the soft update are single passes over it. The passes are written
//! over fixed-width chunks with independent accumulators so the compiler vectorises them; each
//! fixes its summation order, so results are bit-identical from run to run on one machine.

/// Lanes of the chunked reductions: wide enough for AVX-512, fixed so the summation order
/// (and so every result bit) does not depend on the machine's vector width.
const LANES: usize = 16;

/// `Σ xᵢ²`, summed in a fixed chunked order.
pub fn sum_squares(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut chunks = x.chunks_exact(LANES);
    for ch in &mut chunks {
        for l in 0..LANES {
            acc[l] += ch[l] * ch[l];
        }
    }
    let mut s: f32 = chunks.remainder().iter().map(|v| v * v).sum();
    for a in acc {
        s += a;
    }
    s
}

/// `Σ aᵢ·bᵢ`, summed in a fixed chunked order.
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f32; LANES];
    let mut ca = a.chunks_exact(LANES);
    let mut cb = b.chunks_exact(LANES);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for v in acc {
        s += v;
    }
    s
}

/// Clips a gradient to global L2 norm `max_norm` the way PyTorch's `clip_grad_norm_` does
/// (scale by `max_norm / (norm + 1e-6)` when that is below 1). Returns the norm before
/// clipping. The norm is over the whole slice: one network's gradient.
pub fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = sum_squares(grad).sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grad.iter_mut() {
            *g *= coef;
        }
    }
    norm
}

/// `target ← τ·source + (1 − τ)·target`, the soft (Polyak) update of a target network.
pub fn soft_update(target: &mut [f32], source: &[f32], tau: f32) {
    debug_assert_eq!(target.len(), source.len());
    let keep = 1.0 - tau;
    for (t, s) in target.iter_mut().zip(source) {
        *t = tau * s + keep * *t;
    }
}

/// Adam (Kingma & Ba) with PyTorch's defaults and bias correction, for one flat parameter
/// slice; its moments persist across a robot's episodes.
#[derive(Clone, Debug)]
pub struct Adam {
    lr: f32,
    beta1: f32,
    beta2: f32,
    eps: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    /// Adam for `len` parameters with learning rate `lr` and β1 0.9, β2 0.999, ε 1e-8.
    pub fn new(len: usize, lr: f32) -> Adam {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            m: vec![0.0; len],
            v: vec![0.0; len],
            t: 0,
        }
    }

    /// One descent step: `θ ← θ − lr·m̂/(√v̂ + ε)`.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        assert_eq!(params.len(), self.m.len(), "Adam built for another size");
        assert_eq!(grad.len(), self.m.len(), "gradient of another size");
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        // Bias corrections in f64, as PyTorch computes them in Python floats.
        let bc1 = 1.0 - (b1 as f64).powi(self.t);
        let bc2 = 1.0 - (b2 as f64).powi(self.t);
        let step = (self.lr as f64 / bc1) as f32;
        let inv_sqrt_bc2 = (1.0 / bc2.sqrt()) as f32;
        let kernel = AdamKernel {
            b1,
            b2,
            step,
            inv_sqrt_bc2,
            eps: self.eps,
        };
        kernel.run(params, grad, &mut self.m, &mut self.v);
    }
}

/// One Adam pass's constants. The pass is compiled twice, for the baseline target and for
/// AVX-512, and picked at run time: with small critics it costs as much as the matrix
/// products, and its `sqrt` and division are what the wider vectors speed up. Every operation
/// is an elementwise IEEE `+ − × ÷ √` (no fused multiply-add), so both versions give the
/// same bits.
struct AdamKernel {
    b1: f32,
    b2: f32,
    step: f32,
    inv_sqrt_bc2: f32,
    eps: f32,
}

impl AdamKernel {
    fn run(&self, params: &mut [f32], grad: &[f32], m: &mut [f32], v: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            unsafe { self.run_avx512(params, grad, m, v) };
            return;
        }
        self.run_any(params, grad, m, v);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn run_avx512(&self, params: &mut [f32], grad: &[f32], m: &mut [f32], v: &mut [f32]) {
        self.run_any(params, grad, m, v);
    }

    #[inline(always)]
    fn run_any(&self, params: &mut [f32], grad: &[f32], m: &mut [f32], v: &mut [f32]) {
        let (b1, b2, step, inv, eps) = (self.b1, self.b2, self.step, self.inv_sqrt_bc2, self.eps);
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(m.iter_mut())
            .zip(v.iter_mut())
        {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= step * *m / (v.sqrt() * inv + eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_caps_the_global_norm_and_leaves_small_gradients_alone() {
        let mut g: Vec<f32> = (0..1000).map(|i| ((i * 7919) % 13) as f32 - 6.0).collect();
        let before = sum_squares(&g).sqrt();
        assert!(before > 1.0);
        let dir: Vec<f32> = g.iter().map(|x| x / before).collect();
        let reported = clip_grad_norm(&mut g, 1.0);
        assert_eq!(reported, before);
        let after = sum_squares(&g).sqrt();
        assert!((after - 1.0).abs() < 1e-4, "{after}");
        for (x, d) in g.iter().zip(&dir) {
            assert!((x - d).abs() < 1e-5, "clipping keeps the direction");
        }
        let mut small = vec![0.01f32; 100]; // norm 0.1
        let copy = small.clone();
        clip_grad_norm(&mut small, 1.0);
        assert_eq!(small, copy);
    }

    #[test]
    fn adam_first_step_moves_each_parameter_by_lr_against_its_gradient_sign() {
        // With bias correction, step 1 is lr·g/(|g| + ε) ≈ lr·sign(g).
        let mut p = vec![0.5f32, -0.5, 0.0];
        let g = [2.0f32, -0.001, 1e3];
        let mut adam = Adam::new(3, 1e-2);
        adam.step(&mut p, &g);
        assert!((p[0] - 0.49).abs() < 1e-6, "{p:?}");
        assert!((p[1] + 0.49).abs() < 1e-5, "{p:?}");
        assert!((p[2] + 0.01).abs() < 1e-6, "{p:?}");
        assert_eq!(adam.t, 1);
    }

    #[test]
    fn adam_gives_the_same_bits_on_every_code_path() {
        let n = 1000;
        let grad: Vec<f32> = (0..n)
            .map(|i| ((i * 37) % 101) as f32 * 0.013 - 0.6)
            .collect();
        let k = AdamKernel {
            b1: 0.9,
            b2: 0.999,
            step: 1e-3,
            inv_sqrt_bc2: 31.6,
            eps: 1e-8,
        };
        let start: Vec<f32> = (0..n).map(|i| (i as f32).sin()).collect();
        let (mut p1, mut m1, mut v1) = (start.clone(), vec![0.01f32; n], vec![0.02f32; n]);
        let (mut p2, mut m2, mut v2) = (p1.clone(), m1.clone(), v1.clone());
        k.run(&mut p1, &grad, &mut m1, &mut v1); // the dispatched (AVX-512 where available)
        k.run_any(&mut p2, &grad, &mut m2, &mut v2); // the baseline
        assert_eq!(p1, p2);
        assert_eq!((&m1, &v1), (&m2, &v2));
        // Without AVX-512 the dispatched path is the baseline, so the comparison above holds
        // trivially there; the step itself is checked on every machine against Adam's update
        // in f64.
        for i in 0..n {
            let g = grad[i] as f64;
            let m = 0.9 * 0.01f32 as f64 + 0.1 * g;
            let v = 0.999 * 0.02f32 as f64 + 0.001 * g * g;
            let want = start[i] as f64 - 1e-3 * m / (v.sqrt() * 31.6 + 1e-8);
            assert!(
                (p2[i] as f64 - want).abs() < 1e-6,
                "{i}: {} vs {want}",
                p2[i]
            );
            assert!(
                (m2[i] as f64 - m).abs() < 1e-7 && (v2[i] as f64 - v).abs() < 1e-7,
                "{i}"
            );
        }
        assert_ne!(p1, start);
    }

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut p = vec![3.0f32, -2.0];
        let mut adam = Adam::new(2, 0.05);
        for _ in 0..2000 {
            let g = [2.0 * (p[0] - 1.0), 2.0 * (p[1] + 1.0)];
            adam.step(&mut p, &g);
        }
        assert!(
            (p[0] - 1.0).abs() < 1e-2 && (p[1] + 1.0).abs() < 1e-2,
            "{p:?}"
        );
    }

    #[test]
    fn soft_update_moves_tau_of_the_way() {
        let mut t = vec![0.0f32, 1.0];
        soft_update(&mut t, &[1.0, 1.0], 0.25);
        assert_eq!(t, vec![0.25, 1.0]);
    }

    #[test]
    fn reductions_match_plain_sums() {
        let x: Vec<f32> = (0..37).map(|i| i as f32 * 0.1).collect();
        let y: Vec<f32> = (0..37).map(|i| 1.0 - i as f32 * 0.01).collect();
        let d: f64 = x.iter().zip(&y).map(|(a, b)| *a as f64 * *b as f64).sum();
        let s: f64 = x.iter().map(|a| (*a as f64).powi(2)).sum();
        assert!((dot(&x, &y) as f64 - d).abs() < 1e-4);
        assert!((sum_squares(&x) as f64 - s).abs() < 1e-3);
    }
}
