//! Newton iteration cost of the solid solver: `cargo bench -p solid-solver --bench newton`.
fn main() {
    let repeats = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(5);
    match solid_solver::bench::newton_table(repeats) {
        Ok(t) => println!("{t}"),
        Err(e) => {
            eprintln!("solid bench failed: {e}");
            std::process::exit(1);
        }
    }
}
