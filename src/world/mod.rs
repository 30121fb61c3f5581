//! The soft-voxel world on rapier2d (SPEC §2-3).
//!
//! A body is a lattice of point masses (one dynamic rapier body per grid point, rotations
//! locked, a small ball collider each) joined by rapier spring joints along every voxel edge
//! (shared edges once) and both diagonals of every voxel; see [`lattice`] for the topology and
//! the stiffness table. The terrain is fixed cuboids, one per run of equal column height
//! ([`ground`]), so risers are vertical faces.
//!
//! Choices the SPEC leaves open, and why:
//! - Corner balls rest *on* the surface: a ball's centre starts one [`BALL_RADIUS`] above the
//!   surface, so the lowest voxel row's bottom edge is at `surface + BALL_RADIUS`.
//! - An edge shared by an actuator and a passive voxel follows the actuator's target alone (the
//!   passive voxel resists through the shared edge's stiffness, the mean of both types, and
//!   through its own diagonals); an edge shared by two actuators that both actuate it takes the
//!   mean target, as SPEC says.
//! - Touch (input 27) is an exact geometric test against the terrain columns, not rapier's
//!   contact list: a corner touches when its ball is within [`sense::TOUCH_TOLERANCE`] of the surface
//!   (scenario field `sensing.touch_tolerance`).
//!   It is cheaper, deterministic by construction and does not depend on speculative contacts.
//! - Inversion guard: after each step's forces are reset, any voxel whose area falls below
//!   [`AREA_GUARD`]·L² gets a one-sided force along the area gradient of its corners, pushing the
//!   area back up. Rapier's springs alone let an occasional voxel fold under heavy load.
//! - Contacts are stiffer than rapier's defaults (120 Hz, damping ratio 5, small allowed error
//!   and prediction distance): with the defaults balls sank 5-7 mm. CCD stays on: without it
//!   fast corners went 2-3 cm into the ground before their contact was found.
//! - Ground friction is not rapier's: contacts are solved frictionless and each corner in
//!   contact is held by an elasto-plastic bristle ([`friction`]), since rapier's Coulomb
//!   friction made episodes chaotic (docs/CALIBRATION.md). Before that (world version 3):
//! - Each substep is one pass of two projected Gauss-Seidel sweeps with friction, and no
//!   unbiased "relax" pass ([`PGS_ITERATIONS`], [`STABILIZATION_ITERATIONS`]). Rapier's default
//!   solves friction only in the relax pass, after positions have been integrated with the
//!   velocities of the biased pass, in which the springs push corners along the ground with no
//!   friction resisting: every substep each loaded foot slid a little, in a direction set by the
//!   body's shape, and a robot holding a constant action crept at up to 1.6 voxels/s. The relax
//!   pass also re-applied every spring impulse, which kept a resting rigid block vibrating at
//!   2-3 cm/s forever. docs/WORLD.md has the measurements of every suspect.
//! - Springs are inserted in a mirror-symmetric order (`mirror_symmetric_order`), so a body
//!   and its mirror image are solved alike.
//!
//! Where the time goes (callgrind, filled 5×5 body on rugged ground, 0.44 M instructions per
//! step): almost all inside rapier, mostly building and solving the 110 scalar spring-joint
//! constraints per substep (spring joints have a motor on a free linear axis, which rapier
//! 0.36 does not batch into SIMD lanes), then CCD (~6 %). Resetting user forces every step
//! cost 17 % by itself, so forces are reset only after the guard has acted.

pub mod friction;
pub mod ground;
pub mod lattice;
pub mod sense;

use crate::body::{Body, GRID, Voxel};
use crate::terrain::Terrain;
use friction::Bristles;
use ground::Ground;
use lattice::Lattice;
use rapier2d::prelude::*;

/// Voxel edge length L in metres.
pub const VOXEL: f32 = 0.1;
/// Simulation step in seconds.
pub const DT: f32 = 0.01;
/// Gravitational acceleration, m/s².
pub const GRAVITY: f32 = 9.81;
/// Radius of each corner's ball collider, metres.
pub const BALL_RADIUS: f32 = 0.01;
/// Mass of each corner point, kg.
pub const CORNER_MASS: f32 = 0.05;
/// Below this fraction of L² a voxel's area is pushed back up by the inversion guard.
pub const AREA_GUARD: f32 = 0.35;
/// Stiffness of the inversion guard, N per (m² of missing area · m of gradient).
const AREA_GUARD_STIFFNESS: f32 = 6.0e5;
/// Rapier substeps per step (`num_solver_iterations`). Spring joints are not SIMD-eligible in
/// rapier 0.36, so the joint solve is scalar and its cost is linear in this number: 8 cost about
/// 1.05 M instructions per step for a filled 5×5 body, 3 cost 0.53 M, with no loss of
/// stability over 1200 random bodies per terrain (minimum voxel area 0.15 L² either way);
/// 3 also keeps free fall within about 1 % of ½gt² (semi-implicit Euler per substep).
pub const SOLVER_ITERATIONS: usize = 3;
/// Projected Gauss-Seidel sweeps per substep (`num_internal_pgs_iterations`), friction
/// included in each. Two instead of rapier's one cost what the dropped relax pass saved (0.44 M
/// instructions per step for the filled 5×5 body on rugged ground, as before) and halve the time
/// a dropped body takes to come to rest (a rigid 3×3 block: 78 steps with one sweep, 42 with
/// two, both with row-major spring order).
pub const PGS_ITERATIONS: usize = 2;
/// Unbiased relax passes per substep (`num_internal_stabilization_iterations`): none, see the
/// module doc (friction must act in the same pass as the springs, or feet slide).
pub const STABILIZATION_ITERATIONS: usize = 0;
/// Version of the world's physics. Bump it whenever a change to the world changes any
/// trajectory (constants, solver settings, joint or collider set-up, rapier's version): stored
/// results are only comparable between runs of one world version.
///
/// Version 1 was the world before issue 10 (friction only in the relax pass; constant actions
/// crept). Version 2 solves friction with the springs, has no relax pass and inserts springs
/// in a mirror-symmetric order. Version 3 ends an episode that diverges ([`DIVERGED_SPEED`]);
/// every episode that does not diverge is bit-identical to version 2's. Version 4 (issue 23)
/// takes friction out of rapier's solver into elasto-plastic bristles ([`friction`]): rapier's
/// Coulomb friction made an episode's fitness a chaotic function of the controller.
pub const WORLD_VERSION: u32 = 4;
/// A corner faster than this (m/s) means the simulation has diverged: no gait comes near it
/// (the fastest corners of evolved jumping gaits reach 4-14 m/s; 4 000 random genomes on random
/// bodies stay under 11 m/s), while a blow-up, started by the inversion guard's stiff explicit
/// force, passes it within a few steps on its way to rapier's 400 m/s cap. An episode ends at
/// the first step that exceeds it and is scored at the state before (`episode::run`), so an
/// explosion is never a fitness (docs/WORLD.md).
pub const DIVERGED_SPEED: f32 = 30.0;
/// Period of the time signal inputs, in steps.
pub const CLOCK_PERIOD: usize = 25;

const BALL_GROUP: Group = Group::GROUP_1;
const TERRAIN_GROUP: Group = Group::GROUP_2;

/// Physical parameters of the world; `Default` gives SPEC's values.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldParams {
    /// Ground friction coefficient (scenario field, default 1.0).
    pub friction: f32,
    /// Where the body starts (scenario field `episode.placement`, default [`Placement::Bbox`]).
    pub placement: Placement,
    /// Whether two voxels that meet only at a corner share one corner mass there (SPEC §2,
    /// the default) or get one each, as in EvoGym (scenario field
    /// `world.merge_diagonal_corners`; see [`lattice`]).
    pub merge_diagonal_corners: bool,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            friction: 1.0,
            placement: Placement::Bbox,
            merge_diagonal_corners: true,
        }
    }
}

/// How the body is placed at the start. SPEC places the body itself; EvoGym (the authors'
/// code) places the whole 5×5 design array, empty rows and columns included.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// The bounding box of the filled cells stands on the surface at the terrain's start
    /// ([`Terrain::start`]): column 1 on rugged ground, centred on flat ground (lamarck's
    /// default).
    #[default]
    Bbox,
    /// The whole 5×5 array's bottom-left corner is at the terrain's start surface: column 1 on
    /// rugged ground (EvoGym `add_from_array` at (1, 1) on the 1-high flat start), x = 0 on
    /// flat ground (at (100, 1) on the authors' 200-wide, 1-high floor: the array's left edge
    /// at the floor's middle). Empty bottom rows leave the body in the air, so it falls;
    /// empty left columns shift it right.
    Grid,
}

/// Set-ups beyond SPEC's world, for tests and tools: the default is SPEC's world.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Gravitational acceleration in m/s² (pointing down).
    pub gravity: f32,
    /// Extra height of the body above its resting position, metres.
    pub lift: f32,
    /// Fix the corners of the body's leftmost grid column in place (a cantilever).
    pub pin_left: bool,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            gravity: GRAVITY,
            lift: 0.0,
            pin_left: false,
        }
    }
}

struct Joint {
    handle: ImpulseJointHandle,
    /// Index into `lattice.springs`.
    spring: usize,
    /// Current rest length, metres.
    rest: f32,
    stiffness: f32,
    damping: f32,
}

/// One robot in its world.
pub struct World {
    physics: PhysicsWorld,
    lattice: Lattice,
    ground: Ground,
    corners: Vec<RigidBodyHandle>,
    joints: Vec<Joint>,
    /// Indices into `joints` of the springs some actuator drives.
    driven: Vec<usize>,
    actions: Vec<f32>,
    step: usize,
    /// Scratch positions, one per corner, refreshed each step.
    pos: Vec<[f32; 2]>,
    /// Whether the inversion guard applied forces in the last step (so they must be reset).
    guarded: bool,
    /// Ground friction ([`friction`]).
    bristles: Bristles,
}

impl World {
    /// Builds the robot `body` standing at the terrain's start position.
    pub fn new(body: &Body, terrain: &Terrain, params: &WorldParams) -> World {
        World::with_setup(body, terrain, params, &Setup::default())
    }

    /// Builds the world with a non-default [`Setup`].
    pub fn with_setup(
        body: &Body,
        terrain: &Terrain,
        params: &WorldParams,
        setup: &Setup,
    ) -> World {
        let lattice = Lattice::with_corners(body, params.merge_diagonal_corners);
        let ground = Ground::new(terrain, VOXEL);
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, -setup.gravity);
        let ip = &mut physics.integration_parameters;
        ip.dt = DT;
        ip.num_solver_iterations = SOLVER_ITERATIONS;
        ip.num_internal_pgs_iterations = PGS_ITERATIONS;
        ip.num_internal_stabilization_iterations = STABILIZATION_ITERATIONS;
        // Stiffer contacts than rapier's defaults: with them balls sank 5-7 mm, most of a
        // ball's radius.
        ip.static_contact_softness = SpringCoefficients::new(120.0, 5.0);
        ip.contact_softness = SpringCoefficients::new(120.0, 5.0);
        ip.normalized_allowed_linear_error = 0.0005;
        ip.normalized_prediction_distance = 0.005;

        for (x0, x1, h) in ground.runs() {
            let hx = (x1 - x0) / 2.0;
            let hy = (h - (ground.min_height() - ground::DEPTH)) / 2.0;
            // Rapier solves the contacts without friction; the bristles apply it
            // ([`friction`]). `user_data` tells terrain from corner balls.
            let collider = ColliderBuilder::cuboid(hx, hy)
                .translation(Vector::new(x0 + hx, h - hy))
                .friction(0.0)
                .user_data(u128::MAX)
                .collision_groups(InteractionGroups::new(
                    TERRAIN_GROUP,
                    BALL_GROUP,
                    InteractionTestMode::And,
                ))
                .build();
            physics.colliders.insert(collider);
        }

        let filled: Vec<(usize, usize)> = (0..GRID * GRID)
            .filter(|&i| body.cells()[i].is_filled())
            .map(|i| (i / GRID, i % GRID))
            .collect();
        let min_c = filled.iter().map(|p| p.1).min().unwrap_or(0);
        let max_c = filled.iter().map(|p| p.1).max().unwrap_or(0);
        let max_r = filled.iter().map(|p| p.0).max().unwrap_or(0);
        // The placed box's bottom-left at (sx, sy) voxels; `left` is its first grid column and
        // `bottom` the grid-point row of its bottom edge.
        let (sx, sy, left, bottom) = match params.placement {
            Placement::Bbox => {
                let (sx, sy) = terrain.start(max_c - min_c + 1);
                (sx, sy, min_c as f32, max_r as f32 + 1.0)
            }
            Placement::Grid => {
                let (sx, sy) = match terrain {
                    Terrain::Flat => (0.0, 0.0),
                    Terrain::Rugged(_) => terrain.start(GRID),
                };
                (sx, sy, 0.0, GRID as f32)
            }
        };
        let base_x = sx as f32 * VOXEL;
        let base_y = sy as f32 * VOXEL + BALL_RADIUS + setup.lift;

        let mut corners = Vec::with_capacity(lattice.points.len());
        let mut pos = Vec::with_capacity(lattice.points.len());
        for &(r, c) in &lattice.points {
            let x = base_x + (c as f32 - left) * VOXEL;
            let y = base_y + (bottom - r as f32) * VOXEL;
            let pinned = setup.pin_left && c == min_c;
            let rb = if pinned {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            }
            .translation(Vector::new(x, y))
            .lock_rotations()
            .additional_mass(CORNER_MASS)
            .can_sleep(false)
            .build();
            let h = physics.bodies.insert(rb);
            let ball = ColliderBuilder::ball(BALL_RADIUS)
                .density(0.0)
                .friction(0.0)
                .user_data(corners.len() as u128)
                .collision_groups(InteractionGroups::new(
                    BALL_GROUP,
                    TERRAIN_GROUP,
                    InteractionTestMode::And,
                ))
                .build();
            physics
                .colliders
                .insert_with_parent(ball, h, &mut physics.bodies);
            corners.push(h);
            pos.push([x, y]);
        }

        let actions = vec![1.0; lattice.actuators.len()];
        let mut joints = Vec::with_capacity(lattice.springs.len());
        let mut driven = Vec::new();
        // Effective mass of a spring between two equal corner masses.
        let m_eff = CORNER_MASS / 2.0;
        let order = mirror_symmetric_order(&lattice, min_c, max_c);
        for i in order {
            let s = &lattice.springs[i];
            let rest = Lattice::rest_length(s, &actions) * VOXEL;
            let damping = 2.0 * s.damping_ratio * (s.stiffness * m_eff).sqrt();
            let joint = SpringJointBuilder::new(rest, s.stiffness, damping)
                .spring_model(MotorModel::ForceBased)
                .build();
            let handle = physics
                .impulse_joints
                .insert(corners[s.a], corners[s.b], joint, true);
            if !s.actuators.is_empty() {
                driven.push(joints.len());
            }
            joints.push(Joint {
                handle,
                spring: i,
                rest,
                stiffness: s.stiffness,
                damping,
            });
        }

        World {
            physics,
            lattice,
            ground,
            corners,
            joints,
            driven,
            actions,
            step: 0,
            bristles: Bristles::new(pos.len(), params.friction),
            pos,
            guarded: false,
        }
    }

    /// Number of actuated voxels (row-major order, as [`Body::actuators`]).
    pub fn actuator_count(&self) -> usize {
        self.lattice.actuators.len()
    }

    /// Sets each actuator's action `u ∈ [0.6, 1.6]` (values outside are clamped); held until
    /// the next call. `actions` has one value per actuator; extra values are ignored and
    /// missing ones keep their previous action.
    pub fn set_actions(&mut self, actions: &[f32]) {
        for (a, &u) in self.actions.iter_mut().zip(actions) {
            *a = u.clamp(crate::brain::ACTION_MIN, crate::brain::ACTION_MAX);
        }
        for &j in &self.driven {
            let joint = &mut self.joints[j];
            let rest =
                Lattice::rest_length(&self.lattice.springs[joint.spring], &self.actions) * VOXEL;
            if rest != joint.rest {
                joint.rest = rest;
                if let Some(ij) = self.physics.impulse_joints.get_mut(joint.handle, false) {
                    ij.data.set_motor_position(
                        JointAxis::LinX,
                        rest,
                        joint.stiffness,
                        joint.damping,
                    );
                }
            }
        }
    }

    /// Advances one step of [`DT`].
    pub fn step(&mut self) {
        self.bristles.clear(&mut self.physics, &self.corners);
        self.apply_area_guard();
        self.bristles.apply(&mut self.physics, &self.corners, DT);
        self.physics.step();
        self.step += 1;
        for (p, &h) in self.pos.iter_mut().zip(&self.corners) {
            let t = self.physics.bodies[h].translation();
            *p = [t.x, t.y];
        }
    }

    /// Resets user forces and pushes every voxel whose area is below [`AREA_GUARD`]·L² back up
    /// along its area gradient (one-sided, so it never acts on a healthy voxel).
    fn apply_area_guard(&mut self) {
        let threshold = AREA_GUARD * VOXEL * VOXEL;
        if self.guarded {
            for &h in &self.corners {
                self.physics.bodies[h].reset_forces(false);
            }
            self.guarded = false;
        }
        for &(_, _, c) in &self.lattice.voxels {
            let p = c.map(|i| self.pos[i]);
            let area = quad_area(&p);
            if area >= threshold {
                continue;
            }
            self.guarded = true;
            let k = AREA_GUARD_STIFFNESS * (threshold - area);
            // Counter-clockwise order (y up): bottom-left, bottom-right, top-right, top-left.
            let ccw = [c[3], c[2], c[1], c[0]];
            for i in 0..4 {
                let next = self.pos[ccw[(i + 1) % 4]];
                let prev = self.pos[ccw[(i + 3) % 4]];
                // ∂A/∂x_i = (y_{i+1} - y_{i-1}) / 2, ∂A/∂y_i = (x_{i-1} - x_{i+1}) / 2.
                let g = Vector::new((next[1] - prev[1]) / 2.0, (prev[0] - next[0]) / 2.0);
                self.physics.bodies[self.corners[ccw[i]]].add_force(g * k, false);
            }
        }
    }

    /// The fastest corner's speed in m/s (compared with [`DIVERGED_SPEED`]).
    pub fn max_corner_speed(&self) -> f32 {
        self.corners
            .iter()
            .map(|&h| {
                let v = self.physics.bodies[h].linvel();
                v.x * v.x + v.y * v.y
            })
            .fold(0.0f32, f32::max)
            .sqrt()
    }

    /// Steps taken since the start.
    pub fn step_index(&self) -> usize {
        self.step
    }

    fn voxel_at(&self, r: isize, c: isize) -> Option<usize> {
        if r < 0 || c < 0 || r >= GRID as isize || c >= GRID as isize {
            return None;
        }
        self.lattice.voxel_of_cell[r as usize * GRID + c as usize]
    }

    /// Mean x of all corner masses, in metres.
    pub fn mean_x(&self) -> f64 {
        let sum: f64 = self.pos.iter().map(|p| p[0] as f64).sum();
        sum / self.pos.len() as f64
    }

    /// Mean y of all corner masses, in metres.
    pub fn mean_y(&self) -> f64 {
        let sum: f64 = self.pos.iter().map(|p| p[1] as f64).sum();
        sum / self.pos.len() as f64
    }

    /// Every voxel's type and its 4 corner positions (metres; top-left, top-right,
    /// bottom-right, bottom-left), row-major: what a renderer draws.
    pub fn voxel_quads(&self) -> Vec<(Voxel, [[f32; 2]; 4])> {
        self.lattice
            .voxels
            .iter()
            .map(|&(_, v, c)| (v, c.map(|i| self.pos[i])))
            .collect()
    }

    /// Positions of every corner mass (metres), in grid-point row-major order.
    pub fn corner_positions(&self) -> &[[f32; 2]] {
        &self.pos
    }

    /// Grid point `(row, col)` of every corner, in the order of [`World::corner_positions`].
    pub fn corner_grid_points(&self) -> &[(usize, usize)] {
        &self.lattice.points
    }

    /// Velocity of every corner mass (m/s).
    pub fn corner_velocities(&self) -> Vec<[f32; 2]> {
        self.corners
            .iter()
            .map(|&h| {
                let v = self.physics.bodies[h].linvel();
                [v.x, v.y]
            })
            .collect()
    }

    /// Area of the voxel at body cell `(row, col)` in m² (positive unless inverted), or `None`
    /// for an empty or outside cell.
    pub fn voxel_area(&self, row: usize, col: usize) -> Option<f32> {
        let vi = self.voxel_at(row as isize, col as isize)?;
        Some(quad_area(&self.lattice.voxels[vi].2.map(|i| self.pos[i])))
    }

    /// Areas of every voxel in row-major order, m².
    pub fn voxel_areas(&self) -> Vec<f32> {
        self.lattice
            .voxels
            .iter()
            .map(|&(_, _, c)| quad_area(&c.map(|i| self.pos[i])))
            .collect()
    }

    /// Signed distance from each corner's centre to the terrain surface, metres (negative
    /// inside the terrain).
    pub fn corner_clearances(&self) -> Vec<f32> {
        self.pos
            .iter()
            .map(|&[x, y]| self.ground.signed_distance(x, y))
            .collect()
    }
}

/// The order in which the springs are handed to rapier: outermost columns first (by the
/// distance of a spring's midpoint from the body's centre column, descending), then top to
/// bottom, then by kind, then left to right.
///
/// Rapier colours constraints greedily in insertion order and sweeps the colours in sequence, so
/// the order decides which springs are solved first. Row-major order solves the left side of a
/// body first, and of its mirror image the other side first: the two are solved differently and
/// walk differently. Keyed by distance from the centre, a spring and its mirror image come next
/// to each other in both bodies and land in the same colour, where their order does not matter.
/// Over 100 random bodies with clock-only gaits this cut the median relative difference between
/// a body and its mirror image from 17 % to 0.6 % and the 90th percentile from 91 % to 18 %
/// (docs/WORLD.md), at the same cost.
fn mirror_symmetric_order(lattice: &Lattice, min_c: usize, max_c: usize) -> Vec<usize> {
    let centre2 = (min_c + max_c + 1) as i64; // twice the centre column
    let key = |i: usize| {
        let s = &lattice.springs[i];
        let (ra, ca) = lattice.points[s.a];
        let (rb, cb) = lattice.points[s.b];
        let mid2 = (ca + cb) as i64; // twice the midpoint column
        (
            std::cmp::Reverse((mid2 - centre2).abs()),
            ra + rb,
            s.kind as u8,
            mid2,
        )
    };
    let mut order: Vec<usize> = (0..lattice.springs.len()).collect();
    order.sort_by_key(|&i| key(i));
    order
}

/// Area of a quad given as top-left, top-right, bottom-right, bottom-left (y up): positive
/// while the voxel is not inverted.
pub fn quad_area(p: &[[f32; 2]; 4]) -> f32 {
    // Shoelace over the counter-clockwise order bl, br, tr, tl.
    let q = [p[3], p[2], p[1], p[0]];
    let mut s = 0.0;
    for i in 0..4 {
        let a = q[i];
        let b = q[(i + 1) % 4];
        s += a[0] * b[1] - b[0] * a[1];
    }
    s / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn placed(body: &str, terrain: &Terrain, placement: Placement) -> World {
        let params = WorldParams {
            placement,
            ..WorldParams::default()
        };
        World::new(&Body::parse(body).unwrap(), terrain, &params)
    }

    /// Lowest corner's height above the surface and leftmost corner's x, in voxels.
    fn low_left(w: &World) -> (f32, f32) {
        let gap = w
            .corner_clearances()
            .iter()
            .fold(f32::INFINITY, |a, &b| a.min(b))
            - BALL_RADIUS;
        let x = w
            .corner_positions()
            .iter()
            .fold(f32::INFINITY, |a, p| a.min(p[0]));
        (gap / VOXEL, x / VOXEL)
    }

    #[test]
    fn grid_placement_keeps_empty_bottom_rows_and_left_columns() {
        let rugged = Terrain::Rugged(crate::terrain::RuggedProfile::random(
            &mut crate::seed::rng(7),
        ));
        // Two empty bottom rows and one empty left column.
        let body = "00333/00101/00101/00000/00000";
        let near =
            |(a, b): (f32, f32), (c, d): (f32, f32)| (a - c).abs() < 1e-5 && (b - d).abs() < 1e-5;
        // Rugged: the box at column 1, bbox on the surface, grid 2 voxels up and 2 columns
        // right (the array's bottom-left at column 1, on the surface).
        let b = low_left(&placed(body, &rugged, Placement::Bbox));
        let g = low_left(&placed(body, &rugged, Placement::Grid));
        assert!(near(b, (0.0, 1.0)), "{b:?}");
        assert!(near(g, (2.0, 3.0)), "{g:?}");
        // Flat: bbox centred on x = 0 (3 columns wide), grid with the array's left edge at 0.
        let b = low_left(&placed(body, &Terrain::Flat, Placement::Bbox));
        let g = low_left(&placed(body, &Terrain::Flat, Placement::Grid));
        assert!(near(b, (0.0, -1.5)), "{b:?}");
        assert!(near(g, (2.0, 2.0)), "{g:?}");
        // A body that fills the bottom row and left column starts in the same place either
        // way on rugged ground: the same positions, bit for bit.
        let full = "00000/00000/03330/01010/11111";
        assert_eq!(
            placed(full, &rugged, Placement::Bbox).corner_positions(),
            placed(full, &rugged, Placement::Grid).corner_positions()
        );
        // Under grid the hollow body falls: after 60 steps it rests on the ground.
        let mut w = placed(body, &rugged, Placement::Grid);
        for _ in 0..60 {
            w.step();
        }
        let (gap, _) = low_left(&w);
        assert!(gap.abs() < 0.01, "landed gap {gap} voxels");
    }

    #[test]
    fn unmerged_diagonal_corners_are_two_masses_that_move_apart() {
        // A ring whose voxels (2, 1) and (3, 2) meet only at grid point (3, 2).
        let body = Body::parse("00000/01110/03010/00110/00000").unwrap();
        let build = |merge_diagonal_corners| {
            let params = WorldParams {
                merge_diagonal_corners,
                ..WorldParams::default()
            };
            let mut w = World::new(&body, &Terrain::Flat, &params);
            for t in 0..100 {
                w.set_actions(&[if (t / 10) % 2 == 0 { 1.6 } else { 0.6 }]);
                w.step();
            }
            w
        };
        let merged = build(true);
        let split = build(false);
        assert_eq!(
            split.corner_positions().len(),
            merged.corner_positions().len() + 1
        );
        let at = |w: &World| -> Vec<[f32; 2]> {
            w.corner_grid_points()
                .iter()
                .zip(w.corner_positions())
                .filter(|(p, _)| **p == (3, 2))
                .map(|(_, &x)| x)
                .collect()
        };
        assert_eq!(at(&merged).len(), 1);
        let two = at(&split);
        assert_eq!(two.len(), 2);
        let gap = (two[0][0] - two[1][0]).hypot(two[0][1] - two[1][1]);
        assert!(gap > 0.001, "the two corner masses stayed {gap} m apart");
        // Each voxel still has its own four corners, so every area stays positive.
        assert!(split.voxel_areas().iter().all(|&a| a > 0.0));
    }
}
