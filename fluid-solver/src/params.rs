//! Physical parameters, effect flags and boundary conditions of the fluid solver (all SI).

use std::sync::Arc;

use crate::error::FluidError;

/// Fluid properties and the scales used to nondimensionalise internally.
///
/// Internally lengths are divided by `length_scale` (a), velocities by
/// `velocity_scale` (U0), stresses by μU0/a, time by a/U0 (docs/model.md §11).
#[derive(Clone, Debug, PartialEq)]
pub struct FluidParams {
    /// Fluid density ρ_f, kg/m³.
    pub density: f64,
    /// Dynamic viscosity μ, Pa s.
    pub viscosity: f64,
    /// Fluid permittivity ε_f, F/m.
    pub permittivity: f64,
    /// Particle zeta potential ζ_p, V (used when `electrophoresis` is on).
    pub zeta_particle: f64,
    /// Wall zeta potential ζ_w, V (used when `electroosmosis` is on).
    pub zeta_wall: f64,
    /// Length scale a, m (e.g. the particle radius).
    pub length_scale: f64,
    /// Velocity scale U0, m/s (e.g. ε|ζ_p|E/μ).
    pub velocity_scale: f64,
}

impl FluidParams {
    /// The seed's water-like fluid (docs/model.md §13): ρ = 1000 kg/m³, μ = 1e-3 Pa s,
    /// ε = 7.08e-10 F/m, ζ_p = −50 mV, ζ_w = 0, a = 1 µm, U0 = ε|ζ_p|E/μ at E = 10 kV/m.
    pub fn seed_water() -> Self {
        let (eps, mu, zeta) = (7.08e-10, 1e-3, -0.05);
        FluidParams {
            density: 1000.0,
            viscosity: mu,
            permittivity: eps,
            zeta_particle: zeta,
            zeta_wall: 0.0,
            length_scale: 1e-6,
            velocity_scale: eps * (zeta as f64).abs() * 1e4 / mu,
        }
    }

    /// Reynolds number ρ U0 a / μ.
    pub fn reynolds(&self) -> f64 {
        self.density * self.velocity_scale * self.length_scale / self.viscosity
    }

    /// Stress scale μ U0 / a, Pa.
    pub fn stress_scale(&self) -> f64 {
        self.viscosity * self.velocity_scale / self.length_scale
    }

    /// Force-per-depth scale μ U0, N/m (a stress times a length).
    pub fn force_scale(&self) -> f64 {
        self.viscosity * self.velocity_scale
    }

    /// Time scale a / U0, s.
    pub fn time_scale(&self) -> f64 {
        self.length_scale / self.velocity_scale
    }

    /// Check every field is finite and in range.
    pub fn validate(&self) -> Result<(), FluidError> {
        let pos = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FluidError::InvalidParameter {
                    field,
                    message: format!("must be finite and > 0, got {v}"),
                })
            }
        };
        let fin = |field: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(FluidError::InvalidParameter {
                    field,
                    message: format!("must be finite, got {v}"),
                })
            }
        };
        pos("viscosity", self.viscosity)?;
        pos("length_scale", self.length_scale)?;
        pos("velocity_scale", self.velocity_scale)?;
        fin("zeta_particle", self.zeta_particle)?;
        fin("zeta_wall", self.zeta_wall)?;
        if !(self.density.is_finite() && self.density >= 0.0) {
            return Err(FluidError::InvalidParameter {
                field: "density",
                message: format!("must be finite and >= 0, got {}", self.density),
            });
        }
        if !(self.permittivity.is_finite() && self.permittivity >= 0.0) {
            return Err(FluidError::InvalidParameter {
                field: "permittivity",
                message: format!("must be finite and >= 0, got {}", self.permittivity),
            });
        }
        Ok(())
    }
}

/// Which physics the scene calls for (docs/model.md §10). Only these are assembled and solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FluidEffects {
    /// Solve the potential φ (needed by the three below).
    pub electric: bool,
    /// Smoluchowski slip on the particle (ζ_p).
    pub electrophoresis: bool,
    /// Smoluchowski slip on the walls (ζ_w).
    pub electroosmosis: bool,
    /// Maxwell stress σ_E·n in the interface forces.
    pub dep: bool,
    /// ρ_f ∂u/∂t (BDF1/BDF2); otherwise steady Stokes every call.
    pub fluid_inertia: bool,
    /// Navier–Stokes convection ((u − u_mesh)·∇)u, Newton with a Picard start.
    pub convection: bool,
    /// Moving walls (imposed shear).
    pub shear_flow: bool,
    /// Imposed inflow profile or pressure drop.
    pub pressure_flow: bool,
}

impl FluidEffects {
    /// The seed's electrokinetic fluid: electric field, particle slip and DEP, steady Stokes.
    pub fn electrokinetic_dep() -> Self {
        FluidEffects {
            electric: true,
            electrophoresis: true,
            dep: true,
            ..Default::default()
        }
    }

    /// True if any effect needs the potential.
    pub fn needs_potential(&self) -> bool {
        self.electric || self.electrophoresis || self.electroosmosis || self.dep
    }

    /// Reject inconsistent combinations with a message naming the missing flag.
    pub fn validate(&self) -> Result<(), FluidError> {
        let need = |on: bool, dep_on: bool, field: &'static str, needs: &str| {
            if on && !dep_on {
                Err(FluidError::InvalidParameter {
                    field,
                    message: format!("requires `{needs}`: switch it on too"),
                })
            } else {
                Ok(())
            }
        };
        need(
            self.electrophoresis,
            self.electric,
            "electrophoresis",
            "electric",
        )?;
        need(
            self.electroosmosis,
            self.electric,
            "electroosmosis",
            "electric",
        )?;
        need(self.dep, self.electric, "dep", "electric")?;
        need(
            self.convection,
            self.fluid_inertia,
            "convection",
            "fluid_inertia",
        )?;
        Ok(())
    }
}

/// A velocity field given as a function of position (m → m/s).
pub type VelocityFn = Arc<dyn Fn([f64; 2]) -> [f64; 2] + Send + Sync>;

/// Prescribed inflow velocity.
#[derive(Clone)]
pub enum InflowProfile {
    /// Parabolic profile across the (straight) part, directed along the inward normal,
    /// with centreline speed `max_velocity` (m/s).
    Parabolic { max_velocity: f64 },
    /// Uniform velocity vector, m/s.
    Uniform { velocity: [f64; 2] },
    /// Any velocity field u(x) (x in m, u in m/s).
    Field(VelocityFn),
}

impl std::fmt::Debug for InflowProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InflowProfile::Parabolic { max_velocity } => {
                write!(f, "Parabolic {{ max_velocity: {max_velocity} }}")
            }
            InflowProfile::Uniform { velocity } => {
                write!(f, "Uniform {{ velocity: {velocity:?} }}")
            }
            InflowProfile::Field(_) => write!(f, "Field(<fn>)"),
        }
    }
}

/// What happens on one boundary part.
#[derive(Clone, Debug)]
pub enum FluidBoundaryKind {
    /// Rigid wall: no slip, plus the Smoluchowski slip (ε ζ_w/μ)(I − nn)∇φ when
    /// `electroosmosis` is on.
    Wall,
    /// Wall moving tangentially with `velocity` (m/s) (imposed shear; needs `shear_flow`),
    /// plus EOF slip when `electroosmosis` is on.
    MovingWall { velocity: [f64; 2] },
    /// The particle surface: u = interface velocity (from the coupler) plus
    /// (ε ζ_p/μ)(I − nn)∇φ when `electrophoresis` is on. Forces are reported here.
    Interface,
    /// Opening, "normal flow, normal traction −p n": tangential velocity zero, normal
    /// traction `−pressure·n` (Pa). The part must be straight and axis-aligned.
    NormalFlow { pressure: f64 },
    /// Plain do-nothing in the stress form: traction σ·n = −pressure·n (Pa), both
    /// components natural. (Not the "Laplacian" do-nothing μ∂u/∂n − pn = 0, which
    /// would leave a developed profile unchanged; use `NormalFlow` for outflows of
    /// developed channel flow.)
    TractionFree { pressure: f64 },
    /// Imposed inflow velocity (needs `pressure_flow`).
    Inflow(InflowProfile),
}

/// Boundary conditions of the flow, by part name. Parts of the mesh not listed are an error.
#[derive(Clone, Debug, Default)]
pub struct FlowBoundaryConditions {
    /// `(part name, kind)`.
    pub parts: Vec<(String, FluidBoundaryKind)>,
}

impl FlowBoundaryConditions {
    /// The seed's channel: walls `wall_bottom`/`wall_top`, openings `inlet`/`outlet`
    /// with normal flow and zero pressure, particle `interface`.
    pub fn seed_channel() -> Self {
        FlowBoundaryConditions {
            parts: vec![
                (
                    "inlet".into(),
                    FluidBoundaryKind::NormalFlow { pressure: 0.0 },
                ),
                (
                    "outlet".into(),
                    FluidBoundaryKind::NormalFlow { pressure: 0.0 },
                ),
                ("wall_bottom".into(), FluidBoundaryKind::Wall),
                ("wall_top".into(), FluidBoundaryKind::Wall),
                ("interface".into(), FluidBoundaryKind::Interface),
            ],
        }
    }

    /// Add or replace the condition on one part.
    pub fn with(mut self, part: &str, kind: FluidBoundaryKind) -> Self {
        self.parts.retain(|(p, _)| p != part);
        self.parts.push((part.to_string(), kind));
        self
    }
}

/// Potential boundary conditions: Dirichlet values (V) on named parts; every other
/// part is insulating (n·∇φ = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct ElectricBoundaryConditions {
    /// `(part name, potential in V)`.
    pub fixed: Vec<(String, f64)>,
}

impl ElectricBoundaryConditions {
    /// φ = 0 on `inlet`, φ = `outlet_potential` (V) on `outlet` (φ0 = E·L).
    pub fn inlet_outlet(outlet_potential: f64) -> Self {
        ElectricBoundaryConditions {
            fixed: vec![("inlet".into(), 0.0), ("outlet".into(), outlet_potential)],
        }
    }
}

/// Time discretisation of ρ ∂u/∂t.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TimeScheme {
    /// Backward Euler.
    Bdf1,
    /// Second-order BDF (variable step); the first step after a start or remesh is BDF1.
    #[default]
    Bdf2,
}

/// Solver controls (not physics).
#[derive(Clone, Debug, PartialEq)]
pub struct FluidSolverOptions {
    /// BDF order used when `fluid_inertia` is on.
    pub time_scheme: TimeScheme,
    /// Picard iterations before switching to Newton (convection only).
    pub picard_iterations: usize,
    /// Maximum nonlinear iterations (convection only).
    pub max_nonlinear_iterations: usize,
    /// Relative tolerance on the nonlinear update ‖δu‖/‖u‖ (convection only).
    pub nonlinear_tolerance: f64,
    /// Parallelism of the sparse factorisations. Default one thread: on this 2-core
    /// machine shared with other jobs, two threads made the Stokes refactorisation
    /// 1.3–1.6× slower at 22k and 306k unknowns (measured at load 8, see the fluid
    /// bench); `Parallelism::Auto { threads: 2, min_dofs }` uses them above a size.
    pub parallelism: fem_kernel::linsolve::Parallelism,
    /// Navier–Stokes: correct each iterate with a factor held from an earlier
    /// iteration or solve while it contracts (the Stokes LDLᵀ first, then an LU of the
    /// Picard/Newton matrix; see `FluidSolver`'s Navier–Stokes solve). `false`
    /// refactorises the Picard/Newton matrix at every iteration (the reference path).
    pub reuse_nonlinear_factor: bool,
    /// Stokes ordering: eliminate the pressure of each constrained vertex after a free
    /// edge node ([`crate::stokes::TaylorHoodDofs::saddle_groups`]) so that no LDLᵀ pivot
    /// is regularised and a solve needs no refinement step (fig. 7b: 6.6 instead of
    /// ~15 ms per coupling iteration). On by default (issue 18): the default scene's U_p
    /// and bend are the same to 10 digits as without it. (It was off while the hard case
    /// G0 = 12.5 Pa / 30 kV/m of `tests/tests/hard_cases.rs` ran the plain neo-Hookean law
    /// with lagged geometry, where a round-off change inverted a solid element near
    /// 1.7 ms; that case now runs the stabilised law with implicit geometry.) `false`:
    /// node groups only, a few regularised pivots and one refinement step per solve.
    pub pair_constrained_pressures: bool,
    /// BDF1 steps taken before BDF2 (at least 1). A fluid on a mesh moved by a coupled solid
    /// takes `fem_kernel::bdf::INTERFACE_START_STEPS`, the start rule of the mesh velocity and
    /// of the solid's interface velocity, so that ∂u/∂t, the mesh velocity and the no-slip
    /// velocity are the same formula in every step (`fluid-solver/tests/gcl.rs`: a shear
    /// flow drifts by 1.4e-4 in the second step with a mismatched start). Default 1.
    pub bdf_start_steps: usize,
    /// [`crate::FluidSolver::prepare`]: when the geometry changed, solve the potential on a
    /// second thread while this one assembles and factorises the Stokes matrix (the two
    /// depend only on the mesh; the results are the same bits either way). Default off
    /// here; `cases` turns it on for a run that has the process to itself (not for the
    /// members of a batch run two at a time). Measured on the 2-core Zen 5 machine (README
    /// "Speed", 24 Dec, 11 interleaved pairs of the default `ekfsi bench`): at load <= 3
    /// the median wall time 17.3 -> 15.5 s (6 of 8 pairs faster); at load 5-6, with the
    /// second core busy, 38.0 -> 42.6 s; user CPU ~0.5 s higher. Earlier, on the old
    /// machine at load 13-14: 59.4 -> 74.4 s.
    pub overlap_potential: bool,
    /// [`crate::FluidSolver::new`]: start the Stokes solver's fill-reducing ordering and
    /// symbolic analysis on a second thread, and build the scatter map and assemble the
    /// first matrix on this one meanwhile (once per mesh; the factors are the same bits,
    /// `fem_kernel::linsolve::SparseSolver::analyse_in_background`). Default off here,
    /// like `overlap_potential`; `cases` and the Stokes bench turn it on (README "Speed").
    pub analyse_in_background: bool,
    /// Stokes path: when the mesh moves again within a window, solve on the new geometry
    /// with the LDLᵀ factor of an earlier geometry of the window as GMRES preconditioner,
    /// to the direct solve's backward error (1e-12, `fem_kernel::linsolve::SparseSolver::
    /// solve_with_held_factor`), spending at most this many triangular-solve pairs per
    /// solve; a solve that does not get there refactorises. Every window factorises its
    /// first geometry (so a run resumed from a checkpoint takes the same path, bit for
    /// bit). 0 (default): factorise at every geometry. It pays where every geometry gets
    /// one solve (implicit geometry: the mesh moves every coupling iteration, by less and
    /// less): fig. 7b with `time.tolerance = 1e-3`, 3.2 GMRES iterations per held solve
    /// at most geometries, ~10 % less CPU over the run (README "Speed"). With the
    /// corrected geometry the second pass moves the mesh by a whole window's motion (4–11
    /// iterations) for about two solves: refactorising is cheaper, so `cases` turns this
    /// on for implicit geometry only.
    pub held_factor_iterations: usize,
    /// The held factor serves a new geometry only when the mesh moved from the factor's
    /// by at most this: the largest `‖F − I‖` (Frobenius) of the element maps between the
    /// two. Measured on fig. 7b with implicit geometry: shift below 0.01, 3.2 GMRES
    /// iterations per solve; 0.01–0.02, 5.1; ~0.05, 6.7; ~0.12, 9.4 (each iteration gains
    /// ~1.5 digits). Default unbounded: refactorising above 0.02 was not faster in
    /// interleaved runs (README "Speed"); the iteration limit bounds the waste.
    pub held_factor_max_shift: f64,
}

impl Default for FluidSolverOptions {
    fn default() -> Self {
        FluidSolverOptions {
            time_scheme: TimeScheme::Bdf2,
            picard_iterations: 3,
            max_nonlinear_iterations: 30,
            nonlinear_tolerance: 1e-10,
            parallelism: fem_kernel::linsolve::Parallelism::Sequential,
            reuse_nonlinear_factor: true,
            pair_constrained_pressures: true,
            bdf_start_steps: 1,
            overlap_potential: false,
            analyse_in_background: false,
            held_factor_iterations: 0,
            held_factor_max_shift: f64::INFINITY,
        }
    }
}
