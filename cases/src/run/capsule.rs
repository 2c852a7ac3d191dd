//! The capsule probe: what a scene run records of its particle — `series.csv` (t, xc, yc, up,
//! vp, theta_deg, bend, stretch_D, iters, residual) and `interface.csv` (t, node, x, y, vx, vy
//! of every interface node) at the output times, the outlines at
//! `output.outline_times`, VTU frames and the flow and field pictures — and [`run`], the time
//! loop of `run/runner.rs` with it.
//!
//! A stepper shows its particle to this probe through [`ParticleStepper`]: the boundary, the
//! mean velocity (seed eq. 13), frames and pictures. The loop itself needs none of it.

use crate::outputs::files::{atomic_write, CsvTable};
use crate::outputs::plots::LabelledOutline;
use crate::outputs::shape::{self, Landmarks};
use crate::run::runner::{
    coupling_header, drive, CoupledStepper, Observation, Probe, RunError, RunOptions, RunSummary,
    Schedule,
};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Files a stepper wrote for one output frame (for the PVD index).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameFiles {
    /// (collection name e.g. "fluid", file name relative to the run folder).
    pub files: Vec<(String, String)>,
}

/// A coupled system with one particle, as the capsule probe sees it.
pub trait ParticleStepper: CoupledStepper {
    /// Current particle boundary (m), counter-clockwise, the same nodes in the same order at
    /// every call.
    fn particle_boundary(&self) -> Vec<[f64; 2]>;
    /// Seed eq. 13 mean particle velocity (area average of ∂w/∂t), m/s.
    fn mean_velocity(&self) -> [f64; 2];
    /// Velocity (m/s) of the nodes of [`ParticleStepper::particle_boundary`], same order, as
    /// the solid's integrator gives it (the interface velocity the fluid sees); default: none
    /// (written as zeros in `interface.csv`).
    fn boundary_velocity(&self) -> Option<Vec<[f64; 2]>> {
        None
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
    /// [`ParticleStepper::fluid_velocity_at`] at every pixel; a stepper holding a mesh field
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
/// the interface order ([`ParticleStepper::particle_boundary`]), its position (m) and velocity
/// (m/s). Two runs of one scene have the same interface nodes, so their rows compare node by
/// node: this is the interface motion `time.tolerance` controls (`coupler/src/timestep.rs`).
pub const INTERFACE_HEADER: [&str; 6] = ["t", "node", "x", "y", "vx", "vy"];

/// What the capsule probe has recorded so far (checkpointed).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CapsuleRecord {
    pub frame: usize,
    pub prev_theta: Option<f64>,
    pub series: CsvTable,
    /// `interface.csv` rows ([`INTERFACE_HEADER`]).
    pub interface: CsvTable,
    pub outlines: Vec<LabelledOutline>,
    pub outline_times_done: Vec<bool>,
    pub flow_times_done: Vec<bool>,
    pub frames: Vec<(f64, FrameFiles)>,
    pub landmarks: Landmarks,
}

/// The capsule probe of a scene run into `dir`.
pub struct CapsuleProbe<'a> {
    scene: &'a Scene,
    dir: PathBuf,
    pub record: CapsuleRecord,
}

impl<'a> CapsuleProbe<'a> {
    /// A probe that has recorded nothing; `boundary` is the particle at t = 0 (its landmarks).
    pub fn new(scene: &'a Scene, dir: &Path, boundary: &[[f64; 2]]) -> Self {
        CapsuleProbe {
            scene,
            dir: dir.to_path_buf(),
            record: CapsuleRecord {
                frame: 0,
                prev_theta: Some(scene.particle.angle_deg),
                series: CsvTable::new(&SERIES_HEADER),
                interface: CsvTable::new(&INTERFACE_HEADER),
                outlines: Vec::new(),
                outline_times_done: vec![false; scene.output.outline_times.len()],
                flow_times_done: vec![false; scene.output.flow_field_times.len()],
                frames: Vec::new(),
                landmarks: Landmarks::from_reference(boundary, scene.particle.angle_deg),
            },
        }
    }
}

impl<S: ParticleStepper + ?Sized> Probe<S> for CapsuleProbe<'_> {
    fn observe(&mut self, stepper: &mut S, at: &Observation<'_>) -> Result<(), RunError> {
        if !at.output {
            return Ok(());
        }
        let (iters, residual) = match at.report {
            Some(r) => (r.iterations, r.final_residual().0),
            None => (0, 0.0),
        };
        write_output_row(
            self.scene,
            stepper,
            &mut self.record,
            &self.dir,
            at.t,
            iters,
            residual,
        )
    }
    fn save(&self) -> Result<Vec<u8>, String> {
        bincode::serde::encode_to_vec(&self.record, bincode::config::standard())
            .map_err(|e| e.to_string())
    }
    fn load(&mut self, bytes: &[u8]) -> Result<(), String> {
        let (r, _): (CapsuleRecord, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| format!("the particle's record: {e}"))?;
        self.record = r;
        Ok(())
    }
    fn checkpointed(&self) -> Result<(), RunError> {
        // The partial series is useful while running.
        self.record
            .series
            .write(&self.dir.join("series.csv"))
            .map_err(RunError::Failed)
    }
    fn finish(&self) -> Result<(), RunError> {
        let state = &self.record;
        state
            .series
            .write(&self.dir.join("series.csv"))
            .map_err(RunError::Failed)?;
        state
            .interface
            .write(&self.dir.join("interface.csv"))
            .map_err(RunError::Failed)?;
        write_pvd_index(state, &self.dir)?;
        if self.scene.output.pictures {
            draw_run_pictures(self.scene, &state.outlines, &state.series, &self.dir)
                .map_err(RunError::Failed)?;
        }
        Ok(())
    }
}

/// Runs `stepper` through the scene's time windows with the capsule probe, writing every
/// output into `opts.out`.
pub fn run<S: ParticleStepper + ?Sized>(
    scene: &Scene,
    stepper: &mut S,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let b0 = stepper.particle_boundary();
    let mut probe = CapsuleProbe::new(scene, &opts.out, &b0);
    drive(&Schedule::of_scene(scene), stepper, &mut probe, Some(opts))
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

fn write_output_row<S: ParticleStepper + ?Sized>(
    scene: &Scene,
    stepper: &mut S,
    state: &mut CapsuleRecord,
    dir: &Path,
    t: f64,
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
        t,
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
            t
        ))
    })?;
    let vb = stepper.boundary_velocity();
    for (k, x) in b.iter().enumerate() {
        let v = vb
            .as_ref()
            .and_then(|v| v.get(k))
            .copied()
            .unwrap_or([0.0; 2]);
        state
            .interface
            .push(vec![t, k as f64, x[0], x[1], v[0], v[1]])
            .map_err(|e| {
                RunError::Failed(format!(
                    "interface.csv at t = {t:.6e} s: {e}; stopping rather than writing it"
                ))
            })?;
    }
    let tol = 1e-9 * scene.time.step.max(1e-30);
    for (k, &to) in scene.output.outline_times.iter().enumerate() {
        if !state.outline_times_done[k] && t + tol >= to {
            state.outline_times_done[k] = true;
            state.outlines.push(LabelledOutline {
                label: crate::outputs::plots::time_label(t),
                points: b.clone(),
            });
        }
    }
    if scene.output.vtu {
        let files = stepper
            .write_frame(dir, state.frame)
            .map_err(RunError::Failed)?;
        if !files.files.is_empty() {
            state.frames.push((t, files));
            write_pvd_index(state, dir)?;
        }
        state.frame += 1;
    }
    if scene.output.pictures {
        for (k, &tf) in scene.output.flow_field_times.iter().enumerate() {
            if !state.flow_times_done[k] && t + tol >= tf {
                state.flow_times_done[k] = true;
                draw_flow_pictures(&mut *stepper, scene, t, m.centroid, dir)
                    .map_err(RunError::Failed)?;
            }
        }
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
pub fn draw_flow_pictures<S: ParticleStepper + ?Sized>(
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
fn write_pvd_index(state: &CapsuleRecord, dir: &Path) -> Result<(), RunError> {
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
