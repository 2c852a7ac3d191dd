//! Per-block scaling of residuals for the quasi-Newton least-squares problems.
//!
//! The blocks of a stacked fixed-point vector have different units (m, N/m) and magnitudes
//! that differ by many orders; without scaling, the QR filter and the least-squares fit only
//! see the block with the largest numbers. A preconditioner multiplies block `b` by a weight
//! `w_b` before the residual differences enter the QR factorisation.
//!
//! Difference from preCICE: weights are recomputed at the start of each time window (from
//! the previous window's residuals) and then frozen for the window, so the incremental QR
//! stays valid through the window; the QR is rebuilt once when the weights change. preCICE
//! updates them every iteration and rebuilds the QR each time.

use serde::{Deserialize, Serialize};

use crate::layout::BlockLayout;
use crate::linalg::norm;

/// How block weights are chosen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PreconditionerKind {
    /// All weights 1.
    Identity,
    /// Fixed user weights, one per block (e.g. 1 / typical magnitude of the block, in 1/unit).
    Constant(Vec<f64>),
    /// `w_b = 1 / ‖H(x)_b‖` at the first iteration of the window.
    Value,
    /// preCICE's residual-sum: `w_b = 1 / Σ_k (‖r_b,k‖ / ‖r_k‖)`, the sum over the iterations of
    /// the previous window (the first window uses its first residual).
    ResidualSum,
}

/// Block weights plus the statistics that update them.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Preconditioner {
    kind: PreconditionerKind,
    weights: Vec<f64>,
    residual_sums: Vec<f64>,
    /// After this many windows the weights stay fixed (`None`: never freeze).
    freeze_after_windows: Option<usize>,
    windows_completed: usize,
    initialized: bool,
}

impl Preconditioner {
    /// A preconditioner of the given kind.
    pub fn new(kind: PreconditionerKind) -> Self {
        Self {
            kind,
            weights: Vec::new(),
            residual_sums: Vec::new(),
            freeze_after_windows: None,
            windows_completed: 0,
            initialized: false,
        }
    }

    /// Freezes the weights after `n` completed windows (IQN-IMVJ needs fixed weights because its
    /// Jacobian from past windows lives in scaled space).
    pub fn freeze_after(mut self, n: usize) -> Self {
        self.freeze_after_windows = Some(n);
        self
    }

    /// Sets the number of blocks; weights start at 1.
    pub fn initialize(&mut self, layout: &BlockLayout) {
        let nb = layout.n_blocks();
        self.weights = vec![1.0; nb];
        self.residual_sums = vec![0.0; nb];
        self.initialized = false;
        self.windows_completed = 0;
        if let PreconditionerKind::Constant(w) = &self.kind {
            for (b, wb) in self.weights.iter_mut().enumerate() {
                *wb = w.get(b).copied().unwrap_or(1.0);
            }
        }
    }

    /// Current weights, one per block.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    fn frozen(&self) -> bool {
        self.freeze_after_windows
            .is_some_and(|n| self.windows_completed >= n)
            && self.initialized
    }

    /// Called with every residual `r = H(x) − x` and value `H(x)`; `first_in_window` marks the
    /// first iteration of a window. Returns true when the weights changed (the caller must then
    /// rebuild anything factorised in scaled space).
    pub fn observe(
        &mut self,
        layout: &BlockLayout,
        x_tilde: &[f64],
        r: &[f64],
        first_in_window: bool,
    ) -> bool {
        let rn = layout.block_norms(r);
        let total = norm(r);
        let mut changed = false;
        if first_in_window && !self.frozen() {
            let new_weights: Option<Vec<f64>> = match &self.kind {
                PreconditionerKind::Identity | PreconditionerKind::Constant(_) => None,
                PreconditionerKind::Value => Some(inverse_guarded(&layout.block_norms(x_tilde))),
                PreconditionerKind::ResidualSum => {
                    if self.residual_sums.iter().any(|&s| s > 0.0) {
                        Some(inverse_guarded(&self.residual_sums))
                    } else if total > 0.0 {
                        Some(inverse_guarded(
                            &rn.iter().map(|v| v / total).collect::<Vec<_>>(),
                        ))
                    } else {
                        None
                    }
                }
            };
            if let Some(w) = new_weights {
                if w != self.weights {
                    self.weights = w;
                    changed = true;
                }
            }
            self.initialized = true;
            self.residual_sums.iter_mut().for_each(|s| *s = 0.0);
        }
        if total > 0.0 {
            for (s, v) in self.residual_sums.iter_mut().zip(&rn) {
                *s += v / total;
            }
        }
        changed
    }

    /// Marks a window as completed (for freezing).
    pub fn window_completed(&mut self) {
        self.windows_completed += 1;
    }

    /// Writes `w_b · v_b` into `out`.
    pub fn apply(&self, layout: &BlockLayout, v: &[f64], out: &mut [f64]) {
        for b in 0..layout.n_blocks() {
            let w = self.weights[b];
            for i in layout.range(b) {
                out[i] = w * v[i];
            }
        }
    }

    /// `w_b · v_b` as a new vector.
    pub fn scaled(&self, layout: &BlockLayout, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; v.len()];
        self.apply(layout, v, &mut out);
        out
    }
}

/// `1/s_b`, with blocks whose statistic is zero (or tiny against the largest) given the
/// weight of the largest, so that weights stay finite.
fn inverse_guarded(s: &[f64]) -> Vec<f64> {
    let max = s.iter().cloned().fold(0.0, f64::max);
    if !(max > 0.0) || !max.is_finite() {
        return vec![1.0; s.len()];
    }
    s.iter()
        .map(|&v| if v > 1e-12 * max { 1.0 / v } else { 1.0 / max })
        .collect()
}
