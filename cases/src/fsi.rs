//! The concrete coupled system: meshes from the kernel's generator, the fluid-plus-electric
//! solver, the solid model (or rigid body), the mesh motion, and the adapters from these
//! solvers to the coupler's participant traits.
//!
//! ```text
//! FsiStepper::step_window ─► coupler::Coupler::advance(dt)
//!     fluid thread: FluidSide  (MeshMotion.update → FluidSolver.set_mesh_motion / replace_mesh,
//!                               solve_potential, solve_flow → nodal forces)
//!     solid thread: SolidSide  (solid_solver::ParticleModel: save/restore/solve_step/accept)
//! ```
//!
//! Both sides live behind `Arc<Mutex<…>>`: the coupler's threads lock them during a window,
//! the stepper reads them between windows (boundary, mean velocity, VTU, flow pictures).
//!
//! Checkpoints (restart without replay, issue 15): a checkpoint holds the state every solver
//! exports between two windows — the fluid solver's (`FluidSolver::export_state`: mesh, BDF
//! velocity history, potential), the mesh motion's (`MeshMotion::export_state`: reference mesh,
//! window position, position history, remesh log), the solid model's
//! (`ParticleModel::export_state`: displacement, velocity, acceleration, pressure, the BDF
//! history and the held Newton tangent) — and the coupler's own checkpoint (interface history,
//! quasi-Newton history). `load_checkpoint` builds the system from the scene as a fresh run does
//! and imports those states: a resume costs the set-up, not the simulated time before the
//! checkpoint, and continues bit for bit (`cases/tests/resume.rs`).

use crate::effects::{Effect, EffectReport};
use crate::runner::{
    self, CoupledStepper, FailureKind, FrameFiles, RunError, RunOptions, RunSummary, WindowFailure,
    WindowReport,
};
use crate::scene::{
    CouplingSchemeKind, GeometryCoupling, InterfaceConditionKind, ParticleShape, Scene,
    SolidIntegrator, SolidModel,
};
use coupler::participant::{InterfaceMotion, MeshMoveReport, ParticipantError};
use coupler::{
    ConvergenceCriterion, Coupler, CouplingConfig, FluidParticipant, SchemeKind, SolidParticipant,
};
use fem_kernel::mesh::displaced;
use fem_kernel::meshgen::{self, ChannelSpec, MeshSizing, ParticleSpec};
use fluid_solver::{
    ElectricBoundaryConditions, FlowBoundaryConditions, FluidBoundaryKind, FluidEffects,
    FluidParams, FluidSolver, FluidSolverOptions, InflowProfile,
};
use mesh_mover::{KernelRemesher, MeshMotion, MeshMotionParams, QualityPolicy, WindowMode};
use serde::{Deserialize, Serialize};
use solid_solver::{
    InterfaceKinematics, MaterialModel, ParticleModel, SolidConfig, TimeIntegration,
};
use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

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

/// Scene → solver inputs, exposed for tests and the bench.
pub struct Built {
    /// The fluid side. When the fluid runs in another process (`Remotes::fluid`) this copy
    /// takes no part in the coupling: it receives the remote side's state for the outputs.
    pub fluid: Arc<Mutex<FluidSide>>,
    /// The solid side (the same remark for `Remotes::solid`).
    pub solid: Arc<Mutex<SolidSide>>,
    pub coupler: Coupler,
    /// Which participants run in another process: (fluid, solid).
    pub remote: (bool, bool),
    pub fluid_nodes: usize,
    pub solid_nodes: usize,
    pub interface_nodes: usize,
    pub build_seconds: f64,
}

/// Mesh sizing of a scene.
pub fn sizing(scene: &Scene) -> MeshSizing {
    MeshSizing {
        h_interface: scene.particle_spacing(),
        h_far: scene.far_spacing().max(scene.particle_spacing()),
        growth: 0.15,
    }
}

fn particle_spec(scene: &Scene) -> ParticleSpec {
    let p = &scene.particle;
    let shape = match p.shape {
        ParticleShape::Capsule => meshgen::ParticleShape::Capsule {
            length: p.length.unwrap_or(0.0),
            radius: p.radius.unwrap_or(0.0),
        },
        ParticleShape::Circle => meshgen::ParticleShape::Circle {
            radius: p.radius.unwrap_or(0.0),
        },
        ParticleShape::Ellipse => meshgen::ParticleShape::Ellipse {
            semi_axes: p.semi_axes.unwrap_or([0.0, 0.0]),
        },
    };
    ParticleSpec {
        shape,
        centre: p.centre,
        angle: p.angle_deg.to_radians(),
    }
}

/// Fluid parameters of a scene (SI).
pub fn fluid_params(scene: &Scene) -> FluidParams {
    let r = EffectReport::new(scene);
    FluidParams {
        density: scene.fluid.density,
        viscosity: scene.fluid.viscosity,
        permittivity: scene.fluid.permittivity,
        zeta_particle: scene.electrokinetics.zeta_particle,
        zeta_wall: scene.electrokinetics.zeta_wall,
        length_scale: scene.particle_radius(),
        velocity_scale: if r.solver_velocity_scale > 0.0 {
            r.solver_velocity_scale
        } else {
            1e-4
        },
    }
}

/// Fluid effects of a scene.
pub fn fluid_effects(scene: &Scene) -> FluidEffects {
    let fx = scene.effect_set();
    FluidEffects {
        electric: fx.has(Effect::Electric),
        electrophoresis: fx.has(Effect::Electrophoresis),
        electroosmosis: fx.has(Effect::Electroosmosis),
        dep: fx.has(Effect::Dep),
        fluid_inertia: fx.has(Effect::FluidInertia),
        convection: fx.has(Effect::Convection),
        shear_flow: fx.has(Effect::ShearFlow),
        pressure_flow: fx.has(Effect::PressureFlow),
    }
}

/// Flow boundary conditions of a scene.
pub fn flow_bc(scene: &Scene) -> FlowBoundaryConditions {
    let fx = scene.effect_set();
    let mut bc = FlowBoundaryConditions::seed_channel();
    if fx.has(Effect::ShearFlow) {
        let u = scene.flow.wall_speed.unwrap_or(0.0);
        bc = bc
            .with(
                "wall_top",
                FluidBoundaryKind::MovingWall { velocity: [u, 0.0] },
            )
            .with(
                "wall_bottom",
                FluidBoundaryKind::MovingWall {
                    velocity: [-u, 0.0],
                },
            );
    }
    if fx.has(Effect::PressureFlow) {
        if let Some(u) = scene.flow.mean_inflow_velocity {
            bc = bc.with(
                "inlet",
                FluidBoundaryKind::Inflow(InflowProfile::Parabolic {
                    max_velocity: 1.5 * u,
                }),
            );
        } else if let Some(dp) = scene.flow.pressure_drop {
            bc = bc.with("inlet", FluidBoundaryKind::NormalFlow { pressure: dp });
        }
    }
    bc
}

/// The solid's Newton tolerance (relative to its load, see
/// [`solid_solver::NewtonSettings::rel_tol`]) tied to the coupling tolerance:
/// `10⁻⁴ × coupling.relative_tolerance`, within [1e-10, 1e-6].
///
/// The coupling residual is a displacement measured against the window increment; the solid's
/// displacement error after Newton is about its residual through the step operator, and the
/// response of that operator to the whole load is at most of the order of the window increment.
/// So a solid solved to 10⁻⁴ of the coupling tolerance changes the converged interface by
/// ≲ 10⁻⁴ of what the coupling accepts, while the outer convergence check stays on the true
/// (evaluated) residual. Measured on fig. 7b (dt = 2e-4 s, 20 windows, 91 solid solves;
/// coupling 1e-4 → solid 1e-8 instead of the solver's default 1e-10): chord steps per solve
/// 5.5 → 4.2 (7.8 before the slow-chord refactorisation rule), same iterations per window,
/// same centroid and mean velocity to 5 digits. 10⁻³ (solid 1e-7, 3.7 chord steps) also worked
/// there, but the G0 = 12.5 Pa / 30 kV/m hard case, which is sensitive to any perturbation
/// near t = 1.7 ms, then accepted a state with an inverted solid element.
pub fn solid_newton_tolerance(scene: &Scene) -> f64 {
    (1e-4 * scene.coupling.relative_tolerance).clamp(1e-10, 1e-6)
}

fn solid_config(scene: &Scene) -> SolidConfig {
    let s = &scene.solid;
    let g = s.shear_modulus.unwrap_or(0.0);
    let material = match s.model {
        SolidModel::NeoHookean => MaterialModel::NeoHookean { shear_modulus: g },
        SolidModel::NeoHookeanNearlyIncompressible => {
            MaterialModel::NeoHookeanNearlyIncompressible {
                shear_modulus: g,
                bulk_modulus: s.bulk_modulus.unwrap_or(0.0),
            }
        }
        SolidModel::NeoHookeanStabilized => MaterialModel::NeoHookeanStabilized {
            shear_modulus: g,
            jacobian_penalty: s.jacobian_penalty.unwrap_or(10.0 * g),
        },
        SolidModel::Svk => MaterialModel::StVenantKirchhoff {
            shear_modulus: g,
            poisson_ratio: s.poisson_ratio.unwrap_or(0.0),
        },
        SolidModel::Linear => MaterialModel::LinearElastic {
            shear_modulus: g,
            poisson_ratio: s.poisson_ratio.unwrap_or(0.0),
        },
        SolidModel::Rigid => MaterialModel::Rigid,
    };
    let mut c = SolidConfig::free_particle(material, s.density);
    c.newton.rel_tol = solid_newton_tolerance(scene);
    c.time_integration = solid_time_integration(scene);
    c
}

/// The solid's time integrator of a scene: quasi-static without the "solid_inertia" effect
/// (scene validation admits that only under the Robin–Neumann interface condition), else
/// `solid.integrator`.
pub fn solid_time_integration(scene: &Scene) -> TimeIntegration {
    if !scene.effect_set().has(Effect::SolidInertia) {
        return TimeIntegration::QuasiStatic;
    }
    match scene.solid.integrator {
        SolidIntegrator::Bdf2 => TimeIntegration::Bdf2,
        SolidIntegrator::Newmark => TimeIntegration::NewmarkAverageAcceleration,
    }
}

/// The coupler's interface condition of a scene (Robin damping α₀ from
/// [`Scene::robin_coefficient`]).
pub fn interface_condition(scene: &Scene) -> coupler::InterfaceCondition {
    match scene.coupling.interface_condition {
        InterfaceConditionKind::DirichletNeumann => coupler::InterfaceCondition::DirichletNeumann,
        InterfaceConditionKind::RobinNeumann => coupler::InterfaceCondition::RobinNeumann {
            damping: coupler::InterfaceDamping::PerArea(scene.robin_coefficient()),
        },
    }
}

/// The acceleration a scene asks for (public so that studies can swap accelerations on one
/// built system with [`coupler::Coupler::replace_acceleration`]); the name → type mapping is
/// the coupler's ([`coupler::AccelerationChoice::build`]).
pub fn acceleration(scene: &Scene, reference: Vec<f64>) -> Box<dyn coupler::Acceleration> {
    use coupler::AccelerationChoice;
    let c = &scene.coupling;
    let mut choice = c
        .acceleration
        .defaults()
        .with_initial_relaxation(c.initial_relaxation);
    match &mut choice {
        AccelerationChoice::IqnIls(cfg) => {
            let (unlearned, rigid) = iqn_ils_unlearned_relaxation(scene);
            cfg.max_used_iterations = c.max_used_iterations;
            cfg.time_windows_reused = c.time_windows_reused;
            cfg.filter_limit = c.filter_limit;
            cfg.unlearned_relaxation = unlearned;
            cfg.rigid_mode_relaxation = rigid;
        }
        AccelerationChoice::RigidModes(cfg) => {
            cfg.initial_relaxation = c.initial_relaxation.max(0.1);
        }
        _ => {}
    }
    choice.build(reference)
}

/// The unlearned IQN-ILS step of a scene (on the whole complement, and on the rigid modes
/// when they get their own): from the deformation modes' Dirichlet–Neumann gain μ/(G0·dt),
/// the viscous relaxation time of the soft capsule over the window. Under Dirichlet–Neumann,
/// when that gain is ≤ 0.5 only the rigid modes (gain ≈ dt·ξ/M) need a small factor:
/// (0.5, 0.05); else 0.1 on everything. Under Robin–Neumann the damping already makes the
/// plain iteration contract on the rigid and long-wave modes, so no rigid-mode split: 0.5
/// while the gain is ≤ 2, else 0.1. The measurements behind these thresholds are in the
/// header of `cases/examples/coupling_probe.rs`.
pub fn iqn_ils_unlearned_relaxation(scene: &Scene) -> (f64, Option<f64>) {
    let deformation_gain = match (scene.solid.model.is_deformable(), scene.solid.shear_modulus) {
        (true, Some(g)) if g > 0.0 => scene.fluid.viscosity / (g * scene.time.step),
        _ => f64::INFINITY,
    };
    let robin = scene.coupling.interface_condition == InterfaceConditionKind::RobinNeumann;
    match (robin, deformation_gain) {
        (true, g) if g <= 2.0 => (0.5, None),
        (true, _) => (0.1, None),
        (false, g) if g <= 0.5 => (0.5, Some(0.05)),
        (false, _) => (0.1, None),
    }
}

/// Participants in other processes (`ekfsi serve`), connected and past the handshake
/// ([`connect_remotes`]); `None`: that side runs on a thread of this process.
#[derive(Default)]
pub struct Remotes {
    pub fluid: Option<coupler::ParticipantLink>,
    pub solid: Option<coupler::ParticipantLink>,
}

/// How long `ekfsi run` waits for one reply of a participant in another process before it
/// declares it lost (s); `ekfsi run --peer-timeout` overrides.
pub const DEFAULT_PEER_TIMEOUT_S: f64 = 600.0;

/// The hash a participant process and the coupler compare in their handshake (the scene's,
/// as in `checkpoint.bin`).
pub fn scene_hash(scene: &Scene) -> u64 {
    crate::checkpoint::scene_hash(&scene.to_toml())
}

/// Connects to the participant processes at `fluid_at` / `solid_at` ("host:port", served by
/// `ekfsi serve fluid|solid` with the same scene). A wrong address, a peer of another protocol
/// version or scene is one line (bad input: exit code 2, before the run folder is touched).
pub fn connect_remotes(
    scene: &Scene,
    fluid_at: Option<&str>,
    solid_at: Option<&str>,
    peer_timeout_s: f64,
) -> Result<Remotes, String> {
    use coupler::transport::{connect_participant, Role};
    let hash = scene_hash(scene);
    let reply = (peer_timeout_s > 0.0).then(|| std::time::Duration::from_secs_f64(peer_timeout_s));
    let connect = std::time::Duration::from_secs(10);
    let one = |addr: Option<&str>, role| -> Result<Option<coupler::ParticipantLink>, String> {
        addr.map(|a| {
            let l =
                connect_participant(a, role, hash, connect, reply).map_err(|e| e.to_string())?;
            tracing::info!(peer = %a, role = role.name(), "participant process connected");
            Ok(l)
        })
        .transpose()
    };
    Ok(Remotes {
        fluid: one(fluid_at, Role::Fluid)?,
        solid: one(solid_at, Role::Solid)?,
    })
}

/// Both sides of a scene, not yet coupled.
pub struct Sides {
    pub fluid: FluidSide,
    pub solid: SolidSide,
    pub fluid_nodes: usize,
    pub solid_nodes: usize,
    pub interface_nodes: usize,
}

/// Builds meshes, solvers, mesh motion and the coupler for `scene`.
pub fn build(scene: &Scene) -> Result<Built, String> {
    build_with(scene, Remotes::default())
}

/// [`build`] with some participants in other processes.
pub fn build_with(scene: &Scene, remotes: Remotes) -> Result<Built, String> {
    let t0 = Instant::now();
    let sides = build_sides(scene)?;
    let reference_interface = sides.fluid.reference_interface.clone();
    let (fluid_nodes, solid_nodes, interface_nodes) =
        (sides.fluid_nodes, sides.solid_nodes, sides.interface_nodes);
    let fluid = Arc::new(Mutex::new(sides.fluid));
    let solid = Arc::new(Mutex::new(sides.solid));
    let c = &scene.coupling;
    let config = CouplingConfig {
        scheme: match c.scheme {
            CouplingSchemeKind::SerialImplicit => SchemeKind::SerialImplicit,
            CouplingSchemeKind::ParallelImplicit => SchemeKind::ParallelImplicit,
            CouplingSchemeKind::Explicit => SchemeKind::Explicit,
        },
        max_iterations: c.max_iterations,
        displacement_convergence: ConvergenceCriterion::relative_increment(c.relative_tolerance)
            .with_absolute(c.absolute_tolerance),
        geometry: match c.geometry {
            GeometryCoupling::Lagged => coupler::GeometryCoupling::Lagged,
            GeometryCoupling::Implicit => coupler::GeometryCoupling::Implicit,
            GeometryCoupling::Corrected => coupler::GeometryCoupling::Corrected,
        },
        interface_condition: interface_condition(scene),
        time_error: time_error_control(scene),
        ..Default::default()
    };
    let remote = (remotes.fluid.is_some(), remotes.solid.is_some());
    let fl = match remotes.fluid {
        Some(l) => l,
        None => coupler::transport::ParticipantLink::spawn_fluid(SharedFluid(fluid.clone())),
    };
    let sl = match remotes.solid {
        Some(l) => l,
        None => coupler::transport::ParticipantLink::spawn_solid(SharedSolid(solid.clone())),
    };
    let acc = acceleration(scene, flat(&reference_interface));
    let coupler = Coupler::new(config, fl, sl, acc).map_err(|e| format!("coupler: {e}"))?;
    Ok(Built {
        fluid,
        solid,
        coupler,
        remote,
        fluid_nodes,
        solid_nodes,
        interface_nodes,
        build_seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Builds meshes, the fluid side (solver and mesh motion) and the solid side of `scene`.
pub fn build_sides(scene: &Scene) -> Result<Sides, String> {
    let sz = sizing(scene);
    let meshes = match &scene.mesh.file {
        Some(file) => {
            crate::gmsh::check_scene_file(
                file,
                scene.channel.length,
                scene.channel.height,
                scene.particle.centre,
            )
            .map_err(|e| format!("mesh.file: {e}"))?
            .meshes
        }
        None => {
            let channel = ChannelSpec::centred(scene.channel.length, scene.channel.height);
            let spec = particle_spec(scene);
            meshgen::mesh_channel_with_particle(&channel, Some(&spec), &sz, scene.mesh.symmetric)
                .map_err(|e| format!("mesh generation: {e}"))?
        }
    };
    let solid_mesh = meshes
        .solid
        .clone()
        .ok_or("mesh generation returned no particle mesh")?;
    let iface = meshes.interface.clone();
    let reference_interface: Vec<[f64; 2]> = iface
        .solid_nodes
        .iter()
        .map(|&n| solid_mesh.nodes[n])
        .collect();
    let e_field = scene.field_strength();
    let fx = fluid_effects(scene);
    let electric = if fx.needs_potential() {
        Some(ElectricBoundaryConditions::inlet_outlet(
            e_field * scene.channel.length,
        ))
    } else {
        None
    };
    let fluid_nodes = meshes.fluid.n_nodes();
    let solver = FluidSolver::new(
        meshes.fluid.clone(),
        iface.fluid_nodes.clone(),
        fluid_params(scene),
        fx,
        flow_bc(scene),
        electric,
        FluidSolverOptions {
            // The mesh mover's mesh velocity and the solid's interface velocity start so.
            bdf_start_steps: fem_kernel::bdf::INTERFACE_START_STEPS,
            ..Default::default()
        },
    )
    .map_err(|e| format!("fluid solver: {e}"))?;
    let mparams = MeshMotionParams {
        window: if scene.mesh.follow_particle {
            WindowMode::FollowParticle
        } else {
            WindowMode::Fixed
        },
        quality: QualityPolicy {
            min_relative_det_j: scene.mesh.remesh_min_quality,
            ..Default::default()
        },
        ..Default::default()
    };
    let motion = MeshMotion::new(
        meshes.fluid,
        iface.fluid_nodes.clone(),
        mparams,
        Some(Box::new(if scene.mesh.symmetric {
            KernelRemesher::mirror_symmetric(sz)
        } else {
            KernelRemesher::new(sz)
        })),
    )
    .map_err(|e| format!("mesh motion: {e}"))?;
    let sc = solid_config(scene);
    let solid_nodes = solid_mesh.n_nodes();
    let model = solid_solver::build_solid(solid_mesh.clone(), iface.solid_nodes.clone(), sc)
        .map_err(|e| format!("solid: {e}"))?;
    Ok(Sides {
        fluid: FluidSide {
            solver,
            motion,
            reference_interface,
            moved_this_window: false,
            window_dt: None,
            remeshes: 0,
        },
        solid: SolidSide::new(model, solid_mesh),
        fluid_nodes,
        solid_nodes,
        interface_nodes: iface.fluid_nodes.len(),
    })
}

/// The coupler's window-size control from `time.tolerance` (`None`: fixed step). The solid
/// and fluid integrators are second order (BDF2; Newmark average acceleration).
pub fn time_error_control(scene: &Scene) -> Option<coupler::TimeErrorControl> {
    let t = &scene.time;
    t.tolerance
        .map(|tol| coupler::TimeErrorControl::new(tol, 2, t.min_step(), t.max_step()))
}

/// How the runner may treat a coupler error: a lost participant process stops the run with a
/// checkpoint of the last window boundary.
pub fn window_failure(e: coupler::CouplingError) -> WindowFailure {
    let kind = match &e {
        coupler::CouplingError::StepRejected { retry_dt, .. } => FailureKind::Rejected {
            retry_dt: *retry_dt,
        },
        coupler::CouplingError::Config(_) | coupler::CouplingError::Checkpoint(_) => {
            FailureKind::Fatal
        }
        coupler::CouplingError::PeerLost { .. } => FailureKind::PeerLost,
        _ => FailureKind::RetrySmaller,
    };
    WindowFailure {
        reason: e.to_string(),
        kind,
    }
}

/// The stepper's part of `checkpoint.bin` (see the module docs): each side's exported state
/// as bytes ([`FluidSide::export_bytes`], [`SolidSide::export_bytes`]).
#[derive(Serialize, Deserialize)]
struct FsiCheckpoint {
    /// The coupler's own checkpoint at the end of the last window.
    coupler: Vec<u8>,
    fluid: Vec<u8>,
    solid: Vec<u8>,
}

/// The stepper part of a checkpoint (`runner::checkpoint_stepper_bytes`) with its wall-clock
/// fields zeroed (the mesh motion's stage times and the seconds of each remesh in its log):
/// equal for two runs that computed the same states (`cases/tests/serve.rs`).
pub fn checkpoint_without_wall_clock(stepper: &[u8]) -> Result<Vec<u8>, String> {
    let cfg = bincode::config::standard();
    let (mut ck, _): (FsiCheckpoint, usize) =
        bincode::serde::decode_from_slice(stepper, cfg).map_err(|e| format!("checkpoint: {e}"))?;
    let (mut fluid, _): (FluidSideState, usize) = bincode::serde::decode_from_slice(&ck.fluid, cfg)
        .map_err(|e| format!("fluid state: {e}"))?;
    fluid.motion.timings = Default::default();
    for r in &mut fluid.motion.reports {
        r.seconds = 0.0;
    }
    ck.fluid = bincode::serde::encode_to_vec(&fluid, cfg).map_err(|e| e.to_string())?;
    bincode::serde::encode_to_vec(&ck, cfg).map_err(|e| e.to_string())
}

/// The coupled system as a [`CoupledStepper`].
pub struct FsiStepper {
    pub built: Built,
    vtu: bool,
    /// With a participant in another process: the states at the last window boundary.
    remote: Option<RemoteStates>,
}

/// The states of both sides at the last window boundary, fetched through the coupler after
/// every accepted window when a participant runs in another process: a checkpoint (also the
/// one written when that peer is lost mid-window) never needs a peer that may be gone, and the
/// local copy of a remote side gets the remote state before outputs read it.
struct RemoteStates {
    /// `FsiCheckpoint` bytes.
    boundary: Vec<u8>,
    fluid: Vec<u8>,
    solid: Vec<u8>,
    /// The local copy of a remote side is behind `fluid` / `solid`.
    stale: [std::sync::atomic::AtomicBool; 2],
}

impl FsiStepper {
    pub fn new(scene: &Scene) -> Result<Self, String> {
        Self::with_remotes(scene, Remotes::default())
    }

    /// With some participants in other processes ([`connect_remotes`]).
    pub fn with_remotes(scene: &Scene, remotes: Remotes) -> Result<Self, String> {
        let any = remotes.fluid.is_some() || remotes.solid.is_some();
        let mut st = FsiStepper {
            built: build_with(scene, remotes)?,
            vtu: scene.output.vtu,
            remote: None,
        };
        if any {
            st.fetch_boundary().map_err(|e| e.to_string())?;
        }
        Ok(st)
    }

    /// Fetches both sides' states through the coupler (remote mode, at a window boundary).
    fn fetch_boundary(&mut self) -> Result<(), coupler::CouplingError> {
        let (fluid, solid) = self.built.coupler.export_participant_states()?;
        self.set_boundary(fluid, solid);
        Ok(())
    }

    fn set_boundary(&mut self, fluid: Vec<u8>, solid: Vec<u8>) {
        let ck = FsiCheckpoint {
            coupler: self.built.coupler.checkpoint().to_bytes(),
            fluid,
            solid,
        };
        let boundary = bincode::serde::encode_to_vec(&ck, bincode::config::standard())
            .expect("in-memory encoding cannot fail");
        let (rf, rs) = self.built.remote;
        self.remote = Some(RemoteStates {
            boundary,
            fluid: ck.fluid,
            solid: ck.solid,
            stale: [rf.into(), rs.into()],
        });
    }

    /// Brings the local copy of a remote side up to the last boundary (before outputs).
    fn sync_local_copies(&self) -> Result<(), String> {
        use std::sync::atomic::Ordering::SeqCst;
        let Some(r) = &self.remote else {
            return Ok(());
        };
        if r.stale[0].swap(false, SeqCst) {
            lock(&self.built.fluid).import_bytes(&r.fluid)?;
        }
        if r.stale[1].swap(false, SeqCst) {
            lock(&self.built.solid).import_bytes(&r.solid)?;
        }
        Ok(())
    }

    fn sync_or_warn(&self) {
        if let Err(e) = self.sync_local_copies() {
            tracing::error!("remote participant state for the outputs: {e}");
        }
    }
}

impl CoupledStepper for FsiStepper {
    fn step_window(&mut self, _t: f64, dt: f64) -> Result<WindowReport, WindowFailure> {
        let rep = self.built.coupler.advance(dt).map_err(window_failure)?;
        if self.remote.is_some() {
            self.fetch_boundary().map_err(window_failure)?;
        }
        Ok(rep)
    }

    fn particle_boundary(&self) -> Vec<[f64; 2]> {
        self.sync_or_warn();
        let s = lock(&self.built.solid);
        let d = s.model.displacement();
        let nodes = s.model.interface_nodes().to_vec();
        s.model
            .reference_interface_coords()
            .iter()
            .zip(&nodes)
            .map(|(x, &n)| [x[0] + d[n][0], x[1] + d[n][1]])
            .collect()
    }

    fn mean_velocity(&self) -> [f64; 2] {
        self.sync_or_warn();
        lock(&self.built.solid).model.mean_velocity()
    }

    fn save_checkpoint(&self) -> Result<Vec<u8>, String> {
        if let Some(r) = &self.remote {
            return Ok(r.boundary.clone());
        }
        let ck = FsiCheckpoint {
            coupler: self.built.coupler.checkpoint().to_bytes(),
            fluid: lock(&self.built.fluid).export_bytes()?,
            solid: lock(&self.built.solid).export_bytes()?,
        };
        bincode::serde::encode_to_vec(&ck, bincode::config::standard()).map_err(|e| e.to_string())
    }

    fn load_checkpoint(&mut self, bytes: &[u8]) -> Result<(), String> {
        let (ck, _): (FsiCheckpoint, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| format!("checkpoint: {e}"))?;
        let t0 = Instant::now();
        if self.remote.is_some() {
            // Through the links: a participant in another process imports its own.
            self.built
                .coupler
                .import_participant_states(&ck.fluid, &ck.solid)
                .map_err(|e| format!("checkpoint: {e}"))?;
        } else {
            lock(&self.built.fluid)
                .import_bytes(&ck.fluid)
                .map_err(|e| format!("checkpoint: {e}"))?;
            lock(&self.built.solid)
                .import_bytes(&ck.solid)
                .map_err(|e| format!("checkpoint: {e}"))?;
        }
        let stored = coupler::CouplerCheckpoint::from_bytes(&ck.coupler)
            .map_err(|e| format!("checkpoint: {e}"))?;
        self.built
            .coupler
            .restore_checkpoint(&stored)
            .map_err(|e| format!("checkpoint: coupler: {e}"))?;
        tracing::info!(
            window = stored.window,
            t = stored.time,
            seconds = t0.elapsed().as_secs_f64(),
            "participant states imported (no replay)"
        );
        if self.remote.is_some() {
            self.set_boundary(ck.fluid, ck.solid);
        }
        Ok(())
    }

    fn write_frame(&self, dir: &Path, index: usize) -> Result<FrameFiles, String> {
        if !self.vtu {
            return Ok(FrameFiles { files: Vec::new() });
        }
        self.sync_local_copies()?;
        crate::vtu::write_frames(self, dir, index)
    }

    fn electric_picture(
        &mut self,
        path: &Path,
        title: &str,
        window: [f64; 4],
    ) -> Result<bool, String> {
        self.sync_local_copies()?;
        let boundary = self.particle_boundary();
        let mut f = lock(&self.built.fluid);
        let Some(e) = f.solver.electric_field_magnitude() else {
            return Ok(false);
        };
        let arrows: Vec<([f64; 2], [f64; 2])> = if f.solver.effects().dep {
            let forces = f
                .solver
                .electric_interface_forces()
                .map_err(|e| format!("DEP forces: {e}"))?;
            let nodes = f.solver.interface_nodes().to_vec();
            let mesh = f.solver.mesh();
            // Every fourth interface node: the arrows stay readable.
            nodes
                .iter()
                .zip(&forces)
                .step_by(4)
                .map(|(&n, g)| (mesh.nodes[n], *g))
                .collect()
        } else {
            Vec::new()
        };
        crate::plots::scalar_field_picture_nodal(
            path,
            title,
            "|E| (V/m)",
            "colour: |E|; arrows: Maxwell (DEP) nodal forces on the particle",
            window,
            f.solver.mesh(),
            &e,
            &boundary,
            &arrows,
        )?;
        Ok(true)
    }

    fn flow_picture(&mut self, path: &Path, title: &str, window: [f64; 4]) -> Result<bool, String> {
        let boundary = self.particle_boundary();
        let f = lock(&self.built.fluid);
        crate::plots::flow_field_picture_nodal(
            path,
            title,
            window,
            f.solver.mesh(),
            &f.solver.velocity(),
            &boundary,
        )?;
        Ok(true)
    }

    fn fluid_velocity_at(&mut self, x: [f64; 2]) -> Option<[f64; 2]> {
        self.sync_or_warn();
        lock(&self.built.fluid).solver.velocity_at(x)
    }
}

/// Builds the coupled system for `scene` and runs it with [`runner::run`].
pub fn run_scene(scene: &Scene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    run_scene_with(scene, opts, Remotes::default())
}

/// [`run_scene`] with participants in other processes ([`connect_remotes`]).
pub fn run_scene_with(
    scene: &Scene,
    opts: &RunOptions,
    remotes: Remotes,
) -> Result<RunSummary, RunError> {
    crate::output::check_folder(&opts.out, opts.mode).map_err(RunError::Input)?;
    if let Some(file) = &scene.mesh.file {
        // Bad files are input errors (exit code 2), found before anything runs.
        crate::gmsh::check_scene_file(
            file,
            scene.channel.length,
            scene.channel.height,
            scene.particle.centre,
        )
        .map_err(|e| RunError::Input(format!("`mesh.file`: {e}")))?;
    }
    let mut stepper = FsiStepper::with_remotes(scene, remotes).map_err(RunError::Failed)?;
    {
        let b = &stepper.built;
        tracing::info!(
            fluid_nodes = b.fluid_nodes,
            solid_nodes = b.solid_nodes,
            interface_nodes = b.interface_nodes,
            seconds = b.build_seconds,
            "coupled system built"
        );
    }
    runner::run(scene, &mut stepper, opts)
}
