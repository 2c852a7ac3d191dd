//! `ekfsi bench`: the default scene's cost.

use crate::scene::Scene;

/// Runs the benchmark; returns the exit code.
pub fn bench(scene: Scene, end: Option<f64>) -> i32 {
    let _ = (scene, end);
    eprintln!("error: bench needs the coupled wiring");
    crate::cli::EXIT_FAILED
}
