//! The participant adapters: each solver of a coupled run seen through the coupler's
//! participant traits (`coupler::FluidParticipant`, `coupler::SolidParticipant`), one module
//! per participant.
//!
//! | module | participant |
//! |---|---|
//! | [`fluid`] | the fluid-plus-electric solver with its mesh motion ([`fluid::FluidSide`]) |
//! | [`solid`] | any particle model of `solid_solver` — hyperelastic or rigid ([`solid::SolidSide`]) |
//!
//! ```text
//! coupler::Coupler::advance(dt)
//!     fluid thread: SharedFluid  (MeshMotion.update → FluidSolver.set_mesh_motion / replace_mesh,
//!                                 solve_potential, solve_flow → nodal forces)
//!     solid thread: SharedSolid  (solid_solver::ParticleModel: save/restore/solve_step/accept)
//! ```
//!
//! Both sides live behind `Arc<Mutex<…>>`: the coupler's threads lock them during a window,
//! the stepper (`run/stepper.rs`) reads them between windows (boundary, mean velocity, VTU,
//! flow pictures). The coupler speaks flat `[x0, y0, x1, y1, …]` interface vectors, the
//! solvers `[x, y]` pairs: [`pairs`] and [`flat`] convert.

pub mod fluid;
pub mod solid;

use coupler::participant::ParticipantError;
use std::sync::{Mutex, MutexGuard};

pub(crate) fn perr(e: impl std::fmt::Display) -> ParticipantError {
    ParticipantError(e.to_string())
}

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

pub(crate) fn pairs(flat: &[f64]) -> Vec<[f64; 2]> {
    flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

pub(crate) fn flat(v: &[[f64; 2]]) -> Vec<f64> {
    v.iter().flat_map(|p| [p[0], p[1]]).collect()
}
