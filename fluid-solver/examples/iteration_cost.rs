//! What one coupling iteration of a lagged-geometry window costs in the fluid, against a
//! factorisation: the seed Stokes problem at a resolution (default 2.84, ≈ 22k unknowns as
//! the default scene), one factorisation, then repeated solves with a changing interface
//! velocity (a coupling iteration: new Dirichlet data, same matrix). Medians, s.
//!
//! `cargo run --release -p fluid-solver --example iteration_cost [-- RESOLUTION REPEATS [pair]]`
use std::time::Instant;

use fem_kernel::linsolve::LinearSolver;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let res: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(2.84);
    let reps: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let pair = args.next().is_some_and(|a| a == "pair");
    let (mesh, iface) = fluid_solver::bench::seed_mesh(res).unwrap();
    let options = fluid_solver::FluidSolverOptions {
        pair_constrained_pressures: pair,
        ..Default::default()
    };
    let mut s = fluid_solver::bench::seed_stokes_solver_with(mesh, iface, options).unwrap();
    let n_if = s.interface_nodes().len();
    let v0 = vec![[1e-4, 0.0]; n_if];
    s.solve_flow(1e-4, &v0).unwrap();
    let n = s.dofs().n_dofs();
    let fp = s.stokes_solver().footprint();
    println!(
        "unknowns {n}, L entries {}, refinement steps {:?}",
        fp.factor_nnz,
        s.stokes_solver().verified_steps()
    );
    // coupling iterations: new interface velocity, same matrix
    let mut it = Vec::new();
    for k in 0..reps {
        let v = vec![[1e-4 * (1.0 + 1e-3 * k as f64), 1e-6]; n_if];
        let t = Instant::now();
        s.solve_flow(1e-4, &v).unwrap();
        it.push(t.elapsed().as_secs_f64());
    }
    // pieces: numeric refactorisation, raw triangular solve pair, refined solve, SpMV
    let a = s.system_matrix().clone();
    let fixed = s.constrained_dofs().to_vec();
    let mut ls = fluid_solver::stokes::taylor_hood_solver(
        s.mesh(),
        &s.dofs(),
        &fixed,
        pair,
        fem_kernel::linsolve::Parallelism::Sequential,
    );
    ls.factorize(&a).unwrap();
    let mut fac = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        ls.factorize(&a).unwrap();
        fac.push(t.elapsed().as_secs_f64());
    }
    let b: Vec<f64> = (0..n).map(|i| ((i * 7919) % 1000) as f64 * 1e-3).collect();
    let mut x = b.clone();
    ls.solve_in_place(&a, &mut x).unwrap();
    let (mut raw, mut refined, mut spmv) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..reps {
        let mut x = b.clone();
        let t = Instant::now();
        ls.solve_in_place_unrefined(&mut x).unwrap();
        raw.push(t.elapsed().as_secs_f64());
        let mut x = b.clone();
        let t = Instant::now();
        ls.solve_in_place(&a, &mut x).unwrap();
        refined.push(t.elapsed().as_secs_f64());
        let mut y = vec![0.0; n];
        let t = Instant::now();
        a.mul_vec_add(&b, &mut y);
        spmv.push(t.elapsed().as_secs_f64());
    }
    println!(
        "coupling iteration (solve_flow, same matrix) {:.5} s",
        median(it)
    );
    println!("numeric refactorisation {:.5} s", median(fac));
    println!(
        "triangular solve pair {:.5} s, checked-once solve ({} steps) {:.5} s, SpMV {:.5} s",
        median(raw),
        ls.verified_steps().unwrap_or(99),
        median(refined),
        median(spmv)
    );
    println!(
        "factor storage supernodal: {}, regularised pivots {}",
        ls.is_supernodal(),
        ls.regularized_pivots().len()
    );
}
