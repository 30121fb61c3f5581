//! Why a DDPG learner cannot be built or restored.

use crate::brain::GenomeError;
use crate::exit::{Exit, ExitClass};
use thiserror::Error;

/// Why a DDPG learner cannot be built or restored.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DdpgError {
    /// A configuration field is out of range.
    #[error("ddpg.{field} {message}")]
    Config {
        /// The field name.
        field: &'static str,
        /// What is wrong and what is valid.
        message: String,
    },
    /// The starting genome does not fit the brain.
    #[error("ddpg start genome: {0}")]
    Genome(#[from] GenomeError),
    /// The body has no actuated voxel.
    #[error("ddpg needs at least one actuated voxel, the robot has 0")]
    NoActuators,
    /// `inputs` is neither 30 nor 31.
    #[error("ddpg inputs per voxel = {0}, expected 30 or 31")]
    Inputs(usize),
    /// Restoring: more trials stored than the budget.
    #[error("{stored} trials stored, but a DDPG lifetime has only {budget}")]
    TooManyTrials {
        /// Stored trials.
        stored: usize,
        /// The budget (`episodes`).
        budget: usize,
    },
    /// Restoring: a re-run trial's genome differs from the stored one.
    #[error("re-running DDPG trial {index} gave a different genome than the one stored")]
    GenomeMismatch {
        /// The trial index.
        index: usize,
    },
    /// Restoring: a re-run fitness differs from the stored one.
    #[error("re-running DDPG trial {index} gave fitness {rerun}, but {stored} is stored")]
    FitnessMismatch {
        /// The trial index.
        index: usize,
        /// The stored fitness.
        stored: f64,
        /// The re-run fitness.
        rerun: f64,
    },
}

/// A DDPG configuration, genome or stored lifetime that does not fit: the user's input.
impl ExitClass for DdpgError {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}
