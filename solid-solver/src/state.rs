//! The state of a particle model between two windows, for checkpoints (restart without
//! replay): [`crate::ParticleModel::export_state`] and `import_state`.
//!
//! Stored per model: the accepted state (displacement, velocity, acceleration, pressure, the
//! external load, time) and the history the next step reads (the last increment of the
//! predictor, the trial state), and for the hyperelastic solid the Newton tangent whose
//! factors later chord steps reuse, with the refinement steps its solver verified, so that an
//! import refactorises the same matrix and continues bit for bit. Nondimensional values as the
//! models hold them.

use serde::{Deserialize, Serialize};

/// One model's state (see the module docs).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum SolidModelState {
    /// [`crate::RigidBody`].
    Rigid(crate::rigid::state::RigidBodyState),
    /// [`crate::HyperelasticSolid`].
    Hyperelastic(Box<crate::hyperelastic::state::HyperelasticState>),
}
