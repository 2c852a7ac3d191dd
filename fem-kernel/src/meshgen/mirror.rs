//! Mirror a half mesh about a horizontal line to get an exactly symmetric mesh.
//!
//! The half mesh lies in `y ≥ y_c` and has a boundary part (the *seam*) on the
//! line `y = y_c`. Every non-seam node is reflected, `(x, y) → (x, 2y_c − y)`; seam
//! nodes are shared by both halves. Reflection reverses orientation, so a
//! reflected element `[a, b, c, ab, bc, ca]` is stored as `[a', c', b', ca', bc', ab']`
//! (CCW again); its local edge `2 − k` is the image of the original edge `k`.
//! Seam edges become interior and the seam part is removed from the part list.

use super::error::MeshError;
use crate::mesh::{BoundaryEdge, PartId, TriMesh};

/// A mirrored mesh and where each half-mesh node went.
#[derive(Clone, Debug)]
pub struct MirroredMesh {
    /// The full mesh: vertices of the upper half first (same ids as in the half
    /// mesh), then the reflected non-seam vertices, then the edge nodes likewise.
    pub mesh: TriMesh,
    /// Full-mesh id of each half-mesh node (upper copy).
    pub upper_of: Vec<usize>,
    /// Full-mesh id of the reflected copy of each half-mesh node (= `upper_of` on the seam).
    pub lower_of: Vec<usize>,
}

/// Reflect `half` about `y = y_c`. `lower_part[p]` is the part of the reflected
/// copy of a part-`p` edge (e.g. `wall_top` → `wall_bottom`); `seam` is the part
/// on the mirror line, dropped from the result (part ids above it shift down by one).
pub fn reflect_about_horizontal(
    half: &TriMesh,
    y_c: f64,
    seam: PartId,
    lower_part: &[PartId],
) -> Result<MirroredMesh, MeshError> {
    if seam >= half.parts.len() || lower_part.len() != half.parts.len() {
        return Err(MeshError::InvalidInput(format!(
            "reflect_about_horizontal: seam part {seam} / lower_part map of length {} do not \
             match the {} parts of the half mesh",
            lower_part.len(),
            half.parts.len()
        )));
    }
    let n = half.n_nodes();
    let nv = half.n_vertices;
    let mut on_seam = vec![false; n];
    for b in half.part_edges(seam) {
        for &k in &b.nodes {
            on_seam[k] = true;
        }
    }
    for (k, &s) in on_seam.iter().enumerate() {
        if s && half.nodes[k][1] != y_c {
            return Err(MeshError::NotSymmetric(format!(
                "seam node {k} at {:?} is not on the mirror line y = {y_c}",
                half.nodes[k]
            )));
        }
    }
    for (k, p) in half.nodes.iter().enumerate() {
        if p[1] < y_c {
            return Err(MeshError::NotSymmetric(format!(
                "half-mesh node {k} at {p:?} lies below the mirror line y = {y_c}"
            )));
        }
    }
    let n_seam_v = on_seam[..nv].iter().filter(|&&s| s).count();
    let nv_full = 2 * nv - n_seam_v;
    let mut upper_of = vec![0; n];
    let mut lower_of = vec![0; n];
    let mut nodes = vec![[0.0; 2]; 2 * n - on_seam.iter().filter(|&&s| s).count()];
    // vertices
    let mut next_lower = nv;
    for k in 0..nv {
        upper_of[k] = k;
        if on_seam[k] {
            lower_of[k] = k;
        } else {
            lower_of[k] = next_lower;
            next_lower += 1;
        }
    }
    debug_assert_eq!(next_lower, nv_full);
    // edge nodes
    let mut next = nv_full;
    for k in nv..n {
        upper_of[k] = next;
        next += 1;
    }
    for k in nv..n {
        if on_seam[k] {
            lower_of[k] = upper_of[k];
        } else {
            lower_of[k] = next;
            next += 1;
        }
    }
    for k in 0..n {
        let p = half.nodes[k];
        nodes[upper_of[k]] = p;
        if !on_seam[k] {
            nodes[lower_of[k]] = [p[0], 2.0 * y_c - p[1]];
        }
    }
    let ne = half.n_elements();
    let mut elements = Vec::with_capacity(2 * ne);
    for el in &half.elements {
        elements.push(std::array::from_fn(|i| upper_of[el[i]]));
    }
    for el in &half.elements {
        let m = |i: usize| lower_of[el[i]];
        elements.push([m(0), m(2), m(1), m(5), m(4), m(3)]);
    }
    let remap = |p: PartId| if p > seam { p - 1 } else { p };
    let mut boundary = Vec::with_capacity(2 * half.boundary.len());
    for b in half.boundary.iter().filter(|b| b.part != seam) {
        boundary.push(BoundaryEdge {
            nodes: b.nodes.map(|k| upper_of[k]),
            part: remap(b.part),
            element: b.element,
            local_edge: b.local_edge,
        });
    }
    for b in half.boundary.iter().filter(|b| b.part != seam) {
        let lp = lower_part[b.part];
        if lp == seam {
            return Err(MeshError::InvalidInput(
                "reflect_about_horizontal: lower_part maps a part onto the seam".into(),
            ));
        }
        boundary.push(BoundaryEdge {
            nodes: [
                lower_of[b.nodes[1]],
                lower_of[b.nodes[0]],
                lower_of[b.nodes[2]],
            ],
            part: remap(lp),
            element: ne + b.element,
            local_edge: 2 - b.local_edge,
        });
    }
    let mut parts = half.parts.clone();
    parts.remove(seam);
    let mesh = TriMesh {
        nodes,
        n_vertices: nv_full,
        elements,
        boundary,
        parts,
    };
    mesh.validate().map_err(MeshError::InvalidInput)?;
    Ok(MirroredMesh {
        mesh,
        upper_of,
        lower_of,
    })
}
