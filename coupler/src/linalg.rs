//! Small dense kernels on flat `f64` slices and the filtered, incrementally updated QR
//! factorisation that IQN-ILS / IQN-IMVJ use for their least-squares problems.
//!
//! Everything here is plain Rust on `Vec<f64>` columns: the matrices are tall and skinny
//! (n interface values × at most a few hundred columns), so the cost is dominated by
//! O(n·m) dot products and axpys which the compiler vectorises well.

use serde::{Deserialize, Serialize};

/// Euclidean inner product `a·b`.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    // Four independent accumulators let the loop vectorise and keep summation error small.
    let mut acc = [0.0f64; 4];
    let chunks = a.len() / 4;
    for c in 0..chunks {
        let i = 4 * c;
        acc[0] += a[i] * b[i];
        acc[1] += a[i + 1] * b[i + 1];
        acc[2] += a[i + 2] * b[i + 2];
        acc[3] += a[i + 3] * b[i + 3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for i in 4 * chunks..a.len() {
        s += a[i] * b[i];
    }
    s
}

/// Euclidean norm `‖a‖₂`.
pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `y ← y + alpha·x`.
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    debug_assert_eq!(x.len(), y.len());
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `a − b` as a new vector.
pub fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// True if every entry is finite.
pub fn all_finite(a: &[f64]) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// Outcome of trying to append a column to a [`FilteredQr`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AppendOutcome {
    /// The column was appended as the last column.
    Appended,
    /// The column's part orthogonal to the existing columns was below `limit × ‖column‖`:
    /// it was not appended (the caller decides what to drop).
    Dependent,
}

/// Thin QR factorisation `V = Q R` of a tall matrix held column by column, with a
/// linear-dependence filter (preCICE's QR2 criterion: a column is dependent when the norm of
/// its orthogonal part is below `limit × ‖column‖`).
///
/// Appending a column costs O(n·m) (modified Gram–Schmidt with one re-orthogonalisation
/// pass); deleting any column costs O(n·m) (Givens rotations restore the triangle). The
/// columns carry caller-chosen integer ids so that the caller can keep its own matrices in
/// any order.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FilteredQr {
    /// Orthonormal columns of Q, each of length n.
    q: Vec<Vec<f64>>,
    /// Upper-triangular R stored by columns: `r[j][i]` is R(i, j) for i ≤ j.
    r: Vec<Vec<f64>>,
    /// Id of the column of V at each position.
    ids: Vec<u64>,
}

impl FilteredQr {
    /// An empty factorisation.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.q.len()
    }

    /// Ids of the columns in factorisation order.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }

    /// Removes all columns.
    pub fn clear(&mut self) {
        self.q.clear();
        self.r.clear();
        self.ids.clear();
    }

    /// Appends column `v` (id `id`) at the end unless it is dependent on the present columns
    /// (orthogonal part below `limit·‖v‖`, or `v` zero).
    pub fn append(&mut self, id: u64, v: &[f64], limit: f64) -> AppendOutcome {
        let vnorm = norm(v);
        if !(vnorm > 0.0) || !vnorm.is_finite() {
            return AppendOutcome::Dependent;
        }
        let m = self.q.len();
        let mut w = v.to_vec();
        let mut rcol = vec![0.0; m + 1];
        // Two passes of modified Gram–Schmidt ("twice is enough", Giraud et al.).
        for _pass in 0..2 {
            for (i, qi) in self.q.iter().enumerate() {
                let c = dot(qi, &w);
                rcol[i] += c;
                axpy(-c, qi, &mut w);
            }
        }
        let wnorm = norm(&w);
        if wnorm < limit * vnorm || wnorm == 0.0 {
            return AppendOutcome::Dependent;
        }
        let inv = 1.0 / wnorm;
        w.iter_mut().for_each(|x| *x *= inv);
        rcol[m] = wnorm;
        self.q.push(w);
        self.r.push(rcol);
        self.ids.push(id);
        AppendOutcome::Appended
    }

    /// Deletes the column with id `id` (no-op if absent), restoring the triangle with Givens
    /// rotations.
    pub fn delete(&mut self, id: u64) {
        let Some(pos) = self.ids.iter().position(|&x| x == id) else {
            return;
        };
        self.r.remove(pos);
        self.ids.remove(pos);
        let m = self.r.len();
        // Columns pos..m of R now have one sub-diagonal entry (Hessenberg): annihilate
        // R(j+1, j) for j = pos..m with rotations acting on rows j, j+1 of R and columns
        // j, j+1 of Q.
        for j in pos..m {
            let a = self.r[j][j];
            let b = self.r[j][j + 1];
            let h = a.hypot(b);
            let (c, s) = if h == 0.0 { (1.0, 0.0) } else { (a / h, b / h) };
            for k in j..m {
                let rj = self.r[k][j];
                let rj1 = self.r[k][j + 1];
                self.r[k][j] = c * rj + s * rj1;
                self.r[k][j + 1] = -s * rj + c * rj1;
            }
            let (left, right) = self.q.split_at_mut(j + 1);
            let qa = &mut left[j];
            let qb = &mut right[0];
            for (x, y) in qa.iter_mut().zip(qb.iter_mut()) {
                let xa = *x;
                let yb = *y;
                *x = c * xa + s * yb;
                *y = -s * xa + c * yb;
            }
            // Row j+1 of column j is now zero: drop it.
            self.r[j].truncate(j + 1);
        }
        self.q.truncate(m);
        // Last column may still carry an extra row entry if pos == m (deleted last column).
        for (j, col) in self.r.iter_mut().enumerate() {
            col.truncate(j + 1);
        }
    }

    /// Least-squares coefficients `α = argmin ‖V α − b‖₂ = R⁻¹ Qᵀ b`, indexed like [`ids`].
    ///
    /// [`ids`]: FilteredQr::ids
    pub fn solve_least_squares(&self, b: &[f64]) -> Vec<f64> {
        let m = self.q.len();
        let mut y: Vec<f64> = self.q.iter().map(|qi| dot(qi, b)).collect();
        for i in (0..m).rev() {
            let mut s = y[i];
            for j in i + 1..m {
                s -= self.r[j][i] * y[j];
            }
            y[i] = s / self.r[i][i];
        }
        y
    }

    /// `Qᵀ b` followed by `R⁻¹`: the pseudo-inverse rows `V⁺ = R⁻¹ Qᵀ` as dense rows (m × n).
    pub fn pseudo_inverse_rows(&self) -> Vec<Vec<f64>> {
        let m = self.q.len();
        let n = self.q.first().map_or(0, |q| q.len());
        // Rows of R⁻¹ Qᵀ: solve R X = Qᵀ by back substitution on rows.
        let mut rows: Vec<Vec<f64>> = self.q.clone();
        for i in (0..m).rev() {
            let mut row = std::mem::take(&mut rows[i]);
            for j in i + 1..m {
                let c = self.r[j][i];
                axpy(-c, &rows[j], &mut row);
            }
            let inv = 1.0 / self.r[i][i];
            row.iter_mut().for_each(|x| *x *= inv);
            rows[i] = row;
        }
        debug_assert!(rows.iter().all(|r| r.len() == n));
        rows
    }

    /// Condition number estimate of R (ratio of largest to smallest |diagonal| entry), a cheap
    /// proxy for the conditioning of the least-squares problem. 1 for an empty factorisation.
    pub fn diagonal_condition(&self) -> f64 {
        let d: Vec<f64> = (0..self.r.len()).map(|i| self.r[i][i].abs()).collect();
        if d.is_empty() {
            return 1.0;
        }
        let max = d.iter().cloned().fold(0.0, f64::max);
        let min = d.iter().cloned().fold(f64::INFINITY, f64::min);
        max / min
    }

    /// Smallest `|R(i,i)| / ‖V(:,i)‖` over the columns: the fraction of each column's norm that
    /// is orthogonal to the columns before it in factorisation order. The filter keeps it at or
    /// above its limit, which bounds the condition number of the column-normalised V.
    /// 1 for an empty factorisation.
    pub fn min_orthogonal_fraction(&self) -> f64 {
        self.r
            .iter()
            .enumerate()
            .map(|(i, col)| col[i].abs() / norm(col))
            .fold(1.0, f64::min)
    }

    /// Diagonal of R (|R(i,i)| is the norm of column i's part orthogonal to the columns before it).
    pub fn r_diagonal(&self) -> Vec<f64> {
        (0..self.r.len()).map(|i| self.r[i][i]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn qr_least_squares_matches_normal_equations_after_deletions() {
        let n = 40;
        let mut seed = 7u64;
        let cols: Vec<Vec<f64>> = (0..6)
            .map(|_| (0..n).map(|_| lcg(&mut seed)).collect())
            .collect();
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut qr = FilteredQr::new();
        for (i, c) in cols.iter().enumerate() {
            assert_eq!(qr.append(i as u64, c, 1e-2), AppendOutcome::Appended);
        }
        qr.delete(0);
        qr.delete(3);
        let keep = [1usize, 2, 4, 5];
        assert_eq!(qr.ids(), &[1, 2, 4, 5]);
        let alpha = qr.solve_least_squares(&b);
        // Residual of the LS solution must be orthogonal to every kept column.
        let mut res = b.clone();
        for (k, &c) in keep.iter().enumerate() {
            axpy(-alpha[k], &cols[c], &mut res);
        }
        for &c in &keep {
            assert!(
                dot(&cols[c], &res).abs() < 1e-12,
                "normal equations violated"
            );
        }
        // Q stays orthonormal after the Givens deletions.
        for i in 0..qr.q.len() {
            for j in 0..qr.q.len() {
                let e = dot(&qr.q[i], &qr.q[j]) - if i == j { 1.0 } else { 0.0 };
                assert!(e.abs() < 1e-12);
            }
        }
        // Pseudo-inverse rows reproduce alpha.
        let pinv = qr.pseudo_inverse_rows();
        for k in 0..alpha.len() {
            assert!((dot(&pinv[k], &b) - alpha[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn dependent_column_is_rejected() {
        let a = vec![1.0, 0.0, 0.0];
        let b = vec![1.0, 1e-3, 0.0];
        let mut qr = FilteredQr::new();
        assert_eq!(qr.append(0, &a, 1e-2), AppendOutcome::Appended);
        assert_eq!(qr.append(1, &b, 1e-2), AppendOutcome::Dependent);
        assert_eq!(
            qr.append(2, &[0.0, 1.0, 0.0], 1e-2),
            AppendOutcome::Appended
        );
    }
}
