//! The pictures of ekfsi, drawn with plotters, every one written twice: `NAME.png` (bitmap,
//! anti-aliased text, lines drawn without anti-aliasing) and `NAME.svg` (vector text and lines; colour fields are embedded bitmaps).
//!
//! | module | what it draws |
//! |---|---|
//! | [`style`] | the one style sheet: font (DejaVu Sans, compiled in), sizes, palette, colour maps, tick labels |
//! | [`charts`] | line/marker charts on linear or log axes with an optional right (twin) axis; particle outlines in the channel; multi-panel figures with a legend beside the panels, never over data |
//! | [`fields`] | flow pictures (u_x colour map with streamlines) and scalar fields (|E| with DEP force arrows), each with a ticked colour bar |
//!
//! Inputs are SI; axes say their units (µm, ms, kV/m, µm/s). The data behind every picture are
//! written as CSV beside it by the caller, so anyone can redraw it.

pub mod charts;
pub mod fields;
pub mod style;

pub use charts::{
    curves_picture, draw_figure, outlines_picture, Axis, Chart, Figure, LabelledOutline, Marker,
    OutlineView, Panel, Series,
};
pub use fields::{
    flow_field_picture, flow_field_picture_nodal, rasterise, scalar_field_picture,
    scalar_field_picture_nodal, FieldPicture, PixelGrid,
};
pub use style::{time_label, ColourMap, COOLWARM, VIRIDIS};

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
    crate::output::atomic_write(png, &bytes)?;
    let encoded = t0.elapsed().as_secs_f64();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&style::WHITE).map_err(de)?;
        pic.draw(&root)?;
        root.present().map_err(de)?;
    }
    crate::output::atomic_write(&svg_path(png), svg.as_bytes())?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind of picture is written as a decodable PNG and a complete SVG: a chart on
    /// twin axes, one on log axes, outlines in the channel, a multi-panel figure with a
    /// member that is not drawn, a flow field and a scalar field with arrows.
    fn inside_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
        let mut inside = false;
        let n = poly.len();
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            if (a[1] > p[1]) != (b[1] > p[1])
                && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
            {
                inside = !inside;
            }
        }
        inside
    }

    #[test]
    fn every_picture_is_written_as_png_and_svg() {
        let dir = std::env::var_os("EKFSI_PLOTS_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| {
                std::env::temp_dir().join(format!("ekfsi-plots-{}", std::process::id()))
            });
        std::fs::create_dir_all(&dir).unwrap();
        let o = crate::shape::place(
            &crate::shape::capsule_outline(12e-6, 1e-6, 100),
            [-20e-6, 0.0],
            90.0,
        );
        let o2: Vec<[f64; 2]> = o.iter().map(|p| [p[0] + 10e-6, p[1]]).collect();
        let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.5).collect();
        let twin = Chart {
            title: "twin axes: θ (°) and bend".into(),
            x: Axis::linear("t (ms)"),
            y: Axis::linear("θ (°)"),
            y2: Some(Axis::linear("bend, D (–)")),
            series: vec![
                Series::line("θ", t.iter().map(|&x| [x, 90.0 - x]).collect()),
                Series::line("bend", t.iter().map(|&x| [x, 0.01 * x]).collect()).on_right(),
                Series::line("D", t.iter().map(|&x| [x, 0.02 * x.sqrt()]).collect())
                    .dashed()
                    .on_right(),
            ],
            notes: vec![],
        };
        curves_picture(&dir.join("twin.png"), &twin).unwrap();
        let log = Chart {
            title: "work–precision".into(),
            x: Axis::log("wall time (s)"),
            y: Axis::log("relative error (–)"),
            y2: None,
            series: vec![Series::line_markers(
                "Uₚ (order 2)",
                vec![[1.0, 1e-2], [4.0, 2.5e-3], [16.0, 6e-4]],
                Marker::Circle,
            )],
            notes: vec!["a note under the chart".into()],
        };
        curves_picture(&dir.join("log.png"), &log).unwrap();
        let lo = |label: &str, p: &Vec<[f64; 2]>| LabelledOutline {
            label: label.into(),
            points: p.clone(),
        };
        outlines_picture(
            &dir.join("outlines.png"),
            "outlines",
            &[lo("t = 0 ms", &o), lo("t = 12 ms", &o2)],
            [-50e-6, 50e-6],
            50e-6,
        )
        .unwrap();
        let view = OutlineView {
            title: "(a) G₀ = 25 Pa, with DEP".into(),
            outlines: vec![lo("t = 0 ms", &o), lo("t = 12 ms", &o2)],
            x_range: [-30e-6, 0.0],
            height: 50e-6,
            colours: vec![0, 1],
            notes: vec![],
            crop: true,
        };
        let fig = Figure {
            title: "Fig. 4: particle outlines, E = 10 kV/m".into(),
            panels: vec![
                Panel::Outlines(view.clone()),
                Panel::Missing {
                    title: "(d) G₀ = 25 Pa, without DEP".into(),
                    why: "fig4_g25_nodep did not finish".into(),
                },
                Panel::Outlines(view),
                Panel::Chart(log),
            ],
            columns: 2,
            panel_size: (620, 330),
            shared_legend: true,
            notes: vec!["not drawn (not finished, see figure.csv): fig4_g25_nodep".into()],
        };
        draw_figure(&dir.join("figure.png"), &fig).unwrap();
        // Rigid rotation about the particle centre: streamlines are circles.
        let v = |p: [f64; 2]| {
            let inside = inside_polygon(p, &o);
            (!inside).then_some([-p[1] * 10.0, (p[0] + 20e-6) * 10.0])
        };
        flow_field_picture(
            &dir.join("flow.png"),
            "flow",
            [-35e-6, -5e-6, -10e-6, 10e-6],
            &v,
            &o,
        )
        .unwrap();
        let arrows: Vec<([f64; 2], [f64; 2])> = o
            .iter()
            .step_by(10)
            .map(|p| (*p, [p[0] + 20e-6, p[1]]))
            .collect();
        scalar_field_picture(
            &dir.join("field.png"),
            "|E|",
            "|E| (V/m)",
            "colour: |E|; arrows: DEP forces",
            [-35e-6, -5e-6, -10e-6, 10e-6],
            &|p| Some(1e4 * (1.0 + p[1].abs() * 1e5)),
            &o,
            &arrows,
        )
        .unwrap();
        for f in ["twin", "log", "outlines", "figure", "flow", "field"] {
            let png = dir.join(format!("{f}.png"));
            let (w, h) = check_picture(&png).unwrap();
            assert!(w >= 600 && h >= 300, "{f}: {w} x {h}");
            let svg = std::fs::read_to_string(svg_path(&png)).unwrap();
            assert!(svg.contains("<text"), "{f}: the SVG has no vector text");
        }
        let svg = std::fs::read_to_string(dir.join("flow.svg")).unwrap();
        assert!(svg.contains("<image"), "the field is one embedded bitmap");
        assert!(svg.len() < 2_000_000, "flow.svg is {} bytes", svg.len());
        let svg = std::fs::read_to_string(dir.join("twin.svg")).unwrap();
        assert!(svg.contains("θ"), "real text in the SVG");
        if std::env::var_os("EKFSI_PLOTS_DIR").is_none() {
            std::fs::remove_dir_all(&dir).ok();
        }
    }
}
