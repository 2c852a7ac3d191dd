//! `ekfsi bench`: what the default (or a given) scene costs on this machine.
//!
//! Prints a table: mesh sizes, wall time, median and mean time per window, mean coupling
//! iterations, one fluid solve (assemble + factorise + solve on the initial mesh, median of 3)
//! and the ratio of a coupled window to it, peak resident memory.

use crate::error::CommandError;
use crate::outputs::files::{read_csv, FolderMode};
use crate::run::runner::RunOptions;
use crate::scene::Scene;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// While it lives, scenes are built as if another run shared the cores
/// ([`crate::system::CONCURRENT_RUNS`]): no set-up work on a second thread.
struct SequentialSetup;

impl SequentialSetup {
    fn new() -> Self {
        crate::system::CONCURRENT_RUNS.fetch_add(2, std::sync::atomic::Ordering::SeqCst);
        SequentialSetup
    }
}

impl Drop for SequentialSetup {
    fn drop(&mut self) {
        crate::system::CONCURRENT_RUNS.fetch_sub(2, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Times one fluid solve (potential + Stokes, zero interface velocity) on the scene's initial
/// mesh: the median of three fresh solvers (each assembles, analyses, factorises, solves), s.
/// The solvers are built as for a run that shares the cores ([`SequentialSetup`]): the
/// Stokes analysis then runs inside the timed solve, not in the background during the
/// build, so that the reference is the same sequential work as before the overlap existed.
pub fn one_fluid_solve_seconds(scene: &Scene) -> Result<(f64, usize), String> {
    let mut times = Vec::new();
    let mut nodes = 0;
    let _sequential = SequentialSetup::new();
    for _ in 0..3 {
        let built = crate::system::build(scene)?;
        nodes = built.fluid_nodes;
        let mut f = built.fluid.lock().unwrap_or_else(|p| p.into_inner());
        let n_if = f.reference_interface.len();
        let t0 = Instant::now();
        f.solver.solve_potential().map_err(|e| e.to_string())?;
        f.solver
            .solve_flow(scene.time.step, &vec![[0.0; 2]; n_if])
            .map_err(|e| e.to_string())?;
        times.push(t0.elapsed().as_secs_f64());
        drop(f);
        built.coupler.shutdown();
    }
    Ok((median(&mut times), nodes))
}

/// Runs the benchmark and prints its table.
pub fn bench(mut scene: Scene, end: Option<f64>) -> Result<(), CommandError> {
    if let Some(e) = end {
        if !(e > 0.0 && e.is_finite()) {
            return Err(CommandError::input(format!(
                "--end = {e} must be > 0 (s), the simulated time of the bench run"
            )));
        }
        scene.time.end = e;
        scene.output.outline_times.retain(|t| *t <= e);
        scene.output.flow_field_times.retain(|t| *t <= e);
    }
    scene.output.vtu = false;
    scene.output.pictures = false;
    scene.time.checkpoint_every = 0;
    let dir = std::env::temp_dir().join(format!("ekfsi-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (fluid_solve, nodes) =
        one_fluid_solve_seconds(&scene).map_err(|e| CommandError::failed(format!("bench: {e}")))?;
    let opts = RunOptions {
        out: dir.clone(),
        mode: FolderMode::New,
        quiet: true,
        stop_after_checkpoints: None,
    };
    let t0 = Instant::now();
    let summary = crate::run::stepper::run_scene(&scene, &opts)
        .map_err(|e| CommandError::failed(format!("bench run: {e}")))?;
    let wall = t0.elapsed().as_secs_f64();
    let coupling = read_csv(&dir.join("coupling.csv")).ok();
    let mut per_window = coupling
        .as_ref()
        .and_then(|c| c.column("total_s"))
        .unwrap_or_default();
    let mean_window = per_window.iter().sum::<f64>() / per_window.len().max(1) as f64;
    let med_window = median(&mut per_window);
    let stage = |name: &str| {
        coupling
            .as_ref()
            .and_then(|c| c.column(name))
            .map(|v| v.iter().sum::<f64>())
            .unwrap_or(f64::NAN)
    };
    // U_p as `ekfsi study` takes it (mean centroid velocity over the run) and the final
    // bend, printed to full precision so that two builds can be compared (issue 18: an
    // optimisation must keep them to 1e-6 relative).
    let series = read_csv(&dir.join("series.csv")).ok();
    let col = |n: &str| {
        series
            .as_ref()
            .and_then(|c| c.column(n))
            .unwrap_or_default()
    };
    let (xs, ts) = (col("xc"), col("t"));
    let up = match (xs.first(), xs.last(), ts.first(), ts.last()) {
        (Some(x0), Some(x1), Some(t0), Some(t1)) if t1 > t0 => (x1 - x0) / (t1 - t0),
        _ => f64::NAN,
    };
    let bend = col("bend").last().copied().unwrap_or(f64::NAN);
    let peak = crate::peak_memory_bytes()
        .map(|b| b as f64 / (1u64 << 20) as f64)
        .unwrap_or(f64::NAN);
    println!("ekfsi bench: {}", scene.title);
    println!("| quantity | value |");
    println!("|---|---|");
    println!("| fluid nodes (P2) | {nodes} |");
    println!(
        "| simulated time | {:.4e} s in {} windows ({} retried, {} rejected) |",
        summary.t_end, summary.windows, summary.retried_windows, summary.rejected_windows
    );
    println!("| wall time (build + run) | {wall:.2} s |");
    println!("| time per window, median / mean | {med_window:.4} / {mean_window:.4} s |");
    println!(
        "| mean coupling iterations | {:.2} |",
        summary.mean_iterations
    );
    println!("| one fluid solve (median of 3) | {fluid_solve:.4} s |");
    println!(
        "| coupled window / fluid solve (median) | {:.2} |",
        med_window / fluid_solve
    );
    let names: Vec<&str> = coupler::Stage::TIMED.iter().map(|s| s.name()).collect();
    let totals: Vec<String> = coupler::Stage::TIMED
        .iter()
        .map(|s| format!("{:.2}", stage(&format!("{}_s", s.name()))))
        .collect();
    println!(
        "| stage totals: {} | {} s |",
        names.join(" / "),
        totals.join(" / ")
    );
    println!("| peak resident memory | {peak:.0} MiB |");
    println!("| U_p (mean centroid velocity), final bend | {up:.10e} m/s, {bend:.10e} |");
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// What the pictures of one scene cost against its run (`ekfsi bench --pictures`).
#[derive(Clone, Debug)]
pub struct PictureCost {
    pub name: String,
    pub fluid_nodes: usize,
    /// Windows of the full run (`time.end / time.step`).
    pub windows: usize,
    /// Build (meshes, solvers) s.
    pub build_s: f64,
    /// Median wall time of the measured windows, s.
    pub window_s: f64,
    /// Estimated wall time of the whole run without pictures: build + windows × median window, s.
    pub run_s: f64,
    /// Flow-field entries (`output.flow_field_times`) and their pictures' total wall time
    /// (|E| and uₓ pictures with their SVG twins), s.
    pub flow_entries: usize,
    pub flow_s: f64,
    /// End-of-run pictures (outlines, θ/bend/D, velocity, with SVG twins), s.
    pub final_s: f64,
}

impl PictureCost {
    /// Picture wall time over the run's wall time.
    pub fn share(&self) -> f64 {
        (self.flow_s + self.final_s) / self.run_s
    }
}

/// Measures what the pictures of `scene` cost: builds the coupled system, steps `windows`
/// windows (median wall time per window; the run's wall time is estimated from it), then draws
/// every picture the run would draw, on the state reached, into a temporary folder: the |E|
/// and flow pictures once per `output.flow_field_times` entry, and the end-of-run pictures
/// with as many outlines and series rows as the full run has.
pub fn picture_cost(name: &str, scene: &Scene, windows: usize) -> Result<PictureCost, String> {
    use crate::run::capsule::ParticleStepper;
    use crate::run::runner::CoupledStepper;
    let t0 = Instant::now();
    let mut st = crate::run::stepper::FsiStepper::new(scene)?;
    let build_s = t0.elapsed().as_secs_f64();
    let fluid_nodes = st.built.fluid_nodes;
    let dt = scene.time.step;
    let mut times = Vec::new();
    let mut t = 0.0;
    for _ in 0..windows.max(1) {
        let t1 = Instant::now();
        st.step_window(t, dt)
            .map_err(|f| format!("window at t = {t:e} s: {}", f.reason))?;
        times.push(t1.elapsed().as_secs_f64());
        t += dt;
    }
    let window_s = median(&mut times);
    let n_windows = (scene.time.end / dt - 1e-9).ceil().max(1.0) as usize;
    let run_s = build_s + n_windows as f64 * window_s;
    let tag: String = name
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '.' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let dir =
        std::env::temp_dir().join(format!("ekfsi-picture-bench-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let b = st.particle_boundary();
    let c = crate::outputs::shape::centroid(&b);
    let t1 = Instant::now();
    if scene.output.pictures {
        for &tf in &scene.output.flow_field_times {
            crate::run::capsule::draw_flow_pictures(&mut st, scene, tf, c, &dir)?;
        }
    }
    let flow_s = t1.elapsed().as_secs_f64();
    // The end-of-run pictures with the full run's number of outlines and series rows.
    let outlines: Vec<crate::outputs::plots::LabelledOutline> = scene
        .output
        .outline_times
        .iter()
        .enumerate()
        .map(|(k, &to)| crate::outputs::plots::LabelledOutline {
            label: crate::outputs::plots::time_label(to),
            points: b.iter().map(|p| [p[0] + 1e-7 * k as f64, p[1]]).collect(),
        })
        .collect();
    let mut series = crate::outputs::files::CsvTable::new(&crate::run::capsule::SERIES_HEADER);
    let v = st.mean_velocity();
    for (k, to) in crate::run::runner::output_times(scene)
        .into_iter()
        .enumerate()
    {
        let s = k as f64 * 1e-3;
        series.push(vec![
            to,
            c[0],
            c[1],
            v[0],
            v[1],
            90.0 - s,
            s,
            0.5 * s,
            4.0,
            1e-5,
        ])?;
    }
    let t2 = Instant::now();
    if scene.output.pictures {
        crate::run::capsule::draw_run_pictures(scene, &outlines, &series, &dir)?;
    }
    let final_s = t2.elapsed().as_secs_f64();
    st.built.coupler.shutdown();
    let _ = std::fs::remove_dir_all(&dir);
    Ok(PictureCost {
        name: name.into(),
        fluid_nodes,
        windows: n_windows,
        build_s,
        window_s,
        run_s,
        flow_entries: if scene.output.pictures {
            scene.output.flow_field_times.len()
        } else {
            0
        },
        flow_s,
        final_s,
    })
}

/// `ekfsi bench --pictures`: [`picture_cost`] of every shipped scene (or of the given one),
/// printed as a table; a failure when a scene could not be measured.
pub fn picture_bench(scenes: Vec<(String, Scene)>, windows: usize) -> Result<(), CommandError> {
    println!(
        "ekfsi bench --pictures: picture wall time against the run's (estimated from {windows} windows: build + windows × median window)"
    );
    println!("| scene | fluid nodes | windows | run (est.) s | flow entries | flow + |E| pictures s | end pictures s | pictures / run |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut worst: Option<(f64, String)> = None;
    let mut failed = 0;
    for (name, sc) in &scenes {
        match picture_cost(name, sc, windows) {
            Ok(r) => {
                println!(
                    "| {} | {} | {} | {:.1} | {} | {:.2} | {:.2} | {:.2} % |",
                    r.name,
                    r.fluid_nodes,
                    r.windows,
                    r.run_s,
                    r.flow_entries,
                    r.flow_s,
                    r.final_s,
                    100.0 * r.share()
                );
                if worst.as_ref().map_or(true, |w| r.share() > w.0) {
                    worst = Some((r.share(), r.name.clone()));
                }
            }
            Err(e) => {
                println!("| {name} | not measured: {e} | | | | | | |");
                failed += 1;
            }
        }
    }
    if let Some((s, n)) = worst {
        println!("largest share: {:.2} % ({n})", 100.0 * s);
    }
    if failed > 0 {
        Err(CommandError::failed(format!(
            "bench --pictures: {failed} of {} scenes not measured (their rows say why)",
            scenes.len()
        )))
    } else {
        Ok(())
    }
}
