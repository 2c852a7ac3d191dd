//! Schäfer & Turek (1996) benchmark 2D-1, steady Navier–Stokes at Re = 20:
//! channel [0, 2.2] × [0, 0.41] m, cylinder D = 0.1 m at (0.2, 0.2), ρ = 1 kg/m³,
//! μ = 1e-3 Pa s, parabolic inflow with maximum 0.3 m/s, outlet "normal flow, zero
//! pressure" (equivalent to do-nothing for the developed outflow profile).
//! Reference (John 2004 / FEATFLOW): c_D = 5.57953523384, c_L = 0.010618948146,
//! Δp = p(0.15, 0.2) − p(0.25, 0.2) = 0.11752016697 Pa.
//! Mesh: O-grid around the cylinder in [0, 0.41]² (`ns` cells per side, `nr`
//! radial) plus a graded downstream block.

mod common;

use fluid_solver::benchmark::{reference, schafer_turek_2d1};
use fluid_solver::*;

fn run(ns: usize, nr: usize, nx: usize) -> (fluid_solver::benchmark::DragLift, usize) {
    let mesh = common::schafer_turek_mesh(ns, nr, nx);
    let iface = common::interface_nodes_ccw(&mesh, [0.2, 0.2]);
    let params = FluidParams {
        density: 1.0,
        viscosity: 1e-3,
        permittivity: 0.0,
        zeta_particle: 0.0,
        zeta_wall: 0.0,
        length_scale: 0.1,
        velocity_scale: 0.2,
    };
    let effects = FluidEffects {
        fluid_inertia: true,
        convection: true,
        pressure_flow: true,
        ..Default::default()
    };
    let bc = FlowBoundaryConditions::seed_channel().with(
        "inlet",
        FluidBoundaryKind::Inflow(InflowProfile::Parabolic { max_velocity: 0.3 }),
    );
    let n_if = iface.len();
    let mut s =
        FluidSolver::new(mesh, iface, params, effects, bc, None, Default::default()).unwrap();
    let forces = s.solve_steady(&vec![[0.0; 2]; n_if]).unwrap();
    let r = schafer_turek_2d1(&mut s, &forces).unwrap();
    (r, s.dofs().n_dofs())
}

#[test]
fn schafer_turek_2d1_drag_lift_pressure_difference() {
    let levels = [(16usize, 12usize, 40usize), (24, 18, 60), (32, 24, 80)];
    let mut last = None;
    for &(ns, nr, nx) in &levels {
        let (r, n) = run(ns, nr, nx);
        println!(
            "ns={ns:3} nr={nr:3} nx={nx:3} dofs={n:7}: c_D = {:.6} ({:+.3e}), c_L = {:.6} ({:+.3e}), Δp = {:.6} ({:+.3e})",
            r.drag,
            r.drag / reference::DRAG - 1.0,
            r.lift,
            r.lift / reference::LIFT - 1.0,
            r.delta_p,
            r.delta_p / reference::DELTA_P - 1.0
        );
        last = Some(r);
    }
    let r = last.unwrap();
    assert!((r.drag / reference::DRAG - 1.0).abs() < 2e-3);
    assert!((r.delta_p / reference::DELTA_P - 1.0).abs() < 5e-3);
    assert!((r.lift / reference::LIFT - 1.0).abs() < 5e-2);
}
