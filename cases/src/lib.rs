//! `cases`: scenes, the wiring of the ekfsi solvers to the coupler, the runner, outputs, and
//! the `ekfsi` command-line program. One directory a role. No import cycle runs between the
//! files, nor between the directories (`tests/module_graph.rs` checks both): a module imports
//! only from the roles above it in the table (`commands` from all, `scene` from none).
//!
//! | module | role |
//! |---|---|
//! | [`error`] | what a command returns when it does not succeed ([`error::CommandError`]) and the exit code of each outcome |
//! | [`scene`] | scene files (TOML, SI units): schema, defaults, nearest-key diagnostics, validation, derived quantities, the effect vocabulary and report, coupling advice, the shipped scenes |
//! | [`adapters`] | the participant adapters, one per participant (fluid, solid — hyperelastic or rigid) |
//! | [`outputs`] | what runs write and draw: files and CSV tables, pictures, VTU frames, shape metrics |
//! | [`system`] | the build of a coupled system: scene → solver inputs, meshes (generated or Gmsh), the coupler |
//! | [`run`] | the one time loop (`run::runner::drive`: any stepper, any probe), the capsule probe of the scene runs, the coupled system as a stepper, checkpoints, signals, the run log |
//! | [`turek_hron`] | the Turek–Hron FSI benchmark: its channel, flag and coupler, on the adapters and the time loop of the scene runs, with its own probe (point A, drag, lift) |
//! | [`commands`] | the commands of `ekfsi` and the command line |

pub mod adapters;
pub mod commands;
pub mod error;
pub mod outputs;
pub mod run;
pub mod scene;
pub mod system;
pub mod turek_hron;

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
