//! Stokes assemble + factor + solve timings on the seed geometry at ≈ 21k, 84k and
//! 306k unknowns, refactorisation reusing the symbolic analysis, and the ratio
//! against DOLFINx + MUMPS on this machine. Medians over repeats.
//!
//! `cargo bench -p fluid-solver --bench stokes` (optional argument: repeats, default 3).

fn main() {
    let repeats = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(3);
    let rows = fluid_solver::bench::stokes_benchmark(&fluid_solver::bench::RESOLUTIONS, repeats)
        .expect("benchmark setup");
    println!("Taylor–Hood Stokes, seed channel + capsule, median of {repeats}");
    print!("{}", fluid_solver::bench::stokes_benchmark_table(&rows));
}
