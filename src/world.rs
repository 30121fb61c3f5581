//! The soft-voxel world on rapier2d (SPEC §2-3). API CONTRACT ONLY: being implemented.
//!
//! Other modules (episode, learners, replay) rely on exactly these items.

use crate::body::{Body, Voxel};
use crate::terrain::Terrain;

/// Voxel edge length L in metres.
pub const VOXEL: f32 = 0.1;
/// Simulation step in seconds.
pub const DT: f32 = 0.01;

/// Physical parameters of the world; `Default` gives SPEC's values.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldParams {
    /// Ground friction coefficient (scenario field, default 1.0).
    pub friction: f32,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams { friction: 1.0 }
    }
}

/// One robot in its world.
pub struct World {
    _private: (),
}

impl World {
    /// Builds the robot `body` standing at the terrain's start position.
    pub fn new(_body: &Body, _terrain: &Terrain, _params: &WorldParams) -> World {
        todo!()
    }
    /// Number of actuated voxels (row-major order, as [`Body::actuators`]).
    pub fn actuator_count(&self) -> usize {
        todo!()
    }
    /// Sets each actuator's action `u ∈ [0.6, 1.6]`; held until the next call.
    pub fn set_actions(&mut self, _actions: &[f32]) {
        todo!()
    }
    /// Advances one step of [`DT`].
    pub fn step(&mut self) {
        todo!()
    }
    /// Steps taken since the start.
    pub fn step_index(&self) -> usize {
        todo!()
    }
    /// Writes every actuator's input vector (SPEC §3), `actuator_count × inputs` row-major;
    /// `direction` is `Some(±1)` in sensing scenarios (then inputs = 31), else `None` (30).
    pub fn sense(&self, _direction: Option<f32>, _out: &mut [f32]) {
        todo!()
    }
    /// Mean x of all corner masses, in metres.
    pub fn mean_x(&self) -> f64 {
        todo!()
    }
    /// Every voxel's type and its 4 corner positions (metres; top-left, top-right,
    /// bottom-right, bottom-left), row-major: what a renderer draws.
    pub fn voxel_quads(&self) -> Vec<(Voxel, [[f32; 2]; 4])> {
        todo!()
    }
}
