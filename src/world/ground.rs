//! The terrain as geometry: column heights in metres, the fixed cuboids rapier collides with,
//! and an exact point-to-terrain distance used for touch sensing and stability checks.
//!
//! The profile is extended by [`MARGIN`] columns of its edge height on both sides, matching
//! [`Terrain::height_at`], which clamps outside the profile: a robot that walks off an end keeps
//! walking on flat ground instead of falling off the world.

use crate::terrain::Terrain;

/// Columns of edge height added on each side of the profile.
pub const MARGIN: usize = 50;
/// How far below the lowest surface the terrain cuboids reach, in metres.
pub const DEPTH: f32 = 1.0;

/// Column heights of a terrain in metres.
#[derive(Clone, Debug)]
pub struct Ground {
    /// x of the left edge of column 0, metres.
    x0: f32,
    /// Width of one column, metres.
    width: f32,
    /// Height of every column, metres (margins included).
    heights: Vec<f32>,
}

impl Ground {
    /// The ground of `terrain` with columns `width` metres wide.
    pub fn new(terrain: &Terrain, width: f32) -> Ground {
        let (h, x0) = terrain.columns();
        let first = *h.first().unwrap_or(&0);
        let last = *h.last().unwrap_or(&0);
        let heights = std::iter::repeat_n(first, MARGIN)
            .chain(h.iter().copied())
            .chain(std::iter::repeat_n(last, MARGIN))
            .map(|v| v as f32 * width)
            .collect();
        Ground {
            x0: (x0 - MARGIN as i32) as f32 * width,
            width,
            heights,
        }
    }

    /// Runs of equal height as `(x_left, x_right, height)`, one cuboid each: few colliders, and
    /// no internal seams on flat stretches for a ball to catch on.
    pub fn runs(&self) -> Vec<(f32, f32, f32)> {
        let mut out = Vec::new();
        let mut start = 0;
        for i in 1..=self.heights.len() {
            if i == self.heights.len() || self.heights[i] != self.heights[start] {
                out.push((
                    self.x0 + start as f32 * self.width,
                    self.x0 + i as f32 * self.width,
                    self.heights[start],
                ));
                start = i;
            }
        }
        out
    }

    /// Lowest surface height, metres.
    pub fn min_height(&self) -> f32 {
        self.heights.iter().copied().fold(f32::INFINITY, f32::min)
    }

    fn column(&self, x: f32) -> isize {
        ((x - self.x0) / self.width).floor() as isize
    }

    fn height_of(&self, i: isize) -> f32 {
        let i = i.clamp(0, self.heights.len() as isize - 1) as usize;
        self.heights[i]
    }

    /// Surface height under x (metres), clamped beyond the ends.
    pub fn height_at(&self, x: f32) -> f32 {
        self.height_of(self.column(x))
    }

    /// Signed distance from point `(x, y)` to the terrain surface: positive outside, negative
    /// inside. Exact for points within one column width of the surface, which is all a corner
    /// ball (radius far below a column width) ever needs.
    pub fn signed_distance(&self, x: f32, y: f32) -> f32 {
        let i = self.column(x);
        let h = self.height_of(i);
        if y < h {
            // Inside column i: nearest exit is its top or a side above a lower neighbour.
            let mut d = h - y;
            let left = self.x0 + i as f32 * self.width;
            if self.height_of(i - 1) <= y {
                d = d.min(x - left);
            }
            if self.height_of(i + 1) <= y {
                d = d.min(left + self.width - x);
            }
            return -d;
        }
        // Outside: the nearest of columns i-1, i, i+1 (each a half-infinite box below its top).
        let mut d2 = (y - h) * (y - h);
        for j in [i - 1, i + 1] {
            let hj = self.height_of(j);
            let left = self.x0 + j as f32 * self.width;
            let dx = if x < left {
                left - x
            } else if x > left + self.width {
                x - left - self.width
            } else {
                0.0
            };
            let dy = (y - hj).max(0.0);
            d2 = d2.min(dx * dx + dy * dy);
        }
        d2.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::RuggedProfile;

    #[test]
    fn distance_handles_tops_risers_and_corners() {
        let mut steps = vec![0i8; 100];
        steps[10] = 1; // column 10 is one voxel higher (height 2) than column 9 (height 1)
        let g = Ground::new(
            &Terrain::Rugged(RuggedProfile::from_steps(steps).unwrap()),
            0.1,
        );
        // Above column 5 (height 0.1 m).
        assert!((g.signed_distance(0.55, 0.13) - 0.03).abs() < 1e-6);
        // Inside column 5, near its top.
        assert!((g.signed_distance(0.55, 0.09) + 0.01).abs() < 1e-6);
        // Left of the riser at x = 1.0 (column 10 rises to 0.2 m), at y = 0.15.
        assert!((g.signed_distance(0.98, 0.15) - 0.02).abs() < 1e-6);
        // Diagonally off the riser's top corner (1.0, 0.2).
        assert!((g.signed_distance(0.97, 0.24) - 0.05).abs() < 1e-6);
        // Inside column 10 just right of the riser, above column 9's top: exit sideways.
        assert!((g.signed_distance(1.005, 0.15) + 0.005).abs() < 1e-6);
        // Margins continue the edge heights.
        assert_eq!(g.height_at(-3.0), 0.1);
        assert_eq!(g.height_at(50.0), g.height_at(9.95));
    }

    #[test]
    fn flat_ground_is_one_run() {
        let g = Ground::new(&Terrain::Flat, 0.1);
        let runs = g.runs();
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].2, 0.0);
        assert!(runs[0].0 < -6.0 && runs[0].1 > 6.0);
    }
}
