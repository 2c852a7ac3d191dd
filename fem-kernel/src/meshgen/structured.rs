//! Structured P2 triangle meshes of mapped quadrilaterals.
//!
//! A patch is the image of the unit square `(s, t) ∈ [0,1]²` under a map
//! `x = map(s, t)` (bilinear for straight-sided patches, anything smooth for
//! curved ones). The square is cut into `nx × ny` cells, each split into two
//! triangles along the diagonal `(i, j) → (i+1, j+1)`:
//!
//! ```text
//!  t
//!  ^   d-----c        d = (i, j+1), c = (i+1, j+1)
//!  |   | T2 /|        T1 = [a, b, c], T2 = [a, c, d]
//!  |   |  /  |
//!  |   |/ T1 |
//!  |   a-----b  -> s  a = (i, j),   b = (i+1, j)
//! ```
//!
//! Edge nodes are placed at `map` of the parametric midpoint, so curved sides
//! are followed exactly at the nodes (isoparametric P2). Numbering is vertex
//! first ([`crate::mesh`]); boundary edges keep the domain on their left.
//! The four sides are `[bottom (t = 0), right (s = 1), top (t = 1), left (s = 0)]`;
//! each gets a part name (sides may share one).
//!
//! Units: whatever the map returns (scenes use metres).
use crate::mesh::{BoundaryEdge, TriMesh, EDGE_CORNERS};
use std::collections::HashMap;

/// Side names of a patch, in the order `[bottom, right, top, left]`.
pub type SideNames<'a> = [&'a str; 4];

/// Mesh of the image of the unit square under `map`, `nx × ny` cells, 2 P2
/// triangles per cell. Errors when `nx` or `ny` is zero or the map produces an
/// inverted (clockwise or degenerate) triangle.
pub fn mapped_patch(
    nx: usize,
    ny: usize,
    map: impl Fn(f64, f64) -> [f64; 2],
    sides: SideNames<'_>,
) -> Result<TriMesh, String> {
    if nx == 0 || ny == 0 {
        return Err(format!(
            "structured patch needs at least one cell per direction, got nx = {nx}, ny = {ny}"
        ));
    }
    let vid = |i: usize, j: usize| j * (nx + 1) + i;
    let par = |i: usize, j: usize| [i as f64 / nx as f64, j as f64 / ny as f64];
    let mut nodes: Vec<[f64; 2]> = Vec::with_capacity((2 * nx + 1) * (2 * ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let [s, t] = par(i, j);
            nodes.push(map(s, t));
        }
    }
    let n_vertices = nodes.len();
    // Vertex grid position of each vertex, for midpoints in parameter space.
    let grid = |v: usize| (v % (nx + 1), v / (nx + 1));
    let mut edge_node: HashMap<(usize, usize), usize> = HashMap::new();
    let mut elements = Vec::with_capacity(2 * nx * ny);
    // directed edge (a, b) -> (element, local edge)
    let mut owner: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1));
            for tri in [[a, b, c], [a, c, d]] {
                let e = elements.len();
                let mut el = [tri[0], tri[1], tri[2], 0, 0, 0];
                for (k, &(l0, l1)) in EDGE_CORNERS.iter().enumerate() {
                    let (p, q) = (tri[l0], tri[l1]);
                    let key = (p.min(q), p.max(q));
                    let m = *edge_node.entry(key).or_insert_with(|| {
                        let (ip, jp) = grid(p);
                        let (iq, jq) = grid(q);
                        let s = 0.5 * (ip + iq) as f64 / nx as f64;
                        let t = 0.5 * (jp + jq) as f64 / ny as f64;
                        nodes.push(map(s, t));
                        nodes.len() - 1
                    });
                    el[3 + k] = m;
                    owner.insert((p, q), (e, k));
                }
                elements.push(el);
            }
        }
    }
    let mut parts: Vec<String> = Vec::new();
    let mut part_of = |name: &str| -> usize {
        if let Some(p) = parts.iter().position(|x| x == name) {
            p
        } else {
            parts.push(name.to_string());
            parts.len() - 1
        }
    };
    let side_ids: Vec<usize> = sides.iter().map(|s| part_of(s)).collect();
    let mut boundary = Vec::with_capacity(2 * (nx + ny));
    let mut push = |p: usize, q: usize, part: usize| -> Result<(), String> {
        let &(element, local_edge) = owner
            .get(&(p, q))
            .ok_or_else(|| format!("internal: boundary edge {p}->{q} has no owner"))?;
        let mid = edge_node[&(p.min(q), p.max(q))];
        boundary.push(BoundaryEdge {
            nodes: [p, q, mid],
            part,
            element,
            local_edge,
        });
        Ok(())
    };
    for i in 0..nx {
        push(vid(i, 0), vid(i + 1, 0), side_ids[0])?;
    }
    for j in 0..ny {
        push(vid(nx, j), vid(nx, j + 1), side_ids[1])?;
    }
    for i in (0..nx).rev() {
        push(vid(i + 1, ny), vid(i, ny), side_ids[2])?;
    }
    for j in (0..ny).rev() {
        push(vid(0, j + 1), vid(0, j), side_ids[3])?;
    }
    let mesh = TriMesh {
        nodes,
        n_vertices,
        elements,
        boundary,
        parts,
    };
    for e in 0..mesh.n_elements() {
        if mesh.corner_signed_area(e) <= 0.0 {
            return Err(format!(
                "structured patch: element {e} is inverted or degenerate; the map must be \
                 orientation preserving (counter-clockwise sides bottom, right, top, left)"
            ));
        }
    }
    mesh.validate()?;
    Ok(mesh)
}

/// Straight-sided quadrilateral with corners `[p0, p1, p2, p3]` counter-clockwise
/// (p0 = (s,t) = (0,0), p1 = (1,0), p2 = (1,1), p3 = (0,1)), bilinear map.
pub fn quad_patch(
    corners: [[f64; 2]; 4],
    nx: usize,
    ny: usize,
    sides: SideNames<'_>,
) -> Result<TriMesh, String> {
    let [p0, p1, p2, p3] = corners;
    mapped_patch(
        nx,
        ny,
        move |s, t| {
            let w = [(1.0 - s) * (1.0 - t), s * (1.0 - t), s * t, (1.0 - s) * t];
            [
                w[0] * p0[0] + w[1] * p1[0] + w[2] * p2[0] + w[3] * p3[0],
                w[0] * p0[1] + w[1] * p1[1] + w[2] * p2[1] + w[3] * p3[1],
            ]
        },
        sides,
    )
}

/// Axis-aligned rectangle `[x0, x0 + lx] × [y0, y0 + ly]`, parts "bottom", "right",
/// "top", "left".
pub fn rectangle(
    origin: [f64; 2],
    lx: f64,
    ly: f64,
    nx: usize,
    ny: usize,
) -> Result<TriMesh, String> {
    let [x0, y0] = origin;
    quad_patch(
        [[x0, y0], [x0 + lx, y0], [x0 + lx, y0 + ly], [x0, y0 + ly]],
        nx,
        ny,
        ["bottom", "right", "top", "left"],
    )
}

/// Cook's membrane (metres): corners (0,0), (0.048,0.044), (0.048,0.060), (0,0.044),
/// `n × n` cells. Parts: "clamped" (left, x = 0), "load" (right, x = 0.048),
/// "bottom", "top". The top-right corner (0.048, 0.060) is vertex `n·(n+1) + n`,
/// see [`cooks_membrane_tip`].
pub fn cooks_membrane(n: usize) -> Result<TriMesh, String> {
    quad_patch(
        [[0.0, 0.0], [0.048, 0.044], [0.048, 0.060], [0.0, 0.044]],
        n,
        n,
        ["bottom", "load", "top", "clamped"],
    )
}

/// Node index of the top-right corner (0.048, 0.060) of [`cooks_membrane`]`(n)`.
pub fn cooks_membrane_tip(n: usize) -> usize {
    n * (n + 1) + n
}

/// The Turek–Hron CSM/FSI elastic beam (metres): length to x = 0.6, height 0.02
/// centred on y = 0.2, its left end the arc of the cylinder of radius 0.05 centred
/// at (0.2, 0.2) it is attached to (so the free length is 0.351 at the top and
/// bottom faces, 0.35 on the centreline). `nx × ny` cells. Parts: "clamped"
/// (arc), "tip" (x = 0.6), "bottom", "top". Point A = (0.6, 0.2) is a node when
/// `ny` is even: see [`turek_hron_point_a`].
pub fn turek_hron_beam(nx: usize, ny: usize) -> Result<TriMesh, String> {
    let (cx, cy, r, h, x_end) = (0.2, 0.2, 0.05, 0.02, 0.6);
    mapped_patch(
        nx,
        ny,
        move |s, t| {
            let y = cy - 0.5 * h + h * t;
            let x_left = cx + (r * r - (y - cy) * (y - cy)).sqrt();
            [x_left + s * (x_end - x_left), y]
        },
        ["bottom", "tip", "top", "clamped"],
    )
}

/// Node index of point A = (0.6, 0.2) of [`turek_hron_beam`]`(nx, ny)`: the
/// vertex at mid-height of the tip for even `ny`, else the edge node there.
pub fn turek_hron_point_a(mesh: &TriMesh) -> usize {
    let a = [0.6, 0.2];
    (0..mesh.n_nodes())
        .min_by(|&i, &j| {
            let d = |k: usize| (mesh.nodes[k][0] - a[0]).hypot(mesh.nodes[k][1] - a[1]);
            d(i).total_cmp(&d(j))
        })
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p2_area(mesh: &TriMesh) -> f64 {
        let mut el = crate::element::P2Element::new(4);
        (0..mesh.n_elements())
            .map(|e| {
                el.reinit(&mesh.element_coords(e));
                el.jxw.iter().sum::<f64>()
            })
            .sum()
    }

    #[test]
    fn cooks_membrane_area_and_parts() {
        let m = cooks_membrane(4).unwrap();
        m.validate().unwrap();
        // trapezoid: parallel sides 44 and 16 mm, width 48 mm
        assert!((p2_area(&m) - 0.5 * (0.044 + 0.016) * 0.048).abs() < 1e-15);
        let tip = cooks_membrane_tip(4);
        assert!((m.nodes[tip][0] - 0.048).abs() < 1e-15 && (m.nodes[tip][1] - 0.060).abs() < 1e-15);
        assert_eq!(m.part_nodes(m.part_id("clamped").unwrap()).len(), 9);
        assert_eq!(m.n_nodes(), 9 * 9);
    }

    #[test]
    fn boundary_is_closed_and_ccw() {
        let m = rectangle([0.0, 0.0], 2.0, 1.0, 3, 2).unwrap();
        // Σ over boundary edges of x dy (trapezoid on straight edges) = area
        let a: f64 = m
            .boundary
            .iter()
            .map(|b| {
                let (p, q) = (m.nodes[b.nodes[0]], m.nodes[b.nodes[1]]);
                0.5 * (p[0] + q[0]) * (q[1] - p[1])
            })
            .sum();
        assert!((a - 2.0).abs() < 1e-14);
        assert_eq!(m.boundary.len(), 10);
    }

    #[test]
    fn turek_hron_beam_follows_the_cylinder() {
        let m = turek_hron_beam(8, 2).unwrap();
        let a = turek_hron_point_a(&m);
        assert!((m.nodes[a][0] - 0.6).abs() < 1e-15 && (m.nodes[a][1] - 0.2).abs() < 1e-15);
        for &k in &m.part_nodes(m.part_id("clamped").unwrap()) {
            let [x, y] = m.nodes[k];
            assert!(((x - 0.2).hypot(y - 0.2) - 0.05).abs() < 1e-15);
        }
        assert!(mapped_patch(0, 1, |s, t| [s, t], ["a", "b", "c", "d"]).is_err());
        assert!(mapped_patch(1, 1, |s, t| [-s, t], ["a", "b", "c", "d"]).is_err());
    }
}
