//! The one interface every particle model offers the coupler adapters (the participant
//! protocol: `docs/architecture.md`).

use serde::{Deserialize, Serialize};

/// Why a solid step failed. Messages name the field and the fix.
#[derive(Clone, Debug, PartialEq)]
pub enum SolidError {
    /// Bad configuration or input (message names the field).
    Config(String),
    /// Newton did not converge (step, last residual).
    NotConverged {
        iterations: usize,
        residual: f64,
        message: String,
    },
    /// An element inverted (det F ≤ 0) and the line search could not avoid it.
    Inverted(String),
    /// The linear solver failed.
    LinearSolve(String),
    /// NaN or infinity appeared.
    NonFinite(String),
}

impl std::fmt::Display for SolidError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolidError::Config(s) => write!(f, "solid configuration: {s}"),
            SolidError::NotConverged {
                iterations,
                residual,
                message,
            } => write!(
                f,
                "solid Newton did not converge in {iterations} iterations (|r| = {residual:.3e}): {message}"
            ),
            SolidError::Inverted(s) => write!(f, "solid element inverted: {s}"),
            SolidError::LinearSolve(s) => write!(f, "solid linear solve failed: {s}"),
            SolidError::NonFinite(s) => write!(f, "solid produced a non-finite value: {s}"),
        }
    }
}

impl std::error::Error for SolidError {}

/// Interface kinematics returned by a solid step, in interface order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InterfaceKinematics {
    /// Displacement from the reference configuration (m).
    pub displacement: Vec<[f64; 2]>,
    /// Velocity ∂w/∂t (m/s).
    pub velocity: Vec<[f64; 2]>,
}

/// Checks an interface vector's length and the step for `interface_velocity`.
pub(crate) fn check_interface_input(
    dt: f64,
    w: &[[f64; 2]],
    n_interface: usize,
) -> Result<(), SolidError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SolidError::Config(format!(
            "dt: the time step must be positive and finite (s), got {dt}"
        )));
    }
    if w.len() != n_interface {
        return Err(SolidError::Config(format!(
            "interface_displacement: expected {n_interface} entries (one per interface node), got {}",
            w.len()
        )));
    }
    Ok(())
}

/// Checks a damping vector for [`ParticleModel::set_interface_damping`].
pub(crate) fn check_damping(damping: &[[f64; 2]], n_interface: usize) -> Result<(), SolidError> {
    if damping.len() != n_interface {
        return Err(SolidError::Config(format!(
            "interface damping: expected {n_interface} entries (one per interface node), got {}",
            damping.len()
        )));
    }
    if let Some(k) = damping
        .iter()
        .position(|a| !(a[0].is_finite() && a[1].is_finite() && a[0] >= 0.0 && a[1] >= 0.0))
    {
        return Err(SolidError::Config(format!(
            "interface damping at interface node {k} = {:?} must be finite and ≥ 0 (N s/m)",
            damping[k]
        )));
    }
    Ok(())
}

/// A particle model behind the coupler (neo-Hookean, SVK, linear, rigid).
///
/// Lifecycle of one time window: `save_state()`, then per coupling iteration
/// `restore_state()` + `solve_step(dt, forces)`, then `accept_step()` once
/// converged. `solve_step` always integrates from the last accepted state, so
/// repeated calls in a window are independent of each other (the previous
/// iterate is only used as Newton's initial guess).
pub trait ParticleModel: Send {
    /// Model name for logs.
    fn model_name(&self) -> String;
    /// Solid mesh node indices of the interface, in interface order.
    fn interface_nodes(&self) -> &[usize];
    /// Reference coordinates (m) of the interface nodes, in interface order.
    fn reference_interface_coords(&self) -> Vec<[f64; 2]>;
    /// Snapshot the accepted state (window start).
    fn save_state(&mut self);
    /// Return to the snapshot (before a coupling iteration).
    fn restore_state(&mut self);
    /// Advance from the accepted state by `dt` (s) under the interface nodal forces
    /// (N/m per interface node, exerted on the particle, interface order).
    fn solve_step(
        &mut self,
        dt: f64,
        interface_forces: &[[f64; 2]],
    ) -> Result<InterfaceKinematics, SolidError>;
    /// Robin–Neumann coupling: the lumped interface damping `α` (N s/m per unit depth, per
    /// interface node and component, interface order, ≥ 0) that
    /// [`ParticleModel::solve_step_robin`] applies. Default: not supported (error).
    fn set_interface_damping(&mut self, _damping: &[[f64; 2]]) -> Result<(), SolidError> {
        Err(SolidError::Config(format!(
            "interface_condition: the {} model does not support the Robin–Neumann interface \
             condition; use dirichlet_neumann",
            self.model_name()
        )))
    }
    /// Like [`ParticleModel::solve_step`], with the Robin interface condition
    /// `σₛn + α vₛ = f + f_R`: the implicit damping force `−α vₛ` of the solid's own
    /// end-of-window interface velocity (its time integrator's `∂vₛ/∂w` in the tangent) and
    /// the Robin force `robin_forces` (N/m per interface node, `= α v_k` from the coupler) are
    /// added at the end of the step. Neither enters the load history nor the (Newmark)
    /// initial acceleration, so when the coupling converges (`vₛ = v_k`) the step is
    /// exactly the Dirichlet–Neumann one. Requires [`ParticleModel::set_interface_damping`].
    /// Default: not supported (error).
    fn solve_step_robin(
        &mut self,
        _dt: f64,
        _interface_forces: &[[f64; 2]],
        _robin_forces: &[[f64; 2]],
    ) -> Result<InterfaceKinematics, SolidError> {
        Err(SolidError::Config(format!(
            "interface_condition: the {} model does not support the Robin–Neumann interface \
             condition; use dirichlet_neumann",
            self.model_name()
        )))
    }
    /// The end-of-step interface velocity (m/s, interface order) that this solid's time
    /// integrator ([`crate::kinematics`]) assigns to the end-of-step interface displacement
    /// `interface_displacement` (m) from the accepted state (the window start): BDF2
    /// `a₀ (w − wₙ) + a₂ (wₙ₋₁ − wₙ)`, Newmark `vₙ + Δt (aₙ + a(w))/2`. It equals the velocity
    /// `solve_step` returns for the same displacement, and does not change the state.
    fn interface_velocity(
        &self,
        dt: f64,
        interface_displacement: &[[f64; 2]],
    ) -> Result<Vec<[f64; 2]>, SolidError>;
    /// The time integrator ([`crate::kinematics`]).
    fn time_integration(&self) -> crate::kinematics::TimeIntegration;
    /// Make the last `solve_step` result the accepted state.
    fn accept_step(&mut self);
    /// Time (s) of the accepted state.
    fn time(&self) -> f64;
    /// Displacement (m) of every mesh node, current (last solved) state.
    fn displacement(&self) -> Vec<[f64; 2]>;
    /// Velocity (m/s) of every mesh node, current state.
    fn velocity(&self) -> Vec<[f64; 2]>;
    /// Pressure (Pa) per mesh vertex for mixed models, `None` otherwise.
    fn pressure(&self) -> Option<Vec<f64>>;
    /// Current area (m² per unit depth).
    fn area(&self) -> f64;
    /// Current centroid (m).
    fn centroid(&self) -> [f64; 2];
    /// Area-averaged velocity (m/s), seed eq. (13): `∫ ∂w/∂t dΩ / ∫ dΩ`.
    fn mean_velocity(&self) -> [f64; 2];
    /// Orientation (rad, in (−π/2, π/2]): angle from +x of the major principal
    /// axis of the current shape's second moment of area about its centroid
    /// (for a capsule, its long axis). Report it so a drift from a symmetric
    /// state is visible (docs/architecture.md, "Coupling a free particle").
    fn orientation(&self) -> f64;
    /// The state between two windows for a checkpoint ([`crate::state`]); `None` when the
    /// model cannot export it. Call between windows (after `accept_step`).
    fn export_state(&self) -> Option<crate::SolidModelState> {
        None
    }
    /// Continues from a state written by `export_state` of a model built from the same
    /// configuration (mesh, material, integrator).
    fn import_state(&mut self, _state: crate::SolidModelState) -> Result<(), SolidError> {
        Err(SolidError::Config(format!(
            "the {} model cannot import a checkpointed state",
            self.model_name()
        )))
    }
}

/// Major principal-axis angle (rad, in (−π/2, π/2]) of second moments
/// `(I_xx, I_yy, I_xy) = ∫ (dx², dy², dx·dy)` about the centroid.
pub fn principal_axis_angle(ixx: f64, iyy: f64, ixy: f64) -> f64 {
    let th = 0.5 * (2.0 * ixy).atan2(ixx - iyy);
    if th <= -std::f64::consts::FRAC_PI_2 {
        th + std::f64::consts::PI
    } else {
        th
    }
}
