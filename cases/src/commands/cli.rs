//! The `ekfsi` command line (clap): parses the flags, calls the library commands (each returns
//! `Result<_, CommandError>`) and is the only place that turns their outcome into the process
//! exit code: 0 success, 1 a run that could not finish, 2 bad input (scene, flags, folder):
//! nothing written, 130 stopped by a signal.

use crate::error::CommandError;
pub use crate::error::{EXIT_FAILED, EXIT_INPUT};
use crate::outputs::files::FolderMode;
use crate::run::runner::RunOptions;
use crate::scene::report::EffectReport;
use crate::scene::{Scene, DEFAULT_SCENE_TOML};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(name = "ekfsi", version, about = "Partitioned fluid-structure-interaction co-simulation: a soft particle in electrokinetic flow with the Maxwell stress (DEP).", long_about = None)]
pub struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

/// Where the members of a sweep, figure or study run (`cases/src/commands/batch.rs`).
#[derive(clap::Args, Debug, Clone)]
pub struct EngineArgs {
    /// local: here, two members at a time; slurm: one job array (`sbatch`), collected later
    /// with `ekfsi collect DIR`.
    #[arg(long, value_enum, default_value_t = EngineName::Local)]
    pub engine: EngineName,
    /// slurm: write the member scenes and the job script, submit nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// slurm: the partition (#SBATCH --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// slurm: wall-time limit per member in SLURM's format, e.g. 30, 02:00:00, 1-00:00:00
    /// (#SBATCH --time).
    #[arg(long)]
    pub time_limit: Option<String>,
    /// slurm: memory per member, e.g. 2G (#SBATCH --mem).
    #[arg(long)]
    pub mem: Option<String>,
    /// slurm: CPUs per member (#SBATCH --cpus-per-task; default 1).
    #[arg(long)]
    pub cpus_per_task: Option<u32>,
    /// slurm: let SLURM requeue a preempted member (#SBATCH --requeue); it resumes from its
    /// checkpoint when its folder has one.
    #[arg(long)]
    pub requeue: bool,
    /// slurm: an extra #SBATCH line, e.g. --sbatch-line=--account=abc (repeatable).
    #[arg(long = "sbatch-line", allow_hyphen_values = true)]
    pub sbatch_line: Vec<String>,
}

/// `--engine` values.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineName {
    Local,
    Slurm,
}

impl EngineArgs {
    /// The batch engine options; `jobs`: members at once for the local engine.
    pub fn options(&self, jobs: usize, quiet: bool) -> crate::commands::batch::EngineOptions {
        crate::commands::batch::EngineOptions {
            engine: match self.engine {
                EngineName::Local => crate::commands::batch::Engine::Local,
                EngineName::Slurm => crate::commands::batch::Engine::Slurm,
            },
            dry_run: self.dry_run,
            slurm: crate::commands::slurm::SlurmOptions {
                partition: self.partition.clone(),
                time_limit: self.time_limit.clone(),
                mem: self.mem.clone(),
                cpus_per_task: self.cpus_per_task,
                requeue: self.requeue,
                extra: self.sbatch_line.clone(),
            },
            jobs,
            quiet,
        }
    }
}

/// `ekfsi serve` roles.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum ServeRole {
    Fluid,
    Solid,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a coupled simulation (no SCENE: the built-in default, seed fig. 7b).
    Run {
        /// Scene file (TOML); `ekfsi scene --template` prints a commented one.
        scene: Option<PathBuf>,
        /// Output folder (default: the scene's output.folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing run folder.
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Continue a run from its folder's checkpoint.
        #[arg(long)]
        resume: bool,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
        /// Use the fluid served by `ekfsi serve fluid` at this address (host:port) instead of
        /// a thread of this process.
        #[arg(long, value_name = "ADDR")]
        fluid_at: Option<String>,
        /// Use the solid served by `ekfsi serve solid` at this address (host:port).
        #[arg(long, value_name = "ADDR")]
        solid_at: Option<String>,
        /// Seconds to wait for one reply of a participant at an address before the run stops
        /// with a checkpoint (0: wait forever).
        #[arg(long, value_name = "S", default_value_t = crate::system::DEFAULT_PEER_TIMEOUT_S)]
        peer_timeout: f64,
    },
    /// Serve one participant of a scene to an `ekfsi run --fluid-at|--solid-at` elsewhere (another
    /// terminal or host): the same scene file on both sides; docs/protocol.md.
    Serve {
        /// Which participant: fluid (with the mesh mover and the electric solve) or solid.
        #[arg(value_enum)]
        role: ServeRole,
        /// Scene file (TOML; no SCENE: the built-in default).
        scene: Option<PathBuf>,
        /// Address to listen on, e.g. 127.0.0.1:40123, 0.0.0.0:40123 (all interfaces) or
        /// 127.0.0.1:0 (any free port; the port is printed).
        #[arg(long, value_name = "ADDR")]
        listen: String,
    },
    /// Validate a scene and print its effect report.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
    },
    /// Print the default scene (every key with its value), the commented template
    /// (`--template`: every key with its unit, the effects vocabulary), or the shipped scenes.
    Scene {
        /// Print the commented template instead: every key with its unit and the effects
        /// vocabulary (the seed's fig. 7b).
        #[arg(long)]
        template: bool,
        /// List the scenes shipped in cases/scenes/.
        #[arg(long)]
        list: bool,
        /// Print a shipped scene by name.
        #[arg(long)]
        show: Option<String>,
    },
    /// Run one member per value of a scene key, in parallel where cores allow.
    Sweep {
        /// Scene file (TOML).
        scene: PathBuf,
        /// key=v1,v2,... with a dotted key, e.g. solid.shear_modulus=12.5,25,50.
        #[arg(long, required = true)]
        vary: String,
        /// Sweep folder (one subfolder per member plus summary.csv).
        #[arg(long, default_value = "ekfsi-sweep")]
        out: PathBuf,
        /// Overwrite an existing sweep folder.
        #[arg(long)]
        force: bool,
        /// Members run at once by the local engine (default: cores, at most 2).
        #[arg(long)]
        jobs: Option<usize>,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Reproduce seed figure N (2-12) from the shipped scenes, writing its picture.
    Figure {
        /// Figure number, 2..=12.
        n: u32,
        /// Output folder (default: figureN).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite existing member folders.
        #[arg(long)]
        force: bool,
        /// Stop every member at this simulated time, s (a preview; the picture then shows
        /// that time instead of the seed's).
        #[arg(long)]
        end: Option<f64>,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Accuracy versus cost: a ladder of resolutions (mesh, dt or coupling tolerance) with the
    /// finest level (and a Richardson estimate) as reference; table, orders, work-precision PNG.
    Study {
        /// Scene file (TOML).
        scene: PathBuf,
        /// What to refine: mesh, dt or tol.
        #[arg(long, default_value = "mesh")]
        refine: String,
        /// Number of levels (ratio 2 for mesh/dt, 10 for tol; the finest is the scene's).
        #[arg(long, default_value_t = 3)]
        levels: usize,
        /// Simulated time of every level, s (default: the scene's end).
        #[arg(long)]
        end: Option<f64>,
        /// Study folder.
        #[arg(long, default_value = "ekfsi-study")]
        out: PathBuf,
        /// No progress bar (the levels run one after the other, each with its bar).
        #[arg(long, short)]
        quiet: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Write the tables of a sweep, figure or study folder (summary.csv, figure.csv and the
    /// picture, the study table) from its members as they are: ok, failed (time reached and
    /// why), missing or running. Exit 0 when every member is ok, 1 otherwise.
    Collect {
        /// The --out folder of `ekfsi sweep`, `figure` or `study`.
        dir: PathBuf,
        /// Run the failed and missing members again: resubmitted as one array of just those
        /// tasks (slurm engine), or run here (local engine). A member with a checkpoint resumes.
        #[arg(long)]
        retry_failed: bool,
        /// Members run at once by the local engine (default: cores, at most 2).
        #[arg(long)]
        jobs: Option<usize>,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Benchmark the default (or given) scene: wall time, time per window, iterations, memory.
    Bench {
        /// Scene file (default: built-in fig. 7b).
        scene: Option<PathBuf>,
        /// Simulated time to run, s (default: the scene's end).
        #[arg(long)]
        end: Option<f64>,
        /// Instead: what the pictures cost against the run, for every shipped scene (or the
        /// given one), one table row each.
        #[arg(long)]
        pictures: bool,
        /// With --pictures: windows stepped per scene to time a window.
        #[arg(long, default_value_t = 3)]
        windows: usize,
    },
    /// Turek–Hron FSI benchmark: fsi1 (steady, compared with the paper), fsi2 or fsi3
    /// (periodic: series.csv, mean ± amplitude and frequency of u_y(A)).
    Benchmark(crate::turek_hron::BenchmarkArgs),
}

fn init_tracing(verbose: u8, run_log: bool) {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::Layer;
    let default = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    use std::io::IsTerminal;
    // Colours only on a terminal: a log file (a SLURM task's) gets plain text.
    let stderr_layer = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_filter(filter);
    // `ekfsi run` and `ekfsi benchmark`: the run folder's ekfsi.log at info (-v debug, -vv
    // trace), see runlog.rs.
    let file_layer = run_log.then(|| {
        let level = match verbose {
            0 => tracing_subscriber::filter::LevelFilter::INFO,
            1 => tracing_subscriber::filter::LevelFilter::DEBUG,
            _ => tracing_subscriber::filter::LevelFilter::TRACE,
        };
        tracing_subscriber::fmt::layer()
            .with_ansi(false)
            .with_writer(crate::run::runlog::make_writer())
            .with_target(false)
            .with_filter(level)
    });
    let _ = tracing_subscriber::registry()
        .with(stderr_layer)
        .with(file_layer)
        .try_init();
}

/// Loads a scene file or the default; errors already formatted one per line.
pub fn load_scene(path: Option<&Path>) -> Result<Scene, Vec<String>> {
    match path {
        Some(p) => crate::system::prepare::load(p),
        None => {
            let s = Scene::default();
            let issues = crate::system::prepare::issues(&s);
            if issues.is_empty() {
                Ok(s)
            } else {
                Err(issues
                    .iter()
                    .map(|i| format!("default scene: {i}"))
                    .collect())
            }
        }
    }
}

/// Prints a command's failure on stderr and gives its exit code (the only place that maps
/// [`CommandError`] to a process exit, [`CommandError::exit_code`]).
fn report_error(e: &CommandError) -> i32 {
    match e {
        CommandError::Input(lines) => {
            for l in lines {
                eprintln!("error: {l}");
            }
        }
        CommandError::Failed(m) => {
            for l in m.lines() {
                eprintln!("error: {l}");
            }
        }
        CommandError::Signalled(m) => eprintln!("interrupted: {m}"),
        CommandError::Interrupted => eprintln!("{e}"),
    }
    e.exit_code()
}

/// Entry point; returns the exit code.
pub fn main() -> i32 {
    crate::mark_process_start();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_INPUT } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    init_tracing(
        cli.verbose,
        matches!(cli.command, Command::Run { .. } | Command::Benchmark(_)),
    );
    match command(cli.command) {
        Ok(()) => 0,
        Err(e) => report_error(&e),
    }
}

/// The batch tables of each kind, for `ekfsi collect`.
fn tables_of(kind: crate::commands::batch::Kind) -> crate::commands::batch::WriteTables {
    use crate::commands::batch::Kind;
    match kind {
        Kind::Sweep => crate::commands::sweep::finish_batch,
        Kind::Figure => crate::commands::figures::finish_batch,
        Kind::Study => crate::commands::study::finish_batch,
    }
}

/// Runs one command.
fn command(command: Command) -> Result<(), CommandError> {
    match command {
        Command::Scene {
            template,
            list,
            show,
        } => {
            if list {
                for s in crate::scene::library::SCENES {
                    let title = s.parse().map(|x| x.title).unwrap_or_default();
                    println!("{:<28} {}", s.name, title);
                }
            } else if let Some(name) = show {
                match crate::scene::library::by_name(&name) {
                    Some(s) => print!("{}", s.toml),
                    None => {
                        let names: Vec<&str> = crate::scene::library::SCENES
                            .iter()
                            .map(|s| s.name)
                            .collect();
                        let hint = crate::scene::nearest(&name, &names)
                            .map(|n| format!(" did you mean '{n}'?"))
                            .unwrap_or_default();
                        return Err(CommandError::input(format!(
                            "--show: no shipped scene '{name}';{hint} (`ekfsi scene --list`)"
                        )));
                    }
                }
            } else if template {
                // Every key with its unit and the effects vocabulary, commented.
                print!("{DEFAULT_SCENE_TOML}");
            } else {
                // The default scene as a run resolves it: every key with its value.
                print!("{}", Scene::default().to_toml());
            }
            Ok(())
        }
        Command::Check { scene } => {
            let s = crate::system::prepare::load(&scene).map_err(CommandError::Input)?;
            println!("{}: ok — {}", scene.display(), s.title);
            print!("{}", EffectReport::new(&s).to_text());
            for w in crate::scene::advice::coupling_warnings(&s) {
                println!("warning: {w}");
            }
            Ok(())
        }
        Command::Run {
            scene,
            out,
            force,
            resume,
            quiet,
            fluid_at,
            solid_at,
            peer_timeout,
        } => {
            let s = load_scene(scene.as_deref()).map_err(CommandError::Input)?;
            let out = out.unwrap_or_else(|| s.output.folder.clone());
            let mode = if resume {
                FolderMode::Resume
            } else if force {
                FolderMode::Force
            } else {
                FolderMode::New
            };
            crate::outputs::files::check_folder(&out, mode).map_err(CommandError::input)?;
            if !(peer_timeout >= 0.0 && peer_timeout.is_finite()) {
                return Err(CommandError::input(format!(
                    "--peer-timeout: seconds >= 0 expected, got {peer_timeout}"
                )));
            }
            if mode == FolderMode::Resume {
                // Refused before the participants are asked for anything.
                crate::run::runner::check_resume(&s, &out)?;
            }
            // Participant processes: connected and checked (handshake) before the folder is
            // touched; a wrong address or peer is bad input.
            let remotes = crate::system::connect_remotes(
                &s,
                fluid_at.as_deref(),
                solid_at.as_deref(),
                peer_timeout,
            )
            .map_err(CommandError::input)?;
            eprint!("{}", EffectReport::new(&s).to_text());
            for w in crate::scene::advice::coupling_warnings(&s) {
                eprintln!("warning: {w}");
            }
            // Ctrl-C / SIGTERM: stop at the next window boundary with a checkpoint (exit 130).
            if let Err(e) = crate::run::interrupt::install() {
                tracing::warn!("{e}");
            }
            let opts = RunOptions {
                out,
                mode,
                quiet,
                stop_after_checkpoints: crate::testing_stop_after(),
            };
            report_run(crate::commands::members::run_recorded_with(
                &s, &opts, remotes,
            )?);
            Ok(())
        }
        Command::Serve {
            role,
            scene,
            listen,
        } => {
            let s = load_scene(scene.as_deref()).map_err(CommandError::Input)?;
            let role = match role {
                ServeRole::Fluid => coupler::transport::Role::Fluid,
                ServeRole::Solid => coupler::transport::Role::Solid,
            };
            crate::commands::serve::serve(role, &s, &listen)
        }
        Command::Sweep {
            scene,
            vary,
            out,
            force,
            jobs,
            quiet,
            engine,
        } => {
            let s = crate::system::prepare::load(&scene).map_err(CommandError::Input)?;
            if jobs.is_some() && engine.engine == EngineName::Slurm {
                return Err(CommandError::input("--jobs is for the local engine; with --engine slurm, SLURM runs the array tasks as the partition allows"));
            }
            let jobs = jobs.unwrap_or_else(crate::commands::batch::default_jobs);
            crate::commands::sweep::sweep(&s, &vary, &out, force, &engine.options(jobs, quiet))
        }
        Command::Figure {
            n,
            out,
            force,
            end,
            quiet,
            engine,
        } => crate::commands::figures::figure(
            n,
            out,
            force,
            end,
            &engine.options(crate::commands::batch::default_jobs(), quiet),
        ),
        Command::Study {
            scene,
            refine,
            levels,
            end,
            out,
            quiet,
            engine,
        } => {
            let s = crate::system::prepare::load(&scene).map_err(CommandError::Input)?;
            crate::commands::study::study(&s, &refine, levels, end, &out, &engine.options(1, quiet))
        }
        Command::Collect {
            dir,
            retry_failed,
            jobs,
            quiet,
        } => crate::commands::batch::collect(
            &dir,
            retry_failed,
            jobs.unwrap_or_else(crate::commands::batch::default_jobs),
            quiet,
            tables_of,
        ),
        Command::Bench {
            scene,
            pictures: true,
            windows,
            ..
        } => {
            let scenes = match scene.as_deref() {
                Some(p) => {
                    let s = load_scene(Some(p)).map_err(CommandError::Input)?;
                    vec![(p.display().to_string(), s)]
                }
                None => {
                    let mut v = Vec::new();
                    for s in crate::scene::library::SCENES {
                        v.push((s.name.to_string(), s.parse().map_err(CommandError::input)?));
                    }
                    v
                }
            };
            crate::commands::bench::picture_bench(scenes, windows)
        }
        Command::Bench { scene, end, .. } => {
            let s = load_scene(scene.as_deref()).map_err(CommandError::Input)?;
            crate::commands::bench::bench(s, end)
        }
        Command::Benchmark(args) => crate::turek_hron::benchmark_command(&args),
    }
}

/// Prints a finished run's outcome (`done: …`).
pub fn report_run(s: crate::run::runner::RunSummary) {
    let det = |x: f64| {
        if x.is_finite() {
            format!("{x:.3}")
        } else {
            "n/a".to_string()
        }
    };
    // The process's own wall time; a resumed run says where it resumed and what the
    // earlier processes spent before that point.
    let resumed = match s.resumed {
        Some((t, w)) => format!(
            " (this process, resumed at t = {t:.4e} s; {w:.1} s wall before the resume point)"
        ),
        None => String::new(),
    };
    println!(
        "done: {} windows to t = {:.4e} s in {:.1} s wall{resumed}, mean {:.2} coupling iterations, {} retried, {} rejected by time.tolerance, {} mesh fallbacks, {} remeshes, min det J solid {} / fluid {}; outputs in {}",
        s.windows,
        s.t_end,
        s.wall_seconds,
        s.mean_iterations,
        s.retried_windows,
        s.rejected_windows,
        s.mesh_fallbacks,
        s.remeshes,
        det(s.min_det_j[0]),
        det(s.min_det_j[1]),
        s.out.display()
    );
}
