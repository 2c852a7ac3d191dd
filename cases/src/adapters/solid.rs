//! The solid participant: any particle model of `solid_solver` — hyperelastic or rigid; it
//! owns its time integrator and so its interface kinematics — with its reference mesh
//! ([`SolidSide`]), as the coupler's solid participant ([`SharedSolid`]).

use super::{flat, lock, pairs, perr};
use coupler::participant::{InterfaceMotion, ParticipantError};
use coupler::SolidParticipant;
use solid_solver::{InterfaceKinematics, ParticleModel};
use std::sync::{Arc, Mutex};

/// The solid side: any particle model (which owns its time integrator and so its interface
/// kinematics, `solid_solver::kinematics`) and its reference mesh for output.
pub struct SolidSide {
    pub model: Box<dyn ParticleModel>,
    /// Reference solid mesh (m), for output.
    pub mesh: fem_kernel::mesh::TriMesh,
}

impl SolidSide {
    pub fn new(model: Box<dyn ParticleModel>, mesh: fem_kernel::mesh::TriMesh) -> Self {
        SolidSide { model, mesh }
    }
}
impl SolidSide {
    /// The state between two windows as bytes (bincode 2 of `solid_solver::SolidModelState`).
    pub fn export_bytes(&self) -> Result<Vec<u8>, String> {
        let st = self.model.export_state().ok_or_else(|| {
            format!(
                "the {} model exports no state; set time.checkpoint_every = 0",
                self.model.model_name()
            )
        })?;
        bincode::serde::encode_to_vec(&st, bincode::config::standard()).map_err(|e| e.to_string())
    }

    /// Continues from bytes of [`SolidSide::export_bytes`] of a side built from the same scene.
    pub fn import_bytes(&mut self, bytes: &[u8]) -> Result<(), String> {
        let (st, _): (solid_solver::SolidModelState, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| format!("solid state: {e}"))?;
        self.model
            .import_state(st)
            .map_err(|e| format!("solid: {e}"))
    }
}

fn motion(m: InterfaceKinematics) -> InterfaceMotion {
    InterfaceMotion {
        displacement: flat(&m.displacement),
        velocity: flat(&m.velocity),
    }
}

/// Adapter: [`SolidSide`] as the coupler's solid participant.
pub struct SharedSolid(pub Arc<Mutex<SolidSide>>);

impl SolidParticipant for SharedSolid {
    fn interface_len(&self) -> usize {
        2 * lock(&self.0).model.interface_nodes().len()
    }
    fn reference_interface_coords(&self) -> Vec<f64> {
        flat(&lock(&self.0).model.reference_interface_coords())
    }
    fn interface_velocity(
        &self,
        dt: f64,
        interface_displacement: &[f64],
    ) -> Result<Vec<f64>, ParticipantError> {
        let s = lock(&self.0);
        if interface_displacement.len() % 2 != 0 {
            return Err(perr(format!(
                "interface_velocity: {} values, expected two per interface node",
                interface_displacement.len()
            )));
        }
        let v = s
            .model
            .interface_velocity(dt, &pairs(interface_displacement))
            .map_err(|e| perr(format!("solid: {e}")))?;
        Ok(flat(&v))
    }
    fn begin_window(&mut self, _time: f64, _dt: f64) -> Result<(), ParticipantError> {
        lock(&self.0).model.save_state();
        Ok(())
    }
    fn restore(&mut self) -> Result<(), ParticipantError> {
        lock(&self.0).model.restore_state();
        Ok(())
    }
    fn solve(
        &mut self,
        dt: f64,
        interface_forces: &[f64],
    ) -> Result<InterfaceMotion, ParticipantError> {
        let m = lock(&self.0)
            .model
            .solve_step(dt, &pairs(interface_forces))
            .map_err(|e| perr(format!("solid: {e}")))?;
        Ok(motion(m))
    }
    fn set_interface_damping(&mut self, damping: &[f64]) -> Result<(), ParticipantError> {
        lock(&self.0)
            .model
            .set_interface_damping(&pairs(damping))
            .map_err(|e| perr(format!("solid: {e}")))
    }
    fn solve_robin(
        &mut self,
        dt: f64,
        interface_forces: &[f64],
        robin_forces: &[f64],
    ) -> Result<InterfaceMotion, ParticipantError> {
        let m = lock(&self.0)
            .model
            .solve_step_robin(dt, &pairs(interface_forces), &pairs(robin_forces))
            .map_err(|e| perr(format!("solid: {e}")))?;
        Ok(motion(m))
    }
    fn accept_window(&mut self) -> Result<(), ParticipantError> {
        lock(&self.0).model.accept_step();
        Ok(())
    }
    fn export_state(&self) -> Result<Vec<u8>, ParticipantError> {
        lock(&self.0).export_bytes().map_err(perr)
    }
    fn import_state(&mut self, state: &[u8]) -> Result<(), ParticipantError> {
        lock(&self.0).import_bytes(state).map_err(perr)
    }
}
