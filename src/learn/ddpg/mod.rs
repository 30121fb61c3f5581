//! DDPG lifetime learning (SPEC §5.2): the modular brain is the actor, a centralised critic
//! per robot scores the joint observation and actions of all its actuated voxels, and both
//! learn online inside the robot's episodes.
//!
//! # One lifetime
//! Trials 0 … `episodes − 2` are learning episodes that continue the same actor, critic, Adam
//! moments and replay buffer; a trial's genome is the actor at the *start* of its episode and
//! its fitness that episode's fitness. Trial 0 stores the [`Seed`]'s genome unchanged (with its
//! kind and source); the actor holds it rounded to `f32`, which decodes to the same brain since
//! [`crate::brain::Brain::decode`] rounds to `f32` too. The last trial re-runs the best
//! start-of-episode genome so far as a plain episode without updates (kind `Episode`, no
//! source).
//!
//! # One learning episode
//! At every control step `t` the controller closes the previous transition
//! `(s_{t-5}, a_{t-5}, r, s_t)` with `r = 10·(progress_t − progress_{t-5})` (progress is the
//! goal-signed displacement in voxel lengths), pushes it into the FIFO replay buffer, runs
//! `critic_updates` critic steps and `actor_updates` actor steps, then acts on `s_t` with the
//! updated actor. The call after the last step (`last = true`) closes the final transition and
//! learns from it, so an episode of 500 steps yields 100 transitions. With
//! `transition_steps = k` below the control period (the authors' code: 4 of 5) a transition
//! closes `k` steps after its action instead: its reward covers those `k` steps and its `s'`
//! is read then, one or more steps before the state the next action sees.
//!
//! A critic step samples `min(batch, len)` distinct transitions (or, with `batch_draw =
//! "per-transition"`, the authors' reading, every step of a transition uses one sample), computes the targets
//! `y = r + γ·Q'(s', π(s'))` with the target critic and the *current* actor (no target actor,
//! no terminal states), takes one Adam step on the mean squared TD error with the gradient
//! clipped to global norm `clip`, and soft-updates the target (`τ`). An actor step samples its
//! own batch and takes one Adam step on `−mean Q(s, π(s))`, the gradient flowing through the
//! critic's action inputs into the shared actor (summed over voxels and transitions), clipped
//! likewise; the genome is then clamped to `[-1, 1]`. With `optimise = "weights"` (the
//! authors' code) Adam, the clip and the clamp act on the decoded weights instead, each tensor
//! clamped to its decoded range, and the genome is re-encoded from them (see [`Optimise`]).
//!
//! # Determinism and resume
//! All randomness comes from [`seed::rng`] streams derived from the learner's seed: critic
//! initialisation (`child(seed, 0)`), batch sampling (`child(seed, 1)`) and exploration noise
//! (`child(seed, 2)`, only drawn when `noise > 0`). The network kernels are single-threaded with
//! fixed summation orders, so the same seed gives bit-identical trials on one machine (across
//! machines, `matrixmultiply` picks its kernel by CPU features, which can change rounding).
//! The critic, buffer and Adam state are not stored, so a lifetime cannot be resumed from its
//! trials alone: [`DdpgLearner::restore`] rebuilds it by re-running the stored episodes and
//! checks that every re-run genome and fitness equal the stored ones bit for bit. The robot
//! actor does not need it: it stores a robot's trials only when the robot finishes and re-runs
//! an unfinished robot from scratch, which gives the same trials for the same seed.
//!
//! # Speed
//! Matrix products go through `matrixmultiply::sgemm` (its AVX-512 kernel on this machine);
//! the other passes are fused per layer (bias + ReLU, ReLU mask + bias gradient) and the Adam
//! pass is compiled for AVX-512 as well. All buffers are allocated once per robot.

mod actor;
mod agent;
mod config;
mod critic;
mod error;
mod learner;
mod replay;

pub use actor::{Actor, ActorScratch};
pub use agent::{Agent, LearningController};
pub use config::{BatchDraw, DdpgConfig, Optimise};
pub use critic::{Critic, CriticScratch, HIDDEN1, HIDDEN2};
pub use error::DdpgError;
pub use learner::DdpgLearner;
pub use replay::Replay;
