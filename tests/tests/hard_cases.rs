//! Hard cases stay stable (issue 8): each runs through the `cases` library to its end and is
//! checked after every converged window by `cases::study::WatchedStepper`:
//! * the run reaches its end time with every window converged at the configured step: no
//!   attempt is retried (the runner never accepts an unconverged window and would retry a failed
//!   attempt at dt/2; the forced-failure test asserts exactly its two forced retries);
//! * no non-finite value (solid displacement, velocity, area; the runner also refuses
//!   non-finite series values);
//! * no inverted element: the smallest relative det J of the deformed solid mesh and of the
//!   moved fluid mesh stays > 0 at every window end;
//! * particle area conserved to 1e-3 (the particle is incompressible, J = 1 is imposed by the
//!   mixed u–p form; measured drifts are ~1e-11, the 1e-3 bound is the issue's).
//!
//! Coarse meshes (particle spacing 0.4 µm, far 8 µm) keep the file within ~2 minutes.

mod common;

use cases::scene::Scene;
use cases::study::{quick, with_resolution, StudyRun};
use common::{assert_healthy, scene};

fn coarse(s: &Scene, end: f64, step: f64) -> Scene {
    with_resolution(&quick(s, end, end.min(1e-3)), 0.4e-6, 8e-6, step)
}

fn run(label: &str, s: &Scene, fail: &[usize]) -> StudyRun {
    common::run_logged("hard", label, s, fail)
}

// The softest seed particle (G0 = 12.5 Pa, fig. 7a) in the strongest seed field (30 kV/m),
// θ0 = 90°, DEP on, 3 ms at dt = 6.25e-5 s (48 windows; the Maxwell stress is 0.64 Pa against
// G0 = 12.5 Pa, the capsule curls fastest here), with the strong-field scenes' formulation: the
// fig. 8b scene (`neo_hookean_stabilized`, κ_s = 10 G0, geometry = "implicit") at G0 = 12.5 Pa.
//
// Why not fig. 7a's plain `neo_hookean` (measured with BDF2, this mesh and step, 2-core
// machine): the pointwise J of the P2/P1 element drifts to [0.29, 1.55] by 0.94 ms at the caps
// while the weak (P1) constraint holds, and the tip element folds at 0.94 ms with lagged and at
// 1.22 ms with implicit geometry (every dt down to dt/4): the element mode of
// `solid-solver/tests/surface_wrinkling.rs`. With κ_s = 10 G0 J stays in [0.97, 1.06] and the
// run passes with lagged or implicit geometry; the scene's implicit geometry is what 0.15 µm
// needs (lagged grows a node-scale surface wave at the cap there, README "Strong fields").
#[test]
fn softest_particle_strongest_field() {
    let mut s = coarse(&scene("fig8b_e30"), 3e-3, 6.25e-5);
    s.solid.shear_modulus = Some(12.5);
    s.solid.jacobian_penalty = Some(125.0);
    let r = run("g12.5_e30", &s, &[]);
    assert_healthy("g12.5_e30", &s, &r, 0);
    assert!(
        r.last("bend") > 0.0,
        "curls into a C opening toward the motion"
    );
}

// The same case at three steps and on two meshes (issue 13: "passes at 3 values of dt and on 2
// meshes"): dt = 1.25e-4, 6.25e-5 (above) and 3.125e-5 s at 0.4 µm, and dt = 6.25e-5 s at
// 0.25 µm (far spacing 8 µm), each healthy with no retried window, and the bend at 3 ms the
// same to the discretisation error: within 0.5 % of the 0.4 µm / 6.25e-5 s run. Measured (BDF2,
// implicit geometry): bend 0.4171 / 0.4173 / 0.4171 against 0.4171 (spread 0.05 %), 24 / 96 /
// 48 windows, 8.5 / 6.2 / 6.2 iterations per window (max 17 / 27 / 21), min det J solid 0.82 /
// 0.82 / 0.89, fluid 0.30 / 0.27 / 0.55.
#[test]
fn softest_particle_strongest_field_steps_and_meshes() {
    let base = |h: f64, dt: f64| {
        let mut s = with_resolution(&quick(&scene("fig8b_e30"), 3e-3, 1e-3), h, 8e-6, dt);
        s.solid.shear_modulus = Some(12.5);
        s.solid.jacobian_penalty = Some(125.0);
        s
    };
    let mut bends = Vec::new();
    for (h, dt) in [
        (0.4e-6, 1.25e-4),
        (0.4e-6, 3.125e-5),
        (0.25e-6, 6.25e-5),
        (0.4e-6, 6.25e-5),
    ] {
        let label = format!("g12.5_e30_h{h:.2e}_dt{dt:.3e}");
        let s = base(h, dt);
        let r = run(&label, &s, &[]);
        assert_healthy(&label, &s, &r, 0);
        bends.push((label, r.last("bend")));
    }
    let reference = bends.last().unwrap().1;
    for (label, b) in &bends {
        assert!(
            ((b - reference) / reference).abs() < 0.005,
            "{label}: bend {b:.4} within 0.5 % of the 0.4 µm / 6.25e-5 s run's {reference:.4}"
        );
    }
}

// A tiny step, dt = 1e-6 s (the solid wave and viscous times are µs, the coupling's bending
// modes are the most unstable at small dt, docs/architecture.md, "Coupling a free particle"): 20 windows of the fig. 7b scene.
#[test]
fn tiny_time_step() {
    let s = coarse(&scene("default"), 20e-6, 1e-6);
    let r = run("dt1e-6", &s, &[]);
    assert_healthy("dt1e-6", &s, &r, 0);
}

// A light particle, ρ_p/ρ_f = 0.1 (the added-mass ratio grows tenfold; the rigid modes'
// Dirichlet–Neumann gain dt·R/M with it): fig. 7b scene, 2 ms.
#[test]
fn light_particle() {
    let mut s = coarse(&scene("default"), 2e-3, 2.5e-4);
    s.solid.density = 100.0;
    let r = run("rho0.1", &s, &[]);
    assert_healthy("rho0.1", &s, &r, 0);
}

// The narrowest seed channel, d = 20 µm (fig. 12; the 12 µm capsule across it leaves 4 µm
// gaps to each wall), 4 ms.
#[test]
fn narrow_channel() {
    let s = coarse(&scene("fig12_d20"), 4e-3, 2.5e-4);
    let r = run("d20", &s, &[]);
    assert_healthy("d20", &s, &r, 0);
}

// A window forced to fail (the test hook of `WatchedStepper`: attempts 2 and 3 fail before the
// coupler is called) is retried by the runner with dt/2, then dt/4, and the step grows back:
// the run still reaches its end with exactly those two failed attempts (no natural one),
// windows at dt/4 and dt/2 in its step history, its last window back at dt, and the runner's
// retry count matching.
#[test]
fn forced_failure_is_retried_with_smaller_step() {
    let s = coarse(&scene("default"), 2e-3, 2.5e-4);
    let r = run("forced_failure", &s, &[2, 3]);
    assert_healthy("forced_failure", &s, &r, 2);
    let w = &r.watch;
    assert_eq!(w.forced_failures, 2);
    assert_eq!(w.failed_attempts, 2, "only the forced attempts fail");
    let dt = s.time.step;
    let has = |x: f64| w.steps.iter().any(|h| (h - x).abs() < 1e-12 * dt);
    assert!(
        has(0.25 * dt),
        "a window at dt/4 after two failures: steps {:?}",
        w.steps
    );
    assert!(
        has(0.5 * dt),
        "grows back through dt/2: steps {:?}",
        w.steps
    );
    assert!(
        (w.steps.last().copied().unwrap_or(0.0) - dt).abs() < 1e-12 * dt,
        "back at dt: steps {:?}",
        w.steps
    );
    assert_eq!(
        r.summary.retried_windows, w.failed_attempts,
        "the runner counts every retry"
    );
}

// 1000 windows (coarse): fig. 7b scene at dt = 2e-5 s to 20 ms. Long-run stability: the
// quasi-Newton history reused across windows, remeshing, no drift of the area. Measured: ~50 s,
// 4.7 coupling iterations per window, one remesh, area drift 1.6e-12.
#[test]
fn thousand_windows() {
    let s = coarse(&scene("default"), 20e-3, 2e-5);
    let r = run("1000_windows", &s, &[]);
    assert_healthy("1000_windows", &s, &r, 0);
    assert_eq!(r.watch.windows, 1000);
}
