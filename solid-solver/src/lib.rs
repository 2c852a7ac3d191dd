//! `solid-solver`: the particle models of ekfsi (issue 4; docs/model.md §6; seed eqs. 9–12).
//!
//! | module | what it holds |
//! |---|---|
//! | [`material`] | constitutive laws at a quadrature point (`P`, `∂P/∂F`): neo-Hookean (incompressible / Jacobian-penalty stabilised / nearly incompressible), St. Venant–Kirchhoff, linear |
//! | [`kinematics`] | [`TimeIntegration`]: BDF2 (default), Newmark, quasi-static; the one place that turns an end-of-step displacement into velocity and acceleration |
//! | [`hyperelastic`] | [`HyperelasticSolid`]: P2 (–P1 mixed) total-Lagrangian assembler, Newton + line search, loads |
//! | [`rigid`] | [`RigidBody`]: 3-DOF participant with the same interface |
//! | [`participant`] | the [`ParticleModel`] trait, [`InterfaceKinematics`], [`SolidError`] |
//! | [`bench`] | Newton-iteration cost table ([`bench::newton_table`], for `benches/newton.rs` and `ekfsi bench`) |
//! | [`config`] | [`SolidConfig`], [`MaterialModel`], [`TimeIntegration`], supports, tractions |
//!
//! Units at this crate's boundary are SI: m, s, kg/m³, Pa, N/m per unit depth
//! for nodal forces. A scene switches models by changing
//! [`SolidConfig::material`]: [`build_solid`] returns the right participant.

pub mod bench;
pub mod config;
pub mod hyperelastic;
pub mod kinematics;
pub mod material;
pub mod participant;
pub mod rigid;
pub mod state;

pub use config::{
    EdgeTraction, MaterialModel, NewtonSettings, SolidConfig, Support, TimeIntegration,
};
pub use hyperelastic::{HyperelasticSolid, StepStats};
pub use participant::{InterfaceKinematics, ParticleModel, SolidError};
pub use rigid::RigidBody;
pub use state::SolidModelState;

use fem_kernel::mesh::TriMesh;

/// The participant for `config.material`: a [`RigidBody`] for `Rigid`, else a
/// [`HyperelasticSolid`]. `interface_nodes` are solid node indices in interface
/// order (counter-clockwise, docs/architecture.md, "The interface contract").
pub fn build_solid(
    mesh: TriMesh,
    interface_nodes: Vec<usize>,
    config: SolidConfig,
) -> Result<Box<dyn ParticleModel>, SolidError> {
    Ok(match config.material {
        MaterialModel::Rigid => Box::new(RigidBody::new(mesh, interface_nodes, &config)?),
        _ => Box::new(HyperelasticSolid::new(mesh, interface_nodes, config)?),
    })
}
