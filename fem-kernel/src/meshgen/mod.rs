//! Mesh generation.
//!
//! * [`structured`]: mapped structured meshes of quadrilateral patches (benchmarks
//!   such as Cook's membrane and the Turek–Hron beam).
pub mod structured;
