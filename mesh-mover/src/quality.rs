//! Element quality of a P2 (6-node, isoparametric) triangle mesh.
//!
//! Two measures, both cheap enough to evaluate after every mesh update:
//!
//! * **minimum angle** (degrees) of the straight triangle through the three corners —
//!   the classic shape measure a Delaunay refinement guarantees (e.g. ≥ 30°);
//! * **scaled Jacobian** `min det J / (2 A₀)` of the quadratic element map, where
//!   `A₀` is the signed corner-triangle area. `det J` of a P2 map is a quadratic
//!   polynomial on the reference triangle; its six Bernstein coefficients (from the
//!   values at the six P2 nodes: corners `bᵢ = vᵢ`, edges `bᵢⱼ = 2 vₘ − (vᵢ + vⱼ)/2`)
//!   bound it from below, so `min bₖ > 0` **proves** the element is not inverted
//!   anywhere (not only at sample points). For a straight (affine) element the
//!   scaled Jacobian is exactly 1.
//!
//! An element counts as inverted when this lower bound is ≤ 0.

use fem_kernel::element::{p2_jacobian, p2_ref_grads, P2_REF_NODES};
use fem_kernel::mesh::{TriMesh, EDGE_CORNERS};
use serde::{Deserialize, Serialize};

/// Quality summary of a whole mesh.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshQuality {
    /// Smallest corner angle over all elements, degrees.
    pub min_angle_deg: f64,
    /// Element holding the smallest angle.
    pub worst_angle_element: usize,
    /// Smallest lower bound of `det J / (2 A_corner)` over all elements
    /// (dimensionless; 1 for straight elements; ≤ 0 means inverted).
    pub min_scaled_jacobian: f64,
    /// Number of elements whose Jacobian lower bound is ≤ 0 (inverted or degenerate).
    pub n_inverted: usize,
    /// Number of elements measured.
    pub n_elements: usize,
}

impl MeshQuality {
    /// True when no element is inverted.
    pub fn is_valid(&self) -> bool {
        self.n_inverted == 0
    }
}

/// Corner angles (radians) of the straight triangle `abc`; NaN-free: a degenerate
/// triangle gives zero angles.
pub fn triangle_angles(p: [[f64; 2]; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for i in 0..3 {
        let a = p[i];
        let b = p[(i + 1) % 3];
        let c = p[(i + 2) % 3];
        let u = [b[0] - a[0], b[1] - a[1]];
        let v = [c[0] - a[0], c[1] - a[1]];
        let cross = u[0] * v[1] - u[1] * v[0];
        let dot = u[0] * v[0] + u[1] * v[1];
        // atan2 of |cross| keeps the angle in [0, π] and is robust for tiny angles.
        out[i] = cross.abs().atan2(dot);
    }
    out
}

/// Smallest corner angle of element `e`, degrees. An inverted (clockwise) corner
/// triangle reports its angles as if it were not inverted; use
/// [`element_scaled_jacobian`] to detect inversion.
pub fn element_min_angle_deg(coords: &[[f64; 2]; 6]) -> f64 {
    let a = triangle_angles([coords[0], coords[1], coords[2]]);
    a[0].min(a[1]).min(a[2]).to_degrees()
}

/// Lower bound of `det J` of the P2 map over the whole reference triangle, from the
/// Bernstein coefficients of the quadratic polynomial `det J(ξ)` (see module docs).
/// Units: (coordinate unit)².
pub fn p2_det_j_lower_bound(coords: &[[f64; 2]; 6]) -> f64 {
    let mut v = [0.0; 6];
    for (k, p) in P2_REF_NODES.iter().enumerate() {
        let j = p2_jacobian(coords, &p2_ref_grads(*p));
        v[k] = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    }
    let mut lo = v[0].min(v[1]).min(v[2]);
    for (k, &(a, b)) in EDGE_CORNERS.iter().enumerate() {
        lo = lo.min(2.0 * v[3 + k] - 0.5 * (v[a] + v[b]));
    }
    lo
}

/// `p2_det_j_lower_bound / (2 · |corner area|)`: 1 for a straight element, ≤ 0 when
/// inverted somewhere (or the corner triangle is degenerate/clockwise).
pub fn element_scaled_jacobian(coords: &[[f64; 2]; 6]) -> f64 {
    let [a, b, c] = [coords[0], coords[1], coords[2]];
    let two_area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if two_area <= 0.0 || !two_area.is_finite() {
        return if two_area.is_finite() {
            two_area.min(0.0)
        } else {
            f64::NEG_INFINITY
        };
    }
    p2_det_j_lower_bound(coords) / two_area
}

/// Quality of `mesh` with its node coordinates replaced by `coords` (same topology).
pub fn mesh_quality_with_coords(mesh: &TriMesh, coords: &[[f64; 2]]) -> MeshQuality {
    let mut q = MeshQuality {
        min_angle_deg: f64::INFINITY,
        worst_angle_element: 0,
        min_scaled_jacobian: f64::INFINITY,
        n_inverted: 0,
        n_elements: mesh.elements.len(),
    };
    for (e, c) in mesh.elements.iter().enumerate() {
        let x: [[f64; 2]; 6] = std::array::from_fn(|i| coords[c[i]]);
        let ang = element_min_angle_deg(&x);
        if ang < q.min_angle_deg {
            q.min_angle_deg = ang;
            q.worst_angle_element = e;
        }
        let sj = element_scaled_jacobian(&x);
        if !(sj > 0.0) {
            q.n_inverted += 1;
        }
        q.min_scaled_jacobian = q.min_scaled_jacobian.min(sj);
    }
    q
}

/// Quality of `mesh` at its own coordinates.
pub fn mesh_quality(mesh: &TriMesh) -> MeshQuality {
    mesh_quality_with_coords(mesh, &mesh.nodes)
}

/// Area of the isoparametric P2 element (exact: `det J` is quadratic, so a
/// degree-2 rule integrates it exactly). Units: (coordinate unit)².
pub fn p2_element_area(coords: &[[f64; 2]; 6]) -> f64 {
    // Degree-2 rule: points at (1/6,1/6), (2/3,1/6), (1/6,2/3), weights 1/6.
    const P: [[f64; 2]; 3] = [
        [1.0 / 6.0, 1.0 / 6.0],
        [2.0 / 3.0, 1.0 / 6.0],
        [1.0 / 6.0, 2.0 / 3.0],
    ];
    P.iter()
        .map(|p| {
            let j = p2_jacobian(coords, &p2_ref_grads(*p));
            (j[0][0] * j[1][1] - j[0][1] * j[1][0]) / 6.0
        })
        .sum()
}

/// Total signed P2 area of `mesh` with node coordinates `coords`.
pub fn p2_mesh_area(mesh: &TriMesh, coords: &[[f64; 2]]) -> f64 {
    mesh.elements
        .iter()
        .map(|c| p2_element_area(&std::array::from_fn(|i| coords[c[i]])))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(c: [[f64; 2]; 3]) -> [[f64; 2]; 6] {
        let m = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        [
            c[0],
            c[1],
            c[2],
            m(c[0], c[1]),
            m(c[1], c[2]),
            m(c[2], c[0]),
        ]
    }

    #[test]
    fn equilateral_and_right_triangles() {
        let s3 = 3f64.sqrt();
        let eq = straight([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5 * s3]]);
        assert!((element_min_angle_deg(&eq) - 60.0).abs() < 1e-12);
        assert!((element_scaled_jacobian(&eq) - 1.0).abs() < 1e-12);
        assert!((p2_element_area(&eq) - 0.25 * s3).abs() < 1e-15);
        let rt = straight([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]);
        assert!((element_min_angle_deg(&rt) - (0.5f64).atan().to_degrees()).abs() < 1e-12);
    }

    /// Moving an edge node across the opposite corner folds the element: the
    /// Bernstein bound must flag it, while a mildly curved edge stays valid.
    #[test]
    fn curved_edge_validity() {
        let mut x = straight([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        x[3][1] = 0.1; // mild bulge into the element
        let sj = element_scaled_jacobian(&x);
        assert!(sj > 0.0 && sj < 1.0, "{sj}");
        x[3][1] = 0.6; // edge node pushed past the centroid: det J < 0 near corner
        assert!(element_scaled_jacobian(&x) <= 0.0);
        // Curved area: bulging edge node by h changes the area by (2/3)·h·|edge|.
        let mut y = straight([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        y[3][1] = -0.05;
        assert!((p2_element_area(&y) - (0.5 + 2.0 / 3.0 * 0.05)).abs() < 1e-15);
    }
}
