//! # coupler — partitioned fluid–structure coupling
//!
//! Dirichlet–Neumann coupling of a fluid participant (interface motion in → interface forces
//! out) and a solid participant (forces in → motion out), with preCICE's vocabulary:
//!
//! - [`participant`]: the participant traits and the time-window protocol
//!   (begin window / save state, restore between iterations, accept, failure);
//! - [`scheme`]: the coupling schemes (serial-implicit, parallel-implicit, explicit), the
//!   per-window driver [`scheme::Coupler`], diagnostics and checkpoints;
//! - [`acceleration`]: constant relaxation, Aitken, IQN-ILS, IQN-IMVJ and a rigid-mode
//!   coarse-space correction, separate from the schemes;
//! - [`transport`]: participants on their own threads (crossbeam channels) or in another OS
//!   process (TCP loopback, bincode 2 framing), with serde messages;
//! - [`synthetic`]: synthetic participants (free-floating body Dirichlet–Neumann model) for
//!   tests, studies and benchmarks.
//!
//! Units at the boundary are SI: displacement m (from the reference configuration), velocity
//! m/s, nodal force N/m (per unit depth), time s. Interface vectors are flat
//! `[x0, y0, x1, y1, ...]` in the contract's interface order.
//!
//! The coupler imports no solver crate.

pub mod acceleration;
pub mod error;
pub mod layout;
pub mod linalg;
pub mod participant;
pub mod scheme;
pub mod study;
pub mod synthetic;
pub mod transport;

pub use acceleration::{Acceleration, AccelerationInfo};
pub use error::CouplingError;
pub use layout::{BlockKind, BlockLayout, ConvergenceCriterion, DataBlock, RelativeTo};
pub use participant::{FluidParticipant, InterfaceMotion, ParticipantError, SolidParticipant};
pub use scheme::{Coupler, CouplingConfig, SchemeKind, WindowReport};
