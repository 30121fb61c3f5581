//! Ground friction as elasto-plastic bristles (world version 4).
//!
//! Why not rapier's own friction: its Coulomb friction is solved in the same projected
//! Gauss-Seidel sweeps as the springs, and whether a loaded foot sticks or slips in a substep
//! flips on differences far below anything a learner controls. Measured on the walker
//! `00000/00000/03330/01010/01010` with open-loop sinusoidal gaits (docs/CALIBRATION.md), a
//! phase change of 1e-5 rad moved the distance walked by about as much as the distance itself
//! (standard deviation / |distance| ≈ 1.1, and 0.9-1.1 with 4× the sweeps or substeps): one
//! episode's fitness was a chaotic function of the brain, so neither DDPG's critic nor BO's GP
//! could model it. EvoGym's friction is a smooth function of the state (tanh-regularised),
//! and there the same perturbation moves the distance by 2.5 %.
//!
//! Here each corner ball in contact with the terrain is tied to an anchor on the surface by a
//! tangential spring (stiffness [`BRISTLE_STIFFNESS`], damping [`BRISTLE_DAMPING`]); while the
//! spring's pull stays within `μ·N` the foot holds (static friction, with a pre-sliding
//! displacement of at most `μN / k`, a few millimetres), and beyond it the anchor is dragged
//! along so the pull stays `μ·N` (sliding friction). The friction force is a continuous
//! function of position, velocity and normal force, so the trajectory is a continuous function
//! of the controller. `N` is the normal impulse rapier's contact solver applied to the ball in
//! the previous step; rapier itself solves contacts without friction. The force is applied as
//! a force held through the step's substeps.
//!
//! The constants: a bristle is stable explicitly while `k·dt²/m ≤ 1` (k ≤ 500 N/m for a 0.05 kg
//! corner and 10 ms steps); at 500 N/m a foot carrying its share of a robot's weight (≈ 2 N)
//! yields at most 4 mm before it slides. The damping, 4 N·s/m, is held for a whole step, so it
//! must stay below the deadbeat limit `m/dt` (5 N·s/m) or a sliding foot's tangential velocity
//! would flip sign every step; at 1 N·s/m the bristle rang and the walker's distance under a
//! 1e-3 rad phase change varied 3.4 times as much (sd/|distance| 0.36 against 0.11,
//! docs/CALIBRATION.md).

use rapier2d::prelude::*;

/// Tangential stiffness of a contact's bristle, N/m.
pub const BRISTLE_STIFFNESS: f32 = 500.0;
/// Tangential damping of a contact's bristle, N·s/m.
pub const BRISTLE_DAMPING: f32 = 4.0;
/// Steps a corner keeps its anchor without a contact impulse. A resting foot's contact
/// impulse drops to zero now and then for a step; re-anchoring it there would let go of the
/// bristle's stretch, and a foot under a steady sideways load would ratchet along by up to
/// `μN / k` each time.
pub const ANCHOR_MEMORY: u8 = 5;

/// The bristles of one robot's corners: where each corner in contact is anchored.
#[derive(Clone, Debug)]
pub struct Bristles {
    /// Per corner, the surface point its bristle is tied to (`None` out of contact) and the
    /// steps since its last contact impulse.
    anchors: Vec<Option<(Vector, u8)>>,
    /// Per corner, the normal impulse and unit normal (terrain to ball) of the last step.
    contact: Vec<(f32, Vector)>,
    /// Friction coefficient μ.
    mu: f32,
    /// Corners given a friction force in the last step (their user force is reset first).
    pushed: Vec<usize>,
}

impl Bristles {
    /// Bristles for `corners` corner balls with friction coefficient `mu`.
    pub fn new(corners: usize, mu: f32) -> Bristles {
        Bristles {
            anchors: vec![None; corners],
            contact: vec![(0.0, Vector::Y); corners],
            mu,
            pushed: Vec::new(),
        }
    }

    /// Removes the friction forces of the last step (before anything else adds this step's).
    pub fn clear(&mut self, physics: &mut PhysicsWorld, corners: &[RigidBodyHandle]) {
        for i in self.pushed.drain(..) {
            physics.bodies[corners[i]].reset_forces(false);
        }
    }

    /// Adds this step's friction forces to the corner bodies, after [`Bristles::clear`]. A ball
    /// collider carries its corner's index in `user_data`; terrain colliders `u128::MAX`. A
    /// force, not an impulse: an impulse held against a spring leaves rapier reporting a
    /// velocity for a corner that does not move, which the velocity inputs would read.
    pub fn apply(&mut self, physics: &mut PhysicsWorld, corners: &[RigidBodyHandle], dt: f32) {
        self.read_contacts(physics);
        for (i, &h) in corners.iter().enumerate() {
            let (impulse, normal) = self.contact[i];
            if impulse <= 0.0 || self.mu <= 0.0 {
                self.anchors[i] = match self.anchors[i] {
                    Some((a, n)) if n < ANCHOR_MEMORY && self.mu > 0.0 => Some((a, n + 1)),
                    _ => None,
                };
                continue;
            }
            let body = &mut physics.bodies[h];
            let p = body.translation();
            let t = Vector::new(-normal.y, normal.x);
            let anchor = self.anchors[i].map_or(p, |(a, _)| a);
            self.anchors[i] = Some((anchor, 0));
            let limit = self.mu * impulse / dt;
            let mut stretch = (p - anchor).dot(t);
            if (BRISTLE_STIFFNESS * stretch).abs() > limit {
                // Sliding: the anchor follows so the bristle pulls with exactly μN.
                stretch = stretch.signum() * limit / BRISTLE_STIFFNESS;
                self.anchors[i] = Some((p - t * stretch, 0));
            }
            let force = (-BRISTLE_STIFFNESS * stretch - BRISTLE_DAMPING * body.linvel().dot(t))
                .clamp(-limit, limit);
            body.add_force(t * force, false);
            self.pushed.push(i);
        }
    }

    /// Collects the normal impulse and normal of every ball's terrain contacts of the last step.
    fn read_contacts(&mut self, physics: &PhysicsWorld) {
        self.contact.fill((0.0, Vector::Y));
        for pair in physics.narrow_phase.contact_pairs() {
            let PairContacts::Rigid(rigid) = &pair.contacts else {
                continue;
            };
            let data = |h: ColliderHandle| physics.colliders.get(h).map(|c| c.user_data);
            // The manifold normal points from collider 1 to collider 2.
            let (corner, sign) = match (data(pair.collider1), data(pair.collider2)) {
                (Some(a), _) if a != u128::MAX => (a as usize, -1.0),
                (_, Some(b)) if b != u128::MAX => (b as usize, 1.0),
                _ => continue,
            };
            for m in &rigid.manifolds {
                let impulse: f32 = m.points.iter().map(|p| p.data.impulse).sum();
                if impulse > 0.0 && corner < self.contact.len() {
                    let c = &mut self.contact[corner];
                    c.0 += impulse;
                    c.1 = m.data.normal * sign;
                }
            }
        }
    }
}
