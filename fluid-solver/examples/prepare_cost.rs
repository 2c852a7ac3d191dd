//! What the per-geometry work of a coupled window costs (the coupler's `prepare` stage):
//! the seed Stokes problem at a resolution (default 2.84, ≈ 22k unknowns as the default
//! scene), the interior nodes moved a little `REPEATS` times (same connectivity, as
//! between remeshes), each followed by `FluidSolver::prepare`: assembly, elimination of
//! the constrained dofs, numeric LDLᵀ. Medians per geometry, s; and the numeric
//! factorisation alone on the final matrix, again and again.
//!
//! `cargo run --release -p fluid-solver --example prepare_cost [-- RESOLUTION REPEATS]`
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
    let (mesh, iface) = fluid_solver::bench::seed_mesh(res).unwrap();
    let x0 = mesh.nodes.clone();
    let mut s = fluid_solver::bench::seed_stokes_solver_on(mesh, iface).unwrap();
    let n_if = s.interface_nodes().len();
    let v0 = vec![[1e-4, 0.0]; n_if];
    s.solve_flow(1e-4, &v0).unwrap();
    let zero = vec![[0.0; 2]; x0.len()];
    let (mut total, mut asm, mut fac) = (Vec::new(), Vec::new(), Vec::new());
    let mut checksum = 0.0;
    for k in 0..reps {
        // a smooth displacement of 1e-4 of the channel height, zero on the walls
        let eps = 1e-10 * (1 + k % 3) as f64;
        let x: Vec<[f64; 2]> = x0
            .iter()
            .map(|p| {
                let w = ((p[0] / 50e-6) * std::f64::consts::FRAC_PI_2).cos().abs()
                    * ((p[1] / 25e-6) * std::f64::consts::FRAC_PI_2).cos().abs();
                [p[0] + eps * w, p[1]]
            })
            .collect();
        s.set_mesh_motion(&x, &zero).unwrap();
        let t0 = s.timings();
        let t = Instant::now();
        s.prepare(1e-4).unwrap();
        total.push(t.elapsed().as_secs_f64());
        let t1 = s.timings();
        asm.push(t1.assembly - t0.assembly);
        fac.push(t1.factorization - t0.factorization);
        let f = s.solve_flow(1e-4, &v0).unwrap();
        checksum += f.hydrodynamic.iter().map(|t| t[0]).sum::<f64>();
    }
    let a = s.system_matrix().clone();
    let mut ls = fluid_solver::stokes::taylor_hood_solver(
        s.mesh(),
        &s.dofs(),
        s.constrained_dofs(),
        true,
        fem_kernel::linsolve::Parallelism::Sequential,
    );
    let t = Instant::now();
    ls.factorize(&a).unwrap();
    let analyse = t.elapsed().as_secs_f64();
    let mut num = Vec::new();
    for _ in 0..reps {
        let t = Instant::now();
        ls.factorize(&a).unwrap();
        num.push(t.elapsed().as_secs_f64());
    }
    println!(
        "unknowns {}, L entries {}",
        s.dofs().n_dofs(),
        ls.footprint().factor_nnz
    );
    println!(
        "prepare {:.5} s = assembly {:.5} + numeric factorisation {:.5} + elimination and the rest",
        median(total),
        median(asm),
        median(fac)
    );
    println!(
        "first factorisation (symbolic + numeric) {analyse:.5} s, numeric refactorisation {:.5} s",
        median(num)
    );
    println!("checksum {checksum:.12e}");
}
