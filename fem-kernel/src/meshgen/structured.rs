//! Structured P2 triangle meshes of mapped quadrilaterals.
