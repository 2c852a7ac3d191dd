//! A small rasteriser: RGB canvas, anti-aliasing-free thick lines, filled polygons, a 5×7 bitmap
//! font, colour maps, and axes with tick labels; PNG output through the `png` crate.
//!
//! Pixel (0, 0) is the top-left corner; [`Axes`] maps data coordinates to pixels.

use std::path::Path;

/// RGB colour.
pub type Rgb = [u8; 3];

pub const BLACK: Rgb = [0, 0, 0];
pub const WHITE: Rgb = [255, 255, 255];
pub const GREY: Rgb = [150, 150, 150];
pub const LIGHT_GREY: Rgb = [225, 225, 225];

/// A qualitative palette for curves and outlines.
pub const PALETTE: [Rgb; 8] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

/// An RGB image.
#[derive(Clone, Debug)]
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Rgb>,
}

impl Canvas {
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        Canvas {
            width,
            height,
            pixels: vec![background; width * height],
        }
    }

    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = c;
        }
    }

    pub fn get(&self, x: usize, y: usize) -> Rgb {
        self.pixels[y * self.width + x]
    }

    /// Filled disc of radius `r` pixels.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// Line of `width` pixels from (x0, y0) to (x1, y1).
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: f64, c: Rgb) {
        if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
            return;
        }
        let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        let r = 0.5 * width;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            if r <= 0.6 {
                self.set(x.round() as i64, y.round() as i64, c);
            } else {
                self.disc(x, y, r, c);
            }
        }
    }

    /// Open polyline.
    pub fn polyline(&mut self, pts: &[[f64; 2]], width: f64, c: Rgb) {
        for w in pts.windows(2) {
            self.line(w[0][0], w[0][1], w[1][0], w[1][1], width, c);
        }
    }

    /// Closed polygon outline.
    pub fn polygon_outline(&mut self, pts: &[[f64; 2]], width: f64, c: Rgb) {
        self.polyline(pts, width, c);
        if pts.len() > 2 {
            let (a, b) = (pts[pts.len() - 1], pts[0]);
            self.line(a[0], a[1], b[0], b[1], width, c);
        }
    }

    /// Filled polygon (even-odd scanline fill, pixel centres).
    pub fn fill_polygon(&mut self, pts: &[[f64; 2]], c: Rgb) {
        if pts.len() < 3 {
            return;
        }
        let ymin = pts
            .iter()
            .map(|p| p[1])
            .fold(f64::MAX, f64::min)
            .floor()
            .max(0.0) as i64;
        let ymax = pts
            .iter()
            .map(|p| p[1])
            .fold(f64::MIN, f64::max)
            .ceil()
            .min(self.height as f64) as i64;
        let mut xs = Vec::new();
        for y in ymin..ymax {
            let yc = y as f64 + 0.5;
            xs.clear();
            for i in 0..pts.len() {
                let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                if (a[1] <= yc && b[1] > yc) || (b[1] <= yc && a[1] > yc) {
                    xs.push(a[0] + (yc - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            xs.sort_by(|p, q| p.partial_cmp(q).unwrap_or(std::cmp::Ordering::Equal));
            for pair in xs.chunks(2) {
                if pair.len() == 2 {
                    let (x0, x1) = (
                        (pair[0] - 0.5).ceil() as i64,
                        (pair[1] - 0.5).floor() as i64,
                    );
                    for x in x0..=x1 {
                        self.set(x, y, c);
                    }
                }
            }
        }
    }

    /// Filled axis-aligned rectangle [x0, x1) × [y0, y1) in pixels.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0..y1 {
            for x in x0..x1 {
                self.set(x, y, c);
            }
        }
    }

    /// Draws `text` with the 5×7 font, top-left at (x, y), each font pixel `scale` pixels.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, c: Rgb) {
        let mut cx = x;
        for ch in text.chars() {
            let cols = glyph(ch);
            for (i, col) in cols.iter().enumerate() {
                for row in 0..7 {
                    if col >> row & 1 == 1 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.set(cx + i as i64 * scale + dx, y + row * scale + dy, c);
                            }
                        }
                    }
                }
            }
            cx += 6 * scale;
        }
    }

    /// Text drawn rotated by 90° counter-clockwise (reading bottom to top), bottom-left at (x, y).
    pub fn text_vertical(&mut self, x: i64, y: i64, text: &str, scale: i64, c: Rgb) {
        let mut cy = y;
        for ch in text.chars() {
            let cols = glyph(ch);
            for (i, col) in cols.iter().enumerate() {
                for row in 0..7 {
                    if col >> row & 1 == 1 {
                        for d1 in 0..scale {
                            for d2 in 0..scale {
                                self.set(x + row * scale + d1, cy - i as i64 * scale - d2, c);
                            }
                        }
                    }
                }
            }
            cy -= 6 * scale;
        }
    }

    /// Encodes as an 8-bit RGB PNG.
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().map_err(|e| e.to_string())?;
            let data: Vec<u8> = self.pixels.iter().flat_map(|p| p.iter().copied()).collect();
            w.write_image_data(&data).map_err(|e| e.to_string())?;
        }
        Ok(out)
    }

    /// Writes the PNG atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), String> {
        crate::output::atomic_write(path, &self.to_png()?)
    }
}

/// Width in pixels of `text` at `scale`.
pub fn text_width(text: &str, scale: i64) -> i64 {
    text.chars().count() as i64 * 6 * scale - scale
}

/// Column bitmaps (LSB = top row) of the 5×7 font; unknown characters draw as a box.
pub fn glyph(c: char) -> [u8; 5] {
    match c {
        ' ' => [0, 0, 0, 0, 0],
        '0' => [0x3E, 0x51, 0x49, 0x45, 0x3E],
        '1' => [0x00, 0x42, 0x7F, 0x40, 0x00],
        '2' => [0x42, 0x61, 0x51, 0x49, 0x46],
        '3' => [0x21, 0x41, 0x45, 0x4B, 0x31],
        '4' => [0x18, 0x14, 0x12, 0x7F, 0x10],
        '5' => [0x27, 0x45, 0x45, 0x45, 0x39],
        '6' => [0x3C, 0x4A, 0x49, 0x49, 0x30],
        '7' => [0x01, 0x71, 0x09, 0x05, 0x03],
        '8' => [0x36, 0x49, 0x49, 0x49, 0x36],
        '9' => [0x06, 0x49, 0x49, 0x29, 0x1E],
        'A' => [0x7E, 0x11, 0x11, 0x11, 0x7E],
        'B' => [0x7F, 0x49, 0x49, 0x49, 0x36],
        'C' => [0x3E, 0x41, 0x41, 0x41, 0x22],
        'D' => [0x7F, 0x41, 0x41, 0x22, 0x1C],
        'E' => [0x7F, 0x49, 0x49, 0x49, 0x41],
        'F' => [0x7F, 0x09, 0x09, 0x09, 0x01],
        'G' => [0x3E, 0x41, 0x49, 0x49, 0x7A],
        'H' => [0x7F, 0x08, 0x08, 0x08, 0x7F],
        'I' => [0x00, 0x41, 0x7F, 0x41, 0x00],
        'J' => [0x20, 0x40, 0x41, 0x3F, 0x01],
        'K' => [0x7F, 0x08, 0x14, 0x22, 0x41],
        'L' => [0x7F, 0x40, 0x40, 0x40, 0x40],
        'M' => [0x7F, 0x02, 0x0C, 0x02, 0x7F],
        'N' => [0x7F, 0x04, 0x08, 0x10, 0x7F],
        'O' => [0x3E, 0x41, 0x41, 0x41, 0x3E],
        'P' => [0x7F, 0x09, 0x09, 0x09, 0x06],
        'Q' => [0x3E, 0x41, 0x51, 0x21, 0x5E],
        'R' => [0x7F, 0x09, 0x19, 0x29, 0x46],
        'S' => [0x46, 0x49, 0x49, 0x49, 0x31],
        'T' => [0x01, 0x01, 0x7F, 0x01, 0x01],
        'U' => [0x3F, 0x40, 0x40, 0x40, 0x3F],
        'V' => [0x1F, 0x20, 0x40, 0x20, 0x1F],
        'W' => [0x3F, 0x40, 0x38, 0x40, 0x3F],
        'X' => [0x63, 0x14, 0x08, 0x14, 0x63],
        'Y' => [0x07, 0x08, 0x70, 0x08, 0x07],
        'Z' => [0x61, 0x51, 0x49, 0x45, 0x43],
        'a' => [0x20, 0x54, 0x54, 0x54, 0x78],
        'b' => [0x7F, 0x48, 0x44, 0x44, 0x38],
        'c' => [0x38, 0x44, 0x44, 0x44, 0x20],
        'd' => [0x38, 0x44, 0x44, 0x48, 0x7F],
        'e' => [0x38, 0x54, 0x54, 0x54, 0x18],
        'f' => [0x08, 0x7E, 0x09, 0x01, 0x02],
        'g' => [0x0C, 0x52, 0x52, 0x52, 0x3E],
        'h' => [0x7F, 0x08, 0x04, 0x04, 0x78],
        'i' => [0x00, 0x44, 0x7D, 0x40, 0x00],
        'j' => [0x20, 0x40, 0x44, 0x3D, 0x00],
        'k' => [0x7F, 0x10, 0x28, 0x44, 0x00],
        'l' => [0x00, 0x41, 0x7F, 0x40, 0x00],
        'm' => [0x7C, 0x04, 0x18, 0x04, 0x78],
        'n' => [0x7C, 0x08, 0x04, 0x04, 0x78],
        'o' => [0x38, 0x44, 0x44, 0x44, 0x38],
        'p' => [0x7C, 0x14, 0x14, 0x14, 0x08],
        'q' => [0x08, 0x14, 0x14, 0x18, 0x7C],
        'r' => [0x7C, 0x08, 0x04, 0x04, 0x08],
        's' => [0x48, 0x54, 0x54, 0x54, 0x20],
        't' => [0x04, 0x3F, 0x44, 0x40, 0x20],
        'u' => [0x3C, 0x40, 0x40, 0x20, 0x7C],
        'v' => [0x1C, 0x20, 0x40, 0x20, 0x1C],
        'w' => [0x3C, 0x40, 0x30, 0x40, 0x3C],
        'x' => [0x44, 0x28, 0x10, 0x28, 0x44],
        'y' => [0x0C, 0x50, 0x50, 0x50, 0x3C],
        'z' => [0x44, 0x64, 0x54, 0x4C, 0x44],
        '-' => [0x08, 0x08, 0x08, 0x08, 0x08],
        '+' => [0x08, 0x08, 0x3E, 0x08, 0x08],
        '.' => [0x00, 0x60, 0x60, 0x00, 0x00],
        ',' => [0x00, 0x50, 0x30, 0x00, 0x00],
        ':' => [0x00, 0x36, 0x36, 0x00, 0x00],
        ';' => [0x00, 0x56, 0x36, 0x00, 0x00],
        '=' => [0x14, 0x14, 0x14, 0x14, 0x14],
        '/' => [0x20, 0x10, 0x08, 0x04, 0x02],
        '(' => [0x00, 0x1C, 0x22, 0x41, 0x00],
        ')' => [0x00, 0x41, 0x22, 0x1C, 0x00],
        '[' => [0x00, 0x7F, 0x41, 0x41, 0x00],
        ']' => [0x00, 0x41, 0x41, 0x7F, 0x00],
        '_' => [0x40, 0x40, 0x40, 0x40, 0x40],
        '%' => [0x23, 0x13, 0x08, 0x64, 0x62],
        '|' => [0x00, 0x00, 0x7F, 0x00, 0x00],
        '*' => [0x14, 0x08, 0x3E, 0x08, 0x14],
        '^' => [0x04, 0x02, 0x01, 0x02, 0x04],
        '<' => [0x08, 0x14, 0x22, 0x41, 0x00],
        '>' => [0x00, 0x41, 0x22, 0x14, 0x08],
        '\'' => [0x00, 0x05, 0x03, 0x00, 0x00],
        'µ' => [0x7C, 0x20, 0x20, 0x10, 0x3C],
        'θ' => [0x3E, 0x49, 0x49, 0x49, 0x3E],
        _ => [0x7F, 0x41, 0x41, 0x41, 0x7F],
    }
}

/// A colour map: piecewise-linear through control colours at equal spacing.
#[derive(Clone, Copy, Debug)]
pub struct ColourMap {
    pub stops: &'static [Rgb],
}

/// Blue–white–red (diverging), for signed fields such as u_x.
pub const COOLWARM: ColourMap = ColourMap {
    stops: &[
        [59, 76, 192],
        [141, 176, 254],
        [221, 221, 221],
        [244, 154, 123],
        [180, 4, 38],
    ],
};
/// Dark blue → yellow (sequential), for magnitudes such as |E|.
pub const VIRIDIS: ColourMap = ColourMap {
    stops: &[
        [68, 1, 84],
        [59, 82, 139],
        [33, 145, 140],
        [94, 201, 98],
        [253, 231, 37],
    ],
};

impl ColourMap {
    /// Colour at `s` ∈ [0, 1] (clamped; non-finite gives grey).
    pub fn at(&self, s: f64) -> Rgb {
        if !s.is_finite() {
            return GREY;
        }
        let s = s.clamp(0.0, 1.0) * (self.stops.len() - 1) as f64;
        let i = (s.floor() as usize).min(self.stops.len() - 2);
        let f = s - i as f64;
        let (a, b) = (self.stops[i], self.stops[i + 1]);
        std::array::from_fn(|k| (a[k] as f64 + f * (b[k] as f64 - a[k] as f64)).round() as u8)
    }
}

/// "Nice" tick positions covering [lo, hi], about `target` of them.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Tick label: compact, no trailing zeros.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{v:.1e}")
    }
}

/// A plotting frame: data rectangle mapped onto a pixel rectangle.
#[derive(Clone, Copy, Debug)]
pub struct Axes {
    /// Pixel rectangle: left, top, right, bottom.
    pub px: [f64; 4],
    /// Data ranges: x_min, x_max, y_min, y_max.
    pub data: [f64; 4],
}

impl Axes {
    /// A frame inside a canvas with margins for tick labels and axis titles.
    pub fn new(canvas: &Canvas, data: [f64; 4]) -> Self {
        let (w, h) = (canvas.width as f64, canvas.height as f64);
        Axes {
            px: [80.0, 40.0, w - 30.0, h - 60.0],
            data,
        }
    }

    /// Same, but with x and y to the same scale (shrinking one pixel extent).
    pub fn new_equal(canvas: &Canvas, data: [f64; 4]) -> Self {
        let mut a = Axes::new(canvas, data);
        let (pw, ph) = (a.px[2] - a.px[0], a.px[3] - a.px[1]);
        let (dw, dh) = (data[1] - data[0], data[3] - data[2]);
        let s = (pw / dw).min(ph / dh);
        let (nw, nh) = (s * dw, s * dh);
        a.px[2] = a.px[0] + nw;
        let cy = 0.5 * (a.px[1] + a.px[3]);
        a.px[1] = cy - 0.5 * nh;
        a.px[3] = cy + 0.5 * nh;
        a
    }

    pub fn to_px(&self, p: [f64; 2]) -> [f64; 2] {
        let [l, t, r, b] = self.px;
        let [x0, x1, y0, y1] = self.data;
        [
            l + (p[0] - x0) / (x1 - x0) * (r - l),
            b - (p[1] - y0) / (y1 - y0) * (b - t),
        ]
    }

    pub fn to_data(&self, q: [f64; 2]) -> [f64; 2] {
        let [l, t, r, b] = self.px;
        let [x0, x1, y0, y1] = self.data;
        [
            x0 + (q[0] - l) / (r - l) * (x1 - x0),
            y0 + (b - q[1]) / (b - t) * (y1 - y0),
        ]
    }

    /// Frame, ticks with labels, axis titles.
    pub fn draw(&self, c: &mut Canvas, xlabel: &str, ylabel: &str, title: &str) {
        let [l, t, r, b] = self.px;
        for x in nice_ticks(self.data[0], self.data[1], 6) {
            let p = self.to_px([x, self.data[2]]);
            c.line(p[0], b, p[0], b + 5.0, 1.0, BLACK);
            let s = tick_label(x);
            c.text(
                p[0] as i64 - text_width(&s, 1) / 2,
                b as i64 + 9,
                &s,
                1,
                BLACK,
            );
        }
        for y in nice_ticks(self.data[2], self.data[3], 5) {
            let p = self.to_px([self.data[0], y]);
            c.line(l - 5.0, p[1], l, p[1], 1.0, BLACK);
            let s = tick_label(y);
            c.text(
                l as i64 - 9 - text_width(&s, 1),
                p[1] as i64 - 3,
                &s,
                1,
                BLACK,
            );
        }
        c.line(l, t, r, t, 1.0, BLACK);
        c.line(r, t, r, b, 1.0, BLACK);
        c.line(r, b, l, b, 1.0, BLACK);
        c.line(l, b, l, t, 1.0, BLACK);
        let xw = text_width(xlabel, 2);
        c.text(
            ((l + r) * 0.5) as i64 - xw / 2,
            b as i64 + 26,
            xlabel,
            2,
            BLACK,
        );
        let yw = text_width(ylabel, 2);
        c.text_vertical(8, ((t + b) * 0.5) as i64 + yw / 2, ylabel, 2, BLACK);
        let tw = text_width(title, 2);
        let tx = (((l + r) * 0.5) as i64 - tw / 2).clamp(4, (c.width as i64 - tw - 4).max(4));
        c.text(tx, 12, title, 2, BLACK);
    }

    /// Data polyline clipped to the frame (points outside are dropped segment-wise).
    pub fn polyline(&self, c: &mut Canvas, pts: &[[f64; 2]], width: f64, col: Rgb) {
        let inside = |p: &[f64; 2]| {
            p[0] >= self.data[0]
                && p[0] <= self.data[1]
                && p[1] >= self.data[2]
                && p[1] <= self.data[3]
        };
        for w in pts.windows(2) {
            if inside(&w[0]) && inside(&w[1]) {
                let (a, b) = (self.to_px(w[0]), self.to_px(w[1]));
                c.line(a[0], a[1], b[0], b[1], width, col);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filled_square_covers_its_pixels() {
        let mut c = Canvas::new(20, 20, WHITE);
        c.fill_polygon(&[[2.0, 2.0], [12.0, 2.0], [12.0, 12.0], [2.0, 12.0]], BLACK);
        let n = c.pixels.iter().filter(|p| **p == BLACK).count();
        assert_eq!(n, 100);
    }

    #[test]
    fn ticks_are_nice() {
        assert_eq!(
            nice_ticks(0.0, 1.0, 5),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = nice_ticks(-30.0, 30.0, 6);
        assert!(t.contains(&0.0) && t.contains(&-30.0));
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(-20.0), "-20");
    }

    #[test]
    fn png_round_trip_header() {
        let c = Canvas::new(7, 5, [1, 2, 3]);
        let bytes = c.to_png().unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (7, 5));
        assert_eq!(&buf[..3], &[1, 2, 3]);
    }

    #[test]
    fn colour_map_ends() {
        assert_eq!(COOLWARM.at(0.0), [59, 76, 192]);
        assert_eq!(COOLWARM.at(1.0), [180, 4, 38]);
        assert_eq!(COOLWARM.at(f64::NAN), GREY);
    }
}
