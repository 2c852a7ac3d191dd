//! Stokes set-up + assemble + factor + solve timings on the seed geometry at ≈ 22k, 85k
//! and 306k unknowns, refactorisation reusing the symbolic analysis (one and two
//! threads), the observed growth with size, and DOLFINx + MUMPS on the same meshes in
//! the same run when its venv exists (`benches/peers/README.md`). Medians over repeats.
//!
//! `cargo bench -p fluid-solver --bench stokes` (optional argument: repeats, default 3;
//! `--no-peer` skips DOLFINx; `--no-pair-pressures` turns off
//! `FluidSolverOptions::pair_constrained_pressures`, the solver's default;
//! `--foreground-analysis` turns off `FluidSolverOptions::analyse_in_background`, which
//! the bench, like `cases`, turns on).

// like the `ekfsi` CLI: large blocks in huge pages (`fem_kernel::alloc`)
#[global_allocator]
static ALLOC: fem_kernel::alloc::HugePageAllocator = fem_kernel::alloc::HugePageAllocator;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let repeats = args
        .iter()
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(3);
    let peer = if args.iter().any(|a| a == "--no-peer") {
        None
    } else {
        fluid_solver::bench::peer_python()
    };
    match &peer {
        Some(p) => println!("DOLFINx peer: {}", p.display()),
        None => println!(
            "DOLFINx peer: not run (no venv at $EKFSI_DOLFINX_VENV or fluid-solver/benches/peers/.venv; see benches/peers/README.md)"
        ),
    }
    let pairing = !args.iter().any(|a| a == "--no-pair-pressures");
    let background = !args.iter().any(|a| a == "--foreground-analysis");
    let rows = fluid_solver::bench::stokes_benchmark(
        &fluid_solver::bench::RESOLUTIONS,
        repeats,
        pairing,
        background,
        peer.as_deref(),
    )
    .expect("benchmark");
    println!(
        "Taylor–Hood Stokes, seed channel + capsule, median of {repeats}, constrained pressures paired: {pairing}, analysis in the background: {background}"
    );
    print!("{}", fluid_solver::bench::stokes_benchmark_table(&rows));
}
