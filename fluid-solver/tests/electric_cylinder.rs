//! Insulating circular cylinder (radius a) in a uniform field E0 (docs/verification.md §2):
//! the potential outside is φ = −E0·(r + a²/r) cos θ (up to sign/offset), so the
//! tangential surface field is |E_t| = 2E0|sin θ| and, by symmetry, the net Maxwell
//! force and torque vanish. Channel: square box [−H, H]², H = 25a, O-grid mesh;
//! inlet φ = 0 at x = −H, outlet φ0 at x = +H, insulating walls. E0 is the field
//! measured on the inlet (so the obstacle's added resistance does not enter);
//! the walls' image dipoles perturb the surface field by O((a/H)²) ≈ 0.2 %.
//! The cylinder sits slightly off the box centre so the mesh has no symmetry
//! that would cancel the resultant by construction.

mod common;

use fluid_solver::*;

#[test]
fn insulating_cylinder_surface_field_and_zero_net_maxwell_force() {
    let a = 1e-6;
    let h = 25.0 * a;
    // off-centre so that no mesh symmetry cancels the resultant by construction
    let c = [0.37 * a, -0.23 * a];
    let body = common::Circle {
        centre: c,
        radius: a,
    };
    let patches = common::o_grid(
        &body,
        [-h, h, -h, h],
        32,
        40,
        5.0,
        ["wall_bottom", "outlet", "wall_top", "inlet"],
    );
    let mesh = common::merge(&patches, 1e-9 * a);
    let iface = common::interface_nodes_ccw(&mesh, c);
    let e_applied = 1e4;
    let phi0 = e_applied * 2.0 * h;
    let params = FluidParams::seed_water();
    let mut s = FluidSolver::new(
        mesh.clone(),
        iface.clone(),
        params.clone(),
        FluidEffects {
            electric: true,
            dep: true,
            ..Default::default()
        },
        FlowBoundaryConditions::seed_channel(),
        Some(ElectricBoundaryConditions::inlet_outlet(phi0)),
        Default::default(),
    )
    .unwrap();
    s.solve_potential().unwrap();
    // far field E0 from the inlet nodes
    let e = s.electric_field().unwrap();
    let inlet = mesh.part_nodes(mesh.part_id("inlet").unwrap());
    let e0 = inlet.iter().map(|&k| -e[k][0]).sum::<f64>() / inlet.len() as f64;
    println!("applied φ0/L = {e_applied:.1} V/m, inlet field E0 = {e0:.2} V/m");
    let et = s.surface_tangential_field("interface").unwrap();
    let mut max_err: f64 = 0.0;
    for (k, v) in &et {
        let x = mesh.nodes[*k];
        let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
        let sin = dy / dx.hypot(dy);
        let mag = v[0].hypot(v[1]);
        max_err = max_err.max((mag - 2.0 * e0 * sin.abs()).abs());
    }
    println!(
        "max | |E_t| - 2E0|sinθ| | / (2E0) = {:.3e}",
        max_err / (2.0 * e0)
    );
    assert!(max_err / (2.0 * e0) < 5e-3);
    let f = s.electric_interface_forces().unwrap();
    let net = f.iter().fold([0.0; 2], |s, v| [s[0] + v[0], s[1] + v[1]]);
    let torque: f64 = iface
        .iter()
        .zip(&f)
        .map(|(&k, v)| (mesh.nodes[k][0] - c[0]) * v[1] - (mesh.nodes[k][1] - c[1]) * v[0])
        .sum();
    let scale = params.permittivity * e0 * e0 * a;
    // the Maxwell traction is O(εE0²) pointwise: its resultant must cancel to 1e-3
    let gross: f64 = f.iter().map(|v| v[0].hypot(v[1])).sum();
    println!(
        "net Maxwell force = ({:.3e}, {:.3e}) εE0²a, torque = {:.3e} εE0²a², gross Σ|F_k| = {:.3e} εE0²a",
        net[0] / scale,
        net[1] / scale,
        torque / (scale * a),
        gross / scale
    );
    assert!(net[0].hypot(net[1]) < 1e-3 * scale);
    assert!(torque.abs() < 1e-3 * scale * a);
}

/// Sign of the DEP force: an insulating particle is repelled from an insulating
/// wall (the field is enhanced in the gap, negative DEP pushes the particle toward
/// the weaker field; e.g. Liang et al. 2010, Phys. Rev. E / Xuan's wall-induced
/// DEP lift). Cylinder at distance 2a from the top wall: F_y < 0, F_x ≈ 0.
#[test]
fn insulating_cylinder_near_a_wall_is_repelled() {
    let a = 1e-6;
    let h = 15.0 * a;
    let c = [0.0, h - 3.0 * a];
    let body = common::Circle {
        centre: c,
        radius: a,
    };
    let patches = common::o_grid(
        &body,
        [-h, h, -h, h],
        32,
        32,
        4.0,
        ["wall_bottom", "outlet", "wall_top", "inlet"],
    );
    let mesh = common::merge(&patches, 1e-9 * a);
    let iface = common::interface_nodes_ccw(&mesh, c);
    let e0 = 1e4;
    let params = FluidParams::seed_water();
    let mut s = FluidSolver::new(
        mesh,
        iface,
        params.clone(),
        FluidEffects {
            electric: true,
            dep: true,
            ..Default::default()
        },
        FlowBoundaryConditions::seed_channel(),
        Some(ElectricBoundaryConditions::inlet_outlet(e0 * 2.0 * h)),
        Default::default(),
    )
    .unwrap();
    let f = s.electric_interface_forces().unwrap();
    let net = f.iter().fold([0.0; 2], |s, v| [s[0] + v[0], s[1] + v[1]]);
    let scale = params.permittivity * e0 * e0 * a;
    println!(
        "wall-induced DEP force = ({:.3e}, {:.3e}) εE0²a",
        net[0] / scale,
        net[1] / scale
    );
    assert!(
        net[1] < -1e-2 * scale,
        "expected repulsion from the top wall"
    );
    assert!(net[0].abs() < 1e-2 * net[1].abs());
}
