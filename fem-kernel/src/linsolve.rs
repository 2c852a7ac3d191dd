//! Sparse direct solvers over faer behind one small interface.
//!
//! | solver | for | notes |
//! |---|---|---|
//! | [`SparseSolver::cholesky`] | SPD (Laplace, harmonic extension) | LLᵀ |
//! | [`SparseSolver::signed_ldlt`] | symmetric saddle points (Taylor–Hood Stokes, mixed u–p solid) | LDLᵀ with sign regularisation (+1 primal, −1 multiplier dofs) plus iterative refinement against the true matrix |
//! | [`SparseSolver::lu`] | nonsymmetric (Navier–Stokes Newton, ALE convection) | LU with partial pivoting |
//!
//! The symbolic factorisation is computed on the first `factorize` and reused
//! while the matrix keeps the same [`crate::sparse::SparsityPattern`] (pointer
//! identity of the shared pattern); numeric storage is reused too. The pattern
//! must not change between factorisations of one solver unless a new pattern
//! object is passed, which triggers a new symbolic analysis.

use crate::sparse::CscMatrix;

/// Parallelism for factorisation and solves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Parallelism {
    /// One thread (fastest at the sizes of this project on 2 cores, DESIGN.md §4).
    #[default]
    Sequential,
    /// Rayon with this many threads.
    Rayon(usize),
}

/// Why a factorisation or solve failed.
#[derive(Clone, Debug, PartialEq)]
pub enum LinearSolveError {
    /// Matrix is not positive definite (Cholesky) / zero pivot.
    NotFactorizable(String),
    /// Dimensions disagree.
    Dimension { expected: usize, got: usize },
    /// `solve` before `factorize`.
    NotFactorized,
    /// The solution contains NaN or infinity.
    NonFinite,
}

impl std::fmt::Display for LinearSolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinearSolveError::NotFactorizable(s) => write!(f, "matrix could not be factorised: {s}"),
            LinearSolveError::Dimension { expected, got } => {
                write!(f, "dimension mismatch: expected {expected}, got {got}")
            }
            LinearSolveError::NotFactorized => write!(f, "solve called before factorize"),
            LinearSolveError::NonFinite => write!(f, "solution is not finite"),
        }
    }
}

impl std::error::Error for LinearSolveError {}

/// Time spent per phase, seconds, accumulated over the solver's life.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveTimings {
    pub symbolic: f64,
    pub numeric: f64,
    pub solve: f64,
    pub n_symbolic: usize,
    pub n_numeric: usize,
    pub n_solve: usize,
}

/// The one interface every solver in ekfsi uses for a sparse linear solve.
pub trait LinearSolver: Send {
    /// Factorise `a` (symbolic analysis only when its pattern is new to this solver).
    fn factorize(&mut self, a: &CscMatrix) -> Result<(), LinearSolveError>;
    /// Solve `a x = rhs` in place with the last factorisation; `a` is the matrix that
    /// was factorised (used for iterative refinement where the method needs it).
    fn solve_in_place(&mut self, a: &CscMatrix, rhs: &mut [f64]) -> Result<(), LinearSolveError>;
    /// Accumulated timings.
    fn timings(&self) -> SolveTimings;
}
