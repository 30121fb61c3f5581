//! The body's mass-spring topology, independent of the physics engine: which grid points carry
//! a corner mass, which springs join them, how stiff each spring is and which actuators set its
//! rest length.
//!
//! Grid points are indexed `(row, col)` with `row, col ∈ 0..=5`, row 0 at the top (the body grid's
//! convention). Every voxel corner at the same grid point is one shared corner (SPEC §2), and an
//! edge shared by two voxels is one spring, so the lattice is built from sets keyed by grid point.
//!
//! [`Lattice::with_corners`] can instead keep two voxels that touch only diagonally (both
//! common orthogonal neighbours empty) apart at that point, each with its own corner mass, as
//! EvoGym does (`ObjectCreator.cpp: read_object_from_array` links corners only through an
//! orthogonal neighbour): scenario field `world.merge_diagonal_corners = false`.

use crate::body::{Body, GRID, Voxel};

/// Grid points per side (one more than voxels per side).
pub const POINTS: usize = GRID + 1;

/// Spring constants of one voxel type: stiffness (N/m) and damping ratio.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Spring stiffness in N/m.
    pub stiffness: f32,
    /// Damping ratio ζ of one spring between two corner masses.
    pub damping_ratio: f32,
}

/// Damping ratio of rigid and soft voxels' springs: critical, so a block dropped on the ground
/// comes to rest within a few dozen steps instead of ringing (soft voxels at 0.5 made the
/// bench's mixed filled body ring for 350 steps instead of about 200).
pub const DAMPING_RATIO: f32 = 1.0;

/// Damping ratio of actuated voxels' springs. World version 4 halves it from critical: with
/// smooth friction ([`super::friction`]) a critically damped body could hardly rock, so the
/// walker's median best of 50 BO trials fell from 4.0 voxels (world 3, where chaotic friction
/// made fitness a lottery) to 2.8; at 0.5 it is 4.1, and an actuator still settles within a
/// control period. At 0.3 random bodies under random actions invert voxels
/// (docs/CALIBRATION.md).
pub const ACTIVE_DAMPING_RATIO: f32 = 0.5;

/// The stiffness table, and why: rigid voxels must keep their area within 3 % under the weight
/// of a whole body (10 kN/m: a 5-voxel stack compresses its bottom row by well under 1 %); soft
/// voxels must yield visibly (150 N/m, about 70 times softer); actuators sit between (500 N/m):
/// stiff enough to reach an unloaded target within a few steps and to carry a body, soft enough
/// that random action switches do not fling corners at many m/s, which made voxels fold.
pub fn material(v: Voxel) -> Material {
    let stiffness = match v {
        Voxel::Rigid => 10_000.0,
        Voxel::Soft => 150.0,
        Voxel::Horizontal | Voxel::Vertical => 500.0,
        Voxel::Empty => 0.0,
    };
    Material {
        stiffness,
        damping_ratio: match v {
            Voxel::Horizontal | Voxel::Vertical => ACTIVE_DAMPING_RATIO,
            _ => DAMPING_RATIO,
        },
    }
}

/// Which of a voxel's springs a spring is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A horizontal edge (top or bottom of its voxels).
    Horizontal,
    /// A vertical edge (left or right).
    Vertical,
    /// A diagonal of one voxel.
    Diagonal,
}

/// One spring of the lattice.
#[derive(Clone, Debug)]
pub struct Spring {
    /// Corner indices (into [`Lattice::points`]).
    pub a: usize,
    /// Second corner.
    pub b: usize,
    /// What kind of spring.
    pub kind: Kind,
    /// Stiffness in N/m: the mean over the voxels that share the spring.
    pub stiffness: f32,
    /// Damping ratio: the mean over the voxels that share the spring.
    pub damping_ratio: f32,
    /// Actuator indices (row-major actuator order) that set this spring's rest length.
    pub actuators: Vec<usize>,
    /// Share of the spring's stiffness each actuator in `actuators` holds; the rest of the
    /// stiffness (passive voxels, or actuators of the other axis) holds rest length L.
    pub weights: Vec<f32>,
}

/// The lattice of one body.
#[derive(Clone, Debug)]
pub struct Lattice {
    /// Grid point `(row, col)` of every corner, in creation order (row-major over grid points).
    pub points: Vec<(usize, usize)>,
    /// Every spring: edges first (each once), then two diagonals per voxel.
    pub springs: Vec<Spring>,
    /// Every filled voxel in row-major order: its cell `(row, col)`, type, and corner indices
    /// (top-left, top-right, bottom-right, bottom-left).
    pub voxels: Vec<((usize, usize), Voxel, [usize; 4])>,
    /// For each of the 25 cells, its index into `voxels`, if filled.
    pub voxel_of_cell: [Option<usize>; GRID * GRID],
    /// Actuator cells in row-major order (as [`Body::actuators`]).
    pub actuators: Vec<(usize, usize)>,
}

impl Lattice {
    /// Builds the lattice of `body`, every corner at one grid point shared (SPEC §2).
    pub fn new(body: &Body) -> Lattice {
        Lattice::with_corners(body, true)
    }

    /// Builds the lattice of `body`; with `merge_diagonal = false`, two voxels that meet only
    /// at a corner (the other two cells at that grid point empty) get a corner mass each
    /// there, the upper voxel's first (see the module doc).
    pub fn with_corners(body: &Body, merge_diagonal: bool) -> Lattice {
        // The corner index of each of the 4 cells around a grid point: top-left, top-right,
        // bottom-left, bottom-right of the point.
        let mut point_index = [[[usize::MAX; 4]; POINTS]; POINTS];
        let mut points = Vec::new();
        // Row-major over grid points, so corner order is a pure function of the body.
        for (r, row) in point_index.iter_mut().enumerate() {
            for (c, slots) in row.iter_mut().enumerate() {
                let (r, c) = (r as isize, c as isize);
                let filled = [(r - 1, c - 1), (r - 1, c), (r, c - 1), (r, c)]
                    .map(|(vr, vc)| body.get_signed(vr, vc).is_filled());
                if !filled.iter().any(|&f| f) {
                    continue;
                }
                let point = (r as usize, c as usize);
                let apart = !merge_diagonal
                    && (filled == [true, false, false, true]
                        || filled == [false, true, true, false]);
                if apart {
                    // Top-left and top-right cells (the upper voxel) get the first mass, the
                    // lower voxel the second.
                    slots[0] = points.len();
                    slots[1] = points.len();
                    points.push(point);
                    slots[2] = points.len();
                    slots[3] = points.len();
                    points.push(point);
                } else {
                    *slots = [points.len(); 4];
                    points.push(point);
                }
            }
        }
        let actuators = body.actuators();
        let actuator_of = |r: usize, c: usize| actuators.iter().position(|&a| a == (r, c));

        let mut voxels = Vec::new();
        let mut voxel_of_cell = [None; GRID * GRID];
        for r in 0..GRID {
            for c in 0..GRID {
                let v = body.get(r, c);
                if v.is_filled() {
                    voxel_of_cell[r * GRID + c] = Some(voxels.len());
                    voxels.push((
                        (r, c),
                        v,
                        // The voxel is the bottom-right cell of its top-left corner's point, and
                        // so on round.
                        [
                            point_index[r][c][3],
                            point_index[r][c + 1][2],
                            point_index[r + 1][c + 1][0],
                            point_index[r + 1][c][1],
                        ],
                    ));
                }
            }
        }

        // Edges keyed by their two grid points; each collects the voxels sharing it.
        struct EdgeAcc {
            a: usize,
            b: usize,
            kind: Kind,
            members: Vec<(Voxel, Option<usize>)>,
        }
        let mut edges: Vec<EdgeAcc> = Vec::new();
        for &((r, c), v, corners) in &voxels {
            let [tl, tr, br, bl] = corners;
            let act = actuator_of(r, c);
            for (a, b, kind) in [
                (tl, tr, Kind::Horizontal),
                (bl, br, Kind::Horizontal),
                (tl, bl, Kind::Vertical),
                (tr, br, Kind::Vertical),
            ] {
                let actuates = match (v, kind) {
                    (Voxel::Horizontal, Kind::Horizontal) | (Voxel::Vertical, Kind::Vertical) => {
                        act
                    }
                    _ => None,
                };
                let e = match edges.iter_mut().position(|e| e.a == a && e.b == b) {
                    Some(i) => &mut edges[i],
                    None => {
                        edges.push(EdgeAcc {
                            a,
                            b,
                            kind,
                            members: Vec::new(),
                        });
                        edges.last_mut().expect("just pushed")
                    }
                };
                e.members.push((v, actuates));
            }
        }
        let mut springs: Vec<Spring> = edges
            .into_iter()
            .map(|e| {
                let n = e.members.len() as f32;
                let k_sum: f32 = e.members.iter().map(|&(v, _)| material(v).stiffness).sum();
                let (actuators, weights) = e
                    .members
                    .iter()
                    .filter_map(|&(v, a)| a.map(|a| (a, material(v).stiffness / k_sum)))
                    .unzip();
                Spring {
                    a: e.a,
                    b: e.b,
                    kind: e.kind,
                    stiffness: k_sum / n,
                    damping_ratio: e
                        .members
                        .iter()
                        .map(|&(v, _)| material(v).damping_ratio)
                        .sum::<f32>()
                        / n,
                    actuators,
                    weights,
                }
            })
            .collect();
        for &((r, c), v, [tl, tr, br, bl]) in &voxels {
            let m = material(v);
            for (a, b) in [(tl, br), (tr, bl)] {
                springs.push(Spring {
                    a,
                    b,
                    kind: Kind::Diagonal,
                    stiffness: m.stiffness,
                    damping_ratio: m.damping_ratio,
                    actuators: actuator_of(r, c).into_iter().collect(),
                    weights: vec![1.0],
                });
            }
        }
        Lattice {
            points,
            springs,
            voxels,
            voxel_of_cell,
            actuators,
        }
    }

    /// Rest length of `spring`, in units of L, under per-actuator actions `u`.
    ///
    /// An edge shared by two voxels is two springs in parallel, one per voxel, each with its
    /// voxel's stiffness and target (an actuator's `u` on the edges it actuates, L otherwise);
    /// their combination has the stiffness-weighted mean target. Two actuators driving the same
    /// edge therefore take the mean target (SPEC), and an actuator sharing an edge with a rigid
    /// voxel barely moves it, as a rigid neighbour would physically resist. A diagonal follows
    /// its own voxel's action as `sqrt(1 + u²)`.
    pub fn rest_length(spring: &Spring, u: &[f32]) -> f32 {
        match spring.kind {
            Kind::Diagonal => {
                let u = spring.actuators.first().map_or(1.0, |&i| u[i]);
                (1.0 + u * u).sqrt()
            }
            _ => {
                1.0 + spring
                    .actuators
                    .iter()
                    .zip(&spring.weights)
                    .map(|(&i, &w)| w * (u[i] - 1.0))
                    .sum::<f32>()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_corners_and_edges_are_counted_once() {
        // A full 5x5 body: 36 grid points, 60 edges, 50 diagonals.
        let body = Body::parse("11111/11111/11311/11111/11111").unwrap();
        let l = Lattice::new(&body);
        assert_eq!(l.points.len(), 36);
        let edges = l
            .springs
            .iter()
            .filter(|s| s.kind != Kind::Diagonal)
            .count();
        assert_eq!(edges, 60);
        assert_eq!(l.springs.len(), 110);
        assert_eq!(l.voxels.len(), 25);
    }

    #[test]
    fn diagonal_only_corners_split_when_asked_and_nowhere_else() {
        // A ring: (2, 1) and (3, 2) meet only at grid point (3, 2), where (2, 2) and (3, 1)
        // are empty; every other point has an orthogonal pair or one voxel.
        let body = Body::parse("00000/01110/03010/00110/00000").unwrap();
        let merged = Lattice::new(&body);
        let split = Lattice::with_corners(&body, false);
        assert_eq!((merged.points.len(), split.points.len()), (15, 16));
        let at = |l: &Lattice, p| l.points.iter().filter(|&&q| q == p).count();
        assert_eq!((at(&merged, (3, 2)), at(&split, (3, 2))), (1, 2));
        assert!(
            split
                .points
                .iter()
                .all(|&p| p == (3, 2) || at(&split, p) == 1)
        );
        let corner = |l: &Lattice, cell: (usize, usize), k: usize| {
            l.voxels.iter().find(|v| v.0 == cell).unwrap().2[k]
        };
        // Merged: (2, 1)'s bottom-right is (3, 2)'s top-left. Split: two masses, the upper
        // voxel's first, at the same grid point.
        assert_eq!(corner(&merged, (2, 1), 2), corner(&merged, (3, 2), 0));
        let (upper, lower) = (corner(&split, (2, 1), 2), corner(&split, (3, 2), 0));
        assert_eq!(lower, upper + 1);
        assert_eq!(split.points[upper], split.points[lower]);
        // The same springs, each voxel's corners a point apart, and no spring joins the two.
        assert_eq!(split.springs.len(), merged.springs.len());
        assert!(
            !split
                .springs
                .iter()
                .any(|s| (s.a, s.b) == (upper, lower) || (s.a, s.b) == (lower, upper))
        );
        for (_, _, c) in &split.voxels {
            let p = c.map(|i| split.points[i]);
            assert_eq!((p[1].1 - p[0].1, p[3].0 - p[0].0), (1, 1), "{p:?}");
        }
        // The other diagonal pair (top-right and bottom-left of point (3, 2)) splits too.
        let other = Body::parse("00000/00000/00310/01010/01110").unwrap();
        let l = Lattice::with_corners(&other, false);
        assert_eq!(l.points.len(), Lattice::new(&other).points.len() + 1);
        assert_eq!(at(&l, (3, 2)), 2);
        // A body without such a point is the same lattice either way.
        let full = Body::parse("11111/11111/11311/11111/11111").unwrap();
        assert_eq!(
            Lattice::with_corners(&full, false).points,
            Lattice::new(&full).points
        );
    }

    #[test]
    fn actuated_edges_take_the_mean_of_their_actuators() {
        // Two horizontal actuators side by side share a vertical edge (not actuated) and have
        // their own horizontal edges; one stacked on top shares a horizontal edge.
        let body = Body::parse("00300/00300/01110/00000/00000").unwrap();
        let l = Lattice::new(&body);
        let u = [1.5, 0.7];
        let shared = l
            .springs
            .iter()
            .find(|s| s.kind == Kind::Horizontal && s.actuators.len() == 2)
            .expect("the edge between the two actuators");
        assert!((Lattice::rest_length(shared, &u) - 1.1).abs() < 1e-6);
        let top = l
            .springs
            .iter()
            .find(|s| s.kind == Kind::Horizontal && s.actuators == [0])
            .unwrap();
        assert!((Lattice::rest_length(top, &u) - 1.5).abs() < 1e-6);
        let lower_bottom = l
            .springs
            .iter()
            .find(|s| s.kind == Kind::Horizontal && s.actuators == [1])
            .unwrap();
        // The lower actuator's bottom edge is shared with a passive rigid voxel: the
        // stiffness-weighted mean of 0.7 (actuator) and 1 (rigid).
        let (ka, kr) = (
            material(Voxel::Horizontal).stiffness,
            material(Voxel::Rigid).stiffness,
        );
        let expected = (ka * 0.7 + kr * 1.0) / (ka + kr);
        assert!((Lattice::rest_length(lower_bottom, &u) - expected).abs() < 1e-6);
        let diag = l
            .springs
            .iter()
            .find(|s| s.kind == Kind::Diagonal && s.actuators == [0])
            .unwrap();
        assert!((Lattice::rest_length(diag, &u) - (1.0f32 + 2.25).sqrt()).abs() < 1e-6);
    }
}
