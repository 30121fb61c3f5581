//! What a robot senses (SPEC §3): the inputs of every actuator, read from the world after a
//! step, and the options of the scenario's `[sensing]` section that change them.
//!
//! The options and their defaults live here, beside the readings they change, so the world
//! needs nothing from the episode above it: `episode::Sensing` (the scenario section, in f64
//! as TOML reads it) turns into [`SenseOptions`] and takes its touch default from
//! [`TOUCH_TOLERANCE`], the one place that value is written.

use super::{BALL_RADIUS, CLOCK_PERIOD, VOXEL, World, quad_area};
use serde::{Deserialize, Serialize};

/// A corner touches the terrain (input 27) when its ball is at most this far from the surface
/// (metres): the default of the scenario field `sensing.touch_tolerance`. Written in the
/// field's type; `as f32` it is exactly `0.002f32`.
pub const TOUCH_TOLERANCE: f64 = 0.002;

/// How the area inputs (0-8) measure a voxel. The paper does not say; SPEC's "area" is the
/// polygon's, the authors' code multiplies two edge lengths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AreaMode {
    /// The quad's shoelace area / L² (lamarck's default).
    #[default]
    Shoelace,
    /// |TL−TR|·|TL−BL| / L², top edge times left edge (authors' `robot/sensors.py:
    /// rectangle_size`): the same for rectangles, larger under shear.
    Edges,
}

/// What [`World::sense`] needs besides the world: the direction-sensor value (none without
/// the sensor), the velocity scale, the touch tolerance and the area measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SenseOptions {
    /// The direction-sensor input, if the robot has the sensor.
    pub direction: Option<f32>,
    /// Velocity inputs are `tanh(v̄ / velocity_scale)`, v̄ in m/s.
    pub velocity_scale: f32,
    /// Touch (input 27): a corner's ball is at most this many metres from the terrain.
    pub touch_tolerance: f32,
    /// How the area inputs (0-8) measure a voxel.
    pub area_mode: AreaMode,
}

impl World {
    /// Writes every actuator's input vector (SPEC §3), `actuator_count × inputs` row-major.
    /// `opts.direction` is `Some(value)` in sensing scenarios (then inputs = 31), else `None`
    /// (30).
    pub fn sense(&self, opts: SenseOptions, out: &mut [f32]) {
        let direction = opts.direction;
        // The sum of 4 corner velocities over 4·scale is tanh(mean / scale); 4·1.0 is exactly
        // the historical constant 4.0, so the default stays bit-identical.
        let vdiv = 4.0 * opts.velocity_scale;
        let inputs = if direction.is_some() {
            crate::brain::INPUTS_WITH_SENSOR
        } else {
            crate::brain::INPUTS
        };
        let theta =
            2.0 * std::f32::consts::PI * (self.step % CLOCK_PERIOD) as f32 / CLOCK_PERIOD as f32;
        let vel: Vec<[f32; 2]> = self
            .corners
            .iter()
            .map(|&h| {
                let v = self.physics.bodies[h].linvel();
                [v.x, v.y]
            })
            .collect();
        for (&(r, c), o) in self
            .lattice
            .actuators
            .iter()
            .zip(out.chunks_exact_mut(inputs))
        {
            let mut k = 0;
            for dr in -1isize..=1 {
                for dc in -1isize..=1 {
                    let (nr, nc) = (r as isize + dr, c as isize + dc);
                    let voxel = self.voxel_at(nr, nc);
                    match voxel {
                        Some(vi) => {
                            let corners = self.lattice.voxels[vi].2;
                            let quad = corners.map(|i| self.pos[i]);
                            let area = match opts.area_mode {
                                AreaMode::Shoelace => quad_area(&quad),
                                AreaMode::Edges => edge_area(&quad),
                            };
                            o[k] = area / (VOXEL * VOXEL);
                            let (mut vx, mut vy) = (0.0, 0.0);
                            for &i in &corners {
                                vx += vel[i][0];
                                vy += vel[i][1];
                            }
                            o[9 + 2 * k] = (vx / vdiv).tanh();
                            o[10 + 2 * k] = (vy / vdiv).tanh();
                        }
                        None => {
                            o[k] = 0.0;
                            o[9 + 2 * k] = 0.0;
                            o[10 + 2 * k] = 0.0;
                        }
                    }
                    k += 1;
                }
            }
            let vi = self
                .voxel_at(r as isize, c as isize)
                .expect("actuator voxel");
            o[27] = if self.voxel_touching(vi, opts.touch_tolerance) {
                1.0
            } else {
                0.0
            };
            let mut i = 28;
            if let Some(d) = direction {
                o[i] = d;
                i += 1;
            }
            o[i] = theta.sin();
            o[i + 1] = theta.cos();
        }
    }

    /// Whether the voxel at `(row, col)` touches the terrain (input 27) at the default
    /// [`TOUCH_TOLERANCE`], `None` if empty.
    pub fn voxel_touches(&self, row: usize, col: usize) -> Option<bool> {
        let vi = self.voxel_at(row as isize, col as isize)?;
        Some(self.voxel_touching(vi, TOUCH_TOLERANCE as f32))
    }

    fn corner_touching(&self, i: usize, tolerance: f32) -> bool {
        let [x, y] = self.pos[i];
        self.ground.signed_distance(x, y) <= BALL_RADIUS + tolerance
    }

    fn voxel_touching(&self, vi: usize, tolerance: f32) -> bool {
        self.lattice.voxels[vi]
            .2
            .iter()
            .any(|&i| self.corner_touching(i, tolerance))
    }
}

/// Top edge times left edge of a quad given as top-left, top-right, bottom-right, bottom-left:
/// the authors' "rectangle size" (`robot/sensors.py: rectangle_size`). It equals the area of a
/// rectangle, exceeds it under shear and never goes negative, even for an inverted voxel.
pub fn edge_area(p: &[[f32; 2]; 4]) -> f32 {
    let len = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    len(p[0], p[1]) * len(p[0], p[3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::Body;
    use crate::terrain::Terrain;
    use crate::world::{Setup, WorldParams};

    /// Input 27 of every actuator under `tolerance`.
    fn touch_inputs(w: &World, tolerance: f32) -> Vec<f32> {
        let n = w.actuator_count();
        let mut o = vec![0.0f32; n * crate::brain::INPUTS];
        let opts = SenseOptions {
            direction: None,
            velocity_scale: 1.0,
            touch_tolerance: tolerance,
            area_mode: AreaMode::Shoelace,
        };
        w.sense(opts, &mut o);
        o.chunks_exact(crate::brain::INPUTS)
            .map(|a| a[27])
            .collect()
    }

    #[test]
    fn edge_area_agrees_with_the_shoelace_on_rectangles_only() {
        // A 0.1 × 0.05 rectangle, tilted by 30°: both give 0.005.
        let (c, s) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
        let rot = |x: f32, y: f32| [x * c - y * s + 0.3, x * s + y * c + 0.2];
        let rect = [rot(0.0, 0.05), rot(0.1, 0.05), rot(0.1, 0.0), rot(0.0, 0.0)];
        assert!(
            (quad_area(&rect) - 0.005).abs() < 1e-7,
            "{}",
            quad_area(&rect)
        );
        assert!(
            (edge_area(&rect) - 0.005).abs() < 1e-7,
            "{}",
            edge_area(&rect)
        );
        // Sheared: the top edge moved 0.02 right. Shoelace keeps base × height = 0.01; the
        // authors' product uses the slanted left edge, 0.1 × √(0.02² + 0.1²).
        let sheared = [[0.02, 0.1], [0.12, 0.1], [0.1, 0.0], [0.0, 0.0]];
        assert!((quad_area(&sheared) - 0.01).abs() < 1e-7);
        let slanted = 0.1 * (0.02f32 * 0.02 + 0.1 * 0.1).sqrt();
        assert!((edge_area(&sheared) - slanted).abs() < 1e-7);
        assert!(edge_area(&sheared) > quad_area(&sheared) * 1.015);
        // An inverted voxel: negative shoelace area, positive edge product.
        let inverted = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]];
        assert!(quad_area(&inverted) < 0.0 && edge_area(&inverted) > 0.0);
    }

    #[test]
    fn touch_tolerance_is_the_gap_allowed_beyond_the_ball_surface() {
        // One actuator in the bottom row, another one row up (never touching).
        let body = Body::parse("00000/00000/00300/01110/11311").unwrap();
        let lifted = |lift| {
            World::with_setup(
                &body,
                &Terrain::Flat,
                &WorldParams::default(),
                &Setup {
                    lift,
                    ..Setup::default()
                },
            )
        };
        // Before any step the bottom balls sit exactly `lift` above the surface.
        let w = lifted(0.001);
        assert_eq!(touch_inputs(&w, TOUCH_TOLERANCE as f32), vec![0.0, 1.0]);
        assert_eq!(touch_inputs(&w, 0.0005), vec![0.0, 0.0]);
        assert_eq!(touch_inputs(&w, 0.0011), vec![0.0, 1.0]);
        let w = lifted(0.0);
        assert_eq!(touch_inputs(&w, 0.0), vec![0.0, 1.0]);
        // The scenario field's f64 default is exactly the f32 literal the world compared
        // with before it had one default, so a default run senses bit for bit as before.
        assert_eq!(TOUCH_TOLERANCE as f32, 0.002f32);
        // Resting contact sinks a little into the ground, so the authors' 0.5 mm still reads
        // touch for a body at rest (their test also counts resting EvoGym corners, which
        // penalty contacts push slightly inside the ground).
        let mut w = lifted(0.0);
        for _ in 0..100 {
            w.step();
        }
        assert_eq!(touch_inputs(&w, 0.0005), vec![0.0, 1.0]);
        let gap = w
            .corner_clearances()
            .iter()
            .fold(f32::INFINITY, |a, &b| a.min(b))
            - BALL_RADIUS;
        assert!(gap <= 0.0005, "lowest ball surface {gap} m from the ground");
    }
}
