//! [`FluidSolver`]: potential, ALE Stokes / Navier–Stokes and interface forces on one
//! fluid mesh topology. SI in and out; nondimensional inside (length a, velocity U0,
//! stress μU0/a, time a/U0).
//!
//! One time window, as the coupler drives it:
//!
//! ```text
//! set_mesh_motion(coords, mesh_velocity)   // from the mesh mover (skip if unchanged)
//! solve_potential()                         // no-op unless an effect needs φ
//! solve_flow(dt, interface_velocity)        // → InterfaceForces (hydrodynamic, electric)
//! … coupling iterations repeat the three calls …
//! accept_step()                             // push the BDF history
//! ```
//!
//! The Stokes matrix is refactorised only when the geometry or Δt changed, so a
//! coupling iteration on a fixed (lagged) mesh is one back-substitution.

use std::sync::Arc;
use std::time::Instant;

use fem_kernel::element::EdgeSample;
use fem_kernel::element::P2Element;
use fem_kernel::linsolve::{LinearSolver, SparseSolver};
use fem_kernel::mesh::{PartId, TriMesh};
use fem_kernel::quadrature::LineQuadrature;
use fem_kernel::sparse::CscMatrix;
use tracing::{debug, info};

use crate::error::{lin, FluidError};
use crate::forces::{maxwell_nodal_forces, InterfaceForces};
use crate::params::{
    ElectricBoundaryConditions, FlowBoundaryConditions, FluidBoundaryKind, FluidEffects,
    FluidParams, FluidSolverOptions, InflowProfile, TimeScheme,
};
use crate::potential::{recovered_gradient, tangential_gradient_on_part, PotentialSolver};
use crate::stokes::{element_system, ElementData, TaylorHoodDofs};
use fem_kernel::locate::{Location, PointLocator};

mod state;
pub use state::FluidState;

/// A body force density f(x) (x in m, f in N/m³), e.g. for manufactured solutions.
pub type BodyForce = Arc<dyn Fn([f64; 2]) -> [f64; 2] + Send + Sync>;

/// Accumulated wall-clock time per stage (s) and counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidTimings {
    /// Flow matrix + rhs assembly.
    pub assembly: f64,
    /// Right-hand-side-only assembly.
    pub rhs_assembly: f64,
    /// Flow factorisations (symbolic + numeric).
    pub factorization: f64,
    /// Flow back-substitutions (incl. refinement).
    pub solve: f64,
    /// Potential (assembly + factorisation + solve).
    pub potential: f64,
    /// Number of flow factorisations.
    pub n_factorizations: usize,
    /// Number of flow solves.
    pub n_solves: usize,
    /// Navier–Stokes: nonlinear iterations over all solves.
    pub n_nonlinear_iterations: usize,
    /// Navier–Stokes: iterations whose correction used a factor held from an earlier
    /// iteration or solve (no factorisation in that iteration).
    pub n_held_factor_iterations: usize,
    /// Stokes solves on a geometry other than the factorised one, preconditioned by the
    /// factor held from an earlier geometry of the window (see `FluidSolverOptions::
    /// held_factor_iterations`), and their GMRES iterations (triangular-solve pairs).
    pub n_held_factor_solves: usize,
    pub held_factor_gmres_iterations: usize,
    /// Held-factor solves that did not converge within the limit (then refactorised).
    pub n_held_factor_fallbacks: usize,
}

/// Which system an assembly writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    /// `a_full` and `rhs_full`.
    Flow,
    /// `a_jac` (the right-hand side is discarded).
    Jacobian,
}

/// The factor that corrects a Navier–Stokes iterate (see `solve_navier_stokes`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NsPreconditioner {
    /// The symmetric Stokes (+ mass) LDLᵀ of the window's geometry.
    Stokes,
    /// The LU of a Picard/Newton matrix, held while it contracts well.
    Jacobian,
}

/// Fluid-plus-electric solver on one topology (see module docs).
pub struct FluidSolver {
    mesh: TriMesh,
    coords: Vec<[f64; 2]>,
    mesh_velocity: Vec<[f64; 2]>,
    interface_nodes: Vec<usize>,
    interface_slot: Vec<usize>,
    interface_part: Option<PartId>,
    params: FluidParams,
    effects: FluidEffects,
    flow_bc: FlowBoundaryConditions,
    electric_bc: Option<ElectricBoundaryConditions>,
    options: FluidSolverOptions,
    dofs: TaylorHoodDofs,
    part_kind: Vec<FluidBoundaryKind>,
    fixed: Vec<bool>,
    pinned_pressure: Option<usize>,
    /// Per element, the 225 CSC positions of its local matrix.
    scatter: Vec<u32>,
    a_full: CscMatrix,
    a_bc: CscMatrix,
    rhs_full: Vec<f64>,
    /// What `rhs_full` was assembled for: (rhs version, Δt bits, explicit ALE).
    rhs_key: Option<(u64, Option<u64>, bool)>,
    /// Bumped whenever an input of the volume right-hand side changes (geometry, mesh
    /// velocity, BDF history, body force).
    rhs_version: u64,
    /// The rows of `a_full` at the interface velocity dofs (row `2·slot + c`), as
    /// `(column, position in values)` in column order, for the nodal forces.
    iface_row_ptr: Vec<usize>,
    iface_entries: Vec<(u32, u32)>,
    /// Nodes of each boundary part (sorted), computed once.
    part_node_lists: Vec<Vec<usize>>,
    /// Scratch of length n_dofs.
    work: Vec<f64>,
    /// Maxwell nodal forces of the last potential solve (`potential_serial`).
    maxwell_cache: Option<(u64, Vec<[f64; 2]>)>,
    /// Number of potential solves done.
    potential_serial: u64,
    stokes_solver: SparseSolver,
    /// Key (geometry version, mass coefficient) of the Stokes LDLᵀ factor.
    stokes_factor_key: Option<(u64, u64)>,
    /// The Stokes factor was computed in the current window (after the last
    /// `accept_step`), so a later geometry of the window may solve with it as
    /// preconditioner instead of refactorising (`FluidSolverOptions::held_factor_iterations`).
    factor_of_this_window: bool,
    /// The initial iterate of a held-factor solve: the last solution with the new
    /// Dirichlet values.
    held_x0: Vec<f64>,
    /// Nondimensional node coordinates of the held factor's geometry.
    factor_coords: Vec<[f64; 2]>,
    ns_solver: Option<SparseSolver>,
    /// Navier–Stokes Jacobian (unconstrained, constrained) storage.
    a_jac: Option<CscMatrix>,
    a_jac_bc: Option<CscMatrix>,
    ns_scratch: Vec<f64>,
    ns_precond: NsPreconditioner,
    /// Key of the held LU, and whether it must be refactorised at the next iteration.
    ns_lu_key: Option<(u64, u64)>,
    /// Re (c·∇)u at the solution (velocity rows; empty without convection): the part of
    /// the momentum residual outside `a_full` for the nodal forces.
    nonlinear_term: Vec<f64>,
    matrix_key: Option<(u64, u64)>,
    geometry_version: u64,
    potential: Option<PotentialSolver>,
    potential_version: Option<u64>,
    /// ∇_t φ (V/m) at wall and interface nodes, indexed by node.
    tangential_field: Vec<Option<[f64; 2]>>,
    solution: Vec<f64>,
    u_n: Vec<[f64; 2]>,
    u_nm1: Option<Vec<[f64; 2]>>,
    /// Accepted steps since the velocity history started (set_initial_velocity), carried
    /// over a remesh with transferred history; picks the BDF order with
    /// `FluidSolverOptions::bdf_start_steps`.
    steps_taken: usize,
    /// Extrapolated velocity for the explicit ALE term.
    u_star: Vec<[f64; 2]>,
    dt_prev: Option<f64>,
    last_dt: Option<f64>,
    body_force: Option<BodyForce>,
    timings: FluidTimings,
    locator: Option<(u64, PointLocator)>,
}

impl std::fmt::Debug for FluidSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FluidSolver")
            .field("n_nodes", &self.dofs.n_nodes)
            .field("n_dofs", &self.dofs.n_dofs())
            .field("effects", &self.effects)
            .field("timings", &self.timings)
            .finish()
    }
}

/// `dst` = `src` with the `fixed` dofs eliminated (rows and columns zeroed, diagonal
/// kept); a pinned pressure gets the diagonal −1 so the signed LDLᵀ sees the expected
/// inertia.
fn constrain(src: &CscMatrix, dst: &mut CscMatrix, fixed: &[bool], pinned: Option<usize>) {
    dst.values.copy_from_slice(&src.values);
    let zero = vec![0.0; fixed.len()];
    let mut dummy = vec![0.0; fixed.len()];
    dst.apply_dirichlet(fixed, &zero, &mut dummy);
    if let Some(p) = pinned {
        let pos = dst.pattern().find(p, p).expect("diagonal");
        dst.values[pos] = -1.0;
    }
}

fn check_finite(field: &'static str, v: &[[f64; 2]]) -> Result<(), FluidError> {
    if v.iter().all(|x| x[0].is_finite() && x[1].is_finite()) {
        Ok(())
    } else {
        Err(FluidError::NonFinite { field })
    }
}

impl FluidSolver {
    /// Set up on `mesh` (SI coordinates, parts named in `flow_bc`).
    ///
    /// * `interface_nodes`: fluid node indices of the particle boundary in the
    ///   coupler's interface order; must be exactly the nodes of the part(s) with
    ///   [`FluidBoundaryKind::Interface`] (empty if there is none).
    /// * `electric_bc`: required when an effect needs φ, ignored otherwise.
    pub fn new(
        mesh: TriMesh,
        interface_nodes: Vec<usize>,
        params: FluidParams,
        effects: FluidEffects,
        flow_bc: FlowBoundaryConditions,
        electric_bc: Option<ElectricBoundaryConditions>,
        options: FluidSolverOptions,
    ) -> Result<Self, FluidError> {
        params.validate()?;
        effects.validate()?;
        mesh.validate().map_err(FluidError::InvalidMesh)?;
        check_finite("mesh.nodes", &mesh.nodes)?;
        if effects.needs_potential() && electric_bc.is_none() {
            return Err(FluidError::InvalidParameter {
                field: "electric_bc",
                message: "an electric effect is on but no potential boundary conditions were given"
                    .into(),
            });
        }
        let dofs = TaylorHoodDofs::new(&mesh);
        let adjacency = crate::stokes::node_adjacency(&mesh);
        let pattern = Arc::new(crate::stokes::taylor_hood_pattern(&mesh, &dofs, &adjacency));
        let n_nodes = mesh.n_nodes();
        let par = options.parallelism;
        // zeroed lazily (by the allocator): the pages are touched by the first assembly
        let zeros = || CscMatrix::zeros(pattern.clone());
        let mut s = FluidSolver {
            coords: Vec::new(),
            mesh_velocity: vec![[0.0; 2]; n_nodes],
            interface_slot: Vec::new(),
            interface_part: None,
            interface_nodes,
            part_kind: Vec::new(),
            fixed: vec![false; dofs.n_dofs()],
            pinned_pressure: None,
            // after the Stokes solver's analysis has started (below)
            scatter: Vec::new(),
            a_full: zeros(),
            a_bc: zeros(),
            rhs_full: vec![0.0; dofs.n_dofs()],
            rhs_key: None,
            rhs_version: 0,
            iface_row_ptr: Vec::new(),
            iface_entries: Vec::new(),
            part_node_lists: Vec::new(),
            work: vec![0.0; dofs.n_dofs()],
            maxwell_cache: None,
            potential_serial: 0,
            // replaced once the constrained dofs are known (setup_boundaries)
            stokes_solver: SparseSolver::lu(par),
            stokes_factor_key: None,
            factor_of_this_window: false,
            held_x0: Vec::new(),
            factor_coords: Vec::new(),
            ns_solver: effects.convection.then(|| SparseSolver::lu(par)),
            a_jac: effects.convection.then(zeros),
            a_jac_bc: effects.convection.then(zeros),
            ns_scratch: Vec::new(),
            ns_precond: if options.reuse_nonlinear_factor {
                NsPreconditioner::Stokes
            } else {
                NsPreconditioner::Jacobian
            },
            ns_lu_key: None,
            nonlinear_term: Vec::new(),
            matrix_key: None,
            geometry_version: 0,
            potential: None,
            potential_version: None,
            tangential_field: vec![None; n_nodes],
            solution: vec![0.0; dofs.n_dofs()],
            u_n: vec![[0.0; 2]; n_nodes],
            u_nm1: None,
            steps_taken: 0,
            u_star: Vec::new(),
            dt_prev: None,
            last_dt: None,
            body_force: None,
            timings: FluidTimings::default(),
            locator: None,
            dofs,
            mesh,
            params,
            effects,
            flow_bc,
            electric_bc,
            options,
        };
        s.coords = s.nondim_coords(&s.mesh.nodes);
        s.setup_boundaries()?;
        s.stokes_solver = crate::stokes::taylor_hood_solver(
            &s.mesh,
            &s.dofs,
            &s.fixed,
            s.options.pair_constrained_pressures,
            par,
        );
        if s.options.analyse_in_background {
            s.stokes_solver.analyse_in_background(pattern.clone());
        }
        s.scatter = crate::stokes::element_positions(&s.mesh, &s.dofs, &pattern);
        s.part_node_lists = (0..s.mesh.parts.len())
            .map(|id| s.mesh.part_nodes(id))
            .collect();
        s.setup_interface_rows();
        if s.effects.needs_potential() {
            let bc = s.electric_bc.clone().expect("checked above");
            s.potential = Some(PotentialSolver::new(&s.mesh, &bc, par)?);
        }
        info!(
            n_nodes,
            n_dofs = s.dofs.n_dofs(),
            nnz = s.a_full.values.len(),
            re = s.params.reynolds(),
            "fluid solver set up"
        );
        Ok(s)
    }

    /// Row index of `a_full` at the interface velocity dofs (see `iface_row_ptr`): one
    /// pass over the pattern, once per topology.
    fn setup_interface_rows(&mut self) {
        let p = self.a_full.pattern().clone();
        let (cp, ri) = (p.col_ptr(), p.row_idx());
        let n_rows = 2 * self.interface_nodes.len();
        // row of the force vector for a dof, or MAX
        let mut row_of = vec![u32::MAX; p.n()];
        for (slot, &k) in self.interface_nodes.iter().enumerate() {
            for c in 0..2 {
                row_of[self.dofs.velocity(k, c)] = (2 * slot + c) as u32;
            }
        }
        let mut count = vec![0usize; n_rows + 1];
        for &i in ri {
            if row_of[i] != u32::MAX {
                count[row_of[i] as usize + 1] += 1;
            }
        }
        for r in 0..n_rows {
            count[r + 1] += count[r];
        }
        let mut fill = count.clone();
        let mut entries = vec![(0u32, 0u32); count[n_rows]];
        for j in 0..p.n() {
            for k in cp[j]..cp[j + 1] {
                let r = row_of[ri[k]];
                if r != u32::MAX {
                    entries[fill[r as usize]] = (j as u32, k as u32);
                    fill[r as usize] += 1;
                }
            }
        }
        self.iface_row_ptr = count;
        self.iface_entries = entries;
    }

    fn nondim_coords(&self, x: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let a = self.params.length_scale;
        x.iter().map(|p| [p[0] / a, p[1] / a]).collect()
    }

    fn setup_boundaries(&mut self) -> Result<(), FluidError> {
        let mesh = &self.mesh;
        // every part has a condition, every condition names a part
        let mut kinds: Vec<Option<FluidBoundaryKind>> = vec![None; mesh.parts.len()];
        for (name, kind) in &self.flow_bc.parts {
            let id = mesh.require_part(name).map_err(FluidError::InvalidMesh)?;
            match kind {
                FluidBoundaryKind::MovingWall { velocity } => {
                    if !self.effects.shear_flow {
                        return Err(FluidError::InvalidParameter {
                            field: "shear_flow",
                            message: format!(
                                "part '{name}' is a moving wall: switch the `shear_flow` effect on"
                            ),
                        });
                    }
                    if !(velocity[0].is_finite() && velocity[1].is_finite()) {
                        return Err(FluidError::NonFinite {
                            field: "MovingWall.velocity",
                        });
                    }
                }
                FluidBoundaryKind::Inflow(_) if !self.effects.pressure_flow => {
                    return Err(FluidError::InvalidParameter {
                        field: "pressure_flow",
                        message: format!("part '{name}' has an inflow profile: switch the `pressure_flow` effect on"),
                    });
                }
                FluidBoundaryKind::NormalFlow { pressure }
                | FluidBoundaryKind::TractionFree { pressure } => {
                    if !pressure.is_finite() {
                        return Err(FluidError::NonFinite {
                            field: "opening pressure",
                        });
                    }
                    if *pressure != 0.0 && !self.effects.pressure_flow {
                        return Err(FluidError::InvalidParameter {
                            field: "pressure_flow",
                            message: format!("part '{name}' has an imposed pressure: switch the `pressure_flow` effect on"),
                        });
                    }
                }
                _ => {}
            }
            kinds[id] = Some(kind.clone());
        }
        let mut part_kind = Vec::with_capacity(kinds.len());
        for (id, k) in kinds.into_iter().enumerate() {
            match k {
                Some(k) => part_kind.push(k),
                None => {
                    if mesh.part_edges(id).next().is_none() {
                        part_kind.push(FluidBoundaryKind::Wall);
                    } else {
                        return Err(FluidError::InvalidMesh(format!(
                            "boundary part '{}' has no flow boundary condition; add it to FlowBoundaryConditions",
                            mesh.parts[id]
                        )));
                    }
                }
            }
        }
        // interface
        let iface_parts: Vec<PartId> = part_kind
            .iter()
            .enumerate()
            .filter(|(_, k)| matches!(k, FluidBoundaryKind::Interface))
            .map(|(i, _)| i)
            .collect();
        if iface_parts.len() > 1 {
            return Err(FluidError::InvalidMesh(
                "more than one part is marked Interface; merge them into one part".into(),
            ));
        }
        self.interface_part = iface_parts.first().copied();
        let mut expect: Vec<usize> = self
            .interface_part
            .map(|p| mesh.part_nodes(p))
            .unwrap_or_default();
        expect.sort_unstable();
        let mut given = self.interface_nodes.clone();
        given.sort_unstable();
        let n_given = given.len();
        given.dedup();
        if given != expect || n_given != given.len() {
            return Err(FluidError::InvalidMesh(format!(
                "interface_nodes ({} given) must list every node of the Interface part exactly once ({} nodes)",
                n_given,
                expect.len()
            )));
        }
        self.interface_slot = vec![usize::MAX; mesh.n_nodes()];
        for (k, &n) in self.interface_nodes.iter().enumerate() {
            self.interface_slot[n] = k;
        }
        // constrained dofs, by priority: openings (tangential) < inflow < walls < interface
        let d = self.dofs;
        let mut fixed = vec![false; d.n_dofs()];
        let mut has_natural = false;
        for (id, kind) in part_kind.iter().enumerate() {
            if let FluidBoundaryKind::NormalFlow { .. } = kind {
                has_natural = true;
                for e in mesh.part_edges(id) {
                    let c = self.axis_of_normal(e.nodes)?;
                    for &k in &e.nodes {
                        fixed[d.velocity(k, 1 - c)] = true;
                    }
                }
            }
            if let FluidBoundaryKind::TractionFree { .. } = kind {
                has_natural = true;
            }
        }
        for (id, kind) in part_kind.iter().enumerate() {
            if matches!(
                kind,
                FluidBoundaryKind::Inflow(_)
                    | FluidBoundaryKind::Wall
                    | FluidBoundaryKind::MovingWall { .. }
                    | FluidBoundaryKind::Interface
            ) {
                for k in mesh.part_nodes(id) {
                    fixed[d.velocity(k, 0)] = true;
                    fixed[d.velocity(k, 1)] = true;
                }
            }
        }
        self.pinned_pressure = if has_natural {
            None
        } else {
            fixed[d.pressure(0)] = true;
            Some(d.pressure(0))
        };
        self.fixed = fixed;
        self.part_kind = part_kind;
        Ok(())
    }

    /// 0 if the outward normal of this (opening) edge is ±x, 1 if ±y.
    fn axis_of_normal(&self, nodes: [usize; 3]) -> Result<usize, FluidError> {
        let x: [[f64; 2]; 3] = std::array::from_fn(|i| self.coords[nodes[i]]);
        let samp = EdgeSample::new(x, &LineQuadrature::gauss(2));
        let mut axis = None;
        for n in &samp.normal {
            let c = if n[0].abs() > 1.0 - 1e-8 {
                0
            } else if n[1].abs() > 1.0 - 1e-8 {
                1
            } else {
                return Err(FluidError::InvalidMesh(format!(
                    "a NormalFlow opening must be straight and axis-aligned; edge {:?} has normal {:?} (use TractionFree there)",
                    nodes, n
                )));
            };
            if axis.is_some_and(|a| a != c) {
                return Err(FluidError::InvalidMesh(
                    "NormalFlow edge changes direction".into(),
                ));
            }
            axis = Some(c);
        }
        Ok(axis.unwrap_or(0))
    }

    // ------------------------------------------------------------------ inputs

    /// Set a body force density (N/m³) or remove it.
    pub fn set_body_force(&mut self, f: Option<BodyForce>) {
        self.body_force = f;
        self.rhs_version += 1;
    }

    /// Current coordinates (m) and ALE mesh velocity (m/s) of every fluid node.
    /// The matrix is refactorised on the next solve only if the coordinates changed.
    pub fn set_mesh_motion(
        &mut self,
        coords: &[[f64; 2]],
        mesh_velocity: &[[f64; 2]],
    ) -> Result<(), FluidError> {
        let n = self.mesh.n_nodes();
        for (field, v) in [("coords", coords), ("mesh_velocity", mesh_velocity)] {
            if v.len() != n {
                return Err(FluidError::Dimension {
                    field,
                    expected: n,
                    got: v.len(),
                });
            }
        }
        check_finite("coords", coords)?;
        check_finite("mesh_velocity", mesh_velocity)?;
        let u = self.params.velocity_scale;
        let w_nd = mesh_velocity.iter().map(|w| [w[0] / u, w[1] / u]);
        if !self.mesh_velocity.iter().copied().eq(w_nd.clone()) {
            self.mesh_velocity
                .iter_mut()
                .zip(w_nd)
                .for_each(|(a, b)| *a = b);
            self.rhs_version += 1;
        }
        if coords != self.mesh.nodes.as_slice() {
            self.mesh.nodes.copy_from_slice(coords);
            self.coords = self.nondim_coords(coords);
            self.geometry_version += 1;
            self.rhs_version += 1;
        }
        Ok(())
    }

    /// New topology after a remesh. `velocity` (m/s per new node) is the transferred
    /// current velocity; `previous_velocity` the one before it (enables BDF2 at once),
    /// `last_dt` the step between them (s).
    pub fn replace_mesh(
        &mut self,
        mesh: TriMesh,
        interface_nodes: Vec<usize>,
        velocity: &[[f64; 2]],
        previous_velocity: Option<(&[[f64; 2]], f64)>,
    ) -> Result<(), FluidError> {
        let mut fresh = FluidSolver::new(
            mesh,
            interface_nodes,
            self.params.clone(),
            self.effects,
            self.flow_bc.clone(),
            self.electric_bc.clone(),
            self.options.clone(),
        )?;
        let n = fresh.mesh.n_nodes();
        if velocity.len() != n {
            return Err(FluidError::Dimension {
                field: "velocity",
                expected: n,
                got: velocity.len(),
            });
        }
        check_finite("velocity", velocity)?;
        let u0 = self.params.velocity_scale;
        let nd = |v: &[[f64; 2]]| -> Vec<[f64; 2]> {
            v.iter().map(|w| [w[0] / u0, w[1] / u0]).collect()
        };
        fresh.u_n = nd(velocity);
        for (k, v) in fresh.u_n.iter().enumerate() {
            fresh.solution[2 * k] = v[0];
            fresh.solution[2 * k + 1] = v[1];
        }
        if let Some((prev, dt)) = previous_velocity {
            if prev.len() != n {
                return Err(FluidError::Dimension {
                    field: "previous_velocity",
                    expected: n,
                    got: prev.len(),
                });
            }
            fresh.u_nm1 = Some(nd(prev));
            fresh.dt_prev = Some(dt);
            fresh.steps_taken = self.steps_taken.max(1);
        }
        fresh.body_force = self.body_force.take();
        fresh.timings = self.timings;
        *self = fresh;
        Ok(())
    }

    /// Set the current velocity (m/s per node) as the initial condition: the BDF
    /// history restarts (the next step is BDF1).
    pub fn set_initial_velocity(&mut self, velocity: &[[f64; 2]]) -> Result<(), FluidError> {
        let n = self.mesh.n_nodes();
        if velocity.len() != n {
            return Err(FluidError::Dimension {
                field: "velocity",
                expected: n,
                got: velocity.len(),
            });
        }
        check_finite("velocity", velocity)?;
        let u0 = self.params.velocity_scale;
        self.u_n = velocity.iter().map(|w| [w[0] / u0, w[1] / u0]).collect();
        for (k, v) in self.u_n.iter().enumerate() {
            self.solution[2 * k] = v[0];
            self.solution[2 * k + 1] = v[1];
        }
        self.u_nm1 = None;
        self.dt_prev = None;
        self.steps_taken = 0;
        self.rhs_version += 1;
        Ok(())
    }

    /// Replace the potential boundary data (e.g. φ0 = E·L for a new window length).
    pub fn set_electric_boundary(
        &mut self,
        bc: ElectricBoundaryConditions,
    ) -> Result<(), FluidError> {
        if let Some(p) = self.potential.as_mut() {
            p.set_boundary(&self.mesh, &bc)?;
        }
        self.electric_bc = Some(bc);
        self.potential_version = None;
        Ok(())
    }

    // ------------------------------------------------------------------ solves

    /// Solve the potential on the current mesh (no-op when no effect needs φ or it is
    /// already up to date for this geometry).
    pub fn solve_potential(&mut self) -> Result<(), FluidError> {
        let Some(pot) = self.potential.as_mut() else {
            return Ok(());
        };
        if self.potential_version == Some(self.geometry_version) {
            return Ok(());
        }
        let t0 = Instant::now();
        pot.solve(&self.mesh, &self.coords)?;
        self.finish_potential(t0.elapsed().as_secs_f64());
        Ok(())
    }

    /// After the potential was solved on the current geometry (in `seconds`): the
    /// tangential field on walls and interface, the versions, the timing.
    fn finish_potential(&mut self, seconds: f64) {
        let t0 = Instant::now();
        let pot = self.potential.as_ref().expect("potential solved");
        // tangential field on walls and interface (V/m)
        let a = self.params.length_scale;
        self.tangential_field.iter_mut().for_each(|t| *t = None);
        for (id, kind) in self.part_kind.iter().enumerate() {
            if matches!(
                kind,
                FluidBoundaryKind::Wall
                    | FluidBoundaryKind::MovingWall { .. }
                    | FluidBoundaryKind::Interface
            ) {
                for (k, g) in tangential_gradient_on_part(&self.mesh, &self.coords, &pot.phi, id) {
                    self.tangential_field[k] = Some([g[0] / a, g[1] / a]);
                }
            }
        }
        self.potential_version = Some(self.geometry_version);
        self.potential_serial += 1;
        let dt = seconds + t0.elapsed().as_secs_f64();
        self.timings.potential += dt;
        debug!(seconds = dt, "potential solved");
    }

    /// What the next [`Self::solve_flow`]`(dt, …)` needs of the current geometry alone: the
    /// potential (if out of date) and, on the Stokes path, the flow matrix assembled and
    /// factorised (if out of date). With `options.overlap_potential` and both out of date,
    /// the potential is solved on a second thread meanwhile: the two depend only on the
    /// mesh, and each is computed exactly as [`Self::solve_flow`] would (same bits). A
    /// coupled window calls this once per mesh move (the coupler's `prepare` stage).
    pub fn prepare(&mut self, dt: f64) -> Result<(), FluidError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(FluidError::InvalidParameter {
                field: "dt",
                message: format!("time step must be finite and > 0 s, got {dt}"),
            });
        }
        let pot_stale =
            self.potential.is_some() && self.potential_version != Some(self.geometry_version);
        if self.effects.convection {
            // Navier–Stokes factorises inside its nonlinear loop.
            return self.solve_potential();
        }
        let dt = self.effects.fluid_inertia.then_some(dt);
        let (mass_coef, history, explicit_ale) = self.flow_inputs(dt);
        let matrix_stale = self.matrix_key != Some(self.stokes_matrix_key(mass_coef));
        if !(pot_stale && matrix_stale && self.options.overlap_potential) {
            self.solve_potential()?;
            return self.ensure_stokes_system(dt, mass_coef, history.as_deref(), explicit_ale);
        }
        let mut pot = self
            .potential
            .take()
            .expect("potential is stale, so it exists");
        let mesh = self.mesh.clone();
        let coords = self.coords.clone();
        let (pot, pot_result, flow_result) = std::thread::scope(|scope| {
            let worker = scope.spawn(move || {
                let t0 = Instant::now();
                let r = pot
                    .solve(&mesh, &coords)
                    .map(|_| t0.elapsed().as_secs_f64());
                (pot, r)
            });
            let flow = self.ensure_stokes_system(dt, mass_coef, history.as_deref(), explicit_ale);
            let (pot, r) = worker.join().expect("potential thread panicked");
            (pot, r, flow)
        });
        self.potential = Some(pot);
        let seconds = pot_result?;
        self.finish_potential(seconds);
        flow_result
    }

    /// Dirichlet values (nondimensional) for all dofs; zero where free.
    fn dirichlet_values(&self, interface_velocity: &[[f64; 2]]) -> Result<Vec<f64>, FluidError> {
        let d = self.dofs;
        let u0 = self.params.velocity_scale;
        let a = self.params.length_scale;
        let mut g = vec![0.0; d.n_dofs()];
        let mu = self.params.viscosity;
        let eps = self.params.permittivity;
        let slip = |zeta: f64, node: usize| -> [f64; 2] {
            match self.tangential_field[node] {
                Some(t) => [eps * zeta / mu * t[0] / u0, eps * zeta / mu * t[1] / u0],
                None => [0.0; 2],
            }
        };
        // inflow first, walls override at shared corners, interface last
        for (id, kind) in self.part_kind.iter().enumerate() {
            if let FluidBoundaryKind::Inflow(profile) = kind {
                let nodes = &self.part_node_lists[id];
                let vals = self.inflow_values(id, nodes, profile)?;
                for (k, v) in nodes.iter().zip(vals) {
                    g[d.velocity(*k, 0)] = v[0] / u0;
                    g[d.velocity(*k, 1)] = v[1] / u0;
                }
            }
        }
        for (id, kind) in self.part_kind.iter().enumerate() {
            let base = match kind {
                FluidBoundaryKind::Wall => [0.0; 2],
                FluidBoundaryKind::MovingWall { velocity } => [velocity[0] / u0, velocity[1] / u0],
                _ => continue,
            };
            for &k in &self.part_node_lists[id] {
                let s = if self.effects.electroosmosis {
                    slip(self.params.zeta_wall, k)
                } else {
                    [0.0; 2]
                };
                g[d.velocity(k, 0)] = base[0] + s[0];
                g[d.velocity(k, 1)] = base[1] + s[1];
            }
        }
        if self.interface_part.is_some() {
            for (slot, &k) in self.interface_nodes.iter().enumerate() {
                let v = interface_velocity[slot];
                let s = if self.effects.electrophoresis {
                    slip(self.params.zeta_particle, k)
                } else {
                    [0.0; 2]
                };
                g[d.velocity(k, 0)] = v[0] / u0 + s[0];
                g[d.velocity(k, 1)] = v[1] / u0 + s[1];
            }
        }
        let _ = a;
        Ok(g)
    }

    fn inflow_values(
        &self,
        part: PartId,
        nodes: &[usize],
        profile: &InflowProfile,
    ) -> Result<Vec<[f64; 2]>, FluidError> {
        let x = &self.mesh.nodes;
        Ok(match profile {
            InflowProfile::Uniform { velocity } => vec![*velocity; nodes.len()],
            InflowProfile::Field(f) => nodes.iter().map(|&k| f(x[k])).collect(),
            InflowProfile::Parabolic { max_velocity } => {
                let e =
                    self.mesh.part_edges(part).next().ok_or_else(|| {
                        FluidError::InvalidMesh("inflow part has no edges".into())
                    })?;
                let samp = EdgeSample::new(
                    [x[e.nodes[0]], x[e.nodes[1]], x[e.nodes[2]]],
                    &LineQuadrature::gauss(1),
                );
                let n = samp.normal[0];
                let t = [-n[1], n[0]];
                let s: Vec<f64> = nodes
                    .iter()
                    .map(|&k| x[k][0] * t[0] + x[k][1] * t[1])
                    .collect();
                let lo = s.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                let len = hi - lo;
                s.iter()
                    .map(|&si| {
                        let r = (si - lo) / len;
                        let m = 4.0 * max_velocity * r * (1.0 - r);
                        [-m * n[0], -m * n[1]]
                    })
                    .collect()
            }
        })
    }

    /// Steady solve (no time derivative regardless of `fluid_inertia`; with
    /// `convection`, steady Navier–Stokes). Returns the interface forces.
    pub fn solve_steady(
        &mut self,
        interface_velocity: &[[f64; 2]],
    ) -> Result<InterfaceForces, FluidError> {
        self.solve_impl(None, interface_velocity)
    }

    /// One time step of size `dt` (s) with the given interface velocity ∂w/∂t (m/s per
    /// interface node, interface order). Steady Stokes if `fluid_inertia` is off.
    /// Solves the potential first if it is out of date. May be called repeatedly
    /// within a window (coupling iterations); the history moves only on [`Self::accept_step`].
    pub fn solve_flow(
        &mut self,
        dt: f64,
        interface_velocity: &[[f64; 2]],
    ) -> Result<InterfaceForces, FluidError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(FluidError::InvalidParameter {
                field: "dt",
                message: format!("time step must be finite and > 0 s, got {dt}"),
            });
        }
        self.last_dt = Some(dt);
        if self.effects.fluid_inertia {
            self.solve_impl(Some(dt), interface_velocity)
        } else {
            self.solve_impl(None, interface_velocity)
        }
    }

    /// BDF order of the next step: the scheme's, with BDF1 for the first
    /// `options.bdf_start_steps` steps (`fem_kernel::bdf` start rule).
    fn bdf_order(&self) -> usize {
        let max = match self.options.time_scheme {
            TimeScheme::Bdf2 => 2,
            TimeScheme::Bdf1 => 1,
        };
        let steps = if self.u_nm1.is_some() && self.dt_prev.is_some() {
            self.steps_taken
        } else {
            0
        };
        fem_kernel::bdf::bdf_order(max, steps, self.options.bdf_start_steps)
    }

    /// BDF coefficients (α0, α1, α2) for step dt (s), made dimensionless by `dt`
    /// (`fem_kernel::bdf::bdf_coefficients` × dt).
    fn bdf_coefficients(&self, dt: f64) -> (f64, f64, f64) {
        let c =
            fem_kernel::bdf::bdf_coefficients(self.bdf_order(), dt, self.dt_prev.unwrap_or(0.0));
        (c[0] * dt, c[1] * dt, c[2] * dt)
    }

    fn solve_impl(
        &mut self,
        dt: Option<f64>,
        interface_velocity: &[[f64; 2]],
    ) -> Result<InterfaceForces, FluidError> {
        if interface_velocity.len() != self.interface_nodes.len() {
            return Err(FluidError::Dimension {
                field: "interface_velocity",
                expected: self.interface_nodes.len(),
                got: interface_velocity.len(),
            });
        }
        check_finite("interface_velocity", interface_velocity)?;
        self.solve_potential()?;
        let g = self.dirichlet_values(interface_velocity)?;
        if self.effects.convection {
            let (mass_coef, history) = self.inertia_data(dt);
            self.solve_navier_stokes(dt, mass_coef, history.as_deref(), &g)?;
        } else {
            let (mass_coef, history, explicit_ale) = self.flow_inputs(dt);
            self.solve_stokes(dt, mass_coef, history.as_deref(), explicit_ale, &g)?;
        }
        self.normalise_pressure();
        self.interface_forces()
    }

    /// The mass coefficient Re·α₀/Δt and the BDF history of the time derivative
    /// (nondimensional) for a step `dt` (s); (0, None) without inertia.
    fn inertia_data(&self, dt: Option<f64>) -> (f64, Option<Vec<[f64; 2]>>) {
        let re = self.params.reynolds();
        match dt {
            Some(dt) if re > 0.0 => {
                let dtn = dt / self.params.time_scale();
                let (a0, a1, a2) = self.bdf_coefficients(dt);
                let mut h: Vec<[f64; 2]> = self
                    .u_n
                    .iter()
                    .map(|u| [-a1 * re / dtn * u[0], -a1 * re / dtn * u[1]])
                    .collect();
                if a2 != 0.0 {
                    let um = self.u_nm1.as_ref().expect("bdf2 has history");
                    for (hh, u) in h.iter_mut().zip(um) {
                        hh[0] -= a2 * re / dtn * u[0];
                        hh[1] -= a2 * re / dtn * u[1];
                    }
                }
                (re * a0 / dtn, Some(h))
            }
            _ => (0.0, None),
        }
    }

    /// The Stokes path's inputs for a step `dt`: [`Self::inertia_data`] and whether the
    /// ALE convection is taken explicitly (then `u_star` is set).
    fn flow_inputs(&mut self, dt: Option<f64>) -> (f64, Option<Vec<[f64; 2]>>, bool) {
        let (mass_coef, history) = self.inertia_data(dt);
        {
            let explicit_ale = history.is_some()
                && self
                    .mesh_velocity
                    .iter()
                    .any(|w| w[0] != 0.0 || w[1] != 0.0);
            if explicit_ale {
                // (u_mesh·∇)u taken explicitly at u* = uⁿ (BDF1) or the second-order
                // extrapolation (1+ω)uⁿ − ωuⁿ⁻¹ (BDF2), keeping the matrix symmetric.
                let dt = dt.expect("inertia has a step");
                self.u_star = match (self.bdf_order(), &self.u_nm1, self.dt_prev) {
                    (2, Some(um), Some(dtp)) => {
                        let w = dt / dtp;
                        self.u_n
                            .iter()
                            .zip(um)
                            .map(|(a, b)| {
                                [(1.0 + w) * a[0] - w * b[0], (1.0 + w) * a[1] - w * b[1]]
                            })
                            .collect()
                    }
                    _ => self.u_n.clone(),
                };
            }
            (mass_coef, history, explicit_ale)
        }
    }

    /// Assemble into `a_full` (if `matrix`) and `rhs_full`.
    fn assemble(
        &mut self,
        matrix: bool,
        mass_coef: f64,
        history: Option<&[[f64; 2]]>,
        explicit_ale: bool,
        convection: Option<(&[[f64; 2]], bool)>,
    ) -> Result<(), FluidError> {
        self.assemble_into(
            Target::Flow,
            matrix,
            mass_coef,
            history,
            explicit_ale,
            convection,
        )
    }

    /// [`Self::assemble`] into the flow system (`a_full`, `rhs_full`) or into the
    /// Navier–Stokes Jacobian (`a_jac`, right-hand side discarded).
    fn assemble_into(
        &mut self,
        target: Target,
        matrix: bool,
        mass_coef: f64,
        history: Option<&[[f64; 2]]>,
        explicit_ale: bool,
        convection: Option<(&[[f64; 2]], bool)>,
    ) -> Result<(), FluidError> {
        let t0 = Instant::now();
        let (mat, rhs_out) = match target {
            Target::Flow => (&mut self.a_full, &mut self.rhs_full),
            Target::Jacobian => {
                self.ns_scratch.resize(self.dofs.n_dofs(), 0.0);
                (
                    self.a_jac
                        .as_mut()
                        .expect("Jacobian storage exists with convection"),
                    &mut self.ns_scratch,
                )
            }
        };
        if matrix {
            mat.set_zero();
        }
        rhs_out.iter_mut().for_each(|v| *v = 0.0);
        let re = self.params.reynolds();
        // One rule for every matrix of a Navier–Stokes problem (the convection needs
        // degree 5), so the Stokes part used as a preconditioner is the same operator.
        let deg = if self.effects.convection { 5 } else { 4 };
        let mut fe = P2Element::new(deg);
        let mut k = [0.0f64; 225];
        let mut f = [0.0f64; 15];
        let a = self.params.length_scale;
        let fscale = a * a / (self.params.viscosity * self.params.velocity_scale);
        let bf_nd = self.body_force.clone().map(|bf| {
            move |x: [f64; 2]| {
                let v = bf([x[0] * a, x[1] * a]);
                [v[0] * fscale, v[1] * fscale]
            }
        });
        let gather = |v: &[[f64; 2]], el: &[usize; 6]| -> [[f64; 2]; 6] {
            std::array::from_fn(|i| v[el[i]])
        };
        let uk_nodes: Option<Vec<[f64; 2]>> = convection.map(|(uk, _)| uk.to_vec());
        // A right-hand side without volume terms (steady Stokes, no body force) has
        // only the boundary tractions below: skip the element loop then.
        let volume_terms = matrix
            || self.body_force.is_some()
            || history.is_some()
            || explicit_ale
            || convection.is_some();
        let n_loop = if volume_terms {
            self.mesh.n_elements()
        } else {
            0
        };
        for e in 0..n_loop {
            let el = self.mesh.elements[e];
            let c = gather(&self.coords, &el);
            let h = history.map(|h| gather(h, &el));
            let wm = explicit_ale.then(|| {
                let w = gather(&self.mesh_velocity, &el);
                let w: [[f64; 2]; 6] = std::array::from_fn(|i| [re * w[i][0], re * w[i][1]]);
                (w, gather(&self.u_star, &el))
            });
            let conv = uk_nodes.as_ref().map(|uk| {
                let u = gather(uk, &el);
                let w = gather(&self.mesh_velocity, &el);
                let cv: [[f64; 2]; 6] =
                    std::array::from_fn(|i| [u[i][0] - w[i][0], u[i][1] - w[i][1]]);
                (cv, u)
            });
            let data = ElementData {
                mass_coef,
                inertia_history: h.as_ref(),
                explicit_ale: wm.as_ref().map(|(w, u)| (w, u)),
                convection: conv
                    .as_ref()
                    .map(|(cv, u)| (re, cv, u, convection.map_or(false, |c| c.1))),
                body_force: bf_nd
                    .as_ref()
                    .map(|f| f as &(dyn Fn([f64; 2]) -> [f64; 2] + Sync)),
            };
            let md = element_system(&mut fe, &c, &data, matrix, &mut k, &mut f);
            if md <= 0.0 {
                return Err(FluidError::InvertedElement {
                    element: e,
                    min_det_j: md,
                });
            }
            if matrix {
                let pos = &self.scatter[225 * e..225 * (e + 1)];
                for (&p, &v) in pos.iter().zip(k.iter()) {
                    mat.values[p as usize] += v;
                }
            }
            let ed = self.dofs.element_dofs(&el);
            for (i, &dof) in ed.iter().enumerate() {
                rhs_out[dof] += f[i];
            }
        }
        // natural traction −p̄ n on openings with an imposed pressure
        let pscale = self.params.stress_scale();
        let rule = LineQuadrature::gauss(3);
        for (id, kind) in self.part_kind.iter().enumerate() {
            let p = match kind {
                FluidBoundaryKind::NormalFlow { pressure }
                | FluidBoundaryKind::TractionFree { pressure } => *pressure,
                _ => continue,
            };
            if p == 0.0 {
                continue;
            }
            let pn = p / pscale;
            for e in self.mesh.part_edges(id) {
                let xs: [[f64; 2]; 3] = std::array::from_fn(|i| self.coords[e.nodes[i]]);
                let samp = EdgeSample::new(xs, &rule);
                for q in 0..rule.points.len() {
                    for kk in 0..3 {
                        let w = samp.n[q][kk] * samp.jxw[q];
                        rhs_out[2 * e.nodes[kk]] -= pn * samp.normal[q][0] * w;
                        rhs_out[2 * e.nodes[kk] + 1] -= pn * samp.normal[q][1] * w;
                    }
                }
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        if matrix {
            self.timings.assembly += dt;
        } else {
            self.timings.rhs_assembly += dt;
        }
        Ok(())
    }

    /// Copy `a_full` into `a_bc` and eliminate the constrained dofs.
    fn constrain_matrix(&mut self) {
        constrain(
            &self.a_full,
            &mut self.a_bc,
            &self.fixed,
            self.pinned_pressure,
        );
    }

    /// The right-hand side of the constrained system into `rhs` (resized to n_dofs):
    /// b − A[:,fixed] g on free rows, diag·g on fixed. `g` is zero off the constrained
    /// dofs, so only their columns are read.
    fn lifted_rhs_into(&mut self, g: &[f64], rhs: &mut Vec<f64>) {
        let n = g.len();
        let y = &mut self.work;
        y.clear();
        y.resize(n, 0.0);
        self.a_full.mul_vec_add(g, y);
        rhs.clear();
        rhs.extend_from_slice(&self.rhs_full);
        for i in 0..n {
            if self.fixed[i] {
                rhs[i] = self.a_bc.get(i, i) * g[i];
            } else {
                rhs[i] -= y[i];
            }
        }
    }

    /// The Stokes LDLᵀ of `a_bc` for `key` (geometry version, mass coefficient), held for
    /// the rest of the window: later geometries may precondition with it
    /// (`solve_with_held_factor`), measured against its coordinates (`shift_from_factor`).
    fn factorize_stokes(&mut self, key: (u64, u64)) -> Result<(), FluidError> {
        self.factorize(false)?;
        self.stokes_factor_key = Some(key);
        self.factor_of_this_window = true;
        self.factor_coords.clone_from(&self.coords);
        Ok(())
    }

    fn factorize(&mut self, lu: bool) -> Result<(), FluidError> {
        let t0 = Instant::now();
        let r = if lu {
            self.ns_solver
                .as_mut()
                .expect("LU solver exists with convection")
                .factorize(self.a_jac_bc.as_ref().expect("convection storage"))
                .map_err(lin("Navier–Stokes LU factorisation"))
        } else {
            self.stokes_solver
                .factorize(&self.a_bc)
                .map_err(lin("Stokes signed-LDLᵀ factorisation"))
        };
        let dt = t0.elapsed().as_secs_f64();
        self.timings.factorization += dt;
        self.timings.n_factorizations += 1;
        debug!(seconds = dt, lu, "flow matrix factorised");
        r
    }

    fn back_substitute(&mut self, lu: bool, rhs: &mut [f64]) -> Result<(), FluidError> {
        let t0 = Instant::now();
        let r = if lu {
            self.ns_solver
                .as_mut()
                .expect("LU solver exists with convection")
                .solve_in_place(&self.a_bc, rhs)
                .map_err(lin("Navier–Stokes solve"))
        } else {
            self.stokes_solver
                .solve_in_place(&self.a_bc, rhs)
                .map_err(lin("Stokes solve"))
        };
        self.timings.solve += t0.elapsed().as_secs_f64();
        self.timings.n_solves += 1;
        r?;
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(FluidError::NonFinite {
                field: "velocity/pressure",
            });
        }
        Ok(())
    }

    /// Stokes (with the mass term when there is inertia): the matrix is assembled and
    /// factorised only when the geometry or Δt changed, the volume right-hand side only
    /// when one of its inputs did (a coupling iteration of a lagged-geometry window
    /// changes only the Dirichlet data `g`: one lifting and one back-substitution).
    fn solve_stokes(
        &mut self,
        dt: Option<f64>,
        mass_coef: f64,
        history: Option<&[[f64; 2]]>,
        explicit_ale: bool,
        g: &[f64],
    ) -> Result<(), FluidError> {
        self.ensure_stokes_system(dt, mass_coef, history, explicit_ale)?;
        let key = self.stokes_matrix_key(mass_coef);
        let held = self.stokes_factor_key != Some(key);
        if held {
            // The last solution with the new Dirichlet values: the constrained rows are
            // then exact, and the rest is close when the interface velocity changed little.
            self.held_x0.clone_from(&self.solution);
            for (x, (&f, &gi)) in self.held_x0.iter_mut().zip(self.fixed.iter().zip(g)) {
                if f {
                    *x = gi;
                }
            }
        }
        let mut rhs = std::mem::take(&mut self.solution);
        self.lifted_rhs_into(g, &mut rhs);
        let r = if held {
            self.solve_with_held_factor(key, &mut rhs)
        } else {
            self.back_substitute(false, &mut rhs)
        };
        self.solution = rhs;
        r
    }

    /// How far the mesh moved from the held factor's geometry, relative to its elements:
    /// the largest `‖F − I‖` (Frobenius) over the elements, with F the affine map of an
    /// element's vertices from the factor's geometry to the current one. A held factor
    /// preconditions about as well as the matrices are close, and they are close as the
    /// element maps are (each entry is an integral over elements).
    fn shift_from_factor(&self) -> f64 {
        let (x0, x1) = (&self.factor_coords, &self.coords);
        if x0.len() != x1.len() {
            return f64::INFINITY;
        }
        let mut worst = 0.0f64;
        for el in &self.mesh.elements {
            let (a, b, c) = (el[0], el[1], el[2]);
            let e0 = [
                [x0[b][0] - x0[a][0], x0[c][0] - x0[a][0]],
                [x0[b][1] - x0[a][1], x0[c][1] - x0[a][1]],
            ];
            let e1 = [
                [x1[b][0] - x1[a][0], x1[c][0] - x1[a][0]],
                [x1[b][1] - x1[a][1], x1[c][1] - x1[a][1]],
            ];
            let det = e0[0][0] * e0[1][1] - e0[0][1] * e0[1][0];
            if det == 0.0 {
                return f64::INFINITY;
            }
            let inv = [
                [e0[1][1] / det, -e0[0][1] / det],
                [-e0[1][0] / det, e0[0][0] / det],
            ];
            let mut d2 = 0.0;
            for i in 0..2 {
                for j in 0..2 {
                    let f = e1[i][0] * inv[0][j] + e1[i][1] * inv[1][j];
                    let d = f - if i == j { 1.0 } else { 0.0 };
                    d2 += d * d;
                }
            }
            worst = worst.max(d2);
        }
        worst.sqrt()
    }

    /// The Stokes solve on a geometry other than the factorised one: GMRES preconditioned
    /// by the held factor to the direct solve's backward error (1e-12), from `held_x0`;
    /// when it does not get there within `options.held_factor_iterations`, the matrix is
    /// factorised (for the matrix `key`) and solved directly.
    fn solve_with_held_factor(
        &mut self,
        key: (u64, u64),
        rhs: &mut [f64],
    ) -> Result<(), FluidError> {
        let t0 = Instant::now();
        let x0 = std::mem::take(&mut self.held_x0);
        let report = self
            .stokes_solver
            .solve_with_held_factor(
                &self.a_bc,
                rhs,
                Some(&x0),
                self.options.held_factor_iterations,
            )
            .map_err(lin("Stokes solve with the held factor"));
        self.held_x0 = x0;
        self.timings.solve += t0.elapsed().as_secs_f64();
        let report = report?;
        self.timings.n_held_factor_solves += 1;
        self.timings.held_factor_gmres_iterations += report.iterations;
        if !report.converged {
            self.timings.n_held_factor_fallbacks += 1;
            debug!(
                iterations = report.iterations,
                backward_error = report.backward_error,
                "held Stokes factor too far from this geometry: refactorising"
            );
            self.factorize_stokes(key)?;
            return self.back_substitute(false, rhs);
        }
        self.timings.n_solves += 1;
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(FluidError::NonFinite {
                field: "velocity/pressure",
            });
        }
        Ok(())
    }

    /// What the Stokes matrix depends on: the geometry and the mass coefficient.
    fn stokes_matrix_key(&self, mass_coef: f64) -> (u64, u64) {
        (self.geometry_version, mass_coef.to_bits())
    }

    /// The Stokes matrix assembled and factorised if the geometry or Δt changed, the
    /// volume right-hand side assembled if one of its inputs changed.
    fn ensure_stokes_system(
        &mut self,
        dt: Option<f64>,
        mass_coef: f64,
        history: Option<&[[f64; 2]]>,
        explicit_ale: bool,
    ) -> Result<(), FluidError> {
        let key = self.stokes_matrix_key(mass_coef);
        let rhs_key = (self.rhs_version, dt.map(f64::to_bits), explicit_ale);
        if self.matrix_key != Some(key) {
            self.assemble(true, mass_coef, history, explicit_ale, None)?;
            self.constrain_matrix();
            // A factor of this window's earlier geometry with the same mass coefficient
            // preconditions the solves on this one (`solve_stokes`); otherwise factorise.
            let hold = self.options.held_factor_iterations > 0
                && self.factor_of_this_window
                && self
                    .stokes_factor_key
                    .is_some_and(|(_, m)| m == mass_coef.to_bits());
            let shift = if hold {
                self.shift_from_factor()
            } else {
                f64::NAN
            };
            let hold = hold && shift <= self.options.held_factor_max_shift;
            if hold {
                debug!(shift, "held factor kept");
            }
            if !hold {
                debug!(shift, "geometry factorised");
                self.factorize_stokes(key)?;
            }
            self.matrix_key = Some(key);
            self.rhs_key = Some(rhs_key);
        } else if self.rhs_key != Some(rhs_key) {
            self.assemble(false, mass_coef, history, explicit_ale, None)?;
            self.rhs_key = Some(rhs_key);
        }
        Ok(())
    }

    /// `out = Re ((u − u_mesh)·∇)u` tested with the P2 velocity basis (velocity rows;
    /// pressure rows zero) for the velocity in `x`: the Navier–Stokes convection, with the
    /// element rule of the assembled operator, so that `a_full·x + out` is exactly
    /// `A_oseen(x)·x` (the Oseen matrix of `stokes` with c = u − u_mesh applied to u).
    fn convection_vector(&self, x: &[f64], out: &mut Vec<f64>) -> Result<(), FluidError> {
        out.clear();
        out.resize(self.dofs.n_dofs(), 0.0);
        let re = self.params.reynolds();
        let mut fe = P2Element::new(5);
        for (e, el) in self.mesh.elements.iter().enumerate() {
            let c: [[f64; 2]; 6] = std::array::from_fn(|i| self.coords[el[i]]);
            let md = fe.reinit(&c);
            if md <= 0.0 {
                return Err(FluidError::InvertedElement {
                    element: e,
                    min_det_j: md,
                });
            }
            let u: [[f64; 2]; 6] = std::array::from_fn(|i| [x[2 * el[i]], x[2 * el[i] + 1]]);
            let cv: [[f64; 2]; 6] = std::array::from_fn(|i| {
                let w = self.mesh_velocity[el[i]];
                [u[i][0] - w[0], u[i][1] - w[1]]
            });
            let mut f = [[0.0f64; 2]; 6];
            for q in 0..fe.n_q() {
                let (n, dn, w) = (&fe.n[q], &fe.dn[q], fe.jxw[q]);
                let mut cq = [0.0; 2];
                let mut g = [[0.0; 2]; 2]; // g[a][b] = ∂_b u_a
                for j in 0..6 {
                    cq[0] += cv[j][0] * n[j];
                    cq[1] += cv[j][1] * n[j];
                    for a in 0..2 {
                        g[a][0] += u[j][a] * dn[j][0];
                        g[a][1] += u[j][a] * dn[j][1];
                    }
                }
                let t = [
                    re * (cq[0] * g[0][0] + cq[1] * g[0][1]) * w,
                    re * (cq[0] * g[1][0] + cq[1] * g[1][1]) * w,
                ];
                for i in 0..6 {
                    f[i][0] += t[0] * n[i];
                    f[i][1] += t[1] * n[i];
                }
            }
            for i in 0..6 {
                out[2 * el[i]] += f[i][0];
                out[2 * el[i] + 1] += f[i][1];
            }
        }
        Ok(())
    }

    /// Navier–Stokes by defect correction: `x ← x + P⁻¹ r(x)` with the true nonlinear
    /// residual `r(x) = b − A_s x − Re (c·∇)u` (A_s the Stokes + mass operator, held in
    /// `a_full` for the geometry and Δt) and a factor `P` kept as long as it contracts:
    ///
    /// * first the Stokes LDLᵀ of A_s, the factor the Stokes path computes anyway (at
    ///   the Reynolds numbers of the seed, Re ≈ 4e-4, an iteration gains ~4 digits);
    /// * once that contracts too slowly (update ratio ≥ 0.5, or more than 8 further
    ///   iterations projected to the tolerance) the LU of the Picard matrix
    ///   (first `picard_iterations` iterations of a solve) or the Newton matrix at the
    ///   current iterate, kept for later iterations and later solves on the same
    ///   geometry and Δt (coupling iterations), refactorised when it too contracts
    ///   slowly. The choice of LU sticks for the solver's life.
    ///
    /// Converged when the relative velocity update is below `nonlinear_tolerance` (as a
    /// Picard/Newton solve that refactorises every iteration); with a contraction ratio
    /// ρ < 0.5 the remaining error is below ρ/(1 − ρ) of that update.
    fn solve_navier_stokes(
        &mut self,
        dt: Option<f64>,
        mass_coef: f64,
        history: Option<&[[f64; 2]]>,
        g: &[f64],
    ) -> Result<(), FluidError> {
        let n = self.dofs.n_nodes;
        let nd = self.dofs.n_dofs();
        let key = self.stokes_matrix_key(mass_coef);
        let rhs_key = (self.rhs_version, dt.map(f64::to_bits), false);
        if self.matrix_key != Some(key) {
            self.assemble(true, mass_coef, history, false, None)?;
            self.constrain_matrix();
            self.matrix_key = Some(key);
            self.rhs_key = Some(rhs_key);
        } else if self.rhs_key != Some(rhs_key) {
            self.assemble(false, mass_coef, history, false, None)?;
            self.rhs_key = Some(rhs_key);
        }
        let tol = self.options.nonlinear_tolerance;
        // start from the last solution with the new Dirichlet data
        let mut x = std::mem::take(&mut self.solution);
        x.resize(nd, 0.0);
        for i in 0..nd {
            if self.fixed[i] {
                x[i] = g[i];
            }
        }
        let x0 = x.clone();
        let mut nl = std::mem::take(&mut self.nonlinear_term);
        let mut r = vec![0.0; nd];
        let mut prev_rel: Option<f64> = None;
        let mut refactor = false;
        let mut last = f64::INFINITY;
        for it in 0..self.options.max_nonlinear_iterations {
            self.timings.n_nonlinear_iterations += 1;
            // residual at x (zero on constrained rows, where x = g already)
            let t0 = Instant::now();
            self.convection_vector(&x, &mut nl)?;
            r.copy_from_slice(&self.rhs_full);
            self.a_full.mul_vec_sub(&x, &mut r);
            for i in 0..nd {
                r[i] = if self.fixed[i] { 0.0 } else { r[i] - nl[i] };
            }
            self.timings.assembly += t0.elapsed().as_secs_f64();
            let mut fresh = false;
            match self.ns_precond {
                NsPreconditioner::Stokes => {
                    if self.stokes_factor_key != Some(key) {
                        self.factorize_stokes(key)?;
                        fresh = true;
                    }
                    self.correct(false, &mut r)?;
                }
                NsPreconditioner::Jacobian => {
                    if self.ns_lu_key != Some(key)
                        || refactor
                        || !self.options.reuse_nonlinear_factor
                    {
                        let newton = it >= self.options.picard_iterations;
                        let uk: Vec<[f64; 2]> = (0..n).map(|k| [x[2 * k], x[2 * k + 1]]).collect();
                        self.assemble_into(
                            Target::Jacobian,
                            true,
                            mass_coef,
                            history,
                            false,
                            Some((&uk, newton)),
                        )?;
                        constrain(
                            self.a_jac.as_ref().expect("convection storage"),
                            self.a_jac_bc.as_mut().expect("convection storage"),
                            &self.fixed,
                            self.pinned_pressure,
                        );
                        self.factorize(true)?;
                        self.ns_lu_key = Some(key);
                        refactor = false;
                        fresh = true;
                    }
                    self.correct(true, &mut r)?;
                }
            }
            if !fresh {
                self.timings.n_held_factor_iterations += 1;
            }
            let (mut du, mut un) = (0.0f64, 0.0f64);
            for i in 0..nd {
                if self.fixed[i] {
                    continue;
                }
                x[i] += r[i];
                if i < 2 * n {
                    du += r[i] * r[i];
                }
            }
            for v in &x[..2 * n] {
                un += v * v;
            }
            let rel = (du / un.max(1e-300)).sqrt();
            debug!(
                iteration = it,
                preconditioner = ?self.ns_precond,
                fresh_factor = fresh,
                relative_update = rel,
                "Navier–Stokes iteration"
            );
            last = rel;
            if rel < tol {
                // the convection at the accepted iterate, for the nodal forces
                self.convection_vector(&x, &mut nl)?;
                self.nonlinear_term = nl;
                self.solution = x;
                info!(
                    iterations = it + 1,
                    relative_update = rel,
                    "Navier–Stokes converged"
                );
                return Ok(());
            }
            if let Some(p) = prev_rel {
                let rho = rel / p;
                let projected = (tol / rel).ln() / rho.ln();
                let slow = !(rho < 0.5) || projected > 8.0;
                if slow {
                    match self.ns_precond {
                        NsPreconditioner::Stokes => {
                            info!(
                                ratio = rho,
                                "Navier–Stokes: the Stokes factor contracts too slowly; LU of the Picard/Newton matrix from now on"
                            );
                            self.ns_precond = NsPreconditioner::Jacobian;
                            x.copy_from_slice(&x0);
                            prev_rel = None;
                            continue;
                        }
                        NsPreconditioner::Jacobian => refactor = !fresh,
                    }
                }
            }
            prev_rel = Some(rel);
        }
        self.nonlinear_term = nl;
        self.solution = x;
        Err(FluidError::NotConverged {
            iterations: self.options.max_nonlinear_iterations,
            residual: last,
        })
    }

    /// `r ← P⁻¹ r` with the held Stokes LDLᵀ (`lu` false) or Navier–Stokes LU, without
    /// refinement (the outer defect correction measures the true residual).
    fn correct(&mut self, lu: bool, r: &mut [f64]) -> Result<(), FluidError> {
        let t0 = Instant::now();
        let res = if lu {
            self.ns_solver
                .as_mut()
                .expect("LU solver exists with convection")
                .solve_in_place_unrefined(r)
                .map_err(lin("Navier–Stokes solve"))
        } else {
            self.stokes_solver
                .solve_in_place_unrefined(r)
                .map_err(lin("Stokes solve"))
        };
        self.timings.solve += t0.elapsed().as_secs_f64();
        self.timings.n_solves += 1;
        res
    }

    /// With every velocity boundary constrained the pressure is fixed only up to a
    /// constant (one vertex was pinned): shift it to zero mean over the domain.
    fn normalise_pressure(&mut self) {
        if self.pinned_pressure.is_none() {
            return;
        }
        let (mut int, mut area) = (0.0, 0.0);
        for e in 0..self.mesh.n_elements() {
            let ar = {
                let [a, b, c] =
                    std::array::from_fn::<_, 3, _>(|i| self.coords[self.mesh.elements[e][i]]);
                0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
            };
            let el = self.mesh.elements[e];
            let pm: f64 = (0..3)
                .map(|k| self.solution[self.dofs.pressure(el[k])])
                .sum::<f64>()
                / 3.0;
            int += pm * ar;
            area += ar;
        }
        let mean = int / area;
        let off = 2 * self.dofs.n_nodes;
        for v in self.solution[off..].iter_mut() {
            *v -= mean;
        }
    }

    /// Interface forces from the current solution (SI).
    fn interface_forces(&mut self) -> Result<InterfaceForces, FluidError> {
        let fs = self.params.force_scale();
        // (A u)ᵢ on the interface rows only, summed in column order as a full product would.
        let row = |r: usize| -> f64 {
            let mut acc = 0.0;
            for &(j, k) in &self.iface_entries[self.iface_row_ptr[r]..self.iface_row_ptr[r + 1]] {
                let xj = self.solution[j as usize];
                if xj != 0.0 {
                    acc += self.a_full.values[k as usize] * xj;
                }
            }
            acc
        };
        let nl = |dof: usize| self.nonlinear_term.get(dof).copied().unwrap_or(0.0);
        let hydrodynamic: Vec<[f64; 2]> = self
            .interface_nodes
            .iter()
            .enumerate()
            .map(|(slot, &k)| {
                [
                    -(row(2 * slot) + nl(2 * k) - self.rhs_full[2 * k]) * fs,
                    -(row(2 * slot + 1) + nl(2 * k + 1) - self.rhs_full[2 * k + 1]) * fs,
                ]
            })
            .collect();
        let electric = self.maxwell_forces();
        check_finite("hydrodynamic interface force", &hydrodynamic)?;
        check_finite("electric interface force", &electric)?;
        Ok(InterfaceForces {
            positions: self
                .interface_nodes
                .iter()
                .map(|&k| self.mesh.nodes[k])
                .collect(),
            hydrodynamic,
            electric,
        })
    }

    /// Maxwell-stress nodal forces from the current potential (N/m per node,
    /// interface order); zeros when `dep` is off or there is no potential. Computed once
    /// per potential solve: coupling iterations on one geometry reuse them.
    fn maxwell_forces(&mut self) -> Vec<[f64; 2]> {
        if let Some((serial, f)) = &self.maxwell_cache {
            if *serial == self.potential_serial {
                return f.clone();
            }
        }
        let f = self.maxwell_forces_uncached();
        self.maxwell_cache = Some((self.potential_serial, f.clone()));
        f
    }

    fn maxwell_forces_uncached(&self) -> Vec<[f64; 2]> {
        let n_if = self.interface_nodes.len();
        match (&self.potential, self.effects.dep, self.interface_part) {
            (Some(p), true, Some(part)) => maxwell_nodal_forces(
                &self.mesh,
                &self.coords,
                &p.phi,
                part,
                &self.interface_slot,
                n_if,
                self.params.permittivity,
                self.params.length_scale,
            ),
            _ => vec![[0.0; 2]; n_if],
        }
    }

    /// Maxwell-stress nodal forces on the interface (N/m per node, interface order),
    /// solving the potential first if needed; zeros when `dep` is off.
    pub fn electric_interface_forces(&mut self) -> Result<Vec<[f64; 2]>, FluidError> {
        self.solve_potential()?;
        let f = self.maxwell_forces();
        check_finite("electric interface force", &f)?;
        Ok(f)
    }

    /// Push the BDF history with the current solution (call once per accepted window).
    pub fn accept_step(&mut self) {
        let n = self.dofs.n_nodes;
        let cur: Vec<[f64; 2]> = (0..n)
            .map(|k| [self.solution[2 * k], self.solution[2 * k + 1]])
            .collect();
        let old = std::mem::replace(&mut self.u_n, cur);
        self.u_nm1 = Some(old);
        self.dt_prev = self.last_dt;
        self.steps_taken = self.steps_taken.saturating_add(1);
        self.rhs_version += 1;
        // The next window factorises its first geometry, so that the factor in use never
        // depends on anything before a window start (a checkpoint resumes with the same bits).
        self.factor_of_this_window = false;
    }

    // ------------------------------------------------------------------ outputs

    /// The mesh with current coordinates (m).
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }
    /// Fluid node indices of the interface, coupler order.
    pub fn interface_nodes(&self) -> &[usize] {
        &self.interface_nodes
    }
    /// Parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }
    /// Effects.
    pub fn effects(&self) -> &FluidEffects {
        &self.effects
    }
    /// Global dof layout.
    pub fn dofs(&self) -> TaylorHoodDofs {
        self.dofs
    }
    /// Stage timings.
    pub fn timings(&self) -> FluidTimings {
        self.timings
    }
    /// The Stokes (signed LDLᵀ) sparse solver (footprint, regularised pivots, last report).
    pub fn stokes_solver(&self) -> &SparseSolver {
        &self.stokes_solver
    }
    /// Constrained (Dirichlet) flags per dof.
    pub fn constrained_dofs(&self) -> &[bool] {
        &self.fixed
    }
    /// Timings of the Stokes (signed LDLᵀ) sparse solver: symbolic / numeric / solve.
    pub fn stokes_solver_timings(&self) -> fem_kernel::linsolve::SolveTimings {
        self.stokes_solver.timings()
    }
    /// The constrained flow matrix last factorised (nondimensional), for benchmarks
    /// and solver experiments.
    pub fn system_matrix(&self) -> &CscMatrix {
        &self.a_bc
    }
    /// Velocity per node, m/s.
    pub fn velocity(&self) -> Vec<[f64; 2]> {
        let u = self.params.velocity_scale;
        (0..self.dofs.n_nodes)
            .map(|k| [self.solution[2 * k] * u, self.solution[2 * k + 1] * u])
            .collect()
    }
    /// Pressure per vertex, Pa.
    pub fn pressure(&self) -> Vec<f64> {
        let s = self.params.stress_scale();
        self.solution[2 * self.dofs.n_nodes..]
            .iter()
            .map(|p| p * s)
            .collect()
    }
    /// Nodal potential, V (None when no effect needs φ or it was not solved yet).
    pub fn potential(&self) -> Option<&[f64]> {
        match (&self.potential, self.potential_version) {
            (Some(p), Some(_)) => Some(&p.phi),
            _ => None,
        }
    }
    /// Nodal E = −∇φ (V/m), recovered by averaging element gradients.
    pub fn electric_field(&self) -> Option<Vec<[f64; 2]>> {
        let phi = self.potential()?;
        let a = self.params.length_scale;
        Some(
            recovered_gradient(&self.mesh, &self.coords, phi)
                .into_iter()
                .map(|g| [-g[0] / a, -g[1] / a])
                .collect(),
        )
    }
    /// |E| per node, V/m.
    pub fn electric_field_magnitude(&self) -> Option<Vec<f64>> {
        Some(
            self.electric_field()?
                .iter()
                .map(|e| e[0].hypot(e[1]))
                .collect(),
        )
    }
    /// Tangential field E_t = −(I − nn)∇φ (V/m) at every node of a boundary part.
    pub fn surface_tangential_field(
        &self,
        part: &str,
    ) -> Result<Vec<(usize, [f64; 2])>, FluidError> {
        let id = self
            .mesh
            .require_part(part)
            .map_err(FluidError::InvalidMesh)?;
        let phi = self.potential().ok_or(FluidError::InvalidParameter {
            field: "electric",
            message: "no potential: switch an electric effect on and call solve_potential".into(),
        })?;
        let a = self.params.length_scale;
        Ok(
            tangential_gradient_on_part(&self.mesh, &self.coords, phi, id)
                .into_iter()
                .map(|(k, g)| (k, [-g[0] / a, -g[1] / a]))
                .collect(),
        )
    }

    /// Element and reference coordinates of `point` (m) in the current mesh; None
    /// when the point is outside every element (outside measure > 1e-10, no
    /// extrapolation) or not finite. The locator is cached per geometry version.
    fn located(&mut self, point: [f64; 2]) -> Option<Location> {
        let version = self.geometry_version;
        if self.locator.as_ref().map(|l| l.0) != Some(version) {
            self.locator = None;
        }
        let mesh = &self.mesh;
        let (_, loc) = self
            .locator
            .get_or_insert_with(|| (version, PointLocator::new(mesh, &mesh.nodes)));
        loc.locate_inside(mesh, &mesh.nodes, point)
    }

    /// P1 pressure (Pa) at a point (m); None outside the mesh.
    pub fn pressure_at(&mut self, point: [f64; 2]) -> Option<f64> {
        let l = self.located(point)?;
        let el = self.mesh.elements[l.element];
        let b = fem_kernel::element::p1_values(l.xi);
        let s = self.params.stress_scale();
        Some(
            (0..3)
                .map(|k| b[k] * self.solution[self.dofs.pressure(el[k])])
                .sum::<f64>()
                * s,
        )
    }

    /// P2 velocity (m/s) at a point (m); None outside the mesh.
    pub fn velocity_at(&mut self, point: [f64; 2]) -> Option<[f64; 2]> {
        let l = self.located(point)?;
        let el = self.mesh.elements[l.element];
        let b = fem_kernel::element::p2_values(l.xi);
        let u = self.params.velocity_scale;
        let mut v = [0.0; 2];
        for k in 0..6 {
            v[0] += b[k] * self.solution[2 * el[k]];
            v[1] += b[k] * self.solution[2 * el[k] + 1];
        }
        Some([v[0] * u, v[1] * u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fem_kernel::meshgen::structured::rectangle;

    /// The seed channel with every effect the flow path has (electric + DEP +
    /// electroosmosis + inertia) on `mesh` with interface `iface`, and `options`.
    fn electric_seed_solver(
        mesh: &TriMesh,
        iface: &[usize],
        options: FluidSolverOptions,
    ) -> FluidSolver {
        FluidSolver::new(
            mesh.clone(),
            iface.to_vec(),
            FluidParams::seed_water(),
            FluidEffects {
                electric: true,
                dep: true,
                electroosmosis: true,
                fluid_inertia: true,
                ..Default::default()
            },
            FlowBoundaryConditions::seed_channel(),
            Some(ElectricBoundaryConditions::inlet_outlet(1.0)),
            options,
        )
        .unwrap()
    }

    /// The held factor (`held_factor_iterations`): a second geometry of a window, moved
    /// by a shift of ~1e-3 from the first, is solved with the first geometry's LDLᵀ as
    /// GMRES preconditioner, to the answer of a factorisation of it (forces, velocity and
    /// pressure within 1e-9 of their scale); every window factorises its first geometry
    /// (`accept_step`), and a geometry moved beyond `held_factor_max_shift` (0.02 here) is
    /// factorised.
    #[test]
    fn held_factor_solves_a_moved_geometry_as_a_factorisation() {
        let (mesh, iface) = crate::bench::seed_mesh(2.0).unwrap();
        let build = |held: usize| {
            electric_seed_solver(
                &mesh,
                &iface,
                FluidSolverOptions {
                    held_factor_iterations: held,
                    held_factor_max_shift: 0.02,
                    ..Default::default()
                },
            )
        };
        let mut solvers = [build(0), build(8)];
        let dt = 1e-4;
        let n_if = iface.len();
        // A smooth displacement, zero on the channel walls: `amp` of the channel height.
        let moved = |amp: f64| -> Vec<[f64; 2]> {
            mesh.nodes
                .iter()
                .map(|p| {
                    let w = ((p[0] / 50e-6) * std::f64::consts::FRAC_PI_2).cos().abs()
                        * ((p[1] / 25e-6) * std::f64::consts::FRAC_PI_2).cos().abs();
                    [p[0] + amp * 50e-6 * w, p[1]]
                })
                .collect()
        };
        let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // (first geometry, second geometry) per window; the last second one is far.
        let windows = [(1e-4, 1.2e-4), (2e-4, 2.1e-4), (3e-4, 3e-2)];
        for (w, &(a, b)) in windows.iter().enumerate() {
            let mut results = Vec::new();
            for s in solvers.iter_mut() {
                let mut out = Vec::new();
                for (pass, amp) in [a, b].into_iter().enumerate() {
                    let x = moved(amp);
                    let v = vec![[0.0; 2]; x.len()];
                    s.set_mesh_motion(&x, &v).unwrap();
                    s.prepare(dt).unwrap();
                    for it in 0..2 {
                        let vi = vec![[1e-4 * (1.0 + (pass + it) as f64), -2e-5]; n_if];
                        let f = s.solve_flow(dt, &vi).unwrap();
                        let flat = |t: &[[f64; 2]]| t.iter().flatten().copied().collect::<Vec<_>>();
                        let vel = s.velocity();
                        out.push([flat(&f.hydrodynamic), flat(&vel), s.pressure()]);
                    }
                }
                s.accept_step();
                results.push(out);
            }
            for (r, h) in results[0].iter().zip(&results[1]) {
                for (what, (x, y)) in ["forces", "velocity", "pressure"]
                    .iter()
                    .zip(r.iter().zip(h))
                {
                    let diff = x
                        .iter()
                        .zip(y)
                        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                    assert!(
                        diff <= 1e-9 * scale(x),
                        "window {w} {what}: {diff:e} of {:e}",
                        scale(x)
                    );
                }
            }
            let (t0, t1) = (solvers[0].timings(), solvers[1].timings());
            // Reference: two factorisations per window. Held: one for the first two
            // windows, two for the last (its second geometry is too far).
            assert_eq!(t0.n_factorizations, 2 * (w + 1), "window {w}");
            assert_eq!(
                t1.n_factorizations,
                (w + 1) + usize::from(w == 2),
                "window {w}"
            );
            assert_eq!(t1.n_held_factor_solves, 2 * (w + 1).min(2), "window {w}");
            assert_eq!(t1.n_held_factor_fallbacks, 0);
            assert_eq!(t0.n_held_factor_solves, 0);
        }
    }

    /// `prepare` (potential and Stokes factorisation, on two threads with
    /// `overlap_potential`, or one after the other; and with the Stokes analysis started
    /// in the background at set-up, `analyse_in_background`) followed by `solve_flow`
    /// gives the same bits as `solve_flow` alone, over two windows of a moving mesh with two
    /// interface velocities each (electric + DEP + electroosmosis + inertia: the potential
    /// feeds the slip and the forces, the mesh velocity the explicit ALE term).
    #[test]
    fn prepare_overlapped_or_not_gives_solve_flow_bits() {
        let (mesh, iface) = crate::bench::seed_mesh(2.0).unwrap();
        let build = |overlap: bool, background: bool| {
            electric_seed_solver(
                &mesh,
                &iface,
                FluidSolverOptions {
                    overlap_potential: overlap,
                    analyse_in_background: background,
                    ..Default::default()
                },
            )
        };
        let mut solvers = [
            build(false, false),
            build(false, false),
            build(true, false),
            build(true, true),
        ];
        let dt = 1e-4;
        let n_if = iface.len();
        for w in 0..2 {
            let shift = 1e-8 * (w + 1) as f64;
            let x: Vec<[f64; 2]> = mesh.nodes.iter().map(|p| [p[0] + shift, p[1]]).collect();
            let v = vec![[shift / dt, 0.0]; x.len()];
            let mut results = Vec::new();
            for (k, s) in solvers.iter_mut().enumerate() {
                s.set_mesh_motion(&x, &v).unwrap();
                if k > 0 {
                    s.prepare(dt).unwrap();
                }
                let mut out = Vec::new();
                for it in 0..2 {
                    let vi = vec![[1e-4 * (1.0 + it as f64), -2e-5]; n_if];
                    let f = s.solve_flow(dt, &vi).unwrap();
                    out.push((f.hydrodynamic, f.electric, s.velocity(), s.pressure()));
                }
                s.accept_step();
                results.push(out);
            }
            assert!(solvers[1].timings().n_factorizations == solvers[0].timings().n_factorizations);
            assert_eq!(
                results[0], results[1],
                "prepare then solve_flow, window {w}"
            );
            assert_eq!(results[0], results[2], "prepare on two threads, window {w}");
            assert_eq!(
                results[0], results[3],
                "analysis in the background, window {w}"
            );
            assert_eq!(solvers[3].stokes_solver_timings().n_symbolic, 1);
        }
    }

    /// Navier–Stokes with the held factor (default) against the reference path that
    /// refactorises the Picard/Newton matrix at every iteration, on the seed channel +
    /// capsule (coarse mesh), three windows of a moving (translating) mesh with three
    /// interface velocities each, as coupling iterations would pose them: at the seed's
    /// Re = 3.5e-4 and at Re = 20 (where the Stokes factor no longer contracts enough and
    /// the LU is held). Both converge to the nonlinear tolerance 1e-10 on the update, so
    /// velocity and nodal forces agree to 1e-8 relative; at Re = 3.5e-4 the default path
    /// factorises only the Stokes LDLᵀ, once per window.
    #[test]
    fn navier_stokes_held_factor_matches_refactorised_newton() {
        for re_target in [None, Some(20.0)] {
            let (mesh, iface) = crate::bench::seed_mesh(2.0).unwrap();
            let mut params = FluidParams::seed_water();
            if let Some(re) = re_target {
                params.density *= re / params.reynolds();
            }
            let effects = FluidEffects {
                fluid_inertia: true,
                convection: true,
                ..Default::default()
            };
            let build = |reuse: bool| {
                FluidSolver::new(
                    mesh.clone(),
                    iface.clone(),
                    params.clone(),
                    effects,
                    FlowBoundaryConditions::seed_channel(),
                    None,
                    FluidSolverOptions {
                        reuse_nonlinear_factor: reuse,
                        ..Default::default()
                    },
                )
                .unwrap()
            };
            let (mut held, mut reference) = (build(true), build(false));
            let u0 = params.velocity_scale;
            let dt = 2e-4;
            let n_if = iface.len();
            let mut x = mesh.nodes.clone();
            for window in 0..3 {
                let shift = 0.02e-6 * (window + 1) as f64;
                x.iter_mut().for_each(|p| p[0] += shift);
                let w = vec![[shift / dt, 0.0]; x.len()];
                for s in [&mut held, &mut reference] {
                    s.set_mesh_motion(&x, &w).unwrap();
                }
                for it in 0..3 {
                    let v: Vec<[f64; 2]> = (0..n_if)
                        .map(|k| {
                            let a = 0.3 * (k as f64) / n_if as f64 + 0.1 * it as f64;
                            [u0 * (1.0 + 0.2 * a.sin()), u0 * 0.3 * a.cos()]
                        })
                        .collect();
                    let fh = held.solve_flow(dt, &v).unwrap();
                    let fr = reference.solve_flow(dt, &v).unwrap();
                    let (uh, ur) = (held.velocity(), reference.velocity());
                    let num: f64 = uh
                        .iter()
                        .zip(&ur)
                        .map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
                        .sum();
                    let den: f64 = ur.iter().map(|b| b[0] * b[0] + b[1] * b[1]).sum();
                    let du = (num / den).sqrt();
                    assert!(
                        du < 1e-8,
                        "Re {re_target:?} window {window} it {it}: velocity {du:e}"
                    );
                    let (gh, gr) = (fh.total(), fr.total());
                    let fmax = gr.iter().map(|f| f[0].hypot(f[1])).fold(0.0, f64::max);
                    let df = gh
                        .iter()
                        .zip(&gr)
                        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                        .fold(0.0, f64::max);
                    assert!(
                        df < 1e-8 * fmax,
                        "Re {re_target:?} window {window} it {it}: forces {df:e} of {fmax:e}"
                    );
                }
                held.accept_step();
                reference.accept_step();
            }
            let (th, tr) = (held.timings(), reference.timings());
            assert!(th.n_held_factor_iterations > 0);
            assert!(
                th.n_factorizations < tr.n_factorizations,
                "{th:?} vs {tr:?}"
            );
            if re_target.is_none() {
                assert_eq!(th.n_factorizations, 3, "one Stokes LDLᵀ per window: {th:?}");
            }
        }
    }

    /// Poiseuille flow u = 4U y(H−y)/H², p = 8μU(L−x)/H² lies in P2–P1, so point
    /// evaluation at arbitrary points must return it to round-off; points outside
    /// the channel give None (no extrapolation); after the mesh is translated the
    /// cached locator is rebuilt (the same field is found at the shifted points).
    #[test]
    fn point_evaluation_inside_outside_and_after_mesh_motion() {
        let (l, h, umax, mu) = (4e-6, 1e-6, 1e-4, 1e-3);
        let mut mesh = rectangle([0.0, 0.0], l, h, 8, 4).unwrap();
        for (old, new) in [
            ("left", "inlet"),
            ("right", "outlet"),
            ("bottom", "wall_bottom"),
            ("top", "wall_top"),
        ] {
            let k = mesh.part_id(old).unwrap();
            mesh.parts[k] = new.to_string();
        }
        let bc = FlowBoundaryConditions::default()
            .with(
                "inlet",
                FluidBoundaryKind::Inflow(InflowProfile::Parabolic { max_velocity: umax }),
            )
            .with("outlet", FluidBoundaryKind::NormalFlow { pressure: 0.0 })
            .with("wall_bottom", FluidBoundaryKind::Wall)
            .with("wall_top", FluidBoundaryKind::Wall);
        let params = FluidParams {
            density: 1000.0,
            viscosity: mu,
            permittivity: 7.08e-10,
            zeta_particle: 0.0,
            zeta_wall: 0.0,
            length_scale: 1e-6,
            velocity_scale: umax,
        };
        let effects = FluidEffects {
            pressure_flow: true,
            ..Default::default()
        };
        let mut s = FluidSolver::new(
            mesh.clone(),
            vec![],
            params,
            effects,
            bc,
            None,
            Default::default(),
        )
        .unwrap();
        s.solve_flow(1e-3, &[]).unwrap();
        let grad = 8.0 * mu * umax / (h * h);
        let exact_u = |x: [f64; 2]| 4.0 * umax * x[1] * (h - x[1]) / (h * h);
        let exact_p = |x: [f64; 2]| grad * (l - x[0]);
        let probes: Vec<[f64; 2]> = (0..40)
            .map(|k| {
                let k = k as f64;
                [l * ((k * 0.618034) % 1.0), h * ((k * 0.414214) % 1.0)]
            })
            .chain([[l, 0.5 * h], [0.5 * l, h], [0.0, 0.0]]) // on the boundary
            .collect();
        for &p in &probes {
            let v = s.velocity_at(p).expect("inside");
            let pr = s.pressure_at(p).expect("inside");
            assert!((v[0] - exact_u(p)).abs() < 1e-9 * umax, "u at {p:?}");
            assert!(v[1].abs() < 1e-9 * umax, "v at {p:?}");
            assert!((pr - exact_p(p)).abs() < 1e-9 * grad * l, "p at {p:?}");
        }
        for p in [[-1e-8, 0.5 * h], [0.5 * l, h * 1.001], [2.0 * l, 3.0 * h]] {
            assert!(s.velocity_at(p).is_none(), "{p:?} is outside");
            assert!(s.pressure_at(p).is_none(), "{p:?} is outside");
        }
        assert!(s.pressure_at([f64::NAN, 0.0]).is_none());
        // Translate the mesh by dx (the solution vector is unchanged).
        let dx = 0.3 * l;
        let moved: Vec<[f64; 2]> = mesh.nodes.iter().map(|x| [x[0] + dx, x[1]]).collect();
        let w = vec![[0.0; 2]; moved.len()];
        s.set_mesh_motion(&moved, &w).unwrap();
        for &p in &probes {
            let q = [p[0] + dx, p[1]];
            let v = s.velocity_at(q).expect("inside the moved mesh");
            assert!((v[0] - exact_u(p)).abs() < 1e-9 * umax, "u at {q:?}");
            assert!((s.pressure_at(q).unwrap() - exact_p(p)).abs() < 1e-9 * grad * l);
        }
        assert!(
            s.velocity_at([0.5 * dx, 0.5 * h]).is_none(),
            "left of the moved mesh"
        );
    }
}
