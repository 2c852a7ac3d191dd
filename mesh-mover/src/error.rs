//! Errors of the mesh mover. Messages name the offending field and the fix.

/// Why a mesh-motion step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshMotionError {
    /// The mesh (or a part/node list derived from it) is unusable.
    BadMesh(String),
    /// A parameter is out of range.
    BadParameter(String),
    /// The interface vector has the wrong length.
    InterfaceLength { expected: usize, got: usize },
    /// A linear solve failed.
    Solve(String),
    /// A computed or given quantity is NaN or infinite.
    NonFinite(String),
    /// Regenerating the fluid mesh failed.
    Remesh(String),
    /// The mesh is inverted and cannot be repaired (remeshing disabled or failed).
    Inverted { n_inverted: usize, detail: String },
    /// Field transfer failed.
    Transfer(String),
    /// The particle boundary handed to the mover crosses itself: no fluid mesh fits it.
    InterfaceCrossesItself(String),
}

impl std::fmt::Display for MeshMotionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshMotionError::BadMesh(s) => write!(f, "mesh mover: {s}"),
            MeshMotionError::BadParameter(s) => write!(f, "mesh mover parameter: {s}"),
            MeshMotionError::InterfaceLength { expected, got } => write!(
                f,
                "mesh mover: interface positions have {got} entries, expected one per interface node ({expected}) in interface order"
            ),
            MeshMotionError::Solve(s) => write!(f, "mesh mover: {s}"),
            MeshMotionError::NonFinite(s) => write!(f, "mesh mover: non-finite value in {s}"),
            MeshMotionError::Remesh(s) => write!(f, "mesh mover: remeshing failed: {s}"),
            MeshMotionError::Inverted { n_inverted, detail } => write!(
                f,
                "mesh mover: {n_inverted} fluid elements are inverted ({detail}); enable remeshing (quality.remesh = true) or reduce the time step"
            ),
            MeshMotionError::Transfer(s) => write!(f, "mesh mover: field transfer: {s}"),
            MeshMotionError::InterfaceCrossesItself(s) => write!(
                f,
                "mesh mover: the particle boundary crosses itself ({s}); the solid state is not \
                 physical: reduce the time step, or use an implicit coupling scheme"
            ),
        }
    }
}

impl std::error::Error for MeshMotionError {}

impl From<crate::transfer::TransferError> for MeshMotionError {
    fn from(e: crate::transfer::TransferError) -> Self {
        MeshMotionError::Transfer(e.to_string())
    }
}
