//! Field pictures on equal scales: a colour map sampled once per pixel of the plotting area
//! (light grey where there is no fluid), streamlines or force arrows over it, the particle
//! filled grey, and a colour bar with ticks and the quantity's name and unit.
//!
//! The field is sampled once and drawn into both the PNG and the SVG (where it is an embedded
//! bitmap under vector axes, lines and text). A solver's P2 field is sampled by
//! [`rasterise`], element by element (each element inverts its map only at the pixel centres
//! of its own bounding box), so a picture costs O(pixels + elements) and never a point search
//! per pixel; streamlines are then traced in the sampled grid.

use super::render::{de, micron_axes, render, Draw};
use super::style::{self, ColourMap, BLACK, FONT, GREY};
use fem_kernel::locate::{invert_p2_map, outside_measure, p2_element_bbox, INSIDE_TOLERANCE};
use fem_kernel::mesh::{TriMesh, EDGE_CORNERS};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Layout constants (pixels): top title strip, bottom caption strip, colour-bar strip,
/// chart margin, x- and y-label areas, right padding.
const TOP: u32 = 36;
const BOTTOM: u32 = 28;
const BAR: u32 = 150;
const M: u32 = 12;
const XL: u32 = 46;
const YL: u32 = 66;
const RIGHT: u32 = 8;

/// Pixel size of the plotting area and of the whole picture for a window (m) of the given
/// aspect: width [`style::FIELD_WIDTH`], height from the aspect (equal scales).
pub fn layout(window: [f64; 4]) -> ((u32, u32), (u32, u32)) {
    let pw = style::FIELD_WIDTH - BAR - 2 * M - YL - RIGHT;
    let aspect = ((window[3] - window[2]) / (window[1] - window[0])).clamp(0.1, 1.5);
    let ph = (pw as f64 * aspect).round().max(40.0) as u32;
    let h = ph + TOP + BOTTOM + 2 * M + XL;
    ((pw, ph), (style::FIELD_WIDTH, h))
}

/// The pixel grid of a field picture: `nx × ny` pixel centres over `window` (m), row 0 at
/// the top (largest y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelGrid {
    pub window: [f64; 4],
    pub nx: u32,
    pub ny: u32,
}

impl PixelGrid {
    /// The grid of the plotting area of a field picture over `window` ([`layout`]).
    pub fn for_window(window: [f64; 4]) -> Self {
        let ((nx, ny), _) = layout(window);
        PixelGrid { window, nx, ny }
    }
    fn dx(&self) -> f64 {
        (self.window[1] - self.window[0]) / self.nx as f64
    }
    fn dy(&self) -> f64 {
        (self.window[3] - self.window[2]) / self.ny as f64
    }
    /// Centre of pixel (i, j), m.
    pub fn centre(&self, i: u32, j: u32) -> [f64; 2] {
        [
            self.window[0] + (i as f64 + 0.5) * self.dx(),
            self.window[3] - (j as f64 + 0.5) * self.dy(),
        ]
    }
}

/// A P2 nodal field with `components` values per node (node-major), sampled at the pixel
/// centres of `grid`: `components` values per pixel, row-major from the top row, NaN where
/// no element contains the pixel centre (the particle, outside the channel).
///
/// Element by element: the pixels whose centres lie in the element's bounding box (with the
/// Bézier control points of curved edges, [`p2_element_bbox`]) get the inverse P2 map
/// ([`invert_p2_map`]); those inside the reference triangle (within [`INSIDE_TOLERANCE`]) take
/// the P2 interpolant there. A pixel is filled once. Cost: one inversion per pixel and element
/// box covering it (about two), independent of where the pixel lies; the inversion is the exact
/// affine one for straight elements and Newton's only for curved ones.
pub fn rasterise(mesh: &TriMesh, values: &[f64], components: usize, grid: PixelGrid) -> Vec<f64> {
    assert_eq!(
        values.len(),
        components * mesh.nodes.len(),
        "rasterise: {components} values per mesh node"
    );
    let (nx, ny) = (grid.nx as usize, grid.ny as usize);
    let mut out = vec![f64::NAN; nx * ny * components];
    let mut filled = vec![false; nx * ny];
    let w = grid.window;
    let (dx, dy) = (grid.dx(), grid.dy());
    for el in &mesh.elements {
        let x: [[f64; 2]; 6] = std::array::from_fn(|k| mesh.nodes[el[k]]);
        let b = p2_element_bbox(&x);
        if b[2] < w[0] || b[0] > w[1] || b[3] < w[2] || b[1] > w[3] {
            continue;
        }
        // Pixel centres x_i = w0 + (i + ½)dx in [b0, b2]; y_j = w3 − (j + ½)dy in [b1, b3].
        let i0 = ((b[0] - w[0]) / dx - 0.5).ceil().max(0.0) as usize;
        let i1 = ((b[2] - w[0]) / dx - 0.5).floor().min(nx as f64 - 1.0);
        let j0 = ((w[3] - b[3]) / dy - 0.5).ceil().max(0.0) as usize;
        let j1 = ((w[3] - b[1]) / dy - 0.5).floor().min(ny as f64 - 1.0);
        if i1 < 0.0 || j1 < 0.0 {
            continue;
        }
        let (i1, j1) = (i1 as usize, j1 as usize);
        // A straight element (edge nodes at the chords' midpoints) has an affine P2 map.
        // Mesh motion moves the edge nodes a little off the chords everywhere; an element
        // whose edge nodes lie within 1e-3 of its size of the chords' midpoints is taken as
        // straight: ξ is then off by O(1e-3) (far below a pixel's worth of colour), and the
        // inside test is widened by as much so that neighbours overlap instead of leaving
        // cracks. Only the strongly curved elements along the particle need Newton.
        let (e1, e2) = (
            [x[1][0] - x[0][0], x[1][1] - x[0][1]],
            [x[2][0] - x[0][0], x[2][1] - x[0][1]],
        );
        let det = e1[0] * e2[1] - e1[1] * e2[0];
        let h2 = e1[0] * e1[0] + e1[1] * e1[1] + e2[0] * e2[0] + e2[1] * e2[1];
        let dev2 = EDGE_CORNERS
            .iter()
            .enumerate()
            .map(|(k, &(a, b))| {
                let m = x[3 + k];
                let dx = m[0] - 0.5 * (x[a][0] + x[b][0]);
                let dy = m[1] - 0.5 * (x[a][1] + x[b][1]);
                dx * dx + dy * dy
            })
            .fold(0.0, f64::max);
        let straight = dev2 <= 1e-6 * h2;
        let straight_tol = INSIDE_TOLERANCE + 4.0 * (dev2 / h2.max(1e-300)).sqrt();
        if det.abs() <= 1e-300 {
            continue;
        }
        // Affine (corner-triangle) coordinates ξ of a point.
        let affine = |p: [f64; 2]| {
            let r = [p[0] - x[0][0], p[1] - x[0][1]];
            [
                (r[0] * e2[1] - r[1] * e2[0]) / det,
                (e1[0] * r[1] - e1[1] * r[0]) / det,
            ]
        };
        // A curved element lies in the convex hull of its corners and the Bézier control
        // points of its edges; barycentric coordinates are affine, so over that hull each one
        // is at least its minimum at the control points: a pixel below it is outside.
        let mut hull_lo = [0.0f64; 3];
        if !straight {
            for (k, &(a, b)) in EDGE_CORNERS.iter().enumerate() {
                let m = x[3 + k];
                let c = [
                    2.0 * m[0] - 0.5 * (x[a][0] + x[b][0]),
                    2.0 * m[1] - 0.5 * (x[a][1] + x[b][1]),
                ];
                let l = fem_kernel::element::p1_values(affine(c));
                for q in 0..3 {
                    hull_lo[q] = hull_lo[q].min(l[q]);
                }
            }
        }
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = j * nx + i;
                if filled[k] {
                    continue;
                }
                let p = grid.centre(i as u32, j as u32);
                let a = affine(p);
                let xi = if straight {
                    if outside_measure(a) > straight_tol {
                        continue;
                    }
                    // Projected onto the triangle (a pixel inside the widened margin).
                    let l = fem_kernel::element::p1_values(a).map(|v| v.max(0.0));
                    let sum: f64 = l.iter().sum();
                    [l[1] / sum, l[2] / sum]
                } else {
                    let l = fem_kernel::element::p1_values(a);
                    if (0..3).any(|q| l[q] < hull_lo[q] - 1e-9) {
                        continue;
                    }
                    let Some(xi) = invert_p2_map(&x, p) else {
                        continue;
                    };
                    xi
                };
                if outside_measure(xi) > INSIDE_TOLERANCE {
                    continue;
                }
                let n = fem_kernel::element::p2_values(xi);
                for c in 0..components {
                    out[k * components + c] =
                        (0..6).map(|a| n[a] * values[el[a] * components + c]).sum();
                }
                filled[k] = true;
            }
        }
    }
    out
}

/// Bilinear interpolation of a 2-component pixel field (from [`rasterise`]) at `p` (m);
/// `None` outside the grid or where a neighbouring pixel has no data.
pub fn grid_vector_at(grid: PixelGrid, values: &[f64], p: [f64; 2]) -> Option<[f64; 2]> {
    let w = grid.window;
    let fx = (p[0] - w[0]) / grid.dx() - 0.5;
    let fy = (w[3] - p[1]) / grid.dy() - 0.5;
    if !(fx >= 0.0 && fy >= 0.0) {
        return None;
    }
    let (i, j) = (fx.floor() as usize, fy.floor() as usize);
    let (nx, ny) = (grid.nx as usize, grid.ny as usize);
    if i + 1 >= nx || j + 1 >= ny {
        return None;
    }
    let (sx, sy) = (fx - i as f64, fy - j as f64);
    let mut v = [0.0; 2];
    for (di, dj, wgt) in [
        (0, 0, (1.0 - sx) * (1.0 - sy)),
        (1, 0, sx * (1.0 - sy)),
        (0, 1, (1.0 - sx) * sy),
        (1, 1, sx * sy),
    ] {
        let k = ((j + dj) * nx + i + di) * 2;
        let (a, b) = (values[k], values[k + 1]);
        if !(a.is_finite() && b.is_finite()) {
            return None;
        }
        v[0] += wgt * a;
        v[1] += wgt * b;
    }
    Some(v)
}

/// A sampled field picture. `values` are row-major, row 0 at the top (largest y), in the
/// colour bar's unit; NaN where there is no data.
#[derive(Clone, Debug)]
pub struct FieldPicture {
    pub title: String,
    /// x0, x1, y0, y1 (m).
    pub window: [f64; 4],
    pub nx: u32,
    pub ny: u32,
    pub values: Vec<f64>,
    /// Diverging colour scale symmetric about 0 (else 0..max).
    pub signed: bool,
    pub map: ColourMap,
    /// Colour bar label with unit, e.g. "uₓ (µm/s)".
    pub bar_label: String,
    /// Polylines (m), drawn thin black with an arrowhead at their middle pointing along
    /// the line (streamlines, ordered along the flow).
    pub lines: Vec<Vec<[f64; 2]>>,
    /// Arrows: base (m) and vector (any unit; the longest is drawn 6 % of the window width).
    pub arrows: Vec<([f64; 2], [f64; 2])>,
    /// Particle boundary (m), filled grey.
    pub particle: Vec<[f64; 2]>,
    pub caption: String,
}

impl FieldPicture {
    /// Samples `value` (colour-bar units; `None` = no data) at the pixel centres of the
    /// plotting area for `window` (m).
    pub fn sample(
        title: &str,
        window: [f64; 4],
        value: &dyn Fn([f64; 2]) -> Option<f64>,
    ) -> FieldPicture {
        let ((pw, ph), _) = layout(window);
        let mut values = Vec::with_capacity((pw * ph) as usize);
        for j in 0..ph {
            let y = window[3] - (j as f64 + 0.5) / ph as f64 * (window[3] - window[2]);
            for i in 0..pw {
                let x = window[0] + (i as f64 + 0.5) / pw as f64 * (window[1] - window[0]);
                values.push(value([x, y]).filter(|v| v.is_finite()).unwrap_or(f64::NAN));
            }
        }
        FieldPicture {
            title: title.into(),
            window,
            nx: pw,
            ny: ph,
            values,
            signed: false,
            map: style::VIRIDIS,
            bar_label: String::new(),
            lines: Vec::new(),
            arrows: Vec::new(),
            particle: Vec::new(),
            caption: String::new(),
        }
    }

    /// A picture of values already sampled on `grid` (one per pixel, NaN = no data).
    pub fn from_grid(title: &str, grid: PixelGrid, values: Vec<f64>) -> FieldPicture {
        assert_eq!(
            values.len(),
            (grid.nx * grid.ny) as usize,
            "one value per pixel"
        );
        FieldPicture {
            title: title.into(),
            window: grid.window,
            nx: grid.nx,
            ny: grid.ny,
            values,
            signed: false,
            map: style::VIRIDIS,
            bar_label: String::new(),
            lines: Vec::new(),
            arrows: Vec::new(),
            particle: Vec::new(),
            caption: String::new(),
        }
    }

    /// Colour-bar range.
    pub fn range(&self) -> [f64; 2] {
        let vmax = self
            .values
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let vmax = if vmax > 0.0 { vmax } else { 1.0 };
        if self.signed {
            [-vmax, vmax]
        } else {
            [0.0, vmax]
        }
    }

    pub fn write(&self, png: &Path) -> Result<(), String> {
        let (_, size) = layout(self.window);
        render(png, size, self)
    }
}

impl Draw for FieldPicture {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let um = 1e6;
        let w = self.window.map(|v| v * um);
        let (_, (fw, fh)) = layout(self.window);
        let (top, rest) = area.split_vertically(TOP);
        let (mid, bottom) = rest.split_vertically(fh - TOP - BOTTOM);
        let (plot, bar) = mid.split_horizontally(fw - BAR);
        top.draw(&Text::new(
            style::pretty(&self.title),
            (M as i32 + YL as i32, 10),
            (FONT, style::TITLE_PX).into_font().color(&BLACK),
        ))
        .map_err(de)?;
        let mut cc = ChartBuilder::on(&plot)
            .margin(M)
            .margin_right(M + RIGHT)
            .x_label_area_size(XL)
            .y_label_area_size(YL)
            .build_cartesian_2d(w[0]..w[1], w[2]..w[3])
            .map_err(de)?;
        let [lo, hi] = self.range();
        let mut rgb = Vec::with_capacity(self.values.len() * 3);
        for v in &self.values {
            let c = self.map.at((v - lo) / (hi - lo));
            rgb.extend_from_slice(&c);
        }
        let bitmap =
            BitMapElement::<(i32, i32)>::with_owned_buffer((0, 0), (self.nx, self.ny), rgb)
                .ok_or("field bitmap has the wrong size")?;
        cc.plotting_area()
            .strip_coord_spec()
            .draw(&bitmap)
            .map_err(de)?;
        micron_axes(&mut cc, 7)?;
        let thin = ShapeStyle::from(&BLACK).stroke_width(style::THIN_PX);
        let head = 0.012 * (w[1] - w[0]);
        for l in &self.lines {
            if l.len() >= 2 {
                cc.draw_series(std::iter::once(PathElement::new(
                    l.iter().map(|p| (p[0] * um, p[1] * um)).collect::<Vec<_>>(),
                    thin,
                )))
                .map_err(de)?;
            }
            if l.len() >= 12 {
                let m = l.len() / 2;
                let (p, q) = (l[m - 1], l[m]);
                let d = ((q[0] - p[0]) * um, (q[1] - p[1]) * um);
                let n = d.0.hypot(d.1);
                if n > 0.0 {
                    let (ux, uy) = (d.0 / n, d.1 / n);
                    let tip = (q[0] * um, q[1] * um);
                    let a = (
                        tip.0 - head * (ux - 0.45 * uy),
                        tip.1 - head * (uy + 0.45 * ux),
                    );
                    let b = (
                        tip.0 - head * (ux + 0.45 * uy),
                        tip.1 - head * (uy - 0.45 * ux),
                    );
                    cc.draw_series(std::iter::once(Polygon::new(
                        vec![tip, a, b],
                        ShapeStyle::from(&BLACK).filled(),
                    )))
                    .map_err(de)?;
                }
            }
        }
        if !self.particle.is_empty() {
            let pts: Vec<(f64, f64)> = self
                .particle
                .iter()
                .map(|p| (p[0] * um, p[1] * um))
                .collect();
            cc.draw_series(std::iter::once(Polygon::new(
                pts.clone(),
                ShapeStyle::from(&GREY).filled(),
            )))
            .map_err(de)?;
            let mut closed = pts;
            closed.push(closed[0]);
            cc.draw_series(std::iter::once(PathElement::new(
                closed,
                ShapeStyle::from(&BLACK).stroke_width(style::LINE_PX),
            )))
            .map_err(de)?;
        }
        let amax = self
            .arrows
            .iter()
            .map(|a| a.1[0].hypot(a.1[1]))
            .fold(0.0, f64::max);
        if amax > 0.0 {
            let len = 0.06 * (w[1] - w[0]);
            let white = ShapeStyle::from(&WHITE).stroke_width(2);
            for (base, v) in &self.arrows {
                let p = (base[0] * um, base[1] * um);
                let d = (v[0] / amax * len, v[1] / amax * len);
                let n = d.0.hypot(d.1);
                if n < 1e-9 * len {
                    continue;
                }
                let q = (p.0 + d.0, p.1 + d.1);
                let (ux, uy) = (d.0 / n, d.1 / n);
                let hl = (0.025 * (w[1] - w[0])).min(0.5 * n);
                let h1 = (q.0 - hl * (ux - 0.5 * uy), q.1 - hl * (uy + 0.5 * ux));
                let h2 = (q.0 - hl * (ux + 0.5 * uy), q.1 - hl * (uy - 0.5 * ux));
                cc.draw_series([
                    PathElement::new(vec![p, q], white),
                    PathElement::new(vec![h1, q, h2], white),
                ])
                .map_err(de)?;
            }
        }
        colour_bar(&bar, self.map, [lo, hi], &self.bar_label)?;
        bottom
            .draw(&Text::new(
                self.caption.clone(),
                (M as i32 + YL as i32, 4),
                (FONT, style::NOTE_PX).into_font().color(&BLACK),
            ))
            .map_err(de)
    }
}

/// A vertical colour bar over `range` with ticks and a label, aligned with the plotting area.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    map: ColourMap,
    range: [f64; 2],
    label: &str,
) -> Result<(), String> {
    let mut cc = ChartBuilder::on(area)
        .margin_top(M)
        .margin_bottom(M)
        .margin_left(18)
        .margin_right(8)
        .x_label_area_size(XL)
        .right_y_label_area_size(100)
        .build_cartesian_2d(0.0..1.0, range[0]..range[1])
        .map_err(de)?
        .set_secondary_coord(0.0..1.0, range[0]..range[1]);
    let n = 128;
    let dy = (range[1] - range[0]) / n as f64;
    cc.draw_series((0..n).map(|k| {
        let y = range[0] + k as f64 * dy;
        Rectangle::new(
            [(0.0, y), (1.0, y + dy * 1.02)],
            map.rgb((k as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(de)?;
    cc.draw_series(std::iter::once(Rectangle::new(
        [(0.0, range[0]), (1.0, range[1])],
        ShapeStyle::from(&BLACK).stroke_width(1),
    )))
    .map_err(de)?;
    let f = |v: &f64| style::tick_label(*v);
    cc.configure_secondary_axes()
        .axis_style(BLACK)
        .y_desc(label)
        .label_style((FONT, style::TICK_PX))
        .axis_desc_style((FONT, style::LABEL_PX))
        .y_labels(7)
        .y_label_formatter(&f)
        .draw()
        .map_err(de)
}

/// Streamlines of `velocity` (m/s, `None` outside the fluid) in `window` (m), evenly spaced
/// (after Jobard & Lefer): seeds on a 28 × 20 grid, each traced both ways with RK2 at a fixed
/// arc-length step of 0.6 % of the window width (at most 400 steps each way); a seed or a line
/// that comes within one cell (2.5 % of the width) of an accepted line stops there, and a line
/// that closes on itself (a vortex) stops at its start. Lines are ordered along the flow.
pub fn streamlines(
    window: [f64; 4],
    velocity: &dyn Fn([f64; 2]) -> Option<[f64; 2]>,
    scale: f64,
) -> Vec<Vec<[f64; 2]>> {
    let width = window[1] - window[0];
    let height = window[3] - window[2];
    let h = 0.006 * width;
    let sep = 0.025 * width;
    let (cx, cy) = (
        (width / sep).ceil().max(1.0) as usize,
        (height / sep).ceil().max(1.0) as usize,
    );
    let mut taken = vec![false; cx * cy];
    let cell = |p: [f64; 2]| -> Option<usize> {
        let i = ((p[0] - window[0]) / sep).floor();
        let j = ((p[1] - window[2]) / sep).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < cx && (j as usize) < cy)
            .then(|| j as usize * cx + i as usize)
    };
    let inside = |p: [f64; 2]| {
        p[0] >= window[0] && p[0] <= window[1] && p[1] >= window[2] && p[1] <= window[3]
    };
    let (sx, sy) = (28, 20);
    let mut lines = Vec::new();
    for j in 0..sy {
        for i in 0..sx {
            let s = [
                window[0] + (i as f64 + 0.5) / sx as f64 * width,
                window[2] + (j as f64 + 0.5) / sy as f64 * height,
            ];
            if cell(s).is_none_or(|c| taken[c]) || velocity(s).is_none() {
                continue;
            }
            let mut halves: Vec<Vec<[f64; 2]>> = Vec::new();
            let mut closed = false;
            for dir in [1.0, -1.0] {
                let mut p = s;
                let mut half = Vec::new();
                if closed {
                    halves.push(half);
                    continue;
                }
                for step in 0..400 {
                    let Some(v1) = velocity(p) else { break };
                    let n1 = v1[0].hypot(v1[1]);
                    if !(n1 > 1e-12 * scale) {
                        break;
                    }
                    let m = [
                        p[0] + dir * 0.5 * h * v1[0] / n1,
                        p[1] + dir * 0.5 * h * v1[1] / n1,
                    ];
                    let Some(v2) = velocity(m) else { break };
                    let n2 = v2[0].hypot(v2[1]);
                    if !(n2 > 0.0) {
                        break;
                    }
                    p = [p[0] + dir * h * v2[0] / n2, p[1] + dir * h * v2[1] / n2];
                    if !inside(p) || cell(p).is_none_or(|c| taken[c]) {
                        break;
                    }
                    half.push(p);
                    if step > 20 && (p[0] - s[0]).hypot(p[1] - s[1]) < h {
                        half.push(s);
                        closed = true;
                        break;
                    }
                }
                halves.push(half);
            }
            // Backward half reversed, the seed, the forward half: along the flow.
            let mut line: Vec<[f64; 2]> = halves[1].iter().rev().copied().collect();
            line.push(s);
            line.extend_from_slice(&halves[0]);
            if line.len() >= 8 {
                for p in &line {
                    if let Some(c) = cell(*p) {
                        taken[c] = true;
                    }
                }
                lines.push(line);
            }
        }
    }
    lines
}

/// The flow picture (seed fig. 9 style): uₓ colour map (diverging about 0, µm/s) over
/// `window` (m), streamlines, the particle filled grey. `velocity(x)` gives the fluid
/// velocity (m/s) at a point, `None` outside the fluid.
pub fn flow_field_picture(
    png: &Path,
    title: &str,
    window: [f64; 4],
    velocity: &dyn Fn([f64; 2]) -> Option<[f64; 2]>,
    particle: &[[f64; 2]],
) -> Result<(), String> {
    let mut pic = FieldPicture::sample(title, window, &|x| velocity(x).map(|v| v[0] * 1e6));
    pic.signed = true;
    pic.map = style::COOLWARM;
    pic.bar_label = "uₓ (µm/s)".into();
    let scale = pic.range()[1] * 1e-6;
    pic.lines = streamlines(window, velocity, scale);
    pic.particle = particle.to_vec();
    pic.caption = "colour: uₓ; lines: streamlines (in the channel frame)".into();
    pic.write(png)
}

/// The flow picture of a solver's P2 velocity (m/s per node of `mesh`, coordinates m): as
/// [`flow_field_picture`], sampled by [`rasterise`] and with streamlines traced in the
/// sampled grid, so its cost does not depend on point searches.
pub fn flow_field_picture_nodal(
    png: &Path,
    title: &str,
    window: [f64; 4],
    mesh: &TriMesh,
    velocity: &[[f64; 2]],
    particle: &[[f64; 2]],
) -> Result<(), String> {
    let t0 = std::time::Instant::now();
    let grid = PixelGrid::for_window(window);
    let flat: Vec<f64> = velocity.iter().flat_map(|v| [v[0], v[1]]).collect();
    let uv = rasterise(mesh, &flat, 2, grid);
    let sampled = t0.elapsed().as_secs_f64();
    let ux: Vec<f64> = uv.chunks_exact(2).map(|c| c[0] * 1e6).collect();
    let mut pic = FieldPicture::from_grid(title, grid, ux);
    pic.signed = true;
    pic.map = style::COOLWARM;
    pic.bar_label = "uₓ (µm/s)".into();
    let scale = pic.range()[1] * 1e-6;
    pic.lines = streamlines(window, &|p| grid_vector_at(grid, &uv, p), scale);
    let traced = t0.elapsed().as_secs_f64();
    pic.particle = particle.to_vec();
    pic.caption = "colour: uₓ; lines: streamlines (in the channel frame)".into();
    pic.write(png)?;
    tracing::debug!(
        pixels = grid.nx * grid.ny,
        elements = mesh.elements.len(),
        sample_s = sampled,
        streamlines_s = traced - sampled,
        draw_s = t0.elapsed().as_secs_f64() - traced,
        "flow picture {}",
        png.display()
    );
    Ok(())
}

/// A non-negative P2 nodal scalar (one value per node of `mesh`) as
/// [`scalar_field_picture`], sampled by [`rasterise`].
#[allow(clippy::too_many_arguments)]
pub fn scalar_field_picture_nodal(
    png: &Path,
    title: &str,
    bar_label: &str,
    caption: &str,
    window: [f64; 4],
    mesh: &TriMesh,
    value: &[f64],
    particle: &[[f64; 2]],
    arrows: &[([f64; 2], [f64; 2])],
) -> Result<(), String> {
    let grid = PixelGrid::for_window(window);
    let mut pic = FieldPicture::from_grid(title, grid, rasterise(mesh, value, 1, grid));
    pic.map = style::VIRIDIS;
    pic.bar_label = bar_label.into();
    pic.particle = particle.to_vec();
    pic.arrows = arrows.to_vec();
    pic.caption = caption.into();
    pic.write(png)
}

/// A non-negative scalar field (sequential colour map from 0 to its maximum) over `window`
/// (m), the particle filled grey, arrows (base m, vector in any unit) with the longest 6 % of
/// the window width.
#[allow(clippy::too_many_arguments)]
pub fn scalar_field_picture(
    png: &Path,
    title: &str,
    bar_label: &str,
    caption: &str,
    window: [f64; 4],
    value: &dyn Fn([f64; 2]) -> Option<f64>,
    particle: &[[f64; 2]],
    arrows: &[([f64; 2], [f64; 2])],
) -> Result<(), String> {
    let mut pic = FieldPicture::sample(title, window, value);
    pic.map = style::VIRIDIS;
    pic.bar_label = bar_label.into();
    pic.particle = particle.to_vec();
    pic.arrows = arrows.to_vec();
    pic.caption = caption.into();
    pic.write(png)
}
