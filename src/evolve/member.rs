//! A robot of a finished generation: what selection and inheritance read of the parents.

use crate::body::Body;
use crate::learn::Trial;

/// A robot of a finished generation, as the next generation needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    /// Robot row id.
    pub id: i64,
    /// Slot in its generation.
    pub slot: usize,
    /// Body.
    pub body: Body,
    /// Own genome (generation 0 and Darwinian robots).
    pub genome: Option<Vec<f64>>,
    /// Fitness (best trial).
    pub fitness: f64,
    /// Before-learning fitness.
    pub before_fitness: f64,
    /// The trials its offspring can inherit ([`super::inheritance::Heritage::keep`]), not
    /// the whole lifetime: that is in the store, and holding it for every parent of every
    /// active run is what made memory grow.
    pub heritable: Vec<Trial>,
}
