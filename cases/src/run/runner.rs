//! The time-window driver of the scene runs (`ekfsi run`, the members of sweeps, figures and
//! studies, the bench): any [`CoupledStepper`].
//!
//! [`run`] steps a [`CoupledStepper`] (the coupled fluid + solid + mesh system, or any other
//! participant set that advances one time window at a time) from the scene's start to its end:
//!
//! ```text
//! for each window [t, t + dt]:
//!     stepper.step_window(t, dt)   ── failure ─► retry at dt/2 (down to time.min_step), else stop with a report
//!                                  ── rejected by time.tolerance ─► redo with the controller's dt
//!     coupling.csv row             (iterations, residual, QN columns, retries, rejections,
//!                                   time error, fallbacks, stage times)
//!     at output times: series.csv row (t, xc, yc, up, vp, theta_deg, bend, stretch_D, iters, residual),
//!                      interface.csv rows (t, node, x, y, vx, vy of every interface node),
//!                      outlines at output.outline_times, stepper frames (VTU) and flow pictures
//!     every time.checkpoint_every windows: checkpoint.bin (runner state + stepper state), atomically
//! ```
//!
//! With a fixed step (no `time.tolerance`) the step grows back by ×2 per successful window up
//! to `time.step` after a failed window; with `time.tolerance` the coupler's step-size
//! controller proposes every next dt within `[time.min_step, time.max_step]`.
//! Nothing non-finite is written: a non-finite metric stops the run with a message.

use crate::outputs::files::{
    atomic_write, CsvTable, FolderMode, CHECKPOINT_FILE, RESOLVED_SCENE_FILE,
};
use crate::outputs::plots::LabelledOutline;
use crate::outputs::shape::{self, Landmarks};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use coupler::WindowReport;

/// What a failed window allows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FailureKind {
    /// A smaller step may help (coupling not converged, a solver failed on this dt): retry at
    /// half the step, down to `time.min_step`.
    RetrySmaller,
    /// The window converged but its local time error is above `time.tolerance`: redo it with
    /// the controller's `retry_dt` (s).
    Rejected {
        /// dt for the retry, s.
        retry_dt: f64,
    },
    /// Nothing a smaller step can fix (e.g. bad input found while running).
    Fatal,
    /// A participant in another process was lost (`coupler::CouplingError::PeerLost`): the
    /// run stops with a checkpoint of the last window boundary, so `--resume` continues.
    PeerLost,
}

/// Why a window failed.
#[derive(Clone, Debug)]
pub struct WindowFailure {
    /// One-line reason (e.g. "coupling did not converge in 60 iterations, residual 3e-3").
    pub reason: String,
    /// What the runner may do about it.
    pub kind: FailureKind,
}

/// Files a stepper wrote for one output frame (for the PVD index).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameFiles {
    /// (collection name e.g. "fluid", file name relative to the run folder).
    pub files: Vec<(String, String)>,
}

/// A coupled system that advances one time window at a time.
///
/// Contract: `step_window` either advances the state to `t + dt` and returns a report, or
/// returns a failure and leaves the state as it was at `t` (the window is transactional).
pub trait CoupledStepper {
    /// Advances one window.
    fn step_window(&mut self, t: f64, dt: f64) -> Result<WindowReport, WindowFailure>;
    /// Current particle boundary (m), counter-clockwise, the same nodes in the same order at
    /// every call.
    fn particle_boundary(&self) -> Vec<[f64; 2]>;
    /// Seed eq. 13 mean particle velocity (area average of ∂w/∂t), m/s.
    fn mean_velocity(&self) -> [f64; 2];
    /// Velocity (m/s) of the nodes of [`CoupledStepper::particle_boundary`], same order, as
    /// the solid's integrator gives it (the interface velocity the fluid sees); default: none
    /// (written as zeros in `interface.csv`).
    fn boundary_velocity(&self) -> Option<Vec<[f64; 2]>> {
        None
    }
    /// The whole state (solvers, coupler history) for a checkpoint.
    fn save_checkpoint(&self) -> Result<Vec<u8>, String>;
    /// Restores a state written by `save_checkpoint`.
    fn load_checkpoint(&mut self, bytes: &[u8]) -> Result<(), String>;
    /// Smallest relative det J ([-], ≤ 0: an inverted element) of the deformed solid mesh and
    /// of the fluid mesh now, as `[solid, fluid]`; NaN for a mesh this process does not hold
    /// (the fluid served by another process) or a stepper without meshes (the default).
    fn min_relative_det_j(&self) -> [f64; 2] {
        [f64::NAN; 2]
    }
    /// Writes output frame `index` (VTU files) into `dir`; default: none.
    fn write_frame(&self, _dir: &Path, _index: usize) -> Result<FrameFiles, String> {
        Ok(FrameFiles { files: Vec::new() })
    }
    /// Fluid velocity (m/s) at a point of the current fluid domain, for flow pictures.
    fn fluid_velocity_at(&mut self, _x: [f64; 2]) -> Option<[f64; 2]> {
        None
    }
    /// Draws the flow picture (uₓ map with streamlines, seed fig. 9 style) over `window` (m)
    /// into `path`; `Ok(false)` when there is no fluid velocity. The default samples
    /// [`CoupledStepper::fluid_velocity_at`] at every pixel; a stepper holding a mesh field
    /// should rasterise it instead (`plots::flow_field_picture_nodal`), at a fraction of the
    /// cost.
    fn flow_picture(&mut self, path: &Path, title: &str, window: [f64; 4]) -> Result<bool, String> {
        let c = [0.5 * (window[0] + window[1]), 0.5 * (window[2] + window[3])];
        let probe = [window[0], c[1]];
        if self.fluid_velocity_at(probe).is_none() {
            return Ok(false);
        }
        let boundary = self.particle_boundary();
        let cell = std::cell::RefCell::new(self);
        let vel = |x: [f64; 2]| cell.borrow_mut().fluid_velocity_at(x);
        crate::outputs::plots::flow_field_picture(path, title, window, &vel, &boundary)?;
        Ok(true)
    }
    /// Draws the electric field picture (|E| map with DEP traction arrows, seed fig. 5b
    /// style) over `window` (m) into `path`; `Ok(false)` when there is no field.
    fn electric_picture(
        &mut self,
        _path: &Path,
        _title: &str,
        _window: [f64; 4],
    ) -> Result<bool, String> {
        Ok(false)
    }
}

/// How `run` treats the folder and the terminal.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out: PathBuf,
    pub mode: FolderMode,
    /// No progress bar (also off when stderr is not a terminal).
    pub quiet: bool,
    /// Testing aid: return `Interrupted` right after the n-th checkpoint is written, without
    /// final outputs, as a killed process would leave the folder.
    pub stop_after_checkpoints: Option<usize>,
}

/// The runner's own state, checkpointed with the stepper's.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunnerState {
    /// Windows rejected by the time-error control so far.
    pub rejections: usize,
    /// Failed attempts of the window in progress retried at dt/2 (written with its row).
    pub pending_retries: usize,
    /// Attempts of the window in progress rejected by the time-error control.
    pub pending_rejections: usize,
    /// Mesh moves that fell back so far.
    pub mesh_fallbacks: usize,
    pub t: f64,
    pub window: usize,
    pub dt: f64,
    pub next_output: usize,
    pub frame: usize,
    pub checkpoints_written: usize,
    pub prev_theta: Option<f64>,
    pub series: CsvTable,
    /// `interface.csv` rows ([`INTERFACE_HEADER`]).
    pub interface: CsvTable,
    pub coupling: CsvTable,
    pub outlines: Vec<LabelledOutline>,
    pub outline_times_done: Vec<bool>,
    pub flow_times_done: Vec<bool>,
    pub frames: Vec<(f64, FrameFiles)>,
    pub landmarks: Landmarks,
    pub failures: usize,
    /// Wall seconds the earlier processes of this run spent up to this state (0 for a fresh
    /// run; a checkpoint stores their total so a resumed run can report it).
    pub wall_seconds_before: f64,
}

/// The payload of `checkpoint.bin` (behind the header of `checkpoint.rs`).
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    scene_toml: String,
    runner: RunnerState,
    stepper: Vec<u8>,
}

/// Outcome of a run.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub windows: usize,
    pub t_end: f64,
    /// Wall seconds of this process (set-up included).
    pub wall_seconds: f64,
    /// `Some((t, wall))` for a resumed run: the time (s) it resumed at and the wall seconds the
    /// earlier processes spent up to that checkpoint.
    pub resumed: Option<(f64, f64)>,
    pub mean_iterations: f64,
    /// Failed windows retried at a smaller step.
    pub retried_windows: usize,
    /// Windows rejected by the time-error control and redone smaller.
    pub rejected_windows: usize,
    /// Mesh moves that fell back (a failed remesh carried on with the moved mesh).
    pub mesh_fallbacks: usize,
    /// Windows that remeshed the fluid.
    pub remeshes: usize,
    /// Smallest relative det J ([-]) of the deformed solid mesh and of the fluid mesh over the
    /// windows of this run, `[solid, fluid]` (NaN when no window recorded it).
    pub min_det_j: [f64; 2],
    pub out: PathBuf,
}

/// Why a run stopped early.
#[derive(Clone, Debug)]
pub enum RunError {
    /// Bad input or folder (exit code 2); nothing was written.
    Input(String),
    /// The simulation could not continue (exit code 1); outputs up to the failure are written.
    Failed(String),
    /// Stopped on purpose after a checkpoint (testing aid).
    Interrupted,
    /// Stopped by SIGINT / SIGTERM at a window boundary (exit code 130); checkpoint and outputs
    /// so far are written.
    Signalled(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Input(m) | RunError::Failed(m) | RunError::Signalled(m) => write!(f, "{m}"),
            RunError::Interrupted => write!(f, "interrupted after a checkpoint"),
        }
    }
}

impl From<RunError> for crate::error::CommandError {
    fn from(e: RunError) -> Self {
        use crate::error::CommandError;
        match e {
            RunError::Input(m) => CommandError::Input(vec![m]),
            RunError::Failed(m) => CommandError::Failed(m),
            RunError::Signalled(m) => CommandError::Signalled(m),
            RunError::Interrupted => CommandError::Interrupted,
        }
    }
}

pub const SERIES_HEADER: [&str; 10] = [
    "t",
    "xc",
    "yc",
    "up",
    "vp",
    "theta_deg",
    "bend",
    "stretch_D",
    "iters",
    "residual",
];

/// `interface.csv` columns: one row per interface node per output time: the node's index in
/// the interface order ([`CoupledStepper::particle_boundary`]), its position (m) and velocity
/// (m/s). Two runs of one scene have the same interface nodes, so their rows compare node by
/// node: this is the interface motion `time.tolerance` controls (`coupler/src/timestep.rs`).
pub const INTERFACE_HEADER: [&str; 6] = ["t", "node", "x", "y", "vx", "vy"];

/// `coupling.csv` columns: one row per accepted window. `residual` is the final relative
/// displacement residual, or the absolute one (m) where `residual_absolute` is 1 (zero
/// reference, e.g. a body at rest); `retries` / `rejections` count the failed / error-rejected
/// attempts of this window before it was accepted; `time_error` is the relative local error
/// estimate (empty before the window has enough history, or without `time.tolerance`);
/// `min_det_j_solid` / `min_det_j_fluid` are the smallest relative det J of the deformed solid
/// mesh and of the fluid mesh at the window's end (`min_det_j_fluid` is empty when the fluid runs
/// in another process);
/// the `<stage>_s` columns are wall seconds per coupler stage.
fn coupling_header() -> Vec<String> {
    let mut h: Vec<String> = [
        "window",
        "t",
        "dt",
        "iterations",
        "residual",
        "residual_absolute",
        "qn_columns",
        "qn_filtered",
        "qn_dropped",
        "geometry_passes",
        "remeshed",
        "mesh_fallbacks",
        "backtracks",
        "retries",
        "rejections",
        "time_error",
        "min_det_j_solid",
        "min_det_j_fluid",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(
        coupler::Stage::TIMED
            .iter()
            .map(|s| format!("{}_s", s.name())),
    );
    h.push("total_s".into());
    h
}

fn coupling_table() -> CsvTable {
    let h = coupling_header();
    let refs: Vec<&str> = h.iter().map(|s| s.as_str()).collect();
    CsvTable::new(&refs)
}

/// Headers of the run tables (file, column names), for the unit table's test.
pub fn csv_headers() -> Vec<(&'static str, Vec<String>)> {
    vec![
        (
            "series.csv",
            SERIES_HEADER.iter().map(|s| s.to_string()).collect(),
        ),
        ("coupling.csv", coupling_header()),
        (
            "interface.csv",
            INTERFACE_HEADER.iter().map(|s| s.to_string()).collect(),
        ),
    ]
}

/// Output times: 0, Δ, 2Δ, … up to `end` (end included).
pub fn output_times(scene: &Scene) -> Vec<f64> {
    let dt_out = scene.time.output_interval();
    let end = scene.time.end;
    let n = (end / dt_out + 1e-9).floor() as usize;
    let mut v: Vec<f64> = (0..=n).map(|k| k as f64 * dt_out).collect();
    if end - v[v.len() - 1] > 1e-12 * end {
        v.push(end);
    }
    v
}

/// Runs `stepper` through the scene's time windows, writing every output into `opts.out`.
pub fn run(
    scene: &Scene,
    stepper: &mut dyn CoupledStepper,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    crate::outputs::files::check_folder(&opts.out, opts.mode).map_err(RunError::Input)?;
    let dir = opts.out.clone();
    let scene_toml = scene.to_toml();
    let times = output_times(scene);

    let mut state = if opts.mode == FolderMode::Resume {
        let ck = read_checkpoint(&dir, &scene_toml)?;
        stepper
            .load_checkpoint(&ck.stepper)
            .map_err(|e| RunError::Input(format!("--resume: {e}")))?;
        tracing::info!(
            t = ck.runner.t,
            window = ck.runner.window,
            "resumed from checkpoint"
        );
        attach_log(&dir, true);
        ck.runner
    } else {
        crate::outputs::files::prepare_folder(&dir, opts.mode).map_err(RunError::Input)?;
        attach_log(&dir, false);
        atomic_write(&dir.join(RESOLVED_SCENE_FILE), scene_toml.as_bytes())
            .map_err(RunError::Failed)?;
        let b0 = stepper.particle_boundary();
        RunnerState {
            t: 0.0,
            window: 0,
            dt: scene.time.step,
            next_output: 0,
            frame: 0,
            checkpoints_written: 0,
            prev_theta: Some(scene.particle.angle_deg),
            series: CsvTable::new(&SERIES_HEADER),
            interface: CsvTable::new(&INTERFACE_HEADER),
            coupling: coupling_table(),
            outlines: Vec::new(),
            outline_times_done: vec![false; scene.output.outline_times.len()],
            flow_times_done: vec![false; scene.output.flow_field_times.len()],
            frames: Vec::new(),
            landmarks: Landmarks::from_reference(&b0, scene.particle.angle_deg),
            failures: 0,
            rejections: 0,
            pending_retries: 0,
            pending_rejections: 0,
            mesh_fallbacks: 0,
            wall_seconds_before: 0.0,
        }
    };
    let resumed = (opts.mode == FolderMode::Resume).then_some((state.t, state.wall_seconds_before));

    let bar = progress_bar(opts.quiet);
    let end = scene.time.end;
    let tol_t = 1e-9 * scene.time.step;

    // Output at t = 0 (fresh runs).
    if state.next_output == 0 && state.t == 0.0 {
        write_output_row(scene, stepper, &mut state, &dir, 0, 0.0)?;
        state.next_output = 1;
    }

    let mut windows_this_run = 0usize;
    let failures_at_start = state.failures;
    let control = crate::system::config::time_error_control(scene);
    while state.t < end - tol_t {
        if crate::run::interrupt::requested() {
            bar.abandon();
            return Err(stop_on_signal(
                scene,
                &scene_toml,
                stepper,
                &mut state,
                &dir,
            ));
        }
        let target = times.get(state.next_output).copied().unwrap_or(end);
        let mut dt = state.dt.min(target - state.t);
        if target - state.t - dt < 1e-6 * scene.time.step {
            dt = target - state.t;
        } else if control.is_some() && target - state.t < 2.0 * dt {
            // Error control: reach the output time in two equal windows rather than a full
            // one and a sliver (a sliver's step ratio breaks variable-step BDF2's bound
            // ω < 1 + √2 on the window after it).
            dt = 0.5 * (target - state.t);
        }
        if resumed.is_some() && windows_this_run == 0 && state.failures == failures_at_start {
            // How long the restart took (set-up + state import; no replay): the first window
            // of a resumed process starts here (`cases/tests/resume.rs` reads this line).
            tracing::info!(
                process_seconds = crate::process_seconds(),
                window = state.window,
                t = state.t,
                "first window after the resume starts"
            );
        }
        let clock = Instant::now();
        let report = match stepper.step_window(state.t, dt) {
            Ok(r) => r,
            Err(f) => {
                if f.kind == FailureKind::PeerLost {
                    tracing::error!(t = state.t, reason = %f.reason, "participant process lost");
                    write_checkpoint(&scene_toml, stepper, &mut state, &dir)?;
                    finish_outputs(scene, &state, &dir)?;
                    bar.abandon();
                    return Err(RunError::Failed(format!(
                        "{}; the checkpoint of t = {:.6e} s (window {}) and the outputs so far are in '{}': continue with --resume (with the participant served again, or in this process)",
                        f.reason,
                        state.t,
                        state.window,
                        dir.display()
                    )));
                }
                let half = 0.5 * dt;
                tracing::warn!(t = state.t, dt, reason = %f.reason, "window failed");
                let retry = match f.kind {
                    FailureKind::Rejected { retry_dt } => {
                        state.rejections += 1;
                        state.pending_rejections += 1;
                        Some(retry_dt)
                    }
                    FailureKind::RetrySmaller if half >= scene.time.min_step() * (1.0 - 1e-12) => {
                        state.failures += 1;
                        state.pending_retries += 1;
                        Some(half)
                    }
                    _ => None,
                };
                if let Some(next) = retry {
                    state.dt = next;
                    if !bar.is_hidden() && !matches!(f.kind, FailureKind::Rejected { .. }) {
                        bar.println(format!(
                            "window at t = {:.4e} s failed ({}); retrying with dt = {:.3e} s",
                            state.t, f.reason, next
                        ));
                    }
                    continue;
                }
                finish_outputs(scene, &state, &dir)?;
                bar.abandon();
                return Err(RunError::Failed(format!(
                    "window at t = {:.6e} s failed at dt = {:.3e} s: {}; {} (time.min_step = {:.3e} s). Outputs up to t = {:.6e} s are in '{}'",
                    state.t,
                    dt,
                    f.reason,
                    if f.kind == FailureKind::Fatal { "a smaller step would not help" } else { "the step cannot be halved further" },
                    scene.time.min_step(),
                    state.t,
                    dir.display()
                )));
            }
        };
        let seconds = clock.elapsed().as_secs_f64();
        let clipped = dt < state.dt * (1.0 - 1e-9);
        state.t += dt;
        if (state.t - target).abs() < tol_t {
            state.t = target;
        }
        state.window += 1;
        windows_this_run += 1;
        state.mesh_fallbacks += report.mesh_fallbacks;
        let (residual, residual_absolute) = report.final_residual();
        let mut row = vec![
            state.window as f64,
            state.t,
            dt,
            report.iterations as f64,
            residual,
            f64::from(u8::from(residual_absolute)),
            report.columns_used.last().copied().unwrap_or(0) as f64,
            report.columns_filtered as f64,
            report.columns_dropped as f64,
            report.geometry_passes as f64,
            f64::from(u8::from(report.remeshed)),
            report.mesh_fallbacks as f64,
            report.backtracks as f64,
            state.pending_retries as f64,
            state.pending_rejections as f64,
            report.error_estimate.unwrap_or(f64::NAN),
        ];
        row.extend(stepper.min_relative_det_j());
        row.extend(report.seconds.iter().map(|(_, s)| s));
        row.push(seconds);
        state.pending_retries = 0;
        state.pending_rejections = 0;
        state
            .coupling
            .push(row)
            .map_err(|e| RunError::Failed(format!("coupling.csv at t = {:.6e} s: {e}", state.t)))?;

        if (state.t - target).abs() <= tol_t {
            write_output_row(
                scene,
                stepper,
                &mut state,
                &dir,
                report.iterations,
                residual,
            )?;
            state.next_output += 1;
        }
        state.dt = match (&control, report.suggested_dt) {
            // Error control: the controller's proposal. A window shortened to end at an output
            // time is judged at the planned dt, with its error scaled to that step.
            (Some(c), Some(_)) if clipped => {
                c.next_after_short(state.dt, dt, report.error_estimate)
            }
            (Some(_), Some(next)) => next,
            // Fixed step: grow back by ×2 after a retry.
            _ => (state.dt * 2.0).min(scene.time.step),
        };
        bar.set_position((1000.0 * state.t / end).round() as u64);
        bar.set_message(format!(
            "t = {:.3} / {:.3} ms  dt {:.2e} s  iters {}  res {:.1e}",
            state.t * 1e3,
            end * 1e3,
            dt,
            report.iterations,
            residual
        ));
        tracing::debug!(
            window = state.window,
            t = state.t,
            dt,
            iterations = report.iterations,
            residual,
            seconds,
            "window done"
        );

        let ce = scene.time.checkpoint_every;
        if ce > 0 && state.window % ce == 0 && state.t < end - tol_t {
            write_checkpoint(&scene_toml, stepper, &mut state, &dir)?;
            if opts.stop_after_checkpoints == Some(state.checkpoints_written) {
                bar.abandon();
                return Err(RunError::Interrupted);
            }
        }
    }
    bar.finish_and_clear();
    finish_outputs(scene, &state, &dir)?;
    // A finished run keeps no checkpoint (a --resume of a finished run has nothing to do).
    let _ = std::fs::remove_file(dir.join(CHECKPOINT_FILE));
    let iters_all = state.coupling.column("iterations").unwrap_or_default();
    let mean_iterations = if iters_all.is_empty() {
        0.0
    } else {
        iters_all.iter().sum::<f64>() / iters_all.len() as f64
    };
    let smallest = |name: &str| {
        state
            .coupling
            .column(name)
            .and_then(|c| c.into_iter().filter(|x| x.is_finite()).reduce(f64::min))
            .unwrap_or(f64::NAN)
    };
    let remeshes = state
        .coupling
        .column("remeshed")
        .map_or(0, |c| c.iter().filter(|&&x| x > 0.5).count());
    Ok(RunSummary {
        windows: state.window,
        t_end: state.t,
        wall_seconds: crate::process_seconds(),
        resumed,
        mean_iterations,
        retried_windows: state.failures,
        rejected_windows: state.rejections,
        mesh_fallbacks: state.mesh_fallbacks,
        remeshes,
        min_det_j: [smallest("min_det_j_solid"), smallest("min_det_j_fluid")],
        out: dir,
    })
}

/// Progress by simulated time (per mille of the end time): with error-controlled windows the
/// number of windows is not known in advance.
fn progress_bar(quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {msg} ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

fn write_checkpoint(
    scene_toml: &str,
    stepper: &dyn CoupledStepper,
    state: &mut RunnerState,
    dir: &Path,
) -> Result<(), RunError> {
    state.checkpoints_written += 1;
    let mut runner = state.clone();
    runner.wall_seconds_before += crate::process_seconds();
    let ck = Checkpoint {
        scene_toml: scene_toml.to_string(),
        runner,
        stepper: stepper
            .save_checkpoint()
            .map_err(|e| RunError::Failed(format!("checkpoint: {e}")))?,
    };
    let bytes = bincode::serde::encode_to_vec(&ck, bincode::config::standard())
        .map_err(|e| RunError::Failed(format!("checkpoint: {e}")))?;
    let bytes = crate::run::checkpoint::encode(scene_toml, &bytes);
    atomic_write(&dir.join(CHECKPOINT_FILE), &bytes).map_err(RunError::Failed)?;
    // The partial series is useful while running.
    state
        .series
        .write(&dir.join("series.csv"))
        .map_err(RunError::Failed)?;
    tracing::info!(
        t = state.t,
        window = state.window,
        bytes = bytes.len(),
        "checkpoint written"
    );
    Ok(())
}

fn write_output_row(
    scene: &Scene,
    stepper: &mut dyn CoupledStepper,
    state: &mut RunnerState,
    dir: &Path,
    iters: usize,
    residual: f64,
) -> Result<(), RunError> {
    let b = stepper.particle_boundary();
    let m = shape::metrics(
        &b,
        &state.landmarks,
        scene.particle_length(),
        state.prev_theta,
    );
    state.prev_theta = Some(m.theta_deg);
    let v = stepper.mean_velocity();
    let row = vec![
        state.t,
        m.centroid[0],
        m.centroid[1],
        v[0],
        v[1],
        m.theta_deg,
        m.bend,
        m.stretch,
        iters as f64,
        residual,
    ];
    state.series.push(row).map_err(|e| {
        RunError::Failed(format!(
            "series.csv at t = {:.6e} s: {e}; stopping rather than writing it",
            state.t
        ))
    })?;
    let vb = stepper.boundary_velocity();
    for (k, x) in b.iter().enumerate() {
        let v = vb.as_ref().and_then(|v| v.get(k)).copied().unwrap_or([0.0; 2]);
        state
            .interface
            .push(vec![state.t, k as f64, x[0], x[1], v[0], v[1]])
            .map_err(|e| {
                RunError::Failed(format!(
                    "interface.csv at t = {:.6e} s: {e}; stopping rather than writing it",
                    state.t
                ))
            })?;
    }
    let tol = 1e-9 * scene.time.step.max(1e-30);
    for (k, &to) in scene.output.outline_times.iter().enumerate() {
        if !state.outline_times_done[k] && state.t + tol >= to {
            state.outline_times_done[k] = true;
            state.outlines.push(LabelledOutline {
                label: crate::outputs::plots::time_label(state.t),
                points: b.clone(),
            });
        }
    }
    if scene.output.vtu {
        let files = stepper
            .write_frame(dir, state.frame)
            .map_err(RunError::Failed)?;
        if !files.files.is_empty() {
            state.frames.push((state.t, files));
            write_pvd_index(state, dir)?;
        }
        state.frame += 1;
    }
    if scene.output.pictures {
        for (k, &tf) in scene.output.flow_field_times.iter().enumerate() {
            if !state.flow_times_done[k] && state.t + tol >= tf {
                state.flow_times_done[k] = true;
                draw_flow_pictures(&mut *stepper, scene, state.t, m.centroid, dir)
                    .map_err(RunError::Failed)?;
            }
        }
    }
    Ok(())
}

fn finish_outputs(scene: &Scene, state: &RunnerState, dir: &Path) -> Result<(), RunError> {
    state
        .series
        .write(&dir.join("series.csv"))
        .map_err(RunError::Failed)?;
    state
        .coupling
        .write(&dir.join("coupling.csv"))
        .map_err(RunError::Failed)?;
    state
        .interface
        .write(&dir.join("interface.csv"))
        .map_err(RunError::Failed)?;
    write_pvd_index(state, dir)?;
    if scene.output.pictures {
        draw_run_pictures(scene, &state.outlines, &state.series, dir).map_err(RunError::Failed)?;
    }
    Ok(())
}

/// The window (m) of the flow and field pictures around a particle centred at `centroid`:
/// ±max(L_p, 4a) along the channel, 0.8 of that across, clipped to the walls.
pub fn flow_window(scene: &Scene, centroid: [f64; 2]) -> [f64; 4] {
    let c = centroid;
    let half_w = scene.particle_length().max(4.0 * scene.particle_radius());
    let hh = 0.5 * scene.channel.height;
    [
        c[0] - half_w,
        c[0] + half_w,
        (c[1] - 0.8 * half_w).max(-hh),
        (c[1] + 0.8 * half_w).min(hh),
    ]
}

/// The pictures of one `output.flow_field_times` entry at time `t`: `efield_t*.png` (|E| with
/// DEP forces, when there is a field) and `flow_t*.png` (uₓ with streamlines), each with its
/// SVG twin.
pub fn draw_flow_pictures<S: CoupledStepper + ?Sized>(
    stepper: &mut S,
    scene: &Scene,
    t: f64,
    centroid: [f64; 2],
    dir: &Path,
) -> Result<(), String> {
    let window = flow_window(scene, centroid);
    let name = format!("flow_t{:.3}ms.png", t * 1e3);
    let ename = format!("efield_t{:.3}ms.png", t * 1e3);
    let etitle = format!(
        "{}: |E|, {}",
        scene.title,
        crate::outputs::plots::time_label(t)
    );
    stepper.electric_picture(&dir.join(&ename), &etitle, window)?;
    let title = format!("{}: {}", scene.title, crate::outputs::plots::time_label(t));
    if !stepper.flow_picture(&dir.join(&name), &title, window)? {
        tracing::warn!("no fluid velocity available for the flow picture at t = {t}");
    }
    Ok(())
}

/// The pictures drawn at the end of a run from its outlines and series.csv: `outlines.png`
/// (with `outlines.csv`), `angle_bend.png` and `velocity.png`, each with its SVG twin.
pub fn draw_run_pictures(
    scene: &Scene,
    outlines: &[LabelledOutline],
    series: &CsvTable,
    dir: &Path,
) -> Result<(), String> {
    if !outlines.is_empty() {
        let mut csv = crate::outputs::files::header_line(&["outline", "t", "x", "y"]);
        for (k, o) in outlines.iter().enumerate() {
            let t = scene
                .output
                .outline_times
                .get(k)
                .copied()
                .unwrap_or(f64::NAN);
            for p in &o.points {
                csv += &format!("{k},{t:?},{:?},{:?}\n", p[0], p[1]);
            }
        }
        atomic_write(&dir.join("outlines.csv"), csv.as_bytes())?;
        let x0 = -0.5 * scene.channel.length;
        let xs: Vec<f64> = outlines
            .iter()
            .flat_map(|o| o.points.iter().map(|p| p[0]))
            .collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::MAX, f64::MIN), |a, &x| (a.0.min(x), a.1.max(x)));
        let pad = 0.5 * scene.channel.height.min(scene.channel.length);
        let range = [(lo - 0.3 * pad).max(x0.min(lo)), hi + 0.3 * pad];
        crate::outputs::plots::outlines_picture(
            &dir.join("outlines.png"),
            &scene.title,
            outlines,
            range,
            scene.channel.height,
        )?;
    }
    if series.rows.len() >= 2 {
        let t = series.column("t").unwrap_or_default();
        let curve = |name: &str, scale: f64| -> Vec<[f64; 2]> {
            let y = series.column(name).unwrap_or_default();
            t.iter().zip(y).map(|(a, b)| [a * 1e3, b * scale]).collect()
        };
        use crate::outputs::plots::{Axis, Chart, Series};
        let chart = |png: &str, y: Axis, y2: Option<Axis>, series: Vec<Series>| {
            let c = Chart {
                title: scene.title.clone(),
                x: Axis::linear("t (ms)"),
                y,
                y2,
                series,
                notes: Vec::new(),
            };
            crate::outputs::plots::curves_picture(&dir.join(png), &c)
        };
        // One quantity per axis: θ, bend and D in three stacked panels over the same t.
        let panel = |y: &str, name: &str, k: usize| {
            crate::outputs::plots::Panel::Chart(Chart {
                title: String::new(),
                x: Axis::linear("t (ms)"),
                y: Axis::linear(y),
                y2: None,
                series: vec![Series::line("", curve(name, 1.0)).colour(k)],
                notes: Vec::new(),
            })
        };
        crate::outputs::plots::draw_figure(
            &dir.join("angle_bend.png"),
            &crate::outputs::plots::Figure {
                title: scene.title.clone(),
                panels: vec![
                    panel("θ (°)", "theta_deg", 0),
                    panel("bend (–)", "bend", 1),
                    panel("stretch ratio D (–)", "stretch_D", 2),
                ],
                columns: 1,
                panel_size: (900, 260),
                shared_legend: false,
                notes: Vec::new(),
            },
        )?;
        chart(
            "velocity.png",
            Axis::linear("mean particle velocity (µm/s)"),
            None,
            vec![
                Series::line("uₚ (x)", curve("up", 1e6)),
                Series::line("vₚ (y)", curve("vp", 1e6)).dashed(),
            ],
        )?;
    }
    Ok(())
}

/// Rewrites the `.pvd` index of every frame collection (fluid, solid) from the frames so
/// far, atomically: called after every frame, so a killed run leaves a valid index.
fn write_pvd_index(state: &RunnerState, dir: &Path) -> Result<(), RunError> {
    if !state.frames.is_empty() {
        let mut names: Vec<String> = Vec::new();
        for (_, f) in &state.frames {
            for (c, _) in &f.files {
                if !names.contains(c) {
                    names.push(c.clone());
                }
            }
        }
        for name in names {
            let mut pvd = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n");
            for (t, f) in &state.frames {
                for (c, file) in &f.files {
                    if *c == name {
                        pvd += &format!(
                            "    <DataSet timestep=\"{t:e}\" part=\"0\" file=\"{file}\"/>\n"
                        );
                    }
                }
            }
            pvd += "  </Collection>\n</VTKFile>\n";
            atomic_write(&dir.join(format!("{name}.pvd")), pvd.as_bytes())
                .map_err(RunError::Failed)?;
        }
    }
    Ok(())
}

/// Sends the tracing log to the run folder's `ekfsi.log` (see `runlog.rs`).
fn attach_log(dir: &Path, append: bool) {
    if let Err(e) = crate::run::runlog::attach(dir, append) {
        tracing::warn!("{e}");
    }
}

/// SIGINT / SIGTERM at a window boundary: checkpoint (so `--resume` continues from here) and
/// the outputs so far, then the error that makes `ekfsi run` exit 130.
fn stop_on_signal(
    scene: &Scene,
    scene_toml: &str,
    stepper: &mut dyn CoupledStepper,
    state: &mut RunnerState,
    dir: &Path,
) -> RunError {
    let sig = crate::run::interrupt::signal_name().unwrap_or("signal");
    tracing::warn!(
        t = state.t,
        window = state.window,
        "{sig}: stopping at the window boundary"
    );
    if let Err(e) = write_checkpoint(scene_toml, stepper, state, dir) {
        return e;
    }
    if let Err(e) = finish_outputs(scene, state, dir) {
        return e;
    }
    RunError::Signalled(format!(
        "{sig}: stopped at t = {:.6e} s after window {}; checkpoint and outputs so far are in '{}'; continue with --resume",
        state.t,
        state.window,
        dir.display()
    ))
}

/// Reads `dir/checkpoint.bin` for `--resume`: magic number, format version and scene hash
/// first (`checkpoint.rs`), each mismatch one line naming what differs.
fn read_checkpoint(dir: &Path, scene_toml: &str) -> Result<Checkpoint, RunError> {
    use crate::run::checkpoint::{check, first_difference, payload, HeaderError, FORMAT_VERSION};
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&path)
        .map_err(|e| RunError::Input(format!("--resume: cannot read checkpoint: {e}")))?;
    let decode = |b: &[u8]| -> Result<Checkpoint, String> {
        bincode::serde::decode_from_slice(b, bincode::config::standard())
            .map(|(c, _)| c)
            .map_err(|e| e.to_string())
    };
    match check(&bytes, scene_toml) {
        Ok(p) => decode(p).map_err(|e| {
            RunError::Input(format!(
                "--resume: '{}' is damaged ({e}); run with --force to start over",
                path.display()
            ))
        }),
        Err(HeaderError::NotACheckpoint) => Err(RunError::Input(format!(
            "--resume: '{}' is not an ekfsi checkpoint (no EKFSICKP magic number: an older ekfsi's or another file); run with --force to start over",
            path.display()
        ))),
        Err(HeaderError::Version { found }) => Err(RunError::Input(format!(
            "--resume: '{}' has checkpoint format version {found}, this ekfsi reads version {FORMAT_VERSION}; resume it with the ekfsi that wrote it or run with --force to start over",
            path.display()
        ))),
        Err(HeaderError::Scene { found, expected }) => {
            let what = payload(&bytes)
                .and_then(|p| decode(p).ok())
                .map(|ck| first_difference(scene_toml, &ck.scene_toml))
                .unwrap_or_else(|| "the stored scene is unreadable".into());
            Err(RunError::Input(format!(
                "--resume: the scene differs from the one '{}' was started with (scene hash {expected:016x}, checkpoint {found:016x}: {what}); resume with the same scene ({}) or use --force",
                dir.display(),
                RESOLVED_SCENE_FILE
            )))
        }
    }
}

/// The stepper's part of the checkpoint in run folder `dir` (for an `FsiStepper`: the coupler's
/// checkpoint with its interface history and both participants' states), read with `scene`.
/// Tests compare two runs' states with it (`cases/tests/serve.rs`).
pub fn checkpoint_stepper_bytes(scene: &Scene, dir: &Path) -> Result<Vec<u8>, String> {
    read_checkpoint(dir, &scene.to_toml())
        .map(|c| c.stepper)
        .map_err(|e| e.to_string())
}

/// Whether `dir`'s checkpoint can be resumed with `scene` (header and payload readable), without
/// building anything: the same one-line errors as the resume itself.
pub fn check_resume(scene: &Scene, dir: &Path) -> Result<(), RunError> {
    read_checkpoint(dir, &scene.to_toml()).map(|_| ())
}
