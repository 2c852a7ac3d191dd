//! Robin–Neumann interface condition (`set_interface_damping` + `solve_step_robin`).
//!
//! The solid solves `σₛn + α vₛ = f + f_R`. When the Robin force is `f_R = α v` with `v` the
//! interface velocity of the plain (Dirichlet–Neumann) step under the same forces `f`, that
//! step satisfies the Robin equations too (the terms cancel), so the Robin step must return
//! it: same displacement and velocity to the Newton tolerance, for every model and
//! integrator, over several windows (the damping and the Robin force stay out of the load
//! history). The damping must also act as a damping (with `f_R = 0` a driven body moves
//! less), and a changed damping must not reuse factors of a tangent without it.
//!
//! Seed capsule (12 µm × 2 µm, G0 = 25 Pa, ρ = 1000 kg/m³), α₀ = μ/a = 1000 Pa s/m lumped
//! over the interface nodes, dt = 2e-4 s, a net force plus a bending load.

use solid_solver::*;

fn capsule() -> (fem_kernel::mesh::TriMesh, Vec<usize>) {
    solid_solver::bench::seed_capsule_mesh(3.0).unwrap()
}

/// α₀ × half the distance to each neighbour (closed boundary), both components.
fn damping(mesh: &fem_kernel::mesh::TriMesh, iface: &[usize], alpha0: f64) -> Vec<[f64; 2]> {
    let n = iface.len();
    let p = |k: usize| mesh.nodes[iface[k % n]];
    let d = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    (0..n)
        .map(|k| {
            let l = 0.5 * (d(p(k), p(k + 1)) + d(p(k + n - 1), p(k)));
            [alpha0 * l, alpha0 * l]
        })
        .collect()
}

/// Net force along x and a bending load (y-force growing along the capsule's long axis y),
/// varying with the window.
fn load(mesh: &fem_kernel::mesh::TriMesh, iface: &[usize], window: usize) -> Vec<[f64; 2]> {
    let n = iface.len() as f64;
    let s = 1.0 + 0.3 * window as f64;
    iface
        .iter()
        .map(|&k| {
            let y = mesh.nodes[k][1] / 6e-6;
            [s * 2e-8 / n + 1e-9 * y * y / n, 4e-9 * y / n]
        })
        .collect()
}

fn rel(a: &[[f64; 2]], b: &[[f64; 2]], scale: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2))
        .sum::<f64>()
        .sqrt()
        / scale
}

fn norm(a: &[[f64; 2]]) -> f64 {
    a.iter()
        .map(|x| x[0] * x[0] + x[1] * x[1])
        .sum::<f64>()
        .sqrt()
}

fn fixed_point_check(label: &str, solid: &mut dyn ParticleModel, alpha: &[[f64; 2]], tol: f64) {
    let (mesh, iface) = capsule();
    let dt = 2e-4;
    solid.set_interface_damping(alpha).unwrap();
    for window in 0..4 {
        let f = load(&mesh, &iface, window);
        solid.save_state();
        let before = solid.displacement();
        let dn = solid.solve_step(dt, &f).unwrap();
        // The solid owns its kinematics: its interface velocity of the step's displacement is
        // the velocity the step returned (same formula, round-off only).
        let iv = solid.interface_velocity(dt, &dn.displacement).unwrap();
        let eiv = rel(&iv, &dn.velocity, norm(&dn.velocity));
        assert!(
            eiv < 1e-9,
            "{label} window {window}: interface_velocity off by {eiv:e}"
        );
        solid.restore_state();
        let fr: Vec<[f64; 2]> = dn
            .velocity
            .iter()
            .zip(alpha)
            .map(|(v, a)| [a[0] * v[0], a[1] * v[1]])
            .collect();
        // Move Newton's warm start away from the DN solution first (half the load), so the
        // Robin solve has to iterate with its damped tangent.
        let half: Vec<[f64; 2]> = f.iter().map(|x| [0.5 * x[0], 0.5 * x[1]]).collect();
        solid.solve_step(dt, &half).unwrap();
        solid.restore_state();
        let rn = solid.solve_step_robin(dt, &f, &fr).unwrap();
        let inc: Vec<[f64; 2]> = iface
            .iter()
            .zip(&dn.displacement)
            .map(|(&k, d)| [d[0] - before[k][0], d[1] - before[k][1]])
            .collect();
        let ed = rel(&rn.displacement, &dn.displacement, norm(&inc));
        let ev = rel(&rn.velocity, &dn.velocity, norm(&dn.velocity));
        eprintln!("{label} window {window}: displacement {ed:.2e}, velocity {ev:.2e} (relative)");
        assert!(
            ed < tol && ev < tol,
            "{label} window {window}: Robin step differs from the DN step: {ed:e}, {ev:e}"
        );
        solid.accept_step();
    }
}

#[test]
fn robin_step_with_the_dn_velocity_is_the_dn_step_for_every_model() {
    let (mesh, iface) = capsule();
    let alpha = damping(&mesh, &iface, 1000.0);
    let g0 = MaterialModel::NeoHookean {
        shear_modulus: 25.0,
    };
    for (label, material, ti) in [
        (
            "neo-Hookean Newmark",
            g0,
            TimeIntegration::NewmarkAverageAcceleration,
        ),
        ("neo-Hookean BDF2", g0, TimeIntegration::Bdf2),
        (
            "rigid Newmark",
            MaterialModel::Rigid,
            TimeIntegration::NewmarkAverageAcceleration,
        ),
        ("rigid BDF2", MaterialModel::Rigid, TimeIntegration::Bdf2),
    ] {
        let mut cfg = SolidConfig::free_particle(material, 1000.0);
        cfg.time_integration = ti;
        let mut solid = build_solid(mesh.clone(), iface.clone(), cfg).unwrap();
        // Newton tolerance 1e-10 of the residual (hyperelastic); the rigid body's 3×3 Newton
        // converges to round-off.
        let tol = if material == MaterialModel::Rigid {
            1e-9
        } else {
            1e-6
        };
        fixed_point_check(label, solid.as_mut(), &alpha, tol);
    }
}

#[test]
fn damping_slows_a_driven_particle_and_new_damping_gets_a_new_tangent() {
    let (mesh, iface) = capsule();
    let dt = 2e-4;
    let cfg = SolidConfig::free_particle(
        MaterialModel::NeoHookean {
            shear_modulus: 25.0,
        },
        1000.0,
    );
    let mut solid = HyperelasticSolid::new(mesh.clone(), iface.clone(), cfg.clone()).unwrap();
    let f = load(&mesh, &iface, 0);
    let zero = vec![[0.0; 2]; iface.len()];
    // Window 0 (an initial state recomputes its consistent acceleration at every solve,
    // which takes the linear solver's factors): plain, accepted.
    solid.save_state();
    solid.solve_step(dt, &f).unwrap();
    solid.accept_step();
    solid.save_state();
    let start = solid.displacement();
    let free = solid.solve_step(dt, &f).unwrap();
    let alpha = damping(&mesh, &iface, 1000.0);
    solid.set_interface_damping(&alpha).unwrap();
    solid.restore_state();
    let damped = solid.solve_step_robin(dt, &f, &zero).unwrap();
    let first = solid.last_step_stats().clone();
    // A dashpot α vₛ (α₀ P ≈ 2.6e-2 N s/m², P the perimeter) against the BDF mass
    // ≈ M/dt ≈ 1.2e-4 N s/m² (BDF1 start step, the default BDF2 integrator): the
    // end-of-step velocity is ≈ M/(M + α₀ P dt) ≈ 1/200 of the free one; assert an order of
    // magnitude less. (With Newmark, 2M/dt, it was 1/100, and the displacement increment only
    // halved: Newmark's dt v_n/2 coast from the accepted velocity remains.)
    let (nf, nd) = (norm(&free.velocity), norm(&damped.velocity));
    assert!(nd < 0.1 * nf, "damped {nd:e} vs free {nf:e} m/s");
    let step = |m: &InterfaceKinematics| -> Vec<[f64; 2]> {
        iface
            .iter()
            .zip(&m.displacement)
            .map(|(&k, d)| [d[0] - start[k][0], d[1] - start[k][1]])
            .collect()
    };
    assert!(norm(&step(&damped)) < norm(&step(&free)));
    assert!(
        first.iterations >= 1,
        "the first damped solve cannot reuse the undamped tangent: {first:?}"
    );
    // Same damping, 1 % different forces: chord steps with the held (damped) factors.
    solid.restore_state();
    let f2: Vec<[f64; 2]> = f.iter().map(|x| [1.01 * x[0], 1.01 * x[1]]).collect();
    solid.solve_step_robin(dt, &f2, &zero).unwrap();
    let again = solid.last_step_stats().clone();
    assert_eq!(again.iterations, 0, "reuses the damped factors: {again:?}");
    assert!(again.chord_steps >= 1);
    // Ten times the damping: the held factors are stale, a fresh tangent is factorised.
    let alpha10: Vec<[f64; 2]> = alpha.iter().map(|a| [10.0 * a[0], 10.0 * a[1]]).collect();
    solid.set_interface_damping(&alpha10).unwrap();
    solid.restore_state();
    solid.solve_step_robin(dt, &f2, &zero).unwrap();
    let changed = solid.last_step_stats().clone();
    assert!(
        changed.iterations >= 1,
        "new damping, new tangent: {changed:?}"
    );
    // And the plain DN solve after that does not take chord steps with damped factors.
    solid.restore_state();
    let plain = solid.solve_step(dt, &f).unwrap();
    assert!(solid.last_step_stats().iterations >= 1);
    assert!(
        rel(
            &plain.displacement,
            &free.displacement,
            norm(&free.displacement)
        ) < 1e-6
    );
}

#[test]
fn bad_damping_is_a_config_error() {
    let (mesh, iface) = capsule();
    let cfg = SolidConfig::free_particle(MaterialModel::Rigid, 1000.0);
    let mut solid = build_solid(mesh, iface.clone(), cfg).unwrap();
    assert!(matches!(
        solid.set_interface_damping(&vec![[1.0, -1.0]; iface.len()]),
        Err(SolidError::Config(_))
    ));
    assert!(matches!(
        solid.set_interface_damping(&[[1.0, 1.0]]),
        Err(SolidError::Config(_))
    ));
    let zero = vec![[0.0; 2]; iface.len()];
    assert!(matches!(
        solid.solve_step_robin(1e-4, &zero, &zero),
        Err(SolidError::Config(_))
    ));
}
