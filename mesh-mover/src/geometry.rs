//! Areas of isoparametric P2 meshes (exact: `det J` of a P2 map is quadratic).
//! Element quality itself (angles, relative `det J`, inversion) is the kernel's
//! [`fem_kernel::quality`]; this module only adds what the area-conservation checks need.

use fem_kernel::element::{p2_jacobian, p2_ref_grads, P2Element};
use fem_kernel::mesh::TriMesh;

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

/// `∫_{Ω_e} ∇·w dx` of the P2 field `w` (m/s) over every element of `mesh` at node
/// coordinates `coords` (m), i.e. the rate of change of the element's area that the
/// velocity `w` implies (m²/s per unit depth). Degree-4 rule.
pub fn element_divergence_integrals(
    mesh: &TriMesh,
    coords: &[[f64; 2]],
    w: &[[f64; 2]],
) -> Vec<f64> {
    let mut el = P2Element::new(4);
    mesh.elements
        .iter()
        .map(|c| {
            el.reinit(&std::array::from_fn(|i| coords[c[i]]));
            let mut s = 0.0;
            for q in 0..el.n_q() {
                let mut div = 0.0;
                for i in 0..6 {
                    div += w[c[i]][0] * el.dn[q][i][0] + w[c[i]][1] * el.dn[q][i][1];
                }
                s += div * el.jxw[q];
            }
            s
        })
        .collect()
}

/// Element areas (m²) of `mesh` at `coords` (exact P2 areas).
pub fn element_areas(mesh: &TriMesh, coords: &[[f64; 2]]) -> Vec<f64> {
    mesh.elements
        .iter()
        .map(|c| p2_element_area(&std::array::from_fn(|i| coords[c[i]])))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bulging edge node of height h adds (2/3)·h·|edge| to the area (parabolic segment).
    #[test]
    fn curved_edge_area_is_the_parabolic_segment() {
        let mut y = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [0.5, 0.0],
            [0.5, 0.5],
            [0.0, 0.5],
        ];
        assert!((p2_element_area(&y) - 0.5).abs() < 1e-15);
        y[3][1] = -0.05;
        assert!((p2_element_area(&y) - (0.5 + 2.0 / 3.0 * 0.05)).abs() < 1e-15);
    }
}
