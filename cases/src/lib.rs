//! `cases`: scenes, the wiring of the ekfsi solvers to the coupler, outputs, and the `ekfsi`
//! command-line program.
//!
//! | module | what it holds |
//! |---|---|
//! | [`scene`] | scene files (TOML, SI units), defaults, validation with field-naming messages |
//! | [`effects`] | the effect vocabulary (DESIGN.md §6) and the effect report (Re, Ca, DEP ratio, 2a/d) |
//! | [`shape`] | shape metrics from boundary nodes: centroid, long-axis angle, bend, stretch ratio |
//! | [`plots`] | the pictures (plotters, PNG + SVG, shipped DejaVu font): charts on linear/log/twin axes, outlines in the channel, flow and field maps with colour bars, multi-panel figures |
//! | [`output`] | atomic writes, CSV tables, run-folder rules (`--force`, `--resume`) |
//! | [`runner`] | the time-window driver: retries with dt/2, checkpoints, progress, series.csv |
//! | [`gmsh`] | a scene's Gmsh mesh file: check, read into fluid + particle meshes with the interface map, write |
//! | [`library`] | the scenes shipped in `cases/scenes/` (one per seed figure member) |
//! | [`batch`] | the members of a sweep, figure or study: one folder, run here or as a SLURM job array, collected into the command's tables |
//! | [`members`] | a member's `run_summary.toml` and its status (ok, failed, missing, running), read in one place |
//! | [`slurm`] | the job-array script, `sbatch`, and what `squeue` / `sacct` say about the tasks |

pub mod advice;
pub mod batch;
pub mod bench;
pub mod checkpoint;
pub mod cli;
pub mod effects;
pub mod error;
pub mod figures;
pub mod fsi;
pub mod gmsh;
pub mod interrupt;
pub mod library;
pub mod members;
pub mod output;
pub mod plots;
pub mod runlog;
pub mod runner;
pub mod scene;
pub mod serve;
pub mod shape;
pub mod slurm;
pub mod study;
pub mod sweep;
pub mod turek_hron;
pub mod vtu;

/// Testing aid: `EKFSI_STOP_AFTER_CHECKPOINTS=n` makes `ekfsi run` stop right after its n-th
/// checkpoint without final outputs, as a killed run would leave its folder (for resume tests).
pub fn testing_stop_after() -> Option<usize> {
    std::env::var("EKFSI_STOP_AFTER_CHECKPOINTS")
        .ok()?
        .trim()
        .parse()
        .ok()
}

static PROCESS_START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();

/// Marks the process start for [`process_seconds`] (the first call wins; `ekfsi` calls it first).
pub fn mark_process_start() {
    let _ = PROCESS_START.get_or_init(std::time::Instant::now);
}

/// Wall seconds since [`mark_process_start`] (or since the first call of this function).
pub fn process_seconds() -> f64 {
    PROCESS_START
        .get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

/// Peak resident memory of this process (VmHWM), bytes, where /proc provides it.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
