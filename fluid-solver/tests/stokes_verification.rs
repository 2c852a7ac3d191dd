//! Stokes verification: Poiseuille flow (exact in P2–P1), a manufactured solution
//! with convergence rates, and wall electro-osmosis (plug flow).
//!
//! References: Poiseuille u = 4U y(H−y)/H², p = 8μU(L−x)/H² (any Stokes text);
//! Taylor–Hood P2–P1 a priori rates: velocity L2 O(h³), pressure L2 O(h²)
//! (Brezzi–Fortin); Smoluchowski EOF between uncharged-free walls with a uniform
//! field is a plug u = εζ_wE/μ with zero pressure (Probstein, Physicochemical
//! Hydrodynamics §6.3).

mod common;

use std::f64::consts::PI;
use std::sync::Arc;

use fem_kernel::element::P2Element;
use fem_kernel::meshgen::structured::rectangle;
use fluid_solver::*;

fn channel_bc_parts() -> [(&'static str, &'static str); 4] {
    [
        ("left", "inlet"),
        ("right", "outlet"),
        ("bottom", "wall_bottom"),
        ("top", "wall_top"),
    ]
}

fn params(a: f64, u0: f64) -> FluidParams {
    FluidParams {
        density: 1000.0,
        viscosity: 1e-3,
        permittivity: 7.08e-10,
        zeta_particle: 0.0,
        zeta_wall: 0.0,
        length_scale: a,
        velocity_scale: u0,
    }
}

/// Poiseuille with an imposed parabolic inflow and a normal-flow zero-pressure
/// outlet; and the same flow driven by an imposed inlet pressure. P2 velocity
/// and P1 pressure contain the exact solution, so errors are round-off.
#[test]
fn poiseuille_is_reproduced_exactly() {
    let (l, h, umax, mu) = (4e-6, 1e-6, 1e-4, 1e-3);
    let mesh = common::rename_parts(
        rectangle([0.0, 0.0], l, h, 12, 5).unwrap(),
        channel_bc_parts(),
    );
    let grad = 8.0 * mu * umax / (h * h);
    let effects = FluidEffects {
        pressure_flow: true,
        ..Default::default()
    };
    for driven_by_pressure in [false, true] {
        let inlet = if driven_by_pressure {
            FluidBoundaryKind::NormalFlow { pressure: grad * l }
        } else {
            FluidBoundaryKind::Inflow(InflowProfile::Parabolic { max_velocity: umax })
        };
        let bc = FlowBoundaryConditions::default()
            .with("inlet", inlet)
            .with("outlet", FluidBoundaryKind::NormalFlow { pressure: 0.0 })
            .with("wall_bottom", FluidBoundaryKind::Wall)
            .with("wall_top", FluidBoundaryKind::Wall);
        let mut s = FluidSolver::new(
            mesh.clone(),
            vec![],
            params(1e-6, umax),
            effects,
            bc,
            None,
            Default::default(),
        )
        .unwrap();
        s.solve_flow(1e-3, &[]).unwrap();
        let (u, p) = (s.velocity(), s.pressure());
        let mut err_u: f64 = 0.0;
        for (x, v) in mesh.nodes.iter().zip(&u) {
            let ex = 4.0 * umax * x[1] * (h - x[1]) / (h * h);
            err_u = err_u.max((v[0] - ex).abs()).max(v[1].abs());
        }
        let mut err_p: f64 = 0.0;
        for (x, pv) in mesh.nodes[..mesh.n_vertices].iter().zip(&p) {
            err_p = err_p.max((pv - grad * (l - x[0])).abs());
        }
        println!("pressure-driven {driven_by_pressure}: max |u - u_ex|/U = {:.2e}, max |p - p_ex|/(G L) = {:.2e}", err_u / umax, err_p / (grad * l));
        // round-off level relative to the scales (condition number ~1e6 at this size)
        assert!(err_u / umax < 1e-9, "velocity error {err_u}");
        assert!(err_p / (grad * l) < 1e-9, "pressure error {err_p}");
    }
}

/// Manufactured solution on the unit square (lengths in units of a = 1 m,
/// μ = 1e-3, U0 = 1): u = (π sin²πx sin2πy, −π sin2πx sin²πy), p = μ cos πx cos πy,
/// f = −μΔu + ∇p, u = 0 on the boundary (pressure fixed by zero mean).
fn mms_errors(n: usize) -> (f64, f64, f64) {
    let mu = 1e-3;
    let mesh = common::rename_parts(
        rectangle([0.0, 0.0], 1.0, 1.0, n, n).unwrap(),
        channel_bc_parts(),
    );
    let bc = FlowBoundaryConditions::default()
        .with("inlet", FluidBoundaryKind::Wall)
        .with("outlet", FluidBoundaryKind::Wall)
        .with("wall_bottom", FluidBoundaryKind::Wall)
        .with("wall_top", FluidBoundaryKind::Wall);
    let mut s = FluidSolver::new(
        mesh.clone(),
        vec![],
        params(1.0, 1.0),
        FluidEffects::default(),
        bc,
        None,
        Default::default(),
    )
    .unwrap();
    let exact_u = |x: [f64; 2]| {
        let (sx, sy) = ((PI * x[0]).sin(), (PI * x[1]).sin());
        [
            PI * sx * sx * (2.0 * PI * x[1]).sin(),
            -PI * (2.0 * PI * x[0]).sin() * sy * sy,
        ]
    };
    let exact_p = move |x: [f64; 2]| mu * (PI * x[0]).cos() * (PI * x[1]).cos();
    s.set_body_force(Some(Arc::new(move |x: [f64; 2]| {
        let (px, py) = (PI * x[0], PI * x[1]);
        let lap_ux = PI
            * (2.0 * PI * PI * (2.0 * px).cos() * (2.0 * py).sin()
                - 4.0 * PI * PI * px.sin().powi(2) * (2.0 * py).sin());
        let lap_uy = -PI
            * (-4.0 * PI * PI * (2.0 * px).sin() * py.sin().powi(2)
                + 2.0 * PI * PI * (2.0 * px).sin() * (2.0 * py).cos());
        let gp = [
            -mu * PI * px.sin() * py.cos(),
            -mu * PI * px.cos() * py.sin(),
        ];
        [-mu * lap_ux + gp[0], -mu * lap_uy + gp[1]]
    })));
    s.solve_flow(1.0, &[]).unwrap();
    let (u, p) = (s.velocity(), s.pressure());
    let mut fe = P2Element::new(8);
    let (mut eu, mut ep, mut nu) = (0.0, 0.0, 0.0);
    for (e, el) in mesh.elements.iter().enumerate() {
        fe.reinit(&mesh.element_coords(e));
        for q in 0..fe.n_q() {
            let mut uh = [0.0; 2];
            for i in 0..6 {
                uh[0] += fe.n[q][i] * u[el[i]][0];
                uh[1] += fe.n[q][i] * u[el[i]][1];
            }
            let ph: f64 = (0..3).map(|k| fe.l[q][k] * p[el[k]]).sum();
            let (ue, pe) = (exact_u(fe.x[q]), exact_p(fe.x[q]));
            eu += ((uh[0] - ue[0]).powi(2) + (uh[1] - ue[1]).powi(2)) * fe.jxw[q];
            nu += (ue[0] * ue[0] + ue[1] * ue[1]) * fe.jxw[q];
            ep += (ph - pe).powi(2) * fe.jxw[q];
        }
    }
    (eu.sqrt(), ep.sqrt(), nu.sqrt())
}

#[test]
fn manufactured_solution_converges_at_taylor_hood_rates() {
    let levels = [8usize, 16, 32];
    let errs: Vec<(f64, f64, f64)> = levels.iter().map(|&n| mms_errors(n)).collect();
    for (i, &n) in levels.iter().enumerate() {
        println!(
            "n = {n:3}: |u-u_h|_L2 = {:.3e}  |p-p_h|_L2 = {:.3e}",
            errs[i].0, errs[i].1
        );
    }
    for i in 1..levels.len() {
        let ru = (errs[i - 1].0 / errs[i].0).log2();
        let rp = (errs[i - 1].1 / errs[i].1).log2();
        println!("rates: velocity {ru:.2}, pressure {rp:.2}");
        assert!(ru >= 2.8, "velocity L2 rate {ru} < 2.8");
        assert!(rp >= 1.8, "pressure L2 rate {rp} < 1.8");
    }
}

/// Wall EOF in an empty channel (ζ_w = 50 mV, E = 10 kV/m): plug flow
/// u = εζ_wE/μ in +x (φ rises along +x, E points −x), zero pressure.
#[test]
fn wall_electroosmosis_gives_plug_flow() {
    let (l, h) = (20e-6, 5e-6);
    let mesh = common::rename_parts(
        rectangle([-0.5 * l, -0.5 * h], l, h, 16, 6).unwrap(),
        channel_bc_parts(),
    );
    let e_field = 1e4;
    let mut p = params(1e-6, 1e-4);
    p.zeta_wall = 0.05;
    let effects = FluidEffects {
        electric: true,
        electroosmosis: true,
        ..Default::default()
    };
    let mut s = FluidSolver::new(
        mesh,
        vec![],
        p.clone(),
        effects,
        FlowBoundaryConditions::seed_channel().with("interface", FluidBoundaryKind::Wall),
        Some(ElectricBoundaryConditions::inlet_outlet(e_field * l)),
        Default::default(),
    );
    // the seed channel lists an interface part this mesh does not have: that is an error
    assert!(s.is_err());
    let mesh = common::rename_parts(
        rectangle([-0.5 * l, -0.5 * h], l, h, 16, 6).unwrap(),
        channel_bc_parts(),
    );
    let mut bc = FlowBoundaryConditions::seed_channel();
    bc.parts.retain(|(n, _)| n != "interface");
    s = FluidSolver::new(
        mesh,
        vec![],
        p.clone(),
        effects,
        bc,
        Some(ElectricBoundaryConditions::inlet_outlet(e_field * l)),
        Default::default(),
    );
    let mut s = s.unwrap();
    s.solve_potential().unwrap();
    s.solve_flow(1e-3, &[]).unwrap();
    let u_eof = p.permittivity * p.zeta_wall * e_field / p.viscosity;
    let mut err: f64 = 0.0;
    for v in s.velocity() {
        err = err.max((v[0] - u_eof).abs()).max(v[1].abs());
    }
    let pmax = s.pressure().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
        "EOF plug: u = {u_eof:.4e} m/s, max rel error {:.2e}, max |p| = {pmax:.2e} Pa",
        err / u_eof
    );
    assert!(err / u_eof < 1e-6);
    assert!(pmax < 1e-6 * p.viscosity * u_eof / h);
}

/// Plane Couette flow (imposed shear, `shear_flow` effect): bottom wall at rest, top
/// wall moving at U, normal-flow zero-pressure openings: u = U y/H exactly, p = 0;
/// the wall traction on the moving wall is μU/H per unit length (checked through
/// the pressure staying zero and the exact profile).
#[test]
fn couette_flow_from_a_moving_wall_is_exact() {
    let (l, h, u_wall) = (6e-6, 2e-6, 2e-4);
    let mesh = common::rename_parts(
        rectangle([0.0, 0.0], l, h, 9, 4).unwrap(),
        channel_bc_parts(),
    );
    let effects = FluidEffects {
        shear_flow: true,
        ..Default::default()
    };
    let bc = FlowBoundaryConditions::default()
        .with("inlet", FluidBoundaryKind::NormalFlow { pressure: 0.0 })
        .with("outlet", FluidBoundaryKind::NormalFlow { pressure: 0.0 })
        .with("wall_bottom", FluidBoundaryKind::Wall)
        .with(
            "wall_top",
            FluidBoundaryKind::MovingWall {
                velocity: [u_wall, 0.0],
            },
        );
    let mut s = FluidSolver::new(
        mesh.clone(),
        vec![],
        params(1e-6, u_wall),
        effects,
        bc.clone(),
        None,
        Default::default(),
    )
    .unwrap();
    s.solve_flow(1e-3, &[]).unwrap();
    let err = mesh
        .nodes
        .iter()
        .zip(s.velocity())
        .map(|(x, v)| (v[0] - u_wall * x[1] / h).abs().max(v[1].abs()))
        .fold(0.0, f64::max);
    let pmax = s.pressure().iter().fold(0.0f64, |m, p| m.max(p.abs()));
    println!(
        "Couette: max |u - Uy/H|/U = {:.2e}, max |p|/(μU/H) = {:.2e}",
        err / u_wall,
        pmax / (1e-3 * u_wall / h)
    );
    assert!(err / u_wall < 1e-10);
    assert!(pmax / (1e-3 * u_wall / h) < 1e-9);
    // a moving wall without the shear_flow effect is refused, naming the flag
    let e = FluidSolver::new(
        mesh,
        vec![],
        params(1e-6, u_wall),
        FluidEffects::default(),
        bc,
        None,
        Default::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("shear_flow"), "{e}");
}
