//! `ekfsi figure N`: reproduce seed figure N from the shipped scenes.

use std::path::PathBuf;

/// Runs figure `n`; returns the exit code.
pub fn figure(n: u32, out: Option<PathBuf>, force: bool, quiet: bool) -> i32 {
    let _ = (n, out, force, quiet);
    crate::cli::EXIT_FAILED
}
