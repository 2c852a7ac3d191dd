//! One member of a sweep, figure or study: the run summary `ekfsi run` leaves in its folder, and
//! the member's status as read from that folder (plus the SLURM queue when there is one).
//!
//! `ekfsi run` writes [`RUN_SUMMARY_FILE`] into its run folder whenever it exits after the run
//! started (finished, failed or interrupted; not on bad input, which writes nothing), so that a
//! member's outcome can be read from its folder alone — which is all `ekfsi collect` has on a
//! cluster. [`member_status`] is the one place where `figure`, `sweep`, `study` and `collect`
//! turn a folder (its run summary, the array task's log, the queue) into ok / failed / missing
//! / running with a one-line reason.

use crate::error::{EXIT_FAILED, EXIT_SIGNAL};
use crate::outputs::files::{read_csv, CHECKPOINT_FILE, RESOLVED_SCENE_FILE};
use crate::run::runner::{MeshRecord, RunError, RunOptions, RunSummary};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

pub use crate::outputs::files::RUN_SUMMARY_FILE;

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Reached `time.end`; every output written.
    Finished,
    /// Stopped by a window that could not be completed (exit code 1); outputs up to then kept.
    Failed,
    /// Stopped on purpose after a checkpoint (`EKFSI_STOP_AFTER_CHECKPOINTS`); `--resume` continues.
    Interrupted,
}

/// Contents of `run_summary.toml` (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummaryFile {
    pub status: RunStatus,
    /// Exit code of `ekfsi run` (0 finished, 1 failed or stopped after a checkpoint, 130 stopped
    /// by SIGINT / SIGTERM).
    pub exit_code: i32,
    /// Simulated time reached, s. Finished: the end; failed: the start of the window that could
    /// not be completed (last `t` of coupling.csv, 0 when no window converged); interrupted: the
    /// last series.csv row written with the checkpoint (the checkpoint may be a little later).
    pub t_end_s: f64,
    /// The scene's `time.end`, s.
    pub end_requested_s: f64,
    /// Converged windows (rows of coupling.csv); absent for an interrupted run, whose
    /// coupling.csv is not written.
    pub windows: Option<usize>,
    /// Failed window attempts that were retried at a smaller step. Known for a finished run; the
    /// runner does not report it for a run that stopped, so it is absent then.
    pub retried_windows: Option<usize>,
    /// Mean coupling iterations per converged window.
    pub mean_iterations: Option<f64>,
    /// Windows that remeshed the fluid (coupling.csv `remeshed`).
    pub remeshes: Option<usize>,
    /// Smallest relative det J of the deformed solid mesh over the converged windows, [-]
    /// (coupling.csv `min_det_j_solid`; absent when no window recorded it).
    pub min_det_j_solid: Option<f64>,
    /// Smallest relative det J of the fluid mesh over the converged windows, [-].
    pub min_det_j_fluid: Option<f64>,
    /// Wall time of this process, s (mesh build included; for a resumed run, only the part
    /// after the resume: `ekfsi run` prints the time before the resume point separately).
    pub wall_seconds: f64,
    /// Why it stopped, one line; empty when finished.
    pub reason: String,
}

impl RunSummaryFile {
    /// Reads `dir/run_summary.toml`: `None` when there is none.
    pub fn read(dir: &Path) -> Option<Result<RunSummaryFile, String>> {
        let path = dir.join(RUN_SUMMARY_FILE);
        let text = std::fs::read_to_string(&path).ok()?;
        Some(toml::from_str(&text).map_err(|e| {
            format!(
                "unreadable {}: {}",
                path.display(),
                one_line(&e.to_string())
            )
        }))
    }

    fn to_toml(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        format!("# Written by `ekfsi run` when it exited (cases/src/commands/members.rs documents the fields).\n{body}")
    }
}

/// The first line of `s`, trimmed (messages in summaries and CSV cells are one line).
pub fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .unwrap_or("")
        .to_string()
}

/// Runs `scene` as `ekfsi run` does and leaves `run_summary.toml` in `opts.out` (see the module
/// docs). A resumed run first removes the summary of the attempt it continues, so the folder
/// never shows a stale outcome while it runs.
pub fn run_recorded(scene: &Scene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    run_recorded_with(scene, opts, crate::system::Remotes::default())
}

/// [`run_recorded`] with participants in other processes (`ekfsi run --fluid-at|--solid-at`).
pub fn run_recorded_with(
    scene: &Scene,
    opts: &RunOptions,
    remotes: crate::system::Remotes,
) -> Result<RunSummary, RunError> {
    if opts.mode == crate::outputs::files::FolderMode::Resume {
        // A checkpoint that cannot be resumed is bad input: refused before anything (the
        // folder's summary included) is touched.
        crate::outputs::files::check_folder(&opts.out, opts.mode).map_err(RunError::Input)?;
        crate::run::runner::check_resume(scene, &opts.out)?;
        let _ = std::fs::remove_file(opts.out.join(RUN_SUMMARY_FILE));
    }
    let clock = Instant::now();
    let result = crate::run::stepper::run_scene_with(scene, opts, remotes);
    if let Err(e) = write_run_summary(scene, &opts.out, &result, clock.elapsed().as_secs_f64()) {
        tracing::warn!("{e}");
        eprintln!("warning: {e}");
    }
    result
}

/// Writes `dir/run_summary.toml` for a run's outcome; bad input (`RunError::Input`) writes
/// nothing. `elapsed` (s) is the wall time of a run that stopped.
pub fn write_run_summary(
    scene: &Scene,
    dir: &Path,
    result: &Result<RunSummary, RunError>,
    elapsed: f64,
) -> Result<(), String> {
    // coupling.csv is read once (a run that stopped has no RunSummary to give these).
    let coupling = read_csv(&dir.join("coupling.csv")).ok();
    let mean = |t: &crate::outputs::files::CsvTable| {
        t.column("iterations")
            .filter(|c| !c.is_empty())
            .map(|c| c.iter().sum::<f64>() / c.len() as f64)
    };
    let last_series_t = || {
        read_csv(&dir.join("series.csv"))
            .ok()
            .and_then(|t| t.column("t"))
            .and_then(|t| t.last().copied())
            .unwrap_or(0.0)
    };
    let mesh = coupling.as_ref().map(MeshRecord::of).unwrap_or_default();
    let (remeshes, min_det_j_solid, min_det_j_fluid) =
        (mesh.remeshes, mesh.min_det_j_solid, mesh.min_det_j_fluid);
    let summary = match result {
        Ok(s) => RunSummaryFile {
            status: RunStatus::Finished,
            exit_code: 0,
            t_end_s: s.t_end,
            end_requested_s: scene.time.end,
            windows: Some(s.windows),
            retried_windows: Some(s.retried_windows),
            mean_iterations: Some(s.mean_iterations),
            remeshes,
            min_det_j_solid,
            min_det_j_fluid,
            wall_seconds: s.wall_seconds,
            reason: String::new(),
        },
        Err(RunError::Input(_)) => return Ok(()),
        Err(RunError::Failed(m)) => {
            let c = &coupling;
            RunSummaryFile {
                status: RunStatus::Failed,
                exit_code: EXIT_FAILED,
                t_end_s: c
                    .as_ref()
                    .and_then(|t| t.column("t"))
                    .and_then(|t| t.last().copied())
                    .unwrap_or(0.0),
                end_requested_s: scene.time.end,
                windows: Some(c.as_ref().map(|t| t.rows.len()).unwrap_or(0)),
                retried_windows: None,
                mean_iterations: c.as_ref().and_then(mean),
                remeshes,
                min_det_j_solid,
                min_det_j_fluid,
                wall_seconds: elapsed,
                reason: one_line(m),
            }
        }
        Err(RunError::Signalled(m)) => RunSummaryFile {
            status: RunStatus::Interrupted,
            exit_code: EXIT_SIGNAL,
            t_end_s: last_series_t(),
            end_requested_s: scene.time.end,
            windows: coupling.as_ref().map(|t| t.rows.len()),
            retried_windows: None,
            mean_iterations: coupling.as_ref().and_then(mean),
            remeshes,
            min_det_j_solid,
            min_det_j_fluid,
            wall_seconds: elapsed,
            reason: one_line(m),
        },
        Err(RunError::Interrupted) => RunSummaryFile {
            status: RunStatus::Interrupted,
            exit_code: EXIT_FAILED,
            t_end_s: last_series_t(),
            end_requested_s: scene.time.end,
            windows: None,
            retried_windows: None,
            mean_iterations: None,
            remeshes: None,
            min_det_j_solid: None,
            min_det_j_fluid: None,
            wall_seconds: elapsed,
            reason:
                "stopped after a checkpoint (EKFSI_STOP_AFTER_CHECKPOINTS); continue with --resume"
                    .into(),
        },
    };
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create '{}': {e}", dir.display()))?;
    crate::outputs::files::atomic_write(&dir.join(RUN_SUMMARY_FILE), summary.to_toml().as_bytes())
}

/// A member's status in a summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemberState {
    /// Finished: its values are data.
    Ok,
    /// Stopped before its end (or never got going): exit code, time reached, reason.
    Failed,
    /// Not started (no folder, no log, not queued).
    Missing,
    /// Queued or running (or started without a queue to ask).
    Running,
}

impl MemberState {
    pub fn as_str(self) -> &'static str {
        match self {
            MemberState::Ok => "ok",
            MemberState::Failed => "failed",
            MemberState::Missing => "missing",
            MemberState::Running => "running",
        }
    }
}

/// What a summary says about one member.
#[derive(Clone, Debug, PartialEq)]
pub struct MemberStatus {
    pub state: MemberState,
    /// Simulated time the member reached, s (from its run summary), when known.
    pub t_reached: Option<f64>,
    /// One line; empty when ok.
    pub reason: String,
    /// Its folder holds a checkpoint (a rerun resumes from it).
    pub resumable: bool,
}

impl MemberStatus {
    pub fn is_ok(&self) -> bool {
        self.state == MemberState::Ok
    }
    fn new(state: MemberState, t_reached: Option<f64>, reason: String, dir: &Path) -> Self {
        MemberStatus {
            state,
            t_reached,
            reason,
            resumable: dir.join(CHECKPOINT_FILE).exists(),
        }
    }
    /// `status,t_reached,reason` cells of a summary row (the reason quoted).
    pub fn csv_cells(&self) -> (String, String, String) {
        (
            self.state.as_str().to_string(),
            self.t_reached.map(|t| format!("{t:?}")).unwrap_or_default(),
            quote(&self.reason),
        )
    }
}

/// A CSV cell in double quotes (inner double quotes become single ones); empty stays empty.
pub fn quote(s: &str) -> String {
    if s.is_empty() {
        String::new()
    } else {
        format!("\"{}\"", s.replace('"', "'"))
    }
}

/// What the scheduler reports for one array task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskState {
    /// Job id of the array task, e.g. "1234_3".
    pub job: String,
    /// SLURM state name, e.g. PENDING, RUNNING, COMPLETED, TIMEOUT.
    pub state: String,
}

impl TaskState {
    /// States of a task that has not ended (squeue lists these).
    pub fn is_live(&self) -> bool {
        matches!(
            self.state.as_str(),
            "PENDING"
                | "RUNNING"
                | "CONFIGURING"
                | "REQUEUED"
                | "REQUEUE_FED"
                | "REQUEUE_HOLD"
                | "RESIZING"
                | "SUSPENDED"
                | "SIGNALING"
                | "STAGE_OUT"
                | "STOPPED"
        )
    }
}

/// Where a member's outcome can be read, besides its folder.
#[derive(Clone, Debug, Default)]
pub struct Evidence<'a> {
    /// The array task's log written by the job script (`logs/<member>.log`).
    pub log: Option<&'a Path>,
    /// SLURM's own output file of the task's latest attempt (`logs/slurm-<job>_<task>.out`).
    pub slurm_log: Option<&'a Path>,
    /// The task as squeue lists it (live states only).
    pub live: Option<&'a TaskState>,
    /// The task's final state from sacct, when accounting is available.
    pub ended: Option<&'a TaskState>,
    /// Whether a queue was asked at all (so "not listed" means "not running").
    pub queue_asked: bool,
}

/// What the job script's log says about the latest attempt: started, exit code, last error line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogAttempt {
    pub started: bool,
    pub exit_code: Option<i32>,
    pub last_error: Option<String>,
}

/// Reads the latest attempt of a member log (lines after the last `ekfsi task` header).
pub fn read_log(text: &str) -> LogAttempt {
    let mut a = LogAttempt::default();
    for l in text.lines() {
        let l = l.trim();
        if l.starts_with("ekfsi task ") {
            a = LogAttempt {
                started: true,
                ..Default::default()
            };
        } else if let Some(code) = l.strip_prefix("ekfsi exit ") {
            a.exit_code = code.trim().parse().ok();
        } else if l.starts_with("error:") || l.contains("error:") && l.starts_with("slurmstepd") {
            a.last_error = Some(l.to_string());
        }
    }
    a
}

/// Last line of SLURM's own task output that reports an error (time limit, memory, cancel).
fn slurm_log_error(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .rev()
        .map(str::trim)
        .find(|l| l.to_ascii_lowercase().contains("error") || l.contains("CANCELLED"))
        .map(str::to_string)
}

/// The status of the member whose run folder is `dir` (the one place every summary reads it).
///
/// In order: a live queue entry → running; a run summary → ok (finished) or failed (with the
/// time reached and its reason; an interrupted run counts as failed and says it resumes); a
/// finished log attempt without a summary (bad input, a crash) → failed with the exit code and
/// the last error line; an ended queue state → failed with it; started but neither finished
/// nor queued → failed (killed), or running when no queue could be asked; otherwise missing.
pub fn member_status(dir: &Path, ev: &Evidence) -> MemberStatus {
    if let Some(q) = ev.live.filter(|q| q.is_live()) {
        return MemberStatus::new(
            MemberState::Running,
            None,
            format!("slurm: {} (job {})", q.state, q.job),
            dir,
        );
    }
    let log = ev
        .log
        .and_then(|p| std::fs::read_to_string(p).ok())
        .map(|t| read_log(&t))
        .unwrap_or_default();
    let slurm_error = || ev.slurm_log.and_then(slurm_log_error);
    match RunSummaryFile::read(dir) {
        Some(Ok(s)) => {
            return match s.status {
                RunStatus::Finished => {
                    MemberStatus::new(MemberState::Ok, Some(s.t_end_s), String::new(), dir)
                }
                RunStatus::Failed => MemberStatus::new(
                    MemberState::Failed,
                    Some(s.t_end_s),
                    format!(
                        "exit {} at t = {:.4e} s: {}",
                        s.exit_code, s.t_end_s, s.reason
                    ),
                    dir,
                ),
                RunStatus::Interrupted => MemberStatus::new(
                    MemberState::Failed,
                    Some(s.t_end_s),
                    format!(
                        "interrupted after t = {:.4e} s ({}); a rerun resumes from its checkpoint",
                        s.t_end_s, s.reason
                    ),
                    dir,
                ),
            }
        }
        Some(Err(e)) => return MemberStatus::new(MemberState::Failed, None, e, dir),
        None => {}
    }
    if let Some(code) = log.exit_code {
        let why = log
            .last_error
            .clone()
            .or_else(slurm_error)
            .unwrap_or_else(|| "no error line in its log".into());
        return MemberStatus::new(
            MemberState::Failed,
            None,
            format!("exit {code} without a run summary: {why}"),
            dir,
        );
    }
    if let Some(q) = ev.ended {
        let why = slurm_error().map(|l| format!(": {l}")).unwrap_or_default();
        return MemberStatus::new(
            MemberState::Failed,
            None,
            format!("slurm: {} (job {}){why}", q.state, q.job),
            dir,
        );
    }
    let started = log.started || dir.join(RESOLVED_SCENE_FILE).exists();
    if started {
        if ev.queue_asked {
            let why = slurm_error()
                .or(log.last_error)
                .map(|l| format!(": {l}"))
                .unwrap_or_default();
            return MemberStatus::new(
                MemberState::Failed,
                None,
                format!("stopped without a run summary and is not queued (killed: time limit, memory or preemption?){why}"),
                dir,
            );
        }
        return MemberStatus::new(
            MemberState::Running,
            None,
            "started, no run summary yet (running, or killed)".into(),
            dir,
        );
    }
    MemberStatus::new(MemberState::Missing, None, "not started".into(), dir)
}

/// The columns a batch's summary (a sweep's `summary.csv`, a figure's `figure.csv`) takes from
/// each member's last `series.csv` row: its time, named `t_end`, and the particle's metrics
/// (the first 8 columns of `run::capsule::SERIES_HEADER`).
pub const LAST_ROW_COLUMNS: [&str; 8] = [
    "t_end",
    "xc",
    "yc",
    "up",
    "vp",
    "theta_deg",
    "bend",
    "stretch_D",
];

/// The cells of [`LAST_ROW_COLUMNS`] from a member's last series row (shortest round-trip
/// form), empty cells when there is none.
pub fn last_row_cells(row: Option<&[f64]>) -> String {
    match row {
        Some(r) => r[..LAST_ROW_COLUMNS.len()]
            .iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(","),
        None => ",".repeat(LAST_ROW_COLUMNS.len() - 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_row_columns_are_the_series_columns() {
        let h = crate::run::capsule::SERIES_HEADER;
        assert_eq!(LAST_ROW_COLUMNS[0], "t_end");
        assert_eq!(h[0], "t");
        assert_eq!(LAST_ROW_COLUMNS[1..], h[1..LAST_ROW_COLUMNS.len()]);
        assert_eq!(last_row_cells(None), ",,,,,,,");
        let row: Vec<f64> = (0..10).map(f64::from).collect();
        assert_eq!(
            last_row_cells(Some(&row)),
            "0.0,1.0,2.0,3.0,4.0,5.0,6.0,7.0"
        );
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("ekfsi-members-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn summary(status: RunStatus, t: f64, reason: &str) -> RunSummaryFile {
        RunSummaryFile {
            status,
            exit_code: if status == RunStatus::Finished { 0 } else { 1 },
            t_end_s: t,
            end_requested_s: 1e-3,
            windows: Some(3),
            retried_windows: None,
            mean_iterations: Some(2.5),
            remeshes: Some(1),
            min_det_j_solid: Some(0.93),
            min_det_j_fluid: None,
            wall_seconds: 1.25,
            reason: reason.into(),
        }
    }

    /// The summary file round-trips through TOML, absent fields included.
    #[test]
    fn run_summary_round_trips() {
        let d = scratch("rt");
        let s = summary(RunStatus::Failed, 4e-4, "window at t = 4e-4 s failed");
        std::fs::write(d.join(RUN_SUMMARY_FILE), s.to_toml()).unwrap();
        let text = std::fs::read_to_string(d.join(RUN_SUMMARY_FILE)).unwrap();
        assert!(text.contains("status = \"failed\""), "{text}");
        assert!(!text.contains("retried_windows"), "{text}");
        assert_eq!(RunSummaryFile::read(&d).unwrap().unwrap(), s);
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Each source of evidence gives the state and reason the docs of `member_status` promise.
    #[test]
    fn status_from_folder_log_and_queue() {
        let d = scratch("st");
        let m = d.join("m");
        let none = Evidence::default();
        // Nothing: missing.
        assert_eq!(member_status(&m, &none).state, MemberState::Missing);
        // Queued: running, whatever the folder says.
        let q = TaskState {
            job: "12_3".into(),
            state: "PENDING".into(),
        };
        let st = member_status(
            &m,
            &Evidence {
                live: Some(&q),
                queue_asked: true,
                ..Default::default()
            },
        );
        assert_eq!(st.state, MemberState::Running);
        assert_eq!(st.reason, "slurm: PENDING (job 12_3)");
        // Finished / failed / interrupted run summaries.
        std::fs::create_dir_all(&m).unwrap();
        let write =
            |s: RunSummaryFile| std::fs::write(m.join(RUN_SUMMARY_FILE), s.to_toml()).unwrap();
        write(summary(RunStatus::Finished, 1e-3, ""));
        let st = member_status(&m, &none);
        assert!(st.is_ok() && st.t_reached == Some(1e-3) && st.reason.is_empty());
        write(summary(RunStatus::Failed, 4e-4, "solid Newton failed"));
        let st = member_status(&m, &none);
        assert_eq!(st.state, MemberState::Failed);
        assert_eq!(st.t_reached, Some(4e-4));
        assert_eq!(st.reason, "exit 1 at t = 4.0000e-4 s: solid Newton failed");
        write(summary(
            RunStatus::Interrupted,
            2e-4,
            "stopped after a checkpoint",
        ));
        std::fs::write(m.join(CHECKPOINT_FILE), b"x").unwrap();
        let st = member_status(&m, &none);
        assert_eq!(st.state, MemberState::Failed);
        assert!(st.resumable && st.reason.contains("resumes"), "{st:?}");
        std::fs::remove_dir_all(&m).unwrap();
        // A log whose attempt ended without a summary (bad input): failed with its error line.
        let log = d.join("m.log");
        std::fs::write(
            &log,
            "ekfsi task 0 member m\nerror: old\nekfsi exit 1\nekfsi task 0 member m\nerror: scenes/m.toml: `time.step` = 0 must be > 0 (s)\nekfsi exit 2\n",
        )
        .unwrap();
        let ev = Evidence {
            log: Some(&log),
            ..Default::default()
        };
        let st = member_status(&m, &ev);
        assert_eq!(st.state, MemberState::Failed);
        assert_eq!(
            st.reason,
            "exit 2 without a run summary: error: scenes/m.toml: `time.step` = 0 must be > 0 (s)"
        );
        // Started, no exit line: running without a queue, killed when the queue does not list it.
        std::fs::write(&log, "ekfsi task 0 member m\n").unwrap();
        let slurm_out = d.join("slurm-12_0.out");
        std::fs::write(
            &slurm_out,
            "slurmstepd: error: *** JOB 13 ON vm CANCELLED AT 2025-01-01T00:00:00 DUE TO TIME LIMIT ***\n",
        )
        .unwrap();
        let mut ev = Evidence {
            log: Some(&log),
            slurm_log: Some(&slurm_out),
            ..Default::default()
        };
        assert_eq!(member_status(&m, &ev).state, MemberState::Running);
        ev.queue_asked = true;
        let st = member_status(&m, &ev);
        assert_eq!(st.state, MemberState::Failed);
        assert!(st.reason.contains("DUE TO TIME LIMIT"), "{}", st.reason);
        // An ended sacct state names itself.
        let ended = TaskState {
            job: "12_0".into(),
            state: "OUT_OF_MEMORY".into(),
        };
        ev.ended = Some(&ended);
        let st = member_status(&m, &ev);
        assert!(
            st.reason.starts_with("slurm: OUT_OF_MEMORY (job 12_0)"),
            "{}",
            st.reason
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
