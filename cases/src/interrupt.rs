//! Interrupt-safe runs: SIGINT / SIGTERM set a flag that the runner reads at every window
//! boundary (`signal-hook`'s async-signal-safe flag registration); it then writes the
//! checkpoint and the outputs so far and the process exits with [`EXIT_SIGNAL`].
//!
//! A second signal while the first is being handled ends the process at once (exit 130),
//! so a stuck run can still be stopped with another Ctrl-C.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

pub use crate::error::EXIT_SIGNAL;

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
/// The last signal received (0: none).
static WHICH: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// Installs the SIGINT / SIGTERM handlers (idempotent). Called by `ekfsi run`; library users
/// that want the same behaviour call it too.
pub fn install() -> Result<(), String> {
    if FLAG.get().is_some() {
        return Ok(());
    }
    let flag = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        for sig in [SIGINT, SIGTERM] {
            // Second signal: exit at once (registered first, so it sees the flag before it is set).
            signal_hook::flag::register_conditional_shutdown(sig, EXIT_SIGNAL, flag.clone())
                .map_err(|e| format!("cannot install the signal handler: {e}"))?;
            signal_hook::flag::register(sig, flag.clone())
                .map_err(|e| format!("cannot install the signal handler: {e}"))?;
            signal_hook::flag::register_usize(sig, which.clone(), sig as usize)
                .map_err(|e| format!("cannot install the signal handler: {e}"))?;
        }
    }
    let _ = FLAG.set(flag);
    let _ = WHICH.set(which);
    Ok(())
}

/// Whether SIGINT or SIGTERM arrived (always false before [`install`]).
pub fn requested() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::SeqCst))
}

/// Name of the signal that arrived ("SIGINT", "SIGTERM"), if any.
pub fn signal_name() -> Option<&'static str> {
    if !requested() {
        return None;
    }
    #[cfg(unix)]
    {
        let s = WHICH.get().map(|w| w.load(Ordering::SeqCst)).unwrap_or(0) as i32;
        if s == signal_hook::consts::SIGTERM {
            return Some("SIGTERM");
        }
    }
    Some("SIGINT")
}
