//! The body's mass-spring topology, independent of the physics engine: which grid points carry
//! a corner mass, which springs join them, how stiff each spring is and which actuators set its
//! rest length.
//!
//! Grid points are indexed `(row, col)` with `row, col ∈ 0..=5`, row 0 at the top (the body grid's
//! convention). Every voxel corner at the same grid point is one shared corner, and an edge shared
//! by two voxels is one spring, so the lattice is built from sets keyed by grid point.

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

/// Damping ratio of every spring: critical, so an actuator reaches its target without
/// overshoot and the random action switches of early evolution do not pump energy in.
pub const DAMPING_RATIO: f32 = 1.0;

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
        damping_ratio: DAMPING_RATIO,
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
    /// Builds the lattice of `body`.
    pub fn new(body: &Body) -> Lattice {
        let mut point_index = [[usize::MAX; POINTS]; POINTS];
        let mut points = Vec::new();
        // Row-major over grid points, so corner order is a pure function of the body.
        for (r, row) in point_index.iter_mut().enumerate() {
            for (c, slot) in row.iter_mut().enumerate() {
                let touches = [
                    (r as isize - 1, c as isize - 1),
                    (r as isize - 1, c as isize),
                ]
                .into_iter()
                .chain([(r as isize, c as isize - 1), (r as isize, c as isize)])
                .any(|(vr, vc)| body.get_signed(vr, vc).is_filled());
                if touches {
                    *slot = points.len();
                    points.push((r, c));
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
                        [
                            point_index[r][c],
                            point_index[r][c + 1],
                            point_index[r + 1][c + 1],
                            point_index[r + 1][c],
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
