//! Triangle meshes: 3-node (P1) vertices plus 6-node (P2) isoparametric elements.
//!
//! # Node numbering
//!
//! Every mesh stores P2 connectivity. Nodes are numbered **vertices first**:
//! `nodes[0..n_vertices]` are triangle corners (these are also the P1 degrees of
//! freedom, e.g. the Taylor–Hood pressure), `nodes[n_vertices..]` are edge nodes.
//!
//! Local numbering of [`Tri6`] (reference corners (0,0), (1,0), (0,1)):
//!
//! ```text
//!   2
//!   |\
//!   5  4
//!   |    \
//!   0--3--1
//! ```
//!
//! node 3 sits on edge 0→1, node 4 on edge 1→2, node 5 on edge 2→0. Elements are
//! counter-clockwise (positive signed area). Edge nodes on a curved boundary lie
//! on the exact curve, so the element map is quadratic there (isoparametric) and
//! affine inside.
//!
//! # Boundary
//!
//! Boundary edges are stored with the domain on their left (outer boundaries run
//! counter-clockwise, hole boundaries clockwise), so the outward normal of edge
//! `a → b` is `(b - a)` rotated by −90°: `n = (dy, −dx)/|·|`. Each edge carries a
//! [`PartId`] naming the boundary part it belongs to ("inlet", "outlet", "walls",
//! "interface", …).
//!
//! Units: coordinates are whatever the caller uses; scenes are SI (metres),
//! solvers nondimensionalise internally.

use serde::{Deserialize, Serialize};

/// Connectivity of a 6-node triangle: `[v0, v1, v2, m01, m12, m20]` (see module docs).
pub type Tri6 = [usize; 6];

/// Index into [`TriMesh::parts`].
pub type PartId = usize;

/// Local corner pairs of the three edges of a triangle, and the local index of the
/// edge node on each: edge `k` runs `EDGE_CORNERS[k].0 → EDGE_CORNERS[k].1` with
/// middle node `3 + k`.
pub const EDGE_CORNERS: [(usize, usize); 3] = [(0, 1), (1, 2), (2, 0)];

/// One boundary edge of a P2 mesh, oriented with the domain on its left.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoundaryEdge {
    /// `[start vertex, end vertex, edge (middle) node]`.
    pub nodes: [usize; 3],
    /// The boundary part this edge belongs to.
    pub part: PartId,
    /// Element that owns this edge.
    pub element: usize,
    /// Local edge index `k` in that element (see [`EDGE_CORNERS`]).
    pub local_edge: usize,
}

/// A 2D triangle mesh with quadratic (6-node) elements and named boundary parts.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TriMesh {
    /// Node coordinates; vertices first (`0..n_vertices`), then edge nodes.
    pub nodes: Vec<[f64; 2]>,
    /// Number of vertex nodes (= number of P1 dofs).
    pub n_vertices: usize,
    /// P2 connectivity, counter-clockwise.
    pub elements: Vec<Tri6>,
    /// All boundary edges, domain on the left.
    pub boundary: Vec<BoundaryEdge>,
    /// Names of the boundary parts; `BoundaryEdge::part` indexes this list.
    pub parts: Vec<String>,
}

/// Current positions `reference + displacement` (m), point by point: the deformed nodes of a
/// mesh, or moved interface points. The two slices have the same length.
pub fn displaced(reference: &[[f64; 2]], displacement: &[[f64; 2]]) -> Vec<[f64; 2]> {
    debug_assert_eq!(reference.len(), displacement.len());
    reference
        .iter()
        .zip(displacement)
        .map(|(x, u)| [x[0] + u[0], x[1] + u[1]])
        .collect()
}

impl TriMesh {
    /// Number of nodes (P2 dofs per scalar field).
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// Id of a named boundary part, if present.
    pub fn part_id(&self, name: &str) -> Option<PartId> {
        self.parts.iter().position(|p| p == name)
    }

    /// Id of a named part, or a message that names the missing part and the ones present.
    pub fn require_part(&self, name: &str) -> Result<PartId, String> {
        self.part_id(name).ok_or_else(|| {
            format!(
                "mesh has no boundary part named '{name}'; parts present: {:?}",
                self.parts
            )
        })
    }

    /// Boundary edges of one part, in storage order.
    pub fn part_edges(&self, part: PartId) -> impl Iterator<Item = &BoundaryEdge> + '_ {
        self.boundary.iter().filter(move |e| e.part == part)
    }

    /// Sorted, de-duplicated node indices (vertices and edge nodes) on one part.
    pub fn part_nodes(&self, part: PartId) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .part_edges(part)
            .flat_map(|e| e.nodes.iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The six node coordinates of element `e`.
    pub fn element_coords(&self, e: usize) -> [[f64; 2]; 6] {
        let c = &self.elements[e];
        std::array::from_fn(|i| self.nodes[c[i]])
    }

    /// The three corner coordinates of element `e`.
    pub fn corner_coords(&self, e: usize) -> [[f64; 2]; 3] {
        let c = &self.elements[e];
        std::array::from_fn(|i| self.nodes[c[i]])
    }

    /// P1 connectivity (corners only).
    pub fn p1_element(&self, e: usize) -> [usize; 3] {
        let c = &self.elements[e];
        [c[0], c[1], c[2]]
    }

    /// Signed area of the straight triangle through the corners of element `e`.
    pub fn corner_signed_area(&self, e: usize) -> f64 {
        let [a, b, c] = self.corner_coords(e);
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
    }

    /// Returns a copy with every node moved by `displacement[node]`.
    pub fn displaced(&self, displacement: &[[f64; 2]]) -> TriMesh {
        assert_eq!(displacement.len(), self.nodes.len());
        let mut m = self.clone();
        for (x, d) in m.nodes.iter_mut().zip(displacement) {
            x[0] += d[0];
            x[1] += d[1];
        }
        m
    }

    /// Checks structural invariants: indices in range, vertex-first numbering,
    /// boundary edges consistent with their elements. Returns a message on failure.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.nodes.len();
        if self.n_vertices > n {
            return Err(format!("n_vertices {} > nodes {}", self.n_vertices, n));
        }
        for (e, c) in self.elements.iter().enumerate() {
            for (i, &k) in c.iter().enumerate() {
                if k >= n {
                    return Err(format!("element {e} node {i} = {k} out of range"));
                }
                if (i < 3) != (k < self.n_vertices) {
                    return Err(format!(
                        "element {e} local node {i} = {k} breaks vertex-first numbering"
                    ));
                }
            }
        }
        for (i, b) in self.boundary.iter().enumerate() {
            if b.part >= self.parts.len() {
                return Err(format!("boundary edge {i} has unknown part {}", b.part));
            }
            let c = self
                .elements
                .get(b.element)
                .ok_or("boundary element out of range")?;
            let (i0, i1) = EDGE_CORNERS[b.local_edge];
            if [c[i0], c[i1], c[3 + b.local_edge]] != b.nodes {
                return Err(format!("boundary edge {i} does not match its element"));
            }
        }
        Ok(())
    }
}
