//! Schäfer–Turek 2D-1 (Schäfer & Turek 1996, "Benchmark computations of laminar flow
//! around a cylinder"): channel [0, 2.2] × [0, 0.41] m, cylinder of diameter D = 0.1 m
//! centred at (0.2, 0.2), ν = 1e-3 m²/s, ρ = 1 kg/m³, parabolic inflow with maximum
//! 0.3 m/s (mean Ū = 0.2 m/s), Re = ŪD/ν = 20.
//!
//! c_D = 2 F_x/(ρŪ²D), c_L = 2 F_y/(ρŪ²D) with F the force of the fluid on the
//! cylinder; Δp = p(0.15, 0.2) − p(0.25, 0.2).

use crate::forces::InterfaceForces;
use crate::solver::FluidSolver;

/// Reference values of 2D-1 (Schäfer–Turek 1996; refined values of John 2004 /
/// Nabh 1998 as listed in the FEATFLOW benchmark pages).
pub mod reference {
    /// Drag coefficient.
    pub const DRAG: f64 = 5.57953523384;
    /// Lift coefficient.
    pub const LIFT: f64 = 0.010618948146;
    /// Pressure difference p(A1) − p(A2), Pa.
    pub const DELTA_P: f64 = 0.11752016697;
}

/// Drag and lift coefficients from the interface forces:
/// `c = 2F/(ρ Ū² D)` with F the net force of the fluid on the body (N/m).
pub fn drag_lift_coefficients(
    forces: &InterfaceForces,
    density: f64,
    mean_velocity: f64,
    diameter: f64,
) -> (f64, f64) {
    let f = forces.net_force();
    let q = 0.5 * density * mean_velocity * mean_velocity * diameter;
    (f[0] / q, f[1] / q)
}

/// Result of a Schäfer–Turek evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DragLift {
    /// Drag coefficient c_D.
    pub drag: f64,
    /// Lift coefficient c_L.
    pub lift: f64,
    /// p(0.15, 0.2) − p(0.25, 0.2), Pa.
    pub delta_p: f64,
}

/// Evaluate c_D, c_L and Δp of the 2D-1 benchmark from a solved fluid.
pub fn schafer_turek_2d1(solver: &mut FluidSolver, forces: &InterfaceForces) -> Option<DragLift> {
    let rho = solver.params().density;
    let (drag, lift) = drag_lift_coefficients(forces, rho, 0.2, 0.1);
    let p1 = solver.pressure_at([0.15, 0.2])?;
    let p2 = solver.pressure_at([0.25, 0.2])?;
    Some(DragLift {
        drag,
        lift,
        delta_p: p1 - p2,
    })
}
