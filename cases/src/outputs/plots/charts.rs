//! Charts (curves and markers on linear or log axes, with an optional right-hand twin axis)
//! and channel views (particle outlines between the walls, equal scales), alone or as the
//! panels of one figure. Legends sit in a strip right of the panels, so they never cover data.

use super::render::{de, micron_axes, render, Draw};
use super::style::{self, colour, BLACK, FONT, GREY, GRID, WHITE};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One outline to draw: label (e.g. "t = 8 ms") and boundary points in m.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LabelledOutline {
    pub label: String,
    pub points: Vec<[f64; 2]>,
}

/// An axis: label with its unit, log or linear, optional fixed range (plot units).
#[derive(Clone, Debug, Default)]
pub struct Axis {
    pub label: String,
    pub log: bool,
    pub range: Option<[f64; 2]>,
}

impl Axis {
    pub fn linear(label: &str) -> Self {
        Axis {
            label: label.into(),
            ..Default::default()
        }
    }
    pub fn log(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: true,
            range: None,
        }
    }
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some([lo, hi]);
        self
    }
}

/// Marker shape of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Marker {
    #[default]
    None,
    Circle,
    Square,
    Triangle,
}

/// One series: label, points (x, y) in plot units, line and marker style, which y axis.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub label: String,
    pub points: Vec<[f64; 2]>,
    pub line: bool,
    pub dashed: bool,
    pub marker: Marker,
    /// Drawn against the right-hand axis ([`Chart::y2`]).
    pub secondary: bool,
    /// Palette index (default: the series' position).
    pub colour: Option<usize>,
}

impl Series {
    /// A solid line.
    pub fn line(label: &str, points: Vec<[f64; 2]>) -> Self {
        Series {
            label: label.into(),
            points,
            line: true,
            ..Default::default()
        }
    }
    /// A solid line with markers.
    pub fn line_markers(label: &str, points: Vec<[f64; 2]>, marker: Marker) -> Self {
        Series {
            marker,
            ..Series::line(label, points)
        }
    }
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
    pub fn on_right(mut self) -> Self {
        self.secondary = true;
        self
    }
    pub fn colour(mut self, k: usize) -> Self {
        self.colour = Some(k);
        self
    }
}

/// A chart: title, axes, series; `notes` are lines written under the chart (e.g. members
/// left out of a figure and why).
#[derive(Clone, Debug, Default)]
pub struct Chart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub y2: Option<Axis>,
    pub series: Vec<Series>,
    pub notes: Vec<String>,
}

/// Outlines in the channel window `x_range` (m) × [−height/2, height/2], walls drawn, equal
/// scales; x is widened to the panel's aspect ratio about the centre of `x_range`.
#[derive(Clone, Debug, Default)]
pub struct OutlineView {
    pub title: String,
    pub outlines: Vec<LabelledOutline>,
    pub x_range: [f64; 2],
    pub height: f64,
    /// Palette index of each outline (default: its position), so that the same time has the
    /// same colour in every panel of a figure.
    pub colours: Vec<usize>,
    pub notes: Vec<String>,
    /// Crop y to the outlines (±1.3 × their largest |y|) when the channel is more than 1.6
    /// times as high: a small particle in a wide channel is then drawn large enough to read
    /// its shape; the walls are left out of the view ([`OutlineView::crops`] says when).
    pub crop: bool,
}

impl OutlineView {
    /// Largest |y| of the outlines, m.
    fn y_extent(&self) -> f64 {
        self.outlines
            .iter()
            .flat_map(|o| o.points.iter())
            .map(|p| p[1].abs())
            .fold(0.0, f64::max)
    }
    /// Whether the view is cropped (walls outside it).
    pub fn crops(&self) -> bool {
        let ymax = self.y_extent();
        self.crop && ymax > 0.0 && 0.5 * self.height > 1.6 * ymax
    }
}

/// A panel of a figure.
#[derive(Clone, Debug)]
pub enum Panel {
    Chart(Chart),
    Outlines(OutlineView),
    /// An empty slot with a message (a member that failed or was truncated: never drawn as data).
    Missing {
        title: String,
        why: String,
    },
}

/// A figure: panels in a grid of `columns`, one legend strip on the right. With
/// `shared_legend`, the legend is the first panel's (figures whose panels share their series,
/// e.g. the same output times in every panel).
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub columns: usize,
    pub panel_size: (u32, u32),
    pub shared_legend: bool,
    pub notes: Vec<String>,
}

/// One legend entry: label, colour, dashed, marker.
#[derive(Clone, Debug)]
struct Entry {
    label: String,
    colour: RGBColor,
    dashed: bool,
    line: bool,
    marker: Marker,
}

fn entries(panel: &Panel) -> Vec<Entry> {
    match panel {
        Panel::Chart(c) => c
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.label.is_empty())
            .map(|(k, s)| Entry {
                label: if s.secondary && c.y2.is_some() {
                    format!("{} (right axis)", s.label)
                } else {
                    s.label.clone()
                },
                colour: colour(s.colour.unwrap_or(k)),
                dashed: s.dashed,
                line: s.line,
                marker: s.marker,
            })
            .collect(),
        Panel::Outlines(v) => v
            .outlines
            .iter()
            .enumerate()
            .map(|(k, o)| Entry {
                label: o.label.clone(),
                colour: colour(v.colours.get(k).copied().unwrap_or(k)),
                dashed: false,
                line: true,
                marker: Marker::None,
            })
            .collect(),
        Panel::Missing { .. } => Vec::new(),
    }
}

/// Legend strip width (pixels) for the entries.
fn legend_width(e: &[Entry]) -> u32 {
    if e.is_empty() {
        return 0;
    }
    let chars = e.iter().map(|e| e.label.chars().count()).max().unwrap_or(0) as u32;
    (chars * style::LEGEND_PX * 56 / 100 + 64).clamp(120, 360)
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    e: &[Entry],
    top: i32,
) -> Result<(), String> {
    let font = (FONT, style::LEGEND_PX).into_font().color(&BLACK);
    let row = style::LEGEND_PX as i32 + 9;
    let (w, _) = area.dim_in_pixel();
    let h = row * e.len() as i32 + 10;
    area.draw(&Rectangle::new(
        [(4, top), (w as i32 - 6, top + h)],
        ShapeStyle::from(&GREY).stroke_width(1),
    ))
    .map_err(de)?;
    for (k, en) in e.iter().enumerate() {
        let y = top + 5 + row * k as i32 + row / 2;
        let st = ShapeStyle::from(&en.colour).stroke_width(style::LINE_PX);
        if en.line {
            if en.dashed {
                for s in [(12, 20), (25, 33)] {
                    area.draw(&PathElement::new(vec![(s.0, y), (s.1, y)], st))
                        .map_err(de)?;
                }
            } else {
                area.draw(&PathElement::new(vec![(12, y), (36, y)], st))
                    .map_err(de)?;
            }
        }
        draw_marker_px(area, en.marker, (24, y), en.colour)?;
        area.draw(&Text::new(
            en.label.clone(),
            (44, y - style::LEGEND_PX as i32 / 2 - 1),
            font.clone(),
        ))
        .map_err(de)?;
    }
    Ok(())
}

fn draw_marker_px<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    m: Marker,
    c: (i32, i32),
    col: RGBColor,
) -> Result<(), String> {
    let r = style::MARKER_PX as i32;
    let st = ShapeStyle::from(&col).filled();
    match m {
        Marker::None => Ok(()),
        Marker::Circle => area.draw(&Circle::new(c, r, st)).map_err(de),
        Marker::Square => area
            .draw(&Rectangle::new(
                [(c.0 - r, c.1 - r), (c.0 + r, c.1 + r)],
                st,
            ))
            .map_err(de),
        Marker::Triangle => area.draw(&TriangleMarker::new(c, r + 1, st)).map_err(de),
    }
}

/// Range of the values `v` (plot units) padded by 5 % (log axes: by a factor), or `fixed`.
fn axis_range(v: &[f64], log: bool, fixed: Option<[f64; 2]>) -> [f64; 2] {
    if let Some(r) = fixed {
        return r;
    }
    let v: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| x.is_finite() && (!log || *x > 0.0))
        .collect();
    if v.is_empty() {
        return if log { [0.1, 10.0] } else { [0.0, 1.0] };
    }
    let lo = v.iter().copied().fold(f64::MAX, f64::min);
    let hi = v.iter().copied().fold(f64::MIN, f64::max);
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let (a, b) = if b - a < 1e-9 {
            (a - 0.5, b + 0.5)
        } else {
            (a, b)
        };
        let p = 0.06 * (b - a);
        [10f64.powf(a - p), 10f64.powf(b + p)]
    } else {
        // A span below 0.1 % of the values' magnitude is round-off about a constant (θ = 90°
        // of a symmetric run): show it as flat rather than as ticks that all read the same.
        let mag = lo.abs().max(hi.abs());
        let (lo, hi) = if hi - lo < 1e-3 * mag {
            let mid = 0.5 * (lo + hi);
            (mid - 5e-4 * mag, mid + 5e-4 * mag)
        } else {
            (lo, hi)
        };
        let w = if hi > lo {
            hi - lo
        } else {
            lo.abs().max(1.0) * 0.1
        };
        [lo - 0.06 * w, hi + 0.06 * w]
    }
}

impl Draw for Chart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = entries(&Panel::Chart(self.clone()));
        let lw = legend_width(&e);
        let (w, _) = area.dim_in_pixel();
        let (plot, legend) = area.split_horizontally(w.saturating_sub(lw));
        draw_chart_panel(&plot, self)?;
        if !e.is_empty() {
            draw_legend(&legend, &e, 40)?;
        }
        Ok(())
    }
}

/// Draws a chart (no legend) into `area`.
fn draw_chart_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &Chart,
) -> Result<(), String> {
    let has2 = c.y2.is_some();
    let coords = |keep: &dyn Fn(&Series) -> bool, j: usize| -> Vec<f64> {
        c.series
            .iter()
            .filter(|s| keep(s))
            .flat_map(|s| s.points.iter().map(move |p| p[j]))
            .collect()
    };
    let xs = coords(&|_| true, 0);
    let ys = coords(&|s| !(s.secondary && has2), 1);
    let y2s = coords(&|s| s.secondary && has2, 1);
    let xr = axis_range(&xs, c.x.log, c.x.range);
    let yr = axis_range(&ys, c.y.log, c.y.range);
    let y2 = c.y2.clone().unwrap_or_default();
    let y2r = axis_range(&y2s, y2.log, y2.range);
    let lin = |r: [f64; 2]| -> RangedCoordf64 { (r[0]..r[1]).into() };
    let lg = |r: [f64; 2]| -> LogCoord<f64> { (r[0]..r[1]).log_scale().into() };
    macro_rules! go {
        ($x:expr, $y:expr, $y2:expr) => {
            draw_xy(area, c, || $x, $y, $y2)
        };
    }
    match (c.x.log, c.y.log, y2.log) {
        (false, false, false) => go!(lin(xr), lin(yr), lin(y2r)),
        (false, true, false) => go!(lin(xr), lg(yr), lin(y2r)),
        (true, false, false) => go!(lg(xr), lin(yr), lin(y2r)),
        (true, true, false) => go!(lg(xr), lg(yr), lin(y2r)),
        (false, false, true) => go!(lin(xr), lin(yr), lg(y2r)),
        (false, true, true) => go!(lin(xr), lg(yr), lg(y2r)),
        (true, false, true) => go!(lg(xr), lin(yr), lg(y2r)),
        (true, true, true) => go!(lg(xr), lg(yr), lg(y2r)),
    }
}

fn fmt_for(log: bool) -> fn(&f64) -> String {
    if log {
        |v: &f64| style::log_tick_label(*v)
    } else {
        |v: &f64| style::tick_label(*v)
    }
}

fn draw_xy<DB, X, Y, Y2, MX>(
    area: &DrawingArea<DB, Shift>,
    c: &Chart,
    mk_x: MX,
    y: Y,
    y2: Y2,
) -> Result<(), String>
where
    DB: DrawingBackend,
    MX: Fn() -> X,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y2: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let notes_h = notes_height(&c.notes);
    let (w, h) = area.dim_in_pixel();
    let (area, notes) = area.split_vertically(h.saturating_sub(notes_h));
    let _ = w;
    let mut cc = ChartBuilder::on(&area)
        .caption(style::pretty(&c.title), (FONT, style::TITLE_PX))
        .margin(12)
        .x_label_area_size(52)
        .y_label_area_size(78)
        .right_y_label_area_size(if c.y2.is_some() { 78 } else { 0 })
        .build_cartesian_2d(mk_x(), y)
        .map_err(de)?
        .set_secondary_coord(mk_x(), y2);
    let fx = fmt_for(c.x.log);
    let fy = fmt_for(c.y.log);
    cc.configure_mesh()
        .bold_line_style(GRID)
        .light_line_style(WHITE)
        .axis_style(BLACK)
        .x_desc(c.x.label.as_str())
        .y_desc(c.y.label.as_str())
        .label_style((FONT, style::TICK_PX))
        .axis_desc_style((FONT, style::LABEL_PX))
        .x_labels(8)
        .y_labels(7)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()
        .map_err(de)?;
    if let Some(a2) = &c.y2 {
        let f2 = fmt_for(a2.log);
        cc.configure_secondary_axes()
            .axis_style(BLACK)
            .y_desc(a2.label.as_str())
            .label_style((FONT, style::TICK_PX))
            .axis_desc_style((FONT, style::LABEL_PX))
            .y_labels(7)
            .y_label_formatter(&f2)
            .draw()
            .map_err(de)?;
    }
    for (k, s) in c.series.iter().enumerate() {
        let col = colour(s.colour.unwrap_or(k));
        let st = ShapeStyle::from(&col).stroke_width(style::LINE_PX);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| (p[0], p[1]))
            .collect();
        let on_right = s.secondary && c.y2.is_some();
        macro_rules! series {
            ($draw:ident) => {{
                if s.line && pts.len() >= 2 {
                    if s.dashed {
                        cc.$draw(DashedLineSeries::new(pts.iter().copied(), 9, 6, st))
                            .map_err(de)?;
                    } else {
                        cc.$draw(LineSeries::new(pts.iter().copied(), st))
                            .map_err(de)?;
                    }
                }
                let r = style::MARKER_PX as i32;
                let fill = ShapeStyle::from(&col).filled();
                match s.marker {
                    Marker::None => {}
                    Marker::Circle => {
                        cc.$draw(pts.iter().map(|&p| Circle::new(p, r, fill)))
                            .map_err(de)?;
                    }
                    Marker::Square => {
                        cc.$draw(pts.iter().map(|&p| {
                            EmptyElement::at(p) + Rectangle::new([(-r, -r), (r, r)], fill)
                        }))
                        .map_err(de)?;
                    }
                    Marker::Triangle => {
                        cc.$draw(pts.iter().map(|&p| TriangleMarker::new(p, r + 1, fill)))
                            .map_err(de)?;
                    }
                }
            }};
        }
        if on_right {
            series!(draw_secondary_series);
        } else {
            series!(draw_series);
        }
    }
    draw_notes(&notes, &c.notes)
}

fn notes_height(notes: &[String]) -> u32 {
    if notes.is_empty() {
        0
    } else {
        6 + notes.len() as u32 * (style::NOTE_PX + 5)
    }
}

fn draw_notes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    notes: &[String],
) -> Result<(), String> {
    let font = (FONT, style::NOTE_PX).into_font().color(&BLACK);
    for (k, n) in notes.iter().enumerate() {
        area.draw(&Text::new(
            n.clone(),
            (14, 3 + k as i32 * (style::NOTE_PX as i32 + 5)),
            font.clone(),
        ))
        .map_err(de)?;
    }
    Ok(())
}

/// Draws outlines in the channel (no legend) into `area`.
fn draw_outline_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    v: &OutlineView,
) -> Result<(), String> {
    let um = 1e6;
    let (_, h) = area.dim_in_pixel();
    let (area, notes) = area.split_vertically(h.saturating_sub(notes_height(&v.notes)));
    let titled = area
        .titled(&style::pretty(&v.title), (FONT, style::TITLE_PX))
        .map_err(de)?;
    let (m, xl, yl) = (10u32, 46u32, 66u32);
    let (aw, ah) = titled.dim_in_pixel();
    let pw = aw.saturating_sub(2 * m + yl + 10).max(10) as f64;
    let ph = ah.saturating_sub(2 * m + xl).max(10) as f64;
    let hh = 0.5 * v.height * um;
    let half_h = if v.crops() {
        1.3 * v.y_extent() * um
    } else {
        hh * 1.04
    };
    let (y0, y1) = (-half_h, half_h);
    let mid = 0.5 * (v.x_range[0] + v.x_range[1]) * um;
    let half = (0.5 * (v.x_range[1] - v.x_range[0]) * um).max(0.5 * (y1 - y0) * pw / ph);
    // Equal scales: if the requested range is wider than the aspect allows, shrink y instead.
    let (y0, y1) = if half > 0.5 * (y1 - y0) * pw / ph + 1e-9 {
        let hy = half * ph / pw;
        (-hy, hy)
    } else {
        (y0, y1)
    };
    let mut cc = ChartBuilder::on(&titled)
        .margin(m)
        .margin_right(m + 10)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(mid - half..mid + half, y0..y1)
        .map_err(de)?;
    micron_axes(&mut cc, 5)?;
    // Walls: grey bands outside ±d/2, where they lie in the view.
    if y1 > hh {
        for s in [1.0, -1.0] {
            cc.draw_series(std::iter::once(Rectangle::new(
                [(mid - half, s * hh), (mid + half, s * y1)],
                ShapeStyle::from(&GREY).filled(),
            )))
            .map_err(de)?;
        }
    }
    for (k, o) in v.outlines.iter().enumerate() {
        let col = colour(v.colours.get(k).copied().unwrap_or(k));
        let mut pts: Vec<(f64, f64)> = o.points.iter().map(|p| (p[0] * um, p[1] * um)).collect();
        if let Some(&p) = pts.first() {
            pts.push(p);
        }
        cc.draw_series(std::iter::once(PathElement::new(
            pts,
            ShapeStyle::from(&col).stroke_width(style::LINE_PX),
        )))
        .map_err(de)?;
    }
    draw_notes(&notes, &v.notes)
}

fn draw_missing<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    why: &str,
) -> Result<(), String> {
    let titled = area
        .titled(&style::pretty(title), (FONT, style::TITLE_PX))
        .map_err(de)?;
    let (w, h) = titled.dim_in_pixel();
    titled
        .draw(&Rectangle::new(
            [(20, 10), (w as i32 - 20, h as i32 - 20)],
            ShapeStyle::from(&GREY).stroke_width(1),
        ))
        .map_err(de)?;
    titled
        .draw(&Text::new(
            format!("not drawn: {why}"),
            (40, h as i32 / 2 - 8),
            (FONT, style::LABEL_PX).into_font().color(&BLACK),
        ))
        .map_err(de)
}

impl Draw for OutlineView {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = entries(&Panel::Outlines(self.clone()));
        let lw = legend_width(&e);
        let (w, _) = area.dim_in_pixel();
        let (plot, legend) = area.split_horizontally(w.saturating_sub(lw));
        draw_outline_panel(&plot, self)?;
        draw_legend(&legend, &e, 40)
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    match p {
        Panel::Chart(c) => draw_chart_panel(area, c),
        Panel::Outlines(v) => draw_outline_panel(area, v),
        Panel::Missing { title, why } => draw_missing(area, title, why),
    }
}

impl Figure {
    fn legend(&self) -> Vec<Entry> {
        if self.shared_legend {
            self.panels
                .iter()
                .map(entries)
                .max_by_key(|e| e.len())
                .unwrap_or_default()
        } else {
            Vec::new()
        }
    }
    fn layout(&self) -> (u32, u32, u32, u32, u32) {
        let cols = self.columns.max(1) as u32;
        let rows = (self.panels.len() as u32).div_ceil(cols).max(1);
        let lw = legend_width(&self.legend());
        let title_h = if self.title.is_empty() { 0 } else { 40 };
        let w = cols * self.panel_size.0 + lw;
        let h = title_h + rows * self.panel_size.1 + notes_height(&self.notes);
        (w, h, lw, title_h, rows)
    }
    /// Picture size (pixels).
    pub fn size(&self) -> (u32, u32) {
        let (w, h, ..) = self.layout();
        (w, h)
    }
}

impl Draw for Figure {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (w, h, lw, title_h, rows) = self.layout();
        let (top, rest) = area.split_vertically(title_h);
        if title_h > 0 {
            top.draw(&Text::new(
                style::pretty(&self.title),
                (16, 10),
                (FONT, style::TITLE_PX + 2).into_font().color(&BLACK),
            ))
            .map_err(de)?;
        }
        let (grid, notes) = rest.split_vertically(h - title_h - notes_height(&self.notes));
        let (panels, legend) = grid.split_horizontally(w - lw);
        let cells = panels.split_evenly((rows as usize, self.columns.max(1)));
        for (p, cell) in self.panels.iter().zip(&cells) {
            if self.shared_legend {
                draw_panel(cell, p)?;
            } else {
                let e = entries(p);
                let (cw, _) = cell.dim_in_pixel();
                let elw = legend_width(&e).min(cw / 3);
                let (pa, la) = cell.split_horizontally(cw - elw);
                draw_panel(&pa, p)?;
                if !e.is_empty() {
                    draw_legend(&la, &e, 40)?;
                }
            }
        }
        let e = self.legend();
        if !e.is_empty() {
            draw_legend(&legend, &e, 40)?;
        }
        draw_notes(&notes, &self.notes)
    }
}

/// Draws a figure into `png` and its SVG twin.
pub fn draw_figure(png: &Path, fig: &Figure) -> Result<(), String> {
    if fig.panels.is_empty() {
        return Err(format!("{}: a figure without panels", png.display()));
    }
    render(png, fig.size(), fig)
}

/// Draws one chart into `png` and its SVG twin ([`style::SINGLE`] size plus its legend).
pub fn curves_picture(png: &Path, chart: &Chart) -> Result<(), String> {
    let any = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .any(|p| p[0].is_finite() && p[1].is_finite());
    if !any {
        return Err(format!("{}: no finite data to plot", png.display()));
    }
    let lw = legend_width(&entries(&Panel::Chart(chart.clone())));
    let h = style::SINGLE.1 + notes_height(&chart.notes);
    render(png, (style::SINGLE.0 + lw, h), chart)
}

/// Draws outlines in the channel into `png` and its SVG twin.
pub fn outlines_picture(
    png: &Path,
    title: &str,
    outlines: &[LabelledOutline],
    x_range: [f64; 2],
    height: f64,
) -> Result<(), String> {
    let mut v = OutlineView {
        title: title.into(),
        outlines: outlines.to_vec(),
        x_range,
        height,
        colours: Vec::new(),
        notes: Vec::new(),
        crop: true,
    };
    if v.crops() {
        v.notes.push(format!(
            "equal scales; the channel walls at y = ±{} µm lie outside the view",
            style::tick_label(0.5 * height * 1e6)
        ));
    }
    let lw = legend_width(&entries(&Panel::Outlines(v.clone())));
    render(png, (1000 + lw, 520), &v)
}
