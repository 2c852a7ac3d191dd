//! Batches: the members of a sweep, a figure or a study, run by an engine into one folder and
//! collected into that command's tables.
//!
//! ```text
//! DIR/batch.toml          what the batch is (kind, members in order, sweep key / figure / study
//!                         levels, engine, SLURM submissions): `ekfsi collect DIR` reads it
//! DIR/members.txt         member folder names, one a line (array task k = line k + 1)
//! DIR/scenes/<m>.toml     each member's scene, as run
//! DIR/<m>/                each member's run folder (with run_summary.toml when it exited)
//! DIR/slurm_array.sh      slurm engine: the job-array script; DIR/logs/: the task logs
//! DIR/summary.csv, ...    the command's tables, written when the members are collected
//! ```
//!
//! The local engine runs the members in this process (`jobs` at a time) and collects at once;
//! the slurm engine submits one job array and `ekfsi collect DIR` collects later. Both run the
//! same scene files into the same folders and collect them with the same code, so the tables
//! are the same files. Member status comes from [`crate::commands::members::member_status`].

use crate::commands::members::{member_status, Evidence, MemberState, MemberStatus};
use crate::commands::slurm::{self, SlurmOptions, LOG_DIR, SCRIPT_FILE};
use crate::error::CommandError;
use crate::outputs::files::{atomic_write, FolderMode, CHECKPOINT_FILE, RUN_SUMMARY_FILE};
use crate::run::runner::{RunError, RunOptions};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The batch description file.
pub const MANIFEST_FILE: &str = "batch.toml";
/// Member folder names, one a line.
pub const MEMBERS_FILE: &str = "members.txt";
/// Folder of the member scenes.
pub const SCENES_DIR: &str = "scenes";

/// Where members run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// This machine, `jobs` members at a time.
    Local,
    /// One SLURM job array, one task per member.
    Slurm,
}

/// Which command a batch belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Sweep,
    Figure,
    Study,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Sweep => "sweep",
            Kind::Figure => "figure",
            Kind::Study => "study",
        }
    }
}

/// `ekfsi sweep --vary key=values`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepInfo {
    pub key: String,
    pub values: Vec<String>,
}

/// `ekfsi figure N`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FigureInfo {
    pub number: u32,
}

/// `ekfsi study --refine R`: per level, the factor and the refined parameter's value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyInfo {
    pub refine: String,
    pub factors: Vec<f64>,
    pub values: Vec<f64>,
}

/// One `sbatch` of the job array (all tasks, or the ones `--retry-failed` resubmitted).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    pub job: String,
    pub tasks: Vec<usize>,
}

/// Contents of `batch.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub kind: Kind,
    pub engine: Engine,
    /// Title of the base scene (study) or of the figure.
    pub title: String,
    /// Member folder names in order (also in members.txt).
    pub members: Vec<String>,
    pub sweep: Option<SweepInfo>,
    pub figure: Option<FigureInfo>,
    pub study: Option<StudyInfo>,
    #[serde(default)]
    pub submissions: Vec<Submission>,
}

impl Manifest {
    /// Reads `dir/batch.toml`; the error is one line naming the folder.
    pub fn read(dir: &Path) -> Result<Manifest, String> {
        if !dir.is_dir() {
            return Err(format!("'{}' is not a folder", dir.display()));
        }
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path).map_err(|_| {
            format!(
                "'{}' is not an ekfsi sweep, figure or study folder (no {MANIFEST_FILE}); give the --out folder of `ekfsi sweep`, `figure` or `study`",
                dir.display()
            )
        })?;
        let m: Manifest = toml::from_str(&text).map_err(|e| {
            format!(
                "{}: {}",
                path.display(),
                crate::commands::members::one_line(&e.to_string())
            )
        })?;
        let ok = match m.kind {
            Kind::Sweep => m
                .sweep
                .as_ref()
                .is_some_and(|s| s.values.len() == m.members.len()),
            Kind::Figure => m.figure.is_some(),
            Kind::Study => m.study.as_ref().is_some_and(|s| {
                s.factors.len() == m.members.len() && s.values.len() == m.members.len()
            }),
        };
        if !ok {
            return Err(format!(
                "{}: the [{}] table does not match the {} members",
                path.display(),
                m.kind.name(),
                m.members.len()
            ));
        }
        Ok(m)
    }

    fn write(&self, dir: &Path) -> Result<(), String> {
        let body = toml::to_string(self).map_err(|e| format!("{MANIFEST_FILE}: {e}"))?;
        atomic_write(
            &dir.join(MANIFEST_FILE),
            format!(
                "# An ekfsi {} folder (cases/src/commands/batch.rs); `ekfsi collect` reads this file.\n{body}",
                self.kind.name()
            )
            .as_bytes(),
        )
    }
}

/// How to run a batch.
#[derive(Clone, Debug)]
pub struct EngineOptions {
    pub engine: Engine,
    /// slurm: write everything, submit nothing.
    pub dry_run: bool,
    pub slurm: SlurmOptions,
    /// local: members at once.
    pub jobs: usize,
    /// No progress bars.
    pub quiet: bool,
}

impl EngineOptions {
    /// Local, `jobs` at a time.
    pub fn local(jobs: usize, quiet: bool) -> Self {
        EngineOptions {
            engine: Engine::Local,
            dry_run: false,
            slurm: SlurmOptions::default(),
            jobs,
            quiet,
        }
    }

    /// Checks the options fit the engine: SLURM options need `--engine slurm`, and a
    /// submission needs `sbatch` on PATH. Nothing is written before this passes.
    pub fn check(&self) -> Result<(), String> {
        if self.engine == Engine::Local {
            let s = &self.slurm;
            let given = [
                ("--dry-run", self.dry_run),
                ("--partition", s.partition.is_some()),
                ("--time-limit", s.time_limit.is_some()),
                ("--mem", s.mem.is_some()),
                ("--cpus-per-task", s.cpus_per_task.is_some()),
                ("--requeue", s.requeue),
                ("--sbatch-line", !s.extra.is_empty()),
            ];
            if let Some((name, _)) = given.iter().find(|g| g.1) {
                return Err(format!(
                    "{name} is an option of the SLURM engine; add --engine slurm or leave it out"
                ));
            }
            return Ok(());
        }
        self.slurm.check()?;
        if !self.dry_run && slurm::on_path("sbatch").is_none() {
            return Err("--engine slurm: `sbatch` is not on PATH (load SLURM, e.g. `module load slurm`, or pass --dry-run to write the job script without submitting it)".into());
        }
        Ok(())
    }
}

/// The default number of members run at once on this machine: cores, at most 2.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(2)
}

/// Whether `dir` was written by an ekfsi sweep, figure or study (so `--force` may clear it).
/// Folders from before `batch.toml` count by the files they held.
fn is_batch_folder(dir: &Path, kind: Kind) -> bool {
    if dir.join(MANIFEST_FILE).exists() {
        return true;
    }
    match kind {
        Kind::Sweep => dir.join("summary.csv").exists(),
        Kind::Figure => dir.join("figure.csv").exists() || dir.join(MEMBERS_FILE).exists(),
        Kind::Study => {
            dir.join("level0").is_dir()
                || std::fs::read_dir(dir)
                    .map(|rd| {
                        rd.filter_map(|e| e.ok()).any(|e| {
                            let n = e.file_name().to_string_lossy().to_string();
                            n.starts_with("study_") && n.ends_with(".csv")
                        })
                    })
                    .unwrap_or(false)
        }
    }
}

/// Checks the batch folder may be (re)written; touches nothing.
fn check_out(out: &Path, kind: Kind, force: bool) -> Result<(), String> {
    let non_empty = out.exists()
        && std::fs::read_dir(out)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true);
    if !non_empty {
        return Ok(());
    }
    let k = kind.name();
    if !out.is_dir() {
        return Err(format!(
            "{k} folder '{}' is a file; choose another --out",
            out.display()
        ));
    }
    if !force {
        return Err(format!(
            "{k} folder '{}' already exists; pass --force to overwrite it or choose another --out",
            out.display()
        ));
    }
    if !is_batch_folder(out, kind) {
        return Err(format!(
            "{k} folder '{}' exists and is not an ekfsi {k} folder (no {MANIFEST_FILE}); choose another --out",
            out.display()
        ));
    }
    Ok(())
}

/// A member scene as written into `scenes/`: a relative `mesh.file` is made absolute, so the
/// file loads from any folder.
fn portable(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    if let Some(f) = &s.mesh.file {
        if let Ok(abs) = std::path::absolute(f) {
            s.mesh.file = Some(abs);
        }
    }
    s
}

/// What writes a command's tables from its members as they are (`sweep::finish_batch`,
/// `figures::finish_batch`, `study::finish_batch`): the batch runs members, the command that
/// started it knows its tables.
pub type WriteTables =
    fn(dir: &Path, m: &Manifest, scenes: &[Scene], st: &[MemberStatus]) -> Result<(), String>;

/// Writes and runs (local) or submits (slurm) a batch, then (local) writes its tables with
/// `tables`. `members` are (folder name, scene) in order; `manifest.members` is filled in here.
/// `force`: an existing batch folder may be cleared.
pub fn start(
    mut manifest: Manifest,
    members: &[(String, Scene)],
    out: &Path,
    force: bool,
    eng: &EngineOptions,
    tables: WriteTables,
) -> Result<(), CommandError> {
    let input = |m: String| Err(CommandError::input(m));
    let kind = manifest.kind;
    if let Err(e) = eng.check() {
        return input(e);
    }
    if let Err(e) = check_out(out, kind, force) {
        return input(e);
    }
    let abs = match std::path::absolute(out) {
        Ok(a) => a,
        Err(e) => return input(format!("--out '{}': {e}", out.display())),
    };
    if eng.engine == Engine::Slurm {
        if let Err(e) = slurm::check_folder_path(&abs) {
            return input(e);
        }
    }
    let exe = if eng.engine == Engine::Slurm {
        match std::env::current_exe().and_then(std::fs::canonicalize) {
            Ok(p) => Some(p),
            Err(e) => {
                return input(format!(
                    "cannot find the ekfsi program for the job script: {e}"
                ))
            }
        }
    } else {
        None
    };
    manifest.engine = eng.engine;
    manifest.members = members.iter().map(|m| m.0.clone()).collect();
    manifest.submissions.clear();

    // Write the folder; on any error remove what was written.
    let written = (|| -> Result<Vec<Scene>, String> {
        if out.exists() {
            std::fs::remove_dir_all(out)
                .map_err(|e| format!("--force: cannot clear '{}': {e}", out.display()))?;
        }
        std::fs::create_dir_all(abs.join(SCENES_DIR))
            .map_err(|e| format!("cannot create '{}': {e}", out.display()))?;
        atomic_write(
            &abs.join(MEMBERS_FILE),
            (manifest.members.join("\n") + "\n").as_bytes(),
        )?;
        let mut loaded = Vec::new();
        for (name, sc) in members {
            let path = abs.join(SCENES_DIR).join(format!("{name}.toml"));
            atomic_write(&path, portable(sc).to_toml().as_bytes())?;
            // Run what the file says, as a SLURM task will.
            loaded.push(crate::system::prepare::load(&path).map_err(|e| e.join("; "))?);
        }
        manifest.write(&abs)?;
        if let Some(exe) = &exe {
            std::fs::create_dir_all(abs.join(LOG_DIR))
                .map_err(|e| format!("cannot create '{}': {e}", abs.join(LOG_DIR).display()))?;
            let job_name = format!("ekfsi-{}", kind.name());
            let text = slurm::script(&abs, members.len(), &job_name, exe, &eng.slurm);
            let path = abs.join(SCRIPT_FILE);
            atomic_write(&path, text.as_bytes())?;
            set_executable(&path)?;
        }
        Ok(loaded)
    })();
    let scenes = match written {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(out);
            return Err(CommandError::Failed(e));
        }
    };
    let names = manifest.members.clone();
    match eng.engine {
        Engine::Local => {
            eprintln!(
                "{} of {} members, {} at a time: {}",
                kind.name(),
                names.len(),
                eng.jobs.max(1),
                names.join(", ")
            );
            let all: Vec<usize> = (0..names.len()).collect();
            run_local(&abs, &names, &scenes, &all, eng.jobs, eng.quiet);
            let statuses = statuses(&abs, &manifest);
            finish(&abs, &manifest, &scenes, &statuses, tables)
        }
        Engine::Slurm => {
            let script = abs.join(SCRIPT_FILE);
            if eng.dry_run {
                println!(
                    "wrote {} members and the job script {} (--dry-run: nothing submitted); submit it with `sbatch {}`, then `ekfsi collect {}`",
                    names.len(),
                    script.display(),
                    script.display(),
                    abs.display()
                );
                return Ok(());
            }
            match slurm::submit(&script, None) {
                Ok(job) => {
                    manifest.submissions.push(Submission {
                        job: job.clone(),
                        tasks: (0..names.len()).collect(),
                    });
                    if let Err(e) = manifest.write(&abs) {
                        eprintln!("warning: job {job} was submitted but {e}");
                    }
                    println!(
                        "submitted job {job}: {} array tasks ({} {}) from {}",
                        names.len(),
                        kind.name(),
                        abs.display(),
                        script.display()
                    );
                    println!(
                        "watch it with `squeue -j {job}`; when it is done, `ekfsi collect {}` writes the tables (`--retry-failed` resubmits failed members)",
                        abs.display()
                    );
                    Ok(())
                }
                Err(e) => {
                    let _ = std::fs::remove_dir_all(&abs);
                    input(format!(
                        "{e} (nothing submitted, '{}' removed; check --partition, --time-limit, --mem and --sbatch-line, e.g. with `sinfo`)",
                        out.display()
                    ))
                }
            }
        }
    }
}

#[cfg(unix)]
fn set_executable(p: &Path) -> Result<(), String> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755))
        .map_err(|e| format!("cannot make '{}' executable: {e}", p.display()))
}

#[cfg(not(unix))]
fn set_executable(_p: &Path) -> Result<(), String> {
    Ok(())
}

/// Runs members `which` of the batch in `dir` here, `jobs` at a time, each into its folder:
/// resumed from its checkpoint when it has one, otherwise from the start.
pub fn run_local(
    dir: &Path,
    names: &[String],
    scenes: &[Scene],
    which: &[usize],
    jobs: usize,
    quiet: bool,
) {
    let jobs = jobs.max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let at_once = jobs.min(which.len());
    crate::system::CONCURRENT_RUNS.fetch_add(at_once, std::sync::atomic::Ordering::SeqCst);
    std::thread::scope(|s| {
        for _ in 0..at_once {
            s.spawn(|| loop {
                let w = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(&i) = which.get(w) else {
                    break;
                };
                let out = dir.join(&names[i]);
                let mode = if out.join(CHECKPOINT_FILE).exists() {
                    FolderMode::Resume
                } else if out.exists() {
                    FolderMode::Force
                } else {
                    FolderMode::New
                };
                let opts = RunOptions {
                    out,
                    mode,
                    quiet: quiet || jobs > 1,
                    stop_after_checkpoints: None,
                };
                match crate::commands::members::run_recorded(&scenes[i], &opts) {
                    Ok(_) => eprintln!("member {}: done", names[i]),
                    Err(RunError::Input(m)) | Err(RunError::Failed(m)) => {
                        eprintln!("member {}: failed: {m}", names[i])
                    }
                    Err(RunError::Interrupted) | Err(RunError::Signalled(_)) => {
                        eprintln!("member {}: interrupted", names[i])
                    }
                }
            });
        }
    });
    crate::system::CONCURRENT_RUNS.fetch_sub(at_once, std::sync::atomic::Ordering::SeqCst);
}

/// Every member's status (the folder, its logs, and for the SLURM engine the queue).
pub fn statuses(dir: &Path, m: &Manifest) -> Vec<MemberStatus> {
    let slurm_engine = m.engine == Engine::Slurm;
    let logs = dir.join(LOG_DIR);
    let (live, ended) = if slurm_engine {
        let script = dir.join(SCRIPT_FILE);
        let live = slurm::live_tasks(&script);
        let mut jobs: Vec<String> = m.submissions.iter().map(|s| s.job.clone()).collect();
        for j in slurm::jobs_in_logs(&logs) {
            if !jobs.contains(&j) {
                jobs.push(j);
            }
        }
        jobs.sort_by_key(|j| j.parse::<u64>().unwrap_or(0));
        // sacct only matters for a member that left no run summary.
        let unknown = m
            .members
            .iter()
            .any(|n| !dir.join(n).join(RUN_SUMMARY_FILE).exists());
        let ended = if unknown {
            slurm::ended_tasks(&jobs)
        } else {
            None
        };
        (live, ended)
    } else {
        (None, None)
    };
    m.members
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let log = logs.join(format!("{name}.log"));
            let slurm_log = slurm_engine
                .then(|| slurm::slurm_log_of(&logs, k))
                .flatten();
            let ev = Evidence {
                log: log.exists().then_some(log.as_path()),
                slurm_log: slurm_log.as_deref(),
                live: live.as_ref().and_then(|l| l.get(&k)),
                ended: ended.as_ref().and_then(|e| e.get(&k)),
                queue_asked: live.is_some(),
            };
            member_status(&dir.join(name), &ev)
        })
        .collect()
}

/// Writes the command's tables from the members as they are: `Ok` when every member is ok,
/// otherwise a failure that names the members that are not (the tables list which and why).
fn finish(
    dir: &Path,
    m: &Manifest,
    scenes: &[Scene],
    st: &[MemberStatus],
    tables: WriteTables,
) -> Result<(), CommandError> {
    let written = tables(dir, m, scenes, st);
    let bad: Vec<String> = m
        .members
        .iter()
        .zip(st)
        .filter(|(_, s)| !s.is_ok())
        .map(|(n, s)| format!("{n} ({})", s.state.as_str()))
        .collect();
    for (n, s) in m.members.iter().zip(st) {
        if !s.is_ok() {
            eprintln!("member {n}: {}: {}", s.state.as_str(), s.reason);
        }
    }
    let mut problems = Vec::new();
    if let Err(e) = written {
        problems.push(format!("{} {}: {e}", m.kind.name(), dir.display()));
    }
    if !bad.is_empty() {
        problems.push(format!(
            "{}: {} of {} members not ok: {}",
            m.kind.name(),
            bad.len(),
            m.members.len(),
            bad.join(", ")
        ));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CommandError::Failed(problems.join("\n")))
    }
}

/// `ekfsi collect DIR [--retry-failed]`: the tables from the members as they are (written by
/// `tables` of the batch's kind); with `retry`, failed and missing members run again (local
/// engine: here, then collected again; slurm: resubmitted as one array of just those tasks).
/// Bad input: not a batch folder; a failure: a member not ok (or a resubmission refused).
pub fn collect(
    dir: &Path,
    retry: bool,
    jobs: usize,
    quiet: bool,
    tables: fn(Kind) -> WriteTables,
) -> Result<(), CommandError> {
    let m = Manifest::read(dir).map_err(|e| CommandError::input(format!("collect: {e}")))?;
    let tables = tables(m.kind);
    let dir = std::path::absolute(dir)
        .map_err(|e| CommandError::input(format!("collect: '{}': {e}", dir.display())))?;
    let mut scenes = Vec::new();
    for name in &m.members {
        let s = crate::system::prepare::load(&dir.join(SCENES_DIR).join(format!("{name}.toml")))
            .map_err(|e| CommandError::input(format!("collect: member scene {}", e.join("; "))))?;
        scenes.push(s);
    }
    if retry && m.engine == Engine::Slurm && slurm::on_path("sbatch").is_none() {
        return Err(CommandError::input("collect --retry-failed: `sbatch` is not on PATH (load SLURM, e.g. `module load slurm`)"));
    }
    let mut st = statuses(&dir, &m);
    let redo: Vec<usize> = st
        .iter()
        .enumerate()
        .filter(|(_, s)| matches!(s.state, MemberState::Failed | MemberState::Missing))
        .map(|(k, _)| k)
        .collect();
    if !retry || redo.is_empty() {
        if retry {
            eprintln!("collect --retry-failed: no failed or missing member to run again");
        }
        return finish(&dir, &m, &scenes, &st, tables);
    }
    let names: Vec<&str> = redo.iter().map(|&k| m.members[k].as_str()).collect();
    match m.engine {
        Engine::Local => {
            eprintln!("running again here: {}", names.join(", "));
            run_local(&dir, &m.members, &scenes, &redo, jobs, quiet);
            st = statuses(&dir, &m);
            finish(&dir, &m, &scenes, &st, tables)
        }
        Engine::Slurm => {
            let script = dir.join(SCRIPT_FILE);
            match slurm::submit(&script, Some(&redo)) {
                Ok(job) => {
                    let mut m2 = m.clone();
                    m2.submissions.push(Submission {
                        job: job.clone(),
                        tasks: redo.clone(),
                    });
                    if let Err(e) = m2.write(&dir) {
                        eprintln!("warning: job {job} was submitted but {e}");
                    }
                    for &k in &redo {
                        st[k] = MemberStatus {
                            state: MemberState::Running,
                            t_reached: None,
                            reason: format!("resubmitted as job {job}_{k}"),
                            resumable: st[k].resumable,
                        };
                    }
                    println!(
                        "resubmitted {} of {} members as job {job} (array tasks {}): {}",
                        redo.len(),
                        m.members.len(),
                        redo.iter()
                            .map(|k| k.to_string())
                            .collect::<Vec<_>>()
                            .join(","),
                        names.join(", ")
                    );
                    println!(
                        "watch it with `squeue -j {job}`, then `ekfsi collect {}`",
                        dir.display()
                    );
                    finish(&dir, &m2, &scenes, &st, tables)
                }
                Err(e) => {
                    let _ = finish(&dir, &m, &scenes, &st, tables);
                    Err(CommandError::failed(format!(
                        "collect --retry-failed: {e} (nothing resubmitted)"
                    )))
                }
            }
        }
    }
}
