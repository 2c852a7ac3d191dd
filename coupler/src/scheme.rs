//! Coupling schemes: their configuration and their loops, each a small strategy over the
//! window stages of [`crate::window`] (names in [`crate::Stage`]).
//!
//! - **serial-implicit** (Gauss–Seidel): fluid with the displacement iterate, then solid with
//!   the fluid forces; fixed-point variable = interface displacement (block `displacement`).
//! - **parallel-implicit** (Jacobi): fluid (with the displacement iterate) and solid (with the
//!   force iterate) at the same time — on two threads when the links are threaded; fixed-point
//!   variable = `[displacement | force]`, each block scaled by the acceleration's preconditioner.
//! - **explicit**: one fluid pass with the extrapolated motion, one solid pass; no iteration.
//!
//! Both implicit schemes share one loop ([`Coupler::iterate`]): evaluate the map, check
//! convergence, settle the geometry, accelerate. They differ only in the map and the iterate.
//!
//! The fluid needs a velocity with each displacement iterate `d`: the coupler asks the solid
//! for the velocity its time integrator assigns to `d`
//! ([`crate::SolidParticipant::interface_velocity`]), so that an accelerated displacement and
//! the velocity the fluid sees stay consistent (at the fixed point it is the solid's velocity).
//!
//! Not converging within `max_iterations` is a [`CouplingError::NotConverged`] (participants
//! are restored to the window start), unlike preCICE which accepts the window silently.

use serde::{Deserialize, Serialize};
use tracing::{debug, warn};

use crate::error::CouplingError;
use crate::layout::ConvergenceCriterion;
use crate::timestep::TimeErrorControl;
use crate::window::{Coupler, Evaluation, WindowRun};

/// Which coupling scheme (preCICE vocabulary; scene files spell the variants in snake_case:
/// `serial_implicit`, `parallel_implicit`, `explicit`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SchemeKind {
    /// Gauss–Seidel, fixed point on the interface displacement.
    #[default]
    SerialImplicit,
    /// Jacobi on stacked displacement + force.
    ParallelImplicit,
    /// One staggered pass per window.
    Explicit,
}

/// How the fluid mesh follows the interface.
///
/// The fluid solve at the window end needs the window-end geometry for a second-order step:
/// `Lagged` solves on the window-start geometry (first order in dt); `Implicit` and
/// `Corrected` both converge to the window-end geometry. `Corrected` moves the mesh far less
/// often than `Implicit` (once per pass instead of once per iteration), so that the fluid's
/// factorisation is reused within a pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeometryCoupling {
    /// Mesh moved (and the fluid operator rebuilt) at every coupling iteration.
    Implicit,
    /// Mesh moved once per window, at its start, to the last accepted interface position.
    Lagged,
    /// Two passes of lagged iterations: the first converges on the window-start mesh; the mesh
    /// is then placed at that converged interface and the second pass converges on it. With
    /// `Δd` the window's interface motion and `a` the particle size, the first pass leaves the
    /// interface off its end-of-window position by about `Δd · Δd/a` and the second by
    /// `Δd · (Δd/a)²`: one order of dt per pass, so two passes give the second-order step.
    /// (Further passes converge to `Implicit` by about Δd/a each, 0.06 on the default scene:
    /// five passes to a 1e-4 coupling tolerance.) Under time error control the coupler runs
    /// it as `Implicit` (`Coupler::new`, `crate::timestep` "Floors").
    #[default]
    Corrected,
}

/// The interface condition the solid solves with (the fluid always takes the interface
/// velocity: Dirichlet).
///
/// - **Dirichlet–Neumann**: the solid takes the fluid's nodal forces `f`. For a free-floating
///   particle the plain iteration's gain on the rigid modes is ≈ dt·R/M ≫ 1 (R the fluid's
///   resistance, M the particle mass), and on long-wave bending modes ≈ μ/(G dt): every
///   acceleration has to learn those unstable modes first.
/// - **Robin–Neumann**: the solid solves `σₛn + α vₛ = f(d_k) + α v_k` with a lumped interface
///   damping `α` (N s/m per interface entry) and `v_k` the velocity of the current
///   displacement iterate. At the fixed point `vₛ = v_k`, so the converged solution is the
///   Dirichlet–Neumann one (same fixed point, to the coupling tolerance). With the fluid's
///   forces `f = f₀ − R v`, the plain iteration matrix becomes ≈ `(A + α')⁻¹(α' − R')`
///   (A the solid's operator, primes: scaled by the integrator's ∂v/∂w): small on every mode
///   whose resistance per area is close to α₀, and below 1 in magnitude wherever
///   `α > R/2` (so erring high on α₀ is safe, too low is not).
///
/// preCICE has no such option: its coupling schemes exchange data only, and a Robin condition
/// there has to be built into the solver adapters. Here the coupler sends the damping vector
/// once ([`crate::SolidParticipant::set_interface_damping`]) and the Robin force `α v_k` with
/// every solid solve ([`crate::SolidParticipant::solve_robin`]); it works with every scheme and
/// acceleration, threaded or over TCP.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum InterfaceCondition {
    /// Solid takes the fluid forces (the classical scheme, preCICE's).
    #[default]
    DirichletNeumann,
    /// Solid takes a Robin condition with the given interface damping.
    RobinNeumann {
        /// The lumped damping α.
        damping: InterfaceDamping,
    },
}

/// Interface damping of the Robin–Neumann condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum InterfaceDamping {
    /// A damping per unit interface area α₀ (Pa s/m); the damping of node k is
    /// α₀ × its lumped length ([`lumped_interface_lengths`] of the reference coordinates),
    /// the same for both components.
    PerArea(f64),
    /// Explicit damping per flat interface entry (N s/m per unit depth, ≥ 0).
    Nodal(Vec<f64>),
}

/// Lumped length (m) of every interface node of a polyline `[x0, y0, x1, y1, ...]`: half the
/// distance to each neighbour. The polyline is closed (the particle boundary, contract order)
/// when its last and first nodes are within twice the largest neighbour spacing of each
/// other, else open (end nodes get half their one segment).
pub fn lumped_interface_lengths(coords: &[f64]) -> Vec<f64> {
    let n = coords.len() / 2;
    if n < 2 {
        return vec![0.0; n];
    }
    let p = |k: usize| [coords[2 * k], coords[2 * k + 1]];
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let seg: Vec<f64> = (0..n - 1).map(|k| dist(p(k), p(k + 1))).collect();
    let max_seg = seg.iter().cloned().fold(0.0, f64::max);
    let closing = dist(p(n - 1), p(0));
    let closed = n > 2 && closing <= 2.0 * max_seg;
    let mut l = vec![0.0; n];
    for (k, s) in seg.iter().enumerate() {
        l[k] += 0.5 * s;
        l[k + 1] += 0.5 * s;
    }
    if closed {
        l[n - 1] += 0.5 * closing;
        l[0] += 0.5 * closing;
    }
    l
}

impl InterfaceCondition {
    /// The damping vector (N s/m per flat entry) for interface reference coordinates
    /// `coords` (m, flat), or `None` for Dirichlet–Neumann. Errors name the field and the fix.
    pub fn damping_vector(&self, coords: &[f64]) -> Result<Option<Vec<f64>>, CouplingError> {
        match self {
            InterfaceCondition::DirichletNeumann => Ok(None),
            InterfaceCondition::RobinNeumann { damping } => {
                let v = match damping {
                    InterfaceDamping::PerArea(a0) => {
                        if !(a0.is_finite() && *a0 > 0.0) {
                            return Err(CouplingError::Config(format!(
                                "Robin–Neumann damping per area α₀ = {a0} Pa s/m must be positive and \
                                 finite (≈ μ/a, the fluid's resistance per area of the particle's low modes)"
                            )));
                        }
                        lumped_interface_lengths(coords)
                            .iter()
                            .flat_map(|l| [a0 * l, a0 * l])
                            .collect::<Vec<f64>>()
                    }
                    InterfaceDamping::Nodal(v) => {
                        if v.len() != coords.len() {
                            return Err(CouplingError::Config(format!(
                                "Robin–Neumann nodal damping has {} entries, expected {} (one per flat \
                                 interface entry)",
                                v.len(),
                                coords.len()
                            )));
                        }
                        if let Some(k) = v.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
                            return Err(CouplingError::Config(format!(
                                "Robin–Neumann nodal damping entry {k} = {} must be finite and ≥ 0 (N s/m)",
                                v[k]
                            )));
                        }
                        v.clone()
                    }
                };
                Ok(Some(v))
            }
        }
    }
}

/// Coupling parameters.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CouplingConfig {
    /// Scheme.
    pub scheme: SchemeKind,
    /// Cap on coupling iterations per window (preCICE `max-iterations`).
    pub max_iterations: usize,
    /// Minimum iterations before convergence may be declared (preCICE `min-iterations`).
    pub min_iterations: usize,
    /// Criterion on the displacement residual (m). Default: relative 1e-6 of the window
    /// increment, absolute 1e-15 m.
    pub displacement_convergence: ConvergenceCriterion,
    /// Criterion on the force residual (N/m), parallel-implicit only. Default relative 1e-6 of
    /// the largest force norm of the run, absolute 1e-18 N/m.
    pub force_convergence: ConvergenceCriterion,
    /// A window stops early as not converged when a residual block exceeds this factor times
    /// the larger of its first two iteration norms (divergence; default 1e8).
    pub divergence_factor: f64,
    /// Diagnostic: evaluate the first iteration of every window twice (restore in between) and
    /// report `‖H₁ − H₂‖/‖H‖` in [`WindowReport::repeatability`]. A participant whose
    /// `restore` is incomplete, or whose solves are not deterministic, gives a non-zero value —
    /// and quasi-Newton columns built from such a map are noise. Costs one extra evaluation.
    pub repeatability_probe: bool,
    /// Extrapolation order of the initial guess (0 or 1).
    pub extrapolation_order: usize,
    /// Geometry coupling.
    pub geometry: GeometryCoupling,
    /// Interface condition of the solid (default Dirichlet–Neumann).
    #[serde(default)]
    pub interface_condition: InterfaceCondition,
    /// When a participant fails on an iterate (e.g. the solid's Newton on the forces of a wild
    /// velocity iterate), the coupler restores both and retries halfway between that iterate
    /// and the last one evaluated (the window-start state for the first), up to this many
    /// times per window, before the window fails. Convergence is still judged only on
    /// evaluated iterates. Default 4; 0 = fail at once (the former behaviour).
    #[serde(default = "default_backtracks")]
    pub max_backtracks: usize,
    /// Error control of the window size (`None`: the caller's dt is taken as it is).
    #[serde(default)]
    pub time_error: Option<TimeErrorControl>,
}

fn default_backtracks() -> usize {
    4
}

impl Default for CouplingConfig {
    fn default() -> Self {
        Self {
            scheme: SchemeKind::SerialImplicit,
            max_iterations: 50,
            min_iterations: 1,
            displacement_convergence: ConvergenceCriterion::relative_increment(1e-6)
                .with_absolute(1e-15),
            force_convergence: ConvergenceCriterion::relative_running_max(1e-6)
                .with_absolute(1e-18),
            divergence_factor: 1e8,
            repeatability_probe: false,
            extrapolation_order: 1,
            geometry: GeometryCoupling::default(),
            interface_condition: InterfaceCondition::DirichletNeumann,
            max_backtracks: default_backtracks(),
            time_error: None,
        }
    }
}

/// Interface data at a window end (SI, flat vectors).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InterfaceState {
    /// Displacement from the reference configuration, m.
    pub displacement: Vec<f64>,
    /// Velocity, m/s.
    pub velocity: Vec<f64>,
    /// Nodal force of the fluid on the particle, N/m.
    pub forces: Vec<f64>,
}

impl InterfaceState {
    /// All zeros for `n` flat entries.
    pub fn zeros(n: usize) -> Self {
        Self {
            displacement: vec![0.0; n],
            velocity: vec![0.0; n],
            forces: vec![0.0; n],
        }
    }
}

/// Which fixed-point map an implicit scheme iterates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FixedPointMap {
    /// `d ↦ S(F(d))`.
    Serial,
    /// `[d | f] ↦ [S(f) | F(d)]`.
    Parallel,
}

impl Coupler {
    /// The scheme's loop for one window: returns the converged evaluation (not yet accepted).
    pub(crate) fn run_scheme(&mut self, run: &mut WindowRun) -> Result<Evaluation, CouplingError> {
        match self.config.scheme {
            SchemeKind::Explicit => self.explicit(run),
            SchemeKind::SerialImplicit => self.iterate(run, FixedPointMap::Serial),
            SchemeKind::ParallelImplicit => self.iterate(run, FixedPointMap::Parallel),
        }
    }

    /// Explicit: the mesh at the predicted interface, one fluid and one solid solve.
    fn explicit(&mut self, run: &mut WindowRun) -> Result<Evaluation, CouplingError> {
        let x = run.prediction.displacement.clone();
        if self.config.geometry != GeometryCoupling::Implicit {
            self.mesh(run, &x)?;
        }
        let e = self.evaluate(run, 1, &x, FixedPointMap::Serial)?;
        self.convergence(run, 1, &x, &e.x_tilde)?;
        Ok(e)
    }

    /// The implicit loop shared by the serial and parallel schemes.
    fn iterate(
        &mut self,
        run: &mut WindowRun,
        map: FixedPointMap,
    ) -> Result<Evaluation, CouplingError> {
        let stack = |s: &InterfaceState| -> Vec<f64> {
            match map {
                FixedPointMap::Serial => s.displacement.clone(),
                FixedPointMap::Parallel => {
                    s.displacement.iter().chain(&s.forces).copied().collect()
                }
            }
        };
        let mut x = stack(&run.prediction);
        // Backtracking target: the last iterate both participants evaluated.
        let mut x_last = stack(&run.accepted);
        let implicit = self.config.geometry == GeometryCoupling::Implicit;
        if !implicit {
            let start = run.accepted.displacement.clone();
            self.mesh(run, &start)?;
        }
        for it in 1..=self.config.max_iterations {
            let e = self.evaluate_guarded(run, it, &mut x, &mut x_last, map)?;
            if self.convergence(run, it, &x, &e.x_tilde)? {
                let corrected = self.config.geometry == GeometryCoupling::Corrected;
                if !corrected || run.report.geometry_passes >= 2 {
                    return Ok(e);
                }
                // First pass converged on the window-start mesh: place the mesh at the
                // converged interface and converge again on it.
                self.mesh(run, &e.motion.displacement)?;
                self.new_pass(run);
                debug!(window = self.window, iteration = it, "geometry pass 2");
                x = e.x_tilde;
                continue;
            }
            x = self.accelerate(run, it, &x, &e.x_tilde)?;
        }
        let residual_norms = run
            .report
            .residual_norms
            .last()
            .cloned()
            .unwrap_or_default();
        warn!(window = self.window, iterations = self.config.max_iterations, residuals = ?residual_norms, "coupling window did not converge");
        Err(CouplingError::NotConverged {
            window: self.window,
            time: self.time,
            iterations: self.config.max_iterations,
            residual_norms,
        })
    }
}
