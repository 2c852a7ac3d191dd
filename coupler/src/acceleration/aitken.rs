//! Aitken's dynamic relaxation (Irons–Tuck form, as in preCICE):
//! `ω_k = −ω_{k−1} (r_{k−1}·(r_k − r_{k−1})) / ‖r_k − r_{k−1}‖²` on the scaled residuals.

use serde::{Deserialize, Serialize};

use super::{
    decode_state, encode_state, Acceleration, AccelerationInfo, Preconditioner, PreconditionerKind,
};
use crate::error::CouplingError;
use crate::layout::BlockLayout;
use crate::linalg::dot;

/// Parameters of [`Aitken`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AitkenConfig {
    /// ω of the first iteration of the first window (preCICE default 0.5).
    pub initial_relaxation: f64,
    /// Bounds on |ω| (the sign is kept: a negative ω is what a fixed point with an
    /// eigenvalue > 1 needs). Defaults [1e-6, 10].
    pub min_abs_relaxation: f64,
    /// Upper bound on |ω|.
    pub max_abs_relaxation: f64,
    /// Block scaling of the residuals (matters for stacked parallel vectors).
    pub preconditioner: PreconditionerKind,
}

impl Default for AitkenConfig {
    fn default() -> Self {
        Self {
            initial_relaxation: 0.5,
            min_abs_relaxation: 1e-6,
            max_abs_relaxation: 10.0,
            preconditioner: PreconditionerKind::ResidualSum,
        }
    }
}

/// Aitken relaxation. At the first iteration of each later window it restarts from
/// `sign(ω) · min(|ω_last|, ω_initial)` (preCICE's rule).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Aitken {
    config: AitkenConfig,
    layout: Option<BlockLayout>,
    preconditioner: Preconditioner,
    omega: f64,
    previous_scaled_residual: Option<Vec<f64>>,
}

impl Aitken {
    /// Aitken with the given parameters.
    pub fn new(config: AitkenConfig) -> Self {
        let preconditioner = Preconditioner::new(config.preconditioner.clone());
        let omega = config.initial_relaxation;
        Self {
            config,
            layout: None,
            preconditioner,
            omega,
            previous_scaled_residual: None,
        }
    }

    /// Current relaxation factor.
    pub fn omega(&self) -> f64 {
        self.omega
    }
}

impl Acceleration for Aitken {
    fn name(&self) -> &'static str {
        "aitken"
    }
    fn initialize(&mut self, layout: &BlockLayout) {
        self.preconditioner.initialize(layout);
        self.layout = Some(layout.clone());
        self.omega = self.config.initial_relaxation;
        self.previous_scaled_residual = None;
    }
    fn accelerate(&mut self, x: &[f64], x_tilde: &[f64], x_next: &mut [f64]) -> AccelerationInfo {
        let layout = self
            .layout
            .as_ref()
            .expect("Aitken::initialize must be called first");
        let r: Vec<f64> = x_tilde.iter().zip(x).map(|(a, b)| a - b).collect();
        let first = self.previous_scaled_residual.is_none();
        self.preconditioner.observe(layout, x_tilde, &r, first);
        let rs = self.preconditioner.scaled(layout, &r);
        match &self.previous_scaled_residual {
            None => {
                let mag = self.omega.abs().min(self.config.initial_relaxation.abs());
                self.omega = self.omega.signum() * mag;
            }
            Some(prev) => {
                let dr: Vec<f64> = rs.iter().zip(prev).map(|(a, b)| a - b).collect();
                let den = dot(&dr, &dr);
                if den > 0.0 {
                    let w = -self.omega * dot(prev, &dr) / den;
                    if w.is_finite() {
                        let mag = w.abs().clamp(
                            self.config.min_abs_relaxation,
                            self.config.max_abs_relaxation,
                        );
                        self.omega = if w < 0.0 { -mag } else { mag };
                    }
                }
            }
        }
        for i in 0..x.len() {
            x_next[i] = x[i] + self.omega * r[i];
        }
        self.previous_scaled_residual = Some(rs);
        AccelerationInfo {
            relaxation: Some(self.omega),
            ..Default::default()
        }
    }
    fn converged_window(&mut self) {
        self.previous_scaled_residual = None;
        self.preconditioner.window_completed();
    }
    fn discard_window(&mut self) {
        self.previous_scaled_residual = None;
    }
    fn checkpoint(&self) -> Vec<u8> {
        encode_state(self)
    }
    fn restore_checkpoint(&mut self, bytes: &[u8]) -> Result<(), CouplingError> {
        *self = decode_state(bytes, "Aitken")?;
        Ok(())
    }
}
