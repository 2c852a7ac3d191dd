//! Signed LDLᵀ for the Taylor–Hood saddle-point matrix with a fill-reducing
//! ordering computed on the **node graph** (one supervariable per mesh node:
//! u_x, u_y and, at vertices, p), expanded to dofs.
//!
//! Why not `fem_kernel::linsolve::SparseSolver::signed_ldlt` directly: it runs AMD
//! on the full dof graph. Measured on the seed mesh with 290k unknowns (this
//! machine): dof-graph AMD + symbolic 0.9–1.05 s, numeric 1.4 s; node-graph AMD
//! 0.16 s + symbolic 0.2 s, numeric 0.82–0.93 s at the same fill (40.0M vs 39.9M
//! entries in L), because the node's dofs stay contiguous and form wider
//! supernodes. Everything else (dynamic sign regularisation, one step of
//! iterative refinement, symbolic reuse) follows the kernel's solver.

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::SymbolicSparseColMat;
use faer::{Conj, MatMut, Side};

use fem_kernel::linsolve::{LinearSolveError, LinearSolver, Parallelism, SolveTimings};
use fem_kernel::sparse::CscMatrix;

use crate::stokes::TaylorHoodDofs;

/// Dof permutation `fwd` (new position → old dof) from AMD on the node graph
/// (`adjacency[k]`: sorted nodes sharing an element with node k, k included).
pub fn node_graph_amd_ordering(
    adjacency: &[Vec<usize>],
    dofs: &TaylorHoodDofs,
) -> Result<Vec<usize>, LinearSolveError> {
    let nn = adjacency.len();
    let mut cp = Vec::with_capacity(nn + 1);
    cp.push(0usize);
    let mut ri = Vec::new();
    for (j, c) in adjacency.iter().enumerate() {
        ri.extend(c.iter().copied().filter(|&i| i != j));
        cp.push(ri.len());
    }
    let nnz = ri.len();
    let g = SymbolicSparseColMat::new_checked(nn, nn, cp, None, ri);
    let mut perm = vec![0usize; nn];
    let mut pinv = vec![0usize; nn];
    let mut buf = MemBuffer::try_new(faer::sparse::linalg::amd::order_scratch::<usize>(nn, nnz))
        .map_err(|_| {
            LinearSolveError::NotFactorizable("out of memory for the AMD ordering".into())
        })?;
    faer::sparse::linalg::amd::order(
        &mut perm,
        &mut pinv,
        g.as_ref(),
        Default::default(),
        MemStack::new(&mut buf),
    )
    .map_err(|e| LinearSolveError::NotFactorizable(format!("AMD ordering failed: {e:?}")))?;
    let mut fwd = Vec::with_capacity(dofs.n_dofs());
    for &k in &perm {
        fwd.push(dofs.velocity(k, 0));
        fwd.push(dofs.velocity(k, 1));
        if k < dofs.n_vertices {
            fwd.push(dofs.pressure(k));
        }
    }
    Ok(fwd)
}

/// Signed LDLᵀ over a node-graph ordering (see module docs).
pub struct NodeOrderedLdlt {
    signs: Vec<i8>,
    fwd: Vec<usize>,
    inv: Vec<usize>,
    par: Parallelism,
    max_refinement: usize,
    symbolic: Option<SymbolicCholesky<usize>>,
    pattern: Option<std::sync::Arc<fem_kernel::sparse::SparsityPattern>>,
    l_values: Vec<f64>,
    factor_buf: Option<MemBuffer>,
    solve_buf: Option<MemBuffer>,
    effective: Vec<i8>,
    factorized: bool,
    timings: SolveTimings,
}

impl NodeOrderedLdlt {
    /// For the Taylor–Hood system of `mesh`; the ordering is computed here (once per topology).
    pub fn new(
        adjacency: &[Vec<usize>],
        dofs: &TaylorHoodDofs,
        par: Parallelism,
    ) -> Result<Self, LinearSolveError> {
        let t = Instant::now();
        let fwd = node_graph_amd_ordering(adjacency, dofs)?;
        let mut inv = vec![0usize; fwd.len()];
        for (i, &f) in fwd.iter().enumerate() {
            inv[f] = i;
        }
        let timings = SolveTimings {
            symbolic: t.elapsed().as_secs_f64(),
            ..Default::default()
        };
        Ok(NodeOrderedLdlt {
            signs: dofs.ldlt_signs(),
            fwd,
            inv,
            par,
            max_refinement: 1,
            symbolic: None,
            pattern: None,
            l_values: Vec::new(),
            factor_buf: None,
            solve_buf: None,
            effective: Vec::new(),
            factorized: false,
            timings,
        })
    }

    /// Maximum iterative-refinement steps per solve (default 1).
    pub fn with_refinement(mut self, steps: usize) -> Self {
        self.max_refinement = steps;
        self
    }

    fn raw_solve(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let sym = self.symbolic.as_ref().expect("factorised");
        let stack = MemStack::new(self.solve_buf.as_mut().expect("allocated"));
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        LdltRef::new(sym, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            mat,
            self.par.to_faer(),
            stack,
        );
    }
}

/// (δ, ε) of the dynamic regularisation and the effective signs: decoupled rows
/// (eliminated Dirichlet dofs) keep their diagonal's sign; the scale is the
/// largest Schur-complement estimate S_j = Σ_i a_ij²/|a_ii| over coupled pressure rows.
fn regularisation(a: &CscMatrix, signs: &[i8], effective: &mut Vec<i8>) -> (f64, f64) {
    let n = a.n();
    let (cp, ri) = (a.pattern().col_ptr(), a.pattern().row_idx());
    effective.clear();
    effective.extend_from_slice(signs);
    let mut diag = vec![0.0; n];
    for j in 0..n {
        for k in cp[j]..cp[j + 1] {
            if ri[k] == j {
                diag[j] = a.values[k];
            }
        }
    }
    let mut scale = 0.0f64;
    for j in 0..n {
        let mut coupled = false;
        let mut s = diag[j].abs();
        for k in cp[j]..cp[j + 1] {
            let i = ri[k];
            if i != j && a.values[k] != 0.0 {
                coupled = true;
                if signs[i] > 0 && diag[i] != 0.0 {
                    s += a.values[k] * a.values[k] / diag[i].abs();
                }
            }
        }
        if !coupled && diag[j] != 0.0 {
            effective[j] = if diag[j] > 0.0 { 1 } else { -1 };
        } else if signs[j] < 0 {
            scale = scale.max(s);
        }
    }
    if !(scale > 0.0 && scale.is_finite()) {
        scale = diag.iter().fold(0.0f64, |m, d| m.max(d.abs())).max(1.0);
    }
    (1e-8 * scale, 1e-13 * scale)
}

impl LinearSolver for NodeOrderedLdlt {
    fn factorize(&mut self, a: &CscMatrix) -> Result<(), LinearSolveError> {
        let n = a.n();
        if n != self.fwd.len() {
            return Err(LinearSolveError::Dimension {
                expected: self.fwd.len(),
                got: n,
            });
        }
        if a.values.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolveError::NotFactorizable(
                "matrix has a non-finite entry".into(),
            ));
        }
        self.factorized = false;
        let par = self.par.to_faer();
        let same = self
            .pattern
            .as_ref()
            .is_some_and(|p| std::sync::Arc::ptr_eq(p, a.pattern()));
        if !same {
            let t = Instant::now();
            let perm = PermRef::new_checked(&self.fwd, &self.inv, n);
            let sym = factorize_symbolic_cholesky(
                a.as_faer().symbolic(),
                Side::Lower,
                SymmetricOrdering::Custom(perm),
                CholeskySymbolicParams::default(),
            )
            .map_err(|e| {
                LinearSolveError::NotFactorizable(format!("symbolic LDLᵀ failed: {e:?}"))
            })?;
            self.l_values = vec![0.0; sym.len_val()];
            let fb = MemBuffer::try_new(
                sym.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
            )
            .map_err(|_| {
                LinearSolveError::NotFactorizable("out of memory (LDLᵀ scratch)".into())
            })?;
            let sb =
                MemBuffer::try_new(sym.solve_in_place_scratch::<f64>(1, par)).map_err(|_| {
                    LinearSolveError::NotFactorizable("out of memory (solve scratch)".into())
                })?;
            self.factor_buf = Some(fb);
            self.solve_buf = Some(sb);
            self.symbolic = Some(sym);
            self.pattern = Some(a.pattern().clone());
            self.timings.symbolic += t.elapsed().as_secs_f64();
            self.timings.n_symbolic += 1;
        }
        let t = Instant::now();
        let mut eff = std::mem::take(&mut self.effective);
        let (delta, epsilon) = regularisation(a, &self.signs, &mut eff);
        let reg = LdltRegularization {
            dynamic_regularization_signs: Some(eff.as_slice()),
            dynamic_regularization_delta: delta,
            dynamic_regularization_epsilon: epsilon,
        };
        let sym = self.symbolic.as_ref().expect("symbolic set");
        let r = sym.factorize_numeric_ldlt::<f64>(
            &mut self.l_values,
            a.as_faer(),
            Side::Lower,
            reg,
            par,
            MemStack::new(self.factor_buf.as_mut().expect("allocated")),
            Default::default(),
        );
        self.effective = eff;
        r.map_err(|e| LinearSolveError::NotFactorizable(format!("LDLᵀ: {e:?}")))?;
        self.timings.numeric += t.elapsed().as_secs_f64();
        self.timings.n_numeric += 1;
        self.factorized = true;
        Ok(())
    }

    fn solve_in_place(&mut self, a: &CscMatrix, rhs: &mut [f64]) -> Result<(), LinearSolveError> {
        if !self.factorized {
            return Err(LinearSolveError::NotFactorized);
        }
        if rhs.len() != self.fwd.len() {
            return Err(LinearSolveError::Dimension {
                expected: self.fwd.len(),
                got: rhs.len(),
            });
        }
        let t = Instant::now();
        if self.max_refinement == 0 {
            self.raw_solve(rhs);
        } else {
            let b = rhs.to_vec();
            self.raw_solve(rhs);
            let mut r = vec![0.0; b.len()];
            for _ in 0..self.max_refinement {
                a.mul_vec(rhs, &mut r);
                for (ri, bi) in r.iter_mut().zip(&b) {
                    *ri = bi - *ri;
                }
                self.raw_solve(&mut r);
                for (x, d) in rhs.iter_mut().zip(&r) {
                    *x += d;
                }
            }
        }
        self.timings.solve += t.elapsed().as_secs_f64();
        self.timings.n_solve += 1;
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolveError::NonFinite);
        }
        Ok(())
    }

    fn timings(&self) -> SolveTimings {
        self.timings
    }
}
