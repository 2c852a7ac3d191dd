//! # coupler — partitioned fluid–structure coupling
//!
//! Dirichlet–Neumann and Robin–Neumann coupling of a fluid participant (interface motion in → interface forces
//! out) and a solid participant (forces in → motion out), with preCICE's vocabulary:
//!
//! - [`participant`]: the participant traits and the time-window protocol
//!   (begin window / save state, restore between iterations, accept, failure);
//! - [`window`]: the per-window driver [`window::Coupler`], a pipeline of named stages
//!   ([`stage::Stage`]: predict, begin, mesh, prepare, fluid, solid, convergence,
//!   acceleration, accept, reject), and its checkpoint;
//! - [`scheme`]: the coupling schemes (serial-implicit, parallel-implicit, explicit) as small
//!   loops over the stages, the geometry coupling, and the interface condition of the solid
//!   (Dirichlet–Neumann, or Robin–Neumann with a lumped interface damping,
//!   [`scheme::InterfaceCondition`]);
//! - [`timestep`]: error-controlled windows (local error estimate of the interface motion,
//!   step-size controller);
//! - [`report`]: what a window reports ([`report::WindowReport`]);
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
//!
//! ## Adapting concrete solvers (in `cases`)
//!
//! ```text
//! struct FluidAdapter { fluid: FluidSolver, mover: MeshMotion, iface: Vec<usize> }
//! impl coupler::FluidParticipant for FluidAdapter {
//!     fn interface_len(&self) -> usize { 2 * self.iface.len() }
//!     fn begin_window(&mut self, _t: f64, _dt: f64) -> Result<(), ParticipantError> { Ok(()) }
//!     fn restore(&mut self) -> Result<(), ParticipantError> { Ok(()) }
//!     fn move_mesh(&mut self, dt: f64, d: &[f64]) -> Result<MeshMoveReport, ParticipantError> {
//!         let up = self.mover.update(&positions(d), dt).map_err(|e| e.to_string())?;
//!         self.fluid.set_mesh_motion(&up.coords, &up.mesh_velocity);
//!         Ok(MeshMoveReport { remeshed: up.remeshed.is_some(), fallback: up.fallback.is_some() })
//!     }
//!     fn prepare(&mut self) -> Result<(), ParticipantError> { self.fluid.solve_potential().map_err(|e| e.to_string().into()) }
//!     fn solve_flow(&mut self, dt: f64, m: &InterfaceMotion) -> Result<Vec<f64>, ParticipantError> {
//!         let f = self.fluid.solve_flow(dt, &pairs(&m.velocity)).map_err(|e| e.to_string())?;
//!         Ok(flatten(&f.total()))
//!     }
//!     fn accept_window(&mut self) -> Result<(), ParticipantError> { self.fluid.accept_step(); Ok(()) }
//! }
//! // Solid: save_state/restore_state in begin_window/restore, solve_step in solve,
//! // interface_velocity from the integrator's velocity update (BDF1: (w − w_n)/dt).
//! let coupler = Coupler::new(config, ParticipantLink::spawn_fluid(fluid), ParticipantLink::spawn_solid(solid),
//!                            Box::new(IqnIls::new(IqnIlsConfig::default())))?;
//! loop { let report = coupler.advance(dt)?; csv.write(report.csv_row()); }
//! ```

// Dense numerics index several arrays in one loop; comparisons are written to reject NaN.
#![allow(
    clippy::needless_range_loop,
    clippy::neg_cmp_op_on_partial_ord,
    clippy::too_many_arguments
)]

pub mod acceleration;
pub mod error;
pub mod layout;
pub mod linalg;
pub mod participant;
pub mod report;
pub mod scheme;
pub mod stage;
pub mod study;
pub mod synthetic;
pub mod timestep;
pub mod transport;
pub mod window;

pub use acceleration::{Acceleration, AccelerationChoice, AccelerationInfo, AccelerationKind};
pub use error::CouplingError;
pub use layout::{BlockKind, BlockLayout, ConvergenceCriterion, DataBlock, RelativeTo};
pub use participant::{FluidParticipant, InterfaceMotion, ParticipantError, SolidParticipant};
pub use report::WindowReport;
pub use scheme::{
    lumped_interface_lengths, CouplingConfig, GeometryCoupling, InterfaceCondition,
    InterfaceDamping, InterfaceState, SchemeKind,
};
pub use stage::{Stage, StageTimes};
pub use timestep::{StepDecision, TimeErrorControl};
pub use transport::ParticipantLink;
pub use window::{Coupler, CouplerCheckpoint};
