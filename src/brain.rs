//! The modular brain (SPEC §3): one small network, shared by every actuated voxel, each voxel
//! feeding it its own input vector.
//!
//! Learners search and store the genome `g ∈ [-1, 1]^P`, never decoded weights; decoding scales
//! the genes (hidden weight = g, hidden bias = 0.1 g, output weight = 2 g, output bias = g, as in
//! the authors' code). The network computes in `f32`: physics is `f32` too, and DDPG's actor is
//! this same network.

use crate::exit::{Exit, ExitClass};
use thiserror::Error;

/// Hidden units.
pub const HIDDEN: usize = 10;
/// Inputs without the direction sensor.
pub const INPUTS: usize = 30;
/// Inputs with the direction sensor.
pub const INPUTS_WITH_SENSOR: usize = 31;
/// Lowest action: `u = ACTION_MIN + sigmoid(z)`.
pub const ACTION_MIN: f32 = 0.6;
/// Highest action.
pub const ACTION_MAX: f32 = 1.6;

/// Scale of each gene block when decoded.
pub const HIDDEN_WEIGHT_SCALE: f32 = 1.0;
/// Scale of hidden biases.
pub const HIDDEN_BIAS_SCALE: f32 = 0.1;
/// Scale of output weights.
pub const OUTPUT_WEIGHT_SCALE: f32 = 2.0;
/// Scale of the output bias.
pub const OUTPUT_BIAS_SCALE: f32 = 1.0;

/// Number of parameters for `inputs` inputs: `10·I + 10 + 10 + 1`.
pub const fn param_count(inputs: usize) -> usize {
    HIDDEN * inputs + HIDDEN + HIDDEN + 1
}

/// Why a genome cannot be decoded.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GenomeError {
    /// The genome has the wrong number of genes.
    #[error("genome has {found} values, expected {expected} (10·I + 21 with I = {inputs} inputs)")]
    Length {
        /// Genes found.
        found: usize,
        /// Genes expected.
        expected: usize,
        /// Inputs per voxel.
        inputs: usize,
    },
    /// A gene is NaN or outside the box.
    #[error("genome value {index} is {value}, every value must be a number in [-1, 1]")]
    OutOfBox {
        /// 0-based gene index.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// A genome the user gave or a database holds that does not fit the brain: the user's input.
impl ExitClass for GenomeError {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}

/// Checks a genome against the box `[-1, 1]^P`.
pub fn check_genome(genome: &[f64], inputs: usize) -> Result<(), GenomeError> {
    let expected = param_count(inputs);
    if genome.len() != expected {
        return Err(GenomeError::Length {
            found: genome.len(),
            expected,
            inputs,
        });
    }
    if let Some((index, &value)) = genome
        .iter()
        .enumerate()
        .find(|(_, v)| !(-1.0..=1.0).contains(*v))
    {
        return Err(GenomeError::OutOfBox { index, value });
    }
    Ok(())
}

/// Decoded weights of the modular network.
#[derive(Clone, Debug, PartialEq)]
pub struct Brain {
    inputs: usize,
    /// HIDDEN × inputs, row-major.
    w1: Vec<f32>,
    b1: [f32; HIDDEN],
    w2: [f32; HIDDEN],
    b2: f32,
}

impl Brain {
    /// Decodes a genome; rejects a wrong length, NaN or values outside `[-1, 1]`.
    pub fn decode(genome: &[f64], inputs: usize) -> Result<Brain, GenomeError> {
        check_genome(genome, inputs)?;
        let n1 = HIDDEN * inputs;
        let w1 = genome[..n1]
            .iter()
            .map(|&g| g as f32 * HIDDEN_WEIGHT_SCALE)
            .collect();
        let mut b1 = [0.0; HIDDEN];
        let mut w2 = [0.0; HIDDEN];
        for k in 0..HIDDEN {
            b1[k] = genome[n1 + k] as f32 * HIDDEN_BIAS_SCALE;
            w2[k] = genome[n1 + HIDDEN + k] as f32 * OUTPUT_WEIGHT_SCALE;
        }
        let b2 = genome[n1 + 2 * HIDDEN] as f32 * OUTPUT_BIAS_SCALE;
        Ok(Brain {
            inputs,
            w1,
            b1,
            w2,
            b2,
        })
    }

    /// Inputs per voxel.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// One forward pass for every actuated voxel at once: `obs` is `n × inputs` row-major, one
    /// row per actuator; writes the actions `u ∈ [0.6, 1.6]` into `actions` (length n).
    pub fn act(&self, obs: &[f32], actions: &mut [f32]) {
        let i_n = self.inputs;
        debug_assert_eq!(obs.len(), actions.len() * i_n);
        for (row, u) in obs.chunks_exact(i_n).zip(actions.iter_mut()) {
            let mut z = self.b2;
            for k in 0..HIDDEN {
                let w = &self.w1[k * i_n..(k + 1) * i_n];
                let mut h = self.b1[k];
                for (a, b) in w.iter().zip(row) {
                    h += a * b;
                }
                z += self.w2[k] * h.max(0.0);
            }
            *u = ACTION_MIN + sigmoid(z);
        }
    }
}

/// The logistic function, written so it neither overflows nor loses precision at large |z|.
pub fn sigmoid(z: f32) -> f32 {
    if z >= 0.0 {
        1.0 / (1.0 + (-z).exp())
    } else {
        let e = z.exp();
        e / (1.0 + e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn parameter_counts_match_the_paper() {
        assert_eq!(param_count(INPUTS), 321);
        assert_eq!(param_count(INPUTS_WITH_SENSOR), 331);
    }

    #[test]
    fn decoding_scales_each_block() {
        let inputs = INPUTS;
        let g = vec![1.0; param_count(inputs)];
        let b = Brain::decode(&g, inputs).unwrap();
        assert!(b.w1.iter().all(|&w| w == 1.0));
        assert!(b.b1.iter().all(|&w| (w - 0.1).abs() < 1e-7));
        assert!(b.w2.iter().all(|&w| w == 2.0));
        assert_eq!(b.b2, 1.0);
        let g: Vec<f64> = vec![-1.0; param_count(inputs)];
        let b = Brain::decode(&g, inputs).unwrap();
        assert!(b.b1.iter().all(|&w| (w + 0.1).abs() < 1e-7));
        assert!(b.w2.iter().all(|&w| w == -2.0));
    }

    #[test]
    fn outputs_stay_in_the_action_range_for_random_genomes() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for inputs in [INPUTS, INPUTS_WITH_SENSOR] {
            for _ in 0..200 {
                let g: Vec<f64> = (0..param_count(inputs))
                    .map(|_| rng.random_range(-1.0..=1.0))
                    .collect();
                let b = Brain::decode(&g, inputs).unwrap();
                let n = 7;
                let obs: Vec<f32> = (0..n * inputs)
                    .map(|_| rng.random_range(-3.0..3.0f32))
                    .collect();
                let mut u = vec![0.0; n];
                b.act(&obs, &mut u);
                assert!(
                    u.iter().all(|&x| (ACTION_MIN..=ACTION_MAX).contains(&x)),
                    "{u:?}"
                );
            }
        }
    }

    #[test]
    fn bad_genomes_are_rejected_clearly() {
        let e = Brain::decode(&[0.0; 320], INPUTS).unwrap_err();
        assert!(e.to_string().contains("320 values, expected 321"), "{e}");
        let mut g = vec![0.0; 321];
        g[5] = f64::NAN;
        let e = Brain::decode(&g, INPUTS).unwrap_err();
        assert!(matches!(e, GenomeError::OutOfBox { index: 5, .. }), "{e}");
        g[5] = 1.5;
        let e = Brain::decode(&g, INPUTS).unwrap_err();
        assert!(e.to_string().contains("value 5 is 1.5"), "{e}");
        assert!(Brain::decode(&vec![0.0; 321], INPUTS_WITH_SENSOR).is_err());
    }

    #[test]
    fn forward_matches_a_hand_computation() {
        // Only gene 0 (w1[0][0]) and the output weight of hidden unit 0 are set.
        let inputs = INPUTS;
        let mut g = vec![0.0; param_count(inputs)];
        g[0] = 0.5;
        g[HIDDEN * inputs + HIDDEN] = 0.25; // w2[0] = 0.5
        let b = Brain::decode(&g, inputs).unwrap();
        let mut obs = vec![0.0f32; inputs];
        obs[0] = 2.0;
        let mut u = [0.0f32];
        b.act(&obs, &mut u);
        // h0 = relu(0.5·2) = 1, z = 0.5·1 = 0.5.
        assert!((u[0] - (0.6 + sigmoid(0.5))).abs() < 1e-6);
    }
}
