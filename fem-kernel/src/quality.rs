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
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// A guaranteed lower bound of `det J` of the P2 map over the whole reference triangle
/// (m² for SI coordinates): `det J` is a quadratic polynomial in ξ, and the smallest of
/// its six degree-2 Bernstein coefficients (corner values `f_i`, edge coefficients
/// `2 f(m_ij) − (f_i + f_j)/2`) bounds it from below. Exact for straight elements; > 0
/// proves the element valid everywhere, not only at sample points.
pub fn min_det_j_bound(coords: &[[f64; 2]; 6]) -> f64 {
    let f = |p: [f64; 2]| {
        let j = p2_jacobian(coords, &p2_ref_grads(p));
        j[0][0] * j[1][1] - j[0][1] * j[1][0]
    };
    let v = [f([0.0, 0.0]), f([1.0, 0.0]), f([0.0, 1.0])];
    let m = [f([0.5, 0.0]), f([0.5, 0.5]), f([0.0, 0.5])];
    let e = [
        2.0 * m[0] - 0.5 * (v[0] + v[1]),
        2.0 * m[1] - 0.5 * (v[1] + v[2]),
        2.0 * m[2] - 0.5 * (v[2] + v[0]),
    ];
    v.iter().chain(&e).copied().fold(f64::INFINITY, f64::min)
}

/// Scale-free quality that sees both the shape and the curvature of a P2 element:
/// `min det J / ((√3/2) · ℓ̄²)`, with `ℓ̄²` the mean squared corner-to-corner edge length
/// and `min det J` the guaranteed lower bound [`min_det_j_bound`]. 1 for a straight
/// equilateral element, smaller for skinny or strongly curved ones, ≤ 0 when inverted
/// (or possibly inverted between sample points). `-∞` for a degenerate element.
pub fn det_j_shape_quality(coords: &[[f64; 2]; 6]) -> f64 {
    let l2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    let mean_l2 =
        (l2(coords[0], coords[1]) + l2(coords[1], coords[2]) + l2(coords[2], coords[0])) / 3.0;
    if !(mean_l2 > 0.0) {
        return f64::NEG_INFINITY;
    }
    min_det_j_bound(coords) / (0.5 * 3f64.sqrt() * mean_l2)
}

/// `a` better than `b` (both sorted ascending): larger at the first entry where they
/// differ by more than 1e-9 (NaN counts as worst).
fn lexicographically_better(a: &[f64], b: &[f64]) -> bool {
    for (&x, &y) in a.iter().zip(b) {
        let x = if x.is_nan() { f64::NEG_INFINITY } else { x };
        let y = if y.is_nan() { f64::NEG_INFINITY } else { y };
        if x > y + 1e-9 {
            return true;
        }
        if x < y - 1e-9 {
            return false;
        }
    }
    false
}

/// A node move is kept when it leaves fewer of the node's elements inverted, or as
/// many and a lexicographically better sorted quality list: a move never inverts an
/// element that was valid, even while a hopeless neighbour stays inverted.
fn locally_better(q: &[f64], best: &[f64]) -> bool {
    let inverted = |v: &[f64]| v.iter().filter(|&&x| !(x > 0.0)).count();
    let (a, b) = (inverted(q), inverted(best));
    a < b || (a == b && lexicographically_better(q, best))
}

/// Most accepted moves of one node at one step length in [`repair_curved_elements`] before
/// the step is halved (a pattern search on a well-posed element needs a few).
pub const MAX_MOVES_PER_STEP: usize = 64;

/// What [`repair_curved_elements`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurvedRepairReport {
    /// Elements whose smallest relative `det J` was below the target before the repair.
    pub n_poor_before: usize,
    /// Elements still below the target after it.
    pub n_poor_after: usize,
    /// Smallest relative `det J` over the elements examined, before (1 = straight, ≤ 0 inverted).
    pub worst_before: f64,
    /// The same after the repair (over the same elements and their neighbours).
    pub worst_after: f64,
    /// Number of node moves accepted.
    pub moves: usize,
}

/// Repair the elements of `mesh` whose curved P2 map is poor (relative `det J` below
/// `target`, measured with the guaranteed bound [`min_det_j_bound`]) by moving the **free** nodes
/// around them: every node that is not on a boundary edge of `mesh.boundary`
/// (interior vertices and interior edge nodes). Boundary nodes, hence the given
/// curved boundary edges, are never moved.
///
/// This is what a curved boundary edge needs when its P2 node lies far off the
/// chord midpoint (relative to the edge length), as on a strongly bent, compressed
/// particle tip: the straight-sided element a Delaunay mesher builds on that edge
/// folds near a corner, while a suitably placed apex and suitably curved interior
/// edges give a valid element. Per poor element, a compass (pattern) search moves
/// its free nodes — then, if that is not enough, also the free nodes of the elements
/// sharing its corners — to maximise the smallest [`det_j_shape_quality`] of every
/// element touching a moved node; a move is kept only if that minimum increases, so
/// no element gets worse than the worst one it started from.
///
/// A curved boundary edge whose P2 node is displaced along its chord by more than a
/// quarter of the edge length has its tangent reversed at one end: no straight-sided
/// element on it is valid, only curved interior edges can follow it, and the result
/// stays poor (counted in [`CurvedRepairReport::n_poor_after`] when below `target`).
///
/// The work is bounded: per poor element at most 12 sweeps over its free nodes, and per node
/// and step length at most [`MAX_MOVES_PER_STEP`] accepted moves over ⌈log₂ 250⌉ = 8 step
/// lengths (0.25 h down to 1e-3 h).
pub fn repair_curved_elements(mesh: &mut TriMesh, target: f64) -> CurvedRepairReport {
    let ne = mesh.elements.len();
    let n = mesh.nodes.len();
    let mut report = CurvedRepairReport {
        worst_before: f64::INFINITY,
        worst_after: f64::INFINITY,
        ..Default::default()
    };
    // Relative det J from the guaranteed lower bound (conservative: also flags an
    // element that is valid at the 15 sample points but dips below zero between them).
    let rel = |m: &TriMesh, e: usize| {
        let x = m.element_coords(e);
        let a = signed_area(&[x[0], x[1], x[2]]).abs();
        if a > 0.0 {
            min_det_j(&x).min(min_det_j_bound(&x)) / (2.0 * a)
        } else {
            f64::NEG_INFINITY
        }
    };
    let poor: Vec<usize> = (0..ne)
        .filter(|&e| {
            let r = rel(mesh, e);
            report.worst_before = report.worst_before.min(r);
            !(r >= target)
        })
        .collect();
    report.n_poor_before = poor.len();
    if poor.is_empty() {
        report.worst_after = report.worst_before;
        return report;
    }
    let mut fixed = vec![false; n];
    for b in &mesh.boundary {
        for &k in &b.nodes {
            fixed[k] = true;
        }
    }
    let mut elements_of: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (e, el) in mesh.elements.iter().enumerate() {
        for &k in el {
            elements_of[k].push(e);
        }
    }
    // Interior edge nodes of each vertex (they follow half of a vertex move).
    let mut edge_nodes_of: Vec<Vec<usize>> = vec![Vec::new(); n];
    for el in &mesh.elements {
        for (k, &(i, j)) in crate::mesh::EDGE_CORNERS.iter().enumerate() {
            let m = el[3 + k];
            if !fixed[m] {
                for c in [el[i], el[j]] {
                    if !edge_nodes_of[c].contains(&m) {
                        edge_nodes_of[c].push(m);
                    }
                }
            }
        }
    }
    let n_vertices = mesh.n_vertices;
    let dirs: [[f64; 2]; 8] = {
        let r = std::f64::consts::FRAC_1_SQRT_2;
        [
            [1.0, 0.0],
            [r, r],
            [0.0, 1.0],
            [-r, r],
            [-1.0, 0.0],
            [-r, -r],
            [0.0, -1.0],
            [r, -r],
        ]
    };
    let mut touched: Vec<usize> = Vec::new();
    for &e in &poor {
        if rel(mesh, e) >= target {
            continue; // mended while repairing a neighbour
        }
        let el = mesh.elements[e];
        let l2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        let c = mesh.corner_coords(e);
        let h = ((l2(c[0], c[1]) + l2(c[1], c[2]) + l2(c[2], c[0])) / 3.0).sqrt();
        // Free nodes of the element and of the elements sharing one of its corners.
        let mut free: Vec<usize> = Vec::new();
        for &corner in &el[..3] {
            for &f in &elements_of[corner] {
                for &k in &mesh.elements[f] {
                    if !fixed[k] && !free.contains(&k) {
                        free.push(k);
                    }
                }
            }
        }
        // The element's own nodes first.
        free.sort_by_key(|k| !el.contains(k));
        // Gauss–Seidel sweeps of local max–min smoothing: each node in turn moves
        // to raise the worst quality of the elements it belongs to (see
        // `locally_better`). A move never lowers that local minimum nor inverts a
        // valid element, so the region's worst element never gets worse.
        for _sweep in 0..12 {
            let mut moved = false;
            for &k in &free {
                let followers: &[usize] = if k < n_vertices {
                    &edge_nodes_of[k]
                } else {
                    &[]
                };
                // Qualities of the node's elements, worst first: compared
                // lexicographically, so a move that lifts the worst element may not
                // push the second worst below it, and so on.
                let local = |m: &TriMesh| {
                    let mut q: Vec<f64> = elements_of[k]
                        .iter()
                        .map(|&f| det_j_shape_quality(&m.element_coords(f)))
                        .collect();
                    q.sort_by(f64::total_cmp);
                    q
                };
                let mut best = local(mesh);
                let mut step = 0.25 * h;
                // Accepted moves at the current step length: after
                // MAX_MOVES_PER_STEP the step is halved as if no direction had helped.
                // A hopeless element (a boundary edge whose P2 node has crossed its chord
                // end, a tangled interface) can keep improving by just over the 1e-9
                // threshold while its apex walks away, which without this bound never ends.
                let mut moves_at_step = 0usize;
                while step > 1e-3 * h {
                    let origin = mesh.nodes[k];
                    let origin_f: Vec<[f64; 2]> =
                        followers.iter().map(|&m| mesh.nodes[m]).collect();
                    let mut best_dir = None;
                    for (i, d) in dirs.iter().enumerate() {
                        mesh.nodes[k] = [origin[0] + step * d[0], origin[1] + step * d[1]];
                        for (&m, p) in followers.iter().zip(&origin_f) {
                            mesh.nodes[m] = [p[0] + 0.5 * step * d[0], p[1] + 0.5 * step * d[1]];
                        }
                        let q = local(mesh);
                        if locally_better(&q, &best) {
                            best = q;
                            best_dir = Some(i);
                        }
                    }
                    mesh.nodes[k] = origin;
                    for (&m, &p) in followers.iter().zip(&origin_f) {
                        mesh.nodes[m] = p;
                    }
                    match best_dir {
                        Some(i) => {
                            let d = dirs[i];
                            mesh.nodes[k] = [origin[0] + step * d[0], origin[1] + step * d[1]];
                            for (&m, p) in followers.iter().zip(&origin_f) {
                                mesh.nodes[m] =
                                    [p[0] + 0.5 * step * d[0], p[1] + 0.5 * step * d[1]];
                            }
                            report.moves += 1;
                            moved = true;
                            moves_at_step += 1;
                            if moves_at_step >= MAX_MOVES_PER_STEP {
                                step *= 0.5;
                                moves_at_step = 0;
                            }
                        }
                        None => {
                            step *= 0.5;
                            moves_at_step = 0;
                        }
                    }
                }
            }
            if !moved {
                break;
            }
        }
        for &k in &free {
            touched.extend_from_slice(&elements_of[k]);
        }
        touched.push(e);
    }
    touched.sort_unstable();
    touched.dedup();
    for &e in &touched {
        let r = rel(mesh, e);
        report.worst_after = report.worst_after.min(r);
        if !(r >= target) {
            report.n_poor_after += 1;
        }
    }
    report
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
    fn det_j_bound_is_exact_when_straight_and_below_every_sample() {
        let c = [[0.0, 0.0], [1.0, 0.2], [0.3, 0.9]];
        let x = straight(c);
        assert!((min_det_j_bound(&x) - min_det_j(&x)).abs() < 1e-14);
        let mut y = x;
        y[3] = [0.6, 0.45]; // edge node pulled inside
        y[4] = [0.5, 0.7];
        let b = min_det_j_bound(&y);
        assert!(b <= min_det_j(&y) + 1e-14);
        // dense sampling never goes below the bound
        for i in 0..=40 {
            for j in 0..=(40 - i) {
                let p = [i as f64 / 40.0, j as f64 / 40.0];
                let jm = p2_jacobian(&y, &p2_ref_grads(p));
                assert!(jm[0][0] * jm[1][1] - jm[0][1] * jm[1][0] >= b - 1e-14);
            }
        }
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

    /// A boundary edge whose P2 node has moved 1.7 edge lengths along its chord (as on a
    /// tangled particle boundary) cannot be mended by moving interior nodes: the repair must
    /// say so and stop, within the bound stated on [`repair_curved_elements`] (12 sweeps ×
    /// free nodes × 8 step lengths × [`MAX_MOVES_PER_STEP`] per poor element).
    #[test]
    fn hopeless_boundary_edge_ends_with_bounded_work() {
        let mut mesh = crate::meshgen::structured::rectangle([0.0, 0.0], 1.0, 1.0, 4, 4).unwrap();
        let edge = mesh.boundary[1];
        let [a, b, m] = edge.nodes;
        let (pa, pb) = (mesh.nodes[a], mesh.nodes[b]);
        let chord = [pb[0] - pa[0], pb[1] - pa[1]];
        mesh.nodes[m] = [
            0.5 * (pa[0] + pb[0]) + 1.7 * chord[0],
            0.5 * (pa[1] + pb[1]) + 1.7 * chord[1] + 0.05,
        ];
        let inverted = |m: &TriMesh| {
            (0..m.elements.len())
                .filter(|&e| !(min_det_j_bound(&m.element_coords(e)) > 0.0))
                .count()
        };
        let before = inverted(&mesh);
        assert!(before >= 1);
        let r = repair_curved_elements(&mut mesh, 0.1);
        assert!(r.n_poor_before >= 1 && r.n_poor_after >= 1, "{r:?}");
        assert!(
            r.worst_after <= 0.0,
            "the edge's element stays inverted: {r:?}"
        );
        // No valid element was inverted on the way.
        assert!(inverted(&mesh) <= before, "{} > {before}", inverted(&mesh));
        let free_nodes = mesh.nodes.len();
        let bound = r.n_poor_before * 12 * free_nodes * 8 * MAX_MOVES_PER_STEP;
        assert!(r.moves <= bound, "{} moves > bound {bound}", r.moves);
    }
}
