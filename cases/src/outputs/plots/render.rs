//! Writing one picture twice (PNG and SVG twin) and reading a PNG back: what [`super::charts`]
//! and [`super::fields`] draw through.

use super::style;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Something drawable on any plotters backend.
pub(crate) trait Draw {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

pub(crate) fn de<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing failed: {e:?}")
}

/// The axes of a picture of the channel, in µm (x along it, y across), without a grid: the
/// outline pictures ([`super::charts`]) and the field pictures ([`super::fields`]) share them;
/// `y_labels` ticks across.
pub(crate) fn micron_axes<DB: DrawingBackend>(
    cc: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    y_labels: usize,
) -> Result<(), String> {
    let f = |v: &f64| style::tick_label(*v);
    cc.configure_mesh()
        .disable_mesh()
        .axis_style(style::BLACK)
        .x_desc("x (µm)")
        .y_desc("y (µm)")
        .label_style((style::FONT, style::TICK_PX))
        .axis_desc_style((style::FONT, style::LABEL_PX))
        .x_labels(9)
        .y_labels(y_labels)
        .x_label_formatter(&f)
        .y_label_formatter(&f)
        .draw()
        .map_err(de)
}

/// The SVG twin of a picture path (`x.png` → `x.svg`).
pub fn svg_path(png: &Path) -> PathBuf {
    png.with_extension("svg")
}

/// Draws `pic` at `size` pixels into `png` and its SVG twin, each written atomically.
pub(crate) fn render<P: Draw>(png: &Path, size: (u32, u32), pic: &P) -> Result<(), String> {
    style::ensure_font();
    let t0 = std::time::Instant::now();
    let (w, h) = size;
    let mut buf = vec![255u8; (w as usize) * (h as usize) * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&style::WHITE).map_err(de)?;
        pic.draw(&root)?;
        root.present().map_err(de)?;
    }
    let drawn = t0.elapsed().as_secs_f64();
    let bytes = encode_png(&buf, w, h).map_err(|e| format!("{}: {e}", png.display()))?;
    crate::outputs::files::atomic_write(png, &bytes)?;
    let encoded = t0.elapsed().as_secs_f64();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&style::WHITE).map_err(de)?;
        pic.draw(&root)?;
        root.present().map_err(de)?;
    }
    crate::outputs::files::atomic_write(&svg_path(png), svg.as_bytes())?;
    tracing::debug!(
        png_draw_s = drawn,
        png_encode_s = encoded - drawn,
        svg_s = t0.elapsed().as_secs_f64() - encoded,
        svg_bytes = svg.len(),
        "rendered {}",
        png.display()
    );
    Ok(())
}

/// PNG bytes of an RGB buffer.
pub fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| e.to_string())?;
        wr.write_image_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Checks that `png` is a decodable PNG and its SVG twin a complete SVG document; returns
/// the PNG's size (for tests and `ekfsi` self-checks).
pub fn check_picture(png: &Path) -> Result<(u32, u32), String> {
    let f = std::fs::File::open(png).map_err(|e| format!("{}: {e}", png.display()))?;
    let dec = png::Decoder::new(std::io::BufReader::new(f));
    let mut r = dec
        .read_info()
        .map_err(|e| format!("{}: not a PNG ({e})", png.display()))?;
    let size = r
        .output_buffer_size()
        .ok_or_else(|| format!("{}: PNG frame too large to decode", png.display()))?;
    let mut buf = vec![0; size];
    let info = r
        .next_frame(&mut buf)
        .map_err(|e| format!("{}: unreadable PNG ({e})", png.display()))?;
    let svg = std::fs::read_to_string(svg_path(png))
        .map_err(|e| format!("{}: {e}", svg_path(png).display()))?;
    if !(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>")) {
        return Err(format!(
            "{}: not a complete SVG document",
            svg_path(png).display()
        ));
    }
    Ok((info.width, info.height))
}
