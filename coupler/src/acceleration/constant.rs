//! Constant under-relaxation `x_next = x + ω (H(x) − x)`.

use serde::{Deserialize, Serialize};

use super::{decode_state, encode_state, Acceleration, AccelerationInfo};
use crate::error::CouplingError;
use crate::layout::BlockLayout;

/// Constant relaxation with factor `omega` (dimensionless; preCICE's `<relaxation value>`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ConstantRelaxation {
    /// Relaxation factor ω.
    pub omega: f64,
}

impl ConstantRelaxation {
    /// Relaxation with factor `omega`.
    pub fn new(omega: f64) -> Self {
        Self { omega }
    }
}

impl Acceleration for ConstantRelaxation {
    fn name(&self) -> &'static str {
        "constant"
    }
    fn initialize(&mut self, _layout: &BlockLayout) {}
    fn accelerate(&mut self, x: &[f64], x_tilde: &[f64], x_next: &mut [f64]) -> AccelerationInfo {
        for i in 0..x.len() {
            x_next[i] = x[i] + self.omega * (x_tilde[i] - x[i]);
        }
        AccelerationInfo {
            relaxation: Some(self.omega),
            ..Default::default()
        }
    }
    fn converged_window(&mut self) {}
    fn discard_window(&mut self) {}
    fn checkpoint(&self) -> Vec<u8> {
        encode_state(self)
    }
    fn restore_checkpoint(&mut self, bytes: &[u8]) -> Result<(), CouplingError> {
        *self = decode_state(bytes, "constant relaxation")?;
        Ok(())
    }
}
