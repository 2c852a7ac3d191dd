//! Serves one synthetic free-floating-body participant (`coupler::synthetic`) to a coupler
//! over TCP loopback, so that fluid and solid can run in separate OS processes.
//!
//! Usage: `coupler-serve-synthetic --role fluid|solid --connect 127.0.0.1:PORT [--nodes N]`

use std::net::SocketAddr;
use std::process::ExitCode;
use std::sync::Arc;

use coupler::synthetic::{FreeFloatingModel, FreeFloatingParams, SyntheticFluid, SyntheticSolid};
use coupler::transport::{connect_and_serve_fluid, connect_and_serve_solid};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let get = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let Some(role) = get("--role") else {
        eprintln!("missing --role fluid|solid");
        return ExitCode::from(2);
    };
    let addr: SocketAddr = match get("--connect").map(|a| a.parse()) {
        Some(Ok(a)) => a,
        _ => {
            eprintln!("missing or invalid --connect ADDR (e.g. 127.0.0.1:40123)");
            return ExitCode::from(2);
        }
    };
    let nodes: usize = match get("--nodes").map(|n| n.parse()) {
        None => 32,
        Some(Ok(n)) if n >= 4 => n,
        _ => {
            eprintln!("--nodes must be an integer ≥ 4");
            return ExitCode::from(2);
        }
    };
    let model = Arc::new(FreeFloatingModel::new(FreeFloatingParams::seed_capsule(
        nodes,
    )));
    let result = match role.as_str() {
        "fluid" => connect_and_serve_fluid(addr, &mut SyntheticFluid::new(model)),
        "solid" => connect_and_serve_solid(addr, &mut SyntheticSolid::new(model)),
        other => {
            eprintln!("unknown --role `{other}`: use fluid or solid");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{role} participant: {e}");
            ExitCode::FAILURE
        }
    }
}
