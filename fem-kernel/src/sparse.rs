//! Sparsity patterns computed once per mesh topology, scatter maps from element
//! dofs to matrix entries, and a compressed-sparse-column matrix whose values are
//! refilled in place (a moved mesh or a new Newton step allocates nothing).
//!
//! Storage is CSC with sorted row indices in every column: exactly the layout
//! faer's sparse factorisations take, so [`CscMatrix::as_faer`] borrows, never copies.

use std::sync::Arc;

/// Collects the nonzero positions of a square matrix before it is compressed.
#[derive(Clone, Debug)]
pub struct PatternBuilder {
    cols: Vec<Vec<usize>>,
}

impl PatternBuilder {
    /// An empty pattern of an `n × n` matrix.
    pub fn new(n: usize) -> Self {
        PatternBuilder {
            cols: vec![Vec::new(); n],
        }
    }

    /// Couple every pair of dofs in `dofs` (one element's dof list).
    pub fn add_clique(&mut self, dofs: &[usize]) {
        for &j in dofs {
            self.cols[j].extend_from_slice(dofs);
        }
    }

    /// Couple rows `rows` with columns `cols` (and the transposed block, so the
    /// pattern stays structurally symmetric).
    pub fn add_block(&mut self, rows: &[usize], cols: &[usize]) {
        for &j in cols {
            self.cols[j].extend_from_slice(rows);
        }
        for &i in rows {
            self.cols[i].extend_from_slice(cols);
        }
    }

    /// A single entry `(i, j)` and its transpose.
    pub fn add_entry(&mut self, i: usize, j: usize) {
        self.cols[j].push(i);
        self.cols[i].push(j);
    }

    /// Compress. Every diagonal entry is included so Dirichlet rows and
    /// regularisation always have a slot.
    pub fn build(mut self) -> SparsityPattern {
        let n = self.cols.len();
        let mut col_ptr = Vec::with_capacity(n + 1);
        col_ptr.push(0);
        let mut row_idx = Vec::new();
        for (j, c) in self.cols.iter_mut().enumerate() {
            c.push(j);
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len());
            *c = Vec::new();
        }
        SparsityPattern {
            n,
            col_ptr,
            row_idx,
        }
    }
}

/// The compressed (CSC, sorted, structurally symmetric) pattern of a square matrix.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SparsityPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SparsityPattern {
    /// Pattern of the matrix assembled from `cliques` (element dof lists).
    pub fn from_cliques<'a>(n: usize, cliques: impl IntoIterator<Item = &'a [usize]>) -> Self {
        let mut b = PatternBuilder::new(n);
        for c in cliques {
            b.add_clique(c);
        }
        b.build()
    }

    /// A pattern from its CSC arrays (`col_ptr` of length `n + 1`, row indices strictly
    /// increasing within each column, every diagonal present), or a message naming the
    /// first defect. For builders that know each column's sorted rows (no sort needed).
    pub fn from_csc(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Result<Self, String> {
        if col_ptr.len() != n + 1 || col_ptr[0] != 0 || col_ptr[n] != row_idx.len() {
            return Err(format!(
                "col_ptr: length {} (need {}), first {:?}, last {:?} (need 0 and {})",
                col_ptr.len(),
                n + 1,
                col_ptr.first(),
                col_ptr.last(),
                row_idx.len()
            ));
        }
        for j in 0..n {
            let (lo, hi) = (col_ptr[j], col_ptr[j + 1]);
            if lo > hi {
                return Err(format!("col_ptr decreases at column {j}"));
            }
            let rows = &row_idx[lo..hi];
            if rows.windows(2).any(|w| w[0] >= w[1]) || rows.last().is_some_and(|&r| r >= n) {
                return Err(format!(
                    "column {j}: rows not strictly increasing or out of range"
                ));
            }
            if rows.binary_search(&j).is_err() {
                return Err(format!("column {j}: no diagonal entry"));
            }
        }
        Ok(SparsityPattern {
            n,
            col_ptr,
            row_idx,
        })
    }

    /// Matrix dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Borrow as a faer symbolic sparse matrix (no copy).
    pub fn as_faer(&self) -> faer::sparse::SymbolicSparseColMatRef<'_, usize> {
        // SAFETY of the invariants faer checks: pointers are monotone, rows sorted and in range.
        faer::sparse::SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        )
    }

    /// Column pointers (length `n + 1`).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// Row indices, sorted within each column.
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// Storage position of entry `(row, col)`, if it is in the pattern.
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        let (a, b) = (self.col_ptr[col], self.col_ptr[col + 1]);
        self.row_idx[a..b].binary_search(&row).ok().map(|k| a + k)
    }

    /// Scatter map for a list of cliques: for clique `e` with dofs `d`, entry
    /// `(i, j)` of its local (row-major) matrix lands at position
    /// `map.positions(e)[i * d.len() + j]`. Panics if a clique is not in the pattern.
    pub fn scatter_map<'a>(&self, cliques: impl IntoIterator<Item = &'a [usize]>) -> ScatterMap {
        let mut offsets = vec![0usize];
        let mut entries = Vec::new();
        for d in cliques {
            for &i in d {
                for &j in d {
                    let p = self
                        .find(i, j)
                        .expect("clique entry missing from the sparsity pattern");
                    entries.push(p as u32);
                }
            }
            offsets.push(entries.len());
        }
        ScatterMap { offsets, entries }
    }
}

/// For each clique (element), the storage positions of its local matrix entries.
#[derive(Clone, Debug)]
pub struct ScatterMap {
    offsets: Vec<usize>,
    entries: Vec<u32>,
}

impl ScatterMap {
    /// Positions of clique `e`'s local entries, row-major.
    #[inline]
    pub fn positions(&self, e: usize) -> &[u32] {
        &self.entries[self.offsets[e]..self.offsets[e + 1]]
    }

    /// Number of cliques.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// True when there are no cliques.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A square CSC matrix over a shared [`SparsityPattern`].
#[derive(Clone, Debug)]
pub struct CscMatrix {
    pattern: Arc<SparsityPattern>,
    /// Values, one per pattern entry.
    pub values: Vec<f64>,
}

impl CscMatrix {
    /// All-zero matrix with the given pattern.
    pub fn zeros(pattern: Arc<SparsityPattern>) -> Self {
        let nnz = pattern.nnz();
        CscMatrix {
            pattern,
            values: vec![0.0; nnz],
        }
    }

    /// The pattern.
    pub fn pattern(&self) -> &Arc<SparsityPattern> {
        &self.pattern
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.pattern.n
    }

    /// Zero every value, keeping storage.
    pub fn set_zero(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Add a clique's local row-major matrix through the scatter map.
    #[inline]
    pub fn add_local(&mut self, scatter: &ScatterMap, e: usize, local: &[f64]) {
        let pos = scatter.positions(e);
        debug_assert_eq!(pos.len(), local.len());
        for (&p, &v) in pos.iter().zip(local) {
            self.values[p as usize] += v;
        }
    }

    /// Add `v` at `(row, col)`; panics if the entry is not in the pattern.
    pub fn add(&mut self, row: usize, col: usize, v: f64) {
        let p = self.pattern.find(row, col).expect("entry not in pattern");
        self.values[p] += v;
    }

    /// Value at `(row, col)` (zero if not stored).
    pub fn get(&self, row: usize, col: usize) -> f64 {
        self.pattern.find(row, col).map_or(0.0, |p| self.values[p])
    }

    /// `y = A x`.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        self.mul_vec_add(x, y);
    }

    /// `y += A x`.
    pub fn mul_vec_add(&self, x: &[f64], y: &mut [f64]) {
        self.mul_vec_scaled(x, y, 1.0);
    }

    /// `y −= A x`.
    pub fn mul_vec_sub(&self, x: &[f64], y: &mut [f64]) {
        self.mul_vec_scaled(x, y, -1.0);
    }

    /// `y += s A x` column by column (columns with `x_j = 0` skipped), `s = ±1`.
    fn mul_vec_scaled(&self, x: &[f64], y: &mut [f64], s: f64) {
        let p = &*self.pattern;
        assert!(
            x.len() >= p.n && y.len() >= p.n,
            "mul_vec: vector shorter than the matrix"
        );
        for (j, &xj) in x[..p.n].iter().enumerate() {
            if xj == 0.0 {
                continue;
            }
            let sx = s * xj;
            let (lo, hi) = (p.col_ptr[j], p.col_ptr[j + 1]);
            for (&i, &v) in p.row_idx[lo..hi].iter().zip(&self.values[lo..hi]) {
                y[i] += v * sx;
            }
        }
    }

    /// Impose `x[j] = g[j]` for every `j` with `fixed[j]`, by symmetric
    /// elimination: the fixed columns move to the right-hand side, fixed rows and
    /// columns are zeroed, and the diagonal keeps its value (or 1 if it was zero),
    /// with `rhs[j] = diag · g[j]`. Symmetry and definiteness are preserved.
    pub fn apply_dirichlet(&mut self, fixed: &[bool], g: &[f64], rhs: &mut [f64]) {
        let p = &*self.pattern;
        let mut diag = vec![0.0; p.n];
        for j in 0..p.n {
            for k in p.col_ptr[j]..p.col_ptr[j + 1] {
                let i = p.row_idx[k];
                if i == j {
                    if fixed[j] {
                        if self.values[k] == 0.0 {
                            self.values[k] = 1.0;
                        }
                        diag[j] = self.values[k];
                    }
                    continue;
                }
                if fixed[j] {
                    if !fixed[i] {
                        rhs[i] -= self.values[k] * g[j];
                    }
                    self.values[k] = 0.0;
                } else if fixed[i] {
                    self.values[k] = 0.0;
                }
            }
        }
        for j in 0..p.n {
            if fixed[j] {
                rhs[j] = diag[j] * g[j];
            }
        }
    }

    /// Borrow as a faer sparse matrix (no copy).
    pub fn as_faer(&self) -> faer::sparse::SparseColMatRef<'_, usize, f64> {
        faer::sparse::SparseColMatRef::new(self.pattern.as_faer(), &self.values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `from_csc` rebuilds a builder's pattern from its arrays and names the defect of
    /// unsorted rows, a missing diagonal and inconsistent pointers.
    #[test]
    fn from_csc_round_trip_and_defects() {
        let cliques: Vec<Vec<usize>> = vec![vec![0, 1, 2], vec![1, 2, 3]];
        let p = SparsityPattern::from_cliques(4, cliques.iter().map(|c| c.as_slice()));
        let q = SparsityPattern::from_csc(4, p.col_ptr().to_vec(), p.row_idx().to_vec()).unwrap();
        assert_eq!(p, q);
        let unsorted = SparsityPattern::from_csc(2, vec![0, 2, 3], vec![1, 0, 1]);
        assert!(unsorted.unwrap_err().contains("column 0"));
        let no_diag = SparsityPattern::from_csc(2, vec![0, 1, 2], vec![1, 1]);
        assert!(no_diag.unwrap_err().contains("no diagonal"));
        assert!(SparsityPattern::from_csc(2, vec![0, 1], vec![0]).is_err());
    }

    #[test]
    fn pattern_scatter_and_dirichlet() {
        let cliques: Vec<Vec<usize>> = vec![vec![0, 1, 2], vec![1, 2, 3]];
        let pat = Arc::new(SparsityPattern::from_cliques(
            4,
            cliques.iter().map(|c| c.as_slice()),
        ));
        assert_eq!(pat.nnz(), 14); // 4x4 minus (0,3),(3,0)
        let sc = pat.scatter_map(cliques.iter().map(|c| c.as_slice()));
        let mut a = CscMatrix::zeros(pat.clone());
        let k = [2.0, -1.0, -1.0, -1.0, 2.0, -1.0, -1.0, -1.0, 2.0];
        a.add_local(&sc, 0, &k);
        a.add_local(&sc, 1, &k);
        assert_eq!(a.get(1, 1), 4.0);
        assert_eq!(a.get(0, 3), 0.0);
        let x = [1.0, 2.0, 3.0, 4.0];
        let mut y = [0.0; 4];
        a.mul_vec(&x, &mut y);
        assert_eq!(
            y,
            [
                2.0 - 2.0 - 3.0,
                -1.0 + 8.0 - 6.0 - 4.0,
                -1.0 - 4.0 + 12.0 - 4.0,
                -2.0 - 3.0 + 8.0
            ]
        );
        let mut rhs = [0.0; 4];
        let fixed = [true, false, false, false];
        a.apply_dirichlet(&fixed, &[5.0, 0.0, 0.0, 0.0], &mut rhs);
        assert_eq!(rhs, [10.0, 5.0, 5.0, 0.0]);
        assert_eq!(a.get(1, 0), 0.0);
        assert_eq!(a.get(0, 1), 0.0);
        assert_eq!(a.get(0, 0), 2.0);
    }
}
