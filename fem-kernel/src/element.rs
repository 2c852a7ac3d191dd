//! Lagrange bases on the reference triangle and the isoparametric P2 element map.
//!
//! Reference triangle corners (0,0), (1,0), (0,1); node numbering as in
//! [`crate::mesh`]. With barycentric `L0 = 1 − ξ − η`, `L1 = ξ`, `L2 = η`:
//!
//! * P1: `Nᵢ = Lᵢ`
//! * P2: corners `Nᵢ = Lᵢ(2Lᵢ − 1)`; edges `N₃ = 4L0L1`, `N₄ = 4L1L2`, `N₅ = 4L2L0`.
//!
//! [`P2Element`] tabulates both bases at a quadrature rule once and, per element,
//! computes the physical gradients and `|J|·w` through the quadratic
//! (isoparametric) geometry map `x(ξ) = Σ xₖ Nₖ(ξ)`.

use crate::quadrature::TriQuadrature;

/// P1 basis values at reference point `p`.
#[inline]
pub fn p1_values(p: [f64; 2]) -> [f64; 3] {
    [1.0 - p[0] - p[1], p[0], p[1]]
}

/// Reference gradients of the P1 basis (constant).
pub const P1_REF_GRADS: [[f64; 2]; 3] = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];

/// P2 basis values at reference point `p`.
#[inline]
pub fn p2_values(p: [f64; 2]) -> [f64; 6] {
    let (l1, l2) = (p[0], p[1]);
    let l0 = 1.0 - l1 - l2;
    [
        l0 * (2.0 * l0 - 1.0),
        l1 * (2.0 * l1 - 1.0),
        l2 * (2.0 * l2 - 1.0),
        4.0 * l0 * l1,
        4.0 * l1 * l2,
        4.0 * l2 * l0,
    ]
}

/// Reference gradients `∂Nᵢ/∂(ξ, η)` of the P2 basis at `p`.
#[inline]
pub fn p2_ref_grads(p: [f64; 2]) -> [[f64; 2]; 6] {
    let (l1, l2) = (p[0], p[1]);
    let l0 = 1.0 - l1 - l2;
    [
        [-(4.0 * l0 - 1.0), -(4.0 * l0 - 1.0)],
        [4.0 * l1 - 1.0, 0.0],
        [0.0, 4.0 * l2 - 1.0],
        [4.0 * (l0 - l1), -4.0 * l1],
        [4.0 * l2, 4.0 * l1],
        [-4.0 * l2, 4.0 * (l0 - l2)],
    ]
}

/// Reference coordinates of the six P2 nodes.
pub const P2_REF_NODES: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [1.0, 0.0],
    [0.0, 1.0],
    [0.5, 0.0],
    [0.5, 0.5],
    [0.0, 0.5],
];

/// Jacobian `J = ∂x/∂ξ` (column-major as `[[∂x/∂ξ, ∂y/∂ξ], [∂x/∂η, ∂y/∂η]]`,
/// i.e. `j[a][c] = ∂x_c/∂ξ_a`) of the P2 map at reference point with gradients `dn`.
#[inline]
pub fn p2_jacobian(coords: &[[f64; 2]; 6], dn: &[[f64; 2]; 6]) -> [[f64; 2]; 2] {
    let mut j = [[0.0; 2]; 2];
    for k in 0..6 {
        for a in 0..2 {
            for c in 0..2 {
                j[a][c] += dn[k][a] * coords[k][c];
            }
        }
    }
    j
}

/// Map a reference point to physical coordinates through the P2 map.
pub fn p2_map(coords: &[[f64; 2]; 6], p: [f64; 2]) -> [f64; 2] {
    let n = p2_values(p);
    let mut x = [0.0; 2];
    for k in 0..6 {
        x[0] += n[k] * coords[k][0];
        x[1] += n[k] * coords[k][1];
    }
    x
}

/// Bases tabulated at a quadrature rule, plus per-element physical quantities
/// refreshed by [`P2Element::reinit`]. Reuse one value per thread: `reinit`
/// allocates nothing.
#[derive(Clone, Debug)]
pub struct P2Element {
    /// The quadrature rule used.
    pub quad: TriQuadrature,
    /// P2 values `n[q][i]` at each quadrature point.
    pub n: Vec<[f64; 6]>,
    /// P1 values `l[q][i]` at each quadrature point.
    pub l: Vec<[f64; 3]>,
    ref_dn: Vec<[[f64; 2]; 6]>,
    /// Physical P2 gradients `dn[q][i] = ∇Nᵢ(x_q)` after `reinit`.
    pub dn: Vec<[[f64; 2]; 6]>,
    /// Physical P1 gradients `dl[q][i]` after `reinit` (through the same P2 map).
    pub dl: Vec<[[f64; 2]; 3]>,
    /// `|det J| · w_q` after `reinit`.
    pub jxw: Vec<f64>,
    /// Signed `det J` at each quadrature point after `reinit`.
    pub det_j: Vec<f64>,
    /// Physical coordinates of the quadrature points after `reinit`.
    pub x: Vec<[f64; 2]>,
}

impl P2Element {
    /// Tabulate for a rule exact to `degree`.
    pub fn new(degree: usize) -> Self {
        let quad = TriQuadrature::exact_to(degree);
        let nq = quad.len();
        P2Element {
            n: quad.points.iter().map(|&p| p2_values(p)).collect(),
            l: quad.points.iter().map(|&p| p1_values(p)).collect(),
            ref_dn: quad.points.iter().map(|&p| p2_ref_grads(p)).collect(),
            dn: vec![[[0.0; 2]; 6]; nq],
            dl: vec![[[0.0; 2]; 3]; nq],
            jxw: vec![0.0; nq],
            det_j: vec![0.0; nq],
            x: vec![[0.0; 2]; nq],
            quad,
        }
    }

    /// Number of quadrature points.
    pub fn n_q(&self) -> usize {
        self.quad.len()
    }

    /// Recompute physical gradients, `|J|w` and points for an element with the six
    /// node coordinates `coords`. Returns the minimum signed `det J` over the
    /// quadrature points (≤ 0 means the element is inverted there).
    pub fn reinit(&mut self, coords: &[[f64; 2]; 6]) -> f64 {
        let mut min_det = f64::INFINITY;
        for q in 0..self.quad.len() {
            let j = p2_jacobian(coords, &self.ref_dn[q]);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            min_det = min_det.min(det);
            let inv = 1.0 / det;
            // ∇_x N = J⁻ᵀ ∇_ξ N with j[a][c] = ∂x_c/∂ξ_a:
            // ∂N/∂x_c = Σ_a (J⁻¹)[c][a]... written out for 2×2.
            let g = |d: [f64; 2]| -> [f64; 2] {
                [
                    inv * (j[1][1] * d[0] - j[0][1] * d[1]),
                    inv * (-j[1][0] * d[0] + j[0][0] * d[1]),
                ]
            };
            for i in 0..6 {
                self.dn[q][i] = g(self.ref_dn[q][i]);
            }
            for i in 0..3 {
                self.dl[q][i] = g(crate::element::P1_REF_GRADS[i]);
            }
            self.det_j[q] = det;
            self.jxw[q] = det.abs() * self.quad.weights[q];
            let mut x = [0.0; 2];
            for k in 0..6 {
                x[0] += self.n[q][k] * coords[k][0];
                x[1] += self.n[q][k] * coords[k][1];
            }
            self.x[q] = x;
        }
        min_det
    }
}

/// Geometry of one P2 boundary edge sampled at a line rule: points, outward unit
/// normals (domain on the left of `start → end`), and `|dx/ds|·w`.
#[derive(Clone, Debug)]
pub struct EdgeSample {
    /// Physical points.
    pub x: Vec<[f64; 2]>,
    /// Outward unit normals.
    pub normal: Vec<[f64; 2]>,
    /// Line element times weight.
    pub jxw: Vec<f64>,
    /// Quadratic edge shape values `[start, end, middle]` at each point.
    pub n: Vec<[f64; 3]>,
}

/// Quadratic 1D shape functions on `[0,1]` for nodes `[start (s=0), end (s=1), middle (s=½)]`.
#[inline]
pub fn edge_p2_values(s: f64) -> [f64; 3] {
    [
        (1.0 - s) * (1.0 - 2.0 * s),
        s * (2.0 * s - 1.0),
        4.0 * s * (1.0 - s),
    ]
}

/// Derivatives of [`edge_p2_values`] with respect to `s`.
#[inline]
pub fn edge_p2_derivs(s: f64) -> [f64; 3] {
    [4.0 * s - 3.0, 4.0 * s - 1.0, 4.0 - 8.0 * s]
}

impl EdgeSample {
    /// Sample a quadratic edge with nodes `[start, end, middle]` at `rule`.
    pub fn new(nodes: [[f64; 2]; 3], rule: &crate::quadrature::LineQuadrature) -> Self {
        let mut out = EdgeSample {
            x: Vec::with_capacity(rule.points.len()),
            normal: Vec::with_capacity(rule.points.len()),
            jxw: Vec::with_capacity(rule.points.len()),
            n: Vec::with_capacity(rule.points.len()),
        };
        for (&s, &w) in rule.points.iter().zip(&rule.weights) {
            let n = edge_p2_values(s);
            let d = edge_p2_derivs(s);
            let mut x = [0.0; 2];
            let mut t = [0.0; 2];
            for k in 0..3 {
                x[0] += n[k] * nodes[k][0];
                x[1] += n[k] * nodes[k][1];
                t[0] += d[k] * nodes[k][0];
                t[1] += d[k] * nodes[k][1];
            }
            let len = (t[0] * t[0] + t[1] * t[1]).sqrt();
            out.x.push(x);
            out.normal.push([t[1] / len, -t[0] / len]);
            out.jxw.push(len * w);
            out.n.push(n);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p2_partition_of_unity_and_zero_gradient_sum() {
        for &p in &[[0.1, 0.2], [0.3, 0.3], [0.7, 0.05], [0.0, 1.0]] {
            let n = p2_values(p);
            assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            let g = p2_ref_grads(p);
            let sx: f64 = g.iter().map(|d| d[0]).sum();
            let sy: f64 = g.iter().map(|d| d[1]).sum();
            assert!(sx.abs() < 1e-14 && sy.abs() < 1e-14);
        }
    }

    #[test]
    fn p2_is_nodal() {
        for (i, &p) in P2_REF_NODES.iter().enumerate() {
            let n = p2_values(p);
            for (j, v) in n.iter().enumerate() {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn p2_gradients_match_finite_differences() {
        let p = [0.21, 0.33];
        let h = 1e-6;
        let g = p2_ref_grads(p);
        for a in 0..2 {
            let mut pp = p;
            let mut pm = p;
            pp[a] += h;
            pm[a] -= h;
            let (np, nm) = (p2_values(pp), p2_values(pm));
            for i in 0..6 {
                let fd = (np[i] - nm[i]) / (2.0 * h);
                assert!((fd - g[i][a]).abs() < 1e-8, "node {i} dir {a}");
            }
        }
    }

    /// Physical gradients reproduce a quadratic field exactly on a curved element.
    #[test]
    fn isoparametric_gradient_of_quadratic_field() {
        let mut coords = [[0.0; 2]; 6];
        let corners = [[0.0, 0.0], [2.0, 0.1], [0.3, 1.5]];
        for i in 0..3 {
            coords[i] = corners[i];
        }
        for (k, &(a, b)) in crate::mesh::EDGE_CORNERS.iter().enumerate() {
            coords[3 + k] = [
                0.5 * (corners[a][0] + corners[b][0]),
                0.5 * (corners[a][1] + corners[b][1]),
            ];
        }
        coords[4][0] += 0.1; // curve edge 1-2
        let mut el = P2Element::new(4);
        assert!(el.reinit(&coords) > 0.0);
        // f = x: its P2-isoparametric interpolant is exact (x is in the span).
        for q in 0..el.n_q() {
            let mut gx = [0.0; 2];
            for i in 0..6 {
                gx[0] += coords[i][0] * el.dn[q][i][0];
                gx[1] += coords[i][0] * el.dn[q][i][1];
            }
            assert!((gx[0] - 1.0).abs() < 1e-13 && gx[1].abs() < 1e-13);
        }
    }
}
