//! Mesh generation.
//!
//! | module | what it builds |
//! |---|---|
//! | [`planar`] | the general core: closed boundary loops (outer + holes) + size field → P2 [`TriMesh`](crate::mesh::TriMesh) by spade's constrained Delaunay refinement (30° min angle) |
//! | [`curve`] | exact boundary curves (line, arc, elliptic arc) discretised at a size field, P2 edge nodes ON the curve |
//! | [`channel`] | channel ± particle (capsule, circle, ellipse): conforming fluid and solid meshes, interface map, mirror-symmetric option, remeshing around a deformed interface |
//! | [`mirror`] | reflect a half mesh about a horizontal line (exactly symmetric meshes) |
//! | [`structured`] | mapped structured meshes of quadrilateral patches (benchmarks such as Cook's membrane and the Turek–Hron beam) |
pub mod bench;
pub mod channel;
pub mod curve;
pub mod error;
pub mod mirror;
pub mod planar;
pub mod structured;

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
