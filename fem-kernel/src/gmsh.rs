//! Reader for ASCII Gmsh `.msh` 4.1 files with 6-node triangles → [`TriMesh`].
//!
//! Supported: `$MeshFormat` 4.1 ASCII, `$PhysicalNames`, `$Entities`, `$Nodes`
//! (non-parametric and parametric blocks), `$Elements` with types
//! 9 (6-node triangle), 8 (3-node line) and 15 (point, ignored). Any other
//! element type (linear triangles, quads, …) is an error that says to set
//! `Mesh.ElementOrder = 2` and use triangles. Unknown sections are skipped.
//!
//! * Boundary parts are the physical groups of dimension 1, named after their
//!   physical name (or `"physical_<tag>"` without a name). A boundary edge that
//!   no physical line covers goes to the part `"unlabelled"`. Lines inside the
//!   triangulated region are ignored.
//! * Triangles are reoriented counter-clockwise; nodes are renumbered vertex-first
//!   (corners in order of first use, then edge nodes), unused nodes dropped.
//! * Gmsh's 6-node triangle is `[v0, v1, v2, m01, m12, m20]`, the same local
//!   numbering as [`crate::mesh`]; its 3-node line is `[start, end, middle]`.
//!
//! Coordinates are taken as written (z ignored; Gmsh works in whatever unit the
//! `.geo` used: scale to metres yourself if needed).

use std::collections::HashMap;
use std::path::Path;

use crate::mesh::{BoundaryEdge, TriMesh, EDGE_CORNERS};
use crate::meshgen::MeshError;

fn err(msg: impl Into<String>) -> MeshError {
    MeshError::Gmsh(msg.into())
}

/// Read a `.msh` file.
pub fn read_msh(path: &Path) -> Result<TriMesh, MeshError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        err(format!(
            "cannot read '{}': {e}; give a readable ASCII Gmsh 4.1 .msh file",
            path.display()
        ))
    })?;
    parse_msh(&text).map_err(|e| match e {
        MeshError::Gmsh(m) => err(format!("{}: {m}", path.display())),
        other => other,
    })
}

struct Tokens<'a> {
    it: std::iter::Peekable<std::str::SplitWhitespace<'a>>,
    section: &'static str,
}

impl<'a> Tokens<'a> {
    fn next_str(&mut self) -> Result<&'a str, MeshError> {
        self.it
            .next()
            .ok_or_else(|| err(format!("file ends inside ${}", self.section)))
    }
    fn usize(&mut self) -> Result<usize, MeshError> {
        let t = self.next_str()?;
        t.parse().map_err(|_| {
            err(format!(
                "in ${}: expected an integer, found '{t}'",
                self.section
            ))
        })
    }
    fn i64(&mut self) -> Result<i64, MeshError> {
        let t = self.next_str()?;
        t.parse().map_err(|_| {
            err(format!(
                "in ${}: expected an integer, found '{t}'",
                self.section
            ))
        })
    }
    fn f64(&mut self) -> Result<f64, MeshError> {
        let t = self.next_str()?;
        let v: f64 = t.parse().map_err(|_| {
            err(format!(
                "in ${}: expected a number, found '{t}'",
                self.section
            ))
        })?;
        if !v.is_finite() {
            return Err(err(format!(
                "in ${}: non-finite coordinate '{t}'",
                self.section
            )));
        }
        Ok(v)
    }
}

/// Parse the text of a `.msh` 4.1 ASCII file.
pub fn parse_msh(text: &str) -> Result<TriMesh, MeshError> {
    let mut physical_names: HashMap<(usize, i64), String> = HashMap::new();
    // (dim, entity tag) → physical tags
    let mut entity_phys: HashMap<(usize, i64), Vec<i64>> = HashMap::new();
    let mut node_coords: HashMap<u64, [f64; 2]> = HashMap::new();
    let mut tris: Vec<[u64; 6]> = Vec::new();
    let mut lines: Vec<([u64; 3], i64)> = Vec::new(); // nodes, entity tag
    let mut seen_format = false;

    // Physical names need line-based parsing (quoted names with spaces).
    let mut rest = text;
    while let Some(pos) = rest.find('$') {
        rest = &rest[pos..];
        let header_end = rest.find(|c: char| c.is_whitespace()).unwrap_or(rest.len());
        let header = &rest[..header_end];
        let body_start = header_end;
        let end_tag = format!("$End{}", &header[1..]);
        let body_end = rest[body_start..]
            .find(&end_tag)
            .map(|p| body_start + p)
            .ok_or_else(|| err(format!("section {header} has no {end_tag}")))?;
        let body = &rest[body_start..body_end];
        rest = &rest[body_end + end_tag.len()..];
        match header {
            "$MeshFormat" => {
                let mut t = body.split_whitespace();
                let version = t.next().unwrap_or("");
                let file_type = t.next().unwrap_or("");
                if !version.starts_with("4.1") {
                    return Err(err(format!(
                        "format version {version}: only 4.1 is supported; export with \
                         `gmsh -format msh41` (Mesh.MshFileVersion = 4.1)"
                    )));
                }
                if file_type != "0" {
                    return Err(err(
                        "binary .msh: only ASCII is supported; set Mesh.Binary = 0",
                    ));
                }
                seen_format = true;
            }
            "$PhysicalNames" => {
                let mut ls = body.lines().map(str::trim).filter(|l| !l.is_empty());
                let n: usize = ls
                    .next()
                    .and_then(|l| l.parse().ok())
                    .ok_or_else(|| err("$PhysicalNames: first line must be the count"))?;
                for _ in 0..n {
                    let l = ls
                        .next()
                        .ok_or_else(|| err("$PhysicalNames: fewer names than announced"))?;
                    let mut parts = l.splitn(3, char::is_whitespace);
                    let dim: usize = parts
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| err(format!("$PhysicalNames: bad line '{l}'")))?;
                    let tag: i64 = parts
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| err(format!("$PhysicalNames: bad line '{l}'")))?;
                    let name = parts
                        .next()
                        .unwrap_or("")
                        .trim()
                        .trim_matches('"')
                        .to_string();
                    physical_names.insert((dim, tag), name);
                }
            }
            "$Entities" => {
                let mut t = Tokens {
                    it: body.split_whitespace().peekable(),
                    section: "Entities",
                };
                let counts = [t.usize()?, t.usize()?, t.usize()?, t.usize()?];
                for (dim, &count) in counts.iter().enumerate() {
                    for _ in 0..count {
                        let tag = t.i64()?;
                        let n_box = if dim == 0 { 3 } else { 6 };
                        for _ in 0..n_box {
                            t.f64()?;
                        }
                        let np = t.usize()?;
                        let phys = (0..np).map(|_| t.i64()).collect::<Result<Vec<_>, _>>()?;
                        if dim > 0 {
                            let nb = t.usize()?;
                            for _ in 0..nb {
                                t.i64()?;
                            }
                        }
                        entity_phys.insert((dim, tag), phys);
                    }
                }
            }
            "$Nodes" => {
                let mut t = Tokens {
                    it: body.split_whitespace().peekable(),
                    section: "Nodes",
                };
                let n_blocks = t.usize()?;
                let _n = t.usize()?;
                t.usize()?;
                t.usize()?;
                for _ in 0..n_blocks {
                    let dim = t.usize()?;
                    let _tag = t.i64()?;
                    let parametric = t.usize()? != 0;
                    let nb = t.usize()?;
                    let tags = (0..nb)
                        .map(|_| t.usize().map(|v| v as u64))
                        .collect::<Result<Vec<_>, _>>()?;
                    for tag in tags {
                        let (x, y, _z) = (t.f64()?, t.f64()?, t.f64()?);
                        if parametric {
                            for _ in 0..dim {
                                t.f64()?;
                            }
                        }
                        node_coords.insert(tag, [x, y]);
                    }
                }
            }
            "$Elements" => {
                let mut t = Tokens {
                    it: body.split_whitespace().peekable(),
                    section: "Elements",
                };
                let n_blocks = t.usize()?;
                t.usize()?;
                t.usize()?;
                t.usize()?;
                for _ in 0..n_blocks {
                    let _dim = t.usize()?;
                    let entity = t.i64()?;
                    let etype = t.usize()?;
                    let nb = t.usize()?;
                    let nn = match etype {
                        9 => 6,
                        8 => 3,
                        15 => 1,
                        2 => {
                            return Err(err(
                                "3-node triangles (type 2): ekfsi needs 6-node triangles; set \
                             Mesh.ElementOrder = 2 (or `gmsh -order 2`)",
                            ))
                        }
                        1 => {
                            return Err(err(
                                "2-node lines (type 1): ekfsi needs 3-node lines; set \
                             Mesh.ElementOrder = 2 (or `gmsh -order 2`)",
                            ))
                        }
                        other => {
                            return Err(err(format!(
                            "element type {other} is not supported: only 6-node triangles (9), \
                             3-node lines (8) and points (15); mesh with triangles only \
                             (no Recombine) at Mesh.ElementOrder = 2 with \
                             Mesh.SecondOrderIncomplete = 0"
                        )))
                        }
                    };
                    for _ in 0..nb {
                        t.usize()?;
                        let mut v = [0u64; 6];
                        for slot in v.iter_mut().take(nn) {
                            *slot = t.usize()? as u64;
                        }
                        match etype {
                            9 => tris.push(v),
                            8 => lines.push(([v[0], v[1], v[2]], entity)),
                            _ => {}
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if !seen_format {
        return Err(err("no $MeshFormat section: not a Gmsh .msh file"));
    }
    if tris.is_empty() {
        return Err(err(
            "no 6-node triangles: define a Physical Surface (Gmsh saves only elements in \
             physical groups) and mesh at order 2",
        ));
    }

    // --- renumber vertex-first ---
    let mut vid: HashMap<u64, usize> = HashMap::new();
    let mut nodes: Vec<[f64; 2]> = Vec::new();
    let coord = |tag: u64| -> Result<[f64; 2], MeshError> {
        node_coords.get(&tag).copied().ok_or_else(|| {
            err(format!(
                "element uses node {tag} which $Nodes does not define"
            ))
        })
    };
    for t in &tris {
        for &tag in &t[..3] {
            if let std::collections::hash_map::Entry::Vacant(e) = vid.entry(tag) {
                e.insert(nodes.len());
                nodes.push(coord(tag)?);
            }
        }
    }
    let n_vertices = nodes.len();
    for t in &tris {
        for &tag in &t[3..] {
            match vid.get(&tag) {
                Some(&k) if k < n_vertices => {
                    return Err(err(format!(
                        "node {tag} is a corner of one triangle and an edge node of another: \
                         the P2 mesh is not conforming"
                    )))
                }
                Some(_) => {}
                None => {
                    vid.insert(tag, nodes.len());
                    nodes.push(coord(tag)?);
                }
            }
        }
    }
    let mut elements = Vec::with_capacity(tris.len());
    for (e, t) in tris.iter().enumerate() {
        let el: [usize; 6] = std::array::from_fn(|i| vid[&t[i]]);
        let c = [nodes[el[0]], nodes[el[1]], nodes[el[2]]];
        let area = crate::quality::signed_area(&c);
        if area == 0.0 {
            return Err(err(format!("triangle {e} is degenerate (zero area)")));
        }
        elements.push(if area > 0.0 {
            el
        } else {
            [el[0], el[2], el[1], el[5], el[4], el[3]]
        });
    }

    // --- boundary edges and parts ---
    let mut parts: Vec<String> = Vec::new();
    let mut part_of_name: HashMap<String, usize> = HashMap::new();
    let mut part_id = |name: String, parts: &mut Vec<String>| -> usize {
        *part_of_name.entry(name.clone()).or_insert_with(|| {
            parts.push(name);
            parts.len() - 1
        })
    };
    let mut edge_part: HashMap<(usize, usize), usize> = HashMap::new();
    for (ln, entity) in &lines {
        let phys = entity_phys.get(&(1, *entity)).cloned().unwrap_or_default();
        let Some(&ptag) = phys.first() else { continue };
        let name = physical_names
            .get(&(1, ptag))
            .cloned()
            .unwrap_or_else(|| format!("physical_{ptag}"));
        let (Some(&a), Some(&b)) = (vid.get(&ln[0]), vid.get(&ln[1])) else {
            continue;
        };
        let p = part_id(name, &mut parts);
        edge_part.insert((a.min(b), a.max(b)), p);
    }
    let topo = crate::topology::Topology::new(&TriMesh {
        nodes: nodes.clone(),
        n_vertices,
        elements: elements.clone(),
        boundary: vec![],
        parts: vec![],
    })
    .map_err(err)?;
    let mut boundary = Vec::new();
    let mut unlabelled = None;
    for edge in topo.boundary_edges() {
        let (e, k) = edge.first;
        let el = &elements[e];
        let (i0, i1) = EDGE_CORNERS[k];
        let key = (edge.vertices[0], edge.vertices[1]);
        let part = match edge_part.get(&key) {
            Some(&p) => p,
            None => *unlabelled.get_or_insert_with(|| part_id("unlabelled".into(), &mut parts)),
        };
        boundary.push(BoundaryEdge {
            nodes: [el[i0], el[i1], el[3 + k]],
            part,
            element: e,
            local_edge: k,
        });
    }
    if unlabelled.is_some() {
        tracing::warn!("gmsh: boundary edges without a physical line went to part 'unlabelled'");
    }
    let mesh = TriMesh {
        nodes,
        n_vertices,
        elements,
        boundary,
        parts,
    };
    mesh.validate().map_err(err)?;
    tracing::info!(
        nodes = mesh.n_nodes(),
        elements = mesh.n_elements(),
        parts = ?mesh.parts,
        "read gmsh mesh"
    );
    Ok(mesh)
}

/// Write `mesh` as an ASCII Gmsh 4.1 file: one curve entity and physical line per
/// boundary part (named after the part), one surface entity and physical surface
/// named `"domain"`, 6-node triangles and 3-node lines (node tags = mesh ids + 1).
/// Reading it back with [`parse_msh`] gives the same mesh up to node numbering
/// (the reader numbers vertices in order of first use).
pub fn write_msh(mesh: &TriMesh) -> String {
    use std::fmt::Write;
    let np = mesh.parts.len();
    let mut s = String::new();
    s += "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
    let _ = writeln!(s, "$PhysicalNames\n{}", np + 1);
    for (i, name) in mesh.parts.iter().enumerate() {
        let _ = writeln!(s, "1 {} \"{}\"", i + 1, name.replace('"', "'"));
    }
    let _ = writeln!(s, "2 {} \"domain\"\n$EndPhysicalNames", np + 1);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &mesh.nodes {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let bbox = format!("{:e} {:e} 0 {:e} {:e} 0", lo[0], lo[1], hi[0], hi[1]);
    let _ = writeln!(s, "$Entities\n0 {np} 1 0");
    for i in 0..np {
        let _ = writeln!(s, "{} {bbox} 1 {} 0", i + 1, i + 1);
    }
    let _ = write!(s, "1 {bbox} 1 {} {np}", np + 1);
    for i in 0..np {
        let _ = write!(s, " {}", i + 1);
    }
    s += "\n$EndEntities\n";
    let n = mesh.n_nodes();
    let _ = writeln!(s, "$Nodes\n1 {n} 1 {n}\n2 1 0 {n}");
    for k in 0..n {
        let _ = writeln!(s, "{}", k + 1);
    }
    for p in &mesh.nodes {
        let _ = writeln!(s, "{:.17e} {:.17e} 0", p[0], p[1]);
    }
    s += "$EndNodes\n";
    let nb = mesh.boundary.len();
    let ne = mesh.n_elements();
    let _ = writeln!(s, "$Elements\n{} {} 1 {}", np + 1, nb + ne, nb + ne);
    let mut tag = 1;
    for part in 0..np {
        let edges: Vec<_> = mesh.part_edges(part).collect();
        let _ = writeln!(s, "1 {} 8 {}", part + 1, edges.len());
        for b in edges {
            let _ = writeln!(
                s,
                "{tag} {} {} {}",
                b.nodes[0] + 1,
                b.nodes[1] + 1,
                b.nodes[2] + 1
            );
            tag += 1;
        }
    }
    let _ = writeln!(s, "2 1 9 {ne}");
    for el in &mesh.elements {
        let _ = write!(s, "{tag}");
        for &k in el {
            let _ = write!(s, " {}", k + 1);
        }
        s.push('\n');
        tag += 1;
    }
    s += "$EndElements\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit square, two 6-node triangles (one written clockwise), physical lines
    /// "bottom" and "rest", written as Gmsh 4.1 would.
    const SQUARE: &str = r#"$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
3
1 1 "bottom"
1 2 "rest of boundary"
2 3 "domain"
$EndPhysicalNames
$Entities
0 2 1 0
1 0 0 0 1 0 0 1 1 0
2 0 0 0 1 1 0 1 2 0
1 0 0 0 1 1 0 1 3 2 1 2
$EndEntities
$Nodes
1 9 1 9
2 1 0 9
1
2
3
4
5
6
7
8
9
0 0 0
1 0 0
1 1 0
0 1 0
0.5 0 0
1 0.5 0
0.5 1 0
0 0.5 0
0.5 0.5 0
$EndNodes
$Elements
3 6 1 6
1 1 8 1
1 1 2 5
1 2 8 3
2 2 3 6
3 3 4 7
4 4 1 8
2 1 9 2
5 1 2 3 5 6 9
6 1 4 3 8 7 9
$EndElements
"#;

    #[test]
    fn reads_square_with_parts_and_ccw_elements() {
        let m = parse_msh(SQUARE).unwrap();
        assert_eq!(m.n_elements(), 2);
        assert_eq!(m.n_vertices, 4);
        assert_eq!(m.n_nodes(), 9);
        for e in 0..2 {
            assert!(m.corner_signed_area(e) > 0.0);
        }
        let b = m.part_id("bottom").unwrap();
        let r = m.part_id("rest of boundary").unwrap();
        assert_eq!(m.part_edges(b).count(), 1);
        assert_eq!(m.part_edges(r).count(), 3);
        // Bottom edge runs +x (domain on the left).
        let e = m.part_edges(b).next().unwrap();
        assert_eq!(m.nodes[e.nodes[0]], [0.0, 0.0]);
        assert_eq!(m.nodes[e.nodes[1]], [1.0, 0.0]);
        assert_eq!(m.nodes[e.nodes[2]], [0.5, 0.0]);
    }

    /// Round trip of a generated channel-with-capsule mesh: same counts, parts,
    /// per-part edge counts, P2 area and node coordinate set.
    #[test]
    fn write_then_read_round_trip() {
        use crate::meshgen::channel::*;
        let ch = ChannelSpec::centred(100e-6, 50e-6);
        let p = ParticleSpec {
            shape: ParticleShape::Capsule {
                length: 12e-6,
                radius: 1e-6,
            },
            centre: [-20e-6, 0.0],
            angle: 1.0,
        };
        let m = mesh_channel_with_particle(
            &ch,
            Some(&p),
            &MeshSizing::from_resolution(3.0, 1e-6),
            false,
        )
        .unwrap()
        .fluid;
        let r = parse_msh(&write_msh(&m)).unwrap();
        assert_eq!(
            (r.n_nodes(), r.n_vertices, r.n_elements()),
            (m.n_nodes(), m.n_vertices, m.n_elements())
        );
        assert_eq!(r.parts, m.parts);
        for (i, _) in m.parts.iter().enumerate() {
            assert_eq!(r.part_edges(i).count(), m.part_edges(i).count());
        }
        let area = |mesh: &TriMesh| {
            let mut el = crate::element::P2Element::new(4);
            (0..mesh.n_elements())
                .map(|e| {
                    el.reinit(&mesh.element_coords(e));
                    el.jxw.iter().sum::<f64>()
                })
                .sum::<f64>()
        };
        assert!((area(&r) - area(&m)).abs() < 1e-12 * area(&m));
        let key = |q: &[f64; 2]| (q[0].to_bits(), q[1].to_bits());
        let a: std::collections::HashSet<_> = m.nodes.iter().map(key).collect();
        assert!(
            r.nodes.iter().all(|q| a.contains(&key(q))),
            "coordinates not bit-exact"
        );
    }

    #[test]
    fn rejects_linear_and_old_formats() {
        let lin = SQUARE.replace("2 1 9 2", "2 1 2 2");
        assert!(matches!(parse_msh(&lin), Err(MeshError::Gmsh(m)) if m.contains("ElementOrder")));
        let old = SQUARE.replace("4.1 0 8", "2.2 0 8");
        assert!(matches!(parse_msh(&old), Err(MeshError::Gmsh(m)) if m.contains("4.1")));
        assert!(parse_msh("hello").is_err());
    }
}
