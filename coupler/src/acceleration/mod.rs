//! Accelerations of the coupling fixed point `x = H(x)`, separate from the coupling schemes
//! (as in preCICE): constant under-relaxation, Aitken, IQN-ILS, IQN-IMVJ, and a rigid-mode
//! coarse-space correction for free-floating bodies.
//!
//! Protocol (preCICE vocabulary): [`Acceleration::initialize`] once with the data layout;
//! per window [`Acceleration::begin_window`], then per iteration
//! [`Acceleration::accelerate`]`(x, H(x)) → x_next`; at the end either
//! [`Acceleration::converged_window`] (window accepted: keep what is reusable) or
//! [`Acceleration::discard_window`] (window failed and will be retried).

mod aitken;
mod constant;
mod iqn;
mod kind;
mod preconditioner;
mod rigid;

pub use aitken::{Aitken, AitkenConfig};
pub use constant::ConstantRelaxation;
pub use iqn::{IqnIls, IqnIlsConfig, IqnImvj, IqnImvjConfig};
pub use kind::{AccelerationChoice, AccelerationKind};
pub use preconditioner::{Preconditioner, PreconditionerKind};
pub use rigid::{rigid_modes, RigidModeCorrection, RigidModeCorrectionConfig};

use serde::{Deserialize, Serialize};

use crate::error::CouplingError;
use crate::layout::BlockLayout;

/// What one acceleration step did (for diagnostics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AccelerationInfo {
    /// Quasi-Newton columns used in the least-squares problem (0 for relaxation schemes).
    pub columns_used: usize,
    /// Columns dropped by the QR filter or the column cap during this step.
    pub columns_filtered: usize,
    /// Relaxation factor used, when the step was a relaxation.
    pub relaxation: Option<f64>,
}

/// What the scheme knows at the start of a window.
#[derive(Clone, Copy, Debug)]
pub struct WindowContext<'a> {
    /// Window index (0-based).
    pub window: u64,
    /// Window start time, s.
    pub time: f64,
    /// Window length, s.
    pub dt: f64,
    /// Interface node coordinates at the window start, m, flat `[x0, y0, ...]` (if known).
    pub interface_coords: Option<&'a [f64]>,
}

/// An acceleration of the coupling fixed point.
pub trait Acceleration: Send {
    /// Short name for diagnostics ("constant", "aitken", "iqn-ils", ...).
    fn name(&self) -> &'static str;
    /// Sets the data layout; called once before the first window.
    fn initialize(&mut self, layout: &BlockLayout);
    /// Called at the start of each window before its first iteration.
    fn begin_window(&mut self, _context: &WindowContext) {}
    /// Given the current iterate `x` and `x_tilde = H(x)`, writes the next iterate.
    fn accelerate(&mut self, x: &[f64], x_tilde: &[f64], x_next: &mut [f64]) -> AccelerationInfo;
    /// The window converged and is accepted: keep what may be reused in later windows.
    fn converged_window(&mut self);
    /// The window failed and will be retried: forget this window's iterations.
    fn discard_window(&mut self);
    /// Forgets what earlier windows taught (their secant pairs or Jacobian updates), because
    /// the next window has another dt and so another fixed-point map; returns how many columns
    /// (pairs) were dropped. Default: nothing is carried across windows.
    fn forget_earlier_windows(&mut self) -> usize {
        0
    }
    /// Serialised state (including the quasi-Newton history) for a checkpoint.
    fn checkpoint(&self) -> Vec<u8>;
    /// Restores a state written by [`Acceleration::checkpoint`] of the same acceleration type.
    fn restore_checkpoint(&mut self, bytes: &[u8]) -> Result<(), CouplingError>;
}

pub(crate) fn encode_state<T: Serialize>(state: &T) -> Vec<u8> {
    bincode::serde::encode_to_vec(state, bincode::config::standard())
        .expect("in-memory serialisation of acceleration state cannot fail")
}

pub(crate) fn decode_state<T: for<'de> Deserialize<'de>>(
    bytes: &[u8],
    what: &str,
) -> Result<T, CouplingError> {
    bincode::serde::decode_from_slice(bytes, bincode::config::standard())
        .map(|(v, _)| v)
        .map_err(|e| {
            CouplingError::Checkpoint(format!(
                "cannot decode {what} state: {e}; was the checkpoint written by the same acceleration type?"
            ))
        })
}

/// Outcome of [`iterate_fixed_point`].
#[derive(Clone, Debug)]
pub struct FixedPointOutcome {
    /// Last iterate.
    pub x: Vec<f64>,
    /// Iterations (evaluations of H) until convergence or the cap.
    pub iterations: usize,
    /// Whether the criterion was met.
    pub converged: bool,
    /// ‖H(x) − x‖ per iteration.
    pub residual_history: Vec<f64>,
    /// Largest QN column count used.
    pub max_columns_used: usize,
}

/// Runs one window of `x = H(x)` with an acceleration: at most `max_iterations` evaluations of
/// `h`, converged when `‖H(x) − x‖ ≤ tolerance · max(‖H(x)‖, floor)`; used by the tests,
/// the synthetic studies and the benchmark. Stops early (not converged) when the residual
/// becomes non-finite or exceeds `1e12 ×` the first one (divergence).
pub fn iterate_fixed_point(
    h: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    x0: &[f64],
    acceleration: &mut dyn Acceleration,
    tolerance: f64,
    max_iterations: usize,
) -> FixedPointOutcome {
    let mut x = x0.to_vec();
    let mut x_next = vec![0.0; x.len()];
    let mut history = Vec::new();
    let mut max_cols = 0;
    for it in 1..=max_iterations {
        let xt = h(&x);
        let r: Vec<f64> = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
        let rn = crate::linalg::norm(&r);
        history.push(rn);
        if !rn.is_finite() || rn > 1e12 * history[0].max(f64::MIN_POSITIVE) {
            return FixedPointOutcome {
                x,
                iterations: it,
                converged: false,
                residual_history: history,
                max_columns_used: max_cols,
            };
        }
        let scale = crate::linalg::norm(&xt).max(1e-300);
        if rn <= tolerance * scale {
            acceleration.converged_window();
            return FixedPointOutcome {
                x: xt,
                iterations: it,
                converged: true,
                residual_history: history,
                max_columns_used: max_cols,
            };
        }
        let info = acceleration.accelerate(&x, &xt, &mut x_next);
        max_cols = max_cols.max(info.columns_used);
        std::mem::swap(&mut x, &mut x_next);
    }
    acceleration.discard_window();
    FixedPointOutcome {
        x,
        iterations: max_iterations,
        converged: false,
        residual_history: history,
        max_columns_used: max_cols,
    }
}
