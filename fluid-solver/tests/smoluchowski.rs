//! Smoluchowski check at the solver level (docs/model.md §4; docs/verification.md §2): with a uniform ζ_p and
//! no walls in the way, a rigid insulating particle of any shape moves at
//! U = −ε ζ_p E/μ (here +x for ζ_p < 0) without rotating, so
//! (1) held fixed with slip on its surface it feels a net force along +x;
//! (2) translating at U it feels a net force and torque that vanish as the
//!     channel widens (wall effects decay with a/d; measured ~ (a/d)^2.5 for the force).
//! Seed capsule (L_p = 12 µm, a = 1 µm) at 60°, 0° and 90°, E = 10 kV/m, ζ_p = −50 mV,
//! channel length 3d, insulating no-slip walls (ζ_w = 0), meshes from
//! `fem_kernel::meshgen::mesh_channel_with_particle`.

use fem_kernel::meshgen::channel::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};
use fluid_solver::*;

const H_INT: f64 = 8.0;
struct Row {
    d_over_a: f64,
    fixed_force: [f64; 2],
    moving_force: [f64; 2],
    moving_torque: f64,
    nodes: usize,
}

fn run(d_over_a: f64, angle_deg: f64) -> Row {
    let a = 1e-6;
    let d = d_over_a * a;
    let l = 3.0 * d;
    let e_field = 1e4;
    let particle = ParticleSpec {
        shape: ParticleShape::Capsule {
            length: 12.0 * a,
            radius: a,
        },
        centre: [0.0, 0.0],
        angle: angle_deg.to_radians(),
    };
    let sizing = MeshSizing {
        h_interface: a / H_INT,
        h_far: d / 12.0,
        growth: 0.2,
    };
    let m =
        mesh_channel_with_particle(&ChannelSpec::centred(l, d), Some(&particle), &sizing, false)
            .unwrap();
    let params = FluidParams::seed_water();
    let u_smol = -params.permittivity * params.zeta_particle * e_field / params.viscosity;
    let n_if = m.interface.fluid_nodes.len();
    let nodes = m.fluid.n_nodes();
    let mut s = FluidSolver::new(
        m.fluid,
        m.interface.fluid_nodes.clone(),
        params.clone(),
        FluidEffects {
            electric: true,
            electrophoresis: true,
            ..Default::default()
        },
        FlowBoundaryConditions::seed_channel(),
        Some(ElectricBoundaryConditions::inlet_outlet(e_field * l)),
        Default::default(),
    )
    .unwrap();
    let fixed = s.solve_flow(1e-4, &vec![[0.0; 2]; n_if]).unwrap();
    let moving = s.solve_flow(1e-4, &vec![[u_smol, 0.0]; n_if]).unwrap();
    Row {
        d_over_a,
        fixed_force: fixed.net_force(),
        moving_force: moving.net_force(),
        moving_torque: moving.torque(particle.centre),
        nodes,
    }
}

#[test]
fn smoluchowski_force_and_torque_vanish_as_the_channel_widens() {
    for angle in [60.0, 0.0, 90.0] {
        check_orientation(angle);
    }
}

fn check_orientation(angle: f64) {
    let params = FluidParams::seed_water();
    let u0 = -params.permittivity * params.zeta_particle * 1e4 / params.viscosity;
    let fs = params.viscosity * u0; // N/m
    let rows: Vec<Row> = [25.0, 50.0, 100.0].iter().map(|&r| run(r, angle)).collect();
    println!("capsule at {angle}°");
    println!("  d/a   nodes    F_fixed/(μU0)          F_moving/(μU0)          T_moving/(μU0 a)");
    for r in &rows {
        println!(
            "{:5.0} {:7}  ({:+.4e}, {:+.4e})  ({:+.4e}, {:+.4e})  {:+.4e}",
            r.d_over_a,
            r.nodes,
            r.fixed_force[0] / fs,
            r.fixed_force[1] / fs,
            r.moving_force[0] / fs,
            r.moving_force[1] / fs,
            r.moving_torque / (fs * 1e-6)
        );
    }
    for r in &rows {
        // held fixed, the slip drives it along +x with a force of the size of its Stokes drag
        assert!(
            r.fixed_force[0] > 1.0 * fs,
            "fixed capsule force {:?}",
            r.fixed_force
        );
    }
    let mag = |r: &Row| {
        r.moving_force[0].hypot(r.moving_force[1]) / r.fixed_force[0].hypot(r.fixed_force[1])
    };
    for w in rows.windows(2) {
        assert!(
            mag(&w[1]) < mag(&w[0]),
            "force ratio does not decrease with d"
        );
    }
    for r in &rows {
        // The wall-induced torque is below the discretisation floor of these meshes
        // (≈1e-4 μU0a at h = a/8, ≈1e-3 at h = a/4); the capsule's rotational
        // resistance is ~4πμ(L_p/2)²·Ω ≈ 450 μU0a at Ω = U0/a, so 1e-3 μU0a is a
        // rotation rate below 1e-5 U0/a.
        assert!(
            r.moving_torque.abs() < 1e-3 * fs * 1e-6,
            "torque {} at d/a = {}",
            r.moving_torque,
            r.d_over_a
        );
    }
    let last = rows.last().unwrap();
    assert!(
        mag(last) < 0.05,
        "F_moving/F_fixed = {} at d/a = 100",
        mag(last)
    );
}
