//! Small inline drawings: a body as its 5 × 5 voxel grid in the replays' colours, and a
//! terrain profile with the goal arrow.

use crate::body::{Body, Voxel};
use crate::episode::Goal;
use crate::report::render::voxel_colour;
use crate::terrain::Terrain;
use maud::{Markup, PreEscaped, html};
use std::fmt::Write as _;

fn hex(v: Voxel) -> String {
    let c = voxel_colour(v);
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The body as an SVG of `cell` pixels per voxel (row 0 at the top, as in the text form),
/// with its text form as the tooltip.
pub fn body(b: &Body, cell: u32) -> Markup {
    let n = crate::body::GRID as u32;
    let side = n * cell;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{side}" height="{side}" viewBox="0 0 {side} {side}"><title>{b}</title>"#
    );
    for row in 0..n as usize {
        for col in 0..n as usize {
            let v = b.get(row, col);
            if v == Voxel::Empty {
                continue;
            }
            let _ = write!(
                s,
                r##"<rect x="{}" y="{}" width="{cell}" height="{cell}" fill="{}" stroke="#1e1e1e" stroke-width="0.5"/>"##,
                col as u32 * cell,
                row as u32 * cell,
                hex(v)
            );
        }
    }
    s.push_str("</svg>");
    html! { (PreEscaped(s)) }
}

/// The voxel key: each type's colour and name.
pub fn key() -> Markup {
    html! {
        span.muted {
            @for v in Voxel::FILLED {
                span style=(format!("display:inline-block;width:.9em;height:.9em;background:{};border:1px solid #1e1e1e;margin:0 .2em 0 .8em;vertical-align:middle", hex(v))) {}
                (crate::report::render::voxel_name(v))
            }
        }
    }
}

/// How a goal direction is stored and shown: `right` or `left`.
pub fn goal_name(g: Goal) -> &'static str {
    match g {
        Goal::Right => "right",
        Goal::Left => "left",
    }
}

/// The terrain's surface as a profile `w` × `h` pixels, with the goal direction as an arrow.
/// Flat ground is drawn over the same width as a rugged profile.
pub fn terrain(t: &Terrain, goal: Goal, w: u32, h: u32) -> Markup {
    let goal = goal_name(goal);
    let (heights, _) = t.columns();
    let heights: Vec<i32> = match t {
        Terrain::Flat => vec![0; 60],
        Terrain::Rugged(_) => heights,
    };
    let lo = heights.iter().copied().min().unwrap_or(0).min(0) - 1;
    let hi = heights.iter().copied().max().unwrap_or(0) + 3;
    let sx = w as f64 / heights.len().max(1) as f64;
    let sy = h as f64 / (hi - lo) as f64;
    let y = |v: i32| h as f64 - (v - lo) as f64 * sy;
    let mut d = format!("M0 {h}");
    for (i, &v) in heights.iter().enumerate() {
        let _ = write!(
            d,
            " L{:.1} {:.1} L{:.1} {:.1}",
            i as f64 * sx,
            y(v),
            (i + 1) as f64 * sx,
            y(v)
        );
    }
    let _ = write!(d, " L{w} {h} Z");
    let (tail, tip) = if goal == "left" {
        (w as f64 * 0.62, w as f64 * 0.38)
    } else {
        (w as f64 * 0.38, w as f64 * 0.62)
    };
    let back = if tip > tail { tip - 6.0 } else { tip + 6.0 };
    let s = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}"><title>goal: {goal}</title><rect width="{w}" height="{h}" fill="#ecf3fa"/><path d="{d}" fill="#aa8a68" stroke="#5f4832"/><line x1="{tail:.1}" y1="8" x2="{tip:.1}" y2="8" stroke="#c81e1e" stroke-width="3"/><polygon points="{tip:.1},8 {back:.1},3 {back:.1},13" fill="#c81e1e"/></svg>"##
    );
    html! { (PreEscaped(s)) }
}
