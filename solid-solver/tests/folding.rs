//! Folded elements are never accepted (issue 8: a full-resolution fig. 8a window
//! converged with a solid tip element at relative det J = −0.71).
//!
//! Newton keeps `det F > 0` at the quadrature points only; a P2 element can still fold
//! between them when an edge node is pulled past a vertex. `solve_step` / `solve_static`
//! must then return `SolidError::Inverted` naming the element, not a converged state.
//!
//! Set-up: a 1 µm square of incompressible neo-Hookean (G = 25 Pa, 4×4 P2 cells), bottom
//! clamped, a point force on the top edge node at x = 0.375 µm pulling it along −x
//! (toward the vertex at 0.25 µm). Measured: at 0.4 G·L (1e-5 N/m) Newton converges
//! with the worst element at relative det J 0.53 (valid); at 12 G·L (3e-4 N/m) it
//! converges with det F > 0 at every quadrature point while element 31 folds
//! (relative det J −0.033) — before this check that state was returned as converged.

use fem_kernel::meshgen::structured::rectangle;
use solid_solver::hyperelastic::p2_min_det_j_exact;
use solid_solver::*;

fn block(time_integration: TimeIntegration) -> (HyperelasticSolid, usize) {
    let mesh = rectangle([0.0, 0.0], 1e-6, 1e-6, 4, 4).unwrap();
    let top = mesh.require_part("top").unwrap();
    let mut iface: Vec<usize> = mesh.part_nodes(top).into_iter().collect();
    iface.sort_by(|a, b| mesh.nodes[*a][0].total_cmp(&mesh.nodes[*b][0]));
    let pulled = iface
        .iter()
        .position(|&k| (mesh.nodes[k][0] - 0.375e-6).abs() < 1e-12)
        .expect("top edge node at x = 0.375 µm");
    let cfg = SolidConfig {
        material: MaterialModel::NeoHookean {
            shear_modulus: 25.0,
        },
        density: 1000.0,
        time_integration,
        supports: vec![Support::clamped("bottom")],
        gravity: [0.0, 0.0],
        tractions: Vec::new(),
        newton: NewtonSettings::default(),
        quadrature_degree: 4,
    };
    (HyperelasticSolid::new(mesh, iface, cfg).unwrap(), pulled)
}

fn pull(n: usize, at: usize, f: f64) -> Vec<[f64; 2]> {
    let mut forces = vec![[0.0; 2]; n];
    forces[at] = [-f, 0.0];
    forces
}

#[test]
fn a_converged_state_with_a_folded_element_is_an_error() {
    // Moderate pull: valid, accepted.
    let (mut s, at) = block(TimeIntegration::QuasiStatic);
    let n = s.interface_nodes().len();
    s.solve_static(&pull(n, at, 1e-5)).unwrap();
    let (_, rel) = s.min_relative_det_j();
    assert!(
        rel > 0.3 && rel < 0.8,
        "moderate pull: min relative det J = {rel}"
    );

    // Strong pull: Newton converges (det F > 0 at quadrature points) but element folds.
    let (mut s, at) = block(TimeIntegration::QuasiStatic);
    match s.solve_static(&pull(n, at, 3e-4)) {
        Err(SolidError::Inverted(msg)) => {
            assert!(msg.contains("element 31"), "{msg}");
            assert!(msg.contains("min det J"), "{msg}");
        }
        other => panic!("expected SolidError::Inverted, got {other:?}"),
    }
    // The accepted state is untouched.
    assert!(s.displacement().iter().all(|d| d[0] == 0.0 && d[1] == 0.0));

    // Same through the coupler's entry point (dynamic step) with a step that is
    // quasi-static for this body (ρL²/G ≈ 4e-11 s² ≪ dt²).
    let (mut s, at) = block(TimeIntegration::NewmarkAverageAcceleration);
    s.save_state();
    s.restore_state();
    let r = s.solve_step(1e-4, &pull(n, at, 3e-4));
    assert!(
        matches!(r, Err(SolidError::Inverted(_))),
        "solve_step: expected Inverted, got {r:?}"
    );
    s.restore_state();
    assert!(s.solve_step(1e-4, &pull(n, at, 1e-5)).is_ok());
}

/// The exact minimum of the quadratic det J agrees with dense sampling, from below.
#[test]
fn exact_p2_det_j_minimum_matches_dense_sampling() {
    use fem_kernel::element::{p2_jacobian, p2_ref_grads};
    let straight = [
        [0.0, 0.0],
        [1.0, 0.0],
        [0.0, 1.0],
        [0.5, 0.0],
        [0.5, 0.5],
        [0.0, 0.5],
    ];
    assert!((p2_min_det_j_exact(&straight) - 1.0).abs() < 1e-14);
    for (k, shift) in [
        [0.1, 0.05],
        [0.3, -0.2],
        [-0.35, 0.1],
        [0.45, 0.3],
        [0.2, 0.2],
    ]
    .iter()
    .enumerate()
    {
        let mut x = straight;
        x[3 + k % 3][0] += shift[0];
        x[3 + k % 3][1] += shift[1];
        x[3 + (k + 1) % 3][0] -= 0.5 * shift[1];
        let mut sampled = f64::INFINITY;
        let m = 200;
        for i in 0..=m {
            for j in 0..=(m - i) {
                let p = [i as f64 / m as f64, j as f64 / m as f64];
                let jm = p2_jacobian(&x, &p2_ref_grads(p));
                sampled = sampled.min(jm[0][0] * jm[1][1] - jm[0][1] * jm[1][0]);
            }
        }
        let exact = p2_min_det_j_exact(&x);
        assert!(
            exact <= sampled + 1e-12 && sampled - exact < 1e-3,
            "case {k}: exact {exact}, sampled {sampled}"
        );
        assert!(fem_kernel::quality::min_det_j_bound(&x) <= exact + 1e-12);
    }
}
