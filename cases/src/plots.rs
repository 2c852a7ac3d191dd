//! The pictures of a run, drawn with [`crate::raster`]:
//! particle outlines at chosen times (seed figs. 4, 7, 8, 10 style), curves such as the mean
//! velocity vs field (fig. 6 style), and the flow field around the particle (u_x colour map with
//! streamlines, fig. 9 style). Inputs are SI; axes are labelled in µm, ms, kV/m as noted.

use crate::raster::{Axes, Canvas, ColourMap, BLACK, COOLWARM, GREY, LIGHT_GREY, PALETTE, WHITE};
use std::path::Path;

/// One outline to draw: label (e.g. "t = 8 ms") and boundary points in m.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LabelledOutline {
    pub label: String,
    pub points: Vec<[f64; 2]>,
}

/// Draws outlines over the channel window `[x0, x1] × [−d/2, d/2]` (m) with the walls, in µm.
pub fn outlines_picture(
    path: &Path,
    title: &str,
    outlines: &[LabelledOutline],
    x_range: [f64; 2],
    height: f64,
) -> Result<(), String> {
    let mut c = Canvas::new(1000, 560, WHITE);
    let um = 1e6;
    // Widen the x range to the frame's aspect ratio (equal scales), centred on the request.
    let frame = Axes::new(&c, [0.0, 1.0, 0.0, 1.0]);
    let aspect = (frame.px[2] - frame.px[0]) / (frame.px[3] - frame.px[1]);
    let (mid, half) = (
        0.5 * (x_range[0] + x_range[1]),
        0.5 * (x_range[1] - x_range[0]),
    );
    let half = half.max(0.5 * height * aspect);
    let data = [
        (mid - half) * um,
        (mid + half) * um,
        -0.5 * height * um,
        0.5 * height * um,
    ];
    let ax = Axes::new_equal(&c, data);
    // Walls.
    let (tl, br) = (ax.to_px([data[0], data[3]]), ax.to_px([data[1], data[2]]));
    c.rect(
        tl[0] as i64,
        tl[1] as i64 - 4,
        br[0] as i64,
        tl[1] as i64,
        GREY,
    );
    c.rect(
        tl[0] as i64,
        br[1] as i64,
        br[0] as i64,
        br[1] as i64 + 4,
        GREY,
    );
    ax.draw(&mut c, "x (um)", "y (um)", title);
    for (k, o) in outlines.iter().enumerate() {
        let col = PALETTE[k % PALETTE.len()];
        let px: Vec<[f64; 2]> = o
            .points
            .iter()
            .map(|p| ax.to_px([p[0] * um, p[1] * um]))
            .collect();
        c.polygon_outline(&px, 2.0, col);
        // Legend.
        let y = 50 + 16 * k as i64;
        let x = ax.px[2] as i64 - 130;
        c.rect(x, y + 2, x + 14, y + 5, col);
        c.text(x + 20, y, &o.label, 1, BLACK);
    }
    c.save_png(path)
}

/// One curve: label, points (x, y) in plot units, and whether to draw markers.
#[derive(Clone, Debug)]
pub struct Curve {
    pub label: String,
    pub points: Vec<[f64; 2]>,
    pub markers: bool,
}

/// Draws curves on common axes (data already in plot units).
pub fn curves_picture(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    curves: &[Curve],
) -> Result<(), String> {
    let mut c = Canvas::new(900, 600, WHITE);
    let all: Vec<[f64; 2]> = curves
        .iter()
        .flat_map(|cv| cv.points.iter().copied())
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if all.is_empty() {
        return Err(format!("{}: no finite data to plot", path.display()));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &all {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let pad = |lo: f64, hi: f64| {
        let w = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - 0.06 * w, hi + 0.06 * w)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let ax = Axes::new(&c, [x0, x1, y0, y1]);
    ax.draw(&mut c, xlabel, ylabel, title);
    for (k, cv) in curves.iter().enumerate() {
        let col = PALETTE[k % PALETTE.len()];
        ax.polyline(&mut c, &cv.points, 2.0, col);
        if cv.markers {
            for p in &cv.points {
                let q = ax.to_px(*p);
                c.disc(q[0], q[1], 4.0, col);
            }
        }
        let y = 50 + 16 * k as i64;
        let x = ax.px[2] as i64 - 200;
        c.rect(x, y + 2, x + 14, y + 5, col);
        c.text(x + 20, y, &cv.label, 1, BLACK);
    }
    c.save_png(path)
}

/// Colour every pixel inside the axes by `value` at its centre (light grey where it is
/// `None` or not finite, e.g. inside the particle); returns the colour scale, the largest
/// |value| (1 if all are zero). `signed`: diverging map about zero, else `0..max`.
fn paint_field(
    c: &mut Canvas,
    ax: &Axes,
    value: &dyn Fn([f64; 2]) -> Option<f64>,
    map: ColourMap,
    signed: bool,
) -> f64 {
    let um = 1e6;
    let (l, t, r, b) = (
        ax.px[0] as usize,
        ax.px[1] as usize,
        ax.px[2] as usize,
        ax.px[3] as usize,
    );
    let mut vals = vec![f64::NAN; (r - l) * (b - t)];
    let mut vmax: f64 = 0.0;
    for py in t..b {
        for px in l..r {
            let d = ax.to_data([px as f64 + 0.5, py as f64 + 0.5]);
            if let Some(v) = value([d[0] / um, d[1] / um]) {
                if v.is_finite() {
                    vals[(py - t) * (r - l) + (px - l)] = v;
                    vmax = vmax.max(v.abs());
                }
            }
        }
    }
    let scale = if vmax > 0.0 { vmax } else { 1.0 };
    for py in t..b {
        for px in l..r {
            let v = vals[(py - t) * (r - l) + (px - l)];
            let col = if v.is_nan() {
                LIGHT_GREY
            } else if signed {
                map.at(0.5 + 0.5 * v / scale)
            } else {
                map.at(v / scale)
            };
            c.set(px as i64, py as i64, col);
        }
    }
    scale
}

/// Draws the flow field: u_x colour map (diverging, symmetric about 0) over the window
/// `[x0, x1] × [y0, y1]` (m), streamlines of the velocity, the particle filled grey.
/// `velocity(x)` gives the fluid velocity (m/s) at a point, `None` outside the fluid.
pub fn flow_field_picture(
    path: &Path,
    title: &str,
    window: [f64; 4],
    velocity: &dyn Fn([f64; 2]) -> Option<[f64; 2]>,
    particle: &[[f64; 2]],
    map: ColourMap,
) -> Result<(), String> {
    let mut c = Canvas::new(1000, 640, WHITE);
    let um = 1e6;
    let data = [
        window[0] * um,
        window[1] * um,
        window[2] * um,
        window[3] * um,
    ];
    let ax = Axes::new_equal(&c, data);
    // u_x per pixel, diverging colours about zero.
    let scale = paint_field(&mut c, &ax, &|x| velocity(x).map(|v| v[0]), map, true);
    // Streamlines: RK2 in both directions from a grid of seeds, step ~ 1 % of the window width.
    let h_len = 0.006 * (window[1] - window[0]);
    let seeds_x = 14;
    let seeds_y = 10;
    for i in 0..seeds_x {
        for j in 0..seeds_y {
            let s = [
                window[0] + (i as f64 + 0.5) / seeds_x as f64 * (window[1] - window[0]),
                window[2] + (j as f64 + 0.5) / seeds_y as f64 * (window[3] - window[2]),
            ];
            for dir in [1.0, -1.0] {
                let mut p = s;
                let mut line = vec![ax.to_px([p[0] * um, p[1] * um])];
                for _ in 0..300 {
                    let Some(v1) = velocity(p) else { break };
                    let n1 = (v1[0] * v1[0] + v1[1] * v1[1]).sqrt();
                    if !(n1 > 1e-12 * scale) {
                        break;
                    }
                    let mid = [
                        p[0] + dir * 0.5 * h_len * v1[0] / n1,
                        p[1] + dir * 0.5 * h_len * v1[1] / n1,
                    ];
                    let Some(v2) = velocity(mid) else { break };
                    let n2 = (v2[0] * v2[0] + v2[1] * v2[1]).sqrt();
                    if !(n2 > 0.0) {
                        break;
                    }
                    p = [
                        p[0] + dir * h_len * v2[0] / n2,
                        p[1] + dir * h_len * v2[1] / n2,
                    ];
                    if p[0] < window[0] || p[0] > window[1] || p[1] < window[2] || p[1] > window[3]
                    {
                        break;
                    }
                    line.push(ax.to_px([p[0] * um, p[1] * um]));
                }
                c.polyline(&line, 1.0, BLACK);
            }
        }
    }
    let pp: Vec<[f64; 2]> = particle
        .iter()
        .map(|p| ax.to_px([p[0] * um, p[1] * um]))
        .collect();
    c.fill_polygon(&pp, GREY);
    c.polygon_outline(&pp, 1.5, BLACK);
    ax.draw(&mut c, "x (um)", "y (um)", title);
    colour_bar(
        &mut c,
        &ax,
        &map,
        &format!("{:.2e}", scale),
        (-10, &format!("{:.2e}", -scale)),
    );
    c.text(
        ax.px[0] as i64,
        c.height as i64 - 14,
        "colour: u_x (m/s); lines: streamlines",
        1,
        BLACK,
    );
    c.save_png(path)
}

/// Convenience: the default colour map for u_x.
/// A vertical colour bar right of the axes (skipped when the canvas has no room): `map` from
/// 1 at the top to 0 at the bottom, `top` written above it, `bottom.1` below it shifted by
/// `bottom.0` px.
fn colour_bar(c: &mut Canvas, ax: &Axes, map: &ColourMap, top: &str, bottom: (i64, &str)) {
    let (bx, by, bh) = (
        ax.px[2] as i64 + 8,
        ax.px[1] as i64,
        (ax.px[3] - ax.px[1]) as i64,
    );
    if bx + 14 < c.width as i64 {
        for k in 0..bh {
            let s = 1.0 - k as f64 / bh.max(1) as f64;
            c.rect(bx, by + k, bx + 12, by + k + 1, map.at(s));
        }
        c.text(bx - 10, by - 12, top, 1, BLACK);
        c.text(bx + bottom.0, by + bh + 4, bottom.1, 1, BLACK);
    }
}

pub fn default_flow_map() -> ColourMap {
    COOLWARM
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_write_pngs() {
        let dir = std::env::temp_dir().join(format!("ekfsi-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let o = crate::shape::place(
            &crate::shape::capsule_outline(12e-6, 1e-6, 100),
            [-20e-6, 0.0],
            90.0,
        );
        outlines_picture(
            &dir.join("o.png"),
            "test",
            &[LabelledOutline {
                label: "t = 0 ms".into(),
                points: o.clone(),
            }],
            [-50e-6, 50e-6],
            50e-6,
        )
        .unwrap();
        curves_picture(
            &dir.join("c.png"),
            "t",
            "E (kV/m)",
            "Up/U0",
            &[Curve {
                label: "a".into(),
                points: vec![[5.0, 0.9], [10.0, 0.8]],
                markers: true,
            }],
        )
        .unwrap();
        // Rigid rotation about the particle: streamlines are circles.
        let v = |p: [f64; 2]| Some([-(p[1]), p[0] + 20e-6]);
        flow_field_picture(
            &dir.join("f.png"),
            "f",
            [-35e-6, -5e-6, -10e-6, 10e-6],
            &v,
            &o,
            COOLWARM,
        )
        .unwrap();
        for f in ["o.png", "c.png", "f.png"] {
            let b = std::fs::read(dir.join(f)).unwrap();
            assert_eq!(&b[1..4], b"PNG");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// Draws a non-negative scalar field (sequential colour map from 0 to its maximum) over the
/// window `[x0, x1] × [y0, y1]` (m), the particle filled grey, and arrows (base m, vector in
/// the field's force unit) scaled so the longest is 12 % of the window width.
pub fn scalar_field_picture(
    path: &Path,
    title: &str,
    caption: &str,
    window: [f64; 4],
    value: &dyn Fn([f64; 2]) -> Option<f64>,
    particle: &[[f64; 2]],
    arrows: &[([f64; 2], [f64; 2])],
    map: ColourMap,
) -> Result<(), String> {
    let mut c = Canvas::new(1000, 640, WHITE);
    let um = 1e6;
    let data = [
        window[0] * um,
        window[1] * um,
        window[2] * um,
        window[3] * um,
    ];
    let ax = Axes::new_equal(&c, data);
    let scale = paint_field(&mut c, &ax, value, map, false);
    let pp: Vec<[f64; 2]> = particle
        .iter()
        .map(|p| ax.to_px([p[0] * um, p[1] * um]))
        .collect();
    c.fill_polygon(&pp, GREY);
    c.polygon_outline(&pp, 1.5, BLACK);
    let amax = arrows
        .iter()
        .map(|a| (a.1[0] * a.1[0] + a.1[1] * a.1[1]).sqrt())
        .fold(0.0, f64::max);
    if amax > 0.0 {
        let len_px = 0.12 * (ax.px[2] - ax.px[0]);
        for (base, v) in arrows {
            let p = ax.to_px([base[0] * um, base[1] * um]);
            let (dx, dy) = (v[0] / amax * len_px, -v[1] / amax * len_px);
            let q = [p[0] + dx, p[1] + dy];
            c.line(p[0], p[1], q[0], q[1], 1.5, [255, 255, 255]);
            let n = (dx * dx + dy * dy).sqrt().max(1e-9);
            let (ux, uy) = (dx / n, dy / n);
            let h = 5.0_f64.min(0.5 * n);
            c.line(
                q[0],
                q[1],
                q[0] - h * (ux - 0.5 * uy),
                q[1] - h * (uy + 0.5 * ux),
                1.5,
                [255, 255, 255],
            );
            c.line(
                q[0],
                q[1],
                q[0] - h * (ux + 0.5 * uy),
                q[1] - h * (uy - 0.5 * ux),
                1.5,
                [255, 255, 255],
            );
        }
    }
    ax.draw(&mut c, "x (um)", "y (um)", title);
    colour_bar(&mut c, &ax, &map, &format!("{:.2e}", scale), (0, "0"));
    c.text(ax.px[0] as i64, c.height as i64 - 14, caption, 1, BLACK);
    c.save_png(path)
}
