//! `ekfsi serve fluid|solid SCENE --listen ADDR`: one participant of a scene in its own OS
//! process (or on another host), driven by an `ekfsi run SCENE --fluid-at|--solid-at ADDR`
//! over TCP with the same messages as the threads of a one-process run (`docs/protocol.md`).
//!
//! The process builds its side from the scene exactly as `ekfsi run` does (same meshes, same
//! solver set-up), listens, prints `listening on HOST:PORT` on stderr once it accepts, waits
//! for one coupler, checks its handshake (magic number, protocol version, scene hash, role)
//! and serves it until the coupler says `Shutdown` (exit 0). A refused handshake or an address
//! it cannot listen on is bad input (exit 2, one line); a coupler that disconnects mid-run is
//! exit 1 (its run folder has the checkpoint to resume from).

use crate::error::CommandError;
use crate::fsi::{build_sides, scene_hash, SharedFluid, SharedSolid};
use crate::scene::Scene;
use coupler::transport::{accept_coupler, serve_fluid, serve_solid, Role};
use std::io::Write;
use std::net::TcpListener;
use std::sync::{Arc, Mutex};

/// Runs the server until its coupler says `Shutdown`.
pub fn serve(role: Role, scene: &Scene, listen: &str) -> Result<(), CommandError> {
    let hash = scene_hash(scene);
    let sides = build_sides(scene).map_err(CommandError::Failed)?;
    let listener = TcpListener::bind(listen).map_err(|e| {
        CommandError::input(format!(
            "cannot listen on {listen}: {e}{}",
            if e.kind() == std::io::ErrorKind::AddrInUse {
                " (another process has that port: choose another, or port 0 for any free one)"
            } else {
                ""
            }
        ))
    })?;
    let local = listener
        .local_addr()
        .map(|a| a.to_string())
        .unwrap_or_else(|_| listen.to_string());
    eprintln!(
        "listening on {local}: the {} of scene '{}' (scene hash {hash:016x}, protocol version {})",
        role.name(),
        scene.title,
        coupler::transport::PROTOCOL_VERSION
    );
    let _ = std::io::stderr().flush();
    let (mut transport, from) =
        accept_coupler(&listener, role, hash).map_err(|e| CommandError::input(e.to_string()))?;
    tracing::info!(coupler = %from, role = role.name(), "coupler connected");
    eprintln!("serving the coupler at {from}");
    let result = match role {
        Role::Fluid => {
            let mut p = SharedFluid(Arc::new(Mutex::new(sides.fluid)));
            serve_fluid(&mut p, &mut transport)
        }
        Role::Solid => {
            let mut p = SharedSolid(Arc::new(Mutex::new(sides.solid)));
            serve_solid(&mut p, &mut transport)
        }
    };
    result.map_err(|e| {
        CommandError::failed(format!(
            "lost the coupler at {from}: {e}; its run folder holds the last checkpoint (ekfsi run --resume)"
        ))
    })?;
    eprintln!("done: the coupler at {from} finished");
    Ok(())
}
