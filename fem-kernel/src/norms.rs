//! Error norms of finite-element fields against exact functions, integrated with
//! a degree-8 rule through the isoparametric P2 element map (so curved elements
//! are integrated over their true, quadratic shape).
//!
//! | function | field | norm |
//! |---|---|---|
//! | [`l2_error_p2`] | P2 scalar (one value per node) | `‖u_h − u‖_L2` |
//! | [`h1_seminorm_error_p2`] | P2 scalar | `‖∇u_h − ∇u‖_L2` |
//! | [`l2_error_p2_vector`] | P2 2-vector | `‖u_h − u‖_L2` |
//! | [`h1_seminorm_error_p2_vector`] | P2 2-vector | `‖∇u_h − ∇u‖_L2` (Frobenius) |
//! | [`l2_error_p1`] | P1 scalar (one value per vertex), optionally mean-free | `‖p_h − p‖_L2` |
//!
//! Norms are in the units of the field times length (2D: `[u]·m`, per unit
//! depth the square root of `[u]²·m²`). A result is never NaN: a non-finite
//! integrand (NaN field values) or an inverted element gives an `Err` naming
//! the offending element.

use crate::element::P2Element;
use crate::mesh::TriMesh;

/// Quadrature degree used by every norm here.
pub const NORM_QUADRATURE_DEGREE: usize = 8;

/// Why a norm could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum NormError {
    /// The field has the wrong length for the mesh.
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// Element with non-positive Jacobian determinant.
    InvertedElement { element: usize },
    /// The integrand is not finite on this element (NaN/inf field or exact value).
    NonFinite { element: usize },
}

impl std::fmt::Display for NormError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NormError::Dimension {
                what,
                expected,
                got,
            } => write!(f, "{what} has length {got}, the mesh needs {expected}"),
            NormError::InvertedElement { element } => {
                write!(f, "element {element} is inverted; cannot integrate over it")
            }
            NormError::NonFinite { element } => write!(
                f,
                "error integrand is not finite on element {element}: the field or the exact function is NaN/inf there"
            ),
        }
    }
}

impl std::error::Error for NormError {}

fn check(what: &'static str, got: usize, expected: usize) -> Result<(), NormError> {
    if got != expected {
        Err(NormError::Dimension {
            what,
            expected,
            got,
        })
    } else {
        Ok(())
    }
}

/// Integrate `integrand(el, q, element_nodes)` over every element, summed; the
/// integrand returns the squared error density at quadrature point `q`.
fn integrate_sq(
    mesh: &TriMesh,
    mut integrand: impl FnMut(&P2Element, usize, &[usize; 6]) -> f64,
) -> Result<f64, NormError> {
    let mut el = P2Element::new(NORM_QUADRATURE_DEGREE);
    let mut total = 0.0;
    for e in 0..mesh.n_elements() {
        let coords = mesh.element_coords(e);
        if !(el.reinit(&coords) > 0.0) {
            return Err(NormError::InvertedElement { element: e });
        }
        let c = &mesh.elements[e];
        let mut s = 0.0;
        for q in 0..el.n_q() {
            s += integrand(&el, q, c) * el.jxw[q];
        }
        if !s.is_finite() {
            return Err(NormError::NonFinite { element: e });
        }
        total += s;
    }
    Ok(total)
}

/// `‖u_h − u‖_L2(Ω)` for a P2 nodal field `u_h` (length `n_nodes`).
pub fn l2_error_p2(
    mesh: &TriMesh,
    u_h: &[f64],
    exact: impl Fn([f64; 2]) -> f64,
) -> Result<f64, NormError> {
    check("P2 field", u_h.len(), mesh.n_nodes())?;
    integrate_sq(mesh, |el, q, c| {
        let uh: f64 = (0..6).map(|i| el.n[q][i] * u_h[c[i]]).sum();
        let d = uh - exact(el.x[q]);
        d * d
    })
    .map(f64::sqrt)
}

/// `‖∇u_h − ∇u‖_L2(Ω)` for a P2 nodal field; `grad_exact(x) = ∇u(x)`.
pub fn h1_seminorm_error_p2(
    mesh: &TriMesh,
    u_h: &[f64],
    grad_exact: impl Fn([f64; 2]) -> [f64; 2],
) -> Result<f64, NormError> {
    check("P2 field", u_h.len(), mesh.n_nodes())?;
    integrate_sq(mesh, |el, q, c| {
        let mut g = [0.0; 2];
        for i in 0..6 {
            g[0] += el.dn[q][i][0] * u_h[c[i]];
            g[1] += el.dn[q][i][1] * u_h[c[i]];
        }
        let ge = grad_exact(el.x[q]);
        (g[0] - ge[0]).powi(2) + (g[1] - ge[1]).powi(2)
    })
    .map(f64::sqrt)
}

/// `‖u_h − u‖_L2(Ω)` for a P2 nodal 2-vector field (e.g. Stokes velocity).
pub fn l2_error_p2_vector(
    mesh: &TriMesh,
    u_h: &[[f64; 2]],
    exact: impl Fn([f64; 2]) -> [f64; 2],
) -> Result<f64, NormError> {
    check("P2 vector field", u_h.len(), mesh.n_nodes())?;
    integrate_sq(mesh, |el, q, c| {
        let mut u = [0.0; 2];
        for i in 0..6 {
            u[0] += el.n[q][i] * u_h[c[i]][0];
            u[1] += el.n[q][i] * u_h[c[i]][1];
        }
        let ue = exact(el.x[q]);
        (u[0] - ue[0]).powi(2) + (u[1] - ue[1]).powi(2)
    })
    .map(f64::sqrt)
}

/// `‖∇u_h − ∇u‖_L2(Ω)` (Frobenius) for a P2 nodal 2-vector field;
/// `grad_exact(x)[c][d] = ∂u_c/∂x_d`.
pub fn h1_seminorm_error_p2_vector(
    mesh: &TriMesh,
    u_h: &[[f64; 2]],
    grad_exact: impl Fn([f64; 2]) -> [[f64; 2]; 2],
) -> Result<f64, NormError> {
    check("P2 vector field", u_h.len(), mesh.n_nodes())?;
    integrate_sq(mesh, |el, q, c| {
        let mut g = [[0.0; 2]; 2];
        for i in 0..6 {
            for comp in 0..2 {
                g[comp][0] += el.dn[q][i][0] * u_h[c[i]][comp];
                g[comp][1] += el.dn[q][i][1] * u_h[c[i]][comp];
            }
        }
        let ge = grad_exact(el.x[q]);
        let mut s = 0.0;
        for comp in 0..2 {
            for d in 0..2 {
                s += (g[comp][d] - ge[comp][d]).powi(2);
            }
        }
        s
    })
    .map(f64::sqrt)
}

/// `‖p_h − p‖_L2(Ω)` for a P1 field on the vertices (length `n_vertices`, e.g.
/// the Taylor–Hood pressure). With `remove_mean`, the mean of `p_h − p` over
/// Ω is subtracted first (pressure determined up to a constant).
pub fn l2_error_p1(
    mesh: &TriMesh,
    p_h: &[f64],
    exact: impl Fn([f64; 2]) -> f64,
    remove_mean: bool,
) -> Result<f64, NormError> {
    check("P1 field", p_h.len(), mesh.n_vertices)?;
    let diff = |el: &P2Element, q: usize, c: &[usize; 6]| -> f64 {
        let ph: f64 = (0..3).map(|i| el.l[q][i] * p_h[c[i]]).sum();
        ph - exact(el.x[q])
    };
    let mean = if remove_mean {
        let area = integrate_sq(mesh, |_, _, _| 1.0)?;
        // integrate_sq sums integrand·jxw, so pass the (signed) difference itself.
        let int = integrate_sq(mesh, |el, q, c| diff(el, q, c))?;
        int / area
    } else {
        0.0
    };
    integrate_sq(mesh, |el, q, c| {
        let d = diff(el, q, c) - mean;
        d * d
    })
    .map(f64::sqrt)
}

/// Observed convergence rates `log(e_k/e_{k+1}) / log(h_k/h_{k+1})` of a
/// sequence of errors at mesh sizes `h` (any consistent measure, e.g.
/// `1/sqrt(n_dofs)`).
pub fn observed_rates(h: &[f64], err: &[f64]) -> Vec<f64> {
    h.windows(2)
        .zip(err.windows(2))
        .map(|(h, e)| (e[0] / e[1]).ln() / (h[0] / h[1]).ln())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::test_mesh::unit_square;

    #[test]
    fn norms_of_interpolated_quadratics_vanish_and_known_values() {
        let mesh = unit_square(3);
        let u = |x: [f64; 2]| x[0] * x[0] + 2.0 * x[0] * x[1] - x[1];
        let gu = |x: [f64; 2]| [2.0 * x[0] + 2.0 * x[1], 2.0 * x[0] - 1.0];
        let uh: Vec<f64> = mesh.nodes.iter().map(|&p| u(p)).collect();
        assert!(l2_error_p2(&mesh, &uh, u).unwrap() < 1e-13);
        assert!(h1_seminorm_error_p2(&mesh, &uh, gu).unwrap() < 1e-13);
        // Against zero: ‖1‖ = 1 on the unit square, ‖x‖ = 1/√3, |x|_H1 = 1.
        let one = vec![1.0; mesh.n_nodes()];
        assert!((l2_error_p2(&mesh, &one, |_| 0.0).unwrap() - 1.0).abs() < 1e-13);
        let xs: Vec<f64> = mesh.nodes.iter().map(|p| p[0]).collect();
        assert!((l2_error_p2(&mesh, &xs, |_| 0.0).unwrap() - (1.0f64 / 3.0).sqrt()).abs() < 1e-13);
        assert!((h1_seminorm_error_p2(&mesh, &xs, |_| [0.0, 0.0]).unwrap() - 1.0).abs() < 1e-13);
        // Vector versions.
        let v: Vec<[f64; 2]> = mesh.nodes.iter().map(|&p| [u(p), p[1]]).collect();
        assert!(l2_error_p2_vector(&mesh, &v, |p| [u(p), p[1]]).unwrap() < 1e-13);
        let gv = |p: [f64; 2]| [gu(p), [0.0, 1.0]];
        assert!(h1_seminorm_error_p2_vector(&mesh, &v, gv).unwrap() < 1e-13);
        // P1: p = x + y exact; constant offset removed by the mean option.
        let p: Vec<f64> = mesh.nodes[..mesh.n_vertices]
            .iter()
            .map(|q| q[0] + q[1] + 5.0)
            .collect();
        let e_raw = l2_error_p1(&mesh, &p, |q| q[0] + q[1], false).unwrap();
        assert!((e_raw - 5.0).abs() < 1e-12);
        assert!(l2_error_p1(&mesh, &p, |q| q[0] + q[1], true).unwrap() < 1e-12);
        assert!(matches!(
            l2_error_p2(&mesh, &p, u),
            Err(NormError::Dimension { .. })
        ));
        let mut bad = uh.clone();
        bad[0] = f64::NAN;
        assert!(matches!(
            l2_error_p2(&mesh, &bad, u),
            Err(NormError::NonFinite { .. })
        ));
    }

    #[test]
    fn rates_of_a_power_law() {
        let h = [0.1, 0.05, 0.025];
        let e: Vec<f64> = h.iter().map(|h: &f64| 3.0 * h.powi(3)).collect();
        for r in observed_rates(&h, &e) {
            assert!((r - 3.0).abs() < 1e-12);
        }
    }
}
