//! What a library command returns when it does not succeed: [`CommandError`], and the process
//! exit code of each outcome ([`CommandError::exit_code`]). Only `cli.rs` exits with them;
//! they are here, below it, because `run_summary.toml` records the code `ekfsi run` gives
//! (`members.rs`) and a second Ctrl-C exits with [`EXIT_SIGNAL`] (`interrupt.rs`).

/// Exit code for bad input (scene, flags, folder): nothing written.
pub const EXIT_INPUT: i32 = 2;
/// Exit code for a command that could not finish.
pub const EXIT_FAILED: i32 = 1;
/// Exit code for a run stopped by SIGINT / SIGTERM (128 + SIGINT).
pub const EXIT_SIGNAL: i32 = 130;

/// Why a command (`run`, `sweep`, `figure`, `study`, `collect`, `bench`, `benchmark`, `serve`)
/// did not succeed.
#[derive(Clone, Debug, PartialEq)]
pub enum CommandError {
    /// Bad input (scene, flags, folder, peer address): nothing was run and nothing written.
    /// One problem per line, each naming the field and the fix.
    Input(Vec<String>),
    /// The command ran and could not finish, or finished with members that are not ok; what
    /// it wrote up to then is kept. One line (or a few).
    Failed(String),
    /// Stopped by SIGINT / SIGTERM at a window boundary, checkpoint and outputs written.
    Signalled(String),
    /// Stopped on purpose after a checkpoint (`EKFSI_STOP_AFTER_CHECKPOINTS`, a testing aid).
    Interrupted,
}

impl CommandError {
    /// One bad-input line.
    pub fn input(line: impl Into<String>) -> Self {
        CommandError::Input(vec![line.into()])
    }

    /// A failure.
    pub fn failed(message: impl Into<String>) -> Self {
        CommandError::Failed(message.into())
    }

    /// The process exit code of this outcome: 2 bad input, 1 failure (or stopped after a
    /// checkpoint), 130 a signal.
    pub fn exit_code(&self) -> i32 {
        match self {
            CommandError::Input(_) => EXIT_INPUT,
            CommandError::Failed(_) | CommandError::Interrupted => EXIT_FAILED,
            CommandError::Signalled(_) => EXIT_SIGNAL,
        }
    }
}

impl std::fmt::Display for CommandError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CommandError::Input(lines) => write!(f, "{}", lines.join("\n")),
            CommandError::Failed(m) | CommandError::Signalled(m) => write!(f, "{m}"),
            CommandError::Interrupted => write!(
                f,
                "stopped after a checkpoint (EKFSI_STOP_AFTER_CHECKPOINTS); continue with --resume"
            ),
        }
    }
}

impl std::error::Error for CommandError {}
