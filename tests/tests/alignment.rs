//! Hard case of issue 8: θ0 = 60° at 30 kV/m (seed fig. 10b: G0 = 50 Pa, ζ_p = −50 mV,
//! DEP on) through full alignment, with remeshing of the fluid mesh as the capsule turns
//! by 60°. (It used to live in `hard_cases.rs` as an `#[ignore]`d known failure: a remesh at
//! 16.25 ms built an inverted curved fluid element. On the current tree it runs through,
//! with or without the kernel's repair of elements on strongly curved interface edges —
//! measured both ways, the same 3 remeshes, fluid min relative det J 0.27 — so the remeshes
//! of this case are benign now; the bent-tip remesh failure is covered in
//! `mesh-mover/tests/bent_tip_remesh.rs`.)
//!
//! Checked after every converged window by `cases::commands::study::WatchedStepper`, and at the end:
//! * the run reaches its end time, every window converged at the configured step (no retried
//!   attempt; the runner never accepts an unconverged window), fewer iterations than the limit
//!   in every window;
//! * no non-finite value (solid displacement, velocity, area);
//! * no inverted element: smallest relative det J of the deformed solid mesh and of the
//!   moved fluid mesh > 0 at every window end;
//! * particle area conserved to 1e-3 (incompressible particle; measured drifts ~1e-11);
//! * alignment: the long axis ends within 3° of the field (θ → 0 mod 180°). The DEP torque
//!   on an insulating capsule vanishes only at θ = 0 (stable) and 90° (unstable), so the
//!   angle relaxes monotonically toward 0; the bound leaves room for the coarse mesh's
//!   offset (the capsule is bent, so θ of the long axis fluctuates by ~0.5° with the shape)
//!   while excluding a stalled rotation (θ(0) = 60°, θ stays > 10° at 20 kV/m by 10 ms);
//! * the fluid mesh was regenerated at least once (the rotation by 60° needs it), and
//!   the remeshes are printed.
//!
//! Coarse mesh (particle spacing 0.4 µm, far 8 µm). Measured on the 2-core machine:
//! dt = 2.5e-4 s to 20 ms: 80 windows, 3.5 iterations/window, 3 remeshes, θ(20 ms) = 0.26°,
//! area drift 5e-13, ≈ 6 s; the configuration that used to fail (dt = 1.25e-4 s to 30 ms):
//! 240 windows, 2.7 iterations/window, 3 remeshes, θ(30 ms) = 0.005°, area drift 5e-10,
//! ≈ 10 s. Both run in CI.

mod common;

use cases::commands::study::{quick, with_resolution, StudyRun};
use cases::scene::Scene;
use common::{assert_healthy, run_logged, scene};

/// |θ| folded to the distance from the field axis (degrees, in [0, 90]).
fn from_axis(theta_deg: f64) -> f64 {
    let t = theta_deg.rem_euclid(180.0);
    t.min(180.0 - t)
}

fn run_and_check(label: &str, s: &Scene, max_failed_attempts: usize) -> StudyRun {
    let r = run_logged("alignment", label, s, &[]);
    for (ti, th) in r.col("t").iter().zip(&r.col("theta_deg")) {
        eprintln!("  t = {:6.2} ms  theta = {th:8.3}°", ti * 1e3);
    }
    assert_healthy(label, s, &r, max_failed_attempts);
    assert!(
        from_axis(r.last("theta_deg")) < 3.0,
        "{label}: not aligned, theta = {}°",
        r.last("theta_deg")
    );
    assert!(
        r.watch.remeshes >= 1,
        "{label}: the 60° rotation needs at least one remesh"
    );
    r
}

#[test]
fn theta60_e30_through_alignment() {
    let base = scene("fig10b_e30");
    let s = with_resolution(&quick(&base, 20e-3, 1e-3), 0.4e-6, 8e-6, 2.5e-4);
    run_and_check("theta60_e30", &s, 0);
}

/// The configuration of the old `hard_cases.rs` test, which failed at 16.25 ms.
#[test]
fn theta60_e30_through_alignment_fine_step() {
    let base = scene("fig10b_e30");
    let s = with_resolution(&quick(&base, 30e-3, 1e-3), 0.4e-6, 8e-6, 1.25e-4);
    run_and_check("theta60_e30_fine_step", &s, 0);
}
