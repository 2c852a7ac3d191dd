//! Turek–Hron CSM tests (Turek & Hron 2006, "Proposal for numerical benchmarking
//! of fluid–structure interaction between an elastic object and laminar
//! incompressible flow"), the structural part of the FSI benchmark.
//!
//! Beam of height 0.02 m from the cylinder (radius 0.05 m at (0.2, 0.2), the
//! clamped left end is its arc) to x = 0.6 m; St. Venant–Kirchhoff, ν = 0.4,
//! ρ = 1000 kg/m³, gravity 2 m/s² downwards; point A = (0.6, 0.2).
//!
//! ```text
//!   ( cyl )▓══════════════════════════════ A   ↓ g
//! ```
//!
//! | test | μ (Pa) | reference u(A) (m) | tolerance |
//! |---|---|---|---|
//! | CSM1 (steady) | 0.5e6 | (−7.187e-3, −66.10e-3) | 1 % (issue 4) |
//! | CSM2 (steady) | 2.0e6 | (−0.469e-3, −16.97e-3) | 1 % |
//! | CSM3 (dynamic) | 0.5e6 | u_y = −63.607e-3 ± 65.160e-3 at 1.0995 Hz | 2 % |

use fem_kernel::meshgen::structured::{turek_hron_beam, turek_hron_point_a};
use solid_solver::*;

fn beam_config(mu: f64, time_integration: TimeIntegration) -> SolidConfig {
    SolidConfig {
        material: MaterialModel::StVenantKirchhoff {
            shear_modulus: mu,
            poisson_ratio: 0.4,
        },
        density: 1000.0,
        time_integration,
        supports: vec![Support::clamped("clamped")],
        gravity: [0.0, -2.0],
        tractions: vec![],
        // slender beam: the full Newton step from the reference raises |r| by
        // ~10³–10⁴ before converging quadratically; allow it (see NewtonSettings)
        newton: NewtonSettings {
            max_residual_growth: 1e5,
            ..NewtonSettings::default()
        },
        quadrature_degree: 4,
    }
}

fn steady_tip(mu: f64, nx: usize, ny: usize) -> [f64; 2] {
    let mesh = turek_hron_beam(nx, ny).unwrap();
    let a = turek_hron_point_a(&mesh);
    let mut s = HyperelasticSolid::new(mesh, vec![], beam_config(mu, TimeIntegration::QuasiStatic))
        .unwrap();
    for k in 1..=2 {
        s.set_load_factor(k as f64 / 2.0);
        s.solve_static(&[]).unwrap();
    }
    s.displacement()[a]
}

fn assert_close(name: &str, got: [f64; 2], want: [f64; 2], tol: f64) {
    eprintln!(
        "{name}: u(A) = ({:.4e}, {:.4e}) m, reference ({:.4e}, {:.4e})",
        got[0], got[1], want[0], want[1]
    );
    for c in 0..2 {
        let rel = (got[c] - want[c]).abs() / want[c].abs();
        assert!(
            rel < tol,
            "{name}: component {c} off by {:.2} %",
            100.0 * rel
        );
    }
}

#[test]
fn csm1_and_csm2_tip_displacement() {
    // 64 × 4 cells of P2 triangles (≈ 2.3k nodes): converged to < 0.3 % (see the
    // refinement printed by `csm_mesh_study`).
    let (nx, ny) = (64, 4);
    assert_close(
        "CSM1",
        steady_tip(0.5e6, nx, ny),
        [-7.187e-3, -66.10e-3],
        0.01,
    );
    assert_close(
        "CSM2",
        steady_tip(2.0e6, nx, ny),
        [-0.469e-3, -16.97e-3],
        0.01,
    );
}

#[test]
#[ignore = "mesh study, prints a table"]
fn csm_mesh_study() {
    for (nx, ny) in [(16, 2), (32, 2), (64, 4), (128, 8)] {
        let u = steady_tip(0.5e6, nx, ny);
        eprintln!("CSM1 {nx:3} x {ny}: u(A) = ({:.5e}, {:.5e})", u[0], u[1]);
    }
}

/// CSM3: released from rest under gravity, undamped. The reference is computed
/// with Crank–Nicolson-type time stepping; we use Newmark average acceleration
/// (the same trapezoidal rule) with dt = 0.005 s and measure the last full
/// period in t ∈ [0, t_end] ('mean ± amplitude' = ½(max + min) ± ½(max − min),
/// frequency from the peak-to-peak period, resolution dt/T ≈ 0.5 %).
/// Measured (`csm3_study`): 64 × 4 cells, last period before 10 s:
/// −6.3597e-2 ± 6.5163e-2 m at 1.0929 Hz; before 4 s the mean is still 1.5 %
/// lower (the period-to-period modulation of the higher modes).
fn csm3(nx: usize, ny: usize, dt: f64, t_end: f64) -> (f64, f64, f64) {
    let mesh = turek_hron_beam(nx, ny).unwrap();
    let a = turek_hron_point_a(&mesh);
    let mut s = HyperelasticSolid::new(
        mesh,
        vec![],
        beam_config(0.5e6, TimeIntegration::NewmarkAverageAcceleration),
    )
    .unwrap();
    let steps = (t_end / dt).round() as usize;
    let mut hist = Vec::with_capacity(steps);
    for k in 1..=steps {
        s.solve_step(dt, &[]).unwrap();
        s.accept_step();
        hist.push((k as f64 * dt, s.displacement()[a][1]));
    }
    // local maxima after the first period
    let maxima: Vec<usize> = (1..hist.len() - 1)
        .filter(|&i| hist[i].1 > hist[i - 1].1 && hist[i].1 >= hist[i + 1].1)
        .collect();
    let minima: Vec<usize> = (1..hist.len() - 1)
        .filter(|&i| hist[i].1 < hist[i - 1].1 && hist[i].1 <= hist[i + 1].1)
        .collect();
    let (m0, m1) = (maxima[maxima.len() - 2], maxima[maxima.len() - 1]);
    let period = hist[m1].0 - hist[m0].0;
    let ymax = hist[m1].1;
    let ymin = minima
        .iter()
        .filter(|&&i| i > m0 && i < m1)
        .map(|&i| hist[i].1)
        .fold(f64::INFINITY, f64::min);
    (0.5 * (ymax + ymin), 0.5 * (ymax - ymin), 1.0 / period)
}

#[test]
fn csm3_dynamic_tip_oscillation() {
    let (mean, amp, freq) = csm3(64, 4, 0.005, 10.0);
    eprintln!("CSM3: u_y(A) = {mean:.4e} ± {amp:.4e} m at {freq:.4} Hz (reference −6.3607e-2 ± 6.5160e-2 at 1.0995 Hz)");
    assert!((mean + 63.607e-3).abs() < 0.02 * 63.607e-3, "mean {mean:e}");
    assert!(
        (amp - 65.160e-3).abs() < 0.02 * 65.160e-3,
        "amplitude {amp:e}"
    );
    assert!((freq - 1.0995).abs() < 0.02 * 1.0995, "frequency {freq}");
}

#[test]
#[ignore = "CSM3 time-window and mesh study, prints a table"]
fn csm3_study() {
    for (nx, ny, dt, t_end) in [
        (32, 2, 0.005, 4.0),
        (32, 2, 0.005, 10.0),
        (64, 4, 0.005, 10.0),
        (64, 4, 0.0025, 4.0),
    ] {
        let (mean, amp, freq) = csm3(nx, ny, dt, t_end);
        eprintln!("CSM3 {nx} x {ny}, dt {dt}, last period before {t_end} s: {mean:.4e} ± {amp:.4e} m at {freq:.4} Hz");
    }
}
