//! The Turek–Hron FSI benchmark (Turek & Hron 2006): a St. Venant–Kirchhoff flag behind a
//! rigid cylinder in a channel flow, coupled through the project's coupler (serial-implicit,
//! IQN-ILS) with harmonic-extension mesh motion — the whole partitioned chain on a
//! problem with published numbers.
//!
//! Geometry and meshes: [`fem_kernel::meshgen::turek_hron`]. Physics (SI):
//!
//! | case | Ū (m/s) | Re = ŪD/ν | ρ_s (kg/m³) | μ_s (Pa) | ν_s | reference (paper, Tables 7/12) |
//! |---|---|---|---|---|---|---|
//! | FSI1 | 0.2 | 20 | 1000 | 0.5e6 | 0.4 | steady: u(A) = (0.0227e-3, 0.8209e-3) m, drag 14.295, lift 0.7638 N/m |
//! | FSI2 | 1.0 | 100 | 10000 | 0.5e6 | 0.4 | u_y(A) = 1.23e-3 ± 80.6e-3 m at 2.0 Hz |
//! | FSI3 | 2.0 | 200 | 1000 | 2.0e6 | 0.4 | u_y(A) = 1.48e-3 ± 34.38e-3 m at 5.3 Hz, drag 457.3 ± 22.66, lift 2.22 ± 149.78 |
//!
//! Fluid ρ_f = 1000 kg/m³, ν_f = 1e-3 m²/s (μ = 1 Pa s), D = 0.1 m; inflow
//! `ū(0, y) = 1.5 Ū y(H − y)/(H/2)²`, for the unsteady cases ramped up smoothly as in the
//! paper, `ū(t) = ū (1 − cos(πt/2))/2` for `t < 2 s`; outlet "normal flow, zero normal
//! traction"; no slip on the walls and the cylinder. No gravity on the flag.
//!
//! Drag and lift are the forces of the fluid on the WHOLE body (cylinder + flag), as in the
//! paper. Both come from the fluid solver's variationally consistent residual forces: the
//! solver sees ONE interface part, the flag faces (in the coupler's interface order, first)
//! followed by the cylinder arc (at rest), so the cylinder's force is the same residual
//! evaluation as the flag's; only the flag's forces go to the solid.
//!
//! FSI1 is steady; it is solved as ONE coupled window of a steady problem: steady
//! Navier–Stokes on the mesh moved to the current flag shape, quasi-static SVK solid,
//! serial-implicit fixed point on the flag displacement accelerated by IQN-ILS. A
//! pseudo-transient run would need ~10³ physical windows to settle the flag's slowly damped
//! oscillation; the steady coupled solve needs one window of a few coupling iterations and
//! gives the fixed point exactly (up to the coupling tolerance).
//!
//! FSI2/FSI3: fluid BDF2 on the moving mesh (ALE, mesh velocity BDF2 of the node positions),
//! solid BDF2 (its interface velocity the same formula as the mesh velocity; Newmark average
//! acceleration as an option), implicit geometry coupling.
//!
//! Measured (2-core machine; details in `tests/tests/turek_hron.rs`): FSI1 at resolution 2.5
//! (21.6k fluid nodes, 6 coupling iterations, 17 s): u(A) −0.04 % / −1.8 %, drag −0.015 %,
//! lift +0.13 %. FSI3 at resolution 1.5, dt = 5 ms, solid BDF2, to 6 s (12–15 min): u_y(A) =
//! 1.684 ± 34.317 mm at 5.390 Hz (paper 1.48 ± 34.38 at 5.3), drag 456.88 ± 24.83 N/m
//! (457.3 ± 22.66), lift −4.33 ± 156.68 N/m (2.22 ± 149.78), 7.1 coupling iterations per
//! window in the periodic state; the dt and mesh ladders: README "Turek–Hron FSI3 against
//! the paper".
//!
//! The benchmark uses the scene runs' fluid and solid adapters (`adapters/`) and time loop
//! (`run/runner.rs`, with its own probe: point-A displacement, drag and lift). Deviation from
//! [`crate::system`]: the domain motion is the bare harmonic extension
//! ([`FixedBoundaryMotion`]: every outer boundary node fixed, no window, no remeshing), as the
//! benchmark asks, and the fluid solver's interface has the extra cylinder nodes.

// `!(x > y)` is deliberate (NaN must fail); Newmark updates index several arrays at once.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use crate::error::CommandError;
use crate::outputs::files::{self, FolderMode, CHECKPOINT_FILE, RESOLVED_SCENE_FILE};
use crate::run::runner::{
    drive, CoupledStepper, FailureKind, Observation, Probe, RunError, RunOptions, Schedule,
    WindowFailure, WindowReport,
};
use crate::run::stepper::FsiCheckpoint;
use coupler::{ConvergenceCriterion, Coupler, CouplingConfig, SchemeKind};
use fem_kernel::meshgen::{mesh_turek_hron, TurekHronGeometry, TurekHronMesh, TurekHronSizing};
use fluid_solver::{
    FlowBoundaryConditions, FluidBoundaryKind, FluidEffects, FluidParams, FluidSolver,
    FluidSolverOptions, InflowProfile,
};
use mesh_mover::{ExtensionBoundary, ExtensionParams, HarmonicExtension};
use serde::{Deserialize, Serialize};
use solid_solver::{
    HyperelasticSolid, MaterialModel, NewtonSettings, SolidConfig, Support, TimeIntegration,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use crate::adapters::fluid::{FixedBoundaryMotion, FluidSide, SharedFluid};
use crate::adapters::lock;
use crate::adapters::solid::{SharedSolid, SolidSide};

/// Which benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TurekHronCase {
    /// Steady, Re = 20.
    Fsi1,
    /// Periodic, Re = 100, heavy flag.
    Fsi2,
    /// Periodic, Re = 200.
    Fsi3,
}

/// Published reference values (Turek & Hron 2006).
pub mod reference {
    /// FSI1 u(A) (m).
    pub const FSI1_DISPLACEMENT_A: [f64; 2] = [0.0227e-3, 0.8209e-3];
    /// FSI1 drag on cylinder + flag (N/m).
    pub const FSI1_DRAG: f64 = 14.295;
    /// FSI1 lift on cylinder + flag (N/m).
    pub const FSI1_LIFT: f64 = 0.7638;
    /// FSI3 u_y(A): mean, amplitude (m), frequency (Hz).
    pub const FSI3_UY_A: (f64, f64, f64) = (1.48e-3, 34.38e-3, 5.3);
    /// FSI3 u_x(A): mean, amplitude (m), frequency (Hz).
    pub const FSI3_UX_A: (f64, f64, f64) = (-2.69e-3, 2.53e-3, 10.9);
    /// FSI3 drag: mean, amplitude (N/m), frequency (Hz).
    pub const FSI3_DRAG: (f64, f64, f64) = (457.3, 22.66, 10.9);
    /// FSI3 lift: mean, amplitude (N/m), frequency (Hz).
    pub const FSI3_LIFT: (f64, f64, f64) = (2.22, 149.78, 5.3);
    /// FSI2 u_y(A): mean, amplitude (m), frequency (Hz).
    pub const FSI2_UY_A: (f64, f64, f64) = (1.23e-3, 80.6e-3, 2.0);
}

impl TurekHronCase {
    /// Parse "fsi1", "fsi2", "fsi3" (case-insensitive).
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "fsi1" => Ok(TurekHronCase::Fsi1),
            "fsi2" => Ok(TurekHronCase::Fsi2),
            "fsi3" => Ok(TurekHronCase::Fsi3),
            other => Err(format!(
                "benchmark case '{other}' is unknown: use fsi1, fsi2 or fsi3"
            )),
        }
    }

    /// Mean inflow velocity Ū (m/s).
    pub fn mean_inflow(self) -> f64 {
        match self {
            TurekHronCase::Fsi1 => 0.2,
            TurekHronCase::Fsi2 => 1.0,
            TurekHronCase::Fsi3 => 2.0,
        }
    }

    /// Solid density ρ_s (kg/m³).
    pub fn solid_density(self) -> f64 {
        match self {
            TurekHronCase::Fsi2 => 10_000.0,
            _ => 1000.0,
        }
    }

    /// Solid shear modulus μ_s (Pa).
    pub fn solid_shear_modulus(self) -> f64 {
        match self {
            TurekHronCase::Fsi3 => 2.0e6,
            _ => 0.5e6,
        }
    }

    /// Steady case?
    pub fn is_steady(self) -> bool {
        self == TurekHronCase::Fsi1
    }
}

/// Fluid density ρ_f (kg/m³).
pub const FLUID_DENSITY: f64 = 1000.0;
/// Fluid dynamic viscosity μ_f = ρ_f ν_f (Pa s), ν_f = 1e-3 m²/s.
pub const FLUID_VISCOSITY: f64 = 1.0;
/// Solid Poisson ratio ν_s.
pub const SOLID_POISSON: f64 = 0.4;

/// Knobs of a benchmark run.
#[derive(Clone, Debug, PartialEq)]
pub struct TurekHronOptions {
    /// The case.
    pub case: TurekHronCase,
    /// Mesh resolution (see [`TurekHronSizing::from_resolution`]).
    pub resolution: f64,
    /// Time step (s); ignored for FSI1.
    pub dt: f64,
    /// End time (s); ignored for FSI1.
    pub end_time: f64,
    /// Inflow ramp duration (s): `ū (1 − cos(π t/T))/2` for `t < T` (paper: 2 s). 0: none.
    pub ramp_time: f64,
    /// Coupling tolerance: displacement residual relative to the window increment.
    pub coupling_tolerance: f64,
    /// Cap on coupling iterations per window.
    pub max_coupling_iterations: usize,
    /// Solid time integration of the unsteady cases.
    pub solid_integrator: TimeIntegration,
    /// Explicit mesh sizes (overrides `resolution` when set).
    pub sizing: Option<TurekHronSizing>,
    /// Mean, amplitude and frequency are taken from the samples at `t ≥` this (s; 0: all),
    /// e.g. after a change of dt from a checkpoint (`ekfsi benchmark --from … --analyse-from`).
    pub analysis_start: f64,
}

impl TurekHronOptions {
    /// Defaults of a case: resolution 1.5; FSI1 tolerance 1e-6 (one window); FSI2/3
    /// dt = 5 ms (FSI2: 10 ms), end 10 s (FSI2: 15 s), tolerance 1e-3, solid BDF2.
    ///
    /// BDF2, not Newmark: the fluid's no-slip velocity on the flag is the solid integrator's
    /// interface velocity and the mesh velocity there is BDF2 of the node positions
    /// (`fem_kernel::bdf::INTERFACE_START_STEPS`: the two must be the same formula of the same
    /// displacement). Newmark's trapezoidal velocity is not, and its undamped 2Δt mode put a
    /// sawtooth of ±5–10 N/m on the lift (FSI3, resolution 1.5, dt = 5 and 2.5 ms), which
    /// ½(max − min) counts as amplitude (README "Turek–Hron FSI3").
    pub fn new(case: TurekHronCase) -> Self {
        TurekHronOptions {
            case,
            resolution: 1.5,
            dt: if case == TurekHronCase::Fsi2 {
                0.01
            } else {
                0.005
            },
            end_time: if case == TurekHronCase::Fsi2 {
                15.0
            } else {
                10.0
            },
            ramp_time: if case.is_steady() { 0.0 } else { 2.0 },
            coupling_tolerance: if case.is_steady() { 1e-6 } else { 1e-3 },
            max_coupling_iterations: if case.is_steady() { 100 } else { 60 },
            solid_integrator: TimeIntegration::Bdf2,
            sizing: None,
            analysis_start: 0.0,
        }
    }

    /// What a checkpoint must agree on to be resumed (the run folder's `scene.resolved.toml`,
    /// hashed into `checkpoint.bin`): case, mesh and ramp, the problem itself. How it is
    /// solved is left out: the step, the end time, the analysis start, the solid integrator
    /// and the coupling's tolerance and iteration cap, so a checkpointed run can go on at
    /// another dt, further, with the other solid integrator (Newmark and BDF2 keep the same
    /// levels: u, v, a and the previous u, v and step; the held tangent is refactorised when
    /// its mass coefficient differs) or to another coupling tolerance.
    pub fn resume_key(&self) -> String {
        format!(
            "# ekfsi benchmark (Turek–Hron): what a checkpoint of this run is resumed against\n\
             case = \"{:?}\"\nresolution = {:e}\nsizing = \"{:?}\"\nramp_time = {:e}\n",
            self.case, self.resolution, self.sizing, self.ramp_time,
        )
    }

    fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {v}: must be finite and > 0"))
            }
        };
        pos("resolution", self.resolution)?;
        pos("coupling_tolerance", self.coupling_tolerance)?;
        if !self.case.is_steady() {
            pos("dt (s)", self.dt)?;
            pos("end_time (s)", self.end_time)?;
        }
        if !(self.ramp_time.is_finite() && self.ramp_time >= 0.0) {
            return Err(format!(
                "ramp_time = {} s: must be finite and ≥ 0",
                self.ramp_time
            ));
        }
        if self.max_coupling_iterations == 0 {
            return Err("max_coupling_iterations = 0: give at least 1".into());
        }
        if !(self.analysis_start.is_finite() && self.analysis_start >= 0.0) {
            return Err(format!(
                "analysis_start = {} s: must be finite and ≥ 0",
                self.analysis_start
            ));
        }
        Ok(())
    }
}

/// Inflow ramp factor at time `t` (s): `(1 − cos(π t/T))/2` for `t < T`, else 1.
pub fn ramp_factor(t: f64, ramp_time: f64) -> f64 {
    if ramp_time > 0.0 && t < ramp_time {
        0.5 * (1.0 - (std::f64::consts::PI * t / ramp_time).cos())
    } else {
        1.0
    }
}

/// One sample of a run (SI); serialised as the probe's part of a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurekHronSample {
    /// Time (s); 0 for the steady FSI1 solve.
    pub time: f64,
    /// Displacement of point A (m).
    pub displacement_a: [f64; 2],
    /// Drag on cylinder + flag (N/m).
    pub drag: f64,
    /// Lift on cylinder + flag (N/m).
    pub lift: f64,
    /// The flag's part of (drag, lift) (N/m): the forces on the flag's interface nodes
    /// (the two attachment points included); the cylinder's part is the rest.
    pub flag_force: [f64; 2],
    /// Coupling iterations of the window.
    pub iterations: usize,
}

/// A set-up benchmark: meshes, participants, coupler.
pub struct TurekHronRun {
    /// Options it was built with.
    pub options: TurekHronOptions,
    /// Fluid side (its solver's interface: flag nodes, then cylinder nodes; the coupler's:
    /// the flag nodes).
    pub fluid: Arc<Mutex<FluidSide<FixedBoundaryMotion>>>,
    /// Solid side.
    pub solid: Arc<Mutex<SolidSide>>,
    /// The coupler.
    pub coupler: Coupler,
    /// Meshes and maps.
    pub mesh: TurekHronMesh,
    inflow_factor: Arc<AtomicU64>,
    /// Seconds spent meshing and setting up.
    pub setup_seconds: f64,
    /// Why the last window failed (the message of [`TurekHronRun::step`]).
    last_failure: Option<String>,
}

impl TurekHronRun {
    /// Mesh, build the solvers, the mesh motion and the coupler.
    pub fn new(options: TurekHronOptions) -> Result<Self, String> {
        let t0 = Instant::now();
        options.validate()?;
        let case = options.case;
        let geometry = TurekHronGeometry::standard();
        let sizing = options
            .sizing
            .unwrap_or_else(|| TurekHronSizing::from_resolution(options.resolution));
        let mesh = mesh_turek_hron(&geometry, &sizing).map_err(|e| format!("mesh: {e}"))?;
        // Fluid: cylinder + flag as one interface part (flag nodes first).
        let mut fluid_mesh = mesh.fluid.clone();
        let cyl = fluid_mesh.require_part("cylinder")?;
        let ifc = fluid_mesh.require_part("interface")?;
        for e in fluid_mesh.boundary.iter_mut() {
            if e.part == cyl {
                e.part = ifc;
            }
        }
        let mut body_nodes = mesh.interface.fluid_nodes.clone();
        body_nodes.extend_from_slice(&mesh.cylinder_nodes);
        let u_mean = case.mean_inflow();
        let h = geometry.channel_height;
        let inflow_factor = Arc::new(AtomicU64::new(
            ramp_factor(0.0, options.ramp_time).to_bits(),
        ));
        let factor = inflow_factor.clone();
        let profile = InflowProfile::Field(Arc::new(move |x: [f64; 2]| {
            let f = f64::from_bits(factor.load(Ordering::Relaxed));
            let y = x[1].clamp(0.0, h);
            [f * 1.5 * u_mean * y * (h - y) / (0.25 * h * h), 0.0]
        }));
        let bc = FlowBoundaryConditions {
            parts: vec![
                ("inlet".into(), FluidBoundaryKind::Inflow(profile)),
                (
                    "outlet".into(),
                    FluidBoundaryKind::NormalFlow { pressure: 0.0 },
                ),
                ("walls".into(), FluidBoundaryKind::Wall),
                ("cylinder".into(), FluidBoundaryKind::Wall),
                ("interface".into(), FluidBoundaryKind::Interface),
            ],
        };
        let params = FluidParams {
            density: FLUID_DENSITY,
            viscosity: FLUID_VISCOSITY,
            permittivity: 0.0,
            zeta_particle: 0.0,
            zeta_wall: 0.0,
            length_scale: 2.0 * geometry.cylinder_radius,
            velocity_scale: u_mean,
        };
        let effects = FluidEffects {
            fluid_inertia: true,
            convection: true,
            pressure_flow: true,
            ..Default::default()
        };
        let fluid_options = FluidSolverOptions {
            picard_iterations: 1,
            nonlinear_tolerance: if case.is_steady() { 1e-9 } else { 1e-8 },
            // The start rule of the mesh velocity and the solid's interface velocity.
            bdf_start_steps: fem_kernel::bdf::INTERFACE_START_STEPS,
            ..Default::default()
        };
        let solver = FluidSolver::new(
            fluid_mesh.clone(),
            body_nodes.clone(),
            params,
            effects,
            bc,
            None,
            fluid_options,
        )
        .map_err(|e| format!("fluid solver: {e}"))?;
        let boundary = ExtensionBoundary::from_parts(
            &fluid_mesh,
            &body_nodes,
            &[],
            &["inlet", "outlet", "walls"],
        )
        .map_err(|e| format!("mesh motion: {e}"))?;
        let extension = HarmonicExtension::new(&fluid_mesh, &boundary, ExtensionParams::default())
            .map_err(|e| format!("mesh motion: {e}"))?;
        let reference_interface: Vec<[f64; 2]> = mesh
            .interface
            .fluid_nodes
            .iter()
            .map(|&n| fluid_mesh.nodes[n])
            .collect();
        let mut side = FluidSide::new(
            solver,
            FixedBoundaryMotion::new(&fluid_mesh, extension, case.is_steady()),
            reference_interface,
        );
        side.steady = case.is_steady();
        let fluid = Arc::new(Mutex::new(side));
        // Solid.
        let integrator = if case.is_steady() {
            TimeIntegration::QuasiStatic
        } else {
            options.solid_integrator
        };
        let config = SolidConfig {
            material: MaterialModel::StVenantKirchhoff {
                shear_modulus: case.solid_shear_modulus(),
                poisson_ratio: SOLID_POISSON,
            },
            density: case.solid_density(),
            time_integration: integrator,
            supports: vec![Support::clamped("clamped")],
            gravity: [0.0, 0.0],
            tractions: vec![],
            // slender flag under large rotation (FSI2/3): accept the transient residual
            // growth of the full Newton step, as the CSM tests do
            newton: NewtonSettings {
                max_residual_growth: 1e5,
                ..NewtonSettings::default()
            },
            quadrature_degree: 4,
        };
        let model = HyperelasticSolid::new(
            mesh.solid.clone(),
            mesh.interface.solid_nodes.clone(),
            config,
        )
        .map_err(|e| format!("solid: {e}"))?;
        let solid = Arc::new(Mutex::new(SolidSide::new(
            Box::new(model),
            mesh.solid.clone(),
        )));
        // Coupler.
        let config = CouplingConfig {
            scheme: SchemeKind::SerialImplicit,
            max_iterations: options.max_coupling_iterations,
            displacement_convergence: ConvergenceCriterion::relative_increment(
                options.coupling_tolerance,
            )
            .with_absolute(1e-13),
            extrapolation_order: if case.is_steady() { 0 } else { 1 },
            geometry: coupler::scheme::GeometryCoupling::Implicit,
            ..Default::default()
        };
        use coupler::acceleration::{IqnIls, IqnIlsConfig};
        let acc = if case.is_steady() {
            // Weak coupling (stiff flag, Re = 20): the plain fixed point contracts fast, so
            // the unlearned step is the full one.
            IqnIlsConfig {
                initial_relaxation: 1.0,
                unlearned_relaxation: 1.0,
                ..Default::default()
            }
        } else {
            IqnIlsConfig {
                initial_relaxation: 0.05,
                unlearned_relaxation: 0.05,
                time_windows_reused: 10,
                max_used_iterations: 100,
                ..Default::default()
            }
        };
        let fl = coupler::transport::ParticipantLink::spawn_fluid(SharedFluid(fluid.clone()));
        let sl = coupler::transport::ParticipantLink::spawn_solid(SharedSolid(solid.clone()));
        let coupler = Coupler::new(config, fl, sl, Box::new(IqnIls::new(acc)))
            .map_err(|e| format!("coupler: {e}"))?;
        Ok(TurekHronRun {
            options,
            fluid,
            solid,
            coupler,
            mesh,
            inflow_factor,
            setup_seconds: t0.elapsed().as_secs_f64(),
            last_failure: None,
        })
    }

    /// Advance one coupled window of `dt` (s) (FSI1: the one steady window; `dt` only labels
    /// it). Returns the sample at its end.
    pub fn step(&mut self, dt: f64) -> Result<TurekHronSample, String> {
        let report = self.advance(dt)?;
        let mut s = self.sample()?;
        s.iterations = report.iterations;
        Ok(s)
    }

    /// Advance one coupled window of `dt` (s): the inflow ramp at its end, the coupler.
    fn advance(&mut self, dt: f64) -> Result<WindowReport, String> {
        let t_end = self.coupler.time() + dt;
        self.inflow_factor.store(
            ramp_factor(t_end, self.options.ramp_time).to_bits(),
            Ordering::Relaxed,
        );
        let report = self
            .coupler
            .advance(dt)
            .map_err(|e| format!("window at t = {t_end:.4} s: {e}"))?;
        if !report.converged {
            return Err(format!(
                "window at t = {t_end:.4} s did not converge in {} coupling iterations",
                report.iterations
            ));
        }
        Ok(report)
    }

    /// Current point-A displacement, drag and lift.
    pub fn sample(&self) -> Result<TurekHronSample, String> {
        let d = lock(&self.solid).model.displacement()[self.mesh.point_a_solid];
        let (f, flag_force) = {
            let fl = lock(&self.fluid);
            match fl.last_forces.as_ref() {
                Some(forces) => {
                    let total = forces.total();
                    let mut ff = [0.0; 2];
                    for v in &total[..fl.reference_interface.len()] {
                        ff[0] += v[0];
                        ff[1] += v[1];
                    }
                    (forces.net_force(), ff)
                }
                None => ([0.0; 2], [0.0; 2]),
            }
        };
        if !(d.iter().chain(&f).all(|v| v.is_finite())) {
            return Err(format!(
                "non-finite result at t = {}: u(A) = {d:?}, force = {f:?}",
                self.coupler.time()
            ));
        }
        Ok(TurekHronSample {
            time: self.coupler.time(),
            displacement_a: d,
            drag: f[0],
            lift: f[1],
            flag_force,
            iterations: 0,
        })
    }

    /// Mesh sizes: (fluid nodes, solid nodes, flag interface nodes).
    pub fn sizes(&self) -> (usize, usize, usize) {
        (
            self.mesh.fluid.n_nodes(),
            self.mesh.solid.n_nodes(),
            self.mesh.interface.len(),
        )
    }
}

/// The benchmark on the one time loop (`run/runner.rs`). Its windows are not retried at a
/// smaller step (the step is the benchmark's). Its checkpoint holds the solvers' states and the
/// coupler's history (no replay on resume), as a scene run's does.
impl CoupledStepper for TurekHronRun {
    fn step_window(&mut self, _t: f64, dt: f64) -> Result<WindowReport, WindowFailure> {
        self.advance(dt).map_err(|reason| {
            self.last_failure = Some(reason.clone());
            WindowFailure {
                reason,
                kind: FailureKind::Fatal,
            }
        })
    }
    fn save_checkpoint(&self) -> Result<Vec<u8>, String> {
        // The stepper's part of `checkpoint.bin`, as a scene run's (`run/stepper.rs`).
        let ck = FsiCheckpoint {
            coupler: self.coupler.checkpoint().to_bytes(),
            fluid: lock(&self.fluid).export_bytes()?,
            solid: lock(&self.solid).export_bytes()?,
        };
        bincode::serde::encode_to_vec(&ck, bincode::config::standard()).map_err(|e| e.to_string())
    }
    fn load_checkpoint(&mut self, bytes: &[u8]) -> Result<(), String> {
        let (ck, _): (FsiCheckpoint, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| format!("checkpoint: {e}"))?;
        lock(&self.fluid)
            .import_bytes(&ck.fluid)
            .map_err(|e| format!("checkpoint: fluid: {e}"))?;
        lock(&self.solid)
            .import_bytes(&ck.solid)
            .map_err(|e| format!("checkpoint: solid: {e}"))?;
        let stored = coupler::CouplerCheckpoint::from_bytes(&ck.coupler)
            .map_err(|e| format!("checkpoint: {e}"))?;
        self.coupler
            .restore_checkpoint(&stored)
            .map_err(|e| format!("checkpoint: coupler: {e}"))
    }
}

/// The benchmark's probe: point-A displacement, drag and lift after every window
/// ([`TurekHronRun::sample`]); with a file, `series.csv` (t, u_x(A), u_y(A), drag, lift,
/// coupling iterations) as it goes; unless quiet, a progress line on stderr every
/// `report_every` windows. Its checkpoint state is the samples so far (a resumed run's
/// `series.csv` is rewritten from them, then continued).
struct SampleProbe {
    samples: Vec<TurekHronSample>,
    /// `series.csv`, opened at the first sample of a fresh run or on resume.
    csv_path: Option<PathBuf>,
    csv: Option<std::fs::File>,
    /// With `keep_checkpoints`: the run folder, where every checkpoint is also copied to
    /// `checkpoint_t<time>.bin` (a start for `--from`).
    keep_in: Option<PathBuf>,
    quiet: bool,
    /// Windows between two progress lines (and flushes of the file).
    report_every: usize,
    /// Windows of the run (for the progress line): those of a resumed start plus the ones
    /// of `dt` from there to `end` (recomputed by `load`, as a `--from` may change dt).
    steps: usize,
    /// The run's end time and step (s), for `steps` after a resume.
    end_and_dt: (f64, f64),
    /// The start of the run (for the progress line).
    t0: Instant,
    /// A sample that could not be taken (non-finite): the run stops there.
    failure: Option<String>,
    /// The file could not be written.
    io_error: Option<String>,
}

impl SampleProbe {
    fn new(
        csv_path: Option<PathBuf>,
        quiet: bool,
        (end, dt): (f64, f64),
        report_every: usize,
        t0: Instant,
    ) -> Self {
        let steps = windows_to(0.0, end, dt);
        SampleProbe {
            samples: Vec::with_capacity(steps),
            csv_path,
            csv: None,
            quiet,
            report_every,
            steps,
            end_and_dt: (end, dt),
            t0,
            failure: None,
            io_error: None,
            keep_in: None,
        }
    }

    /// `series.csv` (header) created, if the probe has a path and no file yet.
    fn open_csv(&mut self) -> std::io::Result<()> {
        if let (None, Some(p)) = (&self.csv, &self.csv_path) {
            let mut f = std::fs::File::create(p)?;
            write!(
                f,
                "{}",
                files::header_line(&["t", "ux_a", "uy_a", "drag", "lift", "iterations"])
            )?;
            self.csv = Some(f);
        }
        Ok(())
    }

    /// `series.csv` from the samples so far (after a resume).
    fn rewrite_csv(&mut self) -> std::io::Result<()> {
        self.csv = None;
        self.open_csv()?;
        let samples = std::mem::take(&mut self.samples);
        for s in &samples {
            self.write_row(s, 1)?;
        }
        self.samples = samples;
        if let Some(f) = self.csv.as_mut() {
            f.flush()?;
        }
        Ok(())
    }

    fn write_row(&mut self, s: &TurekHronSample, k: usize) -> std::io::Result<()> {
        self.open_csv()?;
        if let Some(f) = self.csv.as_mut() {
            writeln!(
                f,
                "{:.6},{:.8e},{:.8e},{:.8e},{:.8e},{}",
                s.time, s.displacement_a[0], s.displacement_a[1], s.drag, s.lift, s.iterations
            )?;
            if k % self.report_every == 0 {
                f.flush()?;
            }
        }
        Ok(())
    }
}

/// Whole windows of `dt` from `t` to (the rounded) `end` (s), at least one from the start.
fn windows_to(t: f64, end: f64, dt: f64) -> usize {
    let n = ((end - t) / dt).round().max(0.0) as usize;
    if t == 0.0 {
        n.max(1)
    } else {
        n
    }
}

impl Probe<TurekHronRun> for SampleProbe {
    fn observe(&mut self, run: &mut TurekHronRun, at: &Observation<'_>) -> Result<(), RunError> {
        let Some(report) = at.report else {
            return Ok(());
        };
        let mut s = run.sample().map_err(|e| {
            self.failure = Some(e.clone());
            RunError::Failed(e)
        })?;
        s.iterations = report.iterations;
        let k = at.window;
        self.write_row(&s, k).map_err(|e| {
            self.io_error = Some(e.to_string());
            RunError::Failed(e.to_string())
        })?;
        self.samples.push(s);
        if !self.quiet && k % self.report_every == 0 {
            let recent = &self.samples[self.samples.len().saturating_sub(self.report_every)..];
            let it =
                recent.iter().map(|s| s.iterations).sum::<usize>() as f64 / recent.len() as f64;
            eprintln!(
                "t = {:.3} s ({k}/{}): u(A) = ({:+.4e}, {:+.4e}) m, drag {:.3}, lift {:+.3} N/m, {:.1} it/window, {:.0} s",
                s.time,
                self.steps,
                s.displacement_a[0],
                s.displacement_a[1],
                s.drag,
                s.lift,
                it,
                self.t0.elapsed().as_secs_f64()
            );
        }
        Ok(())
    }
    fn save(&self) -> Result<Vec<u8>, String> {
        bincode::serde::encode_to_vec(&self.samples, bincode::config::standard())
            .map_err(|e| e.to_string())
    }
    fn load(&mut self, bytes: &[u8]) -> Result<(), String> {
        (self.samples, _) = bincode::serde::decode_from_slice(bytes, bincode::config::standard())
            .map_err(|e| format!("benchmark samples: {e}"))?;
        let (end, dt) = self.end_and_dt;
        let t = self.samples.last().map_or(0.0, |s| s.time);
        self.steps = self.samples.len() + windows_to(t, end, dt);
        self.rewrite_csv()
            .map_err(|e| format!("series.csv after the resume: {e}"))
    }
    fn checkpointed(&self) -> Result<(), RunError> {
        let (Some(dir), Some(last)) = (&self.keep_in, self.samples.last()) else {
            return Ok(());
        };
        let to = dir.join(format!("checkpoint_t{:.4}.bin", last.time));
        std::fs::copy(dir.join(CHECKPOINT_FILE), &to)
            .map(|_| ())
            .map_err(|e| RunError::Failed(format!("cannot keep {}: {e}", to.display())))
    }
}

/// Windows of `dt` (s) to `end` (s) through the time loop: `Ok(None)` when all went through,
/// `Ok(Some(why))` when a window or a sample failed (the samples up to it are in `probe`),
/// `Err` when the series file could not be written or the folder / checkpoint is unusable.
/// With `folder`, the loop's run folder (`coupling.csv`, `ekfsi.log`, a checkpoint every
/// `checkpoint_every` windows, resume from it).
fn run_windows(
    run: &mut TurekHronRun,
    probe: &mut SampleProbe,
    end: f64,
    dt: f64,
    folder: Option<&RunOptions>,
    checkpoint_every: usize,
) -> Result<Option<String>, String> {
    let schedule = Schedule {
        end,
        step: dt,
        min_step: dt,
        output_times: Vec::new(),
        checkpoint_every,
        control: None,
        // The benchmark's windows are all dt long (the loop's last window is not shortened
        // to the rounded end time).
        whole_steps: true,
        input: run.options.resume_key(),
    };
    match drive(&schedule, run, probe, folder) {
        Ok(_) => Ok(None),
        Err(RunError::Input(e)) => Err(e),
        Err(e) => {
            if let Some(io) = probe.io_error.take() {
                return Err(io);
            }
            Ok(Some(
                run.last_failure
                    .take()
                    .or_else(|| probe.failure.take())
                    .unwrap_or_else(|| e.to_string()),
            ))
        }
    }
}

/// Result of the steady FSI1 solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyResult {
    /// The sample (time 0, iterations = coupling iterations of the window).
    pub sample: TurekHronSample,
    /// Fluid nodes, solid nodes.
    pub fluid_nodes: usize,
    /// Solid nodes.
    pub solid_nodes: usize,
    /// Wall time (s) of setup + solve.
    pub seconds: f64,
}

/// FSI1 by one steady coupled window (see the module docs) at `resolution`.
pub fn solve_fsi1(resolution: f64) -> Result<SteadyResult, String> {
    solve_fsi1_with(TurekHronOptions {
        resolution,
        ..TurekHronOptions::new(TurekHronCase::Fsi1)
    })
}

/// FSI1 by one steady coupled window with explicit options (`case` must be FSI1).
pub fn solve_fsi1_with(options: TurekHronOptions) -> Result<SteadyResult, String> {
    let t0 = Instant::now();
    if options.case != TurekHronCase::Fsi1 {
        return Err(format!(
            "solve_fsi1_with: case is {:?}; the steady solve is for Fsi1 only",
            options.case
        ));
    }
    let mut run = TurekHronRun::new(options)?;
    // The one steady window (its dt = 1 s only labels it).
    let mut probe = SampleProbe::new(None, true, (1.0, 1.0), 1, t0);
    let failure = run_windows(&mut run, &mut probe, 1.0, 1.0, None, 0)?;
    let (fluid_nodes, solid_nodes, _) = run.sizes();
    run.coupler.shutdown();
    if let Some(e) = failure {
        return Err(e);
    }
    let sample = probe.samples[0];
    Ok(SteadyResult {
        sample,
        fluid_nodes,
        solid_nodes,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Mean, amplitude and frequency of a periodic signal over its last full periods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    /// ½(max + min) (signal unit).
    pub mean: f64,
    /// ½(max − min) (signal unit).
    pub amplitude: f64,
    /// 1/period (Hz).
    pub frequency: f64,
    /// Periods averaged.
    pub periods: usize,
}

/// Mean ± amplitude and frequency (the paper's definitions: mean = ½(max + min),
/// amplitude = ½(max − min) of a period, frequency = 1/period) averaged over the last
/// `max_periods` full periods of `(t, y)`. Periods are delimited by upward crossings of the
/// mid-level of the last quarter of the series (linear interpolation in time), each after
/// the signal was below the lower quarter level (hysteresis against higher harmonics). `None` if
/// fewer than one full period is found.
pub fn oscillation(series: &[(f64, f64)], max_periods: usize) -> Option<Oscillation> {
    let n = series.len();
    if n < 8 {
        return None;
    }
    let tail = &series[3 * n / 4..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    if !(hi > lo) {
        return None;
    }
    let mid = 0.5 * (lo + hi);
    // hysteresis: an upward crossing counts only after the signal was below the lower quarter
    // level (a lift with higher harmonics crosses the mid-level several times per period)
    let arm_level = mid - 0.25 * (hi - lo);
    let mut armed = false;
    let mut crossings = Vec::new();
    for i in 1..n {
        let (a, b) = (series[i - 1], series[i]);
        if a.1 < arm_level {
            armed = true;
        }
        if armed && a.1 < mid && b.1 >= mid {
            let s = (mid - a.1) / (b.1 - a.1);
            crossings.push((i, a.0 + s * (b.0 - a.0)));
            armed = false;
        }
    }
    if crossings.len() < 2 {
        return None;
    }
    let m = (crossings.len() - 1).min(max_periods.max(1));
    let (mut mean, mut amp, mut period) = (0.0, 0.0, 0.0);
    for k in crossings.len() - 1 - m..crossings.len() - 1 {
        let (i0, t0) = crossings[k];
        let (i1, t1) = crossings[k + 1];
        let (mn, mx) = series[i0..i1]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        mean += 0.5 * (mx + mn);
        amp += 0.5 * (mx - mn);
        period += t1 - t0;
    }
    let mf = m as f64;
    Some(Oscillation {
        mean: mean / mf,
        amplitude: amp / mf,
        frequency: mf / period,
        periods: m,
    })
}

/// Summary of an unsteady run.
#[derive(Clone, Debug, PartialEq)]
pub struct UnsteadySummary {
    /// Every accepted window's sample.
    pub samples: Vec<TurekHronSample>,
    /// u_y(A) over the last periods.
    pub uy_a: Option<Oscillation>,
    /// u_x(A).
    pub ux_a: Option<Oscillation>,
    /// Drag.
    pub drag: Option<Oscillation>,
    /// Lift.
    pub lift: Option<Oscillation>,
    /// Mean coupling iterations per window.
    pub mean_iterations: f64,
    /// Wall time (s).
    pub seconds: f64,
    /// Why the run stopped before `end_time` (a window that failed), if it did; the
    /// statistics above are then those of the samples up to it.
    pub failure: Option<String>,
}

/// Where an unsteady benchmark run keeps its files: the run folder of the time loop
/// (`coupling.csv`, `ekfsi.log`, `checkpoint.bin`) with `series.csv` and `summary.csv`.
#[derive(Clone, Debug)]
pub struct BenchmarkFolder {
    /// The run folder.
    pub out: PathBuf,
    /// New (must be empty or absent), Force (clear an earlier run folder) or Resume (go on
    /// from its `checkpoint.bin`, at the options' dt and to their end time).
    pub mode: FolderMode,
    /// Start from this checkpoint file of another run (same case, mesh and coupling; any dt):
    /// it is copied into the new folder and resumed there. Not with `Resume`.
    pub from: Option<PathBuf>,
    /// A checkpoint every this many windows (0: none).
    pub checkpoint_every: usize,
    /// Also keep every checkpoint as `checkpoint_t<time>.bin` (starts for `from`).
    pub keep_checkpoints: bool,
}

/// Run an unsteady case to `options.end_time` (round(end/dt) windows of dt) on the one time
/// loop, writing `series.csv` (t, u_x(A), u_y(A), drag, lift, coupling iterations) into `out`
/// as it goes (no checkpoints), with a progress line on stderr every 0.05 s of simulated
/// time (unless `quiet`).
pub fn run_unsteady(
    options: TurekHronOptions,
    out: Option<&Path>,
    quiet: bool,
) -> Result<UnsteadySummary, String> {
    let folder = out.map(|o| BenchmarkFolder {
        out: o.to_path_buf(),
        mode: FolderMode::Force,
        from: None,
        checkpoint_every: 0,
        keep_checkpoints: false,
    });
    run_unsteady_in(options, folder.as_ref(), quiet)
}

/// [`run_unsteady`] with a run folder: checkpoints, resume, a start from another run's
/// checkpoint, and `summary.csv` (mean, amplitude, frequency against the paper) at the end.
pub fn run_unsteady_in(
    options: TurekHronOptions,
    folder: Option<&BenchmarkFolder>,
    quiet: bool,
) -> Result<UnsteadySummary, String> {
    let t0 = Instant::now();
    let dt = options.dt;
    let end = options.end_time;
    let mut run_options = None;
    if let Some(f) = folder {
        let mode = f.mode;
        if f.from.is_some() && mode == FolderMode::Resume {
            return Err(
                "--from starts a new run folder; it cannot be combined with --resume".into(),
            );
        }
        files::check_folder(&f.out, mode)?;
        if let Some(src) = &f.from {
            if !src.is_file() {
                return Err(format!("--from {}: no such checkpoint file", src.display()));
            }
            files::prepare_folder(&f.out, mode)?;
            files::atomic_write(
                &f.out.join(RESOLVED_SCENE_FILE),
                options.resume_key().as_bytes(),
            )?;
            std::fs::copy(src, f.out.join(CHECKPOINT_FILE))
                .map_err(|e| format!("--from {}: {e}", src.display()))?;
        }
        run_options = Some(RunOptions {
            out: f.out.clone(),
            mode: if f.from.is_some() {
                FolderMode::Resume
            } else {
                mode
            },
            quiet: true,
            stop_after_checkpoints: crate::testing_stop_after(),
        });
    }
    let mut run = TurekHronRun::new(options)?;
    let (nf, ns, ni) = run.sizes();
    if !quiet {
        eprintln!(
            "Turek–Hron {:?}: {nf} fluid nodes, {ns} solid nodes, {ni} interface nodes, dt = {dt} s, to t = {end} s (setup {:.1} s)",
            run.options.case, run.setup_seconds
        );
    }
    // opened by the probe once the loop has prepared (or resumed) the folder
    let csv = folder.map(|f| f.out.join("series.csv"));
    let report_every = ((0.05 / dt).round() as usize).max(1);
    let mut probe = SampleProbe::new(csv, quiet, (end, dt), report_every, t0);
    if let Some(f) = folder.filter(|f| f.keep_checkpoints) {
        probe.keep_in = Some(f.out.clone());
    }
    let checkpoint_every = folder.map_or(0, |f| f.checkpoint_every);
    // whole windows of dt to (the rounded) end
    let failure = run_windows(
        &mut run,
        &mut probe,
        windows_to(0.0, end, dt) as f64 * dt,
        dt,
        run_options.as_ref(),
        checkpoint_every,
    )?;
    if let Some(f) = probe.csv.as_mut() {
        f.flush().map_err(|e| e.to_string())?;
    }
    let samples = probe.samples;
    run.coupler.shutdown();
    let from = run.options.analysis_start;
    let series = |f: &dyn Fn(&TurekHronSample) -> f64| -> Vec<(f64, f64)> {
        samples
            .iter()
            .filter(|s| s.time >= from)
            .map(|s| (s.time, f(s)))
            .collect()
    };
    let mean_iterations =
        samples.iter().map(|s| s.iterations).sum::<usize>() as f64 / samples.len().max(1) as f64;
    let summary = UnsteadySummary {
        uy_a: oscillation(&series(&|s| s.displacement_a[1]), 3),
        ux_a: oscillation(&series(&|s| s.displacement_a[0]), 6),
        drag: oscillation(&series(&|s| s.drag), 6),
        lift: oscillation(&series(&|s| s.lift), 3),
        samples,
        mean_iterations,
        seconds: t0.elapsed().as_secs_f64(),
        failure,
    };
    if let Some(f) = folder {
        let p = f.out.join("summary.csv");
        files::atomic_write(
            &p,
            summary_csv(&summary, run.options.case, nf, dt, from).as_bytes(),
        )?;
    }
    Ok(summary)
}

/// `summary.csv` of an unsteady run: one row a quantity (u_y(A), u_x(A), drag, lift) with
/// mean, amplitude, frequency and periods over the last periods, the paper's values and the
/// relative errors of amplitude and frequency; the error of the mean is given on the
/// amplitude's scale ((mean − ref)/ref amplitude: the means of u_y(A) and lift are a few % of
/// their amplitudes).
pub fn summary_csv(
    s: &UnsteadySummary,
    case: TurekHronCase,
    fluid_nodes: usize,
    dt: f64,
    analysis_start: f64,
) -> String {
    let nan = (f64::NAN, f64::NAN, f64::NAN);
    let refs = match case {
        TurekHronCase::Fsi3 => [
            reference::FSI3_UY_A,
            reference::FSI3_UX_A,
            reference::FSI3_DRAG,
            reference::FSI3_LIFT,
        ],
        TurekHronCase::Fsi2 => [reference::FSI2_UY_A, nan, nan, nan],
        TurekHronCase::Fsi1 => [nan; 4],
    };
    let t_end = s.samples.last().map_or(0.0, |x| x.time);
    let mut out = files::header_line(&[
        "quantity",
        "mean",
        "amplitude",
        "frequency",
        "periods",
        "ref_mean",
        "ref_amplitude",
        "ref_frequency",
        "mean_error_of_amplitude",
        "amplitude_error",
        "frequency_error",
        "dt",
        "fluid_nodes",
        "analysis_start",
        "t_end",
        "mean_iterations",
        "stopped_early",
    ]);
    let rows = [
        ("uy_a", s.uy_a),
        ("ux_a", s.ux_a),
        ("drag", s.drag),
        ("lift", s.lift),
    ];
    for ((name, o), r) in rows.iter().zip(refs) {
        let (m, a, f, n) = o.map_or((f64::NAN, f64::NAN, f64::NAN, 0), |o| {
            (o.mean, o.amplitude, o.frequency, o.periods)
        });
        out.push_str(&format!(
            "{name},{m:.8e},{a:.8e},{f:.6},{n},{:.6e},{:.6e},{},{:.6e},{:.6e},{:.6e},{dt:e},{fluid_nodes},{analysis_start},{t_end:.6},{:.3},{}\n",
            r.0,
            r.1,
            r.2,
            (m - r.0) / r.1,
            a / r.1 - 1.0,
            f / r.2 - 1.0,
            s.mean_iterations,
            u8::from(s.failure.is_some())
        ));
    }
    out
}

fn fmt_osc(o: Option<Oscillation>, scale: f64, unit: &str, reference: (f64, f64, f64)) -> String {
    match o {
        Some(o) => format!(
            "{:.4} ± {:.4} {unit} at {:.3} Hz ({} periods)   [reference {:.4} ± {:.4} at {:.2} Hz]",
            o.mean * scale,
            o.amplitude * scale,
            o.frequency,
            o.periods,
            reference.0 * scale,
            reference.1 * scale,
            reference.2
        ),
        None => "no full period yet".into(),
    }
}

/// The arguments of `ekfsi benchmark` (`commands/cli.rs`).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct BenchmarkArgs {
    /// fsi1, fsi2 or fsi3.
    pub case: String,
    /// Output folder (fsi1.csv or series.csv); none: print only.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// End time, s (fsi2/fsi3; default 15 / 10).
    #[arg(long)]
    pub end: Option<f64>,
    /// Mesh resolution (default 1.5: flag 30 × 4 cells).
    #[arg(long)]
    pub resolution: Option<f64>,
    /// Time step, s (fsi2/fsi3; default 0.01 / 0.005).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Overwrite an earlier run folder at --out.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Go on from --out's checkpoint.bin (at --dt, to --end).
    #[arg(long)]
    pub resume: bool,
    /// Start a new run folder at --out from this checkpoint file of another run (same
    /// case and --resolution; any --dt), e.g. a dt ladder from one periodic state.
    #[arg(long, conflicts_with = "resume")]
    pub from: Option<PathBuf>,
    /// A checkpoint every this many windows (Ctrl-C / SIGTERM also writes one).
    #[arg(long)]
    pub checkpoint_every: Option<usize>,
    /// Keep every checkpoint as checkpoint_t<time>.bin (starts for --from).
    #[arg(long)]
    pub keep_checkpoints: bool,
    /// Mean, amplitude and frequency from the samples at t ≥ this (s).
    #[arg(long)]
    pub analyse_from: Option<f64>,
    /// Solid time integrator of fsi2/fsi3: bdf2 (default) or newmark (average acceleration).
    #[arg(long)]
    pub solid_integrator: Option<String>,
    /// Coupling tolerance: the interface displacement residual relative to the window's
    /// increment (default 1e-6 for fsi1, 1e-3 for fsi2/fsi3); like --dt it may change on
    /// --resume / --from.
    #[arg(long)]
    pub coupling_tolerance: Option<f64>,
}

/// `ekfsi benchmark CASE`: FSI1 prints the steady comparison; FSI2/3 run with progress,
/// write `series.csv` (and with `--out` a run folder with checkpoints and `summary.csv`) and
/// print mean ± amplitude and frequency.
pub fn benchmark_command(args: &BenchmarkArgs) -> Result<(), CommandError> {
    let case = TurekHronCase::parse(&args.case).map_err(CommandError::input)?;
    let out = args.out.as_deref();
    let mut options = TurekHronOptions::new(case);
    if let Some(r) = args.resolution {
        options.resolution = r;
    }
    if let Some(t) = args.end {
        options.end_time = t;
    }
    if let Some(d) = args.dt {
        options.dt = d;
    }
    if let Some(a) = args.analyse_from {
        options.analysis_start = a;
    }
    if let Some(tol) = args.coupling_tolerance {
        options.coupling_tolerance = tol;
    }
    if let Some(i) = &args.solid_integrator {
        options.solid_integrator = match i.to_ascii_lowercase().as_str() {
            "newmark" => TimeIntegration::NewmarkAverageAcceleration,
            "bdf2" => TimeIntegration::Bdf2,
            other => {
                return Err(CommandError::input(format!(
                    "--solid-integrator {other}: use newmark or bdf2"
                )))
            }
        };
    }
    options.validate().map_err(CommandError::input)?;
    let folder_args = args.force
        || args.resume
        || args.from.is_some()
        || args.checkpoint_every.is_some()
        || args.keep_checkpoints;
    if folder_args && (case.is_steady() || out.is_none()) {
        return Err(CommandError::input(
            "--force, --resume, --from, --checkpoint-every and --keep-checkpoints need --out and an unsteady case (fsi2, fsi3)",
        ));
    }
    if case.is_steady() {
        return match solve_fsi1_with(options.clone()) {
            Ok(r) => {
                let s = r.sample;
                let rel = |a: f64, b: f64| 100.0 * (a / b - 1.0);
                let u = reference::FSI1_DISPLACEMENT_A;
                println!(
                    "Turek–Hron FSI1 (steady coupled solve, resolution {}): {} fluid nodes, {} solid nodes, {} coupling iterations, {:.1} s",
                    options.resolution, r.fluid_nodes, r.solid_nodes, s.iterations, r.seconds
                );
                println!("| quantity | computed | reference | error |\n|---|---|---|---|");
                println!(
                    "| u_x(A) (m) | {:.4e} | {:.4e} | {:+.2} % |",
                    s.displacement_a[0],
                    u[0],
                    rel(s.displacement_a[0], u[0])
                );
                println!(
                    "| u_y(A) (m) | {:.4e} | {:.4e} | {:+.2} % |",
                    s.displacement_a[1],
                    u[1],
                    rel(s.displacement_a[1], u[1])
                );
                println!(
                    "| drag (N/m) | {:.4} | {:.4} | {:+.2} % |",
                    s.drag,
                    reference::FSI1_DRAG,
                    rel(s.drag, reference::FSI1_DRAG)
                );
                println!(
                    "| lift (N/m) | {:.4} | {:.4} | {:+.2} % |",
                    s.lift,
                    reference::FSI1_LIFT,
                    rel(s.lift, reference::FSI1_LIFT)
                );
                println!(
                    "flag's part: drag {:.4}, lift {:.4} N/m; cylinder's: drag {:.4}, lift {:.4} N/m",
                    s.flag_force[0],
                    s.flag_force[1],
                    s.drag - s.flag_force[0],
                    s.lift - s.flag_force[1]
                );
                if let Some(dir) = out {
                    let text = format!(
                        "{}{:.8e},{:.8e},{:.8e},{:.8e},{},{},{:.3}\n",
                        files::header_line(&[
                            "ux_a",
                            "uy_a",
                            "drag",
                            "lift",
                            "iterations",
                            "fluid_nodes",
                            "seconds"
                        ]),
                        s.displacement_a[0],
                        s.displacement_a[1],
                        s.drag,
                        s.lift,
                        s.iterations,
                        r.fluid_nodes,
                        r.seconds
                    );
                    if let Err(e) = std::fs::create_dir_all(dir)
                        .map_err(|e| e.to_string())
                        .and_then(|_| {
                            files::atomic_write(&dir.join("fsi1.csv"), text.as_bytes())
                                .map_err(|e| e.to_string())
                        })
                    {
                        return Err(CommandError::failed(format!(
                            "--out {}: {e}",
                            dir.display()
                        )));
                    }
                }
                Ok(())
            }
            Err(e) => Err(CommandError::failed(e.to_string())),
        };
    }
    let folder = out.map(|o| BenchmarkFolder {
        out: o.to_path_buf(),
        mode: if args.resume {
            FolderMode::Resume
        } else if args.force {
            FolderMode::Force
        } else {
            FolderMode::New
        },
        from: args.from.clone(),
        checkpoint_every: args.checkpoint_every.unwrap_or(0),
        keep_checkpoints: args.keep_checkpoints,
    });
    // Ctrl-C / SIGTERM: stop at the next window boundary with a checkpoint.
    if let Err(e) = crate::run::interrupt::install() {
        tracing::warn!("{e}");
    }
    match run_unsteady_in(options.clone(), folder.as_ref(), false) {
        Ok(s) => {
            let (uy, ux, dr, li) = match case {
                TurekHronCase::Fsi2 => (
                    reference::FSI2_UY_A,
                    (f64::NAN, f64::NAN, f64::NAN),
                    (f64::NAN, f64::NAN, f64::NAN),
                    (f64::NAN, f64::NAN, f64::NAN),
                ),
                _ => (
                    reference::FSI3_UY_A,
                    reference::FSI3_UX_A,
                    reference::FSI3_DRAG,
                    reference::FSI3_LIFT,
                ),
            };
            println!(
                "Turek–Hron {case:?}: {} windows to t = {} s (dt = {} s now), resolution {}, solid {:?}, {:.0} s wall",
                s.samples.len(),
                options.end_time,
                options.dt,
                options.resolution,
                options.solid_integrator,
                s.seconds
            );
            println!("u_y(A): {}", fmt_osc(s.uy_a, 1e3, "mm", uy));
            println!("u_x(A): {}", fmt_osc(s.ux_a, 1e3, "mm", ux));
            println!("drag:   {}", fmt_osc(s.drag, 1.0, "N/m", dr));
            println!("lift:   {}", fmt_osc(s.lift, 1.0, "N/m", li));
            println!(
                "mean coupling iterations per window: {:.2}",
                s.mean_iterations
            );
            match s.failure {
                // Ctrl-C / SIGTERM: the loop stopped at a window boundary with a checkpoint;
                // exit 130 as `ekfsi run` does (`commands/cli.rs`).
                Some(e) if crate::run::interrupt::requested() => Err(CommandError::Signalled(e)),
                Some(e) => Err(CommandError::failed(format!("the run stopped early: {e}"))),
                None => Ok(()),
            }
        }
        Err(e) => Err(CommandError::failed(e.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oscillation_of_a_sine() {
        let f = 5.3;
        let s: Vec<(f64, f64)> = (0..4000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                (
                    t,
                    1.5e-3 + 34e-3 * (2.0 * std::f64::consts::PI * f * t).sin(),
                )
            })
            .collect();
        let o = oscillation(&s, 3).unwrap();
        assert!((o.frequency - f).abs() < 1e-3 * f, "{o:?}");
        assert!((o.mean - 1.5e-3).abs() < 1e-5, "{o:?}");
        assert!((o.amplitude - 34e-3).abs() < 1e-4, "{o:?}");
        assert!(oscillation(&s[..5], 3).is_none());
        // a lift-like signal with a strong second harmonic crosses its mid-level twice
        // per period; the hysteresis still finds the fundamental
        let w = 2.0 * std::f64::consts::PI * f;
        let l: Vec<(f64, f64)> = (0..4000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                (
                    t,
                    2.0 + 150.0 * (w * t).sin() + 150.0 * (2.0 * w * t + 0.5).sin(),
                )
            })
            .collect();
        let o = oscillation(&l, 3).unwrap();
        assert!((o.frequency - f).abs() < 2e-3 * f, "{o:?}");
        assert_eq!(ramp_factor(0.0, 2.0), 0.0);
        assert!((ramp_factor(1.0, 2.0) - 0.5).abs() < 1e-15);
        assert_eq!(ramp_factor(3.0, 2.0), 1.0);
    }
}
