//! Line charts with interquartile bands, drawn with plotters to SVG and PNG from one
//! description, styled as the paper's figures: colour per learner (BO black, RL blue), line
//! style per inheritance (Darwinian dashed, Lamarckian solid) or sensor setting (without
//! dotted, with dash-dotted), a shaded band per line, and the legend beside the plot so it
//! never hides a curve.
//!
//! Dash patterns are laid out in pixels (plotters has no dash-dot style), which is why the
//! lines are drawn on the root area in backend coordinates rather than as plotters series.

use super::{FONT_FAMILY, ReportError, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A line's dash pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names, reason = "dash-dot is the pattern's name")]
pub enum Dash {
    /// Continuous (Lamarckian).
    Solid,
    /// Long dashes (Darwinian).
    Dashed,
    /// Dots (without sensor; fixed-robot pairs).
    Dotted,
    /// Dash-dot (with sensor).
    DashDot,
}

impl Dash {
    /// On/off lengths in pixels, starting with "on"; empty for solid.
    fn pattern(self) -> &'static [f64] {
        match self {
            Dash::Solid => &[],
            Dash::Dashed => &[9.0, 5.0],
            Dash::Dotted => &[2.0, 4.0],
            Dash::DashDot => &[9.0, 4.0, 2.0, 4.0],
        }
    }
}

/// One point of a line: x, y and the band around y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinePoint {
    /// x value.
    pub x: f64,
    /// y value (the line).
    pub y: f64,
    /// Lower edge of the band.
    pub lo: f64,
    /// Upper edge of the band.
    pub hi: f64,
}

/// One line with its band.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartLine {
    /// Legend text.
    pub label: String,
    /// Line colour (the band is the same colour, translucent).
    pub colour: RGBColor,
    /// Dash pattern.
    pub dash: Dash,
    /// Draw the band between `lo` and `hi`.
    pub band: bool,
    /// Mark every point with a dot (scatter).
    pub markers: bool,
    /// The points, by increasing x.
    pub points: Vec<LinePoint>,
}

/// One panel (axes) of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Its lines.
    pub lines: Vec<ChartLine>,
}

/// A chart: panels in a grid (row by row) sharing axis labels, and one legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Lines of explanation under the legend (what the lines and bands are, units).
    pub notes: Vec<String>,
    /// x-axis label, with unit.
    pub x_label: String,
    /// y-axis label, with unit.
    pub y_label: String,
    /// Show numbers on the x axis (off for ranked pairs, as in the paper).
    pub x_numbers: bool,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row: 1 stacks them, 2 gives the paper's 2 × 2 grid of fig:rugged.
    pub columns: usize,
}

impl Chart {
    /// (rows, columns) of the panel grid; never zero.
    fn grid(&self) -> (usize, usize) {
        let columns = self.columns.clamp(1, self.panels.len().max(1));
        (self.panels.len().max(1).div_ceil(columns), columns)
    }
}

/// Width of the legend column, pixels.
const LEGEND_W: u32 = 330;
/// Width of one column of panels, pixels.
const PANEL_W: u32 = 770;
/// Height per panel, pixels.
const PANEL_H: u32 = 380;

/// Writes `stem.svg` and `stem.png`; returns both paths.
pub fn write_chart(chart: &Chart, stem: &Path) -> Result<Vec<PathBuf>, ReportError> {
    register_font()?;
    let (rows, columns) = chart.grid();
    let size = (LEGEND_W + PANEL_W * columns as u32, PANEL_H * rows as u32);
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    let err = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| ReportError::Draw { path, message }
    };
    draw(SVGBackend::new(&svg, size).into_drawing_area(), chart).map_err(err(&svg))?;
    draw(BitMapBackend::new(&png, size).into_drawing_area(), chart).map_err(err(&png))?;
    Ok(vec![svg, png])
}

/// The chart as SVG text, drawn exactly as [`write_chart`] draws `stem.svg`: what
/// `lamarck serve` puts inline in its pages, so the browser shows the report's own figures.
pub fn chart_svg(chart: &Chart) -> Result<String, ReportError> {
    register_font()?;
    let (rows, columns) = chart.grid();
    let size = (LEGEND_W + PANEL_W * columns as u32, PANEL_H * rows as u32);
    let mut out = String::new();
    draw(
        SVGBackend::with_string(&mut out, size).into_drawing_area(),
        chart,
    )
    .map_err(|message| ReportError::Draw {
        path: PathBuf::from("(inline SVG)"),
        message,
    })?;
    Ok(out)
}

fn e2s<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// The data range of a panel's lines and bands, padded by 5 % (and never empty).
fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for l in &panel.lines {
        for p in &l.points {
            x = (x.0.min(p.x), x.1.max(p.x));
            let (lo, hi) = if l.band {
                (p.lo.min(p.y), p.hi.max(p.y))
            } else {
                (p.y, p.y)
            };
            y = (y.0.min(lo), y.1.max(hi));
        }
    }
    let fix = |r: (f64, f64), pad: f64| {
        if !r.0.is_finite() {
            return (0.0, 1.0);
        }
        let span = r.1 - r.0;
        if span <= 0.0 {
            return (r.0 - 0.5, r.1 + 0.5);
        }
        (r.0 - pad * span, r.1 + pad * span)
    };
    (fix(x, 0.0), fix(y, 0.05))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, chart: &Chart) -> Result<(), String> {
    root.fill(&WHITE).map_err(e2s)?;
    let (w, _) = root.dim_in_pixel();
    let (plots, legend) = root.split_horizontally(w - LEGEND_W);
    let areas = plots.split_evenly(chart.grid());
    for (panel, area) in chart.panels.iter().zip(&areas) {
        let ((x0, x1), (y0, y1)) = ranges(panel);
        let mut cc = ChartBuilder::on(area)
            .caption(&panel.title, (FONT_FAMILY, 20))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e2s)?;
        let blank = |_: &f64| String::new();
        let whole = |x: &f64| format!("{x:.0}");
        let mut mesh = cc.configure_mesh();
        mesh.x_desc(&chart.x_label)
            .x_labels(((x1 - x0).round() as usize + 1).clamp(2, 11))
            .x_label_formatter(&whole)
            .y_desc(&chart.y_label)
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215));
        if !chart.x_numbers {
            mesh.x_label_formatter(&blank).disable_x_mesh();
        }
        mesh.draw().map_err(e2s)?;
        for l in panel
            .lines
            .iter()
            .filter(|l| l.band && !l.points.is_empty())
        {
            let mut poly: Vec<(f64, f64)> = l.points.iter().map(|p| (p.x, p.hi)).collect();
            poly.extend(l.points.iter().rev().map(|p| (p.x, p.lo)));
            cc.draw_series(std::iter::once(Polygon::new(
                poly,
                l.colour.mix(0.15).filled(),
            )))
            .map_err(e2s)?;
        }
        for l in &panel.lines {
            let px: Vec<(f64, f64)> = l
                .points
                .iter()
                .map(|p| {
                    let (a, b) = cc.backend_coord(&(p.x, p.y));
                    (a as f64, b as f64)
                })
                .collect();
            stroke(&root, &px, l.colour, l.dash)?;
            if l.markers {
                for &(a, b) in &px {
                    root.draw(&Circle::new(
                        (a.round() as i32, b.round() as i32),
                        3,
                        l.colour.filled(),
                    ))
                    .map_err(e2s)?;
                }
            }
        }
    }
    draw_legend(&legend, chart)?;
    root.present().map_err(e2s)
}

/// Draws a polyline (backend pixels) with a dash pattern.
fn stroke<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    px: &[(f64, f64)],
    colour: RGBColor,
    dash: Dash,
) -> Result<(), String> {
    let style = colour.stroke_width(2);
    for seg in dash_segments(px, dash.pattern()) {
        let pts: Vec<(i32, i32)> = seg
            .iter()
            .map(|&(a, b)| (a.round() as i32, b.round() as i32))
            .collect();
        area.draw(&PathElement::new(pts, style)).map_err(e2s)?;
    }
    Ok(())
}

/// Splits a polyline into the "on" pieces of a dash pattern measured along its length.
pub fn dash_segments(px: &[(f64, f64)], pattern: &[f64]) -> Vec<Vec<(f64, f64)>> {
    if px.len() < 2 {
        return if px.is_empty() {
            vec![]
        } else {
            vec![px.to_vec()]
        };
    }
    if pattern.is_empty() {
        return vec![px.to_vec()];
    }
    let mut out = Vec::new();
    let mut phase = 0; // index into pattern
    let mut left = pattern[0]; // length left in this phase
    let mut current: Vec<(f64, f64)> = vec![px[0]];
    for win in px.windows(2) {
        let (a, b) = (win[0], win[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut at = 0.0;
        while len - at > left {
            at += left;
            let t = at / len;
            let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            if phase % 2 == 0 {
                current.push(p);
                out.push(std::mem::take(&mut current));
            } else {
                current = vec![p];
            }
            phase = (phase + 1) % pattern.len();
            left = pattern[phase];
        }
        left -= len - at;
        if phase % 2 == 0 {
            current.push(b);
        }
    }
    if phase % 2 == 0 && current.len() >= 2 {
        out.push(current);
    }
    out
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart,
) -> Result<(), String> {
    // Coordinates on a sub-area are relative to its top-left corner.
    let left = 10.0;
    let mut y = 40.0;
    let mut seen: Vec<&str> = Vec::new();
    for l in chart.panels.iter().flat_map(|p| &p.lines) {
        if seen.contains(&l.label.as_str()) {
            continue;
        }
        seen.push(&l.label);
        if l.band {
            area.draw(&Rectangle::new(
                [
                    (left as i32, (y - 7.0) as i32),
                    ((left + 40.0) as i32, (y + 7.0) as i32),
                ],
                l.colour.mix(0.15).filled(),
            ))
            .map_err(e2s)?;
        }
        stroke(area, &[(left, y), (left + 40.0, y)], l.colour, l.dash)?;
        if l.markers {
            area.draw(&Circle::new(
                ((left + 20.0) as i32, y as i32),
                3,
                l.colour.filled(),
            ))
            .map_err(e2s)?;
        }
        area.draw(&Text::new(
            l.label.clone(),
            ((left + 50.0) as i32, (y - 8.0) as i32),
            (FONT_FAMILY, 15).into_font().color(&BLACK),
        ))
        .map_err(e2s)?;
        y += 26.0;
    }
    y += 10.0;
    let small = (FONT_FAMILY, 13).into_font().color(&RGBColor(60, 60, 60));
    for note in &chart.notes {
        for line in wrap(note, 42) {
            area.draw(&Text::new(line, (left as i32, y as i32), small.clone()))
                .map_err(e2s)?;
            y += 17.0;
        }
        y += 6.0;
    }
    Ok(())
}

/// Greedy word wrap to at most `width` characters per line.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        out.push(line);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dashes_follow_the_pattern_along_the_polyline() {
        // A 20 px line with 5 on / 5 off: pieces 0-5 and 10-15.
        let segs = dash_segments(&[(0.0, 0.0), (20.0, 0.0)], &[5.0, 5.0]);
        assert_eq!(segs.len(), 2);
        assert_eq!(segs[0], vec![(0.0, 0.0), (5.0, 0.0)]);
        assert_eq!(segs[1], vec![(10.0, 0.0), (15.0, 0.0)]);
        // A dash crossing a corner keeps the corner point.
        let segs = dash_segments(&[(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)], &[5.0, 100.0]);
        assert_eq!(segs, vec![vec![(0.0, 0.0), (3.0, 0.0), (3.0, 2.0)]]);
        // Solid is one piece.
        let line = [(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)];
        assert_eq!(dash_segments(&line, &[]), vec![line.to_vec()]);
    }

    #[test]
    fn panels_fill_a_grid_row_by_row() {
        let chart = |n: usize, columns: usize| Chart {
            notes: vec![],
            x_label: String::new(),
            y_label: String::new(),
            x_numbers: true,
            panels: vec![
                Panel {
                    title: String::new(),
                    lines: vec![],
                };
                n
            ],
            columns,
        };
        assert_eq!(chart(4, 2).grid(), (2, 2));
        assert_eq!(chart(3, 2).grid(), (2, 2));
        assert_eq!(chart(2, 1).grid(), (2, 1));
        // More columns than panels, or none, still draws every panel.
        assert_eq!(chart(2, 5).grid(), (1, 2));
        assert_eq!(chart(3, 0).grid(), (3, 1));
        assert_eq!(chart(0, 2).grid(), (1, 1));
    }
}
