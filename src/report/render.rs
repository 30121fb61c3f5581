//! Drawing a simulated episode: the robot's voxels as the world deformed them
//! ([`World::voxel_quads`]), the terrain, the goal direction and the time, headless.
//!
//! - **GIF** ([`write_gif`]): frames drawn with plotters into an RGB buffer, mapped to one
//!   fixed global palette (the scene's colours, a 6×6×6 colour cube and a grey ramp; nearest
//!   colour), so frames need no per-frame quantiser and the file is deterministic. Each frame
//!   is shown for the simulated time it covers (frame interval × 10 ms), looping forever.
//! - **PNG frames** ([`write_png_frames`]): the same frames, `frame_0000.png`, … .
//! - **SVG** ([`write_svg`]): one animated SVG (SMIL): each voxel is a polygon whose `points`
//!   step through the frames (`calcMode="discrete"`, so it is exactly the simulated shapes),
//!   the camera is an animated translation of the world group, and the time label is one text
//!   per frame shown in its slot. Browsers without SMIL show frame 0.
//!
//! The camera follows the robot: x is the robot's mean corner x in every frame; y is a
//! centred moving average (1 s) of its mean corner y, so bouncing does not shake the picture.
//! Alternate terrain columns are shaded differently and a grey line marks the start, so
//! motion shows even on flat ground.
//!
//! Palette (colour-blind safe, after ColorBrewer *Paired*): rigid dark grey, soft light blue,
//! horizontal actuator orange, vertical actuator purple; a key is drawn in every frame.

use super::{FONT_FAMILY, ReportError, register_font};
use crate::body::Voxel;
use crate::episode::Goal;
use crate::terrain::Terrain;
use crate::world::{DT, VOXEL, World};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One captured moment of an episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Simulation step index (0 = as built).
    pub step: usize,
    /// Every voxel's type and corners (metres; top-left, top-right, bottom-right, bottom-left).
    pub quads: Vec<(Voxel, [[f32; 2]; 4])>,
    /// Mean corner position (metres).
    pub mean: (f64, f64),
}

impl Frame {
    /// Captures the world as it is now.
    pub fn capture(world: &World) -> Frame {
        Frame {
            step: world.step_index(),
            quads: world.voxel_quads(),
            mean: (world.mean_x(), world.mean_y()),
        }
    }
}

/// Captures frames at steps 0, `every`, 2·`every`, … and at the last step `steps`: call
/// [`Recorder::observe`] from the episode observer.
#[derive(Clone, Debug)]
pub struct Recorder {
    every: usize,
    steps: usize,
    /// The frames so far.
    pub frames: Vec<Frame>,
}

impl Recorder {
    /// A recorder for an episode of `steps` steps, one frame every `every` steps (≥ 1).
    pub fn new(every: usize, steps: usize) -> Recorder {
        Recorder {
            every: every.max(1),
            steps,
            frames: Vec::new(),
        }
    }

    /// Looks at the world after building or after a step.
    pub fn observe(&mut self, world: &World) {
        let s = world.step_index();
        if s.is_multiple_of(self.every) || s == self.steps {
            self.frames.push(Frame::capture(world));
        }
    }
}

/// Everything drawn around the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// First line of text, e.g. the condition, robot and trial.
    pub title: String,
    /// The ground.
    pub terrain: Terrain,
    /// Goal direction (the arrow, and the sign of the distance shown).
    pub goal: Goal,
    /// Steps in the episode.
    pub steps: usize,
    /// The frames, in order (at least one).
    pub frames: Vec<Frame>,
    /// Image size in pixels.
    pub size: (u32, u32),
}

/// Visible width of the world, metres.
const VIEW_WIDTH: f64 = 2.4;
/// Where the robot's (smoothed) mean height sits, as a fraction of the image height from the top.
const ROBOT_ROW: f64 = 0.62;

const SKY: RGBColor = RGBColor(236, 243, 250);
const GROUND_A: RGBColor = RGBColor(150, 118, 86);
const GROUND_B: RGBColor = RGBColor(170, 138, 104);
const GROUND_EDGE: RGBColor = RGBColor(95, 72, 50);
const OUTLINE: RGBColor = RGBColor(30, 30, 30);
const START_LINE: RGBColor = RGBColor(120, 120, 120);
const ARROW: RGBColor = RGBColor(200, 30, 30);

/// The fill colour of a voxel type.
pub fn voxel_colour(v: Voxel) -> RGBColor {
    match v {
        Voxel::Rigid => RGBColor(64, 64, 64),
        Voxel::Soft => RGBColor(166, 206, 227),
        Voxel::Horizontal => RGBColor(255, 127, 0),
        Voxel::Vertical => RGBColor(106, 61, 154),
        Voxel::Empty => SKY,
    }
}

/// The key's name of a voxel type.
pub fn voxel_name(v: Voxel) -> &'static str {
    match v {
        Voxel::Rigid => "rigid",
        Voxel::Soft => "soft",
        Voxel::Horizontal => "horizontal actuator",
        Voxel::Vertical => "vertical actuator",
        Voxel::Empty => "empty",
    }
}

/// Camera of one frame: world point at the image centre column and the robot row.
struct Camera {
    x: f64,
    y: f64,
    scale: f64,
    w: f64,
    h: f64,
}

impl Camera {
    fn px(&self, x: f64, y: f64) -> (i32, i32) {
        (
            (self.w / 2.0 + (x - self.x) * self.scale).round() as i32,
            (self.h * ROBOT_ROW - (y - self.y) * self.scale).round() as i32,
        )
    }
}

impl Scene {
    /// The camera's y per frame: a centred moving average of the robot's mean y over ±0.5 s.
    fn camera_ys(&self) -> Vec<f64> {
        let n = self.frames.len();
        let dt = if n > 1 {
            (self.frames[1].step - self.frames[0].step).max(1) as f64 * DT as f64
        } else {
            1.0
        };
        let half = (0.5 / dt).round() as usize;
        (0..n)
            .map(|i| {
                let lo = i.saturating_sub(half);
                let hi = (i + half).min(n - 1);
                self.frames[lo..=hi].iter().map(|f| f.mean.1).sum::<f64>() / (hi - lo + 1) as f64
            })
            .collect()
    }

    fn camera(&self, i: usize, ys: &[f64]) -> Camera {
        let (w, h) = (self.size.0 as f64, self.size.1 as f64);
        Camera {
            x: self.frames[i].mean.0,
            y: ys[i],
            scale: w / VIEW_WIDTH,
            w,
            h,
        }
    }

    /// Distance travelled towards the goal at frame `i`, voxel lengths (the fitness so far).
    pub fn progress(&self, i: usize) -> f64 {
        // `+ 0.0` turns the −0 of frame 0 towards −x into 0.
        (self.frames[i].mean.0 - self.frames[0].mean.0) / VOXEL as f64 * self.goal.sign() + 0.0
    }

    fn time_label(&self, i: usize) -> String {
        let f = &self.frames[i];
        format!(
            "t = {:.2} s (step {}/{})   distance towards goal: {:+.2} voxels",
            f.step as f64 * DT as f64,
            f.step,
            self.steps,
            self.progress(i)
        )
    }
}

fn e2s<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Draws frame `i` of `scene` on `root`.
fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &Scene,
    i: usize,
    ys: &[f64],
) -> Result<(), String> {
    let cam = scene.camera(i, ys);
    root.fill(&SKY).map_err(e2s)?;
    // Terrain columns in view.
    let l = VOXEL as f64;
    let left = ((cam.x - VIEW_WIDTH) / l).floor() as i64;
    let right = ((cam.x + VIEW_WIDTH) / l).ceil() as i64;
    let bottom = cam.y - 2.0 * cam.h / cam.scale;
    for c in left..right {
        let top = scene.terrain.height_at(c as f64 + 0.5) * l;
        let shade = if c.rem_euclid(2) == 0 {
            GROUND_A
        } else {
            GROUND_B
        };
        let a = cam.px(c as f64 * l, top);
        let b = cam.px((c + 1) as f64 * l, bottom);
        root.draw(&Rectangle::new([a, b], shade.filled()))
            .map_err(e2s)?;
        root.draw(&PathElement::new(
            vec![a, (b.0, a.1)],
            GROUND_EDGE.stroke_width(2),
        ))
        .map_err(e2s)?;
    }
    // Risers between columns of different heights.
    for c in left..right {
        let h0 = scene.terrain.height_at(c as f64 - 0.5) * l;
        let h1 = scene.terrain.height_at(c as f64 + 0.5) * l;
        if h0 != h1 {
            let x = c as f64 * l;
            root.draw(&PathElement::new(
                vec![cam.px(x, h0), cam.px(x, h1)],
                GROUND_EDGE.stroke_width(2),
            ))
            .map_err(e2s)?;
        }
    }
    // Start line.
    let x0 = scene.frames[0].mean.0;
    let g0 = scene.terrain.height_at(x0 / l) * l;
    root.draw(&PathElement::new(
        vec![cam.px(x0, g0), cam.px(x0, g0 + 0.7)],
        START_LINE.stroke_width(1),
    ))
    .map_err(e2s)?;
    // The robot.
    for (v, q) in &scene.frames[i].quads {
        let pts: Vec<(i32, i32)> = q.iter().map(|p| cam.px(p[0] as f64, p[1] as f64)).collect();
        root.draw(&Polygon::new(pts.clone(), voxel_colour(*v).filled()))
            .map_err(e2s)?;
        let mut ring = pts;
        ring.push(ring[0]);
        root.draw(&PathElement::new(ring, OUTLINE.stroke_width(1)))
            .map_err(e2s)?;
    }
    // Text, goal arrow and key.
    let font = (FONT_FAMILY, 15).into_font().color(&BLACK);
    root.draw(&Text::new(scene.title.clone(), (10, 8), font.clone()))
        .map_err(e2s)?;
    root.draw(&Text::new(scene.time_label(i), (10, 30), font.clone()))
        .map_err(e2s)?;
    let (w, _) = (cam.w as i32, cam.h as i32);
    let (ax, ay) = (w - 120, 62);
    let (tip, tail) = match scene.goal {
        Goal::Right => (ax + 50, ax - 10),
        Goal::Left => (ax - 10, ax + 50),
    };
    root.draw(&PathElement::new(
        vec![(tail, ay), (tip, ay)],
        ARROW.stroke_width(4),
    ))
    .map_err(e2s)?;
    let back = if tip > tail { tip - 12 } else { tip + 12 };
    root.draw(&Polygon::new(
        vec![(tip, ay), (back, ay - 8), (back, ay + 8)],
        ARROW.filled(),
    ))
    .map_err(e2s)?;
    root.draw(&Text::new(
        match scene.goal {
            Goal::Right => "goal: +x",
            Goal::Left => "goal: -x",
        },
        (ax - 6, ay + 12),
        font.clone(),
    ))
    .map_err(e2s)?;
    let mut kx = 10;
    for v in Voxel::FILLED {
        root.draw(&Rectangle::new(
            [(kx, 54), (kx + 14, 68)],
            voxel_colour(v).filled(),
        ))
        .map_err(e2s)?;
        root.draw(&Rectangle::new([(kx, 54), (kx + 14, 68)], OUTLINE))
            .map_err(e2s)?;
        root.draw(&Text::new(voxel_name(v), (kx + 19, 53), font.clone()))
            .map_err(e2s)?;
        let (tw, _) = root.estimate_text_size(voxel_name(v), &font).map_err(e2s)?;
        kx += 19 + tw as i32 + 18;
    }
    Ok(())
}

/// The GIF's global palette: the scene's colours, then a 6×6×6 cube, then greys (≤ 256).
fn palette() -> Vec<[u8; 3]> {
    let mut p: Vec<[u8; 3]> = vec![
        [255, 255, 255],
        [0, 0, 0],
        [SKY.0, SKY.1, SKY.2],
        [GROUND_A.0, GROUND_A.1, GROUND_A.2],
        [GROUND_B.0, GROUND_B.1, GROUND_B.2],
        [GROUND_EDGE.0, GROUND_EDGE.1, GROUND_EDGE.2],
        [OUTLINE.0, OUTLINE.1, OUTLINE.2],
        [START_LINE.0, START_LINE.1, START_LINE.2],
        [ARROW.0, ARROW.1, ARROW.2],
    ];
    for v in Voxel::FILLED {
        let c = voxel_colour(v);
        p.push([c.0, c.1, c.2]);
    }
    for r in 0..6u8 {
        for g in 0..6u8 {
            for b in 0..6u8 {
                p.push([r * 51, g * 51, b * 51]);
            }
        }
    }
    let mut k = 0u8;
    while p.len() < 256 {
        let v = 8 + k.saturating_mul(8);
        p.push([v, v, v]);
        k += 1;
    }
    p
}

/// Maps RGB pixels to indices of `palette` (nearest colour, cached per distinct colour).
fn index_pixels(rgb: &[u8], palette: &[[u8; 3]], cache: &mut HashMap<[u8; 3], u8>) -> Vec<u8> {
    rgb.chunks_exact(3)
        .map(|c| {
            let key = [c[0], c[1], c[2]];
            *cache.entry(key).or_insert_with(|| {
                let d = |p: &[u8; 3]| -> i32 {
                    (0..3).map(|k| (p[k] as i32 - key[k] as i32).pow(2)).sum()
                };
                palette
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, p)| d(p))
                    .map(|(i, _)| i as u8)
                    .expect("the palette is not empty")
            })
        })
        .collect()
}

/// Writes the scene as a looping GIF.
pub fn write_gif(scene: &Scene, path: &Path) -> Result<(), ReportError> {
    register_font()?;
    let draw_err = |message: String| ReportError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let (w, h) = scene.size;
    let pal = palette();
    let flat: Vec<u8> = pal.iter().flatten().copied().collect();
    let file = std::fs::File::create(path).map_err(ReportError::io(path))?;
    let mut enc = gif::Encoder::new(std::io::BufWriter::new(file), w as u16, h as u16, &flat)
        .map_err(|e| draw_err(e.to_string()))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| draw_err(e.to_string()))?;
    let ys = scene.camera_ys();
    let mut cache = HashMap::new();
    let mut buf = vec![0u8; (w * h * 3) as usize];
    for i in 0..scene.frames.len() {
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            draw_frame(&root, scene, i, &ys).map_err(draw_err)?;
            root.present().map_err(|e| draw_err(e2s(e)))?;
        }
        let mut frame = gif::Frame::from_indexed_pixels(
            w as u16,
            h as u16,
            index_pixels(&buf, &pal, &mut cache),
            None,
        );
        frame.delay = frame_delay_cs(scene, i);
        enc.write_frame(&frame)
            .map_err(|e| draw_err(e.to_string()))?;
    }
    Ok(())
}

/// How long frame `i` is shown, in 1/100 s: the simulated time until the next frame.
fn frame_delay_cs(scene: &Scene, i: usize) -> u16 {
    let steps = match (scene.frames.get(i), scene.frames.get(i + 1)) {
        (Some(a), Some(b)) => b.step - a.step,
        _ if i > 0 => scene.frames[i].step - scene.frames[i - 1].step,
        _ => 1,
    };
    ((steps as f64 * DT as f64 * 100.0).round() as u16).max(1)
}

/// Writes every frame as `dir/frame_NNNN.png`; returns the paths.
pub fn write_png_frames(scene: &Scene, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    register_font()?;
    super::ensure_dir(dir)?;
    let ys = scene.camera_ys();
    let mut out = Vec::with_capacity(scene.frames.len());
    for i in 0..scene.frames.len() {
        let path = dir.join(format!("frame_{i:04}.png"));
        let draw_err = |message: String| ReportError::Draw {
            path: path.clone(),
            message,
        };
        {
            let root = BitMapBackend::new(&path, scene.size).into_drawing_area();
            draw_frame(&root, scene, i, &ys).map_err(draw_err)?;
            root.present().map_err(|e| draw_err(e2s(e)))?;
        }
        out.push(path);
    }
    Ok(out)
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Writes the scene as one animated SVG (SMIL, discrete frames; see the module doc).
pub fn write_svg(scene: &Scene, path: &Path) -> Result<(), ReportError> {
    std::fs::write(path, svg_text(scene)).map_err(ReportError::io(path))
}

/// The scene as one animated SVG document (what [`write_svg`] writes): `lamarck serve` puts
/// it inline in the robot page, so the page and the file are the same animation.
pub fn svg_text(scene: &Scene) -> String {
    let (w, h) = (scene.size.0 as f64, scene.size.1 as f64);
    let ys = scene.camera_ys();
    let n = scene.frames.len();
    let total_cs: u64 = (0..n).map(|i| u64::from(frame_delay_cs(scene, i))).sum();
    let total = format!("{:.2}", total_cs as f64 / 100.0);
    let scale = w / VIEW_WIDTH;
    let l = VOXEL as f64;
    // World coordinates in pixels (y down), before the camera translation.
    let wp = |x: f64, y: f64| (x * scale, -y * scale);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, sans-serif" font-size="15">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="{}"/>"#, hex(SKY));
    let cam: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let c = scene.camera(i, &ys);
            (w / 2.0 - c.x * scale, h * ROBOT_ROW + c.y * scale)
        })
        .collect();
    let _ = writeln!(
        s,
        r#"<g transform="translate({:.2} {:.2})">"#,
        cam[0].0, cam[0].1
    );
    let cam_values: Vec<String> = cam.iter().map(|(a, b)| format!("{a:.2} {b:.2}")).collect();
    let _ = writeln!(
        s,
        r#"<animateTransform attributeName="transform" type="translate" dur="{total}s" repeatCount="indefinite" calcMode="discrete" values="{}"/>"#,
        cam_values.join(";")
    );
    // Terrain over the whole trajectory.
    let xs = scene.frames.iter().map(|f| f.mean.0);
    let (xmin, xmax) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |a, x| {
        (a.0.min(x), a.1.max(x))
    });
    let ymin = ys.iter().copied().fold(f64::INFINITY, f64::min) - 2.0 * h / scale;
    for c in ((xmin - VIEW_WIDTH) / l).floor() as i64..((xmax + VIEW_WIDTH) / l).ceil() as i64 {
        let top = scene.terrain.height_at(c as f64 + 0.5) * l;
        let (x0, y0) = wp(c as f64 * l, top);
        let (x1, y1) = wp((c + 1) as f64 * l, ymin);
        let shade = if c.rem_euclid(2) == 0 {
            GROUND_A
        } else {
            GROUND_B
        };
        let _ = writeln!(
            s,
            r#"<rect x="{x0:.2}" y="{y0:.2}" width="{:.2}" height="{:.2}" fill="{}" stroke="{}" stroke-width="1"/>"#,
            x1 - x0,
            y1 - y0,
            hex(shade),
            hex(GROUND_EDGE)
        );
    }
    let x0 = scene.frames[0].mean.0;
    let g0 = scene.terrain.height_at(x0 / l) * l;
    let (sx, sy0) = wp(x0, g0);
    let (_, sy1) = wp(x0, g0 + 0.7);
    let _ = writeln!(
        s,
        r#"<line x1="{sx:.2}" y1="{sy0:.2}" x2="{sx:.2}" y2="{sy1:.2}" stroke="{}"/>"#,
        hex(START_LINE)
    );
    // Voxels.
    let quad_points = |q: &[[f32; 2]; 4]| {
        q.iter()
            .map(|p| {
                let (a, b) = wp(p[0] as f64, p[1] as f64);
                format!("{a:.1},{b:.1}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    for (k, (v, q)) in scene.frames[0].quads.iter().enumerate() {
        let values: Vec<String> = scene
            .frames
            .iter()
            .map(|f| quad_points(&f.quads[k].1))
            .collect();
        let _ = writeln!(
            s,
            r#"<polygon points="{}" fill="{}" stroke="{}" stroke-width="1"><animate attributeName="points" dur="{total}s" repeatCount="indefinite" calcMode="discrete" values="{}"/></polygon>"#,
            quad_points(q),
            hex(voxel_colour(*v)),
            hex(OUTLINE),
            values.join(";")
        );
    }
    let _ = writeln!(s, "</g>");
    // Text on top: title, time label per frame, goal arrow, key.
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let _ = writeln!(s, r#"<text x="10" y="22">{}</text>"#, esc(&scene.title));
    let mut t = 0u64;
    for i in 0..n {
        let d = u64::from(frame_delay_cs(scene, i));
        let (a, b) = (t as f64 / total_cs as f64, (t + d) as f64 / total_cs as f64);
        let (values, key_times) = if n == 1 {
            ("visible".to_string(), "0".to_string())
        } else if i == 0 {
            ("visible;hidden".into(), format!("0;{b:.6}"))
        } else if i == n - 1 {
            ("hidden;visible".into(), format!("0;{a:.6}"))
        } else {
            ("hidden;visible;hidden".into(), format!("0;{a:.6};{b:.6}"))
        };
        let _ = writeln!(
            s,
            r#"<text x="10" y="44" visibility="{}">{}<animate attributeName="visibility" dur="{total}s" repeatCount="indefinite" calcMode="discrete" values="{values}" keyTimes="{key_times}"/></text>"#,
            if i == 0 { "visible" } else { "hidden" },
            esc(&scene.time_label(i))
        );
        t += d;
    }
    let (ax, ay) = (w - 120.0, 62.0);
    let (tip, tail) = match scene.goal {
        Goal::Right => (ax + 50.0, ax - 10.0),
        Goal::Left => (ax - 10.0, ax + 50.0),
    };
    let back = if tip > tail { tip - 12.0 } else { tip + 12.0 };
    let _ = writeln!(
        s,
        r#"<line x1="{tail}" y1="{ay}" x2="{tip}" y2="{ay}" stroke="{c}" stroke-width="4"/><polygon points="{tip},{ay} {back},{} {back},{}" fill="{c}"/><text x="{}" y="{}">goal: {}</text>"#,
        ay - 8.0,
        ay + 8.0,
        ax - 6.0,
        ay + 27.0,
        match scene.goal {
            Goal::Right => "+x",
            Goal::Left => "-x",
        },
        c = hex(ARROW)
    );
    let mut kx = 10.0;
    for v in Voxel::FILLED {
        let _ = writeln!(
            s,
            r#"<rect x="{kx}" y="54" width="14" height="14" fill="{}" stroke="{}"/><text x="{}" y="66">{}</text>"#,
            hex(voxel_colour(v)),
            hex(OUTLINE),
            kx + 19.0,
            voxel_name(v)
        );
        // DejaVu Sans averages about 0.55 em per character.
        kx += 19.0 + 8.3 * voxel_name(v).len() as f64 + 18.0;
    }
    let _ = writeln!(s, "</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_palette_fits_a_gif_and_holds_the_voxel_colours_exactly() {
        let p = palette();
        assert_eq!(p.len(), 256);
        let mut cache = HashMap::new();
        for v in Voxel::FILLED {
            let c = voxel_colour(v);
            let i = index_pixels(&[c.0, c.1, c.2], &p, &mut cache)[0] as usize;
            assert_eq!(p[i], [c.0, c.1, c.2], "{v:?}");
        }
    }
}
