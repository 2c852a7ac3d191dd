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
//!
//! Signed LDLᵀ details (measured on Taylor–Hood Stokes, see the tests):
//! * pivots of the wrong sign, or below `ε·S`, become `±δ·S` with `δ = 1e-10`,
//!   `ε = 1e-13` and `S` the largest Schur-complement estimate `Σ a_ij²/|a_ii|`
//!   of the multiplier rows, so the regularisation is unit-independent;
//! * a row whose only nonzero is its diagonal (eliminated Dirichlet dof, pinned
//!   pressure) keeps its diagonal's sign whatever the caller's sign says;
//! * iterative refinement is driven by the componentwise backward error
//!   `maxᵢ |b − Ax|ᵢ / (|A||x| + |b|)ᵢ`: up to 3 steps, stopping at ≤ 1e-12 or on
//!   stagnation; a final error above 1e-8 is [`LinearSolveError::Inaccurate`].
//!
//! Fill-reducing orderings for Cholesky/LDLᵀ: [`FillOrdering`] (dof-graph AMD,
//! AMD on dof groups such as mesh nodes, or a given permutation). Caller-owned
//! faer scratch (`MemBuffer`) is allocated with the symbolic analysis and reused.

use crate::sparse::CscMatrix;

/// Parallelism for factorisation and solves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Parallelism {
    /// One thread.
    #[default]
    Sequential,
    /// Rayon with this many threads, for factorisation and solves.
    Rayon(usize),
    /// Rayon with `threads` for the numeric factorisation of matrices of at least
    /// `min_dofs` unknowns (and of Cholesky/LDLᵀ only: faer's supernodal kernels are
    /// where the threads pay), one thread otherwise and for every triangular solve.
    Auto { threads: usize, min_dofs: usize },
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
    /// After iterative refinement the componentwise backward error is still
    /// above the solver's tolerance (wrong LDLᵀ signs, or a singular matrix).
    Inaccurate { backward_error: f64, tolerance: f64 },
}

impl std::fmt::Display for LinearSolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinearSolveError::NotFactorizable(s) => {
                write!(f, "matrix could not be factorised: {s}")
            }
            LinearSolveError::Dimension { expected, got } => {
                write!(f, "dimension mismatch: expected {expected}, got {got}")
            }
            LinearSolveError::NotFactorized => write!(f, "solve called before factorize"),
            LinearSolveError::NonFinite => write!(f, "solution is not finite"),
            LinearSolveError::Inaccurate {
                backward_error,
                tolerance,
            } => write!(
                f,
                "solution inaccurate after iterative refinement: backward error {backward_error:e} > {tolerance:e}; check the LDLᵀ signs (+1 primal, −1 multiplier dofs) and that the matrix is nonsingular (e.g. pressure fixed in enclosed flow)"
            ),
        }
    }
}

impl std::error::Error for LinearSolveError {}

/// Time spent per phase, seconds, accumulated over the solver's life.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveTimings {
    /// Ordering + symbolic analysis (on another thread when started by
    /// [`SparseSolver::analyse_in_background`]).
    pub symbolic: f64,
    /// Time a factorisation waited for a background analysis to finish.
    pub analysis_wait: f64,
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

use crate::sparse::SparsityPattern;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::lu::{
    factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::{Conj, MatMut, Par, Side};
use std::sync::Arc;
use std::time::Instant;

impl Parallelism {
    /// The faer parallelism of a factorisation of an `n × n` matrix.
    pub fn for_factorization(self, n: usize) -> Par {
        match self {
            Parallelism::Sequential => Par::Seq,
            Parallelism::Rayon(k) => Par::rayon(k),
            Parallelism::Auto { threads, min_dofs } if n >= min_dofs && threads > 1 => {
                Par::rayon(threads)
            }
            Parallelism::Auto { .. } => Par::Seq,
        }
    }

    /// The faer parallelism of a triangular solve.
    pub fn for_solve(self) -> Par {
        match self {
            Parallelism::Rayon(k) => Par::rayon(k),
            _ => Par::Seq,
        }
    }
}

/// Which factorisation a [`SparseSolver`] computes.
#[derive(Clone, Debug, PartialEq)]
pub enum SolverKind {
    /// `A = L Lᵀ` (symmetric positive definite `A`).
    Cholesky,
    /// `A = L D Lᵀ` with dynamic sign regularisation: `signs[i] = +1` on primal
    /// dofs, `−1` on multiplier/pressure dofs. Pivots with the wrong sign or
    /// smaller than `ε·scale` are replaced by `±δ·scale`; iterative refinement
    /// against the true matrix recovers the accuracy.
    SignedLdlt { signs: Vec<i8> },
    /// `P A Q = L U` with partial pivoting (nonsymmetric `A`).
    Lu,
}

/// Outcome of the last [`LinearSolver::solve_in_place`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveReport {
    /// Iterative-refinement steps that were accepted.
    pub refinement_steps: usize,
    /// `‖b − A x‖₂ / ‖b‖₂` of the returned solution (computed only when refinement
    /// is enabled; 0 when `b = 0`, −1 when not computed).
    pub relative_residual: f64,
    /// Componentwise backward error `maxᵢ |b − A x|ᵢ / (|A| |x| + |b|)ᵢ` (Oettli–Prager),
    /// the measure refinement drives to machine precision; −1 when not computed.
    /// Unlike the relative residual it is insensitive to badly scaled rows.
    pub backward_error: f64,
}

/// Outcome of [`SparseSolver::solve_with_held_factor`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeldFactorReport {
    /// Triangular-solve pairs with the held factor (GMRES iterations) spent.
    pub iterations: usize,
    /// Componentwise backward error `maxᵢ |b − A x|ᵢ / (|A| |x| + |b|)ᵢ` of the last iterate
    /// against the matrix given (not the factorised one).
    pub backward_error: f64,
    /// Whether it reached the solver's refinement target (default 1e-12) within the limit;
    /// when not, the right-hand side was left as it was.
    pub converged: bool,
}

/// Sizes that determine the memory a factorisation needs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FactorFootprint {
    /// Matrix dimension.
    pub n: usize,
    /// Stored entries of the matrix.
    pub matrix_nnz: usize,
    /// Stored values of the factor `L` (Cholesky/LDLᵀ, supernodal storage
    /// including explicit zeros). 0 for LU: faer 0.24 does not expose the LU fill.
    pub factor_nnz: usize,
    /// Bytes of caller-owned scratch (faer `StackReq`) held for factorise + solve.
    pub scratch_bytes: usize,
}

impl FactorFootprint {
    /// Approximate bytes of the factor values (f64) plus the scratch held.
    /// Supernodal row indices are stored per supernode and are not counted; the
    /// scratch is an upper bound (faer touches only what a phase needs).
    pub fn approx_bytes(&self) -> usize {
        self.factor_nnz * 8 + self.scratch_bytes
    }
}

/// When a solver with refinement on measures the backward error of a solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AccuracyCheck {
    /// Every solve: refinement driven by the backward error each time.
    EverySolve,
    /// The first solve after each factorisation runs the checked refinement; when it
    /// reached the refinement target, later solves with the same factors repeat that
    /// many refinement steps unchecked (0 steps: one triangular solve pair). The error
    /// contraction of a refinement step is a property of the factors, not of the
    /// right-hand side, so a right-hand side of the same problem is solved as
    /// accurately. When the first solve stopped above the target (stagnation), every
    /// later solve is checked.
    #[default]
    AfterFactorization,
}

/// Storage of the Cholesky/LDLᵀ factor (faer's two numeric kernels).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FactorStorage {
    /// The solver kind's default: supernodal for Cholesky, faer's flop-ratio choice
    /// for the signed LDLᵀ.
    #[default]
    Default,
    /// faer picks by the flop-per-entry ratio of the symbolic factor.
    Auto,
    /// Column by column (sparse kernels only).
    Simplicial,
    /// Dense blocks of columns with the same structure (BLAS-3 kernels).
    Supernodal,
}

/// Fill-reducing ordering for the symmetric factorisations.
#[derive(Clone, Debug, PartialEq)]
pub enum FillOrdering {
    /// Approximate minimum degree on the dof graph (faer's AMD).
    Amd,
    /// AMD on the graph of dof groups (e.g. one group per mesh node holding its
    /// velocity components and, at vertices, the pressure), expanded to dofs with
    /// each group contiguous: faster analysis and wider supernodes for
    /// multi-field systems. `group_of_dof[i]` is the group of dof `i`; groups are
    /// `0..n_groups`, every group non-empty. Within a group, primal (`+1`) dofs
    /// precede multiplier (`−1`) dofs for the signed LDLᵀ, then dof order.
    GroupedAmd { group_of_dof: Vec<usize> },
    /// A given permutation: `fwd[k]` is the dof eliminated k-th.
    Custom { fwd: Vec<usize> },
}

/// Dof permutation (`fwd[k]` = the dof eliminated k-th) from AMD on the quotient
/// graph of `pattern` under `group_of_dof`, each group expanded contiguously
/// (primal dofs before multiplier dofs when `signs` is given).
pub fn grouped_amd_ordering(
    pattern: &SparsityPattern,
    group_of_dof: &[usize],
    signs: Option<&[i8]>,
) -> Result<Vec<usize>, LinearSolveError> {
    let n = pattern.n();
    if group_of_dof.len() != n {
        return Err(LinearSolveError::Dimension {
            expected: n,
            got: group_of_dof.len(),
        });
    }
    let ng = group_of_dof.iter().copied().max().map_or(0, |m| m + 1);
    // Members of each group (CSR-like), in dof order.
    let mut start = vec![0usize; ng + 1];
    for &g in group_of_dof {
        start[g + 1] += 1;
    }
    for g in 0..ng {
        if start[g + 1] == 0 {
            return Err(LinearSolveError::NotFactorizable(format!(
                "FillOrdering::GroupedAmd: group {g} has no dof; number groups 0..n_groups without gaps"
            )));
        }
        start[g + 1] += start[g];
    }
    let mut members = vec![0usize; n];
    let mut fill = start.clone();
    for (i, &g) in group_of_dof.iter().enumerate() {
        members[fill[g]] = i;
        fill[g] += 1;
    }
    // Quotient graph without self loops, columns sorted and de-duplicated.
    let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
    let mut qcp = Vec::with_capacity(ng + 1);
    qcp.push(0usize);
    let mut qri: Vec<usize> = Vec::with_capacity(pattern.nnz() / 2);
    let mut mark = vec![usize::MAX; ng];
    for g in 0..ng {
        let col_start = qri.len();
        for &j in &members[start[g]..start[g + 1]] {
            for &i in &ri[cp[j]..cp[j + 1]] {
                let h = group_of_dof[i];
                if h != g && mark[h] != g {
                    mark[h] = g;
                    qri.push(h);
                }
            }
        }
        qri[col_start..].sort_unstable();
        qcp.push(qri.len());
    }
    let nnz = qri.len();
    let graph = faer::sparse::SymbolicSparseColMatRef::new_checked(ng, ng, &qcp, None, &qri);
    let mut perm = vec![0usize; ng];
    let mut perm_inv = vec![0usize; ng];
    let mut buf = MemBuffer::try_new(faer::sparse::linalg::amd::order_scratch::<usize>(ng, nnz))
        .map_err(|_| {
            LinearSolveError::NotFactorizable("out of memory for the AMD ordering".into())
        })?;
    faer::sparse::linalg::amd::order(
        &mut perm,
        &mut perm_inv,
        graph,
        Default::default(),
        MemStack::new(&mut buf),
    )
    .map_err(|e| LinearSolveError::NotFactorizable(format!("AMD ordering failed: {e:?}")))?;
    let mut fwd = Vec::with_capacity(n);
    for &g in &perm {
        let m = &members[start[g]..start[g + 1]];
        match signs {
            Some(sg) => {
                fwd.extend(m.iter().copied().filter(|&i| sg[i] >= 0));
                fwd.extend(m.iter().copied().filter(|&i| sg[i] < 0));
            }
            None => fwd.extend_from_slice(m),
        }
    }
    Ok(fwd)
}

/// The faer parallelism of a numeric factorisation of an `n × n` matrix of `kind`.
fn factor_par(par: Parallelism, kind: &SolverKind, n: usize) -> Par {
    match (par, kind) {
        (Parallelism::Auto { .. }, SolverKind::Lu) => Par::Seq,
        (p, _) => p.for_factorization(n),
    }
}

/// Inverse of a permutation of `0..n`, or an error naming the defect.
fn inverse_permutation(fwd: &[usize], n: usize) -> Result<Vec<usize>, LinearSolveError> {
    if fwd.len() != n {
        return Err(LinearSolveError::Dimension {
            expected: n,
            got: fwd.len(),
        });
    }
    let mut inv = vec![usize::MAX; n];
    for (k, &i) in fwd.iter().enumerate() {
        if i >= n || inv[i] != usize::MAX {
            return Err(LinearSolveError::NotFactorizable(format!(
                "ordering is not a permutation of 0..{n}: entry {k} = {i} is out of range or repeated"
            )));
        }
        inv[i] = k;
    }
    Ok(inv)
}

enum Symbolic {
    None,
    Cholesky(SymbolicCholesky<usize>),
    Lu(SymbolicLu<usize>),
}

/// What an analysis depends on: the solver's kind, ordering and storage choices (a copy,
/// so that [`SparseSolver::analyse_in_background`] can run it on another thread).
#[derive(Clone)]
struct AnalysisRecipe {
    kind: SolverKind,
    ordering: FillOrdering,
    storage: FactorStorage,
    prepermute: bool,
    par: Parallelism,
}

/// Buffers an analysis sizes: the factor's values and faer's factor and solve scratch
/// (reused when big enough).
#[derive(Default)]
struct AnalysisBuffers {
    l_values: Vec<f64>,
    factor_buf: Option<(MemBuffer, usize)>,
    solve_buf: Option<(MemBuffer, usize)>,
}

/// The ordering and symbolic factor of one pattern, with its buffers sized.
struct Analysis {
    pattern: Arc<SparsityPattern>,
    symbolic: Symbolic,
    pre: Option<Prepermuted>,
    buffers: AnalysisBuffers,
    /// Wall time of the analysis, s.
    seconds: f64,
    /// The factor's length went to the waiting thread, which allocates its storage
    /// (`buffers.l_values` is then empty).
    factor_len_sent: bool,
}

/// An analysis running on its own thread for `pattern`.
struct PendingAnalysis {
    pattern: Arc<SparsityPattern>,
    handle: std::thread::JoinHandle<Result<Analysis, LinearSolveError>>,
    /// The factor's length, sent once the symbolic factor exists (prepermuted path):
    /// the waiting thread then zeroes the factor's storage while the analysis builds the
    /// lower triangle.
    factor_len: std::sync::mpsc::Receiver<usize>,
}

impl AnalysisRecipe {
    /// The analysis of `pattern`; with `factor_len`, the factor's length is sent there as
    /// soon as it is known and the factor's storage is left to the receiver.
    fn analyse(
        &self,
        pattern: Arc<SparsityPattern>,
        mut buffers: AnalysisBuffers,
        factor_len: Option<&std::sync::mpsc::Sender<usize>>,
    ) -> Result<Analysis, LinearSolveError> {
        let t = Instant::now();
        let n = pattern.n();
        let sym = pattern.as_faer();
        let perm_fwd = match &self.ordering {
            FillOrdering::Amd => None,
            FillOrdering::Custom { fwd } => Some(fwd.clone()),
            FillOrdering::GroupedAmd { group_of_dof } => Some(grouped_amd_ordering(
                &pattern,
                group_of_dof,
                match &self.kind {
                    SolverKind::SignedLdlt { signs } => Some(signs.as_slice()),
                    _ => None,
                },
            )?),
        };
        let perm_inv = match &perm_fwd {
            Some(fwd) => Some(inverse_permutation(fwd, n)?),
            None => None,
        };
        let threshold = match (self.storage, &self.kind) {
            (FactorStorage::Auto, _) => SupernodalThreshold::AUTO,
            (FactorStorage::Simplicial, _) => SupernodalThreshold::FORCE_SIMPLICIAL,
            (FactorStorage::Supernodal, _) => SupernodalThreshold::FORCE_SUPERNODAL,
            // SPD: supernodal is faster on every P2 matrix measured
            // (potential, n = 9980: numeric 14.4 → 8.0 ms).
            (_, SolverKind::Cholesky) => SupernodalThreshold::FORCE_SUPERNODAL,
            // Sign-regularised LDLᵀ: keep faer's choice; forcing
            // supernodal on the 6.4k-dof mixed solid tangent halved
            // its numeric time but made the refined solve miss the
            // accuracy check more often (55 LU fallbacks in 5 windows).
            _ => SupernodalThreshold::AUTO,
        };
        let params = || CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        };
        let mut pre = None;
        let symbolic = match self.kind {
            SolverKind::Cholesky | SolverKind::SignedLdlt { .. } => {
                // A given permutation: analyse P A Pᵀ in the identity order straight away
                // (what faer does itself with a custom ordering: the same elimination
                // tree, column counts and supernodal choice).
                let direct = match (&perm_fwd, &perm_inv) {
                    (Some(f), Some(i)) if self.prepermute => {
                        Prepermuted::analyse(&pattern, f, i, params(), None, factor_len)
                    }
                    _ => None,
                };
                match direct {
                    Some((p, identity)) => {
                        pre = Some(p);
                        Symbolic::Cholesky(identity)
                    }
                    None => {
                        let ordered = factorize_symbolic_cholesky(
                            sym,
                            Side::Lower,
                            match (&perm_fwd, &perm_inv) {
                                (Some(f), Some(i)) => {
                                    SymmetricOrdering::Custom(PermRef::new_checked(f, i, n))
                                }
                                _ => SymmetricOrdering::Amd,
                            },
                            params(),
                        )
                        .map_err(|e| {
                            LinearSolveError::NotFactorizable(format!(
                                "symbolic Cholesky failed: {e:?}"
                            ))
                        })?;
                        // AMD: faer's ordering (and its flop estimate, which picks the
                        // storage) comes with this analysis; the prepermuted one is
                        // checked against it.
                        let direct = match ordered.perm() {
                            Some(p) if self.prepermute => {
                                let (f, i) = p.arrays();
                                Prepermuted::analyse(
                                    &pattern,
                                    f,
                                    i,
                                    params(),
                                    Some(&ordered),
                                    factor_len,
                                )
                            }
                            _ => None,
                        };
                        match direct {
                            Some((p, identity)) => {
                                pre = Some(p);
                                Symbolic::Cholesky(identity)
                            }
                            None => Symbolic::Cholesky(ordered),
                        }
                    }
                }
            }
            SolverKind::Lu => Symbolic::Lu(
                factorize_symbolic_lu(sym, LuSymbolicParams::default()).map_err(|e| {
                    LinearSolveError::NotFactorizable(format!("symbolic LU failed: {e:?}"))
                })?,
            ),
        };
        // Prepermuted::analyse sends the length once it returns the analysis it used
        let factor_len_sent = factor_len.is_some() && pre.is_some();
        let (par, spar) = (factor_par(self.par, &self.kind, n), self.par.for_solve());
        let (freq, sreq) = match &symbolic {
            Symbolic::Cholesky(s) => {
                buffers.l_values.clear();
                if !factor_len_sent {
                    buffers.l_values.resize(s.len_val(), 0.0);
                }
                let f = match self.kind {
                    SolverKind::Cholesky => {
                        s.factorize_numeric_llt_scratch::<f64>(par, Default::default())
                    }
                    _ => s.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
                };
                (f, s.solve_in_place_scratch::<f64>(1, spar))
            }
            Symbolic::Lu(s) => (
                s.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
                s.solve_in_place_scratch::<f64>(1, spar),
            ),
            Symbolic::None => unreachable!("symbolic analysis just set"),
        };
        SparseSolver::ensure_buf(&mut buffers.factor_buf, freq)?;
        SparseSolver::ensure_buf(&mut buffers.solve_buf, sreq)?;
        Ok(Analysis {
            pattern,
            symbolic,
            pre,
            buffers,
            seconds: t.elapsed().as_secs_f64(),
            factor_len_sent,
        })
    }
}

/// Sparse direct solver over faer 0.24 (see the module docs).
///
/// ```
/// use std::sync::Arc;
/// use fem_kernel::sparse::{CscMatrix, SparsityPattern};
/// use fem_kernel::linsolve::{LinearSolver, Parallelism, SparseSolver};
/// let cliques = [vec![0usize, 1], vec![1, 2]];
/// let pat = Arc::new(SparsityPattern::from_cliques(3, cliques.iter().map(|c| c.as_slice())));
/// let mut a = CscMatrix::zeros(pat);
/// for (i, j, v) in [(0, 0, 2.0), (1, 1, 2.0), (2, 2, 2.0), (0, 1, -1.0), (1, 0, -1.0), (1, 2, -1.0), (2, 1, -1.0)] {
///     a.add(i, j, v);
/// }
/// let mut s = SparseSolver::cholesky(Parallelism::Sequential);
/// s.factorize(&a).unwrap();
/// let mut x = vec![1.0, 0.0, 1.0];
/// s.solve_in_place(&a, &mut x).unwrap();
/// assert!((x[0] - 1.0).abs() < 1e-14 && (x[1] - 1.0).abs() < 1e-14);
/// ```
pub struct SparseSolver {
    kind: SolverKind,
    par: Parallelism,
    /// Maximum refinement steps per solve.
    max_refinement: usize,
    /// Largest acceptable backward error after refinement.
    accuracy_tolerance: f64,
    /// Refinement stops once the backward error is below this.
    refinement_target: f64,
    /// Relative regularisation value δ (LDLᵀ), see [`SparseSolver::with_regularization`].
    reg_delta: f64,
    /// Relative regularisation threshold ε (LDLᵀ), see [`SparseSolver::with_regularization`].
    reg_epsilon: f64,
    ordering: FillOrdering,
    storage: FactorStorage,
    check: AccuracyCheck,
    /// Refinement steps that brought the checked solve after the last factorisation to
    /// the target (`None`: not verified yet, or not reached: check every solve).
    verified_steps: Option<usize>,
    /// Dofs whose pivot the last signed LDLᵀ replaced by ±δ (empty for the other kinds).
    regularized_pivots: Vec<usize>,
    pattern: Option<Arc<SparsityPattern>>,
    /// An analysis running in the background ([`SparseSolver::analyse_in_background`]).
    pending: Option<PendingAnalysis>,
    symbolic: Symbolic,
    /// Cholesky/LDLᵀ: the matrix in elimination order (see [`Prepermuted`]); `None` for
    /// LU and before the first analysis.
    pre: Option<Prepermuted>,
    /// Build [`Prepermuted`] with the symbolic analysis (always, except in the tests that
    /// compare the two paths).
    prepermute: bool,
    l_values: Vec<f64>,
    lu_numeric: NumericLu<usize, f64>,
    factor_buf: Option<(MemBuffer, usize)>,
    solve_buf: Option<(MemBuffer, usize)>,
    factorized: bool,
    work_x: Vec<f64>,
    work_r: Vec<f64>,
    work_b: Vec<f64>,
    work_t: Vec<f64>,
    /// GMRES basis, preconditioned directions and row scales of
    /// [`SparseSolver::solve_with_held_factor`].
    krylov_v: Vec<f64>,
    krylov_z: Vec<f64>,
    krylov_scale: Vec<f64>,
    effective_signs: Vec<i8>,
    timings: SolveTimings,
    last_report: SolveReport,
}

impl std::fmt::Debug for SparseSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseSolver")
            .field("kind", &self.kind_name())
            .field("par", &self.par)
            .field("factorized", &self.factorized)
            .field("timings", &self.timings)
            .finish()
    }
}

impl SparseSolver {
    fn with_kind(kind: SolverKind, par: Parallelism, max_refinement: usize) -> Self {
        SparseSolver {
            kind,
            par,
            max_refinement,
            accuracy_tolerance: 1e-8,
            refinement_target: 1e-12,
            reg_delta: 1e-10,
            reg_epsilon: 1e-13,
            ordering: FillOrdering::Amd,
            storage: FactorStorage::Default,
            check: AccuracyCheck::AfterFactorization,
            verified_steps: None,
            regularized_pivots: Vec::new(),
            pattern: None,
            pending: None,
            symbolic: Symbolic::None,
            pre: None,
            prepermute: true,
            l_values: Vec::new(),
            lu_numeric: NumericLu::new(),
            factor_buf: None,
            solve_buf: None,
            factorized: false,
            work_x: Vec::new(),
            work_r: Vec::new(),
            work_b: Vec::new(),
            work_t: Vec::new(),
            krylov_v: Vec::new(),
            krylov_z: Vec::new(),
            krylov_scale: Vec::new(),
            effective_signs: Vec::new(),
            timings: SolveTimings::default(),
            last_report: SolveReport {
                refinement_steps: 0,
                relative_residual: -1.0,
                backward_error: -1.0,
            },
        }
    }

    /// Sparse Cholesky `LLᵀ` for symmetric positive definite matrices (only the
    /// lower triangle is read). No refinement by default.
    pub fn cholesky(par: Parallelism) -> Self {
        Self::with_kind(SolverKind::Cholesky, par, 0)
    }

    /// Sparse `LDLᵀ` with dynamic sign regularisation for symmetric saddle-point
    /// matrices: `signs[i] = +1` on primal (velocity/displacement) dofs, `−1` on
    /// multiplier (pressure) dofs; `signs.len()` must equal the matrix dimension.
    /// Each solve runs up to 3 steps of iterative refinement against the true
    /// matrix, stopping when the componentwise backward error is ≤ 1e-12 or
    /// stops improving. A row whose only
    /// nonzero is its diagonal (an eliminated Dirichlet dof, a pinned pressure
    /// with diagonal 1) takes the sign of that diagonal instead of `signs[i]`.
    pub fn signed_ldlt(signs: Vec<i8>, par: Parallelism) -> Self {
        Self::with_kind(SolverKind::SignedLdlt { signs }, par, 3)
    }

    /// Sparse LU with partial pivoting for nonsymmetric matrices. No refinement by default.
    pub fn lu(par: Parallelism) -> Self {
        Self::with_kind(SolverKind::Lu, par, 0)
    }

    /// Set the maximum number of iterative-refinement steps per solve (0 disables
    /// refinement and the residual check).
    pub fn with_refinement(mut self, max_steps: usize) -> Self {
        self.max_refinement = max_steps;
        self
    }

    /// Fill-reducing ordering of the Cholesky/LDLᵀ factorisation (default
    /// [`FillOrdering::Amd`]). LU always uses faer's COLAMD column ordering with
    /// partial pivoting and ignores this.
    pub fn with_ordering(mut self, ordering: FillOrdering) -> Self {
        self.ordering = ordering;
        self.pattern = None;
        self.cancel_background_analysis();
        self
    }

    /// Refinement steps the checked solve after the last factorisation verified (`None`: not
    /// verified yet, or every solve is checked). With [`SparseSolver::set_verified_steps`], a
    /// checkpoint that refactorises the same matrix continues exactly as the solver that wrote it.
    pub fn verified_steps(&self) -> Option<usize> {
        self.verified_steps
    }

    /// Restores [`SparseSolver::verified_steps`] after refactorising the matrix it was
    /// verified for (restart from a checkpoint).
    pub fn set_verified_steps(&mut self, steps: Option<usize>) {
        self.verified_steps = steps;
    }

    /// When the backward error is measured (default [`AccuracyCheck::AfterFactorization`]).
    pub fn with_accuracy_check(mut self, check: AccuracyCheck) -> Self {
        self.check = check;
        self
    }

    /// Storage of the Cholesky/LDLᵀ factor (default [`FactorStorage::Default`]); LU ignores it.
    pub fn with_factor_storage(mut self, storage: FactorStorage) -> Self {
        self.storage = storage;
        self.pattern = None;
        self.cancel_background_analysis();
        self
    }

    /// Whether the current symbolic factor is supernodal (false for LU or before analysis).
    pub fn is_supernodal(&self) -> bool {
        matches!(&self.symbolic, Symbolic::Cholesky(c)
            if matches!(c.raw(), faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Supernodal(_)))
    }

    /// Pivots of the last signed LDLᵀ factorisation that were replaced by `±δ`
    /// (wrong sign or below `ε`), as dof indices; empty means the factors are those of
    /// the matrix itself.
    pub fn regularized_pivots(&self) -> &[usize] {
        &self.regularized_pivots
    }

    /// Refinement stops once the componentwise backward error is at or below
    /// `target` (default 1e-12, far below any discretisation error; 0 refines
    /// until the error stops improving or the step limit).
    pub fn with_refinement_target(mut self, target: f64) -> Self {
        self.refinement_target = target;
        self
    }

    /// Largest componentwise backward error accepted after refinement (default
    /// 1e-8); above it `solve_in_place` returns [`LinearSolveError::Inaccurate`]
    /// (the solution is still written to `rhs`). Only checked when refinement is on.
    pub fn with_accuracy_tolerance(mut self, tolerance: f64) -> Self {
        self.accuracy_tolerance = tolerance;
        self
    }

    /// Set the LDLᵀ regularisation, relative to the largest Schur-complement
    /// estimate of the multiplier rows (or the largest primal diagonal without
    /// multipliers): pivots of the wrong sign or below `epsilon` are replaced by `±delta`.
    /// Defaults: `delta = 1e-10`, `epsilon = 1e-13` (measured on Taylor–Hood
    /// Stokes at 91k dofs: the first backward error is ≈ 3e-3·δ/1e-6 down to
    /// δ ≈ 1e-10, below which pivot growth takes over; one refinement step then
    /// reaches ≈ 1e-13).
    pub fn with_regularization(mut self, delta: f64, epsilon: f64) -> Self {
        self.reg_delta = delta;
        self.reg_epsilon = epsilon;
        self
    }

    /// Which factorisation this solver computes.
    pub fn kind(&self) -> &SolverKind {
        &self.kind
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            SolverKind::Cholesky => "cholesky",
            SolverKind::SignedLdlt { .. } => "signed-ldlt",
            SolverKind::Lu => "lu",
        }
    }

    /// The system size, after checking that factors exist and `rhs_len` matches it.
    fn ready_for(&self, rhs_len: usize) -> Result<usize, LinearSolveError> {
        if !self.factorized {
            return Err(LinearSolveError::NotFactorized);
        }
        let n = self.pattern.as_ref().map_or(0, |p| p.n());
        if rhs_len != n {
            return Err(LinearSolveError::Dimension {
                expected: n,
                got: rhs_len,
            });
        }
        Ok(n)
    }

    /// One solve with the current factors and no iterative refinement, accuracy check or
    /// timing report: for callers that correct the solution themselves (chord / modified
    /// Newton steps, whose outer residual check accepts or rejects the step). For the
    /// signed LDLᵀ the result carries the regularisation error (backward error ~δ = 1e-10
    /// relative on Taylor–Hood Stokes). `rhs` is overwritten by the solution.
    pub fn solve_in_place_unrefined(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolveError> {
        self.ready_for(rhs.len())?;
        let t = Instant::now();
        self.raw_solve(rhs);
        self.timings.solve += t.elapsed().as_secs_f64();
        self.timings.n_solve += 1;
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolveError::NonFinite);
        }
        Ok(())
    }

    /// Solve `a x = rhs` for a matrix `a` of the factorised matrix's pattern (the same
    /// pattern object) but other values, with the held factor as preconditioner:
    /// right-preconditioned GMRES, restarted, started from `initial` (zero when `None`),
    /// until the componentwise backward error against `a` is at most the refinement target
    /// (default 1e-12, what a direct solve is verified to), measured on the true residual.
    /// For a matrix that moved by a small fraction from the factorised one (a mesh moved
    /// by a fraction of its element size) each iteration gains about as many digits as the
    /// relative change loses; at most `max_iterations` triangular-solve pairs are spent.
    /// Converged: `rhs` holds the solution. Not converged (the change is too large for the
    /// factor: refactorise): `rhs` is left as it was. The factor is not changed either way.
    pub fn solve_with_held_factor(
        &mut self,
        a: &CscMatrix,
        rhs: &mut [f64],
        initial: Option<&[f64]>,
        max_iterations: usize,
    ) -> Result<HeldFactorReport, LinearSolveError> {
        let n = self.ready_for(rhs.len())?;
        let same = self
            .pattern
            .as_ref()
            .is_some_and(|p| Arc::ptr_eq(p, a.pattern()));
        if !same {
            return Err(LinearSolveError::NotFactorizable(
                "held factor: the matrix has another sparsity pattern than the factorised one"
                    .into(),
            ));
        }
        if let Some(x0) = initial {
            if x0.len() != n {
                return Err(LinearSolveError::Dimension {
                    expected: n,
                    got: x0.len(),
                });
            }
        }
        let t = Instant::now();
        let target = self.refinement_target.max(4.0 * f64::EPSILON);
        let mut b = std::mem::take(&mut self.work_b);
        let mut r = std::mem::take(&mut self.work_r);
        let mut x = std::mem::take(&mut self.work_x);
        let mut t_abs = std::mem::take(&mut self.work_t);
        let mut vs = std::mem::take(&mut self.krylov_v);
        let mut zs = std::mem::take(&mut self.krylov_z);
        let mut scale = std::mem::take(&mut self.krylov_scale);
        b.clear();
        b.extend_from_slice(rhs);
        x.clear();
        match initial {
            Some(x0) => x.extend_from_slice(x0),
            None => x.resize(n, 0.0),
        }
        r.resize(n, 0.0);
        t_abs.resize(n, 0.0);
        let mut its = 0;
        if initial.is_none() {
            // The first iterate: the held factor's own solution.
            x.copy_from_slice(&b);
            self.raw_solve(&mut x);
            its = 1;
        }
        let mut omega = residual_and_backward_error(a, &x, &b, &mut r, &mut t_abs);
        tracing::trace!(omega, "held-factor GMRES start");
        // Restart length: the basis is `m + 1` vectors of n.
        let m = max_iterations.clamp(1, 30);
        vs.resize((m + 1) * n, 0.0);
        zs.resize(m * n, 0.0);
        let mut h = vec![0.0; (m + 1) * m];
        let (mut cs, mut sn, mut g) = (vec![0.0; m], vec![0.0; m], vec![0.0; m + 1]);
        scale.resize(n, 0.0);
        while omega.is_finite() && omega > target && its < max_iterations {
            // GMRES on the rows scaled by their backward-error denominators
            // s = (|A||x| + |b|)ᵢ: it minimises ‖S⁻¹ r‖₂ ≥ maxᵢ |rᵢ|/sᵢ, so rows of small
            // scale (pressure rows beside viscous ones) converge with the others. The
            // operator is S⁻¹ A M⁻¹ S with M the held factor.
            let t_max = t_abs.iter().fold(0.0f64, |m, v| m.max(*v));
            if !(t_max > 0.0) {
                break;
            }
            for (si, &ti) in scale.iter_mut().zip(&t_abs) {
                *si = if ti > 0.0 { ti } else { t_max };
            }
            for ((v, ri), si) in vs[..n].iter_mut().zip(&r).zip(&scale) {
                *v = ri / si;
            }
            let beta = norm2(&vs[..n]);
            if beta == 0.0 {
                break;
            }
            vs[..n].iter_mut().for_each(|v| *v /= beta);
            // The scaled residual's norm is about proportional to the backward error:
            // stop the Arnoldi process where the target lies (on fig. 7b the estimate
            // stays within a factor 2 above the true error), then measure the true residual.
            let stop = beta * target / omega;
            g.iter_mut().for_each(|v| *v = 0.0);
            g[0] = beta;
            let mut k = 0;
            while k < m && its < max_iterations {
                let z = &mut zs[k * n..(k + 1) * n];
                for ((zi, vi), si) in z.iter_mut().zip(&vs[k * n..(k + 1) * n]).zip(&scale) {
                    *zi = vi * si;
                }
                self.raw_solve(z);
                its += 1;
                let (head, tail) = vs.split_at_mut((k + 1) * n);
                let w = &mut tail[..n];
                a.mul_vec(&zs[k * n..(k + 1) * n], w);
                w.iter_mut().zip(&scale).for_each(|(wi, si)| *wi /= si);
                // Modified Gram–Schmidt.
                for i in 0..=k {
                    let vi = &head[i * n..(i + 1) * n];
                    let hik: f64 = w.iter().zip(vi).map(|(a, b)| a * b).sum();
                    w.iter_mut().zip(vi).for_each(|(a, b)| *a -= hik * b);
                    h[i * m + k] = hik;
                }
                let hn = norm2(w);
                if hn > 0.0 {
                    w.iter_mut().for_each(|v| *v /= hn);
                }
                // Givens rotations: the previous ones on the new column, then a new one.
                for i in 0..k {
                    let (a0, a1) = (h[i * m + k], h[(i + 1) * m + k]);
                    h[i * m + k] = cs[i] * a0 + sn[i] * a1;
                    h[(i + 1) * m + k] = -sn[i] * a0 + cs[i] * a1;
                }
                let (hkk, den) = (h[k * m + k], h[k * m + k].hypot(hn));
                let (c, s) = if den > 0.0 {
                    (hkk / den, hn / den)
                } else {
                    (1.0, 0.0)
                };
                cs[k] = c;
                sn[k] = s;
                h[k * m + k] = den;
                g[k + 1] = -s * g[k];
                g[k] *= c;
                k += 1;
                tracing::trace!(k, estimate = g[k].abs() / beta * omega, "held-factor GMRES");
                if !(g[k].abs() > stop) || hn == 0.0 {
                    break;
                }
            }
            // y from the triangular system, x += Z y.
            let mut y = vec![0.0; k];
            for i in (0..k).rev() {
                let mut s = g[i];
                for j in i + 1..k {
                    s -= h[i * m + j] * y[j];
                }
                y[i] = if h[i * m + i] != 0.0 {
                    s / h[i * m + i]
                } else {
                    0.0
                };
            }
            for (j, yj) in y.iter().enumerate() {
                let z = &zs[j * n..(j + 1) * n];
                x.iter_mut().zip(z).for_each(|(xi, zi)| *xi += yj * zi);
            }
            omega = residual_and_backward_error(a, &x, &b, &mut r, &mut t_abs);
            tracing::trace!(omega, "held-factor GMRES restart");
        }
        let converged = omega <= target && x.iter().all(|v| v.is_finite());
        if converged {
            rhs.copy_from_slice(&x);
        }
        self.work_b = b;
        self.work_r = r;
        self.work_x = x;
        self.work_t = t_abs;
        self.krylov_v = vs;
        self.krylov_z = zs;
        self.krylov_scale = scale;
        self.timings.solve += t.elapsed().as_secs_f64();
        self.timings.n_solve += 1;
        let report = HeldFactorReport {
            iterations: its,
            backward_error: omega,
            converged,
        };
        tracing::debug!(
            solver = self.kind_name(),
            n,
            iterations = its,
            backward_error = omega,
            converged,
            "solve with the held factor"
        );
        Ok(report)
    }

    /// Refinement steps and residual of the last solve.
    pub fn last_solve_report(&self) -> SolveReport {
        self.last_report
    }

    /// Sizes of the current factorisation (zeros before the first `factorize`).
    pub fn footprint(&self) -> FactorFootprint {
        let (n, matrix_nnz) = self.pattern.as_ref().map_or((0, 0), |p| (p.n(), p.nnz()));
        let factor_nnz = match &self.symbolic {
            Symbolic::None => 0,
            Symbolic::Cholesky(s) => s.len_val(),
            Symbolic::Lu(_) => 0,
        };
        let scratch_bytes = self.factor_buf.as_ref().map_or(0, |b| b.1)
            + self.solve_buf.as_ref().map_or(0, |b| b.1);
        FactorFootprint {
            n,
            matrix_nnz,
            factor_nnz,
            scratch_bytes,
        }
    }

    /// Ensure `buf` holds at least `req`, reallocating only when it grows.
    fn ensure_buf(
        buf: &mut Option<(MemBuffer, usize)>,
        req: StackReq,
    ) -> Result<(), LinearSolveError> {
        let need = req.unaligned_bytes_required();
        let ok = matches!(buf, Some((_, have)) if *have >= need);
        if !ok {
            let b = MemBuffer::try_new(req).map_err(|_| {
                LinearSolveError::NotFactorizable(format!(
                    "out of memory allocating {need} bytes of factorisation scratch"
                ))
            })?;
            *buf = Some((b, need));
        }
        Ok(())
    }

    /// What an analysis of this solver needs, copied so that it can run on another thread.
    fn recipe(&self) -> AnalysisRecipe {
        AnalysisRecipe {
            kind: self.kind.clone(),
            ordering: self.ordering.clone(),
            storage: self.storage,
            prepermute: self.prepermute,
            par: self.par,
        }
    }

    /// Start the ordering and symbolic analysis of `pattern` on a thread of its own: the
    /// next [`LinearSolver::factorize`] of a matrix with this pattern (the same `Arc`)
    /// waits for it instead of analysing, and its factors are the same bits. Meant for a
    /// caller that has other set-up to do meanwhile (the fluid solver's scatter map and
    /// assembly). If the thread cannot be started, the analysis runs at the factorisation
    /// as usual and a warning says so.
    pub fn analyse_in_background(&mut self, pattern: Arc<SparsityPattern>) {
        self.cancel_background_analysis();
        let recipe = self.recipe();
        let p = pattern.clone();
        let (tx, factor_len) = std::sync::mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("ekfsi-analysis".into())
            .spawn(move || recipe.analyse(p, AnalysisBuffers::default(), Some(&tx)));
        match spawned {
            Ok(handle) => {
                self.pending = Some(PendingAnalysis {
                    pattern,
                    handle,
                    factor_len,
                })
            }
            Err(e) => tracing::warn!(
                error = %e,
                "could not start the background analysis thread: the analysis runs at the first factorisation"
            ),
        }
    }

    /// Wait for and discard a background analysis (its recipe or pattern is stale).
    fn cancel_background_analysis(&mut self) {
        if let Some(p) = self.pending.take() {
            let _ = p.handle.join();
        }
    }

    /// The analysis of `a`'s pattern: the one started in the background for it, else
    /// one now, reusing this solver's buffers.
    fn analyse(&mut self, a: &CscMatrix) -> Result<(), LinearSolveError> {
        // until an analysis is installed, nothing of the old one is valid
        self.pattern = None;
        self.symbolic = Symbolic::None;
        self.pre = None;
        let analysis = match self.pending.take() {
            Some(p) if Arc::ptr_eq(&p.pattern, a.pattern()) => {
                let t = Instant::now();
                // zero the factor's storage here while the analysis builds its last arrays
                let mut l_values = std::mem::take(&mut self.l_values);
                let len = p.factor_len.recv().ok();
                if let Some(len) = len {
                    l_values.clear();
                    l_values.resize(len, 0.0);
                }
                let r = p.handle.join().map_err(|_| {
                    LinearSolveError::NotFactorizable(
                        "the background analysis thread panicked".into(),
                    )
                })?;
                self.timings.analysis_wait += t.elapsed().as_secs_f64();
                let mut analysis = r?;
                if analysis.factor_len_sent {
                    analysis.buffers.l_values = l_values;
                }
                analysis
            }
            other => {
                if let Some(p) = other {
                    tracing::debug!("background analysis was of another pattern: discarded");
                    let _ = p.handle.join();
                }
                let buffers = AnalysisBuffers {
                    l_values: std::mem::take(&mut self.l_values),
                    factor_buf: self.factor_buf.take(),
                    solve_buf: self.solve_buf.take(),
                };
                self.recipe().analyse(a.pattern().clone(), buffers, None)?
            }
        };
        let Analysis {
            pattern,
            symbolic,
            pre,
            buffers,
            seconds,
            factor_len_sent: _,
        } = analysis;
        let n = pattern.n();
        self.symbolic = symbolic;
        self.pre = pre;
        self.l_values = buffers.l_values;
        self.factor_buf = buffers.factor_buf;
        self.solve_buf = buffers.solve_buf;
        self.work_x.resize(n, 0.0);
        self.work_r.resize(n, 0.0);
        self.work_b.resize(n, 0.0);
        self.timings.symbolic += seconds;
        self.timings.n_symbolic += 1;
        tracing::debug!(
            solver = self.kind_name(),
            n,
            nnz = pattern.nnz(),
            seconds,
            "symbolic factorisation"
        );
        self.pattern = Some(pattern);
        Ok(())
    }

    /// `steps` refinement steps without measuring the backward error (the solve after
    /// the factorisation verified that they reach the target): `rhs` is overwritten.
    fn refine_unchecked(&mut self, a: &CscMatrix, rhs: &mut [f64], steps: usize) {
        if steps == 0 {
            self.raw_solve(rhs);
            return;
        }
        let n = rhs.len();
        let mut b = std::mem::take(&mut self.work_b);
        let mut r = std::mem::take(&mut self.work_r);
        b.resize(n, 0.0);
        r.resize(n, 0.0);
        b.copy_from_slice(rhs);
        self.raw_solve(rhs);
        for _ in 0..steps {
            residual(a, rhs, &b, &mut r);
            self.raw_solve(&mut r);
            for (xi, &ri) in rhs.iter_mut().zip(r.iter()) {
                *xi += ri;
            }
        }
        self.work_b = b;
        self.work_r = r;
    }

    /// One solve with the stored factors, `rhs` overwritten by the solution.
    fn raw_solve(&mut self, rhs: &mut [f64]) {
        match self.pre.as_mut() {
            // The factors are of P A Pᵀ: solve for P x, the same copies faer makes
            // itself around a solve with a permuted symbolic factor.
            Some(pre) => {
                let mut px = std::mem::take(&mut pre.x);
                px.clear();
                px.extend(pre.fwd.iter().map(|&k| rhs[k]));
                self.raw_solve_in_factor_order(&mut px);
                let pre = self.pre.as_mut().expect("still prepermuted");
                for (r, &k) in rhs.iter_mut().zip(&pre.inv) {
                    *r = px[k];
                }
                pre.x = px;
            }
            None => self.raw_solve_in_factor_order(rhs),
        }
    }

    /// [`Self::raw_solve`] for a right-hand side already in the symbolic factor's order.
    fn raw_solve_in_factor_order(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let par = self.par.for_solve();
        let (buf, _) = self
            .solve_buf
            .as_mut()
            .expect("solve buffer allocated with the symbolic analysis");
        let stack = MemStack::new(buf);
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        match &self.symbolic {
            Symbolic::Cholesky(s) => {
                match self.kind {
                    SolverKind::Cholesky => LltRef::new(s, &self.l_values)
                        .solve_in_place_with_conj(Conj::No, mat, par, stack),
                    _ => LdltRef::new(s, &self.l_values).solve_in_place_with_conj(
                        Conj::No,
                        mat,
                        par,
                        stack,
                    ),
                }
            }
            Symbolic::Lu(s) => LuRef::new_unchecked(s, &self.lu_numeric).solve_in_place_with_conj(
                Conj::No,
                mat,
                par,
                stack,
            ),
            Symbolic::None => unreachable!("raw_solve after factorize"),
        }
    }
}

/// A symmetric matrix in the elimination order of its fill-reducing permutation P, kept
/// as faer's numeric Cholesky/LDLᵀ reads it (the lower triangle of P A Pᵀ for the
/// supernodal kernel, the upper for the simplicial one) together with, for each stored
/// entry, its position in the input matrix's values. Built once per pattern with the
/// symbolic analysis, whose factor then has the identity order: a refactorisation
/// gathers the values into place instead of faer counting and permuting the whole
/// matrix each time (`permute_self_adjoint_to_unsorted`, 12.6 % of a profile of the
/// Stokes per-geometry work, `fluid-solver/examples/prepare_cost.rs`), and the factors
/// are the same bits (the same numeric kernel on the same entries).
struct Prepermuted {
    /// `fwd[k]`: the dof eliminated k-th.
    fwd: Vec<usize>,
    /// `inv[dof]`: its position in the elimination order.
    inv: Vec<usize>,
    side: Side,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Index into the input matrix's values of each stored entry.
    src: Vec<usize>,
    values: Vec<f64>,
    /// The regularisation signs in elimination order.
    signs: Vec<i8>,
    /// Solve scratch.
    x: Vec<f64>,
}

impl Prepermuted {
    /// The lower triangle of `pattern` (what faer reads with `Side::Lower`) permuted by
    /// `inv` into one triangle (`side`) of P A Pᵀ: column pointers, row indices, source
    /// positions, written into `storage` (the other triangle's arrays, whose pages are
    /// already in memory, or empty vectors). The entries of a column are in faer's own order
    /// (`permute_self_adjoint_to_unsorted`: by source column, then source row), not
    /// sorted: the simplicial kernel's summation order follows it.
    fn permuted_half(
        pattern: &SparsityPattern,
        inv: &[usize],
        side: Side,
        storage: (Vec<usize>, Vec<usize>, Vec<usize>),
    ) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
        let n = pattern.n();
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        let target = |i: usize, j: usize| {
            let (a, b) = (inv[i], inv[j]);
            // (row, column) of the entry in the stored triangle
            match side {
                Side::Lower => (a.max(b), a.min(b)),
                Side::Upper => (a.min(b), a.max(b)),
            }
        };
        let (mut col_ptr, mut row_idx, mut src) = storage;
        col_ptr.clear();
        col_ptr.resize(n + 1, 0);
        for j in 0..n {
            for &i in &ri[cp[j]..cp[j + 1]] {
                if i >= j {
                    col_ptr[target(i, j).1 + 1] += 1;
                }
            }
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let nnz = col_ptr[n];
        row_idx.clear();
        row_idx.resize(nnz, 0);
        src.clear();
        src.resize(nnz, 0);
        let mut next = col_ptr[..n].to_vec();
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                let i = ri[k];
                if i >= j {
                    let (r, c) = target(i, j);
                    row_idx[next[c]] = r;
                    src[next[c]] = k;
                    next[c] += 1;
                }
            }
        }
        (col_ptr, row_idx, src)
    }

    /// The prepermuted matrix for the elimination order `fwd` (`inv` its inverse) of a
    /// matrix with `pattern`, and the symbolic factor of P A Pᵀ in the identity order; or
    /// `None` when that analysis fails or, given the analysis `expected` of the same
    /// matrix in its own order, does not reproduce its factor (then the caller keeps
    /// the ordered path). With `factor_len`, the factor's length is sent there once the
    /// analysis is known to be used, before the second triangle is built.
    fn analyse(
        pattern: &SparsityPattern,
        fwd: &[usize],
        inv: &[usize],
        params: CholeskySymbolicParams<'_>,
        expected: Option<&SymbolicCholesky<usize>>,
        factor_len: Option<&std::sync::mpsc::Sender<usize>>,
    ) -> Option<(Prepermuted, SymbolicCholesky<usize>)> {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        use faer::sparse::SymbolicSparseColMatRef;
        let n = pattern.n();
        // faer's symbolic analysis reads the upper triangle in the identity order
        let upper = Self::permuted_half(pattern, inv, Side::Upper, Default::default());
        let identity = factorize_symbolic_cholesky(
            SymbolicSparseColMatRef::new_unsorted_checked(n, n, &upper.0, None, &upper.1),
            Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .ok()?;
        let supernodal = matches!(identity.raw(), SymbolicCholeskyRaw::Supernodal(_));
        if let Some(ordered) = expected {
            let same = identity.len_val() == ordered.len_val()
                && match (identity.raw(), ordered.raw()) {
                    (SymbolicCholeskyRaw::Supernodal(a), SymbolicCholeskyRaw::Supernodal(b)) => {
                        a.supernode_begin() == b.supernode_begin()
                            && a.supernode_end() == b.supernode_end()
                            && a.col_ptr_for_val() == b.col_ptr_for_val()
                    }
                    (SymbolicCholeskyRaw::Simplicial(a), SymbolicCholeskyRaw::Simplicial(b)) => {
                        a.col_ptr() == b.col_ptr()
                    }
                    _ => false,
                };
            if !same {
                tracing::debug!(
                    n,
                    "prepermuted analysis differs from the ordered one: not used"
                );
                return None;
            }
        }
        if let Some(tx) = factor_len {
            // the receiver zeroes the factor's storage meanwhile (`analyse_in_background`)
            let _ = tx.send(identity.len_val());
        }
        // faer's numeric kernels read the lower (supernodal) or upper (simplicial) triangle
        let (side, (col_ptr, row_idx, src)) = if supernodal {
            // into the upper triangle's arrays: faer's analysis is done with them
            (
                Side::Lower,
                Self::permuted_half(pattern, inv, Side::Lower, upper),
            )
        } else {
            (Side::Upper, upper)
        };
        let (fwd, inv) = (fwd.to_vec(), inv.to_vec());
        let nnz = src.len();
        Some((
            Prepermuted {
                fwd,
                inv,
                side,
                col_ptr,
                row_idx,
                src,
                values: vec![0.0; nnz],
                signs: vec![0; n],
                x: Vec::with_capacity(n),
            },
            identity,
        ))
    }

    /// The values of `a` (the pattern this was built for) into place.
    fn gather(&mut self, a: &CscMatrix) {
        let v = &a.values;
        for (d, &k) in self.values.iter_mut().zip(&self.src) {
            *d = v[k];
        }
    }

    /// `signs` (dof order) into elimination order.
    fn permute_signs(&mut self, signs: &[i8]) {
        for (d, &k) in self.signs.iter_mut().zip(&self.fwd) {
            *d = signs[k];
        }
    }

    fn as_faer(&self) -> faer::sparse::SparseColMatRef<'_, usize, f64> {
        let n = self.fwd.len();
        let sym = faer::sparse::SymbolicSparseColMatRef::new_unsorted_checked(
            n,
            n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        faer::sparse::SparseColMatRef::new(sym, &self.values)
    }
}

/// Effective pivot signs and the absolute LDLᵀ regularisation `(δ, ε)`.
///
/// * A decoupled row (only its diagonal is nonzero: an eliminated Dirichlet
///   dof, a pinned pressure with diagonal 1) keeps the sign of its diagonal,
///   whatever the caller's sign says.
/// * Scale: a replaced pivot of a multiplier (−1) dof stands in for its Schur
///   complement, so `δ, ε` are relative to the largest estimate
///   `S_j = Σ_i a_ij² / |a_ii|` (i primal) over the coupled multiplier rows;
///   without multiplier rows, relative to the largest coupled `|a_jj|`. This keeps
///   δ ≪ the true pivots whatever the units (a Stokes system in SI units has
///   `S ~ h²/μ`, many orders below `μ`).
fn regularization_scale(
    a: &CscMatrix,
    signs: &[i8],
    effective: &mut Vec<i8>,
    diag: &mut Vec<f64>,
    rel_delta: f64,
    rel_epsilon: f64,
) -> (f64, f64) {
    let n = a.n();
    let (cp, ri) = (a.pattern().col_ptr(), a.pattern().row_idx());
    effective.resize(n, 1);
    diag.resize(n, 0.0);
    let mut primal_scale = 0.0f64;
    let mut any_scale = 0.0f64;
    for j in 0..n {
        let mut d = 0.0;
        let mut coupled = false;
        for k in cp[j]..cp[j + 1] {
            if ri[k] == j {
                d = a.values[k];
            } else if a.values[k] != 0.0 {
                coupled = true;
            }
        }
        diag[j] = d;
        any_scale = any_scale.max(d.abs());
        effective[j] = if !coupled && d != 0.0 {
            if d > 0.0 {
                1
            } else {
                -1
            }
        } else {
            if coupled && signs[j] > 0 {
                primal_scale = primal_scale.max(d.abs());
            }
            // Coupled multiplier rows are marked 0 here and restored below.
            if coupled && signs[j] < 0 {
                0
            } else {
                signs[j]
            }
        };
    }
    let mut schur_scale = 0.0f64;
    for j in 0..n {
        if effective[j] != 0 {
            continue;
        }
        effective[j] = -1;
        let mut sj = diag[j].abs();
        for k in cp[j]..cp[j + 1] {
            let i = ri[k];
            if i != j && signs[i] > 0 && diag[i] != 0.0 {
                sj += a.values[k] * a.values[k] / diag[i].abs();
            }
        }
        schur_scale = schur_scale.max(sj);
    }
    let scale = [schur_scale, primal_scale, any_scale, 1.0]
        .into_iter()
        .find(|s| *s > 0.0 && s.is_finite())
        .unwrap_or(1.0);
    (rel_delta * scale, rel_epsilon * scale)
}

/// Pivots of the LDLᵀ factor `d` with `|d| == delta` exactly: faer replaces a pivot of
/// the wrong sign or below `ε` by `±δ`, and a computed pivot equal to `δ` to the bit
/// is not met in practice, so this counts the regularised pivots.
///
/// `fwd` is the elimination order when the matrix was factorised prepermuted (the
/// symbolic factor's own order is then the identity).
fn regularized_pivot_dofs(
    s: &SymbolicCholesky<usize>,
    fwd: Option<&[usize]>,
    l_values: &[f64],
    delta: f64,
    out: &mut Vec<usize>,
) {
    use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
    out.clear();
    let dof = |k: usize| match fwd {
        Some(f) => f[k],
        None => s.perm().map_or(k, |p| p.arrays().0[k]),
    };
    match s.raw() {
        SymbolicCholeskyRaw::Simplicial(sy) => {
            let cp = sy.col_ptr();
            for k in 0..sy.nrows() {
                if l_values[cp[k]].abs() == delta {
                    out.push(dof(k));
                }
            }
        }
        SymbolicCholeskyRaw::Supernodal(sy) => {
            let (begin, end, vp) = (
                sy.supernode_begin(),
                sy.supernode_end(),
                sy.col_ptr_for_val(),
            );
            for sn in 0..sy.n_supernodes() {
                let ncols = end[sn] - begin[sn];
                let nrows = (vp[sn + 1] - vp[sn]) / ncols;
                for j in 0..ncols {
                    if l_values[vp[sn] + j * nrows + j].abs() == delta {
                        out.push(dof(begin[sn] + j));
                    }
                }
            }
        }
    }
}

/// `r = b − A x` and the componentwise backward error `maxᵢ |rᵢ| / (|A||x| + |b|)ᵢ`
/// in one pass over `A`; `t` is scratch of length n.
fn residual_and_backward_error(
    a: &CscMatrix,
    x: &[f64],
    b: &[f64],
    r: &mut [f64],
    t: &mut [f64],
) -> f64 {
    let p = a.pattern();
    let (cp, ri) = (p.col_ptr(), p.row_idx());
    // r = A x accumulated column by column, then r = b − r: the operation order of
    // `residual`, so checked and unchecked refinement steps give the same bits.
    r.iter_mut().for_each(|v| *v = 0.0);
    t.iter_mut().zip(b).for_each(|(ti, bi)| *ti = bi.abs());
    for (j, &xj) in x.iter().enumerate() {
        if xj == 0.0 {
            continue;
        }
        let (lo, hi) = (cp[j], cp[j + 1]);
        let xa = xj.abs();
        for (&i, &v) in ri[lo..hi].iter().zip(&a.values[lo..hi]) {
            r[i] += v * xj;
            t[i] += v.abs() * xa;
        }
    }
    for (ri, bi) in r.iter_mut().zip(b) {
        *ri = bi - *ri;
    }
    let mut w = 0.0f64;
    for (ri, ti) in r.iter().zip(t.iter()) {
        if *ti > 0.0 {
            w = w.max(ri.abs() / ti);
        } else if *ri != 0.0 {
            return f64::INFINITY;
        }
    }
    w
}

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `r = b − A x` (the same operation order as [`residual_and_backward_error`], so a
/// checked and an unchecked refinement step give the same bits).
fn residual(a: &CscMatrix, x: &[f64], b: &[f64], r: &mut [f64]) {
    a.mul_vec(x, r);
    for (ri, bi) in r.iter_mut().zip(b) {
        *ri = bi - *ri;
    }
}

impl LinearSolver for SparseSolver {
    fn factorize(&mut self, a: &CscMatrix) -> Result<(), LinearSolveError> {
        let n = a.n();
        if let SolverKind::SignedLdlt { signs } = &self.kind {
            if signs.len() != n {
                return Err(LinearSolveError::Dimension {
                    expected: n,
                    got: signs.len(),
                });
            }
        }
        if let Some(k) = a.values.iter().position(|v| !v.is_finite()) {
            return Err(LinearSolveError::NotFactorizable(format!(
                "matrix value {k} is {} (assembly produced a non-finite entry)",
                a.values[k]
            )));
        }
        self.factorized = false;
        self.verified_steps = None;
        let same = self
            .pattern
            .as_ref()
            .is_some_and(|p| Arc::ptr_eq(p, a.pattern()));
        if !same {
            self.analyse(a)?;
        }
        let t = Instant::now();
        let par = factor_par(self.par, &self.kind, n);
        let reg_scale = match &self.kind {
            SolverKind::SignedLdlt { signs } => {
                let scale = regularization_scale(
                    a,
                    signs,
                    &mut self.effective_signs,
                    &mut self.work_x,
                    self.reg_delta,
                    self.reg_epsilon,
                );
                if let Some(pre) = self.pre.as_mut() {
                    pre.permute_signs(&self.effective_signs);
                }
                scale
            }
            _ => (0.0, 0.0),
        };
        if let Some(pre) = self.pre.as_mut() {
            pre.gather(a);
        }
        let (buf, _) = self
            .factor_buf
            .as_mut()
            .expect("factor buffer allocated with the symbolic analysis");
        let stack = MemStack::new(buf);
        // In elimination order when prepermuted: faer then factorises it as given.
        let (a_f, side, reg_signs, perm_fwd) = match &self.pre {
            Some(pre) => (
                pre.as_faer(),
                pre.side,
                pre.signs.as_slice(),
                Some(pre.fwd.as_slice()),
            ),
            None => (
                a.as_faer(),
                Side::Lower,
                self.effective_signs.as_slice(),
                None,
            ),
        };
        match (&self.symbolic, &self.kind) {
            (Symbolic::Cholesky(s), SolverKind::Cholesky) => {
                s.factorize_numeric_llt::<f64>(
                    &mut self.l_values,
                    a_f,
                    side,
                    LltRegularization::default(),
                    par,
                    stack,
                    Default::default(),
                )
                .map_err(|e| {
                    LinearSolveError::NotFactorizable(format!(
                        "Cholesky: matrix is not positive definite ({e:?}); use signed_ldlt for saddle points or lu for nonsymmetric matrices"
                    ))
                })?;
            }
            (Symbolic::Cholesky(s), SolverKind::SignedLdlt { .. }) => {
                let (delta, epsilon) = reg_scale;
                let reg = LdltRegularization {
                    dynamic_regularization_signs: Some(reg_signs),
                    dynamic_regularization_delta: delta,
                    dynamic_regularization_epsilon: epsilon,
                };
                s.factorize_numeric_ldlt::<f64>(
                    &mut self.l_values,
                    a_f,
                    side,
                    reg,
                    par,
                    stack,
                    Default::default(),
                )
                .map_err(|e| LinearSolveError::NotFactorizable(format!("LDLᵀ: {e:?}")))?;
                regularized_pivot_dofs(
                    s,
                    perm_fwd,
                    &self.l_values,
                    delta,
                    &mut self.regularized_pivots,
                );
            }
            (Symbolic::Lu(s), SolverKind::Lu) => {
                s.factorize_numeric_lu::<f64>(
                    &mut self.lu_numeric,
                    a_f,
                    par,
                    stack,
                    Default::default(),
                )
                .map_err(|e| {
                    LinearSolveError::NotFactorizable(format!("LU: matrix is singular ({e:?})"))
                })?;
            }
            _ => unreachable!("symbolic variant matches the solver kind"),
        }
        let dt = t.elapsed().as_secs_f64();
        self.timings.numeric += dt;
        self.timings.n_numeric += 1;
        self.factorized = true;
        tracing::debug!(
            solver = self.kind_name(),
            n,
            seconds = dt,
            "numeric factorisation"
        );
        Ok(())
    }

    fn solve_in_place(&mut self, a: &CscMatrix, rhs: &mut [f64]) -> Result<(), LinearSolveError> {
        let n = self.ready_for(rhs.len())?;
        if a.n() != n {
            return Err(LinearSolveError::Dimension {
                expected: n,
                got: a.n(),
            });
        }
        let t = Instant::now();
        let mut report = SolveReport {
            refinement_steps: 0,
            relative_residual: -1.0,
            backward_error: -1.0,
        };
        let unchecked = match (self.check, self.verified_steps) {
            (AccuracyCheck::AfterFactorization, Some(k)) => Some(k),
            _ => None,
        };
        if self.max_refinement == 0 {
            self.raw_solve(rhs);
        } else if let Some(steps) = unchecked {
            self.refine_unchecked(a, rhs, steps);
            report.refinement_steps = steps;
        } else {
            let mut b = std::mem::take(&mut self.work_b);
            let mut r = std::mem::take(&mut self.work_r);
            let mut x = std::mem::take(&mut self.work_x);
            let mut t_abs = std::mem::take(&mut self.work_t);
            b.resize(n, 0.0);
            r.resize(n, 0.0);
            x.resize(n, 0.0);
            t_abs.resize(n, 0.0);
            b.copy_from_slice(rhs);
            let bnorm = norm2(&b);
            self.raw_solve(rhs);
            let mut omega = residual_and_backward_error(a, rhs, &b, &mut r, &mut t_abs);
            let mut rnorm = norm2(&r);
            // Refinement x ← x + A⁻¹ r while the componentwise backward error
            // keeps falling (stop at ~machine precision or on stagnation).
            let target = self.refinement_target.max(4.0 * f64::EPSILON);
            while report.refinement_steps < self.max_refinement
                && omega.is_finite()
                && omega > target
            {
                x.copy_from_slice(&r);
                self.raw_solve(&mut x);
                for (xi, &ri) in x.iter_mut().zip(rhs.iter()) {
                    *xi += ri;
                }
                let new = residual_and_backward_error(a, &x, &b, &mut r, &mut t_abs);
                if !(new.is_finite() && new < omega) {
                    // Not better: keep the previous iterate (its residual norm stays valid).
                    break;
                }
                rhs.copy_from_slice(&x);
                report.refinement_steps += 1;
                let stagnating = new > 0.5 * omega;
                omega = new;
                rnorm = norm2(&r);
                if stagnating {
                    break;
                }
            }
            report.relative_residual = if bnorm > 0.0 { rnorm / bnorm } else { 0.0 };
            report.backward_error = omega;
            if omega <= target {
                self.verified_steps = Some(report.refinement_steps);
            }
            self.work_b = b;
            self.work_r = r;
            self.work_x = x;
            self.work_t = t_abs;
        }
        let dt = t.elapsed().as_secs_f64();
        self.timings.solve += dt;
        self.timings.n_solve += 1;
        self.last_report = report;
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolveError::NonFinite);
        }
        if self.max_refinement > 0
            && unchecked.is_none()
            && !(report.backward_error <= self.accuracy_tolerance)
        {
            tracing::warn!(
                solver = self.kind_name(),
                backward_error = report.backward_error,
                "inaccurate solve"
            );
            return Err(LinearSolveError::Inaccurate {
                backward_error: report.backward_error,
                tolerance: self.accuracy_tolerance,
            });
        }
        tracing::debug!(
            solver = self.kind_name(),
            n,
            seconds = dt,
            refinement_steps = report.refinement_steps,
            relative_residual = report.relative_residual,
            backward_error = report.backward_error,
            "solve"
        );
        Ok(())
    }

    fn timings(&self) -> SolveTimings {
        self.timings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::PatternBuilder;

    /// 2D 5-point Laplacian on an m×m grid plus `shift`·I (SPD).
    fn laplace(m: usize, shift: f64) -> CscMatrix {
        let n = m * m;
        let id = |i: usize, j: usize| i * m + j;
        let mut b = PatternBuilder::new(n);
        for i in 0..m {
            for j in 0..m {
                if i + 1 < m {
                    b.add_entry(id(i, j), id(i + 1, j));
                }
                if j + 1 < m {
                    b.add_entry(id(i, j), id(i, j + 1));
                }
            }
        }
        let mut a = CscMatrix::zeros(Arc::new(b.build()));
        for i in 0..m {
            for j in 0..m {
                a.add(id(i, j), id(i, j), 4.0 + shift);
                if i + 1 < m {
                    a.add(id(i, j), id(i + 1, j), -1.0);
                    a.add(id(i + 1, j), id(i, j), -1.0);
                }
                if j + 1 < m {
                    a.add(id(i, j), id(i, j + 1), -1.0);
                    a.add(id(i, j + 1), id(i, j), -1.0);
                }
            }
        }
        a
    }

    fn rel_residual(a: &CscMatrix, x: &[f64], b: &[f64]) -> f64 {
        let mut r = vec![0.0; b.len()];
        residual(a, x, b, &mut r);
        norm2(&r) / norm2(b)
    }

    fn rhs(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| ((i * 7919 % 101) as f64 - 50.0) / 17.0)
            .collect()
    }

    #[test]
    fn unrefined_solve_matches_refined_on_spd_and_needs_factors() {
        let a = laplace(20, 0.1);
        let b = rhs(a.n());
        let mut s = SparseSolver::signed_ldlt(vec![1; a.n()], Parallelism::Sequential);
        let mut x = b.clone();
        assert!(matches!(
            s.solve_in_place_unrefined(&mut x),
            Err(LinearSolveError::NotFactorized)
        ));
        s.factorize(&a).unwrap();
        s.solve_in_place_unrefined(&mut x).unwrap();
        // SPD: no pivot is regularised, so one triangular solve pair is accurate to round-off.
        assert!(rel_residual(&a, &x, &b) < 1e-12);
        let mut short = vec![0.0; 3];
        assert!(s.solve_in_place_unrefined(&mut short).is_err());
    }

    #[test]
    fn cholesky_spd_to_1e12_and_symbolic_reuse() {
        let mut a = laplace(30, 0.0);
        let b = rhs(a.n());
        let mut s = SparseSolver::cholesky(Parallelism::Sequential);
        s.factorize(&a).unwrap();
        let mut x = b.clone();
        s.solve_in_place(&a, &mut x).unwrap();
        assert!(rel_residual(&a, &x, &b) < 1e-12);
        // New values, same pattern object: numeric refactorisation only.
        for v in a.values.iter_mut() {
            *v *= 2.0;
        }
        for i in 0..a.n() {
            a.add(i, i, 0.5);
        }
        s.factorize(&a).unwrap();
        let mut x2 = b.clone();
        s.solve_in_place(&a, &mut x2).unwrap();
        assert!(rel_residual(&a, &x2, &b) < 1e-12);
        let t = s.timings();
        assert_eq!((t.n_symbolic, t.n_numeric, t.n_solve), (1, 2, 2));
        // A new pattern object triggers a new analysis.
        let a3 = laplace(20, 1.0);
        s.factorize(&a3).unwrap();
        assert_eq!(s.timings().n_symbolic, 2);
        let fp = s.footprint();
        assert_eq!(fp.n, 400);
        assert!(fp.factor_nnz >= (fp.matrix_nnz + fp.n) / 2);
    }

    #[test]
    fn cholesky_rejects_indefinite_and_bad_input() {
        let mut a = laplace(5, 0.0);
        a.values.iter_mut().for_each(|v| *v = -*v);
        let mut s = SparseSolver::cholesky(Parallelism::Sequential);
        assert!(matches!(
            s.factorize(&a),
            Err(LinearSolveError::NotFactorizable(_))
        ));
        let mut x = vec![0.0; a.n()];
        assert_eq!(
            s.solve_in_place(&a, &mut x),
            Err(LinearSolveError::NotFactorized)
        );
        a.values[0] = f64::NAN;
        assert!(matches!(
            s.factorize(&a),
            Err(LinearSolveError::NotFactorizable(_))
        ));
        let a = laplace(5, 0.0);
        s.factorize(&a).unwrap();
        let mut short = vec![0.0; 3];
        assert!(matches!(
            s.solve_in_place(&a, &mut short),
            Err(LinearSolveError::Dimension {
                expected: 25,
                got: 3
            })
        ));
        let mut sl = SparseSolver::signed_ldlt(vec![1; 3], Parallelism::Sequential);
        assert!(matches!(
            sl.factorize(&a),
            Err(LinearSolveError::Dimension { .. })
        ));
    }

    /// Saddle point `[A Bᵀ; B 0]` with A an SPD Laplacian on m×m and B a
    /// discrete divergence-like operator with `np` rows of full rank.
    fn saddle(m: usize) -> (CscMatrix, Vec<i8>) {
        let a = laplace(m, 0.0);
        let nu = a.n();
        let np = nu / 4;
        let n = nu + np;
        // B row k couples dof 4k..4k+3 with weights (1, -1, 0.5, 2) and dof (4k+5) mod nu.
        let brow = |k: usize| -> Vec<(usize, f64)> {
            vec![
                (4 * k, 1.0),
                (4 * k + 1, -1.0),
                (4 * k + 2, 0.5),
                (4 * k + 3, 2.0),
                ((4 * k + 5) % nu, -0.7),
            ]
        };
        let mut pb = PatternBuilder::new(n);
        let ap = a.pattern();
        for j in 0..nu {
            for k in ap.col_ptr()[j]..ap.col_ptr()[j + 1] {
                pb.add_entry(ap.row_idx()[k], j);
            }
        }
        for k in 0..np {
            for (j, _) in brow(k) {
                pb.add_entry(nu + k, j);
            }
        }
        let mut k_mat = CscMatrix::zeros(Arc::new(pb.build()));
        for j in 0..nu {
            for k in ap.col_ptr()[j]..ap.col_ptr()[j + 1] {
                k_mat.add(ap.row_idx()[k], j, a.values[k]);
            }
        }
        for k in 0..np {
            for (j, v) in brow(k) {
                k_mat.add(nu + k, j, v);
                k_mat.add(j, nu + k, v);
            }
        }
        let mut signs = vec![1i8; nu];
        signs.extend(std::iter::repeat(-1i8).take(np));
        (k_mat, signs)
    }

    #[test]
    fn signed_ldlt_solves_saddle_point_and_plain_ldlt_does_not() {
        // 16: simplicial path; 120: supernodal path (faer picks by flop ratio).
        for m in [16, 120] {
            signed_vs_plain(m);
        }
    }

    fn signed_vs_plain(m: usize) {
        let (k, signs) = saddle(m);
        let n = k.n();
        let b = rhs(n);
        // Reference: LU.
        let mut lu = SparseSolver::lu(Parallelism::Sequential);
        lu.factorize(&k).unwrap();
        let mut x_ref = b.clone();
        lu.solve_in_place(&k, &mut x_ref).unwrap();
        assert!(rel_residual(&k, &x_ref, &b) < 1e-12);

        let mut s = SparseSolver::signed_ldlt(signs, Parallelism::Sequential);
        s.factorize(&k).unwrap();
        let mut x = b.clone();
        s.solve_in_place(&k, &mut x).unwrap();
        let rr = rel_residual(&k, &x, &b);
        assert!(rr < 1e-12, "signed LDLᵀ residual {rr:e}");
        assert!(s.last_solve_report().relative_residual < 1e-12);
        let supernodal = matches!(&s.symbolic, Symbolic::Cholesky(c)
            if matches!(c.raw(), faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Supernodal(_)));
        assert_eq!(
            supernodal,
            m >= 100,
            "test meant to cover both faer code paths"
        );
        let err = x
            .iter()
            .zip(&x_ref)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9 * norm2(&x_ref), "signed LDLᵀ vs LU: {err:e}");

        // Plain LDLᵀ (every pivot forced positive): the factorisation is of a
        // wrong-inertia matrix; even with refinement the answer is not the solution.
        let mut plain = SparseSolver::signed_ldlt(vec![1; n], Parallelism::Sequential);
        let plain_ok = match plain.factorize(&k) {
            Err(_) => false,
            Ok(()) => {
                let mut xp = b.clone();
                match plain.solve_in_place(&k, &mut xp) {
                    Err(_) => false,
                    Ok(()) => rel_residual(&k, &xp, &b) < 1e-8,
                }
            }
        };
        assert!(
            !plain_ok,
            "all-positive LDLᵀ should not solve a saddle point"
        );
    }

    /// The default accuracy check (after each factorisation) against the check on every
    /// solve, on a saddle point whose signed LDLᵀ regularises pivots (so each solve needs
    /// a refinement step): the first solve after a factorisation is checked and reports
    /// its backward error; later ones repeat its refinement steps unchecked and give the
    /// same bits as the checked solves; a new factorisation is checked again.
    #[test]
    fn accuracy_check_after_factorization_matches_every_solve() {
        let (mut k, signs) = saddle(40);
        let n = k.n();
        let mut every = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
            .with_accuracy_check(AccuracyCheck::EverySolve);
        let mut after = SparseSolver::signed_ldlt(signs, Parallelism::Sequential);
        for round in 0..2 {
            every.factorize(&k).unwrap();
            after.factorize(&k).unwrap();
            assert!(
                !after.regularized_pivots().is_empty(),
                "test meant to need refinement"
            );
            for r in 0..4 {
                let b: Vec<f64> = (0..n)
                    .map(|i| (((i + 13 * r) * 7919 % 101) as f64 - 50.0) / 17.0)
                    .collect();
                let (mut x, mut y) = (b.clone(), b.clone());
                every.solve_in_place(&k, &mut x).unwrap();
                after.solve_in_place(&k, &mut y).unwrap();
                let (re, ra) = (every.last_solve_report(), after.last_solve_report());
                assert!(re.refinement_steps >= 1 && re.backward_error <= 1e-12);
                assert_eq!(ra.refinement_steps, re.refinement_steps);
                if r == 0 {
                    assert_eq!(ra, re, "round {round}: the first solve is checked");
                } else {
                    assert_eq!(ra.backward_error, -1.0, "later solves are not measured");
                }
                assert_eq!(x, y, "round {round}, rhs {r}");
                assert!(rel_residual(&k, &y, &b) < 1e-12);
            }
            // new values, same pattern: verified again
            k.values.iter_mut().for_each(|v| *v *= 1.5);
        }
    }

    #[test]
    fn lu_nonsymmetric_to_1e12_with_refactor() {
        // Convection–diffusion: Laplacian plus a skew upwind part (nonsymmetric).
        let mut a = laplace(25, 0.0);
        let m = 25;
        for i in 0..m {
            for j in 0..m - 1 {
                let (p, q) = (i * m + j, i * m + j + 1);
                a.add(q, p, -1.5);
                a.add(q, q, 1.5);
            }
        }
        let b = rhs(a.n());
        for par in [Parallelism::Sequential, Parallelism::Rayon(2)] {
            let mut s = SparseSolver::lu(par);
            s.factorize(&a).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&a, &mut x).unwrap();
            assert!(rel_residual(&a, &x, &b) < 1e-12);
            a.values.iter_mut().for_each(|v| *v *= 1.25);
            s.factorize(&a).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&a, &mut x).unwrap();
            assert!(rel_residual(&a, &x, &b) < 1e-12);
            assert_eq!(s.timings().n_symbolic, 1);
            assert_eq!(s.timings().n_numeric, 2);
        }
    }

    /// Taylor–Hood (P2–P1) Stokes `[μK 0 Bxᵀ; 0 μK Byᵀ; Bx By 0]` on a square of
    /// side `len` (lid-driven: u = (U, 0) on top, 0 elsewhere), one pressure
    /// pinned to `p_pin` by symmetric elimination (diagonal kept at 1).
    fn taylor_hood(nx: usize, len: f64, mu: f64, p_pin: f64) -> (CscMatrix, Vec<f64>, Vec<i8>) {
        taylor_hood_warped(nx, len, mu, p_pin, 0.0)
    }

    /// [`taylor_hood`] on the square with its interior nodes moved by
    /// `warp · len · sin(πx) sin(πy)` along x (a mesh moved smoothly, walls fixed).
    fn taylor_hood_warped(
        nx: usize,
        len: f64,
        mu: f64,
        p_pin: f64,
        warp: f64,
    ) -> (CscMatrix, Vec<f64>, Vec<i8>) {
        use crate::element::P2Element;
        use std::f64::consts::PI;
        let mut mesh = crate::scalar::test_mesh::unit_square(nx);
        mesh.nodes.iter_mut().for_each(|x| {
            let w = warp * (PI * x[0]).sin() * (PI * x[1]).sin();
            *x = [(x[0] + w) * len, x[1] * len]
        });
        let (n, nv) = (mesh.n_nodes(), mesh.n_vertices);
        let cliques: Vec<Vec<usize>> = mesh
            .elements
            .iter()
            .map(|c| {
                let mut d: Vec<usize> = c.to_vec();
                d.extend(c.iter().map(|k| n + k));
                d.extend(c[..3].iter().map(|k| 2 * n + k));
                d
            })
            .collect();
        let pat = Arc::new(SparsityPattern::from_cliques(
            2 * n + nv,
            cliques.iter().map(|c| c.as_slice()),
        ));
        let sc = pat.scatter_map(cliques.iter().map(|c| c.as_slice()));
        let mut a = CscMatrix::zeros(pat);
        let mut el = P2Element::new(2);
        let mut local = [0.0; 225];
        for e in 0..mesh.n_elements() {
            el.reinit(&mesh.element_coords(e));
            local.iter_mut().for_each(|v| *v = 0.0);
            for q in 0..el.n_q() {
                let w = el.jxw[q];
                for i in 0..6 {
                    for j in 0..6 {
                        let k = mu
                            * w
                            * (el.dn[q][i][0] * el.dn[q][j][0] + el.dn[q][i][1] * el.dn[q][j][1]);
                        local[i * 15 + j] += k;
                        local[(6 + i) * 15 + 6 + j] += k;
                    }
                    for p in 0..3 {
                        let bx = -w * el.l[q][p] * el.dn[q][i][0];
                        let by = -w * el.l[q][p] * el.dn[q][i][1];
                        local[(12 + p) * 15 + i] += bx;
                        local[i * 15 + 12 + p] += bx;
                        local[(12 + p) * 15 + 6 + i] += by;
                        local[(6 + i) * 15 + 12 + p] += by;
                    }
                }
            }
            a.add_local(&sc, e, &local);
        }
        let nt = a.n();
        let mut fixed = vec![false; nt];
        let mut g = vec![0.0; nt];
        for b in &mesh.boundary {
            for &k in &b.nodes {
                fixed[k] = true;
                fixed[n + k] = true;
                if mesh.nodes[k][1] > 0.999 * len {
                    g[k] = 1e-4;
                }
            }
        }
        fixed[2 * n] = true;
        g[2 * n] = p_pin;
        let mut rhs = vec![0.0; nt];
        a.apply_dirichlet(&fixed, &g, &mut rhs);
        let mut signs = vec![1i8; 2 * n];
        signs.extend(std::iter::repeat(-1i8).take(nv));
        (a, rhs, signs)
    }

    /// Dof groups of the Taylor–Hood layout `[u_x (n), u_y (n), p (nv)]`: the node.
    fn node_groups(signs: &[i8]) -> Vec<usize> {
        let nv = signs.iter().filter(|&&v| v < 0).count();
        let n = (signs.len() - nv) / 2;
        (0..signs.len())
            .map(|i| {
                if i < n {
                    i
                } else if i < 2 * n {
                    i - n
                } else {
                    i - 2 * n
                }
            })
            .collect()
    }

    #[test]
    fn orderings_validate_and_agree() {
        let a = laplace(12, 0.0);
        let b = rhs(a.n());
        let n = a.n();
        let mut reference = b.clone();
        let mut s = SparseSolver::cholesky(Parallelism::Sequential);
        s.factorize(&a).unwrap();
        s.solve_in_place(&a, &mut reference).unwrap();
        let reversed: Vec<usize> = (0..n).rev().collect();
        let pairs: Vec<usize> = (0..n).map(|i| i / 2).collect();
        for ord in [
            FillOrdering::Custom { fwd: reversed },
            FillOrdering::GroupedAmd {
                group_of_dof: pairs,
            },
        ] {
            let mut s = SparseSolver::cholesky(Parallelism::Sequential).with_ordering(ord);
            s.factorize(&a).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&a, &mut x).unwrap();
            let d = x
                .iter()
                .zip(&reference)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(d < 1e-12);
        }
        let mut bad = SparseSolver::cholesky(Parallelism::Sequential)
            .with_ordering(FillOrdering::Custom { fwd: vec![0; n] });
        assert!(matches!(
            bad.factorize(&a),
            Err(LinearSolveError::NotFactorizable(_))
        ));
        let mut gap = SparseSolver::cholesky(Parallelism::Sequential).with_ordering(
            FillOrdering::GroupedAmd {
                group_of_dof: (0..n).map(|i| 2 * i).collect(),
            },
        );
        assert!(matches!(
            gap.factorize(&a),
            Err(LinearSolveError::NotFactorizable(_))
        ));
    }

    /// Real Taylor–Hood saddle points, in nondimensional and in SI-like scaling
    /// (μ = 1e-3 Pa·s, 10 µm box), with a pinned pressure of nonzero value: the
    /// signed LDLᵀ answer matches LU to 1e-12 relative residual.
    #[test]
    fn signed_ldlt_on_taylor_hood_stokes_with_pinned_pressure() {
        for (nx, len, mu, p_pin) in [
            (12, 1.0, 1.0, 0.7),
            (24, 1e-5, 1e-3, 3.0),
            (40, 1.0, 1.0, -2.0),
        ] {
            let (a, b, signs) = taylor_hood(nx, len, mu, p_pin);
            let signs_split = |_: &CscMatrix| signs.iter().position(|&v| v < 0).unwrap();
            let mut s = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential);
            s.factorize(&a).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&a, &mut x).unwrap();
            let rr = rel_residual(&a, &x, &b);
            assert!(
                rr < 1e-12,
                "nx={nx} len={len}: residual {rr:e}, {:?}",
                s.last_solve_report()
            );
            let mut lu = SparseSolver::lu(Parallelism::Sequential);
            lu.factorize(&a).unwrap();
            let mut y = b.clone();
            lu.solve_in_place(&a, &mut y).unwrap();
            assert!(s.last_solve_report().backward_error <= 1e-12);
            // Node-grouped AMD ordering: same answer.
            let mut g = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
                .with_ordering(FillOrdering::GroupedAmd {
                    group_of_dof: node_groups(&signs),
                });
            g.factorize(&a).unwrap();
            let mut xg = b.clone();
            g.solve_in_place(&a, &mut xg).unwrap();
            assert!(rel_residual(&a, &xg, &b) < 1e-12);
            assert!(g.last_solve_report().backward_error <= 1e-12);
            // Velocity and pressure blocks compared on their own scales.
            let nu = signs_split(&a);
            for (lo, hi) in [(0, nu), (nu, a.n())] {
                let diff = (lo..hi).map(|i| (x[i] - y[i]).abs()).fold(0.0, f64::max);
                let scale = (lo..hi).map(|i| y[i].abs()).fold(0.0, f64::max);
                assert!(
                    diff < 1e-9 * scale,
                    "nx={nx} block {lo}..{hi}: LDLᵀ vs LU {diff:e} (scale {scale:e})"
                );
            }
        }
    }

    /// `a` with every stored entry (i, j) scaled by 1 + eps·sin(i + j): same pattern
    /// object, still symmetric, a relative change of at most `eps`.
    fn perturbed(a: &CscMatrix, eps: f64) -> CscMatrix {
        let mut p = a.clone();
        let (cp, ri) = (
            a.pattern().col_ptr().to_vec(),
            a.pattern().row_idx().to_vec(),
        );
        for j in 0..a.n() {
            for k in cp[j]..cp[j + 1] {
                p.values[k] *= 1.0 + eps * ((ri[k] + j) as f64).sin();
            }
        }
        p
    }

    /// The held factor as GMRES preconditioner (`solve_with_held_factor`): Taylor–Hood
    /// Stokes on a mesh moved by 1e-3 of its element size (signed LDLᵀ), and a Laplacian
    /// with its entries moved by 1e-3 relative (Cholesky), are solved to the direct
    /// solve's backward error (1e-12) in a few iterations and to a fresh factorisation's
    /// answer; started from the solution it costs nothing; a change too large for the
    /// iteration limit leaves the right-hand side as it was; a matrix of another pattern
    /// is refused.
    #[test]
    fn held_factor_preconditions_a_nearby_matrix() {
        let nx = 24;
        let (a, b, signs) = taylor_hood(nx, 1e-5, 1e-3, 3.0);
        let moved_th = |warp: f64| {
            let (w, _, _) = taylor_hood_warped(nx, 1e-5, 1e-3, 3.0, warp);
            let mut m = a.clone();
            m.values.copy_from_slice(&w.values);
            m
        };
        let h = 1.0 / nx as f64;
        let lap = laplace(40, 0.0);
        let b_lap = rhs(lap.n());
        let nu = signs.iter().position(|&v| v < 0).unwrap();
        let cases: Vec<(
            &str,
            &CscMatrix,
            &[f64],
            CscMatrix,
            CscMatrix,
            Vec<(usize, usize)>,
        )> = vec![
            (
                "signed LDLᵀ",
                &a,
                &b,
                moved_th(1e-3 * h),
                moved_th(0.3 * h),
                vec![(0, nu), (nu, a.n())],
            ),
            (
                "Cholesky",
                &lap,
                &b_lap,
                perturbed(&lap, 1e-3),
                perturbed(&lap, 0.3),
                vec![(0, lap.n())],
            ),
        ];
        for (what, a, b, moved, far, blocks) in cases {
            let make = || match what {
                "Cholesky" => SparseSolver::cholesky(Parallelism::Sequential),
                _ => SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential),
            };
            let mut s = make();
            s.factorize(a).unwrap();
            let mut x = b.to_vec();
            let rep = s.solve_with_held_factor(&moved, &mut x, None, 12).unwrap();
            assert!(rep.converged, "{what}: {rep:?}");
            assert!(rep.iterations <= 6, "{what}: {rep:?}");
            assert!(rep.backward_error <= 1e-12, "{what}: {rep:?}");
            // The same answer as a factorisation of the moved matrix.
            let mut fresh = make();
            fresh.factorize(&moved).unwrap();
            let mut y = b.to_vec();
            fresh.solve_in_place(&moved, &mut y).unwrap();
            for (lo, hi) in blocks {
                let diff = (lo..hi).map(|i| (x[i] - y[i]).abs()).fold(0.0, f64::max);
                let scale = (lo..hi).map(|i| y[i].abs()).fold(0.0, f64::max);
                assert!(
                    diff < 1e-10 * scale,
                    "{what} {lo}..{hi}: {diff:e} of {scale:e}"
                );
            }
            // Started from the solution: no iteration.
            let mut z = b.to_vec();
            let rep0 = s
                .solve_with_held_factor(&moved, &mut z, Some(&y), 12)
                .unwrap();
            assert!(rep0.converged && rep0.iterations == 0, "{what}: {rep0:?}");
            assert_eq!(z, y);
            // Too far for two iterations: not converged, right-hand side untouched.
            let mut w = b.to_vec();
            let rep_far = s.solve_with_held_factor(&far, &mut w, None, 2).unwrap();
            assert!(
                !rep_far.converged && rep_far.iterations == 2,
                "{what}: {rep_far:?}"
            );
            assert_eq!(w, b.to_vec());
        }
        // Another pattern object: refused.
        let mut s = SparseSolver::cholesky(Parallelism::Sequential);
        s.factorize(&lap).unwrap();
        let other = laplace(40, 0.0);
        let mut x = b_lap.clone();
        assert!(s.solve_with_held_factor(&other, &mut x, None, 5).is_err());
    }

    /// Two-thread factorisations (faer's rayon kernels: `Rayon(2)`, and `Auto` above its
    /// size threshold; supernodal and simplicial storage) solve Taylor–Hood Stokes to the
    /// same answer as one thread, to 1e-12 of each block's scale (the summation order of
    /// the parallel updates may differ, so equality is to round-off, not bits).
    /// The prepermuted refactorisation (values gathered into faer's elimination order
    /// once the pattern is analysed) gives the same factor and solutions to the bit as
    /// faer permuting the matrix itself, for LLᵀ and the signed LDLᵀ, supernodal and
    /// simplicial, with AMD, grouped AMD and a given ordering, over refactorisations.
    #[test]
    fn prepermuted_factorisation_is_bit_identical() {
        let check = |a: &CscMatrix, b: &[f64], make: &dyn Fn() -> SparseSolver, what: &str| {
            let mut on = make();
            let mut off = make();
            off.prepermute = false;
            for round in 0..2 {
                let mut a2 = a.clone();
                // a second round with changed values on the same pattern
                if round == 1 {
                    // symmetric: the factor depends on the entry's (i, j) as a set
                    let pat = a2.pattern().clone();
                    for j in 0..pat.n() {
                        for k in pat.col_ptr()[j]..pat.col_ptr()[j + 1] {
                            let i = pat.row_idx()[k];
                            a2.values[k] *= 1.0 + 1e-3 * ((i + j) % 7) as f64;
                        }
                    }
                }
                on.factorize(&a2).unwrap();
                off.factorize(&a2).unwrap();
                assert!(on.pre.is_some() && off.pre.is_none(), "{what}");
                assert_eq!(on.is_supernodal(), off.is_supernodal(), "{what}");
                assert_eq!(on.l_values.len(), off.l_values.len(), "{what}");
                assert!(
                    on.l_values
                        .iter()
                        .zip(&off.l_values)
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{what}: factor values differ"
                );
                assert_eq!(on.regularized_pivots, off.regularized_pivots, "{what}");
                let (mut x, mut y) = (b.to_vec(), b.to_vec());
                on.solve_in_place(&a2, &mut x).unwrap();
                off.solve_in_place(&a2, &mut y).unwrap();
                assert!(
                    x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{what}: solutions differ"
                );
            }
        };
        let lap = laplace(30, 0.0);
        let bl = rhs(lap.n());
        for storage in [FactorStorage::Default, FactorStorage::Simplicial] {
            check(
                &lap,
                &bl,
                &|| SparseSolver::cholesky(Parallelism::Sequential).with_factor_storage(storage),
                &format!("cholesky {storage:?}"),
            );
        }
        let (a, b, signs) = taylor_hood(12, 1.0, 1.0, 0.5);
        for storage in [FactorStorage::Supernodal, FactorStorage::Simplicial] {
            for ordering in three_orderings(&signs) {
                let what = format!("signed LDLᵀ {storage:?} {ordering:?}")
                    .chars()
                    .take(60)
                    .collect::<String>();
                check(
                    &a,
                    &b,
                    &|| {
                        SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
                            .with_factor_storage(storage)
                            .with_ordering(ordering.clone())
                    },
                    &what,
                );
            }
        }
    }

    /// `analyse_in_background` + `factorize` gives the foreground analysis's factor and
    /// solution bit for bit (supernodal and simplicial, every ordering), counts one
    /// analysis, records its wait, and never uses an analysis of another pattern or of a
    /// recipe changed after it started.
    #[test]
    fn background_analysis_is_the_foreground_one() {
        let (a, b, signs) = taylor_hood(12, 1.0, 1.0, 0.5);
        let rev: Vec<usize> = (0..a.n()).rev().collect();
        let lap = laplace(20, 0.0);
        for storage in [FactorStorage::Supernodal, FactorStorage::Simplicial] {
            for ordering in three_orderings(&signs) {
                let make = || {
                    SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
                        .with_factor_storage(storage)
                        .with_ordering(ordering.clone())
                };
                let mut fg = make();
                let mut bg = make();
                bg.analyse_in_background(a.pattern().clone());
                fg.factorize(&a).unwrap();
                bg.factorize(&a).unwrap();
                let what = format!("{storage:?} {}", ordering_name(&ordering));
                assert_eq!(bg.timings().n_symbolic, 1, "{what}");
                assert!(
                    bg.pending.is_none(),
                    "{what}: background analysis not consumed"
                );
                assert!(
                    bg.timings().analysis_wait > 0.0 && bg.timings().symbolic > 0.0,
                    "{what}: the background analysis's time or its wait not recorded"
                );
                assert_eq!(fg.timings().analysis_wait, 0.0, "{what}");
                assert_eq!(fg.is_supernodal(), bg.is_supernodal(), "{what}");
                assert!(
                    fg.l_values.len() == bg.l_values.len()
                        && fg
                            .l_values
                            .iter()
                            .zip(&bg.l_values)
                            .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{what}: factor values differ"
                );
                let (mut x, mut y) = (b.clone(), b.clone());
                fg.solve_in_place(&a, &mut x).unwrap();
                bg.solve_in_place(&a, &mut y).unwrap();
                assert!(
                    x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{what}: solutions differ"
                );
                assert!(rel_residual(&a, &y, &b) < 1e-10, "{what}");
            }
        }
        // an analysis of another pattern is discarded: the factorisation analyses its own
        let mut s = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential);
        s.analyse_in_background(lap.pattern().clone());
        s.factorize(&a).unwrap();
        assert!(s.pending.is_none());
        assert_eq!(s.timings().n_symbolic, 1);
        let mut x = b.clone();
        s.solve_in_place(&a, &mut x).unwrap();
        assert!(
            rel_residual(&a, &x, &b) < 1e-10,
            "discarded background analysis"
        );
        // a recipe changed after the start: the stale analysis is not used
        let mut s = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential);
        s.analyse_in_background(a.pattern().clone());
        let mut s = s.with_ordering(FillOrdering::Custom { fwd: rev.clone() });
        assert!(s.pending.is_none(), "with_ordering keeps a stale analysis");
        s.factorize(&a).unwrap();
        let mut r = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
            .with_ordering(FillOrdering::Custom { fwd: rev.clone() });
        r.factorize(&a).unwrap();
        assert!(
            s.l_values.len() == r.l_values.len()
                && s.l_values
                    .iter()
                    .zip(&r.l_values)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
            "the factor after with_ordering is not that ordering's"
        );
    }

    /// AMD, grouped AMD on the node groups and the reversed dof order for a Taylor–Hood
    /// matrix with these pivot signs.
    fn three_orderings(signs: &[i8]) -> [FillOrdering; 3] {
        [
            FillOrdering::Amd,
            FillOrdering::GroupedAmd {
                group_of_dof: node_groups(signs),
            },
            FillOrdering::Custom {
                fwd: (0..signs.len()).rev().collect(),
            },
        ]
    }

    fn ordering_name(o: &FillOrdering) -> &'static str {
        match o {
            FillOrdering::Amd => "AMD",
            FillOrdering::GroupedAmd { .. } => "grouped AMD",
            FillOrdering::Custom { .. } => "custom",
        }
    }

    #[test]
    fn parallel_factorization_matches_sequential() {
        let (a, b, signs) = taylor_hood(24, 1.0, 1.0, 0.5);
        let groups = node_groups(&signs);
        let solve = |par: Parallelism, storage: FactorStorage| {
            let mut s = SparseSolver::signed_ldlt(signs.clone(), par)
                .with_factor_storage(storage)
                .with_ordering(FillOrdering::GroupedAmd {
                    group_of_dof: groups.clone(),
                });
            s.factorize(&a).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&a, &mut x).unwrap();
            (x, s.is_supernodal())
        };
        let nu = signs.iter().filter(|&&v| v > 0).count();
        for storage in [FactorStorage::Supernodal, FactorStorage::Simplicial] {
            let (x_ref, sn) = solve(Parallelism::Sequential, storage);
            assert_eq!(sn, storage == FactorStorage::Supernodal);
            for par in [
                Parallelism::Rayon(2),
                Parallelism::Auto {
                    threads: 2,
                    min_dofs: 0,
                },
            ] {
                let (x, _) = solve(par, storage);
                for (lo, hi) in [(0, nu), (nu, a.n())] {
                    let diff = (lo..hi)
                        .map(|i| (x[i] - x_ref[i]).abs())
                        .fold(0.0, f64::max);
                    let scale = (lo..hi).map(|i| x_ref[i].abs()).fold(0.0, f64::max);
                    assert!(
                        diff <= 1e-12 * scale,
                        "{par:?} {storage:?}: {diff:e} of {scale:e}"
                    );
                }
            }
        }
        let auto = Parallelism::Auto {
            threads: 2,
            min_dofs: 1000,
        };
        assert_eq!(auto.for_factorization(999), Par::Seq);
        assert_eq!(auto.for_factorization(1000), Par::rayon(2));
        assert_eq!(auto.for_solve(), Par::Seq);
    }

    /// Timing probe (not a test of physics): `cargo test --release -p fem-kernel
    /// probe_taylor_hood -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn probe_taylor_hood_timings() {
        for (len, mu) in [(1.0, 1.0), (1e-4, 1.0)] {
            let (a, b, signs) = taylor_hood(100, len, mu, 0.0);
            let mut s = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential);
            let t = Instant::now();
            s.factorize(&a).unwrap();
            let t_f = t.elapsed().as_secs_f64();
            let t = Instant::now();
            s.factorize(&a).unwrap();
            let t_r = t.elapsed().as_secs_f64();
            let mut x = b.clone();
            let t = Instant::now();
            s.solve_in_place(&a, &mut x).unwrap();
            let t_s = t.elapsed().as_secs_f64();
            let mut y = b.clone();
            let t = Instant::now();
            s.raw_solve(&mut y);
            let t_raw = t.elapsed().as_secs_f64();
            let mut g = SparseSolver::signed_ldlt(signs.clone(), Parallelism::Sequential)
                .with_ordering(FillOrdering::GroupedAmd {
                    group_of_dof: node_groups(&signs),
                });
            let t = Instant::now();
            g.factorize(&a).unwrap();
            let g_first = t.elapsed().as_secs_f64();
            let t = Instant::now();
            g.factorize(&a).unwrap();
            let g_re = t.elapsed().as_secs_f64();
            eprintln!(
                "  grouped AMD: first {g_first:.4}s (symbolic {:.4}s) refactor {g_re:.4}s L nnz {}",
                g.timings().symbolic,
                g.footprint().factor_nnz
            );
            eprintln!(
                "n={} len={len}: first {t_f:.4}s refactor {t_r:.4}s solve+refine {t_s:.4}s raw solve {t_raw:.4}s {:?} L nnz {}",
                a.n(),
                s.last_solve_report(),
                s.footprint().factor_nnz
            );
        }
    }
}
