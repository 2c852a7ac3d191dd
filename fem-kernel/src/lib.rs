//! `fem-kernel`: the finite-element kernel every ekfsi solver shares.
//!
//! | module | what it holds |
//! |---|---|
//! | [`alloc`] | [`alloc::HugePageAllocator`]: the system allocator with large blocks in transparent huge pages, for binaries to opt in |
//! | [`bdf`] | variable-step BDF1/BDF2 coefficients and the start rule, shared by the fluid, mesh and solid time derivatives |
//! | [`mesh`] | [`mesh::TriMesh`]: P2 (6-node, isoparametric) triangles, vertex-first numbering, named boundary parts |
//! | [`meshgen`] | mesh generation: channel ± particle (spade constrained Delaunay, P2 on-curve boundary, interface map, mirror symmetry, remeshing), general loops, structured meshes |
//! | [`topology`] | edge table (unique edges with their elements), element neighbours, node → elements |
//! | [`gmsh`] | ASCII Gmsh .msh 4.1: one parser ([`gmsh::MshFile`]: nodes, element blocks, entities, physical names), P2 [`mesh::TriMesh`] from order-1 or order-2 triangles, one writer |
//! | [`quality`] | element quality: min angle, signed area, min det J of the curved P2 map and its guaranteed lower bound, repair of elements on curved boundaries, [`quality::MeshQuality`] |
//! | [`norms`] | L2 / H1-seminorm errors of P2 scalar and vector fields, P1 (mean-free) L2 error, observed rates |
//! | [`quadrature`] | triangle (Dunavant, to degree 8) and segment (Gauss–Legendre) rules |
//! | [`element`] | P1/P2 bases, isoparametric map, per-element tabulation |
//! | [`locate`] | [`locate::PointLocator`]: owned bucket grid over (Bézier-hull) element boxes + Newton inversion of the P2 map ([`locate::invert_p2_map`]), nearest-element fallback |
//! | [`linsolve`] | [`linsolve::SparseSolver`]: Cholesky, signed LDLᵀ (+ iterative refinement), LU over faer, symbolic reuse |
//! | [`scalar`] | P2 scalar diffusion/mass/load/Neumann assembly refilled in place, Dirichlet data on parts, [`scalar::ScalarProblem`] |
//! | [`sparse`] | sparsity pattern built once per topology, scatter maps, CSC matrix refilled in place, Dirichlet elimination |
//! | [`vtk`] | VTU (quadratic triangles, point/cell data) and PVD time-series output, atomic writes |
//!
//! Nothing here knows about fluids, solids or coupling.

pub mod alloc;
pub mod bdf;
pub mod element;
pub mod gmsh;
pub mod linsolve;
pub mod locate;
pub mod mesh;
pub mod meshgen;
pub mod norms;
pub mod quadrature;
pub mod quality;
pub mod scalar;
pub mod sparse;
pub mod topology;
pub mod vtk;
