//! Mesh-generation benchmark for the seed geometry (callable from `ekfsi bench`).
//!
//! Channel 100 × 50 µm, capsule 12 × 2 µm at (−20 µm, 0), θ = 60° and 90°
//! (plus the mirror-symmetric 90° mesh), at three resolutions chosen to give
//! about 20k, 80k and 300k P2 fluid nodes. Times are medians over `repeats`
//! runs of [`mesh_channel_with_particle`] (fluid + solid + interface map).

use super::channel::{
    mesh_channel_with_particle, ChannelSpec, MeshSizing, ParticleShape, ParticleSpec,
};
use crate::quality::mesh_quality;

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshgenBenchRow {
    /// Capsule angle (degrees).
    pub angle_deg: f64,
    /// Mirror-symmetric mesh?
    pub symmetric: bool,
    /// [`MeshSizing::from_resolution`] knob.
    pub resolution: f64,
    /// P2 nodes of the fluid mesh.
    pub fluid_nodes: usize,
    /// Fluid elements.
    pub fluid_elements: usize,
    /// P2 nodes of the particle mesh.
    pub solid_nodes: usize,
    /// Interface nodes.
    pub interface_nodes: usize,
    /// Smallest angle of the fluid mesh (degrees).
    pub min_angle_deg: f64,
    /// Median wall time (s).
    pub median_seconds: f64,
}

/// Run the benchmark; returns the rows.
pub fn seed_meshgen_rows(repeats: usize) -> Vec<MeshgenBenchRow> {
    let ch = ChannelSpec::centred(100e-6, 50e-6);
    let mut rows = Vec::new();
    for &(angle_deg, symmetric) in &[(60.0, false), (90.0, false), (90.0, true)] {
        let p = ParticleSpec {
            shape: ParticleShape::Capsule {
                length: 12e-6,
                radius: 1e-6,
            },
            centre: [-20e-6, 0.0],
            angle: f64::to_radians(angle_deg),
        };
        for &resolution in &[4.5, 9.0, 18.0] {
            let s = MeshSizing::from_resolution(resolution, 1e-6);
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..repeats.max(1) {
                let t = std::time::Instant::now();
                let m = mesh_channel_with_particle(&ch, Some(&p), &s, symmetric)
                    .expect("seed geometry meshes");
                times.push(t.elapsed().as_secs_f64());
                last = Some(m);
            }
            times.sort_by(f64::total_cmp);
            let m = last.unwrap();
            rows.push(MeshgenBenchRow {
                angle_deg,
                symmetric,
                resolution,
                fluid_nodes: m.fluid.n_nodes(),
                fluid_elements: m.fluid.n_elements(),
                solid_nodes: m.solid.as_ref().map_or(0, |s| s.n_nodes()),
                interface_nodes: m.interface.len(),
                min_angle_deg: mesh_quality(&m.fluid).min_angle_deg,
                median_seconds: times[times.len() / 2],
            });
        }
    }
    rows
}

/// Median times (s) of remeshing the seed fluid around the 90° capsule's interface
/// (plain and symmetric), per resolution: `(resolution, fluid nodes, plain s, symmetric s)`.
pub fn seed_remesh_rows(repeats: usize) -> Vec<(f64, usize, f64, f64)> {
    let ch = ChannelSpec::centred(100e-6, 50e-6);
    let p = ParticleSpec {
        shape: ParticleShape::Capsule {
            length: 12e-6,
            radius: 1e-6,
        },
        centre: [-20e-6, 0.0],
        angle: f64::to_radians(90.0),
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut rows = Vec::new();
    for &resolution in &[4.5, 9.0, 18.0] {
        let s = MeshSizing::from_resolution(resolution, 1e-6);
        let m = mesh_channel_with_particle(&ch, Some(&p), &s, true).expect("seed geometry meshes");
        let solid = m.solid.as_ref().unwrap();
        let pts: Vec<[f64; 2]> = m
            .interface
            .solid_nodes
            .iter()
            .map(|&k| solid.nodes[k])
            .collect();
        let (mut plain, mut sym, mut n) = (Vec::new(), Vec::new(), 0);
        for _ in 0..repeats.max(1) {
            let t = std::time::Instant::now();
            let (f, _) =
                super::channel::mesh_fluid_around_interface(&ch, &pts, &s).expect("remesh");
            plain.push(t.elapsed().as_secs_f64());
            n = f.n_nodes();
            let t = std::time::Instant::now();
            super::channel::mesh_fluid_around_interface_symmetric(&ch, &pts, &s, 1e-12)
                .expect("symmetric remesh");
            sym.push(t.elapsed().as_secs_f64());
        }
        rows.push((resolution, n, median(plain), median(sym)));
    }
    rows
}

/// Run the benchmarks and format them as Markdown tables.
pub fn seed_meshgen_table(repeats: usize) -> String {
    let mut s = String::from(
        "| angle | symmetric | resolution | fluid P2 nodes | fluid elements | solid nodes | interface nodes | min angle (°) | median time (s) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in seed_meshgen_rows(repeats) {
        s += &format!(
            "| {}° | {} | {} | {} | {} | {} | {} | {:.2} | {:.4} |\n",
            r.angle_deg,
            r.symmetric,
            r.resolution,
            r.fluid_nodes,
            r.fluid_elements,
            r.solid_nodes,
            r.interface_nodes,
            r.min_angle_deg,
            r.median_seconds
        );
    }
    s += "\n| resolution | fluid P2 nodes | remesh (s) | symmetric remesh (s) |\n|---|---|---|---|\n";
    for (r, n, a, b) in seed_remesh_rows(repeats) {
        s += &format!("| {r} | {n} | {a:.4} | {b:.4} |\n");
    }
    s
}
