//! Mesh generation: channel ± particle, interface twins, symmetry, remeshing.
//!
//! Geometry of the seed study (Electrokinetic deformable particle, section 4):
//! channel 100 × 50 µm centred at the origin, capsule L_p = 12 µm, a = 1 µm,
//! centre (−20 µm, 0), θ = 60° or 90°. Schäfer–Turek 2D-1 channel
//! [0, 2.2] × [0, 0.41] with a circle r = 0.05 at (0.2, 0.2) for general ranges.

use std::collections::{HashMap, HashSet};

use fem_kernel::element::P2Element;
use fem_kernel::mesh::TriMesh;
use fem_kernel::meshgen::*;
use fem_kernel::quality::mesh_quality;

const UM: f64 = 1e-6;

fn seed_channel() -> ChannelSpec {
    ChannelSpec::centred(100.0 * UM, 50.0 * UM)
}

fn seed_capsule(angle_deg: f64) -> ParticleSpec {
    ParticleSpec {
        shape: ParticleShape::Capsule {
            length: 12.0 * UM,
            radius: 1.0 * UM,
        },
        centre: [-20.0 * UM, 0.0],
        angle: angle_deg.to_radians(),
    }
}

/// Area by integrating 1 with the isoparametric P2 map (curved edges count).
fn p2_area(mesh: &TriMesh) -> f64 {
    let mut el = P2Element::new(4);
    let mut a = 0.0;
    for e in 0..mesh.n_elements() {
        assert!(
            el.reinit(&mesh.element_coords(e)) > 0.0,
            "element {e} inverted"
        );
        a += el.jxw.iter().sum::<f64>();
    }
    a
}

/// The common invariants of any generated channel mesh.
fn check_pair(ch: &ChannelSpec, p: &ParticleSpec, m: &ChannelParticleMesh, min_angle: f64) {
    let solid = m.solid.as_ref().expect("solid mesh");
    m.fluid.validate().unwrap();
    solid.validate().unwrap();
    for name in FLUID_PARTS {
        assert!(m.fluid.part_id(name).is_some(), "fluid part {name} missing");
    }
    assert_eq!(solid.parts, vec!["interface".to_string()]);
    // Twins: same count, bit-identical coordinates, and exactly the interface parts' nodes.
    let im = &m.interface;
    assert_eq!(im.fluid_nodes.len(), im.solid_nodes.len());
    assert!(im.len() >= 6 && im.len() % 2 == 0);
    for (&f, &s) in im.fluid_nodes.iter().zip(&im.solid_nodes) {
        assert_eq!(m.fluid.nodes[f], solid.nodes[s], "twin {f}/{s} differs");
    }
    let fset: HashSet<usize> = im.fluid_nodes.iter().copied().collect();
    let sset: HashSet<usize> = im.solid_nodes.iter().copied().collect();
    assert_eq!(fset.len(), im.len(), "fluid interface nodes repeat");
    let fpart: HashSet<usize> = m
        .fluid
        .part_nodes(m.fluid.part_id("interface").unwrap())
        .into_iter()
        .collect();
    let spart: HashSet<usize> = solid.part_nodes(0).into_iter().collect();
    assert_eq!(fset, fpart, "interface map ≠ fluid interface part");
    assert_eq!(sset, spart, "interface map ≠ solid boundary");
    // Alternation: even entries are vertices, odd entries edge nodes.
    for (k, &f) in im.fluid_nodes.iter().enumerate() {
        assert_eq!(
            f < m.fluid.n_vertices,
            k % 2 == 0,
            "entry {k} vertex/edge-node order"
        );
    }
    // Counter-clockwise about the centre: every step turns by a positive angle, one turn total.
    let c = p.centre;
    let ang = |q: [f64; 2]| (q[1] - c[1]).atan2(q[0] - c[0]);
    let n = im.len();
    let mut turn = 0.0;
    for k in 0..n {
        let a0 = ang(m.fluid.nodes[im.fluid_nodes[k]]);
        let a1 = ang(m.fluid.nodes[im.fluid_nodes[(k + 1) % n]]);
        let mut d = a1 - a0;
        if d < -std::f64::consts::PI {
            d += 2.0 * std::f64::consts::PI;
        }
        if d > std::f64::consts::PI {
            d -= 2.0 * std::f64::consts::PI;
        }
        assert!(d > 0.0, "interface not CCW at entry {k}");
        turn += d;
    }
    assert!((turn - 2.0 * std::f64::consts::PI).abs() < 1e-9);
    // Every fluid interface edge node sits between its two neighbours in the map.
    let fl_edges: HashMap<usize, [usize; 2]> = m
        .fluid
        .part_edges(m.fluid.part_id("interface").unwrap())
        .map(|b| (b.nodes[2], [b.nodes[0], b.nodes[1]]))
        .collect();
    for k in (1..n).step_by(2) {
        let ends = fl_edges[&im.fluid_nodes[k]];
        let (a, b) = (im.fluid_nodes[k - 1], im.fluid_nodes[(k + 1) % n]);
        assert!(
            ends == [a, b] || ends == [b, a],
            "edge node {k} not between its neighbours"
        );
        // Fluid edges are oriented domain-on-left: clockwise about the particle.
        assert_eq!(
            ends,
            [b, a],
            "fluid interface edge {k} not clockwise about the particle"
        );
    }
    // Geometry: all interface nodes on the exact boundary.
    for &f in &im.fluid_nodes {
        let d = p.boundary_distance(m.fluid.nodes[f]);
        assert!(
            d < 1e-12 * p.length_scale(),
            "interface node off the curve by {d}"
        );
    }
    // Quality.
    for (name, mesh) in [("fluid", &m.fluid), ("solid", solid)] {
        let q = mesh_quality(mesh);
        assert_eq!(q.n_inverted, 0, "{name}: inverted elements");
        assert!(
            q.min_relative_det_j > 0.5,
            "{name}: min rel det J {}",
            q.min_relative_det_j
        );
        assert!(
            q.min_angle_deg >= min_angle,
            "{name}: min angle {} < {min_angle}",
            q.min_angle_deg
        );
    }
    // Boundary normals of the straight parts point out of the channel.
    for (name, nrm) in [
        ("inlet", [-1.0, 0.0]),
        ("outlet", [1.0, 0.0]),
        ("wall_bottom", [0.0, -1.0]),
        ("wall_top", [0.0, 1.0]),
    ] {
        let pid = m.fluid.part_id(name).unwrap();
        let mut len = 0.0;
        for b in m.fluid.part_edges(pid) {
            let (a, q) = (m.fluid.nodes[b.nodes[0]], m.fluid.nodes[b.nodes[1]]);
            let (dx, dy) = (q[0] - a[0], q[1] - a[1]);
            let l = (dx * dx + dy * dy).sqrt();
            assert!((dy / l - nrm[0]).abs() < 1e-12 && (-dx / l - nrm[1]).abs() < 1e-12);
            len += l;
        }
        let expect = if name.starts_with("wall") {
            ch.x_max - ch.x_min
        } else {
            ch.y_max - ch.y_min
        };
        assert!((len - expect).abs() < 1e-12 * expect, "{name} length {len}");
    }
}

#[test]
fn seed_capsule_60deg_twins_quality_area() {
    let ch = seed_channel();
    let p = seed_capsule(60.0);
    let m = mesh_channel_with_particle(&ch, Some(&p), &MeshSizing::from_resolution(4.0, UM), false)
        .unwrap();
    // Measured: 30.0° (spade's 30° target is reached everywhere).
    check_pair(&ch, &p, &m, 29.0);
}

/// Fluid + particle area = channel area. The fluid hole and the particle share
/// the same curved (P2) edges, so the sum is exact up to round-off (1e-8
/// relative is the brief's bound; we see ~1e-15). The particle area alone
/// converges to the exact capsule area at the isoparametric rate (the P2 arc
/// error per edge is O(h⁵), so the total is O(h⁴)); a straight-sided boundary
/// would only give O(h²).
#[test]
fn area_balance_and_isoparametric_particle_area() {
    let ch = seed_channel();
    let p = seed_capsule(60.0);
    let mut errs = Vec::new();
    for res in [4.0, 8.0, 16.0] {
        let m =
            mesh_channel_with_particle(&ch, Some(&p), &MeshSizing::from_resolution(res, UM), false)
                .unwrap();
        let (af, as_) = (p2_area(&m.fluid), p2_area(m.solid.as_ref().unwrap()));
        let bal = ((af + as_) - ch.area()).abs() / ch.area();
        assert!(bal < 1e-8, "res {res}: area balance {bal:e}");
        errs.push((as_ - p.area()).abs() / p.area());
        if res == 16.0 {
            check_pair(&ch, &p, &m, 29.0);
        }
    }
    eprintln!("particle area relative errors: {errs:?}");
    assert!(errs[0] < 1e-4);
    for w in errs.windows(2) {
        let rate = (w[0] / w[1]).log2();
        assert!(
            rate > 3.5,
            "particle area converges at rate {rate} (< 3.5): not isoparametric?"
        );
    }
}

#[test]
fn cap_edge_nodes_lie_on_the_exact_circle() {
    let ch = seed_channel();
    let p = seed_capsule(90.0);
    let m = mesh_channel_with_particle(&ch, Some(&p), &MeshSizing::from_resolution(4.0, UM), false)
        .unwrap();
    check_pair(&ch, &p, &m, 29.0);
    // Cap centres of the 90° capsule: (−20, ±5) µm.
    let (cx, half, a) = (-20.0 * UM, 5.0 * UM, UM);
    let im = &m.interface;
    let n = im.len();
    let mut n_cap = 0;
    for k in (1..n).step_by(2) {
        let x = m.fluid.nodes[im.fluid_nodes[k]];
        let (x0, x1) = (
            m.fluid.nodes[im.fluid_nodes[k - 1]],
            m.fluid.nodes[im.fluid_nodes[(k + 1) % n]],
        );
        let cap = if x0[1] >= half && x1[1] >= half {
            half
        } else if x0[1] <= -half && x1[1] <= -half {
            -half
        } else {
            continue;
        };
        n_cap += 1;
        let r = ((x[0] - cx).powi(2) + (x[1] - cap).powi(2)).sqrt();
        assert!((r - a).abs() < 1e-15 * 4.0, "cap edge node at radius {r}");
        // ... and not at the chord midpoint: the boundary really is curved.
        let mid = [0.5 * (x0[0] + x1[0]), 0.5 * (x0[1] + x1[1])];
        let rm = ((mid[0] - cx).powi(2) + (mid[1] - cap).powi(2)).sqrt();
        assert!(a - rm > 1e-4 * a, "edge node at the chord midpoint");
    }
    assert!(n_cap > 20, "only {n_cap} cap edges");
}

#[test]
fn symmetric_capsule_mesh_is_exactly_mirror_symmetric() {
    let ch = seed_channel();
    let p = seed_capsule(90.0);
    let m = mesh_channel_with_particle(&ch, Some(&p), &MeshSizing::from_resolution(4.0, UM), true)
        .unwrap();
    // Measured: 29.7° (res 4), 29.5° (8), 28.3° (16): the seam's fixed vertices cost ~2°.
    check_pair(&ch, &p, &m, 26.0);
    for mesh in [&m.fluid, m.solid.as_ref().unwrap()] {
        let key = |q: [f64; 2]| (q[0].to_bits(), q[1].to_bits());
        let index: HashMap<(u64, u64), usize> = mesh
            .nodes
            .iter()
            .enumerate()
            .map(|(i, &q)| (key(q), i))
            .collect();
        assert_eq!(index.len(), mesh.n_nodes(), "duplicate nodes");
        let image: Vec<usize> = mesh
            .nodes
            .iter()
            .map(|q| {
                let y = if q[1] == 0.0 { 0.0 } else { -q[1] };
                *index
                    .get(&key([q[0], y]))
                    .expect("node without mirror image")
            })
            .collect();
        // Elements map to elements.
        let tri = |c: [usize; 3]| {
            let mut c = c;
            c.sort_unstable();
            c
        };
        let elems: HashSet<[usize; 3]> = mesh
            .elements
            .iter()
            .map(|e| tri([e[0], e[1], e[2]]))
            .collect();
        for e in &mesh.elements {
            assert!(elems.contains(&tri([image[e[0]], image[e[1]], image[e[2]]])));
        }
    }
    // wall_bottom is the mirror of wall_top.
    let len = |name: &str| m.fluid.part_edges(m.fluid.part_id(name).unwrap()).count();
    assert_eq!(len("wall_bottom"), len("wall_top"));
    assert!(m.fluid.part_id("symmetry").is_none());
    // The interface map is symmetric: entry k and entry n − k are mirror images.
    let n = m.interface.len();
    for k in 0..n {
        let a = m.fluid.nodes[m.interface.fluid_nodes[k]];
        let b = m.fluid.nodes[m.interface.fluid_nodes[(n - k) % n]];
        assert_eq!(a[0], b[0]);
        assert_eq!(a[1], -b[1]);
    }
}

#[test]
fn symmetric_option_rejects_asymmetric_geometry() {
    let ch = seed_channel();
    let s = MeshSizing::from_resolution(4.0, UM);
    let r = mesh_channel_with_particle(&ch, Some(&seed_capsule(60.0)), &s, true);
    assert!(matches!(r, Err(MeshError::NotSymmetric(_))), "{r:?}");
    let mut off = seed_capsule(90.0);
    off.centre[1] = 1.0 * UM;
    let r = mesh_channel_with_particle(&ch, Some(&off), &s, true);
    assert!(matches!(r, Err(MeshError::NotSymmetric(_))), "{r:?}");
}

#[test]
fn bad_inputs_are_errors_with_messages() {
    let ch = seed_channel();
    let s = MeshSizing::from_resolution(4.0, UM);
    let mut outside = seed_capsule(0.0);
    outside.centre = [45.0 * UM, 0.0];
    let r = mesh_channel_with_particle(&ch, Some(&outside), &s, false);
    match r {
        Err(MeshError::InvalidInput(msg)) => assert!(msg.contains("inside the channel"), "{msg}"),
        other => panic!("expected InvalidInput, got {other:?}"),
    }
    let bad = MeshSizing {
        h_interface: -1.0,
        ..s
    };
    assert!(mesh_channel_with_particle(&ch, None, &bad, false).is_err());
    let flipped = ChannelSpec {
        x_min: 1.0,
        x_max: 0.0,
        ..ch
    };
    assert!(mesh_channel_with_particle(&flipped, None, &s, false).is_err());
    let thin = ParticleSpec {
        shape: ParticleShape::Capsule {
            length: 1.0 * UM,
            radius: 1.0 * UM,
        },
        ..seed_capsule(0.0)
    };
    assert!(mesh_channel_with_particle(&ch, Some(&thin), &s, false).is_err());
}

#[test]
fn channel_without_particle_plain_and_symmetric() {
    let ch = ChannelSpec {
        x_min: 0.0,
        x_max: 4.0,
        y_min: -0.5,
        y_max: 0.5,
    };
    let s = MeshSizing {
        h_interface: 0.1,
        h_far: 0.1,
        growth: 0.2,
    };
    for sym in [false, true] {
        let m = mesh_channel_with_particle(&ch, None, &s, sym).unwrap();
        assert!(m.solid.is_none() && m.interface.is_empty());
        assert_eq!(
            m.fluid.parts,
            vec!["inlet", "outlet", "wall_bottom", "wall_top"]
        );
        let a = p2_area(&m.fluid);
        assert!((a - ch.area()).abs() < 1e-12 * ch.area());
        let q = mesh_quality(&m.fluid);
        assert_eq!(q.n_inverted, 0);
        assert!(q.min_angle_deg > 28.0, "min angle {}", q.min_angle_deg);
        // Uniform size h = 0.1: about area/(√3/4 h²) triangles (slack 1.3 allows larger).
        let ideal = ch.area() / (0.25 * 3f64.sqrt() * 0.01);
        let ne = m.fluid.n_elements() as f64;
        assert!(
            ne > 0.4 * ideal && ne < 2.0 * ideal,
            "{ne} elements vs {ideal}"
        );
    }
}

/// Schäfer–Turek 2D-1 geometry: a general channel range with a circle.
#[test]
fn schafer_turek_channel_with_circle() {
    let ch = ChannelSpec {
        x_min: 0.0,
        x_max: 2.2,
        y_min: 0.0,
        y_max: 0.41,
    };
    let p = ParticleSpec {
        shape: ParticleShape::Circle { radius: 0.05 },
        centre: [0.2, 0.2],
        angle: 0.0,
    };
    let s = MeshSizing {
        h_interface: 0.05 * 2.0 * std::f64::consts::PI / 64.0,
        h_far: 0.03,
        growth: 0.2,
    };
    let m = mesh_channel_with_particle(&ch, Some(&p), &s, false).unwrap();
    check_pair(&ch, &p, &m, 29.0);
    assert_eq!(m.interface.len(), 128, "64 edges on the circle");
    let (af, as_) = (p2_area(&m.fluid), p2_area(m.solid.as_ref().unwrap()));
    assert!(((af + as_) - ch.area()).abs() < 1e-12 * ch.area());
    // P2 circle of 64 edges: relative area error ~ (2π/64)⁴/… ≪ 1e-6.
    assert!((as_ - p.area()).abs() / p.area() < 1e-6);
    // Centre at (0.2, 0.2) is not on the centre line 0.205: symmetric is refused.
    assert!(matches!(
        mesh_channel_with_particle(&ch, Some(&p), &s, true),
        Err(MeshError::NotSymmetric(_))
    ));
}

#[test]
fn ellipse_and_symmetric_ellipse() {
    let ch = seed_channel();
    let p = ParticleSpec {
        shape: ParticleShape::Ellipse {
            semi_axes: [4.0 * UM, 1.5 * UM],
        },
        centre: [-10.0 * UM, 0.0],
        angle: std::f64::consts::FRAC_PI_2,
    };
    let s = MeshSizing::from_resolution(6.0, p.length_scale());
    for sym in [false, true] {
        let m = mesh_channel_with_particle(&ch, Some(&p), &s, sym).unwrap();
        check_pair(&ch, &p, &m, 26.0);
        let as_ = p2_area(m.solid.as_ref().unwrap());
        assert!(
            (as_ - p.area()).abs() / p.area() < 1e-5,
            "ellipse area {as_}"
        );
        let af = p2_area(&m.fluid);
        assert!(((af + as_) - ch.area()).abs() < 1e-12 * ch.area());
    }
    // A tilted ellipse meshes too.
    let tilted = ParticleSpec { angle: 0.3, ..p };
    let m = mesh_channel_with_particle(&ch, Some(&tilted), &s, false).unwrap();
    check_pair(&ch, &tilted, &m, 29.0);
}

/// Remeshing keeps the caller's interface nodes bit-exactly, as vertices and edge
/// nodes of the interface edges, and returns their ids in the given order.
#[test]
fn remesh_around_deformed_interface_keeps_nodes() {
    let ch = seed_channel();
    let p = seed_capsule(90.0);
    let s = MeshSizing::from_resolution(4.0, UM);
    let m = mesh_channel_with_particle(&ch, Some(&p), &s, false).unwrap();
    let solid = m.solid.as_ref().unwrap();
    // A smooth "C" bend plus a translation and a small rotation of the interface.
    let loop_pts: Vec<[f64; 2]> = m
        .interface
        .solid_nodes
        .iter()
        .map(|&k| {
            let q = solid.nodes[k];
            let (x, y) = (q[0] + 20.0 * UM, q[1]);
            let bend = 0.8 * UM * (1.0 - (y / (6.0 * UM)).powi(2));
            let (c, s) = (0.1f64.cos(), 0.1f64.sin());
            let (x, y) = (x + bend, y);
            [c * x - s * y + 3.0 * UM, s * x + c * y + 0.5 * UM]
        })
        .collect();
    let (fluid, ids) = mesh_fluid_around_interface(&ch, &loop_pts, &s).unwrap();
    fluid.validate().unwrap();
    assert_eq!(ids.len(), loop_pts.len());
    for (k, &i) in ids.iter().enumerate() {
        assert_eq!(fluid.nodes[i], loop_pts[k], "node {k} moved");
        assert_eq!(i < fluid.n_vertices, k % 2 == 0);
    }
    let iface = fluid.part_id("interface").unwrap();
    let edges: HashMap<usize, [usize; 2]> = fluid
        .part_edges(iface)
        .map(|b| (b.nodes[2], [b.nodes[0], b.nodes[1]]))
        .collect();
    let n = ids.len();
    assert_eq!(edges.len(), n / 2);
    for k in (1..n).step_by(2) {
        assert_eq!(edges[&ids[k]], [ids[(k + 1) % n], ids[k - 1]]);
    }
    let q = mesh_quality(&fluid);
    assert_eq!(q.n_inverted, 0);
    assert!(q.min_angle_deg > 29.0, "min angle {}", q.min_angle_deg);
    // Channel area = fluid + area enclosed by the P2 loop (exact for the quadratic edges).
    let mut enclosed = 0.0;
    for k in (0..n).step_by(2) {
        let (a, mid, b) = (loop_pts[k], loop_pts[k + 1], loop_pts[(k + 2) % n]);
        // ∮ x dy over the quadratic edge via Simpson (exact for the cubic integrand? use 3-pt Gauss-Lobatto on the quadratic: x dy is cubic → Simpson exact).
        let xq = |t: f64| {
            let n0 = (1.0 - t) * (1.0 - 2.0 * t);
            let n1 = t * (2.0 * t - 1.0);
            let nm = 4.0 * t * (1.0 - t);
            let d0 = 4.0 * t - 3.0;
            let d1 = 4.0 * t - 1.0;
            let dm = 4.0 - 8.0 * t;
            let x = n0 * a[0] + n1 * b[0] + nm * mid[0];
            let dy = d0 * a[1] + d1 * b[1] + dm * mid[1];
            x * dy
        };
        enclosed += (xq(0.0) + 4.0 * xq(0.5) + xq(1.0)) / 6.0;
    }
    let af = p2_area(&fluid);
    assert!(((af + enclosed) - ch.area()).abs() < 1e-10 * ch.area());
    // Clockwise input is refused.
    let mut cw = loop_pts.clone();
    cw.reverse();
    cw.rotate_left(1);
    assert!(mesh_fluid_around_interface(&ch, &cw, &s).is_err());
}

/// Mesh generation time for the seed geometry (not asserted; run with
/// `cargo test --release -p fem-kernel --test meshgen -- --ignored --nocapture`).
#[test]
#[ignore]
fn meshgen_timing_table() {
    println!("{}", fem_kernel::meshgen::bench::seed_meshgen_table(5));
}

/// Symmetric remeshing: a "C"-bent 90° capsule (symmetric about y = 0) with a
/// 1e-13 m asymmetry on the lower half is remeshed into an exactly symmetric
/// fluid mesh; upper nodes are kept bit-exactly, lower ones become exact mirrors.
#[test]
fn symmetric_remesh_is_exactly_symmetric() {
    let ch = seed_channel();
    let p = seed_capsule(90.0);
    let s = MeshSizing::from_resolution(4.0, UM);
    let m = mesh_channel_with_particle(&ch, Some(&p), &s, true).unwrap();
    let solid = m.solid.as_ref().unwrap();
    let pts: Vec<[f64; 2]> = m
        .interface
        .solid_nodes
        .iter()
        .map(|&k| {
            let q = solid.nodes[k];
            let bend = 0.8 * UM * (1.0 - (q[1] / (6.0 * UM)).powi(2));
            let noise = if q[1] < 0.0 { 1e-13 } else { 0.0 };
            [q[0] + bend + 7.0 * UM + noise, q[1] - noise]
        })
        .collect();
    // Rotate the list so that it does not start on the seam.
    let mut pts = pts;
    pts.rotate_left(6);
    let (fluid, ids) = mesh_fluid_around_interface_symmetric(&ch, &pts, &s, 1e-9).unwrap();
    fluid.validate().unwrap();
    let q = mesh_quality(&fluid);
    assert_eq!(q.n_inverted, 0);
    assert!(q.min_angle_deg > 26.0, "min angle {}", q.min_angle_deg);
    let n = pts.len();
    for (k, &i) in ids.iter().enumerate() {
        let (given, got) = (pts[k], fluid.nodes[i]);
        if given[1] > 0.0 {
            assert_eq!(given, got, "upper node {k} moved");
        } else {
            assert!((given[0] - got[0]).abs() <= 2e-13 && (given[1] - got[1]).abs() <= 2e-13);
        }
        assert_eq!(i < fluid.n_vertices, k % 2 == 0);
    }
    // Interface edges connect consecutive loop entries (clockwise in the fluid).
    let iface = fluid.part_id("interface").unwrap();
    let edges: HashMap<usize, [usize; 2]> = fluid
        .part_edges(iface)
        .map(|b| (b.nodes[2], [b.nodes[0], b.nodes[1]]))
        .collect();
    assert_eq!(edges.len(), n / 2);
    for k in (1..n).step_by(2) {
        assert_eq!(edges[&ids[k]], [ids[(k + 1) % n], ids[k - 1]]);
    }
    // Exact mirror symmetry of the node set.
    let key = |q: [f64; 2]| (q[0].to_bits(), q[1].to_bits());
    let set: HashSet<(u64, u64)> = fluid.nodes.iter().map(|&q| key(q)).collect();
    for q in &fluid.nodes {
        let y = if q[1] == 0.0 { 0.0 } else { -q[1] };
        assert!(set.contains(&key([q[0], y])));
    }
    // Asymmetry above the tolerance is refused.
    let mut skew = pts.clone();
    skew[3][0] += 1e-8;
    assert!(matches!(
        mesh_fluid_around_interface_symmetric(&ch, &skew, &s, 1e-9),
        Err(MeshError::NotSymmetric(_))
    ));
}

/// The general core on an annulus (outer circle R = 2, hole r = 1, both given
/// counter-clockwise: orientation is free) with exact arcs: P2 area converges to
/// π(R² − r²) at ≥ 3.5 (isoparametric), loop nodes come back in the caller's
/// order, and crossing loops are reported.
#[test]
fn planar_core_annulus_and_crossing_loops() {
    use fem_kernel::meshgen::curve::{discretise_chain, BoundarySegment, Curve};
    let circle = |r: f64, part: usize| BoundarySegment {
        curve: Curve::Arc {
            centre: [0.0, 0.0],
            radius: r,
            start_angle: 0.0,
            end_angle: 2.0 * std::f64::consts::PI,
        },
        part,
    };
    let exact = std::f64::consts::PI * (4.0 - 1.0);
    let mut errs = Vec::new();
    for h in [0.4, 0.2, 0.1] {
        let size = UniformSize(h);
        let outer = discretise_chain(&[circle(2.0, 0)], &size).unwrap();
        let inner = discretise_chain(&[circle(1.0, 1)], &size).unwrap();
        let domain = PlanarDomain {
            parts: vec!["outer".into(), "inner".into()],
            loops: vec![
                DiscreteLoop::from_closed_chain(&outer).unwrap(),
                DiscreteLoop::from_closed_chain(&inner).unwrap(),
            ],
        };
        let pm = mesh_planar_domain(&domain, &size, &RefineOptions::default()).unwrap();
        pm.mesh.validate().unwrap();
        for (l, lp) in domain.loops.iter().enumerate() {
            let ids = &pm.loop_nodes[l];
            assert_eq!(ids.len(), 2 * lp.vertices.len());
            for i in 0..lp.vertices.len() {
                assert_eq!(pm.mesh.nodes[ids[2 * i]], lp.vertices[i]);
                assert_eq!(pm.mesh.nodes[ids[2 * i + 1]], lp.edge_nodes[i]);
            }
        }
        // The hole's edges run clockwise (domain on the left) although given CCW.
        for b in pm.mesh.part_edges(1) {
            let (a, c) = (pm.mesh.nodes[b.nodes[0]], pm.mesh.nodes[b.nodes[1]]);
            assert!(a[0] * c[1] - a[1] * c[0] < 0.0);
        }
        let q = mesh_quality(&pm.mesh);
        assert_eq!(q.n_inverted, 0);
        assert!(q.min_angle_deg > 29.0, "min angle {}", q.min_angle_deg);
        errs.push((p2_area(&pm.mesh) - exact).abs() / exact);
    }
    for w in errs.windows(2) {
        assert!((w[0] / w[1]).log2() > 3.5, "annulus area errors {errs:?}");
    }
    // Two overlapping squares: the loops cross.
    let square = |x0: f64| DiscreteLoop {
        vertices: vec![
            [x0, x0],
            [x0 + 1.0, x0],
            [x0 + 1.0, x0 + 1.0],
            [x0, x0 + 1.0],
        ],
        edge_nodes: vec![
            [x0 + 0.5, x0],
            [x0 + 1.0, x0 + 0.5],
            [x0 + 0.5, x0 + 1.0],
            [x0, x0 + 0.5],
        ],
        edge_parts: vec![0; 4],
    };
    let crossing = PlanarDomain {
        parts: vec!["b".into()],
        loops: vec![square(0.0), square(0.5)],
    };
    let r = mesh_planar_domain(&crossing, &UniformSize(0.2), &RefineOptions::default());
    assert!(matches!(r, Err(MeshError::SelfIntersecting(_))), "{r:?}");
}

/// The symmetric option for every symmetric placement: capsule at 0°, 180°, −90°,
/// a circle, and an off-origin channel (centre line y = 0.205).
#[test]
fn symmetric_option_for_all_symmetric_placements() {
    let ch = seed_channel();
    let s = MeshSizing::from_resolution(3.0, UM);
    for deg in [0.0, 180.0, -90.0] {
        let p = seed_capsule(deg);
        let m = mesh_channel_with_particle(&ch, Some(&p), &s, true).unwrap();
        check_pair(&ch, &p, &m, 26.0);
        let af = p2_area(&m.fluid);
        let as_ = p2_area(m.solid.as_ref().unwrap());
        assert!(((af + as_) - ch.area()).abs() < 1e-12 * ch.area(), "{deg}°");
    }
    let st = ChannelSpec {
        x_min: 0.0,
        x_max: 2.2,
        y_min: 0.0,
        y_max: 0.41,
    };
    let c = ParticleSpec {
        shape: ParticleShape::Circle { radius: 0.05 },
        centre: [0.2, 0.205],
        angle: 0.7,
    };
    let sc = MeshSizing {
        h_interface: 0.005,
        h_far: 0.03,
        growth: 0.2,
    };
    let m = mesh_channel_with_particle(&st, Some(&c), &sc, true).unwrap();
    check_pair(&st, &c, &m, 26.0);
    // Mirror about y = 0.205: x is kept bit-exactly, 2·0.205 − y is rounded (≤ 1e-16).
    let mut by_x: HashMap<u64, Vec<f64>> = HashMap::new();
    for q in &m.fluid.nodes {
        by_x.entry(q[0].to_bits()).or_default().push(q[1]);
    }
    for q in &m.fluid.nodes {
        let ys = &by_x[&q[0].to_bits()];
        assert!(
            ys.iter().any(|y| (y - (0.41 - q[1])).abs() < 1e-15),
            "no mirror of {q:?}"
        );
    }
}
