//! Point location in a P2 mesh and interpolation of nodal fields from one mesh to
//! another (field transfer across a remesh).
//!
//! Point location is the kernel's ([`fem_kernel::locate`], re-exported here as
//! [`PointLocator`]): for a query point `x`, an element `e` and reference
//! coordinates `ξ` with `x_e(ξ) = x` by Newton's method on the isoparametric
//! (quadratic) map, nearest element when `x` is outside. [`NodalTransfer`] stores,
//! for every target point, that element and the six P2 basis values `Nₖ(ξ)` (and
//! the three P1 values `Lₖ(ξ)`), so any
//! number of fields — velocity history `uⁿ, uⁿ⁻¹`, node position history — can then
//! be moved with one weighted sum each.
//!
//! Exactness: P2 interpolation through the isoparametric map reproduces every field
//! that is linear in the physical coordinates (and every P2 field on straight
//! elements) exactly, up to the Newton tolerance (1e-14 relative).

use fem_kernel::element::{p1_values, p2_values};
use fem_kernel::mesh::TriMesh;
use serde::{Deserialize, Serialize};

/// The kernel's point location, re-exported (it lived here before it moved to
/// [`fem_kernel::locate`]); [`PointLocator`] is the mesh-borrowing form
/// ([`fem_kernel::locate::BoundPointLocator`]).
pub use fem_kernel::locate::{invert_p2_map, BoundPointLocator as PointLocator, Location};

/// Interpolation weights from a source mesh to a list of target points.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NodalTransfer {
    /// Source element of each target point.
    pub element: Vec<usize>,
    /// P2 basis values `Nₖ(ξ)` of each target point in its source element.
    pub p2_weights: Vec<[f64; 6]>,
    /// P1 (barycentric) values `Lₖ(ξ)` of each target point.
    pub p1_weights: Vec<[f64; 3]>,
    /// Source connectivity used (copied so the transfer is self-contained).
    source_elements: Vec<[usize; 6]>,
    /// Number of source nodes.
    pub n_source_nodes: usize,
    /// Number of target points that lay outside every source element (extrapolated).
    pub n_outside: usize,
    /// Largest barycentric distance outside the source element among those.
    pub max_outside: f64,
}

/// Why a transfer could not be built or applied.
#[derive(Clone, Debug, PartialEq)]
pub enum TransferError {
    /// The source mesh has no elements.
    EmptySource,
    /// A field has the wrong length.
    FieldLength { expected: usize, got: usize },
    /// A target point is not finite.
    NonFiniteTarget { index: usize },
    /// A target point is so far outside the source mesh that no element's map
    /// could be inverted there (Newton diverged in every candidate element).
    TargetFarOutside { index: usize, point: [f64; 2] },
}

impl std::fmt::Display for TransferError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TransferError::EmptySource => write!(f, "field transfer: the source mesh has no elements"),
            TransferError::FieldLength { expected, got } => write!(
                f,
                "field transfer: the source field has {got} values, expected one per source node ({expected})"
            ),
            TransferError::NonFiniteTarget { index } => {
                write!(f, "field transfer: target point {index} is not finite")
            }
            TransferError::TargetFarOutside { index, point } => write!(
                f,
                "field transfer: target point {index} at {point:?} is far outside the source mesh \
                 (no element to extrapolate from); the target mesh must overlap the source mesh"
            ),
        }
    }
}

impl std::error::Error for TransferError {}

impl NodalTransfer {
    /// Locate every point of `targets` in `source` (at node coordinates
    /// `source_coords`) and store the interpolation weights.
    pub fn new(
        source: &TriMesh,
        source_coords: &[[f64; 2]],
        targets: &[[f64; 2]],
    ) -> Result<Self, TransferError> {
        if source.elements.is_empty() {
            return Err(TransferError::EmptySource);
        }
        if source_coords.len() != source.nodes.len() {
            return Err(TransferError::FieldLength {
                expected: source.nodes.len(),
                got: source_coords.len(),
            });
        }
        let loc = PointLocator::new(source, source_coords);
        let mut t = NodalTransfer {
            element: Vec::with_capacity(targets.len()),
            p2_weights: Vec::with_capacity(targets.len()),
            p1_weights: Vec::with_capacity(targets.len()),
            source_elements: source.elements.clone(),
            n_source_nodes: source.nodes.len(),
            n_outside: 0,
            max_outside: 0.0,
        };
        for (i, &p) in targets.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(TransferError::NonFiniteTarget { index: i });
            }
            let l = loc
                .locate(p)
                .ok_or(TransferError::TargetFarOutside { index: i, point: p })?;
            if l.outside > 0.0 {
                t.n_outside += 1;
                t.max_outside = t.max_outside.max(l.outside);
            }
            t.element.push(l.element);
            t.p2_weights.push(p2_values(l.xi));
            t.p1_weights.push(p1_values(l.xi));
        }
        if t.n_outside > 0 {
            tracing::debug!(
                n_outside = t.n_outside,
                max_outside = t.max_outside,
                "field transfer: some target points lie outside the source mesh (extrapolated)"
            );
        }
        Ok(t)
    }

    /// Number of target points.
    pub fn len(&self) -> usize {
        self.element.len()
    }

    /// True when there are no target points.
    pub fn is_empty(&self) -> bool {
        self.element.is_empty()
    }

    fn check(&self, n: usize) -> Result<(), TransferError> {
        if n != self.n_source_nodes {
            return Err(TransferError::FieldLength {
                expected: self.n_source_nodes,
                got: n,
            });
        }
        Ok(())
    }

    /// Interpolate a P2 nodal field with `N` components per node (e.g. `[f64; 2]`
    /// velocity in m/s, node positions in m).
    pub fn apply<const N: usize>(
        &self,
        field: &[[f64; N]],
    ) -> Result<Vec<[f64; N]>, TransferError> {
        self.check(field.len())?;
        Ok(self
            .element
            .iter()
            .zip(&self.p2_weights)
            .map(|(&e, w)| {
                let c = &self.source_elements[e];
                let mut v = [0.0; N];
                for k in 0..6 {
                    for (a, va) in v.iter_mut().enumerate() {
                        *va += w[k] * field[c[k]][a];
                    }
                }
                v
            })
            .collect())
    }

    /// Interpolate a scalar P2 nodal field.
    pub fn apply_scalar(&self, field: &[f64]) -> Result<Vec<f64>, TransferError> {
        self.check(field.len())?;
        Ok(self
            .element
            .iter()
            .zip(&self.p2_weights)
            .map(|(&e, w)| {
                let c = &self.source_elements[e];
                (0..6).map(|k| w[k] * field[c[k]]).sum()
            })
            .collect())
    }

    /// Interpolate a P1 field given on the source vertices (`field.len()` = number of
    /// source vertices, e.g. a Taylor–Hood pressure in Pa), with the barycentric
    /// weights of the reference point.
    pub fn apply_p1(&self, field: &[f64]) -> Result<Vec<f64>, TransferError> {
        let max_vertex = self
            .source_elements
            .iter()
            .flat_map(|c| c[..3].iter())
            .max()
            .copied()
            .unwrap_or(0);
        if field.len() <= max_vertex {
            return Err(TransferError::FieldLength {
                expected: max_vertex + 1,
                got: field.len(),
            });
        }
        Ok(self
            .element
            .iter()
            .zip(&self.p1_weights)
            .map(|(&e, w)| {
                let c = &self.source_elements[e];
                (0..3).map(|k| w[k] * field[c[k]]).sum()
            })
            .collect())
    }
}

/// One-shot convenience: interpolate the P2 field `field` (on `source` at
/// `source_coords`) at the points `targets`.
pub fn transfer<const N: usize>(
    source: &TriMesh,
    source_coords: &[[f64; 2]],
    field: &[[f64; N]],
    targets: &[[f64; 2]],
) -> Result<Vec<[f64; N]>, TransferError> {
    NodalTransfer::new(source, source_coords, targets)?.apply(field)
}
