//! DDPG's settings, each a scenario field under `[ddpg]`, with SPEC §5.2's values as the
//! default, and the checks that name a bad one.

use serde::{Deserialize, Serialize};

/// DDPG settings; `Default` gives SPEC §5.2's values. Every field is a scenario field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdpgConfig {
    /// Trials per lifetime: `episodes − 1` learning episodes and one final re-run (50).
    pub episodes: usize,
    /// Adam learning rate of actor and critic (1e-4).
    pub lr: f64,
    /// Discount γ (0.95).
    pub gamma: f64,
    /// Soft target-update rate τ (0.01).
    pub tau: f64,
    /// Replay buffer capacity in transitions (2000).
    pub buffer: usize,
    /// Largest batch (64); smaller while the buffer holds fewer transitions.
    pub batch: usize,
    /// Critic steps after each transition (5).
    pub critic_updates: usize,
    /// Actor steps after the critic steps (1).
    pub actor_updates: usize,
    /// Global gradient-norm limit of each network (1.0).
    pub clip: f64,
    /// Standard deviation of Gaussian noise added to the raw action `a ∈ [0, 1]` (then
    /// clipped back into [0, 1]) while learning (0: none).
    pub noise: f64,
    /// What the actor's Adam steps on (default `genome`; the authors' code `weights`). Left
    /// out of the canonical text at its default, so existing scenarios keep their identity.
    #[serde(skip_serializing_if = "is_default")]
    pub optimise: Optimise,
    /// How often a minibatch is drawn (default `per-update`; the authors' code
    /// `per-transition`). Left out of the canonical text at its default. (Named `batch_draw`
    /// because `batch` is the batch size.)
    #[serde(skip_serializing_if = "is_default")]
    pub batch_draw: BatchDraw,
    /// Simulation steps after an action at which its transition's reward and next state are
    /// read, 1 to the control period. Unset (the default): the whole control period, the next
    /// state being the one the next action sees. The authors' `util/world.py: run_simulator`
    /// reads them after 4 of the 5 steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transition_steps: Option<usize>,
}

/// How often the replay buffer is sampled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BatchDraw {
    /// A fresh minibatch for every critic and every actor update (6 per transition by default).
    #[default]
    PerUpdate,
    /// One minibatch per transition, shared by all its critic updates and its actor update,
    /// as the authors' `reinforcement_learning/ddpg.py: update` does.
    PerTransition,
}

/// What the actor's Adam optimiser (and its gradient clip and box clamp) works on.
///
/// Adam's step is about `lr` per coordinate whatever the gradient's scale, so the choice sets
/// how fast each decoded tensor moves: stepping on the genome moves a decoded tensor by about
/// `scale · lr` (hidden biases 0.1·lr, output weights 2·lr), stepping on the weights moves
/// every tensor by about `lr`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Optimise {
    /// The genome `g ∈ [-1, 1]^P` (the paper's reading: the genome is the actor).
    #[default]
    Genome,
    /// The decoded weights and biases, clamped to their decoded ranges (hidden weights
    /// [-1, 1], hidden biases [-0.1, 0.1], output weights [-2, 2], output bias [-1, 1]); the
    /// genome is re-encoded from them after every step. The authors' `learn.py: learn` builds
    /// the Adam over the decoded tensors, `rl.py: clip_policy_params` clamps them.
    Weights,
}

/// Whether a value is its type's default (for `skip_serializing_if`).
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            episodes: 50,
            lr: 1e-4,
            gamma: 0.95,
            tau: 0.01,
            buffer: 2000,
            batch: 64,
            critic_updates: 5,
            actor_updates: 1,
            clip: 1.0,
            noise: 0.0,
            optimise: Optimise::Genome,
            batch_draw: BatchDraw::PerUpdate,
            transition_steps: None,
        }
    }
}

/// Most transitions of the replay buffer. It is allocated whole when a lifetime starts, so a
/// typo beyond this would abort the process; the paper's lifetime (50 episodes of 500 steps,
/// acting every 5) makes only 5 000 transitions.
pub const MAX_BUFFER: usize = 1_000_000;

impl DdpgConfig {
    /// Whether trial `index` is the lifetime's last: a plain episode of the best
    /// start-of-episode genome so far, without learning (see the module doc). The one place
    /// this rule is written; a replay asks it to know which trials stand alone.
    pub fn is_final(&self, index: usize) -> bool {
        index + 1 == self.episodes
    }

    /// Checks every field's range. The error is `(field, message)` with the message in the
    /// scenario validator's form, e.g. `("batch", "is 0, must be at least 1")`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let bad = |field: &'static str, value: String, valid: &str| {
            Err((field, format!("is {value}, must be {valid}")))
        };
        if self.episodes < 2 {
            return bad(
                "episodes",
                self.episodes.to_string(),
                "at least 2 (learning episodes plus the final re-run)",
            );
        }
        if !(self.lr.is_finite() && self.lr >= 0.0) {
            return bad("lr", self.lr.to_string(), "a finite number ≥ 0");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", self.gamma.to_string(), "a number in [0, 1]");
        }
        if !(0.0..=1.0).contains(&self.tau) {
            return bad("tau", self.tau.to_string(), "a number in [0, 1]");
        }
        if !(1..=MAX_BUFFER).contains(&self.buffer) {
            return bad(
                "buffer",
                self.buffer.to_string(),
                &format!(
                    "1 to {MAX_BUFFER} transitions (it is allocated whole when a lifetime starts)"
                ),
            );
        }
        if self.batch == 0 {
            return bad("batch", "0".into(), "at least 1 transition");
        }
        if !(self.clip > 0.0 && self.clip.is_finite()) {
            return bad("clip", self.clip.to_string(), "a finite number > 0");
        }
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return bad("noise", self.noise.to_string(), "a finite number ≥ 0");
        }
        if self.transition_steps == Some(0) {
            return bad(
                "transition_steps",
                "0".into(),
                "1 to the control period (episode.control_every)",
            );
        }
        Ok(())
    }

    /// Checks `transition_steps` against the episode's control period: `(field, message)`.
    pub fn validate_for(&self, control_every: usize) -> Result<(), (&'static str, String)> {
        match self.transition_steps {
            Some(k) if !(1..=control_every).contains(&k) => Err((
                "transition_steps",
                format!(
                    "is {k}, must be 1 to the control period (episode.control_every = {control_every})"
                ),
            )),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transition_steps_must_fit_the_control_period() {
        let c = |k| DdpgConfig {
            transition_steps: Some(k),
            ..DdpgConfig::default()
        };
        assert!(
            c(0).validate()
                .unwrap_err()
                .1
                .contains("1 to the control period")
        );
        assert!(c(5).validate_for(5).is_ok() && c(1).validate_for(5).is_ok());
        let (field, m) = c(6).validate_for(5).unwrap_err();
        assert_eq!(field, "transition_steps");
        assert!(
            m.contains("is 6, must be 1 to the control period (episode.control_every = 5)"),
            "{m}"
        );
    }

    #[test]
    fn config_defaults_follow_the_spec_and_fill_missing_fields() {
        let c: DdpgConfig = toml::from_str("episodes = 10\nnoise = 0.1").unwrap();
        assert_eq!(c.episodes, 10);
        assert_eq!(c.noise, 0.1);
        assert_eq!(c.batch, 64);
        assert_eq!(c.buffer, 2000);
        assert_eq!(c.critic_updates, 5);
        assert_eq!(c.actor_updates, 1);
        assert_eq!((c.lr, c.gamma, c.tau, c.clip), (1e-4, 0.95, 0.01, 1.0));
        assert!(toml::from_str::<DdpgConfig>("batchsize = 3").is_err());
    }
}
