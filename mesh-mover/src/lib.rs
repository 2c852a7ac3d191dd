//! mesh-mover
