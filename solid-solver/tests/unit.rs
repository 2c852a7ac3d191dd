//! Exactness and invariance tests of the finite-strain solid.
//!
//! * Patch test: a uniform uniaxial stretch (SVK and incompressible neo-Hookean)
//!   must be reproduced exactly (to Newton tolerance) by P2(–P1) elements.
//! * Objectivity: a finite rigid rotation of a stress-free body carries zero
//!   stress for the hyperelastic laws, and not for linear elasticity.
//! * Incompressibility: the mixed P2–P1 neo-Hookean conserves area to 1e-6 under
//!   large shear (the constant is in the P1 pressure space, so ∫(J − 1) = 0).
//! * Quadratic convergence of Newton (consistent tangent).
//! * Rejection of a free-floating body without inertia.

use fem_kernel::meshgen::structured::rectangle;
use solid_solver::*;

fn quasi_static(
    material: MaterialModel,
    supports: Vec<Support>,
    tractions: Vec<EdgeTraction>,
) -> SolidConfig {
    SolidConfig {
        material,
        density: 1000.0,
        time_integration: TimeIntegration::QuasiStatic,
        supports,
        gravity: [0.0, 0.0],
        tractions,
        newton: NewtonSettings::default(),
        quadrature_degree: 4,
    }
}

fn rollers() -> Vec<Support> {
    vec![
        Support {
            part: "left".into(),
            fix_x: true,
            fix_y: false,
        },
        Support {
            part: "bottom".into(),
            fix_x: false,
            fix_y: true,
        },
    ]
}

/// Uniaxial stretch λ1 along x of a 2 cm square: the exact nodal displacement is
/// `((λ1 − 1) x, (λ2 − 1) y)`; the error must be at Newton tolerance (1e-9 relative).
fn check_uniaxial(
    material: MaterialModel,
    traction: f64,
    lambda1: f64,
    lambda2: f64,
    pressure: Option<f64>,
) {
    let side = 0.02;
    let mesh = rectangle([0.0, 0.0], side, side, 3, 3).unwrap();
    let cfg = quasi_static(
        material,
        rollers(),
        vec![EdgeTraction {
            part: "right".into(),
            traction: [traction, 0.0],
        }],
    );
    let mut s = HyperelasticSolid::new(mesh.clone(), vec![], cfg).unwrap();
    for k in 1..=4 {
        s.set_load_factor(k as f64 / 4.0);
        s.solve_static(&[]).unwrap();
    }
    let u = s.displacement();
    let mut err: f64 = 0.0;
    for (x, d) in mesh.nodes.iter().zip(&u) {
        err = err.max((d[0] - (lambda1 - 1.0) * x[0]).abs());
        err = err.max((d[1] - (lambda2 - 1.0) * x[1]).abs());
    }
    assert!(err < 1e-9 * side, "{material:?}: patch error {err:e} m");
    if let Some(p_exact) = pressure {
        let p = s.pressure().unwrap();
        let perr = p.iter().map(|p| (p - p_exact).abs()).fold(0.0, f64::max);
        assert!(
            perr < 1e-8 * p_exact.abs().max(1.0),
            "pressure error {perr:e} Pa"
        );
    }
}

#[test]
fn patch_test_uniform_stretch_is_exact() {
    // SVK: S22 = 0 fixes E22; P11 = λ1 S11.
    let (mu, nu) = (2.0e6_f64, 0.3_f64);
    let la = 2.0 * mu * nu / (1.0 - 2.0 * nu);
    let l1 = 1.3_f64;
    let e1 = 0.5 * (l1 * l1 - 1.0);
    let e2 = -la * e1 / (la + 2.0 * mu);
    let l2 = (1.0 + 2.0 * e2).sqrt();
    let p11 = l1 * (la * (e1 + e2) + 2.0 * mu * e1);
    check_uniaxial(
        MaterialModel::StVenantKirchhoff {
            shear_modulus: mu,
            poisson_ratio: nu,
        },
        p11,
        l1,
        l2,
        None,
    );
    // Incompressible neo-Hookean: F = diag(λ, 1/λ), P11 = G(λ − λ⁻³), p = G(λ⁻² − 1).
    let g = 25.0;
    let l = 1.6_f64;
    check_uniaxial(
        MaterialModel::NeoHookean { shear_modulus: g },
        g * (l - l.powi(-3)),
        l,
        1.0 / l,
        Some(g * (l.powi(-2) - 1.0)),
    );
}

fn max_stress(s: &HyperelasticSolid) -> f64 {
    s.cauchy_stress()
        .iter()
        .flat_map(|m| m.iter().copied())
        .fold(0.0, |a, b| a.max(b.abs()))
}

#[test]
fn finite_rigid_rotation_is_stress_free() {
    let mesh = rectangle([0.1, -0.05], 0.3, 0.1, 4, 2).unwrap();
    let th = 40f64.to_radians();
    let (s, c) = th.sin_cos();
    let disp: Vec<[f64; 2]> = mesh
        .nodes
        .iter()
        .map(|x| {
            [
                c * x[0] - s * x[1] + 0.02 - x[0],
                s * x[0] + c * x[1] - 0.01 - x[1],
            ]
        })
        .collect();
    let zero = vec![[0.0; 2]; mesh.n_nodes()];
    let g = 1.0e3;
    for (m, objective) in [
        (MaterialModel::NeoHookean { shear_modulus: g }, true),
        (
            MaterialModel::NeoHookeanNearlyIncompressible {
                shear_modulus: g,
                bulk_modulus: 50.0 * g,
            },
            true,
        ),
        (
            MaterialModel::StVenantKirchhoff {
                shear_modulus: g,
                poisson_ratio: 0.4,
            },
            true,
        ),
        (
            MaterialModel::LinearElastic {
                shear_modulus: g,
                poisson_ratio: 0.4,
            },
            false,
        ),
    ] {
        let mut cfg = SolidConfig::free_particle(m, 1000.0);
        cfg.time_integration = TimeIntegration::NewmarkAverageAcceleration;
        let mut solid = HyperelasticSolid::new(mesh.clone(), vec![], cfg).unwrap();
        solid.set_state(&disp, &zero).unwrap();
        let smax = max_stress(&solid);
        if objective {
            assert!(
                smax < 1e-10 * g,
                "{m:?}: stress {smax:e} Pa under rigid rotation"
            );
        } else {
            // linear elasticity is not objective: a 40° rotation produces O(G) stress
            assert!(
                smax > 0.1 * g,
                "linear elasticity should not be objective, got {smax:e}"
            );
        }
    }
}

/// Large shear of a clamped block: incompressible neo-Hookean keeps its area to
/// 1e-6 relative (the test's claim), compressible SVK visibly does not; Newton
/// converges quadratically.
#[test]
fn mixed_neo_hookean_conserves_area_with_quadratic_newton() {
    let g = 25.0;
    let side = 12e-6;
    let mesh = rectangle([0.0, 0.0], side, 0.5 * side, 8, 4).unwrap();
    let area0 = side * 0.5 * side;
    let run = |m: MaterialModel, scale: f64| {
        let cfg = quasi_static(
            m,
            vec![Support::clamped("bottom")],
            vec![
                EdgeTraction {
                    part: "top".into(),
                    traction: [1.5 * g * scale, 0.0],
                },
                EdgeTraction {
                    part: "right".into(),
                    traction: [-0.5 * g * scale, 0.0],
                },
            ],
        );
        let mut s = HyperelasticSolid::new(mesh.clone(), vec![], cfg).unwrap();
        let mut hist = Vec::new();
        for k in 1..=3 {
            s.set_load_factor(k as f64 / 3.0);
            s.solve_static(&[]).unwrap();
            hist = s.last_step_stats().residuals.clone();
        }
        let umax = s
            .displacement()
            .iter()
            .map(|d| d[0].hypot(d[1]))
            .fold(0.0, f64::max);
        (s.area(), umax, hist)
    };
    let (a_nh, umax, hist) = run(MaterialModel::NeoHookean { shear_modulus: g }, 1.0);
    let rel = (a_nh - area0).abs() / area0;
    eprintln!("neo-Hookean: max |u| = {:.3} side, area change {rel:e} (area {a_nh:e} vs {area0:e}), Newton residuals {hist:?}", umax / side);
    assert!(
        umax > 0.3 * side,
        "deformation should be large, got {:.3} side",
        umax / side
    );
    assert!(rel < 1e-6, "area change {rel:e}");
    // quadratic convergence: once in the asymptotic range, e_{k+1} ≤ C e_k²
    let r0 = hist[0];
    let e: Vec<f64> = hist.iter().map(|r| r / r0).collect();
    let mut checked = 0;
    for w in e.windows(2) {
        if w[0] < 1e-2 && w[1] > 1e-13 {
            assert!(w[1] < 50.0 * w[0] * w[0], "not quadratic: {e:?}");
            checked += 1;
        }
    }
    // At least one pair must be in the asymptotic range (measured: the last load step takes
    // 7 iterations, e = 1, 0.61, 0.27, 1.8e-2, 1.3e-4, 3.9e-9, 2.2e-14; the pair
    // 1.3e-4 → 3.9e-9 is checked, ratio e_{k+1}/e_k² = 0.23). A history too short to show
    // one fails: it cannot demonstrate quadratic convergence.
    assert!(checked >= 1, "no asymptotic iterations seen: {e:?}");
    assert!(
        hist.len() <= 10,
        "too many Newton iterations: {}",
        hist.len()
    );

    let (a_svk, _, _) = run(
        MaterialModel::StVenantKirchhoff {
            shear_modulus: g,
            poisson_ratio: 0.3,
        },
        0.05,
    );
    let rel_svk = (a_svk - area0).abs() / area0;
    eprintln!("SVK ν = 0.3 area change {rel_svk:e}");
    assert!(
        rel_svk > 1e-4,
        "a compressible law should change area, got {rel_svk:e}"
    );
}

/// A free body without inertia is singular on its rigid modes under a plain
/// (Dirichlet–Neumann) step; the Robin–Neumann interface damping holds them (issue 12): a
/// uniform damping `α` per node and a net force `F` give the translation velocity
/// `v = F / Σα` at once (exact for the rigid body, to the deformation for the capsule).
#[test]
fn free_floating_body_without_inertia_needs_robin_damping() {
    let mesh = rectangle([0.0, 0.0], 1.0, 1.0, 2, 2).unwrap();
    let cfg = quasi_static(
        MaterialModel::NeoHookean { shear_modulus: 1.0 },
        vec![],
        vec![],
    );
    let mut s = HyperelasticSolid::new(mesh.clone(), vec![], cfg.clone()).unwrap();
    let msg = s
        .solve_step(1e-3, &[])
        .err()
        .expect("must be rejected")
        .to_string();
    assert!(
        msg.contains("free-floating") && msg.contains("time_integration") && msg.contains("Robin"),
        "{msg}"
    );
    let mut rigid = cfg.clone();
    rigid.material = MaterialModel::Rigid;
    let mut r = build_solid(mesh, vec![], rigid).unwrap();
    let msg = r
        .solve_step(1e-3, &[])
        .err()
        .expect("must be rejected")
        .to_string();
    assert!(msg.contains("robin_neumann"), "{msg}");

    let (mesh, iface) = solid_solver::bench::seed_capsule_mesh(3.0).unwrap();
    let n = iface.len();
    let alpha = 1e-3; // N s/m² per node and component
    let total = [2e-9, 0.0]; // N/m
    let f = vec![[total[0] / n as f64, 0.0]; n];
    let zero = vec![[0.0; 2]; n];
    let v_exact = total[0] / (alpha * n as f64);
    for material in [
        MaterialModel::Rigid,
        MaterialModel::NeoHookean {
            shear_modulus: 25.0,
        },
    ] {
        let mut c = cfg.clone();
        c.material = material;
        c.density = 1000.0;
        let mut body = build_solid(mesh.clone(), iface.clone(), c).unwrap();
        body.set_interface_damping(&vec![[alpha; 2]; n]).unwrap();
        for _ in 0..3 {
            body.save_state();
            body.solve_step_robin(1e-4, &f, &zero).unwrap();
            body.accept_step();
        }
        let v = body.mean_velocity();
        let rel = (v[0] / v_exact - 1.0).abs();
        eprintln!(
            "{}: quasi-static Robin translation v = {:e} vs F/Σα = {v_exact:e}",
            body.model_name(),
            v[0]
        );
        let tol = if material == MaterialModel::Rigid {
            1e-8
        } else {
            2e-2
        };
        assert!(rel < tol, "{}: v {v:?} vs {v_exact:e}", body.model_name());
    }
}
