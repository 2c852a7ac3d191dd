//! The coupled time window as a pipeline of named stages ([`crate::Stage`]), owned by the
//! [`Coupler`]: predict → begin → (mesh → prepare → fluid ‖ solid → convergence →
//! acceleration)* → accept | reject. The schemes ([`crate::scheme`]) are small loops over
//! these stage methods.
//!
//! Initial guess per window by extrapolation of the accepted windows (order 0: last value;
//! order 1: linear in time with the dt ratio). With error control
//! ([`crate::TimeErrorControl`]) a converged window whose local error estimate exceeds the
//! tolerance is rejected ([`CouplingError::StepRejected`], participants restored) and the
//! report carries the dt to redo it with. Quasi-Newton columns of earlier windows are dropped
//! when dt changes ([`crate::Acceleration::forget_earlier_windows`], counted in
//! [`WindowReport::columns_dropped`]): a secant pair of another dt belongs to another map.

use std::collections::VecDeque;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tracing::{debug, info, info_span, warn};

use crate::acceleration::{Acceleration, WindowContext};
use crate::error::CouplingError;
use crate::layout::{BlockKind, BlockLayout, DataBlock, RelativeTo};
use crate::linalg::{all_finite, norm};
use crate::participant::InterfaceMotion;
use crate::report::WindowReport;
use crate::scheme::{
    CouplingConfig, FixedPointMap, InterfaceCondition, InterfaceState, SchemeKind,
};
use crate::stage::Stage;
use crate::timestep::{relative_local_error, StepDecision};
use crate::transport::{ParticipantLink, Reply, Request};

/// Everything the coupler needs to resume (participants checkpoint themselves).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CouplerCheckpoint {
    /// Next window index.
    pub window: u64,
    /// Current time, s.
    pub time: f64,
    /// Accepted interface states, newest last, with the dt that produced each (s).
    pub history: Vec<(f64, InterfaceState)>,
    /// Largest value norm seen per block (reference of `RelativeTo::RunningMax`).
    #[serde(default)]
    pub running_max: Vec<f64>,
    /// How many of the newest history levels lie on one smooth stretch of the path (see
    /// [`Coupler::error_estimate`]).
    pub smooth_levels: usize,
    /// Name of the acceleration that wrote `acceleration_state`.
    pub acceleration: String,
    /// The acceleration's serialised state (quasi-Newton history included).
    pub acceleration_state: Vec<u8>,
}

impl CouplerCheckpoint {
    /// bincode 2 bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        bincode::serde::encode_to_vec(self, bincode::config::standard())
            .expect("in-memory encoding cannot fail")
    }

    /// From bytes written by [`CouplerCheckpoint::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CouplingError> {
        bincode::serde::decode_from_slice(bytes, bincode::config::standard())
            .map(|(c, _)| c)
            .map_err(|e| CouplingError::Checkpoint(format!("not a coupler checkpoint: {e}")))
    }
}

/// The coupling driver: owns the two participant links and the acceleration, and advances
/// one time window per [`Coupler::advance`].
pub struct Coupler {
    pub(crate) config: CouplingConfig,
    fluid: ParticipantLink,
    solid: ParticipantLink,
    acceleration: Box<dyn Acceleration>,
    layout: BlockLayout,
    pub(crate) n: usize,
    reference_coords: Vec<f64>,
    pub(crate) time: f64,
    pub(crate) window: u64,
    /// Accepted states (dt, state), newest last; at most 4 kept (the initial state has dt 0).
    history: VecDeque<(f64, InterfaceState)>,
    /// How many of the newest `history` levels the time-error estimate may use: those since
    /// the last kink of the path (the impulsive start: none of the initial state; a remesh:
    /// the level at the start of the remeshed window and later ones).
    smooth_levels: usize,
    /// (time, dt, error) of the last attempt rejected by the time-error control.
    last_rejection: Option<(f64, f64, f64)>,
    running_max: Vec<f64>,
    last_report: Option<WindowReport>,
    /// Robin–Neumann interface damping (N s/m per flat entry), `None` for Dirichlet–Neumann.
    damping: Option<Vec<f64>>,
}

/// One window in progress.
pub(crate) struct WindowRun {
    pub dt: f64,
    /// Accepted state at the window start.
    pub accepted: InterfaceState,
    /// Extrapolated window-end state (initial guess).
    pub prediction: InterfaceState,
    pub report: WindowReport,
    wall0: Instant,
    backtracks: usize,
}

/// One evaluation of the fixed-point map: the fluid forces, the solid motion, and the map's
/// output in the iterate's layout.
pub(crate) struct Evaluation {
    pub forces: Vec<f64>,
    pub motion: InterfaceMotion,
    pub x_tilde: Vec<f64>,
}

fn send_damping(solid: &mut ParticipantLink, damping: &[f64]) -> Result<(), CouplingError> {
    match solid.call(Request::SetInterfaceDamping {
        damping: damping.to_vec(),
    }) {
        Ok(_) => Ok(()),
        Err(CouplingError::Participant { message, .. }) => Err(CouplingError::Config(format!(
            "interface_condition = Robin–Neumann: the solid participant refused the interface \
             damping: {message}"
        ))),
        Err(e) => Err(e),
    }
}

fn unexpected(who: &str, what: &str, got: &Reply) -> CouplingError {
    CouplingError::Transport(format!("{who}: expected {what}, got {got:?}"))
}

impl Coupler {
    /// Builds the driver; asks both participants for their interface length (they must agree)
    /// and the solid for the reference interface coordinates. Initial state: all zeros.
    pub fn new(
        config: CouplingConfig,
        mut fluid: ParticipantLink,
        mut solid: ParticipantLink,
        mut acceleration: Box<dyn Acceleration>,
    ) -> Result<Self, CouplingError> {
        if config.max_iterations == 0 {
            return Err(CouplingError::Config(
                "`max_iterations` is 0: set it to at least 1 (e.g. 50)".into(),
            ));
        }
        if config.extrapolation_order > 1 {
            return Err(CouplingError::Config(format!(
                "`extrapolation_order` = {} is not supported: use 0 (last value) or 1 (linear)",
                config.extrapolation_order
            )));
        }
        let mut config = config;
        if let Some(c) = &config.time_error {
            c.validate()?;
            match config.geometry {
                crate::scheme::GeometryCoupling::Lagged => {
                    return Err(CouplingError::Config(
                        "`geometry` = lagged with time error control: the lagged mesh makes the \
                         window first order, so the BDF2 error estimate does not hold; use \
                         implicit (or corrected, run as implicit under error control)"
                            .into(),
                    ))
                }
                crate::scheme::GeometryCoupling::Corrected => {
                    // Two passes leave the mesh off the converged interface by about
                    // Δd (Δd/a)² per window, and the estimate reads that geometric error as a
                    // floor (crate::timestep, "Floors"): under error control the mesh follows
                    // the interface at every iteration.
                    info!("time error control: corrected geometry runs as implicit (the mesh follows every iteration)");
                    config.geometry = crate::scheme::GeometryCoupling::Implicit;
                }
                crate::scheme::GeometryCoupling::Implicit => {}
            }
        }
        let nf = match fluid.call(Request::Describe)? {
            Reply::Description { interface_len, .. } => interface_len,
            other => return Err(unexpected("fluid", "a description", &other)),
        };
        let (ns, coords) = match solid.call(Request::Describe)? {
            Reply::Description {
                interface_len,
                reference_coords,
            } => (interface_len, reference_coords),
            other => return Err(unexpected("solid", "a description", &other)),
        };
        if nf != ns || nf % 2 != 0 || nf == 0 {
            return Err(CouplingError::Config(format!(
                "interface lengths disagree or are invalid: fluid {nf}, solid {ns} (both must be 2 × the number of \
                 interface nodes, same node order)"
            )));
        }
        if coords.len() != ns {
            return Err(CouplingError::Config(format!(
                "solid reference_interface_coords has {} entries, expected {ns}",
                coords.len()
            )));
        }
        let d = DataBlock {
            kind: BlockKind::Displacement,
            len: ns,
            vector_2d: true,
        };
        let f = DataBlock {
            kind: BlockKind::Force,
            len: ns,
            vector_2d: true,
        };
        let layout = match config.scheme {
            SchemeKind::ParallelImplicit => BlockLayout::new(vec![d, f]),
            _ => BlockLayout::new(vec![d]),
        };
        let damping = config.interface_condition.damping_vector(&coords)?;
        if let Some(d) = &damping {
            send_damping(&mut solid, d)?;
        }
        acceleration.initialize(&layout);
        let mut history = VecDeque::new();
        history.push_back((0.0, InterfaceState::zeros(ns)));
        Ok(Self {
            damping,
            config,
            fluid,
            solid,
            acceleration,
            layout,
            n: ns,
            reference_coords: coords,
            time: 0.0,
            window: 0,
            history,
            smooth_levels: 0,
            last_rejection: None,
            running_max: vec![0.0; 2],
            last_report: None,
        })
    }

    /// Replaces the initial state (e.g. initial forces from a first fluid solve).
    pub fn set_initial_state(&mut self, state: InterfaceState) -> Result<(), CouplingError> {
        for (name, v) in [
            ("displacement", &state.displacement),
            ("velocity", &state.velocity),
            ("forces", &state.forces),
        ] {
            if v.len() != self.n {
                return Err(CouplingError::Config(format!(
                    "initial {name} has {} entries, expected {}",
                    v.len(),
                    self.n
                )));
            }
        }
        self.history.clear();
        self.history.push_back((0.0, state));
        self.smooth_levels = 0;
        Ok(())
    }

    /// Current time, s (end of the last accepted window).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Index of the next window.
    pub fn window(&self) -> u64 {
        self.window
    }

    /// Last accepted interface state.
    pub fn state(&self) -> &InterfaceState {
        &self.history.back().expect("history never empty").1
    }

    /// Fixed-point layout.
    pub fn layout(&self) -> &BlockLayout {
        &self.layout
    }

    /// Report of the last window attempted (converged, rejected or failed).
    pub fn last_report(&self) -> Option<&WindowReport> {
        self.last_report.as_ref()
    }

    /// Reference interface coordinates, m.
    pub fn reference_coords(&self) -> &[f64] {
        &self.reference_coords
    }

    /// Coupling state for a checkpoint.
    pub fn checkpoint(&self) -> CouplerCheckpoint {
        CouplerCheckpoint {
            window: self.window,
            time: self.time,
            history: self.history.iter().cloned().collect(),
            running_max: self.running_max.clone(),
            smooth_levels: self.smooth_levels,
            acceleration: self.acceleration.name().to_string(),
            acceleration_state: self.acceleration.checkpoint(),
        }
    }

    /// Restores a checkpoint written by [`Coupler::checkpoint`] (same acceleration type).
    pub fn restore_checkpoint(&mut self, c: &CouplerCheckpoint) -> Result<(), CouplingError> {
        if c.acceleration != self.acceleration.name() {
            return Err(CouplingError::Checkpoint(format!(
                "checkpoint holds `{}` acceleration state but this coupler uses `{}`",
                c.acceleration,
                self.acceleration.name()
            )));
        }
        if c.history.is_empty()
            || c.history
                .iter()
                .any(|(_, s)| s.displacement.len() != self.n)
        {
            return Err(CouplingError::Checkpoint(
                "interface history does not match the interface length".into(),
            ));
        }
        self.acceleration
            .restore_checkpoint(&c.acceleration_state)?;
        self.window = c.window;
        self.time = c.time;
        self.history = c.history.iter().cloned().collect();
        self.smooth_levels = c.smooth_levels;
        if c.running_max.len() == self.running_max.len() {
            self.running_max.clone_from(&c.running_max);
        }
        Ok(())
    }

    /// Advances one time window of length `dt` (s). On `Err` the window is not advanced and
    /// both participants are back at the window start: the caller may retry, e.g. with a
    /// smaller dt ([`CouplingError::StepRejected`] carries the dt the controller proposes).
    pub fn advance(&mut self, dt: f64) -> Result<WindowReport, CouplingError> {
        if !(dt > 0.0) || !dt.is_finite() {
            return Err(CouplingError::Config(format!(
                "time step dt = {dt} s must be positive and finite"
            )));
        }
        let span = info_span!("window", window = self.window, t = self.time, dt);
        let _enter = span.enter();
        let mut run = self.begin(dt)?;
        match self.run_scheme(&mut run) {
            Ok(e) => self.accept(run, e),
            Err(e) => Err(self.reject(run, e)),
        }
    }

    // ---- stages -------------------------------------------------------------------------

    /// Stage `predict`: the extrapolated window-end state.
    fn predict(&self, dt: f64) -> InterfaceState {
        let (dt_last, last) = self.history.back().expect("history never empty");
        if self.config.extrapolation_order == 0 || self.history.len() < 2 {
            return last.clone();
        }
        let (_, prev) = &self.history[self.history.len() - 2];
        let ratio = if *dt_last > 0.0 { dt / dt_last } else { 0.0 };
        let ex = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| x + ratio * (x - y))
                .collect::<Vec<_>>()
        };
        InterfaceState {
            displacement: ex(&last.displacement, &prev.displacement),
            velocity: ex(&last.velocity, &prev.velocity),
            forces: ex(&last.forces, &prev.forces),
        }
    }

    /// Stages `predict` and `begin`: both participants save their state, the acceleration
    /// starts the window (dropping columns of another dt).
    fn begin(&mut self, dt: f64) -> Result<WindowRun, CouplingError> {
        let wall0 = Instant::now();
        self.fluid.set_window(self.window);
        self.solid.set_window(self.window);
        let prediction = self.predict(dt);
        let accepted = self.state().clone();
        self.both(Request::BeginWindow {
            time: self.time,
            dt,
        })?;
        let last_dt = self.history.back().map_or(0.0, |h| h.0);
        let columns_dropped = if last_dt > 0.0 && (dt - last_dt).abs() > 1e-9 * dt {
            let k = self.acceleration.forget_earlier_windows();
            if k > 0 {
                debug!(
                    window = self.window,
                    dt,
                    last_dt,
                    columns = k,
                    "dt changed: quasi-Newton columns of earlier windows dropped"
                );
            }
            k
        } else {
            0
        };
        let coords: Vec<f64> = self
            .reference_coords
            .iter()
            .zip(&accepted.displacement)
            .map(|(x, d)| x + d)
            .collect();
        self.acceleration.begin_window(&WindowContext {
            window: self.window,
            time: self.time,
            dt,
            interface_coords: Some(&coords),
        });
        let report = WindowReport {
            window: self.window,
            time: self.time,
            dt,
            block_names: self
                .layout
                .blocks()
                .iter()
                .map(|b| b.kind.name().to_string())
                .collect(),
            columns_dropped,
            geometry_passes: 1,
            ..Default::default()
        };
        Ok(WindowRun {
            dt,
            accepted,
            prediction,
            report,
            wall0,
            backtracks: 0,
        })
    }

    /// Stages `mesh` and `prepare`: the fluid mesh at reference + `displacement` (m), then the
    /// fluid's mesh-dependent work.
    pub(crate) fn mesh(
        &mut self,
        run: &mut WindowRun,
        displacement: &[f64],
    ) -> Result<(), CouplingError> {
        match self.fluid.call(Request::MoveMesh {
            dt: run.dt,
            displacement: displacement.to_vec(),
        })? {
            Reply::Meshed {
                remeshed,
                fallback,
                seconds,
            } => {
                run.report.seconds.add(Stage::Mesh, seconds);
                run.report.remeshed |= remeshed;
                if fallback {
                    run.report.mesh_fallbacks += 1;
                    warn!(
                        window = self.window,
                        "mesh motion fell back (see the fluid's log)"
                    );
                }
            }
            other => return Err(unexpected("fluid", "a mesh report", &other)),
        }
        match self.fluid.call(Request::Prepare)? {
            Reply::Done { seconds } => run.report.seconds.add(Stage::Prepare, seconds),
            other => return Err(unexpected("fluid", "done (prepare)", &other)),
        }
        Ok(())
    }

    /// The velocity the solid's integrator assigns to displacement iterate `d` (m → m/s).
    fn iterate_velocity(&mut self, dt: f64, d: &[f64]) -> Result<Vec<f64>, CouplingError> {
        let n = self.n;
        match self.solid.call(Request::SolidVelocity {
            dt,
            displacement: d.to_vec(),
        })? {
            Reply::Velocity { velocity } if velocity.len() == n => Ok(velocity),
            other => Err(unexpected(
                "solid",
                &format!("an interface velocity of length {n}"),
                &other,
            )),
        }
    }

    /// The solid's request: plain forces (Dirichlet–Neumann) or forces plus the Robin force
    /// `α v_k` (Robin–Neumann).
    fn solid_request(&self, dt: f64, forces: Vec<f64>, velocity: &[f64]) -> Request {
        match &self.damping {
            None => Request::SolidIteration { dt, forces },
            Some(alpha) => Request::SolidRobinIteration {
                dt,
                forces,
                robin_forces: alpha.iter().zip(velocity).map(|(a, v)| a * v).collect(),
            },
        }
    }

    /// Stage `fluid`: flow solve with displacement `d` (m) and velocity `v` (m/s) → forces.
    fn fluid_solve(
        &mut self,
        run: &mut WindowRun,
        it: usize,
        d: &[f64],
        v: &[f64],
    ) -> Result<Vec<f64>, CouplingError> {
        let forces = match self.fluid.call(Request::SolveFlow {
            dt: run.dt,
            displacement: d.to_vec(),
            velocity: v.to_vec(),
        })? {
            Reply::Forces { forces, seconds } => {
                run.report.seconds.add(Stage::Fluid, seconds);
                forces
            }
            other => return Err(unexpected("fluid", "forces", &other)),
        };
        if forces.len() != self.n || !all_finite(&forces) {
            return Err(CouplingError::NonFinite {
                window: self.window,
                iteration: it,
                what: format!(
                    "fluid forces (length {}, expected {})",
                    forces.len(),
                    self.n
                ),
            });
        }
        Ok(forces)
    }

    /// Stage `solid`, second half: the solid's motion for a request posted earlier.
    fn solid_collect(&mut self, run: &mut WindowRun) -> Result<InterfaceMotion, CouplingError> {
        match self.solid.collect()? {
            Reply::Motion { motion, seconds } => {
                run.report.seconds.add(Stage::Solid, seconds);
                Ok(motion)
            }
            other => Err(unexpected("solid", "motion", &other)),
        }
    }

    /// One evaluation of the fixed-point map at `x`: stages fluid and solid, preceded by mesh
    /// and prepare with implicit geometry (otherwise the scheme places the mesh per pass).
    pub(crate) fn evaluate(
        &mut self,
        run: &mut WindowRun,
        it: usize,
        x: &[f64],
        map: FixedPointMap,
    ) -> Result<Evaluation, CouplingError> {
        let n = self.n;
        let d = &x[..n];
        if self.config.geometry == crate::scheme::GeometryCoupling::Implicit {
            self.mesh(run, d)?;
        }
        let velocity = self.iterate_velocity(run.dt, d)?;
        let (forces, motion) = match map {
            FixedPointMap::Parallel => {
                // Jacobi: the solid works on the force iterate while the fluid solves.
                let req = self.solid_request(run.dt, x[n..].to_vec(), &velocity);
                self.solid.post(req)?;
                let forces = self.fluid_solve(run, it, d, &velocity);
                let motion = self.solid_collect(run);
                (forces?, motion?)
            }
            FixedPointMap::Serial => {
                let forces = self.fluid_solve(run, it, d, &velocity)?;
                let req = self.solid_request(run.dt, forces.clone(), &velocity);
                self.solid.post(req)?;
                (forces, self.solid_collect(run)?)
            }
        };
        if motion.displacement.len() != n
            || motion.velocity.len() != n
            || !all_finite(&motion.displacement)
            || !all_finite(&motion.velocity)
        {
            return Err(CouplingError::NonFinite {
                window: self.window,
                iteration: it,
                what: "solid motion: NaN/inf or wrong length".into(),
            });
        }
        let x_tilde = match map {
            FixedPointMap::Serial => motion.displacement.clone(),
            FixedPointMap::Parallel => motion.displacement.iter().chain(&forces).copied().collect(),
        };
        Ok(Evaluation {
            forces,
            motion,
            x_tilde,
        })
    }

    /// [`Coupler::evaluate`] after restoring both participants (from the second iteration),
    /// with backtracking: when a participant fails on `x`, restore and retry halfway toward
    /// `x_last` (the last evaluated iterate), up to `max_backtracks` times per window. With
    /// the repeatability probe on, the first iteration is evaluated twice.
    pub(crate) fn evaluate_guarded(
        &mut self,
        run: &mut WindowRun,
        it: usize,
        x: &mut [f64],
        x_last: &mut Vec<f64>,
        map: FixedPointMap,
    ) -> Result<Evaluation, CouplingError> {
        if it > 1 {
            self.both(Request::Restore)?;
        }
        let e = loop {
            match self.evaluate(run, it, x, map) {
                Ok(e) => break e,
                Err(CouplingError::Participant {
                    participant,
                    message,
                }) if run.backtracks < self.config.max_backtracks => {
                    run.backtracks += 1;
                    run.report.backtracks += 1;
                    warn!(
                        window = self.window,
                        iteration = it,
                        participant = %participant,
                        error = %message,
                        backtrack = run.backtracks,
                        "participant failed on the iterate: halving the step toward the last evaluated iterate"
                    );
                    self.both(Request::Restore)?;
                    for i in 0..x.len() {
                        x[i] = x_last[i] + 0.5 * (x[i] - x_last[i]);
                    }
                }
                Err(e) => return Err(e),
            }
        };
        if self.config.repeatability_probe && it == 1 {
            self.both(Request::Restore)?;
            let again = self.evaluate(run, it, x, map)?;
            let diff: Vec<f64> = e
                .x_tilde
                .iter()
                .zip(&again.x_tilde)
                .map(|(a, b)| a - b)
                .collect();
            let scale = norm(&again.x_tilde).max(f64::MIN_POSITIVE);
            run.report.repeatability = Some(norm(&diff) / scale);
            debug!(
                window = self.window,
                repeatability = norm(&diff) / scale,
                "repeatability probe"
            );
        }
        x_last.clear();
        x_last.extend_from_slice(x);
        Ok(e)
    }

    /// Stage `convergence`: residual norms of `x_tilde − x` per block against the criteria;
    /// `Ok(true)` when all are met (and `min_iterations` reached). Divergence (from the third
    /// iteration, against the larger of the first two residuals) is `NotConverged`.
    pub(crate) fn convergence(
        &mut self,
        run: &mut WindowRun,
        it: usize,
        x: &[f64],
        x_tilde: &[f64],
    ) -> Result<bool, CouplingError> {
        let r: Vec<f64> = x_tilde.iter().zip(x).map(|(a, b)| a - b).collect();
        let norms = self.layout.block_norms(&r);
        if !norms.iter().all(|v| v.is_finite()) {
            return Err(CouplingError::NonFinite {
                window: self.window,
                iteration: it,
                what: "residual norm (overflow: the coupling iteration diverged)".into(),
            });
        }
        let mut rel = Vec::with_capacity(norms.len());
        let mut all_met = true;
        for (b, block) in self.layout.blocks().iter().enumerate() {
            let crit = match block.kind {
                BlockKind::Force => self.config.force_convergence,
                _ => self.config.displacement_convergence,
            };
            let range = self.layout.range(b);
            let value_norm = norm(&x_tilde[range.clone()]);
            self.running_max[b] = self.running_max[b].max(value_norm);
            let reference = match crit.relative_to {
                RelativeTo::Value => value_norm,
                RelativeTo::RunningMax => self.running_max[b],
                RelativeTo::WindowIncrement => {
                    let base = match block.kind {
                        BlockKind::Force => &run.accepted.forces,
                        _ => &run.accepted.displacement,
                    };
                    let inc: Vec<f64> = x_tilde[range]
                        .iter()
                        .zip(base)
                        .map(|(a, b)| a - b)
                        .collect();
                    norm(&inc)
                }
            };
            rel.push((reference > 0.0).then(|| norms[b] / reference));
            all_met &= crit.is_met(norms[b], reference);
            if let (Some(control), BlockKind::Displacement) = (&self.config.time_error, block.kind)
            {
                // The time-error estimate differences the converged displacements: their
                // coupling error must sit well below its tolerance (crate::timestep).
                let range = self.layout.range(b);
                let motion = norm(
                    &x_tilde[range]
                        .iter()
                        .zip(&run.accepted.displacement)
                        .map(|(a, b)| a - b)
                        .collect::<Vec<_>>(),
                );
                all_met &=
                    norms[b] <= crit.absolute || norms[b] <= control.coupling_limit() * motion;
            }
        }
        debug!(window = self.window, iteration = it, residuals = ?norms, relative = ?rel, "coupling iteration");
        let first = &run.report.residual_norms;
        let diverged = first.len() >= 2
            && norms.iter().enumerate().any(|(b, v)| {
                let reference = first[0][b].max(first[1][b]);
                reference > 0.0 && *v > self.config.divergence_factor * reference
            });
        run.report.residual_norms.push(norms.clone());
        run.report.relative_residuals.push(rel);
        run.report.iterations = it;
        let met = all_met && it >= self.config.min_iterations;
        if diverged && !met {
            warn!(window = self.window, iteration = it, residuals = ?norms, "coupling iteration diverged");
            return Err(CouplingError::NotConverged {
                window: self.window,
                time: self.time,
                iterations: it,
                residual_norms: norms,
            });
        }
        Ok(met)
    }

    /// Corrected geometry, second pass: the map changed with the mesh, so the acceleration
    /// must not difference an iterate of the old map against one of the new (a secant pair
    /// across the switch would see the mesh move as a huge Jacobian); its columns of this
    /// window's first pass are kept.
    pub(crate) fn new_pass(&mut self, run: &mut WindowRun) {
        run.report.geometry_passes += 1;
        let coords: Vec<f64> = self
            .reference_coords
            .iter()
            .zip(&run.accepted.displacement)
            .map(|(x, d)| x + d)
            .collect();
        self.acceleration.begin_window(&WindowContext {
            window: self.window,
            time: self.time,
            dt: run.dt,
            interface_coords: Some(&coords),
        });
    }

    /// Stage `acceleration`: the next iterate.
    pub(crate) fn accelerate(
        &mut self,
        run: &mut WindowRun,
        it: usize,
        x: &[f64],
        x_tilde: &[f64],
    ) -> Result<Vec<f64>, CouplingError> {
        let t = Instant::now();
        let mut x_next = vec![0.0; x.len()];
        let info = self.acceleration.accelerate(x, x_tilde, &mut x_next);
        run.report
            .seconds
            .add(Stage::Acceleration, t.elapsed().as_secs_f64());
        run.report.columns_used.push(info.columns_used);
        run.report.columns_filtered += info.columns_filtered;
        if !all_finite(&x_next) {
            return Err(CouplingError::NonFinite {
                window: self.window,
                iteration: it,
                what: "accelerated iterate".into(),
            });
        }
        Ok(x_next)
    }

    /// Stage `accept`: with error control, estimate the local time error and reject the
    /// window when it exceeds the tolerance; otherwise both participants accept.
    fn accept(&mut self, mut run: WindowRun, e: Evaluation) -> Result<WindowReport, CouplingError> {
        run.report.converged = true;
        let mut kink = false;
        if let Some(control) = self.config.time_error {
            // A window that remeshed has no estimate: its path kinks at the window start.
            let error = if run.report.remeshed {
                None
            } else {
                self.error_estimate(
                    run.dt,
                    &e.motion.displacement,
                    control.order,
                    control.absolute_floor,
                )
            };
            run.report.error_estimate = error;
            let previous = self
                .last_rejection
                .filter(|(t, _, _)| *t == self.time)
                .map(|(_, h, err)| (h, err));
            let (decision, is_kink) = control.decide_retry(run.dt, error, previous);
            kink = is_kink;
            if kink {
                info!(window = self.window, dt = run.dt, error = ?error, ?previous, "time-error estimate did not fall with the step: a kink of the path, window accepted and the estimate restarts");
            }
            match decision {
                StepDecision::Reject { retry_dt } => {
                    self.last_rejection = error.map(|err| (self.time, run.dt, err));
                    run.report.suggested_dt = Some(retry_dt);
                    let err = CouplingError::StepRejected {
                        window: self.window,
                        time: self.time,
                        dt: run.dt,
                        error: error.unwrap_or(f64::NAN),
                        tolerance: control.tolerance,
                        retry_dt,
                    };
                    info!(window = self.window, dt = run.dt, error = ?error, retry_dt, "window rejected: local time error above tolerance");
                    return Err(self.reject(run, err));
                }
                StepDecision::Accept { next_dt } => {
                    run.report.suggested_dt = Some(next_dt);
                    if error.is_some_and(|x| x > control.tolerance) {
                        warn!(window = self.window, error = ?error, tolerance = control.tolerance, "local time error above tolerance at time.min_step: accepted");
                    }
                }
            }
        }
        if let Err(err) = self.both(Request::AcceptWindow) {
            return Err(self.reject(run, err));
        }
        self.acceleration.converged_window();
        self.last_rejection = None;
        self.smooth_levels = if run.report.remeshed || kink {
            2
        } else {
            (self.smooth_levels + 1).min(8)
        };
        let dt = run.dt;
        self.history.push_back((
            dt,
            InterfaceState {
                displacement: e.motion.displacement,
                velocity: e.motion.velocity,
                forces: e.forces,
            },
        ));
        while self.history.len() > 4 {
            self.history.pop_front();
        }
        self.time += dt;
        self.window += 1;
        run.report.seconds.wall = run.wall0.elapsed().as_secs_f64();
        info!(
            window = run.report.window,
            iterations = run.report.iterations,
            passes = run.report.geometry_passes,
            residuals = ?run.report.residual_norms.last(),
            error = ?run.report.error_estimate,
            wall_s = run.report.seconds.wall,
            "coupling window converged"
        );
        self.last_report = Some(run.report.clone());
        Ok(run.report)
    }

    /// Relative local time error of the window ending with displacement `d` (m), from the
    /// accepted levels since the last kink of the path: not the initial state (impulsive
    /// start), nor levels before a remeshed window's start — the remesh's transfer of the
    /// flow perturbs the forces by the mesh error, a kink no smaller step removes (see
    /// [`crate::timestep`]).
    fn error_estimate(&self, dt: f64, d: &[f64], order: usize, floor: f64) -> Option<f64> {
        // Times of the accepted levels, newest last, ending at self.time.
        let mut times = Vec::new();
        let mut levels: Vec<&[f64]> = Vec::new();
        let mut t = self.time;
        for (h, s) in self.history.iter().rev().take(self.smooth_levels) {
            if *h <= 0.0 {
                break;
            }
            times.push(t);
            levels.push(&s.displacement);
            t -= h;
        }
        times.reverse();
        levels.reverse();
        times.push(self.time + dt);
        levels.push(d);
        relative_local_error(&times, &levels, order, floor)
    }

    /// Stage `reject`: the acceleration forgets the window, both participants are restored to
    /// the window start; returns `err` (a failure in the restore is logged).
    fn reject(&mut self, mut run: WindowRun, err: CouplingError) -> CouplingError {
        self.acceleration.discard_window();
        if let Err(e) = self.both(Request::Restore) {
            warn!(error = %e, "restoring participants after a failed window also failed");
        }
        run.report.seconds.wall = run.wall0.elapsed().as_secs_f64();
        debug!(window = self.window, stage = %Stage::Reject, error = %err, "window rejected");
        self.last_report = Some(run.report);
        err
    }

    /// Posts the same request to both participants, then collects both replies (so both work
    /// at the same time on threaded links); the first error wins after both are collected.
    fn both(&mut self, request: Request) -> Result<(), CouplingError> {
        self.fluid.post(request.clone())?;
        self.solid.post(request)?;
        let a = self.fluid.collect();
        let b = self.solid.collect();
        a?;
        b?;
        Ok(())
    }

    // ---- settings -----------------------------------------------------------------------

    /// Changes the interface condition for the following windows (sends the damping to the
    /// solid for Robin–Neumann). The accelerations' history is kept: call
    /// [`Coupler::replace_acceleration`] too when comparing schemes from the same state.
    pub fn set_interface_condition(
        &mut self,
        condition: InterfaceCondition,
    ) -> Result<(), CouplingError> {
        let damping = condition.damping_vector(&self.reference_coords)?;
        if let Some(d) = &damping {
            send_damping(&mut self.solid, d)?;
        }
        self.damping = damping;
        self.config.interface_condition = condition;
        Ok(())
    }

    /// The Robin–Neumann damping vector in use (N s/m per flat interface entry), if any.
    pub fn interface_damping(&self) -> Option<&[f64]> {
        self.damping.as_deref()
    }

    /// Changes the iteration cap (e.g. before retrying a failed window).
    pub fn set_max_iterations(&mut self, max_iterations: usize) -> Result<(), CouplingError> {
        if max_iterations == 0 {
            return Err(CouplingError::Config(
                "`max_iterations` must be at least 1".into(),
            ));
        }
        self.config.max_iterations = max_iterations;
        Ok(())
    }

    /// Replaces the acceleration (initialised for this coupler's layout; its history starts
    /// empty), e.g. to compare accelerations on one set-up.
    pub fn replace_acceleration(&mut self, mut acceleration: Box<dyn Acceleration>) {
        acceleration.initialize(&self.layout);
        self.acceleration = acceleration;
    }

    /// Changes the extrapolation order of the window's initial guess (0 or 1).
    pub fn set_extrapolation_order(&mut self, order: usize) -> Result<(), CouplingError> {
        if order > 1 {
            return Err(CouplingError::Config(format!(
                "`extrapolation_order` = {order} is not supported: use 0 (last value) or 1 (linear)"
            )));
        }
        self.config.extrapolation_order = order;
        Ok(())
    }

    /// Switches the repeatability probe (see [`CouplingConfig::repeatability_probe`]) on or
    /// off for the following windows.
    pub fn set_repeatability_probe(&mut self, on: bool) {
        self.config.repeatability_probe = on;
    }

    /// The configuration.
    pub fn config(&self) -> &CouplingConfig {
        &self.config
    }

    /// Both participants' states between two windows (fluid, solid), as their
    /// `export_state` bytes: through the links, so a participant in another process sends
    /// its own (`docs/protocol.md`, `ExportState`).
    pub fn export_participant_states(&mut self) -> Result<(Vec<u8>, Vec<u8>), CouplingError> {
        self.fluid.set_window(self.window);
        self.solid.set_window(self.window);
        let get = |link: &mut ParticipantLink| match link.call(Request::ExportState)? {
            Reply::State { state } => Ok(state),
            other => Err(unexpected(link.name(), "a state", &other)),
        };
        let f = get(&mut self.fluid)?;
        let s = get(&mut self.solid)?;
        Ok((f, s))
    }

    /// Hands each participant the state an [`Coupler::export_participant_states`] returned
    /// (resume from a checkpoint; call [`Coupler::restore_checkpoint`] too).
    pub fn import_participant_states(
        &mut self,
        fluid: &[u8],
        solid: &[u8],
    ) -> Result<(), CouplingError> {
        for (link, state) in [(&mut self.fluid, fluid), (&mut self.solid, solid)] {
            match link.call(Request::ImportState {
                state: state.to_vec(),
            })? {
                Reply::Done { .. } => {}
                other => return Err(unexpected(link.name(), "done (state import)", &other)),
            }
        }
        Ok(())
    }

    /// The participants in other processes ("solid at host:port"), fluid first.
    pub fn remote_peers(&self) -> Vec<String> {
        [&self.fluid, &self.solid]
            .iter()
            .filter_map(|l| l.peer().map(str::to_string))
            .collect()
    }

    /// Stops both participants.
    pub fn shutdown(mut self) {
        self.fluid.shutdown();
        self.solid.shutdown();
    }
}
