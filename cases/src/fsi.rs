//! The concrete coupled system: meshes from the kernel's generator, the fluid-plus-electric
//! solver, the solid model, the mesh motion and the adapters to the coupler's traits.

use crate::runner::{self, RunError, RunOptions, RunSummary};
use crate::scene::Scene;

/// Builds the coupled system for `scene` and runs it with [`runner::run`].
pub fn run_scene(scene: &Scene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let _ = (scene, opts, runner::output_times);
    Err(RunError::Failed(
        "the coupled fluid-solid wiring is not built yet".into(),
    ))
}
