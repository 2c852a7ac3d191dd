//! Helpers shared by the integration tests that run shipped scenes through the `cases` library
//! (`seed_trends.rs`, `hard_cases.rs`, `alignment.rs`): load a scene, run it with the
//! per-window watch (`cases::commands::study::run_watched`) into a scratch folder with a one-line log,
//! and the health checks of issue 8's hard cases.
#![allow(dead_code)] // each test file uses its own subset

use cases::commands::study::{run_watched, StudyRun};
use cases::scene::library::by_name;
use cases::scene::Scene;
use std::path::PathBuf;

/// A shipped scene (`cases/scenes/NAME.toml`, embedded in `cases::scene::library`).
pub fn scene(name: &str) -> Scene {
    by_name(name)
        .unwrap_or_else(|| panic!("shipped scene {name} exists"))
        .parse()
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Scratch run folder `<tmp>/ekfsi-<suite>-<pid>/<name>`.
pub fn scratch_dir(suite: &str, name: &str) -> PathBuf {
    std::env::temp_dir()
        .join(format!("ekfsi-{suite}-{}", std::process::id()))
        .join(name)
}

/// Runs `s` with the watch (windows listed in `fail` are forced to fail once) and prints one
/// line: windows, failed attempts, wall time, iterations, remeshes, area drift, det J bounds
/// and the last bend / angle / speed. Panics with the run's error.
pub fn run_logged(suite: &str, label: &str, s: &Scene, fail: &[usize]) -> StudyRun {
    let t0 = std::time::Instant::now();
    let r = run_watched(s, &scratch_dir(suite, label), fail)
        .unwrap_or_else(|e| panic!("{label}: run failed: {e}"));
    let w = &r.watch;
    eprintln!(
        "{label}: {} windows ({} failed attempts), wall {:.1} s, iterations mean {:.1} max {}, \
         remeshes {}, area drift {:.2e}, min det J solid {:.3} fluid {:.3}, t_end {:.4e}: \
         up {:.4e} theta {:.4} bend {:.4} D {:.4}",
        w.windows,
        w.failed_attempts,
        t0.elapsed().as_secs_f64(),
        r.summary.mean_iterations,
        w.iterations.iter().max().copied().unwrap_or(0),
        w.remeshes,
        w.max_relative_area_change,
        w.min_solid_relative_det_j,
        w.min_fluid_relative_det_j,
        r.summary.t_end,
        r.last("up"),
        r.last("theta_deg"),
        r.last("bend"),
        r.last("stretch_D"),
    );
    r
}

/// Issue 8's stability checks: the run reached its end with every window converged (at most
/// `max_failed_attempts` attempts retried at a smaller step, fewer iterations than the limit
/// in every window), no non-finite value, no inverted solid or fluid element at any window
/// end, particle area conserved to 1e-3.
pub fn assert_healthy(label: &str, s: &Scene, r: &StudyRun, max_failed_attempts: usize) {
    let w = &r.watch;
    assert!(
        (r.summary.t_end - s.time.end).abs() <= 1e-9 * s.time.end,
        "{label}: reached t = {:e}, not the end {:e}",
        r.summary.t_end,
        s.time.end
    );
    assert!(
        w.failed_attempts <= max_failed_attempts,
        "{label}: {} failed attempts (bound {max_failed_attempts}) at dt = {:e}",
        w.failed_attempts,
        s.time.step
    );
    assert!(
        w.non_finite.is_none(),
        "{label}: non-finite {:?}",
        w.non_finite
    );
    assert!(
        w.min_solid_relative_det_j > 0.0,
        "{label}: inverted solid element, min relative det J {}",
        w.min_solid_relative_det_j
    );
    assert!(
        w.min_fluid_relative_det_j > 0.0,
        "{label}: inverted fluid element, min relative det J {}",
        w.min_fluid_relative_det_j
    );
    assert!(
        w.max_relative_area_change < 1e-3,
        "{label}: area drift {:e} ≥ 1e-3",
        w.max_relative_area_change
    );
    let max_it = w.iterations.iter().max().copied().unwrap_or(0);
    assert!(
        max_it < s.coupling.max_iterations,
        "{label}: a window used {max_it} iterations (limit {})",
        s.coupling.max_iterations
    );
}
