//! Where the Stokes solver set-up time goes (pattern, scatter map, ordering).
use std::sync::Arc;
use std::time::Instant;

use fem_kernel::sparse::SparsityPattern;
use fluid_solver::stokes::TaylorHoodDofs;

fn main() {
    let res: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(12.2);
    let (mesh, _iface) = fluid_solver::bench::seed_mesh(res).unwrap();
    let dofs = TaylorHoodDofs::new(&mesh);
    let t = Instant::now();
    let cliques: Vec<[usize; 15]> = mesh.elements.iter().map(|e| dofs.element_dofs(e)).collect();
    println!("cliques {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let pattern = Arc::new(SparsityPattern::from_cliques(
        dofs.n_dofs(),
        cliques.iter().map(|c| c.as_slice()),
    ));
    println!("pattern {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let _sc = pattern.scatter_map(cliques.iter().map(|c| c.as_slice()));
    println!("scatter {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let adj = fluid_solver::stokes::node_adjacency(&mesh);
    println!("node adjacency {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let p2 = fluid_solver::stokes::taylor_hood_pattern(&mesh, &dofs, &adj);
    println!("node-graph pattern {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let _pos = fluid_solver::stokes::element_positions(&mesh, &dofs, &p2);
    println!("element positions {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    mesh.validate().unwrap();
    println!("validate {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let (m2, i2) = fluid_solver::bench::seed_mesh(res).unwrap();
    println!("(mesh generation {:.3})", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let _s = fluid_solver::bench::seed_stokes_solver_on(m2, i2).unwrap();
    println!("FluidSolver::new total {:.3}", t.elapsed().as_secs_f64());
}
