//! Gmsh `.msh` 4.1 files given in a scene (`[mesh] file = "…msh"`): the fluid and the particle
//! meshes of a run, read from one file instead of the generator.
//!
//! # What the file must hold
//! * ASCII `.msh` format 4.1 (`gmsh -format msh41`, `Mesh.Binary = 0`), coordinates in metres,
//!   the channel centred at the origin (inlet at x = −L/2, outlet at x = +L/2, walls at y = ±d/2).
//! * Two 2-D physical groups: [`FLUID_GROUP`] (`"fluid"`, the channel minus the particle) and
//!   [`PARTICLE_GROUP`] (`"particle"`). Triangles only, either all 3-node (order 1: the P2 edge
//!   nodes are added at the straight edges' midpoints) or all 6-node (order 2: the file's edge
//!   nodes are kept, so curved edges stay curved).
//! * 1-D physical groups `inlet`, `outlet`, `wall_bottom`, `wall_top` (or one group `walls`
//!   covering both; each edge goes to the wall on its side of the centre line) and `interface`
//!   (the particle boundary, shared by both surfaces). Every fluid boundary edge must be in one
//!   of them; the particle's boundary must be exactly `interface`.
//!
//! The particle may share the interface nodes with the fluid (one Gmsh curve loop used by both
//! surfaces) or have its own nodes at the same points (matched by position within 1e-9 of the
//! channel height). The meshes are split into a fluid [`TriMesh`](fem_kernel::mesh::TriMesh) with the generator's parts
//! [`meshgen::channel::FLUID_PARTS`] and a particle mesh with the single part `interface`, with
//! the contract's interface map: `fluid_nodes[k]` and `solid_nodes[k]` are the same point, listed
//! counter-clockwise about the particle, vertex, edge node, vertex, … The loop starts at the
//! first vertex of the first line element of the `interface` group in the file.
//!
//! Node numbering inside each mesh: vertices first, then edge nodes, each in ascending file tag.
//! [`write_channel_particle`] writes the generator's meshes so that reading them back gives the
//! generator's fluid mesh node for node (see its docs for the particle mesh).
//!
//! # Geometry: what wins
//! Channel length, height and position come from the file (bounding box of the fluid); the
//! scene's `[channel] length/height` must agree to 1e-6 relative ([`check_scene_file`] is an
//! error otherwise, since E·L sets the outlet potential). The particle's initial position is the
//! file's (its area centroid); `particle.centre` of the scene is not used for the mesh (a warning
//! says when they differ), while the particle's size keys (radius, …) still set the length
//! scale and the default mesh spacing used by remeshing. Remeshing works as for generated
//! meshes: the kernel remesher meshes the channel box around the current interface; the file
//! gives only the initial mesh.

use std::collections::HashMap;
use std::path::Path;

use fem_kernel::gmsh::{edge_key, EdgeKey, ElementBlock, MshFile, LINE_3, TRIANGLE_6};
use fem_kernel::mesh::BoundaryEdge;
use fem_kernel::meshgen::{self, ChannelParticleMesh, ChannelSpec, InterfaceMap, MeshError};

/// Name of the 2-D physical group holding the fluid triangles.
pub const FLUID_GROUP: &str = "fluid";
/// Name of the 2-D physical group holding the particle triangles.
pub const PARTICLE_GROUP: &str = "particle";

/// Meshes read from a `.msh` file, with the geometry the file implies.
#[derive(Clone, Debug)]
pub struct FileMeshes {
    /// Fluid mesh (parts `inlet, outlet, wall_bottom, wall_top, interface`), particle mesh (part
    /// `interface`) and the interface map, as the generator returns them.
    pub meshes: ChannelParticleMesh,
    /// The channel box: bounding box of the fluid mesh (m).
    pub channel: ChannelSpec,
    /// Area centroid of the particle mesh (m).
    pub particle_centroid: [f64; 2],
    /// Area of the particle mesh (straight-sided triangles, m²).
    pub particle_area: f64,
    /// Element order of the file's triangles (1 or 2).
    pub file_order: usize,
}

/// Checks that `path` is a readable Gmsh 4.1 ASCII file with a `$PhysicalNames` section.
/// The error is one line saying what is wrong and what is allowed.
pub fn check_readable(path: &Path) -> Result<(), String> {
    let text = std::fs::read(path).map_err(|e| {
        format!(
            "cannot read mesh file '{}': {e}; give a readable Gmsh 4.1 .msh file",
            path.display()
        )
    })?;
    let head = String::from_utf8_lossy(&text[..text.len().min(4096)]).to_string();
    let mut lines = head.lines().map(str::trim);
    if lines.next() != Some("$MeshFormat") {
        return Err(format!(
            "'{}' is not a Gmsh mesh (no $MeshFormat header); give a Gmsh 4.1 ASCII .msh file",
            path.display()
        ));
    }
    let fmt = lines.next().unwrap_or("");
    let mut it = fmt.split_whitespace();
    let version = it.next().unwrap_or("");
    let file_type = it.next().unwrap_or("");
    if !version.starts_with("4.1") {
        return Err(format!(
            "'{}' is Gmsh format {version}; only 4.1 is read (gmsh -format msh41)",
            path.display()
        ));
    }
    if file_type != "0" {
        return Err(format!(
            "'{}' is a binary .msh; save it as ASCII (gmsh -format msh41 -save_all 0, Binary=0)",
            path.display()
        ));
    }
    if !String::from_utf8_lossy(&text).contains("$PhysicalNames") {
        return Err(format!(
            "'{}' has no $PhysicalNames; name the physical groups fluid, particle, inlet, outlet, walls, interface",
            path.display()
        ));
    }
    Ok(())
}

/// Reads `path` ([`check_readable`], then [`parse_channel_particle`]); errors are one line
/// prefixed by the file name.
pub fn load_channel_particle(path: &Path) -> Result<FileMeshes, String> {
    check_readable(path)?;
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read mesh file '{}': {e}", path.display()))?;
    parse_channel_particle(&text).map_err(|e| format!("'{}': {e}", path.display()))
}

/// [`load_channel_particle`] plus the agreement with the scene's channel: `length` and `height`
/// (m) must match the file's box to 1e-6 relative and the box must be centred at the origin.
/// A particle centre that differs from the file's centroid by more than 1 % of the channel
/// height is only a warning (the file wins).
pub fn check_scene_file(
    path: &Path,
    length: f64,
    height: f64,
    particle_centre: [f64; 2],
) -> Result<FileMeshes, String> {
    let m = load_channel_particle(path)?;
    let c = m.channel;
    let (fl, fh) = (c.x_max - c.x_min, c.y_max - c.y_min);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
    if rel(fl, length) > 1e-6 || rel(fh, height) > 1e-6 {
        return Err(format!(
            "'{}' spans a channel of length {fl:.6e} m and height {fh:.6e} m but the scene says channel.length = {length:.6e}, channel.height = {height:.6e}: set [channel] to the file's box",
            path.display()
        ));
    }
    let off = [0.5 * (c.x_min + c.x_max), 0.5 * (c.y_min + c.y_max)];
    if off[0].abs() > 1e-6 * fl || off[1].abs() > 1e-6 * fh {
        return Err(format!(
            "'{}': the channel box is centred at ({:.3e}, {:.3e}) m; translate the mesh so that the channel centre is the origin (inlet at x = -L/2, walls at y = ±d/2)",
            path.display(),
            off[0],
            off[1]
        ));
    }
    let d = [
        m.particle_centroid[0] - particle_centre[0],
        m.particle_centroid[1] - particle_centre[1],
    ];
    if d[0].hypot(d[1]) > 0.01 * fh {
        tracing::warn!(
            file_centroid = ?m.particle_centroid,
            scene_centre = ?particle_centre,
            "mesh.file: the particle's centroid in the file differs from particle.centre; the file's position is used"
        );
    }
    Ok(m)
}

/// The kernel's message of a Gmsh error (one line, no `gmsh:` prefix).
fn msg(e: MeshError) -> String {
    match e {
        MeshError::Gmsh(m) => m,
        other => other.to_string(),
    }
}

const WALL_NAMES: [&str; 6] = [
    "inlet",
    "outlet",
    "wall_bottom",
    "wall_top",
    "interface",
    "walls",
];

/// Parses the text of a `.msh` 4.1 file holding a fluid and a particle (see the module docs).
pub fn parse_channel_particle(text: &str) -> Result<FileMeshes, String> {
    let mut raw = MshFile::parse(text).map_err(msg)?;
    // --- triangles of the two surfaces, labelled lines ---
    let mut fluid_tris: Vec<Vec<u64>> = Vec::new();
    let mut particle_tris: Vec<Vec<u64>> = Vec::new();
    let mut orders = std::collections::BTreeSet::new();
    let mut line_label: HashMap<EdgeKey, usize> = HashMap::new();
    let mut first_interface_vertex: Option<u64> = None;
    let mut present: Vec<String> = raw.physical_names.values().cloned().collect();
    present.sort();
    for b in &raw.element_blocks {
        let names = raw.group_names(b.entity_dim, b.entity_tag);
        if b.entity_dim == 2 && b.is_triangles() {
            let f = names.iter().any(|n| n == FLUID_GROUP);
            let p = names.iter().any(|n| n == PARTICLE_GROUP);
            if f && p {
                return Err(format!("surface {} is in both physical groups \"{FLUID_GROUP}\" and \"{PARTICLE_GROUP}\"; put each surface in one", b.entity_tag));
            }
            if !(f || p) {
                tracing::warn!(entity = b.entity_tag, groups = ?names, "mesh.file: triangles outside the groups fluid/particle are ignored");
                continue;
            }
            orders.insert(b.order());
            let list = if f {
                &mut fluid_tris
            } else {
                &mut particle_tris
            };
            list.extend(b.elements.iter().cloned());
        } else if b.entity_dim == 1 && b.is_lines() {
            for n in &names {
                if let Some(label) = WALL_NAMES.iter().position(|w| w == n) {
                    for e in &b.elements {
                        line_label.insert(edge_key(e[0], e[1]), label);
                        if label == 4 && first_interface_vertex.is_none() {
                            first_interface_vertex = Some(e[0]);
                        }
                    }
                }
            }
        }
    }
    for (group, list) in [(FLUID_GROUP, &fluid_tris), (PARTICLE_GROUP, &particle_tris)] {
        if list.is_empty() {
            return Err(format!(
                "no triangles in a 2-D physical group \"{group}\" (groups present: {present:?}); put the fluid surface in \"{FLUID_GROUP}\" and the particle surface in \"{PARTICLE_GROUP}\""
            ));
        }
    }
    for name in ["inlet", "outlet", "interface"] {
        let label = WALL_NAMES.iter().position(|w| *w == name).unwrap_or(0);
        if !line_label.values().any(|&l| l == label) {
            return Err(format!(
                "no line elements in a 1-D physical group \"{name}\" (groups present: {present:?}); name the boundary curves inlet, outlet, wall_bottom + wall_top (or walls) and interface"
            ));
        }
    }
    let has = |l: usize| line_label.values().any(|&x| x == l);
    if !(has(5) || (has(2) && has(3))) {
        return Err(format!(
            "no 1-D physical group \"walls\" nor both \"wall_bottom\" and \"wall_top\" (groups present: {present:?}); name the wall curves"
        ));
    }
    if orders.len() > 1 {
        return Err("the fluid and particle triangles mix orders 1 and 2; mesh both at the same Mesh.ElementOrder".into());
    }
    let file_order = orders.into_iter().next().unwrap_or(2);
    // --- P2 triangles (midpoints added for order 1, shared between the two surfaces) ---
    let mut to_p2 = |list: &[Vec<u64>]| -> Result<Vec<[u64; 6]>, String> {
        list.iter()
            .map(|t| raw.p2_triangle(t).map_err(msg))
            .collect()
    };
    let fluid_p2 = to_p2(&fluid_tris)?;
    let particle_p2 = to_p2(&particle_tris)?;
    // --- channel box ---
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for t in &fluid_p2 {
        for n in t {
            let p = raw.nodes[n];
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
    }
    let channel = ChannelSpec {
        x_min: lo[0],
        x_max: hi[0],
        y_min: lo[1],
        y_max: hi[1],
    };
    let tol = 1e-9 * (hi[1] - lo[1]).max(hi[0] - lo[0]);
    let yc = channel.centre_y();
    // --- fluid mesh ---
    let fluid_parts: Vec<String> = meshgen::channel::FLUID_PARTS
        .iter()
        .map(|s| s.to_string())
        .collect();
    let side_ok = |label: usize, p: [f64; 2]| match label {
        0 => (p[0] - lo[0]).abs() <= tol,
        1 => (p[0] - hi[0]).abs() <= tol,
        2 => (p[1] - lo[1]).abs() <= tol,
        3 => (p[1] - hi[1]).abs() <= tol,
        _ => true,
    };
    let fluid_part_of = |k: EdgeKey, mid: [f64; 2]| -> Result<usize, MeshError> {
        let label = *line_label.get(&k).ok_or_else(|| {
            MeshError::Gmsh(format!("the fluid boundary edge at ({:.4e}, {:.4e}) m is in no 1-D physical group; put every fluid boundary curve in inlet, outlet, wall_bottom, wall_top (or walls) or interface", mid[0], mid[1]))
        })?;
        let part = if label == 5 {
            if mid[1] < yc {
                2
            } else {
                3
            }
        } else {
            label
        };
        if !side_ok(part, mid) {
            return Err(MeshError::Gmsh(format!("the \"{}\" edge at ({:.4e}, {:.4e}) m is not on the channel box's {} side [{:.4e}, {:.4e}] x [{:.4e}, {:.4e}] m; the channel must be a straight rectangle with the openings at x_min/x_max and the walls at y_min/y_max", WALL_NAMES[label], mid[0], mid[1], ["inlet (x_min)", "outlet (x_max)", "bottom (y_min)", "top (y_max)"][part], lo[0], hi[0], lo[1], hi[1])));
        }
        Ok(part)
    };
    let (fluid, fluid_tags) = raw
        .tri_mesh(
            &format!("group \"{FLUID_GROUP}\""),
            &fluid_p2,
            fluid_parts,
            &fluid_part_of,
        )
        .map_err(msg)?;
    // --- particle mesh ---
    let (solid, solid_tags) = raw
        .tri_mesh(
            &format!("group \"{PARTICLE_GROUP}\""),
            &particle_p2,
            vec!["interface".into()],
            &|_, _| Ok(0),
        )
        .map_err(msg)?;
    for p in &solid.nodes {
        if !(p[0] > lo[0] + tol && p[0] < hi[0] - tol && p[1] > lo[1] + tol && p[1] < hi[1] - tol) {
            return Err(format!("the particle touches the channel wall or an opening at ({:.4e}, {:.4e}) m; the particle must lie strictly inside the channel with fluid all around it", p[0], p[1]));
        }
    }
    // --- interface loop (fluid side): the fluid is on the left of its boundary edges, so the
    // edges run clockwise about the particle; reverse them.
    let iface: Vec<&BoundaryEdge> = fluid.part_edges(4).collect();
    let mut next_of: HashMap<usize, usize> = HashMap::new(); // CCW: end → (start, mid) edge
    for (i, e) in iface.iter().enumerate() {
        if next_of.insert(e.nodes[1], i).is_some() {
            return Err("the fluid's \"interface\" edges do not form one simple closed loop (a vertex starts two edges); the interface must be the particle's whole boundary".into());
        }
    }
    let start_vertex = first_interface_vertex
        .and_then(|t| fluid_tags.iter().position(|&x| x == t))
        .filter(|v| next_of.contains_key(v))
        .unwrap_or(iface[0].nodes[1]);
    let mut fluid_loop = Vec::with_capacity(2 * iface.len());
    let mut v = start_vertex;
    for _ in 0..iface.len() {
        let e = iface[*next_of.get(&v).ok_or("the fluid's \"interface\" edges do not close into a loop; the interface must be the particle's whole boundary")?];
        fluid_loop.push(v);
        fluid_loop.push(e.nodes[2]);
        v = e.nodes[0];
    }
    if v != start_vertex {
        return Err("the fluid's \"interface\" edges form more than one loop; one particle (one closed interface curve) is supported".into());
    }
    let shoelace: f64 = (0..fluid_loop.len())
        .step_by(2)
        .map(|i| {
            let a = fluid.nodes[fluid_loop[i]];
            let b = fluid.nodes[fluid_loop[(i + 2) % fluid_loop.len()]];
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    if shoelace <= 0.0 {
        return Err("the \"interface\" loop does not enclose the particle (it runs clockwise seen from the fluid); \"interface\" must be the particle's boundary inside the channel".into());
    }
    // --- twins on the particle: same tag, or the particle boundary node at the same point ---
    let sb = solid.part_nodes(0);
    if sb.len() != fluid_loop.len() {
        return Err(format!("the particle's boundary has {} nodes but the fluid's \"interface\" has {}: the two surfaces must meet exactly along \"interface\", with the same nodes", sb.len(), fluid_loop.len()));
    }
    let solid_id: HashMap<u64, usize> = sb.iter().map(|&n| (solid_tags[n], n)).collect();
    let mut solid_loop = Vec::with_capacity(fluid_loop.len());
    for &f in &fluid_loop {
        let p = fluid.nodes[f];
        let s = match solid_id.get(&fluid_tags[f]) {
            Some(&s) => s,
            None => {
                let (s, d) = sb
                    .iter()
                    .map(|&s| {
                        let q = solid.nodes[s];
                        (s, (q[0] - p[0]).hypot(q[1] - p[1]))
                    })
                    .fold(
                        (usize::MAX, f64::INFINITY),
                        |a, b| if b.1 < a.1 { b } else { a },
                    );
                if d > tol {
                    return Err(format!("the interface node at ({:.6e}, {:.6e}) m has no particle node there (nearest {d:.3e} m away): the interface nodes of fluid and particle do not coincide; mesh both surfaces on one shared interface curve", p[0], p[1]));
                }
                s
            }
        };
        solid_loop.push(s);
    }
    let mut seen = solid_loop.clone();
    seen.sort_unstable();
    seen.dedup();
    if seen.len() != solid_loop.len() {
        return Err("two interface nodes of the fluid match the same particle node: the interface nodes do not coincide one to one".into());
    }
    // --- particle centroid (straight-sided) ---
    let (mut area, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for e in 0..solid.n_elements() {
        let c = solid.corner_coords(e);
        let a = fem_kernel::quality::signed_area(&c);
        area += a;
        cx += a * (c[0][0] + c[1][0] + c[2][0]) / 3.0;
        cy += a * (c[0][1] + c[1][1] + c[2][1]) / 3.0;
    }
    tracing::info!(
        fluid_nodes = fluid.n_nodes(),
        fluid_elements = fluid.n_elements(),
        particle_nodes = solid.n_nodes(),
        particle_elements = solid.n_elements(),
        interface_nodes = fluid_loop.len(),
        file_order,
        "read fluid and particle meshes from a .msh file"
    );
    Ok(FileMeshes {
        meshes: ChannelParticleMesh {
            fluid,
            solid: Some(solid),
            interface: InterfaceMap {
                fluid_nodes: fluid_loop,
                solid_nodes: solid_loop,
            },
        },
        channel,
        particle_centroid: [cx / area, cy / area],
        particle_area: area,
        file_order,
    })
}

/// Writes a generated channel-with-particle mesh as one ASCII Gmsh 4.1 file: surfaces
/// `fluid` and `particle` (6-node triangles), 1-D groups `inlet`, `outlet`, `wall_bottom`,
/// `wall_top`, `interface` (3-node lines; the interface lines in the map's CCW order starting at
/// `fluid_nodes[0]`). The two surfaces share the interface nodes.
///
/// Node tags: fluid node `i` is tag `i + 1`; a particle node gets its fluid twin's tag on the
/// interface, else the first free tag in particle node order. Reading the file back with
/// [`parse_channel_particle`] gives the same fluid mesh node for node, the same interface map
/// start and orientation, and the particle mesh with its interface vertices numbered first.
pub fn write_channel_particle(m: &ChannelParticleMesh) -> Result<String, String> {
    write_channel_particle_with(m, true)
}

/// As [`write_channel_particle`]; with `share_interface_nodes = false` the particle gets its own
/// nodes on the interface (at its own coordinates), as a file whose two surfaces were meshed
/// separately would have them: the reader then pairs the twins by position.
pub fn write_channel_particle_with(
    m: &ChannelParticleMesh,
    share_interface_nodes: bool,
) -> Result<String, String> {
    let solid = m
        .solid
        .as_ref()
        .ok_or("write_channel_particle: the mesh has no particle")?;
    let f = &m.fluid;
    let im = &m.interface;
    if im.fluid_nodes.len() != im.solid_nodes.len() || !im.fluid_nodes.len().is_multiple_of(2) {
        return Err("write_channel_particle: the interface map is not a P2 loop".into());
    }
    let nf = f.n_nodes();
    let mut solid_tag = vec![0u64; solid.n_nodes()];
    if share_interface_nodes {
        for (&fi, &si) in im.fluid_nodes.iter().zip(&im.solid_nodes) {
            solid_tag[si] = fi as u64 + 1;
        }
    }
    for (next, t) in (nf as u64 + 1..).zip(solid_tag.iter_mut().filter(|t| **t == 0)) {
        *t = next;
    }
    let wall_parts = ["inlet", "outlet", "wall_bottom", "wall_top"];
    let mut file = MshFile::default();
    // 1-D groups 1..=5 (walls, interface) on curves 1..=5; surfaces 1 (fluid, group 6, bounded
    // by all curves) and 2 (particle, group 7, bounded by the interface).
    for (tag, name) in (1..).zip(wall_parts.iter().chain(&["interface"])) {
        file.add_named_entity(1, tag, tag, name, vec![]);
    }
    file.add_named_entity(2, 1, 6, FLUID_GROUP, vec![1, 2, 3, 4, 5]);
    file.add_named_entity(2, 2, 7, PARTICLE_GROUP, vec![5]);
    file.nodes = (1..).zip(f.nodes.iter().copied()).collect();
    for (si, &t) in solid_tag.iter().enumerate() {
        if t as usize > nf {
            file.nodes.insert(t, solid.nodes[si]);
        }
    }
    let block = |entity_dim, entity_tag, element_type, elements| ElementBlock {
        entity_dim,
        entity_tag,
        element_type,
        elements,
    };
    for (i, name) in (1..).zip(wall_parts) {
        let part = f
            .part_id(name)
            .ok_or_else(|| format!("write_channel_particle: fluid mesh has no part {name}"))?;
        let lines = f
            .part_edges(part)
            .map(|b| b.nodes.iter().map(|&n| n as u64 + 1).collect())
            .collect();
        file.element_blocks.push(block(1, i, LINE_3, lines));
    }
    let fl = &im.fluid_nodes;
    let n = fl.len();
    let iface_lines = (0..n / 2)
        .map(|k| {
            vec![
                fl[2 * k] as u64 + 1,
                fl[(2 * k + 2) % n] as u64 + 1,
                fl[2 * k + 1] as u64 + 1,
            ]
        })
        .collect();
    file.element_blocks.push(block(1, 5, LINE_3, iface_lines));
    let fluid_triangles = f
        .elements
        .iter()
        .map(|el| el.iter().map(|&k| k as u64 + 1).collect())
        .collect();
    file.element_blocks
        .push(block(2, 1, TRIANGLE_6, fluid_triangles));
    let particle_triangles = solid
        .elements
        .iter()
        .map(|el| el.iter().map(|&k| solid_tag[k]).collect())
        .collect();
    file.element_blocks
        .push(block(2, 2, TRIANGLE_6, particle_triangles));
    Ok(file.to_msh_string())
}
