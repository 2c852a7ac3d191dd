//! The particle-following window of a straight uniform channel, and the area and
//! centroid of the particle enclosed by the interface.
//!
//! In a straight channel of uniform height the fluid domain seen from the particle
//! is the same whatever the particle's streamwise position, so the whole fluid mesh
//! (openings included) translates with the particle's mean streamwise displacement
//! `s(t) = x_c(t) − x_c(0)` (`x_c` the area centroid of the particle): the walls slide
//! under it and the harmonic extension only carries the particle's deformation,
//! rotation and lateral motion. The window length `L` is unchanged, so a fluid solver
//! that keeps `φ0 = E·L` between the openings keeps the field strength `E`.

use fem_kernel::element::{edge_p2_derivs, edge_p2_values};
use fem_kernel::quadrature::LineQuadrature;
use serde::{Deserialize, Serialize};

/// How the fluid window moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum WindowMode {
    /// The whole fluid mesh translates in x with the particle centroid.
    #[default]
    FollowParticle,
    /// The openings stay where they are; the extension carries all motion.
    Fixed,
}

/// The rectangular channel window `[x_min, x_max] × [y_min, y_max]` (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelWindow {
    /// Inlet x (m).
    pub x_min: f64,
    /// Outlet x (m).
    pub x_max: f64,
    /// Lower wall y (m).
    pub y_min: f64,
    /// Upper wall y (m).
    pub y_max: f64,
}

impl ChannelWindow {
    /// The window translated by `dx` (m) in x.
    pub fn shifted(&self, dx: f64) -> ChannelWindow {
        ChannelWindow {
            x_min: self.x_min + dx,
            x_max: self.x_max + dx,
            ..*self
        }
    }

    /// Window length L = x_max − x_min (m).
    pub fn length(&self) -> f64 {
        self.x_max - self.x_min
    }

    /// Area (m², per unit depth).
    pub fn area(&self) -> f64 {
        (self.x_max - self.x_min) * (self.y_max - self.y_min)
    }

    /// Bounding box of a set of points.
    pub fn bounding(points: &[[f64; 2]]) -> ChannelWindow {
        let mut w = ChannelWindow {
            x_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            y_min: f64::INFINITY,
            y_max: f64::NEG_INFINITY,
        };
        for p in points {
            w.x_min = w.x_min.min(p[0]);
            w.x_max = w.x_max.max(p[0]);
            w.y_min = w.y_min.min(p[1]);
            w.y_max = w.y_max.max(p[1]);
        }
        w
    }
}

/// Area (m²) and area centroid (m) of the region enclosed by a closed chain of
/// quadratic segments `[start, end, middle]` (indices into `points`) that runs
/// **counter-clockwise** around the region. Exact for the quadratic curve (3-point
/// Gauss on integrands of degree ≤ 5).
pub fn enclosed_area_centroid(points: &[[f64; 2]], segments: &[[usize; 3]]) -> (f64, [f64; 2]) {
    let rule = LineQuadrature::gauss(3);
    let (mut a, mut mx, mut my) = (0.0, 0.0, 0.0);
    for seg in segments {
        let p = [points[seg[0]], points[seg[1]], points[seg[2]]];
        for (&s, &w) in rule.points.iter().zip(&rule.weights) {
            let n = edge_p2_values(s);
            let dn = edge_p2_derivs(s);
            let (mut x, mut y, mut dx, mut dy) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..3 {
                x += n[k] * p[k][0];
                y += n[k] * p[k][1];
                dx += dn[k] * p[k][0];
                dy += dn[k] * p[k][1];
            }
            a += 0.5 * w * (x * dy - y * dx);
            mx += 0.5 * w * x * x * dy; // ∮ x²/2 dy = ∫ x dA
            my -= 0.5 * w * y * y * dx; // −∮ y²/2 dx = ∫ y dA
        }
    }
    (a, [mx / a, my / a])
}
