//! solid-solver
