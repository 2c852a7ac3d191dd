//! Point location in a P2 triangle mesh: a uniform bucket grid over element
//! bounding boxes, then the inverse isoparametric map by Newton iteration.
//! Used to evaluate the P1 pressure and P2 velocity at arbitrary points
//! (e.g. the Schäfer–Turek pressure difference Δp = p(a₁) − p(a₂)).

use fem_kernel::element::{p2_jacobian, p2_map, p2_ref_grads};
use fem_kernel::mesh::TriMesh;

/// Bucket grid over the elements of a mesh (in the coordinates it was built with).
#[derive(Clone, Debug)]
pub struct PointLocator {
    origin: [f64; 2],
    cell: [f64; 2],
    dims: [usize; 2],
    buckets: Vec<Vec<u32>>,
}

/// A located point: element and reference coordinates (ξ, η).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Location {
    /// Element index.
    pub element: usize,
    /// Reference coordinates in that element.
    pub xi: [f64; 2],
}

impl PointLocator {
    /// Build for `mesh` with node coordinates `coords`.
    pub fn new(mesh: &TriMesh, coords: &[[f64; 2]]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for x in coords {
            for c in 0..2 {
                lo[c] = lo[c].min(x[c]);
                hi[c] = hi[c].max(x[c]);
            }
        }
        let ne = mesh.n_elements().max(1);
        let side = (ne as f64).sqrt().ceil() as usize;
        let dims = [side.max(1), side.max(1)];
        let cell = [
            ((hi[0] - lo[0]) / dims[0] as f64).max(1e-300),
            ((hi[1] - lo[1]) / dims[1] as f64).max(1e-300),
        ];
        let mut buckets = vec![Vec::new(); dims[0] * dims[1]];
        for (e, el) in mesh.elements.iter().enumerate() {
            let mut blo = [f64::INFINITY; 2];
            let mut bhi = [f64::NEG_INFINITY; 2];
            for &k in el {
                for c in 0..2 {
                    blo[c] = blo[c].min(coords[k][c]);
                    bhi[c] = bhi[c].max(coords[k][c]);
                }
            }
            let i0 = Self::index(lo[0], cell[0], dims[0], blo[0]);
            let i1 = Self::index(lo[0], cell[0], dims[0], bhi[0]);
            let j0 = Self::index(lo[1], cell[1], dims[1], blo[1]);
            let j1 = Self::index(lo[1], cell[1], dims[1], bhi[1]);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    buckets[j * dims[0] + i].push(e as u32);
                }
            }
        }
        PointLocator {
            origin: lo,
            cell,
            dims,
            buckets,
        }
    }

    fn index(o: f64, h: f64, n: usize, x: f64) -> usize {
        let i = ((x - o) / h).floor();
        if i < 0.0 {
            0
        } else {
            (i as usize).min(n - 1)
        }
    }

    /// Find the element containing `p` (tolerance 1e-10 in reference coordinates).
    pub fn locate(&self, mesh: &TriMesh, coords: &[[f64; 2]], p: [f64; 2]) -> Option<Location> {
        let i = Self::index(self.origin[0], self.cell[0], self.dims[0], p[0]);
        let j = Self::index(self.origin[1], self.cell[1], self.dims[1], p[1]);
        let mut best: Option<(f64, Location)> = None;
        for &e in &self.buckets[j * self.dims[0] + i] {
            let el = &mesh.elements[e as usize];
            let c: [[f64; 2]; 6] = std::array::from_fn(|k| coords[el[k]]);
            if let Some(xi) = inverse_map(&c, p) {
                let l0 = 1.0 - xi[0] - xi[1];
                let outside = (-xi[0]).max(-xi[1]).max(-l0);
                if outside <= 1e-10 {
                    return Some(Location {
                        element: e as usize,
                        xi,
                    });
                }
                if outside < 1e-6 && best.map_or(true, |b| outside < b.0) {
                    best = Some((
                        outside,
                        Location {
                            element: e as usize,
                            xi,
                        },
                    ));
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// Reference coordinates of physical point `p` in a P2 element (Newton from the
/// affine guess). None if Newton fails to converge.
pub fn inverse_map(c: &[[f64; 2]; 6], p: [f64; 2]) -> Option<[f64; 2]> {
    // affine guess from the corners
    let (a, b, d) = (c[0], c[1], c[2]);
    let m = [[b[0] - a[0], d[0] - a[0]], [b[1] - a[1], d[1] - a[1]]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if det.abs() < 1e-300 {
        return None;
    }
    let r = [p[0] - a[0], p[1] - a[1]];
    let mut xi = [
        (m[1][1] * r[0] - m[0][1] * r[1]) / det,
        (-m[1][0] * r[0] + m[0][0] * r[1]) / det,
    ];
    let scale = det.abs().sqrt();
    for _ in 0..20 {
        let x = p2_map(c, xi);
        let res = [x[0] - p[0], x[1] - p[1]];
        if (res[0] * res[0] + res[1] * res[1]).sqrt() < 1e-14 * scale.max(1e-300) {
            return Some(xi);
        }
        let j = p2_jacobian(c, &p2_ref_grads(xi)); // j[a][c] = ∂x_c/∂ξ_a
        let dt = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if dt.abs() < 1e-300 {
            return None;
        }
        // solve Jᵀ-ish: [∂x/∂ξ ∂x/∂η; ∂y/∂ξ ∂y/∂η] δ = res
        let (a11, a12, a21, a22) = (j[0][0], j[1][0], j[0][1], j[1][1]);
        let d0 = (a22 * res[0] - a12 * res[1]) / dt;
        let d1 = (-a21 * res[0] + a11 * res[1]) / dt;
        xi[0] -= d0;
        xi[1] -= d1;
        if !(xi[0].is_finite() && xi[1].is_finite()) {
            return None;
        }
    }
    let x = p2_map(c, xi);
    let res = ((x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2)).sqrt();
    (res < 1e-9 * scale).then_some(xi)
}
