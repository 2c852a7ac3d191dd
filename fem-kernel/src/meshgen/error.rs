//! Errors of the mesh generators.

use std::fmt;

/// Why a mesh could not be generated. Every message names the offending input
/// field and what to change.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// An input value is out of range (non-finite, non-positive size, particle
    /// outside the channel, ...). The string names the field and the fix.
    InvalidInput(String),
    /// Boundary loops cross each other or themselves.
    SelfIntersecting(String),
    /// The mirror-symmetric option was asked for a geometry that is not symmetric.
    NotSymmetric(String),
    /// spade's Delaunay refinement ran out of its vertex budget.
    RefinementIncomplete(String),
    /// The generated mesh has an inverted (or degenerate) element.
    InvertedElement(String),
    /// A Gmsh file could not be read.
    Gmsh(String),
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::InvalidInput(s) => write!(f, "invalid mesh input: {s}"),
            MeshError::SelfIntersecting(s) => write!(f, "self-intersecting boundary: {s}"),
            MeshError::NotSymmetric(s) => write!(f, "geometry is not mirror-symmetric: {s}"),
            MeshError::RefinementIncomplete(s) => write!(f, "mesh refinement incomplete: {s}"),
            MeshError::InvertedElement(s) => write!(f, "inverted element: {s}"),
            MeshError::Gmsh(s) => write!(f, "gmsh: {s}"),
        }
    }
}

impl std::error::Error for MeshError {}
