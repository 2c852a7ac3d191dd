//! `ekfsi.log` in the run folder: the tracing output of the process at info level (debug
//! with `-v`, trace with `-vv`), independent of what stderr shows.
//!
//! The log layer is installed with the process's tracing subscriber ([`crate::commands::cli`]); until the
//! runner knows the run folder ([`attach`], after the folder is prepared) the lines are kept in
//! memory, then written to the file first, so the log also holds the set-up (mesh, solvers).

use std::io::Write;
use std::path::Path;
use std::sync::Mutex;

/// File name of the log inside a run folder.
pub const LOG_FILE: &str = "ekfsi.log";

struct Sink {
    installed: bool,
    buffer: Vec<u8>,
    file: Option<std::fs::File>,
}

static SINK: Mutex<Sink> = Mutex::new(Sink {
    installed: false,
    buffer: Vec::new(),
    file: None,
});

fn sink() -> std::sync::MutexGuard<'static, Sink> {
    SINK.lock().unwrap_or_else(|p| p.into_inner())
}

/// Writer handed to the tracing layer.
pub struct LogWriter;

impl Write for LogWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let s = &mut *sink();
        match s.file.as_mut() {
            Some(f) => f.write_all(buf)?,
            // Bounded: a process that never runs keeps at most 4 MB.
            None if s.buffer.len() < (4 << 20) => s.buffer.extend_from_slice(buf),
            None => {}
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match sink().file.as_mut() {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

/// Marks the log layer as installed (so [`attach`] creates a file) and returns its writer.
pub fn make_writer() -> impl Fn() -> LogWriter {
    sink().installed = true;
    || LogWriter
}

/// Sends the log to `dir/ekfsi.log` from now on (appended on `--resume`, else created), after
/// the lines kept so far. No-op when no log layer is installed (library use).
pub fn attach(dir: &Path, append: bool) -> Result<(), String> {
    let mut s = sink();
    if !s.installed {
        return Ok(());
    }
    let path = dir.join(LOG_FILE);
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(append)
        .truncate(!append)
        .open(&path)
        .map_err(|e| format!("cannot write '{}': {e}", path.display()))?;
    let buffered = std::mem::take(&mut s.buffer);
    f.write_all(&buffered)
        .map_err(|e| format!("cannot write '{}': {e}", path.display()))?;
    s.file = Some(f);
    Ok(())
}

/// Stops writing to the file (the next lines are kept in memory again).
pub fn detach() {
    let mut s = sink();
    if let Some(mut f) = s.file.take() {
        let _ = f.flush();
    }
}
