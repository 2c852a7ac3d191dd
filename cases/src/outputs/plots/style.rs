//! The one style sheet of every ekfsi picture: font, text sizes, line widths, the colour
//! palette, colour maps, picture sizes and number formatting of tick labels.
//!
//! Text is drawn with DejaVu Sans, shipped in `cases/assets/fonts/` and compiled in, through
//! plotters' `ab_glyph` renderer: no system font library is needed, and θ, ζ, µ, °, ², ₚ and
//! ⁻ render as themselves. SVG pictures name the family `sans-serif`.

use plotters::style::{FontStyle, RGBColor};
use std::sync::Once;

/// Font family name every picture uses (registered as DejaVu Sans).
pub const FONT: &str = "sans-serif";
/// Text sizes (pixels): title, axis labels, tick labels, legend, notes.
pub const TITLE_PX: u32 = 21;
pub const LABEL_PX: u32 = 18;
pub const TICK_PX: u32 = 15;
pub const LEGEND_PX: u32 = 15;
pub const NOTE_PX: u32 = 14;
/// Line width of data curves and outlines (pixels); thin lines (streamlines, grid).
pub const LINE_PX: u32 = 2;
pub const THIN_PX: u32 = 1;
/// Marker radius (pixels).
pub const MARKER_PX: u32 = 4;
/// Size of a single-panel picture (pixels).
pub const SINGLE: (u32, u32) = (900, 560);
/// Width of a field picture (pixels; its height follows the window's aspect ratio).
pub const FIELD_WIDTH: u32 = 1000;

pub const BLACK: RGBColor = RGBColor(0, 0, 0);
pub const WHITE: RGBColor = RGBColor(255, 255, 255);
pub const GREY: RGBColor = RGBColor(150, 150, 150);
pub const LIGHT_GREY: RGBColor = RGBColor(225, 225, 225);
pub const GRID: RGBColor = RGBColor(232, 232, 232);

/// Okabe–Ito qualitative palette (safe for colour-blind readers, distinct in greyscale print
/// with the dash and marker cycle), in the order curves and outlines take it.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// Colour `k` of the palette (cycling).
pub fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// A colour map: piecewise-linear between equally spaced stops.
#[derive(Clone, Copy, Debug)]
pub struct ColourMap {
    pub stops: &'static [[u8; 3]],
}

/// Blue → light grey → red (diverging, for signed fields such as u_x).
pub const COOLWARM: ColourMap = ColourMap {
    stops: &[
        [59, 76, 192],
        [141, 176, 254],
        [221, 221, 221],
        [244, 154, 123],
        [180, 4, 38],
    ],
};
/// Dark blue → yellow (sequential, for magnitudes such as |E|).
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
    /// Colour at `s` ∈ [0, 1] (clamped; non-finite gives the "no data" light grey).
    pub fn at(&self, s: f64) -> [u8; 3] {
        if !s.is_finite() {
            return [LIGHT_GREY.0, LIGHT_GREY.1, LIGHT_GREY.2];
        }
        let s = s.clamp(0.0, 1.0) * (self.stops.len() - 1) as f64;
        let k = (s.floor() as usize).min(self.stops.len() - 2);
        let f = s - k as f64;
        let (a, b) = (self.stops[k], self.stops[k + 1]);
        let mix = |i: usize| (a[i] as f64 + f * (b[i] as f64 - a[i] as f64)).round() as u8;
        [mix(0), mix(1), mix(2)]
    }

    pub fn rgb(&self, s: f64) -> RGBColor {
        let c = self.at(s);
        RGBColor(c[0], c[1], c[2])
    }
}

static FONT_ONCE: Once = Once::new();

/// Registers the shipped font with plotters (once per process).
pub fn ensure_font() {
    FONT_ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
        if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_err() {
            // The bytes are compiled in; a failure is a build defect, seen by the tests.
            tracing::error!("the shipped DejaVu Sans font could not be read");
        }
    });
}

/// Tick label: plain decimals in 1e-3..1e5 without trailing zeros, powers of ten as 10ⁿ,
/// otherwise m·10ⁿ; a true minus sign.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { String::new() };
    }
    let a = v.abs();
    let s = if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        if (m.abs() - 1.0).abs() < 1e-9 {
            format!("{}10{}", if m < 0.0 { "-" } else { "" }, superscript(e))
        } else {
            format!("{}·10{}", trim(format!("{m:.2}")), superscript(e))
        }
    };
    s.replace('-', "−")
}

/// Tick label of a log axis: 10ⁿ at decades, else the plain label.
pub fn log_tick_label(v: f64) -> String {
    if v > 0.0 && v.is_finite() {
        let e = v.log10();
        if (e - e.round()).abs() < 1e-9 {
            let e = e.round() as i32;
            if (-1..=2).contains(&e) {
                return tick_label(v);
            }
            return format!("10{}", superscript(e));
        }
    }
    tick_label(v)
}

fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Superscript digits of `e` (with a superscript minus).
pub fn superscript(e: i32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(D[c as usize - '0' as usize]);
    }
    s
}

/// A title or label as a paper prints it: the ASCII spellings scene files use become their
/// symbols (`theta0` → θ₀, `theta` → θ, `zeta_p` → ζₚ, `zeta_w` → ζ_w, `G0` → G₀, `eps` → ε,
/// `90 deg` → 90°, `20 um` → 20 µm, `-50` → −50, `->` → →), and an angle after θ or θ₀ without
/// a unit gets its degree sign. Anything else is kept as written.
pub fn pretty(text: &str) -> String {
    // Tokens: runs of word characters (letters, digits, '_', '.'), or one other character.
    let mut tokens: Vec<String> = Vec::new();
    for ch in text.chars() {
        let word = ch.is_alphanumeric() || ch == '_' || ch == '.';
        match tokens.last_mut() {
            Some(t)
                if word
                    && t.chars()
                        .all(|c| c.is_alphanumeric() || c == '_' || c == '.') =>
            {
                t.push(ch)
            }
            _ => tokens.push(ch.to_string()),
        }
    }
    let is_num = |t: &str| {
        !t.is_empty()
            && t.chars().all(|c| c.is_ascii_digit() || c == '.')
            && t.chars().any(|c| c.is_ascii_digit())
    };
    let mut out = String::new();
    let mut last_angle = false; // inside "θ = <number>"
    let mut k = 0;
    while k < tokens.len() {
        let t = tokens[k].as_str();
        let next = |j: usize| tokens.get(k + j).map(|s| s.as_str()).unwrap_or("");
        let mapped: Option<&str> = match t {
            "theta0" | "theta_0" | "theta_p0" => Some("θ₀"),
            "theta" => Some("θ"),
            "zeta_p" => Some("ζₚ"),
            "zeta_w" => Some("ζ_w"),
            "zeta" => Some("ζ"),
            "G0" => Some("G₀"),
            "eps" => Some("ε"),
            _ => None,
        };
        if let Some(m) = mapped {
            last_angle = m.starts_with('θ');
            out += m;
            k += 1;
            continue;
        }
        if t == "-" && next(1) == ">" {
            out += "→";
            k += 2;
            continue;
        }
        if t == "-" && is_num(next(1)) && !out.chars().last().is_some_and(|c| c.is_alphanumeric()) {
            out += "−";
            k += 1;
            continue;
        }
        if is_num(t) {
            out += t;
            if next(1) == " " && next(2) == "deg" {
                out += "°";
                k += 3;
            } else if next(1) == " " && next(2) == "um" {
                out += " µm";
                k += 3;
            } else {
                if last_angle && !(next(1) == "°" || (next(1) == " " && next(2) == "deg")) {
                    out += "°";
                }
                k += 1;
            }
            last_angle = false;
            continue;
        }
        if !(t == " " || t == "=") {
            last_angle = false;
        }
        out += t;
        k += 1;
    }
    out
}

/// Time label of an outline or picture: "t = 12 ms".
pub fn time_label(t_seconds: f64) -> String {
    format!("t = {} ms", tick_label(t_seconds * 1e3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_read_as_a_paper_writes_them() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(12.5), "12.5");
        assert_eq!(tick_label(-0.25), "−0.25");
        assert_eq!(tick_label(1e-6), "10⁻⁶");
        assert_eq!(tick_label(2.5e-6), "2.5·10⁻⁶");
        assert_eq!(log_tick_label(1e-3), "10⁻³");
        assert_eq!(log_tick_label(10.0), "10");
        assert_eq!(time_label(0.012), "t = 12 ms");
    }

    #[test]
    fn titles_read_with_symbols() {
        assert_eq!(
            pretty("fig7b: G0 = 25 Pa, E = 10 kV/m, theta0 = 90 deg, DEP on"),
            "fig7b: G₀ = 25 Pa, E = 10 kV/m, θ₀ = 90°, DEP on"
        );
        assert_eq!(
            pretty("fig4: G0 = 25 Pa, theta0 = 60, no DEP"),
            "fig4: G₀ = 25 Pa, θ₀ = 60°, no DEP"
        );
        assert_eq!(pretty("fig11: zeta_p = -10 mV"), "fig11: ζₚ = −10 mV");
        assert_eq!(pretty("fig12: d = 20 um"), "fig12: d = 20 µm");
        assert_eq!(
            pretty("larger |zeta_p| -> more deformed"),
            "larger |ζₚ| → more deformed"
        );
        assert_eq!(pretty("fig3: 2a/d = 0.10, x-1"), "fig3: 2a/d = 0.10, x-1");
    }

    #[test]
    fn colour_maps_end_at_their_stops() {
        assert_eq!(COOLWARM.at(0.0), [59, 76, 192]);
        assert_eq!(COOLWARM.at(1.0), [180, 4, 38]);
        assert_eq!(VIRIDIS.at(f64::NAN), [225, 225, 225]);
    }
}
