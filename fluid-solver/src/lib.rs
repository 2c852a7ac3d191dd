//! fluid-solver
