//! Element quality: angles, signed areas, and the Jacobian of the curved (P2) map.
//!
//! Use [`mesh_quality`] (or [`mesh_quality_at`] with moved coordinates, no mesh
//! copy) after every mesh move: an element is **inverted** when the determinant
//! of its P2 map `x(ξ) = Σ xₖ Nₖ(ξ)` is ≤ 0 somewhere. `det J` of a P2 map is a
//! quadratic polynomial on the reference triangle; it is sampled at the 15
//! points of the degree-4 lattice (corners, edge quarter points, interior),
//! which catches edge-node folding at the corners, where it first appears.
//!
//! The *relative* `det J` is `det J / (2 · corner area)`: exactly 1 for a
//! straight-sided element, scale-free, so thresholds like "remesh when < 0.2"
//! mean the same at every mesh size. Angles are in degrees, areas in the square
//! of the coordinate unit (m² for SI scenes).

// `!(x > 0.0)` is deliberate throughout: NaN must count as a failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::element::{p2_jacobian, p2_ref_grads};
use crate::mesh::TriMesh;

/// The 15 points of the degree-4 lattice on the reference triangle.
fn lattice4() -> [[f64; 2]; 15] {
    let mut p = [[0.0; 2]; 15];
    let mut k = 0;
    for i in 0..=4 {
        for j in 0..=(4 - i) {
            p[k] = [i as f64 / 4.0, j as f64 / 4.0];
            k += 1;
        }
    }
    p
}

/// Signed area of a straight triangle (> 0 counter-clockwise).
pub fn signed_area(c: &[[f64; 2]; 3]) -> f64 {
    0.5 * ((c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[2][0] - c[0][0]) * (c[1][1] - c[0][1]))
}

/// Interior angles (degrees) at the three corners of a straight triangle.
pub fn corner_angles_deg(c: &[[f64; 2]; 3]) -> [f64; 3] {
    std::array::from_fn(|i| {
        let (a, b, o) = (c[(i + 1) % 3], c[(i + 2) % 3], c[i]);
        let u = [a[0] - o[0], a[1] - o[1]];
        let v = [b[0] - o[0], b[1] - o[1]];
        let cross = u[0] * v[1] - u[1] * v[0];
        let dot = u[0] * v[0] + u[1] * v[1];
        cross.abs().atan2(dot).to_degrees()
    })
}

/// Smallest corner angle (degrees) of a straight triangle.
pub fn min_angle_deg(c: &[[f64; 2]; 3]) -> f64 {
    let a = corner_angles_deg(c);
    a[0].min(a[1]).min(a[2])
}

/// Minimum of `det J` of the P2 map over the 15 lattice points (units: area of the
/// physical element per unit reference area, i.e. m² for SI coordinates).
pub fn min_det_j(coords: &[[f64; 2]; 6]) -> f64 {
    let mut m = f64::INFINITY;
    for p in lattice4() {
        let j = p2_jacobian(coords, &p2_ref_grads(p));
        m = m.min(j[0][0] * j[1][1] - j[0][1] * j[1][0]);
    }
    m
}

/// [`min_det_j`] divided by `2 · |corner area|` (1 for straight elements; ≤ 0 inverted).
/// Returns `-∞` for an element whose corners are collinear.
pub fn min_relative_det_j(coords: &[[f64; 2]; 6]) -> f64 {
    let a = signed_area(&[coords[0], coords[1], coords[2]]).abs();
    if !(a > 0.0) {
        return f64::NEG_INFINITY;
    }
    min_det_j(coords) / (2.0 * a)
}

/// Quality of a whole mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshQuality {
    /// Number of elements examined.
    pub n_elements: usize,
    /// Smallest corner angle over all elements (degrees).
    pub min_angle_deg: f64,
    /// Largest corner angle over all elements (degrees).
    pub max_angle_deg: f64,
    /// Element with the smallest angle.
    pub worst_angle_element: usize,
    /// Smallest relative `det J` (see module docs; 1 = straight, ≤ 0 = inverted).
    pub min_relative_det_j: f64,
    /// Element with the smallest relative `det J`.
    pub worst_det_j_element: usize,
    /// Smallest signed corner area (m² for SI coordinates).
    pub min_signed_area: f64,
    /// Number of elements with `det J ≤ 0` somewhere or non-positive corner area.
    pub n_inverted: usize,
}

impl MeshQuality {
    /// True when no element is inverted.
    pub fn is_valid(&self) -> bool {
        self.n_inverted == 0
    }
}

/// Quality of `mesh` at its own coordinates.
pub fn mesh_quality(mesh: &TriMesh) -> MeshQuality {
    mesh_quality_at(mesh, &mesh.nodes)
}

/// Quality of `mesh`'s topology at the node coordinates `coords` (e.g. the moved
/// mesh of an ALE step), without copying the mesh.
///
/// # Panics
/// If `coords.len() != mesh.n_nodes()` (a programming error, not bad input).
pub fn mesh_quality_at(mesh: &TriMesh, coords: &[[f64; 2]]) -> MeshQuality {
    assert_eq!(coords.len(), mesh.n_nodes(), "one coordinate per mesh node");
    let mut q = MeshQuality {
        n_elements: mesh.n_elements(),
        min_angle_deg: f64::INFINITY,
        max_angle_deg: 0.0,
        worst_angle_element: 0,
        min_relative_det_j: f64::INFINITY,
        worst_det_j_element: 0,
        min_signed_area: f64::INFINITY,
        n_inverted: 0,
    };
    for (e, el) in mesh.elements.iter().enumerate() {
        let x: [[f64; 2]; 6] = std::array::from_fn(|i| coords[el[i]]);
        let c = [x[0], x[1], x[2]];
        let ang = corner_angles_deg(&c);
        let amin = ang[0].min(ang[1]).min(ang[2]);
        let amax = ang[0].max(ang[1]).max(ang[2]);
        if amin < q.min_angle_deg {
            q.min_angle_deg = amin;
            q.worst_angle_element = e;
        }
        q.max_angle_deg = q.max_angle_deg.max(amax);
        let area = signed_area(&c);
        q.min_signed_area = q.min_signed_area.min(area);
        let rel = if area > 0.0 {
            min_det_j(&x) / (2.0 * area)
        } else {
            f64::NEG_INFINITY
        };
        if rel < q.min_relative_det_j {
            q.min_relative_det_j = rel;
            q.worst_det_j_element = e;
        }
        if !(rel > 0.0) {
            q.n_inverted += 1;
        }
    }
    q
}

/// Per-element smallest corner angle (degrees).
pub fn element_min_angles_deg(mesh: &TriMesh) -> Vec<f64> {
    (0..mesh.n_elements())
        .map(|e| min_angle_deg(&mesh.corner_coords(e)))
        .collect()
}

/// Per-element smallest relative `det J` at the coordinates `coords`.
pub fn element_relative_det_j(mesh: &TriMesh, coords: &[[f64; 2]]) -> Vec<f64> {
    mesh.elements
        .iter()
        .map(|el| min_relative_det_j(&std::array::from_fn(|i| coords[el[i]])))
        .collect()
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
    fn equilateral_angles_and_straight_det() {
        let c = [[0.0, 0.0], [1.0, 0.0], [0.5, 3f64.sqrt() / 2.0]];
        for a in corner_angles_deg(&c) {
            assert!((a - 60.0).abs() < 1e-12);
        }
        assert!((min_relative_det_j(&straight(c)) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn folded_edge_node_is_inverted() {
        let c = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let mut x = straight(c);
        // Pull the edge node of edge 0→1 far inside, past the opposite corner's reach.
        x[3] = [0.5, 0.9];
        assert!(min_relative_det_j(&x) < 0.0);
        // A mild curve stays valid.
        x[3] = [0.5, 0.1];
        assert!(min_relative_det_j(&x) > 0.0);
    }

    #[test]
    fn clockwise_element_is_inverted() {
        let c = [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
        let mesh = TriMesh {
            nodes: straight(c).to_vec(),
            n_vertices: 3,
            elements: vec![[0, 1, 2, 3, 4, 5]],
            boundary: vec![],
            parts: vec![],
        };
        let q = mesh_quality(&mesh);
        assert_eq!(q.n_inverted, 1);
        assert!(q.min_signed_area < 0.0);
    }
}
