//! Scenes on a Gmsh mesh file (`[mesh] file = "…msh"`): the generator's own default-scene
//! meshes written to a `.msh` and read back give the same coupled run; order-1 files, particle
//! nodes of their own, and the bad-file classes (exit code 2 with one line naming the field).

use cases::run::capsule::ParticleStepper;
use cases::run::runner::CoupledStepper;
use cases::run::stepper::FsiStepper;
use cases::scene::{Scene, DEFAULT_SCENE_TOML};
use cases::system::config::sizing;
use cases::system::gmsh::{
    load_channel_particle, parse_channel_particle, write_channel_particle,
    write_channel_particle_with,
};
use fem_kernel::meshgen::{self, ChannelParticleMesh, ChannelSpec, ParticleShape, ParticleSpec};
use std::path::PathBuf;

fn shipped(name: &str) -> Scene {
    cases::scene::library::by_name(name)
        .unwrap_or_else(|| panic!("shipped scene {name}"))
        .parse()
        .unwrap_or_else(|e| panic!("{e}"))
}

fn default_scene() -> Scene {
    Scene::from_toml_str(DEFAULT_SCENE_TOML).expect("default scene parses")
}

/// The generator's meshes of `scene` (the same call as `cases::system::build`).
fn generated(scene: &Scene) -> ChannelParticleMesh {
    let p = &scene.particle;
    let spec = ParticleSpec {
        shape: ParticleShape::Capsule {
            length: p.length.unwrap(),
            radius: p.radius.unwrap(),
        },
        centre: p.centre,
        angle: p.angle_deg.to_radians(),
    };
    assert!(matches!(p.shape, cases::scene::ParticleShape::Capsule));
    let ch = ChannelSpec::centred(scene.channel.length, scene.channel.height);
    meshgen::mesh_channel_with_particle(&ch, Some(&spec), &sizing(scene), scene.mesh.symmetric)
        .expect("default meshes")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ekfsi-mesh-file-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rel_diff(a: &[[f64; 2]], b: &[[f64; 2]], scale: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) / scale)
        .fold(0.0, f64::max)
}

/// Read-back of the written generator meshes: the fluid mesh node for node and edge for edge
/// (tags = generator ids + 1, vertices first in both), the same interface map, the particle mesh
/// with the same points and elements up to numbering.
#[test]
fn written_generator_meshes_read_back_identically() {
    let scene = default_scene();
    let g = generated(&scene);
    let text = write_channel_particle(&g).unwrap();
    let r = parse_channel_particle(&text).unwrap();
    assert_eq!(r.file_order, 2);
    let (gf, rf) = (&g.fluid, &r.meshes.fluid);
    assert_eq!(rf.nodes, gf.nodes, "fluid nodes differ");
    assert_eq!(rf.n_vertices, gf.n_vertices);
    assert_eq!(rf.elements, gf.elements);
    for name in meshgen::channel::FLUID_PARTS {
        let (a, b) = (gf.part_id(name).unwrap(), rf.part_id(name).unwrap());
        assert_eq!(gf.part_nodes(a), rf.part_nodes(b), "part {name}");
    }
    assert_eq!(r.meshes.interface.fluid_nodes, g.interface.fluid_nodes);
    let (gs, rs) = (g.solid.as_ref().unwrap(), r.meshes.solid.as_ref().unwrap());
    assert_eq!(
        (rs.n_nodes(), rs.n_vertices, rs.n_elements()),
        (gs.n_nodes(), gs.n_vertices, gs.n_elements())
    );
    for (&a, &b) in g
        .interface
        .solid_nodes
        .iter()
        .zip(&r.meshes.interface.solid_nodes)
    {
        assert_eq!(gs.nodes[a], rs.nodes[b]);
    }
    // Channel box and particle position from the file: the generator's 100 x 50 µm channel and
    // the capsule centred at (-20, 0) µm (symmetric capsule: centroid = centre, to the
    // straight-sided area's round-off).
    assert_eq!(r.channel, ChannelSpec::centred(100e-6, 50e-6));
    assert!(
        (r.particle_centroid[0] + 20e-6).abs() < 1e-12,
        "{:?}",
        r.particle_centroid
    );
    assert!(r.particle_centroid[1].abs() < 1e-12);
    // Capsule area 2a(L - 2a) + π a² = 20 + π µm² less the straight-chord deficit (small).
    let exact = 2.0 * 1e-6 * 10e-6 + std::f64::consts::PI * 1e-12;
    assert!(
        (r.particle_area - exact).abs() < 2e-3 * exact,
        "area {}",
        r.particle_area
    );
}

/// Order-1 file (the same triangles without edge nodes) and a file whose particle has its own
/// interface nodes: both read; areas add up to the channel's and the twins coincide.
#[test]
fn order_one_and_unshared_interface_nodes() {
    let scene = default_scene();
    let g = generated(&scene);
    let text = write_channel_particle(&g).unwrap();
    // Drop the edge nodes: 6-node triangles (9) -> 3-node (2), 3-node lines (8) -> 2-node (1).
    let (head, rest) = text.split_once("$Elements\n").unwrap();
    let (body, tail) = rest.split_once("$EndElements").unwrap();
    let mut lines = body.lines();
    let mut out = format!("{head}$Elements\n{}\n", lines.next().unwrap());
    while let Some(block) = lines.next() {
        let f: Vec<&str> = block.split_whitespace().collect();
        let (etype, keep) = if f[2] == "9" { (2, 4) } else { (1, 3) };
        out += &format!("{} {} {etype} {}\n", f[0], f[1], f[3]);
        for _ in 0..f[3].parse::<usize>().unwrap() {
            let e: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
            out += &e[..keep].join(" ");
            out.push('\n');
        }
    }
    out += &format!("$EndElements{tail}");
    let r = parse_channel_particle(&out).unwrap();
    assert_eq!(r.file_order, 1);
    let m = &r.meshes;
    let area = |mesh: &fem_kernel::mesh::TriMesh| -> f64 {
        (0..mesh.n_elements())
            .map(|e| fem_kernel::quality::signed_area(&mesh.corner_coords(e)))
            .sum()
    };
    let s = m.solid.as_ref().unwrap();
    let total = area(&m.fluid) + area(s);
    assert!(
        (total - 5e-9).abs() < 1e-12 * 5e-9,
        "fluid + particle area {total}"
    );
    for (&a, &b) in m.interface.fluid_nodes.iter().zip(&m.interface.solid_nodes) {
        assert_eq!(m.fluid.nodes[a], s.nodes[b]);
    }
    // Straight edges: every edge node is its edge's midpoint.
    for el in &s.elements {
        let mid = |i: usize, j: usize| {
            [
                0.5 * (s.nodes[el[i]][0] + s.nodes[el[j]][0]),
                0.5 * (s.nodes[el[i]][1] + s.nodes[el[j]][1]),
            ]
        };
        assert_eq!(s.nodes[el[3]], mid(0, 1));
    }
    // Unshared interface nodes, paired by position: the same map as shared ones.
    let u = parse_channel_particle(&write_channel_particle_with(&g, false).unwrap()).unwrap();
    assert_eq!(u.meshes.interface.fluid_nodes, g.interface.fluid_nodes);
    let us = u.meshes.solid.as_ref().unwrap();
    for (&a, &b) in g
        .interface
        .fluid_nodes
        .iter()
        .zip(&u.meshes.interface.solid_nodes)
    {
        assert_eq!(g.fluid.nodes[a], us.nodes[b]);
    }
}

/// 1 ms (5 windows of 0.2 ms) of the default scene from the generator and from the written
/// file. The fluid mesh, the interface map and the particle's points and elements are the same;
/// only the particle's node numbering differs (interface vertices first in the file mesh), which
/// changes the order of the solid's sparse assembly and factorisation, i.e. round-off only. The
/// boundary and mean velocity agree to 1e-10 relative (measured: see the report in the docs of
/// `cases::system::gmsh`), far below the coupling tolerance.
#[test]
fn default_scene_from_file_matches_generator() {
    let scene = default_scene();
    let g = generated(&scene);
    let dir = temp_dir("default");
    let path = dir.join("default.msh");
    std::fs::write(&path, write_channel_particle(&g).unwrap()).unwrap();
    let mut from_file = scene.clone();
    from_file.mesh.file = Some(path);
    let mut a = FsiStepper::new(&scene).unwrap();
    let mut b = FsiStepper::new(&from_file).unwrap();
    let dt = scene.time.step;
    let scale = scene.particle.radius.unwrap();
    let mut t = 0.0;
    let mut worst_pos: f64 = 0.0;
    let mut worst_vel: f64 = 0.0;
    while t < 1e-3 - 1e-12 {
        let ra = a
            .step_window(t, dt)
            .unwrap_or_else(|e| panic!("generator: {}", e.reason));
        let rb = b
            .step_window(t, dt)
            .unwrap_or_else(|e| panic!("file: {}", e.reason));
        assert_eq!(
            ra.iterations, rb.iterations,
            "coupling iterations at t = {t}"
        );
        t += dt;
        let (pa, pb) = (a.particle_boundary(), b.particle_boundary());
        worst_pos = worst_pos.max(rel_diff(&pa, &pb, scale));
        let (va, vb) = (a.mean_velocity(), b.mean_velocity());
        let vs = va[0].hypot(va[1]);
        assert!(vs > 0.0 && vs.is_finite());
        worst_vel = worst_vel.max((va[0] - vb[0]).hypot(va[1] - vb[1]) / vs);
    }
    eprintln!("file vs generator after 1 ms: boundary {worst_pos:.3e} (of a), mean velocity {worst_vel:.3e} (relative)");
    assert!(worst_pos < 1e-10, "boundary differs by {worst_pos:e} a");
    assert!(worst_vel < 1e-10, "mean velocity differs by {worst_vel:e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Each bad-file class is an error of the scene's prepare step (`system/prepare.rs`, after the
/// validation of its values) naming `mesh.file` and what to fix.
#[test]
fn bad_files_are_input_errors() {
    let scene = default_scene();
    let g = generated(&scene);
    let good = write_channel_particle(&g).unwrap();
    let dir = temp_dir("bad");
    // Moves the topmost particle interface vertex (fluid and particle twins) onto the top wall.
    let touching = {
        let mut m = g.clone();
        let s = m.solid.as_mut().unwrap();
        let k = (0..m.interface.len())
            .step_by(2)
            .max_by(|&i, &j| {
                s.nodes[m.interface.solid_nodes[i]][1]
                    .total_cmp(&s.nodes[m.interface.solid_nodes[j]][1])
            })
            .unwrap();
        s.nodes[m.interface.solid_nodes[k]][1] = 25e-6;
        m.fluid.nodes[m.interface.fluid_nodes[k]][1] = 25e-6;
        write_channel_particle(&m).unwrap()
    };
    let apart = {
        let mut m = g.clone();
        let s = m.solid.as_mut().unwrap();
        s.nodes[m.interface.solid_nodes[7]][0] += 1e-8;
        write_channel_particle_with(&m, false).unwrap()
    };
    let no_triangles = {
        let mut m = g.clone();
        m.fluid.elements.clear();
        m.fluid.boundary.clear();
        write_channel_particle(&m).unwrap()
    };
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "missing group",
            good.replace("\"inlet\"", "\"entrance\""),
            vec!["\"inlet\""],
        ),
        (
            "missing particle",
            good.replace("\"particle\"", "\"capsule\""),
            vec!["\"particle\"", "no triangles"],
        ),
        ("interface nodes apart", apart, vec!["do not coincide"]),
        (
            "particle on the wall",
            touching,
            vec!["touches the channel wall"],
        ),
        (
            "no triangles",
            no_triangles,
            vec!["no triangles", "\"fluid\""],
        ),
        (
            "wrong version",
            good.replacen("4.1 0 8", "2.2 0 8", 1),
            vec!["4.1"],
        ),
    ];
    for (what, text, needles) in cases {
        let path = dir.join(format!("{}.msh", what.replace(' ', "_")));
        std::fs::write(&path, text).unwrap();
        let e = load_channel_particle(&path)
            .err()
            .unwrap_or_else(|| panic!("{what}: accepted"));
        for n in &needles {
            assert!(e.contains(n), "{what}: '{e}' lacks '{n}'");
        }
        assert!(!e.contains('\n'), "{what}: not one line: {e}");
        let mut sc = scene.clone();
        sc.mesh.file = Some(path);
        let errs = cases::system::prepare::issues(&sc);
        assert!(
            errs.iter().any(|i| i.field == "mesh.file"),
            "{what}: {errs:?}"
        );
    }
    // The scene's channel must agree with the file's box.
    let path = dir.join("good.msh");
    std::fs::write(&path, &good).unwrap();
    let mut sc = scene.clone();
    sc.mesh.file = Some(path.clone());
    let issues = cases::system::prepare::issues(&sc);
    assert!(issues.is_empty(), "{issues:?}");
    sc.channel.length = 120e-6;
    let errs = cases::system::prepare::issues(&sc);
    assert!(
        errs.iter()
            .any(|i| i.field == "mesh.file" && i.message.contains("channel.length")),
        "{errs:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped example `cases/scenes/default_from_msh.toml` (the default scene on
/// `default_from_msh.msh`) validates and its file reads. The file is written by
/// [`regenerate_shipped_example_mesh`] (ignored: run it after a generator change).
#[test]
fn shipped_example_scene_reads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = cases::system::prepare::load(&dir.join("default_from_msh.toml"))
        .expect("example scene loads");
    let issues = cases::system::prepare::issues(&scene);
    assert!(issues.is_empty(), "{issues:?}");
    let m = load_channel_particle(&dir.join("default_from_msh.msh")).unwrap();
    assert_eq!(m.file_order, 2);
    assert_eq!(m.channel, ChannelSpec::centred(100e-6, 50e-6));
    assert!((m.particle_centroid[0] + 20e-6).abs() < 1e-12);
}

/// Writes `cases/scenes/default_from_msh.msh` from the generator's default-scene meshes.
#[test]
#[ignore]
fn regenerate_shipped_example_mesh() {
    let scene = default_scene();
    let text = write_channel_particle(&generated(&scene)).unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default_from_msh.msh");
    std::fs::write(&path, text).unwrap();
}

/// Remeshing on a file mesh: the θ0 = 60° capsule of seed fig. 10b at 30 kV/m turns by ~60°
/// in 20 ms (coarse: particle spacing 0.4 µm, far 8 µm, dt = 0.25 ms), which needs remeshes.
/// The file only gives the initial mesh; the kernel remesher meshes the channel box around the
/// current interface as for generated meshes, so the run from the written generator meshes
/// has the same remeshes at the same windows and the same series. Measured: 3 remeshes each;
/// series agree to round-off (θ to 2e-11° of 60°, the others ≤ 4e-13 of their range); asserted to 1e-8 relative to each
/// column's range, far below the coupling tolerance 1e-4 of the displacement increment.
#[test]
fn remeshing_on_a_file_mesh_matches_generator() {
    use cases::commands::study::{quick, run_watched, with_resolution};
    let s = with_resolution(
        &quick(&shipped("fig10b_e30"), 20e-3, 1e-3),
        0.4e-6,
        8e-6,
        2.5e-4,
    );
    let dir = temp_dir("remesh");
    let path = dir.join("fig10b.msh");
    std::fs::write(&path, write_channel_particle(&generated(&s)).unwrap()).unwrap();
    let mut f = s.clone();
    f.mesh.file = Some(path);
    let a = run_watched(&s, &dir.join("generator"), &[]).unwrap();
    let b = run_watched(&f, &dir.join("file"), &[]).unwrap();
    eprintln!(
        "remeshes: generator {}, file {}; theta {:.4} / {:.4} deg",
        a.watch.remeshes,
        b.watch.remeshes,
        a.last("theta_deg"),
        b.last("theta_deg")
    );
    assert!(a.watch.remeshes >= 1, "the 60° turn needs a remesh");
    assert_eq!(a.watch.remeshes, b.watch.remeshes);
    assert_eq!(a.col("t"), b.col("t"));
    for name in ["xc", "yc", "up", "vp", "theta_deg", "bend", "stretch_D"] {
        let (u, v) = (a.col(name), b.col(name));
        assert_eq!(u.len(), v.len());
        let range = u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let d = u
            .iter()
            .zip(&v)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        eprintln!("{name}: max |file - generator| = {d:.3e} (range {range:.3e})");
        assert!(
            d <= 1e-8 * range,
            "{name}: differs by {d:e} (range {range:e})"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ekfsi run` on a scene whose file has no particle group: exit code 2, nothing written, one
/// message line naming `mesh.file` and the group.
#[test]
fn cli_run_with_bad_file_exits_2() {
    let dir = temp_dir("cli");
    let mut m = generated(&default_scene());
    m.solid.as_mut().unwrap().elements.clear();
    m.solid.as_mut().unwrap().boundary.clear();
    std::fs::write(dir.join("bad.msh"), write_channel_particle(&m).unwrap()).unwrap();
    let scene = DEFAULT_SCENE_TOML.replace("# file = \"particle.msh\"", "file = \"bad.msh\"");
    assert!(
        scene.contains("file = \"bad.msh\""),
        "template layout changed"
    );
    std::fs::write(dir.join("s.toml"), scene).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ekfsi"))
        .args(["run", "s.toml", "--out", "out", "-q"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains("mesh.file"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        line.contains("\"particle\"") && line.contains("no triangles"),
        "{line}"
    );
    assert!(!dir.join("out").exists(), "a run folder was written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file written by Gmsh 4.15 itself (Python API: OCC rectangle 100 × 50 µm fragmented with
/// an ellipse of semi-axes 3 × 2 µm at (−20, 0) µm, physical groups fluid, particle, inlet,
/// outlet, walls (both walls in one group), interface; size 1 µm on the ellipse, 12 µm max,
/// `setOrder(2)`, MshFileVersion 4.1): entity blocks for points and curves, padded bounding
/// boxes, signed bounding tags. Checked: the walls split by side, P2 areas (curved edges) add up
/// to the channel's, the particle's area and centroid are the ellipse's, the interface loop is
/// CCW with twins at the same points.
#[test]
fn reads_a_gmsh_written_order_two_file() {
    let r = parse_channel_particle(include_str!("gmsh_ellipse_order2.msh")).unwrap();
    assert_eq!(r.file_order, 2);
    assert_eq!(r.channel, ChannelSpec::centred(100e-6, 50e-6));
    let m = &r.meshes;
    let f = &m.fluid;
    for (name, y) in [("wall_bottom", -25e-6), ("wall_top", 25e-6)] {
        let nodes = f.part_nodes(f.part_id(name).unwrap());
        assert!(nodes.len() > 2, "{name}");
        assert!(
            nodes.iter().all(|&n| (f.nodes[n][1] - y).abs() < 1e-15),
            "{name}"
        );
    }
    let p2_area = |mesh: &fem_kernel::mesh::TriMesh| -> f64 {
        let mut el = fem_kernel::element::P2Element::new(4);
        (0..mesh.n_elements())
            .map(|e| {
                el.reinit(&mesh.element_coords(e));
                el.jxw.iter().sum::<f64>()
            })
            .sum()
    };
    let s = m.solid.as_ref().unwrap();
    let (af, ap) = (p2_area(f), p2_area(s));
    assert!(
        (af + ap - 5e-9).abs() < 1e-12 * 5e-9,
        "fluid + particle = {}",
        af + ap
    );
    // Curved P2 edges (Gmsh's edge nodes on the ellipse) at h ≈ 1 µm: measured area error
    // 8.5e-5 relative; straight-sided triangles on the same vertices miss by 2.7e-2, so the
    // bound 3e-4 fails if the file's edge nodes were replaced by chord midpoints.
    let ellipse = std::f64::consts::PI * 6e-12;
    let straight = (r.particle_area - ellipse).abs() / ellipse;
    eprintln!(
        "particle area error: P2 {:.2e}, straight-sided {straight:.2e}",
        (ap - ellipse).abs() / ellipse
    );
    assert!(
        (ap - ellipse).abs() < 3e-4 * ellipse,
        "particle area {ap:e}"
    );
    assert!(straight > 3e-3, "straight-sided area error {straight:e}");
    assert!((r.particle_centroid[0] + 20e-6).abs() < 1e-8 && r.particle_centroid[1].abs() < 1e-8);
    let n = m.interface.len();
    assert_eq!(n % 2, 0);
    let mut twice_area = 0.0;
    for k in 0..n {
        let (a, b) = (
            f.nodes[m.interface.fluid_nodes[k]],
            f.nodes[m.interface.fluid_nodes[(k + 1) % n]],
        );
        twice_area += a[0] * b[1] - b[0] * a[1];
        assert_eq!(a, s.nodes[m.interface.solid_nodes[k]]);
    }
    assert!(twice_area > 0.0, "interface loop is not counter-clockwise");
}
