//! `fluid-solver`: the fluid-plus-electric participant of ekfsi (docs/model.md §2–§5 and §7; seed eqs. 1–8, 12).
//!
//! | equation | where |
//! |---|---|
//! | ∇²φ = 0, φ = 0 / φ0 on the openings, insulating elsewhere (eqs. 1–4) | [`potential`] |
//! | ρ ∂u/∂t = −∇p + μ∇²u, ∇·u = 0 on the ALE mesh, Taylor–Hood P2–P1 (eqs. 5–6) | [`stokes`] (element kernel), [`solver`] (assembly, BDF, solves) |
//! | Smoluchowski slip on walls and particle (eqs. 7–8) | [`solver::FluidSolver`] Dirichlet data |
//! | interface traction σ_f·n + σ_E·n (eq. 12) as nodal forces | [`forces`] |
//! | Navier–Stokes convection (u − u_mesh)·∇u (effect) | [`stokes`], Newton in [`solver`] |
//! | Schäfer–Turek drag/lift, point evaluation | [`benchmark`], [`FluidSolver::pressure_at`] (point location: [`fem_kernel::locate`]) |
//! | Taylor–Hood dof layout, pattern, and the Stokes solver (kernel signed LDLᵀ, node-grouped AMD) | [`stokes`] |
//! | Stokes timing table vs DOLFINx + MUMPS | [`mod@bench`] (`benches/stokes.rs`) |
//!
//! Conventions: velocity dofs `2·node + c`, pressure dofs `2·n_nodes + vertex`
//! ([`stokes::TaylorHoodDofs`]); the viscous term is the symmetric-gradient form
//! 2μ ε(u):ε(v), so natural conditions are tractions σ·n and the residual at the
//! interface dofs is the true traction (variationally consistent nodal forces).
//! Interface forces are the forces BY the fluid ON the particle.
//!
//! Units: SI at every public boundary (m, s, Pa, V, N/m per unit depth).

pub mod bench;
pub mod benchmark;
pub mod error;
pub mod forces;
pub mod params;
pub mod potential;
pub mod solver;
pub mod stokes;

pub use error::FluidError;
pub use forces::InterfaceForces;
pub use params::{
    ElectricBoundaryConditions, FlowBoundaryConditions, FluidBoundaryKind, FluidEffects,
    FluidParams, FluidSolverOptions, InflowProfile, TimeScheme,
};
pub use solver::{BodyForce, FluidSolver, FluidState, FluidTimings};
