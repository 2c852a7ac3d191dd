//! The fluid participant: the fluid-plus-electric solver and the mesh motion of its domain
//! ([`FluidSide`]), as the coupler's fluid participant ([`SharedFluid`]).

use super::{lock, pairs, perr};
use coupler::participant::{InterfaceMotion, MeshMoveReport, ParticipantError};
use coupler::FluidParticipant;
use fem_kernel::mesh::displaced;
use fluid_solver::FluidSolver;
use mesh_mover::MeshMotion;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// The fluid side: solver + mesh motion.
pub struct FluidSide {
    pub solver: FluidSolver,
    pub motion: MeshMotion,
    /// Reference interface coordinates (m), interface order (= the solid's).
    pub reference_interface: Vec<[f64; 2]>,
    moved_this_window: bool,
    /// The window's step (s), from `begin_window` / `move_mesh`, for `prepare`.
    window_dt: Option<f64>,
    pub remeshes: usize,
}

impl FluidSide {
    /// A side that has moved nothing yet.
    pub fn new(
        solver: FluidSolver,
        motion: MeshMotion,
        reference_interface: Vec<[f64; 2]>,
    ) -> Self {
        FluidSide {
            solver,
            motion,
            reference_interface,
            moved_this_window: false,
            window_dt: None,
            remeshes: 0,
        }
    }
}

impl FluidSide {
    /// Moves the mesh; returns (remeshed, fell back: see `MeshUpdate::fallback`).
    fn move_to(&mut self, dt: f64, displacement: &[f64]) -> Result<(bool, bool), ParticipantError> {
        let pos = displaced(&self.reference_interface, &pairs(displacement));
        let upd = self
            .motion
            .update(&pos, dt)
            .map_err(|e| perr(format!("mesh motion: {e}")))?;
        let mut remeshed = false;
        if let Some(rep) = &upd.remeshed {
            let vel = rep
                .transfer
                .apply(&self.solver.velocity())
                .map_err(|e| perr(format!("remesh field transfer: {e}")))?;
            let mut mesh = rep.mesh.clone();
            mesh.nodes.clone_from(&upd.coords);
            self.solver
                .replace_mesh(mesh, rep.interface_nodes.clone(), &vel, None)
                .map_err(|e| perr(format!("fluid after remesh: {e}")))?;
            self.remeshes += 1;
            remeshed = true;
            tracing::info!(
                time = rep.time,
                old_min_angle = rep.old_quality.min_angle_deg,
                new_min_angle = rep.new_quality.min_angle_deg,
                elements = rep.new_elements,
                "fluid remeshed"
            );
        }
        self.solver
            .set_mesh_motion(&upd.coords, &upd.mesh_velocity)
            .map_err(|e| perr(format!("fluid mesh motion: {e}")))?;
        self.moved_this_window = true;
        self.window_dt = Some(dt);
        Ok((remeshed, upd.fallback.is_some()))
    }
}

/// What a [`FluidSide`] exports between two windows (checkpoints, and a fluid served in
/// another process, `docs/protocol.md`).
#[derive(Serialize, Deserialize)]
pub struct FluidSideState {
    pub fluid: fluid_solver::FluidState,
    pub motion: mesh_mover::MeshMotionState,
    /// Remeshes so far.
    pub remeshes: usize,
}

impl FluidSide {
    /// The state between two windows as bytes (bincode 2 of [`FluidSideState`]).
    pub fn export_bytes(&self) -> Result<Vec<u8>, String> {
        let st = FluidSideState {
            fluid: self.solver.export_state(),
            motion: self.motion.export_state(),
            remeshes: self.remeshes,
        };
        bincode::serde::encode_to_vec(&st, bincode::config::standard()).map_err(|e| e.to_string())
    }

    /// Continues from bytes of [`FluidSide::export_bytes`] of a side built from the same scene.
    pub fn import_bytes(&mut self, bytes: &[u8]) -> Result<(), String> {
        let (st, _): (FluidSideState, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| format!("fluid state: {e}"))?;
        self.motion
            .import_state(st.motion)
            .map_err(|e| format!("mesh motion: {e}"))?;
        self.solver
            .import_state(st.fluid)
            .map_err(|e| format!("fluid: {e}"))?;
        self.remeshes = st.remeshes;
        self.moved_this_window = false;
        Ok(())
    }
}

/// Adapter: [`FluidSide`] as the coupler's fluid participant.
pub struct SharedFluid(pub Arc<Mutex<FluidSide>>);

impl FluidParticipant for SharedFluid {
    fn interface_len(&self) -> usize {
        2 * lock(&self.0).reference_interface.len()
    }
    fn begin_window(&mut self, _time: f64, dt: f64) -> Result<(), ParticipantError> {
        let mut s = lock(&self.0);
        s.moved_this_window = false;
        s.window_dt = Some(dt);
        Ok(())
    }
    fn restore(&mut self) -> Result<(), ParticipantError> {
        // The solver's history moves only on accept; MeshMotion::update restarts from the
        // accepted state at every call. Nothing to undo.
        Ok(())
    }
    fn move_mesh(
        &mut self,
        dt: f64,
        interface_displacement: &[f64],
    ) -> Result<MeshMoveReport, ParticipantError> {
        let (remeshed, fallback) = lock(&self.0).move_to(dt, interface_displacement)?;
        Ok(MeshMoveReport { remeshed, fallback })
    }
    fn prepare(&mut self) -> Result<(), ParticipantError> {
        // The potential and (Stokes) the flow matrix factorisation of the new geometry, the
        // two on two threads (`FluidSolver::prepare`).
        let mut s = lock(&self.0);
        match s.window_dt {
            Some(dt) => s.solver.prepare(dt),
            None => s.solver.solve_potential(),
        }
        .map_err(|e| perr(format!("potential / flow matrix: {e}")))
    }
    fn solve_flow(
        &mut self,
        dt: f64,
        motion: &InterfaceMotion,
    ) -> Result<Vec<f64>, ParticipantError> {
        let mut s = lock(&self.0);
        let v = pairs(&motion.velocity);
        let f = s
            .solver
            .solve_flow(dt, &v)
            .map_err(|e| perr(format!("flow: {e}")))?;
        let out = f.total_flat();
        if let Some(k) = out.iter().position(|x| !x.is_finite()) {
            return Err(perr(format!(
                "fluid interface force component {k} is not finite"
            )));
        }
        Ok(out)
    }
    fn accept_window(&mut self) -> Result<(), ParticipantError> {
        let mut s = lock(&self.0);
        s.solver.accept_step();
        if s.moved_this_window {
            s.motion
                .accept_step()
                .map_err(|e| perr(format!("mesh motion accept: {e}")))?;
        }
        Ok(())
    }
    fn export_state(&self) -> Result<Vec<u8>, ParticipantError> {
        lock(&self.0).export_bytes().map_err(perr)
    }
    fn import_state(&mut self, state: &[u8]) -> Result<(), ParticipantError> {
        lock(&self.0).import_bytes(state).map_err(perr)
    }
}
