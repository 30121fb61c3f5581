//! The actor: the modular brain of SPEC §3 whose parameters *are* the genome `g ∈ [-1, 1]^P`.
//!
//! Decoding (hidden weight = g, hidden bias = 0.1 g, output weight = 2 g, output bias = g)
//! happens inside the forward and backward passes, so by default Adam steps and the box clamp
//! act on `g` itself and a trial's sample is simply the parameter vector. The authors' code
//! steps on the decoded tensors instead (`ddpg.optimise = "weights"`): for that the backward
//! pass also gives the gradient in decoded units ([`Actor::backward_decoded`]). The output is the raw sigmoid
//! `a ∈ [0, 1]`; the applied action is `u = 0.6 + a`.

use crate::brain::{
    ACTION_MIN, HIDDEN, HIDDEN_BIAS_SCALE, HIDDEN_WEIGHT_SCALE, OUTPUT_BIAS_SCALE,
    OUTPUT_WEIGHT_SCALE, sigmoid,
};
use crate::learn::matrix::{Mat, gemm};

/// The actor's shape for `inputs` inputs per voxel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Actor {
    /// Inputs per voxel (30 or 31).
    pub inputs: usize,
}

/// Activations of one batch of voxel rows, allocated once for the largest batch.
#[derive(Clone, Debug)]
pub struct ActorScratch {
    /// `R × 10` hidden activations (after ReLU).
    h: Vec<f32>,
    /// `R` actions `a ∈ [0, 1]`.
    pub a: Vec<f32>,
    dh: Vec<f32>,
    /// Decoded weights of the current pass (`10 × I`, then b1, w2, b2).
    dec: Vec<f32>,
}

impl ActorScratch {
    /// Buffers for up to `rows` voxel rows.
    pub fn new(actor: Actor, rows: usize) -> ActorScratch {
        ActorScratch {
            h: vec![0.0; rows * HIDDEN],
            a: vec![0.0; rows],
            dh: vec![0.0; rows * HIDDEN],
            dec: vec![0.0; actor.param_count()],
        }
    }
}

impl Actor {
    /// `P = 10·I + 21`.
    pub fn param_count(&self) -> usize {
        crate::brain::param_count(self.inputs)
    }

    fn offsets(&self) -> (usize, usize, usize) {
        let b1 = HIDDEN * self.inputs;
        (b1, b1 + HIDDEN, b1 + 2 * HIDDEN)
    }

    fn decode(&self, g: &[f32], dec: &mut [f32]) {
        let (b1, w2, b2) = self.offsets();
        for (d, &x) in dec[..b1].iter_mut().zip(&g[..b1]) {
            *d = x * HIDDEN_WEIGHT_SCALE;
        }
        for k in 0..HIDDEN {
            dec[b1 + k] = g[b1 + k] * HIDDEN_BIAS_SCALE;
            dec[w2 + k] = g[w2 + k] * OUTPUT_WEIGHT_SCALE;
        }
        dec[b2] = g[b2] * OUTPUT_BIAS_SCALE;
    }

    /// Actions of one control step, with exactly the arithmetic of [`crate::brain::Brain::act`]
    /// (same decoding, same summation order), so `0.6 + a` is bit-identical to the brain's
    /// action for the same genome.
    pub fn act(&self, g: &[f32], obs: &[f32], a: &mut [f32]) {
        let i_n = self.inputs;
        let (b1, w2, b2) = self.offsets();
        for (row, out) in obs.chunks_exact(i_n).zip(a.iter_mut()) {
            let mut z = g[b2] * OUTPUT_BIAS_SCALE;
            for k in 0..HIDDEN {
                let w = &g[k * i_n..(k + 1) * i_n];
                let mut h = g[b1 + k] * HIDDEN_BIAS_SCALE;
                for (x, o) in w.iter().zip(row) {
                    h += x * HIDDEN_WEIGHT_SCALE * o;
                }
                z += g[w2 + k] * OUTPUT_WEIGHT_SCALE * h.max(0.0);
            }
            *out = sigmoid(z);
        }
    }

    /// The applied action of a raw output.
    pub fn action_of(a: f32) -> f32 {
        ACTION_MIN + a
    }

    /// Batched forward pass over `rows` voxel rows (`obs` is `rows × I`): actions into `w.a`.
    pub fn forward(&self, g: &[f32], obs: &[f32], rows: usize, w: &mut ActorScratch) {
        let i_n = self.inputs;
        let (b1, w2, b2) = self.offsets();
        self.decode(g, &mut w.dec);
        let h = &mut w.h[..rows * HIDDEN];
        gemm(
            1.0,
            Mat::rm(obs, rows, i_n),
            Mat::rm(&w.dec[..b1], HIDDEN, i_n).t(),
            0.0,
            h,
        );
        let (bias, wout, bout) = (&w.dec[b1..w2], &w.dec[w2..b2], w.dec[b2]);
        for (row, a) in h.chunks_exact_mut(HIDDEN).zip(w.a[..rows].iter_mut()) {
            let mut z = bout;
            for k in 0..HIDDEN {
                row[k] = (row[k] + bias[k]).max(0.0);
                z += wout[k] * row[k];
            }
            *a = sigmoid(z);
        }
    }

    /// The decode scale of every parameter (hidden weights, hidden biases, output weights,
    /// output bias): decoded value = scale × gene.
    pub fn scales(&self) -> Vec<f32> {
        let (b1, w2, b2) = self.offsets();
        let mut s = vec![HIDDEN_WEIGHT_SCALE; self.param_count()];
        s[b1..w2].fill(HIDDEN_BIAS_SCALE);
        s[w2..b2].fill(OUTPUT_WEIGHT_SCALE);
        s[b2] = OUTPUT_BIAS_SCALE;
        s
    }

    /// After [`Actor::forward`]: the genome-space gradient of `Σ_r da_r · a_r` (the decode
    /// scales applied), into `grad`.
    pub fn backward(
        &self,
        obs: &[f32],
        rows: usize,
        da: &[f32],
        w: &mut ActorScratch,
        grad: &mut [f32],
    ) {
        let scales = [
            HIDDEN_WEIGHT_SCALE,
            HIDDEN_BIAS_SCALE,
            OUTPUT_WEIGHT_SCALE,
            OUTPUT_BIAS_SCALE,
        ];
        self.backward_scaled(obs, rows, da, w, grad, scales);
    }

    /// After [`Actor::forward`]: the gradient of `Σ_r da_r · a_r` with respect to the decoded
    /// weights and biases (what the authors' Adam steps on), into `grad`.
    pub fn backward_decoded(
        &self,
        obs: &[f32],
        rows: usize,
        da: &[f32],
        w: &mut ActorScratch,
        grad: &mut [f32],
    ) {
        self.backward_scaled(obs, rows, da, w, grad, [1.0; 4]);
    }

    /// The backward pass with `scales` = d(decoded)/d(parameter) of the four tensors.
    fn backward_scaled(
        &self,
        obs: &[f32],
        rows: usize,
        da: &[f32],
        w: &mut ActorScratch,
        grad: &mut [f32],
        scales: [f32; 4],
    ) {
        let [s_w1, s_b1, s_w2, s_b2] = scales;
        let i_n = self.inputs;
        let (b1, w2, b2) = self.offsets();
        let wout = &w.dec[w2..b2];
        let mut gb1 = [0.0f32; HIDDEN];
        let mut gw2 = [0.0f32; HIDDEN];
        let mut gb2 = 0.0f32;
        let wout: &[f32; HIDDEN] = wout.try_into().expect("10 output weights");
        for (((h, dh), &a), &da) in w.h[..rows * HIDDEN]
            .chunks_exact(HIDDEN)
            .zip(w.dh[..rows * HIDDEN].chunks_exact_mut(HIDDEN))
            .zip(&w.a[..rows])
            .zip(&da[..rows])
        {
            let h: &[f32; HIDDEN] = h.try_into().expect("row");
            let dh: &mut [f32; HIDDEN] = dh.try_into().expect("row");
            let dz = da * a * (1.0 - a);
            gb2 += dz;
            for k in 0..HIDDEN {
                gw2[k] += dz * h[k];
                // Bit mask instead of a branch, so the row vectorises.
                let mask = 0u32.wrapping_sub((h[k] > 0.0) as u32);
                dh[k] = f32::from_bits((dz * wout[k]).to_bits() & mask);
                gb1[k] += dh[k];
            }
        }
        // dW1 = dHᵀ·O
        gemm(
            s_w1,
            Mat::rm(&w.dh[..rows * HIDDEN], rows, HIDDEN).t(),
            Mat::rm(obs, rows, i_n),
            0.0,
            &mut grad[..b1],
        );
        for k in 0..HIDDEN {
            grad[b1 + k] = gb1[k] * s_b1;
            grad[w2 + k] = gw2[k] * s_w2;
        }
        grad[b2] = gb2 * s_b2;
    }
}

#[cfg(test)]
pub(crate) mod reference {
    //! Plain `f64` loops: the oracle of the gradient tests.
    use super::*;

    /// Raw actions of every row, in f64.
    pub fn act(actor: &Actor, g: &[f64], obs: &[f64], rows: usize) -> Vec<f64> {
        let i_n = actor.inputs;
        let (b1, w2, b2) = actor.offsets();
        (0..rows)
            .map(|r| {
                let o = &obs[r * i_n..(r + 1) * i_n];
                let mut z = g[b2] * OUTPUT_BIAS_SCALE as f64;
                for k in 0..HIDDEN {
                    let h: f64 = (0..i_n).map(|i| g[k * i_n + i] * o[i]).sum::<f64>()
                        + g[b1 + k] * HIDDEN_BIAS_SCALE as f64;
                    z += g[w2 + k] * OUTPUT_WEIGHT_SCALE as f64 * h.max(0.0);
                }
                1.0 / (1.0 + (-z).exp())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::{Brain, INPUTS};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random(seed: u64, rows: usize) -> (Actor, Vec<f32>, Vec<f32>) {
        let actor = Actor { inputs: INPUTS };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g: Vec<f32> = (0..actor.param_count())
            .map(|_| rng.random_range(-1.0..1.0f32) * 0.3)
            .collect();
        let obs: Vec<f32> = (0..rows * INPUTS)
            .map(|_| rng.random_range(-1.0..1.5f32))
            .collect();
        (actor, g, obs)
    }

    #[test]
    fn act_is_bit_identical_to_the_brain() {
        let (actor, g, obs) = random(4, 7);
        let g64: Vec<f64> = g.iter().map(|&v| v as f64).collect();
        let brain = Brain::decode(&g64, INPUTS).unwrap();
        let mut u = vec![0.0; 7];
        brain.act(&obs, &mut u);
        let mut a = vec![0.0; 7];
        actor.act(&g, &obs, &mut a);
        let mine: Vec<f32> = a.iter().map(|&a| Actor::action_of(a)).collect();
        assert_eq!(mine, u);
    }

    #[test]
    fn batched_forward_matches_the_reference() {
        let (actor, g, obs) = random(5, 40);
        let mut w = ActorScratch::new(actor, 40);
        actor.forward(&g, &obs, 40, &mut w);
        let g64: Vec<f64> = g.iter().map(|&v| v as f64).collect();
        let o64: Vec<f64> = obs.iter().map(|&v| v as f64).collect();
        let r = reference::act(&actor, &g64, &o64, 40);
        for (a, r) in w.a[..40].iter().zip(&r) {
            assert!((*a as f64 - r).abs() < 1e-5, "{a} vs {r}");
        }
    }

    #[test]
    fn genome_gradient_matches_finite_differences() {
        let rows = 12;
        let (actor, g, obs) = random(6, rows);
        let mut w = ActorScratch::new(actor, rows);
        actor.forward(&g, &obs, rows, &mut w);
        let da: Vec<f32> = (0..rows).map(|r| (r as f32 * 0.7).cos()).collect();
        let mut grad = vec![f32::NAN; actor.param_count()];
        actor.backward(&obs, rows, &da, &mut w, &mut grad);
        let o64: Vec<f64> = obs.iter().map(|&v| v as f64).collect();
        let f = |g: &[f64]| {
            reference::act(&actor, g, &o64, rows)
                .iter()
                .zip(&da)
                .map(|(a, &d)| a * d as f64)
                .sum::<f64>()
        };
        let scale = grad.iter().fold(0.0f64, |m, v| m.max(v.abs() as f64));
        let h = 1e-6;
        for i in 0..actor.param_count() {
            let mut gg: Vec<f64> = g.iter().map(|&v| v as f64).collect();
            gg[i] += h;
            let up = f(&gg);
            gg[i] -= 2.0 * h;
            let fd = (up - f(&gg)) / (2.0 * h);
            let err = (grad[i] as f64 - fd).abs();
            assert!(
                err <= 1e-3 * fd.abs() + 1e-4 * scale,
                "gene {i}: {} vs {fd}",
                grad[i]
            );
        }
    }
}
