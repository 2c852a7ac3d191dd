//! The fluid participant: the fluid-plus-electric solver and the motion of its domain
//! ([`FluidSide`]), as the coupler's fluid participant ([`SharedFluid`]). The domain motion is
//! a [`DomainMotion`]: the scene runs' [`MeshMotion`], or the Turek–Hron benchmark's
//! [`FixedBoundaryMotion`].

use super::{flat, lock, pairs, perr};
use coupler::participant::{InterfaceMotion, MeshMoveReport, ParticipantError};
use coupler::FluidParticipant;
use fem_kernel::mesh::displaced;
use fluid_solver::{FluidSolver, InterfaceForces};
use mesh_mover::{HarmonicExtension, MeshMotion, MeshVelocityScheme, PositionHistory};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// How the fluid domain follows the interface: [`MeshMotion`] (the scene runs: channel
/// window, remeshing, quality checks) or [`FixedBoundaryMotion`] (the bare harmonic
/// extension of the Turek–Hron benchmark).
pub trait DomainMotion {
    /// What the motion exports between two windows (inside [`FluidSideState`]).
    type State: Serialize + serde::de::DeserializeOwned;
    /// Moves the domain from the accepted state to the interface `displacement` (m, flat, the
    /// coupler's interface, whose reference coordinates are `reference_interface`) and gives
    /// `solver` the new node positions and mesh velocity (or, remeshed, the new mesh).
    fn move_domain(
        &mut self,
        solver: &mut FluidSolver,
        reference_interface: &[[f64; 2]],
        dt: f64,
        displacement: &[f64],
    ) -> Result<MeshMoveReport, ParticipantError>;
    /// The window that moved the domain (by `dt`, s) was accepted.
    fn accept(&mut self, dt: f64) -> Result<(), ParticipantError>;
    fn export_state(&self) -> Self::State;
    fn import_state(&mut self, state: Self::State) -> Result<(), String>;
}

impl DomainMotion for MeshMotion {
    type State = mesh_mover::MeshMotionState;
    fn move_domain(
        &mut self,
        solver: &mut FluidSolver,
        reference_interface: &[[f64; 2]],
        dt: f64,
        displacement: &[f64],
    ) -> Result<MeshMoveReport, ParticipantError> {
        let pos = displaced(reference_interface, &pairs(displacement));
        let upd = self
            .update(&pos, dt)
            .map_err(|e| perr(format!("mesh motion: {e}")))?;
        let mut remeshed = false;
        if let Some(rep) = &upd.remeshed {
            let vel = rep
                .transfer
                .apply(&solver.velocity())
                .map_err(|e| perr(format!("remesh field transfer: {e}")))?;
            let mut mesh = rep.mesh.clone();
            mesh.nodes.clone_from(&upd.coords);
            solver
                .replace_mesh(mesh, rep.interface_nodes.clone(), &vel, None)
                .map_err(|e| perr(format!("fluid after remesh: {e}")))?;
            remeshed = true;
            tracing::info!(
                time = rep.time,
                old_min_angle = rep.old_quality.min_angle_deg,
                new_min_angle = rep.new_quality.min_angle_deg,
                elements = rep.new_elements,
                "fluid remeshed"
            );
        }
        solver
            .set_mesh_motion(&upd.coords, &upd.mesh_velocity)
            .map_err(|e| perr(format!("fluid mesh motion: {e}")))?;
        Ok(MeshMoveReport {
            remeshed,
            fallback: upd.fallback.is_some(),
        })
    }
    fn accept(&mut self, _dt: f64) -> Result<(), ParticipantError> {
        self.accept_step()
            .map_err(|e| perr(format!("mesh motion accept: {e}")))
    }
    fn export_state(&self) -> Self::State {
        MeshMotion::export_state(self)
    }
    fn import_state(&mut self, state: Self::State) -> Result<(), String> {
        MeshMotion::import_state(self, state).map_err(|e| format!("mesh motion: {e}"))
    }
}

/// The bare harmonic extension: every outer boundary node fixed, no window, no remeshing
/// (the Turek–Hron benchmark asks for it). The solver's interface may hold more nodes than
/// the coupler's (the benchmark's cylinder after the flag): those stay at rest. Mesh velocity
/// BDF2 of the node positions; none in a steady problem.
pub struct FixedBoundaryMotion {
    extension: HarmonicExtension,
    history: PositionHistory,
    reference_coords: Vec<[f64; 2]>,
    steady: bool,
    /// Node positions of the move in progress (pushed to the history on accept).
    candidate: Option<Vec<[f64; 2]>>,
    displacement_buffer: Vec<[f64; 2]>,
}

impl FixedBoundaryMotion {
    /// The extension over `mesh` (its reference positions), steady or not.
    pub fn new(
        mesh: &fem_kernel::mesh::TriMesh,
        extension: HarmonicExtension,
        steady: bool,
    ) -> Self {
        FixedBoundaryMotion {
            extension,
            history: PositionHistory::new(mesh.nodes.clone()),
            reference_coords: mesh.nodes.clone(),
            steady,
            candidate: None,
            displacement_buffer: vec![[0.0; 2]; mesh.n_nodes()],
        }
    }
}

impl DomainMotion for FixedBoundaryMotion {
    type State = PositionHistory;
    fn move_domain(
        &mut self,
        solver: &mut FluidSolver,
        _reference_interface: &[[f64; 2]],
        dt: f64,
        displacement: &[f64],
    ) -> Result<MeshMoveReport, ParticipantError> {
        let n_body = solver.interface_nodes().len();
        let mut d = vec![[0.0; 2]; n_body];
        for (k, p) in pairs(displacement).into_iter().enumerate() {
            d[k] = p;
        }
        self.extension
            .extend(&d, &mut self.displacement_buffer)
            .map_err(|e| perr(format!("mesh motion: {e}")))?;
        let coords = displaced(&self.reference_coords, &self.displacement_buffer);
        let mut w = vec![[0.0; 2]; coords.len()];
        if !self.steady {
            self.history
                .velocity(MeshVelocityScheme::Bdf2, &coords, dt, &mut w);
        }
        solver
            .set_mesh_motion(&coords, &w)
            .map_err(|e| perr(format!("fluid mesh motion: {e}")))?;
        self.candidate = Some(coords);
        Ok(MeshMoveReport::default())
    }
    fn accept(&mut self, dt: f64) -> Result<(), ParticipantError> {
        if let Some(c) = self.candidate.take() {
            if !self.steady {
                self.history.push(c, dt);
            }
        }
        Ok(())
    }
    fn export_state(&self) -> Self::State {
        self.history.clone()
    }
    fn import_state(&mut self, state: Self::State) -> Result<(), String> {
        self.history = state;
        self.candidate = None;
        Ok(())
    }
}

/// The fluid side: solver + domain motion.
pub struct FluidSide<M: DomainMotion = MeshMotion> {
    pub solver: FluidSolver,
    pub motion: M,
    /// Reference interface coordinates (m), the coupler's interface order (= the solid's): the
    /// first nodes of the solver's interface.
    pub reference_interface: Vec<[f64; 2]>,
    /// A steady problem: every flow solve is a steady one (the window's dt only labels it).
    pub steady: bool,
    /// Forces of the last flow solve on every interface node of the solver, N/m.
    pub last_forces: Option<InterfaceForces>,
    moved_this_window: bool,
    /// The window's step (s), from `begin_window` / `move_mesh`, for `prepare`.
    window_dt: Option<f64>,
    pub remeshes: usize,
}

impl<M: DomainMotion> FluidSide<M> {
    /// A side that has moved nothing yet.
    pub fn new(solver: FluidSolver, motion: M, reference_interface: Vec<[f64; 2]>) -> Self {
        FluidSide {
            solver,
            motion,
            reference_interface,
            steady: false,
            last_forces: None,
            moved_this_window: false,
            window_dt: None,
            remeshes: 0,
        }
    }

    /// Moves the mesh; returns (remeshed, fell back: see `MeshUpdate::fallback`).
    fn move_to(&mut self, dt: f64, displacement: &[f64]) -> Result<(bool, bool), ParticipantError> {
        let rep = self.motion.move_domain(
            &mut self.solver,
            &self.reference_interface,
            dt,
            displacement,
        )?;
        if rep.remeshed {
            self.remeshes += 1;
        }
        self.moved_this_window = true;
        self.window_dt = Some(dt);
        Ok((rep.remeshed, rep.fallback))
    }
}

/// What a [`FluidSide`] exports between two windows (checkpoints, and a fluid served in
/// another process, `docs/protocol.md`).
#[derive(Serialize, Deserialize)]
pub struct FluidSideState<S = mesh_mover::MeshMotionState> {
    pub fluid: fluid_solver::FluidState,
    pub motion: S,
    /// Remeshes so far.
    pub remeshes: usize,
}

impl<M: DomainMotion> FluidSide<M> {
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
        let (st, _): (FluidSideState<M::State>, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| format!("fluid state: {e}"))?;
        self.motion.import_state(st.motion)?;
        self.solver
            .import_state(st.fluid)
            .map_err(|e| format!("fluid: {e}"))?;
        self.remeshes = st.remeshes;
        self.moved_this_window = false;
        Ok(())
    }
}

/// Adapter: [`FluidSide`] as the coupler's fluid participant.
pub struct SharedFluid<M: DomainMotion = MeshMotion>(pub Arc<Mutex<FluidSide<M>>>);

impl<M: DomainMotion + Send> FluidParticipant for SharedFluid<M> {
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
        // The solver's history moves only on accept; every domain motion restarts from the
        // accepted state at every move. Nothing to undo.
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
        // The solver's interface nodes past the coupler's (none in a scene run) are at rest.
        let n_solver = s.solver.interface_nodes().len();
        let f = if s.steady {
            s.solver
                .solve_steady(&vec![[0.0; 2]; n_solver])
                .map_err(|e| perr(format!("steady flow: {e}")))?
        } else {
            let mut v = pairs(&motion.velocity);
            v.resize(n_solver, [0.0; 2]);
            s.solver
                .solve_flow(dt, &v)
                .map_err(|e| perr(format!("flow: {e}")))?
        };
        let out = flat(&f.total()[..s.reference_interface.len()]);
        if let Some(k) = out.iter().position(|x| !x.is_finite()) {
            return Err(perr(format!(
                "fluid interface force component {k} is not finite"
            )));
        }
        s.last_forces = Some(f);
        Ok(out)
    }
    fn accept_window(&mut self) -> Result<(), ParticipantError> {
        let mut s = lock(&self.0);
        s.solver.accept_step();
        if s.moved_this_window {
            let dt = s.window_dt.unwrap_or(0.0);
            s.motion.accept(dt)?;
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
