//! The 30 kV/m seed members at full resolution (issue 13): the shipped scenes `fig8b_e30`
//! (θ0 = 90°, G0 = 25 Pa) and `fig10b_e30` (θ0 = 60°, G0 = 50 Pa) as shipped (particle spacing
//! 0.15 µm, far 4 µm, dt = 1e-4 s, `neo_hookean_stabilized`, geometry = "implicit"), for their
//! first 3 ms, through the `cases` library with the per-window watch: each must reach 3 ms with
//! no retried window, nothing non-finite, no inverted solid or fluid element, area to 1e-3
//! (`common::assert_healthy`).
//!
//! Before the fix `fig8b_e30` stopped at 1.0–1.2 ms: with geometry = "lagged" a node-scale
//! surface wave grew at the back of each cap and the solid Newton failed at every dt down to
//! dt/16 (README, "Strong fields"). Measured with implicit geometry (2-core machine, load 8–9,
//! 185 s for both): fig8b_e30 30 windows, 0 retried, 7.6 iterations/window (max 20), min det J
//! solid 0.93 / fluid 0.42; fig10b_e30 30 windows, 0 retried, 4.4 (max 14), 0.96 / 0.51.

mod common;

use cases::commands::study::quick;
use common::{assert_healthy, run_logged, scene};

fn first_3_ms(name: &str) {
    let s = quick(&scene(name), 3e-3, 1e-3);
    assert!(
        (s.particle_spacing() - 0.15e-6).abs() < 1e-12,
        "{name}: full resolution"
    );
    let r = run_logged("strong", name, &s, &[]);
    assert_healthy(name, &s, &r, 0);
}

#[test]
fn fig8b_e30_full_resolution_first_3_ms() {
    first_3_ms("fig8b_e30");
}

#[test]
fn fig10b_e30_full_resolution_first_3_ms() {
    first_3_ms("fig10b_e30");
}
