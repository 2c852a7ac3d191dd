//! Shape metrics of the particle from its boundary nodes (pure functions).
//!
//! The boundary is a closed polygon through the particle's boundary nodes (vertices and P2 edge
//! nodes in boundary order, counter-clockwise). Lengths in m, angles in degrees.
//!
//! | metric | definition |
//! |---|---|
//! | [`centroid`] | area centroid of the polygon |
//! | [`long_axis_angle_deg`] | principal axis of the polygon's second moment of area, from +x |
//! | [`stretch_ratio`] | D = (D1 − D2)/(D1 + D2), D1, D2 the extents along the principal axes |
//! | [`bend`] | (mean x of the two tips − x of the mid-line centre)/L_p, positive when the ends lead (+x) |
//!
//! The tips and the mid-line centre are Lagrangian landmarks ([`Landmarks`]) picked once on the
//! reference shape, so a curled capsule keeps the same tip nodes.

/// Signed area of a closed polygon (positive counter-clockwise), m².
pub fn signed_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = points[i];
        let q = points[(i + 1) % n];
        a += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * a
}

/// Area centroid of a closed polygon, m. Falls back to the vertex mean for a degenerate polygon.
pub fn centroid(points: &[[f64; 2]]) -> [f64; 2] {
    let n = points.len();
    let a = signed_area(points);
    if n < 3 || a.abs() < 1e-300 {
        let m = points
            .iter()
            .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
        return [m[0] / n.max(1) as f64, m[1] / n.max(1) as f64];
    }
    // Shift to the first point for accuracy far from the origin.
    let o = points[0];
    let (mut cx, mut cy) = (0.0, 0.0);
    for i in 0..n {
        let p = [points[i][0] - o[0], points[i][1] - o[1]];
        let q = [points[(i + 1) % n][0] - o[0], points[(i + 1) % n][1] - o[1]];
        let c = p[0] * q[1] - q[0] * p[1];
        cx += (p[0] + q[0]) * c;
        cy += (p[1] + q[1]) * c;
    }
    [o[0] + cx / (6.0 * a), o[1] + cy / (6.0 * a)]
}

/// Second moments of area about the centroid `[Ixx, Iyy, Ixy]` = ∫(x−xc)², ∫(y−yc)², ∫(x−xc)(y−yc), m⁴.
pub fn second_moments(points: &[[f64; 2]]) -> [f64; 3] {
    let c = centroid(points);
    let n = points.len();
    let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x0, y0) = (points[i][0] - c[0], points[i][1] - c[1]);
        let (x1, y1) = (points[(i + 1) % n][0] - c[0], points[(i + 1) % n][1] - c[1]);
        let cr = x0 * y1 - x1 * y0;
        ixx += (x0 * x0 + x0 * x1 + x1 * x1) * cr;
        iyy += (y0 * y0 + y0 * y1 + y1 * y1) * cr;
        ixy += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * cr;
    }
    let s = if signed_area(points) < 0.0 { -1.0 } else { 1.0 };
    [s * ixx / 12.0, s * iyy / 12.0, s * ixy / 24.0]
}

/// Long-axis angle from +x in degrees: the principal direction of largest second moment
/// (∫ along it of the squared distance is largest). Given `previous`, the result is the
/// equivalent angle (mod 180°) nearest to it, so a rotating particle gives a continuous angle;
/// otherwise it lies in [0, 180).
pub fn long_axis_angle_deg(points: &[[f64; 2]], previous: Option<f64>) -> f64 {
    let [ixx, iyy, ixy] = second_moments(points);
    // Direction maximising ∫ (r·e)^2: angle = ½ atan2(2 Ixy, Ixx − Iyy).
    let mut deg = 0.5 * (2.0 * ixy).atan2(ixx - iyy).to_degrees();
    match previous {
        Some(p) => {
            while deg - p > 90.0 {
                deg -= 180.0;
            }
            while deg - p <= -90.0 {
                deg += 180.0;
            }
        }
        None => {
            if deg < 0.0 {
                deg += 180.0;
            }
            if deg >= 180.0 - 1e-12 {
                deg -= 180.0;
            }
        }
    }
    deg
}

/// Stretch ratio D = (D1 − D2)/(D1 + D2) with D1, D2 the extents of the outline along its
/// principal axes (D1 along the long axis). An ellipse with semi-axes a ≥ b gives (a−b)/(a+b).
pub fn stretch_ratio(points: &[[f64; 2]]) -> f64 {
    let theta = long_axis_angle_deg(points, None).to_radians();
    let (e1, e2) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
    let extent = |e: [f64; 2]| {
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for p in points {
            let s = p[0] * e[0] + p[1] * e[1];
            lo = lo.min(s);
            hi = hi.max(s);
        }
        hi - lo
    };
    let (d1, d2) = (extent(e1), extent(e2));
    (d1 - d2) / (d1 + d2)
}

/// Lagrangian landmarks on the boundary: the two tips (extreme along the reference long axis)
/// and the two side mid-points (extreme across it, on either side of the centre).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Landmarks {
    pub tips: [usize; 2],
    pub sides: [usize; 2],
}

impl Landmarks {
    /// Picks landmarks on the reference outline whose long axis is at `angle_deg` from +x.
    pub fn from_reference(points: &[[f64; 2]], angle_deg: f64) -> Landmarks {
        let c = centroid(points);
        let t = angle_deg.to_radians();
        let (e1, e2) = ([t.cos(), t.sin()], [-t.sin(), t.cos()]);
        let proj = |p: &[f64; 2], e: [f64; 2]| (p[0] - c[0]) * e[0] + (p[1] - c[1]) * e[1];
        let argbest = |score: &dyn Fn(&[f64; 2]) -> f64| {
            let mut best = (0usize, f64::MIN);
            for (i, p) in points.iter().enumerate() {
                let s = score(p);
                if s > best.1 {
                    best = (i, s);
                }
            }
            best.0
        };
        // Tips: extreme along e1; sides: extreme along ±e2, preferring points near the middle.
        let tip_a = argbest(&|p| proj(p, e1));
        let tip_b = argbest(&|p| -proj(p, e1));
        let side_a = argbest(&|p| proj(p, e2) - 1e-3 * proj(p, e1).abs());
        let side_b = argbest(&|p| -proj(p, e2) - 1e-3 * proj(p, e1).abs());
        Landmarks {
            tips: [tip_a, tip_b],
            sides: [side_a, side_b],
        }
    }
}

/// Bend = (mean x of the two tips − x of the mid-line centre) / `length`, positive when the ends
/// lead in +x. The mid-line centre is the mean of the two side landmarks.
pub fn bend(points: &[[f64; 2]], marks: &Landmarks, length: f64) -> f64 {
    let tips_x = 0.5 * (points[marks.tips[0]][0] + points[marks.tips[1]][0]);
    let mid_x = 0.5 * (points[marks.sides[0]][0] + points[marks.sides[1]][0]);
    (tips_x - mid_x) / length
}

/// All metrics of one outline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeMetrics {
    /// Centroid, m.
    pub centroid: [f64; 2],
    /// Long-axis angle from +x, degrees.
    pub theta_deg: f64,
    /// Bend, dimensionless.
    pub bend: f64,
    /// Stretch ratio D, dimensionless.
    pub stretch: f64,
    /// Enclosed area, m².
    pub area: f64,
}

/// Computes [`ShapeMetrics`] of `points` with landmarks and the reference length L_p.
pub fn metrics(
    points: &[[f64; 2]],
    marks: &Landmarks,
    length: f64,
    previous_theta: Option<f64>,
) -> ShapeMetrics {
    ShapeMetrics {
        centroid: centroid(points),
        theta_deg: long_axis_angle_deg(points, previous_theta),
        bend: bend(points, marks, length),
        stretch: stretch_ratio(points),
        area: signed_area(points).abs(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::geometry::{capsule_outline, ellipse_outline, place};

    #[test]
    fn straight_capsule_at_30_degrees() {
        let pts = place(&capsule_outline(12e-6, 1e-6, 400), [3e-6, -2e-6], 30.0);
        let th = long_axis_angle_deg(&pts, None);
        assert!((th - 30.0).abs() < 1e-9, "{th}");
        let c = centroid(&pts);
        assert!(
            (c[0] - 3e-6).abs() < 1e-15 && (c[1] + 2e-6).abs() < 1e-15,
            "{c:?}"
        );
        let marks = Landmarks::from_reference(&pts, 30.0);
        assert!(bend(&pts, &marks, 12e-6).abs() < 1e-12);
    }

    #[test]
    fn angle_follows_previous_across_zero() {
        let pts = place(&capsule_outline(12e-6, 1e-6, 200), [0.0, 0.0], -5.0);
        assert!((long_axis_angle_deg(&pts, None) - 175.0).abs() < 1e-9);
        assert!((long_axis_angle_deg(&pts, Some(2.0)) + 5.0).abs() < 1e-9);
        assert!((long_axis_angle_deg(&pts, Some(170.0)) - 175.0).abs() < 1e-9);
    }

    #[test]
    fn ellipse_stretch_ratio() {
        let (a, b) = (3e-6, 1.2e-6);
        let pts = place(&ellipse_outline(a, b, 360), [1e-6, 0.0], 17.0);
        let d = stretch_ratio(&pts);
        // Nodes include the axis ends; the extents are exact up to the placement rounding.
        assert!((d - (a - b) / (a + b)).abs() < 1e-9, "{d}");
        let circle = ellipse_outline(1e-6, 1e-6, 360);
        assert!(stretch_ratio(&circle).abs() < 1e-9);
    }

    #[test]
    fn circular_arc_bend() {
        // Map a straight capsule along x onto a circular arc of radius R whose ends lead in +x
        // (a "C" opening toward +x, the particle standing at 90 deg): the midline s ∈ [−L/2, L/2]
        // goes to (R(1 − cos(s/R)), R sin(s/R)), the normal offset n along the inward normal.
        let (lp, a, r) = (12e-6, 1e-6, 8e-6);
        let straight = capsule_outline(lp, a, 600);
        let marks = Landmarks::from_reference(&place(&straight, [0.0, 0.0], 90.0), 90.0);
        let arc: Vec<[f64; 2]> = straight
            .iter()
            .map(|p| {
                let (s, n) = (p[0], p[1]);
                let phi = s / r;
                // midline point and its unit normal pointing to −x at s = 0
                let m = [r * (1.0 - phi.cos()), r * phi.sin()];
                let nrm = [-phi.cos(), phi.sin()];
                // n > 0 was +y in the straight capsule; after placing at 90 deg it is −x.
                [m[0] + n * nrm[0], m[1] + n * nrm[1]]
            })
            .collect();
        let b = bend(&arc, &marks, lp);
        let expected = r * (1.0 - (lp / (2.0 * r)).cos()) / lp;
        assert!((b - expected).abs() < 1e-12, "{b} vs {expected}");
        assert!(b > 0.0);
        // Bent shape still stands near 90 deg.
        let th = long_axis_angle_deg(&arc, None);
        assert!((th - 90.0).abs() < 1e-6, "{th}");
    }

    #[test]
    fn capsule_area_and_outline_closure() {
        let (lp, a) = (12e-6, 1e-6);
        let pts = capsule_outline(lp, a, 2000);
        let exact = 2.0 * a * (lp - 2.0 * a) + std::f64::consts::PI * a * a;
        assert!((signed_area(&pts) - exact).abs() / exact < 1e-4);
        assert!(pts.iter().any(|p| (p[0] - 0.5 * lp).abs() < 1e-18));
    }
}
