//! Mesh generation.
//!
//! | module | what it builds |
//! |---|---|
//! | [`planar`] | the general core: closed boundary loops (outer + holes) + size field → P2 [`TriMesh`](crate::mesh::TriMesh) by spade's constrained Delaunay refinement (30° min angle) |
//! | [`curve`] | exact boundary curves (line, arc, elliptic arc) discretised at a size field, P2 edge nodes ON the curve |
//! | [`channel`] | channel ± particle (capsule, circle, ellipse): conforming fluid and solid meshes, interface map, mirror-symmetric option, remeshing around a deformed interface |
//! | [`mirror`] | reflect a half mesh about a horizontal line (exactly symmetric meshes) |
//! | [`structured`] | mapped structured meshes of quadrilateral patches (benchmarks such as Cook's membrane and the Turek–Hron beam) |
//! | [`bench`] | seed-geometry meshing and remeshing timings (a table for `ekfsi bench`) |
//!
//! # The seed geometry
//!
//! ```
//! use fem_kernel::meshgen::*;
//! let channel = ChannelSpec::centred(100e-6, 50e-6); // 100 × 50 µm
//! let capsule = ParticleSpec {
//!     shape: ParticleShape::Capsule { length: 12e-6, radius: 1e-6 },
//!     centre: [-20e-6, 0.0],
//!     angle: std::f64::consts::FRAC_PI_2, // 90°: symmetric about the centre line
//! };
//! let sizing = MeshSizing::from_resolution(4.0, capsule.length_scale());
//! let m = mesh_channel_with_particle(&channel, Some(&capsule), &sizing, true)?;
//! let solid = m.solid.as_ref().unwrap();
//! for (&f, &s) in m.interface.fluid_nodes.iter().zip(&m.interface.solid_nodes) {
//!     assert_eq!(m.fluid.nodes[f], solid.nodes[s]); // bit-identical twins
//! }
//! # Ok::<(), MeshError>(())
//! ```
//!
//! Measured on the 2-core machine (release, median of 5; `bench::seed_meshgen_table`):
//! 21k / 76k / 288k P2 fluid nodes (resolution 4.5 / 9 / 18) mesh in about
//! 0.01 / 0.05 / 0.2 s (fluid + particle + map), the mirror-symmetric 90° mesh in
//! 0.005 / 0.02 / 0.08 s; min angle 30.0° (27.3° symmetric, at the seam).
pub mod bench;
pub mod channel;
pub mod curve;
pub mod error;
pub mod mirror;
pub mod planar;
pub mod structured;
pub mod turek_hron;

pub use channel::{
    mesh_channel_with_particle, mesh_fluid_around_interface, mesh_fluid_around_interface_symmetric,
    ChannelParticleMesh, ChannelSpec, InterfaceMap, MeshSizing, ParticleShape, ParticleSpec,
    FLUID_PARTS,
};
pub use error::MeshError;
pub use planar::{
    mesh_planar_domain, DiscreteLoop, PlanarDomain, PlanarMesh, RefineOptions, SizeField,
    UniformSize,
};
pub use turek_hron::{mesh_turek_hron, TurekHronGeometry, TurekHronMesh, TurekHronSizing};
