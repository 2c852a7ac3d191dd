//! Finite-strain solid on P2 triangles: total Lagrangian, plane strain, Newton
//! with the consistent tangent and a backtracking line search.
//!
//! # Weak form (seed eqs. 9–12, docs/model.md §6)
//!
//! Unknowns: displacement `u` (P2, every node) and, for mixed laws, pressure
//! `p` (P1, every vertex). With `P(F)` the law's first Piola–Kirchhoff stress
//! ([`crate::material`]) and `cof F = J F⁻ᵀ`:
//!
//! ```text
//! R_u(v) = ∫ ρ ü·v dX + ∫ (P(F) − p cof F) : ∇v dX − ∫ ρ g·v dX − ∫_Γt t·v dS − Σ_k f_k·v(X_k) = 0
//! R_p(q) = −∫ q (J − 1 + p/κ) dX = 0              (1/κ = 0 when incompressible)
//! ```
//!
//! The Newton matrix is symmetric:
//! `[[K_uu, K_upᵀ], [K_up, −C]]`, `K_uu = ∫ ∇v:(A − p ∂cof/∂F):∇δu + c_m ∫ ρ v·δu`,
//! `K_up = −∫ q cof F : ∇δu`, `C = ∫ q δp / κ`; it is factorised by the kernel's
//! sign-regularised LDLᵀ (+1 on displacement, −1 on pressure dofs).
//!
//! # Time integration
//!
//! [`crate::kinematics`]: BDF2 on the first-order form (default), Newmark average
//! acceleration, or quasi-static; every one makes `v` and `a` affine in the end-of-step
//! displacement, so the residual above is evaluated at `t_{n+1}` with `ü = a(u)` and the
//! tangent's mass coefficient is `∂a/∂u`. The pressure (a Lagrange multiplier) and the
//! constraint are taken at `t_{n+1}`, so `J = 1` holds at every accepted step. A quasi-static
//! free body (no supports) is singular on its rigid modes unless the Robin–Neumann interface
//! damping holds them (`solve_step_robin`), so only that is accepted.
//!
//! # Newton iterations and factor reuse
//!
//! Line-search trials assemble residuals only; the tangent is assembled where it
//! is factorised. The factors of the last tangent are kept (with its mass
//! coefficient and α_f) and the next solve — typically the next coupling iteration
//! of the same window, restored to the same accepted state with slightly different
//! interface forces — first takes chord steps `K_old δ = −r`, each kept only if it
//! cuts `|r|` at least 4-fold; otherwise a fresh tangent is factorised at that
//! point. A chord step that cuts |r| by less than 10× while more than 3 further steps at
//! that rate would be needed also ends the chord sequence (factors of a tangent from
//! windows ago contract too slowly to beat one fresh factorisation). With the interface
//! damping of a Robin–Neumann coupling (`solve_step_robin`) the held factors remember
//! which damping their tangent contained and are only reused with that one. When the
//! sign-regularised LDLᵀ fails or its refined solve stays inaccurate (an indefinite
//! tangent), the tangent is refactorised with LU. What this saves, measured: the
//! "Performance notes" of `docs/architecture.md`; the behaviour: `tests/chord.rs`.
//!
//! # Scaling
//!
//! Internally lengths are divided by `L` (largest extent of the reference mesh)
//! and stresses by `S` (the law's reference modulus); residuals are forces per
//! unit depth divided by `S·L`. Time stays in seconds, so the nondimensional
//! density is `ρ L²/S` (s²). Every public quantity is SI.

use crate::config::SolidConfig;
use crate::kinematics::{HistoryRef, TimeIntegration};
use crate::material::{cofactor, Mat2, Material, Tangent, Volumetric, COFACTOR_DERIVATIVE};
use crate::participant::{InterfaceKinematics, ParticleModel, SolidError};
use fem_kernel::element::{EdgeSample, P2Element};
use fem_kernel::linsolve::{LinearSolver, Parallelism, SparseSolver};
use fem_kernel::mesh::TriMesh;
use fem_kernel::quadrature::LineQuadrature;
use fem_kernel::sparse::{CscMatrix, ScatterMap, SparsityPattern};
use std::sync::Arc;
use std::time::Instant;
use tracing::{debug, info};

pub(crate) mod state;

/// Statistics of the last `solve_step` (or `solve_static`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Newton iterations (matrix factorisations).
    pub iterations: usize,
    /// Nondimensional residual norm before each iteration and at convergence.
    pub residuals: Vec<f64>,
    /// Line-search step lengths taken.
    pub step_lengths: Vec<f64>,
    /// Wall time (s) in assembly (residual + tangent), factorisation, and solves.
    pub assembly_seconds: f64,
    pub factor_seconds: f64,
    pub solve_seconds: f64,
    /// Newton iterations whose tangent was solved by the LU fallback because the
    /// sign-regularised LDLᵀ failed or was inaccurate.
    pub lu_fallbacks: usize,
    /// Chord (modified-Newton) steps taken with the factors of an earlier tangent.
    pub chord_steps: usize,
}

#[derive(Clone, Debug)]
struct State {
    time: f64,
    /// Displacement (nondimensional), 2 per node, interleaved.
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Pressure (nondimensional) per vertex (empty if not mixed).
    p: Vec<f64>,
    /// Total external load vector (nondimensional) at this state.
    ext: Vec<f64>,
    /// An initial state (construction, `set_state`, after `solve_static`): its load
    /// is taken equal to the first step's load and (Newmark) its acceleration made consistent.
    initial: bool,
    /// Previous level `uₙ₋₁`, `vₙ₋₁` (nondimensional; empty at an initial state), the step
    /// (s) that led here and the steps taken since the initial state: the BDF history.
    u_prev: Vec<f64>,
    v_prev: Vec<f64>,
    dt_prev: f64,
    steps: usize,
}

impl State {
    fn history(&self) -> HistoryRef<'_> {
        HistoryRef {
            u: &self.u,
            v: &self.v,
            a: &self.a,
            u_prev: &self.u_prev,
            v_prev: &self.v_prev,
            dt_prev: self.dt_prev,
            steps: self.steps,
        }
    }

    /// Forget the BDF history: this state becomes an initial one.
    fn restart(&mut self) {
        self.initial = true;
        self.u_prev.clear();
        self.v_prev.clear();
        self.dt_prev = 0.0;
        self.steps = 0;
    }
}

/// The Newton tangent whose factors the linear solvers hold: `matrix` is that tangent
/// (after the Dirichlet elimination) until the next factorisation.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeldFactors {
    /// The LU fallback holds them (else the signed LDLᵀ).
    lu: bool,
    /// Mass coefficient and α_f of the tangent: chord steps are only taken with the
    /// factors of the same integrator and step length.
    c_mass: f64,
    af: f64,
    /// Version of the interface damping in the tangent (`None`: undamped tangent).
    damping: Option<u64>,
}

/// How one assembly pass weights its terms.
struct Mode<'a> {
    /// Accepted displacement `u_n` for the α_f interpolation.
    u_n: &'a [f64],
    /// α_f (0 for quasi-static and Newmark).
    af: f64,
    /// Acceleration at `t_{n+1−α_m}` per u dof, if inertia is on.
    a_alpha: Option<&'a [f64]>,
    /// Coefficient of the mass matrix in the tangent.
    c_mass: f64,
    /// Assemble only mass and constraint blocks (initial acceleration).
    mass_only: bool,
}

/// The P2(–P1) finite-strain solid participant (neo-Hookean, SVK, linear).
pub struct HyperelasticSolid {
    mesh: TriMesh,
    material: Box<dyn Material>,
    config: SolidConfig,
    inv_bulk_nd: f64,
    mixed: bool,
    length_scale: f64,
    stress_scale: f64,
    density_nd: f64,
    integrator: TimeIntegration,
    /// No supports remove the rigid-body motions (a free-floating body).
    free: bool,
    interface_nodes: Vec<usize>,
    n_u: usize,
    n_dof: usize,
    n_q: usize,
    q_n: Vec<[f64; 6]>,
    q_l: Vec<[f64; 3]>,
    el_dn: Vec<[[f64; 2]; 6]>,
    el_jxw: Vec<f64>,
    el_dofs: Vec<Vec<usize>>,
    scatter: ScatterMap,
    matrix: CscMatrix,
    linear: SparseSolver,
    lu_fallback: SparseSolver,
    /// Which factorisation of `matrix` the solvers hold (Newton tangents only), for chord
    /// (modified-Newton) steps in later solves.
    factors: Option<HeldFactors>,
    fixed: Vec<bool>,
    dead_load: Vec<f64>,
    load_factor: f64,
    accepted: State,
    trial: State,
    saved: State,
    trial_is_guess: bool,
    /// Step length (s) and displacement / pressure increments of the last accepted step,
    /// for the predictor of the next step's first solve.
    last_increment: Option<(f64, Vec<f64>, Vec<f64>)>,
    stats: StepStats,
    /// Robin–Neumann interface damping: (u dof, α / S (s, nondimensional)) per interface dof.
    damping: Vec<(usize, f64)>,
    /// Bumped whenever `damping` changes (held factors remember which one they contain).
    damping_version: u64,
}

fn cfg(msg: impl Into<String>) -> SolidError {
    SolidError::Config(msg.into())
}

impl HyperelasticSolid {
    /// Build from a reference mesh (m), the interface node list (solid node
    /// indices in interface order; may be empty) and a configuration whose
    /// material is not `Rigid`.
    pub fn new(
        mesh: TriMesh,
        interface_nodes: Vec<usize>,
        config: SolidConfig,
    ) -> Result<Self, SolidError> {
        mesh.validate().map_err(|e| cfg(format!("mesh: {e}")))?;
        if mesh.n_elements() == 0 {
            return Err(cfg("mesh: the solid mesh has no elements"));
        }
        let material = config.material.law().map_err(cfg)?.ok_or_else(|| {
            cfg("material: Rigid is served by RigidBody, not HyperelasticSolid (use build_solid)")
        })?;
        let integrator = config.time_integration;
        if integrator.is_dynamic() && !(config.density.is_finite() && config.density > 0.0) {
            return Err(cfg(format!(
                "density: a dynamic solid needs a positive density (kg/m³), got {}",
                config.density
            )));
        }
        if config.gravity.iter().any(|g| !g.is_finite()) {
            return Err(cfg("gravity: must be finite (m/s²)"));
        }
        for &k in &interface_nodes {
            if k >= mesh.n_nodes() {
                return Err(cfg(format!(
                    "interface_nodes: node {k} is out of range (mesh has {} nodes)",
                    mesh.n_nodes()
                )));
            }
        }
        let n_nodes = mesh.n_nodes();
        let n_u = 2 * n_nodes;
        let mut fixed = vec![false; n_u];
        for s in &config.supports {
            let part = mesh
                .require_part(&s.part)
                .map_err(|e| cfg(format!("supports: {e}")))?;
            for k in mesh.part_nodes(part) {
                fixed[2 * k] |= s.fix_x;
                fixed[2 * k + 1] |= s.fix_y;
            }
        }
        let n_fixed = fixed.iter().filter(|&&f| f).count();
        let fixes_x = fixed.iter().step_by(2).any(|&f| f);
        let fixes_y = fixed.iter().skip(1).step_by(2).any(|&f| f);
        // Checked at `solve_step`: a quasi-static free body is well posed only under the
        // Robin–Neumann interface damping.
        let free = n_fixed < 3 || !fixes_x || !fixes_y;
        let volumetric = material.volumetric();
        let mixed = volumetric != Volumetric::Displacement;
        let n_vertices = mesh.n_vertices;
        let n_p = if mixed { n_vertices } else { 0 };
        let n_dof = n_u + n_p;
        fixed.resize(n_dof, false);

        // Scales.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for x in &mesh.nodes {
            for c in 0..2 {
                lo[c] = lo[c].min(x[c]);
                hi[c] = hi[c].max(x[c]);
            }
        }
        let length_scale = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if !(length_scale.is_finite() && length_scale > 0.0) {
            return Err(cfg("mesh: node coordinates are degenerate or not finite"));
        }
        let stress_scale = material.reference_modulus();
        let inv_bulk_nd = match volumetric {
            Volumetric::Penalty { bulk_modulus } => stress_scale / bulk_modulus,
            _ => 0.0,
        };
        let density_nd = config.density * length_scale * length_scale / stress_scale;

        // Tabulate the reference geometry (nondimensional coordinates).
        let deg = config.quadrature_degree.clamp(2, 8);
        let mut el = P2Element::new(deg);
        let n_q = el.n_q();
        let mut el_dn = Vec::with_capacity(mesh.n_elements() * n_q);
        let mut el_jxw = Vec::with_capacity(mesh.n_elements() * n_q);
        for e in 0..mesh.n_elements() {
            let mut c = mesh.element_coords(e);
            for x in c.iter_mut() {
                x[0] /= length_scale;
                x[1] /= length_scale;
            }
            let min_det = el.reinit(&c);
            if min_det <= 0.0 {
                return Err(cfg(format!(
                    "mesh: element {e} is inverted or degenerate in the reference configuration"
                )));
            }
            el_dn.extend_from_slice(&el.dn);
            el_jxw.extend_from_slice(&el.jxw);
        }
        let q_n = el.n.clone();
        let q_l = el.l.clone();
        let el_dofs: Vec<Vec<usize>> = mesh
            .elements
            .iter()
            .map(|c| {
                let mut d: Vec<usize> = c.iter().flat_map(|&k| [2 * k, 2 * k + 1]).collect();
                if mixed {
                    d.extend(c[..3].iter().map(|&v| n_u + v));
                }
                d
            })
            .collect();
        let pattern = Arc::new(SparsityPattern::from_cliques(
            n_dof,
            el_dofs.iter().map(|d| d.as_slice()),
        ));
        let scatter = pattern.scatter_map(el_dofs.iter().map(|d| d.as_slice()));
        let matrix = CscMatrix::zeros(pattern);
        let linear = if mixed {
            let signs: Vec<i8> = (0..n_dof).map(|i| if i < n_u { 1 } else { -1 }).collect();
            SparseSolver::signed_ldlt(signs, Parallelism::Sequential)
        } else {
            SparseSolver::signed_ldlt(vec![1; n_dof], Parallelism::Sequential)
        };

        let state = State {
            time: 0.0,
            u: vec![0.0; n_u],
            v: vec![0.0; n_u],
            a: vec![0.0; n_u],
            p: vec![0.0; n_p],
            ext: vec![0.0; n_u],
            initial: true,
            u_prev: Vec::new(),
            v_prev: Vec::new(),
            dt_prev: 0.0,
            steps: 0,
        };
        let mut solid = HyperelasticSolid {
            material,
            inv_bulk_nd,
            mixed,
            length_scale,
            stress_scale,
            density_nd,
            integrator,
            free,
            interface_nodes,
            n_u,
            n_dof,
            n_q,
            q_n,
            q_l,
            el_dn,
            el_jxw,
            el_dofs,
            scatter,
            matrix,
            linear,
            lu_fallback: SparseSolver::lu(Parallelism::Sequential),
            factors: None,
            fixed,
            dead_load: vec![0.0; n_u],
            load_factor: 1.0,
            accepted: state.clone(),
            trial: state.clone(),
            saved: state,
            trial_is_guess: false,
            last_increment: None,
            stats: StepStats::default(),
            damping: Vec::new(),
            damping_version: 0,
            mesh,
            config,
        };
        solid.dead_load = solid.assemble_dead_load()?;
        solid.accepted.ext = solid.dead_load.clone();
        solid.trial.ext = solid.dead_load.clone();
        solid.saved.ext = solid.dead_load.clone();
        info!(
            model = solid.material.name(),
            nodes = n_nodes,
            elements = solid.mesh.n_elements(),
            dofs = n_dof,
            length_scale,
            stress_scale,
            "solid solver ready"
        );
        Ok(solid)
    }

    /// Body force and edge tractions (nondimensional, at load factor 1).
    fn assemble_dead_load(&self) -> Result<Vec<f64>, SolidError> {
        let (l, s) = (self.length_scale, self.stress_scale);
        let mut f = vec![0.0; self.n_u];
        let g = self.config.gravity;
        if g != [0.0, 0.0] {
            let b = [
                self.config.density * g[0] * l / s,
                self.config.density * g[1] * l / s,
            ];
            for (e, c) in self.mesh.elements.iter().enumerate() {
                for q in 0..self.n_q {
                    let w = self.el_jxw[e * self.n_q + q];
                    for a in 0..6 {
                        let nw = self.q_n[q][a] * w;
                        f[2 * c[a]] += nw * b[0];
                        f[2 * c[a] + 1] += nw * b[1];
                    }
                }
            }
        }
        let rule = LineQuadrature::gauss(3);
        for t in &self.config.tractions {
            if t.traction.iter().any(|v| !v.is_finite()) {
                return Err(cfg(format!(
                    "tractions: traction on '{}' must be finite (Pa)",
                    t.part
                )));
            }
            let part = self
                .mesh
                .require_part(&t.part)
                .map_err(|e| cfg(format!("tractions: {e}")))?;
            let tn = [t.traction[0] / s, t.traction[1] / s];
            for edge in self.mesh.part_edges(part) {
                let xs = edge.nodes.map(|k| {
                    let x = self.mesh.nodes[k];
                    [x[0] / l, x[1] / l]
                });
                let smp = EdgeSample::new(xs, &rule);
                for (qn, w) in smp.n.iter().zip(&smp.jxw) {
                    for (a, &k) in edge.nodes.iter().enumerate() {
                        f[2 * k] += qn[a] * w * tn[0];
                        f[2 * k + 1] += qn[a] * w * tn[1];
                    }
                }
            }
        }
        Ok(f)
    }

    /// Scale the body force and edge tractions (e.g. load stepping), default 1.
    pub fn set_load_factor(&mut self, factor: f64) {
        self.load_factor = factor;
    }

    /// The reference mesh (m).
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The constitutive law.
    pub fn material(&self) -> &dyn Material {
        &*self.material
    }

    /// Statistics (residual history, timings) of the last solve.
    pub fn last_step_stats(&self) -> &StepStats {
        &self.stats
    }

    /// Sizes of the Newton matrix factorisation (dimension, matrix and factor
    /// entries, scratch), zeros before the first solve.
    pub fn factor_footprint(&self) -> fem_kernel::linsolve::FactorFootprint {
        self.linear.footprint()
    }

    /// Number of unknowns (displacement + pressure).
    pub fn n_dofs(&self) -> usize {
        self.n_dof
    }

    /// Set the accepted state: displacement (m) and velocity (m/s) of every node;
    /// pressure reset to zero, acceleration recomputed on the next dynamic step.
    pub fn set_state(
        &mut self,
        displacement: &[[f64; 2]],
        velocity: &[[f64; 2]],
    ) -> Result<(), SolidError> {
        let n = self.mesh.n_nodes();
        if displacement.len() != n || velocity.len() != n {
            return Err(cfg(format!(
                "set_state: displacement and velocity need one entry per node ({n}), got {} and {}",
                displacement.len(),
                velocity.len()
            )));
        }
        let l = self.length_scale;
        for k in 0..n {
            for c in 0..2 {
                let (d, v) = (displacement[k][c], velocity[k][c]);
                if !(d.is_finite() && v.is_finite()) {
                    return Err(SolidError::NonFinite(format!("set_state: node {k}")));
                }
                self.accepted.u[2 * k + c] = d / l;
                self.accepted.v[2 * k + c] = v / l;
                self.accepted.a[2 * k + c] = 0.0;
            }
        }
        self.accepted.p.iter_mut().for_each(|p| *p = 0.0);
        self.accepted.restart();
        self.trial = self.accepted.clone();
        self.trial_is_guess = false;
        self.last_increment = None;
        Ok(())
    }

    /// The element with the smallest exact `det J` of its deformed P2 map, relative to its
    /// reference scale, and how many elements are folded: `(element, min det J / (2 ·
    /// |reference corner area|), n_folded)` for the displacement `u` (nondimensional).
    /// The relative value is 1 for an undeformed straight element, ≤ 0 folded.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as folded
    fn worst_deformed_element(&self, u: &[f64]) -> (usize, f64, usize) {
        let inv_l = 1.0 / self.length_scale;
        let mut worst = (0, f64::INFINITY);
        let mut n_folded = 0;
        for (e, c) in self.mesh.elements.iter().enumerate() {
            let x: [[f64; 2]; 6] = std::array::from_fn(|a| {
                let k = c[a];
                [
                    self.mesh.nodes[k][0] * inv_l + u[2 * k],
                    self.mesh.nodes[k][1] * inv_l + u[2 * k + 1],
                ]
            });
            let x0: [[f64; 2]; 3] = std::array::from_fn(|a| {
                let k = c[a];
                [self.mesh.nodes[k][0] * inv_l, self.mesh.nodes[k][1] * inv_l]
            });
            let scale = 2.0 * fem_kernel::quality::signed_area(&x0).abs();
            // The Bernstein bound proves most elements valid cheaply; the exact minimum
            // decides for the rest (the bound is conservative on curved elements).
            let bound = fem_kernel::quality::min_det_j_bound(&x);
            let m = if bound > 0.0 && worst.1 <= bound / scale {
                bound
            } else {
                p2_min_det_j_exact(&x)
            };
            if !(m > 0.0) {
                n_folded += 1;
            }
            let rel = m / scale;
            if !(rel >= worst.1) {
                worst = (e, rel);
            }
        }
        (worst.0, worst.1, n_folded)
    }

    /// `Err(SolidError::Inverted)` naming the worst element when any element of the
    /// deformed configuration `u` (nondimensional) has `det J ≤ 0` somewhere.
    fn check_deformed_elements(&self, u: &[f64]) -> Result<(), SolidError> {
        let (e, rel, n_folded) = self.worst_deformed_element(u);
        if n_folded == 0 {
            return Ok(());
        }
        let c = self.mesh.elements[e];
        let x = self.mesh.nodes[c[0]];
        Err(SolidError::Inverted(format!(
            "the converged state of the step from t = {:.6e} s folds {n_folded} element(s); worst: element {e} \
             (corner node {} at reference ({:.4e}, {:.4e}) m), min det J of its deformed P2 map = \
             {rel:.3} of its reference scale (≤ 0: inverted between quadrature points); reduce \
             the time step, or refine / smooth the particle mesh",
            self.accepted.time,
            c[0],
            x[0],
            x[1]
        )))
    }

    /// Smallest relative `det J` of the deformed P2 elements in the current (trial)
    /// state: `(element, min det J / (2 · |reference corner area|))`, exact minimum
    /// over each element (1 for an undeformed straight element, ≤ 0 folded). For
    /// monitoring how close the particle mesh is to folding.
    pub fn min_relative_det_j(&self) -> (usize, f64) {
        let (e, rel, _) = self.worst_deformed_element(&self.trial.u);
        (e, rel)
    }

    /// One assembly pass: internal + inertial residual (without external load) and,
    /// if `want_matrix`, the tangent into `self.matrix`. Returns the residual and
    /// the minimum `det F` over quadrature points.
    fn assemble(
        &mut self,
        u: &[f64],
        p: &[f64],
        mode: &Mode,
        want_matrix: bool,
    ) -> (Vec<f64>, f64) {
        let mut r = vec![0.0; self.n_dof];
        if want_matrix {
            self.matrix.set_zero();
        }
        let nl = if self.mixed { 15 } else { 12 };
        let mut local = vec![0.0; nl * nl];
        let mut rl = vec![0.0; nl];
        let mut min_j = f64::INFINITY;
        let w_el = 1.0 - mode.af;
        let inertia = mode.a_alpha.is_some() || mode.mass_only;
        for e in 0..self.mesh.n_elements() {
            let c = self.mesh.elements[e];
            let mut ul = [[0.0; 2]; 6];
            let mut ua = [[0.0; 2]; 6];
            let mut acc = [[0.0; 2]; 6];
            for a in 0..6 {
                for i in 0..2 {
                    let d = 2 * c[a] + i;
                    ul[a][i] = u[d];
                    ua[a][i] = w_el * u[d] + mode.af * mode.u_n[d];
                    if let Some(aa) = mode.a_alpha {
                        acc[a][i] = aa[d];
                    }
                }
            }
            let pl = if self.mixed {
                [p[c[0]], p[c[1]], p[c[2]]]
            } else {
                [0.0; 3]
            };
            rl.iter_mut().for_each(|v| *v = 0.0);
            if want_matrix {
                local.iter_mut().for_each(|v| *v = 0.0);
            }
            for q in 0..self.n_q {
                let dn = &self.el_dn[e * self.n_q + q];
                let w = self.el_jxw[e * self.n_q + q];
                let grad = |x: &[[f64; 2]; 6]| deformation_gradient(dn, |a, i| x[a][i]);
                let f1 = grad(&ul);
                let j1 = f1.determinant();
                min_j = min_j.min(j1);
                // Elastic stress at the α_f point.
                let (pk, tangent) = if mode.mass_only {
                    (Mat2::zeros(), Tangent::zeros())
                } else {
                    let fa = if mode.af == 0.0 { f1 } else { grad(&ua) };
                    let (mut pk, mut t) = self.material.stress_and_tangent(&fa);
                    let inv_s = 1.0 / self.stress_scale;
                    pk *= inv_s;
                    t *= inv_s * w_el;
                    (pk, t)
                };
                let lq = self.q_l[q];
                let pq = lq[0] * pl[0] + lq[1] * pl[1] + lq[2] * pl[2];
                let cof = cofactor(&f1);
                // total stress in the momentum rows
                let mut ptot = pk;
                if self.mixed {
                    ptot -= cof * pq;
                }
                let nq = self.q_n[q];
                let mut aq = [0.0; 2];
                if mode.a_alpha.is_some() {
                    for a in 0..6 {
                        aq[0] += nq[a] * acc[a][0];
                        aq[1] += nq[a] * acc[a][1];
                    }
                }
                for a in 0..6 {
                    for i in 0..2 {
                        let mut v = ptot[(i, 0)] * dn[a][0] + ptot[(i, 1)] * dn[a][1];
                        v += self.density_nd * nq[a] * aq[i];
                        rl[2 * a + i] += w * v;
                    }
                }
                if self.mixed {
                    let g = j1 - 1.0 + self.inv_bulk_nd * pq;
                    for cc in 0..3 {
                        rl[12 + cc] -= w * lq[cc] * g;
                    }
                }
                if !want_matrix {
                    continue;
                }
                // K_uu: material + geometric-pressure + mass
                // effective tangent D_iJkL = A_iJkL − p ∂cof_iJ/∂F_kL
                let mut dmat = tangent;
                if self.mixed && !mode.mass_only {
                    // − p ∂cof/∂F: the four non-zero entries of COFACTOR_DERIVATIVE (±1).
                    for (r, c) in [(0, 3), (1, 2), (2, 1), (3, 0)] {
                        dmat[(r, c)] -= pq * COFACTOR_DERIVATIVE[(r, c)];
                    }
                }
                for a in 0..6 {
                    for i in 0..2 {
                        let row = 2 * a + i;
                        // t_kL = Σ_J D_iJkL dN_aJ
                        let mut t = [[0.0; 2]; 2];
                        for k in 0..2 {
                            for l in 0..2 {
                                t[k][l] = dmat[(2 * i, 2 * k + l)] * dn[a][0]
                                    + dmat[(2 * i + 1, 2 * k + l)] * dn[a][1];
                            }
                        }
                        for b in 0..6 {
                            let m_ab = if inertia {
                                mode.c_mass * self.density_nd * nq[a] * nq[b]
                            } else {
                                0.0
                            };
                            for k in 0..2 {
                                let mut v = t[k][0] * dn[b][0] + t[k][1] * dn[b][1];
                                if i == k {
                                    v += m_ab;
                                }
                                local[row * nl + 2 * b + k] += w * v;
                            }
                        }
                        if self.mixed {
                            let bcoef = cof[(i, 0)] * dn[a][0] + cof[(i, 1)] * dn[a][1];
                            for cc in 0..3 {
                                let v = -w * bcoef * lq[cc];
                                local[row * nl + 12 + cc] += v;
                                local[(12 + cc) * nl + row] += v;
                            }
                        }
                    }
                }
                if self.mixed && self.inv_bulk_nd != 0.0 {
                    for cc in 0..3 {
                        for dd in 0..3 {
                            local[(12 + cc) * nl + 12 + dd] -=
                                w * self.inv_bulk_nd * lq[cc] * lq[dd];
                        }
                    }
                }
            }
            for (k, &d) in self.el_dofs[e].iter().enumerate() {
                r[d] += rl[k];
            }
            if want_matrix {
                self.matrix.add_local(&self.scatter, e, &local);
            }
        }
        (r, min_j)
    }

    fn norm_free(&self, r: &[f64]) -> f64 {
        r.iter()
            .zip(&self.fixed)
            .filter(|(_, &f)| !f)
            .map(|(v, _)| v * v)
            .sum::<f64>()
            .sqrt()
    }

    /// Factorises `matrix` (Dirichlet rows eliminated) and solves for `rhs`; `tangent`
    /// identifies a Newton tangent whose factors later solves may reuse (`None`: the mass
    /// matrix of the initial acceleration, not reusable).
    fn factor_and_solve(
        &mut self,
        rhs: &mut [f64],
        tangent: Option<(f64, f64, Option<u64>)>,
    ) -> Result<(), SolidError> {
        self.factors = None;
        let zeros = vec![0.0; self.n_dof];
        for (v, &f) in rhs.iter_mut().zip(&self.fixed) {
            if f {
                *v = 0.0;
            }
        }
        self.matrix.apply_dirichlet(&self.fixed, &zeros, rhs);
        let t0 = Instant::now();
        let mut use_lu = false;
        if let Err(e) = self.linear.factorize(&self.matrix) {
            // An indefinite tangent the sign-regularised LDLᵀ cannot pivot
            // (e.g. SVK under strong compression, or a far Newton iterate of
            // the saddle system): fall back to LU for this iteration.
            info!(error = %e, "solid: LDLᵀ failed, factorising this tangent with LU");
            use_lu = true;
            self.stats.lu_fallbacks += 1;
        }
        if use_lu {
            self.lu_fallback
                .factorize(&self.matrix)
                .map_err(|e| SolidError::LinearSolve(e.to_string()))?;
        }
        let mut t1 = Instant::now();
        if use_lu {
            self.lu_fallback
                .solve_in_place(&self.matrix, rhs)
                .map_err(|e| SolidError::LinearSolve(e.to_string()))?;
        } else {
            let b = rhs.to_vec();
            if let Err(e) = self.linear.solve_in_place(&self.matrix, rhs) {
                // A tangent that is indefinite on the displacement block (large
                // compressive pressure) has pivots of the "wrong" sign, which the
                // sign-regularised LDLᵀ replaces: the refined solve is then
                // inaccurate (backward error 1e-3 and 5e-3 measured on the free
                // capsule of fig. 7b at t = 12.4 and 16.2 ms, where the coupled run
                // then halved dt). LU with partial pivoting solves it.
                info!(error = %e, "solid: LDLᵀ solve inaccurate, refactorising this tangent with LU");
                rhs.copy_from_slice(&b);
                self.lu_fallback
                    .factorize(&self.matrix)
                    .map_err(|e| SolidError::LinearSolve(e.to_string()))?;
                t1 = Instant::now();
                self.lu_fallback
                    .solve_in_place(&self.matrix, rhs)
                    .map_err(|e| SolidError::LinearSolve(e.to_string()))?;
                self.stats.lu_fallbacks += 1;
                use_lu = true;
            }
        }
        let t2 = Instant::now();
        self.stats.factor_seconds += (t1 - t0).as_secs_f64();
        self.stats.solve_seconds += (t2 - t1).as_secs_f64();
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(SolidError::NonFinite("Newton increment".into()));
        }
        self.factors = tangent.map(|(c_mass, af, damping)| HeldFactors {
            lu: use_lu,
            c_mass,
            af,
            damping,
        });
        Ok(())
    }

    /// A chord (modified-Newton) solve with the held factors of an earlier tangent of
    /// the same integrator and step (`c_mass`, `af`). `Ok(false)` when there are none or
    /// the solve is not usable (then `rhs` is unspecified and a fresh tangent is needed).
    fn chord_solve(&mut self, rhs: &mut [f64], c_mass: f64, af: f64, damping: Option<u64>) -> bool {
        let Some(h) = self.factors else {
            return false;
        };
        if h.c_mass != c_mass || h.af != af || h.damping != damping {
            return false;
        }
        for (v, &f) in rhs.iter_mut().zip(&self.fixed) {
            if f {
                *v = 0.0;
            }
        }
        let t = Instant::now();
        // No iterative refinement: the chord step is accepted only if it cuts the true
        // residual 4-fold, which also covers the regularisation error of the LDLᵀ.
        let ok = if h.lu {
            self.lu_fallback.solve_in_place_unrefined(rhs).is_ok()
        } else {
            self.linear.solve_in_place_unrefined(rhs).is_ok()
        };
        self.stats.solve_seconds += t.elapsed().as_secs_f64();
        ok && rhs.iter().all(|v| v.is_finite())
    }

    /// Consistent initial acceleration `M a₀ = f_ext − f_int(u₀)` (with the
    /// linearised constraint for mixed laws).
    fn initial_acceleration(&mut self) -> Result<(), SolidError> {
        let u = self.accepted.u.clone();
        let p = self.accepted.p.clone();
        let un = u.clone();
        let (r, _) = self.assemble(
            &u,
            &p,
            &Mode {
                u_n: &un,
                af: 0.0,
                a_alpha: None,
                c_mass: 0.0,
                mass_only: false,
            },
            false,
        );
        let mut rhs: Vec<f64> = (0..self.n_dof)
            .map(|i| {
                if i < self.n_u {
                    self.accepted.ext[i] - r[i]
                } else {
                    0.0
                }
            })
            .collect();
        if self.norm_free(&rhs) == 0.0 {
            self.accepted.a.iter_mut().for_each(|a| *a = 0.0);
            return Ok(());
        }
        self.assemble(
            &u,
            &p,
            &Mode {
                u_n: &un,
                af: 0.0,
                a_alpha: None,
                // assemble M/ρ* (O(h²) entries, commensurate with the constraint
                // blocks) and rescale the solution: a = a'/ρ*
                c_mass: 1.0 / self.density_nd,
                mass_only: true,
            },
            true,
        );
        self.factor_and_solve(&mut rhs, None)?;
        let inv_rho = 1.0 / self.density_nd;
        for (a, r) in self.accepted.a.iter_mut().zip(&rhs[..self.n_u]) {
            *a = r * inv_rho;
        }
        debug!("solid: consistent initial acceleration computed");
        Ok(())
    }

    /// Newton solve of one step from the accepted state with external load `ext_new`
    /// (nondimensional), result in `self.trial`. With `robin` (nondimensional Robin force per
    /// u dof), the interface damping term `α v(u) − f_R` is added to the residual at the end
    /// of the step and `α ∂v/∂u` to the tangent.
    fn newton_step(
        &mut self,
        dt: f64,
        ext_new: Vec<f64>,
        robin: Option<&[f64]>,
    ) -> Result<(), SolidError> {
        self.stats = StepStats::default();
        if self.accepted.initial {
            // The load at t_n of an initial state is unknown to the solver (the
            // fluid has not been solved there): take the first step's load, so a
            // constant force is integrated exactly, and (Newmark) make a_n consistent with it.
            self.accepted.ext = ext_new.clone();
            if self.integrator.needs_initial_acceleration() {
                self.initial_acceleration()?;
            }
        }
        // Every integrator evaluates the residual at t_{n+1} (no α interpolation).
        let af = 0.0;
        let dynamic = self.integrator.is_dynamic();
        let acc_n = &self.accepted;
        let ext_alpha: Vec<f64> = ext_new.clone();
        let (mut u, mut p) = if self.trial_is_guess {
            (self.trial.u.clone(), self.trial.p.clone())
        } else if let (true, Some((dt_prev, du, dp))) = (dynamic || self.free, &self.last_increment)
        {
            // Constant-rate extrapolation of the accepted displacements and pressures:
            // a better first guess than u_n + dt v_n when v_n rings (Newmark average
            // acceleration is undamped, and a free particle's velocity relaxes within
            // µs ≪ dt, so v_n alternates about its mean from step to step).
            let c = dt / dt_prev;
            let u: Vec<f64> = (0..self.n_u).map(|i| acc_n.u[i] + c * du[i]).collect();
            let p: Vec<f64> = (0..acc_n.p.len()).map(|i| acc_n.p[i] + c * dp[i]).collect();
            (u, p)
        } else if dynamic {
            let u: Vec<f64> = (0..self.n_u)
                .map(|i| acc_n.u[i] + dt * acc_n.v[i])
                .collect();
            (u, acc_n.p.clone())
        } else {
            (acc_n.u.clone(), acc_n.p.clone())
        };
        let u_n = acc_n.u.clone();
        // v(u), a(u) of this step (affine, crate::kinematics).
        let map = self.integrator.step_map(dt, &acc_n.history());
        let accel =
            |u: &[f64]| -> Vec<f64> { (0..u.len()).map(|i| map.acceleration(i, u[i])).collect() };
        let c_mass = if dynamic { map.da_du } else { 0.0 };
        // Robin–Neumann: ∂v/∂u of the end-of-step velocity.
        let dv_du = map.dv_du;
        let damping_key = robin.map(|_| self.damping_version);
        let ext_norm = ext_alpha.iter().map(|v| v * v).sum::<f64>().sqrt();
        let settings = self.config.newton;

        let eval = |this: &mut Self, u: &[f64], p: &[f64], want_matrix: bool| -> (Vec<f64>, f64) {
            let t0 = Instant::now();
            let a_alpha: Option<Vec<f64>> = if dynamic { Some(accel(u)) } else { None };
            let (mut r, min_j) = this.assemble(
                u,
                p,
                &Mode {
                    u_n: &u_n,
                    af,
                    a_alpha: a_alpha.as_deref(),
                    c_mass,
                    mass_only: false,
                },
                want_matrix,
            );
            for i in 0..this.n_u {
                r[i] -= ext_alpha[i];
            }
            if let Some(fr) = robin {
                for j in 0..this.damping.len() {
                    let (d, alpha) = this.damping[j];
                    let v = map.velocity(d, u[d]);
                    r[d] += alpha * v - fr[d];
                    if want_matrix {
                        this.matrix.add(d, d, alpha * dv_du);
                    }
                }
            }
            this.stats.assembly_seconds += t0.elapsed().as_secs_f64();
            (r, min_j)
        };

        let (mut r, mut min_j) = eval(self, &u, &p, false);
        if min_j <= 0.0 && u != u_n {
            // the predictor (previous iterate or u_n + dt v_n) inverts an element:
            // start from the accepted state instead
            debug!("solid: initial guess inverts an element, restarting from u_n");
            u = u_n.clone();
            p = self.accepted.p.clone();
            (r, min_j) = eval(self, &u, &p, false);
        }
        if min_j <= 0.0 {
            return Err(SolidError::Inverted(
                "the initial guess has an inverted element; reduce dt or the load".into(),
            ));
        }
        let mut rn = self.norm_free(&r);
        let reference = rn.max(ext_norm).max(1e-300);
        let tol = (settings.rel_tol * reference).max(settings.abs_tol);
        self.stats.residuals.push(rn);
        debug!(
            iteration = 0,
            residual = rn,
            tolerance = tol,
            "solid Newton"
        );
        let mut converged = rn <= tol;
        let mut it = 0;
        // Chord (modified-Newton) steps with the factors of the last tangent, from an
        // earlier solve (previous coupling iterate or window, same dt) or from this one's
        // last Newton iteration: a step is kept only if it cuts |r| at least 4-fold,
        // otherwise a fresh tangent is factorised at the same point. Between coupling
        // iterations the state changes little, so chord steps replace most factorisations.
        let mut chord_allowed = settings.max_iterations > 0;
        let mut chord_steps = 0usize;
        let (mut chord_fresh, mut chord_disabled) = (false, false);
        while !converged {
            if !rn.is_finite() {
                return Err(SolidError::NonFinite("residual".into()));
            }
            if chord_allowed && chord_steps < 3 * settings.max_iterations.max(1) {
                let mut delta: Vec<f64> = r.iter().map(|v| -v).collect();
                if self.chord_solve(&mut delta, c_mass, af, damping_key) {
                    let ut: Vec<f64> = (0..self.n_u).map(|i| u[i] + delta[i]).collect();
                    let pt: Vec<f64> = (0..p.len()).map(|i| p[i] + delta[self.n_u + i]).collect();
                    let (rt, mj) = eval(self, &ut, &pt, false);
                    let rtn = self.norm_free(&rt);
                    if mj > 0.0 && rtn.is_finite() && rtn <= 0.25 * rn {
                        let du = delta.iter().map(|v| v * v).sum::<f64>().sqrt();
                        let rate = rtn / rn;
                        u = ut;
                        p = pt;
                        r = rt;
                        rn = rtn;
                        chord_steps += 1;
                        self.stats.residuals.push(rn);
                        self.stats.step_lengths.push(1.0);
                        debug!(
                            chord_step = chord_steps,
                            residual = rn,
                            increment = du,
                            "solid chord step"
                        );
                        converged = rn <= tol
                            || du <= 1e-14 * (1.0 + u.iter().map(|v| v * v).sum::<f64>().sqrt());
                        // Held factors of a tangent far from here (e.g. from many windows ago,
                        // before the particle deformed) contract slowly: measured ~0.17 per
                        // step on the fig. 7b capsule, 8–13 steps per solve. When more than 3
                        // further steps at this rate would be needed, one fresh factorisation
                        // (≈ 5 chord steps of work) is cheaper, and its factors serve the next
                        // coupling iterations and windows.
                        if !converged && rate > 0.1 && (tol / rn).ln() / rate.ln() > 3.0 {
                            chord_allowed = false;
                        }
                        continue;
                    }
                }
                // A chord step from this solve's own fresh tangent that fails means
                // the iterate is far from the solution: plain Newton from here on.
                chord_disabled |= chord_fresh;
            }
            if it >= settings.max_iterations {
                return Err(SolidError::NotConverged {
                    iterations: it,
                    residual: rn,
                    message: format!(
                        "tolerance {tol:.3e}; reduce the time step or load increment, or raise \
                         newton.max_iterations"
                    ),
                });
            }
            // Tangent at the current iterate (line-search trials assemble residuals only).
            let (r_here, _) = eval(self, &u, &p, true);
            debug_assert_eq!(r_here.len(), r.len());
            let mut delta: Vec<f64> = r.iter().map(|v| -v).collect();
            self.factor_and_solve(&mut delta, Some((c_mass, af, damping_key)))?;
            it += 1;
            chord_allowed = !chord_disabled;
            chord_fresh = true;
            // Backtracking line search (halving): the step is cut while it
            // inverts an element (det F ≤ 0), produces a non-finite residual, or
            // fails the decrease test `|r(α)| ≤ (1 − 10⁻⁴α)|r|` (default,
            // `max_residual_growth ≤ 1`) / `|r(α)| ≤ max_residual_growth·|r|`
            // (> 1). A growth allowance is needed on slender bodies under large
            // rotation (Turek–Hron CSM): their full Newton step from the
            // reference state raises |r| by ~10⁴ and then converges
            // quadratically, while a decrease test stalls at α ≈ 0.03 (measured).
            // If no step passes, the smallest admissible one is taken.
            let growth = settings.max_residual_growth;
            let mut alpha: f64 = 1.0;
            let mut accepted = None;
            let mut fallback = None;
            for _ in 0..=settings.max_line_search {
                let ut: Vec<f64> = (0..self.n_u).map(|i| u[i] + alpha * delta[i]).collect();
                let pt: Vec<f64> = (0..p.len())
                    .map(|i| p[i] + alpha * delta[self.n_u + i])
                    .collect();
                let (rt, mj) = eval(self, &ut, &pt, false);
                let rtn = self.norm_free(&rt);
                if mj > 0.0 && rtn.is_finite() {
                    let bound = if growth > 1.0 {
                        growth * rn
                    } else {
                        (1.0 - 1e-4 * alpha) * rn
                    };
                    if rtn <= bound {
                        accepted = Some((ut, pt, rt, rtn, alpha));
                        break;
                    }
                    fallback = Some((ut, pt, rt, rtn, alpha));
                }
                alpha *= 0.5;
            }
            let accepted = accepted.or(fallback);
            let Some((ut, pt, rt, rtn, alpha)) = accepted else {
                return Err(SolidError::Inverted(format!(
                    "line search found no admissible step at Newton iteration {it} (|r| = {rn:.3e}); \
                     reduce the time step or load increment"
                )));
            };
            u = ut;
            p = pt;
            r = rt;
            let du = delta.iter().map(|v| v * v).sum::<f64>().sqrt() * alpha;
            rn = rtn;
            self.stats.residuals.push(rn);
            self.stats.step_lengths.push(alpha);
            debug!(
                iteration = it,
                residual = rn,
                increment = du,
                step_length = alpha,
                "solid Newton"
            );
            converged = rn <= tol
                || (du <= 1e-14 * (1.0 + u.iter().map(|v| v * v).sum::<f64>().sqrt())
                    && alpha == 1.0);
        }
        self.stats.iterations = it;
        self.stats.chord_steps = chord_steps;
        // Newton keeps det F > 0 at the quadrature points only; a P2 element can still
        // fold between them (an edge node sliding past a vertex: det F < 0 near a
        // corner). Never hand such a state to the coupler as converged.
        self.check_deformed_elements(&u)?;
        // Kinematics.
        let (v, a) = self.integrator.rates(dt, &self.accepted.history(), &u);
        if u.iter().chain(&v).chain(&p).any(|x| !x.is_finite()) {
            return Err(SolidError::NonFinite("solid state after Newton".into()));
        }
        debug!(iterations = it, residual = rn, "solid step converged");
        self.trial = State {
            time: self.accepted.time + dt,
            u,
            v,
            a,
            p,
            ext: ext_new,
            initial: false,
            u_prev: self.accepted.u.clone(),
            v_prev: self.accepted.v.clone(),
            dt_prev: dt,
            steps: self.accepted.steps + 1,
        };
        self.trial_is_guess = true;
        Ok(())
    }

    /// `solve_step` with or without the Robin terms (nondimensional Robin force per u dof).
    fn solve_impl(
        &mut self,
        dt: f64,
        interface_forces: &[[f64; 2]],
        robin: Option<Vec<f64>>,
    ) -> Result<InterfaceKinematics, SolidError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(cfg(format!(
                "dt: the time step must be positive and finite (s), got {dt}"
            )));
        }
        if !self.integrator.is_dynamic() && self.free && robin.is_none() {
            return Err(cfg(
                "time_integration: a quasi-static free-floating solid (no supports) is singular on \
                 its rigid-body motions; solve it with the Robin–Neumann interface condition \
                 (its damping holds the rigid modes), add inertia, or add a Support",
            ));
        }
        let ext = self.external_load(interface_forces)?;
        if let Err(e) = self.newton_step(dt, ext.clone(), robin.as_deref()) {
            let warm = self.trial_is_guess;
            self.trial_is_guess = false;
            if !warm {
                return Err(e);
            }
            // The warm start (the previous coupling iterate) can be a far, strongly
            // deformed state left by a wild coupling iterate, where Newton stalls on an
            // indefinite tangent; the accepted-state predictor is then the better start.
            info!(error = %e, "solid: Newton from the previous iterate failed, retrying from the predictor");
            self.factors = None;
            self.newton_step(dt, ext, robin.as_deref())?;
        }
        let l = self.length_scale;
        Ok(InterfaceKinematics {
            displacement: self
                .interface_nodes
                .iter()
                .map(|&k| [l * self.trial.u[2 * k], l * self.trial.u[2 * k + 1]])
                .collect(),
            velocity: self
                .interface_nodes
                .iter()
                .map(|&k| [l * self.trial.v[2 * k], l * self.trial.v[2 * k + 1]])
                .collect(),
        })
    }

    /// Equilibrium under the dead loads times `load_factor` and the given interface
    /// forces (N/m), ignoring inertia; the result is accepted. For supported bodies.
    pub fn solve_static(&mut self, interface_forces: &[[f64; 2]]) -> Result<(), SolidError> {
        let saved = std::mem::replace(&mut self.integrator, TimeIntegration::QuasiStatic);
        let ext = self.external_load(interface_forces);
        let res = ext.and_then(|ext| self.newton_step(1.0, ext, None));
        self.integrator = saved;
        res?;
        self.trial.v.iter_mut().for_each(|v| *v = 0.0);
        self.accept_step();
        self.accepted.time -= 1.0;
        self.accepted.restart();
        self.trial = self.accepted.clone();
        self.last_increment = None;
        Ok(())
    }

    fn external_load(&self, interface_forces: &[[f64; 2]]) -> Result<Vec<f64>, SolidError> {
        if interface_forces.len() != self.interface_nodes.len() {
            return Err(cfg(format!(
                "interface_forces: expected {} entries (one per interface node), got {}",
                self.interface_nodes.len(),
                interface_forces.len()
            )));
        }
        let scale = 1.0 / (self.stress_scale * self.length_scale);
        let mut ext: Vec<f64> = self
            .dead_load
            .iter()
            .map(|v| v * self.load_factor)
            .collect();
        for (k, f) in self.interface_nodes.iter().zip(interface_forces) {
            if !(f[0].is_finite() && f[1].is_finite()) {
                return Err(SolidError::NonFinite(format!(
                    "interface force at solid node {k}"
                )));
            }
            ext[2 * k] += f[0] * scale;
            ext[2 * k + 1] += f[1] * scale;
        }
        Ok(ext)
    }

    fn node_vec(&self, x: &[f64], scale: f64) -> Vec<[f64; 2]> {
        x.chunks_exact(2)
            .map(|c| [c[0] * scale, c[1] * scale])
            .collect()
    }

    /// Integrate `f(x_current, v, J)` over the reference mesh of the current (trial) state,
    /// returning `Σ f · jxw` (SI lengths).
    fn integrate_current<T: Default + std::ops::AddAssign>(
        &self,
        mut f: impl FnMut([f64; 2], [f64; 2], f64, f64) -> T,
    ) -> T {
        let l = self.length_scale;
        let st = &self.trial;
        let mut acc = T::default();
        for (e, c) in self.mesh.elements.iter().enumerate() {
            for q in 0..self.n_q {
                let dn = &self.el_dn[e * self.n_q + q];
                let w = self.el_jxw[e * self.n_q + q] * l * l;
                let nq = self.q_n[q];
                let mut fm = Mat2::identity();
                let mut x = [0.0; 2];
                let mut v = [0.0; 2];
                for a in 0..6 {
                    let k = c[a];
                    for i in 0..2 {
                        let ui = st.u[2 * k + i];
                        x[i] += nq[a] * (self.mesh.nodes[k][i] + l * ui);
                        v[i] += nq[a] * l * st.v[2 * k + i];
                        for jj in 0..2 {
                            fm[(i, jj)] += ui * dn[a][jj];
                        }
                    }
                }
                acc += f(x, v, fm.determinant(), w);
            }
        }
        acc
    }

    /// Strain energy (J/m per unit depth) of the current state
    /// (the law's `W`; the pressure term vanishes on `J = 1`).
    pub fn strain_energy(&self) -> f64 {
        let st = &self.trial;
        let mut total = 0.0;
        for (e, c) in self.mesh.elements.iter().enumerate() {
            for q in 0..self.n_q {
                let dn = &self.el_dn[e * self.n_q + q];
                let w = self.el_jxw[e * self.n_q + q] * self.length_scale.powi(2);
                let fm = deformation_gradient(dn, |a, i| st.u[2 * c[a] + i]);
                let mut wd = self.material.energy_density(&fm);
                if let Volumetric::Penalty { bulk_modulus } = self.material.volumetric() {
                    wd += 0.5 * bulk_modulus * (fm.determinant() - 1.0).powi(2);
                }
                total += w * wd;
            }
        }
        total
    }

    /// Kinetic energy `½ ∫ ρ |v|² dX` (J/m per unit depth) of the current state.
    pub fn kinetic_energy(&self) -> f64 {
        let rho = self.config.density;
        self.integrate_current(|_, v, _, w| 0.5 * rho * (v[0] * v[0] + v[1] * v[1]) * w)
    }

    /// In-plane Cauchy stress `σ = J⁻¹ (P − p cof F) Fᵀ` (Pa) at every quadrature
    /// point of every element (element-major), current state.
    pub fn cauchy_stress(&self) -> Vec<Mat2> {
        let st = &self.trial;
        let mut out = Vec::with_capacity(self.mesh.n_elements() * self.n_q);
        for (e, c) in self.mesh.elements.iter().enumerate() {
            for q in 0..self.n_q {
                let dn = &self.el_dn[e * self.n_q + q];
                let fm = deformation_gradient(dn, |a, i| st.u[2 * c[a] + i]);
                let (mut pk, _) = self.material.stress_and_tangent(&fm);
                if self.mixed {
                    let lq = self.q_l[q];
                    let pq: f64 =
                        (0..3).map(|i| lq[i] * st.p[c[i]]).sum::<f64>() * self.stress_scale;
                    pk -= cofactor(&fm) * pq;
                }
                out.push(pk * fm.transpose() / fm.determinant());
            }
        }
        out
    }
}

impl ParticleModel for HyperelasticSolid {
    fn model_name(&self) -> String {
        self.material.name().to_string()
    }
    fn interface_nodes(&self) -> &[usize] {
        &self.interface_nodes
    }
    fn reference_interface_coords(&self) -> Vec<[f64; 2]> {
        self.interface_nodes
            .iter()
            .map(|&k| self.mesh.nodes[k])
            .collect()
    }
    fn save_state(&mut self) {
        self.saved = self.accepted.clone();
    }
    fn restore_state(&mut self) {
        self.accepted = self.saved.clone();
    }
    fn solve_step(
        &mut self,
        dt: f64,
        interface_forces: &[[f64; 2]],
    ) -> Result<InterfaceKinematics, SolidError> {
        self.solve_impl(dt, interface_forces, None)
    }
    fn set_interface_damping(&mut self, damping: &[[f64; 2]]) -> Result<(), SolidError> {
        crate::participant::check_damping(damping, self.interface_nodes.len())?;
        let inv_s = 1.0 / self.stress_scale;
        let new: Vec<(usize, f64)> = self
            .interface_nodes
            .iter()
            .zip(damping)
            .flat_map(|(&k, a)| [(2 * k, a[0] * inv_s), (2 * k + 1, a[1] * inv_s)])
            .collect();
        if new != self.damping {
            self.damping = new;
            self.damping_version += 1;
        }
        Ok(())
    }
    fn solve_step_robin(
        &mut self,
        dt: f64,
        interface_forces: &[[f64; 2]],
        robin_forces: &[[f64; 2]],
    ) -> Result<InterfaceKinematics, SolidError> {
        if robin_forces.len() != self.interface_nodes.len() {
            return Err(cfg(format!(
                "robin_forces: expected {} entries (one per interface node), got {}",
                self.interface_nodes.len(),
                robin_forces.len()
            )));
        }
        if self.damping.is_empty() && !self.interface_nodes.is_empty() {
            return Err(cfg(
                "robin_forces: the interface damping is not set; call set_interface_damping first",
            ));
        }
        let scale = 1.0 / (self.stress_scale * self.length_scale);
        let mut fr = vec![0.0; self.n_u];
        for (&k, f) in self.interface_nodes.iter().zip(robin_forces) {
            if !(f[0].is_finite() && f[1].is_finite()) {
                return Err(SolidError::NonFinite(format!(
                    "Robin force at solid node {k}"
                )));
            }
            fr[2 * k] += f[0] * scale;
            fr[2 * k + 1] += f[1] * scale;
        }
        self.solve_impl(dt, interface_forces, Some(fr))
    }
    fn interface_velocity(
        &self,
        dt: f64,
        interface_displacement: &[[f64; 2]],
    ) -> Result<Vec<[f64; 2]>, SolidError> {
        crate::participant::check_interface_input(
            dt,
            interface_displacement,
            self.interface_nodes.len(),
        )?;
        let dofs: Vec<usize> = self
            .interface_nodes
            .iter()
            .flat_map(|&k| [2 * k, 2 * k + 1])
            .collect();
        let h = crate::kinematics::History::gather(&self.accepted.history(), &dofs);
        let l = self.length_scale;
        let w: Vec<f64> = interface_displacement
            .iter()
            .flat_map(|d| [d[0] / l, d[1] / l])
            .collect();
        let v = self.integrator.velocity(dt, &h.as_ref(), &w);
        Ok(v.chunks_exact(2).map(|c| [l * c[0], l * c[1]]).collect())
    }
    fn time_integration(&self) -> TimeIntegration {
        self.integrator
    }
    fn accept_step(&mut self) {
        let dt = self.trial.time - self.accepted.time;
        self.last_increment = if dt > 0.0 && self.trial.u.len() == self.accepted.u.len() {
            Some((
                dt,
                self.trial
                    .u
                    .iter()
                    .zip(&self.accepted.u)
                    .map(|(a, b)| a - b)
                    .collect(),
                self.trial
                    .p
                    .iter()
                    .zip(&self.accepted.p)
                    .map(|(a, b)| a - b)
                    .collect(),
            ))
        } else {
            None
        };
        self.accepted = self.trial.clone();
        self.trial_is_guess = false;
    }
    fn export_state(&self) -> Option<crate::SolidModelState> {
        Some(state::export(self))
    }
    fn import_state(&mut self, s: crate::SolidModelState) -> Result<(), SolidError> {
        state::import(self, s)
    }
    fn time(&self) -> f64 {
        self.accepted.time
    }
    fn displacement(&self) -> Vec<[f64; 2]> {
        self.node_vec(&self.trial.u, self.length_scale)
    }
    fn velocity(&self) -> Vec<[f64; 2]> {
        self.node_vec(&self.trial.v, self.length_scale)
    }
    fn pressure(&self) -> Option<Vec<f64>> {
        if self.mixed {
            Some(self.trial.p.iter().map(|p| p * self.stress_scale).collect())
        } else {
            None
        }
    }
    fn area(&self) -> f64 {
        self.integrate_current(|_, _, j, w| j * w)
    }
    fn centroid(&self) -> [f64; 2] {
        let (a, mx, my) = self
            .integrate_current(|x, _, j, w| Triple(j * w, x[0] * j * w, x[1] * j * w))
            .into();
        [mx / a, my / a]
    }
    fn orientation(&self) -> f64 {
        let c = self.centroid();
        let (ixx, iyy, ixy) = self
            .integrate_current(|x, _, j, w| {
                let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
                Triple(dx * dx * j * w, dy * dy * j * w, dx * dy * j * w)
            })
            .into();
        crate::participant::principal_axis_angle(ixx, iyy, ixy)
    }
    fn mean_velocity(&self) -> [f64; 2] {
        let (a, vx, vy) = self
            .integrate_current(|_, v, j, w| Triple(j * w, v[0] * j * w, v[1] * j * w))
            .into();
        [vx / a, vy / a]
    }
}

/// Deformation gradient `F = I + Σ_a x_a ⊗ ∇N_a` at a quadrature point, with `x(a, i)`
/// component `i` of node `a`'s displacement and `dn[a]` the reference gradient of `N_a`.
#[inline]
fn deformation_gradient(dn: &[[f64; 2]; 6], x: impl Fn(usize, usize) -> f64) -> Mat2 {
    let mut f = Mat2::identity();
    for a in 0..6 {
        for i in 0..2 {
            for jj in 0..2 {
                f[(i, jj)] += x(a, i) * dn[a][jj];
            }
        }
    }
    f
}

/// Exact minimum over the reference triangle of `det J` of the P2 map with node
/// coordinates `coords` (kernel order: corners, then edge nodes 01, 12, 20). `det J` is a
/// quadratic `c₀ + c₁ξ + c₂η + c₃ξ² + c₄ξη + c₅η²`; its minimum lies at a corner, at an
/// edge's parabola vertex, or at an interior critical point.
pub fn p2_min_det_j_exact(coords: &[[f64; 2]; 6]) -> f64 {
    use fem_kernel::element::{p2_jacobian, p2_ref_grads};
    let f = |p: [f64; 2]| {
        let j = p2_jacobian(coords, &p2_ref_grads(p));
        j[0][0] * j[1][1] - j[0][1] * j[1][0]
    };
    let (f00, f10, f01) = (f([0.0, 0.0]), f([1.0, 0.0]), f([0.0, 1.0]));
    let (fh0, f0h, fhh) = (f([0.5, 0.0]), f([0.0, 0.5]), f([0.5, 0.5]));
    let c0 = f00;
    let c3 = 2.0 * f10 + 2.0 * c0 - 4.0 * fh0;
    let c1 = f10 - c0 - c3;
    let c5 = 2.0 * f01 + 2.0 * c0 - 4.0 * f0h;
    let c2 = f01 - c0 - c5;
    let c4 = 4.0 * (fhh - c0 - 0.5 * c1 - 0.5 * c2 - 0.25 * c3 - 0.25 * c5);
    let poly = |x: f64, y: f64| c0 + c1 * x + c2 * y + c3 * x * x + c4 * x * y + c5 * y * y;
    let mut m = f00.min(f10).min(f01);
    // Edges (values at t = 0, ½, 1).
    for (g0, gm, g1, p, q) in [
        (f00, fh0, f10, [0.0, 0.0], [1.0, 0.0]),
        (f10, fhh, f01, [1.0, 0.0], [0.0, 1.0]),
        (f01, f0h, f00, [0.0, 1.0], [0.0, 0.0]),
    ] {
        let a = 2.0 * g0 - 4.0 * gm + 2.0 * g1;
        let b = g1 - g0 - a;
        if a > 0.0 {
            let t = -b / (2.0 * a);
            if t > 0.0 && t < 1.0 {
                let x = p[0] + t * (q[0] - p[0]);
                let y = p[1] + t * (q[1] - p[1]);
                m = m.min(poly(x, y));
            }
        }
    }
    // Interior minimum: positive-definite Hessian [[2c₃, c₄], [c₄, 2c₅]].
    let det_h = 4.0 * c3 * c5 - c4 * c4;
    if c3 > 0.0 && det_h > 0.0 {
        let x = (-c1 * 2.0 * c5 + c2 * c4) / det_h;
        let y = (-2.0 * c3 * c2 + c4 * c1) / det_h;
        if x > 0.0 && y > 0.0 && x + y < 1.0 {
            m = m.min(poly(x, y));
        }
    }
    m
}

#[derive(Default, Clone, Copy)]
struct Triple(f64, f64, f64);
impl std::ops::AddAssign for Triple {
    fn add_assign(&mut self, o: Self) {
        self.0 += o.0;
        self.1 += o.1;
        self.2 += o.2;
    }
}
impl From<Triple> for (f64, f64, f64) {
    fn from(t: Triple) -> Self {
        (t.0, t.1, t.2)
    }
}
