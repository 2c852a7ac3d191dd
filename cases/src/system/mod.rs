//! The build of a coupled system: meshes (the kernel's generator or a Gmsh file), the fluid
//! side, the solid side, the participant links (threads here, or processes served by
//! `ekfsi serve`) and the coupler.
//!
//! | module | what it holds |
//! |---|---|
//! | [`config`] | scene → solver inputs (sizing, parameters, boundary conditions, acceleration, …) |
//! | [`gmsh`] | a scene's Gmsh mesh file: check, read into fluid + particle meshes with the interface map, write |

pub mod config;
pub mod gmsh;
pub mod prepare;

use crate::adapters::flat;
use crate::adapters::fluid::{FluidSide, SharedFluid};
use crate::adapters::solid::{SharedSolid, SolidSide};
use crate::scene::Scene;
use config::{
    acceleration, flow_bc, fluid_effects, fluid_params, interface_condition, particle_spec, sizing,
    solid_config, time_error_control,
};
use coupler::{ConvergenceCriterion, Coupler, CouplingConfig};
use fem_kernel::meshgen::{self, ChannelSpec};
use fluid_solver::{ElectricBoundaryConditions, FluidSolver, FluidSolverOptions};
use mesh_mover::{KernelRemesher, MeshMotion, MeshMotionParams, QualityPolicy, WindowMode};
use std::sync::{Arc, Mutex};
use std::time::Instant;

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
/// as in `checkpoint.bin`: [`Scene::hash`]).
pub fn scene_hash(scene: &Scene) -> u64 {
    scene.hash()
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

/// Runs going on at once in this process (`commands::batch::run_local` sets it while its
/// members run; `ekfsi bench` raises it while it times its reference fluid solve): with more
/// than one, a fluid solver built now keeps its potential and its Stokes analysis on the
/// calling thread (`FluidSolverOptions::overlap_potential` and `analyse_in_background` off).
pub static CONCURRENT_RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Whether the coupler moves the fluid mesh at every coupling iteration: implicit geometry,
/// or any geometry under time error control (which runs corrected as implicit and refuses
/// lagged, `coupler::window`).
fn mesh_moves_every_iteration(scene: &Scene) -> bool {
    scene.coupling.geometry == coupler::scheme::GeometryCoupling::Implicit
        || scene.time.tolerance.is_some()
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
        scheme: c.scheme,
        max_iterations: c.max_iterations,
        displacement_convergence: ConvergenceCriterion::relative_increment(c.relative_tolerance)
            .with_absolute(c.absolute_tolerance),
        geometry: c.geometry,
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
            crate::system::gmsh::check_scene_file(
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
            // The mesh moves at every coupling iteration (implicit geometry, or corrected
            // run as implicit under time error control): precondition with the window's
            // held factor (`FluidSolverOptions::held_factor_iterations`).
            held_factor_iterations: if mesh_moves_every_iteration(scene) {
                8
            } else {
                0
            },
            // The potential on the second core while this one factorises the Stokes
            // matrix, unless members of a batch share the cores (README "Speed", 24 Dec:
            // default bench 17.3 -> 15.5 s median wall at load <= 3, 38.0 -> 42.6 s with
            // the second core busy).
            overlap_potential: CONCURRENT_RUNS.load(std::sync::atomic::Ordering::SeqCst) <= 1,
            // The Stokes ordering and symbolic analysis on the second core while this one
            // builds the scatter map and assembles, under the same condition (README
            // "Speed": the Stokes bench's one-shot solve).
            analyse_in_background: CONCURRENT_RUNS.load(std::sync::atomic::Ordering::SeqCst) <= 1,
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
        fluid: FluidSide::new(solver, motion, reference_interface),
        solid: SolidSide::new(model, solid_mesh),
        fluid_nodes,
        solid_nodes,
        interface_nodes: iface.fluid_nodes.len(),
    })
}
