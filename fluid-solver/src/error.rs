//! Errors of the fluid-plus-electric solver.

use fem_kernel::linsolve::LinearSolveError;

/// Why a fluid or potential operation failed. Messages name the field and the fix.
#[derive(Clone, Debug, PartialEq)]
pub enum FluidError {
    /// A parameter is out of range (`field` names it).
    InvalidParameter {
        field: &'static str,
        message: String,
    },
    /// The mesh or a boundary specification does not fit the solver.
    InvalidMesh(String),
    /// Array lengths disagree with the mesh / interface.
    Dimension {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    /// A sparse factorisation or solve failed.
    LinearSolve {
        stage: &'static str,
        source: LinearSolveError,
    },
    /// A computed field is not finite.
    NonFinite { field: &'static str },
    /// Newton / Picard iteration did not converge.
    NotConverged { iterations: usize, residual: f64 },
    /// An element has non-positive Jacobian on the (moved) mesh.
    InvertedElement { element: usize, min_det_j: f64 },
}

impl std::fmt::Display for FluidError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FluidError::InvalidParameter { field, message } => {
                write!(f, "invalid fluid parameter `{field}`: {message}")
            }
            FluidError::InvalidMesh(m) => write!(f, "fluid mesh/boundary problem: {m}"),
            FluidError::Dimension {
                field,
                expected,
                got,
            } => write!(
                f,
                "`{field}` has length {got}, expected {expected} (one entry per fluid node / interface node)"
            ),
            FluidError::LinearSolve { stage, source } => {
                write!(f, "linear solve failed in {stage}: {source}")
            }
            FluidError::NonFinite { field } => write!(
                f,
                "`{field}` is not finite: check the time step, the mesh quality and the boundary data"
            ),
            FluidError::NotConverged {
                iterations,
                residual,
            } => write!(
                f,
                "Navier–Stokes iteration did not converge in {iterations} iterations (residual {residual:.3e}): \
                 raise `max_nonlinear_iterations` or reduce the time step / Reynolds number"
            ),
            FluidError::InvertedElement { element, min_det_j } => write!(
                f,
                "fluid element {element} is inverted (min det J = {min_det_j:.3e}): the mesh motion is too large, remesh"
            ),
        }
    }
}

impl std::error::Error for FluidError {}

pub(crate) fn lin(stage: &'static str) -> impl Fn(LinearSolveError) -> FluidError {
    move |source| FluidError::LinearSolve { stage, source }
}
