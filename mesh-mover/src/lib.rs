//! `mesh-mover`: ALE motion of the fluid mesh around a moving, deforming particle.
//!
//! | module | what it holds | DESIGN.md |
//! |---|---|---|
//! | [`harmonic`] | [`HarmonicExtension`]: −∇·(k∇d) = 0 on the reference mesh, Jacobian-stiffened, factorised once per reference mesh | §1 mesh displacement |
//! | [`window`] | particle-following window of a straight channel; particle area and centroid | §4 |
//! | [`history`] | BDF1/BDF2 mesh velocity from the node position history | §1 ALE |
//! | [`quality`] | minimum angle and a provable P2 Jacobian lower bound; P2 areas | §4 |
//! | [`transfer`] | point location in P2 meshes and nodal field transfer ([`NodalTransfer`], [`transfer()`]) | §4 |
//! | [`motion`] | [`MeshMotion`]: window + extension + quality watch + remeshing | contracts |
//! | [`remesh`] | [`KernelRemesher`]: the kernel mesher behind the [`FluidRemesher`] trait | §4 |
//!
//! Units: positions and displacements m, velocities m/s, times s.

pub mod error;
pub mod harmonic;
pub mod history;
pub mod motion;
pub mod quality;
pub mod transfer;
pub mod window;

pub use error::MeshMotionError;
pub use harmonic::{ExtensionBoundary, ExtensionParams, HarmonicExtension};
pub use history::{MeshVelocityScheme, PositionHistory};
pub use motion::{
    FluidRemesher, MeshMotion, MeshMotionParams, MeshUpdate, PartNames, QualityPolicy,
    RemeshReport, RemeshReportSummary,
};
pub use quality::{mesh_quality, mesh_quality_with_coords, p2_mesh_area, MeshQuality};
pub use transfer::{transfer, NodalTransfer, PointLocator, TransferError};
pub use window::{enclosed_area_centroid, ChannelWindow, WindowMode};
