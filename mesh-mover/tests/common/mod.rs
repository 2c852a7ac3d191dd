//! Shared scene of the mesh-mover tests and benchmark: the seed's channel
//! (L = 100 µm, d = 50 µm, centred at the origin) around the 12 µm × 2 µm capsule
//! centred at (−20 µm, 0).
#![allow(dead_code)]

use fem_kernel::mesh::TriMesh;
use fem_kernel::meshgen::channel::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};

/// Channel of the seed (m).
pub fn seed_channel() -> ChannelSpec {
    ChannelSpec::centred(100e-6, 50e-6)
}

/// The seed capsule at `angle_deg` (degrees), centre (−20 µm, 0).
pub fn seed_capsule(angle_deg: f64) -> ParticleSpec {
    ParticleSpec {
        shape: ParticleShape::Capsule {
            length: 12e-6,
            radius: 1e-6,
        },
        centre: [-20e-6, 0.0],
        angle: angle_deg.to_radians(),
    }
}

/// Sizing used by the tests: resolution 4 on the capsule radius (~24k P2 nodes).
pub fn seed_sizing() -> MeshSizing {
    MeshSizing::from_resolution(4.0, 1e-6)
}

/// Fluid mesh and fluid interface nodes (interface order) of the seed scene.
pub fn seed_capsule_mesh(angle_deg: f64) -> Result<(TriMesh, Vec<usize>), String> {
    seed_capsule_mesh_at(angle_deg, 4.0)
}

/// As [`seed_capsule_mesh`] at another resolution (elements per capsule radius).
pub fn seed_capsule_mesh_at(
    angle_deg: f64,
    resolution: f64,
) -> Result<(TriMesh, Vec<usize>), String> {
    let m = mesh_channel_with_particle(
        &seed_channel(),
        Some(&seed_capsule(angle_deg)),
        &MeshSizing::from_resolution(resolution, 1e-6),
        false,
    )
    .map_err(|e| e.to_string())?;
    Ok((m.fluid, m.interface.fluid_nodes))
}

/// Mean of points (m).
pub fn centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let n = p.len() as f64;
    let s = p.iter().fold([0.0, 0.0], |a, q| [a[0] + q[0], a[1] + q[1]]);
    [s[0] / n, s[1] / n]
}
