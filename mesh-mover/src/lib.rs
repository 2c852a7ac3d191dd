//! `mesh-mover`: ALE motion of the fluid mesh around a moving, deforming particle.
//!
//! | module | what it holds | docs/ |
//! |---|---|---|
//! | [`harmonic`] | [`HarmonicExtension`]: −∇·(k∇d) = 0 on the reference mesh, Jacobian-stiffened, factorised once per reference mesh | model.md §8 |
//! | [`window`] | particle-following window of a straight channel; particle area and centroid | architecture.md, "Coupling a free particle" |
//! | [`history`] | BDF1/BDF2 mesh velocity from the node position history | model.md §3, §8 |
//! | [`geometry`] | exact P2 element and mesh areas, element `∫∇·w` (GCL diagnostic); quality itself is [`fem_kernel::quality`] | verification.md §3 |
//! | [`transfer`](mod@transfer) | nodal field transfer ([`NodalTransfer`], [`transfer()`]); point location is the kernel's [`fem_kernel::locate`], re-exported as [`PointLocator`] | model.md §8 |
//! | [`motion`] | [`MeshMotion`]: window + extension + quality watch + remeshing | architecture.md, "One coupling window" |
//! | [`remesh`] | [`KernelRemesher`]: the kernel mesher behind the [`FluidRemesher`] trait | model.md §8 |
//!
//! Units: positions and displacements m, velocities m/s, times s.
//!
//! Typical use (one coupled time step; see [`motion`] for the stages):
//!
//! ```text
//! let mut motion = MeshMotion::with_kernel_remesher(fluid_mesh, interface.fluid_nodes, sizing, params)?;
//! loop {                                   // coupling iterations of one window
//!     let up = motion.update(&interface_positions, dt)?;
//!     if let Some(r) = &up.remeshed {      // new topology: r.mesh, r.interface_nodes
//!         let u_n = r.transfer.apply(&fluid_velocity_n)?;   // every history level
//!         // fluid.replace_mesh(r.mesh, r.interface_nodes, u_n, ...)
//!     }
//!     // fluid.set_mesh_motion(&up.coords, &up.mesh_velocity); solve; ...
//! }
//! motion.accept_step()?;
//! ```

pub mod error;
pub mod geometry;
pub mod harmonic;
pub mod history;
pub mod motion;
pub mod remesh;
pub mod transfer;
pub mod window;

pub use error::MeshMotionError;
pub use fem_kernel::quality::MeshQuality;
pub use geometry::{element_areas, element_divergence_integrals, p2_element_area, p2_mesh_area};
pub use harmonic::{ExtensionBoundary, ExtensionParams, HarmonicExtension};
pub use history::{MeshVelocityScheme, PositionHistory};
pub use motion::{
    FluidRemesher, MeshFallback, MeshMotion, MeshMotionParams, MeshMotionState, MeshUpdate,
    PartNames, QualityPolicy, RemeshReport, RemeshReportSummary, UpdateTimings,
};
pub use remesh::KernelRemesher;
pub use transfer::{transfer, Location, NodalTransfer, PointLocator, TransferError};
pub use window::{enclosed_area_centroid, ChannelWindow, WindowMode};
