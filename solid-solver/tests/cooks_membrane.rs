//! Cook's membrane, plane strain, nearly incompressible neo-Hookean.
//!
//! Reference: the standard finite-strain benchmark (e.g. Reese, Wriggers & Reddy
//! 2000; Schröder et al. 2011): tapered panel with corners (0,0), (48,44),
//! (48,60), (0,44) mm, clamped at x = 0, total shear load 100 N on the right edge
//! (16 mm long, thickness 1 mm → dead traction 6.25 MPa), G = 80.1938 MPa,
//! K = 400942 MPa (ν ≈ 0.4999). Converged top-right vertical displacement
//! ≈ 6.9 mm (docs/verification.md §4, issue 4).
//!
//! ```text
//!        (48,60) ┐ load ↑
//!      /‾‾‾‾‾‾‾‾ │
//! (0,44)         │ 16 mm
//!  ▓             ┘(48,44)
//!  ▓        ____/
//!  ▓  ____/
//! (0,0)
//! ```
//!
//! Goal: P2–P1 mixed elements converge under mesh refinement n = 4, 8, 16, 32
//! (cells per side) and the finest mesh is within 1.5 % of 6.9 mm.

use fem_kernel::meshgen::structured::{cooks_membrane, cooks_membrane_tip};
use solid_solver::*;

fn tip_displacement(n: usize) -> f64 {
    let mesh = cooks_membrane(n).unwrap();
    let cfg = SolidConfig {
        material: MaterialModel::NeoHookeanNearlyIncompressible {
            shear_modulus: 80.1938e6,
            bulk_modulus: 400942e6,
        },
        density: 1.0,
        time_integration: TimeIntegration::QuasiStatic,
        supports: vec![Support::clamped("clamped")],
        gravity: [0.0, 0.0],
        tractions: vec![EdgeTraction {
            part: "load".into(),
            traction: [0.0, 100.0 / (0.016 * 0.001)],
        }],
        newton: NewtonSettings::default(),
        quadrature_degree: 4,
    };
    let mut s = HyperelasticSolid::new(mesh, vec![], cfg).unwrap();
    let steps = 2;
    let mut its = 0;
    for k in 1..=steps {
        s.set_load_factor(k as f64 / steps as f64);
        s.solve_static(&[]).unwrap();
        its += s.last_step_stats().iterations;
    }
    let uy = s.displacement()[cooks_membrane_tip(n)][1];
    eprintln!(
        "Cook n = {n:2}: u_y(tip) = {:.4} mm ({its} Newton iterations)",
        uy * 1e3
    );
    uy
}

#[test]
fn cooks_membrane_converges_to_6_9_mm() {
    let ns = [4, 8, 16, 32];
    let u: Vec<f64> = ns.iter().map(|&n| tip_displacement(n)).collect();
    // Mesh convergence: successive differences shrink (at least by 2 per refinement).
    for k in 0..u.len() - 2 {
        let (d0, d1) = ((u[k + 1] - u[k]).abs(), (u[k + 2] - u[k + 1]).abs());
        assert!(d1 < 0.5 * d0 + 1e-6, "no mesh convergence: {u:?}");
    }
    let fine = *u.last().unwrap();
    // 1.5 %: the literature's converged values spread 6.9–7.0 mm across formulations.
    assert!((fine - 6.9e-3).abs() < 0.015 * 6.9e-3, "u_y = {fine:e} m");
}
