//! Point location in a P2 (isoparametric, possibly curved) triangle mesh.
//!
//! [`PointLocator`] buckets the elements of a mesh (at given node coordinates) in a
//! uniform grid over their bounding boxes, and finds, for a query point `p`, an
//! element `e` and reference coordinates `ξ` with `x_e(ξ) = p` by Newton's method on
//! the quadratic map ([`invert_p2_map`]). The boxes include the Bézier control
//! points of the curved edges, so a point between a curved edge and its chord is
//! found in its element. A point in no element gets the element whose inverse map
//! lies nearest to the reference triangle ([`Location::outside`] > 0, ξ projected
//! onto the triangle), so callers that extrapolate (field transfer) can, and callers
//! that must not (point evaluation) test [`Location::is_inside`].
//!
//! The grid owns no reference to the mesh (a solver can cache it next to its mesh
//! and rebuild it when the geometry changes); [`BoundPointLocator`] bundles it with
//! the mesh and coordinates for one-off use.
//!
//! Units: whatever the coordinates are in (the kernel is unit-agnostic; scenes use m).
//! `ξ` and the `outside` measure are dimensionless (barycentric units).

use crate::element::{p1_values, p2_jacobian, p2_map, p2_ref_grads};
use crate::mesh::{TriMesh, EDGE_CORNERS};
use serde::{Deserialize, Serialize};

/// Barycentric tolerance under which a point counts as inside an element.
pub const INSIDE_TOLERANCE: f64 = 1e-10;

/// Where one point was found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Location {
    /// Element index in the mesh.
    pub element: usize,
    /// Reference coordinates `(ξ, η)` in that element (inside the reference
    /// triangle; projected onto it when the point is outside every element).
    pub xi: [f64; 2],
    /// How far outside the reference triangle the inverse map of the point lies,
    /// in barycentric units (sum of the negative barycentric coordinates): 0 when
    /// the point is inside an element (within [`INSIDE_TOLERANCE`]); positive when
    /// it is outside every element and the nearest element was returned.
    pub outside: f64,
}

impl Location {
    /// True when the point lies in the mesh ([`Location::outside`] ≤ [`INSIDE_TOLERANCE`]).
    pub fn is_inside(&self) -> bool {
        self.outside <= INSIDE_TOLERANCE
    }
}

/// Node coordinates of element `e` of `mesh` taken from `coords`.
fn element_coords(mesh: &TriMesh, coords: &[[f64; 2]], e: usize) -> [[f64; 2]; 6] {
    let c = &mesh.elements[e];
    std::array::from_fn(|i| coords[c[i]])
}

/// Bounding box `[xmin, ymin, xmax, ymax]` of a P2 element including the Bézier
/// control points of its edges (the curved element lies inside the convex hull of
/// its corners and those control points).
pub fn p2_element_bbox(x: &[[f64; 2]; 6]) -> [f64; 4] {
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
    for (k, &(i, j)) in EDGE_CORNERS.iter().enumerate() {
        let m = x[3 + k];
        add([
            2.0 * m[0] - 0.5 * (x[i][0] + x[j][0]),
            2.0 * m[1] - 0.5 * (x[i][1] + x[j][1]),
        ]);
    }
    b
}

/// Distance of `ξ` outside the reference triangle (0 inside), barycentric units:
/// the sum of the negative barycentric coordinates.
pub fn outside_measure(xi: [f64; 2]) -> f64 {
    p1_values(xi).iter().map(|v| (-v).max(0.0)).sum()
}

/// Invert the P2 map of one element (node coordinates `x`, local numbering
/// `[v0, v1, v2, m01, m12, m20]`) at the physical point `p`, by Newton from the
/// straight-triangle (affine) guess. Returns `ξ`, possibly outside the reference
/// triangle, with `|x(ξ) − p| ≤ 1e-14·√|2A|` (or 1e-10·√|2A| after 30 steps);
/// `None` when the element is degenerate, Newton diverges (|ξ| > 10) or does not
/// converge.
pub fn invert_p2_map(x: &[[f64; 2]; 6], p: [f64; 2]) -> Option<[f64; 2]> {
    let (a, b, c) = (x[0], x[1], x[2]);
    let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let det = e1[0] * e2[1] - e1[1] * e2[0];
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let r = [p[0] - a[0], p[1] - a[1]];
    let mut xi = [
        (r[0] * e2[1] - r[1] * e2[0]) / det,
        (e1[0] * r[1] - e1[1] * r[0]) / det,
    ];
    if !(xi[0].is_finite() && xi[1].is_finite()) {
        return None;
    }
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

/// Uniform bucket grid over the (Bézier-hull) bounding boxes of the elements of a
/// P2 mesh at given node coordinates. Owns no reference to the mesh: pass the same
/// mesh and coordinates to [`PointLocator::locate`] (rebuild after the coordinates
/// or the topology change).
#[derive(Clone, Debug, Default)]
pub struct PointLocator {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR: elements overlapping each cell.
    cell_ptr: Vec<usize>,
    cell_elems: Vec<u32>,
    n_elements: usize,
    n_nodes: usize,
}

impl PointLocator {
    /// Build the bucket grid for `mesh` at node coordinates `coords` (one per node,
    /// same units as the query points), about one element per cell.
    ///
    /// # Panics
    /// When `coords.len() != mesh.nodes.len()` (a caller bug, not input data).
    pub fn new(mesh: &TriMesh, coords: &[[f64; 2]]) -> Self {
        assert_eq!(
            coords.len(),
            mesh.nodes.len(),
            "PointLocator::new: one coordinate per mesh node"
        );
        let ne = mesh.elements.len();
        let boxes: Vec<[f64; 4]> = (0..ne)
            .map(|e| p2_element_bbox(&element_coords(mesh, coords, e)))
            .filter(|b| b.iter().all(|v| v.is_finite()))
            .collect();
        if ne == 0 || boxes.len() != ne {
            if boxes.len() != ne {
                tracing::warn!("PointLocator: non-finite node coordinates; nothing can be located");
            }
            return PointLocator {
                n_elements: ne,
                n_nodes: coords.len(),
                ..Default::default()
            };
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for b in &boxes {
            lo = [lo[0].min(b[0]), lo[1].min(b[1])];
            hi = [hi[0].max(b[2]), hi[1].max(b[3])];
        }
        let w = (hi[0] - lo[0]).max(1e-300);
        let h = (hi[1] - lo[1]).max(1e-300);
        let cell = ((w * h) / ne as f64).sqrt().max(1e-300);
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
            origin: lo,
            cell,
            nx,
            ny,
            cell_ptr: counts,
            cell_elems,
            n_elements: ne,
            n_nodes: coords.len(),
        }
    }

    /// Number of grid cells `(nx, ny)` (diagnostics).
    pub fn grid_dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Locate `p` in `mesh` at `coords` (the mesh and coordinates the grid was
    /// built for). Tries the elements of the point's cell first, then rings of
    /// neighbouring cells; if no element contains `p` (within [`INSIDE_TOLERANCE`]),
    /// returns the element whose inverse map is nearest to its reference triangle
    /// (`outside > 0`, ξ projected onto the triangle).
    ///
    /// `None` when the mesh is empty, `p` is not finite, no element's map could be
    /// inverted at `p`, or `mesh`/`coords` are not the sizes the grid was built for.
    pub fn locate(&self, mesh: &TriMesh, coords: &[[f64; 2]], p: [f64; 2]) -> Option<Location> {
        if self.nx == 0
            || !(p[0].is_finite() && p[1].is_finite())
            || mesh.elements.len() != self.n_elements
            || coords.len() != self.n_nodes
            || mesh.nodes.len() != self.n_nodes
        {
            return None;
        }
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let ci = ((p[0] - self.origin[0]) / self.cell)
            .floor()
            .clamp(-1e15, 1e15) as isize;
        let cj = ((p[1] - self.origin[1]) / self.cell)
            .floor()
            .clamp(-1e15, 1e15) as isize;
        // Chebyshev distance (in cells) from the point's cell to the grid, and to
        // the farthest grid cell: the rings that can hold candidates.
        let gap = |c: isize, n: isize| (-c).max(c - (n - 1)).max(0);
        let first_ring = gap(ci, nx).max(gap(cj, ny));
        let last_ring = ci.max(nx - 1 - ci).max(cj).max(ny - 1 - cj);
        let mut best: Option<Location> = None;
        let try_cell = |i: isize, j: isize, best: &mut Option<Location>| -> Option<Location> {
            let c = j as usize * self.nx + i as usize;
            for &e in &self.cell_elems[self.cell_ptr[c]..self.cell_ptr[c + 1]] {
                let e = e as usize;
                let x = element_coords(mesh, coords, e);
                if let Some(xi) = invert_p2_map(&x, p) {
                    let out = outside_measure(xi);
                    if out <= INSIDE_TOLERANCE {
                        return Some(Location {
                            element: e,
                            xi,
                            outside: 0.0,
                        });
                    }
                    if best.map_or(true, |b| out < b.outside) {
                        *best = Some(Location {
                            element: e,
                            xi,
                            outside: out,
                        });
                    }
                }
            }
            None
        };
        for ring in first_ring..=last_ring {
            let (j_lo, j_hi) = ((cj - ring).max(0), (cj + ring).min(ny - 1));
            for j in j_lo..=j_hi {
                let full_row = (j - cj).abs() == ring;
                if full_row {
                    for i in (ci - ring).max(0)..=(ci + ring).min(nx - 1) {
                        if let Some(l) = try_cell(i, j, &mut best) {
                            return Some(l);
                        }
                    }
                } else {
                    for i in [ci - ring, ci + ring] {
                        if (0..nx).contains(&i) {
                            if let Some(l) = try_cell(i, j, &mut best) {
                                return Some(l);
                            }
                        }
                    }
                }
            }
            // A point in no element (outside the domain): accept the best candidate
            // once one ring beyond the first searched one was also searched.
            if ring > first_ring && best.is_some() {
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

    /// Like [`PointLocator::locate`], but `None` also when `p` is outside every
    /// element (no extrapolation).
    pub fn locate_inside(
        &self,
        mesh: &TriMesh,
        coords: &[[f64; 2]],
        p: [f64; 2],
    ) -> Option<Location> {
        self.locate(mesh, coords, p).filter(Location::is_inside)
    }
}

/// A [`PointLocator`] bundled with the mesh and coordinates it was built for.
#[derive(Clone, Debug)]
pub struct BoundPointLocator<'a> {
    mesh: &'a TriMesh,
    coords: &'a [[f64; 2]],
    grid: PointLocator,
}

impl<'a> BoundPointLocator<'a> {
    /// Build the grid for `mesh` at `coords` (see [`PointLocator::new`]).
    pub fn new(mesh: &'a TriMesh, coords: &'a [[f64; 2]]) -> Self {
        BoundPointLocator {
            mesh,
            coords,
            grid: PointLocator::new(mesh, coords),
        }
    }

    /// See [`PointLocator::locate`] (nearest element when outside).
    pub fn locate(&self, p: [f64; 2]) -> Option<Location> {
        self.grid.locate(self.mesh, self.coords, p)
    }

    /// See [`PointLocator::locate_inside`].
    pub fn locate_inside(&self, p: [f64; 2]) -> Option<Location> {
        self.grid.locate_inside(self.mesh, self.coords, p)
    }

    /// The owned grid.
    pub fn grid(&self) -> &PointLocator {
        &self.grid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::p2_values;
    use crate::meshgen::structured::{mapped_patch, rectangle};

    /// Interpolate the P2 nodal field `f(node coords)` at a location.
    fn interp(mesh: &TriMesh, l: &Location, f: impl Fn([f64; 2]) -> f64) -> f64 {
        let w = p2_values(l.xi);
        let el = &mesh.elements[l.element];
        (0..6).map(|k| w[k] * f(mesh.nodes[el[k]])).sum()
    }

    /// Quarter annulus 1 ≤ r ≤ 2, 0 ≤ θ ≤ π/2: curved P2 elements (edge nodes on
    /// the arcs).
    fn annulus(n: usize) -> TriMesh {
        mapped_patch(
            n,
            n,
            |s, t| {
                let (r, th) = (1.0 + s, t * std::f64::consts::FRAC_PI_2);
                [r * th.cos(), r * th.sin()]
            },
            ["start", "outer", "end", "inner"],
        )
        .unwrap()
    }

    #[test]
    fn points_in_straight_elements_reproduce_quadratics() {
        // On straight elements the isoparametric map is affine and P2 interpolation
        // reproduces quadratics exactly: the located (e, ξ) must map back to p.
        let mesh = rectangle([0.0, 0.0], 2.0, 1.0, 7, 5).unwrap();
        let loc = PointLocator::new(&mesh, &mesh.nodes);
        let f = |x: [f64; 2]| 1.0 + 2.0 * x[0] - x[1] + 0.5 * x[0] * x[1] + x[1] * x[1];
        for k in 0..200 {
            let p = [
                2.0 * ((k as f64 * 0.618034) % 1.0),
                (k as f64 * 0.414214) % 1.0,
            ];
            let l = loc.locate(&mesh, &mesh.nodes, p).expect("inside");
            assert_eq!(l.outside, 0.0, "point {p:?} is inside the rectangle");
            let v = interp(&mesh, &l, f);
            assert!((v - f(p)).abs() < 1e-12, "p {p:?}: {v} vs {}", f(p));
        }
    }

    #[test]
    fn points_between_chord_and_arc_are_found_in_curved_elements() {
        // Points at r = 1.9999 lie between the chords of the outer boundary edges and
        // the arcs: outside every straight-sided triangle, inside the curved
        // elements. The map must send the found ξ back to p, and the element must
        // touch the outer boundary.
        let n = 4;
        let mesh = annulus(n);
        let loc = PointLocator::new(&mesh, &mesh.nodes);
        for k in 0..n {
            let th = (k as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
            let r = 1.9999;
            let p = [r * th.cos(), r * th.sin()];
            let l = loc.locate(&mesh, &mesh.nodes, p).expect("located");
            assert!(l.is_inside(), "r = {r}, θ = {th}: outside = {}", l.outside);
            let x = p2_map(&mesh.element_coords(l.element), l.xi);
            assert!((x[0] - p[0]).hypot(x[1] - p[1]) < 1e-12);
            // ... and the straight (affine) triangle does not contain it.
            let c = mesh.corner_coords(l.element);
            let affine = invert_p2_map(
                &[
                    c[0],
                    c[1],
                    c[2],
                    [(c[0][0] + c[1][0]) / 2.0, (c[0][1] + c[1][1]) / 2.0],
                    [(c[1][0] + c[2][0]) / 2.0, (c[1][1] + c[2][1]) / 2.0],
                    [(c[2][0] + c[0][0]) / 2.0, (c[2][1] + c[0][1]) / 2.0],
                ],
                p,
            )
            .unwrap();
            assert!(
                outside_measure(affine) > 1e-4,
                "test point must be off the chords"
            );
        }
        // Interior points: r, θ inside, the interpolant of x (exact under the
        // isoparametric map) returns p.
        for k in 0..100 {
            let r = 1.0 + (k as f64 * 0.618034) % 1.0;
            let th = ((k as f64 * 0.414214) % 1.0) * std::f64::consts::FRAC_PI_2;
            let p = [r * th.cos(), r * th.sin()];
            let l = loc.locate(&mesh, &mesh.nodes, p).expect("located");
            assert!(l.is_inside(), "r {r} θ {th}");
            assert!((interp(&mesh, &l, |x| x[0]) - p[0]).abs() < 1e-12);
            assert!((interp(&mesh, &l, |x| x[1]) - p[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn point_outside_gets_nearest_element_with_positive_measure() {
        let mesh = rectangle([0.0, 0.0], 1.0, 1.0, 4, 4).unwrap();
        let loc = BoundPointLocator::new(&mesh, &mesh.nodes);
        // Just right of the middle of the right side: nearest elements touch x = 1.
        let l = loc.locate([1.05, 0.4]).expect("nearest element");
        assert!(l.outside > 1e-3, "outside = {}", l.outside);
        assert!(!l.is_inside());
        assert!(loc.locate_inside([1.05, 0.4]).is_none());
        let xs = mesh.element_coords(l.element);
        let x = p2_map(&xs, l.xi);
        assert!(
            (x[0] - 1.0).abs() < 1e-12,
            "projected onto the side x = 1: {x:?}"
        );
        assert!(
            outside_measure(l.xi) < 1e-15,
            "ξ projected into the triangle"
        );
        // Outside the grid by a few cells: the nearest element is at the corner.
        let l = loc.locate([1.3, -0.2]).expect("nearest element");
        assert!(l.outside > 0.5, "outside = {}", l.outside);
        let x = p2_map(&mesh.element_coords(l.element), l.xi);
        assert!(x[0] > 0.7 && x[1] < 0.3, "a bottom-right element: {x:?}");
        // Very far away Newton is not trusted (|ξ| > 10): None or outside, no hang.
        assert!(loc.locate([5e15, -3e15]).map_or(true, |l| !l.is_inside()));
        // Non-finite points and mismatched meshes: None, no panic.
        assert!(loc.locate([f64::NAN, 0.5]).is_none());
        let other = rectangle([0.0, 0.0], 1.0, 1.0, 3, 3).unwrap();
        assert!(loc
            .grid()
            .locate(&other, &other.nodes, [0.5, 0.5])
            .is_none());
    }

    #[test]
    fn point_on_an_edge_is_inside_and_interpolation_is_continuous() {
        // The midpoint of an interior edge is shared by two elements; either is
        // acceptable but it must be inside (outside = 0) and give the nodal value
        // of a P2 field there (the field is continuous).
        let mesh = rectangle([0.0, 0.0], 1.0, 1.0, 3, 3).unwrap();
        let loc = PointLocator::new(&mesh, &mesh.nodes);
        let f = |x: [f64; 2]| (3.0 * x[0]).sin() + x[1] * x[1];
        let mut n_interior = 0;
        for e in &mesh.elements {
            for (k, &(i, j)) in EDGE_CORNERS.iter().enumerate() {
                let (a, b) = (mesh.nodes[e[i]], mesh.nodes[e[j]]);
                // A point at a quarter of the edge, and the edge node itself.
                for p in [
                    [0.75 * a[0] + 0.25 * b[0], 0.75 * a[1] + 0.25 * b[1]],
                    mesh.nodes[e[3 + k]],
                ] {
                    let l = loc.locate(&mesh, &mesh.nodes, p).expect("on an edge");
                    assert!(l.is_inside(), "{p:?}: outside {}", l.outside);
                    let x = p2_map(&mesh.element_coords(l.element), l.xi);
                    assert!((x[0] - p[0]).hypot(x[1] - p[1]) < 1e-13);
                    n_interior += 1;
                }
                // The edge node value is reproduced exactly.
                let m = mesh.nodes[e[3 + k]];
                let l = loc.locate(&mesh, &mesh.nodes, m).unwrap();
                assert!((interp(&mesh, &l, f) - f(m)).abs() < 1e-12);
            }
        }
        assert_eq!(n_interior, 2 * 3 * mesh.elements.len());
    }
}
