//! Factorisation cost of the seed capsule's Newton matrix (fig. 7b mesh: particle
//! spacing 0.15 µm) under the kernel's orderings, and the Newton iterations of a
//! dynamic step with and without warm start. `cargo run --release -p solid-solver
//! --example capsule_factor`.

use fem_kernel::meshgen::channel::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};
use solid_solver::{HyperelasticSolid, MaterialModel, ParticleModel, SolidConfig};
use std::time::Instant;

fn main() {
    let m = mesh_channel_with_particle(
        &ChannelSpec::centred(100e-6, 50e-6),
        Some(&ParticleSpec {
            shape: ParticleShape::Capsule {
                length: 12e-6,
                radius: 1e-6,
            },
            centre: [-20e-6, 0.0],
            angle: std::f64::consts::FRAC_PI_2,
        }),
        &MeshSizing {
            h_interface: 0.15e-6,
            h_far: 4e-6,
            growth: 0.15,
        },
        true,
    )
    .expect("mesh");
    let mesh = m.solid.unwrap();
    let iface = m.interface.solid_nodes;
    println!(
        "capsule: {} nodes, {} vertices, {} elements",
        mesh.n_nodes(),
        mesh.n_vertices,
        mesh.n_elements()
    );
    let c0 = [-20e-6, 0.0];
    let forces: Vec<[f64; 2]> = iface
        .iter()
        .map(|&k| [1e-9, -3e-9 * (mesh.nodes[k][1] - c0[1]) / 6e-6])
        .collect();
    let cfg = SolidConfig::free_particle(
        MaterialModel::NeoHookean {
            shear_modulus: 25.0,
        },
        1000.0,
    );
    let mut s = HyperelasticSolid::new(mesh, iface, cfg).unwrap();
    s.save_state();
    for k in 0..4 {
        s.restore_state();
        let t = Instant::now();
        let f: Vec<[f64; 2]> = forces
            .iter()
            .map(|f| [f[0] * (1.0 + 0.01 * k as f64), f[1]])
            .collect();
        s.solve_step(2e-4, &f).unwrap();
        let st = s.last_step_stats();
        println!(
            "call {k}: {:.3} s, {} iterations, {} chord, residuals {}, assembly {:.3} factor {:.3} solve {:.3}",
            t.elapsed().as_secs_f64(),
            st.iterations,
            st.chord_steps,
            st.residuals.iter().map(|r| format!("{r:.1e}")).collect::<Vec<_>>().join(" "),
            st.assembly_seconds,
            st.factor_seconds,
            st.solve_seconds
        );
    }
    println!("{:?}", s.factor_footprint());
}
