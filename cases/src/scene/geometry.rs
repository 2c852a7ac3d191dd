//! The particle's geometry at t = 0 from its scene: outlines of the shipped shapes (capsule,
//! circle, ellipse) placed at the scene's centre and angle.

use crate::scene::schema::{ParticleShape, Scene};

/// Outline of an unrotated capsule centred at the origin along +x: `n` points, CCW.
/// Points are spread by arc length, always including the two tips and the side mid-points.
pub fn capsule_outline(length: f64, radius: f64, n: usize) -> Vec<[f64; 2]> {
    let half = 0.5 * length - radius; // half the straight part
    let perimeter = 4.0 * half + 2.0 * std::f64::consts::PI * radius;
    let n = n.max(8);
    (0..n)
        .map(|k| {
            // Arc length from the right tip (s = 0), counter-clockwise.
            let s = perimeter * k as f64 / n as f64;
            let arc = std::f64::consts::PI * radius;
            let q = 0.5 * arc; // quarter circle length
            if s < q {
                let a = s / radius;
                [half + radius * a.cos(), radius * a.sin()]
            } else if s < q + 2.0 * half {
                [half - (s - q), radius]
            } else if s < q + 2.0 * half + arc {
                let a = std::f64::consts::FRAC_PI_2 + (s - q - 2.0 * half) / radius;
                [-half + radius * a.cos(), radius * a.sin()]
            } else if s < q + 4.0 * half + arc {
                [-half + (s - q - 2.0 * half - arc), -radius]
            } else {
                let a = 1.5 * std::f64::consts::PI + (s - q - 4.0 * half - arc) / radius;
                [half + radius * a.cos(), radius * a.sin()]
            }
        })
        .collect()
}

/// Outline of an ellipse with semi-axes `a` (along +x) and `b`, `n` points CCW from (a, 0).
pub fn ellipse_outline(a: f64, b: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            [a * t.cos(), b * t.sin()]
        })
        .collect()
}

/// Rotates by `angle_deg` about the origin and translates by `centre`.
pub fn place(points: &[[f64; 2]], centre: [f64; 2], angle_deg: f64) -> Vec<[f64; 2]> {
    let (s, c) = angle_deg.to_radians().sin_cos();
    points
        .iter()
        .map(|p| {
            [
                centre[0] + c * p[0] - s * p[1],
                centre[1] + s * p[0] + c * p[1],
            ]
        })
        .collect()
}

/// The scene's particle outline at t = 0 (`n` points, CCW), m.
pub fn initial_outline(scene: &Scene, n: usize) -> Vec<[f64; 2]> {
    let p = &scene.particle;
    let local = match p.shape {
        ParticleShape::Capsule => {
            capsule_outline(p.length.unwrap_or(0.0), p.radius.unwrap_or(0.0), n)
        }
        ParticleShape::Circle => {
            let r = p.radius.unwrap_or(0.0);
            ellipse_outline(r, r, n)
        }
        ParticleShape::Ellipse => {
            let s = p.semi_axes.unwrap_or([0.0, 0.0]);
            ellipse_outline(s[0], s[1], n)
        }
    };
    place(&local, p.centre, p.angle_deg)
}
