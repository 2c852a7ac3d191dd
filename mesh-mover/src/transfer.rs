//! Point location in a P2 mesh and interpolation of nodal fields from one mesh to
//! another (field transfer across a remesh).
//!
//! [`PointLocator`] buckets the elements of a mesh (at given node coordinates) in a
//! uniform grid and finds, for a query point `x`, an element `e` and reference
//! coordinates `ξ` with `x_e(ξ) = x` by Newton's method on the isoparametric
//! (quadratic) map. [`NodalTransfer`] stores, for every target point, that element
//! and the six P2 basis values `Nₖ(ξ)` (and the three P1 values `Lₖ(ξ)`), so any
//! number of fields — velocity history `uⁿ, uⁿ⁻¹`, node position history — can then
//! be moved with one weighted sum each.
//!
//! Exactness: P2 interpolation through the isoparametric map reproduces every field
//! that is linear in the physical coordinates (and every P2 field on straight
//! elements) exactly, up to the Newton tolerance (1e-14 relative).

use fem_kernel::element::{p1_values, p2_jacobian, p2_map, p2_ref_grads, p2_values};
use fem_kernel::mesh::TriMesh;
use serde::{Deserialize, Serialize};

/// Where one point was found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Location {
    /// Element of the source mesh.
    pub element: usize,
    /// Reference coordinates `(ξ, η)` in that element.
    pub xi: [f64; 2],
    /// How far outside the reference triangle `ξ` lies, in barycentric units
    /// (0 when inside). Nonzero only when the point is outside every element (it was
    /// then projected onto the nearest element and the field is extrapolated).
    pub outside: f64,
}

/// Uniform-grid bucket search over the elements of a P2 mesh.
#[derive(Clone, Debug)]
pub struct PointLocator<'a> {
    mesh: &'a TriMesh,
    coords: &'a [[f64; 2]],
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: elements overlapping each cell.
    cell_ptr: Vec<usize>,
    cell_elems: Vec<u32>,
}

fn element_coords(mesh: &TriMesh, coords: &[[f64; 2]], e: usize) -> [[f64; 2]; 6] {
    let c = &mesh.elements[e];
    std::array::from_fn(|i| coords[c[i]])
}

/// Bounding box of a P2 element including the Bézier control points of its edges
/// (the curved element lies inside the convex hull of those).
fn element_bbox(x: &[[f64; 2]; 6]) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |p: [f64; 2]| {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    };
    for p in &x[..3] {
        add(*p);
    }
    for (k, &(i, j)) in fem_kernel::mesh::EDGE_CORNERS.iter().enumerate() {
        let m = x[3 + k];
        add([
            2.0 * m[0] - 0.5 * (x[i][0] + x[j][0]),
            2.0 * m[1] - 0.5 * (x[i][1] + x[j][1]),
        ]);
    }
    b
}

/// Distance of `ξ` outside the reference triangle (0 inside), barycentric units.
fn outside_measure(xi: [f64; 2]) -> f64 {
    let l = p1_values(xi);
    l.iter().map(|v| (-v).max(0.0)).sum()
}

/// Invert the P2 map of one element by Newton from the straight-triangle guess.
/// Returns `ξ` (possibly outside the reference triangle) or `None` if Newton fails.
pub fn invert_p2_map(x: &[[f64; 2]; 6], p: [f64; 2]) -> Option<[f64; 2]> {
    // Initial guess: affine map through the corners.
    let (a, b, c) = (x[0], x[1], x[2]);
    let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let det = e1[0] * e2[1] - e1[1] * e2[0];
    if det.abs() < 1e-300 {
        return None;
    }
    let r = [p[0] - a[0], p[1] - a[1]];
    let mut xi = [
        (r[0] * e2[1] - r[1] * e2[0]) / det,
        (e1[0] * r[1] - e1[1] * r[0]) / det,
    ];
    let scale = det.abs().sqrt();
    for _ in 0..30 {
        let f = p2_map(x, xi);
        let res = [p[0] - f[0], p[1] - f[1]];
        if res[0].hypot(res[1]) <= 1e-14 * scale {
            return Some(xi);
        }
        let j = p2_jacobian(x, &p2_ref_grads(xi));
        // j[a][c] = ∂x_c/∂ξ_a; solve Σ_a j[a][c] dξ_a = res_c.
        let d = j[0][0] * j[1][1] - j[1][0] * j[0][1];
        if d.abs() < 1e-300 || !d.is_finite() {
            return None;
        }
        let dxi0 = (res[0] * j[1][1] - res[1] * j[1][0]) / d;
        let dxi1 = (j[0][0] * res[1] - j[0][1] * res[0]) / d;
        xi[0] += dxi0;
        xi[1] += dxi1;
        if !(xi[0].is_finite() && xi[1].is_finite()) || xi[0].abs() > 10.0 || xi[1].abs() > 10.0 {
            return None;
        }
    }
    let f = p2_map(x, xi);
    ((p[0] - f[0]).hypot(p[1] - f[1]) <= 1e-10 * scale).then_some(xi)
}

impl<'a> PointLocator<'a> {
    /// Build the bucket grid for `mesh` at node coordinates `coords` (one per node).
    pub fn new(mesh: &'a TriMesh, coords: &'a [[f64; 2]]) -> Self {
        assert_eq!(
            coords.len(),
            mesh.nodes.len(),
            "one coordinate per mesh node"
        );
        let ne = mesh.elements.len();
        let boxes: Vec<[f64; 4]> = (0..ne)
            .map(|e| element_bbox(&element_coords(mesh, coords, e)))
            .collect();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for b in &boxes {
            lo = [lo[0].min(b[0]), lo[1].min(b[1])];
            hi = [hi[0].max(b[2]), hi[1].max(b[3])];
        }
        let w = (hi[0] - lo[0]).max(1e-300);
        let h = (hi[1] - lo[1]).max(1e-300);
        // About one element per cell on average.
        let cell = ((w * h) / ne.max(1) as f64).sqrt().max(1e-300);
        let nx = ((w / cell).ceil() as usize).clamp(1, 4096);
        let ny = ((h / cell).ceil() as usize).clamp(1, 4096);
        let cell = (w / nx as f64).max(h / ny as f64);
        let mut counts = vec![0usize; nx * ny + 1];
        let range = |b: &[f64; 4]| {
            let i0 = (((b[0] - lo[0]) / cell).floor() as isize).clamp(0, nx as isize - 1) as usize;
            let i1 = (((b[2] - lo[0]) / cell).floor() as isize).clamp(0, nx as isize - 1) as usize;
            let j0 = (((b[1] - lo[1]) / cell).floor() as isize).clamp(0, ny as isize - 1) as usize;
            let j1 = (((b[3] - lo[1]) / cell).floor() as isize).clamp(0, ny as isize - 1) as usize;
            (i0, i1, j0, j1)
        };
        for b in &boxes {
            let (i0, i1, j0, j1) = range(b);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    counts[j * nx + i + 1] += 1;
                }
            }
        }
        for k in 1..counts.len() {
            counts[k] += counts[k - 1];
        }
        let mut fill = counts.clone();
        let mut cell_elems = vec![0u32; counts[nx * ny]];
        for (e, b) in boxes.iter().enumerate() {
            let (i0, i1, j0, j1) = range(b);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = j * nx + i;
                    cell_elems[fill[c]] = e as u32;
                    fill[c] += 1;
                }
            }
        }
        PointLocator {
            mesh,
            coords,
            origin: lo,
            cell,
            nx,
            ny,
            cell_ptr: counts,
            cell_elems,
        }
    }

    fn cell_of(&self, p: [f64; 2]) -> (isize, isize) {
        (
            ((p[0] - self.origin[0]) / self.cell).floor() as isize,
            ((p[1] - self.origin[1]) / self.cell).floor() as isize,
        )
    }

    /// Locate `p`. Tries the elements of the point's cell first, then rings of
    /// neighbouring cells; if no element contains `p` (within 1e-10 barycentric),
    /// returns the element whose inverse map is closest (`outside > 0`).
    /// Returns `None` only if the mesh is empty.
    pub fn locate(&self, p: [f64; 2]) -> Option<Location> {
        let (ci, cj) = self.cell_of(p);
        let mut best: Option<Location> = None;
        let max_ring = self.nx.max(self.ny) as isize;
        for ring in 0..=max_ring {
            for j in (cj - ring)..=(cj + ring) {
                for i in (ci - ring)..=(ci + ring) {
                    if ring > 0 && (j - cj).abs() != ring && (i - ci).abs() != ring {
                        continue; // only the ring's boundary cells
                    }
                    if i < 0 || j < 0 || i >= self.nx as isize || j >= self.ny as isize {
                        continue;
                    }
                    let c = j as usize * self.nx + i as usize;
                    for &e in &self.cell_elems[self.cell_ptr[c]..self.cell_ptr[c + 1]] {
                        let e = e as usize;
                        let x = element_coords(self.mesh, self.coords, e);
                        if let Some(xi) = invert_p2_map(&x, p) {
                            let out = outside_measure(xi);
                            if out <= 1e-10 {
                                return Some(Location {
                                    element: e,
                                    xi,
                                    outside: 0.0,
                                });
                            }
                            if best.map_or(true, |b| out < b.outside) {
                                best = Some(Location {
                                    element: e,
                                    xi,
                                    outside: out,
                                });
                            }
                        }
                    }
                }
            }
            // A point inside the grid but in no element (outside the domain):
            // accept the best candidate once a ring beyond its cell was searched.
            if ring >= 1 && best.is_some() {
                break;
            }
        }
        best.map(|mut b| {
            // Project onto the reference triangle so extrapolation stays bounded.
            let l = p1_values(b.xi).map(|v| v.max(0.0));
            let s: f64 = l.iter().sum();
            b.xi = [l[1] / s, l[2] / s];
            b
        })
    }
}

/// Interpolation weights from a source mesh to a list of target points.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NodalTransfer {
    /// Source element of each target point.
    pub element: Vec<usize>,
    /// P2 basis values `Nₖ(ξ)` of each target point in its source element.
    pub p2_weights: Vec<[f64; 6]>,
    /// P1 (barycentric) values `Lₖ(ξ)` of each target point.
    pub p1_weights: Vec<[f64; 3]>,
    /// Source connectivity used (copied so the transfer is self-contained).
    source_elements: Vec<[usize; 6]>,
    /// Number of source nodes.
    pub n_source_nodes: usize,
    /// Number of target points that lay outside every source element (extrapolated).
    pub n_outside: usize,
    /// Largest barycentric distance outside the source element among those.
    pub max_outside: f64,
}

/// Why a transfer could not be built or applied.
#[derive(Clone, Debug, PartialEq)]
pub enum TransferError {
    /// The source mesh has no elements.
    EmptySource,
    /// A field has the wrong length.
    FieldLength { expected: usize, got: usize },
    /// A target point is not finite.
    NonFiniteTarget { index: usize },
}

impl std::fmt::Display for TransferError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TransferError::EmptySource => write!(f, "field transfer: the source mesh has no elements"),
            TransferError::FieldLength { expected, got } => write!(
                f,
                "field transfer: the source field has {got} values, expected one per source node ({expected})"
            ),
            TransferError::NonFiniteTarget { index } => {
                write!(f, "field transfer: target point {index} is not finite")
            }
        }
    }
}

impl std::error::Error for TransferError {}

impl NodalTransfer {
    /// Locate every point of `targets` in `source` (at node coordinates
    /// `source_coords`) and store the interpolation weights.
    pub fn new(
        source: &TriMesh,
        source_coords: &[[f64; 2]],
        targets: &[[f64; 2]],
    ) -> Result<Self, TransferError> {
        if source.elements.is_empty() {
            return Err(TransferError::EmptySource);
        }
        if source_coords.len() != source.nodes.len() {
            return Err(TransferError::FieldLength {
                expected: source.nodes.len(),
                got: source_coords.len(),
            });
        }
        let loc = PointLocator::new(source, source_coords);
        let mut t = NodalTransfer {
            element: Vec::with_capacity(targets.len()),
            p2_weights: Vec::with_capacity(targets.len()),
            p1_weights: Vec::with_capacity(targets.len()),
            source_elements: source.elements.clone(),
            n_source_nodes: source.nodes.len(),
            n_outside: 0,
            max_outside: 0.0,
        };
        for (i, &p) in targets.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(TransferError::NonFiniteTarget { index: i });
            }
            let l = loc.locate(p).ok_or(TransferError::EmptySource)?;
            if l.outside > 0.0 {
                t.n_outside += 1;
                t.max_outside = t.max_outside.max(l.outside);
            }
            t.element.push(l.element);
            t.p2_weights.push(p2_values(l.xi));
            t.p1_weights.push(p1_values(l.xi));
        }
        if t.n_outside > 0 {
            tracing::debug!(
                n_outside = t.n_outside,
                max_outside = t.max_outside,
                "field transfer: some target points lie outside the source mesh (extrapolated)"
            );
        }
        Ok(t)
    }

    /// Number of target points.
    pub fn len(&self) -> usize {
        self.element.len()
    }

    /// True when there are no target points.
    pub fn is_empty(&self) -> bool {
        self.element.is_empty()
    }

    fn check(&self, n: usize) -> Result<(), TransferError> {
        if n != self.n_source_nodes {
            return Err(TransferError::FieldLength {
                expected: self.n_source_nodes,
                got: n,
            });
        }
        Ok(())
    }

    /// Interpolate a P2 nodal field with `N` components per node (e.g. `[f64; 2]`
    /// velocity in m/s, node positions in m).
    pub fn apply<const N: usize>(
        &self,
        field: &[[f64; N]],
    ) -> Result<Vec<[f64; N]>, TransferError> {
        self.check(field.len())?;
        Ok(self
            .element
            .iter()
            .zip(&self.p2_weights)
            .map(|(&e, w)| {
                let c = &self.source_elements[e];
                let mut v = [0.0; N];
                for k in 0..6 {
                    for (a, va) in v.iter_mut().enumerate() {
                        *va += w[k] * field[c[k]][a];
                    }
                }
                v
            })
            .collect())
    }

    /// Interpolate a scalar P2 nodal field.
    pub fn apply_scalar(&self, field: &[f64]) -> Result<Vec<f64>, TransferError> {
        self.check(field.len())?;
        Ok(self
            .element
            .iter()
            .zip(&self.p2_weights)
            .map(|(&e, w)| {
                let c = &self.source_elements[e];
                (0..6).map(|k| w[k] * field[c[k]]).sum()
            })
            .collect())
    }

    /// Interpolate a P1 field given on the source vertices (`field.len()` = number of
    /// source vertices, e.g. a Taylor–Hood pressure in Pa), with the barycentric
    /// weights of the reference point.
    pub fn apply_p1(&self, field: &[f64]) -> Result<Vec<f64>, TransferError> {
        let max_vertex = self
            .source_elements
            .iter()
            .flat_map(|c| c[..3].iter())
            .max()
            .copied()
            .unwrap_or(0);
        if field.len() <= max_vertex {
            return Err(TransferError::FieldLength {
                expected: max_vertex + 1,
                got: field.len(),
            });
        }
        Ok(self
            .element
            .iter()
            .zip(&self.p1_weights)
            .map(|(&e, w)| {
                let c = &self.source_elements[e];
                (0..3).map(|k| w[k] * field[c[k]]).sum()
            })
            .collect())
    }
}

/// One-shot convenience: interpolate the P2 field `field` (on `source` at
/// `source_coords`) at the points `targets`.
pub fn transfer<const N: usize>(
    source: &TriMesh,
    source_coords: &[[f64; 2]],
    field: &[[f64; N]],
    targets: &[[f64; 2]],
) -> Result<Vec<[f64; N]>, TransferError> {
    NodalTransfer::new(source, source_coords, targets)?.apply(field)
}
