//! Mesh-mover scenarios on the seed geometry (channel 100 µm × 50 µm, capsule
//! 12 µm × 2 µm at (−20 µm, 0)).
//!
//! * zero interface displacement leaves the mesh unchanged (bit-exact) with zero
//!   mesh velocity;
//! * a rigid streamwise translation is carried by the window alone: every node
//!   moves by the same offset and the mesh velocity is uniform;
//! * a linear field is transferred exactly across a remesh (interpolation on the
//!   old mesh by point location + P2 evaluation);
//! * the capsule prescribed to rotate by 90° and translate by 40 µm in 200 steps:
//!   no inverted element after any step, min angle ≥ 15° after every remesh, the
//!   interface positions identical to the prescribed ones, and
//!   fluid area + particle area = window area (P2 areas, 1e-8 relative).

mod common;

use mesh_mover::{
    enclosed_area_centroid, p2_mesh_area, KernelRemesher, MeshMotion, MeshMotionParams,
    MeshVelocityScheme, NodalTransfer, WindowMode,
};

fn rigid(points: &[[f64; 2]], centre: [f64; 2], angle: f64, shift: [f64; 2]) -> Vec<[f64; 2]> {
    let (s, c) = angle.sin_cos();
    points
        .iter()
        .map(|p| {
            let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
            [
                centre[0] + c * dx - s * dy + shift[0],
                centre[1] + s * dx + c * dy + shift[1],
            ]
        })
        .collect()
}

#[test]
fn zero_interface_displacement_leaves_the_mesh_unchanged() {
    let (mesh, iface) = common::seed_capsule_mesh(90.0).unwrap();
    let x_iface: Vec<[f64; 2]> = iface.iter().map(|&k| mesh.nodes[k]).collect();
    let mut motion =
        MeshMotion::new(mesh.clone(), iface, MeshMotionParams::default(), None).unwrap();
    for _ in 0..3 {
        let up = motion.update(&x_iface, 1e-4).unwrap();
        assert!(up.remeshed.is_none());
        assert_eq!(up.window_offset, 0.0);
        // Bit-exact: zero right-hand side gives an exactly zero extension.
        assert_eq!(up.coords, mesh.nodes);
        assert!(up.mesh_velocity.iter().all(|w| *w == [0.0, 0.0]));
        motion.accept_step().unwrap();
    }
}

/// The window follows the centroid: a pure x-translation of the particle moves
/// every node by the same offset, so the extension carries nothing and the mesh
/// velocity is uniform (BDF2 of a linear path is exact).
#[test]
fn streamwise_translation_is_carried_by_the_window() {
    let (mesh, iface) = common::seed_capsule_mesh(60.0).unwrap();
    let x_iface: Vec<[f64; 2]> = iface.iter().map(|&k| mesh.nodes[k]).collect();
    let mut motion =
        MeshMotion::new(mesh.clone(), iface, MeshMotionParams::default(), None).unwrap();
    let (dt, u) = (1e-4, 3.5e-4); // 0.1 ms steps at 354 µm/s (the seed's U0)
    for n in 1..=4 {
        let s = u * dt * n as f64;
        let pos = rigid(&x_iface, [0.0, 0.0], 0.0, [s, 0.0]);
        let up = motion.update(&pos, dt).unwrap();
        // Centroid offset s up to round-off of the Green's-theorem integral.
        assert!(
            (up.window_offset - s).abs() < 1e-9 * 20e-6,
            "offset {} vs {s}",
            up.window_offset
        );
        let so = up.window_offset;
        for (x, x0) in up.coords.iter().zip(&mesh.nodes) {
            // Interface nodes take the prescribed positions (x0 + s), the rest x0 + s_offset.
            assert!((x[0] - x0[0] - so).abs() < 1e-12 * 50e-6 + (s - so).abs());
            assert!((x[1] - x0[1]).abs() < 1e-18 + 1e-12 * (s - so).abs() / 1e-6);
        }
        for w in &up.mesh_velocity {
            assert!(
                (w[0] - u).abs() < 1e-6 * u && w[1].abs() < 1e-6 * u,
                "{w:?}"
            );
        }
        // A rigid translation conserves every element area: the GCL defect is
        // round-off (measured ~1e-13).
        let gcl = motion.gcl_defect().unwrap();
        assert!(gcl < 1e-10, "step {n}: GCL defect {gcl:e}");
        motion.accept_step().unwrap();
    }
}

/// Transfer of a linear field f(x, y) = 3 − 2e5·x + 7e5·y from the seed mesh to a
/// mesh generated around a rotated copy of the interface: P2 isoparametric
/// interpolation reproduces linear fields, so the error is round-off.
#[test]
fn linear_field_transferred_exactly_across_a_remesh() {
    let (mesh, iface) = common::seed_capsule_mesh(90.0).unwrap();
    let x_iface: Vec<[f64; 2]> = iface.iter().map(|&k| mesh.nodes[k]).collect();
    // Move with the extension (a small rotation), then remesh the moved domain.
    let params = MeshMotionParams::default();
    let mut motion = MeshMotion::new(
        mesh.clone(),
        iface,
        params,
        Some(Box::new(KernelRemesher::new(common::seed_sizing()))),
    )
    .unwrap();
    let pos = rigid(&x_iface, [-20e-6, 0.0], 5f64.to_radians(), [0.0, 0.3e-6]);
    let old_moved = {
        // Positions of the old mesh before the remesh: rerun without remesher.
        let mut p = MeshMotionParams::default();
        p.quality.remesh = false;
        let mut m =
            MeshMotion::new(mesh.clone(), motion.interface_nodes().to_vec(), p, None).unwrap();
        m.update(&pos, 1e-4).unwrap().coords
    };
    let up = motion.update_and_remesh(&pos, 1e-4).unwrap();
    let report = up.remeshed.expect("a forced remesh");
    assert_ne!(report.mesh.elements.len(), 0);
    let f = |x: [f64; 2]| [3.0 - 2e5 * x[0] + 7e5 * x[1], -1.0 + 4e5 * x[0]];
    let field: Vec<[f64; 2]> = old_moved.iter().map(|&x| f(x)).collect();
    let moved = report.transfer.apply(&field).unwrap();
    let mut max_err: f64 = 0.0;
    for (v, x) in moved.iter().zip(&report.mesh.nodes) {
        let e = f(*x);
        max_err = max_err.max((v[0] - e[0]).abs()).max((v[1] - e[1]).abs());
    }
    // |f| ~ 10: 1e-10 absolute is round-off of the Newton inversion (tol 1e-14 rel).
    assert!(max_err < 1e-10, "max error {max_err:e}");
    assert_eq!(
        report.transfer.n_outside, 0,
        "every new node lies in the old mesh"
    );
    // The same weights applied to the old coordinates give the new coordinates
    // (coordinates are a linear field): 1e-15 m is 1e-10 of the channel size.
    let xs = report.transfer.apply(&old_moved).unwrap();
    for (a, b) in xs.iter().zip(&report.mesh.nodes) {
        assert!(
            (a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15,
            "{a:?} vs {b:?}"
        );
    }
    // Direct use on two unrelated meshes (60° and 90° capsules): nodes of the 90°
    // mesh farther than 7 µm from the centre lie in both fluid domains (the capsule
    // half-length is 6 µm); those must be reproduced exactly.
    let (mesh60, _) = common::seed_capsule_mesh(60.0).unwrap();
    let t = NodalTransfer::new(&mesh60, &mesh60.nodes, &mesh.nodes).unwrap();
    let g: Vec<f64> = mesh60.nodes.iter().map(|&x| f(x)[0]).collect();
    let gi = t.apply_scalar(&g).unwrap();
    let mut checked = 0;
    for (k, (&v, x)) in gi.iter().zip(&mesh.nodes).enumerate() {
        if (x[0] + 20e-6).hypot(x[1]) > 7e-6 {
            assert!(
                (v - f(*x)[0]).abs() < 1e-10,
                "node {k}: {v} vs {}",
                f(*x)[0]
            );
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
    assert!(
        t.n_outside > 0,
        "nodes inside the 60° capsule are outside mesh60"
    );
}

/// Issue 5's capsule scenario: rotate by 90° and translate by 40 µm in 200 steps.
#[test]
fn capsule_rotates_90_degrees_and_translates_40_um_in_200_steps() {
    let (mesh, iface) = common::seed_capsule_mesh(90.0).unwrap();
    let x_ref: Vec<[f64; 2]> = iface.iter().map(|&k| mesh.nodes[k]).collect();
    let n_iface = iface.len();
    let channel = common::seed_channel();
    let params = MeshMotionParams {
        scheme: MeshVelocityScheme::Bdf2,
        window: WindowMode::FollowParticle,
        ..Default::default()
    };
    let mut motion = MeshMotion::new(
        mesh,
        iface,
        params,
        Some(Box::new(KernelRemesher::new(common::seed_sizing()))),
    )
    .unwrap();
    let (n_steps, dt) = (200, 0.5e-3);
    let centre = [-20e-6, 0.0];
    let mut n_remesh = 0;
    let mut worst_angle_after_remesh: f64 = 90.0;
    let mut worst_angle_any: f64 = 90.0;
    let mut worst_area_err: f64 = 0.0;
    let mut pos = x_ref.clone();
    let mut history: Vec<Vec<[f64; 2]>> = vec![x_ref.clone()]; // prescribed xΓ at accepted levels
    let window_speed = 40e-6 / (n_steps as f64 * dt); // m/s, the centroid's x-velocity
    let mut worst_velocity_err: f64 = 0.0;
    let mut worst_gcl: f64 = 0.0;
    for n in 1..=n_steps {
        let f = n as f64 / n_steps as f64;
        pos = rigid(
            &x_ref,
            centre,
            -std::f64::consts::FRAC_PI_2 * f,
            [40e-6 * f, 0.0],
        );
        let up = motion.update(&pos, dt).unwrap();
        assert_eq!(up.quality.n_inverted, 0, "step {n}: inverted elements");
        worst_angle_any = worst_angle_any.min(up.quality.min_angle_deg);
        if let Some(r) = &up.remeshed {
            n_remesh += 1;
            worst_angle_after_remesh = worst_angle_after_remesh.min(r.new_quality.min_angle_deg);
            assert!(
                r.new_quality.min_angle_deg >= 15.0,
                "step {n}: new mesh min angle {}",
                r.new_quality.min_angle_deg
            );
            assert_eq!(r.interface_nodes.len(), n_iface);
            assert_eq!(r.transfer.n_outside, 0, "step {n}: transfer extrapolated");
        }
        // Interface node coordinates identical to the prescribed ones.
        let nodes = motion.interface_nodes();
        assert_eq!(nodes.len(), n_iface);
        for (k, &node) in nodes.iter().enumerate() {
            assert_eq!(up.coords[node], pos[k], "step {n}: interface node {k}");
        }
        // Mesh velocity at the interface = BDF of the prescribed positions (the
        // interface history survives every remesh exactly); BDF1 on the first
        // INTERFACE_START_STEPS steps (the solid's start rule, fem_kernel::bdf).
        let scale = window_speed + 6e-6 * std::f64::consts::FRAC_PI_2 / (n_steps as f64 * dt);
        for (k, &node) in nodes.iter().enumerate() {
            let w = up.mesh_velocity[node];
            let e = if n <= fem_kernel::bdf::INTERFACE_START_STEPS {
                let a = &history[history.len() - 1][k];
                [(pos[k][0] - a[0]) / dt, (pos[k][1] - a[1]) / dt]
            } else {
                let (a, b) = (
                    &history[history.len() - 1][k],
                    &history[history.len() - 2][k],
                );
                [
                    (3.0 * pos[k][0] - 4.0 * a[0] + b[0]) / (2.0 * dt),
                    (3.0 * pos[k][1] - 4.0 * a[1] + b[1]) / (2.0 * dt),
                ]
            };
            let err = (w[0] - e[0]).abs().max((w[1] - e[1]).abs()) / scale;
            worst_velocity_err = worst_velocity_err.max(err);
            assert!(
                err < 1e-8,
                "step {n}: interface mesh velocity {w:?} vs {e:?}"
            );
        }
        // Openings translate with the window: w = (U, 0) exactly (linear path), also
        // across remeshes (their history is transferred from the old mesh).
        let mesh_now = motion.current_mesh();
        for part in ["inlet", "outlet"] {
            for k in mesh_now.part_nodes(mesh_now.part_id(part).unwrap()) {
                let w = up.mesh_velocity[k];
                let err = (w[0] - window_speed).abs().max(w[1].abs()) / window_speed;
                assert!(err < 1e-6, "step {n}: {part} node {k} mesh velocity {w:?}");
            }
        }
        history.push(pos.clone());
        worst_gcl = worst_gcl.max(motion.gcl_defect().unwrap());
        // Area conservation (P2 areas): fluid + particle = window.
        let fluid_area = p2_mesh_area(&mesh_now, &mesh_now.nodes);
        let (particle_area, _) = motion.particle_area_centroid(&pos);
        let err = (fluid_area + particle_area - channel.area()).abs() / channel.area();
        worst_area_err = worst_area_err.max(err);
        assert!(err < 1e-8, "step {n}: area error {err:e}");
        motion.accept_step().unwrap();
    }
    // Final particle: centroid moved by 40 µm, window followed.
    let segs_area = motion.particle_area_centroid(&pos);
    assert!((segs_area.1[0] - 20e-6).abs() < 1e-12, "{:?}", segs_area.1);
    assert!((motion.window_offset() - 40e-6).abs() < 1e-12);
    let _ = enclosed_area_centroid;
    println!(
        "capsule 90° + 40 µm in {n_steps} steps: {n_remesh} remeshes, min angle after remesh {worst_angle_after_remesh:.2}°, \
         min angle over all steps {worst_angle_any:.2}°, max area error {worst_area_err:.2e}, \
         max interface mesh-velocity error {worst_velocity_err:.2e}, max GCL defect {worst_gcl:.2e}"
    );
    for r in motion.remesh_history() {
        println!(
            "  remesh t = {:.1} ms (step {}): min angle {:.2}° -> {:.2}°, rel det J {:.3} -> {:.3}, elements {} -> {}, {:.0} ms",
            1e3 * r.time,
            r.step,
            r.old_quality.min_angle_deg,
            r.new_quality.min_angle_deg,
            r.old_quality.min_relative_det_j,
            r.new_quality.min_relative_det_j,
            r.old_elements,
            r.new_elements,
            1e3 * r.seconds
        );
    }
    assert!(n_remesh >= 1, "90° of rotation needs at least one remesh");
}

/// Study (ignored; run with `--ignored --nocapture`): remeshes needed by the
/// capsule scenario (90° + 40 µm in 200 steps) for stiffening exponents χ and
/// window modes. With `WindowMode::Fixed` the 40 µm translation must be carried by
/// the extension as well.
#[test]
#[ignore]
fn study_stiffening_and_window() {
    let (mesh, iface) = common::seed_capsule_mesh(90.0).unwrap();
    let x_ref: Vec<[f64; 2]> = iface.iter().map(|&k| mesh.nodes[k]).collect();
    println!(
        "| χ | window | remeshes | min angle before remesh (°) | steps at which it remeshed |"
    );
    println!("|---|---|---|---|---|");
    for window in [WindowMode::FollowParticle, WindowMode::Fixed] {
        for chi in [0.0, 0.5, 1.0, 2.0] {
            let mut params = MeshMotionParams {
                window,
                ..Default::default()
            };
            params.extension.stiffening_exponent = chi;
            let mut motion = MeshMotion::new(
                mesh.clone(),
                iface.clone(),
                params,
                Some(Box::new(KernelRemesher::new(common::seed_sizing()))),
            )
            .unwrap();
            let n_steps = 200;
            let mut ok = true;
            for n in 1..=n_steps {
                let f = n as f64 / n_steps as f64;
                let pos = rigid(
                    &x_ref,
                    [-20e-6, 0.0],
                    -std::f64::consts::FRAC_PI_2 * f,
                    [40e-6 * f, 0.0],
                );
                match motion.update(&pos, 0.5e-3) {
                    Ok(_) => motion.accept_step().unwrap(),
                    Err(e) => {
                        println!("χ = {chi}, {window:?}: failed at step {n}: {e}");
                        ok = false;
                        break;
                    }
                }
            }
            let h = motion.remesh_history();
            let worst = h
                .iter()
                .map(|r| r.old_quality.min_angle_deg)
                .fold(90.0, f64::min);
            let steps: Vec<usize> = h.iter().map(|r| r.step).collect();
            println!(
                "| {chi} | {window:?} | {}{} | {worst:.1} | {steps:?} |",
                h.len(),
                if ok { "" } else { " (failed)" }
            );
        }
    }
}

/// A deforming particle in the narrowest channel of the seed (fig. 12: d = 20 µm):
/// the 90° capsule (tips 4 µm from the walls) bends into a "C" opening toward the
/// motion (tips 4 µm behind the centre, w_x = −κ (y − y_c)²/2 with κ = 2/9 µm⁻¹),
/// rotates by 30°, drifts 0.5 µm laterally and travels 35 µm in 100 steps. The mesh must stay
/// valid, remeshes (if any) must give min angle ≥ 15°, the interface must be
/// reproduced exactly, and the areas must add up.
#[test]
fn bending_capsule_in_the_narrow_channel() {
    use fem_kernel::meshgen::channel::{mesh_channel_with_particle, ChannelSpec};
    let channel = ChannelSpec::centred(100e-6, 20e-6);
    let m = mesh_channel_with_particle(
        &channel,
        Some(&common::seed_capsule(90.0)),
        &common::seed_sizing(),
        false,
    )
    .unwrap();
    let iface = m.interface.fluid_nodes.clone();
    let x_ref: Vec<[f64; 2]> = iface.iter().map(|&k| m.fluid.nodes[k]).collect();
    let mut motion = MeshMotion::with_kernel_remesher(
        m.fluid,
        iface,
        common::seed_sizing(),
        MeshMotionParams::default(),
    )
    .unwrap();
    let kappa = 2.0 / 9e-6;
    let n_steps = 100;
    let mut n_remesh = 0;
    let mut worst: f64 = 90.0;
    for n in 1..=n_steps {
        let f = n as f64 / n_steps as f64;
        let pos: Vec<[f64; 2]> = x_ref
            .iter()
            .map(|p| {
                [
                    p[0] - f * 0.5 * kappa * p[1] * p[1] + f * 35e-6,
                    p[1] + f * 0.5e-6,
                ]
            })
            .collect();
        let up = motion.update(&pos, 1e-3).unwrap();
        assert_eq!(up.quality.n_inverted, 0, "step {n}");
        worst = worst.min(up.quality.min_angle_deg);
        if let Some(r) = &up.remeshed {
            n_remesh += 1;
            assert!(
                r.new_quality.min_angle_deg >= 15.0,
                "step {n}: {}",
                r.new_quality.min_angle_deg
            );
        }
        for (k, &node) in motion.interface_nodes().iter().enumerate() {
            assert_eq!(up.coords[node], pos[k]);
        }
        let mesh_now = motion.current_mesh();
        let (pa, _) = motion.particle_area_centroid(&pos);
        let window_area = 100e-6 * 20e-6;
        let err = (p2_mesh_area(&mesh_now, &mesh_now.nodes) + pa - window_area).abs() / window_area;
        assert!(err < 1e-8, "step {n}: area error {err:e}");
        motion.accept_step().unwrap();
    }
    // The centroid moved by 35 µm minus the bending's mean −κ⟨y²⟩/2 shift; the
    // window followed it.
    println!(
        "bending capsule, d = 20 µm: {n_remesh} remeshes, window offset {:.3} µm, min angle over all steps {worst:.2}°",
        1e6 * motion.window_offset()
    );
    assert!(motion.window_offset() > 30e-6 && motion.window_offset() < 35e-6);
}

/// Accuracy of the transfer for a smooth field (not in the P2 space):
/// f = sin(x/ℓ) cos(y/ℓ), ℓ = 10 µm, from the 60° capsule mesh to the nodes of the
/// 90° capsule mesh (nodes farther than 7 µm from the centre, inside both fluid
/// domains). P2 interpolation error is O(h³): halving h (every length of the size
/// field scaled, resolution 4 → 8) must cut the max error by at least 2^2.5.
/// (Resolution 2 → 4 is not used: there the mesher's largest edges shrink by only
/// 1.77, not 2.)
#[test]
fn smooth_field_transfer_converges_at_third_order() {
    let ell = 10e-6;
    let f = |x: [f64; 2]| (x[0] / ell).sin() * (x[1] / ell).cos();
    let mut errs = Vec::new();
    for r in [4.0, 8.0] {
        // Every length of the size field scaled by 1/r (the growth too), so h halves
        // everywhere between the two levels.
        let sizing = fem_kernel::meshgen::channel::MeshSizing {
            h_interface: 1e-6 / r,
            h_far: 12e-6 / r,
            growth: 0.8 / r,
        };
        let mesh = |deg: f64| {
            fem_kernel::meshgen::channel::mesh_channel_with_particle(
                &common::seed_channel(),
                Some(&common::seed_capsule(deg)),
                &sizing,
                false,
            )
            .unwrap()
            .fluid
        };
        let (src, dst) = (mesh(60.0), mesh(90.0));
        let targets: Vec<[f64; 2]> = dst
            .nodes
            .iter()
            .copied()
            .filter(|x| (x[0] + 20e-6).hypot(x[1]) > 7e-6)
            .collect();
        let t = NodalTransfer::new(&src, &src.nodes, &targets).unwrap();
        assert_eq!(t.n_outside, 0);
        let g: Vec<f64> = src.nodes.iter().map(|&x| f(x)).collect();
        let gi = t.apply_scalar(&g).unwrap();
        let e = gi
            .iter()
            .zip(&targets)
            .map(|(v, x)| (v - f(*x)).abs())
            .fold(0.0, f64::max);
        errs.push(e);
    }
    let rate = (errs[0] / errs[1]).log2();
    println!(
        "smooth transfer: max error {:.3e} -> {:.3e}, rate {rate:.2}",
        errs[0], errs[1]
    );
    assert!(rate > 2.5, "observed rate {rate:.2}, expected ≈ 3");
}

/// A θ0 = 90° scene is mirror-symmetric about the channel centre line; a remesh with
/// `KernelRemesher::mirror_symmetric` must give a mirror-symmetric fluid mesh (every
/// node has a twin at (x, 2y_c − y)), so it does not seed the DEP instability of
/// such scenes (docs/architecture.md, "Coupling a free particle"), while the plain remesher generally does not. The
/// interface nodes stay bit-exact in both cases (the mover checks it).
#[test]
fn mirror_symmetric_remesh_keeps_the_mesh_symmetric() {
    let channel = common::seed_channel();
    let m = fem_kernel::meshgen::channel::mesh_channel_with_particle(
        &channel,
        Some(&common::seed_capsule(90.0)),
        &common::seed_sizing(),
        true,
    )
    .unwrap();
    let iface = m.interface.fluid_nodes.clone();
    // A symmetric deformation: the capsule bends into a "C" (x shift ∝ y²).
    let pos: Vec<[f64; 2]> = iface
        .iter()
        .map(|&k| {
            let x = m.fluid.nodes[k];
            [x[0] + 0.5e-6 * (x[1] / 6e-6).powi(2), x[1]]
        })
        .collect();
    let asymmetry = |mesh: &fem_kernel::mesh::TriMesh| -> usize {
        // Nodes without a mirror twin (1e-12 m), found by sorting the mirrored set.
        let key = |p: [f64; 2]| ((p[0] * 1e12).round() as i64, (p[1] * 1e12).round() as i64);
        let mut set: Vec<(i64, i64)> = mesh.nodes.iter().map(|&p| key(p)).collect();
        set.sort_unstable();
        mesh.nodes
            .iter()
            .filter(|p| set.binary_search(&key([p[0], -p[1]])).is_err())
            .count()
    };
    for (symmetric, expect_symmetric) in [(true, true), (false, false)] {
        let remesher = if symmetric {
            KernelRemesher::mirror_symmetric(common::seed_sizing())
        } else {
            KernelRemesher::new(common::seed_sizing())
        };
        let mut motion = MeshMotion::new(
            m.fluid.clone(),
            iface.clone(),
            MeshMotionParams::default(),
            Some(Box::new(remesher)),
        )
        .unwrap();
        let up = motion.update_and_remesh(&pos, 1e-4).unwrap();
        let report = up.remeshed.expect("a forced remesh");
        let unmatched = asymmetry(&report.mesh);
        eprintln!(
            "symmetric remesher {symmetric}: {unmatched} of {} nodes without a mirror twin",
            report.mesh.nodes.len()
        );
        if expect_symmetric {
            assert_eq!(unmatched, 0, "mirrored remesh is not symmetric");
        } else {
            assert!(
                unmatched > 0,
                "plain remesh happened to be symmetric: test proves nothing"
            );
        }
    }
}
