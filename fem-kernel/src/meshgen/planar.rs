//! The general core: a planar region bounded by closed, pre-discretised loops →
//! a P2 [`TriMesh`] by spade's constrained Delaunay refinement plus a size field.
//!
//! # Algorithm
//! 1. The caller's loop vertices are inserted, in order, into a constrained
//!    Delaunay triangulation with every loop edge a constraint
//!    (`try_bulk_load_cdt`: crossing loops are reported, not panicked on).
//! 2. Ruppert/Chew refinement with a minimum-angle target (30° by default),
//!    `keep_constraint_edges()` (boundary edges are never split, so every caller
//!    vertex and edge survives exactly), `exclude_outer_faces(true)` (outside and
//!    holes, i.e. odd winding number), a generous vertex budget, and
//!    `refinement_complete` checked.
//! 3. Size-field passes: every kept triangle with area above
//!    `size_slack² · (√3/4) h(centroid)²` gets its centroid inserted, then step 2
//!    runs again, until no triangle is too large.
//! 4. P2 assembly: vertex-first numbering (caller's loop vertices first, in loop
//!    order), one edge node per unique edge (the caller's node on loop edges, the
//!    chord midpoint inside), boundary edges with the domain on their left.
//!
//! Input angles between consecutive loop edges below ~60° cannot be improved by
//! refinement (the min angle there stays the input angle).

// `!(x > 0.0)` is deliberate throughout: NaN must count as a failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::{HashMap, HashSet};

use spade::handles::{FixedFaceHandle, InnerTag};
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};

use super::error::MeshError;
use crate::mesh::{BoundaryEdge, PartId, TriMesh, EDGE_CORNERS};

/// A target element size `h(x)` (edge length, same unit as the coordinates).
pub trait SizeField {
    /// Target edge length at `x` (finite, > 0).
    fn size_at(&self, x: [f64; 2]) -> f64;
    /// An upper bound of [`size_at`](Self::size_at) over the domain, if known
    /// (lets the first refinement pass use a global maximum area).
    fn max_size(&self) -> Option<f64> {
        None
    }
}

impl<F: Fn([f64; 2]) -> f64> SizeField for F {
    fn size_at(&self, x: [f64; 2]) -> f64 {
        self(x)
    }
}

/// A constant size field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UniformSize(pub f64);

impl SizeField for UniformSize {
    fn size_at(&self, _x: [f64; 2]) -> f64 {
        self.0
    }
    fn max_size(&self) -> Option<f64> {
        Some(self.0)
    }
}

/// A closed boundary loop, already discretised. Edge `i` runs
/// `vertices[i] → vertices[(i+1) % n]`, its P2 node is `edge_nodes[i]` (put it ON
/// the exact curve for an isoparametric boundary, or the chord midpoint for a
/// straight edge) and its part is `edge_parts[i]`. Orientation is free: the
/// region is the set of points with odd winding number over all loops, and the
/// mesh's boundary edges are oriented domain-on-left whatever the loop order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiscreteLoop {
    /// Loop vertices (kept exactly, never moved or split).
    pub vertices: Vec<[f64; 2]>,
    /// P2 node of each loop edge.
    pub edge_nodes: Vec<[f64; 2]>,
    /// Part of each loop edge (index into [`PlanarDomain::parts`]).
    pub edge_parts: Vec<PartId>,
}

impl DiscreteLoop {
    /// Close an open chain whose last vertex coincides with its first (the last is dropped).
    pub fn from_closed_chain(chain: &super::curve::DiscreteChain) -> Result<Self, MeshError> {
        let n = chain.vertices.len();
        if n < 4 {
            return Err(MeshError::InvalidInput(format!(
                "a closed loop needs at least 3 edges, got {}",
                n.saturating_sub(1)
            )));
        }
        let (a, b) = (chain.vertices[0], chain.vertices[n - 1]);
        let scale = a[0].abs().max(a[1].abs()).max(f64::MIN_POSITIVE);
        if super::curve::dist(a, b) > 1e-12 * scale.max(1e-300) && a != b {
            return Err(MeshError::InvalidInput(format!(
                "boundary loop does not close: starts at {a:?}, ends at {b:?}"
            )));
        }
        Ok(DiscreteLoop {
            vertices: chain.vertices[..n - 1].to_vec(),
            edge_nodes: chain.edge_nodes.clone(),
            edge_parts: chain.edge_parts.clone(),
        })
    }

    /// Signed area of the loop's polygon (> 0 for counter-clockwise).
    pub fn signed_area(&self) -> f64 {
        let n = self.vertices.len();
        let mut a = 0.0;
        for i in 0..n {
            let (p, q) = (self.vertices[i], self.vertices[(i + 1) % n]);
            a += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * a
    }
}

/// A planar region: part names and boundary loops.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanarDomain {
    /// Boundary part names; `DiscreteLoop::edge_parts` index this list. Becomes
    /// [`TriMesh::parts`].
    pub parts: Vec<String>,
    /// Boundary loops (outer boundary and holes).
    pub loops: Vec<DiscreteLoop>,
}

/// Options of the Delaunay refinement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineOptions {
    /// Minimum-angle target (degrees); spade guarantees termination up to ~30°.
    pub min_angle_deg: f64,
    /// A triangle is split when its area exceeds `size_slack² · (√3/4) h²`.
    pub size_slack: f64,
    /// Upper bound on the number of mesh vertices (guards against a size field
    /// that is far too small).
    pub max_vertices: usize,
    /// Maximum number of size-field passes.
    pub max_size_passes: usize,
    /// Stop the size passes once fewer than this fraction of the triangles exceed
    /// the size target, none of them by more than 2× in edge length (each pass
    /// re-runs the whole refinement, so chasing the last few slightly-too-large
    /// triangles costs a full pass).
    pub size_tolerance_fraction: f64,
    /// Elements whose curved P2 map has a smallest relative `det J` below this
    /// (dimensionless, 1 = straight; see [`crate::quality::min_relative_det_j`]) get
    /// their interior nodes moved by [`crate::quality::repair_curved_elements`]: a
    /// loop edge whose P2 node lies far off its chord midpoint (a strongly curved or
    /// compressed boundary given by a solid) needs a well-placed apex and curved
    /// interior edges. 0 disables the repair (an inverted element is then an error).
    pub repair_min_relative_det_j: f64,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            min_angle_deg: 30.0,
            size_slack: 1.3,
            max_vertices: 5_000_000,
            max_size_passes: 40,
            size_tolerance_fraction: 1e-2,
            repair_min_relative_det_j: 0.5,
        }
    }
}

/// Output of [`mesh_planar_domain`].
#[derive(Clone, Debug)]
pub struct PlanarMesh {
    /// The P2 mesh.
    pub mesh: TriMesh,
    /// Per input loop, the mesh node ids of `[vertex 0, edge node 0, vertex 1, edge node 1, …]`
    /// in the caller's loop order.
    pub loop_nodes: Vec<Vec<usize>>,
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

fn equilateral_area(h: f64) -> f64 {
    0.25 * 3f64.sqrt() * h * h
}

/// Mesh a planar region (see the module docs for the algorithm).
pub fn mesh_planar_domain(
    domain: &PlanarDomain,
    size: &dyn SizeField,
    options: &RefineOptions,
) -> Result<PlanarMesh, MeshError> {
    // --- validate ---
    if domain.loops.is_empty() {
        return Err(MeshError::InvalidInput(
            "PlanarDomain::loops is empty: give at least the outer boundary loop".into(),
        ));
    }
    let mut n_input = 0usize;
    for (l, lp) in domain.loops.iter().enumerate() {
        let n = lp.vertices.len();
        if n < 3 {
            return Err(MeshError::InvalidInput(format!(
                "loop {l} has {n} vertices: a closed loop needs at least 3"
            )));
        }
        if lp.edge_nodes.len() != n || lp.edge_parts.len() != n {
            return Err(MeshError::InvalidInput(format!(
                "loop {l}: {n} vertices but {} edge nodes and {} edge parts (need one per edge)",
                lp.edge_nodes.len(),
                lp.edge_parts.len()
            )));
        }
        if let Some(p) = lp.edge_parts.iter().find(|&&p| p >= domain.parts.len()) {
            return Err(MeshError::InvalidInput(format!(
                "loop {l} uses part {p} but PlanarDomain::parts has only {} names",
                domain.parts.len()
            )));
        }
        if lp
            .vertices
            .iter()
            .chain(&lp.edge_nodes)
            .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(MeshError::InvalidInput(format!(
                "loop {l} has a non-finite coordinate"
            )));
        }
        n_input += n;
    }

    // --- constrained Delaunay triangulation of the loops ---
    let mut points = Vec::with_capacity(n_input);
    let mut edges = Vec::with_capacity(n_input);
    // (min, max) spade vertex index → (loop, edge)
    let mut loop_edge_of: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    let mut offset = 0;
    for (l, lp) in domain.loops.iter().enumerate() {
        let n = lp.vertices.len();
        for (i, p) in lp.vertices.iter().enumerate() {
            points.push(Point2::new(p[0], p[1]));
            let (a, b) = (offset + i, offset + (i + 1) % n);
            edges.push([a, b]);
            loop_edge_of.insert((a.min(b), a.max(b)), (l, i));
        }
        offset += n;
    }
    let mut conflicts = Vec::new();
    let mut cdt = Cdt::try_bulk_load_cdt(points, edges, |e| conflicts.push(e))
        .map_err(|e| MeshError::InvalidInput(format!("spade rejected the loop vertices: {e:?}")))?;
    if cdt.num_vertices() != n_input {
        return Err(MeshError::SelfIntersecting(format!(
            "{} of the {n_input} loop vertices coincide with others: loops must not touch",
            n_input - cdt.num_vertices()
        )));
    }
    if !conflicts.is_empty() {
        return Err(MeshError::SelfIntersecting(format!(
            "{} loop edges cross other loop edges (first: vertices {:?}): loops must not \
             cross themselves or each other (is the particle inside the channel?)",
            conflicts.len(),
            conflicts[0]
        )));
    }

    // --- refinement + size passes ---
    let mut base = RefinementParameters::<f64>::new()
        .with_angle_limit(AngleLimit::from_deg(options.min_angle_deg))
        .keep_constraint_edges()
        .exclude_outer_faces(true);
    if let Some(hmax) = size.max_size() {
        base = base.with_max_allowed_area(options.size_slack.powi(2) * equilateral_area(hmax));
    }
    let slack2 = options.size_slack * options.size_slack;
    let mut excluded: HashSet<FixedFaceHandle<InnerTag>>;
    let mut pass = 0;
    loop {
        let budget = options.max_vertices.saturating_sub(cdt.num_vertices());
        let result = cdt.refine(base.clone().with_max_additional_vertices(budget));
        if !result.refinement_complete {
            return Err(MeshError::RefinementIncomplete(format!(
                "Delaunay refinement hit the vertex budget ({} vertices, \
                 RefineOptions::max_vertices = {}): raise max_vertices, lower min_angle_deg, \
                 or coarsen the size field",
                cdt.num_vertices(),
                options.max_vertices
            )));
        }
        excluded = result.excluded_faces.into_iter().collect();
        let mut new_points = Vec::new();
        let mut n_kept = 0usize;
        let mut worst: f64 = 0.0;
        for f in cdt.inner_faces() {
            if excluded.contains(&f.fix()) {
                continue;
            }
            n_kept += 1;
            let [a, b, c] = f.positions();
            let cen = [(a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0];
            let h = size.size_at(cen);
            if !(h.is_finite() && h > 0.0) {
                return Err(MeshError::InvalidInput(format!(
                    "size field returned {h} at {cen:?}: it must be finite and positive"
                )));
            }
            let ratio = f.area() / (slack2 * equilateral_area(h));
            worst = worst.max(ratio);
            if ratio > 1.0 {
                new_points.push(Point2::new(cen[0], cen[1]));
            }
        }
        tracing::debug!(
            pass,
            vertices = cdt.num_vertices(),
            too_large = new_points.len(),
            "meshgen size pass"
        );
        // Done when nothing is too large, or only a few triangles are, by at most 2× in edge.
        if new_points.is_empty()
            || ((new_points.len() as f64) <= options.size_tolerance_fraction * n_kept as f64
                && worst <= 4.0)
        {
            break;
        }
        if pass >= options.max_size_passes {
            tracing::warn!(
                remaining = new_points.len(),
                "meshgen: size field not reached after {} passes",
                options.max_size_passes
            );
            break;
        }
        if cdt.num_vertices() + new_points.len() > options.max_vertices {
            return Err(MeshError::RefinementIncomplete(format!(
                "the size field needs more than RefineOptions::max_vertices = {} vertices: \
                 raise it or coarsen the size field",
                options.max_vertices
            )));
        }
        for p in new_points {
            cdt.insert(p).map_err(|e| {
                MeshError::InvalidInput(format!("spade could not insert a vertex: {e:?}"))
            })?;
        }
        pass += 1;
    }

    // --- P2 mesh ---
    let mut is_excluded = vec![false; cdt.num_all_faces()];
    for f in &excluded {
        is_excluded[f.index()] = true;
    }
    let kept =
        |f: spade::handles::FaceHandle<'_, InnerTag, _, _, _, _>| !is_excluded[f.fix().index()];
    // Mesh vertices: used spade vertices in spade order, so the loop vertices (spade
    // indices 0..n_input, bulk loading keeps the order) come first, in loop order.
    let mut vertex_id = vec![usize::MAX; cdt.num_vertices()];
    let mut n_tris = 0;
    for f in cdt.inner_faces().filter(|f| kept(*f)) {
        n_tris += 1;
        for v in f.vertices() {
            vertex_id[v.fix().index()] = 0;
        }
    }
    if n_tris == 0 {
        return Err(MeshError::InvalidInput(
            "the loops enclose no area (every triangle is outside): check the loops".into(),
        ));
    }
    let mut nodes: Vec<[f64; 2]> = Vec::with_capacity(4 * cdt.num_vertices());
    for (s, v) in cdt.vertices().enumerate() {
        if vertex_id[s] != usize::MAX {
            vertex_id[s] = nodes.len();
            let p = v.position();
            nodes.push([p.x, p.y]);
        }
    }
    let n_vertices = nodes.len();
    if let Some(s) = (0..n_input).find(|&s| vertex_id[s] == usize::MAX) {
        return Err(MeshError::InvalidInput(format!(
            "loop vertex {s} is not part of the meshed region: loops must bound the region \
             (outer boundary around, holes inside, no stray loops)"
        )));
    }
    let loop_start: Vec<usize> = domain
        .loops
        .iter()
        .scan(0, |acc, l| {
            let s = *acc;
            *acc += l.vertices.len();
            Some(s)
        })
        .collect();
    let mut edge_node = vec![usize::MAX; cdt.num_undirected_edges()];
    let mut elements = Vec::with_capacity(n_tris);
    let mut boundary_found: Vec<Option<BoundaryEdge>> = vec![None; n_input];
    let mut loop_edge_slot = vec![usize::MAX; n_input]; // global loop edge → edge node id
    for f in cdt.inner_faces().filter(|f| kept(*f)) {
        let e = elements.len();
        let he = f.adjacent_edges(); // CCW; he[k] runs corner k → corner k+1
        let t = [
            he[0].from().fix().index(),
            he[1].from().fix().index(),
            he[2].from().fix().index(),
        ];
        let c = [vertex_id[t[0]], vertex_id[t[1]], vertex_id[t[2]]];
        let mut el = [c[0], c[1], c[2], 0, 0, 0];
        for (k, h) in he.iter().enumerate() {
            let (i0, i1) = EDGE_CORNERS[k];
            let u = h.as_undirected().fix().index();
            let other_side_kept = h.rev().face().as_inner().is_some_and(kept);
            let loop_edge = if h.is_constraint_edge() {
                let (sa, sb) = (t[i0], t[i1]);
                loop_edge_of.get(&(sa.min(sb), sa.max(sb))).copied()
            } else {
                None
            };
            if edge_node[u] == usize::MAX {
                edge_node[u] = nodes.len();
                match loop_edge {
                    Some((l, i)) => nodes.push(domain.loops[l].edge_nodes[i]),
                    None => {
                        let (p, q) = (nodes[c[i0]], nodes[c[i1]]);
                        nodes.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
                    }
                }
            }
            let id = edge_node[u];
            el[3 + k] = id;
            match (loop_edge, other_side_kept) {
                (Some((l, i)), false) => {
                    let g = loop_start[l] + i;
                    loop_edge_slot[g] = id;
                    boundary_found[g] = Some(BoundaryEdge {
                        nodes: [c[i0], c[i1], id],
                        part: domain.loops[l].edge_parts[i],
                        element: e,
                        local_edge: k,
                    });
                }
                (Some((l, i)), true) => {
                    return Err(MeshError::InvalidInput(format!(
                        "loop {l} edge {i} has the region on both sides: loops must not \
                         overlap or lie inside the region"
                    )));
                }
                (None, false) => {
                    return Err(MeshError::InvalidInput(format!(
                        "the mesh has a free edge at {:?}–{:?} that is on no loop: loops do \
                         not enclose the region",
                        nodes[c[i0]], nodes[c[i1]]
                    )));
                }
                (None, true) => {}
            }
        }
        elements.push(el);
    }
    let mut boundary = Vec::with_capacity(n_input);
    for (g, b) in boundary_found.into_iter().enumerate() {
        match b {
            Some(b) => boundary.push(b),
            None => {
                return Err(MeshError::InvalidInput(format!(
                    "loop edge {g} (global numbering) bounds no triangle: check loop nesting"
                )))
            }
        }
    }
    let loop_nodes = domain
        .loops
        .iter()
        .enumerate()
        .map(|(l, lp)| {
            (0..lp.vertices.len())
                .flat_map(|i| {
                    let g = loop_start[l] + i;
                    [vertex_id[g], loop_edge_slot[g]]
                })
                .collect()
        })
        .collect();
    let mut mesh = TriMesh {
        nodes,
        n_vertices,
        elements,
        boundary,
        parts: domain.parts.clone(),
    };
    mesh.validate().map_err(MeshError::InvalidInput)?;
    if options.repair_min_relative_det_j > 0.0 {
        let r =
            crate::quality::repair_curved_elements(&mut mesh, options.repair_min_relative_det_j);
        if r.n_poor_before > 0 {
            tracing::debug!(
                poor_before = r.n_poor_before,
                poor_after = r.n_poor_after,
                worst_before = r.worst_before,
                worst_after = r.worst_after,
                moves = r.moves,
                "meshgen: repaired elements on strongly curved boundary edges"
            );
        }
    }
    check_not_inverted(&mesh)?;
    Ok(PlanarMesh { mesh, loop_nodes })
}

/// Error if any element is inverted: corner area ≤ 0, or a non-positive P2
/// Jacobian at the sample points of [`crate::quality`] (every element: after
/// [`crate::quality::repair_curved_elements`] interior edges may be curved too).
/// The message gives, for an element on a boundary edge, that edge's P2 node offset
/// from the chord midpoint along and across the chord, relative to its length.
pub(crate) fn check_not_inverted(mesh: &TriMesh) -> Result<(), MeshError> {
    let bad = |e: usize, d: f64| {
        let mut edge_info = String::new();
        for b in mesh.boundary.iter().filter(|b| b.element == e) {
            let (p, q, m) = (
                mesh.nodes[b.nodes[0]],
                mesh.nodes[b.nodes[1]],
                mesh.nodes[b.nodes[2]],
            );
            let t = [q[0] - p[0], q[1] - p[1]];
            let l2 = t[0] * t[0] + t[1] * t[1];
            let o = [m[0] - 0.5 * (p[0] + q[0]), m[1] - 0.5 * (p[1] + q[1])];
            let along = (o[0] * t[0] + o[1] * t[1]) / l2;
            let across = (t[0] * o[1] - t[1] * o[0]) / l2;
            edge_info += &format!(
                "; its boundary edge (length {:.3e}) has its P2 node off the chord midpoint by \
                 {along:.3} along and {across:.3} across the chord (relative to the length{})",
                l2.sqrt(),
                if along.abs() > 0.25 {
                    ": beyond 1/4 along the chord the P2 edge's tangent reverses at one end, \
                     and only curved interior edges can follow it"
                } else {
                    ""
                }
            );
        }
        MeshError::InvertedElement(format!(
            "element {e} (corners {:?}) has relative det J = {d:.3e} ≤ 0{edge_info}: the \
             boundary is too coarse for its curvature, or its P2 nodes are too far from the \
             edge midpoints; refine h near curved boundaries",
            mesh.corner_coords(e)
        ))
    };
    for e in 0..mesh.n_elements() {
        let a = mesh.corner_signed_area(e);
        if !(a > 0.0) {
            return Err(bad(e, a));
        }
        let x = mesh.element_coords(e);
        let mut d = crate::quality::min_relative_det_j(&x);
        if d > 0.0 && !(crate::quality::min_det_j_bound(&x) > 0.0) {
            // Valid at the 15 sample points but not provably valid: sample densely
            // (det J is quadratic; the assembler evaluates it at quadrature points).
            let mut m = f64::INFINITY;
            for i in 0..=16 {
                for j in 0..=(16 - i) {
                    let g = crate::element::p2_ref_grads([i as f64 / 16.0, j as f64 / 16.0]);
                    let jm = crate::element::p2_jacobian(&x, &g);
                    m = m.min(jm[0][0] * jm[1][1] - jm[0][1] * jm[1][0]);
                }
            }
            d = d.min(m / (2.0 * a));
        }
        if !(d > 0.0) {
            return Err(bad(e, d));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit square, 4 edges per side (h = 1/4); the P2 node of the second bottom edge
    /// is pulled into the domain by `across` and along the chord by `along` (relative to
    /// the edge length), as a solid's wrinkled surface edge would be.
    fn square_with_bent_edge(along: f64, across: f64) -> PlanarDomain {
        let n = 4;
        let mut vertices = Vec::new();
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        for s in 0..4 {
            let (a, b) = (corners[s], corners[(s + 1) % 4]);
            for i in 0..n {
                let t = i as f64 / n as f64;
                vertices.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        let m = vertices.len();
        let mut edge_nodes: Vec<[f64; 2]> = (0..m)
            .map(|i| {
                let (p, q) = (vertices[i], vertices[(i + 1) % m]);
                [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]
            })
            .collect();
        let l = 1.0 / n as f64;
        edge_nodes[1] = [edge_nodes[1][0] + along * l, edge_nodes[1][1] + across * l];
        PlanarDomain {
            parts: vec!["boundary".into()],
            loops: vec![DiscreteLoop {
                vertices,
                edge_nodes,
                edge_parts: vec![0; m],
            }],
        }
    }

    #[test]
    fn element_on_a_strongly_bent_edge_is_repaired_not_rejected() {
        let d = square_with_bent_edge(0.2, 0.45);
        let off = RefineOptions {
            repair_min_relative_det_j: 0.0,
            ..Default::default()
        };
        let r = mesh_planar_domain(&d, &UniformSize(0.25), &off);
        assert!(
            matches!(r, Err(MeshError::InvertedElement(_))),
            "straight-sided element on the bent edge folds: {:?}",
            r.map(|m| crate::quality::mesh_quality(&m.mesh))
        );
        let m = mesh_planar_domain(&d, &UniformSize(0.25), &RefineOptions::default()).unwrap();
        let q = crate::quality::mesh_quality(&m.mesh);
        assert_eq!(q.n_inverted, 0);
        assert!(q.min_relative_det_j > 0.3, "{q:?}");
        // Boundary nodes untouched (the bent edge node included).
        for (i, &k) in m.loop_nodes[0].iter().enumerate() {
            let want = if i % 2 == 0 {
                d.loops[0].vertices[i / 2]
            } else {
                d.loops[0].edge_nodes[i / 2]
            };
            assert_eq!(m.mesh.nodes[k], want);
        }
    }

    #[test]
    fn straight_boundaries_are_left_alone() {
        let d = square_with_bent_edge(0.0, 0.0);
        let a = mesh_planar_domain(&d, &UniformSize(0.1), &RefineOptions::default()).unwrap();
        let off = RefineOptions {
            repair_min_relative_det_j: 0.0,
            ..Default::default()
        };
        let b = mesh_planar_domain(&d, &UniformSize(0.1), &off).unwrap();
        assert_eq!(a.mesh.nodes, b.mesh.nodes, "no poor element, nothing moved");
    }
}
