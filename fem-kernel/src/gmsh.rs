//! ASCII Gmsh `.msh` 4.1 files: the one parser ([`MshFile`]), the one writer core
//! ([`MshFile::to_msh_string`]) and the P2 mesh built on them ([`parse_msh`] → [`TriMesh`]).
//!
//! [`MshFile::parse`] reads `$MeshFormat` 4.1 ASCII, `$PhysicalNames`, `$Entities`, `$Nodes`
//! (non-parametric and parametric blocks) and `$Elements` with types 2 (3-node triangle),
//! 9 (6-node triangle), 1 (2-node line), 8 (3-node line) and 15 (point); any other element
//! type is an error that says to mesh with triangles only. Unknown sections are skipped.
//! Errors name the file line, the section, what was expected and what was found.
//!
//! [`parse_msh`] makes one P2 mesh of all triangles of the file:
//! * Triangles are either all 6-node (order 2: the file's edge nodes are kept, so curved edges
//!   stay curved) or all 3-node (order 1: P2 edge nodes are added at the straight edges'
//!   midpoints, see [`MshFile::p2_triangle`]).
//! * Boundary parts are the physical groups of dimension 1, named after their physical name
//!   (or `"physical_<tag>"` without a name). A boundary edge that no physical line covers goes
//!   to the part `"unlabelled"`. Lines inside the triangulated region are ignored.
//! * Triangles are reoriented counter-clockwise; nodes are numbered vertices first, then edge
//!   nodes, each in ascending file tag ([`MshFile::tri_mesh`]); unused nodes are dropped.
//! * Gmsh's 6-node triangle is `[v0, v1, v2, m01, m12, m20]`, the same local numbering as
//!   [`crate::mesh`]; its 3-node line is `[start, end, middle]`.
//!
//! Coordinates are taken as written (z ignored; Gmsh works in whatever unit the `.geo` used:
//! scale to metres yourself if needed).

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

use crate::mesh::{BoundaryEdge, TriMesh, EDGE_CORNERS};
use crate::meshgen::MeshError;

fn err(msg: impl Into<String>) -> MeshError {
    MeshError::Gmsh(msg.into())
}

/// Gmsh element type 1: 2-node line `[start, end]`.
pub const LINE_2: u32 = 1;
/// Gmsh element type 2: 3-node triangle `[v0, v1, v2]`.
pub const TRIANGLE_3: u32 = 2;
/// Gmsh element type 8: 3-node line `[start, end, middle]`.
pub const LINE_3: u32 = 8;
/// Gmsh element type 9: 6-node triangle `[v0, v1, v2, m01, m12, m20]`.
pub const TRIANGLE_6: u32 = 9;
/// Gmsh element type 15: 1-node point.
pub const POINT: u32 = 15;

/// `(nodes per element, polynomial order)` of the element types [`MshFile`] reads.
fn element_shape(element_type: u32) -> Option<(usize, usize)> {
    match element_type {
        LINE_2 => Some((2, 1)),
        TRIANGLE_3 => Some((3, 1)),
        LINE_3 => Some((3, 2)),
        TRIANGLE_6 => Some((6, 2)),
        POINT => Some((1, 0)),
        _ => None,
    }
}

/// One geometric entity of `$Entities` (its bounding box is not kept).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MshEntity {
    /// Physical group tags of the entity, as written (Gmsh may sign them; the group is the
    /// absolute value).
    pub physical_tags: Vec<i64>,
    /// Tags of the bounding entities of dimension one less (signed: orientation); empty for
    /// points.
    pub bounding_tags: Vec<i64>,
}

/// One block of `$Elements`: elements of one type on one entity.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementBlock {
    /// Dimension of the entity the elements lie on (0 point, 1 curve, 2 surface).
    pub entity_dim: usize,
    /// Tag of that entity.
    pub entity_tag: i64,
    /// Gmsh element type ([`LINE_2`], [`TRIANGLE_3`], [`LINE_3`], [`TRIANGLE_6`], [`POINT`]).
    pub element_type: u32,
    /// Node tags of each element, in Gmsh's local order.
    pub elements: Vec<Vec<u64>>,
}

impl ElementBlock {
    /// Polynomial order of the block's elements (0 for points, 1 or 2).
    pub fn order(&self) -> usize {
        element_shape(self.element_type).map_or(0, |s| s.1)
    }
    /// Whether the block holds triangles (3- or 6-node).
    pub fn is_triangles(&self) -> bool {
        matches!(self.element_type, TRIANGLE_3 | TRIANGLE_6)
    }
    /// Whether the block holds lines (2- or 3-node).
    pub fn is_lines(&self) -> bool {
        matches!(self.element_type, LINE_2 | LINE_3)
    }
}

/// The content of an ASCII Gmsh 4.1 file at the level of the format: what one parser reads
/// and one writer writes. Build a P2 mesh from it with [`MshFile::p2_triangle`] and
/// [`MshFile::tri_mesh`] (or [`parse_msh`] for the whole file as one mesh).
#[derive(Clone, Debug, Default)]
pub struct MshFile {
    /// `(dimension, physical tag)` → physical name (quotes stripped).
    pub physical_names: BTreeMap<(usize, i64), String>,
    /// `(dimension, entity tag)` → entity.
    pub entities: BTreeMap<(usize, i64), MshEntity>,
    /// Node tag → `(x, y)` in the file's unit (z dropped).
    pub nodes: HashMap<u64, [f64; 2]>,
    /// The element blocks in file order.
    pub element_blocks: Vec<ElementBlock>,
    /// Edge (smaller, larger corner tag) → tag of the midpoint node added by
    /// [`MshFile::p2_triangle`].
    midpoints: HashMap<EdgeKey, u64>,
    /// Next tag to try for an added midpoint node (0: not yet set).
    next_free_tag: u64,
}

/// An edge by its two corner node tags, smaller first.
pub type EdgeKey = (u64, u64);

/// The [`EdgeKey`] of the edge between node tags `a` and `b`.
pub fn edge_key(a: u64, b: u64) -> EdgeKey {
    (a.min(b), a.max(b))
}

/// Whitespace-separated words of a section body, with the file line of each.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::slice::Iter<'a, &'a str>>,
    words: std::str::SplitWhitespace<'a>,
    first_line: usize,
    line: usize,
    section: &'a str,
}

impl<'a> Tokens<'a> {
    /// `body` are the lines after the header, the first of which is file line `first_line`.
    fn new(body: &'a [&'a str], first_line: usize, section: &'a str) -> Self {
        Tokens {
            lines: body.iter().enumerate(),
            words: "".split_whitespace(),
            first_line,
            line: first_line,
            section,
        }
    }
    fn next_word(&mut self) -> Option<&'a str> {
        loop {
            if let Some(w) = self.words.next() {
                return Some(w);
            }
            let (i, l) = self.lines.next()?;
            self.line = self.first_line + i;
            self.words = l.split_whitespace();
        }
    }
    fn error(&self, what: &str, found: Option<&str>) -> MeshError {
        match found {
            Some(t) => err(format!(
                "line {}, in ${}: expected {what}, found '{t}'",
                self.line, self.section
            )),
            None => err(format!(
                "file ends inside ${} while reading {what}: the section is cut short",
                self.section
            )),
        }
    }
    /// The next word as a `T` (`kind` says what a `T` is in the error, `what` its meaning).
    fn parse<T: std::str::FromStr>(&mut self, kind: &str, what: &str) -> Result<T, MeshError> {
        let t = self.next_word();
        t.and_then(|s| s.parse().ok())
            .ok_or_else(|| self.error(&format!("{kind} ({what})"), t))
    }
    fn int(&mut self, what: &str) -> Result<i64, MeshError> {
        self.parse("an integer", what)
    }
    fn count(&mut self, what: &str) -> Result<usize, MeshError> {
        self.parse("a non-negative integer", what)
    }
    fn tag(&mut self, what: &str) -> Result<u64, MeshError> {
        self.parse("a positive node tag", what)
    }
    fn num(&mut self, what: &str) -> Result<f64, MeshError> {
        let v: f64 = self.parse("a number", what)?;
        if !v.is_finite() {
            return Err(err(format!(
                "line {}, in ${}: non-finite {what} '{v}'; every coordinate must be a finite number",
                self.line, self.section
            )));
        }
        Ok(v)
    }
    /// The header line of `$Nodes` / `$Elements` (`item` = "node" / "element"): number of
    /// blocks, number of items, minimum and maximum tag; returns the number of blocks.
    fn section_header(&mut self, item: &str) -> Result<usize, MeshError> {
        let n_blocks = self.count(&format!("number of {item} blocks"))?;
        for what in [
            "number of {item}s",
            "minimum {item} tag",
            "maximum {item} tag",
        ] {
            self.count(&what.replace("{item}", item))?;
        }
        Ok(n_blocks)
    }
    /// Error if words are left after what the section's header announced.
    fn finish(&mut self, announced: &str) -> Result<(), MeshError> {
        match self.next_word() {
            None => Ok(()),
            Some(t) => Err(err(format!(
                "line {}, in ${}: '{t}' after the {announced}; each block lists as many \
                 entries as its header says, and each element as many node tags as its type \
                 has (2: 3-node triangle, 9: 6-node triangle, 1: 2-node line, 8: 3-node line; \
                 Mesh.ElementOrder sets which)",
                self.line, self.section
            ))),
        }
    }
}

impl MshFile {
    /// Reads and parses the file at `path`; errors are prefixed by the path.
    pub fn read(path: &Path) -> Result<Self, MeshError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            err(format!(
                "cannot read '{}': {e}; give a readable ASCII Gmsh 4.1 .msh file",
                path.display()
            ))
        })?;
        Self::parse(&text).map_err(|e| match e {
            MeshError::Gmsh(m) => err(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parses the text of an ASCII `.msh` 4.1 file (see the module docs for what is read).
    pub fn parse(text: &str) -> Result<Self, MeshError> {
        let mut file = MshFile::default();
        let mut seen_format = false;
        let lines: Vec<&str> = text.lines().collect();
        let mut i = 0;
        while i < lines.len() {
            let header = lines[i].trim();
            if !header.starts_with('$') {
                i += 1;
                continue;
            }
            let name = &header[1..];
            let end_tag = format!("$End{name}");
            let end = (i + 1..lines.len())
                .find(|&j| lines[j].trim() == end_tag)
                .ok_or_else(|| {
                    err(format!(
                        "line {}: section {header} has no {end_tag}: the file is cut short or \
                         not a Gmsh .msh file",
                        i + 1
                    ))
                })?;
            let body = &lines[i + 1..end];
            let mut t = Tokens::new(body, i + 2, name);
            match name {
                "MeshFormat" => {
                    let version = t.next_word().unwrap_or("");
                    let file_type = t.next_word().unwrap_or("");
                    if !version.starts_with("4.1") {
                        return Err(err(format!(
                            "format version {version}: only 4.1 is supported; export with \
                             `gmsh -format msh41` (Mesh.MshFileVersion = 4.1)"
                        )));
                    }
                    if file_type != "0" {
                        return Err(err(
                            "binary .msh: only ASCII is supported; save it with Mesh.Binary = 0",
                        ));
                    }
                    seen_format = true;
                }
                "PhysicalNames" => file.parse_physical_names(body, i + 2)?,
                "Entities" => file.parse_entities(&mut t)?,
                "Nodes" => file.parse_nodes(&mut t)?,
                "Elements" => file.parse_elements(&mut t)?,
                _ => {}
            }
            i = end + 1;
        }
        if !seen_format {
            return Err(err("no $MeshFormat section: not a Gmsh .msh file"));
        }
        Ok(file)
    }

    /// `$PhysicalNames` is line based: names are quoted and may hold spaces.
    fn parse_physical_names(&mut self, body: &[&str], first_line: usize) -> Result<(), MeshError> {
        let mut ls = body
            .iter()
            .enumerate()
            .map(|(k, l)| (first_line + k, l.trim()))
            .filter(|(_, l)| !l.is_empty());
        let (n_line, first) = ls.next().unwrap_or((first_line, ""));
        let n: usize = first.parse().map_err(|_| {
            err(format!(
                "line {n_line}, in $PhysicalNames: expected the number of names, found '{first}'"
            ))
        })?;
        for k in 0..n {
            let (line, l) = ls.next().ok_or_else(|| {
                err(format!(
                    "in $PhysicalNames: {k} names but the first line announces {n}"
                ))
            })?;
            let mut parts = l.splitn(3, char::is_whitespace);
            let dim = parts.next().and_then(|s| s.parse::<usize>().ok());
            let tag = parts.next().and_then(|s| s.parse::<i64>().ok());
            let (Some(dim), Some(tag)) = (dim, tag) else {
                return Err(err(format!(
                    "line {line}, in $PhysicalNames: expected 'dimension tag \"name\"', found '{l}'"
                )));
            };
            let name = parts.next().unwrap_or("").trim().trim_matches('"');
            self.physical_names.insert((dim, tag), name.to_string());
        }
        Ok(())
    }

    fn parse_entities(&mut self, t: &mut Tokens) -> Result<(), MeshError> {
        let names = [
            "number of points",
            "number of curves",
            "number of surfaces",
            "number of volumes",
        ];
        let mut counts = [0usize; 4];
        for (c, what) in counts.iter_mut().zip(names) {
            *c = t.count(what)?;
        }
        for (dim, &count) in counts.iter().enumerate() {
            for _ in 0..count {
                let tag = t.int("entity tag")?;
                for _ in 0..if dim == 0 { 3 } else { 6 } {
                    t.num("entity coordinate")?;
                }
                let np = t.count("number of physical tags")?;
                let physical_tags = (0..np)
                    .map(|_| t.int("physical tag"))
                    .collect::<Result<Vec<_>, _>>()?;
                let mut bounding_tags = Vec::new();
                if dim > 0 {
                    for _ in 0..t.count("number of bounding entities")? {
                        bounding_tags.push(t.int("bounding entity tag")?);
                    }
                }
                self.entities.insert(
                    (dim, tag),
                    MshEntity {
                        physical_tags,
                        bounding_tags,
                    },
                );
            }
        }
        t.finish("entities the header announced")
    }

    fn parse_nodes(&mut self, t: &mut Tokens) -> Result<(), MeshError> {
        let n_blocks = t.section_header("node")?;
        for _ in 0..n_blocks {
            let dim = t.count("entity dimension")?;
            t.int("entity tag")?;
            let parametric = t.int("parametric flag")? != 0;
            let nb = t.count("number of nodes in the block")?;
            let tags = (0..nb)
                .map(|_| t.tag("node tag"))
                .collect::<Result<Vec<_>, _>>()?;
            for tag in tags {
                let (x, y) = (t.num("x coordinate")?, t.num("y coordinate")?);
                t.num("z coordinate")?;
                if parametric {
                    for _ in 0..dim {
                        t.num("parametric coordinate")?;
                    }
                }
                self.nodes.insert(tag, [x, y]);
            }
        }
        t.finish(&format!("{n_blocks} node blocks the header announced"))
    }

    fn parse_elements(&mut self, t: &mut Tokens) -> Result<(), MeshError> {
        let n_blocks = t.section_header("element")?;
        for _ in 0..n_blocks {
            let entity_dim = t.count("entity dimension")?;
            let entity_tag = t.int("entity tag")?;
            let type_line = t.line;
            let element_type = t.count("element type")?;
            let shape = u32::try_from(element_type)
                .ok()
                .and_then(|ty| element_shape(ty).map(|s| (ty, s.0)));
            let Some((element_type, nn)) = shape else {
                return Err(err(format!(
                    "line {type_line}, in $Elements: element type {element_type} is not \
                     supported: only 3- or 6-node triangles (2, 9), 2- or 3-node lines (1, 8) \
                     and points (15); mesh with triangles only (no Recombine) with \
                     Mesh.SecondOrderIncomplete = 0"
                )));
            };
            let nb = t.count("number of elements in the block")?;
            let mut elements = Vec::with_capacity(nb);
            for _ in 0..nb {
                t.count("element tag")?;
                elements.push(
                    (0..nn)
                        .map(|_| t.tag("element node tag"))
                        .collect::<Result<Vec<_>, _>>()?,
                );
            }
            self.element_blocks.push(ElementBlock {
                entity_dim,
                entity_tag,
                element_type,
                elements,
            });
        }
        t.finish(&format!("{n_blocks} element blocks the header announced"))
    }

    /// Names of the physical groups of entity `(dim, entity_tag)`, in the entity's order;
    /// `"physical_<tag>"` for a group without a name. Empty if the entity is in none.
    pub fn group_names(&self, dim: usize, entity_tag: i64) -> Vec<String> {
        self.entities
            .get(&(dim, entity_tag))
            .map(|e| {
                e.physical_tags
                    .iter()
                    .map(|t| {
                        self.physical_names
                            .get(&(dim, t.abs()))
                            .cloned()
                            .unwrap_or_else(|| format!("physical_{}", t.abs()))
                    })
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Adds the entity `(dim, entity_tag)`, bounded by `bounding_tags`, as the one member of
    /// the physical group `(dim, physical_tag)` named `name`.
    pub fn add_named_entity(
        &mut self,
        dim: usize,
        entity_tag: i64,
        physical_tag: i64,
        name: &str,
        bounding_tags: Vec<i64>,
    ) {
        self.physical_names
            .insert((dim, physical_tag), name.to_string());
        self.entities.insert(
            (dim, entity_tag),
            MshEntity {
                physical_tags: vec![physical_tag],
                bounding_tags,
            },
        );
    }

    /// Coordinates of node `tag` (file unit).
    pub fn coord(&self, tag: u64) -> Result<[f64; 2], MeshError> {
        self.nodes.get(&tag).copied().ok_or_else(|| {
            err(format!(
                "an element uses node {tag}, which $Nodes does not define"
            ))
        })
    }

    /// The 6 node tags of a triangle given as 6 tags (returned as they are) or 3 corner tags:
    /// then each edge gets a node at its straight midpoint, added to [`MshFile::nodes`] with a
    /// fresh tag (above every tag in use) and shared by the triangles on that edge, across calls.
    /// Errors if a node is not in `$Nodes` or the count is not 3 or 6.
    pub fn p2_triangle(&mut self, tags: &[u64]) -> Result<[u64; 6], MeshError> {
        for &n in tags {
            self.coord(n)?;
        }
        match *tags {
            [a, b, c, d, e, f] => Ok([a, b, c, d, e, f]),
            [a, b, c] => {
                let corners = [a, b, c];
                let mut mid = [0u64; 3];
                for (k, &(i0, i1)) in EDGE_CORNERS.iter().enumerate() {
                    let key = edge_key(corners[i0], corners[i1]);
                    mid[k] = match self.midpoints.get(&key) {
                        Some(&m) => m,
                        None => {
                            let (p, q) = (self.nodes[&key.0], self.nodes[&key.1]);
                            if self.next_free_tag == 0 {
                                self.next_free_tag =
                                    self.nodes.keys().copied().max().unwrap_or(0) + 1;
                            }
                            while self.nodes.contains_key(&self.next_free_tag) {
                                self.next_free_tag += 1;
                            }
                            let m = self.next_free_tag;
                            self.nodes
                                .insert(m, [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
                            self.midpoints.insert(key, m);
                            m
                        }
                    };
                }
                Ok([a, b, c, mid[0], mid[1], mid[2]])
            }
            _ => Err(err(format!(
                "a triangle with {} nodes: give 3-node (type 2) or 6-node (type 9) triangles",
                tags.len()
            ))),
        }
    }

    /// One P2 [`TriMesh`] of `triangles` (6 node tags each, e.g. from [`MshFile::p2_triangle`]),
    /// with the node tag of every mesh node.
    ///
    /// Nodes are numbered vertices first, then edge nodes, each in ascending file tag (a file
    /// written with tags = ids + 1, vertices first, reads back node for node); triangles are
    /// turned counter-clockwise. Each boundary edge goes to part `part_of(edge key of its corner
    /// tags, position of its edge node)`, an index into `parts`. `context` (e.g.
    /// `group "fluid"`) prefixes the errors when not empty.
    pub fn tri_mesh(
        &self,
        context: &str,
        triangles: &[[u64; 6]],
        parts: Vec<String>,
        part_of: &dyn Fn(EdgeKey, [f64; 2]) -> Result<usize, MeshError>,
    ) -> Result<(TriMesh, Vec<u64>), MeshError> {
        let ctx = |m: String| {
            if context.is_empty() {
                err(m)
            } else {
                err(format!("{context}: {m}"))
            }
        };
        let mut vertex_tags: Vec<u64> = triangles.iter().flat_map(|t| t[..3].to_vec()).collect();
        vertex_tags.sort_unstable();
        vertex_tags.dedup();
        let mut edge_tags: Vec<u64> = triangles.iter().flat_map(|t| t[3..].to_vec()).collect();
        edge_tags.sort_unstable();
        edge_tags.dedup();
        let mut id: HashMap<u64, usize> =
            HashMap::with_capacity(vertex_tags.len() + edge_tags.len());
        for (i, &t) in vertex_tags.iter().enumerate() {
            id.insert(t, i);
        }
        for &t in &edge_tags {
            if id.contains_key(&t) {
                return Err(ctx(format!(
                    "node {t} is a corner of one triangle and an edge node of another: the P2 \
                     mesh is not conforming"
                )));
            }
            id.insert(t, id.len());
        }
        let tags: Vec<u64> = vertex_tags.iter().chain(&edge_tags).copied().collect();
        let nodes = tags
            .iter()
            .map(|&t| self.coord(t))
            .collect::<Result<Vec<_>, _>>()?;
        let mut elements = Vec::with_capacity(triangles.len());
        for t in triangles {
            let el: [usize; 6] = std::array::from_fn(|i| id[&t[i]]);
            let area = crate::quality::signed_area(&[nodes[el[0]], nodes[el[1]], nodes[el[2]]]);
            if area == 0.0 || !area.is_finite() {
                return Err(ctx(format!(
                    "the triangle with corner nodes {:?} is degenerate (zero area)",
                    &t[..3]
                )));
            }
            elements.push(if area > 0.0 {
                el
            } else {
                [el[0], el[2], el[1], el[5], el[4], el[3]]
            });
        }
        let mut mesh = TriMesh {
            nodes,
            n_vertices: vertex_tags.len(),
            elements,
            boundary: Vec::new(),
            parts,
        };
        let topo = crate::topology::Topology::new(&mesh).map_err(ctx)?;
        for edge in topo.boundary_edges() {
            let (e, k) = edge.first;
            let el = mesh.elements[e];
            let (i0, i1) = EDGE_CORNERS[k];
            let part = part_of(edge_key(tags[el[i0]], tags[el[i1]]), mesh.nodes[el[3 + k]])?;
            mesh.boundary.push(BoundaryEdge {
                nodes: [el[i0], el[i1], el[3 + k]],
                part,
                element: e,
                local_edge: k,
            });
        }
        mesh.validate().map_err(ctx)?;
        Ok((mesh, tags))
    }

    /// The file as ASCII Gmsh 4.1 text: `$MeshFormat`, `$PhysicalNames` (if any; `"` in a name
    /// becomes `'`), `$Entities` (every entity with the bounding box of all nodes), `$Nodes` (one
    /// block on the first surface entity, tags ascending, coordinates to 17 digits, z = 0),
    /// `$Elements` (the blocks in order, element tags 1, 2, …). [`MshFile::parse`] reads it back
    /// to the same content.
    pub fn to_msh_string(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        s += "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
        if !self.physical_names.is_empty() {
            let _ = writeln!(s, "$PhysicalNames\n{}", self.physical_names.len());
            for ((dim, tag), name) in &self.physical_names {
                let _ = writeln!(s, "{dim} {tag} \"{}\"", name.replace('"', "'"));
            }
            s += "$EndPhysicalNames\n";
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in self.nodes.values() {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let bbox = format!("{:e} {:e} 0 {:e} {:e} 0", lo[0], lo[1], hi[0], hi[1]);
        let count = |d: usize| self.entities.keys().filter(|k| k.0 == d).count();
        let _ = writeln!(
            s,
            "$Entities\n{} {} {} {}",
            count(0),
            count(1),
            count(2),
            count(3)
        );
        for (&(dim, tag), e) in &self.entities {
            if dim == 0 {
                let _ = write!(
                    s,
                    "{tag} {:e} {:e} 0 {}",
                    lo[0],
                    lo[1],
                    e.physical_tags.len()
                );
            } else {
                let _ = write!(s, "{tag} {bbox} {}", e.physical_tags.len());
            }
            for p in &e.physical_tags {
                let _ = write!(s, " {p}");
            }
            if dim > 0 {
                let _ = write!(s, " {}", e.bounding_tags.len());
                for b in &e.bounding_tags {
                    let _ = write!(s, " {b}");
                }
            }
            s.push('\n');
        }
        s += "$EndEntities\n";
        let mut tags: Vec<u64> = self.nodes.keys().copied().collect();
        tags.sort_unstable();
        let n = tags.len();
        let (min, max) = (
            tags.first().copied().unwrap_or(0),
            tags.last().copied().unwrap_or(0),
        );
        let surface = self.entities.keys().find(|k| k.0 == 2).map_or(1, |k| k.1);
        let _ = writeln!(s, "$Nodes\n1 {n} {min} {max}\n2 {surface} 0 {n}");
        for t in &tags {
            let _ = writeln!(s, "{t}");
        }
        for t in &tags {
            let p = self.nodes[t];
            let _ = writeln!(s, "{:.17e} {:.17e} 0", p[0], p[1]);
        }
        s += "$EndNodes\n";
        let total: usize = self.element_blocks.iter().map(|b| b.elements.len()).sum();
        let _ = writeln!(
            s,
            "$Elements\n{} {total} 1 {total}",
            self.element_blocks.len()
        );
        let mut tag = 1;
        for b in &self.element_blocks {
            let _ = writeln!(
                s,
                "{} {} {} {}",
                b.entity_dim,
                b.entity_tag,
                b.element_type,
                b.elements.len()
            );
            for el in &b.elements {
                let _ = write!(s, "{tag}");
                for k in el {
                    let _ = write!(s, " {k}");
                }
                s.push('\n');
                tag += 1;
            }
        }
        s += "$EndElements\n";
        s
    }
}

/// Read a `.msh` file as one P2 mesh ([`parse_msh`]); errors are prefixed by the path.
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

/// Parse the text of a `.msh` 4.1 ASCII file as one P2 mesh of all its triangles, with the
/// boundary parts of its 1-D physical groups (see the module docs).
pub fn parse_msh(text: &str) -> Result<TriMesh, MeshError> {
    let mut file = MshFile::parse(text)?;
    let orders: std::collections::BTreeSet<usize> = file
        .element_blocks
        .iter()
        .filter(|b| b.is_triangles() && !b.elements.is_empty())
        .map(ElementBlock::order)
        .collect();
    if orders.is_empty() {
        return Err(err(
            "no triangles: define a Physical Surface (Gmsh saves only elements in physical \
             groups) and mesh it with triangles",
        ));
    }
    if orders.len() > 1 {
        return Err(err(
            "the file mixes 3-node and 6-node triangles; mesh all surfaces at the same \
             Mesh.ElementOrder",
        ));
    }
    let corner_lists: Vec<Vec<u64>> = file
        .element_blocks
        .iter()
        .filter(|b| b.is_triangles())
        .flat_map(|b| b.elements.iter().cloned())
        .collect();
    let triangles = corner_lists
        .iter()
        .map(|t| file.p2_triangle(t))
        .collect::<Result<Vec<_>, _>>()?;
    // Parts: the first physical group of each line entity, in order of first use by a line
    // whose two ends are triangle corners.
    let corners: HashSet<u64> = triangles.iter().flat_map(|t| t[..3].to_vec()).collect();
    let mut parts: Vec<String> = Vec::new();
    let mut edge_part: HashMap<EdgeKey, usize> = HashMap::new();
    for b in file.element_blocks.iter().filter(|b| b.is_lines()) {
        let Some(name) = file.group_names(1, b.entity_tag).into_iter().next() else {
            continue;
        };
        for l in &b.elements {
            if !(corners.contains(&l[0]) && corners.contains(&l[1])) {
                continue;
            }
            let p = match parts.iter().position(|q| *q == name) {
                Some(p) => p,
                None => {
                    parts.push(name.clone());
                    parts.len() - 1
                }
            };
            edge_part.insert(edge_key(l[0], l[1]), p);
        }
    }
    let unlabelled = parts.len();
    parts.push("unlabelled".into());
    let (mut mesh, _) = file.tri_mesh("", &triangles, parts, &|k, _| {
        Ok(edge_part.get(&k).copied().unwrap_or(unlabelled))
    })?;
    if mesh.boundary.iter().any(|b| b.part == unlabelled) {
        tracing::warn!("gmsh: boundary edges without a physical line went to part 'unlabelled'");
    } else {
        mesh.parts.pop();
    }
    tracing::info!(
        nodes = mesh.n_nodes(),
        elements = mesh.n_elements(),
        order = orders.first().copied().unwrap_or(2),
        parts = ?mesh.parts,
        "read gmsh mesh"
    );
    Ok(mesh)
}

/// Write `mesh` as an ASCII Gmsh 4.1 file: one curve entity and physical line per
/// boundary part (named after the part), one surface entity and physical surface
/// named `"domain"`, 6-node triangles and 3-node lines (node tags = mesh ids + 1).
/// Reading it back with [`parse_msh`] gives the same mesh node for node (tags ascending,
/// vertices first), with its parts in order (a part without edges is not written back).
pub fn write_msh(mesh: &TriMesh) -> String {
    let np = mesh.parts.len() as i64;
    let mut file = MshFile::default();
    for (i, name) in (1..).zip(&mesh.parts) {
        file.add_named_entity(1, i, i, name, vec![]);
    }
    file.add_named_entity(2, 1, np + 1, "domain", (1..=np).collect());
    file.nodes = (1..).zip(mesh.nodes.iter().copied()).collect();
    for (part, entity) in (0..mesh.parts.len()).zip(1..) {
        file.element_blocks.push(ElementBlock {
            entity_dim: 1,
            entity_tag: entity,
            element_type: LINE_3,
            elements: mesh
                .part_edges(part)
                .map(|b| b.nodes.iter().map(|&k| k as u64 + 1).collect())
                .collect(),
        });
    }
    file.element_blocks.push(ElementBlock {
        entity_dim: 2,
        entity_tag: 1,
        element_type: TRIANGLE_6,
        elements: mesh
            .elements
            .iter()
            .map(|el| el.iter().map(|&k| k as u64 + 1).collect())
            .collect(),
    });
    file.to_msh_string()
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

    /// The fluid mesh of a 100 x 50 µm channel around a 12 x 2 µm capsule at 1 rad.
    fn capsule_channel_fluid() -> TriMesh {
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
        mesh_channel_with_particle(
            &ch,
            Some(&p),
            &MeshSizing::from_resolution(3.0, 1e-6),
            false,
        )
        .unwrap()
        .fluid
    }

    /// Round trip of a generated channel-with-capsule mesh: same counts, parts,
    /// per-part edge counts, P2 area and node coordinate set.
    #[test]
    fn write_then_read_round_trip() {
        let m = capsule_channel_fluid();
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

    /// [`SQUARE`] at order 1: 3-node triangles and 2-node lines.
    fn square_order_one() -> String {
        SQUARE
            .replace("1 1 8 1\n1 1 2 5", "1 1 1 1\n1 1 2")
            .replace(
                "1 2 8 3\n2 2 3 6\n3 3 4 7\n4 4 1 8",
                "1 2 1 3\n2 2 3\n3 3 4\n4 4 1",
            )
            .replace(
                "2 1 9 2\n5 1 2 3 5 6 9\n6 1 4 3 8 7 9",
                "2 1 2 2\n5 1 2 3\n6 1 4 3",
            )
    }

    /// Order 1: the P2 edge nodes are the straight midpoints (the diagonal's shared by both
    /// triangles), with the same parts and the same mesh as the order-2 file up to numbering.
    #[test]
    fn reads_order_one_with_straight_midpoints() {
        let text = square_order_one();
        assert!(
            !text.contains("2 1 9 2") && text.contains("2 1 2 2"),
            "{text}"
        );
        let m = parse_msh(&text).unwrap();
        assert_eq!((m.n_elements(), m.n_vertices, m.n_nodes()), (2, 4, 9));
        for (e, el) in m.elements.iter().enumerate() {
            assert!(m.corner_signed_area(e) > 0.0);
            for (k, &(i0, i1)) in EDGE_CORNERS.iter().enumerate() {
                let (a, b) = (m.nodes[el[i0]], m.nodes[el[i1]]);
                assert_eq!(
                    m.nodes[el[3 + k]],
                    [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
                );
            }
        }
        let o2 = parse_msh(SQUARE).unwrap();
        let sorted = |mesh: &TriMesh| {
            let mut v: Vec<_> = mesh
                .nodes
                .iter()
                .map(|p| (p[0].to_bits(), p[1].to_bits()))
                .collect();
            v.sort_unstable();
            v
        };
        assert_eq!(
            sorted(&m),
            sorted(&o2),
            "the order-2 square has straight midpoints too"
        );
        assert_eq!(m.parts, o2.parts);
        let b = m.part_id("bottom").unwrap();
        let e = m.part_edges(b).next().unwrap();
        assert_eq!(
            [
                m.nodes[e.nodes[0]],
                m.nodes[e.nodes[1]],
                m.nodes[e.nodes[2]]
            ],
            [[0.0, 0.0], [1.0, 0.0], [0.5, 0.0]]
        );
        assert_eq!(
            m.part_edges(m.part_id("rest of boundary").unwrap()).count(),
            3
        );
        // One file mixing both orders is refused.
        let mixed = SQUARE
            .replace(
                "2 1 9 2\n5 1 2 3 5 6 9\n6 1 4 3 8 7 9",
                "2 1 9 1\n5 1 2 3 5 6 9\n2 1 2 1\n6 1 4 3",
            )
            .replace("$Elements\n3 6 1 6", "$Elements\n4 6 1 6");
        assert!(
            matches!(parse_msh(&mixed), Err(MeshError::Gmsh(m)) if m.contains("mixes")),
            "{:?}",
            parse_msh(&mixed)
        );
    }

    /// The raw level: names, entities with physical and bounding tags, node coordinates and
    /// blocks as written; the writer core writes it back to text that parses to the same.
    #[test]
    fn msh_file_parse_and_write_back() {
        let f = MshFile::parse(SQUARE).unwrap();
        assert_eq!(f.physical_names[&(1, 2)], "rest of boundary");
        assert_eq!(f.group_names(1, 2), vec!["rest of boundary".to_string()]);
        assert_eq!(f.group_names(1, 7), Vec::<String>::new());
        assert_eq!(f.entities[&(2, 1)].bounding_tags, vec![1, 2]);
        assert_eq!(f.nodes.len(), 9);
        assert_eq!(f.coord(6).unwrap(), [1.0, 0.5]);
        assert!(f.coord(10).is_err());
        let types: Vec<_> = f
            .element_blocks
            .iter()
            .map(|b| (b.element_type, b.elements.len()))
            .collect();
        assert_eq!(types, vec![(LINE_3, 1), (LINE_3, 3), (TRIANGLE_6, 2)]);
        assert_eq!(f.element_blocks[2].elements[1], vec![1, 4, 3, 8, 7, 9]);
        let g = MshFile::parse(&f.to_msh_string()).unwrap();
        assert_eq!(g.physical_names, f.physical_names);
        assert_eq!(g.entities, f.entities);
        assert_eq!(g.nodes, f.nodes);
        assert_eq!(g.element_blocks, f.element_blocks);
    }

    /// Errors name the file line, the section, what was expected and what was found.
    #[test]
    fn errors_name_line_section_and_token() {
        // The file line of node 2's coordinates "1 0 0".
        let line = 1 + SQUARE.lines().position(|l| l == "1 0 0").unwrap();
        let bad = SQUARE.replacen("\n1 0 0\n", "\n1 zero 0\n", 1);
        let Err(MeshError::Gmsh(m)) = MshFile::parse(&bad) else {
            panic!("accepted a bad coordinate")
        };
        assert!(
            m.contains(&format!("line {line},"))
                && m.contains("$Nodes")
                && m.contains("'zero'")
                && m.contains("y coordinate"),
            "{m}"
        );
        let quad = SQUARE.replace("2 1 9 2", "2 1 3 2");
        let Err(MeshError::Gmsh(m)) = MshFile::parse(&quad) else {
            panic!("accepted quadrangles")
        };
        assert!(
            m.contains("element type 3") && m.contains("Recombine"),
            "{m}"
        );
        let cut = SQUARE.replace("$EndNodes\n", "");
        let Err(MeshError::Gmsh(m)) = MshFile::parse(&cut) else {
            panic!("accepted a section without its end")
        };
        assert!(m.contains("$Nodes has no $EndNodes"), "{m}");
        let short = SQUARE.replace("6 1 4 3 8 7 9\n", "6 1 4 3\n");
        let Err(MeshError::Gmsh(m)) = MshFile::parse(&short) else {
            panic!("accepted a short element")
        };
        assert!(m.contains("file ends inside $Elements"), "{m}");
    }

    /// `write_msh` then `parse_msh` is node for node: the writer's tags are ids + 1 with the
    /// vertices first, and the reader numbers vertices then edge nodes by ascending tag.
    #[test]
    fn write_then_read_is_node_for_node() {
        let m = capsule_channel_fluid();
        let r = parse_msh(&write_msh(&m)).unwrap();
        assert_eq!(r.nodes, m.nodes);
        assert_eq!(r.elements, m.elements);
        assert_eq!(r.parts, m.parts);
        for (i, _) in m.parts.iter().enumerate() {
            assert_eq!(r.part_nodes(i), m.part_nodes(i));
        }
    }
}
