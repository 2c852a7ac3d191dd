//! Data blocks of the coupled fixed-point vector and their convergence criteria.
//!
//! The coupler iterates on one flat vector `x` made of named blocks (serial-implicit:
//! `[displacement]`; parallel-implicit: `[displacement | force]`). Each block is itself a flat
//! interface vector in the contract order `[x0, y0, x1, y1, ...]` (one entry pair per interface
//! node, nodes counter-clockwise along the particle boundary).

use serde::{Deserialize, Serialize};

use crate::linalg::norm;

/// What a block of the fixed-point vector holds (its SI unit follows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BlockKind {
    /// Interface displacement from the reference configuration, m.
    Displacement,
    /// Interface nodal force exerted by the fluid on the particle, N/m (per unit depth).
    Force,
    /// Anything else (synthetic problems): dimensionless.
    Generic,
}

impl BlockKind {
    /// Short lower-case name used in diagnostics and CSV headers.
    pub fn name(self) -> &'static str {
        match self {
            BlockKind::Displacement => "displacement",
            BlockKind::Force => "force",
            BlockKind::Generic => "x",
        }
    }
}

/// One block: kind, length, and whether it is a 2D vector field `[x0, y0, x1, y1, ...]`
/// (then rigid modes are defined on it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataBlock {
    /// What the block holds.
    pub kind: BlockKind,
    /// Number of f64 entries.
    pub len: usize,
    /// True for interleaved 2D nodal vectors.
    pub vector_2d: bool,
}

/// The blocks of the fixed-point vector, in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlockLayout {
    blocks: Vec<DataBlock>,
    offsets: Vec<usize>,
}

impl BlockLayout {
    /// Layout from blocks in order.
    pub fn new(blocks: Vec<DataBlock>) -> Self {
        let mut offsets = Vec::with_capacity(blocks.len() + 1);
        let mut o = 0;
        offsets.push(0);
        for b in &blocks {
            o += b.len;
            offsets.push(o);
        }
        Self { blocks, offsets }
    }

    /// A single generic block of length `n` (synthetic problems).
    pub fn single(n: usize) -> Self {
        Self::new(vec![DataBlock {
            kind: BlockKind::Generic,
            len: n,
            vector_2d: false,
        }])
    }

    /// Total length.
    pub fn len(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    /// True when the layout has no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of blocks.
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// The blocks.
    pub fn blocks(&self) -> &[DataBlock] {
        &self.blocks
    }

    /// Index range of block `b`.
    pub fn range(&self, b: usize) -> std::ops::Range<usize> {
        self.offsets[b]..self.offsets[b + 1]
    }

    /// Euclidean norm of each block of `x`.
    pub fn block_norms(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n_blocks())
            .map(|b| norm(&x[self.range(b)]))
            .collect()
    }
}

/// Convergence criterion of one block (preCICE's relative/absolute convergence measures).
///
/// The block converges when `‖r_b‖ ≤ absolute` **or** `‖r_b‖ ≤ relative · ‖reference_b‖`
/// where `r = H(x) − x` is the unscaled residual and the reference is chosen by
/// [`RelativeTo`]. All blocks must converge. Units of `absolute` are those of the block.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceCriterion {
    /// Relative limit (dimensionless); 0 disables it.
    pub relative: f64,
    /// Absolute limit in the block's unit; 0 disables it.
    pub absolute: f64,
    /// What the relative limit is measured against.
    pub relative_to: RelativeTo,
}

/// Reference of a relative convergence limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RelativeTo {
    /// `‖H(x)_b‖`, as preCICE does. For a displacement measured from the reference
    /// configuration this gets looser as the particle travels.
    Value,
    /// `‖H(x)_b − x_b,previous window‖`: the change over the window. Stays meaningful for
    /// accumulated quantities such as displacement (our default for displacement blocks).
    WindowIncrement,
    /// The largest `‖H(x)_b‖` seen so far in the run: for quantities that may pass through
    /// zero (a free particle at terminal velocity feels near-zero net nodal forces).
    RunningMax,
}

impl ConvergenceCriterion {
    /// Relative limit only, against the value.
    pub fn relative(limit: f64) -> Self {
        Self {
            relative: limit,
            absolute: 0.0,
            relative_to: RelativeTo::Value,
        }
    }

    /// Relative limit against the largest value seen in the run.
    pub fn relative_running_max(limit: f64) -> Self {
        Self {
            relative: limit,
            absolute: 0.0,
            relative_to: RelativeTo::RunningMax,
        }
    }

    /// Relative limit against the window increment.
    pub fn relative_increment(limit: f64) -> Self {
        Self {
            relative: limit,
            absolute: 0.0,
            relative_to: RelativeTo::WindowIncrement,
        }
    }

    /// Adds an absolute limit (unit of the block).
    pub fn with_absolute(mut self, absolute: f64) -> Self {
        self.absolute = absolute;
        self
    }

    /// Whether `residual_norm` passes given the norm of the reference.
    pub fn is_met(&self, residual_norm: f64, reference_norm: f64) -> bool {
        residual_norm.is_finite()
            && (residual_norm <= self.absolute
                || (reference_norm.is_finite() && residual_norm <= self.relative * reference_norm))
    }
}
